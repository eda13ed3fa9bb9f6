//! [`ModIinAgent`]: the Mod-IIN baseline (Krantz et al. 2023, home-robot's first release) on the
//! IEVE modules. It shares the online map ([`crate::mapping`]), the planner (traversible map,
//! FMM, ring short-term goal, frontier: [`crate::planner`]) and the matcher with IEVE; only its
//! decision rule and goal map differ:
//!
//! - it explores the FMM-nearest frontier **every step** (no verification, no candidates, no
//!   semantic channels: depth and RGB only, no ground truth);
//! - every `match_every_steps` steps it matches the whole view against the whole goal image; the
//!   goal is **found** when the summed match confidences reach `score_sum_threshold` *and* at
//!   least `min_projected_keypoints` of the matched view keypoints project into the map (valid
//!   depth within the vision range);
//! - the goal map is those projected keypoint cells, dilated by `goal_dilation_cells` (disk(11)
//!   in the release); the agent drives there and stops when the FMM distance is below the
//!   planner's stop distance.
//!
//! The release's threshold, 24.5 summed SuperGlue confidences, was set for SuperPoint with 1,024
//! keypoints. Summed confidences grow roughly with the keypoint budget, so the default here is
//! 24.5 · max_keypoints / 1024 for whichever matcher is configured (24.5 for XFeat at 1,024, 49
//! for DISK at 2,048); `score_sum_threshold` overrides it. This is a scaling argument, not a
//! calibration on our re-ID data.
//!
//! Differences from the release, on purpose: the goal image's keypoints are not masked to the
//! Detic segment of the goal object (the whole goal image is matched, as IEVE does); once found,
//! the goal map is kept (no re-matching while approaching).

use std::sync::Arc;
use std::time::Instant;

use crate::policy::{Agent, AgentError, AgentStatus, EpisodeStart, Granted};
use ieve_sim::env::Observations;
use ieve_sim::nav::SplitMix64;
use ieve_sim::physics::VelocityAction;
use ieve_sim::render::CameraSpec;
use serde::{Deserialize, Serialize};

use crate::mapping::{MapSpec, Pose, SemanticMap};
use crate::matching::{Features, Matcher, MatcherKind, MatcherSpec};
use crate::motion::{self, Motion};
use crate::planner::{self, Plan, PlannerSpec, Window};
use crate::policy::AgentCost;
use crate::switch::{Decision, Mode, StepDecision};

/// The release's summed-confidence threshold (SuperPoint 1,024 keypoints + SuperGlue).
pub const RELEASE_SCORE_SUM: f32 = 24.5;
/// The keypoint budget that threshold was set for.
pub const RELEASE_KEYPOINTS: u32 = 1024;

/// Mod-IIN's settings (plain data; fields left out take their defaults).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModIinConfig {
    pub matcher: MatcherSpec,
    /// Goal found when Σ match confidences ≥ this (`None`: 24.5 · max_keypoints / 1024).
    pub score_sum_threshold: Option<f32>,
    /// ... and at least this many matched view keypoints project into the map.
    pub min_projected_keypoints: usize,
    /// Goal map = projected keypoint cells dilated by this, cells (release: 11).
    pub goal_dilation_cells: usize,
    /// Frontier goal dilation, cells (release: 11 as well; the IEVE planner's default is 3).
    pub frontier_goal_dilation_cells: usize,
    /// Match every this many steps (release: 1).
    pub match_every_steps: u32,
    pub map: MapSpec,
    pub planner: PlannerSpec,
    /// Mixed into each episode's seed (recovery goals).
    pub seed: u64,
}

impl Default for ModIinConfig {
    fn default() -> Self {
        ModIinConfig {
            matcher: MatcherSpec::for_kind(MatcherKind::DiskLightglue),
            score_sum_threshold: None,
            min_projected_keypoints: 1,
            goal_dilation_cells: 11,
            frontier_goal_dilation_cells: 11,
            match_every_steps: 1,
            map: MapSpec::default(),
            planner: PlannerSpec::default(),
            seed: 0,
        }
    }
}

impl ModIinConfig {
    /// The threshold in force: the configured one, or the release's scaled to the keypoint
    /// budget.
    pub fn threshold(&self) -> f32 {
        self.score_sum_threshold.unwrap_or(
            RELEASE_SCORE_SUM * self.matcher.max_keypoints as f32 / RELEASE_KEYPOINTS as f32,
        )
    }

