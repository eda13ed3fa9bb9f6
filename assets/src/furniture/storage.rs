//! Tables, cabinets, shelves, desks and kitchen counters.

use std::f32::consts::TAU;

use glam::Vec3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::{
    Builder, Mount, bar_handle, black_plastic, case_finish, chance, front_panel, knob, leg_box,
    leg_round, metal, paint, pick, planked_wood, uni, wood,
};
use crate::Mesh;
use crate::mesh::{BoxFaces, Caps};
use crate::texture::{Family, TextureSpec, TileLayout};

/// A stone slab texture (marble-ish, one "tile" per repeat, no grout).
fn stone(rng: &mut ChaCha8Rng) -> TextureSpec {
    let base = pick(
        rng,
        &[
            [232, 230, 226],
            [60, 60, 64],
            [200, 194, 184],
            [150, 150, 150],
            [220, 214, 200],
        ],
    );
    let color = super::near(rng, base, 0.01, 0.1, 0.05);
    TextureSpec::Tiles {
        color,
        color2: super::near(rng, color, 0.02, 0.2, 0.08),
        grout: color,
        grid: [1, 1],
        layout: TileLayout::Grid,
        grout_width: 0.0,
        variation: 0.0,
        speckle: uni(rng, 0.2, 0.8),
        marble: uni(rng, 0.3, 1.0),
        tile_m: uni(rng, 0.6, 1.2),
        seed: rng.random(),
    }
}

/// A worktop / table top finish.
fn top_finish(rng: &mut ChaCha8Rng) -> TextureSpec {
    match rng.random_range(0..4) {
        0 => planked_wood(rng),
        1 => stone(rng),
        2 => paint(rng),
        _ => wood(rng),
    }
}

/// Four legs at the corners of `[x0, x1] × [z0, z1]` inset by `inset`.
#[expect(
    clippy::too_many_arguments,
    reason = "four legs' box and dimensions, each its own argument"
)]
fn four_legs(
    m: &mut Mesh,
    x0: f32,
    x1: f32,
    z0: f32,
    z1: f32,
    inset: f32,
    lw: f32,
    h: f32,
    round: bool,
) {
    for (x, z) in [
        (x0 + inset, z0 + inset),
        (x1 - inset, z0 + inset),
        (x0 + inset, z1 - inset),
        (x1 - inset, z1 - inset),
    ] {
        if round {
            leg_round(m, x, z, lw * 0.32, lw * 0.5, h);
        } else {
            leg_box(m, x, z, lw, h);
        }
    }
}

