//! `ppc.Model`: a robot's dynamics `M(q) qdd + C(q, qd) qd + G(q) = tau`
//! ([`ppc_dynamics::Model`]) as numpy arrays.

use std::collections::BTreeMap;
use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyString;

use ppc_dynamics::{Data, UrdfOptions};

use crate::convert::{array, matrix, read_vec, type_name};
use crate::errors::model_error;
use crate::source::load;

/// A robot model: a built-in name (`"two_link"`, the paper's arm in closed form;
/// `"two_link_urdf"`, `"planar3"`, `"ur5"`, `"panda"`) or a URDF file (a path), with the
/// chain's `tip` link and `lock`ed joints for a URDF tree, and gravity `g` [m/s^2] (default
/// 9.81; 0 switches it off). A URDF that does not load raises `ppc.ModelError` with the
/// dynamics crate's reason.
#[pyclass(module = "ppc._ppc")]
pub struct Model {
    model: ppc_dynamics::Model,
    data: Data,
    q: Vec<f64>,
    qd: Vec<f64>,
    v: Vec<f64>,
}

impl Model {
    /// The Rust model.
    pub fn inner(&self) -> &ppc_dynamics::Model {
        &self.model
    }

    fn wrap(model: ppc_dynamics::Model) -> Model {
        let n = model.dof();
        Model {
            data: model.new_data(),
            model,
            q: vec![0.0; n],
            qd: vec![0.0; n],
            v: vec![0.0; n],
        }
    }

    fn read(&mut self, q: &Bound<'_, PyAny>, qd: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let n = self.model.dof();
        read_vec(q, "q", n, &mut self.q)?;
        if let Some(qd) = qd {
            read_vec(qd, "qd", n, &mut self.qd)?;
        }
        Ok(())
    }
}

