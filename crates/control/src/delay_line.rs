//! A time-stamped history ("delay line") read at any past time.
//!
//! Samples `(t_j, x_j)` are pushed with strictly increasing stamps into a fixed-capacity ring
//! buffer. [`DelayLine::read`] returns `x(t)` for any `t` covered by the buffer:
//!
//! ```text
//! t <  t_first (nothing evicted yet):  x(t) = x_initial               (pre-history hold)
//! t >= t_newest:                       x(t) = x_newest                (no extrapolation)
//! t_j <= t < t_j+1, Linear:            x(t) = x_j + (t - t_j) / (t_j+1 - t_j) (x_j+1 - x_j)
//! t_j <= t < t_j+1, ZeroOrderHold:     x(t) = x_j
//! ```
//!
//! A query within [`TIME_TOLERANCE`] of a stamp returns that sample exactly, so that a delay
//! which is a whole number of steps lands on its sample despite rounding in `t - tau`. Delays
//! are never rounded to the step otherwise. A query older than the oldest retained sample,
//! after samples have been evicted, is an error: the line was sized too small for the delay.
//!
//! Nothing allocates after [`DelayLine::new`]; `push` is O(1), `read` O(log capacity), and
//! [`DelayLine::read_monotone`] O(1) for query times that advance with the stamps.

/// Stamps closer than this \[s\] to a query are treated as equal to it (1 ns).
pub const TIME_TOLERANCE: f64 = 1e-9;

/// How values between two stamps are read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Interpolation {
    /// Linear interpolation between the two neighbouring samples (continuous signals).
    #[default]
    Linear,
    /// The latest sample at or before the query (a zero-order hold).
    ZeroOrderHold,
}

/// What went wrong in a [`DelayLine`] operation. `Copy`, so the real-time path can return it.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum DelayLineError {
    /// The query is older than the oldest sample still held: the history is too short for
    /// this delay.
    #[error(
        "history too short: asked for t = {requested} but the oldest sample held is at \
         t = {oldest}; size the history for the largest delay"
    )]
    Evicted {
        /// The requested time \[s\].
        requested: f64,
        /// The oldest stamp still held \[s\].
        oldest: f64,
    },
    /// A pushed stamp is not later than the previous one.
    #[error("stamps must increase: pushed t = {t} after t = {last}")]
    NotIncreasing {
        /// The pushed stamp.
        t: f64,
        /// The previous stamp.
        last: f64,
    },
    /// A pushed stamp or value, or a query time, is NaN or infinite.
    #[error("non-finite time or value")]
    NonFinite,
    /// A line was asked for fewer than 2 samples.
    #[error("a delay line needs a capacity of at least 2 samples, got {capacity}")]
    Capacity {
        /// The capacity asked for.
        capacity: usize,
    },
    /// The line's buffers cannot be allocated.
    #[error("a delay line of {capacity} samples of width {width} cannot be allocated")]
    TooLarge {
        /// The capacity asked for.
        capacity: usize,
        /// The width asked for.
        width: usize,
    },
    /// A slice's length differs from the line's width.
    #[error("slice of length {got} for a delay line of width {width}")]
    Width {
        /// The line's width.
        width: usize,
        /// The slice's length.
        got: usize,
    },
}

/// A fixed-capacity, time-stamped ring buffer of `width`-vectors. See the module docs.
#[derive(Debug, Clone)]
pub struct DelayLine {
    width: usize,
    capacity: usize,
    interpolation: Interpolation,
    /// Stamps, ring-indexed, length `capacity`.
    times: Vec<f64>,
    /// Values, ring-indexed, `capacity x width` row-major.
    values: Vec<f64>,
    /// Ring index of the oldest sample.
    first: usize,
    /// Number of samples held.
    len: usize,
    /// Whether any sample has been overwritten.
    evicted: bool,
    /// Value before the first sample (length `width`).
    initial: Vec<f64>,
    /// Samples pushed since the last clear (the sequence number of the next sample).
    pushed: u64,
    /// Sequence number of the bracket found by the last [`DelayLine::read_monotone`].
    cursor: u64,
}

