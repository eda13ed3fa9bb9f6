//! The local policy: a fast-marching distance field on the traversible map and a short-term goal
//! on a ring around the agent (SemExp's `FMMPlanner`, the release's numbers).
//!
//! Traversible = NOT dilate(obstacles, disk(r)), collision cells blocked, visited cells forced
//! traversible, the cells at the agent free (3×3 unless `agent_free_radius_cells`); unexplored cells count as free (optimistic, as in
//! the release). The field comes from [`ieve_sim::nav::march_grid`] (second-order FMM, cells),
//! seeded on the dilated goal. Planning runs on a window: the box of every cell the map has
//! touched plus a margin (the release plans on a 240×240 local map).
//!
//! Scaling to our embodiment: the release dilated obstacles by disk(3) for a 0.10 m robot; our
//! Stretch is 0.17 m, so the default is disk(4) (20 cm). Forward moves are the release's 0.25 m
//! (the velocity cap is 0.35 m/step); turns are continuous, capped at 60° a step.

use ieve_sim::nav::{GridMarch, march_grid};
use serde::{Deserialize, Serialize};

use crate::mapping::SemanticMap;

/// Planner and local-policy settings (plain data).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerSpec {
    pub obstacle_dilation_cells: usize,
    /// Radius of the short-term-goal ring, cells.
    pub step_ring_cells: usize,
    /// Stop (when exploiting) once the field at the agent is below this, cells.
    pub stop_distance_cells: f32,
    /// Early stop: within this Euclidean distance of the dilated goal while the geodesic is more
    /// than `early_stop_ratio` times longer (the goal is behind an obstacle), metres.
    pub early_stop_euclidean_m: f32,
    pub early_stop_ratio: f32,
    /// Turn in place when the short-term goal is more than this off the heading, degrees.
    pub turn_threshold_deg: f32,
    /// Forward move per step, metres.
    pub forward_m: f32,
    /// Goal dilation while exploiting / verifying, exploring, and unsticking, cells.
    pub exploit_goal_dilation_cells: usize,
    pub explore_goal_dilation_cells: usize,
    pub unstuck_goal_dilation_cells: usize,
    /// Take only a ring cell that improves on the field at the agent; with none, the agent
    /// turns on the spot and after three such steps is stuck (the rule before issue 34). The
    /// release heads for the best ring cell of radius 2 anyway (`planner.rs` `follow`).
    pub require_improving_ring: bool,
    /// Frontier: unexplored cells farther than this from explored ones (erosion by a disk).
    pub frontier_erosion_cells: usize,
    /// After a forward command that moved the agent less than this, a blocked block is drawn
    /// ahead of it (the release's `collision_threshold`, 0.20 m).
    pub collision_threshold_m: f32,
    /// A forward command that moved the agent less than this along both axes counts toward
    /// stuck (the release's `abs(x1 - x2) < 0.05 and abs(y1 - y2) < 0.05`).
    pub collision_still_m: f32,
    /// `None`: the release's collision rule (see `Motion::note_collision`). `Some(f)`: the rule
    /// this project ran before issue 34 (a deviation): a forward command collided when the agent
    /// moved less than this share of it, block widths 1, 3, 5, stuck at the `stuck_collisions`th
    /// collision in a row.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub collision_moved_fraction: Option<f32>,
    /// Blocked block drawn ahead of the agent after a collision: its distance ahead and length.
    pub collision_block_offset_cells: usize,
    pub collision_block_length_cells: usize,
    /// With `collision_moved_fraction`: consecutive collisions that make the agent stuck.
    pub stuck_collisions: u32,
    /// An unstuck goal is a visited cell at least this far away, cells; pursued at most
    /// `unstuck_max_steps` steps.
    pub unstuck_min_distance_cells: usize,
    pub unstuck_max_steps: u32,
    /// When no frontier is reachable, explore toward explored cells at least this far from the
    /// visited trajectory, cells (rooms seen from their door but never entered).
    pub coverage_min_distance_cells: usize,
    /// Cells around the touched box that the planning window adds.
    pub plan_margin_cells: usize,
    /// The square of this half-width around the agent is traversible whatever the map says
    /// (`None`: 1, the 3 × 3 of IEVE's release; home-robot frees `agent_cell_radius =
    /// ceil(radius / resolution)`, Mod-IIN sets it from the body).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub agent_free_radius_cells: Option<usize>,
    /// The camera is tilted to this pitch at the first step, degrees (negative looks down):
    /// with the Stretch's 42°×54° camera at 1.31 m, level, the floor is out of view within 2.6 m.
    pub camera_pitch_deg: f32,
}

