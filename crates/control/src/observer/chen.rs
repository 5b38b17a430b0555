//! Chen's nonlinear disturbance observer (W.-H. Chen et al., IEEE TIE 47(4), 2000; n-DOF form
//! of Mohammadi et al., Control Eng. Practice 2013), SPEC section 5.2:
//!
//! ```text
//! z'    = -L z + L (C qd + G - F - p),   p = Y qd,   L = Y M^-1(q)
//! d_hat = z + p                          =>  d_hat' = L (d - d_hat)
//! ```
//!
//! Implemented as `z += dt Y M^-1 (C qd + G - F - d_hat)`; `z(0) = -Y qd(0)` so `d_hat(0) = 0`.
//! For a constant disturbance and `Y = c I` the error decays like `exp(-c M^-1 t)`.

use ppc_dynamics::{Data, Model, linalg};

use super::ObserverStatus;
use crate::ConfigError;

/// The observer gain matrix `Y` (SPEC section 8, item 6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ChenGain {
    /// `Y = c I`.
    Identity(f64),
    /// `Y = c [[1, 0], [1, 1]]` (Chen's planar two-link choice; two joints only).
    LowerTriangular(f64),
}

/// Chen's observer (see the module docs). Allocation-free after construction.
#[derive(Debug, Clone)]
pub struct ChenObserver {
    model: Model,
    data: Data,
    /// `Y`, row-major `n x n`.
    y: Vec<f64>,
    z: Vec<f64>,
    d_hat: Vec<f64>,
    w: Vec<f64>,
    v: Vec<f64>,
}

impl ChenObserver {
    /// An observer over the nominal `model` with gain `gain`.
    pub fn new(model: Model, gain: ChenGain) -> Result<Self, ConfigError> {
        let n = model.dof();
        let (c, lower) = match gain {
            ChenGain::Identity(c) => (c, false),
            ChenGain::LowerTriangular(c) => (c, true),
        };
        if !(c > 0.0 && c.is_finite()) {
            return Err(ConfigError::new("c", None, c, "must be finite and > 0"));
        }
        if lower && n != 2 {
            return Err(ConfigError::new(
                "y",
                None,
                n as f64,
                "lower-triangular Y needs 2 joints",
            ));
        }
        let mut y = vec![0.0; n * n];
        for i in 0..n {
            y[i * n + i] = c;
        }
        if lower {
            y[2] = c; // Y_21
        }
        let data = model.new_data();
        Ok(ChenObserver {
            model,
            data,
            y,
            z: vec![0.0; n],
            d_hat: vec![0.0; n],
            w: vec![0.0; n],
            v: vec![0.0; n],
        })
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.z.len()
    }

    /// `z = -Y qd` so that `d_hat = 0`.
    pub fn reset(&mut self, _q: &[f64], qd: &[f64]) {
        if qd.len() == self.dof() {
            linalg::mat_vec(&self.y, qd, &mut self.z);
            self.z.iter_mut().for_each(|z| *z = -*z);
        }
    }

    /// `d_hat = z + Y qd`.
    pub fn estimate(&mut self, qd: &[f64]) -> &[f64] {
        if qd.len() == self.dof() {
            linalg::mat_vec(&self.y, qd, &mut self.d_hat);
            for (d, z) in self.d_hat.iter_mut().zip(&self.z) {
                *d += z;
            }
        }
        &self.d_hat
    }

    /// `z += dt Y M^-1(q) (C qd + G - F - d_hat)`.
    pub fn advance(&mut self, dt: f64, q: &[f64], qd: &[f64], f: &[f64]) -> ObserverStatus {
        let n = self.dof();
        if q.len() != n || qd.len() != n || f.len() != n {
            return ObserverStatus::BadInput;
        }
        self.estimate(qd);
        self.model.compute_nle(&mut self.data, q, qd);
        for (((w, nle), f), d) in self
            .w
            .iter_mut()
            .zip(&self.data.nle)
            .zip(f)
            .zip(&self.d_hat)
        {
            *w = nle - f - d;
        }
        self.model
            .mass_solve(&mut self.data, q, &self.w, &mut self.v);
        linalg::mat_vec(&self.y, &self.v, &mut self.w);
        if self.w.iter().any(|x| !(x * dt).is_finite()) {
            return ObserverStatus::NonFinite;
        }
        for (z, w) in self.z.iter_mut().zip(&self.w) {
            *z += dt * w;
        }
        ObserverStatus::Ok
    }
}
