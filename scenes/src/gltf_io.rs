//! glTF 2.0 binary (`.glb`) writing of generated houses, and loading of any `.glb` with our
//! annotation file into a [`Scene`].
//!
//! Layout of our files: one root node per room (`extras.ieve_room`), holding the room's structure
//! mesh and one child node per object instance (`extras.ieve_instance`, name = instance name,
//! parts in the object's local frame under a translation + rotation). Textures are embedded as
//! JPEG; mip chains are built by the renderer at upload. Foreign files: every root node is a
//! cell; instance ids come from `extras.ieve_instance` or from the annotation instance whose
//! `name` equals the node's name, inherited by child nodes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use glam::{Mat4, Vec2, Vec3, Vec4};
use ieve_assets::Texture;
use rayon::prelude::*;
use serde_json::{Value, json};

use crate::annotation::Annotation;
use crate::error::{Result, SceneError, read};
use crate::house::{House, Primitive};
use crate::scene::{Aabb, Portal, Scene, SceneBuilder, Vertex};

/// JPEG quality of embedded textures.
const JPEG_QUALITY: u8 = 90;

/// Renders the house's textures (in parallel; each is independent, so the bytes do not depend
/// on the thread count).
pub fn render_textures(house: &House) -> Vec<Texture> {
    house
        .materials
        .par_iter()
        .map(|m| ieve_assets::texture::render(&m.texture, m.size_px))
        .collect()
}

fn encode_jpeg(t: &Texture) -> Vec<u8> {
    let rgb: Vec<u8> = t
        .rgba
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    let mut out = Vec::new();
    let mut enc = image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, JPEG_QUALITY);
    // Encoding an in-memory buffer of the right size cannot fail.
    enc.encode(&rgb, t.width, t.height, image::ExtendedColorType::Rgb8)
        .expect("JPEG encoding of an in-memory RGB buffer");
    out
}

/// Accumulates the binary chunk and the JSON arrays that index into it.
#[derive(Default)]
struct GlbBuilder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
    meshes: Vec<Value>,
}

