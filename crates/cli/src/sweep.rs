//! `ppc sweep`: validate a sweep file, run every combination in parallel, write results.csv.
//!
//! Exit codes: 0 the sweep ran (whatever the runs' statuses), 2 invalid input (nothing is
//! written), 1 internal error, 130 interrupted by Ctrl-C (a valid partial results.csv with the
//! finished runs is written first).

use std::io::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use ppc_sweep::{ExecOptions, RunOptions, Sweep, SweepError, check_out_dir};

use crate::Failure;

/// Arguments of `ppc sweep`.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// Sweep file (TOML): a base scenario and the axes to vary.
    sweep: PathBuf,
    /// Output directory [default: runs/sweep-NAME, NAME the sweep's name or file stem].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (0 = one per core).
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Allow more runs than the limit (10000), and an output directory with other content.
    #[arg(long)]
    force: bool,
    /// Also write each run's metrics.json, trajectory.csv and scenario.toml under DIR/runs/NNNN/.
    #[arg(long)]
    save_runs: bool,
}

fn failure(e: SweepError) -> Failure {
    if e.is_input() {
        Failure::input(e)
    } else {
        Failure::internal(e)
    }
}

pub(crate) fn sweep(args: &Args) -> Result<(), Failure> {
    let started = Instant::now();
    let sweep = Sweep::load(&args.sweep, args.force).map_err(failure)?;
    for w in &sweep.warnings {
        eprintln!("warning: {w}");
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| crate::run::default_out(&format!("sweep-{}", sweep.name)));
    check_out_dir(&out, args.force).map_err(failure)?;
    // The disk the outputs need: results.csv (about 1 KiB a run) and, with --save-runs,
    // every run's trajectory at its estimated size.
    let needed: f64 = sweep
        .configs
        .iter()
        .map(|c| {
            1024.0
                + if args.save_runs {
                    c.trajectory_bytes() + 4096.0
                } else {
                    0.0
                }
        })
        .sum();
    ppc_outdir::check_space(&out, needed as u64).map_err(crate::run::outdir_failure)?;

    let cancel =
        crate::run::cancel_on_ctrl_c("sweep: the runs in flight stop at their next check")?;

    let jobs = if args.jobs == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        args.jobs
    };
    let options = RunOptions {
        exec: ExecOptions {
            jobs: args.jobs,
            progress: Some(format!("sweep {}", sweep.name)),
            cancel: Some(cancel),
        },
        save_runs: args.save_runs,
        force: args.force,
    };
    let report = sweep.run(&out, &options).map_err(failure)?;
    for note in &report.notes {
        eprintln!("note: {note}");
    }
    let c = report.counts;
    let results = out.join(ppc_sweep::RESULTS_FILE);

    println!(
        "sweep   {} ({}): {} runs over {}, {}{}",
        sweep.name,
        sweep.path.display(),
        c.total,
        sweep.base_path.display(),
        sweep.file.mode.as_str(),
        if sweep.file.seeds > 1 {
            format!(", {} seeds per combination", sweep.file.seeds)
        } else {
            String::new()
        }
    );
    println!(
        "status  {} of {} finished: {} completed, {} funnel_violated, {} diverged, {} error",
        c.finished, c.total, c.completed, c.funnel_violated, c.diverged, c.failed
    );
    let failed: Vec<String> = sweep
        .runs
        .iter()
        .zip(&report.records)
        .filter_map(|(r, rec)| match rec {
            Some(Err(e)) => Some(format!("        run {}: {e}", r.index)),
            _ => None,
        })
        .collect();
    for line in failed.iter().take(5) {
        println!("{line}");
    }
    if failed.len() > 5 {
        println!(
            "        ... and {} more (see results.csv)",
            failed.len() - 5
        );
    }
    println!(
        "time    {:.3} s wall on {} thread(s)",
        started.elapsed().as_secs_f64(),
        jobs.min(c.total.max(1))
    );
    println!(
        "wrote   {}, {}{}",
        results.display(),
        ppc_sweep::SWEEP_FILE,
        if args.save_runs {
            format!(", {}/NNNN/", ppc_sweep::RUNS_DIR)
        } else {
            String::new()
        }
    );
    if !report.save_errors.is_empty() {
        return Err(Failure::internal(format!(
            "{} run directories could not be written:\n  {}",
            report.save_errors.len(),
            report.save_errors.join("\n  ")
        )));
    }
    if c.interrupted() {
        let _ = std::io::stdout().flush();
        eprintln!(
            "interrupted: {} of {} runs finished; partial results in {}",
            c.finished,
            c.total,
            results.display()
        );
        std::process::exit(i32::from(crate::run::INTERRUPTED));
    }
    Ok(())
}
