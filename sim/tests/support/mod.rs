//! Test scenes built from boxes, cylinders and spheres: a single wall, and a six-room house with
//! doorway portals, furniture instances and procedural textures.

#![allow(
    dead_code,
    reason = "shared by several test binaries, each using a part"
)]

use glam::{Mat4, Vec2, Vec3};
use ieve_scenes::{Aabb, Annotation, Portal, Scene, SceneBuilder, Texture, Vertex};
use ieve_sim::{CameraSpec, Renderer, RendererOptions, camera_pose};

/// A renderer or a failed test that quotes the error (with its install hint).
pub fn renderer() -> Renderer {
    renderer_with(&RendererOptions::default())
}

pub fn renderer_with(options: &RendererOptions) -> Renderer {
    match Renderer::new(options) {
        Ok(r) => r,
        Err(e) => panic!("cannot create a renderer: {e}"),
    }
}

pub fn annotation(name: &str) -> Annotation {
    Annotation::empty(name)
}

/// Geometry under construction: vertices and indices relative to its first vertex.
#[derive(Default)]
pub struct Geometry {
    pub vertices: Vec<Vertex>,
    pub indices: Vec<u32>,
}

impl Geometry {
    fn quad(&mut self, corners: [Vec3; 4], normal: Vec3, uvs: [Vec2; 4], texture: u32, id: u32) {
        let base = self.vertices.len() as u32;
        for (p, uv) in corners.into_iter().zip(uvs) {
            self.vertices.push(Vertex {
                position: p,
                normal,
                uv,
                texture,
                instance: id,
                light: Vertex::default_light(normal),
            });
        }
        self.indices
            .extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
    }

    /// An axis-aligned box, faces counter-clockwise seen from outside, uv = metres.
    pub fn cuboid(&mut self, min: Vec3, max: Vec3, texture: u32, id: u32) {
        let c = (min + max) * 0.5;
        let h = (max - min) * 0.5;
        // (normal, u axis, v axis) with u × v = normal.
        let faces = [
            (Vec3::X, Vec3::Y, Vec3::Z),
            (Vec3::NEG_X, Vec3::Z, Vec3::Y),
            (Vec3::Y, Vec3::Z, Vec3::X),
            (Vec3::NEG_Y, Vec3::X, Vec3::Z),
            (Vec3::Z, Vec3::X, Vec3::Y),
            (Vec3::NEG_Z, Vec3::Y, Vec3::X),
        ];
        for (n, u, v) in faces {
            let centre = c + n * h;
            let (hu, hv) = (u * h, v * h);
            let corners = [
                centre - hu - hv,
                centre + hu - hv,
                centre + hu + hv,
                centre - hu + hv,
            ];
            let uv = |p: Vec3| Vec2::new(p.dot(u), p.dot(v));
            self.quad(corners, n, corners.map(uv), texture, id);
        }
    }

    /// A closed vertical cylinder standing on `base`.
    pub fn cylinder(
        &mut self,
        base: Vec3,
        radius: f32,
        height: f32,
        segments: u32,
        tex: u32,
        id: u32,
    ) {
        let top = base + Vec3::Y * height;
        let at = |i: u32| {
            let a = i as f32 / segments as f32 * std::f32::consts::TAU;
            Vec3::new(a.cos(), 0.0, -a.sin())
        };
        for i in 0..segments {
            let (d0, d1) = (at(i), at(i + 1));
            let n = ((d0 + d1) * 0.5).normalize();
            let u0 = i as f32 / segments as f32;
            let u1 = (i + 1) as f32 / segments as f32;
            self.quad(
                [
                    base + d0 * radius,
                    base + d1 * radius,
                    top + d1 * radius,
                    top + d0 * radius,
                ],
                n,
                [
                    Vec2::new(u0, 0.0),
                    Vec2::new(u1, 0.0),
                    Vec2::new(u1, 1.0),
                    Vec2::new(u0, 1.0),
                ],
                tex,
                id,
            );
            // Caps as thin triangles (degenerate quads keep the code short).
            let b = self.vertices.len() as u32;
            for (p, n) in [
                (top, Vec3::Y),
                (top + d0 * radius, Vec3::Y),
                (top + d1 * radius, Vec3::Y),
                (base, Vec3::NEG_Y),
                (base + d1 * radius, Vec3::NEG_Y),
                (base + d0 * radius, Vec3::NEG_Y),
            ] {
                self.vertices.push(Vertex {
                    position: p,
                    normal: n,
                    uv: Vec2::new(p.x, p.z),
                    texture: tex,
                    instance: id,
                    light: Vertex::default_light(n),
                });
            }
            self.indices
                .extend_from_slice(&[b, b + 1, b + 2, b + 3, b + 4, b + 5]);
        }
    }

