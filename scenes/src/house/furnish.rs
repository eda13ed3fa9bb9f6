//! Furnishing: what stands in each room type, and where. Items go against walls (backs to the
//! wall, facing in), on walls (tvs, pictures), in the open (tables, rugs, armchairs) or in
//! groups (chairs around a dining table, an office chair at its desk, a standing tv on its
//! console). Every floor item stays inside its room, clear of the other items and of a walkway
//! in front of each doorway; a failed try is redrawn a bounded number of times, then skipped.

use glam::{Quat, Vec2, Vec3};
use ieve_assets::furniture::{self, Furniture, FurnitureKind, Mount};
use ieve_assets::texture::{Family, TextureSpec};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use super::layout::{Plan, Rect};
use super::{HouseMaterial, HouseSpec, Object, Primitive, RoomContent};
use crate::annotation::{Category, Instance, Obb, RoomType};

/// Depth of the walkway kept free in front of each doorway, m.
const DOOR_WALKWAY_M: f32 = 0.9;
/// Depth of the strip kept free in front of beds, couches, toilets, counters, desks …, m.
const FRONT_CLEARANCE_M: f32 = 0.45;
/// Free space kept around the robot's path (its radius, 0.17 m, plus margin), m.
const ROBOT_CLEARANCE_M: f32 = 0.22;
/// Items whose bottom is above this do not block the robot (its height is 1.41 m), m.
const ROBOT_HEIGHT_M: f32 = 1.41;
/// Tries per item before it is skipped.
const TRIES: usize = 60;
/// Chance that a dining set's chairs, or a living room's two armchairs, are copies of one chair.
const IDENTICAL_SET: f64 = 0.7;
/// Chance that a bedroom with a single bed gets a second, identical one (twin beds).
const TWIN_BEDS: f64 = 0.35;
/// Chance that a room other than a bathroom is papered rather than painted (most walls in real
/// homes are plain paint).
const WALLPAPER: f64 = 0.08;
/// Chance of a window on a room's first outside wall, and on each further one (bathrooms:
/// half as likely).
const WINDOW_FIRST: f64 = 0.85;
const WINDOW_MORE: f64 = 0.35;

/// The goal category of a furniture kind, if any.
pub fn category_of(kind: FurnitureKind) -> Option<Category> {
    match kind {
        FurnitureKind::Chair => Some(Category::Chair),
        FurnitureKind::Couch => Some(Category::Couch),
        FurnitureKind::Plant => Some(Category::Plant),
        FurnitureKind::Bed => Some(Category::Bed),
        FurnitureKind::Toilet => Some(Category::Toilet),
        FurnitureKind::Tv => Some(Category::Tv),
        _ => None,
    }
}

/// An oriented rectangle on the floor with a height interval: the space an item takes.
#[derive(Clone, Copy, Debug)]
struct Footprint {
    center: Vec2,
    half: Vec2,
    yaw: f32,
    y0: f32,
    y1: f32,
}

impl Footprint {
    fn axes(&self) -> [Vec2; 2] {
        // Local x and local z of an object rotated by yaw about +y, in (x, z).
        let (s, c) = self.yaw.sin_cos();
        [Vec2::new(c, -s), Vec2::new(s, c)]
    }

    fn corners(&self) -> [Vec2; 4] {
        let [ax, az] = self.axes();
        let (hx, hz) = (ax * self.half.x, az * self.half.y);
        [
            self.center - hx - hz,
            self.center + hx - hz,
            self.center + hx + hz,
            self.center - hx + hz,
        ]
    }

