//! `ppc run --refine K`: is the outcome converged in the step size?
//!
//! The scenario runs again at `dt/2, dt/4, ..., dt/2^K` with `t_end`, the control period and
//! the recording interval kept in time (`sim.control_period` stays at its value, so the
//! controller runs every `2^j` control steps' worth of plant steps; `sim.record_every` is
//! multiplied by `2^j`). Everything else is unchanged: delays, funnels, gains, noise seeds.
//!
//! Each level's outcome is classified by the one criterion of [`crate::outcome`] (inside, or
//! left the funnel, and when). The verdict:
//!
//! - **stable** when every level has the same outcome and, for a run that leaves the funnel
//!   (or diverges), the exit times of all levels lie within [`EXIT_TIME_TOLERANCE`] of each
//!   other (max - min);
//! - **not stable** otherwise: the sentence names the step size where the outcome changes, or
//!   the spread of the exit times.
//!
//! The metrics' movement is reported beside it (the largest relative change of a joint's RMSE
//! and the largest change of `max |e|/lambda_1` between consecutive levels), with
//! `metrics_converged` when the last refinement moves every RMSE by at most
//! [`METRICS_TOLERANCE`] (relative).

use ppc_sim::{Config, RunMetrics, Source};
use ppc_sweep::{ExecOptions, Trajectory, execute_map};
use serde::Serialize;

use crate::TuneError;
use crate::keys::toml_number;
use crate::margin::{exit_text, reason, sig};
use crate::outcome::{Exit, OutcomeKind, classify};

/// The file `ppc run --refine` writes into the run's directory.
pub const REFINE_FILE: &str = "refine.json";
/// Largest `K` of `--refine` (`dt/256`: 256 times the base run's steps).
pub const MAX_LEVELS: u32 = 8;
/// Exit times within this of each other (max - min over the levels) are the same exit \[s\].
pub const EXIT_TIME_TOLERANCE: f64 = 0.02;
/// The metrics count as converged when the last refinement moves every joint's RMSE by at
/// most this (relative).
pub const METRICS_TOLERANCE: f64 = 0.01;

/// The grid of one level.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LevelGrid {
    /// `j`: the step is `dt / 2^j`.
    pub level: u32,
    /// The plant step \[s\].
    pub dt: f64,
    /// Plant steps.
    pub steps: u64,
    /// The control period \[s\] (kept).
    pub control_period: f64,
    /// Plant steps per control period.
    pub control_every: u64,
    /// Recorded every this many steps.
    pub record_every: u64,
}

impl LevelGrid {
    fn of(level: u32, cfg: &Config) -> LevelGrid {
        LevelGrid {
            level,
            dt: cfg.dt(),
            steps: cfg.steps(),
            control_period: cfg.control_period(),
            control_every: cfg.control_every(),
            record_every: cfg.record_every(),
        }
    }
}

/// The overrides of level `j` of a base config.
pub fn level_overrides(base: &Config, j: u32) -> Vec<String> {
    let f = 2f64.powi(j as i32);
    vec![
        format!("sim.dt={}", toml_number(base.dt() / f)),
        format!("sim.control_period={}", toml_number(base.control_period())),
        format!("sim.record_every={}", base.record_every() << j),
    ]
}

/// The validated configs of levels `1..=k` of `source` (whose validated config is `base`).
pub fn refine_sources(
    source: &Source,
    base: &Config,
    k: u32,
) -> Result<Vec<(LevelGrid, Config)>, TuneError> {
    if k == 0 || k > MAX_LEVELS {
        return Err(TuneError::Input(format!(
            "--refine {k}: give the number of halvings of sim.dt, from 1 to {MAX_LEVELS} (2 runs the scenario again at dt/2 and dt/4)"
        )));
    }
    let mut out = Vec::with_capacity(k as usize);
    for j in 1..=k {
        let set = level_overrides(base, j);
        let src = source.clone().with_overrides(&set);
        let cfg = Config::load(&src).map_err(|e| {
            TuneError::Input(format!(
                "--refine {k}: the scenario at dt/{} ({}) does not validate: {}",
                1u64 << j,
                set.join(" "),
                reason(&e)
            ))
        })?;
        out.push((LevelGrid::of(j, &cfg), cfg));
    }
    Ok(out)
}

/// One level's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Level {
    /// The grid.
    #[serde(flatten)]
    pub grid: LevelGrid,
    /// The run's status (`metrics.json`).
    pub run_status: ppc_sim::RunStatus,
    /// The outcome by the criterion of [`crate::outcome`].
    pub outcome: OutcomeKind,
    /// The first exit from the funnel.
    pub exit: Option<Exit>,
    /// The time of the last tick \[s\].
    pub t_stop: f64,
    /// Tracking RMSE per joint \[rad\].
    pub rmse: Vec<f64>,
    /// `max |e_i|/lambda_i1` per joint.
    pub max_error_over_bound: Vec<f64>,
    /// `max |F_i|` per joint \[N m\].
    pub max_abs_torque: Vec<f64>,
}

