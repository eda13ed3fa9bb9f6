//! The wgpu device, pipelines, per-size targets, scene upload and readback.

use std::borrow::Cow;
use std::collections::HashMap;
use std::num::NonZeroU64;
use std::ops::Range;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc;

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec2};
use ieve_scenes::{Aabb, Cell, Scene};
use serde::{Deserialize, Serialize};
use wgpu::util::DeviceExt;

use super::camera::{CameraSpec, CameraView};
use super::cull::{CullGraph, Rect};
use super::texture;
use super::{BackendChoice, Frame, RenderError, RendererOptions, SHADER_SOURCES};

/// Colour target: sRGB-encoded bytes written as plain unorm (the shader lights in gamma space;
/// a CPU rasteriser pays dearly for sRGB encoding on write).
const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// Material textures: sRGB-encoded texels (mips filtered in linear light on the CPU), sampled
/// as they are.
const MATERIAL_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
const IDS_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rg32Uint;
const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// Bytes per pixel of the colour and id targets.
const COLOR_BYTES_PX: u32 = 4;
const IDS_BYTES_PX: u32 = 8;
/// One camera's slot in the dynamic-offset uniform buffer (WebGPU's largest alignment).
const UNIFORM_STRIDE: u64 = 256;

static NEXT_RENDERER_ID: AtomicU64 = AtomicU64::new(1);

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct CameraUniform {
    clip_from_world: [[f32; 4]; 4],
    depth_row: [f32; 4],
}

/// Vertex stream 0, used by both pipelines.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct VertexPosition {
    position: [f32; 3],
    instance: u32,
}

/// Vertex stream 1, used by the colour pipeline only.
#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
struct VertexMaterial {
    /// The vertex's light, gamma-encoded (linear^(1/2.2)) bytes: it multiplies sRGB texels, so
    /// the product is the gamma encoding of albedo × light in linear light.
    light: [u8; 4],
    uv: [f32; 2],
    layer: u32,
}

const POSITION_ATTRIBUTES: [wgpu::VertexAttribute; 2] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Uint32];
const MATERIAL_ATTRIBUTES: [wgpu::VertexAttribute; 3] =
    wgpu::vertex_attr_array![2 => Unorm8x4, 3 => Float32x2, 4 => Uint32];

/// What the renderer runs on, as plain data.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct AdapterSummary {
    pub name: String,
    pub backend: String,
    pub device_type: String,
    pub driver: String,
    pub driver_info: String,
}

impl From<&wgpu::AdapterInfo> for AdapterSummary {
    fn from(info: &wgpu::AdapterInfo) -> Self {
        AdapterSummary {
            name: info.name.clone(),
            backend: format!("{:?}", info.backend),
            device_type: format!("{:?}", info.device_type),
            driver: info.driver.clone(),
            driver_info: info.driver_info.clone(),
        }
    }
}

/// A scene on the device: vertex and index buffers, the texture array and the cull graph.
/// Usable only with the [`Renderer`] that uploaded it.
pub struct GpuScene {
    renderer_id: u64,
    name: String,
    positions: wgpu::Buffer,
    materials: wgpu::Buffer,
    indices: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    cell_ranges: Vec<Range<u32>>,
    graph: CullGraph,
    triangle_count: u64,
    texture_size_px: u32,
}

impl GpuScene {
    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn triangle_count(&self) -> u64 {
        self.triangle_count
    }

    pub fn cell_count(&self) -> usize {
        self.cell_ranges.len()
    }

    /// Side of the texture array's layers, pixels.
    pub fn texture_size_px(&self) -> u32 {
        self.texture_size_px
    }

    /// Which cells frustum and portal culling keep for this camera (what the renderer draws
    /// with culling on).
    pub fn visible_cells(&self, camera: &CameraSpec, world_from_camera: Mat4) -> Vec<bool> {
        let clip_from_world = camera.clip_from_camera() * world_from_camera.inverse();
        self.graph
            .visible(
                clip_from_world,
                world_from_camera.w_axis.truncate(),
                pixel_ndc(camera),
            )
            .iter()
            .map(Option::is_some)
            .collect()
    }

    /// Draws for one camera: visible cells with their scissor rects, neighbours with the same
    /// rect merged. `visible = None` draws everything unscissored. Returns the triangle count.
    fn draw_list(
        &self,
        visible: Option<&[Option<Rect>]>,
        size_px: (u32, u32),
        out: &mut Vec<Draw>,
    ) -> u64 {
        out.clear();
        let mut triangles = 0u64;
        for (c, range) in self.cell_ranges.iter().enumerate() {
            if range.is_empty() {
                continue;
            }
            let scissor = match visible {
                None => None,
                Some(v) => match v[c].and_then(|r| scissor_px(&r, size_px)) {
                    None => continue,
                    Some(s) => s,
                },
            };
            triangles += u64::from(range.end - range.start) / 3;
            match out.last_mut() {
                Some(last) if last.indices.end == range.start && last.scissor == scissor => {
                    last.indices.end = range.end
                }
                _ => out.push(Draw {
                    indices: range.clone(),
                    scissor,
                }),
            }
        }
        triangles
    }
}

