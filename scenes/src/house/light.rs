//! Baked lighting: every vertex of a house gets a light factor (linear RGB, each in [0, 1]) that
//! the renderer multiplies its texture by, so rendering stays one texture fetch and a multiply.
//!
//! The factor is computed once, at generation, by ray casting against the whole house
//! (parry3d's BVH over every triangle):
//! - **ambient** light (the light bounced around a room), cool white, scaled by the vertex's
//!   ambient occlusion: the share of a cosine-weighted hemisphere of [`AO_RAYS`] rays that hit
//!   something within [`AO_RANGE_M`] (nearer hits weigh more), which darkens corners, the floor
//!   under and beside furniture and the creases of the furniture itself;
//! - **direct** light from a warm ceiling fixture in every room (shaded: most of it goes down),
//!   from every floor lamp, and daylight from every window (cool, sent into the room in a
//!   cosine lobe, in proportion to the window's area): Lambert's cosine over a softened inverse
//!   square of the distance, times a shadow ray, so a table casts its shadow, walls fall off
//!   towards the corners and the ceiling, a room is brighter by its windows, and light spills
//!   through doorways into the next room;
//! - **wear**: a low-frequency multiplicative variation (value noise over metres, about ±8% on
//!   furniture, ±5% on floors, walls and ceilings, seeded per instance and per room), which
//!   breaks the exact repeat of every tiled texture and makes two copies of one texture
//!   differ a little where they have aged differently. Identical instances (see
//!   [`crate::Instance::identical_to`]) share their wear seed: only light and place tell them
//!   apart.
//!
//! The view through a window (a texture that [`TextureSpec::is_unlit`]) is not lit by the room:
//! it gets full light.
//!
//! [`TextureSpec::is_unlit`]: ieve_assets::texture::TextureSpec::is_unlit
//!
//! Rays are deterministic (a fixed spiral of directions turned by a hash of the vertex
//! position) and each vertex is independent, so the result does not depend on the thread count.

use glam::{Mat4, Vec3};
use parry3d::query::{Ray, RayCast};
use parry3d::shape::{TriMesh, TriMeshFlags};
use rayon::prelude::*;

use super::House;
use crate::annotation::Annotation;

/// Ambient-occlusion rays per vertex.
pub const AO_RAYS: usize = 16;
/// Hits farther than this do not occlude, metres.
pub const AO_RANGE_M: f32 = 0.6;
/// Share of the ambient light that full occlusion removes.
const AO_STRENGTH: f32 = 0.8;
/// Ambient light (linear RGB): cool, as light bounced off walls and sky through windows is.
const AMBIENT: Vec3 = Vec3::new(0.31, 0.32, 0.35);
/// Colour of ceiling fixtures and lamps (warm white, ~3000 K), linear.
const WARM: Vec3 = Vec3::new(1.0, 0.88, 0.72);
/// Intensity of a room's ceiling fixture per m² of floor (bigger rooms get brighter lights).
const CEILING_INTENSITY_PER_M2: f32 = 0.3;
/// Share of a ceiling fixture's light sent sideways; the rest goes down in a cosine lobe (a
/// shade), so the tops of the walls and the ceiling stay dimmer than the floor.
const FIXTURE_SIDEWAYS: f32 = 0.35;
/// Intensity of a floor lamp.
const LAMP_INTENSITY: f32 = 1.2;
/// Colour of daylight through a window (overcast sky, ~6500 K), linear.
const DAYLIGHT: Vec3 = Vec3::new(0.86, 0.93, 1.0);
/// Intensity of a window's daylight per m² of the window (its box, frame and sill included).
const WINDOW_INTENSITY_PER_M2: f32 = 2.0;
/// How far into the room a window's light is placed, metres (the light of the whole pane, not
/// of a point on it).
const WINDOW_LIGHT_INSET_M: f32 = 0.35;
/// Share of a window's light scattered sideways and back (the rest follows the cosine lobe).
const WINDOW_SCATTER: f32 = 0.15;
/// Added to the squared distance (m²): a light the size of a shade, not a point.
const SOFTEN_M2: f32 = 1.0;
/// Lights farther than this do not reach a vertex, metres.
const LIGHT_RANGE_M: f32 = 9.0;
/// Amplitude of the wear variation on objects and on structure (share of the light).
const WEAR_OBJECT: f32 = 0.08;
const WEAR_STRUCTURE: f32 = 0.05;
/// Wavelength of the wear variation, metres.
const WEAR_SCALE_M: f32 = 0.7;

