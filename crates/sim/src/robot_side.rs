//! The robot side of a tick, written once: the simulator's tick and `ppc robot`'s real-time
//! tick both call it, so the same command on the same robot gives the same physics bit for
//! bit, whatever carries the command.
//!
//! At plant time `t = k dt`, in this order:
//!
//! ```text
//! sense()                     x(t) = (q, qd) read from the plant (the state the robot
//!                             measures, stamped at t; measure() adds the sensor noise w_y)
//! actuate(k, t, drive):                       ppc_control::Actuation, the order of every
//!                                              robot loop (also a user's, in C or Python):
//!     if an observer instant (every tick, or every control period when sampled):
//!         observer.update(t, q, qd, F_prev)    F_prev: the F applied since its last update
//!     F = u_applied - d_hat(t)                 drive = Command(u_applied)
//!     F = -damping qd                          drive = Safe (the robot's safe state)
//!     F = clamp(F, -limit, limit)              with robot.torque_limit (the drives saturate)
//!     d = d(t)                                 the scenario's disturbance
//! integrate(dt):
//!     plant.step(dt, F + d + w_F)              the force held over the step; w_F torque noise
//! ```
//!
//! The plant is any [`Plant`]: our rigid-body model ([`RigidBodyPlant`], dispatched
//! statically) or another engine behind the trait. Nothing here allocates after
//! [`RobotSide::new`].

pub use ppc_control::Drive;
use ppc_control::{Actuation, ObserverComponent, ObserverUpdateStatus, Sinusoids};

use crate::config::Config;
use crate::noise::Noise;
use crate::plant::{EngineInfo, Plant, PlantError, RigidBodyPlant};
use crate::simulator::BuildError;

/// Outcome of a robot-side call. `Copy`; [`RobotStatus::describe`] gives the sentence.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RobotStatus {
    /// Done.
    Ok,
    /// The observer failed (its state non-finite, a bad input); `F` was still computed
    /// from its previous estimate.
    Observer(ObserverUpdateStatus),
    /// The plant could not be advanced (its state is left at `x(t)`).
    Plant(PlantError),
}

impl RobotStatus {
    /// Whether the call succeeded.
    pub fn is_ok(&self) -> bool {
        matches!(self, RobotStatus::Ok)
    }

    /// A sentence for people: what failed (the caller adds when).
    pub fn describe(&self) -> String {
        match self {
            RobotStatus::Ok => "ok".into(),
            RobotStatus::Observer(s) => format!("observer: {}", s.describe()),
            RobotStatus::Plant(e) => format!("plant: {e}"),
        }
    }
}

/// The plants a robot side holds: ours statically (inline: it is stepped every tick and the
/// box would cost a pointer chase), any other through its vtable.
#[allow(clippy::large_enum_variant)]
enum AnyPlant {
    RigidBody(RigidBodyPlant),
    Other(Box<dyn Plant>),
}

impl AnyPlant {
    fn get(&self) -> &dyn Plant {
        match self {
            AnyPlant::RigidBody(p) => p,
            AnyPlant::Other(p) => p.as_ref(),
        }
    }

    #[inline]
    fn step(&mut self, dt: f64, tau: &[f64]) -> Result<(), PlantError> {
        match self {
            AnyPlant::RigidBody(p) => Plant::step(p, dt, tau),
            AnyPlant::Other(p) => p.step(dt, tau),
        }
    }
}

/// The robot side of one scenario (see the module docs). Build with [`RobotSide::new`] (our
/// plant) or [`RobotSide::with_plant`]; allocation-free afterwards.
pub struct RobotSide {
    plant: AnyPlant,
    /// The observer, `F = u - d_hat` and the drives ([`Actuation`]: the order of every robot
    /// loop).
    actuation: Actuation,
    disturbance: Sinusoids,
    position_noise: Noise,
    velocity_noise: Noise,
    torque_noise: Noise,
    sampled_observer: bool,
    control_every: u64,
    /// `x(t) = (q, qd)`, `2n` entries, from the last [`RobotSide::sense`].
    x: Vec<f64>,
    /// `d(t)`.
    d: Vec<f64>,
    /// `F + d + w_F` (scratch of [`RobotSide::integrate`]).
    tau: Vec<f64>,
}

