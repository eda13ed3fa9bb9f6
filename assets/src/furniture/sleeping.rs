//! Beds, nightstands and wardrobes.

use glam::{Mat4, Quat, Vec3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::{
    Builder, Mount, bar_handle, case_finish, chance, front_panel, knob, leg_box, leg_round, linen,
    metal, pick, planked_wood, uni, upholstery,
};
use crate::Mesh;
use crate::mesh::BoxFaces;

/// A bed: single / double / queen / king, several headboards, mattress, duvet, pillows.
#[expect(
    clippy::too_many_lines,
    reason = "one piece of furniture modelled part by part from one seeded RNG, whose draw order fixes the generated houses: split, the parts would pass a dozen shared dimensions around"
)]
pub(super) fn bed(b: &mut Builder, rng: &mut ChaCha8Rng) -> (String, Mount) {
    let (size, w, l) = match rng.random_range(0..10) {
        0..=2 => ("single", uni(rng, 0.9, 1.0), uni(rng, 1.9, 2.0)),
        3..=5 => ("double", uni(rng, 1.4, 1.5), uni(rng, 2.0, 2.1)),
        6..=8 => ("queen", uni(rng, 1.5, 1.65), uni(rng, 2.0, 2.1)),
        _ => ("king", uni(rng, 1.7, 1.8), uni(rng, 2.0, 2.1)),
    };
    let frame_spec = match rng.random_range(0..3) {
        0 => upholstery(rng),
        1 => planked_wood(rng),
        _ => case_finish(rng),
    };
    let frame = b.material("frame", frame_spec);
    let ticking = pick(rng, &[[238, 238, 234], [230, 228, 220], [220, 224, 228]]);
    let mattress = b.material("mattress", super::fabric_in(rng, ticking));
    let duvet = b.material("duvet", linen(rng));
    let pillow_mat = if chance(rng, 0.5) {
        duvet
    } else {
        b.material("pillows", linen(rng))
    };
    let plinth = chance(rng, 0.3);
    let mt = uni(rng, 0.18, 0.28);
    let mat_top = uni(rng, 0.42, 0.62);
    let frame_top = mat_top - mt;
    let leg_h = if plinth {
        0.0
    } else {
        uni(rng, 0.06, 0.2).min(frame_top - 0.08)
    };
    let (x0, x1) = (-w * 0.5, w * 0.5);
    let (z0, z1) = (-l * 0.5, l * 0.5);
    let ov = uni(rng, 0.0, 0.04); // frame overhang around the mattress
    // Frame.
    let m = b.mesh("frame", frame);
    m.add_box(
        Vec3::new(x0 - ov, leg_h, z0),
        Vec3::new(x1 + ov, frame_top, z1 + ov),
    );
    if leg_h > 0.0 {
        let lw = uni(rng, 0.04, 0.07);
        let round = chance(rng, 0.4);
        let mut spots = vec![
            (x0 - ov + lw, z0 + lw),
            (x1 + ov - lw, z0 + lw),
            (x0 - ov + lw, z1 + ov - lw),
            (x1 + ov - lw, z1 + ov - lw),
        ];
        if w > 1.3 {
            spots.push((0.0, z0 + lw));
            spots.push((0.0, z1 + ov - lw));
        }
        for (x, z) in spots {
            if round {
                leg_round(m, x, z, lw * 0.35, lw * 0.5, leg_h);
            } else {
                leg_box(m, x, z, lw, leg_h);
            }
        }
    }
    // Headboard.
    let hb_h = uni(rng, 0.9, 1.35);
    let hb_t = uni(rng, 0.04, 0.1);
    let hz0 = z0 - hb_t;
    let hx0 = x0 - ov - 0.02;
    let hx1 = x1 + ov + 0.02;
    let style = rng.random_range(0..5);
    let head = match style {
        0 => {
            m.add_box(Vec3::new(hx0, 0.0, hz0), Vec3::new(hx1, hb_h, z0));
            "panel headboard"
        }
        1 => {
            let up = b.material("headboard", upholstery(rng));
            let m = b.mesh("headboard", up);
            m.add_box(
                Vec3::new(hx0, frame_top - 0.05, hz0),
                Vec3::new(hx1, hb_h, z0 + 0.02),
            );
            // Vertical channels.
            let k = rng.random_range(3..8);
            for i in 0..k {
                let x = hx0 + (hx1 - hx0) * (i as f32 + 0.5) / k as f32;
                let cw = (hx1 - hx0) / k as f32 * 0.42;
                m.add_box_faces(
                    Vec3::new(x - cw, frame_top + 0.02, z0 + 0.02),
                    Vec3::new(x + cw, hb_h - 0.04, z0 + 0.045),
                    BoxFaces::ALL.without(BoxFaces::BACK),
                );
            }
            let m = b.mesh("frame", frame);
            for x in [hx0, hx1 - 0.05] {
                leg_box(m, x + 0.025, hz0 + 0.025, 0.05, frame_top);
            }
            "upholstered headboard"
        }
        2 => {
            let pw = uni(rng, 0.05, 0.08);
            for x in [hx0 + pw * 0.5, hx1 - pw * 0.5] {
                m.add_box(
                    Vec3::new(x - pw * 0.5, 0.0, hz0),
                    Vec3::new(x + pw * 0.5, hb_h, z0),
                );
            }
            m.add_box(
                Vec3::new(hx0 + pw, hb_h - 0.1, hz0),
                Vec3::new(hx1 - pw, hb_h - 0.02, z0),
            );
            m.add_box(
                Vec3::new(hx0 + pw, mat_top - 0.05, hz0),
                Vec3::new(hx1 - pw, mat_top + 0.02, z0),
            );
            let k = rng.random_range(5..11);
            let inner = hx1 - hx0 - 2.0 * pw;
            let sw = inner / k as f32 * uni(rng, 0.3, 0.6);
            for i in 0..k {
                let x = hx0 + pw + inner * (i as f32 + 0.5) / k as f32;
                m.add_box(
                    Vec3::new(x - sw * 0.5, mat_top + 0.02, hz0 + hb_t * 0.25),
                    Vec3::new(x + sw * 0.5, hb_h - 0.1, z0 - hb_t * 0.25),
                );
            }
            "slatted headboard"
        }
        3 => {
            // Arched: stepped boxes following an arch.
            let k = 7;
            let rise = uni(rng, 0.1, 0.25);
            for i in 0..k {
                let t = (i as f32 + 0.5) / k as f32;
                let xa = hx0 + (hx1 - hx0) * i as f32 / k as f32;
                let xb = hx0 + (hx1 - hx0) * (i + 1) as f32 / k as f32;
                let y = hb_h - rise + rise * (1.0 - (2.0 * t - 1.0).powi(2)).sqrt();
                m.add_box(Vec3::new(xa, 0.0, hz0), Vec3::new(xb, y, z0));
            }
            "arched headboard"
        }
        _ => {
            m.add_box(
                Vec3::new(hx0, leg_h, hz0),
                Vec3::new(hx1, mat_top + 0.1, z0),
            );
            "low headboard"
        }
    };
    let foot = chance(rng, 0.3);
    if foot {
        let m = b.mesh("frame", frame);
        let fh = mat_top + uni(rng, -0.1, 0.1);
        m.add_box(
            Vec3::new(x0 - ov, 0.0, z1 + ov),
            Vec3::new(x1 + ov, fh, z1 + ov + hb_t * 0.8),
        );
    }
    // Mattress.
    b.mesh("mattress", mattress).add_box_faces(
        Vec3::new(x0 + 0.01, frame_top, z0 + 0.01),
        Vec3::new(x1 - 0.01, mat_top, z1 - 0.01),
        BoxFaces::NO_BOTTOM,
    );
    // Duvet with drapes over the sides and the foot (none at the foot with a footboard).
    let dt = uni(rng, 0.03, 0.06);
    let dz0 = z0 + uni(rng, 0.35, 0.55);
    let drop = uni(rng, 0.12, 0.28).min(mat_top - 0.05);
    let dm = b.mesh("duvet", duvet);
    let (dx0, dx1) = (x0 - 0.03, x1 + 0.03);
    let dz1 = if foot { z1 - 0.01 } else { z1 + 0.03 };
    dm.add_box(
        Vec3::new(dx0, mat_top, dz0),
        Vec3::new(dx1, mat_top + dt, dz1),
    );
    for (a, c) in [(dx0, x0 - 0.005), (x1 + 0.005, dx1)] {
        dm.add_box(
            Vec3::new(a, mat_top - drop, dz0),
            Vec3::new(c, mat_top, dz1),
        );
    }
    if !foot {
        dm.add_box(
            Vec3::new(dx0, mat_top - drop, z1 + 0.005),
            Vec3::new(dx1, mat_top, dz1),
        );
    }
    // Folded-back top edge.
    dm.add_box(
        Vec3::new(dx0 + 0.01, mat_top + dt, dz0),
        Vec3::new(dx1 - 0.01, mat_top + dt + 0.025, dz0 + uni(rng, 0.15, 0.3)),
    );
    // Throw across the foot.
    if chance(rng, 0.35) {
        let tm = b.material("throw", upholstery(rng));
        let m = b.mesh("throw", tm);
        let tl = uni(rng, 0.3, 0.5);
        let tz = z1 - tl - uni(rng, 0.05, 0.2);
        m.add_box(
            Vec3::new(dx0 - 0.01, mat_top + dt, tz),
            Vec3::new(dx1 + 0.01, mat_top + dt + 0.012, tz + tl),
        );
        m.add_box(
            Vec3::new(dx0 - 0.02, mat_top - drop * 0.8, tz),
            Vec3::new(dx0 - 0.005, mat_top + dt + 0.012, tz + tl),
        );
        m.add_box(
            Vec3::new(dx1 + 0.005, mat_top - drop * 0.8, tz),
            Vec3::new(dx1 + 0.02, mat_top + dt + 0.012, tz + tl),
        );
    }
    // Pillows.
    let n = if size == "single" {
        1
    } else if size == "king" && chance(rng, 0.5) {
        3
    } else {
        2
    };
    let pm = b.mesh("pillows", pillow_mat);
    let pw = ((w - 0.1) / n as f32).min(uni(rng, 0.6, 0.75));
    for i in 0..n {
        let x = x0 + w * (i as f32 + 0.5) / n as f32;
        let c = Vec3::new(x, mat_top + 0.07, z0 + 0.22);
        let mut p = Mesh::new();
        p.add_ellipsoid(
            Vec3::ZERO,
            Vec3::new(pw * 0.48, 0.075, uni(rng, 0.18, 0.22)),
            8,
            4,
        );
        let rot = Quat::from_rotation_x(uni(rng, 0.1, 0.35))
            * Quat::from_rotation_y(uni(rng, -0.08, 0.08));
        p.transform(Mat4::from_rotation_translation(rot, c));
        pm.append(&p);
    }
    (format!("{size} bed ({head})"), Mount::Floor)
}

