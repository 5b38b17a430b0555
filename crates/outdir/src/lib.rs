//! An output directory is one whole run or untouched.
//!
//! Every command that writes a directory (`ppc run`, `ppc sweep`, `ppc reproduce`, ...) uses
//! this crate the same way:
//!
//! 1. at validation time, before anything runs, [`check_target`] says whether `--out` may be
//!    used (exit 2 if not), and [`check_space`] whether the estimated output fits;
//! 2. [`Staging::begin`] creates a staging directory next to the target (same file system)
//!    after repairing what killed processes left there;
//! 3. the command writes everything into [`Staging::path`];
//! 4. [`Staging::commit`] fsyncs it, writes the marker [`MARKER_FILE`] last, and publishes it
//!    with one `rename` (target absent) or one atomic `renameat2(RENAME_EXCHANGE)` (target
//!    present), then deletes the previous output. A reader sees the old output or the whole
//!    new one; stale files of the old output (plots, `runs/NNNN`) never survive.
//!
//! "A directory of ours" is a directory whose marker parses ([`read_marker`]); a reader that
//! needs a complete output of a given command calls [`require_output`]. A directory with
//! other files is replaced only with `force`, and then moved aside to `<name>.replaced-<N>`,
//! never deleted. The root, the home directory, the current directory and their ancestors are
//! refused whatever the policy. See the crate's README for the names on disk and the
//! fallback where the file system has no `RENAME_EXCHANGE`.
//!
//! ```
//! use ppc_outdir::{Kind, Policy, Staging, check_space, check_target, require_output, write_atomic};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! # let tmp = tempfile::tempdir()?;
//! let out = tmp.path().join("results/fig3"); // --out
//! let policy = Policy { force: false };      // --force
//! // At validation time, before anything runs (exit 2 on error):
//! check_target(&out, Kind::Run, policy)?;
//! check_space(&out, 30_000_000)?; // the estimated size of the output
//! // ... simulate ...
//! let staging = Staging::begin(&out, Kind::Run, policy)?;
//! for note in staging.notes() { eprintln!("note: {note}"); }
//! write_atomic(&staging.path().join("metrics.json"), b"{}\n")?;
//! std::fs::create_dir(staging.path().join("plots"))?; // streamed CSVs, plots, ...
//! let done = staging.commit("scenario fig3", true)?; // an error or `?` before: nothing published
//! assert_eq!(require_output(&done.path, Kind::Run)?.summary, "scenario fig3");
//! # Ok(()) }
//! ```

mod error;
mod failpoint;
mod file;
mod fsops;
mod marker;
mod name;
mod staging;
mod target;

#[cfg(test)]
mod tests;

pub use error::OutDirError;
pub use failpoint::{
    COMMIT_AFTER_MARKER, COMMIT_AFTER_PUBLISH, COMMIT_ASIDE_STAGED, COMMIT_BEFORE_MARKER,
    COMMIT_BEFORE_PUBLISH, COMMIT_FALLBACK_BETWEEN, FAILPOINT_ENV, FAILPOINTS,
    RECOVER_AFTER_RESTORE, failpoint,
};
pub use file::{FileCommitted, FileState, MAX_OURS_BYTES, check_file, publish_file};
pub use fsops::{available_bytes, read_regular, write_atomic, write_atomic_with};
pub use marker::{Kind, MARKER_FILE, Marker, TOOL, read_marker, require_output};
pub use name::{NAME_MAX, NameError, NameRule, portable_name};
pub use staging::{Committed, Staging};
pub use target::{Policy, TARGET_NAME_MAX, TargetState, check_flag_file, check_target, recover};

/// Refuses an output of about `needed` bytes if the file system that will hold `target` has
/// less free space ([`available_bytes`]). Publishing over a previous output needs room for
/// both until the previous one is deleted: add its size to the estimate.
pub fn check_space(target: &std::path::Path, needed: u64) -> Result<(), OutDirError> {
    let available = available_bytes(target).map_err(|e| OutDirError::Io {
        what: "reading the free space for",
        path: target.to_path_buf(),
        source: e,
    })?;
    if available < needed {
        return Err(OutDirError::NoSpace {
            path: target.to_path_buf(),
            needed,
            available,
        });
    }
    Ok(())
}
