//! `ieve reid generate | evaluate | calibrate`: the instance re-ID dataset and the fit of
//! f_switch's thresholds (the work is in the `ieve-reid` crate; this turns flags into requests).

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Subcommand;
use ieve_agent::matching::{Matcher, MatcherKind, MatcherSpec};
use ieve_reid::calibrate::CalibrateOptions;
use ieve_reid::{EvaluateOptions, GenerateEvent, GenerateRequest, ReidSpec};
use ieve_scenes::Split;

use crate::progress::{Progress, Spec};
use crate::values::{CameraArg, MatcherArg, OmegaArg, PrecisionArg, RuntimeArg, SplitArg};

#[derive(Subcommand)]
pub enum ReidCommand {
    /// Generate anchors (goal images) with positive and negative agent views per level.
    #[command(
        after_help = "Example:\n  ieve reid generate --split smoke --anchors 6 --out \
                            runs/reid-smoke"
    )]
    Generate {
        /// The split whose houses are used (train and val for a calibration).
        #[arg(long, value_enum)]
        split: SplitArg,
        /// Anchors over all houses, spread round-robin (default: 4 per house).
        #[arg(long)]
        anchors: Option<usize>,
        /// Use the first N houses of the split (default: 12 train, 6 val and test, 3 smoke).
        #[arg(long)]
        houses: Option<u32>,
        /// Folder of the split's houses (default: scenes/<split>).
        #[arg(long)]
        scenes: Option<PathBuf>,
        /// An episode split folder to take goals from (default: <scenes>/episodes/<split> when
        /// it exists, else goals are sampled like `ieve episodes generate` does).
        #[arg(long)]
        episodes: Option<PathBuf>,
        /// Seed of the anchors' and views' sampling (replaces the spec's).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// A spec JSON (ReidSpec) replacing the defaults; --seed still applies (default: the
        /// built-in spec).
        #[arg(long)]
        spec: Option<PathBuf>,
        /// Positives and negatives per level (default: the spec's, 10 each).
        #[arg(long)]
        per_level: Option<usize>,
        /// The agent camera of the views (replaces the spec's; default: the spec's,
        /// iin-challenge).
        #[arg(long, value_enum)]
        camera: Option<CameraArg>,
        /// Approach sequences instead of per-level samples: per anchor, a view every 0.25 m
        /// along a navigable path from 5 m to 0.5 m towards the target and towards up to 3
        /// same-category look-alikes (the spec's `sequences`, default settings unless the spec
        /// gives them).
        #[arg(long)]
        sequences: bool,
        /// Dataset folder (spec.json, anchors/, index.jsonl); a folder of the same settings
        /// is resumed.
        #[arg(long)]
        out: PathBuf,
    },
    /// Match every anchor/view pair: ω per pair into <out>/pairs.jsonl (resumable).
    #[command(
        after_help = "Example:\n  ieve reid evaluate --data runs/reid-smoke --matcher \
                            xfeat-lighterglue --mask"
    )]
    Evaluate {
        /// The dataset folder (`ieve reid generate --out`).
        #[arg(long)]
        data: PathBuf,
        /// The matcher, at its default settings unless the flags below say otherwise.
        #[arg(long, value_enum)]
        matcher: MatcherArg,
        /// Also match with the view's keypoints restricted to the candidate's box (default:
        /// off).
        #[arg(long)]
        mask: bool,
        /// Output folder (default: <data>/eval-<matcher>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Only the first N anchors (default: all of them).
        #[arg(long)]
        limit_anchors: Option<usize>,
        /// Inference threads per call.
        #[arg(long, default_value_t = 1)]
        matcher_threads: usize,
        /// The matcher's inference runtime (default: the matcher's).
        #[arg(long, value_enum)]
        runtime: Option<RuntimeArg>,
        /// The runtime's precision (default: the matcher's; bf16 needs openvino).
        #[arg(long, value_enum)]
        precision: Option<PrecisionArg>,
        /// Most keypoints per image (default: the matcher's).
        #[arg(long)]
        max_keypoints: Option<u32>,
        /// Resize factor of the images before extraction, 1 = native size (default: the
        /// matcher's).
        #[arg(long)]
        input_scale: Option<f32>,
        /// Shrink the views by this integer factor before extraction (2 = Mod-IIN's release
        /// frame, the view its fitted threshold needs; default 1, IEVE's).
        #[arg(long, default_value_t = 1)]
        view_downscale: u32,
    },
    /// Fit the switch thresholds on train, score val; writes thresholds.json and report.md.
    #[command(
        after_help = "Example:\n  ieve reid calibrate --train runs/reid-train/eval-disk-lightglue \
                            --val runs/reid-val/eval-disk-lightglue --out runs/calibration"
    )]
    Calibrate {
        /// Evaluation folder of the train dataset.
        #[arg(long)]
        train: PathBuf,
        /// Evaluation folder of the val dataset.
        #[arg(long)]
        val: PathBuf,
        /// Output folder (thresholds.json, report.md).
        #[arg(long)]
        out: PathBuf,
        /// The ω to fit on.
        #[arg(long, value_enum, default_value = "whole")]
        omega: OmegaArg,
        /// Most false-positive rate allowed at the upper threshold, per level (a share, 0–1).
        #[arg(long, default_value_t = 0.05)]
        fp_target: f32,
        /// Most share of close positives the lower threshold may reject (0–1).
        #[arg(long, default_value_t = 0.05)]
        fn_target: f32,
        /// The lower threshold applies to views closer to the goal than this, metres.
        #[arg(long, default_value_t = 1.0)]
        reject_distance_m: f32,
        /// Fit the upper thresholds on the negatives facing a same-category look-alike only
        /// (the views f_switch judges) instead of on every negative.
        #[arg(long)]
        lookalike_negatives: bool,
        /// Make the upper threshold non-decreasing with distance.
        #[arg(long)]
        monotone: bool,
        /// Evaluation folder of train approach sequences (`ieve reid generate --sequences`):
        /// also fit the upper threshold for whole approaches (thresholds-approach.json) and,
        /// from the pairs' summed confidences, Mod-IIN's threshold (mod-iin-threshold.json).
        #[arg(long, requires = "val_sequences")]
        train_sequences: Option<PathBuf>,
        /// Evaluation folder of val approach sequences, scored with every rule.
        #[arg(long, requires = "train_sequences")]
        val_sequences: Option<PathBuf>,
        /// Most share of train look-alike approaches the approach fit (EE's and Mod-IIN's
        /// too) may end confirmed.
        #[arg(long, default_value_t = 0.05)]
        max_lookalike_approaches: f32,
    },
    /// ω of an evaluation folder by level (positives; negatives facing a look-alike), for the
    /// synthetic-ω experiment (`"omega": {"synthetic": {"distributions": FILE}}` in an IEVE
    /// config).
    #[command(
        after_help = "Example:\n  ieve reid omega --eval runs/reid/val/eval-xfeat-lighterglue \
                            --out runs/reid/val/omega-xfeat-lighterglue.json"
    )]
    Omega {
        /// Evaluation folder (`ieve reid evaluate --out`).
        #[arg(long = "eval")]
        eval: PathBuf,
        /// Which ω.
        #[arg(long, value_enum, default_value = "whole")]
        omega: OmegaArg,
        /// Output file (JSON).
        #[arg(long)]
        out: PathBuf,
    },
    /// Compare matcher settings on the same pairs: AUC of ω per level, and each setting's
    /// difference from the first with a paired bootstrap interval over anchors.
    #[command(
        after_help = "Example:\n  ieve reid compare --eval runs/reid-val/eval-disk-lightglue \
                            --eval runs/reid-val/eval-xfeat-lighterglue --out runs/compare.md"
    )]
    Compare {
        /// Evaluation folders (`ieve reid evaluate --out`), the reference first.
        #[arg(long = "eval", required = true, num_args = 1..)]
        evals: Vec<PathBuf>,
        /// The ω compared.
        #[arg(long, value_enum, default_value = "whole")]
        omega: OmegaArg,
        /// Bootstrap resamples of the anchors.
        #[arg(long, default_value_t = 2000)]
        resamples: usize,
        /// Seed of the bootstrap.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Also write the table (markdown) and the figures (JSON beside it) here (default:
        /// print only).
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

fn default_houses(split: Split) -> u32 {
    match split {
        Split::Smoke => 3,
        Split::Train => 12,
        Split::Val | Split::Test => 6,
    }
}

#[expect(
    clippy::too_many_lines,
    reason = "one match over the `ieve reid` subcommands, each arm parsing its flags and calling the library"
)]
pub fn run(command: ReidCommand) -> Result<()> {
    match command {
        ReidCommand::Generate {
            split,
            anchors,
            houses,
            scenes,
            episodes,
            seed,
            spec,
            per_level,
            camera,
            sequences,
            out,
        } => {
            let split = Split::from(split);
            let scenes_dir = scenes.unwrap_or_else(|| PathBuf::from("scenes").join(split.name()));
            let n_houses = houses
                .unwrap_or_else(|| default_houses(split))
                .min(split.house_count());
            let episodes = episodes.or_else(|| {
                let d = scenes_dir.join("episodes").join(split.name());
                d.join(format!("{}.json.gz", split.name()))
                    .exists()
                    .then_some(d)
            });
            let mut spec = match spec {
                Some(p) => ieve_io::json::read::<ReidSpec>(&p).context("--spec (a ReidSpec)")?,
                None => ReidSpec::default(),
            };
            spec.seed = seed;
            if let Some(c) = camera {
                spec.camera = ieve_sim::render::CameraPreset::from(c).spec();
            }
            if let Some(n) = per_level {
                spec.positives_per_level = n;
                spec.negatives_per_level = n;
            }
            if sequences && spec.sequences.is_none() {
                spec.sequences = Some(ieve_reid::SequenceSpec::default());
            }
            let req = GenerateRequest {
                split,
                scenes_dir,
                houses: ieve_reid::generate::split_houses(split, n_houses),
                anchors: anchors.unwrap_or(4 * n_houses as usize),
                episodes,
                spec,
                out: out.clone(),
            };
            let progress = Progress::new(
                Spec::plain(format!("reid generate {}", split.name()), "anchors"),
                req.anchors as u64,
                true,
            );
            let summary = ieve_reid::generate(&req, &|e| match e {
                GenerateEvent::HouseReady {
                    house,
                    goals,
                    anchors,
                } => progress.println(&format!("{house}: {goals} goals, {anchors} anchors")),
                GenerateEvent::AnchorDone { .. } => progress.inc(false, false),
                GenerateEvent::HouseSkipped { house, reason } => {
                    progress.println(&format!("{house}: skipped: {reason}"))
                }
            });
            progress.finish();
            let summary = summary?;
            outln!("{}", serde_json::to_string_pretty(&summary)?);
            outln!("-> {}", out.display());
            Ok(())
        }
        ReidCommand::Evaluate {
            data,
            matcher,
            mask,
            out,
            limit_anchors,
            matcher_threads,
            runtime,
            precision,
            max_keypoints,
            input_scale,
            view_downscale,
        } => {
            let matcher = MatcherKind::from(matcher);
            let out = out.unwrap_or_else(|| data.join(format!("eval-{}", matcher.name())));
            let defaults = MatcherSpec::for_kind(matcher);
            let spec = MatcherSpec {
                threads: matcher_threads.max(1),
                max_keypoints: max_keypoints.unwrap_or(defaults.max_keypoints),
                input_scale: input_scale.unwrap_or(defaults.input_scale),
                runtime: runtime.map_or(defaults.runtime, Into::into),
                precision: precision.map_or(defaults.precision, Into::into),
                ..defaults
            };
            crate::matching::validate_flags(&spec, &[("threads", "--matcher-threads")])?;
            let m = Matcher::new(&spec).with_context(|| format!("loading matcher {matcher}"))?;
            if !(1..=8).contains(&view_downscale) {
                bail!("--view-downscale {view_downscale}: must be between 1 and 8");
            }
            let options = EvaluateOptions {
                restrict_to_box: mask,
                limit_anchors,
                view_downscale,
                ..EvaluateOptions::default()
            };
            // Made on the first report, which brings the total (pairs left to match).
            let display: OnceLock<Progress> = OnceLock::new();
            let started = Instant::now();
            let info = ieve_reid::evaluate(&data, &out, &m, &options, &|p| {
                display
                    .get_or_init(|| {
                        Progress::since(
                            started,
                            Spec::plain(format!("reid evaluate {matcher}"), "pairs"),
                            p.total as u64,
                            true,
                        )
                    })
                    .update(p.done as u64, 0, 0);
            });
            if let Some(d) = display.get() {
                d.finish();
            }
            let info = info?;
            outln!(
                "{} pairs of {} anchors ({:.1} s, {:.0} ms per pair this run) -> {}",
                info.pairs,
                info.anchors,
                info.seconds,
                info.ms_per_pair,
                out.display()
            );
            Ok(())
        }
        ReidCommand::Calibrate {
            train,
            val,
            out,
            omega,
            fp_target,
            fn_target,
            reject_distance_m,
            lookalike_negatives,
            monotone,
            train_sequences,
            val_sequences,
            max_lookalike_approaches,
        } => {
            for (name, v) in [
                ("--fp-target", fp_target),
                ("--fn-target", fn_target),
                ("--max-lookalike-approaches", max_lookalike_approaches),
            ] {
                if !(0.0..=1.0).contains(&v) {
                    bail!("{name} {v} must lie in [0, 1]");
                }
            }
            let options = CalibrateOptions {
                omega: omega.into(),
                fp_target,
                fn_target,
                reject_distance_m,
                lookalike_negatives,
                monotone,
                max_lookalike_approaches_confirmed: max_lookalike_approaches,
                ..CalibrateOptions::default()
            };
            let sequences = train_sequences.as_deref().zip(val_sequences.as_deref());
            let done = ieve_reid::calibrate(&train, &val, sequences, &out, &options)?;
            print_summary(&done.report, &out)?;
            Ok(())
        }
        ReidCommand::Omega { eval, omega, out } => {
            let set = ieve_reid::calibrate::PairSet::read(&eval)?;
            let d = ieve_reid::calibrate::omega_distributions(&set, omega.into())?;
            ieve_reid::record::write_json(&out, &d)?;
            let n = |v: &[Vec<u32>; 3]| v.iter().map(|x| x.len().to_string()).collect::<Vec<_>>();
            outln!(
                "{}: positives {:?}, look-alike negatives {:?} (easy, medium, hard) -> {}",
                d.source,
                n(&d.positives),
                n(&d.negatives),
                out.display()
            );
            Ok(())
        }
        ReidCommand::Compare {
            evals,
            omega,
            resamples,
            seed,
            out,
        } => {
            let sets = evals
                .iter()
                .map(|d| ieve_reid::calibrate::PairSet::read(d))
                .collect::<Result<Vec<_>, _>>()?;
            let c = ieve_reid::compare(&sets, omega.into(), resamples, seed)?;
            let md = ieve_reid::comparison_markdown(&c);
            print!("{md}");
            if let Some(out) = out {
                ieve_reid::record::write_atomic(&out, md.as_bytes())?;
                ieve_reid::record::write_json(&out.with_extension("json"), &c)?;
                outln!("-> {}", out.display());
            }
            Ok(())
        }
    }
}

