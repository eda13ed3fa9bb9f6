//! `ieve._ieve`, the native module of the `ieve` Python package (the gymnasium classes and
//! `ieve.evaluate` are Python, in `python/ieve/`, over this module):
//!
//! - [`Sim`]: one environment over an episode split ([`core::Core`]: its own renderer, the
//!   episode being run), stepped with the GIL released; observations come back as numpy arrays
//!   that own the renderer's buffers.
//! - [`VecSim`]: N such environments stepped in parallel on rayon threads in one call, sharing
//!   their scenes' worlds, each with its own renderer; observations stacked.
//! - [`explore::MapExplore`], [`explore::MapExploreVec`]: the map-level exploration
//!   environment (`ieve_agent::global_policy::MapEnv`) the global policy is trained in.
//! - [`policy::evaluate`]: a Python policy run by the harness's runner (`ieve-bench`) as an
//!   `External` agent: the same records, summary and report as `ieve bench run`.
//!
//! Errors become Python exceptions naming the file, field or value: `ValueError` for bad input,
//! `RuntimeError` for a failure of the simulator.

mod convert;
mod core;
mod explore;
mod policy;

use std::path::PathBuf;
use std::sync::{Arc, Mutex, MutexGuard};

use numpy::{PyArray1, PyReadonlyArray2};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;

use ieve_sim::env::EnvSpec;

use crate::convert::{Batch, Keys, Rows, image, measures_dict, obs_dict};
use crate::core::{Core, Source, Started, Stepped, Wants, Worlds};

/// An error as a Python `ValueError` (bad input is what most errors here are: a file, a field,
/// a value), with its whole chain of causes.
fn err(e: anyhow::Error) -> PyErr {
    PyValueError::new_err(format!("{e:#}"))
}

fn spec_from(env_spec: Option<String>) -> PyResult<EnvSpec> {
    match env_spec {
        Some(json) => {
            ieve_io::json::parse(&json, std::path::Path::new("env_spec")).map_err(|e| err(e.into()))
        }
        None => Ok(EnvSpec::default()),
    }
}

fn lock(m: &Mutex<Core>) -> PyResult<MutexGuard<'_, Core>> {
    m.lock()
        .map_err(|_| PyRuntimeError::new_err("the environment panicked earlier; make a new one"))
}

/// The reset's extra facts for Python.
fn started_info<'py>(py: Python<'py>, core: &Core, s: &Started) -> PyResult<Bound<'py, PyDict>> {
    let m = core.measures().map_err(err)?;
    let d = measures_dict(py, &m)?;
    let e = core.episode().map_err(err)?;
    d.set_item("episode_index", s.index)?;
    d.set_item("seed", s.seed)?;
    d.set_item("goal_hfov_deg", s.goal_hfov_deg)?;
    d.set_item("object_category", &e.object_category)?;
    d.set_item("start_geodesic_distance", e.info.geodesic_distance)?;
    Ok(d)
}

fn goal_array<'py>(py: Python<'py>, core: &Core, rgb: Vec<u8>) -> PyResult<Bound<'py, PyAny>> {
    let side = core.source.spec.goal_image_px as usize;
    let a = image(py, rgb, &[side, side, 3])?;
    policy::read_only(&a)?;
    Ok(a)
}

/// One IIN environment over an episode split (see the module docs).
#[pyclass(module = "ieve._ieve")]
struct Sim {
    core: Mutex<Core>,
    keys: Keys,
}

#[pymethods]
impl Sim {
    /// `episodes`: a split folder or `.json.gz` file; `scenes`: where `<scene>.glb` files are
    /// (else scene ids are paths); `env_spec`: `EnvSpec` as JSON (defaults: 1,000 steps, the
    /// IIN camera); `rgb`: render colour; `privileged`: ground-truth helpers.
    #[new]
    #[pyo3(signature = (episodes, scenes=None, env_spec=None, rgb=true, privileged=false))]
    fn new(
        py: Python<'_>,
        episodes: PathBuf,
        scenes: Option<PathBuf>,
        env_spec: Option<String>,
        rgb: bool,
        privileged: bool,
    ) -> PyResult<Self> {
        let spec = spec_from(env_spec)?;
        let wants = Wants { rgb, privileged };
        let core = py
            .detach(|| {
                let source = Arc::new(Source::read(&episodes, scenes.as_deref(), spec)?);
                Core::new(source, Arc::default(), wants)
            })
            .map_err(err)?;
        Ok(Sim {
            core: Mutex::new(core),
            keys: Keys { rgb, privileged },
        })
    }

    /// The environment's `EnvSpec`, as JSON.
    fn spec(&self) -> PyResult<String> {
        serde_json::to_string(&lock(&self.core)?.source.spec).map_err(|e| err(e.into()))
    }

    /// (scene_id, episode_id) of every episode, in run order.
    fn episodes(&self) -> PyResult<Vec<(String, String)>> {
        let core = lock(&self.core)?;
        Ok(core
            .source
            .episodes
            .iter()
            .map(|e| (e.scene_id.clone(), e.episode_id.clone()))
            .collect())
    }

