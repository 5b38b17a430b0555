//! The true robot behind the robot side: the [`Plant`] seam (state, one step over `dt` with a
//! held generalised force, the engine's name), our rigid-body model integrated by the
//! classical Runge-Kutta method ([`RigidBodyPlant`]), and any other engine behind the same
//! trait (a physics engine, a user's plant).

use ppc_dynamics::{Data, Model};

/// Why a plant step failed. `Copy`, so the real-time path can return it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum PlantError {
    /// The new state would not be finite (the state is left as it was).
    #[error("the state became non-finite")]
    NonFinite,
    /// The engine reported a problem of its own (e.g. a physics engine's instability
    /// warning); the text is the engine's stable name for it.
    #[error("the engine reported: {0}")]
    Engine(&'static str),
}

/// The engine that integrates a plant, for outputs (`metrics.json`'s `engine`).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct EngineInfo {
    /// Its name (`"ppc-rk4"` for ours).
    pub name: String,
    /// Its version.
    pub version: String,
    /// How it integrates (`"rk4, force held over the step"`).
    pub integrator: String,
}

/// A robot that the robot side drives: `M(q) qdd + C qd + G = tau` (or whatever an engine
/// integrates), state `(q, qd)`, advanced over `dt` with `tau` held. Implementations must not
/// allocate, lock or panic in [`Plant::step`] (the robot side's tick is real-time in `ppc
/// robot`).
pub trait Plant: Send + Sync {
    /// The joint count `n`.
    fn dof(&self) -> usize;

    /// Joint positions `q` \[rad\] (`n` entries).
    fn q(&self) -> &[f64];

    /// Joint velocities `qd` \[rad/s\] (`n` entries).
    fn qd(&self) -> &[f64];

    /// Advances the state over `dt` with the generalised force `tau` (`n` entries, N m) held;
    /// on an error the state is left as it was.
    fn step(&mut self, dt: f64, tau: &[f64]) -> Result<(), PlantError>;

    /// The engine, for outputs.
    fn engine(&self) -> EngineInfo;

    /// The joint-space mass matrix `M(q)` at the current state into `out` (`n * n`,
    /// row-major), where the engine provides it (a nominal model for an observer); `false`
    /// if it does not.
    fn mass_matrix(&mut self, out: &mut [f64]) -> bool {
        let _ = out;
        false
    }

    /// The bias `C(q, qd) qd + G(q)` at the current state into `out` (`n` entries), where the
    /// engine provides it; `false` if it does not.
    fn bias(&mut self, out: &mut [f64]) -> bool {
        let _ = out;
        false
    }
}

impl<P: Plant + ?Sized> Plant for Box<P> {
    fn dof(&self) -> usize {
        (**self).dof()
    }
    fn q(&self) -> &[f64] {
        (**self).q()
    }
    fn qd(&self) -> &[f64] {
        (**self).qd()
    }
    fn step(&mut self, dt: f64, tau: &[f64]) -> Result<(), PlantError> {
        (**self).step(dt, tau)
    }
    fn engine(&self) -> EngineInfo {
        (**self).engine()
    }
    fn mass_matrix(&mut self, out: &mut [f64]) -> bool {
        (**self).mass_matrix(out)
    }
    fn bias(&mut self, out: &mut [f64]) -> bool {
        (**self).bias(out)
    }
}

/// Our own plant: the scenario's rigid-body model (the closed-form 2-link arm or a URDF
/// chain), state `(q, qd)`, integrated by RK4 with the torque held over the step.
#[derive(Debug, Clone)]
pub struct RigidBodyPlant {
    model: Model,
    data: Data,
    q: Vec<f64>,
    qd: Vec<f64>,
    /// RK4 scratch: the stage state, and the weighted sums of the stage slopes.
    stage_q: Vec<f64>,
    stage_v: Vec<f64>,
    sum_v: Vec<f64>,
    sum_a: Vec<f64>,
}

impl RigidBodyPlant {
    /// A plant at `(q0, qd0)`.
    pub fn new(model: Model, q0: &[f64], qd0: &[f64]) -> RigidBodyPlant {
        let n = model.dof();
        RigidBodyPlant {
            data: model.new_data(),
            model,
            q: q0.to_vec(),
            qd: qd0.to_vec(),
            stage_q: vec![0.0; n],
            stage_v: vec![0.0; n],
            sum_v: vec![0.0; n],
            sum_a: vec![0.0; n],
        }
    }

    /// Joint positions.
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// Joint velocities.
    pub fn qd(&self) -> &[f64] {
        &self.qd
    }

    /// The true model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Total energy `(1/2) qd^T M qd + V(q)` (for conservation checks).
    pub fn energy(&mut self) -> f64 {
        self.model.kinetic_energy(&mut self.data, &self.q, &self.qd)
            + self.model.potential_energy(&self.q)
    }

