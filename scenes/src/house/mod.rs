//! The procedural house generator: a seed → a [`House`] (floor plan, structure meshes,
//! furniture with per-instance materials, annotation), which `gltf_io` writes as `.glb`.
//!
//! Flow: [`layout::plan`] draws rooms and doorways → [`structure`] builds floors (laid board by
//! board or tile block by tile block, each showing its texture shifted: no exact repeats),
//! walls with door openings, jambs and ceilings per room → [`furnish`] puts windows on outside
//! walls and places furniture families from `ieve_assets` where they belong → [`light`] bakes
//! ambient occlusion, ceiling fixtures, lamps, window daylight and shadows into per-vertex
//! light → [`House`] holds it all, deterministic from the seed.

pub mod furnish;
pub mod layout;
pub mod light;
pub mod structure;

use glam::{Quat, Vec3};
use ieve_assets::Mesh;
use ieve_assets::texture::TextureSpec;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::annotation::{ANNOTATION_FORMAT, Annotation, Room};

/// Parameters of the generator (plain data; every range is [lo, hi]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HouseSpec {
    /// Number of rooms.
    pub rooms: [u32; 2],
    /// Mean area drawn per room, m².
    pub room_area_m2: [f32; 2],
    /// No room side shorter than this (wall centre lines), m.
    pub min_room_side_m: f32,
    pub wall_height_m: [f32; 2],
    pub wall_thickness_m: f32,
    pub door_width_m: [f32; 2],
    pub door_height_m: [f32; 2],
    /// Texture size of goal-category materials, pixels (square).
    pub goal_texture_px: u32,
    /// Texture size of walls, floors and clutter, pixels (square).
    pub texture_px: u32,
}

impl HouseSpec {
    /// Houses like HM3D's: 3–10 rooms.
    pub fn standard() -> Self {
        HouseSpec {
            rooms: [3, 10],
            room_area_m2: [10.0, 17.0],
            min_room_side_m: 2.5,
            wall_height_m: [2.4, 3.0],
            wall_thickness_m: 0.12,
            door_width_m: [0.9, 1.1],
            door_height_m: [2.0, 2.15],
            goal_texture_px: 256,
            texture_px: 128,
        }
    }

    /// Small houses for CI: 3–4 rooms.
    pub fn smoke() -> Self {
        HouseSpec {
            rooms: [3, 4],
            room_area_m2: [10.0, 14.0],
            ..Self::standard()
        }
    }

    pub fn validate(&self) -> Result<(), String> {
        let ranges = [
            ("room_area_m2", self.room_area_m2),
            ("wall_height_m", self.wall_height_m),
            ("door_width_m", self.door_width_m),
            ("door_height_m", self.door_height_m),
        ];
        for (name, [lo, hi]) in ranges {
            if !(lo > 0.0 && lo <= hi && hi.is_finite()) {
                return Err(format!(
                    "{name}: range [{lo}, {hi}] must be positive and ordered"
                ));
            }
        }
        if self.rooms[0] < 1 || self.rooms[0] > self.rooms[1] || self.rooms[1] > 16 {
            return Err(format!("rooms: range {:?} must lie in [1, 16]", self.rooms));
        }
        if self.door_width_m[0] < 0.9 {
            return Err("door_width_m: doorways must be at least 0.9 m wide".into());
        }
        if self.door_height_m[1] >= self.wall_height_m[0] {
            return Err("door_height_m: doors must be lower than the walls".into());
        }
        if !(self.wall_thickness_m > 0.0 && self.wall_thickness_m < 0.5) {
            return Err("wall_thickness_m must lie in (0, 0.5)".into());
        }
        if self.min_room_side_m < 2.0 {
            return Err("min_room_side_m must be at least 2.0".into());
        }
        for (name, px) in [
            ("goal_texture_px", self.goal_texture_px),
            ("texture_px", self.texture_px),
        ] {
            if !(16..=2048).contains(&px) || !px.is_power_of_two() {
                return Err(format!("{name}: {px} must be a power of two in [16, 2048]"));
            }
        }
        Ok(())
    }
}

/// A material of the house: a procedural texture and the size it is rendered at.
#[derive(Clone, Debug, PartialEq)]
pub struct HouseMaterial {
    pub name: String,
    pub texture: TextureSpec,
    pub size_px: u32,
}

/// A mesh with its material (index into [`House::materials`]) and its baked light.
#[derive(Clone, Debug, PartialEq)]
pub struct Primitive {
    pub mesh: Mesh,
    pub material: u32,
    /// Per-vertex light factor, linear RGB in [0, 1] (written as glTF `COLOR_0`); empty until
    /// [`light::bake`] runs.
    pub light: Vec<[f32; 3]>,
}

/// A placed object: its parts in the local frame, posed in the world by yaw and translation.
#[derive(Clone, Debug, PartialEq)]
pub struct Object {
    pub name: String,
    /// Annotation instance id (> 0).
    pub instance: u32,
    pub translation: Vec3,
    pub rotation: Quat,
    pub primitives: Vec<Primitive>,
}

/// One room's content: structure meshes in world coordinates and the objects standing in it.
#[derive(Clone, Debug, PartialEq)]
pub struct RoomContent {
    pub structure: Vec<Primitive>,
    pub objects: Vec<Object>,
}

/// A generated house, ready to be written.
#[derive(Clone, Debug, PartialEq)]
pub struct House {
    pub annotation: Annotation,
    pub materials: Vec<HouseMaterial>,
    pub rooms: Vec<RoomContent>,
}

/// Generates the house of `name` from `seed`, with its light baked.
pub fn generate(name: &str, seed: u64, spec: &HouseSpec) -> House {
    let mut house = furnished(name, seed, spec);
    light::bake(&mut house);
    house
}

/// The house of `name` before its light is baked (primitives' `light` empty): what
/// [`generate`] lights, for checks of the layout and the furniture that need no light.
pub fn furnished(name: &str, seed: u64, spec: &HouseSpec) -> House {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut plan = layout::plan(spec, &mut rng);
    let mut materials = Vec::new();
    let mut rooms: Vec<RoomContent> = (0..plan.rooms.len())
        .map(|r| RoomContent {
            structure: structure::room_structure(&plan, r, spec, &mut materials, &mut rng),
            objects: Vec::new(),
        })
        .collect();
    let instances = furnish::furnish(&mut plan, spec, &mut materials, &mut rooms, &mut rng);
    let annotation = Annotation {
        format: ANNOTATION_FORMAT.to_string(),
        scene: name.to_string(),
        seed: Some(seed),
        glb: format!("{name}.glb"),
        rooms: plan
            .rooms
            .iter()
            .enumerate()
            .map(|(i, r)| Room {
                id: i as u32,
                room_type: r.room_type,
                polygon: plan.interior(i).polygon(),
                floor_y_m: 0.0,
                ceiling_y_m: plan.wall_height_m,
            })
            .collect(),
        doorways: plan.doorways.clone(),
        instances,
    };
    House {
        annotation,
        materials,
        rooms,
    }
}
