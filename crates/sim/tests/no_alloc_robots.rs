//! The simulator tick allocates nothing on a URDF robot either: the Panda scenario (7 joints,
//! chain dynamics in the plant's RK4 and in the observer), with the recorder and the metrics
//! probes passed to the tick, over 20k ticks under the counting allocator of `ppc-testkit`
//! (its own test binary: a `#[global_allocator]` can exist once per binary).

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
fn panda_tick_with_probes_does_not_allocate() {
    for (name, sets) in [
        ("panda", vec![]),
        ("panda-payload", vec!["observer.kind=chen"]),
        ("panda", vec!["controller.kind=computed_torque"]),
    ] {
        let cfg = scenario(name, &sets);
        assert_eq!(cfg.dof(), 7);
        let (n, ended, count) = common::tick_allocations(&cfg, 20_000);
        assert!(!ended, "{name} {sets:?}: the run must last the 20k ticks");
        assert_eq!(n, 0, "{name} {sets:?}: the tick allocated");
        assert_eq!(count, 20_000);
    }
}