    /// A UV sphere.
    pub fn sphere(
        &mut self,
        centre: Vec3,
        radius: f32,
        rings: u32,
        segments: u32,
        tex: u32,
        id: u32,
    ) {
        let base = self.vertices.len() as u32;
        for r in 0..=rings {
            let theta = r as f32 / rings as f32 * std::f32::consts::PI;
            for s in 0..=segments {
                let phi = s as f32 / segments as f32 * std::f32::consts::TAU;
                let n = Vec3::new(
                    theta.sin() * phi.cos(),
                    theta.cos(),
                    -theta.sin() * phi.sin(),
                );
                self.vertices.push(Vertex {
                    position: centre + n * radius,
                    normal: n,
                    uv: Vec2::new(
                        s as f32 / segments as f32 * 4.0,
                        r as f32 / rings as f32 * 2.0,
                    ),
                    texture: tex,
                    instance: id,
                    light: Vertex::default_light(n),
                });
            }
        }
        let row = segments + 1;
        for r in 0..rings {
            for s in 0..segments {
                let (a, b) = (base + r * row + s, base + (r + 1) * row + s);
                // Counter-clockwise seen from outside.
                self.indices
                    .extend_from_slice(&[a, b, a + 1, a + 1, b, b + 1]);
            }
        }
    }

    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }
}

/// A procedural sRGB texture: checker, stripes or speckle in two colours.
pub fn texture(kind: u32, a: [u8; 3], b: [u8; 3], size: u32) -> Texture {
    let mut rgba = Vec::with_capacity((size * size * 4) as usize);
    for y in 0..size {
        for x in 0..size {
            let pick = match kind {
                0 => ((x / (size / 8)) + (y / (size / 8))).is_multiple_of(2),
                1 => (x / (size / 16)).is_multiple_of(2),
                _ => (x.wrapping_mul(2_654_435_761) ^ y.wrapping_mul(40_503)) % 7 < 3,
            };
            let c = if pick { a } else { b };
            rgba.extend_from_slice(&[c[0], c[1], c[2], 255]);
        }
    }
    Texture {
        width: size,
        height: size,
        rgba,
    }
}

pub const WALL_Z_M: f32 = -3.0;
pub const BOX_ID: u32 = 7;
pub const BOX_MIN: Vec3 = Vec3::new(-0.3, 0.7, -2.0);
pub const BOX_MAX: Vec3 = Vec3::new(0.3, 1.3, -1.4);

/// A large wall whose front face is the plane z = [`WALL_Z_M`] (facing +z), and a box of
/// instance [`BOX_ID`] in front of it. White texture.
pub fn wall_scene() -> Scene {
    let mut b = SceneBuilder::new();
    b.add_texture(texture(0, [255, 255, 255], [255, 255, 255], 16));
    b.begin_cell("wall", None);
    let mut g = Geometry::default();
    g.cuboid(
        Vec3::new(-20.0, -20.0, WALL_Z_M - 0.2),
        Vec3::new(20.0, 20.0, WALL_Z_M),
        0,
        0,
    );
    g.cuboid(BOX_MIN, BOX_MAX, 0, BOX_ID);
    b.add_vertices(&g.vertices, &g.indices);
    b.finish("wall", annotation("wall"))
}

pub const ROOM_M: f32 = 4.0;
pub const HEIGHT_M: f32 = 2.6;
pub const HALF_WALL_M: f32 = 0.1;
pub const DOOR_W_M: f32 = 0.9;
pub const DOOR_H_M: f32 = 2.0;
pub const COLS: u32 = 3;
pub const ROWS: u32 = 2;

/// Room r's footprint origin (x0, z0); rooms in a 3 × 2 grid, row 0 at z ∈ [-4, 0].
pub fn room_origin(r: u32) -> Vec2 {
    Vec2::new(
        (r % COLS) as f32 * ROOM_M,
        -((r / COLS) as f32 + 1.0) * ROOM_M,
    )
}

pub fn room_interior(r: u32) -> Aabb {
    let o = room_origin(r);
    Aabb {
        min: Vec3::new(o.x + HALF_WALL_M, 0.0, o.y + HALF_WALL_M),
        max: Vec3::new(
            o.x + ROOM_M - HALF_WALL_M,
            HEIGHT_M,
            o.y + ROOM_M - HALF_WALL_M,
        ),
    }
}

