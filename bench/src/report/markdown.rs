//! `report.md` from a [`Report`]: formatting only.

use std::fmt::Write as _;

use super::COST_HEADING;
use super::data::{Breakdown, COST_PARTS, CostSection, Report, TaxonomyTable, Verdict};
use crate::record::Mode;
use crate::suite::PaperNumbers;
use crate::taxonomy;

/// The text of `report.md`.
pub fn markdown(r: &Report) -> String {
    let mut md = String::new();
    let w = &mut md;
    header(w, r);
    results(w, r);
    orderings(w, r);
    if let Some(t) = &r.taxonomy_table {
        taxonomy_table(w, t);
    }
    let _ = writeln!(w, "## Breakdowns\n");
    let _ = writeln!(
        w,
        "Success@1m (successes / episodes) per group; look-alikes = other instances of the goal's \
         category in the house, from the scene annotation.\n"
    );
    for b in &r.breakdowns {
        breakdown(w, b);
    }
    modes(w, r);
    gallery(w, r);
    errors(w, r);
    // Cost: the wall-clock section, last.
    cost(w, &r.cost);
    md
}

fn header(w: &mut String, r: &Report) {
    let h = &r.header;
    let _ = writeln!(w, "# Benchmark `{}`\n", h.suite);
    let _ = writeln!(w, "{}\n", h.description);
    let _ = writeln!(
        w,
        "Episodes: {} of `{}`{}{} — sorted by (scene_id, episode_id); every variant runs \
         the same episodes. Each episode's agent is seeded from its scene and episode ids, so \
         these numbers do not depend on the thread count, the shard count or interruptions.\n",
        h.planned,
        h.episodes_path.display(),
        h.limit
            .map(|n| format!(" (`--limit {n}`: evenly spaced through the sorted list)"))
            .unwrap_or_default(),
        if h.total_episodes != h.planned {
            format!(", a shard of {}", h.total_episodes)
        } else {
            String::new()
        }
    );
}

fn fmt_paper(p: &Option<PaperNumbers>, f: impl Fn(&PaperNumbers) -> f64) -> String {
    p.as_ref().map_or("—".into(), |p| format!("{:.3}", f(p)))
}

/// The paper's success with the Wilson interval its sample allows: `0.684 [0.587, 0.767],
/// n = 100`.
fn fmt_paper_success(p: &Option<PaperNumbers>) -> String {
    p.as_ref().map_or("—".into(), |p| {
        let e = p.success_estimate();
        match e.ci95 {
            Some([lo, hi]) => format!("{:.3} [{lo:.3}, {hi:.3}], n = {}", p.success, p.episodes),
            None => format!("{:.3}", p.success),
        }
    })
}

fn results(w: &mut String, r: &Report) {
    let _ = writeln!(w, "## Results\n");
    let _ = writeln!(
        w,
        "Success = stop within 0.1 m of a view point (the challenge rule); Success@1m = within \
         1.0 m (the IEVE release's rule, which the paper's numbers use); SPL uses Success, \
         SPL@1m uses Success@1m. Errored episodes count as failures. Brackets: 95% intervals \
         — Wilson score intervals for Success and Success@1m, Student-t intervals of the mean \
         for SPL, SoftSPL and steps (see `bench/src/stats.rs`). The paper's columns are the \
         numbers printed in Lei et al. (CVPR 2024) for HM3D-SEM val (real scans), shown for \
         comparison; they are data, not results of this code. Each was measured on n \
         episodes — 100 for Lei et al.'s own rows ({}) — and its success is shown with the \
         Wilson interval a sample of that size allows, so a difference from ours that lies \
         inside it is one the paper could not have detected.\n",
        crate::suite::PAPER_EPISODES_SOURCE
    );
    let _ = writeln!(
        w,
        "| Variant | Success | Success@1m | SPL | SPL@1m | SoftSPL | Mean steps | Episodes | \
         Errors | Paper Success | Paper SPL | Paper row |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &r.rows {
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
            fmt_paper_success(&r.paper),
            fmt_paper(&r.paper, |p| p.spl),
            r.paper.as_ref().map_or("—".into(), |p| p.row.clone()),
        );
    }
    let _ = writeln!(w);
}

