//! Parameter sweeps over ppc scenarios: a sweep file names a base scenario and the keys to
//! vary; every combination becomes a run with its own `KEY=VALUE` overrides (applied through
//! [`ppc_sim::Source::with_overrides`], so the sim crate's key checks, type checks and
//! suggestions apply); every run's [`ppc_sim::Config`] is validated before anything runs; the
//! runs go in parallel on a dedicated thread pool ([`execute`]); `results.csv` gets one row per
//! run, in expansion order.
//!
//! # The sweep file
//!
//! ```toml
//! base = "../paper/delay1.toml"      # the base scenario, relative to the sweep file
//! name = "k11-sensitivity"            # optional (default: the file stem)
//! mode = "grid"                       # "grid" (default) or "zip"
//! seeds = 1                           # runs per combination (default 1)
//! seed = 0                            # master seed (default 0)
//! set = ["noise.position_std=1e-3"]   # fixed overrides of every run, like --set
//!
//! [[axis]]
//! key = "controller.k_position"
//! values = [[2.0, 0.25], [2.2, 0.25], [2.5, 0.25]]
//!
//! [[axis]]
//! key = "sim.control_period"
//! range = { start = 0.001, stop = 0.01, step = 0.001 }   # or { start, stop, count }
//! ```
//!
//! - **Expansion order** ([`expand`]): `grid` is row-major over the axes in file order (the
//!   first axis slowest, the last fastest); `zip` takes the `i`-th value of every axis
//!   together (every axis must have the same length). In both, the `seeds` runs of a
//!   combination are innermost. Zero axes: one combination.
//! - **Seeds**: with `seeds > 1`, run `s` (0-based) of every combination sets
//!   `noise.seed = derive_seed(seed, s) = splitmix64(splitmix64(seed) ^ s) >> 1`: the same
//!   for every combination, independent of the thread count. With `seeds = 1` the sweep does
//!   not touch `noise.seed`: the base scenario's value stays (or an axis's or `set`'s).
//!   `noise.seed` may not be an axis or in `set` when `seeds > 1`.
//! - **Ranges** include `stop` within rounding (`0.001 .. 0.01` by `0.001` is exactly ten
//!   values); float values are rounded to 15 significant digits (`0.1 + 2 * 0.1` is `0.3`);
//!   integer `start`, `stop`, `step` give integers ([`RangeSpec::check`]).
//! - **Overrides of a run**, in order: the sweep's `set`, then `KEY=VALUE` for every axis
//!   (the value as TOML text, [`toml_text`]), then `noise.seed=S` when `seeds > 1`.
//! - **Validation** ([`Sweep::load`]), before anything runs or is written: the file (unknown
//!   keys with a suggestion, line and column), the base scenario with `set`, every axis
//!   (unknown key with the closest valid one, no values, a bad range, a value of the wrong
//!   type for the key, a duplicate key), zip lengths, at most [`MAX_RUNS`] runs unless
//!   forced, and every run's scenario (an invalid combination is reported with its index and
//!   axis values).
//!
//! # Outputs
//!
//! `results.csv` ([`Sweep::results_csv`], which is [`Sweep::header_line`] followed by
//! [`Sweep::row_line`] of every finished run in index order; columns [`Sweep::columns`]):
//! `run`, one column per
//! axis key, `seed`, `status`, `violation_t`, `violation_joint`, `violation_stage`, then per
//! joint `i`: `rmse_i`, `max_abs_error_i`, `max_error_over_bound_i`, `bound_exceeded_at_i`,
//! `final_abs_error_i`, `observer_rmse_i`, `max_abs_torque_i`, `max_abs_command_i` (over the
//! whole run), then `until_violation_t`, `until_violation_by` and per joint the
//! [`UNTIL_COLUMNS`] as `<name>_until_violation_i` (up to the first violation, as
//! `metrics.json`'s `until_violation`; empty without one). A run that left the funnel,
//! diverged or failed to build is a row with that status; a cancelled sweep's file holds the
//! finished runs, in index order. `sweep.toml` ([`Sweep::resolved_toml`]) is the sweep as
//! resolved, rerunnable. [`Sweep::run`] writes both (and each run's files with `save_runs`).
//!
//! # Shards
//!
//! A sweep too big for one machine is split ([`shard`]): [`Sweep::run_shard`] runs shard
//! `I/N` (the runs `I, I + N, ...`) into a directory of its own, and [`merge`] combines the
//! `N` shard directories into the `results.csv` and `sweep.toml` of the unsharded sweep, byte
//! for byte, after checking that they are every shard of one sweep, once each, complete.
//!
//! # Determinism
//!
//! Runs share nothing (no RNG, no clock, no buffers), so every result, hence `results.csv`,
//! is bit-identical whatever the number of threads.
//!
//! # Example
//!
//! ```
//! use ppc_sweep::{ExecOptions, RunOptions, Sweep};
//!
//! let dir = tempfile::tempdir().unwrap();
//! let base = concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenarios/paper/delay1.toml");
//! let text = format!(
//!     r#"
//! base = "{base}"
//! set = ["sim.t_end=0.2"]
//! [[axis]]
//! key = "controller.k_position"
//! values = [[2.0, 0.25], [2.5, 0.25]]
//! [[axis]]
//! key = "sim.control_period"
//! range = {{ start = 0.0001, stop = 0.0003, step = 0.0001 }}
//! "#
//! );
//! let sweep = Sweep::from_text(&text, &dir.path().join("k.toml"), false).unwrap();
//! assert_eq!(sweep.len(), 6); // 2 x 3, the last axis fastest
//! assert_eq!(sweep.runs[1].overrides[1], "sim.control_period=0.0002");
//!
//! let out = dir.path().join("out");
//! let options = RunOptions { exec: ExecOptions { jobs: 2, ..ExecOptions::default() }, save_runs: false, force: false };
//! let report = sweep.run(&out, &options).unwrap();
//! assert_eq!(report.counts.completed, 6);
//! let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
//! assert!(csv.starts_with("run,controller.k_position,sim.control_period,seed,status,"));
//! assert!(csv.lines().nth(2).unwrap().starts_with("1,\"[2.0, 0.25]\",0.0002,0,completed,"));
//! ```

pub mod error;
pub mod exec;
pub mod output;
pub mod plan;
pub mod shard;
pub mod spec;

pub use error::{InvalidRun, RunCount, SweepError};
pub use exec::{CANCEL_CHECK_TICKS, ExecOptions, Trajectory, execute, execute_map, run_one};
pub use output::{
    Counts, ERROR_STATUS, JOINT_COLUMNS, RESULTS_FILE, RUNS_DIR, Report, RunOptions, RunRecord,
    SWEEP_FILE, UNTIL_COLUMNS, check_out_dir,
};
pub use plan::{
    Axis, MAX_RUNS, MAX_RUNS_FORCED, MAX_SWEEP_BYTES, Run, Sweep, count_runs, derive_seed, expand,
    splitmix64,
};
pub use shard::{
    MAX_SHARDS, MergePlan, MergeReport, SHARD_FILE, SHARD_FORMAT, SHARD_KIND, Shard, ShardInfo,
    check_shard_dir, check_shards, merge,
};
pub use spec::{AxisSpec, MAX_RANGE_VALUES, Mode, Range, RangeSpec, SweepFile, round15, toml_text};
