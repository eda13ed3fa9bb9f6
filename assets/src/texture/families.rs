//! Renderers of the repeating texture families, and random specs for every family.

use std::f32::consts::{PI, TAU};

use glam::{Vec2, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::noise::{cellular, fbm, hash, hash01, ridged, sub_seed, value, wrap_delta};
use super::paint::{
    Canvas, Rgb, coverage, hsv, leaf_shape, mix, rgb, sd_box, sd_capsule, sd_triangle, smoothstep,
    to_hsv, to_rgb, unrotate,
};
use super::{Family, Motif, PictureStyle, RugPattern, TextureSpec, TileLayout, Weave};

/// Renders a repeating (tileable) spec; decals are forwarded to the decal renderer.
#[expect(
    clippy::too_many_lines,
    reason = "one match over the repeating texture families, each arm a call with the spec's fields"
)]
pub(super) fn render_repeating(spec: &TextureSpec, n: usize) -> Canvas {
    match spec {
        TextureSpec::Wood {
            light,
            dark,
            rings,
            distortion,
            knots,
            planks,
            seed,
            ..
        } => wood(
            n,
            rgb(*light),
            rgb(*dark),
            *rings,
            *distortion,
            *knots,
            *planks,
            *seed,
        ),
        TextureSpec::Fabric {
            weave,
            warp,
            weft,
            threads,
            slub,
            fuzz,
            seed,
            ..
        } => fabric(
            n,
            *weave,
            rgb(*warp),
            rgb(*weft),
            *threads,
            *slub,
            *fuzz,
            *seed,
        ),
        TextureSpec::Leather {
            color,
            grain,
            creases,
            seed,
            ..
        } => leather(n, rgb(*color), *grain, *creases, *seed),
        TextureSpec::Print {
            ground,
            palette,
            motif,
            count,
            motif_size,
            seed,
            ..
        } => print(n, rgb(*ground), palette, *motif, *count, *motif_size, *seed),
        TextureSpec::Tiles {
            color,
            color2,
            grout,
            grid,
            layout,
            grout_width,
            variation,
            speckle,
            marble,
            seed,
            ..
        } => tiles(
            n,
            [rgb(*color), rgb(*color2), rgb(*grout)],
            *grid,
            *layout,
            [*grout_width, *variation, *speckle, *marble],
            *seed,
        ),
        TextureSpec::Plaster {
            color,
            noise,
            roller,
            tile_m,
            seed,
        } => plaster(n, rgb(*color), *noise, *roller, *tile_m, *seed),
        TextureSpec::Leaves {
            dark,
            light,
            leaf_size,
            count,
            seed,
            ..
        } => leaves(n, rgb(*dark), rgb(*light), *leaf_size, *count, *seed),
        TextureSpec::Ceramic {
            color,
            speckle,
            seed,
            ..
        } => ceramic(n, rgb(*color), *speckle, *seed),
        TextureSpec::Metal {
            color, brush, seed, ..
        } => metal(n, rgb(*color), *brush, *seed),
        TextureSpec::Plastic {
            color,
            stipple,
            seed,
            ..
        } => plastic(n, rgb(*color), *stipple, *seed),
        TextureSpec::Spines {
            palette,
            tile_m,
            seed,
        } => spines(n, palette, *tile_m, *seed),
        TextureSpec::Soil { color, seed, .. } => soil(n, rgb(*color), *seed),
        TextureSpec::Carpet { .. } | TextureSpec::Screen { .. } | TextureSpec::Picture { .. } => {
            super::picture::render_decal(spec, n)
        }
    }
}

/// Integer pixel coordinate of a pixel-centre texture coordinate.
#[inline]
fn pix(u: f32, n: usize) -> i32 {
    (u * n as f32) as i32
}

// -------------------------------------------------------------------------------------------
// Wood
// -------------------------------------------------------------------------------------------

struct Knot {
    at: Vec2,
    r: f32,
    strength: f32,
}

/// Where the boards of plank row `row` start along u (repeat units; a board is half a repeat).
fn board_offset(row: i32, seed: u64) -> f32 {
    hash01(row, 7, sub_seed(seed, 1))
}

/// The seams of a spec ([`TextureSpec::lattice`]), from the same layout rules its renderer uses.
pub(super) fn lattice(spec: &TextureSpec) -> Option<super::Lattice> {
    match spec {
        TextureSpec::Wood { planks, seed, .. } if *planks > 0 => Some(super::Lattice {
            units: [2, *planks],
            row_offsets: (0..*planks as i32)
                .map(|j| board_offset(j, *seed).rem_euclid(0.5))
                .collect(),
            row_step: 1,
            even_shifts: false,
        }),
        TextureSpec::Tiles { grid, layout, .. } => {
            let (nxc, ny) = tile_grid(*grid, *layout);
            Some(super::Lattice {
                units: [nxc as u32, ny as u32],
                row_offsets: (0..ny)
                    .map(|j| {
                        if *layout == TileLayout::Running && j % 2 == 1 {
                            0.5 / nxc as f32
                        } else {
                            0.0
                        }
                    })
                    .collect(),
                row_step: if *layout == TileLayout::Running { 2 } else { 1 },
                even_shifts: *layout == TileLayout::Checker,
            })
        }
        _ => None,
    }
}

/// Tiles along u and v in one repeat of a tile texture: the grid, made even where the layout
/// must wrap consistently (running rows in pairs, checkers in both directions).
fn tile_grid(grid: [u32; 2], layout: TileLayout) -> (i32, i32) {
    let nx = grid[0].clamp(1, 256) as i32;
    let mut ny = grid[1].clamp(1, 256) as i32;
    if layout == TileLayout::Running && ny % 2 == 1 {
        ny += 1;
    }
    if layout == TileLayout::Checker && (nx % 2 == 1 || ny % 2 == 1) {
        // Keep the checkerboard consistent across the wrap.
        ny += ny % 2;
    }
    let nxc = if layout == TileLayout::Checker {
        nx + nx % 2
    } else {
        nx
    };
    (nxc, ny)
}

