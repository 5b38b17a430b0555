//! URDF -> [`Chain`]: bounds and number checks ([`super::urdf_scan`]), topology checks, the
//! choice of the chain (its tip), locking of every other joint, fixed-joint merging,
//! z-alignment of joint axes and inertial validation.
//!
//! # The chain and the locked joints
//! The model is the serial chain of joints from the root link to the tip link
//! ([`UrdfOptions::tip`]; without one, the unique leaf reached through movable joints). A
//! revolute, continuous or prismatic joint is a degree of freedom iff it is on that chain, is
//! not named in [`UrdfOptions::locked`] and has no `<mimic>`. Every other movable joint is
//! *locked*: it becomes a fixed joint at the value
//!
//! ```text
//! q_j = locked[j]                          if j is named in UrdfOptions::locked
//! q_j = multiplier * q_master + offset     if j has <mimic> (q_master its master's locked value)
//! q_j = clamp(0, lower_j, upper_j)         otherwise (0 if 0 is within the joint's limits)
//! ```
//!
//! A mimic joint whose master (directly or through other mimic joints) is a degree of freedom
//! is refused: coupled degrees of freedom are not supported. A `<mimic>` on a fixed joint is
//! ignored (the joint is fixed).
//!
//! # Merging
//! Merging a link `L` into body `b` through fixed or locked joints: with `(R, p)` the
//! placement of `L`'s frame in `b`'s (each locked joint contributing its origin composed with
//! its motion at `q_j`), and the URDF inertial `(m, c, rpy, I)` in `L`'s frame, the
//! contribution is
//!
//! ```text
//! c_b  = R c + p,   I_c,b = (R R_rpy) I (R R_rpy)^T,
//! ibar = I_c,b + m (|c_b|^2 1 - c_b c_b^T)      (parallel-axis theorem, about b's origin)
//! ```
//!
//! and body inertias are plain sums of the contributions, all about the same origin. Links
//! fixed (or locked) to the root link never move and do not enter the dynamics.

use super::spatial::RigidInertia;
use super::{Axis, Body, Chain, LinkPart, urdf_scan};
use crate::{
    INERTIA_REL_TOL, JointInfo, JointKind, MAX_DOF, MAX_URDF_BYTES, ModelError, UrdfOptions,
};
use nalgebra::{Matrix3, Rotation3, Unit, Vector3};
use std::collections::HashMap;
use urdf_rs::JointType as T;

