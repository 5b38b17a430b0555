//! Unit tests of the policy, the publish paths and the recovery.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};

use crate::fsops::{rename_noreplace, sync_tree};
use crate::target::{Role, resolve, sibling};
use crate::*;

/// Every file under `dir` (relative path -> bytes); directories end in `/`.
fn tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            let rel = p.strip_prefix(root).unwrap().to_string_lossy().into_owned();
            if p.is_dir() {
                out.insert(format!("{rel}/"), Vec::new());
                walk(root, &p, out);
            } else {
                out.insert(rel, fs::read(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// `tree` without the marker.
fn content(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut t = tree(dir);
    t.remove(MARKER_FILE);
    t
}

/// The names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Writes `files` (relative path -> text) under `dir`.
fn put(dir: &Path, files: &[(&str, &str)]) {
    for (rel, text) in files {
        let p = dir.join(rel);
        fs::create_dir_all(p.parent().unwrap()).unwrap();
        fs::write(p, text).unwrap();
    }
}

fn expect(files: &[(&str, &str)]) -> BTreeMap<String, Vec<u8>> {
    let mut m = BTreeMap::new();
    for (rel, text) in files {
        let mut dir = Path::new(rel).parent();
        while let Some(d) = dir.filter(|d| !d.as_os_str().is_empty()) {
            m.insert(format!("{}/", d.display()), Vec::new());
            dir = d.parent();
        }
        m.insert(rel.to_string(), text.as_bytes().to_vec());
    }
    m
}

/// Stages `files` for `target` and commits them.
fn publish(
    target: &Path,
    kind: Kind,
    policy: Policy,
    fallback: bool,
    files: &[(&str, &str)],
    summary: &str,
) -> Committed {
    let mut s = Staging::begin(target, kind, policy).unwrap();
    if fallback {
        s.use_rename_fallback();
    }
    put(s.path(), files);
    s.commit(summary, true).unwrap()
}

/// A live process (`sleep 60`), killed and reaped on drop.
struct Sleeper(std::process::Child);

impl Sleeper {
    fn start() -> Sleeper {
        Sleeper(
            std::process::Command::new("sleep")
                .arg("60")
                .spawn()
                .unwrap(),
        )
    }
    fn pid(&self) -> u32 {
        self.0.id()
    }
}

impl Drop for Sleeper {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// The pid of a process that has exited and been reaped.
fn dead_pid() -> u32 {
    let mut child = std::process::Command::new("true").spawn().unwrap();
    let pid = child.id();
    child.wait().unwrap();
    assert!(!crate::fsops::pid_alive(pid), "pid {pid} still alive");
    pid
}

const OLD: &[(&str, &str)] = &[
    ("trajectory.csv", "t,q\n0,1\n"),
    ("metrics.json", "{\"old\": true}\n"),
    ("plots/q.svg", "<svg/>"),
];
const NEW: &[(&str, &str)] = &[
    ("trajectory.csv", "t,q\n0,2\n1,3\n"),
    ("metrics.json", "{\"new\": true}\n"),
    ("runs/0001/metrics.json", "{}"),
];
const USER: &[(&str, &str)] = &[("thesis.tex", "\\begin{document}"), ("data/raw.bin", "xyz")];

#[test]
fn absent_and_empty_targets_are_accepted() {
    let tmp = tempfile::tempdir().unwrap();
    let deep = tmp.path().join("a/b/c");
    assert_eq!(
        check_target(&deep, Kind::Run, Policy::default()).unwrap(),
        TargetState::Absent
    );
    fs::create_dir_all(&deep).unwrap();
    assert_eq!(
        check_target(&deep, Kind::Run, Policy::default()).unwrap(),
        TargetState::Empty
    );
    let done = publish(&deep, Kind::Run, Policy::default(), false, NEW, "s");
    assert_eq!(content(&deep), expect(NEW));
    assert_eq!(done.replaced, None);
    assert_eq!(names(&tmp.path().join("a/b")), ["c"]);
}

#[test]
fn ours_is_accepted_other_kind_needs_force() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    publish(&out, Kind::Sweep, Policy::default(), false, OLD, "grid");
    match check_target(&out, Kind::Sweep, Policy::default()).unwrap() {
        TargetState::Ours(m) => {
            assert!(m.is(Kind::Sweep) && m.complete);
            assert_eq!(m.summary, "grid");
            assert_eq!(m.tool, TOOL);
        }
        other => panic!("{other:?}"),
    }
    let err = check_target(&out, Kind::Run, Policy::default()).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, OutDirError::OtherKind { .. }), "{msg}");
    assert!(msg.contains("`ppc sweep`") && msg.contains("`ppc run`") && msg.contains("--force"));
    assert!(Staging::begin(&out, Kind::Run, Policy::default()).is_err());
    // Forced: replaced (ours, so deleted), no `.replaced-N`.
    let done = publish(&out, Kind::Run, Policy { force: true }, false, NEW, "r");
    assert_eq!(done.replaced, None);
    assert_eq!(content(&out), expect(NEW));
    assert!(read_marker(&out).unwrap().is(Kind::Run));
    assert_eq!(names(tmp.path()), ["out"]);
}

#[test]
fn foreign_is_refused_with_a_sample_and_a_fix() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("mine");
    put(
        &out,
        &[
            ("g", ""),
            ("b", ""),
            ("f", ""),
            ("a", ""),
            ("e", ""),
            ("c", ""),
            ("d", ""),
        ],
    );
    let err = check_target(&out, Kind::Run, Policy::default()).unwrap_err();
    match &err {
        OutDirError::Foreign { entries, more, .. } => {
            assert_eq!(entries, &["a", "b", "c", "d", "e"]);
            assert_eq!(*more, 2);
        }
        other => panic!("{other:?}"),
    }
    let msg = err.to_string();
    assert!(
        msg.contains("(`a`, `b`, `c`, `d`, `e` and 2 more)")
            && msg.contains("choose another --out, or pass --force"),
        "{msg}"
    );
    assert!(Staging::begin(&out, Kind::Run, Policy::default()).is_err());
    assert_eq!(
        names(tmp.path()),
        ["mine"],
        "a refused begin leaves nothing"
    );
    match check_target(&out, Kind::Run, Policy { force: true }).unwrap() {
        TargetState::Foreign { count, sample } => {
            assert_eq!(count, 7);
            assert_eq!(sample.len(), 5);
        }
        other => panic!("{other:?}"),
    }
    // A marker that does not parse does not make a directory ours.
    let bad = tmp.path().join("bad");
    put(
        &bad,
        &[(
            MARKER_FILE,
            "tool = \"other\"\nkind = \"run\"\ncomplete = true\n",
        )],
    );
    assert!(matches!(
        check_target(&bad, Kind::Run, Policy::default()),
        Err(OutDirError::Foreign { .. })
    ));
}

