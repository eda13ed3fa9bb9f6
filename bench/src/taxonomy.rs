//! Why an episode failed (issue 14 §1): the agent's decisions, resolved by the harness against
//! the ground truth it alone has, and one decisive [`Outcome`] per episode.
//!
//! The agent reports, per step, what it decided about which object (a
//! [`StepDecision`]: its target as a start-frame centroid of map cells); the [`Tracer`]
//! resolves the target to the goal-category instance whose footprint is nearest, counts the
//! ground-truth pixels of the goal and of that instance in view, and keeps one [`TraceEvent`]
//! per decision that starts, rejects or confirms something. [`classify`] is a pure function of
//! the episode's result and that trace.

use std::collections::BTreeMap;

use glam::{Vec2, Vec3};
use ieve_agent::switch::{Decision, StepDecision};
use ieve_scenes::annotation::Obb;
use ieve_sim::metrics::EpisodeResult;
use ieve_sim::physics::RobotState;
use serde::{Deserialize, Serialize};

/// Pixels of an instance that count as "in view" (0.13 % of the 480 × 640 frame: a chair
/// about 9 m away).
pub const SEEN_MIN_PX: u32 = 400;
/// "Close" decisions are those made within the release's decide distance (150 cm).
pub const CLOSE_M: f32 = 1.5;
/// A target farther than this from every goal-category footprint is no instance of it.
pub const TARGET_MAX_M: f32 = 1.0;

/// One decision about an object, resolved by the harness.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TraceEvent {
    pub step: u32,
    pub decision: Decision,
    /// d of the object, metres, as the agent measured it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub d_m: Option<f32>,
    /// ω this step, as the agent measured it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub matches: Option<f32>,
    /// The goal-category instance the object is (`None`: no such instance within
    /// [`TARGET_MAX_M`] of the agent's target).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub target_id: Option<u32>,
    pub target_is_goal: bool,
    /// Ground-truth pixels in view this step: of the target instance, of the goal, and of all
    /// goal-category instances.
    pub target_px: u32,
    pub goal_px: u32,
    pub category_px: u32,
}

/// An episode's decisions and what it saw.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DecisionTrace {
    /// Decisions that start verifying an object, reject one or confirm one, in step order
    /// (repeated steps of one verification are one event).
    pub events: Vec<TraceEvent>,
    /// Steps with at least [`SEEN_MIN_PX`] of the goal in view, and the first of them.
    pub goal_seen_steps: u32,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub first_goal_seen_step: Option<u32>,
}

/// The decisive event of an episode (closed set; [`Outcome::ALL`] is the table's order).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Outcome {
    /// Stopped within 0.1 m of a view point (strict success).
    Success,
    /// Stopped 0.1–1 m from a view point (Success@1m only).
    StoppedWithin1m,
    /// Confirmed the goal, stopped more than 1 m from every view point.
    ConfirmedGoalStoppedFar,
    /// Confirmed the goal, ran out of steps before stopping.
    ConfirmedGoalOutOfSteps,
    /// Confirmed a look-alike at d ≥ [`CLOSE_M`] (or d unknown) with it in view.
    ConfirmedLookAlikeFarInView,
    /// … far, the look-alike not in view (a temporary goal confirmed on the room's matches).
    ConfirmedLookAlikeFarNotInView,
    /// … at d < [`CLOSE_M`], in view.
    ConfirmedLookAlikeCloseInView,
    /// … close, not in view.
    ConfirmedLookAlikeCloseNotInView,
    /// Confirmed cells on no goal-category instance (a misdetection, or a target off every
    /// footprint).
    ConfirmedNoInstance,
    /// Rejected the goal at d ≥ [`CLOSE_M`] or unreachable, never confirmed anything.
    RejectedGoalFar,
    /// Rejected the goal at d < [`CLOSE_M`], never confirmed anything.
    RejectedGoalClose,
    /// Was verifying the goal when the steps ran out.
    VerifyingGoalOutOfSteps,
    /// The goal was in view but no decision was ever about it.
    SawGoalNeverVerified,
    /// The goal was never in view.
    NeverSawGoal,
    /// The episode did not run.
    Errored,
}

