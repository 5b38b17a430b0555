//! `ppc tune`: the PPC gains that minimise a tracking-and-effort cost while the funnel holds
//! over a set of delay cases (worst case), by Nelder-Mead in the logarithms of the gains
//! (`ppc-tune`); writes the tuned scenario, tune.json and a convergence plot.
//!
//! Exit codes: 0 the tuning ran, 2 invalid input (nothing is run or written), 1 internal
//! error, 130 interrupted (nothing is written).

use std::path::PathBuf;
use std::time::Instant;

use ppc_sweep::ExecOptions;
use ppc_tune::margin::sig;
use ppc_tune::tune::{
    CONVERGENCE_PLOT, DEFAULT_BUDGET, TUNE_FILE, TUNED_SCENARIO, TuneRequest, Tuner,
};

use crate::Failure;
use crate::margin::tune_failure;

/// Arguments of `ppc tune`.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// Scenario file (TOML) with a PPC controller: its gains are the start.
    scenario: PathBuf,
    /// Case file: `[[case]]` tables (name, set = ["KEY=VALUE", ...]) the funnel must hold
    /// on, `[[holdout]]` tables for the comparison only, optional horizon, weight, rates
    /// [default: one case, the scenario itself].
    #[arg(long)]
    cases: Option<PathBuf>,
    /// Distinct cost evaluations at most (each runs every tuning case).
    #[arg(long, default_value_t = DEFAULT_BUDGET)]
    budget: usize,
    /// Seed of Nelder-Mead's first simplex.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The tuning runs' t_end in seconds (the comparison always uses the scenario's)
    /// [default: the case file's horizon, else the scenario's t_end].
    #[arg(long)]
    horizon: Option<f64>,
    /// The effort weight w of the cost [default: the case file's, else 0.1].
    #[arg(long)]
    weight: Option<f64>,
    /// Also tune the position funnel rates (never below the scenario's).
    #[arg(long)]
    rates: bool,
    /// Output directory [default: runs/tune-NAME].
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    common: crate::margin::SearchArgs,
}

pub(crate) fn tune(args: &Args) -> Result<(), Failure> {
    let started = Instant::now();
    let source = crate::run::source(Some(&args.scenario), &args.common.set)?;
    let request = TuneRequest {
        source,
        cases: args.cases.clone(),
        budget: args.budget,
        seed: args.seed,
        horizon: args.horizon,
        weight: args.weight,
        rates: args.rates,
    };
    let tuner = Tuner::new(&request).map_err(tune_failure)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| crate::run::default_out(&format!("tune-{}", tuner.base().name())));
    let policy = ppc_outdir::Policy {
        force: args.common.force,
    };
    crate::run::check_output(&out, ppc_outdir::Kind::Tune, policy, 8 * 1024 * 1024)?;
    let cancel = crate::run::cancel_on_ctrl_c("tuning")?;
    let exec = ExecOptions {
        jobs: args.common.jobs,
        progress: None,
        cancel: Some(cancel),
    };
    let report = tuner
        .run(&exec, true)
        .map_err(|e| crate::margin::search_failure(e, &out))?;
    let staging = crate::run::begin_output(&out, ppc_outdir::Kind::Tune, policy)?;
    tuner.write(&report, staging.path()).map_err(tune_failure)?;
    crate::run::publish(staging, &report.verdict, true)?;
    let fmt = |v: &[f64]| v.iter().map(|x| sig(*x)).collect::<Vec<_>>().join(", ");
    println!("scenario {} ({})", report.scenario, report.source);
    println!(
        "cases   {} tuning, {} held out{}; horizon {} s for tuning, {} s for the comparison",
        report.cases.len(),
        report.holdout.len(),
        report
            .case_file
            .as_ref()
            .map(|f| format!(" ({f})"))
            .unwrap_or_default(),
        report.horizon,
        report.full_horizon
    );
    println!(
        "search  {} of {} evaluations, seed {}; {}",
        report.evaluations_used, report.budget, report.seed, report.termination
    );
    println!(
        "cost    worst case over the tuning cases: start {} ({}), tuned {} ({}, evaluation {})",
        sig(report.start.cost),
        report.start.worst_case,
        sig(report.best.cost),
        report.best.worst_case,
        report.best.index
    );
    for (name, g) in [
        ("start", &report.start.gains),
        ("tuned", &report.best.gains),
    ] {
        println!("{name}   k_position = [{}]", fmt(&g.k_position));
        println!("        k_velocity = [{}]", fmt(&g.k_velocity));
        if let Some(r) = &g.position_rate {
            println!("        position_funnel.rate = [{}]", fmt(r));
        }
    }
    println!("case                             start                          tuned");
    for c in &report.comparison {
        let cell = |r: &ppc_tune::tune::CaseResult| match &r.exit {
            Some(e) if r.status != "inside" => {
                format!("{} at {} s (J {})", r.status, sig(e.t), sig(r.cost))
            }
            _ => format!("{} (J {})", r.status, sig(r.cost)),
        };
        println!(
            "{:<32} {:<30} {}",
            format!("{}{}", c.name, if c.held_out { " (held out)" } else { "" }),
            cell(&c.start),
            cell(&c.tuned)
        );
    }
    println!("verdict {}", report.verdict);
    println!(
        "time    {:.1} s; wrote {TUNED_SCENARIO}, {TUNE_FILE}, {CONVERGENCE_PLOT}.png, {CONVERGENCE_PLOT}.svg to {}",
        started.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}
