//! The `onnx` perception backend on a tiny model built here, by hand-encoding its protobuf:
//! `masks [1, 1, H, W] = Cast(Greater(red channel, 0.5))`, `labels = [62]` (int64),
//! `scores = [0.9]` — segmentation of a frame, the class map, the error messages, and the agent
//! end to end on smoke episodes without ground-truth instances.

#![expect(
    clippy::disallowed_methods,
    reason = "tests: JSON typed here or written by our own code, not a user's file"
)]

use std::path::{Path, PathBuf};
use std::sync::Arc;

use ieve_agent::classify::GoalClass;
use ieve_agent::episode_loop::{NoObserver, run_episode};
use ieve_agent::matching::{Matcher, MatcherKind, MatcherSpec};
use ieve_agent::onnx::{SETUP_COMMAND, models_dir};
use ieve_agent::perception::{NoiseSpec, Perception};
use ieve_agent::policy::{Agent, AgentError, EpisodeStart, Granted, Privileges};
use ieve_agent::segmenter::{OnnxSegSpec, SegOutputs, Segmenter};
use ieve_agent::{IeveAgent, IeveConfig, PerceptionKind};
use ieve_scenes::Category;
use ieve_sim::env::{EnvSpec, Observations, World};
use ieve_sim::episode::EpisodeDataset;
use ieve_sim::physics::VelocityAction;
use ieve_sim::{Renderer, RendererOptions};

#[path = "support/tiny_onnx.rs"]
mod tiny_onnx;
use tiny_onnx::{tiny_model, tiny_semantic_model};

// ---------------------------------------------------------------------------------------------
// Fixtures

