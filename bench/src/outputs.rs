//! IEVE's own per-episode files of a single-folder run (`ieve run`): the per-step trace
//! (`traces/<scene>__<episode>.json`, an [`ieve_agent::EpisodeReport`]), the top-down map
//! (`viz/…png`) and the summary over the traces (`agent_summary.json`).

use std::path::{Path, PathBuf};

use anyhow::Result;
use ieve_agent::{EpisodeReport, IeveAgent, IeveConfig};
use ieve_sim::episode::Episode;

use ieve_io::write_atomic;

/// The IEVE agent's own figures over a batch's episodes (from `<out>/traces/`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IeveRunSummary {
    pub config: IeveConfig,
    /// Episodes with a trace.
    pub episodes: usize,
    /// Goal images whose classification found no qualifying segment (searched for any
    /// category instead).
    pub classification_failures: usize,
    pub steps: u64,
    /// Share of steps that ran the matcher.
    pub matcher_step_share: f64,
    /// Mapping + planning per step (no perception, no matching), milliseconds: mean over all
    /// steps, and the 95th percentile and maximum.
    pub map_plan_ms_mean: f64,
    pub map_plan_ms_p95: f64,
    pub map_plan_ms_max: f64,
    /// Mean matcher call (extract view + match), milliseconds, over steps that ran it.
    pub matching_ms_mean: f64,
    pub rejected_candidates: u64,
    /// Episodes that confirmed a goal.
    pub confirmed: usize,
}

/// `<scene>__<episode>` with anything but letters, digits, `-` and `_` replaced by `_`.
pub fn episode_file_name(e: &Episode) -> String {
    let clean = |s: &str| -> String {
        s.chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect()
    };
    format!(
        "{}__{}",
        clean(ieve_sim::episode::scene_basename(&e.scene_id)),
        clean(&e.episode_id)
    )
}

/// The goal's position in the episode's start frame (X forward, Y left), metres.
pub fn goal_in_start_frame(e: &Episode, goal: &ieve_sim::episode::Goal) -> (f32, f32) {
    let start = e.start_position_vec();
    let yaw = e.start_yaw_rad();
    let fwd = glam::Vec3::new(-yaw.sin(), 0.0, -yaw.cos());
    let left = glam::Vec3::new(-yaw.cos(), 0.0, yaw.sin());
    let rel = glam::Vec3::from_array(goal.position) - start;
    (rel.dot(fwd), rel.dot(left))
}

/// Writes the agent's trace to `trace` and, with `viz`, its map.
pub fn write_ieve_outputs(
    agent: &IeveAgent,
    trace: &Path,
    viz: Option<PathBuf>,
    goal_xy_m: (f32, f32),
) -> Result<()> {
    let Some(report) = agent.report() else {
        return Ok(());
    };
    write_atomic(trace, &serde_json::to_vec(report)?)?;
    if let (Some(path), Some(map)) = (viz, agent.map()) {
        let (confirmed, rejected) = agent.goal_cells();
        let img = ieve_agent::viz::render_map(map, report, confirmed, rejected, Some(goal_xy_m), 2);
        ieve_io::png::write(
            &path,
            img.width(),
            img.height(),
            ieve_io::png::Pixels::Rgb8(img.as_raw()),
        )?;
    }
    Ok(())
}

/// The agent summary over the traces of `episodes` found in `traces_dir`.
pub fn ieve_summary(
    config: &IeveConfig,
    episodes: &[Episode],
    traces_dir: &Path,
) -> Result<IeveRunSummary> {
    let mut s = IeveRunSummary {
        config: config.clone(),
        episodes: 0,
        classification_failures: 0,
        steps: 0,
        matcher_step_share: 0.0,
        map_plan_ms_mean: 0.0,
        map_plan_ms_p95: 0.0,
        map_plan_ms_max: 0.0,
        matching_ms_mean: 0.0,
        rejected_candidates: 0,
        confirmed: 0,
    };
    let mut map_plan: Vec<f32> = Vec::new();
    let (mut matcher_steps, mut matching_ms) = (0u64, 0.0f64);
    for e in episodes {
        let path = traces_dir.join(format!("{}.json", episode_file_name(e)));
        let Ok(bytes) = std::fs::read(&path) else {
            continue;
        };
        let r: EpisodeReport = ieve_io::json::parse(&bytes, &path)?;
        s.episodes += 1;
        s.classification_failures += r.classification_failed as usize;
        s.steps += r.steps as u64;
        s.rejected_candidates += r.rejected_candidates as u64;
        s.confirmed += r.confirmed_at_step.is_some() as usize;
        for t in &r.trace {
            map_plan.push(t.map_plan_ms);
            if t.matcher_ran {
                matcher_steps += 1;
                matching_ms += t.matching_ms as f64;
            }
        }
    }
    if !map_plan.is_empty() {
        s.map_plan_ms_mean =
            map_plan.iter().map(|&v| v as f64).sum::<f64>() / map_plan.len() as f64;
        map_plan.sort_by(f32::total_cmp);
        s.map_plan_ms_p95 = map_plan[(map_plan.len() * 95 / 100).min(map_plan.len() - 1)] as f64;
        s.map_plan_ms_max = *map_plan.last().unwrap_or(&0.0) as f64;
        s.matcher_step_share = matcher_steps as f64 / map_plan.len() as f64;
    }
    if matcher_steps > 0 {
        s.matching_ms_mean = matching_ms / matcher_steps as f64;
    }
    Ok(s)
}
