//! Branching trees, the chosen chain (`UrdfOptions::tip`), locked joints and mimic joints:
//! every reduced model equals a hand-written URDF in which the locked joints are fixed joints
//! at the locked values (the oracle), and every refusal names what to change.

use crate::common;
use common::{Rng, assert_close};
use ppc_dynamics::{Model, ModelError, UrdfOptions};

fn inertial(m: f64, c: [f64; 3]) -> String {
    format!(
        r#"<inertial><origin xyz="{} {} {}" rpy="0.1 -0.2 0.3"/><mass value="{m}"/>
        <inertia ixx="0.011" ixy="0.001" ixz="-0.002" iyy="0.021" iyz="0.0005" izz="0.019"/></inertial>"#,
        c[0], c[1], c[2]
    )
}

/// A tree: base -j1- l1; l1 -j2- l2 -j3- l3 -tool(fixed)- tool; l1 -g1- f1 (prismatic +x,
/// limits [0.02, 0.05]); l1 -g2- f2 (prismatic -x, `<mimic g1 multiplier 1 offset 0.01>`).
/// `g1`, `g2` and `j2` are given as `{G1}`, `{G2}`, `{J2}` placeholders for the oracles.
const TREE: &str = r#"<?xml version="1.0"?><robot name="tree">
<link name="base"/>
<link name="l1">INERTIAL_L1</link><link name="l2">INERTIAL_L2</link><link name="l3">INERTIAL_L3</link>
<link name="tool">INERTIAL_TOOL</link><link name="f1">INERTIAL_F1</link><link name="f2">INERTIAL_F2</link>
<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 0.3"/>
  <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
{J2}
<joint name="j3" type="revolute"><parent link="l2"/><child link="l3"/><origin xyz="0.25 0 0" rpy="0.2 0 0"/>
  <axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="2"/></joint>
<joint name="tool" type="fixed"><parent link="l3"/><child link="tool"/><origin xyz="0.1 0 0.05"/>TOOL_MIMIC</joint>
{G1}
{G2}
</robot>"#;

const J2: &str = r#"<joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.3 0 0"/>
  <axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="10" velocity="2"/></joint>"#;
const G1: &str = r#"<joint name="g1" type="prismatic"><parent link="l1"/><child link="f1"/><origin xyz="0 0.1 0"/>
  <axis xyz="1 0 0"/><limit lower="0.02" upper="0.05" effort="10" velocity="2"/></joint>"#;
const G2: &str = r#"<joint name="g2" type="prismatic"><parent link="l1"/><child link="f2"/><origin xyz="0 0.1 0"/>
  <axis xyz="-1 0 0"/><limit lower="0" upper="0.05" effort="10" velocity="2"/><mimic joint="g1" multiplier="1" offset="0.01"/></joint>"#;

fn fixed(name: &str, parent: &str, child: &str, xyz: [f64; 3], rpy: [f64; 3]) -> String {
    format!(
        r#"<joint name="{name}" type="fixed"><parent link="{parent}"/><child link="{child}"/><origin xyz="{:?} {:?} {:?}" rpy="{:?} {:?} {:?}"/></joint>"#,
        xyz[0], xyz[1], xyz[2], rpy[0], rpy[1], rpy[2]
    )
}

fn tree(j2: &str, g1: &str, g2: &str) -> String {
    tree_with(j2, g1, g2, "")
}

/// [`tree`] with `tool_extra` inside the fixed `tool` joint.
fn tree_with(j2: &str, g1: &str, g2: &str, tool_extra: &str) -> String {
    TREE.replace("{J2}", j2)
        .replace("{G1}", g1)
        .replace("{G2}", g2)
        .replace("TOOL_MIMIC", tool_extra)
        .replace("INERTIAL_L1", &inertial(1.2, [0.1, 0.0, 0.0]))
        .replace("INERTIAL_L2", &inertial(0.9, [0.15, 0.01, 0.0]))
        .replace("INERTIAL_L3", &inertial(0.6, [0.1, 0.0, 0.02]))
        .replace("INERTIAL_TOOL", &inertial(0.3, [0.0, 0.0, 0.03]))
        .replace("INERTIAL_F1", &inertial(0.15, [0.01, 0.02, 0.0]))
        .replace("INERTIAL_F2", &inertial(0.2, [0.0, -0.02, 0.01]))
}

