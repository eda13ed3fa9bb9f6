//! [`DistanceField`]: the geodesic distance to a set of goals over the navigable cells, by the
//! fast marching method, and the queries a shortest-path follower needs.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::sync::Arc;

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

use super::grid::{Frame, NEIGHBOURS_4, NEIGHBOURS_8, NavGrid};

/// Cells within this many cells (Chebyshev) of a goal, and in line of sight of it, start with
/// their exact Euclidean distance (the front of a point source is too curved for the upwind
/// differences there: with 2 cells the field reads ~1% short at 1 m, with 5 cells 0.25%).
const INIT_RADIUS_CELLS: isize = 5;
const NO_GOAL: u32 = u32::MAX;

/// Geodesic distance, metres, from every navigable cell to the nearest goal.
///
/// Solved by the fast marching method (Sethian) on the Eikonal equation |∇T| = 1 over the
/// 4-neighbour stencil, with second-order upwind differences where two settled cells line up
/// (first-order otherwise). Cells within five cells of a goal, in line of sight of it, start
/// from the exact Euclidean distance. On open floor the field reads at most ~0.3% short of the
/// Euclidean distance beyond 1 m (0.1% beyond 4 m) at 5 cm cells. The field spreads through
/// 4-connected navigable cells, like [`NavGrid::islands`]. (Adding the diagonal stencil and
/// keeping the smaller solution, Hassouna & Farag's multi-stencil FMM, was tried: it reads
/// ~2 cm short everywhere, a 2% error at 1 m.)
///
/// Goals: a goal on a navigable cell is used as given (sub-cell position included). A goal off
/// navigable space (a view point inside the clearance margin, an object centre) is replaced by
/// the nearest navigable cell centre within [`super::NavSpec::goal_snap_radius_m`]; goals with
/// none that near are dropped ([`DistanceField::dropped_goal_count`]). With no goal left every
/// distance is `None`.
///
/// The field owns what it needs (no borrow of the grid), so a follower can keep it.
#[derive(Clone, Debug)]
pub struct DistanceField {
    frame: Frame,
    floor_y_m: f32,
    floor_height_m: Arc<[f32]>,
    /// Per cell, metres; infinite where not navigable or not reached.
    dist_m: Vec<f32>,
    /// Per cell, index into `goals` of the goal its distance leads to.
    goal_of: Vec<u32>,
    goals: Vec<Vec3>,
    dropped: usize,
}

/// A point to drive towards, from [`DistanceField::next_waypoint`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Waypoint {
    /// Where to head: the farthest point along the shortest path, within the look-ahead, that is
    /// in straight line of sight over navigable cells (on the floor height).
    pub position: Vec3,
    /// Unit x/z direction from the query point to `position` (zero when already there).
    pub direction: Vec3,
    /// Geodesic distance from the query point to the goal, metres.
    pub distance_m: f32,
}

/// A shortest path between two points (Habitat's `ShortestPath`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShortestPath {
    /// The start as asked.
    pub requested_start: Vec3,
    /// The end as asked.
    pub requested_end: Vec3,
    /// Polyline from the start to the (possibly snapped) end, corners at cell centres, each
    /// segment in line of sight over navigable cells.
    pub points: Vec<Vec3>,
    /// Geodesic distance of the field at the start, metres.
    pub geodesic_distance_m: f32,
}

impl ShortestPath {
    /// Length of the polyline in x/z, metres.
    pub fn length_m(&self) -> f32 {
        self.points
            .windows(2)
            .map(|w| xz(w[0]).distance(xz(w[1])))
            .sum()
    }
}

fn xz(p: Vec3) -> Vec2 {
    Vec2::new(p.x, p.z)
}

/// Heap key of a cell: the bits of its (non-negative) distance above its index, so that the
/// integer order is smallest distance first, ties by cell index, at the cost of one compare.
pub(super) fn heap_key(d: f32, k: usize) -> Reverse<u64> {
    // + 0.0 turns −0 into +0, whose bits sort first.
    Reverse((((d + 0.0).to_bits() as u64) << 32) | k as u64)
}

