//! A run directory is always one whole run: the output-directory policy of every command,
//! and kills of `ppc run` at every step of writing and publishing, after each of which the
//! directory is either the old run or the new one, entire.

use crate::common;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use common::{paper, ppc, snapshot, text};

/// Entries of `dir` whose names say they are ours but temporary.
fn leftovers(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".ppc-") || n.ends_with(".tmp"))
        .collect()
}

fn run(args: &[&str], cwd: &Path) -> std::process::Output {
    let o = ppc(args, cwd);
    assert!(o.status.success(), "{args:?}: {}", text(&o.stderr));
    o
}

#[test]
fn every_command_refuses_a_foreign_directory_the_same_way() {
    let tmp = tempfile::tempdir().unwrap();
    let mine = tmp.path().join("mine");
    std::fs::create_dir(&mine).unwrap();
    std::fs::write(mine.join("thesis.tex"), "my own work").unwrap();
    let sweep = tmp.path().join("w.toml");
    std::fs::write(
        &sweep,
        format!(
            "base = \"{}\"\nset = [\"sim.t_end=0.1\"]\n",
            paper("delay1")
        ),
    )
    .unwrap();
    let before = snapshot(&mine);
    for args in [
        vec!["run", "--out", "mine", "--set", "sim.t_end=0.1"],
        vec!["sweep", sweep.to_str().unwrap(), "--out", "mine"],
        vec!["reproduce", "--quick", "--out", "mine"],
    ] {
        let o = ppc(&args, tmp.path());
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("mine: holds files that are not a ppc output (`thesis.tex`)")
                && err.contains("pass --force"),
            "{args:?}: {err}"
        );
        assert_eq!(snapshot(&mine), before, "{args:?} touched the directory");
    }
    // A file, the current directory, its parent, the root: refused, even forced.
    std::fs::write(tmp.path().join("afile"), "x").unwrap();
    for (out, needle) in [
        ("afile", "not a directory"),
        (".", "current directory"),
        ("..", ""),
        ("/", ""),
    ] {
        let o = ppc(&["run", "--out", out, "--force", "--no-plots"], tmp.path());
        assert_eq!(o.status.code(), Some(2), "--out {out}: {}", text(&o.stderr));
        assert!(text(&o.stderr).contains(needle), "{}", text(&o.stderr));
    }
    assert_eq!(
        std::fs::read_to_string(tmp.path().join("afile")).unwrap(),
        "x"
    );
    // An output of another command is not replaced without --force either.
    run(
        &["sweep", sweep.to_str().unwrap(), "--out", "s"],
        tmp.path(),
    );
    let o = ppc(&["run", "--out", "s", "--no-plots"], tmp.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("holds an output of `ppc sweep`"),
        "{}",
        text(&o.stderr)
    );
}

#[test]
fn a_rerun_replaces_the_whole_run_and_force_keeps_the_users_snapshot() {
    let tmp = tempfile::tempdir().unwrap();
    run(&["run", "--out", "r", "--set", "sim.t_end=0.2"], tmp.path());
    assert!(tmp.path().join("r/tracking.png").is_file());
    // --no-plots into an old run: its plots do not survive beside the new trajectory.
    run(
        &["run", "--out", "r", "--set", "sim.t_end=0.3", "--no-plots"],
        tmp.path(),
    );
    let now: Vec<String> = snapshot(&tmp.path().join("r")).into_keys().collect();
    assert_eq!(
        now,
        [
            ".ppc-output",
            "metrics.json",
            "scenario.toml",
            "trajectory.csv"
        ],
        "stale plots must go"
    );
    assert!(
        leftovers(tmp.path()).is_empty(),
        "{:?}",
        leftovers(tmp.path())
    );
    // `ppc plot` republishes the run whole with its plots: it stays a run of ours, which the
    // next run replaces without --force; a user's file added into it makes it theirs.
    run(&["plot", "r"], tmp.path());
    assert!(tmp.path().join("r/tracking.svg").is_file());
    let marker = ppc_outdir::read_marker(&tmp.path().join("r")).unwrap();
    assert!(
        marker
            .entries
            .unwrap()
            .contains(&"tracking.svg".to_string())
    );
    run(
        &["run", "--out", "r", "--set", "sim.t_end=0.2", "--no-plots"],
        tmp.path(),
    );
    std::fs::write(tmp.path().join("r/notes.md"), "mine").unwrap();
    let o = ppc(&["run", "--out", "r", "--no-plots"], tmp.path());
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("notes.md"), "{}", text(&o.stderr));
    std::fs::remove_file(tmp.path().join("r/notes.md")).unwrap();
    assert!(
        leftovers(tmp.path()).is_empty(),
        "{:?}",
        leftovers(tmp.path())
    );
    // A user's directory replaced with --force is moved aside whole.
    std::fs::create_dir(tmp.path().join("u")).unwrap();
    std::fs::write(tmp.path().join("u/data.csv"), "1,2,3").unwrap();
    let o = run(
        &[
            "run",
            "--out",
            "u",
            "--no-plots",
            "--force",
            "--set",
            "sim.t_end=0.1",
        ],
        tmp.path(),
    );
    assert!(
        text(&o.stderr).contains("u.replaced-1"),
        "{}",
        text(&o.stderr)
    );
    assert_eq!(
        std::fs::read_to_string(tmp.path().join("u.replaced-1/data.csv")).unwrap(),
        "1,2,3"
    );
    assert!(!tmp.path().join("u/data.csv").exists());
    // A smaller sweep with --save-runs over a bigger one: no stale runs/NNNN survive.
    let sweep = |n: usize| {
        let values: Vec<String> = (0..n).map(|i| format!("[{}, 10.0]", 25 + i)).collect();
        let p = tmp.path().join(format!("w{n}.toml"));
        std::fs::write(
            &p,
            format!(
                "base = \"{}\"\nset = [\"sim.t_end=0.05\"]\n[[axis]]\nkey = \"controller.k_velocity\"\nvalues = [{}]\n",
                paper("delay1"),
                values.join(", ")
            ),
        )
        .unwrap();
        p
    };
    let (big, small) = (sweep(4), sweep(2));
    run(
        &["sweep", big.to_str().unwrap(), "--out", "sw", "--save-runs"],
        tmp.path(),
    );
    assert!(tmp.path().join("sw/runs/0003").is_dir());
    run(
        &[
            "sweep",
            small.to_str().unwrap(),
            "--out",
            "sw",
            "--save-runs",
        ],
        tmp.path(),
    );
    let runs: Vec<String> = std::fs::read_dir(tmp.path().join("sw/runs"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    let mut runs = runs;
    runs.sort();
    assert_eq!(runs, ["0000", "0001"]);
}

/// Starts `ppc run` writing into `out` with `env` set, returning the child.
fn spawn_run(cwd: &Path, out: &str, t_end: &str, env: &[(&str, &str)]) -> std::process::Child {
    let mut c = Command::new(env!("CARGO_BIN_EXE_ppc"));
    c.args(["run", "--out", out, "--set", &format!("sim.t_end={t_end}")])
        .current_dir(cwd)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped());
    for (k, v) in env {
        c.env(k, v);
    }
    c.spawn().unwrap()
}

