//! The `run`, `bench run`, `bench merge` and `bench report` commands: parsed arguments → validated options →
//! the harness's runner ([`ieve_bench::runner`]) → report, with progress on stderr
//! ([`crate::progress`]).

use std::path::PathBuf;
use std::sync::OnceLock;
use std::time::Instant;

use anyhow::{Result, bail};
use ieve_bench::agents::AgentSpec;
use ieve_bench::record::Layout;
use ieve_bench::report;
use ieve_bench::runner::{self, Outputs, Progress, RunOptions, RunOutcome};
use ieve_bench::shard::Shard;
use ieve_bench::suite::{Suite, SuiteRef};

use crate::progress;

/// `ieve bench run`'s arguments.
#[derive(clap::Args)]
pub struct BenchRunArgs {
    /// smoke, table1, table2, eve, cameras (built in), or a suite FILE.json.
    #[arg(long)]
    pub suite: SuiteRef,
    /// A split folder or its `<split>.json.gz` (default: the suite's).
    #[arg(long)]
    pub episodes: Option<PathBuf>,
    /// Folder holding the scenes (default: each episode's scene_id as a path).
    #[arg(long)]
    pub scenes: Option<PathBuf>,
    /// Run N episodes, evenly spaced through the (scene_id, episode_id) order (default:
    /// all of them).
    #[arg(long, allow_hyphen_values = true)]
    pub limit: Option<usize>,
    /// Run an evenly spaced N of the planned episodes before the others (same plan, same
    /// results; a run stopped on the way then holds an evenly spread subset to report).
    #[arg(long, allow_hyphen_values = true)]
    pub first: Option<usize>,
    /// Run shard I of N (0-based): the episodes at positions ≡ I mod N.
    #[arg(long, default_value = "0/1", allow_hyphen_values = true)]
    pub shard: Shard,
    /// Worker threads (default: one per core).
    #[arg(long, allow_hyphen_values = true)]
    pub threads: Option<usize>,
    /// Run only these variants of the suite (comma-separated names; the plan is the suite
    /// cut down to them, and its orderings between them).
    #[arg(long, value_delimiter = ',')]
    pub variants: Vec<String>,
    /// Run folder: plan.json, <variant>/episodes.jsonl, report.md; a folder with results
    /// of the same plan already in it is resumed.
    #[arg(long)]
    pub out: PathBuf,
}

/// `ieve bench run`.
pub fn run(a: BenchRunArgs) -> Result<()> {
    let mut suite = a.suite.load()?;
    if !a.variants.is_empty() {
        suite = suite.only(&a.variants)?;
    }
    let out = a.out;
    let opts = RunOptions {
        suite,
        episodes: a.episodes,
        scenes: a.scenes,
        limit: a.limit,
        first: a.first,
        shard: a.shard,
        threads: a.threads,
        out: out.clone(),
        layout: Layout::Suite,
        outputs: Outputs::default(),
    };
    let label = format!("bench run {} shard {}", opts.suite.name, opts.shard);
    let outcome = run_with_progress(&opts, label)?;
    eprintln!(
        "suite {}: {} variants × {} episodes (shard {} of the {} planned); ran {}, {} already \
         done, {} errors, {:.1} s on {} threads",
        outcome.plan.suite.name,
        outcome.plan.suite.variants.len(),
        outcome.plan.episode_keys.len(),
        outcome.plan.shard,
        outcome.plan.total_episodes,
        outcome.ran,
        outcome.resumed,
        outcome.errors,
        outcome.wall_secs,
        outcome.threads
    );
    report::write_report(&out)?;
    outln!("{}", out.join("report.md").display());
    all_failed_is_an_error(&opts, &outcome)
}

