//! The small file I/O every ieve crate shares, so that each rule lives in one place:
//!
//! - [`write_atomic`]: a whole file or nothing — a temporary file in the same folder, fsynced,
//!   renamed over the target, the folder fsynced.
//! - [`json`]: JSON files read with errors that name the file, the field path
//!   (`spec.levels[1].min_m`, by `serde_path_to_error`) and the line and column; written
//!   atomically.
//! - [`jsonl`]: JSON-lines files, and the append-only log ([`jsonl::AppendLog`]) with its one
//!   torn-line rule: a last line without its newline (an interrupted write) is ignored on read
//!   and cut off before the next append; any other line that does not parse is an error naming
//!   the file and the line.
//! - [`png`]: PNG files, encoded and written atomically ([`png::write`]: RGB8 or 16-bit grey).
//! - [`lock`]: a folder owned by one process at a time ([`lock::FolderLock`], `flock` on a file
//!   naming its holder's pid and host; what it guarantees on NFS is in the module's docs).
//! - [`fnv1a64`]: the stable 64-bit hash of seeds and fingerprints.
//!
//! Every error is an [`Error`]: the path, then what went wrong there (an I/O error prints its
//! cause once, as part of the message, not again as a source).

#![allow(
    clippy::disallowed_methods,
    reason = "ieve-io is where JSON is parsed: the other crates read it through `json` and `jsonl`"
)]

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

pub mod json;
pub mod jsonl;
pub mod lock;
pub mod png;

/// An I/O or format error about one file.
#[derive(Debug, thiserror::Error)]
#[error("{}: {kind}", path.display())]
pub struct Error {
    /// The file (or folder) it is about.
    pub path: PathBuf,
    pub kind: ErrorKind,
}

/// What went wrong with the file.
#[derive(Debug, thiserror::Error)]
pub enum ErrorKind {
    /// An operating-system error (its text is the message, not a separate source, so it prints
    /// once).
    #[error("{0}")]
    Io(std::io::Error),
    /// Text that is not the JSON expected: where (1-based line and column; in a JSON-lines file
    /// the file's line), the field path when known (`upper[1]`), and serde's message.
    #[error("line {line}, column {column}: {}{message}", field.as_deref().map(|f| format!("at `{f}`: ")).unwrap_or_default())]
    Json {
        line: usize,
        column: usize,
        field: Option<String>,
        message: String,
    },
    /// A value that cannot be written as JSON.
    #[error("cannot encode as JSON: {0}")]
    Encode(String),
    /// Pixels that cannot be written as PNG (a slice of the wrong size, an encoder error).
    #[error("cannot encode as PNG: {0}")]
    Png(String),
    /// A line longer than the bound of JSON-lines files.
    #[error("line {line} is longer than {max} bytes")]
    LineTooLong { line: usize, max: u64 },
    /// A device, folder or FIFO where a regular file is needed (e.g. `/dev/full`).
    #[error("not a regular file")]
    NotRegularFile,
    /// A folder's lock ([`lock::FolderLock`]) that another holder has: who (pid and host).
    #[error("held by {0}: one process at a time writes this folder")]
    Locked(String),
}

impl Error {
    pub fn new(path: impl Into<PathBuf>, kind: ErrorKind) -> Error {
        Error {
            path: path.into(),
            kind,
        }
    }

    pub fn io(path: impl Into<PathBuf>, error: std::io::Error) -> Error {
        Error::new(path, ErrorKind::Io(error))
    }

    /// The I/O error, when it is one.
    pub fn as_io(&self) -> Option<&std::io::Error> {
        match &self.kind {
            ErrorKind::Io(e) => Some(e),
            _ => None,
        }
    }

    /// Splits the error into its path and its I/O error, or gives it back when it is none.
    pub fn into_io(self) -> std::result::Result<(PathBuf, std::io::Error), Error> {
        match self.kind {
            ErrorKind::Io(e) => Ok((self.path, e)),
            kind => Err(Error {
                path: self.path,
                kind,
            }),
        }
    }
}

pub type Result<T> = std::result::Result<T, Error>;

/// Reads a whole file, naming it on failure.
pub fn read(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| Error::io(path, e))
}

/// Temporary files of this process (two writers of one path get two temporary files).
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes `bytes` to `path` so that a reader sees the old file or the new one, never a part:
/// creates the parent folder, writes `.NAME.tmpPID-N` in the same folder, fsyncs it, renames it
/// over `path` and fsyncs the folder. On failure the temporary file is removed and the error
/// names `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .ok_or_else(|| {
            Error::io(
                path,
                std::io::Error::new(std::io::ErrorKind::InvalidInput, "no file name"),
            )
        })?;
    let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    let tmp = dir.join(format!(".{name}.tmp{}-{n}", std::process::id()));
    let written = (|| {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    sync_dir(dir).map_err(|e| Error::io(dir, e))
}

/// Fsyncs a folder (so that a rename in it is durable). Filesystems that cannot sync a folder
/// (an `EINVAL`) are let be.
fn sync_dir(dir: &Path) -> std::io::Result<()> {
    match File::open(dir).and_then(|d| d.sync_all()) {
        Err(e)
            if matches!(
                e.kind(),
                std::io::ErrorKind::InvalidInput | std::io::ErrorKind::Unsupported
            ) =>
        {
            Ok(())
        }
        other => other,
    }
}

/// FNV-1a, 64 bits (offset basis `0xcbf29ce484222325`, prime `0x100000001b3`): stable seeds
/// and fingerprints (std's hashers may change between Rust releases).
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x100_0000_01b3)
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A fresh, empty folder for one test.
    pub(crate) fn temp_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("ieve-io-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn fnv1a64_matches_the_reference_vectors() {
        assert_eq!(fnv1a64(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a64(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn write_atomic_creates_the_folder_replaces_the_file_and_leaves_no_temp_file() {
        let d = temp_dir("atomic");
        let p = d.join("a/b/x.bin");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        let names: Vec<_> = std::fs::read_dir(p.parent().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, ["x.bin"]);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn write_atomic_errors_name_the_path_and_print_the_cause_once() {
        let d = temp_dir("atomic-err");
        // A folder where the file should go: the rename fails.
        let p = d.join("taken");
        std::fs::create_dir_all(p.join("inside")).unwrap();
        let e = write_atomic(&p, b"x").unwrap_err();
        let text = e.to_string();
        assert!(text.starts_with(&p.display().to_string()), "{text}");
        assert!(e.as_io().is_some(), "{e:?}");
        assert!(std::error::Error::source(&e).is_none());
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1, "temp file left");
        let _ = std::fs::remove_dir_all(&d);
    }
}
