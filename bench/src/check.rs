//! `ieve episodes check`: recomputes every episode's start geodesic distance on the current
//! navigation grid and compares it with the one stored in the file (`info.geodesic_distance`),
//! the way habitat-lab checks geodesics against golden files. It also counts view points that
//! lie off the start's island (sealed floor). Use it on files written by an older generator, or
//! on someone else's episodes, before trusting SPL over them.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, Result};
use glam::Vec3;
use ieve_sim::env::EnvSpec;
use ieve_sim::episode::{Episode, EpisodeDataset};
use ieve_sim::nav::NavGrid;
use rayon::prelude::*;
use serde::Serialize;

/// One episode's stored and recomputed start geodesic.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct GeodesicCheck {
    pub scene_id: String,
    pub episode_id: String,
    /// The goal's key (`<scene>_<object id>`).
    pub goal: String,
    pub generator_version: u32,
    pub stored_m: f32,
    /// `None` when the start cannot reach any view point on the current grid.
    pub recomputed_m: Option<f32>,
    /// View points of the goal not on the start's island (or not navigable at all).
    pub unreachable_view_points: usize,
    pub view_points: usize,
}

impl GeodesicCheck {
    /// recomputed / stored − 1 (`None` when unreachable).
    pub fn relative_change(&self) -> Option<f32> {
        self.recomputed_m.map(|d| d / self.stored_m.max(1e-6) - 1.0)
    }
}

/// The summary `ieve episodes check` prints and writes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CheckSummary {
    pub episodes: usize,
    pub generator_versions: BTreeMap<u32, usize>,
    pub unreachable_starts: usize,
    pub changed_over_1_percent: usize,
    pub changed_over_5_percent: usize,
    pub median_relative_change: f32,
    pub p95_abs_relative_change: f32,
    /// Goals with at least one view point off the island of their episodes' starts.
    pub goals_with_unreachable_view_points: usize,
    pub unreachable_view_points: usize,
    pub checks: Vec<GeodesicCheck>,
}

/// Recomputes the start geodesics of one scene's episodes.
fn check_scene(
    grid: &NavGrid,
    dataset: &EpisodeDataset,
    episodes: &[&Episode],
) -> Result<Vec<GeodesicCheck>> {
    let mut fields: BTreeMap<String, ieve_sim::nav::DistanceField> = BTreeMap::new();
    let mut out = Vec::new();
    for e in episodes {
        let key = e.goal_key();
        let goal = dataset
            .goals
            .get(&key)
            .with_context(|| format!("episode {}: no goal {key}", e.episode_id))?;
        let points: Vec<Vec3> = goal.view_point_positions().collect();
        let field = fields
            .entry(key.clone())
            .or_insert_with(|| grid.distance_field(&points));
        let start = Vec3::from_array(e.start_position);
        let island = grid.island(start);
        let unreachable = points
            .iter()
            .filter(|p| island.is_none() || grid.island(**p) != island)
            .count();
        out.push(GeodesicCheck {
            scene_id: e.scene_id.clone(),
            episode_id: e.episode_id.clone(),
            goal: key,
            generator_version: ieve_sim::sampling::generator_version(e),
            stored_m: e.info.geodesic_distance,
            recomputed_m: field.distance(start),
            unreachable_view_points: unreachable,
            view_points: points.len(),
        });
    }
    Ok(out)
}

fn quantile(sorted: &[f32], q: f64) -> f32 {
    if sorted.is_empty() {
        return f32::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// Summarises per-episode checks (pure; tested).
pub fn summarise(checks: Vec<GeodesicCheck>) -> CheckSummary {
    let mut versions = BTreeMap::new();
    for c in &checks {
        *versions.entry(c.generator_version).or_insert(0) += 1;
    }
    let mut rel: Vec<f32> = checks.iter().filter_map(|c| c.relative_change()).collect();
    rel.sort_by(f32::total_cmp);
    let mut abs: Vec<f32> = rel.iter().map(|r| r.abs()).collect();
    abs.sort_by(f32::total_cmp);
    let unreachable_starts = checks.iter().filter(|c| c.recomputed_m.is_none()).count();
    let over = |t: f32| {
        checks
            .iter()
            .filter(|c| c.relative_change().is_none_or(|r| r.abs() > t))
            .count()
    };
    let mut by_goal: BTreeMap<&str, usize> = BTreeMap::new();
    for c in &checks {
        let e = by_goal.entry(&c.goal).or_insert(0);
        *e = (*e).max(c.unreachable_view_points);
    }
    CheckSummary {
        episodes: checks.len(),
        generator_versions: versions,
        unreachable_starts,
        changed_over_1_percent: over(0.01),
        changed_over_5_percent: over(0.05),
        median_relative_change: quantile(&rel, 0.5),
        p95_abs_relative_change: quantile(&abs, 0.95),
        goals_with_unreachable_view_points: by_goal.values().filter(|&&n| n > 0).count(),
        unreachable_view_points: by_goal.values().sum(),
        checks,
    }
}

/// Checks every episode of `episodes` (scenes resolved as the runner does), in parallel over
/// scenes.
pub fn check(episodes: &Path, scenes: Option<&Path>) -> Result<CheckSummary> {
    let dataset = crate::runner::read_dataset(episodes, scenes)?;
    let spec = EnvSpec::default();
    let mut by_scene: BTreeMap<&str, Vec<&Episode>> = BTreeMap::new();
    for e in &dataset.episodes {
        by_scene.entry(&e.scene_id).or_default().push(e);
    }
    let scenes_list: Vec<(&str, Vec<&Episode>)> = by_scene.into_iter().collect();
    let per_scene: Vec<Result<Vec<GeodesicCheck>>> = scenes_list
        .par_iter()
        .map(|(scene_id, eps)| {
            let path = crate::runner::scene_path(scene_id, scenes);
            let scene = ieve_scenes::load_scene(&path)
                .with_context(|| format!("loading {}", path.display()))?;
            let grid = NavGrid::build(&scene, &spec.nav)
                .with_context(|| format!("navigation grid of {}", path.display()))?;
            check_scene(&grid, &dataset, eps)
        })
        .collect();
    let mut checks = Vec::new();
    for r in per_scene {
        checks.extend(r?);
    }
    Ok(summarise(checks))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(goal: &str, stored: f32, now: Option<f32>, off: usize) -> GeodesicCheck {
        GeodesicCheck {
            scene_id: "s".into(),
            episode_id: format!("{goal}{now:?}"),
            goal: goal.into(),
            generator_version: 1,
            stored_m: stored,
            recomputed_m: now,
            unreachable_view_points: off,
            view_points: 10,
        }
    }

    #[test]
    fn summary_counts_changes_and_unreachable_starts() {
        let s = summarise(vec![
            check("s_1", 10.0, Some(10.05), 0),
            check("s_1", 10.0, Some(9.8), 0),
            check("s_2", 10.0, Some(5.0), 3),
            check("s_2", 10.0, None, 3),
        ]);
        assert_eq!(s.episodes, 4);
        assert_eq!(s.unreachable_starts, 1);
        assert_eq!(
            s.changed_over_1_percent, 3,
            "-2%, -50% and the unreachable one"
        );
        assert_eq!(s.changed_over_5_percent, 2);
        assert!((s.median_relative_change - -0.02).abs() < 1e-6);
        assert_eq!(s.generator_versions.get(&1), Some(&4));
        assert_eq!(s.goals_with_unreachable_view_points, 1);
        assert_eq!(s.unreachable_view_points, 3);
    }
}
