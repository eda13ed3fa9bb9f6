//! The online semantic map (paper eq. 1–2, SemExp style).
//!
//! Each frame's depth is sampled on a strided grid (the release uses every 4th pixel, offset 2),
//! lifted to a point cloud with the pinhole intrinsics (f = (W/2)/tan(hfov/2), principal point
//! ((W−1)/2, (H−1)/2)), the camera pitch and height, and binned into 5 cm cells. Per cell and
//! frame: obstacle = points in the height band, explored = points at any height, one channel per
//! category = points of that category's segments above the floor; each count is divided by its
//! threshold and clamped to [0, 1] and merged into the global map by element-wise max (eq. 2).
//! The release's egocentric voxel patch + rotation is replaced by transforming each point
//! straight into the global frame, which is the same map without the resampling.
//!
//! Frame: the episode's start pose (GPS + compass): X forward, Y left, yaw positive to the left;
//! the start is the map's centre cell. Cell (x, y) has index `y * size + x`.
//!
//! Scaling to our embodiment: the release's camera was 0.88 m high with an obstacle band
//! [0.35 m, camera + 1 cm); for the Stretch (camera 1.31 m, body 1.41 m) we use Mod-IIN's Stretch
//! band [0.25 m, camera + 1 cm). The vision range is the release's 100 cells = 5 m, the depth
//! sensor's range. The release's hole and cliff detectors are not built (our scenes are one flat
//! floor). Cells within `explored_radius_m` of the agent are marked explored: the body stands on
//! them, and with the camera 1.31 m high the floor nearer than ~1.2 m is never in view.

use ieve_scenes::Category;
use ieve_sim::render::CameraSpec;
use serde::{Deserialize, Serialize};

use crate::perception::Segmentation;

/// How far a segment's cells reach in [`SemanticMap::update`]; the map's own layers always
/// stop at the vision range.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SegmentReach {
    /// Points within the vision range only (what the map holds).
    VisionRange,
    /// Every point with depth inside the camera's range: the release projects a detection's
    /// pixels by their depth with no range cut (`compute_ins_goal_map`).
    DepthRange,
}

/// Map settings (plain data).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MapSpec {
    pub cell_m: f32,
    /// Side of the global map, cells (720 × 5 cm = 36 m, the release's).
    pub size_cells: usize,
    pub vision_range_cells: usize,
    /// Pixels between depth samples (4 in the release) and the first sample's offset (2).
    pub frame_stride_px: u32,
    pub frame_offset_px: u32,
    /// Obstacle band above the floor: [min, camera height + above_camera), metres.
    pub obstacle_min_height_m: f32,
    pub obstacle_above_camera_m: f32,
    /// Category points must lie at least this high (the floor is never part of an object).
    pub category_min_height_m: f32,
    /// Points per cell for a full obstacle / explored / category value.
    pub obstacle_threshold_points: f32,
    pub explored_threshold_points: f32,
    pub category_threshold_points: f32,
    pub explored_radius_m: f32,
}

impl Default for MapSpec {
    fn default() -> Self {
        MapSpec {
            cell_m: 0.05,
            size_cells: 720,
            vision_range_cells: 100,
            frame_stride_px: 4,
            frame_offset_px: 2,
            obstacle_min_height_m: 0.25,
            obstacle_above_camera_m: 0.01,
            category_min_height_m: 0.05,
            obstacle_threshold_points: 1.0,
            explored_threshold_points: 1.0,
            category_threshold_points: 5.0,
            explored_radius_m: 1.2,
        }
    }
}

