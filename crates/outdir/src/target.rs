//! The target directory: resolving it, the policy, the names of its siblings on disk, and the
//! recovery after a killed process.

use std::ffi::{OsStr, OsString};
use std::io;
use std::os::unix::ffi::OsStrExt as _;
use std::os::unix::fs::MetadataExt as _;
use std::path::{Component, Path, PathBuf};

use crate::OutDirError;
use crate::failpoint::{RECOVER_AFTER_RESTORE, failpoint};
use crate::fsops::{nonce, pid_alive, rename_noreplace, sync_dir};
use crate::marker::{Kind, MARKER_FILE, Marker, command, read_marker};
use std::collections::BTreeSet;
use std::sync::Mutex;

/// What may be done to a target that holds something else than an output of the same kind.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Policy {
    /// Replace an output of another kind (deleted, it is ours), and replace a directory with
    /// foreign content (moved aside to `<name>.replaced-<N>`, never deleted). Never applies
    /// to the root, the home directory, the current directory or their ancestors.
    pub force: bool,
}

/// What the target holds, as accepted by the policy.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum TargetState {
    /// Nothing there (its parents may not exist either).
    Absent,
    /// An empty directory.
    Empty,
    /// An output of ours (a marker that parses), of any kind the policy accepts.
    Ours(Marker),
    /// Foreign content, accepted because of `force`: it will be moved aside, not deleted.
    Foreign {
        /// How many entries the directory holds.
        count: usize,
        /// Up to 5 of them, sorted.
        sample: Vec<String>,
    },
}

/// The longest target file name accepted: its siblings on disk add up to 47 bytes, and most
/// file systems stop at 255.
pub const TARGET_NAME_MAX: usize = 200;

/// A target resolved to an absolute path through existing symbolic links.
#[derive(Debug, Clone)]
pub(crate) struct Resolved {
    /// The target.
    pub path: PathBuf,
    /// Its parent directory (which may not exist yet).
    pub parent: PathBuf,
    /// Its file name.
    pub name: OsString,
}

/// Resolves `target`: absolute, existing ancestors canonicalised (so a symbolic link to a
/// directory is followed), a missing remainder without `..`.
pub(crate) fn resolve(target: &Path) -> Result<Resolved, OutDirError> {
    let bad = |message: &str| OutDirError::BadTarget {
        path: target.to_path_buf(),
        message: message.to_string(),
    };
    if target.as_os_str().is_empty() {
        return Err(bad("is empty; give a directory path"));
    }
    let abs = if target.is_absolute() {
        target.to_path_buf()
    } else {
        let cwd = std::env::current_dir()
            .map_err(|e| OutDirError::io("reading the current directory for", target, e))?;
        cwd.join(target)
    };
    let path = match std::fs::symlink_metadata(&abs) {
        Ok(meta) => match std::fs::canonicalize(&abs) {
            Ok(p) => p,
            Err(_) if meta.file_type().is_symlink() => {
                return Err(OutDirError::NotADirectory {
                    path: target.to_path_buf(),
                });
            }
            Err(e) => return Err(OutDirError::io("resolving", target, e)),
        },
        Err(e)
            if matches!(
                e.kind(),
                io::ErrorKind::NotFound | io::ErrorKind::NotADirectory
            ) =>
        {
            let existing = abs
                .ancestors()
                .find(|a| std::fs::symlink_metadata(a).is_ok())
                .unwrap_or(Path::new("/"));
            let rest = abs.strip_prefix(existing).unwrap_or(Path::new(""));
            if rest
                .components()
                .any(|c| !matches!(c, Component::Normal(_) | Component::CurDir))
            {
                return Err(bad(
                    "contains `..` below a directory that does not exist; give a plain path",
                ));
            }
            let base = std::fs::canonicalize(existing)
                .map_err(|e| OutDirError::io("resolving", existing, e))?;
            if !base.is_dir() {
                return Err(bad(&format!(
                    "{} is not a directory, so nothing can be created below it; choose another --out",
                    existing.display()
                )));
            }
            base.join(rest)
        }
        Err(e) => return Err(OutDirError::io("inspecting", target, e)),
    };
    let (Some(parent), Some(name)) = (path.parent(), path.file_name()) else {
        return Err(OutDirError::Forbidden {
            path,
            reason: "is the filesystem root".into(),
        });
    };
    if name.len() > TARGET_NAME_MAX {
        return Err(bad(&format!(
            "its last component is {} bytes long, more than {TARGET_NAME_MAX}; choose a shorter name",
            name.len()
        )));
    }
    Ok(Resolved {
        parent: parent.to_path_buf(),
        name: name.to_os_string(),
        path,
    })
}