#[pymethods]
impl Model {
    #[new]
    #[pyo3(signature = (robot, *, tip=None, lock=None, g=None))]
    fn new(
        py: Python<'_>,
        robot: &Bound<'_, PyAny>,
        tip: Option<String>,
        lock: Option<BTreeMap<String, f64>>,
        g: Option<f64>,
    ) -> PyResult<Model> {
        let mut options = UrdfOptions::default();
        if let Some(t) = &tip {
            options = options.with_tip(t);
        }
        for (joint, value) in lock.unwrap_or_default() {
            options = options.with_locked(&joint, value);
        }
        let builtin = ppc_dynamics::builtin_names();
        let (model, path) = if robot.is_instance_of::<PyString>()
            && builtin.contains(&robot.extract::<String>()?.as_str())
        {
            let name: String = robot.extract()?;
            (ppc_dynamics::Model::builtin_with(&name, &options), None)
        } else if robot.is_instance_of::<PyString>() || robot.hasattr("__fspath__")? {
            let path: PathBuf = robot.extract()?;
            let looks_like_file = path.extension().is_some() || path.components().count() > 1;
            if !looks_like_file && !path.exists() {
                // Neither a built-in name nor a file: the builtin error lists the names.
                let name = path.display().to_string();
                (ppc_dynamics::Model::builtin_with(&name, &options), None)
            } else {
                let shown = path.display().to_string();
                (
                    ppc_dynamics::Model::from_urdf_file_with(&path, &options),
                    Some(shown),
                )
            }
        } else {
            return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                "robot: expected a built-in name ({}) or a URDF path, got a {}",
                builtin.join(", "),
                type_name(robot)
            )));
        };
        let mut model = model.map_err(|e| model_error(py, &e, path.as_deref()))?;
        if let Some(g) = g {
            let vector = if model.two_link_params().is_some() {
                [0.0, -g, 0.0]
            } else {
                [0.0, 0.0, -g]
            };
            model = model
                .with_gravity(vector)
                .map_err(|e| model_error(py, &e, path.as_deref()))?;
        }
        Ok(Model::wrap(model))
    }

    /// The robot model of a scenario (`which="robot"`, the plant) or its nominal model
    /// (`which="nominal"`, the observer's and the model-based controllers').
    #[staticmethod]
    #[pyo3(signature = (scenario=None, set=None, *, which="robot"))]
    fn from_scenario(
        py: Python<'_>,
        scenario: Option<&Bound<'_, PyAny>>,
        set: Option<&Bound<'_, PyAny>>,
        which: &str,
    ) -> PyResult<Model> {
        let cfg = load(py, scenario, set)?;
        match which {
            "robot" => Ok(Model::wrap(cfg.robot().clone())),
            "nominal" => Ok(Model::wrap(cfg.nominal().clone())),
            other => Err(pyo3::exceptions::PyValueError::new_err(format!(
                "which = {other:?}: expected \"robot\" or \"nominal\""
            ))),
        }
    }

    /// Number of joints `n`.
    #[getter]
    fn dof(&self) -> usize {
        self.model.dof()
    }

    /// The robot's name (`"two_link"`, or the URDF `<robot name>`).
    #[getter]
    fn name(&self) -> &str {
        self.model.name()
    }

    /// The moving joints' names, from the base outwards.
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.model.joints().iter().map(|j| j.name.clone()).collect()
    }

    /// The chain's tip link (`None` for the closed-form arm).
    #[getter]
    fn tip(&self) -> Option<&str> {
        self.model.tip_link()
    }

    /// The locked joints and their values, `{joint: value}`.
    #[getter]
    fn locked(&self) -> BTreeMap<String, f64> {
        self.model.locked_joints().iter().cloned().collect()
    }

    /// Gravity `(gx, gy, gz)` in the base frame [m/s^2].
    #[getter]
    fn gravity(&self) -> (f64, f64, f64) {
        let g = self.model.gravity_vector();
        (g[0], g[1], g[2])
    }

    /// The mass matrix `M(q)`, `n x n`.
    #[allow(non_snake_case)]
    fn M<'py>(&mut self, py: Python<'py>, q: &Bound<'_, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        self.read(q, None)?;
        self.model.compute_mass_matrix(&mut self.data, &self.q);
        matrix(py, &self.data.mass, self.model.dof())
    }

    /// The Coriolis matrix `C(q, qd)`, `n x n` (`Mdot - 2C` skew-symmetric).
    #[allow(non_snake_case)]
    fn C<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        self.read(q, Some(qd))?;
        self.model
            .compute_coriolis(&mut self.data, &self.q, &self.qd);
        matrix(py, &self.data.coriolis, self.model.dof())
    }

    /// The gravity torques `G(q)`.
    #[allow(non_snake_case)]
    fn G<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        self.read(q, None)?;
        self.model.compute_gravity(&mut self.data, &self.q);
        Ok(array(py, &self.data.gravity))
    }

    /// `C(q, qd) qd + G(q)`.
    fn nle<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        self.read(q, Some(qd))?;
        self.model.compute_nle(&mut self.data, &self.q, &self.qd);
        Ok(array(py, &self.data.nle))
    }

    /// Forward dynamics `qdd = M(q)^-1 (tau - C(q, qd) qd - G(q))`.
    fn forward_dynamics<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        tau: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        self.read(q, Some(qd))?;
        read_vec(tau, "tau", self.model.dof(), &mut self.v)?;
        let qdd = self
            .model
            .forward_dynamics(&mut self.data, &self.q, &self.qd, &self.v);
        Ok(array(py, qdd))
    }

    /// Inverse dynamics `tau = M(q) qdd + C(q, qd) qd + G(q)` (RNEA).
    fn inverse_dynamics<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        qdd: &Bound<'_, PyAny>,
    ) -> PyResult<Bound<'py, numpy::PyArray1<f64>>> {
        self.read(q, Some(qd))?;
        read_vec(qdd, "qdd", self.model.dof(), &mut self.v)?;
        let tau = ppc_dynamics::rnea(&self.model, &mut self.data, &self.q, &self.qd, &self.v);
        Ok(array(py, tau))
    }

    fn __repr__(&self) -> String {
        format!("Model({:?}, dof={})", self.model.name(), self.model.dof())
    }
}
