//! `ppc margin`: the largest value of a scenario key (or of several keys set to the same
//! value) for which the run holds its funnel over its horizon ([`crate::outcome`]), by the
//! search of [`crate::search`](mod@crate::search), every batch of points run in parallel on the sweep executor
//! ([`ppc_sweep::execute_map`]): the same points and the same answer whatever the number of
//! threads.
//!
//! Defaults (`ppc margin` without `--lo`, `--hi`, `--tol`):
//!
//! - `lo`: the first key's value in the scenario (over its factor), or 0 when the scenario does
//!   not set it;
//! - `hi`: by doubling the distance from `lo` (`lo + d 2^k`, `d = lo` when `lo > 0`, else
//!   5 ms for a delay, 1 otherwise) until a point fails, at most 12 points (`lo + 2^11 d`);
//! - `tol`: 1% of the margin, at least 1e-6 (1 µs for a delay); `sim.control_period` and
//!   whole-number keys are searched on their grid (the multiples of `sim.dt`, the integers):
//!   every point is snapped to it (reported), the answer exact to one grid step.
//!
//! A point whose scenario does not validate (a delay above its bound, a period that is not a
//! multiple of `dt` once scaled) is reported with its reason, as status `invalid`; a run that
//! could not be built is `error`.

use std::path::{Path, PathBuf};

use ppc_sim::{Config, Source};
use ppc_sweep::{ExecOptions, Trajectory, execute_map};
use serde::Serialize;

use crate::TuneError;
use crate::keys::{KeyKind, KeySpec, Keys, parse_over};
use crate::outcome::{Exit, classify};
use crate::search::{Evaluated, Limit, NonMonotone, SearchOptions, Tolerance, Verdict, search};

/// The file a margin search writes.
pub const MARGIN_FILE: &str = "margin.json";
/// The stem of the search's plot (`.png`, `.svg`).
pub const MARGIN_PLOT: &str = "margin-search";

/// The criterion, as written into `margin.json`.
pub const CRITERION: &str = "the run completes its horizon (status completed, not clamped) with the true error of every joint inside lambda_i1 (bound_exceeded_at null)";

/// What to search.
#[derive(Debug, Clone)]
pub struct MarginRequest {
    /// The scenario with its `--set` overrides.
    pub source: Source,
    /// `--over`: `KEY[,KEY...]`.
    pub over: String,
    /// `--lo`.
    pub lo: Option<f64>,
    /// `--hi`.
    pub hi: Option<f64>,
    /// `--tol`: `1%` (relative) or a number (absolute, in the key's unit).
    pub tol: Option<String>,
    /// A user's law in place of the scenario's controller at every point
    /// (`Config::with_law`), if any.
    pub law: Option<ppc_control::LawFactory>,
}

/// What one evaluated point ran into.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PointDetail {
    /// The overrides that set the keys.
    pub set: Vec<String>,
    /// `inside`, `left_funnel`, `diverged`, `invalid` (the scenario does not validate) or
    /// `error` (the run could not be built).
    pub status: String,
    /// The run's own status (`metrics.json`), if it ran.
    pub run_status: Option<ppc_sim::RunStatus>,
    /// The first exit from the funnel, if any.
    pub exit: Option<Exit>,
    /// Why the point is invalid, or the error.
    pub reason: Option<String>,
    /// The time of the last tick \[s\].
    pub t_stop: Option<f64>,
    /// `max_i max_t |e_i| / lambda_i1` (up to the stop).
    pub max_error_over_bound: Option<f64>,
    /// Tracking RMSE per joint (up to the stop) \[rad\].
    pub rmse: Option<Vec<f64>>,
}

impl PointDetail {
    fn invalid(set: Vec<String>, reason: String, status: &str) -> PointDetail {
        PointDetail {
            set,
            status: status.to_string(),
            run_status: None,
            exit: None,
            reason: Some(reason),
            t_stop: None,
            max_error_over_bound: None,
            rmse: None,
        }
    }
}

