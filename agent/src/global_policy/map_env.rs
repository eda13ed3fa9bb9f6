//! The map-level environment the global policy is trained in (issue 20): an IIN episode's start
//! and goal category in a house, the agent's [`SemanticMap`] filled from the house's geometry
//! instead of rendered depth, and the agent's own planner and motion rules walking each
//! long-term goal for `local_steps` steps.
//!
//! What the camera would see, from geometry: every step a fan of rays (the head camera's
//! horizontal field of view, half a cell apart at the vision range) walks the map cells from
//! the agent outwards. Each cell a ray reaches is explored; a cell whose navigation-grid cell
//! holds geometry in the agent's slab is an obstacle; a cell inside the footprint of a
//! goal-category object's box gets that category. A ray stops at a cell that blocks the view:
//! one where a triangle that starts below the camera reaches within `see_over_margin_m` of its
//! height (walls, wardrobes and door frames stop it; beds, tables, counters and chairs are seen
//! over, cabinets above the camera seen under), or a cell with neither floor nor geometry
//! (outside the house). Bare floor nearer
//! than the lower edge of the view (the camera held at the planner's pitch, −20°: 1.2 m for
//! the Stretch) is not seen; geometry there is. The body's disk
//! and the trajectory are marked as the agent marks them ([`SemanticMap::mark_agent`]).
//!
//! Motion: the agent's planner ([`crate::planner`], on the map so far, unexplored optimistic)
//! and steering (turn in place beyond the turn threshold, else 0.25 m forward) as in the IEVE
//! agent, except that the distance field is marched once per decision and followed down for
//! its later steps (again after a collision) where the agent marches it every step: marching
//! is most of a decision's cost. The step is carried out on the navigation grid — turn, then move forward in samples
//! of half a cell, stopping at the last sample whose cell is navigable (no sliding). A short
//! move is a collision, which the agent's collision map records as it does in the simulator.
//!
//! Simplifications against the rendered [`ieve_sim::env::Env`] (their maps' agreement is
//! tested in `agent/tests/map_env.rs`): the view's top edge and the ray's height are not
//! modelled (what stands behind low furniture counts as seen), categories on object boxes, no sliding along walls, turn and forward not
//! integrated together. The reward is the explored area gained by a decision, m² (the release
//! scales it by `intrinsic_rew_coeff` = 0.02).

use std::sync::Arc;

use glam::{Vec2, Vec3, Vec3Swizzles};
use ieve_scenes::Category;
use ieve_sim::env::{EnvSpec, World};
use ieve_sim::episode::Episode;
use ieve_sim::nav::{GridMarch, march_grid};
use ieve_sim::physics::EmbodimentSpec;
use ieve_sim::render::CameraSpec;
use serde::{Deserialize, Serialize};

use super::input::{PolicyInput, policy_input};
use crate::mapping::{MapSpec, Pose, SemanticMap};
use crate::motion::Motion;
use crate::planner::{self, PlannerSpec, Window};

/// Settings (plain data).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MapEnvSpec {
    pub map: MapSpec,
    pub planner: PlannerSpec,
    /// Local steps per decision (the release's `num_local_steps`).
    pub local_steps: u32,
    /// Steps per episode (the release's `max_episode_length`).
    pub max_steps: u32,
    /// Geometry whose top is at least this far below the camera does not block its view, metres.
    pub see_over_margin_m: f32,
}

impl Default for MapEnvSpec {
    fn default() -> Self {
        MapEnvSpec {
            map: MapSpec::default(),
            planner: PlannerSpec::default(),
            local_steps: 10,
            max_steps: 1000,
            see_over_margin_m: 0.1,
        }
    }
}

impl MapEnvSpec {
    pub fn validate(&self) -> Result<(), String> {
        self.map.validate().map_err(|e| format!("map: {e}"))?;
        self.planner
            .validate()
            .map_err(|e| format!("planner: {e}"))?;
        if self.local_steps == 0 || self.max_steps == 0 {
            return Err(format!(
                "local_steps = {}, max_steps = {}: both must be at least 1",
                self.local_steps, self.max_steps
            ));
        }
        if !(self.see_over_margin_m.is_finite() && self.see_over_margin_m >= 0.0) {
            return Err(format!(
                "see_over_margin_m = {} must be ≥ 0",
                self.see_over_margin_m
            ));
        }
        Ok(())
    }
}

