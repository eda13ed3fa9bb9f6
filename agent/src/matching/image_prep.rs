//! RGB8 images to the networks' float input: resize (bilinear, half-pixel centres, as
//! `F.interpolate(align_corners=False)`) to a size multiple, scale to [0, 1], planar CHW.

use super::MAX_INPUT_PIXELS;
use crate::onnx::OnnxError;

/// The network input size for an image of `w`×`h` scaled by `scale`, rounded to `multiple`;
/// refused (naming `input_scale`) over [`MAX_INPUT_PIXELS`], before anything is allocated.
pub fn input_size(w: u32, h: u32, scale: f32, multiple: u32) -> Result<(u32, u32), OnnxError> {
    if !(scale.is_finite() && scale > 0.0) {
        return Err(OnnxError::BadInput(format!(
            "input_scale {scale} must be > 0"
        )));
    }
    let round = |v: u32| {
        let units = (v as f32 * scale / multiple as f32).round() as u64;
        units
            .saturating_mul(u64::from(multiple))
            .max(u64::from(multiple))
    };
    let (iw, ih) = (round(w), round(h));
    if iw.saturating_mul(ih) > MAX_INPUT_PIXELS {
        return Err(OnnxError::BadInput(format!(
            "input_scale = {scale}: a {w}×{h} image becomes a {iw}×{ih} input, over the \
             {MAX_INPUT_PIXELS} pixels (2048²) an extractor takes"
        )));
    }
    Ok((iw as u32, ih as u32))
}

/// Planar CHW floats in [0, 1] of `rgb` (`w`×`h`, RGB8 rows) resampled to `ow`×`oh`.
pub fn to_chw(rgb: &[u8], w: u32, h: u32, ow: u32, oh: u32) -> Result<Vec<f32>, OnnxError> {
    let (w, h, ow, oh) = (w as usize, h as usize, ow as usize, oh as usize);
    if rgb.len() != w * h * 3 {
        return Err(OnnxError::BadInput(format!(
            "RGB buffer of {} bytes for a {w}x{h} image (expected {})",
            rgb.len(),
            w * h * 3
        )));
    }
    let mut out = vec![0f32; 3 * ow * oh];
    let plane = ow * oh;
    if ow == w && oh == h {
        for (i, px) in rgb.chunks_exact(3).enumerate() {
            for c in 0..3 {
                out[c * plane + i] = px[c] as f32 / 255.0;
            }
        }
        return Ok(out);
    }
    let sx = w as f32 / ow as f32;
    let sy = h as f32 / oh as f32;
    let taps = |o: usize, s: f32, n: usize| {
        let f = ((o as f32 + 0.5) * s - 0.5).max(0.0);
        let i0 = (f.floor() as usize).min(n - 1);
        let i1 = (i0 + 1).min(n - 1);
        (i0, i1, f - i0 as f32)
    };
    for y in 0..oh {
        let (y0, y1, fy) = taps(y, sy, h);
        for x in 0..ow {
            let (x0, x1, fx) = taps(x, sx, w);
            for c in 0..3 {
                let p = |yy: usize, xx: usize| rgb[(yy * w + xx) * 3 + c] as f32;
                let top = p(y0, x0) * (1.0 - fx) + p(y0, x1) * fx;
                let bot = p(y1, x0) * (1.0 - fx) + p(y1, x1) * fx;
                out[c * plane + y * ow + x] = (top * (1.0 - fy) + bot * fy) / 255.0;
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_round_to_the_multiple() {
        assert_eq!(input_size(480, 640, 1.0, 16).unwrap(), (480, 640));
        assert_eq!(input_size(480, 640, 0.5, 32).unwrap(), (256, 320));
        assert!(input_size(480, 640, 0.0, 16).is_err());
        // The largest input passes; one more row of units, or a scale that would take tens of
        // gigabytes, is refused naming the field.
        assert_eq!(input_size(512, 512, 4.0, 32).unwrap(), (2048, 2048));
        for scale in [4.1, 100.0, 1e12] {
            let e = input_size(512, 512, scale, 32).unwrap_err().to_string();
            assert!(e.contains("input_scale"), "{e}");
        }
    }

    #[test]
    fn resampling_keeps_a_constant_image_and_checks_the_buffer() {
        let rgb = vec![51u8; 8 * 6 * 3];
        let out = to_chw(&rgb, 8, 6, 4, 3).unwrap();
        assert!(out.iter().all(|v| (v - 0.2).abs() < 1e-6));
        assert!(to_chw(&rgb[1..], 8, 6, 4, 3).is_err());
    }
}
