//! Comparing matcher settings on the same pairs: does a cheaper setting lose re-ID accuracy?
//!
//! Match counts scale with the keypoint budget, so thresholds do not carry over between
//! settings; the comparison is threshold-free: the AUC of ω per level, against all negatives and
//! against the negatives with a candidate in view (the views f_switch is asked about). Each
//! setting after the first gets the difference from the first with a 95 % interval from a paired
//! bootstrap over anchors (pairs of one anchor share its goal image, so they are resampled
//! together). Only the pairs present in every evaluation are compared.

use std::collections::{BTreeMap, BTreeSet};

use ieve_sim::nav::SplitMix64;
use serde::{Deserialize, Serialize};

use crate::ReidError;
use crate::calibrate::{Omega, PairSet, Samples};
use crate::evaluate::PairScore;
use crate::spec::{Label, Level};

/// One setting at one level.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CompareRow {
    /// `matcher (settings)` of the evaluation.
    pub setting: String,
    pub level: Option<Level>,
    pub positives: usize,
    pub negatives: usize,
    pub auc: f32,
    pub auc_with_candidate: f32,
    /// This AUC minus the first setting's, and its 95 % bootstrap interval (`None` for the
    /// first setting).
    pub diff: Option<f32>,
    pub diff_ci95: Option<[f32; 2]>,
    pub diff_with_candidate: Option<f32>,
    pub diff_with_candidate_ci95: Option<[f32; 2]>,
}

/// What [`compare`] found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    pub omega: Omega,
    pub common_pairs: usize,
    pub anchors: usize,
    pub resamples: usize,
    pub rows: Vec<CompareRow>,
}

/// The two AUCs of one setting over the given anchors' pairs (each anchor counted as often as
/// it is listed), per level and overall.
fn aucs(pairs: &BTreeMap<&str, Vec<&PairScore>>, anchors: &[&str], omega: Omega) -> Aucs {
    let mut all: BTreeMap<Option<Level>, Samples> = BTreeMap::new();
    let mut cand: BTreeMap<Option<Level>, Samples> = BTreeMap::new();
    for a in anchors {
        for p in pairs.get(a).into_iter().flatten() {
            let Some(w) = omega.of(p) else { continue };
            for level in [Some(p.level), None] {
                all.entry(level).or_default().push(p.label, w);
                if p.label == Label::Positive || p.candidate_id.is_some() {
                    cand.entry(level).or_default().push(p.label, w);
                }
            }
        }
    }
    let auc = |m: &BTreeMap<Option<Level>, Samples>| -> BTreeMap<Option<Level>, f32> {
        m.iter().map(|(l, s)| (*l, s.auc())).collect()
    };
    Aucs {
        counts: all
            .iter()
            .map(|(l, s)| (*l, (s.positive.len(), s.negative.len())))
            .collect(),
        all: auc(&all),
        cand: auc(&cand),
    }
}

struct Aucs {
    counts: BTreeMap<Option<Level>, (usize, usize)>,
    all: BTreeMap<Option<Level>, f32>,
    cand: BTreeMap<Option<Level>, f32>,
}

fn nan_get(m: &BTreeMap<Option<Level>, f32>, level: &Option<Level>) -> f32 {
    m.get(level).copied().unwrap_or(f32::NAN)
}

/// The 2.5 % and 97.5 % quantiles of `v` (finite values only).
fn interval(mut v: Vec<f32>) -> Option<[f32; 2]> {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return None;
    }
    v.sort_by(f32::total_cmp);
    let at = |q: f64| v[((q * (v.len() - 1) as f64).round() as usize).min(v.len() - 1)];
    Some([at(0.025), at(0.975)])
}

