//! Instance classification of the goal image (the paper's second method, the release's rule):
//! among the segments whose box is taller or wider than 1/6 of the image, the one whose box
//! centre is nearest the image centre, if within √2·W/6 of it; its category is the goal's.
//!
//! When no segment qualifies the classification fails. The release then falls back to the
//! episode's true category; this agent does not: it records the failure (counted in the run's
//! agent summary) and searches for *any* goal category ([`GoalClass::Any`]), leaving the
//! matcher to tell the goal apart.

use ieve_scenes::Category;
use serde::{Deserialize, Serialize};

use crate::config::ClassifySpec;
use crate::perception::Segmentation;

/// What the agent searches for.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "kind", content = "category")]
pub enum GoalClass {
    /// The goal image was classified as this category.
    Category(Category),
    /// Classification failed: every goal category is a candidate.
    Any,
}

impl GoalClass {
    pub fn admits(self, c: Category) -> bool {
        match self {
            GoalClass::Category(g) => g == c,
            GoalClass::Any => true,
        }
    }
}

/// The category of the goal image, `None` when no segment qualifies.
pub fn classify_goal(seg: &Segmentation, spec: &ClassifySpec) -> Option<Category> {
    let (w, h) = (seg.width as f32, seg.height as f32);
    let (cx, cy) = (w * 0.5, h * 0.5);
    let max_offset = spec.max_centre_offset_fraction * w;
    seg.segments
        .iter()
        .filter(|s| {
            let (bw, bh) = s.box_size_px();
            bw as f32 > spec.min_box_fraction * w || bh as f32 > spec.min_box_fraction * h
        })
        .map(|s| {
            let (x, y) = s.box_centre_px();
            (((x - cx).powi(2) + (y - cy).powi(2)).sqrt(), s)
        })
        .filter(|(d, _)| *d <= max_offset)
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, s)| s.category)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::perception::Segment;

    fn seg(category: Category, bbox_px: [u32; 4]) -> Segment {
        Segment {
            category,
            area_px: 1,
            bbox_px,
            mean_depth_m: 1.0,
            is_goal: false,
            truth_id: None,
        }
    }

    #[test]
    fn most_central_large_segment_wins() {
        let mut s = Segmentation {
            width: 600,
            height: 600,
            labels: vec![],
            segments: vec![
                seg(Category::Tv, [0, 0, 200, 200]), // large, off centre (offset 200)
                seg(Category::Chair, [250, 250, 350, 360]), // large, central
                seg(Category::Plant, [295, 295, 305, 305]), // central but small
            ],
        };
        let spec = ClassifySpec::default();
        assert_eq!(classify_goal(&s, &spec), Some(Category::Chair));
        s.segments.remove(1);
        assert_eq!(
            classify_goal(&s, &spec),
            None,
            "tv is 200 px off centre, limit 141"
        );
        s.segments[0].bbox_px = [100, 100, 300, 300];
        assert_eq!(classify_goal(&s, &spec), Some(Category::Tv));
    }
}