impl GlbBuilder {
    fn view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut v = json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()});
        if let Some(t) = target {
            v["target"] = json!(t);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(v);
        self.views.len() - 1
    }

    fn floats<const N: usize>(&mut self, data: &[[f32; N]], ty: &str, bounds: bool) -> usize {
        let bytes: Vec<u8> = data
            .iter()
            .flatten()
            .flat_map(|f| f.to_le_bytes())
            .collect();
        let view = self.view(&bytes, Some(34962));
        let mut a =
            json!({"bufferView": view, "componentType": 5126, "count": data.len(), "type": ty});
        if bounds {
            let mut lo = [f32::INFINITY; N];
            let mut hi = [f32::NEG_INFINITY; N];
            for p in data {
                for k in 0..N {
                    lo[k] = lo[k].min(p[k]);
                    hi[k] = hi[k].max(p[k]);
                }
            }
            a["min"] = json!(lo.to_vec());
            a["max"] = json!(hi.to_vec());
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    fn indices(&mut self, data: &[u32]) -> usize {
        let bytes: Vec<u8> = data.iter().flat_map(|i| i.to_le_bytes()).collect();
        let view = self.view(&bytes, Some(34963));
        self.accessors
            .push(json!({"bufferView": view, "componentType": 5125, "count": data.len(), "type": "SCALAR"}));
        self.accessors.len() - 1
    }

    fn mesh(&mut self, name: &str, prims: &[Primitive]) -> usize {
        let primitives: Vec<Value> = prims
            .iter()
            .map(|p| {
                let m = &p.mesh;
                let pos = self.floats(&m.positions, "VEC3", true);
                let nrm = self.floats(&m.normals, "VEC3", false);
                let uv = self.floats(&m.uvs, "VEC2", false);
                let mut attributes = json!({"POSITION": pos, "NORMAL": nrm, "TEXCOORD_0": uv});
                if !p.light.is_empty() {
                    attributes["COLOR_0"] = json!(self.floats(&p.light, "VEC3", false));
                }
                let idx = self.indices(&m.indices);
                json!({"attributes": attributes, "indices": idx, "material": p.material,
                       "mode": 4})
            })
            .collect();
        self.meshes
            .push(json!({"name": name, "primitives": primitives}));
        self.meshes.len() - 1
    }
}

/// Serialises a house (with its rendered textures, one per material) as a `.glb`.
pub fn write_glb(house: &House, textures: &[Texture]) -> Vec<u8> {
    let mut b = GlbBuilder::default();
    let mut nodes: Vec<Value> = Vec::new();
    let mut roots = Vec::new();
    for (r, room) in house.rooms.iter().enumerate() {
        let mut children = Vec::new();
        let mesh = b.mesh(&format!("room_{r}_structure"), &room.structure);
        nodes.push(json!({"name": format!("room_{r}_structure"), "mesh": mesh}));
        children.push(nodes.len() - 1);
        for o in &room.objects {
            let mesh = b.mesh(&o.name, &o.primitives);
            nodes.push(json!({
                "name": o.name, "mesh": mesh,
                "translation": o.translation.to_array(),
                "rotation": o.rotation.to_array(),
                "extras": {"ieve_instance": o.instance},
            }));
            children.push(nodes.len() - 1);
        }
        nodes.push(
            json!({"name": format!("room_{r}"), "children": children, "extras": {"ieve_room": r}}),
        );
        roots.push(nodes.len() - 1);
    }
    let encoded: Vec<Vec<u8>> = textures.par_iter().map(encode_jpeg).collect();
    let mut images = Vec::new();
    for (m, jpeg) in house.materials.iter().zip(&encoded) {
        let view = b.view(jpeg, None);
        images.push(json!({"name": m.name, "bufferView": view, "mimeType": "image/jpeg"}));
    }
    let materials: Vec<Value> = house
        .materials
        .iter()
        .enumerate()
        .map(|(i, m)| {
            json!({"name": m.name, "pbrMetallicRoughness": {
                "baseColorTexture": {"index": i}, "metallicFactor": 0.0, "roughnessFactor": 1.0}})
        })
        .collect();
    let textures_json: Vec<Value> = (0..house.materials.len())
        .map(|i| json!({"sampler": 0, "source": i}))
        .collect();
    while !b.bin.len().is_multiple_of(4) {
        b.bin.push(0);
    }
    let doc = json!({
        "asset": {"version": "2.0", "generator": "ieve scenes generate"},
        "scene": 0,
        "scenes": [{"name": house.annotation.scene, "nodes": roots}],
        "nodes": nodes,
        "meshes": b.meshes,
        "accessors": b.accessors,
        "bufferViews": b.views,
        "buffers": [{"byteLength": b.bin.len()}],
        "materials": materials,
        "textures": textures_json,
        "images": images,
        "samplers": [{"magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497}],
    });
    glb_container(&doc, &b.bin)
}

/// Packs a JSON document and a binary chunk into the GLB container.
pub fn glb_container(doc: &Value, bin: &[u8]) -> Vec<u8> {
    let mut json_bytes = serde_json::to_vec(doc).expect("a JSON value serialises");
    while !json_bytes.len().is_multiple_of(4) {
        json_bytes.push(b' ');
    }
    let mut bin = bin.to_vec();
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let total = 12 + 8 + json_bytes.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(&0x4654_6C67u32.to_le_bytes());
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json_bytes.len() as u32).to_le_bytes());
    out.extend_from_slice(&0x4E4F_534Au32.to_le_bytes());
    out.extend_from_slice(&json_bytes);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(&0x004E_4942u32.to_le_bytes());
    out.extend_from_slice(&bin);
    out
}

/// Reads an annotation file.
pub fn read_annotation(path: &Path) -> Result<Annotation> {
    let bytes = read(path)?;
    let a: Annotation = ieve_io::json::parse(&bytes, path)
        .map_err(|e| SceneError::invalid(path, format!("malformed annotation: {}", e.kind)))?;
    if !crate::annotation::READABLE_FORMATS.contains(&a.format.as_str()) {
        return Err(SceneError::invalid(
            path,
            format!(
                "field `format`: {:?}, expected one of {:?}",
                a.format,
                crate::annotation::READABLE_FORMATS
            ),
        ));
    }
    a.check_geometry()
        .map_err(|m| SceneError::invalid(path, m))?;
    let mut seen = std::collections::BTreeSet::new();
    for inst in &a.instances {
        if inst.id == 0 || !seen.insert(inst.id) {
            return Err(SceneError::invalid(
                path,
                format!("instance {:?}: id {} is 0 or repeated", inst.name, inst.id),
            ));
        }
        if inst.id > crate::annotation::MAX_INSTANCE_ID {
            return Err(SceneError::invalid(
                path,
                format!(
                    "instance {:?}: id {} is over the largest, {}",
                    inst.name,
                    inst.id,
                    crate::annotation::MAX_INSTANCE_ID
                ),
            ));
        }
        if let Some(room) = inst
            .room
            .filter(|&r| a.rooms.iter().all(|x| x.id != r) && !a.rooms.is_empty())
        {
            return Err(SceneError::invalid(
                path,
                format!("instance {:?}: room {room} is not in `rooms`", inst.name),
            ));
        }
    }
    for d in &a.doorways {
        for r in d.rooms {
            if a.rooms.iter().all(|x| x.id != r) {
                return Err(SceneError::invalid(
                    path,
                    format!("doorway: room {r} is not in `rooms`"),
                ));
            }
        }
    }
    Ok(a)
}

/// Finds the annotation and mesh files for a scene path (`X.annotation.json` or `X.glb`).
pub fn scene_files(path: &Path) -> Result<(PathBuf, PathBuf)> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let dir = path.parent().unwrap_or(Path::new(""));
    if name.ends_with(".annotation.json") {
        let annotation = read_annotation(path)?;
        return Ok((path.to_path_buf(), dir.join(annotation.glb)));
    }
    if let Some(stem) = name.strip_suffix(".glb") {
        let ann = dir.join(format!("{stem}.annotation.json"));
        if !ann.exists() {
            return Err(SceneError::invalid(
                path,
                format!("missing annotation file {} next to the mesh", ann.display()),
            ));
        }
        return Ok((ann, path.to_path_buf()));
    }
    Err(SceneError::invalid(
        path,
        "expected a `.glb`, an `.annotation.json` or an HM3D `.semantic.glb`",
    ))
}

