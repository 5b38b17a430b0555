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

use crate::config_error::ConfigErrors;
use crate::status::StepStatus;
use crate::{ControlInput, Diagnostics};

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
    /// The output before its finiteness check.
    out: Vec<f64>,
    diagnostics: Diagnostics,
}

impl ModelBased {
    /// A controller with per-joint gains `kp > 0`, `kd > 0` over the nominal `model`; returns
    /// every problem (paths `kp`, `kd`).
    pub fn new(
        law: ModelBasedLaw,
        kp: Vec<f64>,
        kd: Vec<f64>,
        model: Model,
    ) -> Result<Self, ConfigErrors> {
        let n = model.dof();
        let mut errors = ConfigErrors::default();
        for (path, g) in [("kp", &kp), ("kd", &kd)] {
            if errors.length(path, g.len(), n) {
                for (i, &k) in g.iter().enumerate() {
                    errors.positive(
                        path,
                        Some(i),
                        k,
                        "use a positive gain, e.g. kp = 100, kd = 20",
                    );
                }
            }
        }
        if !errors.0.is_empty() {
            return Err(errors);
        }
        let data = model.new_data();
        Ok(ModelBased {
            law,
            kp,
            kd,
            model,
            data,
            accel: vec![0.0; n],
            out: vec![0.0; n],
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

    /// One step: `u(t)` into `u` (left unwritten unless every entry is finite).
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
        let out = &mut self.out;
        match self.law {
            ModelBasedLaw::PdGravity => {
                self.model.compute_gravity(&mut self.data, q);
                for i in 0..n {
                    out[i] = self.data.gravity[i]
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
                self.model.mass_times(&mut self.data, q, &self.accel, out);
                self.model.compute_nle(&mut self.data, q, qd);
                for (ui, h) in out.iter_mut().zip(&self.data.nle) {
                    *ui += h;
                }
            }
        }
        if out.iter().any(|x| !x.is_finite()) {
            return StepStatus::NonFiniteInput;
        }
        crate::copy_slice(u, out);
        StepStatus::Ok
    }
}

impl crate::ControlLaw for ModelBased {
    fn name(&self) -> &str {
        match self.law {
            ModelBasedLaw::PdGravity => "pd_gravity",
            ModelBasedLaw::ComputedTorque => "computed_torque",
        }
    }

    fn dof(&self) -> usize {
        ModelBased::dof(self)
    }

    fn update(
        &mut self,
        input: &ControlInput<'_>,
        _history: &mut crate::CommandHistory,
        u: &mut [f64],
    ) -> StepStatus {
        self.step(input, u)
    }

    fn diagnostics(&self) -> Option<&Diagnostics> {
        Some(&self.diagnostics)
    }
}
