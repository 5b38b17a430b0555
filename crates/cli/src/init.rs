//! `ppc init ROBOT [--tip LINK] [--lock JOINT=VALUE]... [--out FILE] [--tune] [--force]`: a
//! complete, commented scenario for a robot, every per-joint value derived from its model
//! (`ppc-init`), run once; with `--tune`, its gains improved by `ppc tune` on a small case
//! set. The file is published under the file analogue of the output policy
//! (`ppc_outdir::publish_file`): a user's file is never overwritten without `--force`.
//!
//! Exit codes: 0 the file was written (also when its first run left the funnel: that is
//! reported), 2 invalid input or a robot no safe scenario can be made for (nothing written),
//! 1 internal error, 130 interrupted (nothing written).

use std::path::{Path, PathBuf};
use std::time::Instant;

use ppc_init::{FirstRun, Init, InitError, InitOptions, RobotArg};
use ppc_sweep::ExecOptions;
use ppc_tune::tune::{TuneRequest, Tuner};

use crate::Failure;

/// Arguments of `ppc init`.
#[derive(clap::Args)]
pub(crate) struct Args {
    /// A URDF file, or a built-in robot: two_link (the paper's arm, closed form),
    /// two_link_urdf, planar3, ur5, panda.
    robot: String,
    /// The link the chain ends at, for a branching tree (the scenario's robot.tip).
    #[arg(long, value_name = "LINK")]
    tip: Option<String>,
    /// Lock a joint at a value, rad or m (the scenario's robot.lock); repeat for more joints.
    #[arg(long, value_name = "JOINT=VALUE", allow_hyphen_values = true)]
    lock: Vec<String>,
    /// The scenario file to write [default: NAME.toml in the current directory, NAME the
    /// robot's name with "-delay1"].
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Improve the gains with `ppc tune` (Delay 1 and each delay raised to 12 ms) and write
    /// the tuned ones.
    #[arg(long)]
    tune: bool,
    /// Tuning evaluations at most (with --tune) [default: 40, at least 2 per gain + 2].
    #[arg(long, value_name = "N")]
    budget: Option<usize>,
    /// Worker threads of the tuning [default: one per core].
    #[arg(long, default_value_t = 0)]
    jobs: usize,
    /// Replace a file that is not an unedited output of ppc init (it is moved aside to
    /// FILE.replaced-N, never deleted).
    #[arg(long)]
    force: bool,
}

fn failure(e: InitError, out: &Path) -> Failure {
    match e {
        InitError::Robot(_) | InitError::Unsafe(_) => Failure::input(e),
        InitError::Interrupted => crate::run::interrupted_untouched(out),
        InitError::Internal(_) => Failure::internal(e),
    }
}

/// The command line, for the file's header.
fn command_line(args: &Args) -> String {
    let mut parts = vec!["ppc init".to_string(), args.robot.clone()];
    if let Some(t) = &args.tip {
        parts.push(format!("--tip {t}"));
    }
    parts.extend(args.lock.iter().map(|l| format!("--lock {l}")));
    if args.tune {
        parts.push("--tune".into());
    }
    parts.join(" ")
}

