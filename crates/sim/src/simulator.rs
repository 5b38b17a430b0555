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
use crate::noise::Noise;
use crate::packets::{Clock, LinkCounters, PacketLink};
use crate::plant::Plant;
use crate::signals::{Delay, DelayModel, Sinusoids};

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
    /// The newest measurement the controller held at a control instant was older than
    /// `delay.state.max_age` (packetised state delays only): the controller's watchdog
    /// stopped the run.
    LinkLost,
    /// Stopped by the operator before `t_end` (`ppc net` publishes such a run, marked so).
    Interrupted,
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
    /// `"completed"`, `"funnel_violated"`, `"diverged"`, `"link_lost"` or `"interrupted"`, as
    /// in `metrics.json`.
    pub fn as_str(self) -> &'static str {
        match self {
            RunStatus::Completed => "completed",
            RunStatus::FunnelViolated => "funnel_violated",
            RunStatus::Diverged => "diverged",
            RunStatus::LinkLost => "link_lost",
            RunStatus::Interrupted => "interrupted",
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
    /// The delays as applied: the input delay against its bound, and each packetised
    /// direction's packets and ages.
    pub delays: DelayReport,
}

/// The delays of a run as applied, measured at every tick (`k = 0` to the last tick).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DelayReport {
    /// `taubar_u`, the bound known to the controller \[s\].
    pub bound: f64,
    /// Ticks measured.
    pub ticks: u64,
    /// Ticks at which `tau_u` exceeded `taubar_u` (by more than 1 ns).
    pub ticks_above: u64,
    /// The longest run of consecutive such ticks.
    pub longest_above: u64,
    /// The time of the first tick of that run \[s\].
    pub longest_above_from: Option<f64>,
    /// The largest `tau_u` \[s\].
    pub max_tau_u: f64,
    /// The plant step \[s\] (a tick's duration).
    pub dt: f64,
    /// The state direction's packets, if packetised.
    pub state: Option<LinkReport>,
    /// The input direction's packets, if packetised.
    pub input: Option<LinkReport>,
}

/// One packetised direction over a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkReport {
    /// `"trace"` or `"random"`.
    pub kind: &'static str,
    /// What happened to the packets.
    pub counters: LinkCounters,
    /// Nearest-rank percentiles of the age of the newest packet over the ticks (the effective
    /// `tau`) \[s\]: 50 %, 90 %, 99 %, and the largest.
    pub p50: f64,
    /// 90 %.
    pub p90: f64,
    /// 99 %.
    pub p99: f64,
    /// The largest.
    pub max: f64,
}

/// The input-delay statistics of [`DelayReport`], folded tick by tick: ticks, ticks with
/// `tau_u > taubar_u + 1 ns`, the longest run of consecutive such ticks, the largest `tau_u`.
/// The simulator and `ppc robot` (which measures `tau_u` on the real link) share it.
#[derive(Debug, Clone, Copy)]
pub struct InputDelayFold {
    bound: f64,
    ticks: u64,
    above: u64,
    run: u64,
    run_from: u64,
    longest: u64,
    longest_from: Option<u64>,
    max: f64,
}

impl InputDelayFold {
    /// An empty fold against the bound `taubar_u` \[s\].
    pub fn new(bound: f64) -> InputDelayFold {
        InputDelayFold {
            bound,
            ticks: 0,
            above: 0,
            run: 0,
            run_from: 0,
            longest: 0,
            longest_from: None,
            max: 0.0,
        }
    }

    /// Adds tick `k`'s `tau_u` \[s\] (ticks in increasing order).
    #[inline]
    pub fn add(&mut self, k: u64, tau_u: f64) {
        self.ticks += 1;
        self.max = self.max.max(tau_u);
        if tau_u > self.bound + crate::packets::ARRIVAL_TOLERANCE {
            if self.run == 0 {
                self.run_from = k;
            }
            self.above += 1;
            self.run += 1;
            if self.run > self.longest {
                self.longest = self.run;
                self.longest_from = Some(self.run_from);
            }
        } else {
            self.run = 0;
        }
    }