    /// Separating-axis overlap test in plan, then the height intervals.
    fn overlaps(&self, other: &Footprint) -> bool {
        if self.y1 <= other.y0 || other.y1 <= self.y0 {
            return false;
        }
        let (ca, cb) = (self.corners(), other.corners());
        for axis in self.axes().into_iter().chain(other.axes()) {
            let pa = ca.iter().map(|p| p.dot(axis));
            let pb = cb.iter().map(|p| p.dot(axis));
            let (amin, amax) = pa.fold((f32::MAX, f32::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
            let (bmin, bmax) = pb.fold((f32::MAX, f32::MIN), |(lo, hi), v| (lo.min(v), hi.max(v)));
            if amax <= bmin + 1e-4 || bmax <= amin + 1e-4 {
                return false;
            }
        }
        true
    }

    fn inside(&self, r: &Rect, margin: f32) -> bool {
        self.corners().iter().all(|p| {
            p.x >= r.x0 + margin
                && p.x <= r.x1 - margin
                && p.y >= r.z0 + margin
                && p.y <= r.z1 - margin
        })
    }

    /// Distance in plan from `p` to the rectangle (0 inside).
    fn distance_to(&self, p: Vec2) -> f32 {
        let [ax, az] = self.axes();
        let d = p - self.center;
        let local = Vec2::new(d.dot(ax).abs() - self.half.x, d.dot(az).abs() - self.half.y);
        local.max(Vec2::ZERO).length()
    }

    /// The strip of `depth` in front of the item (local +z side).
    fn front_strip(&self, depth: f32) -> Footprint {
        let [_, az] = self.axes();
        Footprint {
            center: self.center + az * (self.half.y + depth * 0.5),
            half: Vec2::new(self.half.x, depth * 0.5),
            y0: 0.0,
            y1: 2.0,
            ..*self
        }
    }
}

/// A wall of a room's interior: from `start` along `dir` for `len`, facing `inward`.
#[derive(Clone, Copy, Debug)]
struct Wall {
    start: Vec2,
    dir: Vec2,
    inward: Vec2,
    len: f32,
}

fn walls_of(r: &Rect) -> [Wall; 4] {
    let (w, d) = (r.width(), r.depth());
    [
        Wall {
            start: Vec2::new(r.x0, r.z0),
            dir: Vec2::X,
            inward: Vec2::Y,
            len: w,
        },
        Wall {
            start: Vec2::new(r.x1, r.z0),
            dir: Vec2::Y,
            inward: -Vec2::X,
            len: d,
        },
        Wall {
            start: Vec2::new(r.x1, r.z1),
            dir: -Vec2::X,
            inward: -Vec2::Y,
            len: w,
        },
        Wall {
            start: Vec2::new(r.x0, r.z1),
            dir: -Vec2::Y,
            inward: Vec2::X,
            len: d,
        },
    ]
}

/// Yaw that turns local +z (an item's front) towards `facing` (x, z).
fn yaw_towards(facing: Vec2) -> f32 {
    facing.x.atan2(facing.y)
}

/// Per-room placement state.
struct RoomState {
    interior: Rect,
    /// Item volumes placed so far (floor and wall items).
    taken: Vec<Footprint>,
    /// Floor areas no floor item may cover: the walkways in front of doorways.
    walkways: Vec<Footprint>,
    /// Strips in front of placed items, kept free except for their companions (a desk's chair).
    fronts: Vec<Footprint>,
    /// Door intervals along walls (wall index, lo, hi) that wall items must avoid.
    doors: Vec<(usize, f32, f32)>,
}

impl RoomState {
    /// Whether a floor item fits (`companion`: it may stand in front strips).
    fn fits(&self, fp: &Footprint, companion: bool) -> bool {
        fp.inside(&self.interior, 0.01)
            && !self.taken.iter().any(|t| t.overlaps(fp))
            && !self.walkways.iter().any(|k| k.overlaps(fp))
            && (companion || !self.fronts.iter().any(|k| k.overlaps(fp)))
    }

    /// Whether a floor item fits and leaves the room open: the robot (with some margin) can
    /// still get from each doorway to every other and reach most of the free floor.
    fn fits_floor(&self, fp: &Footprint, companion: bool) -> bool {
        self.fits(fp, companion) && self.keeps_room_open(fp)
    }

    /// Flood fill on a 5 cm grid of the floor minus everything within `ROBOT_CLEARANCE_M` of
    /// the walls and of the items standing lower than the robot, with `extra` added.
    fn keeps_room_open(&self, extra: &Footprint) -> bool {
        const CELL_M: f32 = 0.05;
        let Some(seed) = self.walkways.first() else {
            return true;
        };
        let r = self.interior;
        let (nx, nz) = ((r.width() / CELL_M) as usize, (r.depth() / CELL_M) as usize);
        let blockers: Vec<&Footprint> = self
            .taken
            .iter()
            .chain(std::iter::once(extra))
            .filter(|t| t.y0 < ROBOT_HEIGHT_M)
            .collect();
        let center = |i: usize, j: usize| {
            Vec2::new(
                r.x0 + (i as f32 + 0.5) * CELL_M,
                r.z0 + (j as f32 + 0.5) * CELL_M,
            )
        };
        let free: Vec<bool> = (0..nx * nz)
            .map(|k| {
                let p = center(k % nx, k / nx);
                let wall = (p.x - r.x0).min(r.x1 - p.x).min(p.y - r.z0).min(r.z1 - p.y);
                wall >= ROBOT_CLEARANCE_M
                    && blockers
                        .iter()
                        .all(|b| b.distance_to(p) >= ROBOT_CLEARANCE_M)
            })
            .collect();
        let cell_of = |p: Vec2| {
            let (i, j) = (
                ((p.x - r.x0) / CELL_M) as usize,
                ((p.y - r.z0) / CELL_M) as usize,
            );
            (i < nx && j < nz).then_some(j * nx + i)
        };
        let Some(start) = cell_of(seed.center).filter(|&k| free[k]) else {
            return false;
        };
        let mut reached = vec![false; free.len()];
        let mut stack = vec![start];
        reached[start] = true;
        let mut count = 0usize;
        while let Some(k) = stack.pop() {
            count += 1;
            let (i, j) = (k % nx, k / nx);
            let neighbours = [
                (i > 0).then(|| k - 1),
                (i + 1 < nx).then(|| k + 1),
                (j > 0).then(|| k - nx),
                (j + 1 < nz).then(|| k + nx),
            ];
            for n in neighbours.into_iter().flatten() {
                if free[n] && !reached[n] {
                    reached[n] = true;
                    stack.push(n);
                }
            }
        }
        let doors_joined = self
            .walkways
            .iter()
            .all(|w| cell_of(w.center).is_some_and(|k| reached[k]));
        let free_count = free.iter().filter(|&&f| f).count();
        doors_joined && count * 10 >= free_count * 6
    }

    /// Whether `[lo, hi]` along wall `wi` comes within `margin_m` of a door opening in it.
    fn near_door(&self, wi: usize, lo: f32, hi: f32, margin_m: f32) -> bool {
        self.doors
            .iter()
            .any(|&(dw, dlo, dhi)| dw == wi && hi > dlo - margin_m && lo < dhi + margin_m)
    }

    /// Whether a wall item fits: clear of other items only.
    fn fits_on_wall(&self, fp: &Footprint) -> bool {
        fp.inside(&self.interior, 0.0) && !self.taken.iter().any(|t| t.overlaps(fp))
    }
}

/// Everything needed to add items while furnishing.
struct Furnisher<'a> {
    spec: &'a HouseSpec,
    materials: &'a mut Vec<HouseMaterial>,
    instances: Vec<Instance>,
    rng: &'a mut ChaCha8Rng,
}

impl Furnisher<'_> {
    /// Records a placed item as an instance and an object of `room`.
    fn commit(
        &mut self,
        content: &mut RoomContent,
        room: u32,
        item: &Furniture,
        fp: &Footprint,
        identical_to: Option<u32>,
    ) -> u32 {
        let id = self.instances.len() as u32 + 1;
        let class = item.kind.name();
        let name = format!("{class}_{id}");
        let category = category_of(item.kind);
        // Goal instances, and the view through a window (a picture seen whole), get the finer
        // textures.
        let size_px = |material: &furniture::Material| {
            if category.is_some() || material.texture.is_unlit() {
                self.spec.goal_texture_px
            } else {
                self.spec.texture_px
            }
        };
        // A copy shares the materials of the set's first instance (same textures, stored once).
        let shared = identical_to.and_then(|first| {
            let o = content.objects.iter().find(|o| o.instance == first)?;
            o.primitives
                .first()
                .map(|p| p.material - item.parts[0].material as u32)
        });
        let base = shared.unwrap_or_else(|| {
            let base = self.materials.len() as u32;
            for m in &item.materials {
                self.materials.push(HouseMaterial {
                    name: format!("{name}_{}", m.name),
                    texture: m.texture.clone(),
                    size_px: size_px(m),
                });
            }
            base
        });
        let rotation = Quat::from_rotation_y(fp.yaw);
        let translation = Vec3::new(fp.center.x, fp.y0, fp.center.y);
        let size = Vec3::from(item.size_m);
        let primitives: Vec<Primitive> = item
            .parts
            .iter()
            .map(|p| Primitive {
                mesh: p.mesh.clone(),
                material: base + p.material as u32,
                light: Vec::new(),
            })
            .collect();
        let area: f32 = item.parts.iter().map(|p| p.mesh.surface_area()).sum();
        self.instances.push(Instance {
            id,
            name: name.clone(),
            class: class.to_string(),
            category,
            variant: Some(item.variant.clone()),
            room: Some(room),
            obb: Obb {
                center: translation + rotation * Vec3::new(0.0, size.y * 0.5, 0.0),
                half_extents: size * 0.5,
                rotation,
            },
            surface_area_m2: area,
            identical_to,
        });
        content.objects.push(Object {
            name,
            instance: id,
            translation,
            rotation,
            primitives,
        });
        id
    }

