//! The IIN environment: an episode in a world (scene + collision + navigation grid), stepped by
//! velocity actions, observed through the robot's head camera, scored by the task metrics.
//!
//! `World` is built once per scene and shared by every episode in it; an [`Env`] is one episode.
//! The renderer is passed to each call (one renderer per thread), so envs on many threads share
//! nothing mutable. Depth and ids are rendered every step, colour only when asked for; the ground
//! truth instance image reaches the agent only when [`EnvSpec::ground_truth_instances`] is set.
//!
//! GPS + compass follow Habitat's episodic sensors: `gps_m = [forward, right]` of the agent in the
//! start pose's frame (forward = start heading), `compass_rad` = heading minus the start heading
//! (positive = turned left), wrapped to (−π, π].

use std::sync::Arc;
use std::time::Instant;

use glam::{Mat4, Quat, Vec3};
use ieve_scenes::Scene;
use serde::{Deserialize, Serialize};

use crate::episode::{Episode, Goal};
use crate::metrics::{EpisodeMetrics, EpisodeResult, GoalDistance, MetricsSpec, distance_to_goal};
use crate::nav::{DistanceField, NavGrid, NavSpec};
use crate::physics::{EmbodimentSpec, Physics, RobotState, VelocityAction, wrap_angle};
use crate::render::{CameraSpec, Frame, GpuScene, RenderError, Renderer, camera_pose};

/// Smallest [`EnvSpec::goal_image_px`]: the matchers' smallest image side (their keypoint
/// selection needs that many positions).
pub const MIN_GOAL_IMAGE_PX: u32 = 64;

/// Largest [`EnvSpec::max_steps`] (Habitat's IIN task: 1,000).
pub const MAX_STEPS: u32 = 100_000;

/// Everything that configures an episode run (plain data).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvSpec {
    /// The body; in JSON its numbers or an
    /// [`EmbodimentPreset`](crate::physics::EmbodimentPreset)'s name (`"ieve-release"`).
    #[serde(deserialize_with = "crate::physics::embodiment_or_preset")]
    pub embodiment: EmbodimentSpec,
    /// The head camera (its height comes from the embodiment); in JSON its numbers or a
    /// [`CameraPreset`](crate::render::CameraPreset)'s name (`"ieve-release"`).
    #[serde(deserialize_with = "crate::render::spec_or_preset")]
    pub camera: CameraSpec,
    /// Side of the square goal image, pixels.
    pub goal_image_px: u32,
    /// The episode ends after this many steps.
    pub max_steps: u32,
    pub metrics: MetricsSpec,
    pub nav: NavSpec,
    /// Hand the ground-truth instance image to the agent (oracle and ground-truth perception
    /// modes, dataset generators).
    pub ground_truth_instances: bool,
}

impl Default for EnvSpec {
    fn default() -> Self {
        EnvSpec {
            embodiment: EmbodimentSpec::default(),
            camera: CameraSpec::agent(),
            goal_image_px: 512,
            max_steps: 1000,
            metrics: MetricsSpec::default(),
            nav: NavSpec::default(),
            ground_truth_instances: false,
        }
    }
}

impl EnvSpec {
    /// Checks the embodiment, the camera, the metrics, the navigation grid, the step limit and
    /// the goal image's size; the error names the field (`camera: …`).
    pub fn validate(&self) -> Result<(), String> {
        self.embodiment
            .validate()
            .map_err(|e| format!("embodiment: {e}"))?;
        self.camera.validate().map_err(|e| format!("camera: {e}"))?;
        self.metrics
            .validate()
            .map_err(|e| format!("metrics: {e}"))?;
        self.nav.validate().map_err(|e| format!("nav: {e}"))?;
        if !(1..=MAX_STEPS).contains(&self.max_steps) {
            return Err(format!(
                "max_steps = {}: must be between 1 and {MAX_STEPS}",
                self.max_steps
            ));
        }
        let sides = MIN_GOAL_IMAGE_PX..=crate::render::MAX_SIDE_PX;
        if !sides.contains(&self.goal_image_px) {
            return Err(format!(
                "goal_image_px = {}: must be between {} and {} (the goal image's side, pixels)",
                self.goal_image_px,
                sides.start(),
                sides.end()
            ));
        }
        Ok(())
    }
}

