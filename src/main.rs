//! `ieve`: the command line over the ieve crates. Parse → build a validated plan → run → exit
//! code; all the work lives in the library crates.

mod bench;
mod check_episodes;
mod episodes;
mod images;
mod matching;
mod reid;

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::{Args, Parser, Subcommand};
use glam::Vec3;
use ieve_scenes::Split;
use ieve_sim::render::{BenchOptions, CameraSpec, Renderer, RendererOptions, camera_pose};

#[derive(Parser)]
#[command(
    name = "ieve",
    version,
    about = "Instance ImageGoal Navigation: simulator, IEVE agent and benchmarks"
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
    Render(RenderArgs),
    /// Generate IIN episodes (Habitat's InstanceImageNav format).
    Episodes {
        #[command(subcommand)]
        command: EpisodesCommand,
    },
    /// Run an agent over episodes: `<out>/episodes.jsonl` (appended, resumable) and
    /// `<out>/summary.json`.
    Run(RunArgs),
    /// Benchmarks that print figures.
    Bench {
        #[command(subcommand)]
        command: BenchCommand,
    },
    /// Match two images with DISK + LightGlue or XFeat + LighterGlue; prints JSON.
    Match(matching::MatchArgs),
    /// The instance re-ID dataset and the fit of the switch thresholds.
    Reid {
        #[command(subcommand)]
        command: reid::ReidCommand,
    },
}

#[derive(Subcommand)]
enum ScenesCommand {
    /// Write a split's houses as `.glb` + `.annotation.json` + `.floorplan.png`.
    Generate {
        #[arg(long)]
        split: Split,
        /// Output folder (default: scenes/<split>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Only the first N houses of the split.
        #[arg(long)]
        limit: Option<u32>,
    },
}

