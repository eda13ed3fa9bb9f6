//! Room structure in world coordinates: floor, ceiling, the inner faces of the four walls with
//! door openings cut out, and for each doorway the room owns (it is `rooms[0]`) the jambs, soffit
//! and threshold spanning the wall's thickness.
//!
//! Each room draws only its own side of a wall, so a renderer culling rooms never shows a hole:
//! whatever lies inside a doorway is seen only through that doorway's opening.

use glam::{Vec2, Vec3};
use ieve_assets::Mesh;
use rand_chacha::ChaCha8Rng;

use super::layout::Plan;
use super::{HouseMaterial, HouseSpec, Primitive};

/// Largest side of the cells structure quads are split into, metres: the resolution of the light
/// baked into their vertices (see [`super::light`]).
pub const LIGHT_CELL_M: f32 = 0.4;

/// Appends the quad `origin + s·u + t·v` for s, t in [0, 1], as a grid of cells no larger than
/// [`LIGHT_CELL_M`]; the normal is `u × v` normalised. Texture coordinates are metres along `u`
/// and `v` divided by `tile_m`, offset by `uv0_m`.
pub fn push_quad(mesh: &mut Mesh, origin: Vec3, u: Vec3, v: Vec3, uv0_m: Vec2, tile_m: f32) {
    let n = u.cross(v).normalize_or_zero();
    let base = mesh.positions.len() as u32;
    let (lu, lv) = (u.length(), v.length());
    let (nu, nv) = (
        ((lu / LIGHT_CELL_M).ceil() as u32).max(1),
        ((lv / LIGHT_CELL_M).ceil() as u32).max(1),
    );
    for j in 0..=nv {
        for i in 0..=nu {
            let (s, t) = (i as f32 / nu as f32, j as f32 / nv as f32);
            let p = origin + u * s + v * t;
            mesh.positions.push(p.to_array());
            mesh.normals.push(n.to_array());
            mesh.uvs.push([
                (uv0_m.x + s * lu) / tile_m,
                // Image rows run downwards: v grows upwards on walls.
                (uv0_m.y - t * lv) / tile_m,
            ]);
        }
    }
    let row = nu + 1;
    for j in 0..nv {
        for i in 0..nu {
            let a = base + j * row + i;
            mesh.indices
                .extend_from_slice(&[a, a + 1, a + row + 1, a, a + row + 1, a + row]);
        }
    }
}

/// The interval of a wall covered by a door, in the wall's own coordinate.
struct Opening {
    lo: f32,
    hi: f32,
    height_m: f32,
}

fn material(
    materials: &mut Vec<HouseMaterial>,
    name: String,
    texture: ieve_assets::texture::TextureSpec,
    size_px: u32,
) -> u32 {
    materials.push(HouseMaterial {
        name,
        texture,
        size_px,
    });
    (materials.len() - 1) as u32
}