/// Errors of an episode; each names the scene and episode.
#[derive(Debug, thiserror::Error)]
pub enum EnvError {
    #[error("scene {scene}: {message}")]
    World { scene: String, message: String },
    #[error("episode {episode}: {message}")]
    Episode { episode: String, message: String },
    #[error("episode {episode}: rendering failed: {error}")]
    Render { episode: String, error: RenderError },
}

/// A scene with its collision world and navigation grid, shared by its episodes.
#[derive(Debug)]
pub struct World {
    pub scene: Scene,
    pub physics: Physics,
    pub nav: NavGrid,
}

impl World {
    pub fn new(scene: Scene, spec: &EnvSpec) -> Result<World, EnvError> {
        let err = |message: String| EnvError::World {
            scene: scene.name.clone(),
            message,
        };
        let physics = Physics::new(&scene, &spec.embodiment).map_err(|e| err(e.to_string()))?;
        let nav = NavGrid::build(&scene, &spec.nav).map_err(|e| err(e.to_string()))?;
        Ok(World {
            scene,
            physics,
            nav,
        })
    }
}

/// What the agent senses after a reset or a step.
#[derive(Clone, Debug, PartialEq)]
pub struct Observations {
    pub width: u32,
    pub height: u32,
    /// RGB8 rows top to bottom, when asked for.
    pub rgb: Option<Vec<u8>>,
    /// z-depth, metres, clipped to the camera's range.
    pub depth_m: Vec<f32>,
    /// Ground-truth instance ids, only with [`EnvSpec::ground_truth_instances`].
    pub instance: Option<Vec<u32>>,
    pub gps_m: [f32; 2],
    pub compass_rad: f32,
    pub camera_pitch_rad: f32,
}

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepInfo {
    pub step: u32,
    pub collided: bool,
    pub stopped: bool,
    /// The episode is over (stop called or step limit reached).
    pub done: bool,
    /// Action components clipped this step.
    pub clipped: u32,
}

impl GoalDistance for DistanceField {
    fn distance_m(&self, p: Vec3) -> Option<f32> {
        self.distance(p)
    }
}

/// Where an episode's simulator time went, seconds (accumulated over reset and every step).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EnvTimings {
    /// Rendering the agent's observations and the goal image.
    pub render_secs: f64,
    /// Stepping the robot's physics.
    pub physics_secs: f64,
}

/// One episode being run.
pub struct Env {
    world: Arc<World>,
    gpu: Arc<GpuScene>,
    spec: EnvSpec,
    episode_id: String,
    scene_id: String,
    start: RobotState,
    state: RobotState,
    field: DistanceField,
    metrics: EpisodeMetrics,
    steps: u32,
    stopped: bool,
    clipped_total: u32,
    started: Instant,
    timings: std::cell::Cell<EnvTimings>,
    /// Instance ids of the last observation (kept for the harness, see [`Env::instance_ids`]).
    instance: std::cell::RefCell<Vec<u32>>,
}

/// How far (metres, across and up) an episode's start may be from the navigable floor.
pub const START_SLACK_M: f32 = 0.5;

