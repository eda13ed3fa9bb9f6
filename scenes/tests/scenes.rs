//! Integration tests of the scenes crate: generator determinism and sanity, glTF round trip,
//! the HM3D-Semantics path, and errors that name their file.

#![expect(
    clippy::disallowed_methods,
    reason = "tests: JSON typed here or written by our own code, not a user's file"
)]

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

use glam::{Quat, Vec2, Vec3};
use ieve_scenes::annotation::Obb;
use ieve_scenes::gltf_io::{glb_container, render_textures, write_glb};
use ieve_scenes::house::{self, HouseSpec};
use ieve_scenes::{Category, RoomType, SceneError, Split, load_scene};

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ieve-scenes-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Houses checked for sanity: the smoke split and a sample of the others (before their light is
/// baked, which these checks do not need).
fn sample_houses() -> Vec<house::House> {
    let mut out = Vec::new();
    for i in 0..Split::Smoke.house_count() {
        out.push(house::furnished(
            &Split::Smoke.house_name(i),
            Split::Smoke.seed(i),
            &Split::Smoke.spec(),
        ));
    }
    for split in [Split::Train, Split::Val, Split::Test] {
        for i in 0..8 {
            out.push(house::furnished(
                &split.house_name(i),
                split.seed(i),
                &split.spec(),
            ));
        }
    }
    out
}

#[test]
fn same_seed_gives_byte_identical_glb_and_annotation() {
    let spec = HouseSpec::smoke();
    let a = house::generate("x", 7, &spec);
    let b = house::generate("x", 7, &spec);
    assert_eq!(a, b);
    let (ga, gb) = (
        write_glb(&a, &render_textures(&a)),
        write_glb(&b, &render_textures(&b)),
    );
    assert_eq!(ga, gb, "glb bytes differ for the same seed");
    assert_eq!(
        serde_json::to_vec(&a.annotation).unwrap(),
        serde_json::to_vec(&b.annotation).unwrap()
    );
    let c = house::generate("x", 8, &spec);
    assert_ne!(
        a.annotation, c.annotation,
        "different seeds gave the same house"
    );
}

#[test]
fn texture_bytes_do_not_depend_on_thread_count() {
    let h = house::generate("x", 3, &HouseSpec::smoke());
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let a = one.install(|| render_textures(&h));
    let two = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let b = two.install(|| render_textures(&h));
    assert_eq!(a, b);
}

#[test]
fn every_room_is_reachable_through_doorways() {
    for h in sample_houses() {
        let a = &h.annotation;
        assert!(
            (3..=10).contains(&a.rooms.len()),
            "{}: {} rooms",
            a.scene,
            a.rooms.len()
        );
        let mut reached = BTreeSet::from([0u32]);
        loop {
            let before = reached.len();
            for d in &a.doorways {
                if reached.contains(&d.rooms[0]) || reached.contains(&d.rooms[1]) {
                    reached.extend(d.rooms);
                }
            }
            if reached.len() == before {
                break;
            }
        }
        assert_eq!(
            reached.len(),
            a.rooms.len(),
            "{}: rooms unreachable",
            a.scene
        );
        for d in &a.doorways {
            assert!(
                d.width_m >= 0.9 - 1e-4,
                "{}: doorway {} m wide",
                a.scene,
                d.width_m
            );
            assert!(d.height_m < a.rooms[0].ceiling_y_m);
        }
        for r in &a.rooms {
            assert!(
                (2.4 - 1e-4..=3.0 + 1e-4).contains(&r.ceiling_y_m),
                "{}: wall height {}",
                a.scene,
                r.ceiling_y_m
            );
        }
    }
}

/// Separating-axis overlap of two boxes rotated about +y only (the generator's), with `tol_m`
/// of allowed contact.
fn obbs_overlap(a: &Obb, b: &Obb, tol_m: f32) -> bool {
    let (ay0, ay1) = (a.center.y - a.half_extents.y, a.center.y + a.half_extents.y);
    let (by0, by1) = (b.center.y - b.half_extents.y, b.center.y + b.half_extents.y);
    if ay1 <= by0 + tol_m || by1 <= ay0 + tol_m {
        return false;
    }
    let axes = |o: &Obb| {
        let x = o.rotation * Vec3::X;
        let z = o.rotation * Vec3::Z;
        [Vec2::new(x.x, x.z), Vec2::new(z.x, z.z)]
    };
    let corners = |o: &Obb| {
        let [ax, az] = axes(o);
        let c = Vec2::new(o.center.x, o.center.z);
        let (hx, hz) = (ax * o.half_extents.x, az * o.half_extents.z);
        [c - hx - hz, c + hx - hz, c + hx + hz, c - hx + hz]
    };
    let (ca, cb) = (corners(a), corners(b));
    for axis in axes(a).into_iter().chain(axes(b)) {
        let proj = |cs: &[Vec2; 4]| {
            cs.iter()
                .map(|p| p.dot(axis))
                .fold((f32::MAX, f32::MIN), |(l, h), v| (l.min(v), h.max(v)))
        };
        let ((al, ah), (bl, bh)) = (proj(&ca), proj(&cb));
        if ah <= bl + tol_m || bh <= al + tol_m {
            return false;
        }
    }
    true
}

#[test]
fn furniture_stays_in_its_room_clear_of_walls_and_each_other() {
    for h in sample_houses() {
        let a = &h.annotation;
        for (i, x) in a.instances.iter().enumerate() {
            let room = &a.rooms[x.room.unwrap() as usize];
            let (lo, hi) = room
                .polygon
                .iter()
                .fold((Vec2::MAX, Vec2::MIN), |(l, h), p| (l.min(*p), h.max(*p)));
            for c in x.obb.corners() {
                assert!(
                    c.x >= lo.x - 1e-3
                        && c.x <= hi.x + 1e-3
                        && c.z >= lo.y - 1e-3
                        && c.z <= hi.y + 1e-3,
                    "{}: {} pokes into a wall at {c}",
                    a.scene,
                    x.name
                );
                assert!(
                    c.y >= -1e-3 && c.y <= room.ceiling_y_m,
                    "{}: {} outside floor..ceiling",
                    a.scene,
                    x.name
                );
            }
            for y in &a.instances[i + 1..] {
                assert!(
                    !obbs_overlap(&x.obb, &y.obb, 2e-3),
                    "{}: {} intersects {}",
                    a.scene,
                    x.name,
                    y.name
                );
            }
        }
    }
}

#[test]
fn goal_instances_rest_on_the_floor_in_rooms_where_they_belong() {
    for h in sample_houses() {
        let a = &h.annotation;
        for x in a.instances.iter().filter(|x| x.category.is_some()) {
            let bottom = x.obb.center.y - x.obb.half_extents.y;
            let wall_hung = x.variant.as_deref().is_some_and(|v| v.contains("wall"));
            let on_console = a.instances.iter().any(|c| {
                c.class != x.class
                    && (c.obb.center.y + c.obb.half_extents.y - bottom).abs() < 1e-3
                    && Vec2::new(
                        c.obb.center.x - x.obb.center.x,
                        c.obb.center.z - x.obb.center.z,
                    )
                    .length()
                        < 1e-3
            });
            assert!(
                bottom.abs() < 1e-3
                    || wall_hung
                    || (x.category == Some(Category::Tv) && on_console),
                "{}: {} ({:?}) floats at {bottom} m",
                a.scene,
                x.name,
                x.variant
            );
            let room = a.rooms[x.room.unwrap() as usize].room_type;
            match x.category {
                Some(Category::Toilet) => {
                    assert_eq!(room, RoomType::Bathroom, "{}: {}", a.scene, x.name)
                }
                Some(Category::Bed) => {
                    assert_eq!(room, RoomType::Bedroom, "{}: {}", a.scene, x.name)
                }
                _ => {}
            }
        }
        for r in a.rooms.iter().filter(|r| r.room_type == RoomType::Bedroom) {
            assert!(
                a.instances
                    .iter()
                    .any(|x| x.room == Some(r.id) && x.category == Some(Category::Bed)),
                "{}: bedroom {} has no bed",
                a.scene,
                r.id
            );
        }
    }
}

#[test]
fn most_houses_hold_look_alikes_of_three_categories() {
    let houses: Vec<_> = (0..20)
        .map(|i| house::generate("v", Split::Val.seed(i), &Split::Val.spec()))
        .collect();
    let with = houses
        .iter()
        .filter(|h| {
            let mut counts: BTreeMap<Category, usize> = BTreeMap::new();
            for x in &h.annotation.instances {
                if let Some(c) = x.category {
                    *counts.entry(c).or_default() += 1;
                }
            }
            counts.values().filter(|&&n| n >= 2).count() >= 3
        })
        .count();
    assert!(
        with * 10 >= houses.len() * 7,
        "only {with} of {} houses have look-alikes in 3 categories",
        houses.len()
    );
    // Every goal category occurs somewhere in the sample.
    for c in Category::ALL {
        assert!(
            houses
                .iter()
                .any(|h| h.annotation.instances.iter().any(|x| x.category == Some(c))),
            "no {c}"
        );
    }
}

#[test]
fn written_house_loads_back_with_cells_portals_and_instances() {
    let dir = tmp_dir("roundtrip");
    let spec = HouseSpec::smoke();
    let w = ieve_scenes::splits::write_house(&dir, "h", 11, &spec).unwrap();
    assert!(w.floor_plan.exists());
    let scene = load_scene(&w.glb).unwrap();
    let h = house::generate("h", 11, &spec);
    assert_eq!(scene.annotation, h.annotation);
    assert_eq!(scene.triangle_count(), w.triangles);
    assert_eq!(scene.cells.len(), h.annotation.rooms.len());
    assert_eq!(scene.portals.len(), h.annotation.doorways.len());
    assert_eq!(scene.textures.len(), h.materials.len() + 1);
    let ids: BTreeSet<u32> = scene.vertices.iter().map(|v| v.instance).collect();
    for x in &h.annotation.instances {
        assert!(ids.contains(&x.id), "instance {} has no geometry", x.name);
    }
    // Every instance's vertices lie inside its oriented box.
    for v in &scene.vertices {
        if v.instance != 0 {
            let x = scene.annotation.instance(v.instance).unwrap();
            assert!(
                x.obb.contains(v.position, 2e-3),
                "{} vertex {} outside its box",
                x.name,
                v.position
            );
        }
    }
    // Loading through the annotation path gives the same scene.
    let again = load_scene(&w.annotation).unwrap();
    assert_eq!(again.vertices, scene.vertices);
    // The baked light comes back per instance (`COLOR_0`), not the fixed Lambert light.
    for o in h.rooms.iter().flat_map(|r| &r.objects) {
        let baked: Vec<[f32; 3]> = o.primitives.iter().flat_map(|p| p.light.clone()).collect();
        let loaded: Vec<[f32; 3]> = scene
            .vertices
            .iter()
            .filter(|v| v.instance == o.instance)
            .map(|v| v.light.to_array())
            .collect();
        assert_eq!(baked, loaded, "{}: light lost in the round trip", o.name);
    }
}

/// Mean of the three channels.
fn luminance(l: [f32; 3]) -> f32 {
    (l[0] + l[1] + l[2]) / 3.0
}

#[test]
fn baked_light_darkens_corners_and_the_floor_under_furniture() {
    let spec = HouseSpec::smoke();
    let (mut near_wall, mut open, mut under) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..Split::Smoke.house_count() {
        let h = house::generate("h", Split::Smoke.seed(i), &spec);
        for room in &h.rooms {
            for p in room
                .structure
                .iter()
                .chain(room.objects.iter().flat_map(|o| &o.primitives))
            {
                assert_eq!(p.light.len(), p.mesh.positions.len());
                assert!(
                    p.light.iter().flatten().all(|c| (0.0..=1.0).contains(c)),
                    "light outside [0, 1]"
                );
            }
        }
        // Standing furniture that covers floor (not rugs, which lie on it).
        let covers = |q: Vec3| {
            h.annotation.instances.iter().any(|x| {
                x.class != "rug"
                    && x.obb.center.y - x.obb.half_extents.y < 0.05
                    && x.obb.contains(Vec3::new(q.x, 0.02, q.z), 0.0)
            })
        };
        for (r, room) in h.rooms.iter().enumerate() {
            let poly = &h.annotation.rooms[r].polygon;
            let (lo, hi) = poly.iter().fold(
                (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN)),
                |(lo, hi), p| (lo.min(*p), hi.max(*p)),
            );
            let floor = &room.structure[0];
            for (k, p) in floor.mesh.positions.iter().enumerate() {
                let q = Vec3::from(*p);
                let xz = Vec2::new(q.x, q.z);
                if xz.cmplt(lo).any() || xz.cmpgt(hi).any() {
                    continue; // a doorway's threshold
                }
                let wall = (xz - lo).min(hi - xz).min_element();
                let l = luminance(floor.light[k]);
                if covers(q) {
                    under.push(l);
                } else if wall < 0.01 {
                    near_wall.push(l);
                } else if wall > 1.0 {
                    open.push(l);
                }
            }
        }
    }
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
    assert!(near_wall.len() > 50 && open.len() > 50 && under.len() > 20);
    let (w, o, u) = (mean(&near_wall), mean(&open), mean(&under));
    assert!(
        w < 0.85 * o,
        "floor along the walls {w:.3} is not darker than open floor {o:.3}"
    );
    assert!(
        u < 0.8 * o,
        "floor under furniture {u:.3} is not darker than open floor {o:.3}"
    );
}

