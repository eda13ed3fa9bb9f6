//! The `onnx` perception backend's model: a user's instance-segmentation network, run through
//! [`crate::onnx`], with a class map from its labels to our goal categories.
//!
//! Contract (torchvision Mask R-CNN's export convention):
//! - input `input_name`: float32 `[1, 3, H, W]`, RGB at the frame's size, each channel
//!   `(v / 255 − mean[c]) / std[c]` (defaults: RGB in [0, 1]);
//! - outputs `labels_output` `[N]` (int64 or float), `scores_output` `[N]` float32 and
//!   `masks_output` `[N, 1, H, W]` or `[N, H, W]` float32 probabilities at the input size. A mask
//!   of another size than the frame, or shapes that disagree on N, is an error naming the model
//!   file and the output.
//!
//! Detections scoring below `score_threshold`, or whose label the class map does not name, are
//! dropped; each pixel goes to the highest-scoring remaining mask above `mask_threshold` (ties:
//! the earlier detection); masks left without pixels are dropped.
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
    #[serde(default = "names::labels")]
    pub labels_output: String,
    #[serde(default = "names::scores")]
    pub scores_output: String,
    #[serde(default = "names::masks")]
    pub masks_output: String,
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
            labels_output: names::labels(),
            scores_output: names::scores(),
            masks_output: names::masks(),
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
        for (name, v) in [
            ("input_name", &self.input_name),
            ("labels_output", &self.labels_output),
            ("scores_output", &self.scores_output),
            ("masks_output", &self.masks_output),
        ] {
            if v.is_empty() {
                return Err(format!("{name}: empty"));
            }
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
    let text = std::fs::read_to_string(path).map_err(|e| bad(format!("class map: {e}")))?;
    let file: ClassMapFile =
        serde_json::from_str(&text).map_err(|e| bad(format!("class map: {e}")))?;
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
        model.check_names(
            &[spec.input_name.as_str()],
            &[
                spec.labels_output.as_str(),
                spec.scores_output.as_str(),
                spec.masks_output.as_str(),
            ],
        )?;
        Ok(Segmenter {
            spec: spec.clone(),
            classes,
            model,
        })
    }

    /// Segments an RGB8 frame (`width`×`height`, rows top to bottom): per pixel the id of its
    /// detection (0: none; ids count the kept detections from 1, highest score first), and
    /// id → category.
    pub fn instances(
        &self,
        width: u32,
        height: u32,
        rgb: &[u8],
    ) -> Result<(Vec<u32>, Vec<Option<Category>>), OnnxError> {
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
            &[
                s.labels_output.as_str(),
                s.scores_output.as_str(),
                s.masks_output.as_str(),
            ],
        )?;
        let (mask_shape, masks) = out.pop().expect("three outputs");
        let (score_shape, scores) = out.pop().expect("three outputs");
        let (label_shape, labels) = out.pop().expect("three outputs");
        let bad = |output: &str, message: String| OnnxError::BadOutput {
            model: s.model.display().to_string(),
            output: output.into(),
            message,
        };
        let n = scores.len();
        if score_shape != [n] {
            return Err(bad(
                &s.scores_output,
                format!("shape {score_shape:?}, expected [N]"),
            ));
        }
        if label_shape != [n] {
            return Err(bad(
                &s.labels_output,
                format!("shape {label_shape:?}, expected [{n}] (one label per score)"),
            ));
        }
        if mask_shape != [n, 1, h, w] && mask_shape != [n, h, w] {
            return Err(bad(
                &s.masks_output,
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
        let table = std::iter::once(None)
            .chain(kept.iter().map(|&(_, c)| Some(c)))
            .collect();
        Ok((ids, table))
    }
}