/// A table: dining (rectangular / round), coffee, side.
#[expect(
    clippy::too_many_lines,
    reason = "one piece of furniture modelled part by part from one seeded RNG, whose draw order fixes the generated houses: split, the parts would pass a dozen shared dimensions around"
)]
pub(super) fn table(b: &mut Builder, rng: &mut ChaCha8Rng) -> (String, Mount) {
    let top = b.material("top", top_finish(rng));
    let base = if chance(rng, 0.7) {
        b.material("base", wood(rng))
    } else {
        b.material("base", metal(rng))
    };
    let (kind, h) = match rng.random_range(0..3) {
        0 => ("dining table", uni(rng, 0.72, 0.78)),
        1 => ("coffee table", uni(rng, 0.38, 0.48)),
        _ => ("side table", uni(rng, 0.5, 0.65)),
    };
    let round = chance(rng, 0.35);
    let t = uni(rng, 0.025, 0.05);
    let (w, d) = match kind {
        "dining table" => {
            if round {
                let r = uni(rng, 0.9, 1.25);
                (r, r)
            } else {
                (uni(rng, 1.2, 2.2), uni(rng, 0.75, 1.0))
            }
        }
        "coffee table" => {
            if round {
                let r = uni(rng, 0.7, 1.0);
                (r, r)
            } else {
                (uni(rng, 0.9, 1.3), uni(rng, 0.5, 0.7))
            }
        }
        _ => {
            let s = uni(rng, 0.4, 0.6);
            (s, if round { s } else { s * uni(rng, 0.8, 1.0) })
        }
    };
    let tm = b.mesh("top", top);
    if round {
        tm.add_cylinder(Vec3::new(0.0, h - t, 0.0), w * 0.5, t, 20, Caps::BOTH);
    } else {
        tm.add_box(
            Vec3::new(-w * 0.5, h - t, -d * 0.5),
            Vec3::new(w * 0.5, h, d * 0.5),
        );
    }
    let lw = uni(rng, 0.035, 0.07);
    let m = b.mesh("base", base);
    let style;
    if round && chance(rng, 0.6) {
        // Pedestal: a turned column on a foot.
        let fr = (w * 0.3).min(0.35);
        let col = uni(rng, 0.04, 0.08);
        let profile = [
            [fr, 0.0],
            [fr, 0.03],
            [fr, 0.03],
            [col * 1.4, 0.08],
            [col, 0.2],
            [col, h - t - 0.12],
            [col * 1.6, h - t - 0.03],
            [col * 1.6, h - t],
        ];
        m.add_lathe(Vec3::ZERO, &profile, 12, 1.0, true);
        style = "pedestal";
    } else if round {
        let r = w * 0.5 * 0.7;
        for k in 0..4 {
            let a = TAU * (k as f32 + 0.5) / 4.0;
            let (x, z) = (a.sin() * r, a.cos() * r);
            leg_round(m, x, z, lw * 0.3, lw * 0.5, h - t);
        }
        style = "four legs";
    } else {
        let inset = uni(rng, 0.03, 0.1).min(d * 0.2);
        let round_legs = chance(rng, 0.5);
        let x0 = -w * 0.5 + inset;
        let x1 = w * 0.5 - inset;
        let z0 = -d * 0.5 + inset;
        let z1 = d * 0.5 - inset;
        four_legs(
            m,
            x0 - lw * 0.5,
            x1 + lw * 0.5,
            z0 - lw * 0.5,
            z1 + lw * 0.5,
            lw * 0.5,
            lw,
            h - t,
            round_legs,
        );
        // Apron.
        if kind != "coffee table" || chance(rng, 0.5) {
            let ah = uni(rng, 0.05, 0.1).min(h * 0.2);
            let faces = BoxFaces::ALL.without(BoxFaces::TOP);
            m.add_box_faces(
                Vec3::new(x0, h - t - ah, z1 - 0.02),
                Vec3::new(x1, h - t, z1),
                faces,
            );
            m.add_box_faces(
                Vec3::new(x0, h - t - ah, z0),
                Vec3::new(x1, h - t, z0 + 0.02),
                faces,
            );
            m.add_box_faces(
                Vec3::new(x0, h - t - ah, z0),
                Vec3::new(x0 + 0.02, h - t, z1),
                faces,
            );
            m.add_box_faces(
                Vec3::new(x1 - 0.02, h - t - ah, z0),
                Vec3::new(x1, h - t, z1),
                faces,
            );
        }
        if kind != "dining table" && chance(rng, 0.5) {
            let sy = uni(rng, 0.08, 0.15);
            b.mesh("top", top)
                .add_box(Vec3::new(x0, sy, z0), Vec3::new(x1, sy + 0.02, z1));
            style = "with shelf";
        } else {
            style = if round_legs {
                "turned legs"
            } else {
                "square legs"
            };
        }
    }
    let shape = if round { "round " } else { "" };
    (format!("{shape}{kind} ({style})"), Mount::Floor)
}

