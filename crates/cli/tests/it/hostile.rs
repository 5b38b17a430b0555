//! A corpus of malformed input, run end to end against the binary, one test per class of
//! defect: each case must exit with code 2, name the key, argument or path at fault in a
//! bounded message, and leave the working directory exactly as it was (nothing written, an
//! existing directory untouched).

use crate::common;
use common::{paper, ppc, repo, snapshot, text};

/// One malformed input: files to create in a fresh directory, the `ppc` arguments, and what
/// stderr must contain.
struct Case<'a> {
    what: &'a str,
    files: Vec<(&'a str, Vec<u8>)>,
    args: Vec<String>,
    needles: Vec<&'a str>,
}

fn case<'a>(
    what: &'a str,
    files: &[(&'a str, &str)],
    args: &[&str],
    needles: &[&'a str],
) -> Case<'a> {
    Case {
        what,
        files: files
            .iter()
            .map(|(n, t)| (*n, t.as_bytes().to_vec()))
            .collect(),
        args: args.iter().map(|a| a.to_string()).collect(),
        needles: needles.to_vec(),
    }
}

/// Runs every case and checks exit code 2, the needles, a bounded stderr, and an unchanged
/// directory. An existing run directory `old/` (a previous run's files) is present in every
/// case, so that a case writing into it would be seen.
fn refused(cases: &[Case<'_>]) {
    for c in cases {
        let tmp = tempfile::tempdir().unwrap();
        let old = tmp.path().join("old");
        std::fs::create_dir(&old).unwrap();
        std::fs::write(old.join("metrics.json"), b"{\"old\": true}\n").unwrap();
        std::fs::write(
            old.join("scenario.toml"),
            b"# the user's own file, with comments\n",
        )
        .unwrap();
        for (name, bytes) in &c.files {
            std::fs::write(tmp.path().join(name), bytes).unwrap();
        }
        let before = snapshot(tmp.path());
        let args: Vec<&str> = c.args.iter().map(String::as_str).collect();
        let o = ppc(&args, tmp.path());
        let err = text(&o.stderr);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{}: expected exit 2, got {:?}\nstdout: {}\nstderr: {err}",
            c.what,
            o.status.code(),
            text(&o.stdout)
        );
        for n in &c.needles {
            assert!(err.contains(n), "{}: stderr lacks {n:?}:\n{err}", c.what);
        }
        assert!(
            err.len() < 20_000,
            "{}: {} bytes of stderr: messages must bound what they echo",
            c.what,
            err.len()
        );
        assert!(!err.contains("panicked"), "{}: {err}", c.what);
        assert_eq!(
            snapshot(tmp.path()),
            before,
            "{}: the directory changed (bad input must write nothing)",
            c.what
        );
    }
}

#[test]
fn class1_names_that_would_leave_the_output_root() {
    let long = format!("name = \"{}\"\n", "a".repeat(300));
    let mut cases = Vec::new();
    for (what, body) in [
        ("name ..", "name = \"..\"\n"),
        ("name .", "name = \".\"\n"),
        ("name with a slash", "name = \"a/b\"\n"),
        ("name escaping upwards", "name = \"../../x\"\n"),
        ("absolute name", "name = \"/tmp/x\"\n"),
        ("empty name", "name = \"\"\n"),
        ("name like an option", "name = \"-rf\"\n"),
        ("hidden name", "name = \".hidden\"\n"),
        ("name with a space", "name = \"my run\"\n"),
        ("non-ASCII name", "name = \"r\u{e9}sultat\"\n"),
        ("name with a NUL", "name = \"a\\u0000b\"\n"),
        ("300-character name", long.as_str()),
    ] {
        cases.push(Case {
            what,
            files: vec![("s.toml", body.as_bytes().to_vec())],
            args: vec!["run".into(), "s.toml".into(), "--no-plots".into()],
            needles: vec!["name", "fix:"],
        });
    }
    // The same names given with --set, and through ppc check.
    cases.push(case(
        "--set name=..",
        &[],
        &["run", &paper("delay1"), "--set", "name=.."],
        &["name", "(set by --set)"],
    ));
    cases.push(case(
        "check, name ..",
        &[("s.toml", "name = \"..\"\n")],
        &["check", "s.toml"],
        &["name"],
    ));
    // A sweep's name names runs/sweep-<name>.
    let sweep = format!("base = \"{}\"\nname = \"../x\"\n", paper("delay1"));
    cases.push(case(
        "sweep name",
        &[("w.toml", sweep.as_str())],
        &["sweep", "w.toml"],
        &["name", "cannot name the output directory", "fix:"],
    ));
    refused(&cases);
}

#[test]
fn class3_finite_input_that_would_become_nan() {
    let sine = |table: &str, f: &str, a: &str| {
        format!(
            "[{table}]\nkind = \"sine\"\noffset = 0.01\namplitude = {a}\nfrequency_hz = {f}\n{}",
            if table == "delay.input" {
                "bound = 0.03\n"
            } else {
                ""
            }
        )
    };
    let s1 = sine("delay.input", "1e308", "1e-310");
    let s2 = sine("delay.state", "1e308", "1e-310");
    let s3 = sine("delay.state", "4000.0", "1e-300");
    cases_run(&[
        (
            "input-delay frequency 1e308",
            s1.as_str(),
            &["delay.input.frequency_hz", "Nyquist"][..],
        ),
        (
            "state-delay frequency 1e308",
            s2.as_str(),
            &["delay.state.frequency_hz", "Nyquist"],
        ),
        (
            "state-delay frequency near Nyquist, tiny amplitude",
            s3.as_str(),
            &[] as &[&str],
        ),
        (
            "disturbance frequency 1e308",
            "[disturbance]\nfrequency_hz = [1e308, 0.0]\n",
            &["disturbance.frequency_hz[1]", "Nyquist"],
        ),
        (
            "reference frequency 1e308",
            "[reference]\nfrequency_hz = [0.1, 1e308]\n",
            &["reference.frequency_hz[2]", "Nyquist"],
        ),
        (
            "reference second derivative overflows",
            "[reference]\namplitude = [1e300, 0.1]\nfrequency_hz = [4000.0, 0.1]\n",
            &["reference.frequency_hz[1]", "overflow"],
        ),
        (
            "funnel rate that overflows lambda(-tau_s)",
            "[delay.state]\nkind = \"constant\"\noffset = 0.01\n[controller]\nposition_funnel = { rate = 1e308 }\n",
            &["controller.position_funnel.rate", "overflows"],
        ),
        (
            "nan in a list",
            "[initial]\nq = [nan, 0.0]\n",
            &["initial.q[1]", "finite"],
        ),
        (
            "inf gain",
            "[controller]\nk_velocity = [inf, 10.0]\n",
            &["controller.k_velocity[1]", "finite"],
        ),
        (
            "a clamp at 1 (no bound on the command)",
            "[controller]\non_violation = \"clamp\"\nclamp_at = 1.0\n",
            &[
                "controller.clamp_at = 1",
                "strictly between 0 and 1",
                "use e.g. clamp_at = 0.94",
            ],
        ),
        (
            "nan clamp",
            "[controller]\non_violation = \"clamp\"\nclamp_at = nan\n",
            &["controller.clamp_at = NaN", "strictly between 0 and 1"],
        ),
        (
            "nan noise",
            "[noise]\nposition_std = nan\n",
            &["noise.position_std", "finite"],
        ),
        (
            "nan delay bound",
            "[delay.input]\nkind = \"constant\"\noffset = 0.01\nbound = nan\n",
            &["delay.input.bound"],
        ),
    ]);
    // `ppc dynamics` refuses a state at which a result overflows, naming the argument.
    let cases = vec![
        case(
            "dynamics qd overflow",
            &[],
            &["dynamics", "two_link", "--q", "0,1", "--qd", "1e200,1e200"],
            &["--qd", "overflow"],
        ),
        case(
            "dynamics tau overflow",
            &[],
            &[
                "dynamics",
                "panda",
                "--q",
                "0,0,0,-1.5,0,1.5,0",
                "--qd",
                "0,0,0,0,0,0,0",
                "--tau",
                "1e308,1e308,1e308,1e308,1e308,1e308,1e308",
            ],
            &["--tau", "overflow"],
        ),
        case(
            "dynamics nan argument",
            &[],
            &["dynamics", "two_link", "--q", "nan,0", "--qd", "0,0"],
            &["--q", "finite"],
        ),
    ];
    refused(&cases);
}

/// `ppc run s.toml --no-plots` on each scenario text; empty needles: the case must simply be
/// refused or run without a NaN (the near-Nyquist case is legal input).
fn cases_run(list: &[(&str, &str, &[&str])]) {
    let mut refusals = Vec::new();
    for (what, body, needles) in list {
        if needles.is_empty() {
            let tmp = tempfile::tempdir().unwrap();
            std::fs::write(tmp.path().join("s.toml"), body).unwrap();
            let o = ppc(
                &[
                    "run",
                    "s.toml",
                    "--no-plots",
                    "--out",
                    "o",
                    "--set",
                    "sim.t_end=0.05",
                ],
                tmp.path(),
            );
            let out = text(&o.stdout) + &text(&o.stderr);
            assert!(
                !out.contains("NaN") && !out.contains("panicked"),
                "{what}: {out}"
            );
            if o.status.success() {
                let m = std::fs::read_to_string(tmp.path().join("o/metrics.json")).unwrap();
                let csv = std::fs::read_to_string(tmp.path().join("o/trajectory.csv")).unwrap();
                assert!(!m.contains("null,") || !m.contains("NaN"), "{what}: {m}");
                assert!(
                    !csv.contains("NaN") && !csv.contains("inf"),
                    "{what}: NaN in trajectory.csv"
                );
            } else {
                assert_eq!(o.status.code(), Some(2), "{what}: {out}");
            }
            continue;
        }
        refusals.push(Case {
            what,
            files: vec![("s.toml", body.as_bytes().to_vec())],
            args: vec!["run".into(), "s.toml".into(), "--no-plots".into()],
            needles: needles.to_vec(),
        });
    }
    refused(&refusals);
}

#[test]
fn class4_sizes_bound_what_they_claim() {
    let huge_list = format!("[initial]\nq = [{}]\n", vec!["0.0"; 200_000].join(", "));
    let big = "# padding\n".repeat(120_000);
    let long_set = format!("controller.k_position=[{}]", vec!["1.0"; 20_000].join(","));
    let mut cases = vec![
        case(
            "trajectory beyond the disk limit",
            &[],
            &[
                "run",
                &paper("delay1"),
                "--set",
                "sim.t_end=850",
                "--set",
                "sim.record_every=1",
            ],
            &["sim.record_every", "GiB", "limit"],
        ),
        case(
            "a run of many minutes",
            &[],
            &[
                "run",
                &paper("delay1"),
                "--set",
                "sim.t_end=1e5",
                "--set",
                "sim.record_every=1000000",
            ],
            &["sim.t_end", "limit"],
        ),
        case(
            "/dev/zero",
            &[],
            &["check", "/dev/zero"],
            &["/dev/zero", "not a regular file"],
        ),
        case(
            "a directory as the scenario",
            &[],
            &["check", "."],
            &["directory"],
        ),
        case(
            "a scenario file over the size limit",
            &[("big.toml", big.as_str())],
            &["check", "big.toml"],
            &["big.toml", "limit"],
        ),
        case(
            "a huge list is not echoed whole",
            &[("l.toml", huge_list.as_str())],
            &["check", "l.toml"],
            &["initial.q", "200000 entries"],
        ),
        case(
            "a --set over the size limit",
            &[],
            &["check", &paper("delay1"), "--set", &long_set],
            &["--set", "limit"],
        ),
        case(
            "a sweep file that is a device",
            &[],
            &["sweep", "/dev/zero"],
            &["/dev/zero", "not a regular file"],
        ),
    ];
    // A FIFO would block a reader forever: refused before it is opened.
    let tmp = tempfile::tempdir().unwrap();
    let fifo = tmp.path().join("fifo.toml");
    ppc_testkit::mkfifo(&fifo).unwrap();
    let o = ppc(&["check", fifo.to_str().unwrap()], tmp.path());
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("not a regular file"));
    cases.push(case(
        "huge history",
        &[],
        &[
            "run",
            &paper("delay1"),
            "--set",
            "sim.dt=1e-6",
            "--set",
            "sim.t_end=1",
            "--set",
            "delay.state.offset=200",
        ],
        &["MiB", "limit"],
    ));
    refused(&cases);
}

