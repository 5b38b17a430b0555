//! Run metrics as a pure fold over the ticks (every tick, independent of recording): RMSE
//! and extrema of the true tracking error, the true error over its funnel, the observer
//! error, the torque.
//!
//! ```text
//! rmse_i                 = sqrt(mean over ticks of (q_i - q_ref_i)^2)        (transient included)
//! max_error_over_bound_i = max over ticks of |q_i(t) - q_ref_i(t)| / lambda_i1(t)
//! bound_exceeded_at_i    = first t where that ratio >= 1 (or null)
//! observer_rmse_i        = sqrt(mean (d_hat_i - d_i)^2)                      (null without observer)
//! max_abs_torque_i       = max |F_i|  (applied);  max_abs_command_i = max |u_i|
//! ```

use serde::Serialize;

use crate::simulator::{Outcome, Probe, RunStatus, TickView};

/// Metrics of one joint.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointMetrics {
    /// Root mean square of the true position error \[rad\].
    pub rmse: f64,
    /// Largest `|q_i - q_ref_i|` \[rad\].
    pub max_abs_error: f64,
    /// Largest `|q_i - q_ref_i| / lambda_i1(t)`; `< 1` means the true error stayed inside.
    pub max_error_over_bound: f64,
    /// First `t` where that ratio reached 1 \[s\].
    pub bound_exceeded_at: Option<f64>,
    /// `|q_i - q_ref_i|` at the last tick \[rad\].
    pub final_abs_error: f64,
    /// Root mean square of `d_hat_i - d_i` \[N m\], if an observer runs.
    pub observer_rmse: Option<f64>,
    /// Largest applied torque `|F_i|` \[N m\].
    pub max_abs_torque: f64,
    /// Largest controller output `|u_i|` \[N m\].
    pub max_abs_command: f64,
}

/// The online fold behind [`JointMetrics`].
#[derive(Debug, Clone)]
pub struct MetricsProbe {
    count: u64,
    sum_sq: Vec<f64>,
    sum_sq_obs: Vec<f64>,
    max_abs: Vec<f64>,
    max_ratio: Vec<f64>,
    exceeded: Vec<Option<f64>>,
    last_abs: Vec<f64>,
    max_f: Vec<f64>,
    max_u: Vec<f64>,
    observer: bool,
}

impl MetricsProbe {
    /// An empty fold for `n` joints.
    pub fn new(n: usize) -> MetricsProbe {
        let z = vec![0.0; n];
        MetricsProbe {
            count: 0,
            sum_sq: z.clone(),
            sum_sq_obs: z.clone(),
            max_abs: z.clone(),
            max_ratio: z.clone(),
            exceeded: vec![None; n],
            last_abs: z.clone(),
            max_f: z.clone(),
            max_u: z,
            observer: false,
        }
    }

    /// The metrics of the ticks seen so far.
    pub fn joints(&self) -> Vec<JointMetrics> {
        let m = self.count.max(1) as f64;
        (0..self.sum_sq.len())
            .map(|i| JointMetrics {
                rmse: (self.sum_sq[i] / m).sqrt(),
                max_abs_error: self.max_abs[i],
                max_error_over_bound: self.max_ratio[i],
                bound_exceeded_at: self.exceeded[i],
                final_abs_error: self.last_abs[i],
                observer_rmse: self.observer.then(|| (self.sum_sq_obs[i] / m).sqrt()),
                max_abs_torque: self.max_f[i],
                max_abs_command: self.max_u[i],
            })
            .collect()
    }

    /// Ticks folded.
    pub fn count(&self) -> u64 {
        self.count
    }
}

impl Probe for MetricsProbe {
    fn observe(&mut self, v: &TickView<'_>) {
        self.count += 1;
        self.observer = v.observer_active;
        for i in 0..self.sum_sq.len() {
            let e = (v.q[i] - v.q_ref[i]).abs();
            self.sum_sq[i] += e * e;
            self.max_abs[i] = self.max_abs[i].max(e);
            let ratio = e / v.bound[i];
            self.max_ratio[i] = self.max_ratio[i].max(ratio);
            if ratio >= 1.0 && self.exceeded[i].is_none() {
                self.exceeded[i] = Some(v.t);
            }
            self.last_abs[i] = e;
            let eo = v.d_hat[i] - v.d[i];
            self.sum_sq_obs[i] += eo * eo;
            self.max_f[i] = self.max_f[i].max(v.f[i].abs());
            self.max_u[i] = self.max_u[i].max(v.u[i].abs());
        }
    }
}

/// The violation as written in `metrics.json` (joint 1-based).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ViolationJson {
    /// Time \[s\].
    pub t: f64,
    /// Joint, 1-based.
    pub joint: usize,
    /// `"position"` or `"velocity"`.
    pub stage: &'static str,
    /// The normalised error.
    pub value: f64,
}

/// The content of `metrics.json` (the documented contract; keys in this order).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunMetrics {
    /// The scenario's name.
    pub scenario: String,
    /// How the run ended: `"completed"`, `"funnel_violated"` or `"diverged"` in the file.
    pub status: RunStatus,
    /// The scenario's final time \[s\].
    pub t_end: f64,
    /// The time of the last tick \[s\] (`t_end` unless the run stopped early).
    pub t_stop: f64,
    /// Plant steps integrated.
    pub steps: u64,
    /// The first violation, or null.
    pub violation: Option<ViolationJson>,
    /// Whether the run went on with clamped normalised errors after a violation.
    pub clamped: bool,
    /// Why a diverged run diverged.
    pub message: Option<String>,
    /// One object per joint, in order.
    pub joints: Vec<JointMetrics>,
}

impl RunMetrics {
    /// Assembles the metrics of a finished run.
    pub fn new(scenario: &str, t_end: f64, outcome: &Outcome, probe: &MetricsProbe) -> RunMetrics {
        RunMetrics {
            scenario: scenario.to_string(),
            status: outcome.status,
            t_end,
            t_stop: outcome.t_stop,
            steps: outcome.steps,
            violation: outcome.violation.map(|v| ViolationJson {
                t: v.t,
                joint: v.joint + 1,
                stage: v.stage.as_str(),
                value: v.value,
            }),
            clamped: outcome.clamped,
            message: outcome.message.clone(),
            joints: probe.joints(),
        }
    }
}
