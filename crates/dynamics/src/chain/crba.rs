//! Composite rigid body algorithm (CRBA): the joint-space inertia matrix `M(q)`.
//!
//! Featherstone's recursion in body coordinates (as Pinocchio's `crba` with the LOCAL
//! convention); with z-aligned joints `S_j^T F` is a single component of `F`:
//!
//! ```text
//! forward,  i = 0..n-1:  X_i = motion transform parent -> body i at q_i;  IC_i = I_i
//! backward, i = n-1..0:  F = IC_i S_i,   M_ii = S_i^T F
//!                        for j = i-1..0:  F = X_{j+1}^T F,   M_ij = M_ji = S_j^T F
//!                        IC_{i-1} += X_i^T IC_i X_i        (composite inertia, parent coordinates)
//! ```
//!
//! A world-coordinates variant (composites as plain sums, `M_ij = oS_j^T IC_i oS_i`) was
//! measured as fast on the 6- and 7-DOF arms and slower on the 2-link; this one is kept.

use super::spatial::force_to_parent;
use super::{Chain, ChainData};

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
        let mut f = ws.oi[i].mul_motion(&b.s_times(1.0));
        mass[i * n + i] = b.s_dot(&f);
        for j in (0..i).rev() {
            f = force_to_parent(&ws.rot[j + 1], &ws.pos[j + 1], &f);
            let mij = chain.bodies[j].s_dot(&f);
            mass[i * n + j] = mij;
            mass[j * n + i] = mij;
        }
        if i > 0 {
            let c = ws.oi[i].to_parent(&ws.rot[i], &ws.pos[i]);
            ws.oi[i - 1] += c;
        }
    }
}
