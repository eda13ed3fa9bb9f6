//! Chairs, couches and stools.

use std::f32::consts::{PI, TAU};

use glam::{Mat4, Quat, Vec3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::{
    Builder, Mount, black_plastic, case_finish, chance, leg_box, leg_round, metal, pick, uni,
    upholstery, wood,
};
use crate::Mesh;
use crate::mesh::{BoxFaces, Caps};

/// A transform that tilts by `angle` about the x axis through `pivot` (positive = top leans
/// towards -z, i.e. backwards).
fn lean(pivot: Vec3, angle: f32) -> Mat4 {
    Mat4::from_translation(pivot) * Mat4::from_rotation_x(-angle)
}

#[derive(Clone, Copy, PartialEq)]
enum LegStyle {
    Square,
    Round,
    Splayed,
}

/// A chair: dining / side chair with or without arms, office chair, armchair.
pub(super) fn chair(b: &mut Builder, rng: &mut ChaCha8Rng) -> (String, Mount) {
    let v = match rng.random_range(0..10) {
        0..=3 => dining_chair(b, rng, false),
        4 | 5 => dining_chair(b, rng, true),
        6 | 7 => office_chair(b, rng),
        _ => armchair(b, rng),
    };
    (v, Mount::Floor)
}

#[expect(
    clippy::too_many_lines,
    reason = "one piece of furniture modelled part by part from one seeded RNG, whose draw order fixes the generated houses: split, the parts would pass a dozen shared dimensions around"
)]
fn dining_chair(b: &mut Builder, rng: &mut ChaCha8Rng, arms: bool) -> String {
    let frame = b.material("frame", case_finish(rng));
    let padded = chance(rng, 0.55);
    let pad_mat = if padded {
        Some(b.material("upholstery", upholstery(rng)))
    } else {
        None
    };
    let w = uni(rng, 0.40, 0.50) + if arms { 0.06 } else { 0.0 };
    let d = uni(rng, 0.42, 0.52);
    let seat_h = uni(rng, 0.43, 0.47);
    let pad_t = if padded { uni(rng, 0.025, 0.05) } else { 0.0 };
    let board_t = uni(rng, 0.02, 0.04);
    let board_top = seat_h - pad_t;
    let legs = pick(rng, &[LegStyle::Square, LegStyle::Round, LegStyle::Splayed]);
    let lw = uni(rng, 0.03, 0.045);
    let inset = uni(rng, 0.0, 0.02);
    let (hx, hz) = (w * 0.5 - lw * 0.5 - inset, d * 0.5 - lw * 0.5 - inset);
    let leg_top = board_top - board_t;
    let back_h = uni(rng, 0.36, 0.5);
    let tilt = uni(rng, 0.08, 0.2);
    let m = b.mesh("frame", frame);
    // Legs. Rear legs run on as back posts unless splayed.
    for (sx, sz) in [(-1.0, 1.0), (1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)] {
        let (x, z) = (sx * hx, sz * hz);
        match legs {
            LegStyle::Square => leg_box(m, x, z, lw, leg_top),
            LegStyle::Round => leg_round(m, x, z, lw * 0.36, lw * 0.5, leg_top),
            LegStyle::Splayed => {
                let foot = Vec3::new(x + sx * 0.03, 0.0, z + sz * 0.03);
                m.add_beam(foot, Vec3::new(x, leg_top, z), lw, lw, BoxFaces::ALL);
            }
        }
    }
    // Apron rails under the seat.
    let apron = uni(rng, 0.05, 0.08);
    let ay = leg_top - apron;
    m.add_box_faces(
        Vec3::new(-hx, ay, hz - lw * 0.3),
        Vec3::new(hx, leg_top, hz + lw * 0.3),
        BoxFaces::NO_BOTTOM.without(BoxFaces::TOP),
    );
    m.add_box_faces(
        Vec3::new(-hx, ay, -hz - lw * 0.3),
        Vec3::new(hx, leg_top, -hz + lw * 0.3),
        BoxFaces::NO_BOTTOM.without(BoxFaces::TOP),
    );
    for sx in [-1.0, 1.0] {
        m.add_box_faces(
            Vec3::new(sx * hx - lw * 0.3, ay, -hz),
            Vec3::new(sx * hx + lw * 0.3, leg_top, hz),
            BoxFaces::NO_BOTTOM.without(BoxFaces::TOP),
        );
    }
    // Side stretchers.
    if chance(rng, 0.4) {
        let sy = uni(rng, 0.12, 0.2);
        for sx in [-1.0, 1.0] {
            m.add_box(
                Vec3::new(sx * hx - 0.01, sy - 0.01, -hz),
                Vec3::new(sx * hx + 0.01, sy + 0.01, hz),
            );
        }
    }
    // Seat board, and a pad on it.
    b.mesh("seat", frame).add_box(
        Vec3::new(-w * 0.5, leg_top, -d * 0.5),
        Vec3::new(w * 0.5, board_top, d * 0.5),
    );
    if let Some(pm) = pad_mat {
        b.mesh("seat", pm).add_box_faces(
            Vec3::new(-w * 0.5 + 0.01, board_top, -d * 0.5 + 0.02),
            Vec3::new(w * 0.5 - 0.01, seat_h, d * 0.5 - 0.01),
            BoxFaces::NO_BOTTOM,
        );
    }
    // Back: posts leaning back from the rear legs, then a style between them.
    let pivot = Vec3::new(0.0, leg_top, -hz);
    let xf = lean(pivot, tilt);
    let post_w = lw * 0.9;
    let top = back_h + pad_t + board_t;
    let m = b.mesh("back", frame);
    for sx in [-1.0, 1.0] {
        m.add_box_xf(
            Vec3::new(sx * hx - post_w * 0.5, 0.0, -post_w * 0.5),
            Vec3::new(sx * hx + post_w * 0.5, top, post_w * 0.5),
            BoxFaces::ALL,
            xf,
        );
    }
    let inner = hx - post_w * 0.5;
    let rail_h = uni(rng, 0.05, 0.1);
    m.add_box_xf(
        Vec3::new(-inner, top - rail_h, -0.012),
        Vec3::new(inner, top - 0.005, 0.012),
        BoxFaces::ALL,
        xf,
    );
    let low = board_t + pad_t + uni(rng, 0.08, 0.14);
    let style = rng.random_range(0..4);
    let back_name = match style {
        0 => {
            let k = rng.random_range(3..6);
            let sw = (2.0 * inner / k as f32) * uni(rng, 0.25, 0.5);
            for i in 0..k {
                let x = -inner + (i as f32 + 0.5) * 2.0 * inner / k as f32;
                m.add_box_xf(
                    Vec3::new(x - sw * 0.5, low, -0.008),
                    Vec3::new(x + sw * 0.5, top - rail_h, 0.008),
                    BoxFaces::ALL,
                    xf,
                );
            }
            "slat back"
        }
        1 => {
            let k = rng.random_range(1..4);
            for i in 0..k {
                let y = low + (top - rail_h - low) * (i as f32 + 0.3) / k as f32;
                m.add_box_xf(
                    Vec3::new(-inner, y, -0.01),
                    Vec3::new(inner, y + rail_h * 0.7, 0.01),
                    BoxFaces::ALL,
                    xf,
                );
            }
            "ladder back"
        }
        2 => {
            let k = rng.random_range(4..8);
            for i in 0..k {
                let x = -inner + (i as f32 + 0.5) * 2.0 * inner / k as f32;
                let mut s = Mesh::new();
                s.add_cylinder(
                    Vec3::new(x, low, 0.0),
                    0.008,
                    top - rail_h - low,
                    6,
                    Caps::NONE,
                );
                s.transform(xf);
                m.append(&s);
            }
            "spindle back"
        }
        _ => {
            let panel = pad_mat.unwrap_or(frame);
            let pm = b.mesh("back", panel);
            pm.add_box_xf(
                Vec3::new(-inner, low, -0.015),
                Vec3::new(inner, top - rail_h, 0.02),
                BoxFaces::ALL,
                xf,
            );
            "panel back"
        }
    };
    if arms {
        let arm_y = board_top + uni(rng, 0.19, 0.25);
        let m = b.mesh("arms", frame);
        for sx in [-1.0, 1.0] {
            let x = sx * hx;
            let back_z = -hz - (arm_y - leg_top) * tilt.tan();
            m.add_box(
                Vec3::new(x - 0.025, arm_y, back_z),
                Vec3::new(x + 0.025, arm_y + 0.025, hz + 0.03),
            );
            m.add_beam(
                Vec3::new(x, board_top, hz - 0.02),
                Vec3::new(x, arm_y, hz - 0.01),
                0.03,
                0.03,
                BoxFaces::ALL,
            );
        }
        format!("dining armchair ({back_name})")
    } else {
        format!("dining chair ({back_name})")
    }
}

