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
