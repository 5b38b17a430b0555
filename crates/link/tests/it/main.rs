//! The integration tests of `ppc-link` in one binary (each test binary links the whole
//! dependency graph: one link instead of one per file).

mod decisions;
mod statistics;
mod trace_files;