/// Compares `sets` (the first is the reference) on their common pairs.
pub fn compare(
    sets: &[PairSet],
    omega: Omega,
    resamples: usize,
    seed: u64,
) -> Result<Comparison, ReidError> {
    let Some(first) = sets.first() else {
        return Err(ReidError::Other(
            "compare needs at least one evaluation".into(),
        ));
    };
    let key = |p: &PairScore| (p.anchor.clone(), p.image.clone());
    let mut common: BTreeSet<(String, String)> = first.pairs.iter().map(key).collect();
    for s in &sets[1..] {
        let mine: BTreeSet<_> = s.pairs.iter().map(key).collect();
        common = common.intersection(&mine).cloned().collect();
    }
    if common.is_empty() {
        return Err(ReidError::Format {
            path: sets.last().map(|s| s.dir.clone()).unwrap_or_default(),
            message: format!(
                "shares no pair with {} (evaluate the same dataset)",
                first.dir.display()
            ),
        });
    }
    let by_anchor: Vec<BTreeMap<&str, Vec<&PairScore>>> = sets
        .iter()
        .map(|s| {
            let mut m: BTreeMap<&str, Vec<&PairScore>> = BTreeMap::new();
            for p in s.pairs.iter().filter(|p| common.contains(&key(p))) {
                m.entry(p.anchor.as_str()).or_default().push(p);
            }
            m
        })
        .collect();
    let anchors: Vec<&str> = by_anchor[0].keys().copied().collect();
    let full: Vec<Aucs> = by_anchor.iter().map(|m| aucs(m, &anchors, omega)).collect();
    // Paired bootstrap: the same resampled anchors for every setting.
    let mut rng = SplitMix64::new(seed);
    type Diffs = BTreeMap<Option<Level>, (Vec<f32>, Vec<f32>)>;
    let mut diffs: Vec<Diffs> = vec![BTreeMap::new(); sets.len()];
    for _ in 0..resamples {
        let draw: Vec<&str> = (0..anchors.len())
            .map(|_| anchors[(rng.next_u64() % anchors.len() as u64) as usize])
            .collect();
        let per: Vec<Aucs> = by_anchor.iter().map(|m| aucs(m, &draw, omega)).collect();
        for (i, a) in per.iter().enumerate().skip(1) {
            for (level, &v) in &a.all {
                let e = diffs[i].entry(*level).or_default();
                e.0.push(v - nan_get(&per[0].all, level));
                e.1.push(nan_get(&a.cand, level) - nan_get(&per[0].cand, level));
            }
        }
    }
    let mut rows = Vec::new();
    for (i, (set, a)) in sets.iter().zip(&full).enumerate() {
        let setting = match &set.info.matcher_settings {
            Some(s) => format!("{} ({s})", set.info.matcher),
            None => format!("{} ({})", set.info.matcher, set.dir.display()),
        };
        for (level, &(positives, negatives)) in &a.counts {
            let d = diffs[i].get(level);
            rows.push(CompareRow {
                setting: setting.clone(),
                level: *level,
                positives,
                negatives,
                auc: nan_get(&a.all, level),
                auc_with_candidate: nan_get(&a.cand, level),
                diff: (i > 0).then(|| nan_get(&a.all, level) - nan_get(&full[0].all, level)),
                diff_ci95: d.and_then(|d| interval(d.0.clone())),
                diff_with_candidate: (i > 0)
                    .then(|| nan_get(&a.cand, level) - nan_get(&full[0].cand, level)),
                diff_with_candidate_ci95: d.and_then(|d| interval(d.1.clone())),
            });
        }
    }
    Ok(Comparison {
        omega,
        common_pairs: common.len(),
        anchors: anchors.len(),
        resamples,
        rows,
    })
}

/// The comparison as a markdown table.
pub fn comparison_markdown(c: &Comparison) -> String {
    let mut s = format!(
        "ω = `{}`, {} common pairs of {} anchors; differences from the first setting with 95 % \
         intervals from {} paired bootstrap resamples of the anchors.\n\n\
         | setting | level | pos | neg | AUC | Δ (95 % CI) | AUC, negatives with a candidate | Δ (95 % CI) |\n\
         |---|---|---:|---:|---:|---|---:|---|\n",
        c.omega.name(),
        c.common_pairs,
        c.anchors,
        c.resamples
    );
    let diff = |d: Option<f32>, ci: Option<[f32; 2]>| match (d, ci) {
        (Some(d), Some([lo, hi])) => format!("{d:+.3} [{lo:+.3}, {hi:+.3}]"),
        (Some(d), None) => format!("{d:+.3}"),
        _ => "—".into(),
    };
    for r in &c.rows {
        s += &format!(
            "| {} | {} | {} | {} | {:.3} | {} | {:.3} | {} |\n",
            r.setting,
            r.level.map_or("all".to_string(), |l| l.to_string()),
            r.positives,
            r.negatives,
            r.auc,
            diff(r.diff, r.diff_ci95),
            r.auc_with_candidate,
            diff(r.diff_with_candidate, r.diff_with_candidate_ci95),
        );
    }
    s
}
