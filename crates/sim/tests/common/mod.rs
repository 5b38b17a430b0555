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

/// Runs `cfg` to its end with [`ppc_sim::Simulator::run`] (the recorder and the metrics probe
/// passed to every tick) and returns the allocations the run made (the counting allocator of
/// `ppc-testkit` must be the binary's global allocator; the simulator is built before
/// counting starts), the outcome, and the ticks the metrics folded.
pub fn run_allocations(cfg: &Config) -> (usize, ppc_sim::Outcome, u64) {
    use ppc_sim::{MetricsProbe, Recorder, Simulator};
    let mut sim = Simulator::new(cfg).unwrap();
    let mut rec = Recorder::new(cfg.dof(), cfg.record_every(), cfg.steps());
    let mut metrics = MetricsProbe::new(cfg.dof());
    let mut outcome = None;
    let n = ppc_testkit::allocations_during(|| {
        outcome = Some(sim.run(&mut [&mut rec, &mut metrics], None));
    });
    (n, outcome.unwrap().unwrap(), metrics.count())
}
