//! The controller and observer components against the law-level code they wrap (bit for bit),
//! their lifecycle, every status and its C record, and configuration errors (every problem
//! reported, every field path documented).

mod common;

use common::*;
use ppc_control::status::code;
use ppc_control::{
    ChenGain, ChenObserver, CommandHistory, ControlInput, ControllerComponent,
    ControllerComponentConfig, FIELD_PATHS, Funnel, LawConfig, LawFactory, Measurement, ModelBased,
    ModelBasedLaw, Observer, ObserverComponent, ObserverComponentConfig, ObserverLaw,
    ObserverUpdateStatus, OnViolation, Ppc, Sinusoids, StaGains, Stage, StatusRecord,
    SuperTwistingObserver, UpdateStatus, UserLaw, Violation,
};
use ppc_dynamics::Model;

const DT: f64 = 1e-4;

/// The stamp of a measurement at `t` under a time-varying state delay (Delay 3's shape,
/// at most 0.008 s).
fn stamp_at(t: f64) -> f64 {
    t - 0.004 * (1.0 + (std::f64::consts::PI * t).sin())
}

#[test]
fn the_component_is_the_reference_plus_the_law_bit_for_bit() {
    // For every kind: the component's command equals the law-level step on the reference
    // sampled at the law's reference_time, with the same stamps (the proposed PPC samples it
    // at the stamp, the others at t).
    for (name, law) in laws() {
        let mut c = controller(law.clone());
        c.activate();
        let reference = paper_reference();
        let mut manual = match law {
            LawConfig::Ppc(p) => ppc_control::Controller::Ppc(Ppc::new(p, 0.008, 1e-4).unwrap()),
            LawConfig::ModelBased { law, kp, kd, model } => {
                ppc_control::Controller::ModelBased(ModelBased::new(law, kp, kd, model).unwrap())
            }
            LawConfig::User(_) => unreachable!("laws() lists the built-in laws"),
        };
        // The command history as the component keeps it: advanced to t before the step, the
        // command held in it after.
        let mut history = match manual.history_window() {
            Some(w) => CommandHistory::new(2, 0.008 + w, 1e-4).unwrap(),
            None => CommandHistory::none(),
        };
        let mut u = [0.0; 2];
        let (mut r, mut rd, mut rdd) = ([0.0; 2], [0.0; 2], [0.0; 2]);
        for k in 0..5000usize {
            let t = k as f64 * DT;
            let stamp = stamp_at(t);
            let (q, qd) = state(2, k);
            let st = c.update(
                t,
                &Measurement {
                    stamp,
                    q: &q,
                    qd: &qd,
                },
            );
            assert_eq!(st, UpdateStatus::Ok, "{name} k {k}");
            let tr = manual.reference_time(t, stamp);
            reference.derivatives(tr, &mut r, &mut rd, &mut rdd);
            let input = ControlInput {
                t,
                stamp,
                q: &q,
                qd: &qd,
                q_ref: &r,
                qd_ref: &rd,
                qdd_ref: &rdd,
            };
            history.advance(t).unwrap();
            assert!(manual.step(&input, &mut history, &mut u).wrote_output());
            history.hold(t, &u);
            assert_eq!(c.command(), &u, "{name} k {k}");
            let s = c.reference_sample();
            assert_eq!((s.t, s.q), (tr, &r[..]));
            let model_based = name == "pd_gravity" || name == "computed_torque";
            assert_eq!(s.derivatives, model_based);
            if model_based {
                assert_eq!((s.qd, s.qdd), (&rd[..], &rdd[..]));
            } else {
                assert_eq!(
                    (s.qd, s.qdd),
                    (&[0.0; 2][..], &[0.0; 2][..]),
                    "unused by PPC"
                );
            }
            assert_eq!(Some(c.diagnostics()), manual.diagnostics(), "{name} k {k}");
        }
        let expected_tr = if name == "ppc" {
            stamp_at(0.4999)
        } else {
            0.4999
        };
        assert_eq!(c.reference_sample().t, expected_tr, "{name}");
        assert_eq!(c.last_update(), Some((0.4999, stamp_at(0.4999))));
    }
}

