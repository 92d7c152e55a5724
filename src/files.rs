//! The files flexsa writes: file names made from study names, the up-front check that a path
//! can be written, atomic replacement, and the lock that keeps two runs apart.
//!
//! Every file (report, design CSV, export) is written to a temporary file in the target's
//! directory (`.flexsa-tmp-*`), flushed, fsynced and renamed over the target, then the
//! directory is fsynced: a reader sees the old file or the new one, never a mix, and a failed
//! write (full disk, I/O error) leaves the previous file as it was.

use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter, Read, Seek, Write};
use std::path::{Path, PathBuf};

/// Longest file stem made from a study name, in characters.
pub const MAX_STEM: usize = 100;

/// The file stem a study name gives, by this rule: every character other than an ASCII letter,
/// digit, `-`, `_` or `.` becomes `_`; a leading `.` becomes `_` (no hidden files, no `..`);
/// the result is cut at [`MAX_STEM`] characters; an empty name gives `study`. The result is
/// always a plain file name in the working directory, never a path: `"../escaped"` gives
/// `_._escaped`, `"/etc/x"` gives `_etc_x`.
pub fn safe_file_stem(name: &str) -> String {
    let mut stem: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                c
            } else {
                '_'
            }
        })
        .take(MAX_STEM)
        .collect();
    if stem.starts_with('.') {
        stem.replace_range(0..1, "_");
    }
    if stem.is_empty() {
        stem.push_str("study");
    }
    stem
}

/// The directory a file path lives in (`.` for a bare file name).
pub fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// A path that cannot be written, found before any work starts (exit code 2).
#[derive(Debug, Clone, thiserror::Error)]
#[error("{option} {path}: {reason}")]
pub struct PathError {
    /// The option or setting that chose the path (`-o`, `--store`, the default name).
    pub option: String,
    pub path: String,
    pub reason: String,
}

/// Most bytes read from a study file (16 MiB; the shipped ones are about 2 KiB).
pub const MAX_STUDY_BYTES: u64 = 16 << 20;

/// Most bytes read from a JSON report (256 MiB; a report of N = 65536 is a few MiB).
pub const MAX_REPORT_BYTES: u64 = 256 << 20;

/// Most bytes per row read from an outputs CSV (`flexsa analyze --outputs`, one row per
/// design and a header): 4 KiB, room for some 200 outputs in full precision.
pub const MAX_OUTPUTS_CSV_ROW_BYTES: u64 = 4 << 10;

/// An input opened for reading at most `limit` bytes: a read past the limit fails with an error
/// that names it (so `/dev/zero` or an endless FIFO ends at the limit, not in memory); a
/// directory is refused at once.
pub fn open_limited(path: &Path, limit: u64) -> io::Result<impl Read> {
    if path.is_dir() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "is a directory, not a file",
        ));
    }
    let file = File::open(path)?;
    Ok(Limited {
        inner: file.take(limit + 1),
        limit,
        read: 0,
    })
}

/// [`open_limited`] read whole as UTF-8 text.
pub fn read_limited(path: &Path, limit: u64) -> io::Result<String> {
    let mut text = String::new();
    open_limited(path, limit)?.read_to_string(&mut text)?;
    Ok(text)
}

struct Limited<R> {
    inner: R,
    limit: u64,
    read: u64,
}

impl<R: Read> Read for Limited<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.read += n as u64;
        if self.read > self.limit {
            return Err(io::Error::new(
                io::ErrorKind::InvalidData,
                format!(
                    "larger than {} bytes, the most flexsa reads for this input",
                    self.limit
                ),
            ));
        }
        Ok(n)
    }
}

