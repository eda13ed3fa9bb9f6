//! Benchmark suites as plain serde data: a list of variants (name, agent spec, the paper's
//! numbers to show beside it) run over the same episodes, and the orderings of the paper to
//! check. The built-in suites live as JSON in `bench/src/suites/` (embedded in the binary);
//! `--suite FILE.json` runs any other.

use std::fmt;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use ieve_sim::env::EnvSpec;
use ieve_sim::render::{CameraSpec, opt_spec_or_preset};
use serde::{Deserialize, Serialize};

use crate::agents::AgentSpec;

/// Format tag of a suite file.
pub const SUITE_FORMAT: &str = "ieve-bench-suite/1";

/// A suite: variants over the same episodes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Suite {
    pub format: String,
    /// Short name, e.g. `table1`.
    pub name: String,
    /// One paragraph: what the suite reproduces.
    pub description: String,
    /// Episodes run when `--episodes` is not given: a split folder or its `<split>.json.gz`,
    /// relative to the repository root.
    pub default_episodes: PathBuf,
    /// The environment every variant runs in (a variant's agent may ask for ground-truth
    /// instances on top, see [`AgentSpec::env`]).
    #[serde(default)]
    pub env: EnvSpec,
    pub variants: Vec<Variant>,
    /// The paper's orderings to test in our world.
    #[serde(default)]
    pub orderings: Vec<OrderingClaim>,
}

/// One row of a table: an agent configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variant {
    /// Directory name under the run folder: lower-case letters, digits and `-`.
    pub name: String,
    /// What the table shows.
    pub label: String,
    pub agent: AgentSpec,
    /// The head camera this variant sees through when it is not the suite's `env.camera`
    /// (its numbers or a preset's name, e.g. `"ieve-release"`).
    #[serde(
        default,
        deserialize_with = "opt_spec_or_preset",
        skip_serializing_if = "Option::is_none"
    )]
    pub camera: Option<CameraSpec>,
    /// Run this variant on only `limit` of the plan's episodes, evenly spaced through the
    /// plan's order (as `--limit` picks them). The runner takes the smaller subsets first, so
    /// a run cut short holds every variant on the same episodes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub limit: Option<usize>,
    /// The paper's numbers for the corresponding row, if it has one.
    #[serde(default)]
    pub paper: Option<PaperNumbers>,
}

/// Indices of `n` of `len` items evenly spaced through them (all of them when `n ≥ len`): the
/// one rule of `--limit` and [`Variant::limit`].
pub fn evenly_spaced(len: usize, n: usize) -> Vec<usize> {
    if n >= len {
        (0..len).collect()
    } else {
        (0..n).map(|i| i * len / n).collect()
    }
}

impl Variant {
    /// Which of the plan's `len` episodes (in run order) this variant runs.
    pub fn episode_indices(&self, len: usize) -> Vec<usize> {
        evenly_spaced(len, self.limit.unwrap_or(len))
    }

    /// The environment this variant runs in: the suite's, seen through its own camera if it
    /// names one.
    pub fn env(&self, suite_env: &EnvSpec) -> EnvSpec {
        let mut env = suite_env.clone();
        if let Some(c) = self.camera {
            env.camera = c;
        }
        env
    }
}

/// A row of the paper's tables (Lei et al., CVPR 2024, HM3D-SEM val, 1,000 episodes), as
/// printed there: data to show beside ours, never a result of this code.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperNumbers {
    /// Which row of which table, e.g. `Table 1: Mod-IIN`.
    pub row: String,
    pub success: f64,
    pub spl: f64,
    /// Episodes the paper's figure was measured on (default [`PAPER_EPISODES`]).
    #[serde(default = "paper_episodes")]
    pub episodes: u32,
    /// Where that sample size is stated (default [`PAPER_EPISODES_SOURCE`]).
    #[serde(default = "paper_episodes_source")]
    pub episodes_source: String,
}

/// Episodes behind Lei et al.'s Table 1 and 2 figures.
pub const PAPER_EPISODES: u32 = 100;
/// Where [`PAPER_EPISODES`] is stated.
pub const PAPER_EPISODES_SOURCE: &str = "the first author, XiaohanLei/IEVE issue #10: \"the \
                                         evaluation results in the paper is conducted under \
                                         100 episodes\"";

fn paper_episodes() -> u32 {
    PAPER_EPISODES
}

fn paper_episodes_source() -> String {
    PAPER_EPISODES_SOURCE.into()
}

impl PaperNumbers {
    /// The paper's success as an estimate over its own episodes: the Wilson interval a
    /// sample of that size allows.
    pub fn success_estimate(&self) -> crate::stats::Estimate {
        self.estimate(self.success)
    }

    /// The same for any of its success-like figures.
    pub fn estimate(&self, value: f64) -> crate::stats::Estimate {
        let n = self.episodes as usize;
        crate::stats::wilson((value * n as f64).round() as usize, n)
    }
}

