//! CPU side of the material textures: resampling every texture to one square power-of-two size
//! and building the full mip chain, filtered in linear light and stored as sRGB RGBA8.

use std::sync::OnceLock;

use ieve_scenes::Texture;

use super::RenderError;

/// sRGB byte → linear [0, 1].
fn decode_table() -> &'static [f32; 256] {
    static TABLE: OnceLock<[f32; 256]> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t = [0.0; 256];
        for (i, v) in t.iter_mut().enumerate() {
            let c = i as f32 / 255.0;
            *v = if c <= 0.04045 {
                c / 12.92
            } else {
                ((c + 0.055) / 1.055).powf(2.4)
            };
        }
        t
    })
}

const ENCODE_STEPS: usize = 1 << 14;

/// Linear [0, 1] quantised to 14 bits → sRGB byte.
fn encode_table() -> &'static [u8] {
    static TABLE: OnceLock<Vec<u8>> = OnceLock::new();
    TABLE.get_or_init(|| {
        (0..=ENCODE_STEPS)
            .map(|i| {
                let l = i as f32 / ENCODE_STEPS as f32;
                let c = if l <= 0.003_130_8 {
                    l * 12.92
                } else {
                    1.055 * l.powf(1.0 / 2.4) - 0.055
                };
                (c * 255.0 + 0.5).clamp(0.0, 255.0) as u8
            })
            .collect()
    })
}

fn encode(l: f32) -> u8 {
    encode_table()[(l.clamp(0.0, 1.0) * ENCODE_STEPS as f32 + 0.5) as usize]
}

/// The common layer size: the largest side among the textures, rounded up to a power of two,
/// capped at `max_size_px` (itself rounded down to a power of two); at least 4.
pub(crate) fn layer_size(textures: &[Texture], max_size_px: u32) -> u32 {
    let largest = textures
        .iter()
        .map(|t| t.width.max(t.height))
        .max()
        .unwrap_or(4)
        .max(4);
    let cap = if max_size_px.is_power_of_two() {
        max_size_px
    } else {
        max_size_px.next_power_of_two() / 2
    }
    .max(4);
    largest.next_power_of_two().min(cap)
}

/// Number of mip levels of a square `size` (down to 1×1).
pub(crate) fn mip_count(size: u32) -> u32 {
    32 - size.max(1).leading_zeros()
}

/// One linear RGBA image.
struct Linear {
    width: usize,
    height: usize,
    rgba: Vec<[f32; 4]>,
}

/// Weights of a 1-D resampling from `src` to `dst` samples on a repeating (wrapping) axis:
/// area averaging when shrinking, linear interpolation when growing.
fn weights(src: usize, dst: usize) -> Vec<Vec<(usize, f32)>> {
    let scale = src as f64 / dst as f64;
    (0..dst)
        .map(|o| {
            if src == dst {
                vec![(o, 1.0)]
            } else if scale > 1.0 {
                // Output sample o covers source interval [o*scale, (o+1)*scale).
                let (a, b) = (o as f64 * scale, (o + 1) as f64 * scale);
                let mut w = Vec::new();
                let mut i = a.floor() as usize;
                while (i as f64) < b {
                    let cover = (b.min(i as f64 + 1.0) - a.max(i as f64)).max(0.0);
                    if cover > 0.0 {
                        w.push((i.min(src - 1), (cover / scale) as f32));
                    }
                    i += 1;
                }
                w
            } else {
                let x = (o as f64 + 0.5) * scale - 0.5;
                let x0 = x.floor();
                let t = (x - x0) as f32;
                let i0 = (x0 as i64).rem_euclid(src as i64) as usize;
                let i1 = (x0 as i64 + 1).rem_euclid(src as i64) as usize;
                vec![(i0, 1.0 - t), (i1, t)]
            }
        })
        .collect()
}

fn resample(img: &Linear, width: usize, height: usize) -> Linear {
    let wx = weights(img.width, width);
    let wy = weights(img.height, height);
    let mut rows = vec![[0.0f32; 4]; width * img.height];
    for y in 0..img.height {
        for (x, ws) in wx.iter().enumerate() {
            let mut acc = [0.0f32; 4];
            for &(i, w) in ws {
                let p = img.rgba[y * img.width + i];
                for k in 0..4 {
                    acc[k] += p[k] * w;
                }
            }
            rows[y * width + x] = acc;
        }
    }
    let mut out = vec![[0.0f32; 4]; width * height];
    for (y, ws) in wy.iter().enumerate() {
        for x in 0..width {
            let mut acc = [0.0f32; 4];
            for &(i, w) in ws {
                let p = rows[i * width + x];
                for k in 0..4 {
                    acc[k] += p[k] * w;
                }
            }
            out[y * width + x] = acc;
        }
    }
    Linear {
        width,
        height,
        rgba: out,
    }
}

