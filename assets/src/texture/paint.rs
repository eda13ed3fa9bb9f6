//! A float RGB canvas with wrap-around (tileable) or clipped splatting, anti-aliased shapes given
//! by signed distance functions, and colour helpers.

use glam::{Vec2, Vec3};

use crate::Texture;

/// An sRGB colour as stored in specs.
pub type Rgb = [u8; 3];

/// sRGB bytes to `[0, 1]` floats (blending is done in this space; good enough for textures).
pub fn rgb(c: Rgb) -> Vec3 {
    Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32) / 255.0
}

/// `[0, 1]` floats to sRGB bytes (clamped, rounded).
pub fn to_rgb(c: Vec3) -> Rgb {
    let c = (c.clamp(Vec3::ZERO, Vec3::ONE) * 255.0).round();
    [c.x as u8, c.y as u8, c.z as u8]
}

/// HSV (`h` in turns, s, v in [0, 1]) to RGB floats.
pub fn hsv(h: f32, s: f32, v: f32) -> Vec3 {
    let h = h.rem_euclid(1.0) * 6.0;
    let i = h.floor();
    let f = h - i;
    let (s, v) = (s.clamp(0.0, 1.0), v.clamp(0.0, 1.0));
    let p = v * (1.0 - s);
    let q = v * (1.0 - s * f);
    let t = v * (1.0 - s * (1.0 - f));
    match i as i32 {
        0 => Vec3::new(v, t, p),
        1 => Vec3::new(q, v, p),
        2 => Vec3::new(p, v, t),
        3 => Vec3::new(p, q, v),
        4 => Vec3::new(t, p, v),
        _ => Vec3::new(v, p, q),
    }
}

/// RGB floats to HSV (`h` in turns).
pub fn to_hsv(c: Vec3) -> Vec3 {
    let max = c.max_element();
    let min = c.min_element();
    let d = max - min;
    let h = if d < 1e-6 {
        0.0
    } else if max == c.x {
        ((c.y - c.z) / d).rem_euclid(6.0) / 6.0
    } else if max == c.y {
        ((c.z - c.x) / d + 2.0) / 6.0
    } else {
        ((c.x - c.y) / d + 4.0) / 6.0
    };
    let s = if max < 1e-6 { 0.0 } else { d / max };
    Vec3::new(h, s, max)
}

/// Relative luminance-ish grey value of an RGB float colour.
pub fn luma(c: Vec3) -> f32 {
    c.dot(Vec3::new(0.299, 0.587, 0.114))
}

/// Linear interpolation of colours.
pub fn mix(a: Vec3, b: Vec3, t: f32) -> Vec3 {
    a + (b - a) * t
}

/// `smoothstep(e0, e1, x)` (works with `e0 > e1` too, giving a falling edge).
pub fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Coverage of a shape with signed distance `d` (negative inside) for a pixel of size `px` in the
/// same units: a one-pixel anti-aliased edge.
pub fn coverage(d: f32, px: f32) -> f32 {
    (0.5 - d / px.max(1e-6)).clamp(0.0, 1.0)
}

/// Signed distance to an axis-aligned box of half-size `h` centred on the origin.
pub fn sd_box(p: Vec2, h: Vec2) -> f32 {
    let q = p.abs() - h;
    q.max(Vec2::ZERO).length() + q.x.max(q.y).min(0.0)
}

/// Signed distance to a segment `a`–`b` thickened to radius `r` (a capsule).
pub fn sd_capsule(p: Vec2, a: Vec2, b: Vec2, r: f32) -> f32 {
    let pa = p - a;
    let ba = b - a;
    let h = (pa.dot(ba) / ba.length_squared().max(1e-12)).clamp(0.0, 1.0);
    (pa - ba * h).length() - r
}

