//! The closed loop against the paper's theorem and against runs that must fail.

use crate::common;
use ppc_sim::{RunStatus, simulate};

#[test]
fn paper_delays_0_to_4_keep_the_true_error_inside_the_funnel() {
    // Theorem 1: |q_i(t) - q_di(t)| < lambda_i1(t) for all t, under each delay of Table 1.
    for name in ["delay0", "delay1", "delay2", "delay3", "delay4"] {
        let run = simulate(&common::load(name, &[])).unwrap();
        let m = &run.metrics;
        assert_eq!(
            m.status,
            ppc_sim::RunStatus::Completed,
            "{name}: {:?}",
            m.violation
        );
        assert_eq!(m.steps, 100_000);
        for (i, j) in m.joints.iter().enumerate() {
            assert!(
                j.max_error_over_bound < 1.0,
                "{name} joint {}: {}",
                i + 1,
                j.max_error_over_bound
            );
            assert_eq!(j.bound_exceeded_at, None);
            assert!(j.observer_rmse.is_some());
        }
    }
}

#[test]
fn a_far_too_large_position_gain_leaves_the_funnel_and_says_when() {
    // k_11 = 20 (10x the paper's) under Delay 1: the velocity stage saturates within a second.
    let run = simulate(&common::load(
        "delay1",
        &["controller.k_position=[20, 2.5]"],
    ))
    .unwrap();
    assert_eq!(run.outcome.status, RunStatus::FunnelViolated);
    let v = run.outcome.violation.unwrap();
    assert!(v.t > 0.1 && v.t < 2.0, "violation at {}", v.t);
    assert!(v.value.abs() >= 1.0);
    assert_eq!(run.metrics.status, ppc_sim::RunStatus::FunnelViolated);
    // The run stopped at the violation: fewer steps than planned, last row at that time.
    assert_eq!(run.metrics.t_stop, v.t);
    assert!(run.metrics.steps < 100_000);
    let rec = &run.recorder;
    assert_eq!(rec.row(rec.rows() - 1)[0], v.t);
}

#[test]
fn without_the_integral_term_delay_1_leaves_the_funnel() {
    // The delay compensation is what keeps Delay 1 inside: switching it off (the law then
    // uses x2(theta_s) as if current) breaks the velocity stage.
    let run = simulate(&common::load("delay1", &["controller.integral=false"])).unwrap();
    assert_eq!(run.outcome.status, RunStatus::FunnelViolated);
    let with = simulate(&common::load("delay1", &[])).unwrap();
    assert_eq!(with.outcome.status, RunStatus::Completed);
}

#[test]
fn clamp_policy_continues_past_the_violation_and_flags_the_run() {
    // Clamping keeps the law defined: the run goes on past the violation and ends as
    // "funnel_violated" (or, with a clamp_at close to 1, "diverged") rather than producing
    // NaN. The outcome is reported, never a panic (tests/clamp.rs: the bound on the command).
    let run = simulate(&common::load(
        "delay1",
        &[
            "controller.k_position=[20, 2.5]",
            "controller.on_violation=clamp",
            "sim.t_end=3",
        ],
    ))
    .unwrap();
    assert!(run.outcome.clamped);
    let v = run.outcome.violation.unwrap();
    assert!(
        run.outcome.t_stop > v.t,
        "the run must continue after the first clamp"
    );
    assert!(
        matches!(
            run.outcome.status,
            RunStatus::Diverged | RunStatus::FunnelViolated
        ),
        "{:?}",
        run.outcome.status
    );
    let rec = &run.recorder;
    assert!(
        (0..rec.rows()).all(|r| rec.row(r).iter().all(|x| x.is_finite())),
        "no NaN in the outputs"
    );
}

#[test]
fn the_command_reaches_the_robot_tau_u_later() {
    // Delay 1 with record_every = 1 and no observer: F(t) = u(t - 0.008), i.e. 80 rows later.
    let run = simulate(&common::load(
        "delay1",
        &["sim.t_end=0.5", "sim.record_every=1", "observer.kind=none"],
    ))
    .unwrap();
    let u = run.recorder.column("u_1").unwrap();
    let f = run.recorder.column("f_1").unwrap();
    for fk in f.iter().take(80) {
        assert_eq!(
            *fk, 0.0,
            "before the delay has passed the robot holds u = 0"
        );
    }
    for k in 80..u.len() {
        assert_eq!(f[k], u[k - 80], "row {k}");
    }
}

