//! The one runner of `ieve bench run` and `ieve run`: every variant of a suite over the same
//! episodes, in parallel (rayon over (variant, episode) pairs, one house at a time, one renderer
//! per worker thread), resumable (each variant appends to its `episodes.jsonl`; episodes already
//! there are skipped, errored ones retried), with failed episodes (panics included) recorded as
//! errored and the batch going on. `ieve run` is a one-variant plan written straight into its
//! folder ([`Layout::Single`]), with IEVE's traces, maps and frames as extra [`Outputs`].
//!
//! Results do not depend on the thread count or the order episodes finish in: each episode's
//! agent is seeded from its (scene_id, episode_id) (`ieve_agent::policy::episode_seed`) and
//! reports sort by that key.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use ieve_agent::episode_loop::run_episode;
use ieve_sim::env::{EnvSpec, World};
use ieve_sim::episode::{Checks, Episode, EpisodeDataset, Goal};
use ieve_sim::metrics::{EpisodeResult, Summary};
use rayon::prelude::*;

use crate::agents::{BuiltAgent, ExternalAgents, Prepared};
use crate::observers::{Both, FrameWriter, RecordObserver};
use crate::outputs;
use crate::record::{
    self, EpisodeFacts, EpisodeKey, EpisodeRecord, Layout, PLAN_FORMAT, RunPlan, Session,
    TRAJECTORY_POINTS,
};
use crate::renderers::{ReleaseRenderers, reset_renderer, with_renderer};
use crate::shard::Shard;
use crate::suite::{Suite, Variant};
use crate::taxonomy::{self, Outcome, Tracer, Truth};

/// Most worker threads a run takes (`--threads`).
pub const MAX_THREADS: usize = 1024;

/// What a run (`bench run`, or `ieve run` as a one-variant plan) was asked to do.
#[derive(Clone, Debug)]
pub struct RunOptions {
    pub suite: Suite,
    /// Episodes file or split folder (the suite's default when `None`).
    pub episodes: Option<PathBuf>,
    pub scenes: Option<PathBuf>,
    pub limit: Option<usize>,
    /// Run an evenly spaced `first` of the plan's episodes before the rest (the plan is the
    /// same; only the order changes), so a run stopped on the way holds an evenly spread
    /// subset for an interim report.
    pub first: Option<usize>,
    pub shard: Shard,
    /// Worker threads (default: one per core).
    pub threads: Option<usize>,
    pub out: PathBuf,
    /// Where the variants' files go in `out`.
    pub layout: Layout,
    /// Files beyond the records.
    pub outputs: Outputs,
}

impl RunOptions {
    /// A single-folder run of a one-variant suite ([`Suite::single`]) over its default
    /// episodes, all shards, into `out`.
    pub fn single(
        suite: Suite,
        scenes: Option<PathBuf>,
        limit: Option<usize>,
        threads: Option<usize>,
        out: PathBuf,
        outputs: Outputs,
    ) -> RunOptions {
        RunOptions {
            episodes: Some(suite.default_episodes.clone()),
            suite,
            scenes,
            limit,
            first: None,
            shard: Shard::ALL,
            threads,
            out,
            layout: Layout::Single,
            outputs,
        }
    }
}

/// Per-episode files beyond the records (`ieve run`'s flags); `bench run` writes none.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Outputs {
    /// IEVE: `traces/<scene>__<episode>.json` (its [`ieve_agent::EpisodeReport`]) and
    /// `agent_summary.json`.
    pub traces: bool,
    /// IEVE: `viz/<scene>__<episode>.png`, the top-down map.
    pub viz: bool,
    /// Every step's colour frame, `frames/<scene>__<episode>/<step:04>.png`.
    pub frames: bool,
}

/// Progress of a run, for the caller's progress bar.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    /// Episodes (variant × episode) finished this invocation, and to do.
    pub done: usize,
    pub total: usize,
    pub successes: usize,
    pub errors: usize,
}