impl Default for PlannerSpec {
    fn default() -> Self {
        PlannerSpec {
            obstacle_dilation_cells: 4,
            step_ring_cells: 5,
            stop_distance_cells: 5.0,
            early_stop_euclidean_m: 1.0,
            early_stop_ratio: 2.0,
            turn_threshold_deg: 15.0,
            forward_m: 0.25,
            exploit_goal_dilation_cells: 10,
            explore_goal_dilation_cells: 3,
            unstuck_goal_dilation_cells: 1,
            require_improving_ring: false,
            frontier_erosion_cells: 10,
            collision_threshold_m: 0.20,
            collision_still_m: 0.05,
            collision_moved_fraction: None,
            collision_block_offset_cells: 4,
            collision_block_length_cells: 2,
            stuck_collisions: 4,
            unstuck_min_distance_cells: 16,
            unstuck_max_steps: 20,
            coverage_min_distance_cells: 30,
            plan_margin_cells: 20,
            agent_free_radius_cells: None,
            camera_pitch_deg: -20.0,
        }
    }
}

impl PlannerSpec {
    pub fn validate(&self) -> Result<(), String> {
        if self.step_ring_cells == 0 {
            return Err("step_ring_cells must be ≥ 1".into());
        }
        for (name, v) in [
            ("stop_distance_cells", self.stop_distance_cells),
            ("turn_threshold_deg", self.turn_threshold_deg),
            ("forward_m", self.forward_m),
            ("collision_threshold_m", self.collision_threshold_m),
            ("collision_still_m", self.collision_still_m),
            (
                "collision_moved_fraction",
                self.collision_moved_fraction.unwrap_or(1.0),
            ),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} = {v} must be positive"));
            }
        }
        if let Some(r) = self.agent_free_radius_cells
            && r > 20
        {
            return Err(format!("agent_free_radius_cells = {r} must be ≤ 20"));
        }
        if !(-90.0..=25.0).contains(&self.camera_pitch_deg) {
            return Err(format!(
                "camera_pitch_deg = {} must lie in [-90, 25]",
                self.camera_pitch_deg
            ));
        }
        Ok(())
    }
}

/// A rectangle of map cells `[x0, x0 + w) × [y0, y0 + h)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Window {
    pub x0: usize,
    pub y0: usize,
    pub w: usize,
    pub h: usize,
}

impl Window {
    /// The touched box of `map`, grown to hold `extra` cells, plus `margin`, clipped.
    pub fn around(map: &SemanticMap, extra: &[usize], margin: usize) -> Window {
        let [mut x0, mut y0, mut x1, mut y1] = map.touched_box;
        for &k in extra {
            let (x, y) = (k % map.size, k / map.size);
            x0 = x0.min(x);
            y0 = y0.min(y);
            x1 = x1.max(x);
            y1 = y1.max(y);
        }
        let x0 = x0.saturating_sub(margin);
        let y0 = y0.saturating_sub(margin);
        let x1 = (x1 + margin).min(map.size - 1);
        let y1 = (y1 + margin).min(map.size - 1);
        Window {
            x0,
            y0,
            w: x1 - x0 + 1,
            h: y1 - y0 + 1,
        }
    }

