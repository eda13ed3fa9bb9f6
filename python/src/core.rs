//! One environment as Python steps it, without Python: an episode source (a dataset in run
//! order, its scenes), the worlds it shares with its siblings, its own renderer, and the
//! episode being run. Everything here runs with the GIL released.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, Weak};

use anyhow::{Context, Result, anyhow, bail};
use ieve_agent::policy::{Agent, EpisodeStart, GeodesicOracle, Granted, episode_seed};
use ieve_agent::reference::ShortestPathFollower;
use ieve_scenes::Category;
use ieve_sim::env::{Env, EnvSpec, Observations, World};
use ieve_sim::episode::{Episode, EpisodeDataset, Goal};
use ieve_sim::metrics::EpisodeResult;
use ieve_sim::physics::VelocityAction;
use ieve_sim::render::{GpuScene, Renderer, RendererOptions};

/// The episodes an environment draws from, in the harness's run order
/// (`ieve_bench::runner::select_episodes`), and the environment they run in.
pub struct Source {
    pub dataset: EpisodeDataset,
    pub episodes: Vec<Episode>,
    pub scenes: Option<PathBuf>,
    pub spec: EnvSpec,
}

impl Source {
    /// Reads and checks `episodes` (a split folder or file), resolving scenes in `scenes`.
    pub fn read(episodes: &Path, scenes: Option<&Path>, spec: EnvSpec) -> Result<Source> {
        spec.validate().map_err(|e| anyhow!("env_spec.{e}"))?;
        let dataset = ieve_bench::runner::read_dataset(episodes, scenes)?;
        let selected = ieve_bench::runner::select_episodes(&dataset, None);
        if selected.is_empty() {
            bail!("{}: holds no episodes", episodes.display());
        }
        Ok(Source {
            dataset,
            episodes: selected,
            scenes: scenes.map(Path::to_path_buf),
            spec,
        })
    }

    /// Episode `index`, its goal and the path of its scene.
    pub fn episode(&self, index: usize) -> Result<(&Episode, &Goal, PathBuf)> {
        let e = self.episodes.get(index).ok_or_else(|| {
            anyhow!(
                "episode index {index} out of range ({} episodes)",
                self.episodes.len()
            )
        })?;
        let goal = self.dataset.goal(e).ok_or_else(|| {
            anyhow!(
                "episode {}: goal {} missing from the dataset",
                e.episode_id,
                e.goal_key()
            )
        })?;
        let path = ieve_bench::runner::scene_path(&e.scene_id, self.scenes.as_deref());
        Ok((e, goal, path))
    }

    /// The index of the episode `episode_id` (of `scene_id`, when given).
    pub fn find(&self, episode_id: &str, scene_id: Option<&str>) -> Result<usize> {
        let hits: Vec<usize> = (0..self.episodes.len())
            .filter(|&i| {
                let e = &self.episodes[i];
                e.episode_id == episode_id && scene_id.is_none_or(|s| s == e.scene_id)
            })
            .collect();
        match hits.as_slice() {
            [i] => Ok(*i),
            [] => bail!(
                "options[\"episode_id\"] = {episode_id:?}{}: no such episode",
                scene_id.map_or(String::new(), |s| format!(" (scene {s:?})"))
            ),
            _ => bail!(
                "options[\"episode_id\"] = {episode_id:?} is in {} scenes: give \
                 options[\"scene_id\"] too",
                hits.len()
            ),
        }
    }
}

/// Worlds (collision + navigation grid) shared by the environments of one vector, built once
/// per scene while any of them uses it.
#[derive(Default)]
pub struct Worlds {
    loaded: Mutex<HashMap<PathBuf, Weak<World>>>,
}

impl Worlds {
    pub fn get(&self, path: &Path, spec: &EnvSpec) -> Result<Arc<World>> {
        let mut loaded = self
            .loaded
            .lock()
            .map_err(|_| anyhow!("world cache poisoned"))?;
        if let Some(w) = loaded.get(path).and_then(Weak::upgrade) {
            return Ok(w);
        }
        let scene = ieve_scenes::load_scene(path)
            .with_context(|| format!("loading scene {}", path.display()))?;
        let world = Arc::new(World::new(scene, spec)?);
        loaded.retain(|_, w| w.strong_count() > 0);
        loaded.insert(path.to_path_buf(), Arc::downgrade(&world));
        Ok(world)
    }
}

