//! The reproduction's tests, one binary: every test reads the same quick reproduction
//! ([`shared::quick`]: the whole manifest with every run shortened to 2 s, its margins and
//! refinements), simulated once, and the report written from it once.

mod margins;
mod reproduce;
mod robustness;
mod shared;
mod verdicts;
