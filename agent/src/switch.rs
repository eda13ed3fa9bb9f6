//! The switch policy f_switch (paper eq. 3) as a pure function of one step's evidence.
//!
//! The released rule, evaluated every step in this order (thresholds from
//! [`SwitchThresholds`]; d = FMM distance to the candidate's projected cells, ω = matches between
//! the whole view and the whole goal image):
//! 1. a confirmed goal exists → exploit it (sticky for the rest of the episode);
//! 2. the agent is stuck → unstuck;
//! 3. a candidate (the largest goal-class detection not in the rejected mask) is in view:
//!    d unknown (unreachable, or geodesic ≥ 2 × Euclidean) → reject; ω > upper(d) → exploit;
//!    d < decide distance → reject; otherwise verify (the candidate becomes the temporary goal);
//! 4. no candidate but a temporary goal: keep verifying; once d < reject distance decide —
//!    ω < lower → reject, otherwise exploit (the release leaves this case undecided, which
//!    parks the agent at the goal; we close it);
//! 5. otherwise explore.
//!
//! `ee` (exploration–exploitation, the paper's baseline): exploit a candidate once ω exceeds
//! one fixed threshold; never verify, never reject.

use serde::{Deserialize, Serialize};

use crate::thresholds::SwitchThresholds;

/// The agent's mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    Explore,
    Verify,
    Exploit,
    Unstuck,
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
            Decision::Unstuck => Mode::Unstuck,
            Decision::VerifyCandidate | Decision::KeepVerifying => Mode::Verify,
            Decision::RejectUnreachable
            | Decision::RejectClose
            | Decision::RejectTempGoal
            | Decision::Explore => Mode::Explore,
        }
    }
}

/// Which rule to apply.
#[derive(Clone, Copy, Debug)]
pub enum SwitchPolicy<'a> {
    Eve(&'a SwitchThresholds),
    Ee { threshold_matches: f32 },
}

/// f_switch.
pub fn f_switch(input: &SwitchInput, policy: SwitchPolicy) -> Decision {
    if input.confirmed {
        return Decision::ExploitConfirmed;
    }
    if input.stuck {
        return Decision::Unstuck;
    }
    match policy {
        SwitchPolicy::Ee { threshold_matches } => match input.candidate {
            Some(c) if c.matches > threshold_matches => Decision::ExploitCandidate,
            _ => Decision::Explore,
        },
        SwitchPolicy::Eve(t) => {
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
                    (Some(d), Some(w)) if d < t.reject_distance_m => {
                        if w < t.lower_matches {
                            Decision::RejectTempGoal
                        } else {
                            Decision::ExploitTempGoal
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
