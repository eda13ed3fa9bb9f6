//! The ONNX matcher against the PyTorch reference (fixtures made by
//! scripts/models/make_fixtures.py from a render of our world and a known homography).

#![expect(
    clippy::disallowed_methods,
    reason = "tests: JSON typed here or written by our own code, not a user's file"
)]

use std::collections::HashSet;
use std::path::Path;

use ieve_agent::matching::{Features, Matcher, MatcherKind, MatcherSpec, Precision, Runtime};
use ieve_agent::onnx::OnnxError;

fn fixtures() -> &'static Path {
    Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/matching"
    ))
}

fn load(name: &str) -> (Vec<u8>, u32, u32) {
    let img = image::open(fixtures().join(name)).unwrap().to_rgb8();
    let (w, h) = img.dimensions();
    (img.into_raw(), w, h)
}

fn reference() -> serde_json::Value {
    let text = std::fs::read_to_string(fixtures().join("reference.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn points(v: &serde_json::Value) -> Vec<[i64; 2]> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| [p[0].as_i64().unwrap(), p[1].as_i64().unwrap()])
        .collect()
}

fn rounded(f: &Features) -> Vec<[i64; 2]> {
    f.keypoints_px
        .iter()
        .map(|p| [p[0].round() as i64, p[1].round() as i64])
        .collect()
}

fn spec(kind: MatcherKind, runtime: Runtime, precision: Precision) -> MatcherSpec {
    MatcherSpec {
        runtime,
        precision,
        ..MatcherSpec::for_kind(kind)
    }
}

/// What one runtime × precision must reproduce of the PyTorch reference on the fixture pair.
struct Bounds {
    /// Share of the reference keypoints found at the same pixel, per image.
    keypoints: f64,
    /// Share of the reference matches found as the same pixel pairs.
    reproduced: f64,
    /// Share of the matches within 3 px of the homography.
    within_3px: f64,
    /// Fewest matches, as a share of the reference's.
    matches: f64,
}

/// f32 on either runtime: the reference to float rounding.
const F32: Bounds = Bounds {
    keypoints: 0.98,
    reproduced: 0.98,
    within_3px: 0.95,
    matches: 0.98,
};

fn check_against_reference(spec: MatcherSpec, bounds: Bounds) {
    let kind = spec.kind;
    let label = format!("{kind} on {} {}", spec.runtime, spec.precision);
    let r = reference();
    let rv = &r[kind.name()];
    let h: Vec<Vec<f64>> = serde_json::from_value(r["homography_a_to_b"].clone()).unwrap();
    let m = Matcher::new(&spec).unwrap_or_else(|e| panic!("{label}: {e}"));
    let (a, w, hh) = load("a.png");
    let (b, _, _) = load("b.png");
    let f0 = m.extract(&a, w, hh).unwrap();
    let f1 = m.extract(&b, w, hh).unwrap();

    // keypoints
    let (k0, k1) = (rounded(&f0), rounded(&f1));
    for (mine, theirs) in [
        (&k0, points(&rv["keypoints0"])),
        (&k1, points(&rv["keypoints1"])),
    ] {
        let set: HashSet<_> = mine.iter().copied().collect();
        let shared = theirs.iter().filter(|p| set.contains(*p)).count();
        let share = shared as f64 / theirs.len() as f64;
        println!("{label}: {:.1}% of the reference keypoints", share * 100.0);
        assert!(
            share >= bounds.keypoints,
            "{label}: {:.1}% of the reference keypoints",
            share * 100.0
        );
    }

    // matches, compared as pixel pairs
    let got = m.match_features(&f0, &f1).unwrap();
    let mine: HashSet<([i64; 2], [i64; 2])> = got
        .pairs
        .iter()
        .map(|&[i, j]| (k0[i as usize], k1[j as usize]))
        .collect();
    let (rk0, rk1) = (points(&rv["keypoints0"]), points(&rv["keypoints1"]));
    let theirs: Vec<([i64; 2], [i64; 2])> = rv["matches"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let (i, j) = (
                p[0].as_u64().unwrap() as usize,
                p[1].as_u64().unwrap() as usize,
            );
            (rk0[i], rk1[j])
        })
        .collect();
    let reproduced =
        theirs.iter().filter(|p| mine.contains(*p)).count() as f64 / theirs.len() as f64;
    let project = |p: [f32; 2]| {
        let (x, y) = (p[0] as f64, p[1] as f64);
        let z = h[2][0] * x + h[2][1] * y + h[2][2];
        [
            (h[0][0] * x + h[0][1] * y + h[0][2]) / z,
            (h[1][0] * x + h[1][1] * y + h[1][2]) / z,
        ]
    };
    let within = got
        .pairs
        .iter()
        .filter(|&&[i, j]| {
            let p = project(f0.keypoints_px[i as usize]);
            let q = f1.keypoints_px[j as usize];
            ((p[0] - q[0] as f64).powi(2) + (p[1] - q[1] as f64).powi(2)).sqrt() < 3.0
        })
        .count() as f64
        / got.len() as f64;
    println!(
        "{label}: {} / {} keypoints, {} matches ({} in the reference), {:.1}% of the reference \
         reproduced, {:.1}% within 3 px, {} layers",
        f0.len(),
        f1.len(),
        got.len(),
        theirs.len(),
        reproduced * 100.0,
        within * 100.0,
        got.layers()
    );
    assert!(
        reproduced >= bounds.reproduced,
        "{label}: {:.1}% of the reference matches",
        reproduced * 100.0
    );
    assert!(
        within >= bounds.within_3px,
        "{label}: {:.1}% within 3 px",
        within * 100.0
    );
    let (n, reference_n) = (got.len() as f64, theirs.len() as f64);
    assert!(
        n <= reference_n * (2.0 - bounds.matches) + 2.0 && n >= reference_n * bounds.matches,
        "{label}: {n} matches against the reference's {reference_n}"
    );
}

use MatcherKind::{DiskLightglue, XfeatLighterglue};
use Precision::{Bf16, F32 as F32_};
use Runtime::{Onnxruntime, OnnxruntimeCuda, Openvino};

/// XFeat's own PyTorch matches on this pair are 94.5% within 3 px (reference.json).
const XFEAT_F32: Bounds = Bounds {
    within_3px: 0.93,
    ..F32
};

#[test]
fn disk_lightglue_reproduces_the_pytorch_reference() {
    check_against_reference(spec(DiskLightglue, Onnxruntime, F32_), F32);
}

#[test]
fn xfeat_lighterglue_reproduces_the_pytorch_reference() {
    check_against_reference(spec(XfeatLighterglue, Onnxruntime, F32_), XFEAT_F32);
}

#[test]
fn disk_lightglue_on_openvino_f32_reproduces_the_pytorch_reference() {
    check_against_reference(spec(DiskLightglue, Openvino, F32_), F32);
}

#[test]
fn xfeat_lighterglue_on_openvino_f32_reproduces_the_pytorch_reference() {
    check_against_reference(spec(XfeatLighterglue, Openvino, F32_), XFEAT_F32);
}

#[test]
fn disk_lightglue_on_openvino_bf16_reproduces_the_pytorch_reference() {
    check_against_reference(spec(DiskLightglue, Openvino, Bf16), BF16);
}

#[test]
fn xfeat_lighterglue_on_openvino_bf16_reproduces_the_pytorch_reference() {
    check_against_reference(spec(XfeatLighterglue, Openvino, Bf16), XFEAT_BF16);
}

/// bf16 (on AMX; CPUs without bf16 run f32 under the hint): DISK's heatmap in bf16 moves some
/// keypoints by a pixel (84% of DISK's, 94% of XFeat's land on the reference's pixel, measured
/// 2026-12-18), so fewer matches are the very same pixel pairs (76%, 90%); the geometry holds:
/// 99.6% (DISK) and 94.6% (XFeat) of the matches within 3 px, as many matches within 2%. The
/// bounds keep that geometry and the match count at f32's, the pixel identity a few points
/// under what was measured.
const BF16: Bounds = Bounds {
    keypoints: 0.80,
    reproduced: 0.70,
    within_3px: 0.95,
    matches: 0.95,
};
const XFEAT_BF16: Bounds = Bounds {
    keypoints: 0.90,
    reproduced: 0.85,
    within_3px: 0.93,
    matches: 0.95,
};

/// Whether the GPU path can run here: ONNX Runtime's CUDA build set up in the models folder
/// (`scripts/setup-gpu.sh`) and an NVIDIA device. CI has neither.
fn cuda_ready() -> bool {
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/models");
    let build = models.join("onnxruntime-gpu/libonnxruntime_providers_cuda.so");
    let ready = build.is_file() && Path::new("/dev/nvidiactl").exists();
    if !ready {
        eprintln!(
            "no GPU path here ({} set up: {}; /dev/nvidiactl: {}): the CUDA fixture test checks nothing",
            build.display(),
            build.is_file(),
            Path::new("/dev/nvidiactl").exists()
        );
    }
    ready
}

#[test]
fn disk_lightglue_on_cuda_reproduces_the_pytorch_reference() {
    if cuda_ready() {
        check_against_reference(spec(DiskLightglue, OnnxruntimeCuda, F32_), F32);
    }
}

#[test]
fn xfeat_lighterglue_on_cuda_reproduces_the_pytorch_reference() {
    if cuda_ready() {
        check_against_reference(spec(XfeatLighterglue, OnnxruntimeCuda, F32_), XFEAT_F32);
    }
}

/// Without the CUDA build the GPU runtime is refused naming its set-up; with the build but no
/// GPU, with ONNX Runtime's reason (the driver it could not load). Never a silent CPU run.
#[test]
fn cuda_where_it_cannot_run_is_refused_with_the_reason() {
    let cuda = spec(XfeatLighterglue, OnnxruntimeCuda, F32_);
    match Matcher::new(&cuda) {
        Ok(m) => {
            assert!(cuda_ready(), "the CUDA provider started without a GPU");
            assert_eq!(m.spec().runtime, OnnxruntimeCuda);
        }
        Err(e) => {
            let text = e.to_string();
            assert!(!cuda_ready(), "{text}");
            match e {
                OnnxError::MissingCuda { .. } => assert!(
                    text.contains("setup-gpu.sh")
                        && text.contains("libonnxruntime_providers_cuda.so"),
                    "{text}"
                ),
                OnnxError::Cuda { .. } => assert!(text.contains("xfeat.onnx"), "{text}"),
                other => panic!("expected a CUDA error, got: {other}"),
            }
        }
    }
    let e = spec(XfeatLighterglue, OnnxruntimeCuda, Bf16)
        .validate()
        .unwrap_err();
    assert!(e.contains("precision = bf16"), "{e}");
}

#[test]
fn openvino_bf16_gives_the_same_matches_every_time() {
    let m = Matcher::new(&spec(XfeatLighterglue, Openvino, Bf16)).unwrap_or_else(|e| panic!("{e}"));
    let (a, w, h) = load("a.png");
    let (b, _, _) = load("b.png");
    let run = || {
        let f0 = m.extract(&a, w, h).unwrap();
        let f1 = m.extract(&b, w, h).unwrap();
        (m.match_features(&f0, &f1).unwrap(), f0, f1)
    };
    let (m1, a1, b1) = run();
    let (m2, a2, b2) = run();
    assert_eq!((a1, b1), (a2, b2));
    assert_eq!(m1, m2);
}

#[test]
fn bf16_on_onnxruntime_is_refused_naming_the_field() {
    let e = Matcher::new(&spec(XfeatLighterglue, Onnxruntime, Bf16)).unwrap_err();
    let text = e.to_string();
    assert!(matches!(e, OnnxError::BadEngine(_)), "{text}");
    assert!(
        text.contains("precision = bf16") && text.contains("openvino"),
        "{text}"
    );
    assert!(
        spec(XfeatLighterglue, Onnxruntime, Bf16)
            .validate()
            .is_err()
    );
}

#[test]
fn missing_openvino_names_the_setup_command() {
    let spec = MatcherSpec {
        models_dir: Some("/nonexistent/models".into()),
        ..spec(XfeatLighterglue, Openvino, F32_)
    };
    let e = Matcher::new(&spec).unwrap_err();
    let text = e.to_string();
    // Either the library (when no test of this binary loaded it yet and IEVE_OPENVINO_LIB is
    // unset) or the model is reported missing.
    assert!(
        matches!(
            e,
            OnnxError::MissingOpenvino { .. } | OnnxError::MissingModel { .. }
        ),
        "{text}"
    );
    assert!(
        text.contains("setup-models.sh") && text.contains("/nonexistent/models"),
        "{text}"
    );
}

#[test]
fn missing_models_name_the_setup_command() {
    let spec = MatcherSpec {
        models_dir: Some("/nonexistent/models".into()),
        ..MatcherSpec::for_kind(MatcherKind::XfeatLighterglue)
    };
    let e = Matcher::new(&spec).unwrap_err();
    let text = e.to_string();
    // Either the runtime (when ORT_DYLIB_PATH is unset) or the model is reported missing.
    assert!(
        matches!(
            e,
            OnnxError::MissingRuntime { .. } | OnnxError::MissingModel { .. }
        ),
        "{text}"
    );
    assert!(
        text.contains("setup-models.sh") && text.contains("/nonexistent/models"),
        "{text}"
    );
}

/// Found by probing `ieve match`'s ONNX stage: a 64 × 64 image at `input_scale` 0.1 reached the
/// runtime, whose TopK then failed with "k argument [4096] should not be greater than …".
#[test]
fn input_under_the_extractors_keypoint_selection_is_refused_before_inference() {
    let flat = vec![128u8; 64 * 64 * 3];
    for kind in [MatcherKind::DiskLightglue, MatcherKind::XfeatLighterglue] {
        let at = |input_scale: f32| {
            let spec = MatcherSpec {
                input_scale,
                ..MatcherSpec::for_kind(kind)
            };
            Matcher::new(&spec).unwrap().extract(&flat, 64, 64)
        };
        let e = at(0.1).unwrap_err();
        let text = e.to_string();
        assert!(matches!(e, OnnxError::BadInput(_)), "{kind}: {text}");
        assert!(
            text.contains("64×64 image at input_scale 0.1") && text.contains("positions"),
            "{kind}: {text}"
        );
        // The smallest image `ieve match` reads still runs, flat grey included.
        let f = at(1.0).unwrap_or_else(|e| panic!("{kind}: {e}"));
        assert_eq!(f.image_size, [64, 64], "{kind}");
    }
}
