//! `ieve run`'s shape of the runner against the library: one variant written straight into its
//! folder, resumed by more episodes of the same agent, refusing another agent, and IEVE's own
//! files (traces, the agent summary, frames) beside the records.

#![expect(
    clippy::disallowed_methods,
    reason = "tests: JSON typed here or written by our own code, not a user's file"
)]

use std::path::{Path, PathBuf};

use ieve_agent::IeveConfig;
use ieve_agent::PerceptionKind;
use ieve_bench::agents::AgentSpec;
use ieve_bench::record::{self, Layout};
use ieve_bench::runner::{self, Outputs, RunOptions};
use ieve_bench::suite::Suite;

mod common;

fn scratch(name: &str) -> PathBuf {
    common::scratch("single", name)
}

fn single(
    agent: AgentSpec,
    max_steps: u32,
    limit: usize,
    out: &Path,
    outputs: Outputs,
) -> RunOptions {
    let name = agent.kind_name().to_string();
    let env = ieve_sim::env::EnvSpec {
        max_steps,
        ..Default::default()
    };
    let episodes = Path::new("scenes/smoke/episodes/smoke");
    let suite = Suite::single(&name, &name, "test".into(), episodes, env, agent).unwrap();
    RunOptions::single(
        suite,
        None,
        Some(limit),
        Some(2),
        out.to_path_buf(),
        outputs,
    )
}

#[test]
fn a_single_folder_takes_more_episodes_of_its_agent_and_refuses_another() {
    let out = scratch("sp");
    let first = runner::run(
        &single(AgentSpec::ShortestPath, 500, 2, &out, Outputs::default()),
        &|_| {},
    )
    .unwrap();
    assert_eq!((first.ran, first.resumed, first.errors), (2, 0, 0));
    assert!(out.join("plan.json").is_file() && out.join("summary.json").is_file());
    // Four evenly spaced episodes hold the first two.
    let more = runner::run(
        &single(AgentSpec::ShortestPath, 500, 4, &out, Outputs::default()),
        &|_| {},
    )
    .unwrap();
    assert_eq!((more.ran, more.resumed), (2, 2));
    let records = record::read_records(&out.join("episodes.jsonl")).unwrap();
    assert_eq!(records.len(), 4);
    assert!(
        records.values().all(|r| r.result.success == 1.0),
        "{records:?}"
    );
    let summary: ieve_sim::metrics::Summary =
        serde_json::from_slice(&std::fs::read(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary.episodes, 4);

    let e = runner::run(
        &single(AgentSpec::Random, 500, 2, &out, Outputs::default()),
        &|_| {},
    )
    .unwrap_err();
    let e = format!("{e:#}");
    assert!(
        e.contains("plan.json: holds the results of another agent")
            && e.contains("variants[0].kind differs"),
        "{e}"
    );
    assert_eq!(
        record::read_records(&out.join("episodes.jsonl"))
            .unwrap()
            .len(),
        4
    );
}

#[test]
fn ieve_writes_its_traces_summary_and_frames_beside_the_records() {
    let out = scratch("ieve");
    let agent = AgentSpec::Ieve {
        config: IeveConfig {
            perception: PerceptionKind::Oracle,
            ..IeveConfig::default()
        },
    };
    let outputs = Outputs {
        traces: true,
        viz: true,
        frames: true,
    };
    let run = runner::run(&single(agent, 12, 1, &out, outputs), &|_| {}).unwrap();
    assert_eq!((run.ran, run.errors), (1, 0));
    let records = record::read_records(&out.join("episodes.jsonl")).unwrap();
    let r = records.values().next().unwrap();
    let name = format!(
        "{}__{}",
        ieve_sim::episode::scene_basename(&r.result.scene_id),
        r.result.episode_id
    );
    let trace: ieve_agent::EpisodeReport =
        serde_json::from_slice(&std::fs::read(out.join(format!("traces/{name}.json"))).unwrap())
            .unwrap();
    assert_eq!(trace.steps, r.result.steps);
    assert!(out.join(format!("viz/{name}.png")).is_file());
    let frames = std::fs::read_dir(out.join("frames").join(&name))
        .unwrap()
        .count();
    assert_eq!(frames as u32, r.result.steps, "one frame per action");
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("agent_summary.json")).unwrap()).unwrap();
    assert_eq!(summary["episodes"], 1);
    // The record's modes count every action.
    let modes = r.mode_steps.expect("IEVE reports its modes");
    assert_eq!(
        modes.explore + modes.verify + modes.exploit + modes.recover,
        r.result.steps
    );
}

fn external(records: Option<PathBuf>) -> AgentSpec {
    AgentSpec::External {
        name: "follower".into(),
        privileges: ieve_agent::policy::Privileges {
            geodesic_oracle: true,
            ..Default::default()
        },
        records,
    }
}

fn follower() -> Result<Box<dyn ieve_agent::Agent>, ieve_agent::policy::AgentError> {
    Ok(Box::new(
        ieve_agent::reference::ShortestPathFollower::default(),
    ))
}