/// Evaluates configs in parallel: per config its verdict and detail (`Err` when interrupted).
/// Configs are `Err(reason)` when their scenario did not validate.
pub fn evaluate_configs(
    items: Vec<(Vec<String>, Result<Config, String>)>,
    exec: &ExecOptions,
) -> Result<Vec<(Verdict, PointDetail)>, TuneError> {
    let mut valid: Vec<Config> = Vec::new();
    let mut slots = Vec::with_capacity(items.len());
    for (set, cfg) in items {
        match cfg {
            Ok(c) => {
                slots.push((set, Ok(valid.len())));
                valid.push(c);
            }
            Err(reason) => slots.push((set, Err(reason))),
        }
    }
    let mut runs = execute_map(&valid, exec, Trajectory::EndsOnly, |_, _, run| {
        Ok(run.metrics)
    });
    let mut out = Vec::with_capacity(slots.len());
    for (set, slot) in slots {
        let answer = match slot {
            Err(reason) => (
                Verdict::Invalid,
                PointDetail::invalid(set, reason, "invalid"),
            ),
            Ok(i) => match runs[i].take() {
                None => return Err(TuneError::Interrupted),
                Some(Err(e)) => (Verdict::Invalid, PointDetail::invalid(set, e, "error")),
                Some(Ok(m)) => {
                    let o = classify(&m);
                    (
                        if o.inside() {
                            Verdict::Pass
                        } else {
                            Verdict::Fail
                        },
                        PointDetail {
                            set,
                            status: o.kind.as_str().to_string(),
                            run_status: Some(m.status),
                            exit: o.exit,
                            reason: m.message.clone(),
                            t_stop: Some(m.t_stop),
                            max_error_over_bound: Some(
                                m.joints
                                    .iter()
                                    .map(|j| j.max_error_over_bound)
                                    .fold(0.0, f64::max),
                            ),
                            rmse: Some(m.joints.iter().map(|j| j.rmse).collect()),
                        },
                    )
                }
            },
        };
        out.push(answer);
    }
    Ok(out)
}

/// The reason a scenario does not validate, on one line per problem.
pub fn reason(e: &ppc_sim::ScenarioError) -> String {
    match e {
        ppc_sim::ScenarioError::Invalid { problems, .. } => problems
            .iter()
            .map(|p| {
                let mut s = if p.value.is_empty() {
                    format!("{}: {}", p.key, p.message)
                } else {
                    format!("{} = {}: {}", p.key, p.value, p.message)
                };
                if let Some(f) = &p.fix {
                    s.push_str(&format!(" (fix: {f})"));
                }
                s
            })
            .collect::<Vec<_>>()
            .join("; "),
        other => other.to_string(),
    }
}

/// A validated margin search, ready to run.
#[derive(Debug, Clone)]
pub struct MarginSearch {
    source: Source,
    law: Option<ppc_control::LawFactory>,
    base: Config,
    keys: Keys,
    options: SearchOptions,
    notes: Vec<String>,
    tol_spec: String,
    lo_source: String,
    hi_source: String,
}

/// Parses `--tol`: `P%` (relative) or a positive number (absolute).
pub fn parse_tol(text: &str, floor: f64) -> Result<Tolerance, TuneError> {
    let t = text.trim();
    let bad = || {
        TuneError::Input(format!(
            "--tol {}: give a positive number (absolute, in the key's unit, e.g. 0.0005) or a percentage of the margin (e.g. 1%)",
            ppc_sim::config::bounded(t)
        ))
    };
    if let Some(p) = t.strip_suffix('%') {
        let p: f64 = p.trim().parse().map_err(|_| bad())?;
        if !(p.is_finite() && p > 0.0 && p < 100.0) {
            return Err(bad());
        }
        Ok(Tolerance::Relative {
            rel: p / 100.0,
            floor,
        })
    } else {
        let a: f64 = t.parse().map_err(|_| bad())?;
        if !(a.is_finite() && a > 0.0) {
            return Err(bad());
        }
        Ok(Tolerance::Absolute(a))
    }
}

/// `cfg` with the user's law in place of its controller, if there is one.
fn with_law(cfg: Config, law: Option<&ppc_control::LawFactory>) -> Result<Config, String> {
    match law {
        Some(f) => cfg.with_law(f.clone()).map_err(|e| e.to_string()),
        None => Ok(cfg),
    }
}

