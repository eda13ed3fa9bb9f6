//! A segmenter measured on rendered frames with ground truth (`python/train/seg_data.py`'s
//! datasets): COCO-style mask AP per goal category, the time per frame, and the goal-image
//! classification (the agent's rule, [`ieve_agent::classify`]) on the dataset's goal images.
//!
//! Mask AP follows COCO's evaluation (`pycocotools` `COCOeval`, `iouType="segm"`,
//! `areaRng="all"`, `maxDets` unbounded): per category and IoU threshold (0.50, 0.55, …, 0.95),
//! detections of all frames in descending score greedily take the unmatched ground-truth
//! instance of their frame with the highest IoU ≥ the threshold; precision is made monotone and
//! read at 101 recall points. Ground-truth instances under `min_area_px` pixels are *ignored*
//! (neither missed when unmatched nor a false positive's cause): a detection matched only to
//! one, or unmatched and itself under `min_area_px`, is left out, as COCO does for its area
//! ranges. [`mask_ap`] is a pure function of per-frame overlaps ([`FrameOverlap`]).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::noise_fit::{self, NoiseFit, Observation};
use anyhow::{Context, Result, bail};
use ieve_agent::PerceptionKind;
use ieve_agent::classify::classify_goal;
use ieve_agent::config::ClassifySpec;
use ieve_agent::perception::{NoiseSpec, Perception};
use ieve_agent::segmenter::Segmenter;
use ieve_scenes::Category;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The IoU thresholds of COCO's AP.
pub const IOU_THRESHOLDS: [f32; 10] = [0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8, 0.85, 0.9, 0.95];

/// One instance of a frame: its category, pixels and (detections) score.
#[derive(Clone, Debug, PartialEq)]
pub struct Instance {
    /// The simulator's instance id (ground truth) or the segment's (detections).
    pub id: u32,
    pub category: Category,
    pub area_px: u32,
    pub score: f32,
}

/// A frame's ground-truth instances, detections, and their pixel intersections
/// (`inter[g][d]`).
#[derive(Clone, Debug, PartialEq)]
pub struct FrameOverlap {
    pub truth: Vec<Instance>,
    pub detections: Vec<Instance>,
    pub inter: Vec<Vec<u32>>,
}

impl FrameOverlap {
    /// From per-pixel ids: `truth_ids` with `truth_category(id)` (`None`: not an object of a
    /// goal category), `det_ids` with their categories and scores (entry 0: none).
    pub fn from_ids(
        truth_ids: &[u32],
        truth_category: impl Fn(usize) -> Option<Category>,
        det_ids: &[u32],
        det_categories: &[Option<Category>],
        det_scores: &[f32],
    ) -> FrameOverlap {
        let mut truth_index: BTreeMap<u32, usize> = BTreeMap::new();
        let mut truth = Vec::new();
        let mut pixel_truth = vec![usize::MAX; truth_ids.len()];
        for (i, &id) in truth_ids.iter().enumerate() {
            if id == 0 {
                continue;
            }
            let Some(category) = truth_category(i) else {
                continue;
            };
            let k = *truth_index.entry(id).or_insert_with(|| {
                truth.push(Instance {
                    id,
                    category,
                    area_px: 0,
                    score: 1.0,
                });
                truth.len() - 1
            });
            truth[k].area_px += 1;
            pixel_truth[i] = k;
        }
        // Detection id → its index among the detections with a category (the segmenter gives
        // every kept id one; entry 0 is "none").
        let mut det_index = vec![usize::MAX; det_categories.len()];
        let mut detections = Vec::new();
        for (id, (c, &score)) in det_categories.iter().zip(det_scores).enumerate().skip(1) {
            if let Some(category) = *c {
                det_index[id] = detections.len();
                detections.push(Instance {
                    id: id as u32,
                    category,
                    area_px: 0,
                    score,
                });
            }
        }
        let mut inter = vec![vec![0u32; detections.len()]; truth.len()];
        for (i, &d) in det_ids.iter().enumerate() {
            let Some(&d) = det_index.get(d as usize).filter(|&&k| k != usize::MAX) else {
                continue;
            };
            detections[d].area_px += 1;
            if pixel_truth[i] != usize::MAX {
                inter[pixel_truth[i]][d] += 1;
            }
        }
        FrameOverlap {
            truth,
            detections,
            inter,
        }
    }

