//! Staging an output next to its target and publishing it in one step.

use std::io;
use std::path::{Path, PathBuf};

use crate::OutDirError;
use crate::failpoint::{
    COMMIT_AFTER_MARKER, COMMIT_AFTER_PUBLISH, COMMIT_ASIDE_STAGED, COMMIT_BEFORE_MARKER,
    COMMIT_BEFORE_PUBLISH, COMMIT_FALLBACK_BETWEEN, failpoint,
};
use crate::fsops::{exchange, rename_noreplace, sync_dir, sync_tree, write_atomic};
use crate::marker::{Kind, MARKER_FILE, Marker};
use crate::target::{
    Policy, Resolved, Role, TargetState, check_resolved, discard, empty_or_marked, fresh_sibling,
    inspect, judge, move_aside, recover_resolved, resolve,
};

/// The summary of the marker a staging directory holds until it is committed.
const STAGING_SUMMARY: &str = "staging: not yet committed";

/// A staging directory `.<name>.ppc-staging-<pid>-<nonce>` next to the target, where a
/// command writes its whole output before [`Staging::commit`] publishes it in one step.
/// Dropped without a commit (an error, an early return), it is removed; left by a kill, the
/// next [`Staging::begin`] for the same target removes it.
#[derive(Debug)]
pub struct Staging {
    target: Resolved,
    path: PathBuf,
    kind: Kind,
    policy: Policy,
    notes: Vec<String>,
    fallback: bool,
    /// Whether `path` holds something to remove on drop.
    armed: bool,
}

/// A published output.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Committed {
    /// The target (resolved: absolute, through symbolic links).
    pub path: PathBuf,
    /// Where the previous foreign content went (`<name>.replaced-<N>`), under `force`.
    pub replaced: Option<PathBuf>,
    /// Things the user should know (a leftover that could not be removed).
    pub notes: Vec<String>,
}

impl Staging {
    /// Starts an output of `kind` for `target`: checks it as [`check_target`](crate::check_target)
    /// does, creates its parent directories, repairs what killed processes left beside it
    /// (see [`recover`](crate::recover)), checks again, then creates a fresh staging
    /// directory next to it (same file system, so that publishing is a rename) holding a
    /// marker with `complete = false`, the proof that it is ours.
    pub fn begin(target: &Path, kind: Kind, policy: Policy) -> Result<Staging, OutDirError> {
        let r = resolve(target)?;
        check_resolved(&r, kind, policy)?;
        std::fs::create_dir_all(&r.parent)
            .map_err(|e| OutDirError::io("creating the directory", &r.parent, e))?;
        let notes = recover_resolved(&r)?;
        check_resolved(&r, kind, policy)?;
        let mut path = PathBuf::new();
        for attempt in 0.. {
            path = fresh_sibling(&r, Role::Staging);
            match std::fs::create_dir(&path) {
                Ok(()) => break,
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists && attempt < 8 => {}
                Err(e) => {
                    return Err(OutDirError::io("creating the staging directory", path, e));
                }
            }
        }
        let staging = Staging {
            target: r,
            path,
            kind,
            policy,
            notes,
            fallback: false,
            armed: true,
        };
        let marker = Marker::new(kind, STAGING_SUMMARY, false).to_toml();
        write_atomic(&staging.path.join(MARKER_FILE), marker.as_bytes())
            .map_err(|e| OutDirError::io("writing the marker in", &staging.path, e))?;
        Ok(staging)
    }

    /// The staging directory: write everything here (files, sub-directories, streamed
    /// CSVs), except a file named [`MARKER_FILE`], which is reserved.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The target, resolved (absolute, through symbolic links).
    pub fn target(&self) -> &Path {
        &self.target.path
    }

    /// The kind of output being staged.
    pub fn kind(&self) -> Kind {
        self.kind
    }

    /// What [`Staging::begin`] repaired (leftovers of killed processes restored, removed or
    /// moved aside), one sentence each, for the user.
    pub fn notes(&self) -> &[String] {
        &self.notes
    }

    /// Publishes with the two-rename fallback (target aside, staging into place) even where
    /// `RENAME_EXCHANGE` works; for testing the recovery after a kill between the renames.
    pub fn use_rename_fallback(&mut self) {
        self.fallback = true;
    }