#[test]
fn class5_run_counts_never_panic() {
    let base = paper("delay1");
    let huge = format!(
        "base = \"{base}\"\n[[axis]]\nkey = \"sim.t_end\"\nrange = {{ start = 1.0, stop = 2.0, count = 9223372036854775807 }}\n"
    );
    let axis = |k: &str| {
        format!("[[axis]]\nkey = \"{k}\"\nrange = {{ start = 0, stop = 65535, step = 1 }}\n")
    };
    let five = format!(
        "base = \"{base}\"\n{}{}{}{}{}",
        axis("noise.seed"),
        axis("sim.record_every"),
        axis("observer.alpha1"),
        axis("observer.alpha2"),
        axis("observer.alpha3")
    );
    let span = format!(
        "base = \"{base}\"\n[[axis]]\nkey = \"noise.seed\"\nrange = {{ start = -9223372036854775808, stop = 9223372036854775807, step = 1 }}\n"
    );
    refused(&[
        case(
            "count = i64::MAX with --force",
            &[("w.toml", huge.as_str())],
            &["sweep", "w.toml", "--force"],
            &["range.count", "limit"],
        ),
        case(
            "five 65536-value axes",
            &[("w.toml", five.as_str())],
            &["sweep", "w.toml"],
            &["1208925819614629174706176 runs"],
        ),
        case(
            "five 65536-value axes with --force",
            &[("w.toml", five.as_str())],
            &["sweep", "w.toml", "--force"],
            &["1208925819614629174706176 runs", "split the sweep"],
        ),
        case(
            "an integer range over all of i64",
            &[("w.toml", span.as_str())],
            &["sweep", "w.toml", "--force"],
            &["values per range"],
        ),
    ]);
}

