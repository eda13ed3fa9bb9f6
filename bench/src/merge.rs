//! `ieve bench merge`: shard folders of one sharded run → one run folder whose `plan.json`,
//! records and report equal those of the same run on one machine (the report's wall-clock
//! section aside).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use crate::record::{self, EpisodeKey, EpisodeRecord, RunPlan};
use crate::runner::{episodes_file, variant_dir, write_summaries};
use crate::shard::Shard;

/// Merges `shards` (folders written by `bench run --shard I/N`, all N of them) into `out`.
#[expect(
    clippy::too_many_lines,
    reason = "every check of the shards (each given once, one plan, every episode's records there) passes before the first write, read in one place"
)]
pub fn merge(out: &Path, shards: &[PathBuf]) -> Result<RunPlan> {
    if shards.is_empty() {
        bail!("bench merge: no shard folders given");
    }
    let plans: Vec<RunPlan> = shards
        .iter()
        .map(|d| RunPlan::read(&d.join("plan.json")))
        .collect::<Result<_>>()?;
    let first = &plans[0];
    let count = first.shard.count;
    for (dir, p) in shards.iter().zip(&plans) {
        let path = dir.join("plan.json");
        let field = if p.suite != first.suite {
            Some("suite")
        } else if p.episodes != first.episodes {
            Some("episodes")
        } else if p.scenes != first.scenes {
            Some("scenes")
        } else if p.limit != first.limit {
            Some("limit")
        } else if p.total_episodes != first.total_episodes {
            Some("total_episodes")
        } else if p.shard.count != count {
            Some("shard.count")
        } else if p.generator_versions != first.generator_versions {
            Some("generator_versions")
        } else {
            None
        };
        if let Some(field) = field {
            bail!(
                "{}: {field} differs from {}'s: not shards of one run",
                path.display(),
                shards[0].join("plan.json").display()
            );
        }
        if std::fs::canonicalize(dir).ok() == std::fs::canonicalize(out).ok() {
            bail!("--out {} is one of the shard folders", out.display());
        }
    }
    let indices: Vec<usize> = plans.iter().map(|p| p.shard.index).collect();
    let unique: BTreeSet<usize> = indices.iter().copied().collect();
    if unique.len() != indices.len() {
        bail!("shard indices {indices:?}: a shard is given twice");
    }
    let missing: Vec<usize> = (0..count).filter(|i| !unique.contains(i)).collect();
    if !missing.is_empty() {
        // Named up to a few (a run of a million shards would print megabytes).
        const NAMED: usize = 8;
        let mut names: Vec<String> = missing
            .iter()
            .take(NAMED)
            .map(|&i| Shard { index: i, count }.to_string())
            .collect();
        if missing.len() > NAMED {
            names.push(format!("and {} more", missing.len() - NAMED));
        }
        bail!(
            "{} of the {count} shards are missing: {}",
            missing.len(),
            names.join(", ")
        );
    }
    let mut keys: Vec<EpisodeKey> = plans
        .iter()
        .flat_map(|p| p.episode_keys.iter().cloned())
        .collect();
    keys.sort();
    keys.dedup();
    if keys.len() != first.total_episodes {
        bail!(
            "the shards hold {} distinct episodes, their plans say {}",
            keys.len(),
            first.total_episodes
        );
    }
    let merged = RunPlan {
        shard: Shard::ALL,
        episode_keys: keys,
        ..first.clone()
    };
    // Every shard's records, all of them there, before anything is written.
    let mut merged_records = Vec::new();
    for v in &merged.suite.variants {
        let mut all: BTreeMap<EpisodeKey, EpisodeRecord> = BTreeMap::new();
        for (dir, p) in shards.iter().zip(&plans) {
            let mine: BTreeSet<&EpisodeKey> = p.episode_keys.iter().collect();
            let mut recs = record::read_variant_records(
                &episodes_file(dir, &v.name),
                &v.name,
                &v.fingerprint(&p.suite.env),
            )?;
            recs.retain(|k, _| mine.contains(k));
            if recs.len() < mine.len() {
                bail!(
                    "{}: shard {} is incomplete: variant {} lacks {} of its {} episodes \
                     (finish it with `ieve bench run` on the same --out)",
                    dir.display(),
                    p.shard,
                    v.name,
                    mine.len() - recs.len(),
                    mine.len()
                );
            }
            all.extend(recs);
        }
        merged_records.push((&v.name, all));
    }
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    // One process at a time writes a run folder (see `runner::run`).
    let _lock = ieve_io::lock::FolderLock::acquire(out)
        .with_context(|| format!("--out {}", out.display()))?;
    let plan_path = out.join("plan.json");
    if plan_path.exists() {
        RunPlan::read(&plan_path)?.check_same(&merged, &plan_path)?;
    }
    ieve_io::write_atomic(&plan_path, &serde_json::to_vec_pretty(&merged)?)?;
    for (name, all) in &merged_records {
        std::fs::create_dir_all(variant_dir(out, name))
            .with_context(|| format!("creating {}", variant_dir(out, name).display()))?;
        record::write_records(&episodes_file(out, name), all)?;
    }
    let mut sessions_bytes = Vec::new();
    for dir in shards {
        for s in record::read_sessions(&dir.join("sessions.jsonl"))? {
            serde_json::to_writer(&mut sessions_bytes, &s)?;
            sessions_bytes.push(b'\n');
        }
    }
    ieve_io::write_atomic(&out.join("sessions.jsonl"), &sessions_bytes)?;
    write_summaries(out, &merged)?;
    Ok(merged)
}
