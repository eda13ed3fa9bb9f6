//! The plain navigation spec ([`NavSpec`]) and the error type of the module ([`NavError`]).

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// What the agent is and how finely the floor is sampled: plain data, checked by
/// [`NavSpec::validate`] and by [`crate::nav::NavGrid::build`].
///
/// The defaults are the Stretch embodiment of the Habitat 2023 challenge (cylinder 1.41 m high,
/// 0.17 m in radius, steps up to 0.10 m, 5 cm cells).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NavSpec {
    /// Edge of a square grid cell, metres.
    pub cell_m: f32,
    /// Radius of the agent's cylinder, metres: navigable cells keep at least this clearance.
    pub agent_radius_m: f32,
    /// Height of the agent's cylinder, metres: geometry below this (above the step height) blocks.
    pub agent_height_m: f32,
    /// Highest step the agent climbs, metres: upward surfaces within this of the main floor are
    /// floor, and geometry up to this above a cell's floor does not block it.
    pub max_climb_m: f32,
    /// Height of the main floor, metres; `None` detects it as the height with the most
    /// upward-facing (normal.y > 0.9) surface area.
    #[serde(default)]
    pub floor_y_m: Option<f32>,
    /// Goals of a distance field that are not navigable are moved to the nearest navigable cell
    /// centre within this radius, metres; goals farther from navigable space are dropped.
    #[serde(default = "default_goal_snap_radius_m")]
    pub goal_snap_radius_m: f32,
}

fn default_goal_snap_radius_m() -> f32 {
    0.5
}

impl Default for NavSpec {
    fn default() -> Self {
        NavSpec {
            cell_m: 0.05,
            agent_radius_m: 0.17,
            agent_height_m: 1.41,
            max_climb_m: 0.10,
            floor_y_m: None,
            goal_snap_radius_m: default_goal_snap_radius_m(),
        }
    }
}

impl NavSpec {
    /// Checks every field; the error names the field, its value and what is expected.
    pub fn validate(&self) -> Result<(), NavError> {
        let bad = |field: &'static str, value: f32, reason: &'static str| {
            Err(NavError::InvalidSpec {
                field,
                value: value.to_string(),
                reason,
            })
        };
        if !(self.cell_m.is_finite() && (0.005..=1.0).contains(&self.cell_m)) {
            return bad("cell_m", self.cell_m, "must lie in [0.005, 1.0] m");
        }
        if !(self.agent_radius_m.is_finite() && (0.0..=5.0).contains(&self.agent_radius_m)) {
            return bad(
                "agent_radius_m",
                self.agent_radius_m,
                "must lie in [0, 5] m",
            );
        }
        if !(self.max_climb_m.is_finite() && self.max_climb_m >= 0.0) {
            return bad("max_climb_m", self.max_climb_m, "must be finite and >= 0");
        }
        if !(self.agent_height_m.is_finite() && self.agent_height_m > self.max_climb_m) {
            return bad(
                "agent_height_m",
                self.agent_height_m,
                "must be finite and greater than max_climb_m",
            );
        }
        if let Some(y) = self.floor_y_m
            && !y.is_finite()
        {
            return bad("floor_y_m", y, "must be finite when given");
        }
        if !(self.goal_snap_radius_m.is_finite() && self.goal_snap_radius_m >= 0.0) {
            return bad(
                "goal_snap_radius_m",
                self.goal_snap_radius_m,
                "must be finite and >= 0",
            );
        }
        Ok(())
    }
}

/// Why a navigation grid could not be built.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum NavError {
    /// A [`NavSpec`] field is out of range.
    #[error("nav spec: {field} = {value} {reason}")]
    InvalidSpec {
        /// Name of the field.
        field: &'static str,
        /// Its value, as written.
        value: String,
        /// What is expected.
        reason: &'static str,
    },
    /// The scene has no triangles.
    #[error("scene {scene:?}: no triangles to build a navigation grid from")]
    EmptyScene {
        /// Scene name.
        scene: String,
    },
    /// No triangle faces up, so no floor height can be detected.
    #[error("scene {scene:?}: no upward-facing surface (normal.y > 0.9) to detect a floor from")]
    NoUpwardSurface {
        /// Scene name.
        scene: String,
    },
    /// No cell has an upward-facing surface within `max_climb_m` of the floor height.
    #[error(
        "scene {scene:?}: no upward-facing surface within {max_climb_m} m of the floor at y = {floor_y_m} m"
    )]
    NoFloor {
        /// Scene name.
        scene: String,
        /// Floor height used (given or detected), metres.
        floor_y_m: f32,
        /// Tolerance around it, metres.
        max_climb_m: f32,
    },
    /// The scene's x/z extent at `cell_m` needs more cells than allowed.
    #[error(
        "scene {scene:?}: a {width} x {depth} grid at {cell_m} m exceeds {max_cells} cells (coarser cells or a smaller scene)"
    )]
    GridTooLarge {
        /// Scene name.
        scene: String,
        /// Cells along x.
        width: usize,
        /// Cells along z.
        depth: usize,
        /// Cell edge, metres.
        cell_m: f32,
        /// The limit.
        max_cells: usize,
    },
}
