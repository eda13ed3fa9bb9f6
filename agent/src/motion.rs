//! The per-step body shared by [`crate::agent::IeveAgent`] and [`crate::mod_iin::ModIinAgent`]:
//! the embodiment's limits, the collision map and stuck detection, the agent's cell, steering
//! towards the planner's short-term goal, the velocity action, and the random recovery goal.
//! Both agents keep a [`Motion`] in their per-episode state and call it at the same points of
//! their loops; only their decision rules and goal maps differ.

use crate::policy::{AgentError, EpisodeStart};
use ieve_sim::nav::SplitMix64;
use ieve_sim::physics::{EmbodimentSpec, VelocityAction, wrap_angle};
use ieve_sim::render::CameraSpec;

use crate::mapping::{Pose, SemanticMap};
use crate::planner::PlannerSpec;

/// The embodiment and the motion state of one episode.
pub(crate) struct Motion {
    pub camera: CameraSpec,
    pub camera_height_m: f32,
    pub max_linear_m: f32,
    pub max_turn_rad: f32,
    pub max_pitch_rad: f32,
    pub prev_pose: Option<Pose>,
    pub last_forward_m: f32,
    pub collisions_in_row: u32,
    /// Set by repeated collisions or by repeatedly finding no path; the agent's loop clears it.
    pub stuck: bool,
    pub no_path_steps: u32,
}

impl Motion {
    /// The episode's embodiment, nothing moved yet.
    pub fn new(start: &EpisodeStart) -> Motion {
        Motion::for_embodiment(*start.camera, start.embodiment)
    }

    /// The same, from the camera and the embodiment alone.
    pub fn for_embodiment(camera: CameraSpec, embodiment: &EmbodimentSpec) -> Motion {
        Motion {
            camera,
            camera_height_m: embodiment.camera_height_m,
            max_linear_m: embodiment.max_linear_m_per_step,
            max_turn_rad: embodiment.max_angular_deg_per_step.to_radians(),
            max_pitch_rad: embodiment.max_pitch_deg_per_step.to_radians(),
            prev_pose: None,
            last_forward_m: 0.0,
            collisions_in_row: 0,
            stuck: false,
            no_path_steps: 0,
        }
    }

    /// Collision map and stuck detection: when the last forward step moved less than
    /// `collision_moved_fraction` of what was asked, block cells ahead of the previous pose
    /// (wider with each collision in a row) and, after `stuck_collisions` in a row, set
    /// [`Motion::stuck`].
    pub fn note_collision(&mut self, map: &mut SemanticMap, pose: Pose, spec: &PlannerSpec) {
        let cell_m = map.spec.cell_m;
        if let Some(prev) = self.prev_pose
            && self.last_forward_m > 0.0
        {
            let moved = ((pose.x_m - prev.x_m).powi(2) + (pose.y_m - prev.y_m).powi(2)).sqrt();
            if moved < spec.collision_moved_fraction * self.last_forward_m {
                self.collisions_in_row += 1;
                let width = (2 * self.collisions_in_row - 1).min(5) as i64;
                let (s, c) = prev.yaw_rad.sin_cos();
                for i in 0..spec.collision_block_length_cells as i64 {
                    for j in 0..width {
                        let a = (i + spec.collision_block_offset_cells as i64) as f32 * cell_m;
                        let b = (j - width / 2) as f32 * cell_m;
                        let (x, y) = (prev.x_m + a * c - b * s, prev.y_m + a * s + b * c);
                        if let Some((gx, gy)) = map.cell_of(x, y) {
                            let k = map.index(gx, gy);
                            map.collision[k] = true;
                        }
                    }
                }
                if self.collisions_in_row >= spec.stuck_collisions {
                    self.stuck = true;
                    self.collisions_in_row = 0;
                }
            } else {
                self.collisions_in_row = 0;
            }
        }
    }