/// Signed distance to an equilateral-ish triangle of circumradius `r` pointing up (-y).
pub fn sd_triangle(p: Vec2, r: f32) -> f32 {
    let k = 3.0f32.sqrt();
    let mut q = Vec2::new(p.x.abs() - r, -p.y + r / k);
    if q.x + k * q.y > 0.0 {
        q = Vec2::new(q.x - k * q.y, -k * q.x - q.y) / 2.0;
    }
    q.x -= q.x.clamp(-2.0 * r, 0.0);
    -q.length() * q.y.signum()
}

/// A pointed leaf (vesica) along +x from -0.5·len to 0.5·len with maximum half-width `w`;
/// returns `(inside, across)` where `across` is |y| / half-width at that x (0 on the midrib,
/// 1 on the edge) and the signed distance in units of the leaf.
pub fn leaf_shape(p: Vec2, len: f32, w: f32) -> (f32, f32) {
    let x = p.x / len; // [-0.5, 0.5] inside
    let t = (1.0 - (2.0 * x).powi(2)).max(0.0);
    let half = w * t.powf(0.7);
    let d_side = p.y.abs() - half;
    let d_end = p.x.abs() - 0.5 * len;
    let d = d_side.max(d_end);
    let across = if half > 1e-6 {
        (p.y.abs() / half).min(1.0)
    } else {
        1.0
    };
    (d, across)
}

/// Rotates `p` by `-angle` (into the frame of a shape rotated by `angle`).
pub fn unrotate(p: Vec2, angle: f32) -> Vec2 {
    let (s, c) = angle.sin_cos();
    Vec2::new(c * p.x + s * p.y, -s * p.x + c * p.y)
}

/// A float RGB image. With `wrap` set, splats that cross an edge continue on the other side
/// (tileable textures); otherwise they are clipped (decals: rugs, pictures, screens).
pub struct Canvas {
    /// Width in pixels.
    pub w: usize,
    /// Height in pixels.
    pub h: usize,
    /// Pixels, rows top to bottom, RGB in [0, 1] (sRGB-encoded values).
    pub px: Vec<Vec3>,
    /// Whether splats wrap around the edges (tileable) instead of being clipped.
    pub wrap: bool,
}

impl Canvas {
    /// A canvas filled with `c`.
    pub fn new(w: usize, h: usize, c: Vec3, wrap: bool) -> Canvas {
        Canvas {
            w,
            h,
            px: vec![c; w * h],
            wrap,
        }
    }

    /// A canvas whose every pixel is `f(u, v)` at the pixel centre, `u, v ∈ (0, 1)`.
    pub fn from_fn(w: usize, h: usize, wrap: bool, mut f: impl FnMut(f32, f32) -> Vec3) -> Canvas {
        let mut px = Vec::with_capacity(w * h);
        for y in 0..h {
            let v = (y as f32 + 0.5) / h as f32;
            for x in 0..w {
                let u = (x as f32 + 0.5) / w as f32;
                px.push(f(u, v));
            }
        }
        Canvas { w, h, px, wrap }
    }

    /// Applies `f(u, v, colour) -> colour` to every pixel.
    pub fn map(&mut self, mut f: impl FnMut(f32, f32, Vec3) -> Vec3) {
        for y in 0..self.h {
            let v = (y as f32 + 0.5) / self.h as f32;
            for x in 0..self.w {
                let u = (x as f32 + 0.5) / self.w as f32;
                let i = y * self.w + x;
                self.px[i] = f(u, v, self.px[i]);
            }
        }
    }

    /// Size of one pixel in u and in v.
    pub fn pixel(&self) -> Vec2 {
        Vec2::new(1.0 / self.w as f32, 1.0 / self.h as f32)
    }

