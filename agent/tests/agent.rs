//! The IEVE agent's integration tests: mapping a rendered room, the fast-marching field against
//! analytic distances, f_switch's branches, and end-to-end runs on the smoke episodes.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{Vec2, Vec3};
use ieve_agent::config::ExploreKind;
use ieve_agent::config::{EveDeviations, IeveConfig, SwitchKind};
use ieve_agent::episode_loop::{NoObserver, run_episode};
use ieve_agent::global_policy::ExplorePolicy;
use ieve_agent::mapping::{MapSpec, Pose, SegmentReach, SemanticMap};
use ieve_agent::matching::{MatcherKind, MatcherSpec};
use ieve_agent::switch::{
    CandidateEvidence, Decision, Mode, SwitchInput, SwitchPolicy, TempGoalEvidence, f_switch,
};
use ieve_agent::thresholds::SwitchThresholds;
use ieve_agent::{IeveAgent, PerceptionKind};
use ieve_scenes::{Annotation, SceneBuilder, Texture, Vertex};
use ieve_sim::env::{EnvSpec, World};
use ieve_sim::episode::EpisodeDataset;
use ieve_sim::metrics::EpisodeResult;
use ieve_sim::nav::march_grid;
use ieve_sim::{CameraSpec, Renderer, RendererOptions, camera_pose};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn renderer() -> Renderer {
    Renderer::new(&RendererOptions::default())
        .unwrap_or_else(|e| panic!("cannot create a renderer: {e}"))
}

// ---------------------------------------------------------------------------------------------
// Mapping

/// An axis-aligned box as 12 triangles, faces outward.
fn cuboid(v: &mut Vec<Vertex>, idx: &mut Vec<u32>, min: Vec3, max: Vec3) {
    let c = (min + max) * 0.5;
    let h = (max - min) * 0.5;
    for (n, u, w) in [
        (Vec3::X, Vec3::Y, Vec3::Z),
        (Vec3::NEG_X, Vec3::Z, Vec3::Y),
        (Vec3::Y, Vec3::Z, Vec3::X),
        (Vec3::NEG_Y, Vec3::X, Vec3::Z),
        (Vec3::Z, Vec3::X, Vec3::Y),
        (Vec3::NEG_Z, Vec3::Y, Vec3::X),
    ] {
        let centre = c + n * h;
        let (hu, hw) = (u * h, w * h);
        let base = v.len() as u32;
        for p in [
            centre - hu - hw,
            centre + hu - hw,
            centre + hu + hw,
            centre - hu + hw,
        ] {
            v.push(Vertex {
                position: p,
                normal: n,
                uv: Vec2::new(p.dot(u), p.dot(w)),
                texture: 0,
                instance: 0,
                light: Vertex::default_light(n),
            });
        }
        idx.extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
    }
}

/// A closed 5 m × 4 m room (inner faces x ∈ {−2.5, 2.5}, z ∈ {−2, 2}), walls 2.5 m high.
fn room() -> ieve_scenes::Scene {
    let mut b = SceneBuilder::new();
    b.add_texture(Texture {
        width: 2,
        height: 2,
        rgba: vec![
            180, 160, 140, 255, 90, 80, 70, 255, 90, 80, 70, 255, 180, 160, 140, 255,
        ],
    });
    b.begin_cell("room", None);
    let (mut v, mut idx) = (Vec::new(), Vec::new());
    let t = 0.1;
    cuboid(
        &mut v,
        &mut idx,
        Vec3::new(-3.0, -0.1, -3.0),
        Vec3::new(3.0, 0.0, 3.0),
    );
    cuboid(
        &mut v,
        &mut idx,
        Vec3::new(-2.5 - t, 0.0, -2.0),
        Vec3::new(-2.5, 2.5, 2.0),
    );
    cuboid(
        &mut v,
        &mut idx,
        Vec3::new(2.5, 0.0, -2.0),
        Vec3::new(2.5 + t, 2.5, 2.0),
    );
    cuboid(
        &mut v,
        &mut idx,
        Vec3::new(-2.6, 0.0, -2.0 - t),
        Vec3::new(2.6, 2.5, -2.0),
    );
    cuboid(
        &mut v,
        &mut idx,
        Vec3::new(-2.6, 0.0, 2.0),
        Vec3::new(2.6, 2.5, 2.0 + t),
    );
    b.add_vertices(&v, &idx);
    b.finish("room", Annotation::empty("room"))
}

