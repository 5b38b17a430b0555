//! The classes of defect of the second hostile pass (issue 20), end to end against the
//! binary, one test per class: inputs whose validation looped forever, a valid zero delay
//! refused with a Rust debug value, outputs checked only after the work, `ppc net` accepting
//! what `ppc run` refuses, and a merge that blocked on a FIFO or published a NaN. Every `ppc`
//! here is killed (and the test failed) if it has not finished within [`LIMIT`].

use std::path::Path;
use std::time::Duration;

use crate::common::{paper, ppc_within, repo, snapshot, text};

/// Longest any refusal may take here (a refusal takes milliseconds; the limit is for a
/// loaded CI machine, and turns a hang into a failure).
const LIMIT: Duration = Duration::from_secs(60);

/// Exit 2 within [`LIMIT`], every needle in stderr, a bounded message without a Rust debug
/// value or a panic, and the directory unchanged.
fn refused(dir: &Path, args: &[&str], needles: &[&str]) -> String {
    let before = snapshot(dir);
    let o = ppc_within(args, dir, LIMIT);
    let err = text(&o.stderr);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{args:?}: expected exit 2\nstdout: {}\nstderr: {err}",
        text(&o.stdout)
    );
    for n in needles {
        assert!(err.contains(n), "{args:?}: stderr lacks {n:?}:\n{err}");
    }
    assert!(err.len() < 4000, "{args:?}: {} bytes of stderr", err.len());
    for bad in ["panicked", "{ ", " }", "StampTooOld", "Some(", "::"] {
        assert!(!err.contains(bad), "{args:?}: {bad:?} in\n{err}");
    }
    assert_eq!(snapshot(dir), before, "{args:?}: the directory changed");
    err
}

