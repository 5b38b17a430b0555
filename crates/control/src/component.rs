//! The controller as one embeddable real-time component: the whole controller side of one
//! tick, from a stamped measurement to the command, for any controller kind.
//!
//! Lifecycle (ros2_control's shape): [`ControllerComponent::configure`] once from a
//! [`ControllerComponentConfig`] (every allocation and every parameter check happens there;
//! the component is then inactive), [`ControllerComponent::activate`],
//! [`ControllerComponent::update`] at each control instant, [`ControllerComponent::deactivate`],
//! [`ControllerComponent::reset`]. No serde, no I/O, no clock of its own.
//!
//! # Time base
//!
//! One clock, in seconds, given by the caller: `t` is the controller's time of the update and
//! the measurement's `stamp` is the robot's time at which its `q`, `qd` were measured, read
//! on the same clock, so that `tau_s = t - stamp`. `t = 0` is the start of the task: the
//! funnels `lambda(t)` and the reference `x_d(t)` are functions of this time.
//!
//! # One update
//!
//! ```text
//! checks (each a status, nothing changed):  active; slice lengths; t, stamp finite;
//!     t > previous t;  stamp >= previous stamp - 1 ns;  stamp <= t + stamp_tolerance;
//!     tau_s = t - stamp <= max_state_delay + 1 ns;  q, qd finite
//! t_r = law.reference_time(t, stamp)             theta_s for the proposed PPC, t otherwise
//! r = x_d(t_r) (and r', r'' for model-based laws) the reference sample (kept, readable)
//! u = law.step(t, stamp, q, qd, r)                PPC (its integral of its own held outputs),
//!                                                 Bechlioulis, PD + gravity or computed torque
//! command = u if the step wrote one, else the previous command (held)
//! ```
//!
//! After [`ControllerComponent::activate`] the command is zero and the controller has no
//! past output (`u = 0` before the first update, as the paper's pre-history).

use ppc_dynamics::Model;

use crate::baselines::{ModelBased, ModelBasedLaw};
use crate::config_error::ConfigErrors;
use crate::controller::Controller;
use crate::delay_line::{DelayLineError, TIME_TOLERANCE};
use crate::ppc::{Ppc, PpcConfig, check_timing};
use crate::reference::{REFERENCE_PATHS, Sinusoids};
use crate::status::{StatusRecord, StepStatus, Violation, code};
use crate::{ControlInput, Diagnostics};

/// The control law of a [`ControllerComponent`].
#[derive(Debug, Clone)]
pub enum LawConfig {
    /// The proposed PPC ([`PpcConfig::proposed`]) or Bechlioulis's baseline
    /// ([`PpcConfig::bechlioulis`]).
    Ppc(PpcConfig),
    /// PD + gravity or computed torque over a nominal model.
    ModelBased {
        /// Which law.
        law: ModelBasedLaw,
        /// Proportional gains (one per joint of `model`).
        kp: Vec<f64>,
        /// Derivative gains.
        kd: Vec<f64>,
        /// The controller's nominal model (its own, not the plant's).
        model: Model,
    },
}

impl LawConfig {
    /// The law's joint count (`k_position`'s length, or the model's joints).
    pub fn dof(&self) -> usize {
        match self {
            LawConfig::Ppc(p) => p.k_position.len(),
            LawConfig::ModelBased { model, .. } => model.dof(),
        }
    }
}

/// The parameters of a [`ControllerComponent`]; every field is required.
#[derive(Debug, Clone)]
pub struct ControllerComponentConfig {
    /// The control law.
    pub law: LawConfig,
    /// The reference trajectory `x_d(t)`, one sinusoid per joint.
    pub reference: Sinusoids,
    /// The largest state delay `tau_s = t - stamp` that will be met \[s\] (finite >= 0): an
    /// older stamp is refused ([`UpdateStatus::StampTooOld`]); it also sizes the PPC's
    /// history of its own outputs.
    pub max_state_delay: f64,
    /// The smallest spacing of two updates \[s\] (finite > 0; sizes the PPC's history).
    pub min_period: f64,
    /// How far a stamp may lie after `t` \[s\] (finite >= 0): clock offset or jitter between
    /// the robot and the controller. `0` on one clock.
    pub stamp_tolerance: f64,
}