/// Where a light sends its light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Lobe {
    /// All round (a lamp).
    Omni,
    /// Mostly down (a shaded ceiling fixture).
    Down,
    /// Mostly along this unit direction (daylight through a window, into the room).
    Facing(Vec3),
}

/// A light baked into the house.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    pub position: Vec3,
    /// Linear RGB times intensity.
    pub power: Vec3,
    pub lobe: Lobe,
}

/// The house's lights: one ceiling fixture per room (25 cm below the ceiling, at the centre of
/// the room's box), one per lamp instance (10 cm below its top) and one per window (in front of
/// the middle of its glass).
pub fn lights(annotation: &Annotation) -> Vec<PointLight> {
    let mut out = Vec::new();
    for room in &annotation.rooms {
        let (mut lo, mut hi) = (
            glam::Vec2::splat(f32::INFINITY),
            glam::Vec2::splat(f32::MIN),
        );
        for p in &room.polygon {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        let area = (hi - lo).x * (hi - lo).y;
        let c = (lo + hi) * 0.5;
        out.push(PointLight {
            position: Vec3::new(c.x, room.ceiling_y_m - 0.25, c.y),
            power: WARM * CEILING_INTENSITY_PER_M2 * area,
            lobe: Lobe::Down,
        });
    }
    for i in annotation.instances.iter().filter(|i| i.class == "lamp") {
        let top = i.obb.center.y + i.obb.half_extents.y;
        out.push(PointLight {
            position: Vec3::new(i.obb.center.x, top - 0.1, i.obb.center.z),
            power: WARM * LAMP_INTENSITY,
            lobe: Lobe::Omni,
        });
    }
    for i in annotation.instances.iter().filter(|i| i.class == "window") {
        let into_room = i.obb.rotation * Vec3::Z;
        let glass_m2 = 4.0 * i.obb.half_extents.x * i.obb.half_extents.y;
        out.push(PointLight {
            position: i.obb.center + into_room * WINDOW_LIGHT_INSET_M,
            power: DAYLIGHT * WINDOW_INTENSITY_PER_M2 * glass_m2,
            lobe: Lobe::Facing(into_room),
        });
    }
    out
}

/// Everything the rays see: the house's triangles in world coordinates.
struct World {
    mesh: TriMesh,
}

impl World {
    fn of(house: &House) -> World {
        let mut vertices = Vec::new();
        let mut indices = Vec::new();
        let mut add = |m: &ieve_assets::Mesh, xf: Mat4| {
            let base = vertices.len() as u32;
            vertices.extend(
                m.positions
                    .iter()
                    .map(|p| xf.transform_point3(Vec3::from(*p))),
            );
            indices.extend(
                m.indices
                    .chunks_exact(3)
                    .map(|t| [base + t[0], base + t[1], base + t[2]]),
            );
        };
        for room in &house.rooms {
            for p in &room.structure {
                add(&p.mesh, Mat4::IDENTITY);
            }
            for o in &room.objects {
                let xf = Mat4::from_rotation_translation(o.rotation, o.translation);
                for p in &o.primitives {
                    add(&p.mesh, xf);
                }
            }
        }
        let mesh = TriMesh::with_flags(vertices, indices, TriMeshFlags::empty())
            .expect("a generated house has triangles");
        World { mesh }
    }

    /// Distance to the first hit along `dir` (unit) within `max_m`.
    fn hit(&self, origin: Vec3, dir: Vec3, max_m: f32) -> Option<f32> {
        self.mesh
            .cast_local_ray(&Ray::new(origin, dir), max_m, true)
    }

    fn blocked(&self, origin: Vec3, dir: Vec3, max_m: f32) -> bool {
        self.mesh
            .intersects_local_ray(&Ray::new(origin, dir), max_m)
    }
}

/// The fixed hemisphere of AO directions about +z: a Fibonacci spiral, cosine-weighted.
fn ao_directions() -> [Vec3; AO_RAYS] {
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    std::array::from_fn(|k| {
        let r = ((k as f32 + 0.5) / AO_RAYS as f32).sqrt();
        let phi = k as f32 * golden;
        Vec3::new(r * phi.cos(), r * phi.sin(), (1.0 - r * r).max(0.0).sqrt())
    })
}

fn hash3(x: i32, y: i32, z: i32, seed: u32) -> u32 {
    let mut h = seed ^ 0x9e37_79b9;
    for v in [x, y, z] {
        h ^= v as u32;
        h = h.wrapping_mul(0x85eb_ca6b);
        h ^= h >> 13;
        h = h.wrapping_mul(0xc2b2_ae35);
        h ^= h >> 16;
    }
    h
}

/// Smooth value noise in [-1, 1] over 3D, one lattice cell per unit.
fn noise3(p: Vec3, seed: u32) -> f32 {
    let f = p.floor();
    let t = p - f;
    let s = t * t * (Vec3::splat(3.0) - 2.0 * t);
    let (x, y, z) = (f.x as i32, f.y as i32, f.z as i32);
    let v = |dx: i32, dy: i32, dz: i32| {
        hash3(x + dx, y + dy, z + dz, seed) as f32 / u32::MAX as f32 * 2.0 - 1.0
    };
    let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
    let x00 = lerp(v(0, 0, 0), v(1, 0, 0), s.x);
    let x10 = lerp(v(0, 1, 0), v(1, 1, 0), s.x);
    let x01 = lerp(v(0, 0, 1), v(1, 0, 1), s.x);
    let x11 = lerp(v(0, 1, 1), v(1, 1, 1), s.x);
    lerp(lerp(x00, x10, s.y), lerp(x01, x11, s.y), s.z)
}

/// Wear at a point (in the frame that moves with the thing): a brightness change and a slight
/// shift of hue, per channel.
fn wear(p: Vec3, seed: u32, amplitude: f32) -> Vec3 {
    let q = p / WEAR_SCALE_M;
    let a = 0.65 * noise3(q, seed) + 0.35 * noise3(q * 2.3 + 17.0, seed ^ 1);
    let hue = noise3(q * 0.7 + 5.0, seed ^ 2) * 0.25;
    Vec3::ONE + amplitude * Vec3::new(a + hue, a, a - hue)
}

/// One mesh to light: where it is and how it wears.
struct Job<'a> {
    mesh: &'a ieve_assets::Mesh,
    world_from_local: Mat4,
    wear_seed: u32,
    wear_amplitude: f32,
    /// Shows the outside (a window's view): full light, no wear.
    unlit: bool,
}

