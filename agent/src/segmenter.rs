//! The `onnx` perception backend's model: a user's instance-segmentation network, run through
//! [`crate::onnx`], with a class map from its labels to our goal categories.
//!
//! Input `input_name`: float32 `[1, 3, H, W]`, RGB at the frame's size, each channel
//! `(v / 255 − mean[c]) / std[c]` (defaults: RGB in [0, 1]). Two kinds of outputs
//! ([`SegOutputs`]); shapes that disagree with the frame or with each other are an error naming
//! the model file and the output:
//! - `instances` (torchvision Mask R-CNN's export convention, the default): `labels` `[N]`
//!   (int64 or float), `scores` `[N]` float32 and `masks` `[N, 1, H, W]` or `[N, H, W]`
//!   float32 probabilities at the input size. Detections scoring below `score_threshold`, or
//!   whose label the class map does not name, are dropped; each pixel goes to the
//!   highest-scoring remaining mask above `mask_threshold` (ties: the earlier detection); masks
//!   left without pixels are dropped.
//! - `semantic` (a semantic segmenter, such as `python/train/seg_train.py`'s): `probs`
//!   `[1, C, H, W]` float32 class probabilities, the label of a class its channel index. A pixel
//!   takes its most probable class (ties: the lower index) if the class map names it and its
//!   probability exceeds `mask_threshold`; the instances are the 4-connected regions of one
//!   class, scored by their mean probability, dropped below `min_area_px` pixels or below
//!   `score_threshold`. Touching objects of one category are one instance.
//!
//! Either way, ids count the kept instances from 1, highest score first.
//!
//! The class map is a JSON file `{"format": "ieve-class-map/1", "classes": {"62": "chair",
//! "63": "couch"}}`: integer label → category name (`chair`, `couch`, `plant`, `bed`, `toilet`,
//! `tv`).
//!
//! The model is loaded once per run ([`Segmenter::load`] from an [`OnnxSegSpec`] and the runtime
//! library's folder; [`Segmenter::for_config`], in [`crate::config`], picks both out of an
//! [`crate::IeveConfig`]) and shared by every episode and thread (one call at a time). This
//! module reads only its own spec: it depends on [`crate::onnx`], not on the agent's config.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use ieve_scenes::Category;
use serde::{Deserialize, Serialize};

use crate::onnx::{Model, OnnxError};

pub const CLASS_MAP_FORMAT: &str = "ieve-class-map/1";

/// The `onnx` backend's model and how to read it (plain data; `model` and `class_map` are
/// required, the rest default to torchvision's Mask R-CNN export).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OnnxSegSpec {
    /// The ONNX file.
    pub model: PathBuf,
    /// The class map file (see the module docs).
    pub class_map: PathBuf,
    #[serde(default = "names::image")]
    pub input_name: String,
    /// What the model outputs, and the names of its tensors.
    #[serde(default)]
    pub outputs: SegOutputs,
    /// Detections scoring below this are dropped.
    #[serde(default = "names::half")]
    pub score_threshold: f32,
    /// A pixel belongs to a mask whose probability there exceeds this.
    #[serde(default = "names::half")]
    pub mask_threshold: f32,
    /// Per-channel input normalisation of RGB in [0, 1]: `(v − mean) / std`.
    #[serde(default)]
    pub mean: [f32; 3],
    #[serde(default = "names::ones")]
    pub std: [f32; 3],
    /// ONNX Runtime intra-op threads per call.
    #[serde(default = "names::threads")]
    pub threads: usize,
}

/// The kinds of segmentation outputs (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum SegOutputs {
    /// Per detection a label, a score and a mask (Mask R-CNN).
    Instances {
        #[serde(default = "names::labels")]
        labels: String,
        #[serde(default = "names::scores")]
        scores: String,
        #[serde(default = "names::masks")]
        masks: String,
    },
    /// Per pixel the probability of each class; instances are connected regions of a class.
    Semantic {
        #[serde(default = "names::probs")]
        probs: String,
        /// Regions of fewer pixels are dropped.
        #[serde(default = "names::min_area")]
        min_area_px: u32,
    },
}

