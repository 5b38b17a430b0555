//! Oracles for the controller and observers: SPEC golden values, the closed form of the
//! integral term, Remark 5 (the delay-free law), the baseline preset, funnel exits, and
//! observer convergence on a held robot.

use super::*;
use ppc_dynamics::{Model, TwoLinkParams};
use std::f64::consts::{FRAC_PI_2, PI};

const POS: Funnel = Funnel {
    start: 2.0,
    end: 0.05,
    rate: 3.0,
};
const VEL: Funnel = Funnel {
    start: 4.0,
    end: 2.0,
    rate: 2.0,
};

fn paper_config(taubar_u: f64) -> PpcConfig {
    PpcConfig::proposed(
        vec![2.0, 0.25],
        vec![25.0, 10.0],
        vec![POS; 2],
        vec![VEL; 2],
        taubar_u,
    )
}

/// The paper's PPC sized for state delays up to `max_state_delay` at steps of 1e-4 s or more.
fn paper_ppc(taubar_u: f64, max_state_delay: f64) -> Held {
    held(paper_config(taubar_u), max_state_delay, 1e-4)
}

/// A PPC with its command history, stepped as the component steps it: the history advanced
/// to `t`, the law's step, the output held in the history when one was written.
struct Held {
    ppc: Ppc,
    history: CommandHistory,
}

fn held(config: PpcConfig, max_state_delay: f64, min_period: f64) -> Held {
    let ppc = Ppc::new(config, max_state_delay, min_period).unwrap();
    let history = match ControlLaw::history_window(&ppc) {
        Some(w) => CommandHistory::new(ppc.dof(), max_state_delay + w, min_period).unwrap(),
        None => CommandHistory::none(),
    };
    Held { ppc, history }
}

impl Held {
    fn step(&mut self, x: &ControlInput<'_>, u: &mut [f64]) -> StepStatus {
        self.history.advance(x.t).unwrap();
        let st = self.ppc.step(x, &mut self.history, u);
        if st.wrote_output() {
            self.history.hold(x.t, u);
        }
        st
    }
}

impl std::ops::Deref for Held {
    type Target = Ppc;
    fn deref(&self) -> &Ppc {
        &self.ppc
    }
}

fn paper_reference(t: f64) -> [f64; 2] {
    let (a, w) = (PI / 12.0, 0.2 * PI);
    [a * (w * t).sin(), a * (w * t + FRAC_PI_2).sin()]
}

fn input<'a>(t: f64, stamp: f64, q: &'a [f64], qd: &'a [f64], r: &'a [f64]) -> ControlInput<'a> {
    ControlInput {
        t,
        stamp,
        q,
        qd,
        q_ref: r,
        qd_ref: &[0.0; 2],
        qdd_ref: &[0.0; 2],
    }
}

#[test]
fn spec_golden_values_at_t0_delay1() {
    let mut ppc = paper_ppc(0.015, 0.008);
    let stamp = 0.0 - 0.008;
    let r = paper_reference(ppc.reference_time(0.0, stamp));
    assert!(
        (r[0] - -0.001315942).abs() < 1e-8 && (r[1] - 0.261796080).abs() < 1e-8,
        "{r:?}"
    );
    let mut u = [0.0; 2];
    let st = ppc.step(&input(0.0, stamp, &[0.0; 2], &[0.0; 2], &r), &mut u);
    assert_eq!(st, StepStatus::Ok);
    let d = ppc.diagnostics();
    let close = |a: f64, b: f64| (a - b).abs() < 1e-8;
    assert!(close(d.position_bound[0], 2.047366120) && close(d.velocity_bound[1], 4.032257371));
    assert!(
        close(d.z[0], 0.000642749) && close(d.z[1], -0.127869695),
        "z {:?}",
        d.z
    );
    assert!(
        close(d.mu[0], -0.002570995) && close(d.mu[1], 0.064286765),
        "mu {:?}",
        d.mu
    );
    assert!(
        close(d.sigma[0], 0.000637607) && close(d.sigma[1], -0.015943121),
        "sigma {:?}",
        d.sigma
    );
    assert!(
        close(u[0], -0.015812660) && close(u[1], 0.158209399),
        "u {u:?}"
    );
}

