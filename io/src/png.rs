//! PNG files: pixels encoded and written atomically ([`write_atomic`]), the one PNG writer of
//! every crate (rendered frames, floor plans, the agent's map, re-ID views and masks, contact
//! sheets).

use std::path::Path;

use image::ImageEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};

use crate::{Error, ErrorKind, Result, write_atomic};

/// Pixels, row by row from the top-left.
#[derive(Clone, Copy, Debug)]
pub enum Pixels<'a> {
    /// 8-bit RGB, three bytes a pixel.
    Rgb8(&'a [u8]),
    /// 16-bit grey, one value a pixel (an instance mask).
    Gray16(&'a [u16]),
}

impl Pixels<'_> {
    /// Values a pixel takes in the slice.
    fn per_pixel(&self) -> usize {
        match self {
            Pixels::Rgb8(_) => 3,
            Pixels::Gray16(_) => 1,
        }
    }

    fn len(&self) -> usize {
        match self {
            Pixels::Rgb8(v) => v.len(),
            Pixels::Gray16(v) => v.len(),
        }
    }
}

/// `pixels` of a `width` × `height` image as PNG: fast compression, adaptive filtering (what
/// `image`'s `write_to` / `save` do, so the bytes are theirs). `path` is named in errors: a
/// slice whose length is not the image's, or an encoder error.
pub fn encode(path: &Path, width: u32, height: u32, pixels: Pixels<'_>) -> Result<Vec<u8>> {
    let fail = |message: String| Error::new(path, ErrorKind::Png(message));
    let want = width as usize * height as usize * pixels.per_pixel();
    if pixels.len() != want {
        return Err(fail(format!(
            "{} values for a {width}×{height} image, expected {want}",
            pixels.len()
        )));
    }
    let mut bytes = Vec::new();
    let encoder =
        PngEncoder::new_with_quality(&mut bytes, CompressionType::Fast, FilterType::Adaptive);
    let written = match pixels {
        Pixels::Rgb8(rgb) => {
            encoder.write_image(rgb, width, height, image::ExtendedColorType::Rgb8)
        }
        Pixels::Gray16(values) => {
            // `image` takes 16-bit samples as native-endian bytes (and writes them big endian).
            let native: Vec<u8> = values.iter().flat_map(|v| v.to_ne_bytes()).collect();
            encoder.write_image(&native, width, height, image::ExtendedColorType::L16)
        }
    };
    written.map_err(|e| fail(e.to_string()))?;
    Ok(bytes)
}

/// Writes `pixels` to `path` as PNG ([`encode`]), atomically ([`write_atomic`]: the parent
/// folder created, a temporary file renamed over `path`).
pub fn write(path: &Path, width: u32, height: u32, pixels: Pixels<'_>) -> Result<()> {
    write_atomic(path, &encode(path, width, height, pixels)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rgb_and_gray16_round_trip_and_match_image_s_own_encoder() {
        let d = crate::tests::temp_dir("png");
        let rgb: Vec<u8> = (0..4 * 3 * 3).map(|i| (i * 7) as u8).collect();
        let p = d.join("sub/rgb.png");
        write(&p, 4, 3, Pixels::Rgb8(&rgb)).unwrap();
        let bytes = std::fs::read(&p).unwrap();
        let mut theirs = Vec::new();
        image::RgbImage::from_raw(4, 3, rgb.clone())
            .unwrap()
            .write_to(
                &mut std::io::Cursor::new(&mut theirs),
                image::ImageFormat::Png,
            )
            .unwrap();
        assert_eq!(bytes, theirs);
        let back = image::load_from_memory(&bytes).unwrap().to_rgb8();
        assert_eq!(back.into_raw(), rgb);

        let ids: Vec<u16> = vec![0, 1, 300, 65535, 7, 9];
        let p = d.join("mask.png");
        write(&p, 3, 2, Pixels::Gray16(&ids)).unwrap();
        let back = image::open(&p).unwrap().to_luma16();
        assert_eq!(back.into_raw(), ids);
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_slice_of_the_wrong_size_is_an_error_naming_the_file_and_nothing_is_written() {
        let d = crate::tests::temp_dir("png-size");
        let p = d.join("short.png");
        let e = write(&p, 4, 4, Pixels::Rgb8(&[0; 5])).unwrap_err();
        let shown = e.to_string();
        assert!(
            shown.contains("short.png") && shown.contains("5 values for a 4×4 image"),
            "{shown}"
        );
        assert!(!p.exists());
        let _ = std::fs::remove_dir_all(&d);
    }
}
