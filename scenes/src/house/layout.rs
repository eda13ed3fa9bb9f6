//! Floor plans: a rectangular footprint split recursively into rectangular rooms, typed, and
//! joined by doorways along shared walls (a random spanning tree plus a few loops).

use glam::{Vec2, Vec3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::HouseSpec;
use crate::annotation::{Doorway, RoomType};

/// Snap to the 5 cm grid the plans are drawn on.
fn snap(v: f32) -> f32 {
    (v / 0.05).round() * 0.05
}

/// An axis-aligned rectangle on the floor, x in [x0, x1], z in [z0, z1].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    pub x0: f32,
    pub z0: f32,
    pub x1: f32,
    pub z1: f32,
}

impl Rect {
    pub fn width(&self) -> f32 {
        self.x1 - self.x0
    }
    pub fn depth(&self) -> f32 {
        self.z1 - self.z0
    }
    pub fn area(&self) -> f32 {
        self.width() * self.depth()
    }
    pub fn inset(&self, by: f32) -> Rect {
        Rect {
            x0: self.x0 + by,
            z0: self.z0 + by,
            x1: self.x1 - by,
            z1: self.z1 - by,
        }
    }
    pub fn center(&self) -> Vec2 {
        Vec2::new((self.x0 + self.x1) * 0.5, (self.z0 + self.z1) * 0.5)
    }
    /// Corners counter-clockwise seen from above (+y up, so x right, z towards the viewer).
    pub fn polygon(&self) -> Vec<Vec2> {
        vec![
            Vec2::new(self.x0, self.z1),
            Vec2::new(self.x1, self.z1),
            Vec2::new(self.x1, self.z0),
            Vec2::new(self.x0, self.z0),
        ]
    }
}

/// A room of the plan: its wall centre-line rectangle and type.
#[derive(Clone, Debug)]
pub struct PlanRoom {
    pub rect: Rect,
    pub room_type: RoomType,
}

/// The floor plan of one house.
#[derive(Clone, Debug)]
pub struct Plan {
    pub rooms: Vec<PlanRoom>,
    pub doorways: Vec<Doorway>,
    pub wall_height_m: f32,
    pub wall_thickness_m: f32,
}

impl Plan {
    /// The free interior of a room (centre-line rectangle less half a wall).
    pub fn interior(&self, room: usize) -> Rect {
        self.rooms[room].rect.inset(self.wall_thickness_m * 0.5)
    }
}

/// Two rooms sharing a wall: the wall's axis and the shared interval along it.
struct Adjacency {
    a: usize,
    b: usize,
    /// Wall is at x = `at` (normal ±x) when `along_z`, else at z = `at`.
    along_z: bool,
    at: f32,
    lo: f32,
    hi: f32,
}

fn adjacencies(rooms: &[PlanRoom], min_shared_m: f32) -> Vec<Adjacency> {
    let mut out = Vec::new();
    let eps = 1e-3;
    for a in 0..rooms.len() {
        for b in a + 1..rooms.len() {
            let (ra, rb) = (rooms[a].rect, rooms[b].rect);
            // Vertical wall (constant x).
            for (at, ok) in [
                (ra.x1, (ra.x1 - rb.x0).abs() < eps),
                (ra.x0, (ra.x0 - rb.x1).abs() < eps),
            ] {
                let (lo, hi) = (ra.z0.max(rb.z0), ra.z1.min(rb.z1));
                if ok && hi - lo >= min_shared_m {
                    out.push(Adjacency {
                        a,
                        b,
                        along_z: true,
                        at,
                        lo,
                        hi,
                    });
                }
            }
            for (at, ok) in [
                (ra.z1, (ra.z1 - rb.z0).abs() < eps),
                (ra.z0, (ra.z0 - rb.z1).abs() < eps),
            ] {
                let (lo, hi) = (ra.x0.max(rb.x0), ra.x1.min(rb.x1));
                if ok && hi - lo >= min_shared_m {
                    out.push(Adjacency {
                        a,
                        b,
                        along_z: false,
                        at,
                        lo,
                        hi,
                    });
                }
            }
        }
    }
    out
}