/// How the results move from one level to the next.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Change {
    /// The coarser step \[s\].
    pub from_dt: f64,
    /// The finer step \[s\].
    pub to_dt: f64,
    /// Whether the outcome kind changed.
    pub outcome_changed: bool,
    /// Change of the exit time (finer - coarser) \[s\], when both left.
    pub exit_time: Option<f64>,
    /// Largest relative change of a joint's RMSE.
    pub rmse_relative: f64,
    /// Largest change of a joint's `max |e|/lambda_1`.
    pub max_error_over_bound: f64,
}

/// `refine.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RefineReport {
    /// The scenario's name.
    pub scenario: String,
    /// What is kept in time and what is refined.
    pub method: &'static str,
    /// The levels, from the base step.
    pub levels: Vec<Level>,
    /// Consecutive changes.
    pub changes: Vec<Change>,
    /// [`EXIT_TIME_TOLERANCE`] \[s\].
    pub exit_time_tolerance: f64,
    /// [`METRICS_TOLERANCE`] (relative).
    pub metrics_tolerance: f64,
    /// Whether every level has the same outcome kind.
    pub outcome_stable: bool,
    /// Max - min of the exit times over the levels, when every level left \[s\].
    pub exit_time_spread: Option<f64>,
    /// The verdict: same outcome and exit times within the tolerance.
    pub stable: bool,
    /// Whether the last refinement moved every RMSE by at most the metrics tolerance.
    pub metrics_converged: bool,
    /// The verdict in one sentence.
    pub verdict: String,
}

/// The method, as written into `refine.json`.
pub const METHOD: &str = "the scenario rerun at dt/2^j, j = 1..K, with t_end, sim.control_period and the recording interval (sim.record_every * dt) kept in time; everything else unchanged";

impl Level {
    /// A level from its grid and its run's metrics.
    pub fn new(grid: LevelGrid, m: &RunMetrics) -> Level {
        let o = classify(m);
        Level {
            grid,
            run_status: m.status,
            outcome: o.kind,
            exit: o.exit,
            t_stop: m.t_stop,
            rmse: m.joints.iter().map(|j| j.rmse).collect(),
            max_error_over_bound: m.joints.iter().map(|j| j.max_error_over_bound).collect(),
            max_abs_torque: m.joints.iter().map(|j| j.max_abs_torque).collect(),
        }
    }

    /// The outcome in words: `inside the funnel`, `left the funnel at t = ...`.
    pub fn outcome_text(&self) -> String {
        match (&self.outcome, &self.exit) {
            (OutcomeKind::Inside, _) => "inside the funnel".to_string(),
            (_, Some(e)) => exit_text(e),
            (k, None) => k.as_str().to_string(),
        }
    }
}

impl RefineReport {
    /// The report of `levels` (the base level first, then each refinement in order).
    pub fn from_levels(scenario: &str, levels: Vec<Level>) -> RefineReport {
        let changes: Vec<Change> = levels
            .windows(2)
            .map(|w| {
                let (a, b) = (&w[0], &w[1]);
                let rel = a
                    .rmse
                    .iter()
                    .zip(&b.rmse)
                    .map(|(x, y)| (y - x).abs() / x.abs().max(1e-300))
                    .fold(0.0, f64::max);
                let ratio = a
                    .max_error_over_bound
                    .iter()
                    .zip(&b.max_error_over_bound)
                    .map(|(x, y)| (y - x).abs())
                    .fold(0.0, f64::max);
                Change {
                    from_dt: a.grid.dt,
                    to_dt: b.grid.dt,
                    outcome_changed: a.outcome != b.outcome,
                    exit_time: match (&a.exit, &b.exit) {
                        (Some(x), Some(y)) => Some(y.t - x.t),
                        _ => None,
                    },
                    rmse_relative: rel,
                    max_error_over_bound: ratio,
                }
            })
            .collect();
        let outcome_stable = levels.iter().all(|l| l.outcome == levels[0].outcome);
        let times: Vec<f64> = levels
            .iter()
            .filter_map(|l| l.exit.as_ref().map(|e| e.t))
            .collect();
        let exit_time_spread = (outcome_stable
            && levels[0].outcome != OutcomeKind::Inside
            && times.len() == levels.len())
        .then(|| {
            times.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                - times.iter().copied().fold(f64::INFINITY, f64::min)
        });
        let stable = outcome_stable && exit_time_spread.is_none_or(|s| s <= EXIT_TIME_TOLERANCE);
        let metrics_converged = changes
            .last()
            .is_some_and(|c| c.rmse_relative <= METRICS_TOLERANCE);
        let mut r = RefineReport {
            scenario: scenario.to_string(),
            method: METHOD,
            levels,
            changes,
            exit_time_tolerance: EXIT_TIME_TOLERANCE,
            metrics_tolerance: METRICS_TOLERANCE,
            outcome_stable,
            exit_time_spread,
            stable,
            metrics_converged,
            verdict: String::new(),
        };
        r.verdict = r.sentence();
        r
    }

