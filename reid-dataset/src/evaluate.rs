//! Matching every anchor/view pair of a dataset: ω per pair, three ways.
//!
//! - `omega_whole`: matches between the whole goal image and the whole view (the release's ω).
//! - `omega_in_mask`: of those matches, the ones whose view keypoint lies on the candidate's
//!   ground-truth mask (the object an agent would judge; see [`crate::IndexRow::candidate_id`]).
//! - `omega_box` (with [`EvaluateOptions::restrict_to_box`]): the view's keypoints restricted to
//!   the candidate's bounding box (what a detector gives, padded by `box_margin_px`) before
//!   matching, so the matcher sees only the candidate.
//!
//! Views without a candidate get 0 for the restricted forms. Each pair also records
//! `score_sum`, the summed confidences of the whole-image matches (Mod-IIN's score, the
//! release's `confidence[e][matches[e] != -1].sum()`), and with
//! [`EvaluateOptions::view_downscale`] the view is matched at Mod-IIN's size (shrunk by that
//! factor, the goal image at its own). Anchor features are extracted once per anchor; results
//! are appended to `pairs.jsonl` as they come and a rerun skips the views already there (a
//! pair written before `score_sum` was recorded is matched again).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use ieve_agent::matching::{Features, Matches};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::ReidError;
use crate::record::{
    AnchorInfo, GenerateConfig, IndexRow, read_json, read_jsonl, read_mask_png, read_rgb_png,
    write_json,
};
use crate::spec::{Label, Level, LevelBand, NegativeKind};

/// Format tag of `eval.json`.
pub const EVAL_FORMAT: &str = "ieve-reid-eval/1";

/// A matcher as evaluation needs it: features per image, matches per pair.
pub trait PairMatcher: Sync {
    /// A name for the outputs, e.g. `disk-lightglue`.
    fn name(&self) -> String;
    /// The settings that change ω (recorded in `eval.json`; a rerun with other settings is
    /// refused), e.g. `2048 keypoints, input scale 1`.
    fn settings(&self) -> String {
        String::new()
    }
    fn extract(&self, rgb: &[u8], width: u32, height: u32) -> Result<Features, ReidError>;
    fn match_features(&self, a: &Features, b: &Features) -> Result<Matches, ReidError>;
}

impl PairMatcher for ieve_agent::matching::Matcher {
    fn name(&self) -> String {
        self.spec().kind.name().into()
    }
    fn settings(&self) -> String {
        let s = self.spec();
        let settings = format!(
            "{} keypoints, input scale {}, filter {}, depth {}, width {}",
            s.max_keypoints,
            s.input_scale,
            s.filter_threshold,
            s.depth_confidence,
            s.width_confidence
        );
        // The runtime is named when it is not ONNX Runtime f32 (which older records were).
        let ort_f32 = ieve_agent::matching::Engine::onnxruntime(s.threads);
        if (s.runtime, s.precision) == (ort_f32.runtime, ort_f32.precision) {
            settings
        } else {
            format!("{settings}, {} {}", s.runtime, s.precision)
        }
    }
    fn extract(&self, rgb: &[u8], width: u32, height: u32) -> Result<Features, ReidError> {
        ieve_agent::matching::Matcher::extract(self, rgb, width, height)
            .map_err(|e| ReidError::Matcher(e.to_string()))
    }
    fn match_features(&self, a: &Features, b: &Features) -> Result<Matches, ReidError> {
        ieve_agent::matching::Matcher::match_features(self, a, b)
            .map_err(|e| ReidError::Matcher(e.to_string()))
    }
}

/// Settings of an evaluation run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvaluateOptions {
    /// Also match with the view's keypoints restricted to the candidate's box.
    pub restrict_to_box: bool,
    /// Padding of the candidate's box, pixels.
    pub box_margin_px: u32,
    /// Evaluate only the first N anchors (all when `None`).
    pub limit_anchors: Option<usize>,
    /// Views are shrunk by this integer factor (box averaging) before extraction; the anchor is
    /// matched at its own size. 1 = IEVE's (both at their own size); 2 = Mod-IIN's release
    /// (`frame_width: 240` of the 480-pixel camera, `ieve_agent::mod_iin::ModIinConfig::
    /// view_downscale`). Keypoints are mapped back to the view's pixels for the mask and box.
    #[serde(default = "one")]
    pub view_downscale: u32,
}

