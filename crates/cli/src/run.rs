//! `ppc run`, `ppc check` and `ppc plot`.

use std::path::{Path, PathBuf};

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use ppc_sim::{Config, Probe, Source};

use crate::Failure;

pub(crate) fn source(path: Option<&Path>, set: &[String]) -> Result<Source, Failure> {
    let src = match path {
        Some(p) => Source::from_file(p)?,
        None => Source::builtin(),
    };
    Ok(src.with_overrides(set))
}

/// `runs/<name>`: the scenario's name is a portable file name (checked at validation).
pub(crate) fn default_out(name: &str) -> PathBuf {
    Path::new("runs").join(name)
}

/// An output-directory error as a failure: the file system's own errors are internal, every
/// other (a foreign directory, no space, ...) is the user's input.
pub(crate) fn outdir_failure(e: ppc_outdir::OutDirError) -> Failure {
    match e {
        ppc_outdir::OutDirError::Io { .. } => Failure::internal(e),
        _ => Failure::input(e),
    }
}

/// Before any work, the one check of every command's `--out` (the policy of `crates/outdir`):
/// the target may be used (and something can be created there), and an output of about
/// `needed` bytes fits on its file system. Exit 2 otherwise, nothing written.
pub(crate) fn check_output(
    out: &Path,
    kind: ppc_outdir::Kind,
    policy: ppc_outdir::Policy,
    needed: u64,
) -> Result<(), Failure> {
    ppc_outdir::check_target(out, kind, policy).map_err(outdir_failure)?;
    ppc_outdir::check_space(out, needed).map_err(outdir_failure)
}

/// Ctrl-C before anything was published: exit code 130, `out` as it was.
pub(crate) fn interrupted_untouched(out: &Path) -> Failure {
    Failure {
        code: INTERRUPTED,
        message: format!(
            "interrupted: nothing was written ({} is as it was)",
            out.display()
        ),
    }
}

/// Starts an output at `out` (the one policy of `crates/outdir`): the staging directory
/// beside it, with a note for each stale staging directory of ours that was cleaned.
pub(crate) fn begin_output(
    out: &Path,
    kind: ppc_outdir::Kind,
    policy: ppc_outdir::Policy,
) -> Result<ppc_outdir::Staging, Failure> {
    let staging = ppc_outdir::Staging::begin(out, kind, policy).map_err(outdir_failure)?;
    for note in staging.notes() {
        eprintln!("note: {note}");
    }
    Ok(staging)
}

/// Publishes a staged output whole (marker `summary`, `complete` or marked partial), with a
/// note for what the publication did (a user's directory moved aside with `--force`).
pub(crate) fn publish(
    staging: ppc_outdir::Staging,
    summary: &str,
    complete: bool,
) -> Result<(), Failure> {
    let committed = staging.commit(summary, complete).map_err(outdir_failure)?;
    for note in &committed.notes {
        eprintln!("note: {note}");
    }
    if let Some(r) = &committed.replaced {
        eprintln!(
            "note: the directory's previous content (not a ppc output) was moved to {}",
            r.display()
        );
    }
    Ok(())
}

/// Installs the Ctrl-C handler of a long command: the first Ctrl-C sets the returned flag
/// (the command stops and publishes nothing, or a marked-partial output), a second exits.
pub(crate) fn cancel_on_ctrl_c(what: &'static str) -> Result<Arc<AtomicBool>, Failure> {
    let cancel = Arc::new(AtomicBool::new(false));
    let flag = cancel.clone();
    ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            std::process::exit(i32::from(INTERRUPTED));
        }
        eprintln!("\ninterrupt: stopping the {what} (Ctrl-C again to abort)");
    })
    .map_err(|e| Failure::internal(format!("cannot install the Ctrl-C handler: {e}")))?;
    Ok(cancel)
}

/// Exit code of an interrupted command (128 + SIGINT).
pub(crate) const INTERRUPTED: u8 = 130;