/// The distance and cell of a [`heap_key`].
pub(super) fn from_heap_key(Reverse(e): Reverse<u64>) -> (f32, usize) {
    (
        f32::from_bits((e >> 32) as u32),
        (e & u64::from(u32::MAX)) as usize,
    )
}

/// One upwind term a·(T − t)² of the discretised Eikonal equation.
#[derive(Clone, Copy)]
pub(super) struct Term {
    pub(super) a: f64,
    pub(super) t: f64,
}

/// Solves Σ aₖ(T − tₖ)² = 1 with T ≥ every tₖ used, dropping the larger term when two do not
/// admit such a solution.
pub(super) fn solve_terms(terms: &[Term]) -> f64 {
    match terms {
        [] => f64::INFINITY,
        [x] => x.t + 1.0 / x.a.sqrt(),
        [x, y] => {
            let (lo, hi) = if x.t <= y.t { (*x, *y) } else { (*y, *x) };
            let one = lo.t + 1.0 / lo.a.sqrt();
            if one <= hi.t {
                return one;
            }
            let sa = lo.a + hi.a;
            let sat = lo.a * lo.t + hi.a * hi.t;
            let satt = lo.a * lo.t * lo.t + hi.a * hi.t * hi.t;
            let disc = sat * sat - sa * (satt - 1.0);
            if disc < 0.0 {
                return one;
            }
            let t = (sat + disc.sqrt()) / sa;
            if t >= hi.t { t.min(one) } else { one }
        }
        _ => f64::INFINITY,
    }
}

struct Solver<'g> {
    grid: &'g NavGrid,
    f: Frame,
    dist: Vec<f32>,
    known: Vec<bool>,
    goal_of: Vec<u32>,
}

impl Solver<'_> {
    fn settled(&self, k: usize) -> Option<f64> {
        self.known[k].then(|| self.dist[k] as f64)
    }

    /// The upwind term along the direction (di, dj) (spacing `step_m`), if a settled neighbour
    /// exists on either side; second-order when the next cell on that side is settled and
    /// no farther from the goal.
    fn term(&self, i: usize, j: usize, di: isize, dj: isize, step_m: f64) -> Option<Term> {
        let mut best: Option<(f64, isize)> = None;
        for s in [1isize, -1] {
            if let Some(t1) = self
                .f
                .offset(i, j, s * di, s * dj)
                .and_then(|n| self.settled(n))
                && best.is_none_or(|(b, _)| t1 < b)
            {
                best = Some((t1, s));
            }
        }
        let (t1, s) = best?;
        let h2 = step_m * step_m;
        if let Some(t2) = self
            .f
            .offset(i, j, 2 * s * di, 2 * s * dj)
            .and_then(|n| self.settled(n))
            && t2 <= t1
        {
            return Some(Term {
                a: 9.0 / (4.0 * h2),
                t: (4.0 * t1 - t2) / 3.0,
            });
        }
        Some(Term { a: 1.0 / h2, t: t1 })
    }

    /// The solution at cell `k` from its settled axis neighbours.
    fn update(&self, k: usize) -> f32 {
        let (i, j) = self.f.coords(k);
        let h = self.f.cell_m as f64;
        let mut terms = [Term { a: 0.0, t: 0.0 }; 2];
        let mut n = 0;
        for (di, dj) in [(1, 0), (0, 1)] {
            if let Some(t) = self.term(i, j, di, dj, h) {
                terms[n] = t;
                n += 1;
            }
        }
        solve_terms(&terms[..n]) as f32
    }
}

