//! Packetised delays against hand-computed cases: which measurement and which command each
//! tick uses, the effective `tau_s` / `tau_u` sawtooths, the counters, the input delay against
//! its bound; a constant trace against the continuous constant model (a second algorithm);
//! the dry run's exact sizing; determinism; the watchdog.

use crate::common;
use std::path::Path;

use ppc_sim::{Config, RunResult, Source, simulate};

/// Writes `text` as `scenario.toml` (and `files`) into `dir` and loads it.
fn load_in(dir: &Path, text: &str, files: &[(&str, &str)], sets: &[&str]) -> Config {
    for (name, content) in files {
        std::fs::write(dir.join(name), content).unwrap();
    }
    let path = dir.join("scenario.toml");
    std::fs::write(&path, text).unwrap();
    let source = Source::from_file(&path)
        .unwrap()
        .with_overrides(&sets.iter().map(|s| s.to_string()).collect::<Vec<_>>());
    Config::load(&source).unwrap_or_else(|e| panic!("{e}"))
}

fn column(run: &RunResult, name: &str) -> Vec<f64> {
    run.recorder.column(name).unwrap()
}

/// The recording of the hand-computed case (ms): a control period of 2 ms on a 1 ms grid.
///
/// state: sent 0 -> 3;  2 -> 4.5 (seen at 5);  4 lost;  6 -> 11 (overtaken: stale);
///        8 -> 10;  10, 12, ... -> +3
/// input: sent 0 -> 2;  2 lost;  4 -> 7 (overtaken at the same tick: stale);  6 -> 6.5 (seen
///        at 7);  8 -> 8 (no delay: seen at once);  10, 12, ... -> +2
fn hand_trace() -> String {
    let mut s = String::from("direction,seq,sent,arrived\n");
    let state = [
        Some(3.0),
        Some(4.5),
        None,
        Some(11.0),
        Some(10.0),
        Some(13.0),
        Some(15.0),
        Some(17.0),
        Some(19.0),
        Some(21.0),
        Some(23.0),
    ];
    let input = [
        Some(2.0),
        None,
        Some(7.0),
        Some(6.5),
        Some(8.0),
        Some(12.0),
        Some(14.0),
        Some(16.0),
        Some(18.0),
        Some(20.0),
        Some(22.0),
    ];
    for (dir, rows) in [("state", state), ("input", input)] {
        for (k, arrived) in rows.iter().enumerate() {
            let sent = 2 * k;
            match arrived {
                Some(a) => s.push_str(&format!("{dir},{k},{},{}\n", sent as f64 / 1e3, a / 1e3)),
                None => s.push_str(&format!("{dir},{k},{},\n", sent as f64 / 1e3)),
            }
        }
    }
    s
}

const HAND: &str = r#"
name = "hand"
[delay.state]
kind = "trace"
trace = "link.csv"
[delay.input]
kind = "trace"
trace = "link.csv"
bound = 0.004
[observer]
kind = "none"
[sim]
t_end = 0.02
dt = 0.001
control_period = 0.002
record_every = 1
"#;

/// The send tick of the newest packet held at each tick 0..=20, worked out by hand from the
/// recording (the pre-history: packet 0's delay, 3 ms for the state, 2 ms for the input).
const STATE_HELD: [i64; 21] = [
    -4, -2, -2, 0, 0, 2, 2, 2, 2, 2, 8, 8, 8, 10, 10, 12, 12, 14, 14, 16, 16,
];
const INPUT_HELD: [i64; 21] = [
    -2, -2, 0, 0, 0, 0, 0, 6, 8, 8, 8, 8, 10, 10, 12, 12, 14, 14, 16, 16, 18,
];

/// Nearest-rank quantile of a list, by sorting.
fn quantile(v: &[i64], p: f64) -> i64 {
    let mut s = v.to_vec();
    s.sort();
    let rank = ((p * s.len() as f64).ceil() as usize).clamp(1, s.len());
    s[rank - 1]
}

