//! Sharded sweeps through the library: every split (N = 1, 2, 3, 7, more shards than runs)
//! merges into the unsharded `results.csv` and `sweep.toml` byte for byte, with and without
//! saved runs; the row-level API is `results.csv`; the sweep's identity; every merge error
//! names the directory and writes nothing.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use ppc_sweep::{ExecOptions, RunOptions, RunRecord, Shard, ShardInfo, Sweep, SweepError, merge};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A sweep file over Delay 1 written at `dir/name`; `body` follows `base = ...`.
fn sweep_at(dir: &Path, name: &str, body: &str) -> Sweep {
    let path = dir.join(name);
    let base = repo().join("scenarios/paper/delay1.toml");
    std::fs::write(&path, format!("base = \"{}\"\n{body}", base.display())).unwrap();
    Sweep::load(&path, false).unwrap()
}

/// Six runs: three gains (the second leaves the funnel) by two control periods, with
/// measurement noise.
const BODY: &str = r#"
name = "shards"
seeds = 1
set = ["sim.t_end=1.2", "noise.position_std=1e-3"]
[[axis]]
key = "controller.k_position"
values = [[2.0, 0.25], [20.0, 2.5], [3.0, 0.25]]
[[axis]]
key = "sim.control_period"
values = [0.0001, 0.002]
"#;

fn opts(jobs: usize, save_runs: bool) -> RunOptions {
    RunOptions {
        exec: ExecOptions {
            jobs,
            ..ExecOptions::default()
        },
        save_runs,
        force: false,
    }
}

