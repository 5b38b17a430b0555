//! Sweep benchmarks (to come).
fn main() {}
