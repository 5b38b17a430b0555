//! `ppc reproduce`: every figure and table of Wang, Shen, Li and Zhang (Electronics 2025, 14,
//! 4218) regenerated from the scenario and sweep files in `scenarios/paper/`, ours beside the
//! paper's, with a report that explains each difference by an experiment.
//!
//! The runs are listed in `scenarios/paper/reproduce.toml` (the manifest): single runs by id
//! (a scenario file and `--set`-style overrides) and sweeps by id (a sweep file and
//! overrides). [`reproduce`] validates all of them, runs them in parallel, then writes into
//! the output directory:
//!
//! ```text
//! figures/fig02-joint-angles.{png,svg} ... fig12-observer-d2, table1-delays, sampling-study, chen-gain,
//!         robustness-funnel, robustness-rmse
//! table1.csv  table2.csv  table3.csv  sampling.csv  robustness.csv  robustness-limits.csv  runs.csv
//! report.md   report.html (self-contained: figures embedded, no network access)
//! ```
//!
//! ```no_run
//! let opts = ppc_reproduce::Options::new("scenarios/paper/reproduce.toml", "runs/reproduce");
//! let summary = ppc_reproduce::reproduce(&opts).unwrap();
//! println!("{} runs, largest stable sampling period {:?}", summary.runs, summary.largest_stable_period);
//! ```

pub mod differences;
pub mod embedded;
pub mod figures;
pub mod manifest;
pub mod margins;
pub mod paper;
pub mod report;
pub mod robustness;
pub mod runner;
pub mod tables;

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use ppc_outdir::write_atomic;

use crate::manifest::Plan;
use crate::report::{Block, Doc};
use crate::tables::{TextTable, num, rmse, status};

/// Why the reproduction could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReproduceError {
    /// A manifest, scenario or sweep file is invalid, or the output directory is unusable.
    #[error("{0}")]
    Input(String),
    /// Something failed that should not (a bug, or I/O).
    #[error("{0}")]
    Internal(String),
    /// Cancelled (Ctrl-C) before every run finished; nothing was written.
    #[error("interrupted before every run finished; nothing written")]
    Interrupted,
}

/// How to reproduce.
#[derive(Debug, Clone)]
pub struct Options {
    /// `scenarios/paper/reproduce.toml`.
    pub manifest: PathBuf,
    /// Output directory.
    pub out: PathBuf,
    /// Worker threads (0 = all cores).
    pub jobs: usize,
    /// Shorten every run to 2 s (for tests and a quick look; the numbers are then not the
    /// paper's).
    pub quick: bool,
    /// Overwrite an output directory that holds other files.
    pub force: bool,
    /// Show progress bars on stderr (hidden anyway when not a terminal).
    pub progress: bool,
    /// Set to cancel.
    pub cancel: Option<Arc<AtomicBool>>,
    /// How the report names the manifest (default: its path), e.g. for the copy built into
    /// the binary ([`embedded`]).
    pub manifest_label: Option<String>,
}

impl Options {
    /// Defaults: all cores, full horizon, no force, progress on.
    pub fn new(manifest: impl Into<PathBuf>, out: impl Into<PathBuf>) -> Options {
        Options {
            manifest: manifest.into(),
            out: out.into(),
            jobs: 0,
            quick: false,
            force: false,
            progress: true,
            cancel: None,
            manifest_label: None,
        }
    }
}

