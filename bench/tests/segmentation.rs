//! `ieve seg evaluate`'s measurement end to end on a dataset written here and the tiny semantic
//! model of `agent/tests/support/tiny_onnx.rs` (class 1 wherever the red channel exceeds 0.5):
//! the model's one region over two touching chairs is one detection, so one chair is missed
//! (and the noise model fitted to that).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use ieve_agent::config::ClassifySpec;
use ieve_agent::onnx::{SETUP_COMMAND, models_dir};
use ieve_agent::segmenter::{OnnxSegSpec, SegOutputs, Segmenter};
use ieve_bench::segmentation::{evaluate, report_md};
use ieve_scenes::Category;
use image::{GrayImage, ImageBuffer, Luma, RgbImage};

#[path = "../../agent/tests/support/tiny_onnx.rs"]
mod tiny_onnx;

const W: u32 = 40;
const H: u32 = 30;

/// A frame with red over columns `cols`, rows 8..20; ground truth: instance ids per column.
fn write_frame(d: &Path, name: &str, cols: std::ops::Range<u32>, id_of_col: impl Fn(u32) -> u16) {
    let mut rgb = RgbImage::from_pixel(W, H, image::Rgb([100, 100, 100]));
    let mut sem = GrayImage::new(W, H);
    let mut inst: ImageBuffer<Luma<u16>, Vec<u16>> = ImageBuffer::new(W, H);
    for y in 8..20 {
        for x in cols.clone() {
            rgb.put_pixel(x, y, image::Rgb([220, 30, 30]));
            sem.put_pixel(x, y, Luma([1]));
            inst.put_pixel(x, y, Luma([id_of_col(x)]));
        }
    }
    rgb.save(d.join(format!("{name}.png"))).unwrap();
    sem.save(d.join(format!("{name}_sem.png"))).unwrap();
    inst.save(d.join(format!("{name}_inst.png"))).unwrap();
}

