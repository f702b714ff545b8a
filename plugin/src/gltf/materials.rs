//! Materials (metallic-roughness → Phong, see the module docs of [`super`])
//! and base-colour textures: each image is decoded once, however many
//! textures use it, and decoded texels are counted against the budget.

use super::import::Importer;
use super::*;
use crate::gltf::data;
use crate::material::{MAX_SHININESS, PhongMaterial};
use crate::texture::{AddressMode, FilterMode, Texture, TextureSampler};
use ::gltf::json;
use glam::Vec3;
use json::validation::Checked;

impl Importer<'_> {
    pub(super) fn material(&mut self, index: usize) -> Result<GltfMaterial, GltfError> {
        let m = &self.root.materials[index];
        let pbr = &m.pbr_metallic_roughness;
        let bad = |reason: String| GltfError::InvalidMaterial {
            material: index,
            reason,
        };
        let base = pbr.base_color_factor.0;
        // Alpha is not used; a colour channel above 1 is a brighter albedo, which renders.
        if !(base.iter().all(|c| c.is_finite() && *c >= 0.0) && base[3] <= 1.0) {
            return Err(bad(format!("baseColorFactor {base:?} is outside [0, 1]")));
        }
        let (metallic, roughness) = (pbr.metallic_factor.0, pbr.roughness_factor.0);
        let specular_ext = m
            .extensions
            .as_ref()
            .and_then(|e| e.specular.as_ref())
            .map(|s| (s.specular_factor.0, s.specular_color_factor.0));
        let texture_info = pbr.base_color_texture.as_ref().map(|t| (t.index.value(), t.tex_coord));
        let name = m.name.clone();
        if base[..3].iter().any(|&c| c > 1.0) {
            self.warn(GltfWarning::BaseColorAboveOne {
                material: index,
                factor: base,
            })?;
        }
        for (name, v) in [("metallicFactor", metallic), ("roughnessFactor", roughness)] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err(bad(format!("{name} {v} is outside [0, 1]")));
            }
        }
        let specular = match specular_ext {
            Some((f, c)) => {
                if !(f.is_finite() && (0.0..=1.0).contains(&f) && c.iter().all(|x| x.is_finite() && *x >= 0.0)) {
                    return Err(bad(format!(
                        "KHR_materials_specular factor {f} / colour {c:?} is out of range"
                    )));
                }
                Some(Vec3::from_array(c).map(|x| (0.04 * x).min(1.0)) * f)
            }
            None => None,
        };
        let mut texture = None;
        let mut tex_coord = 0;
        if let Some((index, set)) = texture_info {
            tex_coord = set;
            texture = Some(self.texture(index)?);
        }
        Ok(GltfMaterial {
            name,
            phong: phong_from_pbr([base[0], base[1], base[2]], metallic, roughness, specular),
            base_color_texture: texture,
            tex_coord,
            double_sided: m.double_sided,
        })
    }

    /// The scene texture for glTF texture `index`: one per (image, sampler) pair.
    fn texture(&mut self, index: usize) -> Result<usize, GltfError> {
        let tex = &self.root.textures[index];
        let (image_index, sampler_index) = (tex.source.value(), tex.sampler.map(|s| s.value()));
        if let Some(&t) = self.texture_cache.get(&(image_index, sampler_index)) {
            return Ok(t);
        }
        let img_err = |reason: String| GltfError::Image {
            image: image_index,
            reason,
        };
        if !self.image_cache.contains_key(&image_index) {
            let decoded = self.decode(image_index)?;
            self.image_cache.insert(image_index, decoded);
        }
        let sampler = sampler_index.map_or(TextureSampler::default(), |s| sampler(&self.root.samplers[s]));
        // The texture keeps its own copy of the texels (and mip levels, a third more).
        let (w, h, rgba) = &self.image_cache[&image_index];
        let bytes = rgba.len() as u64
            + if sampler.mipmap_filter.is_some() {
                rgba.len() as u64 / 3 + 4
            } else {
                0
            };
        self.budget.texels(bytes, || {
            format!("image {image_index}: {w}×{h} texels for texture {index}")
        })?;
        let texture = Texture::new(*w, *h, rgba.clone(), sampler).map_err(|e| img_err(e.to_string()))?;
        self.scene.textures.push(texture);
        let t = self.scene.textures.len() - 1;
        self.texture_cache.insert((image_index, sampler_index), t);
        Ok(t)
    }

    /// Reads and decodes image `image_index` to RGBA8, within what is left of the texel budget.
    fn decode(&mut self, image_index: usize) -> Result<(u32, u32, Vec<u8>), GltfError> {
        let image = &self.root.images[image_index];
        let img_err = |reason: String| GltfError::Image {
            image: image_index,
            reason,
        };
        let mut mime = image.mime_type.as_ref().map(|m| m.0.clone());
        let owned;
        let bytes: &[u8] = match (&image.uri, image.buffer_view) {
            (Some(uri), _) => match data::resolve_uri(uri, self.base).map_err(img_err)? {
                data::UriSource::Data(d, media) => {
                    if mime.is_none() && media.starts_with("image/") {
                        mime = Some(media);
                    }
                    owned = d;
                    &owned
                }
                data::UriSource::File(path) => {
                    owned = data::read_file_bounded(&path, data::MAX_EXTERNAL_FILE).map_err(img_err)?;
                    &owned
                }
            },
            (None, Some(view)) => {
                if mime.is_none() {
                    return Err(img_err("a bufferView image needs a mimeType".into()));
                }
                data::view_bytes(self.root, self.buffers, view.value())?
            }
            (None, None) => return Err(img_err("neither uri nor bufferView".into())),
        };
        data::decode_image(bytes, mime.as_deref(), self.budget.texels_left()).map_err(img_err)
    }
}

