//! Validation: a [`Scenario`] becomes a [`Config`] of typed, checked values, or a list of
//! [`Problem`]s, each naming the key, the value, why it is wrong and how to fix it.
//!
//! One validator per table (`models`: `[robot]`/`[nominal]`; `drives`: `robot.torque_limit`;
//! `grid`: `[sim]`; `signals`: `[initial]`, `[reference]`, `[disturbance]`; `delays`: the
//! continuous models, and the packetised ones with their dry run; `controller`; `observer`;
//! `noise`), then the cross-table checks: sizes (memory, disk, packet buffers), the mass matrix
//! at `q(0)`, condition (9).

use ppc_control::{
    ControllerComponent, ControllerComponentConfig, Funnel, Interpolation, LawConfig, LawFactory,
    ObserverComponent, ObserverComponentConfig, PpcConfig, UserLaw,
};

use ppc_dynamics::Model;

use crate::error::{Problem, ScenarioError};
use crate::load::Source;
use crate::scenario::*;
use crate::signals::{DelayModel, Sinusoids};

mod check;
mod controller;
mod delays;
mod drives;
mod grid;
mod initial;
pub mod limits;
mod models;
mod mujoco;
mod noise;
mod observer;
mod signals;
mod sizes;

pub use check::{MAX_ECHO, bounded, fmt, list};
pub use limits::*;
pub use mujoco::{ENABLE as ENABLE_MUJOCO, MujocoRobot};
pub use sizes::{trajectory_bytes, trajectory_rows};

use check::Validator;

/// Default gains of the model-based yardsticks: `kp = 100`, `kd = 20` on every joint, i.e. a
/// critically damped error of natural frequency 10 rad/s under computed torque.
const DEFAULT_KP: f64 = 100.0;
const DEFAULT_KD: f64 = 20.0;

/// Accepted relative deviation of a simulated observer update from its period (rounding of
/// `t = k dt` only).
pub const OBSERVER_PERIOD_TOLERANCE: f64 = 1e-6;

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

/// A validated scenario: every value typed and checked, read through accessors (a front end
/// cannot build an invalid one). The controller and the observer are held as the
/// configurations of their components, which every front end (the simulator, the networked
/// controller and robot, the bindings) configures the same way.
#[derive(Debug, Clone)]
pub struct Config {
    scenario: Scenario,
    robot: Model,
    nominal: Model,
    mujoco: Option<MujocoRobot>,
    q0: Vec<f64>,
    qd0: Vec<f64>,
    disturbance: Sinusoids,
    tau_s: DelayModel,
    tau_u: DelayModel,
    input_delay_bound: f64,
    torque_limit: Option<Vec<f64>>,
    controller: ControllerComponentConfig,
    observer: ObserverComponentConfig,
    position_funnel: Vec<Funnel>,
    velocity_funnel: Vec<Funnel>,
    sampled_observer: bool,
    noise: NoiseConfig,
    dt: f64,
    steps: u64,
    control_every: u64,
    record_every: u64,
    state_interpolation: Interpolation,
    command_interpolation: Interpolation,
    state_history: usize,
    command_history: usize,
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

    /// The resolved scenario (every optional key filled in): rerunning it gives the same run.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The scenario's name.
    pub fn name(&self) -> &str {
        &self.scenario.name
    }

    /// The true robot: the model our plant integrates. For a MuJoCo robot
    /// (`robot.kind = "mujoco"`), whose plant is the MJCF file ([`Config::mujoco`]), it is
    /// the nominal model.
    pub fn robot(&self) -> &Model {
        &self.robot
    }

    /// The MuJoCo robot (`robot.kind = "mujoco"`): the checked MJCF file and its engine;
    /// `None` for our own plant.
    pub fn mujoco(&self) -> Option<&MujocoRobot> {
        self.mujoco.as_ref()
    }

    /// The engine of a plant other than ours (MuJoCo's name, version and integrator), for
    /// `metrics.json`'s `engine`; `None` for ppc's RK4 plant.
    pub fn engine(&self) -> Option<&crate::plant::EngineInfo> {
        self.mujoco.as_ref().map(|m| &m.engine)
    }

