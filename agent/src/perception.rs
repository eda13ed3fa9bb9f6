//! Perception: one frame → instance segments with a goal category each.
//!
//! Backends ([`PerceptionKind`]); all but `onnx` read the simulator's instance image and category
//! table (the ground-truth privileges):
//! - `oracle`: ground-truth instance masks, and the goal instance is known (the paper's
//!   "oracle segmentation" upper bound).
//! - `gt-semantic`: perfect instance masks with their category, but no identity: the agent must
//!   still tell look-alikes apart by matching (the default).
//! - `noisy-semantic`: the same masks through a calibrated error model ([`NoiseSpec`]): misses
//!   whose rate grows with distance and shrinks with pixel area, false positives on uncategorised
//!   objects, chair ↔ couch confusion; deterministic from (seed, step, instance).
//! - `onnx`: a user's instance-segmentation model on the RGB frame, its labels mapped to goal
//!   categories by a class map ([`crate::segmenter`]); no ground truth, colour every step.

use std::sync::Arc;

use ieve_scenes::Category;
use ieve_sim::nav::SplitMix64;
use serde::{Deserialize, Serialize};

use crate::names::kebab_names;
use crate::segmenter::Segmenter;

/// Closed set of perception backends.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PerceptionKind {
    Oracle,
    GtSemantic,
    NoisySemantic,
    Onnx,
}

kebab_names!(PerceptionKind {
    Oracle => "oracle",
    GtSemantic => "gt-semantic",
    NoisySemantic => "noisy-semantic",
    Onnx => "onnx",
});

impl PerceptionKind {
    /// Whether the backend reads the simulator's instance image and category table (all but
    /// `onnx`, which segments colour instead).
    pub fn reads_ground_truth(self) -> bool {
        self != PerceptionKind::Onnx
    }
}

/// The error model of `noisy-semantic`. Per frame and instance:
/// p_miss = clamp((miss_base + miss_per_m · depth_m) · (miss_ref_area_px / area_px)^miss_area_exponent, 0, 1);
/// a kept chair is labelled couch (and a couch chair) with `confusion_chair_couch`; with
/// `false_positive_rate` per frame one visible uncategorised object of at least
/// `false_positive_min_area_px` is reported as a random category.
///
/// The defaults are hand-set, a stand-in for the paper's COCO-pretrained Mask R-CNN.
/// `ieve seg evaluate` fits the model to a segmenter's measured errors (`noise.json`, an agent
/// config's `noise`); fitted to the segmenter trained here from scratch it misses 74% of the
/// instances (`runs/bench/2026-12-25-epyc-bf16-segmenter/`), so it is a Table 2 row
/// (`runs/bench/2026-12-25-epyc-bf16-table2-learned/`), not the default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NoiseSpec {
    pub miss_base: f32,
    pub miss_per_m: f32,
    pub miss_ref_area_px: f32,
    pub miss_area_exponent: f32,
    pub confusion_chair_couch: f32,
    pub false_positive_rate: f32,
    pub false_positive_min_area_px: u32,
}

impl Default for NoiseSpec {
    fn default() -> Self {
        NoiseSpec {
            miss_base: 0.05,
            miss_per_m: 0.06,
            miss_ref_area_px: 2000.0,
            miss_area_exponent: 0.5,
            confusion_chair_couch: 0.10,
            false_positive_rate: 0.05,
            false_positive_min_area_px: 1500,
        }
    }
}

impl NoiseSpec {
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("miss_base", self.miss_base),
            ("miss_per_m", self.miss_per_m),
            ("miss_ref_area_px", self.miss_ref_area_px),
            ("miss_area_exponent", self.miss_area_exponent),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} = {v} must be finite and ≥ 0"));
            }
        }
        for (name, v) in [
            ("confusion_chair_couch", self.confusion_chair_couch),
            ("false_positive_rate", self.false_positive_rate),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(format!("{name} = {v} must lie in [0, 1]"));
            }
        }
        Ok(())
    }

    /// Probability of missing an instance at `depth_m` covering `area_px` pixels.
    pub fn miss_probability(&self, depth_m: f32, area_px: u32) -> f32 {
        let base = self.miss_base + self.miss_per_m * depth_m.max(0.0);
        let area = (self.miss_ref_area_px / (area_px.max(1) as f32)).powf(self.miss_area_exponent);
        (base * area).clamp(0.0, 1.0)
    }
}

