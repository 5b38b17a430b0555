//! `ppc tune`: the PPC gains that minimise a tracking-and-effort cost while the funnel holds
//! over a set of delay cases, by Nelder-Mead (argmin 0.11, plain `Vec` backend) in the
//! logarithms of the gains.
//!
//! # Parameters
//!
//! `x` has one entry per tuned gain: `k_position_i = k0_i exp(x_i)`, `k_velocity_i =
//! kv0_i exp(x_(n+i))` (so every gain stays positive, and a step in `x` is a relative change),
//! and with `rates`, `position_funnel.rate_i = phi0_i exp(|x_(2n+i)|)`: a funnel is only ever
//! made faster than the scenario's, never weaker. `x = 0` is the scenario's gains.
//!
//! # Cost
//!
//! Each case `c` is the scenario with the case's overrides (and the tuning horizon). A run
//! that holds its funnel ([`crate::outcome`]) costs
//!
//! ```text
//! J_c = (1/n) sum_i RMSE_i / lambda_i1(inf)  +  w max_i max|u_i| / U_i
//! ```
//!
//! (`RMSE_i` the joint's tracking RMSE, `lambda_i1(inf)` its funnel's end, `max|u_i|` the
//! controller's largest output, `U_i` the same for the starting gains, the largest over the
//! tuning cases: the effort term is `w` at the start). A run that leaves the funnel (or
//! diverges) at `t_exit` of a horizon `T` costs `J_c = P (2 - t_exit / T)` with
//! `P =` [`PENALTY`]: every failure costs more than any run that holds (`J_c` of a holding
//! run is capped below `P`), and a failure that held longer costs less. A case whose scenario
//! does not validate at the gains costs `3 P`. The cost of the gains is the **worst case**,
//! `J = max_c J_c`.
//!
//! # Determinism
//!
//! The seed draws the first simplex (`x = 0` and one vertex per parameter, `x_j = +-s_j` with a
//! seeded sign and `s_j` in `[0.25, 0.5]`); the cases of one evaluation run in parallel on the
//! sweep executor and share nothing, so the evaluations, hence the answer, are the same for a
//! seed whatever the number of threads. The budget counts distinct evaluations (a point
//! evaluated again is served from memory).
//!
//! # Outputs
//!
//! `tuned.toml` (the scenario with the best gains: it runs), `tune.json` (every evaluation,
//! the start and the best, the comparison), `convergence.{png,svg}`. The **comparison** runs
//! the starting and the tuned gains at the scenario's full horizon on the tuning cases and on
//! the held-out cases (`[[holdout]]` of the case file), which were not used for tuning.
//!
//! # The case file
//!
//! ```toml
//! horizon = 10.0        # optional: the tuning runs' t_end [s] (default: the scenario's)
//! weight = 0.1          # optional: the effort weight w (default 0.1)
//! rates = false         # optional: also tune the position funnel rates (never below the scenario's)
//!
//! [[case]]              # a tuning case: overrides of the scenario, as --set
//! name = "delay3"
//! set = []
//! [[case]]
//! name = "input delay peak 18 ms"
//! set = ["delay.input.offset=0.009", "delay.input.amplitude=0.009", "delay.input.bound=0.018"]
//!
//! [[holdout]]           # held out: only in the comparison
//! name = "payload 1.5 on link 7"
//! set = ["robot.mass_scale = { panda_link7 = 1.5 }"]
//! ```

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

use argmin::core::{CostFunction, Executor};
use argmin::solver::neldermead::NelderMead;
use ppc_sim::scenario::PerJoint;
use ppc_sim::{Config, RunMetrics, Source};
use ppc_sweep::{ExecOptions, Trajectory, execute_map};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

use crate::TuneError;
use crate::keys::toml_number;
use crate::margin::{reason, sig};
use crate::outcome::{Exit, classify};

/// `tune.json`.
pub const TUNE_FILE: &str = "tune.json";
/// The tuned scenario.
pub const TUNED_SCENARIO: &str = "tuned.toml";
/// The stem of the convergence plot.
pub const CONVERGENCE_PLOT: &str = "convergence";
/// The failure penalty `P` of the cost.
pub const PENALTY: f64 = 1000.0;
/// The default effort weight `w`.
pub const DEFAULT_WEIGHT: f64 = 0.1;
/// The default budget of evaluations.
pub const DEFAULT_BUDGET: usize = 100;
/// Nelder-Mead stops early when the standard deviation of its simplex's costs is below this.
pub const SD_TOLERANCE: f64 = 1e-6;
/// Largest case file \[bytes\].
pub const MAX_CASE_FILE_BYTES: u64 = 1 << 20;