#[expect(
    clippy::too_many_lines,
    reason = "one piece of furniture modelled part by part from one seeded RNG, whose draw order fixes the generated houses: split, the parts would pass a dozen shared dimensions around"
)]
fn office_chair(b: &mut Builder, rng: &mut ChaCha8Rng) -> String {
    let seat_mat = b.material("upholstery", upholstery(rng));
    let base_mat = if chance(rng, 0.6) {
        b.material("base", black_plastic(rng))
    } else {
        b.material("base", metal(rng))
    };
    let seat_h = uni(rng, 0.44, 0.48);
    let seat_t = uni(rng, 0.06, 0.09);
    let (sw, sd) = (uni(rng, 0.46, 0.52), uni(rng, 0.44, 0.5));
    let arm_r = uni(rng, 0.29, 0.34);
    let hub_y = 0.1;
    let m = b.mesh("base", base_mat);
    let spin = uni(rng, 0.0, TAU);
    for k in 0..5 {
        let a = spin + k as f32 * TAU / 5.0;
        let dir = Vec3::new(a.sin(), 0.0, a.cos());
        let tip = dir * arm_r + Vec3::Y * 0.075;
        m.add_beam(Vec3::Y * hub_y, tip, 0.035, 0.035, BoxFaces::ALL);
        // Caster: a fork and a small wheel.
        m.add_box(
            tip + Vec3::new(-0.012, -0.03, -0.012),
            tip + Vec3::new(0.012, 0.0, 0.012),
        );
        let side = Vec3::new(dir.z, 0.0, -dir.x) * 0.012;
        let wc = tip + Vec3::new(0.0, -0.05, 0.0) + dir * 0.015;
        m.add_cylinder_between(wc - side, wc + side, 0.025, 6, Caps::BOTH);
    }
    let lift_top = seat_h - seat_t - 0.05;
    m.add_frustum(
        Vec3::Y * (hub_y - 0.03),
        0.04,
        0.032,
        0.16,
        8,
        Caps::TOP,
        1.0,
    );
    m.add_cylinder(Vec3::Y * hub_y, 0.022, lift_top - hub_y, 8, Caps::NONE);
    m.add_box(
        Vec3::new(-0.1, lift_top, -0.12),
        Vec3::new(0.1, lift_top + 0.05, 0.1),
    );
    let sm = b.mesh("seat", seat_mat);
    sm.add_box(
        Vec3::new(-sw * 0.5, seat_h - seat_t, -sd * 0.5),
        Vec3::new(sw * 0.5, seat_h, sd * 0.5),
    );
    // Back on a spine.
    let tall = chance(rng, 0.35);
    let back_h = if tall {
        uni(rng, 0.55, 0.66)
    } else {
        uni(rng, 0.4, 0.55)
    };
    let bw = sw * uni(rng, 0.85, 0.98);
    let tilt = uni(rng, 0.12, 0.28);
    let gap = uni(rng, 0.04, 0.08);
    let pivot = Vec3::new(0.0, seat_h + gap, -sd * 0.5 - 0.02);
    let xf = lean(pivot, tilt);
    b.mesh("back", seat_mat).add_box_xf(
        Vec3::new(-bw * 0.5, 0.0, -0.06),
        Vec3::new(bw * 0.5, back_h, 0.0),
        BoxFaces::ALL,
        xf,
    );
    if tall && back_h < 0.6 {
        b.mesh("back", seat_mat).add_box_xf(
            Vec3::new(-bw * 0.3, back_h + 0.02, -0.06),
            Vec3::new(bw * 0.3, back_h + 0.14, -0.005),
            BoxFaces::ALL,
            xf,
        );
    }
    let m = b.mesh("base", base_mat);
    m.add_beam(
        Vec3::new(0.0, lift_top + 0.03, -0.08),
        pivot + Vec3::new(0.0, 0.12, -0.07),
        0.05,
        0.02,
        BoxFaces::ALL,
    );
    let arms = chance(rng, 0.7);
    if arms {
        let ay = seat_h + uni(rng, 0.18, 0.25);
        for sx in [-1.0, 1.0] {
            let x = sx * (sw * 0.5 + 0.02);
            m.add_beam(
                Vec3::new(sx * (sw * 0.5 - 0.04), seat_h - seat_t, -0.05),
                Vec3::new(x, ay, -0.04),
                0.03,
                0.02,
                BoxFaces::ALL,
            );
            m.add_box(
                Vec3::new(x - 0.04, ay, -0.17),
                Vec3::new(x + 0.04, ay + 0.03, 0.1),
            );
        }
    }
    match (tall, arms) {
        (true, _) => "executive office chair".into(),
        (false, true) => "office chair".into(),
        (false, false) => "armless task chair".into(),
    }
}

