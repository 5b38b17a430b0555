//! Running a sweep and writing its outputs: `results.csv` (one row per finished run, in
//! expansion order), `sweep.toml` (the sweep as resolved) and, optionally, every run's files
//! under `runs/NNNN/`. Every file is written atomically (temporary name, then rename).

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use ppc_sim::{RunMetrics, RunStatus};
use serde::Serialize;

use crate::error::SweepError;
use crate::exec::{ExecOptions, Trajectory, execute_map};
use crate::plan::Sweep;
use crate::spec::{SweepFile, toml_text};

/// The results table.
pub const RESULTS_FILE: &str = "results.csv";
/// The resolved sweep.
pub const SWEEP_FILE: &str = "sweep.toml";
/// The per-run directories (`--save-runs`).
pub const RUNS_DIR: &str = "runs";

/// Per-joint columns of `results.csv`, each suffixed `_<joint>` (1-based).
pub const JOINT_COLUMNS: [&str; 8] = [
    "rmse",
    "max_abs_error",
    "max_error_over_bound",
    "bound_exceeded_at",
    "final_abs_error",
    "observer_rmse",
    "max_abs_torque",
    "max_abs_command",
];

/// Per-joint columns of `results.csv` over the ticks up to the run's first violation
/// (`metrics.json`'s `until_violation`), each named `<name>_until_violation_<joint>`; empty for
/// a run without a violation.
pub const UNTIL_COLUMNS: [&str; 6] = [
    "rmse",
    "max_abs_error",
    "max_error_over_bound",
    "observer_rmse",
    "max_abs_torque",
    "max_abs_command",
];

/// The status written for a run whose simulator could not be built (or that panicked).
pub const ERROR_STATUS: &str = "error";

/// What one run gave: `None` not finished (cancelled), `Some(Err(message))` failed to build
/// or panicked, `Some(Ok(metrics))` finished with any status.
pub type RunRecord = Option<Result<RunMetrics, String>>;

/// How [`Sweep::run`] runs.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Threads, progress bar, cancel flag.
    pub exec: ExecOptions,
    /// Also write each run's `metrics.json`, `trajectory.csv` and `scenario.toml` under
    /// `runs/NNNN/` (NNNN = the run index, zero-padded to 4 digits or more).
    pub save_runs: bool,
    /// Replace an output directory that holds files other than an earlier ppc output (they
    /// are moved aside to `<dir>.replaced-N`, never deleted).
    pub force: bool,
}

/// Counts of a finished (or interrupted) sweep.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counts {
    /// Runs in the sweep.
    pub total: usize,
    /// Runs finished (all the others were cancelled).
    pub finished: usize,
    /// Status `completed`.
    pub completed: usize,
    /// Status `funnel_violated`.
    pub funnel_violated: usize,
    /// Status `diverged`.
    pub diverged: usize,
    /// Status `error` (could not be built, or panicked).
    pub failed: usize,
}

impl Counts {
    /// Counts the records of a sweep of `records.len()` runs.
    pub fn of(records: &[RunRecord]) -> Counts {
        let mut c = Counts {
            total: records.len(),
            ..Counts::default()
        };
        for r in records.iter().flatten() {
            c.finished += 1;
            match r {
                Ok(m) if m.status == RunStatus::Completed => c.completed += 1,
                Ok(m) if m.status == RunStatus::FunnelViolated => c.funnel_violated += 1,
                Ok(_) => c.diverged += 1,
                Err(_) => c.failed += 1,
            }
        }
        c
    }

    /// Whether some runs were not finished.
    pub fn interrupted(&self) -> bool {
        self.finished < self.total
    }
}

