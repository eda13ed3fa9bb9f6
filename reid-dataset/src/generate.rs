//! Generating the dataset: anchors from goals' image goals, then per anchor and level the
//! positives and negatives (see the crate docs for the rules).
//!
//! Houses run in parallel (rayon), each on one thread with that thread's renderer; each anchor
//! draws from its own generator seeded by the spec's seed and the anchor id, so the output does
//! not depend on the thread count. An anchor is complete when its `record.json` exists (written
//! after its images); a rerun skips complete anchors and rebuilds the index from the records.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::{Mat4, Quat, Vec2, Vec3};
use ieve_scenes::{Instance, Obb, Scene, Split};
use ieve_sim::episode::{EpisodeDataset, Goal};
use ieve_sim::nav::{NavGrid, SplitMix64};
use ieve_sim::render::{CameraSpec, Frame, GpuScene, Renderer, RendererOptions, camera_pose};
use ieve_sim::sampling::{SceneRequest, sample_scene};
use rayon::prelude::*;

use crate::ReidError;
use crate::record::{
    AnchorInfo, AnchorRecord, GenerateConfig, GenerateSummary, IndexRow, RECORD_FORMAT, Shortfall,
    read_json, write_json, write_jsonl, write_mask_png, write_rgb_png,
};
use crate::spec::{Label, Level, LevelBand, NegativeKind, ReidSpec, SequenceSpec};

/// What to generate and where.
#[derive(Clone, Debug)]
pub struct GenerateRequest {
    pub split: Split,
    /// Folder of the split's houses (`<house>.glb` + annotation).
    pub scenes_dir: PathBuf,
    /// Houses to draw anchors from, in order.
    pub houses: Vec<String>,
    pub anchors: usize,
    /// An episode split folder to take goals from; `None` samples them as the episode
    /// generator does (same per-house seed, so the same goals).
    pub episodes: Option<PathBuf>,
    pub spec: ReidSpec,
    pub out: PathBuf,
}

/// Progress reported while generating.
#[derive(Clone, Debug)]
pub enum GenerateEvent {
    HouseReady {
        house: String,
        goals: usize,
        anchors: usize,
    },
    AnchorDone {
        anchor: String,
        images: usize,
        resumed: bool,
    },
    HouseSkipped {
        house: String,
        reason: String,
    },
}

impl GenerateRequest {
    pub fn config(&self) -> GenerateConfig {
        GenerateConfig {
            split: self.split,
            houses: self.houses.clone(),
            anchors: self.anchors,
            goals_source: self
                .episodes
                .as_ref()
                .map_or("sampled".into(), |p| p.display().to_string()),
            spec: self.spec.clone(),
        }
    }
}

/// The first `n` houses of `split` (at most all of them), in order: the houses a dataset of the
/// split draws from. Splits use disjoint seed ranges, so train and val never share a house.
pub fn split_houses(split: Split, n: u32) -> Vec<String> {
    (0..n.min(split.house_count()))
        .map(|i| split.house_name(i))
        .collect()
}

/// The seed of the episode generator for house `index` of `split` (`ieve episodes generate`).
pub fn episode_generator_seed(split: Split, index: u32) -> u64 {
    split.seed(index) ^ 0x5EED_E915_0DE5
}

fn config_hash(config: &GenerateConfig) -> u64 {
    ieve_io::fnv1a64(&serde_json::to_vec(config).unwrap_or_default())
}

thread_local! {
    static RENDERER: RefCell<Option<Renderer>> = const { RefCell::new(None) };
}

/// Frees, when dropped, the renderer of every worker thread of the current rayon pool and of
/// this thread, and waits for it: rayon never joins its workers, and a renderer freed by a
/// worker's thread-local destructors while `main` runs the exit handlers crashed finished runs
/// (issue 19).
struct ReleaseRenderers;

impl Drop for ReleaseRenderers {
    fn drop(&mut self) {
        rayon::broadcast(|_| RENDERER.with(|c| c.replace(None)));
        RENDERER.with(|c| c.replace(None));
    }
}

