//! The C and C++ examples, compiled with the system's compilers against the library (built
//! by the test with `cargo build -p ppc-capi --lib`: `target/<profile>/libppc_capi.{a,so}`)
//! and the committed header,
//! run, and compared with the trajectory that `ppc run` writes for the same scenario
//! (`ppc_sim::run_into`, the function behind `ppc run`).
//!
//! - `examples/paper_loop.c`: the paper's whole loop in C (the two-link plant in closed form,
//!   RK4, the 8 ms delays as ring buffers) around the C API's controller and observer built
//!   from plain parameters. Its plant is C's compile of the Rust formulas in the same order,
//!   with `-ffp-contract=off` (no fused multiply-add) and the same libm, so it agrees with
//!   `ppc run` to the last bit here; the test allows a relative 1e-9 of each column's range
//!   so that a C compiler or libm that rounds one `sin` differently (an ulp, fed back through
//!   the stable closed loop) does not fail it, and prints whether it was bit-identical.
//! - `examples/ppc_ros2_control.cpp`: a ros2_control-shaped controller class built from the
//!   scenario file, replaying `trajectory.csv` (every step recorded): the same controller fed
//!   the same numbers must give the recorded commands bit for bit (asserted exactly).
//!
//! Without a C compiler the tests print a visible SKIPPED line (`PPC_REQUIRE_CC=1` makes that a
//! failure, as in CI).

use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

const MANIFEST: &str = env!("CARGO_MANIFEST_DIR");

/// The native libraries a Rust static library needs on Linux (`rustc --print
/// native-static-libs`).
const NATIVE_LIBS: [&str; 7] = [
    "-lgcc_s",
    "-lutil",
    "-lrt",
    "-lpthread",
    "-lm",
    "-ldl",
    "-lc",
];

fn skip(why: &str) {
    if std::env::var_os("PPC_REQUIRE_CC").is_some_and(|v| v == "1") {
        panic!("PPC_REQUIRE_CC=1 but {why}");
    }
    let _ = writeln!(std::io::stderr(), "SKIPPED: {why}");
}

fn repo() -> PathBuf {
    Path::new(MANIFEST).join("../..")
}

/// `target/<profile>/`: the test executable is `target/<profile>/deps/c_programs-HASH`.
fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test's path");
    exe.parent()
        .and_then(Path::parent)
        .expect("target/<profile>/deps/<test>")
        .to_path_buf()
}

/// The compiler of `var` (`CC`, `CXX`) or `default`, if it runs.
fn compiler(var: &str, default: &str) -> Option<String> {
    let cc = std::env::var(var).unwrap_or_else(|_| default.to_string());
    let ok = Command::new(&cc)
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    ok.then_some(cc)
}