#[expect(
    clippy::too_many_lines,
    reason = "one piece of furniture modelled part by part from one seeded RNG, whose draw order fixes the generated houses: split, the parts would pass a dozen shared dimensions around"
)]
fn armchair(b: &mut Builder, rng: &mut ChaCha8Rng) -> String {
    let up = b.material("upholstery", upholstery(rng));
    let leg_mat = b.material(
        "legs",
        if chance(rng, 0.75) {
            wood(rng)
        } else {
            metal(rng)
        },
    );
    let w = uni(rng, 0.72, 0.95);
    let d = uni(rng, 0.75, 0.95);
    let seat_h = uni(rng, 0.42, 0.46);
    let leg_h = if chance(rng, 0.25) {
        0.0
    } else {
        uni(rng, 0.06, 0.16)
    };
    let cushion_t = uni(rng, 0.09, 0.14);
    let arm_w = uni(rng, 0.1, 0.18);
    let arm_h = seat_h + uni(rng, 0.16, 0.25);
    let back_h = uni(rng, 0.78, 1.02);
    let back_t = uni(rng, 0.14, 0.22);
    let wing = chance(rng, 0.3);
    let arm_style = pick(rng, &["track arms", "rolled arms", "slim arms"]);
    let arm_w = if arm_style == "slim arms" {
        arm_w * 0.5
    } else {
        arm_w
    };
    let m = b.mesh("frame", up);
    let (x0, x1) = (-w * 0.5, w * 0.5);
    let (z0, z1) = (-d * 0.5, d * 0.5);
    let base_top = seat_h - cushion_t;
    m.add_box(
        Vec3::new(x0 + arm_w, leg_h, z0 + back_t * 0.5),
        Vec3::new(x1 - arm_w, base_top, z1),
    );
    for (ax0, ax1) in [(x0, x0 + arm_w), (x1 - arm_w, x1)] {
        m.add_box(
            Vec3::new(ax0, leg_h, z0 + back_t * 0.3),
            Vec3::new(ax1, arm_h, z1),
        );
        if arm_style == "rolled arms" {
            let r = arm_w * 0.62;
            let cx = (ax0 + ax1) * 0.5 + if ax0 < 0.0 { -r * 0.25 } else { r * 0.25 };
            let y = arm_h - r * 0.35;
            m.add_cylinder_between(
                Vec3::new(cx, y, z0 + back_t * 0.3),
                Vec3::new(cx, y, z1 + 0.01),
                r,
                10,
                Caps::BOTH,
            );
        }
    }
    // Back, leaning about its rear bottom edge (so nothing dips below the legs).
    let xf = lean(Vec3::new(0.0, leg_h, z0), uni(rng, 0.1, 0.22));
    m.add_box_xf(
        Vec3::new(x0 + arm_w * 0.3, 0.0, 0.0),
        Vec3::new(x1 - arm_w * 0.3, back_h - leg_h, back_t),
        BoxFaces::ALL,
        xf,
    );
    if wing {
        for sx in [-1.0, 1.0] {
            let xa = if sx < 0.0 { x0 } else { x1 - arm_w * 0.7 };
            m.add_box_xf(
                Vec3::new(xa, arm_h - leg_h - 0.05, back_t),
                Vec3::new(xa + arm_w * 0.7, back_h - leg_h - 0.05, back_t + 0.2),
                BoxFaces::ALL,
                xf,
            );
        }
    }
    b.mesh("seat", up).add_box_faces(
        Vec3::new(x0 + arm_w + 0.005, base_top, z0 + back_t + 0.05),
        Vec3::new(x1 - arm_w - 0.005, seat_h, z1 - 0.005),
        BoxFaces::NO_BOTTOM,
    );
    if chance(rng, 0.4) {
        let pipe = piping_material(b, rng);
        piping(
            b.mesh("piping", pipe),
            Vec3::new(x0 + arm_w + 0.005, seat_h, z1 - 0.005),
            Vec3::new(x1 - arm_w - 0.005, seat_h, z1 - 0.005),
        );
    }
    if chance(rng, 0.25) && arm_style == "track arms" {
        let left = chance(rng, 0.5);
        let (ax0, ax1) = if left {
            (x0, x0 + arm_w)
        } else {
            (x1 - arm_w, x1)
        };
        let outer = (arm_h - leg_h - 0.05).min(0.3);
        let hang = if left { [outer, 0.1] } else { [0.1, outer] };
        throw_over_arm(b, rng, [ax0, ax1], arm_h, [z0 + back_t, z1], hang);
    }
    let cm = b.mesh("cushions", up);
    if chance(rng, 0.5) {
        // A loose back cushion.
        let bx = lean(
            Vec3::new(0.0, seat_h, z0 + back_t + 0.04),
            uni(rng, 0.15, 0.3),
        );
        cm.add_box_xf(
            Vec3::new(x0 + arm_w + 0.01, 0.0, 0.0),
            Vec3::new(
                x1 - arm_w - 0.01,
                (back_h - seat_h) * 0.8,
                uni(rng, 0.08, 0.14),
            ),
            BoxFaces::ALL,
            bx,
        );
    }
    if leg_h > 0.0 {
        let lm = b.mesh("legs", leg_mat);
        let lw = uni(rng, 0.03, 0.05);
        for (x, z) in [
            (x0 + 0.05, z0 + 0.05),
            (x1 - 0.05, z0 + 0.05),
            (x0 + 0.05, z1 - 0.05),
            (x1 - 0.05, z1 - 0.05),
        ] {
            if chance(rng, 0.5) {
                leg_box(lm, x, z, lw, leg_h);
            } else {
                leg_round(lm, x, z, lw * 0.3, lw * 0.5, leg_h);
            }
        }
    }
    if wing {
        format!("wingback armchair ({arm_style})")
    } else {
        format!("armchair ({arm_style})")
    }
}