#[test]
fn identical_sets_share_shape_and_materials() {
    let mut sets = BTreeMap::<&str, usize>::new();
    let houses = sample_houses();
    for h in &houses {
        let object = |id: u32| {
            h.rooms
                .iter()
                .flat_map(|r| &r.objects)
                .find(|o| o.instance == id)
                .unwrap()
        };
        for x in &h.annotation.instances {
            let Some(first) = x.identical_to else {
                continue;
            };
            let f = h.annotation.instance(first).unwrap();
            assert!(first < x.id && f.identical_to.is_none(), "{}", x.name);
            assert_eq!(
                (&f.class, &f.variant, f.room, f.obb.half_extents),
                (&x.class, &x.variant, x.room, x.obb.half_extents),
                "{} copies {}",
                x.name,
                f.name
            );
            let (a, b) = (object(first), object(x.id));
            assert_eq!(a.primitives, b.primitives, "{} copies {}", x.name, f.name);
            *sets.entry(x.class.as_str()).or_default() += 1;
        }
    }
    // Dining sets and armchair pairs give chair copies (7 over these 27 houses), twin beds bed
    // copies (2).
    assert!(sets.get("chair").copied().unwrap_or(0) >= 5, "{sets:?}");
    assert!(sets.get("bed").copied().unwrap_or(0) >= 1, "{sets:?}");
}

