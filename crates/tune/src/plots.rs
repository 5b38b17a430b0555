//! The figures: the points of a margin search, and the convergence of a tuning.

use ppc_plot::{Figure, Panel, Series, Style};

use crate::margin::MarginReport;
use crate::search::Verdict;

/// Isolated points (drawn as dots): every point between two gaps.
fn dots(label: &str, pts: &[(f64, f64)], style: Style) -> Series {
    let mut x = Vec::with_capacity(pts.len() * 2);
    let mut y = Vec::with_capacity(pts.len() * 2);
    for &(a, b) in pts {
        x.push(a);
        y.push(b);
        x.push(f64::NAN);
        y.push(f64::NAN);
    }
    Series::new(label, x, y, style)
}

/// A vertical line at `x` from `lo` to `hi`.
fn vline(label: &str, x: f64, lo: f64, hi: f64) -> Series {
    Series::new(label, vec![x, x], vec![lo, hi], Style::Bound)
}

/// The margin search: `max |e|/lambda_1` at every evaluated value (inside, left, invalid),
/// the margin and the first failing value; and the value evaluated at each step.
pub fn margin_figure(r: &MarginReport) -> Figure {
    let ratio = |p: &crate::search::Evaluated<crate::margin::PointDetail>| {
        p.detail.max_error_over_bound.unwrap_or(0.0)
    };
    let by = |v: Verdict| -> Vec<(f64, f64)> {
        r.points
            .iter()
            .filter(|p| p.verdict == v)
            .map(|p| (p.value, ratio(p)))
            .collect()
    };
    let (pass, fail, invalid) = (by(Verdict::Pass), by(Verdict::Fail), by(Verdict::Invalid));
    let mut sorted: Vec<(f64, f64)> = r
        .points
        .iter()
        .filter(|p| p.verdict != Verdict::Invalid)
        .map(|p| (p.value, ratio(p)))
        .collect();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let top = sorted.iter().map(|p| p.1).fold(1.0, f64::max);
    let mut p1 = Panel::new(
        format!(
            "{}: the largest true error over its funnel at each evaluated value",
            r.over
        ),
        format!("{} (searched value)", r.over),
        "max |eᵢ|/λᵢ₁ (up to the stop)",
    )
    .with(Series::new(
        "",
        sorted.iter().map(|p| p.0).collect(),
        sorted.iter().map(|p| p.1).collect(),
        Style::Dashed(0),
    ))
    .with(dots("inside the funnel", &pass, Style::Solid(2)))
    .with(dots("left the funnel", &fail, Style::Solid(1)))
    .with(dots("invalid (drawn at 0)", &invalid, Style::Solid(6)));
    let (x0, x1) = r
        .points
        .iter()
        .map(|p| p.value)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if x0.is_finite() && x1 > x0 {
        p1 = p1.with(Series::new(
            "|e|/λ = 1",
            vec![x0, x1],
            vec![1.0, 1.0],
            Style::Bound,
        ));
    }
    if let Some(m) = r.margin {
        p1 = p1.with(vline("margin", m, 0.0, top));
    }
    let order: Vec<(f64, f64)> = r
        .points
        .iter()
        .enumerate()
        .map(|(i, p)| ((i + 1) as f64, p.value))
        .collect();
    let mut p2 = Panel::new(
        "The search: value evaluated at each step (lo, expansion, coarse scan, bisection)",
        "evaluation",
        format!("{} (searched value)", r.over),
    )
    .with(Series::new(
        "",
        order.iter().map(|p| p.0).collect(),
        order.iter().map(|p| p.1).collect(),
        Style::Dashed(0),
    ));
    for (label, v, style) in [
        ("inside", Verdict::Pass, Style::Solid(2)),
        ("left", Verdict::Fail, Style::Solid(1)),
        ("invalid", Verdict::Invalid, Style::Solid(6)),
    ] {
        let pts: Vec<(f64, f64)> = r
            .points
            .iter()
            .enumerate()
            .filter(|(_, p)| p.verdict == v)
            .map(|(i, p)| ((i + 1) as f64, p.value))
            .collect();
        p2 = p2.with(dots(label, &pts, style));
    }
    let n = r.points.len() as f64;
    if let Some(m) = r.margin {
        p2 = p2.with(Series::new(
            "margin",
            vec![1.0, n],
            vec![m, m],
            Style::Bound,
        ));
    }
    Figure::new(format!("Margin search, {}: {}", r.scenario, r.summary))
        .with(p1)
        .with(p2)
}

/// The convergence of a tuning: the cost of every evaluation and the best so far (log10, a
/// failure's cost is above the penalty base), and the best cost's worst case per evaluation.
pub fn tune_figure(title: &str, costs: &[f64], penalty: f64) -> Figure {
    let x: Vec<f64> = (1..=costs.len()).map(|i| i as f64).collect();
    let mut best = f64::INFINITY;
    let best_so_far: Vec<f64> = costs
        .iter()
        .map(|&c| {
            best = best.min(c);
            best
        })
        .collect();
    let log = |v: &[f64]| -> Vec<f64> { v.iter().map(|c| c.max(1e-12).log10()).collect() };
    let pts: Vec<(f64, f64)> = x.iter().copied().zip(log(costs)).collect();
    let n = costs.len().max(1) as f64;
    Figure::new(title.to_string()).with(
        Panel::new(
            "Cost of each evaluation and the best so far (worst case over the tuning cases)",
            "evaluation",
            "log₁₀ cost",
        )
        .with(dots("evaluation", &pts, Style::Solid(0)))
        .with(Series::new(
            "best so far",
            x.clone(),
            log(&best_so_far),
            Style::Solid(1),
        ))
        .with(Series::new(
            "failure penalty (above: a case left the funnel)",
            vec![1.0, n],
            vec![penalty.log10(), penalty.log10()],
            Style::Bound,
        )),
    )
}
