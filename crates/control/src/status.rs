//! The small `Copy` status that every real-time step returns instead of panicking.

use crate::delay_line::DelayLineError;

/// Which stage of the backstepping-like design a normalised error belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// The position stage: `z_i1 = e_i / lambda_i1`.
    Position,
    /// The velocity stage: `sigma_i = (x_i2 + s I_i - mu_i) / lambda_i2`.
    Velocity,
}

impl Stage {
    /// `"position"` or `"velocity"`, the names used in outputs.
    pub fn as_str(self) -> &'static str {
        match self {
            Stage::Position => "position",
            Stage::Velocity => "velocity",
        }
    }
}

/// A normalised error that reached `+-1`, where the transform `T` is undefined.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Violation {
    /// Joint index, 0-based.
    pub joint: usize,
    /// Stage of the normalised error.
    pub stage: Stage,
    /// The normalised error (`|value| >= 1`).
    pub value: f64,
}

/// Outcome of one controller step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepStatus {
    /// The output was computed.
    Ok,
    /// A normalised error reached `+-1` and was clamped to `+-(1 - 1e-9)` (policy
    /// [`crate::OnViolation::Clamp`]); the output was computed from the clamped value.
    Clamped(Violation),
    /// A normalised error reached `+-1` (policy [`crate::OnViolation::Stop`]); the output was
    /// not written and the previous one stays held.
    FunnelLeft(Violation),
    /// An input (measurement or reference) was NaN or infinite; the output was not written.
    NonFiniteInput,
    /// A slice argument had the wrong length; the output was not written.
    BadInput,
    /// The controller's own output history could not serve the integral window.
    History(DelayLineError),
}

impl StepStatus {
    /// Whether an output was written.
    pub fn wrote_output(&self) -> bool {
        matches!(self, StepStatus::Ok | StepStatus::Clamped(_))
    }
}

/// A status reduced to plain numbers, the same layout for the controller's
/// [`crate::UpdateStatus`] and the observer's [`crate::ObserverUpdateStatus`], for a C ABI or a
/// log line. `code` is one of the stable [`code`] constants.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StatusRecord {
    /// What happened (see [`code`]; stable numbers).
    pub code: u32,
    /// The joint concerned, 0-based, or `-1` if none.
    pub joint: i32,
    /// The stage of a funnel status: 0 none, 1 position, 2 velocity.
    pub stage: u32,
    /// The status's number (see [`code`] for each), 0 if none.
    pub value: f64,
}

impl StatusRecord {
    /// A record without joint or stage.
    pub(crate) const fn plain(code: u32, value: f64) -> StatusRecord {
        StatusRecord {
            code,
            joint: -1,
            stage: 0,
            value,
        }
    }

    /// A record for `joint`.
    pub(crate) fn at_joint(code: u32, joint: usize, value: f64) -> StatusRecord {
        StatusRecord {
            code,
            joint: i32::try_from(joint).unwrap_or(i32::MAX),
            stage: 0,
            value,
        }
    }

    /// A record of a funnel status.
    pub(crate) fn violation(code: u32, v: &Violation) -> StatusRecord {
        StatusRecord {
            code,
            joint: i32::try_from(v.joint).unwrap_or(i32::MAX),
            stage: match v.stage {
                Stage::Position => 1,
                Stage::Velocity => 2,
            },
            value: v.value,
        }
    }

    /// Whether the update succeeded ([`code::OK`] or [`code::CLAMPED`]).
    pub fn is_ok(&self) -> bool {
        self.code == code::OK || self.code == code::CLAMPED
    }

    /// The constant's name of `self.code` (`"OK"`, `"FUNNEL_LEFT"`, ...), `"UNKNOWN"` otherwise.
    pub fn name(&self) -> &'static str {
        code::name(self.code)
    }
}

/// The stable status codes of [`StatusRecord::code`] (never renumbered; new codes are added
/// at the end). `C` = the controller component, `O` = the observer component.
///
/// | code | name | by | joint | value |
/// |---|---|---|---|---|
/// | 0 | `OK` | C, O | -1 | 0 |
/// | 1 | `CLAMPED` | C | the joint | the unclamped normalised error (stage 1 or 2) |
/// | 2 | `FUNNEL_LEFT` | C | the joint | the normalised error, `>= 1` in magnitude (stage 1 or 2) |
/// | 3 | `NON_FINITE_MEASUREMENT` | C, O | the joint | the value of `q` or `qd` |
/// | 4 | `NON_FINITE_TIME` | C, O | -1 | the value of `t` or of the stamp |
/// | 5 | `STAMP_BACKWARDS` | C | -1 | `stamp - previous stamp` (< 0) |
/// | 6 | `STAMP_IN_FUTURE` | C | -1 | `stamp - t` (> the stamp tolerance) |
/// | 7 | `STAMP_TOO_OLD` | C | -1 | `tau_s = t - stamp` (> max_state_delay) |
/// | 8 | `TIME_NOT_INCREASING` | C | -1 | `t - previous t` (<= 0) |
/// | 9 | `WRONG_LENGTH` | C, O | -1 | the length given |
/// | 10 | `NOT_ACTIVE` | C, O | -1 | 0 |
/// | 11 | `HISTORY` | C | -1 | the time asked of the output history |
/// | 12 | `NON_FINITE_RESULT` | C, O | the joint, or -1 | 0 (an intermediate, the output or the observer's state would be NaN or infinite) |
/// | 13 | `NON_FINITE_TORQUE` | O | the joint | the applied torque's value |
/// | 14 | `PERIOD_MISMATCH` | O | -1 | `t - t_last` (not the configured period within its tolerance) |
pub mod code {
    /// The update was done.
    pub const OK: u32 = 0;
    /// A normalised error reached `+-1` and was clamped; the command was computed.
    pub const CLAMPED: u32 = 1;
    /// A normalised error reached `+-1`; the command was not updated.
    pub const FUNNEL_LEFT: u32 = 2;
    /// A measured `q` or `qd` is NaN or infinite.
    pub const NON_FINITE_MEASUREMENT: u32 = 3;
    /// `t` or the stamp is NaN or infinite.
    pub const NON_FINITE_TIME: u32 = 4;
    /// The stamp is older than the previous update's stamp.
    pub const STAMP_BACKWARDS: u32 = 5;
    /// The stamp lies after `t` by more than the stamp tolerance.
    pub const STAMP_IN_FUTURE: u32 = 6;
    /// `tau_s = t - stamp` exceeds the configured `max_state_delay`.
    pub const STAMP_TOO_OLD: u32 = 7;
    /// `t` is not later than the previous update's `t`.
    pub const TIME_NOT_INCREASING: u32 = 8;
    /// A slice has the wrong length.
    pub const WRONG_LENGTH: u32 = 9;
    /// The component is not active.
    pub const NOT_ACTIVE: u32 = 10;
    /// The controller's output history could not serve the integral window.
    pub const HISTORY: u32 = 11;
    /// A result would be NaN or infinite.
    pub const NON_FINITE_RESULT: u32 = 12;
    /// The applied torque given to the observer is NaN or infinite.
    pub const NON_FINITE_TORQUE: u32 = 13;
    /// The observer was updated after a time other than its period.
    pub const PERIOD_MISMATCH: u32 = 14;

