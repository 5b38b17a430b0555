//! Condition (9) of the paper: the normalised errors must start inside the funnel.

use ppc_control::{
    ControllerComponent, ControllerComponentConfig, LawConfig, Measurement, Stage, UpdateStatus,
};

use super::check::fmt;
use crate::error::Problem;

/// Condition (9): the controller component's first update, at `t = 0` with the measurement
/// of the pre-history stamped `stamp` (`-tau_s(0)`, or for packets the stamp of the newest
/// pre-history packet arrived by `t = 0`), must find every normalised error inside `(-1, 1)`
/// (a PPC kind; the model-based laws have no funnel of their own). Reports the joint, the
/// values and a fix otherwise.
pub(crate) fn initial_condition(
    c: &ControllerComponentConfig,
    stamp: f64,
    q0: &[f64],
    qd0: &[f64],
) -> Vec<Problem> {
    let LawConfig::Ppc(ppc) = &c.law else {
        return Vec::new();
    };
    let mut controller = match ControllerComponent::configure(c.clone()) {
        Ok(controller) => controller,
        // Refused configurations were reported already.
        Err(_) => return Vec::new(),
    };
    controller.activate();
    let status = controller.update(
        0.0,
        &Measurement {
            stamp,
            q: q0,
            qd: qd0,
        },
    );
    let viol = match status {
        UpdateStatus::FunnelLeft(v) => v,
        UpdateStatus::Ok | UpdateStatus::Clamped(_) => return Vec::new(),
        other => {
            return vec![Problem::new(
                "initial",
                "",
                format!("the controller's first update at t = 0 failed: {other}"),
            )];
        }
    };
    let i = viol.joint;
    let j = i + 1;
    let d = controller.diagnostics();
    let tr = controller.reference_time(0.0, stamp);
    let r = controller.reference_sample().q[i];
    let (l1, l2) = (
        ppc.position_funnel[i].value(stamp),
        ppc.velocity_funnel[i].value(stamp),
    );
    let p = match viol.stage {
        Stage::Position => {
            let e = (q0[i] - r).abs();
            Problem::new(format!("initial.q[{j}]"), fmt(q0[i]), format!(
                "starts outside the position funnel (condition 9): |q_{j}(0) - q_ref_{j}({})| = {} >= lambda_{j}1({}) = {} (z_{j}1 = {})",
                fmt(tr), fmt(e), fmt(stamp), fmt(l1), fmt(viol.value)))
            .fix(format!("start closer to the reference, or raise controller.position_funnel.start so that lambda_{j}1({}) > {}", fmt(stamp), fmt(e)))
        }
        Stage::Velocity => {
            let ev = d.velocity_error[i];
            Problem::new(format!("initial.qd[{j}]"), fmt(qd0[i]), format!(
                "starts outside the velocity funnel (condition 9): |qd_{j}(0) - mu_{j}(0)| = {} >= lambda_{j}2({}) = {} (sigma_{j} = {})",
                fmt(ev.abs()), fmt(stamp), fmt(l2), fmt(viol.value)))
            .fix(format!("raise controller.velocity_funnel.start so that lambda_{j}2({}) > {}, or lower controller.k_position[{j}]", fmt(stamp), fmt(ev.abs())))
        }
    };
    vec![p]
}
