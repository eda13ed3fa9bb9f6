//! [`IeveAgent`]: the paper's loop, one step per call, plus a per-step trace.
//!
//! A step is a list of stages (the private module `agent/stages.rs`), each a function over
//! the episode's memory (`Episode`: the map, the temporary / confirmed goals, the rejected
//! cells, the RNG, the report) and the step's products (`StepState`):
//! motion → perceive → map → candidate → distance (d) → match (ω) → switch (f_switch) →
//! plan (goal map, FMM) → act (velocity action) → record (cost, trace).
//! Each stage is timed into [`StageSecs`] ([`IeveAgent::stage_secs`]); the coarser
//! [`AgentCost`] buckets are timed as before (perception: the segmenter call; mapping: the map
//! update; matching: the matcher calls; planning: the rest of the step).

use std::sync::Arc;
use std::time::Instant;

use crate::policy::{Agent, AgentCost, AgentError, AgentStatus, EpisodeStart, Granted, Privileges};
use ieve_sim::env::Observations;
use ieve_sim::nav::SplitMix64;
use ieve_sim::physics::VelocityAction;
use serde::{Deserialize, Serialize};

use crate::classify::{GoalClass, classify_goal};
use crate::config::{ExploreKind, IeveConfig, OmegaSource};
use crate::global_policy::ExplorePolicy;
use crate::mapping::SemanticMap;
use crate::matching::{Features, Matcher};
use crate::motion::{self, Motion};
use crate::perception::{Perception, PerceptionKind, Segmentation};
use crate::segmenter::Segmenter;
use crate::switch::{Decision, Mode, StepDecision};
use crate::synthetic::OmegaDistributions;

mod stages;

use stages::{Lap, Parts};

/// One step of the trace.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TraceStep {
    pub step: u32,
    /// Pose in the start frame (X forward, Y left), metres, radians.
    pub x_m: f32,
    pub y_m: f32,
    pub yaw_rad: f32,
    pub mode: Mode,
    pub decision: Decision,
    /// Map cells of the candidate in view (0: none in view).
    pub candidate_cells: u32,
    /// d of the candidate in view (or of the temporary goal), metres.
    pub candidate_d_m: Option<f32>,
    /// ω this step, matches (`null` when the matcher did not run; the oracle reports none).
    pub matches: Option<f32>,
    pub matcher_ran: bool,
    /// `[linear, angular, camera_pitch, stop]` as sent.
    pub action: [f32; 4],
    /// Mapping + planning (no perception, no matching), milliseconds.
    pub map_plan_ms: f32,
    pub matching_ms: f32,
}

/// What the agent did in one episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeReport {
    pub episode_id: String,
    pub scene_id: String,
    pub perception: PerceptionKind,
    pub goal_class: GoalClass,
    /// The goal image's classification found no qualifying segment ([`GoalClass::Any`] used).
    pub classification_failed: bool,
    pub steps: u32,
    pub matcher_steps: u32,
    pub rejected_candidates: u32,
    pub confirmed_at_step: Option<u32>,
    pub mean_map_plan_ms: f64,
    pub max_map_plan_ms: f64,
    pub trace: Vec<TraceStep>,
}

struct Episode {
    perception: Perception,
    /// The embodiment, collision and stuck state (shared with Mod-IIN).
    motion: Motion,
    map: SemanticMap,
    goal_class: GoalClass,
    goal_features: Option<Features>,
    rng: SplitMix64,
    step: u32,
    unstuck: Option<(usize, u32)>,
    confirmed: Option<Vec<u32>>,
    temp_goal: Option<Vec<u32>>,
    /// Synthetic ω only (privileged): the goal instance, whether the temporary goal was made
    /// from it, and the seed of the draws.
    goal_id: Option<u32>,
    temp_goal_is_goal: bool,
    omega_seed: u64,
    rejected: Vec<bool>,
    random_goal: Option<(usize, u32)>,
    /// `rl`: the policy's long-term goal and the step it was asked.
    rl_goal: Option<(usize, u32)>,
    want_rgb: bool,
    /// This step's segmentation when [`Agent::wants_rgb_now`] ran it before the step (and its
    /// seconds), taken by the `perceive` stage.
    early_seg: Option<(u32, Segmentation, f64)>,
    report: EpisodeReport,
    map_plan_total_ms: f64,
    cost: AgentCost,
    /// The same time, stage by stage.
    stages: StageSecs,
    last_mode: Option<Mode>,
    last_decision: Option<StepDecision>,
}

