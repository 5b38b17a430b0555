//! One run of a scenario into its output directory, as `ppc run` writes it: `trajectory.csv`
//! (streamed), `metrics.json`, the resolved `scenario.toml` and the plots, built in a staging
//! directory beside the target and published whole (`ppc_outdir`: a run directory is one
//! whole run or untouched). `ppc run`, Python's `ppc.run` and a user's own crate call this,
//! so a user's law gets exactly the outputs of a built-in one.
//!
//! ```text
//! prepare(cfg, options)     the target may be used (a new, empty or earlier-ppc directory;
//!                           --force moves a foreign one aside), the run fits on its disk,
//!                           the staging directory begun
//! .simulate(extra, cancel)  the run, streamed into the staging directory, every tick shown
//!                           to the extra probes too; then the plots
//! .publish()                one atomic rename over the target
//! ```
//!
//! ```no_run
//! use ppc_sim::{Config, Source};
//!
//! let cfg = Config::load(&Source::builtin()).unwrap();
//! let done = ppc_run::run(&cfg, &ppc_run::RunOptions::new("runs/paper-delay1")).unwrap();
//! println!("{} in {}", done.metrics.status, done.out.display());
//! ```

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

use ppc_outdir::{Kind, OutDirError, Policy, Staging};
use ppc_sim::{Config, Probe, Recorder, RunMetrics};

/// Most rows of a trajectory drawn in a plot (longer runs are decimated for the plots only;
/// `trajectory.csv` keeps every recorded row).
pub const MAX_PLOT_ROWS: u64 = 20_000;

/// The estimate of the plot files and the small files of a run \[bytes\].
pub const PLOTS_BYTES: u64 = 16 * 1024 * 1024;

/// How to run.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// The output directory.
    pub out: PathBuf,
    /// Replace a directory that is not an output of ours (moved aside, never deleted).
    pub force: bool,
    /// Draw the plots (PNG and SVG).
    pub plots: bool,
}

impl RunOptions {
    /// Into `out`, with plots, without `force`.
    pub fn new(out: impl Into<PathBuf>) -> RunOptions {
        RunOptions {
            out: out.into(),
            force: false,
            plots: true,
        }
    }
}

/// Why a run did not publish (the target is then as it was).
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The output directory cannot be used (a foreign directory, no space, ...): the user's
    /// input.
    #[error(transparent)]
    Output(OutDirError),
    /// The cancel flag was set: nothing was published.
    #[error("interrupted: nothing was written ({} is as it was)", .0.display())]
    Interrupted(PathBuf),
    /// The simulator or a file failed (a bug or the machine: a full disk while writing).
    #[error("{0}")]
    Internal(String),
}

impl RunError {
    /// Whether the user can fix it (exit code 2 in the CLI), as opposed to a failure of the
    /// machine or a bug (exit code 1).
    pub fn is_input(&self) -> bool {
        match self {
            RunError::Output(OutDirError::Io { .. }) => false,
            RunError::Output(_) => true,
            RunError::Interrupted(_) | RunError::Internal(_) => false,
        }
    }
}

/// A run whose target is checked and whose staging directory is begun.
#[derive(Debug)]
pub struct Prepared<'c> {
    cfg: &'c Config,
    options: RunOptions,
    staging: Staging,
    started: Instant,
}

/// A run simulated into its staging directory, not yet published.
#[derive(Debug)]
pub struct Staged<'c> {
    prepared: Prepared<'c>,
    metrics: RunMetrics,
    files: usize,
    simulated: Duration,
}

/// A published run.
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// `metrics.json`.
    pub metrics: RunMetrics,
    /// The published directory (resolved: absolute).
    pub out: PathBuf,
    /// The files written.
    pub files: usize,
    /// The simulation's wall time.
    pub simulated: Duration,
    /// The whole run's wall time (with outputs).
    pub total: Duration,
    /// What the output policy did (a stale staging directory cleaned, a foreign directory
    /// moved aside with `force`), one sentence each.
    pub notes: Vec<String>,
}

/// Checks the target and the disk space, before anything runs.
pub fn check(cfg: &Config, options: &RunOptions) -> Result<(), RunError> {
    let policy = Policy {
        force: options.force,
    };
    ppc_outdir::check_target(&options.out, Kind::Run, policy).map_err(RunError::Output)?;
    let needed = cfg.trajectory_bytes() as u64
        + if options.plots {
            PLOTS_BYTES
        } else {
            64 * 1024
        };
    ppc_outdir::check_space(&options.out, needed).map_err(RunError::Output)?;
    Ok(())
}

