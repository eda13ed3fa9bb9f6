//! Fitting f_switch's thresholds from matched pairs, and the confusion rates behind them.
//!
//! A view is called positive at threshold t when ω > t (the agent exploits when ω exceeds the
//! threshold). Rates are within each class: TP = positives called positive / positives, FN =
//! 1 − TP, TN = negatives called negative / negatives, FP = 1 − TN (the paper's Fig. 6 curves).
//!
//! The fit, on train:
//! - **upper threshold per level**: the smallest integer t whose FP rate is at most
//!   `fp_target` (an exploit of a look-alike ends the episode in failure; a missed target is
//!   only verified further); written as a step function over the levels' bands;
//! - **lower threshold**: among positives closer than `reject_distance_m`, the largest integer t
//!   that rejects (ω < t) at most `fn_target` of them (a rejected target is lost for good).
//!
//! Val is then scored with the fitted thresholds and with the released 100 / 60 rule, both as
//! rates and as f_switch's decisions (exploit / verify / reject).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use ieve_agent::thresholds::SwitchThresholds;
use serde::{Deserialize, Serialize};

use crate::ReidError;
use crate::evaluate::{EvalInfo, PairScore, read_eval};
use crate::record::{write_atomic, write_json};
use crate::spec::{Label, Level, LevelBand, NegativeKind};

/// Which ω a calibration reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Omega {
    /// Whole goal image against the whole view (the release).
    Whole,
    /// Whole-image matches whose view keypoint lies on the candidate's mask.
    InMask,
    /// The view's keypoints restricted to the candidate's box before matching.
    Box,
}

impl Omega {
    pub const ALL: [Omega; 3] = [Omega::Whole, Omega::InMask, Omega::Box];

    pub fn name(self) -> &'static str {
        match self {
            Omega::Whole => "whole",
            Omega::InMask => "in-mask",
            Omega::Box => "box",
        }
    }

    /// ω of a pair, `None` when the evaluation did not compute it.
    pub fn of(self, p: &PairScore) -> Option<u32> {
        match self {
            Omega::Whole => Some(p.omega_whole),
            Omega::InMask => Some(p.omega_in_mask),
            Omega::Box => p.omega_box,
        }
    }
}

impl std::str::FromStr for Omega {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Omega::ALL
            .into_iter()
            .find(|o| o.name() == s)
            .ok_or_else(|| format!("unknown omega {s:?} (expected whole, in-mask or box)"))
    }
}

/// Settings of the fit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CalibrateOptions {
    /// The ω the thresholds are fitted on (the agent matches whole images).
    pub omega: Omega,
    /// Most FP rate allowed at the upper threshold, per level.
    pub fp_target: f32,
    /// Most share of close positives the lower threshold may reject.
    pub fn_target: f32,
    /// The lower threshold applies closer than this, m (the release: 1.0 m).
    pub reject_distance_m: f32,
    /// Decide at once closer than this, m; `None` takes the first band's end (1.5 m).
    pub decide_distance_m: Option<f32>,
    /// Thresholds 0..=this are tabulated and plotted.
    pub max_threshold: u32,
    /// Fit the upper thresholds on the negatives facing a same-category look-alike only (the
    /// views f_switch is asked about: it runs only with a goal-class detection in view)
    /// instead of on every negative.
    pub lookalike_negatives: bool,
    /// Make the upper threshold non-decreasing with distance (each band's at least the
    /// closer bands'): the paper's f_switch, whose upper threshold falls as the agent closes
    /// in, never confirms on fewer matches from farther away.
    pub monotone: bool,
    /// With approach sequences: most share of train look-alike approaches the approach fit
    /// may end confirmed ([`crate::approach`]).
    pub max_lookalike_approaches_confirmed: f32,
    /// With approach sequences: the agent's d is the views' footprint distance less this, m
    /// (the release measures d to the goal dilated by `disk(10)`: 0.5 m).
    pub agent_reach_m: f32,
}

