//! Every bad input of the packetised delay kinds and of the torque limit is a clear problem:
//! the key, the line, the value, why and a fix; never a panic or a run.

use std::path::Path;

use ppc_sim::{Config, ScenarioError, Source};

/// Loads `text` written as `dir/scenario.toml` (with `files` beside it).
fn problems(dir: &Path, text: &str, files: &[(&str, &str)]) -> ScenarioError {
    for (name, content) in files {
        std::fs::write(dir.join(name), content).unwrap();
    }
    let path = dir.join("scenario.toml");
    std::fs::write(&path, text).unwrap();
    match Config::load(&Source::from_file(&path).unwrap()) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e,
    }
}

/// One expected problem: its key, a part of its message and of its fix, and its line.
struct Expect<'a> {
    key: &'a str,
    message: &'a str,
    fix: &'a str,
    line: Option<usize>,
}

fn check(e: &ScenarioError, x: &Expect<'_>) {
    let all = e.to_string();
    let p = e
        .problems()
        .iter()
        .find(|p| p.key == x.key)
        .unwrap_or_else(|| panic!("no problem at {}:\n{all}", x.key));
    assert!(p.message.contains(x.message), "{}: {p}", x.key);
    assert!(
        p.fix.as_deref().unwrap_or("").contains(x.fix),
        "{}: fix of {p}",
        x.key
    );
    if let Some(line) = x.line {
        assert_eq!(
            p.location.as_deref(),
            Some(format!("line {line}").as_str()),
            "{p}"
        );
    }
}

const TRACE_HEAD: &str =
    "[sim]\nt_end = 0.2\ncontrol_period = 0.001\n[delay.state]\nkind = \"trace\"\n";

fn good_table() -> String {
    (0..=20).fold("t,delay\n".to_string(), |s, k| {
        s + &format!("{},0.005\n", k as f64 / 100.0)
    })
}

#[test]
fn trace_files_that_cannot_serve_are_refused_with_file_line_and_value() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Missing file: relative to the scenario's directory, which the fix names.
    let e = problems(d, &format!("{TRACE_HEAD}trace = \"nope.csv\"\n"), &[]);
    check(
        &e,
        &Expect {
            key: "delay.state.trace",
            message: "nope.csv",
            fix: "relative to the scenario file's directory",
            line: Some(6),
        },
    );
    assert_eq!(e.problems()[0].value, "\"nope.csv\"");
    // Stamps out of order: the file, the line and the value.
    let e = problems(
        d,
        &format!("{TRACE_HEAD}trace = \"order.csv\"\n"),
        &[("order.csv", "t,delay\n0,0.01\n0.2,0.01\n0.1,0.01\n")],
    );
    check(
        &e,
        &Expect {
            key: "delay.state.trace",
            message: "order.csv: line 4: t = 0.1 is not after 0.2 (line 3)",
            fix: "two layouts",
            line: Some(6),
        },
    );
    // A negative delay.
    let e = problems(
        d,
        &format!("{TRACE_HEAD}trace = \"negative.csv\"\n"),
        &[("negative.csv", "t,delay\n0,0.01\n0.1,-0.002\n0.2,0.01\n")],
    );
    check(
        &e,
        &Expect {
            key: "delay.state.trace",
            message: "line 3: delay = \"-0.002\": must be >= 0",
            fix: "fix the line named",
            line: Some(6),
        },
    );
    // A recording's arrival before its send.
    let e = problems(
        d,
        &format!("{TRACE_HEAD}trace = \"rec.csv\"\n"),
        &[(
            "rec.csv",
            "direction,seq,sent,arrived\nstate,1,0,0.01\nstate,2,0.1,0.05\n",
        )],
    );
    check(
        &e,
        &Expect {
            key: "delay.state.trace",
            message: "line 3: arrived = \"0.05\": is before sent",
            fix: "",
            line: Some(6),
        },
    );
    // Shorter than the run.
    let e = problems(
        d,
        &format!("{TRACE_HEAD}trace = \"short.csv\"\n"),
        &[("short.csv", "t,delay\n0,0.01\n0.05,0.01\n0.1,0.01\n")],
    );
    check(
        &e,
        &Expect {
            key: "delay.state.trace",
            message: "is shorter than the run: its last state packet is sent at t = 0.1 s (rows every 0.05 s on average), but sim.t_end = 0.2 s",
            fix: "shorten sim.t_end to at most 0.15 s",
            line: Some(6),
        },
    );
    // A recording without the table's direction.
    let e = problems(
        d,
        "[sim]\nt_end = 0.2\n[delay.input]\nkind = \"trace\"\ntrace = \"states.csv\"\nbound = 0.02\n",
        &[(
            "states.csv",
            "direction,seq,sent,arrived\nstate,1,0,0.01\nstate,2,0.3,0.31\n",
        )],
    );
    check(
        &e,
        &Expect {
            key: "delay.input.trace",
            message: "no rows for direction input",
            fix: "",
            line: Some(5),
        },
    );
    // A good one loads (the same layout).
    std::fs::write(d.join("good.csv"), good_table()).unwrap();
    std::fs::write(
        d.join("scenario.toml"),
        format!("{TRACE_HEAD}trace = \"good.csv\"\n"),
    )
    .unwrap();
    Config::load(&Source::from_file(&d.join("scenario.toml")).unwrap()).unwrap();
}

