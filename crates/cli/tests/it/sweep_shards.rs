//! `ppc sweep --shard I/N` and `ppc sweep merge` end to end: the shards' merge is the
//! unsharded sweep byte for byte; a bad `--shard` or a bad set of shards exits with code 2,
//! names what is wrong and writes nothing.

use crate::common;
use common::{ppc, repo, snapshot, text};

use std::path::Path;

fn sweep_file(dir: &Path) -> String {
    let base = repo().join("scenarios/paper/delay1.toml");
    let path = dir.join("short.toml");
    std::fs::write(
        &path,
        format!(
            "base = \"{}\"\nname = \"short\"\nseeds = 2\nset = [\"sim.t_end=0.3\", \"noise.position_std=1e-3\"]\n[[axis]]\nkey = \"controller.k_position\"\nvalues = [[2.0, 0.25], [2.5, 0.25], [3.0, 0.25]]\n",
            base.display()
        ),
    )
    .unwrap();
    path.display().to_string()
}

#[test]
fn shards_merge_into_the_unsharded_sweep_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let file = sweep_file(tmp.path());
    let o = ppc(
        &["sweep", &file, "--out", "whole", "--save-runs"],
        tmp.path(),
    );
    assert!(o.status.success(), "{}", text(&o.stderr));
    // Three shards of six runs, default output names, two with --jobs 1.
    for (i, jobs) in [(0, "1"), (1, "2"), (2, "1")] {
        let o = ppc(
            &[
                "sweep",
                &file,
                "--shard",
                &format!("{i}/3"),
                "--jobs",
                jobs,
                "--save-runs",
            ],
            tmp.path(),
        );
        assert!(o.status.success(), "{}", text(&o.stderr));
        let stdout = text(&o.stdout);
        assert!(
            stdout.contains(&format!("shard   {i}/3: runs {i}, {} (2 of 6)", i + 3)),
            "{stdout}"
        );
        assert!(stdout.contains("2 of 2 finished"), "{stdout}");
        assert!(stdout.contains("shard.toml"), "{stdout}");
        let d = tmp.path().join(format!("runs/sweep-short.shard-{i}-of-3"));
        assert!(d.join("shard.toml").is_file(), "{}", d.display());
    }
    let shards: Vec<String> = (0..3)
        .map(|i| format!("runs/sweep-short.shard-{i}-of-3"))
        .collect();
    let mut args = vec!["sweep", "merge"];
    args.extend(shards.iter().rev().map(String::as_str));
    let o = ppc(&args, tmp.path());
    assert!(o.status.success(), "{}", text(&o.stderr));
    let stdout = text(&o.stdout);
    assert!(
        stdout.contains("merged  3 shards of sweep short: 6 runs"),
        "{stdout}"
    );
    // The default output is runs/sweep-NAME, as for the unsharded sweep.
    let merged = tmp.path().join("runs/sweep-short");
    let whole = tmp.path().join("whole");
    assert_eq!(
        std::fs::read(merged.join("results.csv")).unwrap(),
        std::fs::read(whole.join("results.csv")).unwrap()
    );
    assert_eq!(
        snapshot(&merged),
        snapshot(&whole),
        "the whole tree, runs/ included"
    );
}

#[test]
fn a_bad_shard_exits_2_and_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let file = sweep_file(tmp.path());
    for (spec, needle) in [
        ("3/3", "I = 3 is not below N = 3"),
        ("0/0", "N = 0"),
        ("1-4", "expected I/N"),
        ("x/4", "I = \"x\""),
    ] {
        let o = ppc(&["sweep", &file, "--shard", spec], tmp.path());
        assert_eq!(o.status.code(), Some(2), "{spec}");
        let stderr = text(&o.stderr);
        assert!(
            stderr.contains(&format!("--shard {spec}")) && stderr.contains(needle),
            "{stderr}"
        );
        assert!(
            !tmp.path().join("runs").exists(),
            "nothing written for {spec}"
        );
    }
}

#[test]
fn a_bad_set_of_shards_exits_2_naming_the_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let file = sweep_file(tmp.path());
    for i in [0, 2] {
        let o = ppc(
            &[
                "sweep",
                &file,
                "--shard",
                &format!("{i}/3"),
                "--out",
                &format!("s{i}"),
            ],
            tmp.path(),
        );
        assert!(o.status.success(), "{}", text(&o.stderr));
    }
    // A missing shard.
    let o = ppc(&["sweep", "merge", "s0", "s2", "--out", "m"], tmp.path());
    assert_eq!(o.status.code(), Some(2));
    let stderr = text(&o.stderr);
    assert!(
        stderr.contains("missing: 1/3") && stderr.contains("s0 (0/3)"),
        "{stderr}"
    );
    // A duplicate.
    let o = ppc(
        &["sweep", "merge", "s0", "s2", "s0", "--out", "m"],
        tmp.path(),
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("error: s0: is given twice (shard 0/3)"),
        "{}",
        text(&o.stderr)
    );
    // Not a shard.
    let o = ppc(&["sweep", "merge", "s0", ".", "--out", "m"], tmp.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("error: .: not a complete shard"),
        "{}",
        text(&o.stderr)
    );
    assert!(!tmp.path().join("m").exists(), "nothing written");
    // No directory at all is a usage error.
    let o = ppc(&["sweep", "merge", "--out", "m"], tmp.path());
    assert_eq!(o.status.code(), Some(2));
}
