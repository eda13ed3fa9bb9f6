// Textured pass: colour (texture array of sRGB-encoded texels, trilinear; Lambert + ambient
// lighting computed per vertex and applied in gamma space, so the target holds sRGB bytes
// without a per-pixel encode) plus z-depth and instance id into an Rg32Uint target.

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
    @location(4) light: f32,
}

// Fixed light from above and slightly aside, so walls facing different ways differ.
const LIGHT_DIR: vec3<f32> = vec3<f32>(0.3925, 0.8242, 0.4082);
const AMBIENT: f32 = 0.45;
const DIFFUSE: f32 = 0.6;

@vertex
fn vs_color(
    @location(0) position: vec3<f32>,
    @location(1) instance: u32,
    @location(2) normal: vec4<f32>,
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
    // Linear-light factor, raised to 1/2.2 to scale gamma-encoded colour.
    out.light = pow(AMBIENT + DIFFUSE * max(dot(normal.xyz, LIGHT_DIR), 0.0), 1.0 / 2.2);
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