    /// What the detections scoring `operating_score` or more made of each ground-truth
    /// instance of `min_area_px` or more with a depth in `depth_m` (by id): the category of the
    /// one with the highest IoU where it is ≥ 0.5; and the number of those detections of
    /// `fp_min_area_px` or more that overlap no ground-truth instance at IoU 0.5.
    pub fn noise_observations(
        &self,
        operating_score: f32,
        min_area_px: u32,
        fp_min_area_px: u32,
        depth_m: &BTreeMap<u32, f32>,
    ) -> (Vec<Observation>, usize) {
        let kept: Vec<usize> = (0..self.detections.len())
            .filter(|&d| self.detections[d].score >= operating_score)
            .collect();
        let best = |g: usize| {
            kept.iter()
                .map(|&d| (d, self.iou(g, d)))
                .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
                .filter(|(_, iou)| *iou >= 0.5)
        };
        let obs = (0..self.truth.len())
            .filter(|&g| self.truth[g].area_px >= min_area_px)
            .filter_map(|g| {
                let t = &self.truth[g];
                Some(Observation {
                    category: t.category,
                    area_px: t.area_px,
                    depth_m: *depth_m.get(&t.id)?,
                    found_as: best(g).map(|(d, _)| self.detections[d].category),
                })
            })
            .collect();
        let false_positives = kept
            .iter()
            .filter(|&&d| self.detections[d].area_px >= fp_min_area_px)
            .filter(|&&d| (0..self.truth.len()).all(|g| self.iou(g, d) < 0.5))
            .count();
        (obs, false_positives)
    }

    fn iou(&self, g: usize, d: usize) -> f32 {
        let i = self.inter[g][d] as f32;
        let u = (self.truth[g].area_px + self.detections[d].area_px) as f32 - i;
        if u > 0.0 { i / u } else { 0.0 }
    }
}

/// AP of one category (`None` where it has no ground truth of `min_area_px` or more).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CategoryAp {
    pub category: Category,
    /// Ground-truth instances of `min_area_px` pixels or more.
    pub truth: usize,
    pub detections: usize,
    pub ap50: Option<f64>,
    pub ap75: Option<f64>,
    /// Mean over [`IOU_THRESHOLDS`].
    pub ap: Option<f64>,
    /// At IoU 0.5, detections scoring `operating_score` or more: precision and recall.
    pub precision_at_operating: Option<f64>,
    pub recall_at_operating: Option<f64>,
}

/// Matches one category's detections at `threshold`: per detection in descending score (ties:
/// frame order, then detection order) `Some(true)` true positive, `Some(false)` false positive,
/// `None` ignored; and the number of ground-truth instances that count.
fn match_category(
    frames: &[FrameOverlap],
    category: Category,
    threshold: f32,
    min_area_px: u32,
) -> (Vec<(f32, Option<bool>)>, usize) {
    let mut order: Vec<(usize, usize)> = Vec::new();
    let mut counted = 0;
    for (f, frame) in frames.iter().enumerate() {
        counted += frame
            .truth
            .iter()
            .filter(|t| t.category == category && t.area_px >= min_area_px)
            .count();
        for (d, det) in frame.detections.iter().enumerate() {
            if det.category == category {
                order.push((f, d));
            }
        }
    }
    order.sort_by(|a, b| {
        let (sa, sb) = (
            frames[a.0].detections[a.1].score,
            frames[b.0].detections[b.1].score,
        );
        sb.total_cmp(&sa).then(a.cmp(b))
    });
    let mut taken: Vec<Vec<bool>> = frames.iter().map(|f| vec![false; f.truth.len()]).collect();
    let mut out = Vec::with_capacity(order.len());
    for (f, d) in order {
        let frame = &frames[f];
        let mut best: Option<(usize, f32, bool)> = None;
        for (g, t) in frame.truth.iter().enumerate() {
            if t.category != category || taken[f][g] {
                continue;
            }
            let iou = frame.iou(g, d);
            if iou < threshold {
                continue;
            }
            let ignored = t.area_px < min_area_px;
            // A counted instance beats an ignored one; then the higher IoU.
            let better = match best {
                None => true,
                Some((_, b_iou, b_ignored)) => {
                    (b_ignored && !ignored) || (b_ignored == ignored && iou > b_iou)
                }
            };
            if better {
                best = Some((g, iou, ignored));
            }
        }
        let det = &frame.detections[d];
        let outcome = match best {
            Some((g, _, ignored)) => {
                taken[f][g] = true;
                (!ignored).then_some(true)
            }
            None => (det.area_px >= min_area_px).then_some(false),
        };
        out.push((det.score, outcome));
    }
    (out, counted)
}

