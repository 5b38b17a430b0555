//! MuJoCo as a robot plant: an MJCF file loaded by MuJoCo (`mj_loadXML`), checked for what the
//! robot side can drive, stepped by MuJoCo (`mj_step`, the file's integrator, at the
//! scenario's `dt`) with the robot side's force applied as generalised forces
//! (`qfrc_applied`), its state `(q, qd) = (qpos, qvel)` read back.
//!
//! Why a thin FFI of our own rather than the `mujoco-rs` crate: each `mujoco-rs` release is
//! bound to one MuJoCo release and links `libmujoco` when the program starts, so a missing
//! library is a loader failure before `main` (not an exit-2 message), and its bindings write
//! MuJoCo's struct layouts down in Rust. Here `libmujoco.so` is opened at run time
//! (`libloading`: a missing or mismatched library is a [`MujocoError`]), the few functions
//! used are declared by hand, and the fields are read by a C shim compiled against the
//! headers of the version that runs (checked: `mj_version()` must equal the headers'
//! `mjVERSION_HEADER`), so no layout is written down here. The shim also guards every call:
//! MuJoCo's error handler (whose default exits the process) returns to the guarded call
//! with MuJoCo's message, and its warning handler is silent (the default writes
//! `MUJOCO_LOG.TXT` into the working directory); warnings are read from `mjData.warning[]`
//! after each step and become a [`StepError`].
//!
//! What a model must be ([`MujocoPlant::load`] refuses the rest): hinge and slide joints
//! only, one coordinate each (`nq == nv == njnt >= 1`; a free or ball joint has more
//! coordinates than velocities and would not be a joint vector `q`), and no actuators
//! (`nu == 0`: the force is applied as `qfrc_applied`; an actuator would add its own on top).
//! Contacts, joint damping, `frictionloss`, armature, limits, tendons and equality
//! constraints act as the file says.
//!
//! Builds without MuJoCo's headers (no `tools/fetch-mujoco.sh` run) compile with no engine:
//! every load returns [`MujocoError::NotBuilt`].
#![allow(unsafe_code)]

use std::path::Path;

#[cfg(ppc_mujoco)]
mod ffi;
#[cfg(not(ppc_mujoco))]
#[path = "stub.rs"]
mod ffi;

use ffi::{Engine, JointType};

/// The MuJoCo version `tools/fetch-mujoco.sh` pins (the wheel on PyPI).
pub const PINNED_VERSION: &str = "3.3.7";

/// Why MuJoCo or a model cannot be used. Every message says what to do.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MujocoError {
    /// This build has no MuJoCo (its headers were not found when it was compiled).
    #[error(
        "this build of ppc has no MuJoCo ({note}): run tools/fetch-mujoco.sh, then rebuild with `--features mujoco`"
    )]
    NotBuilt {
        /// What the build script saw.
        note: String,
    },
    /// The shared library cannot be opened or lacks a symbol.
    #[error(
        "cannot open the MuJoCo library {path}: {reason}; run tools/fetch-mujoco.sh, or set PPC_MUJOCO_LIB to a libmujoco.so of MuJoCo {PINNED_VERSION}"
    )]
    Library {
        /// The path tried.
        path: String,
        /// The loader's reason.
        reason: String,
    },
    /// The library is not the version whose headers the shim was compiled against.
    #[error(
        "the MuJoCo library {path} is version {library} but ppc was built against the headers of version {headers}: set PPC_MUJOCO_LIB to the matching libmujoco.so, or rebuild after tools/fetch-mujoco.sh"
    )]
    Version {
        /// The library's path.
        path: String,
        /// `mj_version()` of the library.
        library: i32,
        /// `mjVERSION_HEADER` of the headers.
        headers: i32,
    },
    /// MuJoCo cannot load the file (its own message).
    #[error("MuJoCo cannot load {file}: {message}")]
    Load {
        /// The file.
        file: String,
        /// MuJoCo's message.
        message: String,
    },
    /// The model loads but is not a robot the robot side can drive.
    #[error("the MuJoCo model {file} cannot be a ppc robot: {reason}")]
    Unsupported {
        /// The file.
        file: String,
        /// What is refused, and why.
        reason: String,
    },
    /// The model's `<option timestep>` is not the scenario's step.
    #[error(
        "the MuJoCo model {file} has <option timestep=\"{model}\"> but the scenario steps at sim.dt = {dt}: make them equal (set timestep=\"{dt}\" in the file, or sim.dt = {model})"
    )]
    Timestep {
        /// The file.
        file: String,
        /// The model's timestep \[s\].
        model: f64,
        /// The scenario's `dt` \[s\].
        dt: f64,
    },
    /// A state of the wrong length or not finite.
    #[error("the MuJoCo model {file}: {reason}")]
    State {
        /// The file.
        file: String,
        /// What is wrong.
        reason: String,
    },
}

