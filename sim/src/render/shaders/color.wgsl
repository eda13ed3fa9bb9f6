// Textured pass: colour (texture array of sRGB-encoded texels, trilinear, times the vertex's
// baked light, which arrives gamma-encoded: (albedo·light)^(1/2.2) = albedo^(1/2.2)·light^(1/2.2),
// so the product is shaded in linear light and the target holds sRGB bytes without a per-pixel
// encode) plus z-depth and instance id into an Rg32Uint target.

struct Camera {
    clip_from_world: mat4x4<f32>,
    // depth_m = dot(depth_row, vec4(p, 1)): minus the third row of view_from_world.
    depth_row: vec4<f32>,
}

@group(0) @binding(0) var<uniform> camera: Camera;
@group(1) @binding(0) var materials: texture_2d_array<f32>;
@group(1) @binding(1) var material_sampler: sampler;

struct VsOut {
    @builtin(position) @invariant clip: vec4<f32>,
    @location(0) depth_m: f32,
    @location(1) @interpolate(flat, either) instance: u32,
    @location(2) uv: vec2<f32>,
    @location(3) @interpolate(flat, either) layer: u32,
    @location(4) light: vec3<f32>,
}

@vertex
fn vs_color(
    @location(0) position: vec3<f32>,
    @location(1) instance: u32,
    @location(2) light: vec4<f32>,
    @location(3) uv: vec2<f32>,
    @location(4) layer: u32,
) -> VsOut {
    let p = vec4<f32>(position, 1.0);
    var out: VsOut;
    out.clip = camera.clip_from_world * p;
    out.depth_m = dot(camera.depth_row, p);
    out.instance = instance;
    out.uv = uv;
    out.layer = layer;
    out.light = light.rgb;
    return out;
}

struct FsOut {
    @location(0) color: vec4<f32>,
    @location(1) ids: vec2<u32>,
}

@fragment
fn fs_color(in: VsOut) -> FsOut {
    let albedo = textureSample(materials, material_sampler, in.uv, in.layer).rgb;
    var out: FsOut;
    out.color = vec4<f32>(min(albedo * in.light, vec3<f32>(1.0)), 1.0);
    out.ids = vec2<u32>(bitcast<u32>(in.depth_m), in.instance);
    return out;
}
