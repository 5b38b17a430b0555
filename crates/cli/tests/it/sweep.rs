//! `ppc sweep` end to end: a sweep runs and writes results.csv and sweep.toml, whatever the
//! runs' statuses; the thread count does not change a byte; bad input exits with code 2 and
//! writes nothing; Ctrl-C leaves a valid partial results.csv and exits with 130.

use crate::common;
use common::{ppc, repo, text};

use std::path::Path;
use std::process::Command;

/// Writes a sweep file over the Delay-1 scenario into `dir`; `body` follows `base = ...`.
fn sweep_file(dir: &Path, name: &str, body: &str) -> String {
    let base = repo().join("scenarios/paper/delay1.toml");
    let path = dir.join(name);
    std::fs::write(&path, format!("base = \"{}\"\n{body}", base.display())).unwrap();
    path.display().to_string()
}

const SHORT: &str = r#"
name = "short"
seeds = 2
set = ["sim.t_end=0.5", "noise.position_std=1e-3", "noise.velocity_std=1e-3"]
[[axis]]
key = "controller.k_position"
values = [[2.0, 0.25], [2.5, 0.25]]
[[axis]]
key = "sim.control_period"
range = { start = 0.0001, stop = 0.0002, step = 0.0001 }
"#;

#[test]
fn a_sweep_writes_results_and_the_thread_count_changes_no_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let file = sweep_file(tmp.path(), "short.toml", SHORT);
    let mut csvs = Vec::new();
    for jobs in ["1", "2"] {
        let out = tmp.path().join(format!("out{jobs}"));
        let o = ppc(
            &[
                "sweep",
                &file,
                "--out",
                out.to_str().unwrap(),
                "--jobs",
                jobs,
            ],
            tmp.path(),
        );
        assert!(o.status.success(), "{}", text(&o.stderr));
        let stdout = text(&o.stdout);
        assert!(
            stdout.contains("8 of 8 finished: 8 completed, 0 funnel_violated, 0 diverged, 0 error"),
            "{stdout}"
        );
        assert!(stdout.contains("results.csv"), "{stdout}");
        assert!(out.join("sweep.toml").is_file());
        csvs.push(std::fs::read(out.join("results.csv")).unwrap());
    }
    assert_eq!(
        csvs[0], csvs[1],
        "results.csv differs between --jobs 1 and 2"
    );
    let csv = text(&csvs[0]);
    assert_eq!(csv.lines().count(), 9);
    assert!(
        csv.starts_with("run,controller.k_position,sim.control_period,seed,status,violation_t,"),
        "{csv}"
    );
    assert!(
        csv.lines()
            .nth(3)
            .unwrap()
            .starts_with("2,\"[2.0, 0.25]\",0.0002,")
    );
}

#[test]
fn the_default_output_directory_is_named_after_the_sweep() {
    let tmp = tempfile::tempdir().unwrap();
    let file = sweep_file(
        tmp.path(),
        "tiny.toml",
        "set = [\"sim.t_end=0.1\"]\n[[axis]]\nkey = \"sim.record_every\"\nvalues = [1, 5]\n",
    );
    let o = ppc(&["sweep", &file, "--save-runs"], tmp.path());
    assert!(o.status.success(), "{}", text(&o.stderr));
    let out = tmp.path().join("runs/sweep-tiny");
    assert!(out.join("results.csv").is_file());
    for i in ["0000", "0001"] {
        assert!(out.join("runs").join(i).join("metrics.json").is_file());
    }
    // Rerunning into a directory that holds a previous sweep's outputs is fine.
    let o = ppc(&["sweep", &file], tmp.path());
    assert!(o.status.success(), "{}", text(&o.stderr));
}