/// The cost, as written into `tune.json`.
pub const COST: &str = "J = max over the tuning cases c of J_c; J_c = (1/n) sum_i RMSE_i / lambda_i1(inf) + w max_i max|u_i| / U_i for a run that holds its funnel (capped below P), P (2 - t_exit / T) for a run that leaves it at t_exit (T the horizon), 3 P for a case that does not validate; U_i = max |u_i| of the starting gains over the tuning cases";

/// One case: a name and `--set` overrides.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseSpec {
    /// The case's name.
    pub name: String,
    /// Overrides of the scenario, as `--set KEY=VALUE`.
    #[serde(default)]
    pub set: Vec<String>,
}

/// The case file as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseFile {
    /// The tuning runs' `t_end` \[s\].
    #[serde(default)]
    pub horizon: Option<f64>,
    /// The effort weight `w`.
    #[serde(default)]
    pub weight: Option<f64>,
    /// Whether the position funnel rates are tuned too.
    #[serde(default)]
    pub rates: Option<bool>,
    /// The tuning cases.
    #[serde(default)]
    pub case: Vec<CaseSpec>,
    /// The held-out cases.
    #[serde(default)]
    pub holdout: Vec<CaseSpec>,
}

impl CaseFile {
    /// Reads and parses a case file (a regular file of at most [`MAX_CASE_FILE_BYTES`]).
    pub fn load(path: &Path) -> Result<CaseFile, TuneError> {
        let text = ppc_sim::load::read_text(path, MAX_CASE_FILE_BYTES, "case")?;
        CaseFile::parse(&text, &path.display().to_string())
    }

    /// One case, the scenario itself, and no held-out case (`ppc tune` without `--cases`).
    pub fn scenario_only() -> CaseFile {
        CaseFile {
            horizon: None,
            weight: None,
            rates: None,
            case: vec![CaseSpec {
                name: "scenario".into(),
                set: Vec::new(),
            }],
            holdout: Vec::new(),
        }
    }

    /// Parses case-file text; `name` names it in errors.
    pub fn parse(text: &str, name: &str) -> Result<CaseFile, TuneError> {
        toml::from_str(text).map_err(|e| {
            let (line, column) = e
                .span()
                .map(|s| ppc_sim::load::line_col(text, s.start))
                .unwrap_or((1, 1));
            TuneError::Input(format!(
                "{name}:{line}:{column}: {} (a case file has optional horizon, weight, rates and [[case]] / [[holdout]] tables with name and set)",
                e.message().trim()
            ))
        })
    }
}

/// What to tune.
#[derive(Debug, Clone)]
pub struct TuneRequest {
    /// The scenario with its `--set` overrides.
    pub source: Source,
    /// The case file (`None`: one case, the scenario itself, and no held-out case).
    pub cases: Option<PathBuf>,
    /// Distinct evaluations at most.
    pub budget: usize,
    /// The seed of the first simplex.
    pub seed: u64,
    /// The tuning horizon (overrides the case file's).
    pub horizon: Option<f64>,
    /// The effort weight (overrides the case file's).
    pub weight: Option<f64>,
    /// Tune the position funnel rates too (or the case file's `rates`).
    pub rates: bool,
}

/// A set of gains.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Gains {
    /// `k_i1`.
    pub k_position: Vec<f64>,
    /// `k_i2`.
    pub k_velocity: Vec<f64>,
    /// `position_funnel.rate` per joint, when tuned.
    pub position_rate: Option<Vec<f64>>,
}

fn list(v: &[f64]) -> String {
    format!(
        "[{}]",
        v.iter()
            .map(|x| toml_number(*x))
            .collect::<Vec<_>>()
            .join(", ")
    )
}

impl Gains {
    /// The overrides that set them.
    pub fn overrides(&self) -> Vec<String> {
        let mut out = vec![
            format!("controller.k_position={}", list(&self.k_position)),
            format!("controller.k_velocity={}", list(&self.k_velocity)),
        ];
        if let Some(r) = &self.position_rate {
            out.push(format!("controller.position_funnel.rate={}", list(r)));
        }
        out
    }
}