impl Default for SegOutputs {
    fn default() -> SegOutputs {
        SegOutputs::Instances {
            labels: names::labels(),
            scores: names::scores(),
            masks: names::masks(),
        }
    }
}

impl SegOutputs {
    /// The output tensors' names, in the order the model is asked for them.
    fn names(&self) -> Vec<&str> {
        match self {
            SegOutputs::Instances {
                labels,
                scores,
                masks,
            } => vec![labels, scores, masks],
            SegOutputs::Semantic { probs, .. } => vec![probs],
        }
    }
}

mod names {
    pub fn image() -> String {
        "image".into()
    }
    pub fn labels() -> String {
        "labels".into()
    }
    pub fn scores() -> String {
        "scores".into()
    }
    pub fn masks() -> String {
        "masks".into()
    }
    pub fn probs() -> String {
        "probs".into()
    }
    pub fn min_area() -> u32 {
        100
    }
    pub fn half() -> f32 {
        0.5
    }
    pub fn ones() -> [f32; 3] {
        [1.0; 3]
    }
    pub fn threads() -> usize {
        2
    }
}

impl OnnxSegSpec {
    /// The defaults for `model` with `class_map`.
    pub fn new(model: PathBuf, class_map: PathBuf) -> OnnxSegSpec {
        OnnxSegSpec {
            model,
            class_map,
            input_name: names::image(),
            outputs: SegOutputs::default(),
            score_threshold: names::half(),
            mask_threshold: names::half(),
            mean: [0.0; 3],
            std: names::ones(),
            threads: names::threads(),
        }
    }

    /// Checks the values (not the files: [`Segmenter::load`] does); messages start with the
    /// field's name.
    pub fn validate(&self) -> Result<(), String> {
        for (name, p) in [("model", &self.model), ("class_map", &self.class_map)] {
            if p.as_os_str().is_empty() {
                return Err(format!("{name}: empty path"));
            }
        }
        if self.input_name.is_empty() {
            return Err("input_name: empty".into());
        }
        if self.outputs.names().iter().any(|n| n.is_empty()) {
            return Err(format!(
                "outputs: an empty tensor name in {:?}",
                self.outputs
            ));
        }
        for (name, v) in [
            ("score_threshold", self.score_threshold),
            ("mask_threshold", self.mask_threshold),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return Err(format!("{name}: {v} must lie in [0, 1]"));
            }
        }
        if !self.mean.iter().all(|m| m.is_finite()) {
            return Err(format!("mean: {:?} must be finite", self.mean));
        }
        if !self.std.iter().all(|s| s.is_finite() && *s > 0.0) {
            return Err(format!("std: {:?} must be finite and > 0", self.std));
        }
        if self.threads == 0 {
            return Err("threads: must be ≥ 1".into());
        }
        Ok(())
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ClassMapFile {
    format: String,
    classes: BTreeMap<String, String>,
}

/// Reads a class map (see the module docs); errors name the file and the key.
fn read_class_map(path: &Path) -> Result<BTreeMap<i64, Category>, OnnxError> {
    let bad = |message: String| OnnxError::File {
        path: path.display().to_string(),
        message,
    };
    // Errors name the field's path (`classes.3`), line and column.
    let file: ClassMapFile =
        ieve_io::json::read(path).map_err(|e| bad(format!("class map: {}", e.kind)))?;
    if file.format != CLASS_MAP_FORMAT {
        return Err(bad(format!(
            "field format: {:?}, expected {CLASS_MAP_FORMAT:?}",
            file.format
        )));
    }
    if file.classes.is_empty() {
        return Err(bad("field classes: maps no label".into()));
    }
    file.classes
        .iter()
        .map(|(key, name)| {
            let label = key
                .parse::<i64>()
                .map_err(|_| bad(format!("field classes: key {key:?} is not an integer label")))?;
            let category = Category::ALL
                .into_iter()
                .find(|c| c.name() == name)
                .ok_or_else(|| {
                    let known: Vec<_> = Category::ALL.iter().map(|c| c.name()).collect();
                    bad(format!(
                        "field classes: key {key:?}: unknown category {name:?} (expected one of: {})",
                        known.join(", ")
                    ))
                })?;
            Ok((label, category))
        })
        .collect()
}

/// A segmented frame: per pixel its instance id (0: none; ids count the kept instances from 1,
/// highest score first), per id its category and score (entry 0, no instance: `None` and 0).
#[derive(Clone, Debug, PartialEq)]
pub struct Detections {
    pub ids: Vec<u32>,
    pub categories: Vec<Option<Category>>,
    pub scores: Vec<f32>,
    /// The model's scores (or class probabilities) that were NaN or infinite: dropped, as
    /// below any threshold; an evaluation warns of them.
    pub non_finite_outputs: usize,
}

/// The loaded model and class map. `Send + Sync`: the model runs one call at a time.
pub struct Segmenter {
    spec: OnnxSegSpec,
    classes: BTreeMap<i64, Category>,
    model: Model,
}

impl std::fmt::Debug for Segmenter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Segmenter")
            .field("spec", &self.spec)
            .finish()
    }
}

