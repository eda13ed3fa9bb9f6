//! LightGlue's forward pass (Lindenberger et al. 2023) driven layer by layer: the transformer
//! layers, token confidences and assignment heads are separate ONNX models, and the adaptive
//! depth (early stop) and width (point pruning) decisions and the match filter run here, as in
//! `LightGlue._forward` of the reference implementation (pruning active at any point count, as
//! on CPU there).

use std::path::Path;

use super::{Features, Matches};
use crate::onnx::{Model, OnnxError};

pub(crate) struct Glue {
    encode: Model,
    layers: Vec<Model>,
    assign: Vec<Model>,
    dim: usize,
    head_dim: usize,
}

/// One image's state inside the loop.
struct Side {
    /// Original indices of the points still in play.
    ind: Vec<u32>,
    desc: Vec<f32>,
    /// `[2, 1, 1, n, head_dim]`: cosines then sines.
    enc: Vec<f32>,
}

impl Side {
    fn len(&self) -> usize {
        self.ind.len()
    }

    fn keep(&mut self, keep: &[bool], dim: usize, head_dim: usize) {
        let n = self.len();
        let mut ind = Vec::new();
        let mut desc = Vec::new();
        let mut enc = [Vec::new(), Vec::new()];
        for (i, &k) in keep.iter().enumerate() {
            if k {
                ind.push(self.ind[i]);
                desc.extend_from_slice(&self.desc[i * dim..(i + 1) * dim]);
                for (half, e) in enc.iter_mut().enumerate() {
                    let base = half * n * head_dim + i * head_dim;
                    e.extend_from_slice(&self.enc[base..base + head_dim]);
                }
            }
        }
        self.ind = ind;
        self.desc = desc;
        self.enc = enc.concat();
    }
}

/// LightGlue's confidence threshold of layer `i` of `n`.
fn confidence_threshold(i: usize, n: usize) -> f32 {
    (0.8 + 0.1 * (-4.0 * i as f64 / n as f64).exp()).clamp(0.0, 1.0) as f32
}

impl Glue {
    pub fn load(
        models: &Path,
        prefix: &str,
        layers: usize,
        dim: usize,
        heads: usize,
        threads: usize,
    ) -> Result<Glue, OnnxError> {
        let encode = Model::load(
            models,
            &models.join(format!("{prefix}_encode.onnx")),
            threads,
        )?;
        let mut l = Vec::new();
        let mut a = Vec::new();
        for i in 0..layers {
            l.push(Model::load(
                models,
                &models.join(format!("{prefix}_layer{i}.onnx")),
                threads,
            )?);
            a.push(Model::load(
                models,
                &models.join(format!("{prefix}_assign{i}.onnx")),
                threads,
            )?);
        }
        Ok(Glue {
            encode,
            layers: l,
            assign: a,
            dim,
            head_dim: dim / heads,
        })
    }

    fn encode(&self, f: &Features) -> Result<Side, OnnxError> {
        let n = f.len();
        let [w, h] = f.image_size;
        let (sx, sy) = (w as f32 / 2.0, h as f32 / 2.0);
        let scale = sx.max(sy);
        let kpts: Vec<f32> = f
            .keypoints_px
            .iter()
            .flat_map(|p| [(p[0] - sx) / scale, (p[1] - sy) / scale])
            .collect();
        let mut out = self.encode.run(
            vec![
                ("keypoints", vec![1, n, 2], kpts),
                ("descriptors", vec![1, n, f.dim], f.descriptors.clone()),
            ],
            &["desc", "encoding"],
        )?;
        let (_, enc) = out.pop().unwrap();
        let (_, desc) = out.pop().unwrap();
        Ok(Side {
            ind: (0..n as u32).collect(),
            desc,
            enc,
        })
    }