impl std::fmt::Debug for RobotSide {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RobotSide")
            .field("engine", &self.engine().name)
            .field("q", &self.q())
            .field("qd", &self.qd())
            .finish_non_exhaustive()
    }
}

impl RobotSide {
    /// The robot side of a validated scenario on its plant ([`RigidBodyPlant`] of
    /// `cfg.robot()`, or MuJoCo's for `robot.kind = "mujoco"`, at `q(0)`, `qd(0)`): its observer configured and activated, its noise
    /// streams seeded.
    pub fn new(cfg: &Config) -> Result<RobotSide, BuildError> {
        if cfg.mujoco().is_some() {
            return RobotSide::mujoco(cfg);
        }
        let plant = RigidBodyPlant::new(cfg.robot().clone(), cfg.q0(), cfg.qd0());
        RobotSide::build(cfg, AnyPlant::RigidBody(plant))
    }

    /// The MuJoCo plant of a scenario with `robot.kind = "mujoco"`.
    #[cfg(feature = "mujoco")]
    fn mujoco(cfg: &Config) -> Result<RobotSide, BuildError> {
        match crate::plant_mujoco::mujoco_plant(cfg)? {
            Some(plant) => RobotSide::with_plant(cfg, Box::new(plant)),
            None => Err(BuildError("the scenario has no MuJoCo robot".into())),
        }
    }

    /// Without the `mujoco` feature a MuJoCo scenario does not validate; a config made by
    /// another build cannot reach here.
    #[cfg(not(feature = "mujoco"))]
    fn mujoco(_cfg: &Config) -> Result<RobotSide, BuildError> {
        Err(BuildError(format!(
            "robot.kind = \"mujoco\" needs the `mujoco` feature: {}",
            crate::config::ENABLE_MUJOCO
        )))
    }

    /// The robot side of a validated scenario on another plant (at the scenario's initial
    /// state, with the scenario's joint count).
    pub fn with_plant(cfg: &Config, plant: Box<dyn Plant>) -> Result<RobotSide, BuildError> {
        if plant.dof() != cfg.dof() {
            return Err(BuildError(format!(
                "the plant has {} joints but the scenario has {}",
                plant.dof(),
                cfg.dof()
            )));
        }
        RobotSide::build(cfg, AnyPlant::Other(plant))
    }

    fn build(cfg: &Config, plant: AnyPlant) -> Result<RobotSide, BuildError> {
        let n = cfg.dof();
        let mut observer = ObserverComponent::configure(cfg.observer().clone())
            .map_err(|e| BuildError(format!("the observer: {e}")))?;
        observer.activate();
        let actuation = Actuation::new(observer, cfg.torque_limit().map(<[f64]>::to_vec))
            .map_err(|e| BuildError(format!("the drives: {e}")))?;
        let [position_noise, velocity_noise, torque_noise] = cfg.noise().streams();
        let z = vec![0.0; n];
        let mut x = Vec::with_capacity(2 * n);
        x.extend_from_slice(plant.get().q());
        x.extend_from_slice(plant.get().qd());
        Ok(RobotSide {
            plant,
            actuation,
            disturbance: cfg.disturbance().clone(),
            position_noise,
            velocity_noise,
            torque_noise,
            sampled_observer: cfg.sampled_observer(),
            control_every: cfg.control_every(),
            x,
            d: z.clone(),
            tau: z,
        })
    }

    /// The joint count.
    pub fn dof(&self) -> usize {
        self.d.len()
    }

