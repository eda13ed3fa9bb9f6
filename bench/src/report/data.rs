//! The report as data: [`Report::build`], a pure function of the plan, the variants' records
//! and the invocations' sessions; the writers ([`super::markdown`], [`super::files`]) only
//! format it.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

use ieve_sim::metrics::spl;
use serde::Serialize;

use crate::record::{self, EpisodeKey, EpisodeRecord, Mode, RunPlan, Session};
use crate::stats::{
    Estimate, PairedTable, mcnemar_exact, mean_t, newcombe_paired, newcombe_unpaired, wilson,
};
use crate::suite::{Metric, OrderingClaim, PaperNumbers, Variant};
use crate::taxonomy::{self, Outcome};

/// The variants' records as [`crate::runner::collect`] returns them: per variant (suite
/// order), its records by episode.
pub type Collected = [(String, BTreeMap<EpisodeKey, EpisodeRecord>)];

/// Everything `report.md`, `results.json`, `cost.json`, `plots/` and `gallery/` show.
#[derive(Clone, Debug)]
pub struct Report {
    pub header: Header,
    /// One row per variant, suite order.
    pub rows: Vec<Row>,
    /// The suite's orderings, in its order.
    pub orderings: Vec<OrderingResult>,
    /// Episodes per decisive event, per variant with decisions (see [`taxonomy`]).
    pub taxonomy: BTreeMap<String, BTreeMap<Outcome, usize>>,
    /// The taxonomy as a table (`None` when no variant has decisions).
    pub taxonomy_table: Option<TaxonomyTable>,
    /// By distance, category, look-alikes.
    pub breakdowns: Vec<Breakdown>,
    /// Mean steps per episode in each mode ([`Mode::ALL`] order), per variant with modes.
    pub mode_steps: Vec<(String, Vec<f64>)>,
    /// Per navigation variant with a recorded trajectory: the episodes drawn.
    pub gallery: Vec<GalleryVariant>,
    /// Errored records, in variant then episode order.
    pub errors: Vec<ErrorLine>,
    /// (variant, episode) pairs of the plan without a record.
    pub missing: usize,
    /// The wall-clock part.
    pub cost: CostSection,
}

/// The run: what the report's first paragraph says.
#[derive(Clone, Debug)]
pub struct Header {
    pub suite: String,
    pub description: String,
    /// The plan's episodes file or split folder, its scenes folder.
    pub episodes_path: PathBuf,
    pub scenes: Option<PathBuf>,
    pub limit: Option<usize>,
    /// Episodes of this run (the shard's), and after the limit before sharding.
    pub planned: usize,
    pub total_episodes: usize,
}

/// One variant's row of the table.
#[derive(Clone, Debug, Serialize)]
pub struct Row {
    pub variant: String,
    pub label: String,
    pub reference: bool,
    /// Episodes with a record (errored ones included), planned, with an error.
    pub episodes: usize,
    pub planned: usize,
    pub errors: usize,
    pub success: Estimate,
    pub success_1m: Estimate,
    pub spl: Estimate,
    pub spl_1m: Estimate,
    pub soft_spl: Estimate,
    /// Over episodes without error.
    pub steps: Estimate,
    pub paper: Option<PaperNumbers>,
}

/// One ordering of the paper, tested on ours.
#[derive(Clone, Debug, Serialize)]
pub struct OrderingResult {
    pub claim: String,
    pub better: String,
    pub worse: String,
    pub metric: Metric,
    pub paper_better: Option<f64>,
    pub paper_worse: Option<f64>,
    /// Success measures: the paper's difference better − worse with Newcombe's interval for
    /// independent samples of its episode counts (how precise the paper's own claim is).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub paper_difference: Option<Estimate>,
    /// Ours: means over the shared episodes, and the paired difference (better − worse).
    pub ours_better: f64,
    pub ours_worse: f64,
    /// Paired difference better − worse: Newcombe's interval for the success measures,
    /// Student's t for the others.
    pub difference: Estimate,
    /// Success measures: the paired 2×2 table (first = better) and the exact McNemar p.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub table: Option<PairedTable>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mcnemar_p: Option<f64>,
    pub verdict: Verdict,
}

/// What our difference says about the paper's ordering.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// Our difference is in the paper's direction and its 95% interval excludes 0.
    Holds,
    /// In the paper's direction, interval includes 0.
    SameDirectionNotSignificant,
    /// No difference at all.
    Tie,
    /// Against the paper's direction, interval includes 0.
    OppositeNotSignificant,
    /// Against the paper's direction, interval excludes 0.
    Reversed,
    /// No episode run by both variants.
    NotEvaluable,
}

