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

/// The release's block width that means stuck (`if self.col_width == 7:`), and the longer
/// block it then draws (`length = 4`, `buf = 3`).
const RELEASE_STUCK_WIDTH: u32 = 7;
const RELEASE_STUCK_BLOCK_LENGTH: usize = 4;
const RELEASE_STUCK_BLOCK_OFFSET: usize = 3;

/// The embodiment and the motion state of one episode.
pub(crate) struct Motion {
    pub camera: CameraSpec,
    pub camera_height_m: f32,
    pub max_linear_m: f32,
    pub max_turn_rad: f32,
    pub max_pitch_rad: f32,
    pub prev_pose: Option<Pose>,
    pub last_forward_m: f32,
    /// The earlier rule's count of collisions in a row.
    pub collisions_in_row: u32,
    /// The release's `col_width`: 1, then + 2 for each still forward step in a row.
    pub col_width: u32,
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
            col_width: 1,
            stuck: false,
            no_path_steps: 0,
        }
    }

    /// Collision map and stuck detection after a forward command, as the release does it
    /// (`_plan`, @ 5c177bc):
    ///
    /// ```text
    /// if abs(x1 - x2) < 0.05 and abs(y1 - y2) < 0.05:
    ///     self.col_width += 2
    ///     if self.col_width == 7:
    ///         length = 4
    ///         buf = 3
    ///         self.been_stuck = True
    ///     self.col_width = min(self.col_width, 5)
    /// else:
    ///     self.col_width = 1
    /// dist = pu.get_l2_distance(x1, x2, y1, y2)
    /// if dist < args.collision_threshold:  # Collision
    ///     width = self.col_width
    /// ```
    ///
    /// so still steps widen the block 3, 5, 5, … and the third in a row sets
    /// [`Motion::stuck`] (with a longer block, from 3 cells ahead); a step that moved a little
    /// still draws a block of width 1. With `collision_moved_fraction` set, the earlier rule.
    pub fn note_collision(&mut self, map: &mut SemanticMap, pose: Pose, spec: &PlannerSpec) {
        let Some(prev) = self.prev_pose.filter(|_| self.last_forward_m > 0.0) else {
            return;
        };
        let (dx, dy) = (pose.x_m - prev.x_m, pose.y_m - prev.y_m);
        let moved = (dx * dx + dy * dy).sqrt();
        let (mut length, mut offset) = (
            spec.collision_block_length_cells,
            spec.collision_block_offset_cells,
        );
        let width = match spec.collision_moved_fraction {
            None => {
                if dx.abs() < spec.collision_still_m && dy.abs() < spec.collision_still_m {
                    self.col_width += 2;
                    if self.col_width == RELEASE_STUCK_WIDTH {
                        (length, offset) = (RELEASE_STUCK_BLOCK_LENGTH, RELEASE_STUCK_BLOCK_OFFSET);
                        self.stuck = true;
                    }
                    self.col_width = self.col_width.min(5);
                } else {
                    self.col_width = 1;
                }
                (moved < spec.collision_threshold_m).then_some(self.col_width)
            }
            Some(fraction) if moved < fraction * self.last_forward_m => {
                self.collisions_in_row += 1;
                let width = (2 * self.collisions_in_row - 1).min(5);
                if self.collisions_in_row >= spec.stuck_collisions {
                    self.stuck = true;
                    self.collisions_in_row = 0;
                }
                Some(width)
            }
            Some(_) => {
                self.collisions_in_row = 0;
                None
            }
        };
        let Some(width) = width else {
            return;
        };
        let cell_m = map.spec.cell_m;
        let width = width as i64;
        let (s, c) = prev.yaw_rad.sin_cos();
        for i in 0..length as i64 {
            for j in 0..width {
                let a = (i + offset as i64) as f32 * cell_m;
                let b = (j - width / 2) as f32 * cell_m;
                let (x, y) = (prev.x_m + a * c - b * s, prev.y_m + a * s + b * c);
                if let Some((gx, gy)) = map.cell_of(x, y) {
                    let k = map.index(gx, gy);
                    map.collision[k] = true;
                }
            }
        }
    }

    /// Whether `pose` lies at least `at_least_m` from the last step's pose along either axis
    /// of the start frame (false on the first step).
    pub fn moved_from_last(&self, pose: Pose, at_least_m: f32) -> bool {
        self.prev_pose.is_some_and(|p| {
            (pose.x_m - p.x_m).abs() >= at_least_m || (pose.y_m - p.y_m).abs() >= at_least_m
        })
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::MapSpec;
    use ieve_sim::physics::EmbodimentSpec;

    /// One forward command of 0.25 m from the origin that moved the agent `moved_m` ahead: the
    /// collision cells it drew (on a fresh map) and whether it made the agent stuck.
    fn step(motion: &mut Motion, moved_m: f32, spec: &PlannerSpec) -> (usize, bool) {
        let mut map = SemanticMap::new(&MapSpec::default());
        motion.prev_pose = Some(Pose::default());
        motion.last_forward_m = 0.25;
        motion.stuck = false;
        let pose = Pose {
            x_m: moved_m,
            ..Pose::default()
        };
        motion.note_collision(&mut map, pose, spec);
        (map.collision.iter().filter(|&&c| c).count(), motion.stuck)
    }

    #[test]
    fn collisions_count_and_block_as_in_the_release() {
        let spec = PlannerSpec::default();
        let mut m = Motion::for_embodiment(CameraSpec::agent(), &EmbodimentSpec::default());
        // Still steps: blocks 2 long and 3, then 5 wide; the third in a row is stuck, with a
        // block 4 long.
        assert_eq!(step(&mut m, 0.0, &spec), (6, false));
        assert_eq!(step(&mut m, 0.0, &spec), (10, false));
        assert_eq!(step(&mut m, 0.0, &spec), (20, true));
        // A step of 10 cm: a collision (< 0.20 m) but not still: width 1, the count restarts.
        assert_eq!(step(&mut m, 0.10, &spec), (2, false));
        assert_eq!(m.col_width, 1);
        assert_eq!(step(&mut m, 0.0, &spec), (6, false));
        // A full step draws nothing.
        assert_eq!(step(&mut m, 0.25, &spec), (0, false));
        // A turn (no forward command) is no collision.
        let mut map = SemanticMap::new(&MapSpec::default());
        m.last_forward_m = 0.0;
        m.note_collision(&mut map, Pose::default(), &spec);
        assert!(!map.collision.iter().any(|&c| c));
    }

    #[test]
    fn the_earlier_collision_rule_stays_a_named_option() {
        let spec = PlannerSpec {
            collision_moved_fraction: Some(0.5),
            ..PlannerSpec::default()
        };
        let mut m = Motion::for_embodiment(CameraSpec::agent(), &EmbodimentSpec::default());
        assert_eq!(step(&mut m, 0.0, &spec), (2, false));
        assert_eq!(step(&mut m, 0.10, &spec), (6, false));
        assert_eq!(step(&mut m, 0.0, &spec), (10, false));
        assert_eq!(step(&mut m, 0.0, &spec), (10, true));
        assert_eq!(step(&mut m, 0.20, &spec), (0, false));
    }
}
