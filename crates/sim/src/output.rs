//! Running a scenario end to end and writing its files into a directory, normally a
//! [`ppc_outdir::Staging`] directory that is published whole (a run directory is one whole
//! run or untouched).

use std::path::{Path, PathBuf};

use ppc_outdir::write_atomic;

use crate::config::Config;
use crate::metrics::{MetricsProbe, RunMetrics};
use crate::recorder::Recorder;
use crate::simulator::{BuildError, Outcome, Simulator};

/// Everything a run produced, in memory.
#[derive(Debug, Clone)]
pub struct RunResult {
    /// How it ended.
    pub outcome: Outcome,
    /// `metrics.json`.
    pub metrics: RunMetrics,
    /// The decimated trajectory.
    pub recorder: Recorder,
}

/// Simulates a validated scenario with the default probes (recorder and metrics, in that
/// order), through [`Simulator::run`].
pub fn simulate(cfg: &Config) -> Result<RunResult, BuildError> {
    let mut sim = Simulator::new(cfg)?;
    let mut recorder = Recorder::new(cfg.dof(), cfg.record_every(), cfg.steps());
    let mut metrics = MetricsProbe::new(cfg.dof());
    // Without a cancel flag the run cannot be cancelled.
    let outcome = sim
        .run(&mut [&mut recorder, &mut metrics], None)
        .map_err(|e| BuildError(e.to_string()))?;
    let mut metrics = RunMetrics::new(&cfg.scenario().name, cfg.t_end(), &outcome, &metrics);
    metrics.engine = cfg.engine().cloned();
    Ok(RunResult {
        outcome,
        metrics,
        recorder,
    })
}

/// What [`run_into`] returns about a finished run (its trajectory is on disk).
#[derive(Debug, Clone)]
pub struct StreamedRun {
    /// How it ended.
    pub outcome: Outcome,
    /// `metrics.json`.
    pub metrics: RunMetrics,
    /// Rows written to `trajectory.csv`.
    pub rows: u64,
}

/// Why [`run_into`] did not finish.
#[derive(Debug, thiserror::Error)]
pub enum RunIntoError {
    /// The simulator could not be built (a bug: the config was validated).
    #[error(transparent)]
    Build(#[from] BuildError),
    /// Writing a file failed (e.g. a full disk).
    #[error("writing {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The cancel flag was set; the files are incomplete.
    #[error("interrupted")]
    Cancelled,
}

/// Runs `cfg` and writes its files into the existing directory `dir` (typically a staging
/// directory that is published whole afterwards): `trajectory.csv` streamed while the run
/// goes (memory stays bounded whatever the horizon), then `metrics.json` and `scenario.toml`.
/// Every tick is also shown to `extra` probes (e.g. a decimated recorder for the plots), after
/// the trajectory and the metrics. A set `cancel` flag stops the run at its next check.
pub fn run_into(
    dir: &Path,
    cfg: &Config,
    extra: &mut [&mut dyn crate::simulator::Probe],
    cancel: Option<&std::sync::atomic::AtomicBool>,
) -> Result<StreamedRun, RunIntoError> {
    let io = |path: &Path| {
        let path = path.to_path_buf();
        move |source| RunIntoError::Io { path, source }
    };
    let mut sim = Simulator::new(cfg)?;
    let csv_path = dir.join("trajectory.csv");
    let file = std::fs::File::create(&csv_path).map_err(io(&csv_path))?;
    let mut csv = crate::recorder::CsvRecorder::new(
        cfg.dof(),
        cfg.record_every(),
        std::io::BufWriter::with_capacity(1 << 16, file),
    );
    let mut probe = MetricsProbe::new(cfg.dof());
    let outcome = {
        let mut probes: Vec<&mut dyn crate::simulator::Probe> = Vec::with_capacity(2 + extra.len());
        probes.push(&mut csv);
        probes.push(&mut probe);
        for p in extra.iter_mut() {
            probes.push(&mut **p);
        }
        sim.run(&mut probes, cancel)
            .map_err(|_| RunIntoError::Cancelled)?
    };
    let rows = csv.rows();
    let file = csv
        .finish()
        .and_then(|w| w.into_inner().map_err(|e| e.into_error()))
        .map_err(io(&csv_path))?;
    file.sync_all().map_err(io(&csv_path))?;
    let mut metrics = RunMetrics::new(&cfg.scenario().name, cfg.t_end(), &outcome, &probe);
    metrics.engine = cfg.engine().cloned();
    write_metadata(dir, cfg, &metrics)?;
    Ok(StreamedRun {
        outcome,
        metrics,
        rows,
    })
}

/// Writes `metrics.json` and `scenario.toml` (the resolved scenario) into `dir`.
fn write_metadata(dir: &Path, cfg: &Config, metrics: &RunMetrics) -> Result<(), RunIntoError> {
    let scenario = toml::to_string(&cfg.scenario()).map_err(|e| RunIntoError::Io {
        path: dir.join("scenario.toml"),
        source: std::io::Error::other(e),
    })?;
    let metrics = serde_json::to_string_pretty(metrics).map_err(|e| RunIntoError::Io {
        path: dir.join("metrics.json"),
        source: std::io::Error::other(e),
    })?;
    for (name, text) in [
        ("metrics.json", metrics + "\n"),
        ("scenario.toml", scenario),
    ] {
        let p = dir.join(name);
        write_atomic(&p, text.as_bytes()).map_err(|source| RunIntoError::Io { path: p, source })?;
    }
    Ok(())
}

/// The trajectory as CSV text: a header row, then one row per recorded tick, numbers in
/// shortest round-trip form.
pub fn trajectory_csv(rec: &Recorder) -> String {
    let mut s = String::with_capacity(rec.rows() * rec.width() * 12 + 256);
    s.push_str(&rec.columns().join(","));
    s.push('\n');
    for r in 0..rec.rows() {
        crate::recorder::csv_line(rec.row(r), &mut s);
    }
    s
}

/// Writes `trajectory.csv`, `metrics.json` and `scenario.toml` (the resolved scenario) into
/// `dir` (created if needed). Returns the paths written.
pub fn write_run(dir: &Path, cfg: &Config, run: &RunResult) -> std::io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let p = dir.join("trajectory.csv");
    write_atomic(&p, trajectory_csv(&run.recorder).as_bytes())?;
    write_metadata(dir, cfg, &run.metrics).map_err(|e| match e {
        RunIntoError::Io { source, .. } => source,
        other => std::io::Error::other(other.to_string()),
    })?;
    Ok(["trajectory.csv", "metrics.json", "scenario.toml"]
        .iter()
        .map(|n| dir.join(n))
        .collect())
}
