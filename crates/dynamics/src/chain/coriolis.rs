//! The Coriolis matrix `C(q, qd)` of the Christoffel symbols, `C_ij = sum_k Gamma_ijk qd_k` with
//! `Gamma_ijk = (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) / 2`, so that `Mdot = C + C^T` and
//! `C qd` is the Coriolis and centrifugal torque.
//!
//! The algorithm is the body-level factorization of Echeandia & Wensing (2021), which is also
//! what Pinocchio's `computeCoriolisMatrix` evaluates. In world coordinates each body `k`
//! contributes `J_k^T (I_k Jdot_k + B_k J_k)` with
//!
//! ```text
//! B_k = (1/2) (v_k x* I_k - I_k v_k x + (I_k v_k) xbar*),     (f xbar* v := v x* f)
//! ```
//!
//! (so `B_k + B_k^T = dI_k/dt`). Written out with `I_k = [[Ibar, [h]x], [[h]x^T, m]]`,
//! `v_k = (w, v)` and momentum `I_k v_k = (nu, l)`, the lower-right and upper-right blocks
//! vanish and
//!
//! ```text
//! B_k = [[ (1/2)([w]x Ibar - Ibar [w]x) - (1/2)(h v^T + v h^T) + (h . v) 1 - (1/2)[nu]x , 0 ],
//!        [ -[l]x                                                                  , 0 ]]
//! ```
//!
//! For a serial chain both `J_k` columns `i` and `j` are non-zero exactly for `k >= max(i, j)`,
//! so with composites `IC_m = sum_{k>=m} I_k`, `BC_m = sum_{k>=m} B_k` (plain sums in world
//! coordinates), `oSdot_j = v_j x oS_j`:
//!
//! ```text
//! C_ij = oS_i^T (IC_m oSdot_j + BC_m oS_j),   m = max(i, j)
//! ```

use super::kinematics::world_pass;
use super::spatial::{Force, Motion, skew};
use super::{Chain, ChainData};
use nalgebra::{Matrix3, Vector3};

/// Writes `C(q, qd)` (row-major `n x n`) into `out`.
#[allow(clippy::needless_range_loop)] // the recursions index several per-body arrays
pub(crate) fn coriolis(chain: &Chain, ws: &mut ChainData, q: &[f64], qd: &[f64], out: &mut [f64]) {
    let n = chain.bodies.len();
    world_pass(chain, ws, q);
    let mut ov = Motion::ZERO;
    for i in 0..n {
        let s = ws.os[i];
        ov = ov
            + Motion {
                w: s.w * qd[i],
                v: s.v * qd[i],
            };
        ws.osd[i] = ov.cross_motion(&s);
        let oi = &ws.oi[i];
        let mom = oi.mul_motion(&ov);
        let p = skew(&ov.w) * oi.ibar;
        let hv = oi.h * ov.v.transpose();
        ws.b11[i] = 0.5 * (p + p.transpose()) - 0.5 * (hv + hv.transpose())
            + Matrix3::identity() * oi.h.dot(&ov.v)
            - 0.5 * skew(&mom.n);
        ws.lin[i] = mom.f;
    }
    for m in (0..n).rev() {
        if m + 1 < n {
            let (ic, b, l) = (ws.oi[m + 1], ws.b11[m + 1], ws.lin[m + 1]);
            ws.oi[m] += ic;
            ws.b11[m] += b;
            ws.lin[m] += l;
        }
        let s = ws.os[m];
        let ic = &ws.oi[m];
        let b11 = &ws.b11[m];
        let l = &ws.lin[m];
        // Row m, columns j <= m: (IC S_m) . Sdot_j + (BC^T S_m) . S_j.
        let ics = ic.mul_motion(&s);
        let bts = Force {
            n: b11.tr_mul(&s.w) + l.cross(&s.v),
            f: Vector3::zeros(),
        };
        // Column m, rows i < m: S_i . (IC Sdot_m + BC S_m).
        let icsd = ic.mul_motion(&ws.osd[m]);
        let col = Force {
            n: icsd.n + b11 * s.w,
            f: icsd.f - l.cross(&s.w),
        };
        for j in 0..=m {
            out[m * n + j] = ws.osd[j].dot(&ics) + ws.os[j].w.dot(&bts.n);
        }
        for i in 0..m {
            out[i * n + m] = ws.os[i].dot(&col);
        }
    }
}