/// The delay-free low-complexity law written out directly (Remark 5), for comparison.
fn delay_free_law(t: f64, q: &[f64], qd: &[f64], r: &[f64], k1: &[f64], k2: &[f64]) -> Vec<f64> {
    (0..q.len())
        .map(|i| {
            let z = (q[i] - r[i]) / POS.value(t);
            let mu = -k1[i] * ((1.0 + z) / (1.0 - z)).ln();
            let l2 = VEL.value(t);
            let s = (qd[i] - mu) / l2;
            -2.0 * k2[i] * ((1.0 + s) / (1.0 - s)).ln() / (l2 * (1.0 - s * s))
        })
        .collect()
}

#[test]
fn zero_delay_reduces_to_the_delay_free_law_and_equals_bechlioulis_b1() {
    let mut proposed = paper_ppc(0.0, 0.0);
    let mut b1 = held(
        paper_config(0.0).bechlioulis(VelocityLaw::Scaled),
        0.0,
        1e-3,
    );
    let mut u = [0.0; 2];
    let mut ub = [0.0; 2];
    for k in 0..2000usize {
        let t = k as f64 * 1e-3;
        let r = paper_reference(t);
        let (l1, l2) = (POS.value(t), VEL.value(t));
        let q = [
            r[0] + 0.2 * l1 * (3.0 * t).sin(),
            r[1] - 0.15 * l1 * t.cos(),
        ];
        let qd = [0.3 * l2 * (3.0 * t).cos(), 0.2 * l2 * t.sin()];
        assert_eq!(
            proposed.step(&input(t, t, &q, &qd, &r), &mut u),
            StepStatus::Ok
        );
        assert_eq!(b1.step(&input(t, t, &q, &qd, &r), &mut ub), StepStatus::Ok);
        let want = delay_free_law(t, &q, &qd, &r, &[2.0, 0.25], &[25.0, 10.0]);
        for i in 0..2 {
            assert!(
                (u[i] - want[i]).abs() <= 1e-12 * (1.0 + want[i].abs()),
                "k {k}: {u:?} {want:?}"
            );
            assert_eq!(u[i], ub[i], "B1 must equal the proposed law at zero delay");
        }
        assert!(proposed.diagnostics().integral.iter().all(|&x| x == 0.0));
    }
}

#[test]
fn the_integral_is_the_exact_sum_of_the_held_outputs_and_enters_sigma() {
    // 0.3 s of steps 1 ms apart on a prescribed state: the integral must equal a direct sum
    // over the controller's own recorded outputs,
    // I(t) = sum_j u_j |[t_j, t_j+1) cap [theta_s - taubar_u, t]|,
    // and sigma must be (qd + I - mu) / lambda_2 with that I.
    let (dt, tau_s, taubar) = (1e-3, 0.0037, 0.015);
    let mut ppc = held(paper_config(taubar), tau_s, dt);
    let mut u = [0.0; 2];
    let mut past: Vec<(f64, [f64; 2])> = Vec::new();
    for k in 0..300usize {
        let t = k as f64 * dt;
        let stamp = t - tau_s;
        let q = [0.05 * (2.0 * t).sin(), 0.1 * t];
        let qd = [0.1 * (2.0 * t).cos(), 0.1];
        let r = paper_reference(stamp);
        assert_eq!(
            ppc.step(&input(t, stamp, &q, &qd, &r), &mut u),
            StepStatus::Ok
        );
        let a = stamp - taubar;
        let mut want = [0.0; 2];
        for (j, (tj, uj)) in past.iter().enumerate() {
            let tn = past.get(j + 1).map(|p| p.0).unwrap_or(t);
            let overlap = (tn.min(t) - tj.max(a)).max(0.0);
            for i in 0..2 {
                want[i] += uj[i] * overlap;
            }
        }
        let d = ppc.diagnostics();
        for i in 0..2 {
            assert!(
                (d.integral[i] - want[i]).abs() < 1e-12,
                "k {k} joint {i}: {} vs {}",
                d.integral[i],
                want[i]
            );
            let sigma = (qd[i] + want[i] - d.mu[i]) / VEL.value(stamp);
            assert!((d.sigma[i] - sigma).abs() < 1e-12, "k {k} joint {i}");
        }
        past.push((t, u));
    }
    assert!(
        ppc.diagnostics().integral[1].abs() > 1e-4,
        "the test must exercise a non-zero integral"
    );
}

