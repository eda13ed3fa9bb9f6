//! `ieve match` (two images → matches JSON + a side-by-side picture) and `ieve perf match`
//! (per-call milliseconds of extraction and matching, and the agent's decision cost).

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use ieve_agent::matching::{
    Engine, Features, Matcher, MatcherKind, MatcherSpec, Matches, Precision, Runtime,
};
use image::{Rgb, RgbImage};

use crate::values::{MatcherArg, PrecisionArg, RuntimeArg};

#[derive(Args)]
pub struct MatchArgs {
    /// First image (e.g. the goal image).
    pub a: PathBuf,
    /// Second image (e.g. the agent's view).
    pub b: PathBuf,
    /// The matcher, at its default settings unless the flags below say otherwise.
    #[arg(long, value_enum, default_value = "disk-lightglue")]
    pub matcher: MatcherArg,
    /// Most keypoints per image (default: the matcher's).
    #[arg(long)]
    pub max_keypoints: Option<u32>,
    /// Resize factor of the images before extraction, 1 = native size.
    #[arg(long, default_value_t = 1.0)]
    pub input_scale: f32,
    /// The inference runtime (default: the matcher's).
    #[arg(long, value_enum)]
    pub runtime: Option<RuntimeArg>,
    /// The runtime's precision (default: the matcher's; bf16 needs openvino).
    #[arg(long, value_enum)]
    pub precision: Option<PrecisionArg>,
    /// Draw the matches side by side into this PNG (default: JSON only).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

#[derive(Args)]
pub struct PerfMatchArgs {
    /// Repetitions whose median is reported.
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// Only this matcher (default: both).
    #[arg(long, value_enum)]
    pub matcher: Option<MatcherArg>,
    /// Intra-op threads (default: the matcher's, 2).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Only this runtime (default: every runtime × precision, side by side).
    #[arg(long, value_enum)]
    pub runtime: Option<RuntimeArg>,
    /// Only this precision (default: every one the runtimes have).
    #[arg(long, value_enum)]
    pub precision: Option<PrecisionArg>,
    /// Only each matcher's default keypoints and input scale (default: the other settings
    /// too).
    #[arg(long)]
    pub default_settings: bool,
    /// Also write the figures as JSON to this file (default: print only).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Instead of the fixture pair, time decisions on the views of this re-ID dataset
    /// (`ieve reid generate --out`): evenly spaced entries of its index.jsonl, each view
    /// matched against its anchor's cached features.
    #[arg(long)]
    pub views: Option<PathBuf>,
    /// How many views with --views (evenly spaced through the index).
    #[arg(long, default_value_t = 30)]
    pub max_views: usize,
}

impl PerfMatchArgs {
    /// The matcher specs measured: per matcher and runtime × precision (see [`engines`]), its
    /// default settings first, then the other settings of [`settings`], on `--threads` when
    /// given. `true` marks the agent's default (settings and engine).
    fn specs(&self) -> Vec<(bool, MatcherSpec)> {
        let kinds = match self.matcher {
            Some(k) => vec![k.into()],
            None => MatcherKind::ALL.to_vec(),
        };
        let engines = engines(self.runtime.map(Into::into), self.precision.map(Into::into));
        let threads = self.threads;
        let mut out = Vec::new();
        for kind in kinds {
            let default = MatcherSpec::for_kind(kind);
            for &(runtime, precision) in &engines {
                let all = settings(kind);
                let n = if self.default_settings { 1 } else { all.len() };
                for (i, (kp, scale)) in all.into_iter().take(n).enumerate() {
                    let mut spec = spec_for(kind, Some(kp), scale);
                    spec.threads = threads.unwrap_or(spec.threads);
                    spec.runtime = runtime;
                    spec.precision = precision;
                    let agent_default =
                        i == 0 && (runtime, precision) == (default.runtime, default.precision);
                    out.push((agent_default, spec));
                }
            }
        }
        out
    }
}

/// The runtime × precision pairs measured: every valid one, or those `runtime` and `precision`
/// leave.
fn engines(runtime: Option<Runtime>, precision: Option<Precision>) -> Vec<(Runtime, Precision)> {
    Runtime::ALL
        .into_iter()
        .flat_map(|r| Precision::ALL.into_iter().map(move |p| (r, p)))
        .filter(|&(r, p)| {
            Engine {
                runtime: r,
                precision: p,
                threads: 1,
            }
            .validate()
            .is_ok()
        })
        .filter(|&(r, p)| runtime.is_none_or(|x| x == r) && precision.is_none_or(|x| x == p))
        .collect()
}

fn spec_for(kind: MatcherKind, max_keypoints: Option<u32>, input_scale: f32) -> MatcherSpec {
    let mut spec = MatcherSpec::for_kind(kind);
    if let Some(k) = max_keypoints {
        spec.max_keypoints = k;
    }
    spec.input_scale = input_scale;
    spec
}

/// `matcher on runtime precision`, the label of a spec's row.
fn engine_label(spec: &MatcherSpec) -> String {
    format!("{:<16} {:<4}", spec.runtime.name(), spec.precision.name())
}

/// The matcher of a row. A GPU row that cannot start (no CUDA build set up, no GPU) is printed
/// as not measured and skipped unless its runtime was asked for by name, so that a machine
/// without a GPU still measures every CPU row.
fn row_matcher(args: &PerfMatchArgs, spec: &MatcherSpec) -> Result<Option<Matcher>> {
    match Matcher::new(spec) {
        Ok(m) => Ok(Some(m)),
        Err(e) if spec.runtime.is_gpu() && args.runtime.is_none() => {
            outln!(
                "{:<18} {} not measured: {e}",
                spec.kind.name(),
                engine_label(spec)
            );
            Ok(None)
        }
        Err(e) => Err(e.into()),
    }
}

/// Smallest image side the matchers take, pixels (their keypoint selection needs that many
/// positions).
pub const MIN_IMAGE_SIDE_PX: u32 = 64;

/// Largest side of an image `ieve match` reads, pixels (the agent's views are 480 × 640, goal
/// images 512²).
pub const MAX_IMAGE_SIDE_PX: u32 = 8192;

fn load_rgb(path: &Path) -> Result<RgbImage> {
    let reading = || format!("reading image {}", path.display());
    let mut reader = image::ImageReader::open(path)
        .and_then(|r| r.with_guessed_format())
        .with_context(reading)?;
    // The declared size is checked before any pixel is decoded: a 100-byte PNG may declare
    // gigapixels.
    let (w, h) = reader.into_dimensions().with_context(reading)?;
    if w.max(h) > MAX_IMAGE_SIDE_PX {
        bail!(
            "{}: {w}×{h} pixels, larger than the {MAX_IMAGE_SIDE_PX} a side this command reads",
            path.display()
        );
    }
    reader = image::ImageReader::open(path)
        .and_then(|r| r.with_guessed_format())
        .with_context(reading)?;
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_IMAGE_SIDE_PX);
    limits.max_image_height = Some(MAX_IMAGE_SIDE_PX);
    reader.limits(limits);
    let img = reader.decode().with_context(reading)?.to_rgb8();
    if img.width().min(img.height()) < MIN_IMAGE_SIDE_PX {
        bail!(
            "{}: {}×{} pixels, smaller than the matchers' minimum of {MIN_IMAGE_SIDE_PX} a side",
            path.display(),
            img.width(),
            img.height()
        );
    }
    Ok(img)
}

