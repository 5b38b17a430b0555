//! URDF loading: every rejected case gives its error and names the file, link or joint; the
//! accepted ones keep limits, damping and friction; fixed joints merge inertias correctly.

use crate::common;
use common::{Rng, assert_close};
use nalgebra::{Matrix3, Rotation3, Vector3};
use ppc_dynamics::{JointKind, Model, ModelError};

const GOOD: &str = r#"<inertial><origin xyz="0.1 0 0"/><mass value="1.0"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial>"#;

fn revolute(name: &str, parent: &str, child: &str) -> String {
    format!(
        r#"<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>
        <origin xyz="0.2 0 0"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="2"/></joint>"#
    )
}

fn link(name: &str, inertial: &str) -> String {
    format!(r#"<link name="{name}">{inertial}</link>"#)
}

fn robot(body: &str) -> String {
    format!(r#"<?xml version="1.0"?><robot name="t">{body}</robot>"#)
}

/// A base with one revolute joint to `l1` with the given inertial.
fn one_link(inertial: &str) -> String {
    robot(&format!(
        "<link name=\"base\"/>{}{}",
        link("l1", inertial),
        revolute("j1", "base", "l1")
    ))
}

fn err(text: &str) -> ModelError {
    Model::from_urdf_str(text, "test.urdf").unwrap_err()
}

fn assert_mentions(e: &ModelError, words: &[&str]) {
    let msg = e.to_string();
    for w in words {
        assert!(msg.contains(w), "`{msg}` should mention `{w}`");
    }
}

#[test]
fn a_minimal_chain_loads_and_the_root_needs_no_inertial() {
    let m = Model::from_urdf_str(&one_link(GOOD), "test.urdf").unwrap();
    assert_eq!(m.dof(), 1);
    assert_eq!(m.name(), "t");
    assert_eq!(m.joints()[0].name, "j1");
    assert_eq!(m.joints()[0].parent_link, "base");
    assert_eq!(m.joints()[0].child_link, "l1");
    // One body: I = 0.02 + 1.0 * 0.1^2 about the joint, G = m g c cos(q) with gravity -z
    // and the arm along x rotating about z (no gravity torque).
    let mut d = m.new_data();
    m.compute_mass_matrix(&mut d, &[0.4]);
    assert!((d.mass[0] - 0.03).abs() < 1e-15, "{}", d.mass[0]);
    let tau = ppc_dynamics::rnea(&m, &mut d, &[0.4], &[1.0], &[2.0])[0];
    assert!((tau - 0.06).abs() < 1e-15, "{tau}");
    assert!((m.forward_dynamics(&mut d, &[0.4], &[1.0], &[0.06])[0] - 2.0).abs() < 1e-13);
}

#[test]
fn malformed_xml_names_the_file() {
    let e = err(r#"<robot name="t"><link name="a"><inertial></link>"#);
    assert!(matches!(e, ModelError::Xml { .. }), "{e:?}");
    assert_mentions(&e, &["test.urdf", "not valid URDF"]);
    let e = err("this is not xml at all");
    assert_mentions(&e, &["test.urdf"]);
}

#[test]
fn a_missing_file_names_the_path() {
    let e = Model::from_urdf_file("/nonexistent/dir/robot.urdf").unwrap_err();
    assert!(matches!(e, ModelError::Io { .. }), "{e:?}");
    assert_mentions(&e, &["/nonexistent/dir/robot.urdf"]);
}

#[test]
fn a_branching_tree_without_a_tip_is_refused_listing_the_candidate_tips() {
    let body = format!(
        "<link name=\"base\"/>{}{}{}{}",
        link("l1", GOOD),
        link("l2", GOOD),
        revolute("j1", "base", "l1"),
        revolute("j2", "base", "l2")
    );
    let e = err(&robot(&body));
    assert!(matches!(e, ModelError::AmbiguousTip { .. }), "{e:?}");
    assert_mentions(
        &e,
        &[
            "branch at link `base`",
            "2 chains",
            "`l1`, `l2`",
            "robot.tip = \"...\"",
        ],
    );
}

#[test]
fn a_branch_hidden_behind_a_fixed_joint_is_refused() {
    let body = format!(
        r#"<link name="base"/>{}{}{}{}{}{}<joint name="bracket" type="fixed"><parent link="l1"/><child link="f"/></joint>"#,
        link("l1", GOOD),
        link("l2", GOOD),
        link("f", ""),
        link("l3", GOOD),
        revolute("j1", "base", "l1") + &revolute("j2", "l1", "l2"),
        revolute("j3", "f", "l3")
    );
    let e = err(&robot(&body));
    assert!(matches!(e, ModelError::AmbiguousTip { .. }), "{e:?}");
    assert_mentions(&e, &["branch at link `l1`", "`l2`, `l3`", "robot.tip"]);
}

#[test]
fn a_mimic_joint_following_a_joint_on_the_chain_is_refused_saying_how_to_lock_it() {
    let body = format!(
        r#"<link name="base"/>{}{}{}<joint name="finger" type="revolute"><parent link="l1"/><child link="l2"/>
        <axis xyz="0 0 1"/><limit lower="0" upper="1" effort="1" velocity="1"/><mimic joint="j1" multiplier="2"/></joint>"#,
        link("l1", GOOD),
        link("l2", GOOD),
        revolute("j1", "base", "l1")
    );
    let e = err(&robot(&body));
    assert!(matches!(e, ModelError::MimicJoint { .. }), "{e:?}");
    assert_mentions(
        &e,
        &[
            "joint `finger` mimics joint `j1`",
            "both are on the chain to `l2`",
            "robot.lock = { j1 = value }",
            "robot.tip = \"l1\"",
        ],
    );
}

#[test]
fn floating_and_planar_joints_are_refused_naming_the_joint() {
    for kind in ["floating", "planar"] {
        let body = format!(
            r#"<link name="base"/>{}<joint name="free_{kind}" type="{kind}"><parent link="base"/><child link="l1"/></joint>"#,
            link("l1", GOOD)
        );
        let e = err(&robot(&body));
        assert!(matches!(e, ModelError::UnsupportedJoint { .. }), "{e:?}");
        assert_mentions(&e, &[&format!("free_{kind}"), kind, "not supported (yet)"]);
    }
}

#[test]
fn a_moving_body_without_mass_is_refused_naming_its_link() {
    let e = err(&one_link(""));
    assert!(matches!(e, ModelError::MissingInertial { .. }), "{e:?}");
    assert_mentions(&e, &["l1", "<inertial>", "test.urdf"]);
}

#[test]
fn zero_and_negative_masses_are_refused_naming_the_link() {
    for mass in ["0", "-2.5"] {
        let inertial = format!(
            r#"<inertial><mass value="{mass}"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#
        );
        let e = err(&one_link(&inertial));
        assert!(matches!(e, ModelError::BadMass { .. }), "{mass}: {e:?}");
        assert_mentions(&e, &["l1", mass]);
    }
    // Also on a link fixed to a moving one.
    let body = format!(
        r#"<link name="base"/>{}{}{}<joint name="fx" type="fixed"><parent link="l1"/><child link="payload"/></joint>"#,
        link("l1", GOOD),
        link(
            "payload",
            r#"<inertial><mass value="-1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial>"#
        ),
        revolute("j1", "base", "l1")
    );
    assert_mentions(&err(&robot(&body)), &["payload", "-1"]);
}

#[test]
fn a_non_positive_semi_definite_inertia_is_refused_naming_the_link() {
    for tensor in [
        r#"ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="-0.01""#,
        r#"ixx="0.01" ixy="0.02" ixz="0" iyy="0.01" iyz="0" izz="0.01""#,
        // Smallest moment -1e-5 against a trace of 0.03: beyond the 1e-6 relative tolerance.
        r#"ixx="0.015" ixy="0" ixz="0" iyy="0.015" iyz="0" izz="-0.00001""#,
    ] {
        let inertial = format!(r#"<inertial><mass value="1"/><inertia {tensor}/></inertial>"#);
        let e = err(&one_link(&inertial));
        assert!(
            matches!(e, ModelError::BadInertia { .. }),
            "{tensor}: {e:?}"
        );
        assert_mentions(&e, &["l1", "positive semi-definite"]);
    }
}

#[test]
fn an_inertia_violating_the_triangle_inequality_is_refused() {
    let inertial = r#"<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.03"/></inertial>"#;
    let e = err(&one_link(inertial));
    assert!(matches!(e, ModelError::BadInertia { .. }), "{e:?}");
    assert_mentions(&e, &["l1", "triangle inequality"]);
}

#[test]
fn a_zero_axis_is_refused_naming_the_joint() {
    let text = one_link(GOOD).replace(r#"<axis xyz="0 0 1"/>"#, r#"<axis xyz="0 0 0"/>"#);
    let e = err(&text);
    assert!(matches!(e, ModelError::BadAxis { .. }), "{e:?}");
    assert_mentions(&e, &["j1", "axis"]);
}

#[test]
fn topology_errors_name_the_links() {
    // A joint to an undefined link.
    let e = err(&robot(&format!(
        "<link name=\"base\"/>{}",
        revolute("j1", "base", "ghost")
    )));
    assert!(matches!(e, ModelError::UnknownLink { .. }), "{e:?}");
    assert_mentions(&e, &["j1", "ghost"]);
    // Two roots.
    let e = err(&robot(&format!(
        "<link name=\"base\"/><link name=\"stray\"/>{}{}",
        link("l1", GOOD),
        revolute("j1", "base", "l1")
    )));
    assert!(matches!(e, ModelError::Topology { .. }), "{e:?}");
    assert_mentions(&e, &["base", "stray", "root"]);
    // A link defined twice.
    let e = err(&robot(&format!(
        "<link name=\"base\"/><link name=\"base\"/>{}{}",
        link("l1", GOOD),
        revolute("j1", "base", "l1")
    )));
    assert_mentions(&e, &["base", "twice"]);
    // No moving joint.
    let e = err(&robot(&format!(
        r#"<link name="base"/>{}<joint name="weld" type="fixed"><parent link="base"/><child link="l1"/></joint>"#,
        link("l1", GOOD)
    )));
    assert!(matches!(e, ModelError::NoMovingJoints { .. }), "{e:?}");
    assert_mentions(&e, &["test.urdf", "no moving joint"]);
}

#[test]
fn limits_damping_and_friction_are_kept_but_not_part_of_the_dynamics() {
    let m = Model::builtin("planar3").unwrap();
    assert_eq!(m.joint_limits(), vec![(-2.8, 2.8); 3]);
    assert_eq!(m.damping(), vec![0.1; 3]);
    assert_eq!(m.friction(), vec![0.05; 3]);
    assert!(
        m.joints()
            .iter()
            .all(|j| j.kind == JointKind::Revolute && j.effort == 50.0 && j.velocity == 4.0)
    );
    // Damping is not in the dynamics: the same chain without <dynamics> gives the same M qdd + nle.
    let text = include_str!("../../../../robots/planar3.urdf")
        .replace(r#"<dynamics damping="0.1" friction="0.05"/>"#, "");
    let plain = Model::from_urdf_str(&text, "plain").unwrap();
    assert_eq!(plain.damping(), vec![0.0; 3]);
    let (mut d1, mut d2) = (m.new_data(), plain.new_data());
    let (q, qd, tau) = ([0.3, -0.4, 0.5], [1.0, 2.0, -1.5], [0.5, 0.1, -0.2]);
    let a = m.forward_dynamics(&mut d1, &q, &qd, &tau).to_vec();
    assert_eq!(a, plain.forward_dynamics(&mut d2, &q, &qd, &tau));
    // Continuous joints have no limits; a revolute joint without <limit> neither.
    let two = Model::builtin("two_link_urdf").unwrap();
    assert!(two.joints().iter().all(|j| j.kind == JointKind::Continuous));
    assert_eq!(
        two.joint_limits(),
        vec![(f64::NEG_INFINITY, f64::INFINITY); 2]
    );
    let unlimited = one_link(GOOD).replace(
        r#"<limit lower="-1" upper="1" effort="10" velocity="2"/>"#,
        "",
    );
    let u = Model::from_urdf_str(&unlimited, "u").unwrap();
    assert_eq!(u.joint_limits(), vec![(f64::NEG_INFINITY, f64::INFINITY)]);
    // The test chain: kinds in order, its damping and friction where given.
    let t = common::test_chain();
    let kinds: Vec<JointKind> = t.joints().iter().map(|j| j.kind).collect();
    assert_eq!(
        kinds,
        [
            JointKind::Revolute,
            JointKind::Prismatic,
            JointKind::Continuous,
            JointKind::Revolute
        ]
    );
    assert_eq!(t.damping(), [0.5, 0.0, 0.0, 0.0]);
    assert_eq!(t.friction(), [0.2, 0.0, 0.0, 0.0]);
    assert_eq!(t.joint_limits()[1], (-0.5, 0.5));
}

fn rpy(r: [f64; 3]) -> Matrix3<f64> {
    Rotation3::from_euler_angles(r[0], r[1], r[2]).into_inner()
}

fn s(x: f64) -> String {
    format!("{x:?}")
}

#[test]
fn a_link_on_a_fixed_joint_is_merged_with_the_parallel_axis_theorem() {
    // Two links welded by a fixed joint, against one link carrying the hand-composed inertial.
    let (ma, ca, ia, ra) = (
        1.0,
        Vector3::new(0.1, 0.0, 0.0),
        Matrix3::from_diagonal(&Vector3::new(0.01, 0.02, 0.025)),
        [0.3, 0.0, 0.0],
    );
    let (mb, cb, ib, rb) = (
        0.5,
        Vector3::new(0.05, 0.0, 0.02),
        Matrix3::from_diagonal(&Vector3::new(0.004, 0.005, 0.006)),
        [0.0, 0.2, 0.0],
    );
    let (pj, rj) = (Vector3::new(0.2, 0.1, 0.0), [0.0, 0.0, 0.5]);
    let welded = robot(&format!(
        r#"<link name="base"/>
        <link name="l1"><inertial><origin xyz="0.1 0 0" rpy="0.3 0 0"/><mass value="1.0"/>
          <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.025"/></inertial></link>
        <link name="l1b"><inertial><origin xyz="0.05 0 0.02" rpy="0 0.2 0"/><mass value="0.5"/>
          <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.006"/></inertial></link>
        <joint name="weld" type="fixed"><parent link="l1"/><child link="l1b"/><origin xyz="0.2 0.1 0" rpy="0 0 0.5"/></joint>
        {}{}{}"#,
        link("l2", GOOD),
        revolute("j1", "base", "l1"),
        revolute("j2", "l1b", "l2").replace(r#"<axis xyz="0 0 1"/>"#, r#"<axis xyz="0 1 0"/>"#)
    ));
    // Compose by hand in l1's frame.
    let rjm = rpy(rj);
    let cb1 = rjm * cb + pj;
    let ia1 = rpy(ra) * ia * rpy(ra).transpose();
    let ib1 = (rjm * rpy(rb)) * ib * (rjm * rpy(rb)).transpose();
    let m = ma + mb;
    let c = (ma * ca + mb * cb1) / m;
    let shift =
        |mass: f64, d: Vector3<f64>| mass * (Matrix3::identity() * d.dot(&d) - d * d.transpose());
    let ic = ia1 + shift(ma, ca - c) + ib1 + shift(mb, cb1 - c);
    // j2 now hangs from l1 directly: its origin composes the weld's.
    let j2_origin = rjm * Vector3::new(0.2, 0.0, 0.0) + pj;
    let single = robot(&format!(
        r#"<link name="base"/>
        <link name="l1"><inertial><origin xyz="{} {} {}"/><mass value="{}"/>
          <inertia ixx="{}" ixy="{}" ixz="{}" iyy="{}" iyz="{}" izz="{}"/></inertial></link>
        {}{}
        <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
          <origin xyz="{} {} {}" rpy="0 0 0.5"/><axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="2"/></joint>"#,
        s(c.x),
        s(c.y),
        s(c.z),
        s(m),
        s(ic[(0, 0)]),
        s(ic[(0, 1)]),
        s(ic[(0, 2)]),
        s(ic[(1, 1)]),
        s(ic[(1, 2)]),
        s(ic[(2, 2)]),
        link("l2", GOOD),
        revolute("j1", "base", "l1"),
        s(j2_origin.x),
        s(j2_origin.y),
        s(j2_origin.z),
    ));
    let (a, b) = (
        Model::from_urdf_str(&welded, "welded").unwrap(),
        Model::from_urdf_str(&single, "single").unwrap(),
    );
    assert_eq!(a.dof(), 2);
    assert!((a.body_mass(0) - 1.5).abs() < 1e-15);
    assert_eq!(a.movable_link_names(), ["l1", "l1b", "l2"]);
    let (mut da, mut db) = (a.new_data(), b.new_data());
    let mut rng = Rng(13);
    for _ in 0..20 {
        let (q, qd) = (rng.vec(2, -3.0, 3.0), rng.vec(2, -2.0, 2.0));
        a.compute_mass_matrix(&mut da, &q);
        b.compute_mass_matrix(&mut db, &q);
        assert_close("M", &da.mass, &db.mass, 1e-12);
        a.compute_nle(&mut da, &q, &qd);
        b.compute_nle(&mut db, &q, &qd);
        assert_close("nle", &da.nle, &db.nle, 1e-12);
    }
}