/// Loads a scene: our `.glb` + annotation, or an HM3D `.semantic.glb` + `.semantic.txt`.
pub fn load_scene(path: &Path) -> Result<Scene> {
    if path.to_string_lossy().ends_with(".semantic.glb") {
        return crate::hm3d::load_hm3d(path);
    }
    let (ann_path, glb_path) = scene_files(path)?;
    let annotation = read_annotation(&ann_path)?;
    load_glb(&glb_path, annotation)
}

/// A decoded glTF document with its binary chunk and its images as RGBA textures.
pub struct GltfData {
    pub document: gltf::Document,
    pub blob: Vec<u8>,
    pub images: Vec<Texture>,
}

/// Parses a `.glb` and decodes its images (PNG or JPEG, embedded or beside the file).
pub fn read_gltf(path: &Path) -> Result<GltfData> {
    let bytes = read(path)?;
    // gltf-json 1.4.1 panics validating a primitive whose POSITION names an accessor that does
    // not exist (an index out of bounds in its `primitive_validate_hook`): a malformed file,
    // refused like any other.
    let parsed = std::panic::catch_unwind(|| gltf::Gltf::from_slice(&bytes)).map_err(|_| {
        SceneError::invalid(
            path,
            "malformed glTF: the glTF parser failed on it (an accessor index out of range?)",
        )
    })?;
    let gltf = parsed.map_err(|source| SceneError::Gltf {
        path: path.to_path_buf(),
        error: source,
    })?;
    let blob = gltf.blob.clone().unwrap_or_default();
    let document = gltf.document;
    let images = document
        .images()
        .map(|img| {
            // gltf 1.4.1 unwraps a missing mimeType (or a missing uri) in `source`.
            let source = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| img.source()))
                .map_err(|_| {
                    SceneError::invalid(
                        path,
                        format!(
                            "image {}: needs a uri, or a bufferView with a mimeType",
                            img.index()
                        ),
                    )
                })?;
            let data: Vec<u8> = match source {
                gltf::image::Source::View { view, .. } => {
                    let (s, e) = (view.offset(), view.offset() + view.length());
                    blob.get(s..e)
                        .ok_or_else(|| {
                            SceneError::invalid(
                                path,
                                format!("image {}: buffer view out of range", img.index()),
                            )
                        })?
                        .to_vec()
                }
                gltf::image::Source::Uri { uri, .. } => {
                    if uri.starts_with("data:") {
                        return Err(SceneError::invalid(
                            path,
                            format!("image {}: data URIs are not supported", img.index()),
                        ));
                    }
                    read(&image_file(path, uri, img.index())?)?
                }
            };
            let decoded = image::load_from_memory(&data)
                .map_err(|e| SceneError::invalid(path, format!("image {}: {e}", img.index())))?
                .to_rgba8();
            Ok(Texture {
                width: decoded.width(),
                height: decoded.height(),
                rgba: decoded.into_raw(),
            })
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(GltfData {
        document,
        blob,
        images,
    })
}

