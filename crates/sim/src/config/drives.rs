//! `robot.torque_limit`: the drives' saturation of the applied torque.

use super::check::{Validator, fmt};
use crate::error::Problem;
use crate::scenario::PerJoint;

impl Validator<'_> {
    /// The torque limits, one per joint, each finite and `> 0` (`None`: no limit).
    pub(crate) fn torque_limit(&mut self, limit: Option<&PerJoint>, n: usize) -> Option<Vec<f64>> {
        let limit = limit?;
        let key = "robot.torque_limit";
        let values = match limit {
            PerJoint::Scalar(x) => {
                if !(x.is_finite() && *x > 0.0) {
                    self.push(
                        Problem::new(key, fmt(*x), "must be a finite torque > 0 [N m]")
                            .fix("e.g. torque_limit = 20 (every joint) or one per joint, [20, 10]; omit it for no limit"),
                    );
                }
                vec![*x; n]
            }
            PerJoint::Vector(v) => {
                if v.len() != n {
                    self.push(
                        Problem::new(
                            key,
                            super::check::list(v),
                            format!("has {} entries but the robot has {n} joints", v.len()),
                        )
                        .fix(format!(
                            "give one number for every joint, or one per joint ({n})"
                        )),
                    );
                }
                for (i, x) in v.iter().enumerate() {
                    if !(x.is_finite() && *x > 0.0) {
                        self.push(
                            Problem::new(
                                format!("{key}[{}]", i + 1),
                                fmt(*x),
                                "must be a finite torque > 0 [N m]",
                            )
                            .fix("give each joint's drive limit in N m, e.g. 20"),
                        );
                    }
                }
                let mut v = v.clone();
                v.resize(n, f64::INFINITY);
                v
            }
        };
        Some(values)
    }
}
