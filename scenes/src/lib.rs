//! Scenes for ieve: what the simulator renders and the robot moves in.
//!
//! - [`annotation`]: the semantic annotation (instances with category, oriented box, area and
//!   room; rooms with type and polygon; doorways), written as `<scene>.annotation.json`.
//! - [`scene`]: the in-memory [`Scene`], one triangle soup split into room [`Cell`]s joined by
//!   doorway [`Portal`]s, with textures and the annotation; built by [`SceneBuilder`].
//! - [`house`]: the procedural house generator (plan → structure → furniture), deterministic
//!   from a seed; [`splits`] names the seed ranges of the smoke/train/val/test splits.
//! - [`gltf_io`]: writes houses as glTF 2.0 binaries and loads any `.glb` + annotation;
//!   [`hm3d`] loads the HM3D-Semantics layout; [`floorplan`] draws a top-down picture.
//!
//! Data flows one way: seed → `House` → `.glb` + annotation on disk → `load_scene` → `Scene`.

pub mod annotation;
pub mod error;
pub mod floorplan;
pub mod gltf_io;
pub mod hm3d;
pub mod house;
pub mod scene;
pub mod splits;

pub use annotation::{Annotation, Category, Doorway, Instance, Obb, Room, RoomType};
pub use error::SceneError;
pub use gltf_io::load_scene;
pub use scene::{Aabb, Cell, Portal, Scene, SceneBuilder, Texture, Vertex};
pub use splits::Split;
