#![expect(
    clippy::disallowed_methods,
    reason = "tests: JSON typed here or written by our own code, not a user's file"
)]

use glam::{Vec2, Vec3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::*;
use crate::mesh::tests::check_winding;
use crate::texture::render;

fn samples(kind: FurnitureKind, n: usize) -> Vec<Furniture> {
    let mut rng = ChaCha8Rng::seed_from_u64(7919 * kind as u64 + 1);
    (0..n).map(|_| generate(kind, &mut rng)).collect()
}

fn bounds(f: &Furniture) -> (Vec3, Vec3) {
    f.merged_mesh().bounds().expect("non-empty")
}

#[test]
fn meshes_are_valid_and_materials_exist() {
    for kind in FurnitureKind::ALL {
        for f in samples(kind, 60) {
            assert!(!f.parts.is_empty(), "{kind:?} has no parts");
            assert!(!f.variant.is_empty());
            for p in &f.parts {
                p.mesh
                    .validate()
                    .unwrap_or_else(|e| panic!("{kind:?} {} {}: {e}", f.variant, p.name));
                check_winding(&p.mesh)
                    .unwrap_or_else(|e| panic!("{kind:?} {} {}: {e}", f.variant, p.name));
                assert!(!p.mesh.is_empty(), "{kind:?} empty part {}", p.name);
                assert!(
                    p.material < f.materials.len(),
                    "{kind:?} {}: bad material",
                    p.name
                );
            }
            // Every material is used by some part.
            for (i, m) in f.materials.iter().enumerate() {
                assert!(
                    f.parts.iter().any(|p| p.material == i),
                    "{kind:?} {}: unused material {}",
                    f.variant,
                    m.name
                );
            }
        }
    }
}

#[test]
fn geometry_fills_the_size_box_and_stands_at_y0() {
    for kind in FurnitureKind::ALL {
        for f in samples(kind, 60) {
            let [w, h, d] = f.size_m;
            let (lo, hi) = bounds(&f);
            let eps = 1e-4;
            assert!(
                lo.y.abs() < eps,
                "{kind:?} {}: lowest point at {}",
                f.variant,
                lo.y
            );
            for (a, b, s) in [(lo.x, hi.x, w), (lo.z, hi.z, d)] {
                assert!(
                    (a + s * 0.5).abs() < eps && (b - s * 0.5).abs() < eps,
                    "{kind:?} {}: not centred / tight",
                    f.variant
                );
            }
            assert!((hi.y - h).abs() < eps, "{kind:?}: height {h} vs {}", hi.y);
            for p in &f.parts {
                for q in &p.mesh.positions {
                    assert!(
                        q[0].abs() <= w * 0.5 + eps
                            && q[2].abs() <= d * 0.5 + eps
                            && q[1] >= -eps
                            && q[1] <= h + eps
                    );
                }
            }
        }
    }
}

#[test]
fn triangle_budgets_hold_over_many_seeds() {
    for kind in FurnitureKind::ALL {
        let fs = samples(kind, 200);
        let counts: Vec<usize> = fs.iter().map(|f| f.triangle_count()).collect();
        let max = *counts.iter().max().unwrap_or(&0);
        let worst = fs
            .iter()
            .max_by_key(|f| f.triangle_count())
            .map(|f| f.variant.clone());
        assert!(
            max <= kind.triangle_budget(),
            "{kind:?}: {max} triangles > {} ({worst:?})",
            kind.triangle_budget()
        );
        assert!(counts.iter().all(|&c| c >= 8));
    }
}

#[test]
fn generation_is_deterministic() {
    for kind in FurnitureKind::ALL {
        let a = samples(kind, 5);
        let b = samples(kind, 5);
        assert_eq!(a, b, "{kind:?}");
        let ta = render(&a[4].materials[0].texture, 32);
        let tb = render(&b[4].materials[0].texture, 32);
        assert_eq!(ta, tb);
    }
}

#[test]
fn consecutive_samples_differ_in_shape_and_texture() {
    for kind in FurnitureKind::ALL {
        let fs = samples(kind, 6);
        for pair in fs.windows(2) {
            let (a, b) = (&pair[0], &pair[1]);
            assert_ne!(a.size_m, b.size_m, "{kind:?}: same size twice");
            let ta = render(&a.materials[0].texture, 32);
            let tb = render(&b.materials[0].texture, 32);
            assert_ne!(ta, tb, "{kind:?}: same first texture twice");
            if kind.is_goal() {
                for ma in &a.materials {
                    assert!(
                        b.materials.iter().all(|mb| mb.texture != ma.texture),
                        "{kind:?}: shared material"
                    );
                }
            }
        }
    }
}

#[test]
fn dimensions_are_realistic() {
    for kind in FurnitureKind::ALL {
        for f in samples(kind, 80) {
            let [w, h, d] = f.size_m;
            let v = &f.variant;
            let ok = match kind {
                FurnitureKind::Chair => {
                    (0.38..1.0).contains(&w) && (0.7..1.35).contains(&h) && (0.4..1.2).contains(&d)
                }
                FurnitureKind::Couch => {
                    (1.4..2.9).contains(&w) && (0.7..1.05).contains(&h) && (0.85..1.85).contains(&d)
                }
                FurnitureKind::Plant => (0.15..1.85).contains(&h) && w < 1.8 && d < 1.8,
                FurnitureKind::Bed => {
                    (0.9..1.95).contains(&w) && (0.55..1.45).contains(&h) && (1.9..2.3).contains(&d)
                }
                FurnitureKind::Toilet => {
                    (0.3..0.5).contains(&w) && (0.45..0.85).contains(&d) && (0.55..2.3).contains(&h)
                }
                FurnitureKind::Tv => (0.7..1.5).contains(&w) && (0.4..1.1).contains(&h) && d < 0.35,
                FurnitureKind::Rug => h <= 0.02 && w >= 0.6 && d >= 1.7,
                FurnitureKind::Table => (0.38..0.8).contains(&h),
                FurnitureKind::Lamp => (0.4..2.3).contains(&h),
                FurnitureKind::Picture => d < 0.06 && (0.25..1.25).contains(&w),
                FurnitureKind::Counter => (0.85..1.25).contains(&h) && (1.2..3.01).contains(&w),
                FurnitureKind::Wardrobe => (1.8..2.25).contains(&h),
                _ => w > 0.2 && h > 0.05 && d > 0.1 && w < 3.1 && h < 2.3 && d < 1.0,
            };
            assert!(ok, "{kind:?} {v}: size {:?}", f.size_m);
        }
    }
}

#[test]
fn seats_and_tops_are_at_realistic_heights() {
    // Every chair family (dining, office, armchair) has its sitting surface in "seat" parts.
    for f in samples(FurnitureKind::Chair, 120) {
        {
            let top = f
                .parts
                .iter()
                .filter(|p| p.name == "seat")
                .filter_map(|p| p.mesh.bounds())
                .map(|b| b.1.y)
                .fold(0.0f32, f32::max);
            assert!((0.42..=0.48).contains(&top), "{}: seat at {top}", f.variant);
        }
    }
    for f in samples(FurnitureKind::Bed, 40) {
        let top = f
            .part("mattress")
            .and_then(|p| p.mesh.bounds())
            .map(|b| b.1.y)
            .unwrap_or(0.0);
        assert!(
            (0.35..0.75).contains(&top),
            "{}: mattress top at {top}",
            f.variant
        );
    }
}

#[test]
fn mounts_follow_the_conventions() {
    let mut walls = 0;
    for kind in FurnitureKind::ALL {
        for f in samples(kind, 40) {
            match f.mount {
                Mount::Floor => {}
                Mount::Wall { bottom_m } => {
                    walls += 1;
                    assert!(
                        (0.2..2.0).contains(&bottom_m),
                        "{kind:?}: bottom {bottom_m}"
                    );
                    // Something sits on the wall plane z = -d/2.
                    let zb = -f.size_m[2] * 0.5;
                    let on_wall = f
                        .parts
                        .iter()
                        .flat_map(|p| p.mesh.positions.iter())
                        .filter(|p| (p[2] - zb).abs() < 1e-4)
                        .count();
                    assert!(on_wall >= 4, "{kind:?} {}", f.variant);
                }
            }
            if matches!(kind, FurnitureKind::Picture) {
                assert!(matches!(f.mount, Mount::Wall { .. }));
            }
        }
    }
    assert!(walls > 20);
    let tvs = samples(FurnitureKind::Tv, 40);
    assert!(tvs.iter().any(|f| matches!(f.mount, Mount::Wall { .. })));
    assert!(tvs.iter().any(|f| f.mount == Mount::Floor));
    for f in &tvs {
        let s = f.part("screen").expect("tv has a screen");
        assert_eq!(f.materials[s.material].name, "screen");
        assert!(matches!(
            f.materials[s.material].texture,
            TextureSpec::Screen { .. }
        ));
    }
}

/// UV area × repeat area ≈ surface area: UVs are metres / repeat on (nearly) every surface.
#[test]
fn uvs_are_metres_over_the_repeat() {
    for kind in FurnitureKind::ALL {
        for f in samples(kind, 20) {
            let mut geo = 0.0;
            let mut tex = 0.0;
            for p in &f.parts {
                let [ru, rv] = f.materials[p.material].texture.repeat_m();
                let m = &p.mesh;
                for t in m.indices.chunks_exact(3) {
                    let q = |i: u32| Vec3::from(m.positions[i as usize]);
                    let u = |i: u32| Vec2::from(m.uvs[i as usize]) * Vec2::new(ru, rv);
                    geo += (q(t[1]) - q(t[0])).cross(q(t[2]) - q(t[0])).length() * 0.5;
                    tex += (u(t[1]) - u(t[0])).perp_dot(u(t[2]) - u(t[0])).abs() * 0.5;
                }
            }
            let ratio = tex / geo;
            assert!(
                (0.75..1.25).contains(&ratio),
                "{kind:?} {}: uv/geometry area ratio {ratio}",
                f.variant
            );
        }
    }
}

#[test]
fn decals_span_their_surface_once() {
    for kind in [
        FurnitureKind::Tv,
        FurnitureKind::Picture,
        FurnitureKind::Rug,
    ] {
        for f in samples(kind, 20) {
            for p in &f.parts {
                if !f.materials[p.material].texture.is_decal() {
                    continue;
                }
                let us: Vec<f32> = p.mesh.uvs.iter().map(|uv| uv[0]).collect();
                let vs: Vec<f32> = p.mesh.uvs.iter().map(|uv| uv[1]).collect();
                let span = |x: &[f32]| {
                    (
                        x.iter().cloned().fold(f32::MAX, f32::min),
                        x.iter().cloned().fold(f32::MIN, f32::max),
                    )
                };
                let (u0, u1) = span(&us);
                let (v0, v1) = span(&vs);
                assert!(
                    u0.abs() < 1e-3
                        && (u1 - 1.0).abs() < 1e-3
                        && v0.abs() < 1e-3
                        && (v1 - 1.0).abs() < 1e-3,
                    "{kind:?} {}: uv span {u0}..{u1} × {v0}..{v1}",
                    p.name
                );
            }
        }
    }
}

#[test]
fn kinds_and_variants() {
    assert_eq!(FurnitureKind::ALL.iter().filter(|k| k.is_goal()).count(), 6);
    assert!(is_goal(FurnitureKind::Tv) && !is_goal(FurnitureKind::Table));
    assert_eq!(FurnitureKind::Tv.goal_category(), Some("tv_monitor"));
    for kind in FurnitureKind::ALL {
        let mut names: Vec<String> = samples(kind, 60).into_iter().map(|f| f.variant).collect();
        names.sort();
        names.dedup();
        let families: std::collections::BTreeSet<&str> = names
            .iter()
            .map(|n| n.split(" (").next().unwrap_or(n))
            .collect();
        assert!(names.len() >= 3, "{kind:?}: only {names:?}");
        if kind.is_goal() {
            assert!(
                families.len() >= 3 || kind == FurnitureKind::Bed,
                "{kind:?}: {families:?}"
            );
        }
        for n in &names {
            assert!(n.is_ascii() && !n.contains("  "), "{n}");
        }
    }
    let json = serde_json::to_string(&FurnitureKind::Nightstand).unwrap();
    assert_eq!(json, "\"nightstand\"");
    let m: Mount =
        serde_json::from_str(&serde_json::to_string(&Mount::Wall { bottom_m: 1.2 }).unwrap())
            .unwrap();
    assert_eq!(m, Mount::Wall { bottom_m: 1.2 });
}

/// Prints triangle statistics: `cargo test -p ieve-assets furniture_stats -- --ignored --nocapture`.
#[test]
#[ignore]
fn furniture_stats() {
    for kind in FurnitureKind::ALL {
        let fs = samples(kind, 300);
        let c: Vec<usize> = fs.iter().map(|f| f.triangle_count()).collect();
        let mean = c.iter().sum::<usize>() as f32 / c.len() as f32;
        let mut names: Vec<&str> = fs.iter().map(|f| f.variant.as_str()).collect();
        names.sort();
        names.dedup();
        println!(
            "{kind:?}: tris min {} mean {mean:.0} max {} (budget {}), {} variants, e.g. {:?}",
            c.iter().min().unwrap_or(&0),
            c.iter().max().unwrap_or(&0),
            kind.triangle_budget(),
            names.len(),
            &names[..names.len().min(6)]
        );
    }
}
