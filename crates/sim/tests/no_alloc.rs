//! The simulator allocates nothing after construction: whole runs (`Simulator::run`, every
//! tick with the recorder and the metrics probe passed to it, the last tick included) of 5 s
//! (50k ticks) of the paper's arm for every controller and observer kind, sampled and noisy
//! runs, under the counting allocator of `ppc-testkit`. (The components' own updates are
//! proven allocation-free, faults included, in `ppc-control`'s tests.)

mod common;

use ppc_testkit::{CountingAllocator, is_counting};

#[global_allocator]
static ALLOC: CountingAllocator = CountingAllocator;

#[test]
fn counting_allocator_is_installed() {
    assert!(is_counting());
}

#[test]
fn simulator_run_with_probes_does_not_allocate() {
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
        let mut sets = sets;
        sets.push("sim.t_end=5");
        let cfg = common::load(name, &sets);
        let (n, outcome, count) = common::run_allocations(&cfg);
        assert_eq!(
            outcome.status,
            ppc_sim::RunStatus::Completed,
            "{name} {sets:?}: the run must last its 50k ticks"
        );
        assert_eq!(n, 0, "{name} {sets:?}: the run allocated");
        assert_eq!(count, 50_001);
    }
}
