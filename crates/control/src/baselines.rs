//! The model-based yardsticks engineers reach for first, both delay-unaware: the delayed
//! measurement `x(theta_s)` is used as if current and the reference is taken at `t`.
//!
//! ```text
//! PD + gravity:      u = G(q) - Kp (q - q_d) - Kd (qd - qd_d)
//! computed torque:   u = M(q) (qdd_d - Kd (qd - qd_d) - Kp (q - q_d)) + C(q, qd) qd + G(q)
//! ```
//!
//! with `M, C, G` from a nominal model and diagonal gains.

use ppc_dynamics::{Data, Model};

use crate::status::StepStatus;
use crate::{ConfigError, ControlInput, Diagnostics};

/// Which model-based law.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ModelBasedLaw {
    /// PD plus gravity compensation.
    PdGravity,
    /// Computed torque (inverse dynamics) with PD on the error.
    ComputedTorque,
}

/// A delay-unaware model-based controller (see the module docs). Allocation-free `step`.
#[derive(Debug, Clone)]
pub struct ModelBased {
    law: ModelBasedLaw,
    kp: Vec<f64>,
    kd: Vec<f64>,
    model: Model,
    data: Data,
    accel: Vec<f64>,
    diagnostics: Diagnostics,
}

impl ModelBased {
    /// A controller with per-joint gains `kp > 0`, `kd > 0` over the nominal `model`.
    pub fn new(
        law: ModelBasedLaw,
        kp: Vec<f64>,
        kd: Vec<f64>,
        model: Model,
    ) -> Result<Self, ConfigError> {
        let n = model.dof();
        for (field, g) in [("kp", &kp), ("kd", &kd)] {
            if g.len() != n {
                return Err(ConfigError::new(
                    field,
                    None,
                    g.len() as f64,
                    "needs one entry per joint",
                ));
            }
            for (i, &k) in g.iter().enumerate() {
                if !(k > 0.0 && k.is_finite()) {
                    return Err(ConfigError::new(
                        field,
                        Some(i),
                        k,
                        "must be finite and > 0",
                    ));
                }
            }
        }
        let data = model.new_data();
        Ok(ModelBased {
            law,
            kp,
            kd,
            model,
            data,
            accel: vec![0.0; n],
            diagnostics: Diagnostics::new(n),
        })
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.kp.len()
    }

    /// The law.
    pub fn law(&self) -> ModelBasedLaw {
        self.law
    }

    /// Intermediate values (all zero: these laws have no normalised errors).
    pub fn diagnostics(&self) -> &Diagnostics {
        &self.diagnostics
    }

    /// One step: `u(t)` into `u`.
    pub fn step(&mut self, input: &ControlInput<'_>, u: &mut [f64]) -> StepStatus {
        let n = self.dof();
        let (q, qd) = (input.q, input.qd);
        if q.len() != n
            || qd.len() != n
            || input.q_ref.len() != n
            || input.qd_ref.len() != n
            || input.qdd_ref.len() != n
            || u.len() != n
        {
            return StepStatus::BadInput;
        }
        if q.iter()
            .chain(qd)
            .chain(input.q_ref)
            .chain(input.qd_ref)
            .chain(input.qdd_ref)
            .any(|x| !x.is_finite())
        {
            return StepStatus::NonFiniteInput;
        }
        match self.law {
            ModelBasedLaw::PdGravity => {
                self.model.compute_gravity(&mut self.data, q);
                for i in 0..n {
                    u[i] = self.data.gravity[i]
                        - self.kp[i] * (q[i] - input.q_ref[i])
                        - self.kd[i] * (qd[i] - input.qd_ref[i]);
                }
            }
            ModelBasedLaw::ComputedTorque => {
                for i in 0..n {
                    self.accel[i] = input.qdd_ref[i]
                        - self.kd[i] * (qd[i] - input.qd_ref[i])
                        - self.kp[i] * (q[i] - input.q_ref[i]);
                }
                self.model.mass_times(&mut self.data, q, &self.accel, u);
                self.model.compute_nle(&mut self.data, q, qd);
                for (ui, h) in u.iter_mut().zip(&self.data.nle) {
                    *ui += h;
                }
            }
        }
        StepStatus::Ok
    }
}
