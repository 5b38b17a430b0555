//! Statistics of the impairment models over 1e5 packets against closed forms.
//!
//! Tolerances are 5 standard errors of the estimator (binomial for rates and empirical CDF
//! values, the Markov chain's asymptotic variance for the Gilbert-Elliott loss rate): a test
//! fails by chance with probability below 1e-6, and the seeds are fixed anyway.

use ppc_link::{Decision, Direction, Impairment, JitterDistribution, LinkParams, LossModel};

const N: usize = 100_000;

fn decisions(p: &LinkParams, seed: u64, len: usize) -> Vec<Decision> {
    let mut link = Impairment::new(p, seed, Direction::State).unwrap();
    (0..N).map(|k| link.decide(k as f64 * 1e-3, len)).collect()
}

/// Asserts `count / n` is within 5 binomial standard errors of `p`.
fn assert_rate(count: usize, n: usize, p: f64, what: &str) {
    let rate = count as f64 / n as f64;
    let tol = 5.0 * (p * (1.0 - p) / n as f64).sqrt();
    assert!(
        (rate - p).abs() <= tol,
        "{what}: rate {rate} vs {p} (tolerance {tol})"
    );
}

fn delays(d: &[Decision]) -> Vec<f64> {
    d.iter().filter(|d| !d.lost).map(|d| d.delay).collect()
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len() as f64
}

/// The empirical CDF at `x` equals `q` within 5 binomial standard errors.
fn assert_cdf(samples: &[f64], x: f64, q: f64, what: &str) {
    let below = samples.iter().filter(|&&s| s <= x).count();
    assert_rate(below, samples.len(), q, &format!("{what}: P(delay <= {x})"));
}

#[test]
fn bernoulli_loss_rate() {
    for (loss, seed) in [(0.1, 1), (0.01, 2), (0.5, 3)] {
        let p = LinkParams {
            loss,
            ..LinkParams::default()
        };
        let d = decisions(&p, seed, 100);
        let lost = d.iter().filter(|d| d.lost).count();
        assert_rate(lost, N, loss, "loss");
        // Lost packets carry nothing else.
        assert!(
            d.iter()
                .filter(|d| d.lost)
                .all(|d| d.duplicate.is_none() && d.corrupt_bit.is_none())
        );
    }
    let all = LinkParams {
        loss: 1.0,
        ..LinkParams::default()
    };
    assert!(decisions(&all, 4, 10).iter().all(|d| d.lost));
    assert!(
        decisions(&LinkParams::default(), 4, 10)
            .iter()
            .all(|d| !d.lost && d.delay == 0.0)
    );
}

fn gilbert_elliott(p: f64, r: f64, good: f64, bad: f64) -> LinkParams {
    LinkParams {
        loss_model: Some(LossModel::GilbertElliott),
        ge_p: Some(p),
        ge_r: Some(r),
        loss_good: Some(good),
        loss_bad: Some(bad),
        ..LinkParams::default()
    }
}

#[test]
fn gilbert_elliott_stationary_loss_rate() {
    for (p, r, good, bad, seed) in [
        (0.05, 0.25, 0.01, 0.8, 11),
        (0.01, 0.5, 0.0, 1.0, 12),
        (0.2, 0.2, 0.1, 0.6, 13),
    ] {
        let d = decisions(&gilbert_elliott(p, r, good, bad), seed, 100);
        let lost = d.iter().filter(|d| d.lost).count() as f64 / N as f64;
        let pi_bad = p / (p + r);
        let pi_good = 1.0 - pi_bad;
        let m = pi_bad * bad + pi_good * good;
        // Asymptotic variance of the mean of a loss indicator driven by a two-state chain:
        // Var = m (1 - m) + 2 (bad - good)^2 pi_bad pi_good lambda / (1 - lambda), with
        // lambda = 1 - p - r the chain's second eigenvalue (Cov(L_0, L_k) decays as lambda^k).
        let lambda = 1.0 - p - r;
        let var =
            m * (1.0 - m) + 2.0 * (bad - good).powi(2) * pi_bad * pi_good * lambda / (1.0 - lambda);
        let tol = 5.0 * (var / N as f64).sqrt();
        assert!(
            (lost - m).abs() <= tol,
            "p {p} r {r}: loss rate {lost} vs {m} (tolerance {tol})"
        );
    }
}

