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

use super::field::{Term, from_heap_key, heap_key, solve_terms};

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
    // The march runs on a copy padded by 2 impassable cells per side, so the stencil needs no
    // bounds checks; `settled` holds a cell's distance once it is settled, infinity before.
    const PAD: usize = 2;
    let pw = width + 2 * PAD;
    let ph = height + 2 * PAD;
    let at = |k: usize| (k / width + PAD) * pw + k % width + PAD;
    let mut open = vec![false; pw * ph];
    for y in 0..height {
        let row = (y + PAD) * pw + PAD;
        open[row..row + width].copy_from_slice(&passable[y * width..(y + 1) * width]);
    }
    let mut dist = vec![f32::INFINITY; pw * ph];
    let mut settled = vec![f32::INFINITY; pw * ph];
    let mut heap = BinaryHeap::new();
    for &(k, v) in sources {
        if k < n && passable[k] && v.is_finite() {
            let p = at(k);
            if v < dist[p] {
                dist[p] = v.max(0.0);
                heap.push(heap_key(dist[p], p));
            }
        }
    }
    let stop_at = stop_at.filter(|&k| k < n).map(at);
    // The upwind term along one axis (`step` = 1 or the padded width): the smaller settled
    // neighbour (the + side on ties), second order where the next cell beyond is settled and
    // no larger.
    let term = |settled: &[f32], m: usize, step: usize| -> Option<Term> {
        let (plus, minus) = (settled[m + step], settled[m - step]);
        let (t1, far) = if minus < plus {
            (minus, settled[m - 2 * step])
        } else {
            (plus, settled[m + 2 * step])
        };
        if !t1.is_finite() {
            return None;
        }
        let t1 = t1 as f64;
        if far.is_finite() && far as f64 <= t1 {
            return Some(Term {
                a: 9.0 / 4.0,
                t: (4.0 * t1 - far as f64) / 3.0,
            });
        }
        Some(Term { a: 1.0, t: t1 })
    };
    while let Some((d, k)) = heap.pop().map(from_heap_key) {
        if settled[k].is_finite() || d > dist[k] {
            continue;
        }
        if d > max_cells {
            break;
        }
        settled[k] = d;
        if stop_at == Some(k) {
            break;
        }
        for m in [k + 1, k - 1, k + pw, k - pw] {
            if settled[m].is_finite() || !open[m] {
                continue;
            }
            let mut terms = [Term { a: 0.0, t: 0.0 }; 2];
            let mut count = 0;
            for step in [1, pw] {
                if let Some(t) = term(&settled, m, step) {
                    terms[count] = t;
                    count += 1;
                }
            }
            let t = solve_terms(&terms[..count]) as f32;
            if t < dist[m] {
                dist[m] = t;
                heap.push(heap_key(t, m));
            }
        }
    }
    let early = stop_at.is_some() || max_cells.is_finite();
    let mut out = vec![f32::INFINITY; n];
    for (y, row) in out.chunks_exact_mut(width).enumerate() {
        let p = (y + PAD) * pw + PAD;
        let src = if early {
            &settled[p..p + width]
        } else {
            &dist[p..p + width]
        };
        row.copy_from_slice(src);
    }
    let dist = out;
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