#[test]
fn one_held_output_shifts_sigma_by_its_integral() {
    // Position stage at zero error (q = q_ref, so z = 0 and mu = 0): sigma = (qd + I) /
    // lambda_2. A first step at t0 = 0 outputs u0 (held from then on, u = 0 before); a second
    // step at t1 = 4 ms, whose window [theta_s - taubar_u, t1] = [-0.021, 0.004] covers
    // [0, t1], sees I = u0 * 0.004.
    let mut ppc = paper_ppc(0.015, 0.01);
    let mut u = [0.0; 2];
    let (q, qd) = ([0.0; 2], [0.5, -0.25]);
    let st = ppc.step(&input(0.0, -0.01, &q, &qd, &[0.0; 2]), &mut u);
    assert_eq!(st, StepStatus::Ok);
    let u0 = u;
    assert!(u0.iter().all(|&x| x.abs() > 0.1), "{u0:?}");
    let st = ppc.step(&input(0.004, -0.006, &q, &qd, &[0.0; 2]), &mut u);
    assert_eq!(st, StepStatus::Ok);
    let d = ppc.diagnostics();
    for i in 0..2 {
        assert!((d.integral[i] - u0[i] * 0.004).abs() < 1e-15);
        let want = (qd[i] + u0[i] * 0.004) / d.velocity_bound[i];
        assert!((d.sigma[i] - want).abs() < 1e-15);
    }
}

#[test]
fn leaving_the_funnel_is_a_status_with_joint_stage_and_value() {
    let mut ppc = paper_ppc(0.015, 0.0);
    let mut u = [7.0; 2];
    // Joint 2 position error 2.5 rad > lambda_21(0) = 2.
    let st = ppc.step(&input(0.0, 0.0, &[0.0, 2.5], &[0.0; 2], &[0.0; 2]), &mut u);
    match st {
        StepStatus::FunnelLeft(v) => {
            assert_eq!((v.joint, v.stage), (1, Stage::Position));
            assert!((v.value - 1.25).abs() < 1e-12);
        }
        other => panic!("expected FunnelLeft, got {other:?}"),
    }
    assert_eq!(u, [7.0; 2], "the output must not be written on a violation");
    // The diagnostics show this step up to the violation: joint 1 whole, joint 2's position
    // stage with the unclamped z = 2.5 / lambda_21(0); its velocity stage was not evaluated
    // (still the zeros of a fresh controller).
    let d = ppc.diagnostics().clone();
    assert_eq!((d.z[0], d.sigma[0], d.position_bound[0]), (0.0, 0.0, 2.0));
    assert_eq!((d.z[1], d.position_bound[1]), (1.25, 2.0));
    assert_eq!(
        (d.sigma[1], d.velocity_error[1], d.velocity_bound[1]),
        (0.0, 0.0, 0.0)
    );
    // Velocity stage: qd far outside lambda_2.
    let st = ppc.step(
        &input(0.001, 0.001, &[0.0; 2], &[9.0, 0.0], &[0.0; 2]),
        &mut u,
    );
    let v = match st {
        StepStatus::FunnelLeft(v) => v,
        other => panic!("expected FunnelLeft, got {other:?}"),
    };
    assert_eq!((v.joint, v.stage), (0, Stage::Velocity));
    // The violating joint's velocity stage is this step's, consistent with the status:
    // sigma = velocity_error / velocity_bound = the reported value; the later joint keeps the
    // previous step's values.
    let d2 = ppc.diagnostics();
    assert_eq!(d2.sigma[0], v.value);
    assert_eq!(d2.sigma[0], d2.velocity_error[0] / d2.velocity_bound[0]);
    assert_eq!(d2.velocity_bound[0], VEL.value(0.001));
    assert!(v.value > 1.0);
    assert_eq!(
        (d2.z[1], d2.position_bound[1]),
        (d.z[1], d.position_bound[1])
    );
    // NaN input is reported as such, not as a funnel exit.
    let st = ppc.step(
        &input(0.002, 0.002, &[f64::NAN, 0.0], &[0.0; 2], &[0.0; 2]),
        &mut u,
    );
    assert_eq!(st, StepStatus::NonFiniteInput);
    assert_eq!(
        ppc.step(&input(0.003, 0.003, &[0.0], &[0.0; 2], &[0.0; 2]), &mut u),
        StepStatus::BadInput
    );
}