impl MapSpec {
    pub fn validate(&self) -> Result<(), String> {
        if !(self.cell_m > 0.0 && self.cell_m <= 1.0) {
            return Err(format!("cell_m = {} must lie in (0, 1] m", self.cell_m));
        }
        if !(16..=4096).contains(&self.size_cells) {
            return Err(format!(
                "size_cells = {} must lie in [16, 4096]",
                self.size_cells
            ));
        }
        if !(1..=self.size_cells).contains(&self.vision_range_cells) {
            return Err(format!(
                "vision_range_cells = {} must lie in [1, size_cells = {}]",
                self.vision_range_cells, self.size_cells
            ));
        }
        if self.frame_stride_px == 0 || self.frame_offset_px >= self.frame_stride_px {
            return Err(format!(
                "frame_stride_px = {} must be ≥ 1 and frame_offset_px = {} below it",
                self.frame_stride_px, self.frame_offset_px
            ));
        }
        for (name, v) in [
            ("obstacle_threshold_points", self.obstacle_threshold_points),
            ("explored_threshold_points", self.explored_threshold_points),
            ("category_threshold_points", self.category_threshold_points),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!("{name} = {v} must be positive"));
            }
        }
        Ok(())
    }
}

/// The agent's pose in the start frame: metres, radians.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub x_m: f32,
    pub y_m: f32,
    pub yaw_rad: f32,
}

impl Pose {
    /// From Habitat's GPS `[forward, right]` and compass (positive = turned left).
    pub fn from_gps(gps_m: [f32; 2], compass_rad: f32) -> Pose {
        Pose {
            x_m: gps_m[0],
            y_m: -gps_m[1],
            yaw_rad: compass_rad,
        }
    }
}

/// Cells one frame put each segment on (index = segment index), for candidate projection.
pub type SegmentCells = Vec<Vec<u32>>;

/// The global map: obstacle, explored, visited, one channel per category (the current location
/// is the pose itself), plus the planner's collision cells.
#[derive(Clone, Debug)]
pub struct SemanticMap {
    pub spec: MapSpec,
    pub size: usize,
    pub obstacle: Vec<f32>,
    pub explored: Vec<f32>,
    pub visited: Vec<bool>,
    pub collision: Vec<bool>,
    /// `Category::ALL` order.
    pub category: Vec<Vec<f32>>,
    /// Box `[x0, y0, x1, y1]` (inclusive) of every cell the map has touched.
    pub touched_box: [usize; 4],
    scratch_obstacle: Vec<u16>,
    scratch_explored: Vec<u16>,
    scratch_category: Vec<u16>,
    scratch_touched: Vec<u32>,
}

pub fn category_index(c: Category) -> usize {
    Category::ALL.iter().position(|&k| k == c).unwrap_or(0)
}

impl SemanticMap {
    pub fn new(spec: &MapSpec) -> SemanticMap {
        let n = spec.size_cells * spec.size_cells;
        let c = spec.size_cells / 2;
        SemanticMap {
            spec: spec.clone(),
            size: spec.size_cells,
            obstacle: vec![0.0; n],
            explored: vec![0.0; n],
            visited: vec![false; n],
            collision: vec![false; n],
            category: vec![vec![0.0; n]; Category::ALL.len()],
            touched_box: [c, c, c, c],
            scratch_obstacle: vec![0; n],
            scratch_explored: vec![0; n],
            scratch_category: vec![0; n * Category::ALL.len()],
            scratch_touched: Vec::new(),
        }
    }

    /// The cell holding start-frame point (x, y) metres, `None` off the map.
    pub fn cell_of(&self, x_m: f32, y_m: f32) -> Option<(usize, usize)> {
        let h = (self.size / 2) as f32;
        let cx = (x_m / self.spec.cell_m + h).floor();
        let cy = (y_m / self.spec.cell_m + h).floor();
        (cx >= 0.0 && cy >= 0.0 && (cx as usize) < self.size && (cy as usize) < self.size)
            .then_some((cx as usize, cy as usize))
    }