impl Default for CalibrateOptions {
    fn default() -> Self {
        CalibrateOptions {
            omega: Omega::Whole,
            fp_target: 0.05,
            fn_target: 0.05,
            reject_distance_m: 1.0,
            decide_distance_m: None,
            max_threshold: 300,
            lookalike_negatives: false,
            monotone: false,
            max_lookalike_approaches_confirmed: 0.05,
            agent_reach_m: 0.5,
        }
    }
}

/// Confusion rates at one threshold.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Rates {
    pub tp: f32,
    pub tn: f32,
    pub fn_: f32,
    pub fp: f32,
    pub positives: usize,
    pub negatives: usize,
}

/// ω values of one group of pairs, by class.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Samples {
    pub positive: Vec<u32>,
    pub negative: Vec<u32>,
}

impl Samples {
    pub fn push(&mut self, label: Label, omega: u32) {
        match label {
            Label::Positive => self.positive.push(omega),
            Label::Negative => self.negative.push(omega),
        }
    }

    /// Rates with "positive" meaning ω > `threshold`.
    pub fn rates(&self, threshold: f32) -> Rates {
        let share = |v: &[u32]| {
            if v.is_empty() {
                f32::NAN
            } else {
                v.iter().filter(|&&w| w as f32 > threshold).count() as f32 / v.len() as f32
            }
        };
        let (tp, fp) = (share(&self.positive), share(&self.negative));
        Rates {
            tp,
            tn: 1.0 - fp,
            fn_: 1.0 - tp,
            fp,
            positives: self.positive.len(),
            negatives: self.negative.len(),
        }
    }

    /// Area under the ROC curve: P(ω of a positive > ω of a negative), ties counting half.
    pub fn auc(&self) -> f32 {
        if self.positive.is_empty() || self.negative.is_empty() {
            return f32::NAN;
        }
        let mut neg = self.negative.clone();
        neg.sort_unstable();
        let mut sum = 0.0f64;
        for &p in &self.positive {
            let below = neg.partition_point(|&n| n < p);
            let equal = neg.partition_point(|&n| n <= p) - below;
            sum += below as f64 + 0.5 * equal as f64;
        }
        (sum / (self.positive.len() * neg.len()) as f64) as f32
    }
}

/// The smallest integer threshold whose FP rate (negatives with ω > t) is ≤ `fp_target`.
pub fn fit_upper(negatives: &[u32], fp_target: f32) -> u32 {
    if negatives.is_empty() {
        return 0;
    }
    let mut v = negatives.to_vec();
    v.sort_unstable();
    let allowed = (fp_target as f64 * v.len() as f64 + 1e-9).floor() as usize;
    // At most `allowed` values may exceed t: t = the (n − allowed)-th smallest value.
    if allowed >= v.len() {
        return 0;
    }
    v[v.len() - allowed - 1]
}

/// The largest integer threshold rejecting (ω < t) at most `fn_target` of `positives`.
pub fn fit_lower(positives: &[u32], fn_target: f32) -> u32 {
    if positives.is_empty() {
        return 0;
    }
    let mut v = positives.to_vec();
    v.sort_unstable();
    let allowed = (fn_target as f64 * v.len() as f64 + 1e-9).floor() as usize;
    if allowed >= v.len() {
        return v[v.len() - 1] + 1;
    }
    // ω < t for at most `allowed` values: t = the (allowed + 1)-th smallest value.
    v[allowed]
}

/// A labelled set of pairs with the bands to read them with.
#[derive(Clone, Debug)]
pub struct PairSet {
    pub info: EvalInfo,
    pub pairs: Vec<PairScore>,
    pub dir: PathBuf,
}

impl PairSet {
    /// The level bands of `self`, which `other` must share (a fit on one, scored on the other).
    pub fn common_levels(&self, other: &PairSet) -> Result<Vec<LevelBand>, ReidError> {
        if self.info.levels != other.info.levels {
            return Err(ReidError::Other(format!(
                "{} and {}: the datasets use different level bands",
                self.dir.display(),
                other.dir.display()
            )));
        }
        Ok(self.info.levels.clone())
    }

