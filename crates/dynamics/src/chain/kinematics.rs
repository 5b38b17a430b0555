//! Forward kinematics: the placement of every body in the world, and the potential energy.
//!
//! ```text
//! (R_i, p_i)   = placement of body i in body i-1 (see the module docs of `chain`)
//! oR_i = oR_{i-1} R_i,   op_i = op_{i-1} + oR_{i-1} p_i,   (oR_{-1}, op_{-1}) = (1, 0)
//! V(q) = - sum_i m_i g . oc_i   (oc_i the world centre of mass of body i)
//! ```

use super::{Chain, ChainData};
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

/// Potential energy `V(q) = -g . sum_i (m_i oc_i)`, zero with every centre of mass at the
/// world origin. Allocation-free: it keeps only the running placement on the stack.
pub(crate) fn potential_energy(chain: &Chain, q: &[f64]) -> f64 {
    let mut or = Matrix3::identity();
    let mut op = Vector3::zeros();
    let mut moment = Vector3::zeros();
    for (b, &qi) in chain.bodies.iter().zip(q) {
        let (r, p) = b.placement(qi);
        (or, op) = compose(&or, &op, &r, &p);
        moment += or * b.inertia.h + b.inertia.m * op;
    }
    -chain.gravity.dot(&moment)
}

/// World placements `(orot, opos)`, world inertias `oi` and world motion subspaces `os` of
/// every body (the forward pass of the Coriolis algorithm).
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
