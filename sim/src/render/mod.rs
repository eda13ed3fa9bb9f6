//! Headless rendering of a [`Scene`](ieve_scenes::Scene): RGB, z-depth and instance ids.
//!
//! - [`CameraSpec`] is plain serde data (size, hfov, depth clip range); [`camera_pose`] builds a
//!   world_from_camera matrix from position, yaw and pitch with Habitat's conventions. The
//!   projection is the standard pinhole: f = (W/2)/tan(hfov/2), principal point
//!   ((W-1)/2, (H-1)/2) in pixel indices, near [`NEAR_M`], far [`FAR_M`].
//! - [`Renderer::new`] opens a headless device: a real GPU when there is one, else Mesa's
//!   lavapipe (Vulkan on the CPU), else GL. `WGPU_BACKEND=vulkan|gl` is honoured.
//! - [`Renderer::upload`] turns a scene into a [`GpuScene`] once: two vertex streams (position +
//!   instance for every pass; normal, uv, layer for colour), indices, and one texture array
//!   (every texture resampled to one square power-of-two size, full mip chain filtered in
//!   linear light on the CPU, trilinear + repeat sampler).
//! - [`Renderer::render`] / [`Renderer::render_into`] / [`Renderer::render_batch`] draw into
//!   targets cached per image size and read back a [`Frame`]. Depth and ids go through an
//!   `Rg32Uint` colour target (f32 bits of the view-space depth, instance id), which works on
//!   Vulkan and GL alike; a hardware depth buffer does the z-test only. The colour target is
//!   drawn only when asked for; its lighting is the scene's per-vertex light (baked by the house
//!   generator, [`ieve_scenes::Vertex::light`]), uploaded gamma-encoded and multiplied into the
//!   sRGB texels: (albedo·light)^(1/2.2) = albedo^(1/2.2)·light^(1/2.2), so the shading is in
//!   linear light and no per-pixel sRGB decode or encode is paid on a CPU rasteriser.
//! - Cells (rooms) are frustum-culled and portal-culled, and cells seen through doorways are
//!   scissored to the doorway's screen rect; both are exact in effect (see `cull`).
//! - [`bench`] measures frames per second per process and per machine.

mod bench;
mod camera;
mod cull;
mod renderer;
mod texture;

pub use bench::{BenchOptions, BenchReport, bench};
pub use camera::{
    CameraPreset, CameraSpec, CameraView, FAR_M, MAX_SIDE_PX, NEAR_M, camera_pose,
    opt_spec_or_preset, spec_or_preset,
};
pub use renderer::{AdapterSummary, GpuScene, Renderer};

use serde::{Deserialize, Serialize};

/// The WGSL sources of the two pipelines, by file name (for validation without a GPU).
pub const SHADER_SOURCES: &[(&str, &str)] = &[
    ("color.wgsl", include_str!("shaders/color.wgsl")),
    ("depth.wgsl", include_str!("shaders/depth.wgsl")),
];

/// The install line for a software renderer, quoted by [`RenderError::NoAdapter`].
pub const SOFTWARE_RENDERER_HINT: &str = "apt-get install -y mesa-vulkan-drivers libvulkan1";

/// Everything that can go wrong while rendering.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error(
        "no graphics adapter found ({tried}); for CPU rendering install Mesa's lavapipe: \
         `{SOFTWARE_RENDERER_HINT}`"
    )]
    NoAdapter { tried: String },
    #[error("requesting a device from adapter {adapter:?} failed: {error}")]
    RequestDevice {
        adapter: String,
        error: wgpu::RequestDeviceError,
    },
    #[error("invalid camera: {0}")]
    InvalidCamera(String),
    #[error("invalid scene: {0}")]
    InvalidScene(String),
    #[error("this GpuScene was uploaded by another Renderer")]
    ForeignScene,
    #[error("waiting for the device failed: {0}")]
    Poll(#[from] wgpu::PollError),
    #[error("mapping a readback buffer failed: {0}")]
    Map(#[from] wgpu::BufferAsyncError),
    #[error("reading a mapped readback buffer failed: {0}")]
    MapRange(#[from] wgpu::MapRangeError),
    #[error("readback callback was dropped before it ran")]
    MapLost,
    #[error("benchmark: {0}")]
    Bench(String),
}

/// Which wgpu backends the renderer may use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BackendChoice {
    /// Vulkan, and GL only where Vulkan has no adapter; `WGPU_BACKEND` decides when set.
    #[default]
    Auto,
    Vulkan,
    Gl,
}

/// How to open the renderer.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct RendererOptions {
    pub backend: BackendChoice,
    /// Skip real GPUs and use a software adapter (lavapipe, llvmpipe).
    pub software_only: bool,
    /// Frustum and portal culling of cells (exact in effect; off only for checks).
    pub culling: bool,
    /// Skip back faces (counter-clockwise front faces). Exact for closed meshes; turn off for
    /// scenes with single-sided open surfaces that are seen from behind.
    pub back_face_culling: bool,
    /// Side of the texture array's layers: the largest scene texture rounded up to a power of
    /// two, capped at this.
    pub max_texture_size_px: u32,
}

impl Default for RendererOptions {
    fn default() -> Self {
        RendererOptions {
            backend: BackendChoice::Auto,
            software_only: false,
            culling: true,
            back_face_culling: true,
            max_texture_size_px: 512,
        }
    }
}

/// One rendered image set, rows top to bottom.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    /// RGB8, sRGB, `width * height * 3` bytes; `None` when colour was not asked for.
    pub rgb: Option<Vec<u8>>,
    /// z-depth along the optical axis, metres, clipped to the camera's [min, max]; pixels that
    /// see no surface hold max.
    pub depth_m: Vec<f32>,
    /// Instance id per pixel; 0 = no instance or no surface.
    pub instance: Vec<u32>,
    /// Triangles submitted for this frame after culling (before back-face culling).
    pub drawn_triangles: u64,
}

impl Frame {
    /// Depth at pixel (col, row), metres.
    pub fn depth_at(&self, col: u32, row: u32) -> f32 {
        self.depth_m[(row * self.width + col) as usize]
    }

    /// Instance id at pixel (col, row).
    pub fn instance_at(&self, col: u32, row: u32) -> u32 {
        self.instance[(row * self.width + col) as usize]
    }

    /// RGB at pixel (col, row), if colour was rendered.
    pub fn rgb_at(&self, col: u32, row: u32) -> Option<[u8; 3]> {
        let i = ((row * self.width + col) * 3) as usize;
        self.rgb.as_ref().map(|c| [c[i], c[i + 1], c[i + 2]])
    }
}
