//! `robot.kind = "mujoco"`: the paper's arm as MJCF (scenarios/mujoco/two_link.xml) stepped
//! by MuJoCo under Delay 1 against our plant, its tick allocation-free, the scenario checks.
//! With the `mujoco` feature each test prints `SKIPPED` when the library is absent
//! (`PPC_REQUIRE_MUJOCO=1` makes that a failure); without it, the kind is refused.

mod common;

use std::path::PathBuf;

use ppc_sim::{Config, ScenarioError, Source};
use ppc_testkit::CountingAllocator;

#[global_allocator]
static ALLOC: CountingAllocator = CountingAllocator;

fn mujoco_scenario(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/mujoco")
        .join(name)
}

fn load(sets: &[&str]) -> Result<Config, ScenarioError> {
    let src = Source::from_file(&mujoco_scenario("delay1.toml")).unwrap();
    let src = src.with_overrides(&sets.iter().map(|s| s.to_string()).collect::<Vec<_>>());
    Config::load(&src)
}

#[cfg(not(feature = "mujoco"))]
#[test]
fn without_the_feature_the_kind_is_refused_with_the_way_to_turn_it_on() {
    let e = load(&[]).unwrap_err().to_string();
    assert!(
        e.contains("robot.model") && e.contains("--features mujoco") && e.contains("fetch-mujoco"),
        "{e}"
    );
}

/// The relative difference accepted between the metrics of MuJoCo's RK4 and ours on the same
/// arm. Both are the classical RK4 with the force held over the step (one step agrees to
/// 1e-13, ppc-mujoco's tests); what differs is the arithmetic (MuJoCo's recursive
/// Newton-Euler bias and LDL solve against our closed form), rounding at 1e-16 per step.
/// Measured (this test prints it; README "MuJoCo"): RMSE relative 2.5e-16 and 2.0e-16, the
/// observer's RMSE equal, the trajectories 6e-16 rad apart at most over the 100k steps. The
/// tolerance leaves four orders of magnitude for another CPU or libm.
#[cfg(feature = "mujoco")]
const RMSE_TOLERANCE: f64 = 1e-12;

#[cfg(feature = "mujoco")]
#[test]
fn delay1_on_mujoco_has_our_plants_status_and_rmse() {
    if !ppc_mujoco::available_or_skip("delay1_on_mujoco_has_our_plants_status_and_rmse") {
        return;
    }
    let ours = ppc_sim::simulate(&common::load("delay1", &[])).unwrap();
    let cfg = load(&[]).unwrap();
    let theirs = ppc_sim::simulate(&cfg).unwrap();
    assert_eq!(theirs.outcome.status, ours.outcome.status);
    assert_eq!(theirs.outcome.steps, ours.outcome.steps);
    let engine = theirs
        .metrics
        .engine
        .as_ref()
        .expect("metrics name the engine");
    assert_eq!(engine.name, "mujoco");
    assert_eq!(engine.version, ppc_mujoco::PINNED_VERSION);
    assert!(engine.integrator.contains("RK4"), "{}", engine.integrator);
    assert!(ours.metrics.engine.is_none());
    for (j, (a, b)) in ours
        .metrics
        .joints
        .iter()
        .zip(&theirs.metrics.joints)
        .enumerate()
    {
        let rel = |x: f64, y: f64| (x - y).abs() / x.abs();
        let (obs_a, obs_b) = (a.observer_rmse.unwrap(), b.observer_rmse.unwrap());
        eprintln!(
            "joint {}: rmse ours {:.12e} mujoco {:.12e} (relative {:.2e}); observer rmse relative {:.2e}; max |F| relative {:.2e}",
            j + 1,
            a.rmse,
            b.rmse,
            rel(a.rmse, b.rmse),
            rel(obs_a, obs_b),
            rel(a.max_abs_torque, b.max_abs_torque)
        );
        assert!(rel(a.rmse, b.rmse) < RMSE_TOLERANCE, "joint {}", j + 1);
        assert!(rel(obs_a, obs_b) < RMSE_TOLERANCE, "joint {}", j + 1);
        assert!(rel(a.max_abs_error, b.max_abs_error) < RMSE_TOLERANCE);
    }
}

