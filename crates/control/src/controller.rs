//! The closed set of controllers, behind one step interface.

use crate::baselines::ModelBased;
use crate::ppc::Ppc;
use crate::status::StepStatus;
use crate::{ControlInput, Diagnostics};

/// A controller: the proposed PPC, Bechlioulis's baseline (a preset of the same law), or a
/// model-based yardstick. Allocation-free `step`.
// Built once and stepped in place: the size difference between variants costs nothing, while
// boxing would add an indirection to every step.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Controller {
    /// The delay-compensating PPC, or Bechlioulis's baseline.
    Ppc(Ppc),
    /// PD + gravity or computed torque.
    ModelBased(ModelBased),
}

impl Controller {
    /// Number of joints.
    pub fn dof(&self) -> usize {
        match self {
            Controller::Ppc(c) => c.dof(),
            Controller::ModelBased(c) => c.dof(),
        }
    }

    /// The time at which the caller samples the reference for a step at `t` whose measurement
    /// is stamped `stamp`.
    pub fn reference_time(&self, t: f64, stamp: f64) -> f64 {
        match self {
            Controller::Ppc(c) => c.reference_time(t, stamp),
            Controller::ModelBased(_) => t,
        }
    }

    /// One step: `u(t)` into `u`.
    pub fn step(&mut self, input: &ControlInput<'_>, u: &mut [f64]) -> StepStatus {
        match self {
            Controller::Ppc(c) => c.step(input, u),
            Controller::ModelBased(c) => c.step(input, u),
        }
    }

    /// Back to the just-built state (no past output, zero diagnostics). Allocation-free.
    pub fn reset(&mut self) {
        match self {
            Controller::Ppc(c) => c.reset(),
            Controller::ModelBased(_) => {}
        }
    }

    /// Intermediate values of the last step.
    pub fn diagnostics(&self) -> &Diagnostics {
        match self {
            Controller::Ppc(c) => c.diagnostics(),
            Controller::ModelBased(c) => c.diagnostics(),
        }
    }
}
