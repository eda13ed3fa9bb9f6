//! A top-down floor-plan picture of an annotated scene: rooms by type, walls, doorways,
//! furniture footprints (goal instances in their category colour, labelled with their names).

use glam::{Vec2, Vec3};
use image::{Rgb, RgbImage};

use crate::annotation::{Annotation, Category, RoomType};

/// Pixels per metre.
const PX_PER_M: f32 = 50.0;
const MARGIN_PX: u32 = 24;

fn room_color(t: RoomType) -> [u8; 3] {
    match t {
        RoomType::Bedroom => [222, 232, 250],
        RoomType::Bathroom => [214, 244, 244],
        RoomType::LivingRoom => [250, 238, 214],
        RoomType::Kitchen => [240, 250, 214],
        RoomType::Hall => [236, 236, 236],
        RoomType::Office => [244, 224, 244],
        RoomType::Other => [230, 230, 230],
    }
}

struct Canvas {
    img: RgbImage,
    origin: Vec2,
}

impl Canvas {
    fn to_px(&self, p: Vec2) -> Vec2 {
        (p - self.origin) * PX_PER_M + Vec2::splat(MARGIN_PX as f32)
    }

    /// Fills a convex polygon given in metres (x, z).
    fn fill(&mut self, poly: &[Vec2], color: [u8; 3]) {
        let pts: Vec<Vec2> = poly.iter().map(|&p| self.to_px(p)).collect();
        let (lo, hi) = pts.iter().fold((Vec2::MAX, Vec2::MIN), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
        let (w, h) = (self.img.width() as i32, self.img.height() as i32);
        for y in (lo.y.floor() as i32).max(0)..(hi.y.ceil() as i32).min(h) {
            for x in (lo.x.floor() as i32).max(0)..(hi.x.ceil() as i32).min(w) {
                let c = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let n = pts.len();
                let sides: Vec<f32> = (0..n)
                    .map(|i| (pts[(i + 1) % n] - pts[i]).perp_dot(c - pts[i]))
                    .collect();
                if sides.iter().all(|&s| s >= 0.0) || sides.iter().all(|&s| s <= 0.0) {
                    self.img.put_pixel(x as u32, y as u32, Rgb(color));
                }
            }
        }
    }

    /// A thick segment in metres.
    fn line(&mut self, a: Vec2, b: Vec2, width_m: f32, color: [u8; 3]) {
        let d = (b - a).normalize_or_zero().perp() * (width_m * 0.5);
        self.fill(&[a - d, b - d, b + d, a + d], color);
    }

    /// Text at a pixel position (8×8 glyphs, scaled).
    fn text(&mut self, at_px: Vec2, s: &str, scale: u32, color: [u8; 3]) {
        draw_text(
            &mut self.img,
            (at_px.x as i32, at_px.y as i32),
            s,
            scale,
            color,
        );
    }

    fn label(&mut self, center_m: Vec2, s: &str, scale: u32, color: [u8; 3]) {
        let c = self.to_px(center_m);
        let half = Vec2::new(s.len() as f32 * 4.0 * scale as f32, 4.0 * scale as f32);
        self.text(c - half, s, scale, color);
    }
}

/// Draws `s` into `img` with its top left at `at_px` (8×8 glyphs scaled by `scale`; characters
/// outside the basic font are blank), clipped to the image.
pub fn draw_text(img: &mut RgbImage, at_px: (i32, i32), s: &str, scale: u32, color: [u8; 3]) {
    use font8x8::UnicodeFonts;
    let (w, h) = (img.width() as i32, img.height() as i32);
    let (mut x0, y0) = at_px;
    for ch in s.chars() {
        let glyph = font8x8::BASIC_FONTS.get(ch).unwrap_or([0; 8]);
        for (gy, row) in glyph.iter().enumerate() {
            for gx in 0..8 {
                if row & (1 << gx) == 0 {
                    continue;
                }
                for sy in 0..scale as i32 {
                    for sx in 0..scale as i32 {
                        let x = x0 + gx * scale as i32 + sx;
                        let y = y0 + gy as i32 * scale as i32 + sy;
                        if x >= 0 && y >= 0 && x < w && y < h {
                            img.put_pixel(x as u32, y as u32, Rgb(color));
                        }
                    }
                }
            }
        }
        x0 += 8 * scale as i32;
    }
}

/// Draws the floor plan of an annotated scene (rooms need polygons; foreign scenes without rooms
/// show only their instances).
#[expect(
    clippy::too_many_lines,
    reason = "one image drawn layer by layer (rugs first, then rooms and instances)"
)]
pub fn floor_plan(a: &Annotation) -> RgbImage {
    let mut lo = Vec2::splat(f32::MAX);
    let mut hi = Vec2::splat(f32::MIN);
    for r in &a.rooms {
        for p in &r.polygon {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
    }
    for i in &a.instances {
        for c in i.obb.corners() {
            lo = lo.min(Vec2::new(c.x, c.z));
            hi = hi.max(Vec2::new(c.x, c.z));
        }
    }
    if lo.x > hi.x {
        lo = Vec2::ZERO;
        hi = Vec2::ONE;
    }
    let size = ((hi - lo) * PX_PER_M).ceil();
    let legend_px = 20 * (Category::ALL.len() as u32 + 1);
    let w = size.x as u32 + 2 * MARGIN_PX;
    let h = size.y as u32 + 2 * MARGIN_PX + legend_px;
    let mut cv = Canvas {
        img: RgbImage::from_pixel(w.max(260), h, Rgb([255, 255, 255])),
        origin: lo,
    };
    let wall_m = a.doorways.first().map(|d| d.thickness_m).unwrap_or(0.12);
    for r in &a.rooms {
        cv.fill(&r.polygon, room_color(r.room_type));
    }
    for r in &a.rooms {
        let n = r.polygon.len();
        for i in 0..n {
            let (p, q) = (r.polygon[i], r.polygon[(i + 1) % n]);
            let out = (q - p).normalize_or_zero().perp() * (wall_m * 0.5);
            cv.line(p - out, q - out, wall_m, [60, 60, 60]);
        }
    }
    for d in &a.doorways {
        let along = Vec3::Y.cross(d.normal);
        let c = Vec2::new(d.center.x, d.center.z);
        let half = Vec2::new(along.x, along.z) * (d.width_m * 0.5);
        cv.line(c - half, c + half, wall_m * 1.6, [255, 255, 255]);
    }
    let footprint = |i: &crate::annotation::Instance| -> Vec<Vec2> {
        // Bottom face corners in order around the box.
        let c = i.obb.corners();
        [c[0], c[1], c[5], c[4]]
            .iter()
            .map(|p| Vec2::new(p.x, p.z))
            .collect()
    };
    let mut clutter: Vec<_> = a
        .instances
        .iter()
        .filter(|i| i.category.is_none())
        .collect();
    // Rugs first so the furniture on them stays visible.
    clutter.sort_by_key(|i| i.class != "rug");
    for i in clutter {
        let color = if i.class == "rug" {
            [205, 195, 180]
        } else {
            [165, 165, 165]
        };
        cv.fill(&footprint(i), color);
    }
    for i in a.instances.iter().filter(|i| i.category.is_some()) {
        if let Some(cat) = i.category {
            cv.fill(&footprint(i), cat.color());
        }
    }
    for r in &a.rooms {
        let c = r.polygon.iter().copied().sum::<Vec2>() / r.polygon.len() as f32;
        cv.label(
            c + Vec2::new(0.0, -0.35),
            r.room_type.name(),
            1,
            [90, 90, 90],
        );
    }
    for i in a.instances.iter().filter(|i| i.category.is_some()) {
        let c = Vec2::new(i.obb.center.x, i.obb.center.z);
        cv.label(c, &i.name, 1, [0, 0, 0]);
    }
    let y0 = h - legend_px + 6;
    cv.text(
        Vec2::new(MARGIN_PX as f32, y0 as f32),
        &format!("{}  (1 m = {} px)", a.scene, PX_PER_M),
        1,
        [0, 0, 0],
    );
    for (k, cat) in Category::ALL.iter().enumerate() {
        let y = (y0 + 20 * (k as u32 + 1)) as f32;
        let count = a
            .instances
            .iter()
            .filter(|i| i.category == Some(*cat))
            .count();
        for dy in 0..12 {
            for dx in 0..12 {
                cv.img
                    .put_pixel(MARGIN_PX + dx, y as u32 + dy - 2, Rgb(cat.color()));
            }
        }
        cv.text(
            Vec2::new(MARGIN_PX as f32 + 18.0, y),
            &format!("{cat} x{count}"),
            1,
            [0, 0, 0],
        );
    }
    cv.img
}
