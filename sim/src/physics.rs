//! The robot's body and motion: Hello Robot Stretch as Habitat's IIN challenge models it, a rigid
//! zero-turn-radius cylinder (1.41 m × 0.17 m) moved by capped continuous velocity actions and
//! kept out of the scene's static geometry by rapier's kinematic character controller.
//!
//! One step (Habitat's order): the camera pitch changes first, then the body translates along
//! its *old* heading, then it turns about +y. Each action component in [-1, 1] maps to
//! `lo + (v + 1)(hi − lo)/2` of its range and is clipped; out-of-range values are clipped and
//! counted, non-finite ones are an error. A step collides when the body moved less than commanded
//! (`moved² + 1e-5 < commanded²`, Habitat's rule).
//!
//! The collider is the cylinder's part above `max_climb_m` (Habitat's navmesh climbs 10 cm), so
//! rugs and thresholds do not stop it; the floor never touches it. The body stays on its floor:
//! the controller's vertical component is discarded (a planar robot).

use glam::Vec3;
use ieve_scenes::Scene;
use rapier3d::control::{CharacterLength, KinematicCharacterController};
use rapier3d::math::Pose;
use rapier3d::prelude::{ColliderBuilder, PhysicsWorld, RigidBodyBuilder, SharedShape};
use serde::{Deserialize, Serialize};

/// The gap rapier's character controller keeps between the collider and the scene, metres. The
/// collider is this much thinner than `radius_m` and this much shorter at both ends, so the body
/// keeps exactly `radius_m` from every obstacle in its height band (`max_climb_m`, `height_m`)
/// — the clearance the navigation grid gives its cells
/// (`crate::nav`: a gap is open to both when it is at least the diameter wide).
pub const CONTROLLER_SKIN_M: f32 = 0.01;

/// The robot's body, camera and action caps (plain data).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EmbodimentSpec {
    pub height_m: f32,
    pub radius_m: f32,
    /// Camera height above the floor.
    pub camera_height_m: f32,
    /// Obstacles lower than this are stepped over (not collided with).
    pub max_climb_m: f32,
    /// Linear velocity range is [0, this] per step (no reverse).
    pub max_linear_m_per_step: f32,
    /// Angular velocity range is [−this, this] per step.
    pub max_angular_deg_per_step: f32,
    /// Camera pitch velocity range is [−this, this] per step.
    pub max_pitch_deg_per_step: f32,
    /// Camera pitch limits [down, up], radians.
    pub pitch_limits_rad: [f32; 2],
    /// Slide along obstacles (true) or stop at the first contact (Habitat's `try_step_no_sliding`).
    pub sliding: bool,
}

/// The Stretch head camera's height above the floor, metres (the one place it is written).
pub const STRETCH_CAMERA_HEIGHT_M: f32 = 1.31;

impl Default for EmbodimentSpec {
    fn default() -> Self {
        EmbodimentSpec {
            height_m: 1.41,
            radius_m: 0.17,
            camera_height_m: STRETCH_CAMERA_HEIGHT_M,
            max_climb_m: 0.10,
            max_linear_m_per_step: 0.35,
            max_angular_deg_per_step: 60.0,
            max_pitch_deg_per_step: 60.0,
            pitch_limits_rad: [-1.57, 0.43],
            sliding: true,
        }
    }
}

/// The named bodies. Wherever an [`EmbodimentSpec`] is read from JSON (`EnvSpec::embodiment`, a
/// suite variant's `embodiment`), the preset's name may stand in its place:
/// `"embodiment": "ieve-release"`; records always hold the numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EmbodimentPreset {
    /// Stretch as the IIN challenge and the paper model it: 1.41 m × 0.17 m, sliding. The
    /// default.
    Stretch,
    /// The body the IEVE release runs (`XiaohanLei/IEVE` @ 5c177bc,
    /// `envs/habitat/configs/tasks/instance_imagenav.yaml`: `AGENT_0: HEIGHT: 1.41, RADIUS:
    /// 0.10`; `SIMULATOR: ... allow_sliding: True`, which `construct_envs` leaves as it is):
    /// Stretch's height and caps with a 0.10 m radius. Only the body changes: the episodes'
    /// navigation grid (and so their geodesic distances, SPL's denominator) stays the one the
    /// episodes were generated for.
    IeveRelease,
}