#[test]
fn a_hand_computed_trace_gives_the_ticks_each_packet_is_used() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = load_in(dir.path(), HAND, &[("link.csv", &hand_trace())], &[]);
    // The trace path is absolute in the resolved scenario.
    let resolved = cfg.scenario().delay.state.trace.clone().unwrap();
    assert!(Path::new(&resolved).is_absolute(), "{resolved}");
    assert_eq!(
        cfg.scenario().delay.input.trace.as_deref(),
        Some(resolved.as_str())
    );
    // The controller's max_state_delay is the largest age: 7 ms (tick 9).
    assert!((cfg.controller().max_state_delay - 0.007).abs() < 1e-15);

    let run = simulate(&cfg).unwrap();
    assert_eq!(
        run.metrics.status,
        ppc_sim::RunStatus::Completed,
        "{:?}",
        run.metrics.message
    );
    let (t, tau_s, tau_u) = (
        column(&run, "t"),
        column(&run, "tau_s"),
        column(&run, "tau_u"),
    );
    assert_eq!(t.len(), 21);
    let ms = |k: i64| k as f64 / 1e3;
    for k in 0..21 {
        // The effective delays: the age of the measurement held, of the command applied.
        let ages = (k as i64 - STATE_HELD[k], k as i64 - INPUT_HELD[k]);
        assert!(
            (tau_s[k] - ms(ages.0)).abs() < 1e-12,
            "tau_s at tick {k}: {}",
            tau_s[k]
        );
        assert!(
            (tau_u[k] - ms(ages.1)).abs() < 1e-12,
            "tau_u at tick {k}: {}",
            tau_u[k]
        );
    }
    // The sawtooth of the state delay, in ms: slope 1 between arrivals, a drop at each.
    let sawtooth: Vec<i64> = (0..21).map(|k| (tau_s[k] * 1e3).round() as i64).collect();
    assert_eq!(
        sawtooth,
        [
            4, 3, 4, 3, 4, 3, 4, 5, 6, 7, 2, 3, 4, 3, 4, 3, 4, 3, 4, 3, 4
        ]
    );

    // Each control instant used the measurement stamped STATE_HELD: the proposed law's
    // z_i = (q_i(theta) - x_di(theta)) / lambda_i1(theta), q(theta) the true state at that tick
    // (the initial state before t = 0).
    let n = cfg.dof();
    let mut r = vec![0.0; n];
    for k in (0..21).step_by(2) {
        let theta = ms(STATE_HELD[k]);
        cfg.reference().value(theta, &mut r);
        for i in 0..n {
            let q = if STATE_HELD[k] < 0 {
                cfg.q0()[i]
            } else {
                column(&run, &format!("q_{}", i + 1))[STATE_HELD[k] as usize]
            };
            let expected = (q - r[i]) / cfg.position_funnel()[i].value(theta);
            let z = column(&run, &format!("z_{}", i + 1))[k];
            assert!(
                (z - expected).abs() < 1e-12,
                "tick {k} joint {}: z = {z}, expected {expected}",
                i + 1
            );
            // A measurement one step younger would give another z.
            let younger = ms(STATE_HELD[k] + 1);
            cfg.reference().value(younger, &mut r);
            let other = (q - r[i]) / cfg.position_funnel()[i].value(younger);
            assert!((z - other).abs() > 1e-6, "tick {k}: z is not sharp");
            cfg.reference().value(theta, &mut r);
        }
    }

    // Each tick applied the command computed at INPUT_HELD (held; u = 0 in the pre-history):
    // without an observer F = u_applied, bit for bit.
    for i in 1..=n {
        let (u, f) = (
            column(&run, &format!("u_{i}")),
            column(&run, &format!("f_{i}")),
        );
        for k in 0..21 {
            let applied = if INPUT_HELD[k] < 0 {
                0.0
            } else {
                u[INPUT_HELD[k] as usize]
            };
            assert_eq!(f[k], applied, "joint {i} tick {k}");
        }
    }

    // The counters: state 11 sent = 1 lost + 1 stale + 7 accepted + 2 in flight (sent at 18
    // and 20 ms, arriving after the last tick); input 11 = 1 lost + 1 stale + 8 accepted + 1.
    let link = run.metrics.link.as_ref().unwrap();
    let (sj, uj) = (link.state.as_ref().unwrap(), link.input.as_ref().unwrap());
    let (s, u) = (sj.counters, uj.counters);
    assert_eq!(
        (
            sj.kind,
            s.sent,
            s.lost,
            s.corrupted,
            s.stale,
            s.duplicate,
            s.accepted,
            s.in_flight
        ),
        ("trace", 11, 1, 0, 1, 0, 7, 2)
    );
    assert_eq!(
        (
            u.sent,
            u.lost,
            u.stale,
            u.duplicate,
            u.accepted,
            u.in_flight
        ),
        (11, 1, 1, 0, 8, 1)
    );
    // The percentiles of the ages, against a sort of the hand-computed ages.
    let state_ages: Vec<i64> = (0..21).map(|k| k as i64 - STATE_HELD[k]).collect();
    let input_ages: Vec<i64> = (0..21).map(|k| k as i64 - INPUT_HELD[k]).collect();
    for (d, ages) in [(sj, &state_ages), (uj, &input_ages)] {
        assert_eq!(d.tau_p50, ms(quantile(ages, 0.5)));
        assert_eq!(d.tau_p90, ms(quantile(ages, 0.9)));
        assert_eq!(d.tau_p99, ms(quantile(ages, 0.99)));
        assert_eq!(d.tau_max, ms(*ages.iter().max().unwrap()));
    }
    assert_eq!((sj.tau_p50, sj.tau_max), (0.004, 0.007));

    // The paper's assumption, measured: tau_u > taubar_u = 4 ms at ticks 5 and 6 only (4 ms
    // at tick 4 is not above): 2 of 21 ticks, one stretch of 2 ms from t = 5 ms.
    let d = &run.metrics.input_delay;
    assert_eq!(d.bound, 0.004);
    assert_eq!(d.fraction_above_bound, 2.0 / 21.0);
    assert!((d.longest_above_bound - 0.002).abs() < 1e-15);
    assert_eq!(d.longest_above_bound_from, Some(0.005));
    assert!((d.max - 0.006).abs() < 1e-15);
}

