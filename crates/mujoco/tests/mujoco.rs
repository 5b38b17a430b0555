//! MuJoCo as a plant: the paper's arm in MJCF against our closed form (M, bias, a step),
//! the model checks, MuJoCo's messages, its warnings as step errors. Each test prints
//! `SKIPPED` without the library (`PPC_REQUIRE_MUJOCO=1` makes that a failure).

use std::path::{Path, PathBuf};

use ppc_dynamics::{Model, TwoLinkParams};
use ppc_mujoco::{MujocoError, MujocoPlant, StepError, available_or_skip};
use rand::{RngExt, SeedableRng};

fn two_link_xml() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../scenarios/mujoco/two_link.xml")
}

/// An MJCF file with `body` inside `<worldbody>`.
fn write_model(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1.0)
}

#[test]
fn mass_matrix_and_bias_equal_the_closed_form_at_random_states() {
    if !available_or_skip("mass_matrix_and_bias_equal_the_closed_form_at_random_states") {
        return;
    }
    let mut plant = MujocoPlant::load(&two_link_xml()).unwrap();
    let model = Model::two_link(TwoLinkParams::PAPER).unwrap();
    let mut data = model.new_data();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(17);
    let (mut m, mut b) = ([0.0; 4], [0.0; 2]);
    let mut worst = 0.0f64;
    for _ in 0..200 {
        let q: [f64; 2] = std::array::from_fn(|_| rng.random_range(-3.2..3.2));
        let qd: [f64; 2] = std::array::from_fn(|_| rng.random_range(-5.0..5.0));
        plant.set_state(&q, &qd).unwrap();
        assert!(plant.mass_matrix(&mut m));
        assert!(plant.bias(&mut b));
        model.compute_mass_matrix(&mut data, &q);
        model.compute_nle(&mut data, &q, &qd);
        for (x, y) in m.iter().zip(&data.mass) {
            worst = worst.max(rel(*x, *y));
        }
        for (x, y) in b.iter().zip(&data.nle) {
            worst = worst.max(rel(*x, *y));
        }
    }
    assert!(worst < 1e-8, "largest relative difference {worst:e}");
    // SPEC 6's check values at q = 0.
    plant.set_state(&[0.0, 0.0], &[0.0, 0.0]).unwrap();
    plant.mass_matrix(&mut m);
    plant.bias(&mut b);
    for (x, y) in m.iter().zip([1.157, 0.425, 0.425, 0.405]) {
        assert!((x - y).abs() < 1e-12, "M = {m:?}");
    }
    assert!(
        (b[0] - 4.0221).abs() < 1e-12 && (b[1] - 0.4905).abs() < 1e-12,
        "G = {b:?}"
    );
}

#[test]
fn one_rk4_step_equals_classical_rk4_of_the_closed_form() {
    if !available_or_skip("one_rk4_step_equals_classical_rk4_of_the_closed_form") {
        return;
    }
    let mut plant = MujocoPlant::load(&two_link_xml()).unwrap();
    assert_eq!(plant.integrator(), "RK4");
    let p = TwoLinkParams::PAPER;
    let (q0, v0, tau, dt) = ([0.3, -0.7], [1.1, -0.4], [2.0, -0.5], 1e-4);
    plant.set_state(&q0, &v0).unwrap();
    plant.step(dt, &tau).unwrap();
    // Classical RK4 of q' = v, v' = FD(q, v, tau) with tau held, written out here.
    let f = |q: [f64; 2], v: [f64; 2]| p.forward_dynamics(q, v, tau).unwrap();
    let add = |x: [f64; 2], h: f64, y: [f64; 2]| [x[0] + h * y[0], x[1] + h * y[1]];
    let a1 = f(q0, v0);
    let (q2, v2) = (add(q0, dt / 2.0, v0), add(v0, dt / 2.0, a1));
    let a2 = f(q2, v2);
    let (q3, v3) = (add(q0, dt / 2.0, v2), add(v0, dt / 2.0, a2));
    let a3 = f(q3, v3);
    let (q4, v4) = (add(q0, dt, v3), add(v0, dt, a3));
    let a4 = f(q4, v4);
    for i in 0..2 {
        let q = q0[i] + dt / 6.0 * (v0[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i]);
        let v = v0[i] + dt / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i]);
        assert!(
            rel(plant.q()[i], q) < 1e-13,
            "q{i}: {} vs {q}",
            plant.q()[i]
        );
        assert!(
            rel(plant.qd()[i], v) < 1e-12,
            "qd{i}: {} vs {v}",
            plant.qd()[i]
        );
    }
}

