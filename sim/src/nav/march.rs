//! [`march_grid`]: the fast marching method of [`super::DistanceField`] over an arbitrary
//! passability mask, for maps that are not a [`super::NavGrid`] (an agent's occupancy map).
//!
//! Same numerics as the navigation field: Eikonal |∇T| = 1 on the 4-neighbour stencil,
//! second-order upwind differences where two settled cells line up, first-order otherwise.
//! Distances are in cells (multiply by the cell size for metres). Sources carry a start value
//! (0 for a goal cell, or an exact Euclidean distance to a goal just off the grid's passable
//! cells), so callers can seed the front as precisely as they know it. Marching can stop early:
//! once a given cell is settled, or once the front passes a distance ([`march_grid_within`]).

use std::collections::BinaryHeap;

use super::field::{Entry, Term, solve_terms};

/// A distance field in cells over a `width × height` grid, row-major (`index = y * width + x`).
#[derive(Clone, Debug, PartialEq)]
pub struct GridMarch {
    pub width: usize,
    pub height: usize,
    /// Per cell, cells; infinite where impassable or unreached.
    pub dist_cells: Vec<f32>,
}

impl GridMarch {
    /// Distance at (x, y), `None` off the grid or unreached.
    pub fn at(&self, x: usize, y: usize) -> Option<f32> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let d = self.dist_cells[y * self.width + x];
        d.is_finite().then_some(d)
    }
}

/// Solves the Eikonal equation from `sources` (`(cell index, start value in cells)`) through the
/// cells where `passable[index]` holds. Sources on impassable cells are ignored; the smallest
/// value wins where a cell is listed twice. With `stop_at`, marching ends once that cell is
/// settled (cells not yet settled then read infinite).
pub fn march_grid(
    width: usize,
    height: usize,
    passable: &[bool],
    sources: &[(usize, f32)],
    stop_at: Option<usize>,
) -> GridMarch {
    march(width, height, passable, sources, stop_at, f32::INFINITY)
}

/// [`march_grid`] that stops once the front passes `max_cells`: cells farther read infinite.
pub fn march_grid_within(
    width: usize,
    height: usize,
    passable: &[bool],
    sources: &[(usize, f32)],
    max_cells: f32,
) -> GridMarch {
    march(width, height, passable, sources, None, max_cells)
}

fn march(
    width: usize,
    height: usize,
    passable: &[bool],
    sources: &[(usize, f32)],
    stop_at: Option<usize>,
    max_cells: f32,
) -> GridMarch {
    let n = width * height;
    assert_eq!(
        passable.len(),
        n,
        "passable mask must have width × height cells"
    );
    let mut dist = vec![f32::INFINITY; n];
    let mut known = vec![false; n];
    let mut heap = BinaryHeap::new();
    for &(k, v) in sources {
        if k < n && passable[k] && v.is_finite() && v < dist[k] {
            dist[k] = v.max(0.0);
            heap.push(Entry(dist[k], k as u32));
        }
    }
    let settled = |known: &[bool], dist: &[f32], x: isize, y: isize| -> Option<f64> {
        if x < 0 || y < 0 || x as usize >= width || y as usize >= height {
            return None;
        }
        let k = y as usize * width + x as usize;
        known[k].then(|| dist[k] as f64)
    };
    let term = |known: &[bool], dist: &[f32], x: isize, y: isize, dx: isize, dy: isize| {
        let mut best: Option<(f64, isize)> = None;
        for s in [1isize, -1] {
            if let Some(t1) = settled(known, dist, x + s * dx, y + s * dy)
                && best.is_none_or(|(b, _)| t1 < b)
            {
                best = Some((t1, s));
            }
        }
        let (t1, s) = best?;
        if let Some(t2) = settled(known, dist, x + 2 * s * dx, y + 2 * s * dy)
            && t2 <= t1
        {
            return Some(Term {
                a: 9.0 / 4.0,
                t: (4.0 * t1 - t2) / 3.0,
            });
        }
        Some(Term { a: 1.0, t: t1 })
    };
    while let Some(Entry(d, k)) = heap.pop() {
        let k = k as usize;
        if known[k] || d > dist[k] {
            continue;
        }
        if d > max_cells {
            break;
        }
        known[k] = true;
        if stop_at == Some(k) {
            break;
        }
        let (x, y) = ((k % width) as isize, (k / width) as isize);
        for (dx, dy) in [(1isize, 0isize), (-1, 0), (0, 1), (0, -1)] {
            let (nx, ny) = (x + dx, y + dy);
            if nx < 0 || ny < 0 || nx as usize >= width || ny as usize >= height {
                continue;
            }
            let m = ny as usize * width + nx as usize;
            if known[m] || !passable[m] {
                continue;
            }
            let mut terms = [Term { a: 0.0, t: 0.0 }; 2];
            let mut count = 0;
            for (ax, ay) in [(1, 0), (0, 1)] {
                if let Some(t) = term(&known, &dist, nx, ny, ax, ay) {
                    terms[count] = t;
                    count += 1;
                }
            }
            let t = solve_terms(&terms[..count]) as f32;
            if t < dist[m] {
                dist[m] = t;
                heap.push(Entry(t, m as u32));
            }
        }
    }
    if stop_at.is_some() || max_cells.is_finite() {
        for (d, k) in dist.iter_mut().zip(&known) {
            if !k {
                *d = f32::INFINITY;
            }
        }
    }
    GridMarch {
        width,
        height,
        dist_cells: dist,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn open_grid_is_close_to_euclidean() {
        let (w, h) = (81, 81);
        let passable = vec![true; w * h];
        let c = 40 * w + 40;
        let f = march_grid(w, h, &passable, &[(c, 0.0)], None);
        for (x, y) in [(80usize, 40usize), (40, 0), (70, 70), (50, 60)] {
            let exact = ((x as f32 - 40.0).powi(2) + (y as f32 - 40.0).powi(2)).sqrt();
            let d = f.at(x, y).unwrap();
            assert!(
                (d - exact).abs() < 0.04 * exact + 1.0,
                "({x},{y}): {d} vs {exact}"
            );
        }
    }
}
