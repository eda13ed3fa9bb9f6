//! Decal textures, drawn once over a physical size: rugs, paintings and TV screens.

use std::f32::consts::TAU;

use glam::{Vec2, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::noise::{cellular, fbm, hash01, ridged, sub_seed, value};
use super::paint::{
    Canvas, Rgb, coverage, hsv, mix, rgb, sd_box, sd_capsule, sd_triangle, smoothstep, unrotate,
};
use super::{PictureStyle, RugPattern, TextureSpec};

/// Renders a decal spec (rugs, pictures, screens); repeating specs go to their renderer.
pub(super) fn render_decal(spec: &TextureSpec, n: usize) -> Canvas {
    match spec {
        TextureSpec::Carpet {
            field,
            border,
            accent,
            ink,
            pattern,
            size_m,
            seed,
        } => carpet(
            n,
            [rgb(*field), rgb(*border), rgb(*accent), rgb(*ink)],
            *pattern,
            *size_m,
            *seed,
        ),
        TextureSpec::Screen {
            image,
            size_m,
            seed,
        } => screen(n, *image, *size_m, *seed),
        TextureSpec::Picture {
            style,
            palette,
            size_m,
            seed,
        } => picture(n, *style, palette, *size_m, *seed),
        other => super::families::render_repeating(other, n),
    }
}

// -------------------------------------------------------------------------------------------
// Rugs
// -------------------------------------------------------------------------------------------

struct Band {
    y0: f32,
    y1: f32,
    color: Vec3,
    zigzag: Option<Vec3>,
}

struct Blob {
    at: Vec2,
    size: Vec2,
    angle: f32,
    kind: u8,
    color: Vec3,
}

#[expect(
    clippy::too_many_lines,
    reason = "one texture painted layer by layer from one seed, whose draw order fixes the generated textures: split, the layers would pass their shared parameters around"
)]
fn carpet(n: usize, cols: [Vec3; 4], pattern: RugPattern, size_m: [f32; 2], seed: u64) -> Canvas {
    let [field, border, accent, ink] = cols;
    let s = |k: u32| sub_seed(seed, k);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xca4e_7000);
    let (w, l) = (size_m[0].max(0.2), size_m[1].max(0.2));
    let m = w.min(l);
    let b1 = (m * rng.random_range(0.06..0.1)).clamp(0.04, 0.2);
    let b2 = b1 * 1.45;
    let period = b1 * rng.random_range(1.0..1.5);
    let px_m = (w / n as f32).max(l / n as f32);
    let (hw, hl) = ((w * 0.5 - b2).max(0.05), (l * 0.5 - b2).max(0.05));
    // Stripes and blobs are drawn from precomputed lists.
    let mut bands = Vec::new();
    if pattern == RugPattern::Stripes {
        let palette = [field, accent, border, ink, mix(field, accent, 0.5)];
        let mut y = -hl;
        while y < hl {
            let h = rng.random_range(0.04..0.22);
            let color = palette[rng.random_range(0..palette.len())];
            let zigzag = rng
                .random_bool(0.4)
                .then(|| palette[rng.random_range(0..palette.len())]);
            bands.push(Band {
                y0: y,
                y1: (y + h).min(hl),
                color,
                zigzag,
            });
            y += h;
        }
    }
    let mut blobs = Vec::new();
    if pattern == RugPattern::Abstract {
        for _ in 0..rng.random_range(4..9) {
            blobs.push(Blob {
                at: Vec2::new(rng.random_range(-hw..hw), rng.random_range(-hl..hl)),
                size: Vec2::new(rng.random_range(0.1..0.5), rng.random_range(0.1..0.5)) * m,
                angle: rng.random_range(0.0..TAU),
                kind: rng.random_range(0..4),
                color: [accent, border, ink, mix(field, ink, 0.3)][rng.random_range(0..4)],
            });
        }
    }
    let floret_p = rng.random_range(0.1..0.16);
    let lattice_p = rng.random_range(0.14..0.24);
    Canvas::from_fn(n, n, false, |u, v| {
        let x = u * w;
        let y = v * l;
        let e = x.min(w - x).min(y).min(l - y);
        let pile = 1.0
            + 0.1
                * (value(
                    u * n as f32 / 3.0,
                    v * n as f32 / 3.0,
                    1 << 20,
                    1 << 20,
                    s(1),
                ) - 0.5)
            + 0.06 * (hash01((u * n as f32) as i32, (v * n as f32) as i32, s(2)) - 0.5)
            + 0.05 * fbm(u * 4.0, v * 4.0, 1 << 10, 1 << 10, 3, 0.5, s(3));
        let near_side = x.min(w - x) < y.min(l - y);
        let along = if near_side { y } else { x };
        let c = if e < b1 {
            let across = e - b1 * 0.5;
            let ph = ((along / period).fract() - 0.5) * period;
            let dm = ph.abs() + across.abs();
            if e < px_m * 1.5 || (e - b1).abs() < px_m * 1.2 || dm < b1 * 0.14 {
                ink
            } else if dm < b1 * 0.34 {
                accent
            } else {
                border
            }
        } else if e < b2 {
            let k = (along / (b1 * 0.12)).floor() as i32;
            if (e - b2).abs() < px_m * 1.2 {
                ink
            } else if k.rem_euclid(2) == 0 {
                accent
            } else {
                mix(accent, ink, 0.6)
            }
        } else {
            let fx = x - w * 0.5;
            let fy = y - l * 0.5;
            match pattern {
                RugPattern::Medallion => medallion(fx, fy, hw, hl, floret_p, px_m, cols),
                RugPattern::Lattice => {
                    let a = (fx + fy) / lattice_p;
                    let b = (fx - fy) / lattice_p;
                    let da = (a - a.round()).abs() * lattice_p;
                    let db = (b - b.round()).abs() * lattice_p;
                    let line = da.min(db);
                    let cell = (a.floor() as i32 + b.floor() as i32).rem_euclid(2);
                    let centre = Vec2::new(a.fract().abs() - 0.5, b.fract().abs() - 0.5).abs();
                    if line < 0.006 + px_m * 0.5 {
                        ink
                    } else if centre.x + centre.y < 0.18 {
                        if cell == 0 { accent } else { border }
                    } else if cell == 0 {
                        field
                    } else {
                        mix(field, accent, 0.3)
                    }
                }
                RugPattern::Stripes => {
                    let band = bands.iter().find(|b| fy >= b.y0 && fy < b.y1);
                    match band {
                        Some(b) => {
                            let mut c = b.color;
                            if let Some(zc) = b.zigzag {
                                let h = b.y1 - b.y0;
                                let zp = h * 1.2;
                                let tri = ((fx / zp).fract().abs() - 0.5).abs() * 2.0;
                                let zy = b.y0 + h * (0.2 + 0.6 * tri);
                                if (fy - zy).abs() < h * 0.12 + px_m * 0.5 {
                                    c = zc;
                                }
                            }
                            if (fy - b.y0).abs() < px_m * 0.8 {
                                c *= 0.7;
                            }
                            c
                        }
                        None => field,
                    }
                }
                RugPattern::Abstract => {
                    let mut c = field;
                    let p = Vec2::new(fx, fy);
                    for b in &blobs {
                        let q = unrotate(p - b.at, b.angle);
                        let d = match b.kind {
                            0 => q.length() - b.size.x * 0.5,
                            1 => sd_box(q, b.size * 0.5),
                            2 => (q.length() - b.size.x * 0.5).abs() - 0.02,
                            _ => sd_capsule(
                                q,
                                Vec2::new(-b.size.x, 0.0),
                                Vec2::new(b.size.x, 0.0),
                                0.012,
                            ),
                        };
                        if d < 0.0 {
                            c = b.color;
                        } else if d < px_m * 1.5 {
                            c = mix(c, ink, 0.7);
                        }
                    }
                    c
                }
            }
        };
        c * pile
    })
}