#[test]
fn files_and_dangling_links_are_always_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("file");
    fs::write(&file, "x").unwrap();
    let link = tmp.path().join("dangling");
    std::os::unix::fs::symlink(tmp.path().join("nowhere"), &link).unwrap();
    for p in [&file, &link] {
        for force in [false, true] {
            let err = check_target(p, Kind::Run, Policy { force }).unwrap_err();
            assert!(matches!(err, OutDirError::NotADirectory { .. }), "{err}");
            assert!(Staging::begin(p, Kind::Run, Policy { force }).is_err());
        }
    }
    // Below a file: nothing can be created.
    let err = check_target(&file.join("sub"), Kind::Run, Policy { force: true }).unwrap_err();
    assert!(matches!(err, OutDirError::BadTarget { .. }), "{err}");
    assert_eq!(fs::read(&file).unwrap(), b"x");
    // Empty path, `..` below a missing directory, an over-long name.
    for bad in [
        PathBuf::new(),
        tmp.path().join("missing/../x"),
        tmp.path().join("n".repeat(TARGET_NAME_MAX + 1)),
    ] {
        let err = check_target(&bad, Kind::Run, Policy { force: true }).unwrap_err();
        assert!(
            matches!(err, OutDirError::BadTarget { .. }),
            "{bad:?}: {err}"
        );
    }
}