impl EmbodimentPreset {
    pub const ALL: [EmbodimentPreset; 2] =
        [EmbodimentPreset::Stretch, EmbodimentPreset::IeveRelease];

    pub fn name(self) -> &'static str {
        match self {
            EmbodimentPreset::Stretch => "stretch",
            EmbodimentPreset::IeveRelease => "ieve-release",
        }
    }

    /// The preset's numbers.
    pub fn spec(self) -> EmbodimentSpec {
        match self {
            EmbodimentPreset::Stretch => EmbodimentSpec::default(),
            EmbodimentPreset::IeveRelease => EmbodimentSpec {
                radius_m: 0.10,
                ..EmbodimentSpec::default()
            },
        }
    }
}

impl crate::preset::Preset for EmbodimentPreset {
    type Spec = EmbodimentSpec;
    const WHAT: &'static str = "embodiment";
    const ALL: &'static [EmbodimentPreset] = &EmbodimentPreset::ALL;
    fn name(self) -> &'static str {
        EmbodimentPreset::name(self)
    }
    fn spec(self) -> EmbodimentSpec {
        EmbodimentPreset::spec(self)
    }
}

/// Deserializes an [`EmbodimentSpec`] from its numbers or an [`EmbodimentPreset`]'s name (use
/// with `#[serde(deserialize_with = "embodiment_or_preset")]`).
pub fn embodiment_or_preset<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<EmbodimentSpec, D::Error> {
    crate::preset::spec_or_preset::<EmbodimentPreset, D>(d)
}

/// The same for an optional embodiment (`null` or absent: none).
pub fn opt_embodiment_or_preset<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> Result<Option<EmbodimentSpec>, D::Error> {
    crate::preset::opt_spec_or_preset::<EmbodimentPreset, D>(d)
}

impl EmbodimentSpec {
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("height_m", self.height_m),
            ("radius_m", self.radius_m),
            ("max_linear_m_per_step", self.max_linear_m_per_step),
            ("max_angular_deg_per_step", self.max_angular_deg_per_step),
            ("max_pitch_deg_per_step", self.max_pitch_deg_per_step),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("embodiment: {name} = {v} must be positive"));
            }
        }
        if self.radius_m <= 2.0 * CONTROLLER_SKIN_M {
            return Err(format!(
                "embodiment: radius_m = {} must exceed {} m (twice the controller's skin)",
                self.radius_m,
                2.0 * CONTROLLER_SKIN_M
            ));
        }
        if !(0.0..self.height_m - 4.0 * CONTROLLER_SKIN_M).contains(&self.max_climb_m) {
            return Err(format!(
                "embodiment: max_climb_m = {} must lie in [0, height_m - {} m)",
                self.max_climb_m,
                4.0 * CONTROLLER_SKIN_M
            ));
        }
        if !(self.camera_height_m > 0.0 && self.camera_height_m <= self.height_m) {
            return Err(format!(
                "embodiment: camera_height_m = {} must lie in (0, height_m]",
                self.camera_height_m
            ));
        }
        let [lo, hi] = self.pitch_limits_rad;
        if !(lo <= 0.0 && hi >= 0.0 && lo.is_finite() && hi.is_finite()) {
            return Err(format!(
                "embodiment: pitch_limits_rad {:?} must bracket 0",
                self.pitch_limits_rad
            ));
        }
        Ok(())
    }
}

/// Habitat's continuous velocity action; every component is nominally in [-1, 1].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct VelocityAction {
    pub linear_velocity: f32,
    pub angular_velocity: f32,
    pub camera_pitch_velocity: f32,
    /// The episode ends (stop is called) when this is > 0.
    pub velocity_stop: f32,
}

/// Where the robot is: its floor point, heading and camera pitch.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RobotState {
    /// Centre of the body's footprint on the floor.
    pub position: Vec3,
    /// Heading about +y; 0 faces −z, positive turns left.
    pub yaw_rad: f32,
    /// Camera pitch; positive looks up.
    pub pitch_rad: f32,
}

impl RobotState {
    /// The unit heading on the floor (x, 0, z).
    pub fn forward(&self) -> Vec3 {
        Vec3::new(-self.yaw_rad.sin(), 0.0, -self.yaw_rad.cos())
    }
}

/// What one step did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepOutcome {
    /// The body moved less than commanded.
    pub collided: bool,
    /// velocity_stop > 0: the agent called stop (no motion is applied then).
    pub stop: bool,
    /// How many action components were outside [-1, 1] and clipped.
    pub clipped: u32,
    /// Distance actually moved, m.
    pub moved_m: f32,
}