/// A couch: 2–4 seats, optional chaise, several arm styles, separate cushions.
#[expect(
    clippy::too_many_lines,
    reason = "one piece of furniture modelled part by part from one seeded RNG, whose draw order fixes the generated houses: split, the parts would pass a dozen shared dimensions around"
)]
pub(super) fn couch(b: &mut Builder, rng: &mut ChaCha8Rng) -> (String, Mount) {
    let up = b.material("upholstery", upholstery(rng));
    let cushion_mat = if chance(rng, 0.25) {
        b.material("cushions", upholstery(rng))
    } else {
        up
    };
    let pillow_mat = b.material("pillows", upholstery(rng));
    let leg_mat = b.material(
        "legs",
        if chance(rng, 0.7) {
            wood(rng)
        } else {
            metal(rng)
        },
    );
    let seats: u32 = pick(rng, &[2, 2, 3, 3, 3, 4]);
    let arm_style = pick(rng, &["track", "rolled", "slim", "armless", "track"]);
    let arm_w = match arm_style {
        "track" => uni(rng, 0.12, 0.2),
        "rolled" => uni(rng, 0.14, 0.22),
        "slim" => uni(rng, 0.05, 0.09),
        _ => 0.0,
    };
    let mut seat_w = uni(rng, 0.55, 0.7);
    let total = seats as f32 * seat_w + 2.0 * arm_w;
    let total = total.clamp(1.4, 2.8);
    seat_w = (total - 2.0 * arm_w) / seats as f32;
    let d = uni(rng, 0.85, 1.0);
    let seat_h = uni(rng, 0.4, 0.46);
    let back_h = uni(rng, 0.75, 0.95);
    let arm_h = seat_h + uni(rng, 0.14, 0.24);
    let back_t = uni(rng, 0.15, 0.22);
    let plinth = chance(rng, 0.2);
    let leg_h = if plinth { 0.0 } else { uni(rng, 0.05, 0.16) };
    let cushion_t = uni(rng, 0.1, 0.15);
    let chaise = seats >= 3 && chance(rng, 0.3);
    let chaise_left = chance(rng, 0.5);
    let chaise_d = uni(rng, 1.45, 1.7);
    let (x0, x1) = (-total * 0.5, total * 0.5);
    let (z0, z1) = (-d * 0.5, d * 0.5);
    let inner0 = x0 + arm_w;
    let inner1 = x1 - arm_w;
    let base_top = seat_h - cushion_t;
    // Arms (none on the chaise side).
    let has_arm = |left: bool| arm_w > 0.0 && !(chaise && left == chaise_left);
    let m = b.mesh("frame", up);
    m.add_box(
        Vec3::new(inner0, leg_h, z0 + back_t * 0.5),
        Vec3::new(inner1, base_top, z1),
    );
    for left in [true, false] {
        if !has_arm(left) {
            continue;
        }
        let (ax0, ax1) = if left { (x0, inner0) } else { (inner1, x1) };
        m.add_box(Vec3::new(ax0, leg_h, z0), Vec3::new(ax1, arm_h, z1));
        if arm_style == "rolled" {
            let r = arm_w * 0.6;
            let cx = (ax0 + ax1) * 0.5 + if left { -r * 0.2 } else { r * 0.2 };
            let y = arm_h - r * 0.3;
            m.add_cylinder_between(
                Vec3::new(cx, y, z0),
                Vec3::new(cx, y, z1 + 0.01),
                r,
                10,
                Caps::BOTH,
            );
        }
    }
    // Arm-less ends get the frame extended to the outer edge.
    for left in [true, false] {
        if arm_w > 0.0 && !has_arm(left) {
            let (ax0, ax1) = if left { (x0, inner0) } else { (inner1, x1) };
            m.add_box(
                Vec3::new(ax0, leg_h, z0 + back_t * 0.5),
                Vec3::new(ax1, base_top, z1),
            );
        }
    }
    // Back frame.
    m.add_box(
        Vec3::new(x0, leg_h, z0),
        Vec3::new(x1, back_h - 0.05, z0 + back_t),
    );
    // Chaise extension of the frame.
    let (cx0, cx1) = if chaise_left {
        (x0, inner0 + seat_w)
    } else {
        (inner1 - seat_w, x1)
    };
    let chaise_z1 = z0 + chaise_d;
    if chaise {
        m.add_box(
            Vec3::new(cx0, leg_h, z1),
            Vec3::new(cx1, base_top, chaise_z1),
        );
    }
    // Seat and back cushions.
    let gap = 0.008;
    let cm = b.mesh("cushions", cushion_mat);
    let tilt = uni(rng, 0.12, 0.25);
    let bc_t = uni(rng, 0.14, 0.2);
    for i in 0..seats {
        let mut sx0 = inner0 + i as f32 * seat_w + gap;
        let mut sx1 = sx0 + seat_w - 2.0 * gap;
        let is_chaise = chaise && ((chaise_left && i == 0) || (!chaise_left && i == seats - 1));
        if is_chaise {
            if chaise_left {
                sx0 = x0 + gap;
            } else {
                sx1 = x1 - gap;
            }
        }
        let front = if is_chaise { chaise_z1 - gap } else { z1 - gap };
        cm.add_box_faces(
            Vec3::new(sx0, base_top, z0 + back_t + bc_t * 0.6),
            Vec3::new(sx1, seat_h, front),
            BoxFaces::NO_BOTTOM,
        );
        let xf = lean(Vec3::new(0.0, seat_h, z0 + back_t + 0.01), tilt);
        cm.add_box_xf(
            Vec3::new(sx0, 0.0, 0.0),
            Vec3::new(sx1, back_h - seat_h - 0.02, bc_t),
            BoxFaces::ALL,
            xf,
        );
    }
    // Piping along the seat cushions' front edges (some couches).
    if chance(rng, 0.4) {
        let pipe = piping_material(b, rng);
        let pm = b.mesh("piping", pipe);
        for i in 0..seats {
            let sx0 = inner0 + i as f32 * seat_w + gap;
            let sx1 = sx0 + seat_w - 2.0 * gap;
            piping(
                pm,
                Vec3::new(sx0, seat_h, z1 - gap),
                Vec3::new(sx1, seat_h, z1 - gap),
            );
        }
    }
    // A throw over one arm (some couches).
    let arm_side = pick(rng, &[true, false]);
    // (Not over a rolled arm: the roll stands above and beside the arm's box.)
    if chance(rng, 0.35) && has_arm(arm_side) && arm_style != "rolled" {
        let (ax0, ax1) = if arm_side { (x0, inner0) } else { (inner1, x1) };
        let outer = arm_h - leg_h - 0.05;
        let hang = if arm_side {
            [outer.min(0.35), 0.12]
        } else {
            [0.12, outer.min(0.35)]
        };
        throw_over_arm(b, rng, [ax0, ax1], arm_h, [z0 + back_t, z1], hang);
    }
    // Throw pillows near the arms.
    let pillows = rng.random_range(0..4);
    let pm = b.mesh("pillows", pillow_mat);
    for k in 0..pillows {
        let left = k % 2 == 0;
        let ps = uni(rng, 0.36, 0.46);
        let x = if left {
            inner0 + ps * 0.5 + 0.03 + (k / 2) as f32 * 0.25
        } else {
            inner1 - ps * 0.5 - 0.03
        };
        let c = Vec3::new(x, seat_h + ps * 0.45, z0 + back_t + bc_t + 0.06);
        let mut p = Mesh::new();
        p.add_ellipsoid(Vec3::ZERO, Vec3::new(ps * 0.5, ps * 0.48, 0.065), 8, 4);
        let rot =
            Quat::from_rotation_x(-uni(rng, 0.2, 0.4)) * Quat::from_rotation_z(uni(rng, -0.3, 0.3));
        p.transform(Mat4::from_rotation_translation(rot, c));
        pm.append(&p);
    }
    // Legs.
    if leg_h > 0.0 {
        let lm = b.mesh("legs", leg_mat);
        let lw = uni(rng, 0.03, 0.05);
        let round = chance(rng, 0.5);
        let mut spots = vec![
            (x0 + 0.06, z0 + 0.06),
            (x1 - 0.06, z0 + 0.06),
            (x0 + 0.06, z1 - 0.06),
            (x1 - 0.06, z1 - 0.06),
        ];
        if total > 2.0 {
            spots.push((0.0, z0 + 0.06));
            spots.push((0.0, z1 - 0.06));
        }
        if chaise {
            let front_x = if chaise_left { x0 + 0.06 } else { x1 - 0.06 };
            let in_x = if chaise_left { cx1 - 0.06 } else { cx0 + 0.06 };
            spots.push((front_x, chaise_z1 - 0.06));
            spots.push((in_x, chaise_z1 - 0.06));
        }
        for (x, z) in spots {
            if round {
                leg_round(lm, x, z, lw * 0.32, lw * 0.5, leg_h);
            } else {
                leg_box(lm, x, z, lw, leg_h);
            }
        }
    }
    let name = if seats == 2 && total < 1.6 {
        "loveseat".to_string()
    } else {
        format!("{seats}-seat")
    };
    let arms = if arm_w > 0.0 {
        format!("{arm_style} arms")
    } else {
        "armless".into()
    };
    let variant = if chaise {
        format!(
            "{name} with chaise ({}, {arms})",
            if chaise_left { "left" } else { "right" }
        )
    } else {
        format!("{name} ({arms})")
    };
    (variant, Mount::Floor)
}

