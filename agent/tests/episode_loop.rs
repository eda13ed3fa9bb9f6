//! The episode loop and the reference agents on the committed smoke episodes: the shortest-path
//! follower solves them through the geodesic oracle it is granted, an agent that does not ask is
//! granted nothing, an observer that wants colour gets it without the agent getting it, and the
//! random agent's run depends only on the episode (its seed).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use ieve_agent::episode_loop::{NoObserver, Observer, StepReport, run_episode};
use ieve_agent::policy::{Agent, AgentError, Granted};
use ieve_agent::reference::{RandomAgent, ShortestPathFollower};
use ieve_sim::env::{EnvSpec, Observations, World};
use ieve_sim::episode::EpisodeDataset;
use ieve_sim::metrics::{EpisodeResult, Summary};
use ieve_sim::physics::VelocityAction;
use ieve_sim::render::{Renderer, RendererOptions};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Runs `make()`'s agent over the smoke episodes of smoke-000.
fn run_smoke_000(
    spec: &EnvSpec,
    mut make: impl FnMut() -> Box<dyn Agent>,
    observer: &mut dyn Observer,
) -> Vec<EpisodeResult> {
    let data = EpisodeDataset::read(repo().join("scenes/smoke/episodes/smoke")).unwrap();
    let mut renderer = Renderer::new(&RendererOptions::default()).expect("a wgpu adapter");
    let scene = "scenes/smoke/smoke-000.glb";
    let world =
        Arc::new(World::new(ieve_scenes::load_scene(&repo().join(scene)).unwrap(), spec).unwrap());
    let gpu = Arc::new(renderer.upload(&world.scene).unwrap());
    let mut out = Vec::new();
    for e in data
        .episodes
        .iter()
        .filter(|e| e.scene_id.ends_with("smoke-000.glb"))
    {
        let goal = data.goal(e).unwrap();
        let mut agent = make();
        out.push(run_episode(
            &world,
            &gpu,
            spec,
            &mut renderer,
            e,
            goal,
            agent.as_mut(),
            observer,
        ));
    }
    assert!(!out.is_empty());
    out
}

#[test]
fn the_follower_solves_the_smoke_episodes_through_its_oracle() {
    let results = run_smoke_000(
        &EnvSpec::default(),
        || Box::new(ShortestPathFollower::default()),
        &mut NoObserver,
    );
    for r in &results {
        assert!(r.error.is_none(), "{r:?}");
    }
    let s = Summary::from_results(&results);
    assert!(s.success >= 0.99 && s.spl >= 0.9, "{s:?}");
}

/// Runs the first smoke episode with `agent`, watched by `observer`.
fn run_first_smoke_episode(
    spec: &EnvSpec,
    agent: &mut dyn Agent,
    observer: &mut dyn Observer,
) -> EpisodeResult {
    let data = EpisodeDataset::read(repo().join("scenes/smoke/episodes/smoke")).unwrap();
    let mut renderer = Renderer::new(&RendererOptions::default()).expect("a wgpu adapter");
    let world = Arc::new(
        World::new(
            ieve_scenes::load_scene(&repo().join("scenes/smoke/smoke-000.glb")).unwrap(),
            spec,
        )
        .unwrap(),
    );
    let gpu = Arc::new(renderer.upload(&world.scene).unwrap());
    let e = &data.episodes[0];
    run_episode(
        &world,
        &gpu,
        spec,
        &mut renderer,
        e,
        data.goal(e).unwrap(),
        agent,
        observer,
    )
}

/// Drives straight on and records what the loop handed it.
#[derive(Default)]
struct Witness {
    steps: u32,
    with_rgb: u32,
    granted_oracle: u32,
}

impl Agent for Witness {
    fn act(&mut self, obs: &Observations, granted: &Granted) -> Result<VelocityAction, AgentError> {
        self.steps += 1;
        self.with_rgb += obs.rgb.is_some() as u32;
        self.granted_oracle += granted.oracle.is_some() as u32;
        Ok(VelocityAction {
            velocity_stop: -1.0,
            ..VelocityAction::default()
        })
    }
}