fn medallion(fx: f32, fy: f32, hw: f32, hl: f32, floret_p: f32, px: f32, cols: [Vec3; 4]) -> Vec3 {
    let [field, border, accent, ink] = cols;
    let dm = fx.abs() / (hw * 0.6) + fy.abs() / (hl * 0.6);
    let line = |d: f32, at: f32, scale: f32| ((d - at) * scale).abs() < px * 1.2;
    let scale = hw.min(hl) * 0.6;
    if dm < 1.0 {
        if line(dm, 1.0, scale) || line(dm, 0.62, scale) || line(dm, 0.3, scale) {
            return ink;
        }
        if dm < 0.3 {
            // Star in the centre.
            let th = fy.atan2(fx);
            let star = (0.55 + 0.45 * (4.0 * th).cos().abs()) * 0.3;
            return if dm < star { border } else { accent };
        }
        if dm < 0.62 {
            let k = (fx * 40.0).cos() * (fy * 40.0).cos();
            return if k > 0.55 { border } else { accent };
        }
        return mix(accent, border, 0.35);
    }
    let dc = (hw - fx.abs()) / (hw * 0.4) + (hl - fy.abs()) / (hl * 0.4);
    if dc < 1.0 {
        return if line(dc, 1.0, scale * 0.66) {
            ink
        } else {
            mix(accent, border, 0.35)
        };
    }
    // Field with florets on a grid.
    let g = Vec2::new(fx, fy) / floret_p;
    let cell = g.floor();
    let local = (g - cell - Vec2::splat(0.5)) * floret_p;
    let th = local.y.atan2(local.x);
    let r = floret_p * (0.12 + 0.14 * (2.0 * th).cos().abs());
    let d = local.length() - r;
    if d < 0.0 {
        if local.length() < floret_p * 0.06 {
            ink
        } else {
            accent
        }
    } else if d < px * 1.2 {
        ink
    } else {
        field
    }
}