/// Refuses the directories that must never be replaced: the root, the current directory and
/// its ancestors, the home directory and its ancestors (all canonicalised).
fn forbidden(r: &Resolved) -> Result<(), OutDirError> {
    let refuse = |reason: String| {
        Err(OutDirError::Forbidden {
            path: r.path.clone(),
            reason,
        })
    };
    if let Ok(cwd) = std::env::current_dir().and_then(std::fs::canonicalize) {
        if cwd == r.path {
            return refuse("is the current directory".into());
        }
        if cwd.starts_with(&r.path) {
            return refuse(format!(
                "is an ancestor of the current directory ({})",
                cwd.display()
            ));
        }
    }
    if let Some(home) = std::env::var_os("HOME")
        .filter(|h| !h.is_empty())
        .and_then(|h| std::fs::canonicalize(h).ok())
    {
        if home == r.path {
            return refuse("is your home directory".into());
        }
        if home.starts_with(&r.path) {
            return refuse(format!(
                "is an ancestor of your home directory ({})",
                home.display()
            ));
        }
    }
    Ok(())
}

/// The top-level entries of `dir`, sorted, without the marker.
pub(crate) fn entries(dir: &Path) -> Result<Vec<String>, OutDirError> {
    let mut names = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| OutDirError::io("listing", dir, e))? {
        let entry = entry.map_err(|e| OutDirError::io("listing", dir, e))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if name != MARKER_FILE {
            names.push(name);
        }
    }
    names.sort();
    Ok(names)
}

/// What `dir` holds, before the policy.
pub(crate) fn inspect(dir: &Path) -> Result<TargetState, OutDirError> {
    match std::fs::metadata(dir) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(TargetState::Absent),
        Err(e) => return Err(OutDirError::io("inspecting", dir, e)),
        Ok(m) if !m.is_dir() => {
            return Err(OutDirError::NotADirectory {
                path: dir.to_path_buf(),
            });
        }
        Ok(_) => {}
    }
    let mut names: Vec<String> = Vec::new();
    let entries = std::fs::read_dir(dir).map_err(|e| OutDirError::io("listing", dir, e))?;
    for entry in entries {
        let entry = entry.map_err(|e| OutDirError::io("listing", dir, e))?;
        names.push(entry.file_name().to_string_lossy().into_owned());
    }
    if names.is_empty() {
        return Ok(TargetState::Empty);
    }
    names.sort();
    if names.iter().any(|n| n == MARKER_FILE)
        && let Ok(marker) = read_marker(dir)
    {
        // Ours only if nothing was added beside what the command published.
        let added: Vec<String> = match &marker.entries {
            Some(listed) => names
                .iter()
                .filter(|n| *n != MARKER_FILE && !listed.contains(n))
                .cloned()
                .collect(),
            None => Vec::new(),
        };
        if added.is_empty() {
            return Ok(TargetState::Ours(marker));
        }
        let count = added.len();
        let mut sample = added;
        sample.truncate(5);
        return Ok(TargetState::Foreign { count, sample });
    }
    let count = names.len();
    names.truncate(5);
    Ok(TargetState::Foreign {
        count,
        sample: names,
    })
}

/// Applies the policy to what the target holds.
pub(crate) fn judge(
    path: &Path,
    state: TargetState,
    kind: Kind,
    policy: Policy,
) -> Result<TargetState, OutDirError> {
    match &state {
        TargetState::Absent | TargetState::Empty => Ok(state),
        TargetState::Ours(m) if m.is(kind) || policy.force => Ok(state),
        TargetState::Ours(m) => Err(OutDirError::OtherKind {
            path: path.to_path_buf(),
            found: command(&m.kind),
            wanted: command(kind.label()),
        }),
        TargetState::Foreign { .. } if policy.force => Ok(state),
        TargetState::Foreign { count, sample } => Err(OutDirError::Foreign {
            path: path.to_path_buf(),
            entries: sample.clone(),
            more: count - sample.len(),
        }),
    }
}

/// Checks that `target` can take an output of `kind` under `policy`, without changing
/// anything (call it at validation time, before anything runs). Accepted: a path that does
/// not exist, an empty directory, an output of ours of the same kind, and with `force` an
/// output of another kind or a directory with foreign content. Always refused: a path that
/// is not a directory, the root, the home directory, the current directory, any ancestor of
/// these two, and a mount point. If a killed process left the target missing with its content in a
/// `.ppc-old` sibling, the state is that of the content [`Staging::begin`](crate::Staging::begin)
/// will restore.
pub fn check_target(target: &Path, kind: Kind, policy: Policy) -> Result<TargetState, OutDirError> {
    let r = resolve(target)?;
    check_resolved(&r, kind, policy)
}