/// What [`load`] returns: the chain, the robot's name, the joint descriptions, the tip link
/// and the locked joints with their values.
pub(crate) struct Loaded {
    pub chain: Chain,
    pub name: String,
    pub joints: Vec<JointInfo>,
    pub tip: String,
    pub locked: Vec<(String, f64)>,
    /// The locked joints that follow a master through `<mimic>` (a lock of its own would be
    /// refused: its master's lock decides its value).
    pub mimics: Vec<String>,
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
/// massless frame (mass 0 and tensor 0). The tensor must be positive semi-definite and obey
/// the triangle inequalities, both up to [`INERTIA_REL_TOL`] times its trace.
fn link_inertia(source: &str, link: &urdf_rs::Link) -> Result<Option<RigidInertia>, ModelError> {
    let inl = &link.inertial;
    let t = &inl.inertia;
    let m = inl.mass.value;
    let vals = [t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz];
    if m == 0.0 && vals.iter().all(|v| *v == 0.0) {
        return Ok(None);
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
    let trace = e[0] + e[1] + e[2];
    let tol = INERTIA_REL_TOL * trace.abs();
    if lo.is_nan() || lo < -tol {
        return Err(bad(format!(
            "the tensor (ixx {} ixy {} ixz {} iyy {} iyz {} izz {}) is not positive semi-definite (smallest principal moment {lo:e}; a moment may be 0 but not below -{INERTIA_REL_TOL:e} x the trace)",
            t.ixx, t.ixy, t.ixz, t.iyy, t.iyz, t.izz
        )));
    }
    if hi > trace - hi + tol {
        return Err(bad(format!(
            "principal moments {:e}, {:e}, {:e} violate the triangle inequality (the largest must not exceed the sum of the other two)",
            e[0], e[1], e[2]
        )));
    }
    let (rr, c) = pose(&inl.origin);
    Ok(Some(RigidInertia::from_com(m, c, rr * i * rr.transpose())))
}

/// `names` as a list of quoted names, the closest to `name` (Levenshtein) first, at most 12.
fn closest_first<'a>(name: &str, names: impl Iterator<Item = &'a str>) -> String {
    let mut v: Vec<(usize, usize, &str)> = names
        .enumerate()
        .map(|(k, c)| (strsim::levenshtein(name, c), k, c))
        .collect();
    v.sort();
    const SHOWN: usize = 12;
    let mut s = v
        .iter()
        .take(SHOWN)
        .map(|(_, _, c)| format!("`{c}`"))
        .collect::<Vec<_>>()
        .join(", ");
    if v.len() > SHOWN {
        s += &format!(" and {} more", v.len() - SHOWN);
    }
    if s.is_empty() {
        s = "(none)".into();
    }
    s
}

fn is_movable(j: &urdf_rs::Joint) -> bool {
    matches!(j.joint_type, T::Revolute | T::Continuous | T::Prismatic)
}

/// `(lower, upper)` as the model reports them: unlimited for continuous joints and for
/// `<limit lower="0" upper="0">` (the URDF default when no limit is given).
fn limits(j: &urdf_rs::Joint) -> (f64, f64) {
    if j.joint_type == T::Continuous || (j.limit.lower == 0.0 && j.limit.upper == 0.0) {
        (f64::NEG_INFINITY, f64::INFINITY)
    } else {
        (j.limit.lower, j.limit.upper)
    }
}

/// The unit axis of a movable joint, or the error naming it.
fn unit_axis(source: &str, j: &urdf_rs::Joint) -> Result<Vector3<f64>, ModelError> {
    let axis = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
    let norm = axis.norm();
    if !(norm > 1e-12 && norm.is_finite()) {
        return Err(ModelError::BadAxis {
            source_name: source.to_string(),
            joint: j.name.clone(),
            axis: j.axis.xyz.0,
        });
    }
    Ok(axis / norm)
}

/// What a joint is in the model.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Role {
    /// A URDF fixed joint.
    Fixed,
    /// A degree of freedom.
    Free,
    /// A movable joint held at this value.
    Locked(f64),
}

/// A link to visit: its index, its body (`None`: fixed to the base), and the placement of its
/// frame in that body's frame.
type Visit = (usize, Option<usize>, Matrix3<f64>, Vector3<f64>);

