//! The margin search: the largest value `x` of a one-dimensional predicate ("the run holds
//! its funnel at `x`") by a coarse scan and a bisection, with batches of points fixed in
//! advance (so that the points, hence the answer, do not depend on how many threads evaluate
//! a batch), and a check of its own assumption that failure is monotone in `x`.
//!
//! # The search
//!
//! 1. **lo** (and **hi** when given): evaluated first. A failing or invalid `lo` ends the
//!    search: there is no margin above `lo`.
//! 2. **expand** (no `hi`): the distance from `lo` doubles, `lo + d 2^k`, `k = 0, 1, ...`, in
//!    rounds of [`SearchOptions::expand_batch`] points, until a round holds a point that does not
//!    pass, or up to `lo + d 2^(expand_doublings - 1)`; `d = lo` when `lo > 0`, else
//!    [`SearchOptions::expand_step`].
//! 3. **scan**: [`SearchOptions::scan`] equally spaced points strictly between `lo` and `hi`
//!    (the first point of the expansion that did not pass): a coarse look at the whole range,
//!    which is what catches a pass above a failure.
//! 4. **bisect**: with every point so far sorted by value, the *bracket* is `[a, b]`: `b` the
//!    lowest point that did not pass, `a` the highest passing point below it. Each round
//!    evaluates [`SearchOptions::per_round`] equally spaced points inside `(a, b)` and stops
//!    when `b - a <= tol(a)`, when the grid allows no point inside, or after
//!    [`SearchOptions::max_rounds`] rounds.
//!
//! The **margin** is the final `a`: every evaluated point from `lo` to it passed, and `b`, the
//! **first failing** point, did not; the true boundary lies in `[a, b]`. A passing point above
//! `b` means the predicate is not monotone on the evaluated points: every such pair is
//! reported ([`SearchResult::non_monotone`]), never hidden, and the margin stays the end of the
//! first passing run of points from `lo` (the conservative reading). An **invalid** point (its
//! scenario does not validate) is neither a pass nor a failure: when it is the first point
//! that does not pass, the margin is limited by validation ([`Limit::Invalid`]).
//!
//! On a grid (`sim.control_period` on the multiples of `sim.dt`, whole-number keys), every
//! point is snapped to the nearest grid value before it is evaluated (the requested value is
//! kept beside it), and a point already evaluated is not evaluated again.

use serde::Serialize;

/// What the predicate says at one point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Verdict {
    /// The run held its funnel.
    Pass,
    /// The run left its funnel (or diverged).
    Fail,
    /// The point could not be evaluated: its scenario does not validate (or did not run).
    Invalid,
}

/// Which step of the search evaluated a point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// The lower end.
    Lo,
    /// The upper end, as given.
    Hi,
    /// The doubling search for an upper end.
    Expand,
    /// The coarse scan.
    Scan,
    /// The bisection.
    Bisect,
}

/// One evaluated point, in evaluation order.
#[derive(Debug, Clone, Serialize)]
pub struct Evaluated<R> {
    /// The round (batch) that evaluated it, from 0.
    pub round: usize,
    /// The step of the search.
    pub phase: Phase,
    /// The value evaluated (snapped to the grid, if any).
    pub value: f64,
    /// The value the search asked for (differs from `value` when snapped).
    pub requested: f64,
    /// The predicate's answer.
    pub verdict: Verdict,
    /// What the evaluation returned with it (the run's status, its violation, ...).
    pub detail: R,
}

/// When the search stops refining: `b - a <= tol(a)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Tolerance {
    /// `tol = value`.
    Absolute(f64),
    /// `tol = max(rel |a|, floor)`.
    Relative {
        /// The relative tolerance (0.01 for 1%).
        rel: f64,
        /// The absolute floor (for a margin near 0).
        floor: f64,
    },
}

impl Tolerance {
    /// The absolute tolerance at a bracket whose passing end is `a`.
    pub fn at(&self, a: f64) -> f64 {
        match *self {
            Tolerance::Absolute(t) => t,
            Tolerance::Relative { rel, floor } => (rel * a.abs()).max(floor),
        }
    }
}