fn full() -> String {
    tree(J2, G1, G2)
}

fn load(text: &str, opts: &UrdfOptions) -> Result<Model, ModelError> {
    Model::from_urdf_str_with(text, "tree.urdf", opts)
}

fn assert_mentions(e: &ModelError, words: &[&str]) {
    let msg = e.to_string();
    for w in words {
        assert!(msg.contains(w), "`{msg}` should mention `{w}`");
    }
}

/// `a` and `b` agree (M, nle, G, C, ABA, mass_times) at random states, to 1e-12.
fn assert_same_dynamics(a: &Model, b: &Model) {
    assert_eq!(a.dof(), b.dof());
    let n = a.dof();
    let names = |m: &Model| {
        m.joints()
            .iter()
            .map(|j| j.name.clone())
            .collect::<Vec<_>>()
    };
    assert_eq!(names(a), names(b));
    let (mut da, mut db) = (a.new_data(), b.new_data());
    let mut rng = Rng(99);
    for _ in 0..20 {
        let (q, qd, x) = (
            rng.vec(n, -2.0, 2.0),
            rng.vec(n, -2.0, 2.0),
            rng.vec(n, -5.0, 5.0),
        );
        a.compute_mass_matrix(&mut da, &q);
        b.compute_mass_matrix(&mut db, &q);
        assert_close("M", &da.mass, &db.mass, 1e-12);
        a.compute_nle(&mut da, &q, &qd);
        b.compute_nle(&mut db, &q, &qd);
        assert_close("nle", &da.nle, &db.nle, 1e-12);
        a.compute_coriolis(&mut da, &q, &qd);
        b.compute_coriolis(&mut db, &q, &qd);
        assert_close("C", &da.coriolis, &db.coriolis, 1e-12);
        let qa = a.forward_dynamics(&mut da, &q, &qd, &x).to_vec();
        assert_close("aba", &qa, b.forward_dynamics(&mut db, &q, &qd, &x), 1e-10);
        let (mut oa, mut ob) = (vec![0.0; n], vec![0.0; n]);
        a.mass_times(&mut da, &q, &x, &mut oa);
        b.mass_times(&mut db, &q, &x, &mut ob);
        assert_close("mass_times", &oa, &ob, 1e-12);
    }
}

#[test]
fn without_a_tip_the_branches_are_listed_with_the_branch_link() {
    let e = load(&full(), &UrdfOptions::default()).unwrap_err();
    assert!(
        matches!(e, ModelError::AmbiguousTip { count: 3, .. }),
        "{e:?}"
    );
    assert_mentions(
        &e,
        &[
            "tree.urdf",
            "branch at link `l1` into 3 chains",
            "`l3`, `f1`, `f2`",
            "name the chain's tip (robot.tip = \"...\")",
            "`l1` to lock every branch",
        ],
    );
}

#[test]
fn off_chain_joints_are_locked_at_zero_clamped_into_their_limits_and_mimics_follow() {
    let opts = UrdfOptions::default().with_tip("l3");
    let m = load(&full(), &opts).unwrap();
    assert_eq!(m.tip_link(), Some("l3"));
    assert_eq!(m.dof(), 3);
    // g1: 0 is below its limits [0.02, 0.05], so 0.02; g2 = 1 * 0.02 + 0.01.
    assert_eq!(m.locked_joints().len(), 2);
    assert_eq!(m.locked_joints()[0], ("g1".to_string(), 0.02));
    assert_eq!(m.locked_joints()[1].0, "g2");
    assert!((m.locked_joints()[1].1 - 0.03).abs() < 1e-15);
    // The oracle: g1 and g2 as fixed joints at those values (g1 moves along +x, g2 along -x).
    let oracle = tree(
        J2,
        &fixed("g1", "l1", "f1", [0.02, 0.1, 0.0], [0.0; 3]),
        &fixed("g2", "l1", "f2", [-0.03, 0.1, 0.0], [0.0; 3]),
    );
    let o = Model::from_urdf_str(&oracle, "oracle").unwrap();
    assert_same_dynamics(&m, &o);
    // The fingers' mass is merged into body 0 (l1), not lost.
    assert!((m.body_mass(0) - (1.2 + 0.15 + 0.2)).abs() < 1e-12);
    assert!((m.body_mass(2) - (0.6 + 0.3)).abs() < 1e-12);
}

