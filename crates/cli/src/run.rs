//! `ppc run`, `ppc check` and `ppc plot`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use ppc_sim::{Config, Probe, Recorder, Source};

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

/// Most rows of a trajectory drawn in a plot (longer runs are decimated for the plots only;
/// `trajectory.csv` keeps every recorded row).
const MAX_PLOT_ROWS: u64 = 20_000;
/// The estimate of the twelve plot files and the small files of a run \[bytes\].
const PLOTS_BYTES: u64 = 16 * 1024 * 1024;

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
    let policy = ppc_outdir::Policy { force };
    let needed = cfg.trajectory_bytes() as u64 + PLOTS_BYTES;
    check_output(&out, ppc_outdir::Kind::Run, policy, needed)?;
    let cancel = cancel_on_ctrl_c("run")?;

    let started = Instant::now();
    let staging = begin_output(&out, ppc_outdir::Kind::Run, policy)?;
    let n = cfg.dof();
    let plot_every = cfg.record_every().max(cfg.steps().div_ceil(MAX_PLOT_ROWS));
    let mut plot_rec = Recorder::new(
        n,
        if plots { plot_every } else { cfg.steps() + 1 },
        cfg.steps(),
    );
    let mut failpoints = Failpoints::new(cfg.steps());
    let mut extra: Vec<&mut dyn Probe> = vec![&mut plot_rec];
    if failpoints.armed {
        extra.push(&mut failpoints);
    }
    let run =
        ppc_sim::run_into(staging.path(), &cfg, &mut extra, Some(&cancel)).map_err(
            |e| match e {
                ppc_sim::RunIntoError::Cancelled => interrupted_untouched(&out),
                other => Failure::internal(other),
            },
        )?;
    let sim_time = started.elapsed();
    ppc_outdir::failpoint("run.before_plots");
    let mut files = 3;
    if plots {
        files += render_plots(&plot_rec, n, staging.path())?.len();
    }
    // --refine K: refine.json in the run's directory, published with the run (one whole run).
    let refined = match refine {
        Some(k) => {
            let exec = ppc_sweep::ExecOptions {
                jobs: 0,
                progress: Some(format!("refine: dt/2 ... dt/{}", 1u64 << k)),
                cancel: Some(cancel.clone()),
            };
            let report = ppc_tune::refine::refine(&src, &cfg, k, Some(&run.metrics), &exec)
                .map_err(|e| crate::margin::search_failure(e, &out))?;
            let json = serde_json::to_string_pretty(&report).map_err(Failure::internal)?;
            let path = staging.path().join(ppc_tune::refine::REFINE_FILE);
            ppc_outdir::write_atomic(&path, format!("{json}\n").as_bytes())
                .map_err(|e| Failure::internal(format!("writing {}: {e}", path.display())))?;
            files += 1;
            Some(report)
        }
        None => None,
    };
    publish(staging, &format!("scenario {}", cfg.scenario().name), true)?;
    print_summary(
        &src,
        &cfg,
        &run.metrics,
        sim_time,
        started.elapsed(),
        &out,
        files,
    );
    if let Some(r) = refined {
        print_refinement(&r);
    }
    Ok(())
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

pub(crate) fn render_plots(rec: &Recorder, n: usize, out: &Path) -> Result<Vec<PathBuf>, Failure> {
    let columns: Vec<Vec<f64>> = (0..rec.width())
        .map(|j| (0..rec.rows()).map(|r| rec.row(r)[j]).collect())
        .collect();
    let table = ppc_plot::Table::from_columns(rec.columns(), columns).map_err(Failure::internal)?;
    ppc_plot::render_run(&table, n, out).map_err(Failure::internal)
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

/// The summary's `status` line (with the violation: time, joint, stage, value; `stopped`
/// says what followed a funnel exit) and the run's message.
pub(crate) fn print_status(m: &ppc_sim::RunMetrics, stopped: &str) {
    let ended = match &m.violation {
        Some(v) if m.clamped => format!(
            "{}: funnel reached at t = {} s (joint {}, {} stage, value {:.6}); continued with clamped errors",
            m.status, v.t, v.joint, v.stage, v.value
        ),
        Some(v) => format!(
            "{}: the controller's normalised error reached +-1 at t = {} s (joint {}, {} stage, value {:.6}); {stopped}",
            m.status, v.t, v.joint, v.stage, v.value
        ),
        None => m.status.to_string(),
    };
    println!("status  {ended}");
    if let Some(msg) = &m.message {
        println!("        {msg}");
    }
}

/// The summary's table of the joints' metrics.
pub(crate) fn print_joints(m: &ppc_sim::RunMetrics) {
    println!("joint   rmse [rad]   max|e| [rad]  max|e|/lambda  observer rmse [N m]  max|F| [N m]");
    for (i, j) in m.joints.iter().enumerate() {
        let obs = j
            .observer_rmse
            .map(|x| format!("{x:.6}"))
            .unwrap_or_else(|| "-".into());
        let mark = if j.bound_exceeded_at.is_some() {
            " (true error left the funnel)"
        } else {
            ""
        };
        println!(
            "{:<7} {:<12.6} {:<13.6} {:<14.4} {:<20} {:.4}{mark}",
            i + 1,
            j.rmse,
            j.max_abs_error,
            j.max_error_over_bound,
            obs,
            j.max_abs_torque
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
    let every = rows.div_ceil(MAX_PLOT_ROWS).max(1) as usize;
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
