//! Navigation grid and geodesic distance tests: hand-built layouts with values worked out by
//! hand (open room, a wall with a doorway, an L-shaped corridor, gaps, islands), and the
//! generated houses (every room reachable from every other).

#![expect(
    clippy::disallowed_methods,
    reason = "tests: JSON typed here or written by our own code, not a user's file"
)]

mod support;

use std::path::PathBuf;
use std::time::Instant;

use glam::{Mat4, Vec2, Vec3};
use ieve_scenes::{Annotation, Scene, SceneBuilder, Vertex};
use ieve_sim::nav::{NavError, NavGrid, NavSpec, SplitMix64};

// ---------------------------------------------------------------------------------------------
// Hand-built scenes.

fn annotation(name: &str) -> Annotation {
    Annotation::empty(name)
}

#[derive(Default)]
struct Layout {
    vertices: Vec<Vertex>,
    indices: Vec<u32>,
}

impl Layout {
    fn quad(&mut self, corners: [Vec3; 4], normal: Vec3) {
        let base = self.vertices.len() as u32;
        for p in corners {
            self.vertices.push(Vertex {
                position: p,
                normal,
                uv: Vec2::ZERO,
                texture: 0,
                instance: 0,
                light: Vertex::default_light(normal),
            });
        }
        self.indices
            .extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
    }

    /// A floor rectangle [x0, x1] × [z0, z1] at height y, facing up.
    fn floor(&mut self, x0: f32, z0: f32, x1: f32, z1: f32, y: f32) -> &mut Self {
        self.quad(
            [
                Vec3::new(x0, y, z0),
                Vec3::new(x0, y, z1),
                Vec3::new(x1, y, z1),
                Vec3::new(x1, y, z0),
            ],
            Vec3::Y,
        );
        self
    }

    /// An axis-aligned box (all six faces).
    fn block(&mut self, min: Vec3, max: Vec3) -> &mut Self {
        let (a, b) = (min, max);
        let c = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
        self.quad(
            [
                c(b.x, a.y, a.z),
                c(b.x, b.y, a.z),
                c(b.x, b.y, b.z),
                c(b.x, a.y, b.z),
            ],
            Vec3::X,
        );
        self.quad(
            [
                c(a.x, a.y, a.z),
                c(a.x, a.y, b.z),
                c(a.x, b.y, b.z),
                c(a.x, b.y, a.z),
            ],
            Vec3::NEG_X,
        );
        self.quad(
            [
                c(a.x, b.y, a.z),
                c(a.x, b.y, b.z),
                c(b.x, b.y, b.z),
                c(b.x, b.y, a.z),
            ],
            Vec3::Y,
        );
        self.quad(
            [
                c(a.x, a.y, a.z),
                c(b.x, a.y, a.z),
                c(b.x, a.y, b.z),
                c(a.x, a.y, b.z),
            ],
            Vec3::NEG_Y,
        );
        self.quad(
            [
                c(a.x, a.y, b.z),
                c(b.x, a.y, b.z),
                c(b.x, b.y, b.z),
                c(a.x, b.y, b.z),
            ],
            Vec3::Z,
        );
        self.quad(
            [
                c(a.x, a.y, a.z),
                c(a.x, b.y, a.z),
                c(b.x, b.y, a.z),
                c(b.x, a.y, a.z),
            ],
            Vec3::NEG_Z,
        );
        self
    }

    /// A wall of zero thickness in the plane x = `x`, over z in [z0, z1], y in [0, 2.5].
    fn sheet_x(&mut self, x: f32, z0: f32, z1: f32) -> &mut Self {
        self.quad(
            [
                Vec3::new(x, 0.0, z0),
                Vec3::new(x, 2.5, z0),
                Vec3::new(x, 2.5, z1),
                Vec3::new(x, 0.0, z1),
            ],
            Vec3::X,
        );
        self
    }

    /// Walls 0.1 m thick and 2.5 m high just outside the rectangle [x0, x1] × [z0, z1].
    fn walls_around(&mut self, x0: f32, z0: f32, x1: f32, z1: f32) -> &mut Self {
        let (t, h) = (0.1, 2.5);
        self.block(Vec3::new(x0 - t, 0.0, z0 - t), Vec3::new(x1 + t, h, z0));
        self.block(Vec3::new(x0 - t, 0.0, z1), Vec3::new(x1 + t, h, z1 + t));
        self.block(Vec3::new(x0 - t, 0.0, z0), Vec3::new(x0, h, z1));
        self.block(Vec3::new(x1, 0.0, z0), Vec3::new(x1 + t, h, z1));
        self
    }

    fn scene(&self, name: &str) -> Scene {
        let mut b = SceneBuilder::new();
        b.begin_cell(name, None);
        b.add_vertices(&self.vertices, &self.indices);
        b.finish(name, annotation(name))
    }
}

fn build(scene: &Scene) -> NavGrid {
    match NavGrid::build(scene, &NavSpec::default()) {
        Ok(g) => g,
        Err(e) => panic!("nav grid of {}: {e}", scene.name),
    }
}

fn p(x: f32, z: f32) -> Vec3 {
    Vec3::new(x, 0.0, z)
}

/// An empty 10 × 10 m room with walls.
fn open_room() -> Scene {
    Layout::default()
        .floor(0.0, 0.0, 10.0, 10.0, 0.0)
        .walls_around(0.0, 0.0, 10.0, 10.0)
        .scene("open-room")
}