/// A bar stool or a low stool.
pub(super) fn stool(b: &mut Builder, rng: &mut ChaCha8Rng) -> (String, Mount) {
    let frame = b.material(
        "frame",
        if chance(rng, 0.6) {
            wood(rng)
        } else {
            metal(rng)
        },
    );
    let seat_mat = if chance(rng, 0.4) {
        b.material("seat", upholstery(rng))
    } else {
        frame
    };
    let bar = chance(rng, 0.6);
    let seat_h = if bar {
        uni(rng, 0.62, 0.8)
    } else {
        uni(rng, 0.42, 0.48)
    };
    let round = chance(rng, 0.6);
    let r = uni(rng, 0.15, 0.2);
    let t = uni(rng, 0.03, 0.06);
    let sm = b.mesh("seat", seat_mat);
    if round {
        sm.add_cylinder(Vec3::new(0.0, seat_h - t, 0.0), r, t, 14, Caps::BOTH);
    } else {
        sm.add_box(Vec3::new(-r, seat_h - t, -r), Vec3::new(r, seat_h, r));
    }
    let legs = if chance(rng, 0.3) { 3 } else { 4 };
    let foot_r = r + uni(rng, 0.02, 0.07);
    let top_r = r * 0.65;
    let lw = uni(rng, 0.025, 0.04);
    let m = b.mesh("frame", frame);
    let phase = if legs == 4 { PI / 4.0 } else { 0.0 };
    let mut feet = Vec::new();
    for k in 0..legs {
        let a = phase + k as f32 * TAU / legs as f32;
        let dir = Vec3::new(a.sin(), 0.0, a.cos());
        let foot = dir * foot_r;
        let top = dir * top_r + Vec3::Y * (seat_h - t);
        m.add_beam(foot, top, lw, lw, BoxFaces::ALL);
        feet.push((foot, top));
    }
    if bar {
        let ring_y = uni(rng, 0.22, 0.32);
        let k = ring_y / (seat_h - t);
        for i in 0..legs {
            let (fa, ta) = feet[i];
            let (fb, tb) = feet[(i + 1) % legs];
            let a = fa.lerp(ta, k);
            let bb = fb.lerp(tb, k);
            m.add_beam(a, bb, 0.018, 0.018, BoxFaces::ALL);
        }
    }
    let shape = if round { "round" } else { "square" };
    let v = if bar {
        format!("bar stool ({shape}, {legs} legs)")
    } else {
        format!("low stool ({shape}, {legs} legs)")
    };
    (v, Mount::Floor)
}

