//! Offline simulation of the delayed closed loop of the paper (Wang, Shen, Li, Zhang,
//! Electronics 2025, 14, 4218): scenario files, the plant, the simulator tick, the recorder
//! and the metrics.
//!
//! # The tick
//!
//! At `t = k dt`, in this order ([`Simulator::tick`]):
//!
//! ```text
//! 1. measurements.push(t, x(t))                          robot state, stamped at the robot
//! 2. theta_s = t - tau_s(t)                               controller side
//!    if k is a control instant (every control_period / dt steps):
//!        y = measurements.read(theta_s) + w_y            x(theta_s), interpolated, + noise
//!        r = x_d(controller.reference_time(t, theta_s))
//!        u = controller.step(t, theta_s, y, r)           uses its own past u internally
//!        (a normalised error at +-1 ends the run: funnel_violated, with t, joint, stage)
//!    commands.push(t, u)                                 u held between control instants
//! 3. u_applied = commands.read(t - tau_u(t))             robot side
//!    d_hat = observer.estimate(x(t));  F = u_applied - d_hat
//! 4. observer.advance(dt, x(t), F)                       explicit Euler
//!    plant.step(dt, F + d(t) + w_F)                      RK4 with the torque held; non-finite: diverged
//! 5. probes.observe(view of this tick)                   recorder, metrics: read only
//! ```
//!
//! With `sim.sampled_observer`, the observer's estimate and update (3, 4) happen only at
//! control instants, over one control period, and `d_hat` is held in between. `w_y` and
//! `w_F` are the seeded measurement and torque noises (zero by default).
//!
//! The last tick (`k = steps`, `t = t_end`) does 1-3 and 5 but does not integrate, so the
//! trajectory has `steps + 1` rows from `0` to `t_end`. Before `t = 0` the measurement history
//! holds the initial state and the command history `u = 0`.
//!
//! # Example
//!
//! ```
//! use ppc_sim::{Config, Source, simulate};
//!
//! let source = Source::builtin().with_overrides(&["sim.t_end=0.5".to_string()]);
//! let config = Config::load(&source).unwrap();
//! let run = simulate(&config).unwrap();
//! assert_eq!(run.metrics.status, "completed");
//! assert_eq!(run.metrics.steps, 5000);
//! assert!(run.metrics.joints[0].max_error_over_bound < 1.0);
//! ```

pub mod config;
pub mod error;
pub mod load;
pub mod metrics;
pub mod noise;
pub mod output;
pub mod plant;
pub mod recorder;
pub mod scenario;
pub mod signals;
pub mod simulator;

pub use config::{Config, ControllerConfig, NoiseConfig, ObserverConfig};
pub use error::{Problem, ScenarioError};
pub use load::Source;
pub use metrics::{JointMetrics, MetricsProbe, RunMetrics};
pub use output::{
    RunIntoError, RunResult, StreamedRun, run_into, simulate, trajectory_csv, write_run,
};
pub use plant::Plant;
pub use recorder::{CsvRecorder, Recorder, column_names};
pub use scenario::Scenario;
pub use simulator::{Outcome, Probe, RunStatus, Simulator, TickView, ViolationRecord};