/// What a run did.
#[derive(Clone, Debug)]
pub struct RunOutcome {
    pub plan: RunPlan,
    /// Episodes (variant × episode) run now, and found already done.
    pub ran: usize,
    pub resumed: usize,
    pub errors: usize,
    pub wall_secs: f64,
    pub threads: usize,
}

/// Resolves a `scene_id`: as a path, or `<scenes>/<basename>.glb` when a scenes folder is given
/// (the one scene resolver of every command).
pub fn scene_path(scene_id: &str, scenes: Option<&Path>) -> PathBuf {
    match scenes {
        Some(dir) => dir.join(format!(
            "{}.glb",
            ieve_sim::episode::scene_basename(scene_id)
        )),
        None => PathBuf::from(scene_id),
    }
}

/// The episodes of a dataset in run order: sorted by (scene_id, episode_id), then `limit` of
/// them evenly spaced through that order (so a small subset still spans the houses).
pub fn select_episodes(dataset: &EpisodeDataset, limit: Option<usize>) -> Vec<Episode> {
    let mut all = dataset.episodes.clone();
    all.sort_by(|a, b| (&a.scene_id, &a.episode_id).cmp(&(&b.scene_id, &b.episode_id)));
    match limit {
        Some(n) => crate::suite::evenly_spaced(all.len(), n)
            .into_iter()
            .map(|i| all[i].clone())
            .collect(),
        None => all,
    }
}

/// Reads the plan's dataset, and checks its object ids and categories against the scenes'
/// annotations when every scene has one (our `.glb` + annotation files).
pub fn read_dataset(episodes: &Path, scenes: Option<&Path>) -> Result<EpisodeDataset> {
    if let Some(dir) = scenes.filter(|d| !d.is_dir()) {
        bail!("--scenes {}: no such folder", dir.display());
    }
    let checks = Checks::new().with_scene_resolver(|id: &str| scene_path(id, scenes).exists());
    let dataset = EpisodeDataset::read_with(episodes, &checks)
        .with_context(|| format!("reading episodes {}", episodes.display()))?;
    let mut annotations = Vec::new();
    for id in dataset.scene_names() {
        if let Ok((ann, _)) = ieve_scenes::gltf_io::scene_files(&scene_path(id, scenes)) {
            annotations.push(ieve_scenes::gltf_io::read_annotation(&ann)?);
        }
    }
    if annotations.len() == dataset.scene_names().len() {
        dataset
            .validate(&Checks::new().with_annotations(annotations.iter()))
            .with_context(|| {
                format!("{}: episodes do not match their scenes", episodes.display())
            })?;
    }
    Ok(dataset)
}

/// The directory of a variant's outputs in a suite's run folder.
pub fn variant_dir(out: &Path, variant: &str) -> PathBuf {
    out.join(variant)
}

/// A variant's `episodes.jsonl` in a suite's run folder.
pub fn episodes_file(out: &Path, variant: &str) -> PathBuf {
    variant_dir(out, variant).join("episodes.jsonl")
}

impl Layout {
    /// The directory of `variant`'s files in the run folder `out`.
    pub fn dir(self, out: &Path, variant: &str) -> PathBuf {
        match self {
            Layout::Suite => variant_dir(out, variant),
            Layout::Single => out.to_path_buf(),
        }
    }

    pub fn episodes_file(self, out: &Path, variant: &str) -> PathBuf {
        self.dir(out, variant).join("episodes.jsonl")
    }
}

/// Runs a suite (see the module docs); the report is written separately
/// ([`crate::report::write_report`]).
pub fn run(opts: &RunOptions, progress: &(dyn Fn(&Progress) + Sync)) -> Result<RunOutcome> {
    run_with(opts, None, progress)
}

