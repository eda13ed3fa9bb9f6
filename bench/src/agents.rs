//! The agents a suite can name ([`AgentSpec`], plain data: the one spelling of "which agent"),
//! what the agents of a variant share over a run ([`Prepared`]), and one episode's agent
//! ([`BuiltAgent`]). An [`AgentSpec::External`] agent is not built here: its caller supplies it
//! ([`ExternalAgents`]: `ieve.evaluate`'s Python policy), or a suite shows the records another
//! run folder holds.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use ieve_agent::global_policy::ExplorePolicy;
use ieve_agent::matching::{Matcher, MatcherSpec};
use ieve_agent::mod_iin::{ModIinAgent, ModIinConfig};
use ieve_agent::policy::{Agent, AgentError, Privileges};
use ieve_agent::reference::{RandomAgent, ShortestPathFollower};
use ieve_agent::segmenter::Segmenter;
use ieve_agent::{IeveAgent, IeveConfig};
use ieve_sim::env::EnvSpec;
use serde::{Deserialize, Serialize};

use crate::record::{self, EpisodeKey, EpisodeRecord, RunPlan};

/// Closed set of agents a variant runs, with their settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum AgentSpec {
    /// Follows the geodesic to the goal (privileged: an upper bound).
    ShortestPath,
    /// Uniform random velocities (a lower bound).
    Random,
    /// The IEVE agent (`ieve_agent::IeveAgent`); fields of `config` left out take their
    /// defaults.
    Ieve {
        #[serde(default)]
        config: IeveConfig,
    },
    /// The Mod-IIN baseline (`ieve_agent::mod_iin::ModIinAgent`).
    ModIin {
        #[serde(default)]
        config: ModIinConfig,
    },
    /// An agent from outside: a user's policy, run by `ieve.evaluate` (Python), which supplies
    /// one agent per episode ([`ExternalAgents`]); or, with `records`, the records of such a
    /// run shown as a row of this suite (its episodes are read, never run).
    External {
        /// The user's name for the agent.
        name: String,
        /// What it was granted beyond its sensors.
        #[serde(default)]
        privileges: Privileges,
        /// A single-agent run folder (`ieve.evaluate(out=…)`, `ieve run --out`), or one
        /// variant's folder in a suite's run folder (`runs/bench/eve-powered/eve`), whose
        /// `episodes.jsonl` this variant shows; its environment must be this variant's.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        records: Option<PathBuf>,
    },
}

/// Makes one episode's agent for [`AgentSpec::External`] variants without `records` (called on
/// the worker thread that runs the episode).
pub type ExternalAgents = dyn Fn() -> Result<Box<dyn Agent>, AgentError> + Sync;

/// What the agents of one variant share over a run (loaded once: the matcher's models, the
/// `onnx` perception's segmenter, the `rl` exploration policy).
#[derive(Clone, Debug, Default)]
pub struct Prepared {
    pub matcher: Option<Arc<Matcher>>,
    pub segmenter: Option<Arc<Segmenter>>,
    /// The learned exploration policy of `explore: rl`.
    pub explore: Option<Arc<ExplorePolicy>>,
    /// [`AgentSpec::External`] with `records`: the records of that folder, and the folder.
    pub imported: Option<(PathBuf, Arc<BTreeMap<EpisodeKey, EpisodeRecord>>)>,
}

impl AgentSpec {
    /// Checks the settings.
    pub fn validate(&self) -> anyhow::Result<()> {
        match self {
            AgentSpec::ShortestPath | AgentSpec::Random => Ok(()),
            AgentSpec::External { name, .. } if name.trim().is_empty() => {
                anyhow::bail!("external agent: name is empty")
            }
            AgentSpec::External { .. } => Ok(()),
            AgentSpec::Ieve { config } => Ok(config.validate("config")?),
            AgentSpec::ModIin { config } => config
                .validate()
                .map_err(|m| anyhow::anyhow!("config: {m}")),
        }
    }

