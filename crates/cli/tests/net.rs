//! `ppc net` end to end on 127.0.0.1: the paper's Delay-1 scenario over the link against
//! `ppc run`, a lossy and jittery link whose counters are the seeded decisions packet by
//! packet and whose `delays.csv` replayed in `ppc run` gives the same metrics, and Ctrl-C
//! leaving a published run marked partial.
//!
//! Real time on a shared machine: the tests run one at a time (a lock), use 1 kHz control
//! (the paper's 10 kHz loop on a loaded 2-core machine would measure the machine, not the
//! link) and widen the watchdog and state timeouts (a starved thread must not latch the safe
//! state); nothing asserts a speed.

mod common;

use std::path::Path;
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use common::{paper, ppc, text};
use ppc_link::{Direction, Impairment, LinkParams, Trace};
use serde_json::Value;

static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

const SHORT: [&str; 4] = ["--set", "sim.t_end=2", "--set", "sim.control_period=0.001"];
const WIDE: [&str; 4] = ["--timeout", "0.2", "--state-timeout", "0.25"];

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn net(cwd: &Path, out: &str, extra: &[&str]) -> Value {
    let scenario = paper("delay1");
    let mut args = vec!["net", scenario.as_str(), "--out", out];
    args.extend_from_slice(&SHORT);
    args.extend_from_slice(&WIDE);
    args.extend_from_slice(extra);
    let o = ppc(&args, cwd);
    assert!(
        o.status.success(),
        "{}\n{}",
        text(&o.stdout),
        text(&o.stderr)
    );
    json(&cwd.join(out).join("metrics.json"))
}

/// `delays.csv` rows: (direction, seq, sent, arrived).
fn delays(path: &Path) -> Vec<(String, u64, f64, Option<f64>)> {
    let s = std::fs::read_to_string(path).unwrap();
    let mut lines = s.lines();
    assert_eq!(lines.next(), Some("direction,seq,sent,arrived"));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[0].to_string(),
                f[1].parse().unwrap(),
                f[2].parse().unwrap(),
                (!f[3].is_empty()).then(|| f[3].parse().unwrap()),
            )
        })
        .collect()
}