#[test]
fn class6_partial_tables_take_the_papers_values() {
    // Accepted, with the omitted keys filled in from the paper's values.
    let tmp = tempfile::tempdir().unwrap();
    for (body, key, expect) in [
        (
            "[reference]\namplitude = [0.1, 0.2]\n",
            "reference.frequency_hz",
            "[0.1, 0.1]",
        ),
        (
            "[reference]\namplitude = [0.1, 0.2]\n",
            "reference.amplitude",
            "[0.1, 0.2]",
        ),
        ("[disturbance]\n", "disturbance.offset", "[0.0, 0.2]"),
        (
            "[disturbance]\n",
            "disturbance.amplitude",
            "[0.5235987755982988, 0.0]",
        ),
        (
            "[controller]\nposition_funnel = { start = 3.0 }\n",
            "controller.position_funnel",
            "{ end = 0.05, rate = 3.0, start = 3.0 }",
        ),
        (
            "[controller]\nvelocity_funnel = { rate = 1.0 }\n",
            "controller.velocity_funnel",
            "{ end = 2.0, rate = 1.0, start = 4.0 }",
        ),
    ] {
        std::fs::write(tmp.path().join("p.toml"), body).unwrap();
        let o = ppc(&["check", "p.toml"], tmp.path());
        assert!(o.status.success(), "{body}: {}", text(&o.stderr));
        let resolved: toml::Table = text(&o.stdout).parse().unwrap();
        let (table, leaf) = key.split_once('.').unwrap();
        let value = &resolved[table][leaf];
        let shown = ppc_sweep::toml_text(value);
        assert_eq!(shown, expect, "{body}: {key}");
    }
    // On a robot with other than two joints, an omitted per-joint key says that its default
    // is the paper's two-joint value, with a fix.
    refused(&[case(
        "partial reference on a 3-joint robot",
        &[(
            "p.toml",
            "[robot]\nkind = \"planar3\"\n[initial]\nq = [0.0, 0.0, 0.0]\n[reference]\namplitude = [0.1, 0.1, 0.1]\n",
        )],
        &["check", "p.toml"],
        &[
            "reference.frequency_hz",
            "is not given",
            "paper's value",
            "fix:",
        ],
    )]);
}

