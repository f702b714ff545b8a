//! Base-colour textures: [`Texture`] (RGBA8 texels, sRGB colour, with a mip
//! chain when the sampler needs one) and its [`TextureSampler`], the world's
//! store [`Textures`] with its [`TextureHandle`]s, and the
//! [`BaseColorTexture`] component that links an entity to one.

use bevy_ecs::prelude::*;
use glam::Vec3;

use crate::color::{linear_to_srgb8, srgb_to_linear};
use crate::store::Store;

/// How a texture is filtered.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum FilterMode {
    /// The nearest texel.
    Nearest,
    /// Bilinear.
    #[default]
    Linear,
}

/// What happens outside `[0, 1]` texture coordinates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum AddressMode {
    /// Clamp to the edge texel.
    ClampToEdge,
    /// Tile.
    #[default]
    Repeat,
    /// Tile, mirrored every other time.
    MirroredRepeat,
}

/// How a texture is sampled (the glTF sampler).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct TextureSampler {
    /// Magnification filter.
    pub mag_filter: FilterMode,
    /// Minification filter within a mip level.
    pub min_filter: FilterMode,
    /// Filter between mip levels; `None` samples only the full-size level.
    pub mipmap_filter: Option<FilterMode>,
    /// Wrapping along `u`.
    pub wrap_u: AddressMode,
    /// Wrapping along `v`.
    pub wrap_v: AddressMode,
}

impl Default for TextureSampler {
    /// Trilinear, repeating (what glTF viewers use for an undefined sampler).
    fn default() -> Self {
        Self {
            mag_filter: FilterMode::Linear,
            min_filter: FilterMode::Linear,
            mipmap_filter: Some(FilterMode::Linear),
            wrap_u: AddressMode::Repeat,
            wrap_v: AddressMode::Repeat,
        }
    }
}

impl TextureSampler {
    /// Nearest filtering, clamped: a 1×1 texture samples to exactly its texel.
    pub const NEAREST_CLAMP: Self = Self {
        mag_filter: FilterMode::Nearest,
        min_filter: FilterMode::Nearest,
        mipmap_filter: None,
        wrap_u: AddressMode::ClampToEdge,
        wrap_v: AddressMode::ClampToEdge,
    };
}

/// Why a [`Texture`] could not be built.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum TextureError {
    /// A zero width or height.
    #[error("texture size {width}x{height} has a zero dimension")]
    ZeroSize {
        /// Width.
        width: u32,
        /// Height.
        height: u32,
    },
    /// The pixel data does not hold `width · height` RGBA8 texels.
    #[error("texture data is {actual} bytes; {width}x{height} RGBA8 needs {expected}")]
    WrongLength {
        /// Width.
        width: u32,
        /// Height.
        height: u32,
        /// Bytes needed.
        expected: usize,
        /// Bytes given.
        actual: usize,
    },
}

/// A base-colour texture: RGBA8 texels, **sRGB-encoded** colour (as glTF
/// stores base colour) with linear alpha, plus its sampler. The GPU decodes
/// sRGB when sampling, so the shader sees linear colour. Level 0 is the full
/// image; when the sampler filters between mip levels, [`Texture::new`]
/// builds the mip chain (2×2 box filter in linear light).
#[derive(Clone, Debug, PartialEq)]
pub struct Texture {
    width: u32,
    height: u32,
    levels: Vec<Vec<u8>>,
    sampler: TextureSampler,
}

impl Texture {
    /// A texture from `width × height` RGBA8 texels (row-major, top row first).
    pub fn new(width: u32, height: u32, rgba8_srgb: Vec<u8>, sampler: TextureSampler) -> Result<Self, TextureError> {
        if width == 0 || height == 0 {
            return Err(TextureError::ZeroSize { width, height });
        }
        let expected = width as usize * height as usize * 4;
        if rgba8_srgb.len() != expected {
            return Err(TextureError::WrongLength {
                width,
                height,
                expected,
                actual: rgba8_srgb.len(),
            });
        }
        let mut levels = vec![rgba8_srgb];
        if sampler.mipmap_filter.is_some() {
            let (mut w, mut h) = (width, height);
            while w > 1 || h > 1 {
                let next = downsample(levels.last().expect("level 0 exists"), w, h);
                w = (w / 2).max(1);
                h = (h / 2).max(1);
                levels.push(next);
            }
        }
        Ok(Self {
            width,
            height,
            levels,
            sampler,
        })
    }

