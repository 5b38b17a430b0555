//! Forward kinematics: the placement of every body in the world, and the potential energy.
//!
//! ```text
//! (R_i, p_i)   = placement of body i in body i-1 (see the module docs of `chain`)
//! oR_i = oR_{i-1} R_i,   op_i = op_{i-1} + oR_{i-1} p_i,   (oR_{-1}, op_{-1}) = (1, 0)
//! V(q) = - sum_i m_i g . oc_i   (oc_i the world centre of mass of body i)
//! ```

use super::{Body, Chain, ChainData};
use nalgebra::{Matrix3, Vector3};

/// World placement of the next body, given its parent's world placement and its local one.
#[inline(always)]
pub(crate) fn compose(
    or: &Matrix3<f64>,
    op: &Vector3<f64>,
    r: &Matrix3<f64>,
    p: &Vector3<f64>,
) -> (Matrix3<f64>, Vector3<f64>) {
    (or * r, op + or * p)
}

/// Calls `f(i, body_i, oR_i, op_i)` with the world placement of every body, base to tip: the
/// one forward-kinematics loop of the algorithms that need world coordinates. Allocation-free.
#[inline(always)]
pub(crate) fn for_each_world_placement(
    chain: &Chain,
    q: &[f64],
    mut f: impl FnMut(usize, &Body, &Matrix3<f64>, &Vector3<f64>),
) {
    let mut or = Matrix3::identity();
    let mut op = Vector3::zeros();
    for (i, (b, &qi)) in chain.bodies.iter().zip(q).enumerate() {
        let (r, p) = b.placement(qi);
        (or, op) = if i == 0 {
            (r, p)
        } else {
            compose(&or, &op, &r, &p)
        };
        f(i, b, &or, &op);
    }
}

/// Potential energy `V(q) = -g . sum_i (m_i oc_i)`, zero with every centre of mass at the
/// world origin.
pub(crate) fn potential_energy(chain: &Chain, q: &[f64]) -> f64 {
    let mut moment = Vector3::zeros();
    for_each_world_placement(chain, q, |_, b, or, op| {
        moment += or * b.inertia.h + b.inertia.m * op;
    });
    -chain.gravity.dot(&moment)
}

/// World placements `(orot, opos)`, world inertias `oi` and world motion subspaces `os` of
/// every body (the forward pass of the Coriolis algorithm).
#[inline(always)]
pub(crate) fn world_pass(chain: &Chain, ws: &mut ChainData, q: &[f64]) {
    for_each_world_placement(chain, q, |i, b, or, op| {
        ws.orot[i] = *or;
        ws.opos[i] = *op;
        ws.oi[i] = b.inertia.to_parent(or, op);
        ws.os[i] = b.world_s(or, op);
    });
}