#[expect(
    clippy::too_many_arguments,
    reason = "the fields of the texture family's spec, passed as they are"
)]
fn wood(
    n: usize,
    light: Vec3,
    dark: Vec3,
    rings: u32,
    distortion: f32,
    knots: u32,
    planks: u32,
    seed: u64,
) -> Canvas {
    let s = |k: u32| sub_seed(seed, k);
    let rings = rings.clamp(1, 1000);
    let rings_f = rings as f32;
    let knot_list: Vec<Knot> = (0..knots.min(64) as i32)
        .map(|k| {
            let h = s(100);
            Knot {
                at: Vec2::new(hash01(k, 0, h), hash01(k, 1, h)),
                r: 0.012 + 0.022 * hash01(k, 2, h),
                strength: 1.0 + 2.0 * hash01(k, 3, h),
            }
        })
        .collect();
    let boards = if planks > 0 { 2.0 } else { 1.0 };
    let plank_h = if planks > 0 { 1.0 / planks as f32 } else { 1.0 };
    let pore_v = (rings * 6) as i32;
    Canvas::from_fn(n, n, true, |u, v| {
        let (row, vl) = if planks > 0 {
            let t = v * planks as f32;
            (t.floor() as i32, t.fract())
        } else {
            (0, 0.5)
        };
        let (board, ul) = if planks > 0 {
            let off = board_offset(row, seed);
            let t = (u - off).rem_euclid(1.0) * boards;
            (t.floor() as i32, t.fract())
        } else {
            (0, 0.5)
        };
        let bid = hash(row, board, s(2));
        let b01 = |k: u32| ((bid >> (k * 8)) & 0xff) as f32 / 255.0;
        let tint = 1.0 + (b01(0) - 0.5) * 0.22;
        // The board is a slice through a log: rings are circles around the pith at (c, -depth)
        // in the (v, depth) plane; the depth of the cut wanders along u, which draws cathedral
        // arches where the cut comes close to the pith.
        let c = (row as f32 + 0.2 + 0.6 * b01(1)) * plank_h;
        let bs = bid & 0xffff;
        // The cut wanders by a few ring spacings only, slowly along the grain, so the arches
        // stay long and flat like flat-sawn boards (not bull's-eyes).
        let spacing = 1.0 / (rings_f * 1.6);
        let wander = 2.5 * spacing * (fbm(u, 0.5, 1, 1, 2, 0.4, s(3) ^ bs) + 1.0);
        let depth = plank_h * (0.05 + 0.5 * b01(2)) + wander;
        // Grain waviness as a domain warp of v (small gradients: no folds, no blobs).
        let warp = fbm(u * 3.0, v * 3.0, 3, 3, 3, 0.5, s(4));
        let wobble = fbm(u * 10.0, v * 4.0, 10, 4, 2, 0.5, s(5));
        let dv = wrap_delta(v + distortion * spacing * (2.0 * warp + 0.5 * wobble), c);
        let r = (dv * dv + depth * depth).sqrt();
        let mut phase = r * rings_f * 1.6 + b01(3) * 4.0;
        let mut core = 0.0f32;
        for k in &knot_list {
            let du = wrap_delta(u, k.at.x) * 0.45;
            let dv = wrap_delta(v, k.at.y);
            let d2 = du * du + dv * dv;
            let r2 = k.r * k.r;
            phase += k.strength * r2 * 4.0 / (d2 + r2);
            core = core.max(smoothstep(k.r * 0.5, k.r * 0.2, d2.sqrt()));
        }
        let g = phase.rem_euclid(1.0);
        let late = g * g * g;
        // Pores: short dark dashes along the grain.
        let pv = value(u * 40.0, v * pore_v as f32, 40, pore_v, s(6));
        let pores = smoothstep(0.68, 0.8, pv);
        let streak = value(u * 6.0, v * pore_v as f32 * 0.5, 6, pore_v / 2, s(7)) - 0.5;
        let fine = hash01(pix(u, n), pix(v, n), s(8));
        let t =
            (0.1 + 0.7 * late + 0.3 * pores + 0.2 * streak + 0.08 * (fine - 0.5)).clamp(0.0, 1.0);
        let mut col = mix(light, dark, t) * tint;
        col = mix(col, dark * 0.55, core);
        if planks > 0 {
            let e = vl.min(1.0 - vl) * n as f32 / planks as f32;
            col *= 0.5 + 0.5 * smoothstep(0.3, 1.5, e);
            let eu = ul.min(1.0 - ul) * n as f32 / boards;
            col *= 0.6 + 0.4 * smoothstep(0.3, 1.3, eu);
        }
        col
    })
}

// -------------------------------------------------------------------------------------------
// Fabric and leather
// -------------------------------------------------------------------------------------------

