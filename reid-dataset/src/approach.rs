//! f_switch judged on whole approaches, and the fit of its upper threshold for them.
//!
//! A per-view fit caps the false-positive rate of one view; an agent approaching a look-alike
//! judges it at every step, so a look-alike is confirmed when any one of its views passes.
//! Here each approach sequence (`ieve reid generate --sequences`, evaluated) is replayed through
//! f_switch in step order, as the agent meets it with the candidate in view:
//! - ω > upper(d) → **confirmed** (the release's `if match_points > 100:`);
//! - else d < decide distance → **rejected** (`if goal_dis < 150: ... else:` reject), and the
//!   approach ends: the agent turns to explore elsewhere;
//! - else keep verifying (the next view).
//!
//! An approach that reaches neither is **unresolved** (the views ran out before the decide
//! distance; the release would go on to its temporary-goal rule, which needs no detection and
//! is not modelled here).
//!
//! The fit, on train: one upper threshold per level band, non-decreasing with distance (the
//! paper: "as the distance decreases, the upper threshold also degrades"), such that at most
//! `max_lookalike_confirmed` of the look-alike approaches end confirmed, maximising the goal
//! approaches that end confirmed. Each threshold is a value some approach reaches in its band
//! (the smallest with those train outcomes, as the per-view fit's); ties between equal outcomes
//! go to the larger thresholds. Exhaustive over those values, so the optimum on train is exact.

use std::collections::BTreeMap;

use ieve_agent::thresholds::SwitchThresholds;
use serde::{Deserialize, Serialize};

use crate::ReidError;
use crate::calibrate::{Omega, PairSet};
use crate::spec::{Label, Level, LevelBand};

/// One approach: its views in step order.
#[derive(Clone, Debug, PartialEq)]
pub struct Approach {
    pub sequence: String,
    pub label: Label,
    /// `(step, d_m, ω)`, d as the agent measures it (see [`approaches`]).
    pub views: Vec<(u32, f32, u32)>,
}

/// How an approach ends under a rule.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ApproachEnd {
    Confirmed { d_m: f32 },
    Rejected { d_m: f32 },
    Unresolved,
}

/// The approaches of an evaluated sequence dataset (pairs without a sequence are refused: a
/// per-view dataset was given where sequences were expected), each view's distance as the
/// agent measures it: the dataset's footprint distance less `reach_m` (the release measures d
/// to the goal dilated by `disk(10)`, 0.5 m), at least 0.
pub fn approaches(set: &PairSet, omega: Omega, reach_m: f32) -> Result<Vec<Approach>, ReidError> {
    let mut by: BTreeMap<&str, Approach> = BTreeMap::new();
    for p in &set.pairs {
        let (Some(seq), Some(step)) = (p.sequence.as_deref(), p.step) else {
            return Err(ReidError::Other(format!(
                "{}: view {} has no approach sequence; evaluate a dataset made with `ieve reid \
                 generate --sequences`",
                set.dir.display(),
                p.image
            )));
        };
        let Some(w) = omega.of(p) else {
            return Err(ReidError::Other(format!(
                "{}: view {} has no ω {}",
                set.dir.display(),
                p.image,
                omega.name()
            )));
        };
        let a = by.entry(seq).or_insert_with(|| Approach {
            sequence: seq.to_string(),
            label: p.label,
            views: Vec::new(),
        });
        if a.label != p.label {
            return Err(ReidError::Other(format!(
                "{}: sequence {seq} mixes positives and negatives",
                set.dir.display()
            )));
        }
        a.views.push((step, (p.distance_m - reach_m).max(0.0), w));
    }
    let mut out: Vec<Approach> = by.into_values().collect();
    for a in &mut out {
        a.views.sort_by_key(|v| v.0);
    }
    Ok(out)
}

/// Replays `a` through f_switch with `t` (see the module docs).
pub fn replay(a: &Approach, t: &SwitchThresholds) -> ApproachEnd {
    replay_judged(a, t).0
}

/// [`replay`], and the number of views judged up to the end.
fn replay_judged(a: &Approach, t: &SwitchThresholds) -> (ApproachEnd, usize) {
    for (k, &(_, d, w)) in a.views.iter().enumerate() {
        if w as f32 > t.upper_at(d) {
            return (ApproachEnd::Confirmed { d_m: d }, k + 1);
        }
        if d < t.decide_distance_m {
            return (ApproachEnd::Rejected { d_m: d }, k + 1);
        }
    }
    (ApproachEnd::Unresolved, a.views.len())
}