/// [`run`], with `external` making the agents of [`crate::agents::AgentSpec::External`]
/// variants (`ieve.evaluate`'s Python policy).
#[expect(
    clippy::too_many_lines,
    reason = "the runner's one entry, from the plan, lock and resume log through the thread pool to the summaries; its stages share the run's state"
)]
pub fn run_with(
    opts: &RunOptions,
    external: Option<&ExternalAgents>,
    progress: &(dyn Fn(&Progress) + Sync),
) -> Result<RunOutcome> {
    let started = Instant::now();
    let started_unix_secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    let threads = opts.threads.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, |n| n.get().min(MAX_THREADS))
    });
    if !(1..=MAX_THREADS).contains(&threads) {
        bail!("--threads {threads}: must be between 1 and {MAX_THREADS}");
    }
    let episodes_path = opts
        .episodes
        .clone()
        .unwrap_or_else(|| opts.suite.default_episodes.clone());
    if !episodes_path.exists() {
        bail!(
            "{}: no such episodes file or split folder (generate it with `ieve scenes generate` \
             and `ieve episodes generate`, or pass --episodes)",
            episodes_path.display()
        );
    }
    let dataset = read_dataset(&episodes_path, opts.scenes.as_deref())?;
    let selected = select_episodes(&dataset, opts.limit);
    let mine = opts.shard.select(&selected);
    if opts.layout == Layout::Single && opts.suite.variants.len() != 1 {
        bail!(
            "a single-folder run holds one variant, the suite has {}",
            opts.suite.variants.len()
        );
    }
    let plan = RunPlan {
        format: PLAN_FORMAT.into(),
        layout: opts.layout,
        suite: opts.suite.clone(),
        episodes: episodes_path.clone(),
        scenes: opts.scenes.clone(),
        limit: opts.limit,
        total_episodes: selected.len(),
        shard: opts.shard,
        episode_keys: mine
            .iter()
            .map(|e| (e.scene_id.clone(), e.episode_id.clone()))
            .collect(),
        generator_versions: selected
            .iter()
            .map(ieve_sim::sampling::generator_version)
            .collect::<BTreeSet<u32>>()
            .into_iter()
            .collect(),
    };
    std::fs::create_dir_all(&opts.out)
        .with_context(|| format!("creating {}", opts.out.display()))?;
    // One process at a time writes a run folder (held until this returns; the kernel releases
    // it if the process dies), taken before its plan is read.
    let _lock = ieve_io::lock::FolderLock::acquire(&opts.out)
        .with_context(|| format!("--out {}", opts.out.display()))?;
    let plan_path = opts.out.join("plan.json");
    match opts.layout {
        Layout::Suite if plan_path.exists() => {
            RunPlan::read(&plan_path)?.check_same(&plan, &plan_path)?
        }
        // A single folder takes more episodes of the same agent (another --limit, another
        // episodes file), never another agent or environment; its plan.json stays the first.
        Layout::Single if plan_path.exists() => {
            RunPlan::read(&plan_path)?.check_same_agent(&plan, &plan_path)?
        }
        _ => {
            let log = opts
                .layout
                .episodes_file(&opts.out, &plan.suite.variants[0].name);
            if opts.layout == Layout::Single && std::fs::metadata(&log).is_ok_and(|m| m.len() > 0) {
                bail!(
                    "{}: holds results of an unrecorded agent (no {}); use a new --out or \
                     delete the folder",
                    log.display(),
                    plan_path.display()
                );
            }
            ieve_io::write_atomic(&plan_path, &serde_json::to_vec_pretty(&plan)?)?
        }
    }

    // What is left to do, per variant, in passes: a variant with a `limit` runs on that
    // evenly spaced subset of the whole plan (before sharding), and the smaller subsets run
    // first, scene by scene within a pass.
    let passes = run_passes(&plan.suite.variants, opts.first, selected.len());
    let key_of = |e: &Episode| (e.scene_id.clone(), e.episode_id.clone());
    let index_of: BTreeMap<EpisodeKey, usize> = selected
        .iter()
        .enumerate()
        .map(|(i, e)| (key_of(e), i))
        .collect();
    let mut logs = Vec::new();
    let mut resumed = 0;
    let mut todo: BTreeMap<(usize, PathBuf), Vec<(usize, &Episode)>> = BTreeMap::new();
    for (vi, v) in plan.suite.variants.iter().enumerate() {
        let dir = opts.layout.dir(&opts.out, &v.name);
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let path = opts.layout.episodes_file(&opts.out, &v.name);
        let runs: BTreeSet<usize> = v.episode_indices(selected.len()).into_iter().collect();
        // Errored records are retried; records of another variant or plan stop the run.
        let done = read_checked(&opts.out, &plan, v)?;
        for e in &mine {
            let key = key_of(e);
            let i = index_of[&key];
            if !runs.contains(&i) {
                continue;
            }
            if done.get(&key).is_some_and(|r| r.result.error.is_none()) {
                resumed += 1;
            } else {
                todo.entry((passes[i], scene_path(&e.scene_id, opts.scenes.as_deref())))
                    .or_default()
                    .push((vi, e));
            }
        }
        logs.push(ieve_io::jsonl::AppendLog::open(&path)?);
    }
    let total: usize = todo.values().map(Vec::len).sum();
    progress(&Progress {
        done: 0,
        total,
        successes: 0,
        errors: 0,
    });
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("starting the worker threads")?;
    let _release = ReleaseRenderers(Some(&pool));
    let counters = [
        AtomicUsize::new(0),
        AtomicUsize::new(0),
        AtomicUsize::new(0),
    ];
    let write_error: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    let failed = AtomicBool::new(false);
    let env_spec = &plan.suite.env;
    let fingerprints: Vec<String> = plan
        .suite
        .variants
        .iter()
        .map(|v| v.fingerprint(env_spec))
        .collect();
    // Shared per variant (the matcher), loaded only for variants with work left.
    let needed: BTreeSet<usize> = todo.values().flatten().map(|(vi, _)| *vi).collect();
    let prepared: Vec<Result<Prepared, String>> = plan
        .suite
        .variants
        .iter()
        .enumerate()
        .map(|(vi, v)| {
            if needed.contains(&vi) {
                v.agent.prepare(&v.env(&plan.suite.env))
            } else {
                Ok(Prepared::default())
            }
        })
        .collect();
    pool.install(|| {
        for ((_, path), units) in &todo {
            let world = load_world(path, env_spec);
            // After a failed write no further episode starts (its record could not be kept).
            let _ = units.par_iter().try_for_each(|&(vi, e)| {
                if failed.load(Ordering::SeqCst) {
                    return Err(());
                }
                let variant = &plan.suite.variants[vi];
                let dir = opts.layout.dir(&opts.out, &variant.name);
                let mut rec = run_one(
                    &world,
                    &variant.env(env_spec),
                    &dataset,
                    e,
                    variant,
                    &prepared[vi],
                    external,
                    &opts.outputs,
                    &dir,
                );
                rec.fingerprint = Some(fingerprints[vi].clone());
                if let Err(err) = logs[vi].append(&rec) {
                    failed.store(true, Ordering::SeqCst);
                    if let Ok(mut slot) = write_error.lock() {
                        slot.get_or_insert(err.into());
                    }
                    return Err(());
                }
                let done = counters[0].fetch_add(1, Ordering::SeqCst) + 1;
                let successes = counters[1]
                    .fetch_add((rec.result.success_1m > 0.0) as usize, Ordering::SeqCst)
                    + (rec.result.success_1m > 0.0) as usize;
                let errors = counters[2]
                    .fetch_add(rec.result.error.is_some() as usize, Ordering::SeqCst)
                    + rec.result.error.is_some() as usize;
                progress(&Progress {
                    done,
                    total,
                    successes,
                    errors,
                });
                Ok(())
            });
            if failed.load(Ordering::SeqCst) {
                break;
            }
        }
    });
    if let Some(err) = write_error.into_inner().ok().flatten() {
        return Err(err);
    }
    let wall_secs = started.elapsed().as_secs_f64();
    if total > 0 {
        record::append_session(
            &opts.out.join("sessions.jsonl"),
            &Session {
                shard: opts.shard,
                threads,
                episodes_run: total,
                wall_secs,
                started_unix_secs,
            },
        )?;
    }
    write_summaries(&opts.out, &plan)?;
    if opts.outputs.traces
        && let Some(crate::agents::AgentSpec::Ieve { config }) =
            plan.suite.variants.first().map(|v| &v.agent)
    {
        let dir = opts.layout.dir(&opts.out, &plan.suite.variants[0].name);
        let s = outputs::ieve_summary(config, &mine, &dir.join("traces"))?;
        ieve_io::write_atomic(
            &dir.join("agent_summary.json"),
            &serde_json::to_vec_pretty(&s)?,
        )?;
    }
    Ok(RunOutcome {
        ran: total,
        resumed,
        errors: counters[2].load(Ordering::SeqCst),
        wall_secs,
        threads,
        plan,
    })
}

