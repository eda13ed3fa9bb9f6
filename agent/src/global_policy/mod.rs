//! The release's global exploration policy (SemExp's `RL_Policy`, trained with PPO in IEVE's
//! `main.py`): every `num_local_steps` (10) steps it reads the agent's map and picks a
//! long-term goal in the local window, which the local policy (the FMM planner) walks to.
//!
//! - [`input`]: the policy's input from the agent's [`crate::mapping::SemanticMap`], in the
//!   release's layout (local window, the whole map max-pooled, the semantic channels, the
//!   orientation bin and the goal category), and the goal cell an action names. The agent
//!   builds the same input at run time as the trainer sees.
//! - [`map_env`]: the map-level environment the policy is trained in: the house's geometry
//!   stands in for rendered depth (a fan of rays over the navigation grid marks what the camera
//!   would see), the agent's own planner and motion rules walk to each long-term goal, and the
//!   reward is the area newly explored. No renderer, so thousands of decisions a minute per
//!   core.
//! - [`model`]: the trained policy (ONNX, exported by `python/train/explore_ppo.py`), which
//!   the IEVE agent runs with `explore: rl`.

pub mod input;
pub mod map_env;
pub mod model;

pub use input::{CHANNELS, DOWNSCALING, ORIENTATION_BINS, PolicyInput, policy_input};
pub use map_env::{MapEnv, MapEnvSpec, MapStep};
pub use model::{ExplorePolicy, default_policy_path};
