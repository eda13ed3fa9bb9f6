//! Renders previews of generated furniture with a tiny software rasteriser (textured, Lambert
//! shaded, back faces culled) into PPM files:
//! `cargo run -p ieve-assets --release --example preview -- /tmp/ieve_preview [seeds]`.

use std::collections::HashMap;

use glam::{Mat4, Vec2, Vec3, Vec4Swizzles};
use ieve_assets::Texture;
use ieve_assets::furniture::{Furniture, FurnitureKind, generate};
use ieve_assets::texture::render;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn sample(t: &Texture, uv: Vec2) -> Vec3 {
    let x = ((uv.x.rem_euclid(1.0)) * t.width as f32) as usize % t.width as usize;
    let y = ((uv.y.rem_euclid(1.0)) * t.height as f32) as usize % t.height as usize;
    let i = (y * t.width as usize + x) * 4;
    Vec3::new(t.rgba[i] as f32, t.rgba[i + 1] as f32, t.rgba[i + 2] as f32) / 255.0
}

/// Right-handed view matrix looking from `eye` at `target`, +y up.
fn look_at(eye: Vec3, target: Vec3) -> Mat4 {
    let f = (target - eye).normalize();
    let s = f.cross(Vec3::Y).normalize();
    let u = s.cross(f);
    Mat4::from_cols(
        glam::Vec4::new(s.x, u.x, -f.x, 0.0),
        glam::Vec4::new(s.y, u.y, -f.y, 0.0),
        glam::Vec4::new(s.z, u.z, -f.z, 0.0),
        glam::Vec4::new(-s.dot(eye), -u.dot(eye), f.dot(eye), 1.0),
    )
}

/// Right-handed perspective projection (square aspect), depth to [0, 1].
fn perspective(fov_y: f32, near: f32, far: f32) -> Mat4 {
    let h = 1.0 / (0.5 * fov_y).tan();
    let r = far / (near - far);
    Mat4::from_cols(
        glam::Vec4::new(h, 0.0, 0.0, 0.0),
        glam::Vec4::new(0.0, h, 0.0, 0.0),
        glam::Vec4::new(0.0, 0.0, r, -1.0),
        glam::Vec4::new(0.0, 0.0, r * near, 0.0),
    )
}

fn draw(f: &Furniture, n: usize) -> Vec<u8> {
    let s = Vec3::from(f.size_m);
    let centre = Vec3::new(0.0, s.y * 0.5, 0.0);
    let radius = s.length() * 0.5;
    let eye = centre + Vec3::new(0.55, 0.45, 1.0).normalize() * radius * 2.8;
    let vp = perspective(0.7, 0.05, 100.0) * look_at(eye, centre);
    let light = Vec3::new(0.4, 0.8, 0.6).normalize();
    let mut zbuf = vec![f32::INFINITY; n * n];
    let mut img = vec![Vec3::splat(0.55); n * n];
    let mut cache: HashMap<usize, Texture> = HashMap::new();
    for p in &f.parts {
        let tex = cache.entry(p.material).or_insert_with(|| render(&f.materials[p.material].texture, 128));
        let m = &p.mesh;
        for t in m.indices.chunks_exact(3) {
            let mut sc = [Vec3::ZERO; 3];
            let mut inv_w = [0.0; 3];
            let mut skip = false;
            for k in 0..3 {
                let c = vp * Vec3::from(m.positions[t[k] as usize]).extend(1.0);
                if c.w <= 0.01 {
                    skip = true;
                    break;
                }
                let ndc = c.xyz() / c.w;
                sc[k] = Vec3::new((ndc.x * 0.5 + 0.5) * n as f32, (0.5 - ndc.y * 0.5) * n as f32, ndc.z);
                inv_w[k] = 1.0 / c.w;
            }
            if skip {
                continue;
            }
            let area = (sc[1].x - sc[0].x) * (sc[2].y - sc[0].y) - (sc[2].x - sc[0].x) * (sc[1].y - sc[0].y);
            // Pixel y points down, so a counter-clockwise front face has negative area here.
            if area >= 0.0 {
                continue;
            }
            let nrm = (0..3).map(|k| Vec3::from(m.normals[t[k] as usize])).sum::<Vec3>().normalize_or_zero();
            let shade = 0.35 + 0.65 * nrm.dot(light).max(0.0);
            let x0 = sc.iter().map(|v| v.x).fold(f32::MAX, f32::min).floor().max(0.0) as usize;
            let x1 = sc.iter().map(|v| v.x).fold(f32::MIN, f32::max).ceil().min(n as f32 - 1.0) as usize;
            let y0 = sc.iter().map(|v| v.y).fold(f32::MAX, f32::min).floor().max(0.0) as usize;
            let y1 = sc.iter().map(|v| v.y).fold(f32::MIN, f32::max).ceil().min(n as f32 - 1.0) as usize;
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                    let e = |a: Vec3, b: Vec3| (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x);
                    let w0 = e(sc[1], sc[2]) / area;
                    let w1 = e(sc[2], sc[0]) / area;
                    let w2 = e(sc[0], sc[1]) / area;
                    if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                        continue;
                    }
                    let z = w0 * sc[0].z + w1 * sc[1].z + w2 * sc[2].z;
                    let i = y * n + x;
                    if z >= zbuf[i] {
                        continue;
                    }
                    zbuf[i] = z;
                    let iw = w0 * inv_w[0] + w1 * inv_w[1] + w2 * inv_w[2];
                    let uv = (Vec2::from(m.uvs[t[0] as usize]) * w0 * inv_w[0]
                        + Vec2::from(m.uvs[t[1] as usize]) * w1 * inv_w[1]
                        + Vec2::from(m.uvs[t[2] as usize]) * w2 * inv_w[2])
                        / iw;
                    img[i] = sample(tex, uv) * shade;
                }
            }
        }
    }
    img.iter().flat_map(|c| {
        let c = (c.clamp(Vec3::ZERO, Vec3::ONE) * 255.0).round();
        [c.x as u8, c.y as u8, c.z as u8]
    }).collect()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let out = std::path::PathBuf::from(args.get(1).cloned().unwrap_or_else(|| "/tmp/ieve_preview".into()));
    let seeds: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(4);
    std::fs::create_dir_all(&out).expect("output dir");
    for kind in FurnitureKind::ALL {
        let mut rng = ChaCha8Rng::seed_from_u64(kind as u64 * 31 + 5);
        for k in 0..seeds {
            let f = generate(kind, &mut rng);
            let n = 256;
            let mut ppm = format!("P6\n{n} {n}\n255\n").into_bytes();
            ppm.extend(draw(&f, n));
            std::fs::write(out.join(format!("{}_{k}.ppm", kind.name())), ppm).expect("write");
            println!("{:?} {k}: {} — {} tris, size {:.2?}", kind, f.variant, f.triangle_count(), f.size_m);
        }
    }
}