pub(crate) fn run(
    path: Option<&Path>,
    out: Option<PathBuf>,
    set: &[String],
    plots: bool,
    force: bool,
    refine: Option<u32>,
) -> Result<(), Failure> {
    let src = source(path, set)?;
    let cfg = Config::load(&src)?;
    // --refine K: every refined scenario validates before anything runs.
    if let Some(k) = refine {
        ppc_tune::refine_sources(&src, &cfg, k).map_err(crate::margin::tune_failure)?;
    }
    let out = out.unwrap_or_else(|| default_out(&cfg.scenario().name));
    // Before anything runs: the output directory may be used, and the run fits on its disk.
    let options = ppc_run::RunOptions {
        out: out.clone(),
        force,
        plots,
    };
    ppc_run::check(&cfg, &options).map_err(run_failure)?;
    let cancel = cancel_on_ctrl_c("run")?;

    let prepared = ppc_run::prepare(&cfg, &options).map_err(run_failure)?;
    for note in prepared.notes() {
        eprintln!("note: {note}");
    }
    let mut failpoints = Failpoints::new(cfg.steps());
    let mut extra: Vec<&mut dyn Probe> = Vec::new();
    if failpoints.armed {
        extra.push(&mut failpoints);
    }
    let mut staged = prepared
        .simulate(&mut extra, Some(&cancel))
        .map_err(run_failure)?;
    // --refine K: refine.json in the run's directory, published with the run (one whole run).
    let refined = match refine {
        Some(k) => {
            let exec = ppc_sweep::ExecOptions {
                jobs: 0,
                progress: Some(format!("refine: dt/2 ... dt/{}", 1u64 << k)),
                cancel: Some(cancel.clone()),
            };
            let report = ppc_tune::refine::refine(&src, &cfg, k, Some(staged.metrics()), &exec)
                .map_err(|e| crate::margin::search_failure(e, &out))?;
            let json = serde_json::to_string_pretty(&report).map_err(Failure::internal)?;
            let path = staged.staging_path().join(ppc_tune::refine::REFINE_FILE);
            ppc_outdir::write_atomic(&path, format!("{json}\n").as_bytes())
                .map_err(|e| Failure::internal(format!("writing {}: {e}", path.display())))?;
            staged.add_file();
            Some(report)
        }
        None => None,
    };
    let done = staged.publish().map_err(run_failure)?;
    for note in &done.notes {
        eprintln!("note: {note}");
    }
    print_summary(
        &src,
        &cfg,
        &done.metrics,
        done.simulated,
        done.total,
        &out,
        done.files,
    );
    if let Some(r) = refined {
        print_refinement(&r);
    }
    Ok(())
}

/// A run's failure as the CLI's: the user's input (exit 2), an interruption (130, nothing
/// written), or internal (1).
pub(crate) fn run_failure(e: ppc_run::RunError) -> Failure {
    match e {
        ppc_run::RunError::Output(o) => outdir_failure(o),
        ppc_run::RunError::Interrupted(out) => interrupted_untouched(&out),
        other => Failure::internal(other),
    }
}

/// The refinement's levels and verdict.
fn print_refinement(r: &ppc_tune::RefineReport) {
    println!("refine  dt          outcome");
    for l in &r.levels {
        println!("        {:<11e} {}", l.grid.dt, l.outcome_text());
    }
    println!("verdict {}", r.verdict);
    println!("        (in {})", ppc_tune::refine::REFINE_FILE);
}

/// Test hooks: with `PPC_FAILPOINT=run.mid_trajectory` the process aborts halfway through
/// the run (the trajectory half written into the staging directory), like a kill.
struct Failpoints {
    armed: bool,
    at: u64,
}

impl Failpoints {
    fn new(steps: u64) -> Failpoints {
        Failpoints {
            armed: std::env::var(ppc_outdir::FAILPOINT_ENV).is_ok(),
            at: steps / 2,
        }
    }
}

impl Probe for Failpoints {
    fn observe(&mut self, v: &ppc_sim::TickView<'_>) {
        if v.k == self.at {
            ppc_outdir::failpoint("run.mid_trajectory");
        }
    }
}

