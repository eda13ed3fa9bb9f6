//! End-to-end tests of the benchmark on the committed smoke episodes: the smoke suite runs and
//! its report has every section; two shards merged equal the unsharded run; a run interrupted
//! (records cut, a torn last line) and resumed equals one that was not. The shard and resume
//! checks use the smoke suite's variants without a matcher on 4 episodes of at most 150 steps,
//! to stay fast.

#![expect(
    clippy::disallowed_methods,
    reason = "tests: JSON typed here or written by our own code, not a user's file"
)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use ieve_bench::record::Layout;
use ieve_bench::record::{self, EpisodeKey, EpisodeRecord};
use ieve_bench::report::{COST_HEADING, without_cost, write_report};
use ieve_bench::runner::{self, Outputs, RunOptions, episodes_file};
use ieve_bench::shard::Shard;
use ieve_bench::suite::{BuiltinSuite, Suite};

mod common;

fn scratch(name: &str) -> PathBuf {
    common::scratch("bench", name)
}

fn options(
    suite: Suite,
    limit: Option<usize>,
    shard: Shard,
    threads: usize,
    out: &Path,
) -> RunOptions {
    RunOptions {
        suite,
        episodes: None,
        scenes: None,
        limit,
        first: None,
        shard,
        threads: Some(threads),
        out: out.to_path_buf(),
        layout: Layout::Suite,
        outputs: Outputs::default(),
    }
}

fn run_and_report(opts: &RunOptions) -> String {
    runner::run(opts, &|_| {}).unwrap_or_else(|e| panic!("bench run: {e:#}"));
    write_report(&opts.out).unwrap_or_else(|e| panic!("report: {e:#}"))
}

/// The small plan of the shard and resume tests: the smoke suite's variants that need no
/// matcher (the references and IEVE with oracle perception), 4 episodes of at most 150 steps.
fn quick_suite() -> Suite {
    let mut s = BuiltinSuite::Smoke.suite().unwrap();
    s.env.max_steps = 150;
    s.variants
        .retain(|v| matches!(v.name.as_str(), "shortest-path" | "random" | "ieve-oracle"));
    s.orderings.retain(|o| {
        s.variants.iter().any(|v| v.name == o.better)
            && s.variants.iter().any(|v| v.name == o.worse)
    });
    s
}
const QUICK_LIMIT: Option<usize> = Some(4);

/// The quick plan run once, unsharded, on 2 threads (shared by the tests that compare to it).
fn quick_reference() -> &'static (PathBuf, String) {
    static RUN: OnceLock<(PathBuf, String)> = OnceLock::new();
    RUN.get_or_init(|| {
        let out = scratch("quick-reference");
        let md = run_and_report(&options(quick_suite(), QUICK_LIMIT, Shard::ALL, 2, &out));
        (out, md)
    })
}

fn records(out: &Path, suite: &Suite) -> BTreeMap<String, BTreeMap<EpisodeKey, EpisodeRecord>> {
    suite
        .variants
        .iter()
        .map(|v| {
            let recs = record::read_records(&episodes_file(out, &v.name))
                .unwrap()
                .into_iter()
                .map(|(k, r)| (k, r.without_wall_clock()))
                .collect();
            (v.name.clone(), recs)
        })
        .collect()
}

fn assert_same_run(a: &Path, a_md: &str, b: &Path, b_md: &str, suite: &Suite) {
    assert_eq!(without_cost(a_md), without_cost(b_md), "reports differ");
    assert_eq!(records(a, suite), records(b, suite), "records differ");
    for f in ["plan.json", "results.json"] {
        assert_eq!(
            std::fs::read(a.join(f)).unwrap(),
            std::fs::read(b.join(f)).unwrap(),
            "{f} differs"
        );
    }
    for f in std::fs::read_dir(a.join("plots")).unwrap() {
        let name = f.unwrap().file_name();
        if name == "cost.svg" || name == "mode_secs.svg" {
            continue;
        }
        assert_eq!(
            std::fs::read(a.join("plots").join(&name)).unwrap(),
            std::fs::read(b.join("plots").join(&name)).unwrap(),
            "plots/{name:?} differs"
        );
    }
}