#[test]
fn cwd_ancestors_root_and_home_are_refused_even_with_force() {
    let cwd = std::env::current_dir().unwrap();
    // HOME unset (rare): the home rule cannot apply; `/` stands in for it.
    let home = std::env::var_os("HOME")
        .filter(|h| !h.is_empty())
        .map(PathBuf::from);
    let home_reason = match home {
        Some(_) => "is your home directory",
        None => "is the filesystem root",
    };
    let home = home.unwrap_or_else(|| PathBuf::from("/"));
    let cases = [
        (cwd.clone(), "is the current directory"),
        (PathBuf::from("."), "is the current directory"),
        (
            cwd.parent().unwrap().to_path_buf(),
            "is an ancestor of the current directory",
        ),
        (
            PathBuf::from(".."),
            "is an ancestor of the current directory",
        ),
        (PathBuf::from("/"), "is the filesystem root"),
        (home.clone(), home_reason),
    ];
    for (path, reason) in cases {
        for force in [false, true] {
            let err = check_target(&path, Kind::Run, Policy { force }).unwrap_err();
            let msg = err.to_string();
            assert!(
                matches!(err, OutDirError::Forbidden { .. }),
                "{path:?}: {msg}"
            );
            assert!(
                msg.contains(reason) && msg.contains("--force does not apply"),
                "{msg}"
            );
        }
    }
    // A mount point cannot be renamed.
    if Path::new("/proc/self").exists() {
        let err = check_target(Path::new("/proc"), Kind::Run, Policy { force: true }).unwrap_err();
        assert!(err.to_string().contains("is a mount point"), "{err}");
    }
    // The home directory's parent is refused too (unless it is the root, refused above).
    if let Some(up) = home.parent().filter(|p| p.parent().is_some()) {
        let err = check_target(up, Kind::Run, Policy { force: true }).unwrap_err();
        assert!(
            err.to_string().contains("ancestor of your home directory"),
            "{err}"
        );
    }
    // A sub-directory of the current directory is fine.
    assert!(matches!(
        check_target(
            Path::new("target/ppc-outdir-never-created"),
            Kind::Run,
            Policy::default()
        ),
        Ok(TargetState::Absent)
    ));
}

#[test]
fn publish_over_an_old_output_leaves_only_the_new_one() {
    for fallback in [false, true] {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("run");
        publish(&out, Kind::Run, Policy::default(), fallback, OLD, "old");
        assert_eq!(content(&out), expect(OLD));
        let done = publish(&out, Kind::Run, Policy::default(), fallback, NEW, "new");
        assert_eq!(done.path, fs::canonicalize(&out).unwrap());
        assert_eq!(
            content(&out),
            expect(NEW),
            "fallback {fallback}: the old plot must go"
        );
        assert_eq!(read_marker(&out).unwrap().summary, "new");
        assert_eq!(names(tmp.path()), ["run"], "fallback {fallback}");
        assert!(done.notes.is_empty(), "{:?}", done.notes);
    }
}

#[test]
fn force_moves_foreign_content_aside_intact() {
    for fallback in [false, true] {
        let tmp = tempfile::tempdir().unwrap();
        let out = tmp.path().join("thesis");
        put(&out, USER);
        let done = publish(&out, Kind::Run, Policy { force: true }, fallback, NEW, "n");
        let aside = tmp.path().join("thesis.replaced-1");
        assert_eq!(
            done.replaced.as_deref(),
            Some(fs::canonicalize(&aside).unwrap().as_path())
        );
        assert_eq!(tree(&aside), expect(USER), "fallback {fallback}");
        assert_eq!(content(&out), expect(NEW));
        // Again over other foreign content: the next free number.
        fs::remove_dir_all(&out).unwrap();
        put(&out, &[("notes.txt", "mine")]);
        let done = publish(&out, Kind::Run, Policy { force: true }, fallback, OLD, "o");
        let aside2 = tmp.path().join("thesis.replaced-2");
        assert_eq!(done.replaced, Some(fs::canonicalize(&aside2).unwrap()));
        assert_eq!(tree(&aside2), expect(&[("notes.txt", "mine")]));
        assert_eq!(tree(&aside), expect(USER));
        assert_eq!(
            names(tmp.path()),
            ["thesis", "thesis.replaced-1", "thesis.replaced-2"]
        );
    }
}

#[test]
fn a_symlinked_target_is_followed() {
    let tmp = tempfile::tempdir().unwrap();
    let real = tmp.path().join("disk/real");
    publish(&real, Kind::Run, Policy::default(), false, OLD, "o");
    let link = tmp.path().join("link");
    std::os::unix::fs::symlink(&real, &link).unwrap();
    let done = publish(&link, Kind::Run, Policy::default(), false, NEW, "n");
    assert_eq!(done.path, fs::canonicalize(&real).unwrap());
    assert!(
        fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert_eq!(content(&link), expect(NEW));
    assert_eq!(names(&tmp.path().join("disk")), ["real"]);
}

#[test]
fn an_uncommitted_staging_is_removed_on_drop() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    publish(&out, Kind::Run, Policy::default(), false, OLD, "o");
    {
        let s = Staging::begin(&out, Kind::Run, Policy::default()).unwrap();
        put(s.path(), NEW);
        assert_eq!(names(tmp.path()).len(), 2);
        let staged = read_marker(s.path()).unwrap();
        assert!(!staged.complete, "a staging directory is marked incomplete");
    }
    assert_eq!(names(tmp.path()), ["out"]);
    assert_eq!(content(&out), expect(OLD));
}

