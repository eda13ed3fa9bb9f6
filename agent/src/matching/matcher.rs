//! The matcher: a feature extractor (DISK or XFeat) and its LightGlue, both as ONNX models.

use super::glue::Glue;
use super::image_prep::{input_size, to_chw};
use super::{Features, MatcherKind, MatcherSpec, Matches};
use crate::onnx::{Loader, Model, OnnxError, models_dir};

/// Extracts features and matches them (see the module docs). `Send + Sync`: each model runs one
/// call at a time.
pub struct Matcher {
    spec: MatcherSpec,
    extractor: Model,
    glue: Glue,
}

impl std::fmt::Debug for Matcher {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Matcher").field("spec", &self.spec).finish()
    }
}

struct Variant {
    extractor: &'static str,
    multiple: u32,
    glue: &'static str,
    layers: usize,
    dim: usize,
    heads: usize,
    /// Most keypoints the exported extractor returns.
    max_keypoints: u32,
}

fn variant(kind: MatcherKind) -> Variant {
    match kind {
        MatcherKind::DiskLightglue => Variant {
            extractor: "disk.onnx",
            multiple: 16,
            glue: "lightglue",
            layers: 9,
            dim: 256,
            heads: 4,
            max_keypoints: 2048,
        },
        MatcherKind::XfeatLighterglue => Variant {
            extractor: "xfeat.onnx",
            multiple: 32,
            glue: "lighterglue",
            layers: 6,
            dim: 96,
            heads: 1,
            max_keypoints: 4096,
        },
    }
}

/// Most keypoints the exported extractor of `kind` returns.
pub(super) fn max_keypoints(kind: MatcherKind) -> u32 {
    variant(kind).max_keypoints
}

/// The size multiple of `kind`'s extractor input.
pub(super) fn size_multiple(kind: MatcherKind) -> u32 {
    variant(kind).multiple
}

impl Matcher {
    /// Loads the models of `spec.kind`; fails with the setup command when they are missing.
    pub fn new(spec: &MatcherSpec) -> Result<Matcher, OnnxError> {
        let v = variant(spec.kind);
        let dir = models_dir(spec.models_dir.as_deref());
        // An engine that exists nowhere (ONNX Runtime bf16) is refused on every CPU, before the
        // fallback of a CPU without bf16 could turn it into a valid one.
        spec.engine().validate().map_err(OnnxError::BadEngine)?;
        // The bounds of every other field.
        spec.validate().map_err(OnnxError::BadInput)?;
        let (mut engine, fell_back) = spec.engine().for_this_cpu();
        // Falling back from the kind's own default is the plan on such a CPU, not a surprise.
        let default = spec.engine() == MatcherSpec::for_kind(spec.kind).engine();
        match &fell_back {
            Some(why) if default => tracing::info!(
                "matcher {}: {why}; running {} {}",
                spec.kind,
                engine.runtime,
                engine.precision
            ),
            Some(why) => tracing::warn!(
                "matcher {}: {why}; running {} {}",
                spec.kind,
                engine.runtime,
                engine.precision
            ),
            None => tracing::info!(
                "matcher {}: {} {} ({} threads; CPU with AMX bf16: {})",
                spec.kind,
                engine.runtime,
                engine.precision,
                engine.threads,
                crate::openvino::cpu_has_amx_bf16()
            ),
        }
        // The default's OpenVINO missing (a models folder made without it): the next fastest
        // path, ONNX Runtime f32. Asked for by name, it stays an error.
        let mut loader = match Loader::new(&dir, engine) {
            Err(OnnxError::MissingOpenvino { path }) if default => {
                tracing::warn!(
                    "matcher {}: OpenVINO not found at {path} (run {}); running onnxruntime f32",
                    spec.kind,
                    crate::onnx::SETUP_COMMAND
                );
                engine = crate::onnx::Engine::onnxruntime(engine.threads);
                Loader::new(&dir, engine)?
            }
            loaded => loaded?,
        };
        let extractor = loader.load(&dir.join(v.extractor))?;
        let glue = Glue::load(&mut loader, &dir, v.glue, v.layers, v.dim, v.heads)?;
        Ok(Matcher {
            // the engine that runs, which the spec shows (records name it)
            spec: MatcherSpec {
                runtime: engine.runtime,
                precision: engine.precision,
                ..spec.clone()
            },
            extractor,
            glue,
        })
    }

