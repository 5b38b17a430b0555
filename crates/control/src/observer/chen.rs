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
use crate::config_error::ConfigErrors;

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
    gain: ChenGain,
    /// `Y`, row-major `n x n`.
    y: Vec<f64>,
    z: Vec<f64>,
    d_hat: Vec<f64>,
    /// The proposed next state and estimate, committed by [`Self::commit`].
    z_next: Vec<f64>,
    d_next: Vec<f64>,
    w: Vec<f64>,
    v: Vec<f64>,
}

impl ChenObserver {
    /// An observer over the nominal `model` with gain `gain`: `c` finite and `> 0` (path
    /// `observer.c`), the lower-triangular `Y` on two joints only (path `observer.y`).
    pub fn new(model: Model, gain: ChenGain) -> Result<Self, ConfigErrors> {
        let n = model.dof();
        let (c, lower) = match gain {
            ChenGain::Identity(c) => (c, false),
            ChenGain::LowerTriangular(c) => (c, true),
        };
        let mut errors = ConfigErrors::default();
        errors.positive("observer.c", None, c, "use a gain such as 5");
        if lower && n != 2 {
            errors.push(
                "observer.y",
                None,
                n as f64,
                "the lower-triangular Y needs 2 joints (the value is the model's joint count)",
                "use Y = c I (identity)",
            );
        }
        if !errors.0.is_empty() {
            return Err(errors);
        }
        let mut y = vec![0.0; n * n];
        for i in 0..n {
            y[i * n + i] = c;
        }
        if lower {
            y[2] = c; // Y_21
        }
        let data = model.new_data();
        let z = vec![0.0; n];
        Ok(ChenObserver {
            model,
            data,
            gain,
            y,
            z: z.clone(),
            d_hat: z.clone(),
            z_next: z.clone(),
            d_next: z.clone(),
            w: z.clone(),
            v: z,
        })
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.z.len()
    }

    /// The gain.
    pub fn gain(&self) -> ChenGain {
        self.gain
    }

    /// `z = -Y qd` so that `d_hat = 0` (ignored unless `qd` has one entry per joint).
    pub fn reset(&mut self, _q: &[f64], qd: &[f64]) {
        if qd.len() == self.dof() {
            self.propose_reset(qd);
            std::mem::swap(&mut self.z, &mut self.z_next);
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

    /// `z += dt Y M^-1(q) (C qd + G - F - d_hat)`. On any problem the state is left as it was.
    pub fn advance(&mut self, dt: f64, q: &[f64], qd: &[f64], f: &[f64]) -> ObserverStatus {
        let n = self.dof();
        if q.len() != n || qd.len() != n || f.len() != n {
            return ObserverStatus::BadInput;
        }
        if self.propose_advance(dt, q, qd, f).is_err() {
            return ObserverStatus::NonFinite;
        }
        std::mem::swap(&mut self.z, &mut self.z_next);
        ObserverStatus::Ok
    }

    /// `z = -Y qd` into the proposal.
    pub(crate) fn propose_reset(&mut self, qd: &[f64]) {
        linalg::mat_vec(&self.y, qd, &mut self.z_next);
        self.z_next.iter_mut().for_each(|z| *z = -*z);
    }

    /// One Euler step from the committed `z` into the proposal, with `d_hat` re-estimated at
    /// `qd`; `Err(joint)` if the new state is not finite. Slices must have one entry per joint.
    pub(crate) fn propose_advance(
        &mut self,
        dt: f64,
        q: &[f64],
        qd: &[f64],
        f: &[f64],
    ) -> Result<(), usize> {
        // d_hat at (q, qd) from the committed z (into d_next as scratch).
        linalg::mat_vec(&self.y, qd, &mut self.d_next);
        for (d, z) in self.d_next.iter_mut().zip(&self.z) {
            *d += z;
        }
        self.model.compute_nle(&mut self.data, q, qd);
        for (((w, nle), f), d) in self
            .w
            .iter_mut()
            .zip(&self.data.nle)
            .zip(f)
            .zip(&self.d_next)
        {
            *w = nle - f - d;
        }
        self.model
            .mass_solve(&mut self.data, q, &self.w, &mut self.v);
        linalg::mat_vec(&self.y, &self.v, &mut self.w);
        for (i, ((zn, z), w)) in self.z_next.iter_mut().zip(&self.z).zip(&self.w).enumerate() {
            let step = dt * w;
            *zn = z + step;
            if !(step.is_finite() && zn.is_finite()) {
                return Err(i);
            }
        }
        Ok(())
    }

    /// `d_hat = z + Y qd` of the proposed state; `Err(joint)` if not finite.
    pub(crate) fn propose_estimate(&mut self, qd: &[f64]) -> Result<(), usize> {
        linalg::mat_vec(&self.y, qd, &mut self.d_next);
        for (d, z) in self.d_next.iter_mut().zip(&self.z_next) {
            *d += z;
        }
        super::all_finite(&self.d_next)
    }

    /// Makes the proposed state and estimate the current ones.
    pub(crate) fn commit(&mut self) {
        std::mem::swap(&mut self.z, &mut self.z_next);
        std::mem::swap(&mut self.d_hat, &mut self.d_next);
    }

    /// The committed estimate `d_hat`.
    pub(crate) fn current_estimate(&self) -> &[f64] {
        &self.d_hat
    }

    /// Zero state and estimate.
    pub(crate) fn clear(&mut self) {
        self.z.fill(0.0);
        self.d_hat.fill(0.0);
    }
}