/// Drawers in a grid on the front `z` over `[x0, x1] × [y0, y1]`.
#[expect(
    clippy::too_many_arguments,
    reason = "the builder's parts and the grid's rectangle and shape, each its own argument"
)]
fn drawer_grid(
    b: &mut Builder,
    fronts: usize,
    handles: usize,
    rect: [f32; 4],
    z: f32,
    rows: u32,
    cols: u32,
    bars: bool,
) {
    let [x0, x1, y0, y1] = rect;
    let cw = (x1 - x0) / cols as f32;
    let rh = (y1 - y0) / rows as f32;
    for r in 0..rows {
        for c in 0..cols {
            let xa = x0 + c as f32 * cw + 0.003;
            let xb = xa + cw - 0.006;
            let ya = y0 + r as f32 * rh + 0.003;
            let yb = ya + rh - 0.006;
            front_panel(b.mesh("fronts", fronts), xa, xb, ya, yb, z, 0.018);
            let hm = b.mesh("handles", handles);
            let cy = ya + (yb - ya) * 0.6;
            if bars {
                bar_handle(hm, (xa + xb) * 0.5, cy, z + 0.018, (xb - xa) * 0.35, false);
            } else {
                knob(hm, (xa + xb) * 0.5, cy, z + 0.018);
            }
        }
    }
}

/// Doors side by side on the front `z` over `[x0, x1] × [y0, y1]`.
fn door_row(
    b: &mut Builder,
    fronts: usize,
    handles: usize,
    rect: [f32; 4],
    z: f32,
    doors: u32,
    bars: bool,
) {
    let [x0, x1, y0, y1] = rect;
    let dw = (x1 - x0) / doors as f32;
    for i in 0..doors {
        let xa = x0 + i as f32 * dw + 0.003;
        let xb = xa + dw - 0.006;
        front_panel(
            b.mesh("fronts", fronts),
            xa,
            xb,
            y0 + 0.003,
            y1 - 0.003,
            z,
            0.018,
        );
        let hx = if i % 2 == 0 { xb - 0.035 } else { xa + 0.035 };
        let hm = b.mesh("handles", handles);
        if bars {
            bar_handle(
                hm,
                hx,
                y1 - 0.08,
                z + 0.018,
                ((y1 - y0) * 0.3).min(0.18),
                true,
            );
        } else {
            knob(hm, hx, y1 - 0.06, z + 0.018);
        }
    }
}