/// The file an image URI of the `.glb` at `glb` names: a path relative to the `.glb`'s folder
/// that is a regular file (or missing). An absolute URI such as `/dev/zero`, or a FIFO or a
/// folder, would hang or exhaust memory when read.
fn image_file(glb: &Path, uri: &str, index: usize) -> Result<PathBuf> {
    if Path::new(uri).is_absolute() || uri.contains("://") {
        return Err(SceneError::invalid(
            glb,
            format!("image {index}: URI {uri:?} must be a path relative to the file"),
        ));
    }
    let file = glb.parent().unwrap_or(Path::new("")).join(uri);
    // A missing file is left to `read`, whose error names it.
    if file.exists() && !file.is_file() {
        return Err(SceneError::invalid(
            glb,
            format!("image {index}: {} is not a file", file.display()),
        ));
    }
    Ok(file)
}

/// One triangle primitive read from a glTF, in world coordinates.
pub struct WorldPrimitive {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub uvs: Vec<Vec2>,
    pub indices: Vec<u32>,
    /// Baked light (`COLOR_0`, linear RGB), if the file has it.
    pub light: Option<Vec<Vec3>>,
    /// Material index, if any.
    pub material: Option<usize>,
}

/// Reads a node's triangle primitives in world coordinates.
pub fn node_primitives(
    data: &GltfData,
    node: &gltf::Node,
    world: Mat4,
    path: &Path,
) -> Result<Vec<WorldPrimitive>> {
    let Some(mesh) = node.mesh() else {
        return Ok(Vec::new());
    };
    let normal_m = world.inverse().transpose();
    let mut out = Vec::new();
    for prim in mesh.primitives() {
        if prim.mode() != gltf::mesh::Mode::Triangles {
            continue;
        }
        check_accessors(&prim, mesh.name().unwrap_or(""), path)?;
        let reader = prim.reader(|b| {
            if b.index() == 0 {
                Some(&data.blob[..])
            } else {
                None
            }
        });
        let positions: Vec<Vec3> = reader
            .read_positions()
            .ok_or_else(|| {
                SceneError::invalid(
                    path,
                    format!(
                        "mesh {:?}: primitive without POSITION",
                        mesh.name().unwrap_or("")
                    ),
                )
            })?
            .map(|p| world.transform_point3(Vec3::from(p)))
            .collect();
        if let Some((i, p)) = positions.iter().enumerate().find(|(_, p)| !p.is_finite()) {
            return Err(SceneError::invalid(
                path,
                format!(
                    "mesh {:?}: vertex {i} lies at {p} in the world: positions (and node \
                     transforms) must be finite",
                    mesh.name().unwrap_or("")
                ),
            ));
        }
        let indices: Vec<u32> = match reader.read_indices() {
            Some(i) => i.into_u32().collect(),
            None => (0..positions.len() as u32).collect(),
        };
        if let Some(bad) = indices.iter().find(|&&i| i as usize >= positions.len()) {
            return Err(SceneError::invalid(
                path,
                format!(
                    "mesh {:?}: index {bad} out of range",
                    mesh.name().unwrap_or("")
                ),
            ));
        }
        let normals: Vec<Vec3> = match reader.read_normals() {
            Some(n) => n
                .map(|n| {
                    normal_m
                        .transform_vector3(Vec3::from(n))
                        .normalize_or_zero()
                })
                .collect(),
            None => flat_normals(&positions, &indices),
        };
        let uvs: Vec<Vec2> = match reader.read_tex_coords(0) {
            Some(t) => t.into_f32().map(Vec2::from).collect(),
            None => vec![Vec2::ZERO; positions.len()],
        };
        let light: Option<Vec<Vec3>> = reader
            .read_colors(0)
            .map(|c| c.into_rgb_f32().map(Vec3::from).collect());
        if normals.len() != positions.len()
            || uvs.len() != positions.len()
            || light.as_ref().is_some_and(|l| l.len() != positions.len())
        {
            return Err(SceneError::invalid(
                path,
                format!(
                    "mesh {:?}: {} positions but {} normals, {} texture coordinates and {} \
                     colours (COLOR_0)",
                    mesh.name().unwrap_or(""),
                    positions.len(),
                    normals.len(),
                    uvs.len(),
                    light.as_ref().map_or(positions.len(), Vec::len)
                ),
            ));
        }
        out.push(WorldPrimitive {
            positions,
            normals,
            uvs,
            indices,
            light,
            material: prim.material().index(),
        });
    }
    Ok(out)
}

