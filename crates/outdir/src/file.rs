//! The file analogue of the output-directory policy, for a command whose output is one file
//! (`ppc init --out FILE`):
//!
//! - the target is a file path whose directory exists (nothing is created around it: no
//!   parent directory, nothing outside the path but the temporary file beside it);
//! - absent: the file is written to a temporary sibling `.<name>.<pid>.<nonce>.tmp.<ext>`,
//!   fsynced and renamed into place without replacing (a file that appeared meanwhile is
//!   left alone: [`OutDirError::Appeared`]);
//! - an earlier output of ours, unedited (the caller's `ours` says so from the content, e.g.
//!   a digest the file carries): replaced atomically (rename over it);
//! - anything else (a user's file, an edited output, a symbolic link): refused unless
//!   `force`, and then exchanged atomically with the new file (`RENAME_EXCHANGE`) and moved
//!   aside to `<name>.replaced-<N>`, never deleted; a directory, a FIFO or a device is
//!   refused whatever the policy;
//! - a temporary sibling left by a killed process (its pid gone) is removed by the next
//!   publication to the same target.
//!
//! A reader of the target sees the old file or the whole new one, never a part.

use std::ffi::OsString;
use std::io::{Read as _, Write as _};
use std::os::unix::ffi::OsStrExt as _;
use std::path::{Path, PathBuf};

use crate::OutDirError;
use crate::fsops::{exchange, nonce, pid_alive, rename_noreplace, sync_dir};
use crate::target::{Policy, TARGET_NAME_MAX};

/// The most bytes of an existing target read to tell whether it is ours (a larger file is not).
pub const MAX_OURS_BYTES: u64 = 1 << 20;

/// What the target file is, as accepted by the policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileState {
    /// Nothing there.
    Absent,
    /// An unedited earlier output of ours.
    Ours,
    /// Something else, accepted because of `force`: it will be moved aside.
    Foreign,
}

/// What [`publish_file`] did.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileCommitted {
    /// The file written.
    pub path: PathBuf,
    /// Where the previous content (not an unedited output of ours) was moved, with `force`.
    pub replaced: Option<PathBuf>,
    /// One sentence per stale temporary file removed.
    pub notes: Vec<String>,
}

fn bad(target: &Path, message: impl Into<String>) -> OutDirError {
    OutDirError::BadTarget {
        path: target.to_path_buf(),
        message: message.into(),
    }
}

/// The target's directory and file name; the directory must exist.
fn split(target: &Path) -> Result<(PathBuf, OsString), OutDirError> {
    let text = target.as_os_str().as_bytes();
    if text.is_empty() || text.ends_with(b"/") {
        return Err(bad(
            target,
            "is not a file path; give a file name such as robot.toml",
        ));
    }
    let name = match target.file_name() {
        Some(n) if n != "." && n != ".." => n.to_os_string(),
        _ => {
            return Err(bad(
                target,
                "is not a file path; give a file name such as robot.toml",
            ));
        }
    };
    if name.len() > TARGET_NAME_MAX {
        return Err(bad(
            target,
            format!("its file name is longer than {TARGET_NAME_MAX} bytes; choose a shorter one"),
        ));
    }
    let dir = match target.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !dir.is_dir() {
        return Err(bad(
            target,
            format!(
                "its directory {} does not exist; create it first (nothing is created outside the file)",
                dir.display()
            ),
        ));
    }
    Ok((dir, name))
}

/// Whether `target` may be written under `policy` (`ours` tells an unedited output of ours
/// from its bytes); called before anything runs, and again by [`publish_file`].
pub fn check_file(
    target: &Path,
    policy: Policy,
    ours: &dyn Fn(&[u8]) -> bool,
) -> Result<FileState, OutDirError> {
    split(target)?;
    let meta = match std::fs::symlink_metadata(target) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(FileState::Absent),
        Err(e) => return Err(OutDirError::io("reading", target, e)),
    };
    let kind = meta.file_type();
    if kind.is_dir() {
        return Err(bad(
            target,
            "is a directory; give a file path (e.g. DIR/robot.toml)",
        ));
    }
    if !kind.is_file() && !kind.is_symlink() {
        return Err(bad(
            target,
            "exists and is not a regular file (a FIFO, socket or device); choose another path (--force does not apply here)",
        ));
    }
    if kind.is_file() && meta.len() <= MAX_OURS_BYTES {
        let mut bytes = Vec::new();
        std::fs::File::open(target)
            .and_then(|f| f.take(MAX_OURS_BYTES).read_to_end(&mut bytes))
            .map_err(|e| OutDirError::io("reading", target, e))?;
        if ours(&bytes) {
            return Ok(FileState::Ours);
        }
    }
    if policy.force {
        return Ok(FileState::Foreign);
    }
    Err(bad(
        target,
        format!(
            "exists and is not an unedited output of this command (a file of yours, or one you edited); choose another path, or pass --force (the file is then moved aside to `{}.replaced-N`, never deleted)",
            target
                .file_name()
                .map(|n| n.to_string_lossy())
                .unwrap_or_default()
        ),
    ))
}