#[test]
fn a_constant_trace_matches_the_continuous_constant_delay() {
    // 8 ms both ways, a packet every plant step: the packets' ages are the continuous model's
    // delay at every tick (the pre-history included), and the run is the same run up to the
    // rounding of the stamps (t - 0.008 against the tick's own time).
    let table: String = std::iter::once("t,delay\n".to_string())
        .chain((0..=10).map(|k| format!("{},0.008\n", k as f64 / 10.0)))
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let text = r#"
name = "constant-trace"
[delay.state]
kind = "trace"
trace = "table.csv"
[delay.input]
kind = "trace"
trace = "table.csv"
bound = 0.015
[sim]
t_end = 1.0
record_every = 1
"#;
    let packets = simulate(&load_in(dir.path(), text, &[("table.csv", &table)], &[])).unwrap();
    let continuous = simulate(&common::load(
        "delay1",
        &["sim.t_end=1", "sim.record_every=1"],
    ))
    .unwrap();
    assert_eq!(packets.metrics.status, ppc_sim::RunStatus::Completed);
    let mut worst = 0.0f64;
    for name in [
        "tau_s", "tau_u", "q_1", "q_2", "u_1", "u_2", "f_1", "f_2", "d_hat_1",
    ] {
        let (a, b) = (column(&packets, name), column(&continuous, name));
        assert_eq!(a.len(), b.len());
        for (x, y) in a.iter().zip(&b) {
            worst = worst.max((x - y).abs());
            assert!((x - y).abs() < 1e-9, "{name}: {x} vs {y}");
        }
    }
    assert!(worst < 1e-9, "{worst}");
    let link = packets.metrics.link.unwrap();
    let s = link.state.unwrap();
    assert_eq!((s.tau_p50, s.tau_max), (0.008, 0.008));
    assert_eq!(s.counters.sent, 10_001);
    assert_eq!(s.counters.accepted, 10_001 - 80);
    assert_eq!(s.counters.in_flight, 80);
}

/// A random link with every impairment on.
const RANDOM: &str = r#"
name = "random-link"
[delay.state]
kind = "random"
delay = 0.004
jitter = 0.002
distribution = "pareto"
loss_model = "gilbert_elliott"
ge_p = 0.05
ge_r = 0.3
duplicate = 0.05
reorder = 0.05
corrupt = 0.02
[delay.input]
kind = "random"
delay = 0.003
jitter = 0.001
distribution = "normal"
loss = 0.1
duplicate = 0.05
reorder = 0.1
bound = 0.015
[robot]
torque_limit = [20.0, 10.0]
[sim]
t_end = 2.0
control_period = 0.001
"#;