#[test]
fn commit_rechecks_the_target() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let s = Staging::begin(&out, Kind::Run, Policy::default()).unwrap();
    put(s.path(), NEW);
    put(&out, USER); // someone else's files appear meanwhile
    let err = s.commit("n", true).unwrap_err();
    assert!(matches!(err, OutDirError::Foreign { .. }), "{err}");
    assert_eq!(tree(&out), expect(USER));
    assert_eq!(names(tmp.path()), ["out"]);
}

#[test]
fn two_live_stagings_do_not_clobber_each_other() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let a = Staging::begin(&out, Kind::Run, Policy::default()).unwrap();
    put(a.path(), OLD);
    let b = Staging::begin(&out, Kind::Run, Policy::default()).unwrap();
    put(b.path(), NEW);
    assert_eq!(content(a.path()), expect(OLD), "b's begin kept a's staging");
    a.commit("a", true).unwrap();
    assert_eq!(
        content(b.path()),
        expect(NEW),
        "a's commit kept b's staging"
    );
    b.commit("b", true).unwrap();
    assert_eq!(content(&out), expect(NEW));
    assert_eq!(names(tmp.path()), ["out"]);
}

#[test]
fn stale_leftovers_of_dead_processes_are_cleaned_live_ones_kept() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    publish(&out, Kind::Run, Policy::default(), false, OLD, "o");
    let r = resolve(&out).unwrap();
    let dead = dead_pid();
    let me = std::process::id();
    let live = Sleeper::start();
    // Created by this process (a live staging of ours): kept.
    let mine = Staging::begin(&out, Kind::Run, Policy::default()).unwrap();
    let mk = |role, pid, nonce: &str, files: &[(&str, &str)], marked: bool| {
        let p = sibling(&r, role, pid, nonce);
        fs::create_dir(&p).unwrap();
        put(&p, files);
        if marked {
            put(
                &p,
                &[(MARKER_FILE, &Marker::new(Kind::Run, "x", false).to_toml())],
            );
        }
        p
    };
    let dead_staging = mk(Role::Staging, dead, "0000000000000001", NEW, true);
    let dead_empty = mk(Role::Staging, dead, "0000000000000002", &[], false);
    let dead_tmp = mk(
        Role::Staging,
        dead,
        "0000000000000003",
        &[("..ppc-output.9.ab.tmp", "t")],
        false,
    );
    let dead_trash = mk(
        Role::Trash,
        dead,
        "0000000000000004",
        &[("half/deleted", "x")],
        false,
    );
    let dead_odd = mk(Role::Staging, dead, "0000000000000005", USER, false);
    let dead_old_foreign = mk(Role::Old, dead, "0000000000000006", USER, false);
    let live_staging = mk(Role::Staging, live.pid(), "0000000000000007", NEW, true);
    let live_old = mk(Role::Old, live.pid(), "0000000000000008", USER, false);
    // Our pid, but not created by this process: an earlier process had the same pid.
    let reused = mk(Role::Staging, me, "000000000000000a", NEW, true);

    // Named like ours but for another target, or not quite our pattern: untouched.
    let other = tmp
        .path()
        .join(format!(".out2.ppc-staging-{dead}-0000000000000009"));
    let short = tmp.path().join(format!(".out.ppc-staging-{dead}-abc"));
    for p in [&other, &short] {
        fs::create_dir(p).unwrap();
    }
    let notes = recover(&out).unwrap();
    for gone in [
        &reused,
        &dead_staging,
        &dead_empty,
        &dead_tmp,
        &dead_trash,
        &dead_old_foreign,
    ] {
        assert!(!gone.exists(), "{gone:?} should be gone");
    }
    let mine_path = mine.path().to_path_buf();
    for kept in [
        &dead_odd,
        &live_staging,
        &live_old,
        &other,
        &short,
        &mine_path,
    ] {
        assert!(kept.exists(), "{kept:?} should be kept");
    }
    assert_eq!(content(&out), expect(OLD), "the target is untouched");
    let aside = tmp.path().join("out.replaced-1");
    assert_eq!(
        tree(&aside),
        expect(USER),
        "foreign content is moved aside, not deleted"
    );
    assert_eq!(notes.len(), 2, "{notes:?}");
    assert!(
        notes.iter().any(|n| n.contains("out.replaced-1")),
        "{notes:?}"
    );
    assert!(
        notes
            .iter()
            .any(|n| n.contains("left") && n.contains("alone")),
        "{notes:?}"
    );
    assert_eq!(content(&live_staging), expect(NEW));
    assert_eq!(tree(&live_old), expect(USER));
}

