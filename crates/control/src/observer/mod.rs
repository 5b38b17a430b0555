//! Robot-side disturbance observers. They run where the robot is: on local, undelayed
//! `x1 = q`, `x2 = qd` and the applied torque `F`, with a nominal [`ppc_dynamics::Model`] that
//! may differ from the true plant. The estimate `d_hat` enters the applied torque
//! `F(t) = u(t - tau_u(t)) - d_hat(t)` (paper eq. 19).
//!
//! The embeddable form is [`ObserverComponent`]: `update(t_k, q_k, qd_k, F_{k-1})` advances the
//! observer over one sample period with the torque applied since the last update, then
//! estimates `d_hat(t_k)` (see its docs). The law-level observers below expose the two halves:
//! [`Observer::estimate`] (the estimate at `t`, from the state at `t`) and
//! [`Observer::advance`] (one explicit Euler step over `[t, t + dt]`).

mod chen;
mod component;
mod super_twisting;

pub use chen::{ChenGain, ChenObserver};
pub use component::{
    ObserverComponent, ObserverComponentConfig, ObserverLaw, ObserverUpdateStatus,
};
pub use super_twisting::{StaGains, SuperTwistingObserver};

/// Outcome of an observer update.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObserverStatus {
    /// Updated.
    Ok,
    /// A slice had the wrong length; nothing changed.
    BadInput,
    /// An input or the new state is NaN or infinite; the state was left as it was.
    NonFinite,
}

/// `Err(i)` for the first joint `i` whose value is not finite (a proposed estimate that must
/// not be committed), else `Ok`.
pub(crate) fn all_finite(x: &[f64]) -> Result<(), usize> {
    match x.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(i),
        None => Ok(()),
    }
}

/// `sgn(x)` with `sgn(0) = 0` (SPEC section 4; `f64::signum(0.0)` is 1).
#[inline]
pub(crate) fn sgn(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// The closed set of observers.
#[derive(Debug, Clone)]
pub enum Observer {
    /// No observer: `d_hat = 0`.
    None {
        /// The zero estimate, one entry per joint.
        zero: Vec<f64>,
    },
    /// The paper's super-twisting observer (SPEC section 4).
    SuperTwisting(SuperTwistingObserver),
    /// Chen's nonlinear disturbance observer (SPEC section 5.2).
    Chen(ChenObserver),
}

impl Observer {
    /// No observer for `n` joints.
    pub fn none(n: usize) -> Observer {
        Observer::None { zero: vec![0.0; n] }
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        match self {
            Observer::None { zero } => zero.len(),
            Observer::SuperTwisting(o) => o.dof(),
            Observer::Chen(o) => o.dof(),
        }
    }

    /// Whether this is a real observer (not [`Observer::None`]).
    pub fn is_active(&self) -> bool {
        !matches!(self, Observer::None { .. })
    }

    /// Sets the initial state from the robot's state at the start.
    pub fn reset(&mut self, q: &[f64], qd: &[f64]) {
        match self {
            Observer::None { .. } => {}
            Observer::SuperTwisting(o) => o.reset(qd),
            Observer::Chen(o) => o.reset(q, qd),
        }
    }

    /// The disturbance estimate `d_hat(t)` for the robot state `(q, qd)` at `t`.
    pub fn estimate(&mut self, q: &[f64], qd: &[f64]) -> &[f64] {
        match self {
            Observer::None { zero } => zero,
            Observer::SuperTwisting(o) => o.estimate(q),
            Observer::Chen(o) => o.estimate(qd),
        }
    }

    /// Integrates the observer over `[t, t + dt]` from the state and applied torque at `t`.
    pub fn advance(&mut self, dt: f64, q: &[f64], qd: &[f64], f: &[f64]) -> ObserverStatus {
        match self {
            Observer::None { .. } => ObserverStatus::Ok,
            Observer::SuperTwisting(o) => o.advance(dt, q, qd, f),
            Observer::Chen(o) => o.advance(dt, q, qd, f),
        }
    }

    /// The initial state from `(q, qd)` into the proposal.
    pub(crate) fn propose_reset(&mut self, qd: &[f64]) {
        match self {
            Observer::None { .. } => {}
            Observer::SuperTwisting(o) => o.propose_reset(qd),
            Observer::Chen(o) => o.propose_reset(qd),
        }
    }

    /// One Euler step over `dt` from the committed state, `(q, qd)` and `f`, into the proposal.
    pub(crate) fn propose_advance(
        &mut self,
        dt: f64,
        q: &[f64],
        qd: &[f64],
        f: &[f64],
    ) -> Result<(), usize> {
        match self {
            Observer::None { .. } => Ok(()),
            Observer::SuperTwisting(o) => o.propose_advance(dt, q, qd, f),
            Observer::Chen(o) => o.propose_advance(dt, q, qd, f),
        }
    }

    /// The estimate of the proposed state at `(q, qd)`.
    pub(crate) fn propose_estimate(&mut self, q: &[f64], qd: &[f64]) -> Result<(), usize> {
        match self {
            Observer::None { .. } => Ok(()),
            Observer::SuperTwisting(o) => o.propose_estimate(q),
            Observer::Chen(o) => o.propose_estimate(qd),
        }
    }

    /// Makes the proposal current.
    pub(crate) fn commit(&mut self) {
        match self {
            Observer::None { .. } => {}
            Observer::SuperTwisting(o) => o.commit(),
            Observer::Chen(o) => o.commit(),
        }
    }

    /// The committed estimate.
    pub(crate) fn current_estimate(&self) -> &[f64] {
        match self {
            Observer::None { zero } => zero,
            Observer::SuperTwisting(o) => o.current_estimate(),
            Observer::Chen(o) => o.current_estimate(),
        }
    }

    /// Zero state and estimate (before the first update).
    pub(crate) fn clear(&mut self) {
        match self {
            Observer::None { .. } => {}
            Observer::SuperTwisting(o) => o.clear(),
            Observer::Chen(o) => o.clear(),
        }
    }
}