#[test]
fn smoke_suite_runs_end_to_end_and_its_report_has_every_section() {
    let out = scratch("smoke");
    let suite = BuiltinSuite::Smoke.suite().unwrap();
    let md = run_and_report(&options(suite.clone(), None, Shard::ALL, 2, &out));
    for section in [
        "## Results",
        "## The paper's orderings in our world",
        "## Breakdowns",
        "### Success@1m by start geodesic distance",
        "### Success@1m by goal category",
        "### Success@1m by same-category look-alikes in the house",
        "## Time per mode",
        "## Gallery",
        "## Errors",
        COST_HEADING,
    ] {
        assert!(md.contains(section), "report lacks {section:?}:\n{md}");
    }
    // Every variant ran every episode, and has a row.
    let plan = record::RunPlan::read(&out.join("plan.json")).unwrap();
    assert_eq!(plan.episode_keys.len(), 12);
    for (name, recs) in records(&out, &suite) {
        assert_eq!(recs.len(), 12, "{name}");
        let label = &suite.variant(&name).unwrap().label;
        assert!(md.contains(&format!("| {label}")), "no row for {name}");
    }
    // The privileged follower succeeds everywhere; the random agent almost never.
    let recs = records(&out, &suite);
    let sp = &recs["shortest-path"];
    assert!(
        sp.values()
            .all(|r| r.result.success_1m == 1.0 && r.result.error.is_none())
    );
    assert!(sp.values().all(|r| r.trajectory_xz_m.len() > 1));
    assert!(sp.values().all(|r| r.facts.look_alikes.is_some()));
    for f in [
        "plots/success_by_distance.svg",
        "plots/success_by_category.svg",
        "plots/success_by_look_alikes.svg",
        "plots/cost.svg",
        "results.json",
        "cost.json",
        "shortest-path/summary.json",
    ] {
        let bytes = std::fs::read(out.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(!bytes.is_empty(), "{f} is empty");
    }
    // Images the report links exist.
    for link in md.split("](").skip(1) {
        let target = &link[..link.find(')').unwrap()];
        assert!(out.join(target).exists(), "report links missing {target}");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn two_shards_merged_equal_the_unsharded_run() {
    let (reference, reference_md) = quick_reference();
    let shards: Vec<PathBuf> = (0..2)
        .map(|i| {
            let out = scratch(&format!("shard-{i}"));
            // One thread per shard: the thread count must not matter either.
            runner::run(
                &options(
                    quick_suite(),
                    QUICK_LIMIT,
                    Shard { index: i, count: 2 },
                    1,
                    &out,
                ),
                &|_| {},
            )
            .unwrap();
            out
        })
        .collect();
    let merged = scratch("merged");
    ieve_bench::merge::merge(&merged, &shards).unwrap();
    let md = write_report(&merged).unwrap();
    assert_same_run(reference, reference_md, &merged, &md, &quick_suite());
    // A missing shard is refused, naming it.
    let e = format!(
        "{:#}",
        ieve_bench::merge::merge(&scratch("half"), &shards[..1]).unwrap_err()
    );
    assert!(e.contains("1/2"), "{e}");
    for d in shards.iter().chain([&merged]) {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn interrupted_and_resumed_run_equals_an_uninterrupted_one() {
    let (reference, reference_md) = quick_reference();
    let suite = quick_suite();
    let out = scratch("resumed");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::copy(reference.join("plan.json"), out.join("plan.json")).unwrap();
    // The "interruption": each variant kept its first half of lines (in finishing order) and
    // a torn half-written line.
    for v in &suite.variants {
        let text = std::fs::read_to_string(episodes_file(reference, &v.name)).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let keep = lines.len() / 2;
        let mut cut: String = lines[..keep].iter().map(|l| format!("{l}\n")).collect();
        let torn: String = lines[keep]
            .chars()
            .take(lines[keep].chars().count() / 2)
            .collect();
        cut.push_str(&torn);
        std::fs::create_dir_all(out.join(&v.name)).unwrap();
        std::fs::write(episodes_file(&out, &v.name), cut).unwrap();
    }
    let opts = options(suite.clone(), QUICK_LIMIT, Shard::ALL, 2, &out);
    let outcome = runner::run(&opts, &|_| {}).unwrap();
    let per_variant = reference_lines(reference, &suite);
    assert_eq!(
        outcome.resumed,
        per_variant.iter().map(|n| n / 2).sum::<usize>(),
        "kept records were not reused"
    );
    let md = write_report(&out).unwrap();
    assert_same_run(reference, reference_md, &out, &md, &suite);
    // Another plan in the same folder is refused, naming the field.
    let other = options(suite, Some(3), Shard::ALL, 2, &out);
    let e = format!("{:#}", runner::run(&other, &|_| {}).unwrap_err());
    assert!(e.contains("limit differs"), "{e}");
    let _ = std::fs::remove_dir_all(&out);
}

fn reference_lines(dir: &Path, suite: &Suite) -> Vec<usize> {
    suite
        .variants
        .iter()
        .map(|v| {
            std::fs::read_to_string(episodes_file(dir, &v.name))
                .unwrap()
                .lines()
                .count()
        })
        .collect()
}

/// The smoke scenes copied to `dir/scenes`, with `smoke-001.glb` corrupt.
fn smoke_scenes_with_a_broken_house(dir: &Path) -> PathBuf {
    let scenes = dir.join("scenes");
    std::fs::create_dir_all(&scenes).unwrap();
    for entry in std::fs::read_dir("scenes/smoke").unwrap() {
        let p = entry.unwrap().path();
        if p.is_file() {
            std::fs::copy(&p, scenes.join(p.file_name().unwrap())).unwrap();
        }
    }
    std::fs::write(scenes.join("smoke-001.glb"), b"not a glb").unwrap();
    scenes
}

#[test]
fn a_house_that_fails_to_load_is_recorded_and_the_batch_goes_on() {
    // The smoke houses, one of them corrupt: its episodes are recorded as errored, naming the
    // file; the other houses' episodes run.
    let dir = scratch("broken-house");
    let scenes = smoke_scenes_with_a_broken_house(&dir);
    let mut suite = BuiltinSuite::Smoke.suite().unwrap();
    suite.variants.retain(|v| v.name == "shortest-path");
    let out = dir.join("run");
    let mut opts = options(suite, None, Shard::ALL, 2, &out);
    opts.scenes = Some(scenes);
    let outcome = runner::run(&opts, &|_| {}).unwrap();
    assert_eq!(outcome.ran, 12);
    assert_eq!(outcome.errors, 4, "the 4 episodes of smoke-001");
    let md = write_report(&out).unwrap();
    assert!(md.contains("4 episodes failed to run"), "{md}");
    assert!(md.contains("smoke-001.glb"), "{md}");
    let recs = record::read_records(&episodes_file(&out, "shortest-path")).unwrap();
    assert_eq!(
        recs.values().filter(|r| r.result.success_1m == 1.0).count(),
        8,
        "the other houses ran"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The quick suite's shortest-path variant alone.
fn shortest_path_suite() -> Suite {
    let mut s = quick_suite();
    s.variants.retain(|v| v.name == "shortest-path");
    s.orderings.clear();
    s
}

#[test]
fn errored_episodes_are_retried_on_resume() {
    // smoke-001 corrupt: its 4 episodes are recorded as errored; repaired, a resumed run
    // runs them again and their new records win.
    let dir = scratch("retry");
    let scenes = smoke_scenes_with_a_broken_house(&dir);
    let mut opts = options(shortest_path_suite(), None, Shard::ALL, 2, &dir.join("run"));
    opts.scenes = Some(scenes.clone());
    let first = runner::run(&opts, &|_| {}).unwrap();
    assert_eq!((first.ran, first.errors), (12, 4));
    std::fs::copy("scenes/smoke/smoke-001.glb", scenes.join("smoke-001.glb")).unwrap();
    let again = runner::run(&opts, &|_| {}).unwrap();
    assert_eq!((again.ran, again.resumed, again.errors), (4, 8, 0));
    let recs = record::read_records(&episodes_file(&opts.out, "shortest-path")).unwrap();
    assert_eq!(recs.len(), 12);
    assert!(
        recs.values().all(|r| r.result.error.is_none()),
        "an errored record won"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_start_off_the_navigable_floor_is_refused_in_its_record() {
    let dir = scratch("off-floor");
    let mut dataset = runner::read_dataset(Path::new("scenes/smoke/episodes/smoke"), None).unwrap();
    dataset
        .episodes
        .retain(|e| e.scene_id.ends_with("smoke-000.glb"));
    dataset.episodes[0].start_position[0] += 100.0;
    let moved = dataset.episodes[0].episode_id.clone();
    let path = dataset.write(&dir, "moved").unwrap();
    let mut opts = options(shortest_path_suite(), None, Shard::ALL, 2, &dir.join("run"));
    opts.episodes = Some(path);
    let outcome = runner::run(&opts, &|_| {}).unwrap();
    assert_eq!((outcome.ran, outcome.errors), (4, 1));
    let recs = record::read_records(&episodes_file(&opts.out, "shortest-path")).unwrap();
    for r in recs.values() {
        if r.result.episode_id == moved {
            let e = r.result.error.as_deref().unwrap_or_default();
            assert!(e.contains("is not on the navigable floor"), "{e}");
            assert_eq!(r.result.steps, 0);
        } else {
            assert!(r.result.error.is_none(), "{:?}", r.result.error);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn merge_refuses_an_incomplete_shard() {
    let shards: Vec<PathBuf> = (0..2)
        .map(|i| {
            let out = scratch(&format!("incomplete-shard-{i}"));
            let shard = Shard { index: i, count: 2 };
            runner::run(
                &options(shortest_path_suite(), QUICK_LIMIT, shard, 1, &out),
                &|_| {},
            )
            .unwrap();
            out
        })
        .collect();
    // Shard 1 lost its last record.
    let log = episodes_file(&shards[1], "shortest-path");
    let text = std::fs::read_to_string(&log).unwrap();
    let kept: Vec<&str> = text.lines().collect();
    std::fs::write(&log, format!("{}\n", kept[..kept.len() - 1].join("\n"))).unwrap();
    let merged = scratch("incomplete-merged");
    let e = format!(
        "{:#}",
        ieve_bench::merge::merge(&merged, &shards).unwrap_err()
    );
    assert!(
        e.contains(&format!("{}: shard 1/2 is incomplete", shards[1].display()))
            && e.contains("lacks 1 of its 2 episodes"),
        "{e}"
    );
    assert!(!merged.exists(), "nothing is written");
    for d in &shards {
        let _ = std::fs::remove_dir_all(d);
    }
}

// Issue 39: two writers, one folder.

/// The references (shortest-path, random) on `limit` smoke episodes of at most `max_steps`.
fn references_suite(max_steps: u32) -> Suite {
    let mut s = quick_suite();
    s.env.max_steps = max_steps;
    s.variants
        .retain(|v| matches!(v.name.as_str(), "shortest-path" | "random"));
    s.orderings.clear();
    s
}

/// The lines of a file.
fn file_lines(path: &Path) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(String::from)
        .collect()
}

/// Issue 39, defect 4: `bench report` trusted folder names over records: with two variants'
/// `episodes.jsonl` swapped it printed random's numbers on the shortest-path row, although
/// every record names its variant. Report, resume and merge now refuse the file, naming it
/// and the line.
#[test]
fn issue39_bench_report_trusts_the_records_over_the_folder_names() {
    let out = scratch("swapped-variants");
    let suite = references_suite(40);
    let opts = options(suite, Some(2), Shard::ALL, 2, &out);
    runner::run(&opts, &|_| {}).unwrap();
    write_report(&out).unwrap();
    let (sp, random) = (
        episodes_file(&out, "shortest-path"),
        episodes_file(&out, "random"),
    );
    let tmp = out.join("swap.jsonl");
    std::fs::rename(&sp, &tmp).unwrap();
    std::fs::rename(&random, &sp).unwrap();
    std::fs::rename(&tmp, &random).unwrap();
    let e = format!("{:#}", write_report(&out).unwrap_err());
    assert!(
        e.contains(&format!("{}, line 1", sp.display()))
            && e.contains("a record of variant \"random\"")
            && e.contains("in variant \"shortest-path\"'s file"),
        "{e}"
    );
    // A resume refuses the folder the same way, before running anything.
    let e = format!("{:#}", runner::run(&opts, &|_| {}).unwrap_err());
    assert!(e.contains(&format!("{}, line 1", sp.display())), "{e}");
    let _ = std::fs::remove_dir_all(&out);
}

/// Issue 39: every record carries its variant's fingerprint; a record copied from a run of
/// another plan (another `max_steps`) is refused by report, resume and merge, naming the file
/// and the line; records written before fingerprints existed are taken on the plan's word.
#[test]
fn issue39_records_of_another_plan_are_refused_and_legacy_records_accepted() {
    let five = scratch("fingerprint-5-steps");
    let many = scratch("fingerprint-40-steps");
    let run = |suite: Suite, out: &Path| {
        let opts = options(suite, Some(2), Shard::ALL, 2, out);
        runner::run(&opts, &|_| {}).unwrap();
        opts
    };
    run(references_suite(5), &five);
    let opts = run(references_suite(40), &many);
    let log = episodes_file(&many, "shortest-path");
    let mine = file_lines(&log);
    let theirs = file_lines(&episodes_file(&five, "shortest-path"));
    let fp = |line: &str| {
        serde_json::from_str::<serde_json::Value>(line).unwrap()["fingerprint"]
            .as_str()
            .map(String::from)
    };
    let v = opts.suite.variant("shortest-path").unwrap();
    assert_eq!(fp(&mine[0]), Some(v.fingerprint(&opts.suite.env)));
    assert_ne!(
        fp(&mine[0]),
        fp(&theirs[0]),
        "max_steps enters the fingerprint"
    );
    // A 5-step record appended to the 40-step folder, as a copy would.
    std::fs::write(&log, format!("{}\n{}\n", mine.join("\n"), theirs[0])).unwrap();
    let want = format!("{}, line 3", log.display());
    let e = format!("{:#}", write_report(&many).unwrap_err());
    assert!(
        e.contains(&want)
            && e.contains("fingerprint")
            && e.contains("another agent or environment"),
        "{e}"
    );
    let e = format!("{:#}", runner::run(&opts, &|_| {}).unwrap_err());
    assert!(e.contains(&want), "{e}");
    // Records without a fingerprint (written before it existed) are accepted: report and
    // resume go on.
    let legacy: Vec<String> = mine
        .iter()
        .map(|l| {
            let mut r: serde_json::Value = serde_json::from_str(l).unwrap();
            r.as_object_mut().unwrap().remove("fingerprint");
            r.to_string()
        })
        .collect();
    std::fs::write(&log, format!("{}\n", legacy.join("\n"))).unwrap();
    write_report(&many).unwrap();
    let again = runner::run(&opts, &|_| {}).unwrap();
    assert_eq!((again.ran, again.resumed), (0, 4));
    // A hand-edited measure out of its range is refused, naming the field.
    let mut r: serde_json::Value = serde_json::from_str(&legacy[0]).unwrap();
    r["spl"] = (-3.0).into();
    std::fs::write(&log, format!("{r}\n{}\n", legacy[1])).unwrap();
    let e = format!("{:#}", write_report(&many).unwrap_err());
    assert!(
        e.contains(&format!("{}, line 1", log.display())) && e.contains("spl = -3"),
        "{e}"
    );
    // Two different finished results of one episode: the second is refused, naming both lines.
    let mut other: serde_json::Value = serde_json::from_str(&legacy[0]).unwrap();
    other["steps"] = (other["steps"].as_u64().unwrap() + 1).into();
    std::fs::write(&log, format!("{}\n{}\n{other}\n", legacy[0], legacy[1])).unwrap();
    let e = format!("{:#}", write_report(&many).unwrap_err());
    assert!(
        e.contains(&format!("{}, line 3", log.display())) && e.contains("line 1"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&five);
    let _ = std::fs::remove_dir_all(&many);
}

/// Issue 39, defect 1 (in one process): a run folder is owned by one writer at a time; the
/// lock is taken before the plan is read, and released when the run ends.
#[test]
fn issue39_a_run_folder_has_one_writer_at_a_time() {
    let out = scratch("locked");
    std::fs::create_dir_all(&out).unwrap();
    let opts = options(references_suite(5), Some(1), Shard::ALL, 1, &out);
    let held = ieve_io::lock::FolderLock::acquire(&out).unwrap();
    let e = format!("{:#}", runner::run(&opts, &|_| {}).unwrap_err());
    assert!(
        e.contains(&format!("--out {}", out.display()))
            && e.contains(&format!("pid {}", std::process::id()))
            && e.contains("one process at a time"),
        "{e}"
    );
    assert!(!out.join("plan.json").exists(), "refused before the plan");
    drop(held);
    runner::run(&opts, &|_| {}).unwrap();
    assert!(
        !out.join(ieve_io::lock::LOCK_FILE).exists(),
        "released (and its file removed) when the run ended"
    );
    let _ = std::fs::remove_dir_all(&out);
}
