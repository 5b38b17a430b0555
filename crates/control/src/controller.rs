//! The closed set of controllers, behind one step interface.

use crate::ppc::Ppc;
use crate::status::StepStatus;
use crate::{ControlInput, Diagnostics};

/// A controller: the proposed PPC or a baseline. Allocation-free `step`.
#[derive(Debug, Clone)]
pub enum Controller {
    /// The delay-compensating PPC, or Bechlioulis's baseline (a preset of the same law).
    Ppc(Ppc),
}

impl Controller {
    /// Number of joints.
    pub fn dof(&self) -> usize {
        match self {
            Controller::Ppc(c) => c.dof(),
        }
    }

    /// The time at which the caller samples the reference for a step at `t` whose measurement
    /// is stamped `stamp`.
    pub fn reference_time(&self, t: f64, stamp: f64) -> f64 {
        match self {
            Controller::Ppc(c) => c.reference_time(t, stamp),
        }
    }

    /// One step: `u(t)` into `u`.
    pub fn step(&mut self, input: &ControlInput<'_>, u: &mut [f64]) -> StepStatus {
        match self {
            Controller::Ppc(c) => c.step(input, u),
        }
    }

    /// Intermediate values of the last step.
    pub fn diagnostics(&self) -> &Diagnostics {
        match self {
            Controller::Ppc(c) => c.diagnostics(),
        }
    }
}