impl Env {
    /// Starts `episode` (its goal resolved by the caller): places the robot and renders the
    /// first observation and the goal image (RGB, `goal_image_px`², the image goal's pose and
    /// hfov).
    pub fn reset(
        world: &Arc<World>,
        gpu: &Arc<GpuScene>,
        spec: &EnvSpec,
        renderer: &mut Renderer,
        episode: &Episode,
        goal: &Goal,
    ) -> Result<(Env, Observations, Frame), EnvError> {
        let started = Instant::now();
        let bad = |message: String| EnvError::Episode {
            episode: episode.episode_id.clone(),
            message,
        };
        let image_goal = episode.goal_image(goal).ok_or_else(|| {
            bad(format!(
                "goal_image_id {} out of range ({} images)",
                episode.goal_image_id,
                goal.image_goals.len()
            ))
        })?;
        let start = RobotState {
            position: episode.start_position_vec(),
            yaw_rad: episode.start_yaw_rad(),
            pitch_rad: 0.0,
        };
        if start.position.to_array().iter().any(|v| !v.is_finite()) {
            return Err(bad("start_position is not finite".into()));
        }
        let near = world
            .nav
            .snap_within(start.position, START_SLACK_M)
            .filter(|p| (p.y - start.position.y).abs() <= START_SLACK_M);
        if near.is_none() {
            return Err(bad(format!(
                "start_position {:?} is not on the navigable floor of {} (none within {START_SLACK_M} m)",
                start.position.to_array(),
                world.scene.name
            )));
        }
        let points: Vec<Vec3> = goal.view_point_positions().collect();
        if points.is_empty() {
            return Err(bad(format!("goal {} has no view points", goal.object_name)));
        }
        let field = world.nav.distance_field(&points);
        let d0 = distance_to_goal(&field, start.position);
        let metrics = EpisodeMetrics::new(start.position, d0).with_spec(spec.metrics);
        let goal_camera = CameraSpec {
            width_px: spec.goal_image_px,
            height_px: spec.goal_image_px,
            ..CameraSpec::goal(image_goal.hfov)
        };
        let goal_pose = Mat4::from_rotation_translation(
            Quat::from_array(image_goal.rotation).normalize(),
            Vec3::from_array(image_goal.position),
        );
        let render_err = |source| EnvError::Render {
            episode: episode.episode_id.clone(),
            error: source,
        };
        let render_started = Instant::now();
        let goal_image = renderer
            .render(gpu, &goal_camera, goal_pose, true)
            .map_err(render_err)?;
        let goal_render_secs = render_started.elapsed().as_secs_f64();
        let env = Env {
            world: Arc::clone(world),
            gpu: Arc::clone(gpu),
            spec: spec.clone(),
            episode_id: episode.episode_id.clone(),
            scene_id: episode.scene_id.clone(),
            start,
            state: start,
            field,
            metrics,
            steps: 0,
            stopped: false,
            clipped_total: 0,
            started,
            instance: Default::default(),
            timings: std::cell::Cell::new(EnvTimings {
                render_secs: goal_render_secs,
                physics_secs: 0.0,
            }),
        };
        let obs = env.observe(renderer, true)?;
        Ok((env, obs, goal_image))
    }

    /// Applies one action and observes (colour only if `want_rgb`).
    pub fn step(
        &mut self,
        renderer: &mut Renderer,
        action: &VelocityAction,
        want_rgb: bool,
    ) -> Result<(Observations, StepInfo), EnvError> {
        if self.is_done() {
            return Err(EnvError::Episode {
                episode: self.episode_id.clone(),
                message: "step after the episode ended".into(),
            });
        }
        let physics_started = Instant::now();
        let out = self
            .world
            .physics
            .step(&mut self.state, action)
            .map_err(|e| EnvError::Episode {
                episode: self.episode_id.clone(),
                message: format!("step {}: {e}", self.steps + 1),
            })?;
        let mut t = self.timings.get();
        t.physics_secs += physics_started.elapsed().as_secs_f64();
        self.timings.set(t);
        self.clipped_total += out.clipped;
        self.stopped |= out.stop;
        self.metrics.step(self.state.position, out.collided);
        self.steps += 1;
        let info = StepInfo {
            step: self.steps,
            collided: out.collided,
            stopped: self.stopped,
            done: self.is_done(),
            clipped: out.clipped,
        };
        Ok((self.observe(renderer, want_rgb)?, info))
    }

