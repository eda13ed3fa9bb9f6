#![expect(
    clippy::disallowed_methods,
    reason = "tests: JSON typed here or written by our own code, not a user's file"
)]

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::*;

/// Luma image (0..255) of a texture.
pub(crate) fn luma(t: &Texture) -> Vec<f32> {
    t.rgba
        .chunks_exact(4)
        .map(|p| 0.299 * p[0] as f32 + 0.587 * p[1] as f32 + 0.114 * p[2] as f32)
        .collect()
}

/// Mean absolute difference between horizontally and vertically adjacent pixels (interior).
pub(crate) fn gradient_energy(t: &Texture) -> f32 {
    let (w, h) = (t.width as usize, t.height as usize);
    let l = luma(t);
    let mut sum = 0.0;
    for y in 0..h - 1 {
        for x in 0..w - 1 {
            let i = y * w + x;
            sum += (l[i + 1] - l[i]).abs() + (l[i + w] - l[i]).abs();
        }
    }
    sum / ((w - 1) * (h - 1)) as f32
}

/// Whether the texture wraps without a visible seam: the mean absolute difference between the
/// last and the first column (row) must not exceed the largest value of the same measure over
/// neighbouring interior columns (rows), with some slack (the border is one sample against a
/// few interior tile boundaries). (A plain mean comparison would
/// flag structures aligned with the repeat, such as threads or grout lines on the border.)
/// Returns `(seam, limit)` for the worse direction.
pub(crate) fn seam_check(t: &Texture) -> (f32, f32) {
    let (w, h) = (t.width as usize, t.height as usize);
    let l = luma(t);
    let col_diff = |a: usize, b: usize| {
        (0..h)
            .map(|y| (l[y * w + a] - l[y * w + b]).abs())
            .sum::<f32>()
            / h as f32
    };
    let row_diff = |a: usize, b: usize| {
        (0..w)
            .map(|x| (l[a * w + x] - l[b * w + x]).abs())
            .sum::<f32>()
            / w as f32
    };
    let cols = (1..w).map(|x| col_diff(x - 1, x)).fold(0.0, f32::max);
    let rows = (1..h).map(|y| row_diff(y - 1, y)).fold(0.0, f32::max);
    let (sc, sr) = (col_diff(w - 1, 0), row_diff(h - 1, 0));
    let (lc, lr) = (cols * 1.3 + 2.0, rows * 1.3 + 2.0);
    if sc - lc > sr - lr {
        (sc, lc)
    } else {
        (sr, lr)
    }
}

/// Number of corner-like keypoints: local maxima (5×5) of the Shi–Tomasi response (smaller
/// eigenvalue of the 5×5 structure tensor) above `thresh` — a cheap proxy for how many
/// repeatable features a detector such as DISK would find.
pub(crate) fn corner_count(t: &Texture) -> usize {
    let (w, h) = (t.width as usize, t.height as usize);
    let l = luma(t);
    let mut gx = vec![0.0f32; w * h];
    let mut gy = vec![0.0f32; w * h];
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let i = y * w + x;
            gx[i] = (l[i + 1] - l[i - 1]) * 0.5;
            gy[i] = (l[i + w] - l[i - w]) * 0.5;
        }
    }
    let mut resp = vec![0.0f32; w * h];
    for y in 3..h - 3 {
        for x in 3..w - 3 {
            let (mut a, mut b, mut c) = (0.0, 0.0, 0.0);
            for dy in -2i32..=2 {
                for dx in -2i32..=2 {
                    let j = (y as i32 + dy) as usize * w + (x as i32 + dx) as usize;
                    a += gx[j] * gx[j];
                    b += gx[j] * gy[j];
                    c += gy[j] * gy[j];
                }
            }
            let (a, b, c) = (a / 25.0, b / 25.0, c / 25.0);
            let tr = a + c;
            let det = a * c - b * b;
            resp[y * w + x] = tr * 0.5 - ((tr * tr * 0.25 - det).max(0.0)).sqrt();
        }
    }
    // Contrast-relative threshold (like OpenCV's quality level), with an absolute floor.
    let max = resp.iter().cloned().fold(0.0f32, f32::max);
    let thresh = (0.03 * max).clamp(3.0, 20.0);
    let mut count = 0;
    for y in 5..h - 5 {
        for x in 5..w - 5 {
            let r = resp[y * w + x];
            if r < thresh {
                continue;
            }
            let mut is_max = true;
            'n: for dy in -2i32..=2 {
                for dx in -2i32..=2 {
                    if (dx, dy) != (0, 0) {
                        let j = (y as i32 + dy) as usize * w + (x as i32 + dx) as usize;
                        if resp[j] > r || (resp[j] == r && (dy, dx) < (0, 0)) {
                            is_max = false;
                            break 'n;
                        }
                    }
                }
            }
            count += is_max as usize;
        }
    }
    count
}