// -------------------------------------------------------------------------------------------
// Pictures
// -------------------------------------------------------------------------------------------

/// What is left of a landscape's contrast seen through a window by a camera exposed for the
/// room (outdoor light is several stops brighter).
const DAYLIGHT_CONTRAST: f32 = 0.3;

fn picture(n: usize, style: PictureStyle, palette: &[Rgb], size_m: [f32; 2], seed: u64) -> Canvas {
    let aspect = (size_m[0] / size_m[1].max(1e-3)).clamp(0.2, 5.0);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x9a1e_77e5);
    let mut palette: Vec<Vec3> = palette.iter().map(|&c| rgb(c)).collect();
    if palette.is_empty() {
        let h0 = rng.random::<f32>();
        for i in 0..4 {
            palette.push(hsv(
                h0 + i as f32 * rng.random_range(0.1..0.35),
                rng.random_range(0.3..0.9),
                rng.random_range(0.3..0.95),
            ));
        }
    }
    let mut cv = match style {
        PictureStyle::Daylight => {
            let mut cv = landscape(n, aspect, &mut rng);
            cv.map(|_, _, c| Vec3::ONE - (Vec3::ONE - c) * DAYLIGHT_CONTRAST);
            return cv;
        }
        PictureStyle::Landscape => landscape(n, aspect, &mut rng),
        PictureStyle::Abstract => abstract_art(n, aspect, &palette, &mut rng),
        PictureStyle::Geometric => mondrian(n, aspect, &palette, &mut rng),
    };
    // Paint and canvas texture.
    let s = |k: u32| sub_seed(seed, k);
    cv.map(|u, v, c| {
        let brush = (value(u * 30.0, v * 160.0, 1 << 16, 1 << 16, s(1)) - 0.5) * 0.06;
        let grain = (value(u * 110.0, v * 110.0, 1 << 16, 1 << 16, s(2)) - 0.5) * 0.05;
        c * (1.0 + brush + grain)
    });
    cv
}

