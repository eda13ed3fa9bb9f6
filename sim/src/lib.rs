//! The simulator core of ieve.
//!
//! Today this crate holds the headless renderer ([`render`]): a wgpu device (a real GPU when
//! there is one, Mesa's lavapipe or GL otherwise) that draws an [`ieve_scenes::Scene`] from a
//! pinhole camera into RGB, metric z-depth and instance-id images, with per-room frustum and
//! portal culling as its main speed lever on a CPU rasteriser.
//!
//! Later it will also hold the physics of the agent, navigation, episodes and metrics.
//!
//! Conventions (Habitat's): metres, right-handed, +y up; a camera looks along its local -z with
//! +y up and +x right.

pub mod baselines;
pub mod env;
pub mod episode;
pub mod metrics;
pub mod nav;
pub mod physics;
pub mod render;
pub mod sampling;

pub use render::{
    AdapterSummary, BackendChoice, BenchOptions, BenchReport, CameraSpec, CameraView, Frame,
    GpuScene, RenderError, Renderer, RendererOptions, bench, camera_pose,
};