#[test]
fn the_controller_sees_the_state_tau_s_earlier() {
    // Delay 1: z_i(t) = (q_i(t - 0.008) - q_ref_i(t - 0.008)) / lambda_i1(t - 0.008).
    let run = simulate(&common::load(
        "delay1",
        &["sim.t_end=0.5", "sim.record_every=1"],
    ))
    .unwrap();
    let (q, r, z) = (
        run.recorder.column("q_2").unwrap(),
        run.recorder.column("q_ref_2").unwrap(),
        run.recorder.column("z_2").unwrap(),
    );
    let lambda = |t: f64| 1.95 * (-3.0 * t).exp() + 0.05;
    for k in 80..q.len() {
        let t = (k - 80) as f64 * 1e-4;
        let want = (q[k - 80] - r[k - 80]) / lambda(t);
        assert!((z[k] - want).abs() < 1e-12, "row {k}: {} vs {want}", z[k]);
    }
}

#[test]
fn a_sampled_controller_holds_its_output_for_one_period() {
    let run = simulate(&common::load(
        "delay1",
        &[
            "sim.t_end=0.2",
            "sim.record_every=1",
            "sim.control_period=0.002",
        ],
    ))
    .unwrap();
    let u = run.recorder.column("u_1").unwrap();
    for (k, w) in u.windows(2).enumerate() {
        let next = k + 1;
        if next % 20 != 0 {
            assert_eq!(
                w[0], w[1],
                "u changed between control instants at step {next}"
            );
        }
    }
    // and it does change at control instants
    assert!(
        (1..u.len() / 20)
            .filter(|&j| u[20 * j] != u[20 * j - 1])
            .count()
            > 5
    );
}

#[test]
fn the_same_scenario_twice_gives_bit_identical_outputs() {
    let cfg = common::load("delay3", &["sim.t_end=2"]);
    let a = ppc_sim::trajectory_csv(&simulate(&cfg).unwrap().recorder);
    let b = ppc_sim::trajectory_csv(&simulate(&cfg).unwrap().recorder);
    assert!(a.len() > 10_000);
    assert!(a == b, "trajectories differ");
}

#[test]
fn free_plant_conserves_energy() {
    // F = d = 0, g = 0: the plant's RK4 must conserve kinetic energy over 20 s to 1e-10.
    let cfg = common::load("delay0", &["robot.g=0"]);
    let mut plant = ppc_sim::RigidBodyPlant::new(cfg.robot().clone(), &[0.2, -0.5], &[1.5, -2.0]);
    let e0 = plant.energy();
    for _ in 0..200_000 {
        assert!(plant.step(1e-4, &[0.0, 0.0]));
    }
    let rel = (plant.energy() - e0).abs() / e0;
    assert!(rel < 1e-10, "relative energy drift {rel:e}");
}

#[test]
fn bechlioulis_b1_equals_the_proposed_law_without_delay() {
    let a = simulate(&common::load("delay0", &["sim.t_end=3"])).unwrap();
    let b = simulate(&common::load(
        "delay0",
        &[
            "sim.t_end=3",
            "controller.kind=bechlioulis",
            "controller.variant=b1",
        ],
    ))
    .unwrap();
    assert!(ppc_sim::trajectory_csv(&a.recorder) == ppc_sim::trajectory_csv(&b.recorder));
    // ...and differs from it under delay.
    let c = simulate(&common::load("delay1", &["sim.t_end=3"])).unwrap();
    let d = simulate(&common::load(
        "delay1",
        &["sim.t_end=3", "controller.kind=bechlioulis"],
    ))
    .unwrap();
    assert!(ppc_sim::trajectory_csv(&c.recorder) != ppc_sim::trajectory_csv(&d.recorder));
}