#[derive(Subcommand)]
enum EpisodesCommand {
    /// Sample goals (view points, image goals) and episodes over a split's houses.
    Generate {
        #[arg(long)]
        split: Split,
        /// Folder of the split's houses (default: scenes/<split>).
        #[arg(long)]
        scenes: Option<PathBuf>,
        /// Episodes per house (default: 1,000 over the split; 4 per smoke house).
        #[arg(long)]
        per_scene: Option<usize>,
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
    ShortestPath,
    Random,
    Ieve,
}

#[derive(Args)]
struct RunArgs {
    #[arg(long, value_enum)]
    agent: AgentArg,
    /// A split folder or its `<split>.json.gz`.
    #[arg(long)]
    episodes: PathBuf,
    /// Folder holding the scenes (default: each episode's scene_id as a path).
    #[arg(long)]
    scenes: Option<PathBuf>,
    #[arg(long)]
    limit: Option<usize>,
    #[arg(long)]
    out: PathBuf,
    /// IEVE: the agent's configuration (JSON, `ieve_agent::IeveConfig`); flags below override it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// IEVE: oracle, gt-semantic, noisy-semantic or onnx (with --seg-model and --class-map).
    #[arg(long)]
    perception: Option<ieve_agent::PerceptionKind>,
    /// IEVE, perception onnx: the instance-segmentation model (ONNX; see
    /// `ieve_agent::segmenter` for its inputs and outputs).
    #[arg(long)]
    seg_model: Option<PathBuf>,
    /// IEVE, perception onnx: the model's labels → goal categories (`ieve-class-map/1` JSON).
    #[arg(long)]
    class_map: Option<PathBuf>,
    /// IEVE: eve or ee.
    #[arg(long)]
    switch: Option<ieve_agent::SwitchKind>,
    /// IEVE: frontier or random.
    #[arg(long)]
    explore: Option<ieve_agent::ExploreKind>,
    /// IEVE: disk-lightglue or xfeat-lighterglue (the matcher's defaults for that kind).
    #[arg(long)]
    matcher: Option<ieve_agent::matching::MatcherKind>,
    /// IEVE: the switch thresholds file (`ieve reid calibrate`'s output).
    #[arg(long)]
    thresholds: Option<PathBuf>,
    /// IEVE: also write a top-down map picture per episode (`<out>/viz/`).
    #[arg(long)]
    viz: bool,
    /// Also write every step's colour frame, `<out>/frames/<scene>__<episode>/<step>.png`.
    #[arg(long)]
    frames: bool,
}

/// The agent a `run` names, with its validated configuration.
fn agent_choice(a: &RunArgs) -> Result<episodes::AgentChoice> {
    use ieve_sim::baselines::BaselineKind;
    let ieve_only = a.config.is_some()
        || a.perception.is_some()
        || a.seg_model.is_some()
        || a.class_map.is_some()
        || a.switch.is_some()
        || a.explore.is_some()
        || a.matcher.is_some()
        || a.thresholds.is_some()
        || a.viz;
    let baseline = match a.agent {
        AgentArg::ShortestPath => Some(BaselineKind::ShortestPath),
        AgentArg::Random => Some(BaselineKind::Random),
        AgentArg::Ieve => None,
    };
    if let Some(kind) = baseline {
        if ieve_only {
            bail!(
                "--config, --perception, --seg-model, --class-map, --switch, --explore, --matcher, --thresholds and --viz apply to --agent ieve only"
            );
        }
        return Ok(episodes::AgentChoice::Baseline(kind));
    }
    let mut config = match &a.config {
        Some(p) => ieve_agent::IeveConfig::read(p)?,
        None => ieve_agent::IeveConfig::default(),
    };
    if let Some(p) = a.perception {
        config.perception = p;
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
        config.switch = s;
    }
    if let Some(e) = a.explore {
        config.explore = e;
    }
    if let Some(m) = a.matcher {
        config.matcher = ieve_agent::matching::MatcherSpec {
            models_dir: config.matcher.models_dir.clone(),
            ..ieve_agent::matching::MatcherSpec::for_kind(m)
        };
    }
    if let Some(t) = &a.thresholds {
        config.thresholds = ieve_agent::thresholds::SwitchThresholds::read(t)?;
    }
    config.validate("ieve config (after flags)")?;
    Ok(episodes::AgentChoice::Ieve(Box::new(config)))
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
    /// Yaw in degrees (0 looks along −z; positive turns left).
    #[arg(long, allow_hyphen_values = true)]
    yaw: Option<f32>,
    /// Pitch in degrees (positive looks up).
    #[arg(long, default_value_t = 0.0, allow_hyphen_values = true)]
    pitch: f32,
    #[arg(long, default_value_t = 480)]
    width: u32,
    #[arg(long, default_value_t = 640)]
    height: u32,
    #[arg(long, default_value_t = 42.0)]
    hfov: f32,
    /// Depth clipping range, metres.
    #[arg(long, default_value_t = 0.5)]
    depth_min: f32,
    #[arg(long, default_value_t = 5.0)]
    depth_max: f32,
    #[arg(long)]
    out: PathBuf,
}

#[derive(Subcommand)]
enum BenchCommand {
    /// Frames per second of the renderer on a scene.
    Render {
        #[arg(long, default_value = "scenes/smoke/smoke-000.glb")]
        scene: PathBuf,
        /// Also write the figures as JSON to this file.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Repetitions whose median is reported.
        #[arg(long, default_value_t = 5)]
        repeats: usize,
    },
    /// Environment steps per second (physics + RGB, depth and ids every step).
    Sim {
        /// Episodes whose first episode is stepped.
        #[arg(long, default_value = "scenes/smoke/episodes/smoke")]
        episodes: PathBuf,
        #[arg(long, default_value_t = 500)]
        steps: u32,
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Milliseconds per extraction and per match, both matchers, at the agent's settings.
    Match(matching::BenchMatchArgs),
    /// Run a suite of agent variants over the same episodes: `<out>/<variant>/episodes.jsonl`
    /// (resumable), `<out>/report.md` with the paper's numbers beside ours.
    Run {
        /// smoke, table1, table2, or a suite FILE.json.
        #[arg(long)]
        suite: bench::suite::SuiteRef,
        /// A split folder or its `<split>.json.gz` (default: the suite's).
        #[arg(long)]
        episodes: Option<PathBuf>,
        /// Folder holding the scenes (default: each episode's scene_id as a path).
        #[arg(long)]
        scenes: Option<PathBuf>,
        /// Run N episodes, evenly spaced through the (scene_id, episode_id) order.
        #[arg(long)]
        limit: Option<usize>,
        /// Run shard I of N (0-based): the episodes at positions ≡ I mod N.
        #[arg(long, default_value = "0/1")]
        shard: bench::shard::Shard,
        /// Worker threads (default: one per core).
        #[arg(long)]
        threads: Option<usize>,
        #[arg(long)]
        out: PathBuf,
    },
    /// Merge the folders of `bench run --shard I/N` (all N) into one run folder and report.
    Merge {
        #[arg(long)]
        out: PathBuf,
        #[arg(required = true)]
        shards: Vec<PathBuf>,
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

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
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
        } => generate(split, out, limit),
        Command::Render(args) => render(args),
        Command::Reid { command } => reid::run(command),
        Command::Match(args) => matching::run_match(args),
        Command::Bench {
            command: BenchCommand::Match(args),
        } => matching::bench_match(args),
        Command::Episodes {
            command:
                EpisodesCommand::Generate {
                    split,
                    scenes,
                    per_scene,
                    out,
                },
        } => episodes::generate(split, scenes, per_scene, out),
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
            let opts = episodes::RunOptions {
                scenes: a.scenes.clone(),
                limit: a.limit,
                viz: a.viz,
                frames: a.frames,
                progress: true,
            };
            episodes::run(&agent, &a.episodes, &a.out, &opts)
        }
        Command::Bench {
            command:
                BenchCommand::Render {
                    scene,
                    out,
                    repeats,
                },
        } => bench_render(&scene, out.as_deref(), repeats),
        Command::Bench {
            command:
                BenchCommand::Sim {
                    episodes,
                    steps,
                    out,
                },
        } => bench_sim(&episodes, steps, out.as_deref()),
        Command::Bench {
            command:
                BenchCommand::Run {
                    suite,
                    episodes,
                    scenes,
                    limit,
                    shard,
                    threads,
                    out,
                },
        } => bench::cli::run(&suite, episodes, scenes, limit, shard, threads, out),
        Command::Bench {
            command: BenchCommand::Merge { out, shards },
        } => bench::cli::merge(out, &shards),
    }
}

