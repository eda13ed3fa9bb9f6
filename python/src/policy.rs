//! `ieve.evaluate`: a user's Python policy as an [`Agent`] of the harness's runner, so it runs in
//! the same episode loop, writes the same records and report as `ieve bench run`, and can sit
//! in a suite beside IEVE and Mod-IIN.

use std::path::PathBuf;
use std::sync::Arc;

use ieve_agent::policy::{Agent, AgentError, EpisodeStart, Granted, Privileges};
use ieve_agent::reference::ShortestPathFollower;
use ieve_bench::agents::AgentSpec;
use ieve_bench::runner::{Outputs, RunOptions};
use ieve_bench::suite::Suite;
use ieve_scenes::Category;
use ieve_sim::env::Observations;
use ieve_sim::metrics::distance_to_goal;
use ieve_sim::physics::VelocityAction;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{Keys, image, obs_dict};
use crate::core::{Observed, Oracle, semantic, velocity_action};

/// One episode's agent: the Python policy made for it by the factory (`make()`), called with
/// the GIL held; everything else runs without it.
struct PolicyAgent {
    make: Arc<Py<PyAny>>,
    keys: Keys,
    policy: Option<Py<PyAny>>,
    goal: Option<Py<PyAny>>,
    table: Option<Vec<Option<Category>>>,
    follower: ShortestPathFollower,
}

/// What a policy evaluated with `privileged=True` is granted: ground-truth instances and
/// categories, the geodesic oracle.
fn privileges(keys: Keys) -> Privileges {
    Privileges {
        ground_truth_instances: keys.privileged,
        category_table: keys.privileged,
        goal_object_id: false,
        geodesic_oracle: keys.privileged,
    }
}

/// Marks a numpy array read-only (it is shared by every observation of an episode).
pub fn read_only(a: &Bound<'_, PyAny>) -> PyResult<()> {
    let kw = PyDict::new(a.py());
    kw.set_item("write", false)?;
    a.call_method("setflags", (), Some(&kw))?;
    Ok(())
}

fn py_err(e: PyErr) -> AgentError {
    AgentError(format!("policy: {e}"))
}

impl Agent for PolicyAgent {
    fn privileges(&self) -> Privileges {
        privileges(self.keys)
    }

    fn reset(&mut self, start: &EpisodeStart) -> Result<(), AgentError> {
        self.follower.reset(start)?;
        self.table = start.category_table.map(<[_]>::to_vec);
        let goal = start
            .goal_image
            .rgb
            .clone()
            .ok_or_else(|| AgentError("the goal image has no colour".into()))?;
        let side = start.goal_image.width as usize;
        Python::attach(|py| -> PyResult<()> {
            let policy = self.make.bind(py).call0()?;
            let goal = image(py, goal, &[side, side, 3])?;
            read_only(&goal)?;
            let info = PyDict::new(py);
            info.set_item("episode_id", start.episode_id)?;
            info.set_item("scene_id", start.scene_id)?;
            info.set_item("seed", start.seed)?;
            info.set_item("max_steps", start.max_steps)?;
            info.set_item("goal_hfov_deg", start.goal_hfov_deg)?;
            info.set_item("instance_imagegoal", &goal)?;
            policy.call_method1("reset", (info,))?;
            self.goal = Some(goal.unbind());
            self.policy = Some(policy.unbind());
            Ok(())
        })
        .map_err(py_err)
    }

    fn wants_rgb(&self) -> bool {
        self.keys.rgb
    }