#[expect(
    clippy::too_many_lines,
    reason = "one texture painted layer by layer from one seed, whose draw order fixes the generated textures: split, the layers would pass their shared parameters around"
)]
fn landscape(n: usize, aspect: f32, rng: &mut ChaCha8Rng) -> Canvas {
    let seed = rng.random::<u32>();
    let horizon = rng.random_range(0.42..0.62);
    let (sky_top, sky_hor, sun_col) = match rng.random_range(0..3) {
        0 => (
            Vec3::new(0.22, 0.42, 0.78),
            Vec3::new(0.74, 0.84, 0.95),
            Vec3::new(1.0, 0.97, 0.85),
        ),
        1 => (
            Vec3::new(0.18, 0.18, 0.42),
            Vec3::new(0.98, 0.6, 0.35),
            Vec3::new(1.0, 0.85, 0.5),
        ),
        _ => (
            Vec3::new(0.52, 0.56, 0.62),
            Vec3::new(0.82, 0.82, 0.8),
            Vec3::new(0.95, 0.95, 0.9),
        ),
    };
    let sun = Vec2::new(
        rng.random_range(0.15..0.85),
        rng.random_range(0.08..(horizon - 0.12)),
    );
    let sun_r = rng.random_range(0.03..0.06);
    let mountain = hsv(
        rng.random_range(0.55..0.75),
        rng.random_range(0.15..0.4),
        rng.random_range(0.3..0.5),
    );
    struct Ridge {
        base: f32,
        amp: f32,
        freq: f32,
        color: Vec3,
        seed: u32,
    }
    let layers = rng.random_range(2..5);
    let ridges: Vec<Ridge> = (0..layers)
        .map(|k| {
            let far = 1.0 - k as f32 / layers as f32;
            Ridge {
                base: horizon - rng.random_range(0.03..0.12) * far - 0.01,
                amp: rng.random_range(0.06..0.2) * (0.5 + 0.5 * far),
                freq: rng.random_range(1.5..4.0),
                color: mix(mountain * (0.7 + 0.3 * (1.0 - far)), sky_hor, 0.65 * far),
                seed: rng.random::<u32>(),
            }
        })
        .collect();
    let ground = [
        hsv(
            rng.random_range(0.2..0.32),
            rng.random_range(0.4..0.7),
            rng.random_range(0.35..0.6),
        ),
        hsv(
            rng.random_range(0.1..0.2),
            rng.random_range(0.35..0.6),
            rng.random_range(0.45..0.7),
        ),
        hsv(
            rng.random_range(0.22..0.3),
            rng.random_range(0.5..0.8),
            rng.random_range(0.25..0.45),
        ),
    ];
    let lake = rng.random_bool(0.45).then(|| {
        (
            rng.random_range(0.2..0.8),
            rng.random_range(0.15..0.35),
            rng.random_range(0.04..0.1),
        )
    });
    let sky = |y: f32| mix(sky_top, sky_hor, (y / horizon).clamp(0.0, 1.0).powf(0.8));
    let mut cv = Canvas::from_fn(n, n, false, |u, v| {
        let x = u * aspect;
        // Sky, sun, clouds.
        let mut c = sky(v);
        let ds = Vec2::new((u - sun.x) * aspect, v - sun.y).length();
        c = mix(c, sun_col, smoothstep(sun_r + 0.004, sun_r - 0.002, ds));
        c += sun_col * 0.25 * (-(ds / (sun_r * 4.0)).powi(2)).exp();
        let cl = fbm(x * 3.0, v * 9.0, 1 << 12, 1 << 12, 5, 0.55, seed);
        let cloud = smoothstep(0.05, 0.4, cl) * (1.0 - v / horizon).clamp(0.0, 1.0).sqrt();
        c = mix(
            c,
            mix(Vec3::ONE, sky_hor, 0.3) * (0.85 + 0.15 * cl),
            cloud * 0.85,
        );
        // Mountains, back to front.
        for r in &ridges {
            let h = r.base
                - r.amp
                    * (0.65 * ridged(x * r.freq, 0.5, 1 << 12, 1, 4, r.seed)
                        + 0.35
                            * (fbm(x * r.freq * 2.0, 0.5, 1 << 12, 1, 3, 0.5, r.seed + 7) * 0.5
                                + 0.5));
            if v > h {
                let rock =
                    0.85 + 0.3 * fbm(x * 18.0, v * 18.0, 1 << 12, 1 << 12, 3, 0.5, r.seed + 3);
                let mut m = r.color * rock;
                if v < h + 0.015 && h < horizon - 0.2 {
                    m = mix(m, Vec3::splat(0.95), 0.8);
                }
                c = m;
            }
        }
        // Ground: perspective field patches with hedges.
        let hill = horizon + 0.02 * fbm(x * 3.0, 0.5, 1 << 12, 1, 3, 0.5, seed + 11);
        if v > hill {
            let depth = (v - hill) + 0.03;
            let cell = cellular(
                x * 1.5 / depth,
                (v - hill) * 6.0 / depth,
                1 << 12,
                1 << 12,
                0.8,
                seed + 13,
            );
            let g = ground[(cell.id % 3) as usize];
            let hedge = smoothstep(0.0, 0.05, cell.f2 - cell.f1);
            let grass = 0.85 + 0.3 * fbm(x * 40.0, v * 40.0, 1 << 14, 1 << 14, 2, 0.5, seed + 17);
            c = mix(ground[2] * 0.6, g * grass, 0.35 + 0.65 * hedge);
            if let Some((lx, lw, lh)) = lake {
                let q = Vec2::new((u - lx) / lw, (v - hill - lh) / lh);
                if q.length() < 1.0 {
                    let refl = sky((2.0 * horizon - v).max(0.0)) * 0.8;
                    let ripple = (v * 700.0
                        + 6.0 * fbm(x * 8.0, v * 30.0, 1 << 12, 1 << 12, 2, 0.5, seed + 19))
                    .sin();
                    c = refl * (0.92 + 0.08 * ripple);
                }
            }
        }
        c
    });
    // Trees, back to front.
    let mut trees: Vec<(f32, f32)> = (0..rng.random_range(4..16))
        .map(|_| {
            (
                rng.random_range(0.0..1.0),
                rng.random_range(horizon + 0.03..0.97),
            )
        })
        .collect();
    trees.sort_by(|a, b| a.1.total_cmp(&b.1));
    let px = 1.0 / n as f32;
    for (tx, ty) in trees {
        let size = 0.03 + 0.14 * (ty - horizon) / (1.0 - horizon);
        let conifer = rng.random_bool(0.5);
        let green = hsv(
            rng.random_range(0.22..0.36),
            rng.random_range(0.4..0.8),
            rng.random_range(0.12..0.35),
        );
        let trunk = Vec3::new(0.25, 0.17, 0.1);
        cv.splat(
            Vec2::new(tx, ty - size * 0.5),
            Vec2::new(size / aspect, size * 0.6),
            |p, _| {
                let q = Vec2::new(p.x * aspect, p.y);
                let t = sd_box(
                    q - Vec2::new(0.0, size * 0.38),
                    Vec2::new(size * 0.05, size * 0.14),
                );
                let crown = if conifer {
                    sd_triangle((q + Vec2::new(0.0, size * 0.05)) / 0.9, size * 0.32) * 0.9
                } else {
                    (Vec2::new(q.x, (q.y + size * 0.12) * 1.2)).length() - size * 0.3
                };
                if crown < px {
                    let lit = 1.0 + 0.35 * (-q.x / size).clamp(-0.5, 0.5);
                    let leafy = 0.85 + 0.3 * hash01((q.x * 900.0) as i32, (q.y * 900.0) as i32, 3);
                    Some((green * lit * leafy, coverage(crown, px)))
                } else {
                    (t < px).then(|| (trunk, coverage(t, px)))
                }
            },
        );
    }
    cv
}