/// Closed set of the measures a report compares.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Metric {
    /// Stop within 0.1 m of a view point (the challenge rule).
    Success,
    /// Stop within 1.0 m (the IEVE release's rule).
    #[serde(rename = "success-1m")]
    Success1m,
    /// SPL with the strict success.
    Spl,
    /// SPL with Success@1m.
    #[serde(rename = "spl-1m")]
    Spl1m,
    SoftSpl,
}

impl Metric {
    pub fn label(self) -> &'static str {
        match self {
            Metric::Success => "Success",
            Metric::Success1m => "Success@1m",
            Metric::Spl => "SPL",
            Metric::Spl1m => "SPL@1m",
            Metric::SoftSpl => "SoftSPL",
        }
    }

    /// The paper's column this measure is compared with (the paper reports Success and SPL,
    /// evaluated in the release with the 1 m rule).
    pub fn paper_value(self, p: &PaperNumbers) -> Option<f64> {
        match self {
            Metric::Success | Metric::Success1m => Some(p.success),
            Metric::Spl | Metric::Spl1m => Some(p.spl),
            Metric::SoftSpl => None,
        }
    }
}

impl fmt::Display for Metric {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.label())
    }
}

/// "`better` beats `worse` on `metric`", as the paper reports.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OrderingClaim {
    /// In words, e.g. `EVE > EE`.
    pub claim: String,
    /// Variant names.
    pub better: String,
    pub worse: String,
    pub metric: Metric,
}

impl Suite {
    /// The one-variant suite of a single-folder run (`ieve run`, `ieve.evaluate`): `agent`
    /// named `name` (the variant's name, as [`Suite::validate`] wants it) and shown as `label`,
    /// over `episodes` in `env`; checked.
    pub fn single(
        name: &str,
        label: &str,
        description: String,
        episodes: &Path,
        env: EnvSpec,
        agent: AgentSpec,
    ) -> Result<Suite> {
        let suite = Suite {
            format: SUITE_FORMAT.into(),
            name: name.into(),
            description,
            default_episodes: episodes.to_path_buf(),
            env,
            variants: vec![Variant {
                name: name.into(),
                label: label.into(),
                agent,
                camera: None,
                limit: None,
                paper: None,
            }],
            orderings: Vec::new(),
        };
        suite.validate()?;
        Ok(suite)
    }

    /// The suite cut down to `names` (in the suite's order), with the orderings between them.
    pub fn only(mut self, names: &[String]) -> Result<Suite> {
        if let Some(n) = names.iter().find(|n| self.variant(n).is_none()) {
            let all: Vec<&str> = self.variants.iter().map(|v| v.name.as_str()).collect();
            bail!(
                "--variants: suite {} has no variant {n:?} (it has: {})",
                self.name,
                all.join(", ")
            );
        }
        self.variants.retain(|v| names.contains(&v.name));
        self.orderings
            .retain(|o| names.contains(&o.better) && names.contains(&o.worse));
        Ok(self)
    }
}

/// The suites built in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BuiltinSuite {
    Smoke,
    Table1,
    Table2,
    Eve,
}

impl BuiltinSuite {
    pub const ALL: [BuiltinSuite; 4] = [
        BuiltinSuite::Smoke,
        BuiltinSuite::Table1,
        BuiltinSuite::Table2,
        BuiltinSuite::Eve,
    ];

    pub fn name(self) -> &'static str {
        match self {
            BuiltinSuite::Smoke => "smoke",
            BuiltinSuite::Table1 => "table1",
            BuiltinSuite::Table2 => "table2",
            BuiltinSuite::Eve => "eve",
        }
    }

    fn json(self) -> &'static str {
        match self {
            BuiltinSuite::Smoke => include_str!("suites/smoke.json"),
            BuiltinSuite::Table1 => include_str!("suites/table1.json"),
            BuiltinSuite::Table2 => include_str!("suites/table2.json"),
            BuiltinSuite::Eve => include_str!("suites/eve.json"),
        }
    }

    pub fn suite(self) -> Result<Suite> {
        let origin = format!("bench/src/suites/{}.json", self.name());
        Suite::parse(self.json(), &origin)
    }
}

/// `--suite smoke|table1|table2|FILE.json`.
#[derive(Clone, Debug, PartialEq)]
pub enum SuiteRef {
    Builtin(BuiltinSuite),
    File(PathBuf),
}

impl std::str::FromStr for SuiteRef {
    type Err = String;
    fn from_str(s: &str) -> Result<SuiteRef, String> {
        if let Some(b) = BuiltinSuite::ALL.into_iter().find(|b| b.name() == s) {
            return Ok(SuiteRef::Builtin(b));
        }
        if s.ends_with(".json") {
            return Ok(SuiteRef::File(PathBuf::from(s)));
        }
        Err(format!(
            "unknown suite {s:?} (expected smoke, table1, table2, eve or a FILE.json)"
        ))
    }
}

