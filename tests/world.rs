//! End-to-end checks of the world: a generated house, written and loaded back, rendered on the
//! machine's adapter (lavapipe in CI). Rendered depth and ids must agree with the scene mesh,
//! and the category image with the annotation; the committed smoke houses must be what the
//! generator makes; `ieve render` must write its five files and `ieve scenes sheet` its sheet.

#![expect(
    clippy::disallowed_methods,
    reason = "tests: JSON typed here or written by our own code, not a user's file"
)]

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::Vec3;
use ieve_scenes::house::HouseSpec;
use ieve_scenes::{Split, load_scene};
use ieve_sim::render::{CameraSpec, Renderer, RendererOptions, camera_pose};

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ieve-world-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn repo() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn rendered_depth_and_ids_agree_with_the_scene_mesh() {
    let dir = tmp_dir("agree");
    let w = ieve_scenes::splits::write_house(&dir, "h", 42, &HouseSpec::standard()).unwrap();
    let scene = load_scene(&w.glb).unwrap();
    let mut renderer = Renderer::new(&RendererOptions::default()).expect("a wgpu adapter");
    let gpu = renderer.upload(&scene).unwrap();
    let camera = CameraSpec::agent();
    let table = scene.annotation.category_table();
    let (mut checked, mut wrong) = (0usize, 0usize);
    for room in &scene.annotation.rooms {
        let (spot, _) = scene.annotation.standing_spot(room);
        for k in 0..4 {
            let pose = camera_pose(
                Vec3::new(spot.x, 1.31, spot.y),
                k as f32 * std::f32::consts::FRAC_PI_2,
                -0.3,
            );
            let frame = renderer.render(&gpu, &camera, pose, true).unwrap();
            let camera_from_world = pose.inverse();
            for tri in scene.indices.chunks_exact(3).step_by(3) {
                let v = [0, 1, 2].map(|i| scene.vertices[tri[i] as usize]);
                let centroid = (v[0].position + v[1].position + v[2].position) / 3.0;
                let p = camera_from_world.transform_point3(centroid);
                let depth = -p.z;
                if depth < camera.depth_min_m + 0.05 || depth > camera.depth_max_m - 0.05 {
                    continue;
                }
                let Some((col, row)) = camera.project_px(p) else {
                    continue;
                };
                let (c, r) = (col.round(), row.round());
                if c < 0.0 || r < 0.0 || c >= camera.width_px as f32 || r >= camera.height_px as f32
                {
                    continue;
                }
                // Visible at that pixel: the rendered surface is the triangle's own plane there.
                let d = frame.depth_at(c as u32, r as u32);
                let n = (v[1].position - v[0].position)
                    .cross(v[2].position - v[0].position)
                    .normalize();
                let ray = camera.pixel_ray(c, r);
                let n_cam = camera_from_world.transform_vector3(n);
                let denom = n_cam.dot(ray);
                if denom.abs() < 0.2 {
                    continue; // grazing: the pixel centre may be off the triangle's plane a lot
                }
                let plane_depth = n_cam.dot(p) / denom;
                if (d - plane_depth).abs() > 0.002 || (plane_depth - depth).abs() > 0.05 {
                    continue;
                }
                checked += 1;
                let id = frame.instance_at(c as u32, r as u32);
                if id != v[0].instance {
                    wrong += 1;
                }
                if id != 0 {
                    let expected = scene.annotation.instance(id).unwrap().category;
                    assert_eq!(table[id as usize], expected);
                }
            }
        }
    }
    eprintln!("{checked} visible triangle centroids checked, {wrong} with another id");
    assert!(
        checked >= 300,
        "only {checked} visible triangle centroids checked"
    );
    assert!(
        wrong * 200 <= checked,
        "{wrong} of {checked} visible centroids have the wrong id"
    );
}