/// Wants colour every step; counts the steps it saw and those with colour.
#[derive(Default)]
struct Frames {
    steps: u32,
    with_rgb: u32,
    started: u32,
}

impl Observer for Frames {
    fn wants_rgb(&self) -> bool {
        true
    }
    fn started(&mut self, _env: &ieve_sim::env::Env, _reset_secs: f64) {
        self.started += 1;
    }
    fn step(&mut self, s: &StepReport) -> Result<(), String> {
        self.steps += 1;
        self.with_rgb += s.obs.rgb.is_some() as u32;
        assert_eq!(s.step + 1, self.steps);
        Ok(())
    }
}

#[test]
fn an_agent_gets_only_what_it_asked_for_and_the_observer_what_it_wants() {
    let spec = EnvSpec {
        max_steps: 4,
        ..EnvSpec::default()
    };
    let mut seen = Vec::new();
    let mut frames = Frames::default();
    let mut w = Witness::default();
    let r = run_first_smoke_episode(&spec, &mut w, &mut frames);
    assert!(r.error.is_none(), "{r:?}");
    seen.push((w.steps, w.with_rgb, w.granted_oracle));
    // Colour only on the first observation (the agent never asked), no oracle; the observer
    // saw colour every step.
    assert_eq!(seen, [(4, 1, 0)]);
    assert_eq!((frames.started, frames.steps, frames.with_rgb), (1, 4, 4));
}

#[test]
fn the_random_agent_depends_only_on_the_episode() {
    let spec = EnvSpec {
        max_steps: 40,
        ..EnvSpec::default()
    };
    let strip = |rs: Vec<EpisodeResult>| -> Vec<EpisodeResult> {
        rs.iter().map(EpisodeResult::without_wall_clock).collect()
    };
    let a = strip(run_smoke_000(
        &spec,
        || Box::new(RandomAgent::default()),
        &mut NoObserver,
    ));
    let b = strip(run_smoke_000(
        &spec,
        || Box::new(RandomAgent::default()),
        &mut NoObserver,
    ));
    assert_eq!(a, b);
    // Different episodes move differently (the seed is the episode's).
    assert!(
        a.windows(2)
            .any(|w| w[0].path_length_m != w[1].path_length_m),
        "{a:?}"
    );
}

/// Asks for the colour of every other frame only once it has seen the frame (never in
/// advance); keeps a hash of each colour it got.
#[derive(Default)]
struct OnDemand {
    steps: u32,
    colour: Vec<(u32, u64)>,
}

impl Agent for OnDemand {
    fn wants_rgb_now(&mut self, _obs: &Observations) -> Result<bool, AgentError> {
        Ok(self.steps % 2 == 1)
    }
    fn act(
        &mut self,
        obs: &Observations,
        _granted: &Granted,
    ) -> Result<VelocityAction, AgentError> {
        if let Some(rgb) = &obs.rgb {
            self.colour.push((self.steps, ieve_io::fnv1a64(rgb)));
        }
        self.steps += 1;
        Ok(VelocityAction {
            angular_velocity: 0.5,
            velocity_stop: -1.0,
            ..VelocityAction::default()
        })
    }
}

#[test]
fn colour_asked_for_after_the_frame_is_rendered_for_that_frame() {
    let spec = EnvSpec {
        max_steps: 6,
        ..EnvSpec::default()
    };
    let run = |observer: &mut dyn Observer| {
        let mut agent = OnDemand::default();
        let r = run_first_smoke_episode(&spec, &mut agent, observer);
        assert!(r.error.is_none(), "{r:?}");
        agent.colour
    };
    let rendered_now = run(&mut NoObserver);
    // The first frame always has colour; then the frames it asked for, and only those.
    let steps: Vec<u32> = rendered_now.iter().map(|(s, _)| *s).collect();
    assert_eq!(steps, [0, 1, 3, 5]);
    // The same pixels as the colour an observer had rendered with the frame.
    let mut frames = Frames::default();
    let with_frame = run(&mut frames);
    assert_eq!(rendered_now, with_frame);
    assert_eq!(frames.with_rgb, 6);
}