    pub fn read(dir: &Path) -> Result<PairSet, ReidError> {
        let (info, pairs) = read_eval(dir)?;
        Ok(PairSet {
            info,
            pairs,
            dir: dir.to_path_buf(),
        })
    }

    /// ω samples per level (and `None` = all levels), optionally only the negatives with a
    /// candidate (a same-category instance in view: the ones f_switch is asked about).
    pub fn samples(&self, omega: Omega, candidate_only: bool) -> BTreeMap<Option<Level>, Samples> {
        let mut out: BTreeMap<Option<Level>, Samples> = BTreeMap::new();
        for p in &self.pairs {
            if candidate_only && p.label == Label::Negative && p.candidate_id.is_none() {
                continue;
            }
            if let Some(w) = omega.of(p) {
                out.entry(Some(p.level)).or_default().push(p.label, w);
                out.entry(None).or_default().push(p.label, w);
            }
        }
        out
    }
}

/// One row of the rates table: a level, a threshold rule, the rates.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RateRow {
    pub split: String,
    pub omega: Omega,
    pub level: Option<Level>,
    pub rule: String,
    pub rates: Rates,
}

/// f_switch's decisions on a class at one level: shares exploited, verified, rejected.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Decisions {
    pub exploit: f32,
    pub verify: f32,
    pub reject: f32,
    pub count: usize,
}

/// Decisions per level and class under a thresholds file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DecisionRow {
    pub rule: String,
    pub level: Level,
    pub label: Label,
    pub decisions: Decisions,
}

/// What the calibration found (also `report.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CalibrationReport {
    pub train: PathBuf,
    pub val: PathBuf,
    pub matcher: String,
    pub options: CalibrateOptions,
    pub levels: Vec<LevelBand>,
    /// Fitted upper threshold per level.
    pub upper_per_level: BTreeMap<Level, u32>,
    pub lower_matches: u32,
    pub close_positives_train: usize,
    pub thresholds: SwitchThresholds,
    /// Val (and train) rates at the fitted and released rules, and at fixed 60 and 100.
    pub rates: Vec<RateRow>,
    /// Val decisions under the fitted and the released thresholds.
    pub decisions: Vec<DecisionRow>,
    /// Val lower-rule figures: share of close positives / negatives with ω < lower, per rule.
    pub lower_rule: Vec<(String, f32, f32, usize, usize)>,
    /// AUC per ω variant, split and level (`None` = all): separability of positives from all
    /// negatives, and from the negatives with a candidate in view (the fair comparison: the
    /// restricted ω are 0 on views without one).
    pub auc: Vec<(String, Omega, Option<Level>, f32, f32)>,
    /// With approach sequences: the approach fit and every rule's approach outcomes.
    #[serde(default)]
    pub approach: Option<crate::approach::ApproachReport>,
    /// With approach sequences carrying `score_sum`: Mod-IIN's summed-confidence threshold
    /// under the same bound ([`crate::mod_iin_fit`]).
    #[serde(default)]
    pub mod_iin: Option<crate::mod_iin_fit::ModIinReport>,
    /// Why Mod-IIN's threshold was not fitted, when it was not.
    #[serde(default)]
    pub mod_iin_skipped: Option<String>,
}

/// Why [`CalibrationReport::mod_iin`] is empty without sequences.
const MOD_IIN_NEEDS_SEQUENCES: &str =
    "it is fitted on approach sequences (--train-sequences, --val-sequences)";

/// Over the pairs that have an ω: (positives, negatives, positives with `hit`, negatives with
/// `hit`).
fn count_by_label<'a>(
    pairs: impl Iterator<Item = &'a PairScore>,
    omega: Omega,
    hit: impl Fn(&PairScore, u32) -> bool,
) -> (usize, usize, usize, usize) {
    let (mut pos, mut neg, mut pos_hit, mut neg_hit) = (0, 0, 0, 0);
    for p in pairs {
        let Some(w) = omega.of(p) else { continue };
        let h = hit(p, w) as usize;
        match p.label {
            Label::Positive => (pos, pos_hit) = (pos + 1, pos_hit + h),
            Label::Negative => (neg, neg_hit) = (neg + 1, neg_hit + h),
        }
    }
    (pos, neg, pos_hit, neg_hit)
}

