//! Synthetic ω (issue 14 §4): instead of matching, each step's ω is drawn, independently of
//! every other step, from a re-ID split's distributions — the positives of the level when the
//! object judged is the goal instance, the look-alike negatives of the level otherwise. Run
//! beside the real matcher on the same episodes, it separates what the switch logic does from
//! what the world's views do (views of one room that match as a room are correlated across
//! steps; these draws are not). Privileged: the agent is told which object is the goal, for
//! this draw only.

use std::path::Path;

use ieve_sim::nav::SplitMix64;
use serde::{Deserialize, Serialize};

pub const OMEGA_FORMAT: &str = "ieve-omega-distributions/1";

/// ω of a re-ID split, by level (`ieve reid omega` writes it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OmegaDistributions {
    pub format: String,
    /// Where the numbers come from (the pairs folder, the matcher).
    pub source: String,
    /// Upper edges of the easy and the medium band, metres (hard beyond).
    pub band_edges_m: [f32; 2],
    /// ω of the positive views of each level (easy, medium, hard).
    pub positives: [Vec<u32>; 3],
    /// ω of the negative views facing a same-category look-alike, per level.
    pub negatives: [Vec<u32>; 3],
}

impl OmegaDistributions {
    pub fn read(path: &Path) -> Result<OmegaDistributions, String> {
        let name = path.display();
        // Errors name the file, the field's path (`positives[1][4]`), line and column.
        let d: OmegaDistributions = ieve_io::json::read(path).map_err(|e| e.to_string())?;
        d.validate().map_err(|m| format!("{name}: {m}"))?;
        Ok(d)
    }

    pub fn validate(&self) -> Result<(), String> {
        if self.format != OMEGA_FORMAT {
            return Err(format!(
                "field format: {:?}, expected {OMEGA_FORMAT:?}",
                self.format
            ));
        }
        let [a, b] = self.band_edges_m;
        if !(a.is_finite() && b.is_finite() && 0.0 < a && a < b) {
            return Err(format!(
                "field band_edges_m: {a}, {b}: need 0 < easy < medium"
            ));
        }
        for (field, sets) in [
            ("positives", &self.positives),
            ("negatives", &self.negatives),
        ] {
            if let Some(l) = sets.iter().position(Vec::is_empty) {
                return Err(format!("field {field}[{l}]: empty"));
            }
        }
        Ok(())
    }

    /// The level of an object at `d_m` (unknown: hard).
    pub fn level(&self, d_m: Option<f32>) -> usize {
        match d_m {
            Some(d) if d < self.band_edges_m[0] => 0,
            Some(d) if d < self.band_edges_m[1] => 1,
            _ => 2,
        }
    }

    /// One draw: a positive of the level when the object is the goal, else a negative.
    pub fn draw(&self, object_is_goal: bool, d_m: Option<f32>, rng: &mut SplitMix64) -> f32 {
        let set = if object_is_goal {
            &self.positives
        } else {
            &self.negatives
        };
        let v = &set[self.level(d_m)];
        v[(rng.next_u64() % v.len() as u64) as usize] as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_come_from_the_level_and_label_of_the_object() {
        let d = OmegaDistributions {
            format: OMEGA_FORMAT.into(),
            source: "test".into(),
            band_edges_m: [1.5, 3.0],
            positives: [vec![100], vec![50, 51], vec![20]],
            negatives: [vec![9], vec![5], vec![1, 2]],
        };
        d.validate().unwrap();
        let mut rng = SplitMix64::new(1);
        assert_eq!(d.draw(true, Some(1.0), &mut rng), 100.0);
        assert_eq!(d.draw(false, Some(1.0), &mut rng), 9.0);
        assert!([50.0, 51.0].contains(&d.draw(true, Some(2.0), &mut rng)));
        assert!([1.0, 2.0].contains(&d.draw(false, None, &mut rng)));
        assert_eq!(d.draw(true, Some(7.0), &mut rng), 20.0);
        let mut bad = d.clone();
        bad.negatives[1].clear();
        assert!(bad.validate().unwrap_err().contains("negatives[1]"));
    }
}
