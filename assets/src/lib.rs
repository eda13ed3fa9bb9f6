//! Parametric furniture meshes and procedural textures for the ieve world.
//!
//! Two plain data types: [`Mesh`] (indexed triangles in metres, counter-clockwise front faces,
//! unit outward normals, texture coordinates) and [`Texture`] (an RGBA8 sRGB image).
//!
//! * [`mesh`] — primitive builders that append to a `Mesh` (boxes, beams, quads, discs,
//!   cylinders / cones / frustums, surfaces of revolution, tubes, ellipsoids) plus `transform`,
//!   `append`, `surface_area`, `bounds` and `validate`. Builders write UVs in metres of surface.
//! * [`texture`] — [`texture::TextureSpec`], a serde description of a procedural texture (closed
//!   set of families — wood, fabric, leather, print, tiles, plaster, carpet, leaves, ceramic,
//!   metal, plastic, screen, picture, book spines, soil — each with its colours, scales and a
//!   seed) and [`texture::render`], which draws a spec at any square resolution. Repeating
//!   families tile seamlessly, one repeat covering `tile_m` metres; decals (rug, picture,
//!   screen) cover their `size_m` once.
//! * [`furniture`] — [`furniture::generate`] samples a [`furniture::Furniture`] of a
//!   [`furniture::FurnitureKind`] from a `ChaCha8Rng`: named parts (a `Mesh` each) referencing
//!   materials (a `TextureSpec` each), its size and how it is mounted.
//!
//! Data flow: a generator builds parts in a local frame with metre UVs, normalises the frame
//! (footprint centred, lowest point at y = 0) and divides each part's UVs by its material's
//! [`texture::TextureSpec::repeat_m`], so part UVs are final texture coordinates. A scene builder
//! places the part meshes with a transform and renders each material's spec once, at whatever
//! resolution it wants. Everything is deterministic from the rng state and the spec seeds.

pub mod furniture;
pub mod mesh;
pub mod texture;

/// A triangle mesh in a local frame (metres). Front faces wind counter-clockwise.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub positions: Vec<[f32; 3]>,
    pub normals: Vec<[f32; 3]>,
    /// Texture coordinates; textures repeat outside [0, 1].
    pub uvs: Vec<[f32; 2]>,
    pub indices: Vec<u32>,
}

/// An RGBA8 image, sRGB, rows top to bottom.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    pub rgba: Vec<u8>,
}