/// One case's result at one set of gains.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseResult {
    /// The case.
    pub name: String,
    /// `inside`, `left_funnel`, `diverged`, `invalid` or `error`.
    pub status: String,
    /// The first exit from the funnel.
    pub exit: Option<Exit>,
    /// `J_c`.
    pub cost: f64,
    /// The tracking term `(1/n) sum RMSE_i / lambda_i1(inf)` (a run that ran).
    pub tracking: Option<f64>,
    /// `max_i max|u_i| / U_i`.
    pub effort: Option<f64>,
    /// Tracking RMSE per joint \[rad\].
    pub rmse: Option<Vec<f64>>,
    /// Why the case did not run.
    pub reason: Option<String>,
}

/// One evaluation of the cost.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    /// From 0 (the starting gains).
    pub index: usize,
    /// The parameters.
    pub x: Vec<f64>,
    /// The gains.
    pub gains: Gains,
    /// `J`, the worst case.
    pub cost: f64,
    /// The case that set it.
    pub worst_case: String,
    /// Every case.
    pub cases: Vec<CaseResult>,
}

/// The starting and the tuned gains on one case at the full horizon.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// The case.
    pub name: String,
    /// Its overrides.
    pub set: Vec<String>,
    /// Whether it was held out of the tuning.
    pub held_out: bool,
    /// The starting gains.
    pub start: CaseResult,
    /// The tuned gains.
    pub tuned: CaseResult,
}

/// `tune.json`.
#[derive(Debug, Clone, Serialize)]
pub struct TuneReport {
    /// The scenario's name.
    pub scenario: String,
    /// The scenario file.
    pub source: String,
    /// Its `--set` overrides.
    pub set: Vec<String>,
    /// The case file, if any.
    pub case_file: Option<String>,
    /// The tuning cases.
    pub cases: Vec<CaseSpec>,
    /// The held-out cases.
    pub holdout: Vec<CaseSpec>,
    /// The cost.
    pub cost: &'static str,
    /// `P`.
    pub penalty: f64,
    /// `w`.
    pub weight: f64,
    /// `U_i`.
    pub effort_scale: Vec<f64>,
    /// The tuning runs' horizon \[s\].
    pub horizon: f64,
    /// The comparison's horizon (the scenario's) \[s\].
    pub full_horizon: f64,
    /// The parameters, in order.
    pub parameters: Vec<String>,
    /// The seed.
    pub seed: u64,
    /// The budget.
    pub budget: usize,
    /// Distinct evaluations made.
    pub evaluations_used: usize,
    /// Why the search stopped.
    pub termination: String,
    /// The starting gains' evaluation.
    pub start: Evaluation,
    /// The best evaluation.
    pub best: Evaluation,
    /// Start against tuned at the full horizon.
    pub comparison: Vec<Comparison>,
    /// The comparison in one sentence.
    pub verdict: String,
    /// Every evaluation, in order.
    pub evaluations: Vec<Evaluation>,
}

/// A validated tuning problem.
#[derive(Debug, Clone)]
pub struct Tuner {
    source: Source,
    base: Config,
    cases: Vec<CaseSpec>,
    holdout: Vec<CaseSpec>,
    case_file: Option<String>,
    horizon: f64,
    weight: f64,
    rates: bool,
    budget: usize,
    seed: u64,
    k0: Vec<f64>,
    kv0: Vec<f64>,
    r0: Vec<f64>,
}

/// One case's run (or why it did not run), with its funnels' ends.
struct CaseRun {
    name: String,
    run: Result<RunMetrics, (String, String)>,
    lambda_inf: Vec<f64>,
    horizon: f64,
}

impl Tuner {
    /// Checks everything before anything runs: the scenario (a PPC law), the case file, every
    /// case's overrides at the starting gains, the budget, the horizon and the weight.
    pub fn new(req: &TuneRequest) -> Result<Tuner, TuneError> {
        match &req.cases {
            Some(p) => Tuner::with_cases(req, CaseFile::load(p)?, Some(p.display().to_string())),
            None => Tuner::with_cases(req, CaseFile::scenario_only(), None),
        }
    }

