//! URDF -> [`Chain`]: topology checks, fixed-joint merging, z-alignment of joint axes and
//! inertial validation.
//!
//! Merging a link `L` into body `b` through fixed joints: with `(R, p)` the placement of `L`'s
//! frame in `b`'s, and the URDF inertial `(m, c, rpy, I)` in `L`'s frame, the contribution is
//!
//! ```text
//! c_b  = R c + p,   I_c,b = (R R_rpy) I (R R_rpy)^T,
//! ibar = I_c,b + m (|c_b|^2 1 - c_b c_b^T)      (parallel-axis theorem, about b's origin)
//! ```
//!
//! and body inertias are plain sums of the contributions, all about the same origin.

use super::spatial::RigidInertia;
use super::{Axis, Body, Chain, LinkPart};
use crate::{JointInfo, JointKind, ModelError};
use nalgebra::{Matrix3, Rotation3, Unit, Vector3};
use std::collections::HashMap;

/// What [`load`] returns: the chain, the robot's name and the joint descriptions.
pub(crate) struct Loaded {
    pub chain: Chain,
    pub name: String,
    pub joints: Vec<JointInfo>,
}

fn pose(p: &urdf_rs::Pose) -> (Matrix3<f64>, Vector3<f64>) {
    let r = Rotation3::from_euler_angles(p.rpy[0], p.rpy[1], p.rpy[2]).into_inner();
    (r, Vector3::new(p.xyz[0], p.xyz[1], p.xyz[2]))
}

/// A rotation `Q` with `Q e_z = a` (`a` a unit vector): the identity for `a = e_z`, a half turn
/// about `x` for `a = -e_z`, else the shortest rotation.
fn align_z(a: &Vector3<f64>) -> Matrix3<f64> {
    let z = Vector3::z();
    if (a - z).norm() < 1e-15 {
        return Matrix3::identity();
    }
    if (a + z).norm() < 1e-15 {
        return Matrix3::new(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0);
    }
    Rotation3::rotation_between(&z, a)
        .map(|r| r.into_inner())
        .unwrap_or_else(|| {
            // a == -z up to rounding: rotate by pi about an axis perpendicular to z.
            Rotation3::from_axis_angle(&Unit::new_normalize(Vector3::x()), std::f64::consts::PI)
                .into_inner()
        })
}

/// Checks a URDF inertial and returns its inertia in its own link's frame, or `None` for a
/// massless frame (mass 0 and tensor 0), which only links fixed to another may be.
fn link_inertia(
    source: &str,
    link: &urdf_rs::Link,
    moving: bool,
) -> Result<Option<RigidInertia>, ModelError> {
    let inl = &link.inertial;
    let t = &inl.inertia;
    let m = inl.mass.value;
    let vals = [t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz];
    let empty = m == 0.0 && vals.iter().all(|v| *v == 0.0);
    if empty {
        return if moving {
            Err(ModelError::MissingInertial {
                source_name: source.to_string(),
                link: link.name.clone(),
            })
        } else {
            Ok(None)
        };
    }
    if !(m > 0.0 && m.is_finite()) {
        return Err(ModelError::BadMass {
            source_name: source.to_string(),
            link: link.name.clone(),
            mass: m,
        });
    }
    let bad = |why: String| ModelError::BadInertia {
        source_name: source.to_string(),
        link: link.name.clone(),
        why,
    };
    if vals.iter().any(|v| !v.is_finite()) {
        return Err(bad(format!("non-finite entry in {vals:?}")));
    }
    let i = Matrix3::new(
        t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz,
    );
    let e = i.symmetric_eigenvalues();
    let (lo, hi) = (e.min(), e.max());
    if lo.is_nan() || lo <= 0.0 {
        return Err(bad(format!(
            "the tensor (ixx {} ixy {} ixz {} iyy {} iyz {} izz {}) is not positive definite (smallest principal moment {lo:e})",
            t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz
        )));
    }
    let tol = 1e-9 * (e[0] + e[1] + e[2]);
    if hi > e[0] + e[1] + e[2] - hi + tol {
        return Err(bad(format!(
            "principal moments {:e}, {:e}, {:e} violate the triangle inequality (the largest must not exceed the sum of the other two)",
            e[0], e[1], e[2]
        )));
    }
    let (rr, c) = pose(&inl.origin);
    Ok(Some(RigidInertia::from_com(m, c, rr * i * rr.transpose())))
}

