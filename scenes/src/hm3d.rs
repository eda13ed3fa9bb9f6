//! HM3D-Semantics scenes: `<id>.semantic.glb` (instance colours painted into its textures) with
//! `<id>.semantic.txt` (`<instance id>,<RRGGBB>,"<raw name>",<region id>` per line).
//!
//! Each triangle takes the instance whose colour its texture shows at the triangle's centroid
//! (nearest texel; a colour missing from the table is instance 0). HM3D files are z-up; they are
//! turned to our y-up frame as Habitat does (x, y, z) → (x, z, −y). The colour image rendered
//! from such a scene shows the semantic texture itself: HM3D's photographic textures live in
//! `.basis.glb` files (Basis Universal), which this loader does not decode.

use std::collections::BTreeMap;
use std::path::Path;

use glam::{Mat4, Quat, Vec2, Vec3};

use crate::annotation::{ANNOTATION_FORMAT, Annotation, Category, Instance, Obb};
use crate::error::{Result, SceneError, read};
use crate::gltf_io::{material_textures, node_primitives, read_gltf};
use crate::scene::{Aabb, Scene, SceneBuilder, Texture, Vertex};

/// Side of the square floor chunks a foreign scene is cut into for culling, m.
const CHUNK_M: f32 = 4.0;

/// One line of a `.semantic.txt`.
#[derive(Clone, Debug, PartialEq)]
pub struct SemanticEntry {
    pub id: u32,
    pub color: u32,
    pub name: String,
    pub region: i64,
}

/// Parses a `.semantic.txt`.
pub fn parse_semantic_txt(path: &Path, text: &str) -> Result<Vec<SemanticEntry>> {
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, first)) if first.contains("HM3D Semantic Annotations") => {}
        _ => {
            return Err(SceneError::invalid(
                path,
                "line 1: expected the header `HM3D Semantic Annotations`",
            ));
        }
    }
    let mut out = Vec::new();
    for (i, line) in lines {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let bad =
            |what: &str| SceneError::invalid(path, format!("line {}: {what}: {line:?}", i + 1));
        let (id, rest) = line
            .split_once(',')
            .ok_or_else(|| bad("expected id,RRGGBB,\"name\",region"))?;
        let (hex, rest) = rest.split_once(',').ok_or_else(|| bad("missing colour"))?;
        let (name, region) = rest.rsplit_once(',').ok_or_else(|| bad("missing region"))?;
        let id: u32 = id
            .trim()
            .parse()
            .map_err(|_| bad("instance id is not an integer"))?;
        if id > crate::annotation::MAX_INSTANCE_ID {
            return Err(bad("instance id is over the largest a scene may use"));
        }
        let color =
            u32::from_str_radix(hex.trim(), 16).map_err(|_| bad("colour is not RRGGBB hex"))?;
        if hex.trim().len() != 6 {
            return Err(bad("colour is not RRGGBB hex"));
        }
        let region: i64 = region
            .trim()
            .parse()
            .map_err(|_| bad("region id is not an integer"))?;
        out.push(SemanticEntry {
            id,
            color,
            name: name.trim().trim_matches('"').to_string(),
            region,
        });
    }
    Ok(out)
}

/// Samples a texture at `uv` (repeat, nearest) and returns 0xRRGGBB.
fn sample_key(t: &Texture, uv: Vec2) -> u32 {
    let fx = uv.x - uv.x.floor();
    let fy = uv.y - uv.y.floor();
    let x = ((fx * t.width as f32) as u32).min(t.width - 1);
    let y = ((fy * t.height as f32) as u32).min(t.height - 1);
    let i = ((y * t.width + x) * 4) as usize;
    ((t.rgba[i] as u32) << 16) | ((t.rgba[i + 1] as u32) << 8) | t.rgba[i + 2] as u32
}