fn abstract_art(n: usize, aspect: f32, palette: &[Vec3], rng: &mut ChaCha8Rng) -> Canvas {
    let bg = palette[0];
    let bg2 = mix(bg, Vec3::ONE, 0.3);
    let gdir = rng.random_range(0.0..TAU);
    let mut cv = Canvas::from_fn(n, n, false, |u, v| {
        let t = (u - 0.5) * gdir.cos() + (v - 0.5) * gdir.sin() + 0.5;
        mix(bg, bg2, t.clamp(0.0, 1.0))
    });
    let px = 1.0 / n as f32;
    for _ in 0..rng.random_range(10..24) {
        let c = Vec2::new(rng.random_range(0.05..0.95), rng.random_range(0.05..0.95));
        let r = rng.random_range(0.04..0.3);
        let kind = rng.random_range(0..5);
        let ang = rng.random_range(0.0..TAU);
        let col = palette[rng.random_range(0..palette.len())] * rng.random_range(0.8..1.15);
        let alpha = rng.random_range(0.7..1.0);
        let outline = rng.random_bool(0.3);
        let ink = Vec3::splat(0.08);
        cv.splat(c, Vec2::new(r * 1.2 / aspect, r * 1.2), |p, _| {
            let q = unrotate(Vec2::new(p.x * aspect, p.y), ang);
            let d = match kind {
                0 => q.length() - r,
                1 => sd_box(q, Vec2::new(r, r * 0.6)),
                2 => (q.length() - r * 0.8).abs() - r * 0.12,
                3 => sd_capsule(q, Vec2::new(-r, 0.0), Vec2::new(r, 0.0), r * 0.08),
                _ => sd_triangle(q, r * 0.9),
            };
            if outline && d.abs() < px * 1.3 {
                return Some((ink, 0.9));
            }
            (d < px).then(|| (col, coverage(d, px) * alpha))
        });
    }
    cv
}

