//! Plants, rugs, lamps, pictures and TVs.

use std::f32::consts::{PI, TAU};

use glam::{Vec2, Vec3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::{
    Builder, Mount, black_plastic, ceramic, chance, front_decal, metal, near, paint, pick, uni,
    wood,
};
use crate::Mesh;
use crate::mesh::{BoxFaces, Caps};
use crate::texture::{Family, PictureStyle, TextureSpec, Weave};

// -------------------------------------------------------------------------------------------
// Plants
// -------------------------------------------------------------------------------------------

#[derive(Clone, Copy, PartialEq, Debug)]
enum Foliage {
    Bushy,
    Palm,
    TallLeafy,
    Snake,
    Succulent,
    Cactus,
}

/// A folded leaf from `base` along `dir` (unit), blade facing roughly `up`: two triangles per
/// side (both sides visible), `fold` lowers the edges below the midrib.
fn leaf(m: &mut Mesh, base: Vec3, dir: Vec3, up: Vec3, len: f32, width: f32, fold: f32) {
    let side = dir.cross(up).normalize_or(Vec3::X);
    let up = side.cross(dir).normalize_or(Vec3::Y);
    let tip = base + dir * len;
    let mid = base + dir * len * 0.42 - up * fold * width;
    let l = mid - side * width * 0.5;
    let r = mid + side * width * 0.5;
    let start = m.positions.len();
    m.add_triangle(base, r, tip);
    m.add_triangle(base, tip, l);
    m.add_back_faces_from(start);
}

/// A direction perpendicular to `dir` leaning towards +y (for leaf blades).
fn blade_up(dir: Vec3) -> Vec3 {
    let u = Vec3::Y - dir * dir.y;
    if u.length_squared() < 1e-4 {
        Vec3::Z
    } else {
        u.normalize()
    }
}

/// A pot of `style`; returns the radius (or half side) of the soil surface and its height.
fn pot(m: &mut Mesh, style: &str, pr: f32, ph: f32, depth: f32) -> (f32, f32) {
    let wall = (pr * 0.08).clamp(0.006, 0.02);
    let soil = ph - depth;
    let outside: Vec<[f32; 2]> = match style {
        "tapered" => vec![[pr * 0.72, 0.0], [pr, ph]],
        "bowl" => vec![
            [pr * 0.45, 0.0],
            [pr * 0.8, ph * 0.4],
            [pr * 0.97, ph * 0.85],
            [pr, ph],
        ],
        "urn" => vec![
            [pr * 0.55, 0.0],
            [pr * 0.55, ph * 0.1],
            [pr * 0.55, ph * 0.1],
            [pr * 0.42, ph * 0.18],
            [pr * 0.85, ph * 0.55],
            [pr * 0.95, ph * 0.82],
            [pr * 0.86, ph * 0.93],
            [pr, ph],
        ],
        "basket" => vec![
            [pr * 0.9, 0.0],
            [pr, ph * 0.85],
            [pr, ph * 0.85],
            [pr * 1.04, ph * 0.87],
            [pr * 1.04, ph],
        ],
        _ => vec![[pr, 0.0], [pr, ph]],
    };
    let top_r = outside.last().map(|p| p[0]).unwrap_or(pr);
    let ri = top_r - wall;
    // Inner wall radius at the soil: follow the outer taper.
    let ri_soil = if style == "tapered" {
        ri - (pr - pr * 0.72) * depth / ph
    } else {
        ri
    };
    let mut profile = outside;
    profile.extend_from_slice(&[[top_r, ph], [ri, ph], [ri, ph], [ri_soil, soil]]);
    m.add_lathe(Vec3::ZERO, &profile, 14, 1.0, true);
    (ri_soil, soil)
}

fn pot_material(rng: &mut ChaCha8Rng, style: &str) -> TextureSpec {
    if style == "basket" {
        return TextureSpec::Fabric {
            weave: Weave::Basket,
            warp: near(rng, [170, 130, 84], 0.02, 0.15, 0.15),
            weft: near(rng, [150, 112, 70], 0.02, 0.15, 0.15),
            threads: rng.random_range(16..28),
            slub: uni(rng, 0.1, 0.3),
            fuzz: 0.2,
            tile_m: uni(rng, 0.2, 0.3),
            seed: rng.random(),
        };
    }
    match rng.random_range(0..5) {
        0 => ceramic(rng),
        1 => TextureSpec::Ceramic {
            color: pick(
                rng,
                &[
                    [40, 44, 50],
                    [60, 90, 130],
                    [150, 170, 160],
                    [200, 120, 90],
                    [226, 210, 180],
                ],
            ),
            speckle: uni(rng, 0.2, 0.7),
            tile_m: 0.3,
            seed: rng.random(),
        },
        2 => TextureSpec::Plastic {
            color: near(rng, [176, 96, 62], 0.02, 0.15, 0.1),
            stipple: uni(rng, 0.6, 1.0),
            tile_m: 0.25,
            seed: rng.random(),
        },
        3 => TextureSpec::Plaster {
            color: near(rng, [150, 150, 146], 0.01, 0.2, 0.15),
            noise: uni(rng, 0.15, 0.3),
            roller: 0.0,
            tile_m: 0.4,
            seed: rng.random(),
        },
        _ => paint(rng),
    }
}

/// A potted plant: several pot shapes and foliage types.
#[expect(
    clippy::too_many_lines,
    reason = "one piece of furniture modelled part by part from one seeded RNG, whose draw order fixes the generated houses: split, the parts would pass a dozen shared dimensions around"
)]
pub(super) fn plant(b: &mut Builder, rng: &mut ChaCha8Rng) -> (String, Mount) {
    let foliage = match rng.random_range(0..20) {
        0..=5 => Foliage::Bushy,
        6..=9 => Foliage::Palm,
        10..=13 => Foliage::TallLeafy,
        14..=16 => Foliage::Snake,
        17 | 18 => Foliage::Succulent,
        _ => Foliage::Cactus,
    };
    let total = match foliage {
        Foliage::Bushy => uni(rng, 0.3, 1.0),
        Foliage::Palm => uni(rng, 1.0, 1.8),
        Foliage::TallLeafy => uni(rng, 0.9, 1.8),
        Foliage::Snake => uni(rng, 0.5, 1.1),
        Foliage::Succulent => uni(rng, 0.18, 0.32),
        Foliage::Cactus => uni(rng, 0.3, 1.2),
    };
    let (pr, ph) = match foliage {
        Foliage::Succulent => (uni(rng, 0.05, 0.09), uni(rng, 0.06, 0.11)),
        Foliage::Cactus => (uni(rng, 0.08, 0.16), uni(rng, 0.1, 0.22)),
        Foliage::Palm | Foliage::TallLeafy => (uni(rng, 0.15, 0.27), uni(rng, 0.25, 0.42)),
        Foliage::Bushy => (uni(rng, 0.09, 0.2), (total * uni(rng, 0.2, 0.35)).max(0.1)),
        Foliage::Snake => (uni(rng, 0.1, 0.17), uni(rng, 0.15, 0.3)),
    };
    let style = pick(
        rng,
        &[
            "cylinder",
            "tapered",
            "bowl",
            "square planter",
            "urn",
            "basket",
            "tapered",
        ],
    );
    let pot_mat = b.material("pot", pot_material(rng, style));
    let soil_mat = b.material("soil", TextureSpec::random(Family::Soil, rng));
    let depth = uni(rng, 0.015, 0.045).min(ph * 0.3);
    let (ri, soil_y) = if style == "square planter" {
        let s = pr;
        let wall = (s * 0.08).clamp(0.008, 0.02);
        let soil = ph - depth;
        let m = b.mesh("pot", pot_mat);
        let sides = BoxFaces::FRONT | BoxFaces::BACK | BoxFaces::POS_X | BoxFaces::NEG_X;
        m.add_box_faces(Vec3::new(-s, 0.0, -s), Vec3::new(s, ph, s), sides);
        let rim = BoxFaces::ALL.without(BoxFaces::BOTTOM);
        m.add_box_faces(Vec3::new(-s, soil, -s), Vec3::new(s, ph, -s + wall), rim);
        m.add_box_faces(Vec3::new(-s, soil, s - wall), Vec3::new(s, ph, s), rim);
        m.add_box_faces(
            Vec3::new(-s, soil, -s + wall),
            Vec3::new(-s + wall, ph, s - wall),
            rim,
        );
        m.add_box_faces(
            Vec3::new(s - wall, soil, -s + wall),
            Vec3::new(s, ph, s - wall),
            rim,
        );
        let inner = s - wall;
        b.mesh("soil", soil_mat).add_box_faces(
            Vec3::new(-inner, soil - 0.01, -inner),
            Vec3::new(inner, soil, inner),
            BoxFaces::TOP,
        );
        (inner, soil)
    } else {
        let r = pot(b.mesh("pot", pot_mat), style, pr, ph, depth);
        b.mesh("soil", soil_mat)
            .add_disc(Vec3::Y * r.1, r.0, r.0, 14, true);
        r
    };
    let leaves_spec = match TextureSpec::random(Family::Leaves, rng) {
        TextureSpec::Leaves {
            dark,
            light,
            count,
            tile_m,
            seed,
            ..
        } => TextureSpec::Leaves {
            dark,
            light,
            leaf_size: if foliage == Foliage::TallLeafy {
                uni(rng, 0.3, 0.5)
            } else {
                uni(rng, 0.12, 0.25)
            },
            count,
            tile_m,
            seed,
        },
        other => other,
    };
    let leaves = b.material("leaves", leaves_spec);
    let stem_mat = b.material(
        "stems",
        TextureSpec::Wood {
            light: near(rng, [120, 100, 70], 0.03, 0.2, 0.15),
            dark: near(rng, [80, 64, 44], 0.03, 0.2, 0.15),
            rings: 12,
            distortion: 0.5,
            knots: 0,
            planks: 0,
            tile_m: 0.3,
            seed: rng.random(),
        },
    );
    let top_y = soil_y;
    let fol_h = (total - ph).max(0.05);
    let spread = ri.max(0.05);
    match foliage {
        Foliage::Bushy => {
            let k = rng.random_range(6..14);
            let per = (230 / k).min(16);
            let radius = (fol_h * uni(rng, 0.45, 0.7)).max(spread * 1.2);
            let lsize = uni(rng, 0.06, 0.13) * (0.6 + fol_h);
            for _ in 0..k {
                let a = uni(rng, 0.0, TAU);
                let rr = radius * uni(rng, 0.1, 0.75);
                let c = Vec3::new(
                    a.sin() * rr,
                    top_y + fol_h * uni(rng, 0.35, 0.8),
                    a.cos() * rr,
                );
                let foot = Vec3::new(
                    uni(rng, -0.3, 0.3) * spread,
                    top_y,
                    uni(rng, -0.3, 0.3) * spread,
                );
                b.mesh("stems", stem_mat).add_beam(
                    foot,
                    c,
                    0.008,
                    0.008,
                    BoxFaces::POS_X | BoxFaces::NEG_X | BoxFaces::FRONT | BoxFaces::BACK,
                );
                let m = b.mesh("leaves", leaves);
                let out = Vec3::new(c.x, 0.0, c.z).normalize_or(Vec3::Z);
                for _ in 0..per {
                    let dir = (out * uni(rng, 0.0, 1.0)
                        + Vec3::new(
                            uni(rng, -1.0, 1.0),
                            uni(rng, -0.4, 1.0),
                            uni(rng, -1.0, 1.0),
                        ))
                    .normalize_or(Vec3::Y);
                    let len = lsize * uni(rng, 0.7, 1.3);
                    let base = c + Vec3::new(
                        uni(rng, -1.0, 1.0),
                        uni(rng, -0.5, 0.5),
                        uni(rng, -1.0, 1.0),
                    ) * lsize
                        * 0.4;
                    leaf(
                        m,
                        base,
                        dir,
                        blade_up(dir),
                        len,
                        len * uni(rng, 0.35, 0.55),
                        0.2,
                    );
                }
            }
        }
        Foliage::Palm => {
            let stems = rng.random_range(1..4);
            let fronds_total = rng.random_range(7..15);
            let per = (fronds_total / stems).max(3);
            let leaflets = rng.random_range(7..10);
            for s in 0..stems {
                let lean = Vec3::new(uni(rng, -0.15, 0.15), 1.0, uni(rng, -0.15, 0.15)).normalize();
                let sh = fol_h * uni(rng, 0.3, 0.55);
                let foot = Vec3::new(
                    uni(rng, -0.4, 0.4) * spread,
                    top_y,
                    uni(rng, -0.4, 0.4) * spread,
                );
                let top = foot + lean * sh;
                b.mesh("stems", stem_mat).add_tube(
                    &[foot, foot.lerp(top, 0.5), top],
                    &[0.02, 0.016, 0.012],
                    5,
                );
                let m = b.mesh("leaves", leaves);
                for f in 0..per {
                    let az = (f as f32 + uni(rng, 0.0, 0.6)) / per as f32 * TAU + s as f32;
                    let elev = uni(rng, 0.5, 1.2);
                    let lf = (fol_h - sh) * uni(rng, 0.7, 1.0) + 0.15;
                    let hd = Vec3::new(az.sin(), 0.0, az.cos());
                    let droop = uni(rng, 0.4, 0.9);
                    let pts: Vec<Vec3> = (0..=leaflets)
                        .map(|i| {
                            let t = i as f32 / leaflets as f32;
                            top + hd * lf * t * elev.cos()
                                + Vec3::Y * lf * (t * elev.sin() - droop * 0.5 * t * t)
                        })
                        .collect();
                    for i in 2..=leaflets as usize {
                        let t = i as f32 / leaflets as f32;
                        let along = (pts[i] - pts[i - 1]).normalize_or(hd);
                        let side = along.cross(Vec3::Y).normalize_or(Vec3::X);
                        let ll = lf * 0.28 * (1.0 - t * 0.6);
                        for sgn in [-1.0f32, 1.0] {
                            for half in [0.0f32, 0.5] {
                                let a = pts[i - 1].lerp(pts[i], half);
                                let c = pts[i - 1].lerp(pts[i], half + 0.5);
                                let tip =
                                    a + side * sgn * ll + along * ll * 0.5 - Vec3::Y * ll * 0.35;
                                let start = m.positions.len();
                                m.add_triangle(a, c, tip);
                                m.add_back_faces_from(start);
                            }
                        }
                    }
                }
            }
        }
        Foliage::TallLeafy => {
            let th = fol_h * uni(rng, 0.75, 0.9);
            let foot = Vec3::new(0.0, top_y, 0.0);
            let bend = Vec3::new(uni(rng, -0.1, 0.1), 0.0, uni(rng, -0.1, 0.1));
            let trunk: Vec<Vec3> = (0..5)
                .map(|i| {
                    let t = i as f32 / 4.0;
                    foot + Vec3::Y * th * t + bend * (t * PI).sin()
                })
                .collect();
            b.mesh("stems", stem_mat)
                .add_tube(&trunk, &[0.022, 0.019, 0.016, 0.012, 0.008], 5);
            let mut branches = vec![trunk.clone()];
            for _ in 0..rng.random_range(0..3) {
                let at = trunk[2].lerp(trunk[3], uni(rng, 0.0, 1.0));
                let a = uni(rng, 0.0, TAU);
                let dir = Vec3::new(a.sin() * 0.7, 0.8, a.cos() * 0.7).normalize();
                let len = th * uni(rng, 0.25, 0.4);
                let br = vec![
                    at,
                    at + dir * len * 0.5,
                    at + dir * len + Vec3::Y * len * 0.1,
                ];
                b.mesh("stems", stem_mat)
                    .add_tube(&br, &[0.01, 0.008, 0.005], 4);
                branches.push(br);
            }
            let n = rng.random_range(25..60);
            let lsize = uni(rng, 0.15, 0.3);
            let m = b.mesh("leaves", leaves);
            for i in 0..n {
                let br = &branches[i % branches.len()];
                let seg = rng.random_range(br.len() / 2..br.len() - 1);
                let at = br[seg].lerp(br[seg + 1], uni(rng, 0.0, 1.0));
                let a = uni(rng, 0.0, TAU);
                let dir = Vec3::new(a.sin(), uni(rng, -0.1, 0.9), a.cos()).normalize();
                let len = lsize * uni(rng, 0.7, 1.2);
                leaf(
                    m,
                    at,
                    dir,
                    blade_up(dir),
                    len,
                    len * uni(rng, 0.45, 0.7),
                    0.15,
                );
            }
        }
        Foliage::Snake => {
            let n = rng.random_range(8..20);
            let m = b.mesh("leaves", leaves);
            for _ in 0..n {
                let a = uni(rng, 0.0, TAU);
                let r0 = spread * uni(rng, 0.0, 0.6);
                let base = Vec3::new(a.sin() * r0, top_y, a.cos() * r0);
                let h = fol_h * uni(rng, 0.45, 1.0);
                let lean = Vec3::new(a.sin(), 0.0, a.cos()) * uni(rng, 0.05, 0.25);
                let w0 = uni(rng, 0.035, 0.07);
                let twist = uni(rng, 0.0, TAU);
                let levels = 4;
                let start = m.positions.len();
                let mut prev: Option<(Vec3, Vec3)> = None;
                for l in 0..=levels {
                    let t = l as f32 / levels as f32;
                    let c = base + Vec3::Y * h * t + lean * h * t * t;
                    let ang = twist + t * 0.8;
                    let side = Vec3::new(ang.cos(), 0.0, ang.sin());
                    let w = w0
                        * (1.0 - t * t)
                            .max(0.0)
                            .sqrt()
                            .max(if l == levels { 0.0 } else { 0.2 });
                    let (p, q) = (c - side * w * 0.5, c + side * w * 0.5);
                    if let Some((pp, pq)) = prev {
                        m.add_triangle(pp, pq, q);
                        m.add_triangle(pp, q, p);
                    }
                    prev = Some((p, q));
                }
                m.add_back_faces_from(start);
            }
        }
        Foliage::Succulent => {
            let rings = rng.random_range(2..5);
            let m = b.mesh("leaves", leaves);
            let maxl = (total - ph).max(0.05);
            for k in 0..rings {
                let n = rng.random_range(5..10);
                // Innermost ring: short, upright leaves; outer rings: longer and flatter.
                let kf = k as f32 / (rings - 1) as f32;
                let len = maxl * (1.0 + 0.25 * kf);
                let elev = 1.35 - 0.9 * kf;
                for i in 0..n {
                    let a = (i as f32 + 0.5 * k as f32) / n as f32 * TAU;
                    let out = Vec3::new(a.sin(), 0.0, a.cos());
                    let dir = (out * elev.cos() + Vec3::Y * elev.sin()).normalize();
                    let base = Vec3::new(0.0, top_y, 0.0) + out * 0.005;
                    let tip = base + dir * len;
                    let side = out.cross(Vec3::Y).normalize() * len * 0.22;
                    let up = blade_up(dir) * len * 0.12;
                    let (p0, p1, p2) = (base + side, base - side, base + up);
                    m.add_triangle(p0, tip, p2);
                    m.add_triangle(p2, tip, p1);
                    m.add_triangle(p1, tip, p0);
                }
            }
        }
        Foliage::Cactus => {
            let cm = b.material(
                "cactus",
                TextureSpec::Plastic {
                    color: near(rng, [70, 110, 60], 0.03, 0.2, 0.2),
                    stipple: 1.0,
                    tile_m: 0.1,
                    seed: rng.random(),
                },
            );
            let r = (spread * uni(rng, 0.5, 0.85)).min(0.12);
            let hc = fol_h;
            let profile = [
                [r * 0.8, -0.01],
                [r, hc * 0.1],
                [r, hc * 0.85],
                [r * 0.7, hc * 0.97],
                [0.0, hc],
            ];
            let m = b.mesh("cactus", cm);
            m.add_lathe(Vec3::Y * top_y, &profile, 8, 1.0, true);
            for _ in 0..rng.random_range(0..3) {
                let a = uni(rng, 0.0, TAU);
                let out = Vec3::new(a.sin(), 0.0, a.cos());
                let y0 = top_y + hc * uni(rng, 0.3, 0.6);
                let ar = r * uni(rng, 0.4, 0.6);
                let elbow = Vec3::new(0.0, y0, 0.0) + out * (r + ar * 1.6);
                m.add_cylinder_between(
                    Vec3::new(0.0, y0, 0.0) + out * r * 0.5,
                    elbow,
                    ar,
                    8,
                    Caps::NONE,
                );
                let ah = hc * uni(rng, 0.2, 0.35);
                let prof = [[ar, -ar], [ar, ah * 0.85], [ar * 0.6, ah * 0.97], [0.0, ah]];
                m.add_lathe(elbow, &prof, 8, 1.0, true);
            }
        }
    }
    let name = match foliage {
        Foliage::Bushy => "bushy plant",
        Foliage::Palm => "palm",
        Foliage::TallLeafy => "tall leafy plant",
        Foliage::Snake => "snake plant",
        Foliage::Succulent => "succulent",
        Foliage::Cactus => "cactus",
    };
    (format!("{name} in {style} pot"), Mount::Floor)
}