/// A link to visit: its index, its body (`None`: fixed to the base), and the placement of its
/// frame in that body's frame.
type Visit = (usize, Option<usize>, Matrix3<f64>, Vector3<f64>);

/// Parses URDF text into a chain. `source` names the text in error messages.
pub(crate) fn load(text: &str, source: &str) -> Result<Loaded, ModelError> {
    let robot = urdf_rs::read_from_string(text).map_err(|e| ModelError::Xml {
        source_name: source.to_string(),
        message: e.to_string(),
    })?;
    let src = || source.to_string();
    let topo = |message: String| ModelError::Topology {
        source_name: source.to_string(),
        message,
    };

    // Links by name.
    let mut index: HashMap<&str, usize> = HashMap::new();
    for (k, l) in robot.links.iter().enumerate() {
        if index.insert(l.name.as_str(), k).is_some() {
            return Err(topo(format!(
                "link `{}` is defined twice; give each link a unique name",
                l.name
            )));
        }
    }
    if robot.links.is_empty() {
        return Err(topo(
            "no <link> elements; a robot needs at least a base link and one moving joint".into(),
        ));
    }

    // Joints: kinds, endpoints, one parent per link.
    let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    for (k, j) in robot.joints.iter().enumerate() {
        use urdf_rs::JointType as T;
        match j.joint_type {
            T::Revolute | T::Continuous | T::Prismatic | T::Fixed => {}
            T::Floating | T::Planar | T::Spherical => {
                let kind = format!("{:?}", j.joint_type).to_lowercase();
                return Err(ModelError::UnsupportedJoint {
                    source_name: src(),
                    joint: j.name.clone(),
                    kind,
                });
            }
        }
        if let Some(m) = &j.mimic {
            return Err(ModelError::MimicJoint {
                source_name: src(),
                joint: j.name.clone(),
                leader: m.joint.clone(),
            });
        }
        let find = |name: &str| {
            index
                .get(name)
                .copied()
                .ok_or_else(|| ModelError::UnknownLink {
                    source_name: src(),
                    joint: j.name.clone(),
                    link: name.to_string(),
                })
        };
        let p = find(&j.parent.link)?;
        let c = find(&j.child.link)?;
        if let Some(other) = parent_joint[c] {
            return Err(topo(format!(
                "link `{}` is the child of both joint `{}` and joint `{}`; a link has at most one parent joint",
                robot.links[c].name, robot.joints[other].name, j.name
            )));
        }
        parent_joint[c] = Some(k);
        children[p].push(k);
    }
    let roots: Vec<usize> = (0..robot.links.len())
        .filter(|&k| parent_joint[k].is_none())
        .collect();
    let root = match roots.as_slice() {
        [r] => *r,
        [] => {
            return Err(topo(
                "every link has a parent joint (a kinematic loop); a tree needs one root link"
                    .into(),
            ));
        }
        many => {
            let names: Vec<&str> = many.iter().map(|&k| robot.links[k].name.as_str()).collect();
            return Err(topo(format!(
                "{} root links ({}); connect them with joints so that exactly one link has no parent",
                names.len(),
                names.join(", ")
            )));
        }
    };

    // Depth-first walk from the root. Each visited link knows its body (None: fixed to the
    // base) and its frame's placement in that body's frame.
    let mut bodies: Vec<Body> = Vec::new();
    let mut joints: Vec<JointInfo> = Vec::new();
    let mut moving_child: Vec<Option<usize>> = Vec::new(); // per body: joint index
    let mut base_moving_child: Option<usize> = None;
    let mut body_link: Vec<usize> = Vec::new();
    let mut parts: Vec<LinkPart> = Vec::new();
    let mut visited = vec![false; robot.links.len()];
    let mut stack: Vec<Visit> = vec![(root, None, Matrix3::identity(), Vector3::zeros())];
    while let Some((lk, body, lr, lp)) = stack.pop() {
        visited[lk] = true;
        let link = &robot.links[lk];
        let moving = parent_joint[lk]
            .is_some_and(|j| robot.joints[j].joint_type != urdf_rs::JointType::Fixed);
        let inertia = link_inertia(source, link, moving)?;
        let contribution = inertia
            .map(|i| i.to_parent(&lr, &lp))
            .unwrap_or(RigidInertia::ZERO);
        parts.push(LinkPart {
            name: link.name.clone(),
            body,
            inertia: contribution,
            scale: 1.0,
        });
        // Children in file order; pushed reversed below so that they are also visited in it.
        let mut next: Vec<Visit> = Vec::new();
        for &jk in &children[lk] {
            let j = &robot.joints[jk];
            let (or, op) = pose(&j.origin);
            let (jr, jp) = (lr * or, lr * op + lp);
            let child = index[j.child.link.as_str()];
            if j.joint_type == urdf_rs::JointType::Fixed {
                next.push((child, body, jr, jp));
                continue;
            }
            let slot = match body {
                Some(b) => &mut moving_child[b],
                None => &mut base_moving_child,
            };
            if let Some(other) = *slot {
                let at = match body {
                    Some(b) => robot.links[body_link[b]].name.clone(),
                    None => robot.links[root].name.clone(),
                };
                return Err(ModelError::Branching {
                    source_name: src(),
                    joint: j.name.clone(),
                    other: robot.joints[other].name.clone(),
                    link: at,
                });
            }
            *slot = Some(jk);
            let axis = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
            let norm = axis.norm();
            if !(norm > 1e-12 && norm.is_finite()) {
                return Err(ModelError::BadAxis {
                    source_name: src(),
                    joint: j.name.clone(),
                    axis: j.axis.xyz.0,
                });
            }
            let qa = align_z(&(axis / norm));
            let (kind, ax) = match j.joint_type {
                urdf_rs::JointType::Revolute => (JointKind::Revolute, Axis::Revolute),
                urdf_rs::JointType::Continuous => (JointKind::Continuous, Axis::Revolute),
                _ => (JointKind::Prismatic, Axis::Prismatic),
            };
            let (lower, upper) = match kind {
                JointKind::Continuous => (f64::NEG_INFINITY, f64::INFINITY),
                _ if j.limit.lower == 0.0 && j.limit.upper == 0.0 => {
                    (f64::NEG_INFINITY, f64::INFINITY)
                }
                _ => (j.limit.lower, j.limit.upper),
            };
            let (damping, friction) = j
                .dynamics
                .as_ref()
                .map(|d| (d.damping, d.friction))
                .unwrap_or((0.0, 0.0));
            // Body frame = joint frame rotated by Q, so the body placement is (jr Q, jp) and the
            // child link's frame sits at (Q^T, 0) in the body frame.
            let b = bodies.len();
            bodies.push(Body {
                axis: ax,
                rot0: jr * qa,
                pos0: jp,
                inertia: RigidInertia::ZERO,
            });
            moving_child.push(None);
            body_link.push(child);
            joints.push(JointInfo {
                name: j.name.clone(),
                kind,
                parent_link: robot.links[lk].name.clone(),
                child_link: j.child.link.clone(),
                lower,
                upper,
                velocity: j.limit.velocity,
                effort: j.limit.effort,
                damping,
                friction,
            });
            // The chain order requires body b's parent to be body b - 1 (or the base for b = 0).
            if body.map_or(0, |p| p + 1) != b {
                return Err(topo(format!(
                    "joint `{}` does not continue the serial chain",
                    j.name
                )));
            }
            next.push((child, Some(b), qa.transpose(), Vector3::zeros()));
        }
        stack.extend(next.into_iter().rev());
    }
    if let Some(k) = visited.iter().position(|v| !v) {
        return Err(topo(format!(
            "link `{}` is not connected to the root `{}`",
            robot.links[k].name, robot.links[root].name
        )));
    }
    if bodies.is_empty() {
        return Err(ModelError::NoMovingJoints { source_name: src() });
    }
    // File order for the link list.
    parts.sort_by_key(|p| index[p.name.as_str()]);
    let mut chain = Chain {
        bodies,
        gravity: Vector3::new(0.0, 0.0, -9.81),
        links: parts,
    };
    chain.rebuild_inertias();
    for (b, body) in chain.bodies.iter().enumerate() {
        if body.inertia.m.is_nan() || body.inertia.m <= 0.0 {
            return Err(ModelError::MissingInertial {
                source_name: src(),
                link: robot.links[body_link[b]].name.clone(),
            });
        }
    }
    Ok(Loaded {
        chain,
        name: robot.name.clone(),
        joints,
    })
}