    /// Draws an item; floor plants wider than a metre are redrawn (a few times) so that halls
    /// and corners are not filled by one bush.
    fn sample(&mut self, kind: FurnitureKind) -> Furniture {
        let mut item = furniture::generate(kind, self.rng);
        for _ in 0..4 {
            if kind != FurnitureKind::Plant || item.size_m[0].max(item.size_m[2]) <= 1.0 {
                break;
            }
            item = furniture::generate(kind, self.rng);
        }
        item
    }
}

fn footprint_of(item: &Furniture, center: Vec2, yaw: f32, y0: f32) -> Footprint {
    Footprint {
        center,
        half: Vec2::new(item.size_m[0] * 0.5, item.size_m[2] * 0.5),
        yaw,
        y0,
        y1: y0 + item.size_m[1],
    }
}

/// Kinds that need a free strip in front of them to be usable.
fn needs_front(kind: FurnitureKind) -> bool {
    matches!(
        kind,
        FurnitureKind::Bed
            | FurnitureKind::Couch
            | FurnitureKind::Toilet
            | FurnitureKind::Counter
            | FurnitureKind::Cabinet
            | FurnitureKind::Shelf
            | FurnitureKind::Desk
            | FurnitureKind::Sink
            | FurnitureKind::Wardrobe
    )
}

