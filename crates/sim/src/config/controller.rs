//! `[controller]`: the law, its gains and its funnels.

use ppc_control::{Funnel, ModelBasedLaw, OnViolation, PpcConfig, TimeBase, VelocityLaw};

use super::check::{Validator, fmt};
use super::delays::Delays;
use super::{ControllerConfig, DEFAULT_KD, DEFAULT_KP};
use crate::error::Problem;
use crate::scenario::*;

impl Validator<'_> {
    /// The controller's configuration and the position funnels `lambda_i1` (the prescribed
    /// performance, also the yardstick of the true error for every kind of controller).
    pub(crate) fn controller(
        &mut self,
        c: &ControllerSpec,
        n: usize,
        delays: Option<&Delays>,
    ) -> (ControllerConfig, Vec<Funnel>) {
        let kp = self.gains(
            "controller.k_position",
            &c.k_position,
            n,
            "the paper: k_position = [2, 0.25]",
        );
        let kv = self.gains(
            "controller.k_velocity",
            &c.k_velocity,
            n,
            "the paper: k_velocity = [25, 10]",
        );
        let earliest = delays.map(|d| -d.max_state).unwrap_or(0.0);
        let pf = self.funnel(
            "controller.position_funnel",
            &c.position_funnel,
            n,
            earliest,
        );
        let vf = self.funnel(
            "controller.velocity_funnel",
            &c.velocity_funnel,
            n,
            earliest,
        );
        if c.sign != 1.0 && c.sign != -1.0 {
            self.push(
                Problem::new("controller.sign", fmt(c.sign), "must be 1 or -1")
                    .fix("sign = 1 for any robot (M is positive definite)"),
            );
        }
        let ppc = PpcConfig {
            k_position: kp,
            k_velocity: kv,
            position_funnel: pf.clone(),
            velocity_funnel: vf,
            sign: c.sign,
            input_delay_bound: delays.map(|d| d.bound).unwrap_or(0.0),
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
        };
        let config = match c.kind {
            ControllerKind::Ppc => ControllerConfig::Ppc(ppc),
            ControllerKind::Bechlioulis => {
                ControllerConfig::Ppc(ppc.bechlioulis(match c.variant.unwrap_or_default() {
                    VariantSpec::B1 => VelocityLaw::Scaled,
                    VariantSpec::B2 => VelocityLaw::Plain,
                }))
            }
            ControllerKind::PdGravity | ControllerKind::ComputedTorque => {
                let kp = c.kp.clone().unwrap_or_else(|| vec![DEFAULT_KP; n]);
                let kd = c.kd.clone().unwrap_or_else(|| vec![DEFAULT_KD; n]);
                let kp = self.gains("controller.kp", &kp, n, "e.g. kp = 100 per joint");
                let kd = self.gains("controller.kd", &kd, n, "e.g. kd = 20 per joint");
                let law = if c.kind == ControllerKind::PdGravity {
                    ModelBasedLaw::PdGravity
                } else {
                    ModelBasedLaw::ComputedTorque
                };
                ControllerConfig::ModelBased { law, kp, kd }
            }
        };
        (config, pf)
    }

    /// Per-joint gains: `n` finite values > 0.
    fn gains(&mut self, key: &str, x: &[f64], n: usize, example: &str) -> Vec<f64> {
        let g = self.vector(key, x, n);
        for (i, &k) in x.iter().enumerate().take(n) {
            if k.is_finite() && k <= 0.0 {
                self.push(
                    Problem::new(format!("{key}[{}]", i + 1), fmt(k), "must be > 0")
                        .fix(format!("use a positive gain ({example})")),
                );
            }
        }
        g
    }

    /// A funnel table: each of `start`, `end`, `rate` one number or one per joint, with
    /// `end > 0`, `rate > 0`, `start >= end`, and `lambda(earliest)` finite at the earliest
    /// time the controller evaluates it (`-max tau_s`).
    fn funnel(&mut self, key: &str, f: &FunnelSpec, n: usize, earliest: f64) -> Vec<Funnel> {
        let mut out = Vec::with_capacity(n);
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
        let scalar = matches!(
            (&f.start, &f.end, &f.rate),
            (
                PerJoint::Scalar(_),
                PerJoint::Scalar(_),
                PerJoint::Scalar(_)
            )
        );
        for i in 0..n {
            let (start, end, rate) = (
                f.start.get(i).unwrap_or(f64::NAN),
                f.end.get(i).unwrap_or(f64::NAN),
                f.rate.get(i).unwrap_or(f64::NAN),
            );
            let j = if n > 1 && scalar { None } else { Some(i + 1) };
            let k = |part: &str| match j {
                Some(j) => format!("{key}.{part}[{j}]"),
                None => format!("{key}.{part}"),
            };
            if j.is_some() || i == 0 {
                let before = self.count();
                if !(end > 0.0 && end.is_finite()) {
                    self.push(
                        Problem::new(
                            k("end"),
                            fmt(end),
                            "must be finite and > 0 (the steady-state bound)",
                        )
                        .fix("use e.g. end = 0.05"),
                    );
                }
                if !(rate > 0.0 && rate.is_finite()) {
                    self.push(
                        Problem::new(
                            k("rate"),
                            fmt(rate),
                            "must be finite and > 0 (the convergence rate)",
                        )
                        .fix("use e.g. rate = 3"),
                    );
                }
                if !start.is_finite() || start < end {
                    self.push(
                        Problem::new(
                            k("start"),
                            fmt(start),
                            format!("must be finite and >= end = {}", fmt(end)),
                        )
                        .fix("the funnel starts wide and shrinks: start >= end"),
                    );
                }
                let funnel = Funnel { start, end, rate };
                if self.count() == before && !funnel.value(earliest).is_finite() {
                    self.push(
                        Problem::new(
                            k("rate"),
                            fmt(rate),
                            format!(
                                "overflows lambda at t = {} (the earliest stamp the controller sees, t - max tau_s): (start - end) e^(rate {}) is not finite",
                                fmt(earliest),
                                fmt(-earliest)
                            ),
                        )
                        .fix("use a rate of a few 1/s, e.g. rate = 3"),
                    );
                }
            }
            out.push(Funnel { start, end, rate });
        }
        out
    }
}
