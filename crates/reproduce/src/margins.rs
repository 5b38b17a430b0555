//! "Margins and convergence": how much delay the controllers of the paper's arm take with the
//! paper's gains and funnels, and whether every funnel-exit verdict of the report survives a
//! smaller step size.
//!
//! - **Margins** ([`MARGIN_RUNS`]): for the proposed PPC, Bechlioulis's PPC and PD + gravity,
//!   each from its run in `reproduce.toml` (Delay 1), the largest input delay with its bound
//!   tied (`tau_u = taubar_u`, `tau_s` as in the run) and the largest state delay (`tau_u`,
//!   `taubar_u` as in the run) for which the run holds its funnel over its horizon
//!   (`ppc_tune::outcome`), searched from 0 by `ppc_tune::MarginSearch` (as `ppc margin
//!   --lo 0`, default tolerance: 1% of the margin).
//! - **Refinement** ([`REFINE_LEVELS`]): every single run of the manifest (each states a
//!   verdict: completed, or left the funnel at a time) and the boundary points of the sweeps
//!   in [`BOUNDARY_SWEEPS`] (the last passing point before the first failing one, and that
//!   one) rerun at `dt/2` and `dt/4` (`ppc_tune::refine`: `t_end`, the control period and the
//!   recording interval kept in time); the base level is the run the report already made.
//!
//! [`compute`] runs them, [`section`] writes the report's sentences from the results only
//! (a test edits the results and sees the sentences change), [`tables`] the CSVs.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use ppc_sim::{Config, RunMetrics, Source};
use ppc_sweep::{ExecOptions, Trajectory, execute_map};
use ppc_tune::margin::{MarginReport, MarginRequest, MarginSearch, exit_text, sig};
use ppc_tune::outcome::OutcomeKind;
use ppc_tune::refine::{Level, LevelGrid, RefineReport, refine_sources};

use crate::ReproduceError;
use crate::manifest::Plan;
use crate::report::Doc;
use crate::runner::Results;
use crate::tables::TextTable;

/// The runs whose margins the section measures: (manifest run id, controller label).
pub const MARGIN_RUNS: [(&str, &str); 3] = [
    ("delay1", "proposed PPC"),
    ("bechlioulis_delay1", "Bechlioulis's PPC"),
    ("pd_gravity_delay1", "PD + gravity"),
];
/// The two margins: (label, `--over`).
pub const MARGIN_KEYS: [(&str, &str); 2] = [
    (
        "input delay, bound tied",
        "delay.input.offset,delay.input.bound",
    ),
    ("state delay", "delay.state.offset"),
];
/// Halvings of `dt` of the refinement check (`dt/4`: 4x the steps of a run).
pub const REFINE_LEVELS: u32 = 2;
/// Sweeps whose boundary points are refined (the sampling study's largest stable period and
/// the next; Table 3's first unstable k11 entry and the last stable one).
pub const BOUNDARY_SWEEPS: [&str; 2] = ["sampling", "table3_k11"];

/// One margin.
#[derive(Debug, Clone)]
pub struct Margin {
    /// The controller.
    pub controller: String,
    /// The manifest run it starts from.
    pub run: String,
    /// Which delay.
    pub what: String,
    /// `--over`.
    pub over: String,
    /// The delay's value in the run \[s\].
    pub nominal: Option<f64>,
    /// The search.
    pub report: MarginReport,
}

/// One refined verdict.
#[derive(Debug, Clone)]
pub struct Claim {
    /// A run id, or `sweep id: axis = value (seed s)`.
    pub id: String,
    /// What the run is: scenario name and overrides.
    pub what: String,
    /// The refinement.
    pub refine: RefineReport,
}

/// Everything the section states.
#[derive(Debug, Clone)]
pub struct MarginResults {
    /// The margins, per controller and delay.
    pub margins: Vec<Margin>,
    /// The refined verdicts, in manifest order (single runs, then sweep boundaries).
    pub claims: Vec<Claim>,
    /// Simulations run by the section.
    pub runs: usize,
    /// The horizon of the margins' runs \[s\].
    pub horizon: f64,
}

fn resolved_source(cfg: &Config, name: &str) -> Result<Source, ReproduceError> {
    let text = toml::to_string(cfg.scenario())
        .map_err(|e| ReproduceError::Internal(format!("serialising {name}: {e}")))?;
    Ok(Source {
        name: name.to_string(),
        text,
        overrides: Vec::new(),
        dir: None,
    })
}

