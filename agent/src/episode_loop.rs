//! The episode loop: reset the environment, hand the agent its start and then, every step, its
//! observations and granted privileges; step the environment with its action; report each step
//! to an [`Observer`] (the harness's records, frame writers and traces are observers, so the
//! agent never sees what they see).

use std::sync::Arc;
use std::time::Instant;

use ieve_sim::env::{Env, EnvError, EnvSpec, EnvTimings, Observations, World};
use ieve_sim::episode::{Episode, Goal};
use ieve_sim::metrics::EpisodeResult;
use ieve_sim::physics::{RobotState, VelocityAction};
use ieve_sim::render::{GpuScene, Renderer};

use crate::policy::{Agent, AgentStatus, EpisodeStart, GeodesicOracle, Granted, episode_seed};

/// One step as the harness sees it, reported after the agent acted and before the environment
/// applies the action.
pub struct StepReport<'a> {
    /// The environment (ground truth: for the harness's bookkeeping only).
    pub env: &'a Env,
    /// What the step's observation held (colour too when an observer asked for it).
    pub obs: &'a Observations,
    /// Steps taken before this action.
    pub step: u32,
    /// The robot's true state when the agent acted.
    pub state: RobotState,
    /// The environment's render / physics time so far.
    pub timings: EnvTimings,
    /// The action, or `None` when the agent failed this step.
    pub action: Option<&'a VelocityAction>,
    /// The agent's mode, decision and cost after acting.
    pub status: AgentStatus,
    /// Wall time of this `act` call, and of the environment step that produced `obs` (0 for
    /// the first observation), seconds.
    pub act_secs: f64,
    pub env_step_secs: f64,
}

/// Watches an episode. Every method has a default that does nothing.
pub trait Observer {
    /// Whether the observer needs colour every step (rendered for it; the agent still gets
    /// colour only when it asks).
    fn wants_rgb(&self) -> bool {
        false
    }
    /// After the agent's `reset`, which took `reset_secs`.
    fn started(&mut self, _env: &Env, _reset_secs: f64) {}
    /// After every `act`; an error ends the episode as errored with this message.
    fn step(&mut self, _s: &StepReport) -> Result<(), String> {
        Ok(())
    }
}

/// The observer that watches nothing.
pub struct NoObserver;
impl Observer for NoObserver {}

/// Runs one episode to its end. Failures are returned as an errored result (the batch goes on).
///
/// The agent is granted the privileges it asks for: `spec.ground_truth_instances` is turned on
/// for agents that need it, the goal image's ids are cleared for those that do not, the
/// geodesic oracle is handed in only when asked for.
#[expect(
    clippy::too_many_arguments,
    reason = "the world, renderer, episode, agent and observer of one episode, each borrowed separately"
)]
pub fn run_episode(
    world: &Arc<World>,
    gpu: &Arc<GpuScene>,
    spec: &EnvSpec,
    renderer: &mut Renderer,
    episode: &Episode,
    goal: &Goal,
    agent: &mut dyn Agent,
    observer: &mut dyn Observer,
) -> EpisodeResult {
    let privileges = agent.privileges();
    let mut spec = spec.clone();
    spec.ground_truth_instances |= privileges.ground_truth_instances;
    let table = privileges
        .category_table
        .then(|| world.scene.annotation.category_table());
    let mut run = |renderer: &mut Renderer| -> Result<EpisodeResult, EnvError> {
        let (mut env, mut obs, mut goal_image) =
            Env::reset(world, gpu, &spec, renderer, episode, goal)?;
        if !privileges.ground_truth_instances {
            goal_image.instance.clear();
        }
        let failed = |message: String, step: u32| EnvError::Episode {
            episode: episode.episode_id.clone(),
            message: format!("agent, step {step}: {message}"),
        };
        let hfov = episode
            .goal_image(goal)
            .map(|g| g.hfov)
            .unwrap_or(spec.camera.hfov_deg);
        let start = EpisodeStart {
            episode_id: &episode.episode_id,
            scene_id: &episode.scene_id,
            goal_image: &goal_image,
            goal_hfov_deg: hfov,
            camera: &spec.camera,
            embodiment: &spec.embodiment,
            max_steps: spec.max_steps,
            category_table: table.as_deref(),
            goal_object_id: privileges.goal_object_id.then_some(goal.object_id),
            seed: episode_seed(&episode.scene_id, &episode.episode_id),
        };
        let started = Instant::now();
        agent.reset(&start).map_err(|e| failed(e.to_string(), 0))?;
        observer.started(&env, started.elapsed().as_secs_f64());
        // The first observation always has colour; later ones when the agent asked.
        let mut agent_wants_rgb = true;
        let mut env_step_secs = 0.0;
        while !env.is_done() {
            let mut hidden_rgb = if agent_wants_rgb {
                None
            } else {
                obs.rgb.take()
            };
            // Colour the agent did not foresee needing (a candidate's first frame): shown if
            // an observer had it rendered, else rendered now for the same pose.
            if obs.rgb.is_none()
                && agent
                    .wants_rgb_now(&obs)
                    .map_err(|e| failed(e.to_string(), env.steps()))?
            {
                obs.rgb = match hidden_rgb.take() {
                    Some(rgb) => Some(rgb),
                    None => Some(env.render_rgb(renderer)?),
                };
            }
            let granted = Granted {
                oracle: privileges.geodesic_oracle.then(|| GeodesicOracle {
                    state: env.state(),
                    field: env.goal_field(),
                }),
            };
            let started = Instant::now();
            let action = agent.act(&obs, &granted);
            let act_secs = started.elapsed().as_secs_f64();
            if hidden_rgb.is_some() {
                obs.rgb = hidden_rgb;
            }
            let report = StepReport {
                env: &env,
                obs: &obs,
                step: env.steps(),
                state: env.state(),
                timings: env.timings(),
                action: action.as_ref().ok(),
                status: agent.status(),
                act_secs,
                env_step_secs,
            };
            let watched = observer.step(&report);
            let a = action.map_err(|e| failed(e.to_string(), env.steps()))?;
            watched.map_err(|e| failed(e, env.steps()))?;
            agent_wants_rgb = agent.wants_rgb();
            let started = Instant::now();
            obs = env
                .step(renderer, &a, agent_wants_rgb || observer.wants_rgb())?
                .0;
            env_step_secs = started.elapsed().as_secs_f64();
        }
        Ok(env.finish())
    };
    run(renderer).unwrap_or_else(|e| {
        EpisodeResult::errored(&episode.episode_id, &episode.scene_id, e.to_string())
    })
}
