//! Seeded, netem-like per-packet impairment models for the robot/controller link.
//!
//! One [`LinkParams`] per direction (`state`: robot to controller, `input`: controller to
//! robot) describes the link: a base `delay`, a `jitter` drawn from a uniform, normal or
//! Pareto (`distribution`) law, Bernoulli or Gilbert-Elliott (bursty) loss, duplication,
//! reordering, single-bit corruption, a finite link rate, or delays and losses replayed from a
//! recorded [`Trace`]. The same parameter names are the scenario keys and the flags of
//! `ppc link` ([`FIELD_NAMES`]), so one set of numbers drives the emulated link (the proxy) and
//! the simulated one.
//!
//! [`Impairment::decide`] gives each packet's fate from the direction's own ChaCha8 stream,
//! consuming a fixed [`DRAWS_PER_PACKET`] draws per packet: the same seed gives the same
//! decision for packet `k` in the proxy and in the simulator. Nothing here does I/O except the
//! trace reader and writer.
//!
//! ```
//! use ppc_link::{Direction, Impairment, LinkParams};
//!
//! let params: LinkParams = toml::from_str(
//!     "delay = 0.008\njitter = 0.002\ndistribution = \"pareto\"\nloss = 0.1",
//! )
//! .unwrap();
//! let mut link = Impairment::new(&params, 7, Direction::State).unwrap();
//! let d = link.decide(0.0, 100);
//! assert!(d.lost || d.delay >= 0.008);
//! // The same seed and direction: the same decisions.
//! let mut again = Impairment::new(&params, 7, Direction::State).unwrap();
//! assert_eq!(again.decide(0.0, 100), d);
//! ```

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

pub mod model;
pub mod params;
pub mod trace;

pub use model::{DRAWS_PER_PACKET, Decision, Impairment, LinkError, flip_bit};
pub use params::{
    FIELD_NAMES, JitterDistribution, LinkParams, LossModel, MAX_DELAY_S, MIN_RATE_BPS, ParamError,
    UnknownName, number, shown,
};
pub use trace::{
    DelayRow, DelaysWriter, MAX_TRACE_BYTES, Trace, TraceError, TraceSample, sort_rows,
};

/// A direction of the link.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Direction {
    /// Robot to controller (measurements; the delay `tau_s`).
    State = 0,
    /// Controller to robot (commands; the delay `tau_u`).
    Input = 1,
}

impl Direction {
    /// Both directions.
    pub const ALL: [Direction; 2] = [Direction::State, Direction::Input];

    /// The name used in traces, scenarios and flags.
    pub fn as_str(self) -> &'static str {
        match self {
            Direction::State => "state",
            Direction::Input => "input",
        }
    }

    /// The ChaCha8 stream number of this direction's impairment draws: 16 (`state`) and 17
    /// (`input`), apart from the simulator's noise streams (1 to 3) so that one seed can drive
    /// both without shared draws.
    pub fn stream(self) -> u64 {
        match self {
            Direction::State => 16,
            Direction::Input => 17,
        }
    }
}

impl fmt::Display for Direction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Direction {
    type Err = UnknownName;
    fn from_str(s: &str) -> Result<Direction, UnknownName> {
        Direction::ALL
            .into_iter()
            .find(|d| d.as_str() == s)
            .ok_or_else(|| UnknownName {
                what: "direction",
                value: s.to_string(),
                allowed: "state, input",
            })
    }
}