/// [`check_target`] of a resolved target.
pub(crate) fn check_resolved(
    r: &Resolved,
    kind: Kind,
    policy: Policy,
) -> Result<TargetState, OutDirError> {
    forbidden(r)?;
    if let (Ok(t), Ok(p)) = (std::fs::metadata(&r.path), std::fs::metadata(&r.parent))
        && t.is_dir()
        && t.dev() != p.dev()
    {
        return Err(OutDirError::Forbidden {
            path: r.path.clone(),
            reason:
                "is a mount point (another file system than its parent), which cannot be renamed"
                    .into(),
        });
    }
    writable(r)?;
    let mut state = inspect(&r.path)?;
    if state == TargetState::Absent
        && let Some(old) = leftovers(r)?
            .into_iter()
            .find(|l| l.role == Role::Old && !l.is_live())
    {
        state = inspect(&old.path)?;
    }
    judge(&r.path, state, kind, policy)
}

/// Refuses a target where nothing can be created: a probe directory is created in the
/// nearest existing directory on the way to the target (where the staging directory, or the
/// parents leading to it, will be created) and removed at once. The only test that tells a
/// pseudo file system (`/proc`, where even root cannot create a directory) or a read-only one
/// from a writable one before any work; permission bits alone do not (root passes them).
fn writable(r: &Resolved) -> Result<(), OutDirError> {
    let dir = r
        .parent
        .ancestors()
        .find(|a| a.is_dir())
        .unwrap_or(Path::new("/"));
    let probe = dir.join(format!(".ppc-probe-{}-{}", std::process::id(), nonce()));
    match std::fs::create_dir(&probe) {
        Ok(()) => {
            let _ = std::fs::remove_dir(&probe);
            Ok(())
        }
        Err(source) => Err(OutDirError::NotWritable {
            path: r.path.clone(),
            dir: dir.to_path_buf(),
            source,
        }),
    }
}

/// Checks, before any work, that an output *file* named by `flag` (`--stats FILE`, written at
/// the end with [`write_atomic`](crate::write_atomic)) can be written: not an existing
/// directory or special file, its directory exists, and a file can be created there (a probe
/// file, removed at once).
pub fn check_flag_file(flag: &str, path: &Path) -> Result<(), OutDirError> {
    let bad = |message: String| OutDirError::BadFile {
        flag: flag.to_string(),
        path: path.to_path_buf(),
        message,
    };
    let Some(name) = path.file_name() else {
        return Err(bad(
            "is not a file name; give a path such as stats.json".into()
        ));
    };
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => {
            return Err(bad(format!(
                "is a directory; give a file path such as {}",
                path.join("stats.json").display()
            )));
        }
        Ok(m) if !m.is_file() => {
            return Err(bad(
                "exists and is not a regular file (a FIFO, a device, a socket?); give a file path"
                    .into(),
            ));
        }
        _ => {}
    }
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(bad(format!(
            "its directory {} does not exist (or is not a directory); create it, or choose another path",
            dir.display()
        )));
    }
    let mut probe = OsString::from(".");
    probe.push(name);
    probe.push(format!(".ppc-probe-{}-{}", std::process::id(), nonce()));
    let probe = dir.join(probe);
    match std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)
    {
        Ok(_) => {
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => Err(bad(format!(
            "cannot be written: creating a file in {} fails ({e}); choose a path on a writable file system",
            dir.display()
        ))),
    }
}

/// The roles of the hidden siblings of a target, `.<name>.ppc-<role>-<pid>-<nonce>`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Role {
    /// Being written, or (after an exchange) the previous output of ours: removed.
    Staging,
    /// The target's content between two renames: restored if the target is missing,
    /// otherwise removed if ours, moved aside if foreign.
    Old,
    /// Being deleted: removed.
    Trash,
}

impl Role {
    fn tag(self) -> &'static str {
        match self {
            Role::Staging => "staging",
            Role::Old => "old",
            Role::Trash => "trash",
        }
    }
}

/// `<parent>/.<name>.ppc-<role>-<pid>-<nonce>`.
pub(crate) fn sibling(r: &Resolved, role: Role, pid: u32, nonce: &str) -> PathBuf {
    let mut s = OsString::from(".");
    s.push(&r.name);
    s.push(format!(".ppc-{}-{pid}-{nonce}", role.tag()));
    r.parent.join(s)
}

