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
//! Each over two spans: the whole run (`joints`: every tick, for a diverged run up to its last
//! finite one) and the ticks up to the first violation, that tick included (`until_violation`:
//! the first tick at which the controller's normalised error had reached +-1, or the true
//! error of a joint its `lambda_i1`), so that a run that left its funnel or diverged still
//! has numbers that measure its tracking. `summary` says in words which is which.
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

/// The sums and extrema of one span of ticks, per joint.
#[derive(Debug, Clone)]
struct Fold {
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
}

impl Fold {
    fn new(n: usize) -> Fold {
        let z = vec![0.0; n];
        Fold {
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
        }
    }

    /// `self = other`, allocation-free (same joint count).
    fn copy_from(&mut self, other: &Fold) {
        self.count = other.count;
        for (a, b) in [
            (&mut self.sum_sq, &other.sum_sq),
            (&mut self.sum_sq_obs, &other.sum_sq_obs),
            (&mut self.max_abs, &other.max_abs),
            (&mut self.max_ratio, &other.max_ratio),
            (&mut self.last_abs, &other.last_abs),
            (&mut self.max_f, &other.max_f),
            (&mut self.max_u, &other.max_u),
        ] {
            a.copy_from_slice(b);
        }
        self.exceeded.copy_from_slice(&other.exceeded);
        self.saturated.copy_from_slice(&other.saturated);
    }

    fn joints(&self, observer: bool, limited: bool, dt: f64) -> Vec<JointMetrics> {
        let m = self.count.max(1) as f64;
        (0..self.sum_sq.len())
            .map(|i| JointMetrics {
                rmse: (self.sum_sq[i] / m).sqrt(),
                max_abs_error: self.max_abs[i],
                max_error_over_bound: self.max_ratio[i],
                bound_exceeded_at: self.exceeded[i],
                final_abs_error: self.last_abs[i],
                observer_rmse: observer.then(|| (self.sum_sq_obs[i] / m).sqrt()),
                max_abs_torque: self.max_f[i],
                max_abs_command: self.max_u[i],
                saturated_time: limited.then(|| self.saturated[i] as f64 * dt),
            })
            .collect()
    }
}

/// What the first violation of a run was (the tick [`MetricsProbe`] cut its second fold at).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ViolationBy {
    /// The controller's normalised error reached `+-1` ([`TickView::violated`]).
    Controller,
    /// The true error of joint `.0` (0-based) reached `lambda_i1`.
    TrueError(usize),
}

impl ViolationBy {
    /// `"controller"` or `"true_error"`, as in `metrics.json`.
    pub fn as_str(self) -> &'static str {
        match self {
            ViolationBy::Controller => "controller",
            ViolationBy::TrueError(_) => "true_error",
        }
    }
}

/// The first violation a [`MetricsProbe`] saw: its tick's time and what it was.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FirstViolation {
    /// The tick's time \[s\].
    pub t: f64,
    /// What it was.
    pub by: ViolationBy,
}

/// The online fold behind [`JointMetrics`], over the whole run and, separately, over the
/// ticks up to the first violation (the first tick at which the controller's normalised error
/// had reached +-1 or the true error `lambda_i1`, that tick included): at that tick the whole
/// run's sums are copied into a second fold allocated beforehand, so that a tick allocates
/// nothing.
#[derive(Debug, Clone)]
pub struct MetricsProbe {
    whole: Fold,
    until: Fold,
    first: Option<FirstViolation>,
    saw_controller: bool,
    limited: bool,
    dt: f64,
    observer: bool,
}

impl MetricsProbe {
    /// An empty fold for `n` joints.
    pub fn new(n: usize) -> MetricsProbe {
        MetricsProbe {
            whole: Fold::new(n),
            until: Fold::new(n),
            first: None,
            saw_controller: false,
            limited: false,
            dt: 0.0,
            observer: false,
        }
    }

    /// The metrics of the ticks seen so far.
    pub fn joints(&self) -> Vec<JointMetrics> {
        self.whole.joints(self.observer, self.limited, self.dt)
    }

    /// The first violation seen, if any.
    pub fn first_violation(&self) -> Option<FirstViolation> {
        self.first
    }

