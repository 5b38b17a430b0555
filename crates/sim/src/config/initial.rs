//! Condition (9) of the paper: the normalised errors must start inside the funnel.

use ppc_control::{ControlInput, Ppc, PpcConfig, StepStatus};

use super::check::fmt;
use crate::error::Problem;
use crate::signals::{Delay, Sinusoids};

/// Condition (9): evaluates the controller's first step from the pre-history and reports a
/// normalised error outside `(-1, 1)`.
pub(crate) fn initial_condition(
    c: &PpcConfig,
    tau_s: Delay,
    q0: &[f64],
    qd0: &[f64],
    reference: &Sinusoids,
) -> Vec<Problem> {
    // One step at t = 0: the history needs to serve tau_s(0) only.
    let mut ppc = match Ppc::new(c.clone(), tau_s.at(0.0), 1.0) {
        Ok(p) => p,
        Err(e) => {
            return e
                .errors()
                .iter()
                .map(|e| Problem::new(format!("controller.{}", e.path), e.value, e.why))
                .collect();
        }
    };
    let n = q0.len();
    let stamp = -tau_s.at(0.0);
    let tr = ppc.reference_time(0.0, stamp);
    let (mut r, mut rd, mut rdd) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    reference.derivatives(tr, &mut r, &mut rd, &mut rdd);
    let mut u = vec![0.0; n];
    let input = ControlInput {
        t: 0.0,
        stamp,
        q: q0,
        qd: qd0,
        q_ref: &r,
        qd_ref: &rd,
        qdd_ref: &rdd,
    };
    match ppc.step(&input, &mut u) {
        StepStatus::FunnelLeft(viol) => {
            let i = viol.joint;
            let d = ppc.diagnostics();
            let j = i + 1;
            let (l1, l2) = (
                c.position_funnel[i].value(stamp),
                c.velocity_funnel[i].value(stamp),
            );
            let p = match viol.stage {
                ppc_control::Stage::Position => {
                    let e = (q0[i] - r[i]).abs();
                    Problem::new(format!("initial.q[{j}]"), q0[i], format!(
                        "starts outside the position funnel (condition 9): |q_{j}(0) - q_ref_{j}({})| = {} >= lambda_{j}1({}) = {} (z_{j}1 = {})",
                        fmt(tr), fmt(e), fmt(stamp), fmt(l1), fmt(viol.value)))
                    .fix(format!("start closer to the reference, or raise controller.position_funnel.start so that lambda_{j}1({}) > {}", fmt(stamp), fmt(e)))
                }
                ppc_control::Stage::Velocity => {
                    let ev = d.velocity_error[i];
                    Problem::new(format!("initial.qd[{j}]"), qd0[i], format!(
                        "starts outside the velocity funnel (condition 9): |qd_{j}(0) - mu_{j}(0)| = {} >= lambda_{j}2({}) = {} (sigma_{j} = {})",
                        fmt(ev.abs()), fmt(stamp), fmt(l2), fmt(viol.value)))
                    .fix(format!("raise controller.velocity_funnel.start so that lambda_{j}2({}) > {}, or lower controller.k_position[{j}]", fmt(stamp), fmt(ev.abs())))
                }
            };
            vec![p]
        }
        StepStatus::Ok | StepStatus::Clamped(_) => Vec::new(),
        other => vec![Problem::new(
            "initial",
            "",
            format!("the first controller step failed: {other:?}"),
        )],
    }
}
