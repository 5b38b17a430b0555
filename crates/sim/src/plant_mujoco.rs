//! MuJoCo behind the [`Plant`] seam (`robot.kind = "mujoco"`, the `mujoco` feature):
//! [`ppc_mujoco::MujocoPlant`] steps the MJCF file at `sim.dt` with the robot side's force
//! as `qfrc_applied`; its warnings and errors become [`PlantError::Engine`] (a run status).

use ppc_mujoco::{MujocoPlant, StepError};

use crate::config::Config;
use crate::plant::{EngineInfo, Plant, PlantError};
use crate::simulator::BuildError;

/// MuJoCo's name, version and integrator, for `metrics.json`.
pub fn engine_info(plant: &MujocoPlant) -> EngineInfo {
    EngineInfo {
        name: "mujoco".into(),
        version: plant.version().into(),
        integrator: format!(
            "MuJoCo {} (the file's <option integrator>), force held over the step as qfrc_applied",
            plant.integrator()
        ),
    }
}

impl Plant for MujocoPlant {
    fn dof(&self) -> usize {
        MujocoPlant::dof(self)
    }
    fn q(&self) -> &[f64] {
        MujocoPlant::q(self)
    }
    fn qd(&self) -> &[f64] {
        MujocoPlant::qd(self)
    }
    #[inline]
    fn step(&mut self, dt: f64, tau: &[f64]) -> Result<(), PlantError> {
        MujocoPlant::step(self, dt, tau).map_err(|e| match e {
            StepError::NonFinite => PlantError::NonFinite,
            other => PlantError::Engine(other.name()),
        })
    }
    fn engine(&self) -> EngineInfo {
        engine_info(self)
    }
    fn mass_matrix(&mut self, out: &mut [f64]) -> bool {
        MujocoPlant::mass_matrix(self, out)
    }
    fn bias(&mut self, out: &mut [f64]) -> bool {
        MujocoPlant::bias(self, out)
    }
}

/// The MuJoCo plant of a validated scenario with a MuJoCo robot, at `q(0)`, `qd(0)`.
pub fn mujoco_plant(cfg: &Config) -> Result<Option<MujocoPlant>, BuildError> {
    let Some(robot) = cfg.mujoco() else {
        return Ok(None);
    };
    let mut plant =
        MujocoPlant::load(&robot.path).map_err(|e| BuildError(format!("the robot: {e}")))?;
    plant
        .check_timestep(cfg.dt())
        .and_then(|()| plant.set_state(cfg.q0(), cfg.qd0()))
        .map_err(|e| BuildError(format!("the robot: {e}")))?;
    Ok(Some(plant))
}