#[test]
fn clamp_policy_computes_a_finite_output_and_flags_it() {
    let mut c = paper_config(0.0);
    c.on_violation = OnViolation::Clamp;
    let mut ppc = held(c, 0.0, 1e-3);
    let mut u = [0.0; 2];
    let st = ppc.step(&input(0.0, 0.0, &[3.0, 0.0], &[0.0; 2], &[0.0; 2]), &mut u);
    assert!(matches!(
        st,
        StepStatus::Clamped(Violation {
            joint: 0,
            stage: Stage::Position,
            ..
        })
    ));
    assert!(u.iter().all(|x| x.is_finite()));
    assert_eq!(ppc.diagnostics().z[0], DEFAULT_CLAMP_AT);
}

#[test]
fn the_clamp_holds_errors_at_clamp_at_and_bounds_the_command_by_its_formula() {
    // z_1 = 3 / lambda_11(0) = 1.5 (outside), sigma pushed far outside by qd: each held at c.
    // The command is then the law at sigma = c exactly: -2 k2 T(c) / (lambda_2 (1 - c^2)),
    // the bound of PpcConfig::clamp_at (lambda_2 = 4 at t = 0), and mu = -k1 T(c).
    for c in [0.5, DEFAULT_CLAMP_AT, 0.999] {
        let mut cfg = paper_config(0.0);
        cfg.on_violation = OnViolation::Clamp;
        cfg.clamp_at = c;
        let mut ppc = held(cfg, 0.0, 1e-3);
        let mut u = [0.0; 2];
        let st = ppc.step(
            &input(0.0, 0.0, &[3.0, 0.0], &[50.0, -50.0], &[0.0; 2]),
            &mut u,
        );
        let StepStatus::Clamped(v) = st else {
            panic!("{st:?}")
        };
        assert_eq!((v.joint, v.stage, v.value), (0, Stage::Position, 1.5));
        assert!(v.left_funnel());
        let d = ppc.diagnostics();
        let t = ((1.0 + c) / (1.0 - c)).ln();
        assert_eq!(d.z[0], c);
        assert!((d.mu[0] - -2.0 * t).abs() < 1e-12 * t);
        assert_eq!((d.sigma[0], d.sigma[1]), (c, -c));
        for (i, k2) in [25.0, 10.0].into_iter().enumerate() {
            let bound = 2.0 * k2 * t / (4.0 * (1.0 - c * c));
            assert!(
                (u[i].abs() - bound).abs() <= 1e-12 * bound,
                "{i}: {} {bound}",
                u[i]
            );
        }
    }
}