fn one() -> u32 {
    1
}

impl Default for EvaluateOptions {
    fn default() -> Self {
        EvaluateOptions {
            restrict_to_box: false,
            box_margin_px: 8,
            limit_anchors: None,
            view_downscale: 1,
        }
    }
}

/// What `eval.json` holds: where the pairs came from and the bands to read them with.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalInfo {
    pub format: String,
    pub data: PathBuf,
    pub matcher: String,
    /// [`PairMatcher::settings`] (absent in folders written before it was recorded).
    #[serde(default)]
    pub matcher_settings: Option<String>,
    pub options: EvaluateOptions,
    pub levels: Vec<LevelBand>,
    pub pairs: usize,
    pub anchors: usize,
    /// Seconds of this run, and mean milliseconds per pair of this run.
    pub seconds: f64,
    pub ms_per_pair: f64,
}

/// One matched pair (a line of `pairs.jsonl`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PairScore {
    pub anchor: String,
    pub image: String,
    pub scene: String,
    pub label: Label,
    pub level: Level,
    pub distance_m: f32,
    pub negative_kind: Option<NegativeKind>,
    pub candidate_id: Option<u32>,
    pub omega_whole: u32,
    pub omega_in_mask: u32,
    pub omega_box: Option<u32>,
    pub anchor_keypoints: u32,
    pub view_keypoints: u32,
    pub box_keypoints: Option<u32>,
    /// Σ confidences of the whole-image matches (Mod-IIN's score; absent in pairs written
    /// before it was recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub score_sum: Option<f32>,
    /// The view's approach sequence and step ([`IndexRow::sequence`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sequence: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step: Option<u32>,
}

/// The keypoints of `f` inside `[x0, y0, x1, y1)` (pixels), as a new feature set.
pub fn restrict_features(f: &Features, bbox_px: [f32; 4]) -> Features {
    restrict_by_view_box(f, f, bbox_px)
}

/// The bounding box `[x0, y0, x1, y1)` of `id` in the mask, padded by `margin_px` and clipped.
pub fn mask_bbox(
    ids: &[u32],
    width: u32,
    height: u32,
    id: u32,
    margin_px: u32,
) -> Option<[f32; 4]> {
    let (mut x0, mut y0, mut x1, mut y1) = (u32::MAX, u32::MAX, 0u32, 0u32);
    for (k, &v) in ids.iter().enumerate() {
        if v == id {
            let (x, y) = (k as u32 % width, k as u32 / width);
            x0 = x0.min(x);
            y0 = y0.min(y);
            x1 = x1.max(x + 1);
            y1 = y1.max(y + 1);
        }
    }
    (x0 != u32::MAX).then(|| {
        [
            x0.saturating_sub(margin_px) as f32,
            y0.saturating_sub(margin_px) as f32,
            (x1 + margin_px).min(width) as f32,
            (y1 + margin_px).min(height) as f32,
        ]
    })
}

/// Matches whose second keypoint lies on a pixel of `id` in the mask.
pub fn matches_in_mask(m: &Matches, view: &Features, ids: &[u32], width: u32, id: u32) -> u32 {
    let height = (ids.len() / width.max(1) as usize) as u32;
    m.pairs
        .iter()
        .filter(|p| {
            view.keypoints_px.get(p[1] as usize).is_some_and(|k| {
                let (x, y) = (k[0].floor(), k[1].floor());
                x >= 0.0
                    && y >= 0.0
                    && (x as u32) < width
                    && (y as u32) < height
                    && ids[(y as u32 * width + x as u32) as usize] == id
            })
        })
        .count() as u32
}

/// Progress of an evaluation: pairs done (this run) out of those to do.
#[derive(Clone, Copy, Debug)]
pub struct EvalProgress {
    pub done: usize,
    pub total: usize,
}