/// What the Python side asked to observe.
#[derive(Clone, Copy, Debug)]
pub struct Wants {
    /// Colour every step.
    pub rgb: bool,
    /// Ground truth: instance and category images, the geodesic distance and the
    /// shortest-path action (`privileged=True`).
    pub privileged: bool,
}

/// One observation with what the privileged helpers add.
pub struct Observed {
    pub obs: Observations,
    /// Category of each pixel (0: none, 1–6: chair, couch, plant, bed, toilet, tv), privileged.
    pub semantic: Option<Vec<u8>>,
    pub oracle: Option<Oracle>,
}

/// The privileged helpers' answers for the current state.
#[derive(Clone, Copy, Debug)]
pub struct Oracle {
    /// Geodesic distance to the nearest view point, metres (infinite where unreachable).
    pub geodesic_distance_m: f32,
    /// The shortest-path follower's next action (the `ieve run --agent shortest-path` policy).
    pub shortest_path_action: [f32; 4],
}

/// What a step did.
pub struct Stepped {
    pub observed: Observed,
    /// Metres of geodesic progress toward the goal this step (0 where not finite).
    pub reward: f32,
    /// Stop was called.
    pub terminated: bool,
    /// The step limit was reached without stop.
    pub truncated: bool,
    pub collided: bool,
    /// Habitat's measures as if the episode ended now.
    pub measures: EpisodeResult,
}

/// What a reset made.
pub struct Started {
    pub observed: Observed,
    /// The goal image, RGB8 rows, `goal_image_px`² × 3.
    pub goal_rgb: Vec<u8>,
    pub index: usize,
    pub seed: u64,
    pub goal_hfov_deg: f32,
}

/// The episode being run.
struct Live {
    env: Env,
    index: usize,
    table: Option<Vec<Option<Category>>>,
    follower: ShortestPathFollower,
    distance_m: f32,
}

/// One environment: its renderer, the scene uploaded to it, the episode it runs.
pub struct Core {
    pub source: Arc<Source>,
    pub wants: Wants,
    worlds: Arc<Worlds>,
    renderer: Renderer,
    gpu: Option<(PathBuf, Arc<World>, Arc<GpuScene>)>,
    live: Option<Live>,
}

/// A 4-vector action in Habitat's order (linear, angular, camera pitch, stop), every component
/// finite (out of [-1, 1] is clipped and counted, as in Habitat).
pub fn velocity_action(a: [f32; 4]) -> Result<VelocityAction> {
    const NAMES: [&str; 4] = ["linear", "angular", "camera_pitch", "stop"];
    if let Some(i) = a.iter().position(|v| !v.is_finite()) {
        bail!("action[{i}] ({}) = {} is not finite", NAMES[i], a[i]);
    }
    Ok(VelocityAction {
        linear_velocity: a[0],
        angular_velocity: a[1],
        camera_pitch_velocity: a[2],
        velocity_stop: a[3],
    })
}

impl Core {
    pub fn new(source: Arc<Source>, worlds: Arc<Worlds>, wants: Wants) -> Result<Core> {
        let renderer =
            Renderer::new(&RendererOptions::default()).context("starting the renderer")?;
        Ok(Core {
            source,
            wants,
            worlds,
            renderer,
            gpu: None,
            live: None,
        })
    }

    /// Starts episode `index` of the source.
    pub fn reset(&mut self, index: usize) -> Result<Started> {
        let source = Arc::clone(&self.source);
        let (e, goal, path) = source.episode(index)?;
        if self.gpu.as_ref().is_none_or(|(p, _, _)| *p != path) {
            self.live = None;
            self.gpu = None;
            let world = self.worlds.get(&path, &source.spec)?;
            let gpu = Arc::new(self.renderer.upload(&world.scene)?);
            self.gpu = Some((path, world, gpu));
        }
        let (_, world, gpu) = self.gpu.as_ref().context("scene")?;
        let mut spec = source.spec.clone();
        spec.ground_truth_instances |= self.wants.privileged;
        self.live = None;
        let (env, obs, goal_image) = Env::reset(world, gpu, &spec, &mut self.renderer, e, goal)?;
        let hfov = e.goal_image(goal).map_or(spec.camera.hfov_deg, |g| g.hfov);
        let seed = episode_seed(&e.scene_id, &e.episode_id);
        let mut follower = ShortestPathFollower::default();
        let start = EpisodeStart {
            episode_id: &e.episode_id,
            scene_id: &e.scene_id,
            goal_image: &goal_image,
            goal_hfov_deg: hfov,
            camera: &spec.camera,
            embodiment: &spec.embodiment,
            max_steps: spec.max_steps,
            category_table: None,
            goal_object_id: None,
            seed,
        };
        follower.reset(&start).map_err(|e| anyhow!("{e}"))?;
        let table = self
            .wants
            .privileged
            .then(|| world.scene.annotation.category_table());
        let distance_m = env.distance_to_goal_m();
        let mut live = Live {
            env,
            index,
            table,
            follower,
            distance_m,
        };
        let observed = observe(&mut live, obs, self.wants)?;
        self.live = Some(live);
        Ok(Started {
            observed,
            goal_rgb: goal_image.rgb.context("the goal image has no colour")?,
            index,
            seed,
            goal_hfov_deg: hfov,
        })
    }