#[test]
fn a_clamp_below_one_is_not_a_funnel_exit_and_a_later_exit_is_the_one_reported() {
    let mut cfg = paper_config(0.0);
    cfg.on_violation = OnViolation::Clamp;
    cfg.clamp_at = 0.5;
    let mut ppc = held(cfg, 0.0, 1e-3);
    let mut u = [0.0; 2];
    // z_1 = 0.6 / 2 = 0.3 (inside), sigma_1 = 2.8 / 4 = 0.7 (clamped, inside the funnel).
    let st = ppc.step(
        &input(
            0.0,
            0.0,
            &[0.6, 0.0],
            &[2.8 - 2.0 * (1.3f64 / 0.7).ln(), 0.0],
            &[0.0; 2],
        ),
        &mut u,
    );
    let StepStatus::Clamped(v) = st else {
        panic!("{st:?}")
    };
    assert_eq!((v.joint, v.stage), (0, Stage::Velocity));
    assert!((v.value - 0.7).abs() < 1e-12 && !v.left_funnel());
    // The same, and joint 2's z = 2.4 / 2 = 1.2 leaves the funnel: that one is reported.
    let st = ppc.step(
        &input(0.001, 0.001, &[0.6, 2.4], &[0.0, 0.0], &[0.0; 2]),
        &mut u,
    );
    let StepStatus::Clamped(v) = st else {
        panic!("{st:?}")
    };
    assert_eq!((v.joint, v.stage), (1, Stage::Position));
    assert!(v.left_funnel());
    // Under the stop policy 0.7 is inside: no status but Ok.
    let mut ppc = held(paper_config(0.0), 0.0, 1e-3);
    let st = ppc.step(
        &input(
            0.0,
            0.0,
            &[0.6, 0.0],
            &[2.8 - 2.0 * (1.3f64 / 0.7).ln(), 0.0],
            &[0.0; 2],
        ),
        &mut u,
    );
    assert_eq!(st, StepStatus::Ok);
}

#[test]
fn the_default_clamp_is_the_largest_gain_a_10_khz_loop_follows() {
    // The criterion of DEFAULT_CLAMP_AT: the scaled law's local gain at the edge,
    // K_i(c) = 4 k_i2 (1 + c T(c)) / (lambda_i2,min^2 (1 - c^2)^2), keeps the sampled velocity
    // loop e_{k+1} = (I - h M^-1 K) e_k stable: h lambda_max(M^-1 K) <= 2, at the paper's
    // gains, its arm at q = 0 and h = 1e-4 s. Bisection for the largest such c.
    let model = Model::two_link(TwoLinkParams::PAPER).unwrap();
    let mut data = model.new_data();
    // M^-1 (row-major) column by column: M^-1 e_j.
    let mut inv = [0.0; 4];
    for j in 0..2 {
        let mut e = [0.0; 2];
        e[j] = 1.0;
        let mut col = [0.0; 2];
        model.mass_solve(&mut data, &[0.0, 0.0], &e, &mut col);
        inv[j] = col[0];
        inv[2 + j] = col[1];
    }
    let h = 1e-4;
    let lambda_max = |c: f64| {
        let t = ((1.0 + c) / (1.0 - c)).ln();
        let k = [25.0, 10.0].map(|k2| 4.0 * k2 * (1.0 + c * t) / (4.0 * (1.0 - c * c).powi(2)));
        // M^-1 diag(k): its eigenvalues are real (similar to a symmetric matrix).
        let a = [inv[0] * k[0], inv[1] * k[1], inv[2] * k[0], inv[3] * k[1]];
        let (tr, dt) = (a[0] + a[3], a[0] * a[3] - a[1] * a[2]);
        (tr + (tr * tr - 4.0 * dt).sqrt()) / 2.0
    };
    let (mut lo, mut hi) = (0.0, 1.0 - 1e-12);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if h * lambda_max(mid) <= 2.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    assert!((0.9405..0.9415).contains(&lo), "c* = {lo}");
    // The default is c* rounded down to two digits.
    assert_eq!(DEFAULT_CLAMP_AT, (lo * 100.0).floor() / 100.0);
}

#[test]
fn plain_velocity_law_is_minus_k_t_sigma() {
    let mut c = paper_config(0.0);
    c.velocity_law = VelocityLaw::Plain;
    let mut ppc = held(c, 0.0, 1e-3);
    let mut u = [0.0; 2];
    ppc.step(&input(0.0, 0.0, &[0.0; 2], &[0.8, -0.4], &[0.0; 2]), &mut u);
    let s = ppc.diagnostics().sigma.clone();
    assert!((s[0] - 0.2).abs() < 1e-15 && (s[1] + 0.1).abs() < 1e-15);
    assert!((u[0] - -25.0 * (1.2f64 / 0.8).ln()).abs() < 1e-12);
    assert!((u[1] - -10.0 * (0.9f64 / 1.1).ln()).abs() < 1e-12);
}

