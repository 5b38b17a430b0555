//! File-system primitives: atomic file writes, fsync of trees, no-replace renames, atomic
//! exchanges, free space, process liveness.

use std::hash::{BuildHasher as _, Hasher as _};
use std::io::{self, Write as _};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// A fresh 16-hex-digit nonce: OS-seeded hashing of a process-wide counter and the time.
pub(crate) fn nonce() -> String {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u64(COUNTER.fetch_add(1, Ordering::Relaxed));
    h.write_u32(std::process::id());
    if let Ok(t) = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH) {
        h.write_u128(t.as_nanos());
    }
    format!("{:016x}", h.finish())
}

/// The directory holding `path` (`.` for a bare file name).
fn parent_of(path: &Path) -> &Path {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// Writes `bytes` to `path` atomically: a temporary file `.<name>.<pid>.<nonce>.tmp.<ext>` in
/// the same directory, written and fsynced, renamed over `path`, then the directory fsynced. A
/// reader sees the old file or the whole new one, never a part. On error the temporary file is
/// removed; a kill can leave it behind, so write inside a [`crate::Staging`] directory, which is
/// removed as a whole.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    write_atomic_with(path, |tmp| {
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(tmp)?;
        f.write_all(bytes)
    })
}

/// [`write_atomic`] for a writer that needs a path (an image encoder, say): `write` creates and
/// fills the temporary file it is given (its name keeps `path`'s extension, which some
/// encoders read), which is then fsynced and renamed over `path`. The single implementation
/// of atomic file writes in the workspace.
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&Path) -> io::Result<()>,
) -> io::Result<()> {
    let dir = parent_of(path);
    let name = path.file_name().ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("{}: not a file name", path.display()),
        )
    })?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".{}.{}.tmp", std::process::id(), nonce()));
    if let Some(ext) = path.extension() {
        tmp_name.push(".");
        tmp_name.push(ext);
    }
    let tmp = dir.join(tmp_name);
    let result = (|| {
        write(&tmp)?;
        std::fs::File::open(&tmp)?.sync_all()?;
        std::fs::rename(&tmp, path)?;
        sync_dir(dir)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// fsyncs a directory (its entries: names created, renamed or removed in it).
pub(crate) fn sync_dir(dir: &Path) -> io::Result<()> {
    std::fs::File::open(dir)?.sync_all()
}

/// fsyncs every regular file and directory under `root` (not following symbolic links),
/// children before their directory. Returns the path that failed with the error.
pub(crate) fn sync_tree(root: &Path) -> Result<(), (PathBuf, io::Error)> {
    let entries = std::fs::read_dir(root).map_err(|e| (root.to_path_buf(), e))?;
    for entry in entries {
        let entry = entry.map_err(|e| (root.to_path_buf(), e))?;
        let path = entry.path();
        let ft = entry.file_type().map_err(|e| (path.clone(), e))?;
        if ft.is_dir() {
            sync_tree(&path)?;
        } else if ft.is_file() {
            std::fs::File::open(&path)
                .and_then(|f| f.sync_all())
                .map_err(|e| (path.clone(), e))?;
        }
    }
    sync_dir(root).map_err(|e| (root.to_path_buf(), e))
}

/// Whether an error from `renameat2` means "this flag is not supported here".
#[cfg(target_os = "linux")]
fn unsupported(e: rustix::io::Errno) -> bool {
    use rustix::io::Errno;
    e == Errno::INVAL || e == Errno::NOSYS || e == Errno::OPNOTSUPP
}

/// Renames `from` to `to`, failing with `AlreadyExists` (or `DirectoryNotEmpty`) if `to`
/// exists. Uses `renameat2(RENAME_NOREPLACE)`; where the file system does not support it,
/// checks then renames, which for directories still refuses a non-empty `to` (POSIX) but may
/// replace an empty directory that appeared in between.
pub(crate) fn rename_noreplace(from: &Path, to: &Path) -> io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use rustix::fs::{CWD, RenameFlags, renameat_with};
        match renameat_with(CWD, from, CWD, to, RenameFlags::NOREPLACE) {
            Ok(()) => return Ok(()),
            Err(e) if unsupported(e) => {}
            Err(e) => return Err(e.into()),
        }
    }
    if std::fs::symlink_metadata(to).is_ok() {
        return Err(io::Error::new(
            io::ErrorKind::AlreadyExists,
            format!("{} exists", to.display()),
        ));
    }
    std::fs::rename(from, to)
}

