//! The stages of one IEVE step, in the order [`IeveAgent`](super::IeveAgent)'s `step` runs
//! them, each a function over the episode's memory ([`Episode`]) and this step's products
//! ([`StepState`]):
//!
//! 1. [`track_motion`]: the collision map, stuck detection, the visited trajectory, the agent's
//!    cell;
//! 2. [`perceive`]: the frame → segments (timed as `AgentCost::perception_secs`);
//! 3. [`update_map`]: depth + segments → map cells (eq. 1–2; timed as `mapping_secs`);
//! 4. [`find_candidate`]: the temporary goal minus rejected cells, the candidate in view
//!    ([`select_candidate`]), and which object a detection's decision is about;
//! 5. [`measure_distance`]: the planning window ([`LocalGrid`]) and d of the candidate and the
//!    temporary goal ([`distances`]);
//! 6. [`match_goal`]: ω, matched (timed as `matching_secs`) or drawn (synthetic ω);
//! 7. [`switch`]: f_switch ([`crate::switch`]) on this step's evidence ([`switch_input`]), and
//!    the decision applied to the temporary / confirmed goals and the rejected cells;
//! 8. [`plan`]: the mode's goal map → FMM → short-term goal (the random goal, the recovery
//!    goal's end);
//! 9. [`act`]: the stop rule, steering, the velocity action, whether to render colour next;
//!    then [`record`]: the cost buckets, the stage clock and the trace.
//!
//! Every stage runs every step in this order and reads only what earlier stages (or earlier
//! steps) produced; the RNG draws (recovery goal in `switch`, random goal in `plan`, synthetic
//! ω in `match_goal` on its own seed) are the only randomness.

use std::time::Instant;

use crate::policy::AgentError;
use ieve_scenes::Category;
use ieve_sim::env::Observations;
use ieve_sim::nav::{GridMarch, SplitMix64, march_grid, march_grid_within};
use ieve_sim::physics::VelocityAction;

use super::{Episode, StageSecs, TraceStep};
use crate::classify::GoalClass;
use crate::config::{ExploreKind, IeveConfig, SwitchKind};
use crate::global_policy::{ExplorePolicy, policy_input};
use crate::mapping::{Pose, SegmentCells, SegmentReach, SemanticMap};
use crate::matching::Matcher;
use crate::motion;
use crate::perception::{PerceptionKind, Segment, Segmentation};
use crate::planner::{self, Plan, Reach, Window};
use crate::switch::{
    CandidateEvidence, Decision, Mode, StepDecision, SwitchInput, SwitchPolicy, TempGoalEvidence,
    f_switch,
};
use crate::synthetic::OmegaDistributions;

/// The agent's fixed parts a stage may read.
#[derive(Clone, Copy)]
pub(super) struct Parts<'a> {
    pub cfg: &'a IeveConfig,
    pub matcher: Option<&'a Matcher>,
    /// The distributions of synthetic ω, when the config asks for them.
    pub omega: Option<&'a OmegaDistributions>,
    /// The learned exploration policy, with `explore: rl`.
    pub explore: Option<&'a ExplorePolicy>,
}

/// The planning window of this step: built once (by [`measure_distance`]) and read by d and by
/// the plan.
pub(super) struct LocalGrid {
    pub win: Window,
    /// Window cells holding an obstacle.
    pub obstacles: Vec<bool>,
    /// Window cells the agent may cross ([`planner::traversible`]).
    pub passable: Vec<bool>,
    /// The agent's window cell.
    pub agent_l: usize,
}

/// What one step produces, stage by stage. [`track_motion`] makes it; each later stage fills
/// its fields (until then they hold the placeholders of [`StepState::new`]).
pub(super) struct StepState {
    /// [`track_motion`]: the pose in the start frame, the agent's map cell, and whether the
    /// agent is stuck or recovering (read by ω and by f_switch).
    pub pose: Pose,
    pub agent_cell: usize,
    pub stuck: bool,
    /// [`perceive`].
    pub seg: Segmentation,
    /// [`update_map`]: the map cells of each segment.
    pub cells: SegmentCells,
    /// [`find_candidate`]: the candidate's map cells, whether it is the goal instance
    /// (synthetic ω only), and whether a detection's decision is about the temporary goal
    /// instead of the detection.
    pub candidate: Option<Vec<u32>>,
    pub candidate_is_goal: bool,
    pub keep_temp: bool,
    /// [`measure_distance`]: the planning window, d of the candidate and of the temporary goal
    /// (outer `None`: no such object; inner `None`: unreachable or implausible).
    pub grid: LocalGrid,
    pub cand_d: Option<Option<f32>>,
    pub temp_d: Option<Option<f32>>,
    /// [`match_goal`]: ω this step (`None`: not matched).
    pub matches: Option<f32>,
    /// [`switch`]: the rule that fired, and the mode it leads to (corrected by [`act`] when
    /// the agent stops).
    pub decision: Decision,
    pub mode: Mode,
    /// [`plan`].
    pub plan: Plan,
    /// The [`super::AgentCost`] buckets of this step: the segmenter call, the map update, the
    /// matcher calls, seconds.
    pub perception_s: f64,
    pub mapping_s: f64,
    pub matching_s: f64,
    /// The stage clock of this step.
    pub secs: StageSecs,
}

impl StepState {
    fn new(pose: Pose, agent_cell: usize, stuck: bool) -> StepState {
        StepState {
            pose,
            agent_cell,
            stuck,
            seg: Segmentation::default(),
            cells: SegmentCells::new(),
            candidate: None,
            candidate_is_goal: false,
            keep_temp: false,
            grid: LocalGrid {
                win: Window {
                    x0: 0,
                    y0: 0,
                    w: 0,
                    h: 0,
                },
                obstacles: Vec::new(),
                passable: Vec::new(),
                agent_l: 0,
            },
            cand_d: None,
            temp_d: None,
            matches: None,
            decision: Decision::Explore,
            mode: Mode::Explore,
            plan: Plan::NONE,
            perception_s: 0.0,
            mapping_s: 0.0,
            matching_s: 0.0,
            secs: StageSecs::default(),
        }
    }
}

/// Seconds since the last lap, for the stage clock.
pub(super) struct Lap(pub Instant);

impl Lap {
    /// The time since the last call (or the start), seconds.
    pub fn next(&mut self) -> f64 {
        let now = Instant::now();
        let s = now.duration_since(self.0).as_secs_f64();
        self.0 = now;
        s
    }
}

/// A recovery ends once a step moved the agent this far along either axis, metres (the
/// release's `>= 0.05`).
const STUCK_RELIEF_M: f32 = 0.05;

/// Stage 1. The collision map and stuck detection, the visited trajectory, the agent's cell
/// (an error once it has left the map); starts this step's [`StepState`].
pub(super) fn track_motion(
    cfg: &IeveConfig,
    ep: &mut Episode,
    obs: &Observations,
) -> Result<StepState, AgentError> {
    let pose = Pose::from_gps(obs.gps_m, obs.compass_rad);
    let dev = cfg.deviations;
    // The release relieves the stuck goal before its collision check, both on the last
    // step's motion: `if abs(x1 - x2) >= 0.05 or abs(y1 - y2) >= 0.05: self.been_stuck =
    // False; self.stuck_goal = None` (`_plan`).
    if !dev.recover_until_goal
        && ep.unstuck.is_some()
        && ep.motion.moved_from_last(pose, STUCK_RELIEF_M)
    {
        ep.unstuck = None;
    }
    ep.motion.note_collision(&mut ep.map, pose, &cfg.planner);
    // The release's EE never takes the stuck branch (`instance_discriminator_v1`).
    if cfg.switch == SwitchKind::Ee && !dev.ee_recovers_when_stuck {
        ep.motion.stuck = false;
    }
    ep.map.mark_agent(ep.motion.prev_pose, pose);
    let agent_cell = motion::agent_cell(&ep.map, pose)?;
    let stuck = ep.motion.stuck || ep.unstuck.is_some();
    Ok(StepState::new(pose, agent_cell, stuck))
}