#[test]
fn bad_parameters_are_refused_naming_every_field() {
    let mut c = paper_config(0.015);
    c.k_velocity[1] = 0.0;
    let e = Ppc::new(c, 0.0, 1e-4).unwrap_err();
    assert_eq!(e.errors().len(), 1, "{e}");
    assert_eq!((e.0[0].path, e.0[0].joint), ("k_velocity", Some(1)));
    let mut c = paper_config(0.015);
    c.position_funnel.pop();
    let e = Ppc::new(c, 0.0, 1e-4).unwrap_err();
    assert_eq!((e.0[0].path, e.0[0].value), ("position_funnel", 1.0));
    // Every problem at once: a negative taubar_u, a position funnel ending at 0, a NaN
    // velocity-funnel rate, a velocity funnel starting below its end, a sign of 0.5, a clamp
    // at 1 (no bound on the command), a NaN max_state_delay and a zero min_period.
    let mut c = paper_config(-0.1);
    c.position_funnel[0].end = 0.0;
    c.velocity_funnel[1].rate = f64::NAN;
    c.velocity_funnel[0].start = 1.0; // below end = 2
    c.sign = 0.5;
    c.clamp_at = 1.0;
    let e = Ppc::new(c, f64::NAN, 0.0).unwrap_err();
    for (path, joint) in [
        ("input_delay_bound", None),
        ("position_funnel.end", Some(0)),
        ("velocity_funnel.rate", Some(1)),
        ("velocity_funnel.start", Some(0)),
        ("sign", None),
        ("clamp_at", None),
        ("max_state_delay", None),
        ("min_period", None),
    ] {
        assert!(e.has(path, joint), "{path} {joint:?} missing in\n{e}");
    }
    assert_eq!(e.errors().len(), 8, "{e}");
    // clamp_at lies strictly inside (0, 1), whatever the policy.
    for bad in [0.0, -0.5, 1.0, 1.5, f64::NAN, f64::INFINITY] {
        let mut c = paper_config(0.015);
        c.clamp_at = bad;
        let e = Ppc::new(c, 0.0, 1e-4).unwrap_err();
        assert_eq!(e.errors().len(), 1, "{bad}: {e}");
        assert!(e.has("clamp_at", None), "{bad}: {e}");
    }
    for good in [1e-6, 0.5, 1.0 - f64::EPSILON] {
        let mut c = paper_config(0.015);
        c.clamp_at = good;
        assert!(Ppc::new(c, 0.0, 1e-4).is_ok(), "{good}");
    }
    assert!(e.errors().iter().all(|x| FIELD_PATHS.contains(&x.path)));
    // A history that would need more than 2^22 instants is refused at construction.
    let e = Ppc::new(paper_config(0.015), 10.0, 1e-7).unwrap_err();
    assert_eq!(e.0[0].path, "min_period", "{e}");
    // The history is sized from the timing contract: ceil(230 (1 + 1e-12)) + 2 instants for
    // (0.008 + 0.015) s of steps 1e-4 s apart.
    assert_eq!(paper_ppc(0.015, 0.008).history_capacity(), 233);
}