/// One detected instance.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    pub category: Category,
    pub area_px: u32,
    /// Box `[x0, y0, x1, y1]`, pixels, inclusive.
    pub bbox_px: [u32; 4],
    /// Mean depth over the segment, metres (0 when the frame has no depth).
    pub mean_depth_m: f32,
    /// Only the oracle sets this: the segment is the goal instance.
    pub is_goal: bool,
    /// The simulator's instance id (ground-truth backends only). The agent's decisions never
    /// read it; only the privileged synthetic-ω experiment does.
    pub truth_id: Option<u32>,
}

impl Segment {
    pub fn box_size_px(&self) -> (u32, u32) {
        (
            self.bbox_px[2] - self.bbox_px[0] + 1,
            self.bbox_px[3] - self.bbox_px[1] + 1,
        )
    }
    pub fn box_centre_px(&self) -> (f32, f32) {
        (
            (self.bbox_px[0] + self.bbox_px[2]) as f32 * 0.5 + 0.5,
            (self.bbox_px[1] + self.bbox_px[3]) as f32 * 0.5 + 0.5,
        )
    }
}

/// A segmented frame: per pixel the index + 1 of its segment (0 = none).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Segmentation {
    pub width: u32,
    pub height: u32,
    pub labels: Vec<u16>,
    pub segments: Vec<Segment>,
}

impl Segmentation {
    /// The segment at pixel (col, row).
    pub fn segment_at(&self, col: u32, row: u32) -> Option<(usize, &Segment)> {
        let l = *self.labels.get((row * self.width + col) as usize)? as usize;
        l.checked_sub(1)
            .and_then(|i| self.segments.get(i).map(|s| (i, s)))
    }
}