impl Outcome {
    pub const ALL: [Outcome; 15] = [
        Outcome::Success,
        Outcome::StoppedWithin1m,
        Outcome::ConfirmedGoalStoppedFar,
        Outcome::ConfirmedGoalOutOfSteps,
        Outcome::ConfirmedLookAlikeFarInView,
        Outcome::ConfirmedLookAlikeFarNotInView,
        Outcome::ConfirmedLookAlikeCloseInView,
        Outcome::ConfirmedLookAlikeCloseNotInView,
        Outcome::ConfirmedNoInstance,
        Outcome::RejectedGoalFar,
        Outcome::RejectedGoalClose,
        Outcome::VerifyingGoalOutOfSteps,
        Outcome::SawGoalNeverVerified,
        Outcome::NeverSawGoal,
        Outcome::Errored,
    ];

    /// The row label in `report.md`.
    pub fn label(self) -> &'static str {
        match self {
            Outcome::Success => "success (≤ 0.1 m)",
            Outcome::StoppedWithin1m => "stopped 0.1–1 m from a view point",
            Outcome::ConfirmedGoalStoppedFar => "confirmed the goal, stopped > 1 m away",
            Outcome::ConfirmedGoalOutOfSteps => "confirmed the goal, ran out of steps",
            Outcome::ConfirmedLookAlikeFarInView => "confirmed a look-alike, far, in view",
            Outcome::ConfirmedLookAlikeFarNotInView => "confirmed a look-alike, far, not in view",
            Outcome::ConfirmedLookAlikeCloseInView => "confirmed a look-alike, close, in view",
            Outcome::ConfirmedLookAlikeCloseNotInView => {
                "confirmed a look-alike, close, not in view"
            }
            Outcome::ConfirmedNoInstance => "confirmed no instance of the category",
            Outcome::RejectedGoalFar => "rejected the goal, far or unreachable",
            Outcome::RejectedGoalClose => "rejected the goal, close",
            Outcome::VerifyingGoalOutOfSteps => "verifying the goal, ran out of steps",
            Outcome::SawGoalNeverVerified => "saw the goal, never verified it",
            Outcome::NeverSawGoal => "never saw the goal",
            Outcome::Errored => "errored",
        }
    }
}

fn is_confirm(d: Decision) -> bool {
    matches!(d, Decision::ExploitCandidate | Decision::ExploitTempGoal)
}

fn is_reject(d: Decision) -> bool {
    matches!(
        d,
        Decision::RejectUnreachable | Decision::RejectClose | Decision::RejectTempGoal
    )
}

fn is_close(e: &TraceEvent) -> bool {
    e.d_m.is_some_and(|d| d < CLOSE_M)
}

/// The decisive event of an episode, from its result and trace. A success is a success
/// whatever was decided; otherwise the confirmation (sticky, so at most one) decides, then a
/// rejection of the goal, then a verification of it under way, then whether the goal was seen.
pub fn classify(result: &EpisodeResult, trace: &DecisionTrace) -> Outcome {
    if result.error.is_some() {
        return Outcome::Errored;
    }
    if result.success > 0.0 {
        return Outcome::Success;
    }
    if result.success_1m > 0.0 {
        return Outcome::StoppedWithin1m;
    }
    if let Some(c) = trace.events.iter().find(|e| is_confirm(e.decision)) {
        return match (c.target_is_goal, c.target_id, is_close(c), c.target_px > 0) {
            (true, _, _, _) if result.stopped => Outcome::ConfirmedGoalStoppedFar,
            (true, _, _, _) => Outcome::ConfirmedGoalOutOfSteps,
            (false, None, _, _) => Outcome::ConfirmedNoInstance,
            (false, Some(_), false, true) => Outcome::ConfirmedLookAlikeFarInView,
            (false, Some(_), false, false) => Outcome::ConfirmedLookAlikeFarNotInView,
            (false, Some(_), true, true) => Outcome::ConfirmedLookAlikeCloseInView,
            (false, Some(_), true, false) => Outcome::ConfirmedLookAlikeCloseNotInView,
        };
    }
    if let Some(r) = trace
        .events
        .iter()
        .find(|e| is_reject(e.decision) && e.target_is_goal)
    {
        return if is_close(r) {
            Outcome::RejectedGoalClose
        } else {
            Outcome::RejectedGoalFar
        };
    }
    if let Some(last) = trace.events.last()
        && last.target_is_goal
        && matches!(
            last.decision,
            Decision::VerifyCandidate | Decision::KeepVerifying
        )
    {
        return Outcome::VerifyingGoalOutOfSteps;
    }
    if trace.goal_seen_steps > 0 {
        Outcome::SawGoalNeverVerified
    } else {
        Outcome::NeverSawGoal
    }
}

