//! `ppc init` on every robot the tests have: the shipped ones (`robots/`, built in), the real
//! files of `crates/dynamics/tests/fixtures/real` (UR5, UR10, xArm7, SO-100, the Franka with
//! its tip), and, where `PPC_EXAMPLE_ROBOT_DATA` points at example-robot-data's files (as
//! `.ci/run` sets it), the Talos arm, the Unitree Z1 and the Kinova arm. Each generated
//! scenario holds its funnel under Delay 1, and the file written is the scenario that ran: it
//! is read back, validated and simulated again by `ppc_sim`, with the same metrics bit for bit.
//!
//! The tests shorten the horizon to 3 s (the funnel's transient, where the exits of the
//! derivation happen, is over by then; the README's table comes from full 10 s runs).

use std::path::{Path, PathBuf};

use ppc_init::{Init, InitOptions, RobotArg};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn real(name: &str) -> String {
    repo()
        .join("crates/dynamics/tests/fixtures/real")
        .join(name)
        .display()
        .to_string()
}

const T_END: f64 = 3.0;

/// Derives, checks the run held the funnel, and reruns the written text.
fn holds(robot: &str, tip: Option<&str>, dof: usize) {
    let arg = RobotArg {
        robot: robot.to_string(),
        tip: tip.map(str::to_string),
        lock: vec![],
        g: None,
    };
    let dir = tempfile::tempdir().unwrap();
    let options = InitOptions {
        t_end: T_END,
        ..InitOptions::default()
    };
    let init = Init::new(&arg, dir.path(), "test", &options).unwrap();
    assert_eq!(init.derivation.joints.len(), dof, "{robot}");
    let tried: Vec<String> = init.trials.iter().map(|t| t.sentence()).collect();
    assert!(
        init.run.inside,
        "{robot}: no pose held the funnel: {tried:#?}"
    );
    assert_eq!(init.run.metrics.t_stop, T_END, "{robot}");
    for j in &init.run.metrics.joints {
        assert!(
            j.max_error_over_bound < 1.0 && j.bound_exceeded_at.is_none(),
            "{robot}"
        );
    }
    // The reference stays inside the limits, clear of them by the margin.
    for j in &init.derivation.joints {
        if j.lower.is_finite() {
            let margin = ppc_init::derive::LIMIT_MARGIN * (j.upper - j.lower);
            assert!(
                j.centre - j.amplitude >= j.lower + margin - 1e-12,
                "{robot} {}",
                j.name
            );
            assert!(
                j.centre + j.amplitude <= j.upper - margin + 1e-12,
                "{robot} {}",
                j.name
            );
        }
        if let Some(v) = j.velocity_limit {
            let peak = j.amplitude * 2.0 * std::f64::consts::PI * ppc_init::derive::REFERENCE_HZ;
            assert!(
                peak <= ppc_init::derive::VELOCITY_FRACTION * v + 1e-12,
                "{robot} {}",
                j.name
            );
        }
    }
    // The text is the scenario that ran.
    assert!(ppc_init::text::is_unedited(init.text.as_bytes()));
    let cfg = ppc_sim::Config::load(&ppc_init::source(&init.text, dir.path())).unwrap();
    assert_eq!(cfg.dof(), dof);
    assert_eq!(cfg.t_end(), T_END);
    let again = ppc_sim::simulate(&cfg).unwrap();
    assert_eq!(again.metrics.joints.len(), dof);
    for (a, b) in again.metrics.joints.iter().zip(&init.run.metrics.joints) {
        assert_eq!(a.rmse.to_bits(), b.rmse.to_bits(), "{robot}");
        assert_eq!(
            a.max_error_over_bound.to_bits(),
            b.max_error_over_bound.to_bits()
        );
    }
}

/// A file of example-robot-data found under `PPC_EXAMPLE_ROBOT_DATA`, or `None` (skipped).
fn example_robot_data(file: &str) -> Option<String> {
    let root = PathBuf::from(std::env::var_os("PPC_EXAMPLE_ROBOT_DATA")?);
    let mut stack = vec![(root, 0)];
    while let Some((dir, depth)) = stack.pop() {
        for e in std::fs::read_dir(&dir).ok()?.flatten() {
            let p = e.path();
            if p.is_dir() && depth < 5 {
                stack.push((p, depth + 1));
            } else if p.file_name().is_some_and(|n| n == file) {
                return Some(p.display().to_string());
            }
        }
    }
    None
}

fn holds_if_present(file: &str, dof: usize) {
    match example_robot_data(file) {
        Some(path) => holds(&path, None, dof),
        None => ppc_testkit::skip(
            "PPC_REQUIRE_EXAMPLE_ROBOT_DATA",
            &format!(
                "{file}: set PPC_EXAMPLE_ROBOT_DATA to example-robot-data's robots directory (.ci/run does)"
            ),
        ),
    }
}

#[test]
fn the_papers_arm_in_closed_form_and_as_a_urdf() {
    holds("two_link", None, 2);
    holds("two_link_urdf", None, 2);
}

#[test]
fn the_planar_three_link_arm() {
    holds("planar3", None, 3);
}

#[test]
fn the_shipped_ur5_kind_arm() {
    holds("ur5", None, 6);
}

#[test]
fn the_shipped_panda_kind_arm() {
    holds("panda", None, 7);
}

#[test]
fn the_real_ur5_and_ur10() {
    holds(&real("ur5_robot.urdf"), None, 6);
    holds(&real("ur10_robot.urdf"), None, 6);
}

#[test]
fn the_real_xarm7() {
    holds(&real("xarm7.urdf"), None, 7);
}

#[test]
fn the_real_so100() {
    holds(&real("so100.urdf"), None, 6);
}

#[test]
fn the_real_franka_with_its_tip() {
    holds(&real("panda.urdf"), Some("panda_hand"), 7);
}

#[test]
fn the_talos_arm_z1_and_kinova_of_example_robot_data() {
    holds_if_present("talos_left_arm.urdf", 7);
    holds_if_present("z1.urdf", 7);
    holds_if_present("kinova.urdf", 6);
}
