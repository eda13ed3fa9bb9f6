//! The global policy's input (IEVE `main.py`, `global_input` and `extras`), from a
//! [`SemanticMap`]:
//!
//! - channels 0–3: obstacle, explored, current location (a 5 × 5 patch at the agent), visited
//!   (the trajectory, and the current patch) of the **local window**: `size / DOWNSCALING`
//!   cells a side, centred on the agent and clamped to the map (the release's
//!   `get_local_map_boundaries`; 720 / 3 = 240 cells = 12 m at 5 cm);
//! - channels 4–7: the same four channels of the **whole map**, max-pooled by `DOWNSCALING`
//!   (`nn.MaxPool2d(args.global_downscaling)`);
//! - channels 8–13: the local window's category channels, `Category::ALL` order;
//! - extras: the orientation bin `int((yaw_deg + 180) / 5)` (0..72) and the goal category.
//!
//! Layout: `map[(c * side + row) * side + col]`, row = map y, col = map x. The release's action
//! is two sigmoid outputs read as `[row, col]` of the local window (`global_goals`, then
//! `goal_maps[e][gx, gy] = 1`); [`PolicyInput::goal_cell`] reads it the same way.

use ieve_scenes::Category;
use ieve_sim::physics::wrap_angle;

use crate::mapping::{Pose, SemanticMap};

/// The local window's side as a share of the map's (`global_downscaling` in the release).
pub const DOWNSCALING: usize = 3;
/// Input channels: 4 local, 4 global, one per goal category.
pub const CHANNELS: usize = 8 + Category::ALL.len();
/// Orientation bins of the release's embedding (`nn.Embedding(72, 8)`, 5° each).
pub const ORIENTATION_BINS: i64 = 72;
/// Half side of the current-location patch, cells (the release's `loc_r - 2 : loc_r + 3`).
const PATCH: i64 = 2;

/// One decision's input.
#[derive(Clone, Debug, PartialEq)]
pub struct PolicyInput {
    /// `CHANNELS × side × side`, see the module docs.
    pub map: Vec<f32>,
    pub side: usize,
    /// The local window's first cell in the map, `[x0, y0]`.
    pub origin: [usize; 2],
    pub orientation_bin: i64,
    /// `Category::index` of the goal.
    pub goal_category: i64,
}

impl PolicyInput {
    /// The map cell (flat index into a map of side `size`) that an action in [0, 1]² names:
    /// `[row, col]` of the local window, `int(a · side)` clamped to the window (non-finite
    /// values read as 0).
    pub fn goal_cell(&self, action: [f32; 2], size: usize) -> usize {
        let at = |a: f32| {
            let a = if a.is_finite() {
                a.clamp(0.0, 1.0)
            } else {
                0.0
            };
            ((a * self.side as f32) as usize).min(self.side - 1)
        };
        let (row, col) = (at(action[0]), at(action[1]));
        (self.origin[1] + row) * size + self.origin[0] + col
    }

    /// The value of channel `c` at window cell (`row`, `col`).
    pub fn at(&self, c: usize, row: usize, col: usize) -> f32 {
        self.map[(c * self.side + row) * self.side + col]
    }
}

/// The orientation bin of a yaw (radians, the map frame).
pub fn orientation_bin(yaw_rad: f32) -> i64 {
    let deg = wrap_angle(yaw_rad).to_degrees();
    (((deg + 180.0) / 5.0).floor() as i64).clamp(0, ORIENTATION_BINS - 1)
}