#[test]
fn a_kill_between_the_fallback_renames_is_recovered() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    publish(&out, Kind::Run, Policy::default(), false, OLD, "old");
    let r = resolve(&out).unwrap();
    let dead = dead_pid();
    // The state a kill at COMMIT_FALLBACK_BETWEEN leaves: the new output committed in its
    // staging directory, the old one renamed to its `old` sibling, no target.
    let staging = sibling(&r, Role::Staging, dead, "00000000000000aa");
    fs::create_dir(&staging).unwrap();
    put(&staging, NEW);
    put(
        &staging,
        &[(MARKER_FILE, &Marker::new(Kind::Run, "new", true).to_toml())],
    );
    sync_tree(&staging).unwrap();
    let old = sibling(&r, Role::Old, dead, "00000000000000ab");
    rename_noreplace(&out, &old).unwrap();
    assert!(!out.exists());
    // check_target sees what will be restored.
    match check_target(&out, Kind::Run, Policy::default()).unwrap() {
        TargetState::Ours(m) => assert_eq!(m.summary, "old"),
        other => panic!("{other:?}"),
    }
    let s = Staging::begin(&out, Kind::Run, Policy::default()).unwrap();
    assert!(
        s.notes().iter().any(|n| n.contains("restored")),
        "{:?}",
        s.notes()
    );
    assert_eq!(content(&out), expect(OLD));
    assert_eq!(read_marker(&out).unwrap().summary, "old");
    drop(s);
    assert_eq!(names(tmp.path()), ["out"]);
}

#[test]
fn kills_in_a_forced_publish_never_lose_foreign_content() {
    let tmp = tempfile::tempdir().unwrap();
    let dead = dead_pid();
    // (a) Fallback, killed between its renames: the new output in `old`, the foreign
    // content already at `.replaced-1`, no target: the new output is restored.
    let out = tmp.path().join("a");
    let r = resolve(&out).unwrap();
    let old = sibling(&r, Role::Old, dead, "00000000000000ba");
    fs::create_dir(&old).unwrap();
    put(&old, NEW);
    put(
        &old,
        &[(MARKER_FILE, &Marker::new(Kind::Run, "new", true).to_toml())],
    );
    put(&tmp.path().join("a.replaced-1"), USER);
    let s = Staging::begin(&out, Kind::Run, Policy::default()).unwrap();
    drop(s);
    assert_eq!(content(&out), expect(NEW));
    assert_eq!(tree(&tmp.path().join("a.replaced-1")), expect(USER));
    // (b) Exchange done, killed before the move aside: `old` holds the foreign content.
    let out = tmp.path().join("b");
    publish(&out, Kind::Run, Policy::default(), false, NEW, "new");
    let r = resolve(&out).unwrap();
    let old = sibling(&r, Role::Old, dead, "00000000000000bb");
    fs::create_dir(&old).unwrap();
    put(&old, USER);
    let notes = recover(&out).unwrap();
    assert_eq!(
        tree(&tmp.path().join("b.replaced-1")),
        expect(USER),
        "{notes:?}"
    );
    assert_eq!(content(&out), expect(NEW));
    // (c) Staged aside, killed before the exchange: `old` holds the new output (marked),
    // the target the foreign content: the new output is dropped, the target untouched.
    let out = tmp.path().join("c");
    put(&out, USER);
    let r = resolve(&out).unwrap();
    let old = sibling(&r, Role::Old, dead, "00000000000000bc");
    fs::create_dir(&old).unwrap();
    put(&old, NEW);
    put(
        &old,
        &[(MARKER_FILE, &Marker::new(Kind::Run, "new", true).to_toml())],
    );
    recover(&out).unwrap();
    assert!(!old.exists());
    assert_eq!(tree(&out), expect(USER));
    let mut left = names(tmp.path());
    left.sort();
    assert_eq!(left, ["a", "a.replaced-1", "b", "b.replaced-1", "c"]);
}