    /// Checks the settings against the environment `env` they run in: the matcher's input
    /// (`input_scale` times the goal image and, for IEVE, the camera's view) stays within
    /// `ieve_agent::matching::MAX_INPUT_PIXELS`. Mod-IIN may downscale its views before
    /// matching; its views are checked when extracted.
    pub fn validate_in(&self, env: &EnvSpec) -> anyhow::Result<()> {
        let Some(spec) = self.matcher_spec() else {
            return Ok(());
        };
        let g = env.goal_image_px;
        let mut images = vec![("the goal image", g, g)];
        if let AgentSpec::Ieve { .. } = self {
            let c = &env.camera;
            images.push(("the camera's view", c.width_px, c.height_px));
        }
        for (what, w, h) in images {
            spec.input_size(w, h)
                .map_err(|e| anyhow::anyhow!("config.matcher.{e} ({what})"))?;
        }
        Ok(())
    }

    /// The matcher this agent needs, if any.
    fn matcher_spec(&self) -> Option<&MatcherSpec> {
        match self {
            AgentSpec::Ieve { config } if config.uses_matcher() => Some(&config.matcher),
            AgentSpec::ModIin { config } => Some(&config.matcher),
            _ => None,
        }
    }

    /// Loads what the variant's agents share (once per run, in the environment `env`); the
    /// error becomes every episode's of the variant.
    pub fn prepare(&self, env: &EnvSpec) -> Result<Prepared, String> {
        if let AgentSpec::External {
            records: Some(dir), ..
        } = self
        {
            return Ok(Prepared {
                imported: Some((dir.clone(), Arc::new(import_records(dir, env)?))),
                ..Prepared::default()
            });
        }
        let matcher = match self.matcher_spec() {
            Some(spec) => {
                Some(Arc::new(Matcher::new(spec).map_err(|e| {
                    format!("loading the {} matcher: {e}", spec.kind)
                })?))
            }
            None => None,
        };
        if let AgentSpec::Ieve { config } = self
            && let ieve_agent::config::OmegaSource::Synthetic { distributions } = &config.omega
        {
            ieve_agent::synthetic::OmegaDistributions::read(distributions)
                .map_err(|e| format!("synthetic ω: {e}"))?;
        }
        let segmenter = match self {
            AgentSpec::Ieve { config } => Segmenter::for_config(config),
            AgentSpec::ModIin { config } => Segmenter::for_mod_iin(config),
            _ => Ok(None),
        }
        .map_err(|e| format!("loading the onnx perception's segmentation model: {e}"))?;
        let explore = match self {
            AgentSpec::Ieve { config } => ExplorePolicy::for_config(config)
                .map_err(|e| format!("loading the rl exploration policy: {e}"))?,
            _ => None,
        };
        Ok(Prepared {
            matcher,
            segmenter,
            explore,
            imported: None,
        })
    }

    /// A fresh agent for one episode (agents seed themselves from the episode's start);
    /// `external` supplies [`AgentSpec::External`] agents.
    pub fn build(
        &self,
        prepared: &Prepared,
        external: Option<&ExternalAgents>,
    ) -> Result<BuiltAgent, AgentError> {
        Ok(match self {
            AgentSpec::External { name, .. } => match external {
                Some(make) => BuiltAgent::Reference(make()?),
                None => {
                    return Err(AgentError(format!(
                        "external agent {name}: no policy to run it (evaluate it with \
                         ieve.evaluate from Python, or name its run folder in `records`)"
                    )));
                }
            },
            AgentSpec::ShortestPath => {
                BuiltAgent::Reference(Box::new(ShortestPathFollower::default()))
            }
            AgentSpec::Random => BuiltAgent::Reference(Box::new(RandomAgent::default())),
            AgentSpec::Ieve { config } => BuiltAgent::Ieve(Box::new(IeveAgent::new(
                config.clone(),
                prepared.matcher.clone(),
                prepared.segmenter.clone(),
                prepared.explore.clone(),
            )?)),
            AgentSpec::ModIin { config } => {
                let matcher = prepared
                    .matcher
                    .clone()
                    .ok_or_else(|| AgentError("mod-iin: the matcher is not loaded".into()))?;
                BuiltAgent::ModIin(Box::new(
                    ModIinAgent::new(config.clone(), matcher)?
                        .with_segmenter(prepared.segmenter.clone()),
                ))
            }
        })
    }

