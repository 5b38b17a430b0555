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
//! saturated_time_i       = dt x (ticks integrated with F_i saturated by robot.torque_limit)
//!                          (null without a limit)
//! ```
//!
//! From the simulator's [`crate::DelayReport`] (every tick, `k = 0` to the last):
//!
//! ```text
//! input_delay.fraction_above_bound = (ticks with tau_u > taubar_u + 1 ns) / ticks
//! input_delay.longest_above_bound  = dt x the longest run of consecutive such ticks
//! link.state / link.input          = the packets' counters, and the nearest-rank
//!                                    percentiles (50, 90, 99 %) and the largest of the
//!                                    effective tau (the newest packet's age) over the ticks
//! ```

use serde::Serialize;

use crate::packets::LinkCounters;
use crate::simulator::{DelayReport, LinkReport, Outcome, Probe, RunStatus, TickView};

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
    /// Time the drive saturated `F_i` \[s\] (`robot.torque_limit`; null without a limit): `dt`
    /// times the ticks integrated with a saturated torque.
    pub saturated_time: Option<f64>,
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
    saturated: Vec<u64>,
    limited: bool,
    dt: f64,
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
            saturated: vec![0; n],
            limited: false,
            dt: 0.0,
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
                saturated_time: self.limited.then(|| self.saturated[i] as f64 * self.dt),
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
        self.dt = v.dt;
        // A tick that integrates (not the last) applies its torque for dt.
        if let Some(sat) = v.saturated {
            self.limited = true;
            if !v.last {
                for (c, &s) in self.saturated.iter_mut().zip(sat) {
                    *c += u64::from(s);
                }
            }
        }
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
    /// How the run ended: `"completed"`, `"funnel_violated"`, `"diverged"`, `"link_lost"` or
    /// (a networked run stopped by the operator) `"interrupted"` in the file.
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
    /// The input delay as applied, against the bound the controller knows.
    pub input_delay: InputDelayJson,
    /// The packetised directions' packets and ages (absent when both are continuous; `ppc net`
    /// writes the real link's measured section under this key instead).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub link: Option<LinkJson>,
}

/// `input_delay` in `metrics.json`: the paper's Assumption 1 (`tau_u <= taubar_u`), measured.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct InputDelayJson {
    /// `taubar_u` \[s\].
    pub bound: f64,
    /// The largest `tau_u` \[s\].
    pub max: f64,
    /// Fraction of the ticks with `tau_u > taubar_u` (by more than 1 ns).
    pub fraction_above_bound: f64,
    /// The longest stretch with `tau_u > taubar_u` \[s\] (`dt` per tick).
    pub longest_above_bound: f64,
    /// When that stretch began \[s\] (null if `tau_u` never exceeded the bound).
    pub longest_above_bound_from: Option<f64>,
}

/// `link` in `metrics.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LinkJson {
    /// The measurements (robot to controller), if packetised.
    pub state: Option<DirectionJson>,
    /// The commands (controller to robot), if packetised.
    pub input: Option<DirectionJson>,
}

/// One packetised direction in `metrics.json`. `sent + duplicated = lost + corrupted +
/// accepted + duplicate + stale + in_flight`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DirectionJson {
    /// `"trace"` or `"random"`.
    pub kind: &'static str,
    /// The counters (`sent` one per control period), flattened into this object.
    #[serde(flatten)]
    pub counters: LinkCounters,
    /// Median of the effective delay (the newest packet's age) over the ticks \[s\].
    pub tau_p50: f64,
    /// Its 90th percentile \[s\].
    pub tau_p90: f64,
    /// Its 99th percentile \[s\].
    pub tau_p99: f64,
    /// Its largest value \[s\].
    pub tau_max: f64,
}

impl DirectionJson {
    fn from_report(r: &LinkReport) -> DirectionJson {
        DirectionJson {
            kind: r.kind,
            counters: r.counters,
            tau_p50: r.p50,
            tau_p90: r.p90,
            tau_p99: r.p99,
            tau_max: r.max,
        }
    }
}

impl InputDelayJson {
    fn from_report(r: &DelayReport) -> InputDelayJson {
        InputDelayJson {
            bound: r.bound,
            max: r.max_tau_u,
            fraction_above_bound: if r.ticks > 0 {
                r.ticks_above as f64 / r.ticks as f64
            } else {
                0.0
            },
            longest_above_bound: r.longest_above as f64 * r.dt,
            longest_above_bound_from: r.longest_above_from,
        }
    }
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
            input_delay: InputDelayJson::from_report(&outcome.delays),
            link: (outcome.delays.state.is_some() || outcome.delays.input.is_some()).then(|| {
                LinkJson {
                    state: outcome
                        .delays
                        .state
                        .as_ref()
                        .map(DirectionJson::from_report),
                    input: outcome
                        .delays
                        .input
                        .as_ref()
                        .map(DirectionJson::from_report),
                }
            }),
        }
    }
}