#[test]
fn gilbert_elliott_mean_burst_length_is_one_over_r() {
    // loss_bad = 1, loss_good = 0: a burst of losses is a stay in the bad state, geometric
    // with mean 1 / r and standard deviation sqrt(1 - r) / r.
    let (p, r) = (0.02, 0.2);
    let d = decisions(&gilbert_elliott(p, r, 0.0, 1.0), 21, 100);
    let mut bursts = Vec::new();
    let mut run = 0usize;
    for x in &d {
        if x.lost {
            run += 1;
        } else if run > 0 {
            bursts.push(run as f64);
            run = 0;
        }
    }
    let m = mean(&bursts);
    let tol = 5.0 * (1.0 - r).sqrt() / r / (bursts.len() as f64).sqrt();
    assert!(
        (m - 1.0 / r).abs() <= tol,
        "mean burst {m} vs {} (tolerance {tol}, {} bursts)",
        1.0 / r,
        bursts.len()
    );
    // Number of bursts: one per good-to-bad transition, a renewal process whose cycle (a good
    // stay, then a bad one) has mean mu = 1/p + 1/r and variance s2 = (1-p)/p^2 + (1-r)/r^2:
    // N / mu bursts with variance N s2 / mu^3.
    let mu = 1.0 / p + 1.0 / r;
    let s2 = (1.0 - p) / (p * p) + (1.0 - r) / (r * r);
    let expected = N as f64 / mu;
    let tol = 5.0 * (N as f64 * s2 / mu.powi(3)).sqrt();
    assert!(
        (bursts.len() as f64 - expected).abs() <= tol,
        "{} bursts vs {expected} (tolerance {tol})",
        bursts.len()
    );
}

#[test]
fn uniform_jitter_mean_and_quantiles() {
    let (delay, jitter) = (0.010, 0.004);
    let p = LinkParams {
        delay,
        jitter,
        ..LinkParams::default()
    };
    let x = delays(&decisions(&p, 31, 100));
    let sd = jitter / 3f64.sqrt();
    assert!(
        (mean(&x) - delay).abs() <= 5.0 * sd / (N as f64).sqrt(),
        "mean {}",
        mean(&x)
    );
    let (lo, hi) = x
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
    assert!(
        lo >= delay - jitter && hi < delay + jitter,
        "range [{lo}, {hi}]"
    );
    for q in [0.01, 0.1, 0.5, 0.9, 0.99] {
        assert_cdf(&x, delay + jitter * (2.0 * q - 1.0), q, "uniform");
    }
}

#[test]
fn uniform_jitter_clamps_at_zero() {
    // delay 1 ms, jitter 3 ms: P(delay = 0) = (jitter - delay) / (2 jitter) = 1/3 and
    // E[max(0, delay + jitter (2U - 1))] = (delay + jitter)^2 / (4 jitter).
    let (delay, jitter) = (0.001, 0.003);
    let p = LinkParams {
        delay,
        jitter,
        ..LinkParams::default()
    };
    let x = delays(&decisions(&p, 32, 100));
    assert!(x.iter().all(|&v| v >= 0.0));
    assert_rate(
        x.iter().filter(|&&v| v == 0.0).count(),
        N,
        1.0 / 3.0,
        "clamped",
    );
    let m = (delay + jitter).powi(2) / (4.0 * jitter);
    // Standard deviation of the clamped variable < its range / 2 = (delay + jitter) / 2.
    assert!(
        (mean(&x) - m).abs() <= 5.0 * (delay + jitter) / 2.0 / (N as f64).sqrt(),
        "mean {} vs {m}",
        mean(&x)
    );
}

#[test]
fn normal_jitter_mean_sd_and_quantiles() {
    let (delay, jitter) = (0.050, 0.005);
    let p = LinkParams {
        delay,
        jitter,
        distribution: Some(JitterDistribution::Normal),
        ..LinkParams::default()
    };
    let x = delays(&decisions(&p, 41, 100));
    let m = mean(&x);
    assert!(
        (m - delay).abs() <= 5.0 * jitter / (N as f64).sqrt(),
        "mean {m}"
    );
    let var = x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (N as f64 - 1.0);
    // Var of the sample variance of a normal: 2 sigma^4 / (N - 1).
    let tol = 5.0 * (2.0 / (N as f64 - 1.0)).sqrt() * jitter * jitter;
    assert!((var - jitter * jitter).abs() <= tol, "variance {var}");
    // Standard normal quantiles z_q.
    for (q, z) in [
        (0.01, -2.326_347_874_040_840_8),
        (0.1, -1.281_551_565_544_600_5),
        (0.5, 0.0),
        (0.9, 1.281_551_565_544_600_5),
        (0.99, 2.326_347_874_040_840_8),
    ] {
        assert_cdf(&x, delay + jitter * z, q, "normal");
    }
}

