//! n-DOF robots from URDF in scenarios: the shipped scenarios of `scenarios/robots/` keep the
//! funnel, the URDF two-link arm reproduces the closed-form paper run, and every robot /
//! nominal-model key is validated with an error that names it.

use std::path::{Path, PathBuf};

use ppc_sim::{Config, ScenarioError, Source, simulate};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// `scenarios/<rel>` loaded with `--set` overrides.
fn load(rel: &str, sets: &[&str]) -> Config {
    Config::load(&source(rel, sets)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

fn source(rel: &str, sets: &[&str]) -> Source {
    let path = repo().join("scenarios").join(rel);
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    Source::from_file(&path).unwrap().with_overrides(&sets)
}

/// A scenario from text, relative paths resolved against `dir`.
fn text_source(text: &str, dir: &Path, sets: &[&str]) -> Source {
    Source {
        name: "test.toml".into(),
        text: text.into(),
        overrides: sets.iter().map(|s| s.to_string()).collect(),
        dir: Some(dir.to_path_buf()),
    }
}

/// The problems of a scenario that must not validate.
fn problems(src: &Source) -> Vec<ppc_sim::Problem> {
    match Config::load(src) {
        Ok(_) => panic!("{}: must not validate", src.name),
        Err(e @ ScenarioError::Invalid { .. }) => e.problems().to_vec(),
        Err(e) => panic!("{e}"),
    }
}

/// The one problem with `key`, whose message or fix contains every part of `want`.
fn expect(problems: &[ppc_sim::Problem], key: &str, want: &[&str]) {
    let p = problems
        .iter()
        .find(|p| p.key == key)
        .unwrap_or_else(|| panic!("no problem with `{key}` in {problems:#?}"));
    let text = p.to_string();
    for w in want {
        assert!(text.contains(w), "`{key}`: {text}\nshould contain `{w}`");
    }
}

/// A fresh directory under the system's temporary directory.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ppc-sim-robots-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn each_robot_scenario_keeps_the_true_error_inside_the_funnel() {
    for (file, dof) in [
        ("robots/planar3.toml", 3),
        ("robots/ur5.toml", 6),
        ("robots/panda.toml", 7),
        ("robots/panda-payload.toml", 7),
    ] {
        let cfg = load(file, &[]);
        assert_eq!(cfg.dof(), dof, "{file}");
        let run = simulate(&cfg).unwrap();
        let m = &run.metrics;
        assert_eq!(
            m.status,
            ppc_sim::RunStatus::Completed,
            "{file}: {:?}",
            m.violation
        );
        assert_eq!(m.steps, 100_000, "{file}");
        assert_eq!(m.joints.len(), dof);
        for (i, j) in m.joints.iter().enumerate() {
            assert!(
                j.max_error_over_bound < 1.0,
                "{file} joint {}: max |e|/lambda = {}",
                i + 1,
                j.max_error_over_bound
            );
            assert_eq!(j.bound_exceeded_at, None, "{file} joint {}", i + 1);
            assert!(j.observer_rmse.is_some_and(f64::is_finite));
        }
        // The recording is n-generic: 14 columns per joint and 3 others.
        assert_eq!(run.recorder.width(), 14 * dof + 3, "{file}");
        assert!(run.recorder.column(&format!("q_{dof}")).is_some());
    }
}

#[test]
fn the_urdf_two_link_arm_reproduces_the_closed_form_paper_run() {
    // scenarios/robots/two_link_urdf.toml is scenarios/paper/delay3.toml on robots/two_link.urdf:
    // the chain algorithms (ABA in RK4, RNEA/CRBA in the observer) instead of the closed form.
    let closed = simulate(&load("paper/delay3.toml", &[])).unwrap();
    let urdf_cfg = load("robots/two_link_urdf.toml", &[]);
    assert!(
        urdf_cfg.robot().two_link_params().is_none(),
        "must be a chain"
    );
    let urdf = simulate(&urdf_cfg).unwrap();
    assert_eq!(urdf.metrics.status, ppc_sim::RunStatus::Completed);
    let (a, b) = (&closed.recorder, &urdf.recorder);
    assert_eq!(a.columns(), b.columns());
    assert_eq!(a.rows(), b.rows());
    let mut worst = 0.0f64;
    for r in 0..a.rows() {
        for (x, y) in a.row(r).iter().zip(b.row(r)) {
            worst = worst.max((x - y).abs() / x.abs().max(1.0));
        }
    }
    assert!(worst < 1e-9, "largest difference {worst:e}");
    for (x, y) in closed.metrics.joints.iter().zip(&urdf.metrics.joints) {
        assert!((x.rmse - y.rmse).abs() < 1e-9);
    }
}

#[test]
fn the_paper_scenario_still_resolves_to_the_closed_form_arm() {
    let cfg = Config::load(&Source::builtin()).unwrap();
    assert!(cfg.robot().two_link_params().is_some());
    let r = &cfg.scenario().robot;
    assert_eq!(r.kind.as_deref(), Some("two_link"));
    assert_eq!(r.mass.as_deref(), Some(&[0.8, 0.5][..]));
    assert_eq!(r.length.as_deref(), Some(&[0.4, 0.2][..]));
    assert_eq!(r.link_inertia.as_deref(), Some(&[0.6, 0.4][..]));
    assert!(r.urdf.is_none() && r.mass_scale.is_none());
    // An empty [robot] is the paper's arm too, with its parameters filled in.
    let cfg = Config::load(&text_source("", Path::new("."), &[])).unwrap();
    assert_eq!(cfg.scenario().robot.kind.as_deref(), Some("two_link"));
    assert_eq!(cfg.scenario().robot.mass.as_deref(), Some(&[0.8, 0.5][..]));
}

#[test]
fn a_urdf_path_is_relative_to_the_scenario_file_and_resolved_absolute() {
    let dir = temp_dir("relative");
    std::fs::create_dir_all(dir.join("arm")).unwrap();
    std::fs::copy(repo().join("robots/planar3.urdf"), dir.join("arm/p3.urdf")).unwrap();
    let text = std::fs::read_to_string(repo().join("scenarios/robots/planar3.toml"))
        .unwrap()
        .replace("kind = \"planar3\"", "urdf = \"arm/p3.urdf\"");
    std::fs::write(dir.join("s.toml"), &text).unwrap();
    let sets = ["sim.t_end=0.3"];
    let src = Source::from_file(&dir.join("s.toml"))
        .unwrap()
        .with_overrides(&sets.map(String::from));
    let cfg = Config::load(&src).unwrap_or_else(|e| panic!("{e}"));
    let builtin = load("robots/planar3.toml", &sets);
    assert_eq!(cfg.robot().dof(), 3);
    // `urdf` alone means kind = "urdf"; the resolved file holds the absolute path.
    let r = &cfg.scenario().robot;
    assert_eq!(r.kind.as_deref(), Some("urdf"));
    let resolved = PathBuf::from(r.urdf.as_deref().unwrap());
    assert!(resolved.is_absolute(), "{resolved:?}");
    assert_eq!(
        resolved,
        dir.join("arm/p3.urdf").canonicalize().unwrap(),
        "the path resolves against the file's directory"
    );
    // The same file, so the same run as the built-in planar3.
    let (a, b) = (simulate(&cfg).unwrap(), simulate(&builtin).unwrap());
    assert_eq!(
        a.recorder.row(a.recorder.rows() - 1),
        b.recorder.row(b.recorder.rows() - 1)
    );
    // The resolved scenario reruns from anywhere (here: another directory), bit for bit.
    let again = toml::to_string(&cfg.scenario()).unwrap();
    let elsewhere = temp_dir("elsewhere");
    let cfg2 =
        Config::load(&text_source(&again, &elsewhere, &[])).unwrap_or_else(|e| panic!("{e}"));
    let c = simulate(&cfg2).unwrap();
    assert_eq!(trajectory(&a), trajectory(&c));
    let _ = std::fs::remove_dir_all(&dir);
    let _ = std::fs::remove_dir_all(&elsewhere);
}

fn trajectory(run: &ppc_sim::RunResult) -> String {
    ppc_sim::trajectory_csv(&run.recorder)
}

#[test]
fn a_urdf_that_does_not_load_names_the_key_the_path_and_the_reason() {
    let dir = temp_dir("bad-urdf");
    std::fs::write(
        dir.join("bad.urdf"),
        "<robot name=\"x\"><link name=\"a\"/></robot>",
    )
    .unwrap();
    std::fs::write(dir.join("branch.urdf"), "<robot name=\"x\"><link").unwrap();
    let p = problems(&text_source("[robot]\nurdf = \"bad.urdf\"\n", &dir, &[]));
    assert_eq!(p.len(), 1, "{p:#?}");
    expect(
        &p,
        "robot.urdf",
        &["bad.urdf", "cannot be loaded", "no moving joint", "line 2"],
    );
    let p = problems(&text_source("[robot]\nurdf = \"branch.urdf\"\n", &dir, &[]));
    expect(&p, "robot.urdf", &["branch.urdf", "not valid URDF"]);
    // A missing file: the absolute path it looked for, and where relative paths start.
    let p = problems(&text_source(
        "[robot]\nkind = \"urdf\"\nurdf = \"nope.urdf\"\n",
        &dir,
        &[],
    ));
    expect(
        &p,
        "robot.urdf",
        &[
            "nope.urdf",
            "cannot read URDF file",
            "scenario file's directory",
        ],
    );
    // The same for the nominal model's file.
    let p = problems(&source("robots/panda.toml", &["nominal.urdf=nope.urdf"]));
    expect(
        &p,
        "nominal.urdf",
        &["nope.urdf", "cannot read URDF file", "--set"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn robot_kinds_and_their_keys_are_checked() {
    let p = problems(&source("robots/panda.toml", &["robot.kind=pand"]));
    expect(
        &p,
        "robot.kind",
        &["\"pand\"", "not a known robot", "panda", "ur5", "urdf"],
    );
    // kind = "urdf" without a file, a file with another kind.
    let p = problems(&source("robots/panda.toml", &["robot.kind=urdf"]));
    expect(&p, "robot.urdf", &["is missing"]);
    let p = problems(&source("paper/delay1.toml", &["robot.urdf=x.urdf"]));
    expect(
        &p,
        "robot.urdf",
        &["only used with kind = \"urdf\"", "\"two_link\""],
    );
    // The closed-form parameters are rejected for a URDF robot, each by its key.
    let p = problems(&source(
        "robots/panda.toml",
        &[
            "robot.mass=[1, 2]",
            "robot.length=[1, 2]",
            "robot.link_inertia=[1, 2]",
            "robot.inertia=literal",
        ],
    ));
    for key in ["mass", "length", "link_inertia", "inertia"] {
        expect(
            &p,
            &format!("robot.{key}"),
            &["closed-form two-link arm", "\"panda\"", "mass_scale"],
        );
    }
    let p = problems(&source("robots/panda.toml", &["nominal.mass=[1, 2]"]));
    expect(&p, "nominal.mass", &["closed-form two-link arm"]);
    // The paper's two-link file with a URDF kind: its closed-form keys must go.
    let p = problems(&source("paper/delay1.toml", &["robot.kind=two_link_urdf"]));
    expect(&p, "robot.mass", &["\"two_link_urdf\"", "line 11"]);
}

#[test]
fn mass_scale_names_the_movable_links_and_scales_only_its_model() {
    let p = problems(&source(
        "robots/panda.toml",
        &[
            "robot.mass_scale={panda_link9 = 2}",
            "nominal.mass_scale={panda_link7 = 0}",
        ],
    ));
    expect(
        &p,
        "robot.mass_scale.panda_link9",
        &[
            "no movable link `panda_link9`",
            "panda_link1",
            "panda_link7",
        ],
    );
    expect(&p, "nominal.mass_scale.panda_link7", &["> 0"]);

    // nominal.mass_scale: the observer's model is 50 % heavier in link 7, the plant is not.
    let cfg = load(
        "robots/panda.toml",
        &["nominal.mass_scale={panda_link7 = 1.5}"],
    );
    let plain = load("robots/panda.toml", &[]);
    assert_eq!(cfg.robot().body_mass(6), plain.robot().body_mass(6));
    assert!((cfg.nominal().body_mass(6) - 1.5 * plain.robot().body_mass(6)).abs() < 1e-12);
    assert_eq!(cfg.nominal().body_mass(5), plain.robot().body_mass(5));
    // robot.mass_scale: copied into the nominal model unless nominal.mass_scale is given.
    let cfg = load("robots/panda.toml", &["robot.mass_scale={panda_link7 = 2}"]);
    assert_eq!(cfg.nominal().body_mass(6), cfg.robot().body_mass(6));
    let cfg = load(
        "robots/panda.toml",
        &[
            "robot.mass_scale={panda_link7 = 2}",
            "nominal.mass_scale={}",
        ],
    );
    assert!((cfg.robot().body_mass(6) - 2.0 * cfg.nominal().body_mass(6)).abs() < 1e-12);
    // The closed-form arm's links are link1 and link2.
    let cfg = load("paper/delay1.toml", &["nominal.mass_scale={link2 = 2}"]);
    assert_eq!(cfg.nominal().body_mass(1), 1.0);
    assert_eq!(cfg.robot().body_mass(1), 0.5);
}

#[test]
fn the_nominal_model_may_be_another_robot_with_as_many_joints() {
    // The payload scenario: the plant carries 2 kg more than the observer's model.
    let cfg = load("robots/panda-payload.toml", &[]);
    assert_eq!(cfg.robot().name(), "panda_payload");
    assert_eq!(cfg.nominal().name(), "panda");
    assert!((cfg.robot().body_mass(6) - cfg.nominal().body_mass(6) - 2.0).abs() < 1e-12);
    assert!(
        cfg.scenario()
            .robot
            .urdf
            .as_deref()
            .is_some_and(|p| Path::new(p).is_absolute())
    );
    assert_eq!(cfg.scenario().nominal.kind.as_deref(), Some("panda"));
    let p = problems(&source("robots/panda.toml", &["nominal.kind=ur5"]));
    expect(&p, "nominal.kind", &["`ur5` has 6 joints", "`panda` has 7"]);
    let p = problems(&source("robots/panda.toml", &["nominal.kind=urdf"]));
    expect(&p, "nominal.urdf", &["is missing"]);
    // nominal.g alone changes only the nominal model's gravity.
    let cfg = load("robots/panda.toml", &["nominal.g=0"]);
    assert_eq!(cfg.nominal().gravity_vector(), [0.0, 0.0, 0.0]);
    assert_eq!(cfg.robot().gravity_vector(), [0.0, 0.0, -9.81]);
    // robot.g is (0, 0, -g) for URDF robots.
    let cfg = load("robots/ur5.toml", &["robot.g=3"]);
    assert_eq!(cfg.robot().gravity_vector(), [0.0, 0.0, -3.0]);
    assert_eq!(cfg.nominal().gravity_vector(), [0.0, 0.0, -3.0]);
}

#[test]
fn per_joint_keys_are_checked_against_the_robots_joints() {
    let p = problems(&source(
        "robots/panda.toml",
        &[
            "initial.q=[0, 0]",
            "reference.amplitude=[0.1]",
            "controller.k_velocity=[1, 1, 1]",
            "controller.position_funnel.end=[0.05, 0.05]",
            "noise.torque_std=[0, 0]",
        ],
    ));
    expect(
        &p,
        "initial.q",
        &["has 2 entries but the robot has 7 joints"],
    );
    expect(
        &p,
        "reference.amplitude",
        &["has 1 entries but the robot has 7 joints"],
    );
    expect(&p, "controller.k_velocity", &["has 3 entries"]);
    expect(&p, "controller.position_funnel.end", &["7 joints"]);
    expect(&p, "noise.torque_std", &["7 joints"]);
    // Chen's lower-triangular Y exists for two joints only.
    let p = problems(&source(
        "robots/panda.toml",
        &["observer.kind=chen", "observer.y=lower_triangular"],
    ));
    expect(&p, "observer.y", &["needs 2 joints"]);
}

#[test]
fn other_controllers_and_observers_run_on_the_panda() {
    // Nothing in the loop assumes two joints: the model-based yardsticks over the nominal URDF
    // model, Chen's observer, noise and a sampled controller on 7 joints. (PD + gravity needs
    // gains scaled to each joint's inertia, here 100 M_ii and 20 M_ii: its defaults, kp = 100 and
    // kd = 20 on every joint, are unstable on the light wrist under the delays.)
    for sets in [
        vec!["controller.kind=computed_torque", "observer.kind=none"],
        vec![
            "controller.kind=pd_gravity",
            "controller.kp=[46.5, 76.3, 40.9, 64.3, 3.59, 3.27, 0.491]",
            "controller.kd=[9.3, 15.3, 8.2, 12.9, 0.72, 0.65, 0.098]",
            "observer.kind=chen",
        ],
        vec![
            "noise.position_std=1e-5",
            "noise.torque_std=1e-3",
            "sim.control_period=0.0005",
        ],
    ] {
        let mut all = vec!["sim.t_end=1"];
        all.extend(&sets);
        let run = simulate(&load("robots/panda.toml", &all)).unwrap();
        assert_eq!(
            run.metrics.status,
            ppc_sim::RunStatus::Completed,
            "{sets:?}"
        );
        assert_eq!(run.metrics.joints.len(), 7);
        for j in &run.metrics.joints {
            assert!(j.rmse.is_finite() && j.rmse < 0.1, "{sets:?}: {}", j.rmse);
        }
    }
}