/// `a / n`, NaN when there is nothing to divide.
fn share(a: usize, n: usize) -> f32 {
    if n == 0 {
        f32::NAN
    } else {
        a as f32 / n as f32
    }
}

/// Rates of `pairs` when each pair is judged against `threshold_of(pair)`.
fn rates_by_rule(
    pairs: &[PairScore],
    omega: Omega,
    level: Option<Level>,
    threshold_of: &dyn Fn(&PairScore) -> f32,
) -> Rates {
    let selected = pairs.iter().filter(|p| level.is_none_or(|l| l == p.level));
    let (pos, neg, tp, fp) = count_by_label(selected, omega, |p, w| w as f32 > threshold_of(p));
    let (tp, fp) = (share(tp, pos), share(fp, neg));
    Rates {
        tp,
        tn: 1.0 - fp,
        fn_: 1.0 - tp,
        fp,
        positives: pos,
        negatives: neg,
    }
}

/// f_switch (paper eq. 3, release order) on one view seen at distance d: exploit above the
/// upper threshold; within the decide distance reject otherwise; beyond it verify.
fn decide(t: &SwitchThresholds, omega: u32, d_m: f32) -> usize {
    if omega as f32 > t.upper_at(d_m) {
        0
    } else if d_m < t.decide_distance_m {
        2
    } else {
        1
    }
}

fn decisions(
    pairs: &[PairScore],
    omega: Omega,
    t: &SwitchThresholds,
    rule: &str,
) -> Vec<DecisionRow> {
    let mut acc: BTreeMap<(Level, Label), [usize; 3]> = BTreeMap::new();
    for p in pairs {
        if let Some(w) = omega.of(p) {
            acc.entry((p.level, p.label)).or_default()[decide(t, w, p.distance_m)] += 1;
        }
    }
    acc.into_iter()
        .map(|((level, label), c)| {
            let n = c.iter().sum::<usize>().max(1) as f32;
            DecisionRow {
                rule: rule.into(),
                level,
                label,
                decisions: Decisions {
                    exploit: c[0] as f32 / n,
                    verify: c[1] as f32 / n,
                    reject: c[2] as f32 / n,
                    count: c.iter().sum(),
                },
            }
        })
        .collect()
}

/// Train and val must come from disjoint houses (else val scores are train scores): the
/// first scene in both is an error naming both folders. Checked for the per-view sets and
/// for the approach sequences.
pub fn disjoint_houses(train: &PairSet, val: &PairSet) -> Result<(), ReidError> {
    let train_scenes: std::collections::BTreeSet<&str> =
        train.pairs.iter().map(|p| p.scene.as_str()).collect();
    match val
        .pairs
        .iter()
        .find(|p| train_scenes.contains(p.scene.as_str()))
    {
        Some(shared) => Err(ReidError::Other(format!(
            "{} and {}: scene {} is in both train and val; fit and score on disjoint houses",
            train.dir.display(),
            val.dir.display(),
            shared.scene
        ))),
        None => Ok(()),
    }
}

