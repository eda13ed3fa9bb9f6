//! The `bench run` / `bench merge` commands: parsed arguments → validated options → run →
//! report, with a progress bar on stderr.

use std::path::PathBuf;
use std::sync::Mutex;

use anyhow::Result;

use super::report;
use super::runner::{self, Progress, RunOptions};
use super::shard::Shard;
use super::suite::SuiteRef;

/// `ieve bench run`.
pub fn run(
    suite: &SuiteRef,
    episodes: Option<PathBuf>,
    scenes: Option<PathBuf>,
    limit: Option<usize>,
    shard: Shard,
    threads: Option<usize>,
    out: PathBuf,
) -> Result<()> {
    let suite = suite.load()?;
    let opts = RunOptions {
        suite,
        episodes,
        scenes,
        limit,
        shard,
        threads,
        out: out.clone(),
    };
    let last_print = Mutex::new(0usize);
    let bar = |p: &Progress| {
        if let Ok(mut last) = last_print.lock() {
            if p.done == *last {
                return;
            }
            *last = p.done;
        }
        let width = 30;
        let filled = (p.done * width)
            .checked_div(p.total)
            .unwrap_or(width)
            .min(width);
        eprint!(
            "\r[{}{}] {}/{} episodes, Success@1m {:.2}, {} errors, {:.0} episodes/h ",
            "#".repeat(filled),
            "-".repeat(width - filled),
            p.done,
            p.total,
            p.successes as f64 / p.done.max(1) as f64,
            p.errors,
            p.done as f64 / p.elapsed_secs.max(1e-9) * 3600.0
        );
    };
    let outcome = runner::run(&opts, &bar)?;
    eprintln!();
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
    println!("{}", out.join("report.md").display());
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
    println!("{}", out.join("report.md").display());
    Ok(())
}
