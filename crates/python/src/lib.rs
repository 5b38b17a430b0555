//! Python bindings of ppc: the extension module `ppc._ppc` behind the Python package `ppc`
//! (`crates/python/python/ppc`). Every object wraps the Rust components themselves, never a
//! re-implementation:
//!
//! - `run`, `check`: a scenario (a path, a dict in the scenario format turned into TOML text
//!   and validated exactly as a file, or the built-in paper scenario) through
//!   [`ppc_sim::Config::load`] and [`ppc_sim::Simulator::run`] with the recorder and the
//!   metrics probe, or, with an output directory, [`ppc_run`] (what `ppc run` calls);
//! - `Simulator`: [`ppc_sim::Simulator`] tick by tick;
//! - `Controller`, `Observer`, `Status`: [`ppc_control::ControllerComponent`] and
//!   [`ppc_control::ObserverComponent`], configured from a validated scenario's
//!   configurations (`Config::controller`, `Config::observer`) or from plain parameters;
//! - `Model`: [`ppc_dynamics::Model`];
//! - `SweepPlan`: [`ppc_sweep::Sweep`], run in ranges (the Dask tasks of `ppc.sweep`);
//! - `margin`: [`ppc_tune::margin::MarginSearch`];
//! - `controller=`: a Python object (or a factory of them) as a [`ppc_control::ControlLaw`]
//!   ([`law`]), through [`ppc_sim::Config::with_law`] and [`ppc_run`] as a Rust law.
//!
//! Long calls release the GIL and stop on Ctrl-C ([`interrupt`]). Errors are the Python
//! exceptions of `ppc._errors`, with the CLI's messages ([`errors`]).

use pyo3::prelude::*;

pub mod components;
pub mod convert;
pub mod errors;
pub mod interrupt;
pub mod law;
pub mod margin;
pub mod model;
pub mod run;
pub mod simulator;
pub mod source;
pub mod sweep;

/// The native part of the `ppc` package (import `ppc`, not this module).
#[pymodule]
fn _ppc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(run::check, m)?)?;
    m.add_function(wrap_pyfunction!(margin::margin, m)?)?;
    m.add_function(wrap_pyfunction!(run::check_toml, m)?)?;
    m.add_function(wrap_pyfunction!(run::column_names, m)?)?;
    m.add_function(wrap_pyfunction!(components::code_name, m)?)?;
    m.add_class::<simulator::Simulator>()?;
    m.add_class::<components::Controller>()?;
    m.add_class::<components::Observer>()?;
    m.add_class::<components::Status>()?;
    m.add_class::<model::Model>()?;
    m.add_class::<sweep::SweepPlan>()?;
    m.add("VERSION", env!("CARGO_PKG_VERSION"))?;
    m.add("CANCEL_CHECK_TICKS", ppc_sim::CANCEL_CHECK_TICKS)?;
    m.add("BUILTIN_ROBOTS", ppc_dynamics::builtin_names().to_vec())?;
    Ok(())
}
