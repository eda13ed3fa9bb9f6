//! Hash-based, deterministic, tileable noise: value noise, fBm, ridged noise and cellular
//! (Worley) noise on a lattice that wraps with an integer period, so that a texture sampled over
//! `u, v ∈ [0, 1)` at `x = u · period` repeats seamlessly.

/// A 32-bit integer hash of a lattice point and a seed (murmur3 finaliser over a mixed key).
#[inline]
pub fn hash(x: i32, y: i32, seed: u32) -> u32 {
    let mut h = (x as u32).wrapping_mul(0x8da6_b343)
        ^ (y as u32).wrapping_mul(0xd816_3841)
        ^ seed.wrapping_mul(0xcb1a_b31f).wrapping_add(0x9e37_79b9);
    h ^= h >> 16;
    h = h.wrapping_mul(0x85eb_ca6b);
    h ^= h >> 13;
    h = h.wrapping_mul(0xc2b2_ae35);
    h ^= h >> 16;
    h
}

/// [`hash`] mapped to `[0, 1)`.
#[inline]
pub fn hash01(x: i32, y: i32, seed: u32) -> f32 {
    (hash(x, y, seed) >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// Folds a 64-bit seed and a stream id into a 32-bit noise seed.
pub fn sub_seed(seed: u64, stream: u32) -> u32 {
    let lo = seed as u32;
    let hi = (seed >> 32) as u32;
    hash(lo as i32, hi as i32, stream.wrapping_mul(0x2545_f491))
}

#[inline]
fn fade(t: f32) -> f32 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

/// Value noise in `[0, 1]` at `(x, y)` on a lattice wrapping with period `(px, py)` (≥ 1).
#[inline]
pub fn value(x: f32, y: f32, px: i32, py: i32, seed: u32) -> f32 {
    let (px, py) = (px.max(1), py.max(1));
    let xf = x.floor();
    let yf = y.floor();
    let (fx, fy) = (fade(x - xf), fade(y - yf));
    let x0 = (xf as i32).rem_euclid(px);
    let y0 = (yf as i32).rem_euclid(py);
    let x1 = (x0 + 1) % px;
    let y1 = (y0 + 1) % py;
    let a = hash01(x0, y0, seed);
    let b = hash01(x1, y0, seed);
    let c = hash01(x0, y1, seed);
    let d = hash01(x1, y1, seed);
    let top = a + (b - a) * fx;
    let bottom = c + (d - c) * fx;
    top + (bottom - top) * fy
}

/// Fractal sum of `octaves` value-noise layers, each at twice the frequency (and period) of the
/// previous one, amplitudes falling by `gain`. Result roughly in `[-1, 1]`, mean 0.
pub fn fbm(x: f32, y: f32, px: i32, py: i32, octaves: u32, gain: f32, seed: u32) -> f32 {
    let mut sum = 0.0;
    let mut amp = 1.0;
    let mut norm = 0.0;
    let (mut f, mut ppx, mut ppy) = (1.0f32, px, py);
    for o in 0..octaves.max(1) {
        sum += amp * (value(x * f, y * f, ppx, ppy, seed.wrapping_add(o * 1013)) * 2.0 - 1.0);
        norm += amp;
        amp *= gain;
        f *= 2.0;
        ppx = ppx.saturating_mul(2);
        ppy = ppy.saturating_mul(2);
    }
    sum / norm
}

/// Ridged noise in `[0, 1]`: sharp crests where the fBm crosses zero (veins, creases, ridges).
pub fn ridged(x: f32, y: f32, px: i32, py: i32, octaves: u32, seed: u32) -> f32 {
    1.0 - fbm(x, y, px, py, octaves, 0.5, seed).abs().min(1.0)
}

/// The result of a cellular-noise lookup.
#[derive(Clone, Copy, Debug)]
pub struct Cell {
    /// Distance to the nearest feature point (lattice units).
    pub f1: f32,
    /// Distance to the second nearest one.
    pub f2: f32,
    /// A hash identifying the nearest cell.
    pub id: u32,
}

/// Cellular (Worley) noise with one jittered feature point per lattice cell; wraps with period
/// `(px, py)`. `jitter` in [0, 1] moves the points away from the cell centres.
pub fn cellular(x: f32, y: f32, px: i32, py: i32, jitter: f32, seed: u32) -> Cell {
    let (px, py) = (px.max(1), py.max(1));
    let xi = x.floor() as i32;
    let yi = y.floor() as i32;
    let mut f1 = f32::MAX;
    let mut f2 = f32::MAX;
    let mut id = 0;
    for dy in -1..=1 {
        for dx in -1..=1 {
            let cx = xi + dx;
            let cy = yi + dy;
            let wx = cx.rem_euclid(px);
            let wy = cy.rem_euclid(py);
            let h = hash(wx, wy, seed);
            let jx = 0.5 + (((h & 0xffff) as f32 / 65535.0) - 0.5) * jitter;
            let jy = 0.5 + (((h >> 16) as f32 / 65535.0) - 0.5) * jitter;
            let ddx = cx as f32 + jx - x;
            let ddy = cy as f32 + jy - y;
            let d = (ddx * ddx + ddy * ddy).sqrt();
            if d < f1 {
                f2 = f1;
                f1 = d;
                id = h;
            } else if d < f2 {
                f2 = d;
            }
        }
    }
    Cell { f1, f2, id }
}

/// Signed shortest difference on the unit torus: `a - b` wrapped into `[-0.5, 0.5)`.
#[inline]
pub fn wrap_delta(a: f32, b: f32) -> f32 {
    let d = a - b;
    d - (d + 0.5).floor()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_noise_wraps_and_is_bounded() {
        for i in 0..200 {
            let x = i as f32 * 0.173;
            let y = i as f32 * 0.311;
            let v = value(x, y, 5, 7, 42);
            assert!((0.0..=1.0).contains(&v));
            assert!((v - value(x + 5.0, y, 5, 7, 42)).abs() < 1e-5);
            assert!((v - value(x, y + 7.0, 5, 7, 42)).abs() < 1e-5);
            let f = fbm(x, y, 4, 4, 5, 0.5, 3);
            assert!((f - fbm(x + 4.0, y - 4.0, 4, 4, 5, 0.5, 3)).abs() < 1e-4);
            assert!((-1.0..=1.0).contains(&f));
            let c = cellular(x, y, 6, 6, 1.0, 9);
            let c2 = cellular(x + 6.0, y + 12.0, 6, 6, 1.0, 9);
            assert!((c.f1 - c2.f1).abs() < 1e-4 && c.id == c2.id);
            assert!(c.f1 <= c.f2);
        }
    }

    #[test]
    fn hashes_differ_by_seed_and_are_spread() {
        let mean: f32 = (0..1000).map(|i| hash01(i, 0, 1)).sum::<f32>() / 1000.0;
        assert!((mean - 0.5).abs() < 0.05);
        let same = (0..100).filter(|&i| hash(i, 3, 1) == hash(i, 3, 2)).count();
        assert_eq!(same, 0);
        assert_ne!(sub_seed(1, 0), sub_seed(1, 1));
        assert_ne!(sub_seed(1, 0), sub_seed(2, 0));
        assert!((wrap_delta(0.95, 0.05) + 0.1).abs() < 1e-6);
    }
}
