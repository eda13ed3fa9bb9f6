//! The switch policy f_switch (paper eq. 3) as a pure function of one step's evidence.
//!
//! The release's rule (`XiaohanLei/IEVE`, `agents/instance_exp.py` @ 5c177bc,
//! `instance_discriminator`), evaluated every step in this order (thresholds from
//! [`SwitchThresholds`]; ω = matches between the whole view and the whole goal image; the
//! agent measures d and chooses the object, see `IeveAgent`):
//! 1. a confirmed goal exists → exploit it (`elif self.global_goal is not None:
//!    planner_inputs['found_goal'] = 1`), sticky for the rest of the episode;
//! 2. the agent is stuck → unstuck (`elif self.been_stuck:`);
//! 3. a goal-class detection is in view (`elif planner_inputs['found_goal'] == 1:`); the
//!    object is the temporary goal if one is set, else the detection:
//!    d unknown → reject (`if goal_dis is None: ... self.goal_map_mask[...] = 0`);
//!    ω > upper(d) → exploit (`if match_points > 100:`); d < decide distance → exploit if ω
//!    is above the close threshold, which the thresholds file gives as upper(d) there
//!    (`if goal_dis < 150: if match_points > 60:`), else reject; otherwise verify (`else:
//!    new_goal_map = goal_map * self.goal_map_mask[...]; ... self.temp_goal = temp_goal`);
//! 4. no detection but a temporary goal: keep navigating to it; d unknown → reject it; once
//!    d < reject distance, ω < lower → reject (`if goal_dis < 100: ... if match_points < 60:`),
//!    otherwise keep waiting: the release never confirms here. (Named deviations:
//!    `confirm_temp_goal_without_detection`, `keep_unreachable_temp_goal`.)
//! 5. otherwise explore.
//!
//! `ee` (exploration–exploitation, the release's `instance_discriminator_v1`): exploit the
//! detection once ω exceeds one fixed threshold (`if match_points > 100:`); never verify,
//! never reject, and no stuck branch (`if self.global_goal is not None: ... elif
//! planner_inputs['found_goal'] == 1:`; named deviation: `ee_recovers_when_stuck`).

use serde::{Deserialize, Serialize};

use crate::config::EveDeviations;
use crate::thresholds::SwitchThresholds;

/// The agent's decision mode: IEVE's explore / verify / exploit, and recovery from being stuck.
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

/// One step's evidence about the candidate in view.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CandidateEvidence {
    /// FMM distance to the candidate's cells, metres; `None` when unreachable or implausible.
    pub d_m: Option<f32>,
    /// ω, matches.
    pub matches: f32,
}

/// One step's evidence about the temporary goal (when no candidate is in view).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TempGoalEvidence {
    pub d_m: Option<f32>,
    /// ω of this frame, when the matcher ran.
    pub matches: Option<f32>,
}

/// What f_switch sees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwitchInput {
    pub confirmed: bool,
    pub stuck: bool,
    pub candidate: Option<CandidateEvidence>,
    pub temp_goal: Option<TempGoalEvidence>,
}

/// The rule that fired.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Decision {
    ExploitConfirmed,
    Unstuck,
    /// Candidate in view, d unknown: reject it.
    RejectUnreachable,
    /// Candidate in view, ω above the upper threshold: confirm and exploit it.
    ExploitCandidate,
    /// Candidate in view and close, ω not above the threshold: reject it.
    RejectClose,
    /// Candidate in view and far: navigate toward it (temporary goal).
    VerifyCandidate,
    /// No candidate in view: keep navigating to the temporary goal.
    KeepVerifying,
    /// Temporary goal reached with too few matches: reject it.
    RejectTempGoal,
    /// Temporary goal reached with enough matches: confirm and exploit it.
    ExploitTempGoal,
    Explore,
}

impl Decision {
    pub fn mode(self) -> Mode {
        match self {
            Decision::ExploitConfirmed | Decision::ExploitCandidate | Decision::ExploitTempGoal => {
                Mode::Exploit
            }
            Decision::Unstuck => Mode::Recover,
            Decision::VerifyCandidate | Decision::KeepVerifying => Mode::Verify,
            Decision::RejectUnreachable
            | Decision::RejectClose
            | Decision::RejectTempGoal
            | Decision::Explore => Mode::Explore,
        }
    }
}

/// What one step decided and about which object: the agent's half of the harness's failure
/// taxonomy (the harness resolves `target_xy_m` to a ground-truth instance; the agent never
/// learns which one it was).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepDecision {
    pub decision: Decision,
    /// Centroid of the map cells the decision is about (the candidate in view, the temporary
    /// goal or the confirmed goal), start frame (x forward, y left), metres.
    pub target_xy_m: Option<[f32; 2]>,
    /// d of that object, metres (`None`: unknown or implausible).
    pub d_m: Option<f32>,
    /// ω this step (IEVE: matches; Mod-IIN: summed confidences), when the matcher ran.
    pub matches: Option<f32>,
}

/// Which rule to apply.
#[derive(Clone, Copy, Debug)]
pub enum SwitchPolicy<'a> {
    Eve {
        thresholds: &'a SwitchThresholds,
        /// Only the temporary-goal deviations matter here.
        deviations: EveDeviations,
    },
    Ee {
        threshold_matches: f32,
        /// Take the stuck branch too (a deviation; the release's EE has none).
        recovers_when_stuck: bool,
    },
}

/// f_switch.
pub fn f_switch(input: &SwitchInput, policy: SwitchPolicy) -> Decision {
    if input.confirmed {
        return Decision::ExploitConfirmed;
    }
    let stuck_branch = match policy {
        SwitchPolicy::Eve { .. } => true,
        SwitchPolicy::Ee {
            recovers_when_stuck,
            ..
        } => recovers_when_stuck,
    };
    if input.stuck && stuck_branch {
        return Decision::Unstuck;
    }
    match policy {
        SwitchPolicy::Ee {
            threshold_matches, ..
        } => match input.candidate {
            Some(c) if c.matches > threshold_matches => Decision::ExploitCandidate,
            _ => Decision::Explore,
        },
        SwitchPolicy::Eve {
            thresholds: t,
            deviations,
        } => {
            if let Some(c) = input.candidate {
                let Some(d) = c.d_m else {
                    return Decision::RejectUnreachable;
                };
                if c.matches > t.upper_at(d) {
                    Decision::ExploitCandidate
                } else if d < t.decide_distance_m {
                    Decision::RejectClose
                } else {
                    Decision::VerifyCandidate
                }
            } else if let Some(g) = input.temp_goal {
                match (g.d_m, g.matches) {
                    (None, _) if !deviations.keep_unreachable_temp_goal => Decision::RejectTempGoal,
                    (Some(d), Some(w)) if d < t.reject_distance_m => {
                        if w < t.lower_matches {
                            Decision::RejectTempGoal
                        } else if deviations.confirm_temp_goal_without_detection {
                            Decision::ExploitTempGoal
                        } else {
                            Decision::KeepVerifying
                        }
                    }
                    _ => Decision::KeepVerifying,
                }
            } else {
                Decision::Explore
            }
        }
    }
}
