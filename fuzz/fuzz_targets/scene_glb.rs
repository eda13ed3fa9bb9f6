//! A `.glb` through `ieve_scenes::gltf_io::load_glb` with the committed annotation of
//! `scenes/smoke/smoke-000` (the annotation has its own target). Covers the glTF parser, the
//! embedded image decoders and the scene builder.
#![no_main]

use std::sync::LazyLock;

use ieve_scenes::Annotation;
use libfuzzer_sys::fuzz_target;

mod common;

static ANNOTATION: LazyLock<Annotation> = LazyLock::new(|| {
    serde_json::from_str(include_str!("../../scenes/smoke/smoke-000.annotation.json"))
        .expect("the committed annotation parses")
});

fuzz_target!(|data: &[u8]| {
    // libfuzzer-sys's panic hook aborts at once, even inside the `catch_unwind` with which
    // `read_gltf` refuses files that make the gltf crate panic. Print instead: a panic that
    // escapes the loader still aborts (libfuzzer-sys checks the closure's unwinding).
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| std::panic::set_hook(Box::new(|info| eprintln!("{info}"))));
    let path = common::write("fuzz.glb", data);
    let _ = ieve_scenes::gltf_io::load_glb(&path, ANNOTATION.clone());
});