    /// A 1×1 texture of one sRGB-encoded RGBA8 texel, sampled nearest.
    pub fn solid(rgba8_srgb: [u8; 4]) -> Self {
        Self {
            width: 1,
            height: 1,
            levels: vec![rgba8_srgb.to_vec()],
            sampler: TextureSampler::NEAREST_CLAMP,
        }
    }

    /// Width of level 0.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height of level 0.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The mip levels, full size first; level `k` is `max(1, width >> k) × max(1, height >> k)`.
    pub fn levels(&self) -> &[Vec<u8>] {
        &self.levels
    }

    /// The sampler.
    pub fn sampler(&self) -> TextureSampler {
        self.sampler
    }

    /// The linear RGB of texel `(x, y)` of level 0 (sRGB decoded).
    pub fn texel_linear(&self, x: u32, y: u32) -> Vec3 {
        let i = (y.min(self.height - 1) as usize * self.width as usize + x.min(self.width - 1) as usize) * 4;
        let t = &self.levels[0][i..i + 3];
        Vec3::new(srgb_to_linear(t[0]), srgb_to_linear(t[1]), srgb_to_linear(t[2]))
    }
}

/// The next mip level: each texel averages up to 2×2 texels, colour in linear light.
fn downsample(src: &[u8], w: u32, h: u32) -> Vec<u8> {
    let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
    let mut out = Vec::with_capacity(nw as usize * nh as usize * 4);
    for y in 0..nh {
        for x in 0..nw {
            let mut sum = [0.0f32; 4];
            let mut n = 0.0;
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let (sx, sy) = ((2 * x + dx).min(w - 1), (2 * y + dy).min(h - 1));
                let i = (sy as usize * w as usize + sx as usize) * 4;
                for (c, s) in sum.iter_mut().take(3).enumerate() {
                    *s += srgb_to_linear(src[i + c]);
                }
                sum[3] += src[i + 3] as f32;
                n += 1.0;
            }
            out.extend_from_slice(&[
                linear_to_srgb8(sum[0] / n),
                linear_to_srgb8(sum[1] / n),
                linear_to_srgb8(sum[2] / n),
                (sum[3] / n).round() as u8,
            ]);
        }
    }
    out
}

crate::store::store_handle!(
    /// Refers to a texture stored in [`Textures`].
    TextureHandle
);

/// A base-colour texture for the entity's [`PhongMaterial`](crate::PhongMaterial): the sampled
/// (linear) colour multiplies `k_d` and `k_a` per pixel; `k_s` is unchanged.
/// Entities without it draw exactly as untextured materials always have
/// (the renderer binds a 1×1 white texture). A handle that is not in
/// [`Textures`] (or a texture the GPU cannot hold) also draws untextured.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct BaseColorTexture(pub TextureHandle);

/// Every texture the world can draw with ([`Store::add`], [`Store::remove`],
/// [`Store::get`]). Like [`Meshes`](crate::Meshes): a texture is uploaded the
/// first frame after it is added and freed the first frame after it is removed.
pub type Textures = Store<Texture, TextureHandle>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn textures_validate_and_build_mips() {
        assert_eq!(
            Texture::new(0, 4, vec![], TextureSampler::default()),
            Err(TextureError::ZeroSize { width: 0, height: 4 })
        );
        assert!(matches!(
            Texture::new(2, 2, vec![0; 15], TextureSampler::default()),
            Err(TextureError::WrongLength { expected: 16, .. })
        ));
        // 4x2 half black, half white: the mip chain is 4x2, 2x1, 1x1.
        let mut px = Vec::new();
        for _y in 0..2 {
            for x in 0..4 {
                let v = if x < 2 { 0 } else { 255 };
                px.extend_from_slice(&[v, v, v, 255]);
            }
        }
        let t = Texture::new(4, 2, px, TextureSampler::default()).unwrap();
        let sizes: Vec<usize> = t.levels().iter().map(|l| l.len()).collect();
        assert_eq!(sizes, vec![32, 8, 4]);
        // Averaging black and white in linear light gives linear 0.5, not sRGB 128.
        let mid = srgb_to_linear(t.levels()[2][0]);
        assert!((mid - 0.5).abs() < 0.01, "{mid}");
        assert_eq!(t.texel_linear(3, 0), Vec3::ONE);
        let flat = Texture::new(4, 2, vec![9; 32], TextureSampler::NEAREST_CLAMP).unwrap();
        assert_eq!(flat.levels().len(), 1);
    }
}