    pub fn len(&self) -> usize {
        self.w * self.h
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Window index of map index `k`, if inside.
    pub fn local(&self, size: usize, k: usize) -> Option<usize> {
        let (x, y) = (k % size, k / size);
        (x >= self.x0 && y >= self.y0 && x < self.x0 + self.w && y < self.y0 + self.h)
            .then(|| (y - self.y0) * self.w + (x - self.x0))
    }

    /// Map index of window index `l`.
    pub fn global(&self, size: usize, l: usize) -> usize {
        (self.y0 + l / self.w) * size + self.x0 + l % self.w
    }
}

/// Grows `mask` (window cells) by a disk of radius `r` cells. Only cells on the mask's boundary
/// stamp the disk (the interior is covered already).
pub fn dilate(mask: &[bool], w: usize, h: usize, r: usize) -> Vec<bool> {
    if r == 0 {
        return mask.to_vec();
    }
    let mut out = mask.to_vec();
    let ri = r as isize;
    let offsets: Vec<(isize, isize)> = (-ri..=ri)
        .flat_map(|dy| (-ri..=ri).map(move |dx| (dx, dy)))
        .filter(|(dx, dy)| dx * dx + dy * dy <= ri * ri)
        .collect();
    for y in 0..h {
        for x in 0..w {
            if !mask[y * w + x] {
                continue;
            }
            let interior = x > 0
                && y > 0
                && x + 1 < w
                && y + 1 < h
                && mask[y * w + x - 1]
                && mask[y * w + x + 1]
                && mask[(y - 1) * w + x]
                && mask[(y + 1) * w + x];
            if interior {
                continue;
            }
            for &(dx, dy) in &offsets {
                let (nx, ny) = (x as isize + dx, y as isize + dy);
                if nx >= 0 && ny >= 0 && (nx as usize) < w && (ny as usize) < h {
                    out[ny as usize * w + nx as usize] = true;
                }
            }
        }
    }
    out
}

/// Chamfer (1, √2) distance, cells, from every window cell to the nearest `seed` cell.
pub fn chamfer_distance(seed: &[bool], w: usize, h: usize) -> Vec<f32> {
    let mut d: Vec<f32> = seed
        .iter()
        .map(|&s| if s { 0.0 } else { f32::INFINITY })
        .collect();
    let diag = std::f32::consts::SQRT_2;
    for y in 0..h {
        for x in 0..w {
            let k = y * w + x;
            let mut v = d[k];
            if x > 0 {
                v = v.min(d[k - 1] + 1.0);
            }
            if y > 0 {
                v = v.min(d[k - w] + 1.0);
                if x > 0 {
                    v = v.min(d[k - w - 1] + diag);
                }
                if x + 1 < w {
                    v = v.min(d[k - w + 1] + diag);
                }
            }
            d[k] = v;
        }
    }
    for y in (0..h).rev() {
        for x in (0..w).rev() {
            let k = y * w + x;
            let mut v = d[k];
            if x + 1 < w {
                v = v.min(d[k + 1] + 1.0);
            }
            if y + 1 < h {
                v = v.min(d[k + w] + 1.0);
                if x + 1 < w {
                    v = v.min(d[k + w + 1] + diag);
                }
                if x > 0 {
                    v = v.min(d[k + w - 1] + diag);
                }
            }
            d[k] = v;
        }
    }
    d
}

/// The window's obstacle cells (undilated).
pub fn obstacles(map: &SemanticMap, win: &Window) -> Vec<bool> {
    (0..win.len())
        .map(|l| map.obstacle[win.global(map.size, l)] > 0.0)
        .collect()
}

/// The traversible mask of a window from its [`obstacles`]: see the module docs.
pub fn traversible(
    map: &SemanticMap,
    win: &Window,
    obstacles: &[bool],
    agent_cell: usize,
    spec: &PlannerSpec,
) -> Vec<bool> {
    let blocked = dilate(obstacles, win.w, win.h, spec.obstacle_dilation_cells);
    let mut t: Vec<bool> = (0..win.len())
        .map(|l| {
            let k = win.global(map.size, l);
            (!blocked[l] || map.visited[k]) && !map.collision[k]
        })
        .collect();
    if let Some(l) = win.local(map.size, agent_cell) {
        let (ax, ay) = ((l % win.w) as isize, (l / win.w) as isize);
        let r = spec.agent_free_radius_cells.unwrap_or(1) as isize;
        for dy in -r..=r {
            for dx in -r..=r {
                let (x, y) = (ax + dx, ay + dy);
                if x >= 0 && y >= 0 && (x as usize) < win.w && (y as usize) < win.h {
                    t[y as usize * win.w + x as usize] = true;
                }
            }
        }
    }
    t
}

/// A planning result.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The short-term goal, map index; `None` when no ring cell leads closer.
    pub short_term_goal: Option<usize>,
    /// The field at the agent, cells (`None`: the goal is unreachable from the agent).
    pub distance_at_agent_cells: Option<f32>,
    /// The agent is within the stop distance of the (dilated) goal.
    pub at_goal: bool,
    /// No cell of the step ring (radius `step_ring_cells`) improves on the field at the agent:
    /// home-robot's `replan` (`replan = subset[stg_x, stg_y] > -0.0001`), on which its planner
    /// clears the collision map and, with the goal found, plans to the frontier instead.
    pub replan: bool,
}

