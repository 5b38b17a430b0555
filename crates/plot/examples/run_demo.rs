//! Renders the standard run figures of a synthetic 2-joint run into a directory.
//!
//! `cargo run -p ppc-plot --example run_demo -- OUT_DIR [ROWS]`

#[path = "../tests/common/mod.rs"]
mod common;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let dir = std::path::PathBuf::from(args.next().unwrap_or_else(|| ".".into()));
    let rows: usize = args.next().map_or(Ok(2000), |s| s.parse())?;
    std::fs::create_dir_all(&dir)?;
    let table = common::run_table(rows, 2, &[]);
    let start = std::time::Instant::now();
    for path in ppc_plot::render_run(&table, 2, &dir)? {
        println!("{}", path.display());
    }
    eprintln!("rendered in {:?}", start.elapsed());
    Ok(())
}
