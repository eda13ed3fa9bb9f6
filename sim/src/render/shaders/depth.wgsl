// Depth + ids pass: z-depth (metres, as f32 bits) and instance id into an Rg32Uint target.
// No texture sampling, trivial fragment shader.

struct Camera {
    clip_from_world: mat4x4<f32>,
    // depth_m = dot(depth_row, vec4(p, 1)): minus the third row of view_from_world.
    depth_row: vec4<f32>,
}

@group(0) @binding(0) var<uniform> camera: Camera;

struct VsOut {
    @builtin(position) @invariant clip: vec4<f32>,
    @location(0) depth_m: f32,
    @location(1) @interpolate(flat, either) instance: u32,
}

@vertex
fn vs_depth(@location(0) position: vec3<f32>, @location(1) instance: u32) -> VsOut {
    let p = vec4<f32>(position, 1.0);
    var out: VsOut;
    out.clip = camera.clip_from_world * p;
    out.depth_m = dot(camera.depth_row, p);
    out.instance = instance;
    return out;
}

@fragment
fn fs_depth(in: VsOut) -> @location(0) vec2<u32> {
    return vec2<u32>(bitcast<u32>(in.depth_m), in.instance);
}
