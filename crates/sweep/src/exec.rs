//! The parallel executor: many independent runs on a dedicated thread pool, results in input
//! order, cancellable between and inside runs.
//!
//! Each run is [`Simulator::run`] with the recorder and the metrics probe (in that order, as
//! [`ppc_sim::simulate`]) and the cancel flag, so that a run can stop early when the flag is
//! set. Runs share nothing (no RNG, no clock, no buffers), so every result is bit-identical
//! whatever the number of threads.

use std::borrow::Borrow;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use ppc_sim::{Config, MetricsProbe, Recorder, RunMetrics, RunResult, Simulator};
use rayon::prelude::*;

/// Ticks between two checks of the cancel flag inside a run (the simulator's).
pub use ppc_sim::simulator::CANCEL_CHECK_TICKS;

/// How [`execute`] runs.
#[derive(Debug, Clone, Default)]
pub struct ExecOptions {
    /// Worker threads; `0` = one per core (rayon's default, `RAYON_NUM_THREADS` honoured).
    pub jobs: usize,
    /// Label of a progress bar on stderr (count, ETA, elapsed); `None` = no bar. The bar is
    /// hidden anyway when stderr is not a terminal.
    pub progress: Option<String>,
    /// When set to `true`, runs not yet started are skipped and running ones stop at their
    /// next check (every [`CANCEL_CHECK_TICKS`] ticks); both come back as `None`.
    pub cancel: Option<Arc<AtomicBool>>,
}

/// Whether the trajectory of a run is kept in its [`RunResult::recorder`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Trajectory {
    /// Record as the scenario says (`sim.record_every`), as `ppc run` does.
    Keep,
    /// Record only the first and the last tick (the metrics still see every tick): for sweeps
    /// that keep only metrics, so that memory does not grow with the horizon.
    EndsOnly,
}

/// Runs every config in parallel on `options.jobs` threads (a dedicated rayon pool) and
/// returns one entry per config, in input order: `Some(Ok(result))` for a finished run
/// (whatever its status: completed, funnel_violated, diverged), `Some(Err(message))` when the
/// simulator could not be built or the run panicked, `None` when the run was not finished
/// because `options.cancel` was set. Results do not depend on `jobs`.
pub fn execute(
    configs: &[Config],
    options: &ExecOptions,
) -> Vec<Option<Result<RunResult, String>>> {
    execute_map(configs, options, Trajectory::Keep, |_, _, run| Ok(run))
}

/// [`execute`] with a choice of recording and a function applied to each finished run on its
/// worker thread (`finish(index, config, result)`, `index` the position in `configs`), e.g. to
/// turn it into a results row or to write its files as soon as it ends; its error becomes the
/// run's `Some(Err(..))`. `configs` may hold the configs or references to them (a shard's
/// runs, picked from a sweep's).
pub fn execute_map<C, T, F>(
    configs: &[C],
    options: &ExecOptions,
    trajectory: Trajectory,
    finish: F,
) -> Vec<Option<Result<T, String>>>
where
    C: Borrow<Config> + Sync,
    T: Send,
    F: Fn(usize, &Config, RunResult) -> Result<T, String> + Sync,
{
    let cancel = options.cancel.as_deref();
    let bar = progress_bar(options.progress.as_deref(), configs.len());
    let one = |(i, cfg): (usize, &C)| -> Option<Result<T, String>> {
        let cfg: &Config = cfg.borrow();
        if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            return None;
        }
        let out = match catch_unwind(AssertUnwindSafe(|| run_one(cfg, trajectory, cancel))) {
            Ok(Some(Ok(run))) => Some(finish(i, cfg, run)),
            Ok(Some(Err(e))) => Some(Err(e)),
            Ok(None) => None,
            Err(panic) => Some(Err(format!("the run panicked: {}", panic_message(&*panic)))),
        };
        if out.is_some()
            && let Some(b) = &bar
        {
            b.inc(1);
        }
        out
    };
    let threads = options.jobs.min(configs.len().max(1));
    let results = match rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .thread_name(|i| format!("ppc-sweep-{i}"))
        .build()
    {
        Ok(pool) => pool.install(|| {
            configs
                .par_iter()
                .enumerate()
                .with_max_len(1)
                .map(one)
                .collect()
        }),
        // No threads to be had: run here, in order (same results).
        Err(_) => configs.iter().enumerate().map(one).collect(),
    };
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    results
}

/// One run with the recorder and the metrics probe ([`Simulator::run`]); `None` if `cancel`
/// was seen set at a check.
pub fn run_one(
    cfg: &Config,
    trajectory: Trajectory,
    cancel: Option<&AtomicBool>,
) -> Option<Result<RunResult, String>> {
    let mut sim = match Simulator::new(cfg) {
        Ok(s) => s,
        Err(e) => return Some(Err(e.to_string())),
    };
    let every = match trajectory {
        Trajectory::Keep => cfg.record_every(),
        Trajectory::EndsOnly => cfg.steps().max(1) + 1,
    };
    let mut recorder = Recorder::new(cfg.dof(), every, cfg.steps());
    let mut metrics = MetricsProbe::new(cfg.dof());
    let outcome = sim.run(&mut [&mut recorder, &mut metrics], cancel).ok()?;
    let metrics = RunMetrics::new(&cfg.scenario().name, cfg.t_end(), &outcome, &metrics);
    Some(Ok(RunResult {
        outcome,
        metrics,
        recorder,
    }))
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "(no message)".to_string()
    }
}

fn progress_bar(label: Option<&str>, len: usize) -> Option<indicatif::ProgressBar> {
    let label = label?;
    let bar = indicatif::ProgressBar::with_draw_target(
        Some(len as u64),
        indicatif::ProgressDrawTarget::stderr(),
    );
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{msg} [{wide_bar}] {pos}/{len} runs, {elapsed} elapsed, ETA {eta}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar.set_message(label.to_string());
    Some(bar)
}