#[test]
fn delay1_over_the_link_tracks_like_the_simulation() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let scenario = paper("delay1");
    let mut args = vec!["run", scenario.as_str(), "--out", "sim", "--no-plots"];
    args.extend_from_slice(&SHORT);
    let o = ppc(&args, tmp.path());
    assert!(o.status.success(), "{}", text(&o.stderr));
    let sim = json(&tmp.path().join("sim/metrics.json"));
    let m = net(tmp.path(), "net", &[]);
    let dir = tmp.path().join("net");

    // The same schema as ppc run's, plus the link.
    for k in sim.as_object().unwrap().keys() {
        assert!(m.get(k).is_some(), "metrics.json lacks {k}");
    }
    assert!(m["link"].is_object());
    assert_eq!(m["status"], "completed", "{m:#}");
    assert_eq!(m["t_stop"], 2.0);
    // Inside the funnel, RMSE within 10 % of the simulation's. What differs is real: the
    // states are published every control period (up to 1 ms older than the simulator's
    // continuous history), the loops wake late by tens of microseconds (more on a loaded
    // machine), and the proxy releases late by as much; each adds delay the law compensates
    // through the stamps. Measured here: within about 2 %; 10 % leaves room for a loaded
    // machine.
    for (j, (a, b)) in m["joints"]
        .as_array()
        .unwrap()
        .iter()
        .zip(sim["joints"].as_array().unwrap())
        .enumerate()
    {
        let ratio = a["max_error_over_bound"].as_f64().unwrap();
        assert!(ratio < 1.0, "joint {j}: max |e|/lambda = {ratio}");
        assert!(a["bound_exceeded_at"].is_null());
        let (r_net, r_sim) = (a["rmse"].as_f64().unwrap(), b["rmse"].as_f64().unwrap());
        assert!(
            (r_net - r_sim).abs() <= 0.1 * r_sim,
            "joint {j}: rmse {r_net} over the link, {r_sim} simulated"
        );
    }
    // The link delays are the scenario's: never below the constant 8 ms, each way.
    let link = &m["link"];
    assert_eq!(link["path"], "proxy");
    for d in ["state", "input"] {
        let min = link[d]["delay"]["min_s"].as_f64().unwrap();
        assert!(
            min >= 0.008 - 1e-9,
            "{d}: a packet faster than the link: {min}"
        );
        assert_eq!(link[d]["lost"], 0, "{d}");
        assert_eq!(link[d]["garbage"], 0, "{d}");
        assert_eq!(link[d]["sent"], link[d]["received"], "{d}");
    }
    assert!(link["tau_s"]["min_s"].as_f64().unwrap() >= 0.008 - 1e-9);
    assert_eq!(link["robot"]["watchdog"]["safe_entries"], 0);
    assert_eq!(link["controller"]["end"], "completed");
    // trajectory.csv: ppc run's columns, every recorded tick.
    let traj = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let sim_traj = std::fs::read_to_string(tmp.path().join("sim/trajectory.csv")).unwrap();
    assert_eq!(traj.lines().next(), sim_traj.lines().next());
    assert_eq!(traj.lines().count(), sim_traj.lines().count());
    // delays.csv reads back as a trace of either direction, one row per packet sent.
    let rows = delays(&dir.join("delays.csv"));
    for (d, name) in [(Direction::State, "state"), (Direction::Input, "input")] {
        let t = Trace::from_file(&dir.join("delays.csv"), d).unwrap();
        let sent = link[name]["sent"].as_u64().unwrap() as usize;
        assert_eq!(t.len(), sent, "{name}");
        assert_eq!(t.lost_count(), 0);
        assert_eq!(rows.iter().filter(|r| r.0 == name).count(), sent);
    }
    for f in [
        "tracking.png",
        "position_error.svg",
        "delays.png",
        "delay_histogram.png",
        "delay_histogram.svg",
        "events.csv",
        "scenario.toml",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    let marker = ppc_outdir::read_marker(&dir).unwrap();
    assert!(marker.complete && marker.kind == "net", "{marker:?}");
}