#[test]
fn packet_keys_are_checked_by_kind_and_by_the_link_model() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let cases: Vec<(&str, Expect)> = vec![
        (
            "[delay.state]\nkind = \"trace\"\n",
            Expect {
                key: "delay.state.trace",
                message: "is missing: kind = \"trace\" replays the delays of a trace file",
                fix: "add trace = ",
                line: None,
            },
        ),
        (
            "[delay.state]\nkind = \"random\"\njiter = 0.001\n",
            Expect {
                key: "delay.state.jiter",
                message: "unknown key `jiter`",
                fix: "did you mean `jitter`?",
                line: Some(3),
            },
        ),
        (
            "[delay.state]\nkind = \"random\"\ndistribution = \"gauss\"\n",
            Expect {
                key: "delay.state.distribution",
                message: "unknown value `gauss`",
                fix: "pareto",
                line: Some(3),
            },
        ),
        (
            "[delay.state]\nkind = \"sine\"\noffset = 0.004\namplitude = 0.001\nfrequency_hz = 1\njitter = 0.001\n",
            Expect {
                key: "delay.state.jitter",
                message: "is only used with kind = \"random\" (kind is \"sine\")",
                fix: "remove it, or set delay.state.kind = \"random\"",
                line: Some(6),
            },
        ),
        (
            "[delay.state]\nkind = \"random\"\noffset = 0.004\n",
            Expect {
                key: "delay.state.offset",
                message: "is only used with kind = \"constant\" or \"sine\" (kind is \"random\")",
                fix: "delay.state.kind = \"constant\"",
                line: Some(3),
            },
        ),
        (
            "[delay.state]\nkind = \"random\"\ntrace = \"x.csv\"\n",
            Expect {
                key: "delay.state.trace",
                message: "is only used with kind = \"trace\" (kind is \"random\")",
                fix: "delay.state.kind = \"trace\"",
                line: Some(3),
            },
        ),
        (
            "[sim]\nt_end = 0.2\n[delay.state]\nkind = \"trace\"\ntrace = \"good.csv\"\njitter = 0.001\n",
            Expect {
                key: "delay.state.jitter",
                message: "is only used with kind = \"random\" (kind is \"trace\")",
                fix: "",
                line: Some(6),
            },
        ),
        (
            "[delay.state]\nkind = \"constant\"\noffset = 0.004\nseed = 3\n",
            Expect {
                key: "delay.state.seed",
                message: "is only used with kind = \"trace\" or \"random\" (kind is \"constant\")",
                fix: "",
                line: Some(4),
            },
        ),
        (
            "[delay.state]\nkind = \"random\"\nloss = 1.5\n",
            Expect {
                key: "delay.state.loss",
                message: "must be a probability; allowed range [0, 1]",
                fix: "",
                line: Some(3),
            },
        ),
        (
            "[delay.state]\nkind = \"random\"\njitter = 0.001\npareto_shape = 2\n",
            Expect {
                key: "delay.state.pareto_shape",
                message: "is only used with distribution = \"pareto\"",
                fix: "",
                line: Some(4),
            },
        ),
        (
            "[delay.input]\nkind = \"random\"\nbound = 0.01\nloss_model = \"gilbert_elliott\"\nge_p = 0.1\n",
            Expect {
                key: "delay.input.ge_r",
                message: "is required with loss_model = \"gilbert_elliott\"",
                fix: "",
                line: None,
            },
        ),
        (
            "[delay.input]\nkind = \"random\"\ndelay = 0.004\n",
            Expect {
                key: "delay.input.bound",
                message: "is missing",
                fix: "add bound = 0.015",
                line: None,
            },
        ),
        (
            "[delay.input]\nkind = \"random\"\nbound = 0.01\nmax_age = 0.05\n",
            Expect {
                key: "delay.input.max_age",
                message: "is a key of delay.state only",
                fix: "input_delay",
                line: Some(4),
            },
        ),
        (
            "[delay.state]\nkind = \"random\"\nmax_age = -1\n",
            Expect {
                key: "delay.state.max_age",
                message: "must be a finite number > 0",
                fix: "the oldest measurement",
                line: Some(3),
            },
        ),
        (
            "[delay.state]\nkind = \"random\"\ndelay = 0.008\nmax_age = 0.005\n",
            Expect {
                key: "delay.state.max_age",
                message: "is shorter than the age of the measurement the controller holds at t = 0 (0.008 s",
                fix: "raise it above 0.008 s",
                line: Some(4),
            },
        ),
        (
            "[delay.state]\nkind = \"random\"\nrate_bps = 0\n",
            Expect {
                key: "delay.state.rate_bps",
                message: "must be a finite number >= 1 (bit/s",
                fix: "",
                line: Some(3),
            },
        ),
        (
            "[delay.state]\nkind = \"random\"\ndelay = 0.002\nseed = -1\n",
            Expect {
                key: "delay.state.seed",
                message: "",
                fix: "",
                line: Some(4),
            },
        ),
        (
            "[robot]\ntorque_limit = -3\n",
            Expect {
                key: "robot.torque_limit",
                message: "must be a finite torque > 0 [N m]",
                fix: "omit it for no limit",
                line: Some(2),
            },
        ),
        (
            "[robot]\ntorque_limit = [20, 10, 5]\n",
            Expect {
                key: "robot.torque_limit",
                message: "has 3 entries but the robot has 2 joints",
                fix: "one per joint (2)",
                line: Some(2),
            },
        ),
        (
            "[robot]\ntorque_limit = [20, nan]\n",
            Expect {
                key: "robot.torque_limit[2]",
                message: "must be a finite torque > 0 [N m]",
                fix: "",
                line: Some(2),
            },
        ),
    ];
    std::fs::write(d.join("good.csv"), good_table()).unwrap();
    for (text, expect) in &cases {
        let e = problems(d, text, &[]);
        check(&e, expect);
    }
}

#[test]
fn a_link_that_would_hold_too_many_packets_is_refused_before_it_runs() {
    // 1500 s of delay on a 1 kHz link over 2000 s: 1.5 million packets in flight at once.
    let dir = tempfile::tempdir().unwrap();
    let e = problems(
        dir.path(),
        "[sim]\nt_end = 2000\ndt = 1e-3\nrecord_every = 100000\n[delay.input]\nkind = \"random\"\ndelay = 1500\nbound = 0.01\n",
        &[],
    );
    check(
        &e,
        &Expect {
            key: "delay.input",
            message: "packets in flight at once",
            fix: "raise sim.control_period",
            line: Some(5),
        },
    );
}
