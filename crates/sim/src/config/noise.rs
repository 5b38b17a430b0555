//! `[noise]`: seeded measurement and torque noise.

use super::NoiseConfig;
use super::check::{Validator, fmt};
use crate::error::Problem;
use crate::scenario::{NoiseSpec, PerJoint};

impl Validator<'_> {
    /// The noise standard deviations (one per joint, finite and >= 0) and the seed.
    pub(crate) fn noise(&mut self, ns: &NoiseSpec, n: usize) -> NoiseConfig {
        let mut std = |key: &str, p: &PerJoint| -> Vec<f64> {
            let x: Vec<f64> = match p {
                PerJoint::Scalar(x) => vec![*x; n],
                PerJoint::Vector(x) => self.vector(key, x, n),
            };
            for (i, &xi) in x.iter().enumerate() {
                if xi.is_finite() && xi < 0.0 {
                    self.push(
                        Problem::new(format!("{key}[{}]", i + 1), fmt(xi), "must be >= 0")
                            .fix("a standard deviation, e.g. 1e-3 (variance 1e-6)"),
                    );
                } else if !xi.is_finite() && matches!(p, PerJoint::Scalar(_)) {
                    self.finite(key, xi);
                    break;
                }
            }
            x
        };
        NoiseConfig {
            seed: ns.seed,
            position_std: std("noise.position_std", &ns.position_std),
            velocity_std: std("noise.velocity_std", &ns.velocity_std),
            torque_std: std("noise.torque_std", &ns.torque_std),
        }
    }
}
