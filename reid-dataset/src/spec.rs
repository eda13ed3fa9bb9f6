//! The generator's settings ([`ReidSpec`]) and the closed sets it uses ([`Level`], [`Label`],
//! [`NegativeKind`]): plain serde data, checked by [`ReidSpec::validate`].

use ieve_sim::nav::NavSpec;
use ieve_sim::render::CameraSpec;
use ieve_sim::sampling::SamplingSpec;
use serde::{Deserialize, Serialize};

use crate::ReidError;

/// Format tag of `spec.json`.
pub const SPEC_FORMAT: &str = "ieve-reid-spec/1";

/// Difficulty level of a sample: the distance from the viewpoint to the object it is judged on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Level {
    Easy,
    Medium,
    Hard,
}

impl Level {
    pub const ALL: [Level; 3] = [Level::Easy, Level::Medium, Level::Hard];

    pub fn name(self) -> &'static str {
        match self {
            Level::Easy => "easy",
            Level::Medium => "medium",
            Level::Hard => "hard",
        }
    }
}

impl std::fmt::Display for Level {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Whether the target instance is in the view.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Label {
    Positive,
    Negative,
}

/// How a negative was drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NegativeKind {
    /// Facing a same-category look-alike of the target (the hard negatives); the level's
    /// distance is to the look-alike, the candidate an agent would be judging.
    Lookalike,
    /// A random heading at the level's distance from the target, target not visible (the
    /// paper's negatives).
    Random,
}

/// One difficulty band: distances in `[min_m, max_m)`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LevelBand {
    pub level: Level,
    pub min_m: f32,
    pub max_m: f32,
}

impl LevelBand {
    pub fn contains(&self, d_m: f32) -> bool {
        d_m >= self.min_m && d_m < self.max_m
    }
}

/// Everything that decides what the generator writes (plain data; `spec.json`).
///
/// Distances are horizontal (x/z) from the robot's position to the nearest point of the judged
/// object's box footprint — what the agent's `d` measures (the distance to the candidate's
/// projected map cells). Defaults: easy `[0, 1.5)` m (the release decides at once within 1.5 m),
/// medium `[1.5, 3)` m, hard `[3, 5)` m (5 m is the mapping range); 10 positives and 10 negatives
/// per level, half of the negatives facing look-alikes when the house has any.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReidSpec {
    pub format: String,
    /// Root seed: every anchor draws from a generator seeded by this and the anchor's id.
    pub seed: u64,
    /// The difficulty bands, one per level, in level order.
    pub levels: Vec<LevelBand>,
    pub positives_per_level: usize,
    pub negatives_per_level: usize,
    /// Share of each level's negatives drawn facing a same-category look-alike (when the house
    /// has one; the rest, and any look-alike slot that cannot be filled, are random negatives).
    pub lookalike_negative_share: f32,
    /// A positive needs the target on at least this share of the frame's pixels.
    pub min_target_share: f32,
    /// A look-alike negative needs the look-alike on at least this share of the frame.
    pub min_lookalike_share: f32,
    /// The agent's camera (intrinsics and image size; its numbers or a preset's name); its
    /// height is `camera_height_m`.
    #[serde(deserialize_with = "ieve_sim::render::spec_or_preset")]
    pub camera: CameraSpec,
    /// Camera height above the floor, m (the embodiment's).
    pub camera_height_m: f32,
    /// Size `[width, height]` of the id renders that screen viewpoints before the full render
    /// (same hfov, so the same shares up to resolution).
    pub screen_px: [u32; 2],
    /// Heading jitter around facing the object, degrees (uniform ±).
    pub yaw_jitter_deg: f32,
    /// Pitch jitter around aiming at the object's centre, degrees (uniform ±).
    pub pitch_jitter_deg: f32,
    /// Camera pitch limits `[down, up]`, degrees; random negatives draw pitch uniformly in it.
    pub pitch_range_deg: [f32; 2],
    /// Viewpoints tried per sample before the slot is given up (counted as a shortfall).
    pub max_tries_per_sample: u32,
    /// The navigation grid (the robot's cylinder): viewpoints are navigable cells.
    pub nav: NavSpec,
    /// Goal sampling, used when the scenes have no episode file to take goals from.
    pub sampling: SamplingSpec,
    /// Approach sequences instead of the per-level samples (`ieve reid generate
    /// --sequences`): per anchor, views every agent step along a navigable path towards the
    /// target and towards same-category look-alikes. Absent: the per-level samples.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sequences: Option<SequenceSpec>,
}

