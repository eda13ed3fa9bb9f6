//! The simulator core of ieve: everything between a loaded scene and an episode's metrics.
//!
//! - [`render`]: the headless wgpu renderer (a real GPU when there is one, Mesa's lavapipe or GL
//!   otherwise) drawing a scene from a pinhole camera into RGB, metric z-depth and instance ids,
//!   with room/portal culling as its speed lever on a CPU rasteriser.
//! - [`physics`]: the Stretch cylinder, velocity actions and Habitat's step rule on rapier's
//!   character controller. [`nav`]: the navigable grid, islands and fast-marching geodesics.
//! - [`episode`]: habitat-lab's InstanceImageNav files; [`sampling`] makes goals (view points,
//!   image goals) and episodes for a scene; [`metrics`]: DistanceToGoal → Success → SPL.
//! - [`preset`]: named specs (cameras, bodies) whose names stand for their numbers in JSON.
//! - [`env`]: one episode stepped by actions and observed; it owns (through `Arc`) its world
//!   and GPU scene. The agents and the episode loop that drives an `Env` live in `ieve-agent`.
//!
//! Data flows scene → (render, physics, nav) → sampling / env → metrics; nothing here depends on
//! an agent. Conventions (Habitat's): metres, right-handed, +y up; a camera looks along its
//! local −z with +y up and +x right.

pub mod env;
pub mod episode;
pub mod metrics;
pub mod nav;
pub mod physics;
pub mod preset;
pub mod render;
pub mod sampling;

pub use render::{
    AdapterSummary, BackendChoice, BenchOptions, BenchReport, CameraSpec, CameraView, Frame,
    GpuScene, RenderError, Renderer, RendererOptions, bench, camera_pose,
};