/// Parses URDF text into a chain with the given options. `source` names the text in errors.
pub(crate) fn load(text: &str, source: &str, opts: &UrdfOptions) -> Result<Loaded, ModelError> {
    if text.len() as u64 > MAX_URDF_BYTES {
        return Err(ModelError::TooLarge {
            path: source.to_string(),
            bytes: text.len() as u64,
            limit: MAX_URDF_BYTES,
        });
    }
    urdf_scan::scan(text, source)?;
    let robot = urdf_rs::read_from_string(text).map_err(|e| ModelError::Xml {
        source_name: source.to_string(),
        message: e.to_string(),
    })?;
    let src = || source.to_string();
    let topo = |message: String| ModelError::Topology {
        source_name: source.to_string(),
        message,
    };
    let links = &robot.links;
    let joints = &robot.joints;

    // Links and joints by name.
    let mut index: HashMap<&str, usize> = HashMap::new();
    for (k, l) in links.iter().enumerate() {
        if index.insert(l.name.as_str(), k).is_some() {
            return Err(topo(format!(
                "link `{}` is defined twice; give each link a unique name",
                l.name
            )));
        }
    }
    if links.is_empty() {
        return Err(topo(
            "no <link> elements; a robot needs at least a base link and one moving joint".into(),
        ));
    }
    let mut joint_index: HashMap<&str, usize> = HashMap::new();
    for (k, j) in joints.iter().enumerate() {
        if joint_index.insert(j.name.as_str(), k).is_some() {
            return Err(topo(format!(
                "joint `{}` is defined twice; give each joint a unique name",
                j.name
            )));
        }
    }

    // Joints: kinds, endpoints, one parent per link.
    let mut parent_joint: Vec<Option<usize>> = vec![None; links.len()];
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); links.len()];
    let mut child_of: Vec<usize> = Vec::with_capacity(joints.len());
    for (k, j) in joints.iter().enumerate() {
        match j.joint_type {
            T::Revolute | T::Continuous | T::Prismatic | T::Fixed => {}
            T::Floating | T::Planar | T::Spherical => {
                let kind = match j.joint_type {
                    T::Floating => "floating",
                    T::Planar => "planar",
                    _ => "spherical",
                }
                .to_string();
                return Err(ModelError::UnsupportedJoint {
                    source_name: src(),
                    joint: j.name.clone(),
                    kind,
                });
            }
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
                links[c].name, joints[other].name, j.name
            )));
        }
        parent_joint[c] = Some(k);
        children[p].push(k);
        child_of.push(c);
    }
    let roots: Vec<usize> = (0..links.len())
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
            let names: Vec<&str> = many.iter().map(|&k| links[k].name.as_str()).collect();
            return Err(topo(format!(
                "{} root links ({}); connect them with joints so that exactly one link has no parent",
                names.len(),
                names.join(", ")
            )));
        }
    };
    // Links in breadth-first order from the root (every parent before its children).
    let mut order = vec![root];
    let mut visited = vec![false; links.len()];
    visited[root] = true;
    let mut next = 0;
    while next < order.len() {
        let lk = order[next];
        next += 1;
        for &jk in &children[lk] {
            let c = child_of[jk];
            if !visited[c] {
                visited[c] = true;
                order.push(c);
            }
        }
    }
    if let Some(k) = visited.iter().position(|v| !v) {
        return Err(topo(format!(
            "link `{}` is not connected to the root `{}` (or is part of a kinematic loop)",
            links[k].name, links[root].name
        )));
    }

    // Mimic masters (movable joints only: a <mimic> on a fixed joint is ignored).
    let mut mimic: Vec<Option<(usize, f64, f64)>> = vec![None; joints.len()];
    for (k, j) in joints.iter().enumerate() {
        let Some(mm) = j.mimic.as_ref().filter(|_| is_movable(j)) else {
            continue;
        };
        let bad = |why: String| ModelError::MimicJoint {
            source_name: src(),
            joint: j.name.clone(),
            leader: mm.joint.clone(),
            why,
        };
        let Some(&m) = joint_index.get(mm.joint.as_str()) else {
            return Err(bad(format!(
                "no joint of that name exists; valid joints (closest first): {}",
                closest_first(
                    &mm.joint,
                    joints
                        .iter()
                        .filter(|j| is_movable(j))
                        .map(|j| j.name.as_str())
                )
            )));
        };
        if !is_movable(&joints[m]) {
            return Err(bad(
                "which is a fixed joint; remove the <mimic> element or name a movable joint".into(),
            ));
        }
        mimic[k] = Some((m, mm.multiplier.unwrap_or(1.0), mm.offset.unwrap_or(0.0)));
    }
    for k in 0..joints.len() {
        let mut at = k;
        for _ in 0..=joints.len() {
            match mimic[at] {
                Some((m, _, _)) => at = m,
                None => break,
            }
        }
        if mimic[at].is_some() {
            return Err(ModelError::MimicJoint {
                source_name: src(),
                joint: joints[k].name.clone(),
                leader: joints[mimic[k].map_or(k, |m| m.0)].name.clone(),
                why: "the <mimic> elements form a cycle; at least one joint of the cycle must not mimic another".into(),
            });
        }
    }

    // The locked joints named by the options.
    let mut locked: Vec<Option<f64>> = vec![None; joints.len()];
    for (name, &value) in &opts.locked {
        let Some(&k) = joint_index.get(name.as_str()) else {
            return Err(ModelError::UnknownLockedJoint {
                source_name: src(),
                joint: name.clone(),
                valid: closest_first(
                    name,
                    joints
                        .iter()
                        .filter(|j| is_movable(j))
                        .map(|j| j.name.as_str()),
                ),
            });
        };
        let j = &joints[k];
        let bad = |why: String| ModelError::BadLock {
            source_name: src(),
            joint: name.clone(),
            value,
            why,
        };
        if !is_movable(j) {
            return Err(bad(
                "it is a fixed joint (nothing to lock); remove it from robot.lock".into(),
            ));
        }
        if let Some((m, mul, off)) = mimic[k] {
            return Err(bad(format!(
                "it mimics joint `{}` (q = {mul} q_master + {off}); lock `{}` instead",
                joints[m].name, joints[m].name
            )));
        }
        let (lo, hi) = limits(j);
        if !value.is_finite() {
            return Err(bad("the value must be finite".into()));
        }
        if value < lo || value > hi {
            return Err(bad(format!(
                "the value is outside the joint's limits [{lo}, {hi}]"
            )));
        }
        locked[k] = Some(value);
    }

    // The tip: given, or the unique leaf reached through joints that move.
    let determined = |mut k: usize| -> bool {
        loop {
            if locked[k].is_some() {
                return true;
            }
            match mimic[k] {
                Some((m, _, _)) => k = m,
                None => return false,
            }
        }
    };
    let moves = |k: usize| is_movable(&joints[k]) && !determined(k);
    let tip = match &opts.tip {
        Some(t) => *index
            .get(t.as_str())
            .ok_or_else(|| ModelError::UnknownTip {
                source_name: src(),
                tip: t.clone(),
                valid: closest_first(t, links.iter().map(|l| l.name.as_str())),
            })?,
        None => {
            let mut below = vec![false; links.len()]; // a moving joint in the link's subtree
            for &lk in order.iter().rev() {
                below[lk] = children[lk]
                    .iter()
                    .any(|&jk| moves(jk) || below[child_of[jk]]);
            }
            let leaves: Vec<usize> = (0..joints.len())
                .filter(|&jk| moves(jk) && !below[child_of[jk]])
                .map(|jk| child_of[jk])
                .collect();
            match leaves.as_slice() {
                [] => root,
                [one] => *one,
                many => {
                    let path = |mut l: usize| {
                        let mut p = vec![l];
                        while let Some(j) = parent_joint[l] {
                            l = index[joints[j].parent.link.as_str()];
                            p.push(l);
                        }
                        p.reverse();
                        p
                    };
                    let paths: Vec<Vec<usize>> = many.iter().map(|&l| path(l)).collect();
                    let mut branch = root;
                    for d in 0.. {
                        match paths[0].get(d) {
                            Some(&l) if paths.iter().all(|p| p.get(d) == Some(&l)) => branch = l,
                            _ => break,
                        }
                    }
                    let mut names: Vec<&str> =
                        many.iter().map(|&l| links[l].name.as_str()).collect();
                    names.sort_by_key(|n| index[n]);
                    return Err(ModelError::AmbiguousTip {
                        source_name: src(),
                        branch: links[branch].name.clone(),
                        count: names.len(),
                        candidates: names
                            .iter()
                            .map(|n| format!("`{n}`"))
                            .collect::<Vec<_>>()
                            .join(", "),
                    });
                }
            }
        }
    };
    let mut on_chain = vec![false; joints.len()];
    let mut at = tip;
    while let Some(j) = parent_joint[at] {
        on_chain[j] = true;
        at = index[joints[j].parent.link.as_str()];
    }

    // Roles and locked values.
    let mut role = vec![Role::Fixed; joints.len()];
    for k in 0..joints.len() {
        let j = &joints[k];
        if !is_movable(j) {
            continue;
        }
        role[k] = if let Some(v) = locked[k] {
            Role::Locked(v)
        } else if mimic[k].is_none() && on_chain[k] {
            Role::Free
        } else if mimic[k].is_none() {
            let (lo, hi) = limits(j);
            Role::Locked(0.0_f64.clamp(lo.min(hi), hi.max(lo)))
        } else {
            // Follow the mimic masters to one that is not a mimic joint.
            let (mut mul, mut off) = (1.0, 0.0);
            let mut m = k;
            while let Some((next, a, b)) = mimic[m] {
                (mul, off) = (mul * a, mul * b + off);
                m = next;
                if locked[m].is_some() {
                    break;
                }
            }
            let master = match locked[m] {
                Some(v) => v,
                None if on_chain[m] => {
                    let leader = &joints[mimic[k].map_or(m, |x| x.0)].name;
                    let parent = &j.parent.link;
                    let why = if on_chain[k] {
                        format!(
                            "both are on the chain to `{}`, and coupled (mimic) degrees of freedom are not supported: lock `{}` (robot.lock = {{ {} = value }}; `{}` then follows at multiplier x value + offset) or choose a tip before `{}` (robot.tip = \"{parent}\")",
                            links[tip].name, joints[m].name, joints[m].name, j.name, j.name
                        )
                    } else {
                        format!(
                            "`{}` is off the chain to `{}` (so it is locked) but follows `{}`, which moves on the chain: lock `{}` (robot.lock = {{ {} = value }}) or choose a tip before `{}` (robot.tip = \"{}\")",
                            j.name,
                            links[tip].name,
                            joints[m].name,
                            joints[m].name,
                            joints[m].name,
                            joints[m].name,
                            joints[m].parent.link
                        )
                    };
                    return Err(ModelError::MimicJoint {
                        source_name: src(),
                        joint: j.name.clone(),
                        leader: leader.clone(),
                        why,
                    });
                }
                None => {
                    let (lo, hi) = limits(&joints[m]);
                    0.0_f64.clamp(lo.min(hi), hi.max(lo))
                }
            };
            Role::Locked(mul * master + off)
        };
        if let Role::Locked(v) = role[k]
            && !v.is_finite()
        {
            return Err(ModelError::BadLock {
                source_name: src(),
                joint: j.name.clone(),
                value: v,
                why: "its mimic value (multiplier x master + offset) is not finite".into(),
            });
        }
    }
    let dof = role.iter().filter(|r| **r == Role::Free).count();
    if dof > MAX_DOF {
        return Err(ModelError::TooManyDof {
            source_name: src(),
            tip: links[tip].name.clone(),
            dof,
            limit: MAX_DOF,
        });
    }

    // Depth-first walk from the root. Each visited link knows its body (None: fixed to the
    // base) and its frame's placement in that body's frame.
    let mut bodies: Vec<Body> = Vec::with_capacity(dof);
    let mut infos: Vec<JointInfo> = Vec::with_capacity(dof);
    let mut moving_child: Vec<Option<usize>> = Vec::with_capacity(dof); // per body: joint
    let mut base_moving_child: Option<usize> = None;
    let mut body_link: Vec<usize> = Vec::with_capacity(dof);
    let mut parts: Vec<LinkPart> = Vec::with_capacity(links.len());
    let mut stack: Vec<Visit> = vec![(root, None, Matrix3::identity(), Vector3::zeros())];
    while let Some((lk, body, lr, lp)) = stack.pop() {
        let link = &links[lk];
        let inertia = link_inertia(source, link)?;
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
            let j = &joints[jk];
            let (or, op) = pose(&j.origin);
            let (jr, jp) = (lr * or, lr * op + lp);
            let child = child_of[jk];
            match role[jk] {
                Role::Fixed => {
                    next.push((child, body, jr, jp));
                    continue;
                }
                Role::Locked(v) => {
                    let a = unit_axis(source, j)?;
                    let (cr, cp) = if j.joint_type == T::Prismatic {
                        (jr, jp + jr * a * v)
                    } else {
                        let r = Rotation3::from_axis_angle(&Unit::new_unchecked(a), v);
                        (jr * r.into_inner(), jp)
                    };
                    next.push((child, body, cr, cp));
                    continue;
                }
                Role::Free => {}
            }
            let slot = match body {
                Some(b) => &mut moving_child[b],
                None => &mut base_moving_child,
            };
            if let Some(other) = *slot {
                // Unreachable: only the joints of one root-to-tip path are free.
                return Err(topo(format!(
                    "joints `{}` and `{}` both continue the chain; name the chain's tip (robot.tip = \"...\")",
                    joints[other].name, j.name
                )));
            }
            *slot = Some(jk);
            let qa = align_z(&unit_axis(source, j)?);
            let (kind, ax) = match j.joint_type {
                T::Revolute => (JointKind::Revolute, Axis::Revolute),
                T::Continuous => (JointKind::Continuous, Axis::Revolute),
                _ => (JointKind::Prismatic, Axis::Prismatic),
            };
            let (lower, upper) = limits(j);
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
            infos.push(JointInfo {
                name: j.name.clone(),
                kind,
                parent_link: links[lk].name.clone(),
                child_link: j.child.link.clone(),
                lower,
                upper,
                velocity: j.limit.velocity,
                effort: j.limit.effort,
                damping,
                friction,
            });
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
                link: links[body_link[b]].name.clone(),
            });
        }
    }
    let locked_list = (0..joints.len())
        .filter_map(|k| match role[k] {
            Role::Locked(v) => Some((joints[k].name.clone(), v)),
            _ => None,
        })
        .collect();
    let mimics = (0..joints.len())
        .filter(|&k| matches!(role[k], Role::Locked(_)) && joints[k].mimic.is_some())
        .map(|k| joints[k].name.clone())
        .collect();
    Ok(Loaded {
        chain,
        name: robot.name.clone(),
        joints: infos,
        tip: links[tip].name.clone(),
        locked: locked_list,
        mimics,
    })
}