#[test]
fn a_run_that_leaves_the_funnel_is_a_row_and_the_sweep_succeeds() {
    let tmp = tempfile::tempdir().unwrap();
    let file = sweep_file(
        tmp.path(),
        "k.toml",
        "set = [\"sim.t_end=1.5\"]\n[[axis]]\nkey = \"controller.k_position\"\nvalues = [[2.0, 0.25], [20.0, 2.5]]\n",
    );
    let out = tmp.path().join("out");
    let o = ppc(
        &["sweep", &file, "--out", out.to_str().unwrap()],
        tmp.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(text(&o.stdout).contains("1 completed, 1 funnel_violated"));
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let row = csv.lines().nth(2).unwrap();
    assert!(
        row.starts_with("1,\"[20.0, 2.5]\",0,funnel_violated,0.9"),
        "{row}"
    );
}

/// Runs a bad sweep, expects exit code 2, a message containing every needle, and no output.
fn refused(body: &str, needles: &[&str], extra: &[&str]) {
    let tmp = tempfile::tempdir().unwrap();
    let file = sweep_file(tmp.path(), "bad.toml", body);
    let out = tmp.path().join("out");
    let mut args = vec!["sweep", file.as_str(), "--out", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = ppc(&args, tmp.path());
    let stderr = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{body}: {stderr}");
    for n in needles {
        assert!(stderr.contains(n), "{body}: `{n}` not in: {stderr}");
    }
    assert!(!out.exists(), "{body}: something was written");
    assert!(!tmp.path().join("runs").exists());
}

#[test]
fn bad_sweeps_exit_2_and_write_nothing() {
    refused(
        "[[axis]]\nkey = \"controller.k_postion\"\nvalues = [[2.0, 0.25]]\n",
        &[
            "bad.toml",
            "axis 1",
            "controller.k_postion",
            "did you mean `k_position`",
        ],
        &[],
    );
    refused(
        "[[axis]]\nkey = \"sim.dt\"\nvalues = []\n",
        &["axis 1", "empty"],
        &[],
    );
    refused(
        "[[axis]]\nkey = \"sim.dt\"\nvalues = [\"fast\"]\n",
        &["axis 1", "sim.dt", "\"fast\"", "invalid type"],
        &[],
    );
    refused(
        "mode = \"zip\"\n[[axis]]\nkey = \"sim.dt\"\nvalues = [1e-4, 2e-4]\n[[axis]]\nkey = \"sim.t_end\"\nvalues = [1.0]\n",
        &["axis 2", "same number of values"],
        &[],
    );
    refused(
        "seeds = 3\n[[axis]]\nkey = \"sim.t_end\"\nrange = { start = 1, stop = 4000, step = 1 }\n",
        &["12000 runs", "limit of 10000", "--force"],
        &[],
    );
    refused(
        "set = [\"sim.t_end=0.5\"]\n[[axis]]\nkey = \"sim.control_period\"\nvalues = [0.001, 0.00015]\n",
        &[
            "1 of 2 runs are invalid",
            "nothing was run",
            "run 1 (sim.control_period = 0.00015)",
            "whole multiple",
        ],
        &[],
    );
    refused("[[axes]]\n", &["bad.toml:2:", "did you mean `axis`"], &[]);
}

#[test]
fn a_foreign_output_directory_needs_force() {
    let tmp = tempfile::tempdir().unwrap();
    let file = sweep_file(tmp.path(), "s.toml", "set = [\"sim.t_end=0.1\"]\n");
    let out = tmp.path().join("mine");
    std::fs::create_dir(&out).unwrap();
    std::fs::write(out.join("notes.txt"), "keep me").unwrap();
    let o = ppc(
        &["sweep", &file, "--out", out.to_str().unwrap()],
        tmp.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    let stderr = text(&o.stderr);
    assert!(
        stderr.contains("notes.txt") && stderr.contains("--force"),
        "{stderr}"
    );
    assert!(!out.join("results.csv").exists());
    let o = ppc(
        &["sweep", &file, "--out", out.to_str().unwrap(), "--force"],
        tmp.path(),
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    assert!(out.join("results.csv").is_file());
    // Forced, the user's directory is moved aside whole, never deleted or mixed.
    assert!(
        !out.join("notes.txt").exists(),
        "no mixing of old and new files"
    );
    let aside = tmp.path().join("mine.replaced-1");
    assert_eq!(
        std::fs::read_to_string(aside.join("notes.txt")).unwrap(),
        "keep me"
    );
    assert!(
        text(&o.stderr).contains("mine.replaced-1"),
        "{}",
        text(&o.stderr)
    );
}

#[cfg(unix)]
#[test]
fn ctrl_c_writes_partial_results_and_exits_130() {
    use std::time::{Duration, Instant};
    let tmp = tempfile::tempdir().unwrap();
    // Four 100 s runs: seconds of work each, far more than the test waits.
    let file = sweep_file(
        tmp.path(),
        "long.toml",
        "set = [\"sim.t_end=100\", \"sim.record_every=1000\"]\n[[axis]]\nkey = \"controller.k_velocity\"\nvalues = [[25.0, 10.0], [26.0, 10.0], [27.0, 10.0], [28.0, 10.0]]\n",
    );
    let out = tmp.path().join("out");
    let child = Command::new(env!("CARGO_BIN_EXE_ppc"))
        .args([
            "sweep",
            &file,
            "--out",
            out.to_str().unwrap(),
            "--jobs",
            "2",
        ])
        .current_dir(tmp.path())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // The staging directory appears after the Ctrl-C handler is installed, just before the
    // runs; the output directory itself only when the sweep is published.
    let started = Instant::now();
    let staging = || {
        std::fs::read_dir(tmp.path()).unwrap().flatten().any(|e| {
            e.file_name()
                .to_string_lossy()
                .starts_with(".out.ppc-staging-")
        })
    };
    while !staging() {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "the sweep did not start"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(!out.exists(), "nothing is published before the sweep ends");
    std::thread::sleep(Duration::from_millis(100));
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    let stderr = text(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted: "), "{stderr}");
    assert!(
        stderr.contains("of 4 runs finished; partial results in"),
        "{stderr}"
    );
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    assert!(
        csv.starts_with("run,controller.k_velocity,seed,status,"),
        "{csv}"
    );
    assert!(csv.lines().count() < 5, "{csv}");
    // The published output says it is partial.
    let marker = ppc_outdir::read_marker(&out).unwrap();
    assert!(!marker.complete && marker.kind == "sweep", "{marker:?}");
    assert!(!staging(), "no staging directory is left behind");
}