#[expect(
    clippy::too_many_arguments,
    reason = "the fields of the texture family's spec, passed as they are"
)]
fn fabric(
    n: usize,
    weave: Weave,
    warp: Vec3,
    weft: Vec3,
    threads: u32,
    slub: f32,
    fuzz: f32,
    seed: u64,
) -> Canvas {
    let s = |k: u32| sub_seed(seed, k);
    let unit = match weave {
        Weave::Plain => 2,
        Weave::Twill | Weave::Basket => 4,
        Weave::Herringbone => 16,
    };
    let t = threads.clamp(8, 4096).div_ceil(unit) * unit;
    let tf = t as f32;
    let ti = t as i32;
    let along_p = (t / 4).max(1) as i32;
    // Thread groups of the yarn-dyed check: a divisor of the thread count (so the tile stays
    // seamless), 4–16 threads, and their contrast, both from the seed.
    let band_threads = [4, 6, 8, 12, 16]
        .into_iter()
        .filter(|g| t as i32 % g == 0)
        .nth((sub_seed(seed, 11) % 3) as usize)
        .unwrap_or(unit as i32);
    let band = 0.08 + 0.22 * hash01(0, 0, s(12));
    Canvas::from_fn(n, n, true, |u, v| {
        let x = u * tf;
        let y = v * tf;
        let (i, j) = (x.floor() as i32, y.floor() as i32);
        let (fx, fy) = (x - x.floor(), y - y.floor());
        let warp_up = match weave {
            Weave::Plain => (i + j).rem_euclid(2) == 0,
            Weave::Twill => (i + j).rem_euclid(4) < 2,
            Weave::Herringbone => {
                if (i / 8).rem_euclid(2) == 0 {
                    (i + j).rem_euclid(4) < 2
                } else {
                    (i - j).rem_euclid(4) < 2
                }
            }
            Weave::Basket => (i / 2 + j / 2).rem_euclid(2) == 0,
        };
        let (base, across, along, var) = if warp_up {
            let var = (hash01(i.rem_euclid(ti), 0, s(1)) - 0.5) * slub
                + (value(i as f32, v * along_p as f32, ti, along_p, s(2)) - 0.5) * slub * 0.8;
            (warp, fx, fy, var)
        } else {
            let var = (hash01(j.rem_euclid(ti), 1, s(3)) - 0.5) * slub
                + (value(j as f32, u * along_p as f32, ti, along_p, s(4)) - 0.5) * slub * 0.8;
            (weft, fy, fx, var)
        };
        let round = (PI * across).sin().max(0.0).powf(0.6);
        let dip = 0.82 + 0.18 * (PI * along).sin();
        let shade = (0.5 + 0.5 * round) * dip;
        let fz = (value(u * tf * 2.0, v * tf * 2.0, ti * 2, ti * 2, s(5)) - 0.5) * 0.3
            + (hash01(pix(u, n), pix(v, n), s(6)) - 0.5) * 0.12;
        let mottle = 0.1 * fbm(u * 4.0, v * 4.0, 4, 4, 3, 0.5, s(7));
        // Yarn-dyed groups of threads, each a little lighter or darker: an irregular check a
        // few centimetres across, which a camera resolves at metres where single threads blur.
        let group = |k: i32, stream: u32| {
            let g = k.rem_euclid(ti) / band_threads;
            (hash01(g, 0, s(stream)) - 0.5) * band
        };
        let bands = if warp_up { group(i, 9) } else { group(j, 10) };
        base * shade * (1.0 + var + fuzz * fz + mottle + bands)
    })
}

fn leather(n: usize, color: Vec3, grain: u32, creases: f32, seed: u64) -> Canvas {
    let s = |k: u32| sub_seed(seed, k);
    let g = grain.clamp(4, 4096) as i32;
    let gf = g as f32;
    Canvas::from_fn(n, n, true, |u, v| {
        let c = cellular(u * gf, v * gf, g, g, 0.9, s(1));
        let edge = smoothstep(0.0, 0.14, c.f2 - c.f1);
        let dome = 1.0 - 0.3 * c.f1;
        let tint = 1.0 + (((c.id & 0xff) as f32 / 255.0) - 0.5) * 0.1;
        let mottle = 1.0 + 0.12 * fbm(u * 3.0, v * 3.0, 3, 3, 4, 0.55, s(2));
        let crease = smoothstep(0.9, 0.985, ridged(u * 2.0, v * 2.0, 2, 2, 3, s(3))) * creases;
        color * (0.7 + 0.3 * edge) * dome * tint * mottle * (1.0 - 0.35 * crease)
    })
}

// -------------------------------------------------------------------------------------------
// Prints
// -------------------------------------------------------------------------------------------

#[expect(
    clippy::too_many_lines,
    reason = "one texture painted layer by layer from one seed, whose draw order fixes the generated textures: split, the layers would pass their shared parameters around"
)]
fn print(
    n: usize,
    ground: Vec3,
    palette: &[Rgb],
    motif: Motif,
    count: u32,
    motif_size: f32,
    seed: u64,
) -> Canvas {
    let s = |k: u32| sub_seed(seed, k);
    let mut cv = Canvas::from_fn(n, n, true, |u, v| {
        let weave = ((u * n as f32 * PI).sin() * (v * n as f32 * PI).sin()).abs();
        ground
            * (1.0
                + 0.05 * fbm(u * 6.0, v * 6.0, 6, 6, 2, 0.5, s(1))
                + 0.05 * (value(u * 96.0, v * 96.0, 96, 96, s(2)) - 0.5)
                - 0.03 * weave)
    });
    let palette: Vec<Vec3> = if palette.is_empty() {
        vec![mix(ground, Vec3::ZERO, 0.5)]
    } else {
        palette.iter().map(|&c| rgb(c)).collect()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x005e_ed0f_9a17);
    let count = count.clamp(1, 4096);
    let g = (count as f32).sqrt().ceil() as usize;
    let keep = count as f32 / (g * g) as f32;
    let px = 1.0 / n as f32;
    for j in 0..g {
        for i in 0..g {
            if rng.random::<f32>() > keep {
                continue;
            }
            let c = Vec2::new(
                (i as f32 + rng.random_range(0.1..0.9)) / g as f32,
                (j as f32 + rng.random_range(0.1..0.9)) / g as f32,
            );
            let r = motif_size.clamp(0.005, 0.3) * rng.random_range(0.6..1.35);
            let ang = rng.random_range(0.0..TAU);
            let col = palette[rng.random_range(0..palette.len())];
            let col2 = palette[rng.random_range(0..palette.len())];
            let ink = col * 0.55;
            match motif {
                Motif::Flowers => {
                    let petals = rng.random_range(5..9) as f32;
                    cv.splat(c, Vec2::splat(r * 1.1), |p, _| {
                        let q = unrotate(p, ang);
                        let th = q.y.atan2(q.x);
                        let edge = r * (0.4 + 0.6 * (petals * th * 0.5).cos().abs().powf(0.7));
                        let d = q.length() - edge;
                        if d > px {
                            return None;
                        }
                        let centre = q.length() - r * 0.27;
                        let mut c = if centre < 0.0 { col2 * 0.9 } else { col };
                        // Petal veins and a dark outline.
                        c *= 0.85 + 0.15 * (petals * th * 0.5).cos().abs();
                        if d.abs() < px * 1.2 || centre.abs() < px {
                            c = ink;
                        }
                        Some((c, coverage(d, px)))
                    });
                }
                Motif::Dots => {
                    let ring = rng.random_bool(0.3);
                    cv.splat(c, Vec2::splat(r * 1.05), |p, _| {
                        let d = if ring {
                            (p.length() - r * 0.75).abs() - r * 0.22
                        } else {
                            p.length() - r * 0.8
                        };
                        (d < px).then(|| (col, coverage(d, px)))
                    });
                }
                Motif::Geometric => {
                    let shape = rng.random_range(0..5);
                    cv.splat(c, Vec2::splat(r * 1.5), |p, _| {
                        let q = unrotate(p, ang);
                        let d = match shape {
                            0 => sd_box(q, Vec2::splat(r * 0.7)),
                            1 => sd_triangle(q, r),
                            2 => sd_box(unrotate(q, PI / 4.0), Vec2::new(r * 0.5, r * 0.9)),
                            3 => sd_box(q, Vec2::new(r, r * 0.28))
                                .min(sd_box(q, Vec2::new(r * 0.28, r))),
                            _ => (q.length() - r * 0.75).abs() - r * 0.2,
                        };
                        if d > px {
                            return None;
                        }
                        let inner = d < -r * 0.25;
                        let c = if inner { col2 } else { col };
                        Some((c, coverage(d, px)))
                    });
                }
                Motif::Sprigs => {
                    let leaves = rng.random_range(3..6);
                    cv.splat(c, Vec2::splat(r * 1.6), |p, _| {
                        let q = unrotate(p, ang);
                        let stem = sd_capsule(q, Vec2::new(-r, 0.0), Vec2::new(r, 0.0), px * 0.7);
                        if stem < px {
                            return Some((ink, coverage(stem, px)));
                        }
                        for k in 0..leaves {
                            let t = -0.8 + 1.6 * (k as f32 + 0.5) / leaves as f32;
                            let side = if k % 2 == 0 { 1.0 } else { -1.0 };
                            let a = side * 0.9;
                            let base = Vec2::new(t * r, 0.0);
                            let lq = unrotate(q - base, a) - Vec2::new(r * 0.35, 0.0);
                            let (d, across) = leaf_shape(lq, r * 0.7, r * 0.16);
                            if d < px {
                                let shade = if across < 0.15 { 1.2 } else { 1.0 };
                                return Some((col * shade, coverage(d, px)));
                            }
                        }
                        None
                    });
                }
            }
        }
    }
    cv
}