/// Tries to put `item` against (or on) one of the room's walls. Returns its footprint.
fn try_wall(
    st: &RoomState,
    item: &Furniture,
    rng: &mut ChaCha8Rng,
    prefer: Option<usize>,
) -> Option<Footprint> {
    let walls = walls_of(&st.interior);
    let (w, d) = (item.size_m[0], item.size_m[2]);
    for _ in 0..TRIES {
        let wi = match prefer {
            Some(p) if rng.random_bool(0.7) => p,
            _ => rng.random_range(0..4),
        };
        let wall = walls[wi];
        if wall.len < w + 0.04 {
            continue;
        }
        let along = rng.random_range(w * 0.5 + 0.02..=wall.len - w * 0.5 - 0.02);
        let (y0, gap) = match item.mount {
            Mount::Floor => (0.0, 0.02),
            Mount::Wall { bottom_m } => (bottom_m, 0.005),
        };
        // Wall items must not cover a door opening; floor items are kept off by walkways.
        if let Mount::Wall { .. } = item.mount
            && st.near_door(wi, along - w * 0.5, along + w * 0.5, 0.1)
        {
            continue;
        }
        let center = wall.start + wall.dir * along + wall.inward * (d * 0.5 + gap);
        let fp = footprint_of(item, center, yaw_towards(wall.inward), y0);
        let fits = match item.mount {
            Mount::Floor => {
                st.fits_floor(&fp, false)
                    && (!needs_front(item.kind)
                        || st.fits(&fp.front_strip(FRONT_CLEARANCE_M), true))
            }
            Mount::Wall { .. } => st.fits_on_wall(&fp),
        };
        if fits {
            return Some(fp);
        }
    }
    None
}

/// Tries to put a window on wall `wi` of room `r`, where the wall is an outside wall (no room
/// behind it along the window and 10 cm beyond), clear of doors and of what hangs there.
fn try_window(
    st: &RoomState,
    plan: &Plan,
    r: usize,
    wi: usize,
    item: &Furniture,
    rng: &mut ChaCha8Rng,
) -> Option<Footprint> {
    let wall = walls_of(&st.interior)[wi];
    let (w, d) = (item.size_m[0], item.size_m[2]);
    let Mount::Wall { bottom_m } = item.mount else {
        return None;
    };
    let slack = (wall.len - w) * 0.5 - 0.15;
    if slack < 0.0 || bottom_m + item.size_m[1] > plan.wall_height_m - 0.15 {
        return None;
    }
    let outside = |along: f32| {
        // A point just behind the wall's far face.
        let p = wall.start + wall.dir * along - wall.inward * plan.wall_thickness_m * 1.5;
        !plan.rooms.iter().enumerate().any(|(j, room)| {
            j != r
                && p.x > room.rect.x0
                && p.x < room.rect.x1
                && p.y > room.rect.z0
                && p.y < room.rect.z1
        })
    };
    for _ in 0..TRIES / 4 {
        // Windows sit near the middle of their wall, as most do.
        let along = wall.len * 0.5 + rng.random_range(-slack..=slack) * 0.6;
        let (lo, hi) = (along - w * 0.5 - 0.1, along + w * 0.5 + 0.1);
        let steps = ((hi - lo) / 0.1).ceil() as usize;
        if !(0..=steps).all(|k| outside(lo + (hi - lo) * k as f32 / steps as f32)) {
            continue;
        }
        if st.near_door(wi, lo, hi, 0.2) {
            continue;
        }
        let center = wall.start + wall.dir * along + wall.inward * (d * 0.5 + 0.002);
        let fp = footprint_of(item, center, yaw_towards(wall.inward), bottom_m);
        if st.fits_on_wall(&fp) {
            return Some(fp);
        }
    }
    None
}

/// Tries to put `item` somewhere in the open, facing one of the four directions (or any yaw).
fn try_open(
    st: &RoomState,
    item: &Furniture,
    rng: &mut ChaCha8Rng,
    any_yaw: bool,
) -> Option<Footprint> {
    let r = st.interior;
    let reach = item.size_m[0].max(item.size_m[2]) * 0.5 + 0.05;
    if r.width() < 2.0 * reach || r.depth() < 2.0 * reach {
        return None;
    }
    for _ in 0..TRIES {
        let c = Vec2::new(
            rng.random_range(r.x0 + reach..=r.x1 - reach),
            rng.random_range(r.z0 + reach..=r.z1 - reach),
        );
        let yaw = if any_yaw {
            rng.random_range(-std::f32::consts::PI..std::f32::consts::PI)
        } else {
            rng.random_range(0..4) as f32 * std::f32::consts::FRAC_PI_2
        };
        let fp = footprint_of(item, c, yaw, 0.0);
        if st.fits_floor(&fp, false) {
            return Some(fp);
        }
    }
    None
}

