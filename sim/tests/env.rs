//! End to end on a generated house: sampled goals and episodes obey the generator's rules, the
//! shortest-path follower solves them (Success ≥ 0.99, SPL ≥ 0.9), and runs are deterministic
//! for any thread count.

mod support;

use std::sync::{Arc, OnceLock};

use ieve_scenes::house::HouseSpec;
use ieve_sim::env::{EnvSpec, World};
use ieve_sim::metrics::{EpisodeResult, Summary};
use ieve_sim::render::{Renderer, RendererOptions};
use ieve_sim::sampling::{SamplingSpec, SceneRequest, SceneSamples, sample_scene};

struct Fixture {
    world: Arc<World>,
    samples: SceneSamples,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("ieve-env-test-{}", std::process::id()));
        let w =
            ieve_scenes::splits::write_house(&dir, "envtest", 101, &HouseSpec::smoke()).unwrap();
        let scene = ieve_scenes::load_scene(&w.glb).unwrap();
        let world = World::new(scene, &EnvSpec::default()).unwrap();
        let mut renderer = Renderer::new(&RendererOptions::default()).expect("a wgpu adapter");
        let request = SceneRequest {
            scene_id: "scenes/test/envtest.glb".into(),
            episodes: 12,
            seed: 5,
            first_episode_id: 0,
        };
        let t = std::time::Instant::now();
        let samples = sample_scene(
            &world.scene,
            &world.nav,
            &mut renderer,
            &SamplingSpec::default(),
            &request,
        )
        .unwrap();
        eprintln!(
            "sampled {} goals, {} episodes in {:.1} s; skipped {:?}",
            samples.goals.len(),
            samples.episodes.len(),
            t.elapsed().as_secs_f64(),
            samples.skipped_instances
        );
        Fixture {
            world: Arc::new(world),
            samples,
        }
    })
}

#[test]
fn sampled_episodes_follow_the_generator_rules() {
    let f = fixture();
    let s = &f.samples;
    assert_eq!(s.episodes.len(), 12);
    assert!(s.goals.len() >= 3, "{} goals", s.goals.len());
    let spec = SamplingSpec::default();
    for (key, g) in &s.goals {
        assert!(key.starts_with("envtest_"));
        assert!(!g.view_points.is_empty() && !g.image_goals.is_empty());
        assert!(g.image_goals.len() <= spec.max_image_goals);
        let inst = f.world.scene.annotation.instance(g.object_id).unwrap();
        for vp in &g.view_points {
            assert!(
                f.world.nav.is_navigable(vp.position()),
                "view point off navigable space"
            );
            assert!(
                inst.obb.contains(vp.position(), 1.0 + 1e-3)
                    || inst.obb.center.distance(vp.position()) < 3.0
            );
        }
        for ig in &g.image_goals {
            assert!(
                ig.object_coverage > 0.7
                    && (60.0..=120.0).contains(&ig.hfov)
                    && ig.hfov.fract() == 0.0
            );
            assert!(ig.frame_coverage > 0.0232 * g.object_surface_area + 0.02);
            assert!(
                (0.8 - 1e-4..=1.5 + 1e-4).contains(&(ig.position[1] - f.world.nav.floor_y_m()))
            );
        }
    }
    for e in &s.episodes {
        let goal = &s.goals[&e.goal_key()];
        assert!((goal.image_goals.len() as u32) > e.goal_image_id);
        assert!((1.0..=30.0).contains(&e.info.geodesic_distance));
        assert!(e.info.geodesic_distance / e.info.euclidean_distance >= 1.05 - 1e-4);
        assert!(f.world.nav.island_radius(e.start_position_vec()) >= 1.5);
        // Issue 21: every view point lies on the start's island (none on sealed floor).
        let island = f.world.nav.island(e.start_position_vec());
        for vp in &goal.view_points {
            assert_eq!(f.world.nav.island(vp.position()), island, "{vp:?}");
        }
        assert_eq!(
            ieve_sim::sampling::generator_version(e),
            ieve_sim::sampling::GENERATOR_VERSION
        );
        // The start itself keeps the radius: the body does not overlap the scene there.
        assert!(!f.world.physics.is_colliding_at(e.start_position_vec()));
    }
}

