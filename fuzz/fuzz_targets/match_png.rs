//! The PNG inputs of `ieve match` up to the networks: decode (as `image::open` does for a
//! `.png`), convert to RGB8, the minimum-side check of `src/matching.rs`, then the matcher's
//! input preparation (`input_size`, `to_chw`) for both matchers. No ONNX model is loaded.
#![no_main]

use ieve_agent::matching::{MatcherKind, MatcherSpec};
use libfuzzer_sys::fuzz_target;

mod common;

// `matching::image_prep` is private to `ieve-agent`: compile the same file into this target,
// with the error type it names taken from the library.
#[path = "../../agent/src/matching/image_prep.rs"]
#[allow(dead_code)]
mod image_prep;
mod onnx {
    pub use ieve_agent::onnx::OnnxError;
}

use image_prep::{input_size, to_chw};

/// `MIN_IMAGE_SIDE_PX` of `src/matching.rs` (the binary crate).
const MIN_IMAGE_SIDE_PX: u32 = 64;

fuzz_target!(|data: &[u8]| {
    let Ok(img) = image::load_from_memory_with_format(data, image::ImageFormat::Png) else {
        return;
    };
    let rgb = img.to_rgb8();
    if rgb.width().min(rgb.height()) < MIN_IMAGE_SIDE_PX {
        return;
    }
    // The size multiples of the two variants (private in `matching::matcher`).
    for (kind, multiple) in [
        (MatcherKind::DiskLightglue, 16),
        (MatcherKind::XfeatLighterglue, 32),
    ] {
        let spec = MatcherSpec::for_kind(kind);
        if let Ok((w, h)) = input_size(rgb.width(), rgb.height(), spec.input_scale, multiple) {
            let _ = to_chw(rgb.as_raw(), rgb.width(), rgb.height(), w, h);
        }
    }
});
