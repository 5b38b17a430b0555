//! Parameter sweeps over ppc scenarios (work in progress: the executor).

pub mod exec;

pub use exec::{CANCEL_CHECK_TICKS, ExecOptions, Trajectory, execute, execute_map, run_one};
