//! `ieve`: the command line over the ieve crates. Parse → build a validated plan → run → exit
//! code; all the work lives in the library crates.
//!
//! Closed sets of values are clap enums ([`values`]); the long commands report through one
//! progress display ([`progress`]); log records (`tracing`, and `log` through its bridge) go to
//! stderr, filtered by `RUST_LOG` (default `warn`).

/// `println!` that fails (naming stdout) instead of panicking when the write does (a closed
/// pipe, a full disk); for functions returning `anyhow::Result`.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        ::anyhow::Context::context(
            writeln!(std::io::stdout().lock(), $($arg)*),
            "writing to stdout",
        )?
    }};
}

mod bench_cmd;
mod check_episodes;
mod episodes;
mod images;
mod matching;
mod progress;
mod reid;
mod seg;
mod sheet;
mod values;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use glam::Vec3;
use ieve_agent::matching::MatcherSpec;
use ieve_bench::agents::AgentSpec;
use ieve_scenes::Split;
use ieve_sim::physics::STRETCH_CAMERA_HEIGHT_M;
use ieve_sim::render::{BenchOptions, CameraSpec, Renderer, RendererOptions, camera_pose};
use values::{
    CameraArg, EmbodimentArg, ExploreArg, MatcherArg, PerceptionArg, PrecisionArg, RuntimeArg,
    SplitArg, SwitchArg,
};

#[derive(Parser)]
#[command(
    name = "ieve",
    version,
    about = "Instance ImageGoal Navigation: simulator, IEVE agent and benchmarks",
    after_help = "Progress goes to stderr: a bar on a terminal, a plain line every 10 s (or every \
                  tenth of the work) otherwise. Logs go to stderr too, filtered by RUST_LOG \
                  (default: warn; e.g. RUST_LOG=info shows the GPU adapter and model choices)."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Generate procedural houses.
    Scenes {
        #[command(subcommand)]
        command: ScenesCommand,
    },
    /// Render RGB, depth, instance and semantic images of a scene from one camera pose.
    #[command(
        after_help = "Example:\n  ieve render --scene scenes/smoke/smoke-000.glb --yaw 90 --out runs/render"
    )]
    Render(RenderArgs),
    /// Generate IIN episodes (Habitat's InstanceImageNav format).
    Episodes {
        #[command(subcommand)]
        command: EpisodesCommand,
    },
    /// Run an agent over episodes: `<out>/episodes.jsonl` (appended, resumable) and
    /// `<out>/summary.json`.
    #[command(after_help = "Examples:\n  ieve run --agent shortest-path --episodes \
                            scenes/smoke/episodes/smoke --out runs/sp\n  ieve run --agent ieve \
                            --perception gt-semantic --matcher xfeat-lighterglue --episodes \
                            scenes/smoke/episodes/smoke --limit 2 --out runs/ieve")]
    Run(RunArgs),
    /// The paper's evaluation in our world: suites of agent variants over the same episodes.
    Bench {
        #[command(subcommand)]
        command: BenchCommand,
    },
    /// Performance tests that print figures: renderer, environment, matcher.
    Perf {
        #[command(subcommand)]
        command: PerfCommand,
    },
    /// Match two images with DISK + LightGlue or XFeat + LighterGlue; prints JSON.
    #[command(
        after_help = "Example:\n  ieve match goal.png view.png --matcher xfeat-lighterglue \
                            --out matches.png"
    )]
    Match(matching::MatchArgs),
    /// The instance re-ID dataset and the fit of the switch thresholds.
    Reid {
        #[command(subcommand)]
        command: reid::ReidCommand,
    },
    /// The onnx perception's segmenter measured on rendered frames with ground truth.
    Seg {
        #[command(subcommand)]
        command: seg::SegCommand,
    },
}

#[derive(Subcommand)]
enum ScenesCommand {
    /// Write a split's houses as `.glb` + `.annotation.json` + `.floorplan.png`.
    #[command(after_help = "Example:\n  ieve scenes generate --split smoke --out /tmp/smoke")]
    Generate {
        /// The split whose houses are written.
        #[arg(long, value_enum)]
        split: SplitArg,
        /// Output folder (default: scenes/<split>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Only the first N houses of the split (default: all of them).
        #[arg(long)]
        limit: Option<u32>,
    },
    /// Write a contact sheet (PNG, or JPEG for `.jpg`) of a house's goal instances: goal images
    /// near to far and an agent view per instance, look-alikes one above the other.
    #[command(
        after_help = "Example:\n  ieve scenes sheet --scene scenes/smoke/smoke-001.glb \
                      --episodes scenes/smoke/episodes/smoke --out runs/sheet-smoke-001.png"
    )]
    Sheet {
        /// The house (`.glb` with its annotation beside it).
        #[arg(long)]
        scene: PathBuf,
        /// An episode folder with the house's goals (default: goals sampled as `ieve episodes
        /// generate` samples them).
        #[arg(long)]
        episodes: Option<PathBuf>,
        /// Goal images per instance.
        #[arg(long, default_value_t = 3)]
        views: usize,
        /// The image to write (`.png`, or `.jpg` for JPEG).
        #[arg(long)]
        out: PathBuf,
    },
}