/// Matches every pair of the dataset in `data` into `out/pairs.jsonl` and writes `out/eval.json`.
pub fn evaluate(
    data: &Path,
    out: &Path,
    matcher: &dyn PairMatcher,
    options: &EvaluateOptions,
    progress: &(dyn Fn(EvalProgress) + Sync),
) -> Result<EvalInfo, ReidError> {
    let started = Instant::now();
    if options.view_downscale == 0 {
        return Err(ReidError::Spec("view_downscale = 0: must be ≥ 1".into()));
    }
    let config: GenerateConfig = read_json(&data.join("spec.json"))?;
    let mut anchors: Vec<AnchorInfo> = read_jsonl(&data.join("anchors.jsonl"))?;
    if let Some(n) = options.limit_anchors {
        anchors.truncate(n);
    }
    let rows: Vec<IndexRow> = read_jsonl(&data.join("index.jsonl"))?;
    let keep: BTreeSet<&str> = anchors.iter().map(|a| a.anchor.as_str()).collect();
    let log_path = out.join("pairs.jsonl");
    let info_path = out.join("eval.json");
    if info_path.is_file() {
        let before: EvalInfo = read_json(&info_path)?;
        let now = Some(matcher.settings());
        if before.matcher != matcher.name()
            || (before.matcher_settings.is_some() && before.matcher_settings != now)
        {
            return Err(ReidError::Format {
                path: info_path.clone(),
                message: format!(
                    "written by {} ({}), not {} ({}): use another output folder",
                    before.matcher,
                    before.matcher_settings.unwrap_or_default(),
                    matcher.name(),
                    matcher.settings()
                ),
            });
        }
        if before.options.view_downscale != options.view_downscale {
            return Err(ReidError::Format {
                path: info_path.clone(),
                message: format!(
                    "options.view_downscale {} there, {} asked: use another output folder",
                    before.options.view_downscale, options.view_downscale
                ),
            });
        }
    }
    let done: BTreeSet<String> = ieve_io::jsonl::read::<PairScore>(&log_path)?
        .into_iter()
        .filter(|p| options.restrict_to_box <= p.omega_box.is_some() && p.score_sum.is_some())
        .map(|p| p.image)
        .collect();
    let mut todo: BTreeMap<&str, Vec<&IndexRow>> = BTreeMap::new();
    let mut total_pairs = 0;
    for r in &rows {
        if keep.contains(r.anchor.as_str()) {
            total_pairs += 1;
            if !done.contains(&r.image) {
                todo.entry(r.anchor.as_str()).or_default().push(r);
            }
        }
    }
    let total = todo.values().map(Vec::len).sum();
    let log = ieve_io::jsonl::AppendLog::open(&log_path)?;
    let counter = AtomicUsize::new(0);
    let by_id: BTreeMap<&str, &AnchorInfo> =
        anchors.iter().map(|a| (a.anchor.as_str(), a)).collect();
    let jobs: Vec<(&AnchorInfo, Vec<&IndexRow>)> = todo
        .into_iter()
        .filter_map(|(a, v)| by_id.get(a).map(|&info| (info, v)))
        .collect();
    jobs.par_iter()
        .map(|(anchor, views)| -> Result<(), ReidError> {
            let (w, h, rgb) = read_rgb_png(&data.join(&anchor.image))?;
            let fa = matcher.extract(&rgb, w, h)?;
            views
                .par_iter()
                .try_for_each(|row| -> Result<(), ReidError> {
                    let score = score_pair(data, matcher, options, &fa, row)?;
                    log.append(&score)?;
                    let done = counter.fetch_add(1, Ordering::Relaxed) + 1;
                    progress(EvalProgress { done, total });
                    Ok(())
                })
        })
        .collect::<Result<Vec<()>, ReidError>>()?;
    let n_done = counter.load(Ordering::Relaxed);
    let seconds = started.elapsed().as_secs_f64();
    let info = EvalInfo {
        format: EVAL_FORMAT.into(),
        data: data.to_path_buf(),
        matcher: matcher.name(),
        matcher_settings: Some(matcher.settings()),
        options: options.clone(),
        levels: config.spec.levels.clone(),
        pairs: total_pairs,
        anchors: anchors.len(),
        seconds,
        ms_per_pair: if n_done > 0 {
            seconds * 1e3 / n_done as f64
        } else {
            0.0
        },
    };
    write_json(&info_path, &info)?;
    Ok(info)
}