/// A measurement as it reaches the controller.
#[derive(Debug, Clone, Copy)]
pub struct Measurement<'a> {
    /// The robot's time at which `q`, `qd` were measured, on the controller's clock \[s\].
    pub stamp: f64,
    /// Joint positions `x1(stamp)` \[rad\], one per joint.
    pub q: &'a [f64],
    /// Joint velocities `x2(stamp)` \[rad/s\], one per joint.
    pub qd: &'a [f64],
}

/// Outcome of [`ControllerComponent::update`]; [`UpdateStatus::record`] reduces it to a
/// [`StatusRecord`]. Only `Ok` and `Clamped` wrote a new command; every other status holds
/// the previous one.
#[must_use]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum UpdateStatus {
    /// The command was computed.
    Ok,
    /// A normalised error reached `+-1` and was clamped (policy
    /// [`crate::OnViolation::Clamp`]); the command was computed from the clamped value.
    Clamped(Violation),
    /// A normalised error reached `+-1` (policy [`crate::OnViolation::Stop`]); the command is
    /// held. The diagnostics show this update up to the violating stage (see
    /// [`crate::Ppc::step`]).
    FunnelLeft(Violation),
    /// A measured `q` or `qd` is NaN or infinite.
    NonFiniteMeasurement {
        /// The joint, 0-based.
        joint: usize,
        /// The value.
        value: f64,
    },
    /// `t` or the stamp is NaN or infinite.
    NonFiniteTime {
        /// The value.
        value: f64,
    },
    /// The stamp is older than the previous update's (by more than 1 ns).
    StampBackwards {
        /// The stamp \[s\].
        stamp: f64,
        /// The previous stamp \[s\].
        previous: f64,
    },
    /// The stamp lies after `t` by more than the stamp tolerance.
    StampInFuture {
        /// The stamp \[s\].
        stamp: f64,
        /// The controller's time \[s\].
        t: f64,
    },
    /// `tau_s = t - stamp` exceeds `max_state_delay` (by more than 1 ns): the controller's
    /// history was not sized for it.
    StampTooOld {
        /// `t - stamp` \[s\].
        tau_s: f64,
        /// The configured `max_state_delay` \[s\].
        max: f64,
    },
    /// `t` is not later than the previous update's.
    TimeNotIncreasing {
        /// The time given \[s\].
        t: f64,
        /// The previous update's time \[s\].
        previous: f64,
    },
    /// A slice has the wrong length.
    WrongLength {
        /// The length given.
        got: usize,
        /// The joint count.
        expected: usize,
    },
    /// The component is not active.
    NotActive,
    /// The PPC's history of its own outputs could not serve the integral window.
    History(DelayLineError),
    /// An intermediate value or the command would be NaN or infinite (e.g. a reference or a
    /// funnel evaluated at an absurd time).
    NonFiniteResult,
}

impl UpdateStatus {
    /// Whether a new command was written (`Ok` or `Clamped`).
    pub fn wrote_command(&self) -> bool {
        matches!(self, UpdateStatus::Ok | UpdateStatus::Clamped(_))
    }

    /// The plain record (codes in [`code`]).
    pub fn record(&self) -> StatusRecord {
        use UpdateStatus as S;
        match *self {
            S::Ok => StatusRecord::plain(code::OK, 0.0),
            S::Clamped(v) => StatusRecord::violation(code::CLAMPED, &v),
            S::FunnelLeft(v) => StatusRecord::violation(code::FUNNEL_LEFT, &v),
            S::NonFiniteMeasurement { joint, value } => {
                StatusRecord::at_joint(code::NON_FINITE_MEASUREMENT, joint, value)
            }
            S::NonFiniteTime { value } => StatusRecord::plain(code::NON_FINITE_TIME, value),
            S::StampBackwards { stamp, previous } => {
                StatusRecord::plain(code::STAMP_BACKWARDS, stamp - previous)
            }
            S::StampInFuture { stamp, t } => StatusRecord::plain(code::STAMP_IN_FUTURE, stamp - t),
            S::StampTooOld { tau_s, .. } => StatusRecord::plain(code::STAMP_TOO_OLD, tau_s),
            S::TimeNotIncreasing { t, previous } => {
                StatusRecord::plain(code::TIME_NOT_INCREASING, t - previous)
            }
            S::WrongLength { got, .. } => StatusRecord::plain(code::WRONG_LENGTH, got as f64),
            S::NotActive => StatusRecord::plain(code::NOT_ACTIVE, 0.0),
            S::History(e) => StatusRecord::plain(
                code::HISTORY,
                match e {
                    DelayLineError::Evicted { requested, .. } => requested,
                    _ => 0.0,
                },
            ),
            S::NonFiniteResult => StatusRecord::plain(code::NON_FINITE_RESULT, 0.0),
        }
    }
}

