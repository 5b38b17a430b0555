//! The engine itself (built with MuJoCo's headers): libmujoco.so opened at run time, its
//! entry points called through the C shim's error guard, the model's fields read through the
//! shim (compiled against the same headers, so no struct layout is written down here).

use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::path::Path;
use std::sync::OnceLock;

use crate::MujocoError;

type LoadFn = unsafe extern "C" fn(*const c_char, *const c_void, *mut c_char, c_int) -> *mut c_void;
type StepFn = unsafe extern "C" fn(*const c_void, *mut c_void);
type MakeDataFn = unsafe extern "C" fn(*const c_void) -> *mut c_void;
type DeleteFn = unsafe extern "C" fn(*mut c_void);
type FullMFn = unsafe extern "C" fn(*const c_void, *mut f64, *const f64);
type VersionStringFn = unsafe extern "C" fn() -> *const c_char;
type VersionFn = unsafe extern "C" fn() -> c_int;
type HandlerSlot = *mut Option<unsafe extern "C" fn(*const c_char)>;

/// The shim's sizes record (`ppc_mj_sizes` in csrc/shim.c).
#[repr(C)]
#[derive(Debug, Default, Clone, Copy)]
pub(crate) struct Sizes {
    pub nq: c_int,
    pub nv: c_int,
    pub nu: c_int,
    pub njnt: c_int,
    pub nbody: c_int,
    pub ntendon: c_int,
    pub neq: c_int,
    pub integrator: c_int,
    pub timestep: f64,
}

unsafe extern "C" {
    fn ppc_mj_header_version() -> c_int;
    fn ppc_mj_install_handlers(error: HandlerSlot, warning: HandlerSlot);
    fn ppc_mj_load(load: LoadFn, file: *const c_char, err: *mut c_char, n: c_int) -> *mut c_void;
    fn ppc_mj_call(
        f: StepFn,
        m: *const c_void,
        d: *mut c_void,
        err: *mut c_char,
        n: c_int,
    ) -> c_int;
    fn ppc_mj_model_sizes(m: *const c_void, out: *mut Sizes);
    fn ppc_mj_joint_type(m: *const c_void, j: c_int) -> c_int;
    fn ppc_mj_joint_name(m: *const c_void, j: c_int) -> *const c_char;
    fn ppc_mj_joint_hinge() -> c_int;
    fn ppc_mj_joint_slide() -> c_int;
    fn ppc_mj_joint_free() -> c_int;
    fn ppc_mj_joint_ball() -> c_int;
    fn ppc_mj_integrator_rk4() -> c_int;
    fn ppc_mj_integrator_euler() -> c_int;
    fn ppc_mj_integrator_implicit() -> c_int;
    fn ppc_mj_integrator_implicitfast() -> c_int;
    fn ppc_mj_set_timestep(m: *mut c_void, dt: f64);
    fn ppc_mj_qpos(d: *mut c_void) -> *mut f64;
    fn ppc_mj_qvel(d: *mut c_void) -> *mut f64;
    fn ppc_mj_qfrc_applied(d: *mut c_void) -> *mut f64;
    fn ppc_mj_qfrc_bias(d: *const c_void) -> *const f64;
    fn ppc_mj_qm(d: *const c_void) -> *const f64;
    fn ppc_mj_qfrc_constraint(d: *const c_void) -> *const f64;
    fn ppc_mj_qfrc_passive(d: *const c_void) -> *const f64;
    fn ppc_mj_warning_count(d: *const c_void, i: c_int) -> c_int;
    fn ppc_mj_warning_index(which: c_int) -> c_int;
    fn ppc_mj_clear_warnings(d: *mut c_void);
}

/// MuJoCo's entry points, resolved once per process.
struct Api {
    /// Kept open for the process (the function pointers point into it).
    _lib: libloading::Library,
    path: String,
    load_xml: LoadFn,
    make_data: MakeDataFn,
    delete_data: DeleteFn,
    delete_model: DeleteFn,
    step: StepFn,
    forward: StepFn,
    full_m: FullMFn,
    version: String,
}

