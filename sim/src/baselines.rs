//! Reference agents and the episode loop: the shortest-path follower (Habitat's
//! `ShortestPathFollower` for velocity control: an upper bound that sees the geodesic field) and
//! a random agent (a lower bound).

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::env::{Env, EnvError, EnvSpec, Observations, World};
use crate::episode::{Episode, Goal};
use crate::metrics::EpisodeResult;
use crate::nav::SplitMix64;
use crate::physics::{RobotState, VelocityAction, wrap_angle};
use crate::render::{GpuScene, Renderer};

/// A policy: one action per step.
pub trait Agent {
    /// Whether the agent needs colour this step (colour costs half a frame on a CPU).
    fn wants_rgb(&self) -> bool {
        false
    }
    fn act(&mut self, env: &Env, obs: &Observations) -> VelocityAction;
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
pub fn run_episode(
    world: &World,
    gpu: &GpuScene,
    spec: &EnvSpec,
    renderer: &mut Renderer,
    episode: &Episode,
    goal: &Goal,
    agent: &mut dyn Agent,
) -> EpisodeResult {
    let mut run = |renderer: &mut Renderer| -> Result<EpisodeResult, EnvError> {
        let (mut env, mut obs, _goal_image) =
            Env::reset(world, gpu, spec, renderer, episode, goal)?;
        while !env.is_done() {
            let a = agent.act(&env, &obs);
            let want_rgb = agent.wants_rgb();
            obs = env.step(renderer, &a, want_rgb)?.0;
        }
        Ok(env.finish())
    };
    run(renderer).unwrap_or_else(|e| {
        EpisodeResult::errored(&episode.episode_id, &episode.scene_id, e.to_string())
    })
}
