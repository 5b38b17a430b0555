//! `[robot]` and `[nominal]`: the true robot and the observer's nominal model (SPEC 6 for the
//! closed-form two-link arm; URDF serial chains), with their gravity and mass scales, and the
//! check that the mass matrix is positive definite (a physical plant).

use std::collections::BTreeMap;
use std::path::Path;

use ppc_dynamics::{
    InertiaConvention, Model, ModelError, TwoLinkParams, UrdfOptions, builtin_names,
};

use super::check::{Validator, fmt, list};
use crate::error::Problem;
use crate::scenario::*;

impl Validator<'_> {
    /// The kind of model a `[robot]` or `[nominal]` table names (`kind`, `urdf`).
    fn kind(&mut self, table: &str, kind: Option<&str>, urdf: Option<&str>) -> Option<RobotKind> {
        let k = match kind {
            None if urdf.is_some() => RobotKind::Urdf,
            None | Some("two_link") => RobotKind::TwoLink,
            Some("urdf") => RobotKind::Urdf,
            Some("mujoco") if table == "robot" => RobotKind::Mujoco,
            Some("mujoco") => {
                self.push(
                    Problem::new(format!("{table}.kind"), "\"mujoco\"", "cannot be a nominal model: the observer and the model-based controllers evaluate one of ppc's own models (in real time, without allocation)")
                        .fix("name the MuJoCo robot's model as ppc knows it: nominal.kind = \"two_link\", a built-in robot, or nominal.urdf = \"robot.urdf\""),
                );
                return None;
            }
            Some(name) => match builtin_names().into_iter().find(|b| *b == name) {
                Some(b) => RobotKind::Builtin(b),
                None => {
                    self.push(
                        Problem::new(format!("{table}.kind"), format!("\"{name}\""), "is not a known robot")
                            .fix(format!(
                                "use one of: {} (built in; two_link is the paper's arm in closed form), kind = \"urdf\" with urdf = \"path/to/robot.urdf\", or kind = \"mujoco\" with model = \"path/to/robot.xml\"",
                                builtin_names().join(", ")
                            )),
                    );
                    return None;
                }
            },
        };
        match (k, urdf) {
            (RobotKind::Urdf, None) => {
                self.push(
                    Problem::new(
                        format!("{table}.urdf"),
                        "",
                        "is missing: kind = \"urdf\" needs the URDF file",
                    )
                    .fix(format!(
                        "add urdf = \"path/to/robot.urdf\" (relative to the scenario file) under [{table}], or name a built-in robot: {}",
                        builtin_names().join(", ")
                    )),
                );
                None
            }
            (RobotKind::Urdf, Some(_)) | (_, None) => Some(k),
            (_, Some(path)) => {
                self.push(
                    Problem::new(
                        format!("{table}.urdf"),
                        format!("\"{path}\""),
                        format!(
                            "is only used with kind = \"urdf\" (kind is \"{}\")",
                            k.name()
                        ),
                    )
                    .fix(format!("remove it, or set {table}.kind = \"urdf\"")),
                );
                None
            }
        }
    }

    /// Rejects `tip` and `lock` on a table whose model is the closed-form arm.
    fn no_urdf_keys(&mut self, table: &str, tip: bool, lock: bool) {
        for (key, present) in [("tip", tip), ("lock", lock)] {
            if present {
                self.push(
                    Problem::new(
                        format!("{table}.{key}"),
                        "",
                        "is an option of URDF robots; the closed-form two-link arm has no URDF tree",
                    )
                    .fix(format!("remove it, or use {table}.kind = \"two_link_urdf\" (the same arm as a URDF)")),
                );
            }
        }
    }

    /// Rejects the closed-form arm's parameters on a table whose model is a URDF chain.
    fn no_two_link_keys(&mut self, table: &str, kind: RobotKind, given: [(&str, bool); 4]) {
        for (key, present) in given {
            if present {
                self.push(
                    Problem::new(
                        format!("{table}.{key}"),
                        "",
                        format!(
                            "is a parameter of the closed-form two-link arm (kind = \"two_link\"); the {table} model is the URDF robot \"{}\", whose masses, lengths and inertias come from its URDF",
                            kind.name()
                        ),
                    )
                    .fix(format!(
                        "remove it; to change a link's mass use {table}.mass_scale = {{ <link name> = factor }}, or give another URDF"
                    )),
                );
            }
        }
    }

    /// Loads a built-in or URDF-file chain; for a file, also its absolute path.
    fn chain(
        &mut self,
        table: &str,
        kind: RobotKind,
        urdf: Option<&str>,
        options: &UrdfOptions,
        base: &Path,
    ) -> Option<(Model, Option<String>)> {
        for (name, v) in &options.locked {
            if !v.is_finite() {
                self.push(
                    Problem::new(
                        format!("{table}.lock.{name}"),
                        fmt(*v),
                        "must be a finite joint value",
                    )
                    .fix("give the joint's position in rad (revolute) or m (prismatic)"),
                );
                return None;
            }
        }
        let loaded = match (kind, urdf) {
            (RobotKind::Builtin(name), _) => Model::builtin_with(name, options).map(|m| (m, None)),
            (RobotKind::Urdf, Some(file)) => {
                let path = base.join(file);
                let path = path
                    .canonicalize()
                    .or_else(|_| std::path::absolute(&path))
                    .unwrap_or(path);
                Model::from_urdf_file_with(&path, options)
                    .map(|m| (m, Some(path.display().to_string())))
            }
            _ => return None,
        };
        match loaded {
            Ok(m) => Some(m),
            Err(e) => {
                let key = match (&e, kind) {
                    (ModelError::UnknownTip { .. } | ModelError::AmbiguousTip { .. }, _) => {
                        format!("{table}.tip")
                    }
                    (ModelError::UnknownLockedJoint { .. } | ModelError::BadLock { .. }, _) => {
                        format!("{table}.lock")
                    }
                    (_, RobotKind::Urdf) => format!("{table}.urdf"),
                    _ => format!("{table}.kind"),
                };
                let value = if key.ends_with(".tip") {
                    format!("\"{}\"", options.tip.as_deref().unwrap_or(""))
                } else if key.ends_with(".lock") {
                    let items: Vec<String> = options
                        .locked
                        .iter()
                        .map(|(k, v)| format!("{k} = {}", fmt(*v)))
                        .collect();
                    format!("{{ {} }}", items.join(", "))
                } else {
                    format!("\"{}\"", urdf.unwrap_or(kind.name()))
                };
                let mut p = Problem::new(key, value, format!("cannot be loaded: {e}"));
                if matches!(e, ModelError::Io { .. }) {
                    let dir = std::path::absolute(base).unwrap_or_else(|_| base.to_path_buf());
                    p = p.fix(format!(
                        "a relative path is relative to the scenario file's directory, {}",
                        dir.display()
                    ));
                }
                self.push(p);
                None
            }
        }
    }

    /// Sets a chain's gravity to `(0, 0, -g)` (the closed-form arm has its `g` already).
    fn gravity(&mut self, table: &str, model: Model, g: f64, own: bool) -> Option<Model> {
        if model.two_link_params().is_some() {
            return Some(model);
        }
        if !g.is_finite() {
            if own {
                self.finite(&format!("{table}.g"), g);
            }
            return None;
        }
        match model.with_gravity([0.0, 0.0, -g]) {
            Ok(m) => Some(m),
            Err(e) => {
                self.push(Problem::new(format!("{table}.g"), fmt(g), e.to_string()));
                None
            }
        }
    }

    /// Applies `mass_scale` (in link-name order). `origin` says whose table it is.
    fn mass_scale(
        &mut self,
        table: &str,
        mut model: Model,
        scale: Option<&BTreeMap<String, f64>>,
        origin: ScaleOrigin,
    ) -> Option<Model> {
        let before = self.problems.len();
        for (link, &factor) in scale.into_iter().flatten() {
            let key = format!("{table}.mass_scale.{link}");
            if !(factor > 0.0 && factor.is_finite()) {
                if origin == ScaleOrigin::Own {
                    self.push(
                        Problem::new(key, fmt(factor), "must be a finite factor > 0")
                            .fix("e.g. 1.5 for a link 50 % heavier than its model"),
                    );
                }
                continue;
            }
            match model.clone().with_mass_scale(link, factor) {
                Ok(m) => model = m,
                Err(e) => match origin {
                    ScaleOrigin::Own => self.push(
                        Problem::new(key, fmt(factor), e.to_string())
                            .fix("use one of the movable links listed (URDF link names)"),
                    ),
                    ScaleOrigin::CopiedOtherModel => self.push(
                        Problem::new(
                            "nominal.mass_scale",
                            "",
                            format!("is omitted, so robot.mass_scale is copied, but {e}"),
                        )
                        .fix("give nominal.mass_scale explicitly ({} for none)"),
                    ),
                    ScaleOrigin::CopiedSameModel => {}
                },
            }
        }
        (self.problems.len() == before).then_some(model)
    }

    /// The true robot and the nominal model (SPEC 6 for the two-link arm; URDF chains).
    pub(crate) fn models(&mut self, r: &RobotSpec, n: &NominalSpec, base: &Path) -> Models {
        let mut out = Models::default();
        let Some(kind) = self.kind("robot", r.kind.as_deref(), r.urdf.as_deref()) else {
            return out;
        };
        out.robot_kind = Some(kind);
        if kind != RobotKind::Mujoco
            && let Some(model) = &r.model
        {
            self.push(
                Problem::new(
                    "robot.model",
                    format!("\"{model}\""),
                    format!(
                        "is only used with kind = \"mujoco\" (kind is \"{}\")",
                        kind.name()
                    ),
                )
                .fix("remove it, or set robot.kind = \"mujoco\""),
            );
            return out;
        }
        let robot_base = if kind == RobotKind::Mujoco {
            self.no_mujoco_keys(r);
            out.mujoco = self.mujoco_robot(r.model.as_deref(), base);
            out.dof = out.mujoco.as_ref().map(|m| m.dof);
            None
        } else if kind == RobotKind::TwoLink {
            out.dof = Some(2);
            self.no_urdf_keys("robot", r.tip.is_some(), r.lock.is_some());
            self.two_link(
                "robot",
                [true; 4],
                r.g,
                r.inertia.unwrap_or_default(),
                r.mass.as_deref().unwrap_or(&TWO_LINK_MASS),
                r.length.as_deref().unwrap_or(&TWO_LINK_LENGTH),
                r.link_inertia.as_deref().unwrap_or(&TWO_LINK_INERTIA),
            )
        } else {
            self.no_two_link_keys(
                "robot",
                kind,
                [
                    ("inertia", r.inertia.is_some()),
                    ("mass", r.mass.is_some()),
                    ("length", r.length.is_some()),
                    ("link_inertia", r.link_inertia.is_some()),
                ],
            );
            let options = urdf_options(r.tip.as_deref(), r.lock.as_ref());
            let Some((m, path)) = self.chain("robot", kind, r.urdf.as_deref(), &options, base)
            else {
                return out;
            };
            out.dof = Some(m.dof());
            out.robot_urdf = path;
            Some(m)
        };
        out.robot = robot_base
            .clone()
            .and_then(|m| self.gravity("robot", m, r.g, true))
            .and_then(|m| self.mass_scale("robot", m, r.mass_scale.as_ref(), ScaleOrigin::Own));

        // The nominal model: another one if nominal.kind / nominal.urdf say so, else the robot's.
        let other = n.kind.is_some() || n.urdf.is_some();
        if kind == RobotKind::Mujoco && !other {
            self.push(
                Problem::new(
                    "nominal.kind",
                    "",
                    "is missing: with robot.kind = \"mujoco\" the observer's and the controllers' nominal model must be named (ppc evaluates its own models in the real-time loop, not MuJoCo's)",
                )
                .fix("add [nominal] with kind = \"two_link\" (the paper's arm), a built-in robot, or urdf = \"robot.urdf\": the robot of the MJCF file as ppc models it"),
            );
            return out;
        }
        let nominal_kind = if other {
            match self.kind("nominal", n.kind.as_deref(), n.urdf.as_deref()) {
                Some(k) => k,
                None => return out,
            }
        } else {
            kind
        };
        out.nominal_kind = other.then_some(nominal_kind);
        let g = n.g.unwrap_or(r.g);
        let (scale, origin) = match (&n.mass_scale, other) {
            (Some(s), _) => (Some(s), ScaleOrigin::Own),
            (None, false) => (r.mass_scale.as_ref(), ScaleOrigin::CopiedSameModel),
            (None, true) => (r.mass_scale.as_ref(), ScaleOrigin::CopiedOtherModel),
        };
        if !other && (n.tip.is_some() || n.lock.is_some()) {
            self.push(
                Problem::new(
                    if n.tip.is_some() { "nominal.tip" } else { "nominal.lock" },
                    "",
                    "is only used when [nominal] names its own URDF model (nominal.kind / nominal.urdf); without them the nominal model is the robot's, with its tip and locks",
                )
                .fix("remove it, or give nominal.kind = \"urdf\" and nominal.urdf"),
            );
        }
        let nominal_base = if nominal_kind == RobotKind::TwoLink {
            if other {
                self.no_urdf_keys("nominal", n.tip.is_some(), n.lock.is_some());
            }
            // Omitted parameters copy the robot's (the paper's if the robot is a URDF chain).
            self.two_link(
                "nominal",
                [
                    n.g.is_some(),
                    n.mass.is_some(),
                    n.length.is_some(),
                    n.link_inertia.is_some(),
                ],
                g,
                n.inertia.or(r.inertia).unwrap_or_default(),
                n.mass
                    .as_deref()
                    .or(r.mass.as_deref())
                    .unwrap_or(&TWO_LINK_MASS),
                n.length
                    .as_deref()
                    .or(r.length.as_deref())
                    .unwrap_or(&TWO_LINK_LENGTH),
                n.link_inertia
                    .as_deref()
                    .or(r.link_inertia.as_deref())
                    .unwrap_or(&TWO_LINK_INERTIA),
            )
        } else {
            self.no_two_link_keys(
                "nominal",
                nominal_kind,
                [
                    ("inertia", n.inertia.is_some()),
                    ("mass", n.mass.is_some()),
                    ("length", n.length.is_some()),
                    ("link_inertia", n.link_inertia.is_some()),
                ],
            );
            if other {
                let options = urdf_options(n.tip.as_deref(), n.lock.as_ref());
                self.chain("nominal", nominal_kind, n.urdf.as_deref(), &options, base)
                    .map(|(m, path)| {
                        out.nominal_urdf = path;
                        m
                    })
            } else {
                robot_base
            }
        };
        out.nominal = nominal_base
            .and_then(|m| self.gravity("nominal", m, g, n.g.is_some()))
            .and_then(|m| self.mass_scale("nominal", m, scale, origin));
        if kind == RobotKind::Mujoco {
            // Our plant is not used: the robot's model is the nominal one (Config::robot).
            match (&out.mujoco, &out.nominal) {
                (Some(mj), Some(nominal)) if mj.dof != nominal.dof() => {
                    let (key, value) = match &n.urdf {
                        Some(u) => ("nominal.urdf", format!("\"{u}\"")),
                        None => ("nominal.kind", format!("\"{}\"", nominal_kind.name())),
                    };
                    self.push(
                        Problem::new(
                            key,
                            value,
                            format!(
                                "the nominal model `{}` has {} joints but the MuJoCo model {} has {}",
                                nominal.name(),
                                nominal.dof(),
                                mj.path.display(),
                                mj.dof
                            ),
                        )
                        .fix("name a model of the robot in the MJCF file"),
                    );
                    out.nominal = None;
                }
                _ => out.robot = out.nominal.clone(),
            }
            return out;
        }
        if let (Some(robot), Some(nominal)) = (&out.robot, &out.nominal)
            && robot.dof() != nominal.dof()
        {
            let (key, value) = match &n.urdf {
                Some(u) => ("nominal.urdf", format!("\"{u}\"")),
                None => ("nominal.kind", format!("\"{}\"", nominal_kind.name())),
            };
            self.push(
                Problem::new(
                    key,
                    value,
                    format!(
                        "the nominal model `{}` has {} joints but the robot `{}` has {}",
                        nominal.name(),
                        nominal.dof(),
                        robot.name(),
                        robot.dof()
                    ),
                )
                .fix("name a model of the same robot, or omit nominal.kind and nominal.urdf to copy the robot"),
            );
            out.nominal = None;
        }
        out
    }

    /// The closed-form arm of `table`; `own` says which of `g`, `mass`, `length`,
    /// `link_inertia` the table itself sets: problems with values copied from `[robot]` were
    /// reported for the robot and are not repeated.
    #[allow(clippy::too_many_arguments)]
    fn two_link(
        &mut self,
        table: &str,
        own: [bool; 4],
        g: f64,
        inertia: InertiaSpec,
        mass: &[f64],
        length: &[f64],
        link_inertia: &[f64],
    ) -> Option<Model> {
        let mut found: Vec<(usize, Problem)> = Vec::new();
        if !g.is_finite() {
            found.push((
                0,
                Problem::new(format!("{table}.g"), fmt(g), "must be a finite number"),
            ));
        }
        for (slot, key, x) in [
            (1, "mass", mass),
            (2, "length", length),
            (3, "link_inertia", link_inertia),
        ] {
            if x.len() != 2 {
                found.push((
                    slot,
                    Problem::new(
                        format!("{table}.{key}"),
                        list(x),
                        format!("has {} entries; the two-link arm needs 2", x.len()),
                    )
                    .fix("give two values, one per link"),
                ));
                continue;
            }
            for (i, &xi) in x.iter().enumerate() {
                if !(xi > 0.0 && xi.is_finite()) {
                    found.push((
                        slot,
                        Problem::new(
                            format!("{table}.{key}[{}]", i + 1),
                            fmt(xi),
                            "must be finite and > 0",
                        )
                        .fix("the paper's arm: mass = [0.8, 0.5], length = [0.4, 0.2], link_inertia = [0.6, 0.4]"),
                    ));
                }
            }
        }
        if !found.is_empty() {
            for (slot, p) in found {
                if own[slot] {
                    self.push(p);
                }
            }
            return None;
        }
        let p = TwoLinkParams {
            m1: mass[0],
            m2: mass[1],
            l1: length[0],
            l2: length[1],
            i1: link_inertia[0],
            i2: link_inertia[1],
            g,
            inertia: match inertia {
                InertiaSpec::Standard => InertiaConvention::Standard,
                InertiaSpec::Literal => InertiaConvention::Literal,
            },
        };
        match Model::two_link(p) {
            Ok(m) => Some(m),
            Err(e) => {
                if own.iter().any(|o| *o) {
                    self.push(Problem::new(table, "", e.to_string()));
                }
                None
            }
        }
    }

    /// Refuses a model whose mass matrix is not positive definite at `q` (a non-physical
    /// plant: e.g. the literal inertia reading with small masses on long links) and, for the
    /// closed-form arm, at any `q2` (its `M` depends on `cos q2` only).
    pub(crate) fn positive_definite(&mut self, table: &str, key: &str, model: &Model, q: &[f64]) {
        let mut data = model.new_data();
        let mut probes: Vec<Vec<f64>> = vec![q.to_vec()];
        if model.two_link_params().is_some() && q.len() == 2 {
            probes.extend((0..=32).map(|k| vec![0.0, std::f64::consts::PI * k as f64 / 16.0]));
        }
        for probe in &probes {
            if !model.is_mass_matrix_positive_definite(&mut data, probe) {
                let worst = model.mass_matrix_min_pivot(&mut data, probe);
                let at = if probe == q {
                    "q(0)".to_string()
                } else {
                    format!("q = {}", list(probe))
                };
                self.push(
                    Problem::new(
                        key,
                        "",
                        format!(
                            "the {table} model `{}` has a mass matrix M({at}) that is not positive definite (pivot {} in its Cholesky factorisation): no physical robot has it",
                            model.name(),
                            fmt(worst)
                        ),
                    )
                    .fix(format!("check the {table}'s masses, lengths and inertias (with the literal inertia reading, small masses on long links make M indefinite: use inertia = \"standard\")")),
                );
                return;
            }
        }
    }
}