#[derive(Subcommand)]
enum EpisodesCommand {
    /// Sample goals (view points, image goals) and episodes over a split's houses.
    #[command(after_help = "Example:\n  ieve episodes generate --split smoke --out /tmp/episodes")]
    Generate {
        /// The split whose houses are sampled.
        #[arg(long, value_enum)]
        split: SplitArg,
        /// Folder of the split's houses (default: scenes/<split>).
        #[arg(long)]
        scenes: Option<PathBuf>,
        /// Episodes per house (default: 1,000 over the split's houses; 4 per smoke house).
        #[arg(long)]
        per_scene: Option<usize>,
        /// Only the first N houses of the split (those `ieve scenes generate --limit N` wrote).
        #[arg(long)]
        limit: Option<u32>,
        /// Output root; the split goes to <out>/<split>/ (default: <scenes>/episodes).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Recompute every episode's start geodesic on the current navigation grid and compare it
    /// with the stored one (also counts view points off the start's island).
    #[command(
        after_help = "Example:\n  ieve episodes check --episodes scenes/smoke/episodes/smoke"
    )]
    Check {
        /// Episodes: a split folder or its split file.
        #[arg(long)]
        episodes: PathBuf,
        /// Folder holding the scenes (default: each episode's scene_id as a path).
        #[arg(long)]
        scenes: Option<PathBuf>,
        /// Also write the summary and every episode's check as JSON here.
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// `ieve run`'s agents.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum AgentArg {
    /// Follows the geodesic to the goal (privileged: an upper bound).
    ShortestPath,
    /// Uniform random velocities (a lower bound).
    Random,
    /// The IEVE agent (the flags marked IEVE below apply).
    Ieve,
    /// The Mod-IIN baseline (--config and --matcher apply).
    ModIin,
}

#[derive(Args)]
struct RunArgs {
    /// The agent that runs every episode.
    #[arg(long, value_enum)]
    agent: AgentArg,
    /// A split folder or its `<split>.json.gz`.
    #[arg(long)]
    episodes: PathBuf,
    /// Folder holding the scenes (default: each episode's scene_id as a path).
    #[arg(long)]
    scenes: Option<PathBuf>,
    /// Run N episodes, evenly spaced through the (scene_id, episode_id) order (default: all of
    /// them).
    #[arg(long, allow_hyphen_values = true)]
    limit: Option<usize>,
    /// Worker threads (default: one per core).
    #[arg(long, allow_hyphen_values = true)]
    threads: Option<usize>,
    /// The head camera (default: iin-challenge, Habitat's IIN challenge camera).
    #[arg(long, value_enum)]
    camera: Option<CameraArg>,
    /// The body (default: stretch, 1.41 m × 0.17 m; ieve-release: the release's 0.10 m radius).
    #[arg(long, value_enum)]
    embodiment: Option<EmbodimentArg>,
    /// Output folder: plan.json, episodes.jsonl, summary.json (and for IEVE traces/,
    /// agent_summary.json); a folder with results of the same agent in it is resumed.
    #[arg(long)]
    out: PathBuf,
    /// IEVE: the agent's configuration (JSON, `ieve_agent::IeveConfig`); Mod-IIN: its
    /// configuration (JSON, `ieve_agent::mod_iin::ModIinConfig`); flags below override it
    /// (default: the agent's defaults).
    #[arg(long)]
    config: Option<PathBuf>,
    /// IEVE: the perception (default: the config's, gt-semantic).
    #[arg(long, value_enum)]
    perception: Option<PerceptionArg>,
    /// IEVE, perception onnx: the instance-segmentation model (ONNX; see
    /// `ieve_agent::segmenter` for its inputs and outputs; default: the config's).
    #[arg(long)]
    seg_model: Option<PathBuf>,
    /// IEVE, perception onnx: the model's labels → goal categories (`ieve-class-map/1` JSON;
    /// default: the config's).
    #[arg(long)]
    class_map: Option<PathBuf>,
    /// IEVE: the switch policy (default: the config's, eve).
    #[arg(long, value_enum)]
    switch: Option<SwitchArg>,
    /// IEVE: the exploration (default: the config's, frontier).
    #[arg(long, value_enum)]
    explore: Option<ExploreArg>,
    /// IEVE, explore rl: the policy's ONNX file (default: the config's, else the committed
    /// assets/policies/explore-rl.onnx).
    #[arg(long)]
    explore_policy: Option<PathBuf>,
    /// IEVE and Mod-IIN: the matcher, with that matcher's default settings (default: the
    /// config's, disk-lightglue).
    #[arg(long, value_enum)]
    matcher: Option<MatcherArg>,
    /// IEVE and Mod-IIN: the matcher's inference runtime (default: the config's).
    #[arg(long, value_enum)]
    matcher_runtime: Option<RuntimeArg>,
    /// IEVE and Mod-IIN: the matcher's precision (default: the config's; bf16 needs openvino).
    #[arg(long, value_enum)]
    matcher_precision: Option<PrecisionArg>,
    /// IEVE: the switch thresholds file (`ieve reid calibrate`'s output; default: the
    /// config's).
    #[arg(long)]
    thresholds: Option<PathBuf>,
    /// IEVE: also write a top-down map picture per episode (`<out>/viz/`; default: off).
    #[arg(long)]
    viz: bool,
    /// Also write every step's colour frame, `<out>/frames/<scene>__<episode>/<step>.png`
    /// (default: off).
    #[arg(long)]
    frames: bool,
}

