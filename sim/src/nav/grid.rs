//! [`NavGrid`]: floor, obstacle and navigable cells of one floor of a scene, its islands, and
//! the point queries (navigable, snap, island, sampling).

use std::sync::Arc;

use glam::{Vec2, Vec3};
use ieve_scenes::Scene;
use serde::{Deserialize, Serialize};

use super::clearance::exact_clearance;
use super::field::{DistanceField, ShortestPath};
use super::spec::{NavError, NavSpec};

/// Upward-facing means a unit normal with y above this.
pub const UP_NORMAL_Y: f32 = 0.9;
/// The largest grid [`NavGrid::build`] accepts, in cells.
pub const MAX_CELLS: usize = 64 << 20;
/// Island id of cells that are not navigable.
pub const NO_ISLAND: u32 = u32::MAX;

const FLOOR: u8 = 1;
const OBSTACLE: u8 = 2;
const NAVIGABLE: u8 = 4;

/// Placement of the grid in the world: cell (i, j) covers x in `origin.x + [i, i+1)·cell_m` and
/// z in `origin.y + [j, j+1)·cell_m`; `i` runs along +x, `j` along +z, index = j·width + i.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Frame {
    pub origin_xz: Vec2,
    pub cell_m: f32,
    pub width: usize,
    pub depth: usize,
}

impl Frame {
    pub fn len(&self) -> usize {
        self.width * self.depth
    }

    pub fn index(&self, i: usize, j: usize) -> usize {
        j * self.width + i
    }

    pub fn coords(&self, index: usize) -> (usize, usize) {
        (index % self.width, index / self.width)
    }

    /// Continuous cell coordinates of a world point (cell (i, j) spans [i, i+1) × [j, j+1)).
    pub fn cell_coords(&self, p: Vec2) -> Vec2 {
        (p - self.origin_xz) / self.cell_m
    }

    pub fn cell_of(&self, p: Vec3) -> Option<(usize, usize)> {
        let c = self.cell_coords(Vec2::new(p.x, p.z));
        if !(c.x >= 0.0 && c.y >= 0.0) {
            return None;
        }
        let (i, j) = (c.x as usize, c.y as usize);
        (i < self.width && j < self.depth).then_some((i, j))
    }

    /// Signed neighbour (i + di, j + dj), if inside.
    pub fn offset(&self, i: usize, j: usize, di: isize, dj: isize) -> Option<usize> {
        let (a, b) = (i as isize + di, j as isize + dj);
        (a >= 0 && b >= 0 && (a as usize) < self.width && (b as usize) < self.depth)
            .then(|| self.index(a as usize, b as usize))
    }

    pub fn center_xz(&self, i: usize, j: usize) -> Vec2 {
        self.origin_xz + (Vec2::new(i as f32, j as f32) + 0.5) * self.cell_m
    }
}

/// A connected component of navigable cells (4-connected, like the distance field's stencil).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Island {
    /// Index into [`NavGrid::islands`].
    pub id: u32,
    /// Number of navigable cells.
    pub cell_count: u32,
    /// Navigable area, m² (cells × cell area).
    pub area_m2: f32,
    /// Mean of the cell centres (y = the main floor).
    pub centroid: Vec3,
    /// Largest x/z distance from the centroid to a cell centre, metres (Habitat's island radius).
    pub radius_m: f32,
}

/// A triangle prepared for rasterisation.
pub(crate) struct Tri {
    pub v: [Vec3; 3],
    pub up: bool,
    pub y_min: f32,
    pub y_max: f32,
}

impl Tri {
    pub fn new(v: [Vec3; 3], up: bool) -> Tri {
        Tri {
            v,
            up,
            y_min: v[0].y.min(v[1].y).min(v[2].y),
            y_max: v[0].y.max(v[1].y).max(v[2].y),
        }
    }
}