#[test]
fn rename_noreplace_refuses_existing_targets() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b, c) = (
        tmp.path().join("a"),
        tmp.path().join("b"),
        tmp.path().join("c"),
    );
    fs::create_dir(&a).unwrap();
    fs::create_dir(&b).unwrap();
    put(&c, &[("f", "1")]);
    for to in [&b, &c] {
        let e = rename_noreplace(&a, to).unwrap_err();
        assert!(
            matches!(
                e.kind(),
                std::io::ErrorKind::AlreadyExists | std::io::ErrorKind::DirectoryNotEmpty
            ),
            "{e}"
        );
    }
    assert!(a.is_dir() && b.is_dir());
    rename_noreplace(&a, &tmp.path().join("d")).unwrap();
    assert!(!a.exists() && tmp.path().join("d").is_dir());
}

#[test]
fn exchange_swaps_two_directories() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    put(&a, &[("x", "from a")]);
    put(&b, &[("y", "from b")]);
    // ext4, tmpfs, btrfs and xfs support RENAME_EXCHANGE; where unsupported nothing changes.
    if crate::fsops::exchange(&a, &b).unwrap() {
        assert_eq!(tree(&a), expect(&[("y", "from b")]));
        assert_eq!(tree(&b), expect(&[("x", "from a")]));
    } else {
        assert_eq!(tree(&a), expect(&[("x", "from a")]));
    }
}

#[test]
fn write_atomic_replaces_and_leaves_no_temporary() {
    let tmp = tempfile::tempdir().unwrap();
    let p = tmp.path().join("metrics.json");
    write_atomic(&p, b"one").unwrap();
    write_atomic(&p, b"two, longer").unwrap();
    assert_eq!(fs::read(&p).unwrap(), b"two, longer");
    assert_eq!(names(tmp.path()), ["metrics.json"]);
    // Into a missing directory: an error, nothing left.
    assert!(write_atomic(&tmp.path().join("no/such"), b"x").is_err());
    assert!(write_atomic(Path::new("/"), b"x").is_err());
    assert_eq!(names(tmp.path()), ["metrics.json"]);
}

#[test]
fn markers_round_trip_and_bad_ones_are_explained() {
    let m = Marker::new(Kind::Other("plot"), "multi\nline \"quoted\"", true);
    let parsed: Marker = toml::from_str(&m.to_toml()).unwrap();
    assert_eq!(parsed, m);
    assert!(m.to_toml().starts_with("# Written by `ppc plot`"));
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let err = |text: Option<&str>| {
        let _ = fs::remove_file(d.join(MARKER_FILE));
        if let Some(t) = text {
            fs::write(d.join(MARKER_FILE), t).unwrap();
        }
        read_marker(d).unwrap_err().to_string()
    };
    assert!(err(None).contains("no `.ppc-output` file"));
    assert!(err(Some("not toml [")).contains("is not a ppc marker"));
    assert!(err(Some("tool = \"x\"\nkind = \"run\"\ncomplete = true")).contains("not \"ppc\""));
    assert!(err(Some(&"#".repeat(70_000))).contains("larger than"));
    // Unknown fields are accepted (later versions may add some).
    fs::write(
        d.join(MARKER_FILE),
        "tool = \"ppc\"\nkind = \"run\"\ncomplete = false\nnew_field = 3\n",
    )
    .unwrap();
    let m = read_marker(d).unwrap();
    assert!(!m.complete && m.is(Kind::Run) && m.summary.is_empty());
    let e = require_output(d, Kind::Run).unwrap_err().to_string();
    assert!(e.contains("incomplete output of `ppc run`"), "{e}");
    let e = require_output(d, Kind::Sweep).unwrap_err().to_string();
    assert!(e.contains("output of `ppc run`, not of `ppc sweep`"), "{e}");
}

#[test]
fn the_same_output_gives_identical_bytes() {
    let tmp = tempfile::tempdir().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    publish(&a, Kind::Sweep, Policy::default(), false, NEW, "grid 3x3");
    publish(&b, Kind::Sweep, Policy::default(), true, NEW, "grid 3x3");
    assert_eq!(tree(&a), tree(&b));
}

#[test]
fn kind_labels_are_distinct() {
    let kinds = [
        Kind::Run,
        Kind::Sweep,
        Kind::Reproduce,
        Kind::Net,
        Kind::Margin,
        Kind::Tune,
    ];
    let mut labels: Vec<&str> = kinds.iter().map(|k| k.label()).collect();
    labels.sort();
    labels.dedup();
    assert_eq!(
        labels,
        ["margin", "net", "reproduce", "run", "sweep", "tune"]
    );
}