/// The nonces of the siblings this process created: a sibling with this process's pid and
/// another nonce was left by an earlier process that had the same pid (pids are reused, and
/// in containers the same small pids come back at every start).
static CREATED: Mutex<BTreeSet<String>> = Mutex::new(BTreeSet::new());

/// A new sibling name of this process, `<parent>/.<name>.ppc-<role>-<our pid>-<fresh nonce>`.
pub(crate) fn fresh_sibling(r: &Resolved, role: Role) -> PathBuf {
    let n = nonce();
    CREATED
        .lock()
        .unwrap_or_else(|e| e.into_inner())
        .insert(n.clone());
    sibling(r, role, std::process::id(), &n)
}

/// A hidden sibling found on disk.
#[derive(Debug, Clone)]
pub(crate) struct Leftover {
    pub path: PathBuf,
    pub role: Role,
    pub pid: u32,
    pub nonce: String,
}

impl Leftover {
    /// Whether the process that created it may still be using it: its pid exists, and if
    /// that pid is ours, this process created it.
    fn is_live(&self) -> bool {
        if self.pid == std::process::id() {
            CREATED
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .contains(&self.nonce)
        } else {
            pid_alive(self.pid)
        }
    }
}

/// Parses `.<name>.ppc-<role>-<pid>-<nonce>` (pid: 1 to 10 digits; nonce: 16 lower-case hex
/// digits).
fn parse_sibling(entry: &OsStr, name: &OsStr) -> Option<(Role, u32, String)> {
    let mut prefix = b".".to_vec();
    prefix.extend_from_slice(name.as_bytes());
    prefix.extend_from_slice(b".ppc-");
    let rest = std::str::from_utf8(entry.as_bytes().strip_prefix(prefix.as_slice())?).ok()?;
    let (tag, rest) = rest.split_once('-')?;
    let role = [Role::Staging, Role::Old, Role::Trash]
        .into_iter()
        .find(|r| r.tag() == tag)?;
    let (pid, nonce) = rest.split_once('-')?;
    let hex = |b: u8| b.is_ascii_digit() || (b'a'..=b'f').contains(&b);
    if pid.is_empty()
        || pid.len() > 10
        || !pid.bytes().all(|b| b.is_ascii_digit())
        || nonce.len() != 16
        || !nonce.bytes().all(hex)
    {
        return None;
    }
    Some((role, pid.parse().ok()?, nonce.to_string()))
}

/// The hidden sibling directories of the target, sorted by name.
pub(crate) fn leftovers(r: &Resolved) -> Result<Vec<Leftover>, OutDirError> {
    let entries = match std::fs::read_dir(&r.parent) {
        Ok(e) => e,
        Err(e) if e.kind() == io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(OutDirError::io("listing", &r.parent, e)),
    };
    let mut found = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| OutDirError::io("listing", &r.parent, e))?;
        let Some((role, pid, nonce)) = parse_sibling(&entry.file_name(), &r.name) else {
            continue;
        };
        if entry.file_type().is_ok_and(|t| t.is_dir()) {
            found.push(Leftover {
                path: entry.path(),
                role,
                pid,
                nonce,
            });
        }
    }
    found.sort_by(|a, b| a.path.cmp(&b.path));
    Ok(found)
}

/// Whether `dir` is empty or holds a marker that parses.
pub(crate) fn empty_or_marked(dir: &Path) -> bool {
    match std::fs::read_dir(dir) {
        Ok(mut d) => d.next().is_none() || read_marker(dir).is_ok(),
        Err(_) => false,
    }
}

/// Whether a staging leftover is ours: empty, marked, or holding only the temporary file of
/// its first marker (killed while writing it).
fn staging_is_ours(dir: &Path) -> bool {
    if empty_or_marked(dir) {
        return true;
    }
    let tmp_prefix = format!(".{MARKER_FILE}.");
    std::fs::read_dir(dir).is_ok_and(|d| {
        d.flatten().all(|e| {
            let n = e.file_name();
            let n = n.to_string_lossy();
            n.starts_with(&tmp_prefix) && n.ends_with(".tmp")
        })
    })
}

/// Deletes a directory of ours: renamed to a `trash` sibling first (atomic), so that a kill
/// in the middle of the deletion leaves something the next cleanup recognises.
pub(crate) fn discard(r: &Resolved, dir: &Path) -> io::Result<()> {
    let trash = fresh_sibling(r, Role::Trash);
    rename_noreplace(dir, &trash)?;
    std::fs::remove_dir_all(&trash)
}

