//! Mod-IIN's goal localisation, as the release does it, in plain functions over hand-makeable
//! data (features, matches, depth, a pose): the goal image's goal-object mask
//! ([`goal_mask_of`]), this frame's goal pixels ([`goal_pixels`]), their map cells
//! ([`project_goal_pixels`]), and the goal channel across steps with its DBSCAN filter
//! ([`GoalTracker`]).
//!
//! The release's lines each piece follows are quoted at the piece.

use ieve_sim::render::CameraSpec;

use super::dbscan::largest_cluster;
use crate::mapping::{Pose, SemanticMap};
use crate::matching::{Features, Matches};
use crate::perception::Segmentation;

/// A boolean mask over an image, row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct PixelMask {
    pub width: u32,
    pub height: u32,
    pub on: Vec<bool>,
}

impl PixelMask {
    /// All off.
    pub fn new(width: u32, height: u32) -> PixelMask {
        PixelMask {
            width,
            height,
            on: vec![false; (width * height) as usize],
        }
    }

    /// Whether pixel (col, row) is on; off outside the image.
    pub fn get(&self, col: i64, row: i64) -> bool {
        col >= 0
            && row >= 0
            && (col as u32) < self.width
            && (row as u32) < self.height
            && self.on[(row as u32 * self.width + col as u32) as usize]
    }

    fn set(&mut self, col: i64, row: i64) {
        if col >= 0 && row >= 0 && (col as u32) < self.width && (row as u32) < self.height {
            self.on[(row as u32 * self.width + col as u32) as usize] = true;
        }
    }

    /// Pixels on.
    pub fn count(&self) -> usize {
        self.on.iter().filter(|&&b| b).count()
    }
}

/// The pixel a keypoint falls on. Our extractors report sub-pixel positions with pixel centres
/// at integers (kornia's convention), so the nearest pixel is the rounded position; the release's
/// SuperPoint keypoints are integers, which its `.to(dtype=int)` keeps.
fn keypoint_pixel(p: [f32; 2]) -> (i64, i64) {
    (p[0].round() as i64, p[1].round() as i64)
}

/// How the goal image's goal mask was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GoalMaskOrigin {
    /// A segment whose box contains the image centre (the oracle: the goal's own segment).
    Segment { area_px: u32 },
    /// No such segment: Detic's `get_default_goal_mask`, a central crop.
    CentralCrop,
}

/// Detic's fallback, `get_default_goal_mask`: the image without its top third, its bottom
/// eighth and its left and right thirds (`m[: int(h / 3)] = False`, `m[int(h - h / 8) :] =
/// False`, `m[:, : int(w / 3)] = False`, `m[:, int(w - w / 3) :] = False`).
pub fn central_crop(width: u32, height: u32) -> PixelMask {
    let (w, h) = (width as f32, height as f32);
    let (r0, r1) = ((h / 3.0) as u32, (h - h / 8.0) as u32);
    let (c0, c1) = ((w / 3.0) as u32, (w - w / 3.0) as u32);
    let mut m = PixelMask::new(width, height);
    for row in r0..r1.min(height) {
        for col in c0..c1.min(width) {
            m.on[(row * width + col) as usize] = true;
        }
    }
    m
}

