//! Instance ImageGoal Navigation measures, as habitat-lab defines them.
//!
//! Dependencies are explicit arguments, never hidden state: distance to goal ([`GoalDistance`])
//! feeds [`success`], which feeds [`spl`]; [`soft_spl`] takes the distance directly.
//!
//! - DistanceToGoal: geodesic distance from the agent to the nearest view point of the goal.
//! - Success: stop called and DistanceToGoal < `success_distance_m` (challenge: 0.1 m);
//!   Success@1m is the same with `lenient_success_distance_m` (the IEVE release's 1.0 m).
//! - SPL = S · d0 / max(d0, p), SoftSPL = max(0, 1 − d/d0) · d0 / max(d0, p), where d0 is the
//!   distance to goal at reset and p the sum of straight-line distances between successive agent
//!   positions.
//!
//! Edge cases, which habitat leaves to a division by zero: with d0 = 0 the path efficiency
//! d0 / max(d0, p) is 1 if the agent did not move (p = 0) and 0 otherwise, and SoftSPL's
//! progress is 1 if d = 0 and 0 otherwise. A non-finite or negative d0 gives SPL = SoftSPL = 0.
//!
//! [`EpisodeMetrics`] accumulates one episode step by step into an [`EpisodeResult`];
//! [`Summary`] averages results.

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::episode::Goal;

/// Distance from a point to the goal, metres; `None` if the goal is unreachable from there.
///
/// The navigation grid's geodesic distance field implements this; [`EuclideanToPoints`] is the
/// straight-line stand-in.
pub trait GoalDistance {
    /// Distance from `p` (agent feet, metres) to the goal, metres.
    fn distance_m(&self, p: Vec3) -> Option<f32>;
}

impl<T: GoalDistance + ?Sized> GoalDistance for &T {
    fn distance_m(&self, p: Vec3) -> Option<f32> {
        (**self).distance_m(p)
    }
}

/// Straight-line distance to the nearest of a set of points (e.g. a goal's view points).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EuclideanToPoints {
    /// The goal points, metres.
    pub points: Vec<Vec3>,
}

impl EuclideanToPoints {
    /// Distance to the nearest of `points`.
    pub fn new(points: impl IntoIterator<Item = Vec3>) -> Self {
        EuclideanToPoints {
            points: points.into_iter().collect(),
        }
    }

    /// Distance to the nearest view point of `goal`.
    pub fn from_view_points(goal: &Goal) -> Self {
        Self::new(goal.view_point_positions())
    }
}

impl GoalDistance for EuclideanToPoints {
    /// `None` without points.
    fn distance_m(&self, p: Vec3) -> Option<f32> {
        self.points
            .iter()
            .map(|q| q.distance(p))
            .min_by(f32::total_cmp)
    }
}

/// DistanceToGoal at `p`: the goal's distance, `f32::INFINITY` where it is unreachable (so that
/// it fails [`success`] and zeroes [`soft_spl`]).
pub fn distance_to_goal(goal: &impl GoalDistance, p: Vec3) -> f32 {
    goal.distance_m(p).unwrap_or(f32::INFINITY)
}

/// Success, 1.0 or 0.0: `stopped` and `distance_m < success_distance_m` (strictly; NaN fails).
pub fn success(stopped: bool, distance_m: f32, success_distance_m: f32) -> f32 {
    if stopped && distance_m < success_distance_m {
        1.0
    } else {
        0.0
    }
}

/// Path efficiency d0 / max(d0, p), in [0, 1]; 1 for d0 = p = 0, 0 for d0 = 0 < p, and 0 for a
/// non-finite or negative d0 or a NaN path length.
pub fn path_efficiency(d0_m: f32, path_length_m: f32) -> f32 {
    if !d0_m.is_finite() || d0_m < 0.0 || path_length_m.is_nan() {
        return 0.0;
    }
    let p = path_length_m.max(0.0);
    if d0_m == 0.0 {
        return if p == 0.0 { 1.0 } else { 0.0 };
    }
    d0_m / d0_m.max(p)
}

