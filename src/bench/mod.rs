//! `ieve bench run` and `ieve bench merge`: the paper's tables in our world.
//!
//! - [`suite`]: suites as data (variants = name, [`agents::AgentSpec`], the paper's numbers;
//!   orderings to test); the built-in `smoke`, `table1`, `table2` are JSON in `suites/`.
//! - [`runner`]: runs every variant over the same episodes in parallel, resumably, into
//!   `<out>/<variant>/episodes.jsonl` ([`record`] has the formats).
//! - [`shard`] / [`merge`]: `--shard I/N` slices, `merge` puts them back together.
//! - [`taxonomy`]: each episode's decisive event (confirmed a look-alike, rejected the goal,
//!   never saw it, …) from the agent's decisions and the harness's ground truth.
//! - [`report`]: `report.md`, `results.json`, plots ([`plots`], SVG) from a run folder, with
//!   95% intervals ([`stats`]).
//!
//! Data flows one way: suite + episodes → records (append-only) → report (pure function of
//! the records, apart from its last, wall-clock section).

pub mod agents;
pub mod cli;
pub mod merge;
pub mod plots;
pub mod record;
pub mod report;
pub mod runner;
pub mod shard;
pub mod stats;
pub mod suite;
pub mod taxonomy;

#[cfg(test)]
mod tests;