/// The pass of each of the plan's `len` episodes: 0 for those in the smallest subset (of the
/// variants' limits and `first`), 1 for the rest of the next smallest, and so on (all in pass
/// 0 when there is no limit).
fn run_passes(variants: &[Variant], first: Option<usize>, len: usize) -> Vec<usize> {
    let mut limits: Vec<usize> = variants
        .iter()
        .map(|v| v.limit)
        .chain([first, None])
        .map(|l| l.unwrap_or(len).min(len))
        .collect();
    limits.sort_unstable();
    limits.dedup();
    let mut pass = vec![usize::MAX; len];
    for (k, &n) in limits.iter().enumerate() {
        for i in crate::suite::evenly_spaced(len, n) {
            if pass[i] == usize::MAX {
                pass[i] = k;
            }
        }
    }
    pass.iter_mut()
        .for_each(|p| *p = (*p).min(limits.len().saturating_sub(1)));
    pass
}

/// Per variant `summary.json` (habitat-style means over the plan's episodes).
pub fn write_summaries(out: &Path, plan: &RunPlan) -> Result<()> {
    for v in &plan.suite.variants {
        let records = read_checked(out, plan, v)?;
        let results: Vec<EpisodeResult> = plan
            .episode_keys
            .iter()
            .filter_map(|k| records.get(k).map(|r| r.result.clone()))
            .collect();
        let summary = Summary::from_results(&results);
        ieve_io::write_atomic(
            &plan.layout.dir(out, &v.name).join("summary.json"),
            &serde_json::to_vec_pretty(&summary)?,
        )?;
    }
    Ok(())
}

