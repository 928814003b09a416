//! Image comparison for tests: CPU against GPU, output against golden images.

use image::{Rgba, RgbaImage};

use super::OutputError;

/// How much two images differ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DiffStats {
    /// Fraction of pixels whose four channels are all equal (1 for identical images).
    pub identical_fraction: f64,
    /// Largest absolute difference of any channel of any pixel.
    pub max_channel_diff: u8,
    /// Number of pixels with any channel different.
    pub differing_pixels: usize,
}

/// Compares two equally sized images. The returned picture shows identical pixels as a
/// dimmed grey copy of `a` and differing pixels in red, brighter the larger their largest
/// channel difference (any difference is at least half bright, so single steps show).
///
/// # Errors
/// [`OutputError::SizeMismatch`] when the sizes differ.
pub fn diff_image(a: &RgbaImage, b: &RgbaImage) -> Result<(RgbaImage, DiffStats), OutputError> {
    if a.dimensions() != b.dimensions() {
        return Err(OutputError::SizeMismatch {
            a_width: a.width(),
            a_height: a.height(),
            b_width: b.width(),
            b_height: b.height(),
        });
    }
    let mut picture = RgbaImage::new(a.width(), a.height());
    let mut differing = 0usize;
    let mut max_diff = 0u8;
    for ((pa, pb), out) in a.pixels().zip(b.pixels()).zip(picture.pixels_mut()) {
        let diff = (0..4).map(|c| pa[c].abs_diff(pb[c])).max().unwrap_or(0);
        max_diff = max_diff.max(diff);
        *out = if diff == 0 {
            let grey = ((u16::from(pa[0]) + u16::from(pa[1]) + u16::from(pa[2])) / 12) as u8;
            Rgba([grey, grey, grey, 255])
        } else {
            differing += 1;
            Rgba([128 + diff / 2, 0, 0, 255])
        };
    }
    let pixels = (a.width() as usize * a.height() as usize).max(1);
    let identical = a.width() as usize * a.height() as usize - differing;
    Ok((
        picture,
        DiffStats {
            identical_fraction: identical as f64 / pixels as f64,
            max_channel_diff: max_diff,
            differing_pixels: differing,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_differences() {
        let a = RgbaImage::from_pixel(4, 2, Rgba([10, 20, 30, 255]));
        let mut b = a.clone();
        b.put_pixel(1, 1, Rgba([10, 27, 30, 255]));
        let (picture, stats) = diff_image(&a, &b).unwrap();
        assert_eq!(stats.differing_pixels, 1);
        assert_eq!(stats.max_channel_diff, 7);
        assert_eq!(stats.identical_fraction, 7.0 / 8.0);
        assert_eq!(picture.get_pixel(1, 1)[0], 131);
        let (_, same) = diff_image(&a, &a).unwrap();
        assert_eq!(same.identical_fraction, 1.0);
        assert!(diff_image(&a, &RgbaImage::new(2, 2)).is_err());
    }
}
