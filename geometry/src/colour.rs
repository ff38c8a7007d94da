//! The sRGB transfer curve (IEC 61966-2-1): images are stored as sRGB and
//! shaded in linear light.

/// sRGB display value → linear light (IEC 61966-2-1).
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.040_45 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}