/// Variant `v`'s records in the run folder `out` of `plan`, each checked to be its
/// ([`record::read_variant_records`]).
fn read_checked(
    out: &Path,
    plan: &RunPlan,
    v: &Variant,
) -> Result<BTreeMap<EpisodeKey, EpisodeRecord>> {
    record::read_variant_records(
        &plan.layout.episodes_file(out, &v.name),
        &v.name,
        &v.fingerprint(&plan.suite.env),
    )
}

/// A scene's world, or why it failed to load.
struct LoadedWorld {
    world: Result<Arc<World>, String>,
}

fn load_world(path: &Path, spec: &EnvSpec) -> LoadedWorld {
    let world = ieve_scenes::load_scene(path)
        .map_err(anyhow::Error::from)
        .and_then(|s| World::new(s, spec).map_err(anyhow::Error::from))
        .map(Arc::new)
        .map_err(|e| format!("{}: {e:#}", path.display()));
    LoadedWorld { world }
}

/// Other instances of the goal's category in the house.
fn look_alikes(world: &World, goal: &Goal) -> Option<u32> {
    let a = &world.scene.annotation;
    let category = a.instance(goal.object_id)?.category?;
    Some(
        a.instances
            .iter()
            .filter(|i| i.id != goal.object_id && i.category == Some(category))
            .count() as u32,
    )
}

