//! IIN measures: success (strict and Success@1m), SPL, SoftSPL, counts, edge cases, summaries.

#![expect(
    clippy::disallowed_methods,
    reason = "tests: JSON typed here or written by our own code, not a user's file"
)]

use glam::Vec3;
use ieve_sim::episode::{AgentState, Goal, ViewPoint};
use ieve_sim::metrics::{
    EpisodeMetrics, EpisodeResult, EuclideanToPoints, GoalDistance, MetricsSpec, MetricsSpecError,
    Summary, distance_to_goal, path_efficiency, soft_spl, spl, success,
};

const EPS: f32 = 1e-5;

fn close(a: f32, b: f32) -> bool {
    (a - b).abs() < EPS
}

/// A goal with one view point 3 m along +x from the origin.
fn goal() -> EuclideanToPoints {
    EuclideanToPoints::new([Vec3::new(3.0, 0.0, 0.0)])
}

/// Runs an episode through `waypoints` (straight segments walked in 0.25 m steps, the last one
/// shorter), then one stop (or no-op) step; returns the result.
fn run(waypoints: &[Vec3], stopped: bool) -> EpisodeResult {
    let goal = goal();
    let start = waypoints[0];
    let d0 = distance_to_goal(&goal, start);
    let mut m = EpisodeMetrics::new(start, d0);
    let mut at = start;
    for &w in &waypoints[1..] {
        while at.distance(w) > 1e-6 {
            let step = (w - at).clamp_length_max(0.25);
            at += step;
            m.step(at, false);
        }
    }
    m.step(at, false); // the stop action: no motion
    m.finish(stopped, distance_to_goal(&goal, at), 0.5)
}

#[test]
fn stop_on_view_point_is_success_with_spl_one() {
    let r = run(&[Vec3::ZERO, Vec3::new(3.0, 0.0, 0.0)], true);
    assert_eq!(r.success, 1.0);
    assert_eq!(r.success_1m, 1.0);
    assert!(close(r.path_length_m, 3.0), "{}", r.path_length_m);
    assert_eq!(r.start_distance_m, Some(3.0));
    assert!(close(r.spl, 1.0), "SPL = d0/p = 1, got {}", r.spl);
    assert!(close(r.soft_spl, 1.0));
    assert_eq!(r.steps, 13, "12 moves + stop");
    assert_eq!(r.collisions, 0);
    assert!(r.stopped && r.error.is_none());
    assert!(close(r.distance_to_goal_m.expect("finite"), 0.0));
    assert_eq!(r.wall_secs, 0.5);
}

#[test]
fn stopping_twenty_centimetres_off_fails_strict_but_passes_lenient() {
    let r = run(&[Vec3::ZERO, Vec3::new(2.8, 0.0, 0.0)], true);
    assert_eq!(r.success, 0.0, "0.2 m is not < 0.1 m");
    assert_eq!(r.success_1m, 1.0, "0.2 m < 1.0 m");
    assert_eq!(r.spl, 0.0, "SPL uses the strict success");
    // SoftSPL = (1 − 0.2/3) · 3 / max(3, 2.8).
    assert!(close(r.soft_spl, 1.0 - 0.2 / 3.0), "{}", r.soft_spl);
    // Exactly at the threshold is a failure (strict <).
    assert_eq!(success(true, 0.1, 0.1), 0.0);
    assert_eq!(success(true, 0.099_99, 0.1), 1.0);
    assert_eq!(success(true, f32::NAN, 0.1), 0.0);
}

#[test]
fn detour_doubling_the_path_halves_spl() {
    // Back 1.5 m, then 4.5 m to the goal: p = 6 = 2 · d0.
    let r = run(
        &[
            Vec3::ZERO,
            Vec3::new(-1.5, 0.0, 0.0),
            Vec3::new(3.0, 0.0, 0.0),
        ],
        true,
    );
    assert_eq!(r.success, 1.0);
    assert!(close(r.path_length_m, 6.0), "{}", r.path_length_m);
    assert!(close(r.spl, 0.5), "{}", r.spl);
    assert!(close(r.soft_spl, 0.5), "{}", r.soft_spl);
}

#[test]
fn not_stopping_is_a_failure() {
    let r = run(&[Vec3::ZERO, Vec3::new(3.0, 0.0, 0.0)], false);
    assert!(!r.stopped);
    assert_eq!(r.success, 0.0);
    assert_eq!(r.success_1m, 0.0);
    assert_eq!(r.spl, 0.0);
    // SoftSPL does not need the stop.
    assert!(close(r.soft_spl, 1.0));
}

