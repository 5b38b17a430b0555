//! Generic serial chains (loaded from URDF) and their algorithms, one per file.
//!
//! # Frames
//! Body `i` is the rigid body moved by joint `i` (its URDF child link, with every link attached
//! to it by fixed joints merged in). Its parent is body `i - 1`, or the base (the URDF root
//! link, whose frame is the world frame) for `i = 0`. At load every joint frame is rotated by a
//! constant `Q_i` (with `Q_i e_z` = the URDF joint axis), so that every joint moves along or
//! about its local `z` axis: the placement of body `i` in its parent is
//!
//! ```text
//! revolute:  R_i(q) = R0_i Rz(q_i),  p_i(q) = p0_i
//! prismatic: R_i(q) = R0_i,          p_i(q) = p0_i + q_i R0_i e_z
//! ```
//!
//! with `(R0_i, p0_i)` precomputed from the URDF origins (and any fixed joints in between), and
//! the motion subspace `S_i` = `(e_z, 0)` (revolute) or `(0, e_z)` (prismatic) in body
//! coordinates. Each body's spatial inertia is expressed in that rotated body frame.
//!
//! # Workspace
//! [`ChainData`] holds per-body scratch, allocated once by `Model::new_data`; the algorithms
//! only index into it.

pub(crate) mod aba;
pub(crate) mod coriolis;
pub(crate) mod crba;
pub(crate) mod crba_fd;
pub(crate) mod gravity;
pub(crate) mod kinematics;
pub(crate) mod rnea;
pub(crate) mod spatial;
pub(crate) mod urdf;
pub(crate) mod urdf_scan;

use nalgebra::{Matrix3, Vector3};
use spatial::{ArticulatedInertia, Force, Motion, RigidInertia};

/// How a body moves relative to its parent (always along/about local `z`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Axis {
    /// Rotation about `z`.
    Revolute,
    /// Translation along `z`.
    Prismatic,
}

/// One moving body of a chain and its joint.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Body {
    /// Joint type.
    pub axis: Axis,
    /// Constant part of the placement of this body's frame in its parent's, `R0`.
    pub rot0: Matrix3<f64>,
    /// Constant part of the placement, `p0`.
    pub pos0: Vector3<f64>,
    /// Spatial inertia of the body (all merged links), in body coordinates.
    pub inertia: RigidInertia,
}

impl Body {
    /// Placement `(R_i(q), p_i(q))` of this body's frame in its parent's.
    #[inline(always)]
    pub(crate) fn placement(&self, q: f64) -> (Matrix3<f64>, Vector3<f64>) {
        match self.axis {
            Axis::Revolute => {
                let (s, c) = q.sin_cos();
                let r0 = &self.rot0;
                let c0 = r0.column(0);
                let c1 = r0.column(1);
                let r = Matrix3::from_columns(&[
                    c0 * c + c1 * s,
                    c1 * c - c0 * s,
                    r0.column(2).into_owned(),
                ]);
                (r, self.pos0)
            }
            Axis::Prismatic => (self.rot0, self.pos0 + self.rot0.column(2) * q),
        }
    }

    /// `S x`, the joint's motion for joint rate `x`, in body coordinates.
    #[inline(always)]
    pub(crate) fn s_times(&self, x: f64) -> Motion {
        match self.axis {
            Axis::Revolute => Motion {
                w: Vector3::new(0.0, 0.0, x),
                v: Vector3::zeros(),
            },
            Axis::Prismatic => Motion {
                w: Vector3::zeros(),
                v: Vector3::new(0.0, 0.0, x),
            },
        }
    }

    /// `S^T f`, the joint-space component of a body-coordinates force.
    #[inline(always)]
    pub(crate) fn s_dot(&self, f: &Force) -> f64 {
        match self.axis {
            Axis::Revolute => f.n.z,
            Axis::Prismatic => f.f.z,
        }
    }

    /// `S` expressed in the world, given this body's world placement `(R, p)`.
    #[inline(always)]
    pub(crate) fn world_s(&self, r: &Matrix3<f64>, p: &Vector3<f64>) -> Motion {
        let z = r.column(2).into_owned();
        match self.axis {
            Axis::Revolute => Motion {
                w: z,
                v: p.cross(&z),
            },
            Axis::Prismatic => Motion {
                w: Vector3::zeros(),
                v: z,
            },
        }
    }
}

