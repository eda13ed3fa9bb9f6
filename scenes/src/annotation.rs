//! The semantic annotation of a scene: instances (id, category, oriented box, area, room) and
//! rooms (type, floor polygon), as written next to each `.glb` in `<scene>.annotation.json`.

use std::fmt;
use std::str::FromStr;

use glam::{Quat, Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// Format tag written into every annotation file. Version 2: houses carry baked light (glTF
/// `COLOR_0`) and instances may name the instance they are identical to.
pub const ANNOTATION_FORMAT: &str = "ieve-annotation/2";
/// Formats [`crate::gltf_io::read_annotation`] accepts (version 1 files load with a fixed
/// Lambert light in place of the baked one).
pub const READABLE_FORMATS: [&str; 2] = ["ieve-annotation/1", ANNOTATION_FORMAT];

/// The six goal categories of Instance ImageGoal Navigation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Category {
    Chair,
    Couch,
    Plant,
    Bed,
    Toilet,
    Tv,
}

impl Category {
    pub const ALL: [Category; 6] = [
        Category::Chair,
        Category::Couch,
        Category::Plant,
        Category::Bed,
        Category::Toilet,
        Category::Tv,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Category::Chair => "chair",
            Category::Couch => "couch",
            Category::Plant => "plant",
            Category::Bed => "bed",
            Category::Toilet => "toilet",
            Category::Tv => "tv",
        }
    }

    /// The category name habitat-lab's InstanceImageNav episodes use (`object_category`).
    pub fn habitat_name(self) -> &'static str {
        match self {
            Category::Chair => "chair",
            Category::Couch => "sofa",
            Category::Plant => "plant",
            Category::Bed => "bed",
            Category::Toilet => "toilet",
            Category::Tv => "tv_monitor",
        }
    }

    /// Index 0..6, the semantic channel order used across the project.
    pub fn index(self) -> usize {
        self as usize
    }

    /// Maps a raw object name (HM3D's, e.g. "flower vase", "armchair") to a goal category.
    pub fn from_raw_name(raw: &str) -> Option<Category> {
        let name = raw.trim().to_ascii_lowercase();
        match name.as_str() {
            "chair" | "armchair" | "office chair" | "dining chair" => Some(Category::Chair),
            "couch" | "sofa" | "sofa chair" | "sectional sofa" => Some(Category::Couch),
            "plant" | "flower" | "flowerpot" | "flower pot" | "flower vase"
            | "decorative plant" | "potted plant" => Some(Category::Plant),
            "bed" => Some(Category::Bed),
            "toilet" | "toilet seat" => Some(Category::Toilet),
            "tv" | "tv_monitor" | "television" | "tv monitor" => Some(Category::Tv),
            _ => None,
        }
    }

    /// A display colour (sRGB) for semantic images and floor plans.
    pub fn color(self) -> [u8; 3] {
        match self {
            Category::Chair => [230, 25, 75],
            Category::Couch => [60, 180, 75],
            Category::Plant => [255, 225, 25],
            Category::Bed => [0, 130, 200],
            Category::Toilet => [245, 130, 48],
            Category::Tv => [145, 30, 180],
        }
    }
}

impl fmt::Display for Category {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Category {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Category::ALL
            .into_iter()
            .find(|c| c.name() == s || c.habitat_name() == s)
            .ok_or_else(|| {
                format!("unknown category {s:?} (expected chair, couch, plant, bed, toilet or tv)")
            })
    }
}

/// Room types of the generated houses (HM3D region names for foreign scenes map to `Other`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoomType {
    Bedroom,
    Bathroom,
    LivingRoom,
    Kitchen,
    Hall,
    Office,
    Other,
}

impl RoomType {
    pub fn name(self) -> &'static str {
        match self {
            RoomType::Bedroom => "bedroom",
            RoomType::Bathroom => "bathroom",
            RoomType::LivingRoom => "living room",
            RoomType::Kitchen => "kitchen",
            RoomType::Hall => "hall",
            RoomType::Office => "office",
            RoomType::Other => "other",
        }
    }
}

/// An oriented bounding box: centre, half extents along its own axes, rotation world-from-box.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Obb {
    pub center: Vec3,
    pub half_extents: Vec3,
    /// Quaternion [x, y, z, w].
    pub rotation: Quat,
}

impl Obb {
    /// The eight corners in world coordinates.
    pub fn corners(&self) -> [Vec3; 8] {
        let mut out = [Vec3::ZERO; 8];
        for (i, c) in out.iter_mut().enumerate() {
            let s = Vec3::new(
                if i & 1 == 0 { -1.0 } else { 1.0 },
                if i & 2 == 0 { -1.0 } else { 1.0 },
                if i & 4 == 0 { -1.0 } else { 1.0 },
            );
            *c = self.center + self.rotation * (s * self.half_extents);
        }
        out
    }