fn find(parent: &mut [usize], i: usize) -> usize {
    let mut r = i;
    while parent[r] != r {
        r = parent[r];
    }
    parent[i] = r;
    r
}

/// Draws a floor plan.
pub fn plan(spec: &HouseSpec, rng: &mut ChaCha8Rng) -> Plan {
    let wall_thickness_m = spec.wall_thickness_m;
    let wall_height_m = snap(rng.random_range(spec.wall_height_m[0]..=spec.wall_height_m[1]));
    let n_rooms = rng.random_range(spec.rooms[0]..=spec.rooms[1]) as usize;
    let min_side = spec.min_room_side_m;

    // Footprint sized for the rooms; split the largest splittable rectangle until done.
    let area: f32 = (0..n_rooms)
        .map(|_| rng.random_range(spec.room_area_m2[0]..spec.room_area_m2[1]))
        .sum();
    let aspect = rng.random_range(1.0..1.6f32);
    let w = snap((area * aspect).sqrt());
    let d = snap(area / w);
    let mut rects = vec![Rect {
        x0: 0.0,
        z0: 0.0,
        x1: w,
        z1: d,
    }];
    while rects.len() < n_rooms {
        let mut order: Vec<usize> = (0..rects.len()).collect();
        order.sort_by(|&i, &j| rects[j].area().total_cmp(&rects[i].area()));
        let mut split = false;
        for i in order {
            let r = rects[i];
            let along_x = r.width() >= r.depth();
            let len = if along_x { r.width() } else { r.depth() };
            if len < 2.0 * min_side {
                continue;
            }
            let lo = (min_side / len).max(0.3);
            let hi = 1.0 - lo;
            let f = if lo < hi {
                rng.random_range(lo..=hi)
            } else {
                0.5
            };
            let (a, b) = if along_x {
                let x = snap(r.x0 + f * len);
                (Rect { x1: x, ..r }, Rect { x0: x, ..r })
            } else {
                let z = snap(r.z0 + f * len);
                (Rect { z1: z, ..r }, Rect { z0: z, ..r })
            };
            rects[i] = a;
            rects.push(b);
            split = true;
            break;
        }
        if !split {
            break;
        }
    }
    // Centre the house on the origin.
    let (cx, cz) = (snap(w * 0.5), snap(d * 0.5));
    for r in &mut rects {
        *r = Rect {
            x0: r.x0 - cx,
            z0: r.z0 - cz,
            x1: r.x1 - cx,
            z1: r.z1 - cz,
        };
    }

    let rooms = assign_types(&rects, rng);
    let doorways = connect(&rooms, spec, wall_thickness_m, rng);
    Plan {
        rooms,
        doorways,
        wall_height_m,
        wall_thickness_m,
    }
}

/// Largest room → living room, smallest → bathroom, then a bedroom, a kitchen, and the rest drawn
/// from bedroom / office / bathroom / hall (narrow rooms become halls).
fn assign_types(rects: &[Rect], rng: &mut ChaCha8Rng) -> Vec<PlanRoom> {
    let mut order: Vec<usize> = (0..rects.len()).collect();
    order.sort_by(|&i, &j| rects[j].area().total_cmp(&rects[i].area()));
    let mut types = vec![RoomType::Other; rects.len()];
    types[order[0]] = RoomType::LivingRoom;
    if let Some(&smallest) = order.last().filter(|_| rects.len() > 1) {
        types[smallest] = RoomType::Bathroom;
    }
    let mut must = vec![RoomType::Bedroom, RoomType::Kitchen];
    let mut bathrooms = 1;
    for &i in &order[1..] {
        if types[i] != RoomType::Other {
            continue;
        }
        let r = rects[i];
        let narrow = r.width().min(r.depth()) < 2.7
            && r.width().max(r.depth()) > 2.2 * r.width().min(r.depth());
        types[i] = if narrow {
            RoomType::Hall
        } else if !must.is_empty() {
            must.remove(0)
        } else {
            let roll = rng.random_range(0..10);
            match roll {
                0..=3 => RoomType::Bedroom,
                4..=5 => RoomType::Office,
                6 if bathrooms < 2 && r.area() < 9.0 => {
                    bathrooms += 1;
                    RoomType::Bathroom
                }
                6..=7 => RoomType::Hall,
                _ => RoomType::Bedroom,
            }
        };
    }
    rects
        .iter()
        .zip(types)
        .map(|(&rect, room_type)| PlanRoom { rect, room_type })
        .collect()
}