#[test]
fn class7_a_non_physical_plant_is_refused() {
    refused(&[
        case(
            "literal inertia, tiny masses on long links",
            &[(
                "s.toml",
                "[robot]\ninertia = \"literal\"\nmass = [0.01, 0.01]\nlength = [3.0, 3.0]\nlink_inertia = [0.001, 0.001]\n",
            )],
            &["run", "s.toml"],
            &["robot", "not positive definite"],
        ),
        case(
            "a non-physical nominal model",
            &[(
                "s.toml",
                "[nominal]\ninertia = \"literal\"\nmass = [0.01, 0.01]\nlength = [3.0, 3.0]\nlink_inertia = [0.001, 0.001]\n",
            )],
            &["run", "s.toml"],
            &["nominal", "not positive definite"],
        ),
    ]);
}

#[test]
fn class8_messages_point_at_the_users_key() {
    let mut invalid_utf8 = b"name = \"ok\"\n# caf".to_vec();
    invalid_utf8.push(0xE9);
    invalid_utf8.extend_from_slice(b"\n");
    let mut cases = vec![
        case(
            "serde wording",
            &[("s.toml", "robot = 5\n")],
            &["check", "s.toml"],
            &["robot", "a table", "fix:"],
        ),
        case(
            "wrong scalar type",
            &[("s.toml", "[sim]\nrecord_every = 2.5\n")],
            &["check", "s.toml"],
            &["sim.record_every", "whole number"],
        ),
        case(
            "unknown table header",
            &[("s.toml", "[robto]\nkind = \"two_link\"\n")],
            &["check", "s.toml"],
            &["robto", "line 1", "did you mean `robot`"],
        ),
        case(
            "unknown --set table",
            &[],
            &["check", &paper("delay1"), "--set", "contoller.kind=ppc"],
            &["contoller", "(set by --set)"],
        ),
        case(
            "--set with a second line",
            &[],
            &["check", &paper("delay1"), "--set", "sim.t_end=5\nsim.dt=1"],
            &["--set", "one KEY=VALUE"],
        ),
        case(
            "--set with text after the value",
            &[],
            &["check", &paper("delay1"), "--set", "sim.t_end=5, x = 1"],
            &["--set"],
        ),
        case(
            "t_end below one step",
            &[],
            &["check", &paper("delay1"), "--set", "sim.t_end=5e-5"],
            &["sim.t_end", "shorter than one plant step"],
        ),
        case(
            "robot errors are not repeated as nominal",
            &[("s.toml", "[robot]\nmass = [-1.0, 0.5]\n")],
            &["check", "s.toml"],
            &["robot.mass[1]"],
        ),
        case(
            "delay cause, not an internal name",
            &[(
                "s.toml",
                "[delay.state]\nkind = \"sine\"\noffset = 0.01\namplitude = 0.001\nfrequency_hz = nan\n",
            )],
            &["check", "s.toml"],
            &["delay.state.frequency_hz"],
        ),
        case(
            "sweep numbers are short",
            &[(
                "w.toml",
                &format!(
                    "base = \"{}\"\n[[axis]]\nkey = \"sim.t_end\"\nrange = {{ start = 1e300, stop = 1.0, step = 1.0 }}\n",
                    paper("delay1")
                ),
            )],
            &["sweep", "w.toml"],
            &["1e300"],
        ),
    ];
    cases.push(Case {
        what: "invalid UTF-8 has a position",
        files: vec![("s.toml", invalid_utf8)],
        args: vec!["check".into(), "s.toml".into()],
        needles: vec!["s.toml:2:", "UTF-8"],
    });
    refused(&cases);
    // The robot's error appears once, not again as nominal.*.
    let tmp = tempfile::tempdir().unwrap();
    std::fs::write(tmp.path().join("s.toml"), "[robot]\nmass = [-1.0, 0.5]\n").unwrap();
    let err = text(&ppc(&["check", "s.toml"], tmp.path()).stderr);
    assert!(!err.contains("nominal"), "{err}");
    assert!(!err.contains("max_state_delay"), "{err}");
    // The fix of a t_end that is not a whole number of steps never suggests 0.
    let err = text(
        &ppc(
            &["check", &paper("delay1"), "--set", "sim.t_end=1.00005"],
            tmp.path(),
        )
        .stderr,
    );
    assert!(err.contains("use t_end = 1 or 1.0001"), "{err}");
    // Long numbers in sweep messages are never printed digit by digit.
    assert!(!err.contains("00000000000000000000"), "{err}");
}

