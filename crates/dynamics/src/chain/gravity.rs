//! Generalized gravity `G(q) = rnea(q, 0, 0)`, by composite masses in world coordinates.
//!
//! With every body at rest the base acceleration `(0, -g)` is the only one, so the force that
//! bodies `i..n-1` exert through joint `i` is `IC_i (0, -g) = (-hC_i x g, -mC_i g)`, where
//! `mC_i` and `hC_i` are the composite mass and first moment (world coordinates):
//!
//! ```text
//! G_i = -( oS_i.w . (hC_i x g) + mC_i oS_i.v . g )
//! ```
//!
//! This is `dV/dq` for `V(q) = -g . sum_k m_k oc_k`.

use super::kinematics::for_each_world_placement;
use super::{Chain, ChainData};
use nalgebra::Vector3;

/// Writes `G(q)` into `out` (length `n`). Uses `ws.os` and `ws.lin` as scratch.
pub(crate) fn gravity(chain: &Chain, ws: &mut ChainData, q: &[f64], out: &mut [f64]) {
    let n = chain.bodies.len();
    for_each_world_placement(chain, q, |i, b, or, op| {
        ws.os[i] = b.world_s(or, op);
        ws.lin[i] = or * b.inertia.h + b.inertia.m * op;
    });
    let g = chain.gravity;
    let mut mc = 0.0;
    let mut hc = Vector3::zeros();
    for i in (0..n).rev() {
        mc += chain.bodies[i].inertia.m;
        hc += ws.lin[i];
        let s = &ws.os[i];
        out[i] = -(s.w.dot(&hc.cross(&g)) + mc * s.v.dot(&g));
    }
}