impl DelayLine {
    /// A line of `width`-vectors holding at most `capacity` (>= 2) samples, returning `initial`
    /// for times before its first sample. Errors: `initial.len() != width`
    /// ([`DelayLineError::Width`]), `capacity < 2` ([`DelayLineError::Capacity`]), or a
    /// buffer that cannot be allocated ([`DelayLineError::TooLarge`]).
    pub fn new(
        width: usize,
        capacity: usize,
        initial: &[f64],
        interpolation: Interpolation,
    ) -> Result<DelayLine, DelayLineError> {
        if initial.len() != width {
            return Err(DelayLineError::Width {
                width,
                got: initial.len(),
            });
        }
        if capacity < 2 {
            return Err(DelayLineError::Capacity { capacity });
        }
        let too_large = DelayLineError::TooLarge { capacity, width };
        let cells = capacity.checked_mul(width).ok_or(too_large)?;
        let mut times = Vec::new();
        let mut values = Vec::new();
        times.try_reserve_exact(capacity).map_err(|_| too_large)?;
        values.try_reserve_exact(cells).map_err(|_| too_large)?;
        times.resize(capacity, 0.0);
        values.resize(cells, 0.0);
        Ok(DelayLine {
            width,
            capacity,
            interpolation,
            times,
            values,
            first: 0,
            len: 0,
            evicted: false,
            initial: initial.to_vec(),
            pushed: 0,
            cursor: 0,
        })
    }

    /// The capacity that serves every delay up to `max_delay` when samples are pushed at least
    /// every `spacing` seconds: `ceil(max_delay / spacing) + 2` (one sample on each side of the
    /// oldest query).
    pub fn capacity_for(max_delay: f64, spacing: f64) -> usize {
        ((max_delay / spacing) * (1.0 + 1e-12)).ceil() as usize + 2
    }

    /// The number of samples this line holds at most.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The width of each sample.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Number of samples currently held.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no sample has been pushed yet.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The stamp of the newest sample, if any.
    pub fn newest_time(&self) -> Option<f64> {
        (self.len > 0).then(|| self.times[self.ring(self.len - 1)])
    }

    /// Forgets every sample (keeps the capacity and the initial value).
    pub fn clear(&mut self) {
        self.first = 0;
        self.len = 0;
        self.evicted = false;
        self.pushed = 0;
        self.cursor = 0;
    }

    #[inline]
    fn ring(&self, logical: usize) -> usize {
        let i = self.first + logical;
        if i >= self.capacity {
            i - self.capacity
        } else {
            i
        }
    }

    #[inline]
    fn sample(&self, logical: usize) -> &[f64] {
        let r = self.ring(logical);
        &self.values[r * self.width..(r + 1) * self.width]
    }

    /// Appends the sample `x` stamped `t`, evicting the oldest sample when full.
    pub fn push(&mut self, t: f64, x: &[f64]) -> Result<(), DelayLineError> {
        if x.len() != self.width {
            return Err(DelayLineError::Width {
                width: self.width,
                got: x.len(),
            });
        }
        if !t.is_finite() || x.iter().any(|v| !v.is_finite()) {
            return Err(DelayLineError::NonFinite);
        }
        if let Some(last) = self.newest_time()
            && t <= last
        {
            return Err(DelayLineError::NotIncreasing { t, last });
        }
        let slot = if self.len == self.capacity {
            let s = self.first;
            self.first = self.ring(1);
            self.evicted = true;
            s
        } else {
            self.len += 1;
            self.ring(self.len - 1)
        };
        self.times[slot] = t;
        crate::copy_slice(
            &mut self.values[slot * self.width..(slot + 1) * self.width],
            x,
        );
        self.pushed += 1;
        Ok(())
    }

    /// Writes `x(t)` into `out` (see the module docs for the rule). The bracket is found by
    /// binary search, O(log capacity).
    pub fn read(&self, t: f64, out: &mut [f64]) -> Result<(), DelayLineError> {
        if let Some(newest) = self.locate(t, out)? {
            let lo = self.bisect(0, newest, t);
            self.interpolate(lo, t, out);
        }
        Ok(())
    }