    /// The nominal model (the observer's and the model-based controllers').
    pub fn nominal(&self) -> &Model {
        &self.nominal
    }

    /// `q(0)`, also the pre-history.
    pub fn q0(&self) -> &[f64] {
        &self.q0
    }

    /// `qd(0)`, also the pre-history.
    pub fn qd0(&self) -> &[f64] {
        &self.qd0
    }

    /// The reference `x_d(t)` (the controller component's).
    pub fn reference(&self) -> &Sinusoids {
        &self.controller.reference
    }

    /// The disturbance `d(t)`.
    pub fn disturbance(&self) -> &Sinusoids {
        &self.disturbance
    }

    /// The state delay `tau_s`: a continuous model ([`DelayModel::continuous`] gives its
    /// `tau_s(t)`), or packets.
    pub fn tau_s(&self) -> &DelayModel {
        &self.tau_s
    }

    /// The input delay `tau_u`: a continuous model, or packets.
    pub fn tau_u(&self) -> &DelayModel {
        &self.tau_u
    }

    /// `taubar_u`, the input-delay bound known to the controller \[s\] (0 without input
    /// delay).
    pub fn input_delay_bound(&self) -> f64 {
        self.input_delay_bound
    }

    /// The drives' torque limits \[N m\], one per joint (`robot.torque_limit`), if any.
    pub fn torque_limit(&self) -> Option<&[f64]> {
        self.torque_limit.as_deref()
    }

    /// The controller component's configuration: the law, the reference, the largest state
    /// delay over `[0, t_end]` and the control period. Validated:
    /// `ControllerComponent::configure` accepts it.
    pub fn controller(&self) -> &ControllerComponentConfig {
        &self.controller
    }

    /// The observer component's configuration (its period is `dt`, or the control period
    /// with `sim.sampled_observer`). Validated.
    pub fn observer(&self) -> &ObserverComponentConfig {
        &self.observer
    }

    /// The PPC parameters, if the controller is a PPC kind.
    pub fn ppc(&self) -> Option<&PpcConfig> {
        match &self.controller.law {
            LawConfig::Ppc(p) => Some(p),
            LawConfig::ModelBased { .. } | LawConfig::User(_) => None,
        }
    }

    /// The position funnels `lambda_i1`: the prescribed performance, against which the true
    /// error is measured whatever the controller.
    pub fn position_funnel(&self) -> &[Funnel] {
        &self.position_funnel
    }

    /// The velocity funnels `lambda_i2` of `[controller]` (the PPC laws' second stage; a
    /// user law is told them).
    pub fn velocity_funnel(&self) -> &[Funnel] {
        &self.velocity_funnel
    }

    /// This scenario with a user's law in place of its controller: the law is built once by
    /// `factory` (with the scenario's joints, timing, `taubar_u`, funnels and nominal model;
    /// its refusal is returned) to check it, then once per run. Everything else (the plant,
    /// the delays, the observer, the certificate of the true error against
    /// `controller.position_funnel`, the outputs) stays the scenario's. The resolved scenario
    /// records `controller.kind = "user"` and the law's name.
    pub fn with_law(&self, factory: LawFactory) -> Result<Config, ppc_control::ConfigErrors> {
        let mut cfg = self.clone();
        let name = factory.name();
        cfg.controller.law = LawConfig::User(UserLaw {
            factory,
            dof: self.dof(),
            input_delay_bound: self.input_delay_bound,
            position_funnel: self.position_funnel.clone(),
            velocity_funnel: self.velocity_funnel.clone(),
            nominal: Some(self.nominal.clone()),
            params: String::new(),
        });
        ControllerComponent::configure(cfg.controller.clone())?;
        let c = &mut cfg.scenario.controller;
        c.kind = ControllerKind::User;
        c.law = Some(name);
        resolve_controller(c, &cfg.controller.law);
        Ok(cfg)
    }