#[test]
fn mapping_puts_rendered_walls_within_one_cell_of_truth() {
    let scene = room();
    let mut r = renderer();
    let gpu = r.upload(&scene).unwrap();
    let cam = CameraSpec::agent();
    let spec = MapSpec::default();
    let mut map = SemanticMap::new(&spec);
    let start = Vec3::new(0.4, 0.0, 0.3);
    let start_yaw = 0.3f32;
    let pitch = -20f32.to_radians();
    // Turn in place through 12 headings (the start frame: X = start heading, Y = left).
    for k in 0..12 {
        let yaw = start_yaw + k as f32 * std::f32::consts::TAU / 12.0;
        let eye = start + Vec3::Y * 1.31;
        let frame = r
            .render(&gpu, &cam, camera_pose(eye, yaw, pitch), false)
            .unwrap();
        let pose = Pose {
            x_m: 0.0,
            y_m: 0.0,
            yaw_rad: yaw - start_yaw,
        };
        map.update(
            &cam,
            1.31,
            pitch,
            pose,
            &frame.depth_m,
            None,
            SegmentReach::VisionRange,
        );
    }
    // Start frame → world: X along the start heading, Y to its left.
    let fwd = Vec2::new(-start_yaw.sin(), -start_yaw.cos());
    let left = Vec2::new(-start_yaw.cos(), start_yaw.sin());
    let to_world = |x: f32, y: f32| Vec2::new(start.x, start.z) + fwd * x + left * y;
    let mut per_wall = [0usize; 4];
    let mut worst = 0.0f32;
    for k in 0..map.size * map.size {
        if map.obstacle[k] <= 0.0 {
            continue;
        }
        let (cx, cy) = map.cell_centre_m(k % map.size, k / map.size);
        let p = to_world(cx, cy);
        // Distance from the cell centre to the nearest inner wall face.
        let d = [
            (p.x + 2.5).abs(),
            (p.x - 2.5).abs(),
            (p.y + 2.0).abs(),
            (p.y - 2.0).abs(),
        ];
        let (wall, dist) = d
            .iter()
            .copied()
            .enumerate()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        per_wall[wall] += 1;
        worst = worst.max(dist);
    }
    // One cell of truth: a cell holding the face lies within half a cell's diagonal of it;
    // "within one cell" allows one more cell.
    let tol = spec.cell_m * (1.0 + std::f32::consts::FRAC_1_SQRT_2);
    assert!(
        worst <= tol,
        "an obstacle cell lies {worst} m from every wall (tolerance {tol})"
    );
    // Every wall is seen along most of its length (80 and 100 cells long).
    for (w, n) in per_wall.iter().enumerate() {
        assert!(*n >= 60, "wall {w}: only {n} obstacle cells ({per_wall:?})");
    }
    // The floor is explored, not an obstacle.
    let (x, y) = map.cell_of(1.5, 0.0).unwrap();
    assert!(map.explored[map.index(x, y)] > 0.0 && map.obstacle[map.index(x, y)] == 0.0);
}

// ---------------------------------------------------------------------------------------------
// Fast marching

#[test]
fn fmm_matches_analytic_distances_on_an_open_grid() {
    let (w, h) = (121, 101);
    let passable = vec![true; w * h];
    let (sx, sy) = (30usize, 50usize);
    let f = march_grid(w, h, &passable, &[(sy * w + sx, 0.0)], None);
    let mut worst_rel = 0.0f32;
    for (x, y) in [
        (120usize, 50usize),
        (30, 0),
        (100, 100),
        (80, 10),
        (0, 0),
        (60, 75),
    ] {
        let exact = ((x as f32 - sx as f32).powi(2) + (y as f32 - sy as f32).powi(2)).sqrt();
        let d = f.at(x, y).unwrap();
        worst_rel = worst_rel.max((d - exact).abs() / exact);
    }
    assert!(worst_rel < 0.02, "worst relative error {worst_rel}");
}