fn run_all(threads: usize, follower: bool) -> Vec<EpisodeResult> {
    let f = fixture();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        use rayon::prelude::*;
        f.samples
            .episodes
            .par_iter()
            .map(|e| {
                let mut renderer = Renderer::new(&RendererOptions::default()).unwrap();
                let gpu = Arc::new(renderer.upload(&f.world.scene).unwrap());
                let goal = &f.samples.goals[&e.goal_key()];
                let spec = EnvSpec::default();
                let mut rng = ieve_sim::nav::SplitMix64::new(e.episode_id.parse::<u64>().unwrap());
                support::drive(&f.world, &gpu, &spec, &mut renderer, e, goal, |env| {
                    if follower {
                        return support::waypoint_action(env);
                    }
                    let mut u = || rng.next_f32() * 2.0 - 1.0;
                    let (linear_velocity, angular_velocity) = (u(), u());
                    ieve_sim::physics::VelocityAction {
                        linear_velocity,
                        angular_velocity,
                        camera_pitch_velocity: 0.0,
                        velocity_stop: if rng.next_f32() < 0.002 { 1.0 } else { -1.0 },
                    }
                })
            })
            .collect()
    })
}

#[test]
fn driving_the_geodesic_solves_the_episodes() {
    let results = run_all(2, true);
    let s = Summary::from_results(&results);
    eprintln!("{s:?}");
    for r in &results {
        assert!(r.error.is_none(), "{r:?}");
    }
    assert!(s.success >= 0.99, "success {}: {results:?}", s.success);
    assert!(s.spl >= 0.9, "spl {}", s.spl);
}

#[test]
fn runs_do_not_depend_on_the_thread_count() {
    let strip = |rs: Vec<EpisodeResult>| -> Vec<EpisodeResult> {
        rs.iter().map(EpisodeResult::without_wall_clock).collect()
    };
    assert_eq!(strip(run_all(1, false)), strip(run_all(2, false)));
}

#[test]
fn clipped_actions_are_counted_and_nan_ends_the_episode_with_an_error() {
    let f = fixture();
    let e = &f.samples.episodes[0];
    let mut renderer = Renderer::new(&RendererOptions::default()).unwrap();
    let gpu = Arc::new(renderer.upload(&f.world.scene).unwrap());
    let goal = &f.samples.goals[&e.goal_key()];
    // An out-of-range value three times, then a NaN.
    let mut n = 0;
    let r = support::drive(
        &f.world,
        &gpu,
        &EnvSpec::default(),
        &mut renderer,
        e,
        goal,
        |_| {
            n += 1;
            ieve_sim::physics::VelocityAction {
                linear_velocity: if n <= 3 { 3.0 } else { f32::NAN },
                velocity_stop: -1.0,
                ..Default::default()
            }
        },
    );
    let err = r.error.expect("a NaN action is an error");
    assert!(
        err.contains("linear_velocity") && err.contains(&e.episode_id),
        "{err}"
    );
    assert_eq!(r.success, 0.0);

    // Out-of-range values alone: clipped and counted, the episode runs to its step limit.
    let spec = EnvSpec {
        max_steps: 5,
        ..EnvSpec::default()
    };
    let r = support::drive(&f.world, &gpu, &spec, &mut renderer, e, goal, |_| {
        ieve_sim::physics::VelocityAction {
            linear_velocity: -4.0,
            angular_velocity: 2.0,
            velocity_stop: -1.0,
            ..Default::default()
        }
    });
    assert!(r.error.is_none());
    assert_eq!((r.steps, r.clipped_actions), (5, 10));
    assert_eq!(r.path_length_m, 0.0, "linear −1 (clipped) does not move");
}