fn print_summary(r: &ieve_reid::CalibrationReport, out: &Path) -> Result<()> {
    for (level, t) in &r.upper_per_level {
        outln!("upper threshold {level}: {t}");
    }
    outln!("lower threshold: {}", r.lower_matches);
    if let Some(a) = &r.approach {
        for (level, t) in &a.fit.upper_per_level {
            outln!("approach-fit upper threshold {level}: {t}");
        }
        outln!("approach-fit EE threshold: {}", a.ee_threshold);
        for row in a.rows.iter().filter(|x| x.split == "val") {
            outln!(
                "val approaches {:<16} goal confirmed {:.3} ({} of {}), look-alike confirmed \
                 {:.3} ({} of {})",
                row.rule,
                row.goal.confirmed_share(),
                row.goal.confirmed,
                row.goal.approaches,
                row.lookalike.confirmed_share(),
                row.lookalike.confirmed,
                row.lookalike.approaches
            );
        }
    }
    match (&r.mod_iin, &r.mod_iin_skipped) {
        (Some(m), _) => outln!(
            "Mod-IIN threshold: Σ confidences ≥ {:.2} ({}, view downscale {}; train look-alike \
             approaches confirmed {} of {})",
            m.threshold.score_sum,
            m.threshold.matcher,
            m.threshold.view_downscale,
            m.train.lookalike_confirmed,
            m.train.lookalike_approaches
        ),
        (None, Some(why)) => outln!("Mod-IIN threshold: not fitted: {why}"),
        (None, None) => {}
    }
    for row in r.rates.iter().filter(|x| x.split == "val") {
        outln!(
            "val {:>6} {:<16} TP {:.3} TN {:.3} FN {:.3} FP {:.3} ({} pos, {} neg)",
            row.level.map_or("all", |l| l.name()),
            row.rule,
            row.rates.tp,
            row.rates.tn,
            row.rates.fn_,
            row.rates.fp,
            row.rates.positives,
            row.rates.negatives
        );
    }
    outln!("-> {}", out.display());
    Ok(())
}
