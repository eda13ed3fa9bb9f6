//! Procedural textures: a serde-friendly [`TextureSpec`] (closed set of families, each with its
//! colours, scales and a `seed`) and [`render`], which turns a spec into a square RGBA8
//! [`Texture`]. Everything is deterministic from the spec.
//!
//! Two kinds of textures:
//! * **repeating** ones (wood, fabric, tiles, ...) tile seamlessly; one repeat covers
//!   [`TextureSpec::tile_m`] metres of surface in both directions;
//! * **decals** (rugs, pictures, screens) are drawn once over a physical `size_m` (width, height)
//!   and are meant to span a surface exactly once; they do not tile.
//!
//! In both cases texture coordinates are `metres / repeat_m()` (see [`TextureSpec::repeat_m`]),
//! `u` to the right, `v` down the image.

mod families;
mod noise;
mod paint;
mod picture;

use rand::Rng;
use serde::{Deserialize, Serialize};

pub use noise::{cellular, fbm, hash, hash01, ridged, value};
pub use paint::{Canvas, Rgb, hsv, rgb, to_rgb};

use crate::Texture;

/// Thread interlacing of a woven fabric.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Weave {
    /// Over one, under one.
    Plain,
    /// 2/2 twill: diagonal ribs (denim, gabardine).
    Twill,
    /// Twill whose diagonal reverses every few threads (chevrons).
    Herringbone,
    /// Pairs of threads interlaced as one (basket weave).
    Basket,
}

/// Motif family of a printed fabric or wallpaper.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Motif {
    /// Flowers with petals and a centre.
    Flowers,
    /// Polka dots and rings of varied size.
    Dots,
    /// Triangles, squares, diamonds, crosses and rings.
    Geometric,
    /// Leaf sprigs.
    Sprigs,
}

/// Arrangement of ceramic tiles.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TileLayout {
    /// Straight grid.
    Grid,
    /// Every other row shifted by half a tile (brick / subway).
    Running,
    /// Alternating two colours.
    Checker,
}

/// Design of a rug.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RugPattern {
    /// Persian-style: border bands, central medallion, corner pieces, scattered florets.
    Medallion,
    /// Diagonal lattice of diamonds.
    Lattice,
    /// Kilim-style bands with zigzags.
    Stripes,
    /// Modern: large soft shapes and lines.
    Abstract,
}

/// Subject of a painting, print or TV picture.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PictureStyle {
    /// Sky, sun, clouds, mountain ridges, hills, trees, maybe a lake.
    Landscape,
    /// Overlapping shapes and strokes in a palette.
    Abstract,
    /// Mondrian-like grid of coloured rectangles.
    Geometric,
    /// The view through a window as a camera exposed for the room records it: a landscape
    /// washed out towards white (bright, low in contrast), without paint or canvas texture.
    Daylight,
}