    /// Mean of the centres of `cells` (flat indices) in the start frame, metres; `None` when
    /// empty.
    pub fn centroid_m(&self, cells: impl IntoIterator<Item = usize>) -> Option<[f32; 2]> {
        let (mut sx, mut sy, mut n) = (0.0f64, 0.0f64, 0usize);
        for k in cells {
            let (x, y) = self.cell_centre_m(k % self.size, k / self.size);
            sx += x as f64;
            sy += y as f64;
            n += 1;
        }
        (n > 0).then(|| [(sx / n as f64) as f32, (sy / n as f64) as f32])
    }

    /// Centre of cell (x, y) in the start frame, metres.
    pub fn cell_centre_m(&self, x: usize, y: usize) -> (f32, f32) {
        let h = (self.size / 2) as f32;
        (
            (x as f32 + 0.5 - h) * self.spec.cell_m,
            (y as f32 + 0.5 - h) * self.spec.cell_m,
        )
    }

    pub fn index(&self, x: usize, y: usize) -> usize {
        y * self.size + x
    }

    pub(crate) fn touch(&mut self, x: usize, y: usize) {
        let b = &mut self.touched_box;
        b[0] = b[0].min(x);
        b[1] = b[1].min(y);
        b[2] = b[2].max(x);
        b[3] = b[3].max(y);
    }

    /// Marks the agent's cell and the line from its previous cell as visited, and the disk
    /// under and around the body as explored.
    pub fn mark_agent(&mut self, prev: Option<Pose>, pose: Pose) {
        let Some((x1, y1)) = self.cell_of(pose.x_m, pose.y_m) else {
            return;
        };
        let (x0, y0) = prev
            .and_then(|p| self.cell_of(p.x_m, p.y_m))
            .unwrap_or((x1, y1));
        let steps = (x1 as i64 - x0 as i64)
            .abs()
            .max((y1 as i64 - y0 as i64).abs())
            .max(1);
        for s in 0..=steps {
            let t = s as f32 / steps as f32;
            let x = (x0 as f32 + t * (x1 as f32 - x0 as f32)).round() as usize;
            let y = (y0 as f32 + t * (y1 as f32 - y0 as f32)).round() as usize;
            let k = self.index(x, y);
            self.visited[k] = true;
        }
        let r = (self.spec.explored_radius_m / self.spec.cell_m).round() as i64;
        for dy in -r..=r {
            for dx in -r..=r {
                if dx * dx + dy * dy > r * r {
                    continue;
                }
                let (x, y) = (x1 as i64 + dx, y1 as i64 + dy);
                if x < 0 || y < 0 || x as usize >= self.size || y as usize >= self.size {
                    continue;
                }
                let k = self.index(x as usize, y as usize);
                self.explored[k] = 1.0;
                self.touch(x as usize, y as usize);
            }
        }
    }

