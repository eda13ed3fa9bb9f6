//! Parametric furniture: [`generate`] samples one instance of a [`FurnitureKind`] from an rng —
//! shape parameters, a human-readable variant name, and its own materials (texture specs with
//! colours and seeds drawn from the rng).
//!
//! Local frame of every [`Furniture`]: metres, y up, the lowest point at y = 0, the footprint
//! centred on the origin, width along x, depth along z, the front facing +z. All geometry lies in
//! the box `[-w/2, w/2] × [0, h] × [-d/2, d/2]` given by `size_m` (tight: `size_m` is the
//! bounding box of the parts). Wall-mounted items ([`Mount::Wall`]) have their back on the wall
//! plane z = -d/2. Part UVs are final texture coordinates (metres divided by the material's
//! [`TextureSpec::repeat_m`]).

mod bathroom;
mod decor;
mod seating;
mod sleeping;
mod storage;

use glam::Vec3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::Mesh;
use crate::mesh::{BoxFaces, Caps};
use crate::texture::{Family, Rgb, TextureSpec, Weave};

/// What a piece of furniture is. The first six (chair, couch, plant, bed, toilet, tv) are the
/// IIN goal categories; the rest is clutter and look-alikes. Serialised in snake_case.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[serde(rename_all = "snake_case")]
pub enum FurnitureKind {
    Chair,
    Couch,
    Plant,
    Bed,
    Toilet,
    Tv,
    Table,
    Cabinet,
    Shelf,
    Rug,
    Lamp,
    Picture,
    Desk,
    Counter,
    Sink,
    Nightstand,
    /// Bar or low stool (a chair look-alike without a back).
    Stool,
    /// Tall wardrobe / armoire.
    Wardrobe,
    /// A window in an outside wall: frame, sill, mullions and the view through the glass.
    Window,
}

impl FurnitureKind {
    /// Every kind.
    pub const ALL: [FurnitureKind; 19] = [
        FurnitureKind::Chair,
        FurnitureKind::Couch,
        FurnitureKind::Plant,
        FurnitureKind::Bed,
        FurnitureKind::Toilet,
        FurnitureKind::Tv,
        FurnitureKind::Table,
        FurnitureKind::Cabinet,
        FurnitureKind::Shelf,
        FurnitureKind::Rug,
        FurnitureKind::Lamp,
        FurnitureKind::Picture,
        FurnitureKind::Desk,
        FurnitureKind::Counter,
        FurnitureKind::Sink,
        FurnitureKind::Nightstand,
        FurnitureKind::Stool,
        FurnitureKind::Wardrobe,
        FurnitureKind::Window,
    ];

    /// The six IIN goal categories.
    pub const GOALS: [FurnitureKind; 6] = [
        FurnitureKind::Chair,
        FurnitureKind::Couch,
        FurnitureKind::Plant,
        FurnitureKind::Bed,
        FurnitureKind::Toilet,
        FurnitureKind::Tv,
    ];

    /// Whether this kind is an IIN goal category.
    pub fn is_goal(self) -> bool {
        Self::GOALS.contains(&self)
    }

    /// The goal category name as in Habitat's InstanceImageNav datasets (`"tv_monitor"` for
    /// TVs), `None` for clutter.
    pub fn goal_category(self) -> Option<&'static str> {
        match self {
            FurnitureKind::Chair => Some("chair"),
            FurnitureKind::Couch => Some("couch"),
            FurnitureKind::Plant => Some("plant"),
            FurnitureKind::Bed => Some("bed"),
            FurnitureKind::Toilet => Some("toilet"),
            FurnitureKind::Tv => Some("tv_monitor"),
            _ => None,
        }
    }

    /// A lowercase name ("chair", "nightstand", ...).
    pub fn name(self) -> &'static str {
        match self {
            FurnitureKind::Chair => "chair",
            FurnitureKind::Couch => "couch",
            FurnitureKind::Plant => "plant",
            FurnitureKind::Bed => "bed",
            FurnitureKind::Toilet => "toilet",
            FurnitureKind::Tv => "tv",
            FurnitureKind::Table => "table",
            FurnitureKind::Cabinet => "cabinet",
            FurnitureKind::Shelf => "shelf",
            FurnitureKind::Rug => "rug",
            FurnitureKind::Lamp => "lamp",
            FurnitureKind::Picture => "picture",
            FurnitureKind::Desk => "desk",
            FurnitureKind::Counter => "counter",
            FurnitureKind::Sink => "sink",
            FurnitureKind::Nightstand => "nightstand",
            FurnitureKind::Stool => "stool",
            FurnitureKind::Wardrobe => "wardrobe",
            FurnitureKind::Window => "window",
        }
    }

    /// Triangle budget of one instance (meshes are rendered on a CPU rasteriser).
    pub fn triangle_budget(self) -> usize {
        match self {
            FurnitureKind::Chair => 600,
            FurnitureKind::Couch => 900,
            FurnitureKind::Bed => 700,
            FurnitureKind::Toilet => 1200,
            FurnitureKind::Plant => 1500,
            FurnitureKind::Tv => 200,
            _ => 600,
        }
    }
}