impl Verdict {
    pub fn text(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::SameDirectionNotSignificant => "same direction, not significant",
            Verdict::Tie => "tie",
            Verdict::OppositeNotSignificant => "opposite direction, not significant",
            Verdict::Reversed => "reversed",
            Verdict::NotEvaluable => "not evaluable",
        }
    }

    /// From a paired difference better − worse and, for binary outcomes, the exact McNemar p:
    /// significant when the interval excludes 0 and p < 0.05 (at small n Newcombe's interval
    /// can exclude 0 where the exact test does not reject; both must agree).
    pub fn of(d: &Estimate, mcnemar_p: Option<f64>) -> Verdict {
        if d.n == 0 {
            return Verdict::NotEvaluable;
        }
        let test_agrees = mcnemar_p.is_none_or(|p| p < 0.05);
        match d.ci95 {
            Some([lo, _]) if lo > 0.0 && test_agrees => Verdict::Holds,
            Some([_, hi]) if hi < 0.0 && test_agrees => Verdict::Reversed,
            _ if d.value > 0.0 => Verdict::SameDirectionNotSignificant,
            _ if d.value < 0.0 => Verdict::OppositeNotSignificant,
            _ => Verdict::Tie,
        }
    }
}

/// The taxonomy table: one row per decisive event that occurs ([`Outcome::ALL`] order), one
/// column per variant with decisions (suite order).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TaxonomyTable {
    pub variants: Vec<String>,
    /// Per event: per variant, (episodes with that event, episodes classified).
    pub rows: Vec<(Outcome, Vec<(usize, usize)>)>,
}

/// A breakdown: group name → Success@1m per variant.
#[derive(Clone, Debug)]
pub struct Breakdown {
    pub title: &'static str,
    /// Its plot, under `plots/`.
    pub file: &'static str,
    pub groups: Vec<String>,
    /// Per variant (suite order): per group (`None`: no episode of the variant in it).
    pub cells: Vec<(String, Vec<Option<Estimate>>)>,
}

/// One navigation variant's gallery: the first two successes and failures (Success@1m, by
/// episode order) with a recorded trajectory.
#[derive(Clone, Debug)]
pub struct GalleryVariant {
    pub variant: String,
    pub entries: Vec<GalleryEntry>,
}

/// One episode drawn in the gallery.
#[derive(Clone, Debug)]
pub struct GalleryEntry {
    pub scene_id: String,
    /// [`ieve_sim::episode::scene_basename`] of the scene id.
    pub scene: String,
    pub episode_id: String,
    pub category: String,
    pub start_geodesic_m: f32,
    /// Success@1m.
    pub success: bool,
    pub trajectory_xz_m: Vec<[f32; 2]>,
    /// Its file under `gallery/`.
    pub file: String,
}

/// An errored record.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ErrorLine {
    pub variant: String,
    pub scene_id: String,
    pub episode_id: String,
    pub error: String,
}

/// Cost parts, in the order of `Cost`'s fields.
pub const COST_PARTS: [&str; 7] = [
    "render",
    "physics",
    "mapping",
    "planning",
    "matching",
    "perception",
    "other",
];

/// The wall-clock section.
#[derive(Clone, Debug)]
pub struct CostSection {
    /// Per variant with an episode without error (suite order).
    pub variants: Vec<CostRow>,
    /// Mean wall seconds per episode in each mode ([`Mode::ALL`] order), per variant with
    /// mode timings.
    pub mode_secs: Vec<(String, Vec<f64>)>,
    /// The invocations of `bench run` (`sessions.jsonl`).
    pub sessions: Vec<Session>,
}

/// One variant's mean wall time, over its episodes without error.
#[derive(Clone, Debug, PartialEq)]
pub struct CostRow {
    pub variant: String,
    pub episodes: usize,
    pub mean_secs_per_episode: f64,
    /// 3600 / the mean (0 when the mean is 0).
    pub episodes_per_hour_per_worker: f64,
    /// Mean seconds per part, [`COST_PARTS`] order.
    pub parts: [f64; 7],
}