/// Doorways: a random spanning tree over shared walls (bathrooms kept to one door where the plan
/// allows), plus extra doors between non-bathrooms now and then.
fn connect(
    rooms: &[PlanRoom],
    spec: &HouseSpec,
    thickness: f32,
    rng: &mut ChaCha8Rng,
) -> Vec<Doorway> {
    let margin = 0.3 + thickness * 0.5;
    let max_door = spec.door_width_m[1];
    let mut adj = adjacencies(rooms, max_door + 2.0 * margin);
    // Random order (Fisher-Yates with our rng for determinism).
    for i in (1..adj.len()).rev() {
        let j = rng.random_range(0..=i);
        adj.swap(i, j);
    }
    let is_bath = |i: usize| rooms[i].room_type == RoomType::Bathroom;
    let mut parent: Vec<usize> = (0..rooms.len()).collect();
    let mut doors_of = vec![0usize; rooms.len()];
    let mut chosen = vec![false; adj.len()];
    for pass in 0..2 {
        for (k, e) in adj.iter().enumerate() {
            if chosen[k] {
                continue;
            }
            let blocked =
                (is_bath(e.a) && doors_of[e.a] > 0) || (is_bath(e.b) && doors_of[e.b] > 0);
            if pass == 0 && blocked {
                continue;
            }
            let (ra, rb) = (find(&mut parent, e.a), find(&mut parent, e.b));
            if ra != rb {
                parent[ra] = rb;
                chosen[k] = true;
                doors_of[e.a] += 1;
                doors_of[e.b] += 1;
            }
        }
    }
    for (k, e) in adj.iter().enumerate() {
        if !chosen[k] && !is_bath(e.a) && !is_bath(e.b) && rng.random_bool(0.3) {
            chosen[k] = true;
        }
    }
    let mut doorways = Vec::new();
    for (e, _) in adj.iter().zip(&chosen).filter(|(_, c)| **c) {
        let width_m = snap(rng.random_range(spec.door_width_m[0]..=spec.door_width_m[1]));
        let height_m = snap(rng.random_range(spec.door_height_m[0]..=spec.door_height_m[1]));
        let lo = e.lo + margin + width_m * 0.5;
        let hi = e.hi - margin - width_m * 0.5;
        let c = snap(if hi > lo {
            rng.random_range(lo..=hi)
        } else {
            (lo + hi) * 0.5
        });
        let (center, normal) = if e.along_z {
            let sign = if rooms[e.b].rect.center().x > e.at {
                1.0
            } else {
                -1.0
            };
            (Vec3::new(e.at, 0.0, c), Vec3::new(sign, 0.0, 0.0))
        } else {
            let sign = if rooms[e.b].rect.center().y > e.at {
                1.0
            } else {
                -1.0
            };
            (Vec3::new(c, 0.0, e.at), Vec3::new(0.0, 0.0, sign))
        };
        doorways.push(Doorway {
            rooms: [e.a as u32, e.b as u32],
            center,
            normal,
            width_m,
            height_m,
            thickness_m: thickness,
        });
    }
    doorways
}