/// A non-finite action component.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("action field `{field}` is {value}: actions must be finite numbers")]
pub struct ActionError {
    pub field: &'static str,
    pub value: f32,
}

/// The scene's static collision geometry and the robot's collider shape.
pub struct Physics {
    spec: EmbodimentSpec,
    world: PhysicsWorld,
    /// What the controller moves: the body less its skin ([`CONTROLLER_SKIN_M`]).
    shape: SharedShape,
    /// The body for overlap queries: `radius_m` less half the skin, so that touching (where the
    /// controller leaves the body, give or take its tolerance) is not overlapping.
    body: SharedShape,
    controller: KinematicCharacterController,
    /// Height of the collider's centre above the floor point.
    center_above_floor_m: f32,
}

impl std::fmt::Debug for Physics {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Physics")
            .field("spec", &self.spec)
            .finish_non_exhaustive()
    }
}

/// Physics set-up failures.
#[derive(Debug, thiserror::Error)]
pub enum PhysicsError {
    #[error("{0}")]
    Spec(String),
    #[error("scene {scene}: cannot build its collision mesh: {message}")]
    Mesh { scene: String, message: String },
}

impl Physics {
    /// Builds the collision world from every triangle of the scene (walls, furniture, floors).
    pub fn new(scene: &Scene, spec: &EmbodimentSpec) -> Result<Physics, PhysicsError> {
        spec.validate().map_err(PhysicsError::Spec)?;
        let mut world = PhysicsWorld::new();
        let vertices: Vec<Vec3> = scene.vertices.iter().map(|v| v.position).collect();
        let indices: Vec<[u32; 3]> = scene
            .indices
            .chunks_exact(3)
            .map(|t| [t[0], t[1], t[2]])
            // Degenerate triangles are rejected by the trimesh builder; they block nothing.
            .filter(|t| {
                let [a, b, c] = t.map(|i| vertices[i as usize]);
                (b - a).cross(c - a).length_squared() > 1e-14
            })
            .collect();
        if !indices.is_empty() {
            let collider =
                ColliderBuilder::trimesh(vertices, indices).map_err(|e| PhysicsError::Mesh {
                    scene: scene.name.clone(),
                    message: format!("{e:?}"),
                })?;
            world.insert(RigidBodyBuilder::fixed(), collider);
        }
        // The query pipeline's BVH is built by a step: without it every collider is invisible.
        world.step();
        let half_height = (spec.height_m - spec.max_climb_m) * 0.5;
        let controller = KinematicCharacterController {
            up: Vec3::Y,
            offset: CharacterLength::Absolute(CONTROLLER_SKIN_M),
            slide: spec.sliding,
            autostep: None,
            snap_to_ground: None,
            ..KinematicCharacterController::default()
        };
        Ok(Physics {
            spec: spec.clone(),
            world,
            // Thinner and shorter by the skin on every side: with the skin the body spans
            // exactly [max_climb_m, height_m] above the floor and `radius_m` around its axis.
            shape: SharedShape::cylinder(
                half_height - CONTROLLER_SKIN_M,
                spec.radius_m - CONTROLLER_SKIN_M,
            ),
            body: SharedShape::cylinder(
                half_height - 0.5 * CONTROLLER_SKIN_M,
                spec.radius_m - 0.5 * CONTROLLER_SKIN_M,
            ),
            controller,
            center_above_floor_m: spec.max_climb_m + half_height,
        })
    }

    pub fn spec(&self) -> &EmbodimentSpec {
        &self.spec
    }

    /// Whether the body would overlap the scene standing at `position` (a floor point) by more
    /// than half the controller's skin (5 mm).
    pub fn is_colliding_at(&self, position: Vec3) -> bool {
        let pose = Pose::from_translation(position + Vec3::Y * self.center_above_floor_m);
        let queries = self.world.query_pipeline();
        queries
            .intersect_shape(pose, self.body.as_ref())
            .next()
            .is_some()
    }

