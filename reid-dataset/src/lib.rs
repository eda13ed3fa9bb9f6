//! The instance re-identification dataset of IEVE (Lei et al., CVPR 2024, Fig. 5–6) and the fit
//! of the switch policy's match-count thresholds from it.
//!
//! Data flows in three stages, each a folder of plain files (see [`record`] for the layout):
//!
//! 1. [`generate`]: houses of a split → anchors (goal images of goal instances, from an episode
//!    file or sampled like the episode generator) → per anchor and difficulty [`Level`] the
//!    positives (agent-camera views showing the target above a pixel share, checked on the
//!    full-resolution instance mask) and negatives (no target pixel; part of them facing a
//!    same-category look-alike) → RGB + 16-bit id-mask PNGs, `index.jsonl`, `spec.json`.
//!    Settings are a [`ReidSpec`]. With [`ReidSpec::sequences`] the generator writes approach
//!    sequences instead: views every agent step along a navigable path from 5 m to 0.5 m
//!    towards the target and towards each same-category look-alike, in the same index format.
//! 2. [`evaluate`]: every anchor/view pair through a [`PairMatcher`] (the agent's
//!    [`ieve_agent::matching::Matcher`]): ω = matches of the whole images, ω inside the
//!    candidate's mask, and ω with the view's keypoints restricted to the candidate's box, and
//!    Mod-IIN's score (Σ confidences) → `pairs.jsonl` (append-only, resumable), anchor
//!    features extracted once per anchor.
//! 3. [`calibrate`]: TP/TN/FN/FP rates against the threshold per level (the paper's Fig. 6),
//!    the fit of the upper threshold per distance band and of the lower rejection threshold on
//!    train, written as the agent's [`ieve_agent::thresholds::SwitchThresholds`], and the val
//!    rates at the fitted and the released (100 / 60) thresholds in a report. With evaluated
//!    approach sequences, [`approach`] fits the upper threshold per band for whole approaches
//!    (monotone in distance, a bound on look-alike approaches that end confirmed), and
//!    [`mod_iin_fit`] fits Mod-IIN's summed-confidence threshold under the same bound
//!    (`mod-iin-threshold.json`, from each pair's `score_sum`).
//!
//! Everything is deterministic from the spec's seed, whatever the thread count; libraries here
//! never print (progress goes through callbacks).

pub mod approach;
pub mod calibrate;
pub mod compare;
pub mod evaluate;
pub mod generate;
pub mod mod_iin_fit;
pub mod plot;
pub mod record;
pub mod spec;

use std::path::PathBuf;

pub use calibrate::{CalibrateOptions, CalibrationReport, Omega, RateRow, calibrate};
pub use compare::{Comparison, compare, comparison_markdown};
pub use evaluate::{EvaluateOptions, PairMatcher, PairScore, evaluate};
pub use generate::{GenerateEvent, GenerateRequest, generate};
pub use record::{AnchorInfo, GenerateConfig, GenerateSummary, IndexRow};
pub use spec::{Label, Level, LevelBand, NegativeKind, ReidSpec, SequenceSpec};

/// Errors of the re-ID pipeline; each names the file, house or field it is about.
#[derive(Debug, thiserror::Error)]
pub enum ReidError {
    /// (The I/O error is part of the message, not a separate source, so it prints once.)
    #[error("{path}: {error}")]
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    #[error("{path}: {message}")]
    Format { path: PathBuf, message: String },
    #[error("{path}: {message}")]
    Image { path: PathBuf, message: String },
    #[error("spec: {0}")]
    Spec(String),
    #[error(transparent)]
    Scene(Box<ieve_scenes::SceneError>),
    #[error("rendering failed: {0}")]
    Render(#[from] ieve_sim::render::RenderError),
    #[error("house {house}: no anchor: {reason}")]
    NoGoals { house: String, reason: String },
    #[error("matcher: {0}")]
    Matcher(String),
    #[error("{0}")]
    Other(String),
}

impl From<ieve_io::Error> for ReidError {
    fn from(e: ieve_io::Error) -> Self {
        match e.into_io() {
            Ok((path, error)) => ReidError::Io { path, error },
            Err(e) => ReidError::Format {
                path: e.path,
                message: e.kind.to_string(),
            },
        }
    }
}
