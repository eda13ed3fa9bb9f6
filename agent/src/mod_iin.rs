//! [`ModIinAgent`]: the Mod-IIN baseline (Krantz et al. 2023) as home-robot released it
//! (`facebookresearch/home-robot`, `src/home_robot/home_robot/agent/imagenav_agent/` —
//! `obs_preprocessor.py`, `imagenav_agent.py`; `projects/instanceimagenav/configs/
//! instance_imagenav_hm3d.yaml`; `navigation_planner/discrete_planner.py`), on the IEVE
//! modules: the online map ([`crate::mapping`], depth only), the planner ([`crate::planner`])
//! and the matcher. Per step:
//!
//! 1. **Match every step** (`match_every_steps`, release 1): the view, shrunk to the release's
//!    frame (`frame_width: 240` of the 480-pixel camera: `view_downscale` 2, box-averaged as
//!    `cv2.INTER_AREA`), against the goal image at its own size (`get_goal_image_keypoints` runs
//!    on `img_goal` as given); score = Σ match confidences (`score_function: confidence_sum`,
//!    `score = confidence[e][matches[e] != -1].sum()`).
//! 2. **Goal pixels** ([`goal::goal_pixels`]): matches whose goal-image keypoint lies inside the
//!    goal object's mask and whose confidence ≥ `match_projection_threshold` (0.2), dilated by
//!    `disk(preprojection_kp_dilation)` (4) in the match frame. The mask comes from the run's
//!    perception applied to the goal image ([`goal::goal_mask_of`], Detic's `get_goal_mask`
//!    rule): with ground truth, the goal image's instance render; never more than the backend
//!    gives.
//! 3. **Goal channel** ([`goal::GoalTracker`]): the goal pixels' map cells; reset every step
//!    until the goal is found, accumulated after. Found when the score ≥ the threshold and the
//!    channel is not empty; the goal map then follows the channel at every step whose score
//!    passes again.
//! 4. **Goal filter**: the planner heads for the goal map's largest DBSCAN cluster (`eps` 4
//!    cells, `goal_filtering: True`; [`dbscan`]); dilated by 11 (`goal_dilation_selem_radius`).
//! 5. **Stops** (the release's planner and agent): at the goal (FMM distance below the stop
//!    distance); with the goal found but unreachable, replan to the frontier, and with that
//!    unreachable too, STOP ("Nowhere left to explore. Stopping."); exploring with no frontier
//!    left, STOP (the release's FMM has no zero contour to march from and `plan` answers
//!    "Planner crashed" with STOP); and STOP at the last step (`if self.timesteps[0] >=
//!    (self.max_steps - 1): action = DiscreteNavigationAction.STOP`).
//! 6. **No recovery** (the release's `DiscretePlanner.plan`): no stuck state and no recovery
//!    goal. A step whose plan finds no ring cell that leads closer (`replan`) clears the
//!    collision map (`if replan and not stop: # Clean collision map; self.collision_map *=
//!    0`); the release's config keeps the obstacle dilation at 3 on replans
//!    (`min_obs_dilation_selem_radius: 3`), so its shrinking is a no-op and not modelled.
//!    With nothing reachable (no frontier cell in the agent's part of the map) the release
//!    heads for the first cell of the ring of an all-equal field, a fixed way, and keeps
//!    moving; so does ours.
//! 7. **The planner's map** (`instance_imagenav_hm3d.yaml`, `imagenav_agent.py`): obstacles
//!    dilated by disk(3) (`obs_dilation_selem_radius: 3`), and the square of
//!    `agent_cell_radius = ceil(radius / resolution)` cells around the agent free (4 for the
//!    0.17 m Stretch: 9 × 9, where IEVE's release frees 3 × 3).
//!
//! The threshold is data ([`ScoreThreshold`]): the release's 24.5 (set for SuperPoint's 1,024
//! keypoints + SuperGlue) by default, or the one `ieve reid calibrate` fits for our matcher on
//! train approach sequences under EE's bound on wrong confirmations (`mod-iin-threshold.json`,
//! pasted as the config's `threshold`).
//!
//! Ours, not the release's: the collision map's rule is shared with IEVE (`motion`, the
//! release's collision rule by default).
//!
//! Named options keep the earlier behaviour where it is worth measuring: `mask_goal_keypoints:
//! false` (every matched keypoint, the whole goal image), `goal_filtering: false` (no DBSCAN),
//! `view_downscale: 1` (the view at full size).