/// A procedural texture, fully described (closed set; serde tag `family`, snake_case).
///
/// Common fields: colours are sRGB bytes; `tile_m` is the physical size (metres) of one repeat
/// of a repeating texture; `size_m` the physical (width, height) a decal covers once; `seed`
/// drives all noise and layout, so the same spec always renders the same image.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "family", rename_all = "snake_case")]
pub enum TextureSpec {
    /// Wood: grain lines distorted by noise and knots, pores, optional plank seams.
    Wood {
        light: Rgb,
        dark: Rgb,
        /// Growth rings across one repeat (along v).
        rings: u32,
        /// Grain waviness (0..1).
        distortion: f32,
        /// Knots per repeat.
        knots: u32,
        /// Planks across one repeat (0 = one solid board, no seams).
        planks: u32,
        tile_m: f32,
        seed: u64,
    },
    /// Woven fabric: individual warp (vertical) and weft (horizontal) threads with shading,
    /// per-thread colour variation, slubs and fuzz.
    Fabric {
        weave: Weave,
        warp: Rgb,
        weft: Rgb,
        /// Threads per repeat in each direction.
        threads: u32,
        /// Per-thread irregularity (0..1).
        slub: f32,
        /// Fibre fuzz noise (0..1).
        fuzz: f32,
        tile_m: f32,
        seed: u64,
    },
    /// Leather: pebbled grain cells, mottling, creases.
    Leather {
        color: Rgb,
        /// Grain cells per repeat.
        grain: u32,
        creases: f32,
        tile_m: f32,
        seed: u64,
    },
    /// Printed fabric or wallpaper: scattered motifs on a ground.
    Print {
        ground: Rgb,
        palette: Vec<Rgb>,
        motif: Motif,
        /// Motifs per repeat (about).
        count: u32,
        /// Motif radius as a fraction of the repeat.
        motif_size: f32,
        tile_m: f32,
        seed: u64,
    },
    /// Ceramic or stone tiles with grout, bevels, per-tile variation, speckle and veins.
    Tiles {
        color: Rgb,
        color2: Rgb,
        grout: Rgb,
        /// Tiles per repeat along u and v.
        grid: [u32; 2],
        layout: TileLayout,
        /// Grout width as a fraction of a tile.
        grout_width: f32,
        variation: f32,
        speckle: f32,
        /// Marble veining strength (0 = none).
        marble: f32,
        tile_m: f32,
        seed: u64,
    },
    /// Painted plaster (walls, ceilings): subtle noise, roller laps, orange peel.
    Plaster {
        color: Rgb,
        noise: f32,
        roller: f32,
        tile_m: f32,
        seed: u64,
    },
    /// A rug design (decal over `size_m` = width, length).
    Carpet {
        field: Rgb,
        border: Rgb,
        accent: Rgb,
        ink: Rgb,
        pattern: RugPattern,
        size_m: [f32; 2],
        seed: u64,
    },
    /// Overlapping leaves with midribs and veins on a shadowed ground.
    Leaves {
        dark: Rgb,
        light: Rgb,
        /// Leaf length as a fraction of the repeat.
        leaf_size: f32,
        count: u32,
        tile_m: f32,
        seed: u64,
    },
    /// Glazed ceramic: off-white, faint glaze variation, speckle.
    Ceramic {
        color: Rgb,
        speckle: f32,
        tile_m: f32,
        seed: u64,
    },
    /// Brushed metal: streaks along u, scratches.
    Metal {
        color: Rgb,
        brush: f32,
        tile_m: f32,
        seed: u64,
    },
    /// Moulded plastic: fine stipple, mottling.
    Plastic {
        color: Rgb,
        stipple: f32,
        tile_m: f32,
        seed: u64,
    },
    /// A TV screen (decal): dark glass with a reflection gradient, or a picture when `image`.
    Screen {
        image: Option<PictureStyle>,
        size_m: [f32; 2],
        seed: u64,
    },
    /// A painting / print (decal); an empty palette means one drawn from the seed.
    Picture {
        style: PictureStyle,
        palette: Vec<Rgb>,
        size_m: [f32; 2],
        seed: u64,
    },
    /// Rows of book spines (vertical strips, bands, titles), repeating along u.
    Spines {
        palette: Vec<Rgb>,
        tile_m: f32,
        seed: u64,
    },
    /// Potting soil: dark crumbs and pebbles.
    Soil { color: Rgb, tile_m: f32, seed: u64 },
}

/// The family of a [`TextureSpec`], for sampling random specs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    Wood,
    Fabric,
    Leather,
    Print,
    Tiles,
    Plaster,
    Carpet,
    Leaves,
    Ceramic,
    Metal,
    Plastic,
    Screen,
    Picture,
    Spines,
    Soil,
}

impl Family {
    /// Every family.
    pub const ALL: [Family; 15] = [
        Family::Wood,
        Family::Fabric,
        Family::Leather,
        Family::Print,
        Family::Tiles,
        Family::Plaster,
        Family::Carpet,
        Family::Leaves,
        Family::Ceramic,
        Family::Metal,
        Family::Plastic,
        Family::Screen,
        Family::Picture,
        Family::Spines,
        Family::Soil,
    ];
}

/// How a repeating texture divides into units whose edges are seams in the image (the tiles of
/// [`TextureSpec::Tiles`], the boards of a planked [`TextureSpec::Wood`]), in repeat units.
///
/// A surface can be laid as patches whose edges follow these seams, each patch showing the
/// texture shifted by whole units: the seams hide the patch edges, and the surface no longer
/// repeats the texture exactly (stochastic tiling at the unit level).
#[derive(Clone, Debug, PartialEq)]
pub struct Lattice {
    /// Units per repeat along u, and rows of units per repeat along v.
    pub units: [u32; 2],
    /// Where the units of row `j` start along u: at `row_offsets[j] + i / units[0]`.
    pub row_offsets: Vec<f32>,
    /// Shifts along v keep the layout only in multiples of this many rows (2 for a running
    /// bond, whose rows alternate).
    pub row_step: u32,
    /// A shift by `(du, dv)` units keeps the image's pattern only when `du + dv` is even (a
    /// checkerboard of two colours).
    pub even_shifts: bool,
}

impl Lattice {
    /// Whether every row's units start at the same u (a patch may then span rows).
    pub fn rows_aligned(&self) -> bool {
        self.row_offsets.iter().all(|&o| o == 0.0)
    }
}

impl TextureSpec {
    /// The family of this spec.
    pub fn family(&self) -> Family {
        match self {
            TextureSpec::Wood { .. } => Family::Wood,
            TextureSpec::Fabric { .. } => Family::Fabric,
            TextureSpec::Leather { .. } => Family::Leather,
            TextureSpec::Print { .. } => Family::Print,
            TextureSpec::Tiles { .. } => Family::Tiles,
            TextureSpec::Plaster { .. } => Family::Plaster,
            TextureSpec::Carpet { .. } => Family::Carpet,
            TextureSpec::Leaves { .. } => Family::Leaves,
            TextureSpec::Ceramic { .. } => Family::Ceramic,
            TextureSpec::Metal { .. } => Family::Metal,
            TextureSpec::Plastic { .. } => Family::Plastic,
            TextureSpec::Screen { .. } => Family::Screen,
            TextureSpec::Picture { .. } => Family::Picture,
            TextureSpec::Spines { .. } => Family::Spines,
            TextureSpec::Soil { .. } => Family::Soil,
        }
    }

