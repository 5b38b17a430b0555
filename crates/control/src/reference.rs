//! Per-joint sinusoids: the reference trajectory `x_d(t)` of the controller component (and, in
//! the simulator, the disturbance `d(t)`).
//!
//! ```text
//! x_i(t)   = offset_i + a_i sin(w_i t + phase_i),   w_i = 2 pi f_i
//! x_i'(t)  = a_i w_i cos(w_i t + phase_i)
//! x_i''(t) = -a_i w_i^2 sin(w_i t + phase_i)
//! ```

use std::f64::consts::TAU;

use crate::config_error::ConfigErrors;

/// Per-joint sinusoids with their first two derivatives (see the module docs). Build with
/// [`Sinusoids::new`]; [`Sinusoids::validate`] (or the component using it) checks the values.
#[derive(Debug, Clone, PartialEq)]
pub struct Sinusoids {
    amplitude: Vec<f64>,
    frequency_hz: Vec<f64>,
    /// `2 pi f_i` \[rad/s\], computed once.
    omega: Vec<f64>,
    phase: Vec<f64>,
    offset: Vec<f64>,
    /// `x_i(t)` for the joints whose value does not depend on `t` (`w_i = 0`, see
    /// [`constant_value`]), else `None`: [`Sinusoids::value`] skips their `sin`.
    constant: Vec<Option<f64>>,
}

/// The value of a sinusoid with `w = 0` when it is the same, bit for bit, at every finite `t`:
/// the argument `0 t + phase` is `phase` unless `phase = 0`, where it is `+-0` with the sign of
/// `t`; then `offset + a sin(+-0) = offset + (+-0)` is `offset` whatever that sign if
/// `offset != 0`.
fn constant_value(a: f64, w: f64, phase: f64, offset: f64) -> Option<f64> {
    (w == 0.0 && (phase != 0.0 || offset != 0.0)).then(|| offset + a * (w * 1.0 + phase).sin())
}