/// The agent a `run` names, with its validated configuration.
fn agent_choice(a: &RunArgs) -> Result<AgentSpec> {
    let ieve_only = a.perception.is_some()
        || a.seg_model.is_some()
        || a.class_map.is_some()
        || a.switch.is_some()
        || a.explore.is_some()
        || a.explore_policy.is_some()
        || a.thresholds.is_some()
        || a.viz;
    let reference = match a.agent {
        AgentArg::ShortestPath => Some(AgentSpec::ShortestPath),
        AgentArg::Random => Some(AgentSpec::Random),
        AgentArg::Ieve | AgentArg::ModIin => None,
    };
    if let Some(spec) = reference {
        if ieve_only
            || a.config.is_some()
            || a.matcher.is_some()
            || a.matcher_runtime.is_some()
            || a.matcher_precision.is_some()
        {
            bail!(
                "--config, --perception, --seg-model, --class-map, --switch, --explore, --explore-policy, --matcher, --matcher-runtime, --matcher-precision, --thresholds and --viz apply to --agent ieve only (--config and --matcher* to mod-iin too)"
            );
        }
        return Ok(spec);
    }
    if a.agent == AgentArg::ModIin {
        if ieve_only {
            bail!(
                "--perception, --seg-model, --class-map, --switch, --explore, --explore-policy, --thresholds and --viz apply to --agent ieve only"
            );
        }
        return mod_iin_choice(a);
    }
    let mut config = match &a.config {
        Some(p) => ieve_agent::IeveConfig::read(p)?,
        None => ieve_agent::IeveConfig::default(),
    };
    if let Some(p) = a.perception {
        config.perception = p.into();
    }
    if a.seg_model.is_some() || a.class_map.is_some() {
        let spec = match (config.onnx.take(), &a.seg_model, &a.class_map) {
            (Some(o), m, c) => ieve_agent::segmenter::OnnxSegSpec {
                model: m.clone().unwrap_or(o.model),
                class_map: c.clone().unwrap_or(o.class_map),
                ..*o
            },
            (None, Some(m), Some(c)) => {
                ieve_agent::segmenter::OnnxSegSpec::new(m.clone(), c.clone())
            }
            (None, _, _) => bail!(
                "--seg-model and --class-map go together (unless --config's onnx section gives the other)"
            ),
        };
        config.onnx = Some(Box::new(spec));
    }
    if let Some(s) = a.switch {
        config.switch = s.into();
    }
    if let Some(p) = &a.explore_policy {
        config.explore_policy = Some(p.clone());
    }
    if let Some(e) = a.explore {
        config.explore = e.into();
    }
    if let Some(m) = a.matcher {
        config.matcher = matcher_for(m, &config.matcher);
    }
    apply_engine(a, &mut config.matcher);
    if let Some(t) = &a.thresholds {
        config.thresholds = ieve_agent::thresholds::SwitchThresholds::read(t)?;
    }
    config.validate("ieve config (after flags)")?;
    Ok(AgentSpec::Ieve { config })
}

/// `--matcher-runtime` and `--matcher-precision` over `spec`.
fn apply_engine(a: &RunArgs, spec: &mut MatcherSpec) {
    if let Some(r) = a.matcher_runtime {
        spec.runtime = r.into();
    }
    if let Some(p) = a.matcher_precision {
        spec.precision = p.into();
    }
}

/// `kind`'s default matcher settings, keeping `old`'s models folder.
fn matcher_for(kind: MatcherArg, old: &MatcherSpec) -> MatcherSpec {
    MatcherSpec {
        models_dir: old.models_dir.clone(),
        ..MatcherSpec::for_kind(kind.into())
    }
}