/// The goal object's mask in the goal image, by the release's rule (Detic's `get_goal_mask`):
/// "Take the highest confidence instance segmentation mask whose bounding box contains the image
/// center point. If no bounding box contains the center point, default to a central crop." —
/// `in_bbox = ch > y1 and ch < y2 and cw > x1 and cw < x2` with `ch, cw = int(h / 2), int(w /
/// 2)`, then `augment_mask_with_box: True` (`augment_mask`: "make bottom 1/4 of box True").
///
/// `seg` is the run's perception applied to the goal image. Its segments carry no confidence
/// (ground truth has none), so the largest segment containing the centre stands in for the most
/// confident. With `goal_only` (the oracle backend), only the segment marked as the goal counts.
pub fn goal_mask_of(seg: &Segmentation, goal_only: bool) -> (PixelMask, GoalMaskOrigin) {
    let (w, h) = (seg.width, seg.height);
    let (ch, cw) = (h / 2, w / 2);
    let best = seg
        .segments
        .iter()
        .enumerate()
        .filter(|(_, s)| !goal_only || s.is_goal)
        .filter(|(_, s)| {
            // Pixel boxes are inclusive; Detic's continuous box is [x0, x1 + 1).
            let [x0, y0, x1, y1] = s.bbox_px;
            ch > y0 && ch < y1 + 1 && cw > x0 && cw < x1 + 1
        })
        .max_by(|a, b| a.1.area_px.cmp(&b.1.area_px).then(b.0.cmp(&a.0)));
    let Some((i, s)) = best else {
        return (central_crop(w, h), GoalMaskOrigin::CentralCrop);
    };
    let label = (i + 1) as u16;
    let mut m = PixelMask {
        width: w,
        height: h,
        on: seg.labels.iter().map(|&l| l == label).collect(),
    };
    // augment_mask: y1 = y2 - ((y2 - y1) / 4); y2 = min(y2, h - 1);
    // best_mask[int(y1) : int(y2), int(x1) : int(x2)] = True
    let [x0, y0, x1, y1] = s.bbox_px.map(|v| v as f32);
    let (x1, y1) = (x1 + 1.0, y1 + 1.0);
    let top = y1 - (y1 - y0) / 4.0;
    let bottom = y1.min(h as f32 - 1.0);
    for row in top as u32..bottom as u32 {
        for col in x0 as u32..(x1 as u32).min(w) {
            m.on[(row * w + col) as usize] = true;
        }
    }
    (m, GoalMaskOrigin::Segment { area_px: s.area_px })
}

/// This frame's goal pixels, in the view features' image (the match frame): the view keypoints
/// of the matches whose goal-image keypoint lies in `goal_mask` (every match when `None`) and
/// whose confidence is at least `min_confidence`, each dilated by a disk of `dilation_px`.
///
/// The release (`obs_preprocessor.py`, `preprocess_keypoint_localization`):
/// `is_in_mask = self.goal_mask[goal_keypoints[:, 1], goal_keypoints[:, 0]]`,
/// `has_high_confidence = confidence >= self.match_projection_threshold`,
/// `valid = np.logical_and(is_in_mask, has_high_confidence, is_matching_kp)` (the third
/// argument is numpy's `out`, so unmatched keypoints pass only through their zero confidence;
/// our matches hold matched pairs only), `kp_loc[...] = 1`, then
/// `cv2.dilate(kp_loc, skimage.morphology.disk(self.preprojection_kp_dilation))`.
pub fn goal_pixels(
    goal: &Features,
    goal_mask: Option<&PixelMask>,
    view: &Features,
    matches: &Matches,
    min_confidence: f32,
    dilation_px: u32,
) -> PixelMask {
    let [w, h] = view.image_size;
    let mut out = PixelMask::new(w, h);
    let r = dilation_px as i64;
    let disk: Vec<(i64, i64)> = (-r..=r)
        .flat_map(|dy| (-r..=r).map(move |dx| (dx, dy)))
        .filter(|&(dx, dy)| dx * dx + dy * dy <= r * r)
        .collect();
    for (pair, &confidence) in matches.pairs.iter().zip(&matches.scores) {
        if confidence.is_nan() || confidence < min_confidence {
            continue;
        }
        let (Some(&g), Some(&v)) = (
            goal.keypoints_px.get(pair[0] as usize),
            view.keypoints_px.get(pair[1] as usize),
        ) else {
            continue;
        };
        if let Some(mask) = goal_mask {
            let (gc, gr) = keypoint_pixel(g);
            if !mask.get(gc, gr) {
                continue;
            }
        }
        let (vc, vr) = keypoint_pixel(v);
        for &(dx, dy) in &disk {
            out.set(vc + dx, vr + dy);
        }
    }
    out
}