fn samples(family: Family, n: usize) -> Vec<TextureSpec> {
    let mut rng = ChaCha8Rng::seed_from_u64(1000 + family as u64);
    (0..n)
        .map(|_| TextureSpec::random(family, &mut rng))
        .collect()
}

#[test]
fn every_family_renders_the_requested_size_deterministically() {
    for family in Family::ALL {
        for spec in samples(family, 3) {
            assert_eq!(spec.family(), family);
            let a = render(&spec, 64);
            assert_eq!((a.width, a.height, a.rgba.len()), (64, 64, 64 * 64 * 4));
            assert!(a.rgba.chunks_exact(4).all(|p| p[3] == 255));
            let b = render(&spec.clone(), 64);
            assert_eq!(a, b, "{family:?} is not deterministic");
        }
    }
}

#[test]
fn textures_are_not_flat() {
    // Minimum mean neighbour difference (luma, 0..255) per family at 256 px.
    for family in Family::ALL {
        let min_energy = match family {
            Family::Plaster | Family::Ceramic => 1.0,
            Family::Metal | Family::Plastic => 1.2,
            Family::Screen => 0.3,
            _ => 4.0,
        };
        for spec in samples(family, 4) {
            let t = render(&spec, 256);
            let e = gradient_energy(&t);
            assert!(
                e > min_energy,
                "{family:?} too flat: energy {e:.2} ({spec:?})"
            );
        }
    }
}

#[test]
fn structured_families_have_many_corners() {
    for family in Family::ALL {
        let min_corners = match family {
            Family::Wood | Family::Tiles => 40,
            Family::Fabric | Family::Leather | Family::Leaves | Family::Spines => 150,
            Family::Print | Family::Carpet | Family::Soil => 60,
            Family::Picture => 20,
            _ => continue,
        };
        for spec in samples(family, 4) {
            let t = render(&spec, 256);
            let c = corner_count(&t);
            assert!(c >= min_corners, "{family:?}: only {c} corners ({spec:?})");
        }
    }
}

#[test]
fn repeating_textures_tile_seamlessly() {
    for family in Family::ALL {
        for spec in samples(family, 4) {
            if spec.is_decal() {
                continue;
            }
            let t = render(&spec, 128);
            let (seam, limit) = seam_check(&t);
            assert!(
                seam <= limit,
                "{family:?}: seam {seam:.2} > {limit:.2} ({spec:?})"
            );
        }
    }
}

#[test]
fn the_seam_test_catches_a_non_tiling_texture() {
    // A horizontal ramp does not tile: its wrap seam is a big jump.
    let w = 64usize;
    let mut rgba = Vec::new();
    for _y in 0..w {
        for x in 0..w {
            let v = (x * 4) as u8;
            rgba.extend_from_slice(&[v, v, v, 255]);
        }
    }
    let t = Texture {
        width: w as u32,
        height: w as u32,
        rgba,
    };
    let (seam, limit) = seam_check(&t);
    assert!(seam > limit);
    // Smooth noise that is not periodic over the texture has a seam too.
    let t = Canvas::from_fn(128, 128, true, |u, v| {
        glam::Vec3::splat(value(u * 6.5 + 0.3, v * 6.5 + 0.7, 1 << 20, 1 << 20, 5))
    })
    .to_texture();
    let (seam, limit) = seam_check(&t);
    assert!(seam > limit, "{seam} {limit}");
    assert!(
        gradient_energy(&render(
            &TextureSpec::Plaster {
                color: [200, 200, 200],
                noise: 0.0,
                roller: 0.0,
                tile_m: 1.0,
                seed: 1,
            },
            64
        )) < 0.5
    );
}

#[test]
fn different_seeds_give_different_images() {
    for family in Family::ALL {
        let specs = samples(family, 2);
        let a = render(&specs[0], 64);
        let b = render(&specs[1], 64);
        assert_ne!(a, b, "{family:?}");
        // Same parameters, only the seed changed: still different.
        let mut json = serde_json::to_value(&specs[0]).unwrap();
        json["seed"] = serde_json::json!(specs[0].seed().wrapping_add(1));
        let reseeded: TextureSpec = serde_json::from_value(json).unwrap();
        assert_ne!(render(&reseeded, 64), a, "{family:?} ignores its seed");
    }
}