/// A cabinet: dresser, TV console or sideboard.
#[expect(
    clippy::too_many_lines,
    reason = "one piece of furniture modelled part by part from one seeded RNG, whose draw order fixes the generated houses: split, the parts would pass a dozen shared dimensions around"
)]
pub(super) fn cabinet(b: &mut Builder, rng: &mut ChaCha8Rng) -> (String, Mount) {
    let body = b.material("body", case_finish(rng));
    let fronts = if chance(rng, 0.35) {
        b.material("fronts", case_finish(rng))
    } else {
        body
    };
    let handles = b.material("handles", metal(rng));
    let (kind, w, d, h) = match rng.random_range(0..3) {
        0 => (
            "dresser",
            uni(rng, 0.8, 1.5),
            uni(rng, 0.45, 0.55),
            uni(rng, 0.75, 1.1),
        ),
        1 => (
            "tv console",
            uni(rng, 1.2, 2.0),
            uni(rng, 0.38, 0.5),
            uni(rng, 0.4, 0.6),
        ),
        _ => (
            "sideboard",
            uni(rng, 1.4, 2.0),
            uni(rng, 0.42, 0.5),
            uni(rng, 0.75, 0.9),
        ),
    };
    let legs = chance(rng, 0.5);
    let leg_h = if legs {
        uni(rng, 0.08, 0.2).min(h * 0.3)
    } else {
        uni(rng, 0.03, 0.08)
    };
    let (x0, x1, z0, z1) = (-w * 0.5, w * 0.5, -d * 0.5, d * 0.5);
    let top_t = uni(rng, 0.02, 0.04);
    let m = b.mesh("body", body);
    m.add_box(Vec3::new(x0, leg_h, z0), Vec3::new(x1, h - top_t, z1));
    m.add_box(
        Vec3::new(x0 - 0.01, h - top_t, z0),
        Vec3::new(x1 + 0.01, h, z1 + 0.015),
    );
    if legs {
        let lw = uni(rng, 0.03, 0.05);
        four_legs(m, x0, x1, z0, z1, lw, lw, leg_h, chance(rng, 0.6));
    } else {
        m.add_box_faces(
            Vec3::new(x0 + 0.02, 0.0, z0 + 0.02),
            Vec3::new(x1 - 0.02, leg_h, z1 - 0.03),
            BoxFaces::NO_BOTTOM,
        );
    }
    let bars = chance(rng, 0.6);
    let (fy0, fy1) = (leg_h + 0.01, h - top_t - 0.01);
    let style = match kind {
        "dresser" => {
            let rows = rng.random_range(3..5);
            let cols = if w > 1.1 { 2 } else { 1 };
            drawer_grid(
                b,
                fronts,
                handles,
                [x0 + 0.01, x1 - 0.01, fy0, fy1],
                z1,
                rows,
                cols,
                bars,
            );
            format!("{} drawers", rows * cols)
        }
        "tv console" => {
            let n: u32 = rng.random_range(2..5);
            let open = chance(rng, 0.5);
            if open {
                // Open middle compartment: recessed back.
                let ow = w / n as f32;
                let (oa, ob) = (-ow * 0.5, ow * 0.5);
                b.mesh("body", body).add_box_faces(
                    Vec3::new(oa, fy0, z1 - 0.03),
                    Vec3::new(ob, fy1, z1 + 0.001),
                    BoxFaces::FRONT,
                );
                let side = (w - ow) * 0.5;
                let k = (n - 1).max(1).div_ceil(2);
                door_row(
                    b,
                    fronts,
                    handles,
                    [x0 + 0.01, x0 + side, fy0, fy1],
                    z1,
                    k,
                    bars,
                );
                door_row(
                    b,
                    fronts,
                    handles,
                    [x1 - side, x1 - 0.01, fy0, fy1],
                    z1,
                    k,
                    bars,
                );
                "doors and open shelf".to_string()
            } else {
                drawer_grid(
                    b,
                    fronts,
                    handles,
                    [x0 + 0.01, x1 - 0.01, fy0, fy1],
                    z1,
                    1,
                    n,
                    bars,
                );
                format!("{n} drawers")
            }
        }
        _ => {
            let n = rng.random_range(2..5);
            let drawer_row = chance(rng, 0.5);
            let dy = if drawer_row { fy1 - 0.16 } else { fy1 };
            door_row(
                b,
                fronts,
                handles,
                [x0 + 0.01, x1 - 0.01, fy0, dy],
                z1,
                n,
                bars,
            );
            if drawer_row {
                drawer_grid(
                    b,
                    fronts,
                    handles,
                    [x0 + 0.01, x1 - 0.01, dy, fy1],
                    z1,
                    1,
                    n,
                    bars,
                );
            }
            format!("{n} doors{}", if drawer_row { " and drawers" } else { "" })
        }
    };
    (format!("{kind} ({style})"), Mount::Floor)
}

/// Book blocks standing on a shelf at height `y`, spanning `[x0, x1]`, front at `zf`.
#[expect(
    clippy::too_many_arguments,
    reason = "the builder's parts and the shelf's span, each its own argument"
)]
fn books(
    b: &mut Builder,
    rng: &mut ChaCha8Rng,
    spines: usize,
    pages: usize,
    x0: f32,
    x1: f32,
    y: f32,
    max_h: f32,
    zf: f32,
    depth: f32,
) {
    let mut x = x0 + uni(rng, 0.0, 0.1);
    let groups = rng.random_range(1..4);
    for _ in 0..groups {
        if x > x1 - 0.08 {
            break;
        }
        let gw = uni(rng, 0.1, 0.5).min(x1 - x);
        let bh = uni(rng, 0.17, 0.3).min(max_h - 0.01);
        let bd = uni(rng, 0.14, depth.max(0.15)).min(depth);
        b.mesh("books", spines).add_box_faces(
            Vec3::new(x, y, zf - bd),
            Vec3::new(x + gw, y + bh, zf),
            BoxFaces::FRONT,
        );
        b.mesh("pages", pages).add_box_faces(
            Vec3::new(x, y, zf - bd),
            Vec3::new(x + gw, y + bh, zf),
            BoxFaces::TOP | BoxFaces::POS_X | BoxFaces::NEG_X,
        );
        x += gw + uni(rng, 0.02, 0.25);
    }
}

