//! A full disk during the write: `ppc run`, `ppc sweep --save-runs` and `ppc reproduce
//! --quick` into a small tmpfs that another process fills once the command has started
//! writing (its staging directory exists). Each must exit with a clear error (the disk named
//! as full), leave the earlier output in its place untouched and whole, and leave nothing in
//! the staging area. The tmpfs is mounted in a private mount namespace (`unshare --mount`,
//! this test binary run again inside it), so nothing leaks to the host. Where a tmpfs cannot
//! be mounted (not root, no `unshare`) the test prints `SKIPPED: <reason>`; with
//! `PPC_REQUIRE_TMPFS=1` (CI) that is a failure.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::common::{paper, snapshot, text};

/// Set (to the work directory) in the copy of this test that runs inside the namespace.
const INNER: &str = "PPC_FULL_DISK_INNER";
/// The test's path in the `it` binary, to run it again inside the namespace.
const NAME: &str = "full_disk::a_full_disk_leaves_the_earlier_output_whole_and_no_staging";
/// The exit code of the inner test when the tmpfs cannot be mounted (a skip, not a failure).
const CANNOT_MOUNT: i32 = 77;

#[test]
fn a_full_disk_leaves_the_earlier_output_whole_and_no_staging() {
    if let Some(dir) = std::env::var_os(INNER) {
        inner(Path::new(&dir));
        return;
    }
    let required = std::env::var("PPC_REQUIRE_TMPFS").is_ok_and(|v| v == "1");
    let skip = |why: &str| {
        assert!(!required, "PPC_REQUIRE_TMPFS=1, but {why}");
        println!("SKIPPED: {why}");
    };
    if !rustix_is_root() {
        return skip("not root: mounting a tmpfs needs CAP_SYS_ADMIN");
    }
    if Command::new("unshare").arg("--version").output().is_err() {
        return skip("no `unshare` (util-linux) to make a private mount namespace");
    }
    let tmp = tempfile::tempdir().unwrap();
    let started = Instant::now();
    let o = Command::new("unshare")
        .args(["--mount", "--propagation", "private", "--"])
        .arg(std::env::current_exe().unwrap())
        .args([NAME, "--exact", "--nocapture", "--test-threads", "1"])
        .env(INNER, tmp.path())
        .output()
        .unwrap();
    let (out, err) = (text(&o.stdout), text(&o.stderr));
    println!("{out}");
    eprintln!("{err}");
    match o.status.code() {
        Some(0) => {
            assert!(
                out.contains("full disk: run, sweep and reproduce checked"),
                "the inner test did not run:\n{out}"
            );
            println!("full disk test: {:.1} s", started.elapsed().as_secs_f64());
        }
        Some(CANNOT_MOUNT) => skip(&format!(
            "a tmpfs cannot be mounted here: {}",
            out.lines()
                .rev()
                .find(|l| l.contains("mount"))
                .unwrap_or("?")
        )),
        _ if err.contains("unshare failed") || err.contains("unshare:") => {
            skip(&format!("no private mount namespace here ({})", err.trim()))
        }
        code => panic!("the inner test failed ({code:?})"),
    }
}

fn rustix_is_root() -> bool {
    // The effective uid, without a dependency: /proc/self/status's `Uid:` line.
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("Uid:"))
                .and_then(|l| l.split_whitespace().nth(2).map(|u| u == "0"))
        })
        .unwrap_or(false)
}

/// Inside the namespace: mounts the tmpfs and checks the three commands.
fn inner(work: &Path) {
    let disk = work.join("disk");
    std::fs::create_dir_all(&disk).unwrap();
    let m = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=48m,mode=0755", "tmpfs"])
        .arg(&disk)
        .output()
        .unwrap();
    if !m.status.success() {
        println!("cannot mount a tmpfs: {}", text(&m.stderr).trim());
        std::process::exit(CANNOT_MOUNT);
    }
    let delay1 = paper("delay1");
    // ppc run: the earlier run, then a longer one (with plots) that fills the disk.
    let run = |t_end: &str, plots: bool| {
        let mut a = vec![
            "run".to_string(),
            delay1.clone(),
            "--out".into(),
            "run".into(),
            "--set".into(),
            format!("sim.t_end={t_end}"),
        ];
        if !plots {
            a.push("--no-plots".into());
        }
        a
    };
    full_disk(&disk, "run", &run("0.2", false), &run("20", true));
    // ppc sweep --save-runs: every run's files into the staging directory as they finish.
    let sweep_file = work.join("w.toml");
    std::fs::write(
        &sweep_file,
        format!(
            "base = \"{delay1}\"\nname = \"full\"\nset = [\"sim.t_end=2\"]\n[[axis]]\nkey = \"controller.k_position\"\nvalues = [[2.0, 0.25], [2.2, 0.25], [2.4, 0.25], [2.6, 0.25], [2.8, 0.25], [3.0, 0.25]]\n"
        ),
    )
    .unwrap();
    let sweep = |save_runs: bool| {
        let mut a = vec![
            "sweep".to_string(),
            sweep_file.display().to_string(),
            "--out".into(),
            "sweep".into(),
            "--jobs".into(),
            "1".into(),
        ];
        if save_runs {
            a.push("--save-runs".into());
        }
        a
    };
    full_disk(&disk, "sweep", &sweep(false), &sweep(true));
    // ppc reproduce --quick (its staging directory appears after the simulations): over a
    // directory of the user's own with --force (moved aside only when published), so that one
    // reproduction, not two, is spent.
    let rep = vec![
        "reproduce".to_string(),
        "--quick".into(),
        "--force".into(),
        "--out".into(),
        "reproduce".into(),
    ];
    full_disk(&disk, "reproduce", &[], &rep);
    println!("full disk: run, sweep and reproduce checked");
}

