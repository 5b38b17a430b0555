//! Errors of a sweep: each names the sweep file, the axis or key, the value, why, and a fix.

use std::fmt;

/// One combination whose scenario does not validate.
#[derive(Debug, Clone, PartialEq)]
pub struct InvalidRun {
    /// The run's index in expansion order (0-based, as in `results.csv`).
    pub index: usize,
    /// `(axis key, value as TOML text)` for every axis.
    pub values: Vec<(String, String)>,
    /// The seed the run would set (`seeds > 1`), if any.
    pub seed: Option<u64>,
    /// The scenario's problems, one per line.
    pub message: String,
}

impl fmt::Display for InvalidRun {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "run {}", self.index)?;
        let mut parts: Vec<String> = self
            .values
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect();
        if let Some(s) = self.seed {
            parts.push(format!("noise.seed = {s}"));
        }
        if !parts.is_empty() {
            write!(f, " ({})", parts.join(", "))?;
        }
        write!(f, ": {}", self.message)
    }
}

/// Most invalid runs listed in a [`SweepError::Runs`] message.
pub const LISTED_INVALID_RUNS: usize = 10;

/// Why a sweep cannot start (all but [`SweepError::Io`] are invalid input: exit code 2).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SweepError {
    /// The sweep file could not be read.
    #[error("cannot read sweep file `{file}`: {message}")]
    Read {
        /// The file.
        file: String,
        /// The operating system's reason.
        message: String,
    },
    /// The sweep file is not valid TOML, or not a sweep file (unknown key, wrong type).
    #[error("{file}:{line}:{column}: {message}")]
    Syntax {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong, with a suggestion for a misspelt key.
        message: String,
    },
    /// A key of the sweep file has an unusable value.
    #[error("sweep `{file}`: {key}: {message}")]
    Invalid {
        /// The file.
        file: String,
        /// The key, e.g. `seeds`, `axis[2].range.step` (1-based axis).
        key: String,
        /// What is wrong and how to fix it.
        message: String,
    },
    /// The base scenario cannot be read or parsed (with the sweep's `set`).
    #[error("sweep `{file}`: base scenario `{base}`: {message}")]
    Base {
        /// The sweep file.
        file: String,
        /// The base scenario's path.
        base: String,
        /// The scenario error.
        message: String,
    },
    /// An axis is unusable: unknown key, empty, bad range, a value of the wrong type.
    #[error("sweep `{file}`: axis {axis} (key = \"{key}\"){}: {message}", value.as_ref().map(|v| format!(", value {v}")).unwrap_or_default())]
    Axis {
        /// The sweep file.
        file: String,
        /// 1-based axis number, in file order.
        axis: usize,
        /// The axis key.
        key: String,
        /// The offending value as TOML text, if one value is at fault.
        value: Option<String>,
        /// What is wrong and how to fix it.
        message: String,
    },
    /// More runs than [`crate::MAX_RUNS`] without `force`, or than [`crate::MAX_RUNS_FORCED`]
    /// with it.
    #[error(
        "sweep `{file}`: {runs} runs, more than the limit of {limit}{}\n    fix: use fewer values or seeds{}",
        if *forced { " (the most a sweep may have, --force or not: every run is validated and held in memory before any runs)" } else { "" },
        if *forced { "; split the sweep into several files" } else { ", or pass --force to run them all" }
    )]
    TooManyRuns {
        /// The sweep file.
        file: String,
        /// The number of runs the sweep expands to, exactly (`u128`), or `None` when even
        /// that overflows.
        runs: RunCount,
        /// The limit.
        limit: usize,
        /// Whether the limit is the one that `--force` cannot lift.
        forced: bool,
    },
    /// Some combinations do not validate; nothing was run.
    #[error("sweep `{file}`: {} of {total} runs are invalid; nothing was run:\n{}", invalid.len(), list(invalid))]
    Runs {
        /// The sweep file.
        file: String,
        /// Runs in the sweep.
        total: usize,
        /// Every invalid run, in index order.
        invalid: Vec<InvalidRun>,
    },
    /// The output directory cannot be used (the message names it and says what to do).
    #[error("{message}")]
    OutDir {
        /// Why, and what to do.
        message: String,
    },
    /// A `--shard I/N` that cannot be used.
    #[error("--shard {value}: {message}")]
    ShardSpec {
        /// The value given.
        value: String,
        /// What is wrong and how to fix it.
        message: String,
    },
    /// A directory given to `ppc sweep merge` cannot be merged: not a shard, incomplete,
    /// another sweep's, another split's, a duplicate, rows that are not its runs.
    #[error("{dir}: {message}")]
    Shard {
        /// The directory.
        dir: String,
        /// What is wrong and how to fix it.
        message: String,
    },
    /// The shards given do not make a whole sweep (a missing shard), or no shard was given.
    #[error("{message}")]
    Merge {
        /// What is wrong and how to fix it.
        message: String,
    },
    /// Writing an output failed (an internal error: exit code 1).
    #[error("writing {path}: {message}")]
    Io {
        /// The file or directory.
        path: String,
        /// The operating system's reason.
        message: String,
    },
}

impl SweepError {
    /// Whether this is bad input (exit code 2) rather than an internal failure (1).
    pub fn is_input(&self) -> bool {
        !matches!(self, SweepError::Io { .. })
    }
}

/// A run count for messages: exact, or "more than 10^38" when even a `u128` overflows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunCount(pub Option<u128>);

impl std::fmt::Display for RunCount {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            Some(n) => write!(f, "{n}"),
            None => write!(f, "more than 10^38"),
        }
    }
}

fn list(invalid: &[InvalidRun]) -> String {
    let mut lines: Vec<String> = invalid
        .iter()
        .take(LISTED_INVALID_RUNS)
        .map(|r| {
            format!("  - {r}")
                .lines()
                .collect::<Vec<_>>()
                .join("\n    ")
        })
        .collect();
    if invalid.len() > LISTED_INVALID_RUNS {
        lines.push(format!(
            "  ... and {} more invalid runs",
            invalid.len() - LISTED_INVALID_RUNS
        ));
    }
    lines.join("\n")
}