    /// The metrics of the ticks up to the first violation (that tick included), and their
    /// count, if one was seen.
    pub fn joints_until_violation(&self) -> Option<(u64, Vec<JointMetrics>)> {
        self.first.map(|_| {
            (
                self.until.count,
                self.until.joints(self.observer, self.limited, self.dt),
            )
        })
    }

    /// Ticks folded.
    pub fn count(&self) -> u64 {
        self.whole.count
    }
}

impl Probe for MetricsProbe {
    fn observe(&mut self, v: &TickView<'_>) {
        let w = &mut self.whole;
        w.count += 1;
        self.observer = v.observer_active;
        self.dt = v.dt;
        // A tick that integrates (not the last) applies its torque for dt.
        if let Some(sat) = v.saturated {
            self.limited = true;
            if !v.last {
                for (c, &s) in w.saturated.iter_mut().zip(sat) {
                    *c += u64::from(s);
                }
            }
        }
        let mut exited = None;
        for i in 0..w.sum_sq.len() {
            let e = (v.q[i] - v.q_ref[i]).abs();
            w.sum_sq[i] += e * e;
            w.max_abs[i] = w.max_abs[i].max(e);
            let ratio = e / v.bound[i];
            w.max_ratio[i] = w.max_ratio[i].max(ratio);
            if ratio >= 1.0 && w.exceeded[i].is_none() {
                w.exceeded[i] = Some(v.t);
                exited.get_or_insert(i);
            }
            w.last_abs[i] = e;
            let eo = v.d_hat[i] - v.d[i];
            w.sum_sq_obs[i] += eo * eo;
            w.max_f[i] = w.max_f[i].max(v.f[i].abs());
            w.max_u[i] = w.max_u[i].max(v.u[i].abs());
        }
        self.saw_controller |= v.violated;
        if self.first.is_none() {
            // The controller's violation first when both come at one tick.
            let by = match (v.violated, exited) {
                (true, _) => Some(ViolationBy::Controller),
                (false, Some(i)) => Some(ViolationBy::TrueError(i)),
                (false, None) => None,
            };
            if let Some(by) = by {
                self.until.copy_from(&self.whole);
                self.first = Some(FirstViolation { t: v.t, by });
            }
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
    /// One line for people: how the run ended and which ticks each set of metrics covers
    /// (e.g. `diverged at t = 0.6474 s; metrics up to the violation at t = 0.6312 s (...)`).
    pub summary: String,
    /// One object per joint, in order: over the whole run (every tick, `t = 0` to `t_stop`;
    /// for a diverged run up to its last finite tick, the divergence included).
    pub joints: Vec<JointMetrics>,
    /// The same metrics over the ticks up to the first violation (null without one).
    pub until_violation: Option<UntilViolationJson>,
    /// The input delay as applied, against the bound the controller knows.
    pub input_delay: InputDelayJson,
    /// The packetised directions' packets and ages (absent when both are continuous; `ppc net`
    /// writes the real link's measured section under this key instead).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub link: Option<LinkJson>,
    /// The engine that integrated the robot when it is not ppc's RK4 plant (MuJoCo: its name,
    /// version and integrator); absent for ours.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub engine: Option<crate::plant::EngineInfo>,
}

/// `until_violation` in `metrics.json`: the metrics of the ticks from `t = 0` to the first
/// violation, that tick included. The first violation is the first tick at which the
/// controller's normalised error had reached +-1 (`violation`) or the true error of a joint
/// reached `lambda_i1` (its `bound_exceeded_at`), the controller's when both came at one tick.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UntilViolationJson {
    /// The time of that tick \[s\].
    pub t: f64,
    /// `"controller"` or `"true_error"`.
    pub by: &'static str,
    /// The joint, 1-based.
    pub joint: usize,
    /// `"position"` or `"velocity"` (the controller's stage; `"position"` for the true error).
    pub stage: &'static str,
    /// Ticks folded.
    pub ticks: u64,
    /// One object per joint, as `joints`.
    pub joints: Vec<JointMetrics>,
}

impl UntilViolationJson {
    /// What the violation was, in words: `the true error of joint 2 reached lambda_21`, `the
    /// controller's normalised error of joint 2, position stage, reached +-1`.
    pub fn what(&self) -> String {
        match self.by {
            "true_error" => format!(
                "the true error of joint {} reached lambda_{}1",
                self.joint, self.joint
            ),
            _ => format!(
                "the controller's normalised error of joint {}, {} stage, reached +-1",
                self.joint, self.stage
            ),
        }
    }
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
        let violation = outcome.violation.map(|v| ViolationJson {
            t: v.t,
            joint: v.joint + 1,
            stage: v.stage.as_str(),
            value: v.value,
        });
        let until_violation = until_violation(violation.as_ref(), probe);
        let joints = probe.joints();
        let mut m = RunMetrics {
            scenario: scenario.to_string(),
            status: outcome.status,
            t_end,
            t_stop: outcome.t_stop,
            steps: outcome.steps,
            violation,
            clamped: outcome.clamped,
            message: outcome.message.clone(),
            summary: String::new(),
            joints,
            until_violation,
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
            engine: None,
        };
        m.summary = m.describe();
        m
    }

