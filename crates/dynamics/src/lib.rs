//! Manipulator dynamics `M(q) qdd + C(q, qd) qd + G(q) = tau` over an immutable [`Model`] and a
//! reusable [`Data`] workspace (the Pinocchio shape).
//!
//! A [`Model`] describes a robot; [`Model::new_data`] allocates every buffer once; the
//! `compute_*` methods and [`Model::forward_dynamics`] then write into named [`Data`] fields and
//! never allocate, so they can run inside a real-time loop.
//!
//! Matrices are row-major `n x n` slices (`data.mass[i * n + j] = M_ij`), vectors are `n`-slices,
//! where `n = model.dof()`. Passing slices of another length is a programming error and panics;
//! callers size their buffers from `dof()` once, at construction.
//!
//! ```
//! use ppc_dynamics::{Model, TwoLinkParams};
//!
//! let model = Model::two_link(TwoLinkParams::PAPER).unwrap();
//! let mut data = model.new_data();
//! model.compute_mass_matrix(&mut data, &[0.0, 0.0]);
//! assert!((data.mass[0] - 1.157).abs() < 1e-12);            // M11 at q2 = 0
//! model.compute_gravity(&mut data, &[0.0, 0.0]);
//! assert!((data.gravity[0] - 4.0221).abs() < 1e-12);         // G1 at q = 0, N m
//! let qdd = model.forward_dynamics(&mut data, &[0.0, 0.0], &[0.0, 0.0], &[4.0221, 0.4905]);
//! assert!(qdd.iter().all(|a| a.abs() < 1e-12));             // gravity exactly compensated
//! ```

pub mod linalg;
mod two_link;

pub use two_link::{InertiaConvention, TwoLinkParams};

/// Why a model cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// A physical parameter is out of its range (e.g. a zero or negative mass).
    #[error("parameter `{name}` = {value}: {why}")]
    BadParameter {
        /// The parameter's name.
        name: &'static str,
        /// The offending value.
        value: f64,
        /// What the value must satisfy.
        why: &'static str,
    },
}

/// The closed set of robot descriptions.
#[derive(Debug, Clone, PartialEq)]
enum Kind {
    TwoLink(TwoLinkParams),
}

/// An immutable robot description. Build one, then allocate a [`Data`] with
/// [`Model::new_data`] and call the algorithms with both.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    kind: Kind,
    name: String,
}

/// The workspace of a [`Model`]: outputs of the algorithms and scratch space, allocated once.
#[derive(Debug, Clone)]
pub struct Data {
    n: usize,
    /// `M(q)`, row-major `n x n`, written by [`Model::compute_mass_matrix`].
    pub mass: Vec<f64>,
    /// `C(q, qd)`, row-major `n x n`, written by [`Model::compute_coriolis`].
    pub coriolis: Vec<f64>,
    /// `G(q)`, length `n`, written by [`Model::compute_gravity`].
    pub gravity: Vec<f64>,
    /// `C(q, qd) qd + G(q)`, length `n`, written by [`Model::compute_nle`].
    pub nle: Vec<f64>,
    /// `qdd`, length `n`, written by [`Model::forward_dynamics`].
    pub qdd: Vec<f64>,
    /// Cholesky factor scratch, `n x n`.
    factor: Vec<f64>,
    /// Vector scratch, length `n`.
    scratch: Vec<f64>,
}

impl Data {
    /// Number of joints this workspace was sized for.
    pub fn dof(&self) -> usize {
        self.n
    }
}

fn check_positive(name: &'static str, value: f64) -> Result<(), ModelError> {
    if value > 0.0 && value.is_finite() {
        Ok(())
    } else {
        Err(ModelError::BadParameter { name, value, why: "must be finite and > 0" })
    }
}

impl Model {
    /// The paper's planar two-link arm (SPEC section 6) with the given parameters.
    /// Masses, lengths and inertias must be finite and positive; `g` finite.
    pub fn two_link(p: TwoLinkParams) -> Result<Model, ModelError> {
        check_positive("m1", p.m1)?;
        check_positive("m2", p.m2)?;
        check_positive("l1", p.l1)?;
        check_positive("l2", p.l2)?;
        check_positive("i1", p.i1)?;
        check_positive("i2", p.i2)?;
        if !p.g.is_finite() {
            return Err(ModelError::BadParameter { name: "g", value: p.g, why: "must be finite" });
        }
        Ok(Model { kind: Kind::TwoLink(p), name: "two_link".to_string() })
    }

    /// The robot's name (`"two_link"` for the built-in arm).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of joints `n`.
    pub fn dof(&self) -> usize {
        match &self.kind {
            Kind::TwoLink(_) => 2,
        }
    }

