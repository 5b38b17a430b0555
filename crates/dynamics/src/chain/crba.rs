//! Composite rigid body algorithm (CRBA): the joint-space inertia matrix `M(q)`.
//!
//! Featherstone's recursion in body coordinates (as Pinocchio's `crba` with the LOCAL
//! convention); with z-aligned joints `S_j^T F` is a single component of `F`:
//!
//! ```text
//! forward,  i = 0..n-1:  X_i = motion transform parent -> body i at q_i;  IC_i = I_i
//! backward, i = n-1..0:  F_i = IC_i S_i
//!                        M_ik = M_ki = S_i^T F_k,  k = i..n-1   (F_k carried into body i)
//!                        F_k = X_i^T F_k,  k = i..n-1           (carry them to the parent)
//!                        IC_{i-1} += X_i^T IC_i X_i        (composite inertia, parent coordinates)
//! ```
//!
//! A world-coordinates variant (composites as plain sums, `M_ij = oS_j^T IC_i oS_i`) was
//! measured as fast on the 6- and 7-DOF arms and slower on the 2-link; this one is kept.

use super::spatial::{Force, force_to_parent};
use super::{Axis, Chain, ChainData};
use nalgebra::Vector3;

/// Writes `M(q)` (row-major `n x n`) into `mass`.
pub(crate) fn crba(chain: &Chain, ws: &mut ChainData, q: &[f64], mass: &mut [f64]) {
    let n = chain.bodies.len();
    for (i, b) in chain.bodies.iter().enumerate() {
        let (r, p) = b.placement(q[i]);
        ws.rot[i] = r;
        ws.pos[i] = p;
        ws.oi[i] = b.inertia;
    }
    for i in (0..n).rev() {
        let b = &chain.bodies[i];
        // ws.f[k], k > i, hold F_k = IC_k S_k already carried into body i's coordinates.
        // F_i = IC_i S_i: (ibar e_z, -h x e_z) (revolute) or (h x e_z, m e_z) (prismatic).
        let ic = &ws.oi[i];
        let h = ic.h;
        ws.f[i] = match b.axis {
            Axis::Revolute => Force {
                n: ic.ibar.column(2).into_owned(),
                f: Vector3::new(-h.y, h.x, 0.0),
            },
            Axis::Prismatic => Force {
                n: Vector3::new(h.y, -h.x, 0.0),
                f: Vector3::new(0.0, 0.0, ic.m),
            },
        };
        for k in i..n {
            let mik = b.s_dot(&ws.f[k]);
            mass[i * n + k] = mik;
            mass[k * n + i] = mik;
        }
        if i > 0 {
            let (r, p) = (ws.rot[i], ws.pos[i]);
            for f in &mut ws.f[i..n] {
                *f = force_to_parent(&r, &p, f);
            }
            let c = ws.oi[i].to_parent(&r, &p);
            ws.oi[i - 1] += c;
        }
    }
}
