//! The simulator tick (see the crate docs for its pseudocode) and the run loop. The controller
//! side is [`ControllerComponent`] and the robot-side observer [`ObserverComponent`], the same
//! components a deployment runs; the simulator adds the plant, the delay models, the noise and
//! the probes.

use std::sync::atomic::{AtomicBool, Ordering};

use ppc_control::{
    ControllerComponent, DelayLine, Diagnostics, Funnel, Measurement, ObserverComponent,
    ObserverUpdateStatus, Stage, UpdateStatus,
};

use crate::config::Config;
use crate::noise::{Noise, Stream};
use crate::plant::Plant;
use crate::signals::{Delay, Sinusoids};

/// Ticks between two checks of the cancel flag in [`Simulator::run`].
pub const CANCEL_CHECK_TICKS: u64 = 4096;

/// Relative tolerance of the observer's period check in the simulator: `t = k dt` differs
/// from a sum of periods by rounding only.
pub const OBSERVER_PERIOD_TOLERANCE: f64 = 1e-6;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RunStatus {
    /// Reached `t_end` (with the clamp policy possibly after a flagged violation).
    Completed,
    /// A normalised error reached `+-1`; the run stopped there (stop policy) or went on
    /// clamped (clamp policy; then `clamped` is set in the outcome).
    FunnelViolated,
    /// The state, a measurement or the observer became non-finite.
    Diverged,
}

impl std::fmt::Display for RunStatus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl serde::Serialize for RunStatus {
    /// As its [`RunStatus::as_str`] name.
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl RunStatus {
    /// `"completed"`, `"funnel_violated"` or `"diverged"`, as in `metrics.json`.
    pub fn as_str(self) -> &'static str {
        match self {
            RunStatus::Completed => "completed",
            RunStatus::FunnelViolated => "funnel_violated",
            RunStatus::Diverged => "diverged",
        }
    }
}

/// Where and when a normalised error reached `+-1`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViolationRecord {
    /// Time \[s\].
    pub t: f64,
    /// Joint, 0-based.
    pub joint: usize,
    /// Stage.
    pub stage: Stage,
    /// The normalised error.
    pub value: f64,
}

/// The end of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// How it ended.
    pub status: RunStatus,
    /// The first violation, if any.
    pub violation: Option<ViolationRecord>,
    /// Whether the run continued past violations with clamped errors.
    pub clamped: bool,
    /// Plant steps integrated.
    pub steps: u64,
    /// The time of the last tick \[s\].
    pub t_stop: f64,
    /// For a diverged or failed run, what happened.
    pub message: Option<String>,
}

/// An immutable view of one tick at `t = k dt`, for probes. Slices have one entry per joint.
#[derive(Debug, Clone, Copy)]
pub struct TickView<'a> {
    /// Tick index `k`.
    pub k: u64,
    /// `t = k dt` \[s\].
    pub t: f64,
    /// Whether this is the run's last tick.
    pub last: bool,
    /// `tau_s(t)` \[s\].
    pub tau_s: f64,
    /// `tau_u(t)` \[s\].
    pub tau_u: f64,
    /// True `q(t)`.
    pub q: &'a [f64],
    /// True `qd(t)`.
    pub qd: &'a [f64],
    /// `x_d(t)`.
    pub q_ref: &'a [f64],
    /// `x_d'(t)`.
    pub qd_ref: &'a [f64],
    /// `lambda_i1(t)`, the funnel of the true error.
    pub bound: &'a [f64],
    /// Controller output `u(t)` (held between control instants).
    pub u: &'a [f64],
    /// Applied torque `F(t) = u(t - tau_u) - d_hat(t)`.
    pub f: &'a [f64],
    /// True disturbance `d(t)`.
    pub d: &'a [f64],
    /// Estimate `d_hat(t)`.
    pub d_hat: &'a [f64],
    /// The controller's intermediate values at its last update.
    pub diagnostics: &'a Diagnostics,
    /// Whether a real observer runs (else `d_hat = 0`).
    pub observer_active: bool,
}

