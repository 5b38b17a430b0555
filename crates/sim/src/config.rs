//! Validation: a [`Scenario`] becomes a [`Config`] of typed, checked values, or a list of
//! [`Problem`]s, each naming the key, the value, why it is wrong and how to fix it.

use ppc_control::{
    ChenGain, ControlInput, Funnel, Interpolation, ModelBasedLaw, OnViolation, Ppc, PpcConfig,
    StaGains, StepStatus, TimeBase, VelocityLaw,
};
use std::collections::BTreeMap;
use std::path::Path;

use ppc_dynamics::{InertiaConvention, Model, ModelError, TwoLinkParams, builtin_names};

use crate::error::{Problem, ScenarioError};
use crate::load::Source;
use crate::scenario::*;
use crate::signals::{Delay, Sinusoids};

/// Default gains of the model-based yardsticks: `kp = 100`, `kd = 20` on every joint, i.e. a
/// critically damped error of natural frequency 10 rad/s under computed torque.
const DEFAULT_KP: f64 = 100.0;
const DEFAULT_KD: f64 = 20.0;

/// Most plant steps a run may take.
pub const MAX_STEPS: u64 = 1_000_000_000;
/// Most memory the delay histories of one run may take \[bytes\].
pub const MAX_HISTORY_BYTES: f64 = 256.0 * 1024.0 * 1024.0;
/// Most memory the recorded trajectory of one run may take \[bytes\].
pub const MAX_RECORD_BYTES: f64 = 2.0 * 1024.0 * 1024.0 * 1024.0;
/// Recorded columns per joint in `trajectory.csv`, and columns independent of joints.
pub const RECORD_COLUMNS: (usize, usize) = (14, 3);

/// The observer to build.
#[derive(Debug, Clone, PartialEq)]
pub enum ObserverConfig {
    /// No observer.
    None,
    /// The super-twisting observer with these gains.
    SuperTwisting(StaGains),
    /// Chen's observer with this gain.
    Chen(ChenGain),
}

/// The controller to build.
#[derive(Debug, Clone, PartialEq)]
pub enum ControllerConfig {
    /// The proposed PPC or Bechlioulis's baseline (a preset of the same law).
    Ppc(PpcConfig),
    /// PD + gravity or computed torque over the nominal model.
    ModelBased {
        /// Which law.
        law: ModelBasedLaw,
        /// Proportional gains.
        kp: Vec<f64>,
        /// Derivative gains.
        kd: Vec<f64>,
    },
}

/// Noise standard deviations per joint, and the seed.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseConfig {
    /// Seed of every stream.
    pub seed: u64,
    /// On the positions the controller receives \[rad\].
    pub position_std: Vec<f64>,
    /// On the velocities the controller receives \[rad/s\].
    pub velocity_std: Vec<f64>,
    /// Additive on the applied torque \[N m\].
    pub torque_std: Vec<f64>,
}

/// A validated scenario: every value typed and checked.
#[derive(Debug, Clone)]
pub struct Config {
    /// The resolved scenario (every optional key filled in): rerunning it gives the same run.
    pub scenario: Scenario,
    /// The true robot.
    pub robot: Model,
    /// The observer's nominal model.
    pub nominal: Model,
    /// `q(0)` (and the pre-history).
    pub q0: Vec<f64>,
    /// `qd(0)` (and the pre-history).
    pub qd0: Vec<f64>,
    /// `x_d(t)`.
    pub reference: Sinusoids,
    /// `d(t)`.
    pub disturbance: Sinusoids,
    /// `tau_s(t)`.
    pub tau_s: Delay,
    /// `tau_u(t)`.
    pub tau_u: Delay,
    /// The controller's parameters.
    pub controller: ControllerConfig,
    /// The position funnels `lambda_i1`: the prescribed performance, against which the true
    /// error is measured whatever the controller.
    pub position_funnel: Vec<Funnel>,
    /// The observer's parameters.
    pub observer: ObserverConfig,
    /// Whether the observer runs only at control instants (sampled).
    pub sampled_observer: bool,
    /// Noise.
    pub noise: NoiseConfig,
    /// Plant step \[s\].
    pub dt: f64,
    /// Number of plant steps: `t_end = steps dt`.
    pub steps: u64,
    /// The controller runs every this many plant steps.
    pub control_every: u64,
    /// Recording decimation.
    pub record_every: u64,
    /// Interpolation of the measurement history.
    pub state_interpolation: Interpolation,
    /// Interpolation of the command history.
    pub command_interpolation: Interpolation,
    /// Capacity (samples) of the measurement history.
    pub state_history: usize,
    /// Capacity (samples) of the command history.
    pub command_history: usize,
}

impl Config {
    /// Parses and validates a scenario source.
    pub fn load(source: &Source) -> Result<Config, ScenarioError> {
        let scenario = source.parse()?;
        Config::from_scenario(scenario, source)
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.q0.len()
    }

    /// The PPC parameters, if the controller is a PPC kind.
    pub fn ppc(&self) -> Option<&PpcConfig> {
        match &self.controller {
            ControllerConfig::Ppc(p) => Some(p),
            ControllerConfig::ModelBased { .. } => None,
        }
    }

    /// `t_end` \[s\].
    pub fn t_end(&self) -> f64 {
        self.scenario.sim.t_end
    }

    /// The controller period \[s\].
    pub fn control_period(&self) -> f64 {
        self.control_every as f64 * self.dt
    }

