//! `[initial]`, `[reference]`, `[disturbance]`: the initial state and the per-joint
//! sinusoids `x_i(t) = offset_i + amplitude_i sin(2 pi f_i t + phase_i)`.

use std::f64::consts::TAU;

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

    /// A per-joint sinusoid table: lengths, finite values, a frequency from 0 to the Nyquist
    /// frequency of the plant step, and finite derivatives `a w`, `a w^2` (the computed-torque
    /// baseline uses both) and bound `|offset| + |a|`.
    pub(crate) fn sinusoids(
        &mut self,
        key: &str,
        s: &SinusoidSpec,
        n: usize,
        grid: Option<&Grid>,
    ) -> Sinusoids {
        let amplitude = self.vector(&format!("{key}.amplitude"), &s.amplitude, n);
        let f = self.vector(&format!("{key}.frequency_hz"), &s.frequency_hz, n);
        let phase = self.vector(&format!("{key}.phase"), &s.phase, n);
        let offset = self.vector(&format!("{key}.offset"), &s.offset, n);
        for i in 0..n {
            let j = i + 1;
            let fk = format!("{key}.frequency_hz[{j}]");
            if f[i] < 0.0 {
                self.push(
                    Problem::new(fk.clone(), fmt(f[i]), "must be >= 0")
                        .fix("use a non-negative frequency; a negative one is a phase shift of pi"),
                );
            } else if let Some(g) = grid
                && f[i] > g.nyquist()
            {
                self.push(
                    Problem::new(
                        fk.clone(),
                        fmt(f[i]),
                        format!(
                            "is above the Nyquist frequency of the plant step, 1 / (2 sim.dt) = {} Hz: the simulation cannot represent it",
                            fmt(g.nyquist())
                        ),
                    )
                    .fix(format!("use a frequency below {} Hz, or a smaller sim.dt", fmt(g.nyquist()))),
                );
            }
            let w = TAU * f[i];
            let a = amplitude[i];
            if amplitude[i].is_finite() && w.is_finite() && !(a * w * w).is_finite() {
                self.push(
                    Problem::new(
                        format!("{key}.amplitude[{j}]"),
                        fmt(a),
                        format!(
                            "with frequency_hz = {} makes the second derivative a (2 pi f)^2 overflow",
                            fmt(f[i])
                        ),
                    )
                    .fix("use a smaller amplitude or frequency"),
                );
            } else if !(offset[i].abs() + a.abs()).is_finite()
                && offset[i].is_finite()
                && a.is_finite()
            {
                self.push(
                    Problem::new(
                        format!("{key}.offset[{j}]"),
                        fmt(offset[i]),
                        "plus the amplitude overflows",
                    )
                    .fix("use smaller values"),
                );
            }
        }
        Sinusoids::new(amplitude, f, phase, offset)
    }
}