fn generate(split: Split, out: Option<PathBuf>, limit: Option<u32>) -> Result<()> {
    let dir = out.unwrap_or_else(|| PathBuf::from("scenes").join(split.name()));
    let count = limit
        .unwrap_or(split.house_count())
        .min(split.house_count());
    let spec = split.spec();
    let started = Instant::now();
    for i in 0..count {
        let name = split.house_name(i);
        let w = ieve_scenes::splits::write_house(&dir, &name, split.seed(i), &spec)
            .with_context(|| format!("house {name}"))?;
        println!(
            "{}: seed {}, {} rooms, {} instances, {} triangles, {:.2} MB -> {}",
            w.name,
            w.seed,
            w.rooms,
            w.instances,
            w.triangles,
            w.glb_bytes as f64 / 1e6,
            w.glb.display()
        );
    }
    println!(
        "{count} houses of split {} in {:.1} s -> {}",
        split.name(),
        started.elapsed().as_secs_f64(),
        dir.display()
    );
    Ok(())
}

/// Camera height of the Stretch head camera above the floor, metres.
const CAMERA_HEIGHT_M: f32 = 1.31;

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
    let (position, yaw_rad) = match (a.position, scene.annotation.default_view()) {
        (Some(p), _) => (p, a.yaw.unwrap_or(0.0).to_radians()),
        (None, Some((p, yaw))) => (
            Vec3::new(p.x, CAMERA_HEIGHT_M, p.y),
            a.yaw.map(f32::to_radians).unwrap_or(yaw),
        ),
        (None, None) => {
            let b = scene.bounds();
            let c = b.center();
            (
                Vec3::new(c.x, b.min.y + CAMERA_HEIGHT_M, c.z),
                a.yaw.unwrap_or(0.0).to_radians(),
            )
        }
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
    println!("{}", serde_json::to_string_pretty(&summary)?);
    Ok(())
}