#[test]
fn a_lossy_jittery_link_runs_to_the_end_and_its_counters_are_the_seeded_decisions() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let m = net(
        tmp.path(),
        "lossy",
        &[
            "--seed",
            "7",
            "--state-loss",
            "0.05",
            "--state-jitter",
            "0.002",
            "--input-loss",
            "0.05",
            "--input-jitter",
            "0.002",
        ],
    );
    assert_eq!(m["status"], "completed", "{m:#}");
    assert_eq!(m["t_stop"], 2.0);
    let link = &m["link"];
    let proxy = &link["proxy"];
    let rows = delays(&tmp.path().join("lossy/delays.csv"));
    for (d, name) in [(Direction::State, "state"), (Direction::Input, "input")] {
        // The scenario's 8 ms, then the flags.
        let params = LinkParams {
            delay: 0.008,
            jitter: 0.002,
            loss: 0.05,
            ..LinkParams::default()
        };
        let mut model = Impairment::new(&params, 7, d).unwrap();
        let decided = proxy[name]["decided"].as_u64().unwrap();
        // Packet k of a direction is its sender's datagram k + 1 (every datagram reaches the
        // model on loopback).
        let lost: std::collections::BTreeSet<u64> = (0..decided)
            .filter(|_| model.decide(0.0, 100).lost)
            .map(|k| k + 1)
            .collect();
        assert_eq!(
            proxy[name]["lost"].as_u64().unwrap(),
            lost.len() as u64,
            "{name}"
        );
        assert!(
            lost.len() > 20,
            "{name}: 5 % of about {decided} packets: {}",
            lost.len()
        );
        // Every data packet the model dropped is a lost row of delays.csv, and no other.
        let dir_rows: Vec<_> = rows.iter().filter(|r| r.0 == name).collect();
        let seqs: std::collections::BTreeSet<u64> = dir_rows.iter().map(|r| r.1).collect();
        let lost_rows: std::collections::BTreeSet<u64> = dir_rows
            .iter()
            .filter(|r| r.3.is_none())
            .map(|r| r.1)
            .collect();
        let expected: std::collections::BTreeSet<u64> = lost.intersection(&seqs).copied().collect();
        assert_eq!(lost_rows, expected, "{name}");
        assert_eq!(link[name]["lost"].as_u64().unwrap(), expected.len() as u64);
        // The delays of the delivered: the base delay plus at most the jitter, never less
        // than base - jitter (the proxy can release late, never early).
        for r in dir_rows.iter().filter(|r| r.3.is_some()) {
            let delay = r.3.unwrap() - r.2;
            assert!(delay >= 0.006 - 1e-9, "{name} seq {}: {delay}", r.1);
        }
        // Reordering as recorded: first arrivals after a higher sequence number.
        let mut by_arrival: Vec<(f64, u64)> = dir_rows
            .iter()
            .filter_map(|r| r.3.map(|a| (a, r.1)))
            .collect();
        by_arrival.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut newest = 0;
        let mut reordered = 0;
        for (_, s) in by_arrival {
            if s < newest {
                reordered += 1;
            }
            newest = newest.max(s);
        }
        assert_eq!(
            link[name]["reordered"].as_u64().unwrap(),
            reordered,
            "{name}"
        );
        assert!(
            reordered > 0,
            "{name}: 2 ms of jitter on 1 ms spacing reorders"
        );
        assert_eq!(proxy[name]["pending_at_exit"], 0);
        // The delay summary covers every packet that arrived (late ones too).
        assert_eq!(
            link[name]["delay"]["count"], link[name]["received"],
            "{name}"
        );
    }
    // Every state datagram that reached the controller was used or dropped as older.
    let c = &link["controller"]["inbound"];
    let s = &link["state"];
    assert_eq!(
        s["received"].as_u64().unwrap() + s["duplicated"].as_u64().unwrap(),
        c["accepted"].as_u64().unwrap()
            + c["rejects"]["stale"].as_u64().unwrap()
            + c["rejects"]["duplicate"].as_u64().unwrap()
    );
    assert_eq!(
        proxy["state"]["forwarded"].as_u64().unwrap(),
        c["datagrams"].as_u64().unwrap()
    );
    assert_eq!(
        proxy["input"]["forwarded"].as_u64().unwrap(),
        link["robot"]["inbound"]["datagrams"].as_u64().unwrap()
    );
    replay_agrees_with_the_network(tmp.path(), "lossy", &m);
}