/// Fits the thresholds on `train`, scores `val`, and returns the report (nothing written).
#[expect(
    clippy::too_many_lines,
    reason = "the fit's steps (the upper threshold per level, the lower one, then rates, decisions and AUC on val and train) share the pair sets and read in order"
)]
pub fn fit(
    train: &PairSet,
    val: &PairSet,
    options: &CalibrateOptions,
) -> Result<CalibrationReport, ReidError> {
    let omega = options.omega;
    let levels = train.common_levels(val)?;
    disjoint_houses(train, val)?;
    if omega == Omega::Box && train.pairs.iter().any(|p| p.omega_box.is_none()) {
        return Err(ReidError::Other(format!(
            "{}: omega box needs an evaluation run with --mask",
            train.dir.display()
        )));
    }
    let samples = train.samples(omega, options.lookalike_negatives);
    let mut upper_per_level = BTreeMap::new();
    let mut upper = Vec::new();
    let mut floor = 0;
    for b in &levels {
        let s = samples.get(&Some(b.level)).cloned().unwrap_or_default();
        if s.negative.is_empty() {
            return Err(ReidError::Other(format!(
                "{}: no negatives at level {} to fit its threshold",
                train.dir.display(),
                b.level
            )));
        }
        let mut t = fit_upper(&s.negative, options.fp_target);
        if options.monotone {
            t = t.max(floor);
            floor = t;
        }
        upper_per_level.insert(b.level, t);
        upper.push([b.min_m, t as f32]);
        upper.push([b.max_m, t as f32]);
    }
    let close: Vec<u32> = train
        .pairs
        .iter()
        .filter(|p| p.label == Label::Positive && p.distance_m < options.reject_distance_m)
        .filter_map(|p| omega.of(p))
        .collect();
    let lower = fit_lower(&close, options.fn_target);
    let decide_distance_m = options
        .decide_distance_m
        .unwrap_or_else(|| levels.first().map_or(1.5, |b| b.max_m));
    let thresholds = SwitchThresholds {
        upper,
        decide_distance_m,
        lower_matches: lower as f32,
        reject_distance_m: options.reject_distance_m,
        source: format!(
            "ieve reid calibrate: train {} ({}, omega {}, FP ≤ {} of {} negatives, close FN ≤ \
             {}{})",
            train.dir.display(),
            train.info.matcher,
            omega.name(),
            options.fp_target,
            if options.lookalike_negatives {
                "look-alike"
            } else {
                "all"
            },
            options.fn_target,
            if options.monotone { ", monotone" } else { "" }
        ),
        ..SwitchThresholds::default()
    };
    thresholds
        .validate("fitted thresholds")
        .map_err(|e| ReidError::Other(e.to_string()))?;
    let released = SwitchThresholds::default();
    let mut rates = Vec::new();
    for (split, set) in [("val", val), ("train", train)] {
        for level in levels.iter().map(|b| Some(b.level)).chain([None]) {
            for (rule, f) in [
                (
                    "fitted",
                    &(|p: &PairScore| thresholds.upper_at(p.distance_m))
                        as &dyn Fn(&PairScore) -> f32,
                ),
                ("released 100/60", &|p: &PairScore| {
                    released.upper_at(p.distance_m)
                }),
                ("fixed 60", &|_: &PairScore| 60.0),
                ("fixed 100", &|_: &PairScore| 100.0),
            ] {
                rates.push(RateRow {
                    split: split.into(),
                    omega,
                    level,
                    rule: rule.into(),
                    rates: rates_by_rule(&set.pairs, omega, level, f),
                });
            }
        }
    }
    let mut decisions_rows = decisions(&val.pairs, omega, &thresholds, "fitted");
    decisions_rows.extend(decisions(&val.pairs, omega, &released, "released 100/60"));
    let mut lower_rule = Vec::new();
    for (rule, t) in [("fitted", &thresholds), ("released 100/60", &released)] {
        let close: Vec<&PairScore> = val
            .pairs
            .iter()
            .filter(|p| p.distance_m < t.reject_distance_m)
            .collect();
        let (pos, neg, pr, nr) = count_by_label(close.into_iter(), omega, |_, w| {
            (w as f32) < t.lower_matches
        });
        lower_rule.push((rule.to_string(), share(pr, pos), share(nr, neg), pos, neg));
    }
    let mut auc = Vec::new();
    for o in Omega::ALL {
        for (split, set) in [("train", train), ("val", val)] {
            if set.pairs.iter().any(|p| o.of(p).is_none()) {
                continue;
            }
            let all = set.samples(o, false);
            let hard = set.samples(o, true);
            for level in levels.iter().map(|b| Some(b.level)).chain([None]) {
                let a = all.get(&level).map_or(f32::NAN, Samples::auc);
                let h = hard.get(&level).map_or(f32::NAN, Samples::auc);
                auc.push((split.to_string(), o, level, a, h));
            }
        }
    }
    Ok(CalibrationReport {
        train: train.dir.clone(),
        val: val.dir.clone(),
        matcher: train.info.matcher.clone(),
        options: options.clone(),
        levels,
        upper_per_level,
        lower_matches: lower,
        close_positives_train: close.len(),
        thresholds,
        rates,
        decisions: decisions_rows,
        lower_rule,
        auc,
        approach: None,
        mod_iin: None,
        mod_iin_skipped: Some(MOD_IIN_NEEDS_SEQUENCES.into()),
    })
}

