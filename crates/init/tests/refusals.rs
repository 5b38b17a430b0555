//! What `ppc init` refuses, with the reason, and the rules it can be checked against without
//! a simulation.

use ppc_init::{Init, InitError, InitOptions, RobotArg};

/// A one-joint URDF: `joint` is the joint's XML attributes and children, `inertial` the
/// child link's.
fn urdf(dir: &std::path::Path, name: &str, joint: &str, inertial: &str) -> String {
    let text = format!(
        r#"<robot name="r"><link name="base"/>
<link name="arm"><inertial><origin xyz="{inertial}"/><mass value="1.0"/>
<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
<joint name="j1" {joint}<parent link="base"/><child link="arm"/><axis xyz="0 1 0"/></joint>
</robot>"#
    );
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

fn init(robot: &str) -> Result<Init, InitError> {
    let arg = RobotArg {
        robot: robot.to_string(),
        tip: None,
        lock: vec![],
        g: None,
    };
    let options = InitOptions {
        t_end: 0.1,
        trials: 1,
        cancel: None,
    };
    Init::new(&arg, std::path::Path::new("."), "test", &options)
}

#[test]
fn a_revolute_joint_without_limits_is_refused_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let path = urdf(dir.path(), "nolimit.urdf", r#"type="revolute">"#, "0.3 0 0");
    let e = init(&path).unwrap_err();
    let text = e.to_string();
    assert!(matches!(e, InitError::Unsafe(_)), "{e:?}");
    assert!(
        text.contains("j1") && text.contains("no position limits") && text.contains("--lock j1="),
        "{text}"
    );
}

#[test]
fn a_chain_that_moves_no_mass_is_refused_with_the_reason() {
    // A point mass on the joint axis whose inertia about it is zero: M = 0.
    let dir = tempfile::tempdir().unwrap();
    let text = r#"<robot name="r"><link name="base"/>
<link name="arm"><inertial><origin xyz="0 0 0"/><mass value="1.0"/>
<inertia ixx="0.01" ixy="0" ixz="0" iyy="0" iyz="0" izz="0.01"/></inertial></link>
<joint name="j1" type="revolute"><limit lower="-1" upper="1" effort="1" velocity="1"/>
<parent link="base"/><child link="arm"/><axis xyz="0 1 0"/></joint></robot>"#;
    let path = dir.path().join("massless.urdf");
    std::fs::write(&path, text).unwrap();
    let e = init(path.to_str().unwrap()).unwrap_err();
    assert!(matches!(e, InitError::Unsafe(_)), "{e:?}");
    assert!(e.to_string().contains("moves no mass"), "{e}");
}

#[test]
fn a_joint_without_a_velocity_limit_keeps_the_papers_speed() {
    let dir = tempfile::tempdir().unwrap();
    let path = urdf(
        dir.path(),
        "novel.urdf",
        r#"type="revolute"><limit lower="-1" upper="1" effort="10" velocity="0"/>"#,
        "0.3 0 0",
    );
    let i = init(&path).unwrap();
    assert_eq!(i.derivation.no_velocity_limit, vec!["j1".to_string()]);
    let j = &i.derivation.joints[0];
    let peak = j.amplitude * 2.0 * std::f64::consts::PI * ppc_init::derive::REFERENCE_HZ;
    assert!(peak <= ppc_init::derive::PAPER_REFERENCE_SPEED * (1.0 + 1e-12));
    // One pendulum joint, range [-1, 1]: the margin is 0.2, the room 1.6, A = min(0.2, 0.4,
    // paper's speed / 0.2 pi = pi/12 = 0.2618) = 0.2; the centre in [-0.6, 0.6].
    assert!(
        (j.amplitude - 0.2).abs() < 1e-15 && j.centre.abs() <= 0.6 + 1e-12,
        "{j:?}"
    );
}

#[test]
fn an_unknown_robot_and_a_bad_lock_name_the_flag() {
    let e = init("no_such_robot").unwrap_err();
    assert!(
        e.to_string().contains("unknown robot `no_such_robot`"),
        "{e}"
    );
    let arg = RobotArg {
        robot: "panda".into(),
        tip: None,
        lock: vec!["panda_joint9=0".into()],
        g: None,
    };
    let e = Init::new(
        &arg,
        std::path::Path::new("."),
        "t",
        &InitOptions::default(),
    )
    .unwrap_err();
    assert!(e.to_string().starts_with("--lock"), "{e}");
}

/// The gain rule by hand on the closed-form arm: `k_velocity = K_d lambda_2^2 / 4` and
/// `k_position = offset / T(1/3)` with the offset of the crate docs.
#[test]
fn the_gain_rule_by_hand_on_one_joint() {
    let dir = tempfile::tempdir().unwrap();
    let path = urdf(
        dir.path(),
        "one.urdf",
        r#"type="revolute"><limit lower="-1" upper="1" effort="10" velocity="2"/>"#,
        "0.3 0 0",
    );
    let i = init(&path).unwrap();
    let d = &i.derivation;
    let j = &d.joints[0];
    // One joint: no coupling, nothing to shave: K_d = w_max max M_ii, M = 0.01 + 1 * 0.3^2.
    let w_max = 1.5 / (0.008 + 0.015 + 0.001);
    assert!((j.m_ii.1 - 0.1).abs() < 1e-12, "{j:?}");
    assert!((j.damping - w_max * 0.1).abs() < 1e-9 * w_max, "{j:?}");
    let offset =
        j.amplitude * 0.2 * std::f64::consts::PI + j.torque_max * (0.008 + 0.015 + 1.0 / j.damping);
    assert!((j.offset - offset).abs() < 1e-12);
    let t = ((1.0 + 1.0 / 3.0) / (1.0 - 1.0 / 3.0_f64)).ln();
    assert!((j.k_position - offset / t).abs() < 1e-12);
    assert!((j.k_velocity - j.damping * j.velocity_funnel.powi(2) / 4.0).abs() < 1e-12);
    // The single mode is K_d / M at every pose, w_max at the heaviest.
    assert!((d.modes.1 - w_max).abs() < 1e-9 * w_max, "{:?}", d.modes);
    // The gravity torque m g r cos: at most 1 * 9.81 * 0.3.
    assert!(j.gravity_max <= 9.81 * 0.3 + 1e-12);
}
