//! Recursive Newton-Euler algorithm (RNEA): inverse dynamics `tau = M(q) qdd + C(q, qd) qd + G(q)`.
//!
//! Featherstone's formulation in body coordinates, with the base accelerating at `-g` so that
//! gravity needs no separate term:
//!
//! ```text
//! forward,  i = 0..n-1 (parent i-1; v_{-1} = 0, a_{-1} = (0, -g)):
//!   X_i  = motion transform parent -> body i at q_i
//!   v_i  = X_i v_{i-1} + S_i qd_i
//!   a_i  = X_i a_{i-1} + S_i qdd_i + v_i x S_i qd_i
//!   f_i  = I_i a_i + v_i x* (I_i v_i)
//! backward, i = n-1..0:
//!   tau_i = S_i^T f_i,   f_{i-1} += X_i^T f_i
//! ```
//!
//! `rnea(q, qd, 0)` is the nonlinear-effects vector `C qd + G`, and `rnea(q, 0, 0)` is `G`.
//!
//! [`mass_times`] is the same recursion at zero velocity and zero gravity, which leaves only
//! `M(q) x`, in O(n) without forming `M`:
//!
//! ```text
//! forward,  i = 0..n-1:  a_i = X_i a_{i-1} + S_i x_i  (a_{-1} = 0),   f_i = I_i a_i
//! backward, i = n-1..0:  (M x)_i = S_i^T f_i,   f_{i-1} += X_i^T f_i
//! ```

use super::spatial::{Motion, force_to_parent, motion_to_child};
use super::{Chain, ChainData};
use nalgebra::Vector3;

/// Writes `tau = M qdd + C qd + G` into `tau` (`qdd = None` means `qdd = 0`).
/// Slices have length `n = chain.bodies.len()`.
pub(crate) fn rnea(
    chain: &Chain,
    ws: &mut ChainData,
    q: &[f64],
    qd: &[f64],
    qdd: Option<&[f64]>,
    tau: &mut [f64],
) {
    let n = chain.bodies.len();
    let a_base = Motion {
        w: Vector3::zeros(),
        v: -chain.gravity,
    };
    for i in 0..n {
        let b = &chain.bodies[i];
        let (r, p) = b.placement(q[i]);
        let sqd = b.s_times(qd[i]);
        let (v, mut a) = if i == 0 {
            (sqd, motion_to_child(&r, &p, &a_base))
        } else {
            (
                motion_to_child(&r, &p, &ws.v[i - 1]) + sqd,
                motion_to_child(&r, &p, &ws.a[i - 1]),
            )
        };
        a = a + v.cross_motion(&sqd);
        if let Some(qdd) = qdd {
            a = a + b.s_times(qdd[i]);
        }
        let iv = b.inertia.mul_motion(&v);
        ws.f[i] = b.inertia.mul_motion(&a) + v.cross_force(&iv);
        ws.rot[i] = r;
        ws.pos[i] = p;
        ws.v[i] = v;
        ws.a[i] = a;
    }
    for i in (0..n).rev() {
        let f = ws.f[i];
        tau[i] = chain.bodies[i].s_dot(&f);
        if i > 0 {
            ws.f[i - 1] += force_to_parent(&ws.rot[i], &ws.pos[i], &f);
        }
    }
}

/// Writes `out = M(q) x` (all slices of length `n`), the recursion in the module docs.
pub(crate) fn mass_times(chain: &Chain, ws: &mut ChainData, q: &[f64], x: &[f64], out: &mut [f64]) {
    let n = chain.bodies.len();
    let mut a = Motion::ZERO;
    for i in 0..n {
        let b = &chain.bodies[i];
        let (r, p) = b.placement(q[i]);
        a = if i == 0 {
            b.s_times(x[i])
        } else {
            motion_to_child(&r, &p, &a) + b.s_times(x[i])
        };
        ws.f[i] = b.inertia.mul_motion(&a);
        ws.rot[i] = r;
        ws.pos[i] = p;
    }
    for i in (0..n).rev() {
        let f = ws.f[i];
        out[i] = chain.bodies[i].s_dot(&f);
        if i > 0 {
            ws.f[i - 1] += force_to_parent(&ws.rot[i], &ws.pos[i], &f);
        }
    }
}
