//! Mod-IIN's summed-confidence threshold fitted on train approach sequences, under the bound
//! EE's fit uses ([`crate::approach`]).
//!
//! Mod-IIN matches every step and never rejects: an approach ends **confirmed** as soon as one
//! of its views scores Σ confidences ≥ t (the release: `if score < score_thresh: continue`,
//! else `found_goal = True` for good). So an approach is confirmed under t exactly when its
//! largest `score_sum` reaches t, at any distance — EE's rule (one threshold, no rejection)
//! with Mod-IIN's score. The fit, on train: the smallest t at which at most
//! `max_lookalike_confirmed` of the look-alike approaches are confirmed, which confirms the
//! most goal approaches under that bound. The candidates are the midpoints between consecutive
//! approach maxima (with half the smallest and the largest + 1), so t sits between values the
//! data reached, never on one.
//!
//! Not modelled: the release also needs a goal cell in its channel (a match ≥ 0.2 on the goal
//! mask, projecting), which only makes confirmations rarer.
//!
//! Written as `mod-iin-threshold.json` ([`ieve_agent::mod_iin::ScoreThreshold`]), with the
//! matcher, its settings and the view size of the evaluation it came from.

use std::collections::BTreeMap;

use ieve_agent::mod_iin::{RELEASE_SCORE_SUM, SCORE_THRESHOLD_FORMAT, ScoreThreshold};
use serde::{Deserialize, Serialize};

use crate::ReidError;
use crate::calibrate::PairSet;
use crate::spec::Label;

/// One approach's label and its largest summed confidence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScoreApproach {
    pub label: Label,
    pub max_score_sum: f32,
}

/// The approaches of an evaluated sequence dataset by their largest `score_sum`; `Ok(None)`
/// when some pair has none (evaluated before it was recorded).
pub fn score_approaches(set: &PairSet) -> Result<Option<Vec<ScoreApproach>>, ReidError> {
    let mut by: BTreeMap<&str, ScoreApproach> = BTreeMap::new();
    for p in &set.pairs {
        let Some(seq) = p.sequence.as_deref() else {
            return Err(ReidError::Other(format!(
                "{}: view {} has no approach sequence; evaluate a dataset made with `ieve reid \
                 generate --sequences`",
                set.dir.display(),
                p.image
            )));
        };
        let Some(score) = p.score_sum else {
            return Ok(None);
        };
        if !score.is_finite() || score < 0.0 {
            return Err(ReidError::Format {
                path: set.dir.join("pairs.jsonl"),
                message: format!(
                    "view {}: score_sum {score} is not a sum of confidences",
                    p.image
                ),
            });
        }
        let a = by.entry(seq).or_insert(ScoreApproach {
            label: p.label,
            max_score_sum: 0.0,
        });
        if a.label != p.label {
            return Err(ReidError::Other(format!(
                "{}: sequence {seq} mixes positives and negatives",
                set.dir.display()
            )));
        }
        a.max_score_sum = a.max_score_sum.max(score);
    }
    Ok(Some(by.into_values().collect()))
}

/// Approaches confirmed under threshold `t`, by class.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ScoreOutcome {
    pub goal_confirmed: usize,
    pub goal_approaches: usize,
    pub lookalike_confirmed: usize,
    pub lookalike_approaches: usize,
}

/// How the approaches end under `t` (confirmed when their largest score reaches it).
pub fn outcome(list: &[ScoreApproach], t: f32) -> ScoreOutcome {
    let mut o = ScoreOutcome::default();
    for a in list {
        let hit = a.max_score_sum >= t;
        match a.label {
            Label::Positive => {
                o.goal_approaches += 1;
                o.goal_confirmed += hit as usize;
            }
            Label::Negative => {
                o.lookalike_approaches += 1;
                o.lookalike_confirmed += hit as usize;
            }
        }
    }
    o
}

