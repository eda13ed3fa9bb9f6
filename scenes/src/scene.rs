//! The in-memory scene: one triangle soup ready for the renderer and the physics, split into
//! cells (rooms) with portals (doorways) between them, plus the semantic annotation.
//!
//! Conventions (Habitat's): metres, right-handed, +y up; the floor of our houses is y = 0.

use std::ops::Range;

use glam::{Mat4, Vec2, Vec3};
use serde::{Deserialize, Serialize};

pub use ieve_assets::Texture;

use crate::annotation::Annotation;

/// One vertex of the scene mesh, in world coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vertex {
    pub position: Vec3,
    pub normal: Vec3,
    /// Texture coordinates; textures repeat outside [0, 1].
    pub uv: Vec2,
    /// Index into [`Scene::textures`].
    pub texture: u32,
    /// Instance id of the annotation; 0 = no instance (walls, floors, ceilings).
    pub instance: u32,
    /// Light factor the texture is multiplied by: linear RGB in [0, 1], baked by the house
    /// generator (glTF `COLOR_0`) or [`Vertex::default_light`] for files without it.
    pub light: Vec3,
}

impl Vertex {
    /// The light of a vertex without baked light: a fixed Lambert term plus ambient, from above
    /// and slightly aside so that walls facing different ways differ (linear).
    pub fn default_light(normal: Vec3) -> Vec3 {
        const LIGHT_DIR: Vec3 = Vec3::new(0.3925, 0.8242, 0.4082);
        Vec3::splat((0.45 + 0.6 * normal.dot(LIGHT_DIR).max(0.0)).min(1.0))
    }
}

/// Axis-aligned box in world coordinates.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Aabb {
    pub min: Vec3,
    pub max: Vec3,
}

impl Aabb {
    /// The empty box (grows with [`Aabb::grow`]).
    pub const EMPTY: Aabb = Aabb {
        min: Vec3::splat(f32::INFINITY),
        max: Vec3::splat(f32::NEG_INFINITY),
    };

    pub fn grow(&mut self, p: Vec3) {
        self.min = self.min.min(p);
        self.max = self.max.max(p);
    }

    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    pub fn is_empty(&self) -> bool {
        self.min.x > self.max.x || self.min.y > self.max.y || self.min.z > self.max.z
    }

    pub fn contains(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    pub fn expanded(&self, by_m: f32) -> Aabb {
        Aabb {
            min: self.min - Vec3::splat(by_m),
            max: self.max + Vec3::splat(by_m),
        }
    }

    pub fn center(&self) -> Vec3 {
        (self.min + self.max) * 0.5
    }

    pub fn corners(&self) -> [Vec3; 8] {
        let (a, b) = (self.min, self.max);
        [
            Vec3::new(a.x, a.y, a.z),
            Vec3::new(b.x, a.y, a.z),
            Vec3::new(a.x, b.y, a.z),
            Vec3::new(b.x, b.y, a.z),
            Vec3::new(a.x, a.y, b.z),
            Vec3::new(b.x, a.y, b.z),
            Vec3::new(a.x, b.y, b.z),
            Vec3::new(b.x, b.y, b.z),
        ]
    }
}

/// A contiguous range of [`Scene::indices`] drawn together and culled together: a room of a
/// house, or one top-level node of a foreign glTF.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    pub name: String,
    /// Range into [`Scene::indices`] (a multiple of 3 long).
    pub indices: Range<u32>,
    /// Bounds of the cell's geometry.
    pub bounds: Aabb,
    /// The free space a camera can stand in for this cell to be "the camera's cell" (a room's
    /// floor-to-ceiling box); `None` for cells that are not rooms.
    pub interior: Option<Aabb>,
}

/// An opening between two cells (a doorway). The renderer sees cell `b` from `a` (and back) only
/// through the box `opening`, which spans the wall's whole thickness.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Portal {
    pub cells: [u32; 2],
    pub opening: Aabb,
}

/// A scene ready to render: one mesh, its textures, cells, portals and annotation.
#[derive(Clone, Debug)]
pub struct Scene {
    pub name: String,
    pub vertices: Vec<Vertex>,
    pub indices: Vec<u32>,
    pub textures: Vec<Texture>,
    /// Cells cover `indices` exactly, in order, without overlap.
    pub cells: Vec<Cell>,
    pub portals: Vec<Portal>,
    pub annotation: Annotation,
}