/// SPL = S · d0 / max(d0, p), with `success` from [`success`] (see [`path_efficiency`] for the
/// edge cases).
pub fn spl(success: f32, d0_m: f32, path_length_m: f32) -> f32 {
    success * path_efficiency(d0_m, path_length_m)
}

/// SoftSPL's progress max(0, 1 − d/d0); for d0 = 0 it is 1 if d = 0 and 0 otherwise; 0 for a
/// NaN distance.
pub fn soft_progress(distance_m: f32, d0_m: f32) -> f32 {
    if distance_m.is_nan() || d0_m.is_nan() {
        return 0.0;
    }
    if d0_m <= 0.0 {
        return if distance_m <= 0.0 { 1.0 } else { 0.0 };
    }
    (1.0 - distance_m / d0_m).max(0.0)
}

/// SoftSPL = max(0, 1 − d/d0) · d0 / max(d0, p) (no stop needed).
pub fn soft_spl(distance_m: f32, d0_m: f32, path_length_m: f32) -> f32 {
    soft_progress(distance_m, d0_m) * path_efficiency(d0_m, path_length_m)
}

/// The success thresholds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MetricsSpec {
    /// Success distance of the strict (challenge) rule, metres: 0.1, i.e. on a view point.
    pub success_distance_m: f32,
    /// Success distance of the lenient rule (Success@1m, the IEVE release's), metres: 1.0.
    pub lenient_success_distance_m: f32,
}

impl Default for MetricsSpec {
    fn default() -> Self {
        MetricsSpec {
            success_distance_m: 0.1,
            lenient_success_distance_m: 1.0,
        }
    }
}

/// An invalid [`MetricsSpec`].
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MetricsSpecError {
    /// A distance that is not finite and > 0.
    #[error("metrics spec: {field} = {value} must be a finite distance > 0 m")]
    NotPositive { field: &'static str, value: f32 },
    /// The lenient distance is below the strict one.
    #[error(
        "metrics spec: lenient_success_distance_m = {lenient} is below success_distance_m = {strict}"
    )]
    LenientBelowStrict { strict: f32, lenient: f32 },
}

impl MetricsSpec {
    /// Both distances finite and > 0, the lenient one at least the strict one.
    pub fn validate(&self) -> Result<(), MetricsSpecError> {
        for (field, value) in [
            ("success_distance_m", self.success_distance_m),
            (
                "lenient_success_distance_m",
                self.lenient_success_distance_m,
            ),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(MetricsSpecError::NotPositive { field, value });
            }
        }
        if self.lenient_success_distance_m < self.success_distance_m {
            return Err(MetricsSpecError::LenientBelowStrict {
                strict: self.success_distance_m,
                lenient: self.lenient_success_distance_m,
            });
        }
        Ok(())
    }
}

/// The measures of one finished episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult {
    /// Episode id (empty unless set with [`EpisodeResult::for_episode`]).
    #[serde(default)]
    pub episode_id: String,
    /// Scene id (empty unless set with [`EpisodeResult::for_episode`]).
    #[serde(default)]
    pub scene_id: String,
    /// Whether the agent called stop.
    pub stopped: bool,
    /// Actions taken ([`EpisodeMetrics::step`] calls), the stop action included.
    pub steps: u32,
    /// Steps on which the agent collided.
    pub collisions: u32,
    /// DistanceToGoal at reset (d0), metres; `None` if it was not finite.
    pub start_distance_m: Option<f32>,
    /// DistanceToGoal at the end, metres; `None` if unreachable or not finite.
    pub distance_to_goal_m: Option<f32>,
    /// Path length p, metres.
    pub path_length_m: f32,
    /// Success under the strict rule (0 or 1).
    pub success: f32,
    /// Success under the lenient rule, Success@1m (0 or 1).
    pub success_1m: f32,
    /// SPL (strict success).
    pub spl: f32,
    /// SoftSPL.
    pub soft_spl: f32,
    /// Wall-clock time of the episode, seconds.
    pub wall_secs: f64,
    /// Action components that were outside [-1, 1] and clipped, over the episode.
    #[serde(default)]
    pub clipped_actions: u32,
    /// Why the episode failed to run, if it did; such a result counts as a failure.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

