//! Sweep benchmarks: eight 2 s Delay-1 runs (20k plant steps each, metrics only, as a sweep
//! without `--save-runs` runs them) on one and on two threads; the ratio of the two medians is
//! the parallel speed-up; the same split by hand over two std threads is the baseline of what
//! the machine gives. Also the validation of a sweep (expansion + every run's Config).
//!
//! `cargo bench -p ppc-sweep`

use divan::{Bencher, black_box};
use ppc_sim::{Config, Source};
use ppc_sweep::{ExecOptions, Sweep, Trajectory, execute_map, run_one};

fn main() {
    divan::main();
}

/// Eight 2 s Delay-1 runs with slightly different position gains (so that no two are equal).
fn configs() -> Vec<Config> {
    (0..8)
        .map(|i| {
            let k = 2.0 + 0.05 * i as f64;
            let src = Source::builtin().with_overrides(&[
                "sim.t_end=2".to_string(),
                format!("controller.k_position=[{k}, 0.25]"),
            ]);
            Config::load(&src).unwrap()
        })
        .collect()
}

fn sweep_of_8(b: Bencher, jobs: usize) {
    let configs = configs();
    let options = ExecOptions {
        jobs,
        ..ExecOptions::default()
    };
    b.bench(|| {
        black_box(execute_map(
            &configs,
            &options,
            Trajectory::EndsOnly,
            |_, _, run| Ok(run.metrics),
        ))
    });
}

/// Eight 2 s Delay-1 runs on one thread.
#[divan::bench(sample_count = 20)]
fn eight_runs_jobs_1(b: Bencher) {
    sweep_of_8(b, 1);
}

/// The same eight runs on two threads.
#[divan::bench(sample_count = 20)]
fn eight_runs_jobs_2(b: Bencher) {
    sweep_of_8(b, 2);
}

/// Baseline: the same eight runs split by hand over two plain `std` threads (four each), to
/// tell the executor's overhead from the machine's own scaling.
#[divan::bench(sample_count = 20)]
fn eight_runs_two_std_threads_baseline(b: Bencher) {
    let configs = configs();
    b.bench(|| {
        std::thread::scope(|s| {
            let halves: Vec<_> = configs
                .chunks(4)
                .map(|chunk| {
                    s.spawn(move || {
                        chunk
                            .iter()
                            .map(|c| run_one(c, Trajectory::EndsOnly, None))
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            black_box(
                halves
                    .into_iter()
                    .map(|h| h.join().unwrap())
                    .collect::<Vec<_>>(),
            )
        })
    });
}

/// Loading a 100-run grid sweep: parsing, axis checks, expansion and 100 validated Configs.
#[divan::bench(sample_count = 20)]
fn load_100_run_sweep(b: Bencher) {
    let base = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scenarios/paper/delay1.toml"
    );
    let text = format!(
        "base = \"{base}\"\n[[axis]]\nkey = \"controller.k_position\"\nvalues = [[2.0, 0.25], [2.2, 0.25], [2.4, 0.25], [2.6, 0.25], [2.8, 0.25], [3.0, 0.25], [3.2, 0.25], [3.4, 0.25], [3.6, 0.25], [3.8, 0.25]]\n[[axis]]\nkey = \"sim.control_period\"\nrange = {{ start = 0.0001, stop = 0.001, step = 0.0001 }}\n"
    );
    let path = std::path::Path::new("bench.toml");
    b.bench(|| black_box(Sweep::from_text(&text, path, false).unwrap()));
}
