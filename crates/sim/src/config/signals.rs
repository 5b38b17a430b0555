//! `[initial]`, `[reference]`, `[disturbance]`: the initial state and the per-joint
//! sinusoids `x_i(t) = offset_i + amplitude_i sin(2 pi f_i t + phase_i)`.

use super::check::{Validator, fmt};
use super::grid::Grid;
use crate::error::Problem;
use crate::scenario::{InitialSpec, SinusoidSpec};
use crate::signals::Sinusoids;

impl Validator<'_> {
    /// `q(0)` and `qd(0)`: one value per joint; omitted, zeros for every joint.
    pub(crate) fn initial(&mut self, s: &InitialSpec, n: usize) -> (Vec<f64>, Vec<f64>) {
        let mut part = |key: &str, x: &[f64]| {
            if !self.given(key) && x.iter().all(|v| *v == 0.0) {
                vec![0.0; n]
            } else {
                self.vector(key, x, n)
            }
        };
        (part("initial.q", &s.q), part("initial.qd", &s.qd))
    }

    /// A per-joint sinusoid table: one value per joint, and a frequency up to the Nyquist
    /// frequency of the plant step (a simulation's limit). The values themselves (finite, a
    /// frequency `>= 0` whose derivatives do not overflow) are the reference's rules, checked
    /// once by `ppc_control::Sinusoids`: by the controller component for `[reference]`, here
    /// for `[disturbance]` (`own = true`).
    pub(crate) fn sinusoids(
        &mut self,
        key: &str,
        s: &SinusoidSpec,
        n: usize,
        grid: Option<&Grid>,
        own: bool,
    ) -> Sinusoids {
        let amplitude = self.shape(&format!("{key}.amplitude"), &s.amplitude, n);
        let f = self.shape(&format!("{key}.frequency_hz"), &s.frequency_hz, n);
        let phase = self.shape(&format!("{key}.phase"), &s.phase, n);
        let offset = self.shape(&format!("{key}.offset"), &s.offset, n);
        if let Some(g) = grid {
            for (i, &fi) in f.iter().enumerate() {
                if fi.is_finite() && fi > g.nyquist() {
                    self.push(
                        Problem::new(
                            format!("{key}.frequency_hz[{}]", i + 1),
                            fmt(fi),
                            format!(
                                "is above the Nyquist frequency of the plant step, 1 / (2 sim.dt) = {} Hz: the simulation cannot represent it",
                                fmt(g.nyquist())
                            ),
                        )
                        .fix(format!("use a frequency below {} Hz, or a smaller sim.dt", fmt(g.nyquist()))),
                    );
                }
            }
        }
        let signal = Sinusoids::new(amplitude, f, phase, offset);
        if own && let Err(e) = signal.validate(n) {
            self.component(&e, &format!("{key}."), &|_| false);
        }
        signal
    }
}