/// Outcome shares of one class of approaches under one rule.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ApproachRates {
    pub approaches: usize,
    pub confirmed: usize,
    pub rejected: usize,
    pub unresolved: usize,
    /// Confirmations by the level band of the confirming view.
    pub confirmed_per_level: BTreeMap<Level, usize>,
    /// Mean views judged per approach (up to its end).
    pub mean_views: f32,
}

impl ApproachRates {
    pub fn confirmed_share(&self) -> f32 {
        self.confirmed as f32 / self.approaches.max(1) as f32
    }
}

/// Rates of goal (positive) and look-alike (negative) approaches under `t`.
pub fn rates(
    list: &[Approach],
    t: &SwitchThresholds,
    levels: &[LevelBand],
) -> (ApproachRates, ApproachRates) {
    let mut pos = ApproachRates::default();
    let mut neg = ApproachRates::default();
    let (mut views_pos, mut views_neg) = (0usize, 0usize);
    for a in list {
        let (r, views) = match a.label {
            Label::Positive => (&mut pos, &mut views_pos),
            Label::Negative => (&mut neg, &mut views_neg),
        };
        r.approaches += 1;
        let (end, judged) = replay_judged(a, t);
        *views += judged;
        match end {
            ApproachEnd::Confirmed { d_m } => {
                r.confirmed += 1;
                if let Some(b) = levels.iter().find(|b| b.contains(d_m)) {
                    *r.confirmed_per_level.entry(b.level).or_default() += 1;
                }
            }
            ApproachEnd::Rejected { .. } => r.rejected += 1,
            ApproachEnd::Unresolved => r.unresolved += 1,
        }
    }
    pos.mean_views = views_pos as f32 / pos.approaches.max(1) as f32;
    neg.mean_views = views_neg as f32 / neg.approaches.max(1) as f32;
    (pos, neg)
}

/// Per approach and band, the largest ω among the views f_switch judges before the approach
/// can end by rejection (up to and including the first view inside the decide distance).
fn band_maxima(list: &[Approach], levels: &[LevelBand], decide_m: f32) -> Vec<Vec<Option<u32>>> {
    list.iter()
        .map(|a| {
            let mut m = vec![None; levels.len()];
            for &(_, d, w) in &a.views {
                let b = levels
                    .iter()
                    .position(|b| b.contains(d))
                    .unwrap_or(levels.len() - 1);
                m[b] = Some(m[b].map_or(w, |x: u32| x.max(w)));
                if d < decide_m {
                    break;
                }
            }
            m
        })
        .collect()
}

/// Thresholds worth trying in one band: 0 and each value some approach reaches there (an
/// outcome changes only there), at most `cap` of them (evenly spaced ranks beyond that).
fn candidates(maxima: &[Vec<Option<u32>>], band: usize, cap: usize) -> Vec<u32> {
    let mut v: Vec<u32> = maxima.iter().filter_map(|m| m[band]).collect();
    v.push(0);
    v.sort_unstable();
    v.dedup();
    if v.len() > cap {
        let n = v.len();
        v = (0..cap).map(|k| v[k * (n - 1) / (cap - 1)]).collect();
        v.dedup();
    }
    v
}

/// The fitted per-band thresholds and their train figures.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ApproachFit {
    pub upper_per_level: BTreeMap<Level, u32>,
    pub goal_confirmed: usize,
    pub lookalike_confirmed: usize,
    pub goal_approaches: usize,
    pub lookalike_approaches: usize,
}

