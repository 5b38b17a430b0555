//! Exact decisions: determinism, stream independence, the fixed draw budget, golden values,
//! the rate model's closed form and trace-driven decisions.

use ppc_link::model::{draw, jitter_variate, unit};
use ppc_link::{
    DRAWS_PER_PACKET, Decision, Direction, Impairment, JitterDistribution, LinkError, LinkParams,
    LossModel, Trace,
};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};

fn run(p: &LinkParams, seed: u64, dir: Direction, n: usize) -> Vec<Decision> {
    let mut link = Impairment::new(p, seed, dir).unwrap();
    (0..n).map(|k| link.decide(k as f64 * 1e-3, 64)).collect()
}

fn busy() -> LinkParams {
    LinkParams {
        delay: 0.01,
        jitter: 0.002,
        distribution: Some(JitterDistribution::Normal),
        loss: 0.1,
        duplicate: 0.5,
        corrupt: 0.5,
        reorder: 0.1,
        ..LinkParams::default()
    }
}

#[test]
fn same_seed_same_decisions_and_seeds_and_directions_differ() {
    let p = busy();
    let a = run(&p, 7, Direction::State, 5000);
    assert_eq!(a, run(&p, 7, Direction::State, 5000));
    assert_ne!(a, run(&p, 8, Direction::State, 5000));
    assert_ne!(a, run(&p, 7, Direction::Input, 5000));
}

#[test]
fn direction_streams_are_uncorrelated() {
    // The uniform jitter of the two directions of one seed: sample correlation within
    // 5 / sqrt(N) of 0.
    let p = LinkParams {
        delay: 1.0,
        jitter: 1.0,
        ..LinkParams::default()
    };
    let n = 50_000;
    let s: Vec<f64> = run(&p, 3, Direction::State, n)
        .iter()
        .map(|d| d.delay)
        .collect();
    let i: Vec<f64> = run(&p, 3, Direction::Input, n)
        .iter()
        .map(|d| d.delay)
        .collect();
    let (ms, mi) = (
        s.iter().sum::<f64>() / n as f64,
        i.iter().sum::<f64>() / n as f64,
    );
    let cov: f64 = s
        .iter()
        .zip(&i)
        .map(|(a, b)| (a - ms) * (b - mi))
        .sum::<f64>()
        / n as f64;
    let vs: f64 = s.iter().map(|a| (a - ms).powi(2)).sum::<f64>() / n as f64;
    let vi: f64 = i.iter().map(|b| (b - mi).powi(2)).sum::<f64>() / n as f64;
    let r = cov / (vs * vi).sqrt();
    assert!(r.abs() < 5.0 / (n as f64).sqrt(), "correlation {r}");
    // Lag-one correlation within one stream too.
    let lag: f64 = s.windows(2).map(|w| (w[0] - ms) * (w[1] - ms)).sum::<f64>() / n as f64 / vs;
    assert!(
        lag.abs() < 5.0 / (n as f64).sqrt(),
        "lag-1 correlation {lag}"
    );
}

#[test]
fn every_packet_consumes_the_same_draws() {
    // Changing what is drawn for (loss, duplication, corruption, the loss model) must not
    // shift the jitter of any delivered packet: packet k always reads words [20k, 20k + 20).
    let base = LinkParams {
        delay: 0.01,
        jitter: 0.003,
        ..LinkParams::default()
    };
    let plain = run(&base, 99, Direction::Input, 3000);
    let variants = [
        LinkParams {
            loss: 0.3,
            ..base.clone()
        },
        LinkParams {
            duplicate: 0.7,
            corrupt: 0.4,
            ..base.clone()
        },
        LinkParams {
            loss_model: Some(LossModel::GilbertElliott),
            ge_p: Some(0.1),
            ge_r: Some(0.3),
            loss_bad: Some(0.9),
            ..base.clone()
        },
    ];
    for v in &variants {
        let other = run(v, 99, Direction::Input, 3000);
        let mut compared = 0;
        for (a, b) in plain.iter().zip(&other) {
            if !b.lost {
                assert_eq!(a.delay, b.delay);
                compared += 1;
            }
        }
        assert!(compared > 1000);
    }
    // Seeking the raw stream to packet k's words reproduces its jitter.
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    rng.set_stream(Direction::Input.stream());
    for k in [0usize, 1, 17, 2999] {
        rng.set_word_pos((2 * DRAWS_PER_PACKET * k) as u128);
        let words: Vec<u64> = (0..DRAWS_PER_PACKET).map(|_| rng.next_u64()).collect();
        let x = jitter_variate(
            JitterDistribution::Uniform,
            unit(words[draw::JITTER_U]),
            0.0,
            0.0,
        );
        assert_eq!(plain[k].delay, (0.01 + 0.003 * x).max(0.0), "packet {k}");
    }
}

