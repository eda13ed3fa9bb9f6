//! The serde types of habitat-lab's InstanceImageNav episode files, field for field.
//!
//! Fields appear in the order habitat writes them. Unknown keys of an episode, its `info` and a
//! goal are kept in a flattened `extra` map (written back after the known fields), so files from
//! newer or older habitat releases survive a read → write. Unknown keys of view points and image
//! goals are dropped.

use std::collections::BTreeMap;

use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize, Serializer};

use super::{rotation_from_yaw, scene_basename, yaw_from_rotation};

/// Keys of an object not named by a type's fields, kept verbatim.
pub type Extra = BTreeMap<String, serde_json::Value>;

/// One InstanceImageNav episode: a start pose and the goal instance (with which of its images
/// the agent is shown).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// Habitat's episode id (a string, unique within a scene).
    pub episode_id: String,
    /// Scene path as habitat writes it, e.g.
    /// `hm3d_v0.2/minival/00800-TEEsavR23oF/TEEsavR23oF.basis.glb`; see [`scene_basename`].
    pub scene_id: String,
    /// Agent start position (feet, on the navmesh), metres.
    pub start_position: [f32; 3],
    /// Agent start rotation, quaternion `[x, y, z, w]`, about +y only.
    pub start_rotation: [f32; 4],
    /// Start distances.
    pub info: EpisodeInfo,
    /// Inline goals: empty in InstanceImageNav files (the goals live in the content file's
    /// `goals` map, see [`Episode::goal_key`]); kept for other habitat datasets.
    #[serde(default)]
    pub goals: Vec<Goal>,
    /// Habitat category name of the goal, e.g. `tv_monitor`, `sofa`.
    pub object_category: String,
    /// Instance id of the goal object, as a decimal string (habitat's convention).
    pub goal_object_id: String,
    /// Index into the goal's `image_goals` of the image the agent is shown.
    pub goal_image_id: u32,
    /// Keys this type does not know (e.g. `scene_dataset_config`), kept verbatim.
    #[serde(flatten)]
    pub extra: Extra,
}

/// The `info` object of an episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeInfo {
    /// Geodesic distance from the start to the nearest view point when generated, metres.
    pub geodesic_distance: f32,
    /// Straight-line distance from the start to the goal, metres.
    pub euclidean_distance: f32,
    /// Keys this type does not know, kept verbatim.
    #[serde(flatten)]
    pub extra: Extra,
}

/// An agent pose.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AgentState {
    /// Position (feet), metres.
    pub position: [f32; 3],
    /// Rotation, quaternion `[x, y, z, w]`.
    pub rotation: [f32; 4],
}

/// A place from which the goal counts as reached (standing there, the object is within 1 m and
/// visible by turning or pitching the camera).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViewPoint {
    /// The pose (habitat stores a rotation facing the object).
    pub agent_state: AgentState,
    /// Visibility score the generator kept the point for (may exceed 1 in habitat's data).
    pub iou: f32,
}

/// The camera that renders one goal image.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImageGoal {
    /// Camera position, metres.
    pub position: [f32; 3],
    /// Camera rotation, quaternion `[x, y, z, w]` (includes pitch).
    pub rotation: [f32; 4],
    /// Fraction of the image's pixels that show the object.
    pub frame_coverage: f32,
    /// Fraction of the object's surface visible in the image.
    pub object_coverage: f32,
    /// Horizontal field of view, degrees. Habitat writes an integer; both integers and
    /// fractions are read, and an integral value is written back as an integer.
    #[serde(serialize_with = "serialize_hfov")]
    pub hfov: f32,
    /// Image `[width, height]`, pixels.
    pub image_dimensions: [u32; 2],
}

/// A goal instance, shared by the episodes of a scene that target it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Goal {
    /// Centre of the object's bounding box, metres.
    pub position: [f32; 3],
    /// Instance id of the object (an integer here, a string in the episode).
    pub object_id: u32,
    /// Name of the object, e.g. `tv_10`.
    pub object_name: String,
    /// Habitat category name, e.g. `tv_monitor`.
    pub object_category: String,
    /// Surface area of the object's mesh, m².
    pub object_surface_area: f32,
    /// Where the goal counts as reached.
    pub view_points: Vec<ViewPoint>,
    /// Cameras of the goal images.
    pub image_goals: Vec<ImageGoal>,
    /// Keys this type does not know (e.g. `radius`, `room_id`), kept verbatim.
    #[serde(flatten)]
    pub extra: Extra,
}

