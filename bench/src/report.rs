//! `runs/NAME/report.md` (+ `results.json`, `plots/*.svg`, `gallery/*.svg`) from a run folder:
//! a pure function of `plan.json` and the variants' `episodes.jsonl` (records sorted by
//! episode), so a merged sharded run and a resumed run give the same report as one
//! uninterrupted run. The one exception is the last section, "Cost (wall clock)", with
//! `plots/cost.svg`, `plots/mode_secs.svg` and `cost.json`: timings differ between any two runs; [`without_cost`]
//! cuts it off for comparisons.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use ieve_scenes::Annotation;
use ieve_sim::metrics::spl;
use serde::Serialize;

use crate::plots::{self, TrajectoryMap};
use crate::record::{self, EpisodeKey, EpisodeRecord, Mode, RunPlan};
use crate::runner::{self, scene_path};
use crate::stats::{Estimate, PairedTable, mcnemar_exact, mean_t, newcombe_paired, wilson};
use crate::suite::{Metric, OrderingClaim, PaperNumbers, Suite, Variant};
use crate::taxonomy::{self, Outcome};

/// Heading of the wall-clock section; everything from it on is excluded from comparisons.
pub const COST_HEADING: &str = "## Cost (wall clock)";

/// The report without its wall-clock section (what must be identical between a sharded +
/// merged, a resumed and an uninterrupted run).
#[cfg_attr(not(test), allow(dead_code))]
pub fn without_cost(report_md: &str) -> &str {
    match report_md.find(COST_HEADING) {
        Some(i) => &report_md[..i],
        None => report_md,
    }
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

/// `results.json`: the deterministic part of the report as data.
#[derive(Clone, Debug, Serialize)]
pub struct Results {
    pub suite: String,
    pub episodes: usize,
    pub rows: Vec<Row>,
    pub orderings: Vec<OrderingResult>,
    /// Episodes per decisive event, per variant with decisions (see [`taxonomy`]).
    pub taxonomy: BTreeMap<String, BTreeMap<Outcome, usize>>,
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

/// The taxonomy table: one row per decisive event that occurs, one column per variant.
fn write_taxonomy(
    w: &mut String,
    suite: &Suite,
    collected: &[(String, BTreeMap<EpisodeKey, EpisodeRecord>)],
) -> BTreeMap<String, BTreeMap<Outcome, usize>> {
    let tables: BTreeMap<String, BTreeMap<Outcome, usize>> = collected
        .iter()
        .filter_map(|(name, recs)| {
            let t = taxonomy::tally(recs.values().filter_map(outcome));
            (!t.is_empty()).then(|| (name.clone(), t))
        })
        .collect();
    if tables.is_empty() {
        return tables;
    }
    let order: Vec<&str> = suite
        .variants
        .iter()
        .map(|v| v.name.as_str())
        .filter(|n| tables.contains_key(*n))
        .collect();
    let _ = writeln!(w, "## Why episodes end as they do\n");
    let _ = writeln!(
        w,
        "The decisive event of each episode, from the agent's decisions resolved against the \
         ground truth by the harness (`outcome` in each episode record): a success is a \
         success; otherwise the confirmation decides (confirmations are sticky), then a \
         rejection of the goal, then a verification of it under way, then whether the goal was \
         ever in view (≥ {} pixels). Far / close: d ≥ / < {} m (the release's decide \
         distance); in view: the confirmed look-alike had pixels in that frame. Episodes \
         (share).\n",
        taxonomy::SEEN_MIN_PX,
        taxonomy::CLOSE_M
    );
    let _ = write!(w, "| Decisive event |");
    for n in &order {
        let _ = write!(w, " `{n}` |");
    }
    let _ = writeln!(w);
    let _ = writeln!(w, "|---|{}", "---:|".repeat(order.len()));
    for o in Outcome::ALL {
        if !tables.values().any(|t| t.contains_key(&o)) {
            continue;
        }
        let _ = write!(w, "| {} |", o.label());
        for n in &order {
            let t = &tables[*n];
            let total: usize = t.values().sum();
            let k = t.get(&o).copied().unwrap_or(0);
            let _ = write!(w, " {k} ({:.0}%) |", 100.0 * k as f64 / total.max(1) as f64);
        }
        let _ = writeln!(w);
    }
    let _ = writeln!(w);
    tables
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
    OrderingResult {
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

/// A breakdown: group name → Success@1m per variant.
struct Breakdown {
    title: &'static str,
    file: &'static str,
    groups: Vec<String>,
    /// Per variant (suite order): per group.
    cells: Vec<(String, Vec<Option<Estimate>>)>,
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

fn fmt_paper(p: &Option<PaperNumbers>, f: impl Fn(&PaperNumbers) -> f64) -> String {
    p.as_ref().map_or("—".into(), |p| format!("{:.3}", f(p)))
}

/// Writes `report.md`, `results.json`, `cost.json`, `plots/` and `gallery/` into `out`.
/// Returns the report's text.
pub fn write_report(out: &Path) -> Result<String> {
    let plan = RunPlan::read(&out.join("plan.json"))?;
    let collected = runner::collect(out, &plan)?;
    let suite = &plan.suite;
    let planned = plan.episode_keys.len();
    let rows: Vec<Row> = suite
        .variants
        .iter()
        .zip(&collected)
        .map(|(v, (_, recs))| row(v, recs, planned))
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
    let plots_dir = out.join("plots");
    let gallery_dir = out.join("gallery");
    std::fs::create_dir_all(&plots_dir)
        .with_context(|| format!("creating {}", plots_dir.display()))?;
    std::fs::create_dir_all(&gallery_dir)
        .with_context(|| format!("creating {}", gallery_dir.display()))?;

    let mut md = String::new();
    let w = &mut md;
    let _ = writeln!(w, "# Benchmark `{}`\n", suite.name);
    let _ = writeln!(w, "{}\n", suite.description);
    let _ = writeln!(
        w,
        "Episodes: {planned} of `{}`{}{} — sorted by (scene_id, episode_id); every variant runs \
         the same episodes. Each episode's agent is seeded from its scene and episode ids, so \
         these numbers do not depend on the thread count, the shard count or interruptions.\n",
        plan.episodes.display(),
        plan.limit
            .map(|n| format!(" (`--limit {n}`: evenly spaced through the sorted list)"))
            .unwrap_or_default(),
        if plan.total_episodes != planned {
            format!(", a shard of {}", plan.total_episodes)
        } else {
            String::new()
        }
    );

    // The table.
    let _ = writeln!(w, "## Results\n");
    let _ = writeln!(
        w,
        "Success = stop within 0.1 m of a view point (the challenge rule); Success@1m = within \
         1.0 m (the IEVE release's rule, which the paper's numbers use); SPL uses Success, \
         SPL@1m uses Success@1m. Errored episodes count as failures. Brackets: 95% intervals \
         — Wilson score intervals for Success and Success@1m, Student-t intervals of the mean \
         for SPL, SoftSPL and steps (see `bench/src/stats.rs`). The paper's columns are the \
         numbers printed in Lei et al. (CVPR 2024) for HM3D-SEM val (1,000 episodes, real \
         scans), shown for comparison; they are data, not results of this code.\n"
    );
    let _ = writeln!(
        w,
        "| Variant | Success | Success@1m | SPL | SPL@1m | SoftSPL | Mean steps | Episodes | \
         Errors | Paper Success | Paper SPL | Paper row |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &rows {
        let _ = writeln!(
            w,
            "| {}{} | {} | {} | {} | {} | {} | {} | {}{} | {} | {} | {} | {} |",
            r.label,
            if r.reference { " *(reference)*" } else { "" },
            r.success.fmt(3),
            r.success_1m.fmt(3),
            r.spl.fmt(3),
            r.spl_1m.fmt(3),
            r.soft_spl.fmt(3),
            r.steps.fmt(0),
            r.episodes,
            if r.episodes < r.planned {
                format!(" of {}", r.planned)
            } else {
                String::new()
            },
            r.errors,
            fmt_paper(&r.paper, |p| p.success),
            fmt_paper(&r.paper, |p| p.spl),
            r.paper.as_ref().map_or("—".into(), |p| p.row.clone()),
        );
    }
    let _ = writeln!(w);

    // Orderings.
    let _ = writeln!(w, "## The paper's orderings in our world\n");
    if orderings.is_empty() {
        let _ = writeln!(w, "This suite checks no ordering.\n");
    } else {
        let _ = writeln!(
            w,
            "Each claim is tested on the episodes both variants ran: the paired per-episode \
             difference (better − worse) with its 95% interval — Newcombe's interval for paired \
             proportions for the success measures (with the exact McNemar p and the discordant \
             pairs, better-only / worse-only), Student's t for SPL. *holds* = in the paper's \
             direction with an interval above 0 (and, for success, McNemar p < 0.05); \
             *reversed* = the same against it; otherwise the direction is given as not \
             significant.\n"
        );
        let _ = writeln!(
            w,
            "| Claim | Measure | Paper (better / worse) | Ours (better / worse) | Difference [95%] | McNemar p (discordant) | Verdict |"
        );
        let _ = writeln!(w, "|---|---|---|---|---|---|---|");
        for o in &orderings {
            let paper = match (o.paper_better, o.paper_worse) {
                (Some(b), Some(x)) => format!("{b:.3} / {x:.3}"),
                _ => "—".into(),
            };
            let _ = writeln!(
                w,
                "| {} (`{}` vs `{}`) | {} | {} | {:.3} / {:.3} | {} | {} | **{}** |",
                o.claim,
                o.better,
                o.worse,
                o.metric,
                paper,
                o.ours_better,
                o.ours_worse,
                o.difference.fmt(3),
                match (o.mcnemar_p, o.table) {
                    (Some(p), Some(t)) => format!("{p:.3} ({} / {})", t.only_first, t.only_second),
                    _ => "—".into(),
                },
                o.verdict.text()
            );
        }
        let held: Vec<&str> = orderings
            .iter()
            .filter(|o| o.verdict == Verdict::Holds)
            .map(|o| o.claim.as_str())
            .collect();
        let not: Vec<&str> = orderings
            .iter()
            .filter(|o| o.verdict != Verdict::Holds)
            .map(|o| o.claim.as_str())
            .collect();
        let _ = writeln!(
            w,
            "\nHold with significance: {}. Do not (or not significantly): {}.\n",
            if held.is_empty() {
                "none".into()
            } else {
                held.join("; ")
            },
            if not.is_empty() {
                "none".into()
            } else {
                not.join("; ")
            }
        );
    }

    // Breakdowns.
    let variants_for_plots: Vec<(String, &BTreeMap<EpisodeKey, EpisodeRecord>)> = suite
        .variants
        .iter()
        .zip(&collected)
        .map(|(v, (_, r))| (v.name.clone(), r))
        .collect();
    let breakdowns = [
        breakdown(
            "Success@1m by start geodesic distance",
            "success_by_distance.svg",
            &variants_for_plots,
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
            &variants_for_plots,
            |r| Some(r.facts.category.clone()),
            |g| (0, g.to_string()),
        ),
        breakdown(
            "Success@1m by same-category look-alikes in the house",
            "success_by_look_alikes.svg",
            &variants_for_plots,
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
    ];
    let taxonomy = write_taxonomy(w, suite, &collected);
    let _ = writeln!(w, "## Breakdowns\n");
    let _ = writeln!(
        w,
        "Success@1m (successes / episodes) per group; look-alikes = other instances of the goal's \
         category in the house, from the scene annotation.\n"
    );
    for b in &breakdowns {
        let _ = writeln!(w, "### {}\n", b.title);
        let _ = writeln!(w, "![{}](plots/{})\n", b.title, b.file);
        let _ = write!(w, "| Group |");
        for (name, _) in &b.cells {
            let _ = write!(w, " `{name}` |");
        }
        let _ = writeln!(w);
        let _ = writeln!(w, "|---|{}", "---|".repeat(b.cells.len()));
        for (gi, g) in b.groups.iter().enumerate() {
            let _ = write!(w, "| {g} |");
            for (_, cells) in &b.cells {
                match &cells[gi] {
                    Some(e) => {
                        let _ = write!(
                            w,
                            " {}/{} ({:.2}) |",
                            (e.value * e.n as f64).round() as usize,
                            e.n,
                            e.value
                        );
                    }
                    None => {
                        let _ = write!(w, " — |");
                    }
                }
            }
            let _ = writeln!(w);
        }
        let _ = writeln!(w);
        ieve_io::write_atomic(
            &plots_dir.join(b.file),
            plots::grouped_bars(b.title, "Success@1m", &b.groups, &b.cells).as_bytes(),
        )?;
    }

    // Modes.
    let _ = writeln!(w, "## Time per mode\n");
    let mode_rows: Vec<(String, Vec<f64>)> = variants_for_plots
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
        .collect();
    if mode_rows.is_empty() {
        let _ = writeln!(w, "No variant of this run reports decision modes.\n");
    } else {
        let _ = writeln!(
            w,
            "Mean steps per episode spent in each mode (the mode the agent decided each action \
             in); wall seconds per mode are in the cost section.\n"
        );
        let _ = writeln!(w, "![modes](plots/modes.svg)\n");
        let _ = writeln!(
            w,
            "| Variant | {} | total |",
            Mode::ALL.map(|m| m.name()).join(" | ")
        );
        let _ = writeln!(w, "|---|{}---|", "---|".repeat(Mode::ALL.len()));
        for (name, v) in &mode_rows {
            let cells: Vec<String> = v.iter().map(|x| format!("{x:.1}")).collect();
            let _ = writeln!(
                w,
                "| `{name}` | {} | {:.1} |",
                cells.join(" | "),
                v.iter().sum::<f64>()
            );
        }
        let _ = writeln!(w);
        ieve_io::write_atomic(
            &plots_dir.join("modes.svg"),
            plots::stacked_bars(
                "Mean steps per episode by mode",
                &Mode::ALL.map(|m| m.name()),
                &mode_rows,
                "steps",
            )
            .as_bytes(),
        )?;
    }

    // Gallery.
    let _ = writeln!(w, "## Gallery\n");
    let _ = writeln!(
        w,
        "Top-down trajectories (start ○, end ×; goal filled red, same-category look-alikes \
         outlined orange, view points green): the first two successes and failures (by \
         episode order) of each navigation variant.\n"
    );
    let gallery = write_gallery(&plan, &collected, &gallery_dir)?;
    if gallery.is_empty() {
        let _ = writeln!(w, "No navigation variant has a recorded trajectory.\n");
    }
    for (variant, files) in &gallery {
        let _ = writeln!(w, "`{variant}`:\n");
        for (file, caption) in files {
            let _ = writeln!(w, "![{caption}](gallery/{file})");
        }
        let _ = writeln!(w);
    }

    // Errors.
    let _ = writeln!(w, "## Errors\n");
    let errored: Vec<&EpisodeRecord> = collected
        .iter()
        .flat_map(|(_, r)| r.values())
        .filter(|r| r.result.error.is_some())
        .collect();
    if errored.is_empty() {
        let _ = writeln!(w, "No episode failed to run.\n");
    } else {
        let _ = writeln!(
            w,
            "{} episodes failed to run (counted as failures above); the first 20:\n",
            errored.len()
        );
        for r in errored.iter().take(20) {
            let msg: String = r
                .result
                .error
                .as_deref()
                .unwrap_or("")
                .chars()
                .take(300)
                .collect();
            let _ = writeln!(
                w,
                "- `{}` {} #{}: {}",
                r.variant,
                r.result.scene_id,
                r.result.episode_id,
                msg.replace('\n', " ")
            );
        }
        let _ = writeln!(w);
    }
    let missing: usize = rows.iter().map(|r| r.planned - r.episodes).sum();
    if missing > 0 {
        let _ = writeln!(
            w,
            "{missing} (variant, episode) pairs of the plan have no record yet (an interrupted \
             run: run the same command again to finish it).\n"
        );
    }

    // Cost: the wall-clock section, last.
    write_cost(w, out, suite, &collected, &plots_dir)?;

    let results = Results {
        suite: suite.name.clone(),
        episodes: planned,
        rows,
        orderings,
        taxonomy,
    };
    ieve_io::write_atomic(
        &out.join("results.json"),
        &serde_json::to_vec_pretty(&results)?,
    )?;
    ieve_io::write_atomic(&out.join("report.md"), md.as_bytes())?;
    Ok(md)
}

/// Cost parts, in the order of `Cost`'s fields.
const COST_PARTS: [&str; 7] = [
    "render",
    "physics",
    "mapping",
    "planning",
    "matching",
    "perception",
    "other",
];

fn write_cost(
    w: &mut String,
    out: &Path,
    suite: &crate::suite::Suite,
    collected: &[(String, BTreeMap<EpisodeKey, EpisodeRecord>)],
    plots_dir: &Path,
) -> Result<()> {
    let _ = writeln!(w, "{COST_HEADING}\n");
    let _ = writeln!(
        w,
        "Wall-clock figures: they differ between any two runs (machine, load, thread count), \
         so comparisons of runs (shards merged, resumed) ignore this section. Episodes per hour \
         per worker = 3600 / mean episode wall time; a machine with k workers runs about k \
         times that (less where workers share cores).\n"
    );
    let mut rows = Vec::new();
    let mut json_rows = Vec::new();
    let _ = writeln!(
        w,
        "| Variant | Mean s / episode | Episodes / h / worker | {} |",
        COST_PARTS.join(" | ")
    );
    let _ = writeln!(w, "|---|---|---|{}", "---|".repeat(COST_PARTS.len()));
    for (v, (_, recs)) in suite.variants.iter().zip(collected) {
        let costs: Vec<_> = recs
            .values()
            .filter(|r| r.result.error.is_none())
            .map(|r| r.cost)
            .collect();
        if costs.is_empty() {
            continue;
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
        let per_hour = if total > 0.0 { 3600.0 / total } else { 0.0 };
        let shares: Vec<String> = parts
            .iter()
            .map(|p| {
                if total > 0.0 {
                    format!("{:.3} s ({:.0}%)", p, 100.0 * p / total)
                } else {
                    "—".into()
                }
            })
            .collect();
        let _ = writeln!(
            w,
            "| `{}` | {total:.3} | {per_hour:.0} | {} |",
            v.name,
            shares.join(" | ")
        );
        json_rows.push(serde_json::json!({
            "variant": v.name, "episodes": costs.len(), "mean_secs_per_episode": total,
            "episodes_per_hour_per_worker": per_hour,
            "mean_secs": COST_PARTS.iter().zip(parts).map(|(k, v)| (k.to_string(), v)).collect::<BTreeMap<_, _>>(),
        }));
        rows.push((v.name.clone(), parts.to_vec()));
    }
    let _ = writeln!(w, "\n![cost](plots/cost.svg)\n");
    let mode_rows: Vec<(String, Vec<f64>)> = suite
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
    if !mode_rows.is_empty() {
        let _ = writeln!(
            w,
            "Mean wall seconds per episode by decision mode (each action's decision plus the \
             simulator step that carried it out):\n"
        );
        let _ = writeln!(
            w,
            "| Variant | {} |",
            Mode::ALL.map(|m| m.name()).join(" | ")
        );
        let _ = writeln!(w, "|---|{}", "---|".repeat(Mode::ALL.len()));
        for (name, v) in &mode_rows {
            let cells: Vec<String> = v.iter().map(|x| format!("{x:.2} s")).collect();
            let _ = writeln!(w, "| `{name}` | {} |", cells.join(" | "));
        }
        let _ = writeln!(w);
        ieve_io::write_atomic(
            &plots_dir.join("mode_secs.svg"),
            plots::stacked_bars(
                "Mean wall time per episode by mode",
                &Mode::ALL.map(|m| m.name()),
                &mode_rows,
                "s",
            )
            .as_bytes(),
        )?;
        let _ = writeln!(w, "![time per mode](plots/mode_secs.svg)\n");
    }
    ieve_io::write_atomic(
        &plots_dir.join("cost.svg"),
        plots::stacked_bars(
            "Mean wall time per episode by part",
            &COST_PARTS,
            &rows,
            "s",
        )
        .as_bytes(),
    )?;
    let sessions = record::read_sessions(&out.join("sessions.jsonl"))?;
    if !sessions.is_empty() {
        let _ = writeln!(
            w,
            "Invocations of `bench run` that produced these records:\n"
        );
        let _ = writeln!(
            w,
            "| Shard | Threads | Episodes run | Wall s | Episodes / h |"
        );
        let _ = writeln!(w, "|---|---|---|---|---|");
        for s in &sessions {
            let _ = writeln!(
                w,
                "| {} | {} | {} | {:.1} | {:.0} |",
                s.shard,
                s.threads,
                s.episodes_run,
                s.wall_secs,
                s.episodes_run as f64 / s.wall_secs.max(1e-9) * 3600.0
            );
        }
        let _ = writeln!(w);
    }
    ieve_io::write_atomic(
        &out.join("cost.json"),
        &serde_json::to_vec_pretty(
            &serde_json::json!({ "variants": json_rows, "sessions": sessions }),
        )?,
    )?;
    Ok(())
}

/// Per variant: its gallery files and their captions, in order.
type Gallery = Vec<(String, Vec<(String, String)>)>;

/// Draws the gallery.
fn write_gallery(
    plan: &RunPlan,
    collected: &[(String, BTreeMap<EpisodeKey, EpisodeRecord>)],
    dir: &Path,
) -> Result<Gallery> {
    let wanted: Vec<(&Variant, Vec<&EpisodeRecord>)> = plan
        .suite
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
            (v, pick)
        })
        .filter(|(_, p)| !p.is_empty())
        .collect();
    if wanted.is_empty() {
        return Ok(Vec::new());
    }
    // The dataset (for goals' view points) and the scenes' annotations, only when needed.
    let dataset = runner::read_dataset(&plan.episodes, plan.scenes.as_deref()).ok();
    let mut annotations: BTreeMap<String, Option<Annotation>> = BTreeMap::new();
    let mut out = Vec::new();
    for (v, picks) in wanted {
        let mut files = Vec::new();
        for r in picks {
            let scene_id = &r.result.scene_id;
            let ann = annotations
                .entry(scene_id.clone())
                .or_insert_with(|| {
                    let glb = scene_path(scene_id, plan.scenes.as_deref());
                    ieve_scenes::gltf_io::scene_files(&glb)
                        .ok()
                        .and_then(|(a, _)| ieve_scenes::gltf_io::read_annotation(&a).ok())
                })
                .as_ref();
            let episode = dataset.as_ref().and_then(|d| {
                d.episodes
                    .iter()
                    .find(|e| e.scene_id == *scene_id && e.episode_id == r.result.episode_id)
                    .and_then(|e| d.goal(e).map(|g| (e, g)))
            });
            let view_points: Vec<[f32; 2]> = episode
                .map(|(_, g)| g.view_point_positions().map(|p| [p.x, p.z]).collect())
                .unwrap_or_default();
            let goal_id = episode.map_or(u32::MAX, |(_, g)| g.object_id);
            let scene = ieve_sim::episode::scene_basename(scene_id);
            let title = format!(
                "{} · {scene} #{} · {} · {:.1} m",
                v.name, r.result.episode_id, r.facts.category, r.facts.start_geodesic_m
            );
            let svg = plots::trajectory_map(
                ann,
                &TrajectoryMap {
                    title: &title,
                    goal_object_id: goal_id,
                    view_points_xz_m: &view_points,
                    trajectory_xz_m: &r.trajectory_xz_m,
                    success: r.result.success_1m > 0.0,
                },
            );
            let file = format!("{}--{scene}--{}.svg", v.name, r.result.episode_id);
            ieve_io::write_atomic(&dir.join(&file), svg.as_bytes())?;
            let caption = format!(
                "{scene} #{} {}",
                r.result.episode_id,
                if r.result.success_1m > 0.0 {
                    "success"
                } else {
                    "failure"
                }
            );
            files.push((file, caption));
        }
        out.push((v.name.clone(), files));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn cost_section_is_cut_for_comparisons() {
        let md = format!("# a\n## Results\nx\n{COST_HEADING}\n\n| 1.23 s |\n");
        assert_eq!(without_cost(&md), "# a\n## Results\nx\n");
        assert_eq!(without_cost("no cost"), "no cost");
    }
}
