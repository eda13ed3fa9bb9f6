//! [`IeveConfig`]: every replaceable part of the agent as serde data (a JSON file for
//! `ieve run --agent ieve --config FILE`), with the released IEVE numbers scaled to our
//! embodiment as defaults.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde::{Deserialize, Serialize};

use crate::global_policy::ExplorePolicy;
use crate::mapping::MapSpec;
use crate::matching::{MatcherKind, MatcherSpec};
use crate::mod_iin::ModIinConfig;
use crate::names::kebab_names;
use crate::onnx::{OnnxError, models_dir};
use crate::perception::{NoiseSpec, PerceptionKind};
use crate::planner::PlannerSpec;
use crate::segmenter::{OnnxSegSpec, Segmenter};
use crate::thresholds::SwitchThresholds;

pub const CONFIG_FORMAT: &str = "ieve-agent-config/1";

/// The switch policy f_switch (paper eq. 3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SwitchKind {
    /// Exploration–verification–exploitation with [`SwitchThresholds`].
    Eve,
    /// Exploration–exploitation: exploit once ω exceeds one fixed threshold, no verification, no
    /// rejection (the paper's baseline).
    Ee,
}

/// How the agent explores while it has no candidate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ExploreKind {
    /// The FMM-nearest cell on the boundary of the (eroded) unexplored area (Mod-IIN).
    Frontier,
    /// A random map cell, renewed every `random_goal_every_steps` steps.
    Random,
    /// The learned global policy (the release's `RL_Policy`, [`crate::global_policy`]): a
    /// long-term goal from the map every `random_goal_every_steps` steps (the release's
    /// `num_local_steps`, 10); where the planner cannot reach it, the frontier's.
    Rl,
}

kebab_names!(SwitchKind { Eve => "eve", Ee => "ee" });
kebab_names!(ExploreKind { Frontier => "frontier", Random => "random", Rl => "rl" });

/// Instance classification of the goal image (the paper's second method, the release's rule).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ClassifySpec {
    /// A segment qualifies when its box is taller or wider than this share of the image side.
    pub min_box_fraction: f32,
    /// ... and its box centre lies within this share of the image width of the image centre
    /// (the release: √2 / 6).
    pub max_centre_offset_fraction: f32,
}

impl Default for ClassifySpec {
    fn default() -> Self {
        ClassifySpec {
            min_box_fraction: 1.0 / 6.0,
            max_centre_offset_fraction: std::f32::consts::SQRT_2 / 6.0,
        }
    }
}

