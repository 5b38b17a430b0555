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
//! history.advance(t)                             if the law reads its command history
//! u = law.update(t, stamp, q, qd, r, history)    PPC (its integral of its own held outputs),
//!                                                 Bechlioulis, PD + gravity, computed torque,
//!                                                 or a user's ControlLaw
//! every u_i finite?  command = u; history.hold(t, u)
//!                    else NonFiniteCommand { joint, value }
//! command = the previous command (held) on every other status
//! ```
//!
//! After [`ControllerComponent::activate`] the command is zero and the controller has no
//! past output (`u = 0` before the first update, as the paper's pre-history).

use ppc_dynamics::Model;

use crate::baselines::{ModelBased, ModelBasedLaw};
use crate::config_error::{ConfigError, ConfigErrors};
use crate::controller::Controller;
use crate::delay_line::{DelayLineError, TIME_TOLERANCE};
use crate::funnel::Funnel;
use crate::law::{CommandHistory, LawFactory, LawSetup};
use crate::ppc::{MAX_HISTORY_SAMPLES, Ppc, PpcConfig, check_timing};
use crate::reference::{REFERENCE_PATHS, Sinusoids};
use crate::status::{StatusRecord, StepStatus, Verdict, Violation, code};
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
    /// A user's law, built by its factory when the component is configured.
    User(UserLaw),
}

/// A user's law in a [`LawConfig`]: the factory and what it is told ([`LawSetup`]).
#[derive(Debug, Clone)]
pub struct UserLaw {
    /// Builds the law.
    pub factory: LawFactory,
    /// The joint count.
    pub dof: usize,
    /// `taubar_u`, the known bound of the input delay \[s\].
    pub input_delay_bound: f64,
    /// The scenario's position funnels `lambda_i1`.
    pub position_funnel: Vec<Funnel>,
    /// The scenario's velocity funnels `lambda_i2`.
    pub velocity_funnel: Vec<Funnel>,
    /// The controller's nominal model, if any.
    pub nominal: Option<Model>,
    /// The free `controller.params` table as TOML text.
    pub params: String,
}

impl LawConfig {
    /// The law's joint count (`k_position`'s length, the model's joints, or a user law's).
    pub fn dof(&self) -> usize {
        match self {
            LawConfig::Ppc(p) => p.k_position.len(),
            LawConfig::ModelBased { model, .. } => model.dof(),
            LawConfig::User(u) => u.dof,
        }
    }