/// The reference content of a run of `t_end` seconds, made in a directory of its own.
fn reference(t_end: &str) -> (tempfile::TempDir, BTreeMap<String, Vec<u8>>) {
    let dir = tempfile::tempdir().unwrap();
    let o = spawn_run(dir.path(), "r", t_end, &[])
        .wait_with_output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o.stderr));
    let f = snapshot(&dir.path().join("r"));
    (dir, f)
}

/// After a kill: `out` is entirely `old` or entirely `new` (or, between the two renames of
/// the fallback, absent until the next run recovers it); the next run succeeds and leaves no
/// temporary sibling.
fn check_after_kill(
    cwd: &Path,
    what: &str,
    old: &BTreeMap<String, Vec<u8>>,
    new: &BTreeMap<String, Vec<u8>>,
) {
    let out = cwd.join("r");
    if out.exists() {
        let got = snapshot(&out);
        assert!(
            &got == old || &got == new,
            "{what}: a mixed directory: {:?}",
            got.keys().collect::<Vec<_>>()
        );
    }
    let o = spawn_run(cwd, "r", "0.3", &[]).wait_with_output().unwrap();
    assert!(
        o.status.success(),
        "{what}: the next run failed: {}",
        text(&o.stderr)
    );
    assert_eq!(&snapshot(&out), new, "{what}: the next run is whole");
    assert!(
        leftovers(cwd).is_empty(),
        "{what}: left {:?}",
        leftovers(cwd)
    );
}

#[test]
fn a_killed_run_leaves_the_old_run_or_the_new_one_entire() {
    let (_a, old) = reference("0.2");
    let (_b, new) = reference("0.3");
    assert_ne!(old, new);
    let tmp = tempfile::tempdir().unwrap();
    // At every failpoint of writing and publishing.
    let mut points: Vec<&str> = vec!["run.mid_trajectory", "run.before_plots"];
    points.extend(ppc_outdir::FAILPOINTS);
    for point in points {
        std::fs::remove_dir_all(tmp.path().join("r")).ok();
        let o = spawn_run(tmp.path(), "r", "0.2", &[])
            .wait_with_output()
            .unwrap();
        assert!(o.status.success());
        assert_eq!(snapshot(&tmp.path().join("r")), old);
        let o = spawn_run(
            tmp.path(),
            "r",
            "0.3",
            &[(ppc_outdir::FAILPOINT_ENV, point)],
        )
        .wait_with_output()
        .unwrap();
        // A failpoint that this path never reaches lets the run finish: also a valid outcome.
        check_after_kill(tmp.path(), point, &old, &new);
        let _ = o;
    }
    // SIGKILL at moments spread over the run (bounded in count and time).
    let started = Instant::now();
    for i in 0..12u64 {
        if i >= 4 && started.elapsed() > Duration::from_secs(40) {
            break;
        }
        std::fs::remove_dir_all(tmp.path().join("r")).ok();
        let o = spawn_run(tmp.path(), "r", "0.2", &[])
            .wait_with_output()
            .unwrap();
        assert!(o.status.success());
        let mut child = spawn_run(tmp.path(), "r", "0.3", &[]);
        std::thread::sleep(Duration::from_millis(15 * i));
        let _ = child.kill();
        let _ = child.wait();
        check_after_kill(
            tmp.path(),
            &format!("SIGKILL after {} ms", 15 * i),
            &old,
            &new,
        );
    }
    let _: PathBuf = tmp.path().to_path_buf();
}