/// Checks matcher settings made from flags; the error names the flag of the field at fault:
/// `--` and the field's name in kebab case (`input_scale` → `--input-scale`) unless `flags`
/// names another (`("threads", "--matcher-threads")`).
pub fn validate_flags(spec: &MatcherSpec, flags: &[(&str, &str)]) -> Result<()> {
    spec.validate().map_err(|e| {
        // Every message starts with its field: `input_scale = 100: …`.
        let field = e.split([' ', '=', ':']).next().unwrap_or_default();
        let flag = flags.iter().find(|(f, _)| *f == field).map_or_else(
            || format!("--{}", field.replace('_', "-")),
            |(_, f)| f.to_string(),
        );
        anyhow::anyhow!("{flag}: {e}")
    })
}

fn ms(t: Instant) -> f64 {
    (t.elapsed().as_secs_f64() * 1e4).round() / 10.0
}

pub fn run_match(args: MatchArgs) -> Result<()> {
    let mut spec = spec_for(args.matcher.into(), args.max_keypoints, args.input_scale);
    if let Some(r) = args.runtime {
        spec.runtime = r.into();
    }
    if let Some(p) = args.precision {
        spec.precision = p.into();
    }
    validate_flags(&spec, &[])?;
    let t = Instant::now();
    let matcher = Matcher::new(&spec)?;
    let load_ms = ms(t);
    let (a, b) = (load_rgb(&args.a)?, load_rgb(&args.b)?);
    let t = Instant::now();
    let fa = matcher
        .extract(a.as_raw(), a.width(), a.height())
        .with_context(|| args.a.display().to_string())?;
    let extract_a = ms(t);
    let t = Instant::now();
    let fb = matcher
        .extract(b.as_raw(), b.width(), b.height())
        .with_context(|| args.b.display().to_string())?;
    let extract_b = ms(t);
    let t = Instant::now();
    let m = matcher.match_features(&fa, &fb)?;
    let match_ms = ms(t);
    if let Some(out) = &args.out {
        let img = draw(&a, &b, &fa, &fb, &m);
        let pixels = ieve_io::png::Pixels::Rgb8(img.as_raw());
        ieve_io::png::write(out, img.width(), img.height(), pixels)?;
    }
    let json = serde_json::json!({
        "matcher": spec.kind.name(),
        "runtime": spec.runtime.name(),
        "precision": spec.precision.name(),
        "matches": m.len(),
        "keypoints": [fa.len(), fb.len()],
        "layers": m.layers(),
        "points_per_layer": m.points_per_layer,
        "mean_score": if m.is_empty() { 0.0 } else { m.scores.iter().sum::<f32>() / m.len() as f32 },
        "ms": {"load_models": load_ms, "extract_a": extract_a, "extract_b": extract_b, "match": match_ms},
    });
    outln!("{}", serde_json::to_string_pretty(&json)?);
    Ok(())
}