fn prepare(scene: &Scene) -> Vec<Tri> {
    scene
        .indices
        .chunks_exact(3)
        .map(|t| {
            let vs = [0, 1, 2].map(|k| scene.vertices[t[k] as usize]);
            let v = vs.map(|x| x.position);
            let mut n = (v[1] - v[0]).cross(v[2] - v[0]).normalize_or_zero();
            // Winding is not always trustworthy (thresholds are wound down, normals fixed up):
            // the authored vertex normals decide the side.
            let authored = vs[0].normal + vs[1].normal + vs[2].normal;
            if authored.dot(n) < 0.0 {
                n = -n;
            }
            Tri::new(v, n.y > UP_NORMAL_Y)
        })
        .filter(|t| t.v.iter().all(|p| p.is_finite()))
        .collect()
}

/// The height with the most upward-facing area (1 cm bins of the triangle centroids' heights),
/// as the area-weighted mean height of that bin.
fn detect_floor_y(tris: &[Tri]) -> Option<f32> {
    let mut bins: std::collections::BTreeMap<i64, (f64, f64)> = Default::default();
    for t in tris.iter().filter(|t| t.up) {
        let area = 0.5 * (t.v[1] - t.v[0]).cross(t.v[2] - t.v[0]).length() as f64;
        let y = (t.v[0].y + t.v[1].y + t.v[2].y) as f64 / 3.0;
        let e = bins.entry((y * 100.0).round() as i64).or_default();
        e.0 += area;
        e.1 += area * y;
    }
    let (_, (area, ay)) = bins
        .into_iter()
        .filter(|(_, (a, _))| *a > 0.0)
        .max_by(|a, b| a.1.0.total_cmp(&b.1.0).then(b.0.cmp(&a.0)))?;
    Some((ay / area) as f32)
}

fn cross2(a: Vec2, b: Vec2) -> f32 {
    a.x * b.y - a.y * b.x
}

/// The height of the triangle above the point (x, z), if the point lies inside its x/z
/// projection (edges included).
fn height_at(t: &Tri, p: Vec2) -> Option<f32> {
    let [a, b, c] = t.v.map(|v| Vec2::new(v.x, v.z));
    let area = cross2(b - a, c - a);
    if area.abs() < 1e-12 {
        return None;
    }
    let w0 = cross2(b - p, c - p) / area;
    let w1 = cross2(c - p, a - p) / area;
    let w2 = 1.0 - w0 - w1;
    const EDGE: f32 = -1e-5;
    (w0 >= EDGE && w1 >= EDGE && w2 >= EDGE).then(|| w0 * t.v[0].y + w1 * t.v[1].y + w2 * t.v[2].y)
}

/// A convex polygon of at most 9 vertices (a triangle clipped by four half-planes).
pub(crate) struct Poly {
    pub v: [Vec3; 9],
    pub n: usize,
}

impl Poly {
    pub fn triangle(t: [Vec3; 3]) -> Poly {
        let mut v = [Vec3::ZERO; 9];
        v[..3].copy_from_slice(&t);
        Poly { v, n: 3 }
    }

    /// Keeps the part where `sign · (p[axis] - at) >= -eps` (Sutherland–Hodgman).
    pub fn clip(&self, axis: usize, at: f32, sign: f32) -> Poly {
        const EPS: f32 = 1e-5;
        let mut out = Poly {
            v: [Vec3::ZERO; 9],
            n: 0,
        };
        let d = |p: Vec3| sign * (p[axis] - at);
        for k in 0..self.n {
            let (a, b) = (self.v[k], self.v[(k + 1) % self.n]);
            let (da, db) = (d(a), d(b));
            let (ina, inb) = (da >= -EPS, db >= -EPS);
            if ina && out.n < 9 {
                out.v[out.n] = a;
                out.n += 1;
            }
            if ina != inb && out.n < 9 {
                let s = da / (da - db);
                out.v[out.n] = a + (b - a) * s.clamp(0.0, 1.0);
                out.n += 1;
            }
        }
        out
    }
}

/// The height range of the part of the triangle above the square [x0, x1] × [z0, z1], if any
/// (closed square, so geometry on a cell edge touches both cells).
fn column_height_range(t: &Tri, x0: f32, x1: f32, z0: f32, z1: f32) -> Option<(f32, f32)> {
    let mut p = Poly::triangle(t.v);
    for (axis, at, sign) in [(0, x0, 1.0), (0, x1, -1.0), (2, z0, 1.0), (2, z1, -1.0)] {
        p = p.clip(axis, at, sign);
        if p.n == 0 {
            return None;
        }
    }
    let ys = p.v[..p.n].iter().map(|v| v.y);
    Some((
        ys.clone().fold(f32::INFINITY, f32::min),
        ys.fold(f32::NEG_INFINITY, f32::max),
    ))
}