    /// The settings, with the runtime and precision that run (see
    /// [`crate::onnx::Engine::for_this_cpu`]).
    pub fn spec(&self) -> &MatcherSpec {
        &self.spec
    }

    /// Keypoints and descriptors of an RGB8 image (`width`×`height`, rows top to bottom).
    pub fn extract(&self, rgb: &[u8], width: u32, height: u32) -> Result<Features, OnnxError> {
        let v = variant(self.spec.kind);
        let (iw, ih) = input_size(width, height, self.spec.input_scale, v.multiple)?;
        // The exported extractor keeps its strongest `v.max_keypoints` positions (a TopK over
        // every input pixel), so a smaller input fails inside the runtime.
        if u64::from(iw) * u64::from(ih) < u64::from(v.max_keypoints) {
            return Err(OnnxError::BadInput(format!(
                "a {width}×{height} image at input_scale {} is a {iw}×{ih} input to {}, \
                 fewer than the {} positions it selects keypoints from: use a larger image \
                 or input_scale",
                self.spec.input_scale, v.extractor, v.max_keypoints
            )));
        }
        let image = to_chw(rgb, width, height, iw, ih)?;
        let mut out = self.extractor.run(
            vec![("image", vec![1, 3, ih as usize, iw as usize], image)],
            &["keypoints", "scores", "descriptors"],
        )?;
        let (dshape, desc) = out.pop().unwrap();
        let (_, scores) = out.pop().unwrap();
        let (_, kpts) = out.pop().unwrap();
        let dim = *dshape.last().unwrap_or(&0);
        let (sx, sy) = (iw as f32 / width as f32, ih as f32 / height as f32);
        let mut f = Features {
            image_size: [width, height],
            keypoints_px: Vec::new(),
            scores: Vec::new(),
            descriptors: Vec::new(),
            dim,
        };
        // The extractors return candidates strongest first; invalid ones score ≤ 0.
        for (k, &s) in scores.iter().enumerate() {
            if f.len() == self.spec.max_keypoints as usize {
                break;
            }
            if s.is_nan() || s <= 0.0 {
                continue;
            }
            let (x, y) = (kpts[2 * k], kpts[2 * k + 1]);
            let p = match self.spec.kind {
                // kornia: integer pixel centres, (p + 0.5) / scale − 0.5
                MatcherKind::DiskLightglue => [(x + 0.5) / sx - 0.5, (y + 0.5) / sy - 0.5],
                // XFeat: positions multiplied by the resize ratio
                MatcherKind::XfeatLighterglue => [x / sx, y / sy],
            };
            f.keypoints_px.push(p);
            f.scores.push(s);
            f.descriptors
                .extend_from_slice(&desc[k * dim..(k + 1) * dim]);
        }
        Ok(f)
    }

    /// Matches two feature sets of this matcher.
    pub fn match_features(&self, a: &Features, b: &Features) -> Result<Matches, OnnxError> {
        let v = variant(self.spec.kind);
        for f in [a, b] {
            if f.dim != v.dim_in() {
                return Err(OnnxError::BadInput(format!(
                    "features of dimension {} for {} (expected {})",
                    f.dim,
                    self.spec.kind,
                    v.dim_in()
                )));
            }
        }
        let s = &self.spec;
        self.glue.run(
            a,
            b,
            s.depth_confidence,
            s.width_confidence,
            s.filter_threshold,
        )
    }
}

impl Matcher {
    /// The matrix-product arithmetic of match `m` (LightGlue's layers and assignment), GFLOP;
    /// see [`super::glue::matmul_gflop`].
    pub fn matmul_gflop(&self, m: &Matches) -> f64 {
        super::glue::matmul_gflop(&m.points_per_layer, variant(self.spec.kind).dim)
    }
}

impl Variant {
    fn dim_in(&self) -> usize {
        match self.extractor {
            "disk.onnx" => 128,
            _ => 64,
        }
    }
}
