//! The agents a suite can name ([`AgentSpec`], plain data: the one spelling of "which agent"),
//! what the agents of a variant share over a run ([`Prepared`]), and one episode's agent
//! ([`BuiltAgent`]).

use std::sync::Arc;

use ieve_agent::matching::{Matcher, MatcherSpec};
use ieve_agent::mod_iin::{ModIinAgent, ModIinConfig};
use ieve_agent::policy::{Agent, AgentError};
use ieve_agent::reference::{RandomAgent, ShortestPathFollower};
use ieve_agent::segmenter::Segmenter;
use ieve_agent::{IeveAgent, IeveConfig};
use serde::{Deserialize, Serialize};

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
}

/// What the agents of one variant share over a run (loaded once: the matcher's models, the
/// `onnx` perception's segmenter).
#[derive(Clone, Debug, Default)]
pub struct Prepared {
    pub matcher: Option<Arc<Matcher>>,
    pub segmenter: Option<Arc<Segmenter>>,
}

impl AgentSpec {
    /// Checks the settings.
    pub fn validate(&self) -> anyhow::Result<()> {
        match self {
            AgentSpec::ShortestPath | AgentSpec::Random => Ok(()),
            AgentSpec::Ieve { config } => Ok(config.validate("config")?),
            AgentSpec::ModIin { config } => config
                .validate()
                .map_err(|m| anyhow::anyhow!("config: {m}")),
        }
    }

    /// The matcher this agent needs, if any.
    fn matcher_spec(&self) -> Option<&MatcherSpec> {
        match self {
            AgentSpec::Ieve { config } if config.uses_matcher() => Some(&config.matcher),
            AgentSpec::ModIin { config } => Some(&config.matcher),
            _ => None,
        }
    }

    /// Loads what the variant's agents share (once per run); the error becomes every
    /// episode's of the variant.
    pub fn prepare(&self) -> Result<Prepared, String> {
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
            AgentSpec::Ieve { config } => Segmenter::for_config(config)
                .map_err(|e| format!("loading the onnx perception's segmentation model: {e}"))?,
            _ => None,
        };
        Ok(Prepared { matcher, segmenter })
    }

    /// A fresh agent for one episode (agents seed themselves from the episode's start).
    pub fn build(&self, prepared: &Prepared) -> Result<BuiltAgent, AgentError> {
        Ok(match self {
            AgentSpec::ShortestPath => {
                BuiltAgent::Reference(Box::new(ShortestPathFollower::default()))
            }
            AgentSpec::Random => BuiltAgent::Reference(Box::new(RandomAgent::default())),
            AgentSpec::Ieve { config } => BuiltAgent::Ieve(Box::new(IeveAgent::new(
                config.clone(),
                prepared.matcher.clone(),
                prepared.segmenter.clone(),
            )?)),
            AgentSpec::ModIin { config } => {
                let matcher = prepared
                    .matcher
                    .clone()
                    .ok_or_else(|| AgentError("mod-iin: the matcher is not loaded".into()))?;
                BuiltAgent::ModIin(Box::new(ModIinAgent::new(config.clone(), matcher)?))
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
