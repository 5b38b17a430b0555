//! The super-twisting disturbance observer of the paper (SPEC section 4, eqs. 15-17):
//!
//! ```text
//! e        = x2 - x2_hat
//! x2_hat'  = M^-1(x1) (F - C(x1, x2) x2 - G(x1)) + a1 |e|^(1/2) sgn(e) + a2 e + beta phi_hat   (15)
//! phi_hat' = a3 sgn(e) + a4 e - a5 phi_hat                                                       (16)
//! d_hat    = beta M(x1) phi_hat                                                                  (17)
//! ```
//!
//! with `M, C, G` from the nominal model. Initial state: `x2_hat(0) = x2(0)`, `phi_hat(0) = 0`.

use ppc_dynamics::{Data, Model};

use super::{ObserverStatus, sgn};
use crate::config_error::ConfigErrors;

/// The gains `alpha_1..alpha_5` and `beta` (all > 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaGains {
    /// `alpha_1`, the square-root (super-twisting) injection gain.
    pub alpha1: f64,
    /// `alpha_2`, the linear injection gain.
    pub alpha2: f64,
    /// `alpha_3`, the discontinuous integral gain.
    pub alpha3: f64,
    /// `alpha_4`, the linear integral gain.
    pub alpha4: f64,
    /// `alpha_5`, the leakage of `phi_hat`.
    pub alpha5: f64,
    /// `beta`, the scaling of `phi_hat`.
    pub beta: f64,
}

impl StaGains {
    /// The paper's gains: `a1 = 3, a2 = 1, a3 = 1, a4 = 1, a5 = 0.15, beta = 1.1`.
    pub const PAPER: StaGains = StaGains {
        alpha1: 3.0,
        alpha2: 1.0,
        alpha3: 1.0,
        alpha4: 1.0,
        alpha5: 0.15,
        beta: 1.1,
    };
}

/// The super-twisting observer (see the module docs). Allocation-free after construction.
#[derive(Debug, Clone)]
pub struct SuperTwistingObserver {
    gains: StaGains,
    model: Model,
    data: Data,
    x2_hat: Vec<f64>,
    phi_hat: Vec<f64>,
    d_hat: Vec<f64>,
    /// The proposed next state and estimate, committed by [`Self::commit`].
    x2_next: Vec<f64>,
    phi_next: Vec<f64>,
    d_next: Vec<f64>,
    /// Scratch for `beta phi_hat`.
    scratch: Vec<f64>,
}

/// The paths of the six gains, in the order `alpha1..alpha5, beta`.
const GAIN_PATHS: [&str; 6] = [
    "observer.alpha1",
    "observer.alpha2",
    "observer.alpha3",
    "observer.alpha4",
    "observer.alpha5",
    "observer.beta",
];

impl SuperTwistingObserver {
    /// An observer over the nominal `model`; every gain must be finite and `> 0` (paths
    /// `observer.alpha1` ... `observer.beta`, all problems reported).
    pub fn new(model: Model, gains: StaGains) -> Result<Self, ConfigErrors> {
        let mut errors = ConfigErrors::default();
        let values = [
            gains.alpha1,
            gains.alpha2,
            gains.alpha3,
            gains.alpha4,
            gains.alpha5,
            gains.beta,
        ];
        for (path, v) in GAIN_PATHS.into_iter().zip(values) {
            errors.positive(
                path,
                None,
                v,
                "the paper's gains are alpha = (3, 1, 1, 1, 0.15), beta = 1.1",
            );
        }
        if !errors.0.is_empty() {
            return Err(errors);
        }
        let n = model.dof();
        let data = model.new_data();
        let z = vec![0.0; n];
        Ok(SuperTwistingObserver {
            gains,
            model,
            data,
            x2_hat: z.clone(),
            phi_hat: z.clone(),
            d_hat: z.clone(),
            x2_next: z.clone(),
            phi_next: z.clone(),
            d_next: z.clone(),
            scratch: z,
        })
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.x2_hat.len()
    }

    /// The gains.
    pub fn gains(&self) -> &StaGains {
        &self.gains
    }

    /// `x2_hat`, the velocity estimate.
    pub fn velocity_estimate(&self) -> &[f64] {
        &self.x2_hat
    }