/// Every file under `dir` (marker included) with its bytes; directories end in `/`.
fn snapshot(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let p = e.path();
            let rel = p.strip_prefix(dir).unwrap().display().to_string();
            if e.file_type().unwrap().is_dir() {
                out.insert(format!("{rel}/"), Vec::new());
                stack.push(p);
            } else {
                out.insert(rel, std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

/// Runs every shard of `n` into `root/shard-I` and returns the directories.
fn run_shards(s: &Sweep, root: &Path, n: usize, save_runs: bool) -> Vec<PathBuf> {
    (0..n)
        .map(|i| {
            let d = root.join(format!("shard-{i}"));
            let r = s
                .run_shard(&d, Shard::new(i, n).unwrap(), &opts(2, save_runs))
                .unwrap();
            assert_eq!(
                r.runs,
                Shard::new(i, n).unwrap().runs(s.len()).collect::<Vec<_>>()
            );
            assert!(!r.counts.interrupted());
            d
        })
        .collect()
}

fn merge_err(dirs: &[PathBuf], out: &Path) -> SweepError {
    let e = merge(dirs, out, false).unwrap_err();
    assert!(e.is_input(), "{e}");
    assert!(
        !out.exists(),
        "a refused merge writes nothing: {}",
        out.display()
    );
    e
}

#[test]
fn every_split_merges_into_the_unsharded_results_byte_for_byte() {
    let tmp = tempfile::tempdir().unwrap();
    let s = sweep_at(tmp.path(), "shards.toml", BODY);
    assert_eq!(s.len(), 6);
    let whole = tmp.path().join("whole");
    let report = s.run(&whole, &opts(2, false)).unwrap();
    assert_eq!(
        report.counts.funnel_violated, 2,
        "two rows leave the funnel"
    );
    assert_eq!(report.counts.completed, 4);
    let csv = std::fs::read(whole.join("results.csv")).unwrap();
    let toml = std::fs::read(whole.join("sweep.toml")).unwrap();
    for n in [1usize, 2, 3, 7] {
        let root = tmp.path().join(format!("n{n}"));
        let dirs = run_shards(&s, &root, n, false);
        if n == 7 {
            // More shards than runs: shard 6 is empty but a shard all the same.
            let csv6 = std::fs::read_to_string(dirs[6].join("results.csv")).unwrap();
            assert_eq!(csv6.lines().count(), 1, "only the header");
        }
        // Any order of the directories.
        let mut given = dirs.clone();
        given.reverse();
        let out = root.join("merged");
        let m = merge(&given, &out, false).unwrap();
        assert_eq!((m.runs, m.shards, m.save_runs), (6, n, false));
        assert_eq!(
            std::fs::read(out.join("results.csv")).unwrap(),
            csv,
            "N = {n}"
        );
        assert_eq!(
            std::fs::read(out.join("sweep.toml")).unwrap(),
            toml,
            "N = {n}"
        );
        // The whole output is the unsharded sweep's, marker included.
        assert_eq!(snapshot(&out), snapshot(&whole), "N = {n}");
        // A merged sweep is a sweep: `ppc sweep` may write over it without --force.
        ppc_sweep::check_out_dir(&out, false).unwrap();
    }
}

#[test]
fn saved_runs_are_gathered_into_the_unsharded_tree() {
    let tmp = tempfile::tempdir().unwrap();
    let s = sweep_at(
        tmp.path(),
        "saved.toml",
        "name = \"saved\"\nset = [\"sim.t_end=0.2\"]\n[[axis]]\nkey = \"controller.k_velocity\"\nvalues = [[25.0, 10.0], [26.0, 10.0], [27.0, 10.0], [28.0, 10.0], [29.0, 10.0]]\n",
    );
    let whole = tmp.path().join("whole");
    s.run(&whole, &opts(2, true)).unwrap();
    let dirs = run_shards(&s, tmp.path(), 2, true);
    // Each shard holds its own runs/NNNN, named as in the unsharded sweep.
    let names = |d: &Path| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d.join("runs"))
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    assert_eq!(names(&dirs[0]), ["0000", "0002", "0004"]);
    assert_eq!(names(&dirs[1]), ["0001", "0003"]);
    let out = tmp.path().join("merged");
    let m = merge(&dirs, &out, false).unwrap();
    assert!(m.save_runs);
    assert_eq!(snapshot(&out), snapshot(&whole));
    // Linked, not copied (one file system): the shard's file and the merged one are one.
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let a = std::fs::metadata(dirs[1].join("runs/0003/trajectory.csv")).unwrap();
        let b = std::fs::metadata(out.join("runs/0003/trajectory.csv")).unwrap();
        assert_eq!(a.ino(), b.ino());
    }
    // Shards with and without saved runs do not mix.
    let plain = tmp.path().join("plain-1");
    s.run_shard(&plain, Shard::new(1, 2).unwrap(), &opts(2, false))
        .unwrap();
    let e = merge_err(&[dirs[0].clone(), plain.clone()], &tmp.path().join("mixed"));
    let m = e.to_string();
    assert!(
        m.contains("--save-runs") && m.contains(&plain.display().to_string()),
        "{m}"
    );
    // A shard whose saved runs lost a directory is refused.
    std::fs::remove_dir_all(dirs[0].join("runs/0002")).unwrap();
    let e = merge_err(&dirs, &tmp.path().join("lost")).to_string();
    assert!(
        e.contains(&dirs[0].display().to_string()) && e.contains("runs/"),
        "{e}"
    );
}

#[test]
fn every_merge_error_names_the_directory() {
    let tmp = tempfile::tempdir().unwrap();
    let s = sweep_at(tmp.path(), "shards.toml", BODY);
    let three = run_shards(&s, &tmp.path().join("three"), 3, false);
    let out = tmp.path().join("out");
    let shown = |p: &Path| p.display().to_string();

    // Missing: 1/3 absent.
    let e = merge_err(&[three[0].clone(), three[2].clone()], &out);
    assert!(matches!(e, SweepError::Merge { .. }));
    let m = e.to_string();
    assert!(m.contains("1 is missing: 1/3"), "{m}");
    assert!(
        m.contains(&shown(&three[0])) && m.contains(&shown(&three[2])),
        "{m}"
    );
    assert!(m.contains("--shard I/3"), "{m}");

    // Duplicated: 1/3 twice (a copy of it elsewhere).
    let copy = tmp.path().join("copy-of-1");
    std::fs::create_dir(&copy).unwrap();
    for e in std::fs::read_dir(&three[1]).unwrap().flatten() {
        std::fs::copy(e.path(), copy.join(e.file_name())).unwrap();
    }
    let e = merge_err(
        &[
            three[0].clone(),
            three[1].clone(),
            copy.clone(),
            three[2].clone(),
        ],
        &out,
    );
    let m = e.to_string();
    assert!(m.starts_with(&shown(&copy)), "{m}");
    assert!(
        m.contains("is shard 1/3, as") && m.contains(&shown(&three[1])),
        "{m}"
    );

    // A different N: 0/3 with 1/2.
    let two = run_shards(&s, &tmp.path().join("two"), 2, false);
    let e = merge_err(&[three[0].clone(), two[1].clone()], &out).to_string();
    assert!(
        e.starts_with(&shown(&two[1])) && e.contains("1/2") && e.contains("0/3"),
        "{e}"
    );
    assert!(e.contains("same N"), "{e}");

    // Foreign: a shard of another sweep (another axis value), same N.
    let other = sweep_at(
        tmp.path(),
        "other.toml",
        &BODY.replace("[3.0, 0.25]", "[3.5, 0.25]"),
    );
    assert_ne!(other.identity().unwrap(), s.identity().unwrap());
    let foreign = tmp.path().join("foreign-1");
    other
        .run_shard(&foreign, Shard::new(1, 3).unwrap(), &opts(2, false))
        .unwrap();
    let e = merge_err(&[three[0].clone(), foreign.clone(), three[2].clone()], &out).to_string();
    assert!(
        e.starts_with(&shown(&foreign)) && e.contains("another sweep"),
        "{e}"
    );

    // Incomplete: an interrupted shard (published with complete = false).
    let cancelled = tmp.path().join("cancelled-1");
    let cancel = Arc::new(AtomicBool::new(true));
    let r = s
        .run_shard(
            &cancelled,
            Shard::new(1, 3).unwrap(),
            &RunOptions {
                exec: ExecOptions {
                    jobs: 1,
                    cancel: Some(cancel),
                    ..ExecOptions::default()
                },
                ..opts(1, false)
            },
        )
        .unwrap();
    assert!(r.counts.interrupted());
    let e = merge_err(
        &[three[0].clone(), cancelled.clone(), three[2].clone()],
        &out,
    )
    .to_string();
    assert!(
        e.starts_with(&shown(&cancelled)) && e.contains("incomplete"),
        "{e}"
    );

    // Altered: a row removed from a shard's results.csv.
    let altered = tmp.path().join("altered-2");
    std::fs::create_dir(&altered).unwrap();
    for e in std::fs::read_dir(&three[2]).unwrap().flatten() {
        std::fs::copy(e.path(), altered.join(e.file_name())).unwrap();
    }
    let csv = std::fs::read_to_string(altered.join("results.csv")).unwrap();
    let cut: Vec<&str> = csv.lines().take(2).collect();
    std::fs::write(altered.join("results.csv"), format!("{}\n", cut.join("\n"))).unwrap();
    let e = merge_err(&[three[0].clone(), three[1].clone(), altered.clone()], &out).to_string();
    assert!(
        e.starts_with(&shown(&altered)) && e.contains("must hold 2"),
        "{e}"
    );

    // Not a shard: a whole sweep, a directory of something else, a missing directory.
    let whole = tmp.path().join("whole");
    s.run(&whole, &opts(2, false)).unwrap();
    let e = merge_err(std::slice::from_ref(&whole), &out).to_string();
    assert!(
        e.starts_with(&shown(&whole)) && e.contains("not a complete shard"),
        "{e}"
    );
    assert!(e.contains("`ppc sweep`"), "{e}");
    let e = merge_err(&[tmp.path().to_path_buf()], &out).to_string();
    assert!(e.contains("not a ppc output"), "{e}");
    let e = merge_err(&[tmp.path().join("nowhere")], &out).to_string();
    assert!(e.contains("nowhere"), "{e}");

    // The output may not be one of the shards; no directory at all is an error too.
    let e = merge(&three, &three[1], false).unwrap_err().to_string();
    assert!(e.contains("also the output directory"), "{e}");
    assert!(
        three[1].join("shard.toml").is_file(),
        "the shard is untouched"
    );
    assert!(matches!(
        merge(&[], &out, false),
        Err(SweepError::Merge { .. })
    ));

    // And with everything right, the merge works.
    merge(&three, &out, false).unwrap();
}

#[test]
fn the_identity_follows_the_runs_not_the_file() {
    let tmp = tempfile::tempdir().unwrap();
    std::fs::create_dir(tmp.path().join("a")).unwrap();
    let a = sweep_at(tmp.path(), "x.toml", BODY);
    let b = sweep_at(&tmp.path().join("a"), "x.toml", BODY);
    assert_eq!(
        a.identity().unwrap(),
        b.identity().unwrap(),
        "the same runs elsewhere"
    );
    assert_eq!(a.identity().unwrap().len(), 16);
    for (from, to) in [
        ("sim.t_end=1.2", "sim.t_end=1.3"),
        ("values = [0.0001, 0.002]", "values = [0.002, 0.0001]"),
        ("name = \"shards\"", "name = \"other\""),
    ] {
        let c = sweep_at(tmp.path(), "y.toml", &BODY.replace(from, to));
        assert_ne!(
            a.identity().unwrap(),
            c.identity().unwrap(),
            "{from} -> {to}"
        );
    }
}

#[test]
fn a_shards_description_says_what_a_merge_checks() {
    let tmp = tempfile::tempdir().unwrap();
    let s = sweep_at(tmp.path(), "shards.toml", BODY);
    let d = tmp.path().join("s");
    s.run_shard(&d, Shard::new(2, 4).unwrap(), &opts(1, false))
        .unwrap();
    let info: ShardInfo =
        toml::from_str(&std::fs::read_to_string(d.join("shard.toml")).unwrap()).unwrap();
    assert_eq!(
        info,
        ShardInfo {
            format: 1,
            sweep: "shards".into(),
            identity: s.identity().unwrap(),
            index: 2,
            count: 4,
            runs: 6,
            shard_runs: 1,
            finished: 1,
            save_runs: false,
            ppc_version: env!("CARGO_PKG_VERSION").into(),
        }
    );
    let marker = ppc_outdir::require_output(&d, ppc_sweep::SHARD_KIND).unwrap();
    assert_eq!(marker.summary, "sweep shards shard 2/4: 1 of 1 runs");
    // A shard is not a sweep: writing a sweep over it needs --force, and vice versa.
    assert!(ppc_sweep::check_out_dir(&d, false).is_err());
    assert!(ppc_sweep::check_out_dir(&d, true).is_ok());
}

/// `results.csv` is the header line and the row lines, for any record (including an error
/// whose message needs quoting), so that rows computed elsewhere concatenate into it.
#[test]
fn results_csv_is_the_header_and_the_row_lines() {
    let tmp = tempfile::tempdir().unwrap();
    let s = sweep_at(tmp.path(), "shards.toml", BODY);
    let dir = tmp.path().join("w");
    let report = s.run(&dir, &opts(2, false)).unwrap();
    let mut records: Vec<RunRecord> = report.records.clone();
    records[1] = Some(Err(
        "cannot build: \"quoted\", with a comma\nand a newline".into()
    ));
    records[4] = None;
    let mut joined = s.header_line().unwrap();
    for (i, r) in records.iter().enumerate() {
        joined.push_str(&s.row_line(i, r).unwrap());
    }
    assert_eq!(joined, s.results_csv(&records).unwrap());
    assert_eq!(s.row_line(4, &None).unwrap(), "");
    let line = s.row_line(1, &records[1]).unwrap();
    assert!(line.ends_with('\n'));
    let mut rd = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(line.as_bytes());
    let rec = rd.records().next().unwrap().unwrap();
    assert_eq!(&rec[0], "1");
    assert!(
        rec.iter()
            .any(|c| c == "cannot build: \"quoted\", with a comma\nand a newline")
    );
    assert_eq!(rec.len(), s.columns().len());
    assert!(s.row_line(6, &records[0]).is_err(), "past the last run");
    // The written results.csv is the same function of the real records.
    assert_eq!(
        std::fs::read_to_string(dir.join("results.csv")).unwrap(),
        s.results_csv(&report.records).unwrap()
    );
}
