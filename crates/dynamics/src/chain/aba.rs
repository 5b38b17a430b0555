//! Articulated body algorithm (ABA): forward dynamics `qdd = M(q)^-1 (tau - C(q, qd) qd - G(q))`
//! in O(n), Featherstone's three passes in body coordinates (base acceleration `(0, -g)`):
//!
//! ```text
//! pass 1, i = 0..n-1:  v_i = X_i v_{i-1} + S_i qd_i,   c_i = v_i x S_i qd_i,
//!                      IA_i = I_i,                     pA_i = v_i x* (I_i v_i)
//! pass 2, i = n-1..0:  U_i = IA_i S_i,   D_i = S_i^T U_i,   u_i = tau_i - S_i^T pA_i
//!                      Ia = IA_i - U_i U_i^T / D_i,   pa = pA_i + Ia c_i + U_i u_i / D_i
//!                      IA_{i-1} += X_i^T Ia X_i,      pA_{i-1} += X_i^T pa
//! pass 3, i = 0..n-1:  a' = X_i a_{i-1} + c_i,   qdd_i = (u_i - U_i^T a') / D_i,
//!                      a_i = a' + S_i qdd_i
//! ```

use super::spatial::{ArticulatedInertia, Force, Motion, force_to_parent, motion_to_child};
use super::{Axis, Chain, ChainData};
use nalgebra::Vector3;

/// Writes `qdd` (length `n`).
#[allow(clippy::needless_range_loop)] // the recursions index several per-body arrays
pub(crate) fn aba(
    chain: &Chain,
    ws: &mut ChainData,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    qdd: &mut [f64],
) {
    let n = chain.bodies.len();
    for i in 0..n {
        let b = &chain.bodies[i];
        let (r, p) = b.placement(q[i]);
        let sqd = b.s_times(qd[i]);
        let v = if i == 0 {
            sqd
        } else {
            motion_to_child(&r, &p, &ws.v[i - 1]) + sqd
        };
        ws.c[i] = v.cross_motion(&sqd);
        ws.ia[i] = ArticulatedInertia::from_rigid(&b.inertia);
        ws.pa[i] = v.cross_force(&b.inertia.mul_motion(&v));
        ws.rot[i] = r;
        ws.pos[i] = p;
        ws.v[i] = v;
    }
    for i in (0..n).rev() {
        let ia = ws.ia[i];
        let (u, d) = match chain.bodies[i].axis {
            Axis::Revolute => {
                let u = Force {
                    n: ia.a.column(2).into_owned(),
                    f: ia.b.row(2).transpose(),
                };
                (u, u.n.z)
            }
            Axis::Prismatic => {
                let u = Force {
                    n: ia.b.column(2).into_owned(),
                    f: ia.c.column(2).into_owned(),
                };
                (u, u.f.z)
            }
        };
        let uu = tau[i] - chain.bodies[i].s_dot(&ws.pa[i]);
        ws.u[i] = u;
        ws.d[i] = d;
        ws.uu[i] = uu;
        if i > 0 {
            let dinv = 1.0 / d;
            let mut ia_r = ia;
            ia_r.a -= (u.n * dinv) * u.n.transpose();
            ia_r.b -= (u.n * dinv) * u.f.transpose();
            ia_r.c -= (u.f * dinv) * u.f.transpose();
            let ic = ia_r.mul_motion(&ws.c[i]);
            let k = uu * dinv;
            let pa = Force {
                n: ws.pa[i].n + ic.n + u.n * k,
                f: ws.pa[i].f + ic.f + u.f * k,
            };
            let (r, p) = (ws.rot[i], ws.pos[i]);
            ws.ia[i - 1] += ia_r.to_parent(&r, &p);
            ws.pa[i - 1] += force_to_parent(&r, &p, &pa);
        }
    }
    let mut a = Motion {
        w: Vector3::zeros(),
        v: -chain.gravity,
    };
    for i in 0..n {
        let b = &chain.bodies[i];
        a = motion_to_child(&ws.rot[i], &ws.pos[i], &a) + ws.c[i];
        let x = (ws.uu[i] - a.dot(&ws.u[i])) / ws.d[i];
        qdd[i] = x;
        a = a + b.s_times(x);
    }
}