/// The result of [`Sweep::run`].
#[derive(Debug, Clone)]
pub struct Report {
    /// One record per run that was run, in expansion order: every run of the sweep, or a
    /// shard's.
    pub records: Vec<RunRecord>,
    /// The run index (expansion order) of each record.
    pub runs: Vec<usize>,
    /// The counts.
    pub counts: Counts,
    /// The files written (`sweep.toml`, `results.csv`, and a shard's `shard.toml`).
    pub files: Vec<PathBuf>,
    /// Per-run directories that could not be written (`--save-runs`), as messages: always
    /// empty in a published report (such a sweep is an error and publishes nothing).
    pub save_errors: Vec<String>,
    /// What publishing the output repaired or moved aside, one sentence each (to print).
    pub notes: Vec<String>,
}

pub(crate) fn io_err(path: &Path) -> impl Fn(std::io::Error) -> SweepError + '_ {
    move |e| SweepError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// One CSV record (quoted by CSV rules, as the `csv` crate writes) with its `\n`.
fn csv_line(fields: &[String]) -> Result<String, SweepError> {
    let fail = |message: String| SweepError::Io {
        path: RESULTS_FILE.to_string(),
        message,
    };
    let mut w = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    w.write_record(fields).map_err(|e| fail(e.to_string()))?;
    let bytes = w.into_inner().map_err(|e| fail(e.to_string()))?;
    String::from_utf8(bytes).map_err(|e| fail(e.to_string()))
}

/// Checks, before anything runs, that `dir` may take a sweep's outputs: the policy of every
/// command ([`ppc_outdir::check_target`]): absent, empty, or an earlier output of ours;
/// another directory only with `force` (it is then moved aside, never deleted).
pub fn check_out_dir(dir: &Path, force: bool) -> Result<(), SweepError> {
    ppc_outdir::check_target(dir, ppc_outdir::Kind::Sweep, ppc_outdir::Policy { force })
        .map(|_| ())
        .map_err(outdir_error)
}

/// An output-directory error as a sweep error.
pub(crate) fn outdir_error(e: ppc_outdir::OutDirError) -> SweepError {
    match e {
        ppc_outdir::OutDirError::Io { ref path, .. } => SweepError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        },
        other => SweepError::OutDir {
            message: other.to_string(),
        },
    }
}

/// `sweep.toml`: the sweep file as resolved.
#[derive(Serialize)]
struct ResolvedFile<'a> {
    base: String,
    name: &'a str,
    #[serde(skip_serializing_if = "Option::is_none")]
    description: Option<&'a str>,
    mode: &'static str,
    seeds: u64,
    seed: u64,
    set: &'a [String],
    axis: Vec<ResolvedAxis<'a>>,
    resolved: Resolved<'a>,
}

#[derive(Serialize)]
struct ResolvedAxis<'a> {
    key: &'a str,
    values: &'a [toml::Value],
}

#[derive(Serialize)]
struct Resolved<'a> {
    sweep_file: String,
    base_as_written: &'a str,
    base_as_resolved: String,
    runs: usize,
    run: Vec<ResolvedRun<'a>>,
}

#[derive(Serialize)]
struct ResolvedRun<'a> {
    index: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    seed: Option<u64>,
    set: &'a [String],
}

impl Sweep {
    /// The columns of `results.csv`: `run`, one per axis key, `seed`, `status`,
    /// `violation_t`, `violation_joint`, `violation_stage`, `message` (why a run diverged or
    /// could not be built; empty otherwise), then [`JOINT_COLUMNS`] for each joint `i` as
    /// `<name>_<i>` (over the whole run), then `until_violation_t`, `until_violation_by` and
    /// [`UNTIL_COLUMNS`] for each joint as `<name>_until_violation_<i>` (up to the first
    /// violation; empty without one).
    pub fn columns(&self) -> Vec<String> {
        let mut c = vec!["run".to_string()];
        c.extend(self.axes.iter().map(|a| a.key.clone()));
        for k in [
            "seed",
            "status",
            "violation_t",
            "violation_joint",
            "violation_stage",
            "message",
        ] {
            c.push(k.into());
        }
        for i in 1..=self.dof() {
            c.extend(JOINT_COLUMNS.iter().map(|n| format!("{n}_{i}")));
        }
        c.push("until_violation_t".into());
        c.push("until_violation_by".into());
        for i in 1..=self.dof() {
            c.extend(
                UNTIL_COLUMNS
                    .iter()
                    .map(|n| format!("{n}_until_violation_{i}")),
            );
        }
        c
    }

