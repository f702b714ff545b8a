//! Frames read back from the GPU, and writing them as PNG and OpenEXR.

use super::RenderError;
use crate::color::srgb_encode;
use std::path::Path;

/// One frame read back: the HDR colour, and when AOVs are on, the
/// camera-relative position, the normal and the albedo (sampled base colour)
/// that each pixel was shaded with.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear HDR colour, row-major from the top-left; `a = 0` where nothing was drawn.
    pub color: Vec<[f32; 4]>,
    /// Camera-relative `P` (`xyz`) and `object id + 1` (`w`, 0 for background). Empty without AOVs.
    pub position: Vec<[f32; 4]>,
    /// Unit `N` used for shading (`xyz`). Empty without AOVs.
    pub normal: Vec<[f32; 4]>,
    /// The linear base colour sampled from the draw's texture (`rgb`), which
    /// multiplied `k_a` and `k_d` there; exactly 1 for untextured draws. Empty without AOVs.
    pub albedo: Vec<[f32; 4]>,
}

impl FrameImage {
    /// Number of pixels.
    pub fn len(&self) -> usize {
        (self.width * self.height) as usize
    }

    /// Whether the frame has no pixels.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Pixels with a non-finite colour channel (must be 0).
    pub fn non_finite_count(&self) -> usize {
        self.color.iter().filter(|c| !c.iter().all(|v| v.is_finite())).count()
    }

    /// The clamped, sRGB-encoded 8-bit image (background stays black).
    pub fn to_srgb8(&self) -> image::RgbImage {
        let mut out = image::RgbImage::new(self.width, self.height);
        for (px, c) in out.pixels_mut().zip(&self.color) {
            let enc = |v: f32| (srgb_encode(if v.is_finite() { v.clamp(0.0, 1.0) } else { 0.0 }) * 255.0).round() as u8;
            *px = image::Rgb([enc(c[0]), enc(c[1]), enc(c[2])]);
        }
        out
    }

    /// Writes the clamped, sRGB-encoded PNG.
    pub fn save_png(&self, path: impl AsRef<Path>) -> Result<(), RenderError> {
        self.to_srgb8()
            .save(path.as_ref())
            .map_err(|e| RenderError::Image(e.to_string()))
    }

    /// Writes the raw linear colour as 32-bit float OpenEXR (RGBA).
    pub fn save_exr(&self, path: impl AsRef<Path>) -> Result<(), RenderError> {
        save_exr(path.as_ref(), self.width, self.height, &self.color)
    }

    /// Writes the position, normal and albedo AOVs as `position.exr`, `normal.exr`
    /// and `albedo.exr` in `dir` (position stays camera-relative, as rendered).
    pub fn save_aovs(&self, dir: impl AsRef<Path>) -> Result<(), RenderError> {
        if self.position.is_empty() {
            return Err(RenderError::Image("the frame was rendered without AOVs".into()));
        }
        let dir = dir.as_ref();
        std::fs::create_dir_all(dir).map_err(|e| RenderError::Image(e.to_string()))?;
        save_exr(&dir.join("position.exr"), self.width, self.height, &self.position)?;
        save_exr(&dir.join("normal.exr"), self.width, self.height, &self.normal)?;
        if !self.albedo.is_empty() {
            save_exr(&dir.join("albedo.exr"), self.width, self.height, &self.albedo)?;
        }
        Ok(())
    }
}

fn save_exr(path: &Path, width: u32, height: u32, data: &[[f32; 4]]) -> Result<(), RenderError> {
    let flat: Vec<f32> = data.iter().flatten().copied().collect();
    let img = image::Rgba32FImage::from_raw(width, height, flat)
        .ok_or_else(|| RenderError::Image("pixel count does not match the size".into()))?;
    image::DynamicImage::ImageRgba32F(img)
        .save_with_format(path, image::ImageFormat::OpenExr)
        .map_err(|e| RenderError::Image(e.to_string()))
}