    /// Splats a shape around `center` (uv) within `extent` (half size in uv): for every pixel in
    /// that window, `f(offset)` with `offset` = pixel centre − `center` in uv returns a colour
    /// and an alpha to blend with (or `None`). Wraps or clips by the canvas mode.
    pub fn splat(
        &mut self,
        center: Vec2,
        extent: Vec2,
        mut f: impl FnMut(Vec2, Vec3) -> Option<(Vec3, f32)>,
    ) {
        let (w, h) = (self.w as f32, self.h as f32);
        let x0 = ((center.x - extent.x) * w - 0.5).floor() as i32;
        let x1 = ((center.x + extent.x) * w - 0.5).ceil() as i32;
        let y0 = ((center.y - extent.y) * h - 0.5).floor() as i32;
        let y1 = ((center.y + extent.y) * h - 0.5).ceil() as i32;
        // Never cover a pixel twice in one splat (a shape larger than the canvas).
        let x1 = x1.min(x0 + self.w as i32 - 1);
        let y1 = y1.min(y0 + self.h as i32 - 1);
        for y in y0..=y1 {
            let yy = if self.wrap {
                y.rem_euclid(self.h as i32)
            } else if y < 0 || y >= self.h as i32 {
                continue;
            } else {
                y
            };
            let pv = (y as f32 + 0.5) / h - center.y;
            for x in x0..=x1 {
                let xx = if self.wrap {
                    x.rem_euclid(self.w as i32)
                } else if x < 0 || x >= self.w as i32 {
                    continue;
                } else {
                    x
                };
                let pu = (x as f32 + 0.5) / w - center.x;
                let i = yy as usize * self.w + xx as usize;
                if let Some((c, a)) = f(Vec2::new(pu, pv), self.px[i]) {
                    let a = a.clamp(0.0, 1.0);
                    if a > 0.0 {
                        self.px[i] = mix(self.px[i], c, a);
                    }
                }
            }
        }
    }

    /// Converts to an RGBA8 texture (alpha 255).
    pub fn to_texture(&self) -> Texture {
        let mut rgba = Vec::with_capacity(self.w * self.h * 4);
        for c in &self.px {
            let b = to_rgb(*c);
            rgba.extend_from_slice(&[b[0], b[1], b[2], 255]);
        }
        Texture {
            width: self.w as u32,
            height: self.h as u32,
            rgba,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_round_trips() {
        for c in [[10u8, 200, 30], [255, 255, 255], [0, 0, 0], [128, 64, 200]] {
            let v = rgb(c);
            let back = hsv(to_hsv(v).x, to_hsv(v).y, to_hsv(v).z);
            assert_eq!(to_rgb(back), c);
        }
    }

    #[test]
    fn sdfs_have_the_right_sign() {
        assert!(sd_box(Vec2::ZERO, Vec2::ONE) < 0.0);
        assert!(sd_box(Vec2::new(2.0, 0.0), Vec2::ONE) > 0.9);
        assert!(sd_capsule(Vec2::new(0.5, 0.05), Vec2::ZERO, Vec2::X, 0.1) < 0.0);
        assert!(sd_triangle(Vec2::ZERO, 1.0) < 0.0);
        assert!(sd_triangle(Vec2::new(0.0, 2.0), 1.0) > 0.0);
        assert!(leaf_shape(Vec2::ZERO, 1.0, 0.2).0 < 0.0);
        assert!(leaf_shape(Vec2::new(0.0, 0.3), 1.0, 0.2).0 > 0.0);
    }

    #[test]
    fn splat_wraps_or_clips() {
        let mut c = Canvas::new(8, 8, Vec3::ZERO, true);
        c.splat(Vec2::new(0.0, 0.0), Vec2::splat(0.1), |_, _| {
            Some((Vec3::ONE, 1.0))
        });
        assert_eq!(c.px[0], Vec3::ONE);
        assert_eq!(c.px[7 * 8 + 7], Vec3::ONE);
        let mut d = Canvas::new(8, 8, Vec3::ZERO, false);
        d.splat(Vec2::new(0.0, 0.0), Vec2::splat(0.1), |_, _| {
            Some((Vec3::ONE, 1.0))
        });
        assert_eq!(d.px[0], Vec3::ONE);
        assert_eq!(d.px[7 * 8 + 7], Vec3::ZERO);
    }
}