impl MarginSearch {
    /// Checks everything before anything runs: the scenario, the keys, `lo` and `hi`, the
    /// tolerance, and that the scenario validates at `lo` and still uses the keys there.
    pub fn new(req: &MarginRequest) -> Result<MarginSearch, TuneError> {
        let base =
            with_law(Config::load(&req.source)?, req.law.as_ref()).map_err(TuneError::Input)?;
        let specs = parse_over(&req.over)?;
        let keys = Keys::resolve(&req.source, &base, specs)?;
        let mut notes = Vec::new();
        for (name, v) in [("--lo", req.lo), ("--hi", req.hi)] {
            if let Some(v) = v
                && !v.is_finite()
            {
                return Err(TuneError::Input(format!(
                    "{name} {v}: must be a finite number"
                )));
            }
        }
        let (lo, lo_source) = match (req.lo, keys.current()) {
            (Some(lo), _) => (lo, "given (--lo)".to_string()),
            (None, Some(c)) => (c, "the scenario's value".to_string()),
            (None, None) => (0.0, "0 (the scenario does not set the key)".to_string()),
        };
        if let Some(hi) = req.hi {
            if lo > hi {
                return Err(TuneError::Input(format!(
                    "--lo {lo} is above --hi {hi}: give lo < hi (lo is the value the search starts from, hi the end of the range)"
                )));
            }
            if lo == hi {
                return Err(TuneError::Input(format!(
                    "--lo and --hi are both {lo}: give an interval, lo < hi"
                )));
            }
        }
        let kind = keys.kind();
        let floor = match (kind, keys.grid()) {
            (_, Some(g)) => g,
            _ => 1e-6,
        };
        let (tol, tol_spec) = match &req.tol {
            Some(t) => (parse_tol(t, floor)?, t.trim().to_string()),
            None => (
                Tolerance::Relative { rel: 0.01, floor },
                format!("1% of the margin, at least {floor:e}"),
            ),
        };
        let mut options = SearchOptions::new(lo, req.hi, tol);
        options.grid = keys.grid();
        options.expand_step = match kind {
            KeyKind::Delay => 0.005,
            KeyKind::ControlPeriod => 10.0 * base.dt(),
            _ => 1.0,
        };
        if let Some(g) = options.grid {
            let what = match kind {
                KeyKind::ControlPeriod => format!(
                    "sim.control_period is searched on the grid of sim.dt = {} s: every value is snapped to the nearest whole multiple",
                    base.dt()
                ),
                _ => "the key is a whole number: every value is rounded to an integer".to_string(),
            };
            notes.push(what);
            for (name, v) in [("lo", Some(lo)), ("hi", req.hi)] {
                if let Some(v) = v {
                    let s = (v / g).round() * g;
                    if (s - v).abs() > 1e-12 * v.abs().max(g) {
                        notes.push(format!("{name} = {v} snapped to {s}"));
                    }
                }
            }
        }
        let hi_source = match req.hi {
            Some(_) => "given (--hi)".to_string(),
            None => {
                let d = if lo > 0.0 { lo } else { options.expand_step };
                format!(
                    "found by doubling the distance from lo: lo + {d} * 2^k, k = 0..{}, until a point fails (limit {})",
                    options.expand_doublings - 1,
                    lo + d * 2f64.powi(options.expand_doublings as i32 - 1)
                )
            }
        };
        let search = MarginSearch {
            source: req.source.clone(),
            law: req.law.clone(),
            base,
            keys,
            options,
            notes,
            tol_spec,
            lo_source,
            hi_source,
        };
        // The scenario at lo must validate, and still use the keys.
        let lo_snapped = match search.options.grid {
            Some(g) => (lo / g).round() * g,
            None => lo,
        };
        let (set, cfg) = search.config_at(lo_snapped);
        match cfg {
            Ok(cfg) => search.keys.check_used(&cfg)?,
            Err(r) => {
                let hint = if search
                    .keys
                    .specs()
                    .iter()
                    .any(|s| s.key == "delay.input.bound")
                {
                    " (a sine delay exceeds a bound tied to its offset: tie its peak instead, e.g. --over delay.input.offset*0.5,delay.input.amplitude*0.5,delay.input.bound)"
                } else {
                    ""
                };
                return Err(TuneError::Input(format!(
                    "at lo = {lo_snapped} ({}) the scenario does not validate: {r}{hint}",
                    set.join(" ")
                )));
            }
        }
        Ok(search)
    }

    /// The keys.
    pub fn keys(&self) -> &Keys {
        &self.keys
    }

    /// The search's options.
    pub fn options(&self) -> &SearchOptions {
        &self.options
    }

