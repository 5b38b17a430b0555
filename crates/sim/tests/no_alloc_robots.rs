//! The simulator allocates nothing on a URDF robot either: whole 2 s runs (20k ticks) of the
//! Panda scenario (7 joints, chain dynamics in the plant's RK4 and in the observer), with the
//! recorder and the metrics probes passed to every tick, under the counting allocator of
//! `ppc-testkit` (its own test binary: a `#[global_allocator]` can exist once per binary).

use std::path::PathBuf;

use ppc_sim::{Config, Source};
use ppc_testkit::{CountingAllocator, is_counting};

#[path = "common/mod.rs"]
mod common;

#[global_allocator]
static ALLOC: CountingAllocator = CountingAllocator;

fn scenario(name: &str, sets: &[&str]) -> Config {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/robots")
        .join(format!("{name}.toml"));
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Config::load(&Source::from_file(&path).unwrap().with_overrides(&sets))
        .unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn counting_allocator_is_installed() {
    assert!(is_counting());
}

#[test]
fn panda_run_with_probes_does_not_allocate() {
    for (name, sets) in [
        ("panda", vec![]),
        ("panda-payload", vec!["observer.kind=chen"]),
        ("panda", vec!["controller.kind=computed_torque"]),
    ] {
        let mut sets = sets;
        sets.push("sim.t_end=2");
        let cfg = scenario(name, &sets);
        assert_eq!(cfg.dof(), 7);
        let (n, outcome, count) = common::run_allocations(&cfg);
        assert_eq!(
            outcome.status,
            ppc_sim::RunStatus::Completed,
            "{name} {sets:?}"
        );
        assert_eq!(n, 0, "{name} {sets:?}: the run allocated");
        assert_eq!(count, 20_001);
    }
}