/// Holds the two-link arm near `q0` (qd near 0) with a stiff PD + gravity loop that ignores
/// `d_hat`, under a constant disturbance `d`; returns the observer error `d - d_hat` at every
/// step of `t_end` seconds, and `M(q0)`.
fn held_arm_observer_run(
    mut obs: Observer,
    d: [f64; 2],
    t_end: f64,
    dt: f64,
) -> (Vec<[f64; 2]>, [f64; 4]) {
    let model = Model::two_link(TwoLinkParams::PAPER).unwrap();
    let mut data = model.new_data();
    let q0 = [0.3, -0.4];
    let (mut q, mut qd) = (q0, [0.0, 0.0]);
    obs.reset(&q, &qd);
    let mut errors = Vec::new();
    let steps = (t_end / dt).round() as usize;
    for _ in 0..steps {
        let d_hat = obs.estimate(&q, &qd);
        errors.push([d[0] - d_hat[0], d[1] - d_hat[1]]);
        model.compute_gravity(&mut data, &q);
        // A stiff PD + gravity loop that does not use d_hat: the arm stays near q0.
        let f = [
            data.gravity[0] - 400.0 * (q[0] - q0[0]) - 40.0 * qd[0],
            data.gravity[1] - 400.0 * (q[1] - q0[1]) - 40.0 * qd[1],
        ];
        assert_eq!(obs.advance(dt, &q, &qd, &f), ObserverStatus::Ok);
        let a = model
            .forward_dynamics(&mut data, &q, &qd, &[f[0] + d[0], f[1] + d[1]])
            .to_vec();
        for i in 0..2 {
            qd[i] += dt * a[i];
            q[i] += dt * qd[i];
        }
    }
    model.compute_mass_matrix(&mut data, &q0);
    (
        errors,
        [data.mass[0], data.mass[1], data.mass[2], data.mass[3]],
    )
}

#[test]
fn super_twisting_observer_converges_to_a_constant_disturbance() {
    let model = Model::two_link(TwoLinkParams::PAPER).unwrap();
    let obs = Observer::SuperTwisting(SuperTwistingObserver::new(model, StaGains::PAPER).unwrap());
    let d = [0.5, 0.2];
    let (err, _) = held_arm_observer_run(obs, d, 40.0, 1e-4);
    let tail = &err[err.len() - 10_000..];
    let worst = tail
        .iter()
        .flat_map(|e| e.iter())
        .fold(0.0f64, |m, e| m.max(e.abs()));
    assert!(
        worst < 0.02,
        "STA observer error over the last second: {worst}"
    );
    assert!(err[0][0].abs() > 0.4, "starts from d_hat = 0");
}

#[test]
fn chen_observer_converges_at_the_rate_its_gain_predicts() {
    // Arm held at q0, qd ~ 0: d_hat' = c M^-1 (d - d_hat), so e(t) = exp(-c M^-1 t) e(0).
    let c = 5.0;
    let model = Model::two_link(TwoLinkParams::PAPER).unwrap();
    let obs = Observer::Chen(ChenObserver::new(model, ChenGain::Identity(c)).unwrap());
    let (d, dt, t_end) = ([0.5, 0.2], 1e-4, 1.0);
    let (err, m) = held_arm_observer_run(obs, d, t_end, dt);
    // exp(-c M^-1 t) for a 2x2 SPD M via the eigen-decomposition of A = c M^-1.
    let det = m[0] * m[3] - m[1] * m[2];
    let a = [
        c * m[3] / det,
        -c * m[1] / det,
        -c * m[2] / det,
        c * m[0] / det,
    ];
    let tr = a[0] + a[3];
    let disc = ((a[0] - a[3]).powi(2) + 4.0 * a[1] * a[2]).sqrt();
    let (l1, l2) = ((tr + disc) / 2.0, (tr - disc) / 2.0);
    let expm = |t: f64| {
        // Sylvester: exp(-A t) = (e1 (A - l2 I) - e2 (A - l1 I)) / (l1 - l2), e_k = exp(-l_k t)
        let (e1, e2) = ((-l1 * t).exp(), (-l2 * t).exp());
        let f = |x: f64, y: f64| (e1 * x - e2 * y) / (l1 - l2);
        [
            f(a[0] - l2, a[0] - l1),
            f(a[1], a[1]),
            f(a[2], a[2]),
            f(a[3] - l2, a[3] - l1),
        ]
    };
    for &t in &[0.1, 0.3, 0.6] {
        let k = (t / dt).round() as usize;
        let e = expm(t);
        let want = [e[0] * d[0] + e[1] * d[1], e[2] * d[0] + e[3] * d[1]];
        for i in 0..2 {
            assert!(
                (err[k][i] - want[i]).abs() < 2e-3 * d[0],
                "t {t} joint {i}: {} vs {}",
                err[k][i],
                want[i]
            );
        }
    }
    assert!(l2 > 0.0 && (err[(0.6 / dt) as usize][0]).abs() < 0.5 * d[0]);
}

