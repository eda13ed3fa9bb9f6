//! Sampling IIN goals and episodes for a scene, as the public InstanceImageNav generator does
//! (see `shared/reference/iin-task.md`):
//!
//! - **View points** of a goal instance: a 0.1 m grid over its box expanded by 1.0 m; a cell is
//!   kept when it is navigable, within 1.0 m of the box, and the object is seen from it (at least
//!   one pixel) at camera pitch −30°, 0° or +30° while facing the object. The point must lie on
//!   an island a start could be drawn from (radius ≥ `min_island_radius_m`: the sealed inside of
//!   a hollow wardrobe is not), and all of a goal's view points on one island (the one holding
//!   most of them); [`SceneSamples`] counts what was dropped so.
//! - **Image goals**: cameras at 0.5 / 1.0 / 1.5 / 2.0 m from the box centre every 10°, snapped
//!   to navigable space, 5 per position: height U(0.8, 1.5) m, facing the object ± U(5°), pitch
//!   aimed at the box centre ± U(5°), integer hfov U[60, 120]. Kept when the object's visible
//!   share of itself (object coverage: pixels seen / pixels when rendered alone) > 0.7 and its
//!   share of the frame > 0.0232 · area + 0.02.
//! - **Episodes**: starts on the view points' island with island radius ≥ 1.5 m, geodesic
//!   distance to the nearest view point in [1, 30] m, geodesic / Euclidean ≥ 1.05; the goal
//!   image cycles through the goal's images.
//!
//! Visibility and coverage are counted on low-resolution id renders (`visibility_px`,
//! `coverage_px`): fractions, so the resolution changes them little and speeds them up a lot.
//! Everything is drawn from a SplitMix64 seeded per scene: same seed, same episodes, whatever the
//! thread count.

use std::collections::BTreeMap;

use glam::{Mat4, Quat, Vec2, Vec3};
use ieve_scenes::{Instance, Scene, SceneBuilder, Vertex};
use serde::{Deserialize, Serialize};

use crate::episode::{
    AgentState, Episode, EpisodeInfo, Goal, ImageGoal, ViewPoint, goal_key, rotation_from_yaw,
};
use crate::nav::{NavGrid, SplitMix64};
use crate::render::{CameraSpec, GpuScene, RenderError, Renderer};

/// Version of the episode generator, written into every episode's `info` under
/// [`GENERATOR_VERSION_KEY`]. Bumped whenever the same seed gives other episodes or other
/// geodesic distances, so that runs over old and new files are not mixed silently.
///
/// - 1 (no key): clearance of `agent_radius_m + cell_m / 2` from blocked cell centres.
/// - 2: exact clearance (`agent_radius_m` from the geometry itself), view points only on
///   floor a start can reach.
pub const GENERATOR_VERSION: u32 = 2;
/// The `info` key holding [`GENERATOR_VERSION`].
pub const GENERATOR_VERSION_KEY: &str = "ieve_generator_version";

/// The generator version an episode was written by: its `info` key, 1 for ieve files written
/// before the key existed (and for habitat's own files, which carry none).
pub fn generator_version(episode: &Episode) -> u32 {
    episode
        .info
        .extra
        .get(GENERATOR_VERSION_KEY)
        .and_then(|v| v.as_u64())
        .map_or(1, |v| v as u32)
}

/// Parameters of goal and episode sampling (plain data; defaults follow the public generator).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SamplingSpec {
    pub view_point_cell_m: f32,
    pub view_point_max_m: f32,
    pub view_point_pitches_deg: Vec<f32>,
    /// Agent camera height for the visibility check, m.
    pub camera_height_m: f32,
    /// Agent hfov for the visibility check, degrees.
    pub agent_hfov_deg: f32,
    /// Size (width, height) of the visibility renders, pixels.
    pub visibility_px: [u32; 2],
    pub goal_radii_m: Vec<f32>,
    pub goal_angle_step_deg: f32,
    pub goal_cameras_per_position: u32,
    pub goal_height_m: [f32; 2],
    pub goal_yaw_jitter_deg: f32,
    pub goal_pitch_jitter_deg: f32,
    pub goal_hfov_deg: [u32; 2],
    pub goal_image_px: u32,
    /// Side of the square coverage renders, pixels.
    pub coverage_px: u32,
    pub object_coverage_min: f32,
    /// Frame coverage must exceed `slope · surface area (m²) + offset`.
    pub frame_coverage_slope: f32,
    pub frame_coverage_offset: f32,
    /// At most this many image goals per goal (a deterministic sample of those kept).
    pub max_image_goals: usize,
    pub start_geodesic_m: [f32; 2],
    pub min_geodesic_ratio: f32,
    pub min_island_radius_m: f32,
    pub max_start_tries: u32,
}

