//! JSON files: read and parsed with errors that name the file, the field path and the line and
//! column; written atomically.

use std::path::Path;

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::{Error, ErrorKind, Result, write_atomic};

/// Reads `path` as a `T`.
pub fn read<T: DeserializeOwned>(path: &Path) -> Result<T> {
    parse(crate::read(path)?, path)
}

/// Parses JSON text (a `str` or bytes) as a `T`; `origin` is the file it came from, named in
/// errors with the field path (`levels[1].min_m`) and the line and column.
pub fn parse<T: DeserializeOwned>(text: impl AsRef<[u8]>, origin: &Path) -> Result<T> {
    parse_at(text.as_ref(), origin, 0)
}

/// [`parse`] of text that starts after `lines_before` lines of `origin` (a JSON-lines line).
pub(crate) fn parse_at<T: DeserializeOwned>(
    text: &[u8],
    origin: &Path,
    lines_before: usize,
) -> Result<T> {
    let mut de = serde_json::Deserializer::from_slice(text);
    let value = serde_path_to_error::deserialize(&mut de).map_err(|e| {
        let field = e.path().to_string();
        let field = (field != ".").then_some(field);
        json_error(origin, e.inner(), field, lines_before)
    })?;
    de.end()
        .map_err(|e| json_error(origin, &e, None, lines_before))?;
    Ok(value)
}

/// serde_json's error as (line, column, message without its " at line L column C" suffix).
pub fn located(e: &serde_json::Error) -> (usize, usize, String) {
    let (line, column) = (e.line(), e.column());
    let full = e.to_string();
    let message = full
        .strip_suffix(&format!(" at line {line} column {column}"))
        .unwrap_or(&full)
        .to_string();
    (line, column, message)
}

fn json_error(
    origin: &Path,
    e: &serde_json::Error,
    field: Option<String>,
    lines_before: usize,
) -> Error {
    let (line, column, message) = located(e);
    Error::new(
        origin,
        ErrorKind::Json {
            line: line + lines_before,
            column,
            field,
            message,
        },
    )
}

/// `value` as pretty JSON (two-space indent) and a final newline.
pub fn to_pretty<T: Serialize + ?Sized>(value: &T, path: &Path) -> Result<Vec<u8>> {
    let mut out = serde_json::to_vec_pretty(value).map_err(|e| encode_error(path, &e))?;
    out.push(b'\n');
    Ok(out)
}

pub(crate) fn encode_error(path: &Path, e: &serde_json::Error) -> Error {
    Error::new(path, ErrorKind::Encode(e.to_string()))
}

/// Writes `value` as pretty JSON (two-space indent) and a final newline, atomically.
pub fn write_pretty<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<()> {
    write_atomic(path, &to_pretty(value, path)?)
}

/// Writes `value` as compact JSON (one line, no final newline), atomically.
pub fn write_compact<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<()> {
    let out = serde_json::to_vec(value).map_err(|e| encode_error(path, &e))?;
    write_atomic(path, &out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Spec {
        name: String,
        levels: Vec<Level>,
    }

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Level {
        min_m: f32,
    }

    #[test]
    fn errors_name_the_file_the_field_path_and_the_line() {
        let text = "{\n  \"name\": \"x\",\n  \"levels\": [{\"min_m\": 1}, {\"min_m\": \"far\"}]\n}";
        let e = parse::<Spec>(text, Path::new("spec.json")).unwrap_err();
        let shown = e.to_string();
        assert!(shown.starts_with("spec.json: line 3, column "), "{shown}");
        assert!(
            shown.contains("at `levels[1].min_m`: invalid type"),
            "{shown}"
        );
        match e.kind {
            ErrorKind::Json { line, field, .. } => {
                assert_eq!(line, 3);
                assert_eq!(field.as_deref(), Some("levels[1].min_m"));
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn syntax_errors_and_trailing_text_are_located() {
        let e = parse::<Spec>("{\"name\": ", Path::new("a.json")).unwrap_err();
        assert!(e.to_string().starts_with("a.json: line 1, column "), "{e}");
        let e = parse::<Level>("{\"min_m\": 1} x", Path::new("b.json")).unwrap_err();
        let shown = e.to_string();
        assert!(shown.contains("trailing characters"), "{shown}");
        assert!(!shown.contains("at `"), "{shown}");
    }

    #[test]
    fn write_then_read_round_trips_and_pretty_ends_in_a_newline() {
        let d = crate::tests::temp_dir("json");
        let p = d.join("s.json");
        let s = Spec {
            name: "a".into(),
            levels: vec![Level { min_m: 0.5 }],
        };
        write_pretty(&p, &s).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        let mut expected = serde_json::to_vec_pretty(&s).unwrap();
        expected.push(b'\n');
        assert_eq!(bytes, expected);
        assert_eq!(read::<Spec>(&p).unwrap(), s);
        write_compact(&p, &s).unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), serde_json::to_vec(&s).unwrap());
        let e = read::<Spec>(&d.join("missing.json")).unwrap_err();
        assert!(
            e.as_io().is_some() && e.to_string().contains("missing.json"),
            "{e}"
        );
        let _ = std::fs::remove_dir_all(&d);
    }
}
