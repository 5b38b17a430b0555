//! Why an output directory cannot be used or published.

use std::path::PathBuf;

/// Why an output directory cannot be used, written or read. Every message names the path and
/// says what to do.
#[derive(Debug, thiserror::Error)]
pub enum OutDirError {
    /// The path is unusable as an output directory (empty, ends in `..`, a name too long, a
    /// parent that is a file, ...).
    #[error("--out {}: {message}", path.display())]
    BadTarget {
        /// The path as given.
        path: PathBuf,
        /// What is wrong and what to do.
        message: String,
    },
    /// The path exists and is not a directory (a file, a dangling symbolic link, ...).
    #[error("--out {}: exists and is not a directory; choose another --out", path.display())]
    NotADirectory {
        /// The path.
        path: PathBuf,
    },
    /// The path is a directory that must never be replaced, whatever the policy: the root, the
    /// home directory, the current directory or one of their ancestors.
    #[error(
        "--out {}: {reason}; an output directory is replaced as a whole, so choose a new sub-directory such as `{}` (--force does not apply here)",
        path.display(),
        path.join("out").display()
    )]
    Forbidden {
        /// The path (resolved).
        path: PathBuf,
        /// Which directory it is.
        reason: String,
    },
    /// The directory holds files that are not an output of ours, and `force` is off.
    #[error(
        "--out {}: holds files that are not a ppc output ({}{}); choose another --out, or pass --force (the existing directory is then moved aside to `{}.replaced-N`, never deleted)",
        path.display(),
        entries.iter().map(|e| format!("`{e}`")).collect::<Vec<_>>().join(", "),
        if *more > 0 { format!(" and {more} more") } else { String::new() },
        path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
    )]
    Foreign {
        /// The directory.
        path: PathBuf,
        /// Up to 5 of its entries, sorted.
        entries: Vec<String>,
        /// How many more entries there are.
        more: usize,
    },
    /// The directory holds an output of another command, and `force` is off.
    #[error(
        "--out {}: holds an output of `{found}`, not of `{wanted}`; choose another --out, or pass --force to replace it",
        path.display()
    )]
    OtherKind {
        /// The directory.
        path: PathBuf,
        /// The command that wrote it (`ppc sweep`).
        found: String,
        /// The command that wants it (`ppc run`).
        wanted: String,
    },
    /// Something appeared at the target while the output was being written.
    #[error(
        "--out {}: something appeared there while the output was being written (another process?); nothing was replaced, run again",
        path.display()
    )]
    Appeared {
        /// The target.
        path: PathBuf,
    },
    /// The marker of a directory is missing, unreadable or invalid, or says the wrong thing.
    #[error("{}: {message}", path.display())]
    Marker {
        /// The directory.
        path: PathBuf,
        /// What is wrong and what to do.
        message: String,
    },
    /// Not enough free space for the estimated output.
    #[error(
        "--out {}: needs about {} MB but only {} MB are free on its filesystem; free some space or choose another --out",
        path.display(),
        needed.div_ceil(1_000_000),
        available / 1_000_000
    )]
    NoSpace {
        /// The target.
        path: PathBuf,
        /// Estimated bytes needed.
        needed: u64,
        /// Bytes available to unprivileged users.
        available: u64,
    },
    /// Nothing can be created where the output would go (a read-only or pseudo file system
    /// such as `/proc`, a full inode table, no permission): found by a probe before any work.
    #[error(
        "--out {}: cannot be written: creating a directory in {} fails ({source}); choose another --out on a writable file system",
        path.display(),
        dir.display()
    )]
    NotWritable {
        /// The target.
        path: PathBuf,
        /// The existing directory the probe was made in.
        dir: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// An output file (not a directory: `ppc link --stats FILE`) that cannot be written.
    #[error("{flag} {}: {message}", path.display())]
    BadFile {
        /// The option that named it (`--stats`).
        flag: String,
        /// The path as given.
        path: PathBuf,
        /// What is wrong and what to do.
        message: String,
    },
    /// An I/O operation failed.
    #[error("{what} {}: {source}; check the permissions and the free space there", path.display())]
    Io {
        /// What was being done (`creating the staging directory`).
        what: &'static str,
        /// The path it was done to.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
}

impl OutDirError {
    /// An [`OutDirError::Io`].
    pub(crate) fn io(what: &'static str, path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        OutDirError::Io {
            what,
            path: path.into(),
            source,
        }
    }
}