    /// The first line of `results.csv`: [`Sweep::columns`] as a CSV record, with its `\n`.
    /// `results.csv` is this line followed by [`Sweep::row_line`] of every finished run in
    /// index order: any tool that computes rows elsewhere (the shards of `ppc sweep --shard`,
    /// another scheduler) and concatenates them so gets the same bytes.
    pub fn header_line(&self) -> Result<String, SweepError> {
        csv_line(&self.columns())
    }

    /// The line of `results.csv` of run `index` (expansion order) for its `record`, with its
    /// `\n`; empty for `None` (a run not finished is left out). Axis values as TOML text
    /// (`[2.2, 0.25]`, `0.002`, quoted by CSV rules), `seed` the run's `noise.seed`, `status`
    /// `completed` / `funnel_violated` / `diverged` / `error`, numbers in shortest round-trip
    /// form, empty cells for null. An index past the sweep's runs is an error.
    pub fn row_line(&self, index: usize, record: &RunRecord) -> Result<String, SweepError> {
        let Some(record) = record else {
            return Ok(String::new());
        };
        let (Some(run), Some(config)) = (self.runs.get(index), self.configs.get(index)) else {
            return Err(SweepError::Io {
                path: RESULTS_FILE.to_string(),
                message: format!(
                    "row of run {index}: the sweep has {} runs (0 to {})",
                    self.runs.len(),
                    self.runs.len().saturating_sub(1)
                ),
            });
        };
        let n = self.dof();
        let num = |x: f64| format!("{x:?}");
        let opt = |x: Option<f64>| x.map(num).unwrap_or_default();
        let mut row: Vec<String> = vec![run.index.to_string()];
        row.extend(
            self.axes
                .iter()
                .zip(&run.point)
                .map(|(a, &i)| toml_text(&a.values[i])),
        );
        row.push(config.noise().seed.to_string());
        match record {
            Ok(m) => {
                row.push(m.status.to_string());
                match &m.violation {
                    Some(v) => {
                        row.push(num(v.t));
                        row.push(v.joint.to_string());
                        row.push(v.stage.to_string());
                    }
                    None => row.extend([String::new(), String::new(), String::new()]),
                }
                row.push(m.message.clone().unwrap_or_default());
                for i in 0..n {
                    match m.joints.get(i) {
                        Some(j) => row.extend([
                            num(j.rmse),
                            num(j.max_abs_error),
                            num(j.max_error_over_bound),
                            opt(j.bound_exceeded_at),
                            num(j.final_abs_error),
                            opt(j.observer_rmse),
                            num(j.max_abs_torque),
                            num(j.max_abs_command),
                        ]),
                        None => row.extend((0..JOINT_COLUMNS.len()).map(|_| String::new())),
                    }
                }
                match &m.until_violation {
                    Some(u) => {
                        row.push(num(u.t));
                        row.push(u.by.to_string());
                        for i in 0..n {
                            match u.joints.get(i) {
                                Some(j) => row.extend([
                                    num(j.rmse),
                                    num(j.max_abs_error),
                                    num(j.max_error_over_bound),
                                    opt(j.observer_rmse),
                                    num(j.max_abs_torque),
                                    num(j.max_abs_command),
                                ]),
                                None => row.extend((0..UNTIL_COLUMNS.len()).map(|_| String::new())),
                            }
                        }
                    }
                    None => row.extend((0..2 + n * UNTIL_COLUMNS.len()).map(|_| String::new())),
                }
            }
            Err(message) => {
                row.push(ERROR_STATUS.to_string());
                row.extend((0..3).map(|_| String::new()));
                row.push(message.clone());
                row.extend(
                    (0..n * JOINT_COLUMNS.len() + 2 + n * UNTIL_COLUMNS.len())
                        .map(|_| String::new()),
                );
            }
        }
        csv_line(&row)
    }

