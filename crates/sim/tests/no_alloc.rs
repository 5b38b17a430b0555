//! The simulator allocates nothing after construction: whole runs (`Simulator::run`, every
//! tick with the recorder and the metrics probe passed to it, the last tick included) of 5 s
//! (50k ticks) of the paper's arm for every controller and observer kind, sampled and noisy
//! runs, and runs with packetised delays (random and trace links, both directions) and torque
//! limits, and a clamped run past its first violation, under the counting allocator of
//! `ppc-testkit`. (The components' own updates are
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

#[test]
fn packetised_runs_with_torque_limits_do_not_allocate() {
    // A whole table replaced by --set (the file's continuous keys go with it).
    for (name, sets, ticks) in [
        (
            "delay1",
            vec![
                "delay.state={ kind = \"random\", delay = 0.004, jitter = 0.002, distribution = \"pareto\", loss_model = \"gilbert_elliott\", ge_p = 0.05, ge_r = 0.3, duplicate = 0.05, reorder = 0.05, corrupt = 0.01 }",
                "delay.input={ kind = \"random\", delay = 0.003, jitter = 0.001, loss = 0.05, rate_bps = 1e6, bound = 0.015 }",
                "robot.torque_limit=[20, 10]",
                "noise.position_std=1e-4",
                "sim.control_period=0.001",
                "sim.t_end=2",
            ],
            20_001,
        ),
        (
            "delay1",
            vec![
                "delay.state={ kind = \"trace\", trace = \"../traces/example-table.csv\" }",
                "delay.input={ kind = \"trace\", trace = \"../traces/example-table.csv\", bound = 0.03 }",
                "observer.kind=chen",
                "sim.t_end=2",
            ],
            20_001,
        ),
        (
            "delay1",
            vec![
                "delay.state={ kind = \"trace\", trace = \"../traces/example-delays.csv\" }",
                "delay.input={ kind = \"trace\", trace = \"../traces/example-delays.csv\", bound = 0.015 }",
                "controller.kind=pd_gravity",
                "robot.torque_limit=5",
                "sim.control_period=0.001",
                "sim.t_end=0.2",
            ],
            2_001,
        ),
    ] {
        let cfg = common::load(name, &sets);
        assert!(cfg.tau_s().is_packetised() && cfg.tau_u().is_packetised());
        let (n, outcome, count) = common::run_allocations(&cfg);
        assert_eq!(
            outcome.status,
            ppc_sim::RunStatus::Completed,
            "{sets:?}: {:?}",
            outcome.message
        );
        assert_eq!(n, 0, "{sets:?}: the run allocated");
        assert_eq!(count, ticks);
    }
}

#[test]
fn a_clamped_run_past_its_first_violation_does_not_allocate() {
    // The step disturbance drives joint 2 to its funnel at t = 0.63 s: the metrics probe
    // copies its sums into the preallocated fold of "up to the violation" at that tick, and
    // the clamped law goes on to the end.
    let cfg = common::load("delay1-step", &["sim.t_end=2"]);
    let (n, outcome, count) = common::run_allocations(&cfg);
    assert_eq!(outcome.status, ppc_sim::RunStatus::FunnelViolated);
    assert!(outcome.clamped && outcome.t_stop == 2.0);
    assert!(outcome.violation.is_some_and(|v| v.t < 1.0));
    assert_eq!(n, 0, "the run allocated");
    assert_eq!(count, 20_001);
}
