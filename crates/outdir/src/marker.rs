//! The marker file that makes a directory "one of ours", and the kinds of output.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::OutDirError;

/// The marker's file name, inside every output directory (and every staging directory).
pub const MARKER_FILE: &str = ".ppc-output";

/// The `tool` field of every marker.
pub const TOOL: &str = "ppc";

/// A marker larger than this is not ours (and is not read into memory).
const MARKER_MAX_BYTES: u64 = 64 * 1024;

/// Which command wrote an output directory.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Kind {
    /// `ppc run`.
    Run,
    /// `ppc sweep`.
    Sweep,
    /// `ppc reproduce`.
    Reproduce,
    /// `ppc net`.
    Net,
    /// `ppc margin`.
    Margin,
    /// `ppc tune`.
    Tune,
    /// Any other command, by its label (`"plot"` for `ppc plot`).
    Other(&'static str),
}

impl Kind {
    /// The label stored in the marker's `kind` field (`"run"`, `"sweep"`, ...).
    pub fn label(self) -> &'static str {
        match self {
            Kind::Run => "run",
            Kind::Sweep => "sweep",
            Kind::Reproduce => "reproduce",
            Kind::Net => "net",
            Kind::Margin => "margin",
            Kind::Tune => "tune",
            Kind::Other(label) => label,
        }
    }
}

/// The command line that writes outputs of `label`, for messages (`ppc sweep`).
pub(crate) fn command(label: &str) -> String {
    format!("ppc {label}")
}

/// The content of [`MARKER_FILE`], a small TOML table. "A directory of ours" is a directory
/// whose marker parses and says `tool = "ppc"`. Unknown fields are ignored, so that later
/// versions may add some. It holds no time stamp or process id, so that the same input gives
/// a bit-identical output directory.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Marker {
    /// Always [`TOOL`].
    pub tool: String,
    /// The version of the crate that wrote it (the workspace version).
    #[serde(default)]
    pub version: String,
    /// [`Kind::label`] of the command that wrote it.
    pub kind: String,
    /// Whether the output is whole: `false` in a staging directory that was never committed,
    /// and in an output a command chose to publish as partial (e.g. an interrupted sweep).
    pub complete: bool,
    /// Free-form summary given at commit (e.g. the scenario name).
    #[serde(default)]
    pub summary: String,
    /// The top-level entries the command published (sorted, the marker itself excluded):
    /// an entry found beside them later was added by someone else, which makes the directory
    /// no longer "ours" (it is then replaced only with `force`, and moved aside, never
    /// deleted). `None` in a staging directory's first marker.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub entries: Option<Vec<String>>,
}

impl Marker {
    /// A marker of `kind` written by this version.
    pub fn new(kind: Kind, summary: &str, complete: bool) -> Marker {
        Marker {
            tool: TOOL.to_string(),
            version: env!("CARGO_PKG_VERSION").to_string(),
            kind: kind.label().to_string(),
            complete,
            summary: summary.to_string(),
            entries: None,
        }
    }

    /// Whether the marker was written by a command of `kind`.
    pub fn is(&self, kind: Kind) -> bool {
        self.kind == kind.label()
    }

    /// The file's text: a comment line, then the TOML table.
    pub(crate) fn to_toml(&self) -> String {
        // Serialising plain fields cannot fail.
        let table = toml::to_string(self).unwrap_or_default();
        format!(
            "# Written by `{}`: this directory is one whole output, replaced as a whole by the next one.\n{table}",
            command(&self.kind)
        )
    }
}

/// Reads and checks the marker of `dir`: it must exist, be at most 64 KiB of TOML and say
/// `tool = "ppc"`. Does not check the kind or completeness (see [`require_output`]).
pub fn read_marker(dir: &Path) -> Result<Marker, OutDirError> {
    let path = dir.join(MARKER_FILE);
    let bad = |message: String| OutDirError::Marker {
        path: dir.to_path_buf(),
        message,
    };
    let bytes = match crate::fsops::read_regular(&path, MARKER_MAX_BYTES) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(bad(format!(
                "is not a ppc output (no `{MARKER_FILE}` file); give a directory written by a ppc command"
            )));
        }
        Err(e) if e.kind() == std::io::ErrorKind::InvalidData => {
            return Err(bad(format!(
                "`{MARKER_FILE}` {e}; this is not a ppc output"
            )));
        }
        Err(e) => return Err(OutDirError::io("reading", path, e)),
    };
    let text = String::from_utf8(bytes).map_err(|_| {
        bad(format!(
            "`{MARKER_FILE}` is not UTF-8 text; this is not a ppc output"
        ))
    })?;
    let marker: Marker = toml::from_str(&text)
        .map_err(|e| bad(format!("`{MARKER_FILE}` is not a ppc marker ({e})")))?;
    if marker.tool != TOOL {
        return Err(bad(format!(
            "`{MARKER_FILE}` says tool = {:?}, not {TOOL:?}; this is not a ppc output",
            marker.tool
        )));
    }
    Ok(marker)
}

/// Reads the marker of `dir` and checks that it is a complete output of `kind` (what a reader
/// such as `ppc plot` calls before trusting the files).
pub fn require_output(dir: &Path, kind: Kind) -> Result<Marker, OutDirError> {
    let marker = read_marker(dir)?;
    let bad = |message: String| OutDirError::Marker {
        path: dir.to_path_buf(),
        message,
    };
    if !marker.is(kind) {
        return Err(bad(format!(
            "is an output of `{}`, not of `{}`; give a directory written by `{}`",
            command(&marker.kind),
            command(kind.label()),
            command(kind.label())
        )));
    }
    if !marker.complete {
        return Err(bad(format!(
            "is an incomplete output of `{}` (it was interrupted); run it again",
            command(kind.label())
        )));
    }
    Ok(marker)
}
