//! Image metrics against ground truth: PSNR, SSIM and silhouette IoU.

use crate::image::Image;

/// PSNR in dB of the RGB channels, values in [0, 1]:
/// `10·log10(1 / MSE)`; ∞ for identical images (capped at 100 dB).
pub fn psnr(a: &Image, b: &Image) -> f64 {
    let mse = rgb_mse(a, b);
    if mse <= 1e-10 {
        100.0
    } else {
        -10.0 * mse.log10()
    }
}

/// Mean squared RGB error.
pub fn rgb_mse(a: &Image, b: &Image) -> f64 {
    assert_eq!((a.width, a.height), (b.width, b.height), "metrics need images of one size");
    let n = a.data.len() as f64 * 3.0;
    a.data.iter().zip(&b.data).map(|(p, q)| (0..3).map(|c| ((p[c] - q[c]) as f64).powi(2)).sum::<f64>()).sum::<f64>()
        / n
}

/// SSIM (Wang et al. 2004) on luma-free per-channel RGB, averaged: Gaussian
/// window 11×11, σ = 1.5, K₁ = 0.01, K₂ = 0.03, data range 1, valid window
/// positions only (the standard `skimage`/JaxNeRF setting). Images smaller
/// than the window use the largest odd window that fits.
pub fn ssim(a: &Image, b: &Image) -> f64 {
    assert_eq!((a.width, a.height), (b.width, b.height), "metrics need images of one size");
    let (w, h) = (a.width as usize, a.height as usize);
    let size = 11.min(w.min(h) | 1).min(w.min(h));
    let size = if size % 2 == 0 { size - 1 } else { size };
    let half = size / 2;
    let sigma = 1.5f64;
    let kernel: Vec<f64> =
        (0..size).map(|i| (-(((i as f64) - half as f64).powi(2)) / (2.0 * sigma * sigma)).exp()).collect();
    let ksum: f64 = kernel.iter().sum();
    let kernel: Vec<f64> = kernel.iter().map(|k| k / ksum).collect();
    let (c1, c2) = (0.01f64.powi(2), 0.03f64.powi(2));
    let mut total = 0.0;
    let mut count = 0usize;
    for ch in 0..3 {
        let x: Vec<f64> = a.data.iter().map(|p| p[ch] as f64).collect();
        let y: Vec<f64> = b.data.iter().map(|p| p[ch] as f64).collect();
        for cy in half..h - half {
            for cx in half..w - half {
                let (mut mx, mut my, mut xx, mut yy, mut xy) = (0.0, 0.0, 0.0, 0.0, 0.0);
                for (j, kj) in kernel.iter().enumerate() {
                    for (i, ki) in kernel.iter().enumerate() {
                        let k = kj * ki;
                        let idx = (cy + j - half) * w + cx + i - half;
                        let (u, v) = (x[idx], y[idx]);
                        mx += k * u;
                        my += k * v;
                        xx += k * u * u;
                        yy += k * v * v;
                        xy += k * u * v;
                    }
                }
                let (vx, vy, cxy) = (xx - mx * mx, yy - my * my, xy - mx * my);
                total += ((2.0 * mx * my + c1) * (2.0 * cxy + c2)) / ((mx * mx + my * my + c1) * (vx + vy + c2));
                count += 1;
            }
        }
    }
    total / count.max(1) as f64
}

/// IoU of the silhouettes `alpha > 0.5` of two images (1 when both empty).
pub fn silhouette_iou(a: &Image, b: &Image) -> f64 {
    assert_eq!((a.width, a.height), (b.width, b.height), "metrics need images of one size");
    let (mut inter, mut union) = (0usize, 0usize);
    for (p, q) in a.data.iter().zip(&b.data) {
        let (x, y) = (p[3] > 0.5, q[3] > 0.5);
        inter += usize::from(x && y);
        union += usize::from(x || y);
    }
    if union == 0 {
        1.0
    } else {
        inter as f64 / union as f64
    }
}

/// Width in pixels of the silhouette (`alpha > 0.5`): rightmost − leftmost + 1.
pub fn silhouette_width(a: &Image) -> u32 {
    let cols: Vec<u32> = (0..a.width).filter(|&x| (0..a.height).any(|y| a.at(x, y)[3] > 0.5)).collect();
    match (cols.first(), cols.last()) {
        (Some(l), Some(r)) => r - l + 1,
        _ => 0,
    }
}

/// The width ratio, the one definition every report uses: the narrowest
/// silhouette width over the widest, across views of a car taken all
/// around it (`rig::WIDTH_ANGLES` through `rig::framing_camera`, whose frame
/// leaves a margin, so that the widest view is not cut by the border). A
/// car is about half as wide from the front as from the side; a blob that
/// looks the same from everywhere scores 1. A car never touches the
/// frame; a field that does (a blob filling its bound) is measured as wide
/// as the frame, which it is at least. NaN when a view is empty.
pub fn width_ratio(views: &[Image]) -> f64 {
    let widths: Vec<u32> = views.iter().map(silhouette_width).collect();
    match (widths.iter().min(), widths.iter().max()) {
        (Some(&lo), Some(&hi)) if lo > 0 => lo as f64 / hi as f64,
        _ => f64::NAN,
    }
}

