//! Habitat InstanceImageNav episodes: the dataset format of habitat-lab, read, validated and
//! written.
//!
//! - [`types`]: the serde types, field for field habitat's ([`Episode`], [`Goal`],
//!   [`ViewPoint`], [`ImageGoal`]) and the two file kinds ([`SplitFile`], [`SceneContent`]).
//! - [`EpisodeDataset`]: a split in memory; [`EpisodeDataset::read`] takes
//!   `{root}/{split}` or `{root}/{split}/{split}.json.gz` plus `content/{scene}.json.gz`, and
//!   [`EpisodeDataset::write`] writes that layout atomically and deterministically.
//! - [`Checks`]: validation beyond the structure (known scenes, annotations); every error
//!   ([`EpisodeError`]) names the file, the episode or goal, and the field.
//! - Helpers: [`scene_basename`], [`yaw_from_rotation`] / [`rotation_from_yaw`].
//!
//! Conventions are habitat's: metres, +y up, quaternions `[x, y, z, w]`, an agent with identity
//! rotation faces −z, and start rotations turn about +y only.

mod error;
mod io;
pub mod types;
mod validate;

pub use error::{EpisodeError, InvalidValue, JsonError, Location, Problem};
pub use io::{CONTENT_DIR, EXTENSION, EpisodeDataset};
pub use types::{
    AgentState, Episode, EpisodeInfo, Extra, Goal, ImageGoal, SceneContent, SplitFile, ViewPoint,
    goal_key,
};
pub use validate::{Checks, UNIT_TOLERANCE};

/// The scene's basename as habitat computes it (`basename(scene_id).split(".")[0]`): the name
/// of its content file and the prefix of its goal keys.
///
/// `"hm3d_v0.2/minival/00800-TEEsavR23oF/TEEsavR23oF.basis.glb"` → `"TEEsavR23oF"`,
/// `"scenes/val/val-003.glb"` → `"val-003"`.
pub fn scene_basename(scene_id: &str) -> &str {
    let file = scene_id.rsplit(['/', '\\']).next().unwrap_or(scene_id);
    file.split('.').next().unwrap_or(file)
}

/// Heading of a rotation about +y, radians in (−π, π]: 0 faces −z, positive turns left (seen
/// from above, counter-clockwise). Habitat's start rotation for heading θ is
/// `[0, sin(θ/2), 0, cos(θ/2)]`; any x and z components are ignored, `q` and `−q` give the same
/// heading.
pub fn yaw_from_rotation(rotation: [f32; 4]) -> f32 {
    let [_, y, _, w] = rotation;
    let yaw = 2.0 * y.atan2(w);
    wrap_angle(yaw)
}

/// Habitat's quaternion `[x, y, z, w]` = `[0, sin(θ/2), 0, cos(θ/2)]` for heading `yaw_rad`
/// (see [`yaw_from_rotation`]).
pub fn rotation_from_yaw(yaw_rad: f32) -> [f32; 4] {
    let (s, c) = (0.5 * yaw_rad).sin_cos();
    [0.0, s, 0.0, c]
}

/// An angle wrapped into (−π, π].
fn wrap_angle(a: f32) -> f32 {
    use std::f32::consts::{PI, TAU};
    let r = (a + PI).rem_euclid(TAU) - PI;
    if r <= -PI { r + TAU } else { r }
}
