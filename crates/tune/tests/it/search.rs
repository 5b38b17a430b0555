//! The margin search against closed forms: a synthetic monotone predicate (the threshold is
//! known), a non-monotone one (reported), invalid points, the grid, and batches that do not
//! depend on the evaluator.

use ppc_tune::search::{Limit, Phase, SearchOptions, Tolerance, Verdict, search};

/// Runs the search on `f`, recording every batch it asks for.
fn run(
    opts: &SearchOptions,
    f: impl Fn(f64) -> Verdict,
) -> (ppc_tune::SearchResult<()>, Vec<Vec<f64>>) {
    let mut batches = Vec::new();
    let r = search(opts, |vs: &[f64]| -> Result<_, ()> {
        batches.push(vs.to_vec());
        Ok(vs.iter().map(|&v| (f(v), ())).collect())
    })
    .unwrap();
    (r, batches)
}

fn threshold(c: f64) -> impl Fn(f64) -> Verdict {
    move |x| {
        if x <= c { Verdict::Pass } else { Verdict::Fail }
    }
}

#[test]
fn the_margin_of_a_threshold_is_within_tolerance_of_it() {
    // Relative and absolute tolerances, with and without hi, lo at 0 and above.
    let cases = [
        (
            0.0,
            None,
            Tolerance::Relative {
                rel: 0.01,
                floor: 1e-6,
            },
            0.0123,
        ),
        (
            0.008,
            None,
            Tolerance::Relative {
                rel: 0.01,
                floor: 1e-6,
            },
            0.0371,
        ),
        (0.008, Some(0.1), Tolerance::Absolute(1e-5), 0.0555),
        (
            1.0,
            None,
            Tolerance::Relative {
                rel: 0.001,
                floor: 1e-9,
            },
            777.7,
        ),
        (-2.0, Some(2.0), Tolerance::Absolute(1e-4), -0.3),
    ];
    for (lo, hi, tol, c) in cases {
        let mut opts = SearchOptions::new(lo, hi, tol);
        opts.expand_step = 0.005;
        let (r, _) = run(&opts, threshold(c));
        let (m, b) = (r.margin.unwrap(), r.first_failing.unwrap());
        assert!(m <= c && c < b, "c = {c}: [{m}, {b}]");
        assert!(
            b - m <= tol.at(m) * (1.0 + 1e-12),
            "c = {c}: [{m}, {b}], tol {}",
            tol.at(m)
        );
        assert_eq!(r.limited_by, Limit::Failure);
        assert!(r.non_monotone.is_empty() && r.converged);
        // Every point at or below the margin passed, every one above c failed.
        for p in &r.points {
            assert_eq!(p.verdict == Verdict::Pass, p.value <= c, "{}", p.value);
        }
    }
}

#[test]
fn a_non_monotone_predicate_is_reported_not_hidden() {
    // Passes on [0, 0.01] and again on [0.019, 0.026]: the coarse scan of [0, 0.04] (7
    // points, every 0.005) lands on 0.02 and 0.025.
    let f = |x: f64| {
        if x <= 0.01 || (0.019..=0.026).contains(&x) {
            Verdict::Pass
        } else {
            Verdict::Fail
        }
    };
    let opts = SearchOptions::new(0.0, Some(0.04), Tolerance::Absolute(1e-5));
    let (r, _) = run(&opts, f);
    let (m, b) = (r.margin.unwrap(), r.first_failing.unwrap());
    // The margin is the end of the first passing range from lo.
    assert!(m <= 0.01 && b > 0.01 && b - m <= 1e-5, "[{m}, {b}]");
    let passed: Vec<f64> = r.non_monotone.iter().map(|n| n.passed).collect();
    assert!(passed.iter().any(|p| (p - 0.02).abs() < 1e-9), "{passed:?}");
    assert!(
        passed.iter().any(|p| (p - 0.025).abs() < 1e-9),
        "{passed:?}"
    );
    for n in &r.non_monotone {
        assert!(n.failed_below < n.passed && f(n.failed_below) == Verdict::Fail);
    }
    // The same predicate seen only through a monotone range: no report.
    let opts = SearchOptions::new(0.0, Some(0.015), Tolerance::Absolute(1e-5));
    assert!(run(&opts, f).0.non_monotone.is_empty());
}