#[test]
fn class8_plot_refuses_what_it_cannot_draw() {
    let header = ppc_sim::column_names(2).join(",") + "\n";
    let tmp = tempfile::tempdir().unwrap();
    for (what, csv, needle) in [
        ("header only", header.clone(), "no rows"),
        (
            "missing columns",
            "t,q_1,qdot_1\n0,0,0\n".to_string(),
            "q_ref_1",
        ),
        (
            "not numeric",
            header.clone() + &vec!["x"; 31].join(",") + "\n",
            "not a number",
        ),
    ] {
        let d = tmp.path().join(what.replace(' ', "-"));
        std::fs::create_dir(&d).unwrap();
        std::fs::write(d.join("trajectory.csv"), &csv).unwrap();
        let before = snapshot(&d);
        let o = ppc(&["plot", d.to_str().unwrap()], tmp.path());
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{what}: {err}");
        assert!(err.contains(needle), "{what}: {err}");
        assert_eq!(snapshot(&d), before, "{what}: files written");
    }
}

#[test]
fn class9_real_robot_files_are_accepted() {
    // The other side of bad input: the URDFs real users load (example-robot-data), in
    // crates/dynamics/tests/fixtures/real/.
    let real = repo().join("crates/dynamics/tests/fixtures/real");
    let robots = repo().join("scenarios/robots");
    let tmp = tempfile::tempdir().unwrap();
    let urdf = |f: &str| format!("robot.urdf=\"{}\"", real.join(f).display());
    // The real Franka panda.urdf (two finger branches, one finger a mimic of the other):
    // refused without a tip, with a message that lists the tips; accepted with one, the
    // fingers locked and listed in the resolved scenario.
    let panda = robots.join("panda.toml").display().to_string();
    let base = ["robot.kind=urdf".to_string(), urdf("panda.urdf")];
    let mut args: Vec<String> = vec!["check".into(), panda.clone()];
    for s in &base {
        args.extend(["--set".into(), s.clone()]);
    }
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = ppc(&a, tmp.path());
    assert_eq!(o.status.code(), Some(2));
    let err = text(&o.stderr);
    assert!(
        err.contains("robot.tip") && err.contains("panda_leftfinger") && err.contains("panda_hand"),
        "{err}"
    );
    args.extend(["--set".into(), "robot.tip=panda_hand".into()]);
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = ppc(&a, tmp.path());
    assert!(o.status.success(), "{}", text(&o.stderr));
    let resolved: toml::Table = text(&o.stdout).parse().unwrap();
    assert_eq!(resolved["robot"]["tip"].as_str(), Some("panda_hand"));
    let lock = resolved["robot"]["lock"].as_table().unwrap();
    assert!(
        lock.contains_key("panda_finger_joint1") && !lock.contains_key("panda_finger_joint2"),
        "the mimic follows its master: {lock:?}"
    );
    // It runs (the Panda-kind arm's gains), and the resolved scenario reruns it bit for bit.
    args[0] = "run".into();
    args.extend([
        "--set".into(),
        "sim.t_end=0.2".into(),
        "--no-plots".into(),
        "--out".into(),
        "a".into(),
    ]);
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = ppc(&a, tmp.path());
    assert!(o.status.success(), "{}", text(&o.stderr));
    let again = ppc(
        &["run", "a/scenario.toml", "--no-plots", "--out", "b"],
        tmp.path(),
    );
    assert!(again.status.success(), "{}", text(&again.stderr));
    assert_eq!(
        std::fs::read(tmp.path().join("a/trajectory.csv")).unwrap(),
        std::fs::read(tmp.path().join("b/trajectory.csv")).unwrap()
    );
    // finger_edu (a link inertia with a zero principal moment, which Pinocchio accepts) and
    // UR10 load as 3- and 6-joint robots.
    let planar3 = robots.join("planar3.toml").display().to_string();
    let o = ppc(
        &[
            "check",
            &planar3,
            "--set",
            "robot.kind=urdf",
            "--set",
            &urdf("finger_edu.urdf"),
        ],
        tmp.path(),
    );
    assert!(o.status.success(), "finger_edu: {}", text(&o.stderr));
    let o = ppc(
        &[
            "dynamics",
            real.join("ur10_robot.urdf").to_str().unwrap(),
            "--q",
            "0,-1,1,0,1,0",
            "--qd",
            "0,0,0,0,0,0",
        ],
        tmp.path(),
    );
    assert!(o.status.success(), "ur10: {}", text(&o.stderr));
    // A lock on the closed-form arm, or a tip on it, is refused with a fix.
    refused(&[case(
        "tip on the closed-form arm",
        &[],
        &["check", &paper("delay1"), "--set", "robot.tip=link2"],
        &["robot.tip", "two_link_urdf"],
    )]);
}
