//! An HM3D-Semantics scene through `ieve_scenes::load_scene`: the input is a `.semantic.txt`,
//! a NUL byte, then a `.semantic.glb` (the two files the loader reads side by side). Covers the
//! annotation-table parser, the glTF parser and the texture sampling that gives each triangle
//! its instance. Ok or Err, never a panic, a hang or an unbounded allocation.
#![no_main]

use libfuzzer_sys::fuzz_target;

mod common;

fuzz_target!(|data: &[u8]| {
    // As scene_glb: the loader refuses files that make the gltf crate panic with a
    // `catch_unwind`, which libfuzzer-sys's default hook would abort before.
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| std::panic::set_hook(Box::new(|info| eprintln!("{info}"))));
    let (txt, glb) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &[][..]),
    };
    common::write("hm3d/fuzz.semantic.txt", txt);
    let path = common::write("hm3d/fuzz.semantic.glb", glb);
    if let Ok(scene) = ieve_scenes::load_scene(&path) {
        // What the simulator asks of a loaded scene first.
        let _ = scene.annotation.category_table();
        let _ = scene.bounds();
    }
});
