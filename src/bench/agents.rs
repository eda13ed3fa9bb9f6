//! The agents a suite can name ([`AgentSpec`], plain data) and the probe the runner wraps them
//! in ([`Recorder`]): it records the trajectory, the decision mode of every step and where the
//! time went, while the episode loop itself stays `ieve_sim::baselines::run_episode`.

use std::sync::Arc;
use std::time::Instant;

use ieve_agent::matching::{Matcher, MatcherSpec};
use ieve_agent::mod_iin::{ModIinAgent, ModIinConfig};
use ieve_agent::segmenter::Segmenter;
use ieve_agent::switch::StepDecision;
use ieve_agent::{IeveAgent, IeveConfig};

use ieve_sim::baselines::{
    Agent, AgentError, EpisodeStart, Privileges, RandomAgent, ShortestPathFollower,
};
use ieve_sim::env::{Env, EnvTimings, Observations};
use ieve_sim::physics::VelocityAction;
use serde::{Deserialize, Serialize};

use super::record::{Cost, Mode, ModeSecs, ModeSteps};
use super::taxonomy::Tracer;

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

    /// A fresh agent for one episode (`seed`: the episode's, from
    /// `ieve_sim::baselines::episode_seed`; agents with `reset` take it from there).
    pub fn build(&self, prepared: &Prepared, seed: u64) -> Result<Box<dyn BenchAgent>, AgentError> {
        Ok(match self {
            AgentSpec::ShortestPath => Box::new(ShortestPathFollower::default()),
            AgentSpec::Random => Box::new(RandomAgent::new(seed)),
            AgentSpec::Ieve { config } => Box::new(IeveAgent::new(
                config.clone(),
                prepared.matcher.clone(),
                prepared.segmenter.clone(),
            )?),
            AgentSpec::ModIin { config } => {
                let matcher = prepared
                    .matcher
                    .clone()
                    .ok_or_else(|| AgentError("mod-iin: the matcher is not loaded".into()))?;
                Box::new(ModIinAgent::new(config.clone(), matcher)?)
            }
        })
    }

    /// Whether the agent is a reference (privileged or trivial) rather than a navigation agent.
    pub fn is_reference(&self) -> bool {
        matches!(self, AgentSpec::ShortestPath | AgentSpec::Random)
    }
}

/// Time an agent spent inside itself, seconds (wall clock).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AgentCost {
    pub mapping_secs: f64,
    pub planning_secs: f64,
    pub matching_secs: f64,
    pub perception_secs: f64,
}

/// An [`Agent`] that can also say which mode its last action was decided in and where its
/// time went (both optional).
pub trait BenchAgent: Agent {
    /// The mode of the action last returned by `act` (`None` for agents without modes).
    fn mode(&self) -> Option<Mode> {
        None
    }
    /// Time spent so far this episode, by part.
    fn cost(&self) -> AgentCost {
        AgentCost::default()
    }
    /// What the last action decided about which object (agents with decisions only).
    fn decision(&self) -> Option<StepDecision> {
        None
    }
}

impl BenchAgent for ShortestPathFollower {}
impl BenchAgent for RandomAgent {}

fn mode_of(m: ieve_agent::switch::Mode) -> Mode {
    match m {
        ieve_agent::switch::Mode::Explore => Mode::Explore,
        ieve_agent::switch::Mode::Verify => Mode::Verify,
        ieve_agent::switch::Mode::Exploit => Mode::Exploit,
        ieve_agent::switch::Mode::Unstuck => Mode::Recover,
    }
}

fn cost_of(c: ieve_agent::agent::AgentCost) -> AgentCost {
    AgentCost {
        mapping_secs: c.mapping_secs,
        planning_secs: c.planning_secs,
        matching_secs: c.matching_secs,
        perception_secs: c.perception_secs,
    }
}

impl BenchAgent for ModIinAgent {
    fn mode(&self) -> Option<Mode> {
        self.last_mode().map(mode_of)
    }
    fn cost(&self) -> AgentCost {
        cost_of(ModIinAgent::cost(self))
    }
    fn decision(&self) -> Option<StepDecision> {
        self.last_decision()
    }
}

