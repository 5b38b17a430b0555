//! The full `ppc reproduce` (every run, figure, table and the report) on 1 and 2 threads.
//!
//! `cargo bench -p ppc-reproduce` (each sample is a whole reproduction: ~20-40 s).

use divan::Bencher;

fn main() {
    divan::main();
}

#[divan::bench(args = [1, 2], sample_count = 1, sample_size = 1)]
fn full_reproduce(b: Bencher, jobs: usize) {
    let manifest = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/paper/reproduce.toml"
    );
    b.bench(|| {
        let dir = tempfile::tempdir().unwrap();
        let mut opts = ppc_reproduce::Options::new(manifest, dir.path().join("out"));
        opts.jobs = jobs;
        opts.progress = false;
        divan::black_box(ppc_reproduce::reproduce(&opts).unwrap())
    });
}