// -------------------------------------------------------------------------------------------
// Tiles, plaster
// -------------------------------------------------------------------------------------------

fn tiles(
    n: usize,
    colors: [Vec3; 3],
    grid: [u32; 2],
    layout: TileLayout,
    params: [f32; 4],
    seed: u64,
) -> Canvas {
    let [color, color2, grout] = colors;
    let [grout_width, variation, speckle, marble] = params;
    let s = |k: u32| sub_seed(seed, k);
    let (nxc, ny) = tile_grid(grid, layout);
    let tpx = n as f32 / nxc as f32;
    let tpy = n as f32 / ny as f32;
    let gw = (grout_width * tpx.min(tpy) * 0.5).max(0.6);
    Canvas::from_fn(n, n, true, |u, v| {
        let ty = v * ny as f32;
        let j = ty.floor() as i32;
        let fy = ty - ty.floor();
        let shift = if layout == TileLayout::Running && j % 2 == 1 {
            0.5
        } else {
            0.0
        };
        let tx = u * nxc as f32 + shift;
        let i = tx.floor() as i32;
        let fx = tx - tx.floor();
        let (iw, jw) = (i.rem_euclid(nxc), j.rem_euclid(ny));
        let h = hash(iw, jw, s(1));
        let h01 = |k: u32| ((h >> (k * 8)) & 0xff) as f32 / 255.0;
        let ex = fx.min(1.0 - fx) * tpx;
        let ey = fy.min(1.0 - fy) * tpy;
        let e = ex.min(ey);
        let base = match layout {
            TileLayout::Checker => {
                if (iw + jw) % 2 == 0 {
                    color
                } else {
                    color2
                }
            }
            _ => mix(color, color2, h01(0)),
        };
        let var = 1.0 + (h01(1) - 0.5) * variation;
        let tilt = 1.0 + ((fx - 0.5) * (h01(2) - 0.5) + (fy - 0.5) * (h01(3) - 0.5)) * 0.12;
        let mut c = base * var * tilt;
        if marble > 0.0 {
            let vein = ridged(u * 3.0, v * 3.0, 3, 3, 5, s(2)).powf(10.0);
            let vein2 = ridged(u * 7.0 + 0.3, v * 7.0, 7, 7, 3, s(3)).powf(14.0);
            c = mix(c, c * 0.55, (marble * (vein + 0.5 * vein2)).min(1.0));
        }
        let (xi, yi) = (pix(u, n), pix(v, n));
        let sp = hash01(xi, yi, s(4));
        if sp < speckle * 0.06 {
            c *= 0.65;
        } else if sp > 1.0 - speckle * 0.03 {
            c *= 1.12;
        }
        c *= 1.0 + (value(u * 64.0, v * 64.0, 64, 64, s(5)) - 0.5) * 0.05;
        // Bevelled edges: lit from the top left.
        let bevel = gw + 2.0;
        if e < bevel {
            let lit = if ex < ey { fx < 0.5 } else { fy < 0.5 };
            let k = smoothstep(bevel, gw, e);
            c *= if lit { 1.0 + 0.12 * k } else { 1.0 - 0.22 * k };
        }
        if e < gw {
            let gn = 1.0 + (hash01(xi, yi, s(6)) - 0.5) * 0.15;
            c = mix(c, grout * gn, smoothstep(gw, gw - 0.8, e));
        }
        c
    })
}

fn plaster(n: usize, color: Vec3, noise: f32, roller: f32, tile_m: f32, seed: u64) -> Canvas {
    let s = |k: u32| sub_seed(seed, k);
    let nb = (tile_m / 0.23).round().max(1.0) as i32;
    Canvas::from_fn(n, n, true, |u, v| {
        let bu = u * nb as f32 + 0.2 * fbm(v * 4.0, 0.5, 4, 1, 2, 0.5, s(1));
        let band = (bu.floor() as i32).rem_euclid(nb);
        let tint = (hash01(band, 0, s(2)) - 0.5) * roller;
        let f = bu - bu.floor();
        let lap = smoothstep(0.025, 0.0, f.min(1.0 - f)) * roller * 0.6;
        let streak = (value(u * 48.0, v * 3.0, 48, 3, s(3)) - 0.5) * roller * 0.6;
        let big = fbm(u * 4.0, v * 4.0, 4, 4, 5, 0.5, s(4)) * noise * 0.6;
        let peel = (value(u * 96.0, v * 96.0, 96, 96, s(5)) - 0.5) * noise * 0.8;
        let grit = (hash01(pix(u, n), pix(v, n), s(6)) - 0.5) * noise * 0.3;
        color * (1.0 + big + peel + grit + tint + streak - lap)
    })
}