fn dataset() -> PathBuf {
    let d = std::env::temp_dir().join(format!("ieve-seg-eval-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    // Frame 0: one chair (10 × 12). Frame 1: two touching chairs, 4 and 6 columns wide.
    write_frame(&d, "a", 5..15, |_| 5);
    write_frame(&d, "b", 5..15, |x| if x < 9 { 6 } else { 7 });
    // Frame 2: nothing in view.
    write_frame(&d, "c", 0..0, |_| 0);
    // The instances' mean depths (for the noise fit).
    let row = |n: &str, instances: &str| {
        format!(
            r#"{{"image": "{n}.png", "semantic": "{n}_sem.png", "instance": "{n}_inst.png", "scene": "s", "instances": [{instances}]}}"#
        )
    };
    std::fs::write(
        d.join("index.jsonl"),
        format!(
            "{}\n{}\n{}\n",
            row("a", r#"{"id": 5, "depth_m": 2.0}"#),
            row(
                "b",
                r#"{"id": 6, "depth_m": 3.0}, {"id": 7, "depth_m": 3.0}"#
            ),
            row("c", "")
        ),
    )
    .unwrap();
    // Goal images: a large centred red box (a chair), and nothing at all.
    let mut goal = RgbImage::from_pixel(W, H, image::Rgb([100, 100, 100]));
    for y in 5..25 {
        for x in 12..28 {
            goal.put_pixel(x, y, image::Rgb([220, 30, 30]));
        }
    }
    goal.save(d.join("goal_chair.png")).unwrap();
    RgbImage::from_pixel(W, H, image::Rgb([100, 100, 100]))
        .save(d.join("goal_none.png"))
        .unwrap();
    std::fs::write(
        d.join("goals.jsonl"),
        "{\"image\": \"goal_chair.png\", \"category\": \"chair\"}\n\
         {\"image\": \"goal_none.png\", \"category\": \"sofa\"}\n",
    )
    .unwrap();
    std::fs::write(d.join("semantic.onnx"), tiny_onnx::tiny_semantic_model()).unwrap();
    std::fs::write(
        d.join("class1.json"),
        r#"{"format": "ieve-class-map/1", "classes": {"1": "chair"}}"#,
    )
    .unwrap();
    d
}

#[test]
fn touching_chairs_merge_into_one_detection_and_cost_recall() {
    let d = dataset();
    let spec = OnnxSegSpec {
        outputs: SegOutputs::Semantic {
            probs: "probs".into(),
            min_area_px: 0,
        },
        ..OnnxSegSpec::new(d.join("semantic.onnx"), d.join("class1.json"))
    };
    let load = |spec: &OnnxSegSpec| {
        Segmenter::load(spec, &models_dir(None))
            .unwrap_or_else(|e| panic!("{e} (needs ONNX Runtime: run {SETUP_COMMAND})"))
    };
    let segmenter = Arc::new(load(&spec));
    let ranked = load(&spec);
    let e = evaluate(
        &d,
        segmenter,
        &ranked,
        0.5,
        0,
        None,
        &ClassifySpec::default(),
    )
    .unwrap();
    assert_eq!(e.frames, 3);
    let chair = &e.categories[Category::Chair.index()];
    assert_eq!((chair.truth, chair.detections), (3, 2));
    // Frame a: IoU 1. Frame b: the region over both chairs has IoU 72/120 = 0.6 with the wider
    // one and 0.4 with the other: two of three found at IoU 0.5 and 0.55 and 0.6, one of three
    // from 0.65 (101-point AP: 67/101 and 34/101).
    let (two, one) = (67.0 / 101.0, 34.0 / 101.0);
    assert!((chair.ap50.unwrap() - two).abs() < 1e-9, "{:?}", chair.ap50);
    assert!((chair.ap75.unwrap() - one).abs() < 1e-9, "{:?}", chair.ap75);
    let ap = (3.0 * two + 7.0 * one) / 10.0;
    assert!((chair.ap.unwrap() - ap).abs() < 1e-9, "{:?}", chair.ap);
    assert_eq!(chair.precision_at_operating, Some(1.0));
    assert!((chair.recall_at_operating.unwrap() - 2.0 / 3.0).abs() < 1e-9);
    // Only chairs have ground truth: the mean is the chairs'.
    assert_eq!(e.mean_ap, chair.ap);
    assert!(
        e.categories
            .iter()
            .filter(|c| c.category != Category::Chair)
            .all(|c| c.ap.is_none())
    );
    // The goal images: the chair is classified, the empty image is not (and is a sofa).
    assert_eq!((e.goals, e.goal_unclassified), (2, 1));
    assert_eq!(e.goal_accuracy, Some(0.5));
    assert_eq!(e.goal_by_category["chair"], [1, 1, 0]);
    assert_eq!(e.goal_by_category["couch"], [1, 0, 1]);
    assert!(e.ms_per_frame_median > 0.0);
    let md = report_md(&e);
    assert!(md.contains("| chair | 3 | 2 | 0.663 |"), "{md}");
    // The noise fit: the narrow chair (48 px) is the one miss; nothing false in any of the
    // three frames (the empty one included).
    let fit = e.noise_fit.as_ref().expect("the index has depths");
    assert_eq!((fit.instances, fit.missed), (3, 1));
    assert_eq!((fit.frames, fit.frames_with_false_positive), (3, 0));
    assert_eq!(fit.spec.false_positive_rate, 0.0);
    assert_eq!(fit.chairs_and_couches_found, 2);
    assert_eq!(fit.spec.confusion_chair_couch, 0.0);
    assert!(fit.log_likelihood_fitted >= fit.log_likelihood_default);
    assert!(md.contains("`noisy-semantic` fitted"), "{md}");

    // A frame that names a missing image is an error naming it.
    std::fs::write(
        d.join("index.jsonl"),
        r#"{"image": "nope.png", "semantic": "a_sem.png", "instance": "a_inst.png"}"#,
    )
    .unwrap();
    let err = evaluate(
        &d,
        Arc::new(load(&spec)),
        &ranked,
        0.5,
        0,
        None,
        &ClassifySpec::default(),
    )
    .unwrap_err();
    assert!(format!("{err:#}").contains("nope.png"), "{err:#}");
}