#[test]
fn soft_spl_by_hand() {
    // d0 = 4, ended 1 m away after a 5 m path: (1 − 1/4) · 4/5 = 0.6.
    assert!(close(soft_spl(1.0, 4.0, 5.0), 0.6));
    // Shorter path than d0: efficiency 1, progress 1 − 2/4.
    assert!(close(soft_spl(2.0, 4.0, 2.0), 0.5));
    // Farther than at the start: progress clamps at 0.
    assert_eq!(soft_spl(5.0, 4.0, 3.0), 0.0);
    // Unreachable at the end.
    assert_eq!(soft_spl(f32::INFINITY, 4.0, 3.0), 0.0);
    // SPL by hand.
    assert!(close(spl(1.0, 4.0, 5.0), 0.8));
    assert!(close(spl(1.0, 4.0, 3.0), 1.0));
    assert_eq!(spl(0.0, 4.0, 3.0), 0.0);
}

#[test]
fn zero_start_distance_is_defined() {
    assert_eq!(path_efficiency(0.0, 0.0), 1.0);
    assert_eq!(path_efficiency(0.0, 0.5), 0.0);
    assert_eq!(spl(1.0, 0.0, 0.0), 1.0);
    assert_eq!(spl(1.0, 0.0, 0.5), 0.0);
    assert_eq!(soft_spl(0.0, 0.0, 0.0), 1.0);
    assert_eq!(soft_spl(0.05, 0.0, 0.0), 0.0);
    // Starting on the view point and stopping at once.
    let vp = Vec3::new(3.0, 0.0, 0.0);
    let mut m = EpisodeMetrics::new(vp, distance_to_goal(&goal(), vp));
    m.step(vp, false);
    let r = m.finish(true, distance_to_goal(&goal(), vp), 0.0);
    assert_eq!((r.success, r.spl, r.soft_spl), (1.0, 1.0, 1.0));
    // Non-finite or negative d0 gives zeros, never NaN.
    for d0 in [f32::INFINITY, f32::NAN, -1.0] {
        assert_eq!(spl(1.0, d0, 2.0), 0.0, "{d0}");
        assert_eq!(soft_spl(0.0, d0, 2.0), 0.0, "{d0}");
    }
}

#[test]
fn steps_collisions_and_unreachable_goals() {
    let mut m = EpisodeMetrics::new(Vec3::ZERO, 3.0);
    m.step(Vec3::new(0.1, 0.0, 0.0), false);
    m.step(Vec3::new(0.1, 0.0, 0.0), true);
    m.step(Vec3::new(0.1, 0.0, 0.05), true);
    assert_eq!(m.steps(), 3);
    assert!(close(m.path_length_m(), 0.15));
    let r = m.finish(true, f32::INFINITY, 2.0);
    assert_eq!(r.collisions, 2);
    assert_eq!(r.steps, 3);
    assert_eq!(r.distance_to_goal_m, None, "unreachable");
    assert_eq!(
        (r.success, r.success_1m, r.spl, r.soft_spl),
        (0.0, 0.0, 0.0, 0.0)
    );
}

#[test]
fn goal_distance_trait_and_view_points() {
    let vp = |x: f32| ViewPoint {
        agent_state: AgentState {
            position: [x, 0.0, 0.0],
            rotation: [0.0, 0.0, 0.0, 1.0],
        },
        iou: 1.0,
    };
    let goal = Goal {
        position: [5.0, 0.5, 0.0],
        object_id: 1,
        object_name: "tv_1".into(),
        object_category: "tv_monitor".into(),
        object_surface_area: 1.0,
        view_points: vec![vp(4.0), vp(6.0)],
        image_goals: Vec::new(),
        extra: Default::default(),
    };
    let d = EuclideanToPoints::from_view_points(&goal);
    assert_eq!(d.distance_m(Vec3::ZERO), Some(4.0), "nearest view point");
    assert_eq!(d.distance_m(Vec3::new(7.0, 0.0, 0.0)), Some(1.0));
    let as_dyn: &dyn GoalDistance = &d;
    assert_eq!(distance_to_goal(&as_dyn, Vec3::new(5.0, 0.0, 0.0)), 1.0);
    let none = EuclideanToPoints::default();
    assert_eq!(none.distance_m(Vec3::ZERO), None);
    assert_eq!(distance_to_goal(&none, Vec3::ZERO), f32::INFINITY);
}