/// Compiles `source` into `exe` with `flags`, linking `link` (the library and its needs).
fn compile(cc: &str, source: &Path, exe: &Path, flags: &[&str], link: &[String]) {
    let include = Path::new(MANIFEST).join("include");
    let out = Command::new(cc)
        .args(flags)
        .arg("-I")
        .arg(&include)
        .arg(source)
        .args(link)
        .arg("-o")
        .arg(exe)
        .output()
        .unwrap_or_else(|e| panic!("running {cc}: {e}"));
    assert!(
        out.status.success(),
        "{cc} {} failed:\n{}",
        source.display(),
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `target/<profile>/` after `cargo build -p ppc-capi --lib` in this test's profile: `cargo
/// test` builds the library as an rlib only, so the static and shared libraries are built
/// here, once per test binary (cargo's lock is free while tests run), and are never stale.
fn built_library() -> PathBuf {
    static BUILT: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    BUILT
        .get_or_init(|| {
            let dir = profile_dir();
            let target = dir.parent().expect("target/<profile>").to_path_buf();
            let profile = dir.file_name().unwrap().to_string_lossy().into_owned();
            let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
            let mut cmd = Command::new(cargo);
            cmd.args([
                "build",
                "--quiet",
                "-p",
                "ppc-capi",
                "--lib",
                "--target-dir",
            ])
            .arg(&target)
            .current_dir(repo());
            match profile.as_str() {
                "debug" => {}
                "release" => {
                    cmd.arg("--release");
                }
                other => {
                    cmd.args(["--profile", other]);
                }
            }
            let out = cmd
                .output()
                .map_err(|e| format!("running cargo build: {e}"))?;
            if !out.status.success() {
                return Err(format!(
                    "cargo build -p ppc-capi --lib failed:\n{}",
                    String::from_utf8_lossy(&out.stderr)
                ));
            }
            Ok(dir)
        })
        .clone()
        .unwrap_or_else(|e| panic!("{e}"))
}

/// The static library, with the native libraries it needs.
fn static_link() -> Option<Vec<String>> {
    let lib = built_library().join("libppc_capi.a");
    if !lib.is_file() {
        skip(&format!("{} was not built", lib.display()));
        return None;
    }
    let mut v = vec![lib.display().to_string()];
    v.extend(NATIVE_LIBS.iter().map(|s| s.to_string()));
    Some(v)
}

fn run(exe: &Path, args: &[&str]) -> String {
    let out = Command::new(exe)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("running {}: {e}", exe.display()));
    assert!(
        out.status.success(),
        "{} {args:?} failed ({}):\n{}{}",
        exe.display(),
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// A CSV of numbers by column name (every column of every row parsed as `f64`).
struct Table {
    columns: BTreeMap<String, Vec<f64>>,
    rows: usize,
}

impl Table {
    fn read(path: &Path) -> Table {
        let text = std::fs::read_to_string(path)
            .unwrap_or_else(|e| panic!("reading {}: {e}", path.display()));
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().expect("a header").split(',').collect();
        let mut cols: Vec<Vec<f64>> = vec![Vec::new(); header.len()];
        let mut rows = 0;
        for (r, line) in lines.enumerate() {
            let cells: Vec<&str> = line.split(',').collect();
            assert_eq!(cells.len(), header.len(), "{} row {r}", path.display());
            for (c, cell) in cells.iter().enumerate() {
                cols[c].push(cell.parse().unwrap_or_else(|e| {
                    panic!(
                        "{} row {r} column {}: {cell:?}: {e}",
                        path.display(),
                        header[c]
                    )
                }));
            }
            rows += 1;
        }
        Table {
            columns: header.iter().map(|h| h.to_string()).zip(cols).collect(),
            rows,
        }
    }

    fn col(&self, name: &str) -> &[f64] {
        self.columns
            .get(name)
            .unwrap_or_else(|| panic!("no column {name}"))
    }
}

/// `ppc run`'s trajectory.csv for `scenarios/paper/delay1.toml` with `set` (written once per
/// set of overrides into a directory kept for the test binary's life).
fn reference(set: &[&str]) -> PathBuf {
    static DIRS: OnceLock<std::sync::Mutex<BTreeMap<String, PathBuf>>> = OnceLock::new();
    static ROOT: OnceLock<tempfile::TempDir> = OnceLock::new();
    let root = ROOT.get_or_init(|| tempfile::tempdir().unwrap());
    let dirs = DIRS.get_or_init(Default::default);
    let key = set.join(" ");
    let mut dirs = dirs.lock().unwrap();
    if let Some(d) = dirs.get(&key) {
        return d.join("trajectory.csv");
    }
    let dir = root.path().join(format!("ref-{}", dirs.len()));
    std::fs::create_dir_all(&dir).unwrap();
    let set: Vec<String> = set.iter().map(|s| s.to_string()).collect();
    let source = ppc_sim::Source::from_file(&repo().join("scenarios/paper/delay1.toml"))
        .unwrap()
        .with_overrides(&set);
    let cfg = ppc_sim::Config::load(&source).unwrap();
    let run = ppc_sim::run_into(&dir, &cfg, &mut [], None).unwrap();
    assert_eq!(run.metrics.status, ppc_sim::RunStatus::Completed);
    dirs.insert(key, dir.clone());
    dir.join("trajectory.csv")
}

/// Compares the C loop's columns with `ppc run`'s over the C loop's rows (matched by `t`):
/// returns the largest difference relative to each column's range, and whether every value
/// was bit-identical.
fn compare_loop(c: &Table, reference: &Table) -> (f64, bool) {
    let t_ref = reference.col("t");
    let t_c = c.col("t");
    assert!(c.rows > 0 && c.rows <= reference.rows);
    let mut worst: f64 = 0.0;
    let mut identical = true;
    for name in [
        "q_1", "q_2", "qdot_1", "qdot_2", "u_1", "u_2", "f_1", "f_2", "d_hat_1", "d_hat_2",
    ] {
        let (a, b) = (c.col(name), reference.col(name));
        let range = b.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(1e-300);
        for r in 0..c.rows {
            assert_eq!(t_c[r].to_bits(), t_ref[r].to_bits(), "row {r}: t");
            identical &= a[r].to_bits() == b[r].to_bits();
            let rel = (a[r] - b[r]).abs() / range;
            assert!(
                rel <= 1e-9,
                "{name} at t = {}: C {} vs ppc run {} (difference {:e} of the column's range {range})",
                t_c[r],
                a[r],
                b[r],
                rel
            );
            worst = worst.max(rel);
        }
    }
    (worst, identical)
}

#[test]
fn the_c_paper_loop_matches_ppc_run() {
    let Some(cc) = compiler("CC", "cc") else {
        return skip("no C compiler (cc; set CC) to build examples/paper_loop.c");
    };
    let Some(link) = static_link() else { return };
    let dir = tempfile::tempdir().unwrap();
    let exe = dir.path().join("paper_loop");
    compile(
        &cc,
        &Path::new(MANIFEST).join("examples/paper_loop.c"),
        &exe,
        &[
            "-std=c11",
            "-O2",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
            "-ffp-contract=off",
        ],
        &link,
    );
    let out = dir.path().join("c.csv");
    let stdout = run(&exe, &[out.to_str().unwrap()]);
    assert!(stdout.contains("100000 steps"), "{stdout}");
    let c = Table::read(&out);
    let r = Table::read(&reference(&[]));
    assert_eq!(
        c.rows, r.rows,
        "the C loop records every 10 steps as ppc run"
    );
    let (worst, identical) = compare_loop(&c, &r);
    let _ = writeln!(
        std::io::stderr(),
        "C paper loop vs ppc run over 10 s: largest difference {worst:e} of a column's range; bit-identical: {identical}"
    );
}

#[test]
fn the_c_paper_loop_runs_on_the_shared_library() {
    let Some(cc) = compiler("CC", "cc") else {
        return skip("no C compiler (cc; set CC) to build examples/paper_loop.c");
    };
    let lib_dir = built_library();
    if !lib_dir.join("libppc_capi.so").is_file() {
        return skip("libppc_capi.so was not built");
    }
    let dir = tempfile::tempdir().unwrap();
    let exe = dir.path().join("paper_loop_so");
    let link = vec![
        format!("-L{}", lib_dir.display()),
        format!("-Wl,-rpath,{}", lib_dir.display()),
        "-lppc_capi".to_string(),
        "-lm".to_string(),
    ];
    compile(
        &cc,
        &Path::new(MANIFEST).join("examples/paper_loop.c"),
        &exe,
        &[
            "-std=c11",
            "-O2",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-ffp-contract=off",
        ],
        &link,
    );
    let out = dir.path().join("c.csv");
    let stdout = run(&exe, &[out.to_str().unwrap(), "0.5"]);
    assert!(stdout.contains("5000 steps"), "{stdout}");
    let c = Table::read(&out);
    assert_eq!(c.rows, 501);
    compare_loop(&c, &Table::read(&reference(&[])));
}

#[test]
fn the_cpp_ros2_control_controller_replays_ppc_run_bit_for_bit() {
    let Some(cxx) = compiler("CXX", "c++") else {
        return skip("no C++ compiler (c++; set CXX) to build examples/ppc_ros2_control.cpp");
    };
    let Some(link) = static_link() else { return };
    let dir = tempfile::tempdir().unwrap();
    let exe = dir.path().join("ppc_ros2_control");
    compile(
        &cxx,
        &Path::new(MANIFEST).join("examples/ppc_ros2_control.cpp"),
        &exe,
        &[
            "-std=c++17",
            "-O2",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-pedantic",
        ],
        &link,
    );
    let set = ["sim.t_end=1", "sim.record_every=1"];
    let trajectory = reference(&set);
    let scenario = repo().join("scenarios/paper/delay1.toml");
    let out = dir.path().join("u.csv");
    let mut args = vec![
        scenario.to_str().unwrap(),
        trajectory.to_str().unwrap(),
        out.to_str().unwrap(),
    ];
    args.extend(set);
    let stdout = run(&exe, &args);
    assert!(stdout.contains("10001 updates of 2 joints"), "{stdout}");
    let cpp = Table::read(&out);
    let r = Table::read(&trajectory);
    assert_eq!(cpp.rows, r.rows);
    let t = r.col("t");
    for name in ["t", "u_1", "u_2"] {
        let (a, b) = (cpp.col(name), r.col(name));
        for k in 0..r.rows {
            assert_eq!(
                a[k].to_bits(),
                b[k].to_bits(),
                "{name} at row {k} (t = {}): C++ {} vs ppc run {}",
                t[k],
                a[k],
                b[k]
            );
        }
    }
    // Not a trivial replay: the command moves.
    let u1 = r.col("u_1");
    assert!(u1.iter().fold(0.0f64, |m, x| m.max(x.abs())) > 0.5);
}

/// The C example of the README's `## C` section compiles (C11, warnings as errors) and runs
/// from the repository's root without an error.
#[test]
fn the_readme_c_example_compiles_and_runs() {
    let Some(cc) = compiler("CC", "cc") else {
        return skip("no C compiler (cc; set CC) to build the README's example");
    };
    let Some(link) = static_link() else { return };
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let section = readme
        .split("\n## C\n")
        .nth(1)
        .expect("the README has a `## C` section");
    let code = section
        .split("```c\n")
        .nth(1)
        .and_then(|s| s.split("\n```").next())
        .expect("a ```c block in the `## C` section");
    let dir = tempfile::tempdir().unwrap();
    let source = dir.path().join("readme.c");
    std::fs::write(&source, code).unwrap();
    let exe = dir.path().join("readme");
    compile(
        &cc,
        &source,
        &exe,
        &["-std=c11", "-O2", "-Wall", "-Wextra", "-Werror"],
        &link,
    );
    let out = Command::new(&exe).current_dir(repo()).output().unwrap();
    assert!(
        out.status.success() && out.stderr.is_empty(),
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}