/// Class 1: every delay-like input of a scenario (both directions, every kind) and of the
/// network commands is refused or accepted in bounded time, naming the key. Before, a delay,
/// jitter or trace delay of 1e15 s and more, or a rate of 1e-300 bit/s, looped forever while
/// the packet history was sized.
#[test]
fn huge_delays_jitters_and_tiny_rates_are_refused_in_bounded_time() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("huge.csv"), "t,delay\n0,0.008\n20,1e300\n").unwrap();
    std::fs::write(
        d.join("huge-rec.csv"),
        "direction,seq,sent,arrived\nstate,0,0,1e15\ninput,0,0,1e15\nstate,1,30,30.008\ninput,1,30,30.008\n",
    )
    .unwrap();
    let bound = "bound = 0.015\n";
    let cases: Vec<(String, &str)> = vec![
        (
            "[delay.state]\nkind = \"random\"\ndelay = 1e300\n".into(),
            "delay.state.delay = 1e300",
        ),
        (
            "[delay.state]\nkind = \"random\"\ndelay = 1e15\n".into(),
            "delay.state.delay = 1e15",
        ),
        (
            format!("[delay.input]\nkind = \"random\"\ndelay = 1e300\n{bound}"),
            "delay.input.delay = 1e300",
        ),
        (
            "[delay.state]\nkind = \"random\"\ndelay = 0.008\njitter = 1e300\n".into(),
            "delay.state.jitter = 1e300",
        ),
        (
            format!(
                "[delay.input]\nkind = \"random\"\ndelay = 0.008\njitter = 1e300\ndistribution = \"pareto\"\n{bound}"
            ),
            "delay.input.jitter = 1e300",
        ),
        (
            "[delay.state]\nkind = \"random\"\ndelay = 0.008\nrate_bps = 1e-300\n".into(),
            "delay.state.rate_bps = 1e-300",
        ),
        (
            format!("[delay.input]\nkind = \"random\"\nrate_bps = 1e-300\n{bound}"),
            "delay.input.rate_bps = 1e-300",
        ),
        (
            "[delay.state]\nkind = \"trace\"\ntrace = \"huge.csv\"\n".into(),
            "delay = \"1e300\"",
        ),
        (
            format!("[delay.input]\nkind = \"trace\"\ntrace = \"huge-rec.csv\"\n{bound}"),
            "arrived = \"1e15\"",
        ),
        (
            "[delay.state]\nkind = \"constant\"\noffset = 1e300\n".into(),
            "delay.state.offset = 1e300",
        ),
        (
            "[delay.state]\nkind = \"sine\"\noffset = 1e300\namplitude = 0.001\nfrequency_hz = 1\n"
                .into(),
            "delay.state.offset = 1e300",
        ),
        (
            "[delay.state]\nkind = \"random\"\ndelay = 0.008\nmax_age = 1e300\n".into(),
            "delay.state.max_age = 1e300",
        ),
        (
            "[delay.input]\nkind = \"constant\"\noffset = 0.008\nbound = 1e300\n".into(),
            "delay.input.bound = 1e300",
        ),
        // Valid parameters whose first packet draws beyond the pre-history's reach (a Pareto
        // tail of shape near 1): bounded all the same.
        (
            format!(
                "[delay.input]\nkind = \"random\"\ndelay = 0.008\njitter = 1e6\ndistribution = \"pareto\"\npareto_shape = 1.0001\n{bound}"
            ),
            "first packet's delay",
        ),
        // The slowest rate allowed: an 800 s first state, refused by what it implies.
        (
            "[delay.state]\nkind = \"random\"\ndelay = 0.008\nrate_bps = 1\n".into(),
            "max_state_delay",
        ),
    ];
    for (body, needle) in &cases {
        std::fs::write(d.join("s.toml"), body).unwrap();
        refused(d, &["check", "s.toml"], &[needle]);
        refused(d, &["run", "s.toml", "--out", "o"], &[needle]);
    }
    // The network commands: the same limits on their flags.
    for (flag, value) in [
        ("--state-delay", "1e300"),
        ("--input-jitter", "1e300"),
        ("--state-rate-bps", "1e-300"),
        ("--input-delay", "1e15"),
    ] {
        let named = format!("{flag} = {value}");
        refused(
            d,
            &[
                "link",
                "--listen",
                "127.0.0.1:0",
                "--to",
                "127.0.0.1:9",
                flag,
                value,
            ],
            &[&named],
        );
        refused(d, &["net", flag, value, "--out", "n"], &[&named]);
    }
    let huge = d.join("huge.csv").display().to_string();
    refused(
        d,
        &[
            "link",
            "--listen",
            "127.0.0.1:0",
            "--to",
            "127.0.0.1:9",
            "--state-trace",
            &huge,
        ],
        &["--state-trace", "1e300"],
    );
}

/// Class 2: a packetised link of zero delay (a trace of zeros, a random link with delay 0,
/// every packet reordered) is a valid scenario: it runs, at a control period of one plant
/// step and of ten. Before, the controller's first update was refused with `StampTooOld {
/// tau_s: 0.001, max: 0.0009000000000000119 }`. The oracle: the newest packet sent at a
/// control instant is received at that tick, so the controller sees the state of that
/// instant, exactly as without a delay; every metric equals the undelayed run's, bit for bit.
#[test]
fn zero_delay_packet_links_run_as_no_delay() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("zeros.csv"), "t,delay\n0,0\n1,0\n").unwrap();
    let joints = |table: &str, period: &str| -> serde_json::Value {
        let body = format!("{table}[sim]\nt_end = 0.2\ncontrol_period = {period}\n");
        std::fs::write(d.join("s.toml"), &body).unwrap();
        let o = ppc_within(&["check", "s.toml"], d, LIMIT);
        assert!(o.status.success(), "{body}\n{}", text(&o.stderr));
        let o = ppc_within(&["run", "s.toml", "--out", "o", "--no-plots"], d, LIMIT);
        assert!(o.status.success(), "{body}\n{}", text(&o.stderr));
        assert!(text(&o.stdout).contains("status  completed"), "{body}");
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("o/metrics.json")).unwrap())
                .unwrap();
        assert_eq!(m["status"], "completed", "{body}");
        m["joints"].clone()
    };
    let input = "[delay.input]\nkind = \"constant\"\noffset = 0\nbound = 0.015\n";
    for period in ["0.0001", "0.001"] {
        let none = joints(&format!("[delay.state]\nkind = \"none\"\n{input}"), period);
        for state in [
            "[delay.state]\nkind = \"trace\"\ntrace = \"zeros.csv\"\n",
            "[delay.state]\nkind = \"random\"\ndelay = 0\n",
            "[delay.state]\nkind = \"random\"\ndelay = 0.008\nreorder = 1\n",
        ] {
            assert_eq!(joints(&format!("{state}{input}"), period), none, "{state}");
        }
        // The input direction too, and both at once.
        let zero_input = "[delay.input]\nkind = \"random\"\ndelay = 0\nbound = 0.015\n";
        assert_eq!(
            joints(
                &format!("[delay.state]\nkind = \"none\"\n{zero_input}"),
                period
            ),
            none
        );
        assert_eq!(
            joints(
                &format!("[delay.state]\nkind = \"random\"\ndelay = 0\n{zero_input}"),
                period
            ),
            none
        );
    }
}

