//! The ONNX matcher against the PyTorch reference (fixtures made by
//! scripts/models/make_fixtures.py from a render of our world and a known homography).

use std::collections::HashSet;
use std::path::Path;

use ieve_agent::matching::{Features, Matcher, MatcherKind, MatcherSpec};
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

fn matcher(kind: MatcherKind) -> Matcher {
    Matcher::new(&MatcherSpec::for_kind(kind)).unwrap_or_else(|e| panic!("{e}"))
}

fn check_against_reference(kind: MatcherKind, min_within_3px: f64) {
    let r = reference();
    let rv = &r[kind.name()];
    let h: Vec<Vec<f64>> = serde_json::from_value(r["homography_a_to_b"].clone()).unwrap();
    let m = matcher(kind);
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
        assert!(
            share >= 0.98,
            "{kind}: {:.1}% of the reference keypoints",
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
        "{kind}: {} / {} keypoints, {} matches ({} in the reference), {:.1}% of the reference \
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
        reproduced >= 0.98,
        "{kind}: {:.1}% of the reference matches",
        reproduced * 100.0
    );
    assert!(
        within >= min_within_3px,
        "{kind}: {:.1}% within 3 px",
        within * 100.0
    );
    assert!(got.len() as f64 <= theirs.len() as f64 * 1.02 + 2.0);
}

#[test]
fn disk_lightglue_reproduces_the_pytorch_reference() {
    check_against_reference(MatcherKind::DiskLightglue, 0.95);
}

#[test]
fn xfeat_lighterglue_reproduces_the_pytorch_reference() {
    // XFeat's own PyTorch matches on this pair are 94.5% within 3 px (reference.json).
    check_against_reference(MatcherKind::XfeatLighterglue, 0.93);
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