    /// [`Tuner::new`] with the cases given in memory (`req.cases` is not read); `name` names
    /// them in messages and in `tune.json` (`None`: "the scenario").
    pub fn with_cases(
        req: &TuneRequest,
        file: CaseFile,
        case_file: Option<String>,
    ) -> Result<Tuner, TuneError> {
        let base = Config::load(&req.source)?;
        if base.ppc().is_none() {
            return Err(TuneError::Input(format!(
                "{}: controller.kind = {} has no k_position / k_velocity to tune; ppc tune tunes the PPC laws (controller.kind = \"ppc\" or \"bechlioulis\")",
                req.source.name,
                toml::Value::try_from(base.scenario().controller.kind)
                    .map_or_else(|_| "?".to_string(), |v| v.to_string())
            )));
        }
        let n = base.dof();
        let where_ = case_file.clone().unwrap_or_else(|| "the scenario".into());
        if file.case.is_empty() {
            return Err(TuneError::Input(format!(
                "{where_}: no [[case]]; give at least one tuning case (name and set)"
            )));
        }
        let mut names: Vec<&str> = Vec::new();
        for c in file.case.iter().chain(&file.holdout) {
            if c.name.trim().is_empty() {
                return Err(TuneError::Input(format!(
                    "{where_}: a case has an empty name; give every case a name"
                )));
            }
            if names.contains(&c.name.as_str()) {
                return Err(TuneError::Input(format!(
                    "{where_}: two cases are named `{}`; names must be unique",
                    c.name
                )));
            }
            names.push(&c.name);
        }
        let rates = req.rates || file.rates.unwrap_or(false);
        let tuned_keys: &[&str] = if rates {
            &[
                "controller.k_position",
                "controller.k_velocity",
                "controller.position_funnel.rate",
            ]
        } else {
            &["controller.k_position", "controller.k_velocity"]
        };
        for c in file.case.iter().chain(&file.holdout) {
            for s in &c.set {
                if let Some(k) = tuned_keys
                    .iter()
                    .find(|k| ppc_sim::load::override_sets(s, k))
                {
                    return Err(TuneError::Input(format!(
                        "{where_}, case `{}`: `{s}` sets {k}, which the tuning searches; remove it from the case",
                        c.name
                    )));
                }
            }
        }
        let horizon = req.horizon.or(file.horizon).unwrap_or(base.t_end());
        if !(horizon.is_finite() && horizon > 0.0) {
            return Err(TuneError::Input(format!(
                "horizon {horizon}: must be a positive number of seconds"
            )));
        }
        if horizon > base.t_end() {
            return Err(TuneError::Input(format!(
                "horizon {horizon} s: longer than the scenario's t_end = {} s; the tuning horizon may only shorten the runs (the comparison uses the full horizon)",
                base.t_end()
            )));
        }
        let weight = req.weight.or(file.weight).unwrap_or(DEFAULT_WEIGHT);
        if !(weight.is_finite() && weight >= 0.0) {
            return Err(TuneError::Input(format!(
                "weight {weight}: the effort weight must be a number >= 0"
            )));
        }
        let sc = &base.scenario().controller;
        let rate = |i: usize| base.position_funnel()[i].rate;
        let tuner = Tuner {
            source: req.source.clone(),
            cases: file.case,
            holdout: file.holdout,
            case_file,
            horizon,
            weight,
            rates,
            budget: req.budget,
            seed: req.seed,
            k0: sc.k_position.clone(),
            kv0: sc.k_velocity.clone(),
            r0: (0..n).map(rate).collect(),
            base,
        };
        let p = tuner.parameters();
        if req.budget < p + 2 {
            return Err(TuneError::Input(format!(
                "--budget {}: Nelder-Mead first evaluates a simplex of {} points ({p} parameters + 1); give a budget of at least {}",
                req.budget,
                p + 1,
                p + 2
            )));
        }
        // Every case at the starting gains, tuning horizon and full horizon.
        let g = tuner.gains(&vec![0.0; p]);
        for (cases, h, what) in [
            (&tuner.cases, Some(horizon), "tuning"),
            (&tuner.cases, None, "tuning"),
            (&tuner.holdout, None, "held-out"),
        ] {
            for c in cases {
                let src = tuner.case_source(c, &g, h);
                if let Err(e) = Config::load(&src) {
                    return Err(TuneError::Input(format!(
                        "{where_}, {what} case `{}` (set = [{}]){}: {}",
                        c.name,
                        c.set.join(", "),
                        h.map(|h| format!(" at the tuning horizon {h} s"))
                            .unwrap_or_default(),
                        match &e {
                            ppc_sim::ScenarioError::Override { .. } => e.to_string(),
                            _ => reason(&e),
                        }
                    )));
                }
            }
        }
        Ok(tuner)
    }

    /// The base scenario's config.
    pub fn base(&self) -> &Config {
        &self.base
    }

    /// Number of parameters: `2 n`, `3 n` with the funnel rates.
    pub fn parameters(&self) -> usize {
        self.base.dof() * if self.rates { 3 } else { 2 }
    }

