//! Benchmark suites as plain serde data: a list of variants (name, agent spec, the paper's
//! numbers to show beside it) run over the same episodes, and the orderings of the paper to
//! check. The built-in suites live as JSON in `bench/src/suites/` (embedded in the binary);
//! `--suite FILE.json` runs any other.

use std::fmt;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use ieve_sim::env::EnvSpec;
use ieve_sim::physics::{EmbodimentSpec, opt_embodiment_or_preset};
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
    /// The body this variant moves when it is not the suite's `env.embodiment` (its numbers or
    /// a preset's name, e.g. `"ieve-release"`: the release's 0.10 m radius).
    #[serde(
        default,
        deserialize_with = "opt_embodiment_or_preset",
        skip_serializing_if = "Option::is_none"
    )]
    pub embodiment: Option<EmbodimentSpec>,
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

    /// The environment this variant runs in: the suite's, seen through its own camera and
    /// moved as its own body if it names them.
    pub fn env(&self, suite_env: &EnvSpec) -> EnvSpec {
        let mut env = suite_env.clone();
        if let Some(c) = self.camera {
            env.camera = c;
        }
        if let Some(b) = &self.embodiment {
            env.embodiment = b.clone();
        }
        env
    }

    /// What decides this variant's records, as 16 hex digits: FNV-1a of the JSON of its agent
    /// and the environment it runs in ([`Variant::env`]). Every record carries it, so that a
    /// record of another agent or environment (another `max_steps`, another camera) is refused
    /// where it does not belong; its name, label, limit and the paper's numbers do not enter.
    pub fn fingerprint(&self, suite_env: &EnvSpec) -> String {
        // Plain data serializes infallibly (no maps with non-string keys).
        let json = serde_json::to_vec(&(&self.agent, &self.env(suite_env))).unwrap_or_default();
        format!("{:016x}", ieve_io::fnv1a64(&json))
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
                embodiment: None,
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

/// The first agent config of a suite's text that does not read, with the path of its field:
/// a variant's `agent` is an internally tagged enum, whose buffered content loses the path
/// below it (serde reports `variants[3].agent`), so each config is read again on its own.
fn agent_config_error(text: &str) -> Option<String> {
    let v: serde_json::Value = ieve_io::json::parse(text, Path::new("suite")).ok()?;
    let origin = Path::new("config");
    for (i, variant) in v.get("variants")?.as_array()?.iter().enumerate() {
        let Some(config) = variant.pointer("/agent/config") else {
            continue;
        };
        let bytes = config.to_string();
        let read = match variant.pointer("/agent/kind").and_then(|k| k.as_str()) {
            Some("ieve") => ieve_io::json::parse::<ieve_agent::IeveConfig>(&bytes, origin).err(),
            Some("mod-iin") => {
                ieve_io::json::parse::<ieve_agent::mod_iin::ModIinConfig>(&bytes, origin).err()
            }
            _ => None,
        };
        if let Some(ieve_io::Error {
            kind: ieve_io::ErrorKind::Json { field, message, .. },
            ..
        }) = read
        {
            let at = field.map_or_else(String::new, |f| format!(".{f}"));
            return Some(format!("variants[{i}].agent.config{at}: {message}"));
        }
    }
    None
}

/// The suites built in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BuiltinSuite {
    Smoke,
    Table1,
    Table2,
    Eve,
    Cameras,
}

impl BuiltinSuite {
    pub const ALL: [BuiltinSuite; 5] = [
        BuiltinSuite::Smoke,
        BuiltinSuite::Table1,
        BuiltinSuite::Table2,
        BuiltinSuite::Eve,
        BuiltinSuite::Cameras,
    ];

    pub fn name(self) -> &'static str {
        match self {
            BuiltinSuite::Smoke => "smoke",
            BuiltinSuite::Table1 => "table1",
            BuiltinSuite::Table2 => "table2",
            BuiltinSuite::Eve => "eve",
            BuiltinSuite::Cameras => "cameras",
        }
    }

    fn json(self) -> &'static str {
        match self {
            BuiltinSuite::Smoke => include_str!("suites/smoke.json"),
            BuiltinSuite::Table1 => include_str!("suites/table1.json"),
            BuiltinSuite::Table2 => include_str!("suites/table2.json"),
            BuiltinSuite::Eve => include_str!("suites/eve.json"),
            BuiltinSuite::Cameras => include_str!("suites/cameras.json"),
        }
    }

    pub fn suite(self) -> Result<Suite> {
        let origin = format!("bench/src/suites/{}.json", self.name());
        Suite::parse(self.json(), &origin)
    }
}

