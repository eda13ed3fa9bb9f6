//! [`IeveAgent`]: the paper's loop, one step per call — perception → online map → candidate,
//! d and ω → f_switch → goal map → FMM local policy → velocity action — plus a per-step trace.

use std::sync::Arc;
use std::time::Instant;

use crate::policy::{Agent, AgentCost, AgentError, AgentStatus, EpisodeStart, Granted, Privileges};
use ieve_sim::env::Observations;
use ieve_sim::nav::{GridMarch, SplitMix64, march_grid, march_grid_within};
use ieve_sim::physics::VelocityAction;
use serde::{Deserialize, Serialize};

use crate::classify::{GoalClass, classify_goal};
use crate::config::{ExploreKind, IeveConfig, OmegaSource, SwitchKind};
use crate::mapping::{Pose, SemanticMap};
use crate::matching::{Features, Matcher};
use crate::motion::{self, Motion};
use crate::perception::{Perception, PerceptionKind};
use crate::planner::{self, Plan, Window};
use crate::segmenter::Segmenter;
use crate::switch::{
    CandidateEvidence, Decision, Mode, StepDecision, SwitchInput, SwitchPolicy, TempGoalEvidence,
    f_switch,
};
use crate::synthetic::OmegaDistributions;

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
    want_rgb: bool,
    report: EpisodeReport,
    map_plan_total_ms: f64,
    cost: AgentCost,
    last_mode: Option<Mode>,
    last_decision: Option<StepDecision>,
}

/// The IEVE agent. Build once per episode batch (the matcher and the segmenter are loaded once
/// and shared); `reset` starts an episode.
pub struct IeveAgent {
    config: IeveConfig,
    matcher: Option<Arc<Matcher>>,
    /// The distributions of synthetic ω, when the config asks for them.
    omega: Option<Arc<OmegaDistributions>>,
    segmenter: Option<Arc<Segmenter>>,
    ep: Option<Box<Episode>>,
}