impl SuiteRef {
    pub fn load(&self) -> Result<Suite> {
        match self {
            SuiteRef::Builtin(b) => b.suite(),
            SuiteRef::File(path) => Suite::read(path),
        }
    }
}

impl Suite {
    /// Reads and validates a suite file.
    pub fn read(path: &Path) -> Result<Suite> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading suite {}", path.display()))?;
        Suite::parse(&text, &path.display().to_string())
    }

    /// Parses and validates suite JSON; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Suite> {
        let suite: Suite =
            serde_json::from_str(text).with_context(|| format!("suite {origin}: invalid JSON"))?;
        suite
            .validate()
            .with_context(|| format!("suite {origin}"))?;
        Ok(suite)
    }

    /// Checks the format tag, variant names (unique, `[a-z0-9-]`), orderings (naming
    /// variants of the suite) and the environment spec.
    pub fn validate(&self) -> Result<()> {
        if self.format != SUITE_FORMAT {
            bail!("format = {:?}, expected {SUITE_FORMAT:?}", self.format);
        }
        if self.variants.is_empty() {
            bail!("variants: empty");
        }
        let mut names = std::collections::BTreeSet::new();
        for (i, v) in self.variants.iter().enumerate() {
            let ok = !v.name.is_empty()
                && v.name
                    .chars()
                    .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-');
            if !ok {
                bail!(
                    "variants[{i}].name = {:?}: use lower-case letters, digits and '-'",
                    v.name
                );
            }
            if !names.insert(v.name.as_str()) {
                bail!("variants[{i}].name = {:?} appears twice", v.name);
            }
            v.agent
                .validate()
                .with_context(|| format!("variants[{i}] ({}).agent", v.name))?;
            if v.limit == Some(0) {
                bail!("variants[{i}] ({}).limit = 0: must be at least 1", v.name);
            }
            if let Some(c) = &v.camera {
                c.validate()
                    .map_err(|e| anyhow::anyhow!("variants[{i}] ({}).camera: {e}", v.name))?;
            }
        }
        for (i, o) in self.orderings.iter().enumerate() {
            for (field, name) in [("better", &o.better), ("worse", &o.worse)] {
                if !names.contains(name.as_str()) {
                    bail!("orderings[{i}].{field} = {name:?} is not a variant of the suite");
                }
            }
        }
        self.env.validate().map_err(|e| anyhow::anyhow!("env.{e}"))
    }

    pub fn variant(&self, name: &str) -> Option<&Variant> {
        self.variants.iter().find(|v| v.name == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtin_suites_parse_and_validate() {
        for b in BuiltinSuite::ALL {
            let s = b.suite().unwrap_or_else(|e| panic!("{}: {e:#}", b.name()));
            assert_eq!(s.name, b.name());
            // The paper's numbers are probabilities.
            for v in &s.variants {
                if let Some(p) = &v.paper {
                    assert!((0.0..=1.0).contains(&p.success) && (0.0..=1.0).contains(&p.spl));
                }
            }
        }
    }

    #[test]
    fn only_cuts_the_suite_down_to_the_named_variants_and_their_orderings() {
        let s = BuiltinSuite::Eve.suite().unwrap();
        let names = |s: &Suite| {
            s.variants
                .iter()
                .map(|v| v.name.clone())
                .collect::<Vec<_>>()
        };
        let cut = s.clone().only(&["ee".into(), "eve".into()]).unwrap();
        assert_eq!(names(&cut), ["eve", "ee"]);
        assert_eq!(cut.orderings.len(), 2);
        let one = s.clone().only(&["ee".into()]).unwrap();
        assert_eq!(names(&one), ["ee"]);
        assert!(
            one.orderings.is_empty(),
            "no ordering without its other side"
        );
        one.validate().unwrap();
        let e = format!("{:#}", s.only(&["nope".into()]).unwrap_err());
        assert!(e.contains("\"nope\"") && e.contains("eve, ee"), "{e}");
    }

    #[test]
    fn suite_errors_name_the_field() {
        let mut s = BuiltinSuite::Smoke.suite().unwrap();
        s.variants[0].name = "Bad Name".into();
        let e = format!("{:#}", s.validate().unwrap_err());
        assert!(e.contains("variants[0].name"), "{e}");
        let mut s = BuiltinSuite::Smoke.suite().unwrap();
        s.orderings.push(OrderingClaim {
            claim: "x".into(),
            better: "nope".into(),
            worse: s.variants[0].name.clone(),
            metric: Metric::Spl,
        });
        let e = format!("{:#}", s.validate().unwrap_err());
        assert!(e.contains("better = \"nope\""), "{e}");
        let e = format!(
            "{:#}",
            Suite::parse(r#"{"format": "ieve-bench-suite/1"}"#, "x.json").unwrap_err()
        );
        assert!(e.contains("x.json"), "{e}");
    }
}
