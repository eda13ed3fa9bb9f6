//! The matchers on renders of our own world: the same instance seen from two of its goal
//! viewpoints gets clearly more matches than a look-alike instance of the same category.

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

fn render(renderer: &mut Renderer, gpu: &GpuScene, view: &ImageGoal) -> (Vec<u8>, Vec<u32>) {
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

#[test]
fn same_instance_beats_look_alikes() {
    let data = EpisodeDataset::read(repo("scenes/smoke/episodes/smoke")).unwrap();
    let scene = load_scene(&repo("scenes/smoke/smoke-001.glb")).unwrap();
    let mut renderer = Renderer::new(&RendererOptions::default()).unwrap();
    let gpu = renderer.upload(&scene).unwrap();
    // three chairs of one house: 6 and 7 are look-alikes of the same family in smoke-001
    let goal = |id: u32| &data.goals[&format!("smoke-001_{id}")];
    let target = goal(6);
    assert_eq!(target.object_category, "chair");
    let views = &target.image_goals;
    // two goal views of the target about a metre apart
    let (mut i, mut j, mut best) = (0, 0, f32::INFINITY);
    for a in 0..views.len() {
        for b in a + 1..views.len() {
            let d =
                Vec3::from_array(views[a].position).distance(Vec3::from_array(views[b].position));
            if (d - 1.0).abs() < (best - 1.0).abs() {
                (i, j, best) = (a, b, d);
            }
        }
    }
    let (anchor, _) = render(&mut renderer, &gpu, &views[i]);
    let (same, _) = render(&mut renderer, &gpu, &views[j]);
    // each look-alike's first goal view in which the target is not visible
    let others: Vec<Vec<u8>> = [7u32, 16]
        .iter()
        .map(|&id| {
            assert_eq!(goal(id).object_category, "chair");
            goal(id)
                .image_goals
                .iter()
                .map(|v| render(&mut renderer, &gpu, v))
                .find(|(_, ids)| !ids.contains(&target.object_id))
                .expect("a view of the look-alike without the target")
                .0
        })
        .collect();
    for kind in MatcherKind::ALL {
        let m = Matcher::new(&MatcherSpec::for_kind(kind)).unwrap_or_else(|e| panic!("{e}"));
        let fa = extract(&m, &anchor);
        let n_same = m.match_features(&fa, &extract(&m, &same)).unwrap().len();
        let n_other: Vec<usize> = others
            .iter()
            .map(|o| m.match_features(&fa, &extract(&m, o)).unwrap().len())
            .collect();
        println!(
            "{kind}: same instance {n_same} matches ({best:.2} m apart), look-alikes {n_other:?}"
        );
        let worst = *n_other.iter().max().unwrap();
        assert!(
            n_same >= 2 * worst.max(5),
            "{kind}: same instance {n_same} matches, look-alikes {n_other:?}"
        );
    }
}