/// The goal's instance and its look-alikes, for the taxonomy.
fn truth(world: &World, goal: &Goal) -> Truth {
    let a = &world.scene.annotation;
    let category = a.instance(goal.object_id).and_then(|i| i.category);
    let instances = a
        .instances
        .iter()
        .filter(|i| i.id == goal.object_id || (category.is_some() && i.category == category))
        .map(|i| (i.id, i.obb))
        .collect();
    Truth::new(goal.object_id, instances)
}

/// Runs one (variant, episode); every failure, panics included, becomes an errored record
/// (without its fingerprint: the caller sets it). `dir`: the variant's folder (for `outputs`).
#[expect(
    clippy::too_many_arguments,
    reason = "the run's shared state and one (variant, episode), each borrowed separately"
)]
#[expect(
    clippy::too_many_lines,
    reason = "one episode's every failure path (preparation, world, agent, panic) ends in a record here, side by side"
)]
fn run_one(
    loaded: &LoadedWorld,
    spec: &EnvSpec,
    dataset: &EpisodeDataset,
    e: &Episode,
    variant: &Variant,
    prepared: &Result<Prepared, String>,
    external: Option<&ExternalAgents>,
    outputs: &Outputs,
    dir: &Path,
) -> EpisodeRecord {
    let started = Instant::now();
    let goal = dataset.goal(e);
    let facts = EpisodeFacts {
        category: e.object_category.clone(),
        start_geodesic_m: e.info.geodesic_distance,
        look_alikes: match (&loaded.world, goal) {
            (Ok(w), Some(g)) => look_alikes(w, g),
            _ => None,
        },
    };
    let errored = |msg: String| EpisodeRecord {
        variant: variant.name.clone(),
        fingerprint: None,
        result: EpisodeResult::errored(&e.episode_id, &e.scene_id, msg),
        facts: facts.clone(),
        mode_steps: None,
        cost: Default::default(),
        trajectory_xz_m: Vec::new(),
        trace: None,
        outcome: (!variant.agent.is_reference()).then_some(Outcome::Errored),
    };
    let (world, goal) = match (&loaded.world, goal) {
        (Err(msg), _) => return errored(msg.clone()),
        (_, None) => return errored(format!("goal {} missing from the dataset", e.goal_key())),
        (Ok(w), Some(g)) => (w, g),
    };
    let prepared = match prepared {
        Ok(p) => p,
        Err(msg) => return errored(msg.clone()),
    };
    if let Some((from, records)) = &prepared.imported {
        return match records.get(&(e.scene_id.clone(), e.episode_id.clone())) {
            Some(r) => EpisodeRecord {
                variant: variant.name.clone(),
                ..r.clone()
            },
            None => errored(format!(
                "no record of this episode in {}: evaluate it there first (ieve.evaluate(..., \
                 out=\"{}\"))",
                from.join("episodes.jsonl").display(),
                from.display()
            )),
        };
    }
    let attempt = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut agent = match variant.agent.build(prepared, external) {
            Ok(a) => a,
            Err(err) => return Err(format!("building agent {}: {err}", variant.name)),
        };
        let tracer = (!variant.agent.is_reference()).then(|| Tracer::new(truth(world, goal)));
        let mut recorder = RecordObserver::new(tracer);
        let name = outputs::episode_file_name(e);
        let mut frames = outputs
            .frames
            .then(|| FrameWriter::new(dir.join("frames").join(&name)));
        let mut result = with_renderer(|t| {
            let gpu = t.scene(world)?;
            let mut both;
            let observer: &mut dyn ieve_agent::Observer = match &mut frames {
                Some(f) => {
                    both = Both(&mut recorder, f);
                    &mut both
                }
                None => &mut recorder,
            };
            Ok(run_episode(
                world,
                &gpu,
                spec,
                &mut t.renderer,
                e,
                goal,
                agent.as_agent(),
                observer,
            ))
        })
        .map_err(|err| format!("{err:#}"))?;
        if let BuiltAgent::Ieve(ieve) = &agent
            && outputs.traces
        {
            let written = outputs::write_ieve_outputs(
                ieve,
                &dir.join("traces").join(format!("{name}.json")),
                outputs
                    .viz
                    .then(|| dir.join("viz").join(format!("{name}.png"))),
                outputs::goal_in_start_frame(e, goal),
            );
            if let Err(err) = written
                && result.error.is_none()
            {
                result = EpisodeResult::errored(
                    &e.episode_id,
                    &e.scene_id,
                    format!("writing the trace: {err:#}"),
                );
            }
        }
        let cost = recorder.cost(started.elapsed().as_secs_f64());
        let trace = recorder.tracer.take().map(Tracer::finish);
        Ok(EpisodeRecord {
            fingerprint: None,
            outcome: trace.as_ref().map(|t| taxonomy::classify(&result, t)),
            trace,
            variant: variant.name.clone(),
            facts: facts.clone(),
            mode_steps: recorder.saw_mode.then_some(recorder.modes),
            cost,
            trajectory_xz_m: record::thin_trajectory(&recorder.trajectory_xz_m, TRAJECTORY_POINTS),
            result,
        })
    }));
    match attempt {
        Ok(Ok(r)) => r,
        Ok(Err(msg)) => errored(msg),
        Err(panic) => {
            // The renderer may be mid-frame: start this thread on a fresh one.
            reset_renderer();
            let msg = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown panic".into());
            errored(format!("panicked: {msg}"))
        }
    }
}

