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

/// A normalised error that reached `+-1`, where the transform `T` is undefined, or (in a
/// [`StepStatus::Clamped`]) that passed the clamp policy's `clamp_at`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Violation {
    /// Joint index, 0-based.
    pub joint: usize,
    /// Stage of the normalised error.
    pub stage: Stage,
    /// The normalised error, unclamped (`|value| >= 1` when the funnel was left).
    pub value: f64,
}

impl Violation {
    /// Whether the error left the funnel, `|value| >= 1` (a clamp between `clamp_at` and 1
    /// did not).
    pub fn left_funnel(&self) -> bool {
        self.value.abs() >= 1.0
    }
}

/// Outcome of one controller step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StepStatus {
    /// The output was computed.
    Ok,
    /// A normalised error passed `clamp_at` (policy [`crate::OnViolation::Clamp`]) and was
    /// held at `+-clamp_at`; the output was computed from the clamped value. The violation
    /// is the step's first clamped error, or its first that left the funnel
    /// ([`Violation::left_funnel`]) if one did.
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
    /// The law failed for a reason of its own (a user's law: a plugin's negative return code,
    /// a Python exception); `code` is the law's number. The output was not written.
    Failed {
        /// The law's error code (a plugin's return value; `-1` for a Python exception).
        code: i32,
    },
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

    /// The status for a person: its name, its value, and what to do ([`code::hint`]), e.g.
    /// `STAMP_TOO_OLD (value 0.00801): the measurement is older ... raise
    /// delay.state.tolerance ...`. Allocates: not for the real-time path.
    pub fn message(&self) -> String {
        let mut s = self.name().to_string();
        if self.joint >= 0 {
            s.push_str(&format!(" (joint {})", self.joint + 1));
        }
        if self.value != 0.0 {
            s.push_str(&format!(" (value {})", self.value));
        }
        let hint = code::hint(self.code).to_str().unwrap_or("");
        if !hint.is_empty() {
            s.push_str(": ");
            s.push_str(hint);
        }
        s
    }
}

/// What every front end (the simulator, `ppc controller`, the C ABI, Python) does with a
/// status of the controller component: one policy, one table ([`verdict`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// A new command was written: send or apply it.
    Applied,
    /// A new command was written from a clamped normalised error: apply it, flag the run
    /// (a warning).
    Flagged,
    /// The measurement was refused as out of order or early (a stamp backwards or in the
    /// future, a time not increasing: what a real link's reordering and clock jitter give);
    /// the command is held, the run goes on, the front end counts it.
    Skipped,
    /// The run ends: the command is held and the robot must be stopped.
    Ends(EndCause),
}

/// Why a run ends on a status ([`Verdict::Ends`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EndCause {
    /// A normalised error reached `+-1` under the stop policy.
    FunnelLeft,
    /// The newest measurement is older than the controller's `max_state_delay`.
    LinkLost,
    /// A measurement, an intermediate value, the output history or the observer failed: the
    /// loop is no longer meaningful.
    Diverged,
    /// A user's law failed (its own error, or a NaN or infinite command).
    ControllerFailed,
    /// The caller broke the contract (wrong lengths, an inactive component, an observer
    /// updated off its period, an unknown code): a bug of the caller.
    CallerError,
}

impl Verdict {
    /// `"applied"`, `"flagged"`, `"skipped"`, or the end's `"funnel_left"`, `"link_lost"`,
    /// `"diverged"`, `"controller_failed"`, `"caller_error"`.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Applied => "applied",
            Verdict::Flagged => "flagged",
            Verdict::Skipped => "skipped",
            Verdict::Ends(EndCause::FunnelLeft) => "funnel_left",
            Verdict::Ends(EndCause::LinkLost) => "link_lost",
            Verdict::Ends(EndCause::Diverged) => "diverged",
            Verdict::Ends(EndCause::ControllerFailed) => "controller_failed",
            Verdict::Ends(EndCause::CallerError) => "caller_error",
        }
    }

    /// Whether the run ends.
    pub fn ends_run(self) -> bool {
        matches!(self, Verdict::Ends(_))
    }
}

