//! The learned exploration policy: the committed ONNX file runs on the map-level environment's
//! input, deterministically, inside [0, 1]²; bad files and inputs are refused, named; and the
//! frontier baseline of the map-level environment explores.
use std::path::{Path, PathBuf};
use std::sync::Arc;

use ieve_agent::global_policy::{
    ExplorePolicy, MapEnv, MapEnvSpec, PolicyInput, default_policy_path,
};
use ieve_scenes::Category;
use ieve_sim::env::{EnvSpec, World};
use ieve_sim::episode::{Episode, EpisodeDataset};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn models() -> PathBuf {
    ieve_agent::onnx::models_dir(None)
}

fn smoke(index: usize) -> (Arc<World>, Episode, Category) {
    let dataset = EpisodeDataset::read(repo().join("scenes/smoke/episodes/smoke")).unwrap();
    let e = dataset.episodes[index].clone();
    let goal = dataset.goal(&e).unwrap();
    let cat = Category::from_raw_name(&goal.object_category).unwrap();
    let s = ieve_scenes::load_scene(&repo().join(&e.scene_id)).unwrap();
    (
        Arc::new(World::new(s, &EnvSpec::default()).unwrap()),
        e,
        cat,
    )
}

fn env(world: &Arc<World>, max_steps: u32) -> MapEnv {
    let spec = MapEnvSpec {
        max_steps,
        ..MapEnvSpec::default()
    };
    MapEnv::new(Arc::clone(world), &EnvSpec::default(), spec).unwrap()
}

#[test]
fn the_committed_policy_picks_goals_in_the_window_deterministically() {
    let policy =
        ExplorePolicy::load(&default_policy_path(), &models()).unwrap_or_else(|e| panic!("{e}"));
    let (world, e, cat) = smoke(0);
    let mut env = env(&world, 200);
    let mut s = env.reset(&e, cat);
    let mut goals = Vec::new();
    while !s.done {
        let a = policy.goal(&s.input).unwrap();
        assert!(a.iter().all(|v| (0.0..=1.0).contains(v)), "{a:?}");
        assert_eq!(policy.goal(&s.input).unwrap(), a, "same input, same goal");
        goals.push(a);
        s = env.step(a).unwrap();
    }
    assert_eq!(goals.len(), 20);
    // The goal follows the map: not one fixed point for every input.
    assert!(goals.iter().any(|g| g != &goals[0]), "{goals:?}");
    // The wrong input size is refused before inference.
    let bad = PolicyInput {
        map: vec![0.0; 10],
        ..s.input.clone()
    };
    let err = policy.goal(&bad).unwrap_err().to_string();
    assert!(err.contains("policy input of 10 values"), "{err}");
}

#[test]
fn a_missing_or_foreign_policy_file_is_refused_naming_it() {
    let missing = repo().join("assets/policies/no-such-policy.onnx");
    let err = ExplorePolicy::load(&missing, &models())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("no-such-policy.onnx") && err.contains("train-explore.sh"),
        "{err}"
    );
    // A model with other inputs (the XFeat extractor) is not a policy.
    let xfeat = models().join("xfeat.onnx");
    let err = ExplorePolicy::load(&xfeat, &models())
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("xfeat.onnx") && err.contains("\"map\""),
        "{err}"
    );
}

#[test]
fn the_frontier_baseline_explores_deterministically_until_the_step_limit() {
    let (world, e, cat) = smoke(4);
    let run = || {
        let mut env = env(&world, 300);
        let first = env.reset(&e, cat);
        let mut steps = vec![first];
        while !steps.last().unwrap().done {
            steps.push(env.step_frontier().unwrap());
        }
        let err = env.step_frontier().unwrap_err();
        assert!(err.contains("episode is over"), "{err}");
        steps
    };
    let (a, b) = (run(), run());
    assert_eq!(a.len(), 31);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!((x.explored_m2, x.steps), (y.explored_m2, y.steps));
        assert_eq!(x.path, y.path);
    }
    let (first, last) = (a[0].explored_m2, a.last().unwrap().explored_m2);
    assert!(last > 2.0 * first, "{first} m² → {last} m²");
    assert!(a.windows(2).all(|w| w[1].explored_m2 >= w[0].explored_m2));
}