    /// The two-link parameters, if this is the closed-form two-link arm.
    pub fn two_link_params(&self) -> Option<&TwoLinkParams> {
        match &self.kind {
            Kind::TwoLink(p) => Some(p),
        }
    }

    /// Allocates a workspace sized for this model.
    pub fn new_data(&self) -> Data {
        let n = self.dof();
        Data {
            n,
            mass: vec![0.0; n * n],
            coriolis: vec![0.0; n * n],
            gravity: vec![0.0; n],
            nle: vec![0.0; n],
            qdd: vec![0.0; n],
            factor: vec![0.0; n * n],
            scratch: vec![0.0; n],
        }
    }

    /// Writes `M(q)` into `data.mass`.
    pub fn compute_mass_matrix(&self, data: &mut Data, q: &[f64]) {
        match &self.kind {
            Kind::TwoLink(p) => {
                let m = p.mass([q[0], q[1]]);
                data.mass.copy_from_slice(&[m[0][0], m[0][1], m[1][0], m[1][1]]);
            }
        }
    }

    /// Writes `C(q, qd)` into `data.coriolis`, the matrix for which `Mdot - 2C` is
    /// skew-symmetric (standard inertia convention).
    pub fn compute_coriolis(&self, data: &mut Data, q: &[f64], qd: &[f64]) {
        match &self.kind {
            Kind::TwoLink(p) => {
                let c = p.coriolis([q[0], q[1]], [qd[0], qd[1]]);
                data.coriolis.copy_from_slice(&[c[0][0], c[0][1], c[1][0], c[1][1]]);
            }
        }
    }

    /// Writes `G(q)` into `data.gravity`.
    pub fn compute_gravity(&self, data: &mut Data, q: &[f64]) {
        match &self.kind {
            Kind::TwoLink(p) => data.gravity.copy_from_slice(&p.gravity([q[0], q[1]])),
        }
    }

    /// Writes `C(q, qd) qd + G(q)` into `data.nle`.
    pub fn compute_nle(&self, data: &mut Data, q: &[f64], qd: &[f64]) {
        match &self.kind {
            Kind::TwoLink(p) => data.nle.copy_from_slice(&p.nle([q[0], q[1]], [qd[0], qd[1]])),
        }
    }

    /// Forward dynamics `qdd = M(q)^-1 (tau - C(q, qd) qd - G(q))`, written into `data.qdd` and
    /// returned. A singular `M` (impossible for a validated model) yields NaN, which the caller's
    /// finiteness check reports.
    pub fn forward_dynamics<'d>(
        &self,
        data: &'d mut Data,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
    ) -> &'d [f64] {
        match &self.kind {
            Kind::TwoLink(p) => {
                let a = p
                    .forward_dynamics([q[0], q[1]], [qd[0], qd[1]], [tau[0], tau[1]])
                    .unwrap_or([f64::NAN; 2]);
                data.qdd.copy_from_slice(&a);
            }
        }
        &data.qdd
    }

    /// `out = M(q) v`; also leaves `M(q)` in `data.mass`.
    pub fn mass_times(&self, data: &mut Data, q: &[f64], v: &[f64], out: &mut [f64]) {
        self.compute_mass_matrix(data, q);
        linalg::mat_vec(&data.mass, v, out);
    }

    /// `out = M(q)^-1 v` by Cholesky; also leaves `M(q)` in `data.mass`. Writes NaN if `M(q)` is
    /// not numerically positive definite.
    pub fn mass_solve(&self, data: &mut Data, q: &[f64], v: &[f64], out: &mut [f64]) {
        let n = self.dof();
        self.compute_mass_matrix(data, q);
        data.factor.copy_from_slice(&data.mass);
        out.copy_from_slice(v);
        if linalg::cholesky_in_place(&mut data.factor, n) {
            linalg::cholesky_solve(&data.factor, n, out);
        } else {
            out.fill(f64::NAN);
        }
    }

    /// Kinetic energy `(1/2) qd^T M(q) qd`; leaves `M(q)` in `data.mass`.
    pub fn kinetic_energy(&self, data: &mut Data, q: &[f64], qd: &[f64]) -> f64 {
        self.compute_mass_matrix(data, q);
        let n = self.dof();
        let mut scratch = std::mem::take(&mut data.scratch);
        linalg::mat_vec(&data.mass, qd, &mut scratch[..n]);
        let e = 0.5 * scratch.iter().zip(qd).map(|(a, b)| a * b).sum::<f64>();
        data.scratch = scratch;
        e
    }

    /// Potential energy `V(q)` with `G(q) = dV/dq`.
    pub fn potential_energy(&self, q: &[f64]) -> f64 {
        match &self.kind {
            Kind::TwoLink(p) => p.potential_energy([q[0], q[1]]),
        }
    }
}

#[cfg(test)]
mod tests;