#[test]
fn missing_and_malformed_files_are_named_in_errors() {
    let dir = tmp_dir("errors");
    let missing = dir.join("nothing.glb");
    let e = load_scene(&missing).unwrap_err().to_string();
    assert!(e.contains("nothing.annotation.json"), "{e}");

    let w = ieve_scenes::splits::write_house(&dir, "h", 5, &HouseSpec::smoke()).unwrap();
    std::fs::write(&w.glb, b"not a glb").unwrap();
    let e = load_scene(&w.glb).unwrap_err();
    assert!(matches!(e, SceneError::Gltf { .. }), "{e}");
    assert!(e.to_string().contains("h.glb"), "{e}");

    std::fs::write(
        &w.annotation,
        br#"{"format": "ieve-annotation/1", "scene": 3}"#,
    )
    .unwrap();
    let e = load_scene(&w.annotation).unwrap_err().to_string();
    assert!(
        e.contains("h.annotation.json") && e.contains("malformed"),
        "{e}"
    );
}

/// A 2×1 texture: left half red (instance 7, "armchair"), right half blue (instance 9, "sofa").
fn hm3d_fixture(dir: &std::path::Path) -> PathBuf {
    let mut png = Vec::new();
    image::RgbaImage::from_fn(2, 1, |x, _| {
        if x == 0 {
            image::Rgba([255, 0, 0, 255])
        } else {
            image::Rgba([0, 0, 255, 255])
        }
    })
    .write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png)
    .unwrap();
    // Two triangles in z-up coordinates on the plane y = 2 (HM3D), each mapped to one texel.
    let positions: [[f32; 3]; 6] = [
        [0., 2., 0.],
        [1., 2., 0.],
        [0., 2., 1.],
        [2., 2., 0.],
        [3., 2., 0.],
        [2., 2., 1.],
    ];
    let uvs: [[f32; 2]; 6] = [
        [0.1, 0.5],
        [0.2, 0.5],
        [0.15, 0.6],
        [0.8, 0.5],
        [0.9, 0.5],
        [0.85, 0.6],
    ];
    let mut bin: Vec<u8> = positions
        .iter()
        .flatten()
        .flat_map(|f| f.to_le_bytes())
        .collect();
    let uv_off = bin.len();
    bin.extend(uvs.iter().flatten().flat_map(|f| f.to_le_bytes()));
    let img_off = bin.len();
    bin.extend_from_slice(&png);
    let doc = serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0, "scenes": [{"nodes": [0]}], "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}, "material": 0}]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 6, "type": "VEC3", "min": [0.0, 2.0, 0.0], "max": [3.0, 2.0, 1.0]},
            {"bufferView": 1, "componentType": 5126, "count": 6, "type": "VEC2"}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": uv_off},
            {"buffer": 0, "byteOffset": uv_off, "byteLength": img_off - uv_off},
            {"buffer": 0, "byteOffset": img_off, "byteLength": png.len()}],
        "buffers": [{"byteLength": bin.len()}],
        "materials": [{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}],
        "textures": [{"source": 0, "sampler": 0}],
        "samplers": [{"magFilter": 9728, "minFilter": 9728}],
        "images": [{"bufferView": 2, "mimeType": "image/png"}],
    });
    let glb = dir.join("TINY.semantic.glb");
    std::fs::write(&glb, glb_container(&doc, &bin)).unwrap();
    std::fs::write(
        dir.join("TINY.semantic.txt"),
        "HM3D Semantic Annotations\n7,FF0000,\"armchair\",1\n9,0000FF,\"sofa, corner\",2\n12,00FF00,\"lamp\",1\n",
    )
    .unwrap();
    glb
}