#[test]
fn spec_defaults_serde_and_validation() {
    let spec = MetricsSpec::default();
    assert_eq!(spec.success_distance_m, 0.1);
    assert_eq!(spec.lenient_success_distance_m, 1.0);
    spec.validate().expect("default is valid");
    let parsed: MetricsSpec = serde_json::from_str("{}").expect("defaults");
    assert_eq!(parsed, spec);
    let parsed: MetricsSpec =
        serde_json::from_str(r#"{"success_distance_m": 0.2}"#).expect("partial");
    assert_eq!(parsed.success_distance_m, 0.2);
    assert_eq!(parsed.lenient_success_distance_m, 1.0);
    assert!(serde_json::from_str::<MetricsSpec>(r#"{"success_distance": 0.2}"#).is_err());
    let bad = MetricsSpec {
        success_distance_m: 0.0,
        ..spec
    };
    assert!(matches!(
        bad.validate(),
        Err(MetricsSpecError::NotPositive {
            field: "success_distance_m",
            ..
        })
    ));
    let bad = MetricsSpec {
        lenient_success_distance_m: 0.05,
        ..spec
    };
    assert!(matches!(
        bad.validate(),
        Err(MetricsSpecError::LenientBelowStrict { .. })
    ));
    let bad = MetricsSpec {
        lenient_success_distance_m: f32::NAN,
        ..spec
    };
    assert!(bad.validate().is_err());

    // A custom spec changes the thresholds used by the accumulator.
    let loose = MetricsSpec {
        success_distance_m: 0.25,
        lenient_success_distance_m: 2.0,
    };
    let mut m = EpisodeMetrics::new(Vec3::ZERO, 3.0).with_spec(loose);
    m.step(Vec3::new(2.8, 0.0, 0.0), false);
    let r = m.finish(true, 0.2, 0.0);
    assert_eq!((r.success, r.success_1m), (1.0, 1.0));
    assert!(close(r.spl, 1.0));
}

#[test]
fn summary_means_and_errors() {
    let ok = run(&[Vec3::ZERO, Vec3::new(3.0, 0.0, 0.0)], true).for_episode("0", "val-003");
    let near = run(&[Vec3::ZERO, Vec3::new(2.8, 0.0, 0.0)], true).for_episode("1", "val-003");
    let detour = run(
        &[
            Vec3::ZERO,
            Vec3::new(-1.5, 0.0, 0.0),
            Vec3::new(3.0, 0.0, 0.0),
        ],
        true,
    );
    // An errored episode counts as a failure whatever its fields say.
    let mut errored = EpisodeResult::errored("3", "val-003", "scene failed to load");
    errored.success = 1.0;
    let results = vec![ok.clone(), near.clone(), detour.clone(), errored];
    let s = Summary::from_results(&results);
    assert_eq!(s.episodes, 4);
    assert_eq!(s.errors, 1);
    assert!((s.success - 2.0 / 4.0).abs() < 1e-6, "{}", s.success);
    assert!((s.success_1m - 3.0 / 4.0).abs() < 1e-6);
    assert!((s.spl - (1.0 + 0.0 + 0.5) / 4.0).abs() < 1e-6, "{}", s.spl);
    let soft = (1.0 + (1.0 - 0.2 / 3.0) + 0.5) / 4.0;
    assert!((s.soft_spl - soft).abs() < 1e-6, "{}", s.soft_spl);
    // Distance and steps over the three that ran.
    assert!((s.dtg_m.expect("dtg") - 0.2 / 3.0).abs() < 1e-5);
    let steps = f64::from(ok.steps + near.steps + detour.steps) / 3.0;
    assert!((s.mean_steps - steps).abs() < 1e-9);
    assert_eq!(s.mean_collisions, 0.0);
    assert!((s.mean_wall_secs - 0.5).abs() < 1e-12);

    let empty = Summary::from_results(&[]);
    assert_eq!(empty.episodes, 0);
    assert_eq!(empty.success, 0.0);
    assert_eq!(empty.dtg_m, None);
}

#[test]
fn results_round_trip_through_json() {
    let ok = run(&[Vec3::ZERO, Vec3::new(3.0, 0.0, 0.0)], true).for_episode("0", "val-003");
    let errored = EpisodeResult::errored("3", "val-003", "scene failed to load");
    let unreachable =
        EpisodeMetrics::new(Vec3::ZERO, f32::INFINITY).finish(true, f32::INFINITY, 0.0);
    for r in [ok, errored, unreachable] {
        let json = serde_json::to_string(&r).expect("serialise");
        let back: EpisodeResult = serde_json::from_str(&json).expect("parse");
        assert_eq!(back, r, "{json}");
    }
    let s = Summary::from_results(&[run(&[Vec3::ZERO, Vec3::X], true)]);
    let back: Summary = serde_json::from_str(&serde_json::to_string(&s).expect("ser")).expect("de");
    assert_eq!(back, s);
}