    /// Reads the plant's state into `x(t)` and returns it, `(q, qd)` (`2n` entries).
    #[inline]
    pub fn sense(&mut self) -> &[f64] {
        let n = self.dof();
        let p = self.plant.get();
        ppc_control::copy_slice(&mut self.x[..n], p.q());
        ppc_control::copy_slice(&mut self.x[n..], p.qd());
        &self.x
    }

    /// Adds the sensor noise `w_y` (the scenario's position and velocity streams) to a
    /// measurement `q`, `qd` (`n` entries each).
    #[inline]
    pub fn add_measurement_noise(&mut self, q: &mut [f64], qd: &mut [f64]) {
        if self.position_noise.is_active() {
            self.position_noise.add_to(q);
        }
        if self.velocity_noise.is_active() {
            self.velocity_noise.add_to(qd);
        }
    }

    /// The measurement the robot sends: `x(t) + w_y` into `q`, `qd`.
    pub fn measure(&mut self, q: &mut [f64], qd: &mut [f64]) {
        let n = self.dof();
        ppc_control::copy_slice(q, &self.x[..n]);
        ppc_control::copy_slice(qd, &self.x[n..]);
        self.add_measurement_noise(q, qd);
    }

    /// Tick `k` at `t`: the observer (at its instants), the applied torque `F` of `drive`
    /// saturated by the drives ([`Actuation::actuate`]), the disturbance `d(t)` (see the module
    /// docs). `F` is always computed; an observer failure is returned (the caller ends the
    /// run).
    #[inline]
    pub fn actuate(&mut self, k: u64, t: f64, drive: Drive<'_>) -> RobotStatus {
        let n = self.dof();
        let observer_instant = !self.sampled_observer || k.is_multiple_of(self.control_every);
        let (q, qd) = self.x.split_at(n);
        let status = match self.actuation.actuate(t, q, qd, drive, observer_instant) {
            ObserverUpdateStatus::Ok => RobotStatus::Ok,
            other => RobotStatus::Observer(other),
        };
        self.disturbance.value(t, &mut self.d);
        status
    }

    /// Advances the plant over `[t, t + dt]` with `F + d + w_F` held.
    #[inline]
    pub fn integrate(&mut self, dt: f64) -> RobotStatus {
        for ((tau, f), d) in self
            .tau
            .iter_mut()
            .zip(self.actuation.applied())
            .zip(&self.d)
        {
            *tau = f + d;
        }
        if self.torque_noise.is_active() {
            self.torque_noise.add_to(&mut self.tau);
        }
        match self.plant.step(dt, &self.tau) {
            Ok(()) => RobotStatus::Ok,
            Err(e) => RobotStatus::Plant(e),
        }
    }

    /// `q(t)` of the last [`RobotSide::sense`].
    pub fn q(&self) -> &[f64] {
        &self.x[..self.dof()]
    }

    /// `qd(t)` of the last [`RobotSide::sense`].
    pub fn qd(&self) -> &[f64] {
        &self.x[self.dof()..]
    }

    /// `x(t) = (q, qd)` of the last [`RobotSide::sense`] (`2n` entries).
    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// The applied torque `F(t)` of the last [`RobotSide::actuate`] (zero before).
    pub fn applied(&self) -> &[f64] {
        self.actuation.applied()
    }

    /// The disturbance `d(t)` of the last [`RobotSide::actuate`].
    pub fn disturbance(&self) -> &[f64] {
        &self.d
    }

    /// The estimate `d_hat(t)`.
    pub fn estimate(&self) -> &[f64] {
        self.actuation.estimate()
    }

    /// Per joint, whether the drive saturated `F` at the last tick (`None` without
    /// `robot.torque_limit`).
    pub fn saturated(&self) -> Option<&[bool]> {
        self.actuation.saturated()
    }

    /// The observer component.
    pub fn observer(&self) -> &ObserverComponent {
        self.actuation.observer()
    }

    /// The plant.
    pub fn plant(&self) -> &dyn Plant {
        self.plant.get()
    }

    /// The plant's engine.
    pub fn engine(&self) -> EngineInfo {
        self.plant.get().engine()
    }
}
