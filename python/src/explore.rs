//! The map-level exploration environment for Python (`ieve.MapExploreEnv`,
//! `ieve.MapExploreVectorEnv`): [`ieve_agent::global_policy::MapEnv`] over an episode split,
//! one environment or N stepped on rayon threads in one call. Episodes are taken in run order;
//! a vector's environment that finishes takes the next episode (autoreset).

use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use anyhow::{Context, Result, anyhow};
use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;

use ieve_agent::global_policy::{CHANNELS, MapEnv, MapEnvSpec, MapStep};
use ieve_scenes::Category;

use crate::core::{Source, Worlds};
use crate::{err, spec_from};

/// One environment: the world of its current scene, and the episode cursor.
struct MapCore {
    source: Arc<Source>,
    worlds: Arc<Worlds>,
    spec: MapEnvSpec,
    env: Option<(PathBuf, MapEnv)>,
    index: usize,
}

impl MapCore {
    fn reset(&mut self, index: usize) -> Result<MapStep> {
        let source = Arc::clone(&self.source);
        let (e, goal, path) = source.episode(index)?;
        let cat = Category::from_raw_name(&goal.object_category).with_context(|| {
            format!(
                "episode {}: object_category {:?} is not a goal category",
                e.episode_id, goal.object_category
            )
        })?;
        if self.env.as_ref().is_none_or(|(p, _)| *p != path) {
            self.env = None;
            let world = self.worlds.get(&path, &source.spec)?;
            let env = MapEnv::new(world, &source.spec, self.spec.clone())
                .map_err(|m| anyhow!("spec: {m}"))?;
            self.env = Some((path, env));
        }
        self.index = index;
        Ok(self.env.as_mut().context("env")?.1.reset(e, cat))
    }

    /// A decision towards `action`, or the frontier explorer's with `None`.
    fn step(&mut self, action: Option<[f32; 2]>) -> Result<MapStep> {
        let (_, env) = self
            .env
            .as_mut()
            .context("step before reset: call reset first")?;
        match action {
            Some(a) => env.step(a),
            None => env.step_frontier(),
        }
        .map_err(|m| anyhow!(m))
    }
}

fn map_spec(json: Option<String>) -> PyResult<MapEnvSpec> {
    let spec: MapEnvSpec = match json {
        Some(j) => ieve_io::json::parse(&j, Path::new("map_spec")).map_err(|e| err(e.into()))?,
        None => MapEnvSpec::default(),
    };
    spec.validate().map_err(|m| err(anyhow!("map_spec.{m}")))?;
    Ok(spec)
}

fn core(
    episodes: &Path,
    scenes: Option<&Path>,
    env_spec: Option<String>,
    map_spec_json: Option<String>,
) -> PyResult<(Arc<Source>, MapEnvSpec)> {
    let env = spec_from(env_spec)?;
    let spec = map_spec(map_spec_json)?;
    let source = Source::read(episodes, scenes, env).map_err(err)?;
    Ok((Arc::new(source), spec))
}

/// A step's scalars (the map goes separately).
fn info<'py>(py: Python<'py>, core: &MapCore, s: &MapStep) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let e = &core.source.episodes[core.index];
    d.set_item("episode_index", core.index)?;
    d.set_item("scene_id", &e.scene_id)?;
    d.set_item("episode_id", &e.episode_id)?;
    d.set_item("explored_m2", s.explored_m2)?;
    d.set_item("steps", s.steps)?;
    d.set_item("collisions", s.collisions)?;
    Ok(d)
}

/// One map-level environment (see the module docs).
#[pyclass(module = "ieve._ieve")]
pub struct MapExplore {
    core: Mutex<MapCore>,
}

fn guard(m: &Mutex<MapCore>) -> PyResult<std::sync::MutexGuard<'_, MapCore>> {
    m.lock().map_err(|_| {
        pyo3::exceptions::PyRuntimeError::new_err(
            "the environment panicked earlier; make a new one",
        )
    })
}

/// `(map (C × S × S float32), orientation, goal_category, reward_m2, done, info)`.
type Out<'py> = (Bound<'py, PyAny>, i64, i64, f32, bool, Bound<'py, PyDict>);

fn out<'py>(py: Python<'py>, core: &MapCore, s: MapStep) -> PyResult<Out<'py>> {
    let side = s.input.side;
    let d = info(py, core, &s)?;
    let map = PyArray1::from_vec(py, s.input.map).reshape(vec![CHANNELS, side, side])?;
    Ok((
        map.into_any(),
        s.input.orientation_bin,
        s.input.goal_category,
        s.reward_m2,
        s.done,
        d,
    ))
}