    /// Forward distance and turn towards `short_term_goal` (a map cell): turn in place beyond
    /// the turn threshold, else step forward. With no goal, look around; after three such steps
    /// in a row, set [`Motion::stuck`].
    pub fn steer(
        &mut self,
        map: &SemanticMap,
        pose: Pose,
        short_term_goal: Option<usize>,
        spec: &PlannerSpec,
    ) -> (f32, f32) {
        let size = map.size;
        match short_term_goal {
            Some(k) => {
                self.no_path_steps = 0;
                let (gx, gy) = map.cell_centre_m(k % size, k / size);
                let rel = wrap_angle((gy - pose.y_m).atan2(gx - pose.x_m) - pose.yaw_rad);
                if rel.abs() > spec.turn_threshold_deg.to_radians() {
                    (0.0, rel.clamp(-self.max_turn_rad, self.max_turn_rad))
                } else {
                    (spec.forward_m.min(self.max_linear_m), rel)
                }
            }
            None => {
                // No ring cell leads closer: look around; after a few steps, unstick.
                self.no_path_steps += 1;
                if self.no_path_steps >= 3 {
                    self.stuck = true;
                    self.no_path_steps = 0;
                }
                (0.0, 45f32.to_radians())
            }
        }
    }

    /// The velocity action for `forward_m`, `turn_rad` and `stop` (the camera pitched towards
    /// the planner's pitch); remembers `pose` and `forward_m` for the next step's collision
    /// check.
    pub fn act(
        &mut self,
        pose: Pose,
        forward_m: f32,
        turn_rad: f32,
        stop: bool,
        camera_pitch_rad: f32,
        spec: &PlannerSpec,
    ) -> VelocityAction {
        let pitch_target = spec.camera_pitch_deg.to_radians();
        let action = VelocityAction {
            linear_velocity: 2.0 * (forward_m / self.max_linear_m).clamp(0.0, 1.0) - 1.0,
            angular_velocity: (turn_rad / self.max_turn_rad).clamp(-1.0, 1.0),
            camera_pitch_velocity: ((pitch_target - camera_pitch_rad) / self.max_pitch_rad)
                .clamp(-1.0, 1.0),
            velocity_stop: if stop { 1.0 } else { -1.0 },
        };
        self.last_forward_m = forward_m;
        self.prev_pose = Some(pose);
        action
    }
}

/// The episode's seed: the simulator's, mixed with the agent configuration's.
pub(crate) fn episode_seed(start_seed: u64, config_seed: u64) -> u64 {
    start_seed ^ config_seed.wrapping_mul(0x9E37_79B9_7F4A_7C15)
}

/// The map cell (flat index) the agent stands on; an error once it has left the map.
pub(crate) fn agent_cell(map: &SemanticMap, pose: Pose) -> Result<usize, AgentError> {
    let size = map.size;
    map.cell_of(pose.x_m, pose.y_m)
        .map(|(x, y)| map.index(x, y))
        .ok_or_else(|| AgentError(format!("the agent left the {size}² map")))
}

/// A random visited cell farther than the unstuck distance (the release's recovery goal).
pub(crate) fn recovery_goal(
    map: &SemanticMap,
    agent: usize,
    spec: &PlannerSpec,
    rng: &mut SplitMix64,
) -> Option<usize> {
    let size = map.size;
    let (ax, ay) = ((agent % size) as i64, (agent / size) as i64);
    let min2 = (spec.unstuck_min_distance_cells as i64).pow(2);
    let [x0, y0, x1, y1] = map.touched_box;
    let pool: Vec<usize> = (y0..=y1)
        .flat_map(|y| (x0..=x1).map(move |x| y * size + x))
        .filter(|&k| {
            let (x, y) = ((k % size) as i64, (k / size) as i64);
            map.visited[k] && (x - ax).pow(2) + (y - ay).pow(2) > min2
        })
        .collect();
    if pool.is_empty() {
        return None;
    }
    Some(pool[(rng.next_u64() % pool.len() as u64) as usize])
}
