//! The robot's motion: action scaling and clipping, Habitat's step order, collisions, sliding,
//! no tunnelling, low obstacles stepped over, determinism.

use glam::{Vec2, Vec3};
use ieve_scenes::annotation::Annotation;
use ieve_scenes::{Scene, SceneBuilder, Vertex};
use ieve_sim::physics::{EmbodimentSpec, Physics, RobotState, VelocityAction};

/// An axis-aligned box as 12 outward-facing triangles.
fn add_box(b: &mut SceneBuilder, min: Vec3, max: Vec3) {
    let c = |x: usize, y: usize, z: usize| {
        Vec3::new([min.x, max.x][x], [min.y, max.y][y], [min.z, max.z][z])
    };
    let faces = [
        [c(0, 0, 0), c(0, 0, 1), c(0, 1, 1), c(0, 1, 0)],
        [c(1, 0, 0), c(1, 1, 0), c(1, 1, 1), c(1, 0, 1)],
        [c(0, 0, 0), c(1, 0, 0), c(1, 0, 1), c(0, 0, 1)],
        [c(0, 1, 0), c(0, 1, 1), c(1, 1, 1), c(1, 1, 0)],
        [c(0, 0, 0), c(0, 1, 0), c(1, 1, 0), c(1, 0, 0)],
        [c(0, 0, 1), c(1, 0, 1), c(1, 1, 1), c(0, 1, 1)],
    ];
    for f in faces {
        let n = (f[1] - f[0]).cross(f[2] - f[0]).normalize();
        let v: Vec<Vertex> = f
            .iter()
            .map(|&position| Vertex {
                position,
                normal: n,
                uv: Vec2::ZERO,
                texture: 0,
                instance: 0,
                light: Vertex::default_light(n),
            })
            .collect();
        b.add_vertices(&v, &[0, 1, 2, 0, 2, 3]);
    }
}

/// A floor slab, a thin wall (1 cm) across z = −2 and a rug-height box (5 cm) at z = +2.
fn test_scene() -> Scene {
    let mut b = SceneBuilder::new();
    add_box(
        &mut b,
        Vec3::new(-10.0, -0.1, -10.0),
        Vec3::new(10.0, 0.0, 10.0),
    );
    add_box(
        &mut b,
        Vec3::new(-10.0, 0.0, -2.01),
        Vec3::new(10.0, 2.5, -2.0),
    );
    add_box(&mut b, Vec3::new(-1.0, 0.0, 1.5), Vec3::new(1.0, 0.05, 2.5));
    b.finish("t", Annotation::empty("t"))
}

fn forward(linear: f32, angular: f32) -> VelocityAction {
    VelocityAction {
        linear_velocity: linear,
        angular_velocity: angular,
        ..Default::default()
    }
}

#[test]
fn full_speed_moves_0_35_m_along_the_old_heading_then_turns() {
    let p = Physics::new(&test_scene(), &EmbodimentSpec::default()).unwrap();
    let mut s = RobotState {
        position: Vec3::ZERO,
        yaw_rad: 0.0,
        pitch_rad: 0.0,
    };
    let out = p.step(&mut s, &forward(1.0, 1.0)).unwrap();
    assert!(!out.collided && !out.stop && out.clipped == 0);
    assert!(
        (s.position - Vec3::new(0.0, 0.0, -0.35)).length() < 1e-4,
        "{}",
        s.position
    );
    assert!((s.yaw_rad - 60f32.to_radians()).abs() < 1e-5);
    // Next step moves along the new heading (60° left of −z: towards −x, −z).
    let before = s.position;
    p.step(&mut s, &forward(1.0, 0.0)).unwrap();
    let d = s.position - before;
    assert!(
        (d - Vec3::new(-0.35 * 60f32.to_radians().sin(), 0.0, -0.35 * 0.5)).length() < 1e-4,
        "{d}"
    );
}