/// COCO's 101-point interpolated AP from matched detections in descending score.
fn average_precision(matched: &[(f32, Option<bool>)], counted: usize) -> Option<f64> {
    if counted == 0 {
        return None;
    }
    let (mut tp, mut fp) = (0usize, 0usize);
    let mut curve: Vec<(f64, f64)> = Vec::new();
    for &(_, m) in matched {
        match m {
            Some(true) => tp += 1,
            Some(false) => fp += 1,
            None => continue,
        }
        curve.push((tp as f64 / counted as f64, tp as f64 / (tp + fp) as f64));
    }
    for k in (0..curve.len().saturating_sub(1)).rev() {
        curve[k].1 = curve[k].1.max(curve[k + 1].1);
    }
    let sum: f64 = (0..=100)
        .map(|r| {
            let r = r as f64 / 100.0;
            curve
                .iter()
                .find(|(recall, _)| *recall >= r - 1e-12)
                .map_or(0.0, |c| c.1)
        })
        .sum();
    Some(sum / 101.0)
}

/// Per goal category: COCO-style mask AP over `frames`, and precision / recall at IoU 0.5 of the
/// detections scoring `operating_score` or more.
pub fn mask_ap(frames: &[FrameOverlap], min_area_px: u32, operating_score: f32) -> Vec<CategoryAp> {
    Category::ALL
        .into_iter()
        .map(|category| {
            let aps: Vec<Option<f64>> = IOU_THRESHOLDS
                .iter()
                .map(|&t| {
                    let (m, n) = match_category(frames, category, t, min_area_px);
                    average_precision(&m, n)
                })
                .collect();
            let (m, counted) = match_category(frames, category, 0.5, min_area_px);
            let at_op: Vec<bool> = m
                .iter()
                .filter(|(s, _)| *s >= operating_score)
                .filter_map(|(_, o)| *o)
                .collect();
            let tp = at_op.iter().filter(|&&t| t).count();
            CategoryAp {
                category,
                truth: counted,
                detections: m.iter().filter(|(_, o)| o.is_some()).count(),
                ap50: aps[0],
                ap75: aps[5],
                ap: aps
                    .iter()
                    .copied()
                    .collect::<Option<Vec<f64>>>()
                    .map(|v| v.iter().sum::<f64>() / v.len() as f64),
                precision_at_operating: (!at_op.is_empty()).then(|| tp as f64 / at_op.len() as f64),
                recall_at_operating: (counted > 0).then(|| tp as f64 / counted as f64),
            }
        })
        .collect()
}

/// One frame of a dataset's `index.jsonl` (the fields read here).
#[derive(Clone, Debug, Deserialize)]
pub struct DatasetFrame {
    pub image: PathBuf,
    pub semantic: PathBuf,
    pub instance: PathBuf,
    #[serde(default)]
    pub scene: String,
    /// The goal-category instances in view (`depth_m`: their mean depth, for the noise fit;
    /// `None`: a dataset without the field).
    #[serde(default)]
    pub instances: Option<Vec<DatasetInstance>>,
}

/// One instance of a [`DatasetFrame`] (the fields read here).
#[derive(Clone, Debug, Deserialize)]
pub struct DatasetInstance {
    pub id: u32,
    #[serde(default)]
    pub depth_m: Option<f32>,
}

/// One goal image of a dataset's `goals.jsonl`.
#[derive(Clone, Debug, Deserialize)]
pub struct DatasetGoal {
    pub image: PathBuf,
    /// The episode's goal category (our names or Habitat's).
    pub category: String,
    #[serde(default)]
    pub scene: String,
}