mod dbscan;
pub mod goal;
mod threshold;

use std::sync::Arc;
use std::time::Instant;

use ieve_sim::env::Observations;
use ieve_sim::physics::VelocityAction;
use serde::{Deserialize, Serialize};

pub use goal::{
    GoalMaskOrigin, GoalTracker, GoalUpdate, PixelMask, downscale_rgb, goal_mask_of, goal_pixels,
    project_goal_pixels, project_px,
};
pub use threshold::{
    RELEASE_MATCHER, RELEASE_SCORE_SUM, RELEASE_VIEW_DOWNSCALE, SCORE_THRESHOLD_FORMAT,
    ScoreThreshold,
};

use crate::mapping::{MapSpec, Pose, SegmentReach, SemanticMap};
use crate::matching::{Features, Matcher, MatcherKind, MatcherSpec};
use crate::motion::{self, Motion};
use crate::perception::{NoiseSpec, Perception, PerceptionKind};
use crate::planner::{self, Plan, PlannerSpec, Window};
use crate::policy::{Agent, AgentCost, AgentError, AgentStatus, EpisodeStart, Granted, Privileges};
use crate::segmenter::{OnnxSegSpec, Segmenter};
use crate::switch::{Decision, Mode, StepDecision};

/// Mod-IIN's settings (plain data; fields left out take their defaults, the release's).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ModIinConfig {
    pub matcher: MatcherSpec,
    /// The summed-confidence threshold and its source (default: the release's 24.5; `ieve
    /// reid calibrate` writes a fitted one to `mod-iin-threshold.json`).
    pub threshold: ScoreThreshold,
    /// Overrides `threshold.score_sum` (configs written before the threshold was data, where
    /// `None` meant 24.5 scaled by the keypoint budget, read as the release's number now).
    pub score_sum_threshold: Option<f32>,
    /// A detection needs at least this many goal cells in the channel (release: 1,
    /// `local_map[e, -1].any()`).
    pub min_projected_keypoints: usize,
    /// The perception backend that segments the goal image for the goal mask (the release:
    /// Detic): `gt-semantic` (default), `noisy-semantic`, `oracle` (the goal's own instance) or
    /// `onnx` (the model of `onnx` on the goal image's colour: its instance at the centre).
    pub perception: PerceptionKind,
    /// `noisy-semantic`'s error model.
    pub noise: NoiseSpec,
    /// The model of `onnx`, required with it (ignored by the other backends).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub onnx: Option<Box<OnnxSegSpec>>,
    /// Only matches whose goal keypoint lies on the goal mask become goal pixels (release:
    /// true); false: every match (the behaviour before issue 35).
    pub mask_goal_keypoints: bool,
    /// Matches below this confidence never become goal pixels (release:
    /// `match_projection_threshold: 0.2`).
    pub match_projection_threshold: f32,
    /// Goal pixels are dilated by a disk of this radius, match-frame pixels, before projection
    /// (release: `preprojection_kp_dilation: 4`).
    pub preprojection_kp_dilation_px: u32,
    /// The view is shrunk by this integer factor before matching (release: 2, `frame_width:
    /// 240` of 480); the goal image is matched at its own size.
    pub view_downscale: u32,
    /// Keep only the goal map's largest DBSCAN cluster (release: `goal_filtering: True`).
    pub goal_filtering: bool,
    /// DBSCAN's `eps`, cells (release: `DBSCAN(eps=4, min_samples=1)`).
    pub goal_filtering_eps_cells: f32,
    /// Planner goal dilation once found, cells (release: `goal_dilation_selem_radius: 11`).
    pub goal_dilation_cells: usize,
    /// Frontier goal dilation, cells (the release plans to the dilated frontier too: 11).
    pub frontier_goal_dilation_cells: usize,
    /// Match every this many steps (release: 1).
    pub match_every_steps: u32,
    pub map: MapSpec,
    pub planner: PlannerSpec,
    /// Mixed into each episode's seed (noisy perception).
    pub seed: u64,
}