fn halve(img: &Linear) -> Linear {
    let (w, h) = ((img.width / 2).max(1), (img.height / 2).max(1));
    let mut out = vec![[0.0f32; 4]; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut acc = [0.0f32; 4];
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let sx = (2 * x + dx).min(img.width - 1);
                let sy = (2 * y + dy).min(img.height - 1);
                let p = img.rgba[sy * img.width + sx];
                for k in 0..4 {
                    acc[k] += p[k] * 0.25;
                }
            }
            out[y * w + x] = acc;
        }
    }
    Linear {
        width: w,
        height: h,
        rgba: out,
    }
}

fn to_srgb8(img: &Linear) -> Vec<u8> {
    let mut out = Vec::with_capacity(img.rgba.len() * 4);
    for p in &img.rgba {
        out.extend_from_slice(&[
            encode(p[0]),
            encode(p[1]),
            encode(p[2]),
            (p[3].clamp(0.0, 1.0) * 255.0 + 0.5) as u8,
        ]);
    }
    out
}

/// The mip chain (level 0 first) of `texture` resampled to `size`×`size`, sRGB RGBA8.
pub(crate) fn mip_chain(
    texture: &Texture,
    index: usize,
    size: u32,
) -> Result<Vec<Vec<u8>>, RenderError> {
    let (w, h) = (texture.width as usize, texture.height as usize);
    if w == 0 || h == 0 || texture.rgba.len() != w * h * 4 {
        return Err(RenderError::InvalidScene(format!(
            "texture {index} is {}×{} px but holds {} bytes (expected {})",
            texture.width,
            texture.height,
            texture.rgba.len(),
            w * h * 4
        )));
    }
    let table = decode_table();
    let src = Linear {
        width: w,
        height: h,
        rgba: texture
            .rgba
            .chunks_exact(4)
            .map(|p| {
                [
                    table[p[0] as usize],
                    table[p[1] as usize],
                    table[p[2] as usize],
                    p[3] as f32 / 255.0,
                ]
            })
            .collect(),
    };
    let size = size as usize;
    let mut level = if (w, h) == (size, size) {
        src
    } else {
        resample(&src, size, size)
    };
    let mut chain = vec![to_srgb8(&level)];
    while level.width > 1 {
        level = halve(&level);
        chain.push(to_srgb8(&level));
    }
    Ok(chain)
}

/// A plain white texture for scenes without textures.
pub(crate) fn white(size: u32) -> Texture {
    Texture {
        width: size,
        height: size,
        rgba: vec![255; (size * size * 4) as usize],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_and_levels() {
        let t = |w, h| Texture {
            width: w,
            height: h,
            rgba: vec![0; (w * h * 4) as usize],
        };
        assert_eq!(layer_size(&[t(300, 100)], 512), 512);
        assert_eq!(layer_size(&[t(300, 100)], 256), 256);
        assert_eq!(layer_size(&[t(8, 8), t(64, 2)], 1000), 64);
        assert_eq!(layer_size(&[], 512), 4);
        assert_eq!(mip_count(256), 9);
        assert_eq!(mip_count(1), 1);
    }

    #[test]
    fn chain_preserves_flat_colour_and_averages_in_linear_light() {
        let flat = Texture {
            width: 3,
            height: 5,
            rgba: [200u8, 100, 50, 255].repeat(15),
        };
        let chain = mip_chain(&flat, 0, 8).expect("valid");
        assert_eq!(chain.len(), 4);
        assert_eq!(chain[0].len(), 8 * 8 * 4);
        for level in &chain {
            for p in level.chunks_exact(4) {
                for (got, want) in p.iter().zip([200u8, 100, 50, 255]) {
                    assert!(got.abs_diff(want) <= 1, "{p:?}");
                }
            }
        }
        // Black and white checker: the 1×1 level is mid-grey in linear light (sRGB ≈ 188).
        let checker = Texture {
            width: 2,
            height: 2,
            rgba: [[0u8, 0, 0, 255], [255, 255, 255, 255]].repeat(2).concat(),
        };
        let chain = mip_chain(&checker, 0, 2).expect("valid");
        assert!(chain[1][0].abs_diff(188) <= 1, "{:?}", chain[1]);
        assert!(
            mip_chain(
                &Texture {
                    width: 2,
                    height: 2,
                    rgba: vec![]
                },
                3,
                2
            )
            .is_err()
        );
    }
}