fn with_renderer<T>(f: impl FnOnce(&mut Renderer) -> Result<T, ReidError>) -> Result<T, ReidError> {
    RENDERER.with(|cell| {
        let mut slot = cell.borrow_mut();
        if slot.is_none() {
            *slot = Some(Renderer::new(&RendererOptions::default())?);
        }
        match slot.as_mut() {
            Some(r) => f(r),
            None => Err(ReidError::Other("renderer slot empty".into())),
        }
    })
}

/// Generates (or completes) the dataset of `req`.
pub fn generate(
    req: &GenerateRequest,
    progress: &(dyn Fn(GenerateEvent) + Sync),
) -> Result<GenerateSummary, ReidError> {
    let started = Instant::now();
    req.spec.validate()?;
    if req.houses.is_empty() || req.anchors == 0 {
        return Err(ReidError::Spec(
            "at least one house and one anchor are needed".into(),
        ));
    }
    let config = req.config();
    let spec_path = req.out.join("spec.json");
    if spec_path.exists() {
        let old: GenerateConfig = read_json(&spec_path)?;
        if old != config {
            return Err(ReidError::Other(format!(
                "{}: this folder was generated with other settings (split, houses, anchors, \
                 goals or spec differ); use a new --out",
                spec_path.display()
            )));
        }
    } else {
        write_json(&spec_path, &config)?;
    }
    let hash = config_hash(&config);
    let houses = req.houses.len();
    let _release = ReleaseRenderers;
    let results: Vec<Result<Vec<(AnchorRecord, bool)>, ReidError>> = req
        .houses
        .par_iter()
        .enumerate()
        .map(|(h, house)| {
            let n = req.anchors / houses + usize::from(h < req.anchors % houses);
            if n == 0 {
                return Ok(Vec::new());
            }
            generate_house(req, hash, h, house, n, progress)
        })
        .collect();
    let mut summary = GenerateSummary {
        format: RECORD_FORMAT.into(),
        split: Some(req.split),
        houses,
        ..GenerateSummary::default()
    };
    let mut anchors = Vec::new();
    let mut rows = Vec::new();
    for (h, r) in results.into_iter().enumerate() {
        let records = match r {
            Ok(records) => records,
            Err(ReidError::NoGoals { house, reason }) => {
                summary.skipped_houses.push(format!("{house}: {reason}"));
                progress(GenerateEvent::HouseSkipped { house, reason });
                continue;
            }
            Err(e) => {
                return Err(ReidError::Other(format!("house {}: {e}", req.houses[h])));
            }
        };
        for (rec, resumed) in records {
            if resumed {
                summary.resumed += 1;
            } else {
                summary.generated_now += 1;
            }
            for s in &rec.shortfalls {
                summary.missing_positives += s.positives;
                summary.missing_negatives += s.negatives;
                summary.lookalike_fallbacks += s.lookalike_fallbacks;
            }
            anchors.push(rec.anchor);
            rows.extend(rec.rows);
        }
    }
    for r in &rows {
        let label = match r.label {
            Label::Positive => "positive",
            Label::Negative => "negative",
        };
        *summary
            .per_level
            .entry(r.level.name().into())
            .or_default()
            .entry(label.into())
            .or_default() += 1;
        match r.negative_kind {
            Some(NegativeKind::Lookalike) => summary.lookalike_negatives += 1,
            Some(NegativeKind::Random) => summary.random_negatives += 1,
            None => {}
        }
    }
    summary.anchors = anchors.len();
    summary.images = rows.len();
    summary.seconds = started.elapsed().as_secs_f64();
    write_jsonl(&req.out.join("anchors.jsonl"), &anchors)?;
    write_jsonl(&req.out.join("index.jsonl"), &rows)?;
    write_json(&req.out.join("summary.json"), &summary)?;
    Ok(summary)
}