impl Plan {
    /// No short-term goal, the goal unreachable.
    pub const NONE: Plan = Plan {
        short_term_goal: None,
        distance_at_agent_cells: None,
        at_goal: false,
        replan: true,
    };
}

/// The most cells [`object_sources`] grows a goal buried in dilated obstacles by.
pub const MAX_GOAL_GROWTH_CELLS: usize = 20;

/// Where a plan to an object starts: `goal_cells` (map indices) dilated by `dilation` cells,
/// the passable cells of that disk, as window indices, each with its straight distance in
/// cells to its nearest goal cell. One rule for both questions about an object, "how far is
/// it" ([`distance_to_cells`], f_switch's d) and "which way to it" ([`plan`]): the agent can
/// reach the object exactly when it can reach one of these cells.
///
/// With `blockers` (the window's undilated obstacle cells), a dilated cell counts only if the
/// straight line to its nearest goal cell crosses no blocker: the dilation of an object on a
/// wall must not leak to the wall's other side. A goal buried in dilated obstacles (an object
/// behind furniture) is grown until it touches such cells, 2 cells at a time, by at most
/// [`MAX_GOAL_GROWTH_CELLS`].
pub fn object_sources(
    win: &Window,
    size: usize,
    passable: &[bool],
    goal_cells: &[usize],
    dilation: usize,
    blockers: Option<&[bool]>,
) -> Vec<(usize, f32)> {
    let mut goal = vec![false; win.len()];
    let mut goal_xy: Vec<(isize, isize)> = Vec::new();
    for &k in goal_cells {
        if let Some(l) = win.local(size, k) {
            goal[l] = true;
            goal_xy.push(((l % win.w) as isize, (l / win.w) as isize));
        }
    }
    // The straight distance to the nearest goal cell, if that line crosses no blocker.
    let visible = |l: usize| -> Option<f32> {
        let (x, y) = ((l % win.w) as isize, (l / win.w) as isize);
        let &(gx, gy) = goal_xy
            .iter()
            .min_by_key(|&&(gx, gy)| (gx - x).pow(2) + (gy - y).pow(2))?;
        let hop = (((gx - x).pow(2) + (gy - y).pow(2)) as f32).sqrt();
        let Some(b) = blockers else {
            return Some(hop);
        };
        let n = (gx - x).abs().max((gy - y).abs());
        (1..n)
            .all(|s| {
                let px = x + ((gx - x) * s + n / 2 * (gx - x).signum()) / n;
                let py = y + ((gy - y) * s + n / 2 * (gy - y).signum()) / n;
                let m = py as usize * win.w + px as usize;
                !b[m] || goal[m]
            })
            .then_some(hop)
    };
    let mut sources: Vec<(usize, f32)> = Vec::new();
    let mut r = dilation;
    while sources.is_empty() && r <= dilation + MAX_GOAL_GROWTH_CELLS {
        let grown = dilate(&goal, win.w, win.h, r);
        sources = grown
            .iter()
            .enumerate()
            .filter(|&(l, &g)| g && passable[l])
            .filter_map(|(l, _)| visible(l).map(|hop| (l, hop)))
            .collect();
        r += 2;
    }
    sources
}