fn light_vertex(
    world: &World,
    lights: &[PointLight],
    dirs: &[Vec3; AO_RAYS],
    p: Vec3,
    n: Vec3,
) -> Vec3 {
    let n = n.normalize_or(Vec3::Y);
    let origin = p + n * 2e-3;
    // A tangent frame turned by a hash of the position, so neighbours sample differently.
    let (t, b) = n.any_orthonormal_pair();
    let turn = hash3(
        (p.x * 1000.0) as i32,
        (p.y * 1000.0) as i32,
        (p.z * 1000.0) as i32,
        7,
    ) as f32
        / u32::MAX as f32
        * std::f32::consts::TAU;
    let (s, c) = turn.sin_cos();
    let (t, b) = (t * c + b * s, b * c - t * s);
    let mut occlusion = 0.0;
    for d in dirs {
        let dir = t * d.x + b * d.y + n * d.z;
        if let Some(hit_m) = world.hit(origin, dir, AO_RANGE_M) {
            occlusion += 1.0 - hit_m / AO_RANGE_M;
        }
    }
    let occlusion = occlusion / AO_RAYS as f32;
    let mut light = AMBIENT * (1.0 - AO_STRENGTH * occlusion);
    for l in lights {
        let to = l.position - p;
        let d = to.length();
        if !(1e-3..=LIGHT_RANGE_M).contains(&d) {
            continue;
        }
        let dir = to / d;
        let cos = n.dot(dir);
        if cos <= 0.0 {
            continue;
        }
        if world.blocked(origin, dir, d - 0.05) {
            continue;
        }
        // `dir` points from the vertex to the light: its light travels along -dir.
        let lobe = match l.lobe {
            Lobe::Omni => 1.0,
            Lobe::Down => FIXTURE_SIDEWAYS + (1.0 - FIXTURE_SIDEWAYS) * dir.y.max(0.0),
            Lobe::Facing(f) => WINDOW_SCATTER + (1.0 - WINDOW_SCATTER) * (-dir).dot(f).max(0.0),
        };
        light += l.power * (lobe * cos / (d * d + SOFTEN_M2));
    }
    light
}