// -------------------------------------------------------------------------------------------
// Rugs
// -------------------------------------------------------------------------------------------

/// A rug ~1 cm high with a printed design on top.
pub(super) fn rug(b: &mut Builder, rng: &mut ChaCha8Rng) -> (String, Mount) {
    let runner = chance(rng, 0.25);
    let (w, l) = if runner {
        (uni(rng, 0.6, 0.9), uni(rng, 2.0, 3.5))
    } else {
        (uni(rng, 1.2, 2.5), uni(rng, 1.7, 3.5))
    };
    let t = uni(rng, 0.008, 0.015);
    let mut spec = TextureSpec::random(Family::Carpet, rng);
    if let TextureSpec::Carpet { size_m, .. } = &mut spec {
        *size_m = [w, l];
    }
    let pattern = match &spec {
        TextureSpec::Carpet { pattern, .. } => format!("{pattern:?}").to_lowercase(),
        _ => String::new(),
    };
    let mat = b.material("rug", spec);
    let m = b.mesh("rug", mat);
    // Top: decal UVs in metres from the back-left corner.
    let base = m.positions.len() as u32;
    for (x, z) in [(0.0, l), (w, l), (w, 0.0), (0.0, 0.0)] {
        m.push_vertex(Vec3::new(x, t, z), Vec3::Y, Vec2::new(x, z));
    }
    m.push_triangle(base, base + 1, base + 2);
    m.push_triangle(base, base + 2, base + 3);
    // Edges take the binding colour (the decal's outermost texels).
    let start = m.positions.len();
    m.add_box_faces(
        Vec3::ZERO,
        Vec3::new(w, t, l),
        BoxFaces::FRONT | BoxFaces::BACK | BoxFaces::POS_X | BoxFaces::NEG_X,
    );
    for uv in m.uvs.iter_mut().skip(start) {
        *uv = [0.004, 0.004];
    }
    let kind = if runner { "runner" } else { "rectangular rug" };
    (format!("{kind} ({pattern})"), Mount::Floor)
}

