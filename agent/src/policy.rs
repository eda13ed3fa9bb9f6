//! What an agent is to the episode loop: the [`Agent`] trait (observations and the privileges it
//! was granted in, an action out, never the environment itself), what it is told at the start of
//! an episode ([`EpisodeStart`]) and what it says about itself after each step
//! ([`AgentStatus`]: its mode, its decision, where its time went).

use glam::Vec3;
use ieve_scenes::Category;
use ieve_sim::env::Observations;
use ieve_sim::nav::{DistanceField, Waypoint};
use ieve_sim::physics::{EmbodimentSpec, RobotState, VelocityAction};
use ieve_sim::render::{CameraSpec, Frame};
use serde::{Deserialize, Serialize};

use crate::switch::{Mode, StepDecision};

/// What an agent may see beyond its sensors; the episode loop grants exactly what the agent
/// asks for, and perception modes that use ground truth say so here (recorded by the runner).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Privileges {
    /// The ground-truth instance image every step (`EnvSpec::ground_truth_instances`) and in
    /// the goal image.
    pub ground_truth_instances: bool,
    /// The scene's instance id → category table.
    pub category_table: bool,
    /// The goal's instance id.
    pub goal_object_id: bool,
    /// The robot's true pose and the geodesic field to the goal's view points, every step
    /// ([`Granted::oracle`]): the shortest-path follower's upper bound.
    #[serde(default)]
    pub geodesic_oracle: bool,
}

/// What an agent is told when an episode starts.
#[derive(Clone, Copy, Debug)]
pub struct EpisodeStart<'a> {
    pub episode_id: &'a str,
    pub scene_id: &'a str,
    /// The goal image (RGB; its instance ids are empty unless
    /// [`Privileges::ground_truth_instances`] was granted).
    pub goal_image: &'a Frame,
    /// The goal camera's horizontal field of view, degrees.
    pub goal_hfov_deg: f32,
    /// The agent's head camera.
    pub camera: &'a CameraSpec,
    pub embodiment: &'a EmbodimentSpec,
    pub max_steps: u32,
    /// Instance id → category, with [`Privileges::category_table`].
    pub category_table: Option<&'a [Option<Category>]>,
    /// The goal's instance id, with [`Privileges::goal_object_id`].
    pub goal_object_id: Option<u32>,
    /// A seed for the agent's own randomness, fixed per episode ([`episode_seed`]).
    pub seed: u64,
}

/// The per-step privileges an agent was granted (empty unless it asked for them).
#[derive(Clone, Copy, Debug, Default)]
pub struct Granted<'a> {
    /// With [`Privileges::geodesic_oracle`].
    pub oracle: Option<GeodesicOracle<'a>>,
}

/// The robot's true state and the geodesic field to the goal's view points.
#[derive(Clone, Copy, Debug)]
pub struct GeodesicOracle<'a> {
    pub state: RobotState,
    pub field: &'a DistanceField,
}

impl GeodesicOracle<'_> {
    /// The next waypoint `lookahead_m` along the geodesic from `from` (`None`: unreachable).
    pub fn next_waypoint(&self, from: Vec3, lookahead_m: f32) -> Option<Waypoint> {
        self.field.next_waypoint(from, lookahead_m)
    }
}

/// An agent's failure (a model that did not load, a bad goal image); the episode is recorded as
/// errored with this message and the batch goes on.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct AgentError(pub String);

/// Time an agent spent inside itself this episode, seconds (wall clock).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AgentCost {
    /// Depth → map (eq. 1–2), the collision map and the visited trajectory.
    pub mapping_secs: f64,
    /// Candidate distances, f_switch, goal maps, FMM and the action.
    pub planning_secs: f64,
    pub perception_secs: f64,
    /// Feature extraction of the view and matching against the goal.
    pub matching_secs: f64,
}

/// What an agent says about its last action (agents without modes leave `mode` and `decision`
/// empty).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AgentStatus {
    /// The mode the last action was decided in.
    pub mode: Option<Mode>,
    /// What the last action decided about which object (the agent's half of the failure
    /// taxonomy).
    pub decision: Option<StepDecision>,
    /// Time spent so far this episode, by part.
    pub cost: AgentCost,
}

/// A policy: one action per step, from its observations and what it was granted.
pub trait Agent {
    /// What the agent needs to be told beyond its sensors (nothing by default).
    fn privileges(&self) -> Privileges {
        Privileges::default()
    }
    /// Called once per episode, before the first action.
    fn reset(&mut self, _start: &EpisodeStart) -> Result<(), AgentError> {
        Ok(())
    }
    /// Whether the agent needs colour next step (colour costs half a frame on a CPU; the first
    /// observation always has it).
    fn wants_rgb(&self) -> bool {
        false
    }
    /// Called before [`Agent::act`] when this step's observation came without colour: whether
    /// the agent needs this very frame's colour after all (the episode loop then renders it
    /// for the same pose). The agent may keep what it computed to decide for `act`.
    fn wants_rgb_now(&mut self, _obs: &Observations) -> Result<bool, AgentError> {
        Ok(false)
    }
    /// The action for this step; an error ends the episode as errored.
    fn act(&mut self, obs: &Observations, granted: &Granted) -> Result<VelocityAction, AgentError>;
    /// The mode, decision and cost of the last action.
    fn status(&self) -> AgentStatus {
        AgentStatus::default()
    }
}

/// Seed of an episode's agent randomness: FNV-1a of its scene and episode ids (joined by a NUL),
/// the one seeding rule of every command.
pub fn episode_seed(scene_id: &str, episode_id: &str) -> u64 {
    ieve_io::fnv1a64(&[scene_id.as_bytes(), &[0u8], episode_id.as_bytes()].concat())
}
