//! Toilets and bathroom sinks.

use glam::{Mat4, Vec3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::{
    Builder, Mount, bar_handle, case_finish, ceramic, chance, front_panel, metal, pick, uni,
};
use crate::Mesh;
use crate::mesh::{BoxFaces, Caps};
use crate::texture::{Family, TextureSpec, TileLayout};

/// The bowl profile (radius, height) of a toilet whose rim is at `rh` with rim radius `r`;
/// `pedestal` adds the foot down to the floor, otherwise the bowl's underside is rounded.
fn bowl_profile(r: f32, rh: f32, pedestal: bool, rng: &mut ChaCha8Rng) -> Vec<[f32; 2]> {
    let mut p = Vec::new();
    if pedestal {
        let foot = uni(rng, 0.1, 0.13);
        let waist = uni(rng, 0.085, 0.105);
        p.extend_from_slice(&[
            [foot, 0.0],
            [foot * 0.97, 0.04],
            [waist, 0.13],
            [r * 0.9, rh - 0.1],
        ]);
    } else {
        p.extend_from_slice(&[
            [0.0, 0.0],
            [0.09, 0.01],
            [r * 0.8, rh * 0.45],
            [r * 0.95, rh - 0.06],
        ]);
    }
    let water = rh - uni(rng, 0.17, 0.22);
    p.extend_from_slice(&[
        [r, rh - 0.02],
        [r, rh],
        [r, rh],
        [r - 0.035, rh],
        [r - 0.035, rh],
        [r - 0.045, rh - 0.04],
        [r * 0.55, water + 0.04],
        [0.055, water],
        [0.055, water],
        [0.0, water],
    ]);
    p
}

/// An elliptic ring (toilet seat) on `y`, inner radius `ri`, outer `ro`, thickness `t`.
fn seat_ring(m: &mut Mesh, c: Vec3, ri: f32, ro: f32, t: f32, zs: f32) {
    let profile = [
        [ri, 0.0],
        [ro, 0.0],
        [ro, 0.0],
        [ro, t],
        [ro, t],
        [ri, t],
        [ri, t],
        [ri, 0.0],
    ];
    m.add_lathe(c, &profile, 16, zs, true);
}

/// A toilet: close-coupled, one-piece, high-tank, wall-hung.
#[expect(
    clippy::too_many_lines,
    reason = "one piece of furniture modelled part by part from one seeded RNG, whose draw order fixes the generated houses: split, the parts would pass a dozen shared dimensions around"
)]
pub(super) fn toilet(b: &mut Builder, rng: &mut ChaCha8Rng) -> (String, Mount) {
    let china = b.material("ceramic", ceramic(rng));
    let seat_mat = match rng.random_range(0..5) {
        0 => b.material("seat", super::wood(rng)),
        1 => b.material("seat", super::black_plastic(rng)),
        _ => china,
    };
    let hw = b.material("metal", metal(rng));
    let variant = pick(
        rng,
        &[
            "close-coupled",
            "close-coupled",
            "one-piece",
            "wall-hung",
            "high-tank",
        ],
    );
    let wall_hung = variant == "wall-hung";
    let r = uni(rng, 0.165, 0.19);
    let zs = uni(rng, 1.25, 1.45);
    let rh = if wall_hung {
        uni(rng, 0.18, 0.24)
    } else {
        uni(rng, 0.37, 0.42)
    };
    let (tw, td) = (uni(rng, 0.34, 0.42), uni(rng, 0.14, 0.2));
    let z0 = 0.0; // wall / back plane
    let back_gap = if wall_hung { 0.0 } else { uni(rng, 0.0, 0.03) };
    let bz = match variant {
        "close-coupled" | "one-piece" => z0 + back_gap + td - 0.05 + r * zs,
        _ => z0 + uni(rng, 0.04, 0.08) + r * zs,
    };
    let profile = bowl_profile(r, rh, !wall_hung, rng);
    let m = b.mesh("bowl", china);
    m.add_lathe(Vec3::new(0.0, 0.0, bz), &profile, 16, zs, true);
    // Rear body joining the bowl to the tank / wall.
    let rear_y0 = if wall_hung { rh * 0.25 } else { 0.1 };
    m.add_box_faces(
        Vec3::new(-0.1, rear_y0, z0 + back_gap),
        Vec3::new(0.1, rh - 0.01, bz - r * zs * 0.6),
        BoxFaces::ALL.without(BoxFaces::BOTTOM),
    );
    // Seat and lid.
    let st = uni(rng, 0.018, 0.03);
    let sm = b.mesh("seat", seat_mat);
    seat_ring(sm, Vec3::new(0.0, rh, bz), r - 0.065, r + 0.006, st, zs);
    let lid_open = (wall_hung || variant == "high-tank") && chance(rng, 0.5);
    let lt = uni(rng, 0.012, 0.02);
    let mut lid = Mesh::new();
    lid.add_frustum(Vec3::ZERO, r + 0.006, r + 0.004, lt, 16, Caps::BOTH, zs);
    if lid_open {
        // Hinged at the back of the seat, standing up (nearly vertical).
        let hinge = Vec3::new(0.0, rh + st, bz - (r + 0.006) * zs);
        let xf = Mat4::from_translation(hinge)
            * Mat4::from_rotation_x(-1.45)
            * Mat4::from_translation(Vec3::new(0.0, 0.0, (r + 0.006) * zs));
        lid.transform(xf);
    } else {
        lid.translate(Vec3::new(0.0, rh + st, bz));
    }
    b.mesh("lid", seat_mat).append(&lid);
    let mount = match variant {
        "close-coupled" | "one-piece" => {
            let one = variant == "one-piece";
            let th = if one {
                uni(rng, 0.2, 0.3)
            } else {
                uni(rng, 0.3, 0.4)
            };
            let ty = rh - 0.02;
            let m = b.mesh("tank", china);
            let zt = z0 + back_gap;
            if one {
                m.add_frustum(
                    Vec3::new(0.0, ty - 0.1, zt + td * 0.5),
                    tw * 0.5,
                    tw * 0.47,
                    th + 0.1,
                    16,
                    Caps::TOP,
                    td / tw,
                );
            } else {
                m.add_box(
                    Vec3::new(-tw * 0.5, ty, zt),
                    Vec3::new(tw * 0.5, ty + th, zt + td),
                );
                m.add_box(
                    Vec3::new(-tw * 0.5 - 0.008, ty + th, zt - 0.005),
                    Vec3::new(tw * 0.5 + 0.008, ty + th + 0.02, zt + td + 0.008),
                );
            }
            let top = ty + th + if one { 0.0 } else { 0.02 };
            let hm = b.mesh("flush", hw);
            if chance(rng, 0.6) {
                hm.add_cylinder(
                    Vec3::new(0.0, top, zt + td * 0.5),
                    0.022,
                    0.008,
                    10,
                    Caps::TOP,
                );
            } else {
                hm.add_box(
                    Vec3::new(-tw * 0.5 + 0.02, ty + th - 0.06, zt + td),
                    Vec3::new(-tw * 0.5 + 0.1, ty + th - 0.045, zt + td + 0.02),
                );
            }
            Mount::Floor
        }
        "high-tank" => {
            let ty = uni(rng, 1.7, 1.95);
            let th = uni(rng, 0.2, 0.28);
            let m = b.mesh("tank", china);
            m.add_box(
                Vec3::new(-tw * 0.5, ty, z0),
                Vec3::new(tw * 0.5, ty + th, z0 + td),
            );
            let hm = b.mesh("flush", hw);
            hm.add_cylinder_between(
                Vec3::new(0.0, rh - 0.03, z0 + 0.05),
                Vec3::new(0.0, ty, z0 + 0.05),
                0.017,
                8,
                Caps::NONE,
            );
            hm.add_box(
                Vec3::new(tw * 0.5 - 0.03, ty - uni(rng, 0.4, 0.7), z0 + td - 0.01),
                Vec3::new(tw * 0.5 - 0.025, ty, z0 + td - 0.005),
            );
            Mount::Floor
        }
        _ => {
            // Wall-hung bowl with a flush plate on the wall above it.
            let m = b.mesh("flush", hw);
            let py = uni(rng, 0.55, 0.75);
            let (pw, ph) = (uni(rng, 0.2, 0.26), uni(rng, 0.14, 0.18));
            m.add_box_faces(
                Vec3::new(-pw * 0.5, py, z0),
                Vec3::new(pw * 0.5, py + ph, z0 + 0.008),
                BoxFaces::ALL.without(BoxFaces::BACK),
            );
            for sx in [-1.0, 1.0] {
                let cx = sx * pw * 0.22;
                m.add_box_faces(
                    Vec3::new(cx - pw * 0.2, py + 0.02, z0 + 0.008),
                    Vec3::new(cx + pw * 0.2, py + ph - 0.02, z0 + 0.014),
                    BoxFaces::ALL.without(BoxFaces::BACK),
                );
            }
            Mount::Wall {
                bottom_m: uni(rng, 0.22, 0.3),
            }
        }
    };
    let v = if lid_open {
        format!("{variant} (lid up)")
    } else {
        variant.to_string()
    };
    (v, mount)
}