#[test]
fn a_locked_value_is_used_and_a_mimic_joint_follows_its_master_value() {
    let opts = UrdfOptions::default()
        .with_tip("l3")
        .with_locked("g1", 0.04);
    let m = load(&full(), &opts).unwrap();
    let oracle = tree(
        J2,
        &fixed("g1", "l1", "f1", [0.04, 0.1, 0.0], [0.0; 3]),
        &fixed("g2", "l1", "f2", [-0.05, 0.1, 0.0], [0.0; 3]),
    );
    assert_same_dynamics(&m, &Model::from_urdf_str(&oracle, "oracle").unwrap());
}

#[test]
fn a_joint_on_the_chain_that_is_locked_leaves_the_model_like_a_fixed_joint() {
    let opts = UrdfOptions::default().with_tip("l3").with_locked("j2", 0.7);
    let m = load(&full(), &opts).unwrap();
    assert_eq!(m.dof(), 2);
    assert_eq!(m.locked_joints()[0], ("j2".to_string(), 0.7));
    // j2 rotates about y: locked at 0.7 it is a fixed joint with rpy (0, 0.7, 0).
    let oracle = tree(
        &fixed("j2", "l1", "l2", [0.3, 0.0, 0.0], [0.0, 0.7, 0.0]),
        &fixed("g1", "l1", "f1", [0.02, 0.1, 0.0], [0.0; 3]),
        &fixed("g2", "l1", "f2", [-0.03, 0.1, 0.0], [0.0; 3]),
    );
    assert_same_dynamics(&m, &Model::from_urdf_str(&oracle, "oracle").unwrap());
}

#[test]
fn a_tip_on_the_branch_point_locks_every_branch() {
    let m = load(&full(), &UrdfOptions::default().with_tip("l1")).unwrap();
    assert_eq!(m.dof(), 1);
    let locked: Vec<&str> = m.locked_joints().iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(locked, ["j2", "j3", "g1", "g2"]);
    // Everything hangs on body 0.
    assert!((m.body_mass(0) - (1.2 + 0.9 + 0.6 + 0.3 + 0.15 + 0.2)).abs() < 1e-12);
}

#[test]
fn locking_the_other_branches_lets_the_tip_be_inferred() {
    // With g1 locked, g2 (its mimic) is determined too: the one chain left ends at l3.
    let m = load(&full(), &UrdfOptions::default().with_locked("g1", 0.03)).unwrap();
    assert_eq!(m.tip_link(), Some("l3"));
    assert_eq!(m.dof(), 3);
}

#[test]
fn a_mimic_joint_off_the_chain_whose_master_is_on_it_is_refused() {
    let e = load(&full(), &UrdfOptions::default().with_tip("f1")).unwrap_err();
    assert!(matches!(e, ModelError::MimicJoint { .. }), "{e:?}");
    assert_mentions(
        &e,
        &[
            "joint `g2` mimics joint `g1`",
            "off the chain to `f1`",
            "robot.lock = { g1 = value }",
            "robot.tip = \"l1\"",
        ],
    );
}

#[test]
fn unknown_names_are_refused_listing_the_valid_ones_closest_first() {
    let e = load(&full(), &UrdfOptions::default().with_tip("l4")).unwrap_err();
    assert!(matches!(e, ModelError::UnknownTip { .. }), "{e:?}");
    assert_mentions(
        &e,
        &[
            "the tip `l4` is not a link",
            "valid links (closest first): `l1`",
        ],
    );
    let msg = e.to_string();
    let at = |w: &str| msg.find(w).unwrap_or_else(|| panic!("`{msg}` lacks {w}"));
    assert!(at("`l3`") < at("`base`"), "{msg}");
    assert!(at("`f2`") < at("`tool`"), "{msg}");

    let e = load(
        &full(),
        &UrdfOptions::default().with_tip("l3").with_locked("g3", 0.0),
    )
    .unwrap_err();
    assert!(matches!(e, ModelError::UnknownLockedJoint { .. }), "{e:?}");
    assert_mentions(
        &e,
        &["joint `g3`", "(closest first): `j3`, `g1`, `g2`, `j1`"],
    );
    // Only movable joints are offered.
    assert!(!e.to_string().contains("`tool`"), "{e}");
}