/// The split file `{split}/{split}.json.gz`: `{"episodes": []}` for InstanceImageNav.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SplitFile {
    /// Episodes listed in the split file itself (none in InstanceImageNav datasets).
    #[serde(default)]
    pub episodes: Vec<Episode>,
    /// Goals listed in the split file itself (habitat does not write any).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub goals: BTreeMap<String, Goal>,
}

/// A content file `{split}/content/{scene}.json.gz`: the goals of one scene and its episodes.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SceneContent {
    /// Goals keyed `"<scene basename>_<goal_object_id>"`, sorted (deterministic output).
    pub goals: BTreeMap<String, Goal>,
    /// The scene's episodes.
    pub episodes: Vec<Episode>,
}

fn serialize_hfov<S: Serializer>(hfov: &f32, s: S) -> Result<S::Ok, S::Error> {
    if hfov.is_finite() && hfov.fract() == 0.0 && hfov.abs() < 1.0e9 {
        s.serialize_i64(*hfov as i64)
    } else {
        s.serialize_f32(*hfov)
    }
}

impl Episode {
    /// The scene's basename (the key of its content file and goal keys), see [`scene_basename`].
    pub fn scene_name(&self) -> &str {
        scene_basename(&self.scene_id)
    }

    /// Key of the goal in the content file's `goals` map: `"<scene basename>_<goal_object_id>"`.
    pub fn goal_key(&self) -> String {
        goal_key(self.scene_name(), &self.goal_object_id)
    }

    /// The goal object id as an integer, if `goal_object_id` is one.
    pub fn goal_object_id_u32(&self) -> Option<u32> {
        self.goal_object_id.parse().ok()
    }

    /// Start position as a vector, metres.
    pub fn start_position_vec(&self) -> Vec3 {
        Vec3::from_array(self.start_position)
    }

    /// Start heading, radians (0 faces −z, positive turns left), read from `start_rotation`
    /// assuming a rotation about +y (see [`yaw_from_rotation`]).
    pub fn start_yaw_rad(&self) -> f32 {
        yaw_from_rotation(self.start_rotation)
    }

    /// Sets `start_rotation` to a rotation about +y by `yaw_rad`.
    pub fn set_start_yaw_rad(&mut self, yaw_rad: f32) {
        self.start_rotation = rotation_from_yaw(yaw_rad);
    }

    /// The image the agent is shown, from its resolved goal.
    pub fn goal_image<'g>(&self, goal: &'g Goal) -> Option<&'g ImageGoal> {
        goal.image_goals.get(self.goal_image_id as usize)
    }
}

impl Goal {
    /// Object centre as a vector, metres.
    pub fn position_vec(&self) -> Vec3 {
        Vec3::from_array(self.position)
    }

    /// Positions of the view points, metres.
    pub fn view_point_positions(&self) -> impl Iterator<Item = Vec3> + '_ {
        self.view_points.iter().map(|v| v.position())
    }
}

impl ViewPoint {
    /// Position as a vector, metres.
    pub fn position(&self) -> Vec3 {
        Vec3::from_array(self.agent_state.position)
    }
}

impl AgentState {
    /// Rotation as a glam quaternion.
    pub fn quat(&self) -> Quat {
        Quat::from_array(self.rotation)
    }
}

impl ImageGoal {
    /// Camera position as a vector, metres.
    pub fn position_vec(&self) -> Vec3 {
        Vec3::from_array(self.position)
    }

    /// Camera rotation as a glam quaternion.
    pub fn quat(&self) -> Quat {
        Quat::from_array(self.rotation)
    }
}

/// The goal key `"<scene basename>_<object id>"`.
pub fn goal_key(scene_basename: &str, object_id: &str) -> String {
    format!("{scene_basename}_{object_id}")
}