/// The reference sample the last update used.
#[derive(Debug, Clone, Copy)]
pub struct ReferenceSample<'a> {
    /// The time it was evaluated at, `law.reference_time(t, stamp)` \[s\].
    pub t: f64,
    /// `x_d` \[rad\].
    pub q: &'a [f64],
    /// `x_d'` \[rad/s\] (evaluated for the model-based laws, which use it; zero for the PPC
    /// laws).
    pub qd: &'a [f64],
    /// `x_d''` \[rad/s^2\] (likewise).
    pub qdd: &'a [f64],
    /// Whether `qd` and `qdd` were evaluated (the model-based laws).
    pub derivatives: bool,
}

/// The controller component (see the module docs). Allocation-free after
/// [`ControllerComponent::configure`].
#[derive(Debug, Clone)]
pub struct ControllerComponent {
    law: Controller,
    reference: Sinusoids,
    max_state_delay: f64,
    min_period: f64,
    stamp_tolerance: f64,
    active: bool,
    command: Vec<f64>,
    r: Vec<f64>,
    rd: Vec<f64>,
    rdd: Vec<f64>,
    r_time: f64,
    /// `(t, stamp)` of the last update that reached the law since activation.
    last: Option<(f64, f64)>,
}

impl ControllerComponent {
    /// Builds the component from `config`, checking every parameter once and returning every
    /// problem (field paths in [`crate::FIELD_PATHS`]). It starts inactive with a zero command.
    pub fn configure(
        config: ControllerComponentConfig,
    ) -> Result<ControllerComponent, ConfigErrors> {
        let ControllerComponentConfig {
            law,
            reference,
            max_state_delay,
            min_period,
            stamp_tolerance,
        } = config;
        let mut errors = ConfigErrors::default();
        let n = law.dof();
        let law = match law {
            LawConfig::Ppc(p) => match Ppc::new(p, max_state_delay, min_period) {
                Ok(c) => Some(Controller::Ppc(c)),
                Err(e) => {
                    errors.0.extend(e.0);
                    None
                }
            },
            LawConfig::ModelBased { law, kp, kd, model } => {
                check_timing(max_state_delay, min_period, &mut errors);
                match ModelBased::new(law, kp, kd, model) {
                    Ok(c) => Some(Controller::ModelBased(c)),
                    Err(e) => {
                        errors.0.extend(e.0);
                        None
                    }
                }
            }
        };
        if n > 0 {
            reference.check(n, REFERENCE_PATHS, &mut errors);
        }
        errors.nonnegative(
            "stamp_tolerance",
            stamp_tolerance,
            "0 on one clock; the clock offset bound in seconds across hosts",
        );
        match law {
            Some(law) if errors.0.is_empty() => Ok(ControllerComponent {
                law,
                reference,
                max_state_delay,
                min_period,
                stamp_tolerance,
                active: false,
                command: vec![0.0; n],
                r: vec![0.0; n],
                rd: vec![0.0; n],
                rdd: vec![0.0; n],
                r_time: 0.0,
                last: None,
            }),
            _ => Err(errors),
        }
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.command.len()
    }

    /// The law (its kind and parameters).
    pub fn law(&self) -> &Controller {
        &self.law
    }

    /// The reference trajectory.
    pub fn reference(&self) -> &Sinusoids {
        &self.reference
    }

    /// The configured `max_state_delay` \[s\].
    pub fn max_state_delay(&self) -> f64 {
        self.max_state_delay
    }

    /// The configured `min_period` \[s\].
    pub fn min_period(&self) -> f64 {
        self.min_period
    }

    /// The configured `stamp_tolerance` \[s\].
    pub fn stamp_tolerance(&self) -> f64 {
        self.stamp_tolerance
    }

    /// Whether the component is active.
    pub fn is_active(&self) -> bool {
        self.active
    }

    /// The time at which an update at `t` with a measurement stamped `stamp` evaluates the
    /// reference.
    pub fn reference_time(&self, t: f64, stamp: f64) -> f64 {
        self.law.reference_time(t, stamp)
    }