    /// The report of the ticks folded (no packetised directions): `dt` the tick's length,
    /// `time_of(k)` the time of tick `k` \[s\].
    pub fn report(&self, dt: f64, time_of: impl Fn(u64) -> f64) -> DelayReport {
        DelayReport {
            bound: self.bound,
            ticks: self.ticks,
            ticks_above: self.above,
            longest_above: self.longest,
            longest_above_from: self.longest_from.map(time_of),
            max_tau_u: self.max,
            dt,
            state: None,
            input: None,
        }
    }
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
    /// `tau_s(t)` \[s\]: the model's value, or with packets the age of the newest
    /// measurement the controller holds.
    pub tau_s: f64,
    /// `tau_u(t)` \[s\]: the model's value, or with packets the age of the command the
    /// robot applies.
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
    /// Applied torque `F(t) = u(t - tau_u) - d_hat(t)`, saturated by `robot.torque_limit`.
    pub f: &'a [f64],
    /// True disturbance `d(t)`.
    pub d: &'a [f64],
    /// Estimate `d_hat(t)`.
    pub d_hat: &'a [f64],
    /// The controller's intermediate values at its last update.
    pub diagnostics: &'a Diagnostics,
    /// Whether a real observer runs (else `d_hat = 0`).
    pub observer_active: bool,
    /// The plant step \[s\].
    pub dt: f64,
    /// With `robot.torque_limit`: per joint, whether the drive saturated `F` at this tick.
    pub saturated: Option<&'a [bool]>,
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
    /// The time of tick `k` (`k / (1/dt)` when `1/dt` is whole, correctly rounded, so that
    /// `t` prints as `1.9663` rather than `1.9663000000000002`).
    clock: Clock,
    steps: u64,
    control_every: u64,
    plant: Plant,
    controller: ControllerComponent,
    observer: ObserverComponent,
    /// The true reference `x_d(t)` for the probes (the controller has its own copy).
    reference: Sinusoids,
    disturbance: Sinusoids,
    /// The continuous `tau_s(t)` (unused when the state is packetised).
    tau_s: Delay,
    /// The continuous `tau_u(t)` (unused when the input is packetised).
    tau_u: Delay,
    /// The packetised state direction: measurements sent by the robot.
    state_link: Option<PacketLink>,
    /// The packetised input direction: commands sent by the controller.
    input_link: Option<PacketLink>,
    /// The packetised kinds' names (`""` for a continuous direction).
    state_kind: &'static str,
    input_kind: &'static str,
    torque_limit: Option<Vec<f64>>,
    input_delay: InputDelayFold,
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
    /// Per joint, whether the drive saturated `F` this tick.
    saturated: Vec<bool>,
    /// The measurement a packetised robot sends, `x(t) + w_y`.
    send: Vec<f64>,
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
        let measurements =
            DelayLine::new(2 * n, cfg.state_history(), &x0, cfg.state_interpolation())
                .map_err(|e| err(&e))?;
        let commands = DelayLine::new(n, cfg.command_history(), &z, cfg.command_interpolation())
            .map_err(|e| err(&e))?;
        let clock = Clock::new(cfg.dt());
        let link = |m: &DelayModel, initial: &[f64]| -> Result<Option<PacketLink>, BuildError> {
            m.packets()
                .map(|p| {
                    p.link(initial, cfg.control_every(), clock, cfg.steps())
                        .map_err(|e| err(&e))
                })
                .transpose()
        };
        let state_link = link(cfg.tau_s(), &x0)?;
        let input_link = link(cfg.tau_u(), &z)?;
        let continuous = |m: &DelayModel| m.continuous().unwrap_or(Delay::None);
        let [position_noise, velocity_noise, torque_noise] = cfg.noise().streams();
        Ok(Simulator {
            dt: cfg.dt(),
            clock,
            steps: cfg.steps(),
            control_every: cfg.control_every(),
            plant: Plant::new(cfg.robot().clone(), cfg.q0(), cfg.qd0()),
            controller,
            observer,
            reference: cfg.reference().clone(),
            disturbance: cfg.disturbance().clone(),
            tau_s: continuous(cfg.tau_s()),
            tau_u: continuous(cfg.tau_u()),
            state_link,
            input_link,
            state_kind: cfg.tau_s().packets().map_or("", |p| p.kind()),
            input_kind: cfg.tau_u().packets().map_or("", |p| p.kind()),
            torque_limit: cfg.torque_limit().map(<[f64]>::to_vec),
            input_delay: InputDelayFold::new(cfg.input_delay_bound()),
            position_funnel: cfg.position_funnel().to_vec(),
            same_funnel: (0..n)
                .map(|i| {
                    let bits = |f: &Funnel| [f.start, f.end, f.rate].map(f64::to_bits);
                    i > 0 && bits(&cfg.position_funnel()[i]) == bits(&cfg.position_funnel()[i - 1])
                })
                .collect(),
            sampled_observer: cfg.sampled_observer(),
            position_noise,
            velocity_noise,
            torque_noise,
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
                send: x0.clone(),
                x: x0,
                saturated: vec![false; n],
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
        self.clock.time(k as i64)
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
            dt: self.dt,
            saturated: self.torque_limit.as_ref().map(|_| &self.b.saturated[..]),
        }
    }

    /// The state direction's packet link, when packetised.
    pub fn state_link(&self) -> Option<&PacketLink> {
        self.state_link.as_ref()
    }