/// One draw call: an index range and its scissor rect (x, y, width, height in pixels; `None`
/// = the whole image).
#[derive(Clone, Debug, PartialEq)]
struct Draw {
    indices: Range<u32>,
    scissor: Option<[u32; 4]>,
}

/// Pixel scissor covering every pixel centre inside an NDC rect: `None` when no pixel centre
/// can lie inside, `Some(None)` for the whole image.
fn scissor_px(rect: &Rect, (width, height): (u32, u32)) -> Option<Option<[u32; 4]>> {
    if *rect == Rect::FULL {
        return Some(None);
    }
    let (w, h) = (width as f32, height as f32);
    let px = |ndc: f32, side: f32| ((ndc + 1.0) * 0.5 * side).clamp(0.0, side);
    let x0 = px(rect.min.x, w).floor() as u32;
    let x1 = px(rect.max.x, w).ceil() as u32;
    // NDC y points up, pixel rows go down.
    let y0 = px(-rect.max.y, h).floor() as u32;
    let y1 = px(-rect.min.y, h).ceil() as u32;
    if x1 <= x0 || y1 <= y0 {
        return None;
    }
    if (x0, y0, x1, y1) == (0, 0, width, height) {
        return Some(None);
    }
    Some(Some([x0, y0, x1 - x0, y1 - y0]))
}

fn pixel_ndc(camera: &CameraSpec) -> Vec2 {
    Vec2::new(2.0 / camera.width_px as f32, 2.0 / camera.height_px as f32)
}

/// Render targets and readback buffers of one image size, reused across frames.
struct Targets {
    color: wgpu::Texture,
    color_view: wgpu::TextureView,
    ids: wgpu::Texture,
    ids_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
    /// One per camera of this size in a batch; grown on demand.
    readbacks: Vec<Readback>,
}

struct Readback {
    ids: wgpu::Buffer,
    /// Created the first time colour is asked for.
    color: Option<wgpu::Buffer>,
}

/// Row pitch of a texture-to-buffer copy: `row_bytes` rounded up to wgpu's 256-byte alignment.
fn padded_row_bytes(row_bytes: u32) -> u32 {
    row_bytes.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT
}

/// The only place that strips row padding: the tight rows of a padded readback.
fn tight_rows(data: &[u8], row_bytes: u32, height: u32) -> impl Iterator<Item = &[u8]> {
    data.chunks(padded_row_bytes(row_bytes) as usize)
        .take(height as usize)
        .map(move |row| &row[..row_bytes as usize])
}

/// Per-camera state of one batched render.
struct Pending {
    size: (u32, u32),
    slot: usize,
    drawn_triangles: u64,
}

/// A headless renderer: one wgpu device, two pipelines, cached targets.
pub struct Renderer {
    id: u64,
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    culling: bool,
    max_texture_size_px: u32,
    camera_layout: wgpu::BindGroupLayout,
    scene_layout: wgpu::BindGroupLayout,
    color_pipeline: wgpu::RenderPipeline,
    depth_pipeline: wgpu::RenderPipeline,
    sampler: wgpu::Sampler,
    uniforms: wgpu::Buffer,
    uniform_slots: u64,
    uniform_bind_group: wgpu::BindGroup,
    uniform_bytes: Vec<u8>,
    targets: HashMap<(u32, u32), Targets>,
    draws: Vec<Draw>,
}

fn request_adapter(
    instance: &wgpu::Instance,
    power_preference: wgpu::PowerPreference,
    force_fallback_adapter: bool,
) -> Result<wgpu::Adapter, wgpu::RequestAdapterError> {
    pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        power_preference,
        force_fallback_adapter,
        compatible_surface: None,
        apply_limit_buckets: false,
    }))
}

fn is_gpu(device_type: wgpu::DeviceType) -> bool {
    matches!(
        device_type,
        wgpu::DeviceType::DiscreteGpu
            | wgpu::DeviceType::IntegratedGpu
            | wgpu::DeviceType::VirtualGpu
    )
}

/// A real GPU (high performance) if there is one, else the software fallback (lavapipe), else
/// whatever adapter exists (e.g. GL on llvmpipe).
fn pick_adapter(
    instance: &wgpu::Instance,
    options: &RendererOptions,
) -> Result<wgpu::Adapter, RenderError> {
    let mut tried = Vec::new();
    let mut candidate = None;
    if !options.software_only {
        match request_adapter(instance, wgpu::PowerPreference::HighPerformance, false) {
            Ok(a) if is_gpu(a.get_info().device_type) => return Ok(a),
            Ok(a) => candidate = Some(a),
            Err(e) => tried.push(format!("high-performance GPU: {e}")),
        }
    }
    match request_adapter(instance, wgpu::PowerPreference::None, true) {
        Ok(a) => return Ok(a),
        Err(e) => tried.push(format!("software fallback adapter: {e}")),
    }
    if let Some(a) = candidate {
        return Ok(a);
    }
    let all = pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()));
    let count = all.len();
    if let Some(a) = all
        .into_iter()
        .find(|a| !options.software_only || !is_gpu(a.get_info().device_type))
    {
        return Ok(a);
    }
    tried.push(format!(
        "{count} adapter(s) enumerated{}",
        if options.software_only && count > 0 {
            ", none of them software"
        } else {
            ""
        }
    ));
    if let Ok(b) = std::env::var("WGPU_BACKEND") {
        tried.push(format!("WGPU_BACKEND={b}"));
    }
    Err(RenderError::NoAdapter {
        tried: tried.join("; "),
    })
}