/// The input for the agent at `pose` looking for `goal`.
pub fn policy_input(map: &SemanticMap, pose: Pose, goal: Category) -> PolicyInput {
    let size = map.size;
    let side = size / DOWNSCALING;
    let (ax, ay) = map
        .cell_of(pose.x_m, pose.y_m)
        .unwrap_or((size / 2, size / 2));
    let corner = |a: usize| a.saturating_sub(side / 2).min(size - side);
    let (x0, y0) = (corner(ax), corner(ay));
    let in_patch = |x: usize, y: usize| {
        (x as i64 - ax as i64).abs() <= PATCH && (y as i64 - ay as i64).abs() <= PATCH
    };
    let plane = side * side;
    let mut out = vec![0f32; CHANNELS * plane];
    // The four map channels at cell (x, y).
    let cell = |x: usize, y: usize| -> [f32; 4] {
        let k = y * size + x;
        let here = in_patch(x, y);
        [
            map.obstacle[k],
            map.explored[k],
            if here { 1.0 } else { 0.0 },
            if here || map.visited[k] { 1.0 } else { 0.0 },
        ]
    };
    for row in 0..side {
        for col in 0..side {
            let (x, y) = (x0 + col, y0 + row);
            let v = cell(x, y);
            let l = row * side + col;
            for (c, &value) in v.iter().enumerate() {
                out[c * plane + l] = value;
            }
            let k = y * size + x;
            for (c, channel) in map.category.iter().enumerate() {
                out[(8 + c) * plane + l] = channel[k];
            }
        }
    }
    // The whole map, max-pooled: only the touched box (and the patch, inside it) is non-zero.
    let [bx0, by0, bx1, by1] = map.touched_box;
    let (px0, py0) = (bx0.min(ax) / DOWNSCALING, by0.min(ay) / DOWNSCALING);
    let (px1, py1) = (
        (bx1.max(ax) / DOWNSCALING).min(side - 1),
        (by1.max(ay) / DOWNSCALING).min(side - 1),
    );
    for row in py0..=py1 {
        for col in px0..=px1 {
            let mut m = [0f32; 4];
            for y in row * DOWNSCALING..(row + 1) * DOWNSCALING {
                for x in col * DOWNSCALING..(col + 1) * DOWNSCALING {
                    for (a, b) in m.iter_mut().zip(cell(x, y)) {
                        *a = a.max(b);
                    }
                }
            }
            let l = row * side + col;
            for (c, &value) in m.iter().enumerate() {
                out[(4 + c) * plane + l] = value;
            }
        }
    }
    PolicyInput {
        map: out,
        side,
        origin: [x0, y0],
        orientation_bin: orientation_bin(pose.yaw_rad),
        goal_category: goal.index() as i64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mapping::MapSpec;

    #[test]
    fn the_window_follows_the_agent_and_the_action_names_its_cells() {
        let mut map = SemanticMap::new(&MapSpec::default());
        let pose = Pose {
            x_m: 1.0,
            y_m: -0.5,
            yaw_rad: 0.0,
        };
        map.mark_agent(None, pose);
        let (ax, ay) = map.cell_of(pose.x_m, pose.y_m).unwrap();
        let k = map.index(ax + 7, ay);
        map.obstacle[k] = 1.0;
        map.category[Category::Bed.index()][k] = 0.5;
        let input = policy_input(&map, pose, Category::Bed);
        assert_eq!(input.side, 240);
        assert_eq!(input.map.len(), CHANNELS * 240 * 240);
        // Centred: the agent is at the window's centre cell.
        let (row, col) = (ay - input.origin[1], ax - input.origin[0]);
        assert_eq!((row, col), (120, 120));
        assert_eq!(input.at(2, row, col), 1.0);
        assert_eq!(input.at(3, row + 2, col - 2), 1.0);
        assert_eq!(input.at(2, row + 3, col), 0.0);
        assert_eq!(input.at(0, row, col + 7), 1.0);
        assert_eq!(input.at(8 + Category::Bed.index(), row, col + 7), 0.5);
        assert_eq!(input.at(1, row, col), 1.0, "the body's disk is explored");
        // The whole map, pooled by 3: the obstacle's pooled cell.
        assert_eq!(input.at(4, (ay) / 3, (ax + 7) / 3), 1.0);
        assert_eq!(input.at(4, ay / 3 + 5, ax / 3), 0.0);
        assert_eq!(input.goal_category, Category::Bed.index() as i64);
        // [row, col] in [0, 1]²; the window's far corner is clamped inside it.
        assert_eq!(
            input.goal_cell([0.5, 0.5], map.size),
            map.index(input.origin[0] + 120, input.origin[1] + 120)
        );
        assert_eq!(
            input.goal_cell([1.0, 0.0], map.size),
            map.index(input.origin[0], input.origin[1] + 239)
        );
        assert_eq!(
            input.goal_cell([f32::NAN, 2.0], map.size),
            map.index(input.origin[0] + 239, input.origin[1])
        );
    }

    #[test]
    fn the_window_is_clamped_to_the_map_and_orientations_fill_72_bins() {
        let map = SemanticMap::new(&MapSpec::default());
        let edge = Pose {
            x_m: -17.9,
            y_m: 17.9,
            yaw_rad: 0.0,
        };
        let input = policy_input(&map, edge, Category::Tv);
        assert_eq!(input.origin, [0, 720 - 240]);
        assert_eq!(orientation_bin(0.0), 36);
        assert_eq!(orientation_bin(std::f32::consts::PI), 71);
        assert_eq!(orientation_bin(-std::f32::consts::PI + 1e-4), 0);
        assert_eq!(orientation_bin(-0.01), 35);
    }
}