    /// `results.csv` for `records` (one per run, in expansion order): [`Sweep::header_line`],
    /// then [`Sweep::row_line`] of every finished run (`None` records are left out), in index
    /// order.
    pub fn results_csv(&self, records: &[RunRecord]) -> Result<String, SweepError> {
        let mut out = self.header_line()?;
        for (index, record) in records.iter().enumerate().take(self.runs.len()) {
            out.push_str(&self.row_line(index, record)?);
        }
        Ok(out)
    }

    /// `sweep.toml`: the sweep file with `base` made absolute (when it can be resolved) and
    /// every range expanded into `values`, so that `ppc sweep DIR/sweep.toml` reruns it from
    /// anywhere; then a `[resolved]` table (ignored when read back) noting the sweep file,
    /// the base as written and as resolved, and every run's index, seed and overrides.
    pub fn resolved_toml(&self) -> Result<String, SweepError> {
        let absolute = std::fs::canonicalize(&self.base_path)
            .or_else(|_| std::path::absolute(&self.base_path))
            .unwrap_or_else(|_| self.base_path.clone())
            .display()
            .to_string();
        let sweep_file = std::path::absolute(&self.path)
            .unwrap_or_else(|_| self.path.clone())
            .display()
            .to_string();
        let f: &SweepFile = &self.file;
        let doc = ResolvedFile {
            base: absolute.clone(),
            name: &self.name,
            description: f.description.as_deref(),
            mode: f.mode.as_str(),
            seeds: f.seeds,
            seed: f.seed,
            set: &f.set,
            axis: self
                .axes
                .iter()
                .map(|a| ResolvedAxis {
                    key: &a.key,
                    values: &a.values,
                })
                .collect(),
            resolved: Resolved {
                sweep_file,
                base_as_written: &f.base,
                base_as_resolved: absolute,
                runs: self.runs.len(),
                run: self
                    .runs
                    .iter()
                    .map(|r| ResolvedRun {
                        index: r.index,
                        seed: r.seed,
                        set: &r.overrides,
                    })
                    .collect(),
            },
        };
        let body = toml::to_string(&doc).map_err(|e| SweepError::Io {
            path: SWEEP_FILE.to_string(),
            message: e.to_string(),
        })?;
        Ok(format!(
            "# Written by `ppc sweep` from {}: the sweep as resolved (base made absolute, ranges\n# expanded). `ppc sweep` on this file reruns it; the [resolved] table is ignored when read.\n{body}",
            self.path.display()
        ))
    }

    /// Writes `sweep.toml` and `results.csv` (for `records`) into `dir`, atomically.
    pub fn write(&self, dir: &Path, records: &[RunRecord]) -> Result<Vec<PathBuf>, SweepError> {
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        let mut written = Vec::new();
        for (name, text) in [
            (SWEEP_FILE, self.resolved_toml()?),
            (RESULTS_FILE, self.results_csv(records)?),
        ] {
            let p = dir.join(name);
            ppc_outdir::write_atomic(&p, text.as_bytes()).map_err(io_err(&p))?;
            written.push(p);
        }
        Ok(written)
    }

    /// The directory of run `index` under `dir`: `dir/runs/NNNN`.
    pub fn run_dir(&self, dir: &Path, index: usize) -> PathBuf {
        let width = self.runs.len().saturating_sub(1).to_string().len().max(4);
        dir.join(RUNS_DIR).join(format!("{index:0width$}"))
    }