fn print_summary(
    src: &Source,
    cfg: &Config,
    m: &ppc_sim::RunMetrics,
    sim: std::time::Duration,
    total: std::time::Duration,
    out: &Path,
    files: usize,
) {
    println!("scenario {} ({})", cfg.scenario().name, src.name);
    print_status(m, "run stopped there");
    println!(
        "time    t = {} of {} s, {} steps of {} s; simulated in {:.3} s, {:.3} s with outputs",
        m.t_stop,
        m.t_end,
        m.steps,
        cfg.dt(),
        sim.as_secs_f64(),
        total.as_secs_f64()
    );
    print_joints(m);
    println!("wrote   {files} files to {}", out.display());
}

/// The summary's `status` line (the run's `summary`: how it ended, which ticks the metrics
/// cover), the controller's violation (time, joint, stage, value; `stopped` says what followed
/// a funnel exit without the clamp) and the run's message.
pub(crate) fn print_status(m: &ppc_sim::RunMetrics, stopped: &str) {
    println!("status  {}", m.summary);
    if let Some(v) = &m.violation {
        println!(
            "        the controller's normalised error reached +-1 at t = {} s (joint {}, {} stage, value {}); {}",
            v.t,
            v.joint,
            v.stage,
            number(v.value, 6),
            if m.clamped {
                "continued with clamped errors"
            } else {
                stopped
            }
        );
    }
    if let Some(msg) = &m.message {
        println!("        {msg}");
    }
}

/// A metric as printed: fixed point with `digits` decimals, or in exponent form from 1e6 on,
/// so that a diverged run's value is a short number, never a line of digits.
pub(crate) fn number(x: f64, digits: usize) -> String {
    if x.is_finite() && x.abs() >= 1e6 {
        format!("{x:.3e}")
    } else {
        format!("{x:.digits$}")
    }
}

/// The summary's tables of the joints' metrics: with a violation before the run's last tick,
/// first the metrics up to it, then the whole run's, each under its label.
pub(crate) fn print_joints(m: &ppc_sim::RunMetrics) {
    match m.before_the_end() {
        Some(u) => {
            println!("up to the violation at t = {} s ({}):", u.t, u.what());
            print_joint_table(&u.joints);
            let whole = if m.status == ppc_sim::RunStatus::Diverged {
                format!(
                    "the whole run, t = 0 to {} s, the divergence included (not a measure of tracking):",
                    m.t_stop
                )
            } else {
                format!("the whole run, t = 0 to {} s:", m.t_stop)
            };
            println!("{whole}");
            print_joint_table(&m.joints);
        }
        None => print_joint_table(&m.joints),
    }
}

fn print_joint_table(joints: &[ppc_sim::JointMetrics]) {
    println!(
        "joint   rmse [rad]   max|e| [rad]  max|e|/lambda  observer rmse [N m]  max|F| [N m]  max|u| [N m]"
    );
    for (i, j) in joints.iter().enumerate() {
        let obs = j
            .observer_rmse
            .map(|x| number(x, 6))
            .unwrap_or_else(|| "-".into());
        let mark = if j.bound_exceeded_at.is_some() {
            " (true error left the funnel)"
        } else {
            ""
        };
        println!(
            "{:<7} {:<12} {:<13} {:<14} {:<20} {:<13} {}{mark}",
            i + 1,
            number(j.rmse, 6),
            number(j.max_abs_error, 6),
            number(j.max_error_over_bound, 4),
            obs,
            number(j.max_abs_torque, 4),
            number(j.max_abs_command, 4),
        );
    }
}

pub(crate) fn check(path: &Path, set: &[String]) -> Result<(), Failure> {
    let src = source(Some(path), set)?;
    let cfg = Config::load(&src)?;
    let text = toml::to_string(&cfg.scenario()).map_err(Failure::internal)?;
    println!("# {}: valid. Resolved scenario:", src.name);
    print!("{text}");
    println!(
        "# {} joints, {} steps of {} s (t_end = {} s), controller every {} step(s); histories: {} state, {} command samples",
        cfg.dof(),
        cfg.steps(),
        cfg.dt(),
        cfg.t_end(),
        cfg.control_every(),
        cfg.state_history(),
        cfg.command_history()
    );
    Ok(())
}