/// The two images side by side, each match a line coloured by its score (red low, green high).
fn draw(a: &RgbImage, b: &RgbImage, fa: &Features, fb: &Features, m: &Matches) -> RgbImage {
    let (w, h) = (a.width() + b.width(), a.height().max(b.height()));
    let mut img = RgbImage::new(w, h);
    image::imageops::overlay(&mut img, a, 0, 0);
    image::imageops::overlay(&mut img, b, a.width() as i64, 0);
    for (k, &[i, j]) in m.pairs.iter().enumerate() {
        let p = fa.keypoints_px[i as usize];
        let q = fb.keypoints_px[j as usize];
        let s = m.scores[k].clamp(0.0, 1.0);
        let colour = Rgb([(255.0 * (1.0 - s)) as u8, (255.0 * s) as u8, 40]);
        let (x0, y0, x1, y1) = (p[0], p[1], q[0] + a.width() as f32, q[1]);
        let steps = ((x1 - x0).abs().max((y1 - y0).abs()) as usize).max(1);
        for t in 0..=steps {
            let f = t as f32 / steps as f32;
            let (x, y) = (x0 + f * (x1 - x0), y0 + f * (y1 - y0));
            if x >= 0.0 && y >= 0.0 && (x as u32) < w && (y as u32) < h {
                img.put_pixel(x as u32, y as u32, colour);
            }
        }
    }
    img
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let r = v[v.len() / 2];
    (r * 10.0).round() / 10.0
}

/// The settings measured per matcher: the default first (the one the agent uses), then the
/// others of the list (max keypoints, input scale).
fn settings(kind: MatcherKind) -> Vec<(u32, f32)> {
    let d = MatcherSpec::for_kind(kind);
    let others: &[(u32, f32)] = match kind {
        MatcherKind::DiskLightglue => &[(2048, 1.0), (1024, 1.0), (1024, 0.75), (512, 0.5)],
        MatcherKind::XfeatLighterglue => &[(1024, 1.0), (512, 1.0), (256, 1.0), (256, 0.5)],
    };
    let default = (d.max_keypoints, d.input_scale);
    std::iter::once(default)
        .chain(others.iter().copied().filter(|&s| s != default))
        .collect()
}

/// Share of matches within 3 px of the homography `h` (a → b).
fn within_3px(h: &[[f64; 3]; 3], fa: &Features, fb: &Features, m: &Matches) -> f64 {
    if m.is_empty() {
        return 0.0;
    }
    let ok = m
        .pairs
        .iter()
        .filter(|&&[i, j]| {
            let [x, y] = fa.keypoints_px[i as usize].map(f64::from);
            let z = h[2][0] * x + h[2][1] * y + h[2][2];
            let px = (h[0][0] * x + h[0][1] * y + h[0][2]) / z;
            let py = (h[1][0] * x + h[1][1] * y + h[1][2]) / z;
            let [qx, qy] = fb.keypoints_px[j as usize].map(f64::from);
            (px - qx).hypot(py - qy) < 3.0
        })
        .count();
    ok as f64 / m.len() as f64
}