/// What was made.
#[derive(Debug, Clone)]
pub struct Summary {
    /// Simulations run.
    pub runs: usize,
    /// Files written.
    pub files: Vec<PathBuf>,
    /// Table 2 as written.
    pub table2: TextTable,
    /// Table 3 as written.
    pub table3: TextTable,
    /// The largest controller period with every shorter one completing.
    pub largest_stable_period: Option<f64>,
    /// The robustness study's table: per controller and burstiness, the largest loss rate
    /// and jitter at which every seed kept the funnel.
    pub robustness: TextTable,
    /// The differences and their tested causes.
    pub differences: Vec<differences::Difference>,
    /// Wall time of each phase \[s\] (validation, simulation, figures, tables and report).
    pub timings: Vec<(&'static str, f64)>,
    /// What publishing the output repaired or moved aside, one sentence each (to print).
    pub notes: Vec<String>,
}

/// Checks, before anything runs, that `dir` may take a reproduction: the policy of every
/// command ([`ppc_outdir::check_target`]): absent, empty, or an earlier output of ours;
/// another directory only with `force` (it is then moved aside, never deleted).
pub fn check_out_dir(dir: &Path, force: bool) -> Result<(), ReproduceError> {
    ppc_outdir::check_target(
        dir,
        ppc_outdir::Kind::Reproduce,
        ppc_outdir::Policy { force },
    )
    .map(|_| ())
    .map_err(outdir_error)
}

fn outdir_error(e: ppc_outdir::OutDirError) -> ReproduceError {
    match e {
        ppc_outdir::OutDirError::Io { .. } => ReproduceError::Internal(e.to_string()),
        other => ReproduceError::Input(other.to_string()),
    }
}

/// The estimate of a reproduction's output \[bytes\], checked against the free space before
/// anything runs (measured: 6.1 MB with `--quick`, the figures and `report.html` most of it).
pub const OUTPUT_BYTES: u64 = 32 << 20;

/// Every simulation of a reproduction, before anything is written: the validated plan, the
/// results of its runs and sweeps, and the margins and refinements computed from them.
#[derive(Debug, Clone)]
pub struct Simulated {
    /// The manifest's plan (with `--quick`'s horizon applied).
    pub plan: Plan,
    /// Every run and sweep of the plan.
    pub results: runner::Results,
    /// The "Margins and convergence" section's searches and refinements.
    pub margins: margins::MarginResults,
    /// Wall time of each phase so far \[s\].
    pub timings: Vec<(&'static str, f64)>,
}

/// Runs the whole reproduction and writes its files (see the crate docs): [`simulate()`], then
/// [`write()`].
pub fn reproduce(opts: &Options) -> Result<Summary, ReproduceError> {
    check_out_dir(&opts.out, opts.force)?;
    ppc_outdir::check_space(&opts.out, OUTPUT_BYTES).map_err(outdir_error)?;
    let sim = simulate(opts)?;
    write(opts, &sim)
}

/// Every simulation of the reproduction `opts` asks for (the manifest, `quick`, `jobs`,
/// `progress`, `cancel`), nothing written.
pub fn simulate(opts: &Options) -> Result<Simulated, ReproduceError> {
    let extra: Vec<String> = if opts.quick {
        vec!["sim.t_end=2".to_string()]
    } else {
        Vec::new()
    };
    let clock = std::time::Instant::now();
    let mut timings = Vec::new();
    let lap = |name: &'static str, timings: &mut Vec<(&'static str, f64)>| {
        timings.push((
            name,
            clock.elapsed().as_secs_f64() - timings.iter().map(|t: &(&str, f64)| t.1).sum::<f64>(),
        ));
    };
    let plan = Plan::load(&opts.manifest, &extra)?;
    lap("validate every run", &mut timings);
    let results = runner::run_plan(&plan, opts.jobs, opts.progress, opts.cancel.clone())?;
    lap("simulate", &mut timings);
    // Margins and convergence (margins.rs): its own runs.
    let margins = margins::compute(
        &plan,
        &results,
        opts.jobs,
        opts.progress,
        opts.cancel.clone(),
    )?;
    lap("margins and refinement", &mut timings);
    Ok(Simulated {
        plan,
        results,
        margins,
        timings,
    })
}

/// Writes the reproduction of `sim` into `opts.out` (figures, tables, report.md,
/// report.html), published whole; `opts.quick` must be what `sim` was simulated with (the
/// report says so).
pub fn write(opts: &Options, sim: &Simulated) -> Result<Summary, ReproduceError> {
    check_out_dir(&opts.out, opts.force)?;
    let (plan, results) = (&sim.plan, &sim.results);
    let clock = std::time::Instant::now();
    let mut timings = sim.timings.clone();
    let done = timings.iter().map(|t| t.1).sum::<f64>();
    let lap = |name: &'static str, timings: &mut Vec<(&'static str, f64)>| {
        timings.push((
            name,
            done + clock.elapsed().as_secs_f64()
                - timings.iter().map(|t: &(&str, f64)| t.1).sum::<f64>(),
        ));
    };
    let manifest_name = opts
        .manifest_label
        .clone()
        .unwrap_or_else(|| plan.path.display().to_string());

    let io = |p: &Path, e: std::io::Error| {
        ReproduceError::Internal(format!("writing {}: {e}", p.display()))
    };
    // Everything goes into a staging directory published whole at the end.
    let staging = ppc_outdir::Staging::begin(
        &opts.out,
        ppc_outdir::Kind::Reproduce,
        ppc_outdir::Policy { force: opts.force },
    )
    .map_err(outdir_error)?;
    let mut notes: Vec<String> = staging.notes().to_vec();
    let dir = staging.path().to_path_buf();
    let figdir = dir.join("figures");
    std::fs::create_dir_all(&figdir).map_err(|e| io(&figdir, e))?;
    let mut files = Vec::new();