// -------------------------------------------------------------------------------------------
// Lamps
// -------------------------------------------------------------------------------------------

/// An open lampshade (visible inside and out).
fn shade(m: &mut Mesh, at: Vec3, r_bottom: f32, r_top: f32, h: f32) {
    let start = m.positions.len();
    m.add_frustum(at, r_bottom, r_top, h, 16, Caps::NONE, 1.0);
    m.add_back_faces_from(start);
}

/// A lamp: floor lamp, arc lamp, tripod lamp, table lamp.
#[expect(
    clippy::too_many_lines,
    reason = "one piece of furniture modelled part by part from one seeded RNG, whose draw order fixes the generated houses: split, the parts would pass a dozen shared dimensions around"
)]
pub(super) fn lamp(b: &mut Builder, rng: &mut ChaCha8Rng) -> (String, Mount) {
    let shade_colour = pick(
        rng,
        &[
            [236, 230, 214],
            [226, 226, 222],
            [200, 190, 170],
            [60, 60, 64],
            [180, 160, 120],
        ],
    );
    let shade_mat = b.material("shade", super::fabric_in(rng, shade_colour));
    let body = b.material(
        "body",
        if chance(rng, 0.6) {
            metal(rng)
        } else {
            wood(rng)
        },
    );
    let kind = pick(
        rng,
        &[
            "floor lamp",
            "floor lamp",
            "arc lamp",
            "tripod lamp",
            "table lamp",
        ],
    );
    let drum = chance(rng, 0.5);
    match kind {
        "floor lamp" => {
            let h = uni(rng, 1.4, 1.75);
            let br = uni(rng, 0.12, 0.17);
            let m = b.mesh("body", body);
            m.add_cylinder(Vec3::ZERO, br, uni(rng, 0.02, 0.035), 16, Caps::TOP);
            let sh = uni(rng, 0.22, 0.32);
            let pole_top = h - sh * 0.8;
            m.add_cylinder(
                Vec3::Y * 0.02,
                uni(rng, 0.008, 0.014),
                pole_top - 0.02,
                8,
                Caps::TOP,
            );
            let rb = uni(rng, 0.17, 0.24);
            let rt = if drum { rb } else { rb * uni(rng, 0.55, 0.75) };
            shade(b.mesh("shade", shade_mat), Vec3::Y * (h - sh), rb, rt, sh);
        }
        "arc lamp" => {
            let base = b.material(
                "base",
                if chance(rng, 0.5) {
                    ceramic(rng)
                } else {
                    black_plastic(rng)
                },
            );
            let reach = uni(rng, 1.0, 1.5);
            let bz = -reach * 0.5;
            b.mesh("base", base).add_box(
                Vec3::new(-0.15, 0.0, bz - 0.15),
                Vec3::new(0.15, 0.06, bz + 0.15),
            );
            let top = uni(rng, 1.8, 2.1);
            let pts: Vec<Vec3> = (0..7)
                .map(|i| {
                    let t = i as f32 / 6.0;
                    let a = t * PI * 0.62;
                    Vec3::new(
                        0.0,
                        0.06 + (top - 0.06) * a.sin() / (PI * 0.62).sin(),
                        -reach * 0.5 + reach * (1.0 - a.cos()) / (1.0 - (PI * 0.62).cos()),
                    )
                })
                .collect();
            let radii = [0.014; 7];
            b.mesh("body", body).add_tube(&pts, &radii, 6);
            let end = pts[6];
            let sr = uni(rng, 0.18, 0.25);
            let m = b.mesh("shade", shade_mat);
            let start = m.positions.len();
            m.add_ellipsoid_band(
                end - Vec3::Y * sr * 0.55,
                Vec3::new(sr, sr * 0.6, sr),
                14,
                4,
                0.0,
                0.95,
            );
            m.add_back_faces_from(start);
        }
        "tripod lamp" => {
            let h = uni(rng, 1.35, 1.6);
            let sh = uni(rng, 0.25, 0.35);
            let apex = Vec3::Y * (h - sh * 0.7);
            let spread = uni(rng, 0.25, 0.35);
            let m = b.mesh("body", body);
            for k in 0..3 {
                let a = k as f32 * TAU / 3.0 + 0.3;
                let foot = Vec3::new(a.sin() * spread, 0.0, a.cos() * spread);
                m.add_beam(foot, apex, 0.025, 0.025, BoxFaces::ALL);
            }
            let rb = uni(rng, 0.2, 0.27);
            shade(
                b.mesh("shade", shade_mat),
                Vec3::Y * (h - sh),
                rb,
                if drum { rb } else { rb * 0.7 },
                sh,
            );
        }
        _ => {
            let base_mat = b.material(
                "base",
                if chance(rng, 0.6) {
                    ceramic(rng)
                } else {
                    paint(rng)
                },
            );
            let h = uni(rng, 0.4, 0.7);
            let sh = h * uni(rng, 0.32, 0.42);
            let bh = h - sh * 0.85;
            let r = uni(rng, 0.06, 0.11);
            let profile = [
                [r * 0.6, 0.0],
                [r, bh * 0.35],
                [r * 0.85, bh * 0.75],
                [r * 0.3, bh * 0.92],
                [0.012, bh],
                [0.0, bh],
            ];
            b.mesh("base", base_mat)
                .add_lathe(Vec3::ZERO, &profile, 12, 1.0, true);
            b.mesh("body", body).add_cylinder(
                Vec3::Y * bh,
                0.008,
                h - sh - bh + sh * 0.3,
                6,
                Caps::TOP,
            );
            let rb = uni(rng, 0.12, 0.2);
            shade(
                b.mesh("shade", shade_mat),
                Vec3::Y * (h - sh),
                rb,
                if drum { rb } else { rb * 0.65 },
                sh,
            );
        }
    }
    let v = if kind == "arc lamp" {
        kind.to_string()
    } else {
        format!("{kind} ({} shade)", if drum { "drum" } else { "tapered" })
    };
    (v, Mount::Floor)
}

