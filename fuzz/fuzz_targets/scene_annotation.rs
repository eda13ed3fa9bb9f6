//! `X.annotation.json` through `ieve_scenes::gltf_io::read_annotation`, then the queries a
//! loaded annotation answers. Ok or Err, never a panic, a hang or an unbounded allocation.
#![no_main]

use libfuzzer_sys::fuzz_target;

mod common;

fuzz_target!(|data: &[u8]| {
    let path = common::write("fuzz.annotation.json", data);
    let Ok(a) = ieve_scenes::gltf_io::read_annotation(&path) else {
        return;
    };
    // What `ieve render` and the agents' privileges ask of a loaded annotation.
    let _ = a.category_table();
    if let Some((spot, _)) = a.default_view() {
        let _ = a.room_at(spot);
    }
});