#[test]
fn observer_sign_of_zero_is_zero() {
    assert_eq!(observer::sgn(0.0), 0.0);
    assert_eq!(observer::sgn(-0.0), 0.0);
    assert_eq!(observer::sgn(-2.0), -1.0);
}

#[test]
fn pd_gravity_matches_a_hand_computed_value() {
    // q = (0.1, -0.2), qd = (0.3, 0), q_ref = (0, 0), qd_ref = (0, 0.1): kp = (10, 20),
    // kd = (1, 2).
    let model = Model::two_link(TwoLinkParams::PAPER).unwrap();
    let mut c = ModelBased::new(
        ModelBasedLaw::PdGravity,
        vec![10.0, 20.0],
        vec![1.0, 2.0],
        model,
    )
    .unwrap();
    let mut u = [0.0; 2];
    let input = ControlInput {
        t: 0.0,
        stamp: 0.0,
        q: &[0.1, -0.2],
        qd: &[0.3, 0.0],
        q_ref: &[0.0, 0.0],
        qd_ref: &[0.0, 0.1],
        qdd_ref: &[0.0; 2],
    };
    assert_eq!(c.step(&input, &mut u), StepStatus::Ok);
    // G by hand: G2 = 0.5 * 0.5 * 9.81 * 0.2 cos(-0.1), G1 = 0.5 * 0.8 * 9.81 * 0.4 cos(0.1) + 0.5 * 9.81 * 0.4 cos(0.1) + G2
    let g2 = 0.4905 * (-0.1f64).cos();
    let g1 = (1.5696 + 1.962) * 0.1f64.cos() + g2;
    assert!((u[0] - (g1 - 1.0 - 0.3)).abs() < 1e-12, "{u:?}");
    assert!((u[1] - (g2 + 4.0 + 0.2)).abs() < 1e-12, "{u:?}");
}

#[test]
fn computed_torque_cancels_the_model_exactly() {
    // With the plant equal to the nominal model and zero error, u = M qdd_d + C qd + G: the
    // forward dynamics of u give back qdd_d.
    let model = Model::two_link(TwoLinkParams::PAPER).unwrap();
    let mut data = model.new_data();
    let mut c = ModelBased::new(
        ModelBasedLaw::ComputedTorque,
        vec![100.0; 2],
        vec![20.0; 2],
        model.clone(),
    )
    .unwrap();
    let (q, qd, qdd) = ([0.4, 0.9], [1.0, -0.5], [2.0, -3.0]);
    let mut u = [0.0; 2];
    let input = ControlInput {
        t: 0.0,
        stamp: 0.0,
        q: &q,
        qd: &qd,
        q_ref: &q,
        qd_ref: &qd,
        qdd_ref: &qdd,
    };
    assert_eq!(c.step(&input, &mut u), StepStatus::Ok);
    let a = model.forward_dynamics(&mut data, &q, &qd, &u);
    assert!(
        (a[0] - 2.0).abs() < 1e-12 && (a[1] + 3.0).abs() < 1e-12,
        "{a:?}"
    );
    // An error of 0.01 rad on joint 1 commands qdd = qdd_d - kp e: check via forward dynamics.
    let q_ref = [0.39, 0.9];
    let input = ControlInput {
        q_ref: &q_ref,
        ..input
    };
    assert_eq!(c.step(&input, &mut u), StepStatus::Ok);
    let a = model.forward_dynamics(&mut data, &q, &qd, &u);
    assert!(
        (a[0] - (2.0 - 100.0 * 0.01)).abs() < 1e-10 && (a[1] + 3.0).abs() < 1e-10,
        "{a:?}"
    );
}