#[test]
fn fmm_matches_analytic_distances_around_a_wall() {
    // A wall x = 50, y ∈ [0, 70) with the source left of it: points right of the wall and
    // below its end are reached around the corner (50, 70) — tangent path source→corner→point.
    let (w, h) = (101, 101);
    let mut passable = vec![true; w * h];
    for y in 0..70 {
        passable[y * w + 50] = false;
    }
    let s = Vec2::new(30.0, 30.0);
    let f = march_grid(w, h, &passable, &[(30 * w + 30, 0.0)], None);
    let corner = Vec2::new(50.0, 70.5);
    for (x, y) in [(70usize, 30usize), (90, 10), (60, 50), (80, 60)] {
        let p = Vec2::new(x as f32, y as f32);
        let exact = s.distance(corner) + corner.distance(p);
        let d = f.at(x, y).unwrap();
        assert!(
            (d - exact).abs() < 0.03 * exact,
            "({x},{y}): {d} vs analytic {exact}"
        );
        assert!(d > s.distance(p) + 5.0, "({x},{y}) must detour");
    }
    assert!(f.at(50, 10).is_none(), "wall cells are never reached");
}

// ---------------------------------------------------------------------------------------------
// f_switch

#[test]
#[expect(
    clippy::too_many_lines,
    reason = "one table test over every branch of f_switch (CONTRIBUTING.md)"
)]
fn f_switch_takes_every_branch() {
    let t = SwitchThresholds::default(); // 100 / 60 matches, 1.5 m / 1.0 m
    let eve = SwitchPolicy::Eve {
        thresholds: &t,
        deviations: EveDeviations::default(),
    };
    let none = SwitchInput {
        confirmed: false,
        stuck: false,
        candidate: None,
        temp_goal: None,
    };
    let cand = |d: Option<f32>, w: f32| SwitchInput {
        candidate: Some(CandidateEvidence { d_m: d, matches: w }),
        ..none
    };
    let temp = |d: Option<f32>, w: Option<f32>| SwitchInput {
        temp_goal: Some(TempGoalEvidence { d_m: d, matches: w }),
        ..none
    };
    let cases: Vec<(&str, SwitchInput, Decision, Mode)> = vec![
        ("nothing", none, Decision::Explore, Mode::Explore),
        (
            "confirmed is sticky",
            SwitchInput {
                confirmed: true,
                stuck: true,
                ..cand(None, 0.0)
            },
            Decision::ExploitConfirmed,
            Mode::Exploit,
        ),
        (
            "stuck",
            SwitchInput {
                stuck: true,
                ..cand(Some(3.0), 500.0)
            },
            Decision::Unstuck,
            Mode::Recover,
        ),
        (
            "unreachable",
            cand(None, 500.0),
            Decision::RejectUnreachable,
            Mode::Explore,
        ),
        (
            "far, many matches",
            cand(Some(4.0), 101.0),
            Decision::ExploitCandidate,
            Mode::Exploit,
        ),
        (
            "far, 100 is not above 100",
            cand(Some(4.0), 100.0),
            Decision::VerifyCandidate,
            Mode::Verify,
        ),
        (
            "far, few matches",
            cand(Some(1.5), 70.0),
            Decision::VerifyCandidate,
            Mode::Verify,
        ),
        (
            "close, enough",
            cand(Some(1.2), 61.0),
            Decision::ExploitCandidate,
            Mode::Exploit,
        ),
        (
            "close, too few",
            cand(Some(1.2), 60.0),
            Decision::RejectClose,
            Mode::Explore,
        ),
        (
            "temp goal far",
            temp(Some(2.0), Some(10.0)),
            Decision::KeepVerifying,
            Mode::Verify,
        ),
        (
            "temp goal, no ω",
            temp(Some(0.5), None),
            Decision::KeepVerifying,
            Mode::Verify,
        ),
        (
            "temp goal unreachable (the release rejects it)",
            temp(None, Some(10.0)),
            Decision::RejectTempGoal,
            Mode::Explore,
        ),
        (
            "temp goal close, few",
            temp(Some(0.9), Some(59.0)),
            Decision::RejectTempGoal,
            Mode::Explore,
        ),
        (
            "temp goal close, enough: the release waits for a detection",
            temp(Some(0.9), Some(60.0)),
            Decision::KeepVerifying,
            Mode::Verify,
        ),
        (
            "candidate wins over temp goal",
            SwitchInput {
                temp_goal: Some(TempGoalEvidence {
                    d_m: Some(0.5),
                    matches: Some(0.0),
                }),
                ..cand(Some(3.0), 10.0)
            },
            Decision::VerifyCandidate,
            Mode::Verify,
        ),
    ];
    for (name, input, want, mode) in cases {
        let got = f_switch(&input, eve);
        assert_eq!(got, want, "eve: {name}");
        assert_eq!(got.mode(), mode, "eve: {name}");
    }
    // The two temporary-goal deviations, as this project ran them before issue 14.
    let legacy = SwitchPolicy::Eve {
        thresholds: &t,
        deviations: EveDeviations::ALL,
    };
    assert_eq!(
        f_switch(&temp(Some(0.9), Some(60.0)), legacy),
        Decision::ExploitTempGoal
    );
    assert_eq!(
        f_switch(&temp(None, Some(10.0)), legacy),
        Decision::KeepVerifying
    );
    assert_eq!(
        f_switch(&temp(Some(0.9), Some(59.0)), legacy),
        Decision::RejectTempGoal
    );
    // A calibrated, distance-dependent upper threshold is read at d.
    let ramp = SwitchThresholds {
        upper: vec![[1.0, 40.0], [5.0, 120.0]],
        ..SwitchThresholds::default()
    };
    let ramp_eve = SwitchPolicy::Eve {
        thresholds: &ramp,
        deviations: EveDeviations::default(),
    };
    assert_eq!(
        f_switch(&cand(Some(3.0), 81.0), ramp_eve),
        Decision::ExploitCandidate
    );
    assert_eq!(
        f_switch(&cand(Some(3.0), 79.0), ramp_eve),
        Decision::VerifyCandidate
    );

    let ee = SwitchPolicy::Ee {
        threshold_matches: 60.0,
        recovers_when_stuck: false,
    };
    let ee_cases: Vec<(&str, SwitchInput, Decision)> = vec![
        ("nothing", none, Decision::Explore),
        ("above", cand(Some(4.0), 61.0), Decision::ExploitCandidate),
        (
            "above, even unreachable",
            cand(None, 61.0),
            Decision::ExploitCandidate,
        ),
        ("at threshold", cand(Some(0.5), 60.0), Decision::Explore),
        (
            "no verification",
            temp(Some(0.5), Some(0.0)),
            Decision::Explore,
        ),
        (
            "confirmed",
            SwitchInput {
                confirmed: true,
                ..none
            },
            Decision::ExploitConfirmed,
        ),
        (
            "stuck: the release's EE has no stuck branch and judges the detection",
            SwitchInput {
                stuck: true,
                ..cand(Some(1.0), 90.0)
            },
            Decision::ExploitCandidate,
        ),
        (
            "stuck, nothing in view: explore",
            SwitchInput {
                stuck: true,
                ..none
            },
            Decision::Explore,
        ),
    ];
    for (name, input, want) in ee_cases {
        assert_eq!(f_switch(&input, ee), want, "ee: {name}");
    }
    // As this project ran it before issue 34: EE recovers too.
    let ee_recovering = SwitchPolicy::Ee {
        threshold_matches: 60.0,
        recovers_when_stuck: true,
    };
    let stuck = SwitchInput {
        stuck: true,
        ..cand(Some(1.0), 90.0)
    };
    assert_eq!(f_switch(&stuck, ee_recovering), Decision::Unstuck);
}