/// Bakes the light of every vertex of the house into its primitives' `light`.
pub fn bake(house: &mut House) {
    let world = World::of(house);
    let lights = lights(&house.annotation);
    let dirs = ao_directions();
    let wear_seed_of = |instance: u32| {
        let i = house
            .annotation
            .instances
            .iter()
            .find(|i| i.id == instance)
            .and_then(|i| i.identical_to)
            .unwrap_or(instance);
        hash3(i as i32, 0, 0, 0x1157_a9ce)
    };
    let seed = house.annotation.seed.unwrap_or(0) as u32;
    let mut jobs = Vec::new();
    for (r, room) in house.rooms.iter().enumerate() {
        for p in &room.structure {
            jobs.push(Job {
                mesh: &p.mesh,
                world_from_local: Mat4::IDENTITY,
                wear_seed: hash3(r as i32, 1, 0, seed),
                wear_amplitude: WEAR_STRUCTURE,
                unlit: false,
            });
        }
        for o in &room.objects {
            let xf = Mat4::from_rotation_translation(o.rotation, o.translation);
            for p in &o.primitives {
                let unlit = house.materials[p.material as usize].texture.is_unlit();
                jobs.push(Job {
                    mesh: &p.mesh,
                    world_from_local: xf,
                    wear_seed: wear_seed_of(o.instance),
                    wear_amplitude: WEAR_OBJECT,
                    unlit,
                });
            }
        }
    }
    let baked: Vec<Vec<[f32; 3]>> = jobs
        .par_iter()
        .map(|job| {
            if job.unlit {
                return vec![[1.0; 3]; job.mesh.positions.len()];
            }
            let normal_xf = job.world_from_local.inverse().transpose();
            (0..job.mesh.positions.len())
                .into_par_iter()
                .map(|i| {
                    let local = Vec3::from(job.mesh.positions[i]);
                    let p = job.world_from_local.transform_point3(local);
                    let n = normal_xf.transform_vector3(Vec3::from(job.mesh.normals[i]));
                    let l = light_vertex(&world, &lights, &dirs, p, n)
                        * wear(local, job.wear_seed, job.wear_amplitude);
                    l.clamp(Vec3::ZERO, Vec3::ONE).to_array()
                })
                .collect()
        })
        .collect();
    let mut baked = baked.into_iter();
    for room in &mut house.rooms {
        for p in &mut room.structure {
            p.light = baked.next().expect("one bake per job");
        }
        for o in &mut room.objects {
            for p in &mut o.primitives {
                p.light = baked.next().expect("one bake per job");
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_smooth_and_bounded() {
        let mut prev = noise3(Vec3::ZERO, 3);
        for k in 1..2000 {
            let v = noise3(Vec3::new(k as f32 * 0.01, 0.3, 0.7), 3);
            assert!((-1.0..=1.0).contains(&v));
            assert!((v - prev).abs() < 0.05, "jump {prev} → {v} at {k}");
            prev = v;
        }
        assert_ne!(noise3(Vec3::splat(0.5), 3), noise3(Vec3::splat(0.5), 4));
    }

    #[test]
    fn ao_directions_cover_the_hemisphere() {
        let d = ao_directions();
        assert!(
            d.iter()
                .all(|v| v.z > 0.0 && (v.length() - 1.0).abs() < 1e-5)
        );
        let mean: Vec3 = d.iter().copied().sum::<Vec3>() / AO_RAYS as f32;
        // Cosine weighting: the mean direction is about (0, 0, 2/3) up.
        assert!(mean.truncate().length() < 0.1 && (mean.z - 2.0 / 3.0).abs() < 0.05);
    }
}