/// Per-call milliseconds on the committed fixtures (agent/tests/fixtures/matching/): `a.png` is
/// the goal (features computed once, as in an episode), `b.png` a view of it under a known
/// homography (a positive: LightGlue runs its most layers), `c.png` another view of the same
/// house without it (a negative: the common case while exploring). A decision = extracting the
/// view + matching it against the goal's cached features; the positive's is reported.
pub fn perf_match(args: PerfMatchArgs) -> Result<()> {
    if let Some(data) = &args.views {
        return perf_views(&args, data);
    }
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("agent/tests/fixtures/matching");
    let goal = load_rgb(&fixtures.join("a.png"))?;
    let pos = load_rgb(&fixtures.join("b.png"))?;
    let neg = load_rgb(&fixtures.join("c.png"))?;
    /// The one field of the fixtures' `reference.json` this benchmark reads.
    #[derive(serde::Deserialize)]
    struct Reference {
        homography_a_to_b: [[f64; 3]; 3],
    }
    let reference: Reference = ieve_io::json::read(&fixtures.join("reference.json"))?;
    let h = reference.homography_a_to_b;
    let repeats = args.repeats.max(1);
    let mut rows = Vec::new();
    let mut lines = Vec::new();
    outln!(
        "matcher            runtime          prec keypoints scale  extract   match+   match-  decision  matches+/-  within 3px  layers+/-  GFLOP+  GFLOP/s+"
    );
    for (agent_default, spec) in args.specs() {
        let (kind, kp, scale) = (spec.kind, spec.max_keypoints, spec.input_scale);
        let Some(matcher) = row_matcher(&args, &spec)? else {
            continue;
        };
        let goal_f = matcher.extract(goal.as_raw(), goal.width(), goal.height())?;
        let time = |img: &RgbImage| -> Result<(f64, f64, Features, Matches)> {
            let t = Instant::now();
            let f = matcher.extract(img.as_raw(), img.width(), img.height())?;
            let e = ms(t);
            let t = Instant::now();
            let m = matcher.match_features(&goal_f, &f)?;
            Ok((e, ms(t), f, m))
        };
        time(&pos)?; // warm-up
        let (mut ext, mut mp, mut mn, mut dec) = (vec![], vec![], vec![], vec![]);
        let mut last = None;
        for _ in 0..repeats {
            let (e, m1, fp, p) = time(&pos)?;
            let (e2, m2, _, n) = time(&neg)?;
            ext.push(e.min(e2));
            mp.push(m1);
            mn.push(m2);
            dec.push(e + m1);
            last = Some((fp, p, n));
        }
        let (fp, p, n) = last.unwrap();
        let within = within_3px(&h, &goal_f, &fp, &p);
        let (e, m1, m2, d) = (median(ext), median(mp), median(mn), median(dec));
        let gflop = matcher.matmul_gflop(&p);
        outln!(
            "{:<18} {} {kp:>9} {scale:>5.2} {e:>8.1} {m1:>8.1} {m2:>8.1} {d:>9.1} {:>6}/{:<5} {:>9.1}% {:>5}/{:<3} {gflop:>7.1} {:>9.0}",
            kind.name(),
            engine_label(&spec),
            p.len(),
            n.len(),
            within * 100.0,
            p.layers(),
            n.layers(),
            gflop / (m1 / 1e3),
        );
        lines.push(decision_line(agent_default, &spec, d));
        rows.push(serde_json::json!({
            "matcher": kind.name(), "runtime": spec.runtime.name(),
            "precision": spec.precision.name(), "max_keypoints": kp, "input_scale": scale,
            "agent_default": agent_default, "extract_ms": e, "match_positive_ms": m1,
            "match_negative_ms": m2, "decision_ms": d, "matches_positive": p.len(),
            "matches_negative": n.len(), "within_3px": within,
            "layers_positive": p.layers(), "layers_negative": n.layers(),
            "points_per_layer_positive": p.points_per_layer,
            "points_per_layer_negative": n.points_per_layer,
            "matmul_gflop_positive": gflop, "matmul_gflop_negative": matcher.matmul_gflop(&n),
            "goal_keypoints": goal_f.len(), "repeats": repeats, "threads": spec.threads,
        }));
    }
    for l in lines.iter().filter(|l| !l.is_empty()) {
        outln!("{l}");
    }
    match &args.out {
        Some(out) => write_json(out, &serde_json::json!({ "matchers": rows })),
        None => Ok(()),
    }
}

/// The decision line of a spec at its matcher's default settings: `disk-lightglue decision: N
/// ms` for the agent's default engine, `disk-lightglue on openvino bf16 decision: N ms` for the
/// others; empty for the other settings.
fn decision_line(agent_default: bool, spec: &MatcherSpec, ms: f64) -> String {
    let d = MatcherSpec::for_kind(spec.kind);
    if agent_default {
        format!("{} decision: {ms:.1} ms", spec.kind)
    } else if (spec.max_keypoints, spec.input_scale) == (d.max_keypoints, d.input_scale) {
        format!(
            "{} on {} {} decision: {ms:.1} ms",
            spec.kind, spec.runtime, spec.precision
        )
    } else {
        String::new()
    }
}