/// The fit of the module docs: the threshold and its train outcome.
pub fn fit_score_threshold(
    train: &[ScoreApproach],
    max_lookalike_confirmed: f32,
) -> Result<(f32, ScoreOutcome), ReidError> {
    let all = outcome(train, f32::INFINITY);
    if all.goal_approaches == 0 || all.lookalike_approaches == 0 {
        return Err(ReidError::Other(format!(
            "Mod-IIN threshold fit needs goal and look-alike approaches ({} goal, {} \
             look-alike)",
            all.goal_approaches, all.lookalike_approaches
        )));
    }
    let allowed =
        (max_lookalike_confirmed as f64 * all.lookalike_approaches as f64 + 1e-9).floor() as usize;
    let mut values: Vec<f32> = train.iter().map(|a| a.max_score_sum).collect();
    values.sort_by(f32::total_cmp);
    values.dedup();
    let mut candidates = Vec::with_capacity(values.len() + 1);
    if values[0] > 0.0 {
        candidates.push(values[0] * 0.5);
    }
    candidates.extend(values.windows(2).map(|w| 0.5 * (w[0] + w[1])));
    candidates.push(values[values.len() - 1] + 1.0);
    let t = candidates
        .into_iter()
        .find(|&t| outcome(train, t).lookalike_confirmed <= allowed)
        .unwrap_or(f32::INFINITY);
    Ok((t, outcome(train, t)))
}

/// One row of the report: a rule on one split.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModIinRow {
    pub split: String,
    pub rule: String,
    pub threshold: f32,
    pub outcome: ScoreOutcome,
}

/// What the Mod-IIN fit found (`report.json`'s `mod_iin`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ModIinReport {
    pub max_lookalike_confirmed: f32,
    pub threshold: ScoreThreshold,
    pub train: ScoreOutcome,
    pub rows: Vec<ModIinRow>,
}

/// Fits on the train sequences and scores train and val at the fit and at the release's 24.5;
/// `Ok(None)` when a split's pairs carry no `score_sum`.
pub fn calibrate_mod_iin(
    train: &PairSet,
    val: &PairSet,
    max_lookalike_confirmed: f32,
) -> Result<Option<ModIinReport>, ReidError> {
    let (Some(tr), Some(va)) = (score_approaches(train)?, score_approaches(val)?) else {
        return Ok(None);
    };
    let k = train.info.options.view_downscale;
    if val.info.options.view_downscale != k {
        return Err(ReidError::Other(format!(
            "{} and {}: evaluated at view_downscale {k} and {}; fit and score at one view size",
            train.dir.display(),
            val.dir.display(),
            val.info.options.view_downscale
        )));
    }
    let (t, on_train) = fit_score_threshold(&tr, max_lookalike_confirmed)?;
    let threshold = ScoreThreshold {
        format: SCORE_THRESHOLD_FORMAT.into(),
        score_sum: t,
        matcher: train.info.matcher.clone(),
        matcher_settings: train.info.matcher_settings.clone(),
        view_downscale: k,
        source: format!(
            "ieve reid calibrate: train sequences {} ({}, view downscale {k}), Σ confidences \
             ≥ {t} confirm {} of {} train look-alike approaches (bound {max_lookalike_confirmed}, \
             EE's) and {} of {} goal approaches",
            train.dir.display(),
            train.info.matcher,
            on_train.lookalike_confirmed,
            on_train.lookalike_approaches,
            on_train.goal_confirmed,
            on_train.goal_approaches
        ),
    };
    threshold
        .validate("fitted Mod-IIN threshold")
        .map_err(|e| ReidError::Other(e.to_string()))?;
    let mut rows = Vec::new();
    for (split, list) in [("val", &va), ("train", &tr)] {
        for (rule, v) in [("fitted", t), ("release 24.5", RELEASE_SCORE_SUM)] {
            rows.push(ModIinRow {
                split: split.into(),
                rule: rule.into(),
                threshold: v,
                outcome: outcome(list, v),
            });
        }
    }
    Ok(Some(ModIinReport {
        max_lookalike_confirmed,
        threshold,
        train: on_train,
        rows,
    }))
}