/// Drives `c` over `steps` steps from `k0`, returning the commands.
fn drive(c: &mut ControllerComponent, k0: usize, steps: usize) -> Vec<[f64; 2]> {
    (k0..k0 + steps)
        .map(|k| {
            let t = k as f64 * DT;
            let (q, qd) = state(2, k);
            let stamp = stamp_at(t);
            assert!(
                c.update(
                    t,
                    &Measurement {
                        stamp,
                        q: &q,
                        qd: &qd
                    }
                )
                .wrote_command()
            );
            [c.command()[0], c.command()[1]]
        })
        .collect()
}

#[test]
fn activate_and_reset_restart_from_the_pre_history() {
    for (name, law) in laws() {
        let mut fresh = controller(law.clone());
        fresh.activate();
        let want = drive(&mut fresh, 0, 300);
        let mut c = controller(law);
        assert!(!c.is_active());
        assert_eq!(c.command(), &[0.0; 2]);
        c.activate();
        drive(&mut c, 0, 1000);
        // A fault: the measurement goes NaN; the command is held.
        let held = c.command().to_vec();
        let st = c.update(
            0.2,
            &Measurement {
                stamp: 0.2,
                q: &[f64::NAN, 0.0],
                qd: &[0.0; 2],
            },
        );
        assert!(
            matches!(st, UpdateStatus::NonFiniteMeasurement { joint: 0, value } if value.is_nan())
        );
        assert_eq!(st.record().code, code::NON_FINITE_MEASUREMENT);
        assert_eq!(c.command(), &held[..]);
        // Deactivated: updates are refused, the command is held.
        c.deactivate();
        let (q, qd) = state(2, 0);
        let m = Measurement {
            stamp: 0.3,
            q: &q,
            qd: &qd,
        };
        assert_eq!(c.update(0.3, &m), UpdateStatus::NotActive);
        assert_eq!(c.command(), &held[..]);
        // Re-activated: zero command, no past output, time may start over.
        c.activate();
        assert_eq!(c.command(), &[0.0; 2]);
        assert_eq!(drive(&mut c, 0, 300), want, "{name}: re-activation");
        // Reset: the just-configured state.
        c.reset();
        assert!(!c.is_active());
        assert_eq!(c.command(), &[0.0; 2]);
        assert_eq!(c.reference_sample().q, &[0.0; 2]);
        assert!(c.diagnostics().z.iter().all(|&z| z == 0.0));
        assert_eq!(c.update(0.0, &m), UpdateStatus::NotActive);
        c.activate();
        assert_eq!(drive(&mut c, 0, 300), want, "{name}: reset + activate");
    }
}