/// Whether `kind` is one of the six IIN goal categories.
pub fn is_goal(kind: FurnitureKind) -> bool {
    kind.is_goal()
}

/// How an item is placed in a room.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mount", rename_all = "snake_case")]
pub enum Mount {
    /// Stands on the floor, or on whatever surface it is put on (table lamps, standing TVs).
    Floor,
    /// Hangs on a wall: its back (local z = -size_m\[2\]/2) touches the wall; `bottom_m` is the
    /// suggested height of its lowest point (local y = 0) above the floor.
    Wall { bottom_m: f32 },
}

/// A named surface finish of one piece of furniture.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// What it covers ("upholstery", "frame", "screen", ...).
    pub name: String,
    /// How to draw it; part UVs are already divided by its `repeat_m()`.
    pub texture: TextureSpec,
}

/// One mesh of a piece of furniture with one material.
#[derive(Clone, Debug, PartialEq)]
pub struct Part {
    /// What it is ("seat", "legs", "screen", "leaves", ...); not unique across materials.
    pub name: String,
    /// Geometry in the furniture's local frame; UVs are final texture coordinates.
    pub mesh: Mesh,
    /// Index into [`Furniture::materials`].
    pub material: usize,
}

/// One generated piece of furniture (see the module docs for the frame).
#[derive(Clone, Debug, PartialEq)]
pub struct Furniture {
    /// The family it was generated from.
    pub kind: FurnitureKind,
    /// Human-readable variant ("armchair", "3-seat with chaise", "wall-hung", ...).
    pub variant: String,
    /// Its meshes, one material each.
    pub parts: Vec<Part>,
    /// Its materials (each used by at least one part).
    pub materials: Vec<Material>,
    /// Bounding box size (width x, height y, depth z), metres.
    pub size_m: [f32; 3],
    /// Floor-standing or wall-mounted.
    pub mount: Mount,
}

impl Furniture {
    /// Total number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.parts.iter().map(|p| p.mesh.triangle_count()).sum()
    }

    /// Total surface area of all parts, square metres.
    pub fn surface_area(&self) -> f32 {
        self.parts.iter().map(|p| p.mesh.surface_area()).sum()
    }

    /// All parts merged into one mesh (materials dropped).
    pub fn merged_mesh(&self) -> Mesh {
        let mut m = Mesh::new();
        for p in &self.parts {
            m.append(&p.mesh);
        }
        m
    }

    /// The first part called `name`.
    pub fn part(&self, name: &str) -> Option<&Part> {
        self.parts.iter().find(|p| p.name == name)
    }

    /// The material of `part`.
    pub fn material_of(&self, part: &Part) -> Option<&Material> {
        self.materials.get(part.material)
    }
}