fn tune_error(e: ppc_tune::TuneError) -> ReproduceError {
    match e {
        ppc_tune::TuneError::Input(m) => ReproduceError::Input(m),
        ppc_tune::TuneError::Internal(m) => ReproduceError::Internal(m),
        ppc_tune::TuneError::Interrupted => ReproduceError::Interrupted,
    }
}

/// Runs the margins and the refinements (see the module docs).
pub fn compute(
    plan: &Plan,
    results: &Results,
    jobs: usize,
    progress: bool,
    cancel: Option<Arc<AtomicBool>>,
) -> Result<MarginResults, ReproduceError> {
    let exec = ExecOptions {
        jobs,
        progress: None,
        cancel: cancel.clone(),
    };
    let horizon = results.config(MARGIN_RUNS[0].0)?.t_end();
    // The searches, each prepared here (in order) and then run on its own: a bisection
    // mostly evaluates one point at a time, so the six run side by side on the cores
    // (`jobs` threads, 0 = all), each evaluating its points on one thread. Every search's
    // result is the same whatever the threads; they are kept in this order.
    let mut searches = Vec::new();
    for (id, controller) in MARGIN_RUNS {
        let cfg = results.config(id)?;
        let source = resolved_source(cfg, &format!("reproduce.toml run `{id}`"))?;
        let root = toml::Value::try_from(cfg.scenario())
            .map_err(|e| ReproduceError::Internal(e.to_string()))?;
        for (what, over) in MARGIN_KEYS {
            let first = over.split(',').next().unwrap_or(over);
            let nominal = first
                .split('.')
                .try_fold(&root, |v, s| v.get(s))
                .and_then(|v| v.as_float());
            let request = MarginRequest {
                source: source.clone(),
                over: over.to_string(),
                lo: Some(0.0),
                hi: None,
                tol: None,
                law: None,
            };
            let search = MarginSearch::new(&request).map_err(|e| match e {
                ppc_tune::TuneError::Input(m) => {
                    ReproduceError::Input(format!("margins of run `{id}`: {m}"))
                }
                other => tune_error(other),
            })?;
            searches.push((id, controller, what, over, nominal, search));
        }
    }
    let one_thread = ExecOptions {
        jobs: 1,
        ..exec.clone()
    };
    let run_search = |s: &MarginSearch| s.run(&one_thread).map_err(tune_error);
    let reports: Vec<Result<_, ReproduceError>> = {
        use rayon::prelude::*;
        match rayon::ThreadPoolBuilder::new()
            .num_threads(jobs.min(searches.len()))
            .build()
        {
            Ok(pool) => pool.install(|| {
                searches
                    .par_iter()
                    .with_max_len(1)
                    .map(|s| run_search(&s.5))
                    .collect()
            }),
            Err(_) => searches.iter().map(|s| run_search(&s.5)).collect(),
        }
    };
    let mut runs = 0;
    let mut margins = Vec::new();
    for ((id, controller, what, over, nominal, _), report) in searches.into_iter().zip(reports) {
        let report = report?;
        runs += report.runs;
        margins.push(Margin {
            controller: controller.to_string(),
            run: id.to_string(),
            what: what.to_string(),
            over: over.to_string(),
            nominal,
            report,
        });
    }

    // The claims: every single run, then the sweeps' boundary points.
    let mut items: Vec<(String, String, Config, RunMetrics)> = Vec::new();
    for (id, p) in &plan.runs {
        let run = results.run(id)?;
        let file = p
            .scenario
            .file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default();
        let what = if p.set.is_empty() {
            file
        } else {
            format!("{file} {}", p.set.join(" "))
        };
        items.push((id.clone(), what, p.config.clone(), run.metrics.clone()));
    }
    for sid in BOUNDARY_SWEEPS {
        let (Some(ps), Some(sr)) = (plan.sweeps.get(sid), results.sweeps.get(sid)) else {
            continue;
        };
        let first_fail = sr
            .points
            .iter()
            .position(|p| !crate::tables::completed(&p.metrics));
        let Some(f) = first_fail else { continue };
        let mut picks = vec![f];
        if f > 0 {
            picks.insert(0, f - 1);
        }
        for i in picks {
            let point = &sr.points[i];
            let axes: Vec<String> = sr
                .keys
                .iter()
                .zip(&point.values)
                .map(|(k, v)| format!("{k} = {v}"))
                .collect();
            let seed = point
                .seed
                .map(|s| format!(" (noise seed {s})"))
                .unwrap_or_default();
            items.push((
                format!("{sid}: {}{seed}", axes.join(", ")),
                format!(
                    "{} point {i}",
                    ps.file
                        .file_name()
                        .map(|f| f.to_string_lossy().into_owned())
                        .unwrap_or_default()
                ),
                ps.points[i].2.clone(),
                point.metrics.clone(),
            ));
        }
    }
    let mut configs: Vec<Config> = Vec::new();
    let mut grids: Vec<Vec<LevelGrid>> = Vec::new();
    for (id, _, cfg, _) in &items {
        let src = resolved_source(cfg, id)?;
        let levels = refine_sources(&src, cfg, REFINE_LEVELS)
            .map_err(|e| ReproduceError::Input(format!("refinement of `{id}`: {e}")))?;
        grids.push(levels.iter().map(|(g, _)| *g).collect());
        configs.extend(levels.into_iter().map(|(_, c)| c));
    }
    let exec = ExecOptions {
        jobs,
        progress: progress.then(|| "reproduce: refinement".to_string()),
        cancel,
    };
    let out = execute_map(&configs, &exec, Trajectory::EndsOnly, |_, _, run| {
        Ok(run.metrics)
    });
    runs += out.len();
    let mut it = out.into_iter();
    let mut claims = Vec::with_capacity(items.len());
    for ((id, what, cfg, m0), grid) in items.into_iter().zip(grids) {
        let mut levels = vec![Level::new(
            LevelGrid {
                level: 0,
                dt: cfg.dt(),
                steps: cfg.steps(),
                control_period: cfg.control_period(),
                control_every: cfg.control_every(),
                record_every: cfg.record_every(),
            },
            &m0,
        )];
        for g in grid {
            let m = match it.next() {
                Some(Some(Ok(m))) => m,
                Some(None) | None => return Err(ReproduceError::Interrupted),
                Some(Some(Err(e))) => {
                    return Err(ReproduceError::Internal(format!(
                        "a refined run of `{id}` failed: {e}"
                    )));
                }
            };
            levels.push(Level::new(g, &m));
        }
        claims.push(Claim {
            id,
            what,
            refine: RefineReport::from_levels(cfg.name(), levels),
        });
    }
    Ok(MarginResults {
        margins,
        claims,
        runs,
        horizon,
    })
}