    /// The name of a code (`"OK"`, ...), `"UNKNOWN"` for an unknown number.
    pub fn name(code: u32) -> &'static str {
        match code {
            OK => "OK",
            CLAMPED => "CLAMPED",
            FUNNEL_LEFT => "FUNNEL_LEFT",
            NON_FINITE_MEASUREMENT => "NON_FINITE_MEASUREMENT",
            NON_FINITE_TIME => "NON_FINITE_TIME",
            STAMP_BACKWARDS => "STAMP_BACKWARDS",
            STAMP_IN_FUTURE => "STAMP_IN_FUTURE",
            STAMP_TOO_OLD => "STAMP_TOO_OLD",
            TIME_NOT_INCREASING => "TIME_NOT_INCREASING",
            WRONG_LENGTH => "WRONG_LENGTH",
            NOT_ACTIVE => "NOT_ACTIVE",
            HISTORY => "HISTORY",
            NON_FINITE_RESULT => "NON_FINITE_RESULT",
            NON_FINITE_TORQUE => "NON_FINITE_TORQUE",
            PERIOD_MISMATCH => "PERIOD_MISMATCH",
            _ => "UNKNOWN",
        }
    }
}

/// In words, for messages (the joint 1-based, as the scenario keys count).
impl std::fmt::Display for Violation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the {} stage's normalised error of joint {} reached {} (the funnel is |value| < 1)",
            self.stage.as_str(),
            self.joint + 1,
            self.value
        )
    }
}

/// In words, for messages: what a non-`Ok` update means for the user (never a Rust value).
impl std::fmt::Display for crate::component::UpdateStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        use crate::component::UpdateStatus as S;
        match self {
            S::Ok => write!(f, "the command was computed"),
            S::Clamped(v) => write!(f, "{v}; clamped"),
            S::FunnelLeft(v) => write!(f, "{v}; the command is held"),
            S::NonFiniteMeasurement { joint, value } => write!(
                f,
                "the measurement of joint {} is not finite ({value})",
                joint + 1
            ),
            S::NonFiniteTime { value } => {
                write!(f, "the time or the stamp is not finite ({value})")
            }
            S::StampBackwards { stamp, previous } => write!(
                f,
                "the measurement's stamp {stamp} s is older than the previous update's, {previous} s"
            ),
            S::StampInFuture { stamp, t } => write!(
                f,
                "the measurement's stamp {stamp} s lies after the controller's time {t} s"
            ),
            S::StampTooOld { tau_s, max } => write!(
                f,
                "the measurement is {tau_s} s old (tau_s), more than the {max} s the controller's history was sized for (max_state_delay)"
            ),
            S::TimeNotIncreasing { t, previous } => write!(
                f,
                "the time {t} s is not after the previous update's, {previous} s"
            ),
            S::WrongLength { got, expected } => {
                write!(f, "{got} values were given for {expected} joints")
            }
            S::NotActive => write!(f, "the controller is not active"),
            S::History(e) => write!(f, "the controller's output history failed: {e}"),
            S::NonFiniteResult => {
                write!(f, "a value of the law or the command would not be finite")
            }
        }
    }
}

/// In words, for messages.
impl std::fmt::Display for crate::observer::ObserverUpdateStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        use crate::observer::ObserverUpdateStatus as S;
        match self {
            S::Ok => write!(f, "the estimate was updated"),
            S::NotActive => write!(f, "the observer is not active"),
            S::WrongLength { got, expected } => {
                write!(f, "{got} values were given for {expected} joints")
            }
            S::NonFiniteTime { value } => write!(f, "the time is not finite ({value})"),
            S::NonFiniteMeasurement { joint, value } => write!(
                f,
                "the measurement of joint {} is not finite ({value})",
                joint + 1
            ),
            S::NonFiniteTorque { joint, value } => write!(
                f,
                "the applied torque of joint {} is not finite ({value})",
                joint + 1
            ),
            S::PeriodMismatch { elapsed, period } => write!(
                f,
                "{elapsed} s passed since the previous update, not the observer's period {period} s"
            ),
            S::NonFiniteState { joint } => {
                write!(f, "the estimate of joint {} would not be finite", joint + 1)
            }
        }
    }
}