impl Segmenter {
    /// Reads the class map and loads the model (the runtime library from `runtime_dir` unless
    /// `ORT_DYLIB_PATH` names it); checks that the model has the input and outputs named.
    pub fn load(spec: &OnnxSegSpec, runtime_dir: &Path) -> Result<Segmenter, OnnxError> {
        spec.validate()
            .map_err(|m| OnnxError::BadInput(format!("onnx.{m}")))?;
        let classes = read_class_map(&spec.class_map)?;
        if !spec.model.is_file() {
            return Err(OnnxError::File {
                path: spec.model.display().to_string(),
                message: "segmentation model not found".into(),
            });
        }
        let model = Model::load(runtime_dir, &spec.model, spec.threads)?;
        model.check_names(&[spec.input_name.as_str()], &spec.outputs.names())?;
        Ok(Segmenter {
            spec: spec.clone(),
            classes,
            model,
        })
    }

    /// The `semantic` outputs' instances (`probs`: `[1, C, h, w]`): the 4-connected regions
    /// of one class (see the module docs).
    fn regions(&self, w: usize, h: usize, probs: &[f32], min_area_px: u32) -> Detections {
        const NONE: u32 = u32::MAX;
        let plane = w * h;
        let classes = probs.len() / plane;
        let mut class = vec![NONE; plane];
        let mut conf = vec![0f32; plane];
        for i in 0..plane {
            let (mut best, mut p) = (0, probs[i]);
            for c in 1..classes {
                let q = probs[c * plane + i];
                if q > p {
                    (best, p) = (c, q);
                }
            }
            if p > self.spec.mask_threshold && self.classes.contains_key(&(best as i64)) {
                class[i] = best as u32;
                conf[i] = p;
            }
        }
        // (mean probability, first pixel, category, pixels) per region, in scan order.
        let mut regions: Vec<(f32, usize, Category, Vec<usize>)> = Vec::new();
        let mut seen = vec![false; plane];
        let mut stack = Vec::new();
        for start in 0..plane {
            let c = class[start];
            if c == NONE || seen[start] {
                continue;
            }
            seen[start] = true;
            stack.push(start);
            let (mut pixels, mut sum) = (Vec::new(), 0f64);
            while let Some(i) = stack.pop() {
                pixels.push(i);
                sum += conf[i] as f64;
                let (x, y) = (i % w, i / w);
                let neighbours = [
                    (x > 0).then(|| i - 1),
                    (x + 1 < w).then(|| i + 1),
                    (y > 0).then(|| i - w),
                    (y + 1 < h).then(|| i + w),
                ];
                for j in neighbours.into_iter().flatten() {
                    if !seen[j] && class[j] == c {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
            let score = (sum / pixels.len() as f64) as f32;
            if pixels.len() >= min_area_px as usize && score >= self.spec.score_threshold {
                regions.push((score, start, self.classes[&(c as i64)], pixels));
            }
        }
        regions.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let mut ids = vec![0u32; plane];
        for (rank, (_, _, _, pixels)) in regions.iter().enumerate() {
            for &i in pixels {
                ids[i] = rank as u32 + 1;
            }
        }
        Detections {
            ids,
            categories: std::iter::once(None)
                .chain(regions.iter().map(|r| Some(r.2)))
                .collect(),
            scores: std::iter::once(0.0)
                .chain(regions.iter().map(|r| r.0))
                .collect(),
            non_finite_outputs: probs.iter().filter(|p| !p.is_finite()).count(),
        }
    }

    /// Segments an RGB8 frame (`width`×`height`, rows top to bottom).
    pub fn instances(&self, width: u32, height: u32, rgb: &[u8]) -> Result<Detections, OnnxError> {
        let s = &self.spec;
        let (w, h) = (width as usize, height as usize);
        let plane = w * h;
        if rgb.len() != plane * 3 {
            return Err(OnnxError::BadInput(format!(
                "RGB buffer of {} bytes for a {w}x{h} image (expected {})",
                rgb.len(),
                plane * 3
            )));
        }
        let mut image = vec![0f32; 3 * plane];
        for (i, px) in rgb.chunks_exact(3).enumerate() {
            for c in 0..3 {
                image[c * plane + i] = (px[c] as f32 / 255.0 - s.mean[c]) / s.std[c];
            }
        }
        let mut out = self.model.run(
            vec![(s.input_name.as_str(), vec![1, 3, h, w], image)],
            &s.outputs.names(),
        )?;
        let bad = |output: &str, message: String| OnnxError::BadOutput {
            model: s.model.display().to_string(),
            output: output.into(),
            message,
        };
        let (labels_name, scores_name, masks_name) = match &s.outputs {
            SegOutputs::Instances {
                labels,
                scores,
                masks,
            } => (labels, scores, masks),
            SegOutputs::Semantic { probs, min_area_px } => {
                let (shape, p) = out.pop().expect("one output");
                let c = shape.get(1).copied().unwrap_or(0);
                if shape.len() != 4 || shape[0] != 1 || c < 2 || shape[2..] != [h, w] {
                    return Err(bad(
                        probs,
                        format!(
                            "shape {shape:?}, expected [1, C, {h}, {w}] with C ≥ 2 \
                             (class probabilities at the frame's size)"
                        ),
                    ));
                }
                return Ok(self.regions(w, h, &p, *min_area_px));
            }
        };
        let (mask_shape, masks) = out.pop().expect("three outputs");
        let (score_shape, scores) = out.pop().expect("three outputs");
        let (label_shape, labels) = out.pop().expect("three outputs");
        let n = scores.len();
        if score_shape != [n] {
            return Err(bad(
                scores_name,
                format!("shape {score_shape:?}, expected [N]"),
            ));
        }
        if label_shape != [n] {
            return Err(bad(
                labels_name,
                format!("shape {label_shape:?}, expected [{n}] (one label per score)"),
            ));
        }
        if mask_shape != [n, 1, h, w] && mask_shape != [n, h, w] {
            return Err(bad(
                masks_name,
                format!(
                    "shape {mask_shape:?}, expected [{n}, 1, {h}, {w}] or [{n}, {h}, {w}] \
                     (one mask per score at the frame's size)"
                ),
            ));
        }
        let mut kept: Vec<(usize, Category)> = (0..n)
            .filter(|&k| scores[k] >= s.score_threshold)
            .filter_map(|k| {
                let c = self.classes.get(&(labels[k].round() as i64))?;
                Some((k, *c))
            })
            .collect();
        kept.sort_by(|a, b| scores[b.0].total_cmp(&scores[a.0]));
        let mut ids = vec![0u32; plane];
        for (rank, &(k, _)) in kept.iter().enumerate() {
            let mask = &masks[k * plane..(k + 1) * plane];
            for (id, &p) in ids.iter_mut().zip(mask) {
                if *id == 0 && p > s.mask_threshold {
                    *id = rank as u32 + 1;
                }
            }
        }
        Ok(Detections {
            ids,
            categories: std::iter::once(None)
                .chain(kept.iter().map(|&(_, c)| Some(c)))
                .collect(),
            scores: std::iter::once(0.0)
                .chain(kept.iter().map(|&(k, _)| scores[k]))
                .collect(),
            non_finite_outputs: scores.iter().filter(|v| !v.is_finite()).count(),
        })
    }
}
