//! Writing a rendered frame for people and for numpy: `rgb.png`, `depth.png` (colour-mapped),
//! `depth.npy` (metres, float32, H×W), `instance.png` (a colour per id) and `semantic.png`
//! (a colour per goal category; other instances grey, nothing black).

use std::path::Path;

use anyhow::{Context, Result};
use ieve_scenes::Category;
use ieve_sim::render::{CameraSpec, Frame};

use ieve_io::write_atomic;

fn png(path: &Path, w: u32, h: u32, rgb: Vec<u8>) -> Result<()> {
    Ok(ieve_io::png::write(
        path,
        w,
        h,
        ieve_io::png::Pixels::Rgb8(&rgb),
    )?)
}

/// A float32 array of shape (h, w) in NumPy's `.npy` format (version 1.0, little endian).
pub fn npy_f32(h: u32, w: u32, data: &[f32]) -> Vec<u8> {
    let mut header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': ({h}, {w}), }}");
    // Magic (6) + version (2) + length (2) + header + '\n' is a multiple of 64.
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + data.len() * 4);
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for v in data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// Turbo-like colour map for t in [0, 1] (near = warm red ... far = blue).
fn colormap(t: f32) -> [u8; 3] {
    let stops: [(f32, [f32; 3]); 5] = [
        (0.0, [0.80, 0.10, 0.10]),
        (0.25, [0.98, 0.60, 0.10]),
        (0.5, [0.95, 0.95, 0.30]),
        (0.75, [0.20, 0.75, 0.80]),
        (1.0, [0.15, 0.20, 0.60]),
    ];
    let t = t.clamp(0.0, 1.0);
    for w in stops.windows(2) {
        let ((t0, c0), (t1, c1)) = (w[0], w[1]);
        if t <= t1 {
            let f = (t - t0) / (t1 - t0);
            return [0, 1, 2].map(|k| ((c0[k] + (c1[k] - c0[k]) * f) * 255.0).round() as u8);
        }
    }
    [38, 51, 153]
}

/// A stable, well-spread colour for an instance id (0 = black).
pub fn instance_color(id: u32) -> [u8; 3] {
    if id == 0 {
        return [0, 0, 0];
    }
    let mut x = id.wrapping_mul(0x9E37_79B9) ^ 0x5bd1_e995;
    x ^= x >> 15;
    x = x.wrapping_mul(0x2c1b_3c6d);
    x ^= x >> 12;
    [
        64 + (x & 0xBF) as u8,
        64 + ((x >> 8) & 0xBF) as u8,
        64 + ((x >> 16) & 0xBF) as u8,
    ]
}

/// Writes the five images of a frame into `dir`.
pub fn write_frame(
    dir: &Path,
    frame: &Frame,
    camera: &CameraSpec,
    categories: &[Option<Category>],
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let (w, h) = (frame.width, frame.height);
    if let Some(rgb) = &frame.rgb {
        png(&dir.join("rgb.png"), w, h, rgb.clone())?;
    }
    let span = (camera.depth_max_m - camera.depth_min_m).max(1e-6);
    let depth_rgb: Vec<u8> = frame
        .depth_m
        .iter()
        .flat_map(|d| colormap((d - camera.depth_min_m) / span))
        .collect();
    png(&dir.join("depth.png"), w, h, depth_rgb)?;
    write_atomic(&dir.join("depth.npy"), &npy_f32(h, w, &frame.depth_m))?;
    let inst_rgb: Vec<u8> = frame
        .instance
        .iter()
        .flat_map(|&i| instance_color(i))
        .collect();
    png(&dir.join("instance.png"), w, h, inst_rgb)?;
    let sem_rgb: Vec<u8> = frame
        .instance
        .iter()
        .flat_map(|&i| match categories.get(i as usize) {
            _ if i == 0 => [0, 0, 0],
            Some(Some(c)) => c.color(),
            _ => [110, 110, 110],
        })
        .collect();
    png(&dir.join("semantic.png"), w, h, sem_rgb)?;
    Ok(())
}