    /// `phi_hat`, the estimate of `M^-1 d / beta`.
    pub fn phi_hat(&self) -> &[f64] {
        &self.phi_hat
    }

    /// `x2_hat = qd`, `phi_hat = 0` (ignored unless `qd` has one entry per joint).
    pub fn reset(&mut self, qd: &[f64]) {
        if qd.len() == self.dof() {
            self.propose_reset(qd);
            std::mem::swap(&mut self.x2_hat, &mut self.x2_next);
            std::mem::swap(&mut self.phi_hat, &mut self.phi_next);
        }
    }

    /// `d_hat = beta M(q) phi_hat` (eq. 17).
    pub fn estimate(&mut self, q: &[f64]) -> &[f64] {
        if q.len() == self.dof() {
            for (s, p) in self.scratch.iter_mut().zip(&self.phi_hat) {
                *s = self.gains.beta * p;
            }
            self.model
                .mass_times(&mut self.data, q, &self.scratch, &mut self.d_hat);
        }
        &self.d_hat
    }

    /// One explicit Euler step of (15)-(16) over `dt` from the local state `(q, qd)` and the
    /// applied torque `f`. On any problem the state is left as it was.
    pub fn advance(&mut self, dt: f64, q: &[f64], qd: &[f64], f: &[f64]) -> ObserverStatus {
        let n = self.dof();
        if q.len() != n || qd.len() != n || f.len() != n {
            return ObserverStatus::BadInput;
        }
        if self.propose_advance(dt, q, qd, f).is_err() {
            return ObserverStatus::NonFinite;
        }
        std::mem::swap(&mut self.x2_hat, &mut self.x2_next);
        std::mem::swap(&mut self.phi_hat, &mut self.phi_next);
        ObserverStatus::Ok
    }

    /// The initial state `x2_hat = qd`, `phi_hat = 0` into the proposal.
    pub(crate) fn propose_reset(&mut self, qd: &[f64]) {
        crate::copy_slice(&mut self.x2_next, qd);
        self.phi_next.fill(0.0);
    }

    /// One Euler step of (15)-(16) from the committed state into the proposal; `Err(joint)`
    /// if the new state is not finite. Slices must have one entry per joint.
    pub(crate) fn propose_advance(
        &mut self,
        dt: f64,
        q: &[f64],
        qd: &[f64],
        f: &[f64],
    ) -> Result<(), usize> {
        let n = self.dof();
        let g = self.gains;
        let accel = self.model.forward_dynamics(&mut self.data, q, qd, f);
        for i in 0..n {
            let e = qd[i] - self.x2_hat[i];
            let inject = g.alpha1 * e.abs().sqrt() * sgn(e) + g.alpha2 * e;
            let x2 = self.x2_hat[i] + dt * (accel[i] + inject + g.beta * self.phi_hat[i]);
            let phi = self.phi_hat[i]
                + dt * (g.alpha3 * sgn(e) + g.alpha4 * e - g.alpha5 * self.phi_hat[i]);
            if !(x2.is_finite() && phi.is_finite()) {
                return Err(i);
            }
            self.x2_next[i] = x2;
            self.phi_next[i] = phi;
        }
        Ok(())
    }

    /// `d_hat = beta M(q) phi_hat` of the proposed state; `Err(joint)` if not finite.
    pub(crate) fn propose_estimate(&mut self, q: &[f64]) -> Result<(), usize> {
        for (s, p) in self.scratch.iter_mut().zip(&self.phi_next) {
            *s = self.gains.beta * p;
        }
        self.model
            .mass_times(&mut self.data, q, &self.scratch, &mut self.d_next);
        super::all_finite(&self.d_next)
    }

    /// Makes the proposed state and estimate the current ones.
    pub(crate) fn commit(&mut self) {
        std::mem::swap(&mut self.x2_hat, &mut self.x2_next);
        std::mem::swap(&mut self.phi_hat, &mut self.phi_next);
        std::mem::swap(&mut self.d_hat, &mut self.d_next);
    }

    /// The committed estimate `d_hat`.
    pub(crate) fn current_estimate(&self) -> &[f64] {
        &self.d_hat
    }

    /// Zero state and estimate.
    pub(crate) fn clear(&mut self) {
        self.x2_hat.fill(0.0);
        self.phi_hat.fill(0.0);
        self.d_hat.fill(0.0);
    }
}