impl Renderer {
    /// Opens a headless device and builds the pipelines.
    #[expect(
        clippy::too_many_lines,
        reason = "wgpu's set-up: the device, then each pipeline's descriptors written out in full"
    )]
    pub fn new(options: &RendererOptions) -> Result<Renderer, RenderError> {
        let instance_of = |backends: Option<wgpu::Backends>| {
            let mut desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
            if let Some(b) = backends {
                desc.backends = b;
            }
            wgpu::Instance::new(desc)
        };
        let forced = match options.backend {
            BackendChoice::Auto => None,
            BackendChoice::Vulkan => Some(wgpu::Backends::VULKAN),
            BackendChoice::Gl => Some(wgpu::Backends::GL),
        };
        // Auto: Vulkan first, GL only where Vulkan has no adapter. An instance that includes GL
        // opens EGL, and EGL's teardown on a worker thread raced the exit handlers and crashed
        // finished runs at exit (issue 19). `WGPU_BACKEND` still decides when set.
        let vulkan_first = forced.is_none() && std::env::var_os("WGPU_BACKEND").is_none();
        let first = instance_of(if vulkan_first {
            Some(wgpu::Backends::VULKAN)
        } else {
            forced
        });
        let (_instance, adapter) = match pick_adapter(&first, options) {
            Ok(a) => (first, a),
            Err(RenderError::NoAdapter { tried }) if vulkan_first => {
                drop(first);
                let gl = instance_of(Some(wgpu::Backends::GL));
                match pick_adapter(&gl, options) {
                    Ok(a) => (gl, a),
                    Err(RenderError::NoAdapter { tried: gl_tried }) => {
                        return Err(RenderError::NoAdapter {
                            tried: format!("Vulkan: {tried}; GL: {gl_tried}"),
                        });
                    }
                    Err(e) => return Err(e),
                }
            }
            Err(e) => return Err(e),
        };
        let info = adapter.get_info();
        tracing::info!(
            "adapter: {} ({:?}, {:?}, {})",
            info.name,
            info.backend,
            info.device_type,
            info.driver_info
        );
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("ieve-sim renderer"),
            required_features: wgpu::Features::empty(),
            required_limits: adapter.limits(),
            memory_hints: wgpu::MemoryHints::Performance,
            ..Default::default()
        }))
        .map_err(|source| RenderError::RequestDevice {
            adapter: format!("{} ({:?})", info.name, info.backend),
            error: source,
        })?;

        let camera_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("camera"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: true,
                    min_binding_size: NonZeroU64::new(size_of::<CameraUniform>() as u64),
                },
                count: None,
            }],
        });
        let scene_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("scene materials"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2Array,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });

        let module = |name: &str| {
            let source = SHADER_SOURCES
                .iter()
                .find(|(n, _)| *n == name)
                .map(|(_, s)| *s)
                .unwrap_or_default();
            device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(name),
                source: wgpu::ShaderSource::Wgsl(Cow::Borrowed(source)),
            })
        };
        let color_module = module("color.wgsl");
        let depth_module = module("depth.wgsl");

        let primitive = wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::TriangleList,
            front_face: wgpu::FrontFace::Ccw,
            cull_mode: options.back_face_culling.then_some(wgpu::Face::Back),
            ..Default::default()
        };
        let depth_stencil = wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: wgpu::StencilState::default(),
            bias: wgpu::DepthBiasState::default(),
        };
        let position_stream = wgpu::VertexBufferLayout {
            array_stride: size_of::<VertexPosition>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &POSITION_ATTRIBUTES,
        };
        let material_stream = wgpu::VertexBufferLayout {
            array_stride: size_of::<VertexMaterial>() as u64,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &MATERIAL_ATTRIBUTES,
        };
        let target = |format| {
            Some(wgpu::ColorTargetState {
                format,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })
        };

        let color_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("color"),
            bind_group_layouts: &[Some(&camera_layout), Some(&scene_layout)],
            immediate_size: 0,
        });
        let color_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("color"),
            layout: Some(&color_layout),
            vertex: wgpu::VertexState {
                module: &color_module,
                entry_point: Some("vs_color"),
                compilation_options: Default::default(),
                buffers: &[Some(position_stream.clone()), Some(material_stream)],
            },
            primitive,
            depth_stencil: Some(depth_stencil.clone()),
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &color_module,
                entry_point: Some("fs_color"),
                compilation_options: Default::default(),
                targets: &[target(COLOR_FORMAT), target(IDS_FORMAT)],
            }),
            multiview_mask: None,
            cache: None,
        });
        let depth_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("depth"),
            bind_group_layouts: &[Some(&camera_layout)],
            immediate_size: 0,
        });
        let depth_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("depth"),
            layout: Some(&depth_layout),
            vertex: wgpu::VertexState {
                module: &depth_module,
                entry_point: Some("vs_depth"),
                compilation_options: Default::default(),
                buffers: &[Some(position_stream)],
            },
            primitive,
            depth_stencil: Some(depth_stencil),
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &depth_module,
                entry_point: Some("fs_depth"),
                compilation_options: Default::default(),
                targets: &[target(IDS_FORMAT)],
            }),
            multiview_mask: None,
            cache: None,
        });

        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("materials: trilinear, repeat"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            address_mode_w: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });

        let (uniforms, uniform_bind_group) = Self::uniform_buffer(&device, &camera_layout, 1);
        Ok(Renderer {
            id: NEXT_RENDERER_ID.fetch_add(1, Ordering::Relaxed),
            device,
            queue,
            info,
            culling: options.culling,
            max_texture_size_px: options.max_texture_size_px,
            camera_layout,
            scene_layout,
            color_pipeline,
            depth_pipeline,
            sampler,
            uniforms,
            uniform_slots: 1,
            uniform_bind_group,
            uniform_bytes: Vec::new(),
            targets: HashMap::new(),
            draws: Vec::new(),
        })
    }

    fn uniform_buffer(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        slots: u64,
    ) -> (wgpu::Buffer, wgpu::BindGroup) {
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("camera uniforms"),
            size: slots * UNIFORM_STRIDE,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("camera uniforms"),
            layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &buffer,
                    offset: 0,
                    size: NonZeroU64::new(size_of::<CameraUniform>() as u64),
                }),
            }],
        });
        (buffer, bind_group)
    }

    /// The adapter the renderer runs on.
    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.info
    }

    /// The adapter as plain data.
    pub fn adapter_summary(&self) -> AdapterSummary {
        AdapterSummary::from(&self.info)
    }

    /// Turns culling on or off for later renders (off draws every cell: for checks).
    pub fn set_culling(&mut self, on: bool) {
        self.culling = on;
    }

    pub fn culling(&self) -> bool {
        self.culling
    }

    /// Uploads a scene once: vertex/index buffers and the material texture array.
    #[expect(
        clippy::too_many_lines,
        reason = "wgpu's upload: each buffer and the texture array's descriptors written out in full"
    )]
    pub fn upload(&self, scene: &Scene) -> Result<GpuScene, RenderError> {
        let invalid = |why: String| RenderError::InvalidScene(format!("{}: {why}", scene.name));
        let vertex_count = scene.vertices.len();
        if !scene.indices.len().is_multiple_of(3) {
            return Err(invalid(format!(
                "{} indices is not a multiple of 3",
                scene.indices.len()
            )));
        }
        if let Some((i, &v)) = scene
            .indices
            .iter()
            .enumerate()
            .find(|&(_, &v)| v as usize >= vertex_count)
        {
            return Err(invalid(format!(
                "index {i} names vertex {v} of {vertex_count}"
            )));
        }
        let cells: Vec<Cell> = if scene.cells.is_empty() {
            let mut bounds = Aabb::EMPTY;
            for v in &scene.vertices {
                bounds.grow(v.position);
            }
            vec![Cell {
                name: "all".into(),
                indices: 0..scene.indices.len() as u32,
                bounds,
                interior: None,
            }]
        } else {
            scene.cells.clone()
        };
        for (c, cell) in cells.iter().enumerate() {
            let r = &cell.indices;
            if r.start > r.end
                || r.end as usize > scene.indices.len()
                || !r.start.is_multiple_of(3)
                || !r.end.is_multiple_of(3)
            {
                return Err(invalid(format!(
                    "cell {c} ({}) has index range {r:?} (indices: {})",
                    cell.name,
                    scene.indices.len()
                )));
            }
        }
        let mut starts: Vec<&Range<u32>> = cells.iter().map(|c| &c.indices).collect();
        starts.sort_by_key(|r| r.start);
        if let Some(w) = starts.windows(2).find(|w| w[0].end > w[1].start) {
            return Err(invalid(format!(
                "cells' index ranges {:?} and {:?} overlap",
                w[0], w[1]
            )));
        }
        for (p, portal) in scene.portals.iter().enumerate() {
            if portal.cells.iter().any(|&c| c as usize >= cells.len()) {
                return Err(invalid(format!(
                    "portal {p} joins cells {:?} of {}",
                    portal.cells,
                    cells.len()
                )));
            }
        }
        let texture_count = scene.textures.len();
        if texture_count > 0
            && let Some((i, v)) = scene
                .vertices
                .iter()
                .enumerate()
                .find(|(_, v)| v.texture as usize >= texture_count)
        {
            return Err(invalid(format!(
                "vertex {i} uses texture {} of {texture_count}",
                v.texture
            )));
        }

        let limits = self.device.limits();
        let layers = texture_count.max(1);
        // Two layers at least: GL treats a one-layer array as a plain 2D texture.
        let allocated_layers = layers.max(2) as u32;
        if allocated_layers > limits.max_texture_array_layers {
            return Err(invalid(format!(
                "{texture_count} textures exceed the device's {} texture array layers",
                limits.max_texture_array_layers
            )));
        }
        let size = texture::layer_size(
            &scene.textures,
            self.max_texture_size_px
                .min(limits.max_texture_dimension_2d),
        );
        let mip_levels = texture::mip_count(size);
        let array = self.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("materials"),
            size: wgpu::Extent3d {
                width: size,
                height: size,
                depth_or_array_layers: allocated_layers,
            },
            mip_level_count: mip_levels,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: MATERIAL_FORMAT,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
            view_formats: &[],
        });
        let white = texture::white(4);
        for layer in 0..allocated_layers as usize {
            let (tex, index) = match scene.textures.get(layer) {
                Some(t) => (t, layer),
                None => (scene.textures.first().unwrap_or(&white), 0),
            };
            for (level, data) in texture::mip_chain(tex, index, size)?.iter().enumerate() {
                let side = (size >> level).max(1);
                self.queue.write_texture(
                    wgpu::TexelCopyTextureInfo {
                        texture: &array,
                        mip_level: level as u32,
                        origin: wgpu::Origin3d {
                            x: 0,
                            y: 0,
                            z: layer as u32,
                        },
                        aspect: wgpu::TextureAspect::All,
                    },
                    data,
                    wgpu::TexelCopyBufferLayout {
                        offset: 0,
                        bytes_per_row: Some(side * COLOR_BYTES_PX),
                        rows_per_image: Some(side),
                    },
                    wgpu::Extent3d {
                        width: side,
                        height: side,
                        depth_or_array_layers: 1,
                    },
                );
            }
        }
        let array_view = array.create_view(&wgpu::TextureViewDescriptor {
            label: Some("materials"),
            dimension: Some(wgpu::TextureViewDimension::D2Array),
            ..Default::default()
        });
        let bind_group = self.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("scene materials"),
            layout: &self.scene_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(&array_view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&self.sampler),
                },
            ],
        });

        // Never create empty buffers: pad with one zero element.
        let mut positions: Vec<VertexPosition> = scene
            .vertices
            .iter()
            .map(|v| VertexPosition {
                position: v.position.to_array(),
                instance: v.instance,
            })
            .collect();
        let gamma = |x: f32| (x.clamp(0.0, 1.0).powf(1.0 / 2.2) * 255.0).round() as u8;
        let mut materials: Vec<VertexMaterial> = scene
            .vertices
            .iter()
            .map(|v| VertexMaterial {
                light: [gamma(v.light.x), gamma(v.light.y), gamma(v.light.z), 255],
                uv: v.uv.to_array(),
                layer: if texture_count == 0 { 0 } else { v.texture },
            })
            .collect();
        if positions.is_empty() {
            positions.push(VertexPosition::zeroed());
            materials.push(VertexMaterial::zeroed());
        }
        // Within each cell, triangles go to the device in reverse order: furniture and small
        // objects, usually added after the room's shell, then come first and the early depth
        // test skips shading the floor and walls behind them (~10% on lavapipe). Culling on or
        // off draws the same order, so results do not depend on culling.
        let mut indices = scene.indices.clone();
        for c in &cells {
            let range = c.indices.start as usize..c.indices.end as usize;
            let triangles: &mut [[u32; 3]] = bytemuck::cast_slice_mut(&mut indices[range]);
            triangles.reverse();
        }
        if indices.is_empty() {
            indices.extend_from_slice(&[0, 0, 0]);
        }
        let buffer = |label: &str, contents: &[u8], usage| {
            self.device
                .create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents,
                    usage,
                })
        };
        Ok(GpuScene {
            renderer_id: self.id,
            name: scene.name.clone(),
            positions: buffer(
                "vertex positions",
                bytemuck::cast_slice(&positions),
                wgpu::BufferUsages::VERTEX,
            ),
            materials: buffer(
                "vertex materials",
                bytemuck::cast_slice(&materials),
                wgpu::BufferUsages::VERTEX,
            ),
            indices: buffer(
                "indices",
                bytemuck::cast_slice(&indices),
                wgpu::BufferUsages::INDEX,
            ),
            bind_group,
            cell_ranges: cells.iter().map(|c| c.indices.clone()).collect(),
            graph: CullGraph::new(&cells, &scene.portals),
            triangle_count: scene.triangle_count() as u64,
            texture_size_px: size,
        })
    }

    /// Renders one camera. `want_rgb = false` draws depth and ids only (cheaper).
    pub fn render(
        &mut self,
        scene: &GpuScene,
        camera: &CameraSpec,
        world_from_camera: Mat4,
        want_rgb: bool,
    ) -> Result<Frame, RenderError> {
        let mut frame = Frame::default();
        self.render_into(scene, camera, world_from_camera, want_rgb, &mut frame)?;
        Ok(frame)
    }

    /// [`Self::render`] into an existing frame, reusing its buffers (no per-frame allocation).
    pub fn render_into(
        &mut self,
        scene: &GpuScene,
        camera: &CameraSpec,
        world_from_camera: Mat4,
        want_rgb: bool,
        frame: &mut Frame,
    ) -> Result<(), RenderError> {
        let view = CameraView {
            camera: *camera,
            world_from_camera,
        };
        self.render_views(scene, &[view], want_rgb, std::slice::from_mut(frame))
    }

    /// Renders several cameras in one submission and one readback wait; frames come back in
    /// the order of `views`.
    pub fn render_batch(
        &mut self,
        scene: &GpuScene,
        views: &[CameraView],
        want_rgb: bool,
    ) -> Result<Vec<Frame>, RenderError> {
        let mut frames = Vec::new();
        self.render_batch_into(scene, views, want_rgb, &mut frames)?;
        Ok(frames)
    }

    /// [`Self::render_batch`] into existing frames (resized to `views.len()`), reusing their
    /// buffers.
    pub fn render_batch_into(
        &mut self,
        scene: &GpuScene,
        views: &[CameraView],
        want_rgb: bool,
        frames: &mut Vec<Frame>,
    ) -> Result<(), RenderError> {
        frames.resize_with(views.len(), Frame::default);
        self.render_views(scene, views, want_rgb, frames)
    }

    #[expect(
        clippy::too_many_lines,
        reason = "one render pass per view, its descriptors and the readback written out in full"
    )]
    fn render_views(
        &mut self,
        scene: &GpuScene,
        views: &[CameraView],
        want_rgb: bool,
        frames: &mut [Frame],
    ) -> Result<(), RenderError> {
        if scene.renderer_id != self.id {
            return Err(RenderError::ForeignScene);
        }
        if views.is_empty() {
            return Ok(());
        }
        let max_side = self.device.limits().max_texture_dimension_2d;
        for v in views {
            v.camera.validate()?;
            // A NaN pose (a NaN yaw) would draw nothing: an all-black frame at the far depth.
            if !v.world_from_camera.is_finite() {
                return Err(RenderError::InvalidCamera(format!(
                    "the camera pose is not finite (a NaN or infinite position or angle): {}",
                    v.world_from_camera
                )));
            }
            if v.camera.width_px > max_side || v.camera.height_px > max_side {
                return Err(RenderError::InvalidCamera(format!(
                    "image size {}×{} px exceeds the device's {max_side} px",
                    v.camera.width_px, v.camera.height_px
                )));
            }
        }

        // Camera uniforms, one 256-byte slot each, written in one call.
        let slots = views.len() as u64;
        if slots > self.uniform_slots {
            let grown = slots.next_power_of_two();
            (self.uniforms, self.uniform_bind_group) =
                Self::uniform_buffer(&self.device, &self.camera_layout, grown);
            self.uniform_slots = grown;
        }
        self.uniform_bytes.clear();
        self.uniform_bytes
            .resize((slots * UNIFORM_STRIDE) as usize, 0);
        let mut clip_from_worlds = Vec::with_capacity(views.len());
        for (i, v) in views.iter().enumerate() {
            let view_from_world = v.world_from_camera.inverse();
            let clip_from_world = v.camera.clip_from_camera() * view_from_world;
            let uniform = CameraUniform {
                clip_from_world: clip_from_world.to_cols_array_2d(),
                depth_row: (-view_from_world.row(2)).to_array(),
            };
            let at = i * UNIFORM_STRIDE as usize;
            self.uniform_bytes[at..at + size_of::<CameraUniform>()]
                .copy_from_slice(bytemuck::bytes_of(&uniform));
            clip_from_worlds.push(clip_from_world);
        }
        self.queue
            .write_buffer(&self.uniforms, 0, &self.uniform_bytes);

        // Targets per size and a readback slot per camera.
        let mut pending = Vec::with_capacity(views.len());
        let mut used: HashMap<(u32, u32), usize> = HashMap::new();
        for v in views {
            let size = (v.camera.width_px, v.camera.height_px);
            let slot = used.entry(size).or_insert(0);
            pending.push(Pending {
                size,
                slot: *slot,
                drawn_triangles: 0,
            });
            *slot += 1;
        }
        for (&size, &count) in &used {
            self.ensure_targets(size, count, want_rgb);
        }

        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("render batch"),
            });
        let mut draws = std::mem::take(&mut self.draws);
        for (i, ((v, p), clip_from_world)) in views
            .iter()
            .zip(&mut pending)
            .zip(&clip_from_worlds)
            .enumerate()
        {
            let visible = self.culling.then(|| {
                scene.graph.visible(
                    *clip_from_world,
                    v.world_from_camera.w_axis.truncate(),
                    pixel_ndc(&v.camera),
                )
            });
            p.drawn_triangles = scene.draw_list(visible.as_deref(), p.size, &mut draws);
            let Some(t) = self.targets.get(&p.size) else {
                continue;
            };
            let ids_attachment = Some(wgpu::RenderPassColorAttachment {
                view: &t.ids_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            });
            let color_attachment = Some(wgpu::RenderPassColorAttachment {
                view: &t.color_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLACK),
                    store: wgpu::StoreOp::Store,
                },
            });
            let with_color = [color_attachment, ids_attachment.clone()];
            let ids_only = [ids_attachment];
            {
                let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("camera"),
                    color_attachments: if want_rgb { &with_color } else { &ids_only },
                    depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                        view: &t.depth_view,
                        depth_ops: Some(wgpu::Operations {
                            load: wgpu::LoadOp::Clear(1.0),
                            store: wgpu::StoreOp::Discard,
                        }),
                        stencil_ops: None,
                    }),
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
                if !draws.is_empty() {
                    let offset = (i as u64 * UNIFORM_STRIDE) as u32;
                    if want_rgb {
                        pass.set_pipeline(&self.color_pipeline);
                        pass.set_bind_group(1, &scene.bind_group, &[]);
                        pass.set_vertex_buffer(1, scene.materials.slice(..));
                    } else {
                        pass.set_pipeline(&self.depth_pipeline);
                    }
                    pass.set_bind_group(0, &self.uniform_bind_group, &[offset]);
                    pass.set_vertex_buffer(0, scene.positions.slice(..));
                    pass.set_index_buffer(scene.indices.slice(..), wgpu::IndexFormat::Uint32);
                    let mut scissored = false;
                    for d in &draws {
                        match d.scissor {
                            Some([x, y, w, h]) => {
                                pass.set_scissor_rect(x, y, w, h);
                                scissored = true;
                            }
                            None if scissored => {
                                pass.set_scissor_rect(0, 0, p.size.0, p.size.1);
                                scissored = false;
                            }
                            None => {}
                        }
                        pass.draw_indexed(d.indices.clone(), 0, 0..1);
                    }
                }
            }
            let rb = &t.readbacks[p.slot];
            let extent = wgpu::Extent3d {
                width: p.size.0,
                height: p.size.1,
                depth_or_array_layers: 1,
            };
            let copy = |encoder: &mut wgpu::CommandEncoder,
                        texture: &wgpu::Texture,
                        buffer: &wgpu::Buffer,
                        bytes_px: u32| {
                encoder.copy_texture_to_buffer(
                    wgpu::TexelCopyTextureInfo {
                        texture,
                        mip_level: 0,
                        origin: wgpu::Origin3d::ZERO,
                        aspect: wgpu::TextureAspect::All,
                    },
                    wgpu::TexelCopyBufferInfo {
                        buffer,
                        layout: wgpu::TexelCopyBufferLayout {
                            offset: 0,
                            bytes_per_row: Some(padded_row_bytes(p.size.0 * bytes_px)),
                            rows_per_image: Some(p.size.1),
                        },
                    },
                    extent,
                );
            };
            copy(&mut encoder, &t.ids, &rb.ids, IDS_BYTES_PX);
            if want_rgb && let Some(color) = &rb.color {
                copy(&mut encoder, &t.color, color, COLOR_BYTES_PX);
            }
        }
        self.draws = draws;
        self.queue.submit([encoder.finish()]);
        self.read_back(views, &pending, want_rgb, frames)
    }

    /// Makes sure targets of `size` exist with `count` readback slots (with colour buffers
    /// when `want_rgb`).
    fn ensure_targets(&mut self, size: (u32, u32), count: usize, want_rgb: bool) {
        let device = &self.device;
        let (width, height) = size;
        let targets = self.targets.entry(size).or_insert_with(|| {
            let extent = wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            };
            let texture = |label, format, usage| {
                device.create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: extent,
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
            };
            let copyable = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
            let color = texture("color target", COLOR_FORMAT, copyable);
            let ids = texture("depth+id target", IDS_FORMAT, copyable);
            let depth = texture(
                "z-test buffer",
                DEPTH_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            );
            Targets {
                color_view: color.create_view(&Default::default()),
                ids_view: ids.create_view(&Default::default()),
                depth_view: depth.create_view(&Default::default()),
                color,
                ids,
                readbacks: Vec::new(),
            }
        });
        let readback = |label, bytes_px: u32| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: u64::from(padded_row_bytes(width * bytes_px)) * u64::from(height),
                usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        while targets.readbacks.len() < count {
            targets.readbacks.push(Readback {
                ids: readback("depth+id readback", IDS_BYTES_PX),
                color: None,
            });
        }
        if want_rgb {
            for rb in &mut targets.readbacks[..count] {
                if rb.color.is_none() {
                    rb.color = Some(readback("color readback", COLOR_BYTES_PX));
                }
            }
        }
    }

    /// Maps every readback buffer of the batch, waits once, decodes, unmaps.
    fn read_back(
        &self,
        views: &[CameraView],
        pending: &[Pending],
        want_rgb: bool,
        frames: &mut [Frame],
    ) -> Result<(), RenderError> {
        let (tx, rx) = mpsc::channel();
        let mut buffers: Vec<(&wgpu::Buffer, Option<&wgpu::Buffer>)> = Vec::new();
        for p in pending {
            let Some(t) = self.targets.get(&p.size) else {
                return Err(RenderError::MapLost);
            };
            let rb = &t.readbacks[p.slot];
            let color = if want_rgb { rb.color.as_ref() } else { None };
            for b in std::iter::once(&rb.ids).chain(color) {
                let tx = tx.clone();
                b.map_async(wgpu::MapMode::Read, .., move |r| {
                    let _ = tx.send(r);
                });
            }
            buffers.push((&rb.ids, color));
        }
        drop(tx);
        self.device.poll(wgpu::PollType::wait_indefinitely())?;
        let mut mapped = 0;
        while let Ok(r) = rx.try_recv() {
            r?;
            mapped += 1;
        }
        let expected: usize = buffers.iter().map(|(_, c)| 1 + c.is_some() as usize).sum();
        if mapped != expected {
            return Err(RenderError::MapLost);
        }

        let mut result = Ok(());
        for (((v, p), (ids, color)), frame) in views.iter().zip(pending).zip(&buffers).zip(frames) {
            result = decode(&v.camera, p, ids, *color, frame);
            if result.is_err() {
                break;
            }
        }
        for (ids, color) in &buffers {
            ids.unmap();
            if let Some(c) = color {
                c.unmap();
            }
        }
        result
    }
}

