//! The integral of the controller's own past outputs over a moving window, in O(1) per step.
//!
//! The PPC law needs `I(t) = integral over [theta_s(t) - taubar_u, t] of u(s) ds` (SPEC section 2).
//! Each output `u(t_j)` is held until the next instant `t_j+1` (zero-order hold; `u = 0` before
//! the first instant), so the running integral
//!
//! ```text
//! S(t) = integral over [t_first, t] of u(s) ds,   S(t_j+1) = S(t_j) + u(t_j) (t_j+1 - t_j)
//! ```
//!
//! is piecewise linear with breaks at the instants, and linear interpolation of the stored
//! `S(t_j)` is exact. Hence `I(t) = S(t) - S(a)` with `a = theta_s - taubar_u`, where `S(a)` is read
//! from a [`DelayLine`]: a whole number of held outputs plus a fractional first bin.

use crate::delay_line::{DelayLine, DelayLineError, Interpolation};

/// Running integral of a held, vector-valued signal with a readable past (see module docs).
#[derive(Debug, Clone)]
pub struct OutputIntegral {
    /// `S(t_j)` at every recorded instant.
    history: DelayLine,
    /// `S(last_t)`.
    s_last: Vec<f64>,
    /// The output held since `last_t`.
    u_last: Vec<f64>,
    /// `S` at the query instant (scratch).
    s_now: Vec<f64>,
    /// The stamp of the last recorded output, if any.
    last_t: Option<f64>,
}

impl OutputIntegral {
    /// An integral of an `n`-vector signal whose window reaches back at most `max_window`
    /// seconds, with instants at least `min_spacing` apart (the history holds
    /// [`DelayLine::capacity_for`]`(max_window, min_spacing)` instants).
    pub fn new(
        n: usize,
        max_window: f64,
        min_spacing: f64,
    ) -> Result<OutputIntegral, DelayLineError> {
        let cap = DelayLine::capacity_for(max_window, min_spacing);
        Ok(OutputIntegral {
            history: DelayLine::new(n, cap, &vec![0.0; n], Interpolation::Linear)?,
            s_last: vec![0.0; n],
            u_last: vec![0.0; n],
            s_now: vec![0.0; n],
            last_t: None,
        })
    }

    /// Forgets every instant: back to `u = 0` before the next one (allocation-free).
    pub fn reset(&mut self) {
        self.history.clear();
        self.s_last.fill(0.0);
        self.u_last.fill(0.0);
        self.s_now.fill(0.0);
        self.last_t = None;
    }

    /// The number of instants held.
    pub fn capacity(&self) -> usize {
        self.history.capacity()
    }

    /// Writes `integral over [a, t] of u(s) ds` into `out`, for `a <= t` and `t` at or after the
    /// last recorded instant: [`Self::advance`] to `t`, then [`Self::since`] `a`. `t` must
    /// increase from call to call.
    pub fn window(&mut self, a: f64, t: f64, out: &mut [f64]) -> Result<(), DelayLineError> {
        self.advance(t)?;
        self.since(a, out)
    }

    /// Moves the query instant to `t` (at or after the last recorded instant):
    /// `S(t) = S(last_t) + u_last (t - last_t)`, stamped into the history so that later
    /// windows can start inside `(last_t, t]`. `t` must increase from call to call.
    pub fn advance(&mut self, t: f64) -> Result<(), DelayLineError> {
        match self.last_t {
            Some(last) if t > last => {
                for ((s, s0), u) in self.s_now.iter_mut().zip(&self.s_last).zip(&self.u_last) {
                    *s = s0 + u * (t - last);
                }
                self.history.push(t, &self.s_now)
            }
            Some(_) => {
                crate::copy_slice(&mut self.s_now, &self.s_last);
                Ok(())
            }
            None => {
                self.s_now.fill(0.0);
                self.history.push(t, &self.s_now)
            }
        }
    }