/// The metallic-roughness → Phong mapping of the module docs. `specular_f0`
/// is the dielectric F0 from `KHR_materials_specular` (`None`: 0.04).
pub fn phong_from_pbr(base_color: [f32; 3], metallic: f32, roughness: f32, specular_f0: Option<Vec3>) -> PhongMaterial {
    let base = Vec3::from_array(base_color);
    let shininess = shininess_from_roughness(roughness);
    let f0 = specular_f0.unwrap_or(Vec3::splat(0.04)).lerp(base, metallic);
    PhongMaterial {
        k_a: base,
        k_d: base,
        k_s: f0 * (shininess + 2.0) / 2.0,
        shininess,
    }
}

/// `a = 2/α² − 2` with `α = roughness²`, clamped to [0, 2048].
pub fn shininess_from_roughness(roughness: f32) -> f32 {
    let alpha = (roughness * roughness).max(1e-4);
    (2.0 / (alpha * alpha) - 2.0).clamp(0.0, MAX_SHININESS)
}

fn sampler(s: &json::texture::Sampler) -> TextureSampler {
    use json::texture::{MagFilter, MinFilter, WrappingMode};
    let mut out = TextureSampler::default();
    if let Some(Checked::Valid(m)) = s.mag_filter {
        out.mag_filter = match m {
            MagFilter::Nearest => FilterMode::Nearest,
            MagFilter::Linear => FilterMode::Linear,
        };
    }
    if let Some(Checked::Valid(m)) = s.min_filter {
        let (min, mip) = match m {
            MinFilter::Nearest => (FilterMode::Nearest, None),
            MinFilter::Linear => (FilterMode::Linear, None),
            MinFilter::NearestMipmapNearest => (FilterMode::Nearest, Some(FilterMode::Nearest)),
            MinFilter::LinearMipmapNearest => (FilterMode::Linear, Some(FilterMode::Nearest)),
            MinFilter::NearestMipmapLinear => (FilterMode::Nearest, Some(FilterMode::Linear)),
            MinFilter::LinearMipmapLinear => (FilterMode::Linear, Some(FilterMode::Linear)),
        };
        out.min_filter = min;
        out.mipmap_filter = mip;
    }
    let wrap = |w: &Checked<WrappingMode>| match w {
        Checked::Valid(WrappingMode::ClampToEdge) => AddressMode::ClampToEdge,
        Checked::Valid(WrappingMode::MirroredRepeat) => AddressMode::MirroredRepeat,
        _ => AddressMode::Repeat,
    };
    out.wrap_u = wrap(&s.wrap_s);
    out.wrap_v = wrap(&s.wrap_t);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roughness_maps_to_clamped_shininess() {
        assert_eq!(shininess_from_roughness(1.0), 0.0);
        assert_eq!(shininess_from_roughness(0.0), MAX_SHININESS);
        let a = shininess_from_roughness(0.5);
        assert!((a - (2.0 / 0.0625 - 2.0)).abs() < 1e-3, "{a}");
        let m = phong_from_pbr([0.5, 0.25, 1.0], 0.0, 0.5, None);
        assert_eq!(m.k_d, Vec3::new(0.5, 0.25, 1.0));
        assert_eq!(m.k_a, m.k_d);
        assert!((m.k_s.x - 0.04 * (30.0 + 2.0) / 2.0).abs() < 1e-5);
        // Metallic tints the highlight with the base colour.
        let metal = phong_from_pbr([1.0, 0.5, 0.0], 1.0, 1.0, None);
        assert_eq!(metal.k_s, Vec3::new(1.0, 0.5, 0.0));
    }
}
