//! Errors of the scenes crate: every one names the file it is about.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{path}: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("{path}: not a valid glTF 2.0 binary: {error}")]
    Gltf { path: PathBuf, error: gltf::Error },
    #[error("{path}: {message}")]
    Invalid { path: PathBuf, message: String },
}

impl SceneError {
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        SceneError::Io {
            path: path.into(),
            error: source,
        }
    }

    pub fn invalid(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        SceneError::Invalid {
            path: path.into(),
            message: message.into(),
        }
    }
}

pub type Result<T> = std::result::Result<T, SceneError>;

impl From<ieve_io::Error> for SceneError {
    fn from(e: ieve_io::Error) -> Self {
        match e.into_io() {
            Ok((path, error)) => SceneError::Io { path, error },
            Err(e) => SceneError::Invalid {
                path: e.path,
                message: e.kind.to_string(),
            },
        }
    }
}

/// Reads a whole file, naming it on failure.
pub fn read(path: &std::path::Path) -> Result<Vec<u8>> {
    ieve_io::read(path).map_err(SceneError::from)
}

/// Writes a file atomically ([`ieve_io::write_atomic`]: a temporary file in the same folder,
/// fsynced, then renamed).
pub fn write_atomic(path: &std::path::Path, bytes: &[u8]) -> Result<()> {
    ieve_io::write_atomic(path, bytes).map_err(SceneError::from)
}
