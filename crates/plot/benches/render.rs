//! Time to render the six standard run figures (PNG + SVG) of a 10k-row,
//! 2-joint trajectory.

#[path = "../tests/common/mod.rs"]
mod common;

fn main() {
    divan::main();
}

#[divan::bench(sample_count = 5)]
fn render_run_10k_rows_2_joints(bencher: divan::Bencher) {
    let table = common::run_table(10_000, 2, &[]);
    let dir = tempfile::tempdir().unwrap();
    bencher.bench_local(|| ppc_plot::render_run(&table, 2, dir.path()).unwrap());
}

#[divan::bench(sample_count = 5)]
fn run_figures_only(bencher: divan::Bencher) {
    let table = common::run_table(10_000, 2, &[]);
    bencher.bench_local(|| ppc_plot::run_figures(&table, 2).unwrap());
}