impl Report {
    /// The report of a run: `collected` = the plan's variants' records
    /// ([`crate::runner::collect`]), `sessions` = `sessions.jsonl`.
    pub fn build(plan: &RunPlan, collected: &Collected, sessions: Vec<Session>) -> Report {
        let suite = &plan.suite;
        let planned = plan.episode_keys.len();
        let rows: Vec<Row> = suite
            .variants
            .iter()
            .zip(collected)
            .map(|(v, (_, recs))| row(v, recs, v.episode_indices(planned).len()))
            .collect();
        let by_variant: BTreeMap<&str, &BTreeMap<EpisodeKey, EpisodeRecord>> =
            collected.iter().map(|(n, r)| (n.as_str(), r)).collect();
        let orderings: Vec<OrderingResult> = suite
            .orderings
            .iter()
            .map(|c| {
                ordering(c, &by_variant, |name| {
                    suite.variant(name).and_then(|v| v.paper.clone())
                })
            })
            .collect();
        let named: Vec<(String, &BTreeMap<EpisodeKey, EpisodeRecord>)> = suite
            .variants
            .iter()
            .zip(collected)
            .map(|(v, (_, r))| (v.name.clone(), r))
            .collect();
        let taxonomy = taxonomy_tables(collected);
        let taxonomy_table = taxonomy_table(suite.variants.iter().map(|v| &v.name), &taxonomy);
        let errors = collected
            .iter()
            .flat_map(|(_, r)| r.values())
            .filter_map(|r| {
                r.result.error.as_ref().map(|e| ErrorLine {
                    variant: r.variant.clone(),
                    scene_id: r.result.scene_id.clone(),
                    episode_id: r.result.episode_id.clone(),
                    error: e.clone(),
                })
            })
            .collect();
        let missing = rows.iter().map(|r| r.planned - r.episodes).sum();
        Report {
            header: Header {
                suite: suite.name.clone(),
                description: suite.description.clone(),
                episodes_path: plan.episodes.clone(),
                scenes: plan.scenes.clone(),
                limit: plan.limit,
                planned,
                total_episodes: plan.total_episodes,
            },
            breakdowns: breakdowns(&named),
            mode_steps: mode_steps(&named),
            gallery: gallery(plan, collected),
            cost: cost(plan, collected, sessions),
            rows,
            orderings,
            taxonomy,
            taxonomy_table,
            errors,
            missing,
        }
    }
}

/// The decisive event of a record of an agent with decisions: recomputed from its trace (so
/// the report follows the current [`taxonomy::classify`]); errored records are
/// [`Outcome::Errored`]; `None` for records without a trace.
fn outcome(r: &EpisodeRecord) -> Option<Outcome> {
    if r.result.error.is_some() {
        return r.outcome.map(|_| Outcome::Errored);
    }
    r.trace.as_ref().map(|t| taxonomy::classify(&r.result, t))
}

/// Episodes per decisive event, per variant with any.
fn taxonomy_tables(collected: &Collected) -> BTreeMap<String, BTreeMap<Outcome, usize>> {
    collected
        .iter()
        .filter_map(|(name, recs)| {
            let t = taxonomy::tally(recs.values().filter_map(outcome));
            (!t.is_empty()).then(|| (name.clone(), t))
        })
        .collect()
}

/// The tables as one: columns in `order` (the suite's variants), rows the events that occur.
fn taxonomy_table<'a>(
    order: impl Iterator<Item = &'a String>,
    tables: &BTreeMap<String, BTreeMap<Outcome, usize>>,
) -> Option<TaxonomyTable> {
    if tables.is_empty() {
        return None;
    }
    let variants: Vec<String> = order.filter(|n| tables.contains_key(*n)).cloned().collect();
    let rows = Outcome::ALL
        .into_iter()
        .filter(|o| tables.values().any(|t| t.contains_key(o)))
        .map(|o| {
            let cells = variants
                .iter()
                .map(|n| {
                    let t = &tables[n];
                    (t.get(&o).copied().unwrap_or(0), t.values().sum())
                })
                .collect();
            (o, cells)
        })
        .collect();
    Some(TaxonomyTable { variants, rows })
}

/// The measure `m` of a record (errored records score 0, like `Summary`).
fn metric_value(r: &EpisodeRecord, m: Metric) -> f64 {
    if r.result.error.is_some() {
        return 0.0;
    }
    let res = &r.result;
    let d0 = res.start_distance_m.unwrap_or(0.0);
    f64::from(match m {
        Metric::Success => res.success,
        Metric::Success1m => res.success_1m,
        Metric::Spl => res.spl,
        Metric::Spl1m => spl(res.success_1m, d0, res.path_length_m),
        Metric::SoftSpl => res.soft_spl,
    })
}

