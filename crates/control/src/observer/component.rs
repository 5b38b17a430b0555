//! The robot-side disturbance observer as one embeddable real-time component.
//!
//! Lifecycle (ros2_control's shape): [`ObserverComponent::configure`] once (every allocation
//! happens there; the component is then inactive), [`ObserverComponent::activate`],
//! [`ObserverComponent::update`] at the observer's sample rate,
//! [`ObserverComponent::deactivate`], [`ObserverComponent::reset`].
//!
//! # One update
//!
//! At the robot's time `t_k` (seconds, one clock), with the local state `(q_k, qd_k)` and the
//! torque `F_{k-1}` applied since the previous update:
//!
//! ```text
//! first update after activate:   x2_hat = qd_k, phi_hat = 0   (Chen: z = -Y qd_k)
//! every later update:            state += T * f(state; q_{k-1}, qd_{k-1}, F_{k-1})   explicit Euler over T
//! then:                          d_hat_k = estimate(q_k, qd_k);  store (q_k, qd_k, t_k)
//! ```
//!
//! `T` is the configured period, not `t_k - t_{k-1}` (which differs from it by rounding); the
//! update checks that `|t_k - t_{k-1} - T| <= period_tolerance * T` and reports a jump, a
//! missed sample or time going backwards as [`ObserverUpdateStatus::PeriodMismatch`]. The
//! first update ignores the torque's values (no torque has been applied under the observer's
//! watch yet) but checks its length. The caller then applies `F_k = u_applied - d_hat_k`
//! (paper eq. 19) and passes it to the next update.
//!
//! This is the same arithmetic, in the same order, as estimating `d_hat_k` from the state at
//! `t_k` and then advancing the observer over `[t_k, t_k + T]` with `F_k`: the advance is only
//! deferred to the next update, where it is needed.
//!
//! On any status other than `Ok` the whole state (observer state, estimate, stored sample) is
//! left as it was: the new state is computed into scratch and committed at the end.

use ppc_dynamics::Model;

use super::{ChenGain, ChenObserver, Observer, StaGains, SuperTwistingObserver};
use crate::config_error::ConfigErrors;
use crate::status::{StatusRecord, code};

/// Most joints of the no-observer placeholder ([`ObserverLaw::None`]).
pub(crate) const MAX_DOF: usize = 4096;

/// The observer law and its nominal model.
#[derive(Debug, Clone)]
pub enum ObserverLaw {
    /// No observer: `d_hat = 0` for `dof` joints.
    None {
        /// Number of joints (1 to 4096).
        dof: usize,
    },
    /// The paper's super-twisting observer (SPEC section 4).
    SuperTwisting {
        /// The nominal model.
        model: Model,
        /// The gains.
        gains: StaGains,
    },
    /// Chen's nonlinear disturbance observer (SPEC section 5.2).
    Chen {
        /// The nominal model.
        model: Model,
        /// The gain matrix `Y`.
        gain: ChenGain,
    },
}

/// The parameters of an [`ObserverComponent`].
#[derive(Debug, Clone)]
pub struct ObserverComponentConfig {
    /// The law.
    pub law: ObserverLaw,
    /// The sample period `T` \[s\] (finite > 0): every update advances by exactly `T`.
    pub period: f64,
    /// Accepted relative deviation of `t_k - t_{k-1}` from `T`, in `[0, 1)` (e.g. `1e-6` to
    /// absorb rounding of a simulated clock, `0.2` for a jittery real-time loop).
    pub period_tolerance: f64,
}

/// Outcome of [`ObserverComponent::update`]. Anything but `Ok` left the state unchanged.
#[must_use]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ObserverUpdateStatus {
    /// Updated; [`ObserverComponent::estimate`] is `d_hat(t)`.
    Ok,
    /// The component is not active.
    NotActive,
    /// A slice has the wrong length.
    WrongLength {
        /// The length given.
        got: usize,
        /// The joint count.
        expected: usize,
    },
    /// `t` is NaN or infinite.
    NonFiniteTime {
        /// The value.
        value: f64,
    },
    /// A measured `q` or `qd` is NaN or infinite.
    NonFiniteMeasurement {
        /// The joint, 0-based.
        joint: usize,
        /// The value.
        value: f64,
    },
    /// The applied torque is NaN or infinite.
    NonFiniteTorque {
        /// The joint, 0-based.
        joint: usize,
        /// The value.
        value: f64,
    },
    /// `t - t_last` is not the period within the tolerance (a jump, a missed sample, or time
    /// going backwards).
    PeriodMismatch {
        /// `t - t_last` \[s\].
        elapsed: f64,
        /// The configured period \[s\].
        period: f64,
    },
    /// The new state or estimate would be NaN or infinite.
    NonFiniteState {
        /// The joint, 0-based.
        joint: usize,
    },
}

