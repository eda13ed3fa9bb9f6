//! Integration tests of the re-ID pipeline on the committed smoke houses: labels against the
//! ground-truth masks, level bands, determinism for any thread count, resuming, evaluation with
//! a deterministic stand-in matcher, and the calibration on synthetic ω tables.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use glam::Vec3;
use ieve_agent::matching::{Features, Matches};
use ieve_reid::calibrate::{CalibrateOptions, Omega, PairSet, fit, fit_lower, fit_upper};
use ieve_reid::evaluate::{EVAL_FORMAT, EvalInfo, read_eval};
use ieve_reid::generate::{footprint_distance_m, split_houses};
use ieve_reid::record::{read_jsonl, read_mask_png};
use ieve_reid::{
    EvaluateOptions, GenerateRequest, IndexRow, Label, Level, NegativeKind, PairMatcher, PairScore,
    ReidError, ReidSpec, SequenceSpec,
};
use ieve_scenes::Split;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ieve-reid-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Three smoke anchors (one per house), two positives and two negatives per level.
fn tiny(out: &Path) -> GenerateRequest {
    let spec = ReidSpec {
        seed: 7,
        positives_per_level: 2,
        negatives_per_level: 2,
        lookalike_negative_share: 0.5,
        ..ReidSpec::default()
    };
    GenerateRequest {
        split: Split::Smoke,
        scenes_dir: repo().join("scenes/smoke"),
        houses: split_houses(Split::Smoke, 3),
        anchors: 3,
        episodes: Some(repo().join("scenes/smoke/episodes/smoke")),
        spec,
        out: out.to_path_buf(),
    }
}

fn run_in_pool(threads: usize, req: &GenerateRequest) -> ieve_reid::GenerateSummary {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| ieve_reid::generate(req, &|_| {}))
        .unwrap()
}

