//! A control law in a shared library (`controller.kind = "plugin"`), loaded through the small
//! versioned C ABI of `include/ppc_law.h` (specified in `docs/plugin-abi.md`) and run as a
//! [`ppc_control::ControlLaw`]: the same [`ppc_control::ControllerComponent`], the same stamp
//! checks, command history, finiteness check and statuses as the built-in laws, in every
//! front end (`ppc run`, `sweep`, `margin`, `tune`, `ppc controller`, `ppc net`, Python, C).
//!
//! The library exports `const PpcLawVTable *ppc_law_v1(void)`, a static table of attributes
//! and functions, shaped like MuJoCo's engine plugins: stateless functions over a per-instance
//! state, one instance per run, the instance's configuration read from the scenario
//! (`controller.params`, handed over as TOML text).
//!
//! ```text
//! PluginLibrary::open(path)     dlopen; ppc_law_v1(); abi_version, struct_size, required
//!                               functions, reference_time, history_window checked
//! PluginFactory::build(setup)   create(setup, error) -> instance  (NULL: the law's reason)
//! PluginLaw::update(...)        update(instance, input, u_out): 0, or the law's negative
//!                               code (StepStatus::Failed; last_error() kept for the message)
//! drop(PluginLaw)               destroy(instance)
//! ```
//!
//! During `update` the law may call back into ppc through the host table given to `create`:
//! the nominal model's `G(q)`, `M(q)` and `C qd + G`, and (if its `history_window` is `>= 0`)
//! the integral of its own held commands. Nothing here allocates after `build`.
//!
//! A plugin runs in the process: a crash inside it is a crash of `ppc`. ppc checks what it can
//! (the table before the first call, every command for NaN and infinity) and never passes a
//! Rust panic across the boundary.

// The ABI needs raw pointers and calls into foreign code: `unsafe` is allowed in this crate
// only (the workspace denies it). Every `unsafe` block is small and says why it is sound.
#![allow(unsafe_code)]

use std::ffi::{CStr, CString, c_char, c_void};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use ppc_control::{
    BuildLaw, CommandHistory, ControlInput, ControlLaw, LawFactory, LawSetup, StepStatus,
};
use ppc_dynamics::{Data, Model};

/// The ABI version this crate speaks (`PPC_LAW_ABI_VERSION` of `include/ppc_law.h`).
pub const ABI_VERSION: u32 = 1;

/// The symbol a law library exports.
pub const ENTRY_SYMBOL: &str = "ppc_law_v1";

/// The header a law is built against, as shipped (`include/ppc_law.h`).
pub const HEADER: &str = include_str!("../include/ppc_law.h");

/// The path of the header in this repository (for `-I` when compiling a law).
pub const INCLUDE_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/include");

/// Capacity of the buffer that keeps a law's last error message \[bytes\].
pub const ERROR_CAPACITY: usize = 512;

/// `PPC_REFERENCE_AT_T`.
const REFERENCE_AT_T: u32 = 0;
/// `PPC_REFERENCE_AT_STAMP`.
const REFERENCE_AT_STAMP: u32 = 1;

/// `PpcHost` of `ppc_law.h`.
#[repr(C)]
struct PpcHost {
    ctx: *mut c_void,
    gravity: Option<unsafe extern "C" fn(*mut c_void, *const f64, *mut f64) -> i32>,
    mass_matrix: Option<unsafe extern "C" fn(*mut c_void, *const f64, *mut f64) -> i32>,
    bias: Option<unsafe extern "C" fn(*mut c_void, *const f64, *const f64, *mut f64) -> i32>,
    integral_since: Option<unsafe extern "C" fn(*mut c_void, f64, *mut f64) -> i32>,
}

/// `PpcLawSetup` of `ppc_law.h`.
#[repr(C)]
struct PpcLawSetup {
    abi_version: u32,
    dof: usize,
    min_period: f64,
    max_state_delay: f64,
    input_delay_bound: f64,
    position_funnel: *const f64,
    velocity_funnel: *const f64,
    params_toml: *const c_char,
    host: *const PpcHost,
}