/// Time the agent spent in each stage of its step this episode, seconds (wall clock; finer
/// than [`AgentCost`]: `perceive` holds `perception_secs`, `map` holds `mapping_secs`,
/// `matching` holds `matching_secs` and the gating and synthetic draws around it; the rest is
/// `planning_secs`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StageSecs {
    /// The collision map, stuck detection, the visited trajectory, the agent's cell.
    pub motion: f64,
    pub perceive: f64,
    /// Depth and segments into the map.
    pub map: f64,
    /// The temporary goal's rejected cells and the candidate in view.
    pub candidate: f64,
    /// The planning window, its traversible cells, and d.
    pub distance: f64,
    /// ω.
    pub matching: f64,
    /// f_switch and its effect on the goals.
    pub switch: f64,
    /// The goal map and the FMM plan.
    pub plan: f64,
    /// Stop rule, steering, the velocity action.
    pub act: f64,
}

impl StageSecs {
    fn add(&mut self, o: &StageSecs) {
        self.motion += o.motion;
        self.perceive += o.perceive;
        self.map += o.map;
        self.candidate += o.candidate;
        self.distance += o.distance;
        self.matching += o.matching;
        self.switch += o.switch;
        self.plan += o.plan;
        self.act += o.act;
    }
}

/// The IEVE agent. Build once per episode batch (the matcher and the segmenter are loaded once
/// and shared); `reset` starts an episode.
pub struct IeveAgent {
    config: IeveConfig,
    matcher: Option<Arc<Matcher>>,
    /// The distributions of synthetic ω, when the config asks for them.
    omega: Option<Arc<OmegaDistributions>>,
    segmenter: Option<Arc<Segmenter>>,
    explore: Option<Arc<ExplorePolicy>>,
    ep: Option<Box<Episode>>,
}

impl IeveAgent {
    /// `matcher` is required unless the perception is `oracle`; `segmenter`
    /// ([`Segmenter::for_config`]) with perception `onnx`; `explore`
    /// ([`ExplorePolicy::for_config`]) with exploration `rl`.
    pub fn new(
        config: IeveConfig,
        matcher: Option<Arc<Matcher>>,
        segmenter: Option<Arc<Segmenter>>,
        explore: Option<Arc<ExplorePolicy>>,
    ) -> Result<IeveAgent, AgentError> {
        config
            .validate("ieve config")
            .map_err(|e| AgentError(e.to_string()))?;
        if config.uses_matcher() && matcher.is_none() {
            return Err(AgentError(format!(
                "perception {} needs the matcher ({}), which is not loaded",
                config.perception, config.matcher.kind
            )));
        }
        if config.perception == PerceptionKind::Onnx && segmenter.is_none() {
            return Err(AgentError(
                "perception onnx needs the segmentation model, which is not loaded".into(),
            ));
        }
        if config.explore == ExploreKind::Rl && explore.is_none() {
            return Err(AgentError(
                "explore rl needs the exploration policy, which is not loaded".into(),
            ));
        }
        let omega = match &config.omega {
            OmegaSource::Matcher => None,
            OmegaSource::Synthetic { distributions } => Some(Arc::new(
                OmegaDistributions::read(distributions)
                    .map_err(|m| AgentError(format!("synthetic ω: {m}")))?,
            )),
        };
        Ok(IeveAgent {
            config,
            matcher,
            omega,
            segmenter,
            explore,
            ep: None,
        })
    }

    pub fn config(&self) -> &IeveConfig {
        &self.config
    }

    /// The last episode's report (trace included); `None` before any reset.
    pub fn report(&self) -> Option<&EpisodeReport> {
        self.ep.as_ref().map(|e| &e.report)
    }

    /// Where this episode's time went so far, stage by stage.
    pub fn stage_secs(&self) -> StageSecs {
        self.ep.as_ref().map(|e| e.stages).unwrap_or_default()
    }

    /// The last episode's map, for pictures.
    pub fn map(&self) -> Option<&SemanticMap> {
        self.ep.as_ref().map(|e| &e.map)
    }

    /// The last episode's confirmed goal cells and rejected mask.
    pub fn goal_cells(&self) -> (Option<&[u32]>, Option<&[bool]>) {
        match &self.ep {
            Some(e) => (e.confirmed.as_deref(), Some(&e.rejected)),
            None => (None, None),
        }
    }

