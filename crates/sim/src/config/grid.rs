//! `[sim]`: the time grid (plant step, horizon, control period, recording) and how much
//! work a run may be.

use super::check::{Validator, fmt, whole};
use super::limits::{MAX_JOINT_STEPS, MAX_STEPS};
use crate::error::Problem;
use crate::scenario::SimSpec;

/// The validated time grid.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Grid {
    /// Plant step \[s\].
    pub dt: f64,
    /// Plant steps: `t_end = steps dt`.
    pub steps: u64,
    /// The controller runs every this many plant steps.
    pub control_every: u64,
    /// `steps dt` \[s\].
    pub t_end: f64,
}

impl Grid {
    /// The Nyquist frequency of the plant step, `1 / (2 dt)` \[Hz\]: the highest frequency a
    /// signal sampled every step can carry.
    pub fn nyquist(&self) -> f64 {
        0.5 / self.dt
    }
}

impl Validator<'_> {
    /// `sim.dt`, `sim.t_end`, `sim.control_period`, `sim.record_every`; `None` when the grid
    /// itself is unusable (then the signal checks that need `dt` are skipped).
    pub(crate) fn grid(&mut self, sim: &SimSpec, n: usize) -> Option<Grid> {
        let before = self.count();
        let dt_ok = self.positive("sim.dt", sim.dt, "a plant step such as 1e-4");
        let t_ok = self.positive("sim.t_end", sim.t_end, "a duration such as 10");
        if sim.record_every == 0 {
            self.push(
                Problem::new("sim.record_every", 0, "must be >= 1")
                    .fix("record_every = 1 records every step"),
            );
        }
        if !(dt_ok && t_ok) {
            return None;
        }
        let (dt, t_end) = (sim.dt, sim.t_end);
        let ratio = t_end / dt;
        let mut steps = 0;
        if dt > t_end {
            self.push(
                Problem::new(
                    "sim.t_end",
                    fmt(t_end),
                    format!("is shorter than one plant step (sim.dt = {})", fmt(dt)),
                )
                .fix(format!("use t_end >= {}, or a smaller sim.dt", fmt(dt))),
            );
        } else if ratio > MAX_STEPS as f64 {
            self.push(
                Problem::new(
                    "sim.t_end",
                    fmt(t_end),
                    format!(
                        "needs {ratio:.3e} steps of dt = {}, more than the limit of {MAX_STEPS:e} steps",
                        fmt(dt)
                    ),
                )
                .fix("shorten sim.t_end or enlarge sim.dt"),
            );
        } else if let Some(k) = whole(ratio) {
            steps = k;
            let work = k as f64 * n as f64;
            if work > MAX_JOINT_STEPS as f64 {
                self.push(
                    Problem::new(
                        "sim.t_end",
                        fmt(t_end),
                        format!(
                            "needs {k} steps of a {n}-joint robot ({work:.2e} joint-steps), more than the limit of {MAX_JOINT_STEPS:e} joint-steps (a run of many minutes)"
                        ),
                    )
                    .fix(format!(
                        "shorten sim.t_end to at most {} s or enlarge sim.dt",
                        fmt((MAX_JOINT_STEPS as f64 / n as f64).floor() * dt)
                    )),
                );
            }
        } else {
            let candidates: Vec<String> = [ratio.floor(), ratio.ceil()]
                .iter()
                .filter(|k| **k >= 1.0)
                .map(|k| fmt(k * dt))
                .collect();
            self.push(
                Problem::new(
                    "sim.t_end",
                    fmt(t_end),
                    format!(
                        "is not a whole number of steps of dt = {} ({ratio:.3} steps)",
                        fmt(dt)
                    ),
                )
                .fix(format!("use t_end = {}", candidates.join(" or "))),
            );
        }
        let mut control_every = 1;
        if let Some(cp) = sim.control_period {
            let r = cp / dt;
            match whole(r) {
                Some(k) if k >= 1 && cp <= t_end => control_every = k,
                Some(k) if k >= 1 => self.push(
                    Problem::new(
                        "sim.control_period",
                        fmt(cp),
                        format!("is longer than the run (sim.t_end = {})", fmt(t_end)),
                    )
                    .fix("use a period shorter than sim.t_end, e.g. 0.005"),
                ),
                _ if !(cp > 0.0 && cp.is_finite()) => self.push(
                    Problem::new("sim.control_period", fmt(cp), "must be a finite number > 0").fix(
                        format!(
                            "use a whole multiple of sim.dt = {}, e.g. {}",
                            fmt(dt),
                            fmt(50.0 * dt)
                        ),
                    ),
                ),
                _ => self.push(
                    Problem::new(
                        "sim.control_period",
                        fmt(cp),
                        format!("must be a whole multiple (>= 1) of sim.dt = {}", fmt(dt)),
                    )
                    .fix(format!(
                        "use {} or {}",
                        fmt(r.floor().max(1.0) * dt),
                        fmt(r.ceil().max(1.0) * dt)
                    )),
                ),
            }
        }
        (self.count() == before).then_some(Grid {
            dt,
            steps,
            control_every,
            t_end: steps as f64 * dt,
        })
    }
}