    /// Whether the observer runs only at control instants (sampled).
    pub fn sampled_observer(&self) -> bool {
        self.sampled_observer
    }

    /// The noise.
    pub fn noise(&self) -> &NoiseConfig {
        &self.noise
    }

    /// The plant step \[s\].
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Plant steps: `t_end = steps dt`.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The controller runs every this many plant steps.
    pub fn control_every(&self) -> u64 {
        self.control_every
    }

    /// `trajectory.csv` keeps every this many steps (and the last).
    pub fn record_every(&self) -> u64 {
        self.record_every
    }

    /// How delayed measurements are read.
    pub fn state_interpolation(&self) -> Interpolation {
        self.state_interpolation
    }

    /// How delayed commands are read.
    pub fn command_interpolation(&self) -> Interpolation {
        self.command_interpolation
    }

    /// Capacity (samples) of the measurement history.
    pub fn state_history(&self) -> usize {
        self.state_history
    }

    /// Capacity (samples) of the command history.
    pub fn command_history(&self) -> usize {
        self.command_history
    }

    /// `t_end` \[s\].
    pub fn t_end(&self) -> f64 {
        self.scenario.sim.t_end
    }

    /// The controller period \[s\].
    pub fn control_period(&self) -> f64 {
        self.control_every as f64 * self.dt
    }

    /// Rows `trajectory.csv` will have.
    pub fn trajectory_rows(&self) -> u64 {
        trajectory_rows(self.steps, self.record_every)
    }

    /// The upper estimate of `trajectory.csv`'s size \[bytes\].
    pub fn trajectory_bytes(&self) -> f64 {
        trajectory_bytes(self.steps, self.record_every, self.dof())
    }