    /// Whether a world point lies inside (with `margin_m` slack).
    pub fn contains(&self, p: Vec3, margin_m: f32) -> bool {
        let local = self.rotation.inverse() * (p - self.center);
        local
            .abs()
            .cmple(self.half_extents + Vec3::splat(margin_m))
            .all()
    }
}

/// One object instance of a scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Instance {
    /// Instance id as rendered (> 0).
    pub id: u32,
    /// Unique name, e.g. `chair_12`; also the name of the glTF node that holds it.
    pub name: String,
    /// Object class, e.g. "chair", "table", "rug" (raw name for foreign scenes).
    pub class: String,
    /// Goal category, if the class is one of the six.
    pub category: Option<Category>,
    /// Shape variant within its family, e.g. "armchair", "3-seat", "wall-hung".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub variant: Option<String>,
    /// Room the instance stands in, if known.
    pub room: Option<u32>,
    pub obb: Obb,
    /// Total surface area of the instance's mesh, m².
    pub surface_area_m2: f32,
    /// The first instance of a set of identical copies (a dining set's chairs, a pair of
    /// armchairs, twin beds): same shape and textures, told apart only by where they stand and
    /// how light falls on them. `None` for an instance without copies, and on the set's first.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub identical_to: Option<u32>,
}

/// A room: type and floor polygon (x, z), counter-clockwise seen from above.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Room {
    pub id: u32,
    #[serde(rename = "type")]
    pub room_type: RoomType,
    pub polygon: Vec<Vec2>,
    pub floor_y_m: f32,
    pub ceiling_y_m: f32,
}

impl Room {
    /// Whether the floor point (x, z) lies inside the polygon.
    pub fn contains_xz(&self, p: Vec2) -> bool {
        let poly = &self.polygon;
        let mut inside = false;
        let mut j = poly.len().wrapping_sub(1);
        for i in 0..poly.len() {
            let (a, b) = (poly[i], poly[j]);
            if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
                inside = !inside;
            }
            j = i;
        }
        inside
    }

    pub fn area_m2(&self) -> f32 {
        let poly = &self.polygon;
        let mut twice = 0.0;
        for i in 0..poly.len() {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            twice += a.x * b.y - b.x * a.y;
        }
        twice.abs() * 0.5
    }
}

/// A doorway between two rooms: an opening of `width_m` × `height_m` through a wall
/// `thickness_m` thick, whose centre on the floor (mid-wall) is `center`, in a wall whose normal
/// `normal` points from `rooms[0]` into `rooms[1]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Doorway {
    pub rooms: [u32; 2],
    pub center: Vec3,
    pub normal: Vec3,
    pub width_m: f32,
    pub height_m: f32,
    pub thickness_m: f32,
}

impl Doorway {
    /// The opening as a box spanning the wall's thickness (axis-aligned walls).
    pub fn opening(&self) -> crate::Aabb {
        let along = Vec3::Y.cross(self.normal).abs();
        let half = along * (self.width_m * 0.5) + self.normal.abs() * (self.thickness_m * 0.5);
        crate::Aabb {
            min: Vec3::new(
                self.center.x - half.x,
                self.center.y,
                self.center.z - half.z,
            ),
            max: Vec3::new(
                self.center.x + half.x,
                self.center.y + self.height_m,
                self.center.z + half.z,
            ),
        }
    }
}

/// Everything known about a scene apart from its geometry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Annotation {
    pub format: String,
    pub scene: String,
    /// Seed the house was generated from (none for foreign scenes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// File name of the mesh, relative to the annotation file.
    pub glb: String,
    pub rooms: Vec<Room>,
    #[serde(default)]
    pub doorways: Vec<Doorway>,
    pub instances: Vec<Instance>,
}

impl Annotation {
    /// An annotation with no rooms, doorways or instances (for scenes built in code).
    pub fn empty(scene: &str) -> Annotation {
        Annotation {
            format: ANNOTATION_FORMAT.to_string(),
            scene: scene.to_string(),
            seed: None,
            glb: format!("{scene}.glb"),
            rooms: Vec::new(),
            doorways: Vec::new(),
            instances: Vec::new(),
        }
    }

    pub fn instance(&self, id: u32) -> Option<&Instance> {
        self.instances.iter().find(|i| i.id == id)
    }

    /// Lookup table instance id → category (index = id), for per-pixel category images.
    pub fn category_table(&self) -> Vec<Option<Category>> {
        let max = self.instances.iter().map(|i| i.id).max().unwrap_or(0) as usize;
        let mut table = vec![None; max + 1];
        for inst in &self.instances {
            table[inst.id as usize] = inst.category;
        }
        table
    }

    /// The room whose polygon contains the floor point (x, z).
    pub fn room_at(&self, p: Vec2) -> Option<&Room> {
        self.rooms.iter().find(|r| r.contains_xz(p))
    }
}

/// Largest instance id a scene may use: [`Annotation::category_table`] (and every per-pixel
/// lookup built from it) has one entry per id up to the largest, so an id near `u32::MAX` would
/// ask for gigabytes.
pub const MAX_INSTANCE_ID: u32 = 1 << 20;