/// Plans from `agent_cell` to `goal_cells` (map indices): the field from their
/// [`object_sources`] (dilated by `dilation` cells, through `blockers`).
///
/// Also returns the distance field it marched (settled up to the agent's distance, so it also
/// serves the cells the agent walks down to, see [`follow`]; `None` when the agent is off the
/// window).
#[expect(
    clippy::too_many_arguments,
    reason = "the window, passability, agent, goals and spec a plan reads, each its own argument"
)]
pub fn plan(
    win: &Window,
    size: usize,
    passable: &[bool],
    agent_cell: usize,
    goal_cells: &[usize],
    dilation: usize,
    blockers: Option<&[bool]>,
    spec: &PlannerSpec,
) -> (Plan, Option<GridMarch>) {
    let Some(agent) = win.local(size, agent_cell) else {
        return (Plan::NONE, None);
    };
    let sources: Vec<(usize, f32)> =
        object_sources(win, size, passable, goal_cells, dilation, blockers)
            .into_iter()
            .map(|(l, _)| (l, 0.0))
            .collect();
    // Marching stops once the agent's cell settles: every ring cell that improves on it is
    // settled by then (the rest read infinite and are never picked).
    let field = march_grid(win.w, win.h, passable, &sources, Some(agent));
    (follow(&field, win, size, agent_cell, spec), Some(field))
}

/// [`plan`] on a window of its own: the map's touched box grown to hold `goal_cells` (and the
/// agent) by the planner's margin, with its obstacles and traversible cells (no blockers).
/// Returns the window with the plan and the field.
pub fn plan_around(
    map: &SemanticMap,
    agent_cell: usize,
    goal_cells: &[usize],
    dilation: usize,
    spec: &PlannerSpec,
) -> (Window, Plan, Option<GridMarch>) {
    let mut extra = goal_cells.to_vec();
    extra.push(agent_cell);
    let win = Window::around(map, &extra, spec.plan_margin_cells);
    let obstacles = obstacles(map, &win);
    let passable = traversible(map, &win, &obstacles, agent_cell, spec);
    let (p, field) = plan(
        &win, map.size, &passable, agent_cell, goal_cells, dilation, None, spec,
    );
    (win, p, field)
}

/// The plan from `agent_cell` on a field [`plan`] marched for window `win`.
pub fn follow(
    field: &GridMarch,
    win: &Window,
    size: usize,
    agent_cell: usize,
    spec: &PlannerSpec,
) -> Plan {
    let Some(agent) = win.local(size, agent_cell) else {
        return Plan::NONE;
    };
    let d_agent = field.dist_cells[agent];
    if !d_agent.is_finite() {
        return Plan::NONE;
    }
    let at_goal = d_agent < spec.stop_distance_cells;
    // The release (`_get_stg`): `stg_x, stg_y, replan, stop = planner.get_short_term_goal(state);
    // if replan: stg_x, stg_y, _, stop = planner.get_short_term_goal(state, 2)` — the second
    // answer is taken even when it does not improve (`np.argmin(subset)`), so the agent always
    // moves.
    let near = 2.min(spec.step_ring_cells);
    let first = ring_goal(field, agent, spec.step_ring_cells, true);
    let stg = first
        .or_else(|| ring_goal(field, agent, near, true))
        .or_else(|| {
            (!spec.require_improving_ring)
                .then(|| ring_goal(field, agent, near, false))
                .flatten()
        });
    Plan {
        short_term_goal: stg.map(|l| win.global(size, l)),
        distance_at_agent_cells: Some(d_agent),
        at_goal,
        replan: first.is_none(),
    }
}

