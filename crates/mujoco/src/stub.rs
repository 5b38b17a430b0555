//! The engine of a build without MuJoCo's headers: nothing can be loaded (the error says how
//! to get MuJoCo); the type is uninhabited, so every method is unreachable. It mirrors
//! `ffi`'s items, some of which only the real engine reads.
#![allow(dead_code)]

use std::convert::Infallible;
use std::path::Path;

use crate::MujocoError;

fn not_built() -> MujocoError {
    MujocoError::NotBuilt {
        note: env!("PPC_MUJOCO_BUILD_NOTE").to_string(),
    }
}

pub(crate) fn version() -> Result<String, MujocoError> {
    Err(not_built())
}

pub(crate) fn path() -> Result<String, MujocoError> {
    Err(not_built())
}

#[derive(Debug, Default, Clone, Copy)]
pub(crate) struct Sizes {
    pub nq: i32,
    pub nv: i32,
    pub nu: i32,
    pub njnt: i32,
    pub nbody: i32,
    pub ntendon: i32,
    pub neq: i32,
    pub integrator: i32,
    pub timestep: f64,
}

pub(crate) enum JointType {
    Hinge,
    Slide,
    Other(&'static str),
}

pub(crate) struct Engine {
    never: Infallible,
}

impl Engine {
    pub(crate) fn load(_file: &Path) -> Result<Engine, MujocoError> {
        Err(not_built())
    }
    pub(crate) fn version(&self) -> &str {
        match self.never {}
    }
    pub(crate) fn sizes(&self) -> Sizes {
        match self.never {}
    }
    pub(crate) fn joint_type(&self, _j: usize) -> JointType {
        match self.never {}
    }
    pub(crate) fn joint_name(&self, _j: usize) -> String {
        match self.never {}
    }
    pub(crate) fn integrator(&self) -> &'static str {
        match self.never {}
    }
    pub(crate) fn set_timestep(&mut self, _dt: f64) {
        match self.never {}
    }
    pub(crate) fn qpos(&self) -> &[f64] {
        match self.never {}
    }
    pub(crate) fn qvel(&self) -> &[f64] {
        match self.never {}
    }
    pub(crate) fn qpos_mut(&mut self) -> &mut [f64] {
        match self.never {}
    }
    pub(crate) fn qvel_mut(&mut self) -> &mut [f64] {
        match self.never {}
    }
    pub(crate) fn qfrc_applied_mut(&mut self) -> &mut [f64] {
        match self.never {}
    }
    pub(crate) fn qfrc_bias(&self) -> &[f64] {
        match self.never {}
    }
    pub(crate) fn qfrc_constraint(&self) -> &[f64] {
        match self.never {}
    }
    pub(crate) fn qfrc_passive(&self) -> &[f64] {
        match self.never {}
    }
    pub(crate) fn warnings(&self) -> [i32; 6] {
        match self.never {}
    }
    pub(crate) fn clear_warnings(&mut self) {
        match self.never {}
    }
    pub(crate) fn step(&mut self) -> Result<(), &str> {
        match self.never {}
    }
    pub(crate) fn forward(&mut self) -> Result<(), &str> {
        match self.never {}
    }
    pub(crate) fn full_mass_matrix(&self, _out: &mut [f64]) {
        match self.never {}
    }
}