    /// The seed of this spec.
    pub fn seed(&self) -> u64 {
        match self {
            TextureSpec::Wood { seed, .. }
            | TextureSpec::Fabric { seed, .. }
            | TextureSpec::Leather { seed, .. }
            | TextureSpec::Print { seed, .. }
            | TextureSpec::Tiles { seed, .. }
            | TextureSpec::Plaster { seed, .. }
            | TextureSpec::Carpet { seed, .. }
            | TextureSpec::Leaves { seed, .. }
            | TextureSpec::Ceramic { seed, .. }
            | TextureSpec::Metal { seed, .. }
            | TextureSpec::Plastic { seed, .. }
            | TextureSpec::Screen { seed, .. }
            | TextureSpec::Picture { seed, .. }
            | TextureSpec::Spines { seed, .. }
            | TextureSpec::Soil { seed, .. } => *seed,
        }
    }

    /// The seams of a tiled or planked texture ([`Lattice`]); `None` for textures without
    /// seams (a solid board, paint, fabric, decals).
    pub fn lattice(&self) -> Option<Lattice> {
        families::lattice(self)
    }

    /// Whether this shows daylight as it is (the view through a window,
    /// [`PictureStyle::Daylight`]): a light bake gives it full light instead of the room's.
    pub fn is_unlit(&self) -> bool {
        matches!(
            self,
            TextureSpec::Picture {
                style: PictureStyle::Daylight,
                ..
            }
        )
    }

    /// Whether this is a decal (drawn once over `size_m`, not tileable).
    pub fn is_decal(&self) -> bool {
        matches!(
            self,
            TextureSpec::Carpet { .. } | TextureSpec::Screen { .. } | TextureSpec::Picture { .. }
        )
    }

    /// Physical size (metres) one repeat of the texture covers along u and along v. For
    /// repeating textures both are [`TextureSpec::tile_m`]; for decals it is `size_m`.
    pub fn repeat_m(&self) -> [f32; 2] {
        match self {
            TextureSpec::Carpet { size_m, .. }
            | TextureSpec::Screen { size_m, .. }
            | TextureSpec::Picture { size_m, .. } => [size_m[0].max(1e-3), size_m[1].max(1e-3)],
            _ => [self.tile_m(); 2],
        }
    }

    /// Physical size (metres) one texture repeat covers. For decals (which are not square in
    /// general) the larger side of `size_m`; use [`TextureSpec::repeat_m`] to map them.
    pub fn tile_m(&self) -> f32 {
        match self {
            TextureSpec::Wood { tile_m, .. }
            | TextureSpec::Fabric { tile_m, .. }
            | TextureSpec::Leather { tile_m, .. }
            | TextureSpec::Print { tile_m, .. }
            | TextureSpec::Tiles { tile_m, .. }
            | TextureSpec::Plaster { tile_m, .. }
            | TextureSpec::Leaves { tile_m, .. }
            | TextureSpec::Ceramic { tile_m, .. }
            | TextureSpec::Metal { tile_m, .. }
            | TextureSpec::Plastic { tile_m, .. }
            | TextureSpec::Spines { tile_m, .. }
            | TextureSpec::Soil { tile_m, .. } => tile_m.max(1e-3),
            TextureSpec::Carpet { size_m, .. }
            | TextureSpec::Screen { size_m, .. }
            | TextureSpec::Picture { size_m, .. } => size_m[0].max(size_m[1]).max(1e-3),
        }
    }

    /// A random spec of `family` with realistic colours and scales (decals get a random
    /// `size_m`; override it for a particular surface).
    pub fn random(family: Family, rng: &mut impl Rng) -> TextureSpec {
        families::random_spec(family, rng)
    }
}

/// A colour near `c`: hue shifted by up to `dh` turns, saturation and value scaled by up to
/// `±ds`, `±dv` (for sampling per-instance colours).
pub fn jitter_colour(c: Rgb, rng: &mut impl Rng, dh: f32, ds: f32, dv: f32) -> Rgb {
    families::jitter(c, rng, dh, ds, dv)
}

/// Renders `spec` into a `size_px` × `size_px` RGBA8 texture (`size_px` is clamped to ≥ 4).
pub fn render(spec: &TextureSpec, size_px: u32) -> Texture {
    let n = size_px.max(4) as usize;
    let canvas = match spec {
        TextureSpec::Carpet { .. } | TextureSpec::Screen { .. } | TextureSpec::Picture { .. } => {
            picture::render_decal(spec, n)
        }
        _ => families::render_repeating(spec, n),
    };
    canvas.to_texture()
}

#[cfg(test)]
mod tests;
