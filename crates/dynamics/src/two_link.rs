//! The paper's planar two-link arm in closed form (SPEC section 6).
//!
//! Links rotate about parallel horizontal axes; angles are measured from the horizontal, so
//! gravity acts through `cos q1` and `cos(q1 + q2)`. Centres of mass sit at `L_i / 2` and `I_i`
//! is each link's inertia about its centre of mass.
//!
//! ```text
//! M11 = I1 + I2 + L1^2 (m1/4 + m2) + m2 (L2^2/4 + L1 L2 cos q2)
//! M12 = M21 = I2 + m2 (L2^2/4 + (1/2) L1 L2 cos q2)
//! M22 = I2 + m2 L2^2/4
//! h   = (1/2) m2 L1 L2 sin q2
//! C   = [[-h qd2, -h (qd1 + qd2)], [h qd1, 0]]
//! G1  = (1/2) m1 g L1 cos q1 + m2 g (L1 cos q1 + (1/2) L2 cos(q1 + q2))
//! G2  = (1/2) m2 g L2 cos(q1 + q2)
//! ```

/// How the `cos q2` cross terms of the inertia matrix are read (SPEC section 8, item 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum InertiaConvention {
    /// `m2 (L2^2/4 + L1 L2 cos q2)` and `m2 (L2^2/4 + L1 L2 cos q2 / 2)`: the standard
    /// planar 2R arm, for which `Mdot - 2C` is skew-symmetric.
    #[default]
    Standard,
    /// The paper's printed text taken literally: `m2 L2^2/4 + L1 L2 cos q2` and
    /// `m2 L2^2/4 + L1 L2 cos q2 / 2` (no `m2` on the cosine terms). Dimensionally inconsistent
    /// and not passive with the printed `C`; kept only for sensitivity studies.
    Literal,
}

/// Physical parameters of the planar two-link arm (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoLinkParams {
    /// Mass of link 1 `m1` \[kg\].
    pub m1: f64,
    /// Mass of link 2 `m2` \[kg\].
    pub m2: f64,
    /// Length of link 1 `L1` \[m\].
    pub l1: f64,
    /// Length of link 2 `L2` \[m\].
    pub l2: f64,
    /// Inertia of link 1 about its centre of mass `I1` \[kg m^2\].
    pub i1: f64,
    /// Inertia of link 2 about its centre of mass `I2` \[kg m^2\].
    pub i2: f64,
    /// Gravitational acceleration `g` \[m/s^2\] (0 switches gravity off).
    pub g: f64,
    /// Reading of the inertia cross terms.
    pub inertia: InertiaConvention,
}

impl TwoLinkParams {
    /// The paper's arm: `m1 = 0.8, m2 = 0.5, L1 = 0.4, L2 = 0.2, I1 = 0.6, I2 = 0.4, g = 9.81`.
    pub const PAPER: TwoLinkParams = TwoLinkParams {
        m1: 0.8,
        m2: 0.5,
        l1: 0.4,
        l2: 0.2,
        i1: 0.6,
        i2: 0.4,
        g: 9.81,
        inertia: InertiaConvention::Standard,
    };

    /// Coefficient of `cos q2` in `M11` (twice the one in `M12`).
    fn cross(&self) -> f64 {
        match self.inertia {
            InertiaConvention::Standard => self.m2 * self.l1 * self.l2,
            InertiaConvention::Literal => self.l1 * self.l2,
        }
    }

    /// `M(q)` as `[[M11, M12], [M21, M22]]`.
    pub fn mass(&self, q: [f64; 2]) -> [[f64; 2]; 2] {
        let c2 = q[1].cos();
        let cross = self.cross();
        let m22 = self.i2 + self.m2 * self.l2 * self.l2 / 4.0;
        let m12 = m22 + 0.5 * cross * c2;
        let m11 = self.i1 + m22 + self.l1 * self.l1 * (self.m1 / 4.0 + self.m2) + cross * c2;
        [[m11, m12], [m12, m22]]
    }

    /// `C(q, qd)` as printed in SPEC section 6 (Christoffel form for the standard inertia).
    pub fn coriolis(&self, q: [f64; 2], qd: [f64; 2]) -> [[f64; 2]; 2] {
        let h = 0.5 * self.m2 * self.l1 * self.l2 * q[1].sin();
        [[-h * qd[1], -h * (qd[0] + qd[1])], [h * qd[0], 0.0]]
    }

    /// `G(q)`.
    pub fn gravity(&self, q: [f64; 2]) -> [f64; 2] {
        let c1 = q[0].cos();
        let c12 = (q[0] + q[1]).cos();
        let g2 = 0.5 * self.m2 * self.g * self.l2 * c12;
        let g1 = 0.5 * self.m1 * self.g * self.l1 * c1 + self.m2 * self.g * self.l1 * c1 + g2;
        [g1, g2]
    }

    /// `C(q, qd) qd + G(q)`, the nonlinear effects.
    pub fn nle(&self, q: [f64; 2], qd: [f64; 2]) -> [f64; 2] {
        let h = 0.5 * self.m2 * self.l1 * self.l2 * q[1].sin();
        let g = self.gravity(q);
        [
            -h * qd[1] * qd[0] - h * (qd[0] + qd[1]) * qd[1] + g[0],
            h * qd[0] * qd[0] + g[1],
        ]
    }

    /// Forward dynamics `qdd = M^-1 (tau - C qd - G)`, by the closed-form 2x2 inverse.
    /// Returns `None` if `M` is singular (non-physical parameters).
    pub fn forward_dynamics(&self, q: [f64; 2], qd: [f64; 2], tau: [f64; 2]) -> Option<[f64; 2]> {
        // M, C qd + G and the 2x2 solve inline, with one sin_cos for q2 (three transcendental
        // calls in all): this is the plant's inner loop, four times per RK4 step.
        let (s2, c2) = q[1].sin_cos();
        let cross = self.cross();
        let m22 = self.i2 + self.m2 * self.l2 * self.l2 / 4.0;
        let m12 = m22 + 0.5 * cross * c2;
        let m11 = self.i1 + m22 + self.l1 * self.l1 * (self.m1 / 4.0 + self.m2) + cross * c2;
        let h = 0.5 * self.m2 * self.l1 * self.l2 * s2;
        let c1 = q[0].cos();
        let c12 = (q[0] + q[1]).cos();
        let g2 = 0.5 * self.m2 * self.g * self.l2 * c12;
        let g1 = (0.5 * self.m1 + self.m2) * self.g * self.l1 * c1 + g2;
        let b1 = tau[0] - (-h * qd[1] * qd[0] - h * (qd[0] + qd[1]) * qd[1] + g1);
        let b2 = tau[1] - (h * qd[0] * qd[0] + g2);
        let det = m11 * m22 - m12 * m12;
        if det == 0.0 || det.is_nan() {
            return None;
        }
        Some([(m22 * b1 - m12 * b2) / det, (m11 * b2 - m12 * b1) / det])
    }

    /// Potential energy `V(q)` with `G = dV/dq`:
    /// `V = (1/2) m1 g L1 sin q1 + m2 g (L1 sin q1 + (1/2) L2 sin(q1 + q2))`.
    pub fn potential_energy(&self, q: [f64; 2]) -> f64 {
        let s1 = q[0].sin();
        let s12 = (q[0] + q[1]).sin();
        0.5 * self.m1 * self.g * self.l1 * s1
            + self.m2 * self.g * (self.l1 * s1 + 0.5 * self.l2 * s12)
    }
}