/// How approach sequences are drawn (see [`ReidSpec::sequences`]).
///
/// An approach starts at a navigable point whose footprint distance to the judged object (the
/// target, or a look-alike) lies in `[start_m − start_band_m, start_m)`, follows the shortest
/// navigable path to the cells within `end_m` of the object, and takes a view every `step_m`
/// along it while the distance lies in `[end_m, start_m)`, facing the object with the spec's
/// jitter. A view is kept when the object covers the minimum share (and, approaching a
/// look-alike, no pixel of the target shows): the views f_switch would judge.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SequenceSpec {
    pub start_m: f32,
    pub start_band_m: f32,
    pub end_m: f32,
    /// Spacing of the views along the path, m (the release's forward step is 0.25 m).
    pub step_m: f32,
    /// Look-alikes approached per anchor, at most (the house's first ones by id).
    pub max_lookalikes: usize,
    /// Start points tried per approach before it is given up (counted as a shortfall).
    pub start_tries: u32,
}

impl Default for SequenceSpec {
    fn default() -> Self {
        SequenceSpec {
            start_m: 5.0,
            start_band_m: 0.5,
            end_m: 0.5,
            step_m: 0.25,
            max_lookalikes: 3,
            start_tries: 300,
        }
    }
}

impl SequenceSpec {
    fn validate(&self) -> Result<(), String> {
        let ok = |v: f32| v.is_finite() && v > 0.0;
        if !(ok(self.start_m) && ok(self.start_band_m) && ok(self.end_m) && ok(self.step_m)) {
            return Err(format!("{self:?}: distances must be finite and > 0"));
        }
        if self.end_m >= self.start_m - self.start_band_m {
            return Err(format!(
                "end_m {} must lie below the start band [{}, {})",
                self.end_m,
                self.start_m - self.start_band_m,
                self.start_m
            ));
        }
        if self.start_tries == 0 {
            return Err("start_tries must be ≥ 1".into());
        }
        Ok(())
    }
}

impl Default for ReidSpec {
    fn default() -> Self {
        ReidSpec {
            format: SPEC_FORMAT.into(),
            seed: 0,
            levels: vec![
                LevelBand {
                    level: Level::Easy,
                    min_m: 0.0,
                    max_m: 1.5,
                },
                LevelBand {
                    level: Level::Medium,
                    min_m: 1.5,
                    max_m: 3.0,
                },
                LevelBand {
                    level: Level::Hard,
                    min_m: 3.0,
                    max_m: 5.0,
                },
            ],
            positives_per_level: 10,
            negatives_per_level: 10,
            lookalike_negative_share: 0.5,
            min_target_share: 0.005,
            min_lookalike_share: 0.005,
            camera: CameraSpec::agent(),
            camera_height_m: 1.31,
            screen_px: [120, 160],
            yaw_jitter_deg: 10.0,
            pitch_jitter_deg: 5.0,
            pitch_range_deg: [-45.0, 10.0],
            max_tries_per_sample: 300,
            nav: NavSpec::default(),
            sampling: SamplingSpec::default(),
            sequences: None,
        }
    }
}

impl ReidSpec {
    /// The band of `level`.
    pub fn band(&self, level: Level) -> Option<&LevelBand> {
        self.levels.iter().find(|b| b.level == level)
    }

    /// The level whose band holds `d_m`.
    pub fn level_of(&self, d_m: f32) -> Option<Level> {
        self.levels
            .iter()
            .find(|b| b.contains(d_m))
            .map(|b| b.level)
    }