impl EpisodeResult {
    /// The result without its wall-clock field (what must be equal between runs).
    pub fn without_wall_clock(&self) -> EpisodeResult {
        EpisodeResult {
            wall_secs: 0.0,
            ..self.clone()
        }
    }

    /// Whether every measure lies where its definition puts it (a hand-edited or foreign
    /// record may not): success and Success@1m 0 or 1, SPL and SoftSPL in [0, 1], distances
    /// and the path length finite and ≥ 0; the error names the field and its value.
    pub fn check_measures(&self) -> Result<(), String> {
        for (field, v) in [("success", self.success), ("success_1m", self.success_1m)] {
            if v != 0.0 && v != 1.0 {
                return Err(format!("{field} = {v}: must be 0 or 1"));
            }
        }
        for (field, v) in [("spl", self.spl), ("soft_spl", self.soft_spl)] {
            if !(0.0..=1.0).contains(&v) {
                return Err(format!("{field} = {v}: must lie in [0, 1]"));
            }
        }
        let distances = [
            ("path_length_m", Some(self.path_length_m)),
            ("start_distance_m", self.start_distance_m),
            ("distance_to_goal_m", self.distance_to_goal_m),
        ];
        for (field, v) in distances {
            if let Some(v) = v
                && !(v.is_finite() && v >= 0.0)
            {
                return Err(format!("{field} = {v}: must be finite and ≥ 0"));
            }
        }
        Ok(())
    }

    /// A result for an episode that could not run: zero measures, `error` set.
    pub fn errored(
        episode_id: impl Into<String>,
        scene_id: impl Into<String>,
        error: impl Into<String>,
    ) -> Self {
        EpisodeResult {
            episode_id: episode_id.into(),
            scene_id: scene_id.into(),
            stopped: false,
            steps: 0,
            collisions: 0,
            start_distance_m: None,
            distance_to_goal_m: None,
            path_length_m: 0.0,
            success: 0.0,
            success_1m: 0.0,
            spl: 0.0,
            soft_spl: 0.0,
            wall_secs: 0.0,
            clipped_actions: 0,
            error: Some(error.into()),
        }
    }

    /// Sets the episode and scene ids.
    pub fn for_episode(
        mut self,
        episode_id: impl Into<String>,
        scene_id: impl Into<String>,
    ) -> Self {
        self.episode_id = episode_id.into();
        self.scene_id = scene_id.into();
        self
    }
}

/// Accumulates one episode: the path length and counts as the agent moves.
///
/// Call [`EpisodeMetrics::step`] once per action with the agent's position after it (the final
/// stop action included), then [`EpisodeMetrics::finish`].
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeMetrics {
    spec: MetricsSpec,
    start_distance_m: f32,
    last_position: Vec3,
    path_length_m: f64,
    steps: u32,
    collisions: u32,
}

impl EpisodeMetrics {
    /// Starts at `start_position` (metres) with DistanceToGoal `d0_m` there, default spec.
    pub fn new(start_position: Vec3, d0_m: f32) -> Self {
        EpisodeMetrics {
            spec: MetricsSpec::default(),
            start_distance_m: d0_m,
            last_position: start_position,
            path_length_m: 0.0,
            steps: 0,
            collisions: 0,
        }
    }

    /// Uses `spec`'s success distances.
    pub fn with_spec(mut self, spec: MetricsSpec) -> Self {
        self.spec = spec;
        self
    }

    /// Records one action: the agent is now at `position`; `collided` if it hit something.
    pub fn step(&mut self, position: Vec3, collided: bool) {
        self.path_length_m += f64::from(self.last_position.distance(position));
        self.last_position = position;
        self.steps += 1;
        self.collisions += u32::from(collided);
    }