fn ms(x: f64) -> String {
    format!("{} ms", sig(1e3 * x))
}

/// A margin in words: `11.12 ms` or `none (fails at 0)` or `>= 16 ms`.
pub fn margin_text(m: &MarginReport) -> String {
    match (m.limited_by, m.margin) {
        (ppc_tune::Limit::NoFailure, Some(v)) => format!(">= {}", ms(v)),
        (_, Some(v)) => ms(v),
        (_, None) => format!("none (fails at {})", ms(m.lo)),
    }
}

fn find<'a>(r: &'a MarginResults, run: &str, what: &str) -> Option<&'a Margin> {
    r.margins.iter().find(|m| m.run == run && m.what == what)
}

/// The margins table and the refinement table (`margins.csv`, `refinement.csv`).
pub fn tables(r: &MarginResults) -> (TextTable, TextTable) {
    let mut m = TextTable {
        header: [
            "controller",
            "run",
            "delay",
            "over",
            "nominal [s]",
            "margin [s]",
            "first failing [s]",
            "first failing: exit",
            "monotone",
            "runs",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect(),
        rows: Vec::new(),
    };
    for x in &r.margins {
        let rep = &x.report;
        m.rows.push(vec![
            x.controller.clone(),
            x.run.clone(),
            x.what.clone(),
            x.over.clone(),
            x.nominal.map(|v| v.to_string()).unwrap_or_default(),
            rep.margin.map(|v| v.to_string()).unwrap_or_default(),
            rep.first_failing.map(|v| v.to_string()).unwrap_or_default(),
            rep.violation.as_ref().map(exit_text).unwrap_or_default(),
            rep.monotone.to_string(),
            rep.runs.to_string(),
        ]);
    }
    let mut header = vec!["claim".to_string(), "run".to_string()];
    let n = r.claims.first().map_or(0, |c| c.refine.levels.len());
    if let Some(c) = r.claims.first() {
        for l in &c.refine.levels {
            header.push(format!("dt = {:e}", l.grid.dt));
        }
    }
    header.push("stable".into());
    header.push("verdict".into());
    let mut t = TextTable {
        header,
        rows: Vec::new(),
    };
    for c in &r.claims {
        let mut row = vec![c.id.clone(), c.what.clone()];
        for j in 0..n {
            row.push(
                c.refine
                    .levels
                    .get(j)
                    .map(Level::outcome_text)
                    .unwrap_or_default(),
            );
        }
        row.push(if c.refine.stable { "yes" } else { "NO" }.into());
        row.push(c.refine.verdict.clone());
        t.rows.push(row);
    }
    (m, t)
}

/// Writes `margins.csv` and `refinement.csv` into `dir`.
pub fn write(r: &MarginResults, dir: &Path) -> Result<Vec<PathBuf>, ReproduceError> {
    let (m, t) = tables(r);
    let mut files = Vec::new();
    for (name, table) in [("margins.csv", m), ("refinement.csv", t)] {
        let p = dir.join(name);
        ppc_outdir::write_atomic(&p, table.to_csv().as_bytes())
            .map_err(|e| ReproduceError::Internal(format!("writing {}: {e}", p.display())))?;
        files.push(p);
    }
    Ok(files)
}

/// The claims whose verdict depends on the step size, in words: the outcome at each step,
/// `left at 4.42 s / left at 4.57 s / inside`.
pub fn unstable(r: &MarginResults) -> Vec<String> {
    r.claims
        .iter()
        .filter(|c| !c.refine.stable)
        .map(|c| {
            let steps: Vec<String> = c
                .refine
                .levels
                .iter()
                .map(|l| match (&l.outcome, &l.exit) {
                    (OutcomeKind::Inside, _) => "inside".to_string(),
                    (OutcomeKind::Diverged, Some(e)) => format!("diverged at {} s", sig(e.t)),
                    (_, Some(e)) => format!("left at {} s", sig(e.t)),
                    (k, None) => k.as_str().to_string(),
                })
                .collect();
            format!("`{}` ({})", c.id, steps.join(" / "))
        })
        .collect()
}

/// The section (see the module docs); every sentence from `r`.
pub fn section(r: &MarginResults, doc: &mut Doc) -> Result<(), ReproduceError> {
    doc.h(2, "Margins and convergence");
    doc.p(format!(
        "How much delay each controller takes with the paper's gains and funnels on the paper's arm, and whether the report's funnel-exit verdicts hold at a smaller step. A run holds its funnel when it completes its horizon with the true error of every joint inside lambda_i1 (the criterion of `ppc margin`). Each margin is searched from 0 by `ppc margin --lo 0` (coarse scan + bisection, tolerance 1% of the margin) from the run of `reproduce.toml` named in the table, the other delay as in that run (Delay 1: 8 ms). {} simulations.",
        r.runs
    ));
    let (_, rt) = tables(r);
    let mut shown = TextTable {
        header: vec![
            "controller".into(),
            "run".into(),
            "input delay, bound tied (tau_u = taubar_u)".into(),
            "first failing".into(),
            "state delay (tau_s)".into(),
            "first failing".into(),
        ],
        rows: Vec::new(),
    };
    let cell = |m: Option<&Margin>| -> (String, String) {
        match m {
            Some(m) => (
                margin_text(&m.report),
                match (&m.report.first_failing, &m.report.violation) {
                    (Some(b), Some(e)) => format!("{}: {}", ms(*b), exit_text(e)),
                    (Some(b), None) => format!(
                        "{}: {}",
                        ms(*b),
                        m.report.first_failing_status.clone().unwrap_or_default()
                    ),
                    _ => "none up to the search's end".into(),
                },
            ),
            None => (String::new(), String::new()),
        }
    };
    for (run, controller) in MARGIN_RUNS {
        let (a, b) = cell(find(r, run, MARGIN_KEYS[0].0));
        let (c, d) = cell(find(r, run, MARGIN_KEYS[1].0));
        shown
            .rows
            .push(vec![controller.into(), run.into(), a, b, c, d]);
    }
    doc.table(shown);

    // Sentences from the margins.
    let mut s = Vec::new();
    let value = |run: &str, what: &str| find(r, run, what).and_then(|m| m.report.margin);
    let nominal = |run: &str, what: &str| find(r, run, what).and_then(|m| m.nominal);
    for (what, _) in MARGIN_KEYS {
        if let (Some(p), Some(b)) = (value("delay1", what), value("bechlioulis_delay1", what))
            && b > 0.0
        {
            s.push(format!(
                "Margin of the {what}: the proposed PPC's is {} the delay-unaware Bechlioulis PPC's ({} against {}).",
                if p > b {
                    format!("{}x", sig(p / b))
                } else if p < b {
                    format!("below ({}x)", sig(p / b))
                } else {
                    "equal to".into()
                },
                ms(p),
                ms(b)
            ));
        }
    }
    for (run, controller) in MARGIN_RUNS {
        let (Some(m), Some(n)) = (
            find(r, run, MARGIN_KEYS[0].0).map(|m| &m.report),
            nominal(run, MARGIN_KEYS[0].0),
        ) else {
            continue;
        };
        let v = m.margin.unwrap_or(0.0);
        s.push(format!(
            "For {}{controller}, Delay 1's input delay of {} is {} its margin{}.",
            if controller.starts_with("proposed") {
                "the "
            } else {
                ""
            },
            ms(n),
            if v >= n { "within" } else { "beyond" },
            if v >= n {
                format!(" ({} of headroom)", ms(v - n))
            } else {
                ", consistent with its run under Delay 1 leaving the funnel".to_string()
            }
        ));
    }
    let exits: Vec<f64> = r
        .margins
        .iter()
        .filter_map(|m| m.report.violation.as_ref().map(|e| e.t))
        .collect();
    let late = exits.iter().filter(|t| **t > 0.5 * r.horizon).count();
    if late > 0 {
        let lo = exits.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = exits.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        s.push(format!(
            "{} of the {} first failing runs leave the funnel in the second half of the {} s horizon (exits from t = {} to {} s): the margins hold for this horizon, and a longer run may leave earlier.",
            late,
            exits.len(),
            sig(r.horizon),
            sig(lo),
            sig(hi)
        ));
    }
    let nm: Vec<String> = r
        .margins
        .iter()
        .filter(|m| !m.report.monotone)
        .map(|m| format!("{} ({})", m.controller, m.what))
        .collect();
    s.push(if nm.is_empty() {
        "Every search found failure monotone in the delay on its evaluated points.".to_string()
    } else {
        format!(
            "NOT monotone (a passing delay above a failing one): {}; margin.json-style details in margins.csv.",
            nm.join(", ")
        )
    });
    doc.p(s.join(" "));

    // Refinement.
    doc.h(
        3,
        "Are the funnel-exit verdicts converged in the step size?",
    );
    let stable = r.claims.iter().filter(|c| c.refine.stable).count();
    let dts = r.claims.first().map(|c| c.refine.dts()).unwrap_or_default();
    doc.p(format!(
        "Every run of the report with its stated verdict (its status: completed, or left the funnel at a time) and the boundary points of the sampling study and of Table 3's k11 row, rerun at dt/2 and dt/4 ({dts} s) with t_end, the control period and the recording interval kept in time. A verdict is stable when the outcome is the same at every step and exit times agree within {} s. {stable} of {} verdicts are stable.",
        ppc_tune::refine::EXIT_TIME_TOLERANCE,
        r.claims.len()
    ));
    let bad = unstable(r);
    if bad.is_empty() {
        doc.p("No verdict of the report depends on the step size.");
    } else {
        doc.p(format!(
            "These verdicts depend on the step size (outcomes at {dts} s; the report states the first): {}.",
            bad.join("; ")
        ));
    }
    // The question of the Bechlioulis runs, answered explicitly.
    let mut b = Vec::new();
    for k in [1, 2] {
        if let Some(c) = r
            .claims
            .iter()
            .find(|c| c.id == format!("bechlioulis_delay{k}"))
        {
            let first = &c.refine.levels[0];
            let last = c.refine.levels.last().unwrap_or(first);
            let still = last.outcome != OutcomeKind::Inside;
            b.push(format!(
                "under Delay {k} it {} at dt = {:e} ({}; at dt = {:e}: {})",
                if still && first.outcome != OutcomeKind::Inside {
                    "still leaves the funnel"
                } else if still {
                    "leaves the funnel only"
                } else if first.outcome != OutcomeKind::Inside {
                    "no longer leaves the funnel"
                } else {
                    "keeps the funnel"
                },
                last.grid.dt,
                last.outcome_text(),
                first.grid.dt,
                first.outcome_text()
            ));
        }
    }
    if !b.is_empty() {
        doc.p(format!("Bechlioulis's PPC: {}.", b.join("; ")));
    }
    doc.table(rt);
    Ok(())
}