#[test]
fn specs_round_trip_through_serde() {
    for family in Family::ALL {
        for spec in samples(family, 2) {
            let s = serde_json::to_string(&spec).unwrap();
            assert!(s.contains("\"family\""), "{s}");
            let back: TextureSpec = serde_json::from_str(&s).unwrap();
            assert_eq!(back, spec);
        }
    }
}

#[test]
fn repeat_sizes() {
    for family in Family::ALL {
        for spec in samples(family, 2) {
            let [ru, rv] = spec.repeat_m();
            assert!(ru > 0.0 && rv > 0.0);
            if spec.is_decal() {
                assert_eq!(spec.tile_m(), ru.max(rv));
            } else {
                assert_eq!([ru, rv], [spec.tile_m(); 2]);
                assert!((0.05..=3.0).contains(&spec.tile_m()), "{spec:?}");
            }
        }
    }
}

/// Writes every family to /tmp/ieve_tex/*.ppm for eyeballing: `cargo test -p ieve-assets
/// dump_textures -- --ignored`.
#[test]
#[ignore]
fn dump_textures() {
    let dir = std::path::Path::new("/tmp/ieve_tex");
    std::fs::create_dir_all(dir).unwrap();
    for family in Family::ALL {
        for (k, spec) in samples(family, 3).iter().enumerate() {
            let t = render(spec, 256);
            let mut out = format!("P6\n{} {}\n255\n", t.width, t.height).into_bytes();
            for p in t.rgba.chunks_exact(4) {
                out.extend_from_slice(&p[..3]);
            }
            std::fs::write(dir.join(format!("{family:?}_{k}.ppm")), out).unwrap();
            let (seam, limit) = seam_check(&t);
            println!(
                "{family:?} {k}: energy {:.2} corners {} seam {seam:.2}/{limit:.2}",
                gradient_energy(&t),
                corner_count(&t)
            );
        }
    }
}

/// The lattice names the image's seams: across each unit's left edge (grout, a board joint) the
/// image changes much more sharply than inside the unit, for every planked wood and tile spec
/// drawn.
#[test]
fn lattice_edges_are_the_images_seams() {
    let n = 256usize;
    let mut checked = 0;
    for spec in samples(Family::Wood, 24)
        .into_iter()
        .chain(samples(Family::Tiles, 24))
    {
        let Some(lat) = spec.lattice() else {
            assert!(
                matches!(spec, TextureSpec::Wood { planks: 0, .. }),
                "{spec:?} has no lattice"
            );
            continue;
        };
        let [nu, nv] = lat.units;
        assert_eq!(lat.row_offsets.len(), nv as usize);
        let l = luma(&render(&spec, n as u32));
        // |∂l/∂u| at pixel column x of image row y.
        let du = |x: i64, y: usize| {
            let (a, b) = (
                x.rem_euclid(n as i64) as usize,
                (x + 1).rem_euclid(n as i64) as usize,
            );
            (l[y * n + b] - l[y * n + a]).abs()
        };
        let (mut edge, mut inside) = (0.0, 0.0);
        for j in 0..nv {
            // The middle half of the row, away from the row's own seams.
            let rows = ((j as f32 + 0.25) / nv as f32 * n as f32) as usize
                ..((j as f32 + 0.75) / nv as f32 * n as f32) as usize;
            for i in 0..nu {
                let u0 = lat.row_offsets[j as usize] + i as f32 / nu as f32;
                let x0 = (u0 * n as f32).round() as i64;
                let w = (n as f32 / nu as f32) as i64;
                for y in rows.clone() {
                    edge += (x0 - 3..=x0 + 2).map(|x| du(x, y)).fold(0.0, f32::max);
                    inside += (x0 + w / 4..x0 + 3 * w / 4).map(|x| du(x, y)).sum::<f32>()
                        / (w / 2) as f32;
                }
            }
        }
        assert!(
            edge > 2.0 * inside,
            "{spec:?}: steepest step at the edges {edge:.0} vs inside {inside:.0}"
        );
        checked += 1;
    }
    assert!(checked >= 30, "only {checked} specs had a lattice");
}
