//! Errors of margin searches, tuning and refinement: invalid input (exit code 2), internal
//! failures (1), interruption (130).

/// Why a search, a tuning or a refinement could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TuneError {
    /// Invalid input: a key, a value, a case file, an option, the output directory. Nothing
    /// was run or written.
    #[error("{0}")]
    Input(String),
    /// Something failed that should not (I/O, a bug).
    #[error("{0}")]
    Internal(String),
    /// Cancelled (Ctrl-C) before the search finished; nothing was written.
    #[error("interrupted before the search finished; nothing was written")]
    Interrupted,
}

impl TuneError {
    /// The exit code of the command line: 2 input, 1 internal, 130 interrupted.
    pub fn exit_code(&self) -> u8 {
        match self {
            TuneError::Input(_) => 2,
            TuneError::Internal(_) => 1,
            TuneError::Interrupted => 130,
        }
    }
}

impl From<ppc_sim::ScenarioError> for TuneError {
    fn from(e: ppc_sim::ScenarioError) -> TuneError {
        TuneError::Input(e.to_string())
    }
}

/// An output-directory error: the file system's own errors are internal, every other (a
/// foreign directory, no space) is the user's input.
pub fn outdir_error(e: ppc_outdir::OutDirError) -> TuneError {
    match e {
        ppc_outdir::OutDirError::Io { .. } => TuneError::Internal(e.to_string()),
        other => TuneError::Input(other.to_string()),
    }
}
