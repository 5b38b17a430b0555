//! `robot.kind = "mujoco"`: the MJCF file (`robot.model`, relative to the scenario file's
//! directory) loaded and checked by `ppc-mujoco` at validation, so that a bad file is a
//! scenario problem (exit 2, nothing written) and never a failure inside a run. Without the
//! `mujoco` feature, the kind is refused with the way to turn it on.

use std::path::{Path, PathBuf};

use super::check::{Validator, fmt};
use crate::error::Problem;
use crate::plant::EngineInfo;
use crate::scenario::RobotSpec;

/// What validation keeps of a MuJoCo robot (the plant is loaded again from `path` when a
/// robot side is built).
#[derive(Debug, Clone, PartialEq)]
pub struct MujocoRobot {
    /// The MJCF file, absolute.
    pub path: PathBuf,
    /// Its joint count.
    pub dof: usize,
    /// Its `<option timestep>` \[s\].
    pub timestep: f64,
    /// MuJoCo's name, version and the file's integrator (`metrics.json`'s `engine`).
    pub engine: EngineInfo,
}

/// How to turn the feature on (the fix of every message that needs it).
pub const ENABLE: &str = "run tools/fetch-mujoco.sh, then build with `cargo build --release -p ppc-cli --features mujoco`";

impl Validator<'_> {
    /// Rejects the keys that a MuJoCo robot takes from its file.
    pub(crate) fn no_mujoco_keys(&mut self, r: &RobotSpec) {
        for (key, present) in [
            ("tip", r.tip.is_some()),
            ("lock", r.lock.is_some()),
            ("mass_scale", r.mass_scale.is_some()),
            ("inertia", r.inertia.is_some()),
            ("mass", r.mass.is_some()),
            ("length", r.length.is_some()),
            ("link_inertia", r.link_inertia.is_some()),
        ] {
            if present {
                self.push(
                    Problem::new(
                        format!("robot.{key}"),
                        "",
                        "is not used with robot.kind = \"mujoco\": the MJCF file (robot.model) gives the robot's bodies, masses, inertias and gravity",
                    )
                    .fix("remove it, and change the MJCF file instead"),
                );
            }
        }
    }

    /// Loads and checks `robot.model`.
    pub(crate) fn mujoco_robot(&mut self, model: Option<&str>, base: &Path) -> Option<MujocoRobot> {
        let Some(file) = model else {
            self.push(
                Problem::new(
                    "robot.model",
                    "",
                    "is missing: robot.kind = \"mujoco\" needs the MJCF file",
                )
                .fix("add model = \"robot.xml\" (relative to the scenario file) under [robot]"),
            );
            return None;
        };
        let path = base.join(file);
        let path = path
            .canonicalize()
            .or_else(|_| std::path::absolute(&path))
            .unwrap_or(path);
        match load(&path) {
            Ok(robot) => Some(robot),
            Err((reason, fix)) => {
                let dir = std::path::absolute(base).unwrap_or_else(|_| base.to_path_buf());
                let fix = fix.unwrap_or_else(|| {
                    format!(
                        "a relative path is relative to the scenario file's directory, {}",
                        dir.display()
                    )
                });
                self.push(Problem::new("robot.model", format!("\"{file}\""), reason).fix(fix));
                None
            }
        }
    }

    /// Refuses a model timestep that is not `sim.dt`.
    pub(crate) fn mujoco_timestep(&mut self, robot: &MujocoRobot, dt: f64) {
        if (robot.timestep - dt).abs() > 1e-9 * dt.abs().max(robot.timestep.abs()) {
            self.push(
                Problem::new(
                    "robot.model",
                    format!("\"{}\"", robot.path.display()),
                    format!(
                        "has <option timestep=\"{}\"> but the scenario steps at sim.dt = {}: MuJoCo would integrate with another step than the one the scenario states",
                        fmt(robot.timestep),
                        fmt(dt)
                    ),
                )
                .fix(format!(
                    "make them equal: set <option timestep=\"{}\"/> in the file, or sim.dt = {}",
                    fmt(dt),
                    fmt(robot.timestep)
                )),
            );
        }
    }
}

/// Loads the file: the robot, or the reason (and a fix when it is not the path).
#[cfg(feature = "mujoco")]
fn load(path: &Path) -> Result<MujocoRobot, (String, Option<String>)> {
    use ppc_mujoco::MujocoError;
    match ppc_mujoco::MujocoPlant::load(path) {
        Ok(plant) => Ok(MujocoRobot {
            path: path.to_path_buf(),
            dof: plant.dof(),
            timestep: plant.timestep(),
            engine: crate::plant_mujoco::engine_info(&plant),
        }),
        Err(e @ MujocoError::Load { .. }) if path.is_file() => Err((
            format!("cannot be loaded: {e}"),
            Some("fix the MJCF file where MuJoCo's message says".to_string()),
        )),
        Err(e @ MujocoError::Load { .. }) => Err((format!("cannot be loaded: {e}"), None)),
        Err(e @ MujocoError::Unsupported { .. }) => Err((
            e.to_string(),
            Some(
                "give a fixed-base robot with hinge and slide joints and no actuators".to_string(),
            ),
        )),
        Err(e) => Err((
            format!("cannot be loaded: {e}"),
            Some(format!(
                "run tools/fetch-mujoco.sh (it unpacks libmujoco.so under target/mujoco), or point PPC_MUJOCO_LIB at a libmujoco.so of MuJoCo {}",
                ppc_mujoco::PINNED_VERSION
            )),
        )),
    }
}

/// Without the feature: the kind is refused.
#[cfg(not(feature = "mujoco"))]
fn load(_path: &Path) -> Result<MujocoRobot, (String, Option<String>)> {
    Err((
        "needs MuJoCo, and this build of ppc has no `mujoco` feature".to_string(),
        Some(ENABLE.to_string()),
    ))
}
