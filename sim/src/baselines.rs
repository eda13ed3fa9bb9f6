//! Reference agents and the episode loop: the shortest-path follower (Habitat's
//! `ShortestPathFollower` for velocity control: an upper bound that sees the geodesic field) and
//! a random agent (a lower bound).

use glam::Vec3;
use ieve_scenes::Category;
use serde::{Deserialize, Serialize};

use crate::env::{Env, EnvError, EnvSpec, Observations, World};
use crate::episode::{Episode, Goal};
use crate::metrics::EpisodeResult;
use crate::nav::SplitMix64;
use crate::physics::{EmbodimentSpec, RobotState, VelocityAction, wrap_angle};
use crate::render::{CameraSpec, Frame, GpuScene, Renderer};

/// What an agent may see beyond its sensors; the episode loop grants exactly what the agent
/// asks for, and perception modes that use ground truth say so here (recorded by the runner).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Privileges {
    /// The ground-truth instance image every step ([`EnvSpec::ground_truth_instances`]) and in
    /// the goal image.
    pub ground_truth_instances: bool,
    /// The scene's instance id → category table.
    pub category_table: bool,
    /// The goal's instance id.
    pub goal_object_id: bool,
}

/// What an agent is told when an episode starts.
#[derive(Clone, Copy, Debug)]
pub struct EpisodeStart<'a> {
    pub episode_id: &'a str,
    pub scene_id: &'a str,
    /// The goal image (RGB; its instance ids are empty unless
    /// [`Privileges::ground_truth_instances`] was granted).
    pub goal_image: &'a Frame,
    /// The goal camera's horizontal field of view, degrees.
    pub goal_hfov_deg: f32,
    /// The agent's head camera.
    pub camera: &'a CameraSpec,
    pub embodiment: &'a EmbodimentSpec,
    pub max_steps: u32,
    /// Instance id → category, with [`Privileges::category_table`].
    pub category_table: Option<&'a [Option<Category>]>,
    /// The goal's instance id, with [`Privileges::goal_object_id`].
    pub goal_object_id: Option<u32>,
    /// A seed for the agent's own randomness, fixed per episode.
    pub seed: u64,
}

/// An agent's failure (a model that did not load, a bad goal image); the episode is recorded as
/// errored with this message and the batch goes on.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct AgentError(pub String);

/// A policy: one action per step.
pub trait Agent {
    /// What the agent needs to be told beyond its sensors (nothing by default).
    fn privileges(&self) -> Privileges {
        Privileges::default()
    }
    /// Called once per episode, before the first action.
    fn reset(&mut self, _start: &EpisodeStart) -> Result<(), AgentError> {
        Ok(())
    }
    /// Whether the agent needs colour this step (colour costs half a frame on a CPU).
    fn wants_rgb(&self) -> bool {
        false
    }
    fn act(&mut self, env: &Env, obs: &Observations) -> VelocityAction;
    /// [`Agent::act`] for agents that can fail mid-episode (the episode is then errored).
    fn try_act(&mut self, env: &Env, obs: &Observations) -> Result<VelocityAction, AgentError> {
        Ok(self.act(env, obs))
    }
}

/// Seed of an episode's agent randomness: FNV-1a of its scene and episode ids.
pub fn episode_seed(scene_id: &str, episode_id: &str) -> u64 {
    ieve_io::fnv1a64(&[scene_id.as_bytes(), &[0u8], episode_id.as_bytes()].concat())
}

/// Closed set of the reference agents.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BaselineKind {
    ShortestPath,
    Random,
}

/// Drives along the geodesic to the nearest view point and stops on it.
#[derive(Clone, Debug)]
pub struct ShortestPathFollower {
    /// Stop once the geodesic distance to the goal is below this, m.
    pub stop_distance_m: f32,
    /// Look-ahead along the path for the next waypoint, m.
    pub lookahead_m: f32,
    /// Turn in place when the heading error exceeds this, radians.
    pub turn_threshold_rad: f32,
}

impl Default for ShortestPathFollower {
    fn default() -> Self {
        ShortestPathFollower {
            stop_distance_m: 0.05,
            lookahead_m: 1.0,
            turn_threshold_rad: 0.5f32.to_radians(),
        }
    }
}

/// The action that turns by `turn_rad` (within one step's range) and moves `forward_m`.
fn action(env: &Env, turn_rad: f32, forward_m: f32) -> VelocityAction {
    let spec = env.embodiment();
    let max_turn = spec.max_angular_deg_per_step.to_radians();
    VelocityAction {
        linear_velocity: 2.0 * (forward_m / spec.max_linear_m_per_step).clamp(0.0, 1.0) - 1.0,
        angular_velocity: (turn_rad / max_turn).clamp(-1.0, 1.0),
        camera_pitch_velocity: 0.0,
        velocity_stop: -1.0,
    }
}