/// Class 2, the other half: no Rust debug value of an internal type reaches a message. A
/// status or an error is shown with its `Display` (in words); `{:?}` is for numbers, strings
/// (quoted) and tests. This scans every library and binary source for `{name:?}` of the
/// names an error or a status goes by, outside tests and assertions.
#[test]
fn no_message_formats_an_internal_value_with_debug() {
    let names = [
        "other", "e", "err", "error", "status", "reason", "kind", "source", "cause", "why",
        "outcome", "result", "res",
    ];
    // Values that are strings (Debug quotes them), with why.
    let allowed = [
        ("crates/python/src/model.rs", "which = {other:?}"),
        ("crates/python/src/components.rs", "y = {other:?}"),
    ];
    let mut found = Vec::new();
    let mut stack = vec![repo().join("crates")];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap().flatten() {
            let p = e.path();
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            if p.is_dir() {
                if !matches!(name.as_str(), "tests" | "benches" | "target" | "examples") {
                    stack.push(p);
                }
                continue;
            }
            if !name.ends_with(".rs") || name == "tests.rs" {
                continue;
            }
            let rel = p.strip_prefix(repo()).unwrap().display().to_string();
            let src = std::fs::read_to_string(&p).unwrap();
            // The unit tests at the end of a file are tests.
            let body = src.split("#[cfg(test)]").next().unwrap_or("");
            for (i, line) in body.lines().enumerate() {
                let l = line.trim_start();
                if l.starts_with("//")
                    || [
                        "assert",
                        "panic!",
                        "debug_assert",
                        "unreachable!",
                        "expect(",
                    ]
                    .iter()
                    .any(|a| l.contains(a))
                {
                    continue;
                }
                for n in names {
                    let pat = format!("{{{n}:?}}");
                    if line.contains(&pat)
                        && !allowed.iter().any(|(f, s)| rel == *f && line.contains(s))
                    {
                        found.push(format!("{rel}:{}: {}", i + 1, line.trim()));
                    }
                }
            }
        }
    }
    assert!(
        found.is_empty(),
        "a Rust debug value in a message (use the value's Display):\n{}",
        found.join("\n")
    );
}