    /// Validates `scenario`; `source` locates keys in messages.
    pub fn from_scenario(mut scenario: Scenario, source: &Source) -> Result<Config, ScenarioError> {
        let mut v = Validator {
            problems: Vec::new(),
        };
        let s = &scenario;

        // Robot and nominal model. Without the robot's joint count the per-joint keys cannot
        // be checked: stop at the robot's problems.
        let models = v.models(&s.robot, &s.nominal, source.base_dir());
        let Some(n) = models.dof else {
            return Err(finish(v.problems, source));
        };
        let (robot, nominal) = (models.robot.clone(), models.nominal.clone());

        // Time grid.
        let sim = &s.sim;
        v.positive("sim.dt", sim.dt, "a plant step such as 1e-4");
        v.positive("sim.t_end", sim.t_end, "a duration such as 10");
        let mut steps = 0u64;
        let mut control_every = 1u64;
        if sim.dt > 0.0 && sim.dt.is_finite() && sim.t_end > 0.0 && sim.t_end.is_finite() {
            let ratio = sim.t_end / sim.dt;
            if ratio > MAX_STEPS as f64 {
                v.push(Problem::new("sim.t_end", sim.t_end, format!("needs {ratio:.3e} steps of dt = {}, more than the limit of {MAX_STEPS:e}", sim.dt))
                    .fix("shorten sim.t_end or enlarge sim.dt"));
            } else if let Some(k) = whole(ratio) {
                steps = k;
            } else {
                let lo = ratio.floor() * sim.dt;
                let hi = ratio.ceil() * sim.dt;
                v.push(
                    Problem::new(
                        "sim.t_end",
                        sim.t_end,
                        format!(
                            "is not a whole number of steps of dt = {} ({ratio:.3} steps)",
                            sim.dt
                        ),
                    )
                    .fix(format!("use t_end = {} or {}", fmt(lo), fmt(hi))),
                );
            }
            if let Some(cp) = sim.control_period {
                let r = cp / sim.dt;
                match whole(r) {
                    Some(k) if k >= 1 && cp.is_finite() => control_every = k,
                    _ => v.push(
                        Problem::new(
                            "sim.control_period",
                            cp,
                            format!("must be a whole multiple (>= 1) of sim.dt = {}", sim.dt),
                        )
                        .fix(format!(
                            "use {} or {}",
                            fmt(r.floor().max(1.0) * sim.dt),
                            fmt(r.ceil().max(1.0) * sim.dt)
                        )),
                    ),
                }
            }
        }
        if sim.record_every == 0 {
            v.push(
                Problem::new("sim.record_every", 0, "must be >= 1")
                    .fix("record_every = 1 records every step"),
            );
        }
        let t_end = steps as f64 * sim.dt;

        // Signals.
        let q0 = v.vector("initial.q", &s.initial.q, n);
        let qd0 = v.vector("initial.qd", &s.initial.qd, n);
        let reference = v.sinusoids("reference", &s.reference, n);
        let disturbance = v.sinusoids("disturbance", &s.disturbance, n);

        // Delays.
        let tau_s = v.delay("delay.state", &s.delay.state, t_end);
        let tau_u = v.delay("delay.input", &s.delay.input, t_end);
        if s.delay.state.bound.is_some() {
            v.push(Problem::new("delay.state.bound", s.delay.state.bound.unwrap_or(0.0), "is not a key: tau_s is known to the controller, only the input delay has a bound")
                .fix("remove it; put the input-delay bound in delay.input.bound"));
        }
        let bound = match (s.delay.input.bound, s.delay.input.kind) {
            (Some(b), _) => {
                v.nonnegative(
                    "delay.input.bound",
                    b,
                    "the known bound taubar_u of tau_u, e.g. 0.015",
                );
                b
            }
            (None, DelayKind::None) => 0.0,
            (None, _) => {
                v.push(Problem::new("delay.input.bound", "", "is missing: the controller needs a known bound taubar_u of the input delay")
                    .fix("add bound = 0.015 (the paper's) under [delay.input]"));
                0.0
            }
        };
        if let Some(tu) = tau_u
            && bound.is_finite()
        {
            let max_u = tu.max_over(0.0, t_end);
            if max_u > bound * (1.0 + 1e-12) {
                v.push(
                    Problem::new(
                        "delay.input.bound",
                        bound,
                        format!("is exceeded: tau_u reaches {} s in [0, t_end]", fmt(max_u)),
                    )
                    .fix(format!(
                        "raise delay.input.bound to at least {}",
                        fmt(max_u)
                    )),
                );
            }
        }

        // Controller.
        let c = &s.controller;
        let kp = v.vector("controller.k_position", &c.k_position, n);
        let kv = v.vector("controller.k_velocity", &c.k_velocity, n);
        for (key, gains) in [
            ("controller.k_position", &kp),
            ("controller.k_velocity", &kv),
        ] {
            for (i, &k) in gains.iter().enumerate() {
                if !(k > 0.0 && k.is_finite()) {
                    v.push(Problem::new(format!("{key}[{}]", i + 1), k, "must be finite and > 0").fix("use a positive gain (the paper: k_position = [2, 0.25], k_velocity = [25, 10])"));
                }
            }
        }
        let pf = v.funnel("controller.position_funnel", &c.position_funnel, n);
        let vf = v.funnel("controller.velocity_funnel", &c.velocity_funnel, n);
        if c.sign != 1.0 && c.sign != -1.0 {
            v.push(
                Problem::new("controller.sign", c.sign, "must be 1 or -1")
                    .fix("sign = 1 for any robot (M is positive definite)"),
            );
        }

        // Observer.
        let o = &s.observer;
        let observer = match o.kind {
            ObserverKind::None => ObserverConfig::None,
            ObserverKind::SuperTwisting => {
                for (key, x) in [
                    ("alpha1", o.alpha1),
                    ("alpha2", o.alpha2),
                    ("alpha3", o.alpha3),
                    ("alpha4", o.alpha4),
                    ("alpha5", o.alpha5),
                    ("beta", o.beta),
                ] {
                    v.positive(
                        &format!("observer.{key}"),
                        x,
                        "the paper's gains are alpha = (3, 1, 1, 1, 0.15), beta = 1.1",
                    );
                }
                ObserverConfig::SuperTwisting(StaGains {
                    alpha1: o.alpha1,
                    alpha2: o.alpha2,
                    alpha3: o.alpha3,
                    alpha4: o.alpha4,
                    alpha5: o.alpha5,
                    beta: o.beta,
                })
            }
            ObserverKind::Chen => {
                v.positive("observer.c", o.c, "a gain such as 5");
                match o.y {
                    ChenYSpec::Identity => ObserverConfig::Chen(ChenGain::Identity(o.c)),
                    ChenYSpec::LowerTriangular => {
                        if n != 2 {
                            v.push(
                                Problem::new(
                                    "observer.y",
                                    "\"lower_triangular\"",
                                    format!("needs 2 joints, the robot has {n}"),
                                )
                                .fix("use y = \"identity\""),
                            );
                        }
                        ObserverConfig::Chen(ChenGain::LowerTriangular(o.c))
                    }
                }
            }
        };

        // Sizes.
        let dt = sim.dt;
        let mut state_history = 2;
        let mut command_history = 2;
        if let (Some(ts), Some(tu)) = (tau_s, tau_u)
            && dt > 0.0
            && dt.is_finite()
        {
            let max_s = ts.max_over(0.0, t_end);
            state_history = ppc_control::DelayLine::capacity_for(max_s, dt);
            command_history = ppc_control::DelayLine::capacity_for(tu.max_over(0.0, t_end), dt);
            let integral =
                ppc_control::DelayLine::capacity_for(max_s + bound, dt * control_every as f64);
            let bytes = 8.0
                * (state_history as f64 * (1.0 + 2.0 * n as f64)
                    + (command_history + integral) as f64 * (1.0 + n as f64));
            if bytes > MAX_HISTORY_BYTES {
                v.push(Problem::new("sim.dt", dt, format!("with delays up to {} s the histories would need {:.0} MiB (limit {:.0} MiB)", fmt(max_s.max(bound)), bytes / 1048576.0, MAX_HISTORY_BYTES / 1048576.0))
                    .fix("enlarge sim.dt or shorten the delays"));
            }
            if sim.record_every > 0 {
                let rows = steps as f64 / sim.record_every as f64 + 2.0;
                let rb = rows * 8.0 * (RECORD_COLUMNS.0 * n + RECORD_COLUMNS.1) as f64;
                if rb > MAX_RECORD_BYTES {
                    v.push(
                        Problem::new(
                            "sim.record_every",
                            sim.record_every,
                            format!(
                                "records {rows:.3e} rows, {:.1} GiB (limit {:.0} GiB)",
                                rb / 1073741824.0,
                                MAX_RECORD_BYTES / 1073741824.0
                            ),
                        )
                        .fix(format!(
                            "raise sim.record_every to at least {}",
                            (rb / MAX_RECORD_BYTES * sim.record_every as f64).ceil()
                        )),
                    );
                }
            }
        }

        let ppc = PpcConfig {
            k_position: kp,
            k_velocity: kv,
            position_funnel: pf.clone(),
            velocity_funnel: vf,
            sign: c.sign,
            input_delay_bound: bound,
            reference_time: match c.reference_time.unwrap_or_default() {
                TimeBaseSpec::Stamp => TimeBase::Stamp,
                TimeBaseSpec::Current => TimeBase::Current,
            },
            funnel_time: TimeBase::Stamp,
            velocity_law: match c.velocity_law.unwrap_or_default() {
                VelocityLawSpec::Scaled => VelocityLaw::Scaled,
                VelocityLawSpec::Plain => VelocityLaw::Plain,
            },
            integral: c.integral.unwrap_or(true),
            on_violation: match c.on_violation {
                OnViolationSpec::Stop => OnViolation::Stop,
                OnViolationSpec::Clamp => OnViolation::Clamp,
            },
        };
        let controller = match c.kind {
            ControllerKind::Ppc => ControllerConfig::Ppc(ppc),
            ControllerKind::Bechlioulis => {
                ControllerConfig::Ppc(ppc.bechlioulis(match c.variant.unwrap_or_default() {
                    VariantSpec::B1 => VelocityLaw::Scaled,
                    VariantSpec::B2 => VelocityLaw::Plain,
                }))
            }
            ControllerKind::PdGravity | ControllerKind::ComputedTorque => {
                let kp = v.vector(
                    "controller.kp",
                    &c.kp.clone().unwrap_or_else(|| vec![DEFAULT_KP; n]),
                    n,
                );
                let kd = v.vector(
                    "controller.kd",
                    &c.kd.clone().unwrap_or_else(|| vec![DEFAULT_KD; n]),
                    n,
                );
                for (key, gains) in [("controller.kp", &kp), ("controller.kd", &kd)] {
                    for (i, &k) in gains.iter().enumerate() {
                        if !(k > 0.0 && k.is_finite()) {
                            v.push(Problem::new(
                                format!("{key}[{}]", i + 1),
                                k,
                                "must be finite and > 0",
                            ));
                        }
                    }
                }
                let law = if c.kind == ControllerKind::PdGravity {
                    ModelBasedLaw::PdGravity
                } else {
                    ModelBasedLaw::ComputedTorque
                };
                ControllerConfig::ModelBased { law, kp, kd }
            }
        };

        // Noise.
        let ns = &s.noise;
        let mut noise_std = |key: &str, p: &PerJoint| -> Vec<f64> {
            let x: Vec<f64> = match p {
                PerJoint::Scalar(x) => vec![*x; n],
                PerJoint::Vector(x) => v.vector(key, x, n),
            };
            for (i, &xi) in x.iter().enumerate() {
                if !(xi >= 0.0 && xi.is_finite()) {
                    v.push(
                        Problem::new(
                            format!("{key}[{}]", i + 1),
                            fmt(xi),
                            "must be finite and >= 0",
                        )
                        .fix("a standard deviation, e.g. 1e-3 (variance 1e-6)"),
                    );
                }
            }
            x
        };
        let noise = NoiseConfig {
            seed: ns.seed,
            position_std: noise_std("noise.position_std", &ns.position_std),
            velocity_std: noise_std("noise.velocity_std", &ns.velocity_std),
            torque_std: noise_std("noise.torque_std", &ns.torque_std),
        };
        if sim.sampled_observer && control_every == 1 && sim.control_period.is_none() {
            v.push(
                Problem::new(
                    "sim.sampled_observer",
                    "true",
                    "has no effect without sim.control_period",
                )
                .fix("set sim.control_period, e.g. 0.002"),
            );
        }

        let interp = |i: InterpolationSpec| match i {
            InterpolationSpec::Linear => Interpolation::Linear,
            InterpolationSpec::Zoh => Interpolation::ZeroOrderHold,
        };
        let record_every = sim.record_every;
        let (state_interpolation, command_interpolation) = (
            interp(sim.state_interpolation),
            interp(sim.command_interpolation),
        );
        let mut problems = v.problems;
        if let (true, Some(ts), Some(robot), Some(nominal)) =
            (problems.is_empty(), tau_s, robot, nominal)
        {
            // Condition (9): the normalised errors must start inside the funnel.
            if let ControllerConfig::Ppc(ppc) = &controller {
                problems.extend(initial_condition(ppc, ts, &q0, &qd0, &reference));
            }
            if problems.is_empty() {
                let sampled_observer = scenario.sim.sampled_observer;
                resolve_models(&mut scenario, &models);
                scenario.sim.control_period = Some(control_every as f64 * dt);
                scenario.delay.input.bound = Some(bound);
                // Resolve the kind-specific keys: fill those the kind uses, drop the others
                // (a file written for one kind can be rerun as another with --set).
                let cs = &mut scenario.controller;
                let is_ppc = cs.kind == ControllerKind::Ppc;
                let reference_time = cs.reference_time.unwrap_or_default();
                let velocity_law = cs.velocity_law.unwrap_or_default();
                cs.reference_time = is_ppc.then_some(reference_time);
                cs.velocity_law = is_ppc.then_some(velocity_law);
                cs.integral = is_ppc.then_some(cs.integral.unwrap_or(true));
                let variant = cs.variant.unwrap_or_default();
                cs.variant = (cs.kind == ControllerKind::Bechlioulis).then_some(variant);
                match &controller {
                    ControllerConfig::ModelBased { kp, kd, .. } => {
                        cs.kp = Some(kp.clone());
                        cs.kd = Some(kd.clone());
                    }
                    ControllerConfig::Ppc(_) => {
                        cs.kp = None;
                        cs.kd = None;
                    }
                }
                return Ok(Config {
                    scenario,
                    robot,
                    nominal,
                    q0,
                    qd0,
                    reference,
                    disturbance,
                    tau_s: ts,
                    tau_u: tau_u.unwrap_or(Delay::None),
                    controller,
                    position_funnel: pf,
                    observer,
                    sampled_observer,
                    noise,
                    dt,
                    steps,
                    control_every,
                    record_every,
                    state_interpolation,
                    command_interpolation,
                    state_history,
                    command_history,
                });
            }
        }
        Err(finish(problems, source))
    }
}