/// A 10 × 6 m room split at x = 5 by a wall 0.1 m thick, with a doorway of `door_m` centred
/// at z = 3 (none when 0).
fn split_room(door_m: f32) -> Scene {
    let mut l = Layout::default();
    l.floor(0.0, 0.0, 10.0, 6.0, 0.0)
        .walls_around(0.0, 0.0, 10.0, 6.0);
    let (x0, x1) = (4.95, 5.05);
    if door_m > 0.0 {
        let (za, zb) = (3.0 - door_m / 2.0, 3.0 + door_m / 2.0);
        l.block(Vec3::new(x0, 0.0, 0.0), Vec3::new(x1, 2.5, za));
        l.block(Vec3::new(x0, 0.0, zb), Vec3::new(x1, 2.5, 6.0));
        // The lintel over the door, above the agent.
        l.block(Vec3::new(x0, 2.0, za), Vec3::new(x1, 2.5, zb));
    } else {
        l.block(Vec3::new(x0, 0.0, 0.0), Vec3::new(x1, 2.5, 6.0));
    }
    l.scene(&format!("split-{door_m}"))
}

// ---------------------------------------------------------------------------------------------
// Analytic path lengths.

/// Shortest path from `s` to `g` that bends around the point `c`, kept `rho` away from it
/// (tangent, arc, tangent); `s` and `g` must see each other only around `c`.
fn around_corner(s: Vec2, c: Vec2, g: Vec2, rho: f32) -> f32 {
    let (ds, dg) = (s.distance(c), g.distance(c));
    let tangent = |d: f32| (d * d - rho * rho).sqrt();
    // Turn of the undilated path at c, plus the angle each tangent leans away from c.
    let turn = std::f32::consts::PI - (s - c).angle_to(g - c).abs();
    let arc = turn + (rho / ds).asin() + (rho / dg).asin();
    tangent(ds) + tangent(dg) + rho * arc
}

fn relative_error(got: f32, want: f32) -> f32 {
    (got - want).abs() / want
}

// ---------------------------------------------------------------------------------------------
// Spec.

#[test]
fn spec_defaults_are_the_stretch_and_validate() {
    let s = NavSpec::default();
    assert_eq!(
        (s.cell_m, s.agent_radius_m, s.agent_height_m, s.max_climb_m),
        (0.05, 0.17, 1.41, 0.10)
    );
    assert_eq!(s.floor_y_m, None);
    s.validate().expect("defaults are valid");
    let json = serde_json::to_string(&s).expect("serialises");
    let back: NavSpec = serde_json::from_str(&json).expect("parses");
    assert_eq!(back, s);
    // Older specs without the snap radius still parse.
    let old: NavSpec = serde_json::from_str(
        r#"{"cell_m":0.05,"agent_radius_m":0.17,"agent_height_m":1.41,"max_climb_m":0.1}"#,
    )
    .expect("parses");
    assert_eq!(old, s);
}

