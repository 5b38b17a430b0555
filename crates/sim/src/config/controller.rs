//! `[controller]`: the law, its gains and its funnels. This validator checks shapes only (one
//! value per joint, kind-specific keys); every range is checked once, by the controller
//! component's constructor (`ppc_control::ControllerComponent::configure`), whose field paths
//! [`super::component_key`] maps back to these keys.

use ppc_control::{
    DEFAULT_CLAMP_AT, Funnel, LawConfig, ModelBasedLaw, OnViolation, PpcConfig, TimeBase, UserLaw,
    VelocityLaw,
};
use ppc_dynamics::Model;

use super::check::Validator;
use super::{DEFAULT_KD, DEFAULT_KP};
use crate::error::Problem;
use crate::scenario::*;

impl Validator<'_> {
    /// The law (over the `nominal` model for the model-based kinds), the position funnels
    /// `lambda_i1` (the prescribed performance, also the yardstick of the true error for every
    /// kind of controller) and the velocity funnels `lambda_i2` (a user law is told both).
    pub(crate) fn controller(
        &mut self,
        c: &ControllerSpec,
        n: usize,
        input_delay_bound: f64,
        nominal: Option<&Model>,
    ) -> (Option<LawConfig>, Vec<Funnel>, Vec<Funnel>) {
        let kp = self.shape("controller.k_position", &c.k_position, n);
        let kv = self.shape("controller.k_velocity", &c.k_velocity, n);
        let pf = self.funnel("controller.position_funnel", &c.position_funnel, n);
        let vf = self.funnel("controller.velocity_funnel", &c.velocity_funnel, n);
        let ppc = PpcConfig {
            k_position: kp,
            k_velocity: kv,
            position_funnel: pf.clone(),
            velocity_funnel: vf.clone(),
            sign: c.sign,
            input_delay_bound,
            reference_time: match c.reference_time.unwrap_or_default() {
                TimeBaseSpec::Stamp => TimeBase::Stamp,
                TimeBaseSpec::Current => TimeBase::Current,
            },
            funnel_time: TimeBase::Stamp,
            velocity_law: match c.velocity_law.unwrap_or_default() {
                VelocityLawSpec::Scaled => VelocityLaw::Scaled,
                VelocityLawSpec::Plain => VelocityLaw::Plain,
            },
            integral: c.integral.unwrap_or(true),
            on_violation: match c.on_violation {
                OnViolationSpec::Stop => OnViolation::Stop,
                OnViolationSpec::Clamp => OnViolation::Clamp,
            },
            // Its range is the law's to check (path `clamp_at`), under either policy.
            clamp_at: c.clamp_at.unwrap_or(DEFAULT_CLAMP_AT),
        };
        let law = match c.kind {
            ControllerKind::Ppc => Some(LawConfig::Ppc(ppc)),
            ControllerKind::Bechlioulis => Some(LawConfig::Ppc(ppc.bechlioulis(
                match c.variant.unwrap_or_default() {
                    VariantSpec::B1 => VelocityLaw::Scaled,
                    VariantSpec::B2 => VelocityLaw::Plain,
                },
            ))),
            ControllerKind::PdGravity | ControllerKind::ComputedTorque => {
                let kp = c.kp.clone().unwrap_or_else(|| vec![DEFAULT_KP; n]);
                let kd = c.kd.clone().unwrap_or_else(|| vec![DEFAULT_KD; n]);
                let kp = self.shape("controller.kp", &kp, n);
                let kd = self.shape("controller.kd", &kd, n);
                let law = if c.kind == ControllerKind::PdGravity {
                    ModelBasedLaw::PdGravity
                } else {
                    ModelBasedLaw::ComputedTorque
                };
                nominal.map(|model| LawConfig::ModelBased {
                    law,
                    kp,
                    kd,
                    model: model.clone(),
                })
            }
            ControllerKind::Plugin => self.plugin(c, n, input_delay_bound, nominal, &ppc),
            ControllerKind::User => {
                self.push(
                    Problem::new(
                        "controller.kind",
                        "\"user\"",
                        format!(
                            "is a law given by code ({}), which a scenario file cannot load",
                            c.law.as_deref().unwrap_or("unnamed")
                        ),
                    )
                    .fix("give the law again from code (ppc.run(..., controller=obj) in Python, Config::with_law in Rust), or set controller.kind to a built-in law or \"plugin\""),
                );
                None
            }
        };
        (law, pf, vf)
    }

    /// `kind = "plugin"`: the library loaded and its table checked (`ppc_plugin`); the law
    /// itself is built, and its parameters checked by it, when the component is configured.
    fn plugin(
        &mut self,
        c: &ControllerSpec,
        n: usize,
        input_delay_bound: f64,
        nominal: Option<&Model>,
        ppc: &PpcConfig,
    ) -> Option<LawConfig> {
        let Some(library) = &c.library else {
            self.push(
                Problem::new(
                    "controller.library",
                    "(missing)",
                    "is required with kind = \"plugin\": the shared library of the law",
                )
                .fix("add library = \"liblaw.so\" under [controller] (relative to the scenario file; see docs/plugin-abi.md)"),
            );
            return None;
        };
        let path = self.source.base_dir().join(library);
        let factory = match ppc_plugin::PluginFactory::open(&path) {
            Ok(f) => f,
            Err(e) => {
                self.push(
                    Problem::new(
                        "controller.library",
                        format!("\"{}\"", super::check::bounded(library)),
                        e.to_string(),
                    )
                    .fix("build the law as a shared library against ppc_law.h (see docs/plugin-abi.md), and give its path relative to the scenario file"),
                );
                return None;
            }
        };
        let params = match &c.params {
            Some(t) => match toml::to_string(t) {
                Ok(text) => text,
                Err(e) => {
                    self.push(Problem::new(
                        "controller.params",
                        "(table)",
                        format!("cannot be written as TOML text: {e}"),
                    ));
                    return None;
                }
            },
            None => String::new(),
        };
        Some(LawConfig::User(UserLaw {
            factory: factory.into_factory(),
            dof: n,
            input_delay_bound,
            position_funnel: ppc.position_funnel.clone(),
            velocity_funnel: ppc.velocity_funnel.clone(),
            nominal: nominal.cloned(),
            params,
        }))
    }

    /// A funnel table: each of `start`, `end`, `rate` one number or one per joint.
    fn funnel(&mut self, key: &str, f: &FunnelSpec, n: usize) -> Vec<Funnel> {
        for (part, p) in [("start", &f.start), ("end", &f.end), ("rate", &f.rate)] {
            if let PerJoint::Vector(v) = p
                && v.len() != n
            {
                self.push(
                    Problem::new(
                        format!("{key}.{part}"),
                        super::check::list(v),
                        format!("has {} entries but the robot has {n} joints", v.len()),
                    )
                    .fix("give one number for all joints, or one per joint"),
                );
            }
        }
        // A missing entry (a problem above) repeats the last one given, so that it is not
        // reported a second time as a bad value.
        let get = |p: &PerJoint, i: usize| match p {
            PerJoint::Scalar(x) => *x,
            PerJoint::Vector(v) => v.get(i).or(v.last()).copied().unwrap_or(1.0),
        };
        (0..n)
            .map(|i| Funnel {
                start: get(&f.start, i),
                end: get(&f.end, i),
                rate: get(&f.rate, i),
            })
            .collect()
    }
}