/// Writes `value` to `out` atomically (a temporary file renamed over it).
fn write_json(out: &Path, value: &serde_json::Value) -> Result<()> {
    let text = serde_json::to_string_pretty(value)?;
    let tmp = out.with_extension("json.tmp");
    std::fs::write(&tmp, text + "\n").with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, out).with_context(|| format!("writing {}", out.display()))
}

/// `perf match --views DATA`: decisions (view extraction + match against the anchor's cached
/// features) on real re-ID views, one per picked index entry after one warm-up decision;
/// median, 10th and 90th percentile, and the layers LightGlue ran.
fn perf_views(args: &PerfMatchArgs, data: &Path) -> Result<()> {
    let index = data.join("index.jsonl");
    let entries: Vec<serde_json::Value> = ieve_io::jsonl::read_strict(&index)?;
    let step = (entries.len() / args.max_views.max(1)).max(1);
    let picked: Vec<(String, PathBuf)> = entries
        .iter()
        .step_by(step)
        .take(args.max_views.max(1))
        .map(|e| {
            let field = |k: &str| {
                e[k].as_str()
                    .map(str::to_owned)
                    .with_context(|| format!("{}: an entry without {k:?}", index.display()))
            };
            Ok((field("anchor")?, data.join(field("image")?)))
        })
        .collect::<Result<_>>()?;
    outln!(
        "{} views of {}: decision = view extraction + match, ms",
        picked.len(),
        data.display()
    );
    outln!(
        "matcher            runtime          prec keypoints scale   median      p10      p90  layers mean/max  matches mean"
    );
    let mut rows = Vec::new();
    let mut lines = Vec::new();
    for (agent_default, spec) in args.specs() {
        let (kind, kp, scale) = (spec.kind, spec.max_keypoints, spec.input_scale);
        let Some(matcher) = row_matcher(args, &spec)? else {
            continue;
        };
        let mut anchors: std::collections::HashMap<String, Features> = Default::default();
        let mut decide = |anchor: &str, view: &Path| -> Result<(f64, u32, usize)> {
            if !anchors.contains_key(anchor) {
                let path = data.join("anchors").join(anchor).join("anchor.png");
                let img = load_rgb(&path)?;
                let f = matcher.extract(img.as_raw(), img.width(), img.height())?;
                anchors.insert(anchor.to_owned(), f);
            }
            let img = load_rgb(view)?;
            let t = Instant::now();
            let f = matcher.extract(img.as_raw(), img.width(), img.height())?;
            let m = matcher.match_features(&anchors[anchor], &f)?;
            Ok((ms(t), m.layers(), m.len()))
        };
        decide(&picked[0].0, &picked[0].1)?; // warm-up
        let mut times = Vec::new();
        let mut layers = Vec::new();
        let mut matches = Vec::new();
        for (anchor, view) in &picked {
            let (t, l, m) = decide(anchor, view)?;
            times.push(t);
            layers.push(l);
            matches.push(m);
        }
        times.sort_by(f64::total_cmp);
        let n = times.len();
        let (p10, p90) = (times[n / 10], times[(9 * n / 10).min(n - 1)]);
        let med = median(times.clone());
        let mean_layers = layers.iter().sum::<u32>() as f64 / n as f64;
        let max_layers = layers.iter().copied().max().unwrap_or(0);
        let mean_matches = matches.iter().sum::<usize>() as f64 / n as f64;
        outln!(
            "{:<18} {} {kp:>9} {scale:>5.2} {med:>8.1} {p10:>8.1} {p90:>8.1}  {mean_layers:>6.1}/{max_layers:<8} {mean_matches:>8.1}",
            kind.name(),
            engine_label(&spec),
        );
        lines.push(decision_line(agent_default, &spec, med));
        rows.push(serde_json::json!({
            "matcher": kind.name(), "runtime": spec.runtime.name(),
            "precision": spec.precision.name(), "max_keypoints": kp, "input_scale": scale,
            "decision_ms_median": med, "decision_ms_p10": p10, "decision_ms_p90": p90,
            "decision_ms": times, "layers_mean": mean_layers, "layers_max": max_layers,
            "matches": matches, "views": n, "threads": spec.threads,
        }));
    }
    for l in lines.iter().filter(|l| !l.is_empty()) {
        outln!("{l}");
    }
    match &args.out {
        Some(out) => write_json(
            out,
            &serde_json::json!({ "views_of": data.display().to_string(), "matchers": rows }),
        ),
        None => Ok(()),
    }
}