// -------------------------------------------------------------------------------------------
// Pictures
// -------------------------------------------------------------------------------------------

/// A framed print, a matted print or a stretched canvas (wall-mounted).
#[expect(
    clippy::too_many_lines,
    reason = "one piece of furniture modelled part by part from one seeded RNG, whose draw order fixes the generated houses: split, the parts would pass a dozen shared dimensions around"
)]
pub(super) fn picture(b: &mut Builder, rng: &mut ChaCha8Rng) -> (String, Mount) {
    let portrait = chance(rng, 0.35);
    let mut w = uni(rng, 0.3, 1.2);
    let mut h = if portrait {
        w * uni(rng, 1.2, 1.5)
    } else {
        w * uni(rng, 0.55, 0.85)
    };
    if h > 1.0 {
        w *= 1.0 / h;
        h = 1.0;
    }
    let style = match rng.random_range(0..3) {
        0 => "canvas",
        1 => "framed",
        _ => "framed with mat",
    };
    let (fw, depth) = match style {
        "canvas" => (0.0, uni(rng, 0.02, 0.04)),
        _ => (uni(rng, 0.015, 0.06), uni(rng, 0.015, 0.035)),
    };
    let mat_w = if style == "framed with mat" {
        uni(rng, 0.03, 0.09)
    } else {
        0.0
    };
    let (iw, ih) = (w - 2.0 * (fw + mat_w), h - 2.0 * (fw + mat_w));
    let img = match TextureSpec::random(Family::Picture, rng) {
        TextureSpec::Picture {
            style,
            palette,
            seed,
            ..
        } => TextureSpec::Picture {
            style,
            palette,
            size_m: [iw, ih],
            seed,
        },
        other => other,
    };
    let subject = match &img {
        TextureSpec::Picture { style, .. } => format!("{style:?}").to_lowercase(),
        _ => String::new(),
    };
    let art = b.material("art", img);
    let x0 = -w * 0.5;
    let front = depth;
    if fw > 0.0 {
        let frame = b.material(
            "frame",
            match rng.random_range(0..3) {
                0 => wood(rng),
                1 => black_plastic(rng),
                _ => TextureSpec::Metal {
                    color: pick(rng, &[[182, 152, 94], [190, 192, 196], [40, 40, 42]]),
                    brush: 0.5,
                    tile_m: 0.3,
                    seed: rng.random(),
                },
            },
        );
        let m = b.mesh("frame", frame);
        let faces = BoxFaces::ALL.without(BoxFaces::BACK);
        m.add_box_faces(Vec3::new(x0, 0.0, 0.0), Vec3::new(x0 + w, fw, front), faces);
        m.add_box_faces(
            Vec3::new(x0, h - fw, 0.0),
            Vec3::new(x0 + w, h, front),
            faces,
        );
        m.add_box_faces(
            Vec3::new(x0, fw, 0.0),
            Vec3::new(x0 + fw, h - fw, front),
            faces,
        );
        m.add_box_faces(
            Vec3::new(x0 + w - fw, fw, 0.0),
            Vec3::new(x0 + w, h - fw, front),
            faces,
        );
        if mat_w > 0.0 {
            let mat = b.material(
                "mat",
                TextureSpec::Plastic {
                    color: near(rng, [240, 238, 230], 0.02, 0.3, 0.03),
                    stipple: 0.4,
                    tile_m: 0.3,
                    seed: rng.random(),
                },
            );
            b.mesh("mat", mat).add_box_faces(
                Vec3::new(x0 + fw, fw, 0.0),
                Vec3::new(x0 + w - fw, h - fw, front - 0.006),
                BoxFaces::FRONT,
            );
        }
        front_decal(
            b.mesh("art", art),
            x0 + fw + mat_w,
            fw + mat_w,
            front - 0.005,
            iw,
            ih,
        );
    } else {
        let edge = b.material(
            "canvas edge",
            TextureSpec::Fabric {
                weave: Weave::Plain,
                warp: [232, 228, 216],
                weft: [226, 222, 208],
                threads: 64,
                slub: 0.1,
                fuzz: 0.3,
                tile_m: 0.1,
                seed: rng.random(),
            },
        );
        b.mesh("edge", edge).add_box_faces(
            Vec3::new(x0, 0.0, 0.0),
            Vec3::new(x0 + w, h, front),
            BoxFaces::TOP | BoxFaces::BOTTOM | BoxFaces::POS_X | BoxFaces::NEG_X,
        );
        front_decal(b.mesh("art", art), x0, 0.0, front, w, h);
    }
    let centre = uni(rng, 1.4, 1.6);
    (
        format!("{style} {subject}"),
        Mount::Wall {
            bottom_m: (centre - h * 0.5).max(0.3),
        },
    )
}