impl DistanceField {
    /// Runs the fast marching method; with `stop_at`, stops once the cells `distance(stop_at)`
    /// reads are settled (the rest of the field is then incomplete: internal use only).
    #[expect(
        clippy::too_many_lines,
        reason = "the fast marching method: goals snapped to seeds, the stop rule's cells, then the one heap loop, over the solver's shared state"
    )]
    pub(crate) fn solve(grid: &NavGrid, goals: &[Vec3], stop_at: Option<Vec3>) -> DistanceField {
        let f = grid.frame();
        let mut s = Solver {
            grid,
            f,
            dist: vec![f32::INFINITY; f.len()],
            known: vec![false; f.len()],
            goal_of: vec![NO_GOAL; f.len()],
        };
        let snap_m = grid.spec().goal_snap_radius_m;
        let mut used = Vec::new();
        for &g in goals {
            let source = match grid.cell_of(g) {
                Some((i, j)) if grid.is_navigable_cell(i, j) => {
                    Some(Vec3::new(g.x, grid.cell_center(i, j).y, g.z))
                }
                _ => grid.snap_within(g, snap_m),
            };
            if let Some(p) = source {
                used.push(p);
            }
        }
        let dropped = goals.len() - used.len();

        // Exact distances next to each goal, then the wavefront from their neighbours.
        let mut heap = BinaryHeap::new();
        let mut seeds = Vec::new();
        for (gi, g) in used.iter().enumerate() {
            let Some((ci, cj)) = f.cell_of(*g) else {
                continue;
            };
            let r = INIT_RADIUS_CELLS;
            for dj in -r..=r {
                for di in -r..=r {
                    let Some(k) = f.offset(ci, cj, di, dj) else {
                        continue;
                    };
                    let island = grid.island_of_index(f.index(ci, cj));
                    if !grid.navigable_index(k) || grid.island_of_index(k) != island {
                        continue;
                    }
                    let (i, j) = f.coords(k);
                    let c = f.center_xz(i, j);
                    if !segment_clear(&f, xz(*g), c, |n| grid.navigable_index(n)) {
                        continue;
                    }
                    let d = c.distance(xz(*g));
                    if d < s.dist[k] {
                        s.dist[k] = d;
                        s.goal_of[k] = gi as u32;
                    }
                    if !s.known[k] {
                        s.known[k] = true;
                        seeds.push(k);
                    }
                }
            }
        }
        let mut field_target: Vec<usize> = Vec::new();
        if let Some(p) = stop_at {
            // Wait only for the cells of p's quad on p's island (others are never reached).
            let island = grid
                .cell_of(p)
                .map(|(i, j)| grid.island_of_index(f.index(i, j)));
            field_target = quad_cells(&f, p)
                .into_iter()
                .flatten()
                .filter(|&k| grid.navigable_index(k) && Some(grid.island_of_index(k)) == island)
                .collect();
            // Different islands (or p off navigable space): nothing to wait for.
            let goal_islands: Vec<u32> = used
                .iter()
                .filter_map(|g| grid.cell_of(*g))
                .map(|(i, j)| grid.island_of_index(f.index(i, j)))
                .collect();
            if !island.is_some_and(|id| goal_islands.contains(&id)) {
                seeds.clear();
                for d in &mut s.dist {
                    *d = f32::INFINITY;
                }
            }
        }
        for &k in &seeds {
            s.relax_neighbours(k, &mut heap);
        }
        let mut waiting = field_target.iter().filter(|&&k| !s.known[k]).count();
        if stop_at.is_some() && waiting == 0 {
            heap.clear();
        }
        while let Some((d, k)) = heap.pop().map(from_heap_key) {
            if s.known[k] || d > s.dist[k] {
                continue;
            }
            s.known[k] = true;
            if stop_at.is_some() && field_target.contains(&k) {
                waiting -= 1;
                if waiting == 0 {
                    break;
                }
            }
            s.relax_neighbours(k, &mut heap);
        }
        if stop_at.is_some() {
            // Unsettled cells hold provisional values: hide them.
            for (d, known) in s.dist.iter_mut().zip(&s.known) {
                if !known {
                    *d = f32::INFINITY;
                }
            }
        }
        DistanceField {
            frame: f,
            floor_y_m: grid.floor_y_m(),
            floor_height_m: grid.floor_heights(),
            dist_m: s.dist,
            goal_of: s.goal_of,
            goals: used,
            dropped,
        }
    }

    /// Goals actually used (after snapping), in the order given.
    pub fn goals(&self) -> &[Vec3] {
        &self.goals
    }

    /// Number of goals dropped for lying farther than the snap radius from navigable space.
    pub fn dropped_goal_count(&self) -> usize {
        self.dropped
    }

    /// The field at the centre of cell (i, j), metres; `None` where not navigable or unreached.
    pub fn cell_distance(&self, i: usize, j: usize) -> Option<f32> {
        if i >= self.frame.width || j >= self.frame.depth {
            return None;
        }
        let d = self.dist_m[self.frame.index(i, j)];
        d.is_finite().then_some(d)
    }

    /// Geodesic distance from `p` to the nearest goal, metres (y ignored); `None` when `p` is
    /// not navigable or cannot reach a goal.
    ///
    /// Bilinear between the four surrounding cell centres when all are reached; otherwise the
    /// smallest of (cell value + straight distance to its centre) over the reached ones. Within
    /// two cells of its goal, at most the straight distance to that goal (exact at the goal).
    pub fn distance(&self, p: Vec3) -> Option<f32> {
        let (ci, cj) = self.frame.cell_of(p)?;
        let own = self.frame.index(ci, cj);
        if !self.dist_m[own].is_finite() {
            return None;
        }
        let q = xz(p);
        let quad = quad_cells(&self.frame, p);
        let values = quad.map(|k| k.map(|k| self.dist_m[k]).filter(|d| d.is_finite()));
        let mut d = if let [Some(a), Some(b), Some(c), Some(e)] = values {
            let u = self.frame.cell_coords(q) - 0.5;
            let fr = u - u.floor();
            let lo = a + (b - a) * fr.x;
            let hi = c + (e - c) * fr.x;
            lo + (hi - lo) * fr.y
        } else {
            quad.iter()
                .zip(values)
                .filter_map(|(k, v)| {
                    let (i, j) = self.frame.coords((*k)?);
                    Some(v? + self.frame.center_xz(i, j).distance(q))
                })
                .fold(f32::INFINITY, f32::min)
        };
        if let Some(g) = self.goals.get(self.goal_of[own] as usize) {
            let straight = xz(*g).distance(q);
            if straight <= INIT_RADIUS_CELLS as f32 * self.frame.cell_m {
                d = d.min(straight);
            }
        }
        Some(d.max(0.0))
    }

    /// Where to drive from `p`: the farthest point of the shortest path within `lookahead_m`
    /// (along the path) that is in line of sight, its direction and the remaining distance.
    /// `None` when `p` has no distance. Use a look-ahead of a few cells to a metre; the
    /// direction never leads off navigable cells in a straight line.
    pub fn next_waypoint(&self, p: Vec3, lookahead_m: f32) -> Option<Waypoint> {
        let distance_m = self.distance(p)?;
        let (ci, cj) = self.frame.cell_of(p)?;
        let start = self.frame.index(ci, cj);
        let q = xz(p);
        let goal = self.goals.get(self.goal_of[start] as usize).copied();
        let mut target: Option<Vec2> = None;
        if let Some(g) = goal
            && xz(g).distance(q) <= lookahead_m.max(self.frame.cell_m)
            && self.line_of_sight(q, xz(g))
        {
            target = Some(xz(g));
        }
        if target.is_none() {
            let mut along_m = 0.0;
            let mut cur = start;
            let mut first: Option<Vec2> = None;
            while let Some((next, step_m)) = self.descend(cur) {
                along_m += step_m;
                let (i, j) = self.frame.coords(next);
                let c = self.frame.center_xz(i, j);
                first.get_or_insert(c);
                if along_m > lookahead_m.max(self.frame.cell_m) || !self.line_of_sight(q, c) {
                    break;
                }
                target = Some(c);
                cur = next;
            }
            // The chain ended at a goal's cells: head for the goal itself when visible.
            if self.descend(cur).is_none()
                && let Some(g) = goal
                && along_m <= lookahead_m
                && self.line_of_sight(q, xz(g))
            {
                target = Some(xz(g));
            }
            target = target.or(first).or(goal.map(xz));
        }
        let t = target.unwrap_or(q);
        let dir = t - q;
        let direction = if dir.length() > 1e-6 {
            let n = dir.normalize();
            Vec3::new(n.x, 0.0, n.y)
        } else {
            Vec3::ZERO
        };
        Some(Waypoint {
            position: self.on_floor(t),
            direction,
            distance_m,
        })
    }

    /// The shortest path from `p` to its goal as a polyline (string-pulled steepest descent on
    /// the cells, corners at cell centres); `None` when `p` has no distance.
    pub fn path_from(&self, p: Vec3) -> Option<Vec<Vec3>> {
        self.distance(p)?;
        let (ci, cj) = self.frame.cell_of(p)?;
        let start = self.frame.index(ci, cj);
        let mut chain: Vec<Vec2> = Vec::new();
        let mut cur = start;
        while let Some((next, _)) = self.descend(cur) {
            let (i, j) = self.frame.coords(next);
            chain.push(self.frame.center_xz(i, j));
            cur = next;
        }
        if let Some(g) = self.goals.get(self.goal_of[cur] as usize) {
            chain.push(xz(*g));
        }
        let mut points = vec![p];
        let mut anchor = xz(p);
        let mut at = 0usize;
        while at < chain.len() {
            let mut k = at;
            while k + 1 < chain.len() && self.line_of_sight(anchor, chain[k + 1]) {
                k += 1;
            }
            anchor = chain[k];
            points.push(self.on_floor(anchor));
            at = k + 1;
        }
        Some(points)
    }

    /// The neighbour of cell `k` the field falls to most steeply (drop per metre), and the step
    /// length; `None` at a local minimum (a goal's cells).
    fn descend(&self, k: usize) -> Option<(usize, f32)> {
        let (i, j) = self.frame.coords(k);
        let here = self.dist_m[k];
        let mut best: Option<(f32, usize, f32)> = None;
        for (di, dj) in NEIGHBOURS_8 {
            let Some(n) = self.frame.offset(i, j, di, dj) else {
                continue;
            };
            let d = self.dist_m[n];
            if d >= here {
                continue;
            }
            let step_m = self.frame.cell_m * if di != 0 && dj != 0 { 2f32.sqrt() } else { 1.0 };
            let slope = (here - d) / step_m;
            if best.is_none_or(|(s, _, _)| slope > s) {
                best = Some((slope, n, step_m));
            }
        }
        best.map(|(_, n, step)| (n, step))
    }

    /// Whether the segment a→b (x/z) crosses only reached cells (supercover traversal; at an
    /// exact corner both side cells must be reached).
    pub fn line_of_sight_xz(&self, a: Vec2, b: Vec2) -> bool {
        self.line_of_sight(a, b)
    }

    fn line_of_sight(&self, a: Vec2, b: Vec2) -> bool {
        segment_clear(&self.frame, a, b, |k| self.dist_m[k].is_finite())
    }

    fn on_floor(&self, p: Vec2) -> Vec3 {
        let y = self
            .frame
            .cell_of(Vec3::new(p.x, 0.0, p.y))
            .map(|(i, j)| self.floor_height_m[self.frame.index(i, j)])
            .filter(|y| !y.is_nan())
            .unwrap_or(self.floor_y_m);
        Vec3::new(p.x, y, p.y)
    }
}