/// Class 4: every output path and every feasibility condition is checked before any work,
/// the same way in every command (exit 2, nothing written): `--out` where nothing can be
/// created (`/proc`), `ppc link --stats` to a directory, a missing directory or `/proc`
/// (before, the proxy ran its whole duration, then failed with exit 1), and `ppc net` over a
/// link too slow for a handshake or for any state to arrive within `--state-timeout`.
#[test]
fn outputs_and_feasibility_are_checked_before_any_work() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let proc_ok = Path::new("/proc/self").exists();
    if proc_ok {
        let sweep = repo()
            .join("scenarios/sweeps/delays.toml")
            .display()
            .to_string();
        let delay1 = paper("delay1");
        let cases: Vec<Vec<&str>> = vec![
            vec!["run", "--set", "sim.t_end=0.1"],
            vec!["sweep", &sweep],
            vec!["reproduce", "--quick"],
            vec!["margin", &delay1, "--over", "delay.state.offset"],
            vec!["tune", &delay1],
            vec!["net", "--set", "sim.t_end=0.1"],
            vec!["robot", "--set", "sim.t_end=0.1", "--listen", "127.0.0.1:0"],
            vec![
                "controller",
                "--set",
                "sim.t_end=0.1",
                "--robot",
                "127.0.0.1:9",
            ],
        ];
        for mut args in cases {
            args.extend(["--out", "/proc/ppc-no-such-dir/out"]);
            refused(
                d,
                &args,
                &["--out /proc/ppc-no-such-dir/out", "cannot be written"],
            );
        }
    } else {
        println!("SKIPPED: the /proc cases (no /proc here)");
    }
    // --stats FILE: a directory, a missing directory, a pseudo file system.
    std::fs::create_dir(d.join("a-dir")).unwrap();
    let link = |stats: &str| {
        vec![
            "link".to_string(),
            "--listen".into(),
            "127.0.0.1:0".into(),
            "--to".into(),
            "127.0.0.1:9".into(),
            "--duration".into(),
            "600".into(),
            "--stats".into(),
            stats.into(),
        ]
    };
    let mut stats = vec![
        ("a-dir", "is a directory"),
        ("no-such-dir/stats.json", "does not exist"),
    ];
    if proc_ok {
        stats.push(("/proc/stats.json", "cannot be written"));
    }
    for (path, why) in stats {
        let args = link(path);
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        refused(d, &args, &["--stats", why]);
    }
    // ppc net: no handshake can cross a link this slow within --connect-timeout, and no
    // state arrives younger than a --state-timeout below the link's delay.
    refused(
        d,
        &["net", "--state-rate-bps", "100", "--out", "n"],
        &["--state-rate-bps = 100", "--connect-timeout"],
    );
    refused(
        d,
        &["net", "--input-rate-bps", "1", "--out", "n"],
        &["--input-rate-bps = 1", "--connect-timeout"],
    );
    refused(
        d,
        &[
            "net",
            "--state-delay",
            "0.05",
            "--state-timeout",
            "0.03",
            "--out",
            "n",
        ],
        &["--state-timeout = 0.03", "at least 0.05 s"],
    );
}

/// Class 5: `ppc net` validates its link as `ppc run` validates a scenario: a state trace
/// shorter than `t_end` is refused at the flag, and `--no-link` with link options is refused
/// (before, the options were silently ignored).
#[test]
fn ppc_net_refuses_what_ppc_run_refuses() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("short.csv"), "t,delay\n0,0.008\n1,0.008\n").unwrap();
    // ppc run of the same link: refused.
    std::fs::write(
        d.join("s.toml"),
        "[delay.state]\nkind = \"trace\"\ntrace = \"short.csv\"\n[sim]\nt_end = 5\n",
    )
    .unwrap();
    refused(
        d,
        &["run", "s.toml", "--out", "o"],
        &["is shorter than the run"],
    );
    let short = d.join("short.csv").display().to_string();
    refused(
        d,
        &[
            "net",
            "--set",
            "sim.t_end=5",
            "--state-trace",
            &short,
            "--out",
            "n",
        ],
        &[
            "--state-trace",
            "is shorter than the run",
            "as `ppc run` would",
        ],
    );
    for extra in [
        &["--state-delay", "0.01"][..],
        &["--input-loss", "0.1", "--seed", "3"],
        &["--state-trace", &short],
    ] {
        let mut args = vec!["net", "--no-link", "--out", "n"];
        args.extend_from_slice(extra);
        refused(d, &args, &["--no-link", extra[0], "would be ignored"]);
    }
}