impl Default for SamplingSpec {
    fn default() -> Self {
        SamplingSpec {
            view_point_cell_m: 0.1,
            view_point_max_m: 1.0,
            view_point_pitches_deg: vec![-30.0, 0.0, 30.0],
            camera_height_m: crate::physics::STRETCH_CAMERA_HEIGHT_M,
            agent_hfov_deg: 42.0,
            visibility_px: [96, 128],
            goal_radii_m: vec![0.5, 1.0, 1.5, 2.0],
            goal_angle_step_deg: 10.0,
            goal_cameras_per_position: 5,
            goal_height_m: [0.8, 1.5],
            goal_yaw_jitter_deg: 5.0,
            goal_pitch_jitter_deg: 5.0,
            goal_hfov_deg: [60, 120],
            goal_image_px: 512,
            coverage_px: 128,
            object_coverage_min: 0.7,
            frame_coverage_slope: 0.0232,
            frame_coverage_offset: 0.02,
            max_image_goals: 20,
            start_geodesic_m: [1.0, 30.0],
            min_geodesic_ratio: 1.05,
            min_island_radius_m: 1.5,
            max_start_tries: 2000,
        }
    }
}

impl SamplingSpec {
    pub fn validate(&self) -> Result<(), String> {
        if !(self.view_point_cell_m > 0.0 && self.view_point_max_m > 0.0) {
            return Err("sampling: view_point_cell_m and view_point_max_m must be positive".into());
        }
        if self.goal_hfov_deg[0] == 0
            || self.goal_hfov_deg[0] > self.goal_hfov_deg[1]
            || self.goal_hfov_deg[1] >= 180
        {
            return Err(format!(
                "sampling: goal_hfov_deg {:?} must be an ordered range in (0, 180)",
                self.goal_hfov_deg
            ));
        }
        if !(self.start_geodesic_m[0] >= 0.0 && self.start_geodesic_m[0] < self.start_geodesic_m[1])
        {
            return Err(format!(
                "sampling: start_geodesic_m {:?} must be ordered",
                self.start_geodesic_m
            ));
        }
        if self.goal_height_m[0] > self.goal_height_m[1]
            || self.goal_radii_m.is_empty()
            || self.goal_angle_step_deg <= 0.0
        {
            return Err("sampling: goal_height_m must be ordered, goal_radii_m non-empty, goal_angle_step_deg positive".into());
        }
        if self.visibility_px.contains(&0) || self.coverage_px == 0 || self.max_image_goals == 0 {
            return Err("sampling: render sizes and max_image_goals must be positive".into());
        }
        Ok(())
    }
}

/// Errors while sampling a scene.
#[derive(Debug, thiserror::Error)]
pub enum SamplingError {
    #[error("{0}")]
    Spec(String),
    #[error("scene {scene}: rendering failed: {error}")]
    Render { scene: String, error: RenderError },
}

/// What sampling a scene gave.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneSamples {
    /// Goals keyed `"<scene>_<object id>"`.
    pub goals: BTreeMap<String, Goal>,
    pub episodes: Vec<Episode>,
    /// Goal-category instances skipped: no view point or no image goal passed the filters.
    pub skipped_instances: Vec<String>,
    /// View point candidates dropped because they lie on floor no start can reach (an island
    /// smaller than `min_island_radius_m`, such as the inside of a hollow wardrobe, or another
    /// island than the goal's other view points).
    pub sealed_view_points: usize,
    /// Goal-category instances whose every visible view point was sealed that way (a subset of
    /// `skipped_instances`).
    pub sealed_goals: Vec<String>,
}

/// The scene's goal-category instance rendered alone (for object coverage).
fn alone_scene(scene: &Scene, instance: u32) -> Scene {
    let mut b = SceneBuilder::new();
    b.add_texture(ieve_scenes::gltf_io::solid([0.5, 0.5, 0.5]));
    let mut verts: Vec<Vertex> = Vec::new();
    for t in scene.indices.chunks_exact(3) {
        if scene.vertices[t[0] as usize].instance == instance {
            for &i in t {
                let mut v = scene.vertices[i as usize];
                v.texture = 0;
                verts.push(v);
            }
        }
    }
    let idx: Vec<u32> = (0..verts.len() as u32).collect();
    b.add_vertices(&verts, &idx);
    b.finish(
        format!("{}-{instance}", scene.name),
        scene.annotation.clone(),
    )
}