/// A shelf: bookshelf, cube storage, or a wall shelf with books.
#[expect(
    clippy::too_many_lines,
    reason = "one piece of furniture modelled part by part from one seeded RNG, whose draw order fixes the generated houses: split, the parts would pass a dozen shared dimensions around"
)]
pub(super) fn shelf(b: &mut Builder, rng: &mut ChaCha8Rng) -> (String, Mount) {
    let body = b.material("body", case_finish(rng));
    let spines = b.material("books", TextureSpec::random(Family::Spines, rng));
    let pages = b.material(
        "pages",
        TextureSpec::Plastic {
            color: super::near(rng, [232, 226, 206], 0.02, 0.2, 0.05),
            stipple: 0.6,
            tile_m: 0.2,
            seed: rng.random(),
        },
    );
    match rng.random_range(0..10) {
        0..=5 => {
            let w = uni(rng, 0.6, 1.2);
            let d = uni(rng, 0.25, 0.4);
            let h = uni(rng, 0.9, 2.1);
            let t = uni(rng, 0.018, 0.03);
            let kick = uni(rng, 0.03, 0.08);
            let (x0, x1, z0, z1) = (-w * 0.5, w * 0.5, -d * 0.5, d * 0.5);
            let m = b.mesh("body", body);
            m.add_box(Vec3::new(x0, 0.0, z0), Vec3::new(x0 + t, h, z1));
            m.add_box(Vec3::new(x1 - t, 0.0, z0), Vec3::new(x1, h, z1));
            m.add_box(Vec3::new(x0 + t, h - t, z0), Vec3::new(x1 - t, h, z1));
            m.add_box_faces(
                Vec3::new(x0 + t, 0.0, z1 - 0.02),
                Vec3::new(x1 - t, kick, z1),
                BoxFaces::FRONT | BoxFaces::TOP,
            );
            m.add_box_faces(
                Vec3::new(x0 + t, 0.0, z0),
                Vec3::new(x1 - t, h - t, z0 + 0.008),
                BoxFaces::FRONT,
            );
            let shelves = ((h - kick) / uni(rng, 0.28, 0.38)).floor().max(2.0) as u32;
            let gap = (h - t - kick) / shelves as f32;
            for i in 0..shelves {
                let y = kick + i as f32 * gap;
                b.mesh("body", body).add_box(
                    Vec3::new(x0 + t, y, z0 + 0.008),
                    Vec3::new(x1 - t, y + t, z1),
                );
                if chance(rng, 0.85) {
                    let zf = z1 - uni(rng, 0.0, 0.04);
                    books(
                        b,
                        rng,
                        spines,
                        pages,
                        x0 + t,
                        x1 - t,
                        y + t,
                        gap - t,
                        zf,
                        d - 0.03,
                    );
                }
            }
            (format!("bookshelf ({shelves} shelves)"), Mount::Floor)
        }
        6 | 7 => {
            let cols = rng.random_range(2..5);
            let rows = rng.random_range(2..5);
            let c = uni(rng, 0.33, 0.38);
            let t = uni(rng, 0.015, 0.025);
            let d = uni(rng, 0.3, 0.4);
            let w = cols as f32 * c + t;
            let h = rows as f32 * c + t;
            let (x0, z0, z1) = (-w * 0.5, -d * 0.5, d * 0.5);
            let bins = b.material("bins", TextureSpec::random(Family::Fabric, rng));
            let m = b.mesh("body", body);
            for i in 0..=cols {
                let x = x0 + i as f32 * c;
                m.add_box(Vec3::new(x, 0.0, z0), Vec3::new(x + t, h, z1));
            }
            for j in 0..=rows {
                let y = j as f32 * c;
                m.add_box(Vec3::new(x0 + t, y, z0), Vec3::new(x0 + w - t, y + t, z1));
            }
            for i in 0..cols {
                for j in 0..rows {
                    let (xa, ya) = (x0 + i as f32 * c + t, j as f32 * c + t);
                    let r = rng.random::<f32>();
                    if r < 0.35 {
                        let bm = b.mesh("bins", bins);
                        bm.add_box_faces(
                            Vec3::new(xa + 0.01, ya, z1 - d * 0.8),
                            Vec3::new(xa + c - t - 0.01, ya + c - t - 0.02, z1 - 0.01),
                            BoxFaces::FRONT | BoxFaces::TOP,
                        );
                    } else if r < 0.7 {
                        books(
                            b,
                            rng,
                            spines,
                            pages,
                            xa,
                            xa + c - t,
                            ya,
                            c - t,
                            z1 - 0.02,
                            d - 0.05,
                        );
                    }
                }
            }
            b.mesh("body", body).add_box_faces(
                Vec3::new(x0, 0.0, z0),
                Vec3::new(x0 + w, h, z0 + 0.005),
                BoxFaces::FRONT,
            );
            (format!("cube storage ({cols}x{rows})"), Mount::Floor)
        }
        _ => {
            let w = uni(rng, 0.6, 1.2);
            let d = uni(rng, 0.18, 0.26);
            let t = uni(rng, 0.02, 0.04);
            let levels = rng.random_range(1..3);
            let gap = uni(rng, 0.3, 0.38);
            let (x0, z0, z1) = (-w * 0.5, -d * 0.5, d * 0.5);
            for i in 0..levels {
                let y = i as f32 * gap;
                b.mesh("body", body)
                    .add_box(Vec3::new(x0, y, z0), Vec3::new(x0 + w, y + t, z1));
                books(
                    b,
                    rng,
                    spines,
                    pages,
                    x0,
                    x0 + w,
                    y + t,
                    gap - t - 0.02,
                    z1 - 0.01,
                    d - 0.02,
                );
            }
            let bottom = uni(rng, 1.1, 1.5);
            (
                format!(
                    "wall shelf ({levels} level{})",
                    if levels > 1 { "s" } else { "" }
                ),
                Mount::Wall { bottom_m: bottom },
            )
        }
    }
}

