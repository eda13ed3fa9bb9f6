//! `noisy-semantic`'s error model ([`NoiseSpec`]) fitted to a segmenter's measured errors:
//! what the segmenter did with each ground-truth instance of a goal category (found at IoU
//! ≥ 0.5 by a detection it keeps, with which category, or missed), and which frames it
//! reported something that is no goal-category instance there.
//!
//! - Misses: `miss_base`, `miss_per_m` and `miss_area_exponent` by maximum likelihood (a
//!   Bernoulli per instance, `NoiseSpec::miss_probability` at its mean depth and area, the
//!   reference area kept), over a grid (steps 0.01, 0.01, 0.05 over [0, 1], [0, 0.3],
//!   [0, 1.5]), then refined once around the best cell at a tenth of the step.
//! - `confusion_chair_couch`: the share of found chairs and couches labelled as the other.
//! - `false_positive_rate`: the share of frames with a kept detection of at least
//!   `false_positive_min_area_px` pixels that overlaps no goal-category instance at IoU 0.5
//!   (the model adds one such detection per frame at most).
//!
//! What the model cannot express is counted, not fitted: other wrong categories, and frames
//! with more than one false positive.

use ieve_agent::perception::NoiseSpec;
use ieve_scenes::Category;
use serde::{Deserialize, Serialize};

/// One ground-truth instance and what the segmenter made of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    pub category: Category,
    pub area_px: u32,
    pub depth_m: f32,
    /// The category of the kept detection that found it (IoU ≥ 0.5); `None`: missed.
    pub found_as: Option<Category>,
}

/// Observed against fitted miss rates in one area bin.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MissBin {
    pub area_px_min: u32,
    pub area_px_max: u32,
    pub instances: usize,
    pub observed: f64,
    pub fitted: f64,
}

/// The fit and what it rests on.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NoiseFit {
    /// The fitted model: the agent config's `noise` field (`noise.json` beside the results).
    pub spec: NoiseSpec,
    pub instances: usize,
    pub missed: usize,
    /// Mean log-likelihood per instance of the misses, fitted and at `NoiseSpec::default()`.
    pub log_likelihood_fitted: f64,
    pub log_likelihood_default: f64,
    pub chairs_and_couches_found: usize,
    pub chair_couch_swapped: usize,
    /// Found with a wrong category other than chair ↔ couch (not in the model).
    pub other_wrong_category: usize,
    pub frames: usize,
    pub frames_with_false_positive: usize,
    /// False positives of at least `false_positive_min_area_px`, all frames.
    pub false_positives: usize,
    /// Area quartiles: observed and fitted miss rates.
    pub miss_by_area: Vec<MissBin>,
}

/// The log-likelihood of `o`'s outcome under a miss probability `p` (kept off 0 and 1).
fn bernoulli_ll(p: f64, o: &Observation) -> f64 {
    let p = p.clamp(1e-6, 1.0 - 1e-6);
    if o.found_as.is_none() {
        p.ln()
    } else {
        (1.0 - p).ln()
    }
}

fn log_likelihood(spec: &NoiseSpec, obs: &[Observation]) -> f64 {
    obs.iter()
        .map(|o| bernoulli_ll(spec.miss_probability(o.depth_m, o.area_px) as f64, o))
        .sum::<f64>()
        / obs.len().max(1) as f64
}

/// The best (base, per_m, exponent) on a grid centred on `centre` with `steps` and `half`
/// cells each side (values below zero skipped).
fn grid(
    obs: &[Observation],
    base: &NoiseSpec,
    centre: [f32; 3],
    steps: [f32; 3],
    half: [i32; 3],
) -> ([f32; 3], f64) {
    let mut best = (centre, f64::NEG_INFINITY);
    for k in -half[2]..=half[2] {
        let e = centre[2] + k as f32 * steps[2];
        if e < 0.0 {
            continue;
        }
        // The area factor depends on the exponent only.
        let factor: Vec<f64> = obs
            .iter()
            .map(|o| (base.miss_ref_area_px as f64 / o.area_px.max(1) as f64).powf(e as f64))
            .collect();
        for j in -half[1]..=half[1] {
            let m = centre[1] + j as f32 * steps[1];
            if m < 0.0 {
                continue;
            }
            for i in -half[0]..=half[0] {
                let b = centre[0] + i as f32 * steps[0];
                if b < 0.0 {
                    continue;
                }
                let ll: f64 = obs
                    .iter()
                    .zip(&factor)
                    .map(|(o, f)| {
                        bernoulli_ll((b as f64 + m as f64 * o.depth_m.max(0.0) as f64) * f, o)
                    })
                    .sum();
                if ll > best.1 {
                    best = ([b, m, e], ll);
                }
            }
        }
    }
    best
}