    /// Applies `action` (a bad action is refused before anything moves).
    pub fn step(&mut self, action: [f32; 4]) -> Result<Stepped> {
        let a = velocity_action(action)?;
        let wants = self.wants;
        let live = self
            .live
            .as_mut()
            .ok_or_else(|| anyhow!("step before reset: call reset() first"))?;
        if live.env.is_done() {
            bail!("the episode is over (terminated or truncated): call reset() first");
        }
        let (obs, info) = live.env.step(&mut self.renderer, &a, wants.rgb)?;
        let d = live.env.distance_to_goal_m();
        let progress = live.distance_m - d;
        live.distance_m = d;
        let measures = live.env.measures();
        let observed = observe(live, obs, wants)?;
        Ok(Stepped {
            observed,
            reward: if progress.is_finite() { progress } else { 0.0 },
            terminated: info.stopped,
            truncated: info.done && !info.stopped,
            collided: info.collided,
            measures,
        })
    }

    /// The running episode's measures.
    pub fn measures(&self) -> Result<EpisodeResult> {
        Ok(self.live()?.env.measures())
    }

    /// The privileged helpers for the current state.
    pub fn oracle(&mut self) -> Result<Oracle> {
        let live = self
            .live
            .as_mut()
            .ok_or_else(|| anyhow!("call reset() first"))?;
        oracle(live)
    }

    /// The robot's true state: floor position (x, y, z) m, yaw and camera pitch, radians.
    pub fn state(&self) -> Result<([f32; 3], f32, f32)> {
        let s = self.live()?.env.state();
        Ok((s.position.to_array(), s.yaw_rad, s.pitch_rad))
    }

    /// The running episode.
    pub fn episode(&self) -> Result<&Episode> {
        let index = self.live()?.index;
        self.source
            .episodes
            .get(index)
            .context("the running episode")
    }

    fn live(&self) -> Result<&Live> {
        self.live
            .as_ref()
            .ok_or_else(|| anyhow!("call reset() first"))
    }
}

fn oracle(live: &mut Live) -> Result<Oracle> {
    let granted = Granted {
        oracle: Some(GeodesicOracle {
            state: live.env.state(),
            field: live.env.goal_field(),
        }),
    };
    // The follower reads only the oracle; its observation argument is unused.
    let none = Observations {
        width: 0,
        height: 0,
        rgb: None,
        depth_m: Vec::new(),
        instance: None,
        gps_m: [0.0; 2],
        compass_rad: 0.0,
        camera_pitch_rad: 0.0,
    };
    let a = live
        .follower
        .act(&none, &granted)
        .map_err(|e| anyhow!("{e}"))?;
    Ok(Oracle {
        geodesic_distance_m: live.env.distance_to_goal_m(),
        shortest_path_action: [
            a.linear_velocity,
            a.angular_velocity,
            a.camera_pitch_velocity,
            a.velocity_stop,
        ],
    })
}

/// Category image from instance ids: 0 for none, else 1 + the category's index.
pub fn semantic(instance: &[u32], table: &[Option<Category>]) -> Vec<u8> {
    instance
        .iter()
        .map(|&id| match table.get(id as usize).copied().flatten() {
            Some(c) => 1 + Category::ALL.iter().position(|&k| k == c).unwrap_or(0) as u8,
            None => 0,
        })
        .collect()
}

fn observe(live: &mut Live, obs: Observations, wants: Wants) -> Result<Observed> {
    let semantic = match (&obs.instance, &live.table) {
        (Some(ids), Some(t)) => Some(semantic(ids, t)),
        _ => None,
    };
    let oracle = if wants.privileged {
        Some(oracle(live)?)
    } else {
        None
    };
    Ok(Observed {
        obs,
        semantic,
        oracle,
    })
}