// ---------------------------------------------------------------------------------------------
// End to end on the smoke episodes

struct Smoke {
    dataset: EpisodeDataset,
    worlds: Vec<(String, Arc<World>)>,
    spec: EnvSpec,
}

fn smoke() -> Smoke {
    let dir = repo().join("scenes/smoke/episodes/smoke");
    let dataset = EpisodeDataset::read(&dir).unwrap_or_else(|e| {
        panic!(
            "{}: {e} (run `ieve episodes generate --split smoke`)",
            dir.display()
        )
    });
    let spec = EnvSpec::default();
    let mut worlds = Vec::new();
    for id in dataset
        .episodes
        .iter()
        .map(|e| e.scene_id.clone())
        .collect::<std::collections::BTreeSet<_>>()
    {
        let scene = ieve_scenes::load_scene(&repo().join(&id)).unwrap();
        worlds.push((id, Arc::new(World::new(scene, &spec).unwrap())));
    }
    Smoke {
        dataset,
        worlds,
        spec,
    }
}

/// Runs the first `n` smoke episodes (sorted by scene, then id) in a pool of `threads`.
fn run_smoke(
    s: &Smoke,
    config: &IeveConfig,
    matcher: Option<Arc<ieve_agent::matching::Matcher>>,
    explore: Option<Arc<ExplorePolicy>>,
    n: usize,
    threads: usize,
) -> Vec<(EpisodeResult, Vec<ieve_agent::TraceStep>)> {
    use rayon::prelude::*;
    let mut eps: Vec<_> = s.dataset.episodes.iter().collect();
    eps.sort_by(|a, b| {
        (&a.scene_id, a.episode_id.parse::<u32>().ok())
            .cmp(&(&b.scene_id, b.episode_id.parse::<u32>().ok()))
    });
    eps.truncate(n);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        eps.par_iter()
            .map(|e| {
                let world = &s.worlds.iter().find(|(id, _)| *id == e.scene_id).unwrap().1;
                let goal = s.dataset.goal(e).unwrap();
                let mut r = renderer();
                let gpu = Arc::new(r.upload(&world.scene).unwrap());
                let mut agent =
                    IeveAgent::new(config.clone(), matcher.clone(), None, explore.clone()).unwrap();
                let result = run_episode(
                    world,
                    &gpu,
                    &s.spec,
                    &mut r,
                    e,
                    goal,
                    &mut agent,
                    &mut NoObserver,
                );
                let mut trace = agent.report().map(|r| r.trace.clone()).unwrap_or_default();
                for t in &mut trace {
                    t.map_plan_ms = 0.0;
                    t.matching_ms = 0.0;
                }
                (result, trace)
            })
            .collect()
    })
}