pub(crate) fn init(args: &Args) -> Result<(), Failure> {
    let started = Instant::now();
    if args.budget.is_some() && !args.tune {
        return Err(Failure::input(
            "--budget is an option of --tune; add --tune, or remove --budget",
        ));
    }
    let robot = RobotArg {
        robot: args.robot.clone(),
        tip: args.tip.clone(),
        lock: args.lock.clone(),
        g: None,
    };
    let dir_of = |p: &Path| match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let command = command_line(args);
    let dir = args
        .out
        .as_deref()
        .map_or_else(|| PathBuf::from("."), dir_of);
    // The output's name needs the robot's: load it first (cheap), check the target, then run.
    let name = robot
        .load()
        .map_err(|e| failure(e.into(), Path::new(".")))?
        .model
        .name()
        .to_string();
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from(format!("{}-delay1.toml", ppc_init::portable(&name))));
    let policy = ppc_outdir::Policy { force: args.force };
    let ours = |b: &[u8]| ppc_init::text::is_unedited(b);
    ppc_outdir::check_file(&out, policy, &ours).map_err(crate::run::outdir_failure)?;
    let cancel = crate::run::cancel_on_ctrl_c("init")?;
    let options = InitOptions {
        cancel: Some(cancel.clone()),
        ..InitOptions::default()
    };
    let mut init = Init::new(&robot, &dir, &command, &options).map_err(|e| failure(e, &out))?;
    let d = &init.derivation;
    for name in &d.no_velocity_limit {
        eprintln!(
            "note: joint `{name}` has no velocity limit in its URDF: its reference keeps the paper's speed"
        );
    }
    println!(
        "robot   {} ({} joints); velocity-loop modes {} .. {} rad/s",
        init.robot.model.name(),
        d.joints.len(),
        ppc_tune::margin::sig(d.modes.0),
        ppc_tune::margin::sig(d.modes.1)
    );
    for t in &init.trials {
        println!("tried   {}", t.sentence());
    }
    print_run("derived", &init.run);
    if args.tune {
        tune(args, &mut init, &dir, &out, cancel)?;
        print_run("tuned", &init.run);
    }
    let committed = ppc_outdir::publish_file(&out, init.text.as_bytes(), policy, &ours)
        .map_err(crate::run::outdir_failure)?;
    for note in &committed.notes {
        eprintln!("note: {note}");
    }
    if let Some(r) = &committed.replaced {
        eprintln!(
            "note: the previous {} was moved to {}",
            out.display(),
            r.display()
        );
    }
    println!(
        "wrote   {} in {:.1} s; run it with: ppc run {}",
        out.display(),
        started.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}

/// Tunes the gains on `ppc_init::tune_cases` and puts the best into `init`.
fn tune(
    args: &Args,
    init: &mut Init,
    dir: &Path,
    out: &Path,
    cancel: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> Result<(), Failure> {
    let n = init.derivation.joints.len();
    let request = TuneRequest {
        source: ppc_init::source(&init.text, dir),
        cases: None,
        budget: args.budget.unwrap_or((2 * n + 2).max(40)),
        seed: 0,
        horizon: None,
        weight: None,
        rates: false,
    };
    let tuner = Tuner::with_cases(
        &request,
        ppc_init::tune_cases(),
        Some("ppc init's cases".into()),
    )
    .map_err(crate::margin::tune_failure)?;
    let exec = ExecOptions {
        jobs: args.jobs,
        progress: None,
        cancel: Some(cancel),
    };
    let report = tuner
        .run(&exec, true)
        .map_err(|e| crate::margin::search_failure(e, out))?;
    println!("tune    {}", report.verdict);
    let g = &report.best.gains;
    let note = format!(
        "Tuned by ppc tune (ppc init --tune: {} evaluations, seed 0, cases: Delay 1, state delay 12 ms, input delay 12 ms): worst-case cost {} -> {}",
        report.evaluations_used,
        ppc_tune::margin::sig(report.start.cost),
        ppc_tune::margin::sig(report.best.cost)
    );
    init.with_gains(&g.k_position, &g.k_velocity, &note)
        .map_err(|e| failure(e, out))
}

fn print_run(label: &str, run: &FirstRun) {
    let m = &run.metrics;
    crate::run::print_status(m, "run stopped there");
    let rmse: Vec<String> = m.joints.iter().map(|j| format!("{:.4}", j.rmse)).collect();
    println!(
        "{label:<7} {} funnel; RMSE [{}]; max |e|/lambda {:.3}",
        if run.inside { "inside its" } else { "LEFT its" },
        rmse.join(", "),
        run.max_ratio()
    );
}