#[pymethods]
impl MapExplore {
    /// `episodes`: a split folder or file; `scenes`: where the `.glb` files are; `env_spec`:
    /// `EnvSpec` JSON (camera and embodiment); `map_spec`: `MapEnvSpec` JSON.
    #[new]
    #[pyo3(signature = (episodes, scenes=None, env_spec=None, map_spec=None))]
    fn new(
        py: Python<'_>,
        episodes: PathBuf,
        scenes: Option<PathBuf>,
        env_spec: Option<String>,
        map_spec: Option<String>,
    ) -> PyResult<Self> {
        let (source, spec) =
            py.detach(|| core(&episodes, scenes.as_deref(), env_spec, map_spec))?;
        Ok(MapExplore {
            core: Mutex::new(MapCore {
                source,
                worlds: Arc::default(),
                spec,
                env: None,
                index: 0,
            }),
        })
    }

    fn __len__(&self) -> PyResult<usize> {
        Ok(guard(&self.core)?.source.episodes.len())
    }

    /// The `MapEnvSpec`, as JSON.
    fn spec(&self) -> PyResult<String> {
        serde_json::to_string(&guard(&self.core)?.spec).map_err(|e| err(e.into()))
    }

    /// Starts episode `index`: `(map, orientation, goal_category, 0.0, done, info)`.
    fn reset<'py>(&self, py: Python<'py>, index: usize) -> PyResult<Out<'py>> {
        let mut g = guard(&self.core)?;
        let c: &mut MapCore = &mut g;
        let s = py.detach(|| c.reset(index)).map_err(err)?;
        out(py, c, s)
    }

    /// One decision towards `action` (`[row, col]` of the local window, in [0, 1]).
    fn step<'py>(&self, py: Python<'py>, action: [f32; 2]) -> PyResult<Out<'py>> {
        let mut g = guard(&self.core)?;
        let c: &mut MapCore = &mut g;
        let s = py.detach(|| c.step(Some(action))).map_err(err)?;
        out(py, c, s)
    }

    /// One decision of the frontier explorer (`MapEnv::step_frontier`).
    fn step_frontier<'py>(&self, py: Python<'py>) -> PyResult<Out<'py>> {
        let mut g = guard(&self.core)?;
        let c: &mut MapCore = &mut g;
        let s = py.detach(|| c.step(None)).map_err(err)?;
        out(py, c, s)
    }
}

/// N map-level environments stepped together (see the module docs).
#[pyclass(module = "ieve._ieve")]
pub struct MapExploreVec {
    cores: Mutex<Vec<MapCore>>,
    next: Mutex<usize>,
}

/// `(maps (N × C × S × S), orientations (N), goal_categories (N), rewards (N), dones (N),
/// infos)`: for an environment that finished, the reward and `done` are its last decision's
/// (its info has `final_explored_m2`), the observation and the rest of the info the next
/// episode's first.
type VecOut<'py> = (
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Bound<'py, PyAny>,
    Vec<Bound<'py, PyDict>>,
);

/// `steps`: each environment's step, with the finished episode's explored area when it
/// started the next one.
fn vec_out<'py>(
    py: Python<'py>,
    cores: &[MapCore],
    steps: Vec<(MapStep, Option<f32>)>,
) -> PyResult<VecOut<'py>> {
    let n = steps.len();
    let side = steps.first().map_or(0, |(s, _)| s.input.side);
    let mut maps = Vec::with_capacity(n * CHANNELS * side * side);
    let (mut orient, mut goals, mut rewards, mut dones, mut infos) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (core, (s, finished)) in cores.iter().zip(steps) {
        let d = info(py, core, &s)?;
        if let Some(m2) = finished {
            d.set_item("final_explored_m2", m2)?;
        }
        infos.push(d);
        let done = finished.is_some();
        maps.extend_from_slice(&s.input.map);
        orient.push(s.input.orientation_bin);
        goals.push(s.input.goal_category);
        rewards.push(s.reward_m2);
        dones.push(done);
    }
    Ok((
        PyArray1::from_vec(py, maps)
            .reshape(vec![n, CHANNELS, side, side])?
            .into_any(),
        PyArray1::from_vec(py, orient).into_any(),
        PyArray1::from_vec(py, goals).into_any(),
        PyArray1::from_vec(py, rewards).into_any(),
        PyArray1::from_vec(py, dones).into_any(),
        infos,
    ))
}

#[pymethods]
impl MapExploreVec {
    /// `n` environments over the same episodes (`MapExplore`'s arguments); they share worlds.
    #[new]
    #[pyo3(signature = (episodes, n, scenes=None, env_spec=None, map_spec=None))]
    fn new(
        py: Python<'_>,
        episodes: PathBuf,
        n: usize,
        scenes: Option<PathBuf>,
        env_spec: Option<String>,
        map_spec: Option<String>,
    ) -> PyResult<Self> {
        if n == 0 {
            return Err(err(anyhow!("n = 0: at least one environment")));
        }
        let (source, spec) =
            py.detach(|| core(&episodes, scenes.as_deref(), env_spec, map_spec))?;
        let worlds: Arc<Worlds> = Arc::default();
        let cores = (0..n)
            .map(|_| MapCore {
                source: Arc::clone(&source),
                worlds: Arc::clone(&worlds),
                spec: spec.clone(),
                env: None,
                index: 0,
            })
            .collect();
        Ok(MapExploreVec {
            cores: Mutex::new(cores),
            next: Mutex::new(0),
        })
    }

