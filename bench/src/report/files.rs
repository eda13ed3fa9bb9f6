//! The files of a [`Report`] besides `report.md`: `results.json`, `cost.json`, `plots/*.svg`
//! and `gallery/*.svg`.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::Result;
use ieve_scenes::Annotation;
use serde::Serialize;

use super::data::{COST_PARTS, OrderingResult, Report, Row};
use crate::plots::{self, TrajectoryMap};
use crate::record::Mode;
use crate::runner::{self, scene_path};
use crate::taxonomy::Outcome;

/// `results.json`: the deterministic part of the report as data.
#[derive(Clone, Debug, Serialize)]
pub struct Results<'a> {
    pub suite: &'a str,
    pub episodes: usize,
    pub rows: &'a [Row],
    pub orderings: &'a [OrderingResult],
    /// Episodes per decisive event, per variant with decisions (see [`crate::taxonomy`]).
    pub taxonomy: &'a BTreeMap<String, BTreeMap<Outcome, usize>>,
}

impl Report {
    /// What `results.json` holds.
    pub fn results(&self) -> Results<'_> {
        Results {
            suite: &self.header.suite,
            episodes: self.header.planned,
            rows: &self.rows,
            orderings: &self.orderings,
            taxonomy: &self.taxonomy,
        }
    }

    /// What `cost.json` holds.
    pub fn cost_json(&self) -> serde_json::Value {
        let json_rows: Vec<serde_json::Value> = self
            .cost
            .variants
            .iter()
            .map(|c| {
                serde_json::json!({
                    "variant": c.variant, "episodes": c.episodes,
                    "mean_secs_per_episode": c.mean_secs_per_episode,
                    "episodes_per_hour_per_worker": c.episodes_per_hour_per_worker,
                    "mean_secs": COST_PARTS.iter().zip(c.parts).map(|(k, v)| (k.to_string(), v)).collect::<BTreeMap<_, _>>(),
                })
            })
            .collect();
        serde_json::json!({ "variants": json_rows, "sessions": self.cost.sessions })
    }
}

/// Writes the plots into `plots_dir`.
pub fn write_plots(r: &Report, plots_dir: &Path) -> Result<()> {
    for b in &r.breakdowns {
        ieve_io::write_atomic(
            &plots_dir.join(b.file),
            plots::grouped_bars(b.title, "Success@1m", &b.groups, &b.cells).as_bytes(),
        )?;
    }
    let modes = Mode::ALL.map(|m| m.name());
    if !r.mode_steps.is_empty() {
        ieve_io::write_atomic(
            &plots_dir.join("modes.svg"),
            plots::stacked_bars(
                "Mean steps per episode by mode",
                &modes,
                &r.mode_steps,
                "steps",
            )
            .as_bytes(),
        )?;
    }
    if !r.cost.mode_secs.is_empty() {
        ieve_io::write_atomic(
            &plots_dir.join("mode_secs.svg"),
            plots::stacked_bars(
                "Mean wall time per episode by mode",
                &modes,
                &r.cost.mode_secs,
                "s",
            )
            .as_bytes(),
        )?;
    }
    let rows: Vec<(String, Vec<f64>)> = r
        .cost
        .variants
        .iter()
        .map(|c| (c.variant.clone(), c.parts.to_vec()))
        .collect();
    ieve_io::write_atomic(
        &plots_dir.join("cost.svg"),
        plots::stacked_bars(
            "Mean wall time per episode by part",
            &COST_PARTS,
            &rows,
            "s",
        )
        .as_bytes(),
    )?;
    Ok(())
}

/// Draws the gallery into `dir`: the scenes' annotations and the dataset's view points are
/// read here (a missing one draws without).
pub fn write_gallery(r: &Report, dir: &Path) -> Result<()> {
    if r.gallery.is_empty() {
        return Ok(());
    }
    let scenes = r.header.scenes.as_deref();
    let dataset = runner::read_dataset(&r.header.episodes_path, scenes).ok();
    let mut annotations: BTreeMap<String, Option<Annotation>> = BTreeMap::new();
    for g in &r.gallery {
        for e in &g.entries {
            let ann = annotations
                .entry(e.scene_id.clone())
                .or_insert_with(|| {
                    let glb = scene_path(&e.scene_id, scenes);
                    ieve_scenes::gltf_io::scene_files(&glb)
                        .ok()
                        .and_then(|(a, _)| ieve_scenes::gltf_io::read_annotation(&a).ok())
                })
                .as_ref();
            let episode = dataset.as_ref().and_then(|d| {
                d.episodes
                    .iter()
                    .find(|x| x.scene_id == e.scene_id && x.episode_id == e.episode_id)
                    .and_then(|x| d.goal(x).map(|goal| (x, goal)))
            });
            let view_points: Vec<[f32; 2]> = episode
                .map(|(_, goal)| goal.view_point_positions().map(|p| [p.x, p.z]).collect())
                .unwrap_or_default();
            let goal_id = episode.map_or(u32::MAX, |(_, goal)| goal.object_id);
            let title = format!(
                "{} · {} #{} · {} · {:.1} m",
                g.variant, e.scene, e.episode_id, e.category, e.start_geodesic_m
            );
            let svg = plots::trajectory_map(
                ann,
                &TrajectoryMap {
                    title: &title,
                    goal_object_id: goal_id,
                    view_points_xz_m: &view_points,
                    trajectory_xz_m: &e.trajectory_xz_m,
                    success: e.success,
                },
            );
            ieve_io::write_atomic(&dir.join(&e.file), svg.as_bytes())?;
        }
    }
    Ok(())
}
