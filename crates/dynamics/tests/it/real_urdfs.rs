//! Real robot files (the URDFs of the `example-robot-data` package, in
//! `tests/fixtures/real/`, see its README) against Pinocchio's reduced models: the same joints
//! locked at the same values, then `rnea`, `M`, `nle`, `G`, `C` and `aba` agree to
//! `|ours - pinocchio| <= 1e-9 max(1, |pinocchio|)` at every fixture state (made by
//! `tools/pinocchio_real_fixtures.py`; no Python needed here). `mass_times` equals
//! `M(q) v` to 1e-12, and `M(q)` is positive definite at every state.

use crate::common;
use common::assert_close;
use ppc_dynamics::{Model, ModelError, UrdfOptions, aba, crba_forward_dynamics, rnea};

const TOL: f64 = 1e-9;

fn flat(v: &serde_json::Value) -> Vec<f64> {
    match v {
        serde_json::Value::Array(a) => a.iter().flat_map(flat).collect(),
        x => vec![x.as_f64().unwrap()],
    }
}

/// Asserts the tolerance and returns the worst `|a - b| / max(1, |b|)`.
fn close(what: &str, case: &str, k: usize, ours: &[f64], theirs: &[f64]) -> f64 {
    assert_eq!(ours.len(), theirs.len(), "{case} state {k} {what}: length");
    let mut worst: f64 = 0.0;
    for (i, (a, b)) in ours.iter().zip(theirs).enumerate() {
        let d = (a - b).abs() / b.abs().max(1.0);
        worst = worst.max(d);
        assert!(
            d <= TOL,
            "{case} state {k} {what}[{i}]: ours {a:e}, Pinocchio {b:e}"
        );
    }
    worst
}