    fn act(&mut self, obs: &Observations, granted: &Granted) -> Result<VelocityAction, AgentError> {
        let oracle = match (self.keys.privileged, granted.oracle) {
            (true, Some(o)) => {
                let a = self.follower.act(obs, granted)?;
                Some(Oracle {
                    geodesic_distance_m: distance_to_goal(o.field, o.state.position),
                    shortest_path_action: [
                        a.linear_velocity,
                        a.angular_velocity,
                        a.camera_pitch_velocity,
                        a.velocity_stop,
                    ],
                })
            }
            _ => None,
        };
        let semantic = match (&obs.instance, &self.table) {
            (Some(ids), Some(t)) => Some(semantic(ids, t)),
            _ => None,
        };
        let observed = Observed {
            obs: obs.clone(),
            semantic,
            oracle,
        };
        let action: [f32; 4] = Python::attach(|py| -> PyResult<[f32; 4]> {
            let d = obs_dict(py, observed, self.keys)?;
            if let Some(g) = &self.goal {
                d.set_item("instance_imagegoal", g.bind(py))?;
            }
            let policy = self
                .policy
                .as_ref()
                .ok_or_else(|| PyRuntimeError::new_err("act before reset"))?;
            policy.bind(py).call_method1("act", (d,))?.extract()
        })
        .map_err(py_err)?;
        velocity_action(action).map_err(|e| AgentError(format!("policy: {e}")))
    }
}

impl Drop for PolicyAgent {
    fn drop(&mut self) {
        // Python objects are released with the GIL held.
        if self.policy.is_some() || self.goal.is_some() {
            Python::attach(|_| {
                self.policy.take();
                self.goal.take();
            });
        }
    }
}

/// The variant name for a user's agent name: lower-case letters, digits and `-`.
fn slug(name: &str) -> String {
    let s: String = name
        .to_lowercase()
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '-' })
        .collect();
    let s = s.trim_matches('-').to_string();
    if s.is_empty() { "policy".into() } else { s }
}

/// Runs `make()`'s policies over the episodes into `out` (records, `summary.json`,
/// `report.md`); returns the summary's JSON. See `ieve.evaluate`.
#[pyfunction]
#[pyo3(signature = (make, name, episodes, out, scenes=None, limit=None, threads=None, privileged=false, rgb=true, env_spec=None, progress=false))]
#[expect(
    clippy::too_many_arguments,
    reason = "the keyword arguments of `ieve.evaluate`, one parameter each (pyo3)"
)]
pub fn evaluate(
    py: Python<'_>,
    make: Py<PyAny>,
    name: String,
    episodes: PathBuf,
    out: PathBuf,
    scenes: Option<PathBuf>,
    limit: Option<usize>,
    threads: Option<usize>,
    privileged: bool,
    rgb: bool,
    env_spec: Option<String>,
    progress: bool,
) -> PyResult<String> {
    let env = crate::spec_from(env_spec)?;
    let keys = Keys { rgb, privileged };
    let agent = AgentSpec::External {
        name: name.clone(),
        privileges: privileges(keys),
        records: None,
    };
    let description = format!("ieve.evaluate: {name}");
    let suite = Suite::single(&slug(&name), &name, description, &episodes, env, agent)
        .map_err(crate::err)?;
    let opts = RunOptions::single(
        suite,
        scenes,
        limit,
        threads,
        out.clone(),
        Outputs::default(),
    );
    let make = Arc::new(make);
    let factory = {
        let make = Arc::clone(&make);
        move || -> Result<Box<dyn Agent>, AgentError> {
            Ok(Box::new(PolicyAgent {
                make: Arc::clone(&make),
                keys,
                policy: None,
                goal: None,
                table: None,
                follower: Default::default(),
            }))
        }
    };
    let report = |p: &ieve_bench::runner::Progress| {
        if progress && p.done > 0 {
            eprintln!(
                "[ieve.evaluate] {name}: {}/{} episodes, {} successes (1 m), {} errors",
                p.done, p.total, p.successes, p.errors
            );
        }
    };
    py.detach(|| -> anyhow::Result<()> {
        ieve_bench::runner::run_with(&opts, Some(&factory), &report)?;
        ieve_bench::report::write_report(&out)?;
        Ok(())
    })
    .map_err(crate::err)?;
    std::fs::read_to_string(out.join("summary.json")).map_err(|e| {
        crate::err(anyhow::anyhow!(
            "reading {}: {e}",
            out.join("summary.json").display()
        ))
    })
}
