//! Small spatial-algebra types (Featherstone's notation) on nalgebra fixed-size vectors.
//!
//! A spatial motion `m = (w, v)` is an angular velocity `w` and the linear velocity `v` of the
//! point at the frame's origin; a spatial force `f = (n, f)` is a moment `n` about the origin
//! and a force `f`. A placement `(R, p)` of a child frame in its parent holds the child's axes
//! as columns `R` and its origin `p`, both in parent coordinates. All types are `Copy` and live
//! on the stack: nothing here allocates.

use nalgebra::{Matrix3, Vector3};

/// `[a]x`, the cross-product matrix: `[a]x b = a x b`.
#[inline(always)]
pub(crate) fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// `R S R^T` for a symmetric `S`, computed on the upper triangle.
#[inline(always)]
pub(crate) fn rotate_symmetric(r: &Matrix3<f64>, s: &Matrix3<f64>) -> Matrix3<f64> {
    let t = r * s;
    let mut out = Matrix3::zeros();
    for i in 0..3 {
        for j in i..3 {
            let x = t[(i, 0)] * r[(j, 0)] + t[(i, 1)] * r[(j, 1)] + t[(i, 2)] * r[(j, 2)];
            out[(i, j)] = x;
            out[(j, i)] = x;
        }
    }
    out
}

/// `[p]x X`: each column of `X` crossed with `p` from the left.
#[inline(always)]
pub(crate) fn skew_mul(p: &Vector3<f64>, x: &Matrix3<f64>) -> Matrix3<f64> {
    Matrix3::from_columns(&[
        p.cross(&x.column(0).into_owned()),
        p.cross(&x.column(1).into_owned()),
        p.cross(&x.column(2).into_owned()),
    ])
}

/// `X [p]x`: row `i` is `X_i. x p` (as `x^T [p]x = (x x p)^T`).
#[inline(always)]
pub(crate) fn mul_skew(x: &Matrix3<f64>, p: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::from_rows(&[
        x.row(0).transpose().cross(p).transpose(),
        x.row(1).transpose().cross(p).transpose(),
        x.row(2).transpose().cross(p).transpose(),
    ])
}

/// A spatial motion vector `(w, v)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Motion {
    /// Angular part.
    pub w: Vector3<f64>,
    /// Linear part (velocity of the point at the origin).
    pub v: Vector3<f64>,
}

/// A spatial force vector `(n, f)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Force {
    /// Moment about the origin.
    pub n: Vector3<f64>,
    /// Force.
    pub f: Vector3<f64>,
}

impl Motion {
    pub(crate) const ZERO: Motion = Motion {
        w: Vector3::new(0.0, 0.0, 0.0),
        v: Vector3::new(0.0, 0.0, 0.0),
    };

    /// `self x m` (motion cross motion): `(w x m.w, w x m.v + v x m.w)`.
    #[inline(always)]
    pub(crate) fn cross_motion(&self, m: &Motion) -> Motion {
        Motion {
            w: self.w.cross(&m.w),
            v: self.w.cross(&m.v) + self.v.cross(&m.w),
        }
    }

    /// `self x* f` (motion cross force): `(w x f.n + v x f.f, w x f.f)`.
    #[inline(always)]
    pub(crate) fn cross_force(&self, f: &Force) -> Force {
        Force {
            n: self.w.cross(&f.n) + self.v.cross(&f.f),
            f: self.w.cross(&f.f),
        }
    }

    /// The power pairing `f . m = n . w + f . v`.
    #[inline(always)]
    pub(crate) fn dot(&self, f: &Force) -> f64 {
        self.w.dot(&f.n) + self.v.dot(&f.f)
    }
}

impl std::ops::Add for Motion {
    type Output = Motion;
    #[inline(always)]
    fn add(self, o: Motion) -> Motion {
        Motion {
            w: self.w + o.w,
            v: self.v + o.v,
        }
    }
}

impl std::ops::Add for Force {
    type Output = Force;
    #[inline(always)]
    fn add(self, o: Force) -> Force {
        Force {
            n: self.n + o.n,
            f: self.f + o.f,
        }
    }
}