    /// Path length so far, metres.
    pub fn path_length_m(&self) -> f32 {
        self.path_length_m as f32
    }

    /// Steps so far.
    pub fn steps(&self) -> u32 {
        self.steps
    }

    /// Ends the episode: `stopped` if the agent called stop, `final_distance_m` its
    /// DistanceToGoal now (`f32::INFINITY` if unreachable, see [`distance_to_goal`]),
    /// `wall_secs` the episode's wall-clock time.
    pub fn finish(self, stopped: bool, final_distance_m: f32, wall_secs: f64) -> EpisodeResult {
        let (d0, d, p) = (
            self.start_distance_m,
            final_distance_m,
            self.path_length_m(),
        );
        let s = success(stopped, d, self.spec.success_distance_m);
        let s_lenient = success(stopped, d, self.spec.lenient_success_distance_m);
        EpisodeResult {
            episode_id: String::new(),
            scene_id: String::new(),
            stopped,
            steps: self.steps,
            collisions: self.collisions,
            start_distance_m: d0.is_finite().then_some(d0),
            distance_to_goal_m: d.is_finite().then_some(d),
            path_length_m: p,
            success: s,
            success_1m: s_lenient,
            spl: spl(s, d0, p),
            soft_spl: soft_spl(d, d0, p),
            wall_secs,
            clipped_actions: 0,
            error: None,
        }
    }
}

/// Means over a set of episode results.
///
/// Errored results ([`EpisodeResult::error`] set) count in `episodes` and `errors` and as
/// failures: they contribute 0 to success, success_1m, SPL and SoftSPL whatever their fields
/// say. Distance, steps, collisions and wall time are averaged over the results without error
/// (distance over those with a finite distance). Means over no results are 0 (`None` for the
/// distance).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Results summarised, errored ones included.
    pub episodes: usize,
    /// Results with an error.
    pub errors: usize,
    /// Mean strict success.
    pub success: f64,
    /// Mean lenient success (Success@1m).
    pub success_1m: f64,
    /// Mean SPL.
    pub spl: f64,
    /// Mean SoftSPL.
    pub soft_spl: f64,
    /// Mean final DistanceToGoal, metres.
    pub dtg_m: Option<f64>,
    /// Mean steps per episode.
    pub mean_steps: f64,
    /// Mean collisions per episode.
    pub mean_collisions: f64,
    /// Mean wall time per episode, seconds.
    pub mean_wall_secs: f64,
}

impl Summary {
    /// Summarises `results` (see [`Summary`] for how errors count).
    pub fn from_results(results: &[EpisodeResult]) -> Self {
        // `+ 0.0`: an empty float sum is −0.0, which would print as `-0.0`.
        let mean = |sum: f64, n: usize| if n == 0 { 0.0 } else { sum / n as f64 + 0.0 };
        let n = results.len();
        let ok: Vec<&EpisodeResult> = results.iter().filter(|r| r.error.is_none()).collect();
        let rate = |f: fn(&EpisodeResult) -> f32| mean(ok.iter().map(|r| f64::from(f(r))).sum(), n);
        let distances: Vec<f64> = ok
            .iter()
            .filter_map(|r| r.distance_to_goal_m)
            .filter(|d| d.is_finite())
            .map(f64::from)
            .collect();
        Summary {
            episodes: n,
            errors: n - ok.len(),
            success: rate(|r| r.success),
            success_1m: rate(|r| r.success_1m),
            spl: rate(|r| r.spl),
            soft_spl: rate(|r| r.soft_spl),
            dtg_m: (!distances.is_empty())
                .then(|| distances.iter().sum::<f64>() / distances.len() as f64),
            mean_steps: mean(ok.iter().map(|r| f64::from(r.steps)).sum(), ok.len()),
            mean_collisions: mean(ok.iter().map(|r| f64::from(r.collisions)).sum(), ok.len()),
            mean_wall_secs: mean(ok.iter().map(|r| r.wall_secs).sum(), ok.len()),
        }
    }
}