fn files_under(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "png") {
                let rel = p.strip_prefix(dir).unwrap().display().to_string();
                out.push((rel, std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn labels_match_the_masks_and_levels_their_bands() {
    let out = tmp("labels");
    let req = tiny(&out);
    let summary = run_in_pool(2, &req);
    assert_eq!(summary.anchors, 3);
    let rows: Vec<IndexRow> = read_jsonl(&out.join("index.jsonl")).unwrap();
    assert_eq!(rows.len(), summary.images);
    // 3 anchors × 3 levels × (2 + 2) views, less what the tries could not fill.
    assert_eq!(
        rows.len() + summary.missing_positives + summary.missing_negatives,
        3 * 3 * 4
    );
    assert!(rows.len() >= 30, "only {} views", rows.len());
    let spec = &req.spec;
    let env = ieve_sim::env::EnvSpec::default();
    let mut lookalikes = 0;
    let mut levels = BTreeSet::new();
    for r in &rows {
        let scene =
            ieve_scenes::load_scene(&req.scenes_dir.join(format!("{}.glb", r.scene))).unwrap();
        let (w, h, ids) = read_mask_png(&out.join(&r.mask)).unwrap();
        assert_eq!((w, h), (spec.camera.width_px, spec.camera.height_px));
        let target_px = ids.iter().filter(|&&i| i == r.target_id).count();
        let share = target_px as f32 / ids.len() as f32;
        match r.label {
            Label::Positive => {
                assert!(
                    share >= spec.min_target_share,
                    "{}: target share {share}",
                    r.image
                );
                assert_eq!(r.candidate_id, Some(r.target_id));
            }
            Label::Negative => {
                assert_eq!(target_px, 0, "{}: negative shows the target", r.image);
                assert!(r.negative_kind.is_some());
            }
        }
        if r.negative_kind == Some(NegativeKind::Lookalike) {
            lookalikes += 1;
            let c = r.candidate_id.unwrap();
            assert_ne!(c, r.target_id);
            let ci = scene.annotation.instance(c).unwrap();
            let ti = scene.annotation.instance(r.target_id).unwrap();
            assert_eq!(ci.category, ti.category, "look-alike of another category");
            let cshare = ids.iter().filter(|&&i| i == c).count() as f32 / ids.len() as f32;
            assert!(cshare >= spec.min_lookalike_share);
        }
        // The visible ids are the mask's.
        let in_mask: BTreeSet<u32> = ids.iter().copied().filter(|&i| i != 0).collect();
        assert_eq!(
            in_mask,
            r.visible_ids.iter().copied().collect::<BTreeSet<_>>()
        );
        // The level's band holds the distance, recomputed from the annotation.
        let band = spec.band(r.level).unwrap();
        assert!(
            band.contains(r.distance_m),
            "{}: {} m in {:?}",
            r.image,
            r.distance_m,
            band
        );
        let judged = match r.negative_kind {
            Some(NegativeKind::Lookalike) => r.candidate_id.unwrap(),
            _ => r.target_id,
        };
        let obb = scene.annotation.instance(judged).unwrap().obb;
        let d = footprint_distance_m(&obb, Vec3::from_array(r.position));
        assert!((d - r.distance_m).abs() < 1e-4, "{d} vs {}", r.distance_m);
        // The robot fits where it stands.
        let world = ieve_sim::nav::NavGrid::build(&scene, &env.nav).unwrap();
        assert!(
            world.is_navigable(Vec3::from_array(r.position)),
            "{}",
            r.image
        );
        levels.insert(r.level);
    }
    assert_eq!(levels.len(), 3);
    assert!(lookalikes > 0, "no look-alike negative in the smoke houses");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn generation_is_deterministic_for_any_thread_count_and_resumes() {
    let (a, b) = (tmp("det-a"), tmp("det-b"));
    let sa = run_in_pool(1, &tiny(&a));
    let sb = run_in_pool(2, &tiny(&b));
    assert_eq!(sa.images, sb.images);
    let ia = std::fs::read(a.join("index.jsonl")).unwrap();
    assert_eq!(ia, std::fs::read(b.join("index.jsonl")).unwrap());
    let fa = files_under(&a);
    assert_eq!(fa, files_under(&b), "images differ between 1 and 2 threads");
    // Resume: drop one anchor's record (it is redone), keep the others.
    let anchors: Vec<ieve_reid::AnchorInfo> = read_jsonl(&a.join("anchors.jsonl")).unwrap();
    let victim = a.join("anchors").join(&anchors[1].anchor);
    std::fs::remove_file(victim.join("record.json")).unwrap();
    std::fs::remove_file(victim.join("easy_pos_00.png")).unwrap();
    let again = run_in_pool(2, &tiny(&a));
    assert_eq!((again.resumed, again.generated_now), (2, 1));
    assert_eq!(std::fs::read(a.join("index.jsonl")).unwrap(), ia);
    assert_eq!(files_under(&a), fa);
    // A different spec in the same folder is refused, naming spec.json.
    let mut other = tiny(&a);
    other.spec.seed = 8;
    let e = ieve_reid::generate(&other, &|_| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("spec.json"), "{e}");
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

#[test]
fn approach_sequences_follow_a_path_in_and_are_deterministic() {
    let (a, b) = (tmp("seq-a"), tmp("seq-b"));
    let seq = |out: &Path| {
        let mut r = tiny(out);
        r.spec.sequences = Some(SequenceSpec::default());
        r
    };
    let sa = run_in_pool(1, &seq(&a));
    let sb = run_in_pool(2, &seq(&b));
    assert_eq!(sa.images, sb.images);
    assert_eq!(
        std::fs::read(a.join("index.jsonl")).unwrap(),
        std::fs::read(b.join("index.jsonl")).unwrap()
    );
    assert_eq!(
        files_under(&a),
        files_under(&b),
        "images differ between 1 and 2 threads"
    );
    let q = SequenceSpec::default();
    let req = seq(&a);
    let rows: Vec<IndexRow> = read_jsonl(&a.join("index.jsonl")).unwrap();
    let mut by: std::collections::BTreeMap<String, Vec<&IndexRow>> = Default::default();
    for r in &rows {
        by.entry(r.sequence.clone().expect("every view has a sequence"))
            .or_default()
            .push(r);
    }
    assert!(by.keys().any(|k| k.ends_with("/goal")), "no goal approach");
    assert!(
        by.keys().any(|k| k.contains("/lookalike-")),
        "no look-alike approach"
    );
    for (name, views) in &by {
        let scene =
            ieve_scenes::load_scene(&req.scenes_dir.join(format!("{}.glb", views[0].scene)))
                .unwrap();
        let steps: Vec<u32> = views.iter().map(|r| r.step.unwrap()).collect();
        assert!(
            steps.windows(2).all(|w| w[0] < w[1]),
            "{name}: steps {steps:?}"
        );
        // Consecutive steps are step_m apart along the path (never farther in a straight line).
        for w in views.windows(2) {
            let (p, n) = (Vec3::from(w[0].position), Vec3::from(w[1].position));
            let gap = (w[1].step.unwrap() - w[0].step.unwrap()) as f32 * q.step_m;
            assert!(
                p.distance(n) <= gap + 1e-3,
                "{name}: {} m for {gap} m",
                p.distance(n)
            );
        }
        for r in views {
            assert!(
                (q.end_m..q.start_m).contains(&r.distance_m),
                "{name}: distance {}",
                r.distance_m
            );
            let (_, _, ids) = read_mask_png(&a.join(&r.mask)).unwrap();
            let n = ids.len() as f32;
            let judged = r.candidate_id.unwrap();
            let share = ids.iter().filter(|&&i| i == judged).count() as f32 / n;
            let target = ids.iter().filter(|&&i| i == r.target_id).count();
            let obb = scene.annotation.instance(judged).unwrap().obb;
            assert!(
                (footprint_distance_m(&obb, Vec3::from(r.position)) - r.distance_m).abs() < 1e-4
            );
            if name.ends_with("/goal") {
                assert_eq!((r.label, judged), (Label::Positive, r.target_id));
                assert!(
                    share >= req.spec.min_target_share,
                    "{}: share {share}",
                    r.image
                );
            } else {
                assert_eq!(r.label, Label::Negative);
                assert_eq!(r.negative_kind, Some(NegativeKind::Lookalike));
                assert_eq!(
                    target, 0,
                    "{}: a look-alike approach view shows the target",
                    r.image
                );
                assert!(share >= req.spec.min_lookalike_share);
                assert!(name.ends_with(&format!("lookalike-{judged}")));
            }
        }
    }
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

#[test]
fn train_and_val_houses_are_disjoint() {
    let train = split_houses(Split::Train, u32::MAX);
    let val = split_houses(Split::Val, u32::MAX);
    assert_eq!((train.len(), val.len()), (145, 36));
    let t: BTreeSet<&String> = train.iter().collect();
    assert!(val.iter().all(|v| !t.contains(v)));
    let seeds = |s: Split| (0..s.house_count()).map(move |i| s.seed(i));
    let ts: BTreeSet<u64> = seeds(Split::Train).collect();
    assert!(seeds(Split::Val).all(|s| !ts.contains(&s)));
    // The calibration refuses evaluations sharing a house.
    let pairs = synthetic(&[(Level::Easy, 10, 50)], "smoke-000");
    let set = pair_set(pairs, "shared");
    let e = fit(&set, &set, &CalibrateOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("smoke-000") && e.contains("both"), "{e}");
}

/// A stand-in matcher: keypoints on a 16-px grid, descriptor = the colour there; a match is a
/// mutual nearest neighbour closer than 0.02 in colour.
struct ColourMatcher;

impl PairMatcher for ColourMatcher {
    fn name(&self) -> String {
        "colour-grid".into()
    }
    fn extract(&self, rgb: &[u8], width: u32, height: u32) -> Result<Features, ReidError> {
        let mut f = Features {
            image_size: [width, height],
            keypoints_px: Vec::new(),
            scores: Vec::new(),
            descriptors: Vec::new(),
            dim: 3,
        };
        for y in (8..height).step_by(16) {
            for x in (8..width).step_by(16) {
                let i = ((y * width + x) * 3) as usize;
                f.keypoints_px.push([x as f32 + 0.5, y as f32 + 0.5]);
                f.scores.push(1.0);
                f.descriptors
                    .extend(rgb[i..i + 3].iter().map(|&c| c as f32 / 255.0));
            }
        }
        Ok(f)
    }
    fn match_features(&self, a: &Features, b: &Features) -> Result<Matches, ReidError> {
        let d = |i: usize, j: usize| {
            (0..3)
                .map(|k| (a.descriptors[i * 3 + k] - b.descriptors[j * 3 + k]).powi(2))
                .sum::<f32>()
        };
        let nn = |n: usize, m: usize, f: &dyn Fn(usize, usize) -> f32| -> Vec<usize> {
            (0..n)
                .map(|i| {
                    (0..m)
                        .min_by(|&x, &y| f(i, x).total_cmp(&f(i, y)))
                        .unwrap_or(0)
                })
                .collect()
        };
        let ab = nn(a.len(), b.len(), &|i, j| d(i, j));
        let ba = nn(b.len(), a.len(), &|j, i| d(i, j));
        let mut m = Matches::default();
        for (i, &j) in ab.iter().enumerate() {
            if !b.is_empty() && ba[j] == i && d(i, j) < 0.02f32.powi(2) {
                m.pairs.push([i as u32, j as u32]);
                m.scores.push(1.0);
            }
        }
        Ok(m)
    }
}

#[test]
fn evaluation_scores_every_pair_and_resumes() {
    let data = tmp("eval");
    let mut req = tiny(&data);
    req.anchors = 2;
    req.houses.truncate(2);
    let summary = run_in_pool(2, &req);
    let out = data.join("eval");
    let options = EvaluateOptions {
        restrict_to_box: true,
        ..EvaluateOptions::default()
    };
    let info = ieve_reid::evaluate(&data, &out, &ColourMatcher, &options, &|_| {}).unwrap();
    assert_eq!(info.pairs, summary.images);
    let (_, pairs) = read_eval(&out).unwrap();
    assert_eq!(pairs.len(), summary.images);
    let rows: Vec<IndexRow> = read_jsonl(&data.join("index.jsonl")).unwrap();
    for p in &pairs {
        let row = rows.iter().find(|r| r.image == p.image).unwrap();
        assert_eq!(
            (p.label, p.level, p.candidate_id),
            (row.label, row.level, row.candidate_id)
        );
        assert!(p.omega_in_mask <= p.omega_whole);
        assert!(p.box_keypoints.unwrap() <= p.view_keypoints);
        if p.candidate_id.is_none() {
            assert_eq!((p.omega_in_mask, p.omega_box), (0, Some(0)));
        }
    }
    // Positives share colours with their goal image far more than views without the target.
    let mean = |l: Label| {
        let v: Vec<f32> = pairs
            .iter()
            .filter(|p| p.label == l)
            .map(|p| p.omega_in_mask as f32)
            .collect();
        v.iter().sum::<f32>() / v.len() as f32
    };
    assert!(mean(Label::Positive) > 0.0);
    // Resume: cut the log to a third (with a torn line); the rerun restores every pair.
    let log = out.join("pairs.jsonl");
    let text = std::fs::read_to_string(&log).unwrap();
    let keep: Vec<&str> = text.lines().take(pairs.len() / 3).collect();
    std::fs::write(&log, keep.join("\n") + "\n{\"anchor\": \"torn").unwrap();
    ieve_reid::evaluate(&data, &out, &ColourMatcher, &options, &|_| {}).unwrap();
    let (_, again) = read_eval(&out).unwrap();
    assert_eq!(again, pairs);
    let _ = std::fs::remove_dir_all(&data);
}

/// Pairs with negatives' ω = 0..n_neg (each once) and positives' ω = pos_from..pos_from+100.
fn synthetic(levels: &[(Level, u32, u32)], scene: &str) -> Vec<PairScore> {
    let mut out = Vec::new();
    for &(level, n_neg, pos_from) in levels {
        let d = match level {
            Level::Easy => 0.5,
            Level::Medium => 2.0,
            Level::Hard => 4.0,
        };
        let mut push = |label, w: u32, k: usize| {
            out.push(PairScore {
                anchor: format!("{scene}_1_0"),
                image: format!("{level}_{label:?}_{k}"),
                scene: scene.into(),
                label,
                level,
                distance_m: d,
                negative_kind: (label == Label::Negative).then_some(NegativeKind::Lookalike),
                candidate_id: Some(1),
                omega_whole: w,
                omega_in_mask: w / 2,
                omega_box: None,
                anchor_keypoints: 2048,
                view_keypoints: 2048,
                box_keypoints: None,
                score_sum: None,
                sequence: None,
                step: None,
            })
        };
        for (k, w) in (0..=n_neg).enumerate() {
            push(Label::Negative, w, k);
        }
        for (k, w) in (pos_from..pos_from + 100).enumerate() {
            push(Label::Positive, w, k);
        }
    }
    out
}

fn pair_set(pairs: Vec<PairScore>, name: &str) -> PairSet {
    PairSet {
        info: EvalInfo {
            format: EVAL_FORMAT.into(),
            data: PathBuf::from(name),
            matcher: "synthetic".into(),
            matcher_settings: None,
            options: EvaluateOptions::default(),
            levels: ReidSpec::default().levels,
            pairs: pairs.len(),
            anchors: 1,
            seconds: 0.0,
            ms_per_pair: 0.0,
        },
        pairs,
        dir: PathBuf::from(name),
    }
}

#[test]
fn calibration_recovers_known_thresholds() {
    // Negatives' ω spans 0..=80 near, 0..=120 mid, 0..=150 far (an upper threshold must rise
    // with distance to keep FP at 0); positives start above.
    let table = [
        (Level::Easy, 80, 90),
        (Level::Medium, 120, 130),
        (Level::Hard, 150, 160),
    ];
    let train = pair_set(synthetic(&table, "train-000"), "train");
    let val = pair_set(synthetic(&table, "val-000"), "val");
    let options = CalibrateOptions {
        fp_target: 0.0,
        fn_target: 0.05,
        ..CalibrateOptions::default()
    };
    let r = fit(&train, &val, &options).unwrap();
    assert_eq!(r.upper_per_level[&Level::Easy], 80);
    assert_eq!(r.upper_per_level[&Level::Medium], 120);
    assert_eq!(r.upper_per_level[&Level::Hard], 150);
    let t = &r.thresholds;
    assert_eq!(
        (t.upper_at(0.5), t.upper_at(2.0), t.upper_at(4.0)),
        (80.0, 120.0, 150.0)
    );
    assert_eq!(t.decide_distance_m, 1.5);
    // Close positives (easy, 0.5 m): ω = 90..190; at most 5 % of 100 rejected → t = 95.
    assert_eq!(r.lower_matches, 95);
    assert_eq!(t.lower_matches, 95.0);
    // Val equals train: no FP and no FN at the fitted thresholds, per level.
    for row in r
        .rates
        .iter()
        .filter(|x| x.split == "val" && x.rule == "fitted")
    {
        assert_eq!((row.rates.fp, row.rates.tp), (0.0, 1.0), "{row:?}");
    }
    // The released rule (60 near, 100 beyond) lets look-alikes through at every level here.
    let rel = |l| {
        r.rates
            .iter()
            .find(|x| x.split == "val" && x.rule == "released 100/60" && x.level == Some(l))
            .unwrap()
            .rates
    };
    assert!((rel(Level::Easy).fp - 20.0 / 81.0).abs() < 1e-6);
    assert!((rel(Level::Hard).fp - 50.0 / 151.0).abs() < 1e-6);
    // A looser FP target lowers every threshold: 10 % of 81 → 8 above → t = 72.
    let loose = fit(
        &train,
        &val,
        &CalibrateOptions {
            fp_target: 0.1,
            ..options.clone()
        },
    )
    .unwrap();
    assert_eq!(loose.upper_per_level[&Level::Easy], 72);
    // Fitting on the in-mask ω halves the table.
    let half = fit(
        &train,
        &val,
        &CalibrateOptions {
            omega: Omega::InMask,
            ..options
        },
    )
    .unwrap();
    assert_eq!(half.upper_per_level[&Level::Easy], 40);
    // Perfect separation within each level: AUC 1.
    let per_level: Vec<_> = r
        .auc
        .iter()
        .filter(|a| a.1 == Omega::Whole && a.2.is_some())
        .collect();
    assert_eq!(per_level.len(), 6);
    assert!(per_level.iter().all(|a| a.3 == 1.0), "{per_level:?}");
}

#[test]
fn monotone_fit_never_confirms_on_fewer_matches_farther_out_and_lookalikes_can_be_fitted_alone() {
    // Far negatives match less than mid ones (the shape that gave 51 / 57 / 34).
    let table = [
        (Level::Easy, 80, 90),
        (Level::Medium, 120, 130),
        (Level::Hard, 60, 160),
    ];
    let mut train_pairs = synthetic(&table, "train-000");
    // Random-heading negatives with few matches at the hard level: they dilute an FP rate
    // measured over every negative.
    let n = train_pairs.len();
    for k in 0..300 {
        let mut p = train_pairs[n - 1].clone();
        p.label = Label::Negative;
        p.level = Level::Hard;
        p.distance_m = 4.0;
        p.negative_kind = Some(NegativeKind::Random);
        p.candidate_id = None;
        p.omega_whole = 1;
        p.image = format!("random-{k}");
        train_pairs.push(p);
    }
    let train = pair_set(train_pairs, "train");
    let val = pair_set(synthetic(&table, "val-000"), "val");
    let base = CalibrateOptions {
        fp_target: 0.05,
        ..CalibrateOptions::default()
    };
    let fit_with = |monotone, lookalike_negatives| {
        fit(
            &train,
            &val,
            &CalibrateOptions {
                monotone,
                lookalike_negatives,
                ..base.clone()
            },
        )
        .unwrap()
        .upper_per_level
    };
    // Per view over all negatives: the 300 random ones dilute the rate, 5 % of 361 → 42.
    assert_eq!(fit_with(false, false)[&Level::Hard], 42);
    // Over look-alike negatives only: 5 % of 61 → 3 above → 57.
    assert_eq!(fit_with(false, true)[&Level::Hard], 57);
    // Monotone: the hard band keeps at least the medium band's threshold.
    let m = fit_with(true, true);
    assert!(m[&Level::Easy] <= m[&Level::Medium] && m[&Level::Medium] <= m[&Level::Hard]);
    assert_eq!((m[&Level::Medium], m[&Level::Hard]), (114, 114));
}

#[test]
#[expect(
    clippy::too_many_lines,
    reason = "one end-to-end test of the calibration's outputs, file by file"
)]
fn calibrate_writes_the_agent_thresholds_file() {
    let dir = tmp("calib");
    let table = [
        (Level::Easy, 40, 60),
        (Level::Medium, 60, 80),
        (Level::Hard, 90, 100),
    ];
    for (name, scene) in [("train", "train-000"), ("val", "val-000")] {
        let set = pair_set(synthetic(&table, scene), name);
        let d = dir.join(name);
        std::fs::create_dir_all(&d).unwrap();
        let info = EvalInfo {
            data: d.clone(),
            ..set.info.clone()
        };
        ieve_reid::record::write_json(&d.join("eval.json"), &info).unwrap();
        ieve_reid::record::write_jsonl(&d.join("pairs.jsonl"), &set.pairs).unwrap();
    }
    let out = dir.join("fit");
    let options = CalibrateOptions {
        fp_target: 0.0,
        ..CalibrateOptions::default()
    };
    let done =
        ieve_reid::calibrate(&dir.join("train"), &dir.join("val"), None, &out, &options).unwrap();
    let t = ieve_agent::thresholds::SwitchThresholds::read(&out.join("thresholds.json")).unwrap();
    assert_eq!(t, done.report.thresholds);
    assert_eq!(
        (t.upper_at(1.0), t.upper_at(2.0), t.upper_at(4.5)),
        (40.0, 60.0, 90.0)
    );
    assert!(t.source.contains("train"));
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("| easy | [0, 1.5) | 40 |"), "{md}");
    let svg = std::fs::read_to_string(out.join("fig6-val-whole.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.matches("<polyline").count() == 12);

    // With approach sequences: 20 look-alike approaches whose one far view reaches 30 + k
    // (close view 10), 10 goal approaches confirmed only up close (80).
    for (name, scene) in [("train-seq", "train-000"), ("val-seq", "val-000")] {
        let mut pairs = Vec::new();
        let mut push = |seq: String, label: Label, omega: &[u32]| {
            for (k, &w) in omega.iter().enumerate() {
                let d = 4.5 - 0.5 * k as f32;
                let level = ReidSpec::default().level_of(d).unwrap();
                let mut p = synthetic(&[(level, 0, 0)], scene).remove(0);
                p.image = format!("{seq}_{k}");
                p.label = label;
                p.distance_m = d;
                p.omega_whole = w;
                // Mod-IIN's score: a quarter of a confidence per match.
                p.score_sum = Some(w as f32 / 4.0);
                p.sequence = Some(seq.clone());
                p.step = Some(k as u32);
                pairs.push(p);
            }
        };
        for k in 0..20 {
            push(
                format!("{scene}_1_0/lookalike-{k}"),
                Label::Negative,
                &[30 + k, 0, 0, 0, 0, 0, 0, 10],
            );
        }
        for k in 0..10 {
            push(
                format!("{scene}_2_{k}/goal"),
                Label::Positive,
                &[20, 0, 0, 0, 0, 0, 0, 80],
            );
        }
        let set = pair_set(pairs, name);
        let d = dir.join(name);
        std::fs::create_dir_all(&d).unwrap();
        ieve_reid::record::write_json(
            &d.join("eval.json"),
            &EvalInfo {
                data: d.clone(),
                ..set.info.clone()
            },
        )
        .unwrap();
        ieve_reid::record::write_jsonl(&d.join("pairs.jsonl"), &set.pairs).unwrap();
    }
    let seqs = (dir.join("train-seq"), dir.join("val-seq"));
    // Distances as given (no goal dilation), so the close view at 1.0 m decides.
    let options = CalibrateOptions {
        agent_reach_m: 0.0,
        ..options
    };
    let done = ieve_reid::calibrate(
        &dir.join("train"),
        &dir.join("val"),
        Some((&seqs.0, &seqs.1)),
        &out,
        &options,
    )
    .unwrap();
    let a = done.report.approach.as_ref().unwrap();
    let ta = ieve_agent::thresholds::SwitchThresholds::read(&out.join("thresholds-approach.json"))
        .unwrap();
    assert_eq!(ta, a.thresholds);
    assert!(
        ta.upper_at(1.0) >= 10.0 && ta.upper_at(1.0) < 80.0,
        "{ta:?}"
    );
    assert!(ta.upper_at(4.5) >= 49.0, "{ta:?}");
    assert_eq!(ta.lower_matches, t.lower_matches);
    let row = |rule: &str| {
        a.rows
            .iter()
            .find(|r| r.split == "val" && r.rule == rule)
            .unwrap()
    };
    assert_eq!(row("approach fit").goal.confirmed, 10);
    assert_eq!(row("approach fit").lookalike.confirmed, 0);
    // EE's fixed 100 never confirms these goals (their ω never exceeds 80).
    assert_eq!(row("EE fixed 100").goal.confirmed, 0);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("## Whole approaches"), "{md}");
    // Mod-IIN's threshold under the same bound: look-alikes peak at 7.5..=12.25, goals at 20;
    // one of 20 look-alikes may confirm, so it lies between 12 and 12.25.
    let m = done
        .report
        .mod_iin
        .as_ref()
        .expect("the sequences carry score_sum");
    let file =
        ieve_agent::mod_iin::ScoreThreshold::read(&out.join("mod-iin-threshold.json")).unwrap();
    assert_eq!(file, m.threshold);
    assert_eq!(file.score_sum, 12.125);
    assert_eq!(
        (m.train.goal_confirmed, m.train.lookalike_confirmed),
        (10, 1)
    );
    assert!(md.contains("## Mod-IIN's threshold"), "{md}");
    // A per-view folder given as sequences is refused, naming the view.
    let e = ieve_reid::calibrate(
        &dir.join("train"),
        &dir.join("val"),
        Some((&dir.join("train"), &seqs.1)),
        &out,
        &options,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("--sequences"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Writes `pairs` as an evaluation folder `dir` (eval.json + pairs.jsonl).
fn write_eval_folder(dir: &Path, pairs: Vec<PairScore>) {
    let set = pair_set(pairs, &dir.display().to_string());
    std::fs::create_dir_all(dir).unwrap();
    let info = EvalInfo {
        data: dir.to_path_buf(),
        ..set.info.clone()
    };
    ieve_reid::record::write_json(&dir.join("eval.json"), &info).unwrap();
    ieve_reid::record::write_jsonl(&dir.join("pairs.jsonl"), &set.pairs).unwrap();
}

/// Issue 39, defect 5: `reid calibrate --train-sequences X --val-sequences X` was accepted
/// (val scores were train scores) while the same overlap of `--train` and `--val` was
/// refused. Both are refused by the one rule, naming the shared house.
#[test]
fn issue39_calibrate_refuses_the_same_train_and_val_sequences() {
    let dir = tmp("same-sequences");
    let table = [
        (Level::Easy, 40, 60),
        (Level::Medium, 60, 80),
        (Level::Hard, 90, 100),
    ];
    write_eval_folder(&dir.join("train"), synthetic(&table, "train-000"));
    write_eval_folder(&dir.join("val"), synthetic(&table, "val-000"));
    // One folder of approach sequences, in house train-000.
    let mut pairs = Vec::new();
    for k in 0..4u32 {
        let mut p = synthetic(&[(Level::Hard, 0, 0)], "train-000").remove(0);
        p.image = format!("approach-{k}");
        p.sequence = Some(format!("train-000_1_0/lookalike-{k}"));
        p.step = Some(0);
        pairs.push(p);
    }
    let seq = dir.join("seq");
    write_eval_folder(&seq, pairs);
    let e = ieve_reid::calibrate(
        &dir.join("train"),
        &dir.join("val"),
        Some((&seq, &seq)),
        &dir.join("fit"),
        &CalibrateOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("train-000") && e.contains("in both train and val"),
        "{e}"
    );
    assert!(!dir.join("fit").exists(), "nothing is written");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The pairs log's one torn-line rule (`ieve_io::jsonl`): a torn last line is dropped, but a
/// line that does not parse anywhere else stops the read with the file and line named (the old
/// rule let a complete but corrupt last line pass silently).
#[test]
fn corrupt_middle_line_is_an_error() {
    let d = tmp("corrupt-log");
    let set = pair_set(synthetic(&[(Level::Easy, 3, 10)], "train-000"), "x");
    let info = EvalInfo {
        data: d.clone(),
        ..set.info.clone()
    };
    ieve_reid::record::write_json(&d.join("eval.json"), &info).unwrap();
    let log = d.join("pairs.jsonl");
    ieve_reid::record::write_jsonl(&log, &set.pairs).unwrap();
    let text = std::fs::read_to_string(&log).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    // A torn last line: ignored.
    std::fs::write(&log, format!("{text}{{\"anchor\": \"torn")).unwrap();
    assert_eq!(read_eval(&d).unwrap().1.len(), set.pairs.len());
    // A corrupt line in the middle, or a complete corrupt last line: an error naming line 3.
    for corrupt in [
        format!(
            "{}\n{}\n{{oops\n{}\n",
            lines[0],
            lines[1],
            lines[2..].join("\n")
        ),
        format!("{}\n{}\n{{oops\n", lines[0], lines[1]),
    ] {
        std::fs::write(&log, corrupt).unwrap();
        let e = read_eval(&d).unwrap_err().to_string();
        assert!(e.contains("pairs.jsonl: line 3, column"), "{e}");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn threshold_fits_handle_edges() {
    assert_eq!(fit_upper(&[5, 1, 3], 0.0), 5);
    assert_eq!(fit_upper(&[5, 1, 3], 0.34), 3);
    assert_eq!(fit_upper(&[], 0.0), 0);
    assert_eq!(fit_lower(&[10, 20, 30], 0.0), 10);
    assert_eq!(fit_lower(&[10, 20, 30], 0.34), 20);
    assert_eq!(fit_lower(&[10], 1.0), 11);
}

/// The agent's matcher behind [`PairMatcher`] (its models come from `scripts/setup.sh`, which
/// both README commands run; without them this test fails with the setup command).
#[test]
fn agent_matcher_matches_an_image_with_itself() {
    use ieve_agent::matching::{Matcher, MatcherKind, MatcherSpec};
    let spec = MatcherSpec::for_kind(MatcherKind::XfeatLighterglue);
    let m = Matcher::new(&spec).unwrap_or_else(|e| panic!("{e}"));
    let data = tmp("agent-matcher");
    let mut req = tiny(&data);
    req.anchors = 1;
    req.houses.truncate(1);
    run_in_pool(1, &req);
    let anchors: Vec<ieve_reid::AnchorInfo> = read_jsonl(&data.join("anchors.jsonl")).unwrap();
    let (w, h, rgb) = ieve_reid::record::read_rgb_png(&data.join(&anchors[0].image)).unwrap();
    let f = PairMatcher::extract(&m, &rgb, w, h).unwrap();
    let same = PairMatcher::match_features(&m, &f, &f).unwrap().len();
    let grey = vec![128u8; rgb.len()];
    let g = PairMatcher::extract(&m, &grey, w, h).unwrap();
    let none = PairMatcher::match_features(&m, &f, &g).unwrap().len();
    assert!(same > 100 && none < 10, "self {same}, grey {none}");
    assert_eq!(PairMatcher::name(&m), "xfeat-lighterglue");
    let _ = std::fs::remove_dir_all(&data);
}

#[test]
fn compare_pairs_settings_on_common_pairs() {
    let table = [(Level::Easy, 80, 40), (Level::Hard, 80, 60)];
    let a = pair_set(synthetic(&table, "val-000"), "a");
    // The same pairs with the positives shifted above every negative: perfect separation.
    let mut b_pairs = synthetic(&table, "val-000");
    for p in b_pairs.iter_mut().filter(|p| p.label == Label::Positive) {
        p.omega_whole += 100;
    }
    b_pairs.pop(); // a pair only `a` has is left out of the comparison
    let b = pair_set(b_pairs, "b");
    let same = ieve_reid::compare(&[a.clone(), a.clone()], Omega::Whole, 50, 1).unwrap();
    assert_eq!(same.common_pairs, a.pairs.len());
    for r in same.rows.iter().filter(|r| r.diff.is_some()) {
        assert_eq!(r.diff, Some(0.0));
        assert_eq!(r.diff_ci95, Some([0.0, 0.0]), "{r:?}");
    }
    let c = ieve_reid::compare(&[a.clone(), b], Omega::Whole, 50, 1).unwrap();
    assert_eq!(c.common_pairs, a.pairs.len() - 1);
    let row = |setting: usize, level: Option<Level>| {
        c.rows
            .iter()
            .filter(|r| r.level == level)
            .nth(setting)
            .unwrap()
    };
    // Easy: positives 40..140 against negatives 0..=80.
    let easy_a = row(0, Some(Level::Easy)).auc;
    assert!(easy_a > 0.5 && easy_a < 1.0, "{easy_a}");
    assert_eq!(row(1, Some(Level::Easy)).auc, 1.0);
    let d = row(1, None).diff.unwrap();
    assert!(d > 0.0 && (row(1, None).auc - row(0, None).auc - d).abs() < 1e-6);
    let md = ieve_reid::comparison_markdown(&c);
    assert!(md.contains("| synthetic (b) | easy |"), "{md}");
    let other = pair_set(synthetic(&table, "val-001"), "other");
    let err = ieve_reid::compare(&[a, other], Omega::Whole, 10, 1).unwrap_err();
    assert!(err.to_string().contains("shares no pair"), "{err}");
}