/// `PpcLawInput` of `ppc_law.h`.
#[repr(C)]
struct PpcLawInput {
    t: f64,
    stamp: f64,
    q: *const f64,
    qd: *const f64,
    q_ref: *const f64,
    qd_ref: *const f64,
    qdd_ref: *const f64,
    dof: usize,
}

type CreateFn = unsafe extern "C" fn(*const PpcLawSetup, *mut c_char, usize) -> *mut c_void;
type DestroyFn = unsafe extern "C" fn(*mut c_void);
type ResetFn = unsafe extern "C" fn(*mut c_void) -> i32;
type UpdateFn = unsafe extern "C" fn(*mut c_void, *const PpcLawInput, *mut f64) -> i32;
type LastErrorFn = unsafe extern "C" fn(*mut c_void, *mut c_char, usize) -> usize;

/// `PpcLawVTable` of `ppc_law.h`.
#[repr(C)]
struct PpcLawVTable {
    abi_version: u32,
    struct_size: u32,
    name: *const c_char,
    reference_time: u32,
    history_window: f64,
    create: Option<CreateFn>,
    destroy: Option<DestroyFn>,
    reset: Option<ResetFn>,
    update: Option<UpdateFn>,
    last_error: Option<LastErrorFn>,
}

/// Why a law library cannot be used. Every message names the library.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PluginError {
    /// The dynamic loader refused the file (missing, not a shared library, missing
    /// dependencies).
    #[error("cannot load the law library {path}: {reason}")]
    Load {
        /// The library.
        path: PathBuf,
        /// The loader's reason.
        reason: String,
    },
    /// The library does not export `ppc_law_v1`.
    #[error(
        "the library {path} does not export `ppc_law_v1` (a law library defines `const PpcLawVTable *ppc_law_v1(void)` from ppc_law.h)"
    )]
    NoEntry {
        /// The library.
        path: PathBuf,
    },
    /// The table is unusable: a version, a size, a missing function or a bad attribute.
    #[error("the law library {path}: {why}")]
    BadTable {
        /// The library.
        path: PathBuf,
        /// What is wrong, with the fix.
        why: String,
    },
}

/// A loaded law library and its checked table. Shared by every law it creates (it stays
/// loaded while any of them lives).
pub struct PluginLibrary {
    /// Kept loaded for as long as `table` is used.
    _lib: libloading::Library,
    table: *const PpcLawVTable,
    path: PathBuf,
    name: String,
}

// SAFETY: the table is static data of the library (never written after `ppc_law_v1`
// returned it) and the library stays loaded as long as this value lives; its functions are
// reentrant across instances by the ABI's contract (each instance used by one thread at a
// time, which `PluginLaw: Send + !Sync` guarantees).
unsafe impl Send for PluginLibrary {}
// SAFETY: as above: nothing is mutated through `&PluginLibrary`.
unsafe impl Sync for PluginLibrary {}

impl std::fmt::Debug for PluginLibrary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "PluginLibrary({}, {})", self.name, self.path.display())
    }
}