/// Something that watches a run: the recorder, online metrics. Probes only read.
pub trait Probe {
    /// Called once per tick, at the end of the tick (step 5), with its view.
    fn observe(&mut self, view: &TickView<'_>);
}

/// [`Simulator::run`] stopped because its cancel flag was set; the simulator can resume.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("the run was cancelled")]
pub struct Cancelled;

/// The closed loop of one scenario. Build with [`Simulator::new`]; then [`Simulator::run`], or
/// [`Simulator::tick`] step by step. Allocation-free after construction (until the tick that
/// ends the run, which formats its message).
#[derive(Debug, Clone)]
pub struct Simulator {
    dt: f64,
    /// `1 / dt` when that is a whole number (then `t = k / rate`, correctly rounded, so that
    /// `t` prints as `1.9663` rather than `1.9663000000000002`), else 0.
    rate: f64,
    steps: u64,
    control_every: u64,
    plant: Plant,
    controller: ControllerComponent,
    observer: ObserverComponent,
    /// The true reference `x_d(t)` for the probes (the controller has its own copy).
    reference: Sinusoids,
    disturbance: Sinusoids,
    tau_s: Delay,
    tau_u: Delay,
    position_funnel: Vec<Funnel>,
    /// Whether `position_funnel[i]` is `position_funnel[i - 1]`, bit for bit.
    same_funnel: Vec<bool>,
    sampled_observer: bool,
    position_noise: Noise,
    velocity_noise: Noise,
    torque_noise: Noise,
    /// `x = (q, qd)` stamped at the robot.
    measurements: DelayLine,
    /// `u` stamped at the controller (every plant step, held between control instants).
    commands: DelayLine,
    /// Index of the next tick.
    k: u64,
    outcome: Option<Outcome>,
    violation: Option<ViolationRecord>,
    clamped: bool,
    b: Buffers,
}

/// Per-tick values, allocated once.
#[derive(Debug, Clone)]
struct Buffers {
    k: u64,
    t: f64,
    tau_s: f64,
    tau_u: f64,
    /// True state `(q, qd)` at `t`.
    x: Vec<f64>,
    /// The measurement the controller receives, `x(theta_s) + w_y`.
    y: Vec<f64>,
    q_ref: Vec<f64>,
    qd_ref: Vec<f64>,
    qdd_ref: Vec<f64>,
    bound: Vec<f64>,
    u_applied: Vec<f64>,
    f: Vec<f64>,
    /// With a sampled observer, `F` at the last observer instant: the torque the observer's
    /// next update integrates (without, that is the previous tick's `f`).
    f_observer: Vec<f64>,
    d: Vec<f64>,
    tau: Vec<f64>,
}

/// A failure to build a simulator from a validated config (a bug, not bad input).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("cannot build the simulator: {0}")]
pub struct BuildError(pub String);

impl Simulator {
    /// Builds the loop of a validated [`Config`]: configures and activates the controller and
    /// observer components.
    pub fn new(cfg: &Config) -> Result<Simulator, BuildError> {
        let n = cfg.dof();
        let err = |e: &dyn std::fmt::Display| BuildError(e.to_string());
        let mut controller =
            ControllerComponent::configure(cfg.controller().clone()).map_err(|e| err(&e))?;
        controller.activate();
        let mut observer =
            ObserverComponent::configure(cfg.observer().clone()).map_err(|e| err(&e))?;
        observer.activate();
        let x0: Vec<f64> = cfg.q0().iter().chain(cfg.qd0()).copied().collect();
        let z = vec![0.0; n];
        let rate = (1.0 / cfg.dt()).round();
        let rate = if (rate * cfg.dt() - 1.0).abs() < 1e-12 {
            rate
        } else {
            0.0
        };
        let measurements =
            DelayLine::new(2 * n, cfg.state_history(), &x0, cfg.state_interpolation())
                .map_err(|e| err(&e))?;
        let commands = DelayLine::new(n, cfg.command_history(), &z, cfg.command_interpolation())
            .map_err(|e| err(&e))?;
        Ok(Simulator {
            dt: cfg.dt(),
            rate,
            steps: cfg.steps(),
            control_every: cfg.control_every(),
            plant: Plant::new(cfg.robot().clone(), cfg.q0(), cfg.qd0()),
            controller,
            observer,
            reference: cfg.reference().clone(),
            disturbance: cfg.disturbance().clone(),
            tau_s: cfg.tau_s(),
            tau_u: cfg.tau_u(),
            position_funnel: cfg.position_funnel().to_vec(),
            same_funnel: (0..n)
                .map(|i| {
                    let bits = |f: &Funnel| [f.start, f.end, f.rate].map(f64::to_bits);
                    i > 0 && bits(&cfg.position_funnel()[i]) == bits(&cfg.position_funnel()[i - 1])
                })
                .collect(),
            sampled_observer: cfg.sampled_observer(),
            position_noise: Noise::new(
                cfg.noise().seed,
                Stream::Position,
                &cfg.noise().position_std,
            ),
            velocity_noise: Noise::new(
                cfg.noise().seed,
                Stream::Velocity,
                &cfg.noise().velocity_std,
            ),
            torque_noise: Noise::new(cfg.noise().seed, Stream::Torque, &cfg.noise().torque_std),
            measurements,
            commands,
            k: 0,
            outcome: None,
            violation: None,
            clamped: false,
            b: Buffers {
                k: 0,
                t: 0.0,
                tau_s: 0.0,
                tau_u: 0.0,
                y: x0.clone(),
                x: x0,
                q_ref: z.clone(),
                qd_ref: z.clone(),
                qdd_ref: z.clone(),
                bound: z.clone(),
                u_applied: z.clone(),
                f: z.clone(),
                f_observer: z.clone(),
                d: z.clone(),
                tau: z,
            },
        })
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.b.u_applied.len()
    }