#[test]
fn portable_names() {
    for ok in ["fig3", "a", "sweep_v2.1-final", &"x".repeat(NAME_MAX)] {
        assert_eq!(portable_name(ok, NAME_MAX), Ok(()), "{ok}");
    }
    let cases: [(&str, NameRule, &str); 8] = [
        ("", NameRule::Empty, "output"),
        (".", NameRule::Dots, "output"),
        ("..", NameRule::Dots, "output"),
        (".hidden", NameRule::Leading('.'), "hidden"),
        ("-rf", NameRule::Leading('-'), "rf"),
        ("a b", NameRule::BadChar { ch: ' ', at: 1 }, "a_b"),
        ("../etc", NameRule::BadChar { ch: '/', at: 2 }, "_etc"),
        ("é", NameRule::BadChar { ch: 'é', at: 0 }, "_"),
    ];
    for (name, rule, suggestion) in cases {
        let e = portable_name(name, NAME_MAX).unwrap_err();
        assert_eq!(
            (&e.rule, e.suggestion.as_str()),
            (&rule, suggestion),
            "{name:?}"
        );
        assert_eq!(portable_name(&e.suggestion, NAME_MAX), Ok(()));
        assert!(e.to_string().contains(&format!("`{suggestion}`")), "{e}");
    }
    let long = "y".repeat(NAME_MAX + 1);
    let e = portable_name(&long, NAME_MAX).unwrap_err();
    assert_eq!(
        e.rule,
        NameRule::TooLong {
            len: NAME_MAX + 1,
            max: NAME_MAX
        }
    );
    assert_eq!(e.suggestion.len(), NAME_MAX);
}

#[test]
fn available_bytes_of_a_missing_path_is_that_of_its_ancestor() {
    let tmp = tempfile::tempdir().unwrap();
    let here = available_bytes(tmp.path()).unwrap();
    let deep = available_bytes(&tmp.path().join("no/such/dir")).unwrap();
    assert!(here > 0);
    // Other processes write meanwhile: equal within 256 MiB.
    assert!(here.abs_diff(deep) < 256 << 20, "{here} vs {deep}");
    // A second measure: df's "avail" column (1K blocks, the same statvfs fields).
    let df = std::process::Command::new("df")
        .args(["-k", "--output=avail"])
        .arg(tmp.path())
        .output()
        .unwrap();
    let text = String::from_utf8(df.stdout).unwrap();
    let kib: u64 = text.lines().nth(1).unwrap().trim().parse().unwrap();
    assert!(
        (kib * 1024).abs_diff(here) < 256 << 20,
        "df {kib} KiB vs {here} B"
    );
    assert!(check_space(tmp.path(), 0).is_ok());
    let e = check_space(&tmp.path().join("x"), u64::MAX).unwrap_err();
    assert!(
        matches!(e, OutDirError::NoSpace { .. }) && e.to_string().contains("free some space"),
        "{e}"
    );
}

#[test]
fn a_previous_output_that_is_no_longer_ours_is_moved_aside_not_deleted() {
    // What commit does with the previous content after the exchange: ours is removed;
    // foreign content (the target was replaced between the last check and the exchange)
    // goes to `.replaced-N`.
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let r = resolve(&out).unwrap();
    let mut notes = Vec::new();
    let ours = tmp.path().join("previous-ours");
    put(&ours, OLD);
    put(
        &ours,
        &[(MARKER_FILE, &Marker::new(Kind::Run, "o", true).to_toml())],
    );
    assert_eq!(crate::staging::drop_previous(&r, &ours, &mut notes), None);
    assert!(!ours.exists() && notes.is_empty(), "{notes:?}");
    let theirs = tmp.path().join("previous-theirs");
    put(&theirs, USER);
    let to = crate::staging::drop_previous(&r, &theirs, &mut notes).unwrap();
    assert_eq!(to, tmp.path().join("out.replaced-1"));
    assert_eq!(tree(&to), expect(USER));
    assert!(
        notes.len() == 1 && notes[0].contains("changed while"),
        "{notes:?}"
    );
    assert_eq!(names(tmp.path()), ["out.replaced-1"]);
}