/// Builds room `r`'s structure, adding its materials.
pub fn room_structure(
    plan: &Plan,
    r: usize,
    spec: &HouseSpec,
    materials: &mut Vec<HouseMaterial>,
    rng: &mut ChaCha8Rng,
) -> Vec<Primitive> {
    let room = &plan.rooms[r];
    let inner = plan.interior(r);
    let h = plan.wall_height_m;
    let t = plan.wall_thickness_m;
    let px = spec.texture_px;

    let floor_spec = super::furnish::floor_texture(room.room_type, rng);
    let wall_spec = super::furnish::wall_texture(room.room_type, rng);
    let ceiling_spec = super::furnish::ceiling_texture(rng);
    let (floor_tile, wall_tile, ceiling_tile) = (
        floor_spec.tile_m(),
        wall_spec.tile_m(),
        ceiling_spec.tile_m(),
    );
    let floor_mat = material(materials, format!("room_{r}_floor"), floor_spec, px);
    let wall_mat = material(materials, format!("room_{r}_wall"), wall_spec, px);
    let ceiling_mat = material(materials, format!("room_{r}_ceiling"), ceiling_spec, px);

    let mut floor = Mesh::default();
    let mut walls = Mesh::default();
    let mut ceiling = Mesh::default();
    let (w, d) = (inner.width(), inner.depth());
    // Floor faces up, ceiling faces down (u × v decides).
    push_quad(
        &mut floor,
        Vec3::new(inner.x0, 0.0, inner.z1),
        Vec3::new(w, 0.0, 0.0),
        Vec3::new(0.0, 0.0, -d),
        Vec2::new(inner.x0, inner.z1),
        floor_tile,
    );
    push_quad(
        &mut ceiling,
        Vec3::new(inner.x0, h, inner.z0),
        Vec3::new(w, 0.0, 0.0),
        Vec3::new(0.0, 0.0, d),
        Vec2::new(inner.x0, inner.z0),
        ceiling_tile,
    );

    // Walls, walked counter-clockwise seen from inside: each wall runs from `start` along
    // `dir` for `len`, with its face normal pointing into the room (= up × dir).
    let sides = [
        (Vec3::new(inner.x0, 0.0, inner.z0), Vec3::X, w),
        (Vec3::new(inner.x1, 0.0, inner.z0), Vec3::Z, d),
        (Vec3::new(inner.x1, 0.0, inner.z1), -Vec3::X, w),
        (Vec3::new(inner.x0, 0.0, inner.z1), -Vec3::Z, d),
    ];
    let mut uv_run = 0.0;
    for (start, dir, len) in sides {
        let inward = dir.cross(Vec3::Y);
        let mut openings: Vec<Opening> = plan
            .doorways
            .iter()
            .filter(|dw| dw.rooms.contains(&(r as u32)))
            .filter_map(|dw| {
                // The doorway lies in this wall if its normal is along `inward` and its centre
                // is half a wall behind the face.
                if dw.normal.dot(inward).abs() < 0.99 {
                    return None;
                }
                let behind = (dw.center - start).dot(inward);
                if (behind + t * 0.5).abs() > 1e-3 {
                    return None;
                }
                let c = (dw.center - start).dot(dir);
                Some(Opening {
                    lo: c - dw.width_m * 0.5,
                    hi: c + dw.width_m * 0.5,
                    height_m: dw.height_m,
                })
            })
            .collect();
        openings.sort_by(|a, b| a.lo.total_cmp(&b.lo));
        let mut at = 0.0;
        let segment = |walls: &mut Mesh, from: f32, to: f32, y0: f32, y1: f32| {
            if to - from > 1e-4 && y1 - y0 > 1e-4 {
                push_quad(
                    walls,
                    start + dir * from + Vec3::Y * y0,
                    dir * (to - from),
                    Vec3::Y * (y1 - y0),
                    Vec2::new(uv_run + from, h - y0),
                    wall_tile,
                );
            }
        };
        for o in &openings {
            segment(&mut walls, at, o.lo, 0.0, h);
            segment(&mut walls, o.lo, o.hi, o.height_m, h);
            at = o.hi;
        }
        segment(&mut walls, at, len, 0.0, h);
        uv_run += len;
    }

    // Doorways owned by this room: jambs, soffit and threshold through the wall thickness.
    for dw in plan.doorways.iter().filter(|dw| dw.rooms[0] == r as u32) {
        let n = dw.normal;
        let along = Vec3::Y.cross(n);
        let half_w = dw.width_m * 0.5;
        let back = dw.center - n * (t * 0.5);
        let thick = n * t;
        let up = Vec3::Y * dw.height_m;
        let left = back - along * half_w;
        let right = back + along * half_w;
        // Jambs face into the opening, the soffit faces down, the threshold up.
        push_quad_facing(&mut walls, left, thick, up, Vec2::ZERO, wall_tile, along);
        push_quad_facing(&mut walls, right, thick, up, Vec2::ZERO, wall_tile, -along);
        push_quad_facing(
            &mut walls,
            left + up,
            thick,
            along * dw.width_m,
            Vec2::ZERO,
            wall_tile,
            -Vec3::Y,
        );
        let uv0 = Vec2::new(left.x, left.z);
        let d = along * dw.width_m;
        push_quad_facing(&mut floor, left, thick, d, uv0, floor_tile, Vec3::Y);
    }

    let mut out = vec![
        Primitive {
            mesh: floor,
            material: floor_mat,
            light: Vec::new(),
        },
        Primitive {
            mesh: walls,
            material: wall_mat,
            light: Vec::new(),
        },
        Primitive {
            mesh: ceiling,
            material: ceiling_mat,
            light: Vec::new(),
        },
    ];
    out.retain(|p| !p.mesh.indices.is_empty());
    out
}

/// [`push_quad`], flipped if needed (normals and winding) to face `want`.
fn push_quad_facing(
    mesh: &mut Mesh,
    origin: Vec3,
    u: Vec3,
    v: Vec3,
    uv0_m: Vec2,
    tile_m: f32,
    want: Vec3,
) {
    let (first_vertex, first_index) = (mesh.positions.len(), mesh.indices.len());
    push_quad(mesh, origin, u, v, uv0_m, tile_m);
    if u.cross(v).dot(want) < 0.0 {
        for n in &mut mesh.normals[first_vertex..] {
            *n = (-Vec3::from(*n)).to_array();
        }
        for tri in mesh.indices[first_index..].chunks_exact_mut(3) {
            tri.swap(1, 2);
        }
    }
}