    /// Checks every field; the error names it and its value.
    pub fn validate(&self) -> Result<(), ReidError> {
        let bad = |m: String| Err(ReidError::Spec(m));
        if self.format != SPEC_FORMAT {
            return bad(format!(
                "format {:?}, expected {SPEC_FORMAT:?}",
                self.format
            ));
        }
        if self.levels.is_empty() {
            return bad("levels: at least one band is needed".into());
        }
        for (i, b) in self.levels.iter().enumerate() {
            if !(b.min_m.is_finite() && b.max_m.is_finite() && 0.0 <= b.min_m && b.min_m < b.max_m)
            {
                return bad(format!(
                    "levels[{i}] ({}): [{}, {}) m must be an ordered range ≥ 0",
                    b.level, b.min_m, b.max_m
                ));
            }
            if self.levels[..i].iter().any(|o| o.level == b.level) {
                return bad(format!("levels[{i}]: level {} appears twice", b.level));
            }
            if i > 0 && b.min_m < self.levels[i - 1].max_m {
                return bad(format!(
                    "levels[{i}] ({}): starts at {} m, inside the previous band (ends at {} m)",
                    b.level,
                    b.min_m,
                    self.levels[i - 1].max_m
                ));
            }
        }
        if self.positives_per_level + self.negatives_per_level == 0 {
            return bad("positives_per_level and negatives_per_level are both 0".into());
        }
        for (name, v) in [
            ("lookalike_negative_share", self.lookalike_negative_share),
            ("min_target_share", self.min_target_share),
            ("min_lookalike_share", self.min_lookalike_share),
        ] {
            if !(0.0..=1.0).contains(&v) {
                return bad(format!("{name} = {v} must lie in [0, 1]"));
            }
        }
        if self.min_target_share <= 0.0 {
            return bad("min_target_share must be > 0 (a positive must show the target)".into());
        }
        self.camera
            .validate()
            .map_err(|e| ReidError::Spec(format!("camera: {e}")))?;
        if self.screen_px.contains(&0) {
            return bad(format!("screen_px {:?} has a zero side", self.screen_px));
        }
        if !(self.camera_height_m > 0.0 && self.camera_height_m.is_finite()) {
            return bad(format!(
                "camera_height_m = {} must be > 0",
                self.camera_height_m
            ));
        }
        let [lo, hi] = self.pitch_range_deg;
        if !(lo <= hi && lo >= -90.0 && hi <= 90.0) {
            return bad(format!(
                "pitch_range_deg {:?} must be ordered within [-90, 90]",
                self.pitch_range_deg
            ));
        }
        if self.max_tries_per_sample == 0 {
            return bad("max_tries_per_sample must be ≥ 1".into());
        }
        self.nav
            .validate()
            .map_err(|e| ReidError::Spec(format!("nav: {e}")))?;
        self.sampling
            .validate()
            .map_err(|e| ReidError::Spec(format!("sampling: {e}")))?;
        if let Some(q) = &self.sequences {
            q.validate()
                .map_err(|e| ReidError::Spec(format!("sequences: {e}")))?;
        }
        Ok(())
    }

    /// The screening camera: the agent camera's hfov at `screen_px`.
    pub fn screen_camera(&self) -> CameraSpec {
        CameraSpec {
            width_px: self.screen_px[0],
            height_px: self.screen_px[1],
            ..self.camera
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bands_partition() {
        let s = ReidSpec::default();
        s.validate().unwrap();
        assert_eq!(s.level_of(0.2), Some(Level::Easy));
        assert_eq!(s.level_of(1.5), Some(Level::Medium));
        assert_eq!(s.level_of(4.99), Some(Level::Hard));
        assert_eq!(s.level_of(5.0), None);
    }

    #[test]
    fn sequence_settings_are_checked_and_absent_by_default() {
        let s = ReidSpec::default();
        // Absent from the file when off, so older spec.json files keep their fingerprint.
        assert!(!serde_json::to_string(&s).unwrap().contains("sequences"));
        let mut s = ReidSpec {
            sequences: Some(SequenceSpec::default()),
            ..s
        };
        s.validate().unwrap();
        if let Some(q) = s.sequences.as_mut() {
            q.end_m = 4.6;
        }
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains("sequences") && e.contains("end_m 4.6"), "{e}");
    }

    #[test]
    fn overlapping_bands_are_named() {
        let mut s = ReidSpec::default();
        s.levels[1].min_m = 1.0;
        let e = s.validate().unwrap_err().to_string();
        assert!(e.contains("levels[1]") && e.contains("medium"), "{e}");
    }
}