fn score_pair(
    data: &Path,
    matcher: &dyn PairMatcher,
    options: &EvaluateOptions,
    anchor: &Features,
    row: &IndexRow,
) -> Result<PairScore, ReidError> {
    let (w, h, rgb) = read_rgb_png(&data.join(&row.image))?;
    let (mw, mh, ids) = read_mask_png(&data.join(&row.mask))?;
    if (mw, mh) != (w, h) {
        return Err(ReidError::Image {
            path: data.join(&row.mask),
            message: format!("mask {mw}×{mh} does not match its image {w}×{h}"),
        });
    }
    let k = options.view_downscale.max(1);
    let (small, sw, sh) =
        ieve_agent::mod_iin::downscale_rgb(&rgb, w, h, k).map_err(|message| ReidError::Image {
            path: data.join(&row.image),
            message,
        })?;
    // `fv` in the matched image's pixels; `fv_px` in the view's (the masks' and boxes').
    let fv = matcher.extract(&small, sw, sh)?;
    let fv_px = upscale_keypoints(&fv, k);
    let m = matcher.match_features(anchor, &fv)?;
    let omega_in_mask = row
        .candidate_id
        .map_or(0, |c| matches_in_mask(&m, &fv_px, &ids, w, c));
    let (omega_box, box_keypoints) = if options.restrict_to_box {
        match row
            .candidate_id
            .and_then(|c| mask_bbox(&ids, w, h, c, options.box_margin_px))
        {
            Some(bbox) => {
                let fb = restrict_by_view_box(&fv, &fv_px, bbox);
                let n = if fb.is_empty() {
                    0
                } else {
                    matcher.match_features(anchor, &fb)?.len() as u32
                };
                (Some(n), Some(fb.len() as u32))
            }
            None => (Some(0), Some(0)),
        }
    } else {
        (None, None)
    };
    Ok(PairScore {
        anchor: row.anchor.clone(),
        image: row.image.clone(),
        scene: row.scene.clone(),
        label: row.label,
        level: row.level,
        distance_m: row.distance_m,
        negative_kind: row.negative_kind,
        candidate_id: row.candidate_id,
        omega_whole: m.len() as u32,
        score_sum: Some(m.scores.iter().sum()),
        omega_in_mask,
        omega_box,
        anchor_keypoints: anchor.len() as u32,
        view_keypoints: fv.len() as u32,
        box_keypoints,
        sequence: row.sequence.clone(),
        step: row.step,
    })
}

/// `f` with its keypoints in the pixels of an image `factor` times larger (pixel centres at
/// integers, as the extractors report them: `(p + 0.5) · factor − 0.5`).
pub fn upscale_keypoints(f: &Features, factor: u32) -> Features {
    if factor <= 1 {
        return f.clone();
    }
    let k = factor as f32;
    Features {
        image_size: f.image_size.map(|v| v * factor),
        keypoints_px: f
            .keypoints_px
            .iter()
            .map(|p| p.map(|v| (v + 0.5) * k - 0.5))
            .collect(),
        ..f.clone()
    }
}

/// The keypoints of `f` (in the matched image's pixels) whose position in the view's pixels
/// (`f_px`, the same keypoints) lies inside `bbox_px`, as a new feature set of `f`.
fn restrict_by_view_box(f: &Features, f_px: &Features, bbox_px: [f32; 4]) -> Features {
    let [x0, y0, x1, y1] = bbox_px;
    let mut out = Features {
        image_size: f.image_size,
        keypoints_px: Vec::new(),
        scores: Vec::new(),
        descriptors: Vec::new(),
        dim: f.dim,
    };
    for (i, k) in f_px.keypoints_px.iter().enumerate() {
        if k[0] >= x0 && k[0] < x1 && k[1] >= y0 && k[1] < y1 {
            out.keypoints_px.push(f.keypoints_px[i]);
            if let Some(s) = f.scores.get(i) {
                out.scores.push(*s);
            }
            out.descriptors
                .extend_from_slice(&f.descriptors[i * f.dim..(i + 1) * f.dim]);
        }
    }
    out
}