/// Navigation grid of one floor of a scene (see the [module docs](crate::nav)).
///
/// Built once per scene by [`NavGrid::build`]; every query is read-only, so one grid can be
/// shared across threads.
#[derive(Clone, Debug)]
pub struct NavGrid {
    spec: NavSpec,
    scene: String,
    frame: Frame,
    floor_y_m: f32,
    /// Floor height per cell, metres; NaN where no floor.
    floor_height_m: Arc<[f32]>,
    flags: Vec<u8>,
    /// Distance from the cell centre to the nearest geometry in its slab or floorless cell,
    /// metres, exact up to the agent radius plus one cell (clearer cells read that cap).
    clearance_m: Vec<f32>,
    island_of: Vec<u32>,
    islands: Vec<Island>,
    /// Navigable cell indices grouped by island (ascending index within an island).
    island_cells: Vec<u32>,
    /// `island_cells[island_start[k]..island_start[k + 1]]` are island k's cells.
    island_start: Vec<usize>,
    /// Navigable cell indices in ascending order.
    navigable_cells: Vec<u32>,
}

impl NavGrid {
    /// Rasterises the scene into floor, obstacle and navigable cells and labels the islands.
    ///
    /// Errors on an invalid spec, an empty scene, a scene without floor, or a grid larger than
    /// [`MAX_CELLS`].
    #[expect(
        clippy::too_many_lines,
        reason = "the grid's passes (floor heights, obstacles, clearance, islands) share the cell arrays"
    )]
    pub fn build(scene: &Scene, spec: &NavSpec) -> Result<NavGrid, NavError> {
        spec.validate()?;
        let tris = prepare(scene);
        if tris.is_empty() {
            return Err(NavError::EmptyScene {
                scene: scene.name.clone(),
            });
        }
        let floor_y_m = match spec.floor_y_m {
            Some(y) => y,
            None => detect_floor_y(&tris).ok_or_else(|| NavError::NoUpwardSurface {
                scene: scene.name.clone(),
            })?,
        };
        let h = spec.cell_m;
        let climb = spec.max_climb_m;

        // The grid spans the x/z bounds of the geometry plus one empty cell on every side, so
        // the border is never floor and the clearance transform sees it as blocked.
        let (lo, hi) = tris.iter().flat_map(|t| t.v).fold(
            (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(Vec2::new(p.x, p.z)), hi.max(Vec2::new(p.x, p.z))),
        );
        let origin_xz = lo - Vec2::splat(h);
        let size = ((hi - lo) / h).ceil() + 2.0;
        let (wf, df) = (size.x.max(1.0), size.y.max(1.0));
        if wf * df > MAX_CELLS as f32 {
            return Err(NavError::GridTooLarge {
                scene: scene.name.clone(),
                width: wf as usize,
                depth: df as usize,
                cell_m: h,
                max_cells: MAX_CELLS,
            });
        }
        let frame = Frame {
            origin_xz,
            cell_m: h,
            width: wf as usize,
            depth: df as usize,
        };

        // Floor: the highest upward-facing surface within max_climb of the floor height above
        // the cell centre.
        let mut floor_h = vec![f32::NAN; frame.len()];
        let (floor_lo, floor_hi) = (floor_y_m - climb - 1e-4, floor_y_m + climb + 1e-4);
        for t in tris
            .iter()
            .filter(|t| t.up && t.y_max >= floor_lo && t.y_min <= floor_hi)
        {
            let (i0, i1, j0, j1) = centre_range(&frame, t);
            for j in j0..j1 {
                for i in i0..i1 {
                    if let Some(y) = height_at(t, frame.center_xz(i, j))
                        && (floor_lo..=floor_hi).contains(&y)
                    {
                        let f = &mut floor_h[frame.index(i, j)];
                        if f.is_nan() || y > *f {
                            *f = y;
                        }
                    }
                }
            }
        }
        let (mut band_lo, mut band_hi) = (f32::INFINITY, f32::NEG_INFINITY);
        for &f in floor_h.iter().filter(|f| !f.is_nan()) {
            band_lo = band_lo.min(f + climb);
            band_hi = band_hi.max(f + spec.agent_height_m);
        }
        if band_lo > band_hi {
            return Err(NavError::NoFloor {
                scene: scene.name.clone(),
                floor_y_m,
                max_climb_m: climb,
            });
        }

        // Obstacles: any part of a triangle inside the slab (floor + climb, floor + height)
        // over the cell's closed square.
        let mut flags: Vec<u8> = floor_h
            .iter()
            .map(|f| if f.is_nan() { 0 } else { FLOOR })
            .collect();
        for t in tris
            .iter()
            .filter(|t| t.y_max > band_lo && t.y_min < band_hi)
        {
            let (i0, i1, j0, j1) = square_range(&frame, t);
            for j in j0..j1 {
                for i in i0..i1 {
                    let k = frame.index(i, j);
                    if flags[k] != FLOOR {
                        continue;
                    }
                    let (lo_y, hi_y) = (floor_h[k] + climb, floor_h[k] + spec.agent_height_m);
                    if t.y_max <= lo_y || t.y_min >= hi_y {
                        continue;
                    }
                    let x0 = origin_xz.x + i as f32 * h;
                    let z0 = origin_xz.y + j as f32 * h;
                    if let Some((a, b)) = column_height_range(t, x0, x0 + h, z0, z0 + h)
                        && b > lo_y
                        && a < hi_y
                    {
                        flags[k] |= OBSTACLE;
                    }
                }
            }
        }

        // Clearance: the exact distance from each floor cell's centre to the geometry in its
        // slab and to floorless cells (see `clearance.rs`). A cell is navigable when it is
        // floor, not an obstacle, and its centre keeps the agent radius from all of it.
        let clearance_m = exact_clearance(
            &frame,
            &tris,
            &floor_h,
            (climb, spec.agent_height_m),
            (band_lo, band_hi),
            spec.agent_radius_m + h,
        );
        let min_clearance_m = spec.agent_radius_m - 1e-5;
        for (f, c) in flags.iter_mut().zip(&clearance_m) {
            if *f == FLOOR && *c >= min_clearance_m {
                *f |= NAVIGABLE;
            }
        }

        let mut grid = NavGrid {
            spec: spec.clone(),
            scene: scene.name.clone(),
            frame,
            floor_y_m,
            floor_height_m: floor_h.into(),
            flags,
            clearance_m,
            island_of: Vec::new(),
            islands: Vec::new(),
            island_cells: Vec::new(),
            island_start: Vec::new(),
            navigable_cells: Vec::new(),
        };
        grid.label_islands();
        Ok(grid)
    }

    /// 4-connected components in ascending cell order (deterministic ids).
    fn label_islands(&mut self) {
        let f = self.frame;
        let mut island_of = vec![NO_ISLAND; f.len()];
        let mut islands = Vec::new();
        let mut island_cells: Vec<u32> = Vec::new();
        let mut island_start = vec![0usize];
        let mut stack = Vec::new();
        for seed in 0..f.len() {
            if self.flags[seed] & NAVIGABLE == 0 || island_of[seed] != NO_ISLAND {
                continue;
            }
            let id = islands.len() as u32;
            let first = island_cells.len();
            island_of[seed] = id;
            stack.push(seed);
            while let Some(k) = stack.pop() {
                island_cells.push(k as u32);
                let (i, j) = f.coords(k);
                for (di, dj) in NEIGHBOURS_4 {
                    if let Some(n) = f.offset(i, j, di, dj)
                        && self.flags[n] & NAVIGABLE != 0
                        && island_of[n] == NO_ISLAND
                    {
                        island_of[n] = id;
                        stack.push(n);
                    }
                }
            }
            let cells = &mut island_cells[first..];
            cells.sort_unstable();
            let sum = cells.iter().fold(Vec2::ZERO, |s, &k| {
                let (i, j) = f.coords(k as usize);
                s + f.center_xz(i, j)
            });
            let centroid = sum / cells.len() as f32;
            let radius_m = cells
                .iter()
                .map(|&k| {
                    let (i, j) = f.coords(k as usize);
                    f.center_xz(i, j).distance(centroid)
                })
                .fold(0.0f32, f32::max);
            islands.push(Island {
                id,
                cell_count: cells.len() as u32,
                area_m2: cells.len() as f32 * f.cell_m * f.cell_m,
                centroid: Vec3::new(centroid.x, self.floor_y_m, centroid.y),
                radius_m,
            });
            island_start.push(island_cells.len());
        }
        let mut navigable_cells = island_cells.clone();
        navigable_cells.sort_unstable();
        self.island_of = island_of;
        self.islands = islands;
        self.island_cells = island_cells;
        self.island_start = island_start;
        self.navigable_cells = navigable_cells;
    }

    pub(crate) fn frame(&self) -> Frame {
        self.frame
    }

    pub(crate) fn floor_heights(&self) -> Arc<[f32]> {
        self.floor_height_m.clone()
    }

    pub(crate) fn navigable_index(&self, k: usize) -> bool {
        self.flags[k] & NAVIGABLE != 0
    }

    pub(crate) fn island_of_index(&self, k: usize) -> u32 {
        self.island_of[k]
    }

    /// The spec the grid was built with.
    pub fn spec(&self) -> &NavSpec {
        &self.spec
    }

    /// Name of the scene the grid was built from.
    pub fn scene_name(&self) -> &str {
        &self.scene
    }

    /// Cells along +x.
    pub fn width(&self) -> usize {
        self.frame.width
    }

    /// Cells along +z.
    pub fn depth(&self) -> usize {
        self.frame.depth
    }

    /// Cell edge, metres.
    pub fn cell_m(&self) -> f32 {
        self.frame.cell_m
    }

    /// World (x, z) of the corner of cell (0, 0); cell (i, j) covers
    /// `origin + [i, i+1)·cell_m` × `origin + [j, j+1)·cell_m`.
    pub fn origin_xz(&self) -> Vec2 {
        self.frame.origin_xz
    }

    /// Height of the main floor (given or detected), metres.
    pub fn floor_y_m(&self) -> f32 {
        self.floor_y_m
    }

    /// The cell (i, j) containing the world point (its y is ignored: the grid is one floor).
    pub fn cell_of(&self, p: Vec3) -> Option<(usize, usize)> {
        self.frame.cell_of(p)
    }

    /// Centre of cell (i, j), at its floor height (the main floor where it has none).
    pub fn cell_center(&self, i: usize, j: usize) -> Vec3 {
        let c = self.frame.center_xz(i, j);
        Vec3::new(c.x, self.cell_floor_y(self.frame.index(i, j)), c.y)
    }

    fn cell_floor_y(&self, k: usize) -> f32 {
        let y = self.floor_height_m[k];
        if y.is_nan() { self.floor_y_m } else { y }
    }

    fn flag(&self, i: usize, j: usize, bit: u8) -> bool {
        i < self.frame.width
            && j < self.frame.depth
            && self.flags[self.frame.index(i, j)] & bit != 0
    }

    /// Whether cell (i, j) has floor under it (false outside the grid).
    pub fn is_floor_cell(&self, i: usize, j: usize) -> bool {
        self.flag(i, j, FLOOR)
    }

    /// Whether geometry crosses the agent's slab over cell (i, j) (false outside the grid).
    pub fn is_obstacle_cell(&self, i: usize, j: usize) -> bool {
        self.flag(i, j, OBSTACLE)
    }

    /// Whether the agent's centre may stand in cell (i, j) (false outside the grid).
    pub fn is_navigable_cell(&self, i: usize, j: usize) -> bool {
        self.flag(i, j, NAVIGABLE)
    }

    /// Distance in x/z from the centre of cell (i, j) to the nearest geometry that would touch
    /// the agent standing there (any triangle inside its height slab) or to the nearest cell
    /// without floor, metres; exact up to `agent_radius_m + cell_m`, and that cap beyond it;
    /// 0 where the cell has no floor; `None` outside the grid.
    pub fn clearance_m(&self, i: usize, j: usize) -> Option<f32> {
        (i < self.frame.width && j < self.frame.depth)
            .then(|| self.clearance_m[self.frame.index(i, j)])
    }

    /// Number of navigable cells.
    pub fn navigable_cell_count(&self) -> usize {
        self.navigable_cells.len()
    }

    /// Navigable area, m².
    pub fn navigable_area_m2(&self) -> f32 {
        self.navigable_cells.len() as f32 * self.frame.cell_m * self.frame.cell_m
    }

    /// Whether the agent may stand at `p`: the cell containing it is navigable (y ignored).
    pub fn is_navigable(&self, p: Vec3) -> bool {
        self.cell_of(p)
            .is_some_and(|(i, j)| self.is_navigable_cell(i, j))
    }

    /// The navigable cell centre nearest to `p` in x/z, on its floor height; `None` only when
    /// nothing is navigable.
    pub fn snap(&self, p: Vec3) -> Option<Vec3> {
        self.snap_within(p, f32::INFINITY)
    }

    /// Like [`NavGrid::snap`], but only within `max_m` (x/z distance) of `p`.
    pub fn snap_within(&self, p: Vec3, max_m: f32) -> Option<Vec3> {
        self.snap_index(p, max_m).map(|k| {
            let (i, j) = self.frame.coords(k);
            self.cell_center(i, j)
        })
    }

    /// Index of the navigable cell whose centre is nearest to `p`, within `max_m`.
    pub(crate) fn snap_index(&self, p: Vec3, max_m: f32) -> Option<usize> {
        if self.navigable_cells.is_empty() || !p.x.is_finite() || !p.z.is_finite() {
            return None;
        }
        let f = self.frame;
        let q = Vec2::new(p.x, p.z);
        let c = f.cell_coords(q);
        let ci = (c.x.floor().max(0.0) as usize).min(f.width - 1);
        let cj = (c.y.floor().max(0.0) as usize).min(f.depth - 1);
        // Distance from p to the start cell's centre bounds how much closer a ring can get.
        let slack = q.distance(f.center_xz(ci, cj));
        let mut best: Option<(f32, usize)> = None;
        let max_ring = f.width.max(f.depth);
        for r in 0..=max_ring {
            let ring_min = r as f32 * f.cell_m - slack;
            if ring_min > max_m || best.is_some_and(|(d, _)| d <= ring_min) {
                break;
            }
            let r = r as isize;
            for dj in -r..=r {
                let step = if dj.abs() == r {
                    1
                } else {
                    (2 * r).max(1) as usize
                };
                for di in (-r..=r).step_by(step) {
                    let Some(k) = f.offset(ci, cj, di, dj) else {
                        continue;
                    };
                    if self.flags[k] & NAVIGABLE == 0 {
                        continue;
                    }
                    let (i, j) = f.coords(k);
                    let d = q.distance(f.center_xz(i, j));
                    if d <= max_m && best.is_none_or(|(bd, bk)| d < bd || (d == bd && k < bk)) {
                        best = Some((d, k));
                    }
                }
            }
        }
        best.map(|(_, k)| k)
    }

    /// The island of the cell containing `p`; `None` where `p` is not navigable.
    pub fn island(&self, p: Vec3) -> Option<u32> {
        let (i, j) = self.cell_of(p)?;
        let id = self.island_of[self.frame.index(i, j)];
        (id != NO_ISLAND).then_some(id)
    }

    /// Radius of the island containing `p` (see [`Island::radius_m`]); 0 where `p` is not
    /// navigable.
    pub fn island_radius(&self, p: Vec3) -> f32 {
        self.island(p)
            .map_or(0.0, |id| self.islands[id as usize].radius_m)
    }

    /// All islands, by id (ids follow the cell order, not the size).
    pub fn islands(&self) -> &[Island] {
        &self.islands
    }

    /// A navigable point drawn uniformly by area, from a source of uniform numbers in [0, 1)
    /// (three draws: a cell, then a point in it; in cells whose clearance exceeds the agent
    /// radius by less than half a cell diagonal the point is pulled towards the centre so that it
    /// keeps the radius too); `None` when nothing is navigable. Deterministic given the source, e.g.
    /// `grid.sample_navigable(&mut || rng.next_f32())` with a [`super::SplitMix64`].
    pub fn sample_navigable(&self, uniform: &mut impl FnMut() -> f32) -> Option<Vec3> {
        self.sample_from(&self.navigable_cells, uniform)
    }

    /// Like [`NavGrid::sample_navigable`], restricted to one island; `None` for an unknown id.
    pub fn sample_navigable_on_island(
        &self,
        island: u32,
        uniform: &mut impl FnMut() -> f32,
    ) -> Option<Vec3> {
        let k = island as usize;
        let range = self.island_start.get(k).copied()?..self.island_start.get(k + 1).copied()?;
        self.sample_from(&self.island_cells[range], uniform)
    }

    fn sample_from(&self, cells: &[u32], uniform: &mut impl FnMut() -> f32) -> Option<Vec3> {
        if cells.is_empty() {
            return None;
        }
        let unit = |u: f32| {
            if u.is_finite() {
                u.clamp(0.0, 0.999_999)
            } else {
                0.0
            }
        };
        let pick = ((unit(uniform()) * cells.len() as f32) as usize).min(cells.len() - 1);
        let k = cells[pick] as usize;
        let (i, j) = self.frame.coords(k);
        let (du, dv) = (unit(uniform()) - 0.5, unit(uniform()) - 0.5);
        let f = self.frame;
        // Off the centre only as far as the cell's spare clearance allows, so the point itself
        // keeps the agent radius (cells next to obstacles give their centre).
        let spare = (self.clearance_m[k] - self.spec.agent_radius_m).max(0.0);
        let shrink = (spare / (f.cell_m * std::f32::consts::FRAC_1_SQRT_2)).min(1.0);
        let c = f.center_xz(i, j) + Vec2::new(du, dv) * f.cell_m * shrink;
        Some(Vec3::new(c.x, self.cell_floor_y(k), c.y))
    }

    /// Geodesic distance field to the nearest of `goals` over the navigable cells (see
    /// [`DistanceField`] for how goals off navigable space are handled).
    pub fn distance_field(&self, goals: &[Vec3]) -> DistanceField {
        DistanceField::solve(self, goals, None)
    }

    /// Geodesic distance from `a` to `b`, metres; `None` when either is off navigable space
    /// (after snapping `b` like a goal) or they lie on different islands. Stops the wavefront as
    /// soon as `a` is settled.
    pub fn geodesic_distance(&self, a: Vec3, b: Vec3) -> Option<f32> {
        DistanceField::solve(self, &[b], Some(a)).distance(a)
    }

    /// Geodesic distance from `start` to the nearest of `goals` (early-stopping like
    /// [`NavGrid::geodesic_distance`]).
    pub fn geodesic_distance_to_any(&self, start: Vec3, goals: &[Vec3]) -> Option<f32> {
        DistanceField::solve(self, goals, Some(start)).distance(start)
    }

    /// The shortest path from `start` to `end` as a polyline (Habitat's `ShortestPath`);
    /// `None` when no path exists.
    pub fn shortest_path(&self, start: Vec3, end: Vec3) -> Option<ShortestPath> {
        let field = DistanceField::solve(self, &[end], None);
        let distance_m = field.distance(start)?;
        Some(ShortestPath {
            requested_start: start,
            requested_end: end,
            points: field.path_from(start)?,
            geodesic_distance_m: distance_m,
        })
    }

    /// A debug picture (binary PPM, one pixel per cell, row 0 = smallest z, column 0 = smallest
    /// x): navigable cells coloured by island, floor too close to obstacles light grey,
    /// obstacles red, no floor black.
    pub fn to_ppm(&self) -> Vec<u8> {
        let f = self.frame;
        let mut out = format!("P6\n{} {}\n255\n", f.width, f.depth).into_bytes();
        for k in 0..f.len() {
            let flags = self.flags[k];
            let rgb = if flags & NAVIGABLE != 0 {
                island_colour(self.island_of[k])
            } else if flags & OBSTACLE != 0 {
                [200, 40, 40]
            } else if flags & FLOOR != 0 {
                [200, 200, 200]
            } else {
                [0, 0, 0]
            };
            out.extend_from_slice(&rgb);
        }
        out
    }
}