/// Doors between rooms: (a, b) with b right of a (same row) or b behind a (next row).
pub const DOORS: [(u32, u32); 6] = [(0, 1), (1, 2), (1, 4), (3, 4), (4, 5), (2, 5)];

/// Offset of a door's centre along its wall from the wall's start, metres.
fn door_offset(a: u32, b: u32) -> f32 {
    0.9 + ((a * 7 + b * 3) % 5) as f32 * 0.5
}

/// The six-room house: each room owns the inner half of every wall around it (so it is closed
/// on its own apart from door gaps), its floor, ceiling and furniture. Rooms are cells with
/// interiors; doors are portals spanning the whole wall. Instance ids: 10·room + k + 1. A lamp
/// in room 5 is its own cell without interior (only frustum-culled).
#[expect(
    clippy::too_many_lines,
    reason = "the six-room test house, room by room"
)]
pub fn house() -> Scene {
    let mut b = SceneBuilder::new();
    let wall_tex = b.add_texture(texture(2, [225, 215, 195], [205, 195, 180], 128));
    let floor_tex = b.add_texture(texture(0, [150, 100, 60], [120, 80, 45], 128));
    let wood_tex = b.add_texture(texture(1, [170, 120, 70], [140, 95, 55], 64));
    let fabric_tex = b.add_texture(texture(0, [60, 90, 160], [50, 70, 130], 64));
    let leaf_tex = b.add_texture(texture(2, [50, 140, 50], [30, 100, 40], 64));

    for r in 0..ROWS * COLS {
        let interior = room_interior(r);
        b.begin_cell(format!("room{r}"), Some(interior));
        let o = room_origin(r);
        let (x0, z0, x1, z1) = (o.x, o.y, o.x + ROOM_M, o.y + ROOM_M);
        let mut g = Geometry::default();
        g.cuboid(
            Vec3::new(x0, -0.1, z0),
            Vec3::new(x1, 0.0, z1),
            floor_tex,
            0,
        );
        g.cuboid(
            Vec3::new(x0, HEIGHT_M, z0),
            Vec3::new(x1, HEIGHT_M + 0.1, z1),
            wall_tex,
            0,
        );
        // Walls: (fixed coordinate range across the wall, along-wall axis is x?, neighbour).
        let (col, row) = (r % COLS, r / COLS);
        let neighbour = |dc: i32, dr: i32| -> Option<(u32, u32)> {
            let (c, rr) = (col as i32 + dc, row as i32 + dr);
            if c < 0 || rr < 0 || c >= COLS as i32 || rr >= ROWS as i32 {
                return None;
            }
            let n = rr as u32 * COLS + c as u32;
            DOORS
                .iter()
                .find(|&&(a, bb)| (a, bb) == (r, n) || (a, bb) == (n, r))
                .copied()
        };
        let h = HALF_WALL_M;
        // Along x (walls at z0 and z1) and along z (walls at x0 and x1).
        let sides = [
            (false, z1 - h, z1, neighbour(0, -1)), // front wall (+z side), towards row - 1
            (false, z0, z0 + h, neighbour(0, 1)),  // back wall (-z side), towards row + 1
            (true, x0, x0 + h, neighbour(-1, 0)),
            (true, x1 - h, x1, neighbour(1, 0)),
        ];
        for (along_z, c0, c1, door) in sides {
            let (s0, s1) = if along_z { (z0, z1) } else { (x0, x1) };
            let make = |g: &mut Geometry, a0: f32, a1: f32, y0: f32, y1: f32| {
                if along_z {
                    g.cuboid(Vec3::new(c0, y0, a0), Vec3::new(c1, y1, a1), wall_tex, 0);
                } else {
                    g.cuboid(Vec3::new(a0, y0, c0), Vec3::new(a1, y1, c1), wall_tex, 0);
                }
            };
            match door {
                None => make(&mut g, s0, s1, 0.0, HEIGHT_M),
                Some((a, bb)) => {
                    let d0 = s0 + door_offset(a, bb);
                    let d1 = d0 + DOOR_W_M;
                    make(&mut g, s0, d0, 0.0, HEIGHT_M);
                    make(&mut g, d1, s1, 0.0, HEIGHT_M);
                    make(&mut g, d0, d1, DOOR_H_M, HEIGHT_M);
                }
            }
        }
        // Furniture.
        let id = |k: u32| 10 * r + k + 1;
        let p = |dx: f32, dz: f32| Vec3::new(x0 + dx, 0.0, z0 + dz);
        // Table: top and four legs.
        let t = p(1.2 + 0.2 * (r % 3) as f32, 1.6);
        g.cuboid(
            t + Vec3::new(0.0, 0.72, 0.0),
            t + Vec3::new(1.2, 0.76, 0.8),
            wood_tex,
            id(0),
        );
        for (lx, lz) in [(0.05, 0.05), (1.1, 0.05), (0.05, 0.7), (1.1, 0.7)] {
            g.cylinder(t + Vec3::new(lx, 0.0, lz), 0.03, 0.72, 12, wood_tex, id(0));
        }
        // Couch.
        g.cuboid(p(0.3, 3.0), p(2.3, 3.8) + Vec3::Y * 0.45, fabric_tex, id(1));
        g.cuboid(
            p(0.3, 3.6) + Vec3::Y * 0.45,
            p(2.3, 3.8) + Vec3::Y * 0.9,
            fabric_tex,
            id(1),
        );
        for x in [0.3, 2.1] {
            g.cylinder(
                p(x + 0.1, 3.4) + Vec3::Y * 0.45,
                0.1,
                0.2,
                16,
                fabric_tex,
                id(1),
            );
        }
        // Plant: pot and foliage.
        g.cylinder(p(3.3, 0.6), 0.18, 0.35, 20, wood_tex, id(2));
        g.sphere(p(3.3, 0.6) + Vec3::Y * 0.75, 0.35, 12, 20, leaf_tex, id(2));
        // A stool.
        g.cylinder(p(0.8, 0.9), 0.2, 0.45, 24, wood_tex, id(3));
        b.add_vertices(&g.vertices, &g.indices);
    }
    // A lamp in room 5, in a cell of its own without interior.
    b.begin_cell("lamp", None);
    let mut g = Geometry::default();
    let o = room_origin(5);
    g.cylinder(
        Vec3::new(o.x + 3.4, 0.0, o.y + 3.4),
        0.05,
        1.5,
        16,
        wall_tex,
        99,
    );
    g.sphere(
        Vec3::new(o.x + 3.4, 1.65, o.y + 3.4),
        0.18,
        10,
        16,
        wall_tex,
        99,
    );
    b.add_vertices(&g.vertices, &g.indices);

    for &(a, bb) in &DOORS {
        let (oa, ob) = (room_origin(a), room_origin(bb));
        let off = door_offset(a, bb);
        let opening = if oa.y == ob.y {
            // bb is right of a: shared wall at x = oa.x + ROOM_M, door along z.
            let x = oa.x + ROOM_M;
            Aabb {
                min: Vec3::new(x - HALF_WALL_M, 0.0, oa.y + off),
                max: Vec3::new(x + HALF_WALL_M, DOOR_H_M, oa.y + off + DOOR_W_M),
            }
        } else {
            // bb is behind a (smaller z): shared wall at z = oa.y, door along x.
            let z = oa.y;
            Aabb {
                min: Vec3::new(oa.x + off, 0.0, z - HALF_WALL_M),
                max: Vec3::new(oa.x + off + DOOR_W_M, DOOR_H_M, z + HALF_WALL_M),
            }
        };
        b.add_portal(Portal {
            cells: [a, bb],
            opening,
        });
    }
    b.finish("test-house", annotation("test-house"))
}

