//! `ppc sweep`: validate a sweep file, run every combination in parallel, write results.csv;
//! `--shard I/N` runs one shard of it; `ppc sweep merge` combines the shards.
//!
//! Exit codes: 0 the sweep ran (whatever the runs' statuses), 2 invalid input (nothing is
//! written), 1 internal error, 130 interrupted by Ctrl-C (a valid partial results.csv with the
//! finished runs is written first).

use std::io::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use ppc_sweep::{ExecOptions, RunOptions, Shard, Sweep, SweepError, check_out_dir};

use crate::Failure;

/// Arguments of `ppc sweep`.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub(crate) struct Args {
    #[command(subcommand)]
    action: Option<Action>,
    /// Sweep file (TOML): a base scenario and the axes to vary.
    #[arg(required = true)]
    sweep: Option<PathBuf>,
    /// Output directory [default: runs/sweep-NAME, NAME the sweep's name or file stem; with
    /// --shard I/N: runs/sweep-NAME.shard-I-of-N].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Run only shard I of N (0-based): the runs I, I+N, I+2N, ... into a shard directory, for
    /// `ppc sweep merge` (e.g. --shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT).
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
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

/// `ppc sweep merge`.
#[derive(clap::Subcommand)]
enum Action {
    /// Merge the shard directories of one sweep (`ppc sweep SWEEP --shard I/N`, every I) into
    /// its results.csv and sweep.toml, byte-identical to the unsharded sweep's (and runs/NNNN
    /// when the shards saved them).
    Merge(MergeArgs),
}

#[derive(clap::Args)]
struct MergeArgs {
    /// The shard directories, in any order: every shard 0/N to N-1/N of one sweep, once each.
    #[arg(required = true, value_name = "SHARD_DIR")]
    shards: Vec<PathBuf>,
    /// Output directory [default: runs/sweep-NAME, NAME the sweep's name].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace an output directory that holds files other than an earlier ppc output (they
    /// are moved aside to DIR.replaced-N, never deleted).
    #[arg(long)]
    force: bool,
}

fn failure(e: SweepError) -> Failure {
    if e.is_input() {
        Failure::input(e)
    } else {
        Failure::internal(e)
    }
}

pub(crate) fn sweep(args: &Args) -> Result<(), Failure> {
    if let Some(Action::Merge(m)) = &args.action {
        return merge(m);
    }
    let started = Instant::now();
    let Some(path) = &args.sweep else {
        return Err(Failure::input(
            "give a sweep file: ppc sweep SWEEP.toml (or ppc sweep merge SHARD_DIR...)",
        ));
    };
    // The shard is checked before the sweep file is read (a typo fails fast on a cluster).
    let shard = args
        .shard
        .as_deref()
        .map(Shard::parse)
        .transpose()
        .map_err(failure)?;
    let sweep = Sweep::load(path, args.force).map_err(failure)?;
    for w in &sweep.warnings {
        eprintln!("warning: {w}");
    }
    let out = args.out.clone().unwrap_or_else(|| {
        crate::run::default_out(&match shard {
            Some(s) => format!("sweep-{}.shard-{}-of-{}", sweep.name, s.index, s.count),
            None => format!("sweep-{}", sweep.name),
        })
    });
    match shard {
        Some(_) => ppc_sweep::check_shard_dir(&out, args.force),
        None => check_out_dir(&out, args.force),
    }
    .map_err(failure)?;
    // The disk the outputs need: results.csv (about 1 KiB a run) and, with --save-runs,
    // every run's trajectory at its estimated size.
    let selected: Vec<usize> = match shard {
        Some(s) => s.runs(sweep.len()).collect(),
        None => (0..sweep.len()).collect(),
    };
    let needed: f64 = selected
        .iter()
        .map(|&i| &sweep.configs[i])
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
    let report = match shard {
        Some(s) => sweep.run_shard(&out, s, &options),
        None => sweep.run(&out, &options),
    }
    .map_err(failure)?;
    for note in &report.notes {
        eprintln!("note: {note}");
    }
    let c = report.counts;
    let results = out.join(ppc_sweep::RESULTS_FILE);

    println!(
        "sweep   {} ({}): {} runs over {}, {}{}",
        sweep.name,
        sweep.path.display(),
        sweep.len(),
        sweep.base_path.display(),
        sweep.file.mode.as_str(),
        if sweep.file.seeds > 1 {
            format!(", {} seeds per combination", sweep.file.seeds)
        } else {
            String::new()
        }
    );
    if let Some(s) = shard {
        println!(
            "shard   {s}: runs {}{} ({} of {})",
            (s.index..sweep.len())
                .step_by(s.count)
                .take(3)
                .map(|i| i.to_string())
                .collect::<Vec<_>>()
                .join(", "),
            if c.total > 3 { ", ..." } else { "" },
            c.total,
            sweep.len()
        );
    }
    println!(
        "status  {} of {} finished: {} completed, {} funnel_violated, {} diverged, {} error",
        c.finished, c.total, c.completed, c.funnel_violated, c.diverged, c.failed
    );
    let failed: Vec<String> = report
        .runs
        .iter()
        .zip(&report.records)
        .filter_map(|(r, rec)| match rec {
            Some(Err(e)) => Some(format!("        run {r}: {e}")),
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
        "wrote   {}, {}{}{}",
        results.display(),
        ppc_sweep::SWEEP_FILE,
        if shard.is_some() {
            format!(", {}", ppc_sweep::SHARD_FILE)
        } else {
            String::new()
        },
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

/// `ppc sweep merge SHARD_DIR... [--out DIR]`.
fn merge(args: &MergeArgs) -> Result<(), Failure> {
    // Every shard is checked before anything is written; the default output is named after
    // the sweep they belong to.
    let plan = ppc_sweep::check_shards(&args.shards).map_err(failure)?;
    let out = match &args.out {
        Some(o) => o.clone(),
        None => {
            // The name was checked when the sweep was loaded; shard.toml may have been edited.
            ppc_outdir::portable_name(plan.sweep(), ppc_sim::config::MAX_NAME_LEN).map_err(
                |e| {
                    Failure::input(format!(
                        "the shards' sweep name cannot name the default output runs/sweep-NAME ({}): give --out DIR",
                        e.rule
                    ))
                },
            )?;
            crate::run::default_out(&format!("sweep-{}", plan.sweep()))
        }
    };
    let report = plan.write(&out, args.force).map_err(failure)?;
    for note in &report.notes {
        eprintln!("note: {note}");
    }
    println!(
        "merged  {} shards of sweep {}: {} runs",
        report.shards, report.sweep, report.runs
    );
    println!(
        "wrote   {}, {}{}",
        report.path.join(ppc_sweep::RESULTS_FILE).display(),
        ppc_sweep::SWEEP_FILE,
        if report.save_runs {
            format!(", {}/NNNN/", ppc_sweep::RUNS_DIR)
        } else {
            String::new()
        }
    );
    Ok(())
}
