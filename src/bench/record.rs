//! What a benchmark run writes: `plan.json` (the suite and the episodes of this run),
//! `<variant>/episodes.jsonl` (one [`EpisodeRecord`] per line, appended as episodes finish, so
//! an interrupted run resumes; a torn last line is ignored), and `sessions.jsonl` (one line per
//! invocation: threads, wall time — the only wall-clock data besides each record's `cost`).

use std::collections::BTreeMap;
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use ieve_sim::metrics::EpisodeResult;
use serde::{Deserialize, Serialize};

use super::shard::Shard;
use super::suite::Suite;

/// Format tag of `plan.json`.
pub const PLAN_FORMAT: &str = "ieve-bench-run/1";

/// An episode's identity: (scene_id, episode_id).
pub type EpisodeKey = (String, String);

/// `plan.json`: everything that decides a run's results.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunPlan {
    pub format: String,
    pub suite: Suite,
    /// Episodes file or split folder, as given.
    pub episodes: PathBuf,
    /// Scenes folder, when given.
    pub scenes: Option<PathBuf>,
    /// `--limit`: that many episodes, evenly spaced through the sorted list.
    pub limit: Option<usize>,
    /// Episodes after the limit, before sharding.
    pub total_episodes: usize,
    pub shard: Shard,
    /// This run's episodes (scene_id, episode_id), sorted.
    pub episode_keys: Vec<EpisodeKey>,
}

impl RunPlan {
    /// Whether `other` describes the same run (what `--out` may be resumed with).
    pub fn check_same(&self, other: &RunPlan, path: &Path) -> Result<()> {
        let field = if self.suite != other.suite {
            "suite"
        } else if self.episodes != other.episodes {
            "episodes"
        } else if self.scenes != other.scenes {
            "scenes"
        } else if self.limit != other.limit {
            "limit"
        } else if self.shard != other.shard {
            "shard"
        } else if self.episode_keys != other.episode_keys || self.format != other.format {
            "episode_keys"
        } else {
            return Ok(());
        };
        bail!(
            "{}: holds another run ({field} differs); use a new --out or delete the folder",
            path.display()
        )
    }

    pub fn read(path: &Path) -> Result<RunPlan> {
        let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
        let plan: RunPlan = serde_json::from_slice(&bytes)
            .with_context(|| format!("{}: not a bench plan", path.display()))?;
        if plan.format != PLAN_FORMAT {
            bail!(
                "{}: format = {:?}, expected {PLAN_FORMAT:?}",
                path.display(),
                plan.format
            );
        }
        Ok(plan)
    }
}

/// Facts of the episode itself (from the dataset and the scene annotation), for breakdowns.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeFacts {
    /// Habitat category name of the goal.
    pub category: String,
    /// The episode's start geodesic distance (`info.geodesic_distance`), metres.
    pub start_geodesic_m: f32,
    /// Other instances of the goal's category in the house (`None` without an annotation).
    pub look_alikes: Option<u32>,
}

/// The agent's decision mode, per step (IEVE's explore / verify / exploit; recovery from
/// being stuck).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    Explore,
    Verify,
    Exploit,
    Recover,
}

impl Mode {
    pub const ALL: [Mode; 4] = [Mode::Explore, Mode::Verify, Mode::Exploit, Mode::Recover];
    pub fn name(self) -> &'static str {
        match self {
            Mode::Explore => "explore",
            Mode::Verify => "verify",
            Mode::Exploit => "exploit",
            Mode::Recover => "recover",
        }
    }
}

/// Steps taken in each mode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ModeSteps {
    pub explore: u32,
    pub verify: u32,
    pub exploit: u32,
    pub recover: u32,
}

impl ModeSteps {
    pub fn add(&mut self, m: Mode) {
        *self.get_mut(m) += 1;
    }
    pub fn get(&self, m: Mode) -> u32 {
        match m {
            Mode::Explore => self.explore,
            Mode::Verify => self.verify,
            Mode::Exploit => self.exploit,
            Mode::Recover => self.recover,
        }
    }
    fn get_mut(&mut self, m: Mode) -> &mut u32 {
        match m {
            Mode::Explore => &mut self.explore,
            Mode::Verify => &mut self.verify,
            Mode::Exploit => &mut self.exploit,
            Mode::Recover => &mut self.recover,
        }
    }
}

/// Wall time per mode, seconds: the agent's decision of each action plus the simulator step
/// that carried it out, attributed to the mode the action was decided in.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ModeSecs {
    pub explore: f64,
    pub verify: f64,
    pub exploit: f64,
    pub recover: f64,
}

impl ModeSecs {
    pub fn add(&mut self, m: Mode, secs: f64) {
        match m {
            Mode::Explore => self.explore += secs,
            Mode::Verify => self.verify += secs,
            Mode::Exploit => self.exploit += secs,
            Mode::Recover => self.recover += secs,
        }
    }
    pub fn get(&self, m: Mode) -> f64 {
        match m {
            Mode::Explore => self.explore,
            Mode::Verify => self.verify,
            Mode::Exploit => self.exploit,
            Mode::Recover => self.recover,
        }
    }
}

/// Where an episode's wall time went, seconds. Wall-clock data: reports show it only in their
/// cost section and comparisons of runs ignore it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Cost {
    /// The whole episode (reset, agent construction, every step).
    pub total_secs: f64,
    pub render_secs: f64,
    pub physics_secs: f64,
    /// The agent's mapping (point cloud, semantic map).
    pub mapping_secs: f64,
    /// The agent's planning (FMM, exploration goals, local policy).
    pub planning_secs: f64,
    /// Local-feature matching against the goal image.
    pub matching_secs: f64,
    /// Segmentation / detection.
    pub perception_secs: f64,
    /// The same time split by decision mode (agents with modes only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mode_secs: Option<ModeSecs>,
}