#[test]
fn every_refused_update_is_a_status_with_its_record_and_holds_the_command() {
    let mut c = controller(LawConfig::Ppc(paper_law()));
    let (q, qd) = ([0.0; 2], [0.0; 2]);
    let m = |stamp| Measurement {
        stamp,
        q: &q,
        qd: &qd,
    };
    let rec = |code, joint, stage, value| StatusRecord {
        code,
        joint,
        stage,
        value,
    };
    assert_eq!(
        c.update(0.0, &m(0.0)).record(),
        rec(code::NOT_ACTIVE, -1, 0, 0.0)
    );
    c.activate();
    assert_eq!(c.update(0.0, &m(-0.008)), UpdateStatus::Ok);
    let held = c.command().to_vec();
    let cases: Vec<(f64, Measurement<'_>, UpdateStatus, StatusRecord)> = vec![
        (
            0.001,
            Measurement {
                stamp: 0.0,
                q: &[0.0],
                qd: &qd,
            },
            UpdateStatus::WrongLength {
                got: 1,
                expected: 2,
            },
            rec(code::WRONG_LENGTH, -1, 0, 1.0),
        ),
        (
            f64::NAN,
            m(0.0),
            UpdateStatus::NonFiniteTime { value: f64::NAN },
            rec(code::NON_FINITE_TIME, -1, 0, f64::NAN),
        ),
        (
            0.001,
            m(f64::INFINITY),
            UpdateStatus::NonFiniteTime {
                value: f64::INFINITY,
            },
            rec(code::NON_FINITE_TIME, -1, 0, f64::INFINITY),
        ),
        (
            0.0,
            m(-0.008),
            UpdateStatus::TimeNotIncreasing {
                t: 0.0,
                previous: 0.0,
            },
            rec(code::TIME_NOT_INCREASING, -1, 0, 0.0),
        ),
        (
            0.001,
            m(-0.009),
            UpdateStatus::StampBackwards {
                stamp: -0.009,
                previous: -0.008,
            },
            rec(code::STAMP_BACKWARDS, -1, 0, -0.009 - -0.008),
        ),
        (
            0.001,
            m(0.0015),
            UpdateStatus::StampInFuture {
                stamp: 0.0015,
                t: 0.001,
            },
            rec(code::STAMP_IN_FUTURE, -1, 0, 0.0015 - 0.001),
        ),
        (
            0.02,
            m(0.0),
            UpdateStatus::StampTooOld {
                tau_s: 0.02,
                max: 0.008,
            },
            rec(code::STAMP_TOO_OLD, -1, 0, 0.02),
        ),
        (
            0.001,
            Measurement {
                stamp: 0.0,
                q: &q,
                qd: &[0.0, f64::NEG_INFINITY],
            },
            UpdateStatus::NonFiniteMeasurement {
                joint: 1,
                value: f64::NEG_INFINITY,
            },
            rec(code::NON_FINITE_MEASUREMENT, 1, 0, f64::NEG_INFINITY),
        ),
    ];
    for (t, meas, want, want_rec) in cases {
        let st = c.update(t, &meas);
        assert!(
            format!("{st:?}") == format!("{want:?}"),
            "{st:?} vs {want:?}"
        );
        let r = st.record();
        assert_eq!(
            (r.code, r.joint, r.stage),
            (want_rec.code, want_rec.joint, want_rec.stage)
        );
        assert!(r.value == want_rec.value || (r.value.is_nan() && want_rec.value.is_nan()));
        assert!(!r.is_ok() && !st.wrote_command());
        assert_eq!(c.command(), &held[..], "{st:?} must hold the command");
    }
    // None of the refused updates moved the time: the next good one is accepted.
    assert_eq!(c.update(0.001, &m(-0.007)), UpdateStatus::Ok);
    // A stamp slightly after t is accepted within the tolerance, not beyond.
    let mut tolerant = ControllerComponent::configure(ControllerComponentConfig {
        law: LawConfig::Ppc(paper_law()),
        reference: paper_reference(),
        max_state_delay: 0.008,
        min_period: 1e-4,
        stamp_tolerance: 1e-3,
    })
    .unwrap();
    tolerant.activate();
    assert_eq!(tolerant.update(0.0, &m(0.0009)), UpdateStatus::Ok);
    assert!(matches!(
        tolerant.update(0.001, &m(0.0021)),
        UpdateStatus::StampInFuture { .. }
    ));
}

#[test]
fn funnel_statuses_carry_joint_stage_and_value() {
    let mut c = controller(LawConfig::Ppc(paper_law()));
    c.activate();
    // Joint 2 starts 2.5 rad off a reference near pi/12: outside lambda_21(-0.008) = 2.047.
    let st = c.update(
        0.0,
        &Measurement {
            stamp: -0.008,
            q: &[0.0, 2.5 + 0.2617],
            qd: &[0.0; 2],
        },
    );
    let UpdateStatus::FunnelLeft(v) = st else {
        panic!("{st:?}");
    };
    assert_eq!((v.joint, v.stage), (1, Stage::Position));
    let r = st.record();
    assert_eq!(
        (r.code, r.joint, r.stage, r.value),
        (code::FUNNEL_LEFT, 1, 1, v.value)
    );
    assert_eq!(r.name(), "FUNNEL_LEFT");
    assert_eq!(c.command(), &[0.0; 2], "held (zero after activation)");
    assert_eq!(c.diagnostics().z[1], v.value, "the unclamped z is shown");
    // Under the clamp policy the same measurement gives a command and a Clamped status.
    let mut law = paper_law();
    law.on_violation = OnViolation::Clamp;
    let mut c = controller(LawConfig::Ppc(law));
    c.activate();
    let st = c.update(
        0.0,
        &Measurement {
            stamp: -0.008,
            q: &[0.0, 2.5 + 0.2617],
            qd: &[0.0; 2],
        },
    );
    assert!(matches!(
        st,
        UpdateStatus::Clamped(Violation {
            joint: 1,
            stage: Stage::Position,
            ..
        })
    ));
    let r = st.record();
    assert_eq!((r.code, r.joint, r.stage), (code::CLAMPED, 1, 1));
    assert!(r.is_ok() && st.wrote_command());
    assert!(c.command().iter().all(|u| u.is_finite() && *u != 0.0));
}