// -------------------------------------------------------------------------------------------
// Leaves, ceramic, metal, plastic, spines, soil
// -------------------------------------------------------------------------------------------

fn leaves(n: usize, dark: Vec3, light: Vec3, leaf_size: f32, count: u32, seed: u64) -> Canvas {
    let s = |k: u32| sub_seed(seed, k);
    let mut cv = Canvas::from_fn(n, n, true, |u, v| {
        dark * 0.45 * (1.0 + 0.35 * fbm(u * 6.0, v * 6.0, 6, 6, 3, 0.5, s(1)))
    });
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x1eaf_1eaf);
    let px = 1.0 / n as f32;
    let dark_hsv = to_hsv(dark);
    let light_hsv = to_hsv(light);
    for _ in 0..count.clamp(1, 10_000) {
        let c = Vec2::new(rng.random::<f32>(), rng.random::<f32>());
        let ang = rng.random_range(0.0..TAU);
        let len = leaf_size.clamp(0.02, 0.6) * rng.random_range(0.7..1.3);
        let w = len * rng.random_range(0.16..0.28);
        let t = rng.random::<f32>();
        let hh = dark_hsv.lerp(light_hsv, t);
        let col = hsv(
            hh.x + rng.random_range(-0.02..0.02),
            hh.y * rng.random_range(0.85..1.1),
            hh.z,
        );
        let vein_n = rng.random_range(6.0..10.0);
        cv.splat(c, Vec2::splat(len * 0.55), |p, _| {
            let q = unrotate(p, ang);
            let (d, across) = leaf_shape(q, len, w);
            if d > px {
                return None;
            }
            let mut shade = if q.y > 0.0 { 1.05 } else { 0.88 };
            if q.y.abs() < px * 0.7 + len * 0.006 {
                shade = 1.3;
            } else {
                let phase = (q.x + q.y.abs() * 1.4) / len * vein_n;
                if (phase - phase.round()).abs() < 0.06 + px / len * 2.0 {
                    shade *= 1.15;
                }
            }
            if across > 0.88 {
                shade *= 0.78;
            }
            Some((col * shade, coverage(d, px)))
        });
    }
    cv
}

fn ceramic(n: usize, color: Vec3, speckle: f32, seed: u64) -> Canvas {
    let s = |k: u32| sub_seed(seed, k);
    let dots = (n as i32 / 8).max(4);
    let dots_f = dots as f32;
    let limit = (speckle.clamp(0.0, 1.0) * 90.0) as u32;
    Canvas::from_fn(n, n, true, |u, v| {
        let glaze = 1.0 + 0.03 * fbm(u * 3.0, v * 3.0, 3, 3, 4, 0.5, s(1));
        let pool = 0.02 * ridged(u * 2.0, v * 2.0, 2, 2, 3, s(2)).powf(4.0);
        let cell = cellular(u * dots_f, v * dots_f, dots, dots, 1.0, s(3));
        let dot = if (cell.id & 0xff) < limit {
            smoothstep(0.16, 0.07, cell.f1) * (0.5 + ((cell.id >> 8) & 0xff) as f32 / 510.0)
        } else {
            0.0
        };
        let fine = (value(u * 128.0, v * 128.0, 128, 128, s(4)) - 0.5) * 0.035;
        color * (glaze + fine - pool) * (1.0 - 0.3 * dot)
    })
}

fn metal(n: usize, color: Vec3, brush: f32, seed: u64) -> Canvas {
    let s = |k: u32| sub_seed(seed, k);
    let mut cv = Canvas::from_fn(n, n, true, |u, v| {
        let streak = fbm(u * 2.0, v * 96.0, 2, 96, 3, 0.6, s(1)) * brush * 0.16;
        let fine = (value(u * 8.0, v * 256.0, 8, 256, s(2)) - 0.5) * brush * 0.14;
        let sheen = 0.06 * fbm(u * 2.0, v * 2.0, 2, 2, 2, 0.5, s(3));
        color * (1.0 + streak + fine + sheen)
    });
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x5c4a_7c4e);
    let px = 1.0 / n as f32;
    for _ in 0..(8.0 + 20.0 * brush) as u32 {
        let c = Vec2::new(rng.random::<f32>(), rng.random::<f32>());
        let len = rng.random_range(0.05..0.3);
        let ang: f32 = rng.random_range(-0.25..0.25) + if rng.random_bool(0.2) { 1.2 } else { 0.0 };
        let dir = Vec2::new(ang.cos(), ang.sin()) * len * 0.5;
        let bright = if rng.random_bool(0.6) { 1.25 } else { 0.75 };
        cv.splat(c, dir.abs() + Vec2::splat(2.0 * px), |p, old| {
            let d = sd_capsule(p, -dir, dir, px * 0.3);
            (d < px).then(|| (old * bright, coverage(d, px) * 0.45))
        });
    }
    cv
}

fn plastic(n: usize, color: Vec3, stipple: f32, seed: u64) -> Canvas {
    let s = |k: u32| sub_seed(seed, k);
    Canvas::from_fn(n, n, true, |u, v| {
        let st = (value(u * 80.0, v * 80.0, 80, 80, s(1)) - 0.5) * 0.14
            + (hash01(pix(u, n), pix(v, n), s(2)) - 0.5) * 0.06;
        let mottle = 0.035 * fbm(u * 3.0, v * 3.0, 3, 3, 3, 0.5, s(3));
        let bumps = cellular(u * 24.0, v * 24.0, 24, 24, 1.0, s(4));
        let bump = (smoothstep(0.4, 0.1, bumps.f1) - 0.3) * 0.05;
        color * (1.0 + stipple * (st + bump) + mottle)
    })
}

