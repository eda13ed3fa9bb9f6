//! Parametric furniture meshes and procedural textures for the ieve world.

pub mod mesh;
pub mod texture;
pub mod furniture;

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