#[test]
fn invalid_points_limit_the_margin_and_are_kept() {
    // Valid up to 0.015 (say, a delay bound), passing up to 0.03: the margin is limited by
    // validation, not by a failure.
    let f = |x: f64| {
        if x > 0.015 {
            Verdict::Invalid
        } else {
            Verdict::Pass
        }
    };
    let opts = SearchOptions::new(
        0.008,
        None,
        Tolerance::Relative {
            rel: 0.01,
            floor: 1e-6,
        },
    );
    let (r, _) = run(&opts, f);
    assert_eq!(r.limited_by, Limit::Invalid);
    let (m, b) = (r.margin.unwrap(), r.first_failing.unwrap());
    assert!(
        m <= 0.015 && b > 0.015 && b - m <= 0.01 * m + 1e-15,
        "[{m}, {b}]"
    );
    assert!(r.points.iter().any(|p| p.verdict == Verdict::Invalid));
    // An invalid lo: no margin.
    let (r, _) = run(&opts, |_| Verdict::Invalid);
    assert_eq!((r.margin, r.limited_by), (None, Limit::LoInvalid));
}

#[test]
fn the_expansion_doubles_and_stops_at_its_limit() {
    let mut opts = SearchOptions::new(0.0, None, Tolerance::Absolute(1e-3));
    opts.expand_step = 1.0;
    opts.expand_doublings = 6;
    let (r, batches) = run(&opts, |_| Verdict::Pass);
    assert_eq!(r.limited_by, Limit::NoFailure);
    assert_eq!(r.margin, Some(32.0));
    assert_eq!(batches[1], vec![1.0, 2.0, 4.0, 8.0]);
    assert_eq!(batches[2], vec![16.0, 32.0]);
    assert!(r.points.iter().any(|p| p.phase == Phase::Scan));
}

#[test]
fn batches_are_fixed_by_the_options_alone() {
    // Two predicates with the same answers at every point ask for the same batches: the
    // points depend on the answers and the options only (not on who evaluates them, or how
    // many at a time).
    let opts = SearchOptions::new(
        0.008,
        None,
        Tolerance::Relative {
            rel: 0.01,
            floor: 1e-6,
        },
    );
    let (a, ba) = run(&opts, threshold(0.0291));
    let (b, bb) = run(&opts, |x| threshold(0.0291)(x));
    assert_eq!(ba, bb);
    assert_eq!(a.margin, b.margin);
    // lo first, then the expansion in rounds of 4 (0.016, 0.024, 0.04, 0.072: 0.04 fails),
    // the scan of 7 over [0.008, 0.04] without the two already evaluated (0.016, 0.024),
    // bisection rounds of 3.
    assert_eq!(ba[0], vec![0.008]);
    let expected = [0.016, 0.024, 0.04, 0.072];
    assert_eq!(ba[1].len(), 4);
    assert!(
        ba[1]
            .iter()
            .zip(expected)
            .all(|(a, b)| (a - b).abs() < 1e-15),
        "{:?}",
        ba[1]
    );
    assert_eq!(ba[2].len(), 5);
    assert!(ba[2].iter().all(|v| !ba[1].contains(v)));
    assert!(ba[3..].iter().all(|b| b.len() == 3));
}

#[test]
fn on_a_grid_the_answer_is_exact_to_one_step() {
    let dt = 1e-4;
    let mut opts = SearchOptions::new(1.7e-4, None, Tolerance::Absolute(1e-9));
    opts.grid = Some(dt);
    let (r, _) = run(&opts, threshold(0.00973));
    for p in &r.points {
        let k = p.value / dt;
        assert!(
            (k - k.round()).abs() < 1e-9,
            "{} is not on the grid",
            p.value
        );
    }
    // lo = 1.7e-4 was snapped to the nearest multiple, 2e-4.
    assert!((r.points[0].value - 2e-4).abs() < 1e-15);
    assert_eq!(r.points[0].requested, 1.7e-4);
    let (m, b) = (r.margin.unwrap(), r.first_failing.unwrap());
    assert!(
        (m - 0.0097).abs() < 1e-12 && (b - 0.0098).abs() < 1e-12,
        "[{m}, {b}]"
    );
}