    /// Colour of the current view, rendered now (for an agent that learns only from a frame's
    /// depth and ids that it needs that frame's colour); the same pixels a colour observation
    /// of this pose has. Counted in the render time.
    pub fn render_rgb(&self, renderer: &mut Renderer) -> Result<Vec<u8>, EnvError> {
        self.render_view(renderer, true)?
            .rgb
            .ok_or_else(|| EnvError::Episode {
                episode: self.episode_id.clone(),
                message: "the renderer returned no colour".into(),
            })
    }

    /// The head camera's frame at the current state (colour only if `want_rgb`), its time
    /// added to the render time.
    fn render_view(&self, renderer: &mut Renderer, want_rgb: bool) -> Result<Frame, EnvError> {
        let s = &self.state;
        let eye = s.position + Vec3::Y * self.spec.embodiment.camera_height_m;
        let render_started = Instant::now();
        let frame = renderer
            .render(
                &self.gpu,
                &self.spec.camera,
                camera_pose(eye, s.yaw_rad, s.pitch_rad),
                want_rgb,
            )
            .map_err(|source| EnvError::Render {
                episode: self.episode_id.clone(),
                error: source,
            })?;
        let mut t = self.timings.get();
        t.render_secs += render_started.elapsed().as_secs_f64();
        self.timings.set(t);
        Ok(frame)
    }

    fn observe(&self, renderer: &mut Renderer, want_rgb: bool) -> Result<Observations, EnvError> {
        let s = &self.state;
        let frame = self.render_view(renderer, want_rgb)?;
        let instance = self
            .spec
            .ground_truth_instances
            .then(|| frame.instance.clone());
        *self.instance.borrow_mut() = frame.instance;
        let rel = s.position - self.start.position;
        let fwd = self.start.forward();
        let right = Vec3::new(-fwd.z, 0.0, fwd.x);
        Ok(Observations {
            width: frame.width,
            height: frame.height,
            rgb: frame.rgb,
            depth_m: frame.depth_m,
            instance,
            gps_m: [rel.dot(fwd), rel.dot(right)],
            compass_rad: wrap_angle(s.yaw_rad - self.start.yaw_rad),
            camera_pitch_rad: s.pitch_rad,
        })
    }

    pub fn is_done(&self) -> bool {
        self.stopped || self.steps >= self.spec.max_steps
    }

    /// The robot's true state (for oracle agents, traces and tests).
    pub fn state(&self) -> RobotState {
        self.state
    }

    /// The robot's state at reset (the frame GPS and compass are relative to).
    pub fn start_state(&self) -> RobotState {
        self.start
    }

    /// Ground-truth instance ids of the last observation, whatever the agent's privileges: for
    /// the harness's own bookkeeping (what was in view), never to be handed to an agent that
    /// lacks [`EnvSpec::ground_truth_instances`].
    pub fn instance_ids(&self) -> std::cell::Ref<'_, Vec<u32>> {
        self.instance.borrow()
    }

    /// The geodesic distance field to the goal's view points (privileged: for the
    /// shortest-path follower and the metrics).
    pub fn goal_field(&self) -> &DistanceField {
        &self.field
    }

    /// Current DistanceToGoal, metres (infinite where unreachable).
    pub fn distance_to_goal_m(&self) -> f32 {
        distance_to_goal(&self.field, self.state.position)
    }

    pub fn steps(&self) -> u32 {
        self.steps
    }

    pub fn embodiment(&self) -> &EmbodimentSpec {
        &self.spec.embodiment
    }

    pub fn clipped_total(&self) -> u32 {
        self.clipped_total
    }

    /// Rendering and physics time so far (wall clock: for cost reports, never for results).
    pub fn timings(&self) -> EnvTimings {
        self.timings.get()
    }

    /// The episode's measures as if it ended now (Habitat's per-step `info`): success only once
    /// stop was called.
    pub fn measures(&self) -> EpisodeResult {
        let d = self.distance_to_goal_m();
        let wall = self.started.elapsed().as_secs_f64();
        let result = self.metrics.clone().finish(self.stopped, d, wall);
        EpisodeResult {
            clipped_actions: self.clipped_total,
            ..result
        }
        .for_episode(self.episode_id.clone(), self.scene_id.clone())
    }

    /// Ends the episode and scores it.
    pub fn finish(self) -> EpisodeResult {
        self.measures()
    }
}

