//! The error type of this crate.

use std::path::PathBuf;

/// Everything that can go wrong while reading a table or rendering a figure.
///
/// Every variant that concerns a file names its path; rendering never panics
/// on bad data, it either skips the offending points (non-finite values) or
/// returns one of these.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// An I/O operation on `path` failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// plotters failed while drawing into `path`.
    #[error("{path}: drawing failed: {message}")]
    Draw {
        /// The output file being drawn.
        path: PathBuf,
        /// The backend's description of the failure.
        message: String,
    },
    /// The embedded font could not be registered with plotters.
    #[error("could not register the embedded DejaVu Sans font with plotters")]
    Font,
    /// The CSV file at `path` is malformed (bad quoting, ragged rows, invalid UTF-8, ...).
    #[error("{path}: {message}")]
    Csv {
        /// The CSV file.
        path: PathBuf,
        /// What is wrong, with the line where the csv reader knows it.
        message: String,
    },
    /// A cell of a CSV file is not a number.
    #[error("{path}:{line}: column {column} ('{name}'): '{value}' is not a number")]
    NotNumeric {
        /// The CSV file.
        path: PathBuf,
        /// 1-based line number in the file.
        line: u64,
        /// 1-based column number.
        column: usize,
        /// The column's header.
        name: String,
        /// The offending cell text.
        value: String,
    },
    /// A column that a figure needs is absent from the table.
    #[error("{}missing column '{column}'", file_prefix(.file))]
    MissingColumn {
        /// The name of the missing column.
        column: String,
        /// The file the table was read from, if any.
        file: Option<PathBuf>,
    },
    /// Input data are inconsistent (e.g. a series whose `x` and `y` differ in length).
    #[error("invalid input: {0}")]
    Invalid(String),
}

fn file_prefix(file: &Option<PathBuf>) -> String {
    match file {
        Some(p) => format!("{}: ", p.display()),
        None => String::new(),
    }
}
