//! Renderer tests on whatever adapter the machine has (lavapipe in CI). Without an adapter
//! every test that renders fails with the install hint.

mod support;

use glam::{Mat4, Vec3};
use ieve_scenes::SceneBuilder;
use ieve_sim::render::{CameraPreset, NEAR_M, SHADER_SOURCES, SOFTWARE_RENDERER_HINT};
use ieve_sim::{
    BackendChoice, BenchOptions, CameraSpec, CameraView, Frame, RenderError, RendererOptions,
    bench, camera_pose,
};
use support::*;

fn wide_range(mut camera: CameraSpec) -> CameraSpec {
    camera.depth_min_m = NEAR_M;
    camera.depth_max_m = 50.0;
    camera
}

/// Pixels spread over the image, corners included.
fn probe_pixels(camera: &CameraSpec) -> Vec<(u32, u32)> {
    let (w, h) = (camera.width_px, camera.height_px);
    vec![
        (w / 2, h / 2),
        (0, 0),
        (w - 1, 0),
        (0, h - 1),
        (w - 1, h - 1),
        (w / 5, h * 3 / 4),
        (w * 4 / 5, h / 7),
        (17, h / 2 + 33),
    ]
}

/// Checks every probe pixel against the analytic depth to the wall plane; returns max error.
fn check_wall_depth(frame: &Frame, camera: &CameraSpec, pose: Mat4) -> f32 {
    let mut worst = 0.0f32;
    for (col, row) in probe_pixels(camera) {
        let want = depth_to_z_plane(camera, pose, col as f32, row as f32, WALL_Z_M);
        let got = frame.depth_at(col, row);
        assert!(
            (got - want).abs() < 0.01,
            "pixel ({col}, {row}): depth {got} m, analytic {want} m"
        );
        assert_eq!(
            frame.instance_at(col, row),
            0,
            "pixel ({col}, {row}) is wall"
        );
        worst = worst.max((got - want).abs());
    }
    worst
}

#[test]
fn adapter_exists() {
    let r = renderer();
    let info = r.adapter_info();
    assert!(!info.name.is_empty());
    eprintln!(
        "adapter: {} ({:?}, {:?})",
        info.name, info.backend, info.device_type
    );
}

#[test]
fn no_adapter_error_names_the_install_command() {
    let e = RenderError::NoAdapter {
        tried: "nothing".into(),
    };
    assert!(e.to_string().contains(SOFTWARE_RENDERER_HINT));
    assert!(SOFTWARE_RENDERER_HINT.contains("apt-get install -y mesa-vulkan-drivers libvulkan1"));
}

#[test]
fn depth_matches_the_pinhole_model_on_a_wall() {
    let mut r = renderer();
    let scene = r.upload(&wall_scene()).expect("upload");
    // Off-axis pose: turned, tilted and shifted, so the wall is oblique to the optical axis.
    let pose = camera_pose(Vec3::new(1.5, 4.0, 0.4), 0.35, -0.2);
    for camera in [CameraSpec::agent(), CameraSpec::goal(100.0)] {
        let camera = wide_range(camera);
        let frame = r.render(&scene, &camera, pose, true).expect("render");
        assert_eq!(
            (frame.width, frame.height),
            (camera.width_px, camera.height_px)
        );
        let worst = check_wall_depth(&frame, &camera, pose);
        eprintln!(
            "{}×{}: worst depth error {worst:e} m",
            camera.width_px, camera.height_px
        );
    }
}

#[test]
fn camera_presets_image_a_known_point_where_their_intrinsics_say() {
    let mut r = renderer();
    let scene = r.upload(&wall_scene()).expect("upload");
    // The box's front face straight ahead of the camera's position, the camera turned 30° to
    // the left: the face is 30° right of the optical axis, inside the release's 79° field and
    // outside the challenge's 42°.
    let eye = Vec3::new(0.0, 1.0, 0.0);
    let pose = camera_pose(eye, 30f32.to_radians(), 0.0);
    let point = Vec3::new(0.0, 1.0, BOX_MAX.z);
    let in_camera = pose.inverse().transform_point3(point);
    for preset in CameraPreset::ALL {
        let camera = preset.spec();
        let frame = r.render(&scene, &camera, pose, false).expect("render");
        assert_eq!((frame.width, frame.height), (480, 640), "{}", preset.name());
        let (col, row) = camera.project_px(in_camera).expect("in front");
        // Known intrinsics: f = (W/2)/tan(hfov/2), principal point ((W-1)/2, (H-1)/2).
        let f = 240.0 / (camera.hfov_deg.to_radians() / 2.0).tan();
        let want_col = 239.5 + f * 30f32.to_radians().tan();
        assert!(
            (col - want_col).abs() < 1e-2,
            "{}: col {col}",
            preset.name()
        );
        assert!((row - 319.5).abs() < 1e-2, "{}: row {row}", preset.name());
        let inside = col >= 0.0 && col < camera.width_px as f32;
        assert_eq!(
            inside,
            preset == CameraPreset::IeveRelease,
            "{}: col {col}",
            preset.name()
        );
        if inside {
            let (c, rw) = (col.round() as u32, row.round() as u32);
            assert_eq!(frame.instance_at(c, rw), BOX_ID, "{}", preset.name());
            let z = -in_camera.z;
            let got = frame.depth_at(c, rw);
            assert!(
                (got - z).abs() < 0.02,
                "{}: depth {got} vs {z}",
                preset.name()
            );
        }
    }
}