/// Moves `dir` (foreign content) to the first free `<parent>/<name>.replaced-<N>`, N >= 1.
pub(crate) fn move_aside(r: &Resolved, dir: &Path) -> io::Result<PathBuf> {
    for n in 1..=100_000u32 {
        let mut s = r.name.clone();
        s.push(format!(".replaced-{n}"));
        let to = r.parent.join(s);
        match rename_noreplace(dir, &to) {
            Ok(()) => {
                sync_dir(&r.parent)?;
                return Ok(to);
            }
            Err(e)
                if matches!(
                    e.kind(),
                    io::ErrorKind::AlreadyExists | io::ErrorKind::DirectoryNotEmpty
                ) => {}
            Err(e) => return Err(e),
        }
    }
    Err(io::Error::new(
        io::ErrorKind::AlreadyExists,
        "100000 `.replaced-N` siblings already exist; remove some",
    ))
}

/// Repairs what killed processes (whose pid no longer exists) left beside `target`, and
/// returns one sentence per thing done, for the user:
///
/// 1. if the target is missing and an `old` sibling exists, it is renamed back into place
///    first (a kill between the two renames of the fallback publish);
/// 2. `trash` siblings are deleted;
/// 3. `staging` siblings are deleted if ours (empty, marked, or holding only a marker's
///    temporary file), otherwise left alone with a note;
/// 4. other `old` siblings are deleted if ours (empty or marked), otherwise (the foreign
///    content of a forced publish) moved aside to `<name>.replaced-<N>`, never deleted.
///
/// Siblings of live processes are left alone: a concurrent run is not disturbed. A sibling
/// with this process's pid that this process did not create is from an earlier process that
/// had the same pid, and is stale.
/// [`Staging::begin`](crate::Staging::begin) calls it; a reader may call it before reading
/// a target that a killed run may have left missing.
pub fn recover(target: &Path) -> Result<Vec<String>, OutDirError> {
    recover_resolved(&resolve(target)?)
}

/// [`recover`] of a resolved target.
pub(crate) fn recover_resolved(r: &Resolved) -> Result<Vec<String>, OutDirError> {
    let mut notes = Vec::new();
    let dead: Vec<Leftover> = leftovers(r)?.into_iter().filter(|l| !l.is_live()).collect();
    if dead.is_empty() {
        return Ok(notes);
    }
    let mut restored = None;
    if matches!(std::fs::symlink_metadata(&r.path), Err(e) if e.kind() == io::ErrorKind::NotFound)
        && let Some(old) = dead.iter().find(|l| l.role == Role::Old)
    {
        match rename_noreplace(&old.path, &r.path).and_then(|()| sync_dir(&r.parent)) {
            Ok(()) => {
                notes.push(format!(
                    "restored {} from {}, left by an interrupted publish (process {})",
                    r.path.display(),
                    old.path.display(),
                    old.pid
                ));
                restored = Some(old.path.clone());
                failpoint(RECOVER_AFTER_RESTORE);
            }
            // Another process recovering at the same time did it.
            Err(e) if e.kind() == io::ErrorKind::NotFound => restored = Some(old.path.clone()),
            Err(e) => {
                return Err(OutDirError::io(
                    "restoring an interrupted output into",
                    &r.path,
                    e,
                ));
            }
        }
    }
    for l in dead {
        if restored.as_ref() == Some(&l.path) {
            continue;
        }
        let ours = match l.role {
            Role::Trash => true,
            Role::Staging => staging_is_ours(&l.path),
            Role::Old => empty_or_marked(&l.path),
        };
        if ours {
            let removed = if l.role == Role::Trash {
                std::fs::remove_dir_all(&l.path)
            } else {
                discard(r, &l.path)
            };
            if let Err(e) = removed
                && e.kind() != io::ErrorKind::NotFound
            {
                notes.push(format!(
                    "could not remove {}, left by an interrupted run (process {}): {e}; remove it by hand",
                    l.path.display(),
                    l.pid
                ));
            }
        } else if l.role == Role::Old {
            let to = match move_aside(r, &l.path) {
                Ok(to) => to,
                Err(e) if e.kind() == io::ErrorKind::NotFound => continue,
                Err(e) => {
                    return Err(OutDirError::io(
                        "moving aside the previous content left by an interrupted run in",
                        &l.path,
                        e,
                    ));
                }
            };
            notes.push(format!(
                "moved the previous content of {}, left hidden by an interrupted run (process {}), to {}",
                r.path.display(),
                l.pid,
                to.display()
            ));
        } else {
            notes.push(format!(
                "left {} alone: it is named like a ppc staging directory but does not hold one",
                l.path.display()
            ));
        }
    }
    Ok(notes)
}