    /// Publishes the staged output: fsyncs every file and directory in it, writes the marker
    /// (`summary`, `complete`) last, re-checks the target against the policy, then:
    ///
    /// - target absent: `rename` with `RENAME_NOREPLACE` (fails with
    ///   [`OutDirError::Appeared`] if something appeared meanwhile);
    /// - target empty or ours: `renameat2(RENAME_EXCHANGE)` swaps the two directories
    ///   atomically, then the previous output (now at the staging path) is deleted. Where
    ///   the file system has no exchange: the target is renamed to its `old` sibling, the
    ///   staging directory into place, the old deleted; a kill between the two renames
    ///   leaves the target missing, and the next [`Staging::begin`] restores it first;
    /// - foreign content (only with `force`): the staging directory is renamed to its `old`
    ///   sibling, exchanged with the target, and the previous content moved to the visible
    ///   `<name>.replaced-<N>` ([`Committed::replaced`]); never deleted. Fallback: target
    ///   to `<name>.replaced-<N>`, then `old` into place (a kill between restores the new
    ///   output at the next begin).
    ///
    /// Readers of the target see the previous output or the whole new one. On an error
    /// nothing was published and the previous output is in place.
    pub fn commit(mut self, summary: &str, complete: bool) -> Result<Committed, OutDirError> {
        failpoint(COMMIT_BEFORE_MARKER);
        sync_tree(&self.path).map_err(|(p, e)| OutDirError::io("syncing", p, e))?;
        let mut marker = Marker::new(self.kind, summary, complete);
        marker.entries = Some(crate::target::entries(&self.path)?);
        let marker = marker.to_toml();
        write_atomic(&self.path.join(MARKER_FILE), marker.as_bytes())
            .map_err(|e| OutDirError::io("writing the marker in", &self.path, e))?;
        failpoint(COMMIT_AFTER_MARKER);
        let r = self.target.clone();
        let state = judge(&r.path, inspect(&r.path)?, self.kind, self.policy)?;
        let io = |what: &'static str, p: &Path| {
            let p = p.to_path_buf();
            move |e: io::Error| OutDirError::io(what, p, e)
        };
        let mut replaced = None;
        let mut notes = Vec::new();
        failpoint(COMMIT_BEFORE_PUBLISH);
        match state {
            TargetState::Absent => {
                rename_noreplace(&self.path, &r.path).map_err(|e| {
                    if matches!(
                        e.kind(),
                        io::ErrorKind::AlreadyExists | io::ErrorKind::DirectoryNotEmpty
                    ) {
                        OutDirError::Appeared {
                            path: r.path.clone(),
                        }
                    } else {
                        OutDirError::io("publishing the output into", &r.path, e)
                    }
                })?;
                self.armed = false;
                sync_parent(&r, &mut notes);
                failpoint(COMMIT_AFTER_PUBLISH);
            }
            TargetState::Empty | TargetState::Ours(_) => {
                let exchanged = !self.fallback
                    && exchange(&self.path, &r.path)
                        .map_err(io("exchanging the output with", &r.path))?;
                if exchanged {
                    // The staging path now holds the previous output (ours, or empty).
                    self.armed = false;
                    sync_parent(&r, &mut notes);
                    failpoint(COMMIT_AFTER_PUBLISH);
                    replaced = drop_previous(&r, &self.path, &mut notes);
                } else {
                    let old = fresh_sibling(&r, Role::Old);
                    rename_noreplace(&r.path, &old)
                        .map_err(io("moving the previous output aside from", &r.path))?;
                    if let Err(e) = sync_dir(&r.parent) {
                        return Err(rollback(&r, &old, e));
                    }
                    failpoint(COMMIT_FALLBACK_BETWEEN);
                    if let Err(e) = rename_noreplace(&self.path, &r.path) {
                        return Err(rollback(&r, &old, e));
                    }
                    self.armed = false;
                    sync_parent(&r, &mut notes);
                    failpoint(COMMIT_AFTER_PUBLISH);
                    replaced = drop_previous(&r, &old, &mut notes);
                }
            }
            TargetState::Foreign { .. } => {
                let old = fresh_sibling(&r, Role::Old);
                rename_noreplace(&self.path, &old)
                    .map_err(io("renaming the staging directory of", &r.path))?;
                // From here on `self.path` names the new output at its `old` sibling, which
                // a drop removes.
                self.path = old.clone();
                sync_dir(&r.parent).map_err(io("syncing", &r.parent))?;
                failpoint(COMMIT_ASIDE_STAGED);
                let exchanged = !self.fallback
                    && exchange(&old, &r.path)
                        .map_err(io("exchanging the output with", &r.path))?;
                if exchanged {
                    // `old` now holds the foreign content: never remove it.
                    self.armed = false;
                    sync_parent(&r, &mut notes);
                    failpoint(COMMIT_AFTER_PUBLISH);
                    match move_aside(&r, &old) {
                        Ok(to) => replaced = Some(to),
                        Err(e) => {
                            notes.push(format!(
                                "the previous content of {} is in {}: moving it to `{}.replaced-N` failed ({e}); rename it by hand",
                                r.path.display(),
                                old.display(),
                                r.name.to_string_lossy()
                            ));
                            replaced = Some(old);
                        }
                    }
                } else {
                    let aside = move_aside(&r, &r.path)
                        .map_err(io("moving the previous content aside from", &r.path))?;
                    failpoint(COMMIT_FALLBACK_BETWEEN);
                    if let Err(e) = rename_noreplace(&old, &r.path) {
                        return Err(rollback(&r, &aside, e));
                    }
                    self.armed = false;
                    sync_parent(&r, &mut notes);
                    failpoint(COMMIT_AFTER_PUBLISH);
                    replaced = Some(aside);
                }
            }
        }
        let mut all_notes = std::mem::take(&mut self.notes);
        all_notes.append(&mut notes);
        Ok(Committed {
            path: r.path.clone(),
            replaced,
            notes: all_notes,
        })
    }
}