#[test]
fn hm3d_semantic_layout_loads_instances_from_texture_colours() {
    let dir = tmp_dir("hm3d");
    let glb = hm3d_fixture(&dir);
    let scene = load_scene(&glb).unwrap();
    assert_eq!(scene.triangle_count(), 2);
    let ids: Vec<u32> = scene
        .indices
        .chunks_exact(3)
        .map(|t| scene.vertices[t[0] as usize].instance)
        .collect();
    let mut sorted = ids.clone();
    sorted.sort();
    assert_eq!(sorted, vec![7, 9]);
    let a = &scene.annotation;
    assert_eq!(
        a.instances.len(),
        2,
        "the lamp has no geometry and is dropped"
    );
    let chair = a.instance(7).unwrap();
    assert_eq!(chair.category, Some(Category::Chair));
    assert_eq!(chair.room, Some(1));
    let sofa = a.instance(9).unwrap();
    assert_eq!(sofa.class, "sofa, corner");
    // z-up → y-up: the HM3D plane y = 2 becomes z = −2, at height 0 .. 1.
    assert!((chair.obb.center.z + 2.0).abs() < 1e-5, "{:?}", chair.obb);
    assert!((chair.obb.center.y - 0.5).abs() < 1e-5, "{:?}", chair.obb);
    assert!((chair.surface_area_m2 - 0.5).abs() < 1e-5);
    assert_eq!(chair.obb.rotation, Quat::IDENTITY);
}