/// Count of each outcome over `outcomes`, in [`Outcome::ALL`] order, zeros left out.
pub fn tally(outcomes: impl IntoIterator<Item = Outcome>) -> BTreeMap<Outcome, usize> {
    let mut t = BTreeMap::new();
    for o in outcomes {
        *t.entry(o).or_insert(0) += 1;
    }
    t
}

/// What the harness knows of an episode's goal: the instances of its category.
pub struct Truth {
    goal_id: u32,
    /// (id, footprint) of every goal-category instance, the goal included.
    instances: Vec<(u32, Obb)>,
    /// Index by instance id: 0 not of the category, 1 + position in `instances` otherwise.
    slot: Vec<u32>,
}

impl Truth {
    /// `instances`: (id, box) of every instance of the goal's category, the goal's included.
    pub fn new(goal_id: u32, instances: Vec<(u32, Obb)>) -> Truth {
        let max = instances.iter().map(|(id, _)| *id).max().unwrap_or(0) as usize;
        let mut slot = vec![0; max + 1];
        for (i, (id, _)) in instances.iter().enumerate() {
            slot[*id as usize] = i as u32 + 1;
        }
        Truth {
            goal_id,
            instances,
            slot,
        }
    }

    /// The instance whose footprint (x/z) is nearest the world point `p`, within
    /// [`TARGET_MAX_M`].
    fn resolve(&self, p: Vec3) -> Option<u32> {
        self.instances
            .iter()
            .map(|(id, obb)| (footprint_distance_m(obb, p), *id))
            .filter(|(d, _)| *d <= TARGET_MAX_M)
            .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
            .map(|(_, id)| id)
    }
}

/// Distance on the floor (x/z) from `p` to the box's footprint, metres (0 inside).
fn footprint_distance_m(obb: &Obb, p: Vec3) -> f32 {
    let local = obb.rotation.inverse() * (p - obb.center);
    let out = Vec2::new(
        (local.x.abs() - obb.half_extents.x).max(0.0),
        (local.z.abs() - obb.half_extents.z).max(0.0),
    );
    out.length()
}

/// Builds an episode's [`DecisionTrace`] step by step (the harness side of the taxonomy).
pub struct Tracer {
    truth: Truth,
    start: Option<RobotState>,
    /// Pixels per slot of [`Truth::instances`] in the current view.
    px: Vec<u32>,
    step: u32,
    trace: DecisionTrace,
    last: Option<(Decision, Option<u32>)>,
}

impl Tracer {
    pub fn new(truth: Truth) -> Tracer {
        let n = truth.instances.len();
        Tracer {
            truth,
            start: None,
            px: vec![0; n],
            step: 0,
            trace: DecisionTrace::default(),
            last: None,
        }
    }

    /// Before the agent acts on an observation: the robot's start (first call) and the
    /// ground-truth instance ids in view.
    pub fn observe(&mut self, start: RobotState, instance_ids: &[u32]) {
        self.start.get_or_insert(start);
        self.px.iter_mut().for_each(|p| *p = 0);
        for &id in instance_ids {
            if let Some(&s) = self.truth.slot.get(id as usize)
                && s > 0
            {
                self.px[s as usize - 1] += 1;
            }
        }
        let goal_px = self.px_of(Some(self.truth.goal_id));
        if goal_px >= SEEN_MIN_PX {
            self.trace.goal_seen_steps += 1;
            self.trace.first_goal_seen_step.get_or_insert(self.step);
        }
    }

    fn px_of(&self, id: Option<u32>) -> u32 {
        id.and_then(|id| self.truth.slot.get(id as usize))
            .filter(|&&s| s > 0)
            .map_or(0, |&s| self.px[s as usize - 1])
    }