impl Solver<'_> {
    /// Recomputes the unsettled navigable axis neighbours of the just-settled cell `k`.
    fn relax_neighbours(&mut self, k: usize, heap: &mut BinaryHeap<Reverse<u64>>) {
        let (i, j) = self.f.coords(k);
        for (di, dj) in NEIGHBOURS_4 {
            let Some(n) = self.f.offset(i, j, di, dj) else {
                continue;
            };
            if self.known[n] || !self.grid.navigable_index(n) {
                continue;
            }
            let t = self.update(n);
            if t < self.dist[n] {
                self.dist[n] = t;
                self.goal_of[n] = self.goal_of[k];
                heap.push(heap_key(t, n));
            }
        }
    }
}

/// Whether every cell the segment a→b (x/z) crosses satisfies `ok` (supercover traversal,
/// Amanatides & Woo; through an exact corner both side cells must pass). False off the grid.
pub(crate) fn segment_clear(f: &Frame, a: Vec2, b: Vec2, ok: impl Fn(usize) -> bool) -> bool {
    let ok = |i: i64, j: i64| {
        i >= 0
            && j >= 0
            && (i as usize) < f.width
            && (j as usize) < f.depth
            && ok(f.index(i as usize, j as usize))
    };
    let pa = f.cell_coords(a).as_dvec2();
    let pb = f.cell_coords(b).as_dvec2();
    let (mut i, mut j) = (pa.x.floor() as i64, pa.y.floor() as i64);
    let (ei, ej) = (pb.x.floor() as i64, pb.y.floor() as i64);
    let d = pb - pa;
    let (si, sj) = (d.x.signum() as i64, d.y.signum() as i64);
    // Parameter (0 at a, 1 at b) of the next cell edge along each axis, and its increment.
    let first = |p: f64, c: i64, s: i64, dp: f64| {
        if dp == 0.0 {
            f64::INFINITY
        } else if s > 0 {
            ((c + 1) as f64 - p) / dp.abs()
        } else {
            (p - c as f64) / dp.abs()
        }
    };
    let mut tx = first(pa.x, i, si, d.x);
    let mut tz = first(pa.y, j, sj, d.y);
    let dtx = if d.x == 0.0 {
        f64::INFINITY
    } else {
        1.0 / d.x.abs()
    };
    let dtz = if d.y == 0.0 {
        f64::INFINITY
    } else {
        1.0 / d.y.abs()
    };
    let max_steps = (ei - i).abs() + (ej - j).abs() + 2;
    for _ in 0..max_steps {
        if !ok(i, j) {
            return false;
        }
        if (i, j) == (ei, ej) || tx.min(tz) > 1.0 {
            return true;
        }
        const TIE: f64 = 1e-9;
        if (tx - tz).abs() < TIE {
            if !ok(i + si, j) || !ok(i, j + sj) {
                return false;
            }
            i += si;
            j += sj;
            tx += dtx;
            tz += dtz;
        } else if tx < tz {
            i += si;
            tx += dtx;
        } else {
            j += sj;
            tz += dtz;
        }
    }
    ok(i, j)
}