/// `run --agent mod-iin`: `--config` (a `ModIinConfig` JSON, as in a suite's `mod-iin`
/// variant) and `--matcher` over the defaults.
fn mod_iin_choice(a: &RunArgs) -> Result<AgentSpec> {
    let mut config = match &a.config {
        Some(p) => {
            let bytes = std::fs::read(p).with_context(|| format!("reading {}", p.display()))?;
            // serde reads a struct from an array too: `[]` would be the defaults.
            if !bytes.trim_ascii_start().starts_with(b"{") {
                bail!(
                    "{}: not a JSON object (a Mod-IIN configuration is one)",
                    p.display()
                );
            }
            // Errors name the field's path (`matcher.threads`), line and column.
            ieve_io::json::parse::<ieve_agent::mod_iin::ModIinConfig>(&bytes, p)
                .context("--config (a Mod-IIN configuration)")?
        }
        None => ieve_agent::mod_iin::ModIinConfig::default(),
    };
    if let Some(m) = a.matcher {
        config.matcher = matcher_for(m, &config.matcher);
    }
    apply_engine(a, &mut config.matcher);
    config
        .validate()
        .map_err(|m| anyhow::anyhow!("mod-iin config (after flags): {m}"))?;
    Ok(AgentSpec::ModIin { config })
}

#[derive(Args)]
struct RenderArgs {
    /// A `.glb` (with its `.annotation.json` beside it), an `.annotation.json`, or an HM3D
    /// `.semantic.glb`.
    #[arg(long)]
    scene: PathBuf,
    /// Camera position X,Y,Z in metres (default: a standing pose inside the house).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    position: Option<Vec3>,
    /// Yaw in degrees, 0 looks along −z, positive turns left (default: the standing pose's,
    /// else 0).
    #[arg(long, value_parser = parse_finite_deg, allow_hyphen_values = true)]
    yaw: Option<f32>,
    /// Pitch in degrees (positive looks up).
    #[arg(long, default_value_t = 0.0, value_parser = parse_finite_deg, allow_hyphen_values = true)]
    pitch: f32,
    /// Image width, pixels (the agent camera's).
    #[arg(long, default_value_t = 480)]
    width: u32,
    /// Image height, pixels (the agent camera's).
    #[arg(long, default_value_t = 640)]
    height: u32,
    /// Horizontal field of view, degrees (the agent camera's).
    #[arg(long, default_value_t = 42.0)]
    hfov: f32,
    /// Near end of the depth range, metres.
    #[arg(long, default_value_t = 0.5)]
    depth_min: f32,
    /// Far end of the depth range, metres.
    #[arg(long, default_value_t = 5.0)]
    depth_max: f32,
    /// Output folder for rgb.png, depth.png, depth.npy (metres), instance.png and semantic.png.
    #[arg(long)]
    out: PathBuf,
}

#[derive(Args)]
struct PerfRenderArgs {
    /// The scene rendered (a `.glb` with its annotation beside it).
    #[arg(long, default_value = "scenes/smoke/smoke-000.glb")]
    scene: PathBuf,
    /// Also write the figures as JSON to this file (default: print only).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Repetitions whose median is reported.
    #[arg(long, default_value_t = 5)]
    repeats: usize,
}

#[derive(Args)]
struct PerfSimArgs {
    /// Episodes whose first episode is stepped (a split folder or its `.json.gz`).
    #[arg(long, default_value = "scenes/smoke/episodes/smoke")]
    episodes: PathBuf,
    /// Environment steps per measurement (one thread, then one per core).
    #[arg(long, default_value_t = 500)]
    steps: u32,
    /// Also write the figures as JSON to this file (default: print only).
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(Subcommand)]
enum PerfCommand {
    /// Frames per second of the renderer on a scene.
    #[command(after_help = "Example:\n  ieve perf render --repeats 3 --out runs/render.json")]
    Render(PerfRenderArgs),
    /// Environment steps per second (physics + RGB, depth and ids every step).
    #[command(after_help = "Example:\n  ieve perf sim --steps 200 --out runs/sim.json")]
    Sim(PerfSimArgs),
    /// Milliseconds per extraction and per match, both matchers, at the agent's settings.
    #[command(after_help = "Example:\n  ieve perf match --matcher xfeat-lighterglue --repeats 3")]
    Match(matching::PerfMatchArgs),
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Run a suite of agent variants over the same episodes: `<out>/<variant>/episodes.jsonl`
    /// (resumable), `<out>/report.md` with the paper's numbers beside ours.
    #[command(
        after_help = "Examples:\n  ieve bench run --suite smoke --out runs/smoke\n  ieve \
                            bench run --suite table1 --shard 0/4 --out runs/table1-0"
    )]
    Run(bench_cmd::BenchRunArgs),
    /// Merge the folders of `bench run --shard I/N` (all N) into one run folder and report.
    #[command(
        after_help = "Example:\n  ieve bench merge --out runs/table1 runs/table1-0 \
                            runs/table1-1 runs/table1-2 runs/table1-3"
    )]
    Merge {
        /// The merged run folder (records and report.md).
        #[arg(long)]
        out: PathBuf,
        /// The shards' run folders, all N of one plan.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
    },
    /// Rewrite a run folder's report.md, results.json and plots from its plan.json and records.
    #[command(after_help = "Example:\n  ieve bench report --out runs/smoke")]
    Report {
        /// The run folder (plan.json, <variant>/episodes.jsonl); its report is rewritten.
        #[arg(long)]
        out: PathBuf,
    },
}

fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let parts: Vec<f32> = s
        .split(',')
        .map(|p| {
            p.trim()
                .parse::<f32>()
                .map_err(|_| format!("{p:?} is not a number"))
        })
        .collect::<Result<_, _>>()?;
    match parts.as_slice() {
        [x, y, z] if parts.iter().all(|v| v.is_finite()) => Ok(Vec3::new(*x, *y, *z)),
        _ => Err(format!("expected X,Y,Z (three finite numbers), got {s:?}")),
    }
}

/// An angle in degrees, finite (`NaN` would render an all-black frame).
fn parse_finite_deg(s: &str) -> Result<f32, String> {
    match s.trim().parse::<f32>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => Err(format!("expected a finite number of degrees, got {s:?}")),
    }
}

/// Collects log records on stderr, filtered by `RUST_LOG` (default: `warn`): `tracing`'s (ort,
/// the renderer's adapter line) and, through the bridge, the `log` crate's (wgpu).
fn init_logging() {
    use std::io::IsTerminal;
    use tracing_subscriber::EnvFilter;
    use tracing_subscriber::filter::LevelFilter;
    let filter = EnvFilter::builder()
        .with_default_directive(LevelFilter::WARN.into())
        .from_env_lossy();
    // A second subscriber (none here) would be the only way this fails: keep the first.
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(progress::LogWriter)
        .with_ansi(std::io::stderr().is_terminal())
        .try_init();
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    init_logging();
    match run(cli) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Scenes {
            command: ScenesCommand::Generate { split, out, limit },
        } => generate(split.into(), out, limit),
        Command::Scenes {
            command:
                ScenesCommand::Sheet {
                    scene,
                    episodes,
                    views,
                    out,
                },
        } => {
            if views == 0 {
                bail!("--views: 0; a sheet shows at least one goal image per instance");
            }
            let rows = sheet::sheet(&sheet::SheetRequest {
                scene,
                episodes,
                views,
                out: out.clone(),
            })?;
            outln!("{rows} instances -> {}", out.display());
            Ok(())
        }
        Command::Render(args) => render(args),
        Command::Reid { command } => reid::run(command),
        Command::Seg { command } => seg::run(command),
        Command::Match(args) => matching::run_match(args),
        Command::Perf {
            command: PerfCommand::Match(args),
        } => matching::perf_match(args),
        Command::Episodes {
            command:
                EpisodesCommand::Generate {
                    split,
                    scenes,
                    per_scene,
                    limit,
                    out,
                },
        } => episodes::generate(split.into(), scenes, per_scene, limit, out),
        Command::Episodes {
            command:
                EpisodesCommand::Check {
                    episodes,
                    scenes,
                    out,
                },
        } => check_episodes::run(&episodes, scenes.as_deref(), out.as_ref()),
        Command::Run(a) => {
            let agent = agent_choice(&a)?;
            let outputs = ieve_bench::runner::Outputs {
                traces: matches!(agent, AgentSpec::Ieve { .. }),
                viz: a.viz,
                frames: a.frames,
            };
            let mut env = ieve_sim::env::EnvSpec::default();
            if let Some(c) = a.camera {
                env.camera = ieve_sim::render::CameraPreset::from(c).spec();
            }
            if let Some(b) = a.embodiment {
                env.embodiment = ieve_sim::physics::EmbodimentPreset::from(b).spec();
            }
            bench_cmd::run_single(
                agent, env, a.episodes, a.scenes, a.limit, a.threads, a.out, outputs,
            )
        }
        Command::Perf {
            command: PerfCommand::Render(a),
        } => perf_render(&a.scene, a.out.as_deref(), a.repeats),
        Command::Perf {
            command: PerfCommand::Sim(a),
        } => perf_sim(&a.episodes, a.steps, a.out.as_deref()),
        Command::Bench {
            command: BenchCommand::Run(a),
        } => bench_cmd::run(a),
        Command::Bench {
            command: BenchCommand::Merge { out, shards },
        } => bench_cmd::merge(out, &shards),
        Command::Bench {
            command: BenchCommand::Report { out },
        } => bench_cmd::report(out),
    }
}