    /// The release's cells for a detection none of whose pixels landed (`if not
    /// np.any(goal_map>0):` in `instance_discriminator`): a disk of `radius_cells` (the
    /// release's `skimage.draw.ellipse(goal[0], goal[1], 10, 10, ...)`) at the peak of the
    /// box's depth histogram (`compute_ins_dis_v1`: 10 cm bins up to 20 m, the top three bins,
    /// the one whose count with its two neighbours is largest, its lower edge), along the box
    /// centre's bearing. Empty when no pixel of the box has depth in the camera's range (the
    /// release's histogram is then empty too and places the disk at 19.7 m, at its window's
    /// edge, where its planner finds it unreachable).
    pub fn fallback_cells(
        &self,
        camera: &CameraSpec,
        pose: Pose,
        depth_m: &[f32],
        bbox_px: [u32; 4],
        radius_cells: usize,
    ) -> Vec<u32> {
        const BIN_M: f32 = 0.1;
        const BINS: usize = 200;
        let (w, h) = (camera.width_px, camera.height_px);
        if depth_m.len() != (w * h) as usize {
            return Vec::new();
        }
        let eps = 1e-3;
        let mut hist = [0u32; BINS];
        for row in bbox_px[1]..=bbox_px[3].min(h - 1) {
            for col in bbox_px[0]..=bbox_px[2].min(w - 1) {
                let d = depth_m[(row * w + col) as usize];
                if d > camera.depth_min_m + eps && d < camera.depth_max_m - eps {
                    let b = (d / BIN_M) as usize;
                    if b < BINS {
                        hist[b] += 1;
                    }
                }
            }
        }
        if hist.iter().all(|&c| c == 0) {
            return Vec::new();
        }
        let mut order: Vec<usize> = (0..BINS).collect();
        order.sort_by_key(|&b| (hist[b], b));
        let area = |b: usize| hist[b] + hist[b.saturating_sub(1)] + hist[(b + 1).min(BINS - 1)];
        let top = &order[BINS - 3..];
        let peak = top
            .iter()
            .copied()
            .rev()
            .max_by_key(|&b| area(b))
            .unwrap_or(0);
        let dist_m = peak as f32 * BIN_M;
        let f = camera.focal_px();
        let (cx, _) = camera.principal_point_px();
        let centre_col = (bbox_px[0] + bbox_px[2]) as f32 * 0.5;
        let bearing = pose.yaw_rad + ((cx - centre_col) / f).atan();
        let (px, py) = (
            pose.x_m + dist_m * bearing.cos(),
            pose.y_m + dist_m * bearing.sin(),
        );
        let Some((gx, gy)) = self.cell_of(px, py) else {
            return Vec::new();
        };
        let r = radius_cells as i64;
        let mut cells = Vec::new();
        for dy in -r..=r {
            for dx in -r..=r {
                let (x, y) = (gx as i64 + dx, gy as i64 + dy);
                if dx * dx + dy * dy <= r * r
                    && x >= 0
                    && y >= 0
                    && (x as usize) < self.size
                    && (y as usize) < self.size
                {
                    cells.push(self.index(x as usize, y as usize) as u32);
                }
            }
        }
        cells.sort_unstable();
        cells
    }

