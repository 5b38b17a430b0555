//! Offline simulation of the delayed closed loop of the paper (Wang, Shen, Li, Zhang,
//! Electronics 2025, 14, 4218): scenario files, the plant, the simulator tick, the recorder
//! and the metrics.
//!
//! # The tick
//!
//! At `t = k dt`, in this order ([`Simulator::tick`], which does all five steps):
//!
//! ```text
//! 1. measurements.push(t, x(t))                          robot state, stamped at the robot
//! 2. theta_s = t - tau_s(t)                               controller side
//!    if k is a control instant (every control_period / dt steps):
//!        y = measurements.read(theta_s) + w_y            x(theta_s), interpolated, + noise
//!        controller.update(t, {stamp: theta_s, y})      ControllerComponent: r = x_d at the
//!                                                        law's reference_time(t, theta_s),
//!                                                        u = law(t, theta_s, y, r), its own
//!                                                        past u held internally
//!        (a normalised error at +-1 ends the run: funnel_violated, with t, joint, stage)
//!    commands.push(t, u)                                 u held between control instants
//! 3. u_applied = commands.read(t - tau_u(t))             robot side
//!    observer.update(t, x(t), F_prev)                    ObserverComponent: explicit Euler over
//!                                                        one period from the previous update
//!                                                        with the F applied since, then
//!                                                        d_hat(t) from x(t)
//!    F = u_applied - d_hat(t);  F_prev = F
//! 4. plant.step(dt, F + d(t) + w_F)                      RK4 with the torque held; non-finite: diverged
//! 5. probes.observe(view of this tick)                   recorder, metrics: read only
//! ```
//!
//! The controller and the observer are the components of `ppc-control`
//! ([`ppc_control::ControllerComponent`], [`ppc_control::ObserverComponent`]) that a deployment
//! runs: simulation and deployment share one code path. The observer's update at `t` integrates
//! over the period that ends at `t` (the same arithmetic as estimating at `t` and then advancing
//! over `[t, t + period]`), so an observer whose state would become non-finite is reported at
//! the observer instant after the step that produced it.
//!
//! With `sim.sampled_observer`, the observer updates (3) only at control instants, with a period
//! of one control period and the `F` of the previous instant, and `d_hat` is held in between.
//! `w_y` and `w_F` are the seeded measurement and torque noises (zero by default).
//!
//! The last tick (`k = steps`, `t = t_end`) does 1-3 and 5 but does not integrate, so the
//! trajectory has `steps + 1` rows from `0` to `t_end`. Before `t = 0` the measurement history
//! holds the initial state and the command history `u = 0`. [`Simulator::run`] ticks to the
//! end (cancellable); the simulator's accessors ([`Simulator::view`], [`Simulator::time`],
//! [`Simulator::step_index`], [`Simulator::q`], [`Simulator::outcome`], ...) let a binding
//! drive it tick by tick.
//!
//! # Example
//!
//! ```
//! use ppc_sim::{Config, Source, simulate};
//!
//! let source = Source::builtin().with_overrides(&["sim.t_end=0.5".to_string()]);
//! let config = Config::load(&source).unwrap();
//! let run = simulate(&config).unwrap();
//! assert_eq!(run.metrics.status, ppc_sim::RunStatus::Completed);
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

pub use config::{Config, NoiseConfig, OBSERVER_PERIOD_TOLERANCE};
pub use error::{Problem, ScenarioError};
pub use load::Source;
pub use metrics::{JointMetrics, MetricsProbe, RunMetrics};
pub use output::{
    RunIntoError, RunResult, StreamedRun, run_into, simulate, trajectory_csv, write_run,
};
pub use plant::Plant;
pub use recorder::{CsvRecorder, Recorder, column_names};
pub use scenario::Scenario;
pub use simulator::{
    BuildError, CANCEL_CHECK_TICKS, Cancelled, Outcome, Probe, RunStatus, Simulator, TickView,
    ViolationRecord,
};