// -------------------------------------------------------------------------------------------
// TVs
// -------------------------------------------------------------------------------------------

/// A flat-panel TV: wall-hung, or standing on a pedestal / feet (placed on a cabinet).
pub(super) fn tv(b: &mut Builder, rng: &mut ChaCha8Rng) -> (String, Mount) {
    let diag_in = uni(rng, 32.0, 65.0);
    let diag = diag_in * 0.0254;
    let k = (16.0f32 * 16.0 + 9.0 * 9.0).sqrt();
    let (sw, sh) = (diag * 16.0 / k, diag * 9.0 / k);
    let bezel = uni(rng, 0.004, 0.02);
    let (w, h) = (sw + 2.0 * bezel, sh + 2.0 * bezel);
    let wall = chance(rng, 0.5);
    let t = if wall {
        uni(rng, 0.025, 0.05)
    } else {
        uni(rng, 0.035, 0.07)
    };
    let body = b.material(
        "body",
        if chance(rng, 0.8) {
            black_plastic(rng)
        } else {
            metal(rng)
        },
    );
    let screen = b.material(
        "screen",
        match TextureSpec::random(Family::Screen, rng) {
            TextureSpec::Screen { image, seed, .. } => TextureSpec::Screen {
                image,
                size_m: [sw, sh],
                seed,
            },
            other => other,
        },
    );
    let x0 = -w * 0.5;
    let housing = uni(rng, 0.02, 0.05);
    let (y0, z_back) = if wall {
        (0.0, 0.0)
    } else {
        (uni(rng, 0.05, 0.12), 0.0)
    };
    let zp = z_back + housing; // panel back
    let m = b.mesh("body", body);
    // Back housing, then the panel.
    m.add_box(
        Vec3::new(-w * 0.3, y0 + h * 0.2, z_back),
        Vec3::new(w * 0.3, y0 + h * 0.8, zp),
    );
    m.add_box(Vec3::new(x0, y0, zp), Vec3::new(x0 + w, y0 + h, zp + t));
    front_decal(
        b.mesh("screen", screen),
        x0 + bezel,
        y0 + bezel,
        zp + t + 0.001,
        sw,
        sh,
    );
    if wall {
        let centre = uni(rng, 1.0, 1.35);
        let bottom_m = (centre - h * 0.5).max(0.3);
        return (
            format!("wall-hung {diag_in:.0}\" tv"),
            Mount::Wall { bottom_m },
        );
    }
    let v = {
        let m = b.mesh("body", body);
        let zc = zp + t * 0.5;
        if chance(rng, 0.5) {
            let bw = uni(rng, 0.25, 0.45).min(w * 0.5);
            let bd = uni(rng, 0.18, 0.26);
            m.add_box_faces(
                Vec3::new(-bw * 0.5, 0.0, zc - bd * 0.5),
                Vec3::new(bw * 0.5, 0.015, zc + bd * 0.5),
                BoxFaces::NO_BOTTOM,
            );
            m.add_box(
                Vec3::new(-0.03, 0.015, z_back + 0.005),
                Vec3::new(0.03, y0 + h * 0.25, zp),
            );
            "pedestal"
        } else {
            let inset = w * uni(rng, 0.08, 0.2);
            for x in [x0 + inset, x0 + w - inset] {
                m.add_beam(
                    Vec3::new(x - 0.04, 0.0, zc + 0.1),
                    Vec3::new(x, y0 + 0.03, zc),
                    0.02,
                    0.01,
                    BoxFaces::ALL,
                );
                m.add_beam(
                    Vec3::new(x - 0.04, 0.0, zc - 0.1),
                    Vec3::new(x, y0 + 0.03, zc),
                    0.02,
                    0.01,
                    BoxFaces::ALL,
                );
            }
            "feet"
        }
    };
    (format!("{diag_in:.0}\" tv on {v}"), Mount::Floor)
}