    /// Projects one frame (eq. 1) and merges it (eq. 2). `depth_m` is the z-depth image of
    /// `camera`; `seg` its segmentation (same size), if any. Returns, per segment, the cells its
    /// sampled points fell on, as far as `reach` says (the map's layers stop at the vision
    /// range either way).
    #[expect(
        clippy::too_many_arguments,
        reason = "the camera, its pose and the frame's depth and segmentation, each its own argument (eq. 1)"
    )]
    pub fn update(
        &mut self,
        camera: &CameraSpec,
        camera_height_m: f32,
        pitch_rad: f32,
        pose: Pose,
        depth_m: &[f32],
        seg: Option<&Segmentation>,
        reach: SegmentReach,
    ) -> SegmentCells {
        let spec = self.spec.clone();
        let (w, h) = (camera.width_px, camera.height_px);
        let mut cells: SegmentCells = vec![Vec::new(); seg.map_or(0, |s| s.segments.len())];
        if depth_m.len() != (w * h) as usize {
            return cells;
        }
        let f = camera.focal_px();
        let (cx, cy) = camera.principal_point_px();
        let (sp, cp) = pitch_rad.sin_cos();
        let (sy, cyaw) = pose.yaw_rad.sin_cos();
        let range_m = spec.vision_range_cells as f32 * spec.cell_m;
        let band = (
            spec.obstacle_min_height_m,
            camera_height_m + spec.obstacle_above_camera_m,
        );
        let n = self.size * self.size;
        let eps = 1e-3;
        let mut row = spec.frame_offset_px;
        while row < h {
            let mut col = spec.frame_offset_px;
            while col < w {
                let k = (row * w + col) as usize;
                let d = depth_m[k];
                col += spec.frame_stride_px;
                if !(d > camera.depth_min_m + eps && d < camera.depth_max_m - eps) {
                    continue;
                }
                let xc = (col - spec.frame_stride_px) as f32 - cx;
                let xc = xc / f * d;
                let yc = (cy - row as f32) / f * d;
                let forward = d * cp - yc * sp;
                let up = yc * cp + d * sp;
                let left = -xc;
                let in_range = forward * forward + left * left <= range_m * range_m;
                if !in_range && (reach == SegmentReach::VisionRange || seg.is_none()) {
                    continue;
                }
                let height = camera_height_m + up;
                let px = pose.x_m + forward * cyaw - left * sy;
                let py = pose.y_m + forward * sy + left * cyaw;
                let Some((gx, gy)) = self.cell_of(px, py) else {
                    continue;
                };
                let c = self.index(gx, gy);
                if in_range {
                    if self.scratch_explored[c] == 0 {
                        self.scratch_touched.push(c as u32);
                    }
                    self.scratch_explored[c] = self.scratch_explored[c].saturating_add(1);
                    if height >= band.0 && height < band.1 {
                        self.scratch_obstacle[c] = self.scratch_obstacle[c].saturating_add(1);
                    }
                }
                if height >= spec.category_min_height_m
                    && let Some(s) = seg
                    && let Some((i, segment)) = s.segment_at(col - spec.frame_stride_px, row)
                {
                    if in_range {
                        let ci = category_index(segment.category);
                        let sc = &mut self.scratch_category[ci * n + c];
                        *sc = sc.saturating_add(1);
                    }
                    let list = &mut cells[i];
                    if list.last() != Some(&(c as u32)) {
                        list.push(c as u32);
                    }
                }
            }
            row += spec.frame_stride_px;
        }
        let touched = std::mem::take(&mut self.scratch_touched);
        for &c in &touched {
            let c = c as usize;
            let v = |count: u16, thr: f32| (count as f32 / thr).min(1.0);
            let e = v(self.scratch_explored[c], spec.explored_threshold_points);
            self.explored[c] = self.explored[c].max(e);
            let o = v(self.scratch_obstacle[c], spec.obstacle_threshold_points);
            self.obstacle[c] = self.obstacle[c].max(o);
            for ci in 0..Category::ALL.len() {
                let sc = &mut self.scratch_category[ci * n + c];
                if *sc > 0 {
                    let val = v(*sc, spec.category_threshold_points);
                    self.category[ci][c] = self.category[ci][c].max(val);
                    *sc = 0;
                }
            }
            self.scratch_explored[c] = 0;
            self.scratch_obstacle[c] = 0;
            self.touch(c % self.size, c / self.size);
        }
        self.scratch_touched = touched;
        self.scratch_touched.clear();
        for list in &mut cells {
            list.sort_unstable();
            list.dedup();
        }
        cells
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_wall_ahead_lands_at_its_distance() {
        // A synthetic depth image of a fronto-parallel wall 3 m ahead (z-depth 3 everywhere).
        let cam = CameraSpec::agent();
        let depth = vec![3.0f32; (cam.width_px * cam.height_px) as usize];
        let mut map = SemanticMap::new(&MapSpec::default());
        let pose = Pose {
            x_m: 1.0,
            y_m: 0.5,
            yaw_rad: std::f32::consts::FRAC_PI_2,
        };
        map.update(
            &cam,
            1.31,
            0.0,
            pose,
            &depth,
            None,
            SegmentReach::VisionRange,
        );
        // Facing +Y: the wall is the row y = 0.5 + 3 m.
        let (_, wy) = map.cell_of(1.0, 3.5).unwrap();
        let obst: Vec<(usize, usize)> = (0..map.size * map.size)
            .filter(|&k| map.obstacle[k] > 0.0)
            .map(|k| (k % map.size, k / map.size))
            .collect();
        assert!(!obst.is_empty());
        assert!(
            obst.iter().all(|&(_, y)| y.abs_diff(wy) <= 1),
            "{:?}",
            &obst[..3]
        );
        let (x0, _) = map.cell_of(1.0, 0.0).unwrap();
        assert!(obst.iter().any(|&(x, _)| x.abs_diff(x0) <= 1));
    }
}
