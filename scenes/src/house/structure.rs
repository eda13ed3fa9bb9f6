//! Room structure in world coordinates: floor, ceiling, the inner faces of the four walls with
//! door openings cut out, and for each doorway the room owns (it is `rooms[0]`) the jambs, soffit
//! and threshold spanning the wall's thickness.
//!
//! Each room draws only its own side of a wall, so a renderer culling rooms never shows a hole:
//! whatever lies inside a doorway is seen only through that doorway's opening.

use glam::{Vec2, Vec3};
use ieve_assets::Mesh;
use ieve_assets::texture::Lattice;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::layout::Plan;
use super::{HouseMaterial, HouseSpec, Primitive};

/// Largest side of the cells structure quads are split into, metres: the resolution of the light
/// baked into their vertices (see [`super::light`]).
pub const LIGHT_CELL_M: f32 = 0.4;

/// Largest side of a floor patch, metres (see [`push_floor_patches`]).
pub const FLOOR_PATCH_M: f32 = 1.0;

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

/// Lays the floor rectangle `[x0, z0, x1, z1]` (y = 0, facing up) as patches along the seams of
/// its texture (`lattice`, one repeat = `tile_m`), each patch showing the texture shifted by a
/// random whole number of units: a patch's edges fall on grout lines or board joints, so they
/// do not show, and the floor does not repeat the texture exactly (stochastic tiling at the
/// unit level). Texture u runs along x and v along z, from the rectangle's corner.
///
/// A patch spans at most one repeat of the texture (so it never shows an exact repeat) and at
/// most [`FLOOR_PATCH_M`], in whole units, at least one: along u always, along v too where the
/// texture's rows start their units at the same u (grids, checkers); rows of units with their
/// own offsets (boards, running bond) are laid one by one. Patches are split into light cells
/// by [`push_quad`]. The shifts come from `seed` alone.
pub fn push_floor_patches(
    mesh: &mut Mesh,
    [x0, z0, x1, z1]: [f32; 4],
    lattice: &Lattice,
    tile_m: f32,
    seed: u64,
) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let [nu, nv] = lattice.units.map(|k| k.max(1));
    let (unit_m, row_m) = (tile_m / nu as f32, tile_m / nv as f32);
    let per = |len_m: f32| ((tile_m.min(FLOOR_PATCH_M) / len_m + 1e-4).floor() as u32).max(1);
    let (units_per_patch, rows_per_patch) = (
        per(unit_m),
        if lattice.rows_aligned() {
            per(row_m)
        } else {
            1
        },
    );
    let row_step = lattice.row_step.clamp(1, nv);
    let patch_m = units_per_patch as f32 * unit_m;
    let mut row = 0u32;
    while z0 + row as f32 * row_m < z1 - 1e-5 {
        let za = z0 + row as f32 * row_m;
        let zb = (za + rows_per_patch as f32 * row_m).min(z1);
        // This strip shows texture rows from `row + kv` on; its patches start where that row's
        // units do.
        let kv = rng.random_range(0..nv / row_step) * row_step;
        let offset_m = lattice.row_offsets[((row + kv) % nv) as usize] * tile_m;
        // The first patch edge at or before x0 on that row's unit grid.
        let mut xa = x0 + (offset_m - patch_m).rem_euclid(patch_m) - patch_m;
        while xa < x1 - 1e-5 {
            let xb = xa + patch_m;
            let mut ku = rng.random_range(0..nu);
            if lattice.even_shifts && (ku + kv) % 2 == 1 {
                ku = (ku + 1) % nu;
            }
            let (lo, hi) = (xa.max(x0), xb.min(x1));
            if hi - lo > 1e-5 {
                // Metres into the texture at the patch's corner (lo, zb); push_quad's v runs
                // against its second edge, which points to -z here.
                let uv0 = Vec2::new(lo - x0 + ku as f32 * unit_m, zb - z0 + kv as f32 * row_m);
                push_quad(
                    mesh,
                    Vec3::new(lo, 0.0, zb),
                    Vec3::new(hi - lo, 0.0, 0.0),
                    Vec3::new(0.0, 0.0, -(zb - za)),
                    uv0,
                    tile_m,
                );
            }
            xa = xb;
        }
        row += rows_per_patch;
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
#[expect(
    clippy::too_many_lines,
    reason = "one room's floor, ceiling, walls, door gaps and windows built in order from one RNG, whose draw order fixes the generated houses"
)]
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
    let floor_seed = rng.random::<u64>();
    match materials[floor_mat as usize].texture.lattice() {
        Some(lattice) => push_floor_patches(
            &mut floor,
            [inner.x0, inner.z0, inner.x1, inner.z1],
            &lattice,
            floor_tile,
            floor_seed,
        ),
        None => push_quad(
            &mut floor,
            Vec3::new(inner.x0, 0.0, inner.z1),
            Vec3::new(w, 0.0, 0.0),
            Vec3::new(0.0, 0.0, -d),
            Vec2::new(inner.x0, inner.z1),
            floor_tile,
        ),
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The area of each light cell (two triangles) of a mesh of rectangles.
    fn cell_areas(mesh: &Mesh) -> Vec<f32> {
        mesh.indices
            .chunks_exact(6)
            .map(|q| {
                let [a, b, c] = [q[0], q[1], q[2]].map(|i| Vec3::from(mesh.positions[i as usize]));
                (b - a).cross(c - a).length()
            })
            .collect()
    }

    #[test]
    fn floor_patches_cover_the_floor_once_with_shifted_units_on_the_seams() {
        let lattice = Lattice {
            units: [4, 4],
            row_offsets: vec![0.0; 4],
            row_step: 1,
            even_shifts: false,
        };
        let tile_m = 0.8; // 0.2 m tiles: patches of one repeat, 4 × 4 tiles
        let rect = [0.13, -1.0, 4.13, 2.0];
        let mut mesh = Mesh::default();
        push_floor_patches(&mut mesh, rect, &lattice, tile_m, 7);
        let area: f32 = cell_areas(&mesh).iter().sum();
        assert!((area - 12.0).abs() < 1e-3, "covered {area} m² of 12");
        assert!(
            mesh.normals
                .iter()
                .all(|n| (Vec3::from(*n) - Vec3::Y).length() < 1e-6),
            "faces up"
        );
        // Every vertex's texture coordinate sits on the tile grid wherever the vertex sits on
        // the floor's tile grid: patch edges are grout lines.
        for (p, uv) in mesh.positions.iter().zip(&mesh.uvs) {
            for (world, tex) in [(p[0] - rect[0], uv[0]), (p[2] - rect[1], uv[1])] {
                let on_grid = |x: f32| (x - x.round()).abs() < 1e-3;
                if on_grid(world / 0.2) {
                    assert!(on_grid(tex * 4.0), "{p:?} {uv:?}");
                }
            }
        }
        // Cells one repeat apart along x would show the same texture without shifts; with
        // them, few do (1 in 16 by chance).
        let frac = |x: f32| x.rem_euclid(1.0);
        let first = |q: &[u32]| {
            (
                Vec3::from(mesh.positions[q[0] as usize]),
                mesh.uvs[q[0] as usize],
            )
        };
        let cells: Vec<(Vec3, [f32; 2])> = mesh.indices.chunks_exact(6).map(first).collect();
        let (mut pairs, mut same) = (0, 0);
        for (p, uv) in &cells {
            if let Some((_, uv2)) = cells
                .iter()
                .find(|(p2, _)| (*p2 - *p - Vec3::X * tile_m).length() < 1e-4)
            {
                pairs += 1;
                if (frac(uv2[0]) - frac(uv[0])).abs() < 1e-4
                    && (frac(uv2[1]) - frac(uv[1])).abs() < 1e-4
                {
                    same += 1;
                }
            }
        }
        assert!(pairs >= 20, "{pairs} cells one repeat apart");
        assert!(
            same * 3 < pairs,
            "{same} of {pairs} cells show what the cell one repeat before them shows"
        );
        let mut again = Mesh::default();
        push_floor_patches(&mut again, rect, &lattice, tile_m, 7);
        assert_eq!(again, mesh, "the shifts come from the seed alone");
    }

    #[test]
    fn board_rows_start_their_patches_where_the_rows_boards_start() {
        // Two boards per repeat, three rows with their own offsets.
        let lattice = Lattice {
            units: [2, 3],
            row_offsets: vec![0.1, 0.35, 0.0],
            row_step: 1,
            even_shifts: false,
        };
        // 0.35 m boards: two per patch (one repeat), each one light cell (so each quad starts
        // at a board joint).
        let tile_m = 0.7;
        let mut mesh = Mesh::default();
        push_floor_patches(&mut mesh, [0.0, 0.0, 3.0, 1.5], &lattice, tile_m, 3);
        for q in mesh.indices.chunks_exact(6) {
            let i = q[0] as usize;
            let (x, uv) = (mesh.positions[i][0], mesh.uvs[i]);
            // Patches clipped by the floor's ends (within a repeat of them) are split into
            // light cells regardless of joints.
            if x > tile_m + 1e-4 && x < 3.0 - tile_m - 1e-4 {
                // A patch starting inside the floor starts on a board joint of the texture row
                // it shows (its first vertex is on the row's far edge, at the larger v).
                let row = ((uv[1] - 1e-4).rem_euclid(1.0) * 3.0).floor() as usize % 3;
                let from_start = (uv[0] - lattice.row_offsets[row]).rem_euclid(0.5);
                assert!(
                    !(1e-3..=0.5 - 1e-3).contains(&from_start),
                    "patch at x = {x} starts {from_start} into a board (uv {uv:?})"
                );
            }
        }
    }

    #[test]
    fn checker_shifts_keep_the_colours_alternating() {
        let lattice = Lattice {
            units: [2, 2],
            row_offsets: vec![0.0; 2],
            row_step: 1,
            even_shifts: true,
        };
        let mut mesh = Mesh::default();
        push_floor_patches(&mut mesh, [0.0, 0.0, 2.0, 2.0], &lattice, 0.5, 11);
        for (p, uv) in mesh.positions.iter().zip(&mesh.uvs) {
            // A vertex's tile parity in the world and in the texture agree.
            let world = ((p[0] / 0.25).round() + (p[2] / 0.25).round()) as i64;
            let tex = ((uv[0] * 2.0).round() + (uv[1] * 2.0).round()) as i64;
            assert_eq!(world.rem_euclid(2), tex.rem_euclid(2), "{p:?} {uv:?}");
        }
    }

    #[test]
    fn running_bond_rows_keep_alternating() {
        // Four rows, the odd ones shifted by half a tile.
        let lattice = Lattice {
            units: [2, 4],
            row_offsets: vec![0.0, 0.25, 0.0, 0.25],
            row_step: 2,
            even_shifts: false,
        };
        let tile_m = 0.8;
        let mut mesh = Mesh::default();
        push_floor_patches(&mut mesh, [0.0, 0.0, 3.0, 3.0], &lattice, tile_m, 5);
        for q in mesh.indices.chunks_exact(6) {
            let i = q[0] as usize;
            let (z, uv) = (mesh.positions[i][2], mesh.uvs[i]);
            // The floor row below this vertex (the patch's far edge) and the texture row shown.
            let floor_row = ((z - 1e-4) / 0.2).floor() as i64;
            let tex_row = ((uv[1] - 1e-4) * 4.0).floor() as i64;
            assert_eq!(
                floor_row.rem_euclid(2),
                tex_row.rem_euclid(2),
                "z {z} uv {uv:?}"
            );
        }
    }
}