    /// Runs every run ([`execute_map`], metrics only unless `options.save_runs`) and publishes
    /// the outputs as one directory `dir` ([`ppc_outdir::Staging`]): each run's directory as it
    /// finishes (`save_runs`), then `sweep.toml` and `results.csv`, with the finished runs only
    /// when cancelled (the output's marker then says `complete = false`). Nothing of `dir` is
    /// touched until the whole sweep is published; an earlier sweep there is replaced whole
    /// (no stale `runs/NNNN` survive). Check `dir` with [`check_out_dir`] first.
    pub fn run(&self, dir: &Path, options: &RunOptions) -> Result<Report, SweepError> {
        self.run_part(dir, options, None)
    }

    /// [`Sweep::run`] of the runs of `shard` only (or of all), published as a shard
    /// ([`crate::shard`]) or as the sweep.
    pub(crate) fn run_part(
        &self,
        dir: &Path,
        options: &RunOptions,
        shard: Option<crate::shard::Shard>,
    ) -> Result<Report, SweepError> {
        let kind = match shard {
            Some(_) => crate::shard::SHARD_KIND,
            None => ppc_outdir::Kind::Sweep,
        };
        let staging = ppc_outdir::Staging::begin(
            dir,
            kind,
            ppc_outdir::Policy {
                force: options.force,
            },
        )
        .map_err(outdir_error)?;
        let notes: Vec<String> = staging.notes().to_vec();
        let stage = staging.path().to_path_buf();
        let save_errors = Mutex::new(Vec::new());
        let trajectory = if options.save_runs {
            Trajectory::Keep
        } else {
            Trajectory::EndsOnly
        };
        let runs: Vec<usize> = match shard {
            Some(s) => s.runs(self.runs.len()).collect(),
            None => (0..self.runs.len()).collect(),
        };
        let configs: Vec<&ppc_sim::Config> = runs.iter().map(|&i| &self.configs[i]).collect();
        let records = execute_map(&configs, &options.exec, trajectory, |p, cfg, run| {
            if options.save_runs {
                let d = self.run_dir(&stage, runs[p]);
                if let Err(e) = ppc_sim::write_run(&d, cfg, &run)
                    && let Ok(mut v) = save_errors.lock()
                {
                    v.push(format!("writing {}: {e}", d.display()));
                }
            }
            Ok(run.metrics)
        });
        // A run directory that could not be written (a full disk) is not published half:
        // nothing is (the staging directory is removed when dropped), the earlier output
        // stays as it was.
        let failed = save_errors
            .lock()
            .map(|mut v| std::mem::take(&mut *v))
            .unwrap_or_default();
        if let Some(first) = failed.iter().min() {
            return Err(SweepError::Io {
                path: dir.display().to_string(),
                message: format!(
                    "{} run directories could not be written (the first: {first}); nothing was published, {} is as it was",
                    failed.len(),
                    dir.display()
                ),
            });
        }
        let counts = Counts::of(&records);
        let summary = match shard {
            Some(s) => {
                self.write_shard(&stage, s, &runs, &records, options.save_runs)?;
                format!(
                    "sweep {} shard {s}: {} of {} runs",
                    self.name, counts.finished, counts.total
                )
            }
            None => {
                self.write(&stage, &records)?;
                format!(
                    "sweep {}: {} of {} runs",
                    self.name, counts.finished, counts.total
                )
            }
        };
        let committed = staging
            .commit(&summary, !counts.interrupted())
            .map_err(outdir_error)?;
        let mut notes = notes;
        notes.extend(committed.notes);
        if let Some(r) = &committed.replaced {
            notes.push(format!(
                "the directory's previous content (not a ppc output) was moved to {}",
                r.display()
            ));
        }
        let mut save_errors = save_errors.into_inner().unwrap_or_default();
        save_errors.sort();
        let mut files: Vec<PathBuf> = [SWEEP_FILE, RESULTS_FILE]
            .iter()
            .map(|f| committed.path.join(f))
            .collect();
        if shard.is_some() {
            files.push(committed.path.join(crate::shard::SHARD_FILE));
        }
        Ok(Report {
            counts,
            records,
            runs,
            files,
            save_errors,
            notes,
        })
    }
}
