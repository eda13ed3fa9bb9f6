//! LightGlue's forward pass (Lindenberger et al. 2023) driven layer by layer: the transformer
//! layers, token confidences and assignment heads are separate ONNX models, and the adaptive
//! depth (early stop) and width (point pruning) decisions and the match filter run here, as in
//! `LightGlue._forward` of the reference implementation (pruning active at any point count, as
//! on CPU there).

use std::path::Path;

use super::{Features, Matches};
use crate::onnx::{Loader, Model, OnnxError};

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

/// Floating-point operations (2 per multiply-add) of the matrix products of a match whose
/// layers ran on `points` (`[a, b]` per layer) at width `d`, in GFLOP: per layer and point, the
/// self block's projections and MLP (10 d²) and the cross block's (9 d²); the self attentions
/// (2 d (a² + b²)) and the cross attention (3 d a b, one shared similarity matrix); then the
/// assignment head (d² per point and d a b). Everything else (softmax, norms) is left out, so
/// this over the machine's GEMM rate is a floor on the time a match can take.
pub fn matmul_gflop(points: &[[u32; 2]], d: usize) -> f64 {
    let d = d as f64;
    let layer =
        |a: f64, b: f64| 19.0 * d * d * (a + b) + 2.0 * d * (a * a + b * b) + 3.0 * d * a * b;
    let mut macs: f64 = points
        .iter()
        .map(|&[a, b]| layer(f64::from(a), f64::from(b)))
        .sum();
    if let Some(&[a, b]) = points.last() {
        let (a, b) = (f64::from(a), f64::from(b));
        macs += d * d * (a + b) + d * a * b;
    }
    2.0 * macs / 1e9
}

/// LightGlue's confidence threshold of layer `i` of `n`.
fn confidence_threshold(i: usize, n: usize) -> f32 {
    (0.8 + 0.1 * (-4.0 * i as f64 / n as f64).exp()).clamp(0.0, 1.0) as f32
}

impl Glue {
    pub fn load(
        loader: &mut Loader,
        models: &Path,
        prefix: &str,
        layers: usize,
        dim: usize,
        heads: usize,
    ) -> Result<Glue, OnnxError> {
        let encode = loader.load(&models.join(format!("{prefix}_encode.onnx")))?;
        let mut l = Vec::new();
        let mut a = Vec::new();
        for i in 0..layers {
            l.push(loader.load(&models.join(format!("{prefix}_layer{i}.onnx")))?);
            a.push(loader.load(&models.join(format!("{prefix}_assign{i}.onnx")))?);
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
        let mut points = Vec::new();
        for i in 0..layers {
            if s0.len() == 0 || s1.len() == 0 {
                break;
            }
            let (a, b) = (s0.len(), s1.len());
            points.push([a as u32, b as u32]);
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
                points_per_layer: points,
                ..Matches::default()
            });
        }
        let mut best = self.assign[points.len() - 1].run(
            vec![
                ("desc0", vec![1, a, d], s0.desc),
                ("desc1", vec![1, b, d], s1.desc),
            ],
            &["max0", "arg0", "arg1"],
        )?;
        let (_, arg1) = best.pop().unwrap();
        let (_, arg0) = best.pop().unwrap();
        let (_, max0) = best.pop().unwrap();
        let (pairs, probs) = filter_matches(&max0, &arg0, &arg1, filter_threshold);
        Ok(Matches {
            pairs: pairs
                .into_iter()
                .map(|[i, j]| [s0.ind[i as usize], s1.ind[j as usize]])
                .collect(),
            scores: probs,
            points_per_layer: points,
        })
    }
}

/// Mutual best matches whose probability exceeds `threshold` (LightGlue's `filter_matches`),
/// from each row's best log assignment score `max0` and index `arg0` and each column's best
/// index `arg1` (first index on ties, as torch's `max`; indices arrive as floats).
fn filter_matches(
    max0: &[f32],
    arg0: &[f32],
    arg1: &[f32],
    threshold: f32,
) -> (Vec<[u32; 2]>, Vec<f32>) {
    let mut pairs = Vec::new();
    let mut probs = Vec::new();
    for (i, (&s, &j)) in max0.iter().zip(arg0).enumerate() {
        let j = j as usize;
        if arg1.get(j).is_some_and(|&back| back as usize == i) {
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
        // rows 0, 1 and 2 pick columns 0, 0 and 1; column 0 picks row 0, column 1 row 2
        let l = |p: f32| p.ln();
        let max0 = [l(0.8), l(0.7), l(0.05)];
        let arg0 = [0.0, 0.0, 1.0];
        let arg1 = [0.0, 2.0];
        let (pairs, probs) = filter_matches(&max0, &arg0, &arg1, 0.1);
        // row 1 is not its column's best; row 2 is mutual but below the threshold
        assert_eq!(pairs, vec![[0, 0]]);
        assert!((probs[0] - 0.8).abs() < 1e-5);
        let (pairs, _) = filter_matches(&max0, &arg0, &arg1, 0.01);
        assert_eq!(pairs, vec![[0, 0], [2, 1]]);
    }

    #[test]
    fn matmul_count_at_the_paper_setting() {
        // one layer of 2048 x 2048 points at d = 256: 19·d²·4096 + 2·d·2·2048² + 3·d·2048²
        // multiply-adds, plus the assignment's d²·4096 + d·2048²
        let macs = 19.0 * 65536.0 * 4096.0 + 7.0 * 256.0 * 2048.0f64.powi(2);
        let assign = 65536.0 * 4096.0 + 256.0 * 2048.0f64.powi(2);
        let got = matmul_gflop(&[[2048, 2048]], 256);
        assert!((got - 2.0 * (macs + assign) / 1e9).abs() < 1e-9, "{got}");
        assert!((got - 27.0).abs() < 1.0, "about 27 GFLOP: {got}");
        assert_eq!(matmul_gflop(&[], 256), 0.0);
    }

    #[test]
    fn thresholds_fall_with_depth() {
        assert!((confidence_threshold(0, 9) - 0.9).abs() < 1e-6);
        assert!(confidence_threshold(8, 9) < confidence_threshold(1, 9));
    }
}