/// The first decisions of seed 7, `state` stream, `busy()` parameters, 64-byte packets:
/// derived here from the raw ChaCha8 words by the formulas of the docs (a second
/// implementation), and pinned as literals (computed once with this crate, rand_chacha
/// 0.10.0) so that a change of the generator, the draw order or a formula shows up.
#[test]
fn golden_decisions() {
    let p = busy();
    let got = run(&p, 7, Direction::State, 30);

    let mut rng = ChaCha8Rng::seed_from_u64(7);
    rng.set_stream(16);
    for (k, g) in got.iter().enumerate() {
        let w: Vec<f64> = (0..10).map(|_| unit(rng.next_u64())).collect();
        let lost = w[1] < 0.1;
        let z = (-2.0 * (1.0 - w[2]).ln()).sqrt() * (2.0 * std::f64::consts::PI * w[3]).cos();
        let prop = (0.01 + 0.002 * z).max(0.0);
        let delay = if lost || w[7] >= 0.1 { prop } else { 0.0 };
        let zc = (-2.0 * (1.0 - w[5]).ln()).sqrt() * (2.0 * std::f64::consts::PI * w[6]).cos();
        let dup = (!lost && w[4] < 0.5).then(|| (0.01 + 0.002 * zc).max(0.0));
        let bit = (!lost && w[8] < 0.5).then(|| (w[9] * 512.0) as usize);
        assert_eq!(g.lost, lost, "packet {k}");
        assert!(
            (g.delay - delay).abs() < 1e-15,
            "packet {k}: {} vs {delay}",
            g.delay
        );
        assert_eq!(g.duplicate.is_some(), dup.is_some(), "packet {k}");
        if let (Some(a), Some(b)) = (g.duplicate, dup) {
            assert!((a - b).abs() < 1e-15);
        }
        assert_eq!(g.corrupt_bit, bit, "packet {k}");
    }

    // Packets 0 to 5: packet 0 duplicated and corrupted, 5 lost (a lost packet keeps its
    // drawn propagation delay, for the logs).
    let golden = [
        Decision {
            lost: false,
            delay: 0.012039388354180966,
            duplicate: Some(0.011192682833277828),
            corrupt_bit: Some(351),
        },
        Decision {
            lost: false,
            delay: 0.014168510122995623,
            duplicate: Some(0.007038805285258005),
            corrupt_bit: None,
        },
        Decision {
            lost: false,
            delay: 0.008077147588792298,
            duplicate: None,
            corrupt_bit: Some(386),
        },
        Decision {
            lost: false,
            delay: 0.011103940511990474,
            duplicate: None,
            corrupt_bit: Some(293),
        },
        Decision {
            lost: false,
            delay: 0.01194666310812419,
            duplicate: Some(0.012302982407809896),
            corrupt_bit: None,
        },
        Decision {
            lost: true,
            delay: 0.00941999740524476,
            duplicate: None,
            corrupt_bit: None,
        },
    ];
    assert_eq!(got[..6], golden);
    // The first packet sent on the reorder path (delay exactly 0).
    let more = run(&p, 7, Direction::State, 200);
    let first = more.iter().position(|d| !d.lost && d.delay == 0.0);
    assert_eq!(first, Some(36));
    assert_eq!(
        more[36],
        Decision {
            lost: false,
            delay: 0.0,
            duplicate: Some(0.009342207316551682),
            corrupt_bit: None
        }
    );
}

