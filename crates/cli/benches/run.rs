//! The whole user-facing run against the hand-written loop, in one bench run: `ppc run
//! scenarios/paper/delay1.toml --no-plots` as the user runs it (the release binary as a
//! process, into a fresh output directory under a temporary directory: load, validation,
//! the output policy's checks, the 10 s simulation with `trajectory.csv` streamed every 10th
//! step, `metrics.json`, `scenario.toml`, the atomic publication), the same through the
//! library in this process (no process start), the simulation with metrics and no
//! recording, and the hand-written C-style loop of the same arithmetic that records nothing
//! (`crates/sim/benches/baseline.rs`, bit-identical final state: `crates/sim/tests/it/baseline.rs`).
//!
//! `cargo bench -p ppc-cli --bench run`

#[path = "../../sim/benches/baseline.rs"]
mod baseline;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use divan::{Bencher, black_box};
use ppc_sim::{Config, MetricsProbe, Simulator, Source};

fn main() {
    divan::main();
}

fn delay1_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/paper/delay1.toml")
}

/// A fresh output path under `root` for each sample (the previous one removed untimed).
fn fresh_out(root: &Path) -> PathBuf {
    static N: AtomicU64 = AtomicU64::new(0);
    let n = N.fetch_add(1, Ordering::Relaxed);
    if n > 0 {
        let _ = std::fs::remove_dir_all(root.join(format!("run{}", n - 1)));
    }
    root.join(format!("run{n}"))
}

/// `ppc run scenarios/paper/delay1.toml --no-plots --out DIR`: the process, end to end.
#[divan::bench(sample_count = 20)]
fn ppc_run_process(b: Bencher) {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = delay1_path();
    b.with_inputs(|| fresh_out(tmp.path()))
        .bench_local_values(|out| {
            let status = std::process::Command::new(env!("CARGO_BIN_EXE_ppc"))
                .arg("run")
                .arg(&scenario)
                .arg("--no-plots")
                .arg("--out")
                .arg(&out)
                .stdout(std::process::Stdio::null())
                .status()
                .unwrap();
            assert!(status.success());
        });
}

/// What `ppc run --no-plots` does, through the library in this process: load and validate
/// the file, check the target and the disk, stage, `run_into` (trajectory.csv streamed,
/// metrics.json, scenario.toml), publish.
#[divan::bench(sample_count = 20)]
fn ppc_run_library(b: Bencher) {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = delay1_path();
    b.with_inputs(|| fresh_out(tmp.path()))
        .bench_local_values(|out| {
            let cfg = Config::load(&Source::from_file(&scenario).unwrap()).unwrap();
            let policy = ppc_outdir::Policy { force: false };
            ppc_outdir::check_target(&out, ppc_outdir::Kind::Run, policy).unwrap();
            ppc_outdir::check_space(&out, cfg.trajectory_bytes() as u64).unwrap();
            let staging = ppc_outdir::Staging::begin(&out, ppc_outdir::Kind::Run, policy).unwrap();
            let run = ppc_sim::run_into(staging.path(), &cfg, &mut [], None).unwrap();
            staging.commit("bench", true).unwrap();
            black_box(run.rows)
        });
}

/// The simulation with metrics and no recording (the 1.25x target of issue 18).
#[divan::bench(sample_count = 20)]
fn simulation_metrics_no_recording(b: Bencher) {
    let cfg = Config::load(&Source::from_file(&delay1_path()).unwrap()).unwrap();
    b.bench(|| {
        let mut sim = Simulator::new(&cfg).unwrap();
        let mut m = MetricsProbe::new(2);
        black_box(sim.run(&mut [&mut m], None))
    });
}

/// The same closed loop hand-written on arrays, recording nothing (the yardstick).
#[divan::bench(sample_count = 20)]
fn hand_written_baseline(b: Bencher) {
    let setup = baseline::Setup::delay1();
    b.bench(|| black_box(baseline::run(black_box(&setup))));
}