/// A vessel or inset washbasin profile: outside up, rim, inside down to the drain.
fn basin_profile(r: f32, h: f32, base: f32) -> Vec<[f32; 2]> {
    vec![
        [base, 0.0],
        [r * 0.92, h * 0.7],
        [r, h],
        [r, h],
        [r - 0.012, h],
        [r - 0.012, h],
        [r - 0.02, h - 0.012],
        [r * 0.6, h * 0.25],
        [0.02, h * 0.12],
        [0.0, h * 0.12],
    ]
}

/// A faucet: a bent tube from `at` going up then over forward by `reach`.
fn faucet(m: &mut Mesh, at: Vec3, height: f32, reach: f32) {
    let pts = [
        at,
        at + Vec3::Y * height * 0.7,
        at + Vec3::new(0.0, height, reach * 0.3),
        at + Vec3::new(0.0, height * 0.95, reach),
        at + Vec3::new(0.0, height * 0.8, reach * 1.05),
    ];
    m.add_tube(&pts, &[0.016, 0.014, 0.012, 0.011, 0.011], 6);
    m.add_cylinder(at - Vec3::Y * 0.001, 0.025, 0.02, 8, Caps::TOP);
}

/// A bathroom sink: vanity with a vessel basin, pedestal sink, or wall-hung basin.
#[expect(
    clippy::too_many_lines,
    reason = "one piece of furniture modelled part by part from one seeded RNG, whose draw order fixes the generated houses: split, the parts would pass a dozen shared dimensions around"
)]
pub(super) fn sink(b: &mut Builder, rng: &mut ChaCha8Rng) -> (String, Mount) {
    let china = b.material("ceramic", ceramic(rng));
    let hw = b.material(
        "metal",
        TextureSpec::Metal {
            color: pick(rng, &[[200, 202, 206], [182, 152, 94], [44, 44, 46]]),
            brush: uni(rng, 0.2, 0.6),
            tile_m: 0.3,
            seed: rng.random(),
        },
    );
    match rng.random_range(0..3) {
        0 => {
            let body = b.material("cabinet", case_finish(rng));
            let top = b.material(
                "top",
                match rng.random_range(0..2) {
                    0 => TextureSpec::random(Family::Ceramic, rng),
                    _ => TextureSpec::Tiles {
                        color: pick(rng, &[[232, 230, 226], [60, 60, 64], [214, 206, 192]]),
                        color2: pick(rng, &[[210, 208, 204], [90, 90, 96], [190, 180, 164]]),
                        grout: [200, 200, 200],
                        grid: [1, 1],
                        layout: TileLayout::Grid,
                        grout_width: 0.0,
                        variation: 0.0,
                        speckle: 0.5,
                        marble: uni(rng, 0.3, 0.9),
                        tile_m: 0.8,
                        seed: rng.random(),
                    },
                },
            );
            let w = uni(rng, 0.6, 1.2);
            let d = uni(rng, 0.45, 0.55);
            let h = uni(rng, 0.78, 0.86);
            let plinth = uni(rng, 0.05, 0.12);
            let (x0, x1, z0, z1) = (-w * 0.5, w * 0.5, -d * 0.5, d * 0.5);
            let m = b.mesh("cabinet", body);
            m.add_box_faces(
                Vec3::new(x0 + 0.03, 0.0, z0),
                Vec3::new(x1 - 0.03, plinth, z1 - 0.05),
                BoxFaces::NO_BOTTOM,
            );
            m.add_box(Vec3::new(x0, plinth, z0), Vec3::new(x1, h - 0.03, z1));
            b.mesh("top", top).add_box(
                Vec3::new(x0 - 0.01, h - 0.03, z0),
                Vec3::new(x1 + 0.01, h, z1 + 0.015),
            );
            let doors = if w > 0.8 { 2 } else { 1 };
            let dw = w / doors as f32;
            for i in 0..doors {
                let xa = x0 + i as f32 * dw + 0.003;
                front_panel(
                    b.mesh("cabinet", body),
                    xa,
                    xa + dw - 0.006,
                    plinth + 0.005,
                    h - 0.04,
                    z1,
                    0.018,
                );
                let hx = if i % 2 == 0 && doors > 1 {
                    xa + dw - 0.04
                } else {
                    xa + 0.04
                };
                bar_handle(b.mesh("metal", hw), hx, h - 0.12, z1 + 0.018, 0.12, true);
            }
            let r = uni(rng, 0.16, 0.22);
            let bh = uni(rng, 0.11, 0.16);
            let bzs = uni(rng, 0.7, 1.0);
            let profile = basin_profile(r, bh, r * 0.5);
            b.mesh("basin", china)
                .add_lathe(Vec3::new(0.0, h, 0.03), &profile, 16, bzs, true);
            faucet(
                b.mesh("metal", hw),
                Vec3::new(0.0, h, 0.03 - r * bzs - 0.05),
                bh + 0.12,
                r * 0.6 + 0.05,
            );
            ("vanity with vessel basin".into(), Mount::Floor)
        }
        1 => {
            let ph = uni(rng, 0.62, 0.7);
            let profile = [
                [0.13, 0.0],
                [0.12, 0.03],
                [0.075, 0.1],
                [0.065, ph - 0.1],
                [0.095, ph],
            ];
            b.mesh("pedestal", china)
                .add_lathe(Vec3::ZERO, &profile, 12, 1.0, true);
            let r = uni(rng, 0.24, 0.3);
            let bh = uni(rng, 0.16, 0.2);
            let bzs = uni(rng, 0.7, 0.8);
            let by = ph - 0.02;
            b.mesh("basin", china).add_lathe(
                Vec3::new(0.0, by, 0.0),
                &basin_profile(r, bh, 0.1),
                16,
                bzs,
                true,
            );
            // Faucet deck at the back of the rim.
            let m = b.mesh("basin", china);
            m.add_box(
                Vec3::new(-0.12, by + bh - 0.04, -r * bzs),
                Vec3::new(0.12, by + bh + 0.005, -r * bzs + 0.09),
            );
            faucet(
                b.mesh("metal", hw),
                Vec3::new(0.0, by + bh + 0.005, -r * bzs + 0.045),
                0.12,
                0.1,
            );
            ("pedestal sink".into(), Mount::Floor)
        }
        _ => {
            let r = uni(rng, 0.22, 0.28);
            let bh = uni(rng, 0.15, 0.19);
            let bzs = uni(rng, 0.7, 0.8);
            let bz = r * bzs + 0.05;
            b.mesh("basin", china).add_lathe(
                Vec3::new(0.0, 0.0, bz),
                &basin_profile(r, bh, 0.08),
                16,
                bzs,
                true,
            );
            let m = b.mesh("basin", china);
            m.add_box(
                Vec3::new(-r * 0.8, bh * 0.3, 0.0),
                Vec3::new(r * 0.8, bh + 0.005, 0.1),
            );
            faucet(
                b.mesh("metal", hw),
                Vec3::new(0.0, bh + 0.005, 0.05),
                0.12,
                0.1,
            );
            (
                "wall-hung basin".into(),
                Mount::Wall {
                    bottom_m: uni(rng, 0.62, 0.72),
                },
            )
        }
    }
}
