//! `ieve seg evaluate`: the `onnx` perception's segmenter on a segmentation dataset (the work is
//! in `ieve_bench::segmentation`; this turns flags into a request and writes the results).

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, Result, bail};
use clap::Subcommand;
use ieve_agent::onnx::models_dir;
use ieve_agent::segmenter::{OnnxSegSpec, SegOutputs, Segmenter};
use ieve_agent::{IeveConfig, PerceptionKind};
use ieve_bench::segmentation;

#[derive(Subcommand)]
pub enum SegCommand {
    /// Mask AP per goal category, time per frame and goal-image classification of an agent
    /// config's `onnx` segmenter on a dataset of `python/train/seg_data.py`.
    #[command(
        after_help = "Example:\n  ieve seg evaluate --data runs/seg/val --config \
                      runs/train/segmenter/agent.json --out runs/train/segmenter/eval-val"
    )]
    Evaluate {
        /// The dataset folder (index.jsonl, frames/, goals.jsonl).
        #[arg(long)]
        data: PathBuf,
        /// An IEVE agent config with `"perception": "onnx"` and its `onnx` section.
        #[arg(long)]
        config: PathBuf,
        /// Only the first N frames.
        #[arg(long)]
        limit: Option<usize>,
        /// Ground-truth instances under this many pixels are ignored (default: the semantic
        /// outputs' min_area_px, else 100).
        #[arg(long)]
        min_area_px: Option<u32>,
        /// Output folder: results.json, report.md, and noise.json (`noisy-semantic`'s error
        /// model fitted to the segmenter's errors: an agent config's `noise` field) where the
        /// dataset has instance depths.
        #[arg(long)]
        out: PathBuf,
    },
}

pub fn run(command: SegCommand) -> Result<()> {
    let SegCommand::Evaluate {
        data,
        config,
        limit,
        min_area_px,
        out,
    } = command;
    let cfg = IeveConfig::read(&config)?;
    if cfg.perception != PerceptionKind::Onnx {
        bail!(
            "{}: field perception is {:?}; ieve seg evaluate measures the onnx backend's model",
            config.display(),
            cfg.perception.name()
        );
    }
    let spec: OnnxSegSpec = *cfg
        .onnx
        .clone()
        .with_context(|| format!("{}: field onnx: missing", config.display()))?;
    let dir = models_dir(cfg.matcher.models_dir.as_deref());
    let segmenter = Arc::new(Segmenter::load(&spec, &dir)?);
    let ranked = Segmenter::load(
        &OnnxSegSpec {
            score_threshold: spec.score_threshold.min(0.05),
            ..spec.clone()
        },
        &dir,
    )?;
    let min_area_px = min_area_px.unwrap_or(match spec.outputs {
        SegOutputs::Semantic { min_area_px, .. } => min_area_px,
        SegOutputs::Instances { .. } => 100,
    });
    let mut result = segmentation::evaluate(
        &data,
        segmenter,
        &ranked,
        spec.score_threshold,
        min_area_px,
        limit,
        &cfg.classify,
    )?;
    result.model = spec.model.display().to_string();
    std::fs::create_dir_all(&out).with_context(|| format!("{}", out.display()))?;
    ieve_io::json::write_pretty(&out.join("results.json"), &result)?;
    if let Some(fit) = &result.noise_fit {
        ieve_io::json::write_pretty(&out.join("noise.json"), &fit.spec)?;
    }
    let md = segmentation::report_md(&result);
    ieve_io::write_atomic(&out.join("report.md"), md.as_bytes())?;
    println!("{md}");
    Ok(())
}