    /// Applies one action to `state` (pitch, then translation along the old heading, then turn).
    pub fn step(
        &self,
        state: &mut RobotState,
        action: &VelocityAction,
    ) -> Result<StepOutcome, ActionError> {
        let fields = [
            ("linear_velocity", action.linear_velocity),
            ("angular_velocity", action.angular_velocity),
            ("camera_pitch_velocity", action.camera_pitch_velocity),
            ("velocity_stop", action.velocity_stop),
        ];
        for (field, value) in fields {
            if !value.is_finite() {
                return Err(ActionError { field, value });
            }
        }
        let clipped = fields.iter().filter(|(_, v)| v.abs() > 1.0).count() as u32;
        if action.velocity_stop > 0.0 {
            return Ok(StepOutcome {
                stop: true,
                clipped,
                ..StepOutcome::default()
            });
        }
        // v in [-1, 1] → lo + (v + 1)(hi − lo)/2, clipped to [lo, hi].
        let scale = |v: f32, lo: f32, hi: f32| {
            (lo + (v.clamp(-1.0, 1.0) + 1.0) * (hi - lo) * 0.5).clamp(lo, hi)
        };
        let s = &self.spec;
        let linear_m = scale(action.linear_velocity, 0.0, s.max_linear_m_per_step);
        let turn = s.max_angular_deg_per_step.to_radians();
        let angular_rad = scale(action.angular_velocity, -turn, turn);
        let tilt = s.max_pitch_deg_per_step.to_radians();
        let pitch_rad = scale(action.camera_pitch_velocity, -tilt, tilt);

        state.pitch_rad =
            (state.pitch_rad + pitch_rad).clamp(s.pitch_limits_rad[0], s.pitch_limits_rad[1]);
        let commanded = state.forward() * linear_m;
        let moved = self.translate(state.position, commanded);
        state.position += moved;
        state.yaw_rad = wrap_angle(state.yaw_rad + angular_rad);
        let moved_m = moved.length();
        Ok(StepOutcome {
            collided: moved_m * moved_m + 1e-5 < linear_m * linear_m,
            stop: false,
            clipped,
            moved_m,
        })
    }

    /// The horizontal part of the motion the controller allows from `position` for `desired`.
    fn translate(&self, position: Vec3, desired: Vec3) -> Vec3 {
        if desired.length_squared() == 0.0 {
            return Vec3::ZERO;
        }
        let pose = Pose::from_translation(position + Vec3::Y * self.center_above_floor_m);
        let queries = self.world.query_pipeline();
        let out =
            self.controller
                .move_shape(1.0, &queries, self.shape.as_ref(), &pose, desired, |_| {});
        Vec3::new(out.translation.x, 0.0, out.translation.z)
    }
}

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f32) -> f32 {
    let two_pi = std::f32::consts::TAU;
    let mut x = (a + std::f32::consts::PI).rem_euclid(two_pi) - std::f32::consts::PI;
    if x <= -std::f32::consts::PI {
        x += two_pi;
    }
    x
}

#[cfg(test)]
#[expect(
    clippy::disallowed_methods,
    reason = "tests: JSON typed here or written by our own code, not a user's file"
)]
mod preset_tests {
    use super::*;

    #[test]
    fn embodiment_presets_parse_by_name_and_from_json() {
        for p in EmbodimentPreset::ALL {
            let json = format!("{{\"embodiment\": \"{}\"}}", p.name());
            let env: crate::env::EnvSpec = serde_json::from_str(&json).unwrap();
            assert_eq!(env.embodiment, p.spec());
            p.spec().validate().unwrap();
        }
        assert_eq!(EmbodimentPreset::IeveRelease.spec().radius_m, 0.10);
        assert_eq!(EmbodimentPreset::Stretch.spec(), EmbodimentSpec::default());
        // Numbers still read; a field left out takes Stretch's value.
        let env: crate::env::EnvSpec =
            serde_json::from_str("{\"embodiment\": {\"radius_m\": 0.12}}").unwrap();
        assert_eq!(env.embodiment.radius_m, 0.12);
        assert_eq!(env.embodiment.height_m, 1.41);
        let err = serde_json::from_str::<crate::env::EnvSpec>("{\"embodiment\": \"locobot\"}")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("locobot") && err.contains("ieve-release"),
            "{err}"
        );
        // Records hold the numbers.
        let back = serde_json::to_value(crate::env::EnvSpec {
            embodiment: EmbodimentPreset::IeveRelease.spec(),
            ..Default::default()
        })
        .unwrap();
        assert!(back["embodiment"]["radius_m"].as_f64().unwrap() < 0.11);
    }
}