impl std::ops::AddAssign for Force {
    #[inline(always)]
    fn add_assign(&mut self, o: Force) {
        self.n += o.n;
        self.f += o.f;
    }
}

impl Force {
    pub(crate) const ZERO: Force = Force {
        n: Vector3::new(0.0, 0.0, 0.0),
        f: Vector3::new(0.0, 0.0, 0.0),
    };
}

/// Motion from the parent's coordinates into the child's, the child placed at `(r, p)`:
/// `w_c = R^T w`, `v_c = R^T (v + w x p)`.
#[inline(always)]
pub(crate) fn motion_to_child(r: &Matrix3<f64>, p: &Vector3<f64>, m: &Motion) -> Motion {
    Motion {
        w: r.tr_mul(&m.w),
        v: r.tr_mul(&(m.v + m.w.cross(p))),
    }
}

/// Force from the child's coordinates into the parent's: `f_p = R f`, `n_p = R n + p x f_p`.
#[inline(always)]
pub(crate) fn force_to_parent(r: &Matrix3<f64>, p: &Vector3<f64>, f: &Force) -> Force {
    let fp = r * f.f;
    Force {
        n: r * f.n + p.cross(&fp),
        f: fp,
    }
}

/// The spatial inertia of a rigid body about a frame's origin, in that frame's coordinates:
/// mass `m`, first moment `h = m c` (`c` the centre of mass) and rotational inertia about the
/// origin `ibar = I_c + m ([c]x)^T [c]x`. As a 6x6 matrix `[[ibar, [h]x], [[h]x^T, m 1]]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RigidInertia {
    /// Mass.
    pub m: f64,
    /// First moment of mass `m c`.
    pub h: Vector3<f64>,
    /// Rotational inertia about the origin (symmetric).
    pub ibar: Matrix3<f64>,
}

impl RigidInertia {
    pub(crate) const ZERO: RigidInertia = RigidInertia {
        m: 0.0,
        h: Vector3::new(0.0, 0.0, 0.0),
        ibar: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// From the mass, the centre of mass `c` and the inertia `ic` about the centre of mass
    /// (all in this frame's coordinates): `ibar = ic + m (|c|^2 1 - c c^T)`.
    pub(crate) fn from_com(m: f64, c: Vector3<f64>, ic: Matrix3<f64>) -> RigidInertia {
        let ibar = ic + m * (Matrix3::identity() * c.dot(&c) - c * c.transpose());
        RigidInertia { m, h: m * c, ibar }
    }

    /// `I m = (ibar w + h x v, m v - h x w)`.
    #[inline(always)]
    pub(crate) fn mul_motion(&self, x: &Motion) -> Force {
        Force {
            n: self.ibar * x.w + self.h.cross(&x.v),
            f: self.m * x.v - self.h.cross(&x.w),
        }
    }

    /// The inertia expressed in the parent's frame, this frame placed at `(r, p)` in it:
    /// `h_p = R h + m p`, `ibar_p = R ibar R^T - [p]x [R h]x - [R h]x [p]x - m [p]x^2`.
    #[inline(always)]
    pub(crate) fn to_parent(self, r: &Matrix3<f64>, p: &Vector3<f64>) -> RigidInertia {
        let m = self.m;
        let hr = r * self.h;
        // T = R ibar; (R ibar R^T)_ij = T_i. . R_j. (symmetric: six entries).
        let t = r * self.ibar;
        // -[p][hr] - [hr][p] = -(p hr^T + hr p^T) + 2 (p . hr) 1; -m [p]^2 = m (|p|^2 1 - p p^T)
        let diag = 2.0 * p.dot(&hr) + m * p.dot(p);
        let mut ibar = Matrix3::zeros();
        for i in 0..3 {
            for j in i..3 {
                let rot = t[(i, 0)] * r[(j, 0)] + t[(i, 1)] * r[(j, 1)] + t[(i, 2)] * r[(j, 2)];
                let mut x = rot - p[i] * hr[j] - hr[i] * p[j] - m * p[i] * p[j];
                if i == j {
                    x += diag;
                }
                ibar[(i, j)] = x;
                ibar[(j, i)] = x;
            }
        }
        RigidInertia {
            m,
            h: hr + m * p,
            ibar,
        }
    }

    /// The same body with mass and inertia scaled by `s` (centre of mass unchanged).
    pub(crate) fn scaled(&self, s: f64) -> RigidInertia {
        RigidInertia {
            m: s * self.m,
            h: s * self.h,
            ibar: s * self.ibar,
        }
    }
}

impl std::ops::Add for RigidInertia {
    type Output = RigidInertia;
    #[inline(always)]
    fn add(self, o: RigidInertia) -> RigidInertia {
        RigidInertia {
            m: self.m + o.m,
            h: self.h + o.h,
            ibar: self.ibar + o.ibar,
        }
    }
}

impl std::ops::AddAssign for RigidInertia {
    #[inline(always)]
    fn add_assign(&mut self, o: RigidInertia) {
        self.m += o.m;
        self.h += o.h;
        self.ibar += o.ibar;
    }
}

/// A symmetric 6x6 articulated-body inertia `[[a, b], [b^T, c]]` (`a`, `c` symmetric), mapping
/// a motion to a force: `(a w + b v, b^T w + c v)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ArticulatedInertia {
    pub a: Matrix3<f64>,
    pub b: Matrix3<f64>,
    pub c: Matrix3<f64>,
}