/// The model a `[robot]` or `[nominal]` table names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum RobotKind {
    /// The paper's arm in closed form.
    TwoLink,
    /// A built-in URDF robot (`ppc_dynamics::builtin_names`).
    Builtin(&'static str),
    /// A URDF file.
    Urdf,
    /// An MJCF file stepped by MuJoCo (`robot.model`).
    Mujoco,
}

impl RobotKind {
    fn name(self) -> &'static str {
        match self {
            RobotKind::TwoLink => "two_link",
            RobotKind::Builtin(name) => name,
            RobotKind::Urdf => "urdf",
            RobotKind::Mujoco => "mujoco",
        }
    }
}

/// Whose `mass_scale` a model gets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ScaleOrigin {
    /// The table's own.
    Own,
    /// The robot's, copied into a nominal model that is the robot's (its errors are reported
    /// once, for the robot).
    CopiedSameModel,
    /// The robot's, copied into another nominal model.
    CopiedOtherModel,
}

/// What [`Validator::models`] found.
#[derive(Debug, Default)]
pub(crate) struct Models {
    pub(crate) robot: Option<Model>,
    pub(crate) nominal: Option<Model>,
    /// Joints of the robot, when known (also when its parameters are bad).
    pub(crate) dof: Option<usize>,
    pub(crate) robot_kind: Option<RobotKind>,
    /// `Some` when `[nominal]` names its own model.
    pub(crate) nominal_kind: Option<RobotKind>,
    /// Absolute paths of the URDF files loaded.
    pub(crate) robot_urdf: Option<String>,
    pub(crate) nominal_urdf: Option<String>,
    /// The MuJoCo robot, checked.
    pub(crate) mujoco: Option<super::mujoco::MujocoRobot>,
}

