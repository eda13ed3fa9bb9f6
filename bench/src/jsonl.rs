//! The append-only JSON-lines files of a run (`episodes.jsonl`, `sessions.jsonl`): read with a
//! bound on line length, appended one whole line per write, a torn last line (an interrupted
//! write) cut off before appending.

use std::fs::File;
use std::io::{BufRead, Read, Seek, SeekFrom, Write};
use std::path::Path;
use std::sync::Mutex;

use anyhow::{Context, Result, bail};
use serde::de::DeserializeOwned;

/// Longest line read, bytes (a record is a few kB).
pub const MAX_LINE_BYTES: u64 = 1 << 20;

fn regular(f: &File, path: &Path) -> Result<()> {
    let meta = f
        .metadata()
        .with_context(|| format!("reading {}", path.display()))?;
    if !meta.is_file() {
        bail!("{}: not a regular file", path.display());
    }
    Ok(())
}

/// The lines of `path` that parse as `T`, in file order (a missing file has none). A torn last
/// line (no newline) is ignored; any other line that does not parse is skipped with a warning
/// naming the file and line.
pub fn read<T: DeserializeOwned>(path: &Path) -> Result<Vec<T>> {
    let f = match File::open(path) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(e).with_context(|| format!("opening {}", path.display())),
    };
    regular(&f, path)?;
    let mut reader = std::io::BufReader::new(f);
    let (mut out, mut buf) = (Vec::new(), Vec::new());
    for n in 1.. {
        buf.clear();
        let read = (&mut reader)
            .take(MAX_LINE_BYTES + 1)
            .read_until(b'\n', &mut buf)
            .with_context(|| format!("reading {}", path.display()))?;
        if read == 0 {
            break;
        }
        let complete = buf.last() == Some(&b'\n');
        if !complete && read as u64 > MAX_LINE_BYTES {
            bail!(
                "{}: line {n} is longer than {MAX_LINE_BYTES} bytes",
                path.display()
            );
        }
        let line = buf.strip_suffix(b"\n").unwrap_or(&buf);
        if line.iter().all(u8::is_ascii_whitespace) {
            continue;
        }
        match serde_json::from_slice::<T>(line) {
            Ok(v) => out.push(v),
            Err(_) if !complete => {}
            Err(e) => tracing::warn!("{}: line {n} skipped: {e}", path.display()),
        }
    }
    Ok(out)
}

/// Opens `path` (a regular file, created if missing) for appending, first cutting off a torn
/// last line.
pub fn open_append(path: &Path) -> Result<File> {
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .read(true)
        .append(true)
        .open(path)
        .with_context(|| format!("opening {}", path.display()))?;
    regular(&f, path)?;
    let len = f
        .metadata()
        .with_context(|| format!("reading {}", path.display()))?
        .len();
    // The end of the last whole line, searched from the end.
    let (mut end, mut buf) = (len, [0u8; 4096]);
    while end > 0 {
        let start = end.saturating_sub(buf.len() as u64);
        let chunk = &mut buf[..(end - start) as usize];
        f.seek(SeekFrom::Start(start))
            .and_then(|_| f.read_exact(chunk))
            .with_context(|| format!("reading {}", path.display()))?;
        if let Some(i) = chunk.iter().rposition(|&b| b == b'\n') {
            end = start + i as u64 + 1;
            break;
        }
        end = start;
    }
    if end < len {
        f.set_len(end)
            .with_context(|| format!("cutting the torn last line of {}", path.display()))?;
    }
    Ok(f)
}

/// Appends `value` as one line (a single write), naming `path` on failure.
pub fn append<T: serde::Serialize>(file: &Mutex<File>, path: &Path, value: &T) -> Result<()> {
    let mut line = serde_json::to_vec(value)?;
    line.push(b'\n');
    let mut f = file
        .lock()
        .map_err(|_| anyhow::anyhow!("{}: lock poisoned", path.display()))?;
    f.write_all(&line)
        .and_then(|_| f.flush())
        .with_context(|| format!("writing {}", path.display()))
}