impl ObserverUpdateStatus {
    /// A sentence for people (no internal type names): what happened, with its numbers.
    pub fn describe(&self) -> String {
        use ObserverUpdateStatus as S;
        match *self {
            S::Ok => "ok".into(),
            S::NotActive => "the observer is not active".into(),
            S::WrongLength { got, expected } => {
                format!("a slice has {got} entries where the robot has {expected} joints")
            }
            S::NonFiniteTime { value } => format!("the observer's time is {value}"),
            S::NonFiniteMeasurement { joint, value } => {
                format!(
                    "the observer's measurement of joint {} is {value}",
                    joint + 1
                )
            }
            S::NonFiniteTorque { joint, value } => {
                format!("the torque applied to joint {} is {value}", joint + 1)
            }
            S::PeriodMismatch { elapsed, period } => format!(
                "the observer was updated {elapsed} s after its previous update, not its period {period} s"
            ),
            S::NonFiniteState { joint } => format!(
                "the observer's state of joint {} became non-finite",
                joint + 1
            ),
        }
    }

    /// The plain record (codes in [`code`]).
    pub fn record(&self) -> StatusRecord {
        use ObserverUpdateStatus as S;
        match *self {
            S::Ok => StatusRecord::plain(code::OK, 0.0),
            S::NotActive => StatusRecord::plain(code::NOT_ACTIVE, 0.0),
            S::WrongLength { got, .. } => StatusRecord::plain(code::WRONG_LENGTH, got as f64),
            S::NonFiniteTime { value } => StatusRecord::plain(code::NON_FINITE_TIME, value),
            S::NonFiniteMeasurement { joint, value } => {
                StatusRecord::at_joint(code::NON_FINITE_MEASUREMENT, joint, value)
            }
            S::NonFiniteTorque { joint, value } => {
                StatusRecord::at_joint(code::NON_FINITE_TORQUE, joint, value)
            }
            S::PeriodMismatch { elapsed, .. } => {
                StatusRecord::plain(code::PERIOD_MISMATCH, elapsed)
            }
            S::NonFiniteState { joint } => {
                StatusRecord::at_joint(code::NON_FINITE_RESULT, joint, 0.0)
            }
        }
    }

    /// Whether the update was done.
    pub fn is_ok(&self) -> bool {
        matches!(self, ObserverUpdateStatus::Ok)
    }
}

/// The observer component (see the module docs). Allocation-free after
/// [`ObserverComponent::configure`].
#[derive(Debug, Clone)]
pub struct ObserverComponent {
    observer: Observer,
    period: f64,
    period_tolerance: f64,
    active: bool,
    /// `t` of the last successful update since activation.
    last_t: Option<f64>,
    q_last: Vec<f64>,
    qd_last: Vec<f64>,
}

impl ObserverComponent {
    /// Builds the component; checks every parameter (paths `observer.*`, all problems
    /// reported). It starts inactive, with `d_hat = 0`.
    pub fn configure(config: ObserverComponentConfig) -> Result<ObserverComponent, ConfigErrors> {
        let mut errors = ConfigErrors::default();
        let observer = match config.law {
            ObserverLaw::None { dof } => {
                if dof == 0 || dof > MAX_DOF {
                    errors.push(
                        "observer.dof",
                        None,
                        dof as f64,
                        "needs between 1 and 4096 joints",
                        "give the robot's joint count",
                    );
                    None
                } else {
                    Some(Observer::none(dof))
                }
            }
            ObserverLaw::SuperTwisting { model, gains } => {
                match SuperTwistingObserver::new(model, gains) {
                    Ok(o) => Some(Observer::SuperTwisting(o)),
                    Err(e) => {
                        errors.0.extend(e.0);
                        None
                    }
                }
            }
            ObserverLaw::Chen { model, gain } => match ChenObserver::new(model, gain) {
                Ok(o) => Some(Observer::Chen(o)),
                Err(e) => {
                    errors.0.extend(e.0);
                    None
                }
            },
        };
        errors.positive(
            "observer.period",
            None,
            config.period,
            "the observer's sample period in seconds, e.g. 1e-4",
        );
        let tol = config.period_tolerance;
        if !(0.0..1.0).contains(&tol) {
            errors.push(
                "observer.period_tolerance",
                None,
                tol,
                "must be in [0, 1) (a fraction of the period)",
                "use 1e-6 for a simulated clock, about 0.2 for a jittery real-time loop",
            );
        }
        match observer {
            Some(observer) if errors.0.is_empty() => {
                let n = observer.dof();
                Ok(ObserverComponent {
                    observer,
                    period: config.period,
                    period_tolerance: tol,
                    active: false,
                    last_t: None,
                    q_last: vec![0.0; n],
                    qd_last: vec![0.0; n],
                })
            }
            _ => Err(errors),
        }
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.q_last.len()
    }