/// Piping: a thin cord along a cushion's edge from `a` to `b`, in a contrasting fabric.
fn piping(m: &mut Mesh, a: Vec3, b: Vec3) {
    m.add_cylinder_between(a, b, 0.008, 6, Caps::NONE);
}

/// A piping material: a weave in one of a few piping colours (near black, cream, red, navy,
/// ochre, green), which mostly contrast with the upholstery.
fn piping_material(b: &mut Builder, rng: &mut ChaCha8Rng) -> usize {
    let base = pick(
        rng,
        &[
            [40, 38, 36],
            [236, 232, 222],
            [120, 30, 36],
            [30, 50, 90],
            [176, 140, 70],
            [70, 90, 60],
        ],
    );
    b.material("piping", super::fabric_in(rng, base))
}

/// A throw folded over the arm whose top spans `[ax0, ax1]` (at height `arm_h`, from `z_back`
/// to `z_front`): a blanket lying on the arm and hanging down both its sides.
fn throw_over_arm(
    b: &mut Builder,
    rng: &mut ChaCha8Rng,
    [ax0, ax1]: [f32; 2],
    arm_h: f32,
    [z_back, z_front]: [f32; 2],
    hang: [f32; 2],
) {
    let tm = b.material("throw", throw_fabric(rng));
    let m = b.mesh("throw", tm);
    let len = uni(rng, 0.3, 0.5).min(z_front - z_back - 0.04);
    let zc = uni(
        rng,
        z_back + len * 0.5 + 0.02,
        (z_front - len * 0.5 - 0.02).max(z_back + len * 0.5 + 0.03),
    );
    let (za, zb) = (zc - len * 0.5, zc + len * 0.5);
    let t = 0.012;
    m.add_box(
        Vec3::new(ax0 - t, arm_h, za),
        Vec3::new(ax1 + t, arm_h + t, zb),
    );
    m.add_box(
        Vec3::new(ax0 - t, arm_h - hang[0], za),
        Vec3::new(ax0 - 0.002, arm_h, zb),
    );
    m.add_box(
        Vec3::new(ax1 + 0.002, arm_h - hang[1], za),
        Vec3::new(ax1 + t, arm_h, zb),
    );
}

/// A throw's fabric: a check or a print more often than upholstery is.
fn throw_fabric(rng: &mut ChaCha8Rng) -> crate::texture::TextureSpec {
    use crate::texture::Family;
    if chance(rng, 0.5) {
        crate::texture::TextureSpec::random(Family::Print, rng)
    } else {
        crate::texture::TextureSpec::random(Family::Fabric, rng)
    }
}
