//! Exact clearance: for every floor cell, the x/z distance from its centre to the nearest thing
//! that would touch the agent's cylinder standing there.
//!
//! Two kinds of thing count:
//! - **geometry in the agent's slab**: the part of a triangle with height in
//!   (cell floor + `max_climb_m`, cell floor + `agent_height_m`), projected onto the floor
//!   (the triangle clipped by the two planes, then the distance from the centre to that convex
//!   polygon: zero inside it, else the nearest edge) — the triangles themselves, no
//!   rasterisation;
//! - **floorless cells**: the nearest point of the closed square of any cell without floor (the
//!   floor is known only per cell, so its edge is known to the cell).
//!
//! Distances are exact up to `reach_m` (the agent radius plus one cell is all the grid needs);
//! anything clearer reads `reach_m`. Deterministic: a fixed traversal, no threads.

use glam::Vec2;

use super::edt::squared_distance_cells;
use super::grid::{Frame, Poly, Tri, xz_bounds};

/// Per cell, metres: the clearance of every floor cell (capped at `reach_m`) and 0 for cells
/// without floor (`floor_h` NaN). A cell's slab is (floor + `slab_m.0`, floor + `slab_m.1`);
/// `band_m` is the union of all cells' slabs (triangles outside it block nothing).
pub(crate) fn exact_clearance(
    frame: &Frame,
    tris: &[Tri],
    floor_h: &[f32],
    slab_m: (f32, f32),
    band_m: (f32, f32),
    reach_m: f32,
) -> Vec<f32> {
    let (max_climb_m, agent_height_m) = slab_m;
    let (band_lo, band_hi) = band_m;
    let h = frame.cell_m;
    let mut out: Vec<f32> = floor_h
        .iter()
        .map(|f| if f.is_nan() { 0.0 } else { reach_m })
        .collect();
    floorless_clearance(frame, floor_h, reach_m, &mut out);

    let reach_cells = reach_m / h;
    for t in tris
        .iter()
        .filter(|t| t.y_max > band_lo && t.y_min < band_hi)
    {
        let (lo, hi) = xz_bounds(t);
        // Cells whose centres lie within reach of the triangle's x/z bounding box.
        let a = frame.cell_coords(lo) - 0.5 - reach_cells;
        let b = frame.cell_coords(hi) - 0.5 + reach_cells;
        let clamp = |x: f32, n: usize| (x.max(0.0) as usize).min(n);
        let (i0, i1) = (
            clamp(a.x.ceil(), frame.width),
            clamp(b.x.floor() + 1.0, frame.width),
        );
        let (j0, j1) = (
            clamp(a.y.ceil(), frame.depth),
            clamp(b.y.floor() + 1.0, frame.depth),
        );
        // The clipped footprint depends only on the cell's floor height: keep the last one.
        let mut cached: Option<(u32, Option<Footprint>)> = None;
        for j in j0..j1 {
            for i in i0..i1 {
                let k = frame.index(i, j);
                let f = floor_h[k];
                if f.is_nan() || out[k] == 0.0 {
                    continue;
                }
                let (slab_lo, slab_hi) = (f + max_climb_m, f + agent_height_m);
                if t.y_max <= slab_lo || t.y_min >= slab_hi {
                    continue;
                }
                let footprint = match &cached {
                    Some((bits, fp)) if *bits == f.to_bits() => fp,
                    _ => {
                        &cached
                            .insert((f.to_bits(), Footprint::of(t, slab_lo, slab_hi)))
                            .1
                    }
                };
                if let Some(fp) = footprint {
                    let d = fp.distance(frame.center_xz(i, j));
                    if d < out[k] {
                        out[k] = d;
                    }
                }
            }
        }
    }
    out
}

/// Distance from each floor cell's centre to the nearest floorless cell's closed square, where
/// it is below `out`'s current value.
fn floorless_clearance(frame: &Frame, floor_h: &[f32], reach_m: f32, out: &mut [f32]) {
    let h = frame.cell_m;
    let floorless: Vec<bool> = floor_h.iter().map(|f| f.is_nan()).collect();
    let centre_d2 = squared_distance_cells(&floorless, frame.width, frame.depth);
    // The nearest square is at most half a diagonal nearer than the nearest centre.
    let half_diagonal = std::f32::consts::FRAC_1_SQRT_2;
    let window = (reach_m / h).ceil() as isize + 1;
    for k in 0..frame.len() {
        if floorless[k] || centre_d2[k].sqrt() - half_diagonal >= reach_m / h {
            continue;
        }
        let (i, j) = frame.coords(k);
        let mut best = out[k] / h;
        for dj in -window..=window {
            for di in -window..=window {
                let Some(n) = frame.offset(i, j, di, dj) else {
                    continue;
                };
                if !floorless[n] {
                    continue;
                }
                let gx = (di.abs() as f32 - 0.5).max(0.0);
                let gz = (dj.abs() as f32 - 0.5).max(0.0);
                best = best.min((gx * gx + gz * gz).sqrt());
            }
        }
        out[k] = best * h;
    }
}