    /// The parameters' names.
    pub fn parameter_names(&self) -> Vec<String> {
        let n = self.base.dof();
        let mut v: Vec<String> = (1..=n)
            .map(|i| format!("ln(k_position[{i}] / start)"))
            .chain((1..=n).map(|i| format!("ln(k_velocity[{i}] / start)")))
            .collect();
        if self.rates {
            v.extend((1..=n).map(|i| format!("|ln(position_funnel.rate[{i}] / start)|")));
        }
        v
    }

    /// The gains at `x`.
    pub fn gains(&self, x: &[f64]) -> Gains {
        let n = self.base.dof();
        Gains {
            k_position: (0..n).map(|i| self.k0[i] * x[i].exp()).collect(),
            k_velocity: (0..n).map(|i| self.kv0[i] * x[n + i].exp()).collect(),
            position_rate: self.rates.then(|| {
                (0..n)
                    .map(|i| self.r0[i] * x[2 * n + i].abs().exp())
                    .collect()
            }),
        }
    }

    fn case_source(&self, c: &CaseSpec, g: &Gains, horizon: Option<f64>) -> Source {
        let mut set = c.set.clone();
        if let Some(h) = horizon {
            set.push(format!("sim.t_end={}", toml_number(h)));
        }
        set.extend(g.overrides());
        self.source.clone().with_overrides(&set)
    }

    /// Runs `cases` at gains `g` in parallel (`horizon`: the tuning horizon, `None` the full).
    fn run_cases(
        &self,
        cases: &[CaseSpec],
        g: &Gains,
        horizon: Option<f64>,
        exec: &ExecOptions,
    ) -> Result<Vec<CaseRun>, TuneError> {
        let mut configs = Vec::new();
        let mut slots = Vec::new();
        for c in cases {
            match Config::load(&self.case_source(c, g, horizon)) {
                Ok(cfg) => {
                    let lambda = cfg.position_funnel().iter().map(|f| f.end).collect();
                    slots.push((c.name.clone(), Ok(configs.len()), lambda, cfg.t_end()));
                    configs.push(cfg);
                }
                Err(e) => slots.push((c.name.clone(), Err(reason(&e)), Vec::new(), 0.0)),
            }
        }
        let mut runs = execute_map(&configs, exec, Trajectory::EndsOnly, |_, _, run| {
            Ok(run.metrics)
        });
        let mut out = Vec::with_capacity(slots.len());
        for (name, slot, lambda_inf, h) in slots {
            let run = match slot {
                Err(r) => Err(("invalid".to_string(), r)),
                Ok(i) => match runs[i].take() {
                    None => return Err(TuneError::Interrupted),
                    Some(Err(e)) => Err(("error".to_string(), e)),
                    Some(Ok(m)) => Ok(m),
                },
            };
            out.push(CaseRun {
                name,
                run,
                lambda_inf,
                horizon: h,
            });
        }
        Ok(out)
    }

    /// `J_c` of each run and the worst case.
    fn cost(&self, runs: &[CaseRun], scale: &[f64]) -> (f64, String, Vec<CaseResult>) {
        let mut results = Vec::with_capacity(runs.len());
        for r in runs {
            let res = match &r.run {
                Err((status, why)) => CaseResult {
                    name: r.name.clone(),
                    status: status.clone(),
                    exit: None,
                    cost: 3.0 * PENALTY,
                    tracking: None,
                    effort: None,
                    rmse: None,
                    reason: Some(why.clone()),
                },
                Ok(m) => {
                    let o = classify(m);
                    let n = m.joints.len().max(1) as f64;
                    let tracking = m
                        .joints
                        .iter()
                        .zip(&r.lambda_inf)
                        .map(|(j, l)| j.rmse / l)
                        .sum::<f64>()
                        / n;
                    let effort = m
                        .joints
                        .iter()
                        .zip(scale)
                        .map(|(j, u)| j.max_abs_command / u)
                        .fold(0.0, f64::max);
                    let cost = match o.exit_time() {
                        Some(t) if !o.inside() => PENALTY * (2.0 - (t / r.horizon).clamp(0.0, 1.0)),
                        _ if !o.inside() => 2.0 * PENALTY,
                        _ => {
                            let j = tracking + self.weight * effort;
                            if j.is_finite() {
                                j.min(PENALTY * (1.0 - 1e-9))
                            } else {
                                PENALTY * (1.0 - 1e-9)
                            }
                        }
                    };
                    CaseResult {
                        name: r.name.clone(),
                        status: o.kind.as_str().to_string(),
                        exit: o.exit,
                        cost,
                        tracking: Some(tracking),
                        effort: Some(effort),
                        rmse: Some(m.joints.iter().map(|j| j.rmse).collect()),
                        reason: m.message.clone(),
                    }
                }
            };
            results.push(res);
        }
        let (mut worst, mut name) = (f64::NEG_INFINITY, String::new());
        for r in &results {
            if r.cost > worst {
                worst = r.cost;
                name = r.name.clone();
            }
        }
        (worst, name, results)
    }