    /// Validates `scenario`; `source` locates keys in messages. Every problem of every table
    /// is reported at once.
    pub fn from_scenario(mut scenario: Scenario, source: &Source) -> Result<Config, ScenarioError> {
        let mut v = Validator::new(source);
        let s = &scenario;
        v.name(&s.name);

        // Robot and nominal model. Without the robot's joint count the per-joint keys cannot
        // be checked: stop at the robot's problems.
        let models = v.models(&s.robot, &s.nominal, source.base_dir());
        let Some(n) = models.dof else {
            return Err(finish(v.problems, source));
        };

        let grid = v.grid(&s.sim, n);
        if let (Some(robot), Some(g)) = (&models.mujoco, &grid) {
            v.mujoco_timestep(robot, g.dt);
        }
        let (q0, qd0) = v.initial(&s.initial, n);
        let shapes = v.count();
        let reference = v.sinusoids("reference", &s.reference, n, grid.as_ref(), false);
        let disturbance = v.sinusoids("disturbance", &s.disturbance, n, grid.as_ref(), true);
        let packet_context = delays::PacketContext {
            n,
            noise_seed: s.noise.seed,
            base: source.base_dir(),
        };
        let delays = grid
            .as_ref()
            .and_then(|g| v.delays(&s.delay, g, &packet_context));
        let torque_limit = v.torque_limit(s.robot.torque_limit.as_ref(), n);
        let bound = s.delay.input.bound.unwrap_or(0.0);
        let (law, position_funnel, velocity_funnel) =
            v.controller(&s.controller, n, bound, models.nominal.as_ref());
        let shapes_ok = v.count() == shapes;
        let noise = v.noise(&s.noise, n);
        let sim = &s.sim;
        if sim.sampled_observer && sim.control_period.is_none() {
            v.push(
                Problem::new(
                    "sim.sampled_observer",
                    "true",
                    "has no effect without sim.control_period",
                )
                .fix("set sim.control_period, e.g. 0.002"),
            );
        }
        let histories = match (&grid, &delays) {
            (Some(g), Some(d)) => Some(v.sizes(g, d, sim.record_every, n)),
            _ => None,
        };
        if let (Some(robot), true) = (&models.robot, q0.len() == n) {
            v.positive_definite("robot", "robot", robot, &q0);
        }
        if let (Some(nominal), true) = (&models.nominal, q0.len() == n)
            && (models.nominal_kind.is_some() || s.nominal != NominalSpec::default())
        {
            v.positive_definite("nominal", "nominal", nominal, &q0);
        }

        // The components check every range of their parameters (once, there); with a bad
        // shape the values are not worth checking.
        // Without a valid grid or delays (reported), the ranges are still checked, with
        // placeholder timing; the timing's own rules wait for those problems' fixes.
        let timing = match (&grid, &delays) {
            (Some(g), Some(d)) => Some((d.max_state, g.dt * g.control_every as f64, g.dt)),
            _ => None,
        };
        let checked_timing = timing.unwrap_or((0.0, 1.0, 1.0));
        let scalar_funnel = |path: &str| {
            let part = |f: &FunnelSpec, p: &str| match p {
                "start" => matches!(f.start, PerJoint::Scalar(_)),
                "end" => matches!(f.end, PerJoint::Scalar(_)),
                _ => matches!(f.rate, PerJoint::Scalar(_)),
            };
            match path.split_once('.') {
                Some(("position_funnel", p)) => part(&s.controller.position_funnel, p),
                Some(("velocity_funnel", p)) => part(&s.controller.velocity_funnel, p),
                _ => false,
            }
        };
        let mut controller = None;
        if let (Some(law), (max_state_delay, control_period, _), true) =
            (law, checked_timing, shapes_ok)
        {
            let config = ControllerComponentConfig {
                law,
                reference,
                max_state_delay,
                min_period: control_period,
                stamp_tolerance: 0.0,
            };
            match ControllerComponent::configure(config.clone()) {
                Ok(_) if timing.is_some() => controller = Some(config),
                Ok(_) => {}
                Err(e) => v.component(&e, "", &scalar_funnel),
            }
        }
        let mut observer = None;
        if let (Some(nominal), (_, control_period, dt)) = (&models.nominal, checked_timing) {
            let config = ObserverComponentConfig {
                law: observer::observer(&s.observer, n, nominal),
                period: if sim.sampled_observer {
                    control_period
                } else {
                    dt
                },
                period_tolerance: OBSERVER_PERIOD_TOLERANCE,
            };
            match ObserverComponent::configure(config.clone()) {
                Ok(_) if timing.is_some() => observer = Some(config),
                Ok(_) => {}
                Err(e) => v.component(&e, "", &|_| false),
            }
        }

        let mut problems = v.problems;
        let (
            Some(grid),
            Some(delays),
            Some(histories),
            Some(robot),
            Some(nominal),
            Some(controller),
            Some(observer),
            true,
        ) = (
            grid,
            delays,
            histories,
            models.robot.clone(),
            models.nominal.clone(),
            controller,
            observer,
            problems.is_empty(),
        )
        else {
            return Err(finish(problems, source));
        };
        // Condition (9): the normalised errors must start inside the funnel.
        problems.extend(initial::initial_condition(
            &controller,
            delays.initial_stamp,
            &q0,
            &qd0,
        ));
        if !problems.is_empty() {
            return Err(finish(problems, source));
        }

        let sampled_observer = scenario.sim.sampled_observer;
        models::resolve_models(&mut scenario, &models);
        scenario.initial.q.clone_from(&q0);
        scenario.initial.qd.clone_from(&qd0);
        scenario.sim.control_period = Some(grid.control_every as f64 * grid.dt);
        scenario.delay.input.bound = Some(delays.bound);
        let [trace_s, trace_u] = delays.traces.clone();
        if trace_s.is_some() {
            scenario.delay.state.trace = trace_s;
        }
        if trace_u.is_some() {
            scenario.delay.input.trace = trace_u;
        }
        resolve_controller(&mut scenario.controller, &controller.law);
        if let Some(lib) = &mut scenario.controller.library {
            // Absolute in the resolved scenario, as a trace (a rerun from another directory
            // loads the same library).
            let path = source.base_dir().join(&*lib);
            let path = path
                .canonicalize()
                .or_else(|_| std::path::absolute(&path))
                .unwrap_or(path);
            *lib = path.to_string_lossy().into_owned();
        }
        let interp = |i: InterpolationSpec| match i {
            InterpolationSpec::Linear => Interpolation::Linear,
            InterpolationSpec::Zoh => Interpolation::ZeroOrderHold,
        };
        let record_every = scenario.sim.record_every;
        let (state_interpolation, command_interpolation) = (
            interp(scenario.sim.state_interpolation),
            interp(scenario.sim.command_interpolation),
        );
        Ok(Config {
            scenario,
            robot,
            nominal,
            mujoco: models.mujoco,
            q0,
            qd0,
            disturbance,
            tau_s: delays.tau_s,
            tau_u: delays.tau_u,
            input_delay_bound: delays.bound,
            torque_limit,
            controller,
            observer,
            position_funnel,
            velocity_funnel,
            sampled_observer,
            noise,
            dt: grid.dt,
            steps: grid.steps,
            control_every: grid.control_every,
            record_every,
            state_interpolation,
            command_interpolation,
            state_history: histories.state,
            command_history: histories.command,
        })
    }
}