/// Replays the `delays.csv` of the networked run in `dir` in `ppc run` (`kind = "trace"` on
/// both directions, the scenario's `taubar_u`) and checks that the metrics agree: the same
/// status, per joint the RMSE within 2 % and `max |e| / lambda` within 0.02, and the input
/// delay's largest value no larger than the network's (+ 1 ms).
///
/// Why the tolerance is not zero: the simulator sends one packet per control period at `k T_c`
/// and samples the recorded trace there (the delay interpolated, the loss of the nearest
/// row), while the robot measured each state at its real wake-up and the controller sent
/// each command a few microseconds after its deadline; arrivals are rounded to the plant step
/// (0.1 ms) in the simulator. Measured here: RMSE within 0.01 %, `max |e| / lambda` within
/// 3e-5.
fn replay_agrees_with_the_network(cwd: &Path, run: &str, net: &Value) {
    let trace = cwd.join(run).join("delays.csv");
    let trace = trace.to_str().unwrap();
    let state = format!("delay.state={{ kind = \"trace\", trace = \"{trace}\" }}");
    let input = format!(
        "delay.input={{ kind = \"trace\", trace = \"{trace}\", bound = {} }}",
        net["input_delay"]["bound"]
    );
    let scenario = paper("delay1");
    let mut args = vec!["run", scenario.as_str(), "--out", "replay", "--no-plots"];
    args.extend_from_slice(&SHORT);
    args.extend_from_slice(&["--set", &state, "--set", &input]);
    let o = ppc(&args, cwd);
    assert!(o.status.success(), "{}", text(&o.stderr));
    let sim = json(&cwd.join("replay/metrics.json"));
    assert_eq!(sim["status"], net["status"]);
    assert_eq!(sim["link"]["state"]["kind"], "trace");
    for (j, (a, b)) in net["joints"]
        .as_array()
        .unwrap()
        .iter()
        .zip(sim["joints"].as_array().unwrap())
        .enumerate()
    {
        let (r_net, r_sim) = (a["rmse"].as_f64().unwrap(), b["rmse"].as_f64().unwrap());
        assert!(
            (r_net - r_sim).abs() <= 0.02 * r_net,
            "joint {j}: rmse {r_net} over the network, {r_sim} replayed"
        );
        let (m_net, m_sim) = (
            a["max_error_over_bound"].as_f64().unwrap(),
            b["max_error_over_bound"].as_f64().unwrap(),
        );
        assert!(
            (m_net - m_sim).abs() <= 0.02,
            "joint {j}: max |e|/lambda {m_net} over the network, {m_sim} replayed"
        );
    }
    // The largest tau_u: the replay sends a command every period, the real controller skips
    // the periods it wakes too late for (deadline misses: no packet, so no row in
    // delays.csv), and the robot's command then ages further. The replay can only see less.
    let (t_net, t_sim) = (
        net["input_delay"]["max"].as_f64().unwrap(),
        sim["input_delay"]["max"].as_f64().unwrap(),
    );
    assert!(
        t_sim <= t_net + 1e-3 && t_sim >= 0.006,
        "largest tau_u {t_net} over the network, {t_sim} replayed"
    );
}

#[test]
fn ctrl_c_stops_everything_and_publishes_a_run_marked_partial() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let child = Command::new(env!("CARGO_BIN_EXE_ppc"))
        .args([
            "net",
            &paper("delay1"),
            "--out",
            out.to_str().unwrap(),
            "--set",
            "sim.t_end=30",
            "--set",
            "sim.control_period=0.001",
            "--no-plots",
        ])
        .current_dir(tmp.path())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The staging directory appears before the threads start; t = 0 is 0.5 s later.
    let started = Instant::now();
    let staging = || {
        std::fs::read_dir(tmp.path()).unwrap().flatten().any(|e| {
            e.file_name()
                .to_string_lossy()
                .starts_with(".out.ppc-staging-")
        })
    };
    while !staging() {
        assert!(started.elapsed() < Duration::from_secs(60), "did not start");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(1500));
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    let stderr = text(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("interrupted: a partial run"), "{stderr}");
    let marker = ppc_outdir::read_marker(&out).unwrap();
    assert!(!marker.complete && marker.kind == "net", "{marker:?}");
    let m = json(&out.join("metrics.json"));
    assert_eq!(m["status"], "interrupted");
    let t = m["t_stop"].as_f64().unwrap();
    assert!(t > 0.1 && t < 29.0, "stopped at {t}");
    assert_eq!(m["link"]["controller"]["end"], "interrupted");
    assert_eq!(m["link"]["robot"]["end"], "interrupted");
    // A valid record up to the stop: as many trajectory rows as ticks recorded.
    let rows = std::fs::read_to_string(out.join("trajectory.csv"))
        .unwrap()
        .lines()
        .count();
    assert!(rows > 100 && rows < 30_001, "{rows}");
    Trace::from_file(&out.join("delays.csv"), Direction::State).unwrap();
}