/// The one status policy, by code (controller and observer codes alike):
///
/// | codes | verdict |
/// |---|---|
/// | `OK` | applied |
/// | `CLAMPED` | flagged |
/// | `STAMP_BACKWARDS`, `STAMP_IN_FUTURE`, `TIME_NOT_INCREASING` | skipped |
/// | `FUNNEL_LEFT` | ends: funnel left |
/// | `STAMP_TOO_OLD` | ends: link lost |
/// | `NON_FINITE_MEASUREMENT`, `NON_FINITE_TIME`, `HISTORY`, `NON_FINITE_RESULT`, `NON_FINITE_TORQUE` | ends: diverged |
/// | `NON_FINITE_COMMAND`, `LAW_FAILED` | ends: controller failed |
/// | `WRONG_LENGTH`, `NOT_ACTIVE`, `PERIOD_MISMATCH`, any other | ends: caller error |
pub fn verdict(c: u32) -> Verdict {
    use code::*;
    match c {
        OK => Verdict::Applied,
        CLAMPED => Verdict::Flagged,
        STAMP_BACKWARDS | STAMP_IN_FUTURE | TIME_NOT_INCREASING => Verdict::Skipped,
        FUNNEL_LEFT => Verdict::Ends(EndCause::FunnelLeft),
        STAMP_TOO_OLD => Verdict::Ends(EndCause::LinkLost),
        NON_FINITE_MEASUREMENT
        | NON_FINITE_TIME
        | HISTORY
        | NON_FINITE_RESULT
        | NON_FINITE_TORQUE => Verdict::Ends(EndCause::Diverged),
        NON_FINITE_COMMAND | LAW_FAILED => Verdict::Ends(EndCause::ControllerFailed),
        _ => Verdict::Ends(EndCause::CallerError),
    }
}

/// The stable status codes of [`StatusRecord::code`] (never renumbered; new codes are added
/// at the end). `C` = the controller component, `O` = the observer component.
///
/// | code | name | by | joint | value |
/// |---|---|---|---|---|
/// | 0 | `OK` | C, O | -1 | 0 |
/// | 1 | `CLAMPED` | C | the joint | the unclamped normalised error, `> clamp_at` in magnitude (stage 1 or 2) |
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
/// | 15 | `NON_FINITE_COMMAND` | C | the joint | the law's output for that joint (NaN or infinite; the command is held) |
/// | 16 | `LAW_FAILED` | C | -1 | the law's own error code (a user's law: a plugin's return value, `-1` for a Python exception) |
pub mod code {
    /// The update was done.
    pub const OK: u32 = 0;
    /// A normalised error passed `clamp_at` and was clamped; the command was computed.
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
    /// The law's output is NaN or infinite (a user's law); the command is held.
    pub const NON_FINITE_COMMAND: u32 = 15;
    /// The law failed for a reason of its own (a user's law); the command is held.
    pub const LAW_FAILED: u32 = 16;

    /// The largest code in use.
    pub const LAST: u32 = LAW_FAILED;

    /// What to do about a status a user can fix by configuration, in one sentence naming
    /// the key to change (empty for the others): shown by every front end where a status
    /// becomes a message (`ppc controller`, Python's `Status.message`, the C API's
    /// `ppc_status_hint`). A C string, so that the C API returns it as it is.
    pub fn hint(code: u32) -> &'static core::ffi::CStr {
        match code {
            STAMP_TOO_OLD => c"the measurement is older than the controller accepts (its max_state_delay): a real link jitters; raise delay.state.tolerance in the scenario (the extra age accepted over the delay model), or max_state_delay for a controller built from parameters",
            HISTORY => c"updates came faster than min_period, the shortest interval the output history was sized for (a scenario's sim.control_period): update at most once per min_period, or configure min_period as the shortest interval between updates",
            STAMP_IN_FUTURE => c"the stamp is later than t: the two clocks disagree; measure t and the stamp on one clock, or raise the stamp tolerance",
            PERIOD_MISMATCH => c"the observer was updated after another interval than its period: update it every period (the scenario's sim.dt, or sim.control_period with sim.sampled_observer)",
            NOT_ACTIVE => c"the component is not active: call activate first",
            _ => c"",
        }
    }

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
            NON_FINITE_COMMAND => "NON_FINITE_COMMAND",
            LAW_FAILED => "LAW_FAILED",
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

/// In words, for messages: [`UpdateStatus::describe`] with the controller's own name for
/// the bound of the state delay (front ends that know the scenario key call `describe`).
///
/// [`UpdateStatus::describe`]: crate::component::UpdateStatus::describe
impl std::fmt::Display for crate::component::UpdateStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.describe("max_state_delay"))
    }
}

/// In words, for messages: [`ObserverUpdateStatus::describe`].
///
/// [`ObserverUpdateStatus::describe`]: crate::observer::ObserverUpdateStatus::describe
impl std::fmt::Display for crate::observer::ObserverUpdateStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.describe())
    }
}
