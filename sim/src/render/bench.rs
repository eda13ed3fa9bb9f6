//! Rendering throughput: frames per second per process (one renderer) and per machine (one
//! renderer per core on threads side by side, each with its own device and scene copy).

use std::sync::Barrier;
use std::time::Instant;

use glam::Mat4;
use ieve_scenes::Scene;
use serde::{Deserialize, Serialize};

use super::camera::CameraSpec;
use super::renderer::{AdapterSummary, GpuScene, Renderer};
use super::{Frame, RenderError, RendererOptions};

/// What to measure.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct BenchOptions {
    /// Timed runs over all poses per measurement (the median run is reported); one untimed
    /// warm-up run precedes them.
    pub repeats: usize,
    /// Renderers side by side for the per-machine numbers; 0 = one per core.
    pub threads: usize,
    pub agent: CameraSpec,
    pub goal: CameraSpec,
    pub renderer: RendererOptions,
}

impl Default for BenchOptions {
    fn default() -> Self {
        BenchOptions {
            repeats: 5,
            threads: 0,
            agent: CameraSpec::agent(),
            goal: CameraSpec::goal(90.0),
            renderer: RendererOptions::default(),
        }
    }
}

/// Measured throughput; fps are medians over the repeated runs (per machine: all threads' frames
/// over the wall time of a repetition, all threads started together).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BenchReport {
    pub scene: String,
    pub adapter: AdapterSummary,
    pub poses: usize,
    pub repeats: usize,
    pub threads: usize,
    pub total_triangles: u64,
    /// Triangles submitted per agent frame after culling: mean and max over the poses.
    pub agent_drawn_triangles_mean: f64,
    pub agent_drawn_triangles_max: u64,
    pub goal_drawn_triangles_mean: f64,
    /// Agent camera, RGB + depth + ids read back, one renderer.
    pub agent_rgbd_fps_process: f64,
    /// Same, one renderer per thread side by side: all frames over the wall time.
    pub agent_rgbd_fps_machine: f64,
    /// Agent camera, depth + ids only, one renderer.
    pub agent_depth_fps_process: f64,
    /// Same, one renderer per thread side by side: all frames over the wall time.
    pub agent_depth_fps_machine: f64,
    /// Goal camera (512² by default), RGB + depth + ids, one renderer.
    pub goal_rgbd_fps_process: f64,
}

fn median(mut xs: Vec<f64>) -> f64 {
    if xs.is_empty() {
        return 0.0;
    }
    xs.sort_by(f64::total_cmp);
    let n = xs.len();
    if n % 2 == 1 {
        xs[n / 2]
    } else {
        0.5 * (xs[n / 2 - 1] + xs[n / 2])
    }
}

/// One pass over all poses; returns (frames/s, drawn triangles per pose).
fn run(
    renderer: &mut Renderer,
    scene: &GpuScene,
    camera: &CameraSpec,
    poses: &[Mat4],
    want_rgb: bool,
) -> Result<(f64, Vec<u64>), RenderError> {
    let mut frame = Frame::default();
    let mut drawn = Vec::with_capacity(poses.len());
    let start = Instant::now();
    for pose in poses {
        renderer.render_into(scene, camera, *pose, want_rgb, &mut frame)?;
        drawn.push(frame.drawn_triangles);
    }
    let secs = start.elapsed().as_secs_f64().max(1e-9);
    Ok((poses.len() as f64 / secs, drawn))
}

/// Median frames/s over `repeats` timed runs after one warm-up; also the warm-up's drawn counts.
fn measure(
    renderer: &mut Renderer,
    scene: &GpuScene,
    camera: &CameraSpec,
    poses: &[Mat4],
    want_rgb: bool,
    repeats: usize,
) -> Result<(f64, Vec<u64>), RenderError> {
    let (_, drawn) = run(renderer, scene, camera, poses, want_rgb)?;
    let mut fps = Vec::with_capacity(repeats);
    for _ in 0..repeats {
        fps.push(run(renderer, scene, camera, poses, want_rgb)?.0);
    }
    Ok((median(fps), drawn))
}

