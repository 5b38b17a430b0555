//! Validation: a [`Scenario`] becomes a [`Config`] of typed, checked values, or a list of
//! [`Problem`]s, each naming the key, the value, why it is wrong and how to fix it.
//!
//! One validator per table (`models`: `[robot]`/`[nominal]`; `grid`: `[sim]`; `signals`:
//! `[initial]`, `[reference]`, `[disturbance]`; `delays`; `controller`; `observer`; `noise`),
//! then the cross-table checks: sizes (memory, disk), the mass matrix at `q(0)`, condition (9).

use ppc_control::{ChenGain, Funnel, Interpolation, ModelBasedLaw, PpcConfig, StaGains};

use ppc_dynamics::Model;

use crate::error::{Problem, ScenarioError};
use crate::load::Source;
use crate::scenario::*;
use crate::signals::{Delay, Sinusoids};

mod check;
mod controller;
mod delays;
mod grid;
mod initial;
pub mod limits;
mod models;
mod noise;
mod observer;
mod signals;
mod sizes;

pub use check::{MAX_ECHO, bounded, fmt, list};
pub use limits::*;
pub use sizes::{trajectory_bytes, trajectory_rows};

use check::Validator;

/// Default gains of the model-based yardsticks: `kp = 100`, `kd = 20` on every joint, i.e. a
/// critically damped error of natural frequency 10 rad/s under computed torque.
const DEFAULT_KP: f64 = 100.0;
const DEFAULT_KD: f64 = 20.0;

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
        let (q0, qd0) = v.initial(&s.initial, n);
        let reference = v.sinusoids("reference", &s.reference, n, grid.as_ref());
        let disturbance = v.sinusoids("disturbance", &s.disturbance, n, grid.as_ref());
        let delays = grid.as_ref().and_then(|g| v.delays(&s.delay, g));
        let (controller, position_funnel) = v.controller(&s.controller, n, delays.as_ref());
        let observer = v.observer(&s.observer, n);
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

        let mut problems = v.problems;
        let (Some(grid), Some(delays), Some(histories), Some(robot), Some(nominal), true) = (
            grid,
            delays,
            histories,
            models.robot.clone(),
            models.nominal.clone(),
            problems.is_empty(),
        ) else {
            return Err(finish(problems, source));
        };
        // Condition (9): the normalised errors must start inside the funnel.
        if let ControllerConfig::Ppc(ppc) = &controller {
            problems.extend(initial::initial_condition(
                ppc,
                delays.tau_s,
                &q0,
                &qd0,
                &reference,
            ));
        }
        if !problems.is_empty() {
            return Err(finish(problems, source));
        }

        let sampled_observer = scenario.sim.sampled_observer;
        models::resolve_models(&mut scenario, &models);
        scenario.initial.q.clone_from(&q0);
        scenario.initial.qd.clone_from(&qd0);
        scenario.sim.control_period = Some(grid.control_every as f64 * grid.dt);
        scenario.delay.input.bound = Some(delays.bound);
        resolve_controller(&mut scenario.controller, &controller);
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
            q0,
            qd0,
            reference,
            disturbance,
            tau_s: delays.tau_s,
            tau_u: delays.tau_u,
            controller,
            position_funnel,
            observer,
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

/// Resolves the kind-specific controller keys: fills those the kind uses, drops the others
/// (a file written for one kind can be rerun as another with `--set`).
fn resolve_controller(cs: &mut ControllerSpec, controller: &ControllerConfig) {
    let is_ppc = cs.kind == ControllerKind::Ppc;
    let reference_time = cs.reference_time.unwrap_or_default();
    let velocity_law = cs.velocity_law.unwrap_or_default();
    cs.reference_time = is_ppc.then_some(reference_time);
    cs.velocity_law = is_ppc.then_some(velocity_law);
    cs.integral = is_ppc.then_some(cs.integral.unwrap_or(true));
    let variant = cs.variant.unwrap_or_default();
    cs.variant = (cs.kind == ControllerKind::Bechlioulis).then_some(variant);
    match controller {
        ControllerConfig::ModelBased { kp, kd, .. } => {
            cs.kp = Some(kp.clone());
            cs.kd = Some(kd.clone());
        }
        ControllerConfig::Ppc(_) => {
            cs.kp = None;
            cs.kd = None;
        }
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