/// Records without what differs between any two runs (wall clock, cost), the variant name and
/// fingerprint and the failure taxonomy (kept for navigation agents, not for references).
fn comparable(path: &Path) -> Vec<(record::EpisodeKey, serde_json::Value)> {
    record::read_records(path)
        .unwrap()
        .into_iter()
        .map(|(k, r)| {
            let mut r = r.without_wall_clock();
            r.variant.clear();
            r.fingerprint = None;
            r.trace = None;
            r.outcome = None;
            (k, serde_json::to_value(r).unwrap())
        })
        .collect()
}

/// A one-row suite showing the records of `records` over `limit` smoke episodes, into `out`.
fn shown_in_a_suite(records: PathBuf, limit: usize, out: &Path) -> RunOptions {
    let mut opts = single(external(Some(records)), 300, limit, out, Outputs::default());
    opts.layout = Layout::Suite;
    opts
}

#[test]
fn an_external_agent_runs_through_its_caller_and_a_suite_shows_its_records() {
    let sp = scratch("ext-sp");
    runner::run(
        &single(AgentSpec::ShortestPath, 300, 2, &sp, Outputs::default()),
        &|_| {},
    )
    .unwrap();
    // The caller's agents (ieve.evaluate's policy) run in the same loop as the built-in ones.
    let ext = scratch("ext");
    let opts = single(external(None), 300, 2, &ext, Outputs::default());
    let done = runner::run_with(&opts, Some(&follower), &|_| {}).unwrap();
    assert_eq!((done.ran, done.errors), (2, 0));
    assert_eq!(
        comparable(&ext.join("episodes.jsonl")),
        comparable(&sp.join("episodes.jsonl"))
    );
    // Without a caller to supply it, an external agent's episodes fail, naming why.
    let orphan = scratch("ext-orphan");
    let failed = runner::run(
        &single(external(None), 300, 1, &orphan, Outputs::default()),
        &|_| {},
    )
    .unwrap();
    let recs = record::read_records(&orphan.join("episodes.jsonl")).unwrap();
    assert_eq!(failed.errors, 1);
    let err = recs.values().next().unwrap().result.error.clone().unwrap();
    assert!(err.contains("no policy to run it"), "{err}");

    // A suite row reads the external run's records: the two it has, and says which are missing.
    let suite_out = scratch("ext-suite");
    let mut opts = shown_in_a_suite(ext.clone(), 4, &suite_out);
    opts.suite.variants[0].name = "mine".into();
    let shown = runner::run(&opts, &|_| {}).unwrap();
    assert_eq!((shown.ran, shown.errors), (4, 2));
    let recs = record::read_records(&suite_out.join("mine").join("episodes.jsonl")).unwrap();
    let imported = comparable(&ext.join("episodes.jsonl"));
    for (k, v) in &imported {
        let mut r = recs[k].without_wall_clock();
        assert_eq!(r.variant, "mine");
        r.variant.clear();
        r.fingerprint = None;
        r.trace = None;
        r.outcome = None;
        assert_eq!(&serde_json::to_value(r).unwrap(), v);
    }
    let missing: Vec<_> = recs
        .values()
        .filter_map(|r| r.result.error.as_deref())
        .collect();
    assert_eq!(missing.len(), 2);
    assert!(
        missing[0].contains("no record of this episode in"),
        "{}",
        missing[0]
    );
    ieve_bench::report::write_report(&suite_out).unwrap();

    // A variant's folder inside a suite's run folder is read the same way.
    let again = scratch("ext-suite-variant");
    let opts = shown_in_a_suite(suite_out.join("mine"), 4, &again);
    let shown = runner::run(&opts, &|_| {}).unwrap();
    assert_eq!((shown.ran, shown.errors), (4, 2));
    assert_eq!(
        comparable(&again.join("external").join("episodes.jsonl")),
        comparable(&suite_out.join("mine").join("episodes.jsonl"))
    );
    // Seen through another camera, the same variant's records are refused.
    let wide = scratch("ext-suite-variant-camera");
    let mut opts = shown_in_a_suite(suite_out.join("mine"), 1, &wide);
    opts.suite.variants[0].camera = Some(ieve_sim::render::CameraPreset::IeveRelease.spec());
    runner::run(&opts, &|_| {}).unwrap();
    let recs = record::read_records(&wide.join("external").join("episodes.jsonl")).unwrap();
    let err = recs.values().next().unwrap().result.error.clone().unwrap();
    assert!(err.contains("ran in another environment"), "{err}");
    // A name that is no variant of that suite is named.
    let none = scratch("ext-suite-no-variant");
    let opts = shown_in_a_suite(suite_out.join("theirs"), 1, &none);
    std::fs::create_dir_all(suite_out.join("theirs")).unwrap();
    runner::run(&opts, &|_| {}).unwrap();
    let recs = record::read_records(&none.join("external").join("episodes.jsonl")).unwrap();
    let err = recs.values().next().unwrap().result.error.clone().unwrap();
    assert!(err.contains("has no variant \"theirs\""), "{err}");

    // Records of another environment are refused.
    let other = scratch("ext-other-env");
    let mut opts = single(external(Some(ext)), 200, 1, &other, Outputs::default());
    opts.layout = Layout::Suite;
    runner::run(&opts, &|_| {}).unwrap();
    let recs = record::read_records(&other.join("external").join("episodes.jsonl")).unwrap();
    let err = recs.values().next().unwrap().result.error.clone().unwrap();
    assert!(err.contains("ran in another environment"), "{err}");
}