impl IeveAgent {
    /// `matcher` is required unless the perception is `oracle`; `segmenter`
    /// ([`Segmenter::for_config`]) with perception `onnx`.
    pub fn new(
        config: IeveConfig,
        matcher: Option<Arc<Matcher>>,
        segmenter: Option<Arc<Segmenter>>,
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

    /// The mode the last action was decided in.
    pub fn last_mode(&self) -> Option<Mode> {
        self.ep.as_ref().and_then(|e| e.last_mode)
    }

    /// Where this episode's time went so far.
    pub fn cost(&self) -> AgentCost {
        self.ep.as_ref().map(|e| e.cost).unwrap_or_default()
    }

    /// What the last step decided, about which object (for the harness's taxonomy).
    pub fn last_decision(&self) -> Option<StepDecision> {
        self.ep.as_ref().and_then(|e| e.last_decision)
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

    fn step(&mut self, obs: &Observations) -> Result<VelocityAction, AgentError> {
        let cfg = &self.config;
        let ep = self
            .ep
            .as_deref_mut()
            .ok_or_else(|| AgentError("act before reset".into()))?;
        let started = Instant::now();
        let spec = &cfg.planner;
        let pose = Pose::from_gps(obs.gps_m, obs.compass_rad);
        let size = ep.map.size;
        let cell_m = ep.map.spec.cell_m;

        // Collision map and stuck detection.
        ep.motion.note_collision(&mut ep.map, pose, spec);
        ep.map.mark_agent(ep.motion.prev_pose, pose);
        let agent_cell = motion::agent_cell(&ep.map, pose)?;

        // Perception (not timed as mapping).
        let t_perception = Instant::now();
        let seg = ep
            .perception
            .segment(
                obs.width,
                obs.height,
                obs.rgb.as_deref(),
                obs.instance.as_deref(),
                &obs.depth_m,
                ep.step as u64,
            )
            .map_err(|e| AgentError(e.to_string()))?;
        let perception_s = t_perception.elapsed().as_secs_f64();
        let t_mapping = Instant::now();
        let cells = ep.map.update(
            &ep.motion.camera,
            ep.motion.camera_height_m,
            obs.camera_pitch_rad,
            pose,
            &obs.depth_m,
            Some(&seg),
        );
        let mapping_s = t_mapping.elapsed().as_secs_f64();

        // The release keeps a temporary goal only where it is not rejected
        // (`new_goal_map = goal_map * self.goal_map_mask[...]`, every step).
        let dev = cfg.deviations;
        if !dev.skip_rejected_candidates
            && let Some(t) = ep.temp_goal.as_mut()
        {
            t.retain(|&k| !ep.rejected[k as usize]);
            if t.is_empty() {
                ep.temp_goal = None;
            }
        }

        // The candidate: the largest goal-class detection on the map (the release: by box
        // diagonal, `key=lambda s: (s[2][2]-s[2][0])**2+(s[2][3]-s[2][1])**2`).
        let oracle = cfg.perception == PerceptionKind::Oracle;
        let candidate = seg
            .segments
            .iter()
            .enumerate()
            .filter(|(i, s)| {
                let ok = if oracle {
                    s.is_goal
                } else {
                    ep.goal_class.admits(s.category)
                };
                let c = &cells[*i];
                ok && !c.is_empty()
                    && (!dev.skip_rejected_candidates
                        || c.iter().filter(|&&k| ep.rejected[k as usize]).count() * 2 <= c.len())
            })
            .max_by_key(|(i, s)| {
                let size = if dev.candidate_by_area {
                    s.area_px as u64
                } else {
                    let (w, h) = s.box_size_px();
                    (w as u64).pow(2) + (h as u64).pow(2)
                };
                (size, std::cmp::Reverse(*i))
            })
            .map(|(i, s)| {
                (
                    cells[i].clone(),
                    ep.goal_id.is_some() && s.truth_id == ep.goal_id,
                )
            });
        let (candidate, candidate_is_goal) = match candidate {
            Some((c, g)) => (Some(c), g),
            None => (None, false),
        };
        // The object a detection's decision is about: the temporary goal while one is set
        // (the release: `if self.temp_goal is not None: goal_map = ...(self.temp_goal ...)`),
        // else the detection.
        let keep_temp = !dev.retarget_temp_goal && ep.temp_goal.is_some();

        let mut extra: Vec<usize> = vec![agent_cell];
        for set in [
            candidate.as_ref(),
            ep.temp_goal.as_ref(),
            ep.confirmed.as_ref(),
        ]
        .into_iter()
        .flatten()
        {
            extra.extend(set.iter().map(|&k| k as usize));
        }
        if let Some((k, _)) = ep.unstuck.or(ep.random_goal) {
            extra.push(k);
        }
        let win = Window::around(&ep.map, &extra, spec.plan_margin_cells);
        let obstacles = planner::obstacles(&ep.map, &win);
        let passable = planner::traversible(&ep.map, &win, &obstacles, agent_cell, spec);
        let agent_l = win.local(size, agent_cell).unwrap_or(0);
        // A candidate often stands on or behind furniture: read the field up to the exploit
        // goal's dilation away from its cells.
        let reach = spec
            .exploit_goal_dilation_cells
            .max(spec.obstacle_dilation_cells + 2);
        let mut from_agent: Option<GridMarch> = None;
        // d is only needed up to twice the farthest candidate's straight-line distance (beyond
        // that it is implausible, `None`): march that far.
        let far_cells = [candidate.as_deref(), ep.temp_goal.as_deref()]
            .into_iter()
            .flatten()
            .flat_map(|c| c.iter())
            .map(|&k| {
                let (x, y) = ((k as usize % size) as f32, (k as usize / size) as f32);
                let (ax, ay) = ((agent_cell % size) as f32, (agent_cell / size) as f32);
                ((x - ax).powi(2) + (y - ay).powi(2)).sqrt()
            })
            .fold(0.0f32, f32::max);
        let mut distance = |cells: &[u32]| {
            let f = from_agent.get_or_insert_with(|| {
                let max = 2.0 * far_cells + 2.0 * reach as f32;
                march_grid_within(win.w, win.h, &passable, &[(agent_l, 0.0)], max)
            });
            let reach = if dev.distance_to_object {
                planner::Reach::Hop(reach)
            } else {
                planner::Reach::Disk(reach)
            };
            let (geo, euclid) =
                planner::distance_to_cells(f, &win, size, agent_cell, cells, reach, cell_m);
            geo.filter(|&g| g < 2.0 * euclid.max(cell_m))
        };
        let temp_d = ep.temp_goal.as_deref().map(&mut distance);
        let cand_d = if keep_temp {
            candidate.as_ref().and(temp_d)
        } else {
            candidate.as_deref().map(&mut distance)
        };

        // ω: whole view against the whole goal image, when a candidate or a temporary goal is
        // in play and colour was rendered (or a synthetic draw for the object judged).
        let mut matches = None;
        let mut matching_s = 0.0;
        // Only where f_switch reads it (as the release matches): not when stuck, and with no
        // detection in view only at a temporary goal within the reject distance.
        let stuck = ep.motion.stuck || ep.unstuck.is_some();
        let near_temp = cfg.switch == SwitchKind::Eve
            && temp_d
                .flatten()
                .is_some_and(|d| d < cfg.thresholds.reject_distance_m);
        let in_play =
            !oracle && ep.confirmed.is_none() && !stuck && (candidate.is_some() || near_temp);
        if in_play && let Some(dist) = &self.omega {
            let (is_goal, d) = if candidate.is_some() && !keep_temp {
                (candidate_is_goal, cand_d.flatten())
            } else {
                (ep.temp_goal_is_goal, temp_d.flatten())
            };
            let mut rng = SplitMix64::new(
                ep.omega_seed ^ (ep.step as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15),
            );
            matches = Some(dist.draw(is_goal, d, &mut rng));
        } else if in_play
            && let (Some(rgb), Some(goal), Some(m)) = (
                obs.rgb.as_deref(),
                ep.goal_features.as_ref(),
                self.matcher.as_ref(),
            )
        {
            let t = Instant::now();
            let view = m
                .extract(rgb, obs.width, obs.height)
                .map_err(|e| AgentError(format!("matcher: {e}")))?;
            let found = m
                .match_features(goal, &view)
                .map_err(|e| AgentError(format!("matcher: {e}")))?;
            matches = Some(found.len() as f32);
            matching_s = t.elapsed().as_secs_f64();
            ep.report.matcher_steps += 1;
        }
        let omega = if oracle { Some(f32::INFINITY) } else { matches };
        // Undecidable this step: no ω yet (no colour), or the oracle's goal is not reachable.
        let cand_evidence = match (&candidate, omega) {
            (Some(_), Some(w)) if !(oracle && cand_d.flatten().is_none()) => {
                Some(CandidateEvidence {
                    d_m: cand_d.flatten(),
                    matches: w,
                })
            }
            _ => None,
        };
        let input = SwitchInput {
            confirmed: ep.confirmed.is_some(),
            stuck,
            candidate: cand_evidence,
            temp_goal: ep.temp_goal.as_ref().map(|_| TempGoalEvidence {
                d_m: temp_d.flatten(),
                matches,
            }),
        };
        let policy = match cfg.switch {
            SwitchKind::Eve => SwitchPolicy::Eve {
                thresholds: &cfg.thresholds,
                deviations: dev,
            },
            SwitchKind::Ee => SwitchPolicy::Ee {
                threshold_matches: cfg.ee_threshold_matches,
            },
        };
        let decision = f_switch(&input, policy);
        let (target, target_d) = match decision {
            Decision::VerifyCandidate
            | Decision::RejectUnreachable
            | Decision::RejectClose
            | Decision::ExploitCandidate => {
                let object = if keep_temp {
                    ep.temp_goal.as_deref()
                } else {
                    candidate.as_deref()
                };
                (object, cand_d.flatten())
            }
            Decision::KeepVerifying | Decision::RejectTempGoal | Decision::ExploitTempGoal => {
                (ep.temp_goal.as_deref(), temp_d.flatten())
            }
            Decision::ExploitConfirmed => (ep.confirmed.as_deref(), None),
            Decision::Explore | Decision::Unstuck => (None, None),
        };
        ep.last_decision = Some(StepDecision {
            decision,
            target_xy_m: target.and_then(|c| ep.map.centroid_m(c.iter().map(|&k| k as usize))),
            d_m: target_d,
            matches,
        });
        let reject = |ep: &mut Episode, set: &[u32]| {
            let r = 3i64;
            for &k in set {
                let (x, y) = ((k as usize % size) as i64, (k as usize / size) as i64);
                for dy in -r..=r {
                    for dx in -r..=r {
                        let (nx, ny) = (x + dx, y + dy);
                        if nx >= 0 && ny >= 0 && (nx as usize) < size && (ny as usize) < size {
                            ep.rejected[ny as usize * size + nx as usize] = true;
                        }
                    }
                }
            }
            ep.report.rejected_candidates += 1;
        };
        match decision {
            Decision::ExploitConfirmed => {
                // Keep refining the target with new views of it (a deviation: the release's
                // global goal is fixed once set).
                if dev.refine_confirmed_goal
                    && let (Some(c), Some(target)) = (&candidate, ep.confirmed.as_mut())
                    && near(c, target, size, 10)
                {
                    merge(target, c);
                }
            }
            Decision::Unstuck => {
                ep.motion.stuck = false;
                if ep.unstuck.is_none() {
                    ep.unstuck = motion::recovery_goal(&ep.map, agent_cell, spec, &mut ep.rng)
                        .map(|k| (k, ep.step));
                }
            }
            Decision::RejectUnreachable | Decision::RejectClose => {
                if keep_temp {
                    if let Some(t) = ep.temp_goal.take() {
                        reject(ep, &t);
                    }
                } else if let Some(c) = &candidate {
                    reject(ep, c);
                    if !dev.retarget_temp_goal {
                        ep.temp_goal = None;
                    }
                }
            }
            Decision::ExploitCandidate => {
                let target = if keep_temp {
                    ep.temp_goal.clone().unwrap_or_default()
                } else {
                    let mut target = candidate.clone().unwrap_or_default();
                    if dev.retarget_temp_goal
                        && let Some(t) = &ep.temp_goal
                        && near(&target, t, size, 10)
                    {
                        merge(&mut target, t);
                    }
                    target
                };
                ep.confirmed = Some(target);
                ep.temp_goal = None;
                ep.report.confirmed_at_step = Some(ep.step);
            }
            Decision::VerifyCandidate if !dev.retarget_temp_goal => {
                if !keep_temp {
                    // The detection's cells not rejected become the temporary goal (none
                    // left: explore).
                    let mut c = candidate.clone().unwrap_or_default();
                    c.retain(|&k| !ep.rejected[k as usize]);
                    ep.temp_goal = (!c.is_empty()).then_some(c);
                    ep.temp_goal_is_goal = candidate_is_goal;
                }
            }
            Decision::VerifyCandidate => {
                let c = candidate.clone().unwrap_or_default();
                match ep.temp_goal.as_mut() {
                    Some(t) if near(&c, t, size, 10) => merge(t, &c),
                    _ => {
                        ep.temp_goal = Some(c);
                        ep.temp_goal_is_goal = candidate_is_goal;
                    }
                }
            }
            Decision::KeepVerifying | Decision::Explore => {}
            Decision::RejectTempGoal => {
                if let Some(t) = ep.temp_goal.take() {
                    reject(ep, &t);
                }
            }
            Decision::ExploitTempGoal => {
                ep.confirmed = ep.temp_goal.take();
                ep.report.confirmed_at_step = Some(ep.step);
            }
        }
        let mut mode = decision.mode();
        if mode == Mode::Verify && ep.temp_goal.is_none() {
            mode = Mode::Explore;
        }

        // Goal map of the mode, then the plan.
        let plan_to = |goal: &[usize], dilation: usize| -> Plan {
            planner::plan(
                &win, size, &passable, agent_cell, goal, dilation, None, spec,
            )
        };
        let plan_to_object = |goal: &[usize]| -> Plan {
            let d = spec.exploit_goal_dilation_cells;
            planner::plan(
                &win,
                size,
                &passable,
                agent_cell,
                goal,
                d,
                Some(&obstacles),
                spec,
            )
        };
        let as_usize = |v: &[u32]| v.iter().map(|&k| k as usize).collect::<Vec<_>>();
        let plan = match mode {
            Mode::Exploit => plan_to_object(&as_usize(ep.confirmed.as_deref().unwrap_or(&[]))),
            Mode::Verify => plan_to_object(&as_usize(ep.temp_goal.as_deref().unwrap_or(&[]))),
            Mode::Recover => match ep.unstuck {
                Some((k, _)) => plan_to(&[k], spec.unstuck_goal_dilation_cells),
                None => Plan {
                    short_term_goal: None,
                    distance_at_agent_cells: None,
                    at_goal: false,
                },
            },
            Mode::Explore => {
                let mut p = None;
                if cfg.explore == ExploreKind::Frontier {
                    let f = planner::frontier(&ep.map, &win, spec.frontier_erosion_cells);
                    if !f.is_empty() {
                        p = Some(plan_to(&f, spec.explore_goal_dilation_cells));
                    }
                }
                let frontier_failed = cfg.explore == ExploreKind::Frontier
                    && p.as_ref().is_none_or(|p| p.short_term_goal.is_none());
                if cfg.explore == ExploreKind::Random || frontier_failed {
                    let stale = ep
                        .random_goal
                        .is_none_or(|(_, at)| ep.step >= at + cfg.random_goal_every_steps);
                    if stale {
                        let field = &march_grid(win.w, win.h, &passable, &[(agent_l, 0.0)], None);
                        // Frontier exhausted (every reachable frontier explored): cover the
                        // places not yet visited, which the frontier never looks back at.
                        let away = if frontier_failed {
                            spec.coverage_min_distance_cells
                        } else {
                            0
                        };
                        ep.random_goal = reachable_cell(&ep.map, &win, field, away, &mut ep.rng)
                            .map(|k| (k, ep.step));
                    }
                    p = ep
                        .random_goal
                        .map(|(k, _)| plan_to(&[k], spec.explore_goal_dilation_cells));
                }
                p.unwrap_or(Plan {
                    short_term_goal: None,
                    distance_at_agent_cells: None,
                    at_goal: false,
                })
            }
        };
        if mode == Mode::Recover
            && let Some((_, since)) = ep.unstuck
            && (plan.at_goal
                || plan.short_term_goal.is_none()
                || ep.step >= since + spec.unstuck_max_steps)
        {
            ep.unstuck = None;
        }
        if mode == Mode::Explore
            && plan.at_goal
            && let Some((k, _)) = ep.random_goal
            && cfg.explore == ExploreKind::Random
        {
            ep.random_goal = Some((k, 0));
        }

        // Action.
        let mut stop = false;
        if mode == Mode::Exploit {
            let target = ep.confirmed.as_deref().unwrap_or(&[]);
            let euclid_m = nearest_m(target, agent_cell, size, cell_m)
                - spec.exploit_goal_dilation_cells as f32 * cell_m;
            let geo_m = plan.distance_at_agent_cells.map(|d| d * cell_m);
            stop = plan.at_goal
                || (euclid_m <= spec.early_stop_euclidean_m
                    && geo_m.is_none_or(|g| g > spec.early_stop_ratio * euclid_m.max(cell_m)));
        }
        let (forward_m, turn_rad) = if stop {
            (0.0, 0.0)
        } else {
            ep.motion.steer(&ep.map, pose, plan.short_term_goal, spec)
        };
        if stop {
            mode = Mode::Exploit;
        }
        let action = ep
            .motion
            .act(pose, forward_m, turn_rad, stop, obs.camera_pitch_rad, spec);
        // The ground-truth backends want colour only for the matcher; `onnx` segments it.
        ep.want_rgb = !cfg.perception.reads_ground_truth()
            || (!oracle
                && self.omega.is_none()
                && ep.confirmed.is_none()
                && (candidate.is_some() || ep.temp_goal.is_some()));
        let total_s = started.elapsed().as_secs_f64();
        let map_plan_ms = ((total_s - perception_s - matching_s) * 1e3) as f32;
        ep.map_plan_total_ms += map_plan_ms as f64;
        ep.cost.perception_secs += perception_s;
        ep.cost.matching_secs += matching_s;
        ep.cost.mapping_secs += mapping_s;
        ep.cost.planning_secs += total_s - perception_s - matching_s - mapping_s;
        ep.last_mode = Some(mode);
        ep.report.max_map_plan_ms = ep.report.max_map_plan_ms.max(map_plan_ms as f64);
        ep.report.trace.push(TraceStep {
            step: ep.step,
            x_m: pose.x_m,
            y_m: pose.y_m,
            yaw_rad: pose.yaw_rad,
            mode,
            decision,
            candidate_cells: candidate.as_ref().map_or(0, |c| c.len() as u32),
            candidate_d_m: cand_d.flatten().or(temp_d.flatten()),
            matches,
            matcher_ran: matches.is_some(),
            action: [
                action.linear_velocity,
                action.angular_velocity,
                action.camera_pitch_velocity,
                action.velocity_stop,
            ],
            map_plan_ms,
            matching_ms: (matching_s * 1e3) as f32,
        });
        ep.step += 1;
        ep.report.steps = ep.step;
        ep.report.mean_map_plan_ms = ep.map_plan_total_ms / ep.step as f64;
        Ok(action)
    }
}

/// Whether any cell of `a` lies within `r` cells (Chebyshev) of a cell of `b`.
fn near(a: &[u32], b: &[u32], size: usize, r: usize) -> bool {
    let xy = |k: u32| ((k as usize % size) as i64, (k as usize / size) as i64);
    a.iter().any(|&p| {
        let (px, py) = xy(p);
        b.iter().any(|&q| {
            let (qx, qy) = xy(q);
            (px - qx).abs().max((py - qy).abs()) <= r as i64
        })
    })
}

fn merge(into: &mut Vec<u32>, more: &[u32]) {
    into.extend_from_slice(more);
    into.sort_unstable();
    into.dedup();
}

fn nearest_m(cells: &[u32], agent: usize, size: usize, cell_m: f32) -> f32 {
    let (ax, ay) = ((agent % size) as f32, (agent / size) as f32);
    cells
        .iter()
        .map(|&k| {
            let (x, y) = ((k as usize % size) as f32, (k as usize / size) as f32);
            ((x - ax).powi(2) + (y - ay).powi(2)).sqrt() * cell_m
        })
        .fold(f32::INFINITY, f32::min)
}

/// A random cell of the window reachable from the agent (`field`: the FMM from the agent) and,
/// with `away_cells` > 0, explored and at least that far from every visited cell (falling back to
/// any reachable cell when none is).
fn reachable_cell(
    map: &SemanticMap,
    win: &Window,
    field: &GridMarch,
    away_cells: usize,
    rng: &mut SplitMix64,
) -> Option<usize> {
    let size = map.size;
    let reachable = |l: usize| field.dist_cells[l].is_finite() && field.dist_cells[l] > 0.0;
    let mut pool: Vec<usize> = Vec::new();
    if away_cells > 0 {
        let visited: Vec<bool> = (0..win.len())
            .map(|l| map.visited[win.global(size, l)])
            .collect();
        let d = planner::chamfer_distance(&visited, win.w, win.h);
        pool = (0..win.len())
            .filter(|&l| {
                reachable(l) && d[l] >= away_cells as f32 && map.explored[win.global(size, l)] > 0.0
            })
            .collect();
    }
    if pool.is_empty() {
        pool = (0..win.len()).filter(|&l| reachable(l)).collect();
    }
    if pool.is_empty() {
        return None;
    }
    Some(win.global(size, pool[(rng.next_u64() % pool.len() as u64) as usize]))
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
            want_rgb: false,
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
            last_mode: None,
            last_decision: None,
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

    fn status(&self) -> AgentStatus {
        AgentStatus {
            mode: self.last_mode(),
            decision: self.last_decision(),
            cost: self.cost(),
        }
    }
}