fn yaw_towards(from: Vec3, to: Vec3) -> f32 {
    let d = to - from;
    // Facing −z at yaw 0, positive yaw turns left: forward = (−sin, 0, −cos).
    (-d.x).atan2(-d.z)
}

fn count(ids: &[u32], id: u32) -> usize {
    ids.iter().filter(|&&i| i == id).count()
}

/// A goal's view points, and how many candidates were dropped for lying on floor the robot
/// cannot reach from a start (a sealed pocket, or another island than the goal's).
struct ViewPoints {
    points: Vec<ViewPoint>,
    sealed: usize,
}

struct Sampler<'a> {
    scene: &'a Scene,
    nav: &'a NavGrid,
    spec: &'a SamplingSpec,
    renderer: &'a mut Renderer,
    gpu: &'a GpuScene,
    rng: SplitMix64,
}

impl Sampler<'_> {
    fn uniform(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.rng.next_f32()
    }

    fn render_ids(
        &mut self,
        gpu: Option<&GpuScene>,
        camera: &CameraSpec,
        pose: Mat4,
    ) -> Result<Vec<u32>, SamplingError> {
        let gpu = gpu.unwrap_or(self.gpu);
        self.renderer
            .render(gpu, camera, pose, false)
            .map(|f| f.instance)
            .map_err(|source| SamplingError::Render {
                scene: self.scene.name.clone(),
                error: source,
            })
    }

    fn view_points(&mut self, inst: &Instance) -> Result<ViewPoints, SamplingError> {
        let s = self.spec;
        let obb = inst.obb;
        let reach = s.view_point_max_m + obb.half_extents.x.max(obb.half_extents.z) * 1.5;
        let c = Vec2::new(obb.center.x, obb.center.z);
        let cell = s.view_point_cell_m;
        let (lo, hi) = ((c - reach) / cell, (c + reach) / cell);
        let camera = CameraSpec {
            width_px: s.visibility_px[0],
            height_px: s.visibility_px[1],
            hfov_deg: s.agent_hfov_deg,
            depth_min_m: 0.1,
            depth_max_m: 50.0,
        };
        let floor = self.nav.floor_y_m();
        let mut out = Vec::new();
        let mut sealed = 0;
        for j in lo.y.floor() as i32..=hi.y.ceil() as i32 {
            for i in lo.x.floor() as i32..=hi.x.ceil() as i32 {
                let p = Vec3::new(i as f32 * cell, floor, j as f32 * cell);
                // Distance from p to the box's footprint, in the box's frame.
                let local = obb.rotation.inverse() * (p - obb.center);
                let out_xz = Vec2::new(
                    local.x.abs() - obb.half_extents.x,
                    local.z.abs() - obb.half_extents.z,
                )
                .max(Vec2::ZERO);
                if out_xz.length() > s.view_point_max_m {
                    continue;
                }
                // Only floor the robot can reach: a navigable cell on an island with room to
                // start from (the inside of a hollow wardrobe or a closed cupboard is not).
                let Some(island) = self.nav.island(p) else {
                    continue;
                };
                if self.nav.islands()[island as usize].radius_m < s.min_island_radius_m {
                    sealed += 1;
                    continue;
                }
                let eye = p + Vec3::Y * s.camera_height_m;
                let yaw = yaw_towards(eye, obb.center);
                let mut best = 0.0f32;
                for &pitch in &s.view_point_pitches_deg {
                    let ids = self.render_ids(
                        None,
                        &camera,
                        crate::render::camera_pose(eye, yaw, pitch.to_radians()),
                    )?;
                    best = best.max(count(&ids, inst.id) as f32 / ids.len() as f32);
                    if best > 0.0 {
                        break;
                    }
                }
                if best > 0.0 {
                    out.push((
                        island,
                        ViewPoint {
                            agent_state: AgentState {
                                position: p.to_array(),
                                rotation: rotation_from_yaw(yaw),
                            },
                            iou: best,
                        },
                    ));
                }
            }
        }
        // One island per goal (the one with the most view points; the lowest id on a tie), so
        // that every start the episodes draw can reach every view point.
        let mut per_island: BTreeMap<u32, usize> = BTreeMap::new();
        for (island, _) in &out {
            *per_island.entry(*island).or_default() += 1;
        }
        let main = per_island
            .iter()
            .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(a.0)))
            .map(|(island, _)| *island);
        let (kept, other): (Vec<_>, Vec<_>) = out
            .into_iter()
            .partition(|(island, _)| Some(*island) == main);
        Ok(ViewPoints {
            points: kept.into_iter().map(|(_, v)| v).collect(),
            sealed: sealed + other.len(),
        })
    }

    fn image_goals(&mut self, inst: &Instance) -> Result<Vec<ImageGoal>, SamplingError> {
        let s = self.spec.clone();
        let obb = inst.obb;
        let alone = self
            .renderer
            .upload(&alone_scene(self.scene, inst.id))
            .map_err(|source| SamplingError::Render {
                scene: self.scene.name.clone(),
                error: source,
            })?;
        let floor = self.nav.floor_y_m();
        let min_frame = s.frame_coverage_slope * inst.surface_area_m2 + s.frame_coverage_offset;
        let mut kept = Vec::new();
        let steps = (360.0 / s.goal_angle_step_deg).round() as u32;
        for &r in &s.goal_radii_m {
            for k in 0..steps {
                let a = (k as f32 * s.goal_angle_step_deg).to_radians();
                let p = Vec3::new(
                    obb.center.x + r * a.cos(),
                    floor,
                    obb.center.z + r * a.sin(),
                );
                let Some(p) = self.nav.snap_within(p, s.view_point_cell_m) else {
                    continue;
                };
                for _ in 0..s.goal_cameras_per_position {
                    let height = self.uniform(s.goal_height_m[0], s.goal_height_m[1]);
                    let eye = Vec3::new(p.x, floor + height, p.z);
                    let yaw = yaw_towards(eye, obb.center)
                        + self.uniform(-1.0, 1.0) * s.goal_yaw_jitter_deg.to_radians();
                    let to = obb.center - eye;
                    let pitch = to.y.atan2(Vec2::new(to.x, to.z).length())
                        + self.uniform(-1.0, 1.0) * s.goal_pitch_jitter_deg.to_radians();
                    let hfov = s.goal_hfov_deg[0]
                        + (self.rng.next_u64()
                            % (s.goal_hfov_deg[1] - s.goal_hfov_deg[0] + 1) as u64)
                            as u32;
                    let camera = CameraSpec {
                        width_px: s.coverage_px,
                        height_px: s.coverage_px,
                        hfov_deg: hfov as f32,
                        depth_min_m: 0.1,
                        depth_max_m: 50.0,
                    };
                    let rotation = Quat::from_rotation_y(yaw) * Quat::from_rotation_x(pitch);
                    let pose = Mat4::from_rotation_translation(rotation, eye);
                    let seen = count(&self.render_ids(None, &camera, pose)?, inst.id);
                    if seen == 0 {
                        continue;
                    }
                    let whole =
                        count(&self.render_ids(Some(&alone), &camera, pose)?, inst.id).max(1);
                    let object_coverage = seen as f32 / whole as f32;
                    let frame_coverage = seen as f32 / (s.coverage_px * s.coverage_px) as f32;
                    if object_coverage > s.object_coverage_min && frame_coverage > min_frame {
                        kept.push(ImageGoal {
                            position: eye.to_array(),
                            rotation: rotation.to_array(),
                            frame_coverage,
                            object_coverage,
                            hfov: hfov as f32,
                            image_dimensions: [s.goal_image_px, s.goal_image_px],
                        });
                    }
                }
            }
        }
        // A deterministic sample of at most `max_image_goals`, in drawing order.
        while kept.len() > s.max_image_goals {
            let k = (self.rng.next_u64() % kept.len() as u64) as usize;
            kept.remove(k);
        }
        Ok(kept)
    }
}

