//! An episode file (gzip JSON, or plain JSON without the gzip magic) read both as a split file
//! (`EpisodeDataset::read`) and as a per-scene content file (`SceneContent::read`), with the
//! structural checks.
#![no_main]

use ieve_sim::episode::{Checks, EpisodeDataset, SceneContent};
use libfuzzer_sys::fuzz_target;

mod common;

fuzz_target!(|data: &[u8]| {
    let path = common::write("fuzz/fuzz.json.gz", data);
    let _ = EpisodeDataset::read(&path);
    let _ = SceneContent::read(&path, &Checks::new());
});