/// Mean colour of the silhouette (`alpha > 0.5`), or None when it is empty.
pub fn mean_foreground_colour(a: &Image) -> Option<[f64; 3]> {
    let fg: Vec<&[f32; 4]> = a.data.iter().filter(|p| p[3] > 0.5).collect();
    if fg.is_empty() {
        return None;
    }
    let n = fg.len() as f64;
    Some([0, 1, 2].map(|c| fg.iter().map(|p| p[c] as f64).sum::<f64>() / n))
}

/// The paper's colour signal (Sec. 2.11: "the model is able to learn to
/// match the color of the canonical view"): the Euclidean distance, in
/// linear RGB on [0, 1], between the mean silhouette colours of `a` and of
/// `canonical`. NaN when either silhouette is empty.
pub fn colour_error(a: &Image, canonical: &Image) -> f64 {
    match (mean_foreground_colour(a), mean_foreground_colour(canonical)) {
        (Some(x), Some(y)) => x.iter().zip(&y).map(|(p, q)| (p - q) * (p - q)).sum::<f64>().sqrt(),
        _ => f64::NAN,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `w`-pixel-wide opaque bar in a 10×10 frame, from column `x0`.
    fn bar(x0: u32, w: u32) -> Image {
        let mut a = Image::new(10, 10);
        for y in 3..6 {
            for x in x0..x0 + w {
                a.data[(y * 10 + x) as usize] = [1.0, 1.0, 1.0, 1.0];
            }
        }
        a
    }

    #[test]
    fn width_ratio_is_narrowest_over_widest_and_undefined_when_a_view_is_empty() {
        assert_eq!(width_ratio(&[bar(1, 8), bar(3, 4), bar(2, 6)]), 0.5);
        assert_eq!(width_ratio(&[bar(2, 6), bar(2, 6)]), 1.0);
        // A blob as wide as the frame from every side.
        assert_eq!(width_ratio(&[bar(0, 10), bar(0, 10)]), 1.0);
        assert!(width_ratio(&[bar(1, 8), Image::new(10, 10)]).is_nan());
        assert!(width_ratio(&[]).is_nan());
    }

    #[test]
    fn colour_error_compares_mean_silhouette_colours() {
        let mut a = Image::new(4, 4);
        let mut b = Image::new(4, 4);
        a.data[0] = [1.0, 0.0, 0.0, 1.0];
        a.data[1] = [0.0, 0.0, 0.0, 1.0];
        a.data[2] = [0.0, 1.0, 1.0, 0.2]; // outside the silhouette
        b.data[5] = [0.5, 0.0, 0.0, 1.0];
        assert_eq!(mean_foreground_colour(&a), Some([0.5, 0.0, 0.0]));
        assert_eq!(colour_error(&a, &b), 0.0);
        b.data[5] = [0.5, 0.3, 0.4, 1.0];
        approx::assert_relative_eq!(colour_error(&a, &b), 0.5, max_relative = 1e-6);
        assert!(colour_error(&Image::new(2, 2), &b).is_nan());
    }

    fn noise(seed: u32, w: u32) -> Image {
        let mut img = Image::new(w, w);
        for (k, p) in img.data.iter_mut().enumerate() {
            let h = ((k as u64 + 1) * (2 * seed as u64 + 1)).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 40;
            let v = (h % 1000) as f32 / 1000.0;
            *p = [v, 1.0 - v, v * v, if v > 0.3 { 1.0 } else { 0.0 }];
        }
        img
    }

    #[test]
    fn metrics_of_identical_and_different_images() {
        let a = noise(1, 32);
        assert_eq!(psnr(&a, &a), 100.0);
        assert!((ssim(&a, &a) - 1.0).abs() < 1e-12);
        assert_eq!(silhouette_iou(&a, &a), 1.0);
        let b = noise(7, 32);
        assert!(psnr(&a, &b) < 15.0);
        assert!(ssim(&a, &b) < 0.3);
        let iou = silhouette_iou(&a, &b);
        assert!(iou > 0.3 && iou < 0.9);
        // PSNR of a uniform offset of 0.1 is exactly 20 dB.
        let mut c = a.clone();
        c.data.iter_mut().for_each(|p| (0..3).for_each(|k| p[k] += 0.1));
        assert!((psnr(&a, &c) - 20.0).abs() < 1e-4);
        assert_eq!(silhouette_width(&Image::new(4, 4)), 0);
    }
}