#[test]
fn history_and_non_finite_results_are_statuses() {
    // min_period 10x the real spacing: the output history is 10x too short and the integral
    // window's start is evicted once the history has filled.
    let mut c = ControllerComponent::configure(ControllerComponentConfig {
        law: LawConfig::Ppc(paper_law()),
        reference: paper_reference(),
        max_state_delay: 0.008,
        min_period: 1e-3,
        stamp_tolerance: 0.0,
    })
    .unwrap();
    c.activate();
    let mut first_failure = None;
    for k in 0..400usize {
        let t = k as f64 * DT;
        let (q, qd) = state(2, k);
        let st = c.update(
            t,
            &Measurement {
                stamp: t - 0.008,
                q: &q,
                qd: &qd,
            },
        );
        if st != UpdateStatus::Ok {
            first_failure = Some((k, st));
            break;
        }
    }
    let (k, st) = first_failure.expect("the short history must fail");
    // Capacity ceil(23 (1 + 1e-12)) + 2 = 26 instants; the window starts 0.023 s back, 230
    // updates of 1e-4 s: the 27th update (k = 26) evicts the first instant while its window
    // still starts before it.
    assert_eq!(k, 26, "{st:?}");
    let UpdateStatus::History(e) = st else {
        panic!("{st:?}")
    };
    let r = st.record();
    assert_eq!(r.code, code::HISTORY);
    assert!(
        matches!(e, ppc_control::DelayLineError::Evicted { requested, .. } if requested == r.value)
    );
    // A reference evaluated at an absurd time is not finite: a status, not a NaN command.
    // (A 1 Hz reference at t = 1e308: 2 pi t overflows and sin(inf) is NaN.)
    let mut c = ControllerComponent::configure(ControllerComponentConfig {
        law: LawConfig::ModelBased {
            law: ModelBasedLaw::PdGravity,
            kp: vec![1.0; 2],
            kd: vec![1.0; 2],
            model: two_link(),
        },
        reference: Sinusoids::new(vec![0.1; 2], vec![1.0; 2], vec![0.0; 2], vec![0.0; 2]),
        ..base()
    })
    .unwrap();
    c.activate();
    let t = 1e308;
    let st = c.update(
        t,
        &Measurement {
            stamp: t,
            q: &[0.0; 2],
            qd: &[0.0; 2],
        },
    );
    assert_eq!(st, UpdateStatus::NonFiniteResult);
    assert_eq!(st.record().code, code::NON_FINITE_RESULT);
    assert_eq!(c.command(), &[0.0; 2]);
}

