//! The integration tests of `ppc-dynamics` in one binary (each test binary links the whole
//! dependency graph: one link instead of one per file); no_alloc.rs keep
//! their own binaries (a counting global allocator, or timing-sensitive loops that must
//! not share the process with other tests).

#[path = "../common/mod.rs"]
mod common;
mod oracles;
mod pinocchio;
mod real_urdfs;
mod urdf_bounds;
mod urdf_loading;
mod urdf_options;
