//! JSON-lines files: one JSON value per line, each line at most [`MAX_LINE_BYTES`].
//!
//! An append-only log ([`AppendLog`], read back with [`read`]) has one torn-line rule: a last
//! line without its newline is an interrupted write, ignored on read and cut off when the log is
//! next opened for appending; any other line that does not parse (in the middle, or a complete
//! last line) is an error naming the file and the 1-based line, so that a corrupt log stops the
//! run instead of silently losing its records. A file written whole ([`write`], read back with
//! [`read_strict`]) has no torn line: every line must parse.

use std::fs::File;
use std::io::{BufRead, BufReader, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::json::{encode_error, parse_at};
use crate::{Error, ErrorKind, Result, write_atomic};

/// Longest line read, bytes, newline excluded (a record is a few kB).
pub const MAX_LINE_BYTES: u64 = 1 << 20;

/// The values of an append-only log, in file order; a missing file holds none. A torn last
/// line (no newline) is ignored; any other line that does not parse is an error naming the
/// file and the line. Blank lines are skipped.
pub fn read<T: DeserializeOwned>(path: &Path) -> Result<Vec<T>> {
    Ok(read_numbered(path)?.into_iter().map(|(_, v)| v).collect())
}

/// [`read`], each value with its 1-based line in the file (for errors about a value that
/// parses but does not belong: a record of another run).
pub fn read_numbered<T: DeserializeOwned>(path: &Path) -> Result<Vec<(usize, T)>> {
    let f = match File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(Error::io(path, e)),
    };
    read_lines(f, path, false)
}

/// The values of a JSON-lines file written whole, in file order: every non-blank line must
/// parse, the last one with or without its newline. A missing file is an error.
pub fn read_strict<T: DeserializeOwned>(path: &Path) -> Result<Vec<T>> {
    let f = File::open(path).map_err(|e| Error::io(path, e))?;
    Ok(read_lines(f, path, true)?
        .into_iter()
        .map(|(_, v)| v)
        .collect())
}

fn read_lines<T: DeserializeOwned>(f: File, path: &Path, strict: bool) -> Result<Vec<(usize, T)>> {
    check_regular(&f, path)?;
    let mut reader = BufReader::new(f);
    let (mut out, mut buf) = (Vec::new(), Vec::new());
    for n in 1.. {
        buf.clear();
        let read = (&mut reader)
            .take(MAX_LINE_BYTES + 1)
            .read_until(b'\n', &mut buf)
            .map_err(|e| Error::io(path, e))?;
        if read == 0 {
            break;
        }
        let complete = buf.last() == Some(&b'\n');
        if !complete && read as u64 > MAX_LINE_BYTES {
            return Err(Error::new(
                path,
                ErrorKind::LineTooLong {
                    line: n,
                    max: MAX_LINE_BYTES,
                },
            ));
        }
        let line = buf.strip_suffix(b"\n").unwrap_or(&buf);
        if line.iter().all(u8::is_ascii_whitespace) {
            continue;
        }
        if !complete && !strict {
            // The torn last line of an interrupted append (without its newline nothing
            // follows it).
            break;
        }
        out.push((n, parse_at(line, path, n - 1)?));
    }
    Ok(out)
}

fn check_regular(f: &File, path: &Path) -> Result<()> {
    let meta = f.metadata().map_err(|e| Error::io(path, e))?;
    if meta.is_file() {
        Ok(())
    } else {
        Err(Error::new(path, ErrorKind::NotRegularFile))
    }
}

/// `value` as one compact JSON line with its newline.
fn line_of<T: Serialize + ?Sized>(value: &T, path: &Path) -> Result<Vec<u8>> {
    let mut line = serde_json::to_vec(value).map_err(|e| encode_error(path, &e))?;
    line.push(b'\n');
    Ok(line)
}