fn estimate(records: &[&EpisodeRecord], m: Metric) -> Estimate {
    match m {
        Metric::Success | Metric::Success1m => wilson(
            records.iter().filter(|r| metric_value(r, m) > 0.0).count(),
            records.len(),
        ),
        // SPL and SoftSPL lie in [0, 1]: so do their intervals.
        _ => clamp(
            mean_t(
                &records
                    .iter()
                    .map(|r| metric_value(r, m))
                    .collect::<Vec<_>>(),
            ),
            0.0,
            1.0,
        ),
    }
}

fn clamp(mut e: Estimate, lo: f64, hi: f64) -> Estimate {
    e.ci95 = e.ci95.map(|[a, b]| [a.clamp(lo, hi), b.clamp(lo, hi)]);
    e
}

fn row(v: &Variant, records: &BTreeMap<EpisodeKey, EpisodeRecord>, planned: usize) -> Row {
    let all: Vec<&EpisodeRecord> = records.values().collect();
    let ok: Vec<f64> = all
        .iter()
        .filter(|r| r.result.error.is_none())
        .map(|r| f64::from(r.result.steps))
        .collect();
    Row {
        variant: v.name.clone(),
        label: v.label.clone(),
        reference: v.agent.is_reference(),
        episodes: all.len(),
        planned,
        errors: all.iter().filter(|r| r.result.error.is_some()).count(),
        success: estimate(&all, Metric::Success),
        success_1m: estimate(&all, Metric::Success1m),
        spl: estimate(&all, Metric::Spl),
        spl_1m: estimate(&all, Metric::Spl1m),
        soft_spl: estimate(&all, Metric::SoftSpl),
        steps: clamp(mean_t(&ok), 0.0, f64::INFINITY),
        paper: v.paper.clone(),
    }
}

fn ordering(
    claim: &OrderingClaim,
    by_variant: &BTreeMap<&str, &BTreeMap<EpisodeKey, EpisodeRecord>>,
    suite_variant: impl Fn(&str) -> Option<PaperNumbers>,
) -> OrderingResult {
    let empty = BTreeMap::new();
    let b = by_variant
        .get(claim.better.as_str())
        .copied()
        .unwrap_or(&empty);
    let w = by_variant
        .get(claim.worse.as_str())
        .copied()
        .unwrap_or(&empty);
    let pairs: Vec<(f64, f64)> = b
        .iter()
        .filter_map(|(k, rb)| {
            w.get(k).map(|rw| {
                (
                    metric_value(rb, claim.metric),
                    metric_value(rw, claim.metric),
                )
            })
        })
        .collect();
    let n = pairs.len().max(1) as f64;
    let binary = matches!(claim.metric, Metric::Success | Metric::Success1m);
    let table = binary.then(|| PairedTable::of(&pairs));
    let difference = match &table {
        Some(t) => newcombe_paired(t),
        None => mean_t(&pairs.iter().map(|(x, y)| x - y).collect::<Vec<_>>()),
    };
    let mcnemar_p = table.as_ref().map(mcnemar_exact);
    let paper_difference = match (suite_variant(&claim.better), suite_variant(&claim.worse)) {
        (Some(pb), Some(pw)) if binary => {
            let k = |p: &PaperNumbers| (p.success * p.episodes as f64).round() as usize;
            Some(newcombe_unpaired(
                k(&pb),
                pb.episodes as usize,
                k(&pw),
                pw.episodes as usize,
            ))
        }
        _ => None,
    };
    OrderingResult {
        paper_difference,
        claim: claim.claim.clone(),
        better: claim.better.clone(),
        worse: claim.worse.clone(),
        metric: claim.metric,
        paper_better: suite_variant(&claim.better).and_then(|p| claim.metric.paper_value(&p)),
        paper_worse: suite_variant(&claim.worse).and_then(|p| claim.metric.paper_value(&p)),
        ours_better: pairs.iter().map(|p| p.0).sum::<f64>() / n,
        ours_worse: pairs.iter().map(|p| p.1).sum::<f64>() / n,
        verdict: Verdict::of(&difference, mcnemar_p),
        difference,
        mcnemar_p,
        table,
    }
}

/// Bins of the start geodesic distance, metres.
const DISTANCE_BINS_M: [f32; 6] = [0.0, 2.0, 4.0, 6.0, 8.0, 12.0];