fn generate(split: Split, out: Option<PathBuf>, limit: Option<u32>) -> Result<()> {
    let dir = out.unwrap_or_else(|| PathBuf::from("scenes").join(split.name()));
    let count = limit
        .unwrap_or(split.house_count())
        .min(split.house_count());
    let spec = split.spec();
    let started = Instant::now();
    let display = progress::Progress::new(
        progress::Spec::plain(format!("scenes generate {}", split.name()), "houses"),
        count as u64,
        true,
    );
    for i in 0..count {
        let name = split.house_name(i);
        let house_started = Instant::now();
        let w = ieve_scenes::splits::write_house(&dir, &name, split.seed(i), &spec)
            .with_context(|| format!("house {name}"))?;
        let seconds = house_started.elapsed().as_secs_f64();
        display.suspend(|| -> Result<()> {
            outln!(
                "{}: seed {}, {} rooms, {} instances, {} triangles, {:.2} MB, {seconds:.1} s -> {}",
                w.name,
                w.seed,
                w.rooms,
                w.instances,
                w.triangles,
                w.glb_bytes as f64 / 1e6,
                w.glb.display()
            );
            Ok(())
        })?;
        display.inc(false, false);
    }
    display.finish();
    outln!(
        "{count} houses of split {} in {:.1} s -> {}",
        split.name(),
        started.elapsed().as_secs_f64(),
        dir.display()
    );
    Ok(())
}

fn render(a: RenderArgs) -> Result<()> {
    let scene = ieve_scenes::load_scene(&a.scene)?;
    let camera = CameraSpec {
        width_px: a.width,
        height_px: a.height,
        hfov_deg: a.hfov,
        depth_min_m: a.depth_min,
        depth_max_m: a.depth_max,
    };
    camera.validate()?;
    // The default view is searched for only when no position is given.
    let (position, yaw_rad) = match a.position {
        Some(p) => (p, a.yaw.unwrap_or(0.0).to_radians()),
        None => match scene.annotation.default_view() {
            Some((p, yaw)) => (
                Vec3::new(p.x, STRETCH_CAMERA_HEIGHT_M, p.y),
                a.yaw.map(f32::to_radians).unwrap_or(yaw),
            ),
            None => {
                let b = scene.bounds();
                let c = b.center();
                (
                    Vec3::new(c.x, b.min.y + STRETCH_CAMERA_HEIGHT_M, c.z),
                    a.yaw.unwrap_or(0.0).to_radians(),
                )
            }
        },
    };
    let mut renderer = Renderer::new(&RendererOptions::default())?;
    let gpu = renderer.upload(&scene)?;
    let pose = camera_pose(position, yaw_rad, a.pitch.to_radians());
    let started = Instant::now();
    let frame = renderer.render(&gpu, &camera, pose, true)?;
    let ms = started.elapsed().as_secs_f64() * 1e3;
    images::write_frame(&a.out, &frame, &camera, &scene.annotation.category_table())?;
    let visible: std::collections::BTreeSet<u32> =
        frame.instance.iter().copied().filter(|&i| i != 0).collect();
    let names: Vec<&str> = visible
        .iter()
        .filter_map(|id| scene.annotation.instance(*id).map(|i| i.name.as_str()))
        .collect();
    let summary = serde_json::json!({
        "scene": scene.name,
        "adapter": renderer.adapter_summary(),
        "position": position.to_array(),
        "yaw_deg": yaw_rad.to_degrees(),
        "pitch_deg": a.pitch,
        "size": [a.width, a.height],
        "hfov_deg": a.hfov,
        "triangles": scene.triangle_count(),
        "drawn_triangles": frame.drawn_triangles,
        "render_ms": ms,
        "visible_instances": names,
        "out": a.out,
    });
    outln!("{}", serde_json::to_string_pretty(&summary)?);
    Ok(())
}