/// Turns mapped readbacks into `frame`: depth bits → clipped metres, ids, RGBA → RGB.
fn decode(
    camera: &CameraSpec,
    pending: &Pending,
    ids: &wgpu::Buffer,
    color: Option<&wgpu::Buffer>,
    frame: &mut Frame,
) -> Result<(), RenderError> {
    let (width, height) = pending.size;
    let pixels = (width * height) as usize;
    let (min, max) = (camera.depth_min_m, camera.depth_max_m);
    frame.width = width;
    frame.height = height;
    frame.drawn_triangles = pending.drawn_triangles;
    frame.depth_m.resize(pixels, 0.0);
    frame.instance.resize(pixels, 0);
    {
        let data = ids.get_mapped_range(..)?;
        let rows_out = frame
            .depth_m
            .chunks_exact_mut(width as usize)
            .zip(frame.instance.chunks_exact_mut(width as usize));
        for (row, (depth_row, id_row)) in
            tight_rows(&data, width * IDS_BYTES_PX, height).zip(rows_out)
        {
            for ((px, d), id) in row.chunks_exact(8).zip(depth_row).zip(id_row) {
                let z = f32::from_bits(u32::from_ne_bytes([px[0], px[1], px[2], px[3]]));
                // Cleared pixels hold 0 (no surface); a drawn surface lies beyond the near plane.
                *d = if z > 0.0 { z.clamp(min, max) } else { max };
                *id = u32::from_ne_bytes([px[4], px[5], px[6], px[7]]);
            }
        }
    }
    match color {
        Some(buffer) => {
            let data = buffer.get_mapped_range(..)?;
            let rgb = frame.rgb.get_or_insert_with(Vec::new);
            rgb.resize(pixels * 3, 0);
            for (row, out) in tight_rows(&data, width * COLOR_BYTES_PX, height)
                .zip(rgb.chunks_exact_mut(width as usize * 3))
            {
                rgba_to_rgb(row, out);
            }
        }
        None => frame.rgb = None,
    }
    Ok(())
}

