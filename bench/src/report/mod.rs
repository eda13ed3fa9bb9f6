//! `runs/NAME/report.md` (+ `results.json`, `plots/*.svg`, `gallery/*.svg`) from a run folder:
//! a pure function of `plan.json` and the variants' `episodes.jsonl` (records sorted by
//! episode), so a merged sharded run and a resumed run give the same report as one
//! uninterrupted run. The one exception is the last section, "Cost (wall clock)", with
//! `plots/cost.svg`, `plots/mode_secs.svg` and `cost.json`: timings differ between any two runs; [`without_cost`]
//! cuts it off for comparisons.
//!
//! The report is data first, then text: [`data::Report::build`] computes every number from
//! the plan, the records and the sessions; [`markdown`] and [`files`] only format it;
//! [`write_report`] = read → build → write.

pub mod data;
pub mod files;
pub mod markdown;

use std::path::Path;

use anyhow::{Context, Result};

pub use data::{
    Breakdown, CostRow, CostSection, ErrorLine, GalleryEntry, GalleryVariant, Header,
    OrderingResult, Report, Row, TaxonomyTable, Verdict,
};
pub use files::Results;

use crate::record::{self, RunPlan};
use crate::runner;

/// Heading of the wall-clock section; everything from it on is excluded from comparisons.
pub const COST_HEADING: &str = "## Cost (wall clock)";

/// The report without its wall-clock section (what must be identical between a sharded +
/// merged, a resumed and an uninterrupted run).
pub fn without_cost(report_md: &str) -> &str {
    match report_md.find(COST_HEADING) {
        Some(i) => &report_md[..i],
        None => report_md,
    }
}

/// The report of the run folder `out` (its plan, records and sessions).
pub fn read(out: &Path) -> Result<Report> {
    let plan = RunPlan::read(&out.join("plan.json"))?;
    let collected = runner::collect(out, &plan)?;
    let sessions = record::read_sessions(&out.join("sessions.jsonl"))?;
    Ok(Report::build(&plan, &collected, sessions))
}

/// Writes `report.md`, `results.json`, `cost.json`, `plots/` and `gallery/` into `out`.
/// Returns the report's text.
pub fn write_report(out: &Path) -> Result<String> {
    let report = read(out)?;
    write(out, &report)
}

/// Writes `report`'s files into `out`; returns the text of `report.md`.
pub fn write(out: &Path, report: &Report) -> Result<String> {
    let plots_dir = out.join("plots");
    let gallery_dir = out.join("gallery");
    std::fs::create_dir_all(&plots_dir)
        .with_context(|| format!("creating {}", plots_dir.display()))?;
    std::fs::create_dir_all(&gallery_dir)
        .with_context(|| format!("creating {}", gallery_dir.display()))?;
    files::write_plots(report, &plots_dir)?;
    files::write_gallery(report, &gallery_dir)?;
    let md = markdown::markdown(report);
    ieve_io::write_atomic(
        &out.join("cost.json"),
        &serde_json::to_vec_pretty(&report.cost_json())?,
    )?;
    ieve_io::write_atomic(
        &out.join("results.json"),
        &serde_json::to_vec_pretty(&report.results())?,
    )?;
    ieve_io::write_atomic(&out.join("report.md"), md.as_bytes())?;
    Ok(md)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cost_section_is_cut_for_comparisons() {
        let md = format!("# a\n## Results\nx\n{COST_HEADING}\n\n| 1.23 s |\n");
        assert_eq!(without_cost(&md), "# a\n## Results\nx\n");
        assert_eq!(without_cost("no cost"), "no cost");
    }
}