/// Reads an evaluation folder: its info and its pairs, sorted by (anchor, image), one per image
/// (the last line wins when a rerun repeated one).
pub fn read_eval(dir: &Path) -> Result<(EvalInfo, Vec<PairScore>), ReidError> {
    let info: EvalInfo = read_json(&dir.join("eval.json"))?;
    let mut by_image: BTreeMap<(String, String), PairScore> = BTreeMap::new();
    for p in ieve_io::jsonl::read::<PairScore>(&dir.join("pairs.jsonl"))? {
        by_image.insert((p.anchor.clone(), p.image.clone()), p);
    }
    if by_image.is_empty() {
        return Err(ReidError::Format {
            path: dir.join("pairs.jsonl"),
            message: "no pairs".into(),
        });
    }
    Ok((info, by_image.into_values().collect()))
}

#[cfg(test)]
#[expect(
    clippy::disallowed_methods,
    reason = "tests: JSON typed here or written by our own code, not a user's file"
)]
mod tests {
    use super::*;

    fn features(points: &[[f32; 2]]) -> Features {
        Features {
            image_size: [4, 3],
            keypoints_px: points.to_vec(),
            scores: vec![1.0; points.len()],
            descriptors: (0..points.len() * 2).map(|i| i as f32).collect(),
            dim: 2,
        }
    }

    #[test]
    fn box_and_mask_restrictions() {
        // 4×3 mask: id 5 covers columns 1..3 of rows 0..2.
        let ids = [0, 5, 5, 0, 0, 5, 5, 0, 0, 0, 0, 0];
        assert_eq!(mask_bbox(&ids, 4, 3, 5, 0), Some([1.0, 0.0, 3.0, 2.0]));
        assert_eq!(mask_bbox(&ids, 4, 3, 5, 1), Some([0.0, 0.0, 4.0, 3.0]));
        assert_eq!(mask_bbox(&ids, 4, 3, 9, 1), None);
        let f = features(&[[0.5, 0.5], [1.5, 0.5], [2.5, 1.5], [3.5, 2.5]]);
        let r = restrict_features(&f, [1.0, 0.0, 3.0, 2.0]);
        assert_eq!(r.keypoints_px, vec![[1.5, 0.5], [2.5, 1.5]]);
        assert_eq!(r.descriptors, vec![2.0, 3.0, 4.0, 5.0]);
        let m = Matches {
            pairs: vec![[0, 0], [1, 1], [2, 2], [3, 3]],
            scores: vec![1.0; 4],
            points_per_layer: vec![[4, 4]],
        };
        assert_eq!(matches_in_mask(&m, &f, &ids, 4, 5), 2);
        assert_eq!(matches_in_mask(&m, &f, &ids, 4, 0), 2);
    }

    #[test]
    fn a_shrunk_views_keypoints_are_judged_in_the_views_pixels() {
        // Keypoints of a view shrunk by 2: pixel 0 of the small image covers pixels 0–1.
        let small = Features {
            image_size: [2, 2],
            ..features(&[[0.0, 0.0], [1.0, 1.0]])
        };
        let px = upscale_keypoints(&small, 2);
        assert_eq!(px.image_size, [4, 4]);
        assert_eq!(px.keypoints_px, vec![[0.5, 0.5], [2.5, 2.5]]);
        assert_eq!(upscale_keypoints(&small, 1), small);
        // The box [2, 4)² of the view holds the second keypoint only, kept in small pixels
        // (what the matcher is given).
        let r = restrict_by_view_box(&small, &px, [2.0, 2.0, 4.0, 4.0]);
        assert_eq!(r.keypoints_px, vec![[1.0, 1.0]]);
        assert_eq!(
            (r.image_size, r.descriptors.as_slice()),
            ([2, 2], &[2.0, 3.0][..])
        );
        // Old pairs (no score_sum, no view_downscale) still read.
        let old: EvaluateOptions = serde_json::from_str(
            r#"{"restrict_to_box": false, "box_margin_px": 8, "limit_anchors": null}"#,
        )
        .unwrap();
        assert_eq!(old.view_downscale, 1);
    }
}
