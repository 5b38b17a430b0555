//! `ppc` end to end: every paper scenario runs and writes its files; every kind of bad input
//! exits with code 2, a message naming the key, and writes nothing.

use crate::common;
use common::{paper, ppc, text};

const PLOTS: [&str; 6] = [
    "tracking",
    "position_error",
    "velocity_error",
    "torque",
    "disturbance",
    "delays",
];

#[test]
fn run_writes_every_output_for_each_paper_scenario() {
    let tmp = tempfile::tempdir().unwrap();
    for name in ["delay0", "delay1", "delay2", "delay3", "delay4"] {
        let out = tmp.path().join(name);
        let o = ppc(
            &["run", &paper(name), "--out", out.to_str().unwrap()],
            tmp.path(),
        );
        assert!(o.status.success(), "{name}: {}", text(&o.stderr));
        let stdout = text(&o.stdout);
        assert!(
            stdout.contains("completed") && stdout.contains("rmse"),
            "{stdout}"
        );
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap())
                .unwrap();
        assert_eq!(m["status"], "completed");
        assert_eq!(m["t_end"], 10.0);
        assert_eq!(m["steps"], 100_000);
        assert!(m["violation"].is_null());
        for key in [
            "rmse",
            "max_abs_error",
            "max_error_over_bound",
            "bound_exceeded_at",
            "final_abs_error",
            "observer_rmse",
            "max_abs_torque",
        ] {
            assert!(
                m["joints"][0].get(key).is_some() && m["joints"][1].get(key).is_some(),
                "{key}"
            );
        }
        let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
        let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
        for col in [
            "t", "q_1", "qdot_2", "q_ref_1", "e_2", "bound_1", "u_1", "f_2", "d_1", "d_hat_2",
            "tau_s", "tau_u",
        ] {
            assert!(header.contains(&col), "{col} missing from {header:?}");
        }
        assert_eq!(
            csv.lines().count(),
            1 + 10_001,
            "header + rows at t = 0, 1 ms, ..., 10 s"
        );
        for stem in PLOTS {
            for ext in ["png", "svg"] {
                let p = out.join(format!("{stem}.{ext}"));
                assert!(
                    std::fs::metadata(&p)
                        .map(|m| m.len() > 1000)
                        .unwrap_or(false),
                    "{}",
                    p.display()
                );
            }
        }
        let leftovers: Vec<_> = std::fs::read_dir(&out)
            .unwrap()
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .collect();
        assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    }
}

#[test]
fn the_resolved_scenario_reruns_bit_identically() {
    let tmp = tempfile::tempdir().unwrap();
    let a = tmp.path().join("a");
    let b = tmp.path().join("b");
    let o = ppc(
        &[
            "run",
            &paper("delay2"),
            "--set",
            "sim.t_end=1",
            "--no-plots",
            "--out",
            a.to_str().unwrap(),
        ],
        tmp.path(),
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let resolved = a.join("scenario.toml");
    let o = ppc(
        &[
            "run",
            resolved.to_str().unwrap(),
            "--no-plots",
            "--out",
            b.to_str().unwrap(),
        ],
        tmp.path(),
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let ta = std::fs::read(a.join("trajectory.csv")).unwrap();
    let tb = std::fs::read(b.join("trajectory.csv")).unwrap();
    assert!(ta == tb, "rerunning scenario.toml changed the trajectory");
}

#[test]
fn run_without_arguments_runs_the_builtin_paper_scenario() {
    let tmp = tempfile::tempdir().unwrap();
    let o = ppc(&["run", "--set", "sim.t_end=1", "--no-plots"], tmp.path());
    assert!(o.status.success(), "{}", text(&o.stderr));
    let m = std::fs::read_to_string(tmp.path().join("runs/paper-delay1/metrics.json")).unwrap();
    assert!(m.contains("\"completed\""));
}

#[test]
fn a_funnel_exit_is_a_result_with_exit_code_0() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("v");
    let o = ppc(
        &[
            "run",
            &paper("delay1"),
            "--set",
            "controller.k_position=[20, 2.5]",
            "--out",
            out.to_str().unwrap(),
        ],
        tmp.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("funnel_violated"));
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["status"], "funnel_violated");
    let v = &m["violation"];
    assert!(v["t"].as_f64().unwrap() > 0.0);
    assert_eq!(v["joint"], 1);
    assert_eq!(v["stage"], "velocity");
}