    /// Advances the state over `dt` with `tau` held, by classical RK4:
    ///
    /// ```text
    /// k1 = f(x),  k2 = f(x + dt/2 k1),  k3 = f(x + dt/2 k2),  k4 = f(x + dt k3)
    /// x += dt/6 (k1 + 2 k2 + 2 k3 + k4),   f(q, v) = (v, FD(q, v, tau))
    /// ```
    ///
    /// Returns `false` (state left as it was) if the new state is not finite.
    ///
    /// The closed-form two-link arm takes [`rk4_fixed`] on stack arrays (the paper's plant, where
    /// loop overhead is comparable to the dynamics); every other model the slice loop below.
    /// Both evaluate the same stages in the same order; a test checks that they agree.
    #[inline]
    pub fn step(&mut self, dt: f64, tau: &[f64]) -> bool {
        if let (Some(p), [q0, q1], [v0, v1], [t0, t1, ..]) = (
            self.model.two_link_params(),
            &mut self.q[..],
            &mut self.qd[..],
            tau,
        ) {
            let p = *p;
            let tau = [*t0, *t1];
            let f = |q: &[f64; 2], v: &[f64; 2]| {
                p.forward_dynamics(*q, *v, tau).unwrap_or([f64::NAN; 2])
            };
            let (q, v) = rk4_fixed([*q0, *q1], [*v0, *v1], dt, f);
            if q.iter().chain(&v).all(|x| x.is_finite()) {
                (*q0, *q1, *v0, *v1) = (q[0], q[1], v[0], v[1]);
                return true;
            }
            return false;
        }
        self.step_slices(dt, tau)
    }

    /// The slice-based RK4 step of [`RigidBodyPlant::step`] for any model.
    pub fn step_slices(&mut self, dt: f64, tau: &[f64]) -> bool {
        // Stage s evaluates f at (stage_q, stage_v); its slope (stage_v, a) is added to the sums
        // with weight W[s], and the next stage is x + H[s] dt * slope.
        const W: [f64; 4] = [1.0, 2.0, 2.0, 1.0];
        const H: [f64; 4] = [0.5, 0.5, 1.0, 0.0];
        let n = self.q.len();
        // Equal-length re-slices let the compiler drop the bounds checks in the loops.
        let (q, qd) = (&mut self.q[..n], &mut self.qd[..n]);
        let (sq, sv) = (&mut self.stage_q[..n], &mut self.stage_v[..n]);
        let (sum_v, sum_a) = (&mut self.sum_v[..n], &mut self.sum_a[..n]);
        sq.copy_from_slice(q);
        sv.copy_from_slice(qd);
        for s in 0..4 {
            let a = &self.model.forward_dynamics(&mut self.data, sq, sv, tau)[..n];
            let (w, h) = (W[s], H[s] * dt);
            for i in 0..n {
                let v = sv[i];
                if s == 0 {
                    sum_v[i] = v;
                    sum_a[i] = a[i];
                } else {
                    sum_v[i] += w * v;
                    sum_a[i] += w * a[i];
                }
                sq[i] = q[i] + h * v;
                sv[i] = qd[i] + h * a[i];
            }
        }
        let c = dt / 6.0;
        let mut finite = true;
        for i in 0..n {
            finite &= (q[i] + c * sum_v[i]).is_finite() && (qd[i] + c * sum_a[i]).is_finite();
        }
        if finite {
            for i in 0..n {
                q[i] += c * sum_v[i];
                qd[i] += c * sum_a[i];
            }
        }
        finite
    }
}

impl Plant for RigidBodyPlant {
    fn dof(&self) -> usize {
        self.q.len()
    }
    fn q(&self) -> &[f64] {
        &self.q
    }
    fn qd(&self) -> &[f64] {
        &self.qd
    }
    #[inline]
    fn step(&mut self, dt: f64, tau: &[f64]) -> Result<(), PlantError> {
        if RigidBodyPlant::step(self, dt, tau) {
            Ok(())
        } else {
            Err(PlantError::NonFinite)
        }
    }
    fn engine(&self) -> EngineInfo {
        EngineInfo {
            name: "ppc-rk4".into(),
            version: env!("CARGO_PKG_VERSION").into(),
            integrator: "classical Runge-Kutta (RK4), force held over the step".into(),
        }
    }
    fn mass_matrix(&mut self, out: &mut [f64]) -> bool {
        let n = self.q.len();
        if out.len() != n * n {
            return false;
        }
        self.model.compute_mass_matrix(&mut self.data, &self.q);
        out.copy_from_slice(&self.data.mass);
        true
    }
    fn bias(&mut self, out: &mut [f64]) -> bool {
        if out.len() != self.q.len() {
            return false;
        }
        self.model.compute_nle(&mut self.data, &self.q, &self.qd);
        out.copy_from_slice(&self.data.nle);
        true
    }
}

/// One classical RK4 step of `q' = v, v' = f(q, v)` on stack arrays (see
/// [`RigidBodyPlant::step`]).
#[inline(always)]
pub fn rk4_fixed<const N: usize>(
    q: [f64; N],
    v: [f64; N],
    dt: f64,
    mut f: impl FnMut(&[f64; N], &[f64; N]) -> [f64; N],
) -> ([f64; N], [f64; N]) {
    let axpy = |x: &[f64; N], h: f64, y: &[f64; N]| std::array::from_fn(|i| x[i] + h * y[i]);
    let a1 = f(&q, &v);
    let (q2, v2) = (axpy(&q, 0.5 * dt, &v), axpy(&v, 0.5 * dt, &a1));
    let a2 = f(&q2, &v2);
    let (q3, v3) = (axpy(&q, 0.5 * dt, &v2), axpy(&v, 0.5 * dt, &a2));
    let a3 = f(&q3, &v3);
    let (q4, v4) = (axpy(&q, dt, &v3), axpy(&v, dt, &a3));
    let a4 = f(&q4, &v4);
    let c = dt / 6.0;
    (
        std::array::from_fn(|i| q[i] + c * (v[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i])),
        std::array::from_fn(|i| v[i] + c * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i])),
    )
}