/// The output path that means standard output: `-o -` of `flexsa sample` and `flexsa export`
/// (the commands whose output is one stream); elsewhere it is refused.
pub fn is_stdout(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// Writes an output to standard output for `-` ([`is_stdout`]), else atomically
/// ([`write_atomic`]).
pub fn write_output(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> io::Result<()> {
    if is_stdout(path) {
        let mut out = BufWriter::new(io::stdout().lock());
        write(&mut out)?;
        return out.flush();
    }
    write_atomic(path, write)
}

/// The file a write to `path` replaces: `path` itself, or, where `path` is a symbolic link
/// (to a file that exists or not), the file the chain of links names; the links are kept and
/// the file they name is replaced. None when the links loop (more than 40).
pub fn write_target(path: &Path) -> Option<PathBuf> {
    let mut target = path.to_path_buf();
    for _ in 0..40 {
        match std::fs::symlink_metadata(&target) {
            Ok(m) if m.file_type().is_symlink() => {
                let link = std::fs::read_link(&target).ok()?;
                target = parent_dir(&target).join(link);
            }
            _ => return Some(target),
        }
    }
    None
}

/// What an existing path is, when flexsa may not replace it: everything but a regular file.
fn special_kind(meta: &std::fs::Metadata) -> Option<&'static str> {
    let kind = meta.file_type();
    if kind.is_file() {
        return None;
    }
    if kind.is_dir() {
        return Some("a directory");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if kind.is_fifo() {
            return Some("a FIFO (named pipe)");
        }
        if kind.is_socket() {
            return Some("a socket");
        }
        if kind.is_block_device() || kind.is_char_device() {
            return Some("a device");
        }
    }
    Some("not a regular file")
}

/// Checks that `path` can be (re)written by [`write_atomic`] or opened as a store: a missing
/// file or a regular file, or a symbolic link to one (the file it names is replaced, the link
/// kept); never a directory, device, FIFO or socket, which flexsa refuses to replace. Its
/// directory must exist and take a new file (one is created and removed). `existing_rw` also
/// checks that an existing file opens for reading and writing (the store is updated in place).
pub fn check_writable(path: &Path, option: &str, existing_rw: bool) -> Result<(), PathError> {
    let fail = |reason: String| PathError {
        option: option.to_string(),
        path: path.display().to_string(),
        reason,
    };
    if is_stdout(path) {
        return Err(fail(
            "standard output takes one stream: only `flexsa sample` and `flexsa export` write to it; give a file path".into(),
        ));
    }
    let target = write_target(path)
        .ok_or_else(|| fail("is a loop of symbolic links; give a file path".into()))?;
    if let Ok(meta) = std::fs::metadata(&target) {
        if let Some(kind) = special_kind(&meta) {
            let named = if target == path {
                String::new()
            } else {
                format!(" (the symbolic link names {})", target.display())
            };
            return Err(fail(format!(
                "is {kind}{named}; flexsa writes only regular files and replaces nothing else: give a file path"
            )));
        }
    }
    let dir = parent_dir(&target);
    if !dir.exists() {
        return Err(fail(format!(
            "the directory {} does not exist; create it first",
            dir.display()
        )));
    }
    if !dir.is_dir() {
        return Err(fail(format!("{} is not a directory", dir.display())));
    }
    tempfile::Builder::new()
        .prefix(".flexsa-check-")
        .tempfile_in(dir)
        .map_err(|e| fail(format!("cannot create a file in {}: {e}", dir.display())))?;
    if existing_rw && target.exists() {
        OpenOptions::new()
            .read(true)
            .write(true)
            .open(&target)
            .map_err(|e| fail(format!("cannot open it for reading and writing: {e}")))?;
    }
    Ok(())
}

/// Writes `path` atomically: `write` fills a temporary file in the same directory, which is
/// flushed, fsynced and renamed over `path` (the directory is fsynced after). On any error the
/// temporary file is removed and `path` is untouched. A new file gets mode 0644, a replaced
/// one keeps its mode. A symbolic link is followed ([`write_target`]): the file it names is
/// replaced and the link kept. Anything but a regular file is refused, not replaced.
pub fn write_atomic(
    path: &Path,
    write: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> io::Result<()> {
    let refused = |why: String| io::Error::new(io::ErrorKind::InvalidInput, why);
    let path = &write_target(path)
        .ok_or_else(|| refused(format!("{}: a loop of symbolic links", path.display())))?;
    if let Some(kind) = std::fs::metadata(path).ok().as_ref().and_then(special_kind) {
        return Err(refused(format!(
            "{} is {kind}; flexsa replaces only regular files",
            path.display()
        )));
    }
    let dir = parent_dir(path);
    let mut tmp = tempfile::Builder::new()
        .prefix(".flexsa-tmp-")
        .tempfile_in(dir)?;
    {
        let mut w = BufWriter::new(tmp.as_file_mut());
        write(&mut w)?;
        w.flush()?;
    }
    let permissions = match std::fs::metadata(path) {
        Ok(m) => m.permissions(),
        Err(_) => default_permissions(tmp.as_file())?,
    };
    tmp.as_file().set_permissions(permissions)?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    if let Ok(d) = File::open(dir) {
        // Makes the rename durable; not every platform can fsync a directory.
        let _ = d.sync_all();
    }
    Ok(())
}

/// [`write_atomic`] of a whole string.
pub fn write_string_atomic(path: &Path, text: &str) -> io::Result<()> {
    write_atomic(path, |w| w.write_all(text.as_bytes()))
}

#[cfg(unix)]
fn default_permissions(_: &File) -> io::Result<std::fs::Permissions> {
    use std::os::unix::fs::PermissionsExt;
    Ok(std::fs::Permissions::from_mode(0o644))
}

#[cfg(not(unix))]
fn default_permissions(f: &File) -> io::Result<std::fs::Permissions> {
    Ok(f.metadata()?.permissions())
}

/// Why a lock could not be taken.
#[derive(Debug, thiserror::Error)]
pub enum LockError {
    #[error("{target} is in use by another flexsa process{}; wait for it to finish, or choose another path (lock file {lock})", pid.as_ref().map(|p| format!(" (pid {p})")).unwrap_or_default())]
    Busy {
        target: String,
        lock: String,
        pid: Option<String>,
    },
    #[error("cannot lock {target} (lock file {lock}): {source}")]
    Io {
        target: String,
        lock: String,
        #[source]
        source: io::Error,
    },
}

/// An exclusive advisory lock (`flock`) on `.<file name>.lock` beside a target file, held
/// until dropped (or the process ends, however it ends). The lock file holds the holder's
/// pid. It is removed when the lock is dropped, while still held; so that two processes
/// never hold "the" lock at once through two files, [`FileLock::acquire`] keeps a lock only
/// once the path still names the file it locked (one removed in between is opened again).
/// A process killed while holding it leaves the file, unlocked, for the next run to take.
#[derive(Debug)]
pub struct FileLock {
    file: File,
    path: PathBuf,
}

impl Drop for FileLock {
    fn drop(&mut self) {
        // Removed before the descriptor (and with it the lock) is closed: see the type's docs.
        if names_file(&self.path, &self.file) == Some(true) {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// Whether `path` names the open `file` (not one made after it was removed); `None` where
/// the platform has no inode numbers to tell (the lock file is then never removed).
#[cfg(unix)]
fn names_file(path: &Path, file: &File) -> Option<bool> {
    use std::os::unix::fs::MetadataExt;
    Some(match (std::fs::metadata(path), file.metadata()) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    })
}

#[cfg(not(unix))]
fn names_file(_: &Path, _: &File) -> Option<bool> {
    None
}

impl FileLock {
    /// The lock file of `target`.
    pub fn lock_path(target: &Path) -> PathBuf {
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "flexsa".into());
        parent_dir(target).join(format!(".{name}.lock"))
    }

    /// Takes the lock of `target` without waiting: `Busy` when another process holds it.
    pub fn acquire(target: &Path) -> Result<FileLock, LockError> {
        let path = Self::lock_path(target);
        let io_err = |source| LockError::Io {
            target: target.display().to_string(),
            lock: path.display().to_string(),
            source,
        };
        // A holder removes the file as it lets go: a file locked just after that is no longer
        // the lock file, so try again on the path (a few times: each retry means a holder
        // finished in between).
        for _ in 0..100 {
            let file = OpenOptions::new()
                .read(true)
                .write(true)
                .create(true)
                .truncate(false)
                .open(&path)
                .map_err(io_err)?;
            match file.try_lock() {
                Ok(()) => {
                    if names_file(&path, &file) == Some(false) {
                        continue; // dropping `file` lets go of the stale lock
                    }
                    let mut lock = FileLock {
                        file,
                        path: path.clone(),
                    };
                    lock.file.set_len(0).map_err(io_err)?;
                    lock.file.rewind().map_err(io_err)?;
                    write!(lock.file, "{}", std::process::id()).map_err(io_err)?;
                    return Ok(lock);
                }
                Err(std::fs::TryLockError::WouldBlock) => {
                    let mut file = file;
                    let mut pid = String::new();
                    let _ = file.read_to_string(&mut pid);
                    let pid = pid.trim();
                    return Err(LockError::Busy {
                        target: target.display().to_string(),
                        lock: path.display().to_string(),
                        pid: (!pid.is_empty()).then(|| pid.to_string()),
                    });
                }
                Err(std::fs::TryLockError::Error(e)) => return Err(io_err(e)),
            }
        }
        Err(io_err(std::io::Error::other(
            "the lock file kept being replaced while it was taken",
        )))
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Who holds the lock of `target` now: the pid its lock file names (`"unknown"` if it
    /// names none), or `None` when no process holds it. Changes nothing.
    pub fn holder(target: &Path) -> Option<String> {
        let mut file = File::open(Self::lock_path(target)).ok()?;
        match file.try_lock_shared() {
            Ok(()) => None,
            Err(_) => {
                let mut pid = String::new();
                let _ = file.read_to_string(&mut pid);
                let pid = pid.trim();
                Some(if pid.is_empty() {
                    "unknown".into()
                } else {
                    pid.to_string()
                })
            }
        }
    }
}