impl Cost {
    /// Time not attributed to any part.
    pub fn other_secs(&self) -> f64 {
        (self.total_secs
            - self.render_secs
            - self.physics_secs
            - self.mapping_secs
            - self.planning_secs
            - self.matching_secs
            - self.perception_secs)
            .max(0.0)
    }
}

/// One episode of one variant.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    pub variant: String,
    #[serde(flatten)]
    pub result: EpisodeResult,
    pub facts: EpisodeFacts,
    /// Steps per mode (agents with modes only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mode_steps: Option<ModeSteps>,
    /// Wall-clock split (see [`Cost`]).
    pub cost: Cost,
    /// The agent's feet, top-down `[x, z]` metres (rounded to cm), start first, end last,
    /// thinned to at most [`TRAJECTORY_POINTS`] points.
    #[serde(default)]
    pub trajectory_xz_m: Vec<[f32; 2]>,
}

/// Most points kept of a trajectory.
pub const TRAJECTORY_POINTS: usize = 250;

impl EpisodeRecord {
    pub fn key(&self) -> EpisodeKey {
        (self.result.scene_id.clone(), self.result.episode_id.clone())
    }

    /// The record without its wall-clock fields (what must be equal between runs).
    #[cfg_attr(not(test), allow(dead_code))]
    pub fn without_wall_clock(&self) -> EpisodeRecord {
        let mut r = self.clone();
        r.cost = Cost::default();
        r.result.wall_secs = 0.0;
        r
    }
}

/// Thins `points` to at most `max` (keeping the first and last) and rounds to centimetres.
pub fn thin_trajectory(points: &[[f32; 2]], max: usize) -> Vec<[f32; 2]> {
    let round = |p: [f32; 2]| {
        [
            (p[0] * 100.0).round() / 100.0,
            (p[1] * 100.0).round() / 100.0,
        ]
    };
    if points.len() <= max || max < 2 {
        return points.iter().copied().map(round).collect();
    }
    let step = points.len().div_ceil(max - 1);
    let mut out: Vec<[f32; 2]> = points.iter().step_by(step).copied().map(round).collect();
    if let Some(&last) = points.last()
        && !(points.len() - 1).is_multiple_of(step)
    {
        out.push(round(last));
    }
    out
}

/// The records of a variant's `episodes.jsonl`, keyed by episode; lines that do not parse (a
/// torn last line after an interruption) are skipped. A missing file is empty.
pub fn read_records(path: &Path) -> Result<BTreeMap<EpisodeKey, EpisodeRecord>> {
    let mut out = BTreeMap::new();
    let Ok(f) = std::fs::File::open(path) else {
        return Ok(out);
    };
    for line in std::io::BufReader::new(f).lines() {
        let line = line.with_context(|| format!("reading {}", path.display()))?;
        if let Ok(r) = serde_json::from_str::<EpisodeRecord>(&line) {
            out.insert(r.key(), r);
        }
    }
    Ok(out)
}

/// Opens `path` for appending, starting on a fresh line if the last one was torn.
pub fn open_append(path: &Path) -> Result<std::fs::File> {
    let torn = std::fs::read(path).is_ok_and(|b| b.last().is_some_and(|&c| c != b'\n'));
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .with_context(|| format!("opening {}", path.display()))?;
    if torn {
        writeln!(f).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(f)
}

/// Writes records as JSON lines, atomically (sorted by key: what `merge` writes).
pub fn write_records(path: &Path, records: &BTreeMap<EpisodeKey, EpisodeRecord>) -> Result<()> {
    let mut bytes = Vec::new();
    for r in records.values() {
        serde_json::to_writer(&mut bytes, r)?;
        bytes.push(b'\n');
    }
    crate::write_atomic(path, &bytes)
}

/// One line of `sessions.jsonl`: one invocation of `bench run` (wall-clock data).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Session {
    pub shard: Shard,
    pub threads: usize,
    /// Episodes (variant × episode) this invocation ran.
    pub episodes_run: usize,
    pub wall_secs: f64,
    /// Seconds since the Unix epoch when it started.
    pub started_unix_secs: u64,
}

pub fn read_sessions(path: &Path) -> Result<Vec<Session>> {
    let Ok(f) = std::fs::File::open(path) else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for line in std::io::BufReader::new(f).lines() {
        let line = line.with_context(|| format!("reading {}", path.display()))?;
        if let Ok(s) = serde_json::from_str::<Session>(&line) {
            out.push(s);
        }
    }
    Ok(out)
}

pub fn append_session(path: &Path, s: &Session) -> Result<()> {
    let mut f = open_append(path)?;
    writeln!(f, "{}", serde_json::to_string(s)?)
        .with_context(|| format!("writing {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trajectories_thin_to_the_limit_and_keep_both_ends() {
        let pts: Vec<[f32; 2]> = (0..1001).map(|i| [i as f32 * 0.011, 0.0]).collect();
        let t = thin_trajectory(&pts, 250);
        assert!(t.len() <= 251, "{}", t.len());
        assert_eq!(t[0], [0.0, 0.0]);
        assert_eq!(*t.last().unwrap(), [11.0, 0.0]);
        assert_eq!(thin_trajectory(&pts[..3], 250).len(), 3);
        assert_eq!(
            thin_trajectory(&[[1.234_56, -0.005_1]], 250),
            vec![[1.23, -0.01]]
        );
    }
}