/// The robot of a scenario alone: its `[robot]` table (`kind`, `urdf`, `tip`, `lock`, `g`,
/// `mass_scale`) validated and loaded with the scenario's rules and messages, the other
/// tables not read. `ppc dynamics --tip --lock` and `ppc init` load a robot through it, so
/// a robot loads there exactly as in a scenario file.
pub fn robot_model(source: &Source) -> Result<Model, ScenarioError> {
    let scenario = source.parse()?;
    let mut v = Validator::new(source);
    let models = v.models(&scenario.robot, &NominalSpec::default(), source.base_dir());
    match models.robot {
        Some(robot) if v.problems.is_empty() => Ok(robot),
        _ => Err(finish(v.problems, source)),
    }
}

/// Resolves the kind-specific controller keys: fills those the kind uses, drops the others
/// (a file written for one kind can be rerun as another with `--set`).
fn resolve_controller(cs: &mut ControllerSpec, controller: &LawConfig) {
    let is_ppc = cs.kind == ControllerKind::Ppc;
    let reference_time = cs.reference_time.unwrap_or_default();
    let velocity_law = cs.velocity_law.unwrap_or_default();
    cs.reference_time = is_ppc.then_some(reference_time);
    cs.velocity_law = is_ppc.then_some(velocity_law);
    cs.integral = is_ppc.then_some(cs.integral.unwrap_or(true));
    let variant = cs.variant.unwrap_or_default();
    cs.variant = (cs.kind == ControllerKind::Bechlioulis).then_some(variant);
    match controller {
        LawConfig::ModelBased { kp, kd, .. } => {
            cs.kp = Some(kp.clone());
            cs.kd = Some(kd.clone());
            cs.clamp_at = None;
        }
        LawConfig::Ppc(p) => {
            cs.kp = None;
            cs.kd = None;
            cs.clamp_at = (p.on_violation == ppc_control::OnViolation::Clamp).then_some(p.clamp_at);
        }
        LawConfig::User(_) => {
            cs.kp = None;
            cs.kd = None;
            cs.clamp_at = None;
        }
    }
    if cs.kind != ControllerKind::Plugin {
        cs.library = None;
        cs.params = None;
    }
    if cs.kind != ControllerKind::User {
        cs.law = None;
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

impl Validator<'_> {
    /// `name`: it becomes the default output directory `runs/<name>`, so it must be a plain,
    /// bounded, portable file name.
    fn name(&mut self, name: &str) {
        if let Err(e) = ppc_outdir::portable_name(name, MAX_NAME_LEN) {
            self.push(
                Problem::new(
                    "name",
                    format!("\"{}\"", bounded(&name.escape_debug().to_string())),
                    format!("cannot name the output directory runs/<name>: {}", e.rule),
                )
                .fix(format!(
                    "use a plain name such as \"{}\" (letters, digits, `.`, `_`, `-`)",
                    e.suggestion
                )),
            );
        }
    }
}