#[test]
fn invalid_specs_and_scenes_are_reported_with_context() {
    let bad = NavSpec {
        cell_m: 0.0,
        ..NavSpec::default()
    };
    let e = bad.validate().expect_err("zero cells");
    assert!(
        matches!(
            e,
            NavError::InvalidSpec {
                field: "cell_m",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("cell_m"), "{e}");
    let bad = NavSpec {
        agent_height_m: 0.05,
        ..NavSpec::default()
    };
    assert!(matches!(
        bad.validate(),
        Err(NavError::InvalidSpec {
            field: "agent_height_m",
            ..
        })
    ));
    assert!(NavGrid::build(&open_room(), &bad).is_err());

    let empty = Layout::default().scene("nothing");
    let e = NavGrid::build(&empty, &NavSpec::default()).expect_err("empty");
    assert!(matches!(e, NavError::EmptyScene { .. }));
    assert!(e.to_string().contains("nothing"), "{e}");

    let walls_only = Layout::default().sheet_x(1.0, 0.0, 2.0).scene("walls-only");
    let e = NavGrid::build(&walls_only, &NavSpec::default()).expect_err("no floor");
    assert!(matches!(e, NavError::NoUpwardSurface { .. }), "{e}");

    let high = NavSpec {
        floor_y_m: Some(3.0),
        ..NavSpec::default()
    };
    let e = NavGrid::build(&open_room(), &high).expect_err("no floor at 3 m");
    assert!(matches!(e, NavError::NoFloor { .. }), "{e}");
}

// ---------------------------------------------------------------------------------------------
// Cells.

#[test]
fn open_room_cells_keep_the_clearance() {
    let grid = build(&open_room());
    assert!(
        grid.floor_y_m().abs() < 1e-6,
        "floor at {}",
        grid.floor_y_m()
    );
    // Exact clearance: navigable where the cell centre is at least 0.17 m off the wall face.
    assert!(grid.is_navigable(p(5.0, 5.0)));
    assert!(grid.is_navigable(p(0.26, 5.0)));
    assert!(
        !grid.is_navigable(p(0.14, 5.0)),
        "cell centre 0.125 m off the wall"
    );
    assert!(
        grid.is_navigable(p(0.15, 5.0)),
        "cell centre 0.175 m off the wall"
    );
    assert!(!grid.is_navigable(p(9.85, 5.0)));
    assert!(!grid.is_navigable(p(-0.05, 5.0)), "inside the wall");
    assert!(!grid.is_navigable(p(20.0, 5.0)), "outside the grid");
    assert_eq!(grid.islands().len(), 1);
    let side_m = grid.navigable_area_m2().sqrt();
    assert!(
        (side_m - (10.0 - 2.0 * 0.17)).abs() < 0.06,
        "navigable square side {side_m} m"
    );
    // Island radius: half the diagonal of the navigable square.
    let want = (10.0 - 2.0 * 0.17) * 0.5 * 2f32.sqrt();
    let got = grid.island_radius(p(5.0, 5.0));
    assert!(
        (got - want).abs() < 0.08,
        "island radius {got}, want {want}"
    );
    assert_eq!(grid.island_radius(p(0.0, 0.0)), 0.0);
}

#[test]
fn snap_moves_to_the_nearest_navigable_cell_centre() {
    let grid = build(&open_room());
    let s = grid.snap(p(0.05, 3.0)).expect("something is navigable");
    assert!(grid.is_navigable(s));
    assert!(
        (s.x - 0.175).abs() < 0.03 && (s.z - 3.0).abs() < 0.03,
        "{s}"
    );
    assert_eq!(s.y, 0.0);
    // A navigable point snaps to its own cell centre.
    let q = p(4.012, 6.031);
    let s = grid.snap(q).expect("navigable");
    let (i, j) = grid.cell_of(q).expect("inside");
    assert_eq!(s, grid.cell_center(i, j));
    assert!(s.distance(q) <= grid.cell_m() * 0.75);
    // From far outside the grid: the nearest corner region.
    let s = grid.snap(p(-5.0, -5.0)).expect("navigable");
    assert!(s.x < 0.3 && s.z < 0.3, "{s}");
    assert!(grid.snap_within(p(-5.0, -5.0), 1.0).is_none());
}

#[test]
fn a_table_blocks_its_footprint_and_floor_detection_ignores_its_top() {
    let mut l = Layout::default();
    l.floor(0.0, 0.0, 6.0, 6.0, 0.0)
        .walls_around(0.0, 0.0, 6.0, 6.0)
        // A table top 1 × 1 m at 0.75 m on a single leg, and a rug 2 mm high.
        .block(Vec3::new(2.0, 0.72, 2.0), Vec3::new(3.0, 0.75, 3.0))
        .block(Vec3::new(2.45, 0.0, 2.45), Vec3::new(2.55, 0.72, 2.55))
        .block(Vec3::new(4.0, 0.0, 0.5), Vec3::new(5.5, 0.002, 2.0));
    let grid = build(&l.scene("table"));
    assert!(
        grid.floor_y_m().abs() < 0.005,
        "floor at {}",
        grid.floor_y_m()
    );
    assert!(!grid.is_navigable(p(2.2, 2.2)), "under the table top");
    assert!(
        !grid.is_navigable(p(2.5, 3.1)),
        "within the radius of the table"
    );
    assert!(grid.is_navigable(p(2.5, 3.3)));
    assert!(grid.is_navigable(p(4.75, 1.25)), "on the rug");
    let (i, j) = grid.cell_of(p(4.75, 1.25)).expect("inside");
    assert!(
        (grid.cell_center(i, j).y - 0.002).abs() < 1e-4,
        "the rug is the floor"
    );
    assert_eq!(grid.islands().len(), 1);
}

#[test]
fn thin_walls_never_leak() {
    // Zero-thickness sheets, on a cell edge and off it, and a closed 0.1 m wall.
    for (name, scene) in [
        (
            "sheet on an edge",
            Layout::default()
                .floor(0.0, 0.0, 10.0, 6.0, 0.0)
                .walls_around(0.0, 0.0, 10.0, 6.0)
                .sheet_x(5.0, 0.0, 6.0)
                .scene("sheet-a"),
        ),
        (
            "sheet off the edges",
            Layout::default()
                .floor(0.0, 0.0, 10.0, 6.0, 0.0)
                .walls_around(0.0, 0.0, 10.0, 6.0)
                .sheet_x(5.0137, 0.0, 6.0)
                .scene("sheet-b"),
        ),
        ("closed wall", split_room(0.0)),
    ] {
        let grid = build(&scene);
        let (a, b) = (p(2.0, 3.0), p(8.0, 3.0));
        assert!(grid.is_navigable(a) && grid.is_navigable(b), "{name}");
        assert_eq!(grid.islands().len(), 2, "{name}");
        assert_ne!(grid.island(a), grid.island(b), "{name}");
        assert_eq!(grid.geodesic_distance(a, b), None, "{name}");
        let field = grid.distance_field(&[b]);
        assert_eq!(field.distance(a), None, "{name}");
        assert!(field.distance(p(7.0, 1.0)).is_some(), "{name}");
        assert!(field.next_waypoint(a, 1.0).is_none(), "{name}");
        assert!(grid.shortest_path(a, b).is_none(), "{name}");
    }
}

#[test]
fn a_doorway_of_0_9_m_is_passable_and_a_gap_of_0_3_m_is_not() {
    let wide = build(&split_room(0.9));
    let (a, b) = (p(2.0, 3.0), p(8.0, 3.0));
    assert_eq!(wide.islands().len(), 1);
    assert_eq!(wide.island(a), wide.island(b));
    assert!(wide.is_navigable(p(5.0, 3.0)), "the doorway's centre");
    let d = wide.geodesic_distance(a, b).expect("through the door");
    assert!(relative_error(d, 6.0) < 0.01, "{d}");

    let narrow = build(&split_room(0.3));
    assert_eq!(narrow.islands().len(), 2);
    assert!(!narrow.is_navigable(p(5.0, 3.0)));
    assert_eq!(narrow.geodesic_distance(a, b), None);
}

#[test]
fn islands_are_counted_with_their_radius() {
    let mut l = Layout::default();
    l.floor(0.0, 0.0, 2.0, 2.0, 0.0)
        .floor(3.0, 0.0, 5.0, 2.0, 0.0)
        .floor(0.0, 3.0, 4.0, 4.0, 0.0)
        // Too small for the agent: 0.3 m square.
        .floor(6.0, 0.0, 6.3, 0.3, 0.0);
    let grid = build(&l.scene("patches"));
    assert_eq!(grid.islands().len(), 3);
    let ids: Vec<_> = [p(1.0, 1.0), p(4.0, 1.0), p(2.0, 3.5)]
        .iter()
        .map(|&q| grid.island(q).expect("navigable"))
        .collect();
    assert!(ids[0] != ids[1] && ids[1] != ids[2] && ids[0] != ids[2]);
    assert_eq!(grid.island(p(6.15, 0.15)), None);
    // Floor edges block like walls: the 2 × 2 m patch is navigable over about [0.2, 1.8]².
    let want = (1.0 - 0.2) * 2f32.sqrt();
    let got = grid.island_radius(p(1.0, 1.0));
    assert!((got - want).abs() < 0.08, "radius {got}, want {want}");
    let island = &grid.islands()[ids[2] as usize];
    assert!((island.centroid.x - 2.0).abs() < 0.05 && (island.centroid.z - 3.5).abs() < 0.05);
    assert!(island.area_m2 > 3.0 * 0.5 && island.area_m2 < 4.0 * 1.0);
}

// ---------------------------------------------------------------------------------------------
// Distances.

#[test]
fn open_room_distances_are_euclidean_within_2_percent() {
    let grid = build(&open_room());
    let pairs = [
        (p(1.0, 5.0), p(9.0, 5.0)),
        (p(5.0, 1.0), p(5.0, 9.0)),
        (p(1.5, 1.5), p(8.5, 8.5)),
        (p(2.0, 2.0), p(7.657, 7.657)),
        (p(1.2, 2.0), p(8.8, 6.4)),
        (p(8.3, 1.1), p(2.15, 7.33)),
        (p(4.0, 4.0), p(4.5, 4.2)),
    ];
    let mut worst = 0.0f32;
    for (a, b) in pairs {
        let want = a.distance(b);
        let got = grid.geodesic_distance(a, b).expect("open room");
        let err = relative_error(got, want);
        worst = worst.max(err);
        assert!(err < 0.02, "{a} → {b}: {got} m, Euclidean {want} m");
        // Symmetric up to the discretisation.
        let back = grid.geodesic_distance(b, a).expect("open room");
        assert!((back - got).abs() < 0.01 * want, "{got} vs {back}");
    }
    // The whole field from one goal, at points 1 m and more away.
    let goal = p(3.03, 2.71);
    let field = grid.distance_field(&[goal]);
    let mut rng = SplitMix64::new(7);
    let mut field_worst = 0.0f32;
    for _ in 0..2000 {
        let q = grid
            .sample_navigable(&mut || rng.next_f32())
            .expect("navigable");
        let want = q.distance(goal);
        if want < 1.0 {
            continue;
        }
        let got = field.distance(q).expect("reachable");
        field_worst = field_worst.max(relative_error(got, want));
    }
    eprintln!(
        "open 10 x 10 m room at 5 cm: worst relative error {:.3}% over pairs, {:.3}% over the field",
        worst * 100.0,
        field_worst * 100.0
    );
    assert!(field_worst < 0.02, "{field_worst}");
    // At the goal itself the distance is zero, and it grows continuously off it.
    assert!(field.distance(goal).expect("at goal") < 1e-4);
    let near = field.distance(goal + Vec3::X * 0.07).expect("near");
    assert!((near - 0.07).abs() < 0.005, "{near}");
}

#[test]
fn the_field_is_continuous_between_cell_centres() {
    let grid = build(&open_room());
    let field = grid.distance_field(&[p(1.0, 1.0)]);
    let mut prev = field.distance(p(3.0, 7.0)).expect("reachable");
    for k in 1..=400 {
        let q = p(3.0 + k as f32 * 0.001, 7.0 + k as f32 * 0.0007);
        let d = field.distance(q).expect("reachable");
        assert!((d - prev).abs() < 0.004, "jump {prev} → {d} at {q}");
        prev = d;
    }
}

#[test]
fn around_a_doorway_the_geodesic_bends_at_the_jamb() {
    let grid = build(&split_room(0.9));
    // From the upper left to the upper right: the path dips under the jamb corners at
    // (4.95, 3.45) and (5.05, 3.45), kept a radius away from them.
    let (s, g) = (p(2.0, 5.0), p(8.0, 5.0));
    let got = grid.geodesic_distance(s, g).expect("through the door");
    // Symmetric: twice the tangent-and-arc from s round the first corner, plus the 0.1 m
    // between the corners. Clearance: exactly the 0.17 m radius.
    let (c1, c2) = (Vec2::new(4.95, 3.45), Vec2::new(5.05, 3.45));
    let rho = 0.17;
    // From s: the tangent to the circle round c1, then the arc until the path runs along +x.
    let arc_half = {
        let sv = Vec2::new(2.0, 5.0);
        let d = sv.distance(c1);
        let t = (d * d - rho * rho).sqrt();
        let alpha = ((c1.y - sv.y) / (c1.x - sv.x)).abs().atan();
        let beta = (rho / d).asin();
        t + rho * (alpha + beta)
    };
    let want = 2.0 * arc_half + c2.x - c1.x;
    let lower = Vec2::new(2.0, 5.0).distance(c1) * 2.0 + 0.1;
    eprintln!(
        "doorway bend: {got:.4} m, analytic {want:.4} m (corners undilated {lower:.4} m), error {:.3}%",
        relative_error(got, want) * 100.0
    );
    assert!(
        (got - want).abs() <= 0.02 * want + grid.cell_m(),
        "{got} vs {want}"
    );
    assert!(got > lower, "{got} must exceed the undilated {lower}");
    // The polyline goes round the corners too.
    let path = grid.shortest_path(s, g).expect("path");
    assert!(path.points.len() >= 3, "{:?}", path.points);
    assert_eq!(path.points[0], s);
    let end = *path.points.last().expect("points");
    assert!(end.distance(g) < 1e-4, "{end}");
    assert!(
        relative_error(path.length_m(), got) < 0.02,
        "polyline {} m vs field {got} m",
        path.length_m()
    );
    for q in &path.points {
        assert!(grid.is_navigable(*q), "{q}");
    }
}

#[test]
fn an_l_shaped_corridor_bends_round_its_inner_corner() {
    // Corridor 1.2 m wide: x in [0, 6] × z in [0, 1.2], then x in [4.8, 6] × z in [0, 6]; its
    // floor edges are the walls. Inner corner at (4.8, 1.2).
    let mut l = Layout::default();
    l.floor(0.0, 0.0, 4.8, 1.2, 0.0)
        .floor(4.8, 0.0, 6.0, 6.0, 0.0)
        .walls_around(0.0, 0.0, 6.0, 6.0)
        .block(Vec3::new(0.0, 0.0, 1.2), Vec3::new(4.8, 2.5, 6.0));
    // The solid block's top (23 m² at 2.5 m) has more upward area than the floor: name the
    // floor height.
    let scene = l.scene("corridor");
    let detected = build(&scene);
    assert!((detected.floor_y_m() - 2.5).abs() < 1e-4);
    let spec = NavSpec {
        floor_y_m: Some(0.0),
        ..NavSpec::default()
    };
    let grid = NavGrid::build(&scene, &spec).expect("builds");
    assert_eq!(grid.islands().len(), 1);
    let (s, g) = (Vec2::new(0.6, 0.6), Vec2::new(5.4, 5.4));
    let got = grid
        .geodesic_distance(p(s.x, s.y), p(g.x, g.y))
        .expect("connected");
    let c = Vec2::new(4.8, 1.2);
    let want = around_corner(s, c, g, 0.17);
    let lower = s.distance(c) + c.distance(g);
    eprintln!(
        "L corridor: {got:.4} m, analytic {want:.4} m (corner undilated {lower:.4} m), error {:.3}%",
        relative_error(got, want) * 100.0
    );
    assert!(
        (got - want).abs() <= 0.02 * want + grid.cell_m(),
        "{got} vs {want}"
    );
    assert!(got > lower);
}

#[test]
fn many_goals_give_the_nearest() {
    let grid = build(&split_room(0.9));
    let goals = [p(1.0, 1.0), p(9.0, 5.0), p(6.0, 0.5)];
    let field = grid.distance_field(&goals);
    let mut rng = SplitMix64::new(3);
    for _ in 0..200 {
        let q = grid
            .sample_navigable(&mut || rng.next_f32())
            .expect("navigable");
        let each = goals
            .iter()
            .map(|&g| grid.geodesic_distance(q, g).expect("connected"))
            .fold(f32::INFINITY, f32::min);
        let got = field.distance(q).expect("connected");
        assert!(
            (got - each).abs() < 0.005 * each + 0.01,
            "{q}: {got} vs {each}"
        );
    }
}

#[test]
fn goals_off_navigable_space_are_snapped_or_dropped() {
    let grid = build(&open_room());
    // 0.1 m from the wall: not navigable, snapped to about x = 0.175.
    let field = grid.distance_field(&[p(0.1, 5.0), p(-3.0, 5.0)]);
    assert_eq!(field.goals().len(), 1);
    assert_eq!(field.dropped_goal_count(), 1);
    assert!(grid.is_navigable(field.goals()[0]));
    let d = field.distance(p(4.175, 5.0)).expect("reachable");
    assert!((d - 4.0).abs() < 0.04, "{d}");
    let none = grid.distance_field(&[p(-3.0, 5.0)]);
    assert!(none.goals().is_empty());
    assert_eq!(none.distance(p(5.0, 5.0)), None);
    assert_eq!(grid.distance_field(&[]).distance(p(5.0, 5.0)), None);
    // The query point must itself be navigable.
    assert_eq!(field.distance(p(0.1, 3.0)), None);
}

#[test]
fn a_follower_driving_the_waypoints_arrives_by_the_shortest_path() {
    let grid = build(&split_room(0.9));
    let (start, goal) = (p(1.0, 5.5), p(8.5, 0.7));
    let field = grid.distance_field(&[goal]);
    let d0 = field.distance(start).expect("reachable");
    let mut at = start;
    let mut travelled_m = 0.0;
    let step_m: f32 = 0.25;
    let mut steps = 0;
    loop {
        let w = field.next_waypoint(at, 1.0).expect("on the field");
        assert!(grid.is_navigable(w.position), "waypoint {}", w.position);
        if w.distance_m < 0.05 {
            break;
        }
        let dist_to_waypoint = Vec2::new(w.position.x - at.x, w.position.z - at.z).length();
        let move_m = step_m.min(dist_to_waypoint);
        assert!(move_m > 0.0, "stuck at {at}");
        at += w.direction * move_m;
        travelled_m += move_m;
        assert!(grid.is_navigable(at), "stepped off at {at}");
        steps += 1;
        assert!(steps < 200, "no arrival after {steps} steps (at {at})");
    }
    eprintln!("follower: {travelled_m:.3} m travelled for a geodesic of {d0:.3} m");
    assert!(
        relative_error(travelled_m, d0) < 0.03,
        "{travelled_m} vs {d0}"
    );
}

// ---------------------------------------------------------------------------------------------
// Determinism and sampling.

#[test]
fn building_and_solving_are_deterministic() {
    let scene = split_room(0.9);
    let (a, b) = (build(&scene), build(&scene));
    assert_eq!(a.to_ppm(), b.to_ppm());
    assert_eq!(a.islands(), b.islands());
    let goals = [p(8.0, 1.0), p(9.0, 4.0)];
    let (fa, fb) = (a.distance_field(&goals), b.distance_field(&goals));
    for j in 0..a.depth() {
        for i in 0..a.width() {
            assert_eq!(
                fa.cell_distance(i, j).map(f32::to_bits),
                fb.cell_distance(i, j).map(f32::to_bits)
            );
        }
    }
    let draw = |g: &NavGrid, seed| {
        let mut rng = SplitMix64::new(seed);
        (0..50)
            .map(|_| {
                g.sample_navigable(&mut || rng.next_f32())
                    .expect("navigable")
            })
            .collect::<Vec<_>>()
    };
    let (sa, sb) = (draw(&a, 42), draw(&b, 42));
    assert_eq!(sa, sb);
    assert_ne!(sa, draw(&a, 43));
    assert!(sa.iter().all(|&q| a.is_navigable(q)));
    // Samples cover both halves, in proportion to their area.
    let left = sa.iter().filter(|q| q.x < 5.0).count();
    assert!((15..=35).contains(&left), "{left} of 50 on the left");
    let island = a.island(p(2.0, 2.0)).expect("navigable");
    let mut rng = SplitMix64::new(1);
    let q = a
        .sample_navigable_on_island(island, &mut || rng.next_f32())
        .expect("island");
    assert_eq!(a.island(q), Some(island));
    assert!(a.sample_navigable_on_island(99, &mut || 0.5).is_none());
}

// ---------------------------------------------------------------------------------------------
// Generated houses.

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace")
        .to_path_buf()
}

/// What [`house_report`] finds in a generated house.
struct HouseReport {
    /// Doorways whose centre has no navigable cell within 0.1 m.
    blocked_doorways: Vec<String>,
    /// Rooms whose most open spot does not reach the first room's.
    unreachable_rooms: Vec<String>,
    field_ms: f64,
}

/// Checks that every doorway is navigable and that every room's most open spot (the
/// annotation's standing spot, snapped within 0.3 m) reaches the first room's, with a geodesic
/// no shorter than the straight line.
fn house_report(scene: &Scene, grid: &NavGrid) -> HouseReport {
    let ann = &scene.annotation;
    let mut report = HouseReport {
        blocked_doorways: Vec::new(),
        unreachable_rooms: Vec::new(),
        field_ms: 0.0,
    };
    for (k, dw) in ann.doorways.iter().enumerate() {
        if grid.snap_within(dw.center, 0.1).is_none() {
            report.blocked_doorways.push(format!(
                "doorway {k} at {} (rooms {:?})",
                dw.center, dw.rooms
            ));
        }
    }
    let spots: Vec<(u32, Option<Vec3>)> = ann
        .rooms
        .iter()
        .map(|room| {
            let (xz, _) = ann.standing_spot(room);
            let q = Vec3::new(xz.x, room.floor_y_m, xz.y);
            (room.id, grid.snap_within(q, 0.3))
        })
        .collect();
    let Some(first) = spots[0].1 else {
        report
            .unreachable_rooms
            .push(format!("room {} has no navigable spot", spots[0].0));
        return report;
    };
    let t = Instant::now();
    let field = grid.distance_field(&[first]);
    report.field_ms = t.elapsed().as_secs_f64() * 1e3;
    for &(id, q) in &spots[1..] {
        match q.and_then(|q| Some((q, field.distance(q)?))) {
            Some((q, d)) => {
                let straight = q.distance(first);
                assert!(
                    d + 0.01 >= straight * 0.99,
                    "room {id}: {d} m < {straight} m"
                );
            }
            None => report
                .unreachable_rooms
                .push(format!("room {id} (spot {q:?})")),
        }
    }
    report
}

#[test]
fn smoke_houses_connect_every_room() {
    let dir = repo().join("scenes/smoke");
    for name in ["smoke-000", "smoke-001", "smoke-002"] {
        let scene = ieve_scenes::load_scene(&dir.join(format!("{name}.glb")))
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        let t = Instant::now();
        let grid = build(&scene);
        let build_ms = t.elapsed().as_secs_f64() * 1e3;
        let report = house_report(&scene, &grid);
        eprintln!(
            "{name}: {} triangles, {} rooms, grid {} x {}, {:.1} m² navigable, {} islands; build {build_ms:.1} ms, one field {:.1} ms",
            scene.triangle_count(),
            scene.annotation.rooms.len(),
            grid.width(),
            grid.depth(),
            grid.navigable_area_m2(),
            grid.islands().len(),
            report.field_ms,
        );
        assert!(!scene.annotation.doorways.is_empty(), "{name}");
        assert!(
            report.blocked_doorways.is_empty(),
            "{name}: {:?}",
            report.blocked_doorways
        );
        assert!(
            report.unreachable_rooms.is_empty(),
            "{name}: {:?}",
            report.unreachable_rooms
        );
    }
}

/// A generated house as a scene, without writing it (no textures: navigation needs none).
fn house_scene(name: &str, seed: u64, spec: &ieve_scenes::house::HouseSpec) -> Scene {
    let house = ieve_scenes::house::generate(name, seed, spec);
    let mut b = SceneBuilder::new();
    for (r, room) in house.rooms.iter().enumerate() {
        b.begin_cell(format!("room_{r}"), None);
        for prim in &room.structure {
            b.add_mesh(&prim.mesh, Mat4::IDENTITY, prim.material, 0);
        }
        for o in &room.objects {
            let world_from_local = Mat4::from_rotation_translation(o.rotation, o.translation);
            for prim in &o.primitives {
                b.add_mesh(&prim.mesh, world_from_local, prim.material, o.instance);
            }
        }
    }
    b.finish(name, house.annotation)
}

/// Ten-room houses of the val seeds: build time, every doorway navigable and every room
/// reachable (regression: furniture once left less than the agent's width past a doorway, cutting
/// rooms of val seeds 20037 and 20038 off).
#[test]
fn ten_room_houses_build_fast_with_every_doorway_open() {
    let spec = ieve_scenes::house::HouseSpec::standard();
    let mut found = 0;
    for seed in 20_000..20_200u64 {
        let name = format!("val-{seed}");
        let house = ieve_scenes::house::generate(&name, seed, &spec);
        if house.annotation.rooms.len() < 10 {
            continue;
        }
        let scene = house_scene(&name, seed, &spec);
        let t = Instant::now();
        let grid = build(&scene);
        let build_ms = t.elapsed().as_secs_f64() * 1e3;
        let report = house_report(&scene, &grid);
        eprintln!(
            "{name}: {} rooms, {} triangles, grid {} x {} at 5 cm, {:.1} m² navigable, {} islands; build {build_ms:.1} ms, one field {:.1} ms; rooms cut off: {:?}",
            scene.annotation.rooms.len(),
            scene.triangle_count(),
            grid.width(),
            grid.depth(),
            grid.navigable_area_m2(),
            grid.islands().len(),
            report.field_ms,
            report.unreachable_rooms,
        );
        assert!(
            report.blocked_doorways.is_empty(),
            "{name}: {:?}",
            report.blocked_doorways
        );
        assert!(
            report.unreachable_rooms.is_empty(),
            "{name}: rooms cut off {:?}",
            report.unreachable_rooms
        );
        found += 1;
        if found == 6 {
            break;
        }
    }
    assert!(found > 0, "no 10-room house among the seeds");
}

// ---------------------------------------------------------------------------------------------
// Issue 21: exact clearance. A gap is open to the grid exactly when the band its centre may use
// (w − 2r wide) holds a cell centre, and the rapier cylinder (the real `Env`) agrees.

/// A 10 × 6 m room split at x = 5 by a wall 0.1 m thick with a gap of `gap_m` centred at
/// z = `centre_z`.
fn gap_room(gap_m: f32, centre_z: f32) -> Scene {
    let mut l = Layout::default();
    l.floor(0.0, 0.0, 10.0, 6.0, 0.0)
        .walls_around(0.0, 0.0, 10.0, 6.0);
    let (x0, x1) = (4.95, 5.05);
    let (za, zb) = (centre_z - gap_m / 2.0, centre_z + gap_m / 2.0);
    l.block(Vec3::new(x0, 0.0, 0.0), Vec3::new(x1, 2.5, za));
    l.block(Vec3::new(x0, 0.0, zb), Vec3::new(x1, 2.5, 6.0));
    l.scene(&format!("gap-{gap_m}-{centre_z}"))
}

const GAPS_M: [f32; 5] = [0.30, 0.34, 0.36, 0.40, 0.45];

#[test]
fn issue_21_a_gap_is_open_exactly_when_a_cell_centre_keeps_the_radius_from_both_jambs() {
    let r = NavSpec::default().agent_radius_m;
    let (a, b) = (p(2.0, 3.0), p(8.0, 3.0));
    for gap in GAPS_M {
        for shift in [0.0, 0.0125, 0.025, 0.0375] {
            let centre = 3.0 + shift;
            let grid = build(&gap_room(gap, centre));
            let open = grid.island(a) == grid.island(b);
            // Cell centres along z, and how far inside the band |z − centre| ≤ gap/2 − r each
            // lies.
            let h = grid.cell_m();
            let z0 = grid.origin_xz().y + 0.5 * h;
            let margin = (0..grid.depth())
                .map(|j| (gap / 2.0 - r) - (z0 + j as f32 * h - centre).abs())
                .fold(f32::NEG_INFINITY, f32::max);
            if margin.abs() < 1e-4 {
                continue; // a centre exactly on the band's edge: either answer is exact
            }
            assert_eq!(
                open,
                margin > 0.0,
                "gap {gap} m at z = {centre}: grid says open = {open}, band margin {margin}"
            );
            if gap < 2.0 * r {
                assert!(!open, "a gap narrower than the robot is closed");
            }
            if gap >= 2.0 * r + h {
                assert!(
                    open,
                    "a gap a cell wider than the robot is open: {gap} at {centre}"
                );
            }
            if open {
                let d = grid.geodesic_distance(a, b).expect("connected");
                assert!(relative_error(d, 6.0) < 0.01, "{gap}: {d}");
            }
        }
    }
}

#[test]
fn issue_21_clearance_is_the_exact_distance_to_a_wall() {
    let grid = build(&open_room());
    let r = grid.spec().agent_radius_m;
    for x in [0.18f32, 0.2, 0.25, 0.3] {
        let (i, j) = grid.cell_of(p(x, 5.0)).expect("inside");
        let c = grid.cell_center(i, j);
        let got = grid.clearance_m(i, j).expect("inside");
        // The wall's face is at x = 0; clearances past radius + one cell read that cap.
        let want = c.x.min(r + grid.cell_m());
        assert!((got - want).abs() < 1e-5, "x {}: {got} vs {want}", c.x);
        assert_eq!(grid.is_navigable(c), c.x >= r - 1e-5, "x {}", c.x);
    }
}

/// An episode from (2, 3) facing +x to a view point at (8, 3), and its goal.
fn gap_episode() -> (ieve_sim::episode::Episode, ieve_sim::episode::Goal) {
    let yaw = -std::f32::consts::FRAC_PI_2; // facing +x
    let episode = serde_json::json!({
        "episode_id": "0", "scene_id": "gap.glb",
        "start_position": [2.0, 0.0, 3.0],
        "start_rotation": ieve_sim::episode::rotation_from_yaw(yaw),
        "info": {"geodesic_distance": 6.0, "euclidean_distance": 6.0},
        "goals": [], "object_category": "chair", "goal_object_id": "1", "goal_image_id": 0
    });
    let goal = serde_json::json!({
        "position": [8.5, 0.5, 3.0], "object_id": 1, "object_name": "chair_1",
        "object_category": "chair", "object_surface_area": 1.0,
        "view_points": [{"agent_state": {"position": [8.0, 0.0, 3.0],
                         "rotation": [0.0, 0.0, 0.0, 1.0]}, "iou": 1.0}],
        "image_goals": [{"position": [7.0, 1.0, 3.0], "rotation": [0.0, 0.0, 0.0, 1.0],
                         "frame_coverage": 0.5, "object_coverage": 0.9, "hfov": 90,
                         "image_dimensions": [512, 512]}]
    });
    (
        serde_json::from_value(episode).expect("episode"),
        serde_json::from_value(goal).expect("goal"),
    )
}

#[test]
fn issue_21_the_robot_gets_through_the_gaps_the_grid_opens() {
    use ieve_sim::env::{EnvSpec, World};
    use ieve_sim::render::{Renderer, RendererOptions};
    use std::sync::Arc;

    let spec = EnvSpec::default();
    let r = spec.embodiment.radius_m;
    let mut renderer = Renderer::new(&RendererOptions::default()).expect("a wgpu adapter");
    let (episode, goal) = gap_episode();
    let mut table = Vec::new();
    for gap in GAPS_M {
        let world = Arc::new(World::new(gap_room(gap, 3.0), &spec).expect("world"));
        let gpu = Arc::new(renderer.upload(&world.scene).expect("upload"));
        let grid_open = world.nav.island(p(2.0, 3.0)) == world.nav.island(p(8.0, 3.0));
        // Straight through the middle of the gap: 30 steps of 0.35 m reach the far wall unless
        // the gap holds the robot back at x ≈ 4.95 − r.
        let mut steps = 30u32;
        let straight = support::drive(&world, &gpu, &spec, &mut renderer, &episode, &goal, |_| {
            steps = steps.saturating_sub(1);
            ieve_sim::physics::VelocityAction {
                linear_velocity: 1.0,
                velocity_stop: if steps == 0 { 1.0 } else { -1.0 },
                ..Default::default()
            }
        });
        assert!(straight.error.is_none(), "{straight:?}");
        let through = straight.path_length_m > 4.0;
        table.push((gap, grid_open, through, straight.path_length_m));
        if gap < 2.0 * r {
            assert!(!through && !grid_open, "gap {gap}: {straight:?}");
        }
        if gap >= 2.0 * r + world.nav.cell_m() {
            assert!(through && grid_open, "gap {gap}: {straight:?}");
        }
        // The robot gets through wherever the grid says open (the grid may close a gap less
        // than one cell wider than the robot, never open one the robot cannot pass).
        assert!(!grid_open || through, "gap {gap}: grid open, robot blocked");
        if grid_open {
            let follow = support::drive(
                &world,
                &gpu,
                &spec,
                &mut renderer,
                &episode,
                &goal,
                support::waypoint_action,
            );
            assert!(follow.error.is_none(), "{follow:?}");
            assert_eq!(follow.success, 1.0, "gap {gap}: {follow:?}");
            assert!(follow.spl >= 0.9, "gap {gap}: {follow:?}");
        }
    }
    eprintln!("(gap m, grid open, robot through, path m): {table:?}");
}