/// Why a step failed (`Copy`, allocation-free: the real-time path returns it). The state is
/// left as it was before the step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepError {
    /// The new state is not finite.
    NonFinite,
    /// MuJoCo's `mjWARN_INERTIA`: a (near) singular inertia matrix.
    Inertia,
    /// `mjWARN_CONTACTFULL`: too many contacts.
    ContactFull,
    /// `mjWARN_CNSTRFULL`: too many constraints.
    ConstraintFull,
    /// `mjWARN_BADQPOS`: a bad number in qpos (MuJoCo reset its data).
    BadQpos,
    /// `mjWARN_BADQVEL`: a bad number in qvel (MuJoCo reset its data).
    BadQvel,
    /// `mjWARN_BADQACC`: a bad number in qacc (MuJoCo reset its data; e.g. an unstable step).
    BadQacc,
    /// MuJoCo raised an error inside the step (its data is lost; every later step fails).
    EngineError,
    /// `tau` has the wrong length or `dt` is not a positive number.
    BadInput,
}

/// The warnings watched after each step, in the shim's order (`ppc_mj_warning_index`).
pub const WATCHED: [StepError; 6] = [
    StepError::Inertia,
    StepError::ContactFull,
    StepError::ConstraintFull,
    StepError::BadQpos,
    StepError::BadQvel,
    StepError::BadQacc,
];

impl StepError {
    /// A stable name (a run status's text).
    pub fn name(self) -> &'static str {
        match self {
            StepError::NonFinite => "mujoco: the state became non-finite",
            StepError::Inertia => "mujoco: warning mjWARN_INERTIA (near-singular inertia matrix)",
            StepError::ContactFull => "mujoco: warning mjWARN_CONTACTFULL (too many contacts)",
            StepError::ConstraintFull => "mujoco: warning mjWARN_CNSTRFULL (too many constraints)",
            StepError::BadQpos => "mujoco: warning mjWARN_BADQPOS (bad number in qpos)",
            StepError::BadQvel => "mujoco: warning mjWARN_BADQVEL (bad number in qvel)",
            StepError::BadQacc => {
                "mujoco: warning mjWARN_BADQACC (bad number in qacc: the step is unstable)"
            }
            StepError::EngineError => "mujoco: MuJoCo raised an error inside mj_step",
            StepError::BadInput => "mujoco: tau of the wrong length or a bad dt",
        }
    }
}

impl std::fmt::Display for StepError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// The version of the MuJoCo library this process uses (opening it once), or why it
/// cannot be used: tests call it to decide whether to skip.
pub fn library_version() -> Result<String, MujocoError> {
    ffi::version()
}

/// The path of the MuJoCo library this process uses (`$PPC_MUJOCO_LIB`, else the one found
/// at build time under `target/mujoco/lib`).
pub fn library_path() -> Result<String, MujocoError> {
    ffi::path()
}

/// For tests: whether MuJoCo can be used here. If not, prints `SKIPPED: <reason>` and
/// returns `false`, or panics when `PPC_REQUIRE_MUJOCO=1` (CI, where the skip is a failure).
pub fn available_or_skip(test: &str) -> bool {
    match library_version() {
        Ok(_) => true,
        Err(e) => {
            if std::env::var_os("PPC_REQUIRE_MUJOCO").is_some_and(|v| v == "1") {
                panic!("PPC_REQUIRE_MUJOCO=1 but MuJoCo cannot be used ({test}): {e}");
            }
            eprintln!("SKIPPED: {test}: {e}");
            false
        }
    }
}