    /// The base config.
    pub fn base(&self) -> &Config {
        &self.base
    }

    /// The overrides and the validated config at `value`.
    pub fn config_at(&self, value: f64) -> (Vec<String>, Result<Config, String>) {
        let set = self.keys.overrides(value);
        let src = self.source.clone().with_overrides(&set);
        let cfg = Config::load(&src)
            .map_err(|e| reason(&e))
            .and_then(|c| with_law(c, self.law.as_ref()));
        (set, cfg)
    }

    /// Evaluates a batch of values in parallel.
    pub fn evaluate(
        &self,
        values: &[f64],
        exec: &ExecOptions,
    ) -> Result<Vec<(Verdict, PointDetail)>, TuneError> {
        let items = values.iter().map(|&v| self.config_at(v)).collect();
        evaluate_configs(items, exec)
    }

    /// Runs the search.
    pub fn run(&self, exec: &ExecOptions) -> Result<MarginReport, TuneError> {
        let result = search(&self.options, |values| self.evaluate(values, exec))?;
        let first = result.first_failing_point();
        let violation = first.and_then(|p| p.detail.exit.clone());
        let first_status = first.map(|p| p.detail.status.clone());
        let first_reason = first.and_then(|p| p.detail.reason.clone());
        let mut report = MarginReport {
            scenario: self.base.name().to_string(),
            source: self.source.name.clone(),
            set: self.source.overrides.clone(),
            over: self.keys.label(),
            keys: self.keys.specs().to_vec(),
            kind: self.keys.kind(),
            criterion: CRITERION,
            lo: result.points[0].value,
            lo_source: self.lo_source.clone(),
            hi: result.hi,
            hi_source: self.hi_source.clone(),
            tol: result.tol,
            tol_spec: self.tol_spec.clone(),
            grid: self.options.grid,
            margin: result.margin,
            first_failing: result.first_failing,
            first_failing_status: first_status,
            first_failing_reason: first_reason,
            violation,
            limited_by: result.limited_by,
            converged: result.converged,
            monotone: result.non_monotone.is_empty(),
            non_monotone: result.non_monotone.clone(),
            notes: self.notes.clone(),
            runs: result.points.len(),
            summary: String::new(),
            points: result.points,
        };
        report.summary = report.sentence();
        Ok(report)
    }
}

/// `margin.json`.
#[derive(Debug, Clone, Serialize)]
pub struct MarginReport {
    /// The scenario's name.
    pub scenario: String,
    /// The scenario file (or the built-in scenario's description).
    pub source: String,
    /// The `--set` overrides of the base scenario.
    pub set: Vec<String>,
    /// `--over` as resolved.
    pub over: String,
    /// The keys, each with its index and factor.
    pub keys: Vec<KeySpec>,
    /// The kind of the searched value.
    pub kind: KeyKind,
    /// What "holds its funnel" means.
    pub criterion: &'static str,
    /// The lower end (snapped).
    pub lo: f64,
    /// Where `lo` came from.
    pub lo_source: String,
    /// The upper end searched.
    pub hi: f64,
    /// Where `hi` came from.
    pub hi_source: String,
    /// The absolute tolerance at the margin.
    pub tol: f64,
    /// The tolerance as asked for.
    pub tol_spec: String,
    /// The grid step, if the value is searched on a grid.
    pub grid: Option<f64>,
    /// The largest value with every evaluated point from `lo` up to it inside the funnel.
    pub margin: Option<f64>,
    /// The lowest evaluated value that did not pass.
    pub first_failing: Option<f64>,
    /// Its status (`left_funnel`, `diverged`, `invalid`, `error`).
    pub first_failing_status: Option<String>,
    /// Why it is invalid (or the divergence's message).
    pub first_failing_reason: Option<String>,
    /// Its exit from the funnel: time, joint, stage.
    pub violation: Option<Exit>,
    /// What limited the margin.
    pub limited_by: Limit,
    /// Whether the bracket reached the tolerance.
    pub converged: bool,
    /// Whether no passing point lies above a failing one.
    pub monotone: bool,
    /// Passing points above failing ones.
    pub non_monotone: Vec<NonMonotone>,
    /// Snapping and other notes.
    pub notes: Vec<String>,
    /// Runs evaluated.
    pub runs: usize,
    /// The answer in one sentence.
    pub summary: String,
    /// Every evaluated point, in evaluation order.
    pub points: Vec<Evaluated<PointDetail>>,
}