static API: OnceLock<Result<Api, MujocoError>> = OnceLock::new();

/// The library's path: `$PPC_MUJOCO_LIB`, else the one found at build time.
fn library_path() -> String {
    std::env::var("PPC_MUJOCO_LIB").unwrap_or_else(|_| env!("PPC_MUJOCO_DEFAULT_LIB").to_string())
}

fn open() -> Result<Api, MujocoError> {
    let path = library_path();
    let not_found = |reason: String| MujocoError::Library {
        path: path.clone(),
        reason,
    };
    if !Path::new(&path).exists() {
        return Err(not_found("no such file".into()));
    }
    // SAFETY: opening MuJoCo runs no initialiser with preconditions of ours.
    let lib = unsafe { libloading::Library::new(&path) }.map_err(|e| not_found(e.to_string()))?;
    macro_rules! sym {
        ($name:literal, $t:ty) => {
            // SAFETY: the symbol's type is its declaration in MuJoCo's mujoco.h (of the
            // version checked below).
            *unsafe { lib.get::<$t>(concat!($name, "\0").as_bytes()) }
                .map_err(|e| not_found(format!("{}: {e}", $name)))?
        };
    }
    let version_number: VersionFn = sym!("mj_version", VersionFn);
    let version_string: VersionStringFn = sym!("mj_versionString", VersionStringFn);
    // SAFETY: both take no argument and return a number / a static string.
    let (lib_version, version) = unsafe {
        (
            version_number(),
            CStr::from_ptr(version_string())
                .to_string_lossy()
                .into_owned(),
        )
    };
    // SAFETY: a constant of the headers.
    let header_version = unsafe { ppc_mj_header_version() };
    if lib_version != header_version {
        return Err(MujocoError::Version {
            path,
            library: lib_version,
            headers: header_version,
        });
    }
    let error_slot: HandlerSlot = sym!("mju_user_error", HandlerSlot);
    let warning_slot: HandlerSlot = sym!("mju_user_warning", HandlerSlot);
    let api = Api {
        path: path.clone(),
        load_xml: sym!("mj_loadXML", LoadFn),
        make_data: sym!("mj_makeData", MakeDataFn),
        delete_data: sym!("mj_deleteData", DeleteFn),
        delete_model: sym!("mj_deleteModel", DeleteFn),
        step: sym!("mj_step", StepFn),
        forward: sym!("mj_forward", StepFn),
        full_m: sym!("mj_fullM", FullMFn),
        version,
        _lib: lib,
    };
    // SAFETY: the slots are MuJoCo's global handler pointers; set once, before any other
    // call into the library (the OnceLock runs this once).
    unsafe { ppc_mj_install_handlers(error_slot, warning_slot) };
    Ok(api)
}

fn api() -> Result<&'static Api, MujocoError> {
    API.get_or_init(open).as_ref().map_err(Clone::clone)
}

/// The version of the library that would be used, or why it cannot be opened.
pub(crate) fn version() -> Result<String, MujocoError> {
    api().map(|a| a.version.clone())
}

/// The library's path.
pub(crate) fn path() -> Result<String, MujocoError> {
    api().map(|a| a.path.clone())
}

/// Length of the buffer for MuJoCo's messages.
const MESSAGE: usize = 1000;

/// One loaded model and its data.
pub(crate) struct Engine {
    api: &'static Api,
    m: *mut c_void,
    d: *mut c_void,
    nq: usize,
    /// MuJoCo's message of the last failed guarded call (no allocation on the step path).
    message: [u8; MESSAGE],
}

// SAFETY: the model and data are owned by this value and only touched through `&mut self`
// (or `&self` for reads of the data), so moving it or sharing `&Engine` across threads is
// as safe as for any owned buffer; MuJoCo keeps no thread-local state of its own per model.
unsafe impl Send for Engine {}
// SAFETY: see `Send`: `&self` methods only read.
unsafe impl Sync for Engine {}

