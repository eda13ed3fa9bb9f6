//! The release's goal filter: DBSCAN over goal cells, keeping the largest cluster.
//!
//! The release (`imagenav_agent.py`, `_prep_goal_map_input`) runs
//! `DBSCAN(eps=4, min_samples=1)` on the (row, column) indices of the goal map's non-zero cells
//! and keeps the cells labelled with `scipy.stats.mode(c.labels_)`. With `min_samples = 1` every
//! point is a core point, so the clusters are exactly the connected components of the graph
//! that joins two cells at Euclidean distance ≤ `eps` (sklearn's neighbourhoods include the
//! boundary). That is a union-find over a disk of offsets, written here in a few lines instead
//! of a clustering crate (linfa-clustering and friends pull in ndarray and a build many times
//! this file's, for the one case `min_samples = 1` that needs no density estimate).
//!
//! Ties: sklearn labels clusters in the order their first point appears in its input
//! (`goal_map.nonzero()`: row-major), and `scipy.stats.mode` returns the smallest label among
//! equally frequent ones, so the tie goes to the cluster whose first cell comes first in
//! row-major order — here the smallest flat index `y * size + x`.

use std::collections::HashMap;

/// The cells (flat indices `y * size + x` of a `size`-wide map) of the largest cluster of
/// `cells` at distance `eps_cells` (see the module docs), sorted; empty for no cells.
pub fn largest_cluster(cells: &[usize], size: usize, eps_cells: f32) -> Vec<usize> {
    let mut pts = cells.to_vec();
    pts.sort_unstable();
    pts.dedup();
    if pts.len() <= 1 || size == 0 {
        return pts;
    }
    let index: HashMap<usize, usize> = pts.iter().enumerate().map(|(i, &k)| (k, i)).collect();
    let r = eps_cells.max(0.0).floor() as isize;
    let eps2 = eps_cells * eps_cells;
    // Half the disk: each pair is visited once, from its earlier cell.
    let offsets: Vec<(isize, isize)> = (0..=r)
        .flat_map(|dy| (-r..=r).map(move |dx| (dx, dy)))
        .filter(|&(dx, dy)| (dy > 0 || dx > 0) && ((dx * dx + dy * dy) as f32) <= eps2)
        .collect();
    let mut parent: Vec<usize> = (0..pts.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for (i, &k) in pts.iter().enumerate() {
        let (x, y) = ((k % size) as isize, (k / size) as isize);
        for &(dx, dy) in &offsets {
            let (nx, ny) = (x + dx, y + dy);
            if nx < 0 || nx as usize >= size {
                continue;
            }
            if let Some(&j) = index.get(&(ny as usize * size + nx as usize)) {
                let (a, b) = (root(&mut parent, i), root(&mut parent, j));
                if a != b {
                    parent[a.max(b)] = a.min(b);
                }
            }
        }
    }
    // Labels in order of each cluster's first cell; the most frequent, ties to the first.
    let roots: Vec<usize> = (0..pts.len()).map(|i| root(&mut parent, i)).collect();
    let mut count: HashMap<usize, usize> = HashMap::new();
    for &r in &roots {
        *count.entry(r).or_default() += 1;
    }
    let mut best: Option<(usize, usize)> = None;
    for &r in &roots {
        let n = count[&r];
        if best.is_none_or(|(_, b)| n > b) {
            best = Some((r, n));
        }
    }
    let Some((keep, _)) = best else {
        return Vec::new();
    };
    pts.iter()
        .zip(&roots)
        .filter(|&(_, &r)| r == keep)
        .map(|(&k, _)| k)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const SIZE: usize = 100;

    fn at(x: usize, y: usize) -> usize {
        y * SIZE + x
    }

    #[test]
    fn cells_within_eps_chain_into_one_cluster_and_a_stray_is_dropped() {
        // A chain 4 cells apart (joined: the boundary counts) and a stray 5 beyond its end.
        let chain = [at(10, 10), at(14, 10), at(18, 10), at(18, 14)];
        let mut cells = chain.to_vec();
        cells.push(at(23, 14));
        assert_eq!(largest_cluster(&cells, SIZE, 4.0), chain.to_vec());
        // √17 > 4: a knight-like step (4, 1) does not join.
        let pair = [at(0, 0), at(4, 1)];
        assert_eq!(largest_cluster(&pair, SIZE, 4.0).len(), 1);
        assert_eq!(largest_cluster(&pair, SIZE, 4.2).len(), 2);
    }

    #[test]
    fn ties_go_to_the_cluster_first_in_row_major_order_and_rows_do_not_wrap() {
        // Two clusters of two; the one holding the smallest index wins.
        let cells = [at(50, 60), at(51, 60), at(5, 70), at(6, 70)];
        assert_eq!(
            largest_cluster(&cells, SIZE, 4.0),
            vec![at(50, 60), at(51, 60)]
        );
        // The last column of one row and the first of the next are far apart on the map.
        let edge = [at(SIZE - 1, 3), at(0, 4), at(1, 4)];
        assert_eq!(largest_cluster(&edge, SIZE, 4.0), vec![at(0, 4), at(1, 4)]);
        assert!(largest_cluster(&[], SIZE, 4.0).is_empty());
        assert_eq!(
            largest_cluster(&[at(3, 3), at(3, 3)], SIZE, 4.0),
            vec![at(3, 3)]
        );
    }
}