fn pct(v: f32) -> String {
    if v.is_nan() {
        "–".into()
    } else {
        format!("{:.1}", v * 100.0)
    }
}

fn level_name(l: Option<Level>) -> &'static str {
    l.map_or("all", Level::name)
}

/// The Fig. 6 table: rates per level at a few thresholds.
pub fn curve_table(set: &PairSet, omega: Omega, thresholds: &[u32]) -> String {
    let samples = set.samples(omega, false);
    let mut s = String::from("| level | threshold | TP | TN | FN | FP | positives | negatives |\n");
    s += "|---|---:|---:|---:|---:|---:|---:|---:|\n";
    for (level, smp) in &samples {
        for &t in thresholds {
            let r = smp.rates(t as f32);
            s += &format!(
                "| {} | {t} | {} | {} | {} | {} | {} | {} |\n",
                level_name(*level),
                pct(r.tp),
                pct(r.tn),
                pct(r.fn_),
                pct(r.fp),
                r.positives,
                r.negatives
            );
        }
    }
    s
}

/// The report as markdown.
#[expect(
    clippy::too_many_lines,
    reason = "one markdown report written section by section"
)]
pub fn report_markdown(r: &CalibrationReport, train: &PairSet, val: &PairSet) -> String {
    let mut s = String::new();
    s += "# Re-ID calibration of f_switch\n\n";
    s += &format!(
        "Matcher `{}`, ω = `{}`; train `{}` ({} pairs), val `{}` ({} pairs). Rates are within \
         each class (TP = positives with ω above the threshold / positives; FP = negatives \
         above it / negatives), in percent.\n\n",
        r.matcher,
        r.options.omega.name(),
        r.train.display(),
        train.pairs.len(),
        r.val.display(),
        val.pairs.len()
    );
    s += "## Fitted thresholds (train)\n\n| level | band (m) | upper threshold |\n|---|---|---:|\n";
    for b in &r.levels {
        s += &format!(
            "| {} | [{}, {}) | {} |\n",
            b.level,
            b.min_m,
            b.max_m,
            r.upper_per_level.get(&b.level).copied().unwrap_or(0)
        );
    }
    s += &format!(
        "\nUpper: smallest threshold with train FP ≤ {} ({}{}). Lower: {} (rejects at most {} of \
         the {} train positives closer than {} m). Decide distance {} m. Released rule: 60 below \
         1.5 m, 100 beyond; lower 60 within 1.0 m.\n\n",
        r.options.fp_target,
        if r.options.lookalike_negatives {
            "negatives facing a look-alike"
        } else {
            "all negatives"
        },
        if r.options.monotone {
            "; non-decreasing with distance"
        } else {
            ""
        },
        r.lower_matches,
        r.options.fn_target,
        r.close_positives_train,
        r.options.reject_distance_m,
        r.thresholds.decide_distance_m
    );
    s += "## Val rates: fitted vs released\n\n| split | level | rule | TP | TN | FN | FP | pos | neg |\n|---|---|---|---:|---:|---:|---:|---:|---:|\n";
    for row in &r.rates {
        s += &format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            row.split,
            level_name(row.level),
            row.rule,
            pct(row.rates.tp),
            pct(row.rates.tn),
            pct(row.rates.fn_),
            pct(row.rates.fp),
            row.rates.positives,
            row.rates.negatives
        );
    }
    s += "\n## Val decisions of f_switch (share of views)\n\n| rule | level | label | exploit | verify | reject | n |\n|---|---|---|---:|---:|---:|---:|\n";
    for d in &r.decisions {
        s += &format!(
            "| {} | {} | {:?} | {} | {} | {} | {} |\n",
            d.rule,
            d.level,
            d.label,
            pct(d.decisions.exploit),
            pct(d.decisions.verify),
            pct(d.decisions.reject),
            d.decisions.count
        );
    }
    s += "\n## Val lower rule (views closer than the reject distance)\n\n| rule | positives rejected | negatives rejected | positives | negatives |\n|---|---:|---:|---:|---:|\n";
    for (rule, p, n, np, nn) in &r.lower_rule {
        s += &format!("| {rule} | {} | {} | {np} | {nn} |\n", pct(*p), pct(*n));
    }
    s += "\n## Separability: AUC of ω\n\nP(ω of a positive > ω of a negative). The restricted ω \
          (`in-mask`, `box`) are 0 on views without a candidate (no same-category instance in \
          view), which flatters them against all negatives; the second column keeps only the \
          negatives with a candidate — the views f_switch is actually asked about.\n\n\
          | split | ω | level | AUC all negatives | AUC negatives with a candidate |\n|---|---|---|---:|---:|\n";
    for (split, o, level, a, h) in &r.auc {
        s += &format!(
            "| {split} | {} | {} | {:.3} | {:.3} |\n",
            o.name(),
            level_name(*level),
            a,
            h
        );
    }
    let best = |split: &str| {
        r.auc
            .iter()
            .filter(|(sp, _, l, _, h)| sp == split && l.is_none() && !h.is_nan())
            .max_by(|a, b| a.4.total_cmp(&b.4))
            .map(|(_, o, _, _, h)| format!("`{}` (AUC {h:.3})", o.name()))
            .unwrap_or_else(|| "–".into())
    };
    s += &format!(
        "\nBest-separating ω over all levels, against negatives with a candidate: train {}, \
         val {}.\n\n",
        best("train"),
        best("val")
    );
    let ticks = [0, 20, 40, 60, 80, 100, 150, 200, 300];
    s += "## Fig. 6 table (val)\n\n";
    s += &curve_table(val, r.options.omega, &ticks);
    s += "\n## Fig. 6 table (train)\n\n";
    s += &curve_table(train, r.options.omega, &ticks);
    if let Some(a) = &r.approach {
        s += "\n";
        s += &crate::approach::markdown(a);
    }
    s += "\n";
    s += &crate::mod_iin_fit::markdown(r.mod_iin.as_ref(), r.mod_iin_skipped.as_deref());
    s
}