/// Exchanges `a` and `b` atomically (`renameat2(RENAME_EXCHANGE)`). `Ok(false)`: the file
/// system (or the OS) does not support it; nothing was changed.
pub(crate) fn exchange(a: &Path, b: &Path) -> io::Result<bool> {
    #[cfg(target_os = "linux")]
    {
        use rustix::fs::{CWD, RenameFlags, renameat_with};
        match renameat_with(CWD, a, CWD, b, RenameFlags::EXCHANGE) {
            Ok(()) => Ok(true),
            Err(e) if unsupported(e) => Ok(false),
            Err(e) => Err(e.into()),
        }
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = (a, b);
        Ok(false)
    }
}

/// Whether process `pid` exists (`kill(pid, 0)`, the same answer as `/proc/<pid>` on Linux,
/// and portable). A zombie counts as alive; a process of another user (`EPERM`) too; any
/// doubt answers "alive", which only delays a cleanup.
pub(crate) fn pid_alive(pid: u32) -> bool {
    let Ok(raw) = i32::try_from(pid) else {
        return false;
    };
    let Some(pid) = rustix::process::Pid::from_raw(raw) else {
        return false;
    };
    !matches!(
        rustix::process::test_kill_process(pid),
        Err(rustix::io::Errno::SRCH)
    )
}

/// Bytes available to unprivileged users on the file system that holds `path`, or would hold
/// it: `statvfs` (`f_bavail * f_frsize`) of its nearest existing ancestor (relative paths are
/// taken from the current directory).
pub fn available_bytes(path: &Path) -> io::Result<u64> {
    let abs = if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir()?.join(path)
    };
    let existing = abs
        .ancestors()
        .find(|a| std::fs::metadata(a).is_ok())
        .unwrap_or(Path::new("/"));
    let st = rustix::fs::statvfs(existing)?;
    Ok(st.f_bavail.saturating_mul(st.f_frsize))
}

/// Reads `path` whole if it is a regular file of at most `limit` bytes; anything else is an
/// `InvalidData` error that says what it is. Opened without blocking (a FIFO would block a
/// plain `open` until a writer appears) and without following a symbolic link at the end of
/// the path (an output of ours holds none), then checked on the open descriptor (no race
/// between the check and the read). The one reader of the files a command trusts from an
/// earlier output: the marker, a shard's files.
pub fn read_regular(path: &Path, limit: u64) -> io::Result<Vec<u8>> {
    use rustix::fs::{Mode, OFlags};
    use std::io::Read as _;
    let flags = OFlags::RDONLY | OFlags::NONBLOCK | OFlags::NOFOLLOW | OFlags::CLOEXEC;
    let fd = match rustix::fs::open(path, flags, Mode::empty()) {
        Ok(fd) => fd,
        Err(rustix::io::Errno::LOOP) => {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                "is a symbolic link, not a regular file",
            ));
        }
        Err(e) => return Err(e.into()),
    };
    let file = std::fs::File::from(fd);
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidData,
            format!("is a {}, not a regular file", file_kind(meta.file_type())),
        ));
    }
    let too_large = || {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!("is larger than {limit} bytes"),
        )
    };
    if meta.len() > limit {
        return Err(too_large());
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(limit + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit {
        return Err(too_large());
    }
    Ok(bytes)
}

/// What a file type is, in words.
fn file_kind(ft: std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt as _;
    if ft.is_dir() {
        "directory"
    } else if ft.is_fifo() {
        "FIFO"
    } else if ft.is_socket() {
        "socket"
    } else if ft.is_char_device() {
        "character device"
    } else if ft.is_block_device() {
        "block device"
    } else {
        "special file"
    }
}
