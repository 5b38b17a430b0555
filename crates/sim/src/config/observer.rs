//! `[observer]`: the robot-side disturbance observer.

use ppc_control::{ChenGain, StaGains};

use super::ObserverConfig;
use super::check::Validator;
use crate::error::Problem;
use crate::scenario::{ChenYSpec, ObserverKind, ObserverSpec};

impl Validator<'_> {
    /// The observer's configuration for a robot of `n` joints.
    pub(crate) fn observer(&mut self, o: &ObserverSpec, n: usize) -> ObserverConfig {
        match o.kind {
            ObserverKind::None => ObserverConfig::None,
            ObserverKind::SuperTwisting => {
                for (key, x) in [
                    ("alpha1", o.alpha1),
                    ("alpha2", o.alpha2),
                    ("alpha3", o.alpha3),
                    ("alpha4", o.alpha4),
                    ("alpha5", o.alpha5),
                    ("beta", o.beta),
                ] {
                    self.positive(
                        &format!("observer.{key}"),
                        x,
                        "the paper's gains are alpha = (3, 1, 1, 1, 0.15), beta = 1.1",
                    );
                }
                ObserverConfig::SuperTwisting(StaGains {
                    alpha1: o.alpha1,
                    alpha2: o.alpha2,
                    alpha3: o.alpha3,
                    alpha4: o.alpha4,
                    alpha5: o.alpha5,
                    beta: o.beta,
                })
            }
            ObserverKind::Chen => {
                self.positive("observer.c", o.c, "a gain such as 5");
                match o.y {
                    ChenYSpec::Identity => ObserverConfig::Chen(ChenGain::Identity(o.c)),
                    ChenYSpec::LowerTriangular => {
                        if n != 2 {
                            self.push(
                                Problem::new(
                                    "observer.y",
                                    "\"lower_triangular\"",
                                    format!("needs 2 joints, the robot has {n}"),
                                )
                                .fix("use y = \"identity\""),
                            );
                        }
                        ObserverConfig::Chen(ChenGain::LowerTriangular(o.c))
                    }
                }
            }
        }
    }
}
