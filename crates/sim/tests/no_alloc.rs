//! The simulator tick allocates nothing after construction: the whole tick with the recorder
//! and the metrics probe passed to it, over 50k ticks of the paper's arm for every controller
//! and observer kind, sampled and noisy runs, under the counting allocator of `ppc-testkit`.
//! (The components' own updates are proven allocation-free in `ppc-control`'s tests.)

mod common;

use ppc_testkit::{CountingAllocator, is_counting};

#[global_allocator]
static ALLOC: CountingAllocator = CountingAllocator;

#[test]
fn counting_allocator_is_installed() {
    assert!(is_counting());
}

#[test]
fn simulator_tick_with_probes_does_not_allocate() {
    for (name, sets) in [
        ("delay4", vec![]),
        (
            "delay1",
            vec!["sim.control_period=0.002", "observer.kind=chen"],
        ),
        (
            "delay0",
            vec![
                "controller.kind=bechlioulis",
                "observer.kind=none",
                "noise.position_std=1e-4",
                "noise.torque_std=1e-3",
            ],
        ),
        ("delay2", vec!["controller.kind=pd_gravity"]),
        (
            "delay1",
            vec![
                "controller.kind=computed_torque",
                "sim.control_period=0.005",
                "sim.sampled_observer=true",
            ],
        ),
        (
            "delay3",
            vec![
                "controller.on_violation=clamp",
                "observer.kind=chen",
                "observer.y=lower_triangular",
            ],
        ),
    ] {
        let cfg = common::load(name, &sets);
        let (n, ended, count) = common::tick_allocations(&cfg, 50_000);
        assert!(!ended, "{name} {sets:?}: the run must last the 50k ticks");
        assert_eq!(n, 0, "{name} {sets:?}: the tick allocated");
        assert_eq!(count, 50_000);
    }
}