    /// Checks every field; messages name the field.
    pub fn validate(&self) -> Result<(), String> {
        if let Some(t) = self.score_sum_threshold
            && !(t.is_finite() && t > 0.0)
        {
            return Err(format!("score_sum_threshold = {t}: must be finite and > 0"));
        }
        if self.min_projected_keypoints == 0 {
            return Err("min_projected_keypoints = 0: must be ≥ 1".into());
        }
        if self.match_every_steps == 0 {
            return Err("match_every_steps = 0: must be ≥ 1".into());
        }
        self.map.validate().map_err(|m| format!("map: {m}"))?;
        self.matcher
            .validate()
            .map_err(|m| format!("matcher.{m}"))?;
        self.planner
            .validate()
            .map_err(|m| format!("planner: {m}"))?;
        Ok(())
    }
}

struct Episode {
    /// The embodiment, collision and stuck state (shared with IEVE).
    motion: Motion,
    map: SemanticMap,
    goal_features: Features,
    rng: SplitMix64,
    step: u32,
    unstuck: Option<(usize, u32)>,
    goal_cells: Option<Vec<usize>>,
    want_rgb: bool,
    cost: AgentCost,
    last_mode: Option<Mode>,
    last_decision: Option<StepDecision>,
    best_score_sum: f32,
    found_at_step: Option<u32>,
}

/// The Mod-IIN agent (see the module docs). Build once per batch (the matcher is shared);
/// `reset` starts an episode.
pub struct ModIinAgent {
    config: ModIinConfig,
    matcher: Arc<Matcher>,
    ep: Option<Box<Episode>>,
}

impl ModIinAgent {
    pub fn new(config: ModIinConfig, matcher: Arc<Matcher>) -> Result<ModIinAgent, AgentError> {
        config
            .validate()
            .map_err(|m| AgentError(format!("mod-iin config: {m}")))?;
        Ok(ModIinAgent {
            config,
            matcher,
            ep: None,
        })
    }

    pub fn config(&self) -> &ModIinConfig {
        &self.config
    }

    /// The step at which the goal was found, if it was.
    pub fn found_at_step(&self) -> Option<u32> {
        self.ep.as_ref().and_then(|e| e.found_at_step)
    }

    /// The largest summed match confidence seen this episode.
    pub fn best_score_sum(&self) -> f32 {
        self.ep.as_ref().map_or(0.0, |e| e.best_score_sum)
    }

