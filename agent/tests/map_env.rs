//! The map-level exploration environment (`global_policy::MapEnv`): deterministic, on navigable
//! ground, rewarding new area, and agreeing with the map the agent builds from rendered depth.
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::Vec3;
use ieve_agent::global_policy::{CHANNELS, MapEnv, MapEnvSpec, MapStep};
use ieve_agent::mapping::{MapSpec, Pose, SegmentReach, SemanticMap};
use ieve_scenes::Category;
use ieve_sim::env::{EnvSpec, World};
use ieve_sim::episode::{Episode, EpisodeDataset};
use ieve_sim::nav::SplitMix64;
use ieve_sim::{Renderer, RendererOptions, camera_pose};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The first smoke episode of `scene`, its world and its goal category.
fn smoke(scene: &str) -> (Arc<World>, Episode, Category) {
    let dataset = EpisodeDataset::read(repo().join("scenes/smoke/episodes/smoke")).unwrap();
    let e = dataset
        .episodes
        .iter()
        .find(|e| e.scene_id.contains(scene))
        .unwrap()
        .clone();
    let goal = dataset.goal(&e).unwrap();
    let cat = Category::from_raw_name(&goal.object_category).unwrap();
    let s = ieve_scenes::load_scene(&repo().join(&e.scene_id)).unwrap();
    (
        Arc::new(World::new(s, &EnvSpec::default()).unwrap()),
        e,
        cat,
    )
}

/// A whole episode of seeded random long-term goals.
fn run(env: &mut MapEnv, e: &Episode, cat: Category, seed: u64) -> Vec<(MapStep, Vec3)> {
    let mut rng = SplitMix64::new(seed);
    let mut out = vec![(env.reset(e, cat), env.position().unwrap())];
    while !out.last().unwrap().0.done {
        let a = [rng.next_f32(), rng.next_f32()];
        let s = env.step(a).unwrap();
        out.push((s, env.position().unwrap()));
    }
    out
}

#[test]
fn map_env_is_deterministic_stays_on_navigable_ground_and_rewards_new_area() {
    let (world, e, cat) = smoke("smoke-000");
    let spec = MapEnvSpec {
        max_steps: 300,
        ..MapEnvSpec::default()
    };
    let mut a = MapEnv::new(Arc::clone(&world), &EnvSpec::default(), spec.clone()).unwrap();
    let mut b = MapEnv::new(Arc::clone(&world), &EnvSpec::default(), spec).unwrap();
    let ra = run(&mut a, &e, cat, 7);
    let rb = run(&mut b, &e, cat, 7);
    assert_eq!(ra.len(), 31, "300 steps = 30 decisions after the reset");
    for ((x, px), (y, py)) in ra.iter().zip(&rb) {
        assert_eq!(x.input, y.input);
        assert_eq!(
            (x.reward_m2, x.steps, x.collisions),
            (y.reward_m2, y.steps, y.collisions)
        );
        assert_eq!(px, py);
    }
    let first = &ra[0].0;
    assert_eq!(first.input.map.len(), CHANNELS * 240 * 240);
    assert_eq!(first.input.goal_category, cat.index() as i64);
    assert!(
        first.explored_m2 > 1.0,
        "the first view explores: {}",
        first.explored_m2
    );
    // Rewards add up to the explored area; the area is bounded by the house's.
    let last = &ra.last().unwrap().0;
    let total: f32 = ra.iter().map(|(s, _)| s.reward_m2).sum();
    assert!((first.explored_m2 + total - last.explored_m2).abs() < 1e-3);
    assert!(
        last.explored_m2 > 2.0 * first.explored_m2,
        "{}",
        last.explored_m2
    );
    // An explored cell is inside the house, or under the body's disk (1.2 m, through walls
    // too, as the agent marks it) at some point of the path.
    let nav = &world.nav;
    let map = a.map().unwrap();
    let q = glam::Quat::from_array(e.start_rotation);
    let (f, l) = (q * Vec3::NEG_Z, q * Vec3::NEG_X);
    let start = Vec3::from_array(e.start_position);
    let radius = map.spec.explored_radius_m + 1.5 * map.spec.cell_m;
    let path: Vec<Pose> = std::iter::once(Pose::default())
        .chain(ra.iter().flat_map(|(s, _)| s.path.iter().copied()))
        .collect();
    assert_eq!(path.len(), 301);
    let mut outside = 0;
    for k in 0..map.size * map.size {
        if map.explored[k] <= 0.0 {
            continue;
        }
        let (x, y) = map.cell_centre_m(k % map.size, k / map.size);
        let w = start + f * x + l * y;
        // (Or next to it: the map's cells are turned against the grid's.)
        let inside = nav.cell_of(w).is_some_and(|(i, j)| {
            (i.saturating_sub(1)..=i + 1).any(|i| {
                (j.saturating_sub(1)..=j + 1)
                    .any(|j| nav.is_floor_cell(i, j) || nav.is_obstacle_cell(i, j))
            })
        });
        if !inside {
            outside += 1;
            assert!(
                path.iter().any(|p| (p.x_m - x).hypot(p.y_m - y) <= radius),
                "explored cell ({x}, {y}) m is outside the house and away from the path"
            );
        }
    }
    assert!(outside > 0, "the body's disk reaches past a wall somewhere");
    for (s, p) in &ra {
        assert!(
            nav.is_navigable(*p),
            "step {}: {p} is not navigable",
            s.steps
        );
        assert!(s.input.map.iter().all(|v| (0.0..=1.0).contains(v)));
    }
    assert!(
        ra.iter().any(|(_, p)| p.distance(ra[0].1) > 1.0),
        "the agent moved"
    );
    // Another seed walks elsewhere; the episode is over at the step limit.
    let rc = run(&mut a, &e, cat, 8);
    assert_ne!(rc.last().unwrap().1, ra.last().unwrap().1);
    assert!(a.step([0.5, 0.5]).unwrap_err().contains("reset"));
}