/// Per-machine throughput: `threads` renderers side by side, RGB-D then depth-only. Each timed
/// repetition starts all threads together behind a barrier and ends when the last one is done;
/// its figure is all frames rendered over that wall time (so a thread that finishes early never
/// inflates the sum). Returns the medians (rgbd fps, depth fps).
fn measure_machine(
    scene: &Scene,
    poses: &[Mat4],
    options: &BenchOptions,
    threads: usize,
) -> Result<(f64, f64), RenderError> {
    let barrier = Barrier::new(threads);
    let wall_secs: Vec<Result<Vec<f64>, RenderError>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..threads)
            .map(|t| {
                let barrier = &barrier;
                s.spawn(move || {
                    let mut setup = Renderer::new(&options.renderer).and_then(|r| {
                        let g = r.upload(scene)?;
                        Ok((r, g))
                    });
                    // Wall time of each repetition, as seen by thread 0.
                    let mut walls = Vec::new();
                    // Every thread reaches every barrier, even after an error.
                    for want_rgb in [true, false] {
                        for rep in 0..=options.repeats {
                            barrier.wait();
                            let start = Instant::now();
                            if let Ok((r, g)) = &mut setup
                                && let Err(e) = run(r, g, &options.agent, poses, want_rgb)
                            {
                                setup = Err(e);
                            }
                            barrier.wait();
                            // Repetition 0 warms up.
                            if t == 0 && rep > 0 {
                                walls.push(start.elapsed().as_secs_f64().max(1e-9));
                            }
                        }
                    }
                    setup.map(|_| walls)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(RenderError::Bench("a render thread panicked".into())))
            })
            .collect()
    });
    let mut walls = Vec::new();
    for (t, w) in wall_secs.into_iter().enumerate() {
        let w = w?;
        if t == 0 {
            walls = w;
        }
    }
    let frames = (threads * poses.len()) as f64;
    let (rgbd, depth) = walls.split_at(options.repeats);
    let fps = |ws: &[f64]| median(ws.iter().map(|w| frames / w).collect());
    Ok((fps(rgbd), fps(depth)))
}

/// Measures rendering throughput of `scene` over `poses` (world_from_camera of the agent
/// camera; the goal camera uses the same poses). Prints nothing.
pub fn bench(
    scene: &Scene,
    poses: &[Mat4],
    options: &BenchOptions,
) -> Result<BenchReport, RenderError> {
    if poses.is_empty() {
        return Err(RenderError::Bench("no poses to render".into()));
    }
    if options.repeats == 0 {
        return Err(RenderError::Bench("repeats must be at least 1".into()));
    }
    options.agent.validate()?;
    options.goal.validate()?;
    let threads = if options.threads == 0 {
        std::thread::available_parallelism().map_or(1, |n| n.get())
    } else {
        options.threads
    };

    let (agent_rgbd, agent_depth, goal_rgbd, agent_drawn, goal_drawn, adapter, total) = {
        let mut renderer = Renderer::new(&options.renderer)?;
        let gpu = renderer.upload(scene)?;
        let r = options.repeats;
        let (agent_rgbd, agent_drawn) =
            measure(&mut renderer, &gpu, &options.agent, poses, true, r)?;
        let (agent_depth, _) = measure(&mut renderer, &gpu, &options.agent, poses, false, r)?;
        let (goal_rgbd, goal_drawn) = measure(&mut renderer, &gpu, &options.goal, poses, true, r)?;
        (
            agent_rgbd,
            agent_depth,
            goal_rgbd,
            agent_drawn,
            goal_drawn,
            renderer.adapter_summary(),
            gpu.triangle_count(),
        )
    };
    let (agent_rgbd_machine, agent_depth_machine) =
        measure_machine(scene, poses, options, threads)?;

    let mean = |xs: &[u64]| xs.iter().sum::<u64>() as f64 / xs.len().max(1) as f64;
    Ok(BenchReport {
        scene: scene.name.clone(),
        adapter,
        poses: poses.len(),
        repeats: options.repeats,
        threads,
        total_triangles: total,
        agent_drawn_triangles_mean: mean(&agent_drawn),
        agent_drawn_triangles_max: agent_drawn.iter().copied().max().unwrap_or(0),
        goal_drawn_triangles_mean: mean(&goal_drawn),
        agent_rgbd_fps_process: agent_rgbd,
        agent_rgbd_fps_machine: agent_rgbd_machine,
        agent_depth_fps_process: agent_depth,
        agent_depth_fps_machine: agent_depth_machine,
        goal_rgbd_fps_process: goal_rgbd,
    })
}

#[cfg(test)]
mod tests {
    use super::median;

    #[test]
    fn median_of_odd_and_even() {
        assert_eq!(median(vec![3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(vec![4.0, 1.0, 2.0, 3.0]), 2.5);
        assert_eq!(median(vec![]), 0.0);
    }
}