    /// The step sizes, `1e-4 / 5e-5 / 2.5e-5`.
    pub fn dts(&self) -> String {
        self.levels
            .iter()
            .map(|l| format!("{:e}", l.grid.dt))
            .collect::<Vec<_>>()
            .join(" / ")
    }

    /// The verdict in one sentence.
    pub fn sentence(&self) -> String {
        let base = &self.levels[0];
        let finest = self.levels.last().unwrap_or(base);
        let metrics = self
            .changes
            .last()
            .map(|c| {
                format!(
                    "; the last halving moves the RMSE by at most {}% and max |e|/lambda_1 by {}",
                    sig(100.0 * c.rmse_relative),
                    sig(c.max_error_over_bound)
                )
            })
            .unwrap_or_default();
        if !self.outcome_stable {
            let at = self
                .levels
                .iter()
                .find(|l| l.outcome != base.outcome)
                .unwrap_or(finest);
            return format!(
                "NOT STABLE under refinement: {} at dt = {:e}, but {} at dt = {:e} (step sizes {}){metrics}",
                base.outcome_text(),
                base.grid.dt,
                at.outcome_text(),
                at.grid.dt,
                self.dts()
            );
        }
        match (base.outcome, self.exit_time_spread) {
            (OutcomeKind::Inside, _) => format!(
                "stable under refinement: inside the funnel at every step size ({}){metrics}",
                self.dts()
            ),
            (_, Some(spread)) => {
                let times: Vec<String> = self
                    .levels
                    .iter()
                    .filter_map(|l| l.exit.as_ref().map(|e| sig(e.t)))
                    .collect();
                let what = if base.outcome == OutcomeKind::Diverged {
                    "diverges"
                } else {
                    "leaves the funnel"
                };
                if spread <= self.exit_time_tolerance {
                    format!(
                        "stable under refinement: {what} at every step size ({}), at t = {} s (spread {} s <= {} s){metrics}",
                        self.dts(),
                        times.join(" / "),
                        sig(spread),
                        self.exit_time_tolerance
                    )
                } else {
                    format!(
                        "exit time NOT STABLE under refinement: {what} at every step size ({}), but at t = {} s (spread {} s > {} s){metrics}",
                        self.dts(),
                        times.join(" / "),
                        sig(spread),
                        self.exit_time_tolerance
                    )
                }
            }
            _ => format!("{} at every step size{metrics}", base.outcome_text()),
        }
    }
}

/// Refines a scenario: the levels `1..=k` run in parallel; `base_metrics` is the base run's
/// (run here when `None`).
pub fn refine(
    source: &Source,
    base: &Config,
    k: u32,
    base_metrics: Option<&RunMetrics>,
    exec: &ExecOptions,
) -> Result<RefineReport, TuneError> {
    let levels = refine_sources(source, base, k)?;
    let mut configs: Vec<Config> = Vec::with_capacity(levels.len() + 1);
    if base_metrics.is_none() {
        configs.push(base.clone());
    }
    configs.extend(levels.iter().map(|(_, c)| c.clone()));
    let runs = execute_map(&configs, exec, Trajectory::EndsOnly, |_, _, run| {
        Ok(run.metrics)
    });
    let mut metrics = Vec::with_capacity(runs.len());
    for r in runs {
        match r {
            None => return Err(TuneError::Interrupted),
            Some(Err(e)) => return Err(TuneError::Internal(format!("a refined run failed: {e}"))),
            Some(Ok(m)) => metrics.push(m),
        }
    }
    let mut out = Vec::with_capacity(levels.len() + 1);
    let mut it = metrics.into_iter();
    let m0 = match base_metrics {
        Some(m) => m.clone(),
        None => it
            .next()
            .ok_or_else(|| TuneError::Internal("no base run".into()))?,
    };
    out.push(Level::new(LevelGrid::of(0, base), &m0));
    for ((grid, _), m) in levels.into_iter().zip(it) {
        out.push(Level::new(grid, &m));
    }
    Ok(RefineReport::from_levels(base.name(), out))
}