/// Loads an HM3D `.semantic.glb` and the `.semantic.txt` beside it.
#[expect(
    clippy::too_many_lines,
    reason = "the loader's steps (the .semantic.txt, the node walk, vertex colours to instances) read in order"
)]
pub fn load_hm3d(glb: &Path) -> Result<Scene> {
    let name = glb
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let stem = name
        .strip_suffix(".semantic.glb")
        .unwrap_or(&name)
        .to_string();
    let txt = glb.with_file_name(format!("{stem}.semantic.txt"));
    let text =
        String::from_utf8(read(&txt)?).map_err(|_| SceneError::invalid(&txt, "not UTF-8 text"))?;
    let entries = parse_semantic_txt(&txt, &text)?;
    let by_color: BTreeMap<u32, &SemanticEntry> = entries
        .iter()
        .filter(|e| e.id != 0)
        .map(|e| (e.color, e))
        .collect();

    let data = read_gltf(glb)?;
    let textures = material_textures(&data);
    let default_tex = (textures.len() - 1) as u32;
    let scene = data
        .document
        .default_scene()
        .or_else(|| data.document.scenes().next())
        .ok_or_else(|| SceneError::invalid(glb, "the file holds no scene"))?;
    // z-up → y-up.
    let y_up = Mat4::from_quat(Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2));

    // Unindexed triangles with their instance, grouped by floor chunk for culling.
    let mut chunks: BTreeMap<(i32, i32), Vec<Vertex>> = BTreeMap::new();
    let mut stack: Vec<(gltf::Node, Mat4)> = scene.nodes().map(|n| (n, y_up)).collect();
    stack.reverse();
    let mut visited = std::collections::BTreeSet::new();
    while let Some((node, parent)) = stack.pop() {
        crate::gltf_io::visit_once(&mut visited, &node, glb)?;
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        for prim in node_primitives(&data, &node, world, glb)? {
            let tex_index = prim.material.map(|m| m as u32).unwrap_or(default_tex);
            let tex = &textures[tex_index as usize];
            for t in prim.indices.chunks_exact(3) {
                let [a, b, c] = [t[0] as usize, t[1] as usize, t[2] as usize];
                let centroid_uv = (prim.uvs[a] + prim.uvs[b] + prim.uvs[c]) / 3.0;
                let instance = by_color
                    .get(&sample_key(tex, centroid_uv))
                    .map(|e| e.id)
                    .unwrap_or(0);
                let centroid = (prim.positions[a] + prim.positions[b] + prim.positions[c]) / 3.0;
                let key = (
                    (centroid.x / CHUNK_M).floor() as i32,
                    (centroid.z / CHUNK_M).floor() as i32,
                );
                let chunk = chunks.entry(key).or_default();
                for i in [a, b, c] {
                    chunk.push(Vertex {
                        position: prim.positions[i],
                        normal: prim.normals[i],
                        uv: prim.uvs[i],
                        texture: tex_index,
                        instance,
                        // Scans carry their light in the photographs: drawn unlit, as
                        // Habitat-Sim draws HM3D.
                        light: Vec3::ONE,
                    });
                }
            }
        }
        let children: Vec<_> = node.children().collect();
        for child in children.into_iter().rev() {
            stack.push((child, world));
        }
    }

    let mut builder = SceneBuilder::new();
    for t in textures {
        builder.add_texture(t);
    }
    let mut bounds: BTreeMap<u32, (Aabb, f32)> = BTreeMap::new();
    for ((cx, cz), vertices) in &chunks {
        builder.begin_cell(format!("chunk_{cx}_{cz}"), None);
        for tri in vertices.chunks_exact(3) {
            if tri[0].instance != 0 {
                let e = bounds.entry(tri[0].instance).or_insert((Aabb::EMPTY, 0.0));
                for v in tri {
                    e.0.grow(v.position);
                }
                e.1 += 0.5
                    * (tri[1].position - tri[0].position)
                        .cross(tri[2].position - tri[0].position)
                        .length();
            }
        }
        let indices: Vec<u32> = (0..vertices.len() as u32).collect();
        builder.add_vertices(vertices, &indices);
    }
    let instances = entries
        .iter()
        .filter_map(|e| {
            let (b, area) = bounds.get(&e.id)?;
            Some(Instance {
                id: e.id,
                name: format!("{}_{}", e.name.replace(' ', "_"), e.id),
                class: e.name.clone(),
                category: Category::from_raw_name(&e.name),
                variant: None,
                room: u32::try_from(e.region).ok(),
                obb: Obb {
                    center: b.center(),
                    half_extents: (b.max - b.min) * 0.5,
                    rotation: Quat::IDENTITY,
                },
                surface_area_m2: *area,
                identical_to: None,
            })
        })
        .collect();
    let annotation = Annotation {
        format: ANNOTATION_FORMAT.to_string(),
        scene: stem.clone(),
        seed: None,
        glb: name,
        rooms: Vec::new(),
        doorways: Vec::new(),
        instances,
    };
    Ok(builder.finish(stem, annotation))
}