#[test]
fn the_learned_explorer_drives_the_agent_the_same_way_for_any_thread_count() {
    let s = smoke();
    let config = IeveConfig {
        perception: PerceptionKind::Oracle,
        explore: ExploreKind::Rl,
        ..IeveConfig::default()
    };
    // Without the policy loaded, the agent is refused, saying so.
    let e = IeveAgent::new(config.clone(), None, None, None)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("explore rl") && e.contains("policy"), "{e}");
    let policy = ExplorePolicy::for_config(&config)
        .unwrap_or_else(|e| panic!("the committed policy: {e}"))
        .unwrap();
    let n = 3;
    let one = run_smoke(&s, &config, None, Some(Arc::clone(&policy)), n, 1);
    let two = run_smoke(&s, &config, None, Some(policy), n, 2);
    assert_eq!(one.len(), n);
    for ((a, ta), (b, tb)) in one.iter().zip(&two) {
        assert_eq!(a.steps, b.steps);
        assert_eq!(ta, tb, "the trace differs between 1 and 2 threads");
    }
    // The policy's goals, not the frontier's: some trajectory differs.
    let frontier = IeveConfig {
        explore: ExploreKind::Frontier,
        ..config
    };
    let f = run_smoke(&s, &frontier, None, None, n, 2);
    assert!(
        one.iter().zip(&f).any(|((_, a), (_, b))| a
            .iter()
            .map(|t| (t.x_m, t.y_m))
            .ne(b.iter().map(|t| (t.x_m, t.y_m)))),
        "explore rl walked exactly as frontier"
    );
}