/// Removes the temporary siblings of `name` in `dir` whose process is gone.
fn clean_stale(dir: &Path, name: &OsString) -> Vec<String> {
    let mut prefix = b".".to_vec();
    prefix.extend_from_slice(name.as_bytes());
    prefix.push(b'.');
    let mut notes = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return notes;
    };
    for entry in entries.flatten() {
        let file = entry.file_name();
        let Some(rest) = file.as_bytes().strip_prefix(prefix.as_slice()) else {
            continue;
        };
        let mut parts = rest.split(|b| *b == b'.');
        let pid = parts
            .next()
            .and_then(|p| std::str::from_utf8(p).ok())
            .and_then(|p| p.parse::<u32>().ok());
        let is_tmp = parts.nth(1).is_some_and(|p| p == b"tmp");
        if let (Some(pid), true) = (pid, is_tmp)
            && !pid_alive(pid)
            && std::fs::remove_file(entry.path()).is_ok()
        {
            notes.push(format!(
                "removed {}, left by a killed process (pid {pid})",
                entry.path().display()
            ));
        }
    }
    notes
}

/// Writes `bytes` to a new temporary sibling of the target and fsyncs it.
fn write_temp(
    dir: &Path,
    name: &OsString,
    target: &Path,
    bytes: &[u8],
) -> std::io::Result<PathBuf> {
    let mut tmp = OsString::from(".");
    tmp.push(name);
    tmp.push(format!(".{}.{}.tmp", std::process::id(), nonce()));
    if let Some(ext) = target.extension() {
        tmp.push(".");
        tmp.push(ext);
    }
    let tmp = dir.join(tmp);
    let result = (|| {
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()
    })();
    match result {
        Ok(()) => Ok(tmp),
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// The first free `<dir>/<name>.replaced-<N>`, N >= 1, and `from` moved there.
fn move_aside(dir: &Path, name: &OsString, from: &Path) -> std::io::Result<PathBuf> {
    for n in 1..=100_000u32 {
        let mut s = name.clone();
        s.push(format!(".replaced-{n}"));
        let to = dir.join(s);
        match rename_noreplace(from, &to) {
            Ok(()) => return Ok(to),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
            Err(e) => return Err(e),
        }
    }
    Err(std::io::Error::new(
        std::io::ErrorKind::AlreadyExists,
        "100000 `.replaced-N` siblings already exist; remove some",
    ))
}

/// Publishes `bytes` as the file `target` under the policy (see the module docs).
pub fn publish_file(
    target: &Path,
    bytes: &[u8],
    policy: Policy,
    ours: &dyn Fn(&[u8]) -> bool,
) -> Result<FileCommitted, OutDirError> {
    let (dir, name) = split(target)?;
    let notes = clean_stale(&dir, &name);
    let state = check_file(target, policy, ours)?;
    let tmp = write_temp(&dir, &name, target, bytes)
        .map_err(|e| OutDirError::io("writing a temporary file beside", target, e))?;
    let io = |what: &'static str, e: std::io::Error| {
        let _ = std::fs::remove_file(&tmp);
        OutDirError::io(what, target, e)
    };
    let mut replaced = None;
    match state {
        FileState::Absent => match rename_noreplace(&tmp, target) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                let _ = std::fs::remove_file(&tmp);
                return Err(OutDirError::Appeared {
                    path: target.to_path_buf(),
                });
            }
            Err(e) => return Err(io("publishing", e)),
        },
        FileState::Ours => std::fs::rename(&tmp, target).map_err(|e| io("publishing", e))?,
        FileState::Foreign => {
            // The new file takes the target's place in one step; the old one, now at the
            // temporary name, is moved aside. Without RENAME_EXCHANGE: aside first, then in.
            if exchange(&tmp, target).map_err(|e| io("publishing", e))? {
                replaced = Some(move_aside(&dir, &name, &tmp).map_err(|e| {
                    OutDirError::io("moving the previous file aside from", &tmp, e)
                })?);
            } else {
                replaced = Some(
                    move_aside(&dir, &name, target)
                        .map_err(|e| io("moving the previous file aside from", e))?,
                );
                rename_noreplace(&tmp, target).map_err(|e| io("publishing", e))?;
            }
        }
    }
    sync_dir(&dir).map_err(|e| OutDirError::io("syncing the directory of", target, e))?;
    Ok(FileCommitted {
        path: target.to_path_buf(),
        replaced,
        notes,
    })
}