/// A triangle's part inside a height slab, projected onto the floor: a convex polygon in x/z
/// (possibly degenerate: a vertical triangle projects to a segment).
pub(crate) struct Footprint {
    v: [Vec2; 9],
    n: usize,
}

impl Footprint {
    /// The part of `t` with height strictly inside (lo, hi), if any.
    pub(crate) fn of(t: &Tri, lo: f32, hi: f32) -> Option<Footprint> {
        let mut p = Poly::triangle(t.v);
        for (at, sign) in [(lo, 1.0), (hi, -1.0)] {
            p = p.clip(1, at, sign);
            if p.n == 0 {
                return None;
            }
        }
        let ys = p.v[..p.n].iter().map(|v| v.y);
        let (y0, y1) = (
            ys.clone().fold(f32::INFINITY, f32::min),
            ys.fold(f32::NEG_INFINITY, f32::max),
        );
        // Geometry that only touches a plane of the slab does not cross it.
        if !(y1 > lo && y0 < hi) {
            return None;
        }
        let mut v = [Vec2::ZERO; 9];
        for (o, q) in v.iter_mut().zip(&p.v[..p.n]) {
            *o = Vec2::new(q.x, q.z);
        }
        Some(Footprint { v, n: p.n })
    }

    /// Distance from `q` to the polygon, metres (0 inside or on it).
    pub(crate) fn distance(&self, q: Vec2) -> f32 {
        let v = &self.v[..self.n];
        let mut best = f32::INFINITY;
        let (mut pos, mut neg) = (false, false);
        for k in 0..v.len() {
            let (a, b) = (v[k], v[(k + 1) % v.len()]);
            let ab = b - a;
            let len2 = ab.length_squared();
            let s = if len2 > 0.0 {
                ((q - a).dot(ab) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            best = best.min(q.distance(a + ab * s));
            let side = ab.x * (q.y - a.y) - ab.y * (q.x - a.x);
            pos |= side > 0.0;
            neg |= side < 0.0;
        }
        // Inside a convex polygon every edge sees the point on the same side (a degenerate one,
        // a segment, sees a point on its line on no side: that point is measured by the edges).
        if v.len() >= 3 && (pos != neg) {
            return 0.0;
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn tri(v: [Vec3; 3]) -> Tri {
        Tri::new(v, false)
    }

    #[test]
    fn a_vertical_wall_is_a_segment_at_its_exact_distance() {
        // The wall x = 1 over z in [0, 2], y in [0, 2].
        let t = tri([
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.0, 2.0, 0.0),
            Vec3::new(1.0, 0.0, 2.0),
        ]);
        let fp = Footprint::of(&t, 0.1, 1.41).expect("crosses the slab");
        assert!((fp.distance(Vec2::new(0.83, 0.5)) - 0.17).abs() < 1e-6);
        assert!((fp.distance(Vec2::new(1.0, 0.5))).abs() < 1e-6);
        // Above the hypotenuse (z + y > 2) the wall is absent in the slab from 0.1 m: its
        // footprint ends at z = 1.9.
        assert!((fp.distance(Vec2::new(1.0, 2.0)) - 0.1).abs() < 1e-5);
    }

    #[test]
    fn a_table_top_blocks_its_whole_footprint_and_a_rug_nothing() {
        let top = tri([
            Vec3::new(0.0, 0.75, 0.0),
            Vec3::new(1.0, 0.75, 0.0),
            Vec3::new(0.0, 0.75, 1.0),
        ]);
        let fp = Footprint::of(&top, 0.1, 1.41).expect("in the slab");
        assert_eq!(fp.distance(Vec2::new(0.2, 0.2)), 0.0);
        assert!((fp.distance(Vec2::new(-0.3, 0.5)) - 0.3).abs() < 1e-6);
        let rug = tri([
            Vec3::new(0.0, 0.1, 0.0),
            Vec3::new(1.0, 0.1, 0.0),
            Vec3::new(0.0, 0.1, 1.0),
        ]);
        assert!(
            Footprint::of(&rug, 0.1, 1.41).is_none(),
            "touches the slab's floor"
        );
    }
}