/// Agent poses all over the house: eight headings at three spots per room, pitched a little,
/// plus poses in and next to doorways and two outside the house.
pub fn house_poses() -> Vec<Mat4> {
    let mut poses = Vec::new();
    for r in 0..ROWS * COLS {
        let o = room_origin(r);
        for (k, (dx, dz)) in [(2.0, 2.0), (0.7, 0.8), (3.2, 2.6)].into_iter().enumerate() {
            for h in 0..8 {
                let yaw = h as f32 * std::f32::consts::FRAC_PI_4 + 0.1 * k as f32;
                let pitch = [-0.3, 0.0, 0.2][(h + k) % 3];
                poses.push(camera_pose(Vec3::new(o.x + dx, 1.31, o.y + dz), yaw, pitch));
            }
        }
    }
    for &(a, bb) in &DOORS {
        let (oa, ob) = (room_origin(a), room_origin(bb));
        let off = door_offset(a, bb) + DOOR_W_M * 0.5;
        let centre = if oa.y == ob.y {
            Vec3::new(oa.x + ROOM_M, 1.31, oa.y + off)
        } else {
            Vec3::new(oa.x + off, 1.31, oa.y)
        };
        for h in 0..4 {
            let yaw = h as f32 * std::f32::consts::FRAC_PI_2 + 0.3;
            poses.push(camera_pose(centre, yaw, 0.0));
            // Just inside room a, close to the door, looking through it at an angle.
            let towards = if oa.y == ob.y { Vec3::X } else { Vec3::NEG_Z };
            poses.push(camera_pose(centre - towards * 0.3, yaw * 0.5 - 0.4, 0.1));
        }
    }
    poses.push(camera_pose(Vec3::new(6.0, 1.31, 3.0), 0.0, 0.0));
    poses.push(camera_pose(
        Vec3::new(-2.0, 1.31, -4.0),
        -std::f32::consts::FRAC_PI_2,
        0.0,
    ));
    poses
}