impl Default for ModIinConfig {
    fn default() -> Self {
        ModIinConfig {
            matcher: MatcherSpec::for_kind(MatcherKind::DiskLightglue),
            threshold: ScoreThreshold::default(),
            score_sum_threshold: None,
            min_projected_keypoints: 1,
            perception: PerceptionKind::GtSemantic,
            noise: NoiseSpec::default(),
            onnx: None,
            mask_goal_keypoints: true,
            match_projection_threshold: 0.2,
            preprojection_kp_dilation_px: 4,
            view_downscale: RELEASE_VIEW_DOWNSCALE,
            goal_filtering: true,
            goal_filtering_eps_cells: 4.0,
            goal_dilation_cells: 11,
            frontier_goal_dilation_cells: 11,
            match_every_steps: 1,
            map: MapSpec::default(),
            // `obs_dilation_selem_radius: 3` (and `min_obs_dilation_selem_radius: 3`).
            planner: PlannerSpec {
                obstacle_dilation_cells: 3,
                ..PlannerSpec::default()
            },
            seed: 0,
        }
    }
}

impl ModIinConfig {
    /// The summed-confidence threshold in force.
    pub fn threshold(&self) -> f32 {
        self.score_sum_threshold.unwrap_or(self.threshold.score_sum)
    }

    /// Where the threshold in force came from.
    pub fn threshold_source(&self) -> String {
        match self.score_sum_threshold {
            Some(t) => format!("score_sum_threshold {t} (set in the config)"),
            None => self.threshold.source.clone(),
        }
    }

    /// Whether the goal image is segmented (a goal mask is used).
    fn segments_goal_image(&self) -> bool {
        self.mask_goal_keypoints
    }

    /// What the agent asks for: the goal mask's perception, and only it. `gt-semantic` and
    /// `noisy-semantic` segment the goal image from its instance render and the category
    /// table, `oracle` also knows the goal's id. The goal image's instance ids come only with
    /// `ground_truth_instances`, which also renders every step's instance image; Mod-IIN never
    /// reads those (its steps see depth and colour only). With `mask_goal_keypoints: false` it
    /// asks for nothing.
    pub fn privileges(&self) -> Privileges {
        let truth = self.segments_goal_image() && self.perception.reads_ground_truth();
        Privileges {
            ground_truth_instances: truth,
            category_table: truth,
            goal_object_id: truth && self.perception == PerceptionKind::Oracle,
            ..Privileges::default()
        }
    }