#[test]
fn hm3d_semantic_txt_errors_name_file_and_line() {
    let dir = tmp_dir("hm3d-bad");
    let glb = hm3d_fixture(&dir);
    std::fs::write(
        dir.join("TINY.semantic.txt"),
        "HM3D Semantic Annotations\n7,GG0000,\"chair\",1\n",
    )
    .unwrap();
    let e = load_scene(&glb).unwrap_err().to_string();
    assert!(
        e.contains("TINY.semantic.txt") && e.contains("line 2") && e.contains("colour"),
        "{e}"
    );
    std::fs::remove_file(dir.join("TINY.semantic.txt")).unwrap();
    let e = load_scene(&glb).unwrap_err().to_string();
    assert!(e.contains("TINY.semantic.txt"), "{e}");
}

#[test]
fn floor_plan_shows_every_goal_category_present() {
    let h = house::generate("p", 21, &HouseSpec::standard());
    let img = ieve_scenes::floorplan::floor_plan(&h.annotation);
    let colors: BTreeSet<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    for x in h.annotation.instances.iter().filter_map(|x| x.category) {
        assert!(
            colors.contains(&x.color()),
            "floor plan lacks the colour of {x}"
        );
    }
}

#[test]
fn annotations_with_bad_geometry_are_refused_naming_the_field() {
    let dir = tmp_dir("bad-geometry");
    let w = ieve_scenes::splits::write_house(&dir, "h", 5, &HouseSpec::smoke()).unwrap();
    let good: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&w.annotation).unwrap()).unwrap();
    let room_id = good["rooms"][0]["id"].clone();
    let name = good["instances"][0]["name"].as_str().unwrap().to_string();
    let cases: [(&str, serde_json::Value, String); 4] = [
        (
            "/rooms/0/polygon",
            serde_json::json!([]),
            format!("rooms[0] (id {room_id}).polygon: 0 points, needs at least 3"),
        ),
        (
            "/rooms/0/polygon/0",
            serde_json::json!([1e30, 0.0]),
            format!("rooms[0] (id {room_id}).polygon[0] = [1e30, 0.0]: must be finite"),
        ),
        (
            "/instances/0/obb/half_extents",
            serde_json::json!([-1.0, 0.5, 0.5]),
            format!("instance {name:?}: obb.half_extents = [-1.0, 0.5, 0.5]: must be ≥ 0"),
        ),
        (
            "/instances/0/obb/rotation",
            serde_json::json!([0.0, 0.0, 0.0, 0.0]),
            format!("instance {name:?}: obb.rotation = [0.0, 0.0, 0.0, 0.0]: not a rotation"),
        ),
    ];
    for (pointer, value, expected) in cases {
        let mut a = good.clone();
        *a.pointer_mut(pointer).unwrap() = value;
        std::fs::write(&w.annotation, serde_json::to_vec(&a).unwrap()).unwrap();
        let e = load_scene(&w.glb).unwrap_err().to_string();
        assert!(
            e.contains("h.annotation.json") && e.contains(&expected),
            "{pointer}: {e}"
        );
    }
}

