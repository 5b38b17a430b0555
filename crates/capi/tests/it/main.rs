//! The integration tests of `ppc-capi` in one binary (each test binary links the whole
//! dependency graph: one link instead of one per file); no_alloc.rs keep
//! their own binaries (a counting global allocator, or timing-sensitive loops that must
//! not share the process with other tests).

mod c_programs;
mod ffi;
mod header;
