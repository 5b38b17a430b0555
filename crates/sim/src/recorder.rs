//! The recorders: read-only probes that keep every `record_every`-th tick (and the last):
//! [`Recorder`] in a preallocated in-memory table, [`CsvRecorder`] streamed as `trajectory.csv`
//! rows to any writer (memory stays bounded whatever the horizon). Both lay a tick out by
//! [`write_row`], so they hold the same values in the same order.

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

/// Appends the row of tick `v` (the [`column_names`] order) to `row`.
pub fn write_row(v: &TickView<'_>, row: &mut Vec<f64>) {
    let d = v.diagnostics;
    row.push(v.t);
    let groups: [&[f64]; 4] = [v.q, v.qd, v.q_ref, v.qd_ref];
    for g in groups {
        row.extend_from_slice(g);
    }
    for (q, r) in v.q.iter().zip(v.q_ref) {
        row.push(q - r);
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
        row.extend_from_slice(g);
    }
    row.push(v.tau_s);
    row.push(v.tau_u);
}

/// Whether tick `v` is recorded when keeping every `every`-th tick and the last.
#[inline]
pub fn recorded(v: &TickView<'_>, every: u64) -> bool {
    v.k.is_multiple_of(every) || v.last
}

/// One CSV line: the values in shortest round-trip form (`{:?}`), comma-separated, `\n`; a
/// value that is not finite (undefined, e.g. a networked run's delay before its first
/// packet) is an empty field, never `NaN` or `inf`.
pub fn csv_line(row: &[f64], out: &mut String) {
    use std::fmt::Write as _;
    for (j, x) in row.iter().enumerate() {
        if j > 0 {
            out.push(',');
        }
        if x.is_finite() {
            let _ = write!(out, "{x:?}");
        }
    }
    out.push('\n');
}

impl Probe for Recorder {
    fn observe(&mut self, v: &TickView<'_>) {
        if recorded(v, self.every) {
            write_row(v, &mut self.data);
        }
    }
}

/// A probe that streams `trajectory.csv` to a writer: the header at construction, then one
/// line per recorded tick. Its buffers are allocated once; the first write error is kept
/// (later rows are skipped) and returned by [`CsvRecorder::finish`], so that a full disk is an
/// error, never a short file taken for a whole one.
#[derive(Debug)]
pub struct CsvRecorder<W: std::io::Write> {
    out: W,
    every: u64,
    row: Vec<f64>,
    line: String,
    rows: u64,
    error: Option<std::io::Error>,
}

impl<W: std::io::Write> CsvRecorder<W> {
    /// A recorder of `n` joints keeping every `every`-th tick (and the last) into `out`,
    /// which receives the header line at once.
    pub fn new(n: usize, every: u64, mut out: W) -> CsvRecorder<W> {
        let header = column_names(n).join(",") + "\n";
        let error = out.write_all(header.as_bytes()).err();
        let width = 1 + JOINT_COLUMNS.len() * n + 2;
        CsvRecorder {
            out,
            every: every.max(1),
            row: Vec::with_capacity(width),
            line: String::with_capacity(width * 25 + 1),
            rows: 0,
            error,
        }
    }

    /// Rows written.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Flushes and returns the writer, or the first write error.
    pub fn finish(mut self) -> std::io::Result<W> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        self.out.flush()?;
        Ok(self.out)
    }
}

impl<W: std::io::Write> Probe for CsvRecorder<W> {
    fn observe(&mut self, v: &TickView<'_>) {
        if self.error.is_some() || !recorded(v, self.every) {
            return;
        }
        self.row.clear();
        write_row(v, &mut self.row);
        self.line.clear();
        csv_line(&self.row, &mut self.line);
        match self.out.write_all(self.line.as_bytes()) {
            Ok(()) => self.rows += 1,
            Err(e) => self.error = Some(e),
        }
    }
}
