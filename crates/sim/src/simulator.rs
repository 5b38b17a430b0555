//! The simulator tick (see the crate docs for its pseudocode) and the run loop.

use ppc_control::{
    ControlInput, Controller, DelayLine, Diagnostics, Funnel, ModelBased, Observer, ObserverStatus,
    Ppc, Stage, StepStatus, SuperTwistingObserver,
};

use crate::config::{Config, ControllerConfig, ObserverConfig};
use crate::noise::{Noise, Stream};
use crate::plant::Plant;
use crate::signals::{Delay, Sinusoids};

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
    /// The controller's intermediate values at its last step.
    pub diagnostics: &'a Diagnostics,
    /// Whether a real observer runs (else `d_hat = 0`).
    pub observer_active: bool,
}

/// Something that watches a run: the recorder, online metrics. Probes only read.
pub trait Probe {
    /// Called once per tick, after the tick, with its view.
    fn observe(&mut self, view: &TickView<'_>);
}

/// The closed loop of one scenario. Build with [`Simulator::new`]; then [`Simulator::run`], or
/// [`Simulator::tick`] step by step. Allocation-free after construction.
#[derive(Debug, Clone)]
pub struct Simulator {
    dt: f64,
    /// `1 / dt` when that is a whole number (then `t = k / rate`, correctly rounded, so that
    /// `t` prints as `1.9663` rather than `1.9663000000000002`), else 0.
    rate: f64,
    steps: u64,
    control_every: u64,
    plant: Plant,
    controller: Controller,
    observer: Observer,
    reference: Sinusoids,
    disturbance: Sinusoids,
    tau_s: Delay,
    tau_u: Delay,
    position_funnel: Vec<Funnel>,
    sampled_observer: bool,
    position_noise: Noise,
    velocity_noise: Noise,
    torque_noise: Noise,
    /// `x = (q, qd)` stamped at the robot.
    measurements: DelayLine,
    /// `u` stamped at the controller (every plant step, held between control instants).
    commands: DelayLine,
    k: u64,
    finished: bool,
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
    x: Vec<f64>,
    y: Vec<f64>,
    r_c: Vec<f64>,
    rd_c: Vec<f64>,
    rdd_c: Vec<f64>,
    q_ref: Vec<f64>,
    qd_ref: Vec<f64>,
    qdd_ref: Vec<f64>,
    bound: Vec<f64>,
    u: Vec<f64>,
    u_applied: Vec<f64>,
    f: Vec<f64>,
    d: Vec<f64>,
    d_hat: Vec<f64>,
    tau: Vec<f64>,
}

/// A failure to build a simulator from a validated config (a bug, not bad input).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("cannot build the simulator: {0}")]
pub struct BuildError(pub String);

impl Simulator {
    /// Builds the loop of a validated [`Config`].
    pub fn new(cfg: &Config) -> Result<Simulator, BuildError> {
        let n = cfg.dof();
        let err = |e: ppc_control::ConfigError| BuildError(e.to_string());
        let controller = match &cfg.controller {
            ControllerConfig::Ppc(p) => Controller::Ppc(Ppc::new(p.clone()).map_err(err)?),
            ControllerConfig::ModelBased { law, kp, kd } => Controller::ModelBased(
                ModelBased::new(*law, kp.clone(), kd.clone(), cfg.nominal.clone()).map_err(err)?,
            ),
        };
        let mut observer = match &cfg.observer {
            ObserverConfig::None => Observer::none(n),
            ObserverConfig::SuperTwisting(g) => Observer::SuperTwisting(
                SuperTwistingObserver::new(cfg.nominal.clone(), *g).map_err(err)?,
            ),
            ObserverConfig::Chen(g) => Observer::Chen(
                ppc_control::ChenObserver::new(cfg.nominal.clone(), *g).map_err(err)?,
            ),
        };
        observer.reset(&cfg.q0, &cfg.qd0);
        let x0: Vec<f64> = cfg.q0.iter().chain(&cfg.qd0).copied().collect();
        let z = vec![0.0; n];
        let rate = (1.0 / cfg.dt).round();
        let rate = if (rate * cfg.dt - 1.0).abs() < 1e-12 {
            rate
        } else {
            0.0
        };
        Ok(Simulator {
            dt: cfg.dt,
            rate,
            steps: cfg.steps,
            control_every: cfg.control_every,
            plant: Plant::new(cfg.robot.clone(), &cfg.q0, &cfg.qd0),
            controller,
            observer,
            reference: cfg.reference.clone(),
            disturbance: cfg.disturbance.clone(),
            tau_s: cfg.tau_s,
            tau_u: cfg.tau_u,
            position_funnel: cfg.position_funnel.clone(),
            sampled_observer: cfg.sampled_observer,
            position_noise: Noise::new(cfg.noise.seed, Stream::Position, &cfg.noise.position_std),
            velocity_noise: Noise::new(cfg.noise.seed, Stream::Velocity, &cfg.noise.velocity_std),
            torque_noise: Noise::new(cfg.noise.seed, Stream::Torque, &cfg.noise.torque_std),
            measurements: DelayLine::new(2 * n, cfg.state_history, &x0, cfg.state_interpolation),
            commands: DelayLine::new(n, cfg.command_history, &z, cfg.command_interpolation),
            k: 0,
            finished: false,
            violation: None,
            clamped: false,
            b: Buffers {
                k: 0,
                t: 0.0,
                tau_s: 0.0,
                tau_u: 0.0,
                y: x0.clone(),
                x: x0,
                r_c: z.clone(),
                rd_c: z.clone(),
                rdd_c: z.clone(),
                q_ref: z.clone(),
                qd_ref: z.clone(),
                qdd_ref: z.clone(),
                bound: z.clone(),
                u: z.clone(),
                u_applied: z.clone(),
                f: z.clone(),
                d: z.clone(),
                d_hat: z.clone(),
                tau: z,
            },
        })
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.b.u.len()
    }