/// The fit of the module docs. `base` gives the decide distance and the lower rule (kept);
/// the result replaces its upper threshold by one step per band.
pub fn fit(
    train: &[Approach],
    levels: &[LevelBand],
    base: &SwitchThresholds,
    max_lookalike_confirmed: f32,
) -> Result<(SwitchThresholds, ApproachFit), ReidError> {
    if levels.is_empty() {
        return Err(ReidError::Spec("no level bands to fit".into()));
    }
    let maxima = band_maxima(train, levels, base.decide_distance_m);
    let labels: Vec<Label> = train.iter().map(|a| a.label).collect();
    let n_pos = labels.iter().filter(|&&l| l == Label::Positive).count();
    let n_neg = labels.len() - n_pos;
    if n_neg == 0 || n_pos == 0 {
        return Err(ReidError::Other(format!(
            "approach fit needs goal and look-alike approaches ({n_pos} goal, {n_neg} \
             look-alike)"
        )));
    }
    let allowed = (max_lookalike_confirmed * n_neg as f32).floor() as usize;
    let cands: Vec<Vec<u32>> = (0..levels.len())
        .map(|b| candidates(&maxima, b, 160))
        .collect();
    let mut best: Best = None;
    let mut chosen = vec![0u32; levels.len()];
    search(
        &maxima,
        &labels,
        &cands,
        0,
        0,
        &mut chosen,
        allowed,
        &mut best,
    );
    let Some(((pos, neg_neg, _), t)) = best else {
        return Err(ReidError::Other(
            "approach fit: no thresholds meet the look-alike bound".into(),
        ));
    };
    let mut upper = Vec::new();
    let mut per_level = BTreeMap::new();
    for (b, &v) in levels.iter().zip(&t) {
        upper.push([b.min_m, v as f32]);
        upper.push([b.max_m, v as f32]);
        per_level.insert(b.level, v);
    }
    let thresholds = SwitchThresholds {
        upper,
        source: format!(
            "ieve reid calibrate: approach fit (≤ {max_lookalike_confirmed} of {n_neg} train \
             look-alike approaches confirmed, monotone), lower rule of {}",
            base.source
        ),
        ..base.clone()
    };
    thresholds
        .validate("approach thresholds")
        .map_err(|e| ReidError::Other(e.to_string()))?;
    Ok((
        thresholds,
        ApproachFit {
            upper_per_level: per_level,
            goal_confirmed: pos,
            lookalike_confirmed: (-neg_neg) as usize,
            goal_approaches: n_pos,
            lookalike_approaches: n_neg,
        },
    ))
}

/// The best leaf so far: (goal approaches confirmed, −look-alike approaches confirmed, threshold
/// sum) and its thresholds.
type Best = Option<((usize, i64, u64), Vec<u32>)>;

/// Enumerates non-decreasing thresholds band by band (nearest band first); scores leaves.
#[expect(
    clippy::too_many_arguments,
    reason = "the state of one recursive search step, each its own argument"
)]
fn search(
    maxima: &[Vec<Option<u32>>],
    labels: &[Label],
    cands: &[Vec<u32>],
    band: usize,
    floor: u32,
    chosen: &mut Vec<u32>,
    allowed: usize,
    best: &mut Best,
) {
    if band == cands.len() {
        let (mut pos, mut neg) = (0usize, 0usize);
        for (m, l) in maxima.iter().zip(labels) {
            let hit = m
                .iter()
                .zip(chosen.iter())
                .any(|(w, &t)| w.is_some_and(|w| w > t));
            if hit {
                match l {
                    Label::Positive => pos += 1,
                    Label::Negative => neg += 1,
                }
            }
        }
        if neg > allowed {
            return;
        }
        let key = (
            pos,
            -(neg as i64),
            chosen.iter().map(|&t| t as u64).sum::<u64>(),
        );
        if best.as_ref().is_none_or(|(k, _)| key > *k) {
            *best = Some((key, chosen.clone()));
        }
        return;
    }
    // The floor itself (equal thresholds keep the order), each candidate above it, and the
    // largest value reached anywhere in the band + 1 (confirms nothing there).
    let top = cands[band].last().copied().unwrap_or(0).saturating_add(1);
    let values: Vec<u32> = std::iter::once(floor)
        .chain(
            cands[band]
                .iter()
                .copied()
                .chain([top])
                .filter(|&v| v > floor),
        )
        .collect();
    for v in values {
        chosen[band] = v;
        search(maxima, labels, cands, band + 1, v, chosen, allowed, best);
    }
}

/// One row of the approach table: a rule on one split.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ApproachRow {
    pub split: String,
    pub rule: String,
    pub goal: ApproachRates,
    pub lookalike: ApproachRates,
}

/// What the approach calibration found (`report.json`'s `approach`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ApproachReport {
    pub train: std::path::PathBuf,
    pub val: std::path::PathBuf,
    /// The agent's d = footprint distance − this (see [`approaches`]).
    pub reach_m: f32,
    pub max_lookalike_confirmed: f32,
    pub fit: ApproachFit,
    pub thresholds: SwitchThresholds,
    /// EE's one threshold under the same bound (exploit when ω exceeds it, never reject).
    pub ee_threshold: u32,
    pub rows: Vec<ApproachRow>,
}