#[test]
fn box_face_has_its_depth_and_instance_id() {
    let mut r = renderer();
    let scene = r.upload(&wall_scene()).expect("upload");
    let camera = CameraSpec::agent();
    let pose = camera_pose(Vec3::new(0.25, 1.1, 0.3), -0.05, -0.05);
    let frame = r.render(&scene, &camera, pose, false).expect("render");
    // Pixels whose rays hit the box's front face (z = BOX_MAX.z) well inside its edges.
    let mut hits = 0;
    for row in (0..camera.height_px).step_by(7) {
        for col in (0..camera.width_px).step_by(7) {
            let z = depth_to_z_plane(&camera, pose, col as f32, row as f32, BOX_MAX.z);
            let ray = pose.transform_vector3(camera.pixel_ray(col as f32, row as f32));
            let p = pose.transform_point3(Vec3::ZERO) + ray * z;
            let margin = 0.02;
            if p.x > BOX_MIN.x + margin
                && p.x < BOX_MAX.x - margin
                && p.y > BOX_MIN.y + margin
                && p.y < BOX_MAX.y - margin
            {
                hits += 1;
                assert_eq!(frame.instance_at(col, row), BOX_ID, "pixel ({col}, {row})");
                let got = frame.depth_at(col, row);
                assert!((got - z).abs() < 0.01, "pixel ({col}, {row}): {got} vs {z}");
            }
        }
    }
    assert!(hits > 100, "the box covers only {hits} probed pixels");
    // Looking past the box at the wall: id 0.
    assert_eq!(frame.instance_at(2, 2), 0);
    assert!(frame.rgb.is_none());
}

#[test]
fn depth_is_clipped_and_misses_read_max() {
    let mut r = renderer();
    let scene = r.upload(&wall_scene()).expect("upload");
    let camera = CameraSpec::agent();
    // 0.3 m from the wall: closer than depth_min everywhere.
    let near = camera_pose(Vec3::new(5.0, 5.0, WALL_Z_M + 0.3), 0.0, 0.0);
    let f = r.render(&scene, &camera, near, false).expect("render");
    assert!(f.depth_m.iter().all(|&d| d == camera.depth_min_m));
    // 8 m from the wall: farther than depth_max.
    let far = camera_pose(Vec3::new(5.0, 5.0, WALL_Z_M + 8.0), 0.0, 0.0);
    let f = r.render(&scene, &camera, far, true).expect("render");
    assert!(f.depth_m.iter().all(|&d| d == camera.depth_max_m));
    assert!(
        f.rgb_at(240, 320).expect("rgb")[0] > 0,
        "the far wall is drawn in colour"
    );
    // Facing away from everything: no surface → max depth, id 0, black.
    let away = camera_pose(Vec3::new(0.0, 1.0, 0.0), std::f32::consts::PI, 0.0);
    let f = r.render(&scene, &camera, away, true).expect("render");
    assert!(f.depth_m.iter().all(|&d| d == camera.depth_max_m));
    assert!(f.instance.iter().all(|&i| i == 0));
    assert!(f.rgb.as_ref().expect("rgb").iter().all(|&c| c == 0));
    // A custom range clips at its own bounds.
    let mut custom = camera;
    custom.depth_max_m = 2.0;
    let f = r.render(&scene, &custom, far, false).expect("render");
    assert!(f.depth_m.iter().all(|&d| d == 2.0));
}