    /// The first simplex: `x = 0` and one vertex per parameter, `x_j = +-s_j`, the sign and
    /// `s_j` in `[0.25, 0.5]` drawn from the seed.
    pub fn simplex(&self) -> Vec<Vec<f64>> {
        let p = self.parameters();
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed);
        let mut out = vec![vec![0.0; p]];
        for j in 0..p {
            let u = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
            let sign = if rng.next_u64() & 1 == 0 { 1.0 } else { -1.0 };
            let mut v = vec![0.0; p];
            v[j] = sign * (0.25 + 0.25 * u);
            out.push(v);
        }
        out
    }

    /// Runs the tuning: the start, Nelder-Mead up to the budget, the comparison; `progress`
    /// shows a bar on stderr (hidden when not a terminal).
    pub fn run(&self, exec: &ExecOptions, progress: bool) -> Result<TuneReport, TuneError> {
        let p = self.parameters();
        let quiet = ExecOptions {
            progress: None,
            ..exec.clone()
        };
        let bar = progress.then(|| {
            let b = indicatif::ProgressBar::with_draw_target(
                Some(self.budget as u64),
                indicatif::ProgressDrawTarget::stderr(),
            );
            if let Ok(style) = indicatif::ProgressStyle::with_template(
                "tune [{wide_bar}] {pos}/{len} evaluations, {elapsed} elapsed, ETA {eta}; {msg}",
            ) {
                b.set_style(style.progress_chars("=> "));
            }
            b
        });
        // The start: its runs set the effort scale U.
        let x0 = vec![0.0; p];
        let g0 = self.gains(&x0);
        let runs0 = self.run_cases(&self.cases, &g0, Some(self.horizon), &quiet)?;
        let scale: Vec<f64> = (0..self.base.dof())
            .map(|i| {
                let u = runs0
                    .iter()
                    .filter_map(|r| r.run.as_ref().ok())
                    .map(|m| m.joints[i].max_abs_command)
                    .fold(0.0, f64::max);
                if u > 0.0 && u.is_finite() { u } else { 1.0 }
            })
            .collect();
        let (c0, w0, res0) = self.cost(&runs0, &scale);
        let start = Evaluation {
            index: 0,
            x: x0.clone(),
            gains: g0,
            cost: c0,
            worst_case: w0,
            cases: res0,
        };
        if let Some(b) = &bar {
            b.inc(1);
            b.set_message(format!("best {}", sig(c0)));
        }
        let problem = Problem {
            tuner: self,
            scale: &scale,
            exec: &quiet,
            log: Mutex::new(vec![start.clone()]),
            failure: Mutex::new(None),
            exhausted: AtomicBool::new(false),
            bar: bar.as_ref(),
        };
        let solver = NelderMead::new(self.simplex())
            .with_sd_tolerance(SD_TOLERANCE)
            .map_err(|e| TuneError::Internal(e.to_string()))?;
        let outcome = Executor::new(problem, solver)
            .configure(|s| s.max_iters(self.budget as u64 * 4))
            .run();
        let (log, failure, termination) = match outcome {
            Ok(res) => {
                let exhausted = res
                    .problem
                    .problem
                    .as_ref()
                    .is_some_and(|p| p.exhausted.load(Ordering::Relaxed));
                let termination = match res.state.termination_status {
                    _ if exhausted => format!(
                        "the budget of {} distinct evaluations was used",
                        self.budget
                    ),
                    argmin::core::TerminationStatus::Terminated(r) => match r {
                        argmin::core::TerminationReason::SolverConverged => format!(
                            "converged: the standard deviation of the simplex's costs fell below {SD_TOLERANCE:e}"
                        ),
                        other => format!("stopped: {other}"),
                    },
                    argmin::core::TerminationStatus::NotTerminated => "stopped".to_string(),
                };
                let problem = res.problem.problem.ok_or_else(|| {
                    TuneError::Internal("the optimiser returned no problem".into())
                })?;
                (
                    problem.log.into_inner().unwrap_or_default(),
                    problem.failure.into_inner().unwrap_or_default(),
                    termination,
                )
            }
            Err(e) => {
                return Err(TuneError::Internal(format!(
                    "the optimiser stopped unexpectedly: {e}"
                )));
            }
        };
        if let Some(f) = failure {
            return Err(f);
        }
        if let Some(b) = &bar {
            b.finish_and_clear();
        }
        let best = log
            .iter()
            .fold(&log[0], |b, e| if e.cost < b.cost { e } else { b })
            .clone();
        // The comparison at the full horizon: tuning and held-out cases, start and tuned.
        let all: Vec<CaseSpec> = self.cases.iter().chain(&self.holdout).cloned().collect();
        let rs = self.run_cases(&all, &start.gains, None, &quiet)?;
        let rt = self.run_cases(&all, &best.gains, None, &quiet)?;
        let (_, _, cs) = self.cost(&rs, &scale);
        let (_, _, ct) = self.cost(&rt, &scale);
        let comparison: Vec<Comparison> = all
            .iter()
            .zip(cs.into_iter().zip(ct))
            .enumerate()
            .map(|(i, (c, (s, t)))| Comparison {
                name: c.name.clone(),
                set: c.set.clone(),
                held_out: i >= self.cases.len(),
                start: s,
                tuned: t,
            })
            .collect();
        let mut report = TuneReport {
            scenario: self.base.name().to_string(),
            source: self.source.name.clone(),
            set: self.source.overrides.clone(),
            case_file: self.case_file.clone(),
            cases: self.cases.clone(),
            holdout: self.holdout.clone(),
            cost: COST,
            penalty: PENALTY,
            weight: self.weight,
            effort_scale: scale,
            horizon: self.horizon,
            full_horizon: self.base.t_end(),
            parameters: self.parameter_names(),
            seed: self.seed,
            budget: self.budget,
            evaluations_used: log.len(),
            termination,
            start,
            best,
            comparison,
            verdict: String::new(),
            evaluations: log,
        };
        report.verdict = report.sentence();
        Ok(report)
    }

    /// The tuned scenario's text: the base scenario (resolved) with the gains, a header
    /// saying where it came from; it is checked to validate.
    pub fn tuned_scenario(&self, report: &TuneReport) -> Result<String, TuneError> {
        let g = &report.best.gains;
        let mut sc = self.base.scenario().clone();
        sc.controller.k_position = g.k_position.clone();
        sc.controller.k_velocity = g.k_velocity.clone();
        if let Some(r) = &g.position_rate {
            sc.controller.position_funnel.rate = PerJoint::Vector(r.clone());
        }
        if sc.name.len() + 6 <= ppc_sim::config::MAX_NAME_LEN {
            sc.name = format!("{}-tuned", sc.name);
        }
        let body = toml::to_string(&sc)
            .map_err(|e| TuneError::Internal(format!("serialising the tuned scenario: {e}")))?;
        let header = format!(
            "# Tuned by `ppc tune` from {} ({} evaluations, seed {}, case file {}).\n# Cost (worst case over the tuning cases): start {}, tuned {}. {}\n# The comparison with the starting gains on held-out cases is in tune.json.\n",
            self.source.name,
            report.evaluations_used,
            report.seed,
            report.case_file.as_deref().unwrap_or("none"),
            sig(report.start.cost),
            sig(report.best.cost),
            report.verdict
        );
        let text = format!("{header}{body}");
        let src = Source {
            name: TUNED_SCENARIO.to_string(),
            text: text.clone(),
            overrides: Vec::new(),
            dir: self.source.dir.clone(),
        };
        Config::load(&src).map_err(|e| {
            TuneError::Internal(format!("the tuned scenario does not validate: {e}"))
        })?;
        Ok(text)
    }

    /// Writes `tuned.toml`, `tune.json` and the convergence plot into `dir`.
    pub fn write(&self, report: &TuneReport, dir: &Path) -> Result<Vec<PathBuf>, TuneError> {
        let io = |p: &Path, e: std::io::Error| {
            TuneError::Internal(format!("writing {}: {e}", p.display()))
        };
        let toml_path = dir.join(TUNED_SCENARIO);
        ppc_outdir::write_atomic(&toml_path, self.tuned_scenario(report)?.as_bytes())
            .map_err(|e| io(&toml_path, e))?;
        let json = serde_json::to_string_pretty(report)
            .map_err(|e| TuneError::Internal(format!("tune.json: {e}")))?;
        let json_path = dir.join(TUNE_FILE);
        ppc_outdir::write_atomic(&json_path, format!("{json}\n").as_bytes())
            .map_err(|e| io(&json_path, e))?;
        let costs: Vec<f64> = report.evaluations.iter().map(|e| e.cost).collect();
        let fig = crate::plots::tune_figure(
            &format!(
                "Tuning {}: worst-case cost {} -> {}",
                report.scenario,
                sig(report.start.cost),
                sig(report.best.cost)
            ),
            &costs,
            PENALTY,
        );
        let stem = dir.join(CONVERGENCE_PLOT);
        ppc_plot::render(&fig, &stem).map_err(|e| TuneError::Internal(e.to_string()))?;
        let (png, svg) = ppc_plot::output_paths(&stem);
        Ok(vec![toml_path, json_path, png, svg])
    }
}