    /// Starts (or restarts) control: zero command, no past output (the integral's
    /// pre-history `u = 0`), zero diagnostics, no previous update. Allocation-free.
    pub fn activate(&mut self) {
        self.law.reset();
        self.command.fill(0.0);
        self.last = None;
        self.active = true;
    }

    /// Stops control: the command is held, updates return [`UpdateStatus::NotActive`].
    pub fn deactivate(&mut self) {
        self.active = false;
    }

    /// Back to the just-configured state: inactive, zero command, no past output, zero
    /// diagnostics and reference sample. Allocation-free.
    pub fn reset(&mut self) {
        self.law.reset();
        self.command.fill(0.0);
        self.r.fill(0.0);
        self.rd.fill(0.0);
        self.rdd.fill(0.0);
        self.r_time = 0.0;
        self.last = None;
        self.active = false;
    }

    /// The command `u` \[N m\], one per joint: the last one written, held between updates and
    /// on a failed update; zero after activation.
    pub fn command(&self) -> &[f64] {
        &self.command
    }

    /// The controller's intermediate values of its last update (zero for the model-based
    /// laws; after a failed update see [`crate::Ppc::step`]).
    pub fn diagnostics(&self) -> &Diagnostics {
        self.law.diagnostics()
    }

    /// The reference sample the last update that reached the law used.
    pub fn reference_sample(&self) -> ReferenceSample<'_> {
        ReferenceSample {
            t: self.r_time,
            q: &self.r,
            qd: &self.rd,
            qdd: &self.rdd,
            derivatives: matches!(self.law, Controller::ModelBased(_)),
        }
    }

    /// `(t, stamp)` of the last update that reached the law since activation.
    pub fn last_update(&self) -> Option<(f64, f64)> {
        self.last
    }

    /// One update at the controller's time `t` \[s\] with the stamped measurement `m` (see the
    /// module docs for the order). Never allocates, locks or panics.
    pub fn update(&mut self, t: f64, m: &Measurement<'_>) -> UpdateStatus {
        use UpdateStatus as S;
        if !self.active {
            return S::NotActive;
        }
        let n = self.dof();
        for len in [m.q.len(), m.qd.len()] {
            if len != n {
                return S::WrongLength {
                    got: len,
                    expected: n,
                };
            }
        }
        let stamp = m.stamp;
        for value in [t, stamp] {
            if !value.is_finite() {
                return S::NonFiniteTime { value };
            }
        }
        if let Some((previous_t, previous_stamp)) = self.last {
            // Both finite here: `<=` is the negation of `>`.
            if t <= previous_t {
                return S::TimeNotIncreasing {
                    t,
                    previous: previous_t,
                };
            }
            if stamp < previous_stamp - TIME_TOLERANCE {
                return S::StampBackwards {
                    stamp,
                    previous: previous_stamp,
                };
            }
        }
        if stamp > t + self.stamp_tolerance {
            return S::StampInFuture { stamp, t };
        }
        let tau_s = t - stamp;
        if tau_s > self.max_state_delay + TIME_TOLERANCE {
            return S::StampTooOld {
                tau_s,
                max: self.max_state_delay,
            };
        }
        for (joint, (&a, &b)) in m.q.iter().zip(m.qd).enumerate() {
            for value in [a, b] {
                if !value.is_finite() {
                    return S::NonFiniteMeasurement { joint, value };
                }
            }
        }
        let tr = self.law.reference_time(t, stamp);
        match self.law {
            // The PPC laws use x_d only.
            Controller::Ppc(_) => self.reference.value(tr, &mut self.r),
            Controller::ModelBased(_) => {
                self.reference
                    .derivatives(tr, &mut self.r, &mut self.rd, &mut self.rdd)
            }
        }
        self.r_time = tr;
        let input = ControlInput {
            t,
            stamp,
            q: m.q,
            qd: m.qd,
            q_ref: &self.r,
            qd_ref: &self.rd,
            qdd_ref: &self.rdd,
        };
        let status = self.law.step(&input, &mut self.command);
        self.last = Some((t, stamp));
        match status {
            StepStatus::Ok => S::Ok,
            StepStatus::Clamped(v) => S::Clamped(v),
            StepStatus::FunnelLeft(v) => S::FunnelLeft(v),
            StepStatus::History(e) => S::History(e),
            // The lengths and the measurement were checked above: what remains non-finite is
            // the reference, a funnel, or the output.
            StepStatus::NonFiniteInput | StepStatus::BadInput => S::NonFiniteResult,
        }
    }
}
