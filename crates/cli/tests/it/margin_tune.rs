//! `ppc margin`, `ppc tune` and `ppc run --refine` end to end: their outputs (through the
//! output-directory policy, with the marker of their kind), the same answer whatever
//! `--jobs`, and bad input (exit 2, a clear message, nothing written).

use crate::common;
use std::path::Path;

use common::{paper, ppc, snapshot, text};
use ppc_outdir::{Kind, require_output};

fn ok(args: &[&str], cwd: &Path) -> String {
    let o = ppc(args, cwd);
    assert!(o.status.success(), "{args:?}: {}", text(&o.stderr));
    text(&o.stdout)
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn margin_writes_its_output_and_does_not_depend_on_jobs() {
    let tmp = tempfile::tempdir().unwrap();
    let d1 = paper("delay1");
    let args = |out: &'static str, jobs: &'static str| {
        vec![
            "margin",
            d1.as_str(),
            "--over",
            "delay.state.offset",
            "--set",
            "sim.t_end=1",
            "--tol",
            "2%",
            "--jobs",
            jobs,
            "--out",
            out,
        ]
    };
    let stdout = ok(&args("m1", "1"), tmp.path());
    ok(&args("m2", "2"), tmp.path());
    assert!(
        stdout.contains("margin  delay.state.offset: margin"),
        "{stdout}"
    );
    for f in ["margin.json", "margin-search.png", "margin-search.svg"] {
        assert_eq!(
            std::fs::read(tmp.path().join("m1").join(f)).unwrap(),
            std::fs::read(tmp.path().join("m2").join(f)).unwrap(),
            "{f} differs between --jobs 1 and 2"
        );
    }
    let marker = require_output(&tmp.path().join("m1"), Kind::Margin).unwrap();
    assert!(marker.complete);
    let m = json(&tmp.path().join("m1/margin.json"));
    let margin = m["margin"].as_f64().unwrap();
    let first = m["first_failing"].as_f64().unwrap();
    assert!(margin < first && first - margin <= 0.02 * margin * (1.0 + 1e-9));
    assert_eq!(m["keys"][0]["key"], "delay.state.offset");
    assert_eq!(m["lo"].as_f64(), Some(0.008));
    let points = m["points"].as_array().unwrap();
    assert_eq!(points.len() as u64, m["runs"].as_u64().unwrap());
    for p in points {
        let s = p["detail"]["status"].as_str().unwrap();
        assert!(["inside", "left_funnel", "diverged", "invalid", "error"].contains(&s));
    }
    assert!(m["violation"]["t"].as_f64().is_some() && m["violation"]["joint"].as_u64().is_some());
    // A rerun replaces it whole; a foreign directory is refused without --force.
    ok(&args("m1", "0"), tmp.path());
    std::fs::create_dir(tmp.path().join("mine")).unwrap();
    std::fs::write(tmp.path().join("mine/notes.txt"), "mine").unwrap();
    let before = snapshot(&tmp.path().join("mine"));
    let o = ppc(&args("mine", "0"), tmp.path());
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(
        text(&o.stderr).contains("pass --force"),
        "{}",
        text(&o.stderr)
    );
    assert_eq!(snapshot(&tmp.path().join("mine")), before);
}

#[test]
fn bad_margin_input_exits_2_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let d1 = paper("delay1");
    for (extra, needle) in [
        (vec!["--over", "delay.state.ofset"], "did you mean `offset`"),
        (
            vec!["--over", "controller.k_position"],
            "is a list of 2 values",
        ),
        (vec!["--over", "controller.position_funnel"], "is a table"),
        (
            vec![
                "--over",
                "delay.state.offset",
                "--lo",
                "0.02",
                "--hi",
                "0.01",
            ],
            "above --hi",
        ),
        (
            vec!["--over", "delay.state.offset", "--tol", "fast"],
            "--tol fast",
        ),
        (vec!["--over", "a[0]"], "joint number from 1"),
        (
            vec!["--over", "delay.input.offset", "--lo", "0.02"],
            "at lo = 0.02",
        ),
        (
            vec!["--over", "delay.state.offset", "--set", "sim.dtt=1"],
            "unknown key",
        ),
    ] {
        let mut args = vec!["margin", d1.as_str(), "--out", "out"];
        args.extend(extra.iter().copied());
        let o = ppc(&args, tmp.path());
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!tmp.path().join("out").exists(), "{args:?} wrote");
    }
}