/// Rows of book spines: strips of random width filling the repeat exactly.
#[expect(
    clippy::too_many_lines,
    reason = "one texture painted layer by layer from one seed, whose draw order fixes the generated textures: split, the layers would pass their shared parameters around"
)]
fn spines(n: usize, palette: &[Rgb], tile_m: f32, seed: u64) -> Canvas {
    let s = |k: u32| sub_seed(seed, k);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0xb00c_5b00);
    let palette: Vec<Vec3> = if palette.is_empty() {
        vec![Vec3::new(0.5, 0.2, 0.2), Vec3::new(0.2, 0.3, 0.5)]
    } else {
        palette.iter().map(|&c| rgb(c)).collect()
    };
    let tile_m = tile_m.max(0.05);
    let mut widths = Vec::new();
    let mut total = 0.0;
    while total < 1.0 {
        let w = rng.random_range(0.015..0.05) / tile_m;
        widths.push(w);
        total += w;
    }
    struct Book {
        x0: f32,
        x1: f32,
        color: Vec3,
        bands: Vec<(f32, f32, Vec3)>,
        title: (f32, f32, u32),
    }
    let accents = [
        Vec3::new(0.85, 0.7, 0.3),
        Vec3::new(0.08, 0.07, 0.06),
        Vec3::new(0.92, 0.9, 0.82),
    ];
    let mut books = Vec::new();
    let mut x = 0.0;
    for w in widths {
        let w = w / total;
        let base = palette[rng.random_range(0..palette.len())];
        let hs = to_hsv(base);
        let color = hsv(
            hs.x + rng.random_range(-0.03..0.03),
            hs.y * rng.random_range(0.8..1.15),
            hs.z * rng.random_range(0.75..1.15),
        );
        let nb = rng.random_range(0..4);
        let bands = (0..nb)
            .map(|_| {
                let at = rng.random_range(0.03..0.97);
                (
                    at,
                    rng.random_range(0.006..0.03),
                    accents[rng.random_range(0..3)],
                )
            })
            .collect();
        let ta = rng.random_range(0.1..0.45);
        let title = (ta, ta + rng.random_range(0.15..0.45), rng.random::<u32>());
        books.push(Book {
            x0: x,
            x1: x + w,
            color,
            bands,
            title,
        });
        x += w;
    }
    let column: Vec<usize> = (0..n)
        .map(|xi| {
            let u = (xi as f32 + 0.5) / n as f32;
            books
                .iter()
                .position(|b| u < b.x1)
                .unwrap_or(books.len() - 1)
        })
        .collect();
    let px = 1.0 / n as f32;
    Canvas::from_fn(n, n, true, |u, v| {
        let b = &books[column[pix(u, n).clamp(0, n as i32 - 1) as usize]];
        let w = (b.x1 - b.x0).max(1e-6);
        let fx = ((u - b.x0) / w).clamp(0.0, 1.0);
        let mut c = b.color * (0.7 + 0.3 * (PI * fx).sin());
        for &(at, hgt, col) in &b.bands {
            if (v - at).abs() < hgt * 0.5 {
                c = col * (0.75 + 0.25 * (PI * fx).sin());
            }
        }
        let (ta, tb, th) = b.title;
        let across = (fx - 0.5).abs() * 2.0;
        if v > ta && v < tb && across < 0.45 {
            let ch = (w * 0.6).max(px * 3.0);
            let k = ((v - ta) / ch).floor() as i32;
            let ly = (v - ta) / ch - k as f32;
            let gx = ((fx - 0.275) / 0.45 * 3.0).floor().clamp(0.0, 2.0) as u32;
            let gy = (ly * 3.0).floor().clamp(0.0, 2.0) as u32;
            let glyph = hash(k, 0, th);
            let gap = glyph & 0x7 == 0;
            if !gap && (glyph >> (3 + gx * 3 + gy)) & 1 == 1 && ly > 0.15 {
                c = if luma_f(b.color) > 0.5 {
                    Vec3::splat(0.1)
                } else {
                    Vec3::new(0.9, 0.85, 0.7)
                };
            }
        }
        let edge = (u - b.x0).min(b.x1 - u) / px;
        c *= 0.45 + 0.55 * smoothstep(0.2, 1.2, edge);
        c * (1.0 + 0.06 * (value(u * 64.0, v * 64.0, 64, 64, s(1)) - 0.5))
    })
}

fn luma_f(c: Vec3) -> f32 {
    super::paint::luma(c)
}

fn soil(n: usize, color: Vec3, seed: u64) -> Canvas {
    let s = |k: u32| sub_seed(seed, k);
    Canvas::from_fn(n, n, true, |u, v| {
        let c = cellular(u * 28.0, v * 28.0, 28, 28, 1.0, s(1));
        let pebble = if c.id & 3 == 0 {
            smoothstep(0.4, 0.3, c.f1)
        } else {
            0.0
        };
        let crumb = fbm(u * 16.0, v * 16.0, 16, 16, 3, 0.5, s(2));
        let grit = hash01(pix(u, n), pix(v, n), s(3));
        let base = color
            * (0.8 + 0.35 * crumb + 0.2 * (grit - 0.5))
            * (0.7 + 0.3 * smoothstep(0.0, 0.12, c.f2 - c.f1));
        let stone = Vec3::new(0.48, 0.44, 0.4) * (0.8 + 0.4 * ((c.id >> 8) & 0xff) as f32 / 255.0);
        mix(base, stone * (1.0 - 0.3 * c.f1), pebble)
    })
}

// -------------------------------------------------------------------------------------------
// Random specs
// -------------------------------------------------------------------------------------------

/// A colour near `c`: hue shifted by up to `dh` turns, saturation and value scaled by up to
/// `±ds`, `±dv`.
pub(crate) fn jitter(c: Rgb, rng: &mut impl Rng, dh: f32, ds: f32, dv: f32) -> Rgb {
    let h = to_hsv(rgb(c));
    to_rgb(hsv(
        h.x + rng.random_range(-dh..=dh),
        h.y * (1.0 + rng.random_range(-ds..=ds)),
        h.z * (1.0 + rng.random_range(-dv..=dv)),
    ))
}

fn pick<T: Copy>(rng: &mut impl Rng, xs: &[T]) -> T {
    xs[rng.random_range(0..xs.len())]
}

