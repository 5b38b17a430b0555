//! Forward dynamics by CRBA + Cholesky: `M(q) qdd = tau - rnea(q, qd, 0)`, with `M` from the
//! composite rigid body algorithm, the right-hand side from the recursive Newton-Euler
//! algorithm and the solve by an in-place Cholesky factorisation `M = L L^T`.
//!
//! O(n^3) in the solve, but with small constants; at n <= 7 it competes with the O(n) ABA.

use super::{Chain, ChainData, crba::crba, rnea::rnea};
use crate::linalg;

/// Writes `qdd` (length `n`), using `factor` (`n x n`) as scratch for `M` and its factor.
/// Writes NaN if `M` is not numerically positive definite.
pub(crate) fn crba_forward_dynamics(
    chain: &Chain,
    ws: &mut ChainData,
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
    factor: &mut [f64],
    qdd: &mut [f64],
) {
    let n = chain.bodies.len();
    rnea(chain, ws, q, qd, None, qdd);
    for (x, t) in qdd.iter_mut().zip(tau) {
        *x = t - *x;
    }
    crba(chain, ws, q, factor);
    if linalg::cholesky_in_place(factor, n) {
        linalg::cholesky_solve(factor, n, qdd);
    } else {
        qdd.fill(f64::NAN);
    }
}