/// Checks the shape of the accessors a primitive is read through (the gltf crate reads them
/// as the type the attribute should have, and asserts or reads wrongly sized items otherwise):
/// POSITION and NORMAL three f32, TEXCOORD_0 two components, COLOR_0 three or four, indices one
/// unsigned integer.
fn check_accessors(prim: &gltf::Primitive, mesh: &str, path: &Path) -> Result<()> {
    use gltf::Semantic;
    use gltf::accessor::{DataType, Dimensions};
    let bad = |what: &str, a: &gltf::Accessor| {
        SceneError::invalid(
            path,
            format!(
                "mesh {mesh:?}: {what} accessor {} is {:?} of {:?}",
                a.index(),
                a.dimensions(),
                a.data_type()
            ),
        )
    };
    // gltf computes `count - 1` when reading: an empty accessor overflows there.
    let accessors = [
        Semantic::Positions,
        Semantic::Normals,
        Semantic::TexCoords(0),
        Semantic::Colors(0),
    ]
    .into_iter()
    .filter_map(|s| prim.get(&s))
    .chain(prim.indices());
    for a in accessors {
        if a.count() == 0 {
            return Err(SceneError::invalid(
                path,
                format!("mesh {mesh:?}: accessor {} is empty", a.index()),
            ));
        }
    }
    for (semantic, what) in [
        (Semantic::Positions, "POSITION"),
        (Semantic::Normals, "NORMAL"),
    ] {
        if let Some(a) = prim.get(&semantic)
            && (a.dimensions() != Dimensions::Vec3 || a.data_type() != DataType::F32)
        {
            return Err(bad(what, &a));
        }
    }
    if let Some(a) = prim.get(&Semantic::TexCoords(0))
        && (a.dimensions() != Dimensions::Vec2
            || !matches!(a.data_type(), DataType::F32 | DataType::U8 | DataType::U16))
    {
        return Err(bad("TEXCOORD_0", &a));
    }
    if let Some(a) = prim.get(&Semantic::Colors(0))
        && (!matches!(a.dimensions(), Dimensions::Vec3 | Dimensions::Vec4)
            || !matches!(a.data_type(), DataType::F32 | DataType::U8 | DataType::U16))
    {
        return Err(bad("COLOR_0", &a));
    }
    if let Some(a) = prim.indices()
        && (a.dimensions() != Dimensions::Scalar
            || !matches!(a.data_type(), DataType::U8 | DataType::U16 | DataType::U32))
    {
        return Err(bad("indices", &a));
    }
    Ok(())
}

