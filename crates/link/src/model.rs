//! The per-packet decision: seeded draws turned into loss, delay, duplication and corruption.

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};

use crate::Direction;
use crate::params::{JitterDistribution, LinkParams, Loss, ParamError};
use crate::trace::{Trace, TraceError};

/// Number of 64-bit draws every packet consumes from its direction's stream, whatever the
/// parameters and whatever is decided (unused draws are discarded): packet `k` uses the
/// ChaCha8 words `[20 k, 20 k + 20)` of the stream.
pub const DRAWS_PER_PACKET: usize = 10;

/// The role of each of a packet's draws, by index (each a `u64`, turned into a uniform
/// `U = (x >> 11) 2^-53` on `[0, 1)`).
pub mod draw {
    /// Gilbert-Elliott transition: good to bad if `U < ge_p`, bad to good if `U < ge_r`.
    pub const GE_STEP: usize = 0;
    /// Loss: lost if `U < loss` (Bernoulli) or `U < loss_good` / `loss_bad` (in the state
    /// after the step).
    pub const LOSS: usize = 1;
    /// The original's jitter, first uniform (`U`: uniform, Box-Muller radius, Pareto).
    pub const JITTER_U: usize = 2;
    /// The original's jitter, second uniform (`V`: Box-Muller angle).
    pub const JITTER_V: usize = 3;
    /// Duplication: a copy if `U < duplicate`.
    pub const DUPLICATE: usize = 4;
    /// The copy's jitter, first uniform.
    pub const COPY_JITTER_U: usize = 5;
    /// The copy's jitter, second uniform.
    pub const COPY_JITTER_V: usize = 6;
    /// Reordering: the original skips the propagation delay if `U < reorder`.
    pub const REORDER: usize = 7;
    /// Corruption: one bit flipped if `U < corrupt`.
    pub const CORRUPT: usize = 8;
    /// The flipped bit: `floor(U 8 len)`.
    pub const CORRUPT_BIT: usize = 9;
}

/// The fate of one packet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// The packet is dropped (then `duplicate` and `corrupt_bit` are `None`).
    pub lost: bool,
    /// Time from sending to delivery \[s\], `>= 0`: serialisation wait plus propagation. For
    /// a lost packet, the propagation delay it would have had (informational).
    pub delay: f64,
    /// A second, intact copy is delivered after this delay \[s\] (its own propagation draw;
    /// serialised right after the original).
    pub duplicate: Option<f64>,
    /// Flip this bit of the original: byte `bit / 8`, bit `bit % 8` (LSB = 0). The copy is not
    /// corrupted.
    pub corrupt_bit: Option<usize>,
}

