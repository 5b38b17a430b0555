//! Running a scenario end to end and writing its files. Every file is written to a temporary
//! name in its directory and renamed into place, so that a failed or interrupted run never
//! leaves a half-written file.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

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
    let mut recorder = Recorder::new(cfg.dof(), cfg.record_every, cfg.steps);
    let mut metrics = MetricsProbe::new(cfg.dof());
    // Without a cancel flag the run cannot be cancelled.
    let outcome = sim
        .run(&mut [&mut recorder, &mut metrics], None)
        .map_err(|e| BuildError(e.to_string()))?;
    let metrics = RunMetrics::new(&cfg.scenario.name, cfg.t_end(), &outcome, &metrics);
    Ok(RunResult {
        outcome,
        metrics,
        recorder,
    })
}

/// The trajectory as CSV text: a header row, then one row per recorded tick, numbers in
/// shortest round-trip form.
pub fn trajectory_csv(rec: &Recorder) -> String {
    let mut s = String::with_capacity(rec.rows() * rec.width() * 12 + 256);
    s.push_str(&rec.columns().join(","));
    s.push('\n');
    for r in 0..rec.rows() {
        for (j, x) in rec.row(r).iter().enumerate() {
            if j > 0 {
                s.push(',');
            }
            let _ = write!(s, "{x:?}");
        }
        s.push('\n');
    }
    s
}

/// Writes `bytes` to `path` through a temporary file in the same directory and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes `trajectory.csv`, `metrics.json` and `scenario.toml` (the resolved scenario) into
/// `dir` (created if needed). Returns the paths written.
pub fn write_run(dir: &Path, cfg: &Config, run: &RunResult) -> std::io::Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir)?;
    let scenario = toml::to_string(&cfg.scenario).map_err(std::io::Error::other)?;
    let metrics = serde_json::to_string_pretty(&run.metrics).map_err(std::io::Error::other)?;
    let files = [
        ("trajectory.csv", trajectory_csv(&run.recorder)),
        ("metrics.json", metrics + "\n"),
        ("scenario.toml", scenario),
    ];
    let mut written = Vec::new();
    for (name, text) in files {
        let p = dir.join(name);
        write_atomic(&p, text.as_bytes())?;
        written.push(p);
    }
    Ok(written)
}