#[test]
fn standing_spot_of_a_huge_room_is_bounded() {
    // A 10 km square room: 10^10 points on the 10 cm grid; the search stays at 401 × 401.
    let mut a = ieve_scenes::Annotation::empty("huge");
    let side = ieve_scenes::annotation::MAX_COORD_M;
    a.rooms.push(ieve_scenes::Room {
        id: 0,
        room_type: RoomType::Other,
        polygon: vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(side, 0.0),
            Vec2::new(side, side),
            Vec2::new(0.0, side),
        ],
        floor_y_m: 0.0,
        ceiling_y_m: 3.0,
    });
    let started = std::time::Instant::now();
    let (p, _) = a.default_view().unwrap();
    assert!(started.elapsed().as_secs_f32() < 30.0);
    assert!((p - Vec2::splat(side / 2.0)).length() < side / 100.0, "{p}");
}

#[test]
fn glb_image_uri_of_a_device_or_folder_is_refused() {
    // `/dev/zero` as an image URI read forever, allocating until the process died.
    let dir = tmp_dir("image-uri");
    std::fs::create_dir_all(dir.join("textures")).unwrap();
    let path = dir.join("u.glb");
    for (uri, expected) in [
        (
            "/dev/zero",
            "URI \"/dev/zero\" must be a path relative to the file",
        ),
        ("file:///dev/zero", "must be a path relative to the file"),
        ("textures", "is not a file"),
    ] {
        let doc = serde_json::json!({
            "asset": {"version": "2.0"},
            "images": [{"uri": uri}],
            "scenes": [{"nodes": []}],
            "scene": 0,
        });
        std::fs::write(&path, glb_container(&doc, &[])).unwrap();
        let e = ieve_scenes::gltf_io::load_glb(&path, ieve_scenes::Annotation::empty("u"))
            .expect_err("refused")
            .to_string();
        assert!(
            e.contains("u.glb") && e.contains("image 0") && e.contains(expected),
            "{uri}: {e}"
        );
    }
}

#[test]
fn annotation_with_instance_id_near_u32_max_is_refused() {
    // `category_table` has one entry per id up to the largest: 4 GB for this file.
    let dir = tmp_dir("huge-id");
    let w = ieve_scenes::splits::write_house(&dir, "h", 5, &HouseSpec::smoke()).unwrap();
    let mut a: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&w.annotation).unwrap()).unwrap();
    let name = a["instances"][0]["name"].as_str().unwrap().to_string();
    a["instances"][0]["id"] = serde_json::json!(u32::MAX);
    std::fs::write(&w.annotation, serde_json::to_vec(&a).unwrap()).unwrap();
    let e = load_scene(&w.glb).unwrap_err().to_string();
    let expected = format!(
        "instance {name:?}: id {} is over the largest, {}",
        u32::MAX,
        ieve_scenes::annotation::MAX_INSTANCE_ID
    );
    assert!(
        e.contains("h.annotation.json") && e.contains(&expected),
        "{e}"
    );
}

#[test]
fn glb_whose_position_names_a_missing_accessor_is_refused() {
    // Found by fuzzing (scene_glb): gltf-json panicked validating it.
    let dir = tmp_dir("missing-accessor");
    let path = dir.join("m.glb");
    let doc = serde_json::json!({
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "mode": 4}]}],
    });
    std::fs::write(&path, glb_container(&doc, &[])).unwrap();
    let e = ieve_scenes::gltf_io::load_glb(&path, ieve_scenes::Annotation::empty("m"))
        .expect_err("refused")
        .to_string();
    assert!(e.contains("m.glb") && e.contains("malformed glTF"), "{e}");
}

#[test]
fn glb_node_that_is_its_own_child_is_refused() {
    // Found by fuzzing (scene_glb, a timeout): `"children": [0]` on node 0 made the node walk
    // of load_glb loop forever, its stack and vertex list growing.
    let dir = tmp_dir("node-cycle");
    let path = dir.join("c.glb");
    for nodes in [
        serde_json::json!([{"children": [0]}]),
        serde_json::json!([{"children": [1]}, {"children": [0]}]),
        serde_json::json!([{"children": [1, 1]}, {}]),
    ] {
        let doc = serde_json::json!({
            "asset": {"version": "2.0"},
            "scene": 0,
            "scenes": [{"nodes": [0]}],
            "nodes": nodes,
        });
        std::fs::write(&path, glb_container(&doc, &[])).unwrap();
        let e = ieve_scenes::gltf_io::load_glb(&path, ieve_scenes::Annotation::empty("c"))
            .expect_err("refused")
            .to_string();
        assert!(
            e.contains("c.glb") && e.contains("reached twice"),
            "{nodes}: {e}"
        );
    }
}

