//! `[robot]` and `[nominal]`: the true robot and the observer's nominal model (SPEC 6 for the
//! closed-form two-link arm; URDF serial chains), with their gravity and mass scales, and the
//! check that the mass matrix is positive definite (a physical plant).

use std::collections::BTreeMap;
use std::path::Path;

use ppc_dynamics::{InertiaConvention, Model, ModelError, TwoLinkParams, builtin_names};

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
            Some(name) => match builtin_names().into_iter().find(|b| *b == name) {
                Some(b) => RobotKind::Builtin(b),
                None => {
                    self.push(
                        Problem::new(format!("{table}.kind"), format!("\"{name}\""), "is not a known robot")
                            .fix(format!(
                                "use one of: {} (built in; two_link is the paper's arm in closed form), or kind = \"urdf\" with urdf = \"path/to/robot.urdf\"",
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
        base: &Path,
    ) -> Option<(Model, Option<String>)> {
        let loaded = match (kind, urdf) {
            (RobotKind::Builtin(name), _) => Model::builtin(name).map(|m| (m, None)),
            (RobotKind::Urdf, Some(file)) => {
                let path = base.join(file);
                let path = path
                    .canonicalize()
                    .or_else(|_| std::path::absolute(&path))
                    .unwrap_or(path);
                Model::from_urdf_file(&path).map(|m| (m, Some(path.display().to_string())))
            }
            _ => return None,
        };
        match loaded {
            Ok(m) => Some(m),
            Err(e) => {
                let key = match kind {
                    RobotKind::Urdf => format!("{table}.urdf"),
                    _ => format!("{table}.kind"),
                };
                let value = format!("\"{}\"", urdf.unwrap_or(kind.name()));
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
        let robot_base = if kind == RobotKind::TwoLink {
            out.dof = Some(2);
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
            let Some((m, path)) = self.chain("robot", kind, r.urdf.as_deref(), base) else {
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
        let nominal_base = if nominal_kind == RobotKind::TwoLink {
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
                self.chain("nominal", nominal_kind, n.urdf.as_deref(), base)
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
            if let Some(worst) = indefinite(model, &mut data, probe) {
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
}

impl RobotKind {
    fn name(self) -> &'static str {
        match self {
            RobotKind::TwoLink => "two_link",
            RobotKind::Builtin(name) => name,
            RobotKind::Urdf => "urdf",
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
    let n = &mut scenario.nominal;
    if let Some(kind) = models.nominal_kind {
        n.kind = Some(kind.name().to_string());
    }
    if models.nominal_urdf.is_some() {
        n.urdf.clone_from(&models.nominal_urdf);
    }
}

/// The smallest Cholesky pivot of `M(q)` when it is not positive definite (relative to the
/// largest diagonal entry, with a tolerance of `1e-12`), else `None`.
fn indefinite(model: &Model, data: &mut ppc_dynamics::Data, q: &[f64]) -> Option<f64> {
    let n = model.dof();
    model.compute_mass_matrix(data, q);
    let mut m = data.mass.clone();
    let scale = (0..n).map(|i| m[i * n + i].abs()).fold(0.0, f64::max);
    if !(scale > 0.0 && scale.is_finite()) {
        return Some(scale);
    }
    // Shift by -1e-12 scale: a pivot that survives it is positive beyond rounding.
    for i in 0..n {
        m[i * n + i] -= 1e-12 * scale;
    }
    if ppc_dynamics::linalg::cholesky_in_place(&mut m, n) {
        return None;
    }
    // Report the first non-positive pivot of the unshifted matrix.
    let mut m = data.mass.clone();
    let mut worst = f64::NAN;
    for j in 0..n {
        let mut d = m[j * n + j];
        for k in 0..j {
            d -= m[j * n + k] * m[j * n + k];
        }
        if !(d > 1e-12 * scale) {
            worst = d;
            break;
        }
        let l = d.sqrt();
        m[j * n + j] = l;
        for i in (j + 1)..n {
            let mut s = m[i * n + j];
            for k in 0..j {
                s -= m[i * n + k] * m[j * n + k];
            }
            m[i * n + j] = s / l;
        }
    }
    Some(worst)
}