/// A robot simulated by MuJoCo (see the crate docs): state `(q, qd)`, stepped over `dt` with
/// a held generalised force.
pub struct MujocoPlant {
    engine: Engine,
    file: String,
    q: Vec<f64>,
    qd: Vec<f64>,
    /// MuJoCo raised an error: its data is lost.
    broken: bool,
}

impl std::fmt::Debug for MujocoPlant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MujocoPlant")
            .field("file", &self.file)
            .field("q", &self.q)
            .field("qd", &self.qd)
            .finish_non_exhaustive()
    }
}

impl MujocoPlant {
    /// Loads an MJCF file (MuJoCo's message on failure, with the file's name) and checks it
    /// (see the crate docs: hinge and slide joints only, `nq == nv`, no actuators). The state
    /// is the model's `qpos0` at rest.
    pub fn load(file: &Path) -> Result<MujocoPlant, MujocoError> {
        let name = file.display().to_string();
        if !file.is_file() {
            return Err(MujocoError::Load {
                file: name,
                message: "no such file".into(),
            });
        }
        let engine = Engine::load(file)?;
        let s = engine.sizes();
        let unsupported = |reason: String| MujocoError::Unsupported {
            file: name.clone(),
            reason,
        };
        for j in 0..s.njnt.max(0) as usize {
            if let JointType::Other(kind) = engine.joint_type(j) {
                let joint = engine.joint_name(j);
                let joint = if joint.is_empty() {
                    format!("joint {j} (unnamed)")
                } else {
                    format!("joint \"{joint}\"")
                };
                return Err(unsupported(format!(
                    "{joint} is a {kind} joint; only hinge and slide joints (one coordinate each) make a joint vector q: fix the base to the world (remove the {kind} joint) or model it with hinge/slide joints"
                )));
            }
        }
        if s.njnt < 1 {
            return Err(unsupported(
                "it has no joint: a robot needs at least one hinge or slide joint".into(),
            ));
        }
        if s.nq != s.nv || s.nq != s.njnt {
            return Err(unsupported(format!(
                "it has nq = {} coordinates, nv = {} velocities and {} joints; ppc needs one coordinate per joint (nq == nv == joints)",
                s.nq, s.nv, s.njnt
            )));
        }
        if s.nu != 0 {
            return Err(unsupported(format!(
                "it has {} actuators; ppc applies the robot side's force as generalised forces (qfrc_applied) and an actuator would add its own: remove the <actuator> section",
                s.nu
            )));
        }
        let q = engine.qpos().to_vec();
        let qd = engine.qvel().to_vec();
        Ok(MujocoPlant {
            engine,
            file: name,
            q,
            qd,
            broken: false,
        })
    }

    /// The file loaded.
    pub fn file(&self) -> &str {
        &self.file
    }

    /// The joint count `n` (`nq == nv`).
    pub fn dof(&self) -> usize {
        self.q.len()
    }

    /// Joint positions `q = qpos`.
    pub fn q(&self) -> &[f64] {
        &self.q
    }

    /// Joint velocities `qd = qvel`.
    pub fn qd(&self) -> &[f64] {
        &self.qd
    }

    /// The model's `<option timestep>` \[s\].
    pub fn timestep(&self) -> f64 {
        self.engine.sizes().timestep
    }

    /// Refuses a scenario step `dt` that is not the model's timestep (relative difference
    /// above 1e-9: the file and the scenario must say the same step).
    pub fn check_timestep(&self, dt: f64) -> Result<(), MujocoError> {
        let model = self.timestep();
        if (model - dt).abs() <= 1e-9 * dt.abs().max(model.abs()) {
            Ok(())
        } else {
            Err(MujocoError::Timestep {
                file: self.file.clone(),
                model,
                dt,
            })
        }
    }

    /// MuJoCo's version (`mj_versionString`).
    pub fn version(&self) -> &str {
        self.engine.version()
    }