    /// The plant step `dt` \[s\].
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The number of plant steps of the run (`t_end = steps dt`).
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The controller runs every this many plant steps.
    pub fn control_every(&self) -> u64 {
        self.control_every
    }

    /// The time of tick `k`: `k dt`, computed as `k / (1/dt)` when `1/dt` is whole.
    pub fn time_of(&self, k: u64) -> f64 {
        if self.rate > 0.0 {
            k as f64 / self.rate
        } else {
            k as f64 * self.dt
        }
    }

    /// The index of the next tick, i.e. the plant steps integrated so far.
    pub fn step_index(&self) -> u64 {
        self.k
    }

    /// The time of the plant's current state, `time_of(step_index())` \[s\].
    pub fn time(&self) -> f64 {
        self.time_of(self.k)
    }

    /// The plant's current positions `q` \[rad\].
    pub fn q(&self) -> &[f64] {
        self.plant.q()
    }

    /// The plant's current velocities `qd` \[rad/s\].
    pub fn qd(&self) -> &[f64] {
        self.plant.qd()
    }

    /// The plant (true robot).
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The controller component.
    pub fn controller(&self) -> &ControllerComponent {
        &self.controller
    }

    /// The observer component.
    pub fn observer(&self) -> &ObserverComponent {
        &self.observer
    }

    /// How the run ended, once it has.
    pub fn outcome(&self) -> Option<&Outcome> {
        self.outcome.as_ref()
    }

    /// Whether the run has ended.
    pub fn is_finished(&self) -> bool {
        self.outcome.is_some()
    }

    /// The view of the last tick (before the first tick: the initial buffers, all zero but
    /// the state).
    pub fn view(&self) -> TickView<'_> {
        let n = self.dof();
        TickView {
            k: self.b.k,
            t: self.b.t,
            last: self.outcome.is_some(),
            tau_s: self.b.tau_s,
            tau_u: self.b.tau_u,
            q: &self.b.x[..n],
            qd: &self.b.x[n..],
            q_ref: &self.b.q_ref,
            qd_ref: &self.b.qd_ref,
            bound: &self.b.bound,
            u: self.controller.command(),
            f: &self.b.f,
            d: &self.b.d,
            d_hat: self.observer.estimate(),
            diagnostics: self.controller.diagnostics(),
            observer_active: self.observer.is_observer(),
        }
    }

