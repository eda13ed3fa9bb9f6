//! The `onnx` perception backend on a tiny model built here, by hand-encoding its protobuf:
//! `masks [1, 1, H, W] = Cast(Greater(red channel, 0.5))`, `labels = [62]` (int64),
//! `scores = [0.9]` — segmentation of a frame, the class map, the error messages, and the agent
//! end to end on smoke episodes without ground-truth instances.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use ieve_agent::classify::GoalClass;
use ieve_agent::episode_loop::{NoObserver, run_episode};
use ieve_agent::matching::{Matcher, MatcherKind, MatcherSpec};
use ieve_agent::onnx::{SETUP_COMMAND, models_dir};
use ieve_agent::perception::{NoiseSpec, Perception};
use ieve_agent::policy::{Agent, AgentError, EpisodeStart, Granted, Privileges};
use ieve_agent::segmenter::{OnnxSegSpec, Segmenter};
use ieve_agent::{IeveAgent, IeveConfig, PerceptionKind};
use ieve_scenes::Category;
use ieve_sim::env::{EnvSpec, Observations, World};
use ieve_sim::episode::EpisodeDataset;
use ieve_sim::physics::VelocityAction;
use ieve_sim::{Renderer, RendererOptions};

// ---------------------------------------------------------------------------------------------
// A minimal protobuf writer and the ONNX messages the model needs (field numbers from onnx.proto)

fn varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push(v as u8 | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

/// A message under construction: fields appended in order.
#[derive(Default)]
struct Msg(Vec<u8>);

impl Msg {
    fn int(mut self, field: u32, v: i64) -> Msg {
        varint(&mut self.0, (field as u64) << 3);
        varint(&mut self.0, v as u64);
        self
    }
    fn bytes(mut self, field: u32, b: &[u8]) -> Msg {
        varint(&mut self.0, (field as u64) << 3 | 2);
        varint(&mut self.0, b.len() as u64);
        self.0.extend_from_slice(b);
        self
    }
    fn str(self, field: u32, s: &str) -> Msg {
        self.bytes(field, s.as_bytes())
    }
    fn msg(self, field: u32, m: Msg) -> Msg {
        self.bytes(field, &m.0)
    }
}

const FLOAT: i64 = 1;
const INT64: i64 = 7;

/// TensorProto: dims 1, data_type 2, name 8, raw_data 9 (little-endian).
fn tensor(name: &str, data_type: i64, dims: &[i64], raw: &[u8]) -> Msg {
    let mut m = Msg::default();
    for &d in dims {
        m = m.int(1, d);
    }
    m.int(2, data_type).str(8, name).bytes(9, raw)
}

fn i64s(v: &[i64]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

fn f32s(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

/// ValueInfoProto { name 1, type 2: TypeProto { tensor_type 1: { elem_type 1, shape 2 } } };
/// dims are numbers or symbolic names.
fn value_info(name: &str, elem_type: i64, dims: &[&str]) -> Msg {
    let mut shape = Msg::default();
    for d in dims {
        let dim = match d.parse::<i64>() {
            Ok(v) => Msg::default().int(1, v),
            Err(_) => Msg::default().str(2, d),
        };
        shape = shape.msg(1, dim);
    }
    let tensor_type = Msg::default().int(1, elem_type).msg(2, shape);
    Msg::default()
        .str(1, name)
        .msg(2, Msg::default().msg(1, tensor_type))
}

/// NodeProto: input 1, output 2, op_type 4, attribute 5.
fn node(op: &str, inputs: &[&str], outputs: &[&str], attributes: Vec<Msg>) -> Msg {
    let mut m = Msg::default();
    for i in inputs {
        m = m.str(1, i);
    }
    for o in outputs {
        m = m.str(2, o);
    }
    m = m.str(4, op);
    for a in attributes {
        m = m.msg(5, a);
    }
    m
}

/// AttributeProto: name 1, i 3, t 5, type 20 (INT = 2, TENSOR = 4).
fn attr_int(name: &str, v: i64) -> Msg {
    Msg::default().str(1, name).int(3, v).int(20, 2)
}

fn attr_tensor(name: &str, t: Msg) -> Msg {
    Msg::default().str(1, name).msg(5, t).int(20, 4)
}

/// The tiny segmenter: every pixel whose red channel exceeds 0.5 is one detection of each label
/// in `labels`, all scoring 0.9 (`labels` of another length than one disagrees with `scores`).
fn tiny_model(labels: &[i64]) -> Vec<u8> {
    let n = labels.len() as i64;
    let graph = Msg::default()
        .msg(
            1,
            node(
                "Slice",
                &["image", "starts", "ends", "axes"],
                &["red"],
                vec![],
            ),
        )
        .msg(1, node("Greater", &["red", "half"], &["lit"], vec![]))
        .msg(
            1,
            node("Cast", &["lit"], &["masks"], vec![attr_int("to", FLOAT)]),
        )
        .msg(
            1,
            node(
                "Constant",
                &[],
                &["labels"],
                vec![attr_tensor("value", tensor("", INT64, &[n], &i64s(labels)))],
            ),
        )
        .msg(
            1,
            node(
                "Constant",
                &[],
                &["scores"],
                vec![attr_tensor("value", tensor("", FLOAT, &[1], &f32s(&[0.9])))],
            ),
        )
        .str(2, "tiny-segmenter")
        .msg(5, tensor("starts", INT64, &[1], &i64s(&[0])))
        .msg(5, tensor("ends", INT64, &[1], &i64s(&[1])))
        .msg(5, tensor("axes", INT64, &[1], &i64s(&[1])))
        .msg(5, tensor("half", FLOAT, &[], &f32s(&[0.5])))
        .msg(11, value_info("image", FLOAT, &["1", "3", "H", "W"]))
        .msg(12, value_info("labels", INT64, &[&n.to_string()]))
        .msg(12, value_info("scores", FLOAT, &["1"]))
        .msg(12, value_info("masks", FLOAT, &["1", "1", "H", "W"]));
    // ModelProto: ir_version 1, producer_name 2, graph 7, opset_import 8 { domain 1, version 2 }.
    Msg::default()
        .int(1, 8)
        .str(2, "ieve-tests")
        .msg(7, graph)
        .msg(8, Msg::default().str(1, "").int(2, 17))
        .0
}

// ---------------------------------------------------------------------------------------------
// Fixtures

/// A fresh folder holding `tiny.onnx` (label 62), `mismatch.onnx` (labels 62 and 63 for one
/// score) and the class maps `chair.json` ({62: chair}) and `couch.json` ({63: couch}).
fn fixtures(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ieve-onnx-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("tiny.onnx"), tiny_model(&[62])).unwrap();
    std::fs::write(d.join("mismatch.onnx"), tiny_model(&[62, 63])).unwrap();
    let map = |classes: &str| format!(r#"{{"format": "ieve-class-map/1", "classes": {classes}}}"#);
    std::fs::write(d.join("chair.json"), map(r#"{"62": "chair"}"#)).unwrap();
    std::fs::write(d.join("couch.json"), map(r#"{"63": "couch"}"#)).unwrap();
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
