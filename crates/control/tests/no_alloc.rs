//! The components' real-time paths allocate nothing after configure: the controller's
//! `update` for every controller kind (on the paper's arm and on the 7-joint Panda), the
//! observer's `update` for every observer, each over 20k updates that include refused updates
//! (funnel left, a stale stamp, a NaN measurement, a period jump, ...) and re-activation,
//! deactivation and reset, under the counting allocator of `ppc-testkit`.

mod common;

use common::*;
use ppc_control::status::code;
use ppc_control::{
    LawConfig, Measurement, ModelBasedLaw, ObserverUpdateStatus, PpcConfig, VelocityLaw,
};
use ppc_dynamics::Model;
use ppc_testkit::{CountingAllocator, allocations_during, is_counting};

#[global_allocator]
static ALLOC: CountingAllocator = CountingAllocator;

#[test]
fn counting_allocator_is_installed() {
    assert!(is_counting());
}

/// Every controller kind for `model`'s joints.
fn kinds(model: &Model) -> Vec<(&'static str, LawConfig)> {
    let n = model.dof();
    let ppc = PpcConfig::proposed(
        vec![2.0; n],
        vec![25.0; n],
        vec![POS; n],
        vec![VEL; n],
        0.015,
    );
    vec![
        ("ppc", LawConfig::Ppc(ppc.clone())),
        (
            "bechlioulis",
            LawConfig::Ppc(ppc.bechlioulis(VelocityLaw::Scaled)),
        ),
        (
            "pd_gravity",
            LawConfig::ModelBased {
                law: ModelBasedLaw::PdGravity,
                kp: vec![100.0; n],
                kd: vec![20.0; n],
                model: model.clone(),
            },
        ),
        (
            "computed_torque",
            LawConfig::ModelBased {
                law: ModelBasedLaw::ComputedTorque,
                kp: vec![100.0; n],
                kd: vec![20.0; n],
                model: model.clone(),
            },
        ),
    ]
}

#[test]
fn controller_update_never_allocates_for_any_kind_faults_included() {
    for model in [two_link(), Model::builtin("panda").unwrap()] {
        let n = model.dof();
        for (name, law) in kinds(&model) {
            let mut c = controller(law);
            // Preallocated inputs (the measurement a real loop would receive).
            let states: Vec<_> = (0..20_000).map(|k| tracking_state(n, k)).collect();
            let far = vec![3.0; n];
            let nan = vec![f64::NAN; n];
            let mut statuses = [0usize; 16];
            let allocated = allocations_during(|| {
                c.activate();
                for (k, (q, qd)) in states.iter().enumerate() {
                    let t = k as f64 * 1e-4;
                    let stamp = t - 0.004 * (1.0 + (std::f64::consts::PI * t).sin());
                    let m = match k % 1000 {
                        // A position far outside the funnel (PPC kinds leave it).
                        500 => Measurement { stamp, q: &far, qd },
                        // A stale stamp (older than the previous one: refused as going
                        // backwards) and a NaN measurement.
                        600 => Measurement {
                            stamp: t - 0.5,
                            q,
                            qd,
                        },
                        700 => Measurement { stamp, q: &nan, qd },
                        _ => Measurement { stamp, q, qd },
                    };
                    let st = c.update(t, &m);
                    statuses[st.record().code as usize] += 1;
                    // Re-activation after a fault, a deactivation, a reset.
                    match k % 5000 {
                        501 => c.activate(),
                        2000 => c.deactivate(),
                        2001 => c.activate(),
                        4000 => {
                            c.reset();
                            c.activate();
                        }
                        _ => {}
                    }
                    std::hint::black_box(c.command());
                    std::hint::black_box(c.diagnostics());
                }
            });
            assert_eq!(allocated, 0, "{name} on {n} joints allocated");
            // The faults really happened, and most updates computed a command.
            assert!(statuses[0] > 19_000, "{name}: {statuses:?}");
            assert_eq!(statuses[code::STAMP_BACKWARDS as usize], 20);
            assert_eq!(statuses[code::NOT_ACTIVE as usize], 4);
            assert_eq!(statuses[code::NON_FINITE_MEASUREMENT as usize], 20);
            if name == "ppc" || name == "bechlioulis" {
                assert_eq!(
                    statuses[code::FUNNEL_LEFT as usize],
                    20,
                    "{name}: {statuses:?}"
                );
            }
        }
    }
}

#[test]
fn observer_update_never_allocates_for_any_observer_faults_included() {
    for model in [two_link(), Model::builtin("panda").unwrap()] {
        let n = model.dof();
        for (name, law) in observer_laws(&model) {
            let mut obs = observer(law);
            let states: Vec<_> = (0..20_000).map(|k| state(n, k)).collect();
            let mut f = vec![0.0; n];
            let bad = vec![f64::NAN; n];
            let mut ok = 0usize;
            let mut refused = 0usize;
            let allocated = allocations_during(|| {
                obs.activate();
                for (k, (q, qd)) in states.iter().enumerate() {
                    // A NaN torque now and then, and a skipped sample (a period jump).
                    let torque: &[f64] = if k % 997 == 10 { &bad } else { &f };
                    if k % 5000 == 4321 {
                        continue;
                    }
                    let st = obs.update(k as f64 * 1e-4, q, qd, torque);
                    if st == ObserverUpdateStatus::Ok {
                        ok += 1;
                    } else {
                        // The fallback of a real loop: restart the observer.
                        refused += 1;
                        obs.activate();
                    }
                    for (fi, d) in f.iter_mut().zip(obs.estimate()) {
                        *fi = 1.0 - d;
                    }
                    match k % 7000 {
                        3000 => obs.activate(),
                        6000 => {
                            obs.reset();
                            obs.activate();
                        }
                        6500 => obs.deactivate(),
                        _ => {}
                    }
                }
            });
            assert_eq!(allocated, 0, "{name} on {n} joints allocated");
            assert!(
                ok > 19_000 && refused > 20,
                "{name}: {ok} ok, {refused} refused"
            );
        }
    }
}