    /// Checks every field; messages name the field.
    pub fn validate(&self) -> Result<(), String> {
        self.threshold
            .validate("threshold")
            .map_err(|e| e.to_string())?;
        if self.threshold.is_fitted() {
            if self.threshold.matcher != self.matcher.kind.name() {
                return Err(format!(
                    "threshold.matcher = {}: fitted for another matcher than matcher.kind = {}",
                    self.threshold.matcher, self.matcher.kind
                ));
            }
            if self.threshold.view_downscale != self.view_downscale {
                return Err(format!(
                    "threshold.view_downscale = {}: fitted at another view size than \
                     view_downscale = {}",
                    self.threshold.view_downscale, self.view_downscale
                ));
            }
        }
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
        if !(0.0..=1.0).contains(&self.match_projection_threshold) {
            return Err(format!(
                "match_projection_threshold = {}: must lie in [0, 1]",
                self.match_projection_threshold
            ));
        }
        if !(1..=8).contains(&self.view_downscale) {
            return Err(format!(
                "view_downscale = {}: must lie in [1, 8]",
                self.view_downscale
            ));
        }
        if self.preprojection_kp_dilation_px > 64 {
            return Err(format!(
                "preprojection_kp_dilation_px = {}: must be ≤ 64",
                self.preprojection_kp_dilation_px
            ));
        }
        if !(self.goal_filtering_eps_cells.is_finite() && self.goal_filtering_eps_cells > 0.0) {
            return Err(format!(
                "goal_filtering_eps_cells = {}: must be finite and > 0",
                self.goal_filtering_eps_cells
            ));
        }
        if self.segments_goal_image() && self.perception == PerceptionKind::Onnx {
            match &self.onnx {
                None => {
                    return Err("perception = onnx: the field onnx (its model) is missing".into());
                }
                Some(o) => o.validate().map_err(|m| format!("onnx.{m}"))?,
            }
        }
        self.noise.validate().map_err(|m| format!("noise.{m}"))?;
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
    /// The embodiment and collision state (shared with IEVE; its stuck flag is unused).
    motion: Motion,
    map: SemanticMap,
    goal_features: Features,
    /// The goal object's mask in the goal image (`None`: every goal keypoint counts).
    goal_mask: Option<PixelMask>,
    goal_mask_origin: Option<GoalMaskOrigin>,
    goal: GoalTracker,
    /// The config's planner with the cells freed around the agent set from the body.
    planner: PlannerSpec,
    step: u32,
    max_steps: u32,
    want_rgb: bool,
    cost: AgentCost,
    last_mode: Option<Mode>,
    last_decision: Option<StepDecision>,
    best_score_sum: f32,
}

/// The Mod-IIN agent (see the module docs). Build once per batch (the matcher is shared);
/// `reset` starts an episode.
pub struct ModIinAgent {
    config: ModIinConfig,
    matcher: Arc<Matcher>,
    /// The `onnx` perception's model (loaded once per batch: [`ModIinConfig::segmenter`]).
    segmenter: Option<Arc<Segmenter>>,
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
            segmenter: None,
            ep: None,
        })
    }

    /// The same agent segmenting its goal image with `segmenter` (perception `onnx`).
    pub fn with_segmenter(mut self, segmenter: Option<Arc<Segmenter>>) -> ModIinAgent {
        self.segmenter = segmenter;
        self
    }

    pub fn config(&self) -> &ModIinConfig {
        &self.config
    }

    /// The step at which the goal was found, if it was.
    pub fn found_at_step(&self) -> Option<u32> {
        self.ep.as_ref().and_then(|e| e.goal.found_at_step())
    }

    /// The largest summed match confidence seen this episode.
    pub fn best_score_sum(&self) -> f32 {
        self.ep.as_ref().map_or(0.0, |e| e.best_score_sum)
    }

    /// How this episode's goal mask was found (`None` without one, or before `reset`).
    pub fn goal_mask_origin(&self) -> Option<GoalMaskOrigin> {
        self.ep.as_ref().and_then(|e| e.goal_mask_origin)
    }

    #[expect(
        clippy::too_many_lines,
        reason = "Mod-IIN's step follows the release's in its order (collision map, mapping, matching, plan, action), each part quoting the release line it follows"
    )]
    fn step(&mut self, obs: &Observations) -> Result<VelocityAction, AgentError> {
        let cfg = &self.config;
        let ep = self
            .ep
            .as_deref_mut()
            .ok_or_else(|| AgentError("act before reset".into()))?;
        let spec = &ep.planner.clone();
        let started = Instant::now();
        let pose = Pose::from_gps(obs.gps_m, obs.compass_rad);
        let size = ep.map.size;

        // The collision map (as IEVE's loop draws it).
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
            SegmentReach::VisionRange,
        );
        let mapping_s = t_mapping.elapsed().as_secs_f64();
        let agent_cell = motion::agent_cell(&ep.map, pose)?;

        // Matching: Σ confidences against the goal image, and this frame's goal cells.
        let mut matching_s = 0.0;
        let mut score = None;
        let mut frame_cells = Vec::new();
        if ep.step.is_multiple_of(cfg.match_every_steps)
            && let Some(rgb) = obs.rgb.as_deref()
        {
            let t = Instant::now();
            let (small, w, h) = downscale_rgb(rgb, obs.width, obs.height, cfg.view_downscale)
                .map_err(|m| AgentError(format!("view: {m}")))?;
            let view = self
                .matcher
                .extract(&small, w, h)
                .map_err(|e| AgentError(format!("matcher: {e}")))?;
            let found = self
                .matcher
                .match_features(&ep.goal_features, &view)
                .map_err(|e| AgentError(format!("matcher: {e}")))?;
            matching_s = t.elapsed().as_secs_f64();
            let score_sum: f32 = found.scores.iter().sum();
            score = Some(score_sum);
            ep.best_score_sum = ep.best_score_sum.max(score_sum);
            let pixels = goal_pixels(
                &ep.goal_features,
                ep.goal_mask.as_ref(),
                &view,
                &found,
                cfg.match_projection_threshold,
                cfg.preprojection_kp_dilation_px,
            );
            frame_cells = project_goal_pixels(
                &pixels,
                cfg.view_downscale,
                &ep.map,
                &ep.motion.camera,
                obs.camera_pitch_rad,
                pose,
                &obs.depth_m,
            );
        }
        let update = ep.goal.update(
            &frame_cells,
            score,
            cfg.threshold(),
            cfg.min_projected_keypoints,
            ep.step,
        );
        let goal_cells = ep.goal.found_at_step().map(|_| {
            ep.goal.planner_goal(
                size,
                cfg.goal_filtering.then_some(cfg.goal_filtering_eps_cells),
            )
        });

        // Plan: the goal once found, else the nearest frontier.
        let t_planning = Instant::now();
        let mut extra = vec![agent_cell];
        if let Some(g) = &goal_cells {
            extra.extend(g.iter().copied());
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
        let frontier = || planner::frontier(&ep.map, &win, spec.frontier_erosion_cells);
        // The release has no stuck state (`motion` sets it for IEVE).
        ep.motion.stuck = false;
        // `true`: nothing left to explore (the release stops).
        let mut nothing_left = false;
        // The first plan found no way (`replan and not stop`).
        let mut replanned = false;
        let (mode, plan) = if let Some(goal) = &goal_cells {
            let p = plan_to(goal, cfg.goal_dilation_cells);
            replanned = p.replan && !p.at_goal;
            if replanned {
                // `if replan and not stop: ... if found_goal:` "Could not find a path to the
                // high-level goal. Trying to explore more...": the dilated frontier; `if
                // replan:` "Nowhere left to explore. Stopping."
                let f = frontier();
                let q = if f.is_empty() {
                    Plan::NONE
                } else {
                    plan_to(&f, cfg.frontier_goal_dilation_cells)
                };
                nothing_left = q.replan;
                (Mode::Explore, q)
            } else {
                (Mode::Exploit, p)
            }
        } else {
            let f = frontier();
            if f.is_empty() {
                // The release's FMM marches from the frontier; with none it raises, and
                // `plan` returns STOP ("Warning! Planner crashed with error").
                nothing_left = true;
                (Mode::Explore, Plan::NONE)
            } else {
                let p = plan_to(&f, cfg.frontier_goal_dilation_cells);
                replanned = p.replan && !p.at_goal;
                (Mode::Explore, p)
            }
        };
        if replanned {
            // `self.collision_map *= 0`.
            ep.map.collision.fill(false);
        }
        let planning_s = t_planning.elapsed().as_secs_f64();

        // Action. `if self.timesteps[0] >= (self.max_steps - 1): STOP`, the release's step
        // count taken after this step's increment: this step's number from 1 is `step + 1`.
        let last_step = ep.step + 1 >= ep.max_steps.saturating_sub(1);
        let stop = last_step || nothing_left || (mode == Mode::Exploit && plan.at_goal);
        let (forward_m, turn_rad) = if stop {
            (0.0, 0.0)
        } else {
            // With nothing reachable the release's field is one value everywhere
            // (`ma.filled(dd, np.max(dd) + 1)`), and `np.argmin` over the step ring takes its
            // first cell in raster order, `step_size` rows up: the agent heads that fixed way
            // (−y of the start frame) and keeps moving, where IEVE's rule turns on the spot.
            let r = spec.step_ring_cells;
            let stg = plan
                .short_term_goal
                .or_else(|| (agent_cell / size >= r).then(|| agent_cell - r * size));
            ep.motion.steer(&ep.map, pose, stg, spec)
        };
        let action = ep
            .motion
            .act(pose, forward_m, turn_rad, stop, obs.camera_pitch_rad, spec);
        ep.step += 1;
        // Colour for the next observation only when it will be matched.
        ep.want_rgb = ep.step.is_multiple_of(cfg.match_every_steps);
        let total_s = started.elapsed().as_secs_f64();
        ep.cost.mapping_secs += mapping_s;
        ep.cost.matching_secs += matching_s;
        ep.cost.planning_secs += planning_s.max(total_s - mapping_s - matching_s);
        ep.last_mode = Some(mode);
        let found_now = update == GoalUpdate::Found;
        let decision = match mode {
            _ if found_now => Decision::ExploitCandidate,
            Mode::Exploit => Decision::ExploitConfirmed,
            Mode::Explore | Mode::Verify | Mode::Recover => Decision::Explore,
        };
        ep.last_decision = Some(StepDecision {
            decision,
            target_xy_m: goal_cells
                .as_ref()
                .filter(|_| found_now)
                .and_then(|g| ep.map.centroid_m(g.iter().copied())),
            d_m: None,
            matches: score,
        });
        Ok(action)
    }
}