    /// [`DelayLine::read`] for query times that (mostly) do not decrease from call to call,
    /// as the reads of a delay line at `t - tau(t)` with `|tau'| < 1`: the search starts at the
    /// bracket of the previous call and walks forward, O(1) per call when the queries advance by
    /// about one sample (a backward query falls back to the binary search). The bracket is the
    /// same as [`DelayLine::read`]'s (the largest stamp `<= t + tol` is unique), so the value
    /// is bit for bit the same.
    pub fn read_monotone(&mut self, t: f64, out: &mut [f64]) -> Result<(), DelayLineError> {
        if out.len() != self.width {
            return Err(DelayLineError::Width {
                width: self.width,
                got: out.len(),
            });
        }
        if !t.is_finite() {
            return Err(DelayLineError::NonFinite);
        }
        // Fast path: walk the previous bracket forward while the next stamp is <= t + tol.
        // A bracket j with t_j <= t + tol < t_j+1 (j + 1 held) is the read's: it implies
        // t >= t_oldest - tol (no pre-history) and t < t_newest - tol (not the newest).
        let limit = t + TIME_TOLERANCE;
        let oldest_seq = self.pushed - self.len as u64;
        if self.len >= 2 && self.cursor >= oldest_seq {
            let mut j = (self.cursor - oldest_seq) as usize;
            if self.times[self.ring(j)] <= limit {
                let mut steps = 0;
                while j + 1 < self.len && steps < 4 {
                    let next = self.times[self.ring(j + 1)];
                    if next > limit {
                        // At the ends, `read`'s own boundary tests decide (they differ from
                        // the bracket's only by rounding at the boundary).
                        let edge = (j + 2 == self.len && t >= next - TIME_TOLERANCE)
                            || (j == 0 && t < self.times[self.first] - TIME_TOLERANCE);
                        if edge {
                            break;
                        }
                        self.cursor = oldest_seq + j as u64;
                        self.interpolate(j, t, out);
                        return Ok(());
                    }
                    j += 1;
                    steps += 1;
                }
            }
        }
        // General path: the checks of `read`, then the bracket by bisection.
        let Some(newest) = self.locate(t, out)? else {
            return Ok(());
        };
        let j = self.bisect(0, newest, t);
        self.cursor = oldest_seq + j as u64;
        self.interpolate(j, t, out);
        Ok(())
    }

    /// Checks the arguments and serves the queries that need no bracket (before the first
    /// sample, at or after the newest). Returns `Some(newest)` (its logical index) when the
    /// query lies strictly inside the held samples: `t_0 <= t + tol` and `t < t_newest - tol`.
    #[inline]
    fn locate(&self, t: f64, out: &mut [f64]) -> Result<Option<usize>, DelayLineError> {
        if out.len() != self.width {
            return Err(DelayLineError::Width {
                width: self.width,
                got: out.len(),
            });
        }
        if !t.is_finite() {
            return Err(DelayLineError::NonFinite);
        }
        if self.len == 0 {
            crate::copy_slice(out, &self.initial);
            return Ok(None);
        }
        let oldest = self.times[self.first];
        if t < oldest - TIME_TOLERANCE {
            if self.evicted {
                return Err(DelayLineError::Evicted {
                    requested: t,
                    oldest,
                });
            }
            crate::copy_slice(out, &self.initial);
            return Ok(None);
        }
        let newest = self.len - 1;
        if t >= self.times[self.ring(newest)] - TIME_TOLERANCE {
            crate::copy_slice(out, self.sample(newest));
            return Ok(None);
        }
        Ok(Some(newest))
    }

