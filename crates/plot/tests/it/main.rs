//! The integration tests of `ppc-plot` in one binary (each test binary links the whole
//! dependency graph: one link instead of one per file).

#[path = "../common/mod.rs"]
mod common;
mod render;
mod run;
mod table;