#[test]
fn every_real_file_agrees_with_pinocchios_reduced_model() {
    let cases = common::real_cases();
    let names: Vec<&str> = cases.iter().map(|c| c.0.as_str()).collect();
    // The core set (the Talos cases may be removed for their licence, see the README).
    for must in [
        "panda_hand",
        "panda_hand_open",
        "panda_link8_wrist_locked",
        "finger_edu",
        "ur5",
        "ur10",
        "xarm7",
        "so100",
    ] {
        assert!(names.contains(&must), "missing fixture {must}: {names:?}");
    }
    for (case, doc, model) in &cases {
        let case = case.as_str();
        assert!(doc["pinocchio_version"].as_str().unwrap().starts_with('4'));
        let joint_names: Vec<&str> = model.joints().iter().map(|j| j.name.as_str()).collect();
        let want: Vec<&str> = doc["joint_names"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        assert_eq!(joint_names, want, "{case}: joint order");
        assert_eq!(model.gravity_vector().to_vec(), flat(&doc["gravity"]));
        // The same joints locked at the same values.
        let values = doc["locked_values"].as_object().unwrap();
        assert_eq!(
            model.locked_joints().len(),
            values.len(),
            "{case}: {:?}",
            model.locked_joints()
        );
        for (name, v) in model.locked_joints() {
            let theirs = values[name.as_str()].as_f64().unwrap();
            assert!(
                (v - theirs).abs() <= 1e-15,
                "{case}: {name} locked at {v}, not {theirs}"
            );
        }
        let n = model.dof();
        let mut d = model.new_data();
        let mut worst: f64 = 0.0;
        let states = doc["states"].as_array().unwrap();
        assert!(states.len() >= 16);
        for (k, s) in states.iter().enumerate() {
            let (q, qd, qdd) = (flat(&s["q"]), flat(&s["qd"]), flat(&s["qdd"]));
            let tau_in = flat(&s["tau_in"]);
            worst = worst.max(close(
                "rnea",
                case,
                k,
                rnea(model, &mut d, &q, &qd, &qdd),
                &flat(&s["tau"]),
            ));
            model.compute_mass_matrix(&mut d, &q);
            let m_ours = d.mass.clone();
            worst = worst.max(close("M", case, k, &m_ours, &flat(&s["M"])));
            model.compute_nle(&mut d, &q, &qd);
            worst = worst.max(close("nle", case, k, &d.nle, &flat(&s["nle"])));
            model.compute_gravity(&mut d, &q);
            worst = worst.max(close("g", case, k, &d.gravity, &flat(&s["g"])));
            model.compute_coriolis(&mut d, &q, &qd);
            worst = worst.max(close("C", case, k, &d.coriolis, &flat(&s["C"])));
            let want = flat(&s["qdd_aba"]);
            worst = worst.max(close(
                "aba",
                case,
                k,
                aba(model, &mut d, &q, &qd, &tau_in),
                &want,
            ));
            worst = worst.max(close(
                "crba_forward_dynamics",
                case,
                k,
                crba_forward_dynamics(model, &mut d, &q, &qd, &tau_in),
                &want,
            ));
            // mass_times = M v (our M, and Pinocchio's), at qdd as v.
            let mut mv = vec![0.0; n];
            model.mass_times(&mut d, &q, &qdd, &mut mv);
            let mut want_mv = vec![0.0; n];
            ppc_dynamics::linalg::mat_vec(&m_ours, &qdd, &mut want_mv);
            assert_close(
                &format!("{case} state {k} mass_times"),
                &mv,
                &want_mv,
                1e-12,
            );
            let mut pin_mv = vec![0.0; n];
            ppc_dynamics::linalg::mat_vec(&flat(&s["M"]), &qdd, &mut pin_mv);
            worst = worst.max(close("mass_times", case, k, &mv, &pin_mv));
            assert!(
                model.is_mass_matrix_positive_definite(&mut d, &q),
                "{case} state {k}"
            );
        }
        eprintln!("{case}: {n} DOF, worst relative difference to Pinocchio {worst:e}");
    }
}

fn real(file: &str) -> std::path::PathBuf {
    common::real_dir().join(file)
}

#[test]
fn the_real_panda_without_a_tip_lists_its_finger_tips() {
    let e = Model::from_urdf_file(real("panda.urdf")).unwrap_err();
    assert!(matches!(e, ModelError::AmbiguousTip { .. }), "{e:?}");
    let msg = e.to_string();
    for w in [
        "branch at link `panda_hand`",
        "`panda_leftfinger`, `panda_rightfinger`",
        "robot.tip = \"...\"",
    ] {
        assert!(msg.contains(w), "`{msg}` should mention `{w}`");
    }
    // Locking the master finger decides the tip (the other finger is its mimic).
    let m = Model::from_urdf_file_with(
        real("panda.urdf"),
        &UrdfOptions::default().with_locked("panda_finger_joint1", 0.02),
    )
    .unwrap();
    assert_eq!(m.dof(), 7);
    // The inferred tip is the child link of the last joint that moves.
    assert_eq!(m.tip_link(), Some("panda_link7"));
    // Tip at a finger: the other finger mimics a joint that moves on the chain.
    let e = Model::from_urdf_file_with(
        real("panda.urdf"),
        &UrdfOptions::default().with_tip("panda_leftfinger"),
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .contains("robot.lock = { panda_finger_joint1 = value }"),
        "{e}"
    );
}

#[test]
fn the_panda_hand_and_fingers_add_their_mass_to_the_last_body() {
    let hand = Model::from_urdf_file_with(
        real("panda.urdf"),
        &UrdfOptions::default().with_tip("panda_hand"),
    )
    .unwrap();
    let wrist = Model::from_urdf_file_with(
        real("panda.urdf"),
        &UrdfOptions::default().with_tip("panda_link7"),
    )
    .unwrap();
    // panda_link8, panda_hand and both fingers hang on body 6 whichever of them is the tip:
    // the tip only decides which joints are free.
    assert_eq!(hand.body_mass(6), wrist.body_mass(6));
    // panda_link7 0.735522, panda_link8 0, panda_hand 0.73, panda_hand_tcp 0, fingers 0.015.
    let want = 0.735522 + 0.73 + 0.015 + 0.015;
    assert!(
        (hand.body_mass(6) - want).abs() < 1e-12,
        "{}",
        hand.body_mass(6)
    );
}

#[test]
fn the_real_talos_arm_and_finger_edu_load_with_default_options_when_present() {
    let m = Model::from_urdf_file(real("finger_edu.urdf")).unwrap();
    assert_eq!(m.dof(), 3);
    match common::locate(&real("talos_left_arm.urdf")) {
        Some(talos) => {
            let m = Model::from_urdf_file(talos).unwrap();
            assert_eq!(m.dof(), 7);
            assert_eq!(m.joints()[6].name, "gripper_left_joint");
        }
        None => common::skipped(
            "the real Talos arm: set PPC_EXAMPLE_ROBOT_DATA to an installed example-robot-data's robots directory",
        ),
    }
}