/// What [`evaluate`] measures.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SegEvaluation {
    pub format: String,
    pub data: String,
    pub model: String,
    pub frames: usize,
    pub min_area_px: u32,
    /// The score threshold of the detections AP ranks (COCO keeps all; 0.05 here).
    pub ap_score_threshold: f32,
    /// The segmenter's own score threshold, the agent's operating point.
    pub operating_score: f32,
    pub categories: Vec<CategoryAp>,
    /// Means over the categories that have ground truth.
    pub mean_ap50: Option<f64>,
    pub mean_ap: Option<f64>,
    /// `Segmenter::instances` per frame (the model and its post-processing), ms.
    pub ms_per_frame_median: f64,
    pub ms_per_frame_p90: f64,
    pub goals: usize,
    /// The goal images classified as their episode's category.
    pub goal_accuracy: Option<f64>,
    /// ... for which no segment qualified (the agent then searches every category).
    pub goal_unclassified: usize,
    /// Per true category: (images, right, unclassified).
    pub goal_by_category: BTreeMap<String, [usize; 3]>,
    /// `noisy-semantic`'s error model fitted to this segmenter's errors at its operating
    /// point (`None`: the dataset has no instance depths).
    #[serde(default)]
    pub noise_fit: Option<NoiseFit>,
    /// NaN or infinite values among the model's scores (or class probabilities), over all
    /// frames, and the frames with any: they count as no detection, so a model that outputs
    /// NaN scores AP 0; the report warns.
    #[serde(default)]
    pub non_finite_outputs: usize,
    #[serde(default)]
    pub frames_with_non_finite_outputs: usize,
}

pub const EVALUATION_FORMAT: &str = "ieve-seg-evaluation/1";

fn read_rgb(path: &Path) -> Result<(u32, u32, Vec<u8>)> {
    let img = image::open(path)
        .with_context(|| format!("{}: cannot read the image", path.display()))?
        .into_rgb8();
    Ok((img.width(), img.height(), img.into_raw()))
}