fn heading_error(state: &RobotState, direction: Vec3) -> f32 {
    let want = (-direction.x).atan2(-direction.z);
    wrap_angle(want - state.yaw_rad)
}

impl Agent for ShortestPathFollower {
    fn act(&mut self, env: &Env, _obs: &Observations) -> VelocityAction {
        let state = env.state();
        let stop = VelocityAction {
            velocity_stop: 1.0,
            ..VelocityAction::default()
        };
        let Some(wp) = env
            .goal_field()
            .next_waypoint(state.position, self.lookahead_m)
        else {
            return stop;
        };
        if wp.distance_m < self.stop_distance_m || wp.direction == Vec3::ZERO {
            return stop;
        }
        let err = heading_error(&state, wp.direction);
        if err.abs() > self.turn_threshold_rad {
            return action(env, err, 0.0);
        }
        let to_waypoint = (wp.position - state.position) * Vec3::new(1.0, 0.0, 1.0);
        action(env, 0.0, to_waypoint.length().min(wp.distance_m))
    }
}

/// Uniform random velocities; calls stop with a small probability each step.
#[derive(Clone, Debug)]
pub struct RandomAgent {
    rng: SplitMix64,
    pub stop_probability: f32,
}

impl RandomAgent {
    pub fn new(seed: u64) -> Self {
        RandomAgent {
            rng: SplitMix64::new(seed),
            stop_probability: 0.002,
        }
    }
}

impl Agent for RandomAgent {
    fn act(&mut self, _env: &Env, _obs: &Observations) -> VelocityAction {
        let mut u = || self.rng.next_f32() * 2.0 - 1.0;
        let (linear_velocity, angular_velocity) = (u(), u());
        let stop = self.rng.next_f32() < self.stop_probability;
        VelocityAction {
            linear_velocity,
            angular_velocity,
            camera_pitch_velocity: 0.0,
            velocity_stop: if stop { 1.0 } else { -1.0 },
        }
    }
}

/// Runs one episode to its end. Failures are returned as an errored result (the batch goes on).
///
/// The agent is granted the [`Privileges`] it asks for: `spec.ground_truth_instances` is turned
/// on for agents that need it, the goal image's ids are cleared for those that do not.
pub fn run_episode(
    world: &World,
    gpu: &GpuScene,
    spec: &EnvSpec,
    renderer: &mut Renderer,
    episode: &Episode,
    goal: &Goal,
    agent: &mut dyn Agent,
) -> EpisodeResult {
    let privileges = agent.privileges();
    let mut spec = spec.clone();
    spec.ground_truth_instances |= privileges.ground_truth_instances;
    let table = privileges
        .category_table
        .then(|| world.scene.annotation.category_table());
    let mut run = |renderer: &mut Renderer| -> Result<EpisodeResult, EnvError> {
        let (mut env, mut obs, mut goal_image) =
            Env::reset(world, gpu, &spec, renderer, episode, goal)?;
        if !privileges.ground_truth_instances {
            goal_image.instance.clear();
        }
        let agent_err = |e: AgentError, step: u32| EnvError::Episode {
            episode: episode.episode_id.clone(),
            message: format!("agent, step {step}: {e}"),
        };
        let hfov = episode
            .goal_image(goal)
            .map(|g| g.hfov)
            .unwrap_or(spec.camera.hfov_deg);
        let start = EpisodeStart {
            episode_id: &episode.episode_id,
            scene_id: &episode.scene_id,
            goal_image: &goal_image,
            goal_hfov_deg: hfov,
            camera: &spec.camera,
            embodiment: &spec.embodiment,
            max_steps: spec.max_steps,
            category_table: table.as_deref(),
            goal_object_id: privileges.goal_object_id.then_some(goal.object_id),
            seed: episode_seed(&episode.scene_id, &episode.episode_id),
        };
        agent.reset(&start).map_err(|e| agent_err(e, 0))?;
        while !env.is_done() {
            let a = agent
                .try_act(&env, &obs)
                .map_err(|e| agent_err(e, env.steps()))?;
            let want_rgb = agent.wants_rgb();
            obs = env.step(renderer, &a, want_rgb)?.0;
        }
        Ok(env.finish())
    };
    run(renderer).unwrap_or_else(|e| {
        EpisodeResult::errored(&episode.episode_id, &episode.scene_id, e.to_string())
    })
}