impl PluginLibrary {
    /// Loads `path` and checks its table (see the crate docs).
    pub fn open(path: &Path) -> Result<PluginLibrary, PluginError> {
        let p = path.to_path_buf();
        // SAFETY: loading a library runs its initialisers: the user asked for this library
        // (it is the law they configured); nothing else is loaded.
        let lib = unsafe { libloading::Library::new(path) }.map_err(|e| PluginError::Load {
            path: p.clone(),
            reason: e.to_string(),
        })?;
        // SAFETY: the symbol's type is the ABI's `PpcLawEntry`; a library that exports the name
        // with another type breaks the ABI it claims.
        let entry: libloading::Symbol<'_, unsafe extern "C" fn() -> *const PpcLawVTable> =
            unsafe { lib.get(ENTRY_SYMBOL.as_bytes()) }
                .map_err(|_| PluginError::NoEntry { path: p.clone() })?;
        // SAFETY: calling the entry point as the ABI specifies (no arguments).
        let table = unsafe { entry() };
        let bad = |why: String| PluginError::BadTable {
            path: p.clone(),
            why,
        };
        if table.is_null() {
            return Err(bad("ppc_law_v1() returned NULL".into()));
        }
        // SAFETY: non-null, and by the ABI a pointer to a static table; its first two fields
        // (u32 each) exist in every version of the table.
        let (version, size) = unsafe { ((*table).abi_version, (*table).struct_size) };
        if version != ABI_VERSION {
            return Err(bad(format!(
                "it was built for law ABI version {version}, this ppc speaks version {ABI_VERSION} (rebuild it against this ppc's ppc_law.h)"
            )));
        }
        let want = std::mem::size_of::<PpcLawVTable>();
        if size as usize != want {
            return Err(bad(format!(
                "its table has {size} bytes where ABI version {ABI_VERSION} has {want} (set struct_size = sizeof(PpcLawVTable) and rebuild against ppc_law.h)"
            )));
        }
        // SAFETY: version and size match: the whole table is readable.
        let t = unsafe { &*table };
        for (name, present) in [
            ("create", t.create.is_some()),
            ("destroy", t.destroy.is_some()),
            ("update", t.update.is_some()),
        ] {
            if !present {
                return Err(bad(format!("its table's `{name}` is NULL (required)")));
            }
        }
        if t.reference_time != REFERENCE_AT_T && t.reference_time != REFERENCE_AT_STAMP {
            return Err(bad(format!(
                "reference_time = {} (use PPC_REFERENCE_AT_T = 0 or PPC_REFERENCE_AT_STAMP = 1)",
                t.reference_time
            )));
        }
        if t.history_window.is_nan() || t.history_window == f64::INFINITY {
            return Err(bad(format!(
                "history_window = {} (use a finite number of seconds, or PPC_NO_HISTORY = -1)",
                t.history_window
            )));
        }
        let name = if t.name.is_null() {
            "unnamed law".to_string()
        } else {
            // SAFETY: by the ABI a NUL-terminated static string.
            unsafe { CStr::from_ptr(t.name) }
                .to_string_lossy()
                .chars()
                .take(64)
                .collect()
        };
        Ok(PluginLibrary {
            _lib: lib,
            table,
            path: p,
            name,
        })
    }

    fn table(&self) -> &PpcLawVTable {
        // SAFETY: checked in `open`; valid while the library is loaded (`self` keeps it).
        unsafe { &*self.table }
    }

    /// The law's name (its table's `name`).
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The library's path.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// A [`BuildLaw`] over a loaded library: one instance per run.
#[derive(Debug, Clone)]
pub struct PluginFactory {
    lib: Arc<PluginLibrary>,
}

impl PluginFactory {
    /// Loads the library at `path` (see [`PluginLibrary::open`]).
    pub fn open(path: &Path) -> Result<PluginFactory, PluginError> {
        Ok(PluginFactory {
            lib: Arc::new(PluginLibrary::open(path)?),
        })
    }

    /// The library.
    pub fn library(&self) -> &PluginLibrary {
        &self.lib
    }

    /// As a [`LawFactory`] for a [`ppc_control::UserLaw`].
    pub fn into_factory(self) -> LawFactory {
        LawFactory::new(self)
    }

