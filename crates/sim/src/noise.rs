//! Seeded Gaussian noise, one independent stream per source.
//!
//! A source draws `w_i ~ N(0, std_i^2)` for each joint `i` in order, from its own ChaCha8
//! stream: the generator is seeded with `noise.seed` and each source has its own stream number
//! ([`Stream`]), so adding or removing one source never changes the values of another, and the
//! same seed gives the same values on every run.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

/// The noise sources and their ChaCha stream numbers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// On the positions the controller receives.
    Position = 1,
    /// On the velocities the controller receives.
    Velocity = 2,
    /// Additive on the torque applied at the robot.
    Torque = 3,
}

/// One Gaussian noise source for `n` joints. Allocation-free after construction.
#[derive(Debug, Clone)]
pub struct Noise {
    rng: ChaCha8Rng,
    std: Vec<f64>,
    active: bool,
}

impl Noise {
    /// A source with per-joint standard deviations `std` (all zero: inactive, draws nothing).
    pub fn new(seed: u64, stream: Stream, std: &[f64]) -> Noise {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream as u64);
        Noise {
            rng,
            std: std.to_vec(),
            active: std.iter().any(|&s| s != 0.0),
        }
    }

    /// Whether any standard deviation is non-zero.
    pub fn is_active(&self) -> bool {
        self.active
    }

    /// Adds one draw per joint to `x`.
    #[inline]
    pub fn add_to(&mut self, x: &mut [f64]) {
        if !self.active {
            return;
        }
        for (x, s) in x.iter_mut().zip(&self.std) {
            let w: f64 = StandardNormal.sample(&mut self.rng);
            *x += s * w;
        }
    }
}

impl crate::NoiseConfig {
    /// The scenario's three streams, `[position, velocity, torque]`, each seeded from `seed`
    /// on its own [`Stream`] (the simulator and `ppc robot` draw the same numbers).
    pub fn streams(&self) -> [Noise; 3] {
        [
            Noise::new(self.seed, Stream::Position, &self.position_std),
            Noise::new(self.seed, Stream::Velocity, &self.velocity_std),
            Noise::new(self.seed, Stream::Torque, &self.torque_std),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn draws(seed: u64, stream: Stream, k: usize) -> Vec<f64> {
        let mut n = Noise::new(seed, stream, &[1.0]);
        (0..k)
            .map(|_| {
                let mut x = [0.0];
                n.add_to(&mut x);
                x[0]
            })
            .collect()
    }

    #[test]
    fn reproducible_by_seed() {
        assert_eq!(
            draws(42, Stream::Position, 100),
            draws(42, Stream::Position, 100)
        );
        assert_ne!(
            draws(42, Stream::Position, 100),
            draws(43, Stream::Position, 100)
        );
    }

    #[test]
    fn streams_are_independent() {
        // Different streams of one seed: different values, sample correlation near zero
        // (|r| < 4 / sqrt(N) for N = 20000 independent draws), and each has unit variance.
        let a = draws(7, Stream::Position, 20_000);
        let b = draws(7, Stream::Torque, 20_000);
        let n = a.len() as f64;
        let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
        let cov = a
            .iter()
            .zip(&b)
            .map(|(x, y)| (x - ma) * (y - mb))
            .sum::<f64>()
            / n;
        let va = a.iter().map(|x| (x - ma).powi(2)).sum::<f64>() / n;
        let vb = b.iter().map(|y| (y - mb).powi(2)).sum::<f64>() / n;
        let r = cov / (va * vb).sqrt();
        assert!(r.abs() < 4.0 / n.sqrt(), "correlation {r}");
        assert!(
            (va - 1.0).abs() < 0.05 && (vb - 1.0).abs() < 0.05,
            "variances {va} {vb}"
        );
        assert!(ma.abs() < 4.0 / n.sqrt());
    }

    #[test]
    fn scaled_by_std_and_inactive_when_zero() {
        let mut n = Noise::new(1, Stream::Velocity, &[0.0, 0.0]);
        let mut x = [1.0, 2.0];
        n.add_to(&mut x);
        assert_eq!(x, [1.0, 2.0]);
        let mut a = Noise::new(1, Stream::Velocity, &[2.0]);
        let mut b = Noise::new(1, Stream::Velocity, &[1.0]);
        let (mut xa, mut xb) = ([0.0], [0.0]);
        a.add_to(&mut xa);
        b.add_to(&mut xb);
        assert_eq!(xa[0], 2.0 * xb[0]);
    }
}
