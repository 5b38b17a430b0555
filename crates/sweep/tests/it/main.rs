//! The integration tests of `ppc-sweep` in one binary (each test binary links the whole
//! dependency graph: one link instead of one per file).

mod shards;
mod sweep;