/// A desk: writing desk on legs, pedestal desk, panel desk.
pub(super) fn desk(b: &mut Builder, rng: &mut ChaCha8Rng) -> (String, Mount) {
    let top = b.material("top", top_finish(rng));
    let body = b.material("body", case_finish(rng));
    let handles = b.material("handles", metal(rng));
    let w = uni(rng, 1.0, 1.6);
    let d = uni(rng, 0.5, 0.8);
    let h = uni(rng, 0.72, 0.76);
    let t = uni(rng, 0.02, 0.04);
    let (x0, x1, z0, z1) = (-w * 0.5, w * 0.5, -d * 0.5, d * 0.5);
    b.mesh("top", top)
        .add_box(Vec3::new(x0, h - t, z0), Vec3::new(x1, h, z1));
    let style = rng.random_range(0..3);
    let v = match style {
        0 => {
            let lw = uni(rng, 0.035, 0.05);
            let m = b.mesh("body", body);
            four_legs(m, x0, x1, z0, z1, lw, lw, h - t, chance(rng, 0.5));
            m.add_box_faces(
                Vec3::new(x0 + lw, h - t - 0.08, z0 + lw * 0.5),
                Vec3::new(x1 - lw, h - t, z0 + lw),
                BoxFaces::ALL.without(BoxFaces::TOP),
            );
            if chance(rng, 0.6) {
                drawer_grid(
                    b,
                    body,
                    handles,
                    [-w * 0.2, w * 0.2, h - t - 0.1, h - t - 0.01],
                    z1 - 0.04,
                    1,
                    1,
                    true,
                );
                b.mesh("body", body).add_box_faces(
                    Vec3::new(-w * 0.2, h - t - 0.1, z0 + 0.05),
                    Vec3::new(w * 0.2, h - t, z1 - 0.04),
                    BoxFaces::BOTTOM | BoxFaces::POS_X | BoxFaces::NEG_X,
                );
            }
            "writing desk"
        }
        1 => {
            let pw = uni(rng, 0.38, 0.45);
            let left = chance(rng, 0.5);
            let (pa, pb) = if left { (x0, x0 + pw) } else { (x1 - pw, x1) };
            let m = b.mesh("body", body);
            m.add_box(
                Vec3::new(pa, 0.0, z0 + 0.02),
                Vec3::new(pb, h - t, z1 - 0.02),
            );
            let (oa, ob) = if left {
                (x1 - 0.03, x1)
            } else {
                (x0, x0 + 0.03)
            };
            m.add_box(
                Vec3::new(oa, 0.0, z0 + 0.02),
                Vec3::new(ob, h - t, z1 - 0.02),
            );
            m.add_box_faces(
                Vec3::new(x0 + 0.03, h * 0.35, z0 + 0.02),
                Vec3::new(x1 - 0.03, h - t, z0 + 0.04),
                BoxFaces::ALL,
            );
            let rows = rng.random_range(2..5);
            drawer_grid(
                b,
                body,
                handles,
                [pa + 0.01, pb - 0.01, 0.03, h - t - 0.01],
                z1 - 0.02,
                rows,
                1,
                chance(rng, 0.6),
            );
            "pedestal desk"
        }
        _ => {
            let m = b.mesh("body", body);
            let pt = uni(rng, 0.02, 0.04);
            m.add_box(Vec3::new(x0, 0.0, z0), Vec3::new(x0 + pt, h - t, z1));
            m.add_box(Vec3::new(x1 - pt, 0.0, z0), Vec3::new(x1, h - t, z1));
            m.add_box(
                Vec3::new(x0 + pt, h * 0.3, z0 + 0.02),
                Vec3::new(x1 - pt, h - t, z0 + 0.02 + pt),
            );
            "panel desk"
        }
    };
    (v.to_string(), Mount::Floor)
}

