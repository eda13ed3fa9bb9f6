//! The reference agents: the shortest-path follower (Habitat's `ShortestPathFollower` for
//! velocity control: an upper bound, granted the geodesic oracle) and a random agent (a lower
//! bound).

use glam::Vec3;
use ieve_sim::env::Observations;
use ieve_sim::nav::SplitMix64;
use ieve_sim::physics::{EmbodimentSpec, RobotState, VelocityAction, wrap_angle};

use crate::policy::{Agent, AgentError, EpisodeStart, Granted, Privileges};

/// Drives along the geodesic to the nearest view point and stops on it.
#[derive(Clone, Debug)]
pub struct ShortestPathFollower {
    /// Stop once the geodesic distance to the goal is below this, m.
    pub stop_distance_m: f32,
    /// Look-ahead along the path for the next waypoint, m.
    pub lookahead_m: f32,
    /// Turn in place when the heading error exceeds this, radians.
    pub turn_threshold_rad: f32,
    /// The body's per-step limits (from the episode start).
    embodiment: EmbodimentSpec,
}

impl Default for ShortestPathFollower {
    fn default() -> Self {
        ShortestPathFollower {
            stop_distance_m: 0.05,
            lookahead_m: 1.0,
            turn_threshold_rad: 0.5f32.to_radians(),
            embodiment: EmbodimentSpec::default(),
        }
    }
}

/// The action that turns by `turn_rad` (within one step's range) and moves `forward_m`.
fn action(spec: &EmbodimentSpec, turn_rad: f32, forward_m: f32) -> VelocityAction {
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
    fn privileges(&self) -> Privileges {
        Privileges {
            geodesic_oracle: true,
            ..Privileges::default()
        }
    }

    fn reset(&mut self, start: &EpisodeStart) -> Result<(), AgentError> {
        self.embodiment = start.embodiment.clone();
        Ok(())
    }

    fn act(
        &mut self,
        _obs: &Observations,
        granted: &Granted,
    ) -> Result<VelocityAction, AgentError> {
        let oracle = granted.oracle.ok_or_else(|| {
            AgentError("shortest-path: the geodesic oracle was not granted".into())
        })?;
        let state = oracle.state;
        let stop = VelocityAction {
            velocity_stop: 1.0,
            ..VelocityAction::default()
        };
        let Some(wp) = oracle.next_waypoint(state.position, self.lookahead_m) else {
            return Ok(stop);
        };
        if wp.distance_m < self.stop_distance_m || wp.direction == Vec3::ZERO {
            return Ok(stop);
        }
        let err = heading_error(&state, wp.direction);
        if err.abs() > self.turn_threshold_rad {
            return Ok(action(&self.embodiment, err, 0.0));
        }
        let to_waypoint = (wp.position - state.position) * Vec3::new(1.0, 0.0, 1.0);
        Ok(action(
            &self.embodiment,
            0.0,
            to_waypoint.length().min(wp.distance_m),
        ))
    }
}

/// Uniform random velocities; calls stop with a small probability each step. Seeded from the
/// episode's seed at `reset`.
#[derive(Clone, Debug)]
pub struct RandomAgent {
    rng: SplitMix64,
    pub stop_probability: f32,
}

impl Default for RandomAgent {
    fn default() -> Self {
        RandomAgent {
            rng: SplitMix64::new(0),
            stop_probability: 0.002,
        }
    }
}

impl Agent for RandomAgent {
    fn reset(&mut self, start: &EpisodeStart) -> Result<(), AgentError> {
        self.rng = SplitMix64::new(start.seed);
        Ok(())
    }

    fn act(
        &mut self,
        _obs: &Observations,
        _granted: &Granted,
    ) -> Result<VelocityAction, AgentError> {
        let mut u = || self.rng.next_f32() * 2.0 - 1.0;
        let (linear_velocity, angular_velocity) = (u(), u());
        let stop = self.rng.next_f32() < self.stop_probability;
        Ok(VelocityAction {
            linear_velocity,
            angular_velocity,
            camera_pitch_velocity: 0.0,
            velocity_stop: if stop { 1.0 } else { -1.0 },
        })
    }
}
