//! The hand-written baseline of the whole-run benchmark (`benches/baseline.rs`) does the
//! simulator's arithmetic: after the 100k steps of the Delay-1 scenario its final state and
//! command are bit for bit the simulator's, so the benchmark compares equal work.

use crate::common;
#[path = "../../benches/baseline.rs"]
mod hand_written;

#[test]
fn the_hand_written_delay1_loop_ends_in_the_simulators_state_bit_for_bit() {
    let cfg = common::load("delay1", &[]);
    let mut sim = ppc_sim::Simulator::new(&cfg).unwrap();
    let outcome = sim.run(&mut [], None).unwrap();
    assert_eq!(outcome.status, ppc_sim::RunStatus::Completed);
    let setup = hand_written::Setup::delay1();
    assert_eq!(setup.steps as u64, cfg.steps());
    let (q, qd, u) = hand_written::run(&setup).expect("the loop stays in the funnel");
    assert_eq!(sim.q(), &q, "q(t_end)");
    assert_eq!(sim.qd(), &qd, "qd(t_end)");
    // The simulator's last tick (t_end) computes one more command than the loop: compare the
    // command after as many ticks as the loop has steps.
    let mut sim = ppc_sim::Simulator::new(&cfg).unwrap();
    for _ in 0..cfg.steps() {
        assert!(sim.tick(&mut []).is_none());
    }
    assert_eq!(
        sim.controller().command(),
        &u,
        "u at the last integrated step"
    );
    // A funnel exit stops the loop as it stops the simulator.
    let mut tight = setup;
    tight.k1 = [20.0, 2.5];
    assert!(hand_written::run(&tight).is_none());
}
