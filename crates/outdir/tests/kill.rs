//! The kill test: this binary re-executes itself as a child that stages an output of a few
//! files (one of 1 MB) and commits it, and the child is aborted at every failpoint, then
//! SIGKILLed at random moments. After every kill (and the recovery that follows), the
//! target is entirely the old output or entirely the new one; foreign content replaced with
//! `force` is intact at the target or at `out.replaced-1`; after a following successful
//! publish no stale sibling remains. Every loop is bounded in count and in time.

use std::collections::BTreeMap;
use std::fs;
use std::io::Write as _;
use std::os::unix::process::ExitStatusExt as _;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use ppc_outdir::{
    COMMIT_AFTER_MARKER, COMMIT_AFTER_PUBLISH, COMMIT_ASIDE_STAGED, COMMIT_BEFORE_MARKER,
    COMMIT_BEFORE_PUBLISH, COMMIT_FALLBACK_BETWEEN, FAILPOINT_ENV, FAILPOINTS, Kind, MARKER_FILE,
    Policy, RECOVER_AFTER_RESTORE, Staging, read_marker, recover,
};

/// Set (to anything) in the child.
const CHILD_ENV: &str = "PPC_OUTDIR_KILL_CHILD";
/// A child that has not finished by then is a hang: killed, and the test fails.
const CHILD_TIMEOUT: Duration = Duration::from_secs(60);
/// The random-kill phase runs at least `RANDOM_MIN_ITERATIONS`, then stops after
/// `RANDOM_ITERATIONS` or `RANDOM_BUDGET`, whichever comes first.
const RANDOM_MIN_ITERATIONS: usize = 8;
const RANDOM_ITERATIONS: usize = 40;
const RANDOM_BUDGET: Duration = Duration::from_secs(3);

fn main() {
    if std::env::var_os(CHILD_ENV).is_some() {
        child();
        return;
    }
    let start = Instant::now();
    let root = tempfile::Builder::new()
        .prefix("ppc-outdir-kill-")
        .tempdir_in(env!("CARGO_TARGET_TMPDIR"))
        .expect("temporary directory");
    let full = failpoints(root.path());
    println!("kill: {} failpoint runs in {:.1?}", full, start.elapsed());
    let t = Instant::now();
    let (runs, killed, killed_old) = random_kills(root.path());
    println!(
        "kill: {runs} random-kill runs in {:.1?}: {killed} killed before the end ({killed_old} left the old output, {} the new one)",
        t.elapsed(),
        killed - killed_old
    );
    println!("kill: ok");
}

/// The output of generation `gen` (relative path -> bytes): the file set differs between
/// odd and even generations, so that a stale file of the old output would be seen.
fn files(gen_: u64) -> Arc<Files> {
    static MEMO: Mutex<BTreeMap<u64, Arc<Files>>> = Mutex::new(BTreeMap::new());
    let mut memo = MEMO.lock().unwrap();
    memo.entry(gen_)
        .or_insert_with(|| Arc::new(make_files(gen_)))
        .clone()
}

/// Relative path -> bytes.
type Files = BTreeMap<String, Vec<u8>>;

fn make_files(gen_: u64) -> Files {
    let mut m = BTreeMap::new();
    m.insert(
        "metrics.json".into(),
        format!("{{\"gen\": {gen_}}}\n").into_bytes(),
    );
    let mut traj = Vec::with_capacity(1 << 20);
    let mut i = 0u64;
    while traj.len() < 1 << 20 {
        writeln!(traj, "{gen_},{i},{}", (i * 7919 + gen_) % 100_003).unwrap();
        i += 1;
    }
    m.insert("trajectory.csv".into(), traj);
    if gen_.is_multiple_of(2) {
        m.insert(
            "plots/q.svg".into(),
            format!("<svg>{gen_}</svg>").into_bytes(),
        );
    } else {
        for k in 1..=3 {
            m.insert(
                format!("runs/{k:04}/metrics.json"),
                format!("{gen_}.{k}").into_bytes(),
            );
        }
    }
    m
}