/// How to search.
#[derive(Debug, Clone)]
pub struct SearchOptions {
    /// The lower end (evaluated first).
    pub lo: f64,
    /// The upper end; `None`: found by doubling.
    pub hi: Option<f64>,
    /// The stopping tolerance.
    pub tol: Tolerance,
    /// The grid step, if the value lives on a grid.
    pub grid: Option<f64>,
    /// Points of the coarse scan.
    pub scan: usize,
    /// Points per bisection round.
    pub per_round: usize,
    /// Points per expansion round.
    pub expand_batch: usize,
    /// The first distance of the expansion when `lo <= 0`.
    pub expand_step: f64,
    /// Expansion points at most (`lo + d 2^k`, `k < expand_doublings`).
    pub expand_doublings: u32,
    /// Bisection rounds at most.
    pub max_rounds: usize,
}

impl SearchOptions {
    /// The defaults of `ppc margin`: a scan of 7 points, 3 points per bisection round
    /// (the bracket shrinks 4x a round), expansion in rounds of 4 up to `lo + 2^11 d`, at most
    /// 40 bisection rounds.
    pub fn new(lo: f64, hi: Option<f64>, tol: Tolerance) -> SearchOptions {
        SearchOptions {
            lo,
            hi,
            tol,
            grid: None,
            scan: 7,
            per_round: 3,
            expand_batch: 4,
            expand_step: 1.0,
            expand_doublings: 12,
            max_rounds: 40,
        }
    }
}

/// What limited the margin.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Limit {
    /// A point above the margin failed.
    Failure,
    /// A point above the margin does not validate.
    Invalid,
    /// `lo` itself failed: no margin.
    LoFails,
    /// `lo` itself does not validate: no margin.
    LoInvalid,
    /// No point up to the upper end failed: the margin is at least `hi`.
    NoFailure,
}

/// A passing point above a point that did not pass.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct NonMonotone {
    /// The passing value.
    pub passed: f64,
    /// The highest failing value below it.
    pub failed_below: f64,
}

/// The answer.
#[derive(Debug, Clone, Serialize)]
pub struct SearchResult<R> {
    /// The largest value such that every evaluated point from `lo` to it passed; `None` when
    /// `lo` did not pass.
    pub margin: Option<f64>,
    /// The lowest point that did not pass (fail or invalid); `None` when every point passed.
    pub first_failing: Option<f64>,
    /// What the first failing point was.
    pub limited_by: Limit,
    /// The upper end searched.
    pub hi: f64,
    /// The tolerance at the end, `tol(margin)`.
    pub tol: f64,
    /// Whether the bracket reached the tolerance (or the grid's resolution).
    pub converged: bool,
    /// Passing points above a failing one (empty: monotone on the evaluated points).
    pub non_monotone: Vec<NonMonotone>,
    /// Every evaluated point, in evaluation order.
    pub points: Vec<Evaluated<R>>,
}

impl<R> SearchResult<R> {
    /// The evaluated point at the first failing value.
    pub fn first_failing_point(&self) -> Option<&Evaluated<R>> {
        let b = self.first_failing?;
        self.points.iter().find(|p| p.value == b)
    }
}

fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-300)
}

fn snap(x: f64, grid: Option<f64>) -> f64 {
    match grid {
        Some(g) if g > 0.0 => (x / g).round() * g,
        _ => x,
    }
}

/// `(a, b)`: the highest pass below the lowest non-pass, and that non-pass, over the points
/// sorted by value; `a = None` when the lowest point does not pass, `b = None` when all pass.
fn bracket<R>(points: &[Evaluated<R>]) -> (Option<f64>, Option<(f64, Verdict)>) {
    let mut sorted: Vec<(f64, Verdict)> = points.iter().map(|p| (p.value, p.verdict)).collect();
    sorted.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut a = None;
    for (v, verdict) in sorted {
        if verdict == Verdict::Pass {
            a = Some(v);
        } else {
            return (a, Some((v, verdict)));
        }
    }
    (a, None)
}