/// The ring cell (within `r` of `agent`) with the smallest field value — one that improves on
/// the agent's when `improving` — skipping cells whose drop per cell is below −1.5 (an
/// artefact, not a path).
fn ring_goal(field: &GridMarch, agent: usize, r: usize, improving: bool) -> Option<usize> {
    let (w, h) = (field.width, field.height);
    let (ax, ay) = ((agent % w) as isize, (agent / w) as isize);
    let d0 = field.dist_cells[agent];
    let ri = r as isize;
    let mut best: Option<(f32, usize)> = None;
    for dy in -ri..=ri {
        for dx in -ri..=ri {
            let e2 = dx * dx + dy * dy;
            if e2 == 0 || e2 > ri * ri {
                continue;
            }
            let (x, y) = (ax + dx, ay + dy);
            if x < 0 || y < 0 || x as usize >= w || y as usize >= h {
                continue;
            }
            let l = y as usize * w + x as usize;
            let d = field.dist_cells[l];
            if !d.is_finite() || (d - d0) / (e2 as f32).sqrt() < -1.5 {
                continue;
            }
            if (d < d0 || !improving) && best.is_none_or(|(b, _)| d < b) {
                best = Some((d, l));
            }
        }
    }
    best.map(|(_, l)| l)
}

/// The frontier of a window: cells of the eroded unexplored area next to the rest.
pub fn frontier(map: &SemanticMap, win: &Window, erosion_cells: usize) -> Vec<usize> {
    let explored: Vec<bool> = (0..win.len())
        .map(|l| map.explored[win.global(map.size, l)] > 0.0)
        .collect();
    let d = chamfer_distance(&explored, win.w, win.h);
    let far = |l: usize| d[l] > erosion_cells as f32;
    let mut out = Vec::new();
    for y in 0..win.h {
        for x in 0..win.w {
            let l = y * win.w + x;
            if !far(l) {
                continue;
            }
            let near_known = [(1isize, 0isize), (-1, 0), (0, 1), (0, -1)]
                .iter()
                .any(|(dx, dy)| {
                    let (nx, ny) = (x as isize + dx, y as isize + dy);
                    nx >= 0
                        && ny >= 0
                        && (nx as usize) < win.w
                        && (ny as usize) < win.h
                        && !far(ny as usize * win.w + nx as usize)
                });
            if near_known {
                out.push(win.global(map.size, l));
            }
        }
    }
    out
}

/// How [`distance_to_cells`] measures to an object: from the agent to its [`object_sources`]
/// for this dilation, and then on or not.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reach {
    /// Plus the straight hop from the source to its nearest object cell: the distance to the
    /// cells themselves.
    Hop(usize),
    /// To the sources: the distance to the set dilated by a disk of this radius (the
    /// release's d).
    Disk(usize),
}

impl Reach {
    /// The dilation, cells.
    pub fn dilation_cells(self) -> usize {
        match self {
            Reach::Hop(r) | Reach::Disk(r) => r,
        }
    }
}