    /// Index of the episode `episode_id` (in `scene_id`, where ids repeat across scenes).
    #[pyo3(signature = (episode_id, scene_id=None))]
    fn find(&self, episode_id: &str, scene_id: Option<&str>) -> PyResult<usize> {
        lock(&self.core)?
            .source
            .find(episode_id, scene_id)
            .map_err(err)
    }

    /// Starts episode `index`: (observation, goal image, info).
    fn reset<'py>(
        &self,
        py: Python<'py>,
        index: usize,
    ) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyAny>, Bound<'py, PyDict>)> {
        let mut guard = lock(&self.core)?;
        let core: &mut Core = &mut guard;
        let s = py.detach(|| core.reset(index)).map_err(err)?;
        let info = started_info(py, core, &s)?;
        let goal = goal_array(py, core, s.goal_rgb)?;
        Ok((obs_dict(py, s.observed, self.keys)?, goal, info))
    }

    /// One step: (observation, reward, terminated, truncated, info).
    #[expect(
        clippy::type_complexity,
        reason = "gymnasium's step tuple, spelled out for pyo3"
    )]
    fn step<'py>(
        &self,
        py: Python<'py>,
        action: [f32; 4],
    ) -> PyResult<(Bound<'py, PyDict>, f32, bool, bool, Bound<'py, PyDict>)> {
        let mut guard = lock(&self.core)?;
        let core: &mut Core = &mut guard;
        let s: Stepped = py.detach(|| core.step(action)).map_err(err)?;
        let info = measures_dict(py, &s.measures)?;
        info.set_item("collided", s.collided)?;
        Ok((
            obs_dict(py, s.observed, self.keys)?,
            s.reward,
            s.terminated,
            s.truncated,
            info,
        ))
    }

    /// Privileged: (geodesic distance to the goal in metres, the shortest-path action).
    fn oracle(&self) -> PyResult<(f32, [f32; 4])> {
        if !self.keys.privileged {
            return Err(PyValueError::new_err(
                "the geodesic helpers are privileged: construct the environment with \
                 privileged=True",
            ));
        }
        let o = lock(&self.core)?.oracle().map_err(err)?;
        Ok((o.geodesic_distance_m, o.shortest_path_action))
    }

    /// Privileged: the robot's true ((x, y, z) metres, yaw, camera pitch radians).
    fn state(&self) -> PyResult<([f32; 3], f32, f32)> {
        if !self.keys.privileged {
            return Err(PyValueError::new_err(
                "the true state is privileged: construct the environment with privileged=True",
            ));
        }
        lock(&self.core)?.state().map_err(err)
    }
}

/// N environments stepped in parallel (see the module docs).
#[pyclass(module = "ieve._ieve")]
struct VecSim {
    cores: Vec<Mutex<Core>>,
    keys: Keys,
}

#[pymethods]
impl VecSim {
    /// As [`Sim`], `num_envs` of them over the same episodes.
    #[new]
    #[pyo3(signature = (episodes, num_envs, scenes=None, env_spec=None, rgb=true, privileged=false))]
    fn new(
        py: Python<'_>,
        episodes: PathBuf,
        num_envs: usize,
        scenes: Option<PathBuf>,
        env_spec: Option<String>,
        rgb: bool,
        privileged: bool,
    ) -> PyResult<Self> {
        if num_envs == 0 {
            return Err(PyValueError::new_err("num_envs = 0: must be at least 1"));
        }
        let spec = spec_from(env_spec)?;
        let wants = Wants { rgb, privileged };
        let cores = py
            .detach(|| -> anyhow::Result<Vec<Mutex<Core>>> {
                let source = Arc::new(Source::read(&episodes, scenes.as_deref(), spec)?);
                let worlds = Arc::new(Worlds::default());
                (0..num_envs)
                    .map(|_| {
                        Ok(Mutex::new(Core::new(
                            Arc::clone(&source),
                            Arc::clone(&worlds),
                            wants,
                        )?))
                    })
                    .collect()
            })
            .map_err(err)?;
        Ok(VecSim {
            cores,
            keys: Keys { rgb, privileged },
        })
    }

    fn spec(&self) -> PyResult<String> {
        serde_json::to_string(&lock(&self.cores[0])?.source.spec).map_err(|e| err(e.into()))
    }

    /// Number of episodes in the source.
    fn episode_count(&self) -> PyResult<usize> {
        Ok(lock(&self.cores[0])?.source.episodes.len())
    }