fn distance_bin(d: f32) -> usize {
    DISTANCE_BINS_M.iter().rposition(|&lo| d >= lo).unwrap_or(0)
}

fn distance_bin_name(i: usize) -> String {
    match DISTANCE_BINS_M.get(i + 1) {
        Some(hi) => format!("{:.0}–{:.0} m", DISTANCE_BINS_M[i], hi),
        None => format!("≥ {:.0} m", DISTANCE_BINS_M[i]),
    }
}

fn breakdown(
    title: &'static str,
    file: &'static str,
    variants: &[(String, &BTreeMap<EpisodeKey, EpisodeRecord>)],
    group_of: impl Fn(&EpisodeRecord) -> Option<String>,
    order: impl Fn(&str) -> (usize, String),
) -> Breakdown {
    let mut groups: BTreeSet<String> = BTreeSet::new();
    for (_, recs) in variants {
        groups.extend(recs.values().filter_map(&group_of));
    }
    let mut groups: Vec<String> = groups.into_iter().collect();
    groups.sort_by_key(|g| order(g));
    let cells = variants
        .iter()
        .map(|(name, recs)| {
            let per_group = groups
                .iter()
                .map(|g| {
                    let in_group: Vec<&EpisodeRecord> = recs
                        .values()
                        .filter(|r| group_of(r).as_deref() == Some(g.as_str()))
                        .collect();
                    (!in_group.is_empty()).then(|| estimate(&in_group, Metric::Success1m))
                })
                .collect();
            (name.clone(), per_group)
        })
        .collect();
    Breakdown {
        title,
        file,
        groups,
        cells,
    }
}

/// Success@1m by start distance, goal category and look-alikes.
fn breakdowns(variants: &[(String, &BTreeMap<EpisodeKey, EpisodeRecord>)]) -> Vec<Breakdown> {
    vec![
        breakdown(
            "Success@1m by start geodesic distance",
            "success_by_distance.svg",
            variants,
            |r| Some(distance_bin_name(distance_bin(r.facts.start_geodesic_m))),
            |g| {
                let i = (0..DISTANCE_BINS_M.len())
                    .find(|&i| distance_bin_name(i) == g)
                    .unwrap_or(usize::MAX);
                (i, g.to_string())
            },
        ),
        breakdown(
            "Success@1m by goal category",
            "success_by_category.svg",
            variants,
            |r| Some(r.facts.category.clone()),
            |g| (0, g.to_string()),
        ),
        breakdown(
            "Success@1m by same-category look-alikes in the house",
            "success_by_look_alikes.svg",
            variants,
            |r| {
                r.facts.look_alikes.map(|n| {
                    if n >= 4 {
                        "≥ 4".into()
                    } else {
                        n.to_string()
                    }
                })
            },
            |g| {
                (
                    g.trim_start_matches("≥ ").parse().unwrap_or(usize::MAX),
                    g.to_string(),
                )
            },
        ),
    ]
}

/// Mean steps per episode in each mode, per variant with modes.
fn mode_steps(
    variants: &[(String, &BTreeMap<EpisodeKey, EpisodeRecord>)],
) -> Vec<(String, Vec<f64>)> {
    variants
        .iter()
        .filter_map(|(name, recs)| {
            let with: Vec<_> = recs.values().filter_map(|r| r.mode_steps).collect();
            if with.is_empty() {
                return None;
            }
            let n = with.len() as f64;
            Some((
                name.clone(),
                Mode::ALL
                    .iter()
                    .map(|&m| with.iter().map(|s| f64::from(s.get(m))).sum::<f64>() / n)
                    .collect(),
            ))
        })
        .collect()
}

/// The gallery's picks: per navigation variant, the first two successes and failures with a
/// trajectory.
fn gallery(plan: &RunPlan, collected: &Collected) -> Vec<GalleryVariant> {
    plan.suite
        .variants
        .iter()
        .zip(collected)
        .filter(|(v, _)| !v.agent.is_reference())
        .map(|(v, (_, recs))| {
            let with_path = || recs.values().filter(|r| r.trajectory_xz_m.len() > 1);
            let mut pick: Vec<&EpisodeRecord> = with_path()
                .filter(|r| r.result.success_1m > 0.0)
                .take(2)
                .collect();
            pick.extend(with_path().filter(|r| r.result.success_1m <= 0.0).take(2));
            let entries = pick
                .into_iter()
                .map(|r| {
                    let scene = ieve_sim::episode::scene_basename(&r.result.scene_id);
                    GalleryEntry {
                        file: format!("{}--{scene}--{}.svg", v.name, r.result.episode_id),
                        scene_id: r.result.scene_id.clone(),
                        scene: scene.to_string(),
                        episode_id: r.result.episode_id.clone(),
                        category: r.facts.category.clone(),
                        start_geodesic_m: r.facts.start_geodesic_m,
                        success: r.result.success_1m > 0.0,
                        trajectory_xz_m: r.trajectory_xz_m.clone(),
                    }
                })
                .collect();
            GalleryVariant {
                variant: v.name.clone(),
                entries,
            }
        })
        .filter(|g| !g.entries.is_empty())
        .collect()
}