/// Largest coordinate magnitude an annotation may hold, metres.
pub const MAX_COORD_M: f32 = 10_000.0;

impl Annotation {
    /// Checks the geometry: room polygons of at least 3 points, coordinates finite and within
    /// [`MAX_COORD_M`], half extents ≥ 0, rotations of non-zero length. The message names the
    /// field.
    pub fn check_geometry(&self) -> Result<(), String> {
        let ok = |v: f32| v.is_finite() && v.abs() <= MAX_COORD_M;
        let coords = |field: String, vs: &[f32]| {
            if vs.iter().all(|&v| ok(v)) {
                Ok(())
            } else {
                Err(format!(
                    "{field} = {vs:?}: must be finite and within ±{MAX_COORD_M} m"
                ))
            }
        };
        for (i, r) in self.rooms.iter().enumerate() {
            let at = format!("rooms[{i}] (id {})", r.id);
            if r.polygon.len() < 3 {
                return Err(format!(
                    "{at}.polygon: {} points, needs at least 3",
                    r.polygon.len()
                ));
            }
            for (k, p) in r.polygon.iter().enumerate() {
                coords(format!("{at}.polygon[{k}]"), &p.to_array())?;
            }
            coords(format!("{at}.floor_y_m"), &[r.floor_y_m])?;
            coords(format!("{at}.ceiling_y_m"), &[r.ceiling_y_m])?;
        }
        for inst in &self.instances {
            let at = format!("instance {:?}", inst.name);
            let obb = &inst.obb;
            coords(format!("{at}: obb.center"), &obb.center.to_array())?;
            coords(
                format!("{at}: obb.half_extents"),
                &obb.half_extents.to_array(),
            )?;
            if obb.half_extents.min_element() < 0.0 {
                return Err(format!(
                    "{at}: obb.half_extents = {:?}: must be ≥ 0",
                    obb.half_extents.to_array()
                ));
            }
            let q = obb.rotation.to_array();
            if !(q.iter().all(|v| v.is_finite()) && obb.rotation.length() > 1e-3) {
                return Err(format!(
                    "{at}: obb.rotation = {q:?}: not a rotation (needs a finite, non-zero \
                     quaternion)"
                ));
            }
        }
        for (i, d) in self.doorways.iter().enumerate() {
            coords(format!("doorways[{i}].center"), &d.center.to_array())?;
        }
        Ok(())
    }

    /// A standing spot for a default view: the [`Annotation::standing_spot`] of the largest room.
    /// `None` without rooms.
    pub fn default_view(&self) -> Option<(Vec2, f32)> {
        let room = self
            .rooms
            .iter()
            .max_by(|a, b| a.area_m2().total_cmp(&b.area_m2()))?;
        Some(self.standing_spot(room))
    }

    /// In `room`, the floor point (on a 10 cm grid, coarser in rooms over 40 m so that at most
    /// 401 × 401 points are tried) farthest from every instance and wall, and
    /// the yaw (radians, 0 = facing −z, positive turns left) that looks along the room's longer
    /// side towards its farther end.
    pub fn standing_spot(&self, room: &Room) -> (Vec2, f32) {
        let (lo, hi) = room
            .polygon
            .iter()
            .fold((Vec2::MAX, Vec2::MIN), |(lo, hi), p| {
                (lo.min(*p), hi.max(*p))
            });
        let mut best = (f32::MIN, (lo + hi) * 0.5);
        let cell = ((hi - lo).max_element() / 400.0).max(0.1);
        let steps = ((hi - lo) / cell).ceil().min(Vec2::splat(400.0));
        for i in 0..=steps.x as i32 {
            for j in 0..=steps.y as i32 {
                let p = lo + Vec2::new(i as f32, j as f32) * cell;
                if !room.contains_xz(p) {
                    continue;
                }
                let wall = (p - lo).min(hi - p).min_element();
                let clearance = self
                    .instances
                    .iter()
                    .filter(|inst| inst.room == Some(room.id) && inst.class != "rug")
                    .map(|inst| {
                        let local = inst.obb.rotation.inverse()
                            * (Vec3::new(p.x, inst.obb.center.y, p.y) - inst.obb.center);
                        let out = (local.abs() - inst.obb.half_extents).max(Vec3::ZERO);
                        Vec2::new(out.x, out.z).length()
                    })
                    .fold(wall, f32::min);
                if clearance > best.0 + 1e-4 {
                    best = (clearance, p);
                }
            }
        }
        let p = best.1;
        let size = hi - lo;
        let yaw = if size.x >= size.y {
            if p.x - lo.x > hi.x - p.x {
                std::f32::consts::FRAC_PI_2
            } else {
                -std::f32::consts::FRAC_PI_2
            }
        } else if p.y - lo.y > hi.y - p.y {
            0.0
        } else {
            std::f32::consts::PI
        };
        (p, yaw)
    }
}