    /// Steps every environment at once: environment `i` starts episode `resets[i]` when it is
    /// given (its action ignored), else applies `actions[i]`. Returns (stacked observations,
    /// goal images of the environments that reset (None for the others), rewards, terminated,
    /// truncated, infos (one dict per environment)).
    #[expect(
        clippy::type_complexity,
        reason = "gymnasium's step tuple, spelled out for pyo3"
    )]
    fn step<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f32>,
        resets: Vec<Option<usize>>,
    ) -> PyResult<(
        Bound<'py, PyDict>,
        Bound<'py, PyList>,
        Bound<'py, PyAny>,
        Bound<'py, PyAny>,
        Bound<'py, PyAny>,
        Bound<'py, PyList>,
    )> {
        let n = self.cores.len();
        let a = actions.as_array();
        if a.shape() != [n, 4] || resets.len() != n {
            return Err(PyValueError::new_err(format!(
                "actions of shape {:?} and {} resets for {n} environments: need ({n}, 4) and {n}",
                a.shape(),
                resets.len()
            )));
        }
        let rows_in: Vec<[f32; 4]> = (0..n)
            .map(|i| [a[[i, 0]], a[[i, 1]], a[[i, 2]], a[[i, 3]]])
            .collect();
        enum Out {
            Reset(Started),
            Step(Stepped),
        }
        let cam = lock(&self.cores[0])?.source.spec.camera;
        let mut batch = Batch::new(
            py,
            n,
            cam.height_px as usize,
            cam.width_px as usize,
            self.keys,
        )?;
        // One rayon task per environment (each holds its own renderer), writing its rows of
        // the batch; the GIL is released.
        let one = |(i, mut rows): (usize, Rows<'_>)| -> Result<Out, String> {
            let mut core = self.cores[i]
                .lock()
                .map_err(|_| format!("environment {i} panicked earlier"))?;
            let out = match resets[i] {
                Some(index) => core.reset(index).map(Out::Reset),
                None => core.step(rows_in[i]).map(Out::Step),
            }
            .map_err(|e| format!("environment {i}: {e:#}"))?;
            let observed = match &out {
                Out::Reset(s) => &s.observed,
                Out::Step(s) => &s.observed,
            };
            rows.fill(observed)
                .map_err(|e| format!("environment {i}: {e}"))?;
            Ok(out)
        };
        let rows = batch.rows();
        let outs: Vec<Result<Out, String>> = py.detach(|| {
            if n == 1 {
                // One environment on this thread.
                rows.into_iter().enumerate().map(one).collect()
            } else {
                rows.into_par_iter()
                    .enumerate()
                    .with_max_len(1)
                    .map(one)
                    .collect()
            }
        });
        let goals = PyList::empty(py);
        let infos = PyList::empty(py);
        let (mut reward, mut terminated, mut truncated) = (Vec::new(), Vec::new(), Vec::new());
        for (i, out) in outs.into_iter().enumerate() {
            let core = lock(&self.cores[i])?;
            match out.map_err(PyValueError::new_err)? {
                Out::Reset(s) => {
                    infos.append(started_info(py, &core, &s)?)?;
                    goals.append(goal_array(py, &core, s.goal_rgb)?)?;
                    reward.push(0.0f32);
                    terminated.push(false);
                    truncated.push(false);
                }
                Out::Step(s) => {
                    let info = measures_dict(py, &s.measures)?;
                    info.set_item("collided", s.collided)?;
                    infos.append(info)?;
                    goals.append(py.None())?;
                    reward.push(s.reward);
                    terminated.push(s.terminated);
                    truncated.push(s.truncated);
                }
            }
        }
        Ok((
            batch.finish()?,
            goals,
            PyArray1::from_vec(py, reward).into_any(),
            PyArray1::from_vec(py, terminated).into_any(),
            PyArray1::from_vec(py, truncated).into_any(),
            infos,
        ))
    }
}

/// `ieve perf sim`'s measurement (`ieve_sim::env::bench_steps`) in this process: steps/s of
/// `threads` environments on the split's first episode, free-running or in lockstep (the
/// Rust baseline of `python/benchmarks/throughput.py`).
#[pyfunction]
fn bench_steps(
    py: Python<'_>,
    episodes: PathBuf,
    threads: usize,
    steps: u32,
    lockstep: bool,
) -> PyResult<f64> {
    py.detach(|| -> anyhow::Result<f64> {
        let dataset = ieve_sim::episode::EpisodeDataset::read(&episodes)?;
        let e = dataset
            .episodes
            .first()
            .ok_or_else(|| anyhow::anyhow!("no episodes"))?;
        let goal = dataset.goal(e).ok_or_else(|| anyhow::anyhow!("no goal"))?;
        let spec = EnvSpec::default();
        let scene = ieve_scenes::load_scene(std::path::Path::new(&e.scene_id))?;
        let world = Arc::new(ieve_sim::env::World::new(scene, &spec)?);
        let b = ieve_sim::env::bench_steps(&world, &spec, e, goal, threads, steps, lockstep)?;
        Ok(b.steps_per_s)
    })
    .map_err(err)
}

#[pymodule]
fn _ieve(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(bench_steps, m)?)?;
    m.add_class::<Sim>()?;
    m.add_class::<VecSim>()?;
    m.add_class::<explore::MapExplore>()?;
    m.add_class::<explore::MapExploreVec>()?;
    m.add_function(wrap_pyfunction!(policy::evaluate, m)?)?;
    Ok(())
}