    /// A new instance for `setup` (`create`), or the law's reason.
    pub fn instantiate(&self, setup: &LawSetup<'_>) -> Result<PluginLaw, String> {
        let flat = |f: &[ppc_control::Funnel]| -> Vec<f64> {
            f.iter().flat_map(|f| [f.start, f.end, f.rate]).collect()
        };
        let (pf, vf) = (flat(setup.position_funnel), flat(setup.velocity_funnel));
        if pf.len() != 3 * setup.dof || vf.len() != 3 * setup.dof {
            return Err(format!(
                "the funnels have {} and {} rows for {} joints",
                setup.position_funnel.len(),
                setup.velocity_funnel.len(),
                setup.dof
            ));
        }
        let params = CString::new(setup.params)
            .map_err(|_| "controller.params contains a NUL character".to_string())?;
        // Both live on the heap at fixed addresses until the law is dropped (raw pointers:
        // the plugin keeps them, so nothing may claim them uniquely meanwhile).
        let host = Box::into_raw(Box::new(HostCtx {
            nominal: setup.nominal.map(|m| (m.clone(), m.new_data())),
            history: std::ptr::null_mut(),
            dof: setup.dof,
            window: self.lib.table().history_window,
        }));
        let services = Box::into_raw(Box::new(PpcHost {
            ctx: host.cast(),
            gravity: Some(host_gravity),
            mass_matrix: Some(host_mass_matrix),
            bias: Some(host_bias),
            integral_since: Some(host_integral_since),
        }));
        // Frees them on every path out (the law takes them over below).
        let mut law = PluginLaw {
            lib: self.lib.clone(),
            instance: std::ptr::null_mut(),
            services,
            host,
            error: [0; ERROR_CAPACITY],
            error_len: 0,
            dof: setup.dof,
        };
        let c_setup = PpcLawSetup {
            abi_version: ABI_VERSION,
            dof: setup.dof,
            min_period: setup.min_period,
            max_state_delay: setup.max_state_delay,
            input_delay_bound: setup.input_delay_bound,
            position_funnel: pf.as_ptr(),
            velocity_funnel: vf.as_ptr(),
            params_toml: params.as_ptr(),
            host: services,
        };
        let mut error = [0 as c_char; ERROR_CAPACITY];
        let create = self.lib.table().create.expect("checked in open");
        // SAFETY: every pointer of `c_setup` is valid for this call (`pf`, `vf`, `params`
        // live until the end of this function; `services` and `host` until the law is
        // dropped, after `destroy`); `error` has ERROR_CAPACITY bytes.
        law.instance = unsafe { create(&c_setup, error.as_mut_ptr(), ERROR_CAPACITY) };
        if law.instance.is_null() {
            error[ERROR_CAPACITY - 1] = 0;
            let why = c_text(&error);
            return Err(if why.is_empty() {
                "its create() returned NULL without a reason".into()
            } else {
                why
            });
        }
        Ok(law)
    }
}

impl BuildLaw for PluginFactory {
    fn name(&self) -> String {
        format!(
            "the plugin law {} ({})",
            self.lib.name,
            self.lib.path.display()
        )
    }