/// Environment throughput, from [`bench_steps`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepBench {
    pub scene: String,
    pub threads: usize,
    pub steps_per_thread: u32,
    /// Steps per second of all threads together (each its own renderer), RGB + depth + ids.
    pub steps_per_s: f64,
    /// The threads waited for each other after every step (as a vector environment steps).
    #[serde(default)]
    pub lockstep: bool,
}

/// Steps `threads` environments side by side, each for `steps` random-velocity steps over
/// `episode` (restarting it when it ends; thread `t` draws from `SplitMix64::new(t + 1)`),
/// rendering colour, depth and ids every step; returns all steps (and one reset) over the wall
/// time, all threads started together after an untimed warm-up reset. With `lockstep` every
/// step starts when all threads finished the previous one (how a vector environment steps:
/// free-running threads overlap one's CPU work with another's rasterising, a batch step
/// cannot).
pub fn bench_steps(
    world: &Arc<World>,
    spec: &EnvSpec,
    episode: &Episode,
    goal: &Goal,
    threads: usize,
    steps: u32,
    lockstep: bool,
) -> Result<StepBench, EnvError> {
    let barrier = std::sync::Barrier::new(threads);
    let results: Vec<Result<f64, EnvError>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let barrier = &barrier;
                s.spawn(move || -> Result<f64, EnvError> {
                    let render_err = |source| EnvError::Render {
                        episode: episode.episode_id.clone(),
                        error: source,
                    };
                    // A fresh renderer, the scene uploaded and one untimed reset (the driver
                    // compiles its shader variants on the first frames): steady state is timed.
                    let setup = Renderer::new(&crate::render::RendererOptions::default())
                        .and_then(|r| r.upload(&world.scene).map(|g| (r, Arc::new(g))))
                        .map_err(render_err)
                        .and_then(|(mut r, g)| {
                            Env::reset(world, &g, spec, &mut r, episode, goal)?;
                            Ok((r, g))
                        });
                    barrier.wait();
                    let (mut renderer, gpu) = setup?;
                    let mut rng = crate::nav::SplitMix64::new(t as u64 + 1);
                    let started = Instant::now();
                    let (mut env, _, _) =
                        Env::reset(world, &gpu, spec, &mut renderer, episode, goal)?;
                    for _ in 0..steps {
                        if lockstep {
                            barrier.wait();
                        }
                        if env.is_done() {
                            env = Env::reset(world, &gpu, spec, &mut renderer, episode, goal)?.0;
                        }
                        let a = VelocityAction {
                            linear_velocity: rng.next_f32() * 2.0 - 1.0,
                            angular_velocity: rng.next_f32() * 2.0 - 1.0,
                            camera_pitch_velocity: 0.0,
                            velocity_stop: -1.0,
                        };
                        env.step(&mut renderer, &a, true)?;
                    }
                    Ok(started.elapsed().as_secs_f64())
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join().unwrap_or_else(|_| {
                    Err(EnvError::World {
                        scene: world.scene.name.clone(),
                        message: "a bench thread panicked".into(),
                    })
                })
            })
            .collect()
    });
    let mut wall = 0.0f64;
    for r in results {
        wall = wall.max(r?);
    }
    Ok(StepBench {
        scene: world.scene.name.clone(),
        threads,
        steps_per_thread: steps,
        steps_per_s: (threads as f64 * steps as f64) / wall.max(1e-9),
        lockstep,
    })
}
