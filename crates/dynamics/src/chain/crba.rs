//! Composite rigid body algorithm (CRBA): the joint-space inertia matrix `M(q)`.
//!
//! Computed in world coordinates, where composite inertias are plain sums:
//!
//! ```text
//! forward,  i = 0..n-1:  world placement (oR_i, op_i); oI_i = body inertia in the world;
//!                        oS_i = motion subspace in the world
//! backward, i = n-1..0:  IC_i = oI_i + IC_{i+1}          (composite of bodies i..n-1)
//!                        F_i  = IC_i oS_i
//!                        M_ij = M_ji = oS_j^T F_i,  j = 0..i
//! ```

use super::kinematics::compose;
use super::{Chain, ChainData};
use nalgebra::{Matrix3, Vector3};

/// Forward pass shared with the Coriolis algorithm: world placements, world inertias `oi` and
/// world motion subspaces `os`.
#[inline(always)]
pub(crate) fn world_pass(chain: &Chain, ws: &mut ChainData, q: &[f64]) {
    let mut or = Matrix3::identity();
    let mut op = Vector3::zeros();
    for (i, b) in chain.bodies.iter().enumerate() {
        let (r, p) = b.placement(q[i]);
        (or, op) = if i == 0 {
            (r, p)
        } else {
            compose(&or, &op, &r, &p)
        };
        ws.orot[i] = or;
        ws.opos[i] = op;
        ws.oi[i] = b.inertia.to_parent(&or, &op);
        ws.os[i] = b.world_s(&or, &op);
    }
}

/// Writes `M(q)` (row-major `n x n`) into `mass`.
pub(crate) fn crba(chain: &Chain, ws: &mut ChainData, q: &[f64], mass: &mut [f64]) {
    let n = chain.bodies.len();
    world_pass(chain, ws, q);
    for i in (0..n).rev() {
        if i + 1 < n {
            let child = ws.oi[i + 1];
            ws.oi[i] += child;
        }
        let f = ws.oi[i].mul_motion(&ws.os[i]);
        for j in 0..=i {
            let mij = ws.os[j].dot(&f);
            mass[i * n + j] = mij;
            mass[j * n + i] = mij;
        }
    }
}