/// The frame through the perception backend, and the seconds it took.
fn segment_frame(ep: &Episode, obs: &Observations) -> Result<(Segmentation, f64), AgentError> {
    let t = Instant::now();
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
    Ok((seg, t.elapsed().as_secs_f64()))
}

/// Stage 2. The frame through the perception backend (the call is `perception_s`), or the
/// segmentation [`colour_needed_now`] made of it.
pub(super) fn perceive(
    ep: &mut Episode,
    obs: &Observations,
    s: &mut StepState,
) -> Result<(), AgentError> {
    (s.seg, s.perception_s) = match ep.early_seg.take() {
        Some((step, seg, secs)) if step == ep.step => (seg, secs),
        _ => segment_frame(ep, obs)?,
    };
    Ok(())
}

/// Before the step, for a frame rendered without colour: whether the matcher will want this
/// frame after all — a detection of the goal's class is in view (the release matches every
/// frame that has one) or a temporary goal is set — so the episode loop renders its colour.
/// Only the ground-truth backends see without colour; their segmentation of the frame is kept
/// for [`perceive`]. Frames with neither have nothing to match in the release either: the
/// saving stays there. Off with `colour_after_candidate` (the rule before issue 34: colour
/// only when the previous step had a candidate).
pub(super) fn colour_needed_now(
    cfg: &IeveConfig,
    synthetic_omega: bool,
    ep: &mut Episode,
    obs: &Observations,
) -> Result<bool, AgentError> {
    let oracle = cfg.perception == PerceptionKind::Oracle;
    if cfg.deviations.colour_after_candidate
        || !cfg.perception.reads_ground_truth()
        || oracle
        || synthetic_omega
        || ep.confirmed.is_some()
    {
        return Ok(false);
    }
    let (seg, secs) = segment_frame(ep, obs)?;
    let in_view = seg
        .segments
        .iter()
        .any(|x| ep.goal_class.admits(x.category));
    ep.early_seg = Some((ep.step, seg, secs));
    Ok(in_view || ep.temp_goal.is_some())
}

/// Stage 3. Depth and segments into the online map (eq. 1–2); each segment's cells (the
/// update is `mapping_s`): as the release projects a detection, by its depth with no range
/// cut, and for a goal-class detection none of whose sampled pixels landed, the release's
/// disk at its depth peak ([`SemanticMap::fallback_cells`]); with
/// `candidates_within_vision_range`, within the map's vision range only.
pub(super) fn update_map(
    cfg: &IeveConfig,
    ep: &mut Episode,
    obs: &Observations,
    s: &mut StepState,
) {
    let t = Instant::now();
    let within = cfg.deviations.candidates_within_vision_range;
    let reach = if within {
        SegmentReach::VisionRange
    } else {
        SegmentReach::DepthRange
    };
    s.cells = ep.map.update(
        &ep.motion.camera,
        ep.motion.camera_height_m,
        obs.camera_pitch_rad,
        s.pose,
        &obs.depth_m,
        Some(&s.seg),
        reach,
    );
    if !within {
        let oracle = cfg.perception == PerceptionKind::Oracle;
        for (i, seg) in s.seg.segments.iter().enumerate() {
            let wanted = if oracle {
                seg.is_goal
            } else {
                ep.goal_class.admits(seg.category)
            };
            if wanted && s.cells[i].is_empty() {
                s.cells[i] = ep.map.fallback_cells(
                    &ep.motion.camera,
                    s.pose,
                    &obs.depth_m,
                    seg.bbox_px,
                    FALLBACK_RADIUS_CELLS,
                );
            }
        }
    }
    s.mapping_s = t.elapsed().as_secs_f64();
}

/// Radius of the release's fallback disk for a detection with no projected pixel, cells.
const FALLBACK_RADIUS_CELLS: usize = 10;

/// How [`select_candidate`] chooses.
pub(super) struct CandidateRule<'a> {
    /// Oracle perception: only the goal instance qualifies (else: the goal class).
    pub oracle: bool,
    pub goal_class: GoalClass,
    /// The map's rejected cells, and whether a detection mostly on them is passed over
    /// (`skip_rejected_candidates`).
    pub rejected: &'a [bool],
    pub skip_rejected: bool,
    /// Largest by pixel area (`candidate_by_area`) instead of by box diagonal.
    pub by_area: bool,
    /// The goal instance's id (synthetic ω only), to tell whether the candidate is it.
    pub goal_id: Option<u32>,
}

/// The candidate: the largest qualifying detection that reached the map (the release: by box
/// diagonal, `key=lambda s: (s[2][2]-s[2][0])**2+(s[2][3]-s[2][1])**2`; ties: the earlier
/// segment), with its cells and whether it is the goal instance.
pub(super) fn select_candidate(
    segments: &[Segment],
    cells: &[Vec<u32>],
    rule: &CandidateRule,
) -> Option<(Vec<u32>, bool)> {
    segments
        .iter()
        .enumerate()
        .filter(|(i, s)| {
            let ok = if rule.oracle {
                s.is_goal
            } else {
                rule.goal_class.admits(s.category)
            };
            let c = &cells[*i];
            ok && !c.is_empty()
                && (!rule.skip_rejected
                    || c.iter().filter(|&&k| rule.rejected[k as usize]).count() * 2 <= c.len())
        })
        .max_by_key(|(i, s)| {
            let size = if rule.by_area {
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
                rule.goal_id.is_some() && s.truth_id == rule.goal_id,
            )
        })
}

/// Stage 4. The objects in play: the temporary goal keeps only cells not rejected (the
/// release: `new_goal_map = goal_map * self.goal_map_mask[...]`, every step); the candidate in
/// view ([`select_candidate`]); and whether a detection's decision is about the temporary goal
/// while one is set (the release: `if self.temp_goal is not None: goal_map =
/// ...(self.temp_goal ...)`) rather than about the detection.
pub(super) fn find_candidate(cfg: &IeveConfig, ep: &mut Episode, s: &mut StepState) {
    let dev = cfg.deviations;
    if !dev.skip_rejected_candidates
        && let Some(t) = ep.temp_goal.as_mut()
    {
        t.retain(|&k| !ep.rejected[k as usize]);
        if t.is_empty() {
            ep.temp_goal = None;
        }
    }
    let rule = CandidateRule {
        oracle: cfg.perception == PerceptionKind::Oracle,
        goal_class: ep.goal_class,
        rejected: &ep.rejected,
        skip_rejected: dev.skip_rejected_candidates,
        by_area: dev.candidate_by_area,
        goal_id: ep.goal_id,
    };
    (s.candidate, s.candidate_is_goal) = match select_candidate(&s.seg.segments, &s.cells, &rule) {
        Some((c, g)) => (Some(c), g),
        None => (None, false),
    };
    s.keep_temp = !dev.retarget_temp_goal && ep.temp_goal.is_some();
}

