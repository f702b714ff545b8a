//! The sRGB transfer functions, for textures (decoded to linear light when
//! sampled and when mip levels are averaged) and for writing images.

/// sRGB transfer function for a linear value in [0, 1].
pub fn srgb_encode(x: f32) -> f32 {
    if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    }
}

/// Its inverse: the linear value of an sRGB-encoded value in [0, 1].
pub fn srgb_decode(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// The sRGB decoding of an 8-bit value.
pub fn srgb_to_linear(v: u8) -> f32 {
    srgb_decode(v as f32 / 255.0)
}

/// A linear value, clamped to [0, 1], encoded to 8-bit sRGB.
pub(crate) fn linear_to_srgb8(c: f32) -> u8 {
    (srgb_encode(c.clamp(0.0, 1.0)) * 255.0).round() as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_8_bit_value_survives_the_round_trip() {
        for v in 0..=255u8 {
            assert_eq!(linear_to_srgb8(srgb_to_linear(v)), v);
        }
    }
}