#[test]
fn a_funnel_exit_is_the_controllers_status_and_the_robot_goes_safe() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    // A funnel that shrinks faster than the arm can follow: `ppc run` leaves it at
    // t = 0.078 s (joint 2, position stage).
    let m = net(
        tmp.path(),
        "fv",
        &[
            "--set",
            "controller.position_funnel.rate=30",
            "--set",
            "controller.position_funnel.end=0.005",
        ],
    );
    assert_eq!(m["status"], "funnel_violated", "{m:#}");
    let v = &m["violation"];
    assert_eq!(
        (v["joint"].as_u64(), v["stage"].as_str()),
        (Some(2), Some("position"))
    );
    let t = v["t"].as_f64().unwrap();
    assert!(t > 0.03 && t < 0.3, "left at {t}");
    assert!(v["value"].as_f64().unwrap().abs() >= 1.0);
    assert_eq!(m["t_stop"].as_f64().unwrap(), t);
    assert_eq!(m["link"]["controller"]["end"], "funnel_violated");
    // The robot latched its safe state on the controller's stop ("funnel left", code 7),
    // after the violation, and ran on to t_end.
    let r = &m["link"]["robot"];
    assert_eq!(r["end"], "completed");
    assert_eq!(r["watchdog"]["safe_entries"], 1);
    let events = std::fs::read_to_string(tmp.path().join("fv/events.csv")).unwrap();
    let safe: Vec<&str> = events
        .lines()
        .find(|l| l.starts_with("robot,") && l.contains(",safe_state,"))
        .unwrap()
        .split(',')
        .collect();
    assert_eq!(safe[5], "7", "{events}");
    let safe_t: f64 = safe[1].parse().unwrap();
    assert!(safe_t >= t - 1e-3 && safe_t < t + 0.1, "{safe_t} vs {t}");
    assert!(events.contains("controller,") && events.contains(",funnel_left,"));
}

#[test]
fn an_estimated_clock_on_an_asymmetric_link_is_off_by_half_the_difference() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    // 8 ms robot to controller, 2 ms back; one host, so the true offset is 0 and the
    // NTP-style estimate (robot minus controller) is (d_out - d_back) / 2 = (2 - 8) / 2 ms.
    let m = net(
        tmp.path(),
        "est",
        &[
            "--clock",
            "estimated",
            "--state-delay",
            "0.008",
            "--input-delay",
            "0.002",
        ],
    );
    assert_eq!(m["status"], "completed", "{m:#}");
    let c = &m["link"]["clock"];
    assert_eq!(c["mode"], "estimated");
    for k in ["estimated_offset_s", "offset_used_s"] {
        let o = c[k].as_f64().unwrap();
        assert!((o + 0.003).abs() < 0.001, "{k} = {o}");
    }
    // The measured tau_s carries the same bias: about 3 ms short of the link's 8 ms.
    let tau_s = &m["link"]["tau_s"];
    assert!(tau_s["min_s"].as_f64().unwrap() < 0.0065, "{tau_s}");
    assert!(tau_s["min_s"].as_f64().unwrap() > 0.004, "{tau_s}");
    // And the robot's tau_u per packet is as far above the link's 2 ms.
    let d = &m["link"]["input"]["delay"];
    assert!(d["min_s"].as_f64().unwrap() > 0.004, "{d}");
}

/// A trace flag replaces the scenario's delay model whole (Delay 1's constant 8 ms does not
/// conflict with it), and a missing trace file is refused before anything runs, named.
#[test]
fn a_trace_flag_replaces_the_scenarios_delay_and_a_missing_one_is_named() {
    let tmp = tempfile::tempdir().unwrap();
    let missing = tmp.path().join("no-such-trace.csv");
    let o = ppc(
        &[
            "net",
            &paper("delay1"),
            "--state-trace",
            missing.to_str().unwrap(),
            "--out",
            "x",
        ],
        tmp.path(),
    );
    let err = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--state-trace") && err.contains("no-such-trace.csv"),
        "{err}"
    );
    assert!(!err.contains("delay is set too"), "{err}");
    assert!(!tmp.path().join("x").exists());
}