/// What to place in a room, in order; `true` marks items worth retrying with a new sample.
fn program(room_type: RoomType, rng: &mut ChaCha8Rng) -> Vec<(Slot, bool)> {
    use Slot::*;
    let mut p = Vec::new();
    let chance = |rng: &mut ChaCha8Rng, pr: f64| rng.random_bool(pr);
    match room_type {
        RoomType::Bedroom => {
            // The bed is already placed.
            p.push((Nightstands, false));
            if chance(rng, 0.6) {
                p.push((Against(FurnitureKind::Wardrobe), false));
            }
            if chance(rng, 0.5) {
                p.push((Tv, false));
            }
            if chance(rng, 0.5) {
                p.push((Against(FurnitureKind::Chair), false));
            }
            if chance(rng, 0.6) {
                p.push((Anywhere(FurnitureKind::Plant), false));
            }
            p.push((OnWall(FurnitureKind::Picture), false));
            if chance(rng, 0.5) {
                p.push((Anywhere(FurnitureKind::Rug), false));
            }
        }
        RoomType::Bathroom => {
            p.push((Against(FurnitureKind::Toilet), true));
            p.push((Against(FurnitureKind::Sink), false));
            if chance(rng, 0.5) {
                p.push((Anywhere(FurnitureKind::Plant), false));
            }
        }
        RoomType::LivingRoom => {
            p.push((Against(FurnitureKind::Couch), true));
            if chance(rng, 0.6) {
                p.push((Against(FurnitureKind::Couch), false));
            }
            p.push((Tv, true));
            p.push((Open(FurnitureKind::Table), false));
            match rng.random_range(1..=2) {
                2 if chance(rng, IDENTICAL_SET) => p.push((ArmchairPair, false)),
                n => p.extend(std::iter::repeat_n((Armchair, false), n)),
            }
            for _ in 0..rng.random_range(1..=3) {
                p.push((Anywhere(FurnitureKind::Plant), false));
            }
            p.push((Against(FurnitureKind::Shelf), false));
            if chance(rng, 0.6) {
                p.push((Anywhere(FurnitureKind::Lamp), false));
            }
            p.push((OnWall(FurnitureKind::Picture), false));
            p.push((Anywhere(FurnitureKind::Rug), false));
        }
        RoomType::Kitchen => {
            p.push((Against(FurnitureKind::Counter), true));
            p.push((Dining, false));
            if chance(rng, 0.6) {
                p.push((Anywhere(FurnitureKind::Plant), false));
            }
            if chance(rng, 0.3) {
                p.push((Tv, false));
            }
        }
        RoomType::Office => {
            p.push((DeskSet, true));
            p.push((Against(FurnitureKind::Shelf), false));
            if chance(rng, 0.5) {
                p.push((Against(FurnitureKind::Couch), false));
            }
            if chance(rng, 0.4) {
                p.push((Tv, false));
            }
            p.push((Anywhere(FurnitureKind::Plant), false));
            p.push((OnWall(FurnitureKind::Picture), false));
        }
        RoomType::Hall | RoomType::Other => {
            p.push((Anywhere(FurnitureKind::Plant), false));
            if chance(rng, 0.6) {
                p.push((Against(FurnitureKind::Cabinet), false));
            }
            if chance(rng, 0.5) {
                p.push((Against(FurnitureKind::Chair), false));
            }
            p.push((OnWall(FurnitureKind::Picture), false));
            if chance(rng, 0.4) {
                p.push((Anywhere(FurnitureKind::Plant), false));
            }
        }
    }
    p
}

/// Placement patterns.
#[derive(Clone, Copy, Debug)]
enum Slot {
    /// Back to a wall, facing in (or on a wall for wall-mounted items).
    Against(FurnitureKind),
    /// In the open, axis-aligned.
    Open(FurnitureKind),
    /// Against a wall or in the open, any way round.
    Anywhere(FurnitureKind),
    /// On a wall only.
    OnWall(FurnitureKind),
    /// Headboard to the wall with the fewest doors.
    Bed,
    /// Nightstands beside the room's bed.
    Nightstands,
    /// A wall-hung tv, or a standing tv on a console.
    Tv,
    /// An armchair in the open, turned at any angle.
    Armchair,
    /// A pair of identical armchairs side by side.
    ArmchairPair,
    /// A table with chairs around it.
    Dining,
    /// A desk against a wall with an office chair at it.
    DeskSet,
}