fn orderings(w: &mut String, r: &Report) {
    let _ = writeln!(w, "## The paper's orderings in our world\n");
    if r.orderings.is_empty() {
        let _ = writeln!(w, "This suite checks no ordering.\n");
        return;
    }
    let _ = writeln!(
        w,
        "Each claim is tested on the episodes both variants ran: the paired per-episode \
         difference (better − worse) with its 95% interval — Newcombe's interval for paired \
         proportions for the success measures (with the exact McNemar p and the discordant \
         pairs, better-only / worse-only), Student's t for SPL. The paper's own difference \
         for a success measure comes with Newcombe's interval for two independent samples of \
         its episode counts (its pairing is not published). *holds* = in the paper's \
         direction with an interval above 0 (and, for success, McNemar p < 0.05); \
         *reversed* = the same against it; otherwise the direction is given as not \
         significant.\n"
    );
    let _ = writeln!(
        w,
        "| Claim | Measure | Paper (better / worse) | Ours (better / worse) | Difference [95%] | McNemar p (discordant) | Verdict |"
    );
    let _ = writeln!(w, "|---|---|---|---|---|---|---|");
    for o in &r.orderings {
        let paper = match (o.paper_better, o.paper_worse, &o.paper_difference) {
            (Some(b), Some(x), Some(d)) => format!("{b:.3} / {x:.3}: {}", d.fmt(3)),
            (Some(b), Some(x), None) => format!("{b:.3} / {x:.3}"),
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
    let held: Vec<&str> = r
        .orderings
        .iter()
        .filter(|o| o.verdict == Verdict::Holds)
        .map(|o| o.claim.as_str())
        .collect();
    let not: Vec<&str> = r
        .orderings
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

/// The taxonomy table: one row per decisive event that occurs, one column per variant.
fn taxonomy_table(w: &mut String, t: &TaxonomyTable) {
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
    for n in &t.variants {
        let _ = write!(w, " `{n}` |");
    }
    let _ = writeln!(w);
    let _ = writeln!(w, "|---|{}", "---:|".repeat(t.variants.len()));
    for (o, cells) in &t.rows {
        let _ = write!(w, "| {} |", o.label());
        for &(k, total) in cells {
            let _ = write!(w, " {k} ({:.0}%) |", 100.0 * k as f64 / total.max(1) as f64);
        }
        let _ = writeln!(w);
    }
    let _ = writeln!(w);
}

fn breakdown(w: &mut String, b: &Breakdown) {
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
}

fn modes(w: &mut String, r: &Report) {
    let _ = writeln!(w, "## Time per mode\n");
    if r.mode_steps.is_empty() {
        let _ = writeln!(w, "No variant of this run reports decision modes.\n");
        return;
    }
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
    for (name, v) in &r.mode_steps {
        let cells: Vec<String> = v.iter().map(|x| format!("{x:.1}")).collect();
        let _ = writeln!(
            w,
            "| `{name}` | {} | {:.1} |",
            cells.join(" | "),
            v.iter().sum::<f64>()
        );
    }
    let _ = writeln!(w);
}

fn gallery(w: &mut String, r: &Report) {
    let _ = writeln!(w, "## Gallery\n");
    let _ = writeln!(
        w,
        "Top-down trajectories (start ○, end ×; goal filled red, same-category look-alikes \
         outlined orange, view points green): the first two successes and failures (by \
         episode order) of each navigation variant.\n"
    );
    if r.gallery.is_empty() {
        let _ = writeln!(w, "No navigation variant has a recorded trajectory.\n");
    }
    for g in &r.gallery {
        let _ = writeln!(w, "`{}`:\n", g.variant);
        for e in &g.entries {
            let _ = writeln!(
                w,
                "![{} #{} {}](gallery/{})",
                e.scene,
                e.episode_id,
                if e.success { "success" } else { "failure" },
                e.file
            );
        }
        let _ = writeln!(w);
    }
}

fn errors(w: &mut String, r: &Report) {
    let _ = writeln!(w, "## Errors\n");
    if r.errors.is_empty() {
        let _ = writeln!(w, "No episode failed to run.\n");
    } else {
        let _ = writeln!(
            w,
            "{} episodes failed to run (counted as failures above); the first 20:\n",
            r.errors.len()
        );
        for e in r.errors.iter().take(20) {
            let msg: String = e.error.chars().take(300).collect();
            let _ = writeln!(
                w,
                "- `{}` {} #{}: {}",
                e.variant,
                e.scene_id,
                e.episode_id,
                msg.replace('\n', " ")
            );
        }
        let _ = writeln!(w);
    }
    if r.missing > 0 {
        let _ = writeln!(
            w,
            "{} (variant, episode) pairs of the plan have no record yet (an interrupted \
             run: run the same command again to finish it).\n",
            r.missing
        );
    }
}

fn cost(w: &mut String, c: &CostSection) {
    let _ = writeln!(w, "{COST_HEADING}\n");
    let _ = writeln!(
        w,
        "Wall-clock figures: they differ between any two runs (machine, load, thread count), \
         so comparisons of runs (shards merged, resumed) ignore this section. Episodes per hour \
         per worker = 3600 / mean episode wall time; a machine with k workers runs about k \
         times that (less where workers share cores).\n"
    );
    let _ = writeln!(
        w,
        "| Variant | Mean s / episode | Episodes / h / worker | {} |",
        COST_PARTS.join(" | ")
    );
    let _ = writeln!(w, "|---|---|---|{}", "---|".repeat(COST_PARTS.len()));
    for row in &c.variants {
        let total = row.mean_secs_per_episode;
        let shares: Vec<String> = row
            .parts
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
            "| `{}` | {total:.3} | {:.0} | {} |",
            row.variant,
            row.episodes_per_hour_per_worker,
            shares.join(" | ")
        );
    }
    let _ = writeln!(w, "\n![cost](plots/cost.svg)\n");
    if !c.mode_secs.is_empty() {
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
        for (name, v) in &c.mode_secs {
            let cells: Vec<String> = v.iter().map(|x| format!("{x:.2} s")).collect();
            let _ = writeln!(w, "| `{name}` | {} |", cells.join(" | "));
        }
        let _ = writeln!(w);
        let _ = writeln!(w, "![time per mode](plots/mode_secs.svg)\n");
    }
    if !c.sessions.is_empty() {
        let _ = writeln!(
            w,
            "Invocations of `bench run` that produced these records:\n"
        );
        let _ = writeln!(
            w,
            "| Shard | Threads | Episodes run | Wall s | Episodes / h |"
        );
        let _ = writeln!(w, "|---|---|---|---|---|");
        for s in &c.sessions {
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
}