/// A joint's type as the checks need it.
pub(crate) enum JointType {
    Hinge,
    Slide,
    Other(&'static str),
}

impl Engine {
    /// `mj_loadXML(file)` and `mj_makeData`; MuJoCo's message on failure.
    pub(crate) fn load(file: &Path) -> Result<Engine, MujocoError> {
        let api = api()?;
        let load_error = |message: String| MujocoError::Load {
            file: file.display().to_string(),
            message,
        };
        let c_file = CString::new(file.as_os_str().as_encoded_bytes())
            .map_err(|_| load_error("the path has a NUL byte".into()))?;
        let mut err = [0u8; MESSAGE];
        // SAFETY: a NUL-terminated path, a buffer of the length given.
        let m = unsafe {
            ppc_mj_load(
                api.load_xml,
                c_file.as_ptr(),
                err.as_mut_ptr().cast(),
                MESSAGE as c_int,
            )
        };
        if m.is_null() {
            return Err(load_error(message_of(&err)));
        }
        // SAFETY: a model MuJoCo made.
        let d = unsafe { (api.make_data)(m) };
        if d.is_null() {
            // SAFETY: ours, not used after.
            unsafe { (api.delete_model)(m) };
            return Err(load_error("mj_makeData failed (out of memory?)".into()));
        }
        let mut engine = Engine {
            api,
            m,
            d,
            nq: 0,
            message: [0; MESSAGE],
        };
        engine.nq = engine.sizes().nq.max(0) as usize;
        Ok(engine)
    }

    pub(crate) fn version(&self) -> &str {
        &self.api.version
    }

    pub(crate) fn sizes(&self) -> Sizes {
        let mut s = Sizes::default();
        // SAFETY: a live model; the shim fills the record.
        unsafe { ppc_mj_model_sizes(self.m, &mut s) };
        s
    }

    pub(crate) fn joint_type(&self, j: usize) -> JointType {
        // SAFETY: j < njnt (the caller's loop); the enum constants come from the headers.
        unsafe {
            let t = ppc_mj_joint_type(self.m, j as c_int);
            if t == ppc_mj_joint_hinge() {
                JointType::Hinge
            } else if t == ppc_mj_joint_slide() {
                JointType::Slide
            } else if t == ppc_mj_joint_free() {
                JointType::Other("free")
            } else if t == ppc_mj_joint_ball() {
                JointType::Other("ball")
            } else {
                JointType::Other("unknown")
            }
        }
    }

    pub(crate) fn joint_name(&self, j: usize) -> String {
        // SAFETY: j < njnt; MuJoCo's names are NUL-terminated.
        unsafe { CStr::from_ptr(ppc_mj_joint_name(self.m, j as c_int)) }
            .to_string_lossy()
            .into_owned()
    }

    /// The integrator's name.
    pub(crate) fn integrator(&self) -> &'static str {
        let i = self.sizes().integrator;
        // SAFETY: constants of the headers.
        unsafe {
            if i == ppc_mj_integrator_rk4() {
                "RK4"
            } else if i == ppc_mj_integrator_euler() {
                "Euler"
            } else if i == ppc_mj_integrator_implicit() {
                "implicit"
            } else if i == ppc_mj_integrator_implicitfast() {
                "implicitfast"
            } else {
                "unknown"
            }
        }
    }

    pub(crate) fn set_timestep(&mut self, dt: f64) {
        // SAFETY: a live model owned by us.
        unsafe { ppc_mj_set_timestep(self.m, dt) }
    }

    fn slice(&self, p: *const f64) -> &[f64] {
        // SAFETY: qpos, qvel, qfrc_* have nv = nq entries (checked at load) in live data.
        unsafe { std::slice::from_raw_parts(p, self.nq) }
    }

    fn slice_mut(&mut self, p: *mut f64) -> &mut [f64] {
        // SAFETY: as `slice`, and `&mut self` makes the borrow exclusive.
        unsafe { std::slice::from_raw_parts_mut(p, self.nq) }
    }

    pub(crate) fn qpos(&self) -> &[f64] {
        // SAFETY: a field pointer of live data.
        self.slice(unsafe { ppc_mj_qpos(self.d) })
    }