    /// One step: the stages of `stages` in order, each on the lap clock
    /// ([`IeveAgent::stage_secs`]), then the books.
    fn step(&mut self, obs: &Observations) -> Result<VelocityAction, AgentError> {
        let parts = Parts {
            cfg: &self.config,
            matcher: self.matcher.as_deref(),
            omega: self.omega.as_deref(),
            explore: self.explore.as_deref(),
        };
        let cfg = parts.cfg;
        let ep = self
            .ep
            .as_deref_mut()
            .ok_or_else(|| AgentError("act before reset".into()))?;
        let started = Instant::now();
        let mut lap = Lap(started);
        let mut s = stages::track_motion(cfg, ep, obs)?;
        s.secs.motion = lap.next();
        stages::perceive(ep, obs, &mut s)?;
        s.secs.perceive = lap.next();
        stages::update_map(cfg, ep, obs, &mut s);
        s.secs.map = lap.next();
        stages::find_candidate(cfg, ep, &mut s);
        s.secs.candidate = lap.next();
        stages::measure_distance(cfg, ep, &mut s);
        s.secs.distance = lap.next();
        stages::match_goal(parts, ep, obs, &mut s)?;
        s.secs.matching = lap.next();
        stages::switch(cfg, ep, &mut s);
        s.secs.switch = lap.next();
        stages::plan(parts, ep, &mut s)?;
        s.secs.plan = lap.next();
        let action = stages::act(parts, ep, obs, &mut s);
        s.secs.act = lap.next();
        stages::record(ep, &s, action, started.elapsed().as_secs_f64());
        Ok(action)
    }
}

impl Agent for IeveAgent {
    fn privileges(&self) -> Privileges {
        let truth = self.config.perception.reads_ground_truth();
        Privileges {
            ground_truth_instances: truth,
            category_table: truth,
            goal_object_id: self.config.perception == PerceptionKind::Oracle
                || self.omega.is_some(),
            ..Privileges::default()
        }
    }

    fn reset(&mut self, start: &EpisodeStart) -> Result<(), AgentError> {
        let cfg = &self.config;
        let seed = motion::episode_seed(start.seed, cfg.seed);
        let perception = Perception::new(
            cfg.perception,
            cfg.noise.clone(),
            start.category_table,
            start.goal_object_id,
            self.segmenter.clone(),
            seed,
        )
        .map_err(|e| AgentError(e.to_string()))?;
        let g = start.goal_image;
        let (goal_class, failed) = if cfg.perception == PerceptionKind::Oracle {
            let c = start
                .goal_object_id
                .and_then(|id| start.category_table?.get(id as usize).copied().flatten());
            (c.map_or(GoalClass::Any, GoalClass::Category), c.is_none())
        } else {
            let seg = perception
                .segment(
                    g.width,
                    g.height,
                    g.rgb.as_deref(),
                    (!g.instance.is_empty()).then_some(g.instance.as_slice()),
                    &g.depth_m,
                    u64::MAX,
                )
                .map_err(|e| AgentError(format!("goal image: {e}")))?;
            match classify_goal(&seg, &cfg.classify) {
                Some(c) => (GoalClass::Category(c), false),
                None => (GoalClass::Any, true),
            }
        };
        let goal_features = match (&self.matcher, cfg.uses_matcher()) {
            (Some(m), true) => {
                let rgb = g
                    .rgb
                    .as_deref()
                    .ok_or_else(|| AgentError("goal image has no colour".into()))?;
                Some(
                    m.extract(rgb, g.width, g.height)
                        .map_err(|e| AgentError(format!("matcher, goal image: {e}")))?,
                )
            }
            _ => None,
        };
        let map = SemanticMap::new(&cfg.map);
        let n = map.size * map.size;
        self.ep = Some(Box::new(Episode {
            perception,
            motion: Motion::new(start),
            map,
            goal_class,
            goal_features,
            rng: SplitMix64::new(seed),
            step: 0,
            unstuck: None,
            confirmed: None,
            temp_goal: None,
            goal_id: start.goal_object_id.filter(|_| self.omega.is_some()),
            temp_goal_is_goal: false,
            omega_seed: seed ^ 0x0E6A_5EED,
            rejected: vec![false; n],
            random_goal: None,
            rl_goal: None,
            want_rgb: false,
            early_seg: None,
            report: EpisodeReport {
                episode_id: start.episode_id.to_string(),
                scene_id: start.scene_id.to_string(),
                perception: cfg.perception,
                goal_class,
                classification_failed: failed,
                steps: 0,
                matcher_steps: 0,
                rejected_candidates: 0,
                confirmed_at_step: None,
                mean_map_plan_ms: 0.0,
                max_map_plan_ms: 0.0,
                trace: Vec::new(),
            },
            map_plan_total_ms: 0.0,
            cost: AgentCost::default(),
            stages: StageSecs::default(),
            last_mode: None,
            last_decision: None,
        }));
        Ok(())
    }

    fn wants_rgb(&self) -> bool {
        self.ep.as_ref().is_some_and(|e| e.want_rgb)
    }

    fn wants_rgb_now(&mut self, obs: &Observations) -> Result<bool, AgentError> {
        let Some(ep) = self.ep.as_deref_mut() else {
            return Ok(false);
        };
        stages::colour_needed_now(&self.config, self.omega.is_some(), ep, obs)
    }

    fn act(
        &mut self,
        obs: &Observations,
        _granted: &Granted,
    ) -> Result<VelocityAction, AgentError> {
        self.step(obs)
    }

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
