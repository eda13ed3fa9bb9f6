//! `ieve scenes sheet`: a contact sheet a person can judge a house's appearance by. One row per
//! goal-category instance, grouped by category so that look-alikes stand one above the other:
//! goal images from near to far (the goal camera, 512×512, shown at half size) and an agent
//! view from a view point about 1.5 m away (480×640, shown at 192×256). Each row is labelled
//! with the instance, its shape variant and, for a copy of an identical set, the instance it
//! copies.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use glam::{Mat4, Quat, Vec3};
use ieve_scenes::Scene;
use ieve_scenes::floorplan::draw_text;
use ieve_scenes::gltf_io::load_scene;
use ieve_sim::episode::{EpisodeDataset, Goal};
use ieve_sim::nav::{NavGrid, NavSpec};
use ieve_sim::physics::STRETCH_CAMERA_HEIGHT_M;
use ieve_sim::render::{CameraSpec, GpuScene, Renderer, RendererOptions, camera_pose};
use ieve_sim::sampling::{SamplingSpec, SceneRequest, sample_scene};
use image::{RgbImage, imageops};

/// Side of a goal-image tile, pixels.
const TILE_PX: u32 = 256;
/// Agent-view tile: 480×640 at 0.4.
const AGENT_TILE: (u32, u32) = (192, 256);
const LABEL_PX: u32 = 20;
/// The agent view is taken about this far from the object, metres.
const AGENT_VIEW_M: f32 = 1.5;
const GAP_PX: u32 = 4;

/// What to draw.
pub struct SheetRequest {
    pub scene: PathBuf,
    /// An episode folder holding this scene's goals; `None` samples them as `ieve episodes
    /// generate` does.
    pub episodes: Option<PathBuf>,
    /// Goal images per instance.
    pub views: usize,
    pub out: PathBuf,
}

fn goals_of(
    req: &SheetRequest,
    scene: &Scene,
    renderer: &mut Renderer,
) -> Result<BTreeMap<String, Goal>> {
    let name = &scene.name;
    if let Some(dir) = &req.episodes {
        let data = EpisodeDataset::read(dir)?;
        let prefix = format!("{name}_");
        let goals: BTreeMap<String, Goal> = data
            .goals
            .into_iter()
            .filter(|(k, _)| k.starts_with(&prefix))
            .collect();
        if goals.is_empty() {
            bail!("{}: no goals of scene {name}", dir.display());
        }
        return Ok(goals);
    }
    let nav = NavGrid::build(scene, &NavSpec::default())
        .with_context(|| format!("{}: navigation grid", req.scene.display()))?;
    let request = SceneRequest {
        scene_id: req.scene.display().to_string(),
        episodes: 0,
        seed: 0,
        first_episode_id: 0,
    };
    Ok(sample_scene(scene, &nav, renderer, &SamplingSpec::default(), &request)?.goals)
}

fn shrink(rgb: Vec<u8>, w: u32, h: u32, to: (u32, u32)) -> RgbImage {
    let img = RgbImage::from_raw(w, h, rgb).expect("a frame of its camera's size");
    imageops::resize(&img, to.0, to.1, imageops::FilterType::Triangle)
}

fn render(
    renderer: &mut Renderer,
    gpu: &GpuScene,
    camera: &CameraSpec,
    pose: Mat4,
    to: (u32, u32),
) -> Result<RgbImage> {
    let f = renderer.render(gpu, camera, pose, true)?;
    let rgb = f.rgb.context("the colour pass returned no image")?;
    Ok(shrink(rgb, camera.width_px, camera.height_px, to))
}