/// Furnishes every room; returns the annotation instances.
pub fn furnish(
    plan: &mut Plan,
    spec: &HouseSpec,
    materials: &mut Vec<HouseMaterial>,
    rooms: &mut [RoomContent],
    rng: &mut ChaCha8Rng,
) -> Vec<Instance> {
    let mut f = Furnisher {
        spec,
        materials,
        instances: Vec::new(),
        rng,
    };
    for (r, content) in rooms.iter_mut().enumerate() {
        let interior = plan.interior(r);
        let mut st = RoomState {
            interior,
            taken: Vec::new(),
            walkways: Vec::new(),
            fronts: Vec::new(),
            doors: Vec::new(),
        };
        let walls = walls_of(&interior);
        for dw in plan
            .doorways
            .iter()
            .filter(|d| d.rooms.contains(&(r as u32)))
        {
            let c = Vec2::new(dw.center.x, dw.center.z);
            for (wi, wall) in walls.iter().enumerate() {
                let rel = c - wall.start;
                let behind = rel.dot(wall.inward);
                if (behind + plan.wall_thickness_m * 0.5).abs() < 1e-3 {
                    let along = rel.dot(wall.dir);
                    st.doors
                        .push((wi, along - dw.width_m * 0.5, along + dw.width_m * 0.5));
                    st.walkways.push(Footprint {
                        center: wall.start
                            + wall.dir * along
                            + wall.inward * (DOOR_WALKWAY_M * 0.5),
                        half: Vec2::new(dw.width_m * 0.5 + 0.1, DOOR_WALKWAY_M * 0.5),
                        yaw: yaw_towards(wall.inward),
                        y0: 0.0,
                        y1: 3.0,
                    });
                }
            }
        }
        let mut room_type = plan.rooms[r].room_type;
        // Windows first: later wall items keep clear of them, and tall furniture does not
        // stand in front of them (their volumes are taken; a low couch fits under the sill).
        let mut chance_of_window = WINDOW_FIRST;
        if room_type == RoomType::Bathroom {
            chance_of_window *= 0.5;
        }
        for wi in 0..4 {
            if f.rng.random_bool(chance_of_window) {
                let item = f.sample(FurnitureKind::Window);
                if let Some(fp) = try_window(&st, plan, r, wi, &item, f.rng) {
                    st.taken.push(fp);
                    f.commit(content, r as u32, &item, &fp, None);
                    chance_of_window = WINDOW_MORE;
                }
            }
        }
        // A bedroom is a room with a bed: where none fits, the room becomes an office.
        if room_type == RoomType::Bedroom
            && !(0..8).any(|_| place(&mut f, &mut st, content, r as u32, Slot::Bed))
        {
            room_type = RoomType::Office;
            plan.rooms[r].room_type = room_type;
        }
        for (slot, retry) in program(room_type, f.rng) {
            let attempts = if retry { 6 } else { 2 };
            for _ in 0..attempts {
                if place(&mut f, &mut st, content, r as u32, slot) {
                    break;
                }
            }
        }
    }
    f.instances
}

/// The wall with the fewest door intervals (ties: the longest).
fn quiet_wall(st: &RoomState) -> usize {
    let walls = walls_of(&st.interior);
    (0..4)
        .min_by(|&a, &b| {
            let da = st.doors.iter().filter(|d| d.0 == a).count();
            let db = st.doors.iter().filter(|d| d.0 == b).count();
            da.cmp(&db).then(walls[b].len.total_cmp(&walls[a].len))
        })
        .unwrap_or(0)
}

