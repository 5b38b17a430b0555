//! Runs the whole plan in parallel: single runs (and the sweeps whose trajectories a figure
//! needs) with their trajectories, the other sweeps with their metrics only.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use ppc_sim::{Config, Recorder, RunMetrics, RunResult};
use ppc_sweep::{ExecOptions, Trajectory, execute_map};

use crate::ReproduceError;
use crate::manifest::Plan;

/// Sweeps whose trajectories a figure draws.
pub const TRAJECTORY_SWEEPS: [&str; 1] = ["noise"];

/// One point of a sweep after its run.
#[derive(Debug, Clone)]
pub struct Point {
    /// Axis values as TOML text, in axis order.
    pub values: Vec<String>,
    /// The noise seed the sweep set, if any.
    pub seed: Option<u64>,
    /// The run's metrics.
    pub metrics: RunMetrics,
    /// The trajectory, for the sweeps in [`TRAJECTORY_SWEEPS`].
    pub recorder: Option<Recorder>,
}

/// A sweep after its runs.
#[derive(Debug, Clone)]
pub struct SweepResults {
    /// Axis keys.
    pub keys: Vec<String>,
    /// Points in expansion order.
    pub points: Vec<Point>,
}

impl SweepResults {
    /// The points grouped by axis values (seeds of one combination together), in order.
    pub fn groups(&self) -> Vec<(&[String], Vec<&Point>)> {
        let mut out: Vec<(&[String], Vec<&Point>)> = Vec::new();
        for p in &self.points {
            match out.last_mut() {
                Some((v, ps)) if *v == p.values.as_slice() => ps.push(p),
                _ => out.push((&p.values, vec![p])),
            }
        }
        out
    }
}

/// Everything the reproduction ran.
#[derive(Debug, Clone)]
pub struct Results {
    /// Single runs by id.
    pub runs: BTreeMap<String, RunResult>,
    /// The validated config of each single run.
    pub configs: BTreeMap<String, Config>,
    /// Sweeps by id.
    pub sweeps: BTreeMap<String, SweepResults>,
}

impl Results {
    /// The run `id`, or an error naming the manifest entry that is missing.
    pub fn run(&self, id: &str) -> Result<&RunResult, ReproduceError> {
        self.runs.get(id).ok_or_else(|| {
            ReproduceError::Input(format!(
                "reproduce.toml has no run `{id}`; the report needs it: add [runs.{id}]"
            ))
        })
    }

    /// The config of run `id`.
    pub fn config(&self, id: &str) -> Result<&Config, ReproduceError> {
        self.configs.get(id).ok_or_else(|| {
            ReproduceError::Input(format!(
                "reproduce.toml has no run `{id}`; the report needs it: add [runs.{id}]"
            ))
        })
    }

    /// The sweep `id`, or an error naming the missing manifest entry.
    pub fn sweep(&self, id: &str) -> Result<&SweepResults, ReproduceError> {
        self.sweeps.get(id).ok_or_else(|| {
            ReproduceError::Input(format!(
                "reproduce.toml has no sweep `{id}`; the report needs it: add [sweeps.{id}]"
            ))
        })
    }
}

/// Where a config came from.
enum Slot {
    Run(String),
    Point(String, usize),
}

/// Runs the plan on `jobs` threads, with a progress bar labelled `progress`.
pub fn run_plan(
    plan: &Plan,
    jobs: usize,
    progress: bool,
    cancel: Option<Arc<AtomicBool>>,
) -> Result<Results, ReproduceError> {
    let mut keep: Vec<(Slot, &Config)> = Vec::new();
    let mut ends: Vec<(Slot, &Config)> = Vec::new();
    for (id, r) in &plan.runs {
        keep.push((Slot::Run(id.clone()), &r.config));
    }
    for (id, s) in &plan.sweeps {
        let bucket = if TRAJECTORY_SWEEPS.contains(&id.as_str()) {
            &mut keep
        } else {
            &mut ends
        };
        for (i, (_, _, cfg)) in s.points.iter().enumerate() {
            bucket.push((Slot::Point(id.clone(), i), cfg));
        }
    }
    let mut runs = BTreeMap::new();
    let mut points: BTreeMap<(String, usize), (RunMetrics, Option<Recorder>)> = BTreeMap::new();
    for (batch, trajectory, label) in [
        (keep, Trajectory::Keep, "runs"),
        (ends, Trajectory::EndsOnly, "sweep runs"),
    ] {
        let configs: Vec<Config> = batch.iter().map(|(_, c)| (*c).clone()).collect();
        let options = ExecOptions {
            jobs,
            progress: progress.then(|| format!("reproduce: {label}")),
            cancel: cancel.clone(),
        };
        let out = execute_map(&configs, &options, trajectory, |_, _, run| Ok(run));
        for ((slot, _), res) in batch.into_iter().zip(out) {
            let run = match res {
                None => return Err(ReproduceError::Interrupted),
                Some(Err(e)) => {
                    return Err(ReproduceError::Internal(format!(
                        "a run failed to execute: {e}"
                    )));
                }
                Some(Ok(run)) => run,
            };
            match slot {
                Slot::Run(id) => {
                    runs.insert(id, run);
                }
                Slot::Point(id, i) => {
                    let rec = (trajectory == Trajectory::Keep).then_some(run.recorder);
                    points.insert((id, i), (run.metrics, rec));
                }
            }
        }
    }
    let mut sweeps = BTreeMap::new();
    for (id, s) in &plan.sweeps {
        let mut pts = Vec::with_capacity(s.points.len());
        for (i, (values, seed, _)) in s.points.iter().enumerate() {
            let (metrics, recorder) = points.remove(&(id.clone(), i)).ok_or_else(|| {
                ReproduceError::Internal(format!("sweep `{id}` point {i} has no result"))
            })?;
            pts.push(Point {
                values: values.clone(),
                seed: *seed,
                metrics,
                recorder,
            });
        }
        sweeps.insert(
            id.clone(),
            SweepResults {
                keys: s.keys.clone(),
                points: pts,
            },
        );
    }
    let configs = plan
        .runs
        .iter()
        .map(|(id, r)| (id.clone(), r.config.clone()))
        .collect();
    Ok(Results {
        runs,
        configs,
        sweeps,
    })
}