impl TuneReport {
    /// The comparison in one sentence.
    pub fn sentence(&self) -> String {
        let part = |held: bool| -> Option<String> {
            let c: Vec<&Comparison> = self
                .comparison
                .iter()
                .filter(|c| c.held_out == held)
                .collect();
            if c.is_empty() {
                return None;
            }
            let inside_t = c.iter().filter(|x| x.tuned.status == "inside").count();
            let inside_s = c.iter().filter(|x| x.start.status == "inside").count();
            let worst_t = c
                .iter()
                .map(|x| x.tuned.cost)
                .fold(f64::NEG_INFINITY, f64::max);
            let worst_s = c
                .iter()
                .map(|x| x.start.cost)
                .fold(f64::NEG_INFINITY, f64::max);
            Some(format!(
                "on the {} {} cases at the full horizon ({} s) the tuned gains hold the funnel on {inside_t} (start: {inside_s}), worst-case cost {} (start: {})",
                c.len(),
                if held { "held-out" } else { "tuning" },
                self.full_horizon,
                sig(worst_t),
                sig(worst_s)
            ))
        };
        let mut parts = vec![format!(
            "worst-case tuning cost {} -> {} in {} evaluations",
            sig(self.start.cost),
            sig(self.best.cost),
            self.evaluations_used
        )];
        parts.extend(part(false));
        match part(true) {
            Some(h) => parts.push(h),
            None => {
                parts.push("no held-out cases: the comparison is on the tuning cases only".into())
            }
        }
        parts.join("; ")
    }
}

