//! The prescribed performance function `lambda(t)` and the error transform `T` (SPEC section 2).

/// The exponential performance function (paper eq. 8)
///
/// ```text
/// lambda(t) = (lambda_0 - lambda_inf) exp(-phi t) + lambda_inf
/// ```
///
/// evaluated with the same formula at negative `t` (the controller evaluates it at the delayed
/// time `theta_s = t - tau_s(t)`, which is negative near start).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Funnel {
    /// `lambda_0`, the bound at `t = 0`.
    pub start: f64,
    /// `lambda_inf > 0`, the steady-state bound.
    pub end: f64,
    /// `phi > 0`, the minimum convergence rate \[1/s\].
    pub rate: f64,
}

impl Funnel {
    /// `lambda(t)`.
    #[inline]
    pub fn value(&self, t: f64) -> f64 {
        (self.start - self.end) * (-self.rate * t).exp() + self.end
    }

    /// `lambda'(t) = -phi (lambda_0 - lambda_inf) exp(-phi t)`.
    #[inline]
    pub fn derivative(&self, t: f64) -> f64 {
        -self.rate * (self.start - self.end) * (-self.rate * t).exp()
    }

    /// Whether the parameters describe a valid funnel: finite, `end > 0`, `rate > 0`,
    /// `start >= end` (so that `lambda` is positive and non-increasing for `t >= 0`).
    pub fn is_valid(&self) -> bool {
        self.start.is_finite()
            && self.end.is_finite()
            && self.rate.is_finite()
            && self.end > 0.0
            && self.rate > 0.0
            && self.start >= self.end
    }
}

/// The error transform (paper eq. 4): `T(eta) = ln((1 + eta) / (1 - eta))` on `(-1, 1)`;
/// `T(eta) = 2 atanh(eta)`. Returns `None` outside the open interval (the funnel is left).
#[inline]
pub fn transform(eta: f64) -> Option<f64> {
    let a = eta.abs();
    if a < 1.0 {
        // T(eta) = sgn(eta) ln(1 + 2|eta| / (1 - |eta|)): exactly odd, and ln_1p of a positive
        // argument keeps full precision near 0 and near the boundary.
        Some((2.0 * a / (1.0 - a)).ln_1p().copysign(eta))
    } else {
        None
    }
}

/// The derivative of the transform: `T'(eta) = 2 / (1 - eta^2)` on `(-1, 1)`.
#[inline]
pub fn transform_derivative(eta: f64) -> Option<f64> {
    if eta.abs() < 1.0 {
        Some(2.0 / (1.0 - eta * eta))
    } else {
        None
    }
}

/// The inverse transform `T^-1(e) = tanh(e / 2)`, mapping the real line back into `(-1, 1)`.
#[inline]
pub fn inverse_transform(e: f64) -> f64 {
    (0.5 * e).tanh()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transform_is_odd_and_inverts() {
        for &eta in &[-0.999, -0.5, -1e-9, 0.0, 1e-12, 0.3, 0.9, 0.999_999] {
            let t = transform(eta).unwrap();
            assert!((t + transform(-eta).unwrap()).abs() < 1e-12);
            assert!((inverse_transform(t) - eta).abs() < 1e-12, "{eta}");
            // Against the printed form ln((1 + eta) / (1 - eta)).
            let printed = ((1.0 + eta) / (1.0 - eta)).ln();
            assert!((t - printed).abs() <= 1e-12 * (1.0 + printed.abs()));
        }
        assert_eq!(transform(1.0), None);
        assert_eq!(transform(-1.0), None);
        assert_eq!(transform(f64::NAN), None);
    }

    #[test]
    fn transform_derivative_matches_finite_difference() {
        for &eta in &[-0.9, -0.2, 0.0, 0.4, 0.95] {
            let h = 1e-6;
            let fd = (transform(eta + h).unwrap() - transform(eta - h).unwrap()) / (2.0 * h);
            let d = transform_derivative(eta).unwrap();
            assert!((fd - d).abs() < 1e-6 * d, "{eta}: {fd} vs {d}");
        }
        assert_eq!(transform_derivative(1.5), None);
    }

    #[test]
    fn funnel_identities() {
        let f = Funnel {
            start: 2.0,
            end: 0.05,
            rate: 3.0,
        };
        assert_eq!(f.value(0.0), 2.0);
        assert!((f.value(100.0) - 0.05).abs() < 1e-15);
        // SPEC golden value: lambda_i1(-0.008) = 2.047366120.
        assert!((f.value(-0.008) - 2.047366120).abs() < 1e-9);
        let g = Funnel {
            start: 4.0,
            end: 2.0,
            rate: 2.0,
        };
        assert!((g.value(-0.008) - 4.032257371).abs() < 1e-9);
        // lambda' by central difference.
        for &t in &[-0.01, 0.0, 0.5, 3.0] {
            let h = 1e-6;
            let fd = (f.value(t + h) - f.value(t - h)) / (2.0 * h);
            assert!((fd - f.derivative(t)).abs() < 1e-7);
        }
        assert!(f.is_valid());
        assert!(!Funnel { start: 0.01, ..f }.is_valid());
        assert!(!Funnel { end: 0.0, ..f }.is_valid());
        assert!(!Funnel { rate: -1.0, ..f }.is_valid());
    }
}
