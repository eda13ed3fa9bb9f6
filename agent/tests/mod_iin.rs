//! Mod-IIN's goal localisation on hand-made frames (issue 35): features, matches and depth made
//! by hand, run through the agent's own functions (`ieve_agent::mod_iin`), no rendering and no
//! models. The camera is the challenge's 480 × 640 head camera, matched at the release's half
//! size (240 × 320), looking at a fronto-parallel wall.

use ieve_agent::mapping::{MapSpec, Pose, SemanticMap};
use ieve_agent::matching::{Features, Matches};
use ieve_agent::mod_iin::{
    GoalTracker, GoalUpdate, PixelMask, goal_pixels, project_goal_pixels, project_px,
};
use ieve_sim::render::CameraSpec;

/// The release's view downscale (240 of 480 pixels) and keypoint dilation, disk(4).
const DOWNSCALE: u32 = 2;
const DILATION_PX: u32 = 4;
const MIN_CONFIDENCE: f32 = 0.2;
const THRESHOLD: f32 = 10.0;

fn features(image_size: [u32; 2], points: &[[f32; 2]]) -> Features {
    Features {
        image_size,
        keypoints_px: points.to_vec(),
        scores: vec![1.0; points.len()],
        descriptors: Vec::new(),
        dim: 0,
    }
}

/// A 64 × 64 goal image whose goal object covers its left half.
fn goal_mask() -> PixelMask {
    let mut m = PixelMask::new(64, 64);
    for row in 0..64 {
        for col in 0..32 {
            m.on[row * 64 + col] = true;
        }
    }
    m
}

/// Matches `[i, i]` with the given confidences.
fn matches(confidences: &[f32]) -> Matches {
    Matches {
        pairs: (0..confidences.len() as u32).map(|i| [i, i]).collect(),
        scores: confidences.to_vec(),
        points_per_layer: vec![[confidences.len() as u32; 2]],
    }
}

struct Scene {
    map: SemanticMap,
    camera: CameraSpec,
}

impl Scene {
    fn new() -> Scene {
        Scene {
            map: SemanticMap::new(&MapSpec::default()),
            camera: CameraSpec::agent(),
        }
    }

    /// A wall at x = 3 m seen from `pose` (facing +x): z-depth 3 − x everywhere.
    fn depth(&self, pose: Pose) -> Vec<f32> {
        vec![3.0 - pose.x_m; (self.camera.width_px * self.camera.height_px) as usize]
    }

    /// This frame's goal cells for view keypoints `view_px` (match frame) matched to goal
    /// keypoints `goal_px` with `confidences`.
    fn frame_cells(
        &self,
        pose: Pose,
        goal_px: &[[f32; 2]],
        view_px: &[[f32; 2]],
        confidences: &[f32],
        mask: Option<&PixelMask>,
    ) -> Vec<usize> {
        let goal = features([64, 64], goal_px);
        let view = features([240, 320], view_px);
        let pixels = goal_pixels(
            &goal,
            mask,
            &view,
            &matches(confidences),
            MIN_CONFIDENCE,
            DILATION_PX,
        );
        project_goal_pixels(
            &pixels,
            DOWNSCALE,
            &self.map,
            &self.camera,
            0.0,
            pose,
            &self.depth(pose),
        )
    }

    /// Where a match-frame pixel's centre lands on the map from `pose`.
    fn cell_of_view_px(&self, pose: Pose, p: [f32; 2]) -> usize {
        let (col, row) = (p[0] as u32 * DOWNSCALE, p[1] as u32 * DOWNSCALE);
        project_px(
            &self.map,
            &self.camera,
            0.0,
            pose,
            &self.depth(pose),
            col,
            row,
        )
        .expect("the wall is within the vision range")
    }

    /// Chebyshev distance between two cells, cells.
    fn cells_apart(&self, a: usize, b: usize) -> usize {
        let s = self.map.size;
        (a % s).abs_diff(b % s).max((a / s).abs_diff(b / s))
    }

    fn near(&self, cells: &[usize], centre: usize, within: usize) -> usize {
        cells
            .iter()
            .filter(|&&c| self.cells_apart(c, centre) <= within)
            .count()
    }
}

const ORIGIN: Pose = Pose {
    x_m: 0.0,
    y_m: 0.0,
    yaw_rad: 0.0,
};

