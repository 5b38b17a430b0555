//! `[observer]`: the robot-side disturbance observer. Its gains are checked once, by the
//! observer component's constructor (`ppc_control::ObserverComponent::configure`).

use ppc_control::{ChenGain, ObserverLaw, StaGains};
use ppc_dynamics::Model;

use crate::scenario::{ChenYSpec, ObserverKind, ObserverSpec};

/// The observer's law for `n` joints over the `nominal` model.
pub(crate) fn observer(o: &ObserverSpec, n: usize, nominal: &Model) -> ObserverLaw {
    match o.kind {
        ObserverKind::None => ObserverLaw::None { dof: n },
        ObserverKind::SuperTwisting => ObserverLaw::SuperTwisting {
            model: nominal.clone(),
            gains: StaGains {
                alpha1: o.alpha1,
                alpha2: o.alpha2,
                alpha3: o.alpha3,
                alpha4: o.alpha4,
                alpha5: o.alpha5,
                beta: o.beta,
            },
        },
        ObserverKind::Chen => ObserverLaw::Chen {
            model: nominal.clone(),
            gain: match o.y {
                ChenYSpec::Identity => ChenGain::Identity(o.c),
                ChenYSpec::LowerTriangular => ChenGain::LowerTriangular(o.c),
            },
        },
    }
}