/// The map cells of a frame's goal pixels: the depth samples of the map's own grid
/// ([`crate::mapping::MapSpec::frame_stride_px`] and offset, in the full-resolution frame)
/// whose match-frame pixel (`col / downscale`, `row / downscale`) is a goal pixel, projected
/// through their depth as the map projects points, within the vision range; sorted, unique.
///
/// The release stacks `kp_loc` as one more semantic channel of the frame and lets the map
/// module project it with the rest (`du_scale: 4` point sampling, any positive value counts
/// once `np.ceil` binarises the goal map); this is that projection on our map's sampling.
pub fn project_goal_pixels(
    pixels: &PixelMask,
    downscale: u32,
    map: &SemanticMap,
    camera: &CameraSpec,
    pitch_rad: f32,
    pose: Pose,
    depth_m: &[f32],
) -> Vec<usize> {
    let (w, h) = (camera.width_px, camera.height_px);
    let k = downscale.max(1) as i64;
    let (stride, offset) = (map.spec.frame_stride_px, map.spec.frame_offset_px);
    let mut cells = Vec::new();
    if pixels.count() == 0 || depth_m.len() != (w * h) as usize {
        return cells;
    }
    let mut row = offset;
    while row < h {
        let mut col = offset;
        while col < w {
            if pixels.get(col as i64 / k, row as i64 / k)
                && let Some(c) = project_px(map, camera, pitch_rad, pose, depth_m, col, row)
            {
                cells.push(c);
            }
            col += stride;
        }
        row += stride;
    }
    cells.sort_unstable();
    cells.dedup();
    cells
}

/// The map cell pixel (`col`, `row`) of a `camera` frame projects to through its depth, as
/// [`SemanticMap::update`] projects points; `None` without valid depth, beyond the vision
/// range or off the map.
pub fn project_px(
    map: &SemanticMap,
    camera: &CameraSpec,
    pitch_rad: f32,
    pose: Pose,
    depth_m: &[f32],
    col: u32,
    row: u32,
) -> Option<usize> {
    let w = camera.width_px;
    if col >= w || row >= camera.height_px {
        return None;
    }
    let d = *depth_m.get((row * w + col) as usize)?;
    let eps = 1e-3;
    if !(d > camera.depth_min_m + eps && d < camera.depth_max_m - eps) {
        return None;
    }
    let f = camera.focal_px();
    let (cx, cy) = camera.principal_point_px();
    let (sp, cp) = pitch_rad.sin_cos();
    let (sy, cyaw) = pose.yaw_rad.sin_cos();
    let xc = (col as f32 - cx) / f * d;
    let yc = (cy - row as f32) / f * d;
    let forward = d * cp - yc * sp;
    let left = -xc;
    let range_m = map.spec.vision_range_cells as f32 * map.spec.cell_m;
    if forward * forward + left * left > range_m * range_m {
        return None;
    }
    let px = pose.x_m + forward * cyaw - left * sy;
    let py = pose.y_m + forward * sy + left * cyaw;
    map.cell_of(px, py).map(|(x, y)| map.index(x, y))
}

/// What [`GoalTracker::update`] decided this step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GoalUpdate {
    /// Not found (yet).
    Searching,
    /// Found this step.
    Found,
    /// Found earlier; the goal map took this step's channel (the score passed again).
    Refined,
    /// Found earlier; the goal map kept its last value (the score did not pass).
    Kept,
}

/// The goal channel and the goal map across steps: the release's last semantic-map channel and
/// its `goal_map`.
///
/// - Until the goal is found the channel holds this frame's goal cells only: "Reset the last
///   channel of the local map each step when found_goal=False"
///   (`init_local_map[:, -1][seq_found_goal[:, 0] == 0] *= 0.0`). Once found it accumulates
///   every frame's cells (the map module max-merges it like any channel), whatever their score.
/// - A step detects the goal when its summed confidence reaches the threshold and the channel
///   is not empty (`if not local_map[e, -1].any(): continue`, `if score < score_thresh:
///   continue`); it then sets `found_goal` (for good) and `goal_map = local_map[e, -1]`. A later
///   step whose score passes again refreshes the goal map from the grown channel; one whose
///   score does not keeps the goal map as it was.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct GoalTracker {
    channel: Vec<usize>,
    goal_map: Vec<usize>,
    found_at_step: Option<u32>,
}