    pub(crate) fn qvel(&self) -> &[f64] {
        // SAFETY: a field pointer of live data.
        self.slice(unsafe { ppc_mj_qvel(self.d) })
    }

    pub(crate) fn qpos_mut(&mut self) -> &mut [f64] {
        // SAFETY: a field pointer of live data.
        let p = unsafe { ppc_mj_qpos(self.d) };
        self.slice_mut(p)
    }

    pub(crate) fn qvel_mut(&mut self) -> &mut [f64] {
        // SAFETY: a field pointer of live data.
        let p = unsafe { ppc_mj_qvel(self.d) };
        self.slice_mut(p)
    }

    pub(crate) fn qfrc_applied_mut(&mut self) -> &mut [f64] {
        // SAFETY: a field pointer of live data.
        let p = unsafe { ppc_mj_qfrc_applied(self.d) };
        self.slice_mut(p)
    }

    pub(crate) fn qfrc_bias(&self) -> &[f64] {
        // SAFETY: a field pointer of live data.
        self.slice(unsafe { ppc_mj_qfrc_bias(self.d) })
    }

    pub(crate) fn qfrc_constraint(&self) -> &[f64] {
        // SAFETY: a field pointer of live data.
        self.slice(unsafe { ppc_mj_qfrc_constraint(self.d) })
    }

    pub(crate) fn qfrc_passive(&self) -> &[f64] {
        // SAFETY: a field pointer of live data.
        self.slice(unsafe { ppc_mj_qfrc_passive(self.d) })
    }

    /// The counters of the warnings ppc-mujoco watches (see [`crate::WATCHED`]).
    pub(crate) fn warnings(&self) -> [i32; 6] {
        // SAFETY: the indices come from the headers' enum; live data.
        std::array::from_fn(|k| unsafe {
            ppc_mj_warning_count(self.d, ppc_mj_warning_index(k as c_int))
        })
    }

    /// Zeroes the warning counters.
    pub(crate) fn clear_warnings(&mut self) {
        // SAFETY: live data owned by us.
        unsafe { ppc_mj_clear_warnings(self.d) }
    }

    fn guarded(&mut self, f: StepFn) -> Result<(), &str> {
        // SAFETY: live model and data; the buffer's length is given.
        let failed = unsafe {
            ppc_mj_call(
                f,
                self.m,
                self.d,
                self.message.as_mut_ptr().cast(),
                MESSAGE as c_int,
            )
        };
        if failed == 0 {
            Ok(())
        } else {
            let end = self.message.iter().position(|&b| b == 0).unwrap_or(MESSAGE);
            Err(std::str::from_utf8(&self.message[..end])
                .unwrap_or("(MuJoCo's message is not UTF-8)"))
        }
    }

    /// `mj_step` (MuJoCo's error text on failure; the data is then lost).
    pub(crate) fn step(&mut self) -> Result<(), &str> {
        self.guarded(self.api.step)
    }

    /// `mj_forward` (everything derived from qpos, qvel: qM, qfrc_bias, ...).
    pub(crate) fn forward(&mut self) -> Result<(), &str> {
        self.guarded(self.api.forward)
    }

    /// `mj_fullM` of the data's `qM` into `out` (`nv * nv`, row-major; symmetric).
    pub(crate) fn full_mass_matrix(&self, out: &mut [f64]) {
        debug_assert_eq!(out.len(), self.nq * self.nq);
        // SAFETY: out has nv * nv entries; qM is the data's (computed by mj_forward).
        unsafe { (self.api.full_m)(self.m, out.as_mut_ptr(), ppc_mj_qm(self.d)) }
    }
}

impl Drop for Engine {
    fn drop(&mut self) {
        // SAFETY: ours, not used after.
        unsafe {
            (self.api.delete_data)(self.d);
            (self.api.delete_model)(self.m);
        }
    }
}

fn message_of(buf: &[u8]) -> String {
    let end = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
    let s = String::from_utf8_lossy(&buf[..end]).trim().to_string();
    if s.is_empty() {
        "MuJoCo gave no message".into()
    } else {
        s
    }
}
