//! The `bench run` / `bench merge` commands: parsed arguments → validated options → run →
//! report, with progress on stderr ([`crate::progress`]).

use std::path::PathBuf;
use std::sync::OnceLock;
use std::time::Instant;

use anyhow::{Result, bail};

use super::report;
use super::runner::{self, Progress, RunOptions};
use super::shard::Shard;
use super::suite::Suite;
use crate::progress;

/// `ieve bench run`.
pub fn run(
    suite: Suite,
    episodes: Option<PathBuf>,
    scenes: Option<PathBuf>,
    limit: Option<usize>,
    shard: Shard,
    threads: Option<usize>,
    out: PathBuf,
) -> Result<()> {
    let opts = RunOptions {
        suite,
        episodes,
        scenes,
        limit,
        shard,
        threads,
        out: out.clone(),
    };
    // Made on the first report, which brings the total (episodes left to run).
    let display: OnceLock<progress::Progress> = OnceLock::new();
    let started = Instant::now();
    let report_progress = |p: &Progress| {
        display
            .get_or_init(|| {
                progress::Progress::since(
                    started,
                    progress::Spec::episodes(
                        format!("bench run {} shard {}", opts.suite.name, opts.shard),
                        "Success@1m",
                    ),
                    p.total as u64,
                    true,
                )
            })
            .update(p.done as u64, p.successes as u64, p.errors as u64);
    };
    let outcome = runner::run(&opts, &report_progress);
    if let Some(d) = display.get() {
        d.finish();
    }
    let outcome = outcome?;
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
    // Everything is written; a variant none of whose episodes ran is still a failure.
    for (name, records) in runner::collect(&out, &outcome.plan)? {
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

/// `ieve bench merge`.
pub fn merge(out: PathBuf, shards: &[PathBuf]) -> Result<()> {
    let plan = super::merge::merge(&out, shards)?;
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