/// A broken configuration and the paths (with joints) it must report.
type Case = (
    ControllerComponentConfig,
    Vec<(&'static str, Option<usize>)>,
);

fn base() -> ControllerComponentConfig {
    ControllerComponentConfig {
        law: LawConfig::Ppc(paper_law()),
        reference: paper_reference(),
        max_state_delay: 0.008,
        min_period: 1e-4,
        stamp_tolerance: 0.0,
    }
}

#[test]
fn configuration_reports_every_problem_with_a_documented_path() {
    let mut cases: Vec<Case> = Vec::new();
    // Everything wrong at once in a PPC configuration.
    let mut law = paper_law();
    law.k_position[0] = -1.0;
    law.k_velocity = vec![1.0];
    law.position_funnel[1] = Funnel {
        start: f64::INFINITY,
        end: 0.05,
        rate: 0.0,
    };
    law.velocity_funnel[0] = Funnel {
        start: 1.0,
        end: 2.0,
        rate: 2.0,
    };
    law.velocity_funnel[1].end = -1.0;
    law.sign = 0.0;
    law.input_delay_bound = f64::NAN;
    cases.push((
        ControllerComponentConfig {
            law: LawConfig::Ppc(law),
            reference: Sinusoids::new(
                vec![1.0, f64::NAN],
                vec![1e308, 0.1],
                vec![0.0, f64::INFINITY],
                vec![0.0],
            ),
            max_state_delay: -1.0,
            min_period: 0.0,
            stamp_tolerance: f64::NAN,
        },
        vec![
            ("k_position", Some(0)),
            ("k_velocity", None),
            ("position_funnel.start", Some(1)),
            ("position_funnel.rate", Some(1)),
            ("velocity_funnel.start", Some(0)),
            ("velocity_funnel.end", Some(1)),
            ("sign", None),
            ("input_delay_bound", None),
            ("max_state_delay", None),
            ("min_period", None),
            ("reference.amplitude", Some(1)),
            ("reference.frequency_hz", Some(0)),
            ("reference.phase", Some(1)),
            ("reference.offset", None),
            ("stamp_tolerance", None),
        ],
    ));
    let mut law = paper_law();
    law.position_funnel.pop();
    law.velocity_funnel[0].rate = f64::NAN;
    law.position_funnel[0].end = 0.0;
    cases.push((
        ControllerComponentConfig {
            law: LawConfig::Ppc(law),
            ..base()
        },
        vec![("position_funnel", None), ("velocity_funnel.rate", Some(0))],
    ));
    let mut law = paper_law();
    law.velocity_funnel.push(VEL);
    cases.push((
        ControllerComponentConfig {
            law: LawConfig::Ppc(law),
            ..base()
        },
        vec![("velocity_funnel", None)],
    ));
    let mut law = paper_law();
    law.position_funnel[0].end = f64::NAN;
    cases.push((
        ControllerComponentConfig {
            law: LawConfig::Ppc(law),
            ..base()
        },
        vec![("position_funnel.end", Some(0))],
    ));
    // A clamp at 1 would not bound the command (checked under either policy).
    let mut law = paper_law();
    law.on_violation = OnViolation::Clamp;
    law.clamp_at = 1.0;
    cases.push((
        ControllerComponentConfig {
            law: LawConfig::Ppc(law),
            ..base()
        },
        vec![("clamp_at", None)],
    ));
    // Model-based: gains and the timing, which the component checks for every law.
    cases.push((
        ControllerComponentConfig {
            law: LawConfig::ModelBased {
                law: ModelBasedLaw::ComputedTorque,
                kp: vec![1.0, 0.0],
                kd: vec![1.0],
                model: two_link(),
            },
            max_state_delay: f64::INFINITY,
            min_period: -1.0,
            ..base()
        },
        vec![
            ("kp", Some(1)),
            ("kd", None),
            ("max_state_delay", None),
            ("min_period", None),
        ],
    ));
    // A user's law whose factory refuses its parameters: one problem at `law`, with the
    // factory's message.
    cases.push((
        ControllerComponentConfig {
            law: LawConfig::User(UserLaw {
                factory: LawFactory::from_fn("refusing", |_| Err("gain k is missing".into())),
                dof: 2,
                input_delay_bound: 0.015,
                position_funnel: vec![POS; 2],
                velocity_funnel: vec![VEL; 2],
                nominal: None,
                params: String::new(),
            }),
            ..base()
        },
        vec![("law", None)],
    ));
    let mut seen = std::collections::BTreeSet::new();
    for (i, (config, want)) in cases.into_iter().enumerate() {
        let e = ControllerComponent::configure(config).unwrap_err();
        for (path, joint) in &want {
            assert!(
                e.has(path, *joint),
                "case {i}: {path} {joint:?} missing in\n{e}"
            );
        }
        assert_eq!(e.errors().len(), want.len(), "case {i}:\n{e}");
        for err in e.errors() {
            assert!(FIELD_PATHS.contains(&err.path), "{} undocumented", err.path);
            assert!(!err.why.is_empty() && !err.fix.is_empty(), "{err}");
            seen.insert(err.path);
        }
        // Display: one line per problem, 1-based joints.
        assert_eq!(e.to_string().lines().count(), want.len());
    }
    let e = ControllerComponent::configure(ControllerComponentConfig {
        reference: Sinusoids::new(vec![1.0; 2], vec![1e308, 0.0], vec![0.0; 2], vec![0.0; 2]),
        ..base()
    })
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "reference.frequency_hz[joint 1] = 1e308: makes 2 pi f, a 2 pi f or a (2 pi f)^2 \
         overflow (use a frequency of a physical trajectory (a few Hz))"
    );
    // Every controller path of FIELD_PATHS is reachable (the observer's are in the observer
    // test below).
    let controller_paths: Vec<_> = FIELD_PATHS
        .iter()
        .filter(|p| !p.starts_with("observer."))
        .copied()
        .collect();
    for p in &controller_paths {
        assert!(seen.contains(p), "no test reaches {p}");
    }
}

