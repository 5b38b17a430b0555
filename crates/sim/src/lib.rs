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
//! With `robot.torque_limit`, step 3 saturates `F_i` to `[-limit_i, limit_i]` (the drive
//! saturates what it applies; the disturbance `d` and the torque noise `w_F` act outside the
//! drive, and the observer is given the applied, saturated `F`): `F = sat(u_applied - d_hat)`.
//!
//! # Packetised delays (`kind = "trace"` or `"random"`)
//!
//! A direction whose delay is packetised has no history of its signal: one packet per control
//! period, each with its own delay or lost, and a receiver that keeps the newest packet by
//! stamp and holds it ([`packets`]). Steps 1-3 become, for that direction (the other one stays
//! as above):
//!
//! ```text
//! 1. [state] if k is a control instant:                    the robot sends (k, x(t) + w_y)
//!               state.send(k, x(t) + w_y)                  (w_y drawn once, with the sample)
//!            state.receive(k)                              every packet seen by tick k
//! 2.         theta_s = stamp of the newest measurement held;   tau_s(t) = t - theta_s
//!            if k is a control instant:
//!               y = that measurement (exactly x(theta_s) + its w_y; the same one again if
//!                   nothing newer arrived: tau_s grows)
//!               controller.update(t, {stamp: theta_s, y})  as above; tau_s > max_age ends
//!                                                          the run: link_lost, with t
//!    [input] if k is a control instant:  input.send(k, u)  the controller sends (k, u)
//! 3. [input] input.receive(k)
//!            u_applied = the newest command held (by stamp), held until a newer one arrives
//!            tau_u(t) = t - its stamp                      (the age of the command applied)
//!
//! send(k):    packet stamped t_k = k dt; the link model decides it (ppc_link::Impairment,
//!             the direction's own seeded stream): lost; corrupted (the receiver's CRC
//!             rejects it: lost, counted apart); or delivered after `delay` (plus a copy after
//!             `duplicate`): arrival a = t_k + delay
//! seen at:    the first tick j with t_j >= a - 1 ns
//! receive(k): the packets seen by tick k, in arrival order, against the newest stamp m held:
//!             stamp > m accepted (newest);  = m duplicate;  < m stale (out of order): both
//!             discarded and counted (ppc_net's rule: newest wins)
//! ```
//!
//! An arrival is quantised to the plant step: the loop only exists at ticks (the plant
//! integrates each step with its torque held, and the controller runs at ticks), so a packet
//! that arrives inside a step can first be acted on at the next tick, as a real receiver
//! polling at the loop's rate sees it; the rule is exact in integers (arrival tick
//! `ceil((a - 1 ns) / dt)`), and a delay that is a whole number of steps lands on its tick
//! despite rounding. The effective `tau_s(t)`, `tau_u(t)` are then sawtooths of slope 1
//! between arrivals (the continuous models' rule `d tau / dt < 1` does not apply to them), and
//! `tau_u` may exceed `taubar_u` (measured in `metrics.json`, not refused).
//!
//! Before `t = 0` each packetised sender has been sending the pre-history (the initial state,
//! or `u = 0`) every control period, each of those packets with the delay of packet 0 and
//! none lost: the receiver starts with the newest of them that has arrived by `t = 0`, the
//! younger ones in flight. A constant delay that is a whole number of control periods thus
//! gives the same `tau` as the continuous constant model, from `t = 0`.
//!
//! The packets' fates do not depend on the plant, so the validator runs each packetised link
//! alone over the horizon first (the same code, [`packets::dry_run`]): the controller's
//! `max_state_delay` is the largest age the link gives (or the watchdog `delay.state.max_age`
//! when given), the buffers hold the most packets ever in flight, and the run allocates
//! nothing. The seed is `delay.*.seed`, else `noise.seed`; the directions draw from ChaCha8
//! streams 16 (state) and 17 (input), apart from the noise streams (1-3).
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
pub mod packets;
pub mod plant;
#[cfg(feature = "mujoco")]
pub mod plant_mujoco;
pub mod recorder;
pub mod robot_side;
pub mod scenario;
pub mod signals;
pub mod simulator;

pub use config::{Config, MujocoRobot, NoiseConfig, OBSERVER_PERIOD_TOLERANCE, robot_model};
pub use error::{Problem, ScenarioError};
pub use load::Source;
pub use metrics::{
    DirectionJson, FirstViolation, InputDelayJson, JointMetrics, LinkJson, MetricsProbe,
    RunMetrics, UntilViolationJson, ViolationBy,
};
pub use output::{
    RunIntoError, RunResult, StreamedRun, run_into, simulate, trajectory_csv, write_run,
};
pub use packets::{LinkCounters, PacketLink};
pub use plant::{EngineInfo, Plant, PlantError, RigidBodyPlant};
pub use recorder::{CsvRecorder, Recorder, column_names};
pub use robot_side::{Drive, RobotSide, RobotStatus};
pub use scenario::Scenario;
pub use signals::DelayModel;
pub use simulator::{
    BuildError, CANCEL_CHECK_TICKS, Cancelled, DelayReport, InputDelayFold, LinkReport, Outcome,
    Probe, RunStatus, Simulator, TickView, ViolationRecord,
};