/// A perception error (missing input, or the model failed).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PerceptionError {
    #[error(
        "perception {backend}: the frame has no ground-truth instance image (the episode loop must grant ground_truth_instances)"
    )]
    NoInstances { backend: &'static str },
    #[error("perception {backend}: no category table was given at reset")]
    NoCategoryTable { backend: &'static str },
    #[error("perception onnx: the segmentation model is not loaded")]
    NoModel,
    #[error("perception onnx: the frame has no colour (the agent must ask for RGB every step)")]
    NoRgb,
    #[error("perception onnx: {0}")]
    Model(String),
    #[error("perception: instance image has {got} pixels, expected {want}")]
    BadSize { got: usize, want: usize },
}

/// A perception backend, configured for one episode.
#[derive(Clone, Debug)]
pub struct Perception {
    pub kind: PerceptionKind,
    pub noise: NoiseSpec,
    /// Instance id → category (the ground-truth backends).
    table: Vec<Option<Category>>,
    goal_id: Option<u32>,
    /// The `onnx` backend's model.
    segmenter: Option<Arc<Segmenter>>,
    seed: u64,
}

fn mix(a: u64, b: u64) -> u64 {
    let mut r = SplitMix64::new(a ^ b.wrapping_mul(0x9E37_79B9_7F4A_7C15));
    r.next_u64()
}

impl Perception {
    /// `table`: instance id → category (the ground-truth backends); `goal_id`: the goal
    /// instance (oracle only); `segmenter`: the model (`onnx` only).
    pub fn new(
        kind: PerceptionKind,
        noise: NoiseSpec,
        table: Option<&[Option<Category>]>,
        goal_id: Option<u32>,
        segmenter: Option<Arc<Segmenter>>,
        seed: u64,
    ) -> Result<Perception, PerceptionError> {
        let backend = kind.name();
        let (table, segmenter) = if kind.reads_ground_truth() {
            let table = table.ok_or(PerceptionError::NoCategoryTable { backend })?;
            (table.to_vec(), None)
        } else {
            (Vec::new(), Some(segmenter.ok_or(PerceptionError::NoModel)?))
        };
        Ok(Perception {
            kind,
            noise,
            table,
            goal_id: if kind == PerceptionKind::Oracle {
                goal_id
            } else {
                None
            },
            segmenter,
            seed,
        })
    }

    /// Segments one frame: from `instance` (the ground-truth backends) or `rgb` (`onnx`);
    /// `key` makes the noise of distinct frames independent (the step number, or `u64::MAX`
    /// for the goal image).
    #[expect(
        clippy::too_many_lines,
        reason = "one frame's passes (per-id areas and boxes, the segments with the noise model's draws, its false positive) share the accumulators, and the draws keep this order"
    )]
    pub fn segment(
        &self,
        width: u32,
        height: u32,
        rgb: Option<&[u8]>,
        instance: Option<&[u32]>,
        depth_m: &[f32],
        key: u64,
    ) -> Result<Segmentation, PerceptionError> {
        let backend = self.kind.name();
        let detected;
        let (ids, table) = match &self.segmenter {
            Some(model) => {
                let rgb = rgb.ok_or(PerceptionError::NoRgb)?;
                detected = model
                    .instances(width, height, rgb)
                    .map_err(|e| PerceptionError::Model(e.to_string()))?;
                (detected.ids.as_slice(), detected.categories.as_slice())
            }
            None => (
                instance.ok_or(PerceptionError::NoInstances { backend })?,
                self.table.as_slice(),
            ),
        };
        let n = (width * height) as usize;
        if ids.len() != n {
            return Err(PerceptionError::BadSize {
                got: ids.len(),
                want: n,
            });
        }
        // Pass 1: per instance id, area, box and depth sum (dense by id: deterministic order).
        #[derive(Clone, Copy)]
        struct Acc {
            area: u32,
            bbox: [u32; 4],
            depth: f64,
        }
        let empty = Acc {
            area: 0,
            bbox: [u32::MAX, u32::MAX, 0, 0],
            depth: 0.0,
        };
        let max_id = ids.iter().copied().max().unwrap_or(0) as usize;
        let mut acc = vec![empty; max_id + 1];
        let has_depth = depth_m.len() == n;
        for row in 0..height {
            let base = (row * width) as usize;
            for col in 0..width {
                let k = base + col as usize;
                let id = ids[k] as usize;
                if id == 0 {
                    continue;
                }
                let a = &mut acc[id];
                a.area += 1;
                a.bbox[0] = a.bbox[0].min(col);
                a.bbox[1] = a.bbox[1].min(row);
                a.bbox[2] = a.bbox[2].max(col);
                a.bbox[3] = a.bbox[3].max(row);
                if has_depth {
                    a.depth += depth_m[k] as f64;
                }
            }
        }
        let mut seg_of = vec![0u16; max_id + 1];
        let mut segments = Vec::new();
        let mut uncategorised = Vec::new();
        for (id, a) in acc.iter().enumerate() {
            if a.area == 0 {
                continue;
            }
            let mean_depth_m = (a.depth / a.area as f64) as f32;
            let category = table.get(id).copied().flatten();
            let mut rng = SplitMix64::new(mix(mix(self.seed, key), id as u64));
            let category = match (self.kind, category) {
                (_, None) => {
                    uncategorised.push((id, *a, mean_depth_m));
                    continue;
                }
                (PerceptionKind::NoisySemantic, Some(c)) => {
                    if rng.next_f32() < self.noise.miss_probability(mean_depth_m, a.area) {
                        continue;
                    }
                    let swap = rng.next_f32() < self.noise.confusion_chair_couch;
                    match c {
                        Category::Chair if swap => Category::Couch,
                        Category::Couch if swap => Category::Chair,
                        c => c,
                    }
                }
                (_, Some(c)) => c,
            };
            segments.push(Segment {
                category,
                area_px: a.area,
                bbox_px: a.bbox,
                mean_depth_m,
                is_goal: self.goal_id == Some(id as u32),
                truth_id: self.segmenter.is_none().then_some(id as u32),
            });
            seg_of[id] = segments.len() as u16;
        }
        if self.kind == PerceptionKind::NoisySemantic {
            let mut rng = SplitMix64::new(mix(mix(self.seed, key), u64::MAX));
            let pool: Vec<_> = uncategorised
                .iter()
                .filter(|(_, a, _)| a.area >= self.noise.false_positive_min_area_px)
                .collect();
            if !pool.is_empty() && rng.next_f32() < self.noise.false_positive_rate {
                let (id, a, d) = pool[(rng.next_u64() % pool.len() as u64) as usize];
                let c = Category::ALL[(rng.next_u64() % Category::ALL.len() as u64) as usize];
                segments.push(Segment {
                    category: c,
                    area_px: a.area,
                    bbox_px: a.bbox,
                    mean_depth_m: *d,
                    is_goal: false,
                    truth_id: Some(*id as u32),
                });
                seg_of[*id] = segments.len() as u16;
            }
        }
        let labels = ids.iter().map(|&id| seg_of[id as usize]).collect();
        Ok(Segmentation {
            width,
            height,
            labels,
            segments,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> (Vec<u32>, Vec<f32>) {
        // 20×10: instance 1 (chair) on the left, 2 (uncategorised) on the right.
        let mut ids = vec![0u32; 200];
        for r in 2..8 {
            for c in 1..6 {
                ids[r * 20 + c] = 1;
            }
            for c in 12..19 {
                ids[r * 20 + c] = 2;
            }
        }
        (ids, vec![2.0; 200])
    }

    #[test]
    fn gt_semantic_reports_categorised_instances_without_identity() {
        let (ids, depth) = frame();
        let table = [None, Some(Category::Chair), None];
        let p = Perception::new(
            PerceptionKind::GtSemantic,
            NoiseSpec::default(),
            Some(&table),
            Some(1),
            None,
            0,
        )
        .unwrap();
        let s = p.segment(20, 10, None, Some(&ids), &depth, 0).unwrap();
        assert_eq!(s.segments.len(), 1);
        assert_eq!(s.segments[0].bbox_px, [1, 2, 5, 7]);
        assert_eq!(s.segments[0].area_px, 30);
        assert!(!s.segments[0].is_goal);
        assert!(s.segment_at(3, 4).is_some() && s.segment_at(15, 4).is_none());
        let o = Perception::new(
            PerceptionKind::Oracle,
            NoiseSpec::default(),
            Some(&table),
            Some(1),
            None,
            0,
        )
        .unwrap();
        assert!(
            o.segment(20, 10, None, Some(&ids), &depth, 0)
                .unwrap()
                .segments[0]
                .is_goal
        );
        assert!(p.segment(20, 10, None, None, &depth, 0).is_err());
    }

    #[test]
    fn noise_misses_far_small_objects_and_is_deterministic() {
        let n = NoiseSpec::default();
        assert!(n.miss_probability(4.0, 500) > n.miss_probability(1.0, 500));
        assert!(n.miss_probability(2.0, 500) > n.miss_probability(2.0, 20000));
        let (ids, depth) = frame();
        let table = [None, Some(Category::Chair), None];
        let always = NoiseSpec {
            miss_base: 0.0,
            miss_per_m: 0.0,
            confusion_chair_couch: 1.0,
            false_positive_rate: 1.0,
            false_positive_min_area_px: 10,
            ..n
        };
        let p = Perception::new(
            PerceptionKind::NoisySemantic,
            always,
            Some(&table),
            None,
            None,
            7,
        )
        .unwrap();
        let s = p.segment(20, 10, None, Some(&ids), &depth, 3).unwrap();
        assert_eq!(s.segments[0].category, Category::Couch);
        assert_eq!(
            s.segments.len(),
            2,
            "the uncategorised object becomes a false positive"
        );
        assert_eq!(s, p.segment(20, 10, None, Some(&ids), &depth, 3).unwrap());
        let misses = NoiseSpec {
            miss_base: 1.0,
            false_positive_rate: 0.0,
            ..NoiseSpec::default()
        };
        let p = Perception::new(
            PerceptionKind::NoisySemantic,
            misses,
            Some(&table),
            None,
            None,
            7,
        )
        .unwrap();
        assert!(
            p.segment(20, 10, None, Some(&ids), &depth, 3)
                .unwrap()
                .segments
                .is_empty()
        );
    }
}