/// d of the candidate and of the temporary goal on `grid` (map `size`, the agent at map cell
/// `agent_cell`): the FMM from the agent read on the cells a plan to the object starts from
/// ([`planner::object_sources`] with `reach`'s dilation, through the grid's obstacles), in
/// metres; `None` inside when unreachable or implausible (not under twice the straight-line
/// distance). So d is finite exactly when [`plan`]'s `plan_to_object` finds the agent: the
/// switch never keeps verifying an object the planner cannot reach. With `keep_temp` the
/// candidate's d is the temporary goal's. The field is marched (once, on first use) only up
/// to twice the farthest object cell's straight-line distance plus twice the most a source
/// can lie from its object.
#[expect(
    clippy::too_many_arguments,
    reason = "the window, the cells and the reach rule the distance reads, each its own argument"
)]
pub(super) fn distances(
    grid: &LocalGrid,
    size: usize,
    agent_cell: usize,
    candidate: Option<&[u32]>,
    temp_goal: Option<&[u32]>,
    keep_temp: bool,
    reach: Reach,
    cell_m: f32,
) -> (Option<Option<f32>>, Option<Option<f32>>) {
    let win = &grid.win;
    let reach_cells = reach.dilation_cells() + planner::MAX_GOAL_GROWTH_CELLS;
    let mut from_agent: Option<GridMarch> = None;
    let far_cells = [candidate, temp_goal]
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
            let max = 2.0 * far_cells + 2.0 * reach_cells as f32;
            march_grid_within(win.w, win.h, &grid.passable, &[(grid.agent_l, 0.0)], max)
        });
        let (geo, euclid) = planner::distance_to_cells(
            f,
            win,
            size,
            &grid.passable,
            agent_cell,
            cells,
            reach,
            Some(&grid.obstacles),
            cell_m,
        );
        geo.filter(|&g| g < 2.0 * euclid.max(cell_m))
    };
    let temp_d = temp_goal.map(&mut distance);
    let cand_d = if keep_temp {
        candidate.and(temp_d)
    } else {
        candidate.map(&mut distance)
    };
    (cand_d, temp_d)
}

/// Stage 5. The planning window (the map's touched box grown to hold the agent, the objects
/// in play and the recovery, random or learned explorer's goal), its obstacles and traversible cells; then d
/// ([`distances`]). A candidate often stands on or behind furniture: d reads the field where
/// the plan to it starts, up to the exploit goal's dilation away from its cells.
pub(super) fn measure_distance(cfg: &IeveConfig, ep: &Episode, s: &mut StepState) {
    let spec = &cfg.planner;
    let (size, cell_m, agent_cell) = (ep.map.size, ep.map.spec.cell_m, s.agent_cell);
    let mut extra: Vec<usize> = vec![agent_cell];
    for set in [
        s.candidate.as_ref(),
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
    extra.extend(ep.rl_goal.map(|(k, _)| k));
    let win = Window::around(&ep.map, &extra, spec.plan_margin_cells);
    let obstacles = planner::obstacles(&ep.map, &win);
    let passable = planner::traversible(&ep.map, &win, &obstacles, agent_cell, spec);
    let agent_l = win.local(size, agent_cell).unwrap_or(0);
    s.grid = LocalGrid {
        win,
        obstacles,
        passable,
        agent_l,
    };
    // The dilation `plan` plans to the object with.
    let reach = spec.exploit_goal_dilation_cells;
    let reach = if cfg.deviations.distance_to_object {
        Reach::Hop(reach)
    } else {
        Reach::Disk(reach)
    };
    (s.cand_d, s.temp_d) = distances(
        &s.grid,
        size,
        agent_cell,
        s.candidate.as_deref(),
        ep.temp_goal.as_deref(),
        s.keep_temp,
        reach,
        cell_m,
    );
}

/// Stage 6. ω: the whole view against the whole goal image (or a synthetic draw for the object
/// judged), only where f_switch reads it, as the release matches: not with the oracle, not
/// once confirmed, not when stuck, and with no detection in view only at a temporary goal
/// within the reject distance. The matcher needs colour this frame; its calls are
/// `matching_s`.
pub(super) fn match_goal(
    parts: Parts,
    ep: &mut Episode,
    obs: &Observations,
    s: &mut StepState,
) -> Result<(), AgentError> {
    let cfg = parts.cfg;
    let oracle = cfg.perception == PerceptionKind::Oracle;
    let near_temp = cfg.switch == SwitchKind::Eve
        && s.temp_d
            .flatten()
            .is_some_and(|d| d < cfg.thresholds.reject_distance_m);
    let in_play =
        !oracle && ep.confirmed.is_none() && !s.stuck && (s.candidate.is_some() || near_temp);
    if in_play && let Some(dist) = parts.omega {
        let (is_goal, d) = if s.candidate.is_some() && !s.keep_temp {
            (s.candidate_is_goal, s.cand_d.flatten())
        } else {
            (ep.temp_goal_is_goal, s.temp_d.flatten())
        };
        let mut rng = SplitMix64::new(
            ep.omega_seed ^ (ep.step as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15),
        );
        s.matches = Some(dist.draw(is_goal, d, &mut rng));
    } else if in_play
        && let (Some(rgb), Some(goal), Some(m)) =
            (obs.rgb.as_deref(), ep.goal_features.as_ref(), parts.matcher)
    {
        let t = Instant::now();
        let view = m
            .extract(rgb, obs.width, obs.height)
            .map_err(|e| AgentError(format!("matcher: {e}")))?;
        let found = m
            .match_features(goal, &view)
            .map_err(|e| AgentError(format!("matcher: {e}")))?;
        s.matches = Some(found.len() as f32);
        s.matching_s = t.elapsed().as_secs_f64();
        ep.report.matcher_steps += 1;
    }
    Ok(())
}

/// What f_switch sees this step. The oracle's ω is infinite; the candidate is undecidable
/// (no evidence) without ω (no colour yet) or, with the oracle, when its goal is not reachable.
pub(super) fn switch_input(
    oracle: bool,
    confirmed: bool,
    temp_goal: bool,
    s: &StepState,
) -> SwitchInput {
    let omega = if oracle {
        Some(f32::INFINITY)
    } else {
        s.matches
    };
    let candidate = match (&s.candidate, omega) {
        (Some(_), Some(w)) if !(oracle && s.cand_d.flatten().is_none()) => {
            Some(CandidateEvidence {
                d_m: s.cand_d.flatten(),
                matches: w,
            })
        }
        _ => None,
    };
    SwitchInput {
        confirmed,
        stuck: s.stuck,
        candidate,
        temp_goal: temp_goal.then_some(TempGoalEvidence {
            d_m: s.temp_d.flatten(),
            matches: s.matches,
        }),
    }
}

/// The configured f_switch.
fn policy(cfg: &IeveConfig) -> SwitchPolicy<'_> {
    match cfg.switch {
        SwitchKind::Eve => SwitchPolicy::Eve {
            thresholds: &cfg.thresholds,
            deviations: cfg.deviations,
        },
        SwitchKind::Ee => SwitchPolicy::Ee {
            threshold_matches: cfg.ee_threshold_matches,
            recovers_when_stuck: cfg.deviations.ee_recovers_when_stuck,
        },
    }
}