/// Geodesic distance from the agent to a set of (possibly blocked) cells, metres (`None`:
/// unreachable), and the straight-line distance: the field from the agent read on the cells a
/// [`plan`] to them with the same dilation and `blockers` starts from (see [`Reach`]), so the
/// distance is finite exactly when that plan reaches the agent.
#[expect(
    clippy::too_many_arguments,
    reason = "the field marched from the agent, and the window, cells and reach rule of the plan it mirrors"
)]
pub fn distance_to_cells(
    from_agent: &GridMarch,
    win: &Window,
    size: usize,
    passable: &[bool],
    agent_cell: usize,
    cells: &[u32],
    reach: Reach,
    blockers: Option<&[bool]>,
    cell_m: f32,
) -> (Option<f32>, f32) {
    let (ax, ay) = ((agent_cell % size) as f32, (agent_cell / size) as f32);
    let euclid = cells
        .iter()
        .map(|&c| {
            let (cx, cy) = ((c as usize % size) as f32, (c as usize / size) as f32);
            ((cx - ax).powi(2) + (cy - ay).powi(2)).sqrt()
        })
        .fold(f32::INFINITY, f32::min);
    let goal: Vec<usize> = cells.iter().map(|&c| c as usize).collect();
    let sources = object_sources(win, size, passable, &goal, reach.dilation_cells(), blockers);
    let hop = matches!(reach, Reach::Hop(_));
    let geo = sources
        .iter()
        .map(|&(l, h)| from_agent.dist_cells[l] + if hop { h } else { 0.0 })
        .filter(|d| d.is_finite())
        .fold(f32::INFINITY, f32::min);
    (geo.is_finite().then_some(geo * cell_m), euclid * cell_m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dilate_makes_a_disk_and_chamfer_is_close_to_euclid() {
        let (w, h) = (21, 21);
        let mut m = vec![false; w * h];
        m[10 * w + 10] = true;
        let d = dilate(&m, w, h, 3);
        assert_eq!(d.iter().filter(|&&b| b).count(), 29);
        let c = chamfer_distance(&m, w, h);
        assert!((c[10 * w + 20] - 10.0).abs() < 1e-4);
        assert!((c[20 * w + 20] - 10.0 * std::f32::consts::SQRT_2).abs() < 1e-3);
    }

    #[test]
    fn ring_goal_heads_down_the_field() {
        let (w, h) = (40, 40);
        let passable = vec![true; w * h];
        let win = Window { x0: 0, y0: 0, w, h };
        let p = plan(
            &win,
            w,
            &passable,
            20 * w + 5,
            &[20 * w + 35],
            0,
            None,
            &PlannerSpec::default(),
        )
        .0;
        let stg = p.short_term_goal.unwrap();
        assert_eq!((stg % w, stg / w), (10, 20));
        assert!((p.distance_at_agent_cells.unwrap() - 30.0).abs() < 0.5);
        assert!(!p.at_goal);
        assert!(!p.replan, "the ring leads closer");
    }

    /// home-robot's `replan`: no cell of the step ring improves on the agent's field. Walled
    /// in, the goal is unreachable and nothing improves; on the goal nothing improves either,
    /// but the agent is there (`replan and not stop` is false: Mod-IIN stops).
    #[test]
    fn replan_is_set_when_no_ring_cell_leads_closer() {
        let (w, h) = (40, 40);
        let mut passable = vec![true; w * h];
        let win = Window { x0: 0, y0: 0, w, h };
        let agent = 20 * w + 20;
        for y in 10..=30 {
            for x in 10..=30 {
                let r2 = (x as i64 - 20).pow(2) + (y as i64 - 20).pow(2);
                if (36..=49).contains(&r2) {
                    passable[y * w + x] = false;
                }
            }
        }
        let spec = PlannerSpec::default();
        let (walled, _) = plan(&win, w, &passable, agent, &[20 * w + 35], 0, None, &spec);
        assert_eq!(walled, Plan::NONE);
        assert!(walled.replan && !walled.at_goal);
        let (on_goal, _) = plan(&win, w, &passable, agent, &[agent], 3, None, &spec);
        assert!(on_goal.replan && on_goal.at_goal, "{on_goal:?}");
        let open = vec![true; w * h];
        let (open, _) = plan(&win, w, &open, agent, &[20 * w + 35], 0, None, &spec);
        assert!(!open.replan && !open.at_goal, "{open:?}");
    }

    #[test]
    fn on_the_goal_the_release_still_moves_and_the_earlier_rule_does_not() {
        let (w, h) = (40, 40);
        let passable = vec![true; w * h];
        let win = Window { x0: 0, y0: 0, w, h };
        // The agent stands on the (dilated) goal: no ring cell improves on 0.
        let on_goal = |spec: &PlannerSpec| {
            plan(
                &win,
                w,
                &passable,
                20 * w + 20,
                &[20 * w + 20],
                3,
                None,
                spec,
            )
            .0
        };
        let release = on_goal(&PlannerSpec::default());
        let stg = release
            .short_term_goal
            .expect("the release heads for a ring cell");
        let (dx, dy) = ((stg % w) as i64 - 20, (stg / w) as i64 - 20);
        assert!(
            dx * dx + dy * dy <= 4,
            "a cell of the radius-2 ring: ({dx}, {dy})"
        );
        assert!(release.at_goal);
        let earlier = on_goal(&PlannerSpec {
            require_improving_ring: true,
            ..PlannerSpec::default()
        });
        assert_eq!(earlier.short_term_goal, None);
    }
}