/// The four field paths of a set of sinusoids, in the order amplitude, frequency, phase,
/// offset.
pub(crate) type SinusoidPaths = [&'static str; 4];

/// The paths of the controller's reference.
pub(crate) const REFERENCE_PATHS: SinusoidPaths = [
    "reference.amplitude",
    "reference.frequency_hz",
    "reference.phase",
    "reference.offset",
];

impl Sinusoids {
    /// Sinusoids with amplitudes `a_i`, frequencies `f_i` \[Hz\], phases \[rad\] and offsets, one
    /// entry per joint. Unchecked: see [`Sinusoids::validate`].
    pub fn new(
        amplitude: Vec<f64>,
        frequency_hz: Vec<f64>,
        phase: Vec<f64>,
        offset: Vec<f64>,
    ) -> Sinusoids {
        let omega: Vec<f64> = frequency_hz.iter().map(|f| TAU * f).collect();
        let constant = (0..amplitude.len())
            .map(|i| match (omega.get(i), phase.get(i), offset.get(i)) {
                (Some(&w), Some(&p), Some(&c)) => constant_value(amplitude[i], w, p, c),
                _ => None,
            })
            .collect();
        Sinusoids {
            amplitude,
            frequency_hz,
            omega,
            phase,
            offset,
            constant,
        }
    }

    /// Number of joints (the amplitudes' length).
    pub fn len(&self) -> usize {
        self.amplitude.len()
    }

    /// Whether there are no joints.
    pub fn is_empty(&self) -> bool {
        self.amplitude.is_empty()
    }

    /// Amplitudes `a_i`.
    pub fn amplitude(&self) -> &[f64] {
        &self.amplitude
    }

    /// Frequencies `f_i` \[Hz\].
    pub fn frequency_hz(&self) -> &[f64] {
        &self.frequency_hz
    }

    /// Angular frequencies `w_i = 2 pi f_i` \[rad/s\].
    pub fn omega(&self) -> &[f64] {
        &self.omega
    }

    /// Phases \[rad\].
    pub fn phase(&self) -> &[f64] {
        &self.phase
    }

    /// Offsets.
    pub fn offset(&self) -> &[f64] {
        &self.offset
    }

    /// Checks `n` joints: every vector has `n` entries, amplitudes, phases and offsets are
    /// finite, frequencies finite and `>= 0` with `2 pi f`, `a 2 pi f` and `a (2 pi f)^2`
    /// finite (so that no derivative overflows). Paths `amplitude`, `frequency_hz`, `phase`,
    /// `offset`.
    pub fn validate(&self, n: usize) -> Result<(), ConfigErrors> {
        let mut errors = ConfigErrors::default();
        self.check(
            n,
            ["amplitude", "frequency_hz", "phase", "offset"],
            &mut errors,
        );
        errors.into_result(|| ())
    }

    pub(crate) fn check(&self, n: usize, paths: SinusoidPaths, errors: &mut ConfigErrors) {
        let [pa, pf, pp, po] = paths;
        let fix_finite = "use a finite number";
        for (path, v) in [(pa, &self.amplitude), (pp, &self.phase), (po, &self.offset)] {
            if errors.length(path, v.len(), n) {
                for (i, &x) in v.iter().enumerate() {
                    if !x.is_finite() {
                        errors.push(path, Some(i), x, "must be finite", fix_finite);
                    }
                }
            }
        }
        if !errors.length(pf, self.frequency_hz.len(), n) {
            return;
        }
        for (i, &f) in self.frequency_hz.iter().enumerate() {
            if !(f >= 0.0 && f.is_finite()) {
                errors.push(
                    pf,
                    Some(i),
                    f,
                    "must be finite and >= 0",
                    "use a non-negative frequency in Hz (a negative one is a phase shift of pi)",
                );
                continue;
            }
            let (w, a) = (self.omega[i], self.amplitude.get(i).copied().unwrap_or(0.0));
            if !a.is_finite() {
                continue; // reported with the amplitude
            }
            if !(w.is_finite() && (a * w).is_finite() && (a * w * w).is_finite()) {
                errors.push(
                    pf,
                    Some(i),
                    f,
                    "makes 2 pi f, a 2 pi f or a (2 pi f)^2 overflow",
                    "use a frequency of a physical trajectory (a few Hz)",
                );
            }
        }
    }

    /// `x(t)` into `out` (one entry per joint); bit for bit the `x` of
    /// [`Sinusoids::derivatives`], without the cosine (and without the sine of a joint whose
    /// value is constant).
    #[inline]
    pub fn value(&self, t: f64, out: &mut [f64]) {
        for (((((o, a), w), p), c), k) in out
            .iter_mut()
            .zip(&self.amplitude)
            .zip(&self.omega)
            .zip(&self.phase)
            .zip(&self.offset)
            .zip(&self.constant)
        {
            *o = match k {
                Some(x) => *x,
                None => c + a * (w * t + p).sin(),
            };
        }
    }

    /// `x(t)`, `x'(t)`, `x''(t)` into the three slices (one entry per joint each).
    #[inline]
    pub fn derivatives(&self, t: f64, x: &mut [f64], xd: &mut [f64], xdd: &mut [f64]) {
        let n = x
            .len()
            .min(xd.len())
            .min(xdd.len())
            .min(self.amplitude.len())
            .min(self.omega.len())
            .min(self.phase.len())
            .min(self.offset.len());
        for i in 0..n {
            let (s, c) = (self.omega[i] * t + self.phase[i]).sin_cos();
            let (a, w) = (self.amplitude[i], self.omega[i]);
            x[i] = self.offset[i] + a * s;
            xd[i] = a * w * c;
            xdd[i] = -a * w * w * s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_finite_differences() {
        let s = Sinusoids::new(vec![0.3], vec![2.0 / TAU], vec![0.4], vec![0.1]);
        assert_eq!(s.omega(), &[2.0]);
        let (mut x, mut xd, mut xdd) = ([0.0], [0.0], [0.0]);
        let (mut p, mut m) = ([0.0], [0.0]);
        let h = 1e-5;
        s.derivatives(0.7, &mut x, &mut xd, &mut xdd);
        s.value(0.7 + h, &mut p);
        s.value(0.7 - h, &mut m);
        assert!((x[0] - (0.1 + 0.3 * (1.4f64 + 0.4).sin())).abs() < 1e-15);
        assert!(((p[0] - m[0]) / (2.0 * h) - xd[0]).abs() < 1e-8);
        assert!(((p[0] - 2.0 * x[0] + m[0]) / (h * h) - xdd[0]).abs() < 1e-4);
    }

    #[test]
    fn validation_refuses_overflowing_frequencies_and_reports_every_problem() {
        // 1e308 Hz: 2 pi f overflows; 1e155 Hz with a = 1: (2 pi f)^2 overflows.
        let s = Sinusoids::new(
            vec![1.0, f64::NAN, 1.0, 0.2],
            vec![1e308, 0.1, 1e155, -1.0],
            vec![0.0; 4],
            vec![0.0, 0.0, 0.0, f64::INFINITY],
        );
        let e = s.validate(4).unwrap_err();
        assert!(e.has("frequency_hz", Some(0)), "{e}");
        assert!(e.has("amplitude", Some(1)), "{e}");
        assert!(e.has("frequency_hz", Some(2)), "{e}");
        assert!(e.has("frequency_hz", Some(3)), "{e}");
        assert!(e.has("offset", Some(3)), "{e}");
        assert_eq!(e.errors().len(), 5, "{e}");
        // 1e155 Hz would make x'' infinite: check what was refused really overflows.
        let w = TAU * 1e155;
        assert!(w.is_finite() && !(w * w).is_finite());
        // A length mismatch names the vector.
        let s = Sinusoids::new(vec![1.0], vec![0.1, 0.1], vec![0.0, 0.0], vec![0.0, 0.0]);
        let e = s.validate(2).unwrap_err();
        assert_eq!(e.errors().len(), 1);
        assert_eq!((e.0[0].path, e.0[0].value), ("amplitude", 1.0));
        assert!(
            Sinusoids::new(vec![1.0], vec![0.0], vec![0.0], vec![0.0])
                .validate(1)
                .is_ok()
        );
    }

    #[test]
    fn value_is_the_value_of_derivatives_bit_for_bit_constant_joints_included() {
        // Joint 3 is constant (w = 0, offset 0.2: the paper's d_2); joint 4 has w = 0 with a
        // zero phase and offset (not cached: its zero's sign follows t's).
        let s = Sinusoids::new(
            vec![0.3, 0.5, 0.0, 0.7],
            vec![0.1, 2.0, 0.0, 0.0],
            vec![0.0, 1.0, 0.0, 0.0],
            vec![0.0, -0.1, 0.2, 0.0],
        );
        assert_eq!(s.constant, vec![None, None, Some(0.2), None]);
        let (mut v, mut x, mut xd, mut xdd) = ([0.0; 4], [0.0; 4], [0.0; 4], [0.0; 4]);
        for k in -500..5000 {
            let t = k as f64 * 1.3e-3;
            s.value(t, &mut v);
            s.derivatives(t, &mut x, &mut xd, &mut xdd);
            assert_eq!(v.map(f64::to_bits), x.map(f64::to_bits), "t = {t}");
        }
    }
}