#[test]
fn lighting_is_lambert_plus_ambient_in_gamma_space() {
    let mut r = renderer();
    let scene = r.upload(&wall_scene()).expect("upload");
    let camera = CameraSpec::agent();
    // White texture. Wall normal +z: linear factor 0.45 + 0.6 · 0.4082, applied to the sRGB
    // texel as factor^(1/2.2).
    let pose = camera_pose(Vec3::new(5.0, 5.0, 0.0), 0.0, 0.0);
    let f = r.render(&scene, &camera, pose, true).expect("render");
    let want = 255.0 * (0.45f32 + 0.6 * 0.4082).powf(1.0 / 2.2);
    let got = f.rgb_at(240, 320).expect("rgb");
    for c in got {
        assert!((c as f32 - want).abs() <= 1.5, "{got:?} vs {want}");
    }
    // The box's top face (normal +y) seen from above is brighter: 0.45 + 0.6 · 0.8242.
    let above = camera_pose(
        (BOX_MIN + BOX_MAX) * 0.5 + Vec3::Y * 1.5,
        0.0,
        -std::f32::consts::FRAC_PI_2,
    );
    let f = r.render(&scene, &camera, above, true).expect("render");
    assert_eq!(f.instance_at(240, 320), BOX_ID);
    let want = 255.0 * (0.45f32 + 0.6 * 0.8242).powf(1.0 / 2.2);
    for c in f.rgb_at(240, 320).expect("rgb") {
        assert!((c as f32 - want).abs() <= 1.5, "{c} vs {want}");
    }
}

#[test]
fn render_into_reuses_the_frame_and_matches_render() {
    let mut r = renderer();
    let scene = r.upload(&house()).expect("upload");
    let poses = house_poses();
    let mut frame = Frame::default();
    for (i, want_rgb) in [(5, true), (40, false), (77, true)] {
        r.render_into(&scene, &CameraSpec::agent(), poses[i], want_rgb, &mut frame)
            .expect("render_into");
        let fresh = r
            .render(&scene, &CameraSpec::agent(), poses[i], want_rgb)
            .expect("render");
        assert_eq!(frame, fresh);
    }
    r.render_into(&scene, &CameraSpec::goal(90.0), poses[5], true, &mut frame)
        .expect("resize");
    assert_eq!(
        (frame.width, frame.height, frame.depth_m.len()),
        (512, 512, 512 * 512)
    );
    assert_eq!(frame.rgb.as_ref().map(Vec::len), Some(512 * 512 * 3));
}

#[test]
fn same_camera_twice_gives_identical_bytes() {
    let mut r = renderer();
    let scene = r.upload(&house()).expect("upload");
    let camera = CameraSpec::agent();
    let poses = house_poses();
    let a = r.render(&scene, &camera, poses[3], true).expect("render");
    let _ = r.render(&scene, &camera, poses[20], true).expect("render");
    let _ = r
        .render(&scene, &CameraSpec::goal(70.0), poses[3], false)
        .expect("render");
    let b = r.render(&scene, &camera, poses[3], true).expect("render");
    assert_eq!(frame_hash(&a), frame_hash(&b));
    assert_eq!(a, b);
    // A fresh renderer gives the same bytes too.
    let mut r2 = renderer();
    let scene2 = r2.upload(&house()).expect("upload");
    let c = r2.render(&scene2, &camera, poses[3], true).expect("render");
    assert_eq!(frame_hash(&a), frame_hash(&c));
    let other = r.render(&scene, &camera, poses[20], true).expect("render");
    assert_ne!(frame_hash(&a), frame_hash(&other));
}

