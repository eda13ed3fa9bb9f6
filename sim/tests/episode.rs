//! Episode datasets: habitat's exact file shape parses, write → read round-trips, every
//! validation error names the file and the episode or goal and field.

#![expect(
    clippy::disallowed_methods,
    reason = "tests: JSON typed here or written by our own code, not a user's file"
)]

use std::f32::consts::{FRAC_PI_2, PI};
use std::fs;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use flate2::Compression;
use flate2::read::GzDecoder;
use flate2::write::GzEncoder;
use glam::{Quat, Vec3};
use ieve_scenes::annotation::ANNOTATION_FORMAT;
use ieve_scenes::{Annotation, Category, Instance, Obb};
use ieve_sim::episode::{
    Checks, Episode, EpisodeDataset, EpisodeError, InvalidValue, JsonError, Location, Problem,
    SceneContent, rotation_from_yaw, scene_basename, yaw_from_rotation,
};

/// The real episode of iin-task.md, in habitat's content-file shape, values verbatim.
const EXAMPLE_EPISODE: &str = r#"{"episode_id":"331","scene_id":"hm3d_v0.2/minival/00800-TEEsavR23oF/TEEsavR23oF.basis.glb",
 "start_position":[-5.96575,3.16338,-3.32087],"start_rotation":[0,0.89066,0,0.45468],
 "info":{"geodesic_distance":5.6693,"euclidean_distance":4.5970},
 "goals":[],"object_category":"tv_monitor","goal_object_id":"10","goal_image_id":0}"#;

const EXAMPLE_GOALS: &str = r#""goals":{"TEEsavR23oF_10":{"position":[-0.15094,4.30008,-4.85290],"object_id":10,
  "object_name":"tv_10","object_category":"tv_monitor","object_surface_area":2.3080,
  "view_points":[{"agent_state":{"position":[-0.14953,3.16338,-5.55290],
                  "rotation":[0.0,0.99999,-0.0,0.00101]},"iou":1.02098}],
  "image_goals":[{"position":[-1.30001,4.40320,-5.81708],
                  "rotation":[-0.02718,-0.91455,-0.06234,0.39871],
                  "frame_coverage":0.25212,"object_coverage":0.85794,
                  "hfov":65,"image_dimensions":[512,512]}]}}"#;

const SCENE: &str = "TEEsavR23oF";

fn example_content() -> String {
    format!("{{\"episodes\":[{EXAMPLE_EPISODE}],\n{EXAMPLE_GOALS}}}")
}

/// A fresh, empty temporary folder for one test.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("ieve-episode-{}-{name}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    fs::create_dir_all(&dir).expect("create temp dir");
    dir
}

fn gzip(path: &Path, text: &str) {
    fs::create_dir_all(path.parent().expect("parent")).expect("mkdir");
    let mut gz = GzEncoder::new(fs::File::create(path).expect("create"), Compression::fast());
    gz.write_all(text.as_bytes()).expect("write");
    gz.finish().expect("finish");
}

fn gunzip(path: &Path) -> String {
    let mut text = String::new();
    GzDecoder::new(fs::File::open(path).expect("open"))
        .read_to_string(&mut text)
        .expect("gunzip");
    text
}