    /// The time of tick `k`: `k dt`, computed as `k / (1/dt)` when `1/dt` is whole.
    pub fn time(&self, k: u64) -> f64 {
        if self.rate > 0.0 {
            k as f64 / self.rate
        } else {
            k as f64 * self.dt
        }
    }

    /// The plant (true robot).
    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The view of the last tick.
    pub fn view(&self) -> TickView<'_> {
        let n = self.dof();
        TickView {
            k: self.b.k,
            t: self.b.t,
            last: self.finished,
            tau_s: self.b.tau_s,
            tau_u: self.b.tau_u,
            q: &self.b.x[..n],
            qd: &self.b.x[n..],
            q_ref: &self.b.q_ref,
            qd_ref: &self.b.qd_ref,
            bound: &self.b.bound,
            u: &self.b.u,
            f: &self.b.f,
            d: &self.b.d,
            d_hat: &self.b.d_hat,
            diagnostics: self.controller.diagnostics(),
            observer_active: self.observer.is_active(),
        }
    }

    fn outcome(&self, status: RunStatus, message: Option<String>) -> Outcome {
        Outcome {
            status,
            violation: self.violation,
            clamped: self.clamped,
            steps: self.k,
            t_stop: self.b.t,
            message,
        }
    }

    /// One tick at `t = k dt` (the crate docs give the order). Returns `Some(outcome)` when the
    /// run ends at this tick; [`Simulator::view`] then shows this tick's values.
    pub fn tick(&mut self) -> Option<Outcome> {
        if self.finished {
            return Some(self.outcome(RunStatus::Completed, None));
        }
        let n = self.dof();
        let k = self.k;
        let t = self.time(k);
        let b = &mut self.b;
        b.k = k;
        b.t = t;
        // 1. The robot's state, stamped, into the measurement history.
        b.x[..n].copy_from_slice(self.plant.q());
        b.x[n..].copy_from_slice(self.plant.qd());
        if let Err(e) = self.measurements.push(t, &b.x) {
            self.finished = true;
            return Some(self.outcome(
                RunStatus::Diverged,
                Some(format!("measurement at t = {t}: {e}")),
            ));
        }
        // 2. Controller side: the delayed measurement, the reference, a control instant.
        b.tau_s = self.tau_s.at(t);
        let stamp = t - b.tau_s;
        let mut stop: Option<(RunStatus, Option<String>)> = None;
        if k.is_multiple_of(self.control_every) {
            if let Err(e) = self.measurements.read(stamp, &mut b.y) {
                self.finished = true;
                return Some(self.outcome(
                    RunStatus::Diverged,
                    Some(format!("state history at t = {t}: {e}")),
                ));
            }
            self.position_noise.add_to(&mut b.y[..n]);
            self.velocity_noise.add_to(&mut b.y[n..]);
            let tr = self.controller.reference_time(t, stamp);
            self.reference
                .derivatives(tr, &mut b.r_c, &mut b.rd_c, &mut b.rdd_c);
            let input = ControlInput {
                t,
                stamp,
                q: &b.y[..n],
                qd: &b.y[n..],
                q_ref: &b.r_c,
                qd_ref: &b.rd_c,
                qdd_ref: &b.rdd_c,
            };
            match self.controller.step(&input, &mut b.u) {
                StepStatus::Ok => {}
                StepStatus::Clamped(v) => {
                    self.clamped = true;
                    self.violation.get_or_insert(ViolationRecord {
                        t,
                        joint: v.joint,
                        stage: v.stage,
                        value: v.value,
                    });
                }
                StepStatus::FunnelLeft(v) => {
                    self.violation = Some(ViolationRecord {
                        t,
                        joint: v.joint,
                        stage: v.stage,
                        value: v.value,
                    });
                    stop = Some((RunStatus::FunnelViolated, None));
                }
                StepStatus::NonFiniteInput => {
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
        if let Err(e) = self.commands.push(t, &b.u) {
            stop.get_or_insert((
                RunStatus::Diverged,
                Some(format!("command at t = {t}: {e}")),
            ));
        }
        // 3. Robot side: the delayed command, the observer's estimate, the applied torque.
        b.tau_u = self.tau_u.at(t);
        if let Err(e) = self.commands.read(t - b.tau_u, &mut b.u_applied) {
            self.finished = true;
            return Some(self.outcome(
                RunStatus::Diverged,
                Some(format!("command history at t = {t}: {e}")),
            ));
        }
        let (q, qd) = b.x.split_at(n);
        let observer_instant = !self.sampled_observer || k.is_multiple_of(self.control_every);
        if observer_instant {
            b.d_hat.copy_from_slice(self.observer.estimate(q, qd));
        }
        for i in 0..n {
            b.f[i] = b.u_applied[i] - b.d_hat[i];
        }
        self.disturbance.value(t, &mut b.d);
        self.reference
            .derivatives(t, &mut b.q_ref, &mut b.qd_ref, &mut b.qdd_ref);
        for (bound, f) in b.bound.iter_mut().zip(&self.position_funnel) {
            *bound = f.value(t);
        }
        if let Some((status, message)) = stop {
            self.finished = true;
            return Some(self.outcome(status, message));
        }
        if k == self.steps {
            self.finished = true;
            let status = if self.violation.is_some() {
                RunStatus::FunnelViolated
            } else {
                RunStatus::Completed
            };
            return Some(self.outcome(status, None));
        }
        // 4. The observer and the plant advance over [t, t + dt] with F + d held.
        let observer_dt = if self.sampled_observer {
            self.dt * self.control_every as f64
        } else {
            self.dt
        };
        if observer_instant && self.observer.advance(observer_dt, q, qd, &b.f) != ObserverStatus::Ok
        {
            self.finished = true;
            return Some(self.outcome(
                RunStatus::Diverged,
                Some(format!("observer became non-finite at t = {t}")),
            ));
        }
        for i in 0..n {
            b.tau[i] = b.f[i] + b.d[i];
        }
        self.torque_noise.add_to(&mut b.tau);
        if !self.plant.step(self.dt, &b.tau) {
            self.finished = true;
            return Some(self.outcome(
                RunStatus::Diverged,
                Some(format!("the state became non-finite after t = {t}")),
            ));
        }
        self.k += 1;
        None
    }

    /// Runs to the end, showing every tick to every probe (step 5 of the tick).
    pub fn run(&mut self, probes: &mut [&mut dyn Probe]) -> Outcome {
        loop {
            let end = self.tick();
            let view = self.view();
            for p in probes.iter_mut() {
                p.observe(&view);
            }
            if let Some(outcome) = end {
                return outcome;
            }
        }
    }
}
