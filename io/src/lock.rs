//! An advisory lock on a folder, so that one process at a time writes it (a benchmark's run
//! folder): [`FolderLock::acquire`] takes `flock(LOCK_EX | LOCK_NB)` on `<dir>/`[`LOCK_FILE`]
//! and writes the holder ([`Holder`]: pid, host, start time) into it, so that a second process
//! is refused naming them ([`ErrorKind::Locked`]). Dropping the lock removes the file, then
//! releases the lock.
//!
//! What it guarantees:
//! - **One machine**: at most one holder of a folder at a time among all processes, and among
//!   the threads of one process (a registry of the folders this process holds refuses a second
//!   acquisition). The kernel releases the lock when its process ends in any way (exit, panic,
//!   `kill -9`, the OOM killer): a killed run leaves its file, naming it, but no lock, and the
//!   next run takes the file over.
//! - **NFS** (the shared folders Slurm jobs write): Linux's NFS client emulates `flock` with a
//!   whole-file POSIX (`fcntl`) lock that the server holds (NLM with NFSv3, NFSv4's own
//!   locking), so processes on two nodes exclude each other as two on one node do. A process
//!   killed on a node that stays up is released by that node's kernel at once; a node that
//!   crashes or is cut off keeps the lock until the server reclaims it (NFSv4: when the
//!   client's lease expires, 90 s by default; NFSv3: when its lock manager learns of the
//!   reboot). A mount with `nolock`, or `local_lock=flock` / `all`, keeps locks on each node:
//!   there the lock guards one node's processes only. A POSIX lock is dropped when its process
//!   closes *any* descriptor of the file, so the holder never opens the file a second time.
//! - **Advisory**: it stops other `ieve` processes, not `rm` or an editor.
//! - A file system that refuses locks (`ENOLCK`: an NFS server whose lock manager cannot be
//!   reached; `EOPNOTSUPP`) is an error saying so: a run does not go on unguarded.
//!
//! A file that another holder replaced between our `open` and our `flock` (it released and
//! removed it) is detected by comparing the locked descriptor's inode with the path's, and
//! the acquisition starts over on the new file.

use std::collections::BTreeSet;
use std::fs::{File, OpenOptions};
use std::os::unix::fs::{FileExt, MetadataExt};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use rustix::fs::{FlockOperation, flock};
use rustix::io::Errno;
use serde::{Deserialize, Serialize};

use crate::{Error, ErrorKind, Result};

/// The lock's file in a locked folder.
pub const LOCK_FILE: &str = "run.lock";

/// Tries at taking a lock whose file keeps being replaced before giving up.
const MAX_ATTEMPTS: usize = 100;

/// How long a refused process waits for the holder to write its line, in milliseconds.
const HOLDER_WAIT_MS: u64 = 1000;

/// The folders this process holds (canonical paths).
static HELD: Mutex<BTreeSet<PathBuf>> = Mutex::new(BTreeSet::new());

fn held() -> std::sync::MutexGuard<'static, BTreeSet<PathBuf>> {
    HELD.lock().unwrap_or_else(|p| p.into_inner())
}

/// Who holds a lock: what its file says.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Holder {
    pub pid: u32,
    /// The host name (`uname -n`).
    pub host: String,
    /// When it took the lock, seconds since the Unix epoch.
    pub started_unix_secs: u64,
}

fn unix_secs() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
}

impl Holder {
    /// This process.
    pub fn me() -> Holder {
        Holder {
            pid: std::process::id(),
            host: rustix::system::uname()
                .nodename()
                .to_string_lossy()
                .into_owned(),
            started_unix_secs: unix_secs(),
        }
    }
}

impl std::fmt::Display for Holder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "pid {} on host {} (since {} s after the Unix epoch, {} s ago)",
            self.pid,
            self.host,
            self.started_unix_secs,
            unix_secs().saturating_sub(self.started_unix_secs)
        )
    }
}

/// An exclusive lock on a folder, held until dropped (see the module docs).
#[derive(Debug)]
pub struct FolderLock {
    path: PathBuf,
    /// The folder, canonical (this process's registry).
    key: PathBuf,
    /// Declared last: closed after `drop` removed the file, which releases the lock.
    _file: File,
}

impl FolderLock {
    /// Takes the lock of the existing folder `dir`, or fails at once: with
    /// [`ErrorKind::Locked`] naming the holder when another process (or this one) holds it.
    pub fn acquire(dir: &Path) -> Result<FolderLock> {
        let path = dir.join(LOCK_FILE);
        let key = std::fs::canonicalize(dir).map_err(|e| Error::io(dir, e))?;
        if !held().insert(key.clone()) {
            return Err(Error::new(
                &path,
                ErrorKind::Locked(format!("this process (pid {})", std::process::id())),
            ));
        }
        match take(&path) {
            Ok(file) => Ok(FolderLock {
                path,
                key,
                _file: file,
            }),
            Err(e) => {
                held().remove(&key);
                Err(e)
            }
        }
    }

    /// The lock's file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for FolderLock {
    fn drop(&mut self) {
        // Removed while still locked: a process that opened it and waits sees another inode
        // at the path once it gets the lock, and starts over.
        let _ = std::fs::remove_file(&self.path);
        held().remove(&self.key);
    }
}

