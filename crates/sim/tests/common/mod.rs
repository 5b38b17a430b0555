//! Helpers shared by the sim integration tests.
#![allow(dead_code)]

use ppc_sim::{Config, Source};
use std::path::PathBuf;

/// `scenarios/paper/<name>.toml`.
pub fn paper(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../scenarios/paper")
        .join(format!("{name}.toml"))
}

/// Loads a paper scenario with overrides.
pub fn load(name: &str, sets: &[&str]) -> Config {
    let src = Source::from_file(&paper(name)).unwrap();
    let src = src.with_overrides(&sets.iter().map(|s| s.to_string()).collect::<Vec<_>>());
    Config::load(&src).unwrap_or_else(|e| panic!("{e}"))
}