/// What a reset or a decision returns.
#[derive(Clone, Debug)]
pub struct MapStep {
    /// The input for the next decision.
    pub input: PolicyInput,
    /// Explored area gained since the previous decision, m² (0 at a reset).
    pub reward_m2: f32,
    pub explored_m2: f32,
    pub steps: u32,
    pub collisions: u32,
    /// The step limit is reached.
    pub done: bool,
    /// The pose after each step of the decision (start frame), oldest first.
    pub path: Vec<Pose>,
}

/// The frontier of the map's touched box (grown by the planner's margin), as the agent's
/// `explore: frontier` finds it.
fn frontier(map: &SemanticMap, spec: &PlannerSpec) -> (Window, Vec<usize>) {
    let win = Window::around(map, &[], spec.plan_margin_cells);
    let cells = planner::frontier(map, &win, spec.frontier_erosion_cells);
    (win, cells)
}

/// The house as the map sees it, per navigation-grid cell.
struct Truth {
    width: usize,
    /// Geometry in the agent's slab.
    obstacle: Vec<bool>,
    /// Stops the camera's view: geometry from below the camera up to within the margin of it.
    blocks: Vec<bool>,
    /// Floor or geometry: inside the house.
    inside: Vec<bool>,
    /// `Category::index` + 1 of the goal-category object standing there, 0 for none.
    category: Vec<u8>,
}

impl Truth {
    fn new(world: &World, camera_height_m: f32, see_over_margin_m: f32) -> Truth {
        let nav = &world.nav;
        let (w, d) = (nav.width(), nav.depth());
        let floor = nav.floor_y_m();
        let mut t = Truth {
            width: w,
            obstacle: vec![false; w * d],
            blocks: vec![false; w * d],
            inside: vec![false; w * d],
            category: vec![0; w * d],
        };
        for j in 0..d {
            for i in 0..w {
                let q = j * w + i;
                t.obstacle[q] = nav.is_obstacle_cell(i, j);
                t.inside[q] = t.obstacle[q] || nav.is_floor_cell(i, j);
            }
        }
        // The view is blocked where geometry that starts below the camera rises to within
        // the margin of it: each such triangle, sampled every half cell, marks its cells.
        let camera_y = floor + camera_height_m;
        let block_y = camera_y - see_over_margin_m;
        let scene = &world.scene;
        let step = 0.5 * nav.cell_m();
        for tri in scene.indices.chunks_exact(3) {
            let [a, b, c] = [0, 1, 2].map(|k| scene.vertices[tri[k] as usize].position);
            if a.y.min(b.y).min(c.y) >= camera_y || a.y.max(b.y).max(c.y) < block_y {
                continue;
            }
            let longest = (b - a).length().max((c - a).length()).max((c - b).length());
            let n = (longest / step).ceil().max(1.0) as usize;
            for u in 0..=n {
                for v in 0..=n - u {
                    let p = a + (b - a) * (u as f32 / n as f32) + (c - a) * (v as f32 / n as f32);
                    if p.y < block_y {
                        continue;
                    }
                    if let Some((i, j)) = nav.cell_of(p) {
                        t.blocks[j * w + i] = true;
                    }
                }
            }
        }
        for inst in &scene.annotation.instances {
            let Some(cat) = inst.category else {
                continue;
            };
            let corners = inst.obb.corners();
            let (lo, hi) = corners.iter().fold(
                (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN)),
                |(lo, hi), c| (lo.min(c.xz()), hi.max(c.xz())),
            );
            let cell = |p: Vec2| nav.cell_of(Vec3::new(p.x, floor, p.y));
            let far = nav.origin_xz() + Vec2::new(w as f32, d as f32) * nav.cell_m() - 1e-4;
            let (Some((i0, j0)), Some((i1, j1))) =
                (cell(lo.max(nav.origin_xz())), cell(hi.min(far)))
            else {
                continue;
            };
            for j in j0..=j1 {
                for i in i0..=i1 {
                    let c = nav.cell_center(i, j);
                    if inst
                        .obb
                        .contains(Vec3::new(c.x, inst.obb.center.y, c.z), 0.0)
                    {
                        t.category[j * w + i] = cat.index() as u8 + 1;
                    }
                }
            }
        }
        t
    }
}

