//! The recorder: a read-only probe that keeps every `record_every`-th tick (and the last) in a
//! preallocated column table, the content of `trajectory.csv`.

use crate::simulator::{Probe, TickView};

/// The per-joint quantities recorded, in column order (`<name>_<joint>`, 1-based joints):
/// true state, reference, true error and its funnel `lambda_i1(t)`, the controller's
/// velocity-stage error and funnel, its normalised errors, the torques, the disturbance and
/// its estimate.
pub const JOINT_COLUMNS: [&str; 14] = [
    "q", "qdot", "q_ref", "qdot_ref", "e", "bound", "ev", "bound2", "z", "sigma", "u", "f", "d",
    "d_hat",
];

/// Column names for `n` joints: `t`, then each quantity for every joint, then `tau_s`, `tau_u`.
pub fn column_names(n: usize) -> Vec<String> {
    let mut c = vec!["t".to_string()];
    for name in JOINT_COLUMNS {
        for i in 1..=n {
            c.push(format!("{name}_{i}"));
        }
    }
    c.push("tau_s".into());
    c.push("tau_u".into());
    c
}

/// Decimated, row-major record of a run.
#[derive(Debug, Clone)]
pub struct Recorder {
    n: usize,
    every: u64,
    width: usize,
    data: Vec<f64>,
}

impl Recorder {
    /// A recorder for `n` joints keeping every `every`-th tick, with room for `steps + 1`
    /// ticks preallocated (so that recording never allocates during a run).
    pub fn new(n: usize, every: u64, steps: u64) -> Recorder {
        let width = 1 + JOINT_COLUMNS.len() * n + 2;
        let rows = (steps / every.max(1)) as usize + 2;
        Recorder {
            n,
            every: every.max(1),
            width,
            data: Vec::with_capacity(rows * width),
        }
    }

    /// Column names.
    pub fn columns(&self) -> Vec<String> {
        column_names(self.n)
    }

    /// Number of values per row.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Number of rows recorded.
    pub fn rows(&self) -> usize {
        self.data.len() / self.width
    }

    /// Row `r`.
    pub fn row(&self, r: usize) -> &[f64] {
        &self.data[r * self.width..(r + 1) * self.width]
    }

    /// The values of column `name`, if it exists.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let j = self.columns().iter().position(|c| c == name)?;
        Some((0..self.rows()).map(|r| self.row(r)[j]).collect())
    }
}

impl Probe for Recorder {
    fn observe(&mut self, v: &TickView<'_>) {
        if !(v.k.is_multiple_of(self.every) || v.last) {
            return;
        }
        let d = v.diagnostics;
        self.data.push(v.t);
        let groups: [&[f64]; 4] = [v.q, v.qd, v.q_ref, v.qd_ref];
        for g in groups {
            self.data.extend_from_slice(g);
        }
        for i in 0..self.n {
            self.data.push(v.q[i] - v.q_ref[i]);
        }
        let rest: [&[f64]; 9] = [
            v.bound,
            &d.velocity_error,
            &d.velocity_bound,
            &d.z,
            &d.sigma,
            v.u,
            v.f,
            v.d,
            v.d_hat,
        ];
        for g in rest {
            self.data.extend_from_slice(g);
        }
        self.data.push(v.tau_s);
        self.data.push(v.tau_u);
    }
}