/// The four cells whose centres surround `p`, in the order (i0, j0), (i0+1, j0), (i0, j0+1),
/// (i0+1, j0+1); `None` for those outside the grid.
fn quad_cells(f: &Frame, p: Vec3) -> [Option<usize>; 4] {
    let u = f.cell_coords(xz(p)) - 0.5;
    let (i0, j0) = (u.x.floor() as isize, u.y.floor() as isize);
    let at = |di: isize, dj: isize| {
        let (i, j) = (i0 + di, j0 + dj);
        (i >= 0 && j >= 0 && (i as usize) < f.width && (j as usize) < f.depth)
            .then(|| f.index(i as usize, j as usize))
    };
    [at(0, 0), at(1, 0), at(0, 1), at(1, 1)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_terms_give_the_diagonal_solution() {
        // Both neighbours at 0 with unit spacing: T = 1/√2.
        let t = solve_terms(&[Term { a: 1.0, t: 0.0 }, Term { a: 1.0, t: 0.0 }]);
        assert!((t - 0.5f64.sqrt()).abs() < 1e-12);
        // A far second term is dropped.
        let t = solve_terms(&[Term { a: 1.0, t: 0.0 }, Term { a: 1.0, t: 5.0 }]);
        assert!((t - 1.0).abs() < 1e-12);
    }
}