// ---------------------------------------------------------------------------------------
// The observer component.

/// Today's simulator sequence on the law level: at each step k, d_hat_k = estimate(x_k), then
/// advance(dt, x_k, F_k) with F_k = u - d_hat_k.
fn law_sequence(mut obs: Observer, n: usize, steps: usize, dt: f64) -> Vec<Vec<f64>> {
    let (q0, qd0) = state(n, 0);
    obs.reset(&q0, &qd0);
    let mut out = Vec::new();
    for k in 0..steps {
        let (q, qd) = state(n, k);
        let d_hat = obs.estimate(&q, &qd).to_vec();
        let f: Vec<f64> = (0..n).map(|i| torque(i, k) - d_hat[i]).collect();
        out.push(d_hat);
        assert_eq!(
            obs.advance(dt, &q, &qd, &f),
            ppc_control::ObserverStatus::Ok
        );
    }
    out
}

/// The applied command at step k (before subtracting d_hat).
fn torque(i: usize, k: usize) -> f64 {
    1.0 + 0.5 * i as f64 + 0.3 * (k as f64 * 1e-3).sin()
}

/// The same with the component: update(t_k, x_k, F_{k-1}).
fn component_sequence(
    obs: &mut ObserverComponent,
    n: usize,
    steps: usize,
    dt: f64,
) -> Vec<Vec<f64>> {
    let mut f = vec![0.0; n];
    let mut out = Vec::new();
    for k in 0..steps {
        let (q, qd) = state(n, k);
        let st = obs.update(k as f64 * dt, &q, &qd, &f);
        assert_eq!(st, ObserverUpdateStatus::Ok, "k {k}");
        let d_hat = obs.estimate().to_vec();
        f = (0..n).map(|i| torque(i, k) - d_hat[i]).collect();
        out.push(d_hat);
    }
    out
}

fn law_observer(law: &ObserverLaw) -> Observer {
    match law.clone() {
        ObserverLaw::None { dof } => Observer::none(dof),
        ObserverLaw::SuperTwisting { model, gains } => {
            Observer::SuperTwisting(SuperTwistingObserver::new(model, gains).unwrap())
        }
        ObserverLaw::Chen { model, gain } => {
            Observer::Chen(ChenObserver::new(model, gain).unwrap())
        }
    }
}

#[test]
fn the_observer_component_keeps_the_estimate_then_advance_arithmetic_bit_for_bit() {
    for model in [two_link(), Model::builtin("panda").unwrap()] {
        let n = model.dof();
        for (name, law) in observer_laws(&model) {
            let want = law_sequence(law_observer(&law), n, 3000, 1e-4);
            let mut obs = observer(law);
            obs.activate();
            let got = component_sequence(&mut obs, n, 3000, 1e-4);
            assert_eq!(got, want, "{name} on {n} joints");
            assert_eq!(got[0], vec![0.0; n], "{name}: d_hat(0) = 0");
            if name != "none" {
                assert!(got[2999].iter().any(|&d| d != 0.0), "{name} must move");
            }
        }
    }
}