/// Class 6: a merge validates what it copies. A FIFO in place of a shard's file is refused
/// at once (before, the merge blocked on it forever), as are a NaN or an unknown status
/// written into a shard's row and a special file among its saved runs.
#[test]
fn a_merge_refuses_fifos_and_rows_it_cannot_trust() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    let base = paper("delay1");
    std::fs::write(
        d.join("w.toml"),
        format!(
            "base = \"{base}\"\nname = \"tiny\"\nset = [\"sim.t_end=0.05\"]\n[[axis]]\nkey = \"controller.k_position\"\nvalues = [[2.0, 0.25], [2.5, 0.25]]\n"
        ),
    )
    .unwrap();
    for i in 0..2 {
        let shard = format!("{i}/2");
        let out = format!("s{i}");
        let o = ppc_within(
            &[
                "sweep",
                "w.toml",
                "--shard",
                &shard,
                "--out",
                &out,
                "--save-runs",
            ],
            d,
            LIMIT,
        );
        assert!(o.status.success(), "{}", text(&o.stderr));
    }
    // The honest merge works.
    let o = ppc_within(&["sweep", "merge", "s0", "s1", "--out", "m"], d, LIMIT);
    assert!(o.status.success(), "{}", text(&o.stderr));
    std::fs::remove_dir_all(d.join("m")).unwrap();
    let copy = |to: &str| {
        let o = std::process::Command::new("cp")
            .args(["-a", "s1", to])
            .current_dir(d)
            .status()
            .unwrap();
        assert!(o.success());
    };
    let results = std::fs::read_to_string(d.join("s1/results.csv")).unwrap();
    let (header, row) = results.split_once('\n').unwrap();
    // Fields split at the commas outside quotes (an axis value such as "[2.0, 0.25]" is
    // quoted), kept as written so that joining them gives the row back.
    let fields = |line: &str| -> Vec<String> {
        let (mut out, mut cur, mut quoted) = (Vec::new(), String::new(), false);
        for ch in line.chars() {
            match ch {
                '"' => {
                    quoted = !quoted;
                    cur.push(ch);
                }
                ',' if !quoted => out.push(std::mem::take(&mut cur)),
                _ => cur.push(ch),
            }
        }
        out.push(cur);
        out
    };
    let columns = fields(header);
    let cells = fields(row.trim_end());
    assert_eq!(columns.len(), cells.len(), "{header}\n{row}");
    let with = |column: &str, value: &str| {
        let i = columns.iter().position(|c| *c == column).unwrap();
        let mut c = cells.clone();
        c[i] = value.to_string();
        format!("{header}\n{}\n", c.join(","))
    };
    let mut cases: Vec<(&str, String, Vec<&str>)> = Vec::new();
    for (name, column, value) in [
        ("nan", "rmse_1", "NaN"),
        ("inf", "max_abs_torque_2", "inf"),
        ("text", "rmse_2", "fast"),
        ("status", "status", "great"),
        ("seed", "seed", "-1"),
    ] {
        copy(name);
        std::fs::write(d.join(name).join("results.csv"), with(column, value)).unwrap();
        cases.push((name, column.to_string(), vec![value]));
    }
    // A FIFO for results.csv, and one among the saved runs.
    copy("fifo");
    std::fs::remove_file(d.join("fifo/results.csv")).unwrap();
    let mk = |p: &Path| ppc_testkit::mkfifo(p).unwrap();
    mk(&d.join("fifo/results.csv"));
    cases.push(("fifo", "results.csv".into(), vec!["FIFO"]));
    copy("fifo-run");
    let run_dir = std::fs::read_dir(d.join("fifo-run/runs"))
        .unwrap()
        .flatten()
        .next()
        .unwrap()
        .path();
    mk(&run_dir.join("extra.csv"));
    cases.push(("fifo-run", "extra.csv".into(), vec!["special file"]));
    for (name, needle, extra) in cases {
        let mut needles = vec![name, needle.as_str()];
        needles.extend(extra);
        refused(d, &["sweep", "merge", "s0", name, "--out", "m"], &needles);
    }
    // The same class elsewhere: a FIFO given as the reproduction's manifest.
    mk(&d.join("manifest.toml"));
    refused(
        d,
        &["reproduce", "--manifest", "manifest.toml", "--out", "r"],
        &["manifest", "not a regular file"],
    );
}