/// The explored and obstacle cells of the geometry's map against the map built from depth
/// rendered at the same poses (the agent's `SemanticMap::update`, camera pitched −20° as the
/// agent holds it, and its `mark_agent`), after a 200-step walk through each smoke house.
#[test]
fn map_env_sees_what_the_rendered_camera_sees() {
    for scene in ["smoke-000", "smoke-001", "smoke-002"] {
        agreement(scene);
    }
}

fn agreement(scene: &str) {
    let (world, e, cat) = smoke(scene);
    let env_spec = EnvSpec::default();
    let mut env = MapEnv::new(
        Arc::clone(&world),
        &env_spec,
        MapEnvSpec {
            max_steps: 200,
            ..MapEnvSpec::default()
        },
    )
    .unwrap();
    let mut r = Renderer::new(&RendererOptions::default()).unwrap();
    let gpu = r.upload(&world.scene).unwrap();
    let cam = env_spec.camera;
    let h = env_spec.embodiment.camera_height_m;
    let pitch = -20f32.to_radians();
    let start_yaw = {
        let f = glam::Quat::from_array(e.start_rotation) * Vec3::NEG_Z;
        (-f.x).atan2(-f.z)
    };
    let mut rendered = SemanticMap::new(&MapSpec::default());
    let mut view = |pose: Pose, at: Vec3, m: &mut SemanticMap| {
        let eye = Vec3::new(at.x, e.start_position[1] + h, at.z);
        let frame = r
            .render(
                &gpu,
                &cam,
                camera_pose(eye, start_yaw + pose.yaw_rad, pitch),
                false,
            )
            .unwrap();
        m.update(
            &cam,
            h,
            pitch,
            pose,
            &frame.depth_m,
            None,
            SegmentReach::VisionRange,
        );
    };
    let q = glam::Quat::from_array(e.start_rotation);
    let (f, l) = (q * Vec3::NEG_Z, q * Vec3::NEG_X);
    let start = Vec3::from_array(e.start_position);
    let at = |p: Pose| start + f * p.x_m + l * p.y_m;
    env.reset(&e, cat);
    let mut prev = Pose::default();
    rendered.mark_agent(None, prev);
    view(prev, at(prev), &mut rendered);
    let mut rng = SplitMix64::new(3);
    loop {
        let s = env.step([rng.next_f32(), rng.next_f32()]).unwrap();
        for &p in &s.path {
            rendered.mark_agent(Some(prev), p);
            view(p, at(p), &mut rendered);
            prev = p;
        }
        if s.done {
            break;
        }
    }
    let geo = env.map().unwrap();
    let score = |a: &[f32], b: &[f32]| {
        let (mut both, mut only_a, mut only_b) = (0usize, 0usize, 0usize);
        for (x, y) in a.iter().zip(b) {
            match (*x > 0.0, *y > 0.0) {
                (true, true) => both += 1,
                (true, false) => only_a += 1,
                (false, true) => only_b += 1,
                _ => {}
            }
        }
        (
            both as f64 / (both + only_a).max(1) as f64,
            both as f64 / (both + only_b).max(1) as f64,
        )
    };
    let (explored_precision, explored_recall) = score(&geo.explored, &rendered.explored);
    let (obstacle_precision, obstacle_recall) = score(&geo.obstacle, &rendered.obstacle);
    eprintln!(
        "{scene}: explored: precision {explored_precision:.3} recall {explored_recall:.3}; \
         obstacles: precision {obstacle_precision:.3} recall {obstacle_recall:.3}"
    );
    // Measured (smoke-000 / 001 / 002) since the walked path follows the release's collision
    // rule and ring fallback (issue 34): explored precision 0.951 / 0.948 / 0.950, recall
    // 0.981 / 0.986 / 0.986; obstacles precision 0.725 / 0.840 / 0.793, recall 0.934 / 0.940 /
    // 0.934 (before, on other paths: 0.811 / 0.838 / 0.837 and 0.936 / 0.942 / 0.924). The
    // geometry's extra obstacle cells come from its slab (the grid's is the body's, 0.10–1.41
    // m; the map's 0.25–1.32 m), so their share depends on how much of the path hugs low
    // furniture.
    assert!(
        explored_precision >= 0.92 && explored_recall >= 0.95,
        "{scene}: explored {explored_precision} / {explored_recall}"
    );
    assert!(
        obstacle_precision >= 0.70 && obstacle_recall >= 0.88,
        "{scene}: obstacles {obstacle_precision} / {obstacle_recall}"
    );
}