#[test]
fn the_observer_checks_its_period_and_restarts_on_activation() {
    let (name, law) = observer_laws(&two_link()).remove(0);
    assert_eq!(name, "super_twisting");
    let mut obs = ObserverComponent::configure(ObserverComponentConfig {
        law: law.clone(),
        period: 1e-3,
        period_tolerance: 0.1,
    })
    .unwrap();
    let (q, qd) = state(2, 0);
    let f = [1.0, 2.0];
    assert_eq!(
        obs.update(0.0, &q, &qd, &f),
        ObserverUpdateStatus::NotActive
    );
    obs.activate();
    assert_eq!(obs.update(5.0, &q, &qd, &f), ObserverUpdateStatus::Ok);
    assert_eq!(obs.last_time(), Some(5.0));
    let d1 = obs.estimate().to_vec();
    // A jitter within 10 % of the period is accepted (and integrates over exactly T).
    let mut other = obs.clone();
    assert_eq!(obs.update(5.00105, &q, &qd, &f), ObserverUpdateStatus::Ok);
    assert_eq!(other.update(5.001, &q, &qd, &f), ObserverUpdateStatus::Ok);
    assert_eq!(
        obs.estimate(),
        other.estimate(),
        "the period, not t - t_last"
    );
    // A missed sample, a jump back, a repeat: statuses with the elapsed time.
    for t in [5.00305, 5.0, 5.00105] {
        let st = obs.update(t, &q, &qd, &f);
        let ObserverUpdateStatus::PeriodMismatch { elapsed, period } = st else {
            panic!("{t}: {st:?}")
        };
        assert_eq!((elapsed, period), (t - 5.00105, 1e-3));
        let r = st.record();
        assert_eq!(
            (r.code, r.joint, r.value),
            (code::PERIOD_MISMATCH, -1, elapsed)
        );
    }
    assert_eq!(obs.update(5.00205, &q, &qd, &f), ObserverUpdateStatus::Ok);
    // Re-activation: the next update initialises again (d_hat = 0), as a fresh component.
    obs.activate();
    assert_eq!(obs.estimate(), &[0.0; 2]);
    assert_eq!(obs.update(1.0, &q, &qd, &f), ObserverUpdateStatus::Ok);
    assert_eq!(obs.estimate(), &d1[..]);
    obs.reset();
    assert!(!obs.is_active());
    assert_eq!(obs.estimate(), &[0.0; 2]);
}

/// The arguments of one observer update: `(t, q, qd, applied torque)`.
type Update<'a> = (f64, &'a [f64], &'a [f64], &'a [f64]);

#[test]
fn a_failed_observer_update_leaves_the_whole_state_as_it_was() {
    // alpha_2 = f64::MAX with a velocity error of 0 on joint 1 and 2 on joint 2: joint 1's new
    // x2_hat is finite, joint 2's overflows. The law-level advance used to write joint 1
    // before failing on joint 2.
    let model = two_link();
    let gains = StaGains {
        alpha2: f64::MAX,
        ..StaGains::PAPER
    };
    let mut sta = SuperTwistingObserver::new(model.clone(), gains).unwrap();
    sta.reset(&[0.1, 0.2]);
    let before = (sta.velocity_estimate().to_vec(), sta.phi_hat().to_vec());
    let st = sta.advance(1e-4, &[0.3, -0.2], &[0.1, 2.2], &[1.0, 1.0]);
    assert_eq!(st, ppc_control::ObserverStatus::NonFinite);
    assert_eq!(
        (sta.velocity_estimate().to_vec(), sta.phi_hat().to_vec()),
        before
    );
    // With a velocity error of 0 on both joints the same step succeeds (so the failure above
    // was joint 2's alone).
    assert_eq!(
        sta.advance(1e-4, &[0.3, -0.2], &[0.1, 0.2], &[1.0, 1.0]),
        ppc_control::ObserverStatus::Ok
    );
    // The component: a failed update (any reason) changes nothing, so that the sequence that
    // follows is the one without the failed call.
    for (name, law) in observer_laws(&model) {
        let mut obs = observer(law);
        obs.activate();
        let mut reference = obs.clone();
        let (q, qd) = state(2, 0);
        let f = [0.5, 0.5];
        assert!(obs.update(0.0, &q, &qd, &f).is_ok());
        assert!(reference.update(0.0, &q, &qd, &f).is_ok());
        let (q1, qd1) = state(2, 1);
        let failures: [Update<'_>; 5] = [
            (1e-4, &q1, &qd1, &[0.0, f64::MAX]),
            (1e-4, &q1, &qd1, &[f64::NAN, 0.0]),
            (1e-4, &[0.0, f64::INFINITY], &qd1, &f),
            (1e-4, &q1, &qd1[..1], &f),
            (f64::NAN, &q1, &qd1, &f),
        ];
        let mut codes = Vec::new();
        for (t, q, qd, f) in failures {
            let st = obs.update(t, q, qd, f);
            codes.push(st.record().code);
        }
        // The no-observer accepts the huge torque (it ignores torques): its time moved on, so
        // the second call at the same time is a period mismatch.
        let (first, second) = if name == "none" {
            (code::OK, code::PERIOD_MISMATCH)
        } else {
            (code::NON_FINITE_RESULT, code::NON_FINITE_TORQUE)
        };
        assert_eq!(
            codes,
            [
                first,
                second,
                code::NON_FINITE_MEASUREMENT,
                code::WRONG_LENGTH,
                code::NON_FINITE_TIME
            ],
            "{name}"
        );
        if name == "none" {
            continue; // the no-observer accepted the huge torque: nothing to compare
        }
        for k in 1..50 {
            let (q, qd) = state(2, k);
            assert!(obs.update(k as f64 * 1e-4, &q, &qd, &f).is_ok());
            assert!(reference.update(k as f64 * 1e-4, &q, &qd, &f).is_ok());
            assert_eq!(obs.estimate(), reference.estimate(), "{name} k {k}");
        }
        let r = ObserverUpdateStatus::NonFiniteState { joint: 1 }.record();
        assert_eq!((r.code, r.joint), (code::NON_FINITE_RESULT, 1));
    }
}