    fn step(&mut self, obs: &Observations) -> Result<VelocityAction, AgentError> {
        let cfg = &self.config;
        let spec = &cfg.planner;
        let ep = self
            .ep
            .as_deref_mut()
            .ok_or_else(|| AgentError("act before reset".into()))?;
        let started = Instant::now();
        let pose = Pose::from_gps(obs.gps_m, obs.compass_rad);
        let size = ep.map.size;

        // Collision map and stuck detection (as IEVE's loop does it).
        ep.motion.note_collision(&mut ep.map, pose, spec);

        // Mapping: depth only.
        let t_mapping = Instant::now();
        ep.map.mark_agent(ep.motion.prev_pose, pose);
        ep.map.update(
            &ep.motion.camera,
            ep.motion.camera_height_m,
            obs.camera_pitch_rad,
            pose,
            &obs.depth_m,
            None,
        );
        let mapping_s = t_mapping.elapsed().as_secs_f64();
        let agent_cell = motion::agent_cell(&ep.map, pose)?;

        // The decision rule: Σ confidences against the goal image, keypoints on the map.
        let mut matching_s = 0.0;
        let was_found = ep.goal_cells.is_some();
        let mut score = None;
        if ep.goal_cells.is_none()
            && let Some(rgb) = obs.rgb.as_deref()
        {
            let t = Instant::now();
            let view = self
                .matcher
                .extract(rgb, obs.width, obs.height)
                .map_err(|e| AgentError(format!("matcher: {e}")))?;
            let found = self
                .matcher
                .match_features(&ep.goal_features, &view)
                .map_err(|e| AgentError(format!("matcher: {e}")))?;
            matching_s = t.elapsed().as_secs_f64();
            let score_sum: f32 = found.scores.iter().sum();
            score = Some(score_sum);
            ep.best_score_sum = ep.best_score_sum.max(score_sum);
            if score_sum >= cfg.threshold() {
                let mut cells: Vec<usize> = found
                    .pairs
                    .iter()
                    .filter_map(|&[_, iv]| {
                        let [u, v] = *view.keypoints_px.get(iv as usize)?;
                        project_pixel(
                            &ep.map,
                            &ep.motion.camera,
                            obs.camera_pitch_rad,
                            pose,
                            &obs.depth_m,
                            u,
                            v,
                        )
                    })
                    .collect();
                cells.sort_unstable();
                cells.dedup();
                if cells.len() >= cfg.min_projected_keypoints {
                    ep.goal_cells = Some(cells);
                    ep.found_at_step = Some(ep.step);
                }
            }
        }

        // Plan: the goal map once found, else the nearest frontier (or a recovery goal).
        let t_planning = Instant::now();
        let mut extra = vec![agent_cell];
        if let Some(g) = &ep.goal_cells {
            extra.extend(g.iter().copied());
        }
        if let Some((k, _)) = ep.unstuck {
            extra.push(k);
        }
        let win = Window::around(&ep.map, &extra, spec.plan_margin_cells);
        let obstacles = planner::obstacles(&ep.map, &win);
        let passable = planner::traversible(&ep.map, &win, &obstacles, agent_cell, spec);
        let plan_to = |goal: &[usize], dilation: usize| -> Plan {
            planner::plan(
                &win, size, &passable, agent_cell, goal, dilation, None, spec,
            )
            .0
        };
        if ep.motion.stuck && ep.unstuck.is_none() {
            ep.unstuck =
                motion::recovery_goal(&ep.map, agent_cell, spec, &mut ep.rng).map(|k| (k, ep.step));
        }
        ep.motion.stuck = false;
        let (mode, plan) = if let Some((k, since)) = ep.unstuck {
            let p = plan_to(&[k], spec.unstuck_goal_dilation_cells);
            if p.at_goal || p.short_term_goal.is_none() || ep.step >= since + spec.unstuck_max_steps
            {
                ep.unstuck = None;
            }
            (Mode::Recover, p)
        } else if let Some(goal) = &ep.goal_cells {
            (Mode::Exploit, plan_to(goal, cfg.goal_dilation_cells))
        } else {
            let f = planner::frontier(&ep.map, &win, spec.frontier_erosion_cells);
            let p = if f.is_empty() {
                Plan::NONE
            } else {
                plan_to(&f, cfg.frontier_goal_dilation_cells)
            };
            (Mode::Explore, p)
        };
        let planning_s = t_planning.elapsed().as_secs_f64();

        // Action.
        let stop = mode == Mode::Exploit && plan.at_goal;
        let (forward_m, turn_rad) = if stop {
            (0.0, 0.0)
        } else {
            ep.motion.steer(&ep.map, pose, plan.short_term_goal, spec)
        };
        let action = ep
            .motion
            .act(pose, forward_m, turn_rad, stop, obs.camera_pitch_rad, spec);
        ep.step += 1;
        // Colour for the next observation only when it will be matched.
        ep.want_rgb = ep.goal_cells.is_none() && ep.step % cfg.match_every_steps == 0;
        let total_s = started.elapsed().as_secs_f64();
        ep.cost.mapping_secs += mapping_s;
        ep.cost.matching_secs += matching_s;
        ep.cost.planning_secs += planning_s.max(total_s - mapping_s - matching_s);
        ep.last_mode = Some(mode);
        let found_now = ep.goal_cells.is_some() && !was_found;
        let decision = match mode {
            _ if found_now => Decision::ExploitCandidate,
            Mode::Recover => Decision::Unstuck,
            Mode::Exploit => Decision::ExploitConfirmed,
            Mode::Explore | Mode::Verify => Decision::Explore,
        };
        ep.last_decision = Some(StepDecision {
            decision,
            target_xy_m: ep
                .goal_cells
                .as_ref()
                .filter(|_| found_now)
                .and_then(|g| ep.map.centroid_m(g.iter().copied())),
            d_m: None,
            matches: score,
        });
        Ok(action)
    }
}

/// The map cell a view pixel (`u`, `v`: pixel coordinates, centres at integer + 0.5) projects
/// to through its depth, as [`SemanticMap::update`] projects points; `None` without valid
/// depth, beyond the vision range or off the map.
pub fn project_pixel(
    map: &SemanticMap,
    camera: &CameraSpec,
    pitch_rad: f32,
    pose: Pose,
    depth_m: &[f32],
    u: f32,
    v: f32,
) -> Option<usize> {
    let (w, h) = (camera.width_px, camera.height_px);
    let (col, row) = ((u - 0.5).round(), (v - 0.5).round());
    if !(col >= 0.0 && row >= 0.0 && (col as u32) < w && (row as u32) < h) {
        return None;
    }
    let d = *depth_m.get((row as u32 * w + col as u32) as usize)?;
    let eps = 1e-3;
    if !(d > camera.depth_min_m + eps && d < camera.depth_max_m - eps) {
        return None;
    }
    let f = camera.focal_px();
    let (cx, cy) = camera.principal_point_px();
    let (sp, cp) = pitch_rad.sin_cos();
    let (sy, cyaw) = pose.yaw_rad.sin_cos();
    let xc = (col - cx) / f * d;
    let yc = (cy - row) / f * d;
    let forward = d * cp - yc * sp;
    let left = -xc;
    let range_m = map.spec.vision_range_cells as f32 * map.spec.cell_m;
    if forward * forward + left * left > range_m * range_m {
        return None;
    }
    let px = pose.x_m + forward * cyaw - left * sy;
    let py = pose.y_m + forward * sy + left * cyaw;
    map.cell_of(px, py).map(|(x, y)| map.index(x, y))
}