/// `ieve run`: one agent over episodes, a one-variant plan of the same runner written straight
/// into `out` (records, `summary.json`, IEVE's traces); prints the summaries.
#[expect(
    clippy::too_many_arguments,
    reason = "the flags of `ieve run`, each its own argument"
)]
pub fn run_single(
    agent: AgentSpec,
    env: ieve_sim::env::EnvSpec,
    episodes: PathBuf,
    scenes: Option<PathBuf>,
    limit: Option<usize>,
    threads: Option<usize>,
    out: PathBuf,
    outputs: Outputs,
) -> Result<()> {
    let name = agent.kind_name().to_string();
    let description = format!("ieve run --agent {name}");
    let suite = Suite::single(&name, &name, description, &episodes, env, agent)?;
    let opts = RunOptions::single(suite, scenes, limit, threads, out.clone(), outputs);
    let outcome = run_with_progress(&opts, name.clone())?;
    eprintln!(
        "ran {} episodes of {name}, {} already done, in {}",
        outcome.ran,
        outcome.resumed,
        out.join("episodes.jsonl").display()
    );
    let records = runner::collect(&out, &outcome.plan)?;
    for r in records.iter().flat_map(|(_, rs)| rs.values()) {
        if let Some(err) = &r.result.error {
            eprintln!(
                "episode {} ({}) failed: {err}",
                r.result.episode_id, r.result.scene_id
            );
        }
    }
    outln!(
        "{}",
        std::fs::read_to_string(out.join("summary.json"))
            .map_err(|e| anyhow::anyhow!("reading {}: {e}", out.join("summary.json").display()))?
            .trim_end()
    );
    let agent_summary = out.join("agent_summary.json");
    if let Ok(bytes) = std::fs::read(&agent_summary) {
        let mut v: serde_json::Value = ieve_io::json::parse(&bytes, &agent_summary)?;
        if let Some(o) = v.as_object_mut() {
            o.remove("config");
        }
        outln!("{}", serde_json::to_string_pretty(&v)?);
    }
    all_failed_is_an_error(&opts, &outcome)
}

/// A variant none of whose episodes ran is a failure (everything else is already written).
fn all_failed_is_an_error(opts: &RunOptions, outcome: &RunOutcome) -> Result<()> {
    for (name, records) in runner::collect(&opts.out, &outcome.plan)? {
        let first = records.values().find_map(|r| r.result.error.as_deref());
        if let Some(first) = first
            && records.values().all(|r| r.result.error.is_some())
        {
            bail!(
                "variant {name}: all {} episodes failed (the first: {first})",
                records.len()
            );
        }
    }
    Ok(())
}

/// Runs `opts` with a progress display on stderr, its lines starting with `label`.
fn run_with_progress(opts: &RunOptions, label: String) -> Result<RunOutcome> {
    // Made on the first report, which brings the total (episodes left to run).
    let display: OnceLock<progress::Progress> = OnceLock::new();
    let started = Instant::now();
    let report_progress = |p: &Progress| {
        display
            .get_or_init(|| {
                progress::Progress::since(
                    started,
                    progress::Spec::episodes(label.clone(), "Success@1m"),
                    p.total as u64,
                    true,
                )
            })
            .update(p.done as u64, p.successes as u64, p.errors as u64);
    };
    let outcome = runner::run(opts, &report_progress);
    if let Some(d) = display.get() {
        d.finish();
    }
    outcome
}

/// `ieve bench merge`.
pub fn merge(out: PathBuf, shards: &[PathBuf]) -> Result<()> {
    let plan = ieve_bench::merge::merge(&out, shards)?;
    report::write_report(&out)?;
    eprintln!(
        "merged {} shards: {} variants × {} episodes",
        shards.len(),
        plan.suite.variants.len(),
        plan.episode_keys.len()
    );
    outln!("{}", out.join("report.md").display());
    Ok(())
}

/// `ieve bench report`: rewrites a run folder's report from its plan and records.
pub fn report(out: PathBuf) -> Result<()> {
    report::write_report(&out)?;
    outln!("{}", out.join("report.md").display());
    Ok(())
}