/// What to sample for one scene.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneRequest {
    /// Written into the episodes as is (e.g. `scenes/val/val-003.glb`).
    pub scene_id: String,
    pub episodes: usize,
    pub seed: u64,
    /// Episode ids are consecutive from here.
    pub first_episode_id: usize,
}

/// Samples goals for every goal-category instance of the scene and `request.episodes` episodes
/// over them (round-robin by instance id).
#[expect(
    clippy::too_many_lines,
    reason = "one scene's sampling: goals, then episodes round-robin over them, from one RNG whose draw order fixes the episodes"
)]
pub fn sample_scene(
    scene: &Scene,
    nav: &NavGrid,
    renderer: &mut Renderer,
    spec: &SamplingSpec,
    request: &SceneRequest,
) -> Result<SceneSamples, SamplingError> {
    let SceneRequest {
        scene_id,
        episodes,
        seed,
        first_episode_id,
    } = request;
    let (episodes, first_episode_id) = (*episodes, *first_episode_id);
    spec.validate().map_err(SamplingError::Spec)?;
    let gpu = renderer
        .upload(scene)
        .map_err(|source| SamplingError::Render {
            scene: scene.name.clone(),
            error: source,
        })?;
    let mut sampler = Sampler {
        scene,
        nav,
        spec,
        renderer,
        gpu: &gpu,
        rng: SplitMix64::new(*seed),
    };
    let mut out = SceneSamples::default();
    let name = crate::episode::scene_basename(scene_id).to_string();
    let mut candidates = Vec::new();
    for inst in scene
        .annotation
        .instances
        .iter()
        .filter(|i| i.category.is_some())
    {
        let ViewPoints {
            points: view_points,
            sealed,
        } = sampler.view_points(inst)?;
        out.sealed_view_points += sealed;
        if view_points.is_empty() && sealed > 0 {
            out.sealed_goals.push(inst.name.clone());
        }
        let image_goals = if view_points.is_empty() {
            Vec::new()
        } else {
            sampler.image_goals(inst)?
        };
        if view_points.is_empty() || image_goals.is_empty() {
            out.skipped_instances.push(inst.name.clone());
            continue;
        }
        let category = inst.category.map(|c| c.habitat_name()).unwrap_or_default();
        let goal = Goal {
            position: inst.obb.center.to_array(),
            object_id: inst.id,
            object_name: inst.name.clone(),
            object_category: category.to_string(),
            object_surface_area: inst.surface_area_m2,
            view_points,
            image_goals,
            extra: Default::default(),
        };
        candidates.push(goal_key(&name, &inst.id.to_string()));
        out.goals
            .insert(goal_key(&name, &inst.id.to_string()), goal);
    }
    if candidates.is_empty() {
        return Ok(out);
    }
    // Distance fields to each goal's view points, built on first use.
    let mut fields: BTreeMap<String, crate::nav::DistanceField> = BTreeMap::new();
    let mut image_counter: BTreeMap<String, u32> = BTreeMap::new();
    let mut failures_in_a_row = 0;
    let mut k = 0usize;
    while out.episodes.len() < episodes && failures_in_a_row < candidates.len() {
        let key = candidates[k % candidates.len()].clone();
        k += 1;
        let goal = &out.goals[&key];
        let points: Vec<Vec3> = goal.view_point_positions().collect();
        let field = fields
            .entry(key.clone())
            .or_insert_with(|| nav.distance_field(&points));
        let island = nav.island(points[0]);
        let mut found = None;
        for _ in 0..spec.max_start_tries {
            let start = match island {
                Some(id) => nav.sample_navigable_on_island(id, &mut || sampler.rng.next_f32()),
                None => nav.sample_navigable(&mut || sampler.rng.next_f32()),
            };
            let Some(start) = start else { break };
            let Some(geodesic) = field.distance(start) else {
                continue;
            };
            if geodesic < spec.start_geodesic_m[0] || geodesic > spec.start_geodesic_m[1] {
                continue;
            }
            let euclidean = points
                .iter()
                .map(|p| p.distance(start))
                .fold(f32::INFINITY, f32::min);
            if euclidean <= 0.0 || geodesic / euclidean < spec.min_geodesic_ratio {
                continue;
            }
            if nav.island_radius(start) < spec.min_island_radius_m {
                continue;
            }
            found = Some((start, geodesic, euclidean));
            break;
        }
        let Some((start, geodesic, euclidean)) = found else {
            failures_in_a_row += 1;
            continue;
        };
        failures_in_a_row = 0;
        let yaw = sampler.uniform(-std::f32::consts::PI, std::f32::consts::PI);
        let counter = image_counter.entry(key.clone()).or_insert(0);
        let goal_image_id = *counter % goal.image_goals.len() as u32;
        *counter += 1;
        out.episodes.push(Episode {
            episode_id: (first_episode_id + out.episodes.len()).to_string(),
            scene_id: scene_id.to_string(),
            start_position: start.to_array(),
            start_rotation: rotation_from_yaw(yaw),
            info: EpisodeInfo {
                geodesic_distance: geodesic,
                euclidean_distance: euclidean,
                extra: [(
                    GENERATOR_VERSION_KEY.to_string(),
                    serde_json::Value::from(GENERATOR_VERSION),
                )]
                .into(),
            },
            goals: Vec::new(),
            object_category: goal.object_category.clone(),
            goal_object_id: goal.object_id.to_string(),
            goal_image_id,
            extra: Default::default(),
        });
    }
    Ok(out)
}