impl Agent for ModIinAgent {
    fn reset(&mut self, start: &EpisodeStart) -> Result<(), AgentError> {
        let g = start.goal_image;
        let rgb = g
            .rgb
            .as_deref()
            .ok_or_else(|| AgentError("goal image has no colour".into()))?;
        let goal_features = self
            .matcher
            .extract(rgb, g.width, g.height)
            .map_err(|e| AgentError(format!("matcher, goal image: {e}")))?;
        let seed = motion::episode_seed(start.seed, self.config.seed);
        self.ep = Some(Box::new(Episode {
            motion: Motion::new(start),
            map: SemanticMap::new(&self.config.map),
            goal_features,
            rng: SplitMix64::new(seed),
            step: 0,
            unstuck: None,
            goal_cells: None,
            want_rgb: true,
            cost: AgentCost::default(),
            last_mode: None,
            last_decision: None,
            best_score_sum: 0.0,
            found_at_step: None,
        }));
        Ok(())
    }

    fn wants_rgb(&self) -> bool {
        self.ep.as_ref().is_some_and(|e| e.want_rgb)
    }

    fn act(
        &mut self,
        obs: &Observations,
        _granted: &Granted,
    ) -> Result<VelocityAction, AgentError> {
        self.step(obs)
    }

    /// The mode (explore, exploit or recover), the decision (on the step the goal is found:
    /// `ExploitCandidate` with the summed confidences as ω) and the cost (perception is always
    /// 0: Mod-IIN segments nothing).
    fn status(&self) -> AgentStatus {
        self.ep
            .as_ref()
            .map_or_else(AgentStatus::default, |e| AgentStatus {
                mode: e.last_mode,
                decision: e.last_decision,
                cost: e.cost,
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn threshold_scales_with_the_keypoint_budget() {
        let mut c = ModIinConfig {
            matcher: MatcherSpec::for_kind(MatcherKind::XfeatLighterglue),
            ..ModIinConfig::default()
        };
        c.matcher.max_keypoints = 1024;
        assert_eq!(c.threshold(), 24.5);
        c.matcher.max_keypoints = 2048;
        assert_eq!(c.threshold(), 49.0);
        c.score_sum_threshold = Some(10.0);
        assert_eq!(c.threshold(), 10.0);
        c.match_every_steps = 0;
        assert!(c.validate().unwrap_err().contains("match_every_steps"));
    }

    #[test]
    fn a_centre_pixel_projects_straight_ahead_at_its_depth() {
        let map = SemanticMap::new(&MapSpec::default());
        let camera = CameraSpec {
            width_px: 100,
            height_px: 100,
            hfov_deg: 90.0,
            depth_min_m: 0.5,
            depth_max_m: 5.0,
        };
        let depth = vec![2.0; 100 * 100];
        let pose = Pose {
            x_m: 0.0,
            y_m: 0.0,
            yaw_rad: 0.0,
        };
        // Pixel centre (49.5 + 0.5 = 50 is off the exact centre by half a pixel; use 50.0).
        let k = project_pixel(&map, &camera, 0.0, pose, &depth, 50.0, 50.0).unwrap();
        let (x, y) = (k % map.size, k / map.size);
        let (cx, cy) = map.cell_centre_m(x, y);
        assert!((cx - 2.0).abs() <= map.spec.cell_m, "{cx}");
        assert!(cy.abs() <= map.spec.cell_m, "{cy}");
        // Facing left (+90°) the same pixel lands on +y.
        let left = Pose {
            yaw_rad: std::f32::consts::FRAC_PI_2,
            ..pose
        };
        let k = project_pixel(&map, &camera, 0.0, left, &depth, 50.0, 50.0).unwrap();
        let (cx, cy) = map.cell_centre_m(k % map.size, k / map.size);
        assert!(cx.abs() <= map.spec.cell_m && (cy - 2.0).abs() <= map.spec.cell_m);
        // No depth, no cell.
        let far = vec![5.0; 100 * 100];
        assert_eq!(
            project_pixel(&map, &camera, 0.0, pose, &far, 50.0, 50.0),
            None
        );
    }
}