/// [`check`], then begins the staging directory.
pub fn prepare<'c>(cfg: &'c Config, options: &RunOptions) -> Result<Prepared<'c>, RunError> {
    check(cfg, options)?;
    let started = Instant::now();
    let staging = Staging::begin(
        &options.out,
        Kind::Run,
        Policy {
            force: options.force,
        },
    )
    .map_err(RunError::Output)?;
    Ok(Prepared {
        cfg,
        options: options.clone(),
        staging,
        started,
    })
}

impl<'c> Prepared<'c> {
    /// The staging directory (files written there are published with the run).
    pub fn staging_path(&self) -> &Path {
        self.staging.path()
    }

    /// The output policy's notes so far (stale staging directories cleaned).
    pub fn notes(&self) -> &[String] {
        self.staging.notes()
    }

    /// Simulates into the staging directory (`ppc_sim::run_into`: the trajectory streamed,
    /// then `metrics.json` and `scenario.toml`), every tick also shown to `extra`, then draws
    /// the plots. A set `cancel` stops it: [`RunError::Interrupted`], nothing published.
    pub fn simulate(
        self,
        extra: &mut [&mut dyn Probe],
        cancel: Option<&AtomicBool>,
    ) -> Result<Staged<'c>, RunError> {
        let cfg = self.cfg;
        let n = cfg.dof();
        let plots = self.options.plots;
        let plot_every = cfg.record_every().max(cfg.steps().div_ceil(MAX_PLOT_ROWS));
        // Without plots the plot recorder keeps one row (it is still a probe of the run).
        let mut plot_rec = Recorder::new(
            n,
            if plots { plot_every } else { cfg.steps() + 1 },
            cfg.steps(),
        );
        let run = {
            let mut probes: Vec<&mut dyn Probe> = Vec::with_capacity(1 + extra.len());
            probes.push(&mut plot_rec);
            for p in extra.iter_mut() {
                probes.push(&mut **p);
            }
            ppc_sim::run_into(self.staging.path(), cfg, &mut probes, cancel).map_err(
                |e| match e {
                    ppc_sim::RunIntoError::Cancelled => {
                        RunError::Interrupted(self.options.out.clone())
                    }
                    other => RunError::Internal(other.to_string()),
                },
            )?
        };
        let simulated = self.started.elapsed();
        ppc_outdir::failpoint("run.before_plots");
        let mut files = 3;
        if plots {
            files += render_plots(&plot_rec, n, self.staging.path())?.len();
        }
        Ok(Staged {
            prepared: self,
            metrics: run.metrics,
            files,
            simulated,
        })
    }
}

impl Staged<'_> {
    /// The run's metrics.
    pub fn metrics(&self) -> &RunMetrics {
        &self.metrics
    }

    /// The staging directory (a file written there, e.g. a refinement report, is published
    /// with the run; count it with [`Staged::add_file`]).
    pub fn staging_path(&self) -> &Path {
        self.prepared.staging.path()
    }

    /// Counts one more file written into the staging directory.
    pub fn add_file(&mut self) {
        self.files += 1;
    }

    /// Publishes the run whole (one atomic rename over the target).
    pub fn publish(self) -> Result<RunOutput, RunError> {
        let Staged {
            prepared,
            metrics,
            files,
            simulated,
        } = self;
        let mut notes = prepared.staging.notes().to_vec();
        let summary = format!("scenario {}", prepared.cfg.scenario().name);
        let committed = prepared
            .staging
            .commit(&summary, true)
            .map_err(RunError::Output)?;
        notes.extend(committed.notes.iter().cloned());
        if let Some(r) = &committed.replaced {
            notes.push(format!(
                "the directory's previous content (not a ppc output) was moved to {}",
                r.display()
            ));
        }
        Ok(RunOutput {
            metrics,
            out: committed.path,
            files,
            simulated,
            total: prepared.started.elapsed(),
            notes,
        })
    }
}

/// A whole run into `options.out`: [`prepare`], [`Prepared::simulate`], [`Staged::publish`].
pub fn run(cfg: &Config, options: &RunOptions) -> Result<RunOutput, RunError> {
    prepare(cfg, options)?.simulate(&mut [], None)?.publish()
}

/// Draws a run's plots from its recorder into `dir`; returns the files.
pub fn render_plots(rec: &Recorder, n: usize, dir: &Path) -> Result<Vec<PathBuf>, RunError> {
    let columns: Vec<Vec<f64>> = (0..rec.width())
        .map(|j| (0..rec.rows()).map(|r| rec.row(r)[j]).collect())
        .collect();
    let table = ppc_plot::Table::from_columns(rec.columns(), columns)
        .map_err(|e| RunError::Internal(e.to_string()))?;
    ppc_plot::render_run(&table, n, dir).map_err(|e| RunError::Internal(e.to_string()))
}
