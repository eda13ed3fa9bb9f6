//! The benchmark harness: the paper's tables in our world, and the one runner every batch
//! command uses (`ieve run`, `ieve bench run`).
//!
//! - [`suite`]: suites as data (variants = name, [`agents::AgentSpec`], the paper's numbers;
//!   orderings to test); the built-in `smoke`, `table1`, `table2`, `eve` are JSON in `suites/`.
//! - [`runner`]: runs every variant over the same episodes in parallel, resumably, into
//!   `<out>/<variant>/episodes.jsonl` (or one variant straight into `<out>/`); [`record`] has
//!   the formats. [`observers`] watch each episode for the record (trajectory, modes, cost,
//!   decisions) and the frames; [`outputs`] writes IEVE's traces and maps; [`renderers`] keeps
//!   one renderer per worker thread.
//! - [`shard`] / [`merge`]: `--shard I/N` slices, `merge` puts them back together.
//! - [`check`]: an episode file's stored start geodesics against the current grid.
//! - [`taxonomy`]: each episode's decisive event (confirmed a look-alike, rejected the goal,
//!   never saw it, …) from the agent's decisions and the harness's ground truth.
//! - [`segmentation`]: a segmenter's mask AP, time per frame and goal-image classification on
//!   rendered frames with ground truth (`ieve seg evaluate`), and [`noise_fit`]: the
//!   `noisy-semantic` error model fitted to its errors.
//! - [`report`]: `report.md`, `results.json`, plots ([`plots`], SVG) from a run folder, with
//!   95% intervals ([`stats`]).
//!
//! Data flows one way: suite + episodes → records (append-only) → report (pure function of
//! the records, apart from its last, wall-clock section).

pub mod agents;
pub mod check;
pub mod merge;
pub mod noise_fit;
pub mod observers;
pub mod outputs;
pub mod plots;
pub mod record;
pub mod renderers;
pub mod report;
pub mod runner;
pub mod segmentation;
pub mod shard;
pub mod stats;
pub mod suite;
pub mod taxonomy;