/// Stage 7. f_switch on [`switch_input`]; the decision, about which object, for the harness
/// ([`StepDecision`]); then the decision applied ([`apply_decision`]) and the mode (verify
/// without a temporary goal left: explore).
pub(super) fn switch(cfg: &IeveConfig, ep: &mut Episode, s: &mut StepState) {
    let oracle = cfg.perception == PerceptionKind::Oracle;
    let input = switch_input(oracle, ep.confirmed.is_some(), ep.temp_goal.is_some(), s);
    let decision = f_switch(&input, policy(cfg));
    let (target, target_d) = match decision {
        Decision::VerifyCandidate
        | Decision::RejectUnreachable
        | Decision::RejectClose
        | Decision::ExploitCandidate => {
            let object = if s.keep_temp {
                ep.temp_goal.as_deref()
            } else {
                s.candidate.as_deref()
            };
            (object, s.cand_d.flatten())
        }
        Decision::KeepVerifying | Decision::RejectTempGoal | Decision::ExploitTempGoal => {
            (ep.temp_goal.as_deref(), s.temp_d.flatten())
        }
        Decision::ExploitConfirmed => (ep.confirmed.as_deref(), None),
        Decision::Explore | Decision::Unstuck => (None, None),
    };
    ep.last_decision = Some(StepDecision {
        decision,
        target_xy_m: target.and_then(|c| ep.map.centroid_m(c.iter().map(|&k| k as usize))),
        d_m: target_d,
        matches: s.matches,
    });
    apply_decision(cfg, ep, s, decision);
    let mut mode = decision.mode();
    if mode == Mode::Verify && ep.temp_goal.is_none() {
        mode = Mode::Explore;
    }
    s.decision = decision;
    s.mode = mode;
}

/// Marks the cells of `set` dilated by `disk(radius)` rejected, and counts the rejection. The
/// release dilates by `skimage.morphology.disk(1)` for a close candidate with too few matches
/// and by `disk(3)` for an unreachable one or a temporary goal rejected without a detection;
/// with `square_rejection` (the earlier rule) every rejection is a 7 × 7 square.
fn reject(ep: &mut Episode, set: &[u32], radius: i64, square: bool) {
    let size = ep.map.size;
    let (r, square) = if square { (3, true) } else { (radius, false) };
    for &k in set {
        let (x, y) = ((k as usize % size) as i64, (k as usize / size) as i64);
        for dy in -r..=r {
            for dx in -r..=r {
                let (nx, ny) = (x + dx, y + dy);
                if (square || dx * dx + dy * dy <= r * r)
                    && nx >= 0
                    && ny >= 0
                    && (nx as usize) < size
                    && (ny as usize) < size
                {
                    ep.rejected[ny as usize * size + nx as usize] = true;
                }
            }
        }
    }
    ep.report.rejected_candidates += 1;
}

/// The release's rejection dilations: `disk(1)` close up, `disk(3)` otherwise.
const REJECT_CLOSE_RADIUS_CELLS: i64 = 1;
const REJECT_RADIUS_CELLS: i64 = 3;

