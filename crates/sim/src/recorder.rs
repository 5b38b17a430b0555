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

/// One CSV line: the values in shortest round-trip form ([`push_shortest`], the text of
/// `{:?}`), comma-separated, `\n`; a value that is not finite (undefined, e.g. a networked
/// run's delay before its first packet) is an empty field, never `NaN` or `inf`.
pub fn csv_line(row: &[f64], out: &mut String) {
    for (j, &x) in row.iter().enumerate() {
        if j > 0 {
            out.push(',');
        }
        if x.is_finite() {
            push_shortest(x, out);
        }
    }
    out.push('\n');
}

/// Appends the finite `x` in shortest round-trip form, the exact text of Rust's `{x:?}`
/// (`0.1`, `-3.0`, `1e-5`, `1.5e16`): the fewest significant digits that parse back to the
/// same `f64`, in positional notation for `1e-4 <= |x| < 1e16` (and `0`), otherwise as
/// `d.ddde<exp>`. The digits come from `zmij` (about 6x faster than `core::fmt`'s float
/// formatting), and its positional form, which reaches down to `1e-5`, is rewritten to
/// `{:?}`'s below `1e-4` (`0.0000ddd` to `d.dde-5`). From `1e11` up, where a decimal can lie
/// exactly halfway between two shortest candidates and the two algorithms break the tie
/// differently (the last digit), `core::fmt` writes it. No allocation beyond `out`'s growth.
pub fn push_shortest(x: f64, out: &mut String) {
    let a = x.abs();
    if a >= 1e11 {
        use std::fmt::Write as _;
        let _ = write!(out, "{x:?}");
        return;
    }
    let mut buf = zmij::Buffer::new();
    let s = buf.format_finite(x);
    if a != 0.0 && a < 1e-4 {
        // zmij: `0.0000ddd` for 1e-5 <= |x| < 1e-4; `{:?}`: `d.dde-5`.
        let (sign, rest) = match s.strip_prefix('-') {
            Some(r) => ("-", r),
            None => ("", s),
        };
        let Some(digits) = rest.strip_prefix("0.0000") else {
            // Below 1e-5 both write `d.ddde-N`.
            out.push_str(s);
            return;
        };
        out.push_str(sign);
        out.push_str(&digits[..1]);
        if digits.len() > 1 {
            out.push('.');
            out.push_str(&digits[1..]);
        }
        out.push_str("e-5");
    } else {
        out.push_str(s);
    }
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

#[cfg(test)]
mod tests {
    use super::{csv_line, push_shortest};

    fn check(x: f64) {
        let mut ours = String::new();
        push_shortest(x, &mut ours);
        assert_eq!(ours, format!("{x:?}"), "bits {:#x}", x.to_bits());
        assert_eq!(
            ours.parse::<f64>().unwrap().to_bits(),
            x.to_bits(),
            "{ours}"
        );
    }

    /// xorshift64: a fixed stream of bit patterns, no dependency.
    fn stream(mut s: u64) -> impl FnMut() -> u64 {
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        }
    }

    #[test]
    fn the_text_is_debugs_at_the_layout_boundaries() {
        for b in [
            1e-4,
            1e-5,
            1e16,
            1e15,
            1e-6,
            1.0,
            0.1,
            5e-324,
            f64::MIN_POSITIVE,
            f64::MAX,
        ] {
            let mut x = b;
            for _ in 0..40 {
                x = x.next_down();
            }
            for _ in 0..80 {
                check(x);
                check(-x);
                x = x.next_up();
            }
        }
        for x in [
            0.0,
            -0.0,
            9.999e-5,
            1.5e-5,
            2.5e16,
            123456.789,
            0.1 + 0.2,
            1.0 / 3.0,
        ] {
            check(x);
        }
    }

    #[test]
    fn the_text_is_debugs_for_every_exponent_and_random_digits() {
        let mut next = stream(0x9e37_79b9_7f4a_7c15);
        // Uniform bit patterns (every exponent, subnormals included; non-finite skipped).
        for _ in 0..300_000 {
            let x = f64::from_bits(next());
            if x.is_finite() {
                check(x);
            }
        }
        // The decades a trajectory holds, with short and long digit strings.
        for e in -30..30 {
            for _ in 0..2_000 {
                let m = 1.0 + (next() >> 11) as f64 / (1u64 << 53) as f64 * 9.0;
                let x = m * 10f64.powi(e);
                check(x);
                check((x * 1e3).round() / 1e3);
                check(-(x * 1e6).round() / 1e6);
            }
        }
    }

    #[test]
    fn a_line_leaves_undefined_values_empty() {
        let mut line = String::new();
        csv_line(&[1.0, f64::NAN, -2.5e-5, f64::INFINITY, 3e20], &mut line);
        assert_eq!(line, "1.0,,-2.5e-5,,3e20\n");
    }
}