/// Wood tones: (light, dark).
pub(crate) const WOOD_TONES: [(Rgb, Rgb); 9] = [
    ([196, 154, 108], [142, 98, 58]),   // oak
    ([112, 76, 52], [62, 40, 27]),      // walnut
    ([165, 94, 62], [112, 54, 34]),     // cherry
    ([224, 198, 160], [186, 150, 108]), // maple / birch
    ([172, 118, 68], [118, 74, 40]),    // teak
    ([70, 52, 42], [34, 25, 20]),       // ebonised
    ([172, 166, 156], [118, 112, 102]), // grey wash
    ([228, 218, 202], [192, 178, 158]), // white wash
    ([150, 112, 78], [96, 66, 44]),     // mid brown
];

/// Upholstery colours.
pub(crate) const FABRIC_COLOURS: [Rgb; 18] = [
    [128, 128, 130], // grey
    [84, 86, 92],    // charcoal
    [196, 182, 160], // beige
    [226, 218, 200], // cream
    [44, 58, 96],    // navy
    [52, 102, 110],  // teal
    [108, 116, 70],  // olive
    [196, 152, 52],  // mustard
    [176, 92, 62],   // terracotta
    [120, 36, 48],   // burgundy
    [214, 166, 160], // blush
    [142, 164, 140], // sage
    [104, 132, 168], // dusty blue
    [150, 120, 92],  // camel
    [70, 100, 60],   // forest
    [90, 60, 90],    // plum
    [200, 200, 196], // light grey
    [40, 40, 44],    // black
];

const LEATHER_COLOURS: [Rgb; 7] = [
    [150, 85, 45],
    [82, 52, 36],
    [36, 33, 31],
    [182, 132, 86],
    [102, 38, 32],
    [122, 118, 114],
    [220, 206, 182],
];

const PLASTER_COLOURS: [Rgb; 10] = [
    [238, 236, 230],
    [242, 238, 226],
    [226, 222, 212],
    [214, 208, 196],
    [222, 228, 232],
    [210, 222, 210],
    [236, 222, 204],
    [200, 200, 204],
    [232, 214, 200],
    [188, 200, 214],
];