#[test]
// The smoke houses of issue 15 (regenerated): 7 of the first 10 episodes succeed; the other 3
// confirm the goal and run out of steps on the way (`ieve run --agent ieve --perception oracle
// --episodes scenes/smoke/episodes/smoke`). On the earlier houses it was 8.
fn oracle_succeeds_on_7_of_10_smoke_episodes_for_any_thread_count() {
    let s = smoke();
    let config = IeveConfig {
        perception: PerceptionKind::Oracle,
        ..IeveConfig::default()
    };
    let one = run_smoke(&s, &config, None, None, 10, 1);
    assert_eq!(one.len(), 10);
    for (r, _) in &one {
        assert!(r.error.is_none(), "episode {}: {:?}", r.episode_id, r.error);
    }
    let wins = one.iter().filter(|(r, _)| r.success > 0.0).count();
    let summary: Vec<_> = one
        .iter()
        .map(|(r, _)| {
            (
                r.episode_id.clone(),
                r.success,
                r.steps,
                r.distance_to_goal_m,
            )
        })
        .collect();
    assert!(wins >= 7, "oracle succeeded on {wins} of 10: {summary:?}");
    // Same episodes on two threads: identical trajectories and scores.
    let two = run_smoke(&s, &config, None, None, 10, 2);
    for ((a, ta), (b, tb)) in one.iter().zip(&two) {
        assert_eq!(
            ta, tb,
            "episode {}: traces differ across thread counts",
            a.episode_id
        );
        assert_eq!(
            (a.success, a.spl, a.steps, a.path_length_m),
            (b.success, b.spl, b.steps, b.path_length_m),
            "episode {}",
            a.episode_id
        );
    }
}

#[test]
fn gt_semantic_runs_every_smoke_episode_to_the_end() {
    let s = smoke();
    let mut matcher_spec = MatcherSpec::for_kind(MatcherKind::XfeatLighterglue);
    // Half-size images keep the CI run to a few minutes on two cores.
    matcher_spec.input_scale = 0.5;
    let matcher = ieve_agent::matching::Matcher::new(&matcher_spec).unwrap_or_else(|e| {
        panic!(
            "the gt-semantic end-to-end test needs the XFeat + LighterGlue models: {e} \
             (run {})",
            ieve_agent::onnx::SETUP_COMMAND
        )
    });
    let config = IeveConfig {
        perception: PerceptionKind::GtSemantic,
        switch: SwitchKind::Eve,
        matcher: matcher_spec,
        ..IeveConfig::default()
    };
    // The step limit is cut to 400 (from 1,000) to keep CI to a few minutes: the agent still
    // runs every episode to its end (stop or limit) through every mode.
    let s = Smoke {
        spec: EnvSpec {
            max_steps: 400,
            ..s.spec.clone()
        },
        ..s
    };
    let n = s.dataset.episodes.len();
    let runs = run_smoke(&s, &config, Some(Arc::new(matcher)), None, n, 2);
    assert_eq!(runs.len(), n);
    let mut matcher_steps = 0;
    for (r, trace) in &runs {
        assert!(r.error.is_none(), "episode {}: {:?}", r.episode_id, r.error);
        assert!(
            r.stopped || r.steps == s.spec.max_steps,
            "episode {} ended early",
            r.episode_id
        );
        assert_eq!(
            trace.len() as u32,
            r.steps,
            "episode {}: one trace step per action",
            r.episode_id
        );
        matcher_steps += trace.iter().filter(|t| t.matcher_ran).count();
    }
    assert!(matcher_steps > 0, "the matcher never ran");
}