/// A small bedside cabinet.
pub(super) fn nightstand(b: &mut Builder, rng: &mut ChaCha8Rng) -> (String, Mount) {
    let body = b.material("body", case_finish(rng));
    let fronts = if chance(rng, 0.3) {
        b.material("fronts", case_finish(rng))
    } else {
        body
    };
    let hw = b.material("handles", metal(rng));
    let w = uni(rng, 0.4, 0.55);
    let d = uni(rng, 0.35, 0.45);
    let h = uni(rng, 0.45, 0.65);
    let legs = chance(rng, 0.5);
    let leg_h = if legs { uni(rng, 0.1, 0.2) } else { 0.03 };
    let (x0, x1, z0, z1) = (-w * 0.5, w * 0.5, -d * 0.5, d * 0.5);
    let m = b.mesh("body", body);
    m.add_box(Vec3::new(x0, leg_h, z0), Vec3::new(x1, h - 0.02, z1));
    m.add_box(
        Vec3::new(x0 - 0.01, h - 0.02, z0),
        Vec3::new(x1 + 0.01, h, z1 + 0.015),
    );
    if legs {
        let lw = uni(rng, 0.025, 0.04);
        for (x, z) in [
            (x0 + lw, z0 + lw),
            (x1 - lw, z0 + lw),
            (x0 + lw, z1 - lw),
            (x1 - lw, z1 - lw),
        ] {
            leg_round(m, x, z, lw * 0.3, lw * 0.5, leg_h);
        }
    } else {
        m.add_box_faces(
            Vec3::new(x0 + 0.02, 0.0, z0 + 0.02),
            Vec3::new(x1 - 0.02, leg_h, z1 - 0.02),
            BoxFaces::NO_BOTTOM,
        );
    }
    let drawers = rng.random_range(1..4);
    let open_shelf = drawers < 3 && chance(rng, 0.35);
    let y_top = h - 0.03;
    let y_bot = leg_h + 0.01;
    let rows = drawers + open_shelf as u32;
    let rh = (y_top - y_bot) / rows as f32;
    let bars = chance(rng, 0.5);
    for i in 0..drawers {
        let ya = y_top - (i + 1) as f32 * rh + 0.003;
        let yb = y_top - i as f32 * rh - 0.003;
        front_panel(
            b.mesh("fronts", fronts),
            x0 + 0.01,
            x1 - 0.01,
            ya,
            yb,
            z1,
            0.015,
        );
        let hm = b.mesh("handles", hw);
        if bars {
            bar_handle(hm, 0.0, (ya + yb) * 0.5, z1 + 0.015, w * 0.4, false);
        } else {
            knob(hm, 0.0, (ya + yb) * 0.5, z1 + 0.015);
        }
    }
    let v = if open_shelf {
        // The open shelf: a recessed back panel in the lowest row.
        let ya = y_bot;
        let yb = y_bot + rh - 0.005;
        b.mesh("body", body).add_box_faces(
            Vec3::new(x0 + 0.015, ya, z1 - 0.02),
            Vec3::new(x1 - 0.015, yb, z1 + 0.002),
            BoxFaces::FRONT,
        );
        format!(
            "nightstand ({drawers} drawer{} + shelf)",
            if drawers > 1 { "s" } else { "" }
        )
    } else {
        format!(
            "nightstand ({drawers} drawer{})",
            if drawers > 1 { "s" } else { "" }
        )
    };
    (v, Mount::Floor)
}