#[test]
fn a_diverged_runs_summary_says_which_numbers_measure_what() {
    // The clamp with the old margin 1 - 1e-9 diverges at t = 0.6474 s after the true error of
    // joint 2 reached its funnel at 0.6312 s (crates/sim/tests/clamp.rs).
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("d");
    let o = ppc(
        &[
            "run",
            &paper("delay1-step"),
            "--set",
            "controller.clamp_at=0.999999999",
            "--no-plots",
            "--out",
            out.to_str().unwrap(),
        ],
        tmp.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let stdout = text(&o.stdout);
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    let (t_stop, u) = (m["t_stop"].as_f64().unwrap(), &m["until_violation"]);
    let t_cut = u["t"].as_f64().unwrap();
    assert_eq!(m["status"], "diverged");
    assert_eq!(
        (u["by"].as_str(), u["joint"].as_u64()),
        (Some("true_error"), Some(2))
    );
    let status =
        format!("status  diverged at t = {t_stop} s; metrics up to the violation at t = {t_cut} s");
    assert!(stdout.contains(&status), "{stdout}");
    assert_eq!(
        m["summary"].as_str(),
        stdout
            .lines()
            .find(|l| l.starts_with("status"))
            .map(|l| &l[8..])
    );
    // Both tables, labelled; every number of 1e6 or more is in the whole run's table, under
    // its label, and printed short.
    let until = stdout
        .find(&format!("up to the violation at t = {t_cut} s"))
        .unwrap();
    let whole = stdout
        .find("the divergence included (not a measure of tracking)")
        .unwrap();
    assert!(until < whole, "{stdout}");
    let mut at = 0;
    for word in stdout.split_inclusive(char::is_whitespace) {
        let token = word.trim().trim_end_matches([',', ';', ')']);
        if let Ok(x) = token.parse::<f64>() {
            assert!(token.len() <= 14, "a long number {token:?} in\n{stdout}");
            if x.abs() >= 1e6 {
                assert!(
                    at > whole,
                    "{token} before the whole run's label:\n{stdout}"
                );
            }
        }
        at += word.len();
    }
    // Up to the violation the numbers are a tracking run's.
    for j in u["joints"].as_array().unwrap() {
        assert!(
            j["rmse"].as_f64().unwrap() < 1.0 && j["max_abs_command"].as_f64().unwrap() < 100.0
        );
    }
}

#[test]
fn check_prints_the_resolved_scenario() {
    let tmp = tempfile::tempdir().unwrap();
    let o = ppc(
        &["check", &paper("delay3"), "--set", "sim.t_end=5"],
        tmp.path(),
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    let s = text(&o.stdout);
    assert!(
        s.contains("valid") && s.contains("t_end = 5.0") && s.contains("control_period = 0.0001"),
        "{s}"
    );
}

#[test]
fn plot_redraws_from_the_files() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("r");
    let o = ppc(
        &[
            "run",
            &paper("delay1"),
            "--set",
            "sim.t_end=1",
            "--no-plots",
            "--out",
            out.to_str().unwrap(),
        ],
        tmp.path(),
    );
    assert!(o.status.success());
    assert!(!out.join("tracking.png").exists());
    let o = ppc(&["plot", out.to_str().unwrap()], tmp.path());
    assert!(o.status.success(), "{}", text(&o.stderr));
    for stem in PLOTS {
        assert!(out.join(format!("{stem}.svg")).exists(), "{stem}");
    }
    let o = ppc(&["plot", tmp.path().to_str().unwrap()], tmp.path());
    assert_eq!(o.status.code(), Some(2));
}

/// Runs `ppc run` on `scenario` text (or the paper's Delay 1 with `sets`) and expects exit
/// code 2, every `needles` in stderr, and no output directory.
fn bad(file_text: Option<&str>, sets: &[&str], needles: &[&str]) {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = match file_text {
        Some(t) => {
            let p = tmp.path().join("bad.toml");
            std::fs::write(&p, t).unwrap();
            p.display().to_string()
        }
        None => paper("delay1"),
    };
    let out = tmp.path().join("out");
    let mut args = vec!["run", scenario.as_str(), "--out", out.to_str().unwrap()];
    for s in sets {
        args.push("--set");
        args.push(s);
    }
    let o = ppc(&args, tmp.path());
    let err = text(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(2),
        "args {sets:?}: expected exit 2; stderr: {err}"
    );
    for n in needles {
        assert!(err.contains(n), "args {sets:?}: stderr lacks {n:?}:\n{err}");
    }
    assert!(!out.exists(), "{sets:?}: bad input must write nothing");
    assert!(!tmp.path().join("runs").exists());
}

#[test]
fn unknown_key_is_named_with_the_closest_valid_one() {
    bad(
        Some("[controller]\nk_postion = [2.0, 0.25]\n"),
        &[],
        &[
            "controller.k_postion",
            "did you mean `k_position`",
            "line 2",
            "bad.toml",
        ],
    );
    bad(
        None,
        &["sim.t_edn=5"],
        &["sim.t_edn", "did you mean `t_end`", "--set"],
    );
    bad(
        None,
        &["delay.state.kind=sin"],
        &["delay.state.kind", "did you mean `sine`"],
    );
}

#[test]
fn wrong_type_and_syntax_errors() {
    bad(
        Some("[sim]\ndt = \"small\"\n"),
        &[],
        &["sim.dt", "invalid type"],
    );
    bad(
        Some("[sim]\nt_end = 10\ndt = = 1e-4\n"),
        &[],
        &["bad.toml:3:6", "syntax"],
    );
    bad(None, &["sim.t_end"], &["--set sim.t_end", "KEY=VALUE"]);
}

#[test]
fn numbers_out_of_range() {
    bad(None, &["robot.mass=[-0.8, 0.5]"], &["robot.mass[1]", "> 0"]);
    bad(None, &["sim.dt=nan"], &["sim.dt", "finite"]);
    bad(None, &["sim.dt=0"], &["sim.dt", "> 0"]);
    bad(None, &["sim.t_end=-1"], &["sim.t_end", "> 0"]);
    bad(
        None,
        &["sim.t_end=1.00005", "sim.dt=1e-4"],
        &["sim.t_end", "whole number of steps"],
    );
    bad(
        None,
        &["sim.control_period=0.00015"],
        &["sim.control_period", "whole multiple"],
    );
    bad(None, &["sim.record_every=0"], &["sim.record_every", ">= 1"]);
    bad(
        None,
        &["delay.state.offset=-0.001"],
        &["delay.state.offset", ">= 0"],
    );
}

#[test]
fn delays_that_break_the_assumptions() {
    let sine = [
        "delay.input.kind=sine",
        "delay.input.offset=0.005",
        "delay.input.frequency_hz=1",
    ];
    let mut fast = sine.to_vec();
    fast.push("delay.input.amplitude=0.2");
    fast.push("delay.input.bound=1");
    bad(
        None,
        &fast,
        &["delay.input.amplitude", ">= 1", "run backwards"],
    );
    let mut negative = sine.to_vec();
    negative.push("delay.input.amplitude=0.008");
    bad(None, &negative, &["delay.input.offset", "negative"]);
    bad(
        None,
        &["delay.input.offset=0.02"],
        &["delay.input.bound", "exceeded", "0.02"],
    );
    bad(
        None,
        &["delay.input.bound=-0.01"],
        &["delay.input.bound", ">= 0"],
    );
    bad(
        None,
        &["delay.state.amplitude=0.001"],
        &["delay.state.amplitude", "only used with kind = \"sine\""],
    );
    bad(
        Some("[delay.input]\nkind = \"constant\"\noffset = 0.008\n"),
        &[],
        &["delay.input.bound", "missing"],
    );
}

#[test]
fn funnels_and_gains() {
    bad(
        None,
        &["controller.position_funnel.end=0"],
        &["controller.position_funnel.end", "> 0"],
    );
    bad(
        None,
        &["controller.velocity_funnel.rate=-2"],
        &["controller.velocity_funnel.rate", "> 0"],
    );
    bad(
        None,
        &["controller.position_funnel.start=0.01"],
        &["controller.position_funnel.start", ">= end"],
    );
    bad(
        None,
        &["controller.k_velocity=[0, 10]"],
        &["controller.k_velocity[1]", "> 0"],
    );
    bad(None, &["observer.alpha3=-1"], &["observer.alpha3", "> 0"]);
}

#[test]
fn initial_error_outside_the_funnel_names_joint_values_and_fix() {
    bad(
        None,
        &["initial.q=[0.0, 2.5]"],
        &[
            "initial.q[2]",
            "condition 9",
            "lambda_21",
            "2.047",
            "fix:",
            "position_funnel.start",
        ],
    );
    bad(
        None,
        &["initial.qd=[9.0, 0.0]"],
        &["initial.qd[1]", "velocity funnel", "lambda_12", "fix:"],
    );
}

#[test]
fn vector_lengths_must_match_the_joints() {
    bad(
        None,
        &["controller.k_position=[2, 0.25, 1]"],
        &["controller.k_position", "3 entries", "2 joints"],
    );
    bad(
        None,
        &["reference.phase=[0.0]"],
        &["reference.phase", "1 entries"],
    );
    bad(
        None,
        &["controller.position_funnel.start=[2, 2, 2]"],
        &["controller.position_funnel.start", "3 entries"],
    );
}

#[test]
fn absurd_sizes_are_refused_with_a_hint() {
    bad(None, &["sim.t_end=1e6"], &["sim.t_end", "limit", "fix:"]);
    bad(
        None,
        &["sim.record_every=1", "sim.t_end=1000"],
        &["sim.record_every", "GiB", "raise sim.record_every"],
    );
    bad(
        None,
        &[
            "sim.dt=1e-6",
            "sim.t_end=1",
            "delay.state.offset=200",
            "delay.input.offset=0.0",
            "delay.input.bound=0",
        ],
        &["MiB", "fix:"],
    );
}

#[test]
fn missing_scenario_file_is_invalid_input() {
    let tmp = tempfile::tempdir().unwrap();
    let o = ppc(&["run", "nope.toml"], tmp.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("nope.toml"));
}

#[test]
fn reproduce_runs_from_any_directory_with_the_built_in_files() {
    // An installed `ppc` run where there is no scenarios/paper/: the paper's files built into
    // the binary are used, and the report says so.
    let tmp = tempfile::tempdir().unwrap();
    let o = ppc(&["reproduce", "--quick", "--out", "rep"], tmp.path());
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("built into ppc"),
        "{}",
        text(&o.stderr)
    );
    let md = std::fs::read_to_string(tmp.path().join("rep/report.md")).unwrap();
    assert!(
        md.contains("as built into ppc"),
        "the report names its source"
    );
    assert!(tmp.path().join("rep/table2.csv").is_file());
    // Nothing but the output directory was written here.
    let entries: Vec<String> = std::fs::read_dir(tmp.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(entries, vec!["rep".to_string()]);
}
