//! `ieve episodes check`: prints and writes [`ieve_bench::check`]'s summary.

use std::path::{Path, PathBuf};

use anyhow::Result;
use ieve_bench::check::GeodesicCheck;
use ieve_io::write_atomic;

/// `ieve episodes check`.
pub fn run(episodes: &Path, scenes: Option<&Path>, out: Option<&PathBuf>) -> Result<()> {
    let summary = ieve_bench::check::check(episodes, scenes)?;
    outln!(
        "{} episodes (generator versions {:?}): {} starts unreachable, {} changed by > 1%, {} by \
         > 5%; relative change median {:+.4}, |change| p95 {:.4}; {} goals have {} view points \
         off their starts' island",
        summary.episodes,
        summary.generator_versions,
        summary.unreachable_starts,
        summary.changed_over_1_percent,
        summary.changed_over_5_percent,
        summary.median_relative_change,
        summary.p95_abs_relative_change,
        summary.goals_with_unreachable_view_points,
        summary.unreachable_view_points,
    );
    let mut worst: Vec<&GeodesicCheck> = summary.checks.iter().collect();
    worst.sort_by(|a, b| {
        let key = |c: &GeodesicCheck| c.relative_change().map_or(f32::INFINITY, f32::abs);
        key(b).total_cmp(&key(a))
    });
    for c in worst.iter().take(5) {
        outln!(
            "  {} episode {}: stored {:.2} m, now {}",
            ieve_sim::episode::scene_basename(&c.scene_id),
            c.episode_id,
            c.stored_m,
            c.recomputed_m
                .map_or("unreachable".to_string(), |d| format!("{d:.2} m")),
        );
    }
    if let Some(path) = out {
        write_atomic(path, &serde_json::to_vec_pretty(&summary)?)?;
        outln!("-> {}", path.display());
    }
    Ok(())
}
