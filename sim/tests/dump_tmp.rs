mod support;
use ieve_sim::CameraSpec;
use support::*;
#[test]
fn dump() {
    let mut r = renderer();
    let scene = r.upload(&house()).unwrap();
    let poses = house_poses();
    for (k, i) in [0usize, 5, 30, 100, 150, 160, 170].into_iter().enumerate() {
        let cam = if k == 3 { CameraSpec::goal(100.0) } else { CameraSpec::agent() };
        let f = r.render(&scene, &cam, poses[i], true).unwrap();
        let mut out = format!("P6\n{} {}\n255\n", f.width, f.height).into_bytes();
        out.extend_from_slice(f.rgb.as_ref().unwrap());
        std::fs::write(format!("/tmp/dump_{k}_rgb.ppm"), out).unwrap();
        let mut out = format!("P6\n{} {}\n255\n", f.width, f.height).into_bytes();
        for (d, id) in f.depth_m.iter().zip(&f.instance) {
            let g = ((d - 0.5) / 4.5 * 255.0) as u8;
            let c = if *id == 0 { [g, g, g] } else { [((id * 67) % 255) as u8, ((id * 131) % 255) as u8, g] };
            out.extend_from_slice(&c);
        }
        std::fs::write(format!("/tmp/dump_{k}_d.ppm"), out).unwrap();
        eprintln!("{k}: drawn {}", f.drawn_triangles);
    }
    eprintln!("total {}", scene.triangle_count());
}
#[test]
#[ignore]
fn spin() {
    let mut r = renderer();
    let scene = r.upload(&house()).unwrap();
    let poses = house_poses();
    let rgb = std::env::var("SPIN_RGB").map_or(true, |v| v == "1");
    let cam = CameraSpec::agent();
    let t = std::time::Instant::now();
    let mut n = 0;
    while t.elapsed().as_secs_f64() < 8.0 {
        let mut f = ieve_sim::Frame::default(); for p in &poses { r.render_into(&scene, &cam, *p, rgb, &mut f).unwrap(); n += 1; }
    }
    eprintln!("fps {}", n as f64 / t.elapsed().as_secs_f64());
}
