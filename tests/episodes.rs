//! The committed smoke episodes: what the generator makes, valid against the scenes, solved by
//! the shortest-path follower through `ieve run`, and a resumed run equals an uninterrupted one.

#![expect(
    clippy::disallowed_methods,
    reason = "tests: JSON typed here or written by our own code, not a user's file"
)]

use std::path::{Path, PathBuf};
use std::process::Command;

use ieve_sim::episode::{Checks, EpisodeDataset};
use ieve_sim::metrics::Summary;

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ieve-episodes-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn ieve(args: &[&str]) -> std::process::Output {
    let out = Command::new(env!("CARGO_BIN_EXE_ieve"))
        .current_dir(repo())
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "ieve {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

const SMOKE: &str = "scenes/smoke/episodes/smoke";

#[test]
fn committed_smoke_episodes_are_what_the_generator_makes() {
    // On one thread: the committed files were made on two, and must not depend on it.
    let out = tmp_dir("gen");
    let status = Command::new(env!("CARGO_BIN_EXE_ieve"))
        .current_dir(repo())
        .env("RAYON_NUM_THREADS", "1")
        .args(["episodes", "generate", "--split", "smoke", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let fresh = out.join("smoke");
    for f in [
        "smoke.json.gz",
        "content/smoke-000.json.gz",
        "content/smoke-001.json.gz",
        "content/smoke-002.json.gz",
    ] {
        let a = std::fs::read(fresh.join(f)).unwrap();
        let b = std::fs::read(repo().join(SMOKE).join(f)).unwrap();
        assert!(
            a == b,
            "{f} differs from a fresh `ieve episodes generate --split smoke`"
        );
    }
}

#[test]
fn committed_smoke_episodes_validate_against_their_scenes() {
    let annotations: Vec<_> = (0..3)
        .map(|i| {
            ieve_scenes::gltf_io::read_annotation(
                &repo().join(format!("scenes/smoke/smoke-00{i}.annotation.json")),
            )
            .unwrap()
        })
        .collect();
    let checks = Checks::new()
        .with_annotations(annotations.iter())
        .with_scene_resolver(|id: &str| repo().join(id).exists());
    let d = EpisodeDataset::read_with(repo().join(SMOKE), &checks).unwrap();
    assert!(
        d.episodes.len() >= 10,
        "{} smoke episodes",
        d.episodes.len()
    );
    let scenes: std::collections::BTreeSet<_> = d
        .episodes
        .iter()
        .map(|e| e.scene_name().to_string())
        .collect();
    assert_eq!(scenes.len(), 3, "every smoke house has episodes");
}

/// `ieve run --agent random --episodes EPISODES [--scenes SCENES]` that must fail; its stderr.
fn random_run_fails(episodes: &Path, scenes: Option<&Path>, out: &Path) -> String {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_ieve"));
    cmd.current_dir(repo())
        .args(["run", "--agent", "random", "--episodes"])
        .arg(episodes);
    if let Some(s) = scenes {
        cmd.arg("--scenes").arg(s);
    }
    let out = cmd.arg("--out").arg(out).output().unwrap();
    assert!(!out.status.success());
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// `ieve run --agent shortest-path` over the smoke episodes (`limit` of them) into `out`, and
/// the summary it wrote.
fn run_follower(out: &Path, limit: Option<usize>) -> Summary {
    let limit = limit.map(|n| n.to_string());
    let mut args = vec!["run", "--agent", "shortest-path", "--episodes", SMOKE];
    if let Some(n) = &limit {
        args.extend(["--limit", n]);
    }
    args.extend(["--out", out.to_str().unwrap()]);
    ieve(&args);
    serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap()
}

#[test]
fn shortest_path_follower_solves_the_smoke_episodes_and_resume_equals_one_run() {
    let summary = run_follower(&tmp_dir("whole"), None);
    assert_eq!(summary.errors, 0);
    assert!(summary.success >= 0.99, "{summary:?}");
    assert!(summary.spl >= 0.9, "{summary:?}");

    // Interrupted after 5 episodes (and a torn last line), then resumed.
    let parts = tmp_dir("parts");
    run_follower(&parts, Some(5));
    let log = parts.join("episodes.jsonl");
    let mut text = std::fs::read_to_string(&log).unwrap();
    assert_eq!(text.lines().count(), 5);
    text.push_str("{\"episode_id\": \"9");
    std::fs::write(&log, text).unwrap();
    let resumed = run_follower(&parts, None);
    let strip = |s: Summary| Summary {
        mean_wall_secs: 0.0,
        ..s
    };
    assert_eq!(strip(resumed), strip(summary));
}

#[test]
fn run_reports_bad_episode_files_by_name() {
    let dir = tmp_dir("bad");
    std::fs::create_dir_all(dir.join("x")).unwrap();
    let err = random_run_fails(&dir.join("x"), None, &dir.join("out"));
    assert!(
        err.contains("x.json.gz") || err.contains(&*dir.join("x").to_string_lossy()),
        "{err}"
    );
}

#[test]
fn run_rejects_episodes_whose_goal_object_is_not_in_the_scene() {
    let dir = tmp_dir("unknown-object");
    std::fs::create_dir_all(&dir).unwrap();
    let d = EpisodeDataset::read(repo().join(SMOKE)).unwrap();
    let e = &d.episodes[0];
    for i in 0..3 {
        for ext in ["glb", "annotation.json"] {
            let name = format!("smoke-00{i}.{ext}");
            std::fs::copy(repo().join("scenes/smoke").join(&name), dir.join(&name)).unwrap();
        }
    }
    // Drop the first episode's goal instance from its scene's annotation.
    let ann_path = dir.join(format!("{}.annotation.json", e.scene_name()));
    let mut ann: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&ann_path).unwrap()).unwrap();
    let id: u64 = e.goal_object_id.parse().unwrap();
    ann["instances"]
        .as_array_mut()
        .unwrap()
        .retain(|i| i["id"].as_u64() != Some(id));
    std::fs::write(&ann_path, serde_json::to_vec(&ann).unwrap()).unwrap();
    let err = random_run_fails(Path::new(SMOKE), Some(&dir), &dir.join("out"));
    assert!(
        err.contains(&e.goal_object_id) && err.contains("smoke"),
        "{err}"
    );
}

#[test]
fn frames_record_every_step_without_changing_the_run() {
    // gt-semantic + XFeat: the agent asks for colour only on some steps, so recording (which
    // renders colour every step) must hand it the same observations as an unrecorded run.
    let run = |name: &str, frames: bool| {
        let out = tmp_dir(name);
        let mut args = vec![
            "run",
            "--agent",
            "ieve",
            "--perception",
            "gt-semantic",
            "--matcher",
            "xfeat-lighterglue",
            "--episodes",
            SMOKE,
            "--limit",
            "1",
            "--out",
            out.to_str().unwrap(),
        ];
        if frames {
            args.push("--frames");
        }
        ieve(&args);
        out
    };
    let plain = run("plain", false);
    let recorded = run("recorded", true);
    let trace_file = |dir: &Path| {
        let traces: Vec<_> = std::fs::read_dir(dir.join("traces"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        assert_eq!(traces.len(), 1);
        traces[0].clone()
    };
    let steps = |dir: &Path| -> Vec<serde_json::Value> {
        let v: serde_json::Value =
            serde_json::from_slice(&std::fs::read(trace_file(dir)).unwrap()).unwrap();
        v["trace"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| {
                let mut s = s.clone();
                let o = s.as_object_mut().unwrap();
                o.remove("map_plan_ms");
                o.remove("matching_ms");
                s
            })
            .collect()
    };
    let (a, b) = (steps(&plain), steps(&recorded));
    assert!(!a.is_empty());
    assert_eq!(a, b, "recording frames changed the agent's run");
    assert!(
        a.iter().any(|s| s["matcher_ran"] == true),
        "the matcher never ran"
    );
    let name = trace_file(&recorded)
        .file_stem()
        .unwrap()
        .to_string_lossy()
        .into_owned();
    let frames = recorded.join("frames").join(name);
    let n = std::fs::read_dir(&frames).unwrap().count();
    assert_eq!(n, a.len(), "one frame per step in {}", frames.display());
    let first = image::open(frames.join("0000.png")).unwrap();
    assert_eq!((first.width(), first.height()), (480, 640));
    assert!(!plain.join("frames").exists());
}

#[test]
fn mod_iin_runs_through_ieve_run_on_one_smoke_episode() {
    // The smoke suite's Mod-IIN: XFeat + LighterGlue, 512 keypoints, half-size images,
    // matching every third step.
    let out = tmp_dir("mod-iin");
    std::fs::create_dir_all(&out).unwrap();
    let config = out.join("mod-iin.json");
    let json = serde_json::json!({
        "matcher": {
            "kind": "xfeat-lighterglue",
            "max_keypoints": 512,
            "input_scale": 0.5,
            "threads": 1
        },
        "match_every_steps": 3
    });
    std::fs::write(&config, serde_json::to_vec(&json).unwrap()).unwrap();
    ieve(&[
        "run",
        "--agent",
        "mod-iin",
        "--config",
        config.to_str().unwrap(),
        "--episodes",
        SMOKE,
        "--limit",
        "1",
        "--out",
        out.join("run").to_str().unwrap(),
    ]);
    let summary: Summary =
        serde_json::from_slice(&std::fs::read(out.join("run/summary.json")).unwrap()).unwrap();
    assert_eq!(summary.episodes, 1, "{summary:?}");
    assert_eq!(summary.errors, 0, "{summary:?}");
    let log = std::fs::read_to_string(out.join("run/episodes.jsonl")).unwrap();
    assert_eq!(log.lines().count(), 1);
    // The release has no stuck state and no recovery goal (issue 35): no step recovers.
    let record: serde_json::Value = serde_json::from_str(log.lines().next().unwrap()).unwrap();
    let modes = &record["mode_steps"];
    assert_eq!(modes["recover"], 0, "{modes}");
    assert!(modes["explore"].as_u64().unwrap() > 0, "{modes}");
}