    let mut doc = Doc::default();
    doc.h(
        1,
        "Reproduction of Wang, Shen, Li and Zhang, Electronics 2025, 14, 4218",
    );
    doc.p(format!(
        "Generated by `ppc reproduce` from `{}`{}. Every figure and table of the paper, ours beside the paper's; every difference larger than 10% gets a hypothesis and an experiment below. The switches of SPEC section 8 are at their defaults unless a run's overrides say otherwise: reference x_d(theta_s) in z, the scaled velocity law of eq. 13, the standard inertia (m2 on the cos q2 terms), measurement noise (off except in Figure 8 and Table 3), gravity on (g = 9.81), Chen's observer with Y = c I and c = 5, Figure 6 case b on both joints, the zero-order hold (when used) on the controller output only.",
        manifest_name,
        if opts.quick { " with --quick (every run shortened to 2 s: the numbers are NOT comparable with the paper's)" } else { "" }
    ));

    // Figures.
    let studies = robustness::studies(results)?;
    let mut figs = figures::all(results)?;
    figs.extend(robustness::figures(&studies));
    let mut fig_blocks = Vec::new();
    for f in &figs {
        let stem = figdir.join(&f.stem);
        ppc_plot::render(&f.figure, &stem).map_err(|e| ReproduceError::Internal(e.to_string()))?;
        let (png, svg) = ppc_plot::output_paths(&stem);
        let bytes = std::fs::read(&png).map_err(|e| io(&png, e))?;
        fig_blocks.push(Block::Figure {
            png: format!("figures/{}.png", f.stem),
            title: f.figure.title.clone(),
            caption: f.caption.clone(),
            bytes,
        });
        files.push(png);
        files.push(svg);
    }
    lap("render figures", &mut timings);
    let fig_block = |stem: &str| -> Option<Block> {
        figs.iter()
            .position(|f| f.stem == stem)
            .map(|i| fig_blocks[i].clone())
    };

    // Tables.
    let t1 = tables::table1(results)?;
    let t2 = tables::table2(results)?;
    let t3 = tables::table3(results, "")?;
    let (ts, largest) = tables::sampling(results, "sampling")?;
    let runs_table = runs_table(plan, results);
    let robust_cells = robustness::cells_table(&studies);
    let robust_limits = robustness::limits_table(&studies);
    for (name, t) in [
        ("table1.csv", &t1),
        ("table2.csv", &t2),
        ("table3.csv", &t3),
        ("sampling.csv", &ts),
        ("robustness.csv", &robust_cells),
        ("robustness-limits.csv", &robust_limits),
        ("runs.csv", &runs_table),
    ] {
        let p = dir.join(name);
        write_atomic(&p, t.to_csv().as_bytes()).map_err(|e| io(&p, e))?;
        files.push(p);
    }

    doc.h(
        2,
        "Table 2: RMSE of the controllers and the observers (Delay 1)",
    );
    doc.p("Tracking RMSE sqrt(mean (q_i - q_di)^2) over the whole run, transient included; observer RMSE of d_hat_i - d_i. Ratio = ours / paper.");
    doc.table(t2.clone());
    doc.h(2, "Figures 2-5: the proposed controller under Delay 1");
    for s in [
        "fig02-joint-angles",
        "fig03-joint-velocities",
        "fig04-position-errors",
        "fig05-velocity-errors",
    ] {
        doc.blocks.extend(fig_block(s));
    }
    let d1 = results.run("delay1")?;
    doc.p(format!(
        "The true error stays inside its funnel: max |e_i|/lambda_i1 = {} (joint 1), {} (joint 2); status {}.",
        num(d1.metrics.joints[0].max_error_over_bound),
        num(d1.metrics.joints[1].max_error_over_bound),
        status(&d1.metrics)
    ));
    doc.h(2, "Figure 6: two prescribed performances");
    doc.blocks.extend(fig_block("fig06-funnel-cases"));
    let cb = results.run("case_b")?;
    doc.p(format!(
        "Case b: {}; max |e_i|/lambda_i1 = {}, {}.",
        status(&cb.metrics),
        num(cb.metrics.joints[0].max_error_over_bound),
        num(cb.metrics.joints[1].max_error_over_bound)
    ));
    doc.h(2, "Table 1 and Figure 7: the delays");
    doc.table(t1);
    doc.blocks.extend(fig_block("table1-delays"));
    doc.blocks.extend(fig_block("fig07-torque-differences"));
    let mut dt = TextTable {
        header: vec![
            "run".into(),
            "status".into(),
            "RMSE 1".into(),
            "RMSE 2".into(),
            "max e/lambda 1".into(),
            "max e/lambda 2".into(),
        ],
        rows: Vec::new(),
    };
    for k in 0..=4 {
        let run = results.run(&format!("delay{k}"))?;
        let [a, b] = rmse(run, false);
        dt.rows.push(vec![
            format!("delay{k}"),
            status(&run.metrics),
            num(a),
            num(b),
            num(run.metrics.joints[0].max_error_over_bound),
            num(run.metrics.joints[1].max_error_over_bound),
        ]);
    }
    doc.p("The proposed controller under each delay:");
    doc.table(dt);
    doc.h(2, "Figure 8: noise");
    doc.blocks.extend(fig_block("fig08-noise-levels"));
    doc.h(2, "Figure 9: against Bechlioulis's PPC");
    doc.blocks.extend(fig_block("fig09-controller-comparison"));
    doc.h(2, "Figures 10-12: the observers");
    for s in [
        "fig10-observer-error",
        "fig11-observer-d1",
        "fig12-observer-d2",
        "chen-gain",
    ] {
        doc.blocks.extend(fig_block(s));
    }
    doc.h(2, "Table 3: gain sensitivity under noise of variance 1e-6");
    doc.p("Joint-1 RMSE, mean over the noise seeds of each entry (measurement noise std 1e-3 on q and qd), one gain changed at a time.");
    doc.table(t3.clone());
    doc.h(2, "Sampling period");
    doc.p(format!(
        "The controller behind a zero-order hold, lambda_i1(inf) = 0.1, periods 1-40 ms. Largest period with every run up to it completed: {} (paper: unstable from 0.008 s).",
        largest.map(|v| format!("{} s", num(v))).unwrap_or_else(|| "none".into())
    ));
    doc.blocks.extend(fig_block("sampling-study"));
    doc.table(ts);