/// Writes the models' resolved keys into the scenario: the robot's kind, absolute URDF paths
/// (the resolved scenario reruns from any directory, e.g. a run's output directory), and for
/// the closed-form arm its parameters with their defaults filled in.
pub(crate) fn resolve_models(scenario: &mut Scenario, models: &Models) {
    let r = &mut scenario.robot;
    if let Some(kind) = models.robot_kind {
        r.kind = Some(kind.name().to_string());
        if kind == RobotKind::TwoLink {
            r.inertia = Some(r.inertia.unwrap_or_default());
            r.mass.get_or_insert_with(|| TWO_LINK_MASS.to_vec());
            r.length.get_or_insert_with(|| TWO_LINK_LENGTH.to_vec());
            r.link_inertia
                .get_or_insert_with(|| TWO_LINK_INERTIA.to_vec());
        }
    }
    if models.robot_urdf.is_some() {
        r.urdf.clone_from(&models.robot_urdf);
    }
    if let Some(mj) = &models.mujoco {
        r.model = Some(mj.path.display().to_string());
    }
    if let Some(robot) = &models.robot
        && robot.two_link_params().is_none()
        && models.mujoco.is_none()
    {
        r.tip = robot.tip_link().map(str::to_string);
        r.lock = resolved_lock(robot);
    }
    let n = &mut scenario.nominal;
    if let Some(kind) = models.nominal_kind {
        n.kind = Some(kind.name().to_string());
    }
    if models.nominal_urdf.is_some() {
        n.urdf.clone_from(&models.nominal_urdf);
    }
    if models.nominal_kind.is_some()
        && let Some(nominal) = &models.nominal
        && nominal.two_link_params().is_none()
    {
        n.tip = nominal.tip_link().map(str::to_string);
        n.lock = resolved_lock(nominal);
    }
}

/// The loading options of a `[robot]` or `[nominal]` table.
fn urdf_options(tip: Option<&str>, lock: Option<&BTreeMap<String, f64>>) -> UrdfOptions {
    UrdfOptions {
        tip: tip.map(str::to_string),
        locked: lock.cloned().unwrap_or_default(),
    }
}

/// Every locked joint of a chain with its value, but those that follow a master (`<mimic>`):
/// the `lock` table that reproduces the model.
fn resolved_lock(model: &Model) -> Option<BTreeMap<String, f64>> {
    let lock: BTreeMap<String, f64> = model
        .locked_joints()
        .iter()
        .filter(|(name, _)| !model.mimic_joints().contains(name))
        .cloned()
        .collect();
    (!lock.is_empty()).then_some(lock)
}