/// Per-vertex normals averaged from the faces (for meshes without NORMAL).
fn flat_normals(p: &[Vec3], idx: &[u32]) -> Vec<Vec3> {
    let mut n = vec![Vec3::ZERO; p.len()];
    for t in idx.chunks_exact(3) {
        let (a, b, c) = (p[t[0] as usize], p[t[1] as usize], p[t[2] as usize]);
        let f = (b - a).cross(c - a);
        for &i in t {
            n[i as usize] += f;
        }
    }
    n.into_iter().map(|v| v.normalize_or(Vec3::Y)).collect()
}

/// The texture for each glTF material (base colour texture × factor), plus one last entry for
/// primitives without a material.
pub fn material_textures(data: &GltfData) -> Vec<Texture> {
    let mut out: Vec<Texture> = data
        .document
        .materials()
        .map(|m| {
            let pbr = m.pbr_metallic_roughness();
            let f = Vec4::from(pbr.base_color_factor());
            match pbr
                .base_color_texture()
                .and_then(|t| data.images.get(t.texture().source().index()))
            {
                Some(img) if f == Vec4::ONE => img.clone(),
                Some(img) => Texture {
                    width: img.width,
                    height: img.height,
                    rgba: img
                        .rgba
                        .chunks_exact(4)
                        .flat_map(|p| {
                            let s = |v: u8, k: f32| (v as f32 * k).round().clamp(0.0, 255.0) as u8;
                            [s(p[0], f.x), s(p[1], f.y), s(p[2], f.z), s(p[3], f.w)]
                        })
                        .collect(),
                },
                None => solid([f.x, f.y, f.z]),
            }
        })
        .collect();
    out.push(solid([0.8, 0.8, 0.8]));
    out
}

/// A 4×4 texture of one linear colour (written as sRGB).
pub fn solid(rgb: [f32; 3]) -> Texture {
    let to_srgb = |c: f32| {
        let c = c.clamp(0.0, 1.0);
        let s = if c <= 0.003_130_8 {
            c * 12.92
        } else {
            1.055 * c.powf(1.0 / 2.4) - 0.055
        };
        (s * 255.0).round() as u8
    };
    let px = [to_srgb(rgb[0]), to_srgb(rgb[1]), to_srgb(rgb[2]), 255];
    Texture {
        width: 4,
        height: 4,
        rgba: px.repeat(16),
    }
}

/// Marks `node` visited; a node met twice in a scene's walk is an error. glTF nodes form a
/// forest: a node listed among its own descendants made the walk loop forever.
pub(crate) fn visit_once(
    visited: &mut std::collections::BTreeSet<usize>,
    node: &gltf::Node,
    path: &Path,
) -> Result<()> {
    if visited.insert(node.index()) {
        return Ok(());
    }
    Err(SceneError::invalid(
        path,
        format!(
            "node {}: reached twice (a node may have one parent and no node may be its own \
             ancestor)",
            node.index()
        ),
    ))
}

#[expect(
    clippy::disallowed_methods,
    reason = "a node's optional extras inside a .glb, not a file a user edits: one that does not parse is ignored"
)]
fn extra_u32(node: &gltf::Node, key: &str) -> Option<u32> {
    let raw = node.extras().as_ref()?;
    let v: Value = serde_json::from_str(raw.get()).ok()?;
    v.get(key)?.as_u64().map(|x| x as u32)
}