impl Default for ArticulatedInertia {
    fn default() -> Self {
        ArticulatedInertia {
            a: Matrix3::zeros(),
            b: Matrix3::zeros(),
            c: Matrix3::zeros(),
        }
    }
}

impl ArticulatedInertia {
    /// The 6x6 form of a rigid inertia: `a = ibar`, `b = [h]x`, `c = m 1`.
    #[inline(always)]
    pub(crate) fn from_rigid(i: &RigidInertia) -> ArticulatedInertia {
        ArticulatedInertia {
            a: i.ibar,
            b: skew(&i.h),
            c: Matrix3::identity() * i.m,
        }
    }

    /// `I m = (a w + b v, b^T w + c v)`.
    #[inline(always)]
    pub(crate) fn mul_motion(&self, x: &Motion) -> Force {
        Force {
            n: self.a * x.w + self.b * x.v,
            f: self.b.tr_mul(&x.w) + self.c * x.v,
        }
    }

    /// `X^T I X`, the inertia in the parent's coordinates, this frame placed at `(r, p)`:
    /// rotate every block (`R a R^T`, ...), then shift the origin by `p`:
    /// `a_p = a + [p]x b^T - b [p]x - [p]x c [p]x`, `b_p = b + [p]x c`, `c_p = c`.
    /// (`a_p` is assembled as `a + K + K^T - L [p]x` with `K = [p]x b^T`, `L = [p]x c`; the
    /// symmetric blocks are computed on their upper triangle only.)
    #[inline(always)]
    pub(crate) fn to_parent(self, r: &Matrix3<f64>, p: &Vector3<f64>) -> ArticulatedInertia {
        let a = rotate_symmetric(r, &self.a);
        let c = rotate_symmetric(r, &self.c);
        let b = r * self.b * r.transpose();
        let l = skew_mul(p, &c);
        let k = skew_mul(p, &b.transpose());
        let lp = mul_skew(&l, p);
        let mut ap = Matrix3::zeros();
        for i in 0..3 {
            for j in i..3 {
                let x = a[(i, j)] + k[(i, j)] + k[(j, i)] - lp[(i, j)];
                ap[(i, j)] = x;
                ap[(j, i)] = x;
            }
        }
        ArticulatedInertia { a: ap, b: b + l, c }
    }
}

impl std::ops::AddAssign for ArticulatedInertia {
    #[inline(always)]
    fn add_assign(&mut self, o: ArticulatedInertia) {
        self.a += o.a;
        self.b += o.b;
        self.c += o.c;
    }
}