// -------------------------------------------------------------------------------------------
// Windows
// -------------------------------------------------------------------------------------------

/// A window on the inner face of an outside wall (wall-mounted; the wall is not cut): a sill,
/// a painted or wooden frame standing a few centimetres proud of the wall, mullions, and behind
/// them the view outside (a washed-out landscape, [`PictureStyle::Daylight`], which a light bake
/// leaves unlit).
pub(super) fn window(b: &mut Builder, rng: &mut ChaCha8Rng) -> (String, Mount) {
    let w = uni(rng, 0.7, 1.6);
    let h = uni(rng, 0.9, 1.4);
    let fw = uni(rng, 0.045, 0.08);
    let depth = uni(rng, 0.04, 0.07);
    let (sill_h, sill_d, sill_over) = (uni(rng, 0.025, 0.04), uni(rng, 0.1, 0.18), 0.04);
    let frame_spec = if chance(rng, 0.7) {
        TextureSpec::Plastic {
            color: near(rng, [236, 234, 228], 0.02, 0.3, 0.03),
            stipple: uni(rng, 0.1, 0.4),
            tile_m: 0.3,
            seed: rng.random(),
        }
    } else {
        wood(rng)
    };
    let frame = b.material("frame", frame_spec);
    let sill_spec = if chance(rng, 0.5) {
        TextureSpec::random(Family::Tiles, rng)
    } else {
        paint(rng)
    };
    let sill = b.material("sill", sill_spec);
    let x0 = -w * 0.5;
    let faces = BoxFaces::ALL.without(BoxFaces::BACK);
    b.mesh("sill", sill).add_box_faces(
        Vec3::new(x0 - sill_over, 0.0, 0.0),
        Vec3::new(x0 + w + sill_over, sill_h, sill_d),
        faces,
    );
    let (y0, y1) = (sill_h, sill_h + h);
    let m = b.mesh("frame", frame);
    m.add_box_faces(
        Vec3::new(x0, y0, 0.0),
        Vec3::new(x0 + w, y0 + fw, depth),
        faces,
    );
    m.add_box_faces(
        Vec3::new(x0, y1 - fw, 0.0),
        Vec3::new(x0 + w, y1, depth),
        faces,
    );
    m.add_box_faces(
        Vec3::new(x0, y0 + fw, 0.0),
        Vec3::new(x0 + fw, y1 - fw, depth),
        faces,
    );
    m.add_box_faces(
        Vec3::new(x0 + w - fw, y0 + fw, 0.0),
        Vec3::new(x0 + w, y1 - fw, depth),
        faces,
    );
    // Mullions: vertical bars between casements, maybe a transom.
    let panes = if w > 1.2 {
        pick(rng, &[2, 3])
    } else {
        pick(rng, &[1, 2])
    };
    let transom = chance(rng, 0.35);
    let (bar, bar_d) = (fw * 0.7, depth * 0.8);
    let (iw, ih) = (w - 2.0 * fw, h - 2.0 * fw);
    for k in 1..panes {
        let x = x0 + fw + iw * k as f32 / panes as f32;
        m.add_box_faces(
            Vec3::new(x - bar * 0.5, y0 + fw, 0.0),
            Vec3::new(x + bar * 0.5, y1 - fw, bar_d),
            faces,
        );
    }
    if transom {
        let y = y0 + fw + ih * uni(rng, 0.62, 0.75);
        m.add_box_faces(
            Vec3::new(x0 + fw, y - bar * 0.5, 0.0),
            Vec3::new(x0 + w - fw, y + bar * 0.5, bar_d),
            faces,
        );
    }
    let view = match TextureSpec::random(Family::Picture, rng) {
        TextureSpec::Picture { palette, seed, .. } => TextureSpec::Picture {
            style: PictureStyle::Daylight,
            palette,
            size_m: [iw, ih],
            seed,
        },
        other => other,
    };
    let view = b.material("view", view);
    front_decal(b.mesh("glass", view), x0 + fw, y0 + fw, 0.006, iw, ih);
    let variant = format!("{panes}-pane{}", if transom { " with transom" } else { "" });
    (
        variant,
        Mount::Wall {
            bottom_m: uni(rng, 0.75, 0.95),
        },
    )
}
