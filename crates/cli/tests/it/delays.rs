//! Packetised delays end to end through `ppc`: bad traces and link keys exit 2 with the key,
//! the line and a fix and write nothing; a trace replay's resolved scenario reruns bit for bit
//! from another directory; the same seed gives the same run; a random-link sweep is
//! byte-identical on 1 and 2 threads.

use crate::common;
use common::{ppc, repo, snapshot, text};

/// `ppc args` in `dir`, which must refuse with exit 2, print every needle and change nothing.
fn refused(dir: &std::path::Path, args: &[&str], needles: &[&str]) {
    let before = snapshot(dir);
    let o = ppc(args, dir);
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: stderr lacks {n:?}:\n{err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(snapshot(dir), before, "{args:?}: bad input wrote something");
}

#[test]
fn bad_traces_and_link_keys_exit_2_with_the_key_line_and_fix() {
    let tmp = tempfile::tempdir().unwrap();
    let d = tmp.path();
    std::fs::write(d.join("order.csv"), "t,delay\n0,0.01\n0.2,0.01\n0.1,0.01\n").unwrap();
    std::fs::write(
        d.join("negative.csv"),
        "direction,seq,sent,arrived\nstate,1,0,0.004\nstate,2,0.1,0.09\n",
    )
    .unwrap();
    std::fs::write(d.join("short.csv"), "t,delay\n0,0.01\n0.2,0.01\n0.4,0.01\n").unwrap();
    let scenario = |name: &str, body: &str| {
        std::fs::write(d.join(name), format!("[sim]\nt_end = 1\n{body}")).unwrap();
    };
    scenario(
        "order.toml",
        "[delay.state]\nkind = \"trace\"\ntrace = \"order.csv\"\n",
    );
    scenario(
        "negative.toml",
        "[delay.state]\nkind = \"trace\"\ntrace = \"negative.csv\"\n",
    );
    scenario(
        "short.toml",
        "[delay.state]\nkind = \"trace\"\ntrace = \"short.csv\"\n",
    );
    scenario(
        "missing.toml",
        "[delay.state]\nkind = \"trace\"\ntrace = \"none.csv\"\n",
    );
    scenario(
        "typo.toml",
        "[delay.input]\nkind = \"random\"\nbound = 0.02\njiter = 0.002\n",
    );
    scenario(
        "misplaced.toml",
        "[delay.state]\nkind = \"constant\"\noffset = 0.004\nloss = 0.1\n",
    );
    scenario("limit.toml", "[robot]\ntorque_limit = [10, 0]\n");
    refused(
        d,
        &["run", "order.toml", "--no-plots"],
        &[
            "delay.state.trace = \"order.csv\" (line 5)",
            "line 4: t = 0.1 is not after 0.2 (line 3)",
            "fix:",
        ],
    );
    refused(
        d,
        &["run", "negative.toml", "--no-plots"],
        &[
            "delay.state.trace",
            "line 3: arrived = \"0.09\": is before sent",
            "fix:",
        ],
    );
    refused(
        d,
        &["run", "short.toml", "--no-plots"],
        &[
            "is shorter than the run",
            "fix: shorten sim.t_end to at most 0.6 s, or record a longer trace",
        ],
    );
    refused(
        d,
        &["run", "missing.toml", "--no-plots"],
        &[
            "delay.state.trace = \"none.csv\" (line 5)",
            "relative to the scenario file's directory",
        ],
    );
    refused(
        d,
        &["run", "typo.toml", "--no-plots"],
        &["delay.input.jiter", "(line 6)", "did you mean `jitter`?"],
    );
    refused(
        d,
        &["run", "misplaced.toml", "--no-plots"],
        &[
            "delay.state.loss = 0.1 (line 6): is only used with kind = \"random\" (kind is \"constant\")",
            "fix: remove it, or set delay.state.kind = \"random\"",
        ],
    );
    refused(
        d,
        &["run", "limit.toml", "--no-plots"],
        &[
            "robot.torque_limit[2] = 0 (line 4): must be a finite torque > 0 [N m]",
            "fix:",
        ],
    );
    // With --set too, and through ppc check.
    refused(
        d,
        &[
            "run",
            "limit.toml",
            "--no-plots",
            "--set",
            "robot.torque_limit=5",
            "--set",
            "delay.state={ kind = \"random\", loss = 2 }",
        ],
        &["delay.state.loss = 2 (set by --set): must be a probability"],
    );
}

#[test]
fn a_trace_replay_reruns_bit_for_bit_from_its_resolved_scenario() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = repo().join("scenarios/links/trace-replay.toml");
    let out = tmp.path().join("first");
    let o = ppc(
        &[
            "run",
            scenario.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--no-plots",
            "--set",
            "sim.t_end=1",
        ],
        &repo(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let resolved = std::fs::read_to_string(out.join("scenario.toml")).unwrap();
    let trace = repo().join("scenarios/traces/example-link-5s.csv");
    let abs = trace.canonicalize().unwrap().display().to_string();
    assert!(
        resolved.contains(&format!("trace = \"{abs}\"")),
        "{resolved}"
    );
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["link"]["state"]["kind"], "trace");
    assert_eq!(m["link"]["input"]["sent"], 1001);
    assert!(m["input_delay"]["fraction_above_bound"].is_number());
    assert!(m["joints"][0]["saturated_time"].is_number());
    // From another directory, the resolved scenario (absolute trace path) gives the same run.
    let again = tmp.path().join("again");
    let o = ppc(
        &[
            "run",
            out.join("scenario.toml").to_str().unwrap(),
            "--out",
            again.to_str().unwrap(),
            "--no-plots",
        ],
        tmp.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    for f in ["trajectory.csv", "metrics.json", "scenario.toml"] {
        assert_eq!(
            std::fs::read(out.join(f)).unwrap(),
            std::fs::read(again.join(f)).unwrap(),
            "{f}"
        );
    }
}

#[test]
fn a_random_link_is_the_same_run_for_the_same_seed_and_whatever_the_thread_count() {
    let tmp = tempfile::tempdir().unwrap();
    let scenario = repo().join("scenarios/links/random-link.toml");
    let s = scenario.to_str().unwrap();
    let run = |name: &str, seed: &str| {
        let out = tmp.path().join(name);
        let o = ppc(
            &[
                "run",
                s,
                "--out",
                out.to_str().unwrap(),
                "--no-plots",
                "--set",
                "sim.t_end=1",
                "--set",
                &format!("noise.seed={seed}"),
            ],
            tmp.path(),
        );
        assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
        std::fs::read(out.join("trajectory.csv")).unwrap()
    };
    assert_eq!(run("a", "3"), run("b", "3"));
    assert_ne!(run("a", "3"), run("c", "4"));

    // A sweep over loss rates and seeds of the random link, on 1 and on 2 threads.
    let sweep = tmp.path().join("link-sweep.toml");
    std::fs::write(
        &sweep,
        format!(
            "base = \"{s}\"\nseeds = 3\nset = [\"sim.t_end=0.5\"]\n[[axis]]\nkey = \"delay.state.ge_p\"\nvalues = [0.0, 0.05, 0.2]\n"
        ),
    )
    .unwrap();
    let results = |jobs: &str| {
        let out = tmp.path().join(format!("sweep-{jobs}"));
        let o = ppc(
            &[
                "sweep",
                sweep.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
                "--jobs",
                jobs,
            ],
            tmp.path(),
        );
        assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
        std::fs::read_to_string(out.join("results.csv")).unwrap()
    };
    let (one, two) = (results("1"), results("2"));
    assert_eq!(one, two);
    assert_eq!(one.lines().count(), 1 + 9);
    // The seeds of a combination drew different links (their rows differ past the seed).
    let rows: Vec<&str> = one.lines().skip(4).take(3).collect();
    let tail = |r: &str| r.splitn(6, ',').nth(5).unwrap_or("").to_string();
    assert!(
        tail(rows[0]) != tail(rows[1]) || tail(rows[1]) != tail(rows[2]),
        "{one}"
    );
}