fn bench_render(scene_path: &Path, out: Option<&Path>, repeats: usize) -> Result<()> {
    if repeats == 0 {
        bail!("--repeats must be at least 1");
    }
    let scene = ieve_scenes::load_scene(scene_path)?;
    let options = BenchOptions {
        repeats,
        ..BenchOptions::default()
    };
    let poses = bench_poses(&scene);
    let report = ieve_sim::render::bench(&scene, &poses, &options)?;
    let a = &report.adapter;
    println!(
        "scene: {} ({} triangles, {} poses)",
        report.scene, report.total_triangles, report.poses
    );
    println!(
        "adapter: {} ({}, {}, {})",
        a.name, a.backend, a.device_type, a.driver_info
    );
    println!(
        "drawn triangles per agent frame: mean {:.0}, max {}",
        report.agent_drawn_triangles_mean, report.agent_drawn_triangles_max
    );
    println!(
        "agent camera (per process): {:.1} fps",
        report.agent_rgbd_fps_process
    );
    println!(
        "agent camera (per machine): {:.1} fps",
        report.agent_rgbd_fps_machine
    );
    println!(
        "depth+ids (per process): {:.1} fps",
        report.agent_depth_fps_process
    );
    println!(
        "depth+ids (per machine): {:.1} fps",
        report.agent_depth_fps_machine
    );
    println!(
        "goal camera (per process): {:.1} fps",
        report.goal_rgbd_fps_process
    );
    if let Some(out) = out {
        let json = serde_json::to_vec_pretty(&report)?;
        write_atomic(out, &json)?;
    }
    Ok(())
}

fn bench_sim(episodes: &Path, steps: u32, out: Option<&Path>) -> Result<()> {
    let dataset = ieve_sim::episode::EpisodeDataset::read(episodes)?;
    let (episode, goal) = dataset
        .episodes
        .first()
        .and_then(|e| dataset.goal(e).map(|g| (e, g)))
        .with_context(|| format!("{}: no episode with its goal", episodes.display()))?;
    let spec = ieve_sim::env::EnvSpec::default();
    let world = ieve_sim::env::World::new(
        ieve_scenes::load_scene(Path::new(&episode.scene_id))?,
        &spec,
    )?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut figures = Vec::new();
    for threads in [1, cores] {
        let b = ieve_sim::env::bench_steps(&world, &spec, episode, goal, threads, steps)?;
        let label = if threads == 1 {
            "1 env".to_string()
        } else {
            format!("{threads} envs (one per core)")
        };
        println!("sim steps, {label}: {:.1} steps/s", b.steps_per_s);
        figures.push(b);
    }
    if let Some(out) = out {
        write_atomic(out, &serde_json::to_vec_pretty(&figures)?)?;
    }
    Ok(())
}

/// Camera poses for the render benchmark: in every room, its standing spot at the camera
/// height, turned through eight headings (the centre of the scene when it has no rooms).
fn bench_poses(scene: &ieve_scenes::Scene) -> Vec<glam::Mat4> {
    let a = &scene.annotation;
    let spots: Vec<Vec3> = if a.rooms.is_empty() {
        let b = scene.bounds();
        vec![Vec3::new(
            b.center().x,
            b.min.y + CAMERA_HEIGHT_M,
            b.center().z,
        )]
    } else {
        a.rooms
            .iter()
            .map(|r| {
                let (p, _) = a.standing_spot(r);
                Vec3::new(p.x, r.floor_y_m + CAMERA_HEIGHT_M, p.y)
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

/// Writes a file atomically (temporary file, then rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    ieve_scenes::error::write_atomic(path, bytes).map_err(Into::into)
}