/// Runs the search; `eval` answers a batch of values (in the given order) with one
/// `(verdict, detail)` each, or an error that ends the search (e.g. a cancellation).
pub fn search<R, E, F>(opts: &SearchOptions, mut eval: F) -> Result<SearchResult<R>, E>
where
    F: FnMut(&[f64]) -> Result<Vec<(Verdict, R)>, E>,
{
    let mut points: Vec<Evaluated<R>> = Vec::new();
    let mut round = 0usize;
    // Evaluates the requested values not yet evaluated (after snapping); returns how many.
    let mut batch = |points: &mut Vec<Evaluated<R>>,
                     round: &mut usize,
                     phase: Phase,
                     requested: &[f64]|
     -> Result<usize, E> {
        let mut todo: Vec<(f64, f64)> = Vec::new();
        for &r in requested {
            let v = snap(r, opts.grid);
            if !v.is_finite()
                || points.iter().any(|p| same(p.value, v))
                || todo.iter().any(|t| same(t.0, v))
            {
                continue;
            }
            todo.push((v, r));
        }
        if todo.is_empty() {
            return Ok(0);
        }
        let values: Vec<f64> = todo.iter().map(|t| t.0).collect();
        let answers = eval(&values)?;
        for ((value, requested), (verdict, detail)) in todo.into_iter().zip(answers) {
            points.push(Evaluated {
                round: *round,
                phase,
                value,
                requested,
                verdict,
                detail,
            });
        }
        *round += 1;
        Ok(values.len())
    };

    let lo = snap(opts.lo, opts.grid);
    let mut first = vec![opts.lo];
    if let Some(hi) = opts.hi {
        first.push(hi);
    }
    // lo and hi in one batch (hi marked as such).
    batch(&mut points, &mut round, Phase::Lo, &first)?;
    if let (Some(_), Some(p)) = (opts.hi, points.get_mut(1)) {
        p.phase = Phase::Hi;
    }
    let lo_verdict = points[0].verdict;
    if lo_verdict != Verdict::Pass {
        let (_, b) = bracket(&points);
        return Ok(SearchResult {
            margin: None,
            first_failing: b.map(|b| b.0).or(Some(lo)),
            limited_by: if lo_verdict == Verdict::Fail {
                Limit::LoFails
            } else {
                Limit::LoInvalid
            },
            hi: opts.hi.unwrap_or(lo),
            tol: opts.tol.at(lo),
            converged: true,
            non_monotone: Vec::new(),
            points,
        });
    }

    // The upper end.
    let hi = match opts.hi {
        Some(hi) => snap(hi, opts.grid),
        None => {
            let d = if lo > 0.0 { lo } else { opts.expand_step };
            let mut k = 0u32;
            let mut hi = lo;
            while k < opts.expand_doublings {
                let n = (opts.expand_doublings - k).min(opts.expand_batch.max(1) as u32);
                let values: Vec<f64> = (k..k + n).map(|j| lo + d * 2f64.powi(j as i32)).collect();
                hi = *values.last().unwrap_or(&lo);
                batch(&mut points, &mut round, Phase::Expand, &values)?;
                k += n;
                if let (_, Some((b, _))) = bracket(&points) {
                    hi = b;
                    break;
                }
            }
            snap(hi, opts.grid)
        }
    };

    // The coarse scan of [lo, hi].
    if opts.scan > 0 && hi > lo {
        let values: Vec<f64> = (1..=opts.scan)
            .map(|j| lo + (hi - lo) * j as f64 / (opts.scan + 1) as f64)
            .collect();
        batch(&mut points, &mut round, Phase::Scan, &values)?;
    }

    // Bisection.
    let mut rounds = 0;
    let converged = loop {
        let (a, b) = bracket(&points);
        let (Some(a), Some((b, _))) = (a, b) else {
            break true;
        };
        if b - a <= opts.tol.at(a) {
            break true;
        }
        if let Some(g) = opts.grid
            && b - a <= g * (1.0 + 1e-9)
        {
            break true;
        }
        if rounds >= opts.max_rounds {
            break false;
        }
        let n = opts.per_round.max(1);
        let values: Vec<f64> = (1..=n)
            .map(|j| a + (b - a) * j as f64 / (n + 1) as f64)
            .filter(|v| *v > a && *v < b)
            .collect();
        let added = batch(&mut points, &mut round, Phase::Bisect, &values)?;
        rounds += 1;
        if added == 0 {
            // The grid (or the float resolution) leaves no point inside the bracket.
            break true;
        }
    };

    let (a, b) = bracket(&points);
    let margin = a;
    let (first_failing, limited_by) = match b {
        Some((v, Verdict::Invalid)) => (Some(v), Limit::Invalid),
        Some((v, _)) => (Some(v), Limit::Failure),
        None => (None, Limit::NoFailure),
    };
    let mut non_monotone = Vec::new();
    if let Some(b) = first_failing {
        for p in points
            .iter()
            .filter(|p| p.verdict == Verdict::Pass && p.value > b)
        {
            let failed_below = points
                .iter()
                .filter(|q| q.verdict == Verdict::Fail && q.value < p.value)
                .map(|q| q.value)
                .fold(f64::NEG_INFINITY, f64::max);
            if failed_below.is_finite() {
                non_monotone.push(NonMonotone {
                    passed: p.value,
                    failed_below,
                });
            }
        }
        non_monotone.sort_by(|x, y| x.passed.total_cmp(&y.passed));
    }
    Ok(SearchResult {
        margin,
        first_failing,
        limited_by,
        hi,
        tol: opts.tol.at(margin.unwrap_or(lo)),
        converged,
        non_monotone,
        points,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(opts: &SearchOptions, pass: impl Fn(f64) -> bool) -> SearchResult<()> {
        search(opts, |vs: &[f64]| -> Result<_, ()> {
            Ok(vs
                .iter()
                .map(|&v| {
                    (
                        if pass(v) {
                            Verdict::Pass
                        } else {
                            Verdict::Fail
                        },
                        (),
                    )
                })
                .collect())
        })
        .unwrap()
    }

    #[test]
    fn threshold_found_within_tolerance() {
        let c = 0.0371;
        let opts = SearchOptions::new(
            0.008,
            None,
            Tolerance::Relative {
                rel: 0.01,
                floor: 1e-9,
            },
        );
        let r = run(&opts, |x| x <= c);
        let (m, b) = (r.margin.unwrap(), r.first_failing.unwrap());
        assert!(m <= c && c < b, "{m} {b}");
        assert!(b - m <= 0.01 * m, "{m} {b}");
        assert!(r.non_monotone.is_empty());
        assert_eq!(r.limited_by, Limit::Failure);
        assert!(r.converged);
    }

    #[test]
    fn a_failing_lo_has_no_margin() {
        let opts = SearchOptions::new(1.0, Some(2.0), Tolerance::Absolute(1e-3));
        let r = run(&opts, |x| x < 0.5);
        assert_eq!(r.margin, None);
        assert_eq!(r.limited_by, Limit::LoFails);
        assert_eq!(r.points.len(), 2);
    }

    #[test]
    fn nothing_fails_up_to_hi() {
        let opts = SearchOptions::new(0.0, Some(3.0), Tolerance::Absolute(1e-3));
        let r = run(&opts, |_| true);
        assert_eq!(r.margin, Some(3.0));
        assert_eq!(r.limited_by, Limit::NoFailure);
        assert_eq!(r.first_failing, None);
    }

    #[test]
    fn grid_points_are_snapped_and_the_bracket_is_one_step() {
        let g = 1e-4;
        let mut opts = SearchOptions::new(1e-4, Some(0.04), Tolerance::Absolute(1e-9));
        opts.grid = Some(g);
        let r = run(&opts, |x| x <= 0.02905);
        for p in &r.points {
            let k = p.value / g;
            assert!((k - k.round()).abs() < 1e-9, "{}", p.value);
        }
        let (m, b) = (r.margin.unwrap(), r.first_failing.unwrap());
        assert!(((b - m) / g - 1.0).abs() < 1e-9, "{m} {b}");
        assert!((m - 0.029).abs() < 1e-12, "{m}");
    }
}