#[test]
fn glb_primitive_with_fewer_normals_than_positions_is_refused() {
    // Found by fuzzing (scene_glb): load_glb indexed the normals by vertex and panicked; an
    // accessor of the wrong shape tripped an assertion inside the gltf crate.
    let dir = tmp_dir("attribute-counts");
    let path = dir.join("n.glb");
    let floats: Vec<f32> = vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
    let bin: Vec<u8> = floats.iter().flat_map(|f| f.to_le_bytes()).collect();
    for (attribute, normal, expected) in [
        (
            "NORMAL",
            serde_json::json!({"bufferView": 0, "componentType": 5126, "count": 2, "type": "VEC3"}),
            "3 positions but 2 normals",
        ),
        (
            "NORMAL",
            serde_json::json!({"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC2"}),
            "NORMAL accessor 1 is Vec2",
        ),
        (
            // gltf's reader computed `count - 1`.
            "NORMAL",
            serde_json::json!({"bufferView": 0, "componentType": 5126, "count": 0, "type": "VEC3"}),
            "accessor 1 is empty",
        ),
        (
            "COLOR_0",
            serde_json::json!({"bufferView": 0, "componentType": 5126, "count": 2, "type": "VEC3"}),
            "and 2 colours (COLOR_0)",
        ),
        (
            "COLOR_0",
            serde_json::json!({"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC2"}),
            "COLOR_0 accessor 1 is Vec2",
        ),
    ] {
        let doc = serde_json::json!({
            "asset": {"version": "2.0"},
            "scene": 0,
            "scenes": [{"nodes": [0]}],
            "nodes": [{"mesh": 0}],
            "meshes": [{"primitives": [{"attributes": {"POSITION": 0, (attribute): 1}, "mode": 4}]}],
            "accessors": [
                {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                 "min": [0.0, 0.0, 0.0], "max": [1.0, 0.0, 1.0]},
                normal,
            ],
            "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 36}],
            "buffers": [{"byteLength": 36}],
        });
        std::fs::write(&path, glb_container(&doc, &bin)).unwrap();
        let e = ieve_scenes::gltf_io::load_glb(&path, ieve_scenes::Annotation::empty("n"))
            .expect_err("refused")
            .to_string();
        assert!(
            e.contains("n.glb") && e.contains(expected),
            "{expected}: {e}"
        );
    }
}

#[test]
fn glb_with_a_length_shorter_than_its_header_is_refused() {
    // Found by fuzzing (scene_glb): gltf's `length - 12` overflowed (a panic where overflow
    // checks are on, as in debug builds).
    let dir = tmp_dir("short-length");
    let path = dir.join("s.glb");
    let mut bytes = glb_container(&serde_json::json!({"asset": {"version": "2.0"}}), &[]);
    bytes[8..12].copy_from_slice(&4u32.to_le_bytes());
    std::fs::write(&path, bytes).unwrap();
    let e = ieve_scenes::gltf_io::load_glb(&path, ieve_scenes::Annotation::empty("s"))
        .expect_err("refused")
        .to_string();
    assert!(e.contains("s.glb"), "{e}");
}

#[test]
fn glb_image_in_a_buffer_view_without_mime_type_is_refused() {
    // Found by fuzzing (scene_glb): gltf's `Image::source` unwrapped the missing mimeType.
    let dir = tmp_dir("image-mime");
    let path = dir.join("i.glb");
    let doc = serde_json::json!({
        "asset": {"version": "2.0"},
        "images": [{"bufferView": 0}],
        "bufferViews": [{"buffer": 0, "byteOffset": 0, "byteLength": 4}],
        "buffers": [{"byteLength": 4}],
        "scenes": [{"nodes": []}],
        "scene": 0,
    });
    std::fs::write(&path, glb_container(&doc, &[0, 0, 0, 0])).unwrap();
    let e = ieve_scenes::gltf_io::load_glb(&path, ieve_scenes::Annotation::empty("i"))
        .expect_err("refused")
        .to_string();
    assert!(
        e.contains("i.glb") && e.contains("image 0: needs a uri"),
        "{e}"
    );
}