    /// The model's integrator (`"RK4"`, `"Euler"`, `"implicit"`, `"implicitfast"`).
    pub fn integrator(&self) -> &'static str {
        self.engine.integrator()
    }

    /// Sets the state `(q, qd)` (`n` finite entries each).
    pub fn set_state(&mut self, q: &[f64], qd: &[f64]) -> Result<(), MujocoError> {
        let n = self.dof();
        if q.len() != n || qd.len() != n {
            return Err(MujocoError::State {
                file: self.file.clone(),
                reason: format!(
                    "the state has {} positions and {} velocities but the model has {n} joints",
                    q.len(),
                    qd.len()
                ),
            });
        }
        if !q.iter().chain(qd).all(|x| x.is_finite()) {
            return Err(MujocoError::State {
                file: self.file.clone(),
                reason: "the state is not finite".into(),
            });
        }
        self.q.copy_from_slice(q);
        self.qd.copy_from_slice(qd);
        self.restore();
        Ok(())
    }

    /// Writes `(q, qd)` back into MuJoCo's data.
    fn restore(&mut self) {
        self.engine.qpos_mut().copy_from_slice(&self.q);
        self.engine.qvel_mut().copy_from_slice(&self.qd);
    }

    /// One MuJoCo step over `dt` with `tau` held as `qfrc_applied` (`opt.timestep = dt`,
    /// the file's integrator). A watched warning, a non-finite state or a MuJoCo error is
    /// returned and the state is left as it was. Allocation-free.
    pub fn step(&mut self, dt: f64, tau: &[f64]) -> Result<(), StepError> {
        if self.broken {
            return Err(StepError::EngineError);
        }
        if tau.len() != self.dof() || !(dt > 0.0 && dt.is_finite()) {
            return Err(StepError::BadInput);
        }
        self.engine.set_timestep(dt);
        self.engine.qfrc_applied_mut().copy_from_slice(tau);
        self.engine.clear_warnings();
        if self.engine.step().is_err() {
            self.broken = true;
            return Err(StepError::EngineError);
        }
        let counts = self.engine.warnings();
        if let Some(k) = (0..WATCHED.len()).find(|&k| counts[k] != 0) {
            self.restore();
            return Err(WATCHED[k]);
        }
        let finite = self
            .engine
            .qpos()
            .iter()
            .chain(self.engine.qvel())
            .all(|x| x.is_finite());
        if !finite {
            self.restore();
            return Err(StepError::NonFinite);
        }
        ppc_copy(&mut self.q, self.engine.qpos());
        ppc_copy(&mut self.qd, self.engine.qvel());
        Ok(())
    }

    /// `mj_forward` at the current state (MuJoCo's derived quantities: `qM`, `qfrc_bias`,
    /// `qfrc_passive`, `qfrc_constraint`); `false` if MuJoCo raised an error.
    fn forward(&mut self) -> bool {
        if self.broken {
            return false;
        }
        self.restore();
        if self.engine.forward().is_err() {
            self.broken = true;
            return false;
        }
        true
    }

    /// The joint-space mass matrix `M(q)` (`mj_fullM` of `qM` after `mj_forward`) into `out`
    /// (`n * n`, row-major); `false` if `out` has the wrong length or MuJoCo failed.
    pub fn mass_matrix(&mut self, out: &mut [f64]) -> bool {
        if out.len() != self.dof() * self.dof() || !self.forward() {
            return false;
        }
        self.engine.full_mass_matrix(out);
        true
    }

    /// The bias `C(q, qd) qd + G(q)` (`qfrc_bias` after `mj_forward`: Coriolis, centrifugal
    /// and gravity; passive forces such as damping are not in it) into `out` (`n`); `false`
    /// if `out` has the wrong length or MuJoCo failed.
    pub fn bias(&mut self, out: &mut [f64]) -> bool {
        if out.len() != self.dof() || !self.forward() {
            return false;
        }
        out.copy_from_slice(self.engine.qfrc_bias());
        true
    }

    /// The constraint force in joint space `qfrc_constraint` (contacts, limits, friction
    /// loss) computed by the last step's first stage (at the state before it).
    pub fn constraint_force(&self) -> &[f64] {
        self.engine.qfrc_constraint()
    }

    /// The passive force `qfrc_passive` (joint damping, springs) of the last step's first
    /// stage.
    pub fn passive_force(&self) -> &[f64] {
        self.engine.qfrc_passive()
    }
}

/// `dst = src` for equal lengths (no panic path in the step).
fn ppc_copy(dst: &mut [f64], src: &[f64]) {
    for (d, s) in dst.iter_mut().zip(src) {
        *d = *s;
    }
}