#[test]
fn culling_on_and_off_give_identical_images() {
    let mut r = renderer();
    let house = house();
    let scene = r.upload(&house).expect("upload");
    let camera = CameraSpec::agent();
    let goal = CameraSpec::goal(110.0);
    let (mut drawn_on, mut drawn_off, mut halved) = (0u64, 0u64, 0);
    let mut instances_seen = std::collections::BTreeSet::new();
    for (i, pose) in house_poses().into_iter().enumerate() {
        let cam = if i % 5 == 0 { goal } else { camera };
        let want_rgb = i % 2 == 0;
        r.set_culling(true);
        let on = r.render(&scene, &cam, pose, want_rgb).expect("render");
        r.set_culling(false);
        let off = r.render(&scene, &cam, pose, want_rgb).expect("render");
        assert_eq!(off.drawn_triangles, scene.triangle_count());
        let bits = |f: &Frame| f.depth_m.iter().map(|d| d.to_bits()).collect::<Vec<_>>();
        assert!(
            bits(&on) == bits(&off),
            "pose {i}: depth differs with culling"
        );
        assert!(
            on.instance == off.instance,
            "pose {i}: ids differ with culling"
        );
        assert!(on.rgb == off.rgb, "pose {i}: colour differs with culling");
        drawn_on += on.drawn_triangles;
        drawn_off += off.drawn_triangles;
        if on.drawn_triangles * 2 <= off.drawn_triangles {
            halved += 1;
        }
        instances_seen.extend(on.instance.iter().copied());
    }
    eprintln!(
        "culling drew {:.1}% of the triangles; {halved} poses drew at most half",
        100.0 * drawn_on as f64 / drawn_off as f64
    );
    assert!(drawn_on * 2 < drawn_off, "culling should skip most rooms");
    assert!(halved > 10);
    // The poses see furniture in every room, and the lamp.
    for room in 0..6 {
        assert!(
            instances_seen
                .iter()
                .any(|&i| i / 10 == room && i % 10 != 0),
            "no furniture of room {room} seen"
        );
    }
    assert!(instances_seen.contains(&99));
}

#[test]
fn portal_culling_skips_rooms_behind_walls() {
    let r = renderer();
    let scene = r.upload(&house()).expect("upload");
    let camera = CameraSpec::agent();
    // In room 0 near its front wall, facing the wall shared with room 3 (no door there).
    let o = room_origin(0);
    let pose = camera_pose(Vec3::new(o.x + 0.6, 1.31, o.y + 3.0), 0.0, 0.0);
    let visible = scene.visible_cells(&camera, pose);
    assert!(visible[0]);
    assert!(!visible[3] && !visible[4], "{visible:?}");
}

#[test]
fn batch_matches_single_renders() {
    let mut r = renderer();
    let scene = r.upload(&house()).expect("upload");
    let poses = house_poses();
    let views = [
        CameraView {
            camera: CameraSpec::agent(),
            world_from_camera: poses[1],
        },
        CameraView {
            camera: CameraSpec::goal(80.0),
            world_from_camera: poses[9],
        },
        CameraView {
            camera: CameraSpec::agent(),
            world_from_camera: poses[30],
        },
    ];
    for want_rgb in [true, false] {
        let batch = r.render_batch(&scene, &views, want_rgb).expect("batch");
        assert_eq!(batch.len(), 3);
        for (v, b) in views.iter().zip(&batch) {
            let single = r
                .render(&scene, &v.camera, v.world_from_camera, want_rgb)
                .expect("render");
            assert_eq!(&single, b);
        }
    }
    assert!(r.render_batch(&scene, &[], true).expect("empty").is_empty());
}

#[test]
fn depth_only_pass_matches_the_colour_pass() {
    let mut r = renderer();
    let scene = r.upload(&house()).expect("upload");
    let camera = CameraSpec::agent();
    for pose in house_poses().into_iter().step_by(11) {
        let rgbd = r.render(&scene, &camera, pose, true).expect("render");
        let d = r.render(&scene, &camera, pose, false).expect("render");
        assert!(rgbd.rgb.is_some() && d.rgb.is_none());
        assert_eq!(rgbd.instance, d.instance);
        let diff = rgbd
            .depth_m
            .iter()
            .zip(&d.depth_m)
            .filter(|(a, b)| a.to_bits() != b.to_bits())
            .count();
        assert_eq!(diff, 0, "{diff} pixels differ in depth");
    }
}

#[test]
fn gl_backend_renders_depth_and_ids_too() {
    let options = RendererOptions {
        backend: BackendChoice::Gl,
        ..Default::default()
    };
    let mut r = renderer_with(&options);
    assert_eq!(r.adapter_info().backend, wgpu::Backend::Gl);
    let scene = r.upload(&wall_scene()).expect("upload");
    let pose = camera_pose(Vec3::new(1.5, 4.0, 0.4), 0.35, -0.2);
    let camera = wide_range(CameraSpec::agent());
    for want_rgb in [true, false] {
        let frame = r.render(&scene, &camera, pose, want_rgb).expect("render");
        check_wall_depth(&frame, &camera, pose);
    }
    let pose = camera_pose(Vec3::new(0.25, 1.1, 0.3), -0.05, -0.05);
    let frame = r
        .render(&scene, &CameraSpec::agent(), pose, true)
        .expect("render");
    let (c, rw) = CameraSpec::agent()
        .project_px(pose.inverse().transform_point3((BOX_MIN + BOX_MAX) * 0.5))
        .expect("box in front");
    assert_eq!(
        frame.instance_at(c.round() as u32, rw.round() as u32),
        BOX_ID
    );
}

