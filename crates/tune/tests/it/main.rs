//! The integration tests of `ppc-tune` in one binary (each test binary links the whole
//! dependency graph: one link instead of one per file).

mod margin;
mod refine;
mod search;
mod tune;