/// A tall wardrobe with 2–4 doors, optional drawers.
pub(super) fn wardrobe(b: &mut Builder, rng: &mut ChaCha8Rng) -> (String, Mount) {
    let body = b.material("body", case_finish(rng));
    let fronts = if chance(rng, 0.35) {
        b.material("doors", case_finish(rng))
    } else {
        body
    };
    let hw = b.material("handles", metal(rng));
    let w = uni(rng, 0.8, 2.0);
    let d = uni(rng, 0.55, 0.65);
    let h = uni(rng, 1.8, 2.2);
    let plinth = uni(rng, 0.05, 0.1);
    let (x0, x1, z0, z1) = (-w * 0.5, w * 0.5, -d * 0.5, d * 0.5);
    let m = b.mesh("body", body);
    m.add_box_faces(
        Vec3::new(x0 + 0.02, 0.0, z0 + 0.02),
        Vec3::new(x1 - 0.02, plinth, z1 - 0.03),
        BoxFaces::NO_BOTTOM,
    );
    m.add_box(Vec3::new(x0, plinth, z0), Vec3::new(x1, h - 0.04, z1));
    m.add_box(
        Vec3::new(x0 - 0.015, h - 0.04, z0),
        Vec3::new(x1 + 0.015, h, z1 + 0.02),
    );
    let doors = ((w / 0.5).round() as u32).clamp(2, 4);
    let drawers = chance(rng, 0.35);
    let door_bot = if drawers {
        plinth + 0.45
    } else {
        plinth + 0.01
    };
    let dw = w / doors as f32;
    for i in 0..doors {
        let xa = x0 + i as f32 * dw + 0.002;
        let xb = xa + dw - 0.004;
        front_panel(
            b.mesh("doors", fronts),
            xa,
            xb,
            door_bot,
            h - 0.05,
            z1,
            0.02,
        );
        let hx = if i % 2 == 0 { xb - 0.04 } else { xa + 0.04 };
        bar_handle(
            b.mesh("handles", hw),
            hx,
            h * 0.5 + 0.1,
            z1 + 0.02,
            uni(rng, 0.15, 0.4),
            true,
        );
    }
    if drawers {
        for j in 0..2 {
            let ya = plinth + 0.01 + j as f32 * 0.22;
            front_panel(
                b.mesh("doors", fronts),
                x0 + 0.005,
                x1 - 0.005,
                ya,
                ya + 0.21,
                z1,
                0.02,
            );
            bar_handle(b.mesh("handles", hw), 0.0, ya + 0.15, z1 + 0.02, 0.2, false);
        }
    }
    (
        format!(
            "{doors}-door wardrobe{}",
            if drawers { " with drawers" } else { "" }
        ),
        Mount::Floor,
    )
}