/// The ways this project's IEVE once differed from the release (`XiaohanLei/IEVE`,
/// `agents/instance_exp.py` @ 5c177bc: `instance_discriminator` for EVE,
/// `instance_discriminator_v1` for EE, `_plan` for the stuck rule), each kept as a named
/// option, off by default, so its effect can be measured on the same episodes (issues 14 and
/// 34). All off is the release's rule; [`EveDeviations::ALL`] is the rule this project ran
/// before issue 14.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EveDeviations {
    /// With no goal-class detection in view, confirm the temporary goal once within the reject
    /// distance with ω ≥ lower. The release only rejects there — `if goal_dis < 100: ... if
    /// match_points < 60: ... self.temp_goal = None` — and never confirms without a detection.
    pub confirm_temp_goal_without_detection: bool,
    /// With no detection in view, keep a temporary goal whose d is unknown. The release
    /// rejects it: `if goal_dis is not None: ... else: ... self.goal_map_mask[...] = 0;
    /// self.temp_goal = None` ("temp goal unavigable !").
    pub keep_unreachable_temp_goal: bool,
    /// Never consider a detection whose cells are mostly rejected. The release takes the
    /// largest detection whatever the mask (`id_lo_whwh_speci = sorted(...)`, then `if
    /// match_points > 100: ... self.global_goal = global_goal` with no mask); the mask only
    /// filters new temporary goals (`new_goal_map = goal_map * self.goal_map_mask`).
    pub skip_rejected_candidates: bool,
    /// Re-target the temporary goal to the detection in view every step. The release keeps it,
    /// and decides on its distance, until it is confirmed or rejected: `if self.temp_goal is
    /// not None: goal_map = ...(self.temp_goal ...); goal_dis =
    /// self.compute_temp_goal_distance(map_pred, goal_map, ...)`.
    pub retarget_temp_goal: bool,
    /// Measure d to the object's cells. The release measures it to the goal dilated by
    /// disk(10) (`selem = skimage.morphology.disk(10); goal = cv2.dilate(goal, selem)` in
    /// `compute_temp_goal_distance`), so its decisions happen 0.5 m farther out.
    pub distance_to_object: bool,
    /// Rank detections by pixel area. The release ranks them by box diagonal: `key=lambda s:
    /// (s[2][2]-s[2][0])**2+(s[2][3]-s[2][1])**2, reverse=True`.
    pub candidate_by_area: bool,
    /// Merge later detections near the confirmed goal into it. The release's goal map is
    /// fixed once set: `elif self.global_goal is not None: ... goal_map =
    /// pu.threshold_pose_map(self.global_goal, ...)`.
    pub refine_confirmed_goal: bool,
    /// EE recovers when stuck, as EVE does. The release's EE (`instance_discriminator_v1`)
    /// has no `elif self.been_stuck:` branch: stuck or not, it matches every detection and
    /// otherwise explores.
    pub ee_recovers_when_stuck: bool,
    /// Stay in recovery (no matching) until the recovery goal is reached, unplannable or
    /// `unstuck_max_steps` old. The release ends it at the first step that moved the agent
    /// 5 cm: `if abs(x1 - x2) >= 0.05 or abs(y1 - y2) >= 0.05: self.been_stuck = False;
    /// self.stuck_goal = None` (`_plan`), and matching resumes.
    pub recover_until_goal: bool,
    /// With ground-truth perception, render colour only when the previous step had a
    /// candidate or a temporary goal, so the frame where a candidate first appears is never
    /// matched. The release matches every frame with a goal-class detection
    /// (`planner_inputs["found_goal"] = (id_lo_whwh_speci != [])`, then
    /// `self.local_feature_match_lightglue()`); the agent asks for that frame's colour.
    pub colour_after_candidate: bool,
    /// A candidate's cells only from points within the map's vision range (5 m), and no cells
    /// for a detection none of whose sampled points has depth. The release projects every
    /// pixel of the detection by its depth and bearing (`compute_ins_goal_map`: `goal_dis =
    /// self.obs[3, :, :][depth_h, depth_w] / self.args.map_resolution`, no range cut), and
    /// when none lands, a disk of 10 cells at the box's depth peak
    /// (`skimage.draw.ellipse(goal[0], goal[1], 10, 10, ...)`).
    pub candidates_within_vision_range: bool,
    /// Mark every rejected object's cells grown to a 7 × 7 square as rejected. The release
    /// dilates by `skimage.morphology.disk(1)` when a close candidate has too few matches and
    /// by `disk(3)` when it is unreachable or a temporary goal is rejected without a detection
    /// (`selem = skimage.morphology.disk(1); goal_map = skimage.morphology.dilation(goal_map,
    /// selem); self.goal_map_mask[gx1:gx2, gy1:gy2][goal_map > 0] = 0`).
    pub square_rejection: bool,
}

impl EveDeviations {
    /// Every deviation on: the rule this project ran before issue 14.
    pub const ALL: EveDeviations = EveDeviations {
        confirm_temp_goal_without_detection: true,
        keep_unreachable_temp_goal: true,
        skip_rejected_candidates: true,
        retarget_temp_goal: true,
        distance_to_object: true,
        candidate_by_area: true,
        refine_confirmed_goal: true,
        ee_recovers_when_stuck: true,
        recover_until_goal: true,
        colour_after_candidate: true,
        candidates_within_vision_range: true,
        square_rejection: true,
    };
}

/// Where ω comes from.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", deny_unknown_fields)]
pub enum OmegaSource {
    /// The matcher, on the view and the goal image.
    #[default]
    Matcher,
    /// Draws from a re-ID split's distributions ([`crate::synthetic`]; a file written by
    /// `ieve reid omega`); needs a ground-truth perception backend.
    Synthetic { distributions: std::path::PathBuf },
}

/// The whole agent.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IeveConfig {
    pub format: String,
    pub perception: PerceptionKind,
    /// Error model of `noisy-semantic` (ignored by the other backends).
    pub noise: NoiseSpec,
    /// The model of `onnx`, required with it (ignored by the other backends; boxed: it is large
    /// and usually absent).
    pub onnx: Option<Box<OnnxSegSpec>>,
    pub switch: SwitchKind,
    /// f_switch thresholds of `eve` (the file `ieve reid calibrate` writes can be pasted here,
    /// or given with `--thresholds`).
    pub thresholds: SwitchThresholds,
    /// Departures of `eve` from the release (all off: the release).
    pub deviations: EveDeviations,
    /// Where ω comes from (default: the matcher).
    pub omega: OmegaSource,
    /// The single threshold of `ee`: exploit when ω exceeds it, matches (the release's
    /// `instance_discriminator_v1`: `if match_points > 100`, DISK at 2,048 keypoints).
    pub ee_threshold_matches: f32,
    pub explore: ExploreKind,
    /// `random` and `rl` exploration pick a new goal this often, steps.
    pub random_goal_every_steps: u32,
    /// The ONNX file of `rl` (default: the committed policy,
    /// [`crate::global_policy::default_policy_path`]; ignored by the others).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub explore_policy: Option<PathBuf>,
    pub matcher: MatcherSpec,
    pub classify: ClassifySpec,
    pub map: MapSpec,
    pub planner: PlannerSpec,
    /// Mixed into each episode's seed (random exploration, unstuck goals, noisy perception).
    pub seed: u64,
}