/// Fits the model to `obs` (instances) and `frames` (per frame: its false positives of at
/// least `false_positive_min_area_px`); `None` without observations.
pub fn fit(obs: &[Observation], frames: &[usize]) -> Option<NoiseFit> {
    if obs.is_empty() || frames.is_empty() {
        return None;
    }
    let default = NoiseSpec::default();
    let coarse = grid(
        obs,
        &default,
        [0.5, 0.15, 0.75],
        [0.01, 0.01, 0.05],
        [50, 15, 15],
    );
    let fine = grid(obs, &default, coarse.0, [0.001, 0.001, 0.005], [10, 10, 10]);
    let [miss_base, miss_per_m, miss_area_exponent] = fine.0;
    let is_cc = |c: Category| matches!(c, Category::Chair | Category::Couch);
    let found: Vec<&Observation> = obs.iter().filter(|o| o.found_as.is_some()).collect();
    let cc: Vec<&&Observation> = found.iter().filter(|o| is_cc(o.category)).collect();
    let swapped = cc
        .iter()
        .filter(|o| o.found_as.is_some_and(|c| is_cc(c) && c != o.category))
        .count();
    let other_wrong = found
        .iter()
        .filter(|o| {
            let c = o.found_as.unwrap();
            c != o.category && !(is_cc(c) && is_cc(o.category))
        })
        .count();
    let with_fp = frames.iter().filter(|&&n| n > 0).count();
    let spec = NoiseSpec {
        miss_base,
        miss_per_m,
        miss_area_exponent,
        confusion_chair_couch: if cc.is_empty() {
            default.confusion_chair_couch
        } else {
            swapped as f32 / cc.len() as f32
        },
        false_positive_rate: with_fp as f32 / frames.len() as f32,
        ..default.clone()
    };
    let mut areas: Vec<u32> = obs.iter().map(|o| o.area_px).collect();
    areas.sort_unstable();
    let q = |f: f64| areas[((areas.len() - 1) as f64 * f).round() as usize];
    let edges = [
        areas[0],
        q(0.25),
        q(0.5),
        q(0.75),
        areas[areas.len() - 1] + 1,
    ];
    let miss_by_area = edges
        .windows(2)
        .map(|w| {
            let bin: Vec<&Observation> = obs
                .iter()
                .filter(|o| o.area_px >= w[0] && o.area_px < w[1])
                .collect();
            let n = bin.len().max(1) as f64;
            MissBin {
                area_px_min: w[0],
                area_px_max: w[1] - 1,
                instances: bin.len(),
                observed: bin.iter().filter(|o| o.found_as.is_none()).count() as f64 / n,
                fitted: bin
                    .iter()
                    .map(|o| spec.miss_probability(o.depth_m, o.area_px) as f64)
                    .sum::<f64>()
                    / n,
            }
        })
        .collect();
    Some(NoiseFit {
        log_likelihood_fitted: log_likelihood(&spec, obs),
        log_likelihood_default: log_likelihood(&default, obs),
        spec,
        instances: obs.len(),
        missed: obs.iter().filter(|o| o.found_as.is_none()).count(),
        chairs_and_couches_found: cc.len(),
        chair_couch_swapped: swapped,
        other_wrong_category: other_wrong,
        frames: frames.len(),
        frames_with_false_positive: with_fp,
        false_positives: frames.iter().sum(),
        miss_by_area,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ieve_agent::perception::NoiseSpec;

    /// Instances drawn from a known model are fitted back to it.
    #[test]
    fn a_known_model_is_recovered_from_its_draws() {
        let truth = NoiseSpec {
            miss_base: 0.10,
            miss_per_m: 0.05,
            miss_area_exponent: 0.40,
            ..NoiseSpec::default()
        };
        let mut state = 7u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let mut obs = Vec::new();
        for _ in 0..3000 {
            let depth_m = 0.5 + 5.0 * next();
            let area_px = (300.0 + 40000.0 * next() * next()) as u32;
            let missed = next() < truth.miss_probability(depth_m, area_px);
            let category = if next() < 0.5 {
                Category::Chair
            } else {
                Category::Couch
            };
            let swap = next() < 0.2;
            let found_as = (!missed).then_some(match (category, swap) {
                (Category::Chair, true) => Category::Couch,
                (Category::Couch, true) => Category::Chair,
                (c, _) => c,
            });
            obs.push(Observation {
                category,
                area_px,
                depth_m,
                found_as,
            });
        }
        let frames: Vec<usize> = (0..100).map(|i| usize::from(i % 4 == 0)).collect();
        let f = fit(&obs, &frames).unwrap();
        // Base and slope trade off against each other; the probabilities are what must agree.
        let error = obs
            .iter()
            .map(|o| {
                (f.spec.miss_probability(o.depth_m, o.area_px)
                    - truth.miss_probability(o.depth_m, o.area_px))
                .abs()
            })
            .sum::<f32>()
            / obs.len() as f32;
        assert!(error < 0.02, "mean |Δp| {error}: {:?}", f.spec);
        assert!((f.spec.miss_base - 0.10).abs() < 0.05, "{:?}", f.spec);
        assert!((f.spec.miss_per_m - 0.05).abs() < 0.02, "{:?}", f.spec);
        assert!(
            (f.spec.miss_area_exponent - 0.40).abs() < 0.1,
            "{:?}",
            f.spec
        );
        assert!(
            (f.spec.confusion_chair_couch - 0.2).abs() < 0.03,
            "{:?}",
            f.spec
        );
        assert_eq!(f.spec.false_positive_rate, 0.25);
        assert_eq!(f.other_wrong_category, 0);
        assert!(f.log_likelihood_fitted >= f.log_likelihood_default);
        for bin in &f.miss_by_area {
            assert!((bin.observed - bin.fitted).abs() < 0.05, "{bin:?}");
        }
    }

    #[test]
    fn nothing_to_fit_is_none() {
        assert!(fit(&[], &[0]).is_none());
    }
}