/// Places one slot; false when it did not fit.
#[expect(
    clippy::too_many_lines,
    reason = "one match over the slot kinds, each placing its pieces with the RNG draws whose order fixes the generated houses"
)]
fn place(
    f: &mut Furnisher,
    st: &mut RoomState,
    content: &mut RoomContent,
    room: u32,
    slot: Slot,
) -> bool {
    // `copy_of`: the first instance of an identical set this one copies.
    let mut put = |f: &mut Furnisher,
                   st: &mut RoomState,
                   item: &Furniture,
                   fp: Footprint,
                   copy_of: Option<u32>| {
        st.taken.push(fp);
        if needs_front(item.kind) {
            st.fronts.push(fp.front_strip(FRONT_CLEARANCE_M));
        }
        f.commit(content, room, item, &fp, copy_of)
    };
    match slot {
        Slot::Against(kind) | Slot::OnWall(kind) => {
            let item = f.sample(kind);
            if let Some(fp) = try_wall(st, &item, f.rng, None) {
                put(f, st, &item, fp, None);
                return true;
            }
            false
        }
        Slot::Open(kind) => {
            let item = f.sample(kind);
            if let Some(fp) = try_open(st, &item, f.rng, false) {
                put(f, st, &item, fp, None);
                return true;
            }
            false
        }
        Slot::Anywhere(kind) => {
            let item = f.sample(kind);
            let fp = if f.rng.random_bool(0.5) || matches!(kind, FurnitureKind::Rug) {
                try_open(st, &item, f.rng, false).or_else(|| try_wall(st, &item, f.rng, None))
            } else {
                try_wall(st, &item, f.rng, None).or_else(|| try_open(st, &item, f.rng, false))
            };
            if let Some(fp) = fp {
                put(f, st, &item, fp, None);
                return true;
            }
            false
        }
        Slot::Armchair => {
            let item = f.sample(FurnitureKind::Chair);
            if let Some(fp) = try_open(st, &item, f.rng, true) {
                put(f, st, &item, fp, None);
                return true;
            }
            false
        }
        Slot::ArmchairPair => {
            // Two copies of one chair side by side, facing the same way.
            let item = f.sample(FurnitureKind::Chair);
            let Some(fp) = try_open(st, &item, f.rng, true) else {
                return false;
            };
            let first = put(f, st, &item, fp, None);
            if let Some(twin) = beside(st, &item, &fp, 0.25) {
                put(f, st, &item, twin, Some(first));
            }
            true
        }
        Slot::Bed => {
            let item = f.sample(FurnitureKind::Bed);
            let wall = quiet_wall(st);
            let Some(fp) = try_wall(st, &item, f.rng, Some(wall)) else {
                return false;
            };
            let twins = item.size_m[0] < 1.2 && f.rng.random_bool(TWIN_BEDS);
            let first = put(f, st, &item, fp, None);
            // A second copy along the same wall, a nightstand's width away.
            if let Some(twin) = twins.then(|| beside(st, &item, &fp, 0.6)).flatten() {
                put(f, st, &item, twin, Some(first));
            }
            true
        }
        Slot::Nightstands => {
            let Some(bed) = f
                .instances
                .iter()
                .rev()
                .find(|i| i.room == Some(room) && i.category == Some(Category::Bed))
                .map(|i| i.obb)
            else {
                return true;
            };
            let yaw = yaw_of(bed.rotation);
            let fwd = Vec2::new(yaw.sin(), yaw.cos());
            let side = Vec2::new(fwd.y, -fwd.x);
            let back = Vec2::new(bed.center.x, bed.center.z) - fwd * bed.half_extents.z;
            for s in [-1.0f32, 1.0] {
                let item = f.sample(FurnitureKind::Nightstand);
                let c = back
                    + fwd * (item.size_m[2] * 0.5 + 0.02)
                    + side * s * (bed.half_extents.x + item.size_m[0] * 0.5 + 0.05);
                let fp = footprint_of(&item, c, yaw, 0.0);
                if st.fits_floor(&fp, false) {
                    put(f, st, &item, fp, None);
                }
            }
            true
        }
        Slot::Tv => {
            let tv = f.sample(FurnitureKind::Tv);
            match tv.mount {
                Mount::Wall { .. } => {
                    if let Some(fp) = try_wall(st, &tv, f.rng, None) {
                        put(f, st, &tv, fp, None);
                        return true;
                    }
                    false
                }
                Mount::Floor => {
                    let mut console = f.sample(FurnitureKind::Cabinet);
                    for _ in 0..8 {
                        if console.size_m[0] >= tv.size_m[0] + 0.1
                            && console.size_m[1] < 0.9
                            && console.size_m[2] >= tv.size_m[2]
                        {
                            break;
                        }
                        console = f.sample(FurnitureKind::Cabinet);
                    }
                    if console.size_m[0] < tv.size_m[0] + 0.1
                        || console.size_m[1] >= 0.9
                        || console.size_m[2] < tv.size_m[2]
                    {
                        return false;
                    }
                    // The tv on top must clear what hangs on the wall (a window).
                    for _ in 0..4 {
                        let Some(cfp) = try_wall(st, &console, f.rng, None) else {
                            return false;
                        };
                        let tv_fp = footprint_of(&tv, cfp.center, cfp.yaw, cfp.y1);
                        if st.taken.iter().any(|t| t.overlaps(&tv_fp)) {
                            continue;
                        }
                        put(f, st, &console, cfp, None);
                        put(f, st, &tv, tv_fp, None);
                        return true;
                    }
                    false
                }
            }
        }
        Slot::Dining => {
            let table = f.sample(FurnitureKind::Table);
            let Some(tfp) = try_open(st, &table, f.rng, false) else {
                return false;
            };
            put(f, st, &table, tfp, None);
            let fwd = Vec2::new(tfp.yaw.sin(), tfp.yaw.cos());
            let side = Vec2::new(fwd.y, -fwd.x);
            // Two sides along the table's width, one or two chairs each; most dining sets
            // are one chair copied (`IDENTICAL_SET`), the others a mix of chairs.
            let per_side = if tfp.half.x * 2.0 > 1.3 { 2 } else { 1 };
            let set = f
                .rng
                .random_bool(IDENTICAL_SET)
                .then(|| f.sample(FurnitureKind::Chair));
            let mut first = None;
            for s in [-1.0f32, 1.0] {
                for k in 0..per_side {
                    let chair = set
                        .clone()
                        .unwrap_or_else(|| f.sample(FurnitureKind::Chair));
                    let offset = if per_side == 1 {
                        0.0
                    } else {
                        (k as f32 - 0.5) * tfp.half.x
                    };
                    let c = tfp.center
                        + side * offset
                        + fwd * s * (tfp.half.y + chair.size_m[2] * 0.5 + 0.03);
                    let fp = footprint_of(&chair, c, yaw_towards(-fwd * s), 0.0);
                    if st.fits_floor(&fp, false) {
                        let copy_of = if set.is_some() { first } else { None };
                        let id = put(f, st, &chair, fp, copy_of);
                        first = first.or(Some(id));
                    }
                }
            }
            true
        }
        Slot::DeskSet => {
            let desk = f.sample(FurnitureKind::Desk);
            let Some(dfp) = try_wall(st, &desk, f.rng, None) else {
                return false;
            };
            put(f, st, &desk, dfp, None);
            let chair = f.sample(FurnitureKind::Chair);
            let fwd = Vec2::new(dfp.yaw.sin(), dfp.yaw.cos());
            let c = dfp.center + fwd * (dfp.half.y + chair.size_m[2] * 0.5 + 0.05);
            let fp = footprint_of(&chair, c, yaw_towards(-fwd), 0.0);
            if st.fits_floor(&fp, true) {
                put(f, st, &chair, fp, None);
            }
            true
        }
    }
}