    /// The largest logical `j` in `[lo, hi)` with `t_j <= t + tol`, given `t_lo <= t + tol`
    /// and `t_hi > t + tol`.
    #[inline]
    fn bisect(&self, mut lo: usize, mut hi: usize, t: f64) -> usize {
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if self.times[self.ring(mid)] <= t + TIME_TOLERANCE {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        lo
    }

    /// `x(t)` from the bracket `[t_lo, t_lo+1)`.
    #[inline]
    fn interpolate(&self, lo: usize, t: f64, out: &mut [f64]) {
        let t0 = self.times[self.ring(lo)];
        if t <= t0 + TIME_TOLERANCE || self.interpolation == Interpolation::ZeroOrderHold {
            crate::copy_slice(out, self.sample(lo));
            return;
        }
        let t1 = self.times[self.ring(lo + 1)];
        let w = (t - t0) / (t1 - t0);
        let (a, b) = (self.sample(lo), self.sample(lo + 1));
        for ((o, x0), x1) in out.iter_mut().zip(a).zip(b) {
            *o = x0 + w * (x1 - x0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pushes `f(k dt)` for k = 0..=k_end into a fresh line.
    fn filled(
        f: impl Fn(f64) -> f64,
        dt: f64,
        k_end: usize,
        cap: usize,
        interp: Interpolation,
    ) -> DelayLine {
        let mut line = DelayLine::new(1, cap, &[-1.0], interp).unwrap();
        for k in 0..=k_end {
            let t = k as f64 * dt;
            line.push(t, &[f(t)]).unwrap();
        }
        line
    }

    #[test]
    fn zero_delay_passes_the_newest_sample_through() {
        let line = filled(|t| t * t, 1e-3, 100, 8, Interpolation::Linear);
        let mut out = [0.0];
        line.read(0.1, &mut out).unwrap();
        assert_eq!(out[0], 0.1f64 * 0.1);
    }

    #[test]
    fn holds_the_initial_value_until_the_delay_has_passed() {
        // A command stream pushed at every step k (value k + 1), read 5 steps late: the first
        // real value appears exactly at step 5; before, the pre-history value.
        let dt = 1e-4;
        let delay = 5.0 * dt;
        let mut line = DelayLine::new(1, 16, &[0.0], Interpolation::ZeroOrderHold).unwrap();
        let mut out = [f64::NAN];
        for k in 0..40usize {
            let t = k as f64 * dt;
            line.push(t, &[k as f64 + 1.0]).unwrap();
            line.read(t - delay, &mut out).unwrap();
            let expected = if k < 5 { 0.0 } else { (k - 5) as f64 + 1.0 };
            assert_eq!(out[0], expected, "step {k}");
        }
    }

    #[test]
    fn delayed_command_arrives_on_exactly_the_expected_step() {
        // One impulse pushed at step 12, delay 0.008 s = 80 steps of 1e-4 s: seen at step 92
        // only, for both interpolation modes (the delay is a whole number of steps).
        for interp in [Interpolation::Linear, Interpolation::ZeroOrderHold] {
            let dt = 1e-4;
            let mut line =
                DelayLine::new(1, DelayLine::capacity_for(0.008, dt), &[0.0], interp).unwrap();
            let mut seen = Vec::new();
            let mut out = [0.0];
            for k in 0..200usize {
                let t = k as f64 * dt;
                line.push(t, &[if k == 12 { 1.0 } else { 0.0 }]).unwrap();
                line.read(t - 0.008, &mut out).unwrap();
                if out[0] != 0.0 {
                    seen.push((k, out[0]));
                }
            }
            assert_eq!(seen, vec![(92, 1.0)], "{interp:?}");
        }
    }

    #[test]
    fn linear_read_is_exact_on_a_ramp() {
        let line = filled(|t| 3.0 * t - 1.0, 0.01, 50, 64, Interpolation::Linear);
        let mut out = [0.0];
        for &t in &[0.0, 0.003, 0.0101, 0.25, 0.37777, 0.4999] {
            line.read(t, &mut out).unwrap();
            assert!((out[0] - (3.0 * t - 1.0)).abs() < 1e-13, "t = {t}");
        }
    }

    #[test]
    fn zoh_read_returns_the_sample_at_or_before() {
        let line = filled(|t| t, 0.01, 50, 64, Interpolation::ZeroOrderHold);
        let mut out = [0.0];
        line.read(0.0199, &mut out).unwrap();
        assert!((out[0] - 0.01).abs() < 1e-15);
        line.read(0.02, &mut out).unwrap();
        assert!((out[0] - 0.02).abs() < 1e-15);
    }

    #[test]
    fn time_varying_delay_against_a_closed_form_signal() {
        // x(t) = sin(3 t) sampled at dt, read at t - tau(t) with tau(t) = 0.004 (1 + sin(pi t)).
        // Linear interpolation error is bounded by dt^2 / 8 max|x''| = dt^2 / 8 * 9.
        let dt = 1e-3;
        let tau = |t: f64| 0.004 * (1.0 + (std::f64::consts::PI * t).sin());
        let cap = DelayLine::capacity_for(0.008, dt);
        let mut line = DelayLine::new(1, cap, &[0.0], Interpolation::Linear).unwrap();
        let mut out = [0.0];
        let mut worst: f64 = 0.0;
        for k in 0..5000usize {
            let t = k as f64 * dt;
            line.push(t, &[(3.0 * t).sin()]).unwrap();
            let td = t - tau(t);
            line.read(td, &mut out).unwrap();
            let exact = if td < 0.0 { 0.0 } else { (3.0 * td).sin() };
            worst = worst.max((out[0] - exact).abs());
        }
        assert!(
            worst <= dt * dt / 8.0 * 9.0 + 1e-15,
            "worst error {worst:e}"
        );
        assert!(
            worst > 0.0,
            "a fractional delay must interpolate, not land on samples"
        );
    }

    #[test]
    fn evicted_history_is_an_error_not_a_silent_value() {
        let line = filled(|t| t, 1e-3, 100, 10, Interpolation::Linear);
        let mut out = [0.0];
        let err = line.read(0.05, &mut out).unwrap_err();
        assert!(matches!(err, DelayLineError::Evicted { .. }), "{err:?}");
        // The capacity rule serves exactly the delay it was sized for.
        let cap = DelayLine::capacity_for(0.0157, 1e-3);
        let line = filled(|t| t, 1e-3, 100, cap, Interpolation::Linear);
        line.read(0.1 - 0.0157, &mut out).unwrap();
        assert!((out[0] - (0.1 - 0.0157)).abs() < 1e-12);
    }

    #[test]
    fn bad_pushes_are_refused() {
        let mut line = DelayLine::new(2, 4, &[0.0, 0.0], Interpolation::Linear).unwrap();
        line.push(0.0, &[1.0, 2.0]).unwrap();
        assert!(matches!(
            line.push(0.0, &[1.0, 2.0]),
            Err(DelayLineError::NotIncreasing { .. })
        ));
        assert_eq!(
            line.push(1.0, &[f64::NAN, 0.0]),
            Err(DelayLineError::NonFinite)
        );
        assert_eq!(
            line.push(1.0, &[1.0]),
            Err(DelayLineError::Width { width: 2, got: 1 })
        );
        let mut out = [0.0; 3];
        assert!(line.read(0.0, &mut out).is_err());
    }

    #[test]
    fn bad_construction_is_an_error_not_a_panic() {
        let lin = Interpolation::Linear;
        assert_eq!(
            DelayLine::new(2, 4, &[0.0], lin).unwrap_err(),
            DelayLineError::Width { width: 2, got: 1 }
        );
        assert_eq!(
            DelayLine::new(1, 1, &[0.0], lin).unwrap_err(),
            DelayLineError::Capacity { capacity: 1 }
        );
        // capacity * width overflows usize: refused before any allocation.
        assert_eq!(
            DelayLine::new(4, usize::MAX / 2, &[0.0; 4], lin).unwrap_err(),
            DelayLineError::TooLarge {
                capacity: usize::MAX / 2,
                width: 4
            }
        );
        // More memory than can be reserved: refused by try_reserve, not an abort.
        assert!(matches!(
            DelayLine::new(1, usize::MAX / 16, &[0.0], lin),
            Err(DelayLineError::TooLarge { .. })
        ));
    }

    #[test]
    fn monotone_reads_are_bit_identical_to_binary_search_reads() {
        // A time-varying delay read every step (the cursor walks one sample), a coarser stream
        // of reads (every 7th step: the cursor walks further and bisects), occasional backward
        // queries (fallback), queries before the first sample and at the newest, and eviction
        // (the cursor's sample leaves the ring).
        for interp in [Interpolation::Linear, Interpolation::ZeroOrderHold] {
            let dt = 1e-3;
            let cap = DelayLine::capacity_for(0.03, dt);
            let mut line = DelayLine::new(2, cap, &[0.5, -0.5], interp).unwrap();
            let (mut a, mut b) = ([0.0; 2], [0.0; 2]);
            let mut compared = 0;
            for k in 0..3000usize {
                let t = k as f64 * dt;
                line.push(t, &[(3.0 * t).sin(), t * t]).unwrap();
                let tau = 0.015 * (1.0 + (2.0 * t).sin());
                let mut queries = vec![t - tau];
                if k % 7 == 0 {
                    queries.push(t - 0.001);
                }
                if k % 97 == 0 {
                    queries.push(t - 0.029); // far back: a backward jump for the cursor
                }
                if k < 20 {
                    queries.push(t - 0.05); // before the first sample (not evicted yet)
                }
                if k % 13 == 0 {
                    queries.push(t + 0.002); // after the newest sample
                    queries.push(t - 1e-3 + 5e-10); // within the tolerance of a stamp
                }
                for q in queries {
                    let ra = line.read(q, &mut a);
                    let rb = line.read_monotone(q, &mut b);
                    assert_eq!(ra, rb, "k {k} q {q}");
                    assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "k {k} q {q}");
                    compared += 1;
                }
            }
            assert!(compared > 3800);
        }
    }

    #[test]
    fn a_cleared_line_resets_its_cursor() {
        let mut line = DelayLine::new(1, 8, &[0.0], Interpolation::Linear).unwrap();
        let mut out = [0.0];
        for k in 0..20 {
            line.push(k as f64, &[k as f64]).unwrap();
            line.read_monotone(k as f64 - 2.5, &mut out).unwrap();
        }
        assert_eq!(out[0], 16.5);
        line.clear();
        assert!(line.is_empty());
        for k in 0..4 {
            line.push(k as f64, &[10.0 * k as f64]).unwrap();
        }
        line.read_monotone(1.5, &mut out).unwrap();
        assert_eq!(out[0], 15.0);
    }
}