/// The four axis neighbours.
pub(crate) const NEIGHBOURS_4: [(isize, isize); 4] = [(1, 0), (-1, 0), (0, 1), (0, -1)];

/// Eight neighbours: the four axis ones first, then the diagonals.
pub(crate) const NEIGHBOURS_8: [(isize, isize); 8] = [
    (1, 0),
    (-1, 0),
    (0, 1),
    (0, -1),
    (1, 1),
    (-1, -1),
    (1, -1),
    (-1, 1),
];

fn island_colour(id: u32) -> [u8; 3] {
    let h = (id as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40;
    [
        80 + (h & 0x7f) as u8,
        120 + ((h >> 8) & 0x7f) as u8,
        80 + ((h >> 16) & 0x7f) as u8,
    ]
}

/// Cells whose centres lie within the triangle's x/z bounding box: (i0, i1, j0, j1), half-open.
fn centre_range(f: &Frame, t: &Tri) -> (usize, usize, usize, usize) {
    let (lo, hi) = xz_bounds(t);
    let a = f.cell_coords(lo) - 0.5;
    let b = f.cell_coords(hi) - 0.5;
    let clamp = |x: f32, n: usize| (x.max(0.0) as usize).min(n);
    (
        clamp(a.x.ceil(), f.width),
        clamp(b.x.floor() + 1.0, f.width),
        clamp(a.y.ceil(), f.depth),
        clamp(b.y.floor() + 1.0, f.depth),
    )
}

/// Cells whose closed squares meet the triangle's x/z bounding box: (i0, i1, j0, j1), half-open.
fn square_range(f: &Frame, t: &Tri) -> (usize, usize, usize, usize) {
    const EPS: f32 = 1e-4;
    let (lo, hi) = xz_bounds(t);
    let a = f.cell_coords(lo) - EPS;
    let b = f.cell_coords(hi) + EPS;
    let clamp = |x: f32, n: usize| (x.max(0.0) as usize).min(n);
    (
        clamp(a.x.floor(), f.width),
        clamp(b.x.floor() + 1.0, f.width),
        clamp(a.y.floor(), f.depth),
        clamp(b.y.floor() + 1.0, f.depth),
    )
}

pub(crate) fn xz_bounds(t: &Tri) -> (Vec2, Vec2) {
    let p = t.v.map(|v| Vec2::new(v.x, v.z));
    (p[0].min(p[1]).min(p[2]), p[0].max(p[1]).max(p[2]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tri(v: [Vec3; 3]) -> Tri {
        Tri::new(v, false)
    }

    #[test]
    fn a_vertical_wall_on_a_cell_edge_touches_both_columns() {
        let t = tri([
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 2.0, 0.0),
            Vec3::new(1.0, 0.0, 2.0),
        ]);
        assert!(column_height_range(&t, 0.95, 1.0, 0.5, 0.55).is_some());
        assert!(column_height_range(&t, 1.0, 1.05, 0.5, 0.55).is_some());
        assert!(column_height_range(&t, 1.05, 1.1, 0.5, 0.55).is_none());
        // Above the hypotenuse (z + y > 2) the wall is absent.
        let (lo, hi) = column_height_range(&t, 0.95, 1.05, 1.5, 1.55).expect("crosses");
        assert!(lo.abs() < 1e-5 && (hi - 0.5).abs() < 1e-4, "{lo} {hi}");
    }

    #[test]
    fn height_at_interpolates_inside_only() {
        let t = tri([
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(0.0, 0.0, 1.0),
        ]);
        let y = height_at(&t, Vec2::new(0.25, 0.25)).expect("inside");
        assert!((y - 0.25).abs() < 1e-6);
        assert!(height_at(&t, Vec2::new(0.8, 0.8)).is_none());
    }
}