/// Where a copy of `item` fits beside the placed `fp`, facing the same way `gap_m` away: to its
/// right if it fits there, else to its left.
fn beside(st: &RoomState, item: &Furniture, fp: &Footprint, gap_m: f32) -> Option<Footprint> {
    let side = Vec2::new(fp.yaw.cos(), -fp.yaw.sin());
    [1.0f32, -1.0].into_iter().find_map(|s| {
        let c = fp.center + side * s * (item.size_m[0] + gap_m);
        let twin = footprint_of(item, c, fp.yaw, 0.0);
        st.fits_floor(&twin, false).then_some(twin)
    })
}

/// Yaw of a rotation about +y.
fn yaw_of(q: Quat) -> f32 {
    let z = q * Vec3::Z;
    z.x.atan2(z.z)
}

/// The floor material of a room type: tiles in wet rooms, wooden boards elsewhere (now and then
/// tiles in halls).
pub fn floor_texture(room_type: RoomType, rng: &mut ChaCha8Rng) -> TextureSpec {
    let family = match room_type {
        RoomType::Bathroom | RoomType::Kitchen => Family::Tiles,
        RoomType::Hall if rng.random_bool(0.4) => Family::Tiles,
        _ => Family::Wood,
    };
    let mut spec = TextureSpec::random(family, rng);
    // Floors are boards, not one solid plank: boards are what stochastic tiling lays (see
    // `structure::push_floor_patches`).
    if let TextureSpec::Wood { planks, .. } = &mut spec
        && *planks == 0
    {
        *planks = rng.random_range(3..7);
    }
    spec
}

/// Wall finish: tiles in bathrooms, else paint (plaster) or now and then wallpaper (print).
pub fn wall_texture(room_type: RoomType, rng: &mut ChaCha8Rng) -> TextureSpec {
    let family = match room_type {
        RoomType::Bathroom => Family::Tiles,
        _ if rng.random_bool(WALLPAPER) => Family::Print,
        _ => Family::Plaster,
    };
    mute_wallpaper(TextureSpec::random(family, rng))
}

/// Wallpaper is a print on a light ground with its motif colours drawn towards the ground (prints
/// drawn for fabrics are louder than walls usually are).
fn mute_wallpaper(mut spec: TextureSpec) -> TextureSpec {
    let mix = |a: [u8; 3], b: [u8; 3], t: f32| {
        [0, 1, 2].map(|k| (a[k] as f32 + (b[k] as f32 - a[k] as f32) * t).round() as u8)
    };
    if let TextureSpec::Print {
        ground, palette, ..
    } = &mut spec
    {
        *ground = mix(*ground, [236, 230, 218], 0.75);
        for c in palette.iter_mut() {
            *c = mix(*c, *ground, 0.45);
        }
    }
    spec
}

/// Ceilings are painted plaster.
pub fn ceiling_texture(rng: &mut ChaCha8Rng) -> TextureSpec {
    TextureSpec::random(Family::Plaster, rng)
}