#[test]
fn the_dry_run_sizes_the_link_exactly_and_the_counters_add_up() {
    let dir = tempfile::tempdir().unwrap();
    let cfg = load_in(dir.path(), RANDOM, &[], &[]);
    let dry = *cfg.tau_s().packets().unwrap().dry_run();
    let run = simulate(&cfg).unwrap();
    assert_eq!(
        run.metrics.status,
        ppc_sim::RunStatus::Completed,
        "{:?}",
        run.metrics.message
    );
    // The largest tau_s of the run is the dry run's (the controller's max_state_delay).
    let max_tau_s = column(&run, "tau_s").into_iter().fold(0.0, f64::max);
    let s = run.metrics.link.as_ref().unwrap().state.clone().unwrap();
    assert_eq!(s.tau_max, dry.max_age_ticks as f64 / 1e4);
    assert!(max_tau_s <= dry.max_age + 1e-15);
    assert_eq!(cfg.controller().max_state_delay, dry.max_age);
    // The run saw exactly the dry run's packets.
    let c = dry.counters;
    assert_eq!(
        (
            s.counters.sent,
            s.counters.lost,
            s.counters.corrupted,
            s.counters.duplicated,
            s.counters.accepted,
            s.counters.duplicate,
            s.counters.stale
        ),
        (
            c.sent,
            c.lost,
            c.corrupted,
            c.duplicated,
            c.accepted,
            c.duplicate,
            c.stale
        )
    );
    for d in [s, run.metrics.link.unwrap().input.unwrap()] {
        let c = d.counters;
        assert_eq!(c.sent, 2001);
        assert_eq!(
            c.sent + c.duplicated,
            c.lost + c.corrupted + c.accepted + c.duplicate + c.stale + c.in_flight,
            "{d:?}"
        );
        assert!(
            c.lost > 0 && c.duplicated > 0 && c.stale > 0 && c.duplicate > 0,
            "{d:?}"
        );
        assert!(d.tau_p50 <= d.tau_p90 && d.tau_p90 <= d.tau_p99 && d.tau_p99 <= d.tau_max);
    }
}

#[test]
fn the_same_seed_gives_the_same_run_bit_for_bit_and_another_seed_another() {
    let dir = tempfile::tempdir().unwrap();
    let a = simulate(&load_in(dir.path(), RANDOM, &[], &[])).unwrap();
    let b = simulate(&load_in(dir.path(), RANDOM, &[], &[])).unwrap();
    let bits = |r: &RunResult| -> Vec<u64> {
        (0..r.recorder.rows())
            .flat_map(|i| {
                r.recorder
                    .row(i)
                    .iter()
                    .map(|x| x.to_bits())
                    .collect::<Vec<_>>()
            })
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a.metrics, b.metrics);
    // noise.seed drives the link when delay.*.seed is not given; a table's own seed wins.
    let c = simulate(&load_in(dir.path(), RANDOM, &[], &["noise.seed=1"])).unwrap();
    assert_ne!(bits(&a), bits(&c));
    let d = simulate(&load_in(
        dir.path(),
        RANDOM,
        &[],
        &["noise.seed=1", "delay.state.seed=0", "delay.input.seed=0"],
    ))
    .unwrap();
    assert_eq!(bits(&a), bits(&d));
}

#[test]
fn the_watchdog_ends_the_run_as_link_lost_at_the_first_stale_control_instant() {
    // Every state packet after t = 0.1 s is lost (a trace whose rows are lost from 0.1 s on):
    // the measurement held ages from its stamp; with max_age = 20 ms the controller stops at
    // the first control instant where it is older.
    let mut trace = String::from("direction,seq,sent,arrived\n");
    for k in 0..=500 {
        let sent = k as f64 * 1e-3;
        if sent < 0.1 {
            trace.push_str(&format!("state,{k},{sent},{}\n", sent + 0.005));
        } else {
            trace.push_str(&format!("state,{k},{sent},\n"));
        }
    }
    let dir = tempfile::tempdir().unwrap();
    let text = r#"
name = "watchdog"
[delay.state]
kind = "trace"
trace = "lossy.csv"
max_age = 0.02
[sim]
t_end = 0.5
control_period = 0.001
"#;
    let cfg = load_in(dir.path(), text, &[("lossy.csv", &trace)], &[]);
    assert_eq!(cfg.controller().max_state_delay, 0.02);
    let run = simulate(&cfg).unwrap();
    assert_eq!(run.metrics.status, ppc_sim::RunStatus::LinkLost);
    // The last packet (sent at 0.099 s) arrives at 0.104 s; at 0.12 s it is 21 ms old: the
    // first control instant past 20 ms (0.119 s gives exactly 20 ms, not older).
    assert!(
        (run.metrics.t_stop - 0.12).abs() < 1e-12,
        "{}",
        run.metrics.t_stop
    );
    let m = run.metrics.message.unwrap();
    assert!(
        m.contains("link lost") && m.contains("delay.state.max_age = 0.02"),
        "{m}"
    );
    assert_eq!(run.metrics.violation, None);
    // Without the watchdog the controller accepts the whole age the trace gives.
    let text2 = text.replace("max_age = 0.02\n", "");
    let cfg2 = load_in(dir.path(), &text2, &[("lossy.csv", &trace)], &[]);
    assert!((cfg2.controller().max_state_delay - (0.5 - 0.099)).abs() < 1e-12);
}
