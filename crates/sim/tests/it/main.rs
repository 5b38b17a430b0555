//! The integration tests of `ppc-sim` in one binary (each test binary links the whole
//! dependency graph: one link instead of one per file); no_alloc.rs, no_alloc_robots.rs keep
//! their own binaries (a counting global allocator, or timing-sensitive loops that must
//! not share the process with other tests).

mod baseline;
mod clamp;
mod closed_loop;
#[path = "../common/mod.rs"]
mod common;
mod delay_errors;
mod packets;
mod robots;
mod simulator;
mod state_tolerance;
mod streaming;
mod torque_limit;
mod user_law;