    /// The sample period `T` \[s\].
    pub fn period(&self) -> f64 {
        self.period
    }

    /// Whether a real observer runs (not [`ObserverLaw::None`]).
    pub fn is_observer(&self) -> bool {
        self.observer.is_active()
    }

    /// Whether the component is active.
    pub fn is_active(&self) -> bool {
        self.active
    }

    /// The time of the last successful update since activation, if any.
    pub fn last_time(&self) -> Option<f64> {
        self.last_t
    }

    /// The law-level observer (its state: e.g. [`SuperTwistingObserver::velocity_estimate`]).
    pub fn observer(&self) -> &Observer {
        &self.observer
    }

    /// Starts (or restarts) observing: the next update initialises the state from its
    /// measurement; `d_hat = 0` until then. Allocation-free.
    pub fn activate(&mut self) {
        self.observer.clear();
        self.last_t = None;
        self.active = true;
    }

    /// Stops observing; the estimate stays readable, updates return `NotActive`.
    pub fn deactivate(&mut self) {
        self.active = false;
    }

    /// Back to the just-configured state (inactive, `d_hat = 0`). Allocation-free.
    pub fn reset(&mut self) {
        self.observer.clear();
        self.last_t = None;
        self.q_last.fill(0.0);
        self.qd_last.fill(0.0);
        self.active = false;
    }

    /// `d_hat(t)` of the last successful update (one entry per joint) \[N m\].
    pub fn estimate(&self) -> &[f64] {
        self.observer.current_estimate()
    }

    /// One update at the robot's time `t` \[s\] with the local state `q`, `qd` and the torque
    /// `applied_torque` applied since the previous update (see the module docs). Never
    /// allocates, locks or panics.
    pub fn update(
        &mut self,
        t: f64,
        q: &[f64],
        qd: &[f64],
        applied_torque: &[f64],
    ) -> ObserverUpdateStatus {
        use ObserverUpdateStatus as S;
        if !self.active {
            return S::NotActive;
        }
        let n = self.dof();
        for len in [q.len(), qd.len(), applied_torque.len()] {
            if len != n {
                return S::WrongLength {
                    got: len,
                    expected: n,
                };
            }
        }
        if !t.is_finite() {
            return S::NonFiniteTime { value: t };
        }
        for (joint, (&a, &b)) in q.iter().zip(qd).enumerate() {
            for value in [a, b] {
                if !value.is_finite() {
                    return S::NonFiniteMeasurement { joint, value };
                }
            }
        }
        match self.last_t {
            None => self.observer.propose_reset(qd),
            Some(last) => {
                let elapsed = t - last;
                // Finite here (t and t_last are).
                if (elapsed - self.period).abs() > self.period_tolerance * self.period {
                    return S::PeriodMismatch {
                        elapsed,
                        period: self.period,
                    };
                }
                if let Some((joint, &value)) = applied_torque
                    .iter()
                    .enumerate()
                    .find(|(_, x)| !x.is_finite())
                {
                    return S::NonFiniteTorque { joint, value };
                }
                if let Err(joint) = self.observer.propose_advance(
                    self.period,
                    &self.q_last,
                    &self.qd_last,
                    applied_torque,
                ) {
                    return S::NonFiniteState { joint };
                }
            }
        }
        if let Err(joint) = self.observer.propose_estimate(q, qd) {
            return S::NonFiniteState { joint };
        }
        self.observer.commit();
        crate::copy_slice(&mut self.q_last, q);
        crate::copy_slice(&mut self.qd_last, qd);
        self.last_t = Some(t);
        S::Ok
    }
}