/// The decision's effect on the episode: rejections, the temporary goal (verify), the confirmed
/// goal (exploit), the recovery goal (unstuck, an RNG draw).
fn apply_decision(cfg: &IeveConfig, ep: &mut Episode, s: &StepState, decision: Decision) {
    let dev = cfg.deviations;
    let size = ep.map.size;
    let candidate = &s.candidate;
    match decision {
        Decision::ExploitConfirmed => {
            // Keep refining the target with new views of it (a deviation: the release's
            // global goal is fixed once set).
            if dev.refine_confirmed_goal
                && let (Some(c), Some(target)) = (candidate, ep.confirmed.as_mut())
                && near(c, target, size, 10)
            {
                merge(target, c);
            }
        }
        Decision::Unstuck => {
            ep.motion.stuck = false;
            if ep.unstuck.is_none() {
                ep.unstuck =
                    motion::recovery_goal(&ep.map, s.agent_cell, &cfg.planner, &mut ep.rng)
                        .map(|k| (k, ep.step));
            }
        }
        Decision::RejectUnreachable | Decision::RejectClose => {
            let radius = if decision == Decision::RejectClose {
                REJECT_CLOSE_RADIUS_CELLS
            } else {
                REJECT_RADIUS_CELLS
            };
            if s.keep_temp {
                if let Some(t) = ep.temp_goal.take() {
                    reject(ep, &t, radius, dev.square_rejection);
                }
            } else if let Some(c) = candidate {
                reject(ep, c, radius, dev.square_rejection);
                if !dev.retarget_temp_goal {
                    ep.temp_goal = None;
                }
            }
        }
        Decision::ExploitCandidate => {
            let target = if s.keep_temp {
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
            if !s.keep_temp {
                // The detection's cells not rejected become the temporary goal (none
                // left: explore).
                let mut c = candidate.clone().unwrap_or_default();
                c.retain(|&k| !ep.rejected[k as usize]);
                ep.temp_goal = (!c.is_empty()).then_some(c);
                ep.temp_goal_is_goal = s.candidate_is_goal;
            }
        }
        Decision::VerifyCandidate => {
            let c = candidate.clone().unwrap_or_default();
            match ep.temp_goal.as_mut() {
                Some(t) if near(&c, t, size, 10) => merge(t, &c),
                _ => {
                    ep.temp_goal = Some(c);
                    ep.temp_goal_is_goal = s.candidate_is_goal;
                }
            }
        }
        Decision::KeepVerifying | Decision::Explore => {}
        Decision::RejectTempGoal => {
            if let Some(t) = ep.temp_goal.take() {
                reject(ep, &t, REJECT_RADIUS_CELLS, dev.square_rejection);
            }
        }
        Decision::ExploitTempGoal => {
            ep.confirmed = ep.temp_goal.take();
            ep.report.confirmed_at_step = Some(ep.step);
        }
    }
}

/// Stage 8. The mode's goal map, then the plan on the step's window: exploit and verify plan to
/// the object (dilated, through its obstacles), unstuck to the recovery goal, explore to the
/// frontier, the learned policy's long-term goal (asked again when stale; unreachable: the
/// frontier's) or a random reachable cell (renewed when stale, an RNG draw; the frontier
/// exhausted: a cell away from the visited ones). Ends the recovery once reached, unplannable
/// or overdue; marks a reached random goal stale.
#[expect(
    clippy::too_many_lines,
    reason = "stage 8: each mode's goal map and plan in turn, in one place until the goal-mapping policy gets its own file (issue 36, item 6)"
)]
pub(super) fn plan(parts: Parts, ep: &mut Episode, s: &mut StepState) -> Result<(), AgentError> {
    let cfg = parts.cfg;
    let spec = &cfg.planner;
    let size = ep.map.size;
    let (agent_cell, mode) = (s.agent_cell, s.mode);
    let LocalGrid {
        win,
        obstacles,
        passable,
        agent_l,
    } = &s.grid;
    let plan_to = |goal: &[usize], dilation: usize| -> Plan {
        planner::plan(win, size, passable, agent_cell, goal, dilation, None, spec).0
    };
    let plan_to_object = |goal: &[usize]| -> Plan {
        let d = spec.exploit_goal_dilation_cells;
        planner::plan(
            win,
            size,
            passable,
            agent_cell,
            goal,
            d,
            Some(obstacles),
            spec,
        )
        .0
    };
    let as_usize = |v: &[u32]| v.iter().map(|&k| k as usize).collect::<Vec<_>>();
    let plan = match mode {
        Mode::Exploit => plan_to_object(&as_usize(ep.confirmed.as_deref().unwrap_or(&[]))),
        Mode::Verify => plan_to_object(&as_usize(ep.temp_goal.as_deref().unwrap_or(&[]))),
        Mode::Recover => match ep.unstuck {
            Some((k, _)) => plan_to(&[k], spec.unstuck_goal_dilation_cells),
            None => Plan::NONE,
        },
        Mode::Explore => {
            let mut p = None;
            if cfg.explore == ExploreKind::Rl {
                let stale = ep
                    .rl_goal
                    .is_none_or(|(_, at)| ep.step >= at + cfg.random_goal_every_steps);
                if stale {
                    let policy = parts.explore.ok_or_else(|| {
                        AgentError("explore rl: the exploration policy is not loaded".into())
                    })?;
                    // Classification failed: the category the goal image was matched as is
                    // unknown, the policy is told the first.
                    let goal = match ep.goal_class {
                        GoalClass::Category(c) => c,
                        GoalClass::Any => Category::ALL[0],
                    };
                    let input = policy_input(&ep.map, s.pose, goal);
                    let action = policy
                        .goal(&input)
                        .map_err(|e| AgentError(format!("explore rl: {e}")))?;
                    ep.rl_goal = Some((input.goal_cell(action, size), ep.step));
                }
                // A goal asked this step may lie outside the step's window (from the next
                // step on, the window holds it): plan it on a window that does.
                let d = spec.explore_goal_dilation_cells;
                p = ep
                    .rl_goal
                    .map(|(k, _)| match win.local(size, k) {
                        Some(_) => plan_to(&[k], d),
                        None => planner::plan_around(&ep.map, agent_cell, &[k], d, spec).1,
                    })
                    .filter(|p| p.short_term_goal.is_some());
            }
            if cfg.explore == ExploreKind::Frontier
                || (cfg.explore == ExploreKind::Rl && p.is_none())
            {
                let f = planner::frontier(&ep.map, win, spec.frontier_erosion_cells);
                if !f.is_empty() {
                    p = Some(plan_to(&f, spec.explore_goal_dilation_cells));
                }
            }
            let frontier_failed = cfg.explore != ExploreKind::Random
                && p.as_ref().is_none_or(|p| p.short_term_goal.is_none());
            if cfg.explore == ExploreKind::Random || frontier_failed {
                let stale = ep
                    .random_goal
                    .is_none_or(|(_, at)| ep.step >= at + cfg.random_goal_every_steps);
                if stale {
                    let field = &march_grid(win.w, win.h, passable, &[(*agent_l, 0.0)], None);
                    // Frontier exhausted (every reachable frontier explored): cover the
                    // places not yet visited, which the frontier never looks back at.
                    let away = if frontier_failed {
                        spec.coverage_min_distance_cells
                    } else {
                        0
                    };
                    ep.random_goal = reachable_cell(&ep.map, win, field, away, &mut ep.rng)
                        .map(|k| (k, ep.step));
                }
                p = ep
                    .random_goal
                    .map(|(k, _)| plan_to(&[k], spec.explore_goal_dilation_cells));
            }
            p.unwrap_or(Plan::NONE)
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
    if mode == Mode::Explore
        && plan.at_goal
        && let Some((k, _)) = ep.rl_goal
        && cfg.explore == ExploreKind::Rl
    {
        ep.rl_goal = Some((k, 0));
    }
    s.plan = plan;
    Ok(())
}

/// Stage 9. Exploit stops at the goal, or early where the goal is near in a straight line but
/// far along the field (behind furniture); otherwise steer to the short-term goal. The
/// velocity action; and whether the next frame needs colour (the ground-truth backends want it
/// only for the matcher; `onnx` segments it).
pub(super) fn act(
    parts: Parts,
    ep: &mut Episode,
    obs: &Observations,
    s: &mut StepState,
) -> VelocityAction {
    let cfg = parts.cfg;
    let spec = &cfg.planner;
    let (size, cell_m) = (ep.map.size, ep.map.spec.cell_m);
    let plan = &s.plan;
    let mut stop = false;
    if s.mode == Mode::Exploit {
        let target = ep.confirmed.as_deref().unwrap_or(&[]);
        let euclid_m = nearest_m(target, s.agent_cell, size, cell_m)
            - spec.exploit_goal_dilation_cells as f32 * cell_m;
        let geo_m = plan.distance_at_agent_cells.map(|d| d * cell_m);
        stop = plan.at_goal
            || (euclid_m <= spec.early_stop_euclidean_m
                && geo_m.is_none_or(|g| g > spec.early_stop_ratio * euclid_m.max(cell_m)));
    }
    let (forward_m, turn_rad) = if stop {
        (0.0, 0.0)
    } else {
        ep.motion.steer(&ep.map, s.pose, plan.short_term_goal, spec)
    };
    if stop {
        s.mode = Mode::Exploit;
    }
    let action = ep.motion.act(
        s.pose,
        forward_m,
        turn_rad,
        stop,
        obs.camera_pitch_rad,
        spec,
    );
    let oracle = cfg.perception == PerceptionKind::Oracle;
    ep.want_rgb = !cfg.perception.reads_ground_truth()
        || (!oracle
            && parts.omega.is_none()
            && ep.confirmed.is_none()
            && (s.candidate.is_some() || ep.temp_goal.is_some()));
    action
}

/// The step's books: the four [`super::AgentCost`] buckets (planning: the step's wall clock
/// `total_s` less the other three), the stage clock, the trace, the report's step counts.
pub(super) fn record(ep: &mut Episode, s: &StepState, action: VelocityAction, total_s: f64) {
    let (perception_s, matching_s, mapping_s) = (s.perception_s, s.matching_s, s.mapping_s);
    let map_plan_ms = ((total_s - perception_s - matching_s) * 1e3) as f32;
    ep.map_plan_total_ms += map_plan_ms as f64;
    ep.cost.perception_secs += perception_s;
    ep.cost.matching_secs += matching_s;
    ep.cost.mapping_secs += mapping_s;
    ep.cost.planning_secs += total_s - perception_s - matching_s - mapping_s;
    ep.stages.add(&s.secs);
    ep.last_mode = Some(s.mode);
    ep.report.max_map_plan_ms = ep.report.max_map_plan_ms.max(map_plan_ms as f64);
    ep.report.trace.push(TraceStep {
        step: ep.step,
        x_m: s.pose.x_m,
        y_m: s.pose.y_m,
        yaw_rad: s.pose.yaw_rad,
        mode: s.mode,
        decision: s.decision,
        candidate_cells: s.candidate.as_ref().map_or(0, |c| c.len() as u32),
        candidate_d_m: s.cand_d.flatten().or(s.temp_d.flatten()),
        matches: s.matches,
        matcher_ran: s.matches.is_some(),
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::IeveAgent;
    use crate::config::EveDeviations;
    use crate::policy::{Agent, EpisodeStart};
    use ieve_scenes::Category;
    use ieve_sim::physics::EmbodimentSpec;
    use ieve_sim::render::{CameraPreset, CameraSpec, Frame};

    /// A small camera, so hand-made frames stay small (the release's hfov).
    fn camera() -> CameraSpec {
        CameraSpec {
            width_px: 40,
            height_px: 30,
            ..CameraPreset::IeveRelease.spec()
        }
    }

    /// Instance 1 is a chair, instance 2 a bed.
    const TABLE: [Option<Category>; 3] = [None, Some(Category::Chair), Some(Category::Bed)];

    /// An episode of `cfg` started on a goal image that shows a chair (no matcher: ω is never
    /// needed by these tests).
    fn episode(cfg: IeveConfig) -> Box<Episode> {
        let cam = camera();
        let n = (cam.width_px * cam.height_px) as usize;
        let goal = Frame {
            width: cam.width_px,
            height: cam.height_px,
            rgb: Some(vec![128; n * 3]),
            depth_m: vec![2.0; n],
            instance: vec![1; n],
            drawn_triangles: 0,
        };
        let mut agent = IeveAgent {
            config: cfg,
            matcher: None,
            omega: None,
            segmenter: None,
            explore: None,
            ep: None,
        };
        agent
            .reset(&EpisodeStart {
                episode_id: "0",
                scene_id: "test",
                goal_image: &goal,
                goal_hfov_deg: 79.0,
                camera: &cam,
                embodiment: &EmbodimentSpec::default(),
                max_steps: 100,
                category_table: Some(&TABLE),
                goal_object_id: Some(1),
                seed: 1,
            })
            .expect("reset");
        agent.ep.take().expect("an episode")
    }

    /// A frame at `(x, y)` (start frame) facing along x: depth `depth_m` everywhere, ids `id`
    /// in the columns `cols` and 0 elsewhere, no colour.
    fn frame_at(
        x_m: f32,
        y_m: f32,
        depth_m: f32,
        id: u32,
        cols: std::ops::Range<u32>,
    ) -> Observations {
        let cam = camera();
        let (w, h) = (cam.width_px, cam.height_px);
        let instance = (0..w * h)
            .map(|k| if cols.contains(&(k % w)) { id } else { 0 })
            .collect();
        Observations {
            width: w,
            height: h,
            rgb: None,
            depth_m: vec![depth_m; (w * h) as usize],
            instance: Some(instance),
            gps_m: [x_m, -y_m],
            compass_rad: 0.0,
            camera_pitch_rad: 0.0,
        }
    }

    fn gt(deviations: EveDeviations, switch: SwitchKind) -> IeveConfig {
        IeveConfig {
            perception: PerceptionKind::GtSemantic,
            switch,
            deviations,
            ..IeveConfig::default()
        }
    }

    #[test]
    fn recovery_ends_once_a_step_moved_5_cm_as_in_the_release() {
        let still = frame_at(0.0, 0.0, 3.0, 0, 0..0);
        for (dev, moved_m, recovering) in [
            (EveDeviations::default(), 0.06, false),
            (EveDeviations::default(), 0.03, true),
            (
                EveDeviations {
                    recover_until_goal: true,
                    ..EveDeviations::default()
                },
                0.06,
                true,
            ),
        ] {
            let cfg = gt(dev, SwitchKind::Eve);
            let mut ep = episode(cfg.clone());
            track_motion(&cfg, &mut ep, &still).unwrap();
            ep.motion.prev_pose = Some(Pose::default());
            ep.motion.last_forward_m = 0.0;
            ep.unstuck = Some((0, 0));
            let moved = frame_at(moved_m, 0.0, 3.0, 0, 0..0);
            let s = track_motion(&cfg, &mut ep, &moved).unwrap();
            assert_eq!(s.stuck, recovering, "{dev:?}, moved {moved_m} m");
            assert_eq!(
                ep.unstuck.is_some(),
                recovering,
                "{dev:?}, moved {moved_m} m"
            );
        }
    }

    #[test]
    fn the_releases_ee_is_never_stuck() {
        let still = frame_at(0.0, 0.0, 3.0, 0, 0..0);
        for (recovers, want) in [(false, false), (true, true)] {
            let dev = EveDeviations {
                ee_recovers_when_stuck: recovers,
                ..EveDeviations::default()
            };
            let cfg = gt(dev, SwitchKind::Ee);
            let mut ep = episode(cfg.clone());
            ep.motion.stuck = true;
            let s = track_motion(&cfg, &mut ep, &still).unwrap();
            assert_eq!(s.stuck, want, "ee_recovers_when_stuck {recovers}");
        }
    }

    #[test]
    fn a_candidates_first_frame_asks_for_its_colour() {
        let cfg = gt(EveDeviations::default(), SwitchKind::Eve);
        let mut ep = episode(cfg.clone());
        assert_eq!(ep.goal_class, GoalClass::Category(Category::Chair));
        // A bed in view: nothing to match.
        let bed = frame_at(0.0, 0.0, 3.0, 2, 10..20);
        assert!(!colour_needed_now(&cfg, false, &mut ep, &bed).unwrap());
        // A chair appears: this frame's colour is wanted, and its segmentation is kept.
        let chair = frame_at(0.0, 0.0, 3.0, 1, 10..20);
        assert!(colour_needed_now(&cfg, false, &mut ep, &chair).unwrap());
        let mut s = track_motion(&cfg, &mut ep, &chair).unwrap();
        perceive(&mut ep, &chair, &mut s).unwrap();
        assert!(
            ep.early_seg.is_none(),
            "perceive took the early segmentation"
        );
        assert!(s.seg.segments.iter().any(|x| x.category == Category::Chair));
        // Synthetic ω, or the rule before issue 34, never ask.
        assert!(!colour_needed_now(&cfg, true, &mut ep, &chair).unwrap());
        let before = gt(
            EveDeviations {
                colour_after_candidate: true,
                ..EveDeviations::default()
            },
            SwitchKind::Eve,
        );
        let mut ep = episode(before.clone());
        assert!(!colour_needed_now(&before, false, &mut ep, &chair).unwrap());
    }

    #[test]
    fn candidates_beyond_the_vision_range_have_cells_as_the_release_projects_them() {
        // A chair 8 m ahead: past the 5 m vision range, inside the release camera's depth.
        let far = frame_at(0.0, 0.0, 8.0, 1, 15..25);
        for (within, has_cells) in [(false, true), (true, false)] {
            let cfg = gt(
                EveDeviations {
                    candidates_within_vision_range: within,
                    ..EveDeviations::default()
                },
                SwitchKind::Eve,
            );
            let mut ep = episode(cfg.clone());
            let mut s = track_motion(&cfg, &mut ep, &far).unwrap();
            perceive(&mut ep, &far, &mut s).unwrap();
            update_map(&cfg, &mut ep, &far, &mut s);
            let chair = s
                .seg
                .segments
                .iter()
                .position(|x| x.category == Category::Chair)
                .expect("the chair is segmented");
            assert_eq!(!s.cells[chair].is_empty(), has_cells, "within {within}");
            if has_cells {
                let [x, _] = ep
                    .map
                    .centroid_m(s.cells[chair].iter().map(|&k| k as usize))
                    .unwrap();
                assert!(
                    (x - 8.0).abs() < 0.3,
                    "the chair's cells centre {x} m ahead"
                );
            }
            // The map itself stops at the vision range either way.
            let far_cells = (0..ep.map.size * ep.map.size)
                .filter(|&k| ep.map.explored[k] > 0.0)
                .filter_map(|k| ep.map.centroid_m([k]))
                .filter(|[x, _]| *x > 5.5)
                .count();
            assert_eq!(far_cells, 0, "within {within}");
        }
    }

    #[test]
    fn rejections_dilate_by_the_releases_disks() {
        let rejected = |square: bool, radius: i64| {
            let cfg = gt(EveDeviations::default(), SwitchKind::Eve);
            let mut ep = episode(cfg);
            let k = (ep.map.size * ep.map.size / 2 + ep.map.size / 2) as u32;
            reject(&mut ep, &[k], radius, square);
            (
                ep.rejected.iter().filter(|&&r| r).count(),
                ep.report.rejected_candidates,
            )
        };
        // disk(1) is a cross of 5 cells, disk(3) 29 cells, the earlier square 49.
        assert_eq!(rejected(false, REJECT_CLOSE_RADIUS_CELLS), (5, 1));
        assert_eq!(rejected(false, REJECT_RADIUS_CELLS), (29, 1));
        assert_eq!(rejected(true, REJECT_CLOSE_RADIUS_CELLS), (49, 1));
    }

    #[test]
    fn a_detection_with_no_projected_pixel_gets_the_releases_disk_at_its_depth_peak() {
        let cfg = gt(EveDeviations::default(), SwitchKind::Eve);
        let ep = episode(cfg);
        let cam = camera();
        let (w, h) = (cam.width_px, cam.height_px);
        // Depth 3.04 m in the box's right half, 6.0 m in its left: the peak is the larger part.
        let depth: Vec<f32> = (0..w * h)
            .map(|k| if k % w >= 24 { 3.04 } else { 6.0 })
            .collect();
        let cells = ep
            .map
            .fallback_cells(&cam, Pose::default(), &depth, [20, 10, 29, 19], 10);
        assert!(!cells.is_empty());
        let [x, y] = ep
            .map
            .centroid_m(cells.iter().map(|&k| k as usize))
            .unwrap();
        // The box centre's bearing: column 24.5, right of the centre (19.5), so y < 0.
        let bearing = ((19.5f32 - 24.5) / cam.focal_px()).atan();
        let (wx, wy) = (3.0 * bearing.cos(), 3.0 * bearing.sin());
        assert!(
            (x - wx).abs() < 0.06 && (y - wy).abs() < 0.06,
            "({x}, {y}) vs ({wx}, {wy})"
        );
        // About π·10² cells.
        assert!((280..=350).contains(&cells.len()), "{}", cells.len());
        // No depth in range: no cells.
        let none = vec![cam.depth_max_m; (w * h) as usize];
        assert!(
            ep.map
                .fallback_cells(&cam, Pose::default(), &none, [20, 10, 29, 19], 10)
                .is_empty()
        );
    }

    fn segment(category: Category, bbox_px: [u32; 4], area_px: u32) -> Segment {
        Segment {
            category,
            area_px,
            bbox_px,
            mean_depth_m: 2.0,
            is_goal: false,
            truth_id: None,
        }
    }

    fn chairs(rejected: &[bool]) -> CandidateRule<'_> {
        CandidateRule {
            oracle: false,
            goal_class: GoalClass::Category(Category::Chair),
            rejected,
            skip_rejected: false,
            by_area: false,
            goal_id: None,
        }
    }

    #[test]
    fn candidate_is_the_largest_goal_class_detection_that_reached_the_map() {
        let segments = [
            segment(Category::Chair, [0, 0, 9, 9], 100),
            // Larger, but of another class.
            segment(Category::Couch, [0, 0, 99, 99], 10_000),
            // Larger, but no map cells (too far, or no depth).
            segment(Category::Chair, [0, 0, 49, 49], 2_500),
            segment(Category::Chair, [0, 0, 19, 29], 50),
            // The same diagonal as the one before: the earlier segment wins.
            segment(Category::Chair, [0, 0, 29, 19], 600),
        ];
        let cells = vec![vec![1, 2], vec![3], vec![], vec![4, 5, 6], vec![7]];
        let rejected = vec![false; 10];
        let rule = chairs(&rejected);
        assert_eq!(
            select_candidate(&segments, &cells, &rule),
            Some((vec![4, 5, 6], false))
        );
        // By area, the last chair is larger.
        let by_area = CandidateRule {
            by_area: true,
            ..chairs(&rejected)
        };
        assert_eq!(
            select_candidate(&segments, &cells, &by_area),
            Some((vec![7], false))
        );
        // Any class: the couch.
        let any = CandidateRule {
            goal_class: GoalClass::Any,
            ..chairs(&rejected)
        };
        assert_eq!(
            select_candidate(&segments, &cells, &any),
            Some((vec![3], false))
        );
        // No chair on the map: none.
        let tvs = CandidateRule {
            goal_class: GoalClass::Category(Category::Tv),
            ..chairs(&rejected)
        };
        assert_eq!(select_candidate(&segments, &cells, &tvs), None);
    }

    #[test]
    fn oracle_takes_only_the_goal_instance_and_goal_id_marks_it() {
        let mut segments = [
            segment(Category::Chair, [0, 0, 49, 49], 2_500),
            segment(Category::Chair, [0, 0, 9, 9], 100),
        ];
        segments[0].truth_id = Some(7);
        segments[1].truth_id = Some(9);
        segments[1].is_goal = true;
        let cells = vec![vec![1], vec![2]];
        let rejected = vec![false; 4];
        let oracle = CandidateRule {
            oracle: true,
            goal_class: GoalClass::Category(Category::Tv),
            ..chairs(&rejected)
        };
        assert_eq!(
            select_candidate(&segments, &cells, &oracle),
            Some((vec![2], false))
        );
        let marked = CandidateRule {
            goal_id: Some(7),
            ..chairs(&rejected)
        };
        assert_eq!(
            select_candidate(&segments, &cells, &marked),
            Some((vec![1], true))
        );
    }

    #[test]
    fn mostly_rejected_detections_are_passed_over_only_when_asked() {
        let segments = [
            segment(Category::Chair, [0, 0, 49, 49], 2_500),
            segment(Category::Chair, [0, 0, 9, 9], 100),
        ];
        let cells = vec![vec![0, 1, 2], vec![5]];
        let mut rejected = vec![false; 6];
        rejected[0] = true;
        let skip = CandidateRule {
            skip_rejected: true,
            ..chairs(&rejected)
        };
        // One of three cells rejected: still a candidate.
        assert_eq!(
            select_candidate(&segments, &cells, &skip).map(|c| c.0),
            Some(vec![0, 1, 2])
        );
        rejected[1] = true;
        let skip = CandidateRule {
            skip_rejected: true,
            ..chairs(&rejected)
        };
        assert_eq!(
            select_candidate(&segments, &cells, &skip).map(|c| c.0),
            Some(vec![5])
        );
        // Without the deviation the rejected cells do not matter here.
        assert_eq!(
            select_candidate(&segments, &cells, &chairs(&rejected)).map(|c| c.0),
            Some(vec![0, 1, 2])
        );
    }

    const N: usize = 30;
    const CELL_M: f32 = 0.05;

    fn at(x: usize, y: usize) -> usize {
        y * N + x
    }

    /// An open N×N map seen whole, the agent at (5, 15), with walls on column 12 at `wall` rows
    /// (obstacles, not passable).
    fn grid(wall: impl Iterator<Item = usize>) -> LocalGrid {
        let mut passable = vec![true; N * N];
        let mut obstacles = vec![false; N * N];
        for y in wall {
            passable[at(12, y)] = false;
            obstacles[at(12, y)] = true;
        }
        LocalGrid {
            win: Window {
                x0: 0,
                y0: 0,
                w: N,
                h: N,
            },
            obstacles,
            passable,
            agent_l: at(5, 15),
        }
    }

    fn d_of(grid: &LocalGrid, cells: &[u32], reach: Reach) -> Option<Option<f32>> {
        distances(grid, N, at(5, 15), Some(cells), None, false, reach, CELL_M).0
    }

    #[test]
    fn distance_reads_the_field_near_the_object() {
        let open = grid(0..0);
        let target = [at(20, 15) as u32];
        // The disk of radius 2 around the object is 13 cells away along the row.
        let d = d_of(&open, &target, Reach::Disk(2)).unwrap().unwrap();
        assert!((d - 13.0 * CELL_M).abs() < 1e-4, "{d}");
        // The hop reaches the object itself: 15 cells.
        let d = d_of(&open, &target, Reach::Hop(2)).unwrap().unwrap();
        assert!((d - 15.0 * CELL_M).abs() < 1e-4, "{d}");
        // No object: no d.
        let none = distances(
            &open,
            N,
            at(5, 15),
            None,
            None,
            false,
            Reach::Disk(2),
            CELL_M,
        );
        assert_eq!(none, (None, None));
    }

    #[test]
    fn distance_around_a_wall_is_longer_and_a_long_detour_is_implausible() {
        let target = [at(20, 15) as u32];
        // Wall rows 8..22: a detour of about 20 cells, under twice the 15 straight.
        let short_wall = grid(8..22);
        let d = d_of(&short_wall, &target, Reach::Disk(2)).unwrap().unwrap();
        assert!(d > 14.0 * CELL_M && d < 30.0 * CELL_M, "{d}");
        // Open only at row 0: over twice the straight line, implausible.
        let long_wall = grid(1..N);
        assert_eq!(d_of(&long_wall, &target, Reach::Disk(2)), Some(None));
        // Closed: unreachable.
        let closed = grid(0..N);
        assert_eq!(d_of(&closed, &target, Reach::Disk(2)), Some(None));
    }

    /// The defect behind `eve-val1000`'s verify/recover loop (val-000, episode 0): an object
    /// against a wall, seen from the wall's other side. d read the field from the agent on the
    /// object's dilated disk, which leaks through the wall, and called it reachable; the plan
    /// starts only from dilated cells in sight of the object, all behind the wall, and found
    /// no way. So the agent kept verifying, turned in place three times, was stuck, recovered,
    /// and verified again: 161 times in one episode. Now d is measured to the plan's own
    /// sources, and the two agree.
    #[test]
    fn an_object_behind_a_wall_is_unreachable_to_the_switch_as_to_the_plan() {
        let spec = planner::PlannerSpec::default();
        let dilation = spec.exploit_goal_dilation_cells;
        let target = [at(13, 15) as u32];
        let goal = [at(13, 15)];
        let plan_d = |g: &LocalGrid| {
            planner::plan(
                &g.win,
                N,
                &g.passable,
                at(5, 15),
                &goal,
                dilation,
                Some(&g.obstacles),
                &spec,
            )
            .0
            .distance_at_agent_cells
        };
        // A wall along the whole column: the disk of radius 10 reaches the agent's side, 6
        // cells away, but nothing of it there is in sight of the object.
        let closed = grid(0..N);
        for reach in [Reach::Disk(dilation), Reach::Hop(dilation)] {
            assert_eq!(d_of(&closed, &target, reach), Some(None), "{reach:?}");
        }
        assert_eq!(plan_d(&closed), None);
        // A door at rows 0..3: both reach the object, around the wall (the detour is
        // implausible for the switch, over twice the 8 cells straight, but not unreachable).
        let door = grid(3..N);
        let (geo, _) = planner::distance_to_cells(
            &march_grid(N, N, &door.passable, &[(door.agent_l, 0.0)], None),
            &door.win,
            N,
            &door.passable,
            at(5, 15),
            &target,
            Reach::Disk(dilation),
            Some(&door.obstacles),
            CELL_M,
        );
        let (geo, plan) = (geo.unwrap() / CELL_M, plan_d(&door).unwrap());
        assert!(
            (geo - plan).abs() < 0.1 * plan,
            "d {geo} cells, plan {plan} cells"
        );
        assert_eq!(d_of(&door, &target, Reach::Disk(dilation)), Some(None));
    }

    /// Over walls with a door at every height or none, and objects on either side and in the
    /// wall's shadow, d is finite exactly when the plan to the object reaches the agent.
    #[test]
    fn d_is_reachable_exactly_when_the_plan_is() {
        let spec = planner::PlannerSpec::default();
        let dilation = spec.exploit_goal_dilation_cells;
        let mut checked = 0;
        for door in (0..N).step_by(4).chain([N]) {
            let g = grid((0..N).filter(|&y| !(door..door + 2).contains(&y)));
            for (x, y) in [(13, 15), (14, 2), (20, 27), (11, 15), (25, 15), (13, 28)] {
                let field = march_grid(N, N, &g.passable, &[(g.agent_l, 0.0)], None);
                for reach in [Reach::Disk(dilation), Reach::Hop(dilation)] {
                    let (geo, _) = planner::distance_to_cells(
                        &field,
                        &g.win,
                        N,
                        &g.passable,
                        at(5, 15),
                        &[at(x, y) as u32],
                        reach,
                        Some(&g.obstacles),
                        CELL_M,
                    );
                    let (p, _) = planner::plan(
                        &g.win,
                        N,
                        &g.passable,
                        at(5, 15),
                        &[at(x, y)],
                        dilation,
                        Some(&g.obstacles),
                        &spec,
                    );
                    assert_eq!(
                        geo.is_some(),
                        p.distance_at_agent_cells.is_some(),
                        "door at {door}, object at ({x}, {y}), {reach:?}"
                    );
                    checked += 1;
                }
            }
        }
        assert_eq!(checked, 9 * 6 * 2);
    }

    #[test]
    fn with_keep_temp_the_candidate_takes_the_temporary_goals_distance() {
        let open = grid(0..0);
        let candidate = [at(20, 15) as u32];
        let temp = [at(5, 25) as u32];
        let d = |keep| {
            distances(
                &open,
                N,
                at(5, 15),
                Some(&candidate),
                Some(&temp),
                keep,
                Reach::Disk(2),
                CELL_M,
            )
        };
        let (cand, temp_d) = d(false);
        let (cand, temp_d) = (cand.unwrap().unwrap(), temp_d.unwrap().unwrap());
        assert!((cand - 13.0 * CELL_M).abs() < 1e-4, "{cand}");
        assert!((temp_d - 8.0 * CELL_M).abs() < 1e-4, "{temp_d}");
        assert_eq!(d(true), (Some(Some(temp_d)), Some(Some(temp_d))));
    }

    #[test]
    fn switch_input_needs_omega_and_for_the_oracle_a_reachable_goal() {
        let mut s = StepState::new(Pose::default(), 0, false);
        s.candidate = Some(vec![1]);
        s.cand_d = Some(None);
        // No ω (no colour yet): no evidence about the candidate.
        assert_eq!(switch_input(false, false, false, &s).candidate, None);
        s.matches = Some(40.0);
        let input = switch_input(false, false, true, &s);
        assert_eq!(
            input.candidate,
            Some(CandidateEvidence {
                d_m: None,
                matches: 40.0
            })
        );
        assert_eq!(
            input.temp_goal,
            Some(TempGoalEvidence {
                d_m: None,
                matches: Some(40.0)
            })
        );
        // The oracle's ω is infinite, but an unreachable goal is undecidable.
        assert_eq!(switch_input(true, false, false, &s).candidate, None);
        s.cand_d = Some(Some(1.5));
        assert_eq!(
            switch_input(true, false, false, &s).candidate,
            Some(CandidateEvidence {
                d_m: Some(1.5),
                matches: f32::INFINITY
            })
        );
    }
}
