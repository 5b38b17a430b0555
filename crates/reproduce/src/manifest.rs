//! `scenarios/paper/reproduce.toml`: every run and sweep behind the reproduction, loaded into
//! validated configs before anything runs.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use ppc_sim::{Config, Source};
use ppc_sweep::{Sweep, toml_text};
use serde::Deserialize;

use crate::ReproduceError;

/// The manifest file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManifestFile {
    /// Single runs by id.
    #[serde(default)]
    pub runs: BTreeMap<String, RunEntry>,
    /// Sweeps by id.
    #[serde(default)]
    pub sweeps: BTreeMap<String, SweepEntry>,
}

/// `[runs.<id>]`: a scenario file and overrides.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunEntry {
    /// Scenario file, relative to the manifest.
    pub scenario: String,
    /// `KEY=VALUE` overrides.
    #[serde(default)]
    pub set: Vec<String>,
}

/// `[sweeps.<id>]`: a sweep file and overrides applied to each of its runs.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepEntry {
    /// Sweep file, relative to the manifest.
    pub sweep: String,
    /// `KEY=VALUE` overrides, applied after the sweep's own `set` and before its axis values.
    #[serde(default)]
    pub set: Vec<String>,
}

/// One validated single run.
#[derive(Debug, Clone)]
pub struct PlannedRun {
    /// The id in the manifest.
    pub id: String,
    /// The scenario file.
    pub scenario: PathBuf,
    /// Every override applied, in order.
    pub set: Vec<String>,
    /// The validated config.
    pub config: Config,
}

/// One point of a planned sweep: each axis value as TOML text, the noise seed if the sweep
/// sets one, the validated config.
pub type SweepPoint = (Vec<String>, Option<u64>, Config);

/// One validated sweep: its axes and one config per point.
#[derive(Debug, Clone)]
pub struct PlannedSweep {
    /// The id in the manifest.
    pub id: String,
    /// The sweep file.
    pub file: PathBuf,
    /// Overrides added by the manifest (and `--quick`).
    pub set: Vec<String>,
    /// Axis keys.
    pub keys: Vec<String>,
    /// Per point: each axis value as TOML text, the noise seed if the sweep sets one, the config.
    pub points: Vec<SweepPoint>,
}

/// The whole plan.
#[derive(Debug, Clone)]
pub struct Plan {
    /// The manifest path.
    pub path: PathBuf,
    /// Single runs by id.
    pub runs: BTreeMap<String, PlannedRun>,
    /// Sweeps by id.
    pub sweeps: BTreeMap<String, PlannedSweep>,
}

impl Plan {
    /// Reads the manifest and validates every run; `extra` overrides (e.g. a short horizon
    /// for `--quick`) are applied last to every run.
    pub fn load(path: &Path, extra: &[String]) -> Result<Plan, ReproduceError> {
        let name = path.display().to_string();
        // Bounded and regular files only (a FIFO would block the reading forever).
        let text = ppc_sim::load::read_text(path, ppc_sim::config::MAX_SCENARIO_BYTES, "manifest")
            .map_err(|e| ReproduceError::Input(e.to_string()))?;
        let file: ManifestFile = toml::from_str(&text).map_err(|e| {
            ReproduceError::Input(format!("manifest `{name}`: {}", e.message().trim()))
        })?;
        let dir = path.parent().unwrap_or(Path::new(""));
        let mut runs = BTreeMap::new();
        for (id, entry) in &file.runs {
            let scenario = dir.join(&entry.scenario);
            let mut set = entry.set.clone();
            set.extend_from_slice(extra);
            let source = Source::from_file(&scenario)
                .map_err(|e| ReproduceError::Input(format!("manifest `{name}`, run `{id}`: {e}")))?
                .with_overrides(&set);
            let config = Config::load(&source).map_err(|e| {
                ReproduceError::Input(format!("manifest `{name}`, run `{id}`: {e}"))
            })?;
            runs.insert(
                id.clone(),
                PlannedRun {
                    id: id.clone(),
                    scenario,
                    set,
                    config,
                },
            );
        }
        let mut sweeps = BTreeMap::new();
        for (id, entry) in &file.sweeps {
            let sweep_path = dir.join(&entry.sweep);
            let sweep = Sweep::load(&sweep_path, true).map_err(|e| {
                ReproduceError::Input(format!("manifest `{name}`, sweep `{id}`: {e}"))
            })?;
            let keys: Vec<String> = sweep.axes.iter().map(|a| a.key.clone()).collect();
            // Every point validates on its own (a random link's dry run included): in
            // parallel, in run order (the first error in run order is reported).
            let loaded: Vec<Result<SweepPoint, ReproduceError>> = {
                use rayon::prelude::*;
                sweep
                    .runs
                    .par_iter()
                    .with_max_len(1)
                    .map(|run| {
                        let mut set = entry.set.clone();
                        set.extend(run.overrides.iter().cloned());
                        set.extend_from_slice(extra);
                        let source = sweep.base.clone().with_overrides(&set);
                        let config = Config::load(&source).map_err(|e| {
                            ReproduceError::Input(format!(
                                "manifest `{name}`, sweep `{id}`, run {}: {e}",
                                run.index
                            ))
                        })?;
                        let values = run
                            .point
                            .iter()
                            .zip(&sweep.axes)
                            .map(|(&i, a)| toml_text(&a.values[i]))
                            .collect();
                        Ok((values, run.seed, config))
                    })
                    .collect()
            };
            let points = loaded.into_iter().collect::<Result<Vec<_>, _>>()?;
            let mut set = entry.set.clone();
            set.extend_from_slice(extra);
            sweeps.insert(
                id.clone(),
                PlannedSweep {
                    id: id.clone(),
                    file: sweep_path,
                    set,
                    keys,
                    points,
                },
            );
        }
        Ok(Plan {
            path: path.to_path_buf(),
            runs,
            sweeps,
        })
    }

    /// Number of simulations in the plan.
    pub fn size(&self) -> usize {
        self.runs.len() + self.sweeps.values().map(|s| s.points.len()).sum::<usize>()
    }
}