/// Writes the models' resolved keys into the scenario: the robot's kind, absolute URDF paths
/// (the resolved scenario reruns from any directory, e.g. a run's output directory), and for
/// the closed-form arm its parameters with their defaults filled in.
fn resolve_models(scenario: &mut Scenario, models: &Models) {
    let r = &mut scenario.robot;
    if let Some(kind) = models.robot_kind {
        r.kind = Some(kind.name().to_string());
        if kind == RobotKind::TwoLink {
            r.inertia = Some(r.inertia.unwrap_or_default());
            r.mass.get_or_insert_with(|| TWO_LINK_MASS.to_vec());
            r.length.get_or_insert_with(|| TWO_LINK_LENGTH.to_vec());
            r.link_inertia
                .get_or_insert_with(|| TWO_LINK_INERTIA.to_vec());
        }
    }
    if models.robot_urdf.is_some() {
        r.urdf.clone_from(&models.robot_urdf);
    }
    let n = &mut scenario.nominal;
    if let Some(kind) = models.nominal_kind {
        n.kind = Some(kind.name().to_string());
    }
    if models.nominal_urdf.is_some() {
        n.urdf.clone_from(&models.nominal_urdf);
    }
}

fn finish(mut problems: Vec<Problem>, source: &Source) -> ScenarioError {
    for p in &mut problems {
        if p.location.is_none() {
            p.location = source.locate(&p.key);
        }
    }
    ScenarioError::Invalid {
        file: source.name.clone(),
        problems,
    }
}

