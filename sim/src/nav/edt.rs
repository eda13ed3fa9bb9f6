//! Exact squared Euclidean distance transform on a grid (Felzenszwalb & Huttenlocher 2012):
//! two passes of the 1-D lower envelope of parabolas, linear in the number of cells.

/// Squared distance, in cells², from every cell centre to the nearest cell centre where
/// `blocked` is true (`f32::INFINITY` everywhere when nothing is blocked). Row-major, `width`
/// cells per row.
pub(crate) fn squared_distance_cells(blocked: &[bool], width: usize, depth: usize) -> Vec<f32> {
    const FAR: f64 = 1e20;
    let mut grid: Vec<f64> = blocked.iter().map(|&b| if b { 0.0 } else { FAR }).collect();
    let n = width.max(depth);
    let mut f = vec![0.0f64; n];
    let mut d = vec![0.0f64; n];
    let mut v = vec![0usize; n];
    let mut z = vec![0.0f64; n + 1];
    // Columns (along z), then rows (along x).
    for i in 0..width {
        for (j, fj) in f.iter_mut().enumerate().take(depth) {
            *fj = grid[j * width + i];
        }
        transform_1d(&f[..depth], &mut d[..depth], &mut v, &mut z);
        for (j, dj) in d.iter().enumerate().take(depth) {
            grid[j * width + i] = *dj;
        }
    }
    for row in grid.chunks_exact_mut(width) {
        f[..width].copy_from_slice(row);
        transform_1d(&f[..width], &mut d[..width], &mut v, &mut z);
        row.copy_from_slice(&d[..width]);
    }
    grid.into_iter()
        .map(|x| {
            if x >= FAR * 0.5 {
                f32::INFINITY
            } else {
                x as f32
            }
        })
        .collect()
}

/// 1-D squared distance transform of the sampled function `f` into `d`.
fn transform_1d(f: &[f64], d: &mut [f64], v: &mut [usize], z: &mut [f64]) {
    let n = f.len();
    if n == 0 {
        return;
    }
    let mut k = 0usize;
    v[0] = 0;
    z[0] = f64::NEG_INFINITY;
    z[1] = f64::INFINITY;
    for q in 1..n {
        let fq = f[q] + (q * q) as f64;
        loop {
            let p = v[k];
            let s = (fq - (f[p] + (p * p) as f64)) / (2.0 * (q as f64 - p as f64));
            // z[0] = -inf, so this never pops the first parabola.
            if s <= z[k] {
                k -= 1;
                continue;
            }
            k += 1;
            v[k] = q;
            z[k] = s;
            z[k + 1] = f64::INFINITY;
            break;
        }
    }
    k = 0;
    for (q, dq) in d.iter_mut().enumerate() {
        while z[k + 1] < q as f64 {
            k += 1;
        }
        let p = v[k];
        let dx = q as f64 - p as f64;
        *dq = dx * dx + f[p];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_brute_force() {
        let (w, h) = (23, 17);
        let blocked: Vec<bool> = (0..w * h).map(|k| (k * 7919) % 13 == 0).collect();
        let got = squared_distance_cells(&blocked, w, h);
        for j in 0..h {
            for i in 0..w {
                let mut best = f32::INFINITY;
                for jj in 0..h {
                    for ii in 0..w {
                        if blocked[jj * w + ii] {
                            let dx = i as f32 - ii as f32;
                            let dz = j as f32 - jj as f32;
                            best = best.min(dx * dx + dz * dz);
                        }
                    }
                }
                assert_eq!(got[j * w + i], best, "cell ({i}, {j})");
            }
        }
    }

    #[test]
    fn nothing_blocked_is_infinite() {
        let got = squared_distance_cells(&[false; 12], 4, 3);
        assert!(got.iter().all(|d| d.is_infinite()));
    }
}