    /// The input direction's packet link, when packetised.
    pub fn input_link(&self) -> Option<&PacketLink> {
        self.input_link.as_ref()
    }

    /// The delays measured so far (as [`Outcome::delays`] at the end).
    pub fn delay_report(&self) -> DelayReport {
        let f = &self.input_delay;
        let clock = Clock::new(self.dt);
        let link = |l: &Option<PacketLink>, kind: &'static str| {
            l.as_ref().map(|l| {
                let h = l.histogram();
                let s = |ticks: u64| clock.time(ticks as i64);
                LinkReport {
                    kind,
                    counters: l.counters(),
                    p50: s(h.quantile(0.5)),
                    p90: s(h.quantile(0.9)),
                    p99: s(h.quantile(0.99)),
                    max: s(h.max()),
                }
            })
        };
        DelayReport {
            state: link(&self.state_link, self.state_kind),
            input: link(&self.input_link, self.input_kind),
            ..f.report(self.dt, |k| self.time_of(k))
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
            delays: self.delay_report(),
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
        let control_instant = k.is_multiple_of(self.control_every);
        let b = &mut self.b;
        b.k = k;
        b.t = t;
        // 1. The robot's state: stamped into the measurement history, or (packets) sent at a
        //    control instant with its noise, then the packets arrived by now received.
        ppc_control::copy_slice(&mut b.x[..n], self.plant.q());
        ppc_control::copy_slice(&mut b.x[n..], self.plant.qd());
        if let Some(link) = &mut self.state_link {
            if control_instant {
                ppc_control::copy_slice(&mut b.send, &b.x);
                if self.position_noise.is_active() {
                    self.position_noise.add_to(&mut b.send[..n]);
                }
                if self.velocity_noise.is_active() {
                    self.velocity_noise.add_to(&mut b.send[n..]);
                }
                if let Err(e) = link.send(k, &b.send) {
                    return Some(self.finish(
                        RunStatus::Diverged,
                        Some(format!("state link at t = {t}: {e} (a bug)")),
                    ));
                }
            }
            link.receive(k);
        } else if let Err(e) = self.measurements.push(t, &b.x) {
            return Some(self.finish(
                RunStatus::Diverged,
                Some(format!("measurement at t = {t}: {e}")),
            ));
        }
        // 2. Controller side: the delayed measurement, a control instant, the command.
        let stamp = match &self.state_link {
            Some(link) => {
                let stamp = link.stamp();
                b.tau_s = t - stamp;
                stamp
            }
            None => {
                b.tau_s = self.tau_s.at(t);
                t - b.tau_s
            }
        };
        let mut stop: Option<(RunStatus, Option<String>)> = None;
        if control_instant {
            match &self.state_link {
                // The newest measurement held, noise included (drawn when it was sent).
                Some(link) => ppc_control::copy_slice(&mut b.y, link.held()),
                None => {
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
                }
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
                UpdateStatus::StampTooOld { tau_s, max } => {
                    stop = Some((
                        RunStatus::LinkLost,
                        Some(format!(
                            "link lost at t = {t}: the newest measurement is {tau_s} s old, more than delay.state.max_age = {max} s"
                        )),
                    ));
                }
                other => {
                    stop = Some((
                        RunStatus::Diverged,
                        Some(format!("controller failure at t = {t}: {other}")),
                    ));
                }
            }
        }
        match &mut self.input_link {
            Some(link) => {
                if control_instant && let Err(e) = link.send(k, self.controller.command()) {
                    stop.get_or_insert((
                        RunStatus::Diverged,
                        Some(format!("input link at t = {t}: {e} (a bug)")),
                    ));
                }
            }
            None => {
                if let Err(e) = self.commands.push(t, self.controller.command()) {
                    stop.get_or_insert((
                        RunStatus::Diverged,
                        Some(format!("command at t = {t}: {e}")),
                    ));
                }
            }
        }
        // 3. Robot side: the delayed command (packets: the newest arrived, held), the
        //    observer, the applied torque.
        match &mut self.input_link {
            Some(link) => {
                link.receive(k);
                b.tau_u = t - link.stamp();
                ppc_control::copy_slice(&mut b.u_applied, link.held());
            }
            None => {
                b.tau_u = self.tau_u.at(t);
                if let Err(e) = self.commands.read_monotone(t - b.tau_u, &mut b.u_applied) {
                    return Some(self.finish(
                        RunStatus::Diverged,
                        Some(format!("command history at t = {t}: {e}")),
                    ));
                }
            }
        }
        self.input_delay.add(k, b.tau_u);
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
                        Some(format!("observer failure at t = {t}: {other}")),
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
        // The drives saturate what they apply (the observer then integrates the applied F).
        if let Some(limit) = &self.torque_limit {
            crate::plant::saturate(&mut b.f, &mut b.saturated, limit);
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