/// `--suite smoke|table1|table2|eve|cameras|FILE.json`.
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
            "unknown suite {s:?} (expected smoke, table1, table2, eve, cameras or a FILE.json)"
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
        // Errors name the field's path (`variants[3].agent.config.matcher.threads`).
        let suite: Suite = match ieve_io::json::parse(text, Path::new(origin)) {
            Ok(s) => s,
            Err(e) => {
                let inner = agent_config_error(text).map_or_else(String::new, |m| format!("; {m}"));
                bail!("suite {origin}: invalid JSON: {e}{inner}");
            }
        };
        suite
            .validate()
            .with_context(|| format!("suite {origin}"))?;
        Ok(suite)
    }

    /// Checks the format tag, variant names (unique, `[a-z0-9-]`), orderings (naming
    /// variants of the suite), the environment spec, and each variant's agent in its own
    /// environment ([`AgentSpec::validate_in`]).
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
        self.env
            .validate()
            .map_err(|e| anyhow::anyhow!("env.{e}"))?;
        for (i, v) in self.variants.iter().enumerate() {
            v.env(&self.env)
                .validate()
                .map_err(|e| anyhow::anyhow!("variants[{i}] ({}): env.{e}", v.name))?;
            v.agent
                .validate_in(&v.env(&self.env))
                .with_context(|| format!("variants[{i}] ({}).agent", v.name))?;
        }
        Ok(())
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

    /// Every numeric leaf of `v` (objects' fields and arrays' items), with its path and the
    /// name of the field it is (or is an item of).
    fn numeric_leaves(
        v: &serde_json::Value,
        path: &str,
        field: &str,
        out: &mut Vec<(String, String)>,
    ) {
        match v {
            serde_json::Value::Number(_) => out.push((path.to_string(), field.to_string())),
            serde_json::Value::Object(m) => {
                for (k, x) in m {
                    numeric_leaves(x, &format!("{path}/{k}"), k, out);
                }
            }
            serde_json::Value::Array(a) => {
                for (i, x) in a.iter().enumerate() {
                    numeric_leaves(x, &format!("{path}/{i}"), field, out);
                }
            }
            _ => {}
        }
    }

    /// Issue 39: bounds for the numeric fields a user sets. The schema is walked: every numeric
    /// leaf of the smoke suite written out in full (every field, defaults included) is set to
    /// 0, −1 and 1e12 in turn (NaN, which JSON cannot hold, on the float fields through the
    /// structs); a value refused must be refused naming its field, and the bounded fields
    /// below must refuse every one of them.
    #[test]
    fn issue39_numeric_fields_refuse_0_minus_1_nan_and_1e12_naming_the_field() {
        let suite = BuiltinSuite::Smoke.suite().unwrap();
        let full = serde_json::to_value(&suite).unwrap();
        let mut leaves = Vec::new();
        numeric_leaves(&full, "", "", &mut leaves);
        // (JSON pointer below a variant's agent or the suite, the values it must refuse.)
        let xfeat = "/variants/3/agent/config/matcher";
        let bounded: Vec<(String, Vec<f64>)> = vec![
            (format!("{xfeat}/input_scale"), vec![0.0, -1.0, 1e12, 4.5]),
            (format!("{xfeat}/threads"), vec![0.0, -1.0, 1e12, 65.0]),
            (
                format!("{xfeat}/max_keypoints"),
                vec![0.0, -1.0, 1e12, 5000.0],
            ),
            (
                "/variants/4/agent/config/matcher/threads".into(),
                vec![0.0, -1.0, 1e12],
            ),
            (
                "/env/goal_image_px".into(),
                vec![0.0, -1.0, 1e12, 100_000.0, 63.0],
            ),
            ("/env/max_steps".into(), vec![0.0, -1.0, 1e12]),
        ];
        let parse = |v: &serde_json::Value| Suite::parse(&v.to_string(), "walk.json");
        let (mut accepted, mut unnamed, mut unbounded) = (Vec::new(), Vec::new(), Vec::new());
        for (path, field) in &leaves {
            if path.contains("/paper/") || path.starts_with("/orderings") {
                continue; // the paper's numbers are data, not settings
            }
            let must: Vec<f64> = bounded
                .iter()
                .find(|(p, _)| p == path)
                .map(|(_, v)| v.clone())
                .unwrap_or_default();
            for value in [0.0, -1.0, 1e12].into_iter().chain(must.iter().copied()) {
                let mut v = full.clone();
                let number = if value.fract() == 0.0 && value.abs() < 1e15 {
                    serde_json::json!(value as i64)
                } else {
                    serde_json::json!(value)
                };
                *v.pointer_mut(path).unwrap() = number;
                match parse(&v) {
                    Err(e) => {
                        let e = format!("{e:#}");
                        if !e.contains(field.as_str()) {
                            unnamed.push(format!("{path} = {value}: {e}"));
                        }
                    }
                    Ok(_) if must.contains(&value) => unbounded.push(format!("{path} = {value}")),
                    Ok(_) => accepted.push(format!("{path} = {value}")),
                }
            }
        }
        assert!(
            unnamed.is_empty(),
            "refused without naming the field: {unnamed:#?}"
        );
        assert!(unbounded.is_empty(), "accepted: {unbounded:#?}");
        assert!(
            bounded
                .iter()
                .all(|(p, _)| leaves.iter().any(|(l, _)| l == p)),
            "a bounded field is not in the walked suite"
        );
        eprintln!(
            "{} of {} numeric leaves × values accepted (unbounded or in range): {accepted:#?}",
            accepted.len(),
            leaves.len() * 3
        );
        // NaN, through the structs.
        let mut s = suite.clone();
        let AgentSpec::Ieve { config } = &mut s.variants[3].agent else {
            panic!("variant 3 is IEVE")
        };
        config.matcher.input_scale = f32::NAN;
        let e = format!("{:#}", s.validate().unwrap_err());
        assert!(e.contains("matcher.input_scale = NaN"), "{e}");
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