    /// After the agent acted: what it decided (agents without decisions report `None`).
    pub fn decided(&mut self, d: Option<StepDecision>) {
        let step = self.step;
        self.step += 1;
        let Some(d) = d else { return };
        let relevant = d.decision == Decision::VerifyCandidate
            || d.decision == Decision::KeepVerifying
            || is_confirm(d.decision)
            || is_reject(d.decision);
        if !relevant {
            self.last = None;
            return;
        }
        let target_id = match (d.target_xy_m, self.start) {
            (Some([x, y]), Some(s)) => {
                // Start frame: x forward, y left (GPS's right is −y).
                let fwd = s.forward();
                let right = Vec3::new(-fwd.z, 0.0, fwd.x);
                self.truth.resolve(s.position + fwd * x - right * y)
            }
            _ => None,
        };
        // One verification is one event: a verifying step on the same object extends it.
        let verifying = matches!(
            d.decision,
            Decision::VerifyCandidate | Decision::KeepVerifying
        );
        if verifying
            && self
                .last
                .is_some_and(|(_, id)| id == target_id && id.is_some())
        {
            return;
        }
        self.last = verifying.then_some((d.decision, target_id));
        self.trace.events.push(TraceEvent {
            step,
            decision: d.decision,
            d_m: d.d_m.map(round_cm),
            matches: d.matches,
            target_id,
            target_is_goal: target_id == Some(self.truth.goal_id),
            target_px: self.px_of(target_id),
            goal_px: self.px_of(Some(self.truth.goal_id)),
            category_px: self.px.iter().sum(),
        });
    }

    pub fn finish(self) -> DecisionTrace {
        self.trace
    }
}

fn round_cm(x: f32) -> f32 {
    (x * 100.0).round() / 100.0
}

#[cfg(test)]
mod tests {
    use super::*;

    fn result(success: f32, success_1m: f32, stopped: bool) -> EpisodeResult {
        let mut r = EpisodeResult::errored("e", "s", "x");
        r.error = None;
        r.success = success;
        r.success_1m = success_1m;
        r.stopped = stopped;
        r
    }

    fn event(step: u32, decision: Decision, d_m: f32, target: Option<u32>, px: u32) -> TraceEvent {
        TraceEvent {
            step,
            decision,
            d_m: Some(d_m),
            matches: Some(50.0),
            target_id: target,
            target_is_goal: target == Some(7),
            target_px: px,
            goal_px: 0,
            category_px: px,
        }
    }

    fn trace(events: Vec<TraceEvent>, seen: u32) -> DecisionTrace {
        DecisionTrace {
            events,
            goal_seen_steps: seen,
            first_goal_seen_step: (seen > 0).then_some(3),
        }
    }