#[test]
fn bad_locks_are_refused_saying_why() {
    let cases: [(&str, f64, &str); 5] = [
        ("tool", 0.0, "it is a fixed joint"),
        (
            "g2",
            0.03,
            "it mimics joint `g1` (q = 1 q_master + 0.01); lock `g1` instead",
        ),
        ("g1", 0.1, "outside the joint's limits [0.02, 0.05]"),
        ("j1", f64::NAN, "must be finite"),
        ("j1", 3.5, "outside the joint's limits [-3, 3]"),
    ];
    for (joint, value, why) in cases {
        let opts = UrdfOptions::default()
            .with_tip("l3")
            .with_locked(joint, value);
        let e = load(&full(), &opts).unwrap_err();
        assert!(matches!(e, ModelError::BadLock { .. }), "{joint}: {e:?}");
        assert_mentions(&e, &[&format!("cannot lock joint `{joint}`"), why]);
    }
}

#[test]
fn mimic_cycles_unknown_masters_and_fixed_masters_are_refused() {
    let cyc = full().replace(
        r#"<axis xyz="1 0 0"/><limit lower="0.02""#,
        r#"<axis xyz="1 0 0"/><mimic joint="g2"/><limit lower="0.02""#,
    );
    let e = load(&cyc, &UrdfOptions::default().with_tip("l3")).unwrap_err();
    assert_mentions(&e, &["mimics", "form a cycle"]);
    let unknown = full().replace(r#"<mimic joint="g1""#, r#"<mimic joint="gl""#);
    let e = load(&unknown, &UrdfOptions::default().with_tip("l3")).unwrap_err();
    assert_mentions(&e, &["mimics joint `gl`", "no joint of that name", "`g1`"]);
    let to_fixed = full().replace(r#"<mimic joint="g1""#, r#"<mimic joint="tool""#);
    let e = load(&to_fixed, &UrdfOptions::default().with_tip("l3")).unwrap_err();
    assert_mentions(&e, &["mimics joint `tool`", "fixed joint"]);
}

#[test]
fn a_mimic_element_on_a_fixed_joint_is_ignored() {
    // As in the Talos gripper: fixed joints carrying <mimic> stay fixed.
    let with = tree_with(J2, G1, G2, r#"<mimic joint="j1" multiplier="2"/>"#);
    assert!(with.contains("<mimic joint=\"j1\""));
    let opts = UrdfOptions::default().with_tip("l3");
    assert_same_dynamics(&load(&with, &opts).unwrap(), &load(&full(), &opts).unwrap());
}

#[test]
fn every_joint_locked_leaves_no_moving_joint() {
    let opts = UrdfOptions::default().with_tip("l1").with_locked("j1", 0.5);
    let e = load(&full(), &opts).unwrap_err();
    assert!(matches!(e, ModelError::NoMovingJoints { .. }), "{e:?}");
    assert_mentions(&e, &["no moving joint on the chain", "robot.lock"]);
}

#[test]
fn the_default_options_load_the_builtin_robots_unchanged() {
    for name in ["two_link_urdf", "planar3", "ur5", "panda"] {
        let a = Model::builtin(name).unwrap();
        assert!(a.locked_joints().is_empty(), "{name}");
        let text = std::fs::read_to_string(format!(
            "{}/../../robots/{}.urdf",
            env!("CARGO_MANIFEST_DIR"),
            if name == "two_link_urdf" {
                "two_link"
            } else {
                name
            }
        ))
        .unwrap();
        // Naming the inferred tip explicitly gives the same model.
        let tip = a.tip_link().unwrap().to_string();
        let b =
            Model::from_urdf_str_with(&text, "x", &UrdfOptions::default().with_tip(&tip)).unwrap();
        assert_same_dynamics(&a, &b);
    }
}