    fn build(&self, setup: &LawSetup<'_>) -> Result<Box<dyn ControlLaw>, String> {
        Ok(Box::new(self.instantiate(setup)?))
    }
}

/// A NUL-terminated buffer as text (at most its length; invalid UTF-8 replaced).
fn c_text(buf: &[c_char]) -> String {
    let bytes: Vec<u8> = buf
        .iter()
        .take_while(|&&c| c != 0)
        .map(|&c| c as u8)
        .collect();
    String::from_utf8_lossy(&bytes).into_owned()
}

/// What the host services read: the nominal model and, during an update, the history.
struct HostCtx {
    nominal: Option<(Model, Data)>,
    /// The component's history, set only for the duration of an `update` call.
    history: *mut CommandHistory,
    dof: usize,
    window: f64,
}

/// `ctx` as the host context, if non-null.
///
/// # Safety
/// `ctx` is null or the `HostCtx` of a live `PluginLaw` (the only pointer ppc hands out), not
/// borrowed elsewhere during the call (the law calls services one at a time from `update`).
unsafe fn host<'a>(ctx: *mut c_void) -> Option<&'a mut HostCtx> {
    // SAFETY: see the function's contract.
    unsafe { ctx.cast::<HostCtx>().as_mut() }
}

unsafe extern "C" fn host_gravity(ctx: *mut c_void, q: *const f64, out: *mut f64) -> i32 {
    // SAFETY: the ABI: ctx from the host table, q and out of `dof` entries.
    let Some(h) = (unsafe { host(ctx) }) else {
        return -1;
    };
    let Some((model, data)) = &mut h.nominal else {
        return -1;
    };
    if q.is_null() || out.is_null() {
        return -1;
    }
    let n = h.dof;
    // SAFETY: non-null, `dof` entries by the ABI.
    let (q, out) = unsafe {
        (
            std::slice::from_raw_parts(q, n),
            std::slice::from_raw_parts_mut(out, n),
        )
    };
    model.compute_gravity(data, q);
    out.copy_from_slice(&data.gravity);
    0
}

unsafe extern "C" fn host_mass_matrix(ctx: *mut c_void, q: *const f64, out: *mut f64) -> i32 {
    // SAFETY: the ABI: ctx from the host table, q of `dof` and out of `dof * dof` entries.
    let Some(h) = (unsafe { host(ctx) }) else {
        return -1;
    };
    let Some((model, data)) = &mut h.nominal else {
        return -1;
    };
    if q.is_null() || out.is_null() {
        return -1;
    }
    let n = h.dof;
    // SAFETY: non-null, sizes by the ABI.
    let (q, out) = unsafe {
        (
            std::slice::from_raw_parts(q, n),
            std::slice::from_raw_parts_mut(out, n * n),
        )
    };
    model.compute_mass_matrix(data, q);
    out.copy_from_slice(&data.mass);
    0
}

unsafe extern "C" fn host_bias(
    ctx: *mut c_void,
    q: *const f64,
    qd: *const f64,
    out: *mut f64,
) -> i32 {
    // SAFETY: the ABI: ctx from the host table, q, qd, out of `dof` entries.
    let Some(h) = (unsafe { host(ctx) }) else {
        return -1;
    };
    let Some((model, data)) = &mut h.nominal else {
        return -1;
    };
    if q.is_null() || qd.is_null() || out.is_null() {
        return -1;
    }
    let n = h.dof;
    // SAFETY: non-null, `dof` entries by the ABI.
    let (q, qd, out) = unsafe {
        (
            std::slice::from_raw_parts(q, n),
            std::slice::from_raw_parts(qd, n),
            std::slice::from_raw_parts_mut(out, n),
        )
    };
    model.compute_nle(data, q, qd);
    out.copy_from_slice(&data.nle);
    0
}

unsafe extern "C" fn host_integral_since(ctx: *mut c_void, a: f64, out: *mut f64) -> i32 {
    // SAFETY: the ABI: ctx from the host table, out of `dof` entries.
    let Some(h) = (unsafe { host(ctx) }) else {
        return -1;
    };
    if h.history.is_null() || out.is_null() || h.window < 0.0 {
        return -1;
    }
    // SAFETY: set by `PluginLaw::update` to the component's history for this call only.
    let history = unsafe { &mut *h.history };
    // SAFETY: non-null, `dof` entries by the ABI.
    let out = unsafe { std::slice::from_raw_parts_mut(out, h.dof) };
    match history.integral_since(a, out) {
        Ok(()) => 0,
        Err(_) => -1,
    }
}

/// One instance of a plugin law: a [`ControlLaw`] (see the crate docs).
pub struct PluginLaw {
    lib: Arc<PluginLibrary>,
    /// The instance (`create`'s), or null before it.
    instance: *mut c_void,
    /// The host table handed to `create` (`Box::into_raw`, freed on drop).
    services: *mut PpcHost,
    /// The host context the table points at (`Box::into_raw`, freed on drop).
    host: *mut HostCtx,
    /// The last failure's message (from `last_error`), `error_len` bytes.
    error: [u8; ERROR_CAPACITY],
    error_len: usize,
    dof: usize,
}

// SAFETY: an instance is used by one thread at a time (`&mut self` for every call into the
// plugin), which is all the ABI asks; its raw pointers point into its own boxes or the
// library, which `lib` keeps loaded.
unsafe impl Send for PluginLaw {}
// SAFETY: no `&self` method calls into the plugin or writes anything: they read the static
// table and the law's own error buffer.
unsafe impl Sync for PluginLaw {}

impl std::fmt::Debug for PluginLaw {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "PluginLaw({})", self.lib.name)
    }
}