/// Fits on the train sequences, and scores train and val under the approach fit, the
/// per-view fit (`per_view`), the released rule, and EE (never rejects) at the threshold fitted
/// under the same bound and at the release's 100.
pub fn calibrate_approaches(
    train: &PairSet,
    val: &PairSet,
    omega: Omega,
    reach_m: f32,
    per_view: &SwitchThresholds,
    max_lookalike_confirmed: f32,
) -> Result<ApproachReport, ReidError> {
    let levels = train.common_levels(val)?;
    let tr = approaches(train, omega, reach_m)?;
    let va = approaches(val, omega, reach_m)?;
    let (thresholds, per_band) = fit(&tr, &levels, per_view, max_lookalike_confirmed)?;
    let ee = |t: f32, source: String| SwitchThresholds {
        upper: vec![[0.0, t]],
        decide_distance_m: 0.0,
        source,
        ..SwitchThresholds::default()
    };
    // EE under the same bound: one threshold at every distance, never a rejection.
    let all = [LevelBand {
        level: Level::Hard,
        min_m: 0.0,
        max_m: 1.0e4,
    }];
    let (_, ee_fit) = fit(&tr, &all, &ee(0.0, String::new()), max_lookalike_confirmed)?;
    let ee_threshold = ee_fit.upper_per_level[&Level::Hard];
    let ee_fitted = ee(
        ee_threshold as f32,
        format!("EE approach fit: {ee_threshold}"),
    );
    let ee_released = ee(100.0, "EE: fixed 100 (the release), never rejects".into());
    let rules: [(&str, &SwitchThresholds); 5] = [
        ("approach fit", &thresholds),
        ("per-view fit", per_view),
        ("released 100/60", &SwitchThresholds::default()),
        ("EE approach fit", &ee_fitted),
        ("EE fixed 100", &ee_released),
    ];
    let mut rows = Vec::new();
    for (split, list) in [("val", &va), ("train", &tr)] {
        for (rule, t) in rules {
            let (goal, lookalike) = rates(list, t, &levels);
            rows.push(ApproachRow {
                split: split.into(),
                rule: rule.into(),
                goal,
                lookalike,
            });
        }
    }
    Ok(ApproachReport {
        train: train.dir.clone(),
        val: val.dir.clone(),
        reach_m,
        max_lookalike_confirmed,
        fit: per_band,
        thresholds,
        ee_threshold,
        rows,
    })
}

