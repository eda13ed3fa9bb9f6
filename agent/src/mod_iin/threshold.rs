//! Mod-IIN's detection threshold as data: the release's number, or the one `ieve reid
//! calibrate` fitted on train approach sequences (`mod-iin-threshold.json`), with its source.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::thresholds::ThresholdsError;

/// Format tag of `mod-iin-threshold.json`.
pub const SCORE_THRESHOLD_FORMAT: &str = "ieve-mod-iin-threshold/1";

/// The release's summed-confidence threshold: `score_thresh: 24.5  # real-world experiments
/// used 6.0` (`instance_imagenav_hm3d.yaml`), set for SuperPoint (1,024 keypoints) + SuperGlue.
pub const RELEASE_SCORE_SUM: f32 = 24.5;

/// [`ScoreThreshold::matcher`] of the release's number: fitted for no matcher of ours.
pub const RELEASE_MATCHER: &str = "superpoint-superglue";

/// The release matches the view at `frame_width: 240` of the challenge camera's 480 pixels
/// (`obs_preprocessor.py`, `downscale`: `ds = rgb.shape[1] / self.frame_width`).
pub const RELEASE_VIEW_DOWNSCALE: u32 = 2;

/// The goal is found when the summed match confidences reach `score_sum` (the release:
/// `if score < self.goal_policy_config.score_thresh: continue`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScoreThreshold {
    pub format: String,
    /// Σ confidences of the whole-image matches at which the goal counts as found.
    pub score_sum: f32,
    /// The matcher the number was fitted for (`disk-lightglue`, `xfeat-lighterglue`), or
    /// [`RELEASE_MATCHER`] for the release's.
    pub matcher: String,
    /// That matcher's settings in the fit (`ieve reid evaluate`'s `matcher_settings`), for the
    /// record.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub matcher_settings: Option<String>,
    /// The view's downscale factor the fit matched at (a config using a fitted number must
    /// match at the same).
    pub view_downscale: u32,
    /// Where the number came from.
    pub source: String,
}

impl Default for ScoreThreshold {
    /// The release's 24.5, as it stands: not fitted for DISK or XFeat.
    fn default() -> Self {
        ScoreThreshold {
            format: SCORE_THRESHOLD_FORMAT.into(),
            score_sum: RELEASE_SCORE_SUM,
            matcher: RELEASE_MATCHER.into(),
            matcher_settings: None,
            view_downscale: RELEASE_VIEW_DOWNSCALE,
            source: "the release's score_thresh 24.5 (instance_imagenav_hm3d.yaml; SuperPoint \
                     1,024 keypoints + SuperGlue), not fitted for this matcher"
                .into(),
        }
    }
}

impl ScoreThreshold {
    /// Whether this is a fitted number (not the release's).
    pub fn is_fitted(&self) -> bool {
        self.matcher != RELEASE_MATCHER
    }

    /// Checks the fields; `path` names the source in messages.
    pub fn validate(&self, path: &str) -> Result<(), ThresholdsError> {
        let bad = |message: String| ThresholdsError::Invalid {
            path: path.into(),
            message,
        };
        if self.format != SCORE_THRESHOLD_FORMAT {
            return Err(bad(format!(
                "field format: {:?}, expected {SCORE_THRESHOLD_FORMAT:?}",
                self.format
            )));
        }
        if !(self.score_sum.is_finite() && self.score_sum > 0.0) {
            return Err(bad(format!(
                "field score_sum: {} must be finite and > 0",
                self.score_sum
            )));
        }
        if self.view_downscale == 0 {
            return Err(bad("field view_downscale: 0 must be ≥ 1".into()));
        }
        if self.matcher.trim().is_empty() {
            return Err(bad("field matcher: empty".into()));
        }
        Ok(())
    }

    pub fn read(path: &Path) -> Result<ScoreThreshold, ThresholdsError> {
        let t: ScoreThreshold = ieve_io::json::read(path).map_err(ThresholdsError::from)?;
        t.validate(&path.display().to_string())?;
        Ok(t)
    }

    /// Writes the file atomically (pretty JSON, a temporary file, then rename).
    pub fn write(&self, path: &Path) -> Result<(), ThresholdsError> {
        ieve_io::json::write_pretty(path, self).map_err(ThresholdsError::from)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_release_number_round_trips_and_bad_fields_are_named() {
        let t = ScoreThreshold::default();
        t.validate("default").unwrap();
        assert!(!t.is_fitted());
        let dir = std::env::temp_dir().join(format!("ieve-modiin-thr-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("mod-iin-threshold.json");
        t.write(&p).unwrap();
        assert_eq!(ScoreThreshold::read(&p).unwrap(), t);
        let zero = ScoreThreshold {
            score_sum: 0.0,
            ..t.clone()
        };
        zero.write(&p).unwrap();
        let e = ScoreThreshold::read(&p).unwrap_err().to_string();
        assert!(
            e.contains("mod-iin-threshold.json") && e.contains("score_sum"),
            "{e}"
        );
        std::fs::write(
            &p,
            "{\"format\": \"ieve-mod-iin-threshold/1\", \"score_sum\": \"x\"}",
        )
        .unwrap();
        let e = ScoreThreshold::read(&p).unwrap_err().to_string();
        assert!(e.contains("score_sum"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