impl Drop for PluginLaw {
    fn drop(&mut self) {
        if !self.instance.is_null() {
            let destroy = self.lib.table().destroy.expect("checked in open");
            // SAFETY: the instance came from this library's `create` and is destroyed once.
            unsafe { destroy(self.instance) };
        }
        // SAFETY: both came from `Box::into_raw` in `instantiate` and are freed once, after
        // the plugin's last use of them.
        unsafe {
            drop(Box::from_raw(self.services));
            drop(Box::from_raw(self.host));
        }
    }
}

impl PluginLaw {
    /// Keeps the law's `last_error` text (allocation-free).
    fn keep_error(&mut self) {
        self.error_len = 0;
        if let Some(last_error) = self.lib.table().last_error {
            let mut buf = [0 as c_char; ERROR_CAPACITY];
            // SAFETY: the instance is live; `buf` has ERROR_CAPACITY bytes.
            let _ = unsafe { last_error(self.instance, buf.as_mut_ptr(), ERROR_CAPACITY) };
            buf[ERROR_CAPACITY - 1] = 0;
            let len = buf.iter().position(|&c| c == 0).unwrap_or(0);
            for (d, s) in self.error.iter_mut().zip(&buf[..len]) {
                *d = *s as u8;
            }
            // Cut at the last whole UTF-8 character.
            self.error_len = match std::str::from_utf8(&self.error[..len]) {
                Ok(_) => len,
                Err(e) => e.valid_up_to(),
            };
        }
    }
}

impl ControlLaw for PluginLaw {
    fn name(&self) -> &str {
        &self.lib.name
    }

    fn dof(&self) -> usize {
        self.dof
    }

    fn reference_time(&self, t: f64, stamp: f64) -> f64 {
        if self.lib.table().reference_time == REFERENCE_AT_STAMP {
            stamp
        } else {
            t
        }
    }

    fn history_window(&self) -> Option<f64> {
        let w = self.lib.table().history_window;
        (w >= 0.0).then_some(w)
    }

    fn reset(&mut self) {
        if let Some(reset) = self.lib.table().reset {
            // SAFETY: the instance is live.
            let _ = unsafe { reset(self.instance) };
        }
    }

    fn update(
        &mut self,
        x: &ControlInput<'_>,
        history: &mut CommandHistory,
        u: &mut [f64],
    ) -> StepStatus {
        let input = PpcLawInput {
            t: x.t,
            stamp: x.stamp,
            q: x.q.as_ptr(),
            qd: x.qd.as_ptr(),
            q_ref: x.q_ref.as_ptr(),
            qd_ref: x.qd_ref.as_ptr(),
            qdd_ref: x.qdd_ref.as_ptr(),
            dof: self.dof,
        };
        let update = self.lib.table().update.expect("checked in open");
        // SAFETY: `host` is live (freed on drop only); no other reference to it exists now.
        unsafe { (*self.host).history = history };
        // SAFETY: the instance is live; every array of `input` and `u` has `dof` entries (the
        // component checked the lengths); `history` outlives the call and is reached only
        // through the host context while the law runs.
        let code = unsafe { update(self.instance, &input, u.as_mut_ptr()) };
        // SAFETY: as above.
        unsafe { (*self.host).history = std::ptr::null_mut() };
        if code == 0 {
            StepStatus::Ok
        } else {
            self.keep_error();
            StepStatus::Failed { code }
        }
    }

    fn failure(&self) -> Option<&str> {
        (self.error_len > 0)
            .then(|| std::str::from_utf8(&self.error[..self.error_len]).unwrap_or(""))
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_tables_are_the_headers_layout_on_64_bit_linux() {
        // The sizes a C compiler gives the header's structs (checked with gcc on x86_64).
        assert_eq!(std::mem::size_of::<super::PpcLawVTable>(), 72);
        assert_eq!(std::mem::size_of::<super::PpcLawSetup>(), 72);
        assert_eq!(std::mem::size_of::<super::PpcLawInput>(), 64);
        assert_eq!(std::mem::size_of::<super::PpcHost>(), 40);
        assert!(super::HEADER.contains("#define PPC_LAW_ABI_VERSION 1u"));
    }
}