#[test]
fn windows_hang_on_outside_walls_and_most_houses_have_some() {
    let (mut houses_with, mut total) = (0, 0);
    let houses = sample_houses();
    for h in &houses {
        let a = &h.annotation;
        let windows: Vec<_> = a.instances.iter().filter(|i| i.class == "window").collect();
        houses_with += !windows.is_empty() as usize;
        total += windows.len();
        let inside = |p: Vec2| {
            a.rooms.iter().any(|r| {
                let (lo, hi) = r
                    .polygon
                    .iter()
                    .fold((Vec2::MAX, Vec2::MIN), |(l, h), q| (l.min(*q), h.max(*q)));
                p.x > lo.x && p.x < hi.x && p.y > lo.y && p.y < hi.y
            })
        };
        for w in windows {
            assert_eq!(w.category, None, "{}: {} is no goal", a.scene, w.name);
            // The back of the window (local -z) against its room's wall; 30 cm behind it no
            // room (the wall is 12 cm thick).
            let into_room = w.obb.rotation * Vec3::Z;
            let back = w.obb.center - into_room * w.obb.half_extents.z;
            let room = &a.rooms[w.room.unwrap() as usize];
            let to_wall = room
                .polygon
                .iter()
                .map(|q| {
                    let d = Vec2::new(back.x, back.z) - *q;
                    (d.x.abs()).min(d.y.abs())
                })
                .fold(f32::MAX, f32::min);
            assert!(
                to_wall < 0.01,
                "{}: {} is {to_wall} m off its wall",
                a.scene,
                w.name
            );
            for s in [-0.9f32, 0.0, 0.9] {
                let along = Vec3::Y.cross(into_room) * s * w.obb.half_extents.x;
                let behind = back + along - into_room * 0.3;
                assert!(
                    !inside(Vec2::new(behind.x, behind.z)),
                    "{}: a room lies behind {}",
                    a.scene,
                    w.name
                );
            }
        }
    }
    assert!(
        houses_with * 10 >= houses.len() * 8,
        "{houses_with} of {} houses have windows ({total} in all)",
        houses.len()
    );
}

/// A copy of the smoke house `smoke-000` in `dir` whose annotation `edit` changed.
fn edited_smoke_house(dir: &std::path::Path, edit: impl FnOnce(&mut serde_json::Value)) -> PathBuf {
    let smoke = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("smoke");
    std::fs::copy(smoke.join("smoke-000.glb"), dir.join("smoke-000.glb")).unwrap();
    let text = std::fs::read_to_string(smoke.join("smoke-000.annotation.json")).unwrap();
    let mut a: serde_json::Value = serde_json::from_str(&text).unwrap();
    edit(&mut a);
    let path = dir.join("smoke-000.annotation.json");
    std::fs::write(&path, serde_json::to_vec(&a).unwrap()).unwrap();
    dir.join("smoke-000.glb")
}

/// Issue 39, defect 6: an annotation instance that is not in the scene (a bed, id 9999,
/// absent from the GLB) was accepted and counted as a look-alike in records and reports. The
/// scene is refused, naming the instance.
#[test]
fn issue39_an_annotation_instance_not_in_the_scene_is_refused() {
    let dir = tmp_dir("ghost-instance");
    let glb = edited_smoke_house(&dir, |a| {
        let instances = a["instances"].as_array_mut().unwrap();
        let mut ghost = instances[0].clone();
        ghost["id"] = 9999.into();
        ghost["name"] = "bed_9999".into();
        ghost["category"] = "bed".into();
        instances.push(ghost);
    });
    let e = load_scene(&glb).unwrap_err().to_string();
    assert!(
        e.contains("bed_9999") && e.contains("9999") && e.contains("no triangles"),
        "{e}"
    );
    // The unedited copy loads.
    let glb = edited_smoke_house(&dir, |_| {});
    load_scene(&glb).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
}

/// Issue 39: NaN or infinite vertex positions in a scene were rendered; the scene is refused,
/// naming the mesh and the vertex.
#[test]
fn issue39_a_scene_with_a_nan_vertex_is_refused() {
    let dir = tmp_dir("nan-vertex");
    let glb = edited_smoke_house(&dir, |_| {});
    let mut bytes = std::fs::read(&glb).unwrap();
    let g = gltf::Gltf::from_slice(&bytes).unwrap();
    // The binary chunk follows the 12-byte header and the JSON chunk (8-byte header + text).
    let json_len = u32::from_le_bytes(bytes[12..16].try_into().unwrap()) as usize;
    let bin_start = 12 + 8 + json_len + 8;
    let mesh = g.document.meshes().next().unwrap();
    let prim = mesh.primitives().next().unwrap();
    let acc = prim.get(&gltf::Semantic::Positions).unwrap();
    let at = bin_start + acc.view().unwrap().offset() + acc.offset();
    bytes[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    std::fs::write(&glb, &bytes).unwrap();
    let e = load_scene(&glb).unwrap_err().to_string();
    assert!(
        e.contains("vertex 0") && e.contains("must be finite"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