/// The report's section on approaches.
pub fn markdown(r: &ApproachReport) -> String {
    let mut s = String::from("## Whole approaches (sequences)\n\n");
    s += &format!(
        "Sequences: train `{}`, val `{}`. Each approach is replayed through f_switch in step \
         order, with d as the agent measures it (footprint distance − {} m: the release's goal \
         dilation), bands and thresholds in that d: confirm when ω > upper(d); reject at the \
         first view inside the decide distance otherwise. Approach fit: one threshold per band, non-decreasing with distance, at \
         most {:.0}% of train look-alike approaches confirmed ({} of {}), maximising goal \
         approaches confirmed ({} of {}):\n\n| level | approach-fit upper |\n|---|---:|\n",
        r.train.display(),
        r.val.display(),
        r.reach_m,
        r.max_lookalike_confirmed * 100.0,
        r.fit.lookalike_confirmed,
        r.fit.lookalike_approaches,
        r.fit.goal_confirmed,
        r.fit.goal_approaches
    );
    for (l, t) in &r.fit.upper_per_level {
        s += &format!("| {l} | {t} |\n");
    }
    s += &format!(
        "\nEE under the same bound (one threshold at every distance, never a rejection): \
         exploit when ω > {}.\n",
        r.ee_threshold
    );
    s += "\n| split | rule | goal confirmed | goal rejected | goal unresolved | look-alike \
          confirmed | look-alike rejected | look-alike unresolved | views judged (goal / \
          look-alike) | approaches (goal / look-alike) |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    let p = |n: usize, d: usize| format!("{:.1}", 100.0 * n as f32 / d.max(1) as f32);
    for row in &r.rows {
        let (g, l) = (&row.goal, &row.lookalike);
        s += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {:.1} / {:.1} | {} / {} |\n",
            row.split,
            row.rule,
            p(g.confirmed, g.approaches),
            p(g.rejected, g.approaches),
            p(g.unresolved, g.approaches),
            p(l.confirmed, l.approaches),
            p(l.rejected, l.approaches),
            p(l.unresolved, l.approaches),
            g.mean_views,
            l.mean_views,
            g.approaches,
            l.approaches
        );
    }
    s += "\nShares in percent. \"Unresolved\": the approach's views ended before the decide \
          distance without a confirmation.\n";
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bands() -> Vec<LevelBand> {
        crate::spec::ReidSpec::default().levels
    }

    /// Views at 4.5, 4.0, …, 0.5 m with the given ω.
    fn approach(name: &str, label: Label, omega: &[u32]) -> Approach {
        Approach {
            sequence: name.into(),
            label,
            views: omega
                .iter()
                .enumerate()
                .map(|(k, &w)| (k as u32, 4.5 - 0.5 * k as f32, w))
                .collect(),
        }
    }

    #[test]
    fn replay_follows_the_release_order() {
        let t = SwitchThresholds::default(); // 100 beyond 1.5 m, 60 within
        let a = approach("a", Label::Positive, &[10, 120, 0]);
        assert_eq!(replay(&a, &t), ApproachEnd::Confirmed { d_m: 4.0 });
        // Inside 1.5 m the first view decides: 50 ≤ 60 rejects, the later 90 is never judged.
        let b = approach("b", Label::Negative, &[0, 0, 0, 0, 0, 0, 0, 50, 90]);
        assert_eq!(replay(&b, &t), ApproachEnd::Rejected { d_m: 1.0 });
        let c = approach("c", Label::Negative, &[0, 0]);
        assert_eq!(replay(&c, &t), ApproachEnd::Unresolved);
    }

    #[test]
    fn fit_bounds_lookalike_approaches_and_is_monotone() {
        // 20 look-alike approaches whose one hard view reaches 30 + k; close views 10.
        // 10 goal approaches: hard views 20, close view 80.
        let mut list = Vec::new();
        for k in 0..20u32 {
            list.push(approach(
                &format!("l{k}"),
                Label::Negative,
                &[30 + k, 0, 0, 0, 0, 0, 0, 10],
            ));
        }
        for k in 0..10 {
            list.push(approach(
                &format!("g{k}"),
                Label::Positive,
                &[20, 0, 0, 0, 0, 0, 0, 80],
            ));
        }
        let (t, f) = fit(&list, &bands(), &SwitchThresholds::default(), 0.05).unwrap();
        // All goals confirm up close (easy threshold below 80 and ≥ 10); at most 1 of 20
        // look-alikes confirms: the hard threshold is ≥ 48.
        assert_eq!(f.goal_confirmed, 10);
        assert!(f.lookalike_confirmed <= 1);
        let e = f.upper_per_level[&Level::Easy];
        let m = f.upper_per_level[&Level::Medium];
        let h = f.upper_per_level[&Level::Hard];
        assert!((10..80).contains(&e), "{e}");
        assert!(e <= m && m <= h, "{e} {m} {h}");
        assert!(h >= 48, "{h}");
        let (g, l) = rates(&list, &t, &bands());
        assert_eq!(g.confirmed, 10);
        assert_eq!(l.confirmed, f.lookalike_confirmed);
        // The easy threshold is the smallest with these train outcomes (10: look-alikes' close
        // views stay unconfirmed); ties between equal outcomes go to the larger thresholds.
        assert_eq!(e, 10);
        assert_eq!(h, 50);
    }

    #[test]
    fn an_impossible_bound_is_an_error_only_when_nothing_fits() {
        // Thresholds above every value confirm nothing, so any bound can be met.
        let list = vec![
            approach("l", Label::Negative, &[500, 500]),
            approach("g", Label::Positive, &[400, 400]),
        ];
        let (_, f) = fit(&list, &bands(), &SwitchThresholds::default(), 0.0).unwrap();
        assert_eq!(f.lookalike_confirmed, 0);
        assert_eq!(f.goal_confirmed, 0);
        let only_goals = vec![approach("g", Label::Positive, &[1])];
        assert!(fit(&only_goals, &bands(), &SwitchThresholds::default(), 0.05).is_err());
    }
}