/// Bad options of the networked commands: exit 2 before anything runs, the option named, its
/// value shown short, nothing written, never a NaN, a panic or clap's "unexpected argument"
/// for a negative number.
#[test]
fn bad_network_options_are_refused_by_name_before_anything_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let cases: [(&[&str], &str); 9] = [
        (&["net", "--state-delay", "1e300"], "--state-delay = 1e300"),
        (&["net", "--damping", "-1"], "--damping = -1"),
        (&["net", "--nice", "100"], "--nice"),
        (&["net", "--hold", "0"], "--hold = 0"),
        (&["net", "--timeout", "nan"], "--timeout = NaN"),
        (&["net", "--spin-us", "1e9"], "--spin-us"),
        (
            &["robot", "--listen", "127.0.0.1:0", "--wait", "-1"],
            "--wait = -1",
        ),
        (
            &[
                "controller",
                "--robot",
                "127.0.0.1:9",
                "--connect-timeout",
                "1e300",
            ],
            "--connect-timeout = 1e300",
        ),
        (
            &[
                "link",
                "--listen",
                "127.0.0.1:0",
                "--to",
                "127.0.0.1:9",
                "--duration",
                "-1",
            ],
            "--duration = -1",
        ),
    ];
    for (args, named) in cases {
        let o = ppc(args, tmp.path());
        let err = text(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(named), "{args:?}: {err}");
        assert_eq!(
            err.matches("--spin-us").count().min(1),
            usize::from(named == "--spin-us")
        );
        assert!(
            !err.contains("unexpected argument") && !err.contains("NaN ms"),
            "{args:?}: {err}"
        );
        assert!(err.len() < 600, "{args:?}: {} bytes", err.len());
    }
    assert_eq!(
        std::fs::read_dir(tmp.path()).unwrap().count(),
        0,
        "something was written"
    );
}

/// One input-delay bound for every front end: a PD + gravity scenario (whose law has no
/// `taubar_u` of its own) reports the scenario's `delay.input.bound` in `ppc net` as in
/// `ppc run`, and the time above it is short (the link's 8 ms stay under the 15 ms bound).
/// Before, the robot read the bound from the PPC law's
/// configuration and reported 0 with 99.99 % of the time above it.
#[test]
fn a_pd_gravity_run_has_the_same_input_delay_bound_over_the_link() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let scenario = paper("delay1");
    let pd = ["--set", "controller.kind=pd_gravity"];
    let mut args = vec!["run", scenario.as_str(), "--out", "sim", "--no-plots"];
    args.extend_from_slice(&SHORT);
    args.extend_from_slice(&pd);
    let o = ppc(&args, tmp.path());
    assert!(o.status.success(), "{}", text(&o.stderr));
    let sim = json(&tmp.path().join("sim/metrics.json"));
    let m = net(tmp.path(), "net", &pd);
    let bound = sim["input_delay"]["bound"].as_f64().unwrap();
    assert!(bound > 0.0, "{:#}", sim["input_delay"]);
    assert_eq!(m["input_delay"]["bound"], sim["input_delay"]["bound"]);
    assert_eq!(sim["input_delay"]["fraction_above_bound"], 0.0);
    // Over the network a late wake-up ages a command past the bound now and then (a few
    // percent of the time on a loaded machine, none on a quiet one); the old bound of 0 put
    // 99.99 % of the time above it.
    let above = m["input_delay"]["fraction_above_bound"].as_f64().unwrap();
    assert!(above < 0.5, "{:#}", m["input_delay"]);
}