fn read_ids(path: &Path, width: u32, height: u32) -> Result<Vec<u32>> {
    let img =
        image::open(path).with_context(|| format!("{}: cannot read the image", path.display()))?;
    if (img.width(), img.height()) != (width, height) {
        bail!(
            "{}: {}x{}, its frame is {width}x{height}",
            path.display(),
            img.width(),
            img.height()
        );
    }
    // Raw values: a conversion between bit depths would rescale them.
    match img {
        image::DynamicImage::ImageLuma8(g) => Ok(g.into_raw().into_iter().map(u32::from).collect()),
        image::DynamicImage::ImageLuma16(g) => {
            Ok(g.into_raw().into_iter().map(u32::from).collect())
        }
        other => bail!(
            "{}: {:?}, expected an 8- or 16-bit grey image of ids",
            path.display(),
            other.color()
        ),
    }
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// Evaluates `segmenter` (its spec's score threshold is the operating point; AP ranks every
/// detection down to 0.05, for which `ap_segmenter` is the same model with that threshold)
/// on the dataset `data`, at most `limit` frames.
#[expect(
    clippy::too_many_lines,
    reason = "the evaluation's steps (mask overlaps and timings per frame, AP, the noise fit's observations, the goal images' classification) read in order"
)]
pub fn evaluate(
    data: &Path,
    segmenter: Arc<Segmenter>,
    ap_segmenter: &Segmenter,
    operating_score: f32,
    min_area_px: u32,
    limit: Option<usize>,
    classify: &ClassifySpec,
) -> Result<SegEvaluation> {
    let frames: Vec<DatasetFrame> = ieve_io::jsonl::read_strict(&data.join("index.jsonl"))?;
    let frames = &frames[..limit.unwrap_or(usize::MAX).min(frames.len())];
    if frames.is_empty() {
        bail!("{}: no frames", data.join("index.jsonl").display());
    }
    let mut overlaps = Vec::with_capacity(frames.len());
    let (mut observations, mut false_positives) = (Vec::new(), Vec::new());
    let fp_min_area_px = NoiseSpec::default().false_positive_min_area_px;
    let mut times = Vec::with_capacity(frames.len());
    // (values, frames)
    let mut non_finite = (0usize, 0usize);
    for f in frames {
        let (w, h, rgb) = read_rgb(&data.join(&f.image))?;
        let sem = read_ids(&data.join(&f.semantic), w, h)?;
        let inst = read_ids(&data.join(&f.instance), w, h)?;
        let start = Instant::now();
        let det = ap_segmenter
            .instances(w, h, &rgb)
            .with_context(|| format!("{}", data.join(&f.image).display()))?;
        times.push(start.elapsed().as_secs_f64() * 1e3);
        non_finite.0 += det.non_finite_outputs;
        non_finite.1 += (det.non_finite_outputs > 0) as usize;
        let truth_category = |i: usize| {
            let s = sem[i] as usize;
            (1..=Category::ALL.len())
                .contains(&s)
                .then(|| Category::ALL[s - 1])
        };
        let overlap = FrameOverlap::from_ids(
            &inst,
            truth_category,
            &det.ids,
            &det.categories,
            &det.scores,
        );
        // Frames with the instances listed (none in view included) count for the noise fit.
        if let Some(instances) = &f.instances {
            let depths: BTreeMap<u32, f32> = instances
                .iter()
                .filter_map(|i| Some((i.id, i.depth_m?)))
                .collect();
            let (obs, fp) =
                overlap.noise_observations(operating_score, min_area_px, fp_min_area_px, &depths);
            observations.extend(obs);
            false_positives.push(fp);
        }
        overlaps.push(overlap);
    }
    times.sort_by(f64::total_cmp);
    let categories = mask_ap(&overlaps, min_area_px, operating_score);
    let mean = |f: fn(&CategoryAp) -> Option<f64>| {
        let v: Vec<f64> = categories.iter().filter_map(f).collect();
        (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
    };

    let goals_file = data.join("goals.jsonl");
    let goals: Vec<DatasetGoal> = if goals_file.is_file() {
        ieve_io::jsonl::read_strict(&goals_file)?
    } else {
        Vec::new()
    };
    let perception = Perception::new(
        PerceptionKind::Onnx,
        NoiseSpec::default(),
        None,
        None,
        Some(segmenter),
        0,
    )?;
    let (mut right, mut unclassified) = (0, 0);
    let mut by_category: BTreeMap<String, [usize; 3]> = BTreeMap::new();
    for g in &goals {
        let truth: Category = g.category.parse().map_err(|e: String| {
            anyhow::anyhow!("{}: field category: {e}", goals_file.display())
        })?;
        let (w, h, rgb) = read_rgb(&data.join(&g.image))?;
        let depth = vec![1.0f32; (w * h) as usize];
        let seg = perception
            .segment(w, h, Some(&rgb), None, &depth, u64::MAX)
            .with_context(|| format!("{}", data.join(&g.image).display()))?;
        let entry = by_category.entry(truth.name().to_string()).or_default();
        entry[0] += 1;
        match classify_goal(&seg, classify) {
            Some(c) if c == truth => {
                right += 1;
                entry[1] += 1;
            }
            Some(_) => {}
            None => {
                unclassified += 1;
                entry[2] += 1;
            }
        }
    }
    Ok(SegEvaluation {
        format: EVALUATION_FORMAT.into(),
        data: data.display().to_string(),
        model: String::new(),
        frames: frames.len(),
        min_area_px,
        ap_score_threshold: 0.05,
        operating_score,
        mean_ap50: mean(|c| c.ap50),
        mean_ap: mean(|c| c.ap),
        categories,
        ms_per_frame_median: quantile(&times, 0.5),
        ms_per_frame_p90: quantile(&times, 0.9),
        goals: goals.len(),
        goal_accuracy: (!goals.is_empty()).then(|| right as f64 / goals.len() as f64),
        goal_unclassified: unclassified,
        goal_by_category: by_category,
        noise_fit: noise_fit::fit(&observations, &false_positives),
        non_finite_outputs: non_finite.0,
        frames_with_non_finite_outputs: non_finite.1,
    })
}

/// The evaluation as a Markdown table.
pub fn report_md(e: &SegEvaluation) -> String {
    let f = |v: Option<f64>| v.map_or("—".into(), |v| format!("{v:.3}"));
    let warning = if e.non_finite_outputs > 0 {
        format!(
            "**Warning:** the model output {} NaN or infinite scores in {} of the {} frames; \
             they count as no detection, so these figures measure a broken output, not the \
             model.\n\n",
            e.non_finite_outputs, e.frames_with_non_finite_outputs, e.frames
        )
    } else {
        String::new()
    };
    let mut s = format!(
        "# Segmenter on `{}`\n\n{warning}Model `{}`, {} frames. Mask AP COCO-style (IoU 0.50:0.95, 101 \
         recall points), ground truth under {} px ignored, detections ranked down to score {}; \
         precision / recall at IoU 0.5 of the detections the agent keeps (score ≥ {}).\n\n\
         | category | instances | detections | AP50 | AP75 | AP | precision | recall |\n\
         |---|---:|---:|---:|---:|---:|---:|---:|\n",
        e.data, e.model, e.frames, e.min_area_px, e.ap_score_threshold, e.operating_score
    );
    for c in &e.categories {
        s += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} |\n",
            c.category,
            c.truth,
            c.detections,
            f(c.ap50),
            f(c.ap75),
            f(c.ap),
            f(c.precision_at_operating),
            f(c.recall_at_operating)
        );
    }
    s += &format!(
        "| **mean** | | | **{}** | | **{}** | | |\n\nTime per frame (`Segmenter::instances`: \
         model and instances): median {:.1} ms, p90 {:.1} ms.\n\n",
        f(e.mean_ap50),
        f(e.mean_ap),
        e.ms_per_frame_median,
        e.ms_per_frame_p90
    );
    if e.goals > 0 {
        s += &format!(
            "Goal images classified (the agent's rule, `classify_goal`): {} right of {} ({}), \
             {} unclassified.\n\n| category | images | right | unclassified |\n|---|---:|---:|---:|\n",
            e.goal_by_category.values().map(|v| v[1]).sum::<usize>(),
            e.goals,
            f(e.goal_accuracy),
            e.goal_unclassified
        );
        for (c, v) in &e.goal_by_category {
            s += &format!("| {c} | {} | {} | {} |\n", v[0], v[1], v[2]);
        }
    }
    if let Some(n) = &e.noise_fit {
        let d = NoiseSpec::default();
        s += &format!(
            "\n## `noisy-semantic` fitted to these errors (`noise.json`)\n\n{} instances, {} \
             missed; mean log-likelihood of the misses {:.3} fitted, {:.3} at the hand-set \
             defaults.\n\n| parameter | fitted | hand-set default |\n|---|---:|---:|\n\
             | miss_base | {:.3} | {:.3} |\n| miss_per_m | {:.3} | {:.3} |\n\
             | miss_area_exponent | {:.3} | {:.3} |\n| confusion_chair_couch | {:.3} ({} of {}) \
             | {:.3} |\n| false_positive_rate | {:.3} ({} of {} frames) | {:.3} |\n\n\
             Not in the model: {} found with another wrong category, {} false positives in all \
             (of {} px or more).\n\n| area, px | instances | missed | fitted |\n\
             |---|---:|---:|---:|\n",
            n.instances,
            n.missed,
            n.log_likelihood_fitted,
            n.log_likelihood_default,
            n.spec.miss_base,
            d.miss_base,
            n.spec.miss_per_m,
            d.miss_per_m,
            n.spec.miss_area_exponent,
            d.miss_area_exponent,
            n.spec.confusion_chair_couch,
            n.chair_couch_swapped,
            n.chairs_and_couches_found,
            d.confusion_chair_couch,
            n.spec.false_positive_rate,
            n.frames_with_false_positive,
            n.frames,
            d.false_positive_rate,
            n.other_wrong_category,
            n.false_positives,
            n.spec.false_positive_min_area_px,
        );
        for b in &n.miss_by_area {
            s += &format!(
                "| {}–{} | {} | {:.3} | {:.3} |\n",
                b.area_px_min, b.area_px_max, b.instances, b.observed, b.fitted
            );
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 39: a segmentation model that outputs NaN scores scored AP 0 without a warning.
    #[test]
    fn nan_scores_are_counted_and_the_report_warns() {
        let mut e = SegEvaluation {
            format: EVALUATION_FORMAT.into(),
            data: "data".into(),
            model: "nan.onnx".into(),
            frames: 4,
            min_area_px: 100,
            ap_score_threshold: 0.05,
            operating_score: 0.5,
            categories: Vec::new(),
            mean_ap50: None,
            mean_ap: None,
            ms_per_frame_median: 1.0,
            ms_per_frame_p90: 1.0,
            goals: 0,
            goal_accuracy: None,
            goal_unclassified: 0,
            goal_by_category: BTreeMap::new(),
            noise_fit: None,
            non_finite_outputs: 0,
            frames_with_non_finite_outputs: 0,
        };
        assert!(!report_md(&e).contains("Warning"));
        (e.non_finite_outputs, e.frames_with_non_finite_outputs) = (12, 3);
        let md = report_md(&e);
        assert!(
            md.contains(
                "**Warning:** the model output 12 NaN or infinite scores in 3 of the 4 frames"
            ),
            "{md}"
        );
    }

    fn inst(category: Category, area_px: u32, score: f32) -> Instance {
        Instance {
            id: 0,
            category,
            area_px,
            score,
        }
    }

    #[test]
    fn a_perfect_detector_scores_one_and_a_blind_one_zero() {
        let frame = FrameOverlap {
            truth: vec![inst(Category::Chair, 100, 1.0)],
            detections: vec![inst(Category::Chair, 100, 0.9)],
            inter: vec![vec![100]],
        };
        let ap = mask_ap(std::slice::from_ref(&frame), 10, 0.5);
        assert_eq!(ap[0].ap, Some(1.0));
        assert_eq!(ap[0].ap50, Some(1.0));
        assert_eq!(ap[0].recall_at_operating, Some(1.0));
        // Categories without ground truth have no AP.
        assert!(ap[1..].iter().all(|c| c.ap.is_none() && c.truth == 0));
        let blind = FrameOverlap {
            detections: vec![],
            inter: vec![vec![]],
            ..frame
        };
        assert_eq!(mask_ap(&[blind], 10, 0.5)[0].ap, Some(0.0));
    }

    #[test]
    fn iou_thresholds_and_ranking_shape_the_ap() {
        // IoU 60/(100+100-60) = 0.43 fails 0.5; 80/(100+100-80) = 0.67 passes 0.5..0.65.
        let half = FrameOverlap {
            truth: vec![inst(Category::Tv, 100, 1.0)],
            detections: vec![inst(Category::Tv, 100, 0.8)],
            inter: vec![vec![80]],
        };
        let ap = &mask_ap(&[half], 10, 0.5)[5];
        assert_eq!(ap.ap50, Some(1.0));
        assert_eq!(ap.ap75, Some(0.0));
        assert!((ap.ap.unwrap() - 0.4).abs() < 1e-12, "{:?}", ap.ap);

        // Two frames: a false positive outranks the true one, so precision at full recall is
        // 1/2, and the 101-point AP is 0.5.
        let fp = FrameOverlap {
            truth: vec![],
            detections: vec![inst(Category::Tv, 100, 0.9)],
            inter: vec![],
        };
        let tp = FrameOverlap {
            truth: vec![inst(Category::Tv, 100, 1.0)],
            detections: vec![inst(Category::Tv, 100, 0.3)],
            inter: vec![vec![100]],
        };
        let ap = &mask_ap(&[fp.clone(), tp.clone()], 10, 0.5)[5];
        assert!((ap.ap50.unwrap() - 0.5).abs() < 1e-12);
        // At the operating score 0.5 only the false positive is kept.
        assert_eq!(ap.precision_at_operating, Some(0.0));
        assert_eq!(ap.recall_at_operating, Some(0.0));
        // Ranked the other way round the AP is 1.
        let swapped = FrameOverlap {
            detections: vec![inst(Category::Tv, 100, 0.1)],
            ..fp
        };
        assert_eq!(mask_ap(&[swapped, tp], 10, 0.5)[5].ap50, Some(1.0));
    }

    #[test]
    fn small_instances_are_ignored_not_missed() {
        // A 5-pixel ground truth and a 6-pixel unmatched detection, under min_area 10: neither
        // counts; the large instance is found.
        let frame = FrameOverlap {
            truth: vec![
                inst(Category::Plant, 5, 1.0),
                inst(Category::Plant, 50, 1.0),
            ],
            detections: vec![
                inst(Category::Plant, 6, 0.9),
                inst(Category::Plant, 50, 0.8),
            ],
            inter: vec![vec![0, 0], vec![0, 50]],
        };
        let ap = &mask_ap(std::slice::from_ref(&frame), 10, 0.5)[2];
        assert_eq!((ap.truth, ap.detections, ap.ap50), (1, 1, Some(1.0)));
        // With no minimum they are a miss and a false positive.
        let ap = &mask_ap(&[frame], 0, 0.5)[2];
        assert_eq!((ap.truth, ap.detections), (2, 2));
        assert!(ap.ap50.unwrap() < 0.5);
    }

    #[test]
    fn noise_observations_read_the_kept_detections_at_iou_half() {
        // Truth: a chair (id 5) that a kept couch covers at IoU 0.8, a plant (id 6) only a
        // low-score plant covers, a bed (id 7) without a depth. Detections: the couch, the
        // low-score plant, a kept 2,000-pixel tv on nothing.
        let mut truth = vec![
            inst(Category::Chair, 1000, 1.0),
            inst(Category::Plant, 500, 1.0),
            inst(Category::Bed, 800, 1.0),
        ];
        for (t, id) in truth.iter_mut().zip([5, 6, 7]) {
            t.id = id;
        }
        let frame = FrameOverlap {
            truth,
            detections: vec![
                inst(Category::Couch, 1000, 0.9),
                inst(Category::Plant, 500, 0.3),
                inst(Category::Tv, 2000, 0.9),
            ],
            inter: vec![vec![900, 0, 0], vec![0, 500, 0], vec![0, 0, 0]],
        };
        let depth = BTreeMap::from([(5, 2.0), (6, 3.5)]);
        let (obs, fp) = frame.noise_observations(0.5, 100, 1500, &depth);
        assert_eq!(fp, 1);
        assert_eq!(
            obs,
            vec![
                Observation {
                    category: Category::Chair,
                    area_px: 1000,
                    depth_m: 2.0,
                    found_as: Some(Category::Couch),
                },
                Observation {
                    category: Category::Plant,
                    area_px: 500,
                    depth_m: 3.5,
                    found_as: None,
                },
            ]
        );
        // At a lower operating point the plant is found, and a larger minimum leaves no
        // false positive.
        let (obs, fp) = frame.noise_observations(0.2, 100, 2500, &depth);
        assert_eq!((obs[1].found_as, fp), (Some(Category::Plant), 0));
    }

    #[test]
    fn overlaps_come_from_the_id_images() {
        // 2×3 pixels: truth ids [1 1 0 / 2 2 0] (1 a chair, 2 not a goal category),
        // detections [1 0 0 / 1 1 2] (1 chair, 2 tv).
        let truth = [1, 1, 0, 2, 2, 0];
        let cat = |i: usize| (truth[i] == 1).then_some(Category::Chair);
        let det = [1, 0, 0, 1, 1, 2];
        let o = FrameOverlap::from_ids(
            &truth,
            cat,
            &det,
            &[None, Some(Category::Chair), Some(Category::Tv)],
            &[0.0, 0.9, 0.7],
        );
        let with_id = |id, i: Instance| Instance { id, ..i };
        assert_eq!(o.truth, vec![with_id(1, inst(Category::Chair, 2, 1.0))]);
        assert_eq!(
            o.detections,
            vec![
                with_id(1, inst(Category::Chair, 3, 0.9)),
                with_id(2, inst(Category::Tv, 1, 0.7))
            ]
        );
        assert_eq!(o.inter, vec![vec![1, 0]]);
        assert!((o.iou(0, 0) - 0.25).abs() < 1e-6);
    }
}