/// Issue 21: a chair shut inside a closet (a sealed pocket of floor) gets no view points and no
/// episodes, and the generator counts it; the chair in the open room is sampled as usual.
#[test]
fn issue_21_a_goal_in_a_sealed_closet_is_dropped_and_counted() {
    use glam::{Quat, Vec3};
    use ieve_scenes::{Annotation, Category, Instance, Obb, SceneBuilder};
    let mut b = SceneBuilder::new();
    b.add_texture(ieve_scenes::gltf_io::solid([0.6, 0.5, 0.4]));
    let mut g = support::Geometry::default();
    let v = Vec3::new;
    g.cuboid(v(-0.1, -0.1, -0.1), v(6.1, 0.0, 6.1), 0, 0); // floor slab
    for (lo, hi) in [
        (v(-0.1, 0.0, -0.1), v(6.1, 2.5, 0.0)),
        (v(-0.1, 0.0, 6.0), v(6.1, 2.5, 6.1)),
        (v(-0.1, 0.0, 0.0), v(0.0, 2.5, 6.0)),
        (v(6.0, 0.0, 0.0), v(6.1, 2.5, 6.0)),
        // The closet: walls 5 cm thick round [3.8, 5.4]², 2 m high, and its top.
        (v(3.75, 0.0, 3.75), v(5.45, 2.0, 3.8)),
        (v(3.75, 0.0, 5.4), v(5.45, 2.0, 5.45)),
        (v(3.75, 0.0, 3.8), v(3.8, 2.0, 5.4)),
        (v(5.4, 0.0, 3.8), v(5.45, 2.0, 5.4)),
        (v(3.75, 2.0, 3.75), v(5.45, 2.05, 5.45)),
    ] {
        g.cuboid(lo, hi, 0, 0);
    }
    let chairs = [(1, v(4.6, 0.4, 4.6)), (2, v(1.5, 0.4, 1.5))];
    let mut annotation = Annotation::empty("closet");
    for (id, centre) in chairs {
        let half = v(0.25, 0.4, 0.25);
        g.cuboid(centre - half, centre + half, 0, id);
        annotation.instances.push(Instance {
            id,
            name: format!("chair_{id}"),
            class: "chair".into(),
            category: Some(Category::Chair),
            variant: None,
            room: None,
            obb: Obb {
                center: centre,
                half_extents: half,
                rotation: Quat::IDENTITY,
            },
            surface_area_m2: 8.0 * 0.25 * 0.4 + 2.0 * 0.25 * 0.25,
            identical_to: None,
        });
    }
    b.add_vertices(&g.vertices, &g.indices);
    let scene = b.finish("closet", annotation);
    let world = World::new(scene, &EnvSpec::default()).expect("world");
    let closet = world.nav.island(Vec3::new(4.1, 0.0, 4.1));
    assert!(closet.is_some(), "the closet's floor is navigable");
    assert_ne!(closet, world.nav.island(Vec3::new(1.0, 0.0, 3.0)));
    let mut renderer = Renderer::new(&RendererOptions::default()).expect("a wgpu adapter");
    let request = SceneRequest {
        scene_id: "closet.glb".into(),
        episodes: 4,
        seed: 1,
        first_episode_id: 0,
    };
    let samples = sample_scene(
        &world.scene,
        &world.nav,
        &mut renderer,
        &SamplingSpec::default(),
        &request,
    )
    .expect("sampled");
    assert_eq!(samples.sealed_goals, vec!["chair_1".to_string()]);
    assert!(samples.sealed_view_points > 0);
    assert!(samples.skipped_instances.contains(&"chair_1".to_string()));
    assert_eq!(samples.goals.len(), 1, "{:?}", samples.goals.keys());
    assert_eq!(samples.episodes.len(), 4);
    for e in &samples.episodes {
        assert_eq!(e.goal_object_id, "2");
    }
}