fn mondrian(n: usize, aspect: f32, palette: &[Vec3], rng: &mut ChaCha8Rng) -> Canvas {
    let mut cells: Vec<[f32; 4]> = vec![[0.0, 0.0, 1.0, 1.0]];
    let target = rng.random_range(7..15);
    let mut guard = 0;
    while cells.len() < target && guard < 200 {
        guard += 1;
        let i = rng.random_range(0..cells.len());
        let [x0, y0, x1, y1] = cells[i];
        let (cw, ch) = ((x1 - x0) * aspect, y1 - y0);
        if cw * ch < 0.02 {
            continue;
        }
        let t = rng.random_range(0.3..0.7);
        cells.swap_remove(i);
        if cw > ch {
            let xm = x0 + (x1 - x0) * t;
            cells.push([x0, y0, xm, y1]);
            cells.push([xm, y0, x1, y1]);
        } else {
            let ym = y0 + (y1 - y0) * t;
            cells.push([x0, y0, x1, ym]);
            cells.push([x0, ym, x1, y1]);
        }
    }
    let white = Vec3::new(0.94, 0.92, 0.86);
    let fills: Vec<Vec3> = cells
        .iter()
        .map(|_| {
            if rng.random_bool(0.55) {
                white
            } else {
                palette[rng.random_range(0..palette.len())]
            }
        })
        .collect();
    // Some cells carry an inner motif: 1 = diagonal stripes, 2 = a disc, 3 = dots.
    let motifs: Vec<u8> = cells
        .iter()
        .map(|_| match rng.random_range(0..10) {
            0..=2 => 1,
            3 | 4 => 2,
            5 => 3,
            _ => 0,
        })
        .collect();
    let accent = palette[rng.random_range(0..palette.len())] * 0.6;
    let line = rng.random_range(0.008..0.016);
    let ink = Vec3::splat(0.06);
    Canvas::from_fn(n, n, false, |u, v| {
        for (k, c) in cells.iter().enumerate() {
            if u >= c[0] && u <= c[2] && v >= c[1] && v <= c[3] {
                let dx = (u - c[0]).min(c[2] - u) * aspect;
                let dy = (v - c[1]).min(c[3] - v);
                let inner_x = c[0] > 0.0 && u - c[0] < line / aspect
                    || c[2] < 1.0 && c[2] - u < line / aspect;
                let inner_y = c[1] > 0.0 && v - c[1] < line || c[3] < 1.0 && c[3] - v < line;
                if (inner_x && dx < line) || (inner_y && dy < line) {
                    return ink;
                }
                let (cx, cy) = ((c[0] + c[2]) * 0.5, (c[1] + c[3]) * 0.5);
                let half = ((c[2] - c[0]) * aspect).min(c[3] - c[1]) * 0.5;
                let p = Vec2::new((u - cx) * aspect, v - cy);
                let on = match motifs[k] {
                    1 => ((p.x + p.y) / (line * 2.5)).rem_euclid(2.0) < 0.6,
                    2 => p.length() < half * 0.6,
                    3 => {
                        let g = p / (line * 4.0);
                        (g - g.round()).length() < 0.25
                    }
                    _ => false,
                };
                return if on {
                    mix(fills[k], accent, 0.7)
                } else {
                    fills[k]
                };
            }
        }
        white
    })
}