#[test]
fn a_missing_or_malformed_file_gives_mujocos_message_with_the_file() {
    if !available_or_skip("a_missing_or_malformed_file_gives_mujocos_message_with_the_file") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope.xml");
    let e = MujocoPlant::load(&missing).unwrap_err();
    assert!(matches!(e, MujocoError::Load { .. }), "{e}");
    assert!(e.to_string().contains("nope.xml"), "{e}");
    let bad = write_model(
        dir.path(),
        "bad.xml",
        "<mujoco><worldbody><body></worldbody>",
    );
    let e = MujocoPlant::load(&bad).unwrap_err().to_string();
    assert!(
        e.contains("bad.xml") && e.contains("MuJoCo cannot load"),
        "{e}"
    );
    // MuJoCo's own text (its XML parser names the problem), not ours.
    assert!(
        e.len() > "MuJoCo cannot load ".len() + bad.display().to_string().len() + 5,
        "{e}"
    );
    assert!(
        !Path::new("MUJOCO_LOG.TXT").exists(),
        "MuJoCo wrote its log into the cwd"
    );
}

#[test]
fn free_and_ball_joints_and_actuators_are_refused() {
    if !available_or_skip("free_and_ball_joints_and_actuators_are_refused") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let body = |joint: &str| {
        format!(
            r#"<mujoco><worldbody><body name="b">{joint}<inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></worldbody></mujoco>"#
        )
    };
    for (name, joint, word) in [
        (
            "free.xml",
            r#"<freejoint name="base"/>"#,
            "\"base\" is a free joint",
        ),
        (
            "ball.xml",
            r#"<joint name="shoulder" type="ball"/>"#,
            "\"shoulder\" is a ball joint",
        ),
        ("none.xml", "", "no joint"),
    ] {
        let path = write_model(dir.path(), name, &body(joint));
        let e = MujocoPlant::load(&path).unwrap_err();
        assert!(matches!(e, MujocoError::Unsupported { .. }), "{e}");
        let text = e.to_string();
        assert!(text.contains(word) && text.contains(name), "{text}");
    }
    let actuated = write_model(
        dir.path(),
        "motor.xml",
        r#"<mujoco><worldbody><body name="b"><joint name="j" type="hinge"/><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></worldbody><actuator><motor joint="j"/></actuator></mujoco>"#,
    );
    let e = MujocoPlant::load(&actuated).unwrap_err().to_string();
    assert!(
        e.contains("1 actuators") && e.contains("qfrc_applied"),
        "{e}"
    );
}

#[test]
fn a_timestep_that_disagrees_is_refused() {
    if !available_or_skip("a_timestep_that_disagrees_is_refused") {
        return;
    }
    let plant = MujocoPlant::load(&two_link_xml()).unwrap();
    assert_eq!(plant.timestep(), 1e-4);
    plant.check_timestep(1e-4).unwrap();
    let e = plant.check_timestep(1e-3).unwrap_err().to_string();
    assert!(
        e.contains("timestep=\"0.0001\"") && e.contains("sim.dt = 0.001"),
        "{e}"
    );
}

#[test]
fn a_bad_qacc_is_a_step_error_and_the_state_is_kept() {
    if !available_or_skip("a_bad_qacc_is_a_step_error_and_the_state_is_kept") {
        return;
    }
    let mut plant = MujocoPlant::load(&two_link_xml()).unwrap();
    plant.set_state(&[0.1, 0.2], &[0.3, 0.4]).unwrap();
    for _ in 0..10 {
        plant.step(1e-4, &[0.0, 0.0]).unwrap();
    }
    let (q, qd) = (plant.q().to_vec(), plant.qd().to_vec());
    // A force MuJoCo's acceleration cannot hold: it warns (mjWARN_BADQACC) and resets its
    // data; the plant reports it and keeps its state. Every time, not only the first.
    for tau in [[1e308, 0.0], [f64::NAN, 0.0], [0.0, f64::INFINITY]] {
        assert_eq!(
            plant.step(1e-4, &tau),
            Err(StepError::BadQacc),
            "tau = {tau:?}"
        );
        assert_eq!((plant.q(), plant.qd()), (&q[..], &qd[..]));
    }
    // The plant still steps from there.
    plant.step(1e-4, &[0.0, 0.0]).unwrap();
    assert_ne!(plant.q(), &q[..]);
    assert_eq!(plant.step(1e-4, &[0.0]), Err(StepError::BadInput));
    assert_eq!(plant.step(0.0, &[0.0, 0.0]), Err(StepError::BadInput));
}