/// One URDF link's own inertial contribution, kept to rescale it later.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct LinkPart {
    /// URDF link name.
    pub name: String,
    /// The body it belongs to, or `None` if it is fixed to the base (it then never moves).
    pub body: Option<usize>,
    /// Its inertia in the body's coordinates (unscaled).
    pub inertia: RigidInertia,
    /// Current mass scale factor.
    pub scale: f64,
}

/// A serial chain: bodies in order from the base, gravity, and the link bookkeeping.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Chain {
    pub bodies: Vec<Body>,
    /// Gravitational acceleration in world (root-link) coordinates.
    pub gravity: Vector3<f64>,
    /// Every URDF link, in file order.
    pub links: Vec<LinkPart>,
}

impl Chain {
    /// Recomputes each body's inertia from its links' scaled contributions.
    pub(crate) fn rebuild_inertias(&mut self) {
        for b in &mut self.bodies {
            b.inertia = RigidInertia::ZERO;
        }
        for l in &self.links {
            if let Some(i) = l.body {
                self.bodies[i].inertia += l.inertia.scaled(l.scale);
            }
        }
    }
}

/// Per-body scratch for the chain algorithms, sized once by `Model::new_data`.
/// Every vector has one entry per body.
#[derive(Debug, Clone, Default)]
pub(crate) struct ChainData {
    /// Placement of body `i` in its parent: rotation.
    pub rot: Vec<Matrix3<f64>>,
    /// Placement of body `i` in its parent: origin.
    pub pos: Vec<Vector3<f64>>,
    /// World placement of body `i`: rotation.
    pub orot: Vec<Matrix3<f64>>,
    /// World placement of body `i`: origin.
    pub opos: Vec<Vector3<f64>>,
    /// Body velocities (body coordinates, RNEA and ABA) or world velocities (Coriolis).
    pub v: Vec<Motion>,
    /// Body accelerations.
    pub a: Vec<Motion>,
    /// Body forces.
    pub f: Vec<Force>,
    /// Velocity-product accelerations `c_i = v_i x S_i qd_i` (ABA).
    pub c: Vec<Motion>,
    /// Articulated inertias (ABA).
    pub ia: Vec<ArticulatedInertia>,
    /// Articulated bias forces (ABA).
    pub pa: Vec<Force>,
    /// `U_i = IA_i S_i` (ABA).
    pub u: Vec<Force>,
    /// `D_i = S_i^T U_i` (ABA).
    pub d: Vec<f64>,
    /// `u_i = tau_i - S_i^T pA_i` (ABA).
    pub uu: Vec<f64>,
    /// World (composite) rigid inertias (CRBA, Coriolis).
    pub oi: Vec<RigidInertia>,
    /// World motion subspaces `S_i` (CRBA, Coriolis).
    pub os: Vec<Motion>,
    /// Their time derivatives `v_i x S_i` (Coriolis).
    pub osd: Vec<Motion>,
    /// The angular block of the (composite) Coriolis factor `B_i` (Coriolis).
    pub b11: Vec<Matrix3<f64>>,
    /// The (composite) linear momenta, the lower-left block of `B_i` (Coriolis).
    pub lin: Vec<Vector3<f64>>,
}

impl ChainData {
    pub(crate) fn new(n: usize) -> ChainData {
        ChainData {
            rot: vec![Matrix3::identity(); n],
            pos: vec![Vector3::zeros(); n],
            orot: vec![Matrix3::identity(); n],
            opos: vec![Vector3::zeros(); n],
            v: vec![Motion::ZERO; n],
            a: vec![Motion::ZERO; n],
            f: vec![Force::ZERO; n],
            c: vec![Motion::ZERO; n],
            ia: vec![ArticulatedInertia::default(); n],
            pa: vec![Force::ZERO; n],
            u: vec![Force::ZERO; n],
            d: vec![0.0; n],
            uu: vec![0.0; n],
            oi: vec![RigidInertia::ZERO; n],
            os: vec![Motion::ZERO; n],
            osd: vec![Motion::ZERO; n],
            b11: vec![Matrix3::zeros(); n],
            lin: vec![Vector3::zeros(); n],
        }
    }
}
