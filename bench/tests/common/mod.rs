//! What the harness's integration tests share.

use std::path::{Path, PathBuf};

/// An empty scratch folder `ieve-<test>-<pid>-<name>`; every test starts here, which also moves
/// the process to the repository root (suites and episode files name their scenes relative to
/// it).
pub fn scratch(test: &str, name: &str) -> PathBuf {
    static ROOT: std::sync::Once = std::sync::Once::new();
    ROOT.call_once(|| {
        std::env::set_current_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(".."))
            .expect("the repository root")
    });
    let dir = std::env::temp_dir().join(format!("ieve-{test}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}
