//! `ppc margin`: the largest value of a key (or of several keys set to the same value) for
//! which a scenario holds its funnel, by a deterministic parallel bisection (`ppc-tune`).
//!
//! Exit codes: 0 the search ran (whatever the margin), 2 invalid input (nothing is run or
//! written), 1 internal error, 130 interrupted (nothing is written).

use std::path::PathBuf;
use std::time::Instant;

use ppc_sweep::ExecOptions;
use ppc_tune::margin::{MARGIN_FILE, MARGIN_PLOT, sig};
use ppc_tune::{MarginRequest, MarginSearch, TuneError};

use crate::Failure;

/// Arguments of `ppc margin`.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// Scenario file (TOML).
    scenario: PathBuf,
    /// The key(s) to search, comma-separated, all set to the same value: a scalar key
    /// (delay.state.offset, sim.control_period, observer.alpha1), an entry of a per-joint
    /// list `KEY[i]` (joints from 1: `controller.k_position[2]`), each optionally scaled
    /// `KEY*FACTOR`. E.g. delay.input.offset,delay.input.bound (the input delay with its
    /// bound tied).
    #[arg(long, value_name = "KEY[,KEY...]")]
    over: String,
    /// Lower end [default: the first key's value in the scenario, or 0 when unset].
    #[arg(long, allow_hyphen_values = true)]
    lo: Option<f64>,
    /// Upper end [default: found by doubling the distance from lo until a run fails].
    #[arg(long, allow_hyphen_values = true)]
    hi: Option<f64>,
    /// Stop when the bracket is this narrow: a number (absolute, in the key's unit) or a
    /// percentage of the margin [default: 1%, at least 1e-6; one grid step for
    /// sim.control_period and whole-number keys].
    #[arg(long)]
    tol: Option<String>,
    /// Output directory [default: runs/margin-NAME-KEY].
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    common: SearchArgs,
}

/// The options `ppc margin` and `ppc tune` share.
#[derive(clap::Args)]
pub(crate) struct SearchArgs {
    /// Override a key of the scenario, as for `run`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub(crate) set: Vec<String>,
    /// Worker threads (0 = one per core); the answer does not depend on it.
    #[arg(long, default_value_t = 0)]
    pub(crate) jobs: usize,
    /// Replace an output directory that holds other files (moved aside, never deleted).
    #[arg(long)]
    pub(crate) force: bool,
}

/// A failure of the tuning crate with its exit code.
pub(crate) fn tune_failure(e: TuneError) -> Failure {
    Failure {
        code: e.exit_code(),
        message: e.to_string(),
    }
}

/// A search's failure; Ctrl-C (exit code 130) says that `out` is untouched.
pub(crate) fn search_failure(e: TuneError, out: &std::path::Path) -> Failure {
    match e {
        TuneError::Interrupted => crate::run::interrupted_untouched(out),
        other => tune_failure(other),
    }
}

/// `text` as a portable file-name fragment.
pub(crate) fn portable(text: &str) -> String {
    text.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '.' || c == '_' || c == '-' {
                c
            } else {
                '_'
            }
        })
        .take(60)
        .collect()
}

pub(crate) fn margin(args: &Args) -> Result<(), Failure> {
    let started = Instant::now();
    let source = crate::run::source(Some(&args.scenario), &args.common.set)?;
    let request = MarginRequest {
        source,
        over: args.over.clone(),
        lo: args.lo,
        hi: args.hi,
        tol: args.tol.clone(),
        law: None,
    };
    let search = MarginSearch::new(&request).map_err(tune_failure)?;
    let first_key = search.keys().specs()[0].key.clone();
    let out = args.out.clone().unwrap_or_else(|| {
        crate::run::default_out(&format!(
            "margin-{}-{}",
            search.base().name(),
            portable(&first_key)
        ))
    });
    let policy = ppc_outdir::Policy {
        force: args.common.force,
    };
    crate::run::check_output(&out, ppc_outdir::Kind::Margin, policy, 4 * 1024 * 1024)?;
    let cancel = crate::run::cancel_on_ctrl_c("margin search")?;
    let exec = ExecOptions {
        jobs: args.common.jobs,
        progress: Some("margin: a round of runs".to_string()),
        cancel: Some(cancel),
    };
    let report = search.run(&exec).map_err(|e| search_failure(e, &out))?;
    let staging = crate::run::begin_output(&out, ppc_outdir::Kind::Margin, policy)?;
    report.write(staging.path()).map_err(tune_failure)?;
    crate::run::publish(staging, &report.summary, true)?;
    println!("scenario {} ({})", report.scenario, report.source);
    println!("margin  {}", report.summary);
    println!(
        "search  lo = {} ({}), hi = {} ({}); tol {} ({}); {} runs in {} rounds; {}",
        sig(report.lo),
        report.lo_source,
        sig(report.hi),
        report.hi_source,
        sig(report.tol),
        report.tol_spec,
        report.runs,
        report.points.last().map_or(0, |p| p.round + 1),
        if report.monotone {
            "monotone on the evaluated points".to_string()
        } else {
            format!(
                "NOT monotone: {} passing point(s) above a failure",
                report.non_monotone.len()
            )
        }
    );
    for n in &report.notes {
        println!("note    {n}");
    }
    let invalid = report
        .points
        .iter()
        .filter(|p| p.detail.status == "invalid" || p.detail.status == "error")
        .count();
    if invalid > 0 {
        println!(
            "        {invalid} evaluated point(s) did not validate (status and reason in {MARGIN_FILE})"
        );
    }
    println!(
        "time    {:.2} s; wrote {MARGIN_FILE}, {MARGIN_PLOT}.png, {MARGIN_PLOT}.svg to {}",
        started.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}