impl GoalTracker {
    /// One step: `frame_cells` (this frame's goal cells; empty when nothing was matched),
    /// `score_sum` (Σ confidences, `None` when the matcher did not run), the threshold, and the
    /// fewest channel cells a detection needs (the release: 1, `.any()`).
    pub fn update(
        &mut self,
        frame_cells: &[usize],
        score_sum: Option<f32>,
        threshold: f32,
        min_cells: usize,
        step: u32,
    ) -> GoalUpdate {
        let found = self.found_at_step.is_some();
        if found {
            self.channel.extend_from_slice(frame_cells);
            self.channel.sort_unstable();
            self.channel.dedup();
        } else {
            self.channel = frame_cells.to_vec();
            self.channel.sort_unstable();
            self.channel.dedup();
        }
        let detected =
            self.channel.len() >= min_cells.max(1) && score_sum.is_some_and(|s| s >= threshold);
        match (found, detected) {
            (false, false) => GoalUpdate::Searching,
            (false, true) => {
                self.found_at_step = Some(step);
                self.goal_map = self.channel.clone();
                GoalUpdate::Found
            }
            (true, true) => {
                self.goal_map = self.channel.clone();
                GoalUpdate::Refined
            }
            (true, false) => GoalUpdate::Kept,
        }
    }

    /// The step the goal was found at.
    pub fn found_at_step(&self) -> Option<u32> {
        self.found_at_step
    }

    /// The goal map (unfiltered cells), empty until found.
    pub fn goal_map(&self) -> &[usize] {
        &self.goal_map
    }

    /// The channel as it stands (this frame's cells before the goal is found).
    pub fn channel(&self) -> &[usize] {
        &self.channel
    }

    /// The goal the planner heads for: the goal map, with `filter_eps_cells` its largest DBSCAN
    /// cluster (`goal_filtering: True`, "filter out outlier points in the goal map w/ DBSCAN";
    /// `DBSCAN(eps=4, min_samples=1)`, "mask all points not in the largest cluster"). Empty
    /// until found.
    pub fn planner_goal(&self, map_size: usize, filter_eps_cells: Option<f32>) -> Vec<usize> {
        match filter_eps_cells {
            Some(eps) => largest_cluster(&self.goal_map, map_size, eps),
            None => self.goal_map.clone(),
        }
    }
}