/// The episode's start frame: map (x forward, y left) ↔ world x/z.
#[derive(Clone, Copy, Debug)]
struct Frame {
    start: Vec3,
    forward: Vec2,
    left: Vec2,
}

impl Frame {
    fn world(&self, x_m: f32, y_m: f32) -> Vec3 {
        let p = self.start.xz() + self.forward * x_m + self.left * y_m;
        Vec3::new(p.x, self.start.y, p.y)
    }
}

/// One environment: a world, and the episode being run in it.
pub struct MapEnv {
    world: Arc<World>,
    truth: Truth,
    spec: MapEnvSpec,
    camera: CameraSpec,
    embodiment: EmbodimentSpec,
    /// Floor nearer than this is below the view (camera height over the tangent of the pitch
    /// plus half the vertical field of view), metres.
    near_floor_m: f32,
    live: Option<Live>,
}

struct Live {
    frame: Frame,
    goal: Category,
    map: SemanticMap,
    motion: Motion,
    pose: Pose,
    input: PolicyInput,
    steps: u32,
    collisions: u32,
    explored_cells: usize,
    /// The current decision's planning window and distance field (`None` inside: the agent
    /// was off the window).
    field: Option<(Window, Option<GridMarch>)>,
}

impl MapEnv {
    /// An environment in `world`, with the head camera and embodiment of `env`.
    pub fn new(world: Arc<World>, env: &EnvSpec, spec: MapEnvSpec) -> Result<MapEnv, String> {
        spec.validate()?;
        env.validate()?;
        let truth = Truth::new(
            &world,
            env.embodiment.camera_height_m,
            spec.see_over_margin_m,
        );
        let vfov = 2.0
            * ((env.camera.hfov_deg.to_radians() / 2.0).tan() * env.camera.height_px as f32
                / env.camera.width_px as f32)
                .atan();
        let below = -spec.planner.camera_pitch_deg.to_radians() + vfov / 2.0;
        let near_floor_m = if below >= std::f32::consts::FRAC_PI_2 - 1e-3 {
            0.0
        } else {
            env.embodiment.camera_height_m / below.max(1e-3).tan()
        };
        Ok(MapEnv {
            world,
            truth,
            near_floor_m,
            spec,
            camera: env.camera,
            embodiment: env.embodiment.clone(),
            live: None,
        })
    }

    /// Starts `episode` (its start pose) looking for `goal`: the first view is taken.
    pub fn reset(&mut self, episode: &Episode, goal: Category) -> MapStep {
        let q = glam::Quat::from_array(episode.start_rotation);
        let f = q * Vec3::NEG_Z;
        let l = q * Vec3::NEG_X;
        let frame = Frame {
            start: Vec3::from_array(episode.start_position),
            forward: f.xz().normalize_or(Vec2::NEG_Y),
            left: l.xz().normalize_or(Vec2::NEG_X),
        };
        let pose = Pose::default();
        let mut map = SemanticMap::new(&self.spec.map);
        map.mark_agent(None, pose);
        self.look(&mut map, pose, &frame);
        let live = Live {
            frame,
            goal,
            input: policy_input(&map, pose, goal),
            explored_cells: explored_cells(&map),
            map,
            motion: Motion::for_embodiment(self.camera, &self.embodiment),
            pose,
            steps: 0,
            collisions: 0,
            field: None,
        };
        let out = self.report(&live, 0.0);
        self.live = Some(live);
        out
    }

    /// One decision: walk to the long-term goal `action` (`[row, col]` of the local window in
    /// [0, 1]², see [`PolicyInput::goal_cell`]) for `local_steps` steps or to the step limit.
    pub fn step(&mut self, action: [f32; 2]) -> Result<MapStep, String> {
        self.decide(|live| vec![live.input.goal_cell(action, live.map.size)])
    }

    /// One decision of the frontier explorer (the agent's `explore: frontier`, the baseline a
    /// learned policy is compared with): walk to the nearest cell of the map's frontier
    /// ([`planner::frontier`], found once per decision) for `local_steps` steps. No frontier
    /// left (everything reachable explored): the agent stays.
    pub fn step_frontier(&mut self) -> Result<MapStep, String> {
        let spec = self.spec.planner.clone();
        self.decide(move |live| {
            let (_, f) = frontier(&live.map, &spec);
            if f.is_empty() {
                let map = &live.map;
                map.cell_of(live.pose.x_m, live.pose.y_m)
                    .map(|(x, y)| vec![map.index(x, y)])
                    .unwrap_or_default()
            } else {
                f
            }
        })
    }