    #[test]
    #[expect(
        clippy::too_many_lines,
        reason = "one table test over the hand-made traces of every decisive event"
    )]
    fn hand_made_traces_get_their_decisive_event() {
        use Decision::*;
        let fail = result(0.0, 0.0, true);
        let running = result(0.0, 0.0, false);
        let cases = [
            (result(1.0, 1.0, true), trace(vec![], 0), Outcome::Success),
            (
                result(0.0, 1.0, true),
                trace(vec![event(5, ExploitCandidate, 3.0, Some(7), 900)], 4),
                Outcome::StoppedWithin1m,
            ),
            (
                fail.clone(),
                trace(vec![event(5, ExploitCandidate, 3.0, Some(7), 900)], 4),
                Outcome::ConfirmedGoalStoppedFar,
            ),
            (
                running.clone(),
                trace(vec![event(5, ExploitTempGoal, 0.8, Some(7), 0)], 4),
                Outcome::ConfirmedGoalOutOfSteps,
            ),
            (
                fail.clone(),
                trace(vec![event(5, ExploitCandidate, 4.0, Some(3), 2000)], 4),
                Outcome::ConfirmedLookAlikeFarInView,
            ),
            (
                fail.clone(),
                trace(
                    vec![
                        event(2, VerifyCandidate, 4.0, Some(3), 800),
                        event(9, ExploitTempGoal, 0.9, Some(3), 0),
                    ],
                    0,
                ),
                Outcome::ConfirmedLookAlikeCloseNotInView,
            ),
            (
                fail.clone(),
                trace(vec![event(5, ExploitCandidate, 1.0, Some(3), 500)], 0),
                Outcome::ConfirmedLookAlikeCloseInView,
            ),
            (
                fail.clone(),
                trace(vec![event(5, ExploitTempGoal, 2.0, Some(3), 0)], 0),
                Outcome::ConfirmedLookAlikeFarNotInView,
            ),
            (
                fail.clone(),
                trace(vec![event(5, ExploitCandidate, 2.0, None, 0)], 0),
                Outcome::ConfirmedNoInstance,
            ),
            // A rejection of the goal decides only when nothing was confirmed.
            (
                running.clone(),
                trace(
                    vec![
                        event(2, RejectClose, 1.2, Some(7), 900),
                        event(9, ExploitCandidate, 3.0, Some(3), 900),
                    ],
                    5,
                ),
                Outcome::ConfirmedLookAlikeFarInView,
            ),
            (
                running.clone(),
                trace(vec![event(2, RejectClose, 1.2, Some(7), 900)], 5),
                Outcome::RejectedGoalClose,
            ),
            (
                running.clone(),
                trace(
                    vec![TraceEvent {
                        d_m: None,
                        ..event(2, RejectUnreachable, 0.0, Some(7), 900)
                    }],
                    5,
                ),
                Outcome::RejectedGoalFar,
            ),
            (
                running.clone(),
                trace(
                    vec![
                        event(2, RejectClose, 1.0, Some(3), 900),
                        event(6, VerifyCandidate, 3.0, Some(7), 900),
                    ],
                    5,
                ),
                Outcome::VerifyingGoalOutOfSteps,
            ),
            (
                running.clone(),
                trace(vec![event(2, RejectClose, 1.0, Some(3), 900)], 5),
                Outcome::SawGoalNeverVerified,
            ),
            (running.clone(), trace(vec![], 0), Outcome::NeverSawGoal),
            (
                EpisodeResult::errored("e", "s", "boom"),
                trace(vec![], 0),
                Outcome::Errored,
            ),
        ];
        for (i, (r, t, want)) in cases.iter().enumerate() {
            assert_eq!(classify(r, t), *want, "case {i}");
        }
    }

    fn chair(x: f32, z: f32) -> Obb {
        Obb {
            center: Vec3::new(x, 0.4, z),
            half_extents: Vec3::new(0.3, 0.4, 0.3),
            rotation: glam::Quat::IDENTITY,
        }
    }

    #[test]
    fn tracer_resolves_targets_in_the_start_frame_and_merges_one_verification() {
        // Start at the origin facing −z (yaw 0): x forward = −z, y left = −x.
        let start = RobotState {
            position: Vec3::ZERO,
            yaw_rad: 0.0,
            pitch_rad: 0.0,
        };
        let truth = Truth::new(7, vec![(7, chair(0.0, -4.0)), (3, chair(-2.0, -1.0))]);
        let mut t = Tracer::new(truth);
        let ids: Vec<u32> = [vec![7; 500], vec![3; 100], vec![1; 50]].concat();
        let decide = |decision, xy: [f32; 2]| {
            Some(StepDecision {
                decision,
                target_xy_m: Some(xy),
                d_m: Some(2.0),
                matches: Some(10.0),
            })
        };
        for _ in 0..3 {
            t.observe(start, &ids);
            t.decided(decide(Decision::VerifyCandidate, [1.0, 2.0])); // world (−2, −1): #3
        }
        t.observe(start, &ids);
        t.decided(decide(Decision::ExploitCandidate, [4.0, 0.0])); // world (0, −4): the goal
        t.observe(start, &[]);
        t.decided(decide(Decision::ExploitConfirmed, [4.0, 0.0]));
        let trace = t.finish();
        assert_eq!(trace.goal_seen_steps, 4);
        assert_eq!(trace.first_goal_seen_step, Some(0));
        let got: Vec<(u32, Decision, Option<u32>, u32, u32)> = trace
            .events
            .iter()
            .map(|e| (e.step, e.decision, e.target_id, e.target_px, e.category_px))
            .collect();
        assert_eq!(
            got,
            vec![
                (0, Decision::VerifyCandidate, Some(3), 100, 600),
                (3, Decision::ExploitCandidate, Some(7), 500, 600),
            ]
        );
        assert!(trace.events[1].target_is_goal);
    }

    #[test]
    fn a_target_off_every_footprint_is_no_instance() {
        let truth = Truth::new(7, vec![(7, chair(0.0, -4.0))]);
        assert_eq!(truth.resolve(Vec3::new(0.0, 0.0, -5.2)), Some(7));
        assert_eq!(truth.resolve(Vec3::new(0.0, 0.0, -5.4)), None);
    }
}