/// The report's section on Mod-IIN; `skipped` says why there is no fit.
pub fn markdown(r: Option<&ModIinReport>, skipped: Option<&str>) -> String {
    let mut s = String::from("## Mod-IIN's threshold (summed confidences, sequences)\n\n");
    let Some(r) = r else {
        s += &format!(
            "Not fitted: {}.\n",
            skipped.unwrap_or("no approach sequences given")
        );
        return s;
    };
    s += &format!(
        "An approach is confirmed once a view's Σ confidences reach the threshold (Mod-IIN \
         never rejects). Fitted on train: the smallest threshold confirming at most {:.0}% of \
         the look-alike approaches (EE's bound): **{:.2}** (matcher `{}`, view downscale {}), \
         in `mod-iin-threshold.json`.\n\n| split | rule | threshold | goal confirmed | \
         look-alike confirmed |\n|---|---|---:|---:|---:|\n",
        r.max_lookalike_confirmed * 100.0,
        r.threshold.score_sum,
        r.threshold.matcher,
        r.threshold.view_downscale
    );
    for row in &r.rows {
        let o = &row.outcome;
        s += &format!(
            "| {} | {} | {:.2} | {} of {} | {} of {} |\n",
            row.split,
            row.rule,
            row.threshold,
            o.goal_confirmed,
            o.goal_approaches,
            o.lookalike_confirmed,
            o.lookalike_approaches
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluate::{EVAL_FORMAT, EvalInfo, EvaluateOptions, PairScore};
    use crate::spec::{Level, ReidSpec};
    use ieve_agent::matching::{MatcherKind, MatcherSpec};
    use ieve_agent::mod_iin::ModIinConfig;
    use std::path::PathBuf;

    fn approaches(lookalikes: &[f32], goals: &[f32]) -> Vec<ScoreApproach> {
        let a = |label, &max_score_sum: &f32| ScoreApproach {
            label,
            max_score_sum,
        };
        lookalikes
            .iter()
            .map(|s| a(Label::Negative, s))
            .chain(goals.iter().map(|s| a(Label::Positive, s)))
            .collect()
    }

    #[test]
    fn the_fit_is_the_smallest_threshold_under_the_bound() {
        // 20 look-alike approaches peaking at 10..=29, 10 goal approaches at 25..=34.
        let neg: Vec<f32> = (10..30).map(|v| v as f32).collect();
        let pos: Vec<f32> = (25..35).map(|v| v as f32).collect();
        let list = approaches(&neg, &pos);
        // 5% of 20: one look-alike may confirm (29), so t lies between 28 and 29.
        let (t, o) = fit_score_threshold(&list, 0.05).unwrap();
        assert_eq!(t, 28.5);
        assert_eq!((o.lookalike_confirmed, o.goal_confirmed), (1, 6));
        // None may: above 29; all may: below every value.
        let (t, o) = fit_score_threshold(&list, 0.0).unwrap();
        assert_eq!((t, o.lookalike_confirmed, o.goal_confirmed), (29.5, 0, 5));
        let (t, o) = fit_score_threshold(&list, 1.0).unwrap();
        assert_eq!((t, o.lookalike_confirmed, o.goal_confirmed), (5.0, 20, 10));
        // Look-alikes above every goal: the fit confirms nothing rather than break the bound.
        let (t, o) = fit_score_threshold(&approaches(&[50.0, 60.0], &[10.0]), 0.0).unwrap();
        assert_eq!((t, o.goal_confirmed, o.lookalike_confirmed), (61.0, 0, 0));
        assert!(fit_score_threshold(&approaches(&[], &[3.0]), 0.05).is_err());
    }

    fn set(name: &str, scene: &str, approaches_: &[(Label, &[f32])]) -> PairSet {
        let mut pairs = Vec::new();
        for (i, (label, scores)) in approaches_.iter().enumerate() {
            for (k, &s) in scores.iter().enumerate() {
                pairs.push(PairScore {
                    anchor: format!("{scene}_1_0"),
                    image: format!("{scene}-{i}-{k}"),
                    scene: scene.into(),
                    label: *label,
                    level: Level::Hard,
                    distance_m: 4.0 - k as f32,
                    negative_kind: None,
                    candidate_id: Some(1),
                    omega_whole: 0,
                    omega_in_mask: 0,
                    omega_box: None,
                    anchor_keypoints: 1024,
                    view_keypoints: 1024,
                    box_keypoints: None,
                    score_sum: Some(s),
                    sequence: Some(format!("{scene}_1_0/{i}")),
                    step: Some(k as u32),
                });
            }
        }
        PairSet {
            info: EvalInfo {
                format: EVAL_FORMAT.into(),
                data: PathBuf::from(name),
                matcher: "xfeat-lighterglue".into(),
                matcher_settings: Some("1024 keypoints, input scale 1".into()),
                options: EvaluateOptions {
                    view_downscale: 2,
                    ..EvaluateOptions::default()
                },
                levels: ReidSpec::default().levels,
                pairs: pairs.len(),
                anchors: 1,
                seconds: 0.0,
                ms_per_pair: 0.0,
            },
            pairs,
            dir: PathBuf::from(name),
        }
    }

    #[test]
    fn sequences_fit_a_threshold_a_mod_iin_config_accepts() {
        // Each approach's largest view counts, wherever it is.
        let train = set(
            "train",
            "train-000",
            &[
                (Label::Negative, &[3.0, 40.0, 2.0]),
                (Label::Negative, &[5.0, 6.0]),
                (Label::Positive, &[1.0, 9.0, 30.0]),
                (Label::Positive, &[20.0]),
            ],
        );
        let val = set(
            "val",
            "val-000",
            &[(Label::Negative, &[10.0]), (Label::Positive, &[35.0])],
        );
        let got = score_approaches(&train).unwrap().unwrap();
        assert_eq!(
            got.iter().map(|a| a.max_score_sum).collect::<Vec<_>>(),
            vec![40.0, 6.0, 30.0, 20.0]
        );
        // Bound 0.5 of 2 look-alikes: one (40) may confirm, so the smallest threshold above
        // the other's 6: halfway to the next value reached, 20.
        let r = calibrate_mod_iin(&train, &val, 0.5).unwrap().unwrap();
        assert_eq!(r.threshold.score_sum, 13.0);
        assert_eq!(
            (r.train.goal_confirmed, r.train.lookalike_confirmed),
            (2, 1)
        );
        assert!(r.threshold.source.contains("train") && r.threshold.source.contains("EE"));
        let val_fit = r
            .rows
            .iter()
            .find(|x| x.split == "val" && x.rule == "fitted")
            .unwrap();
        assert_eq!(val_fit.outcome.goal_confirmed, 1);
        assert_eq!(val_fit.outcome.lookalike_confirmed, 0);
        // The file's threshold is one the matching Mod-IIN config takes, and only that one.
        let config = ModIinConfig {
            matcher: MatcherSpec::for_kind(MatcherKind::XfeatLighterglue),
            threshold: r.threshold.clone(),
            ..ModIinConfig::default()
        };
        config.validate().unwrap();
        assert_eq!(config.threshold(), 13.0);
        let disk = ModIinConfig {
            matcher: MatcherSpec::for_kind(MatcherKind::DiskLightglue),
            ..config
        };
        assert!(disk.validate().unwrap_err().contains("threshold.matcher"));
        // Pairs written before score_sum: no fit, no error.
        let mut old = train.clone();
        old.pairs[0].score_sum = None;
        assert_eq!(calibrate_mod_iin(&old, &val, 0.5).unwrap(), None);
        // Train and val matched at different view sizes are refused.
        let mut full = val.clone();
        full.info.options.view_downscale = 1;
        let e = calibrate_mod_iin(&train, &full, 0.5)
            .unwrap_err()
            .to_string();
        assert!(e.contains("view_downscale"), "{e}");
        let md = markdown(Some(&r), None);
        assert!(md.contains("**13.00**") && md.contains("| val | fitted | 13.00 | 1 of 1 |"));
        assert!(markdown(None, Some("why")).contains("Not fitted: why."));
    }
}