    /// The name of the agent's kind, as a suite file spells it.
    pub fn kind_name(&self) -> &'static str {
        match self {
            AgentSpec::ShortestPath => "shortest-path",
            AgentSpec::Random => "random",
            AgentSpec::Ieve { .. } => "ieve",
            AgentSpec::ModIin { .. } => "mod-iin",
            AgentSpec::External { .. } => "external",
        }
    }

    /// Whether the agent is a reference (privileged or trivial) rather than a navigation agent.
    pub fn is_reference(&self) -> bool {
        matches!(self, AgentSpec::ShortestPath | AgentSpec::Random)
    }
}

/// One episode's agent: IEVE is kept by type for its own outputs (the per-step trace, the map).
pub enum BuiltAgent {
    Reference(Box<dyn Agent>),
    Ieve(Box<IeveAgent>),
    ModIin(Box<ModIinAgent>),
}

impl BuiltAgent {
    pub fn as_agent(&mut self) -> &mut dyn Agent {
        match self {
            BuiltAgent::Reference(a) => a.as_mut(),
            BuiltAgent::Ieve(a) => a.as_mut(),
            BuiltAgent::ModIin(a) => a.as_mut(),
        }
    }
}

/// The records of the single-agent run folder `dir` for an [`AgentSpec::External`] row, after
/// checking that it ran in the environment `env`.
fn import_records(
    dir: &Path,
    env: &EnvSpec,
) -> Result<BTreeMap<EpisodeKey, EpisodeRecord>, String> {
    let plan_path = dir.join("plan.json");
    // A variant's folder in a suite's run folder: the suite's plan is one level up.
    if !plan_path.exists()
        && let (Some(parent), Some(name)) = (dir.parent(), dir.file_name().and_then(|n| n.to_str()))
        && parent.join("plan.json").exists()
    {
        let suite_plan = parent.join("plan.json");
        let plan = RunPlan::read(&suite_plan).map_err(|e| format!("records: {e:#}"))?;
        let Some(v) = plan.suite.variant(name).filter(|_| plan.layout.is_suite()) else {
            return Err(format!(
                "records: {} has no variant {name:?}",
                suite_plan.display()
            ));
        };
        if v.env(&plan.suite.env) != *env {
            return Err(format!(
                "records: variant {name} of {} ran in another environment than this variant's \
                 (its suite.env, seen through its camera, differs)",
                suite_plan.display()
            ));
        }
        return record::read_variant_records(
            &plan.layout.episodes_file(parent, name),
            name,
            &v.fingerprint(&plan.suite.env),
        )
        .map_err(|e| format!("records: {e:#}"));
    }
    let plan = RunPlan::read(&plan_path).map_err(|e| format!("records: {e:#}"))?;
    if plan.layout.is_suite() {
        return Err(format!(
            "records: {} is a suite's run folder; name one variant's folder in it \
             ({}/<variant>) or a single-agent folder",
            dir.display(),
            dir.display()
        ));
    }
    if plan.suite.env != *env {
        return Err(format!(
            "records: {} ran in another environment than this suite's (its plan.json's \
             suite.env differs)",
            plan_path.display()
        ));
    }
    let v = &plan.suite.variants[0];
    record::read_variant_records(
        &plan.layout.episodes_file(dir, &v.name),
        &v.name,
        &v.fingerprint(&plan.suite.env),
    )
    .map_err(|e| format!("records: {e:#}"))
}