impl Default for IeveConfig {
    fn default() -> Self {
        IeveConfig {
            format: CONFIG_FORMAT.into(),
            perception: PerceptionKind::GtSemantic,
            noise: NoiseSpec::default(),
            onnx: None,
            switch: SwitchKind::Eve,
            thresholds: SwitchThresholds::default(),
            deviations: EveDeviations::default(),
            omega: OmegaSource::Matcher,
            ee_threshold_matches: 100.0,
            explore: ExploreKind::Frontier,
            random_goal_every_steps: 10,
            explore_policy: None,
            matcher: MatcherSpec::for_kind(MatcherKind::DiskLightglue),
            classify: ClassifySpec::default(),
            map: MapSpec::default(),
            planner: PlannerSpec::default(),
            seed: 0,
        }
    }
}

/// A configuration that cannot be used; names the source and the field.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{path}: {error}")]
    Io { path: String, error: std::io::Error },
    #[error("{path}: {message}")]
    Invalid { path: String, message: String },
}

impl IeveConfig {
    /// Whether this configuration runs the matcher (the oracle knows the goal instance;
    /// synthetic ω is drawn).
    pub fn uses_matcher(&self) -> bool {
        self.perception != PerceptionKind::Oracle && self.omega == OmegaSource::Matcher
    }

    /// Checks every field; `source` names the file (or "defaults") in messages.
    pub fn validate(&self, source: &str) -> Result<(), ConfigError> {
        let bad = |message: String| ConfigError::Invalid {
            path: source.into(),
            message,
        };
        if self.format != CONFIG_FORMAT {
            return Err(bad(format!(
                "field format: {:?}, expected {CONFIG_FORMAT:?}",
                self.format
            )));
        }
        self.thresholds
            .validate(&format!("{source}: field thresholds"))
            .map_err(|e| bad(e.to_string()))?;
        if !(self.ee_threshold_matches.is_finite() && self.ee_threshold_matches >= 0.0) {
            return Err(bad(format!(
                "field ee_threshold_matches: {} must be finite and ≥ 0",
                self.ee_threshold_matches
            )));
        }
        if matches!(self.omega, OmegaSource::Synthetic { .. })
            && !self.perception.reads_ground_truth()
        {
            return Err(bad(format!(
                "field omega: synthetic ω needs a ground-truth perception backend, not {}",
                self.perception
            )));
        }
        if self.random_goal_every_steps == 0 {
            return Err(bad("field random_goal_every_steps: must be ≥ 1".into()));
        }
        self.noise
            .validate()
            .map_err(|m| bad(format!("field noise: {m}")))?;
        match &self.onnx {
            Some(o) => o.validate().map_err(|m| bad(format!("field onnx.{m}")))?,
            None if self.perception == PerceptionKind::Onnx => {
                return Err(bad(
                    "field onnx: missing, perception onnx needs it (its model and class_map; \
                     on the command line --seg-model and --class-map)"
                        .into(),
                ));
            }
            None => {}
        }
        self.map
            .validate()
            .map_err(|m| bad(format!("field map: {m}")))?;
        self.matcher
            .validate()
            .map_err(|m| bad(format!("field matcher.{m}")))?;
        self.planner
            .validate()
            .map_err(|m| bad(format!("field planner: {m}")))?;
        Ok(())
    }

    pub fn read(path: &Path) -> Result<IeveConfig, ConfigError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
            path: name.clone(),
            error: source,
        })?;
        let invalid = |message: String| ConfigError::Invalid {
            path: name.clone(),
            message,
        };
        // serde reads a struct from an array too: `[]` would be the defaults.
        if !text.trim_start().starts_with('{') {
            return Err(invalid(
                "not a JSON object (an IEVE configuration is one)".into(),
            ));
        }
        // Errors name the field's path (`matcher.threads`), line and column.
        let c: IeveConfig =
            ieve_io::json::parse(&text, path).map_err(|e| invalid(e.kind.to_string()))?;
        c.validate(&name)?;
        Ok(c)
    }
}