/// Draws the sheet; returns the number of instance rows.
#[expect(
    clippy::too_many_lines,
    reason = "the contact sheet drawn row by row, here until it moves into a library (issue 36, item 6)"
)]
pub fn sheet(req: &SheetRequest) -> Result<usize> {
    let mut renderer = Renderer::new(&RendererOptions::default())?;
    let scene = load_scene(&req.scene)?;
    let goals = goals_of(req, &scene, &mut renderer)?;
    let gpu = renderer.upload(&scene)?;
    let mut rows: Vec<(&ieve_scenes::Instance, Option<&Goal>)> = scene
        .annotation
        .instances
        .iter()
        .filter(|i| i.category.is_some())
        .map(|i| (i, goals.get(&format!("{}_{}", scene.name, i.id))))
        .collect();
    rows.sort_by_key(|(i, _)| (i.category, i.id));
    if rows.is_empty() {
        bail!("{}: no goal-category instances", req.scene.display());
    }
    // Rows without a goal are a label only.
    let row_h = |goal: Option<&Goal>| LABEL_PX + goal.map_or(0, |_| TILE_PX + GAP_PX);
    let width = req.views as u32 * (TILE_PX + GAP_PX) + AGENT_TILE.0 + GAP_PX;
    let height = rows.iter().map(|(_, g)| row_h(*g)).sum();
    let mut img = RgbImage::from_pixel(width, height, image::Rgb([24, 24, 24]));
    let name_of = |id: u32| {
        scene
            .annotation
            .instances
            .iter()
            .find(|i| i.id == id)
            .map_or_else(|| id.to_string(), |i| i.name.clone())
    };
    let mut next_y = 0;
    for (inst, goal) in &rows {
        let y0 = next_y;
        next_y += row_h(*goal);
        let mut label = format!(
            "{} ({}), room {}",
            inst.name,
            inst.variant.as_deref().unwrap_or("-"),
            inst.room.map_or_else(|| "-".to_string(), |r| r.to_string())
        );
        if let Some(first) = inst.identical_to {
            label.push_str(&format!(", identical to {}", name_of(first)));
        }
        let Some(goal) = goal else {
            label.push_str(": no goal (no view point passed the filters)");
            draw_text(&mut img, (4, y0 as i32 + 6), &label, 1, [230, 120, 100]);
            continue;
        };
        draw_text(&mut img, (4, y0 as i32 + 6), &label, 1, [235, 235, 235]);
        // Goal images from near to far, evenly spread.
        let object = Vec3::from(goal.position);
        let mut order: Vec<usize> = (0..goal.image_goals.len()).collect();
        order.sort_by(|&a, &b| {
            let d = |k: usize| Vec3::from(goal.image_goals[k].position).distance(object);
            d(a).total_cmp(&d(b))
        });
        let n = order.len();
        let picks: Vec<usize> = (0..req.views.min(n))
            .map(|k| {
                if req.views <= 1 {
                    order[0]
                } else {
                    order[k * (n - 1) / (req.views - 1).min(n - 1).max(1)]
                }
            })
            .collect();
        for (k, &g) in picks.iter().enumerate() {
            let v = &goal.image_goals[g];
            let pose = Mat4::from_rotation_translation(
                Quat::from_array(v.rotation).normalize(),
                Vec3::from(v.position),
            );
            let tile = render(
                &mut renderer,
                &gpu,
                &CameraSpec::goal(v.hfov),
                pose,
                (TILE_PX, TILE_PX),
            )?;
            let x = k as u32 * (TILE_PX + GAP_PX);
            imageops::replace(&mut img, &tile, x as i64, (y0 + LABEL_PX) as i64);
            let d = Vec3::from(v.position).distance(object);
            draw_text(
                &mut img,
                (x as i32 + 4, (y0 + LABEL_PX + TILE_PX) as i32 - 12),
                &format!("{d:.1} m"),
                1,
                [255, 255, 120],
            );
        }
        // The agent's camera at the view point nearest to `AGENT_VIEW_M` away, facing the
        // object.
        if let Some(vp) = goal.view_points.iter().min_by(|a, b| {
            let d = |p: &[f32; 3]| (Vec3::from(*p).distance(object) - AGENT_VIEW_M).abs();
            d(&a.agent_state.position).total_cmp(&d(&b.agent_state.position))
        }) {
            let at = Vec3::from(vp.agent_state.position) + Vec3::Y * STRETCH_CAMERA_HEIGHT_M;
            let to = object - at;
            let yaw = (-to.x).atan2(-to.z);
            let pitch = to.y.atan2(to.x.hypot(to.z)).clamp(-0.5, 0.2);
            let tile = render(
                &mut renderer,
                &gpu,
                &CameraSpec::agent(),
                camera_pose(at, yaw, pitch),
                AGENT_TILE,
            )?;
            let x = req.views as u32 * (TILE_PX + GAP_PX);
            imageops::replace(&mut img, &tile, x as i64, (y0 + LABEL_PX) as i64);
        }
    }
    write_image(&req.out, &img)?;
    Ok(rows.len())
}

/// Writes the image atomically (a temporary file renamed into place, the folder created), as
/// PNG ([`ieve_io::png::write`]) unless the path ends in `.jpg` / `.jpeg` (JPEG at quality 88:
/// a tenth of the size).
fn write_image(path: &Path, img: &RgbImage) -> Result<()> {
    let jpeg = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("jpg") || e.eq_ignore_ascii_case("jpeg"));
    if !jpeg {
        let pixels = ieve_io::png::Pixels::Rgb8(img.as_raw());
        return Ok(ieve_io::png::write(
            path,
            img.width(),
            img.height(),
            pixels,
        )?);
    }
    let mut bytes = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 88).encode_image(img)?;
    Ok(ieve_io::write_atomic(path, &bytes)?)
}