/// Opens, locks and fills in the lock file `path`.
fn take(path: &Path) -> Result<File> {
    for _ in 0..MAX_ATTEMPTS {
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)
            .map_err(|e| Error::io(path, e))?;
        match flock(&file, FlockOperation::NonBlockingLockExclusive) {
            Ok(()) => {}
            Err(e) if e == Errno::WOULDBLOCK => {
                return Err(Error::new(path, ErrorKind::Locked(holder_text(path))));
            }
            Err(e) if [Errno::NOLCK, Errno::OPNOTSUPP, Errno::NOSYS].contains(&e) => {
                return Err(Error::io(
                    path,
                    std::io::Error::other(format!(
                        "the file system refuses locks ({e}; on NFS: is the server's lock \
                         manager reachable?)"
                    )),
                ));
            }
            Err(e) => return Err(Error::io(path, e.into())),
        }
        let same = match (file.metadata(), std::fs::metadata(path)) {
            (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
            _ => false,
        };
        if !same {
            // The holder released and removed it between our open and our lock.
            continue;
        }
        let mut line = serde_json::to_vec(&Holder::me())
            .map_err(|e| Error::new(path, ErrorKind::Encode(e.to_string())))?;
        line.push(b'\n');
        file.set_len(0)
            .and_then(|()| file.write_all_at(&line, 0))
            .and_then(|()| file.sync_data())
            .map_err(|e| Error::io(path, e))?;
        return Ok(file);
    }
    Err(Error::io(
        path,
        std::io::Error::other(format!(
            "replaced by other processes {MAX_ATTEMPTS} times while being locked"
        )),
    ))
}

/// The holder of the lock file `path` as its file names it (or why it cannot be told).
///
/// The holder writes its line right after it takes the lock, so a refusal that finds the file
/// empty (or half written) reads it again for up to [`HOLDER_WAIT_MS`] before saying so.
fn holder_text(path: &Path) -> String {
    for _ in 0..HOLDER_WAIT_MS / 5 {
        let text = std::fs::read_to_string(path).unwrap_or_default();
        if let Ok(h) = serde_json::from_str::<Holder>(text.trim()) {
            return h.to_string();
        }
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    "another process (it has not written its pid and host yet)".into()
}

/// The holder a lock file names, if it names one (a refusal's details, for tests and tools).
pub fn read_holder(dir: &Path) -> Option<Holder> {
    let text = std::fs::read_to_string(dir.join(LOCK_FILE)).ok()?;
    serde_json::from_str(text.trim()).ok()
}

#[cfg(test)]
mod tests {
    use std::io::{BufRead, BufReader};
    use std::process::{Command, Stdio};

    use super::*;

    /// Set in the child of [`a_lock_left_by_a_killed_process_is_released_by_the_kernel`]: the
    /// folder it locks.
    const CHILD_DIR: &str = "IEVE_IO_LOCK_CHILD_DIR";
    const CHILD_LOCKED: &str = "ieve-io lock child: locked";

    #[test]
    fn a_second_holder_is_refused_naming_the_first_and_the_lock_goes_with_its_holder() {
        let d = crate::tests::temp_dir("lock-twice");
        let lock = FolderLock::acquire(&d).unwrap();
        let me = read_holder(&d).unwrap();
        assert_eq!(me.pid, std::process::id());
        assert_eq!(me.host, Holder::me().host);
        let e = FolderLock::acquire(&d).unwrap_err();
        assert!(matches!(e.kind, ErrorKind::Locked(_)), "{e:?}");
        let shown = e.to_string();
        assert!(
            shown.starts_with(&d.join(LOCK_FILE).display().to_string())
                && shown.contains(&format!("pid {}", std::process::id())),
            "{shown}"
        );
        drop(lock);
        assert!(!d.join(LOCK_FILE).exists(), "the file goes with the lock");
        let again = FolderLock::acquire(&d).unwrap();
        assert!(again.path().exists());
        drop(again);
        // A missing folder is an error naming it.
        let e = FolderLock::acquire(&d.join("missing")).unwrap_err();
        assert!(e.to_string().contains("missing"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }

    /// Not a test by itself: the child process of the next test (it holds the lock until it is
    /// killed).
    #[test]
    #[ignore = "the child process of a_lock_left_by_a_killed_process_is_released_by_the_kernel"]
    fn lock_child() {
        let Some(dir) = std::env::var_os(CHILD_DIR) else {
            return;
        };
        let _lock = FolderLock::acquire(Path::new(&dir)).unwrap();
        println!("{CHILD_LOCKED}");
        std::thread::sleep(std::time::Duration::from_secs(120));
    }

    #[test]
    fn a_lock_left_by_a_killed_process_is_released_by_the_kernel() {
        let d = crate::tests::temp_dir("lock-killed");
        let mut child = Command::new(std::env::current_exe().unwrap())
            .args([
                "--exact",
                "lock::tests::lock_child",
                "--ignored",
                "--nocapture",
                "--test-threads",
                "1",
            ])
            .env(CHILD_DIR, &d)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let stdout = child.stdout.take().unwrap();
        let locked = BufReader::new(stdout)
            .lines()
            .map_while(|l| l.ok())
            .any(|l| l.contains(CHILD_LOCKED));
        assert!(locked, "the child did not take the lock");
        // Held by the child: refused, naming its pid and host.
        let e = FolderLock::acquire(&d).unwrap_err().to_string();
        assert!(
            e.contains(&format!("pid {} on host {}", child.id(), Holder::me().host)),
            "{e}"
        );
        child.kill().unwrap();
        child.wait().unwrap();
        // The file is still there, naming the dead child, but the lock went with it.
        assert_eq!(read_holder(&d).map(|h| h.pid), Some(child.id()));
        let lock = FolderLock::acquire(&d).unwrap();
        assert_eq!(read_holder(&d).map(|h| h.pid), Some(std::process::id()));
        drop(lock);
        let _ = std::fs::remove_dir_all(&d);
    }
}