#[test]
fn rate_queues_packets_behind_each_other() {
    // 8000 bit/s, 100-byte packets: 0.1 s each on the link. Sent every 10 ms, packet k waits
    // for the k before it: it leaves the link at (k + 1) 0.1 and its delay is
    // (k + 1) 0.1 - k 0.01 + delay.
    let p = LinkParams {
        delay: 0.005,
        rate_bps: Some(8000.0),
        ..LinkParams::default()
    };
    let mut link = Impairment::new(&p, 1, Direction::State).unwrap();
    for k in 0..20 {
        let t = k as f64 * 0.01;
        let d = link.decide(t, 100);
        let expected = (k + 1) as f64 * 0.1 - t + 0.005;
        assert!(
            (d.delay - expected).abs() < 1e-12,
            "packet {k}: {} vs {expected}",
            d.delay
        );
    }
    // After an idle gap the link is free again: only the packet's own 0.1 s.
    let d = link.decide(100.0, 100);
    assert!((d.delay - 0.105).abs() < 1e-12);
    // A duplicate is serialised after its original; lost packets do not occupy the link.
    let p = LinkParams {
        rate_bps: Some(8000.0),
        duplicate: 1.0,
        ..LinkParams::default()
    };
    let mut link = Impairment::new(&p, 1, Direction::State).unwrap();
    let d = link.decide(0.0, 100);
    assert!((d.delay - 0.1).abs() < 1e-12 && (d.duplicate.unwrap() - 0.2).abs() < 1e-12);
    let d = link.decide(0.0, 100);
    assert!(
        (d.delay - 0.3).abs() < 1e-12,
        "behind the first packet and its copy"
    );
    let p = LinkParams {
        rate_bps: Some(8000.0),
        loss: 1.0,
        ..LinkParams::default()
    };
    let mut link = Impairment::new(&p, 1, Direction::State).unwrap();
    assert!((0..5).all(|_| link.decide(0.0, 100).lost));
}

#[test]
fn trace_drives_delay_and_loss() {
    let trace = Trace::from_rows(&[(0.0, Some(0.010)), (1.0, None), (2.0, Some(0.030))]).unwrap();
    let p = LinkParams {
        trace: Some("in-memory".into()),
        ..LinkParams::default()
    };
    let mut link = Impairment::with_trace(&p, Some(trace.clone()), 5, Direction::State).unwrap();
    let d0 = link.decide(0.0, 10);
    assert_eq!((d0.lost, d0.delay), (false, 0.010));
    let d1 = link.decide(0.5, 10);
    assert!(!d1.lost && (d1.delay - 0.015).abs() < 1e-15);
    let d2 = link.decide(0.9, 10);
    assert!(d2.lost, "nearest row (t = 1) is lost");
    let d3 = link.decide(3.0, 10);
    assert_eq!((d3.lost, d3.delay), (false, 0.030));
    // Reordering still applies on top of a trace.
    let p = LinkParams {
        trace: Some("in-memory".into()),
        reorder: 1.0,
        ..LinkParams::default()
    };
    let mut link = Impairment::with_trace(&p, Some(trace.clone()), 5, Direction::State).unwrap();
    assert_eq!(link.decide(0.0, 10).delay, 0.0);
    // A trace without the parameter, or the reverse, is an error.
    let e = Impairment::with_trace(&LinkParams::default(), Some(trace), 5, Direction::State);
    assert!(matches!(e, Err(LinkError::TraceMismatch(_))));
    let e = Impairment::with_trace(&p, None, 5, Direction::State);
    assert!(matches!(e, Err(LinkError::TraceMismatch(_))));
}

#[test]
fn invalid_parameters_and_odd_times_are_handled() {
    let bad = LinkParams {
        loss: -0.5,
        ..LinkParams::default()
    };
    match Impairment::new(&bad, 0, Direction::State) {
        Err(LinkError::Param(e)) => assert_eq!(e.field, "loss"),
        other => panic!("{other:?}"),
    }
    let missing = LinkParams {
        trace: Some("/nonexistent/trace.csv".into()),
        ..LinkParams::default()
    };
    let e = Impairment::new(&missing, 0, Direction::State)
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("/nonexistent/trace.csv: "), "{e}");
    // A NaN send time is taken as the previous one: finite decisions, nothing panics.
    let p = LinkParams {
        rate_bps: Some(1e3),
        jitter: 0.01,
        delay: 0.01,
        ..LinkParams::default()
    };
    let mut link = Impairment::new(&p, 0, Direction::State).unwrap();
    for t in [f64::NAN, 0.0, f64::INFINITY, -1.0, f64::NEG_INFINITY] {
        let d = link.decide(t, 1500);
        assert!(d.delay.is_finite() && d.delay >= 0.0, "{t}: {d:?}");
    }
    assert_eq!(link.packets(), 5);
}