/// Foreign content (a user's directory).
fn user_files() -> BTreeMap<String, Vec<u8>> {
    let mut m = BTreeMap::new();
    m.insert("thesis.tex".into(), b"\\begin{document}".to_vec());
    m.insert("data/raw.bin".into(), vec![7u8; 300_000]);
    m
}

/// Writes `files` under `dir`, in 64 KiB pieces (so that a kill can land mid-file).
fn write_files(dir: &Path, files: &BTreeMap<String, Vec<u8>>) {
    for (rel, bytes) in files {
        let p = dir.join(rel);
        fs::create_dir_all(p.parent().unwrap()).unwrap();
        let mut f = fs::File::create(&p).unwrap();
        for chunk in bytes.chunks(64 << 10) {
            f.write_all(chunk).unwrap();
        }
    }
}

/// Every file under `dir` (relative path -> bytes), directories ignored.
fn read_tree(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, Vec<u8>>) {
        for e in fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                walk(root, &p, out);
            } else {
                let rel = p.strip_prefix(root).unwrap().to_string_lossy().into_owned();
                out.insert(rel, fs::read(&p).unwrap());
            }
        }
    }
    let mut out = BTreeMap::new();
    walk(dir, dir, &mut out);
    out
}

/// The child: stage generation `gen` for the target and commit it.
fn child() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [target, gen_, fallback, force] = &args[..] else {
        panic!("child arguments: TARGET GEN FALLBACK FORCE, got {args:?}");
    };
    let gen_: u64 = gen_.parse().unwrap();
    let policy = Policy {
        force: force == "1",
    };
    let mut s = Staging::begin(Path::new(target), Kind::Run, policy).expect("begin");
    if fallback == "1" {
        s.use_rename_fallback();
    }
    write_files(s.path(), &files(gen_));
    s.commit(&format!("gen {gen_}"), true).expect("commit");
}

/// How a case publishes.
#[derive(Debug, Clone, Copy)]
struct Mode {
    fallback: bool,
    foreign: bool,
}

const MODES: [Mode; 4] = [
    Mode {
        fallback: false,
        foreign: false,
    },
    Mode {
        fallback: true,
        foreign: false,
    },
    Mode {
        fallback: false,
        foreign: true,
    },
    Mode {
        fallback: true,
        foreign: true,
    },
];

/// Spawns the child for generation `gen_`; `kill_after`: SIGKILL it after that long.
/// Returns its status and how long it ran.
fn run_child(
    target: &Path,
    gen_: u64,
    mode: Mode,
    failpoint: Option<&str>,
    kill_after: Option<Duration>,
) -> (ExitStatus, Duration) {
    let mut cmd = Command::new(std::env::current_exe().unwrap());
    cmd.env(CHILD_ENV, "1")
        .env_remove(FAILPOINT_ENV)
        .arg(target)
        .arg(gen_.to_string())
        .arg(if mode.fallback { "1" } else { "0" })
        .arg(if mode.foreign { "1" } else { "0" })
        .stdin(Stdio::null())
        .stdout(Stdio::null());
    if let Some(fp) = failpoint {
        cmd.env(FAILPOINT_ENV, fp);
    }
    let t = Instant::now();
    let mut child = cmd.spawn().expect("spawning the child");
    if let Some(d) = kill_after {
        std::thread::sleep(d);
        let _ = child.kill();
    }
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return (status, t.elapsed());
        }
        if t.elapsed() > CHILD_TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            panic!("the child hung for {CHILD_TIMEOUT:?} ({target:?}, {failpoint:?})");
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// What a target holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    /// The user's foreign files.
    User,
    /// Generation `n` of our output, whole.
    Gen(u64),
}

/// What `target` holds, if it is entirely one of the two states; `None` if missing; panics
/// if it is anything else (a mix, a partial output, a stale file).
fn observe(target: &Path, old: State, new: State) -> Option<State> {
    if !target.exists() {
        return None;
    }
    let mut tree = read_tree(target);
    let marker = tree.remove(MARKER_FILE);
    for s in [old, new] {
        match s {
            State::User if marker.is_none() && tree == user_files() => return Some(s),
            State::Gen(n) if tree == *files(n) => {
                let m = read_marker(target).expect("a whole output has a marker");
                assert!(m.complete && m.is(Kind::Run), "{m:?}");
                assert_eq!(m.summary, format!("gen {n}"), "{target:?}");
                return Some(s);
            }
            _ => {}
        }
    }
    panic!(
        "{target:?} is neither {old:?} nor {new:?}: files {:?}, marker {:?}",
        tree.keys().collect::<Vec<_>>(),
        marker.map(|m| String::from_utf8_lossy(&m).into_owned())
    );
}