/// A fresh folder holding `tiny.onnx` (label 62), `mismatch.onnx` (labels 62 and 63 for one
/// score), `semantic.onnx` and the class maps `chair.json` ({62: chair}), `couch.json`
/// ({63: couch}) and `class1.json` ({1: chair}).
fn fixtures(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ieve-onnx-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("tiny.onnx"), tiny_model(&[62])).unwrap();
    std::fs::write(d.join("mismatch.onnx"), tiny_model(&[62, 63])).unwrap();
    std::fs::write(d.join("semantic.onnx"), tiny_semantic_model()).unwrap();
    let map = |classes: &str| format!(r#"{{"format": "ieve-class-map/1", "classes": {classes}}}"#);
    std::fs::write(d.join("chair.json"), map(r#"{"62": "chair"}"#)).unwrap();
    std::fs::write(d.join("couch.json"), map(r#"{"63": "couch"}"#)).unwrap();
    std::fs::write(d.join("class1.json"), map(r#"{"1": "chair"}"#)).unwrap();
    d
}

fn load(spec: &OnnxSegSpec) -> Arc<Segmenter> {
    Arc::new(
        Segmenter::load(spec, &models_dir(None)).unwrap_or_else(|e| {
            panic!("{e} (the onnx perception tests need ONNX Runtime: run {SETUP_COMMAND})")
        }),
    )
}

/// 40×30 grey (below 0.5 in every channel) with a red rectangle over columns 5..=14, rows
/// 8..=19.
fn frame() -> (u32, u32, Vec<u8>, Vec<f32>) {
    let (w, h) = (40u32, 30u32);
    let mut rgb = vec![100u8; (w * h * 3) as usize];
    for row in 8..20 {
        for col in 5..15 {
            let k = ((row * w + col) * 3) as usize;
            rgb[k..k + 3].copy_from_slice(&[220, 30, 30]);
        }
    }
    (w, h, rgb, vec![2.5; (w * h) as usize])
}

fn segment(segmenter: Arc<Segmenter>) -> ieve_agent::perception::Segmentation {
    let (w, h, rgb, depth) = frame();
    let p = Perception::new(
        PerceptionKind::Onnx,
        NoiseSpec::default(),
        None,
        None,
        Some(segmenter),
        0,
    )
    .unwrap();
    p.segment(w, h, Some(&rgb), None, &depth, 0).unwrap()
}

// ---------------------------------------------------------------------------------------------
// Tests

#[test]
fn the_model_segments_the_red_rectangle_as_one_chair() {
    let d = fixtures("segment");
    let spec = OnnxSegSpec::new(d.join("tiny.onnx"), d.join("chair.json"));
    let seg = segment(load(&spec));
    assert_eq!(seg.segments.len(), 1, "{:?}", seg.segments);
    let s = &seg.segments[0];
    assert_eq!(s.category, Category::Chair);
    assert_eq!(s.bbox_px, [5, 8, 14, 19]);
    assert_eq!(s.area_px, 10 * 12);
    assert_eq!(s.mean_depth_m, 2.5);
    assert!(!s.is_goal);
    assert!(seg.segment_at(5, 8).is_some() && seg.segment_at(14, 19).is_some());
    assert!(seg.segment_at(4, 8).is_none() && seg.segment_at(15, 19).is_none());

    // Label 62 is not in this map: nothing is reported.
    let unmapped = OnnxSegSpec::new(d.join("tiny.onnx"), d.join("couch.json"));
    assert!(segment(load(&unmapped)).segments.is_empty());
    // The detection scores 0.9.
    let strict = OnnxSegSpec {
        score_threshold: 0.95,
        ..spec.clone()
    };
    assert!(segment(load(&strict)).segments.is_empty());
    let lenient = OnnxSegSpec {
        score_threshold: 0.9,
        ..spec
    };
    assert_eq!(segment(load(&lenient)).segments.len(), 1);
}

fn semantic(spec: &OnnxSegSpec, min_area_px: u32) -> OnnxSegSpec {
    OnnxSegSpec {
        outputs: SegOutputs::Semantic {
            probs: "probs".into(),
            min_area_px,
        },
        ..spec.clone()
    }
}

#[test]
fn a_semantic_model_gives_one_instance_per_connected_region() {
    let d = fixtures("semantic");
    let spec = semantic(
        &OnnxSegSpec::new(d.join("semantic.onnx"), d.join("class1.json")),
        0,
    );
    // The frame's red rectangle (10 × 12) and a separate red 3 × 3 square.
    let (w, h, mut rgb, _) = frame();
    for row in 2..5 {
        for col in 30..33 {
            let k = ((row * w + col) * 3) as usize;
            rgb[k..k + 3].copy_from_slice(&[220, 30, 30]);
        }
    }
    let s = load(&spec);
    let det = s.instances(w, h, &rgb).unwrap();
    assert_eq!(
        det.categories,
        [None, Some(Category::Chair), Some(Category::Chair)]
    );
    assert_eq!(det.scores.len(), 3);
    assert!(
        det.scores[1..].iter().all(|&p| (p - 0.9).abs() < 1e-6),
        "{:?}",
        det.scores
    );
    // Equal scores: scan order, so the square (rows 2..5) is instance 1.
    let count = |id: u32| det.ids.iter().filter(|&&i| i == id).count();
    assert_eq!((count(1), count(2)), (9, 120));
    assert_eq!(det.ids[(2 * w + 30) as usize], 1);
    assert_eq!(det.ids[(8 * w + 5) as usize], 2);

    // Regions under min_area_px go; a score threshold above 0.9 leaves none; a class map
    // without label 1 leaves none.
    let det = load(&semantic(&spec, 100)).instances(w, h, &rgb).unwrap();
    assert_eq!(det.categories, [None, Some(Category::Chair)]);
    assert_eq!(det.ids.iter().filter(|&&i| i == 1).count(), 120);
    let strict = OnnxSegSpec {
        score_threshold: 0.95,
        ..spec.clone()
    };
    assert_eq!(
        load(&strict).instances(w, h, &rgb).unwrap().categories,
        [None]
    );
    let unmapped = OnnxSegSpec {
        class_map: d.join("couch.json"),
        ..spec.clone()
    };
    assert_eq!(
        load(&unmapped).instances(w, h, &rgb).unwrap().categories,
        [None]
    );
    // Through the perception backend: the segments the agent maps.
    let seg = segment(load(&semantic(&spec, 100)));
    assert_eq!(seg.segments.len(), 1);
    assert_eq!(seg.segments[0].bbox_px, [5, 8, 14, 19]);

    // A probability tensor of one class is an error naming the model and the output.
    let e = Segmenter::load(
        &semantic(
            &OnnxSegSpec::new(d.join("tiny.onnx"), d.join("class1.json")),
            0,
        ),
        &models_dir(None),
    )
    .map(|s| s.instances(w, h, &rgb));
    let e = match e {
        Ok(r) => r.unwrap_err().to_string(),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("tiny.onnx") && e.contains("probs"), "{e}");
}

#[test]
fn errors_name_the_file_the_key_and_the_field() {
    let d = fixtures("errors");
    let err = |spec: &OnnxSegSpec| {
        Segmenter::load(spec, &models_dir(None))
            .unwrap_err()
            .to_string()
    };

    let missing = d.join("missing.onnx");
    let e = err(&OnnxSegSpec::new(missing.clone(), d.join("chair.json")));
    assert!(e.contains(&missing.display().to_string()), "{e}");

    let e = err(&OnnxSegSpec::new(d.join("tiny.onnx"), d.join("nope.json")));
    assert!(e.contains("nope.json"), "{e}");

    let bad_map = d.join("sofa.json");
    std::fs::write(
        &bad_map,
        r#"{"format": "ieve-class-map/1", "classes": {"62": "chair", "57": "sofa"}}"#,
    )
    .unwrap();
    let e = err(&OnnxSegSpec::new(d.join("tiny.onnx"), bad_map.clone()));
    assert!(
        e.contains(&bad_map.display().to_string()) && e.contains("\"57\"") && e.contains("sofa"),
        "{e}"
    );

    let bad_key = d.join("key.json");
    std::fs::write(
        &bad_key,
        r#"{"format": "ieve-class-map/1", "classes": {"chair": "chair"}}"#,
    )
    .unwrap();
    let e = err(&OnnxSegSpec::new(d.join("tiny.onnx"), bad_key.clone()));
    assert!(
        e.contains(&bad_key.display().to_string()) && e.contains("\"chair\""),
        "{e}"
    );

    // Two labels for one score: the frame's segmentation names the model and the output.
    let mismatch = d.join("mismatch.onnx");
    let s = load(&OnnxSegSpec::new(mismatch.clone(), d.join("chair.json")));
    let (w, h, rgb, _) = frame();
    let e = s.instances(w, h, &rgb).unwrap_err().to_string();
    assert!(
        e.contains(&mismatch.display().to_string()) && e.contains("labels"),
        "{e}"
    );

    // The configuration: perception onnx needs the onnx section, and its values are checked.
    let config: IeveConfig = serde_json::from_str(r#"{"perception": "onnx"}"#).unwrap();
    let e = config.validate("agent.json").unwrap_err().to_string();
    assert!(e.contains("agent.json") && e.contains("field onnx"), "{e}");
    let config: IeveConfig = serde_json::from_str(
        r#"{"perception": "onnx",
            "onnx": {"model": "m.onnx", "class_map": "c.json", "mask_threshold": 1.5}}"#,
    )
    .unwrap();
    let e = config.validate("agent.json").unwrap_err().to_string();
    assert!(e.contains("onnx.mask_threshold"), "{e}");
    assert!(
        serde_json::from_str::<IeveConfig>(
            r#"{"perception": "onnx", "onnx": {"model": "m.onnx"}}"#
        )
        .unwrap_err()
        .to_string()
        .contains("class_map")
    );
}

fn config_for(d: &Path) -> IeveConfig {
    let mut matcher = MatcherSpec::for_kind(MatcherKind::XfeatLighterglue);
    // Half-size images, as the gt-semantic end-to-end test.
    matcher.input_scale = 0.5;
    IeveConfig {
        perception: PerceptionKind::Onnx,
        onnx: Some(Box::new(OnnxSegSpec::new(
            d.join("tiny.onnx"),
            d.join("chair.json"),
        ))),
        matcher,
        ..IeveConfig::default()
    }
}

/// Delegates to the agent and records what the episode loop gave it.
struct Witness {
    inner: IeveAgent,
    privileges: Option<Privileges>,
    saw_truth: bool,
    steps: u32,
    steps_with_rgb: u32,
}

impl Agent for Witness {
    fn privileges(&self) -> Privileges {
        self.inner.privileges()
    }
    fn reset(&mut self, start: &EpisodeStart) -> Result<(), AgentError> {
        self.privileges = Some(self.inner.privileges());
        self.saw_truth |= !start.goal_image.instance.is_empty()
            || start.category_table.is_some()
            || start.goal_object_id.is_some();
        self.inner.reset(start)
    }
    fn wants_rgb(&self) -> bool {
        self.inner.wants_rgb()
    }
    fn act(&mut self, obs: &Observations, granted: &Granted) -> Result<VelocityAction, AgentError> {
        self.saw_truth |= obs.instance.is_some() || granted.oracle.is_some();
        self.steps += 1;
        self.steps_with_rgb += obs.rgb.is_some() as u32;
        self.inner.act(obs, granted)
    }
}

#[test]
fn the_agent_runs_smoke_episodes_on_the_model_without_ground_truth() {
    let d = fixtures("agent");
    let config = config_for(&d);
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let matcher = Matcher::new(&config.matcher).unwrap_or_else(|e| {
        panic!("the onnx end-to-end test needs the XFeat + LighterGlue models: {e} (run {SETUP_COMMAND})")
    });
    let matcher = Some(Arc::new(matcher));
    // Loaded once, shared by the episodes, as `ieve run` does.
    let segmenter = Segmenter::for_config(&config).unwrap_or_else(|e| panic!("{e}"));
    assert!(segmenter.is_some());
    let data = EpisodeDataset::read(repo.join("scenes/smoke/episodes/smoke")).unwrap();
    let spec = EnvSpec {
        max_steps: 60,
        ..EnvSpec::default()
    };
    let mut renderer = Renderer::new(&RendererOptions::default()).unwrap();
    let mut eps: Vec<_> = data.episodes.iter().collect();
    eps.sort_by(|a, b| (&a.scene_id, &a.episode_id).cmp(&(&b.scene_id, &b.episode_id)));
    let first_scene = eps[0].scene_id.clone();
    let world = Arc::new(
        World::new(
            ieve_scenes::load_scene(&repo.join(&first_scene)).unwrap(),
            &spec,
        )
        .unwrap(),
    );
    let gpu = Arc::new(renderer.upload(&world.scene).unwrap());
    let (mut matcher_steps, mut chairs) = (0, 0);
    for e in eps.iter().filter(|e| e.scene_id == first_scene).take(2) {
        let inner =
            IeveAgent::new(config.clone(), matcher.clone(), segmenter.clone(), None).unwrap();
        let mut agent = Witness {
            inner,
            privileges: None,
            saw_truth: false,
            steps: 0,
            steps_with_rgb: 0,
        };
        let goal = data.goal(e).unwrap();
        let r = run_episode(
            &world,
            &gpu,
            &spec,
            &mut renderer,
            e,
            goal,
            &mut agent,
            &mut NoObserver,
        );
        assert!(r.error.is_none(), "episode {}: {:?}", r.episode_id, r.error);
        assert!(
            r.stopped || r.steps == spec.max_steps,
            "episode {} ended early",
            r.episode_id
        );
        assert_eq!(agent.privileges, Some(Privileges::default()));
        assert!(
            !agent.saw_truth,
            "episode {}: ground truth reached the agent",
            r.episode_id
        );
        assert_eq!(agent.steps, r.steps);
        assert_eq!(agent.steps_with_rgb, agent.steps, "colour every step");
        let report = agent.inner.report().unwrap();
        assert_eq!(report.perception, PerceptionKind::Onnx);
        assert_eq!(report.trace.len() as u32, r.steps);
        matcher_steps += report.matcher_steps;
        chairs += (report.goal_class == GoalClass::Category(Category::Chair)) as u32;
    }
    // The goal image is classified from the model's segmentation (chairs are all it knows).
    assert!(chairs > 0, "no goal image was classified as a chair");
    // Lit surfaces are "chairs" to this model: candidates appear and the matcher runs.
    assert!(matcher_steps > 0, "the matcher never ran");
}

/// A 96×96 grey goal image with a red square over columns and rows `lo..hi`.
fn goal_image(lo: u32, hi: u32) -> ieve_sim::render::Frame {
    let (w, h) = (96u32, 96u32);
    let mut rgb = vec![100u8; (w * h * 3) as usize];
    for row in lo..hi {
        for col in lo..hi {
            let k = ((row * w + col) * 3) as usize;
            rgb[k..k + 3].copy_from_slice(&[220, 30, 30]);
        }
    }
    ieve_sim::render::Frame {
        width: w,
        height: h,
        rgb: Some(rgb),
        depth_m: vec![2.0; (w * h) as usize],
        instance: Vec::new(),
        drawn_triangles: 0,
    }
}

#[test]
fn mod_iins_goal_mask_is_the_models_instance_at_the_goal_images_centre() {
    use ieve_agent::mod_iin::{GoalMaskOrigin, ModIinAgent, ModIinConfig};
    let d = fixtures("mod-iin");
    let mut matcher = MatcherSpec::for_kind(MatcherKind::XfeatLighterglue);
    matcher.max_keypoints = 256;
    let config = ModIinConfig {
        perception: PerceptionKind::Onnx,
        onnx: Some(Box::new(OnnxSegSpec::new(
            d.join("tiny.onnx"),
            d.join("chair.json"),
        ))),
        matcher,
        ..ModIinConfig::default()
    };
    // Without its model the config is refused, naming the field.
    let e = ModIinConfig {
        onnx: None,
        ..config.clone()
    }
    .validate()
    .unwrap_err();
    assert!(e.contains("field onnx"), "{e}");
    // It asks for no ground truth: the mask comes from the model on colour alone.
    let p = config.privileges();
    assert!(!p.ground_truth_instances && !p.category_table && !p.goal_object_id);
    let segmenter = Segmenter::for_mod_iin(&config).unwrap_or_else(|e| panic!("{e}"));
    assert!(segmenter.is_some(), "perception onnx loads the model");
    let matcher = Arc::new(Matcher::new(&config.matcher).unwrap_or_else(|e| {
        panic!("needs the XFeat + LighterGlue models: {e} (run {SETUP_COMMAND})")
    }));
    let mut agent = ModIinAgent::new(config.clone(), matcher)
        .unwrap()
        .with_segmenter(segmenter);
    let camera = ieve_sim::render::CameraSpec::agent();
    let embodiment = ieve_sim::physics::EmbodimentSpec::default();
    fn start<'a>(
        goal_image: &'a ieve_sim::render::Frame,
        camera: &'a ieve_sim::render::CameraSpec,
        embodiment: &'a ieve_sim::physics::EmbodimentSpec,
    ) -> EpisodeStart<'a> {
        EpisodeStart {
            episode_id: "0",
            scene_id: "s",
            goal_image,
            goal_hfov_deg: 60.0,
            camera,
            embodiment,
            max_steps: 10,
            category_table: None,
            goal_object_id: None,
            seed: 1,
        }
    }
    let mut origin = |goal: &ieve_sim::render::Frame| {
        agent.reset(&start(goal, &camera, &embodiment)).unwrap();
        agent.goal_mask_origin()
    };
    // The red square covers the centre: the model's instance is the mask (its 30 × 30 pixels).
    assert_eq!(
        origin(&goal_image(33, 63)),
        Some(GoalMaskOrigin::Segment { area_px: 900 })
    );
    // Off the centre, no instance contains it: Detic's central crop.
    assert_eq!(
        origin(&goal_image(2, 20)),
        Some(GoalMaskOrigin::CentralCrop)
    );
    // Without a loaded model, the episode fails naming it, not silently unmasked.
    let mut bare = ModIinAgent::new(
        config.clone(),
        Arc::new(Matcher::new(&config.matcher).unwrap()),
    )
    .unwrap();
    let e = bare
        .reset(&start(&goal_image(33, 63), &camera, &embodiment))
        .unwrap_err();
    assert!(e.0.contains("goal mask"), "{}", e.0);
}