/// Writes `rows` as JSON lines (compact, each with its newline), atomically.
pub fn write<T: Serialize>(path: &Path, rows: &[T]) -> Result<()> {
    let mut out = Vec::new();
    for r in rows {
        out.extend_from_slice(&line_of(r, path)?);
    }
    write_atomic(path, &out)
}

/// An append-only JSON-lines log: records land one whole line per write as they are made, so
/// an interrupted run resumes from what [`read`] gives back. Shared between threads by
/// reference (appends are serialised).
#[derive(Debug)]
pub struct AppendLog {
    path: PathBuf,
    file: Mutex<File>,
}

impl AppendLog {
    /// Opens `path` for appending, creating it and its folder when missing, and cuts off a
    /// torn last line first. A path that is not a regular file (a folder, `/dev/full`) is
    /// refused.
    pub fn open(path: &Path) -> Result<AppendLog> {
        if let Some(dir) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
        let mut f = std::fs::OpenOptions::new()
            .create(true)
            .read(true)
            .append(true)
            .open(path)
            .map_err(|e| Error::io(path, e))?;
        check_regular(&f, path)?;
        let len = f.metadata().map_err(|e| Error::io(path, e))?.len();
        let end = end_of_last_line(&mut f, len).map_err(|e| Error::io(path, e))?;
        if end < len {
            f.set_len(end).map_err(|e| Error::io(path, e))?;
        }
        Ok(AppendLog {
            path: path.to_path_buf(),
            file: Mutex::new(f),
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends `value` as one line (a single write), flushed.
    pub fn append<T: Serialize + ?Sized>(&self, value: &T) -> Result<()> {
        let line = line_of(value, &self.path)?;
        // A panic of another appender cannot have left half a line: the write is one call.
        let mut f = self.file.lock().unwrap_or_else(|p| p.into_inner());
        f.write_all(&line)
            .and_then(|()| f.flush())
            .map_err(|e| Error::io(&self.path, e))
    }
}

/// The offset just after the last newline of the first `len` bytes of `f` (0 if none),
/// searched from the end.
fn end_of_last_line(f: &mut File, len: u64) -> std::io::Result<u64> {
    let (mut end, mut buf) = (len, [0u8; 4096]);
    while end > 0 {
        let start = end.saturating_sub(buf.len() as u64);
        let chunk = &mut buf[..(end - start) as usize];
        f.seek(SeekFrom::Start(start))?;
        f.read_exact(chunk)?;
        if let Some(i) = chunk.iter().rposition(|&b| b == b'\n') {
            return Ok(start + i as u64 + 1);
        }
        end = start;
    }
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Row {
        k: u32,
    }

    fn rows(ks: &[u32]) -> Vec<Row> {
        ks.iter().map(|&k| Row { k }).collect()
    }

    #[test]
    fn torn_last_line_is_ignored_and_cut_before_the_next_append() {
        let d = crate::tests::temp_dir("torn");
        let p = d.join("log.jsonl");
        // Even a torn line that happens to parse is ignored: it is cut on the next open.
        for torn in ["{\"k\": 3", "{\"k\": 3}"] {
            std::fs::write(&p, format!("{{\"k\": 1}}\n\n{{\"k\": 2}}\n{torn}")).unwrap();
            assert_eq!(read::<Row>(&p).unwrap(), rows(&[1, 2]));
            let log = AppendLog::open(&p).unwrap();
            log.append(&Row { k: 4 }).unwrap();
            drop(log);
            assert_eq!(
                std::fs::read_to_string(&p).unwrap(),
                "{\"k\": 1}\n\n{\"k\": 2}\n{\"k\":4}\n"
            );
            assert_eq!(read::<Row>(&p).unwrap(), rows(&[1, 2, 4]));
        }
        // A log that is one torn line is emptied.
        std::fs::write(&p, "{\"k\"").unwrap();
        AppendLog::open(&p).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn corrupt_middle_line_is_an_error_naming_the_line() {
        let d = crate::tests::temp_dir("corrupt");
        let p = d.join("log.jsonl");
        std::fs::write(&p, "{\"k\": 1}\n{\"k\": oops}\n{\"k\": 2}\n").unwrap();
        let e = read::<Row>(&p).unwrap_err();
        let shown = e.to_string();
        assert!(
            shown.starts_with(&format!("{}: line 2, column ", p.display())),
            "{shown}"
        );
        assert!(matches!(e.kind, ErrorKind::Json { line: 2, .. }), "{e:?}");
        // A complete last line that does not parse is corrupt too (no torn write ends in a
        // newline), and so is a value of the wrong shape, named by its field.
        std::fs::write(&p, "{\"k\": 1}\n{\"k\": \"one\"}\n").unwrap();
        let e = read::<Row>(&p).unwrap_err().to_string();
        assert!(e.contains("line 2, column") && e.contains("at `k`"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn strict_reads_need_every_line_and_allow_a_last_line_without_newline() {
        let d = crate::tests::temp_dir("strict");
        let p = d.join("index.jsonl");
        write(&p, &rows(&[1, 2])).unwrap();
        assert_eq!(
            std::fs::read_to_string(&p).unwrap(),
            "{\"k\":1}\n{\"k\":2}\n"
        );
        assert_eq!(read_strict::<Row>(&p).unwrap(), rows(&[1, 2]));
        std::fs::write(&p, "{\"k\": 1}\n{\"k\": 2}").unwrap();
        assert_eq!(read_strict::<Row>(&p).unwrap(), rows(&[1, 2]));
        std::fs::write(&p, "{\"k\": 1}\n{\"k\": 2").unwrap();
        let e = read_strict::<Row>(&p).unwrap_err();
        assert!(matches!(e.kind, ErrorKind::Json { line: 2, .. }), "{e:?}");
        assert!(read_strict::<Row>(&d.join("missing")).is_err());
        assert_eq!(read::<Row>(&d.join("missing")).unwrap(), rows(&[]));
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn overlong_lines_are_an_error() {
        let d = crate::tests::temp_dir("long");
        let p = d.join("log.jsonl");
        let long = format!(
            "{{\"k\": 1, \"pad\": \"{}\"}}\n",
            "x".repeat(MAX_LINE_BYTES as usize)
        );
        std::fs::write(&p, format!("{{\"k\": 0}}\n{long}")).unwrap();
        let e = read::<Row>(&p).unwrap_err();
        assert!(
            matches!(e.kind, ErrorKind::LineTooLong { line: 2, .. }),
            "{e:?}"
        );
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn non_regular_files_are_refused() {
        let d = crate::tests::temp_dir("special");
        // A folder (the OS refuses to open it for writing).
        let e = AppendLog::open(&d).unwrap_err().to_string();
        assert!(e.starts_with(&d.display().to_string()), "{e}");
        let e = read::<Row>(&d).unwrap_err();
        assert!(matches!(e.kind, ErrorKind::NotRegularFile), "{e:?}");
        let full = Path::new("/dev/full");
        if full.exists() {
            let e = AppendLog::open(full).unwrap_err().to_string();
            assert_eq!(e, "/dev/full: not a regular file");
            assert!(read::<Row>(full).is_err());
        }
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn appends_from_threads_land_as_whole_lines() {
        let d = crate::tests::temp_dir("threads");
        let p = d.join("sub/log.jsonl");
        let log = AppendLog::open(&p).unwrap();
        std::thread::scope(|s| {
            for t in 0..4u32 {
                let log = &log;
                s.spawn(move || {
                    for i in 0..50 {
                        log.append(&Row { k: t * 100 + i }).unwrap();
                    }
                });
            }
        });
        let mut got: Vec<u32> = read::<Row>(&p).unwrap().into_iter().map(|r| r.k).collect();
        got.sort();
        let mut want: Vec<u32> = (0..4)
            .flat_map(|t| (0..50).map(move |i| t * 100 + i))
            .collect();
        want.sort();
        assert_eq!(got, want);
        let _ = std::fs::remove_dir_all(&d);
    }
}