/// Samples one instance of `kind`. Deterministic: the same rng state gives the same furniture.
pub fn generate(kind: FurnitureKind, rng: &mut ChaCha8Rng) -> Furniture {
    let mut b = Builder::default();
    let (variant, mount) = match kind {
        FurnitureKind::Chair => seating::chair(&mut b, rng),
        FurnitureKind::Couch => seating::couch(&mut b, rng),
        FurnitureKind::Stool => seating::stool(&mut b, rng),
        FurnitureKind::Bed => sleeping::bed(&mut b, rng),
        FurnitureKind::Nightstand => sleeping::nightstand(&mut b, rng),
        FurnitureKind::Wardrobe => sleeping::wardrobe(&mut b, rng),
        FurnitureKind::Table => storage::table(&mut b, rng),
        FurnitureKind::Cabinet => storage::cabinet(&mut b, rng),
        FurnitureKind::Shelf => storage::shelf(&mut b, rng),
        FurnitureKind::Desk => storage::desk(&mut b, rng),
        FurnitureKind::Counter => storage::counter(&mut b, rng),
        FurnitureKind::Toilet => bathroom::toilet(&mut b, rng),
        FurnitureKind::Sink => bathroom::sink(&mut b, rng),
        FurnitureKind::Plant => decor::plant(&mut b, rng),
        FurnitureKind::Rug => decor::rug(&mut b, rng),
        FurnitureKind::Lamp => decor::lamp(&mut b, rng),
        FurnitureKind::Picture => decor::picture(&mut b, rng),
        FurnitureKind::Tv => decor::tv(&mut b, rng),
        FurnitureKind::Window => decor::window(&mut b, rng),
    };
    b.finish(kind, variant, mount)
}

// -------------------------------------------------------------------------------------------
// Builder
// -------------------------------------------------------------------------------------------

/// Collects parts (meshes in metres-of-surface UVs) and materials while a generator runs.
#[derive(Default)]
pub(crate) struct Builder {
    parts: Vec<(String, usize, Mesh)>,
    materials: Vec<Material>,
}

impl Builder {
    /// Adds a material and returns its index.
    pub(crate) fn material(&mut self, name: &str, texture: TextureSpec) -> usize {
        self.materials.push(Material {
            name: name.to_string(),
            texture,
        });
        self.materials.len() - 1
    }

    /// The mesh of part `name` with material `mat`, created on first use.
    pub(crate) fn mesh(&mut self, name: &str, mat: usize) -> &mut Mesh {
        let i = match self
            .parts
            .iter()
            .position(|(n, m, _)| n == name && *m == mat)
        {
            Some(i) => i,
            None => {
                self.parts.push((name.to_string(), mat, Mesh::new()));
                self.parts.len() - 1
            }
        };
        &mut self.parts[i].2
    }

    /// Normalises the frame (footprint centred, lowest point at y = 0), converts UVs to texture
    /// coordinates and computes `size_m`.
    fn finish(self, kind: FurnitureKind, variant: String, mount: Mount) -> Furniture {
        let parts: Vec<(String, usize, Mesh)> = self
            .parts
            .into_iter()
            .filter(|(_, _, m)| !m.is_empty())
            .collect();
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for (_, _, m) in &parts {
            if let Some((a, b)) = m.bounds() {
                lo = lo.min(a);
                hi = hi.max(b);
            }
        }
        if !lo.is_finite() || !hi.is_finite() {
            lo = Vec3::ZERO;
            hi = Vec3::ZERO;
        }
        let shift = Vec3::new(-(lo.x + hi.x) * 0.5, -lo.y, -(lo.z + hi.z) * 0.5);
        // Drop materials no part uses (a generator may create one for an optional part).
        let mut remap = vec![usize::MAX; self.materials.len()];
        let mut materials = Vec::new();
        for (i, m) in self.materials.into_iter().enumerate() {
            if parts.iter().any(|(_, pm, _)| *pm == i) {
                remap[i] = materials.len();
                materials.push(m);
            }
        }
        let parts = parts
            .into_iter()
            .map(|(name, material, mut mesh)| {
                let material = remap.get(material).copied().unwrap_or(0);
                mesh.translate(shift);
                let [ru, rv] = materials
                    .get(material)
                    .map(|m| m.texture.repeat_m())
                    .unwrap_or([1.0, 1.0]);
                mesh.scale_uvs(1.0 / ru, 1.0 / rv);
                Part {
                    name,
                    mesh,
                    material,
                }
            })
            .collect();
        let size = hi - lo;
        Furniture {
            kind,
            variant,
            parts,
            materials,
            size_m: size.to_array(),
            mount,
        }
    }
}

// -------------------------------------------------------------------------------------------
// Sampling helpers
// -------------------------------------------------------------------------------------------

/// Uniform in `[a, b)` (or `a` when the range is empty).
pub(crate) fn uni(rng: &mut ChaCha8Rng, a: f32, b: f32) -> f32 {
    if b > a { rng.random_range(a..b) } else { a }
}