#[cfg(feature = "mujoco")]
#[test]
fn a_mujoco_run_does_not_allocate() {
    if !ppc_mujoco::available_or_skip("a_mujoco_run_does_not_allocate") {
        return;
    }
    assert!(ppc_testkit::is_counting());
    let cfg = load(&["sim.t_end=2"]).unwrap();
    let (n, outcome, count) = common::run_allocations(&cfg);
    assert_eq!(outcome.status, ppc_sim::RunStatus::Completed);
    assert_eq!(count, 20_001);
    assert_eq!(n, 0, "the MuJoCo robot side allocated");
}

#[cfg(feature = "mujoco")]
#[test]
fn scenario_problems_of_a_mujoco_robot() {
    if !ppc_mujoco::available_or_skip("scenario_problems_of_a_mujoco_robot") {
        return;
    }
    for (sets, words) in [
        (
            vec!["sim.dt=1e-3"],
            vec!["robot.model", "timestep=\"1e-4\"", "sim.dt = 0.001"],
        ),
        (
            vec!["robot.model=\"missing.xml\""],
            vec!["robot.model", "missing.xml", "no such file"],
        ),
        (
            vec!["nominal={}"],
            vec!["nominal.kind", "is missing", "robot.kind = \"mujoco\""],
        ),
        (vec!["nominal.kind=\"planar3\""], vec!["3 joints", "has 2"]),
        (
            vec!["robot.mass=[1.0, 1.0]"],
            vec!["robot.mass", "not used"],
        ),
        (
            vec!["robot.kind=\"two_link\""],
            vec!["robot.model", "only used with kind = \"mujoco\""],
        ),
        (
            vec!["nominal.kind=\"mujoco\""],
            vec!["nominal.kind", "cannot be a nominal model"],
        ),
    ] {
        let e = load(&sets).unwrap_err().to_string();
        for w in &words {
            assert!(e.contains(w), "{sets:?}: {w:?} not in {e}");
        }
    }
    // The resolved scenario holds the file's absolute path.
    let cfg = load(&[]).unwrap();
    let model = cfg.scenario().robot.model.clone().unwrap();
    assert!(PathBuf::from(&model).is_absolute(), "{model}");
    assert_eq!(cfg.mujoco().unwrap().dof, 2);
}

#[cfg(feature = "mujoco")]
#[test]
fn joint_friction_in_the_file_acts_on_the_run() {
    // 5 s: past the first second's transient, the observer's estimate carries the friction
    // (measured: its RMSE against d alone 0.456 / 0.267 N m with friction, 0.039 / 0.049 without).
    if !ppc_mujoco::available_or_skip("joint_friction_in_the_file_acts_on_the_run") {
        return;
    }
    let friction = Source::from_file(&mujoco_scenario("delay1-friction.toml"))
        .unwrap()
        .with_overrides(&["sim.t_end=5".to_string()]);
    let with = ppc_sim::simulate(&Config::load(&friction).unwrap()).unwrap();
    let without = ppc_sim::simulate(&load(&["sim.t_end=5"]).unwrap()).unwrap();
    assert_eq!(with.outcome.status, ppc_sim::RunStatus::Completed);
    // The observer picks the friction up: its error against d alone grows.
    for (a, b) in with.metrics.joints.iter().zip(&without.metrics.joints) {
        eprintln!(
            "observer rmse with friction {:?}, without {:?}",
            a.observer_rmse, b.observer_rmse
        );
        assert!(a.observer_rmse.unwrap() > 2.0 * b.observer_rmse.unwrap());
        assert_ne!(a.rmse, b.rmse);
    }
}