impl BenchAgent for IeveAgent {
    fn mode(&self) -> Option<Mode> {
        self.last_mode().map(mode_of)
    }
    fn cost(&self) -> AgentCost {
        cost_of(IeveAgent::cost(self))
    }
    fn decision(&self) -> Option<StepDecision> {
        self.last_decision()
    }
}

/// Wraps an agent for one episode: records the agent's position before every action (and
/// whatever the agent says about its mode and decisions, the latter resolved by a [`Tracer`])
/// and times the agent's calls.
pub struct Recorder<'a> {
    inner: &'a mut dyn BenchAgent,
    /// Top-down `[x, z]` positions, metres, one per action (the start first).
    pub trajectory_xz_m: Vec<[f32; 2]>,
    pub modes: ModeSteps,
    pub saw_mode: bool,
    /// Time inside the agent's `reset` and `act`.
    pub agent_secs: f64,
    /// The environment's render / physics split as of the last action.
    pub env_timings: EnvTimings,
    /// Wall time by the mode of the action it served (see [`ModeSecs`]).
    pub mode_secs: ModeSecs,
    /// The failure taxonomy's trace, when the harness knows the goal's instances.
    pub tracer: Option<Tracer>,
    last: Option<(Instant, Mode)>,
}

impl<'a> Recorder<'a> {
    pub fn new(inner: &'a mut dyn BenchAgent, tracer: Option<Tracer>) -> Self {
        Recorder {
            inner,
            trajectory_xz_m: Vec::new(),
            modes: ModeSteps::default(),
            saw_mode: false,
            agent_secs: 0.0,
            env_timings: EnvTimings::default(),
            mode_secs: ModeSecs::default(),
            tracer,
            last: None,
        }
    }

    /// Where the time of an episode lasting `total_secs` went.
    pub fn cost(&self, total_secs: f64) -> Cost {
        let a = self.inner.cost();
        Cost {
            total_secs,
            render_secs: self.env_timings.render_secs,
            physics_secs: self.env_timings.physics_secs,
            mapping_secs: a.mapping_secs,
            planning_secs: a.planning_secs,
            matching_secs: a.matching_secs,
            perception_secs: a.perception_secs,
            mode_secs: self.saw_mode.then_some(self.mode_secs),
        }
    }

    fn observe(&mut self, env: &Env) {
        let p = env.state().position;
        self.trajectory_xz_m.push([p.x, p.z]);
        self.env_timings = env.timings();
        if let Some(t) = &mut self.tracer {
            t.observe(env.start_state(), &env.instance_ids());
        }
        // The step just simulated served the previous action's mode.
        if let Some((end, m)) = self.last {
            self.mode_secs.add(m, end.elapsed().as_secs_f64());
        }
    }

    fn after_act(&mut self, started: Instant) {
        let secs = started.elapsed().as_secs_f64();
        self.agent_secs += secs;
        if let Some(t) = &mut self.tracer {
            t.decided(self.inner.decision());
        }
        if let Some(m) = self.inner.mode() {
            self.modes.add(m);
            self.mode_secs.add(m, secs);
            self.saw_mode = true;
            self.last = Some((Instant::now(), m));
        }
    }
}

impl Agent for Recorder<'_> {
    fn privileges(&self) -> Privileges {
        self.inner.privileges()
    }
    fn reset(&mut self, start: &EpisodeStart) -> Result<(), AgentError> {
        let started = Instant::now();
        let r = self.inner.reset(start);
        self.agent_secs += started.elapsed().as_secs_f64();
        r
    }
    fn wants_rgb(&self) -> bool {
        self.inner.wants_rgb()
    }
    fn act(&mut self, env: &Env, obs: &Observations) -> VelocityAction {
        self.observe(env);
        let started = Instant::now();
        let a = self.inner.act(env, obs);
        self.after_act(started);
        a
    }
    fn try_act(&mut self, env: &Env, obs: &Observations) -> Result<VelocityAction, AgentError> {
        self.observe(env);
        let started = Instant::now();
        let a = self.inner.try_act(env, obs);
        self.after_act(started);
        a
    }
}