/// True with probability `p`.
pub(crate) fn chance(rng: &mut ChaCha8Rng, p: f64) -> bool {
    rng.random_bool(p.clamp(0.0, 1.0))
}

/// A random element.
pub(crate) fn pick<T: Copy>(rng: &mut ChaCha8Rng, xs: &[T]) -> T {
    xs[rng.random_range(0..xs.len())]
}

/// A colour near `c`.
pub(crate) fn near(rng: &mut ChaCha8Rng, c: Rgb, dh: f32, ds: f32, dv: f32) -> Rgb {
    crate::texture::jitter_colour(c, rng, dh, ds, dv)
}

// -------------------------------------------------------------------------------------------
// Materials
// -------------------------------------------------------------------------------------------

/// Solid furniture wood (no plank seams).
pub(crate) fn wood(rng: &mut ChaCha8Rng) -> TextureSpec {
    let mut spec = TextureSpec::random(Family::Wood, rng);
    if let TextureSpec::Wood {
        knots,
        planks,
        tile_m,
        ..
    } = &mut spec
    {
        *knots = (*knots).min(2);
        *planks = 0;
        *tile_m = uni(rng, 0.5, 0.9);
    }
    spec
}

/// Wood with plank seams (table tops, bed frames, floors).
pub(crate) fn planked_wood(rng: &mut ChaCha8Rng) -> TextureSpec {
    let mut spec = wood(rng);
    if let TextureSpec::Wood { planks, .. } = &mut spec {
        *planks = rng.random_range(3..6);
    }
    spec
}

/// Upholstery: mostly woven fabric, sometimes leather or a print.
pub(crate) fn upholstery(rng: &mut ChaCha8Rng) -> TextureSpec {
    let r = rng.random::<f32>();
    if r < 0.68 {
        TextureSpec::random(Family::Fabric, rng)
    } else if r < 0.86 {
        TextureSpec::random(Family::Leather, rng)
    } else {
        TextureSpec::random(Family::Print, rng)
    }
}

/// A woven fabric in a given colour family.
pub(crate) fn fabric_in(rng: &mut ChaCha8Rng, base: Rgb) -> TextureSpec {
    let warp = near(rng, base, 0.02, 0.15, 0.1);
    let weft = near(rng, warp, 0.01, 0.1, 0.15);
    TextureSpec::Fabric {
        weave: pick(
            rng,
            &[
                Weave::Plain,
                Weave::Twill,
                Weave::Basket,
                Weave::Herringbone,
            ],
        ),
        warp,
        weft,
        threads: rng.random_range(40..80),
        slub: uni(rng, 0.08, 0.3),
        fuzz: uni(rng, 0.2, 0.7),
        tile_m: uni(rng, 0.12, 0.25),
        seed: rng.random(),
    }
}

/// Bed linen: light plain fabric or a print.
pub(crate) fn linen(rng: &mut ChaCha8Rng) -> TextureSpec {
    if chance(rng, 0.35) {
        TextureSpec::random(Family::Print, rng)
    } else {
        let base = pick(
            rng,
            &[
                [236, 234, 228],
                [226, 220, 206],
                [200, 206, 214],
                [214, 200, 196],
                [180, 186, 176],
                [150, 156, 166],
                [90, 100, 120],
                [230, 226, 214],
            ],
        );
        fabric_in(rng, base)
    }
}

/// Painted / lacquered surface (modern furniture fronts).
pub(crate) fn paint(rng: &mut ChaCha8Rng) -> TextureSpec {
    let base = pick(
        rng,
        &[
            [238, 236, 230],
            [226, 222, 212],
            [40, 40, 42],
            [90, 96, 104],
            [60, 80, 110],
            [120, 140, 120],
            [190, 180, 160],
            [150, 60, 50],
            [200, 200, 200],
        ],
    );
    TextureSpec::Plastic {
        color: near(rng, base, 0.01, 0.15, 0.06),
        stipple: uni(rng, 0.25, 0.6),
        tile_m: uni(rng, 0.2, 0.4),
        seed: rng.random(),
    }
}

/// Wood or paint for case furniture.
pub(crate) fn case_finish(rng: &mut ChaCha8Rng) -> TextureSpec {
    if chance(rng, 0.65) {
        wood(rng)
    } else {
        paint(rng)
    }
}