    /// Ends the run: stores and returns the outcome.
    fn finish(&mut self, status: RunStatus, message: Option<String>) -> Outcome {
        let outcome = Outcome {
            status,
            violation: self.violation,
            clamped: self.clamped,
            steps: self.k,
            t_stop: self.b.t,
            message,
        };
        self.outcome = Some(outcome.clone());
        outcome
    }

    /// One tick at `t = k dt`: steps 1-4 of the crate docs, then step 5, every probe observes
    /// this tick's view, in order. Returns `Some(outcome)` when the run ends at this tick;
    /// [`Simulator::view`] then shows this tick's values. Once the run has ended, a tick does
    /// nothing (no probe is called) and returns the stored outcome again.
    pub fn tick(&mut self, probes: &mut [&mut dyn Probe]) -> Option<Outcome> {
        if let Some(outcome) = &self.outcome {
            return Some(outcome.clone());
        }
        let end = self.advance();
        self.truth();
        let view = self.view();
        for p in probes.iter_mut() {
            p.observe(&view);
        }
        end
    }

    /// Runs to the end (or, if the run has ended, returns its outcome at once), every tick
    /// shown to every probe. With `cancel`, the flag is checked every [`CANCEL_CHECK_TICKS`]
    /// ticks; when set, the run stops with [`Cancelled`] and can be resumed by another call.
    pub fn run(
        &mut self,
        probes: &mut [&mut dyn Probe],
        cancel: Option<&AtomicBool>,
    ) -> Result<Outcome, Cancelled> {
        let mut ticks = 0u64;
        loop {
            if let Some(outcome) = self.tick(probes) {
                return Ok(outcome);
            }
            ticks += 1;
            if ticks.is_multiple_of(CANCEL_CHECK_TICKS)
                && cancel.is_some_and(|c| c.load(Ordering::Relaxed))
            {
                return Err(Cancelled);
            }
        }
    }

    /// The values only the probes see, `x_d(t)` and `lambda_i1(t)` of the tick just done
    /// (computed after the plant step: they depend on nothing of it, and the tick's
    /// dependency chain from the controller to the plant is shorter without them).
    fn truth(&mut self) {
        let n = self.dof();
        let (k, t) = (self.b.k, self.b.t);
        let b = &mut self.b;
        // The controller's sample when it evaluated all of x_d at t this tick (the model-based
        // laws: the same function at the same time, bit for bit).
        let rs = self.controller.reference_sample();
        if rs.derivatives && rs.t == t && k.is_multiple_of(self.control_every) {
            ppc_control::copy_slice(&mut b.q_ref, rs.q);
            ppc_control::copy_slice(&mut b.qd_ref, rs.qd);
            ppc_control::copy_slice(&mut b.qdd_ref, rs.qdd);
        } else {
            self.reference
                .derivatives(t, &mut b.q_ref, &mut b.qd_ref, &mut b.qdd_ref);
        }
        // lambda_i1(t), evaluated once per run of equal funnels (bit for bit the same value).
        for i in 0..n {
            b.bound[i] = if self.same_funnel[i] {
                b.bound[i - 1]
            } else {
                self.position_funnel[i].value(t)
            };
        }
    }

