//! The true robot: its model and state, integrated by the classical Runge-Kutta method with
//! the torque held over the step.

use ppc_dynamics::{Data, Model};

/// The simulated robot `M(q) qdd + C qd + G = tau` with state `(q, qd)`.
#[derive(Debug, Clone)]
pub struct Plant {
    model: Model,
    data: Data,
    q: Vec<f64>,
    qd: Vec<f64>,
    /// RK4 scratch: stage position and velocity, and the four velocity and acceleration slopes.
    stage_q: Vec<f64>,
    stage_v: Vec<f64>,
    kv: [Vec<f64>; 4],
    ka: [Vec<f64>; 4],
}

impl Plant {
    /// A plant at `(q0, qd0)`.
    pub fn new(model: Model, q0: &[f64], qd0: &[f64]) -> Plant {
        let n = model.dof();
        let z = vec![0.0; n];
        Plant {
            data: model.new_data(),
            model,
            q: q0.to_vec(),
            qd: qd0.to_vec(),
            stage_q: z.clone(),
            stage_v: z.clone(),
            kv: [z.clone(), z.clone(), z.clone(), z.clone()],
            ka: [z.clone(), z.clone(), z.clone(), z],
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
    pub fn step(&mut self, dt: f64, tau: &[f64]) -> bool {
        let n = self.q.len();
        let h = [0.0, 0.5 * dt, 0.5 * dt, dt];
        for s in 0..4 {
            if s == 0 {
                self.stage_q.copy_from_slice(&self.q);
                self.stage_v.copy_from_slice(&self.qd);
            } else {
                for i in 0..n {
                    self.stage_q[i] = self.q[i] + h[s] * self.kv[s - 1][i];
                    self.stage_v[i] = self.qd[i] + h[s] * self.ka[s - 1][i];
                }
            }
            self.kv[s].copy_from_slice(&self.stage_v);
            let a = self
                .model
                .forward_dynamics(&mut self.data, &self.stage_q, &self.stage_v, tau);
            self.ka[s].copy_from_slice(a);
        }
        let mut finite = true;
        for i in 0..n {
            let q = self.q[i]
                + dt / 6.0
                    * (self.kv[0][i] + 2.0 * self.kv[1][i] + 2.0 * self.kv[2][i] + self.kv[3][i]);
            let v = self.qd[i]
                + dt / 6.0
                    * (self.ka[0][i] + 2.0 * self.ka[1][i] + 2.0 * self.ka[2][i] + self.ka[3][i]);
            finite &= q.is_finite() && v.is_finite();
            self.stage_q[i] = q;
            self.stage_v[i] = v;
        }
        if finite {
            self.q.copy_from_slice(&self.stage_q);
            self.qd.copy_from_slice(&self.stage_v);
        }
        finite
    }
}
