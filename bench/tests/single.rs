//! `ieve run`'s shape of the runner against the library: one variant written straight into its
//! folder, resumed by more episodes of the same agent, refusing another agent, and IEVE's own
//! files (traces, the agent summary, frames) beside the records.

use std::path::{Path, PathBuf};

use ieve_agent::IeveConfig;
use ieve_agent::PerceptionKind;
use ieve_bench::agents::AgentSpec;
use ieve_bench::record::{self, Layout};
use ieve_bench::runner::{self, Outputs, RunOptions};
use ieve_bench::shard::Shard;
use ieve_bench::suite::{SUITE_FORMAT, Suite, Variant};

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
    let mut suite = Suite {
        format: SUITE_FORMAT.into(),
        name: name.clone(),
        description: "test".into(),
        default_episodes: "scenes/smoke/episodes/smoke".into(),
        env: Default::default(),
        variants: vec![Variant {
            name: name.clone(),
            label: name,
            agent,
            paper: None,
        }],
        orderings: Vec::new(),
    };
    suite.env.max_steps = max_steps;
    suite.validate().unwrap();
    RunOptions {
        suite,
        episodes: None,
        scenes: None,
        limit: Some(limit),
        shard: Shard::ALL,
        threads: Some(2),
        out: out.to_path_buf(),
        layout: Layout::Single,
        outputs,
    }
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