#[test]
fn model_based_yardsticks_track_without_delay() {
    for kind in ["pd_gravity", "computed_torque"] {
        let kind_set = format!("controller.kind={kind}");
        let run = simulate(&common::load("delay0", &[&kind_set])).unwrap();
        assert_eq!(run.metrics.status, ppc_sim::RunStatus::Completed, "{kind}");
        // Computed torque with the exact model: error decays like a critically damped system
        // from e(0) = -pi/12 on joint 2 and ends tiny; PD + gravity keeps a small lag.
        assert!(
            run.metrics.joints[1].final_abs_error < 0.01,
            "{kind}: {:?}",
            run.metrics.joints[1]
        );
        let diag_zero = run
            .recorder
            .column("z_1")
            .unwrap()
            .iter()
            .all(|&z| z == 0.0);
        assert!(diag_zero, "model-based laws have no normalised errors");
    }
}

#[test]
fn measurement_noise_is_seeded_and_reaches_only_the_controller() {
    let base = [
        "sim.t_end=1",
        "sim.record_every=1",
        "noise.position_std=1e-3",
        "noise.velocity_std=1e-3",
    ];
    let a = simulate(&common::load("delay1", &base)).unwrap();
    let b = simulate(&common::load("delay1", &base)).unwrap();
    assert!(
        ppc_sim::trajectory_csv(&a.recorder) == ppc_sim::trajectory_csv(&b.recorder),
        "same seed, same run"
    );
    let mut other = base.to_vec();
    other.push("noise.seed=9");
    let c = simulate(&common::load("delay1", &other)).unwrap();
    assert!(
        ppc_sim::trajectory_csv(&a.recorder) != ppc_sim::trajectory_csv(&c.recorder),
        "another seed, another run"
    );
    let clean = simulate(&common::load(
        "delay1",
        &["sim.t_end=1", "sim.record_every=1"],
    ))
    .unwrap();
    // The true state at t = 0 is the same; the controller's view (z) differs at once.
    assert_eq!(a.recorder.row(0)[1], clean.recorder.row(0)[1]);
    let (za, zc) = (
        a.recorder.column("z_1").unwrap(),
        clean.recorder.column("z_1").unwrap(),
    );
    assert!(za[0] != zc[0]);
    // ~1e-3 rad of noise on q relative to lambda_11(-0.008) = 2.047: |dz| ~ 5e-4.
    let dz = (za[0] - zc[0]).abs();
    assert!(dz > 1e-7 && dz < 5e-3, "{dz}");
}

#[test]
fn torque_noise_moves_the_plant() {
    let a = simulate(&common::load(
        "delay1",
        &["sim.t_end=1", "noise.torque_std=0.05"],
    ))
    .unwrap();
    let clean = simulate(&common::load("delay1", &["sim.t_end=1"])).unwrap();
    assert!(a.metrics.joints[0].rmse != clean.metrics.joints[0].rmse);
}

#[test]
fn a_sampled_observer_holds_its_estimate_for_one_period() {
    let run = simulate(&common::load(
        "delay1",
        &[
            "sim.t_end=0.5",
            "sim.record_every=1",
            "sim.control_period=0.005",
            "sim.sampled_observer=true",
        ],
    ))
    .unwrap();
    let d = run.recorder.column("d_hat_2").unwrap();
    for k in 1..d.len() {
        if k % 50 != 0 {
            assert_eq!(d[k], d[k - 1], "d_hat changed between instants at step {k}");
        }
    }
    assert!(
        (1..d.len() / 50)
            .filter(|&j| d[50 * j] != d[50 * j - 1])
            .count()
            > 5
    );
}

#[test]
fn the_two_link_fast_path_agrees_with_the_generic_rk4() {
    let cfg = common::load("delay1", &[]);
    let mut fast = ppc_sim::RigidBodyPlant::new(cfg.robot().clone(), &[0.2, -0.5], &[1.5, -2.0]);
    let mut slow = fast.clone();
    for k in 0..20_000 {
        let tau = [4.0 * (k as f64 * 1e-3).sin(), 0.3];
        assert!(fast.step(1e-4, &tau) && slow.step_slices(1e-4, &tau));
    }
    for i in 0..2 {
        assert!(
            (fast.q()[i] - slow.q()[i]).abs() < 1e-12
                && (fast.qd()[i] - slow.qd()[i]).abs() < 1e-12
        );
    }
}