#[test]
fn bad_inputs_are_errors() {
    let mut r = renderer();
    let mut builder = SceneBuilder::new();
    let mut g = Geometry::default();
    g.cuboid(Vec3::ZERO, Vec3::ONE, 0, 1);
    builder.add_vertices(&g.vertices, &g.indices);
    let mut bad = builder.finish("bad", annotation("bad"));
    bad.indices[4] = 10_000;
    assert!(matches!(r.upload(&bad), Err(RenderError::InvalidScene(_))));
    bad.indices[4] = 0;
    bad.vertices[0].texture = 3;
    bad.textures.push(texture(0, [0; 3], [255; 3], 8));
    let e = r.upload(&bad).err().expect("texture out of range");
    assert!(e.to_string().contains("texture 3"), "{e}");

    let scene = r.upload(&wall_scene()).expect("upload");
    let mut camera = CameraSpec::agent();
    camera.hfov_deg = 0.0;
    assert!(matches!(
        r.render(&scene, &camera, Mat4::IDENTITY, true),
        Err(RenderError::InvalidCamera(_))
    ));
    let mut other = renderer();
    assert!(matches!(
        other.render(&scene, &CameraSpec::agent(), Mat4::IDENTITY, true),
        Err(RenderError::ForeignScene)
    ));
}

#[test]
fn scene_without_textures_or_cells_renders() {
    let mut r = renderer();
    let mut scene = wall_scene();
    scene.textures.clear();
    scene.cells.clear();
    let gpu = r.upload(&scene).expect("upload");
    let camera = wide_range(CameraSpec::agent());
    let pose = camera_pose(Vec3::new(1.5, 4.0, 0.4), 0.35, -0.2);
    let f = r.render(&gpu, &camera, pose, true).expect("render");
    check_wall_depth(&f, &camera, pose);
    let empty = SceneBuilder::new().finish("empty", annotation("empty"));
    let gpu = r.upload(&empty).expect("upload empty");
    let f = r.render(&gpu, &camera, pose, true).expect("render empty");
    assert_eq!(f.drawn_triangles, 0);
    assert!(f.depth_m.iter().all(|&d| d == camera.depth_max_m));
}

#[test]
fn bench_report_is_sane() {
    let house = house();
    let poses: Vec<Mat4> = house_poses().into_iter().step_by(17).collect();
    let options = BenchOptions {
        repeats: 1,
        threads: 2,
        ..Default::default()
    };
    let report = bench(&house, &poses, &options).expect("bench");
    assert_eq!(report.poses, poses.len());
    assert_eq!(report.total_triangles, house.triangle_count() as u64);
    assert!(report.agent_drawn_triangles_mean > 0.0);
    assert!(report.agent_drawn_triangles_max <= report.total_triangles);
    for fps in [
        report.agent_rgbd_fps_process,
        report.agent_rgbd_fps_machine,
        report.agent_depth_fps_process,
        report.agent_depth_fps_machine,
        report.goal_rgbd_fps_process,
    ] {
        assert!(fps.is_finite() && fps > 0.0, "{report:?}");
    }
    assert!(bench(&house, &[], &options).is_err());
}

/// Timing on the test house (release build):
/// `cargo test --release -p ieve-sim --test render -- --ignored --nocapture`.
#[test]
#[ignore]
fn bench_test_house() {
    let house = house();
    let poses = house_poses();
    let report = bench(&house, &poses, &BenchOptions::default()).expect("bench");
    println!(
        "{}",
        serde_json::to_string_pretty(&report).expect("report serialises")
    );
}

#[test]
fn every_shader_validates_with_naga() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/src/render/shaders");
    let mut on_disk: Vec<String> = std::fs::read_dir(dir)
        .expect("shader dir")
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".wgsl"))
        .collect();
    on_disk.sort();
    let mut listed: Vec<String> = SHADER_SOURCES.iter().map(|(n, _)| n.to_string()).collect();
    listed.sort();
    assert_eq!(on_disk, listed, "SHADER_SOURCES must list every .wgsl file");
    for (name, source) in SHADER_SOURCES {
        let module = naga::front::wgsl::parse_str(source)
            .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::empty(),
        )
        .validate(&module)
        .unwrap_or_else(|e| panic!("{name}: {}", e.emit_to_string(source)));
    }
}