/// Metal (legs, handles, frames).
pub(crate) fn metal(rng: &mut ChaCha8Rng) -> TextureSpec {
    TextureSpec::random(Family::Metal, rng)
}

/// Dark plastic (TV bezels, casters).
pub(crate) fn black_plastic(rng: &mut ChaCha8Rng) -> TextureSpec {
    let v = rng.random_range(18..50u8);
    TextureSpec::Plastic {
        color: [v, v, v.saturating_add(2)],
        stipple: uni(rng, 0.3, 0.8),
        tile_m: 0.3,
        seed: rng.random(),
    }
}

/// Glazed ceramic (toilets, sinks, pots).
pub(crate) fn ceramic(rng: &mut ChaCha8Rng) -> TextureSpec {
    TextureSpec::random(Family::Ceramic, rng)
}

// -------------------------------------------------------------------------------------------
// Geometry helpers shared by the generators
// -------------------------------------------------------------------------------------------

/// A square leg standing on the floor (no bottom face).
pub(crate) fn leg_box(m: &mut Mesh, x: f32, z: f32, w: f32, h: f32) {
    m.add_box_faces(
        Vec3::new(x - w * 0.5, 0.0, z - w * 0.5),
        Vec3::new(x + w * 0.5, h, z + w * 0.5),
        BoxFaces::NO_BOTTOM,
    );
}

/// A round, possibly tapered leg standing on the floor.
pub(crate) fn leg_round(m: &mut Mesh, x: f32, z: f32, r_bottom: f32, r_top: f32, h: f32) {
    m.add_frustum(Vec3::new(x, 0.0, z), r_bottom, r_top, h, 8, Caps::TOP, 1.0);
}

/// A horizontal bar handle on a front at `z` (pointing +z), centred on `(x, y)`.
pub(crate) fn bar_handle(m: &mut Mesh, x: f32, y: f32, z: f32, len: f32, vertical: bool) {
    let (hx, hy) = if vertical {
        (0.006, len * 0.5)
    } else {
        (len * 0.5, 0.006)
    };
    m.add_box_faces(
        Vec3::new(x - hx, y - hy, z),
        Vec3::new(x + hx, y + hy, z + 0.025),
        BoxFaces::ALL.without(BoxFaces::BACK),
    );
}

/// A small knob on a front at `z`.
pub(crate) fn knob(m: &mut Mesh, x: f32, y: f32, z: f32) {
    m.add_box_faces(
        Vec3::new(x - 0.012, y - 0.012, z),
        Vec3::new(x + 0.012, y + 0.012, z + 0.022),
        BoxFaces::ALL.without(BoxFaces::BACK),
    );
}

/// An upright quad on the plane z = `z` facing +z spanning `[x0, x0 + w] × [y0, y0 + h]`, with
/// decal UVs: metres from the top-left corner (so dividing by the decal's `size_m = [w, h]`
/// maps it exactly once).
pub(crate) fn front_decal(m: &mut Mesh, x0: f32, y0: f32, z: f32, w: f32, h: f32) {
    let n = Vec3::Z;
    let base = m.positions.len() as u32;
    m.push_vertex(Vec3::new(x0, y0, z), n, glam::Vec2::new(0.0, h));
    m.push_vertex(Vec3::new(x0 + w, y0, z), n, glam::Vec2::new(w, h));
    m.push_vertex(Vec3::new(x0 + w, y0 + h, z), n, glam::Vec2::new(w, 0.0));
    m.push_vertex(Vec3::new(x0, y0 + h, z), n, glam::Vec2::new(0.0, 0.0));
    m.push_triangle(base, base + 1, base + 2);
    m.push_triangle(base, base + 2, base + 3);
}

/// A drawer or door front: a thin box on the plane z = `z` (its back), `[x0, x1] × [y0, y1]`.
pub(crate) fn front_panel(m: &mut Mesh, x0: f32, x1: f32, y0: f32, y1: f32, z: f32, t: f32) {
    m.add_box_faces(
        Vec3::new(x0, y0, z),
        Vec3::new(x1, y1, z + t),
        BoxFaces::ALL.without(BoxFaces::BACK),
    );
}

#[cfg(test)]
mod tests;