fn perf_render(scene_path: &Path, out: Option<&Path>, repeats: usize) -> Result<()> {
    if repeats == 0 {
        bail!("--repeats must be at least 1");
    }
    let scene = ieve_scenes::load_scene(scene_path)?;
    let options = BenchOptions {
        repeats,
        ..BenchOptions::default()
    };
    let poses = perf_render_poses(&scene);
    let report = ieve_sim::render::bench(&scene, &poses, &options)?;
    let a = &report.adapter;
    outln!(
        "scene: {} ({} triangles, {} poses)",
        report.scene,
        report.total_triangles,
        report.poses
    );
    outln!(
        "adapter: {} ({}, {}, {})",
        a.name,
        a.backend,
        a.device_type,
        a.driver_info
    );
    outln!(
        "drawn triangles per agent frame: mean {:.0}, max {}",
        report.agent_drawn_triangles_mean,
        report.agent_drawn_triangles_max
    );
    outln!(
        "agent camera (per process): {:.1} fps",
        report.agent_rgbd_fps_process
    );
    outln!(
        "agent camera (per machine): {:.1} fps",
        report.agent_rgbd_fps_machine
    );
    outln!(
        "depth+ids (per process): {:.1} fps",
        report.agent_depth_fps_process
    );
    outln!(
        "depth+ids (per machine): {:.1} fps",
        report.agent_depth_fps_machine
    );
    outln!(
        "goal camera (per process): {:.1} fps",
        report.goal_rgbd_fps_process
    );
    if let Some(out) = out {
        let json = serde_json::to_vec_pretty(&report)?;
        ieve_io::write_atomic(out, &json)?;
    }
    Ok(())
}

fn perf_sim(episodes: &Path, steps: u32, out: Option<&Path>) -> Result<()> {
    let dataset = ieve_sim::episode::EpisodeDataset::read(episodes)?;
    let (episode, goal) = dataset
        .episodes
        .first()
        .and_then(|e| dataset.goal(e).map(|g| (e, g)))
        .with_context(|| format!("{}: no episode with its goal", episodes.display()))?;
    let spec = ieve_sim::env::EnvSpec::default();
    let world = std::sync::Arc::new(ieve_sim::env::World::new(
        ieve_scenes::load_scene(Path::new(&episode.scene_id))?,
        &spec,
    )?);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut figures = Vec::new();
    let runs = [(1, false), (cores, false), (cores, true)];
    for (threads, lockstep) in runs.into_iter().take(if cores > 1 { 3 } else { 1 }) {
        let b = ieve_sim::env::bench_steps(&world, &spec, episode, goal, threads, steps, lockstep)?;
        let label = match (threads, lockstep) {
            (1, _) => "1 env".to_string(),
            (_, false) => format!("{threads} envs (one per core)"),
            (_, true) => format!("{threads} envs in lockstep (as a vector env steps)"),
        };
        outln!("sim steps, {label}: {:.1} steps/s", b.steps_per_s);
        figures.push(b);
    }
    if let Some(out) = out {
        ieve_io::write_atomic(out, &serde_json::to_vec_pretty(&figures)?)?;
    }
    Ok(())
}