#[test]
fn pareto_jitter_mean_and_quantiles() {
    // Lomax tail: extra = jitter ((1 - U)^(-1/a) - 1); mean jitter / (a - 1), variance
    // jitter^2 a / ((a - 1)^2 (a - 2)) for a > 2, quantile jitter ((1 - q)^(-1/a) - 1).
    let (delay, jitter) = (0.005, 0.002);
    for (a, seed) in [(3.0, 51), (4.5, 52)] {
        let p = LinkParams {
            delay,
            jitter,
            distribution: Some(JitterDistribution::Pareto),
            pareto_shape: Some(a),
            ..LinkParams::default()
        };
        let x = delays(&decisions(&p, seed, 100));
        assert!(x.iter().all(|&v| v >= delay));
        let m = mean(&x);
        let sd = jitter * (a / ((a - 1.0) * (a - 1.0) * (a - 2.0))).sqrt();
        let expected = delay + jitter / (a - 1.0);
        assert!(
            (m - expected).abs() <= 5.0 * sd / (N as f64).sqrt(),
            "shape {a}: mean {m} vs {expected}"
        );
        for q in [0.1f64, 0.5, 0.9, 0.99, 0.999] {
            assert_cdf(
                &x,
                delay + jitter * ((1.0 - q).powf(-1.0 / a) - 1.0),
                q,
                "pareto",
            );
        }
    }
    // The default shape is 3.
    let p3 = LinkParams {
        delay,
        jitter,
        distribution: Some(JitterDistribution::Pareto),
        ..LinkParams::default()
    };
    let explicit = LinkParams {
        pareto_shape: Some(3.0),
        ..p3.clone()
    };
    assert_eq!(
        decisions(&p3, 51, 1)[..100],
        decisions(&explicit, 51, 1)[..100]
    );
}

#[test]
fn duplicate_reorder_and_corrupt_rates() {
    let len = 200;
    let p = LinkParams {
        delay: 0.02,
        jitter: 0.005,
        loss: 0.2,
        duplicate: 0.1,
        reorder: 0.05,
        corrupt: 0.03,
        ..LinkParams::default()
    };
    let d = decisions(&p, 61, len);
    let delivered: Vec<&Decision> = d.iter().filter(|d| !d.lost).collect();
    let n = delivered.len();
    assert_rate(n, N, 0.8, "delivered");
    assert_rate(
        delivered.iter().filter(|d| d.duplicate.is_some()).count(),
        n,
        0.1,
        "duplicate",
    );
    // Reordered packets skip the propagation delay: with no rate, delay exactly 0 (the others
    // are >= 15 ms).
    assert_rate(
        delivered.iter().filter(|d| d.delay == 0.0).count(),
        n,
        0.05,
        "reorder",
    );
    assert!(delivered.iter().all(|d| d.delay == 0.0 || d.delay >= 0.015));
    // The copy is never sent on the reorder path: its delay is drawn like any other.
    let copies: Vec<f64> = delivered.iter().filter_map(|d| d.duplicate).collect();
    assert!(copies.iter().all(|&c| (0.015..0.025).contains(&c)));
    assert!(
        (mean(&copies) - 0.02).abs() < 5.0 * 0.005 / 3f64.sqrt() / (copies.len() as f64).sqrt()
    );
    let bits: Vec<usize> = delivered.iter().filter_map(|d| d.corrupt_bit).collect();
    assert_rate(bits.len(), n, 0.03, "corrupt");
    assert!(bits.iter().all(|&b| b < 8 * len));
    // Uniform over 0..8 len: mean (8 len - 1) / 2, standard deviation about 8 len / sqrt(12).
    let bm = bits.iter().map(|&b| b as f64).sum::<f64>() / bits.len() as f64;
    let tol = 5.0 * 8.0 * len as f64 / 12f64.sqrt() / (bits.len() as f64).sqrt();
    assert!(
        (bm - (8.0 * len as f64 - 1.0) / 2.0).abs() <= tol,
        "bit mean {bm}"
    );
    // An empty datagram has no bit to flip.
    let always = LinkParams {
        corrupt: 1.0,
        ..LinkParams::default()
    };
    let mut link = Impairment::new(&always, 1, Direction::Input).unwrap();
    assert_eq!(link.decide(0.0, 0).corrupt_bit, None);
    assert!(link.decide(0.0, 1).corrupt_bit.is_some_and(|b| b < 8));
}