/// The goals of one house: from the episode file, from the cache, or sampled (then cached).
fn house_goals(
    req: &GenerateRequest,
    index: usize,
    house: &str,
    scene: &Scene,
    nav: &NavGrid,
) -> Result<BTreeMap<String, Goal>, ReidError> {
    if let Some(dir) = &req.episodes {
        let ds = EpisodeDataset::read(dir).map_err(|e| ReidError::Other(e.to_string()))?;
        return Ok(ds
            .goals
            .into_iter()
            .filter(|(k, _)| k.rsplit_once('_').is_some_and(|(s, _)| s == house))
            .collect());
    }
    let cache = req.out.join("goals").join(format!("{house}.json"));
    if cache.exists() {
        return read_json(&cache);
    }
    let request = SceneRequest {
        scene_id: req
            .scenes_dir
            .join(format!("{house}.glb"))
            .to_string_lossy()
            .into_owned(),
        episodes: 0,
        seed: episode_generator_seed(req.split, index as u32),
        first_episode_id: 0,
    };
    let samples = with_renderer(|r| {
        sample_scene(scene, nav, r, &req.spec.sampling, &request)
            .map_err(|e| ReidError::Other(e.to_string()))
    })?;
    write_json(&cache, &samples.goals)?;
    Ok(samples.goals)
}

/// One anchor of the plan.
struct AnchorPlan {
    id: String,
    goal: Goal,
    image_index: usize,
}

/// Picks `n` anchors among the goals: goals in a seeded order, one image goal each, cycling
/// through the goals (with another image) when `n` exceeds them.
fn plan_anchors(goals: &BTreeMap<String, Goal>, n: usize, seed: u64) -> Vec<AnchorPlan> {
    let mut rng = SplitMix64::new(seed);
    let mut keys: Vec<&String> = goals
        .iter()
        .filter(|(_, g)| !g.image_goals.is_empty())
        .map(|(k, _)| k)
        .collect();
    // Fisher–Yates with the seeded generator.
    for i in (1..keys.len()).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        keys.swap(i, j);
    }
    let mut used: BTreeMap<&String, Vec<usize>> = BTreeMap::new();
    let mut out = Vec::new();
    for k in 0..n {
        let Some(&key) = keys.get(k % keys.len().max(1)) else {
            break;
        };
        let goal = &goals[key];
        let taken = used.entry(key).or_default();
        let free: Vec<usize> = (0..goal.image_goals.len())
            .filter(|i| !taken.contains(i))
            .collect();
        let Some(&image_index) = free.get((rng.next_u64() % free.len().max(1) as u64) as usize)
        else {
            continue;
        };
        taken.push(image_index);
        out.push(AnchorPlan {
            id: format!("{key}_{image_index}"),
            goal: goal.clone(),
            image_index,
        });
    }
    out
}

fn generate_house(
    req: &GenerateRequest,
    hash: u64,
    index: usize,
    house: &str,
    n: usize,
    progress: &(dyn Fn(GenerateEvent) + Sync),
) -> Result<Vec<(AnchorRecord, bool)>, ReidError> {
    let glb = req.scenes_dir.join(format!("{house}.glb"));
    if !glb.exists() {
        return Err(ReidError::Other(format!(
            "{}: missing; run `ieve scenes generate --split {}` first",
            glb.display(),
            req.split.name()
        )));
    }
    let scene = ieve_scenes::load_scene(&glb).map_err(|e| ReidError::Scene(Box::new(e)))?;
    let nav = NavGrid::build(&scene, &req.spec.nav)
        .map_err(|e| ReidError::Other(format!("{}: navigation grid: {e}", glb.display())))?;
    let goals = house_goals(req, index, house, &scene, &nav)?;
    let plans = plan_anchors(
        &goals,
        n,
        req.spec.seed ^ ieve_io::fnv1a64(house.as_bytes()),
    );
    if plans.is_empty() {
        return Err(ReidError::NoGoals {
            house: house.into(),
            reason: format!("{} goals, none with an image goal", goals.len()),
        });
    }
    progress(GenerateEvent::HouseReady {
        house: house.into(),
        goals: goals.len(),
        anchors: plans.len(),
    });
    let mut gpu: Option<GpuScene> = None;
    let mut out = Vec::new();
    for plan in plans {
        let dir = req.out.join("anchors").join(&plan.id);
        let record_path = dir.join("record.json");
        if let Ok(rec) = read_json::<AnchorRecord>(&record_path)
            && rec.config_hash == hash
        {
            progress(GenerateEvent::AnchorDone {
                anchor: plan.id.clone(),
                images: rec.rows.len(),
                resumed: true,
            });
            out.push((rec, true));
            continue;
        }
        let rec = with_renderer(|renderer| {
            if gpu.is_none() {
                gpu = Some(renderer.upload(&scene)?);
            }
            let gpu = gpu
                .as_ref()
                .ok_or_else(|| ReidError::Other("scene upload".into()))?;
            let mut g = AnchorGen {
                spec: &req.spec,
                scene: &scene,
                nav: &nav,
                renderer,
                gpu,
                rng: SplitMix64::new(req.spec.seed ^ ieve_io::fnv1a64(plan.id.as_bytes())),
                dir: &dir,
                rel: format!("anchors/{}", plan.id),
                tries: 0,
                screen_renders: 0,
            };
            g.anchor(&plan, hash)
        })?;
        write_json(&record_path, &rec)?;
        progress(GenerateEvent::AnchorDone {
            anchor: plan.id.clone(),
            images: rec.rows.len(),
            resumed: false,
        });
        out.push((rec, false));
    }
    Ok(out)
}