/// A split `val_mini` whose one content file is `content`; returns (split dir, content path).
fn split_with(name: &str, content: &str) -> (PathBuf, PathBuf) {
    let split = temp_dir(name).join("val_mini");
    gzip(&split.join("val_mini.json.gz"), r#"{"episodes": []}"#);
    let content_path = split.join("content").join(format!("{SCENE}.json.gz"));
    gzip(&content_path, content);
    (split, content_path)
}

/// The example content with one substring replaced (which must occur exactly once).
fn example_with(from: &str, to: &str) -> String {
    let text = example_content();
    assert_eq!(text.matches(from).count(), 1, "{from:?} must occur once");
    text.replacen(from, to, 1)
}

fn read_err(name: &str, content: &str, checks: &Checks<'_>) -> (EpisodeError, PathBuf) {
    let (split, content_path) = split_with(name, content);
    match EpisodeDataset::read_with(&split, checks) {
        Ok(_) => panic!("{name}: read should fail"),
        Err(e) => (e, content_path),
    }
}

fn annotation_with(instances: Vec<Instance>) -> Annotation {
    Annotation {
        format: ANNOTATION_FORMAT.into(),
        scene: SCENE.into(),
        seed: None,
        glb: format!("{SCENE}.glb"),
        rooms: Vec::new(),
        doorways: Vec::new(),
        instances,
    }
}

fn instance(id: u32, class: &str, category: Option<Category>) -> Instance {
    Instance {
        id,
        name: format!("{class}_{id}"),
        class: class.into(),
        category,
        variant: None,
        room: None,
        obb: Obb {
            center: Vec3::new(-0.15094, 4.30008, -4.8529),
            half_extents: Vec3::splat(0.5),
            rotation: Quat::IDENTITY,
        },
        surface_area_m2: 2.308,
        identical_to: None,
    }
}

/// Asserts an `Invalid` error: its file, location, field and (by the closure) its problem;
/// and that the message names the file, the location and the field.
fn assert_invalid(
    e: &EpisodeError,
    file: &Path,
    location: &Location,
    field: &str,
    problem: impl Fn(&Problem) -> bool,
) {
    let EpisodeError::Invalid(invalid) = e else {
        panic!("expected an Invalid error, got {e}");
    };
    let InvalidValue {
        path,
        location: l,
        field: f,
        problem: p,
    } = invalid.as_ref();
    assert_eq!(path, file, "{e}");
    assert_eq!(l, location, "{e}");
    assert_eq!(f, field, "{e}");
    assert!(problem(p), "unexpected problem in {e}");
    let msg = e.to_string();
    assert!(msg.contains(&file.display().to_string()), "{msg}");
    assert!(msg.contains(field), "{msg}");
    match location {
        Location::Episode { episode_id, .. } => assert!(msg.contains(episode_id.as_str()), "{msg}"),
        Location::Goal { key } => assert!(msg.contains(key.as_str()), "{msg}"),
        Location::File => {}
    }
}

fn episode_331() -> Location {
    Location::Episode {
        index: 0,
        episode_id: "331".into(),
    }
}

fn goal_10() -> Location {
    Location::Goal {
        key: format!("{SCENE}_10"),
    }
}

#[test]
fn example_file_parses_with_its_values() {
    let (split, _) = split_with("example", &example_content());
    let ds = EpisodeDataset::read(&split).expect("read example");
    assert_eq!(ds.episodes.len(), 1);
    let ep = &ds.episodes[0];
    assert_eq!(ep.episode_id, "331");
    assert_eq!(
        ep.scene_id,
        "hm3d_v0.2/minival/00800-TEEsavR23oF/TEEsavR23oF.basis.glb"
    );
    assert_eq!(ep.scene_name(), SCENE);
    assert_eq!(ep.start_position, [-5.96575, 3.16338, -3.32087]);
    assert_eq!(ep.start_rotation, [0.0, 0.89066, 0.0, 0.45468]);
    assert_eq!(ep.info.geodesic_distance, 5.6693);
    assert_eq!(ep.info.euclidean_distance, 4.5970);
    assert!(ep.info.extra.is_empty() && ep.extra.is_empty() && ep.goals.is_empty());
    assert_eq!(ep.object_category, "tv_monitor");
    assert_eq!(ep.goal_object_id, "10");
    assert_eq!(ep.goal_image_id, 0);
    assert_eq!(ep.goal_key(), "TEEsavR23oF_10");
    let expected_yaw = 2.0 * 0.89066f32.atan2(0.45468);
    assert!((ep.start_yaw_rad() - expected_yaw).abs() < 1e-6);

    let (goal, image) = ds.goal_and_image(ep).expect("goal resolves");
    assert_eq!(goal.position, [-0.15094, 4.30008, -4.85290]);
    assert_eq!(goal.object_id, 10);
    assert_eq!(goal.object_name, "tv_10");
    assert_eq!(goal.object_category, "tv_monitor");
    assert_eq!(goal.object_surface_area, 2.3080);
    assert_eq!(goal.view_points.len(), 1);
    let vp = &goal.view_points[0];
    assert_eq!(vp.agent_state.position, [-0.14953, 3.16338, -5.55290]);
    assert_eq!(vp.agent_state.rotation, [0.0, 0.99999, -0.0, 0.00101]);
    assert_eq!(vp.iou, 1.02098);
    assert_eq!(image.position, [-1.30001, 4.40320, -5.81708]);
    assert_eq!(image.rotation, [-0.02718, -0.91455, -0.06234, 0.39871]);
    assert_eq!(image.frame_coverage, 0.25212);
    assert_eq!(image.object_coverage, 0.85794);
    assert_eq!(image.hfov, 65.0);
    assert_eq!(image.image_dimensions, [512, 512]);

    // The split file path itself reads the same.
    let by_file = EpisodeDataset::read(split.join("val_mini.json.gz")).expect("read by file");
    assert_eq!(by_file, ds);
    // A single content file reads on its own.
    let content = SceneContent::read(
        split.join("content").join("TEEsavR23oF.json.gz"),
        &Checks::new(),
    )
    .expect("read content");
    assert_eq!(content.episodes, ds.episodes);
    assert_eq!(content.goals, ds.goals);
}

#[test]
fn example_passes_scene_and_annotation_checks() {
    let (split, _) = split_with("checks-ok", &example_content());
    let checks = Checks::new().with_known_scenes(["TEEsavR23oF"]);
    EpisodeDataset::read_with(&split, &checks).expect("known scene");
    let checks = Checks::new().with_scene_resolver(|id| id.ends_with("TEEsavR23oF.basis.glb"));
    EpisodeDataset::read_with(&split, &checks).expect("resolver");
    let annotation = annotation_with(vec![instance(10, "tv", Some(Category::Tv))]);
    let checks = Checks::new().with_annotations([&annotation]);
    EpisodeDataset::read_with(&split, &checks).expect("annotation");
}

/// A two-scene dataset in our naming, with habitat extras, fractional and integral hfov.
fn two_scene_dataset(name: &str) -> EpisodeDataset {
    let (split, _) = split_with(
        &format!("{name}-src"),
        &example_with(
            r#""goal_image_id":0}"#,
            r#""goal_image_id":0,"scene_dataset_config":"hm3d.scene_dataset_config.json","shortest_paths":null}"#,
        )
        .replace(
            r#""euclidean_distance":4.5970}"#,
            r#""euclidean_distance":4.5970,"closest_goal_object_id":10}"#,
        )
        .replace(r#""object_id":10,"#, r#""object_id":10,"radius":null,"room_id":3,"#),
    );
    let mut ds = EpisodeDataset::read(&split).expect("read");
    assert_eq!(ds.episodes[0].extra.len(), 2);
    assert_eq!(ds.episodes[0].info.extra.len(), 1);
    assert_eq!(ds.goals[&format!("{SCENE}_10")].extra.len(), 2);

    let mut goal = ds.goals[&format!("{SCENE}_10")].clone();
    goal.object_id = 7;
    goal.object_name = "sofa_7".into();
    goal.object_category = "sofa".into();
    goal.extra.clear();
    let mut second = goal.image_goals[0];
    second.hfov = 60.5;
    goal.image_goals.push(second);
    ds.goals.insert("val-003_7".into(), goal);
    for (i, yaw) in [0.3f32, -2.0, 3.0].into_iter().enumerate() {
        let mut ep: Episode = ds.episodes[0].clone();
        ep.episode_id = i.to_string();
        ep.scene_id = "scenes/val/val-003.glb".into();
        ep.set_start_yaw_rad(yaw);
        ep.start_position = [1.0 + i as f32 * 0.123_456_7, 0.0, -2.5];
        ep.object_category = "sofa".into();
        ep.goal_object_id = "7".into();
        ep.goal_image_id = (i % 2) as u32;
        ep.extra.clear();
        ds.episodes.push(ep);
    }
    // Canonical order: scenes sorted by basename (TEEsavR23oF < val-003).
    ds
}

fn files_under(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for entry in fs::read_dir(dir).expect("read_dir") {
        let path = entry.expect("entry").path();
        if path.is_dir() {
            out.extend(files_under(&path));
        } else {
            out.push(path);
        }
    }
    out.sort();
    out
}

#[test]
fn write_read_round_trips_by_value_and_byte() {
    let ds = two_scene_dataset("round");
    let root_a = temp_dir("round-a");
    let split_file = ds.write(&root_a, "val").expect("write a");
    assert_eq!(split_file, root_a.join("val").join("val.json.gz"));
    let back = EpisodeDataset::read(root_a.join("val")).expect("read a");
    assert_eq!(back, ds, "value round trip");

    let root_b = temp_dir("round-b");
    back.write(&root_b, "val").expect("write b");
    let (files_a, files_b) = (files_under(&root_a), files_under(&root_b));
    let rel = |root: &Path, files: &[PathBuf]| -> Vec<PathBuf> {
        files
            .iter()
            .map(|f| f.strip_prefix(root).expect("prefix").to_path_buf())
            .collect()
    };
    assert_eq!(rel(&root_a, &files_a), rel(&root_b, &files_b));
    assert_eq!(
        rel(&root_a, &files_a),
        vec![
            PathBuf::from("val/content/TEEsavR23oF.json.gz"),
            PathBuf::from("val/content/val-003.json.gz"),
            PathBuf::from("val/val.json.gz"),
        ]
    );
    for (a, b) in files_a.iter().zip(&files_b) {
        assert_eq!(
            fs::read(a).expect("a"),
            fs::read(b).expect("b"),
            "{}",
            a.display()
        );
    }
    // Writing again over the same folder gives the same bytes (and leaves no temp files).
    let before: Vec<Vec<u8>> = files_a.iter().map(|f| fs::read(f).expect("read")).collect();
    ds.write(&root_a, "val").expect("rewrite");
    assert_eq!(files_under(&root_a), files_a);
    let after: Vec<Vec<u8>> = files_a.iter().map(|f| fs::read(f).expect("read")).collect();
    assert_eq!(before, after);

    // Stale content files of scenes no longer in the dataset are removed.
    let mut fewer = ds.clone();
    fewer.episodes.retain(|e| e.scene_name() == SCENE);
    fewer.goals.retain(|k, _| k.starts_with(SCENE));
    fewer.write(&root_a, "val").expect("write fewer");
    assert_eq!(
        EpisodeDataset::read(root_a.join("val")).expect("read fewer"),
        fewer
    );
}

#[test]
fn written_files_are_real_gzip_in_habitat_shape() {
    let ds = two_scene_dataset("gzip");
    let root = temp_dir("gzip");
    ds.write(&root, "val").expect("write");
    for file in files_under(&root) {
        let bytes = fs::read(&file).expect("read");
        assert_eq!(
            &bytes[..3],
            &[0x1f, 0x8b, 0x08],
            "{}: gzip magic",
            file.display()
        );
    }
    let split_text = gunzip(&root.join("val").join("val.json.gz"));
    assert_eq!(split_text, r#"{"episodes":[]}"#);
    let text = gunzip(&root.join("val").join("content").join("val-003.json.gz"));
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    let goal = &v["goals"]["val-003_7"];
    assert_eq!(goal["object_id"], serde_json::json!(7), "integer object id");
    assert_eq!(v["episodes"][0]["goal_object_id"], serde_json::json!("7"));
    assert_eq!(v["episodes"][0]["goals"], serde_json::json!([]));
    // hfov: integral values as integers (habitat's), fractions kept.
    assert!(text.contains(r#""hfov":65,"#), "{text}");
    assert!(text.contains(r#""hfov":60.5,"#), "{text}");
    // Field order is habitat's.
    let ep = &text[text.find(r#"{"episode_id""#).expect("episode")..];
    let order = [
        "episode_id",
        "scene_id",
        "start_position",
        "start_rotation",
        "info",
        "goals",
        "object_category",
        "goal_object_id",
        "goal_image_id",
    ];
    let at: Vec<usize> = order
        .iter()
        .map(|k| ep.find(&format!("\"{k}\"")).expect("field"))
        .collect();
    assert!(at.windows(2).all(|w| w[0] < w[1]), "{ep}");
    // Extras survive on disk.
    let text = gunzip(&root.join("val").join("content").join("TEEsavR23oF.json.gz"));
    for extra in [
        "scene_dataset_config",
        "closest_goal_object_id",
        "radius",
        "room_id",
    ] {
        assert!(text.contains(extra), "{extra} kept");
    }
}

#[test]
fn unknown_scene_names_file_episode_and_field() {
    let checks = Checks::new().with_known_scenes(["val-003"]);
    let (e, file) = read_err("unknown-scene", &example_content(), &checks);
    assert_invalid(
        &e,
        &file,
        &episode_331(),
        "scene_id",
        |p| matches!(p, Problem::UnknownScene { scene_id } if scene_id.ends_with("TEEsavR23oF.basis.glb")),
    );
    let checks = Checks::new().with_scene_resolver(|_| false);
    let (e, file) = read_err("unknown-scene-resolver", &example_content(), &checks);
    assert_invalid(&e, &file, &episode_331(), "scene_id", |p| {
        matches!(p, Problem::UnknownScene { .. })
    });
    // With annotations, a scene without one is unknown.
    let other = Annotation {
        scene: "val-003".into(),
        ..annotation_with(Vec::new())
    };
    let checks = Checks::new().with_annotations([&other]);
    let (e, file) = read_err("unknown-scene-annotation", &example_content(), &checks);
    assert_invalid(&e, &file, &episode_331(), "scene_id", |p| {
        matches!(p, Problem::UnknownScene { .. })
    });
}

#[test]
fn missing_goal_key_is_reported() {
    let content = example_with(r#""goal_object_id":"10""#, r#""goal_object_id":"11""#);
    let (e, file) = read_err("missing-goal", &content, &Checks::new());
    assert_invalid(
        &e,
        &file,
        &episode_331(),
        "goal_object_id",
        |p| matches!(p, Problem::MissingGoal { key } if key == "TEEsavR23oF_11"),
    );
    let content = example_with(r#""goal_object_id":"10""#, r#""goal_object_id":"ten""#);
    let (e, file) = read_err("bad-object-id", &content, &Checks::new());
    assert_invalid(
        &e,
        &file,
        &episode_331(),
        "goal_object_id",
        |p| matches!(p, Problem::BadObjectId { value } if value == "ten"),
    );
}

#[test]
fn unknown_object_and_category_against_annotation() {
    let annotation = annotation_with(vec![instance(11, "tv", Some(Category::Tv))]);
    let checks = Checks::new().with_annotations([&annotation]);
    let (e, file) = read_err("unknown-object", &example_content(), &checks);
    assert_invalid(
        &e,
        &file,
        &goal_10(),
        "object_id",
        |p| matches!(p, Problem::UnknownObject { object_id: 10, scene } if scene == SCENE),
    );
    let annotation = annotation_with(vec![instance(10, "chair", Some(Category::Chair))]);
    let checks = Checks::new().with_annotations([&annotation]);
    let (e, file) = read_err("wrong-category", &example_content(), &checks);
    assert_invalid(
        &e,
        &file,
        &goal_10(),
        "object_category",
        |p| matches!(p, Problem::CategoryMismatch { expected, found } if expected == "chair" && found == "tv_monitor"),
    );
    // The episode's category must be the goal's.
    let content = example_with(
        r#""goals":[],"object_category":"tv_monitor""#,
        r#""goals":[],"object_category":"sofa""#,
    );
    let (e, file) = read_err("episode-category", &content, &Checks::new());
    assert_invalid(&e, &file, &episode_331(), "object_category", |p| {
        matches!(p, Problem::CategoryMismatch { .. })
    });
}

/// Asserts a `Json` error with its file, location and field.
fn assert_json(e: &EpisodeError, file: &Path, location: Option<&Location>, field: Option<&str>) {
    let EpisodeError::Json(json) = e else {
        panic!("expected a Json error, got {e}");
    };
    let JsonError {
        path,
        line,
        column,
        location: l,
        field: f,
        ..
    } = json.as_ref();
    assert_eq!(path, file, "{e}");
    assert!(*line >= 1 && *column >= 1, "{e}");
    assert_eq!(l.as_ref(), location, "{e}");
    assert_eq!(f.as_deref(), field, "{e}");
    let msg = e.to_string();
    assert!(msg.contains(&file.display().to_string()), "{msg}");
    assert!(
        msg.contains(&format!("line {line}, column {column}")),
        "{msg}"
    );
    if let Some(field) = field {
        assert!(msg.contains(field), "{msg}");
    }
}

#[test]
fn malformed_fields_name_file_position_episode_and_field() {
    let content = example_with(
        r#""start_position":[-5.96575,3.16338,-3.32087]"#,
        r#""start_position":"somewhere""#,
    );
    let (e, file) = read_err("bad-type", &content, &Checks::new());
    assert_json(&e, &file, Some(&episode_331()), Some("start_position"));

    let content = example_with(r#","goal_image_id":0}"#, "}");
    let (e, file) = read_err("missing-field", &content, &Checks::new());
    assert_json(&e, &file, Some(&episode_331()), Some("goal_image_id"));
    assert!(e.to_string().contains("missing field"), "{e}");

    let content = example_with(r#""iou":1.02098"#, r#""iou":"high""#);
    let (e, file) = read_err("bad-goal-field", &content, &Checks::new());
    assert_json(&e, &file, Some(&goal_10()), Some("view_points[0].iou"));

    let content = example_with(
        r#""image_dimensions":[512,512]"#,
        r#""image_dimensions":[512,-1]"#,
    );
    let (e, file) = read_err("negative-dimension", &content, &Checks::new());
    assert_json(
        &e,
        &file,
        Some(&goal_10()),
        Some("image_goals[0].image_dimensions"),
    );

    // A syntax error: the episode is known by its index only.
    let content = example_with(r#""goal_image_id":0}"#, r#""goal_image_id":0,}"#);
    let (e, file) = read_err("syntax", &content, &Checks::new());
    let loc = Location::Episode {
        index: 0,
        episode_id: "?".into(),
    };
    assert_json(&e, &file, Some(&loc), None);

    // The content file needs its goals.
    let (e, file) = read_err(
        "no-goals",
        &format!("{{\"episodes\":[{EXAMPLE_EPISODE}]}}"),
        &Checks::new(),
    );
    assert_json(&e, &file, None, None);
    assert!(e.to_string().contains("missing field `goals`"), "{e}");
}

#[test]
fn nan_and_infinite_coordinates_are_rejected() {
    // Python's json writes NaN literally; that is not JSON.
    let content = example_with("-5.96575,3.16338,-3.32087", "NaN,3.16338,-3.32087");
    let (e, file) = read_err("nan-literal", &content, &Checks::new());
    let loc = Location::Episode {
        index: 0,
        episode_id: "?".into(),
    };
    assert_json(&e, &file, Some(&loc), None);
    // A number beyond f32 becomes infinite.
    let content = example_with("-5.96575,3.16338,-3.32087", "-5.96575,3e39,-3.32087");
    let (e, file) = read_err("overflow", &content, &Checks::new());
    assert_invalid(
        &e,
        &file,
        &episode_331(),
        "start_position[1]",
        |p| matches!(p, Problem::NotFinite { value } if value.is_infinite()),
    );
    // NaN in memory: write refuses, names the file it would write, writes nothing.
    let mut ds = two_scene_dataset("nan");
    ds.goals.get_mut("val-003_7").expect("goal").view_points[0]
        .agent_state
        .position[2] = f32::NAN;
    let root = temp_dir("nan-write");
    let e = ds.write(&root, "val").expect_err("NaN must not be written");
    let file = root.join("val").join("content").join("val-003.json.gz");
    let loc = Location::Goal {
        key: "val-003_7".into(),
    };
    assert_invalid(
        &e,
        &file,
        &loc,
        "view_points[0].agent_state.position[2]",
        |p| matches!(p, Problem::NotFinite { value } if value.is_nan()),
    );
    assert!(files_under(&root).is_empty(), "nothing written");
}

#[test]
fn quaternions_must_be_unit_and_starts_about_up() {
    let content = example_with("[0,0.89066,0,0.45468]", "[0,0.5,0,0.5]");
    let (e, file) = read_err("non-unit-start", &content, &Checks::new());
    assert_invalid(
        &e,
        &file,
        &episode_331(),
        "start_rotation",
        |p| matches!(p, Problem::NonUnitQuaternion { norm } if (norm - 0.70710677).abs() < 1e-5),
    );
    let content = example_with("[0,0.89066,0,0.45468]", "[0.6,0,0,0.8]");
    let (e, file) = read_err("tilted-start", &content, &Checks::new());
    assert_invalid(&e, &file, &episode_331(), "start_rotation", |p| {
        matches!(p, Problem::NotAboutUp { .. })
    });
    let content = example_with("[-0.02718,-0.91455,-0.06234,0.39871]", "[0,0,0,2]");
    let (e, file) = read_err("non-unit-image", &content, &Checks::new());
    assert_invalid(
        &e,
        &file,
        &goal_10(),
        "image_goals[0].rotation",
        |p| matches!(p, Problem::NonUnitQuaternion { norm } if *norm == 2.0),
    );
    // A looser tolerance accepts it.
    let (split, _) = split_with(
        "loose",
        &example_with("[0,0.89066,0,0.45468]", "[0,0.8,0,0.45]"),
    );
    assert!(EpisodeDataset::read_with(&split, &Checks::new()).is_err());
    EpisodeDataset::read_with(&split, &Checks::new().with_unit_tolerance(0.1)).expect("loose");
}

#[test]
fn goal_image_id_out_of_range() {
    let content = example_with(r#""goal_image_id":0"#, r#""goal_image_id":1"#);
    let (e, file) = read_err("image-range", &content, &Checks::new());
    assert_invalid(&e, &file, &episode_331(), "goal_image_id", |p| {
        matches!(
            p,
            Problem::GoalImageOutOfRange {
                goal_image_id: 1,
                image_goals: 1
            }
        )
    });
}

#[test]
fn duplicate_episodes_goal_key_mismatch_and_bad_paths() {
    let content =
        format!("{{\"episodes\":[{EXAMPLE_EPISODE},{EXAMPLE_EPISODE}],\n{EXAMPLE_GOALS}}}");
    let (e, file) = read_err("duplicate", &content, &Checks::new());
    let second = Location::Episode {
        index: 1,
        episode_id: "331".into(),
    };
    assert_invalid(&e, &file, &second, "episode_id", |p| {
        matches!(p, Problem::DuplicateEpisode)
    });
    let content = example_with(r#""object_id":10"#, r#""object_id":12"#);
    let (e, file) = read_err("key-mismatch", &content, &Checks::new());
    assert_invalid(&e, &file, &goal_10(), "object_id", |p| {
        matches!(p, Problem::GoalKeyMismatch { object_id: 12 })
    });
    let missing = temp_dir("no-split").join("val");
    let e = EpisodeDataset::read(&missing).expect_err("no dataset");
    assert!(matches!(e, EpisodeError::NotADataset { .. }), "{e}");
    assert!(
        e.to_string().contains(&missing.display().to_string()),
        "{e}"
    );
    fs::create_dir_all(&missing).expect("mkdir");
    let e = EpisodeDataset::read(&missing).expect_err("no split file");
    assert!(e.to_string().contains("val.json.gz"), "{e}");
}

#[test]
fn scene_basenames() {
    assert_eq!(
        scene_basename("hm3d_v0.2/minival/00800-TEEsavR23oF/TEEsavR23oF.basis.glb"),
        "TEEsavR23oF"
    );
    assert_eq!(scene_basename("scenes/val/val-003.glb"), "val-003");
    assert_eq!(scene_basename("val-003"), "val-003");
    assert_eq!(scene_basename("C:\\data\\x.glb"), "x");
}

#[test]
fn yaw_and_rotation_convert_both_ways() {
    for yaw in [0.0f32, 0.3, -0.3, FRAC_PI_2, -2.5, 3.0, PI] {
        let q = rotation_from_yaw(yaw);
        assert_eq!(q[0], 0.0);
        assert_eq!(q[2], 0.0);
        assert!((q[1] - (yaw / 2.0).sin()).abs() < 1e-7 && (q[3] - (yaw / 2.0).cos()).abs() < 1e-7);
        let back = yaw_from_rotation(q);
        assert!((back - yaw).abs() < 1e-5, "{yaw} → {back}");
        // -q is the same rotation.
        let neg = yaw_from_rotation(q.map(|c| -c));
        let diff = (neg - yaw).rem_euclid(2.0 * PI);
        assert!(diff < 1e-5 || 2.0 * PI - diff < 1e-5, "{yaw} → {neg}");
        // Same as glam's rotation about +y.
        let g = Quat::from_rotation_y(yaw).to_array();
        assert!(q.iter().zip(g).all(|(a, b)| (a - b).abs() < 1e-6));
    }
    // Identity faces −z; +90° turns left, to face −x.
    let facing = Quat::from_array(rotation_from_yaw(FRAC_PI_2)) * Vec3::NEG_Z;
    assert!(facing.abs_diff_eq(Vec3::NEG_X, 1e-6), "{facing}");
    // Results stay in (−π, π].
    assert!((yaw_from_rotation(rotation_from_yaw(3.5)) - (3.5 - 2.0 * PI)).abs() < 1e-5);
}