#[test]
fn a_file_added_into_an_output_of_ours_makes_it_foreign() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("run");
    let s = Staging::begin(&out, Kind::Run, Policy::default()).unwrap();
    put(
        s.path(),
        &[("metrics.json", "{}"), ("plots/a.svg", "<svg/>")],
    );
    s.commit("first", true).unwrap();
    assert_eq!(
        read_marker(&out).unwrap().entries,
        Some(vec!["metrics.json".to_string(), "plots".to_string()])
    );
    assert!(matches!(
        check_target(&out, Kind::Run, Policy::default()).unwrap(),
        TargetState::Ours(_)
    ));
    // The user adds a file of their own beside the run: the next run must not delete it.
    put(&out, &[("my-notes.txt", "keep")]);
    let e = check_target(&out, Kind::Run, Policy::default()).unwrap_err();
    assert!(e.to_string().contains("my-notes.txt"), "{e}");
    let s = Staging::begin(&out, Kind::Run, Policy { force: true }).unwrap();
    put(s.path(), &[("metrics.json", "{\"second\": 1}")]);
    let done = s.commit("second", true).unwrap();
    let aside = done.replaced.expect("moved aside, never deleted");
    assert_eq!(
        fs::read_to_string(aside.join("my-notes.txt")).unwrap(),
        "keep"
    );
    assert_eq!(names(&out), [MARKER_FILE, "metrics.json"]);
}

#[test]
fn regular_files_only_are_read_and_never_block() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    fs::write(d.join("ok.txt"), b"hello").unwrap();
    assert_eq!(read_regular(&d.join("ok.txt"), 5).unwrap(), b"hello");
    let e = read_regular(&d.join("ok.txt"), 4).unwrap_err();
    assert!(e.to_string().contains("larger than 4 bytes"), "{e}");
    // A FIFO would block a plain open forever: refused at once.
    let fifo = d.join("fifo");
    ppc_testkit::mkfifo(&fifo).unwrap();
    let e = read_regular(&fifo, 1 << 20).unwrap_err();
    assert!(e.to_string().contains("FIFO"), "{e}");
    std::os::unix::fs::symlink(d.join("ok.txt"), d.join("link")).unwrap();
    let e = read_regular(&d.join("link"), 1 << 20).unwrap_err();
    assert!(e.to_string().contains("symbolic link"), "{e}");
    let e = read_regular(d, 1 << 20).unwrap_err();
    assert!(e.to_string().contains("directory"), "{e}");
    assert_eq!(
        read_regular(&d.join("missing"), 1).unwrap_err().kind(),
        std::io::ErrorKind::NotFound
    );
    // A marker that is a FIFO: not an output of ours, at once.
    let out = d.join("out");
    fs::create_dir(&out).unwrap();
    ppc_testkit::mkfifo(&out.join(MARKER_FILE)).unwrap();
    let e = read_marker(&out).unwrap_err();
    assert!(e.to_string().contains("FIFO"), "{e}");
}

#[test]
fn an_output_where_nothing_can_be_created_is_refused_before_any_work() {
    // /proc refuses a new directory even to root: the probe finds it, nothing is left.
    if Path::new("/proc/self").exists() {
        let e = check_target(
            Path::new("/proc/ppc-probe-test/out"),
            Kind::Run,
            Policy::default(),
        )
        .unwrap_err();
        assert!(matches!(e, OutDirError::NotWritable { .. }), "{e}");
        assert!(e.to_string().contains("cannot be written"), "{e}");
        let e = check_flag_file("--stats", Path::new("/proc/stats.json")).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("--stats /proc/stats.json: cannot be written"),
            "{e}"
        );
    }
    // The probe leaves nothing behind where it succeeds.
    let tmp = tempfile::tempdir().unwrap();
    check_target(&tmp.path().join("a/b/out"), Kind::Run, Policy::default()).unwrap();
    assert!(names(tmp.path()).is_empty());
    check_flag_file("--stats", &tmp.path().join("stats.json")).unwrap();
    assert!(names(tmp.path()).is_empty());
    // A file target: a directory, a missing directory, a special file.
    let e = check_flag_file("--stats", tmp.path()).unwrap_err();
    assert!(e.to_string().contains("is a directory"), "{e}");
    let e = check_flag_file("--stats", &tmp.path().join("no/stats.json")).unwrap_err();
    assert!(e.to_string().contains("does not exist"), "{e}");
    let e = check_flag_file("--stats", Path::new("/dev/null")).unwrap_err();
    assert!(e.to_string().contains("not a regular file"), "{e}");
}