/// Horizontal distance from `p` to the box's footprint (0 inside), m.
pub fn footprint_distance_m(obb: &Obb, p: Vec3) -> f32 {
    let local = obb.rotation.inverse() * (p - obb.center);
    Vec2::new(
        local.x.abs() - obb.half_extents.x,
        local.z.abs() - obb.half_extents.z,
    )
    .max(Vec2::ZERO)
    .length()
}

/// Heading (0 faces −z, positive turns left) from `from` towards `to`.
fn yaw_towards(from: Vec3, to: Vec3) -> f32 {
    let d = to - from;
    (-d.x).atan2(-d.z)
}

fn count(ids: &[u32], id: u32) -> usize {
    ids.iter().filter(|&&i| i == id).count()
}

/// A viewpoint: robot floor position, heading, pitch (radians).
#[derive(Clone, Copy, Debug)]
struct View {
    position: Vec3,
    yaw_rad: f32,
    pitch_rad: f32,
}

/// A view that passed: the pose, its full render, the level's distance, the look-alike faced.
struct Found {
    view: View,
    frame: Frame,
    distance_m: f32,
    faced: Option<u32>,
}

/// What a view must show.
#[derive(Clone, Copy, Debug)]
enum Want {
    /// The target above the minimum share.
    Positive,
    /// This look-alike above its minimum share, and no target pixel.
    Lookalike(u32),
    /// No target pixel.
    Random,
}

struct AnchorGen<'a> {
    spec: &'a ReidSpec,
    scene: &'a Scene,
    nav: &'a NavGrid,
    renderer: &'a mut Renderer,
    gpu: &'a GpuScene,
    rng: SplitMix64,
    dir: &'a Path,
    rel: String,
    tries: u64,
    screen_renders: u64,
}