#[test]
fn action_scaling_has_no_reverse_and_clips_out_of_range_values() {
    let p = Physics::new(&test_scene(), &EmbodimentSpec::default()).unwrap();
    let mut s = RobotState {
        position: Vec3::ZERO,
        yaw_rad: 0.0,
        pitch_rad: 0.0,
    };
    p.step(&mut s, &forward(-1.0, 0.0)).unwrap();
    assert_eq!(s.position, Vec3::ZERO, "linear −1 maps to 0 m");
    p.step(&mut s, &forward(0.0, 0.0)).unwrap();
    assert!(
        (s.position.z + 0.175).abs() < 1e-4,
        "linear 0 maps to half speed: {}",
        s.position
    );
    let mut a = RobotState {
        position: Vec3::ZERO,
        yaw_rad: 0.0,
        pitch_rad: 0.0,
    };
    let mut b = a;
    let out = p.step(&mut a, &forward(5.0, -3.0)).unwrap();
    assert_eq!(out.clipped, 2);
    p.step(&mut b, &forward(1.0, -1.0)).unwrap();
    assert_eq!(a, b, "clipped values act like ±1");
    // Pitch: ±60° per step within [−1.57, 0.43].
    let mut c = RobotState {
        position: Vec3::ZERO,
        yaw_rad: 0.0,
        pitch_rad: 0.0,
    };
    let up = VelocityAction {
        camera_pitch_velocity: 1.0,
        linear_velocity: -1.0,
        ..Default::default()
    };
    p.step(&mut c, &up).unwrap();
    assert!((c.pitch_rad - 0.43).abs() < 1e-6);
    let down = VelocityAction {
        camera_pitch_velocity: -1.0,
        linear_velocity: -1.0,
        ..Default::default()
    };
    for _ in 0..3 {
        p.step(&mut c, &down).unwrap();
    }
    assert!((c.pitch_rad + 1.57).abs() < 1e-6);
}

#[test]
fn stop_and_non_finite_actions() {
    let p = Physics::new(&test_scene(), &EmbodimentSpec::default()).unwrap();
    let mut s = RobotState {
        position: Vec3::ZERO,
        yaw_rad: 0.0,
        pitch_rad: 0.0,
    };
    let out = p
        .step(
            &mut s,
            &VelocityAction {
                velocity_stop: 0.5,
                linear_velocity: 1.0,
                ..Default::default()
            },
        )
        .unwrap();
    assert!(out.stop);
    assert_eq!(s.position, Vec3::ZERO);
    let e = p.step(&mut s, &forward(f32::NAN, 0.0)).unwrap_err();
    assert_eq!(e.field, "linear_velocity");
    assert!(e.to_string().contains("linear_velocity"));
    let e = p
        .step(
            &mut s,
            &VelocityAction {
                camera_pitch_velocity: f32::INFINITY,
                ..Default::default()
            },
        )
        .unwrap_err();
    assert_eq!(e.field, "camera_pitch_velocity");
    assert_eq!(
        s,
        RobotState {
            position: Vec3::ZERO,
            yaw_rad: 0.0,
            pitch_rad: 0.0
        }
    );
}

#[test]
fn no_tunnelling_through_a_thin_wall_at_full_speed() {
    let p = Physics::new(&test_scene(), &EmbodimentSpec::default()).unwrap();
    let mut s = RobotState {
        position: Vec3::new(0.3, 0.0, -0.2),
        yaw_rad: 0.0,
        pitch_rad: 0.0,
    };
    let mut collided = 0;
    for _ in 0..40 {
        let out = p.step(&mut s, &forward(1.0, 0.0)).unwrap();
        collided += out.collided as u32;
        assert!(
            s.position.z > -2.0 + 0.17 - 1e-3,
            "the body entered the wall: {}",
            s.position
        );
    }
    assert!(
        collided > 30,
        "pushing into a wall must be flagged as a collision"
    );
    assert!(
        s.position.z < -2.0 + 0.17 + 0.03,
        "stopped short of the wall: {}",
        s.position
    );
    assert!(!p.is_colliding_at(s.position));
}

#[test]
fn slides_along_a_wall_by_default_and_not_when_sliding_is_off() {
    // Heading 45° into the wall: yaw +45° faces (−x, −z).
    let start = RobotState {
        position: Vec3::new(0.0, 0.0, -1.7),
        yaw_rad: 45f32.to_radians(),
        pitch_rad: 0.0,
    };
    let slide = Physics::new(&test_scene(), &EmbodimentSpec::default()).unwrap();
    let mut s = start;
    for _ in 0..10 {
        slide.step(&mut s, &forward(1.0, 0.0)).unwrap();
    }
    assert!(s.position.z > -2.0 + 0.17 - 1e-3);
    assert!(
        s.position.x < -1.0,
        "sliding carries the body along the wall: {}",
        s.position
    );

    let stick = Physics::new(
        &test_scene(),
        &EmbodimentSpec {
            sliding: false,
            ..EmbodimentSpec::default()
        },
    )
    .unwrap();
    let mut s = start;
    for _ in 0..10 {
        stick.step(&mut s, &forward(1.0, 0.0)).unwrap();
    }
    assert!(s.position.z > -2.0 + 0.17 - 1e-3);
    assert!(
        s.position.x > -0.4,
        "without sliding the body stays where it hit: {}",
        s.position
    );
}