/// A kitchen counter run: base cabinets, worktop, toe kick, maybe a sink and a hob.
#[expect(
    clippy::too_many_lines,
    reason = "one piece of furniture modelled part by part from one seeded RNG, whose draw order fixes the generated houses: split, the parts would pass a dozen shared dimensions around"
)]
pub(super) fn counter(b: &mut Builder, rng: &mut ChaCha8Rng) -> (String, Mount) {
    let fronts = b.material("fronts", case_finish(rng));
    let top = b.material("worktop", top_finish(rng));
    let handles = b.material("handles", metal(rng));
    let kick_mat = b.material("plinth", black_plastic(rng));
    let modules = rng.random_range(2..6);
    let mw: Vec<f32> = (0..modules)
        .map(|_| pick(rng, &[0.4, 0.45, 0.5, 0.6, 0.6, 0.8]))
        .collect();
    let l: f32 = mw.iter().sum::<f32>().clamp(1.2, 3.0);
    let scale = l / mw.iter().sum::<f32>();
    let d = uni(rng, 0.6, 0.65);
    let h = uni(rng, 0.88, 0.92);
    let t = uni(rng, 0.03, 0.04);
    let kick = uni(rng, 0.08, 0.12);
    let (x0, x1, z0, z1) = (-l * 0.5, l * 0.5, -d * 0.5, d * 0.5);
    let front_z = z1 - 0.04;
    b.mesh("worktop", top)
        .add_box(Vec3::new(x0, h - t, z0), Vec3::new(x1, h, z1));
    b.mesh("plinth", kick_mat).add_box_faces(
        Vec3::new(x0, 0.0, z0),
        Vec3::new(x1, kick, front_z - 0.05),
        BoxFaces::NO_BOTTOM,
    );
    b.mesh("fronts", fronts).add_box_faces(
        Vec3::new(x0, kick, z0),
        Vec3::new(x1, h - t, front_z),
        BoxFaces::ALL.without(BoxFaces::BOTTOM),
    );
    let bars = chance(rng, 0.7);
    let sink_at = chance(rng, 0.6).then(|| rng.random_range(0..modules));
    let hob_at = chance(rng, 0.4)
        .then(|| rng.random_range(0..modules))
        .filter(|&k| Some(k) != sink_at);
    let mut x = x0;
    for (k, w) in mw.iter().enumerate() {
        let w = w * scale;
        let rect = [x + 0.002, x + w - 0.002, kick + 0.003, h - t - 0.005];
        match rng.random_range(0..3) {
            0 => drawer_grid(b, fronts, handles, rect, front_z, 3, 1, bars),
            1 => {
                drawer_grid(
                    b,
                    fronts,
                    handles,
                    [rect[0], rect[1], rect[3] - 0.16, rect[3]],
                    front_z,
                    1,
                    1,
                    bars,
                );
                door_row(
                    b,
                    fronts,
                    handles,
                    [rect[0], rect[1], rect[2], rect[3] - 0.16],
                    front_z,
                    if w > 0.55 { 2 } else { 1 },
                    bars,
                );
            }
            _ => door_row(
                b,
                fronts,
                handles,
                rect,
                front_z,
                if w > 0.55 { 2 } else { 1 },
                bars,
            ),
        }
        if Some(k as u32) == sink_at {
            let sink = b.material(
                "sink",
                TextureSpec::Metal {
                    color: [196, 198, 200],
                    brush: 0.8,
                    tile_m: 0.3,
                    seed: rng.random(),
                },
            );
            let cx = x + w * 0.5;
            let (sw, sd) = ((w - 0.1).min(0.7), d * 0.6);
            let m = b.mesh("sink", sink);
            m.add_box_faces(
                Vec3::new(cx - sw * 0.5, h, -sd * 0.5),
                Vec3::new(cx + sw * 0.5, h + 0.003, sd * 0.5),
                BoxFaces::TOP,
            );
            let pts: Vec<Vec3> = [
                (0.0, -0.02),
                (0.22, -0.02),
                (0.3, 0.03),
                (0.3, 0.12),
                (0.24, 0.16),
            ]
            .iter()
            .map(|&(y, z)| Vec3::new(cx, h + y, -sd * 0.5 - 0.04 + z))
            .collect();
            m.add_tube(&pts, &[0.016, 0.014, 0.012, 0.011, 0.011], 6);
        }
        if Some(k as u32) == hob_at {
            let glass = b.material(
                "hob",
                TextureSpec::Screen {
                    image: None,
                    size_m: [w * 0.8, d * 0.7],
                    seed: rng.random(),
                },
            );
            let cx = x + w * 0.5;
            let m = b.mesh("hob", glass);
            let (hw, hd) = (w * 0.8, d * 0.7);
            // Decal UVs: metres from the back-left corner.
            let n = Vec3::Y;
            let y = h + 0.002;
            let base = m.positions.len() as u32;
            let (ax, az) = (cx - hw * 0.5, -hd * 0.5);
            m.push_vertex(Vec3::new(ax, y, az + hd), n, glam::Vec2::new(0.0, hd));
            m.push_vertex(Vec3::new(ax + hw, y, az + hd), n, glam::Vec2::new(hw, hd));
            m.push_vertex(Vec3::new(ax + hw, y, az), n, glam::Vec2::new(hw, 0.0));
            m.push_vertex(Vec3::new(ax, y, az), n, glam::Vec2::new(0.0, 0.0));
            m.push_triangle(base, base + 1, base + 2);
            m.push_triangle(base, base + 2, base + 3);
        }
        x += w;
    }
    let extras = match (sink_at.is_some(), hob_at.is_some()) {
        (true, true) => " with sink and hob",
        (true, false) => " with sink",
        (false, true) => " with hob",
        _ => "",
    };
    (
        format!("kitchen counter ({modules} units{extras})"),
        Mount::Floor,
    )
}