    let robust_figs: Vec<Block> = ["robustness-funnel", "robustness-rmse"]
        .iter()
        .filter_map(|s| fig_block(s))
        .collect();
    robustness::section(&studies, &mut doc, robust_figs);

    let diffs = differences::section(results, &mut doc)?;
    differences::switches(results, &mut doc)?;

    // Margins and convergence (margins.rs): margins.csv, refinement.csv.
    files.extend(margins::write(&sim.margins, &dir)?);
    margins::section(&sim.margins, &mut doc)?;

    doc.h(2, "What was run");
    doc.p(format!("{} simulations from `{}`: the single runs below (every scenario file and override) and {} sweeps ({}), each point of a sweep a run of its own. Per-run metrics: runs.csv.", plan.size(), manifest_name, plan.sweeps.len(), plan.sweeps.values().map(|s| format!("`{}` = {} ({} runs)", s.id, s.file.display(), s.points.len())).collect::<Vec<_>>().join(", ")));
    doc.table(runs_table);

    let md = dir.join("report.md");
    write_atomic(&md, doc.markdown().as_bytes()).map_err(|e| io(&md, e))?;
    let html = dir.join("report.html");
    write_atomic(
        &html,
        doc.html("ppc: reproduction of Wang et al. 2025").as_bytes(),
    )
    .map_err(|e| io(&html, e))?;
    files.push(md);
    files.push(html);
    let committed = staging
        .commit(&format!("reproduction from {manifest_name}"), true)
        .map_err(outdir_error)?;
    notes.extend(committed.notes);
    if let Some(r) = &committed.replaced {
        notes.push(format!(
            "the directory's previous content (not a ppc output) was moved to {}",
            r.display()
        ));
    }
    let files = files
        .iter()
        .map(|f| committed.path.join(f.strip_prefix(&dir).unwrap_or(f)))
        .collect();
    lap("tables and report", &mut timings);
    Ok(Summary {
        runs: plan.size(),
        files,
        notes,
        table2: t2,
        table3: t3,
        largest_stable_period: largest,
        robustness: robust_limits,
        differences: diffs,
        timings,
    })
}

/// One row per single run: id, scenario, overrides, status, RMSE, observer RMSE.
fn runs_table(plan: &Plan, r: &runner::Results) -> TextTable {
    let mut t = TextTable {
        header: [
            "id",
            "scenario",
            "overrides",
            "status",
            "rmse_1",
            "rmse_2",
            "observer_rmse_1",
            "observer_rmse_2",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect(),
        rows: Vec::new(),
    };
    for (id, p) in &plan.runs {
        if let Some(run) = r.runs.get(id) {
            let [a, b] = rmse(run, false);
            let [c, d] = rmse(run, true);
            let file = p
                .scenario
                .file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default();
            t.rows.push(vec![
                id.clone(),
                file,
                p.set.join(" "),
                status(&run.metrics),
                num(a),
                num(b),
                num(c),
                num(d),
            ]);
        }
    }
    t
}
