//! The thresholds of the switch policy f_switch (paper eq. 3) as data: the file the re-ID
//! calibration writes (`ieve reid calibrate`) and the agent reads. The defaults are the released
//! IEVE rule: exploit when ω > 100 at any distance; within 1.5 m decide at once (ω > 60 exploit,
//! else reject); a temporary goal closer than 1.0 m with ω < 60 is rejected.

use std::path::Path;

use serde::{Deserialize, Serialize};

pub const THRESHOLDS_FORMAT: &str = "ieve-switch-thresholds/1";

/// Match-count thresholds of f_switch, as functions of the distance to the candidate.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SwitchThresholds {
    pub format: String,
    /// Upper threshold: exploit when ω > upper(d). Points `[distance_m, matches]`, sorted by
    /// distance, linear in between, constant outside; two points at one distance make a step
    /// (the later one holds from that distance on).
    pub upper: Vec<[f32; 2]>,
    /// Within this distance a candidate is decided at once: exploit above `upper`, else reject.
    pub decide_distance_m: f32,
    /// Lower threshold: a candidate being verified is rejected when it is closer than
    /// `reject_distance_m` and ω < `lower_matches`.
    pub lower_matches: f32,
    pub reject_distance_m: f32,
    /// Where these numbers came from (the release, or the calibration run that fitted them).
    pub source: String,
}

impl Default for SwitchThresholds {
    fn default() -> Self {
        SwitchThresholds {
            format: THRESHOLDS_FORMAT.into(),
            upper: vec![[0.0, 60.0], [1.5, 60.0], [1.5, 100.0]],
            decide_distance_m: 1.5,
            lower_matches: 60.0,
            reject_distance_m: 1.0,
            source: "released IEVE rule (100 / 60 matches, 1.5 m / 1.0 m)".into(),
        }
    }
}

/// A thresholds file that cannot be used; names the file and the field.
#[derive(Debug, thiserror::Error)]
pub enum ThresholdsError {
    #[error("{path}: {error}")]
    Io { path: String, error: std::io::Error },
    #[error("{path}: {message}")]
    Invalid { path: String, message: String },
}

impl SwitchThresholds {
    /// The upper threshold at distance `d_m`.
    pub fn upper_at(&self, d_m: f32) -> f32 {
        let pts = &self.upper;
        let Some(first) = pts.first() else {
            return f32::INFINITY;
        };
        if d_m < first[0] {
            return first[1];
        }
        // The last point at or before d (a step takes its later value at the step).
        let i = pts.iter().rposition(|p| p[0] <= d_m).unwrap_or(0);
        match pts.get(i + 1) {
            Some(next) if next[0] > pts[i][0] => {
                let t = (d_m - pts[i][0]) / (next[0] - pts[i][0]);
                pts[i][1] + t * (next[1] - pts[i][1])
            }
            _ => pts[i][1],
        }
    }

    /// Checks the fields; `path` names the source in messages.
    pub fn validate(&self, path: &str) -> Result<(), ThresholdsError> {
        let bad = |message: String| ThresholdsError::Invalid {
            path: path.into(),
            message,
        };
        if self.format != THRESHOLDS_FORMAT {
            return Err(bad(format!(
                "field format: {:?}, expected {THRESHOLDS_FORMAT:?}",
                self.format
            )));
        }
        if self.upper.is_empty() {
            return Err(bad(
                "field upper: needs at least one [distance_m, matches] point".into(),
            ));
        }
        for (i, p) in self.upper.iter().enumerate() {
            if !p[0].is_finite() || !p[1].is_finite() || p[0] < 0.0 || p[1] < 0.0 {
                return Err(bad(format!(
                    "field upper[{i}]: {p:?} must be finite and ≥ 0"
                )));
            }
            if i > 0 && p[0] < self.upper[i - 1][0] {
                return Err(bad(format!(
                    "field upper[{i}]: distances must not decrease"
                )));
            }
        }
        for (name, v) in [
            ("decide_distance_m", self.decide_distance_m),
            ("lower_matches", self.lower_matches),
            ("reject_distance_m", self.reject_distance_m),
        ] {
            if !v.is_finite() || v < 0.0 {
                return Err(bad(format!("field {name}: {v} must be finite and ≥ 0")));
            }
        }
        Ok(())
    }

    pub fn read(path: &Path) -> Result<SwitchThresholds, ThresholdsError> {
        let name = path.display().to_string();
        let t: SwitchThresholds = ieve_io::json::read(path).map_err(ThresholdsError::from)?;
        t.validate(&name)?;
        Ok(t)
    }

    /// Writes the file atomically ([`ieve_io::json::write_pretty`]: pretty JSON and a final
    /// newline, a temporary file, then rename).
    pub fn write(&self, path: &Path) -> Result<(), ThresholdsError> {
        ieve_io::json::write_pretty(path, self).map_err(ThresholdsError::from)
    }
}

impl From<ieve_io::Error> for ThresholdsError {
    fn from(e: ieve_io::Error) -> Self {
        let path = e.path.display().to_string();
        match e.kind {
            ieve_io::ErrorKind::Io(error) => ThresholdsError::Io { path, error },
            kind => ThresholdsError::Invalid {
                path,
                message: kind.to_string(),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn released_rule_is_a_step_at_1_5_m() {
        let t = SwitchThresholds::default();
        t.validate("default").unwrap();
        assert_eq!(t.upper_at(0.3), 60.0);
        assert_eq!(t.upper_at(1.49), 60.0);
        assert_eq!(t.upper_at(1.5), 100.0);
        assert_eq!(t.upper_at(7.0), 100.0);
    }

    #[test]
    fn linear_between_points_and_constant_outside() {
        let t = SwitchThresholds {
            upper: vec![[1.0, 40.0], [3.0, 80.0]],
            ..SwitchThresholds::default()
        };
        assert_eq!(t.upper_at(0.0), 40.0);
        assert!((t.upper_at(2.0) - 60.0).abs() < 1e-4);
        assert_eq!(t.upper_at(5.0), 80.0);
    }

    #[test]
    fn bad_files_name_the_field() {
        let t = SwitchThresholds {
            upper: vec![[2.0, 10.0], [1.0, 20.0]],
            ..SwitchThresholds::default()
        };
        let e = t.validate("x.json").unwrap_err().to_string();
        assert!(e.contains("x.json") && e.contains("upper[1]"), "{e}");
        let dir = std::env::temp_dir().join(format!("ieve-thr-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("t.json");
        SwitchThresholds::default().write(&p).unwrap();
        assert_eq!(
            SwitchThresholds::read(&p).unwrap(),
            SwitchThresholds::default()
        );
        std::fs::write(&p, "{\"format\": 3}").unwrap();
        let e = SwitchThresholds::read(&p).unwrap_err().to_string();
        assert!(e.contains("t.json"), "{e}");
        std::fs::write(&p, "{\"format\": \"x\", \"upper\": [[0, 1], [1, \"a\"]]}").unwrap();
        let e = SwitchThresholds::read(&p).unwrap_err().to_string();
        assert!(
            e.contains("t.json") && e.contains("at `upper[1][1]`"),
            "{e}"
        );
    }
}