    /// Matches `f0` to `f1`: LightGlue with early stop at `depth_confidence` and pruning at
    /// `width_confidence` (≥ 1 or ≤ 0 disables either), pairs kept above `filter_threshold`.
    pub fn run(
        &self,
        f0: &Features,
        f1: &Features,
        depth_confidence: f32,
        width_confidence: f32,
        filter_threshold: f32,
    ) -> Result<Matches, OnnxError> {
        let (m, n) = (f0.len(), f1.len());
        let layers = self.layers.len();
        if m == 0 || n == 0 {
            return Ok(Matches::default());
        }
        let mut s0 = self.encode(f0)?;
        let mut s1 = self.encode(f1)?;
        let early_stop = depth_confidence > 0.0 && depth_confidence < 1.0;
        let prune = width_confidence > 0.0 && width_confidence < 1.0;
        let (d, hd) = (self.dim, self.head_dim);
        let mut last = 0;
        for i in 0..layers {
            last = i;
            if s0.len() == 0 || s1.len() == 0 {
                break;
            }
            let (a, b) = (s0.len(), s1.len());
            let mut out = self.layers[i].run(
                vec![
                    ("desc0", vec![1, a, d], std::mem::take(&mut s0.desc)),
                    ("desc1", vec![1, b, d], std::mem::take(&mut s1.desc)),
                    ("enc0", vec![2, 1, 1, a, hd], s0.enc.clone()),
                    ("enc1", vec![2, 1, 1, b, hd], s1.enc.clone()),
                ],
                &["out0", "out1", "token0", "token1", "match0", "match1"],
            )?;
            let (_, match1) = out.pop().unwrap();
            let (_, match0) = out.pop().unwrap();
            let (_, token1) = out.pop().unwrap();
            let (_, token0) = out.pop().unwrap();
            s1.desc = out.pop().unwrap().1;
            s0.desc = out.pop().unwrap().1;
            if i == layers - 1 {
                continue;
            }
            let th = confidence_threshold(i, layers);
            if early_stop {
                let unconfident = token0.iter().chain(&token1).filter(|&&c| c < th).count();
                let ratio = 1.0 - unconfident as f32 / (m + n) as f32;
                if ratio > depth_confidence {
                    break;
                }
            }
            if prune {
                for (side, tok, mat) in [(&mut s0, &token0, &match0), (&mut s1, &token1, &match1)] {
                    let keep: Vec<bool> = mat
                        .iter()
                        .zip(tok.iter())
                        .map(|(&s, &c)| s > 1.0 - width_confidence || (early_stop && c <= th))
                        .collect();
                    side.keep(&keep, d, hd);
                }
            }
        }
        let (a, b) = (s0.len(), s1.len());
        if a == 0 || b == 0 {
            return Ok(Matches {
                layers: last as u32 + 1,
                ..Matches::default()
            });
        }
        let (_, scores) = self.assign[last]
            .run(
                vec![
                    ("desc0", vec![1, a, d], s0.desc),
                    ("desc1", vec![1, b, d], s1.desc),
                ],
                &["scores"],
            )?
            .pop()
            .unwrap();
        let (pairs, probs) = filter_matches(&scores, a, b, filter_threshold);
        Ok(Matches {
            pairs: pairs
                .into_iter()
                .map(|[i, j]| [s0.ind[i as usize], s1.ind[j as usize]])
                .collect(),
            scores: probs,
            layers: last as u32 + 1,
        })
    }
}

/// Mutual best matches of a log assignment matrix `[(a+1) × (b+1)]` whose probability exceeds
/// `threshold` (LightGlue's `filter_matches`; first index wins ties, as torch's `max`).
fn filter_matches(scores: &[f32], a: usize, b: usize, threshold: f32) -> (Vec<[u32; 2]>, Vec<f32>) {
    let stride = b + 1;
    let mut row_best = vec![(f32::NEG_INFINITY, 0usize); a];
    let mut col_best = vec![(f32::NEG_INFINITY, 0usize); b];
    for i in 0..a {
        for j in 0..b {
            let s = scores[i * stride + j];
            if s > row_best[i].0 {
                row_best[i] = (s, j);
            }
            if s > col_best[j].0 {
                col_best[j] = (s, i);
            }
        }
    }
    let mut pairs = Vec::new();
    let mut probs = Vec::new();
    for (i, &(s, j)) in row_best.iter().enumerate() {
        if col_best[j].1 == i {
            let p = s.exp();
            if p > threshold {
                pairs.push([i as u32, j as u32]);
                probs.push(p);
            }
        }
    }
    (pairs, probs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filter_keeps_mutual_confident_pairs() {
        // 2 × 3 inner scores (plus the dustbin row/column)
        let l = |p: f32| p.ln();
        #[rustfmt::skip]
        let s = vec![
            l(0.8), l(0.1), l(0.05), 0.0,
            l(0.7), l(0.05), l(0.2), 0.0,
            0.0, 0.0, 0.0, 0.0,
        ];
        let (pairs, probs) = filter_matches(&s, 2, 3, 0.1);
        // row 1's best is column 0, whose best is row 0: not mutual
        assert_eq!(pairs, vec![[0, 0]]);
        assert!((probs[0] - 0.8).abs() < 1e-5);
    }

    #[test]
    fn thresholds_fall_with_depth() {
        assert!((confidence_threshold(0, 9) - 0.9).abs() < 1e-6);
        assert!(confidence_threshold(8, 9) < confidence_threshold(1, 9));
    }
}