    fn __len__(&self) -> PyResult<usize> {
        Ok(self.cores.lock().map_err(|_| poisoned())?.len())
    }

    /// The `MapEnvSpec`, as JSON.
    fn spec(&self) -> PyResult<String> {
        let cores = self.cores.lock().map_err(|_| poisoned())?;
        serde_json::to_string(&cores[0].spec).map_err(|e| err(e.into()))
    }

    /// Episodes in the split.
    fn num_episodes(&self) -> PyResult<usize> {
        Ok(self.cores.lock().map_err(|_| poisoned())?[0]
            .source
            .episodes
            .len())
    }

    /// Starts environment i on episode `(start + i) mod episodes`; later episodes follow on.
    #[pyo3(signature = (start=0))]
    fn reset<'py>(&self, py: Python<'py>, start: usize) -> PyResult<VecOut<'py>> {
        let mut g = self.cores.lock().map_err(|_| poisoned())?;
        let cores: &mut Vec<MapCore> = &mut g;
        let total = cores[0].source.episodes.len();
        let n = cores.len();
        let steps = py
            .detach(|| {
                cores
                    .par_iter_mut()
                    .enumerate()
                    .map(|(i, c)| c.reset((start + i) % total).map(|s| (s, None)))
                    .collect::<Result<Vec<_>>>()
            })
            .map_err(err)?;
        *self.next.lock().map_err(|_| poisoned())? = start + n;
        vec_out(py, cores, steps)
    }

    /// Each environment's frontier goal (`MapEnv::frontier_goal`), N × 2, NaN where none.
    fn frontier_goals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let g = self.cores.lock().map_err(|_| poisoned())?;
        let goals: Vec<[f32; 2]> = py.detach(|| {
            g.par_iter()
                .map(|c| {
                    c.env
                        .as_ref()
                        .and_then(|(_, e)| e.frontier_goal())
                        .unwrap_or([f32::NAN; 2])
                })
                .collect()
        });
        let flat: Vec<f32> = goals.iter().flatten().copied().collect();
        Ok(PyArray1::from_vec(py, flat)
            .reshape([goals.len(), 2])?
            .into_any())
    }

    /// One decision per environment (`actions`: N × 2); finished ones start the next episode.
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f32>,
    ) -> PyResult<VecOut<'py>> {
        let mut g = self.cores.lock().map_err(|_| poisoned())?;
        let cores: &mut Vec<MapCore> = &mut g;
        let a = actions.as_array();
        if a.shape() != [cores.len(), 2] {
            return Err(err(anyhow!(
                "actions: shape {:?}, expected [{}, 2]",
                a.shape(),
                cores.len()
            )));
        }
        let acts: Vec<[f32; 2]> = a.rows().into_iter().map(|r| [r[0], r[1]]).collect();
        let total = cores[0].source.episodes.len();
        let mut next = self.next.lock().map_err(|_| poisoned())?;
        // The episodes finishing environments take, in environment order.
        let base = *next;
        let steps = py
            .detach(|| {
                cores
                    .par_iter_mut()
                    .zip(acts)
                    .map(|(c, act)| c.step(Some(act)))
                    .collect::<Result<Vec<_>>>()
            })
            .map_err(err)?;
        let mut k = 0;
        let mut restarts = Vec::new();
        for (i, s) in steps.iter().enumerate() {
            if s.done {
                restarts.push((i, (base + k) % total));
                k += 1;
            }
        }
        *next = base + k;
        let fresh = py
            .detach(|| {
                let mut out = Vec::new();
                for &(i, e) in &restarts {
                    out.push((i, cores[i].reset(e)?));
                }
                Ok::<_, anyhow::Error>(out)
            })
            .map_err(err)?;
        let mut merged: Vec<(MapStep, Option<f32>)> =
            steps.into_iter().map(|s| (s, None)).collect();
        for (i, s) in fresh {
            let last = &merged[i].0;
            let (reward_m2, explored_m2) = (last.reward_m2, last.explored_m2);
            merged[i] = (MapStep { reward_m2, ..s }, Some(explored_m2));
        }
        vec_out(py, cores, merged)
    }
}

fn poisoned() -> PyErr {
    pyo3::exceptions::PyRuntimeError::new_err("the environments panicked earlier; make new ones")
}