/// Condition (9): evaluates the controller's first step from the pre-history and reports a
/// normalised error outside `(-1, 1)`.
fn initial_condition(
    c: &PpcConfig,
    tau_s: Delay,
    q0: &[f64],
    qd0: &[f64],
    reference: &Sinusoids,
) -> Vec<Problem> {
    // One step at t = 0: the history needs to serve tau_s(0) only.
    let mut ppc = match Ppc::new(c.clone(), tau_s.at(0.0), 1.0) {
        Ok(p) => p,
        Err(e) => {
            return e
                .errors()
                .iter()
                .map(|e| Problem::new(format!("controller.{}", e.path), e.value, e.why))
                .collect();
        }
    };
    let n = q0.len();
    let stamp = -tau_s.at(0.0);
    let tr = ppc.reference_time(0.0, stamp);
    let (mut r, mut rd, mut rdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    reference.derivatives(tr, &mut r, &mut rd, &mut rdd);
    let mut u = vec![0.0; n];
    let input = ControlInput {
        t: 0.0,
        stamp,
        q: q0,
        qd: qd0,
        q_ref: &r,
        qd_ref: &rd,
        qdd_ref: &rdd,
    };
    match ppc.step(&input, &mut u) {
        StepStatus::FunnelLeft(viol) => {
            let i = viol.joint;
            let d = ppc.diagnostics();
            let j = i + 1;
            let (l1, l2) = (
                c.position_funnel[i].value(stamp),
                c.velocity_funnel[i].value(stamp),
            );
            let p = match viol.stage {
                ppc_control::Stage::Position => {
                    let e = (q0[i] - r[i]).abs();
                    Problem::new(format!("initial.q[{j}]"), q0[i], format!(
                        "starts outside the position funnel (condition 9): |q_{j}(0) - q_ref_{j}({})| = {} >= lambda_{j}1({}) = {} (z_{j}1 = {})",
                        fmt(tr), fmt(e), fmt(stamp), fmt(l1), fmt(viol.value)))
                    .fix(format!("start closer to the reference, or raise controller.position_funnel.start so that lambda_{j}1({}) > {}", fmt(stamp), fmt(e)))
                }
                ppc_control::Stage::Velocity => {
                    let ev = d.velocity_error[i];
                    Problem::new(format!("initial.qd[{j}]"), qd0[i], format!(
                        "starts outside the velocity funnel (condition 9): |qd_{j}(0) - mu_{j}(0)| = {} >= lambda_{j}2({}) = {} (sigma_{j} = {})",
                        fmt(ev.abs()), fmt(stamp), fmt(l2), fmt(viol.value)))
                    .fix(format!("raise controller.velocity_funnel.start so that lambda_{j}2({}) > {}, or lower controller.k_position[{j}]", fmt(stamp), fmt(ev.abs())))
                }
            };
            vec![p]
        }
        StepStatus::Ok | StepStatus::Clamped(_) => Vec::new(),
        other => vec![Problem::new(
            "initial",
            "",
            format!("the first controller step failed: {other:?}"),
        )],
    }
}

/// Shortest round-trip formatting of a number (`0.1`, not `0.10000000000000001`).
pub(crate) fn fmt(x: f64) -> String {
    if x == 0.0 {
        "0".to_string()
    } else if x.abs() >= 1e-3 && x.abs() < 1e6 {
        format!("{}", (x * 1e12).round() / 1e12)
    } else {
        format!("{x:e}")
    }
}

/// `Some(k)` if `x` is within `1e-9` relative of the whole number `k`.
fn whole(x: f64) -> Option<u64> {
    let k = x.round();
    (x.is_finite() && k >= 0.0 && (x - k).abs() <= 1e-9 * k.max(1.0)).then_some(k as u64)
}

struct Validator {
    problems: Vec<Problem>,
}

impl Validator {
    fn push(&mut self, p: Problem) {
        self.problems.push(p);
    }

    fn positive(&mut self, key: &str, x: f64, example: &str) {
        if !(x > 0.0 && x.is_finite()) {
            self.push(
                Problem::new(key, fmt(x), "must be a finite number > 0")
                    .fix(format!("use {example}")),
            );
        }
    }

    fn nonnegative(&mut self, key: &str, x: f64, example: &str) {
        if !(x >= 0.0 && x.is_finite()) {
            self.push(
                Problem::new(key, fmt(x), "must be a finite number >= 0")
                    .fix(format!("use {example}")),
            );
        }
    }

    fn finite(&mut self, key: &str, x: f64) {
        if !x.is_finite() {
            self.push(Problem::new(key, x, "must be finite"));
        }
    }

    /// A per-joint vector of length `n` with finite entries (a copy, zero-padded on error).
    fn vector(&mut self, key: &str, x: &[f64], n: usize) -> Vec<f64> {
        if x.len() != n {
            self.push(
                Problem::new(
                    key,
                    format!("{x:?}"),
                    format!("has {} entries but the robot has {n} joints", x.len()),
                )
                .fix(format!("give one value per joint ({n})")),
            );
        }
        for (i, &xi) in x.iter().enumerate() {
            self.finite(&format!("{key}[{}]", i + 1), xi);
        }
        let mut v = x.to_vec();
        v.resize(n, 0.0);
        v
    }

    fn sinusoids(&mut self, key: &str, s: &SinusoidSpec, n: usize) -> Sinusoids {
        let amplitude = self.vector(&format!("{key}.amplitude"), &s.amplitude, n);
        let f = self.vector(&format!("{key}.frequency_hz"), &s.frequency_hz, n);
        for (i, &fi) in f.iter().enumerate() {
            if fi < 0.0 {
                self.push(
                    Problem::new(format!("{key}.frequency_hz[{}]", i + 1), fi, "must be >= 0")
                        .fix("use a non-negative frequency; a negative one is a phase shift of pi"),
                );
            }
        }
        let phase = self.vector(&format!("{key}.phase"), &s.phase, n);
        let offset = self.vector(&format!("{key}.offset"), &s.offset, n);
        Sinusoids::new(amplitude, f, phase, offset)
    }

    fn funnel(&mut self, key: &str, f: &FunnelSpec, n: usize) -> Vec<Funnel> {
        let mut out = Vec::with_capacity(n);
        for (part, p) in [("start", &f.start), ("end", &f.end), ("rate", &f.rate)] {
            if let PerJoint::Vector(v) = p
                && v.len() != n
            {
                self.push(
                    Problem::new(
                        format!("{key}.{part}"),
                        format!("{v:?}"),
                        format!("has {} entries but the robot has {n} joints", v.len()),
                    )
                    .fix("give one number for all joints, or one per joint"),
                );
            }
        }
        for i in 0..n {
            let (start, end, rate) = (
                f.start.get(i).unwrap_or(f64::NAN),
                f.end.get(i).unwrap_or(f64::NAN),
                f.rate.get(i).unwrap_or(f64::NAN),
            );
            let j = if n > 1
                && matches!(
                    (&f.start, &f.end, &f.rate),
                    (
                        PerJoint::Scalar(_),
                        PerJoint::Scalar(_),
                        PerJoint::Scalar(_)
                    )
                ) {
                None
            } else {
                Some(i + 1)
            };
            let k = |part: &str| match j {
                Some(j) => format!("{key}.{part}[{j}]"),
                None => format!("{key}.{part}"),
            };
            if j.is_some() || i == 0 {
                if !(end > 0.0 && end.is_finite()) {
                    self.push(
                        Problem::new(
                            k("end"),
                            fmt(end),
                            "must be finite and > 0 (the steady-state bound)",
                        )
                        .fix("use e.g. end = 0.05"),
                    );
                }
                if !(rate > 0.0 && rate.is_finite()) {
                    self.push(
                        Problem::new(
                            k("rate"),
                            fmt(rate),
                            "must be finite and > 0 (the convergence rate)",
                        )
                        .fix("use e.g. rate = 3"),
                    );
                }
                if !start.is_finite() || start < end {
                    self.push(
                        Problem::new(
                            k("start"),
                            fmt(start),
                            format!("must be finite and >= end = {}", fmt(end)),
                        )
                        .fix("the funnel starts wide and shrinks: start >= end"),
                    );
                }
            }
            out.push(Funnel { start, end, rate });
        }
        out
    }

    fn delay(&mut self, key: &str, d: &DelaySpec, t_end: f64) -> Option<Delay> {
        let before = self.problems.len();
        let only_sine = |this: &mut Self, name: &str, x: Option<f64>| {
            if x.is_some() {
                this.push(
                    Problem::new(
                        format!("{key}.{name}"),
                        x.unwrap_or(0.0),
                        format!(
                            "is only used with kind = \"sine\" (kind is \"{}\")",
                            kind_name(d.kind)
                        ),
                    )
                    .fix(format!("remove it, or set {key}.kind = \"sine\"")),
                );
            }
        };
        let delay = match d.kind {
            DelayKind::None => {
                if d.offset.is_some() {
                    self.push(
                        Problem::new(
                            format!("{key}.offset"),
                            d.offset.unwrap_or(0.0),
                            "is not used with kind = \"none\"",
                        )
                        .fix(format!("remove it, or set {key}.kind = \"constant\"")),
                    );
                }
                only_sine(self, "amplitude", d.amplitude);
                only_sine(self, "frequency_hz", d.frequency_hz);
                only_sine(self, "phase", d.phase);
                Delay::None
            }
            DelayKind::Constant => {
                only_sine(self, "amplitude", d.amplitude);
                only_sine(self, "frequency_hz", d.frequency_hz);
                only_sine(self, "phase", d.phase);
                match d.offset {
                    Some(x) => {
                        self.nonnegative(
                            &format!("{key}.offset"),
                            x,
                            "a delay in seconds, e.g. 0.008",
                        );
                        Delay::Constant(x)
                    }
                    None => {
                        self.push(
                            Problem::new(
                                format!("{key}.offset"),
                                "",
                                "is missing: a constant delay needs its value",
                            )
                            .fix(format!("add offset = 0.008 under [{key}]")),
                        );
                        Delay::Constant(0.0)
                    }
                }
            }
            DelayKind::Sine => {
                let get = |x: Option<f64>| x.unwrap_or(0.0);
                if d.amplitude.is_none() || d.frequency_hz.is_none() {
                    self.push(Problem::new(key, "", "a sine delay needs offset, amplitude and frequency_hz (phase defaults to 0)").fix("e.g. offset = 0.004, amplitude = 0.004, frequency_hz = 0.5"));
                }
                let (offset, amplitude, frequency_hz, phase) = (
                    get(d.offset),
                    get(d.amplitude),
                    get(d.frequency_hz),
                    get(d.phase),
                );
                self.finite(&format!("{key}.offset"), offset);
                self.finite(&format!("{key}.amplitude"), amplitude);
                self.nonnegative(
                    &format!("{key}.frequency_hz"),
                    frequency_hz,
                    "a frequency in Hz",
                );
                self.finite(&format!("{key}.phase"), phase);
                Delay::Sine {
                    offset,
                    amplitude,
                    frequency_hz,
                    phase,
                }
            }
        };
        if self.problems.len() > before {
            return None;
        }
        let rate = delay.max_rate();
        if rate >= 1.0 {
            self.push(Problem::new(format!("{key}.amplitude"), d.amplitude.unwrap_or(0.0), format!("makes |tau'| reach 2 pi f |amplitude| = {} >= 1: the delayed time would run backwards (Assumption 1)", fmt(rate)))
                .fix("lower the amplitude or the frequency so that 2 pi f |amplitude| < 1"));
        }
        let min = delay.min_value();
        if min < 0.0 {
            self.push(
                Problem::new(
                    format!("{key}.offset"),
                    d.offset.unwrap_or(0.0),
                    format!("lets the delay go negative (min tau = {})", fmt(min)),
                )
                .fix("use offset >= |amplitude|"),
            );
        }
        let _ = t_end;
        (self.problems.len() == before).then_some(delay)
    }

    /// The kind of model a `[robot]` or `[nominal]` table names (`kind`, `urdf`).
    fn kind(&mut self, table: &str, kind: Option<&str>, urdf: Option<&str>) -> Option<RobotKind> {
        let k = match kind {
            None if urdf.is_some() => RobotKind::Urdf,
            None | Some("two_link") => RobotKind::TwoLink,
            Some("urdf") => RobotKind::Urdf,
            Some(name) => match builtin_names().into_iter().find(|b| *b == name) {
                Some(b) => RobotKind::Builtin(b),
                None => {
                    self.push(
                        Problem::new(format!("{table}.kind"), format!("\"{name}\""), "is not a known robot")
                            .fix(format!(
                                "use one of: {} (built in; two_link is the paper's arm in closed form), or kind = \"urdf\" with urdf = \"path/to/robot.urdf\"",
                                builtin_names().join(", ")
                            )),
                    );
                    return None;
                }
            },
        };
        match (k, urdf) {
            (RobotKind::Urdf, None) => {
                self.push(
                    Problem::new(
                        format!("{table}.urdf"),
                        "",
                        "is missing: kind = \"urdf\" needs the URDF file",
                    )
                    .fix(format!(
                        "add urdf = \"path/to/robot.urdf\" (relative to the scenario file) under [{table}], or name a built-in robot: {}",
                        builtin_names().join(", ")
                    )),
                );
                None
            }
            (RobotKind::Urdf, Some(_)) | (_, None) => Some(k),
            (_, Some(path)) => {
                self.push(
                    Problem::new(
                        format!("{table}.urdf"),
                        format!("\"{path}\""),
                        format!(
                            "is only used with kind = \"urdf\" (kind is \"{}\")",
                            k.name()
                        ),
                    )
                    .fix(format!("remove it, or set {table}.kind = \"urdf\"")),
                );
                None
            }
        }
    }

    /// Rejects the closed-form arm's parameters on a table whose model is a URDF chain.
    fn no_two_link_keys(&mut self, table: &str, kind: RobotKind, given: [(&str, bool); 4]) {
        for (key, present) in given {
            if present {
                self.push(
                    Problem::new(
                        format!("{table}.{key}"),
                        "",
                        format!(
                            "is a parameter of the closed-form two-link arm (kind = \"two_link\"); the {table} model is the URDF robot \"{}\", whose masses, lengths and inertias come from its URDF",
                            kind.name()
                        ),
                    )
                    .fix(format!(
                        "remove it; to change a link's mass use {table}.mass_scale = {{ <link name> = factor }}, or give another URDF"
                    )),
                );
            }
        }
    }

    /// Loads a built-in or URDF-file chain; for a file, also its absolute path.
    fn chain(
        &mut self,
        table: &str,
        kind: RobotKind,
        urdf: Option<&str>,
        base: &Path,
    ) -> Option<(Model, Option<String>)> {
        let loaded = match (kind, urdf) {
            (RobotKind::Builtin(name), _) => Model::builtin(name).map(|m| (m, None)),
            (RobotKind::Urdf, Some(file)) => {
                let path = base.join(file);
                let path = path
                    .canonicalize()
                    .or_else(|_| std::path::absolute(&path))
                    .unwrap_or(path);
                Model::from_urdf_file(&path).map(|m| (m, Some(path.display().to_string())))
            }
            _ => return None,
        };
        match loaded {
            Ok(m) => Some(m),
            Err(e) => {
                let key = match kind {
                    RobotKind::Urdf => format!("{table}.urdf"),
                    _ => format!("{table}.kind"),
                };
                let value = format!("\"{}\"", urdf.unwrap_or(kind.name()));
                let mut p = Problem::new(key, value, format!("cannot be loaded: {e}"));
                if matches!(e, ModelError::Io { .. }) {
                    let dir = std::path::absolute(base).unwrap_or_else(|_| base.to_path_buf());
                    p = p.fix(format!(
                        "a relative path is relative to the scenario file's directory, {}",
                        dir.display()
                    ));
                }
                self.push(p);
                None
            }
        }
    }

    /// Sets a chain's gravity to `(0, 0, -g)` (the closed-form arm has its `g` already).
    fn gravity(&mut self, table: &str, model: Model, g: f64) -> Option<Model> {
        if model.two_link_params().is_some() {
            return Some(model);
        }
        if !g.is_finite() {
            self.finite(&format!("{table}.g"), g);
            return None;
        }
        match model.with_gravity([0.0, 0.0, -g]) {
            Ok(m) => Some(m),
            Err(e) => {
                self.push(Problem::new(format!("{table}.g"), fmt(g), e.to_string()));
                None
            }
        }
    }

    /// Applies `mass_scale` (in link-name order). `origin` says whose table it is.
    fn mass_scale(
        &mut self,
        table: &str,
        mut model: Model,
        scale: Option<&BTreeMap<String, f64>>,
        origin: ScaleOrigin,
    ) -> Option<Model> {
        let before = self.problems.len();
        for (link, &factor) in scale.into_iter().flatten() {
            let key = format!("{table}.mass_scale.{link}");
            if !(factor > 0.0 && factor.is_finite()) {
                if origin == ScaleOrigin::Own {
                    self.push(
                        Problem::new(key, fmt(factor), "must be a finite factor > 0")
                            .fix("e.g. 1.5 for a link 50 % heavier than its model"),
                    );
                }
                continue;
            }
            match model.clone().with_mass_scale(link, factor) {
                Ok(m) => model = m,
                Err(e) => match origin {
                    ScaleOrigin::Own => self.push(
                        Problem::new(key, fmt(factor), e.to_string())
                            .fix("use one of the movable links listed (URDF link names)"),
                    ),
                    ScaleOrigin::CopiedOtherModel => self.push(
                        Problem::new(
                            "nominal.mass_scale",
                            "",
                            format!("is omitted, so robot.mass_scale is copied, but {e}"),
                        )
                        .fix("give nominal.mass_scale explicitly ({} for none)"),
                    ),
                    ScaleOrigin::CopiedSameModel => {}
                },
            }
        }
        (self.problems.len() == before).then_some(model)
    }

    /// The true robot and the nominal model (SPEC 6 for the two-link arm; URDF chains).
    fn models(&mut self, r: &RobotSpec, n: &NominalSpec, base: &Path) -> Models {
        let mut out = Models::default();
        let Some(kind) = self.kind("robot", r.kind.as_deref(), r.urdf.as_deref()) else {
            return out;
        };
        out.robot_kind = Some(kind);
        let robot_base = if kind == RobotKind::TwoLink {
            out.dof = Some(2);
            self.two_link(
                "robot",
                r.g,
                r.inertia.unwrap_or_default(),
                r.mass.as_deref().unwrap_or(&TWO_LINK_MASS),
                r.length.as_deref().unwrap_or(&TWO_LINK_LENGTH),
                r.link_inertia.as_deref().unwrap_or(&TWO_LINK_INERTIA),
            )
        } else {
            self.no_two_link_keys(
                "robot",
                kind,
                [
                    ("inertia", r.inertia.is_some()),
                    ("mass", r.mass.is_some()),
                    ("length", r.length.is_some()),
                    ("link_inertia", r.link_inertia.is_some()),
                ],
            );
            let Some((m, path)) = self.chain("robot", kind, r.urdf.as_deref(), base) else {
                return out;
            };
            out.dof = Some(m.dof());
            out.robot_urdf = path;
            Some(m)
        };
        out.robot = robot_base
            .clone()
            .and_then(|m| self.gravity("robot", m, r.g))
            .and_then(|m| self.mass_scale("robot", m, r.mass_scale.as_ref(), ScaleOrigin::Own));

        // The nominal model: another one if nominal.kind / nominal.urdf say so, else the robot's.
        let other = n.kind.is_some() || n.urdf.is_some();
        let nominal_kind = if other {
            match self.kind("nominal", n.kind.as_deref(), n.urdf.as_deref()) {
                Some(k) => k,
                None => return out,
            }
        } else {
            kind
        };
        out.nominal_kind = other.then_some(nominal_kind);
        let g = n.g.unwrap_or(r.g);
        let (scale, origin) = match (&n.mass_scale, other) {
            (Some(s), _) => (Some(s), ScaleOrigin::Own),
            (None, false) => (r.mass_scale.as_ref(), ScaleOrigin::CopiedSameModel),
            (None, true) => (r.mass_scale.as_ref(), ScaleOrigin::CopiedOtherModel),
        };
        let nominal_base = if nominal_kind == RobotKind::TwoLink {
            // Omitted parameters copy the robot's (the paper's if the robot is a URDF chain).
            self.two_link(
                "nominal",
                g,
                n.inertia.or(r.inertia).unwrap_or_default(),
                n.mass
                    .as_deref()
                    .or(r.mass.as_deref())
                    .unwrap_or(&TWO_LINK_MASS),
                n.length
                    .as_deref()
                    .or(r.length.as_deref())
                    .unwrap_or(&TWO_LINK_LENGTH),
                n.link_inertia
                    .as_deref()
                    .or(r.link_inertia.as_deref())
                    .unwrap_or(&TWO_LINK_INERTIA),
            )
        } else {
            self.no_two_link_keys(
                "nominal",
                nominal_kind,
                [
                    ("inertia", n.inertia.is_some()),
                    ("mass", n.mass.is_some()),
                    ("length", n.length.is_some()),
                    ("link_inertia", n.link_inertia.is_some()),
                ],
            );
            if other {
                self.chain("nominal", nominal_kind, n.urdf.as_deref(), base)
                    .map(|(m, path)| {
                        out.nominal_urdf = path;
                        m
                    })
            } else {
                robot_base
            }
        };
        out.nominal = nominal_base
            .and_then(|m| self.gravity("nominal", m, g))
            .and_then(|m| self.mass_scale("nominal", m, scale, origin));
        if let (Some(robot), Some(nominal)) = (&out.robot, &out.nominal)
            && robot.dof() != nominal.dof()
        {
            let (key, value) = match &n.urdf {
                Some(u) => ("nominal.urdf", format!("\"{u}\"")),
                None => ("nominal.kind", format!("\"{}\"", nominal_kind.name())),
            };
            self.push(
                Problem::new(
                    key,
                    value,
                    format!(
                        "the nominal model `{}` has {} joints but the robot `{}` has {}",
                        nominal.name(),
                        nominal.dof(),
                        robot.name(),
                        robot.dof()
                    ),
                )
                .fix("name a model of the same robot, or omit nominal.kind and nominal.urdf to copy the robot"),
            );
            out.nominal = None;
        }
        out
    }

    fn two_link(
        &mut self,
        table: &str,
        g: f64,
        inertia: InertiaSpec,
        mass: &[f64],
        length: &[f64],
        link_inertia: &[f64],
    ) -> Option<Model> {
        let before = self.problems.len();
        self.finite(&format!("{table}.g"), g);
        for (key, x) in [
            ("mass", mass),
            ("length", length),
            ("link_inertia", link_inertia),
        ] {
            if x.len() != 2 {
                self.push(Problem::new(
                    format!("{table}.{key}"),
                    format!("{x:?}"),
                    format!("has {} entries; the two-link arm needs 2", x.len()),
                ));
                continue;
            }
            for (i, &xi) in x.iter().enumerate() {
                if !(xi > 0.0 && xi.is_finite()) {
                    self.push(Problem::new(
                        format!("{table}.{key}[{}]", i + 1),
                        fmt(xi),
                        "must be finite and > 0",
                    ));
                }
            }
        }
        if self.problems.len() > before {
            return None;
        }
        let p = TwoLinkParams {
            m1: mass[0],
            m2: mass[1],
            l1: length[0],
            l2: length[1],
            i1: link_inertia[0],
            i2: link_inertia[1],
            g,
            inertia: match inertia {
                InertiaSpec::Standard => InertiaConvention::Standard,
                InertiaSpec::Literal => InertiaConvention::Literal,
            },
        };
        match Model::two_link(p) {
            Ok(m) => Some(m),
            Err(e) => {
                self.push(Problem::new(table, "", e.to_string()));
                None
            }
        }
    }
}

/// The model a `[robot]` or `[nominal]` table names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum RobotKind {
    /// The paper's arm in closed form.
    TwoLink,
    /// A built-in URDF robot (`ppc_dynamics::builtin_names`).
    Builtin(&'static str),
    /// A URDF file.
    Urdf,
}

impl RobotKind {
    fn name(self) -> &'static str {
        match self {
            RobotKind::TwoLink => "two_link",
            RobotKind::Builtin(name) => name,
            RobotKind::Urdf => "urdf",
        }
    }
}

/// Whose `mass_scale` a model gets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ScaleOrigin {
    /// The table's own.
    Own,
    /// The robot's, copied into a nominal model that is the robot's (its errors are reported
    /// once, for the robot).
    CopiedSameModel,
    /// The robot's, copied into another nominal model.
    CopiedOtherModel,
}

/// What [`Validator::models`] found.
#[derive(Debug, Default)]
struct Models {
    robot: Option<Model>,
    nominal: Option<Model>,
    /// Joints of the robot, when known (also when its parameters are bad).
    dof: Option<usize>,
    robot_kind: Option<RobotKind>,
    /// `Some` when `[nominal]` names its own model.
    nominal_kind: Option<RobotKind>,
    /// Absolute paths of the URDF files loaded.
    robot_urdf: Option<String>,
    nominal_urdf: Option<String>,
}

fn kind_name(k: DelayKind) -> &'static str {
    match k {
        DelayKind::None => "none",
        DelayKind::Constant => "constant",
        DelayKind::Sine => "sine",
    }
}