impl AnchorGen<'_> {
    fn uniform(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.rng.next_f32()
    }

    fn instance(&self, id: u32) -> Result<&Instance, ReidError> {
        self.scene
            .annotation
            .instance(id)
            .ok_or_else(|| ReidError::Other(format!("scene {}: no instance {id}", self.scene.name)))
    }

    /// A navigable position whose footprint distance to `obb` lies in `band`.
    fn position_near(&mut self, obb: &Obb, band: &LevelBand) -> Option<(Vec3, f32)> {
        let reach = obb.half_extents.x.hypot(obb.half_extents.z);
        let (r0, r1) = (band.min_m, band.max_m + reach);
        // Area-uniform radius in the annulus around the centre.
        let r = (r0 * r0 + self.rng.next_f32() * (r1 * r1 - r0 * r0)).sqrt();
        let a = self.uniform(0.0, std::f32::consts::TAU);
        let p = Vec3::new(
            obb.center.x + r * a.cos(),
            self.nav.floor_y_m(),
            obb.center.z + r * a.sin(),
        );
        let d = footprint_distance_m(obb, p);
        (band.contains(d) && self.nav.is_navigable(p)).then_some((p, d))
    }

    fn eye(&self, p: Vec3) -> Vec3 {
        Vec3::new(p.x, self.nav.floor_y_m() + self.spec.camera_height_m, p.z)
    }

    /// Facing `obb`'s centre with the spec's jitter, pitch clamped to the range.
    fn facing(&mut self, p: Vec3, obb: &Obb) -> View {
        let eye = self.eye(p);
        let to = obb.center - eye;
        let yaw = yaw_towards(eye, obb.center)
            + self.uniform(-1.0, 1.0) * self.spec.yaw_jitter_deg.to_radians();
        let pitch = to.y.atan2(Vec2::new(to.x, to.z).length())
            + self.uniform(-1.0, 1.0) * self.spec.pitch_jitter_deg.to_radians();
        let [lo, hi] = self.spec.pitch_range_deg;
        View {
            position: p,
            yaw_rad: yaw,
            pitch_rad: pitch.clamp(lo.to_radians(), hi.to_radians()),
        }
    }

    fn pose(&self, v: &View) -> Mat4 {
        camera_pose(self.eye(v.position), v.yaw_rad, v.pitch_rad)
    }

    /// Whether the ids satisfy `want` for target `target`.
    fn accepts(&self, ids: &[u32], want: Want, target: u32) -> bool {
        let n = ids.len().max(1) as f32;
        match want {
            Want::Positive => count(ids, target) as f32 / n >= self.spec.min_target_share,
            Want::Lookalike(l) => {
                count(ids, target) == 0 && count(ids, l) as f32 / n >= self.spec.min_lookalike_share
            }
            Want::Random => count(ids, target) == 0,
        }
    }

    /// The full render of `view` when its ids pass `want`: first on the small screening
    /// render, then on the full-resolution one.
    fn render_accepted(
        &mut self,
        screen: &CameraSpec,
        view: &View,
        want: Want,
        target: u32,
    ) -> Result<Option<Frame>, ReidError> {
        let pose = self.pose(view);
        self.screen_renders += 1;
        let ids = self
            .renderer
            .render(self.gpu, screen, pose, false)?
            .instance;
        if !self.accepts(&ids, want, target) {
            return Ok(None);
        }
        let frame = self
            .renderer
            .render(self.gpu, &self.spec.camera, pose, true)?;
        Ok(self.accepts(&frame.instance, want, target).then_some(frame))
    }

    /// Tries viewpoints until one passes the screen and the full-resolution check.
    fn find_view(
        &mut self,
        want: Want,
        target: &Instance,
        band: &LevelBand,
    ) -> Result<Option<Found>, ReidError> {
        let judged = match want {
            Want::Lookalike(l) => self.instance(l)?.obb,
            Want::Positive | Want::Random => target.obb,
        };
        let screen = self.spec.screen_camera();
        for _ in 0..self.spec.max_tries_per_sample {
            self.tries += 1;
            let Some((p, d)) = self.position_near(&judged, band) else {
                continue;
            };
            let view = match want {
                Want::Positive | Want::Lookalike(_) => self.facing(p, &judged),
                Want::Random => {
                    let [lo, hi] = self.spec.pitch_range_deg;
                    View {
                        position: p,
                        yaw_rad: self.uniform(-std::f32::consts::PI, std::f32::consts::PI),
                        pitch_rad: self.uniform(lo, hi).to_radians(),
                    }
                }
            };
            if let Some(frame) = self.render_accepted(&screen, &view, want, target.id)? {
                let faced = match want {
                    Want::Lookalike(l) => Some(l),
                    Want::Positive | Want::Random => None,
                };
                return Ok(Some(Found {
                    view,
                    frame,
                    distance_m: d,
                    faced,
                }));
            }
        }
        Ok(None)
    }

    #[expect(
        clippy::too_many_lines,
        reason = "one anchor: its goal render, then its views band by band, in the dataset's order"
    )]
    fn anchor(&mut self, plan: &AnchorPlan, hash: u64) -> Result<AnchorRecord, ReidError> {
        let started = Instant::now();
        let target = self.instance(plan.goal.object_id)?.clone();
        let category = target.category.ok_or_else(|| {
            ReidError::Other(format!(
                "scene {}: goal instance {} has no goal category",
                self.scene.name, target.id
            ))
        })?;
        let lookalikes: Vec<u32> = self
            .scene
            .annotation
            .instances
            .iter()
            .filter(|i| i.category == Some(category) && i.id != target.id)
            .map(|i| i.id)
            .collect();
        let ig = plan.goal.image_goals[plan.image_index];
        let goal_camera = CameraSpec {
            width_px: ig.image_dimensions[0],
            height_px: ig.image_dimensions[1],
            ..CameraSpec::goal(ig.hfov)
        };
        let pose = Mat4::from_rotation_translation(
            Quat::from_array(ig.rotation).normalize(),
            Vec3::from_array(ig.position),
        );
        let goal = self.renderer.render(self.gpu, &goal_camera, pose, true)?;
        let goal_rgb = goal
            .rgb
            .as_deref()
            .ok_or_else(|| ReidError::Other("goal render without colour".into()))?;
        write_rgb_png(
            &self.dir.join("anchor.png"),
            goal.width,
            goal.height,
            goal_rgb,
        )?;
        write_mask_png(
            &self.dir.join("anchor_mask.png"),
            goal.width,
            goal.height,
            &goal.instance,
        )?;
        let info = AnchorInfo {
            anchor: plan.id.clone(),
            scene: self.scene.name.clone(),
            target_id: target.id,
            target_name: target.name.clone(),
            category,
            lookalike_ids: lookalikes.clone(),
            image_goal_index: plan.image_index,
            camera_position: ig.position,
            camera_rotation: ig.rotation,
            hfov_deg: ig.hfov,
            image: format!("{}/anchor.png", self.rel),
            mask: format!("{}/anchor_mask.png", self.rel),
            target_share: count(&goal.instance, target.id) as f32
                / goal.instance.len().max(1) as f32,
        };
        let mut rows = Vec::new();
        let mut shortfalls = Vec::new();
        let bands = match &self.spec.sequences {
            Some(q) => {
                let q = q.clone();
                self.approaches(&info, &target, &lookalikes, &q, &mut rows, &mut shortfalls)?;
                Vec::new()
            }
            None => self.spec.levels.clone(),
        };
        for band in &bands {
            let mut short = Shortfall {
                level: Some(band.level),
                ..Shortfall::default()
            };
            for k in 0..self.spec.positives_per_level {
                match self.find_view(Want::Positive, &target, band)? {
                    Some(found) => rows.push(self.write_view(
                        &info,
                        &target,
                        band.level,
                        Label::Positive,
                        None,
                        format!("{}_pos_{k:02}", band.level.name()),
                        found,
                    )?),
                    None => short.positives += 1,
                }
            }
            let n_look = if lookalikes.is_empty() {
                0
            } else {
                (self.spec.lookalike_negative_share * self.spec.negatives_per_level as f32).round()
                    as usize
            };
            for k in 0..self.spec.negatives_per_level {
                let mut found = None;
                if k < n_look {
                    let l = lookalikes[(self.rng.next_u64() % lookalikes.len() as u64) as usize];
                    found = self
                        .find_view(Want::Lookalike(l), &target, band)?
                        .map(|f| (NegativeKind::Lookalike, f));
                    if found.is_none() {
                        short.lookalike_fallbacks += 1;
                    }
                }
                if found.is_none() {
                    found = self
                        .find_view(Want::Random, &target, band)?
                        .map(|f| (NegativeKind::Random, f));
                }
                match found {
                    Some((kind, f)) => rows.push(self.write_view(
                        &info,
                        &target,
                        band.level,
                        Label::Negative,
                        Some(kind),
                        format!("{}_neg_{k:02}", band.level.name()),
                        f,
                    )?),
                    None => short.negatives += 1,
                }
            }
            if short.positives + short.negatives + short.lookalike_fallbacks > 0 {
                shortfalls.push(short);
            }
        }
        Ok(AnchorRecord {
            format: RECORD_FORMAT.into(),
            config_hash: hash,
            anchor: info,
            rows,
            shortfalls,
            tries: self.tries,
            screen_renders: self.screen_renders,
            seconds: started.elapsed().as_secs_f64(),
        })
    }

    /// The approach sequences of one anchor (see [`SequenceSpec`]): towards the target, then
    /// towards each of the first `max_lookalikes` look-alikes. An approach without a start
    /// point or a path is a shortfall (positives: the target's; negatives: look-alikes').
    fn approaches(
        &mut self,
        info: &AnchorInfo,
        target: &Instance,
        lookalikes: &[u32],
        q: &SequenceSpec,
        rows: &mut Vec<IndexRow>,
        shortfalls: &mut Vec<Shortfall>,
    ) -> Result<(), ReidError> {
        let mut short = Shortfall::default();
        let judged =
            std::iter::once(target.id).chain(lookalikes.iter().copied().take(q.max_lookalikes));
        for id in judged.collect::<Vec<_>>() {
            let obb = self.instance(id)?.obb;
            let is_target = id == target.id;
            let name = if is_target {
                "goal".to_string()
            } else {
                format!("lookalike-{id}")
            };
            let Some(path) = self.approach_path(&obb, q) else {
                if is_target {
                    short.positives += 1;
                } else {
                    short.negatives += 1;
                }
                continue;
            };
            let want = if is_target {
                Want::Positive
            } else {
                Want::Lookalike(id)
            };
            let screen = self.spec.screen_camera();
            for (step, p) in path.into_iter().enumerate() {
                let d = footprint_distance_m(&obb, p);
                let Some(level) = self.spec.level_of(d) else {
                    continue;
                };
                if d >= q.start_m {
                    continue;
                }
                let view = self.facing(p, &obb);
                let Some(frame) = self.render_accepted(&screen, &view, want, target.id)? else {
                    continue;
                };
                let found = Found {
                    view,
                    frame,
                    distance_m: d,
                    faced: (!is_target).then_some(id),
                };
                let (label, kind) = if is_target {
                    (Label::Positive, None)
                } else {
                    (Label::Negative, Some(NegativeKind::Lookalike))
                };
                let stem = format!("seq_{name}_{step:03}");
                let mut row = self.write_view(info, target, level, label, kind, stem, found)?;
                row.sequence = Some(format!("{}/{name}", info.anchor));
                row.step = Some(step as u32);
                rows.push(row);
            }
        }
        if short.positives + short.negatives > 0 {
            shortfalls.push(short);
        }
        Ok(())
    }

    /// Points every `step_m` along the shortest navigable path from a start in the start band
    /// to the cells within `end_m` of `obb`, up to the first one closer than `end_m`.
    fn approach_path(&mut self, obb: &Obb, q: &SequenceSpec) -> Option<Vec<Vec3>> {
        let goals = self.cells_within(obb, q.end_m);
        if goals.is_empty() {
            return None;
        }
        let field = self.nav.distance_field(&goals);
        let band = LevelBand {
            level: Level::Hard,
            min_m: q.start_m - q.start_band_m,
            max_m: q.start_m,
        };
        for _ in 0..q.start_tries {
            self.tries += 1;
            let Some((start, _)) = self.position_near(obb, &band) else {
                continue;
            };
            let Some(polyline) = field.path_from(start) else {
                continue;
            };
            let mut out = Vec::new();
            let mut along = 0.0f32;
            let mut next = 0.0f32;
            for w in polyline.windows(2) {
                let seg = w[1] - w[0];
                let len = Vec2::new(seg.x, seg.z).length();
                while next <= along + len {
                    let t = if len > 0.0 { (next - along) / len } else { 0.0 };
                    let p = w[0] + seg * t;
                    if footprint_distance_m(obb, p) < q.end_m {
                        return Some(out);
                    }
                    out.push(p);
                    next += q.step_m;
                }
                along += len;
            }
            return Some(out);
        }
        None
    }

    /// Navigable cell centres whose footprint distance to `obb` is below `max_m`; when there
    /// are none, those within a cell of the nearest navigable distance under 1.5 m (an object
    /// against a wall or in a corner).
    fn cells_within(&self, obb: &Obb, max_m: f32) -> Vec<Vec3> {
        let reach = obb.half_extents.x.hypot(obb.half_extents.z) + 1.5;
        let mut near: Vec<(f32, Vec3)> = Vec::new();
        for j in 0..self.nav.depth() {
            for i in 0..self.nav.width() {
                if !self.nav.is_navigable_cell(i, j) {
                    continue;
                }
                let c = self.nav.cell_center(i, j);
                if (c.x - obb.center.x).abs() > reach || (c.z - obb.center.z).abs() > reach {
                    continue;
                }
                let d = footprint_distance_m(obb, c);
                if d < 1.5 {
                    near.push((d, c));
                }
            }
        }
        let within: Vec<Vec3> = near
            .iter()
            .filter(|(d, _)| *d < max_m)
            .map(|x| x.1)
            .collect();
        if !within.is_empty() {
            return within;
        }
        let Some(min) = near.iter().map(|x| x.0).reduce(f32::min) else {
            return Vec::new();
        };
        let cell = self.nav.cell_m();
        near.into_iter()
            .filter(|(d, _)| *d <= min + cell)
            .map(|x| x.1)
            .collect()
    }

    #[expect(
        clippy::too_many_arguments,
        reason = "one view's anchor, target, level, label and render, each its own argument"
    )]
    fn write_view(
        &self,
        info: &AnchorInfo,
        target: &Instance,
        level: Level,
        label: Label,
        kind: Option<NegativeKind>,
        stem: String,
        found: Found,
    ) -> Result<IndexRow, ReidError> {
        let Found {
            view,
            frame,
            distance_m: d,
            faced,
        } = found;
        let rgb = frame
            .rgb
            .as_deref()
            .ok_or_else(|| ReidError::Other("view render without colour".into()))?;
        write_rgb_png(
            &self.dir.join(format!("{stem}.png")),
            frame.width,
            frame.height,
            rgb,
        )?;
        write_mask_png(
            &self.dir.join(format!("{stem}_mask.png")),
            frame.width,
            frame.height,
            &frame.instance,
        )?;
        let mut counts: BTreeMap<u32, usize> = BTreeMap::new();
        for &id in &frame.instance {
            if id != 0 {
                *counts.entry(id).or_default() += 1;
            }
        }
        let n = frame.instance.len().max(1) as f32;
        let candidate_id = match label {
            Label::Positive => Some(target.id),
            Label::Negative => faced.or_else(|| self.largest_of_category(&counts, target)),
        };
        Ok(IndexRow {
            anchor: info.anchor.clone(),
            scene: info.scene.clone(),
            image: format!("{}/{stem}.png", self.rel),
            mask: format!("{}/{stem}_mask.png", self.rel),
            label,
            level,
            distance_m: d,
            target_distance_m: footprint_distance_m(&target.obb, view.position),
            target_id: target.id,
            negative_kind: kind,
            candidate_id,
            candidate_share: candidate_id
                .and_then(|c| counts.get(&c))
                .map_or(0.0, |&c| c as f32 / n),
            target_share: counts.get(&target.id).map_or(0.0, |&c| c as f32 / n),
            visible_ids: counts.keys().copied().collect(),
            position: view.position.to_array(),
            yaw_deg: view.yaw_rad.to_degrees(),
            pitch_deg: view.pitch_rad.to_degrees(),
            sequence: None,
            step: None,
        })
    }

    /// The most visible instance of the target's category (target excluded) in the counts.
    fn largest_of_category(&self, counts: &BTreeMap<u32, usize>, target: &Instance) -> Option<u32> {
        counts
            .iter()
            .filter(|&(&id, _)| {
                id != target.id
                    && self
                        .scene
                        .annotation
                        .instance(id)
                        .is_some_and(|i| i.category == target.category)
            })
            .max_by_key(|&(&id, &c)| (c, std::cmp::Reverse(id)))
            .map(|(&id, _)| id)
    }
}