impl Agent for ModIinAgent {
    /// [`ModIinConfig::privileges`].
    fn privileges(&self) -> Privileges {
        self.config.privileges()
    }

    fn reset(&mut self, start: &EpisodeStart) -> Result<(), AgentError> {
        let cfg = &self.config;
        let g = start.goal_image;
        let rgb = g
            .rgb
            .as_deref()
            .ok_or_else(|| AgentError("goal image has no colour".into()))?;
        let goal_features = self
            .matcher
            .extract(rgb, g.width, g.height)
            .map_err(|e| AgentError(format!("matcher, goal image: {e}")))?;
        let seed = motion::episode_seed(start.seed, cfg.seed);
        // `agent_cell_radius = int(np.ceil(agent_radius_cm / map_resolution))`, freed around
        // the agent in the planner's traversible map.
        let free = (start.embodiment.radius_m / cfg.map.cell_m).ceil() as usize;
        let planner = PlannerSpec {
            agent_free_radius_cells: cfg.planner.agent_free_radius_cells.or(Some(free)),
            ..cfg.planner.clone()
        };
        let mut cost = AgentCost::default();
        let (goal_mask, goal_mask_origin) = if cfg.segments_goal_image() {
            let t = Instant::now();
            let perception = Perception::new(
                cfg.perception,
                cfg.noise.clone(),
                start.category_table,
                start.goal_object_id,
                self.segmenter.clone(),
                seed,
            )
            .map_err(|e| AgentError(format!("goal mask: {e}")))?;
            let seg = perception
                .segment(
                    g.width,
                    g.height,
                    Some(rgb),
                    (!g.instance.is_empty()).then_some(g.instance.as_slice()),
                    &g.depth_m,
                    u64::MAX,
                )
                .map_err(|e| AgentError(format!("goal mask, goal image: {e}")))?;
            let (mask, origin) = goal_mask_of(&seg, cfg.perception == PerceptionKind::Oracle);
            cost.perception_secs += t.elapsed().as_secs_f64();
            (Some(mask), Some(origin))
        } else {
            (None, None)
        };
        self.ep = Some(Box::new(Episode {
            motion: Motion::new(start),
            map: SemanticMap::new(&cfg.map),
            goal_features,
            goal_mask,
            goal_mask_origin,
            goal: GoalTracker::default(),
            planner,
            step: 0,
            max_steps: start.max_steps,
            want_rgb: true,
            cost,
            last_mode: None,
            last_decision: None,
            best_score_sum: 0.0,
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

    /// The mode (explore or exploit), the decision (on the step the goal is found:
    /// `ExploitCandidate` with the summed confidences as ω) and the cost (perception: the goal
    /// image's segmentation at reset).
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
#[expect(
    clippy::disallowed_methods,
    reason = "tests: JSON typed here or written by our own code, not a user's file"
)]
mod tests {
    use super::*;
    use ieve_sim::render::CameraSpec;

    #[test]
    fn the_threshold_is_the_release_number_unless_fitted_or_set() {
        let mut c = ModIinConfig::default();
        assert_eq!(c.threshold(), RELEASE_SCORE_SUM);
        assert!(c.threshold_source().contains("not fitted"));
        assert!(c.validate().is_ok());
        c.score_sum_threshold = Some(10.0);
        assert_eq!(c.threshold(), 10.0);
        assert!(c.threshold_source().contains("score_sum_threshold 10"));
        // A fit for XFeat refuses a DISK config, and another view size.
        let fitted = ScoreThreshold {
            score_sum: 31.5,
            matcher: "xfeat-lighterglue".into(),
            source: "test fit".into(),
            ..ScoreThreshold::default()
        };
        let c = ModIinConfig {
            threshold: fitted.clone(),
            ..ModIinConfig::default()
        };
        let e = c.validate().unwrap_err();
        assert!(
            e.contains("threshold.matcher") && e.contains("disk-lightglue"),
            "{e}"
        );
        let c = ModIinConfig {
            matcher: MatcherSpec::for_kind(MatcherKind::XfeatLighterglue),
            threshold: fitted,
            ..ModIinConfig::default()
        };
        assert!(c.validate().is_ok());
        assert_eq!(c.threshold(), 31.5);
        let e = ModIinConfig {
            view_downscale: 1,
            ..c.clone()
        }
        .validate()
        .unwrap_err();
        assert!(e.contains("threshold.view_downscale"), "{e}");
        let e = ModIinConfig {
            match_every_steps: 0,
            ..c.clone()
        }
        .validate()
        .unwrap_err();
        assert!(e.contains("match_every_steps"), "{e}");
        let e = ModIinConfig {
            perception: PerceptionKind::Onnx,
            ..c
        }
        .validate()
        .unwrap_err();
        assert!(
            e.contains("perception = onnx") && e.contains("field onnx"),
            "{e}"
        );
    }

    #[test]
    fn configs_written_before_issue_35_still_read() {
        // The fields of the earlier config (a run's plan.json holds them all).
        let old = r#"{"score_sum_threshold": null, "min_projected_keypoints": 1,
            "goal_dilation_cells": 11, "frontier_goal_dilation_cells": 11,
            "match_every_steps": 3}"#;
        let c: ModIinConfig = serde_json::from_str(old).unwrap();
        assert_eq!(c.match_every_steps, 3);
        assert_eq!(c.threshold, ScoreThreshold::default());
        assert!(c.mask_goal_keypoints && c.goal_filtering);
        let e = serde_json::from_str::<ModIinConfig>(r#"{"goal_filter": true}"#).unwrap_err();
        assert!(e.to_string().contains("goal_filter"), "{e}");
    }

    #[test]
    fn privileges_follow_the_goal_masks_perception() {
        let p = ModIinConfig::default().privileges();
        assert!(p.ground_truth_instances && p.category_table);
        assert!(!p.goal_object_id && !p.geodesic_oracle);
        let oracle = ModIinConfig {
            perception: PerceptionKind::Oracle,
            ..ModIinConfig::default()
        };
        assert!(oracle.privileges().goal_object_id);
        let whole = ModIinConfig {
            mask_goal_keypoints: false,
            ..ModIinConfig::default()
        };
        assert_eq!(whole.privileges(), Privileges::default());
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
        let k = project_px(&map, &camera, 0.0, pose, &depth, 50, 50).unwrap();
        let (x, y) = (k % map.size, k / map.size);
        let (cx, cy) = map.cell_centre_m(x, y);
        assert!((cx - 2.0).abs() <= map.spec.cell_m, "{cx}");
        assert!(cy.abs() <= map.spec.cell_m, "{cy}");
        // Facing left (+90°) the same pixel lands on +y.
        let left = Pose {
            yaw_rad: std::f32::consts::FRAC_PI_2,
            ..pose
        };
        let k = project_px(&map, &camera, 0.0, left, &depth, 50, 50).unwrap();
        let (cx, cy) = map.cell_centre_m(k % map.size, k / map.size);
        assert!(cx.abs() <= map.spec.cell_m && (cy - 2.0).abs() <= map.spec.cell_m);
        // No depth, no cell; off the frame, no cell.
        let far = vec![5.0; 100 * 100];
        assert_eq!(project_px(&map, &camera, 0.0, pose, &far, 50, 50), None);
        assert_eq!(project_px(&map, &camera, 0.0, pose, &depth, 100, 50), None);
    }
}