/// Drops every fourth byte, four pixels (16 → 12 bytes) at a time with 32-bit shifts.
fn rgba_to_rgb(rgba: &[u8], rgb: &mut [u8]) {
    let mut src = rgba.chunks_exact(16);
    let mut dst = rgb.chunks_exact_mut(12);
    let word = |s: &[u8], i: usize| u32::from_le_bytes([s[i], s[i + 1], s[i + 2], s[i + 3]]);
    for (s, d) in (&mut src).zip(&mut dst) {
        let (p0, p1, p2, p3) = (word(s, 0), word(s, 4), word(s, 8), word(s, 12));
        d[0..4].copy_from_slice(&((p0 & 0x00ff_ffff) | (p1 << 24)).to_le_bytes());
        d[4..8].copy_from_slice(&(((p1 >> 8) & 0xffff) | (p2 << 16)).to_le_bytes());
        d[8..12].copy_from_slice(&(((p2 >> 16) & 0xff) | (p3 << 8)).to_le_bytes());
    }
    for (s, d) in src
        .remainder()
        .chunks_exact(4)
        .zip(dst.into_remainder().chunks_exact_mut(3))
    {
        d.copy_from_slice(&s[..3]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rgba_becomes_rgb() {
        let rgba: Vec<u8> = (0..4 * 7).map(|i| i as u8).collect();
        let mut rgb = vec![0; 3 * 7];
        rgba_to_rgb(&rgba, &mut rgb);
        let want: Vec<u8> = (0..4 * 7).filter(|i| i % 4 != 3).map(|i| i as u8).collect();
        assert_eq!(rgb, want);
    }

    #[test]
    fn scissor_covers_every_pixel_centre_in_the_rect() {
        let size = (100, 50);
        assert_eq!(scissor_px(&Rect::FULL, size), Some(None));
        let r = Rect {
            min: Vec2::new(-0.5, 0.0),
            max: Vec2::new(0.1, 0.5),
        };
        // x: NDC [-0.5, 0.1] → px [25, 55]; y: NDC [0, 0.5] → rows [12.5, 25].
        assert_eq!(scissor_px(&r, size), Some(Some([25, 12, 30, 13])));
        let outside = Rect {
            min: Vec2::new(1.5, 0.0),
            max: Vec2::new(2.0, 0.5),
        };
        assert_eq!(scissor_px(&outside, size), None);
        let huge = Rect {
            min: Vec2::splat(-3.0),
            max: Vec2::splat(3.0),
        };
        assert_eq!(scissor_px(&huge, size), Some(None));
    }

    #[test]
    fn padding_is_stripped() {
        assert_eq!(padded_row_bytes(1920), 2048);
        assert_eq!(padded_row_bytes(2048), 2048);
        let (row, pad) = (3usize, padded_row_bytes(3) as usize);
        let mut data = vec![9u8; pad * 2];
        data[..row].copy_from_slice(&[1, 2, 3]);
        data[pad..pad + row].copy_from_slice(&[4, 5, 6]);
        let rows: Vec<&[u8]> = tight_rows(&data, 3, 2).collect();
        assert_eq!(rows, [&[1u8, 2, 3][..], &[4, 5, 6][..]]);
    }
}