pub(crate) fn plot(dir: &Path) -> Result<(), Failure> {
    let csv = dir.join("trajectory.csv");
    if !csv.is_file() {
        return Err(Failure::input(format!(
            "{}: no trajectory.csv here; give a directory written by `ppc run`",
            dir.display()
        )));
    }
    // A directory of ours must be a complete run (a user's own directory with a
    // trajectory.csv is drawn too).
    if dir.join(ppc_outdir::MARKER_FILE).exists() {
        ppc_outdir::require_output(dir, ppc_outdir::Kind::Run).map_err(outdir_failure)?;
    }
    // Long trajectories are decimated for the plots, as `ppc run` does.
    let rows = count_lines(&csv)
        .map_err(|e| Failure::input(format!("{}: {e}", csv.display())))?
        .saturating_sub(1);
    let every = rows.div_ceil(ppc_run::MAX_PLOT_ROWS).max(1) as usize;
    let table = ppc_plot::Table::read_csv_every(&csv, every).map_err(Failure::input)?;
    let n = (1..)
        .take_while(|i| table.column(&format!("q_{i}")).is_some())
        .count();
    if n == 0 {
        return Err(Failure::input(format!(
            "{}: no q_1 column; not a ppc trajectory",
            csv.display()
        )));
    }
    if table.n_rows() == 0 {
        return Err(Failure::input(format!(
            "{}: has a header but no rows; nothing to plot (rerun the scenario with `ppc run`)",
            csv.display()
        )));
    }
    // Check every column before any plot file is written.
    ppc_plot::run_figures(&table, n).map_err(|e| {
        Failure::input(format!(
            "{e}; `ppc plot` needs a trajectory.csv written by `ppc run` (columns: {})",
            ppc_sim::column_names(n).join(", ")
        ))
    })?;
    if !dir.join(ppc_outdir::MARKER_FILE).exists() {
        // A user's own directory: the plots are written beside the trajectory.
        let written = ppc_plot::render_run(&table, n, dir).map_err(Failure::internal)?;
        println!("redrew {} plot files in {}", written.len(), dir.display());
        return Ok(());
    }
    // A run of ours is republished whole: its other files linked into a staging directory,
    // the plots drawn there, then one exchange (a kill leaves the old run, entire).
    let marker = ppc_outdir::read_marker(dir).map_err(outdir_failure)?;
    let policy = ppc_outdir::Policy { force: false };
    let staging = begin_output(dir, ppc_outdir::Kind::Run, policy)?;
    let plots: Vec<String> = ppc_plot::RUN_STEMS
        .iter()
        .flat_map(|s| [format!("{s}.png"), format!("{s}.svg")])
        .collect();
    let entries = std::fs::read_dir(dir)
        .map_err(|e| Failure::internal(format!("listing {}: {e}", dir.display())))?;
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name == ppc_outdir::MARKER_FILE || plots.contains(&name) || !entry.path().is_file() {
            continue;
        }
        let to = staging.path().join(&name);
        std::fs::hard_link(entry.path(), &to)
            .or_else(|_| std::fs::copy(entry.path(), &to).map(|_| ()))
            .map_err(|e| Failure::internal(format!("copying {}: {e}", entry.path().display())))?;
    }
    let written = ppc_plot::render_run(&table, n, staging.path()).map_err(Failure::internal)?;
    publish(staging, &marker.summary, marker.complete)?;
    println!("redrew {} plot files in {}", written.len(), dir.display());
    Ok(())
}

/// Lines of a text file, counted in bounded memory.
fn count_lines(path: &Path) -> std::io::Result<u64> {
    use std::io::Read as _;
    let mut f = std::fs::File::open(path)?;
    let mut buf = vec![0u8; 1 << 16];
    let mut lines = 0u64;
    loop {
        let n = f.read(&mut buf)?;
        if n == 0 {
            return Ok(lines);
        }
        lines += buf[..n].iter().filter(|b| **b == b'\n').count() as u64;
    }
}
