//! `ppc run` on a MuJoCo scenario (scenarios/mujoco/delay1.toml): a run names its engine in
//! metrics.json; a missing or malformed model file, a free joint, a disagreeing timestep or
//! a library that cannot be opened exit 2 with a clear message and nothing written. With the
//! `mujoco` feature each test prints `SKIPPED` when the library is absent
//! (`PPC_REQUIRE_MUJOCO=1` makes that a failure); without it, the kind is refused.

mod common;

use std::path::Path;
use std::process::Command;

use common::{repo, text};

fn scenario() -> String {
    repo()
        .join("scenarios/mujoco/delay1.toml")
        .display()
        .to_string()
}

/// `ppc run <mujoco scenario> --out <dir>/out <extra...>` with `env`.
fn run(dir: &Path, extra: &[&str], env: &[(&str, &str)]) -> std::process::Output {
    let out = dir.join("out");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_ppc"));
    cmd.arg("run")
        .arg(scenario())
        .arg("--out")
        .arg(&out)
        .arg("--no-plots")
        .args(extra)
        .current_dir(dir);
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().unwrap()
}

/// Exit 2, every word in stderr, and nothing written in `dir` (the cwd) but the model files.
fn refused(dir: &Path, extra: &[&str], env: &[(&str, &str)], words: &[&str]) {
    let before: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    let o = run(dir, extra, env);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
    for w in words {
        assert!(err.contains(w), "{extra:?}: {w:?} not in {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    let after: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(before, after, "{extra:?}: something was written");
}

#[cfg(not(feature = "mujoco"))]
#[test]
fn without_the_feature_a_mujoco_scenario_exits_2_with_the_way_to_turn_it_on() {
    let dir = tempfile::tempdir().unwrap();
    refused(
        dir.path(),
        &[],
        &[],
        &["robot.model", "fetch-mujoco.sh", "--features mujoco"],
    );
}

#[cfg(feature = "mujoco")]
#[test]
fn a_mujoco_run_names_its_engine_in_metrics_json() {
    if !ppc_mujoco::available_or_skip("a_mujoco_run_names_its_engine_in_metrics_json") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let o = run(dir.path(), &["--set", "sim.t_end=1"], &[]);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let metrics: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("out/metrics.json")).unwrap())
            .unwrap();
    assert_eq!(metrics["status"], "completed");
    assert_eq!(metrics["engine"]["name"], "mujoco");
    assert_eq!(metrics["engine"]["version"], ppc_mujoco::PINNED_VERSION);
    assert!(!Path::new("MUJOCO_LOG.TXT").exists());
    assert!(!dir.path().join("MUJOCO_LOG.TXT").exists());
}

#[cfg(feature = "mujoco")]
#[test]
fn bad_mujoco_inputs_exit_2_with_a_message_and_write_nothing() {
    if !ppc_mujoco::available_or_skip("bad_mujoco_inputs_exit_2_with_a_message_and_write_nothing") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("malformed.xml"), "<mujoco><worldbody><body>").unwrap();
    std::fs::write(
        d.join("free.xml"),
        r#"<mujoco><option timestep="0.0001"/><worldbody><body name="base"><freejoint name="floating"/><inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/></body></worldbody></mujoco>"#,
    )
    .unwrap();
    let model = |f: &str| format!("robot.model=\"{}\"", d.join(f).display());
    let (missing, malformed, free) = (
        model("missing.xml"),
        model("malformed.xml"),
        model("free.xml"),
    );
    refused(
        d,
        &["--set", &missing],
        &[],
        &["robot.model", "missing.xml", "no such file"],
    );
    refused(
        d,
        &["--set", &malformed],
        &[],
        &["robot.model", "malformed.xml", "MuJoCo cannot load"],
    );
    refused(
        d,
        &["--set", &free],
        &[],
        &["\"floating\" is a free joint", "free.xml"],
    );
    refused(
        d,
        &["--set", "sim.dt=2e-4"],
        &[],
        &["timestep=\"1e-4\"", "sim.dt = 2e-4"],
    );
    refused(
        d,
        &[],
        &[("PPC_MUJOCO_LIB", "/nonexistent/libmujoco.so")],
        &[
            "cannot open the MuJoCo library /nonexistent/libmujoco.so",
            "fetch-mujoco.sh",
        ],
    );
}