/// What the calibration wrote.
#[derive(Clone, Debug)]
pub struct CalibrateOutput {
    pub report: CalibrationReport,
    pub files: Vec<PathBuf>,
}

/// `ieve reid omega`: the ω (`omega`) of a pairs folder by level — positives, and the
/// negatives facing a same-category look-alike — for the synthetic-ω experiment
/// ([`ieve_agent::synthetic`]).
pub fn omega_distributions(
    set: &PairSet,
    omega: Omega,
) -> Result<ieve_agent::synthetic::OmegaDistributions, ReidError> {
    let band = |l: Level| {
        set.info
            .levels
            .iter()
            .find(|b| b.level == l)
            .map(|b| b.max_m)
            .ok_or_else(|| {
                ReidError::Spec(format!(
                    "{}: no {} band in the evaluation's levels",
                    set.dir.display(),
                    l.name()
                ))
            })
    };
    let mut positives: [Vec<u32>; 3] = Default::default();
    let mut negatives: [Vec<u32>; 3] = Default::default();
    for p in &set.pairs {
        let Some(w) = omega.of(p) else { continue };
        let l = Level::ALL.iter().position(|&l| l == p.level).unwrap_or(2);
        match (p.label, p.negative_kind) {
            (Label::Positive, _) => positives[l].push(w),
            (Label::Negative, Some(NegativeKind::Lookalike)) => negatives[l].push(w),
            _ => {}
        }
    }
    let d = ieve_agent::synthetic::OmegaDistributions {
        format: ieve_agent::synthetic::OMEGA_FORMAT.into(),
        source: format!(
            "{} ({}, ω {}, {} pairs)",
            set.dir.display(),
            set.info.matcher,
            omega.name(),
            set.pairs.len()
        ),
        band_edges_m: [band(Level::Easy)?, band(Level::Medium)?],
        positives,
        negatives,
    };
    d.validate()
        .map_err(|m| ReidError::Spec(format!("{}: {m}", set.dir.display())))?;
    Ok(d)
}

