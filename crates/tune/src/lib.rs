//! Delay margins, robust gain tuning and step-size refinement of ppc scenarios.
//!
//! - [`margin`]: `ppc margin`: the largest value of a key (or of several keys set to the same
//!   value) for which the run holds its funnel ([`outcome`]), by a deterministic parallel
//!   search ([`search`](mod@search): coarse scan + bisection, batches fixed in advance, a check of the
//!   monotonicity it assumes), written as `margin.json` and a plot.
//! - [`tune`]: `ppc tune`: the gains that minimise a tracking-and-effort cost subject to the
//!   funnel held over a set of delay cases (worst case), by Nelder-Mead (argmin) in the
//!   logarithms of the gains, compared with the starting gains on held-out cases.
//! - [`refine`]: `ppc run --refine K`: the run again at `dt/2 ... dt/2^K`, and whether its
//!   outcome (inside, or left the funnel and when) is stable under the refinement.
//!
//! Everything is deterministic: the same input (and seed) gives bit-identical outputs
//! whatever the number of threads, because every batch of runs is fixed before it is run and
//! runs share nothing.

pub mod error;
pub mod keys;
pub mod margin;
pub mod outcome;
pub mod plots;
pub mod refine;
pub mod search;
pub mod tune;

pub use error::{TuneError, outdir_error};
pub use margin::{MarginReport, MarginRequest, MarginSearch};
pub use outcome::{Exit, Outcome, OutcomeKind, classify};
pub use refine::{RefineReport, refine_sources};
pub use search::{Limit, SearchOptions, SearchResult, Tolerance, Verdict, search};