impl Scene {
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }

    pub fn bounds(&self) -> Aabb {
        self.cells
            .iter()
            .fold(Aabb::EMPTY, |acc, c| acc.union(&c.bounds))
    }

    /// Triangles of the whole scene as world-space corner triples (for physics and navigation).
    pub fn triangles(&self) -> impl Iterator<Item = [Vec3; 3]> + '_ {
        self.indices.chunks_exact(3).map(|t| {
            [
                self.vertices[t[0] as usize].position,
                self.vertices[t[1] as usize].position,
                self.vertices[t[2] as usize].position,
            ]
        })
    }
}

/// Builds a [`Scene`] cell by cell. Meshes are appended to the current cell.
#[derive(Debug, Default)]
pub struct SceneBuilder {
    vertices: Vec<Vertex>,
    indices: Vec<u32>,
    textures: Vec<Texture>,
    cells: Vec<Cell>,
    portals: Vec<Portal>,
}

impl SceneBuilder {
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a texture and returns its index.
    pub fn add_texture(&mut self, texture: Texture) -> u32 {
        self.textures.push(texture);
        (self.textures.len() - 1) as u32
    }

    /// Starts a new cell; later meshes go into it. Returns its index.
    pub fn begin_cell(&mut self, name: impl Into<String>, interior: Option<Aabb>) -> u32 {
        let start = self.indices.len() as u32;
        self.cells.push(Cell {
            name: name.into(),
            indices: start..start,
            bounds: Aabb::EMPTY,
            interior,
        });
        (self.cells.len() - 1) as u32
    }

    /// Appends a mesh (in its local frame) to the current cell, transformed by `world_from_local`.
    /// Starts an unnamed cell if none was begun.
    pub fn add_mesh(
        &mut self,
        mesh: &ieve_assets::Mesh,
        world_from_local: Mat4,
        texture: u32,
        instance: u32,
    ) {
        if self.cells.is_empty() {
            self.begin_cell("all", None);
        }
        let normal_from_local = world_from_local.inverse().transpose();
        let base = self.vertices.len() as u32;
        let cell = self.cells.last_mut().expect("a cell exists");
        for i in 0..mesh.positions.len() {
            let position = world_from_local.transform_point3(Vec3::from(mesh.positions[i]));
            let normal = normal_from_local
                .transform_vector3(Vec3::from(mesh.normals[i]))
                .normalize_or_zero();
            cell.bounds.grow(position);
            self.vertices.push(Vertex {
                position,
                normal,
                uv: Vec2::from(mesh.uvs[i]),
                texture,
                instance,
                light: Vertex::default_light(normal),
            });
        }
        // A mirroring transform flips the winding; keep front faces counter-clockwise.
        let flip = world_from_local.determinant() < 0.0;
        for t in mesh.indices.chunks_exact(3) {
            if flip {
                self.indices
                    .extend_from_slice(&[base + t[0], base + t[2], base + t[1]]);
            } else {
                self.indices
                    .extend_from_slice(&[base + t[0], base + t[1], base + t[2]]);
            }
        }
        cell.indices.end = self.indices.len() as u32;
    }

    /// Appends raw world-space vertices and indices (relative to `vertices`) to the current cell.
    pub fn add_vertices(&mut self, vertices: &[Vertex], indices: &[u32]) {
        if self.cells.is_empty() {
            self.begin_cell("all", None);
        }
        let base = self.vertices.len() as u32;
        let cell = self.cells.last_mut().expect("a cell exists");
        for v in vertices {
            cell.bounds.grow(v.position);
        }
        self.vertices.extend_from_slice(vertices);
        self.indices.extend(indices.iter().map(|i| base + i));
        cell.indices.end = self.indices.len() as u32;
    }

    pub fn add_portal(&mut self, portal: Portal) {
        self.portals.push(portal);
    }

    pub fn finish(self, name: impl Into<String>, annotation: Annotation) -> Scene {
        Scene {
            name: name.into(),
            vertices: self.vertices,
            indices: self.indices,
            textures: self.textures,
            cells: self.cells,
            portals: self.portals,
            annotation,
        }
    }
}
