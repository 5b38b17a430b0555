//! Every algorithm against Pinocchio's, on the committed fixtures of `tests/fixtures/`
//! (made by `tools/pinocchio_fixtures.py`; no Python needed here):
//! `|ours - pinocchio| <= 1e-9 max(1, |pinocchio|)` for `rnea`, `M` (crba), `nle`, `G`, `C`
//! (computeCoriolisMatrix) and `qdd` (aba), on every robot of `robots/` and the test chain.

use ppc_dynamics::{Model, aba, crba_forward_dynamics, rnea};
use serde::Deserialize;
use std::path::{Path, PathBuf};

#[derive(Deserialize)]
struct Fixture {
    robot: String,
    urdf: String,
    pinocchio_version: String,
    gravity: Vec<f64>,
    joint_names: Vec<String>,
    states: Vec<State>,
}

#[derive(Deserialize)]
#[serde(rename_all = "snake_case")]
struct State {
    q: Vec<f64>,
    qd: Vec<f64>,
    qdd: Vec<f64>,
    tau: Vec<f64>,
    tau_in: Vec<f64>,
    qdd_aba: Vec<f64>,
    #[serde(rename = "M")]
    m: Vec<Vec<f64>>,
    nle: Vec<f64>,
    g: Vec<f64>,
    #[serde(rename = "C")]
    c: Vec<Vec<f64>>,
}

const TOL: f64 = 1e-9;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Asserts the tolerance and returns the worst `|a - b| / max(1, |b|)`.
fn close(what: &str, robot: &str, k: usize, ours: &[f64], theirs: &[f64]) -> f64 {
    assert_eq!(ours.len(), theirs.len(), "{robot} state {k} {what}: length");
    let mut worst: f64 = 0.0;
    for (i, (a, b)) in ours.iter().zip(theirs).enumerate() {
        worst = worst.max((a - b).abs() / b.abs().max(1.0));
        assert!(
            (a - b).abs() <= TOL * b.abs().max(1.0),
            "{robot} state {k} {what}[{i}]: ours {a:e}, Pinocchio {b:e}, diff {:e}",
            (a - b).abs()
        );
    }
    worst
}

fn check(stem: &str) {
    let path = root()
        .join("crates/dynamics/tests/fixtures")
        .join(format!("{stem}.json"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let fx: Fixture = serde_json::from_str(&text).unwrap();
    assert_eq!(fx.robot, stem);
    assert!(fx.pinocchio_version.starts_with('4') || fx.pinocchio_version.starts_with('3'));
    assert!(
        fx.states.len() >= 20,
        "{stem}: only {} states",
        fx.states.len()
    );
    let model = Model::from_urdf_file(root().join(&fx.urdf)).unwrap();
    assert_eq!(
        model.gravity_vector().to_vec(),
        fx.gravity,
        "{stem}: gravity"
    );
    let names: Vec<&str> = model.joints().iter().map(|j| j.name.as_str()).collect();
    assert_eq!(names, fx.joint_names, "{stem}: joint order");
    let n = model.dof();
    let mut d = model.new_data();
    let flat = |m: &[Vec<f64>]| m.iter().flatten().copied().collect::<Vec<f64>>();
    let mut worst: f64 = 0.0;
    for (k, s) in fx.states.iter().enumerate() {
        worst = worst.max(close(
            "rnea",
            stem,
            k,
            rnea(&model, &mut d, &s.q, &s.qd, &s.qdd),
            &s.tau,
        ));
        model.compute_mass_matrix(&mut d, &s.q);
        worst = worst.max(close("M", stem, k, &d.mass, &flat(&s.m)));
        model.compute_nle(&mut d, &s.q, &s.qd);
        worst = worst.max(close("nle", stem, k, &d.nle, &s.nle));
        model.compute_gravity(&mut d, &s.q);
        worst = worst.max(close("g", stem, k, &d.gravity, &s.g));
        model.compute_coriolis(&mut d, &s.q, &s.qd);
        worst = worst.max(close("C", stem, k, &d.coriolis, &flat(&s.c)));
        assert_eq!(d.coriolis.len(), n * n);
        worst = worst.max(close(
            "aba",
            stem,
            k,
            aba(&model, &mut d, &s.q, &s.qd, &s.tau_in),
            &s.qdd_aba,
        ));
        worst = worst.max(close(
            "forward_dynamics",
            stem,
            k,
            model.forward_dynamics(&mut d, &s.q, &s.qd, &s.tau_in),
            &s.qdd_aba,
        ));
        worst = worst.max(close(
            "crba_forward_dynamics",
            stem,
            k,
            crba_forward_dynamics(&model, &mut d, &s.q, &s.qd, &s.tau_in),
            &s.qdd_aba,
        ));
    }
    eprintln!("{stem}: worst relative difference to Pinocchio {worst:e}");
}

#[test]
fn two_link_urdf_matches_pinocchio() {
    check("two_link");
}

#[test]
fn planar3_matches_pinocchio() {
    check("planar3");
}

#[test]
fn ur5_matches_pinocchio() {
    check("ur5");
}

#[test]
fn panda_matches_pinocchio() {
    check("panda");
}

#[test]
fn test_chain_with_unaligned_prismatic_and_fixed_joints_matches_pinocchio() {
    check("test_chain");
}