    /// The frontier explorer's long-term goal as an action: the frontier cell nearest the agent
    /// along the planner's traversible cells (marched from the agent), as `[row, col]` of the
    /// local window ([`PolicyInput::goal_cell`] reads it back as that cell; one outside the
    /// window is clamped to its edge). `None` before a reset or when no frontier cell is
    /// reachable. A label for imitating the frontier explorer.
    pub fn frontier_goal(&self) -> Option<[f32; 2]> {
        let live = self.live.as_ref()?;
        let (map, spec) = (&live.map, &self.spec.planner);
        let (win, frontier) = frontier(map, spec);
        let (ax, ay) = map.cell_of(live.pose.x_m, live.pose.y_m)?;
        let agent = map.index(ax, ay);
        let obstacles = planner::obstacles(map, &win);
        let passable = planner::traversible(map, &win, &obstacles, agent, spec);
        let field = march_grid(
            win.w,
            win.h,
            &passable,
            &[(win.local(map.size, agent)?, 0.0)],
            None,
        );
        let (_, best) = frontier
            .iter()
            .filter_map(|&k| {
                let d = field.dist_cells[win.local(map.size, k)?];
                d.is_finite().then_some((d, k))
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))?;
        let input = &live.input;
        let at = |v: usize, origin: usize| {
            ((v as f32 - origin as f32 + 0.5) / input.side as f32).clamp(0.0, 1.0)
        };
        Some([
            at(best / map.size, input.origin[1]),
            at(best % map.size, input.origin[0]),
        ])
    }

    /// Walks to the goal cells `goals` picks for `local_steps` steps or to the step limit.
    fn decide(&mut self, goals: impl FnOnce(&Live) -> Vec<usize>) -> Result<MapStep, String> {
        let mut live = self
            .live
            .take()
            .ok_or("step before reset: call reset first")?;
        if live.steps >= self.spec.max_steps {
            self.live = Some(live);
            return Err("the episode is over: call reset".into());
        }
        let goal_cells = goals(&live);
        live.field = None;
        let mut path = Vec::new();
        for _ in 0..self.spec.local_steps {
            if live.steps >= self.spec.max_steps {
                break;
            }
            self.local_step(&mut live, &goal_cells);
            path.push(live.pose);
        }
        let now = explored_cells(&live.map);
        let cell_m2 = self.spec.map.cell_m * self.spec.map.cell_m;
        let reward = now.saturating_sub(live.explored_cells) as f32 * cell_m2;
        live.explored_cells = now;
        live.input = policy_input(&live.map, live.pose, live.goal);
        let out = MapStep {
            path,
            ..self.report(&live, reward)
        };
        self.live = Some(live);
        Ok(out)
    }

    /// Where the agent stands, world coordinates (on the start's floor height).
    pub fn position(&self) -> Option<Vec3> {
        self.live
            .as_ref()
            .map(|l| l.frame.world(l.pose.x_m, l.pose.y_m))
    }

    /// The agent's map so far.
    pub fn map(&self) -> Option<&SemanticMap> {
        self.live.as_ref().map(|l| &l.map)
    }

    /// The agent's pose in the start frame.
    pub fn pose(&self) -> Option<Pose> {
        self.live.as_ref().map(|l| l.pose)
    }

    fn report(&self, live: &Live, reward_m2: f32) -> MapStep {
        let cell_m2 = self.spec.map.cell_m * self.spec.map.cell_m;
        MapStep {
            input: live.input.clone(),
            reward_m2,
            explored_m2: live.explored_cells as f32 * cell_m2,
            steps: live.steps,
            collisions: live.collisions,
            done: live.steps >= self.spec.max_steps,
            path: Vec::new(),
        }
    }

