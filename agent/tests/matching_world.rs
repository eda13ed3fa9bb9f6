//! The matchers on renders of our own world: pairs of goal views of the same instance
//! (0.5–1.5 m apart) get more whole-image matches — what the agent's ω counts — than pairs of a
//! goal view and a view of a look-alike of the same category, as a rank statistic over many
//! pairs (the AUC of ω, the quantity `ieve reid evaluate` reports).
//!
//! Single pairs decide nothing in this world: after the smoke episodes were regenerated
//! (issue 21) the pair of a chair's views nearest 1 m apart got 38 matches and a look-alike
//! view 61, because the views share the room behind the chairs. Since issue 15 (baked light,
//! yarn-dyed fabrics, identical sets) the smoke houses hold no three chairs of one house; the
//! pair is two couches of one style in smoke-000 (since the windows and the board-by-board
//! floors; before, smoke-001). Whole-image and on-object counts are printed.

use glam::{Mat4, Quat, Vec3};
use ieve_agent::matching::{Features, Matcher, MatcherKind, MatcherSpec};
use ieve_scenes::gltf_io::load_scene;
use ieve_sim::episode::{EpisodeDataset, ImageGoal};
use ieve_sim::render::{CameraSpec, GpuScene, Renderer, RendererOptions};

fn repo(p: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(p)
}

/// A rendered view: RGB and instance ids.
type View = (Vec<u8>, Vec<u32>);

fn render(renderer: &mut Renderer, gpu: &GpuScene, view: &ImageGoal) -> View {
    let camera = CameraSpec {
        width_px: 512,
        height_px: 512,
        ..CameraSpec::goal(view.hfov)
    };
    let pose = Mat4::from_rotation_translation(
        Quat::from_array(view.rotation).normalize(),
        Vec3::from_array(view.position),
    );
    let f = renderer.render(gpu, &camera, pose, true).unwrap();
    (f.rgb.unwrap(), f.instance)
}

fn extract(m: &Matcher, rgb: &[u8]) -> Features {
    m.extract(rgb, 512, 512).unwrap()
}

/// The probability that a positive's count beats a negative's (ties count half).
fn auc(pos: &[usize], neg: &[usize]) -> f64 {
    let mut wins = 0.0;
    for p in pos {
        for n in neg {
            wins += if p > n {
                1.0
            } else if p == n {
                0.5
            } else {
                0.0
            };
        }
    }
    wins / (pos.len() * neg.len()) as f64
}

#[test]
fn same_instance_beats_look_alikes() {
    let data = EpisodeDataset::read(repo("scenes/smoke/episodes/smoke")).unwrap();
    let scene = load_scene(&repo("scenes/smoke/smoke-000.glb")).unwrap();
    let mut renderer = Renderer::new(&RendererOptions::default()).unwrap();
    let gpu = renderer.upload(&scene).unwrap();
    // Two armless couches of one house (a 4-seat and a loveseat) in other fabrics.
    let goal = |id: u32| &data.goals[&format!("smoke-000_{id}")];
    let target = goal(7);
    assert_eq!(target.object_category, "sofa");
    let views: Vec<(Vec3, View)> = target
        .image_goals
        .iter()
        .map(|v| (Vec3::from_array(v.position), render(&mut renderer, &gpu, v)))
        .collect();
    // Anchors: the first 4 views; positives: their partners 0.5–1.5 m away.
    let anchors: Vec<usize> = (0..views.len().min(4)).collect();
    let positives: Vec<(usize, usize)> = anchors
        .iter()
        .flat_map(|&a| {
            let views = &views;
            (0..views.len())
                .filter(move |&b| b != a && (0.5..=1.5).contains(&views[a].0.distance(views[b].0)))
                .map(move |b| (a, b))
        })
        .collect();
    assert!(positives.len() >= 3, "{} positive pairs", positives.len());
    // Negatives: the look-alike's first 8 goal views without the target in them.
    let others: Vec<(u32, View)> = [8u32]
        .iter()
        .flat_map(|&id| {
            assert_eq!(goal(id).object_category, "sofa");
            goal(id)
                .image_goals
                .iter()
                .map(|v| render(&mut renderer, &gpu, v))
                .filter(|(_, ids)| !ids.contains(&target.object_id))
                .take(8)
                .map(move |v| (id, v))
                .collect::<Vec<_>>()
        })
        .collect();
    assert!(others.len() >= 6, "{} look-alike views", others.len());
    // Matches from a keypoint on the target in the anchor to one on `id` in the other view.
    let on = |ids: &[u32], f: &Features, k: u32, id: u32| {
        let [x, y] = f.keypoints_px[k as usize];
        let (x, y) = ((x.round() as usize).min(511), (y.round() as usize).min(511));
        ids[y * 512 + x] == id
    };
    for kind in MatcherKind::ALL {
        let m = Matcher::new(&MatcherSpec::for_kind(kind)).unwrap_or_else(|e| panic!("{e}"));
        let feats: Vec<Features> = views.iter().map(|(_, v)| extract(&m, &v.0)).collect();
        let other_feats: Vec<Features> = others.iter().map(|(_, v)| extract(&m, &v.0)).collect();
        // (whole image, on the objects)
        let count = |a: usize, fb: &Features, ids: &[u32], id: u32| {
            let all = m.match_features(&feats[a], fb).unwrap();
            let object = all
                .pairs
                .iter()
                .filter(|[i, j]| {
                    on(&views[a].1.1, &feats[a], *i, target.object_id) && on(ids, fb, *j, id)
                })
                .count();
            (all.len(), object)
        };
        let pos: Vec<(usize, usize)> = positives
            .iter()
            .map(|&(a, b)| count(a, &feats[b], &views[b].1.1, target.object_id))
            .collect();
        let neg: Vec<(usize, usize)> = anchors
            .iter()
            .flat_map(|&a| {
                others
                    .iter()
                    .zip(&other_feats)
                    .map(|((id, v), fb)| count(a, fb, &v.1, *id))
                    .collect::<Vec<_>>()
            })
            .collect();
        let whole = |v: &[(usize, usize)]| v.iter().map(|c| c.0).collect::<Vec<_>>();
        let a = auc(&whole(&pos), &whole(&neg));
        println!(
            "{kind}: AUC of whole-image matches {a:.3} over {} same-instance and {} look-alike \
             pairs; (whole image, on the objects): same {pos:?}, look-alikes {neg:?}",
            pos.len(),
            neg.len()
        );
        assert!(
            a >= 0.75,
            "{kind}: AUC {a:.3}: same {pos:?}, look-alikes {neg:?}"
        );
    }
}