/// The cost function argmin minimises: the worst case over the tuning cases, every
/// evaluation logged.
struct Problem<'a> {
    tuner: &'a Tuner,
    scale: &'a [f64],
    exec: &'a ExecOptions,
    log: Mutex<Vec<Evaluation>>,
    failure: Mutex<Option<TuneError>>,
    exhausted: AtomicBool,
    bar: Option<&'a indicatif::ProgressBar>,
}

/// The cost of a point past the budget (or after a failure): above every real cost, so that
/// Nelder-Mead never moves to it; the search is then stopped at its next iteration check.
const EXHAUSTED: f64 = 1e12;

impl CostFunction for Problem<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, x: &Self::Param) -> Result<f64, argmin::core::Error> {
        let mut log = self
            .log
            .lock()
            .map_err(|_| argmin::core::Error::msg("poisoned"))?;
        if let Some(e) = log.iter().find(|e| e.x == *x) {
            return Ok(e.cost);
        }
        if log.len() >= self.tuner.budget {
            self.exhausted.store(true, Ordering::Relaxed);
            return Ok(EXHAUSTED);
        }
        if self.failure.lock().map(|f| f.is_some()).unwrap_or(true) {
            return Ok(EXHAUSTED);
        }
        let g = self.tuner.gains(x);
        let runs =
            match self
                .tuner
                .run_cases(&self.tuner.cases, &g, Some(self.tuner.horizon), self.exec)
            {
                Ok(r) => r,
                Err(e) => {
                    if let Ok(mut f) = self.failure.lock() {
                        *f = Some(e);
                    }
                    return Ok(EXHAUSTED);
                }
            };
        let (cost, worst_case, cases) = self.tuner.cost(&runs, self.scale);
        let best = log.iter().map(|e| e.cost).fold(cost, f64::min);
        let index = log.len();
        log.push(Evaluation {
            index,
            x: x.clone(),
            gains: g,
            cost,
            worst_case,
            cases,
        });
        if let Some(b) = self.bar {
            b.inc(1);
            b.set_message(format!("best {}", sig(best)));
        }
        Ok(cost)
    }
}