/// An RGB8 image shrunk by an integer `factor` with box averaging (what `cv2.resize(...,
/// interpolation=cv2.INTER_AREA)` does for an integer factor): `(width / factor, height /
/// factor)` pixels, a remainder of columns or rows dropped. `factor` 1 returns the image.
pub fn downscale_rgb(
    rgb: &[u8],
    width: u32,
    height: u32,
    factor: u32,
) -> Result<(Vec<u8>, u32, u32), String> {
    if rgb.len() != (width * height * 3) as usize {
        return Err(format!(
            "RGB buffer of {} bytes for a {width}×{height} image (expected {})",
            rgb.len(),
            width * height * 3
        ));
    }
    let k = factor.max(1);
    if k == 1 {
        return Ok((rgb.to_vec(), width, height));
    }
    let (ow, oh) = (width / k, height / k);
    if ow == 0 || oh == 0 {
        return Err(format!(
            "a {width}×{height} image cannot be shrunk by {k} (view_downscale)"
        ));
    }
    let n = k * k;
    let mut out = vec![0u8; (ow * oh * 3) as usize];
    for y in 0..oh {
        for x in 0..ow {
            for c in 0..3usize {
                let mut sum = 0u32;
                for dy in 0..k {
                    let row = ((y * k + dy) * width + x * k) as usize * 3;
                    for dx in 0..k as usize {
                        sum += rgb[row + dx * 3 + c] as u32;
                    }
                }
                out[(y * ow + x) as usize * 3 + c] = ((sum + n / 2) / n) as u8;
            }
        }
    }
    Ok((out, ow, oh))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::Segment;
    use ieve_scenes::Category;

    fn segment(bbox_px: [u32; 4], area_px: u32, is_goal: bool) -> Segment {
        Segment {
            category: Category::Chair,
            area_px,
            bbox_px,
            mean_depth_m: 1.0,
            is_goal,
            truth_id: None,
        }
    }

    /// 20×20: segment 1 a 4×4 block off-centre; segment 2 a "U" round the centre pixel, open
    /// at the bottom (box [6, 13]², hole rows 8–13, columns 8–11).
    fn goal_image() -> Segmentation {
        let mut labels = vec![0u16; 400];
        for r in 0..4 {
            for c in 0..4 {
                labels[r * 20 + c] = 1;
            }
        }
        for r in 6..14 {
            for c in 6..14 {
                if !(8..14).contains(&r) || !(8..12).contains(&c) {
                    labels[r * 20 + c] = 2;
                }
            }
        }
        Segmentation {
            width: 20,
            height: 20,
            labels,
            segments: vec![
                segment([0, 0, 3, 3], 16, true),
                segment([6, 6, 13, 13], 40, false),
            ],
        }
    }

    #[test]
    fn the_goal_mask_is_the_segment_boxing_the_centre_with_its_box_bottom() {
        let (m, origin) = goal_mask_of(&goal_image(), false);
        assert_eq!(origin, GoalMaskOrigin::Segment { area_px: 40 });
        // The U itself, not its hole above the box's bottom quarter...
        assert!(m.get(6, 6) && !m.get(9, 9) && !m.get(9, 11) && !m.get(0, 0));
        // ... and the bottom quarter of the box [6, 14): rows 12 and 13 (y2 = min(14, 19)).
        assert!(m.get(9, 12) && m.get(9, 13) && !m.get(9, 14));
        // The oracle keeps only the goal's segment: it does not box the centre, so the crop.
        let (c, origin) = goal_mask_of(&goal_image(), true);
        assert_eq!(origin, GoalMaskOrigin::CentralCrop);
        assert_eq!(c, central_crop(20, 20));
        // The crop: rows [6, 17), columns [6, 13).
        assert!(c.get(6, 6) && c.get(12, 16) && !c.get(13, 10) && !c.get(10, 17));
        assert!(!c.get(5, 10) && !c.get(10, 5));
    }

    #[test]
    fn a_channel_before_detection_is_this_frames_only() {
        let mut t = GoalTracker::default();
        // Cells seen at a sub-threshold step are gone once the goal is found later.
        assert_eq!(
            t.update(&[5, 6], Some(3.0), 10.0, 1, 0),
            GoalUpdate::Searching
        );
        assert_eq!(t.update(&[50], Some(12.0), 10.0, 1, 1), GoalUpdate::Found);
        assert_eq!(t.goal_map(), &[50]);
        // A passing score with an empty channel is no detection (`.any()`).
        let mut u = GoalTracker::default();
        assert_eq!(u.update(&[], Some(99.0), 10.0, 1, 0), GoalUpdate::Searching);
        assert_eq!(
            u.update(&[1, 2], Some(99.0), 10.0, 3, 1),
            GoalUpdate::Searching
        );
        assert_eq!(u.found_at_step(), None);
    }

    #[test]
    fn downscaling_averages_blocks_and_checks_the_buffer() {
        // 4×2: left block 0 / 100 / 200 / 100 → 100; right block all 30.
        let mut rgb = vec![30u8; 4 * 2 * 3];
        for (i, v) in [(0usize, 0u8), (1, 100), (4, 200), (5, 100)] {
            rgb[i * 3..i * 3 + 3].fill(v);
        }
        let (out, w, h) = downscale_rgb(&rgb, 4, 2, 2).unwrap();
        assert_eq!((w, h), (2, 1));
        assert_eq!(out, vec![100, 100, 100, 30, 30, 30]);
        assert_eq!(downscale_rgb(&rgb, 4, 2, 1).unwrap().0, rgb);
        assert!(
            downscale_rgb(&rgb[1..], 4, 2, 2)
                .unwrap_err()
                .contains("4×2")
        );
        assert!(downscale_rgb(&rgb, 4, 2, 3).is_err());
    }
}
