//! The trained global policy, run through ONNX Runtime: the file that
//! `python/train/explore_ppo.py` exports (inputs `map` f32 `(B, 14, side, side)` and `extras`
//! f32 `(B, 2)` = orientation bin, goal category; output `goal` f32 `(B, 2)`, `[row, col]` of
//! the local window in [0, 1]: the mode of the policy's distribution, the most probable cell's
//! centre or the sigmoid of a Gaussian's mean). Deterministic, as the release runs it
//! (`g_policy.act(..., deterministic=True)`).

use std::path::{Path, PathBuf};

use super::input::{CHANNELS, PolicyInput};
use crate::onnx::{Model, OnnxError};

/// The committed policy: trained in the map-level environment on the train houses
/// (`scripts/train-explore.sh`; how, in `assets/policies/README.md`).
pub fn default_policy_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/policies/explore-rl.onnx")
}

/// A loaded exploration policy. `Send + Sync`: one call at a time.
pub struct ExplorePolicy {
    model: Model,
    path: PathBuf,
}

impl std::fmt::Debug for ExplorePolicy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ExplorePolicy")
            .field("path", &self.path)
            .finish()
    }
}

impl ExplorePolicy {
    /// Loads the policy at `path` (the runtime library from `runtime_dir` unless
    /// `ORT_DYLIB_PATH` names it) and checks its input and output names.
    pub fn load(path: &Path, runtime_dir: &Path) -> Result<ExplorePolicy, OnnxError> {
        if !path.is_file() {
            return Err(OnnxError::File {
                path: path.display().to_string(),
                message: "exploration policy not found (train one with \
                          scripts/train-explore.sh, or give explore_policy)"
                    .into(),
            });
        }
        let model = Model::load(runtime_dir, path, 1)?;
        model.check_names(&["map", "extras"], &["goal"])?;
        Ok(ExplorePolicy {
            model,
            path: path.to_path_buf(),
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The long-term goal for `input`: `[row, col]` in [0, 1]² (see
    /// [`PolicyInput::goal_cell`]).
    pub fn goal(&self, input: &PolicyInput) -> Result<[f32; 2], OnnxError> {
        let side = input.side;
        if input.map.len() != CHANNELS * side * side {
            return Err(OnnxError::BadInput(format!(
                "policy input of {} values for {CHANNELS} × {side} × {side}",
                input.map.len()
            )));
        }
        let out = self.model.run(
            vec![
                ("map", vec![1, CHANNELS, side, side], input.map.clone()),
                (
                    "extras",
                    vec![1, 2],
                    vec![input.orientation_bin as f32, input.goal_category as f32],
                ),
            ],
            &["goal"],
        )?;
        let (shape, data) = &out[0];
        match data.as_slice() {
            [row, col] if row.is_finite() && col.is_finite() => Ok([*row, *col]),
            _ => Err(OnnxError::BadOutput {
                model: self.model.name.clone(),
                output: "goal".into(),
                message: format!("shape {shape:?}, values {data:?}: expected 2 finite values"),
            }),
        }
    }
}