/// `ppc key new`: 32 bytes, mode 0600, never over an existing file; a key file readable by
/// group or others, short or missing is refused with exit 2, naming the file and the fix, and
/// nothing is written.
#[test]
fn key_files_are_made_private_and_bad_ones_are_refused_by_name() {
    use std::os::unix::fs::PermissionsExt;
    let tmp = tempfile::tempdir().unwrap();
    let o = ppc(&["key", "new", "link.key"], tmp.path());
    assert!(o.status.success(), "{}", text(&o.stderr));
    let k = tmp.path().join("link.key");
    let meta = std::fs::metadata(&k).unwrap();
    assert_eq!((meta.len(), meta.permissions().mode() & 0o777), (32, 0o600));
    let before = std::fs::read(&k).unwrap();
    let o = ppc(&["key", "new", "link.key"], tmp.path());
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stderr).contains("link.key exists"),
        "{}",
        text(&o.stderr)
    );
    assert_eq!(std::fs::read(&k).unwrap(), before, "never overwritten");
    std::fs::write(tmp.path().join("short.key"), [7u8; 16]).unwrap();
    std::fs::set_permissions(
        tmp.path().join("short.key"),
        std::fs::Permissions::from_mode(0o600),
    )
    .unwrap();
    std::fs::copy(&k, tmp.path().join("open.key")).unwrap();
    std::fs::set_permissions(
        tmp.path().join("open.key"),
        std::fs::Permissions::from_mode(0o644),
    )
    .unwrap();
    for (file, says) in [
        ("open.key", "readable by group or others (mode 0644)"),
        ("short.key", "holds 16 bytes, a key is exactly 32"),
        ("missing.key", "missing.key"),
    ] {
        for cmd in [
            &["robot", "--listen", "127.0.0.1:0", "--wait", "1"][..],
            &["controller", "--robot", "127.0.0.1:9"][..],
            &["net"][..],
        ] {
            let mut args = cmd.to_vec();
            args.extend_from_slice(&["--key-file", file, "--out", "out"]);
            let o = ppc(&args, tmp.path());
            let err = text(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
            assert!(err.contains(says) && err.contains(file), "{args:?}: {err}");
            assert!(!tmp.path().join("out").exists(), "{args:?} wrote");
        }
    }
}

/// `ppc net` authenticates by default with a key of its own (nothing written outside
/// `--out`, no key file in it either); `--unauthenticated` runs today's keyless link, and
/// both ends say so once.
#[test]
fn ppc_net_authenticates_by_default_and_says_when_it_does_not() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let tmp = tempfile::tempdir().unwrap();
    let scenario = paper("delay1");
    for (out, extra, mac) in [
        ("keyed", &[][..], "hmac-sha256-128"),
        ("keyless", &["--unauthenticated"][..], "none"),
    ] {
        let mut args = vec![
            "net",
            scenario.as_str(),
            "--out",
            out,
            "--no-link",
            "--no-plots",
        ];
        args.extend_from_slice(&[
            "--set",
            "sim.t_end=0.5",
            "--set",
            "sim.control_period=0.001",
        ]);
        args.extend_from_slice(&WIDE);
        args.extend_from_slice(extra);
        let o = ppc(&args, tmp.path());
        let err = text(&o.stderr);
        assert!(o.status.success(), "{}\n{err}", text(&o.stdout));
        let m = json(&tmp.path().join(out).join("metrics.json"));
        for end in ["robot", "controller"] {
            assert_eq!(m["link"][end]["auth"]["mac"], mac, "{end}");
            let says = err
                .lines()
                .filter(|l| l.starts_with(end) && l.contains("UNAUTHENTICATED"))
                .count();
            assert_eq!(says, usize::from(mac == "none"), "{end}: {err}");
        }
        let r = &m["link"]["robot"]["inbound"]["rejects"];
        assert_eq!(r["bad_mac"], 0);
        assert_eq!(r["unauthenticated"], 0);
        assert!(
            text(&o.stdout).contains(&format!("auth    {mac}")),
            "{}",
            text(&o.stdout)
        );
    }
    let mut entries: Vec<String> = std::fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    entries.sort();
    assert_eq!(
        entries,
        ["keyed", "keyless"],
        "nothing written beside --out"
    );
    for f in common::snapshot(&tmp.path().join("keyed")).keys() {
        assert!(!f.contains("key"), "a key file in the run: {f}");
    }
}
