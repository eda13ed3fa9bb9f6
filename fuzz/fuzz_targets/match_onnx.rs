//! `ieve match`'s ONNX stage: a PNG (decoded, RGB8, at least 64 px a side as `src/matching.rs`
//! requires, at most 256 px a side so an execution stays cheap) through the real models —
//! extraction, then LightGlue / LighterGlue of the image against itself — for either matcher at
//! an input scale and keypoint budget picked by the input's first two bytes. Any error but a
//! refusal of the input (`OnnxError::BadInput`) is a finding: the runtime must never be the
//! first to see a bad input. Needs the models of `./scripts/setup-models.sh`.
#![no_main]

use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};

use ieve_agent::matching::{Matcher, MatcherKind, MatcherSpec};
use ieve_agent::onnx::OnnxError;
use libfuzzer_sys::fuzz_target;

mod common;

/// `MIN_IMAGE_SIDE_PX` of `src/matching.rs` (the binary crate).
const MIN_IMAGE_SIDE_PX: u32 = 64;
const MAX_SIDE_PX: u32 = 256;
const SCALES: [f32; 4] = [0.1, 0.25, 0.5, 1.0];
/// 0: the matcher's default. (Each kind × scale × budget holds its own models: 16 of them
/// take about 2 GB, so the script gives this target a 4 GB RSS limit.)
const KEYPOINTS: [u32; 2] = [16, 0];

/// One matcher per (kind, scale, keypoints) met so far (loading the models is the slow part).
fn matcher(kind: MatcherKind, scale: f32, keypoints: u32) -> &'static Matcher {
    static CACHE: OnceLock<Mutex<HashMap<(u8, u32, u32), &'static Matcher>>> = OnceLock::new();
    let key = (kind as u8, scale.to_bits(), keypoints);
    let mut cache = CACHE.get_or_init(Default::default).lock().unwrap();
    cache.entry(key).or_insert_with(|| {
        let base = MatcherSpec::for_kind(kind);
        let spec = MatcherSpec {
            input_scale: scale,
            max_keypoints: if keypoints == 0 { base.max_keypoints } else { keypoints },
            ..base
        };
        Box::leak(Box::new(Matcher::new(&spec).expect("models (run ./scripts/setup-models.sh)")))
    })
}

fuzz_target!(|data: &[u8]| {
    let [pick, budget, png @ ..] = data else {
        return;
    };
    let Ok(img) = image::load_from_memory_with_format(png, image::ImageFormat::Png) else {
        return;
    };
    let (w, h) = (img.width(), img.height());
    if w.min(h) < MIN_IMAGE_SIDE_PX || w.max(h) > MAX_SIDE_PX {
        return;
    }
    let rgb = img.to_rgb8();
    let kind = if pick & 1 == 0 { MatcherKind::XfeatLighterglue } else { MatcherKind::DiskLightglue };
    let m = matcher(kind, SCALES[(pick >> 1) as usize % 4], KEYPOINTS[*budget as usize % 2]);
    let features = match m.extract(rgb.as_raw(), w, h) {
        Ok(f) => f,
        Err(OnnxError::BadInput(_)) => return,
        Err(e) => panic!("{kind} extract {w}×{h}: {e}"),
    };
    assert!(features.len() <= m.spec().max_keypoints as usize);
    for p in &features.keypoints_px {
        assert!(p[0] >= -1.0 && p[1] >= -1.0 && p[0] <= w as f32 && p[1] <= h as f32, "{p:?}");
    }
    match m.match_features(&features, &features) {
        Ok(matches) => assert!(matches.len() <= features.len()),
        Err(OnnxError::BadInput(_)) => {}
        Err(e) => panic!("{kind} match {} points: {e}", features.len()),
    }
});
