//! The simulator's API as a binding drives it: probes passed to the tick, the stored outcome,
//! the cancellable run, the accessors, and the last row of a run that leaves the funnel.

use crate::common;
use std::sync::atomic::AtomicBool;

use ppc_sim::{
    CANCEL_CHECK_TICKS, Cancelled, MetricsProbe, Probe, Recorder, RunStatus, Simulator, TickView,
    simulate, trajectory_csv,
};

/// A probe that records the tick indices and times it was shown.
#[derive(Default)]
struct Seen {
    ticks: Vec<(u64, f64, bool)>,
}

impl Probe for Seen {
    fn observe(&mut self, v: &TickView<'_>) {
        self.ticks.push((v.k, v.t, v.last));
    }
}

#[test]
fn the_tick_shows_itself_to_every_probe_in_order_and_accessors_follow() {
    let cfg = common::load("delay1", &["sim.t_end=0.01"]);
    let mut sim = Simulator::new(&cfg).unwrap();
    assert_eq!((sim.step_index(), sim.time(), sim.steps()), (0, 0.0, 100));
    assert_eq!(sim.q(), cfg.q0());
    let (mut a, mut b) = (Seen::default(), Seen::default());
    for k in 0..100u64 {
        assert_eq!(sim.tick(&mut [&mut a, &mut b]), None);
        assert_eq!(sim.step_index(), k + 1);
        assert_eq!(sim.time(), sim.time_of(k + 1));
        let v = sim.view();
        assert_eq!((v.k, v.t, v.last), (k, sim.time_of(k), false));
        assert_eq!(v.u, sim.controller().command());
        assert_eq!(v.d_hat, sim.observer().estimate());
        assert_eq!(sim.q(), sim.plant().q());
    }
    let end = sim
        .tick(&mut [&mut a, &mut b])
        .expect("tick 100 ends the run");
    assert_eq!(end.status, RunStatus::Completed);
    assert_eq!((end.steps, end.t_stop), (100, 0.01));
    assert_eq!(a.ticks, b.ticks, "every probe sees every tick");
    assert_eq!(a.ticks.len(), 101);
    assert!(a.ticks.iter().enumerate().all(|(k, s)| s.0 == k as u64));
    assert_eq!(a.ticks[100], (100, 0.01, true));
    assert!(sim.is_finished());
    assert_eq!(sim.outcome(), Some(&end));
    // After the end: the stored outcome again, no probe called.
    assert_eq!(sim.tick(&mut [&mut a]), Some(end.clone()));
    assert_eq!(a.ticks.len(), 101);
}

#[test]
fn a_tick_after_a_divergence_returns_the_divergence() {
    // PD + gravity on the UR5 sampled at 1 ms with the Delay-1 delays diverges within 0.04 s.
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/robots/ur5.toml");
    let src = ppc_sim::Source::from_file(&path).unwrap().with_overrides(&[
        "controller.kind=pd_gravity".to_string(),
        "sim.control_period=0.001".to_string(),
        "sim.t_end=3".to_string(),
    ]);
    let cfg = ppc_sim::Config::load(&src).unwrap();
    let mut sim = Simulator::new(&cfg).unwrap();
    let mut seen = Seen::default();
    let end = sim.run(&mut [&mut seen], None).unwrap();
    assert_eq!(end.status, RunStatus::Diverged, "{end:?}");
    assert!(end.t_stop < 0.1 && end.message.is_some());
    for _ in 0..3 {
        let again = sim.tick(&mut [&mut seen]).unwrap();
        assert_eq!(again, end, "a finished run keeps its real outcome");
    }
    assert_eq!(sim.run(&mut [&mut seen], None), Ok(end.clone()));
    assert_eq!(seen.ticks.len() as u64, end.steps + 1);
    assert!(
        seen.ticks.last().unwrap().2,
        "the ending tick is marked last"
    );
}

#[test]
fn a_cancelled_run_stops_at_a_check_and_resumes_to_the_same_result() {
    let cfg = common::load("delay3", &["sim.t_end=2"]);
    let want = simulate(&cfg).unwrap();
    let mut sim = Simulator::new(&cfg).unwrap();
    let mut rec = Recorder::new(cfg.dof(), cfg.record_every(), cfg.steps());
    let mut metrics = MetricsProbe::new(cfg.dof());
    let cancel = AtomicBool::new(true);
    let r = sim.run(&mut [&mut rec, &mut metrics], Some(&cancel));
    assert_eq!(r, Err(Cancelled));
    assert_eq!(
        sim.step_index(),
        CANCEL_CHECK_TICKS,
        "stopped at the first check"
    );
    assert_eq!(metrics.count(), CANCEL_CHECK_TICKS);
    cancel.store(false, std::sync::atomic::Ordering::Relaxed);
    let outcome = sim
        .run(&mut [&mut rec, &mut metrics], Some(&cancel))
        .unwrap();
    assert_eq!(outcome, want.outcome);
    assert!(trajectory_csv(&rec) == trajectory_csv(&want.recorder));
    assert_eq!(metrics.joints(), want.metrics.joints);
}

#[test]
fn the_last_row_of_a_run_that_leaves_the_funnel_is_this_steps() {
    // k_11 = 20 under Delay 1 leaves the velocity funnel of joint 1 at t = 0.9668.
    let run = simulate(&common::load(
        "delay1",
        &["controller.k_position=[20, 2.5]"],
    ))
    .unwrap();
    let v = run
        .outcome
        .violation
        .expect("the run must leave the funnel");
    assert_eq!(v.stage, ppc_control::Stage::Velocity);
    let rec = &run.recorder;
    let last = rec.rows() - 1;
    let col = |name: &str| rec.column(name).unwrap()[last];
    assert_eq!(col("t"), v.t);
    // The violating joint's row is this step's: sigma = ev / bound2 = the reported value.
    let j = v.joint + 1;
    let (sigma, ev, bound2) = (
        col(&format!("sigma_{j}")),
        col(&format!("ev_{j}")),
        col(&format!("bound2_{j}")),
    );
    assert_eq!(sigma, v.value, "sigma_{j} is the violating value");
    assert_eq!(sigma, ev / bound2);
    assert!(sigma.abs() >= 1.0);
    assert_eq!(run.metrics.violation.as_ref().unwrap().value, sigma);
    // Every joint's velocity stage in the row is self-consistent (later joints hold the
    // previous step's, whole).
    for i in 1..=cfg_dof(&run) {
        let (s, e, b) = (
            col(&format!("sigma_{i}")),
            col(&format!("ev_{i}")),
            col(&format!("bound2_{i}")),
        );
        assert!(
            (s - e / b).abs() <= 1e-15 * s.abs().max(1.0),
            "joint {i}: {s} vs {}",
            e / b
        );
    }
}

fn cfg_dof(run: &ppc_sim::RunResult) -> usize {
    run.metrics.joints.len()
}