// -------------------------------------------------------------------------------------------
// Screens
// -------------------------------------------------------------------------------------------

fn screen(n: usize, image: Option<PictureStyle>, size_m: [f32; 2], seed: u64) -> Canvas {
    let s = |k: u32| sub_seed(seed, k);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5c4e_e400);
    let band_at = rng.random_range(0.3..0.9);
    let band_w = rng.random_range(0.12..0.3);
    let win = Vec2::new(rng.random_range(0.1..0.9), rng.random_range(0.2..0.6));
    let win_size = Vec2::new(rng.random_range(0.08..0.2), rng.random_range(0.15..0.35));
    let sill = rng.random_range(0.65..0.85);
    let on = image.is_some();
    let mut cv = match image {
        Some(style) => {
            let mut c = picture(n, style, &[], size_m, seed);
            c.map(|_, _, c| c * 0.92 + Vec3::splat(0.02));
            c
        }
        None => Canvas::from_fn(n, n, false, |u, v| {
            let base = Vec3::new(0.022, 0.025, 0.032);
            let grad = 0.012 * (1.0 - v);
            let dust = (value(u * 64.0, v * 64.0, 1 << 16, 1 << 16, s(1)) - 0.5) * 0.01;
            let w = sd_box(Vec2::new(u, v) - win, win_size * 0.5);
            // A window and its mullion, blurred, plus a soft horizon of furniture below it.
            let mullion = (u - win.x).abs() < 0.006 || (v - win.y).abs() < 0.006;
            let window = smoothstep(0.03, -0.01, w) * if mullion { 0.025 } else { 0.06 };
            let room =
                smoothstep(0.02, -0.02, v - sill - 0.03 * (u * 9.0 + sill * 7.0).sin()) * 0.012;
            base + Vec3::splat(grad + dust + window + room)
        }),
    };
    let strength = if on { 0.03 } else { 0.06 };
    cv.map(|u, v, c| {
        let t = u * 0.8 + v * 0.6;
        let band = (-((t - band_at) / band_w).powi(2)).exp();
        c + Vec3::new(0.9, 0.95, 1.0) * band * strength
    });
    cv
}