/// Ground truth for an analytic check: depth along the optical axis where the ray through
/// pixel (col, row) meets the plane z = `plane_z`.
pub fn depth_to_z_plane(camera: &CameraSpec, pose: Mat4, col: f32, row: f32, plane_z: f32) -> f32 {
    let d = pose.transform_vector3(camera.pixel_ray(col, row));
    let o = pose.transform_point3(Vec3::ZERO);
    (plane_z - o.z) / d.z
}

/// FNV-1a over the frame's bytes.
pub fn frame_hash(f: &ieve_sim::Frame) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    let mut eat = |bytes: &[u8]| {
        for &b in bytes {
            h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
        }
    };
    if let Some(rgb) = &f.rgb {
        eat(rgb);
    }
    eat(bytemuck::cast_slice(&f.depth_m));
    eat(bytemuck::cast_slice(&f.instance));
    h
}

/// Drives one episode of `world` with `act` until it ends (the tests' own loop: agents and the
/// harness's loop live in `ieve-agent`); an environment error becomes an errored result.
pub fn drive(
    world: &std::sync::Arc<ieve_sim::env::World>,
    gpu: &std::sync::Arc<ieve_sim::GpuScene>,
    spec: &ieve_sim::env::EnvSpec,
    renderer: &mut Renderer,
    episode: &ieve_sim::episode::Episode,
    goal: &ieve_sim::episode::Goal,
    mut act: impl FnMut(&ieve_sim::env::Env) -> ieve_sim::physics::VelocityAction,
) -> ieve_sim::metrics::EpisodeResult {
    let mut run = || -> Result<_, ieve_sim::env::EnvError> {
        let (mut env, _, _) = ieve_sim::env::Env::reset(world, gpu, spec, renderer, episode, goal)?;
        while !env.is_done() {
            let a = act(&env);
            env.step(renderer, &a, false)?;
        }
        Ok(env.finish())
    };
    run().unwrap_or_else(|e| {
        ieve_sim::metrics::EpisodeResult::errored(
            &episode.episode_id,
            &episode.scene_id,
            e.to_string(),
        )
    })
}

/// Steers along the geodesic field's waypoints and stops on arrival (a test's stand-in for a
/// driver; the shortest-path follower itself is `ieve_agent::reference`).
pub fn waypoint_action(env: &ieve_sim::env::Env) -> ieve_sim::physics::VelocityAction {
    use ieve_sim::physics::VelocityAction;
    let s = env.state();
    let go = |linear_velocity: f32, angular_velocity: f32| VelocityAction {
        linear_velocity,
        angular_velocity,
        camera_pitch_velocity: 0.0,
        velocity_stop: -1.0,
    };
    let Some(w) = env.goal_field().next_waypoint(s.position, 1.0) else {
        return VelocityAction {
            velocity_stop: 1.0,
            ..go(-1.0, 0.0)
        };
    };
    if w.distance_m < 0.05 || w.direction == Vec3::ZERO {
        return VelocityAction {
            velocity_stop: 1.0,
            ..go(-1.0, 0.0)
        };
    }
    let e = env.embodiment();
    let want = (-w.direction.x).atan2(-w.direction.z);
    let err = ieve_sim::physics::wrap_angle(want - s.yaw_rad);
    if err.abs() > 0.5f32.to_radians() {
        return go(
            -1.0,
            (err / e.max_angular_deg_per_step.to_radians()).clamp(-1.0, 1.0),
        );
    }
    let forward = ((w.position - s.position) * Vec3::new(1.0, 0.0, 1.0))
        .length()
        .min(w.distance_m);
    go(
        2.0 * (forward / e.max_linear_m_per_step).clamp(0.0, 1.0) - 1.0,
        0.0,
    )
}