/// Camera poses for the render benchmark: in every room, its standing spot at the camera
/// height, turned through eight headings (the centre of the scene when it has no rooms).
fn perf_render_poses(scene: &ieve_scenes::Scene) -> Vec<glam::Mat4> {
    let a = &scene.annotation;
    let spots: Vec<Vec3> = if a.rooms.is_empty() {
        let b = scene.bounds();
        vec![Vec3::new(
            b.center().x,
            b.min.y + STRETCH_CAMERA_HEIGHT_M,
            b.center().z,
        )]
    } else {
        a.rooms
            .iter()
            .map(|r| {
                let (p, _) = a.standing_spot(r);
                Vec3::new(p.x, r.floor_y_m + STRETCH_CAMERA_HEIGHT_M, p.y)
            })
            .collect()
    };
    spots
        .iter()
        .flat_map(|&p| {
            (0..8).map(move |k| camera_pose(p, k as f32 * std::f32::consts::FRAC_PI_4, 0.0))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use clap::{CommandFactory, Parser};

    use super::Cli;

    /// The commands that run (no subcommands of their own), with their names from the root.
    fn leaves(cmd: &clap::Command, path: &str, out: &mut Vec<(String, clap::Command)>) {
        let path = format!("{path} {}", cmd.get_name()).trim().to_string();
        let subs: Vec<_> = cmd
            .get_subcommands()
            .filter(|s| s.get_name() != "help")
            .collect();
        for s in &subs {
            leaves(s, &path, out);
        }
        if subs.is_empty() {
            out.push((path, cmd.clone()));
        }
    }

    fn all_leaves() -> Vec<(String, clap::Command)> {
        let mut cmd = Cli::command();
        cmd.build();
        let mut out = Vec::new();
        leaves(&cmd, "", &mut out);
        out
    }

    #[test]
    fn the_command_line_is_well_formed() {
        Cli::command().debug_assert();
    }

    #[test]
    fn every_argument_of_every_subcommand_has_a_help_line() {
        let leaves = all_leaves();
        assert!(leaves.len() >= 14, "{} commands", leaves.len());
        let mut missing = Vec::new();
        for (path, cmd) in &leaves {
            for arg in cmd.get_arguments() {
                let help = arg
                    .get_help()
                    .or(arg.get_long_help())
                    .map(|h| h.to_string())
                    .unwrap_or_default();
                if help.trim().is_empty() {
                    missing.push(format!("{path} {}", arg.get_id()));
                }
            }
        }
        assert!(missing.is_empty(), "arguments without help: {missing:?}");
    }

    #[test]
    fn every_subcommand_has_a_usage_example_that_parses() {
        for (path, cmd) in all_leaves() {
            let after = cmd
                .get_after_help()
                .map(|h| h.to_string())
                .unwrap_or_default();
            let examples: Vec<&str> = after
                .lines()
                .map(str::trim)
                .filter(|l| l.starts_with(&format!("{path} ")))
                .collect();
            assert!(!examples.is_empty(), "`{path}` has no example: {after:?}");
            for e in examples {
                let parsed = Cli::try_parse_from(e.split_whitespace());
                assert!(parsed.is_ok(), "`{e}`: {:?}", parsed.err());
            }
        }
    }

    #[test]
    fn performance_tests_run_under_perf_only() {
        for what in ["render", "sim", "match"] {
            assert!(
                Cli::try_parse_from(["ieve", "perf", what]).is_ok(),
                "ieve perf {what}"
            );
            assert!(
                Cli::try_parse_from(["ieve", "bench", what]).is_err(),
                "ieve bench {what} is not a command"
            );
        }
    }

    #[test]
    fn closed_sets_list_their_values() {
        let leaves = all_leaves();
        for (path, id, values) in [
            ("ieve run", "agent", "shortest-path random ieve mod-iin"),
            (
                "ieve run",
                "perception",
                "oracle gt-semantic noisy-semantic onnx",
            ),
            ("ieve run", "switch", "eve ee"),
            ("ieve run", "explore", "frontier random rl"),
            ("ieve run", "matcher", "disk-lightglue xfeat-lighterglue"),
            ("ieve scenes generate", "split", "smoke train val test"),
            ("ieve episodes generate", "split", "smoke train val test"),
            ("ieve reid generate", "split", "smoke train val test"),
            (
                "ieve reid evaluate",
                "matcher",
                "disk-lightglue xfeat-lighterglue",
            ),
            ("ieve reid calibrate", "omega", "whole in-mask box"),
            ("ieve reid compare", "omega", "whole in-mask box"),
            ("ieve match", "matcher", "disk-lightglue xfeat-lighterglue"),
            (
                "ieve perf match",
                "matcher",
                "disk-lightglue xfeat-lighterglue",
            ),
            (
                "ieve perf match",
                "runtime",
                "onnxruntime onnxruntime-cuda openvino",
            ),
            ("ieve perf match", "precision", "f32 bf16"),
            (
                "ieve match",
                "runtime",
                "onnxruntime onnxruntime-cuda openvino",
            ),
            ("ieve reid evaluate", "precision", "f32 bf16"),
            (
                "ieve run",
                "matcher_runtime",
                "onnxruntime onnxruntime-cuda openvino",
            ),
            ("ieve run", "matcher_precision", "f32 bf16"),
        ] {
            let cmd = leaves
                .iter()
                .find(|(p, _)| p == path)
                .map(|(_, c)| c)
                .unwrap_or_else(|| panic!("no command {path}"));
            let arg = cmd
                .get_arguments()
                .find(|a| a.get_id() == id)
                .unwrap_or_else(|| panic!("{path}: no --{id}"));
            let listed: Vec<String> = arg
                .get_possible_values()
                .iter()
                .map(|v| v.get_name().to_string())
                .collect();
            assert_eq!(listed.join(" "), values, "{path} --{id}");
        }
    }

    #[test]
    fn run_accepts_mod_iin_with_its_config_and_matcher_but_not_ieve_flags() {
        let parse = |extra: &[&str]| {
            let mut args = vec![
                "ieve",
                "run",
                "--agent",
                "mod-iin",
                "--episodes",
                "e",
                "--out",
                "o",
            ];
            args.extend_from_slice(extra);
            match Cli::try_parse_from(args).map(|c| c.command) {
                Ok(super::Command::Run(a)) => super::agent_choice(&a),
                Ok(_) => panic!("not a run"),
                Err(e) => panic!("{e}"),
            }
        };
        match parse(&["--matcher", "xfeat-lighterglue"]) {
            Ok(ieve_bench::agents::AgentSpec::ModIin { config: c }) => {
                assert_eq!(
                    c.matcher.kind,
                    ieve_agent::matching::MatcherKind::XfeatLighterglue
                )
            }
            other => panic!("{other:?}"),
        }
        assert!(parse(&["--switch", "ee"]).is_err());
        assert!(parse(&["--viz"]).is_err());
    }
}