#[test]
fn committed_smoke_houses_are_what_the_generator_makes() {
    let smoke = repo().join("scenes/smoke");
    for i in 0..Split::Smoke.house_count() {
        let name = Split::Smoke.house_name(i);
        let house = ieve_scenes::house::generate(&name, Split::Smoke.seed(i), &Split::Smoke.spec());
        let glb =
            ieve_scenes::gltf_io::write_glb(&house, &ieve_scenes::gltf_io::render_textures(&house));
        let committed = std::fs::read(smoke.join(format!("{name}.glb"))).unwrap();
        // Kept small for the repository: smoke-000 holds five plants (8,400 leaf vertices)
        // and floors laid board by board.
        assert!(
            committed.len() < 2_500_000,
            "{name}.glb is {} bytes",
            committed.len()
        );
        assert!(
            glb == committed,
            "{name}.glb differs from the generator's: run `ieve scenes generate --split smoke`"
        );
        let ann = std::fs::read(smoke.join(format!("{name}.annotation.json"))).unwrap();
        assert_eq!(
            ann,
            serde_json::to_vec_pretty(&house.annotation).unwrap(),
            "{name}.annotation.json"
        );
    }
}

#[test]
fn ieve_render_writes_the_five_images() {
    let out = tmp_dir("cli-render");
    let status = Command::new(env!("CARGO_BIN_EXE_ieve"))
        .args(["render", "--scene"])
        .arg(repo().join("scenes/smoke/smoke-000.glb"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    for f in [
        "rgb.png",
        "depth.png",
        "depth.npy",
        "instance.png",
        "semantic.png",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    let rgb = image::open(out.join("rgb.png")).unwrap();
    assert_eq!((rgb.width(), rgb.height()), (480, 640));
    let npy = std::fs::read(out.join("depth.npy")).unwrap();
    assert!(npy.starts_with(b"\x93NUMPY"));
    assert_eq!(npy.len(), 128 + 480 * 640 * 4);
    let summary: serde_json::Value = serde_json::from_slice(&status.stdout).unwrap();
    assert!(
        !summary["visible_instances"].as_array().unwrap().is_empty(),
        "{summary}"
    );

    let bad = Command::new(env!("CARGO_BIN_EXE_ieve"))
        .args(["render", "--scene", "/nonexistent/x.glb", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("x.annotation.json"));
}

#[test]
fn ieve_scenes_sheet_draws_a_row_per_goal_instance() {
    let out = tmp_dir("cli-sheet");
    let scene = repo().join("scenes/smoke/smoke-001.glb");
    let run = |views: &str, file: &str| {
        Command::new(env!("CARGO_BIN_EXE_ieve"))
            .args(["scenes", "sheet", "--scene"])
            .arg(&scene)
            .arg("--episodes")
            .arg(repo().join("scenes/smoke/episodes/smoke"))
            .args(["--views", views, "--out"])
            .arg(out.join(file))
            .output()
            .unwrap()
    };
    let ok = run("2", "sheet.png");
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    let a = load_scene(&scene).unwrap().annotation;
    let goals = a.instances.iter().filter(|i| i.category.is_some()).count();
    let img = image::open(out.join("sheet.png")).unwrap();
    // Two goal images (256 px + 4 px gap) and an agent view (192 + 4) across; a 20 px label,
    // a 256 px row and a gap down per instance (every smoke-001 goal instance has a goal).
    assert_eq!(img.width(), 2 * (256 + 4) + 192 + 4);
    assert_eq!(img.height() as usize, goals * (20 + 256 + 4));
    // Not a blank canvas: the tiles hold renders.
    let rgb = img.to_rgb8();
    let lit = rgb.pixels().filter(|p| p.0.iter().any(|&c| c > 80)).count();
    assert!(
        lit * 3 > (rgb.width() * rgb.height()) as usize,
        "{lit} lit pixels"
    );
    let jpeg = run("1", "sheet.jpg");
    assert!(jpeg.status.success());
    assert!(
        std::fs::read(out.join("sheet.jpg"))
            .unwrap()
            .starts_with(&[0xff, 0xd8])
    );
    let bad = run("0", "none.png");
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--views"));
}