/// A number for a sentence: 4 significant digits.
pub fn sig(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    if x.abs() < 1e-3 || x.abs() >= 1e6 {
        let s = format!("{x:.3e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = if m.contains('.') {
            m.trim_end_matches('0').trim_end_matches('.')
        } else {
            m
        };
        return format!("{m}e{e}");
    }
    let digits = (3 - x.abs().log10().floor() as i32).max(0) as usize;
    let s = format!("{x:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// An exit event in words.
pub fn exit_text(e: &Exit) -> String {
    match (e.by, e.joint) {
        ("divergence", _) => format!("diverged at t = {} s", sig(e.t)),
        ("true_error", Some(j)) => format!(
            "the true error of joint {j} reached lambda_1 at t = {} s",
            sig(e.t)
        ),
        (_, Some(j)) => format!(
            "left the funnel at t = {} s (joint {j}, {} stage)",
            sig(e.t),
            e.stage
        ),
        _ => format!("left the funnel at t = {} s", sig(e.t)),
    }
}

impl MarginReport {
    /// The answer in one sentence.
    pub fn sentence(&self) -> String {
        let keys = &self.over;
        let mut s = match (self.limited_by, self.margin, self.first_failing) {
            (Limit::LoFails | Limit::LoInvalid, _, _) => format!(
                "{keys}: no margin: the run already {} at lo = {}",
                match self.limited_by {
                    Limit::LoFails => self
                        .violation
                        .as_ref()
                        .map(exit_text)
                        .unwrap_or_else(|| "fails".into()),
                    _ => format!(
                        "does not validate ({})",
                        self.first_failing_reason.clone().unwrap_or_default()
                    ),
                },
                sig(self.lo)
            ),
            (Limit::NoFailure, Some(m), _) => format!(
                "{keys}: margin at least {} (no evaluated point up to hi = {} left the funnel)",
                sig(m),
                sig(self.hi)
            ),
            (Limit::Invalid, Some(m), Some(b)) => format!(
                "{keys}: margin {} (limited by validation: at {} the scenario does not validate: {})",
                sig(m),
                sig(b),
                self.first_failing_reason.clone().unwrap_or_default()
            ),
            (_, Some(m), Some(b)) => format!(
                "{keys}: margin {} (tol {}); first failing {}: {}",
                sig(m),
                sig(self.tol),
                sig(b),
                self.violation
                    .as_ref()
                    .map(exit_text)
                    .unwrap_or_else(|| self.first_failing_status.clone().unwrap_or_default())
            ),
            _ => format!("{keys}: no margin"),
        };
        if !self.monotone {
            let pairs: Vec<String> = self
                .non_monotone
                .iter()
                .take(3)
                .map(|n| {
                    format!(
                        "{} passed above the failure at {}",
                        sig(n.passed),
                        sig(n.failed_below)
                    )
                })
                .collect();
            s.push_str(&format!(
                "; NOT MONOTONE: {}{} (the margin is the end of the first passing range from lo)",
                pairs.join(", "),
                if self.non_monotone.len() > 3 {
                    format!(" and {} more", self.non_monotone.len() - 3)
                } else {
                    String::new()
                }
            ));
        }
        if !self.converged {
            s.push_str("; the bracket did not reach the tolerance within the round limit");
        }
        s
    }

    /// Writes `margin.json` and the plot of the search into `dir`; returns the files.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, TuneError> {
        let json = serde_json::to_string_pretty(self)
            .map_err(|e| TuneError::Internal(format!("margin.json: {e}")))?;
        let path = dir.join(MARGIN_FILE);
        ppc_outdir::write_atomic(&path, format!("{json}\n").as_bytes())
            .map_err(|e| TuneError::Internal(format!("writing {}: {e}", path.display())))?;
        let mut files = vec![path];
        let fig = crate::plots::margin_figure(self);
        let stem = dir.join(MARGIN_PLOT);
        ppc_plot::render(&fig, &stem).map_err(|e| TuneError::Internal(e.to_string()))?;
        let (png, svg) = ppc_plot::output_paths(&stem);
        files.push(png);
        files.push(svg);
        Ok(files)
    }
}