/// Every record of a run folder for its plan's episodes, per variant (in suite order), keyed
/// and sorted by episode; episodes not yet run are missing.
pub fn collect(
    out: &Path,
    plan: &RunPlan,
) -> Result<Vec<(String, BTreeMap<EpisodeKey, EpisodeRecord>)>> {
    let keys: BTreeSet<&EpisodeKey> = plan.episode_keys.iter().collect();
    plan.suite
        .variants
        .iter()
        .map(|v| {
            let mut recs = read_checked(out, plan, v)?;
            recs.retain(|k, _| keys.contains(k));
            Ok((v.name.clone(), recs))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agents::AgentSpec;

    fn variant(name: &str, limit: Option<usize>) -> Variant {
        Variant {
            name: name.into(),
            label: name.into(),
            agent: AgentSpec::Random,
            camera: None,
            embodiment: None,
            limit,
            paper: None,
        }
    }

    #[test]
    fn the_smaller_subset_runs_first_and_lies_inside_the_larger() {
        let vs = [variant("all", None), variant("some", Some(3))];
        let passes = run_passes(&vs, None, 10);
        let first: Vec<usize> = (0..10).filter(|&i| passes[i] == 0).collect();
        assert_eq!(first, vs[1].episode_indices(10));
        assert_eq!(first, [0, 3, 6]);
        assert!((0..10).all(|i| passes[i] <= 1));
        // No limits: one pass.
        assert!(
            run_passes(&[variant("a", None)], None, 4)
                .iter()
                .all(|&p| p == 0)
        );
        // --first orders a run without limits the same way.
        let first = run_passes(&[variant("a", None)], Some(3), 10);
        assert_eq!(
            (0..10).filter(|&i| first[i] == 0).collect::<Vec<_>>(),
            [0, 3, 6]
        );
        // A limit above the plan is the whole plan.
        assert_eq!(variant("x", Some(50)).episode_indices(4), [0, 1, 2, 3]);
    }
}