/// `ieve reid calibrate`: fits on `train`, scores `val`, writes `thresholds.json`,
/// `report.md`, `report.json` and the Fig. 6 plots into `out`. With `sequences` (evaluated
/// approach sequences of train and val) also the approach fit, `thresholds-approach.json`, and
/// Mod-IIN's summed-confidence threshold under the same bound, `mod-iin-threshold.json` (when
/// the sequences' pairs carry `score_sum`).
pub fn calibrate(
    train_dir: &Path,
    val_dir: &Path,
    sequences: Option<(&Path, &Path)>,
    out: &Path,
    options: &CalibrateOptions,
) -> Result<CalibrateOutput, ReidError> {
    let train = PairSet::read(train_dir)?;
    let val = PairSet::read(val_dir)?;
    let mut report = fit(&train, &val, options)?;
    if let Some((st, sv)) = sequences {
        let (st, sv) = (PairSet::read(st)?, PairSet::read(sv)?);
        disjoint_houses(&st, &sv)?;
        report.approach = Some(crate::approach::calibrate_approaches(
            &st,
            &sv,
            options.omega,
            options.agent_reach_m,
            &report.thresholds,
            options.max_lookalike_approaches_confirmed,
        )?);
        report.mod_iin = crate::mod_iin_fit::calibrate_mod_iin(
            &st,
            &sv,
            options.max_lookalike_approaches_confirmed,
        )?;
        report.mod_iin_skipped = report.mod_iin.is_none().then(|| {
            "the sequences' pairs carry no score_sum (evaluated before it was recorded): rerun \
             `ieve reid evaluate` on them"
                .into()
        });
    }
    std::fs::create_dir_all(out).map_err(|e| crate::record::io_err(out, e))?;
    let mut files = Vec::new();
    let t_path = out.join("thresholds.json");
    report
        .thresholds
        .write(&t_path)
        .map_err(|e| ReidError::Other(e.to_string()))?;
    files.push(t_path);
    if let Some(a) = &report.approach {
        let p = out.join("thresholds-approach.json");
        a.thresholds
            .write(&p)
            .map_err(|e| ReidError::Other(e.to_string()))?;
        files.push(p);
    }
    if let Some(m) = &report.mod_iin {
        let p = out.join("mod-iin-threshold.json");
        m.threshold
            .write(&p)
            .map_err(|e| ReidError::Other(e.to_string()))?;
        files.push(p);
    }
    for (split, set) in [("train", &train), ("val", &val)] {
        for o in Omega::ALL {
            if set.pairs.iter().any(|p| o.of(p).is_none()) {
                continue;
            }
            let fitted: Vec<(Level, u32)> = if o == options.omega {
                report
                    .upper_per_level
                    .iter()
                    .map(|(l, t)| (*l, *t))
                    .collect()
            } else {
                Vec::new()
            };
            let svg = crate::plot::fig6_svg(
                &format!("{} · {split} · ω {}", report.matcher, o.name()),
                &set.samples(o, false),
                &report.levels,
                options.max_threshold,
                &fitted,
            );
            let p = out.join(format!("fig6-{split}-{}.svg", o.name()));
            write_atomic(&p, svg.as_bytes())?;
            files.push(p);
        }
    }
    let md = out.join("report.md");
    write_atomic(&md, report_markdown(&report, &train, &val).as_bytes())?;
    files.push(md);
    let js = out.join("report.json");
    write_json(&js, &report)?;
    files.push(js);
    Ok(CalibrateOutput { report, files })
}