    /// Steps 1-4 of the tick.
    fn advance(&mut self) -> Option<Outcome> {
        let n = self.dof();
        let k = self.k;
        let t = self.time_of(k);
        let b = &mut self.b;
        b.k = k;
        b.t = t;
        // 1. The robot's state, stamped, into the measurement history.
        ppc_control::copy_slice(&mut b.x[..n], self.plant.q());
        ppc_control::copy_slice(&mut b.x[n..], self.plant.qd());
        if let Err(e) = self.measurements.push(t, &b.x) {
            return Some(self.finish(
                RunStatus::Diverged,
                Some(format!("measurement at t = {t}: {e}")),
            ));
        }
        // 2. Controller side: the delayed measurement, a control instant, the command.
        b.tau_s = self.tau_s.at(t);
        let stamp = t - b.tau_s;
        let mut stop: Option<(RunStatus, Option<String>)> = None;
        if k.is_multiple_of(self.control_every) {
            if let Err(e) = self.measurements.read_monotone(stamp, &mut b.y) {
                return Some(self.finish(
                    RunStatus::Diverged,
                    Some(format!("state history at t = {t}: {e}")),
                ));
            }
            if self.position_noise.is_active() {
                self.position_noise.add_to(&mut b.y[..n]);
            }
            if self.velocity_noise.is_active() {
                self.velocity_noise.add_to(&mut b.y[n..]);
            }
            let (q, qd) = b.y.split_at(n);
            match self.controller.update(t, &Measurement { stamp, q, qd }) {
                UpdateStatus::Ok => {}
                UpdateStatus::Clamped(v) => {
                    self.clamped = true;
                    self.violation.get_or_insert(ViolationRecord {
                        t,
                        joint: v.joint,
                        stage: v.stage,
                        value: v.value,
                    });
                }
                UpdateStatus::FunnelLeft(v) => {
                    self.violation = Some(ViolationRecord {
                        t,
                        joint: v.joint,
                        stage: v.stage,
                        value: v.value,
                    });
                    stop = Some((RunStatus::FunnelViolated, None));
                }
                UpdateStatus::NonFiniteMeasurement { .. } | UpdateStatus::NonFiniteResult => {
                    stop = Some((
                        RunStatus::Diverged,
                        Some(format!("non-finite controller input at t = {t}")),
                    ));
                }
                other => {
                    stop = Some((
                        RunStatus::Diverged,
                        Some(format!("controller failure at t = {t}: {other:?}")),
                    ));
                }
            }
        }
        if let Err(e) = self.commands.push(t, self.controller.command()) {
            stop.get_or_insert((
                RunStatus::Diverged,
                Some(format!("command at t = {t}: {e}")),
            ));
        }
        // 3. Robot side: the delayed command, the observer, the applied torque.
        b.tau_u = self.tau_u.at(t);
        if let Err(e) = self.commands.read_monotone(t - b.tau_u, &mut b.u_applied) {
            return Some(self.finish(
                RunStatus::Diverged,
                Some(format!("command history at t = {t}: {e}")),
            ));
        }
        let (q, qd) = b.x.split_at(n);
        let observer_instant = !self.sampled_observer || k.is_multiple_of(self.control_every);
        if observer_instant {
            // F since the previous update: the previous tick's F (still in `f`), or with a
            // sampled observer the F of the previous instant.
            let f_prev = if self.sampled_observer {
                &b.f_observer
            } else {
                &b.f
            };
            match self.observer.update(t, q, qd, f_prev) {
                ObserverUpdateStatus::Ok => {}
                ObserverUpdateStatus::NonFiniteState { .. } => {
                    stop.get_or_insert((
                        RunStatus::Diverged,
                        Some(format!("observer became non-finite at t = {t}")),
                    ));
                }
                other => {
                    stop.get_or_insert((
                        RunStatus::Diverged,
                        Some(format!("observer failure at t = {t}: {other:?}")),
                    ));
                }
            }
        }
        for ((f, u), d_hat) in
            b.f.iter_mut()
                .zip(&b.u_applied)
                .zip(self.observer.estimate())
        {
            *f = u - d_hat;
        }
        if observer_instant && self.sampled_observer {
            ppc_control::copy_slice(&mut b.f_observer, &b.f);
        }
        self.disturbance.value(t, &mut b.d);
        if let Some((status, message)) = stop {
            return Some(self.finish(status, message));
        }
        if k == self.steps {
            let status = if self.violation.is_some() {
                RunStatus::FunnelViolated
            } else {
                RunStatus::Completed
            };
            return Some(self.finish(status, None));
        }
        // 4. The plant advances over [t, t + dt] with F + d (+ noise) held.
        for i in 0..n {
            b.tau[i] = b.f[i] + b.d[i];
        }
        if self.torque_noise.is_active() {
            self.torque_noise.add_to(&mut b.tau);
        }
        if !self.plant.step(self.dt, &b.tau) {
            return Some(self.finish(
                RunStatus::Diverged,
                Some(format!("the state became non-finite after t = {t}")),
            ));
        }
        self.k += 1;
        None
    }
}