#[test]
fn obstacles_below_the_climb_height_do_not_block() {
    let p = Physics::new(&test_scene(), &EmbodimentSpec::default()).unwrap();
    let mut s = RobotState {
        position: Vec3::new(0.0, 0.0, 0.5),
        yaw_rad: std::f32::consts::PI,
        pitch_rad: 0.0,
    };
    for _ in 0..10 {
        let out = p.step(&mut s, &forward(1.0, 0.0)).unwrap();
        assert!(!out.collided);
    }
    assert!((s.position.z - 4.0).abs() < 1e-3, "{}", s.position);
    assert_eq!(s.position.y, 0.0, "the body stays on its floor");
}

#[test]
fn same_actions_give_identical_trajectories() {
    let p = Physics::new(&test_scene(), &EmbodimentSpec::default()).unwrap();
    let run = || {
        let mut s = RobotState {
            position: Vec3::new(0.2, 0.0, 0.1),
            yaw_rad: 0.3,
            pitch_rad: 0.0,
        };
        let mut traj = Vec::new();
        for k in 0..60 {
            let a = forward(
                ((k * 37) % 11) as f32 / 5.0 - 1.0,
                ((k * 13) % 7) as f32 / 3.0 - 1.0,
            );
            p.step(&mut s, &a).unwrap();
            traj.push(s);
        }
        traj
    };
    assert_eq!(run(), run());
}

/// A long random walk through a generated house never leaves the rooms or ends inside geometry
/// (walls are single-sided faces in the mesh: the collision must hold from both sides).
#[test]
fn random_walk_in_a_generated_house_stays_inside_and_free() {
    let dir = std::env::temp_dir().join(format!("ieve-physics-walk-{}", std::process::id()));
    let w =
        ieve_scenes::splits::write_house(&dir, "walk", 4, &ieve_scenes::house::HouseSpec::smoke())
            .unwrap();
    let scene = ieve_scenes::load_scene(&w.glb).unwrap();
    let p = Physics::new(&scene, &EmbodimentSpec::default()).unwrap();
    let a = &scene.annotation;
    let (spot, yaw) = a.standing_spot(&a.rooms[0]);
    let mut s = RobotState {
        position: Vec3::new(spot.x, 0.0, spot.y),
        yaw_rad: yaw,
        pitch_rad: 0.0,
    };
    assert!(!p.is_colliding_at(s.position), "the standing spot is free");
    let mut x = 0x2545_f491_4f6c_dd1du64;
    let mut rand = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
    };
    let margin = a
        .doorways
        .first()
        .map_or(0.1, |d| d.thickness_m * 0.5 + 0.01);
    let (mut collisions, mut rooms_seen) = (0, std::collections::BTreeSet::new());
    for _ in 0..3000 {
        let out = p.step(&mut s, &forward(rand(), rand())).unwrap();
        collisions += out.collided as u32;
        assert!(
            !p.is_colliding_at(s.position),
            "inside geometry at {}",
            s.position
        );
        let inside = a.rooms.iter().find(|r| {
            let (lo, hi) = r
                .polygon
                .iter()
                .fold((Vec2::MAX, Vec2::MIN), |(l, h), q| (l.min(*q), h.max(*q)));
            s.position.x > lo.x - margin
                && s.position.x < hi.x + margin
                && s.position.z > lo.y - margin
                && s.position.z < hi.y + margin
        });
        let room = inside.unwrap_or_else(|| panic!("left the house at {}", s.position));
        rooms_seen.insert(room.id);
    }
    assert!(
        collisions > 50,
        "a random walk in a furnished house bumps into things ({collisions})"
    );
    eprintln!("random walk: {collisions} collisions, rooms visited {rooms_seen:?}");
}