/// The names beside the target in its parent, sorted.
fn siblings(target: &Path) -> Vec<String> {
    let mut v: Vec<String> = fs::read_dir(target.parent().unwrap())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The checks after a kill: immediately, the target is `old` or `new` (or, with the fallback,
/// missing); after the recovery, `old` or `new`, no hidden sibling left, the user's files
/// intact exactly once. Returns the state after recovery.
fn check_after_kill(target: &Path, old: State, new: State, mode: Mode) -> State {
    let now = observe(target, old, new);
    assert!(
        now.is_some() || mode.fallback,
        "{target:?} missing after a kill without the fallback"
    );
    let notes = recover(target).expect("recover");
    let after = observe(target, old, new)
        .unwrap_or_else(|| panic!("{target:?} still missing after recovery ({notes:?})"));
    if let Some(s) = now {
        assert_eq!(s, after, "recovery changed a whole target ({notes:?})");
    }
    let replaced = "out.replaced-1".to_string();
    let want: Vec<String> = if old == State::User && after != State::User {
        vec!["out".into(), replaced.clone()]
    } else {
        vec!["out".into()]
    };
    assert_eq!(siblings(target), want, "after recovery ({notes:?})");
    if want.len() == 2 {
        assert_eq!(read_tree(&target.with_file_name(replaced)), user_files());
    }
    after
}

/// A following successful publish by this process, then no stale sibling.
fn publish_and_check(target: &Path, gen_: u64, mode: Mode) {
    let before = siblings(target);
    let mut s = Staging::begin(target, Kind::Run, Policy { force: true }).unwrap();
    if mode.fallback {
        s.use_rename_fallback();
    }
    write_files(s.path(), &files(gen_));
    let done = s.commit(&format!("gen {gen_}"), true).unwrap();
    assert!(done.notes.is_empty(), "{:?}", done.notes);
    assert_eq!(
        observe(target, State::Gen(gen_), State::Gen(gen_)),
        Some(State::Gen(gen_))
    );
    let mut want = before;
    if !want.iter().any(|n| n == "out") {
        want.insert(0, "out".into());
    }
    if done.replaced.is_some() {
        want.push(format!("out.replaced-{}", want.len()));
    }
    assert_eq!(siblings(target), want);
}

/// A fresh case directory with `out` holding `old`.
fn setup(dir: &Path, mode: Mode, old_gen: u64) -> (PathBuf, State) {
    fs::create_dir_all(dir).unwrap();
    let target = dir.join("out");
    if mode.foreign {
        fs::create_dir(&target).unwrap();
        write_files(&target, &user_files());
        (target, State::User)
    } else {
        publish_and_check(&target, old_gen, mode);
        (target, State::Gen(old_gen))
    }
}

/// Aborts the child at every failpoint in every mode; checks the exact outcome of each.
/// Returns the number of child runs.
fn failpoints(root: &Path) -> usize {
    let mut reached = std::collections::BTreeSet::new();
    let mut runs = 0;
    for (m, mode) in MODES.into_iter().enumerate() {
        for (f, &fp) in FAILPOINTS.iter().enumerate() {
            let (target, old) = setup(&root.join(format!("fp-{m}-{f}")), mode, 0);
            let new = State::Gen(1);
            if fp == RECOVER_AFTER_RESTORE {
                // Leave a target missing with its content in `old`, for the child's recovery.
                let pre = Mode {
                    fallback: true,
                    ..mode
                };
                let (status, _) = run_child(&target, 1, pre, Some(COMMIT_FALLBACK_BETWEEN), None);
                runs += 1;
                assert_eq!(status.signal(), Some(6), "{status:?}");
                assert!(!target.exists());
            }
            let (status, _) = run_child(&target, 1, mode, Some(fp), None);
            runs += 1;
            let aborted = status.signal() == Some(6); // SIGABRT
            assert!(aborted || status.success(), "{fp} in {mode:?}: {status:?}");
            if aborted {
                reached.insert(fp);
            }
            let want = if !aborted {
                new
            } else {
                match fp {
                    COMMIT_BEFORE_MARKER
                    | COMMIT_AFTER_MARKER
                    | COMMIT_BEFORE_PUBLISH
                    | COMMIT_ASIDE_STAGED => old,
                    // Killed between the fallback renames (here, or before the recovery
                    // that restored the target): ours, the old output is put back;
                    // foreign, the new output was in `old` and the foreign content already
                    // aside, so the new one goes in.
                    COMMIT_FALLBACK_BETWEEN | RECOVER_AFTER_RESTORE if mode.foreign => new,
                    COMMIT_FALLBACK_BETWEEN | RECOVER_AFTER_RESTORE => old,
                    COMMIT_AFTER_PUBLISH => new,
                    other => panic!("unknown failpoint {other}"),
                }
            };
            let got = check_after_kill(&target, old, new, mode);
            assert_eq!(got, want, "{fp} in {mode:?}");
            publish_and_check(&target, 2, mode);
        }
    }
    let missing: Vec<&&str> = FAILPOINTS
        .iter()
        .filter(|f| !reached.contains(*f))
        .collect();
    assert!(missing.is_empty(), "failpoints never reached: {missing:?}");
    runs
}

/// splitmix64: a fixed-seed stream of kill moments.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
}

/// SIGKILLs the child at random moments of its run, in every mode, sometimes while it is
/// recovering what a previous kill left. Returns (runs, runs killed before they finished,
/// killed runs that left the old output).
fn random_kills(root: &Path) -> (usize, usize, usize) {
    let start = Instant::now();
    let mut rng = Rng(0x005e_ed0f_ca11_ab1e);
    // How long an uninterrupted child takes (an upper end for the kill moments).
    let (target, _) = setup(&root.join("measure"), MODES[0], 0);
    let (status, full) = run_child(&target, 1, MODES[0], None, None);
    assert!(status.success(), "{status:?}");
    let span = full.mul_f64(1.5).as_micros() as u64;
    let t = Instant::now();
    publish_and_check(&target, 2, MODES[0]);
    println!(
        "kill: one child run {full:.1?}, one publish {:.1?}",
        t.elapsed()
    );
    let t = Instant::now();
    let s = Staging::begin(&target, Kind::Run, Policy { force: true }).unwrap();
    write_files(s.path(), &files(3));
    let t1 = t.elapsed();
    s.commit("gen 3", true).unwrap();
    println!("kill: begin+write {t1:.1?} commit {:.1?}", t.elapsed() - t1);
    let (mut runs, mut killed, mut killed_old) = (0, 0, 0);
    for i in 0..RANDOM_ITERATIONS {
        if i >= RANDOM_MIN_ITERATIONS && start.elapsed() > RANDOM_BUDGET {
            break;
        }
        let mode = MODES[i % MODES.len()];
        let (target, old) = setup(&root.join(format!("rand-{i}")), mode, 10);
        if mode.fallback && (i / MODES.len()) % 2 == 1 {
            // A previous run killed between the fallback renames: the next child recovers
            // first, and may be killed while doing so.
            let (status, _) = run_child(&target, 11, mode, Some(COMMIT_FALLBACK_BETWEEN), None);
            assert_eq!(status.signal(), Some(6), "{status:?}");
        }
        // The first kill lands before the child can have done anything.
        let after = match i {
            0 => Duration::ZERO,
            _ => Duration::from_micros(rng.next() % span.max(1)),
        };
        let (status, _) = run_child(&target, 11, mode, None, Some(after));
        runs += 1;
        if status.signal() == Some(9) {
            killed += 1;
        } else {
            assert!(status.success(), "{status:?}");
        }
        let got = check_after_kill(&target, old, State::Gen(11), mode);
        if status.success() {
            assert_eq!(got, State::Gen(11));
        } else if got == old {
            killed_old += 1;
        }
        publish_and_check(&target, 12, mode);
    }
    assert!(killed >= 1, "no run was killed before it finished");
    (runs, killed, killed_old)
}
