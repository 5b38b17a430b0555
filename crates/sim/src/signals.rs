//! Time signals of a scenario: delays `tau(t)` and per-joint sinusoids (reference,
//! disturbance). The sinusoids are the controller's reference type, [`Sinusoids`] of
//! `ppc-control`, re-exported here.

use std::f64::consts::TAU;

pub use ppc_control::Sinusoids;

use crate::packets::PacketDelay;

/// One direction's delay as the simulator applies it: a continuous model of the signal's
/// delay, or packets (`kind = "trace"` or `"random"`; see [`crate::packets`]).
#[derive(Debug, Clone)]
pub enum DelayModel {
    /// `tau(t)` of a continuous signal (`none`, `constant`, `sine`).
    Continuous(Delay),
    /// One packet per control period, each with its own delay or lost.
    Packets(Box<PacketDelay>),
}

impl DelayModel {
    /// The continuous model, if it is one.
    pub fn continuous(&self) -> Option<Delay> {
        match self {
            DelayModel::Continuous(d) => Some(*d),
            DelayModel::Packets(_) => None,
        }
    }

    /// The packet model, if it is one.
    pub fn packets(&self) -> Option<&PacketDelay> {
        match self {
            DelayModel::Continuous(_) => None,
            DelayModel::Packets(p) => Some(p),
        }
    }

    /// Whether the delay is packetised.
    pub fn is_packetised(&self) -> bool {
        matches!(self, DelayModel::Packets(_))
    }

    /// The largest delay over `[0, t_end]` \[s\]: exact for the continuous models; for
    /// packets the largest age of the newest packet the dry run found.
    pub fn max_over_run(&self, t_end: f64) -> f64 {
        match self {
            DelayModel::Continuous(d) => d.max_over(0.0, t_end),
            DelayModel::Packets(p) => p.dry_run().max_age,
        }
    }
}

/// A delay model `tau(t) >= 0` \[s\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Delay {
    /// `tau = 0`.
    None,
    /// `tau = value`.
    Constant(f64),
    /// `tau(t) = offset + amplitude sin(2 pi frequency_hz t + phase)`.
    Sine {
        /// Constant part \[s\].
        offset: f64,
        /// Amplitude \[s\].
        amplitude: f64,
        /// Frequency \[Hz\].
        frequency_hz: f64,
        /// Phase \[rad\].
        phase: f64,
    },
}

impl Delay {
    /// `tau(t)`.
    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        match *self {
            Delay::None => 0.0,
            Delay::Constant(v) => v,
            Delay::Sine {
                offset,
                amplitude,
                frequency_hz,
                phase,
            } => offset + amplitude * (TAU * frequency_hz * t + phase).sin(),
        }
    }

    /// `sup |tau'(t)| = 2 pi f |amplitude|` (0 for the constant models). Causality needs < 1.
    pub fn max_rate(&self) -> f64 {
        match *self {
            Delay::Sine {
                amplitude,
                frequency_hz,
                ..
            } => TAU * frequency_hz * amplitude.abs(),
            _ => 0.0,
        }
    }

    /// `inf tau(t)` over all `t`.
    pub fn min_value(&self) -> f64 {
        match *self {
            Delay::None => 0.0,
            Delay::Constant(v) => v,
            Delay::Sine {
                offset,
                amplitude,
                frequency_hz,
                ..
            } => {
                if frequency_hz == 0.0 {
                    self.at(0.0)
                } else {
                    offset - amplitude.abs()
                }
            }
        }
    }

    /// `max tau(t)` over `t` in `[t0, t1]`, exactly: the larger endpoint value or, where the
    /// interval contains a crest of the sine, `offset + |amplitude|`.
    pub fn max_over(&self, t0: f64, t1: f64) -> f64 {
        match *self {
            Delay::None => 0.0,
            Delay::Constant(v) => v,
            Delay::Sine {
                offset,
                amplitude,
                frequency_hz,
                phase,
            } => {
                let ends = self.at(t0).max(self.at(t1));
                if frequency_hz == 0.0 || amplitude == 0.0 {
                    return ends;
                }
                // Crests where 2 pi f t + phase = pi/2 + 2 pi k (amplitude > 0) or
                // -pi/2 + 2 pi k (amplitude < 0).
                let crest = if amplitude > 0.0 { 0.25 } else { -0.25 };
                let cycles0 = (frequency_hz * t0 + phase / TAU - crest).ceil();
                let t_crest = (cycles0 + crest - phase / TAU) / frequency_hz;
                if t_crest <= t1 {
                    offset + amplitude.abs()
                } else {
                    ends
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn max_over_matches_dense_sampling() {
        let cases = [
            Delay::Sine {
                offset: 0.006,
                amplitude: 0.006,
                frequency_hz: 1.0,
                phase: 0.0,
            },
            Delay::Sine {
                offset: 0.01,
                amplitude: -0.004,
                frequency_hz: 0.3,
                phase: 1.0,
            },
            Delay::Sine {
                offset: 0.01,
                amplitude: 0.004,
                frequency_hz: 0.05,
                phase: 2.5,
            },
        ];
        for d in cases {
            for &(t0, t1) in &[(0.0, 10.0), (0.0, 0.2), (0.3, 0.6), (0.0, 1.1)] {
                let dense = (0..=100_000)
                    .map(|k| d.at(t0 + (t1 - t0) * k as f64 / 100_000.0))
                    .fold(f64::MIN, f64::max);
                let exact = d.max_over(t0, t1);
                assert!(
                    exact >= dense - 1e-15 && exact - dense < 1e-9,
                    "{d:?} [{t0}, {t1}]: {exact} vs {dense}"
                );
            }
        }
    }
}