/// The segmenter takes only its [`OnnxSegSpec`] and a folder ([`Segmenter::load`]); this is
/// where an [`IeveConfig`] is read for them, so that `segmenter` does not depend on `config`.
impl Segmenter {
    /// The segmenter `config` needs: `None` unless its perception is `onnx`. The runtime library
    /// comes from the matcher's models folder.
    pub fn for_config(config: &IeveConfig) -> Result<Option<Arc<Segmenter>>, OnnxError> {
        Segmenter::for_perception(
            config.perception,
            config.onnx.as_deref(),
            config.matcher.models_dir.as_deref(),
        )
    }

    /// The same for Mod-IIN, whose goal mask is its only use of perception: `None` unless it
    /// segments its goal image with `onnx`.
    pub fn for_mod_iin(config: &ModIinConfig) -> Result<Option<Arc<Segmenter>>, OnnxError> {
        if !config.mask_goal_keypoints {
            return Ok(None);
        }
        Segmenter::for_perception(
            config.perception,
            config.onnx.as_deref(),
            config.matcher.models_dir.as_deref(),
        )
    }

    /// The model of perception `kind` (`None` unless it is `onnx`), loaded with the runtime
    /// library of the models folder `models`.
    fn for_perception(
        kind: PerceptionKind,
        spec: Option<&OnnxSegSpec>,
        models: Option<&Path>,
    ) -> Result<Option<Arc<Segmenter>>, OnnxError> {
        if kind != PerceptionKind::Onnx {
            return Ok(None);
        }
        let spec = spec.ok_or_else(|| {
            OnnxError::BadInput("perception onnx: the field onnx is missing".into())
        })?;
        Segmenter::load(spec, &models_dir(models)).map(|s| Some(Arc::new(s)))
    }
}

impl ExplorePolicy {
    /// The policy `config` needs: `None` unless it explores with `rl`. The runtime library
    /// comes from the matcher's models folder.
    pub fn for_config(config: &IeveConfig) -> Result<Option<Arc<ExplorePolicy>>, OnnxError> {
        if config.explore != ExploreKind::Rl {
            return Ok(None);
        }
        let path = config
            .explore_policy
            .clone()
            .unwrap_or_else(crate::global_policy::default_policy_path);
        let dir = models_dir(config.matcher.models_dir.as_deref());
        ExplorePolicy::load(&path, &dir).map(|p| Some(Arc::new(p)))
    }
}

#[cfg(test)]
#[expect(
    clippy::disallowed_methods,
    reason = "tests: JSON typed here or written by our own code, not a user's file"
)]
mod tests {
    use super::*;

    #[test]
    fn defaults_round_trip_and_bad_fields_are_named() {
        let c = IeveConfig::default();
        c.validate("defaults").unwrap();
        let json = serde_json::to_string(&c).unwrap();
        assert_eq!(serde_json::from_str::<IeveConfig>(&json).unwrap(), c);
        let partial: IeveConfig =
            serde_json::from_str(r#"{"perception":"oracle","explore":"random"}"#).unwrap();
        assert_eq!(partial.perception, PerceptionKind::Oracle);
        assert_eq!(partial.explore, ExploreKind::Random);
        let mut bad = c.clone();
        bad.random_goal_every_steps = 0;
        let e = bad.validate("x.json").unwrap_err().to_string();
        assert!(
            e.contains("x.json") && e.contains("random_goal_every_steps"),
            "{e}"
        );
        assert!(serde_json::from_str::<IeveConfig>(r#"{"perceptoin":"oracle"}"#).is_err());
        // Synthetic ω reads the goal's identity from the ground truth: not with `onnx`.
        let syn: IeveConfig = serde_json::from_str(
            r#"{"omega": {"synthetic": {"distributions": "d.json"}}, "perception": "onnx",
                "onnx": {"model": "m.onnx", "class_map": "c.json"}}"#,
        )
        .unwrap();
        assert!(!syn.uses_matcher());
        let e = syn.validate("s.json").unwrap_err().to_string();
        assert!(e.contains("field omega") && e.contains("onnx"), "{e}");
        // All deviations off is the release; the config names each one.
        assert_eq!(c.deviations, EveDeviations::default());
        let legacy: IeveConfig =
            serde_json::from_str(r#"{"deviations": {"retarget_temp_goal": true}}"#).unwrap();
        assert!(legacy.deviations.retarget_temp_goal && !legacy.deviations.candidate_by_area);
        assert_eq!("ee".parse::<SwitchKind>().unwrap(), SwitchKind::Ee);
        assert_eq!("rl".parse::<ExploreKind>().unwrap(), ExploreKind::Rl);
        assert!(
            "learned"
                .parse::<ExploreKind>()
                .unwrap_err()
                .contains("frontier")
        );
        // The policy's path is left out of a config that does not name one (run plans compare
        // configs as written).
        assert!(
            !serde_json::to_string(&c)
                .unwrap()
                .contains("explore_policy")
        );
    }
}