/// Why an impairment could not be built.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// A parameter is invalid.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The trace file could not be read.
    #[error(transparent)]
    Trace(#[from] TraceError),
    /// `with_trace` was given a trace without `trace` in the parameters, or the reverse.
    #[error("{0}")]
    TraceMismatch(&'static str),
}

#[derive(Debug, Clone)]
enum DelaySource {
    Drawn {
        delay: f64,
        jitter: f64,
        distribution: JitterDistribution,
        /// `-1 / pareto_shape`.
        neg_inv_shape: f64,
    },
    Trace(Box<Trace>),
}

/// One direction's impairment: a seeded ChaCha8 stream and the link's state (Gilbert-Elliott
/// state, when the link is busy until). [`decide`](Self::decide) allocates nothing.
///
/// Per packet, in order (see [`draw`] for the draws):
/// 1. draw [`DRAWS_PER_PACKET`] words;
/// 2. step the Gilbert-Elliott chain (it starts in the good state), then decide the loss in
///    the new state; or a Bernoulli loss; or the trace's `lost` at `send_time`;
/// 3. a lost packet stops here (it does not occupy the link);
/// 4. propagation `prop = max(0, delay + jitter X)` (or the trace's delay at `send_time`), and
///    0 if chosen for reordering;
/// 5. serialisation: `end = max(send_time, busy_until) + 8 len / rate_bps`, `delay = end -
///    send_time + prop`;
/// 6. duplicate: the copy's own `prop'` (the reorder choice does not apply to it), serialised
///    after the original: `end' = end + 8 len / rate_bps`, `delay' = end' - send_time + prop'`;
/// 7. corruption of the original: bit `floor(U 8 len)` (none for an empty datagram).
///
/// So packet `k`'s decision depends only on the seed, the direction, `k`, the chain's state
/// and (with `rate_bps` or a trace) the send times and lengths.
#[derive(Debug, Clone)]
pub struct Impairment {
    rng: ChaCha8Rng,
    source: DelaySource,
    loss: Loss,
    duplicate: f64,
    reorder: f64,
    corrupt: f64,
    /// Seconds per bit (0: infinite rate).
    seconds_per_bit: f64,
    bad: bool,
    busy_until: f64,
    last_send: f64,
    packets: u64,
}

/// `U = (x >> 11) 2^-53`, uniform on `[0, 1)`.
#[inline]
pub fn unit(x: u64) -> f64 {
    (x >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// The jitter variate `X` of a distribution from two uniforms on `[0, 1)` (see
/// [`JitterDistribution`]): `2u - 1`; `sqrt(-2 ln(1 - u)) cos(2 pi v)`; `(1 - u)^(-1/alpha) - 1`
/// with `neg_inv_shape = -1/alpha`.
#[inline]
pub fn jitter_variate(distribution: JitterDistribution, u: f64, v: f64, neg_inv_shape: f64) -> f64 {
    match distribution {
        JitterDistribution::Uniform => 2.0 * u - 1.0,
        JitterDistribution::Normal => {
            (-2.0 * (1.0 - u).ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        }
        JitterDistribution::Pareto => (1.0 - u).powf(neg_inv_shape) - 1.0,
    }
}

impl Impairment {
    /// Validates `params`, reads its trace file if it has one (a relative path is taken from
    /// the working directory; use [`with_trace`](Self::with_trace) to resolve it elsewhere),
    /// and seeds the direction's stream: `ChaCha8Rng::seed_from_u64(seed)` on stream
    /// [`Direction::stream`].
    pub fn new(
        params: &LinkParams,
        seed: u64,
        direction: Direction,
    ) -> Result<Impairment, LinkError> {
        params.validate()?;
        let trace = match &params.trace {
            Some(path) => Some(Trace::from_file(path, direction)?),
            None => None,
        };
        Impairment::with_trace(params, trace, seed, direction)
    }

    /// As [`new`](Self::new) with a trace the caller has read already (`Some` exactly when
    /// `params.trace` is set).
    pub fn with_trace(
        params: &LinkParams,
        trace: Option<Trace>,
        seed: u64,
        direction: Direction,
    ) -> Result<Impairment, LinkError> {
        params.validate()?;
        let source = match (trace, params.trace.is_some()) {
            (Some(t), true) => DelaySource::Trace(Box::new(t)),
            (None, false) => DelaySource::Drawn {
                delay: params.delay,
                jitter: params.jitter,
                distribution: params.distribution.unwrap_or_default(),
                neg_inv_shape: -1.0 / params.shape(),
            },
            (Some(_), false) => {
                return Err(LinkError::TraceMismatch(
                    "a trace was given but the parameters have no `trace`",
                ));
            }
            (None, true) => {
                return Err(LinkError::TraceMismatch(
                    "the parameters name a trace but none was given",
                ));
            }
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(direction.stream());
        Ok(Impairment {
            rng,
            source,
            loss: params.loss_process(),
            duplicate: params.duplicate,
            reorder: params.reorder,
            corrupt: params.corrupt,
            seconds_per_bit: params.rate_bps.map_or(0.0, |r| 1.0 / r),
            bad: false,
            busy_until: f64::NEG_INFINITY,
            last_send: 0.0,
            packets: 0,
        })
    }

    /// Decides the fate of the next packet, sent at `send_time` \[s\] with `len` bytes (see the
    /// type's docs for the algorithm). A non-finite `send_time` is taken as the previous
    /// packet's (0 for the first).
    pub fn decide(&mut self, send_time: f64, len: usize) -> Decision {
        let mut d = [0u64; DRAWS_PER_PACKET];
        for x in &mut d {
            *x = self.rng.next_u64();
        }
        let u = |i: usize| unit(d[i]);
        self.packets += 1;
        let t = if send_time.is_finite() {
            send_time
        } else {
            self.last_send
        };
        self.last_send = t;

        let trace = match &self.source {
            DelaySource::Trace(tr) => Some(tr.sample(t)),
            DelaySource::Drawn { .. } => None,
        };
        let lost = match (self.loss, trace) {
            (_, Some(s)) => s.lost,
            (Loss::Bernoulli(p), None) => u(draw::LOSS) < p,
            (Loss::GilbertElliott { p, r, good, bad }, None) => {
                self.bad = if self.bad {
                    u(draw::GE_STEP) >= r
                } else {
                    u(draw::GE_STEP) < p
                };
                u(draw::LOSS) < if self.bad { bad } else { good }
            }
        };
        let propagation = |ju: usize, jv: usize| match &self.source {
            DelaySource::Drawn {
                delay,
                jitter,
                distribution,
                neg_inv_shape,
            } => {
                let x = jitter_variate(*distribution, u(ju), u(jv), *neg_inv_shape);
                (delay + jitter * x).max(0.0)
            }
            DelaySource::Trace(_) => trace.map_or(0.0, |s| s.delay),
        };
        let prop = propagation(draw::JITTER_U, draw::JITTER_V);
        if lost {
            return Decision {
                lost: true,
                delay: prop,
                duplicate: None,
                corrupt_bit: None,
            };
        }
        let prop = if u(draw::REORDER) < self.reorder {
            0.0
        } else {
            prop
        };
        let serialise = self.seconds_per_bit * 8.0 * len as f64;
        let end = if self.seconds_per_bit > 0.0 {
            let end = self.busy_until.max(t) + serialise;
            self.busy_until = end;
            end
        } else {
            t
        };
        let delay = (end - t) + prop;
        let duplicate = if u(draw::DUPLICATE) < self.duplicate {
            let copy_prop = propagation(draw::COPY_JITTER_U, draw::COPY_JITTER_V);
            let end_copy = if self.seconds_per_bit > 0.0 {
                self.busy_until += serialise;
                self.busy_until
            } else {
                t
            };
            Some((end_copy - t) + copy_prop)
        } else {
            None
        };
        let bits = len.saturating_mul(8);
        let corrupt_bit = if bits > 0 && u(draw::CORRUPT) < self.corrupt {
            Some(((u(draw::CORRUPT_BIT) * bits as f64) as usize).min(bits - 1))
        } else {
            None
        };
        Decision {
            lost: false,
            delay,
            duplicate,
            corrupt_bit,
        }
    }

    /// Number of packets decided so far.
    pub fn packets(&self) -> u64 {
        self.packets
    }

    /// Whether the Gilbert-Elliott chain is in the bad state (always false for other models).
    pub fn in_bad_state(&self) -> bool {
        self.bad
    }
}

/// Flips bit `bit` of `bytes` (byte `bit / 8`, bit `bit % 8`, LSB = 0); out of range: nothing.
pub fn flip_bit(bytes: &mut [u8], bit: usize) {
    if let Some(b) = bytes.get_mut(bit / 8) {
        *b ^= 1 << (bit % 8);
    }
}
