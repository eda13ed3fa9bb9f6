//! The IEVE agent (Lei et al., CVPR 2024) and its local-feature matcher.
//!
//! - [`onnx`]: the one entry point to ONNX Runtime (library, models, errors), for the matcher
//!   and the `onnx` perception backend.
//! - [`matching`]: DISK + LightGlue and XFeat + LighterGlue through ONNX Runtime.
//! - [`thresholds`]: the switch policy's match-count thresholds as data.
//! - [`config`]: [`IeveConfig`], every replaceable part of the agent as serde data.
//! - [`perception`]: frame → instance segments with a category (`oracle`, `gt-semantic`,
//!   `noisy-semantic`, `onnx`); [`segmenter`]: the `onnx` backend's model and class map;
//!   [`classify`]: the goal image's category (most central large segment).
//! - [`mapping`]: the online semantic map (eq. 1–2): depth → points → 5 cm cells, max-merged.
//! - [`switch`]: f_switch (eq. 3) as a pure function over explore / verify / exploit, and `ee`.
//! - [`synthetic`]: ω drawn from a re-ID split's distributions instead of matched (the
//!   experiment that separates the switch from the world's views).
//! - [`global_policy`]: the release's learned global exploration policy: its input from the
//!   map, and [`global_policy::MapEnv`], the map-level environment it is trained in (geometry
//!   instead of rendering, the agent's planner and motion).
//! - [`planner`]: traversible map, FMM distance field, short-term goal on a ring, frontier.
//! - [`mod_iin`]: [`mod_iin::ModIinAgent`], the Mod-IIN baseline as home-robot released it, on
//!   the same map, planner and matcher (frontier until found; matching every step; summed
//!   confidences against a [`mod_iin::ScoreThreshold`]; goal pixels inside the goal image's
//!   object mask, dilated and projected into an accumulating goal channel; its largest DBSCAN
//!   cluster as the goal).
//! - `motion`: the per-step body both agents share (collision map, stuck detection, steering,
//!   the velocity action, the recovery goal).
//! - [`policy`]: the [`Agent`] trait (observations and granted privileges in, an action out,
//!   never the environment), what an agent is told at the start ([`policy::EpisodeStart`]) and
//!   says after each step ([`AgentStatus`]: mode, decision, cost); [`episode_loop`]: the one
//!   episode loop, reporting every step to an [`episode_loop::Observer`]; [`reference`]: the
//!   shortest-path follower and the random agent.
//! - [`agent`]: [`IeveAgent`], with a per-step trace
//!   ([`agent::EpisodeReport`]); its step is a list of stages (motion, perceive, map,
//!   candidate, distance, match, switch, plan, act), each a function over the step's state,
//!   each timed ([`agent::StageSecs`]); [`viz`]: a top-down picture of the map.
//! - `names`: the `kebab_names!` macro behind the kebab-case enums' `Display` / `FromStr`.
//!
//! Inside the crate the modules depend one way: `config` gathers every part's spec (and reads
//! an [`IeveConfig`] for the segmenter, `Segmenter::for_config`); the parts (`perception`,
//! `segmenter`, `mapping`, `planner`, `matching`, …) do not read `config`, except `switch` and
//! `classify`, which take their own small specs from it.
//!
//! Data flows observation → perception → map → (candidate, d, ω) → f_switch → goal map →
//! planner → velocity action. Everything is deterministic given the episode seed.

pub mod agent;
pub mod classify;
pub mod config;
pub mod episode_loop;
pub mod global_policy;
pub mod mapping;
pub mod matching;
pub mod mod_iin;
mod motion;
mod names;
pub mod onnx;
pub mod openvino;
pub mod perception;
pub mod planner;
pub mod policy;
pub mod reference;
pub mod segmenter;
pub mod switch;
pub mod synthetic;
pub mod thresholds;
pub mod viz;

pub use agent::{EpisodeReport, IeveAgent, TraceStep};
pub use config::{ExploreKind, IeveConfig, SwitchKind};
pub use episode_loop::{Observer, StepReport, run_episode};
pub use perception::PerceptionKind;
pub use policy::{Agent, AgentCost, AgentError, AgentStatus, EpisodeStart, Privileges};
