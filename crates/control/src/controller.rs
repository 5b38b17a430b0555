//! The laws a [`crate::ControllerComponent`] runs: the built-in set, dispatched statically,
//! and a user's [`ControlLaw`] behind a trait object, all through one interface.

use crate::baselines::ModelBased;
use crate::law::{CommandHistory, ControlLaw};
use crate::ppc::Ppc;
use crate::status::StepStatus;
use crate::{ControlInput, Diagnostics};

/// A controller: the proposed PPC, Bechlioulis's baseline (a preset of the same law), a
/// model-based yardstick, or a user's law. Every variant is a [`ControlLaw`]; the built-in
/// ones are matched here (no indirect call on their hot path), a user's law is called through
/// its vtable.
// Built once and stepped in place: the size difference between variants costs nothing, while
// boxing would add an indirection to every step.
#[allow(clippy::large_enum_variant)]
pub enum Controller {
    /// The delay-compensating PPC, or Bechlioulis's baseline.
    Ppc(Ppc),
    /// PD + gravity or computed torque.
    ModelBased(ModelBased),
    /// A user's law (a Rust type, a C plugin, a Python object).
    User(Box<dyn ControlLaw>),
}

impl std::fmt::Debug for Controller {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Controller::Ppc(c) => f.debug_tuple("Ppc").field(c).finish(),
            Controller::ModelBased(c) => f.debug_tuple("ModelBased").field(c).finish(),
            Controller::User(c) => write!(f, "User({})", c.name()),
        }
    }
}

/// Calls `$body` with `$law` bound to the variant's law (a concrete type for the built-in
/// variants: static dispatch).
macro_rules! with_law {
    ($self:expr, $law:ident => $body:expr) => {
        match $self {
            Controller::Ppc($law) => $body,
            Controller::ModelBased($law) => $body,
            Controller::User($law) => $body,
        }
    };
}

impl Controller {
    /// The law's name (`"ppc"`, `"pd_gravity"`, a user law's own).
    pub fn name(&self) -> &str {
        with_law!(self, c => ControlLaw::name(c))
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        with_law!(self, c => ControlLaw::dof(c))
    }

    /// The time at which the caller samples the reference for a step at `t` whose measurement
    /// is stamped `stamp`.
    #[inline]
    pub fn reference_time(&self, t: f64, stamp: f64) -> f64 {
        with_law!(self, c => ControlLaw::reference_time(c, t, stamp))
    }

    /// Whether the law reads the reference's derivatives.
    #[inline]
    pub fn uses_reference_derivatives(&self) -> bool {
        with_law!(self, c => ControlLaw::uses_reference_derivatives(c))
    }

    /// How far before the stamp the law reads its command history \[s\], if it does.
    pub fn history_window(&self) -> Option<f64> {
        with_law!(self, c => ControlLaw::history_window(c))
    }

    /// One step: `u(t)` into `u`.
    #[inline]
    pub fn step(
        &mut self,
        input: &ControlInput<'_>,
        history: &mut CommandHistory,
        u: &mut [f64],
    ) -> StepStatus {
        match self {
            Controller::Ppc(c) => c.step(input, history, u),
            Controller::ModelBased(c) => c.step(input, u),
            Controller::User(c) => c.update(input, history, u),
        }
    }

    /// Back to the just-built state (zero diagnostics; a user's law's own reset).
    /// Allocation-free for the built-in laws.
    pub fn reset(&mut self) {
        with_law!(self, c => ControlLaw::reset(c))
    }

    /// Intermediate values of the last step, if the law has them.
    pub fn diagnostics(&self) -> Option<&Diagnostics> {
        with_law!(self, c => ControlLaw::diagnostics(c))
    }

    /// The description of the last [`StepStatus::Failed`], if the law keeps one.
    pub fn failure(&self) -> Option<&str> {
        with_law!(self, c => ControlLaw::failure(c))
    }

    /// The PPC law, if this is one.
    pub fn as_ppc(&self) -> Option<&Ppc> {
        match self {
            Controller::Ppc(c) => Some(c),
            _ => None,
        }
    }
}