/// After the target was moved to `previous` and the new output could not take its place:
/// puts `previous` back and returns the error to report.
fn rollback(r: &Resolved, previous: &Path, e: io::Error) -> OutDirError {
    match rename_noreplace(previous, &r.path) {
        Ok(()) => {
            let _ = sync_dir(&r.parent);
            OutDirError::io("publishing the output into", &r.path, e)
        }
        Err(e2) => OutDirError::BadTarget {
            path: r.path.clone(),
            message: format!(
                "publishing failed ({e}) and so did putting the previous content back from {} ({e2}); rename it to {} by hand",
                previous.display(),
                r.path.display()
            ),
        },
    }
}

/// fsyncs the target's parent after the publish; a failure cannot undo the publish, so it
/// becomes a note.
fn sync_parent(r: &Resolved, notes: &mut Vec<String>) {
    if let Err(e) = sync_dir(&r.parent) {
        notes.push(format!(
            "the output is in place but syncing {} failed ({e}); it may not survive a power loss",
            r.parent.display()
        ));
    }
}

/// Removes the previous output, now in `dir`, after a publish. If it no longer looks like
/// ours (someone replaced the target between the last check and the publish), it is moved
/// aside instead, like foreign content under `force`, and its new place returned.
pub(crate) fn drop_previous(r: &Resolved, dir: &Path, notes: &mut Vec<String>) -> Option<PathBuf> {
    if empty_or_marked(dir) {
        if let Err(e) = discard(r, dir) {
            notes.push(format!(
                "could not remove the previous output, now in {} ({e}); the next run removes it, or remove it by hand",
                dir.display()
            ));
        }
        return None;
    }
    match move_aside(r, dir) {
        Ok(to) => {
            notes.push(format!(
                "{} changed while the output was being written; what it held then is now in {}",
                r.path.display(),
                to.display()
            ));
            Some(to)
        }
        Err(e) => {
            notes.push(format!(
                "{} changed while the output was being written; what it held then is in {} (moving it to `{}.replaced-N` failed: {e})",
                r.path.display(),
                dir.display(),
                r.name.to_string_lossy()
            ));
            Some(dir.to_path_buf())
        }
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if self.armed {
            let _ = discard(&self.target, &self.path);
        }
    }
}