    /// Writes `integral over [a, t] of u(s) ds = S(t) - S(a)` into `out`, `t` the instant of
    /// the last [`Self::advance`]; `S(a)` is read from the history by linear interpolation
    /// (exact: `S` is piecewise linear with breaks at the instants).
    pub fn since(&mut self, a: f64, out: &mut [f64]) -> Result<(), DelayLineError> {
        self.history.read_monotone(a, out)?;
        for (o, s) in out.iter_mut().zip(&self.s_now) {
            *o = s - *o;
        }
        Ok(())
    }

    /// Records that `u` is output from instant `t` on (call after [`Self::window`] at the
    /// same `t`).
    pub fn hold(&mut self, t: f64, u: &[f64]) {
        // `s_now` is rewritten by the next window: swapping saves a copy.
        std::mem::swap(&mut self.s_last, &mut self.s_now);
        crate::copy_slice(&mut self.u_last, u);
        self.last_t = Some(t);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn equals_the_closed_form_for_a_constant_past_output() {
        // u = c from t = 0 on, window [t - w, t]: I = c min(w, t) (u = 0 before t = 0).
        let (dt, w, c) = (1e-4, 0.023, [1.5, -0.25]);
        let mut integ = OutputIntegral::new(2, w, dt).unwrap();
        let mut out = [0.0; 2];
        for k in 0..2000usize {
            let t = k as f64 * dt;
            integ.window(t - w, t, &mut out).unwrap();
            for j in 0..2 {
                let exact = c[j] * w.min(t);
                assert!(
                    (out[j] - exact).abs() < 1e-12,
                    "k = {k}: {} vs {exact}",
                    out[j]
                );
            }
            integ.hold(t, &c);
        }
    }

    #[test]
    fn fractional_first_bin_with_a_varying_output() {
        // u_k = k held on [k dt, (k+1) dt). Window [t - w, t] with w = 2.5 dt at t = 10 dt:
        // covers half of bin 7 plus bins 8, 9: 0.5 * 7 + 8 + 9 = 20.5 (times dt).
        let dt = 0.01;
        let mut integ = OutputIntegral::new(1, 0.05, dt).unwrap();
        let mut out = [0.0];
        for k in 0..=10usize {
            let t = k as f64 * dt;
            integ.window(t - 2.5 * dt, t, &mut out).unwrap();
            integ.hold(t, &[k as f64]);
        }
        assert!((out[0] - 20.5 * dt).abs() < 1e-12, "{}", out[0]);
    }

    #[test]
    fn sparse_instants_integrate_the_held_value() {
        // Instants every 5 ms (a sampled controller): the held value integrates between them.
        let mut integ = OutputIntegral::new(1, 0.02, 0.005).unwrap();
        let mut out = [0.0];
        for k in 0..10usize {
            let t = k as f64 * 0.005;
            integ.window(t - 0.012, t, &mut out).unwrap();
            integ.hold(t, &[2.0]);
        }
        assert!((out[0] - 2.0 * 0.012).abs() < 1e-12);
    }

    #[test]
    fn reset_forgets_the_past_outputs() {
        // After a reset the window integrates only what was held since: u = 0 before.
        let dt = 0.01;
        let mut integ = OutputIntegral::new(1, 0.05, dt).unwrap();
        let mut out = [0.0];
        for k in 0..10usize {
            integ
                .window(k as f64 * dt - 0.04, k as f64 * dt, &mut out)
                .unwrap();
            integ.hold(k as f64 * dt, &[3.0]);
        }
        assert!((out[0] - 3.0 * 0.04).abs() < 1e-12);
        integ.reset();
        // Instants restart at t = 0 (earlier than before the reset: allowed after a reset).
        for k in 0..3usize {
            let t = k as f64 * dt;
            integ.window(t - 0.04, t, &mut out).unwrap();
            integ.hold(t, &[1.0]);
        }
        assert!((out[0] - 1.0 * 0.02).abs() < 1e-12, "{}", out[0]);
    }
}