#[test]
fn a_match_outside_the_goal_mask_never_becomes_a_goal_cell() {
    let s = Scene::new();
    // Goal keypoints: inside the mask, outside it, inside but below 0.2 confidence.
    let goal_px = [[10.0, 20.0], [50.0, 20.0], [12.0, 30.0]];
    let view_px = [[40.0, 160.0], [200.0, 160.0], [120.0, 60.0]];
    let conf = [0.9, 0.95, 0.15];
    let mask = goal_mask();

    let goal = features([64, 64], &goal_px);
    let view = features([240, 320], &view_px);
    let pixels = goal_pixels(&goal, Some(&mask), &view, &matches(&conf), 0.2, DILATION_PX);
    // Only the first match, dilated by disk(4): 49 pixels of the match frame.
    assert_eq!(pixels.count(), 49);
    assert!(pixels.get(40, 160) && pixels.get(44, 160) && !pixels.get(45, 160));
    assert!(!pixels.get(200, 160) && !pixels.get(120, 60));

    let cells = s.frame_cells(ORIGIN, &goal_px, &view_px, &conf, Some(&mask));
    let inside = s.cell_of_view_px(ORIGIN, view_px[0]);
    let outside = s.cell_of_view_px(ORIGIN, view_px[1]);
    let weak = s.cell_of_view_px(ORIGIN, view_px[2]);
    assert!(
        s.cells_apart(inside, outside) >= 20,
        "the two keypoints land apart"
    );
    assert!(!cells.is_empty());
    assert_eq!(
        s.near(&cells, inside, 2),
        cells.len(),
        "every goal cell is the match's"
    );
    assert_eq!(s.near(&cells, outside, 10), 0);
    assert_eq!(s.near(&cells, weak, 2), 0);
    // Without the mask (the behaviour before issue 35) the outside match does project.
    let unmasked = s.frame_cells(ORIGIN, &goal_px, &view_px, &conf, None);
    assert!(s.near(&unmasked, outside, 2) > 0);
    assert_eq!(
        s.near(&unmasked, weak, 2),
        0,
        "the confidence floor holds unmasked too"
    );
}

#[test]
fn a_stray_cell_far_from_the_cluster_is_dropped() {
    let s = Scene::new();
    // Four matches on the goal, a hand-width apart, and one wrong match across the room;
    // every goal keypoint inside the mask.
    let goal_px = [
        [5.0, 10.0],
        [10.0, 10.0],
        [15.0, 10.0],
        [20.0, 10.0],
        [25.0, 10.0],
    ];
    let view_px = [
        [30.0, 160.0],
        [40.0, 160.0],
        [50.0, 160.0],
        [60.0, 160.0],
        [210.0, 160.0],
    ];
    let conf = [0.9; 5];
    let cells = s.frame_cells(ORIGIN, &goal_px, &view_px, &conf, Some(&goal_mask()));
    let stray = s.cell_of_view_px(ORIGIN, view_px[4]);
    let goal = s.cell_of_view_px(ORIGIN, view_px[1]);
    assert!(
        s.near(&cells, stray, 2) > 0,
        "the stray match is a goal cell"
    );

    let mut t = GoalTracker::default();
    assert_eq!(
        t.update(&cells, Some(25.0), THRESHOLD, 1, 7),
        GoalUpdate::Found
    );
    let size = s.map.size;
    let filtered = t.planner_goal(size, Some(4.0));
    let unfiltered = t.planner_goal(size, None);
    assert_eq!(unfiltered, cells);
    assert_eq!(s.near(&filtered, stray, 10), 0, "DBSCAN drops the stray");
    assert!(s.near(&filtered, goal, 10) > 0);
    assert_eq!(
        filtered.len() + s.near(&cells, stray, 10),
        cells.len(),
        "and only the stray"
    );
}

#[test]
fn a_goal_found_at_step_t_is_refined_by_later_matches() {
    let s = Scene::new();
    let mask = goal_mask();
    let size = s.map.size;
    let goal_px = [[10.0, 10.0]];
    let mut t = GoalTracker::default();

    // Step 3: one match above the threshold → found, the goal map is its cells.
    let a = s.frame_cells(ORIGIN, &goal_px, &[[40.0, 160.0]], &[0.9], Some(&mask));
    assert_eq!(t.update(&a, Some(12.0), THRESHOLD, 1, 3), GoalUpdate::Found);
    assert_eq!(t.found_at_step(), Some(3));
    assert_eq!(t.goal_map(), a.as_slice());

    // Step 4: 0.5 m closer, another part of the object, score passing again → refined.
    let closer = Pose { x_m: 0.5, ..ORIGIN };
    let b = s.frame_cells(closer, &goal_px, &[[10.0, 160.0]], &[0.8], Some(&mask));
    assert!(b.iter().any(|c| !a.contains(c)), "new cells");
    assert_eq!(
        t.update(&b, Some(14.0), THRESHOLD, 1, 4),
        GoalUpdate::Refined
    );
    for c in a.iter().chain(&b) {
        assert!(
            t.goal_map().contains(c),
            "the goal map holds both frames' cells"
        );
    }
    let filtered = t.planner_goal(size, Some(4.0));
    assert_eq!(filtered.len(), t.goal_map().len(), "one cluster");

    // Step 5: a frame below the threshold keeps the goal map, but its cells join the channel
    // (the release accumulates the channel once found) ...
    let c = s.frame_cells(closer, &goal_px, &[[60.0, 160.0]], &[0.7], Some(&mask));
    let before = t.goal_map().to_vec();
    assert_eq!(t.update(&c, Some(4.0), THRESHOLD, 1, 5), GoalUpdate::Kept);
    assert_eq!(t.goal_map(), before.as_slice());
    assert!(c.iter().all(|k| t.channel().contains(k)));
    // ... and enter the goal map at the next passing step, even one that adds no cells.
    assert_eq!(
        t.update(&[], Some(20.0), THRESHOLD, 1, 6),
        GoalUpdate::Refined
    );
    assert!(c.iter().all(|k| t.goal_map().contains(k)));
    assert_eq!(t.found_at_step(), Some(3), "found once");
}