#[test]
fn tune_writes_a_scenario_that_runs() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(
        tmp.path().join("cases.toml"),
        "horizon = 0.5\n[[case]]\nname = \"d1\"\n[[holdout]]\nname = \"state 10 ms\"\nset = [\"delay.state.offset=0.01\"]\n",
    )
    .unwrap();
    let d1 = paper("delay1");
    let args = |out: &'static str, jobs: &'static str| {
        vec![
            "tune",
            d1.as_str(),
            "--cases",
            "cases.toml",
            "--budget",
            "8",
            "--seed",
            "3",
            "--set",
            "sim.t_end=1",
            "--jobs",
            jobs,
            "--out",
            out,
        ]
    };
    let stdout = ok(&args("t1", "1"), tmp.path());
    ok(&args("t2", "2"), tmp.path());
    assert!(stdout.contains("verdict"), "{stdout}");
    for f in ["tune.json", "tuned.toml", "convergence.png"] {
        assert_eq!(
            std::fs::read(tmp.path().join("t1").join(f)).unwrap(),
            std::fs::read(tmp.path().join("t2").join(f)).unwrap(),
            "{f} differs between --jobs 1 and 2"
        );
    }
    require_output(&tmp.path().join("t1"), Kind::Tune).unwrap();
    let t = json(&tmp.path().join("t1/tune.json"));
    assert!(t["evaluations"].as_array().unwrap().len() <= 8);
    assert!(t["best"]["cost"].as_f64().unwrap() <= t["start"]["cost"].as_f64().unwrap());
    assert_eq!(t["comparison"].as_array().unwrap().len(), 2);
    assert_eq!(t["comparison"][1]["held_out"], true);
    // The tuned scenario runs.
    let run = ok(
        &["run", "t1/tuned.toml", "--out", "r", "--no-plots"],
        tmp.path(),
    );
    assert!(run.contains("paper-delay1-tuned"), "{run}");
}

#[test]
fn bad_tune_input_exits_2_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(
        tmp.path().join("bad.toml"),
        "[[case]]\nname = \"heavy\"\nset = [\"robot.mass_scale = { link9 = 2.0 }\"]\n",
    )
    .unwrap();
    std::fs::write(tmp.path().join("typo.toml"), "[[case]]\nnam = \"x\"\n").unwrap();
    let d1 = paper("delay1");
    for (extra, needle) in [
        (vec!["--cases", "bad.toml"], "case `heavy`"),
        (vec!["--cases", "typo.toml"], "typo.toml:2:"),
        (vec!["--cases", "missing.toml"], "missing.toml"),
        (vec!["--budget", "3"], "at least 6"),
        (vec!["--horizon", "20"], "longer than the scenario's t_end"),
        (vec!["--set", "controller.kind=pd_gravity"], "PPC laws"),
    ] {
        let mut args = vec!["tune", d1.as_str(), "--out", "out"];
        args.extend(extra.iter().copied());
        let o = ppc(&args, tmp.path());
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!tmp.path().join("out").exists(), "{args:?} wrote");
    }
}

#[test]
fn run_refine_adds_refine_json_to_the_run() {
    let tmp = tempfile::tempdir().unwrap();
    let d1 = paper("delay1");
    let stdout = ok(
        &[
            "run",
            d1.as_str(),
            "--set",
            "sim.t_end=0.5",
            "--refine",
            "2",
            "--no-plots",
            "--out",
            "r",
        ],
        tmp.path(),
    );
    assert!(
        stdout.contains("verdict stable under refinement"),
        "{stdout}"
    );
    let dir = tmp.path().join("r");
    let marker = require_output(&dir, Kind::Run).unwrap();
    let entries = marker.entries.unwrap_or_default();
    assert!(entries.iter().any(|e| e == "refine.json"), "{entries:?}");
    let r = json(&dir.join("refine.json"));
    let levels = r["levels"].as_array().unwrap();
    assert_eq!(levels.len(), 3);
    assert_eq!(levels[2]["dt"].as_f64(), Some(2.5e-5));
    assert_eq!(levels[2]["steps"].as_u64(), Some(20000));
    assert_eq!(r["stable"], true);
    // The base level is the run itself.
    let m = json(&dir.join("metrics.json"));
    assert_eq!(levels[0]["rmse"][0], m["joints"][0]["rmse"]);
    // Bad K: exit 2, nothing written.
    for k in ["0", "9"] {
        let o = ppc(
            &[
                "run",
                d1.as_str(),
                "--refine",
                k,
                "--out",
                "bad",
                "--no-plots",
            ],
            tmp.path(),
        );
        assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
        assert!(text(&o.stderr).contains("--refine"), "{}", text(&o.stderr));
        assert!(!tmp.path().join("bad").exists());
    }
}