    /// `taubar_u` as the law knows it \[s\] (0 for the model-based laws, which do not use
    /// it).
    pub fn input_delay_bound(&self) -> f64 {
        match self {
            LawConfig::Ppc(p) => p.input_delay_bound,
            LawConfig::ModelBased { .. } => 0.0,
            LawConfig::User(u) => u.input_delay_bound,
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
    /// A user's law wrote a NaN or infinite command; the previous command is held.
    NonFiniteCommand {
        /// The first such joint, 0-based.
        joint: usize,
        /// Its value.
        value: f64,
    },
    /// A user's law failed for a reason of its own ([`ControllerComponent::failure`] may
    /// describe it); the previous command is held.
    LawFailed {
        /// The law's error code.
        code: i32,
    },
}

impl UpdateStatus {
    /// The policy for this status (see [`Verdict`]; the same table by code, for C and
    /// Python: [`crate::status::verdict`]).
    pub fn verdict(&self) -> Verdict {
        crate::status::verdict(self.record().code)
    }

    /// A sentence for people (no internal type names): what happened, with its numbers.
    /// `max_age_key` names the setting that bounds the state delay where the status can
    /// be fixed by raising it (e.g. `"delay.state.max_age"`).
    pub fn describe(&self, max_age_key: &str) -> String {
        use UpdateStatus as S;
        match *self {
            S::Ok => "ok".into(),
            S::Clamped(v) => format!(
                "joint {}'s {} normalised error reached {} and was clamped",
                v.joint + 1,
                v.stage.as_str(),
                v.value
            ),
            S::FunnelLeft(v) => format!(
                "joint {}'s {} normalised error reached {} (the funnel was left)",
                v.joint + 1,
                v.stage.as_str(),
                v.value
            ),
            S::NonFiniteMeasurement { joint, value } => {
                format!("the measurement of joint {} is {value}", joint + 1)
            }
            S::NonFiniteTime { value } => format!("a time or stamp is {value}"),
            S::StampBackwards { stamp, previous } => format!(
                "the measurement's stamp {stamp} s is older than the previous one ({previous} s)"
            ),
            S::StampInFuture { stamp, t } => {
                format!("the measurement's stamp {stamp} s lies after the controller's time {t} s")
            }
            S::StampTooOld { tau_s, max } => format!(
                "the newest measurement is {tau_s} s old, more than {max_age_key} = {max} s (raise it if the link's delays are this long)"
            ),
            S::TimeNotIncreasing { t, previous } => {
                format!("the update's time {t} s is not after the previous one ({previous} s)")
            }
            S::WrongLength { got, expected } => {
                format!("a slice has {got} entries where the robot has {expected} joints")
            }
            S::NotActive => "the controller is not active".into(),
            S::History(e) => format!("the command history could not serve the law: {e}"),
            S::NonFiniteResult => {
                "an intermediate value or the command would be NaN or infinite".into()
            }
            S::NonFiniteCommand { joint, value } => {
                format!("the law's command for joint {} is {value}", joint + 1)
            }
            S::LawFailed { code } => format!("the law failed with code {code}"),
        }
    }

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
            S::NonFiniteCommand { joint, value } => {
                StatusRecord::at_joint(code::NON_FINITE_COMMAND, joint, value)
            }
            S::LawFailed { code } => StatusRecord::plain(code::LAW_FAILED, f64::from(code)),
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
/// [`ControllerComponent::configure`] (for the built-in laws; a user's law allocates only if
/// it does so itself).
#[derive(Debug)]
pub struct ControllerComponent {
    law: Controller,
    /// The integral of the held commands, for a law that reads it.
    history: CommandHistory,
    reference: Sinusoids,
    max_state_delay: f64,
    min_period: f64,
    stamp_tolerance: f64,
    active: bool,
    command: Vec<f64>,
    /// The law's output, copied into `command` once it is checked finite.
    candidate: Vec<f64>,
    /// The diagnostics shown for a law that has none (zeros).
    zero_diagnostics: Diagnostics,
    r: Vec<f64>,
    rd: Vec<f64>,
    rdd: Vec<f64>,
    r_time: f64,
    /// `(t, stamp)` of the last update that reached the law since activation.
    last: Option<(f64, f64)>,
}

/// Builds the law of `config` (a user's through its factory), checking its parameters.
fn build_law(
    law: LawConfig,
    max_state_delay: f64,
    min_period: f64,
    errors: &mut ConfigErrors,
) -> Option<Controller> {
    let mut take = |r: Result<Controller, ConfigErrors>| match r {
        Ok(c) => Some(c),
        Err(e) => {
            errors.0.extend(e.0);
            None
        }
    };
    match law {
        LawConfig::Ppc(p) => take(Ppc::new(p, max_state_delay, min_period).map(Controller::Ppc)),
        LawConfig::ModelBased { law, kp, kd, model } => {
            let mut timing = ConfigErrors::default();
            check_timing(max_state_delay, min_period, &mut timing);
            let built = ModelBased::new(law, kp, kd, model).map(Controller::ModelBased);
            take(match (timing.0.is_empty(), built) {
                (true, b) => b,
                (false, Ok(_)) => Err(timing),
                (false, Err(mut e)) => {
                    e.0.splice(0..0, timing.0);
                    Err(e)
                }
            })
        }
        LawConfig::User(u) => {
            let mut timing = ConfigErrors::default();
            check_timing(max_state_delay, min_period, &mut timing);
            if !timing.0.is_empty() {
                return take(Err(timing));
            }
            let setup = LawSetup {
                dof: u.dof,
                min_period,
                max_state_delay,
                input_delay_bound: u.input_delay_bound,
                nominal: u.nominal.as_ref(),
                position_funnel: &u.position_funnel,
                velocity_funnel: &u.velocity_funnel,
                params: &u.params,
            };
            let built = u.factory.build(&setup).and_then(|law| {
                if law.dof() == u.dof {
                    Ok(law)
                } else {
                    Err(format!(
                        "the law has {} joints but the robot has {}",
                        law.dof(),
                        u.dof
                    ))
                }
            });
            take(built.map(Controller::User).map_err(|why| {
                ConfigErrors::from(ConfigError::with_reason(
                    "law",
                    None,
                    0.0,
                    format!("{} could not be built: {why}", u.factory.name()),
                    "see the law's message; check its parameters (controller.params)",
                ))
            }))
        }
    }
}

/// The command history a law asks for: `max_state_delay + window` seconds of instants
/// `min_period` apart (at most [`MAX_HISTORY_SAMPLES`]).
fn build_history(
    law: &Controller,
    max_state_delay: f64,
    min_period: f64,
    errors: &mut ConfigErrors,
) -> CommandHistory {
    let Some(window) = law.history_window() else {
        return CommandHistory::none();
    };
    let span = max_state_delay + window;
    if !(window.is_finite() && window >= 0.0) {
        errors.push(
            "law",
            None,
            window,
            "the law's history window must be finite and >= 0 seconds",
            "fix the law's history_window()",
        );
        return CommandHistory::none();
    }
    // Compare in floating point before any conversion: a tiny min_period must not ask for an
    // impossible buffer.
    if (span / min_period) > (MAX_HISTORY_SAMPLES - 2) as f64 {
        errors.push(
            "min_period",
            None,
            min_period,
            "with max_state_delay and the law's history window, the command history would need more than 2^22 instants",
            "raise min_period to the real controller period, or lower the delay bounds",
        );
        return CommandHistory::none();
    }
    match CommandHistory::new(law.dof(), span, min_period) {
        Ok(h) => h,
        Err(_) => {
            errors.push(
                "min_period",
                None,
                min_period,
                "the command history cannot be allocated",
                "raise min_period or lower the delay bounds",
            );
            CommandHistory::none()
        }
    }
}

impl ControllerComponent {
    /// Builds the component from `config`, checking every parameter once and returning every
    /// problem (field paths in [`crate::FIELD_PATHS`]; a user law that cannot be built is a
    /// problem at `law`). It starts inactive with a zero command.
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
        let law = build_law(law, max_state_delay, min_period, &mut errors);
        let history = match &law {
            Some(l) if errors.0.is_empty() => {
                build_history(l, max_state_delay, min_period, &mut errors)
            }
            _ => CommandHistory::none(),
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
                history,
                reference,
                max_state_delay,
                min_period,
                stamp_tolerance,
                active: false,
                command: vec![0.0; n],
                candidate: vec![0.0; n],
                zero_diagnostics: Diagnostics::new(n),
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
        self.history.reset();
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
        self.history.reset();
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
    /// laws and a user's law without diagnostics; after a failed update see
    /// [`crate::Ppc::step`]).
    pub fn diagnostics(&self) -> &Diagnostics {
        self.law.diagnostics().unwrap_or(&self.zero_diagnostics)
    }

    /// The description of the last [`UpdateStatus::LawFailed`], if the law keeps one (a
    /// plugin's message, a Python exception and its traceback).
    pub fn failure(&self) -> Option<&str> {
        self.law.failure()
    }

    /// The command history's capacity in instants (0 if the law reads none).
    pub fn history_capacity(&self) -> usize {
        self.history.capacity()
    }

    /// The reference sample the last update that reached the law used.
    pub fn reference_sample(&self) -> ReferenceSample<'_> {
        ReferenceSample {
            t: self.r_time,
            q: &self.r,
            qd: &self.rd,
            qdd: &self.rdd,
            derivatives: self.law.uses_reference_derivatives(),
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
        if self.law.uses_reference_derivatives() {
            self.reference
                .derivatives(tr, &mut self.r, &mut self.rd, &mut self.rdd);
        } else {
            // The PPC laws use x_d only.
            self.reference.value(tr, &mut self.r);
        }
        self.r_time = tr;
        if let Err(e) = self.history.advance(t) {
            return S::History(e);
        }
        let input = ControlInput {
            t,
            stamp,
            q: m.q,
            qd: m.qd,
            q_ref: &self.r,
            qd_ref: &self.rd,
            qdd_ref: &self.rdd,
        };
        let status = self
            .law
            .step(&input, &mut self.history, &mut self.candidate);
        self.last = Some((t, stamp));
        if status.wrote_output() {
            if let Some((joint, &value)) = self
                .candidate
                .iter()
                .enumerate()
                .find(|(_, x)| !x.is_finite())
            {
                return S::NonFiniteCommand { joint, value };
            }
            crate::copy_slice(&mut self.command, &self.candidate);
            self.history.hold(t, &self.command);
        }
        match status {
            StepStatus::Ok => S::Ok,
            StepStatus::Clamped(v) => S::Clamped(v),
            StepStatus::FunnelLeft(v) => S::FunnelLeft(v),
            StepStatus::History(e) => S::History(e),
            StepStatus::Failed { code } => S::LawFailed { code },
            // The lengths and the measurement were checked above: what remains non-finite is
            // the reference, a funnel, or the output.
            StepStatus::NonFiniteInput | StepStatus::BadInput => S::NonFiniteResult,
        }
    }
}