    /// The metrics up to the first violation when they differ from the whole run's (the
    /// violation came before the run's last tick, `t_stop`).
    pub fn before_the_end(&self) -> Option<&UntilViolationJson> {
        self.until_violation.as_ref().filter(|u| u.t < self.t_stop)
    }

    /// The `summary` line: how the run ended, then which ticks the metrics cover.
    fn describe(&self) -> String {
        let ended = match (&self.status, &self.violation) {
            (RunStatus::FunnelViolated, Some(v)) if self.clamped => format!(
                "funnel_violated at t = {} s (joint {}, {} stage), clamped, went on to t = {} s",
                v.t, v.joint, v.stage, self.t_stop
            ),
            (RunStatus::FunnelViolated, Some(v)) => format!(
                "funnel_violated at t = {} s (joint {}, {} stage), stopped there",
                v.t, v.joint, v.stage
            ),
            (RunStatus::Completed, _) if self.clamped => {
                format!("completed at t = {} s, the clamp engaged", self.t_stop)
            }
            (status, _) => format!("{status} at t = {} s", self.t_stop),
        };
        let last = self.until_violation.is_some() && self.before_the_end().is_none();
        let scope = match &self.until_violation {
            None if self.status == RunStatus::Diverged => {
                "metrics over the whole run to its last finite tick (no violation before it)"
                    .to_string()
            }
            None if self.violation.is_some() => "metrics over the whole run (the fold did not see the controller's violation: no metrics up to it)".to_string(),
            None => "metrics over the whole run".to_string(),
            Some(u) if last => format!(
                "metrics up to the violation at t = {} s ({}), the run's last tick",
                u.t,
                u.what()
            ),
            Some(u) => format!(
                "metrics up to the violation at t = {} s ({}) in until_violation; over the whole run in joints{}",
                u.t,
                u.what(),
                if self.status == RunStatus::Diverged {
                    " (the divergence included)"
                } else {
                    ""
                }
            ),
        };
        format!("{ended}; {scope}")
    }
}

/// The probe's metrics up to its first violation, with what it was. A fold that never saw the
/// controller's violation (`ppc robot`'s, whose controller runs elsewhere) gives none when
/// that violation came before the first one it saw.
fn until_violation(
    violation: Option<&ViolationJson>,
    probe: &MetricsProbe,
) -> Option<UntilViolationJson> {
    let first = probe.first_violation()?;
    if let Some(v) = violation
        && !probe.saw_controller
        && v.t < first.t
    {
        return None;
    }
    let (ticks, joints) = probe.joints_until_violation()?;
    let (joint, stage) = match (first.by, violation) {
        (ViolationBy::TrueError(i), _) => (i + 1, "position"),
        (ViolationBy::Controller, Some(v)) => (v.joint, v.stage),
        // The view said violated but the outcome has no violation: not from the simulator.
        (ViolationBy::Controller, None) => (0, "-"),
    };
    Some(UntilViolationJson {
        t: first.t,
        by: first.by.as_str(),
        joint,
        stage,
        ticks,
        joints,
    })
}