/// Loads a `.glb` with its annotation into a [`Scene`].
pub fn load_glb(path: &Path, annotation: Annotation) -> Result<Scene> {
    let data = read_gltf(path)?;
    let textures = material_textures(&data);
    let default_tex = (textures.len() - 1) as u32;
    let by_name: BTreeMap<&str, u32> = annotation
        .instances
        .iter()
        .map(|i| (i.name.as_str(), i.id))
        .collect();
    let scene = data
        .document
        .default_scene()
        .or_else(|| data.document.scenes().next())
        .ok_or_else(|| SceneError::invalid(path, "the file holds no scene"))?;
    let mut builder = SceneBuilder::new();
    for t in &textures {
        builder.add_texture(t.clone());
    }
    let wall_m = annotation
        .doorways
        .iter()
        .map(|d| d.thickness_m)
        .fold(0.0f32, f32::max);
    let mut room_cell = BTreeMap::new();
    let mut visited = std::collections::BTreeSet::new();
    // Instances with at least one triangle.
    let mut drawn = std::collections::BTreeSet::new();
    for root in scene.nodes() {
        let room = extra_u32(&root, "ieve_room");
        let interior = room
            .and_then(|r| annotation.rooms.iter().find(|x| x.id == r))
            .map(|r| {
                let mut b = Aabb::EMPTY;
                for p in &r.polygon {
                    b.grow(Vec3::new(p.x, r.floor_y_m, p.y));
                    b.grow(Vec3::new(p.x, r.ceiling_y_m, p.y));
                }
                // Cover the doorways' depth too: a camera standing in one sees both rooms.
                Aabb {
                    min: b.min - Vec3::new(wall_m * 0.5 + 0.01, 0.0, wall_m * 0.5 + 0.01),
                    max: b.max + Vec3::new(wall_m * 0.5 + 0.01, 0.0, wall_m * 0.5 + 0.01),
                }
            });
        let cell = builder.begin_cell(root.name().unwrap_or("node"), interior);
        if let Some(r) = room {
            room_cell.insert(r, cell);
        }
        let mut stack = vec![(root, Mat4::IDENTITY, 0u32)];
        while let Some((node, parent, inherited)) = stack.pop() {
            visit_once(&mut visited, &node, path)?;
            let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
            let instance = extra_u32(&node, "ieve_instance")
                .or_else(|| node.name().and_then(|n| by_name.get(n).copied()))
                .unwrap_or(inherited);
            for prim in node_primitives(&data, &node, world, path)? {
                if !prim.indices.is_empty() {
                    drawn.insert(instance);
                }
                let texture = prim.material.map(|m| m as u32).unwrap_or(default_tex);
                let vertices: Vec<Vertex> = (0..prim.positions.len())
                    .map(|i| Vertex {
                        position: prim.positions[i],
                        normal: prim.normals[i],
                        uv: prim.uvs[i],
                        texture,
                        instance,
                        light: prim.light.as_ref().map_or_else(
                            || Vertex::default_light(prim.normals[i]),
                            |l| l[i].clamp(Vec3::ZERO, Vec3::ONE),
                        ),
                    })
                    .collect();
                builder.add_vertices(&vertices, &prim.indices);
            }
            // Children in reverse so they are visited in file order.
            let children: Vec<_> = node.children().collect();
            for child in children.into_iter().rev() {
                stack.push((child, world, instance));
            }
        }
    }
    // An annotated instance the mesh does not draw would count as a goal or a look-alike that
    // no camera can see.
    if let Some(i) = annotation.instances.iter().find(|i| !drawn.contains(&i.id)) {
        return Err(SceneError::invalid(
            path,
            format!(
                "annotation instance {:?} (id {}) has no triangles in the mesh: every \
                 annotated instance must be drawn (a node with `extras.ieve_instance` {} or \
                 named {:?})",
                i.name, i.id, i.id, i.name
            ),
        ));
    }
    for d in &annotation.doorways {
        if let (Some(&a), Some(&b)) = (room_cell.get(&d.rooms[0]), room_cell.get(&d.rooms[1])) {
            builder.add_portal(Portal {
                cells: [a, b],
                opening: d.opening(),
            });
        }
    }
    let name = annotation.scene.clone();
    Ok(builder.finish(name, annotation))
}