/// `earlier` into `disk/name` (it must succeed; empty: a directory of the user's files
/// instead), then `filling` into the same target with a filler that fills the disk as soon as
/// the staging directory appears: a clear error, the earlier content untouched, no staging
/// left.
fn full_disk(disk: &Path, name: &str, earlier: &[String], filling: &[String]) {
    let t0 = Instant::now();
    let target = disk.join(name);
    if earlier.is_empty() {
        std::fs::create_dir(&target).unwrap();
        std::fs::write(target.join("notes.txt"), "the user's own file\n").unwrap();
    } else {
        let o = ppc(earlier, disk).wait_with_output().unwrap();
        assert!(o.status.success(), "{name}: {}", text(&o.stderr));
        assert!(target.join(".ppc-output").is_file());
    }
    let before = snapshot(&target);
    let mut child = ppc(filling, disk);
    let filled = fill_when_staging_appears(disk, name, &mut child);
    let o = child.wait_with_output().unwrap();
    let err = text(&o.stderr);
    std::fs::remove_file(disk.join("filler")).unwrap();
    println!(
        "{name}: exit {:?} in {:.1} s ({} MiB of filler); stderr:\n{err}",
        o.status.code(),
        t0.elapsed().as_secs_f64(),
        filled >> 20
    );
    assert!(filled > 0, "{name}: the filler wrote nothing");
    assert_eq!(o.status.code(), Some(1), "{name}: {err}");
    assert!(
        err.contains("No space left on device") && err.contains("is full"),
        "{name}: the message must say the disk is full:\n{err}"
    );
    assert!(err.len() < 4000, "{name}: {} bytes", err.len());
    for debug in ["{ ", "Custom", "IoError"] {
        assert!(!err.contains(debug), "{name}: a Rust debug value in\n{err}");
    }
    assert_eq!(
        snapshot(&target),
        before,
        "{name}: the earlier output changed"
    );
    let left: Vec<String> = std::fs::read_dir(disk)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect();
    assert!(
        left.is_empty(),
        "{name}: left in the staging area: {left:?}"
    );
    // Nothing else either (a foreign directory is moved aside only when a run is published).
    let all: Vec<String> = std::fs::read_dir(disk)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(name))
        .collect();
    assert_eq!(all, [name], "{name}");
}

fn ppc(args: &[String], cwd: &Path) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_ppc"))
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Waits (bounded) for a staging directory of `name` in `disk` holding a file, then writes
/// `disk/filler` until the file system is full; returns the bytes written. If the command
/// ends first, returns 0.
fn fill_when_staging_appears(disk: &Path, name: &str, child: &mut std::process::Child) -> u64 {
    let prefix = format!(".{name}.ppc-staging-");
    let deadline = Instant::now() + Duration::from_secs(600);
    let staging: PathBuf = loop {
        assert!(Instant::now() < deadline, "{name}: no staging directory");
        if child.try_wait().unwrap().is_some() {
            return 0;
        }
        let found = std::fs::read_dir(disk).unwrap().flatten().find_map(|e| {
            let n = e.file_name().to_string_lossy().into_owned();
            n.starts_with(&prefix).then(|| e.path())
        });
        if let Some(p) = found {
            break p;
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    let _ = staging;
    use std::io::Write as _;
    let mut f = std::fs::File::create(disk.join("filler")).unwrap();
    let chunk = vec![0x5au8; 1 << 16];
    let mut written = 0u64;
    loop {
        match f.write(&chunk) {
            Ok(0) => break,
            Ok(n) => written += n as u64,
            Err(e) if e.raw_os_error() == Some(28) => break, // ENOSPC
            Err(e) => panic!("filler: {e}"),
        }
    }
    let _ = f.sync_all();
    written
}
