//! What the harness watches of an episode, as [`Observer`]s of the episode loop: the record's
//! trajectory, modes, cost and decision trace ([`RecordObserver`]), and every step's colour
//! frame ([`FrameWriter`]). The agent never sees either.

use std::path::PathBuf;

use ieve_agent::AgentCost;
use ieve_agent::episode_loop::{Observer, StepReport};
use ieve_sim::env::{Env, EnvTimings};

use crate::record::{Cost, ModeSecs, ModeSteps};
use crate::taxonomy::Tracer;

/// Records the agent's position at every action (the start first), the mode of every action,
/// where the time went and, with a [`Tracer`], the decisions resolved against the ground truth.
pub struct RecordObserver {
    /// Top-down `[x, z]` positions, metres, one per action (the start first).
    pub trajectory_xz_m: Vec<[f32; 2]>,
    pub modes: ModeSteps,
    pub saw_mode: bool,
    /// The environment's render / physics split as of the last action.
    pub env_timings: EnvTimings,
    /// The agent's cost as of its last action.
    pub agent_cost: AgentCost,
    /// Wall time by the mode of the action it served (see [`ModeSecs`]).
    pub mode_secs: ModeSecs,
    /// The failure taxonomy's trace, when the harness knows the goal's instances.
    pub tracer: Option<Tracer>,
    last_mode: Option<ieve_agent::switch::Mode>,
}

impl RecordObserver {
    pub fn new(tracer: Option<Tracer>) -> Self {
        RecordObserver {
            trajectory_xz_m: Vec::new(),
            modes: ModeSteps::default(),
            saw_mode: false,
            env_timings: EnvTimings::default(),
            agent_cost: AgentCost::default(),
            mode_secs: ModeSecs::default(),
            tracer,
            last_mode: None,
        }
    }

    /// Where the time of an episode lasting `total_secs` went.
    pub fn cost(&self, total_secs: f64) -> Cost {
        let a = self.agent_cost;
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
}

impl Observer for RecordObserver {
    fn step(&mut self, s: &StepReport) -> Result<(), String> {
        let p = s.state.position;
        self.trajectory_xz_m.push([p.x, p.z]);
        self.env_timings = s.timings;
        self.agent_cost = s.status.cost;
        if let Some(t) = &mut self.tracer {
            t.observe(s.env.start_state(), &s.env.instance_ids());
            t.decided(s.status.decision);
        }
        // The environment step that produced this observation served the previous mode.
        if let Some(m) = self.last_mode {
            self.mode_secs.add(m, s.env_step_secs);
        }
        if let Some(m) = s.status.mode {
            self.modes.add(m);
            self.mode_secs.add(m, s.act_secs);
            self.saw_mode = true;
            self.last_mode = Some(m);
        }
        Ok(())
    }
}

/// Writes each step's colour frame as `<dir>/<step:04>.png` (colour is rendered every step for
/// it; the agent still gets colour only when it asks).
pub struct FrameWriter {
    dir: PathBuf,
}

impl FrameWriter {
    pub fn new(dir: PathBuf) -> Self {
        FrameWriter { dir }
    }
}

impl Observer for FrameWriter {
    fn wants_rgb(&self) -> bool {
        true
    }

    fn step(&mut self, s: &StepReport) -> Result<(), String> {
        let path = self.dir.join(format!("{:04}.png", s.step));
        let Some(rgb) = &s.obs.rgb else {
            return Ok(());
        };
        ieve_io::png::write(
            &path,
            s.obs.width,
            s.obs.height,
            ieve_io::png::Pixels::Rgb8(rgb),
        )
        .map_err(|e| format!("writing frames: {e}"))
    }
}

/// Two observers watching the same episode.
pub struct Both<'a>(pub &'a mut dyn Observer, pub &'a mut dyn Observer);

impl Observer for Both<'_> {
    fn wants_rgb(&self) -> bool {
        self.0.wants_rgb() || self.1.wants_rgb()
    }
    fn started(&mut self, env: &Env, reset_secs: f64) {
        self.0.started(env, reset_secs);
        self.1.started(env, reset_secs);
    }
    fn step(&mut self, s: &StepReport) -> Result<(), String> {
        self.0.step(s)?;
        self.1.step(s)
    }
}