    fn local_step(&self, live: &mut Live, goal_cells: &[usize]) {
        let spec = &self.spec.planner;
        let map = &mut live.map;
        let Some((ax, ay)) = map.cell_of(live.pose.x_m, live.pose.y_m) else {
            live.steps += 1;
            return;
        };
        let agent = map.index(ax, ay);
        let collisions = live.motion.collisions_in_row;
        live.motion.note_collision(map, live.pose, spec);
        // The field of the decision's first step serves its later steps (the agent walks down
        // it); it is marched again after a collision.
        let collided = live.motion.collisions_in_row > collisions;
        let plan = match live.field.as_ref().filter(|_| !collided) {
            Some((win, Some(field))) => planner::follow(field, win, map.size, agent, spec),
            Some((_, None)) => planner::Plan::NONE,
            None => {
                let (win, p, field) = planner::plan_around(
                    map,
                    agent,
                    goal_cells,
                    spec.explore_goal_dilation_cells,
                    spec,
                );
                live.field = Some((win, field));
                p
            }
        };
        let (forward_m, turn_rad) = live
            .motion
            .steer(map, live.pose, plan.short_term_goal, spec);
        // Stuck handling (the agent's recovery mode) is the switch's, not the explorer's.
        live.motion.stuck = false;
        live.motion
            .act(live.pose, forward_m, turn_rad, false, 0.0, spec);
        let prev = live.pose;
        let yaw = ieve_sim::physics::wrap_angle(prev.yaw_rad + turn_rad);
        let (s, c) = yaw.sin_cos();
        let mut moved = 0.0;
        let sample_m = 0.5 * self.world.nav.cell_m();
        while moved < forward_m {
            let next = (moved + sample_m).min(forward_m);
            let p = live.frame.world(prev.x_m + next * c, prev.y_m + next * s);
            if !self.world.nav.is_navigable(p) {
                break;
            }
            moved = next;
        }
        if forward_m > 0.0 && moved < forward_m {
            live.collisions += 1;
        }
        live.pose = Pose {
            x_m: prev.x_m + moved * c,
            y_m: prev.y_m + moved * s,
            yaw_rad: yaw,
        };
        live.steps += 1;
        live.map.mark_agent(Some(prev), live.pose);
        self.look(&mut live.map, live.pose, &live.frame);
    }

    /// Marks in `map` what the head camera sees from `pose` (see the module docs).
    fn look(&self, map: &mut SemanticMap, pose: Pose, frame: &Frame) {
        let cell_m = map.spec.cell_m;
        let range_m = map.spec.vision_range_cells as f32 * cell_m;
        let hfov = self.camera.hfov_deg.to_radians();
        let rays = (hfov * range_m / (0.5 * cell_m)).ceil().max(1.0) as usize;
        let step_m = 0.5 * cell_m;
        let near_m = self.near_floor_m;
        let nav = &self.world.nav;
        let t = &self.truth;
        for r in 0..=rays {
            let a = pose.yaw_rad - 0.5 * hfov + hfov * r as f32 / rays as f32;
            let (s, c) = a.sin_cos();
            let mut last = usize::MAX;
            let mut d = 0.0;
            while d <= range_m {
                let (x, y) = (pose.x_m + d * c, pose.y_m + d * s);
                d += step_m;
                let Some((mx, my)) = map.cell_of(x, y) else {
                    break;
                };
                let k = map.index(mx, my);
                if k == last {
                    continue;
                }
                last = k;
                let Some((i, j)) = nav.cell_of(frame.world(x, y)) else {
                    break;
                };
                let q = j * t.width + i;
                if !t.inside[q] {
                    break;
                }
                // Bare floor under the lower edge of the view is not seen.
                if d - step_m >= near_m || t.obstacle[q] {
                    map.explored[k] = 1.0;
                    map.touch(mx, my);
                }
                if t.obstacle[q] {
                    map.obstacle[k] = 1.0;
                }
                if t.category[q] > 0 {
                    map.category[t.category[q] as usize - 1][k] = 1.0;
                }
                if t.blocks[q] {
                    break;
                }
            }
        }
    }
}

/// Explored cells of the map (inside its touched box, where every explored cell lies).
fn explored_cells(map: &SemanticMap) -> usize {
    let [x0, y0, x1, y1] = map.touched_box;
    (y0..=y1)
        .map(|y| {
            map.explored[y * map.size + x0..=y * map.size + x1]
                .iter()
                .filter(|&&v| v > 0.0)
                .count()
        })
        .sum()
}
