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
    let path = common::write("fuzz.glb", data);
    let _ = ieve_scenes::gltf_io::load_glb(&path, ANNOTATION.clone());
});
