//! Configurations shared by the component tests.
#![allow(dead_code)]

use std::f64::consts::{FRAC_PI_2, PI};

use ppc_control::{
    ChenGain, ControllerComponent, ControllerComponentConfig, Funnel, LawConfig, ModelBasedLaw,
    ObserverComponent, ObserverComponentConfig, ObserverLaw, PpcConfig, Sinusoids, StaGains,
    VelocityLaw,
};
use ppc_dynamics::{Model, TwoLinkParams};

pub const POS: Funnel = Funnel {
    start: 2.0,
    end: 0.05,
    rate: 3.0,
};
pub const VEL: Funnel = Funnel {
    start: 4.0,
    end: 2.0,
    rate: 2.0,
};

/// The paper's PPC law (SPEC section 3), `taubar_u = 0.015`.
pub fn paper_law() -> PpcConfig {
    PpcConfig::proposed(
        vec![2.0, 0.25],
        vec![25.0, 10.0],
        vec![POS; 2],
        vec![VEL; 2],
        0.015,
    )
}

/// The paper's reference `(pi/12) (sin(0.2 pi t), sin(0.2 pi t + pi/2))`.
pub fn paper_reference() -> Sinusoids {
    Sinusoids::new(
        vec![PI / 12.0; 2],
        vec![0.1; 2],
        vec![0.0, FRAC_PI_2],
        vec![0.0; 2],
    )
}

/// A reference for `n` joints.
pub fn reference(n: usize) -> Sinusoids {
    Sinusoids::new(
        (0..n).map(|i| 0.1 + 0.02 * i as f64).collect(),
        vec![0.2; n],
        (0..n).map(|i| 0.3 * i as f64).collect(),
        vec![0.05; n],
    )
}

pub fn two_link() -> Model {
    Model::two_link(TwoLinkParams::PAPER).unwrap()
}

/// Every controller kind on the paper's arm: (name, law).
pub fn laws() -> Vec<(&'static str, LawConfig)> {
    vec![
        ("ppc", LawConfig::Ppc(paper_law())),
        (
            "bechlioulis",
            LawConfig::Ppc(paper_law().bechlioulis(VelocityLaw::Plain)),
        ),
        (
            "pd_gravity",
            LawConfig::ModelBased {
                law: ModelBasedLaw::PdGravity,
                kp: vec![100.0; 2],
                kd: vec![20.0; 2],
                model: two_link(),
            },
        ),
        (
            "computed_torque",
            LawConfig::ModelBased {
                law: ModelBasedLaw::ComputedTorque,
                kp: vec![100.0; 2],
                kd: vec![20.0; 2],
                model: two_link(),
            },
        ),
    ]
}

/// A configured (inactive) controller for `law` with the paper's reference, Delay-1 timing.
pub fn controller(law: LawConfig) -> ControllerComponent {
    let reference = if law.dof() == 2 {
        paper_reference()
    } else {
        reference(law.dof())
    };
    ControllerComponent::configure(ControllerComponentConfig {
        law,
        reference,
        max_state_delay: 0.008,
        min_period: 1e-4,
        stamp_tolerance: 0.0,
    })
    .unwrap()
}

/// Every observer kind on `model`: (name, law).
pub fn observer_laws(model: &Model) -> Vec<(&'static str, ObserverLaw)> {
    let mut v = vec![
        (
            "super_twisting",
            ObserverLaw::SuperTwisting {
                model: model.clone(),
                gains: StaGains::PAPER,
            },
        ),
        (
            "chen",
            ObserverLaw::Chen {
                model: model.clone(),
                gain: ChenGain::Identity(5.0),
            },
        ),
        ("none", ObserverLaw::None { dof: model.dof() }),
    ];
    if model.dof() == 2 {
        v.push((
            "chen_lower",
            ObserverLaw::Chen {
                model: model.clone(),
                gain: ChenGain::LowerTriangular(5.0),
            },
        ));
    }
    v
}

/// A configured (inactive) observer with period 1e-4 s.
pub fn observer(law: ObserverLaw) -> ObserverComponent {
    ObserverComponent::configure(ObserverComponentConfig {
        law,
        period: 1e-4,
        period_tolerance: 1e-6,
    })
    .unwrap()
}

/// A smooth test state of `n` joints at step `k` (dt = 1e-4): positions near the reference,
/// small velocities.
pub fn state(n: usize, k: usize) -> (Vec<f64>, Vec<f64>) {
    let t = k as f64 * 1e-4;
    let q = (0..n)
        .map(|i| 0.05 * (1.3 * t + i as f64).sin() + 0.01 * i as f64)
        .collect();
    let qd = (0..n).map(|i| 0.065 * (1.3 * t + i as f64).cos()).collect();
    (q, qd)
}

/// A state that tracks the reference of `controller(law)` for `n` joints at step `k` (dt =
/// 1e-4) with a small error: `q = x_d(t - 0.004) + 0.01`, `qd = x_d'(t - 0.004)`.
pub fn tracking_state(n: usize, k: usize) -> (Vec<f64>, Vec<f64>) {
    let r = if n == 2 {
        paper_reference()
    } else {
        reference(n)
    };
    let t = k as f64 * 1e-4 - 0.004;
    let (mut q, mut qd, mut qdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    r.derivatives(t, &mut q, &mut qd, &mut qdd);
    q.iter_mut().for_each(|x| *x += 0.01);
    (q, qd)
}