/// The wall-clock figures.
fn cost(plan: &RunPlan, collected: &Collected, sessions: Vec<Session>) -> CostSection {
    let variants = plan
        .suite
        .variants
        .iter()
        .zip(collected)
        .filter_map(|(v, (_, recs))| {
            let costs: Vec<_> = recs
                .values()
                .filter(|r| r.result.error.is_none())
                .map(|r| r.cost)
                .collect();
            if costs.is_empty() {
                return None;
            }
            let n = costs.len() as f64;
            let mean = |f: &dyn Fn(&record::Cost) -> f64| costs.iter().map(f).sum::<f64>() / n;
            let parts = [
                mean(&|c| c.render_secs),
                mean(&|c| c.physics_secs),
                mean(&|c| c.mapping_secs),
                mean(&|c| c.planning_secs),
                mean(&|c| c.matching_secs),
                mean(&|c| c.perception_secs),
                mean(&|c| c.other_secs()),
            ];
            let total = mean(&|c| c.total_secs);
            Some(CostRow {
                variant: v.name.clone(),
                episodes: costs.len(),
                mean_secs_per_episode: total,
                episodes_per_hour_per_worker: if total > 0.0 { 3600.0 / total } else { 0.0 },
                parts,
            })
        })
        .collect();
    let mode_secs = plan
        .suite
        .variants
        .iter()
        .zip(collected)
        .filter_map(|(v, (_, recs))| {
            let with: Vec<_> = recs.values().filter_map(|r| r.cost.mode_secs).collect();
            if with.is_empty() {
                return None;
            }
            let n = with.len() as f64;
            Some((
                v.name.clone(),
                Mode::ALL
                    .iter()
                    .map(|&m| with.iter().map(|s| s.get(m)).sum::<f64>() / n)
                    .collect(),
            ))
        })
        .collect();
    CostSection {
        variants,
        mode_secs,
        sessions,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agents::AgentSpec;
    use crate::record::{Cost, EpisodeFacts, ModeSteps};
    use crate::shard::Shard;
    use crate::suite::{SUITE_FORMAT, Suite};
    use ieve_sim::metrics::EpisodeResult;

    const SCENE: &str = "scenes/smoke/smoke-000.glb";

    type Records = BTreeMap<EpisodeKey, EpisodeRecord>;

    fn result(id: usize, success: bool) -> EpisodeResult {
        let s = if success { 1.0 } else { 0.0 };
        let mut r = EpisodeResult::errored(id.to_string(), SCENE, "");
        r.error = None;
        r.stopped = true;
        r.steps = 10 * (id as u32 + 1);
        r.start_distance_m = Some(3.0);
        r.path_length_m = 4.0;
        r.success = s;
        r.success_1m = s;
        r.spl = 0.75 * s;
        r.soft_spl = 0.5;
        r
    }

    fn record(variant: &str, result: EpisodeResult) -> EpisodeRecord {
        let id: f32 = result.episode_id.parse().unwrap();
        EpisodeRecord {
            variant: variant.into(),
            fingerprint: None,
            result,
            facts: EpisodeFacts {
                category: if id < 2.0 { "chair" } else { "bed" }.into(),
                start_geodesic_m: if id < 3.0 { 1.0 } else { 5.0 },
                look_alikes: Some(id as u32),
            },
            mode_steps: None,
            cost: Cost {
                total_secs: 2.0,
                render_secs: 1.0,
                physics_secs: 0.5,
                ..Cost::default()
            },
            trajectory_xz_m: vec![[0.0, 0.0], [1.0, id]],
            trace: None,
            outcome: None,
        }
    }

    /// Two variants over 7 planned episodes, 6 recorded: `good` (IEVE) succeeds on all 6,
    /// `bad` (random) on episode 0 only and errors on episode 5.
    fn fixture() -> (RunPlan, Vec<(String, Records)>) {
        let variant = |name: &str, agent| Variant {
            name: name.into(),
            label: name.to_uppercase(),
            agent,
            camera: None,
            embodiment: None,
            limit: None,
            paper: None,
        };
        let suite = Suite {
            format: SUITE_FORMAT.into(),
            name: "tiny".into(),
            description: "Two variants.".into(),
            default_episodes: "episodes".into(),
            env: Default::default(),
            variants: vec![
                variant(
                    "good",
                    AgentSpec::Ieve {
                        config: Default::default(),
                    },
                ),
                variant("bad", AgentSpec::Random),
            ],
            orderings: vec![
                OrderingClaim {
                    claim: "good > bad".into(),
                    better: "good".into(),
                    worse: "bad".into(),
                    metric: Metric::Success,
                },
                OrderingClaim {
                    claim: "good > bad (SPL)".into(),
                    better: "good".into(),
                    worse: "bad".into(),
                    metric: Metric::Spl,
                },
            ],
        };
        let mut good = BTreeMap::new();
        let mut bad = BTreeMap::new();
        for id in 0..6 {
            let g = record("good", result(id, true));
            good.insert(g.key(), g);
            let mut b = record("bad", result(id, id == 0));
            if id == 5 {
                b.result = EpisodeResult::errored("5", SCENE, "boom\nline two");
                b.outcome = Some(Outcome::Errored);
            }
            b.mode_steps = Some(ModeSteps {
                explore: 10,
                verify: 2,
                exploit: 4,
                recover: 0,
            });
            bad.insert(b.key(), b);
        }
        let plan = RunPlan {
            format: record::PLAN_FORMAT.into(),
            layout: Default::default(),
            suite,
            episodes: "episodes/tiny".into(),
            scenes: None,
            limit: None,
            total_episodes: 7,
            shard: Shard::ALL,
            episode_keys: (0..7).map(|i| (SCENE.to_string(), i.to_string())).collect(),
            generator_versions: vec![1],
        };
        (plan, vec![("good".into(), good), ("bad".into(), bad)])
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-3
    }

    #[test]
    fn rows_count_successes_with_wilson_intervals() {
        let (plan, collected) = fixture();
        let r = Report::build(&plan, &collected, Vec::new());
        assert_eq!(r.header.planned, 7);
        let good = &r.rows[0];
        assert_eq!((good.episodes, good.planned, good.errors), (6, 7, 0));
        assert!(!good.reference);
        assert_eq!(good.success.value, 1.0);
        assert_eq!(good.success.n, 6);
        // Wilson at 6 / 6: [n / (n + z²), 1].
        let [lo, hi] = good.success.ci95.unwrap();
        assert!(close(lo, 6.0 / (6.0 + 1.959964f64.powi(2))), "{lo}");
        assert!(close(hi, 1.0));
        assert!(close(good.spl.value, 0.75));
        assert!(close(good.steps.value, 35.0));
        let bad = &r.rows[1];
        assert!(bad.reference);
        assert_eq!((bad.episodes, bad.errors), (6, 1));
        assert!(close(bad.success_1m.value, 1.0 / 6.0));
        // Steps over the 5 episodes without error: 10, 20, …, 50.
        assert!(close(bad.steps.value, 30.0));
        assert_eq!(r.missing, 2);
    }

    #[test]
    fn orderings_are_paired_with_mcnemar() {
        let (plan, collected) = fixture();
        let r = Report::build(&plan, &collected, Vec::new());
        let o = &r.orderings[0];
        assert_eq!(
            o.table,
            Some(PairedTable {
                both: 1,
                only_first: 5,
                only_second: 0,
                neither: 0
            })
        );
        assert!(close(o.difference.value, 5.0 / 6.0));
        assert_eq!(o.difference.n, 6);
        // Exact McNemar with 5 / 0 discordant pairs: 2 · 0.5⁵.
        assert!(close(o.mcnemar_p.unwrap(), 0.0625));
        assert_eq!(o.verdict, Verdict::SameDirectionNotSignificant);
        assert!(close(o.ours_better, 1.0) && close(o.ours_worse, 1.0 / 6.0));
        // SPL: Student's t on the paired differences, no table.
        let s = &r.orderings[1];
        assert!(s.table.is_none() && s.mcnemar_p.is_none());
        assert!(close(s.difference.value, 0.75 * 5.0 / 6.0));
        assert_eq!(s.verdict, Verdict::Holds);
    }

    #[test]
    fn taxonomy_breakdowns_gallery_and_cost() {
        let (plan, collected) = fixture();
        let r = Report::build(&plan, &collected, Vec::new());
        // Only `bad` has an outcome: its errored episode.
        assert_eq!(r.taxonomy.len(), 1);
        assert_eq!(r.taxonomy["bad"][&Outcome::Errored], 1);
        let t = r.taxonomy_table.as_ref().unwrap();
        assert_eq!(t.variants, ["bad"]);
        assert_eq!(t.rows, vec![(Outcome::Errored, vec![(1, 1)])]);
        // By distance: 0–2 m holds episodes 0–2, 4–6 m episodes 3–5.
        let d = &r.breakdowns[0];
        assert_eq!(d.groups, ["0–2 m", "4–6 m"]);
        let bad = &d.cells[1].1;
        assert_eq!(bad[0].map(|e| (e.n, e.value)), Some((3, 1.0 / 3.0)));
        assert_eq!(bad[1].map(|e| (e.n, e.value)), Some((3, 0.0)));
        // Look-alikes 0, 1, 2, 3, ≥ 4 (episodes 4 and 5).
        assert_eq!(r.breakdowns[2].groups, ["0", "1", "2", "3", "≥ 4"]);
        assert_eq!(r.breakdowns[2].cells[0].1[4].unwrap().n, 2);
        assert_eq!(r.mode_steps.len(), 1);
        assert_eq!(r.mode_steps[0].1.iter().sum::<f64>(), 16.0);
        // The gallery draws only the navigation variant: two successes, no failure.
        assert_eq!(r.gallery.len(), 1);
        let files: Vec<&str> = r.gallery[0]
            .entries
            .iter()
            .map(|e| e.file.as_str())
            .collect();
        assert_eq!(files, ["good--smoke-000--0.svg", "good--smoke-000--1.svg"]);
        assert_eq!(r.errors.len(), 1);
        assert_eq!(r.errors[0].variant, "bad");
        // Cost over episodes without error.
        let c = &r.cost.variants;
        assert_eq!((c[0].episodes, c[1].episodes), (6, 5));
        assert!(close(c[0].mean_secs_per_episode, 2.0));
        assert!(close(c[0].episodes_per_hour_per_worker, 1800.0));
        assert!(close(c[0].parts[0], 1.0) && close(c[0].parts[6], 0.5));
    }

    #[test]
    fn verdicts_follow_the_interval() {
        let e = |value: f64, ci95: Option<[f64; 2]>, n: usize| Estimate { value, ci95, n };
        assert_eq!(
            Verdict::of(&e(0.2, Some([0.1, 0.3]), 10), None),
            Verdict::Holds
        );
        assert_eq!(
            Verdict::of(&e(-0.2, Some([-0.3, -0.1]), 10), None),
            Verdict::Reversed
        );
        assert_eq!(
            Verdict::of(&e(0.1, Some([-0.1, 0.3]), 10), None),
            Verdict::SameDirectionNotSignificant
        );
        assert_eq!(
            Verdict::of(&e(-0.1, Some([-0.3, 0.1]), 10), None),
            Verdict::OppositeNotSignificant
        );
        assert_eq!(
            Verdict::of(&e(0.0, Some([0.0, 0.0]), 10), None),
            Verdict::Tie
        );
        assert_eq!(Verdict::of(&e(0.0, None, 0), None), Verdict::NotEvaluable);
        // Issue 14: an interval above 0 with an exact McNemar p of 0.0625 (5 / 0 discordant
        // pairs) is not significant.
        assert_eq!(
            Verdict::of(&e(0.417, Some([0.087, 0.680]), 12), Some(0.0625)),
            Verdict::SameDirectionNotSignificant
        );
        assert_eq!(
            Verdict::of(&e(0.917, Some([0.553, 0.985]), 12), Some(0.001)),
            Verdict::Holds
        );
    }

    #[test]
    fn distance_bins_cover_the_line() {
        assert_eq!(distance_bin(0.5), 0);
        assert_eq!(distance_bin(2.0), 1);
        assert_eq!(distance_bin(13.0), 5);
        assert_eq!(distance_bin_name(5), "≥ 12 m");
        assert_eq!(distance_bin_name(0), "0–2 m");
    }
}