#[test]
fn observer_configuration_reports_every_problem_with_a_documented_path() {
    let bad_gains = StaGains {
        alpha1: 0.0,
        alpha3: f64::NAN,
        beta: -1.0,
        ..StaGains::PAPER
    };
    let cases: Vec<(ObserverComponentConfig, Vec<&str>)> = vec![
        (
            ObserverComponentConfig {
                law: ObserverLaw::SuperTwisting {
                    model: two_link(),
                    gains: bad_gains,
                },
                period: 0.0,
                period_tolerance: 1.0,
            },
            vec![
                "observer.alpha1",
                "observer.alpha3",
                "observer.beta",
                "observer.period",
                "observer.period_tolerance",
            ],
        ),
        (
            ObserverComponentConfig {
                law: ObserverLaw::SuperTwisting {
                    model: two_link(),
                    gains: StaGains {
                        alpha2: 0.0,
                        alpha4: 0.0,
                        alpha5: f64::INFINITY,
                        ..StaGains::PAPER
                    },
                },
                period: 1e-4,
                period_tolerance: 0.0,
            },
            vec!["observer.alpha2", "observer.alpha4", "observer.alpha5"],
        ),
        (
            ObserverComponentConfig {
                law: ObserverLaw::Chen {
                    model: Model::builtin("panda").unwrap(),
                    gain: ChenGain::LowerTriangular(-5.0),
                },
                period: f64::NAN,
                period_tolerance: -0.1,
            },
            vec![
                "observer.c",
                "observer.y",
                "observer.period",
                "observer.period_tolerance",
            ],
        ),
        (
            ObserverComponentConfig {
                law: ObserverLaw::None { dof: 0 },
                period: 1e-4,
                period_tolerance: 0.0,
            },
            vec!["observer.dof"],
        ),
        (
            ObserverComponentConfig {
                law: ObserverLaw::None { dof: usize::MAX },
                period: 1e-4,
                period_tolerance: 0.0,
            },
            vec!["observer.dof"],
        ),
    ];
    let mut seen = std::collections::BTreeSet::new();
    for (config, want) in cases {
        let e = ObserverComponent::configure(config).unwrap_err();
        let got: Vec<_> = e.errors().iter().map(|e| e.path).collect();
        assert_eq!(got, want, "{e}");
        seen.extend(got);
    }
    for p in FIELD_PATHS.iter().filter(|p| p.starts_with("observer.")) {
        assert!(seen.contains(p), "no test reaches {p}");
    }
}