/// A random spec of `family`.
#[expect(
    clippy::too_many_lines,
    reason = "one match over the texture families, each arm drawing its spec's parameters from the RNG in a fixed order (the generated textures depend on it)"
)]
pub(super) fn random_spec(family: Family, rng: &mut impl Rng) -> TextureSpec {
    let seed = rng.random::<u64>();
    match family {
        Family::Wood => {
            let (light, dark) = pick(rng, &WOOD_TONES);
            TextureSpec::Wood {
                light: jitter(light, rng, 0.015, 0.1, 0.08),
                dark: jitter(dark, rng, 0.015, 0.1, 0.08),
                rings: rng.random_range(14..40),
                distortion: rng.random_range(0.2..0.9),
                knots: if rng.random_bool(0.4) {
                    0
                } else {
                    rng.random_range(1..4)
                },
                planks: if rng.random_bool(0.5) {
                    0
                } else {
                    rng.random_range(3..7)
                },
                tile_m: rng.random_range(0.6..1.0),
                seed,
            }
        }
        Family::Fabric => {
            let weave = pick(
                rng,
                &[
                    Weave::Plain,
                    Weave::Twill,
                    Weave::Herringbone,
                    Weave::Basket,
                ],
            );
            let warp = jitter(pick(rng, &FABRIC_COLOURS), rng, 0.02, 0.15, 0.12);
            let weft = if rng.random_bool(0.6) {
                jitter(warp, rng, 0.01, 0.1, 0.15)
            } else {
                jitter(pick(rng, &FABRIC_COLOURS), rng, 0.02, 0.15, 0.12)
            };
            TextureSpec::Fabric {
                weave,
                warp,
                weft,
                threads: rng.random_range(40..80),
                slub: rng.random_range(0.08..0.35),
                fuzz: rng.random_range(0.2..0.7),
                tile_m: rng.random_range(0.12..0.25),
                seed,
            }
        }
        Family::Leather => TextureSpec::Leather {
            color: jitter(pick(rng, &LEATHER_COLOURS), rng, 0.02, 0.1, 0.1),
            grain: rng.random_range(40..80),
            creases: rng.random_range(0.3..0.9),
            tile_m: rng.random_range(0.3..0.5),
            seed,
        },
        Family::Print => {
            let light_ground = rng.random_bool(0.7);
            let ground = if light_ground {
                to_rgb(hsv(
                    rng.random(),
                    rng.random_range(0.0..0.15),
                    rng.random_range(0.85..0.97),
                ))
            } else {
                to_rgb(hsv(
                    rng.random(),
                    rng.random_range(0.3..0.7),
                    rng.random_range(0.15..0.35),
                ))
            };
            let k = rng.random_range(2..5);
            let h0 = rng.random::<f32>();
            let palette = (0..k)
                .map(|i| {
                    to_rgb(hsv(
                        h0 + i as f32 * rng.random_range(0.08..0.4),
                        rng.random_range(0.35..0.8),
                        rng.random_range(0.45..0.9),
                    ))
                })
                .collect();
            TextureSpec::Print {
                ground,
                palette,
                motif: pick(
                    rng,
                    &[Motif::Flowers, Motif::Dots, Motif::Geometric, Motif::Sprigs],
                ),
                count: rng.random_range(10..36),
                motif_size: rng.random_range(0.035..0.08),
                tile_m: rng.random_range(0.3..0.6),
                seed,
            }
        }
        Family::Tiles => {
            let base: Rgb = pick(
                rng,
                &[
                    [240, 240, 236],
                    [232, 226, 210],
                    [180, 182, 184],
                    [60, 62, 66],
                    [92, 136, 168],
                    [120, 160, 140],
                    [186, 104, 72],
                    [214, 200, 178],
                ],
            );
            let color = jitter(base, rng, 0.01, 0.1, 0.05);
            let color2 = if rng.random_bool(0.2) {
                to_rgb(Vec3::ONE * 1.05 - rgb(color))
            } else {
                jitter(color, rng, 0.02, 0.2, 0.1)
            };
            let grout = pick(
                rng,
                &[
                    [200, 198, 192],
                    [232, 230, 226],
                    [90, 90, 92],
                    [150, 146, 140],
                ],
            );
            let (grid, layout, size) = match rng.random_range(0..3) {
                0 => {
                    let k = rng.random_range(2..5);
                    let layout = if rng.random_bool(0.25) {
                        TileLayout::Checker
                    } else {
                        TileLayout::Grid
                    };
                    ([k, k], layout, rng.random_range(0.1..0.35))
                }
                1 => {
                    let k = rng.random_range(2..4);
                    ([k, 2 * k], TileLayout::Running, rng.random_range(0.15..0.3))
                }
                _ => ([2, 2], TileLayout::Grid, rng.random_range(0.4..0.6)),
            };
            TextureSpec::Tiles {
                color,
                color2,
                grout,
                grid,
                layout,
                grout_width: rng.random_range(0.02..0.06),
                variation: rng.random_range(0.03..0.15),
                speckle: rng.random_range(0.0..0.6),
                marble: if rng.random_bool(0.3) {
                    rng.random_range(0.3..0.9)
                } else {
                    0.0
                },
                tile_m: size * grid[0] as f32,
                seed,
            }
        }
        Family::Plaster => TextureSpec::Plaster {
            color: jitter(pick(rng, &PLASTER_COLOURS), rng, 0.01, 0.2, 0.03),
            noise: rng.random_range(0.04..0.1),
            roller: rng.random_range(0.02..0.06),
            tile_m: rng.random_range(1.0..2.0),
            seed,
        },
        Family::Carpet => {
            let schemes: [[Rgb; 4]; 6] = [
                [[140, 32, 38], [32, 40, 80], [222, 206, 170], [30, 24, 26]],
                [[36, 50, 96], [150, 40, 42], [214, 196, 150], [20, 22, 30]],
                [[200, 186, 160], [120, 100, 80], [160, 90, 70], [70, 60, 52]],
                [[150, 152, 156], [70, 72, 78], [226, 224, 220], [40, 40, 44]],
                [[70, 110, 90], [200, 180, 140], [150, 60, 50], [30, 40, 34]],
                [[226, 220, 206], [40, 40, 44], [180, 140, 60], [90, 90, 92]],
            ];
            let s = pick(rng, &schemes);
            TextureSpec::Carpet {
                field: jitter(s[0], rng, 0.02, 0.1, 0.08),
                border: jitter(s[1], rng, 0.02, 0.1, 0.08),
                accent: jitter(s[2], rng, 0.02, 0.1, 0.08),
                ink: s[3],
                pattern: pick(
                    rng,
                    &[
                        RugPattern::Medallion,
                        RugPattern::Lattice,
                        RugPattern::Stripes,
                        RugPattern::Abstract,
                    ],
                ),
                size_m: [rng.random_range(1.2..2.4), rng.random_range(1.7..3.2)],
                seed,
            }
        }
        Family::Leaves => TextureSpec::Leaves {
            dark: to_rgb(hsv(
                rng.random_range(0.22..0.33),
                rng.random_range(0.5..0.8),
                rng.random_range(0.22..0.38),
            )),
            light: to_rgb(hsv(
                rng.random_range(0.2..0.3),
                rng.random_range(0.45..0.75),
                rng.random_range(0.55..0.8),
            )),
            leaf_size: rng.random_range(0.12..0.25),
            count: rng.random_range(80..150),
            tile_m: rng.random_range(0.25..0.45),
            seed,
        },
        Family::Ceramic => TextureSpec::Ceramic {
            color: jitter(
                pick(
                    rng,
                    &[
                        [242, 241, 236],
                        [236, 234, 228],
                        [246, 244, 240],
                        [228, 226, 220],
                    ],
                ),
                rng,
                0.01,
                0.2,
                0.01,
            ),
            speckle: rng.random_range(0.15..0.6),
            tile_m: 0.3,
            seed,
        },
        Family::Metal => TextureSpec::Metal {
            color: pick(
                rng,
                &[
                    [170, 172, 175],
                    [96, 98, 102],
                    [182, 152, 94],
                    [44, 44, 46],
                    [204, 206, 208],
                    [150, 112, 80],
                ],
            ),
            brush: rng.random_range(0.3..1.0),
            tile_m: rng.random_range(0.3..0.6),
            seed,
        },
        Family::Plastic => TextureSpec::Plastic {
            color: to_rgb(hsv(
                rng.random(),
                rng.random_range(0.0..0.6),
                rng.random_range(0.1..0.95),
            )),
            stipple: rng.random_range(0.3..1.0),
            tile_m: rng.random_range(0.2..0.4),
            seed,
        },
        Family::Screen => TextureSpec::Screen {
            image: if rng.random_bool(0.6) {
                None
            } else {
                Some(pick(
                    rng,
                    &[
                        PictureStyle::Landscape,
                        PictureStyle::Abstract,
                        PictureStyle::Geometric,
                    ],
                ))
            },
            size_m: [1.0, 0.5625],
            seed,
        },
        Family::Picture => {
            let k = rng.random_range(3..6);
            let h0 = rng.random::<f32>();
            let palette = (0..k)
                .map(|i| {
                    to_rgb(hsv(
                        h0 + i as f32 * rng.random_range(0.1..0.35),
                        rng.random_range(0.3..0.9),
                        rng.random_range(0.3..0.95),
                    ))
                })
                .collect();
            TextureSpec::Picture {
                style: pick(
                    rng,
                    &[
                        PictureStyle::Landscape,
                        PictureStyle::Abstract,
                        PictureStyle::Geometric,
                    ],
                ),
                palette,
                size_m: [rng.random_range(0.4..1.0), rng.random_range(0.3..0.8)],
                seed,
            }
        }
        Family::Spines => {
            let k = rng.random_range(4..8);
            let palette = (0..k)
                .map(|_| {
                    if rng.random_bool(0.2) {
                        pick(rng, &[[226, 218, 196], [30, 30, 32], [240, 240, 236]])
                    } else {
                        to_rgb(hsv(
                            rng.random(),
                            rng.random_range(0.35..0.8),
                            rng.random_range(0.25..0.75),
                        ))
                    }
                })
                .collect();
            TextureSpec::Spines {
                palette,
                tile_m: rng.random_range(0.6..1.0),
                seed,
            }
        }
        Family::Soil => TextureSpec::Soil {
            color: jitter([78, 56, 40], rng, 0.02, 0.15, 0.15),
            tile_m: 0.25,
            seed,
        },
    }
}
