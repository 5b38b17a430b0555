//! Helpers shared by the sim integration tests.
#![allow(dead_code)]

use ppc_sim::{Config, Source};
use std::path::PathBuf;

/// `scenarios/paper/<name>.toml`.
pub fn paper(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/paper")
        .join(format!("{name}.toml"))
}

/// Loads a paper scenario with overrides.
pub fn load(name: &str, sets: &[&str]) -> Config {
    let src = Source::from_file(&paper(name)).unwrap();
    let src = src.with_overrides(&sets.iter().map(|s| s.to_string()).collect::<Vec<_>>());
    Config::load(&src).unwrap_or_else(|e| panic!("{e}"))
}

/// Runs up to `ticks` simulator ticks of `cfg` with the recorder and the metrics probe passed
/// to the tick and returns the allocations they made (the counting allocator of
/// `ppc-testkit` must be the binary's global allocator), whether the run ended early, and
/// the ticks the metrics folded.
pub fn tick_allocations(cfg: &Config, ticks: usize) -> (usize, bool, u64) {
    use ppc_sim::{MetricsProbe, Recorder, Simulator};
    let mut sim = Simulator::new(cfg).unwrap();
    let mut rec = Recorder::new(cfg.dof(), cfg.record_every, cfg.steps);
    let mut metrics = MetricsProbe::new(cfg.dof());
    let mut ended = false;
    let n = ppc_testkit::allocations_during(|| {
        for _ in 0..ticks {
            if sim.tick(&mut [&mut rec, &mut metrics]).is_some() {
                ended = true;
                break;
            }
        }
    });
    (n, ended, metrics.count())
}
