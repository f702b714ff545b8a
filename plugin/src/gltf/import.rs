//! The importer proper: from a validated glTF document to a [`GltfScene`].

use super::*;
use crate::light::{DirectionalLight, PointLight, SpotLight};
use crate::material::{AddressMode, FilterMode, MAX_SHININESS, PhongMaterial, Texture, TextureSampler};
use crate::mesh::Mesh;
use crate::transform::{Camera, Transform};
use ::gltf::json;
use glam::{DMat4, DQuat, DVec3, Vec2, Vec3};
use json::accessor::{ComponentType, Type};
use json::validation::Checked;
use std::collections::HashMap;
use std::f32::consts::FRAC_PI_2;
use std::path::Path;

pub(super) fn validation_error(e: ::gltf::Error) -> GltfError {
    match e {
        ::gltf::Error::Validation(errors) => {
            let Some((path, err)) = errors.into_iter().next() else {
                return GltfError::Invalid {
                    path: "/".into(),
                    reason: "validation failed".into(),
                };
            };
            match err {
                json::validation::Error::IndexOutOfBounds => GltfError::IndexOutOfRange { path: path.to_string() },
                json::validation::Error::Unsupported => GltfError::UnsupportedExtension(path.to_string()),
                other => GltfError::Invalid {
                    path: path.to_string(),
                    reason: other.to_string(),
                },
            }
        }
        other => GltfError::Json(other.to_string()),
    }
}

pub(super) struct Importer<'a> {
    pub(super) root: &'a json::Root,
    pub(super) buffers: &'a [Vec<u8>],
    pub(super) base: Option<&'a Path>,
    pub(super) scene: GltfScene,
    /// glTF mesh → its drawable primitives: (primitive, index into meshes, material, texture).
    pub(super) mesh_cache: HashMap<usize, Vec<(usize, usize, usize, Option<usize>)>>,
    /// glTF texture → index into scene.textures (None: failed to decode earlier).
    pub(super) texture_cache: HashMap<usize, usize>,
}

fn finite3(v: [f32; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

fn local_matrix(node: &json::Node, index: usize) -> Result<DMat4, GltfError> {
    let bad = |reason: &str| GltfError::InvalidNode {
        node: index,
        reason: reason.into(),
    };
    if let Some(m) = node.matrix {
        if !m.iter().all(|x| x.is_finite()) {
            return Err(bad("matrix has a non-finite value"));
        }
        return Ok(DMat4::from_cols_array(&m.map(|x| x as f64)));
    }
    let t = node.translation.unwrap_or([0.0; 3]);
    let s = node.scale.unwrap_or([1.0; 3]);
    let r = node.rotation.as_ref().map_or([0.0, 0.0, 0.0, 1.0], |q| q.0);
    if !finite3(t) || !finite3(s) || !r.iter().all(|x| x.is_finite()) {
        return Err(bad("translation, rotation or scale has a non-finite value"));
    }
    let q = DQuat::from_xyzw(r[0] as f64, r[1] as f64, r[2] as f64, r[3] as f64);
    if q.length_squared() < 1e-12 {
        return Err(bad("rotation is a zero quaternion"));
    }
    Ok(DMat4::from_scale_rotation_translation(
        DVec3::new(s[0] as f64, s[1] as f64, s[2] as f64),
        q.normalize(),
        DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64),
    ))
}

impl Importer<'_> {
    pub(super) fn run(mut self) -> Result<GltfScene, GltfError> {
        self.scene.materials = (0..self.root.materials.len())
            .map(|i| self.material(i))
            .collect::<Result<_, _>>()?;
        self.scene.materials.push(GltfMaterial {
            name: Some("glTF default".into()),
            phong: phong_from_pbr([1.0; 3], 1.0, 1.0, None),
            base_color_texture: None,
            tex_coord: 0,
        });
        self.validate_lights()?;
        let roots: Vec<usize> =
            match self
                .root
                .scene
                .map(|s| s.value())
                .or(if self.root.scenes.is_empty() { None } else { Some(0) })
            {
                Some(s) => self.root.scenes[s].nodes.iter().map(|n| n.value()).collect(),
                None => {
                    let mut is_child = vec![false; self.root.nodes.len()];
                    for n in &self.root.nodes {
                        for c in n.children.iter().flatten() {
                            is_child[c.value()] = true;
                        }
                    }
                    (0..self.root.nodes.len()).filter(|&i| !is_child[i]).collect()
                }
            };
        // Depth-first, iterative (no recursion to overflow), each node at most once.
        let mut visited = vec![false; self.root.nodes.len()];
        let mut stack: Vec<(usize, DMat4, Option<usize>)> =
            roots.iter().rev().map(|&n| (n, DMat4::IDENTITY, None)).collect();
        while let Some((index, parent_world, parent)) = stack.pop() {
            if std::mem::replace(&mut visited[index], true) {
                return Err(GltfError::InvalidNode {
                    node: index,
                    reason: "reached twice: the node hierarchy has a cycle or a node with two parents".into(),
                });
            }
            let node = &self.root.nodes[index];
            let local = local_matrix(node, index)?;
            let world = parent_world * local;
            let local = self.decompose(index, &local, "local")?.0;
            self.scene.nodes.push(SceneNode {
                node: index,
                name: node.name.clone(),
                parent,
                local,
            });
            self.place(index, node, &world)?;
            for child in node.children.iter().flatten().rev() {
                stack.push((child.value(), world, Some(index)));
            }
        }
        Ok(self.scene)
    }

    fn warn(&mut self, w: String) {
        log::warn!("lantern gltf: {w}");
        self.scene.warnings.push(w);
    }

    /// The node's world transform for drawing, and its rotation-only version for lights and cameras.
    fn decompose(&mut self, index: usize, world: &DMat4, which: &str) -> Result<(Transform, Transform), GltfError> {
        let (s, r, t) = world.to_scale_rotation_translation();
        let rebuilt = DMat4::from_scale_rotation_translation(s, r, t);
        let scale = world.abs().to_cols_array().iter().fold(1.0f64, |a, &b| a.max(b));
        if !rebuilt.abs_diff_eq(*world, 1e-5 * scale) {
            self.warn(format!(
                "node {index}: the {which} matrix has shear, which a Transform cannot hold; approximated"
            ));
        }
        if !(s.is_finite() && r.is_finite() && t.is_finite()) {
            return Err(GltfError::InvalidNode {
                node: index,
                reason: "the world transform is not finite".into(),
            });
        }
        let full = Transform {
            translation: t.as_vec3(),
            rotation: r.as_quat().normalize(),
            scale: s.as_vec3(),
        };
        // A light's or camera's −Z is the world matrix applied to −Z (normalized): scale never matters.
        let forward = world.transform_vector3(DVec3::NEG_Z).normalize_or_zero().as_vec3();
        let up = world.transform_vector3(DVec3::Y).normalize_or_zero().as_vec3();
        let mut rigid = Transform::from_translation(full.translation).with_rotation(full.rotation);
        if forward != Vec3::ZERO && (*rigid.forward() - forward).length() > 1e-5 {
            rigid = rigid.looking_to(forward, up);
        }
        Ok((full, rigid))
    }

    fn place(&mut self, index: usize, node: &json::Node, world: &DMat4) -> Result<(), GltfError> {
        let has_light = node.extensions.as_ref().and_then(|e| e.khr_lights_punctual.as_ref());
        if node.mesh.is_none() && node.camera.is_none() && has_light.is_none() {
            return Ok(());
        }
        let (full, rigid) = self.decompose(index, world, "world")?;
        if let Some(mesh) = node.mesh {
            let prims = self.mesh(mesh.value())?;
            for (primitive, mesh_index, material, texture) in prims {
                self.scene.objects.push(SceneObject {
                    node: index,
                    gltf_mesh: (mesh.value(), primitive),
                    mesh: mesh_index,
                    material,
                    texture,
                    transform: full,
                });
            }
        }
        if let Some(cam) = node.camera {
            self.camera(index, cam.value(), rigid)?;
        }
        if let Some(l) = has_light {
            let light = l.light.value();
            let kind = self.light(light)?;
            let name = self.lights_json().get(light).and_then(|l| l.name.clone());
            self.scene.lights.push(SceneLight {
                node: index,
                light,
                name,
                kind,
                transform: rigid,
            });
        }
        Ok(())
    }

    fn lights_json(&self) -> &[json::extensions::scene::khr_lights_punctual::Light] {
        self.root
            .extensions
            .as_ref()
            .and_then(|e| e.khr_lights_punctual.as_ref())
            .map_or(&[], |l| &l.lights)
    }

    /// Every light in the file is checked, referenced or not: a bad value is a bad file.
    fn validate_lights(&self) -> Result<(), GltfError> {
        for i in 0..self.lights_json().len() {
            self.light(i)?;
        }
        Ok(())
    }

    fn light(&self, index: usize) -> Result<LightKind, GltfError> {
        use json::extensions::scene::khr_lights_punctual::Type;
        let bad = |field: &'static str, reason: String| GltfError::InvalidLight {
            light: index,
            field,
            reason,
        };
        let l = self
            .lights_json()
            .get(index)
            .ok_or_else(|| GltfError::IndexOutOfRange {
                path: format!("extensions.KHR_lights_punctual.lights[{index}]"),
            })?;
        if !l.color.iter().all(|c| c.is_finite() && (0.0..=1.0).contains(c)) {
            return Err(bad("color", format!("{:?} is outside [0, 1]", l.color)));
        }
        if !(l.intensity.is_finite() && l.intensity >= 0.0) {
            return Err(bad("intensity", format!("{} is not a finite value >= 0", l.intensity)));
        }
        if let Some(r) = l.range
            && !(r.is_finite() && r > 0.0)
        {
            return Err(bad("range", format!("{r} is not a finite value > 0")));
        }
        let color = Vec3::from_array(l.color) * l.intensity;
        let ty = match &l.type_ {
            Checked::Valid(t) => *t,
            Checked::Invalid => return Err(bad("type", "is not directional, point or spot".into())),
        };
        Ok(match ty {
            Type::Directional => LightKind::Directional(DirectionalLight::new(color)),
            Type::Point => LightKind::Point(PointLight {
                range: l.range,
                ..PointLight::new(color)
            }),
            Type::Spot => {
                let spot = l
                    .spot
                    .as_ref()
                    .ok_or_else(|| bad("spot", "is missing for a spot light".into()))?;
                let (inner, outer) = (spot.inner_cone_angle, spot.outer_cone_angle);
                if !(inner.is_finite() && inner >= 0.0) {
                    return Err(bad(
                        "spot.innerConeAngle",
                        format!("{inner} is not in [0, outerConeAngle]"),
                    ));
                }
                if !(outer.is_finite() && outer <= FRAC_PI_2) {
                    return Err(bad(
                        "spot.outerConeAngle",
                        format!("{outer} is not in [innerConeAngle, π/2]"),
                    ));
                }
                if inner > outer {
                    return Err(bad(
                        "spot.innerConeAngle",
                        format!("{inner} is greater than outerConeAngle {outer}"),
                    ));
                }
                LightKind::Spot(SpotLight {
                    range: l.range,
                    ..SpotLight::new(color).with_angles(inner, outer)
                })
            }
        })
    }

    fn camera(&mut self, node: usize, index: usize, transform: Transform) -> Result<(), GltfError> {
        let c = &self.root.cameras[index];
        let bad = |reason: String| GltfError::InvalidCamera { camera: index, reason };
        let (camera, aspect_ratio) = match &c.type_ {
            Checked::Valid(json::camera::Type::Perspective) => {
                let p = c
                    .perspective
                    .as_ref()
                    .ok_or_else(|| bad("type is perspective but there is no perspective object".into()))?;
                perspective_camera(p).map_err(bad)?
            }
            Checked::Valid(json::camera::Type::Orthographic) => {
                let o = c
                    .orthographic
                    .as_ref()
                    .ok_or_else(|| bad("type is orthographic but there is no orthographic object".into()))?;
                orthographic_camera(o).map_err(bad)?
            }
            Checked::Invalid => return Err(bad("invalid type".into())),
        };
        self.scene.cameras.push(SceneCamera {
            node,
            camera_index: index,
            name: c.name.clone(),
            camera,
            aspect_ratio,
            transform,
        });
        Ok(())
    }

    fn material(&mut self, index: usize) -> Result<GltfMaterial, GltfError> {
        let m = &self.root.materials[index];
        let pbr = &m.pbr_metallic_roughness;
        let bad = |reason: String| GltfError::InvalidMaterial {
            material: index,
            reason,
        };
        let base = pbr.base_color_factor.0;
        if !base.iter().all(|c| c.is_finite() && (0.0..=1.0).contains(c)) {
            return Err(bad(format!("baseColorFactor {base:?} is outside [0, 1]")));
        }
        let (metallic, roughness) = (pbr.metallic_factor.0, pbr.roughness_factor.0);
        for (name, v) in [("metallicFactor", metallic), ("roughnessFactor", roughness)] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return Err(bad(format!("{name} {v} is outside [0, 1]")));
            }
        }
        let specular = match m.extensions.as_ref().and_then(|e| e.specular.as_ref()) {
            Some(s) => {
                let (f, c) = (s.specular_factor.0, s.specular_color_factor.0);
                if !(f.is_finite() && (0.0..=1.0).contains(&f)) || !c.iter().all(|x| x.is_finite() && *x >= 0.0) {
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
        if let Some(info) = &pbr.base_color_texture {
            tex_coord = info.tex_coord;
            texture = self.texture(info.index.value())?;
        }
        Ok(GltfMaterial {
            name: m.name.clone(),
            phong: phong_from_pbr([base[0], base[1], base[2]], metallic, roughness, specular),
            base_color_texture: texture,
            tex_coord,
        })
    }

    fn texture(&mut self, index: usize) -> Result<Option<usize>, GltfError> {
        if let Some(&t) = self.texture_cache.get(&index) {
            return Ok(Some(t));
        }
        let tex = &self.root.textures[index];
        let image_index = tex.source.value();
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
        let (w, h, rgba) = data::decode_image(bytes, mime.as_deref()).map_err(img_err)?;
        let sampler = match tex.sampler {
            Some(s) => sampler(&self.root.samplers[s.value()]),
            None => TextureSampler::default(),
        };
        let texture = Texture::new(w, h, rgba, sampler).map_err(|e| img_err(e.to_string()))?;
        self.scene.textures.push(texture);
        let t = self.scene.textures.len() - 1;
        self.texture_cache.insert(index, t);
        Ok(Some(t))
    }

    fn mesh(&mut self, index: usize) -> Result<Vec<(usize, usize, usize, Option<usize>)>, GltfError> {
        if let Some(p) = self.mesh_cache.get(&index) {
            return Ok(p.clone());
        }
        let mut out = Vec::new();
        for (pi, prim) in self.root.meshes[index].primitives.iter().enumerate() {
            let material = prim.material.map_or(self.scene.materials.len() - 1, |m| m.value());
            let mat = &self.scene.materials[material];
            let (tex, set) = (mat.base_color_texture, mat.tex_coord);
            let Some(mesh) = self.primitive(index, pi, prim, tex.map(|_| set))? else {
                continue;
            };
            let textured = tex.filter(|_| !mesh.uvs.is_empty());
            if tex.is_some() && textured.is_none() {
                self.warn(format!(
                    "mesh {index} primitive {pi}: material {material} is textured but TEXCOORD_{set} is missing; drawn untextured"
                ));
            }
            self.scene.meshes.push(mesh);
            out.push((pi, self.scene.meshes.len() - 1, material, textured));
        }
        self.mesh_cache.insert(index, out.clone());
        Ok(out)
    }

    fn primitive(
        &mut self,
        mesh: usize,
        pi: usize,
        prim: &json::mesh::Primitive,
        uv_set: Option<u32>,
    ) -> Result<Option<Mesh>, GltfError> {
        use json::mesh::{Mode, Semantic};
        let bad = |reason: String| GltfError::BadPrimitive {
            mesh,
            primitive: pi,
            reason,
        };
        let mode = match &prim.mode {
            Checked::Valid(m) => *m,
            Checked::Invalid => return Err(bad("invalid mode".into())),
        };
        if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
            self.warn(format!(
                "mesh {mesh} primitive {pi}: mode {mode:?} is not triangles; skipped"
            ));
            return Ok(None);
        }
        let attr = |s: Semantic| prim.attributes.get(&Checked::Valid(s)).map(|a| a.value());
        let float3 = |c: ComponentType, t: Type, _n: bool| c == ComponentType::F32 && t == Type::Vec3;
        let pos_index = attr(Semantic::Positions).ok_or_else(|| bad("no POSITION attribute".into()))?;
        let positions: Vec<Vec3> = data::accessor(self.root, self.buffers, pos_index, "POSITION", &float3)?
            .floats::<3>()
            .into_iter()
            .map(Vec3::from_array)
            .collect();
        let n = positions.len();
        let normals: Option<Vec<Vec3>> = match attr(Semantic::Normals) {
            Some(a) => Some(
                data::accessor(self.root, self.buffers, a, "NORMAL", &float3)?
                    .floats::<3>()
                    .into_iter()
                    .map(Vec3::from_array)
                    .collect(),
            ),
            None => None,
        };
        let uv_ok = |c: ComponentType, t: Type, norm: bool| {
            t == Type::Vec2
                && (c == ComponentType::F32 || (norm && matches!(c, ComponentType::U8 | ComponentType::U16)))
        };
        let uvs: Vec<Vec2> = match uv_set.and_then(|s| attr(Semantic::TexCoords(s))) {
            Some(a) => data::accessor(self.root, self.buffers, a, "TEXCOORD", &uv_ok)?
                .floats::<2>()
                .into_iter()
                .map(Vec2::from_array)
                .collect(),
            None => Vec::new(),
        };
        for (what, len) in [
            ("NORMAL", normals.as_ref().map_or(n, Vec::len)),
            ("TEXCOORD", if uvs.is_empty() { n } else { uvs.len() }),
        ] {
            if len != n {
                return Err(bad(format!("{what} has {len} elements, POSITION has {n}")));
            }
        }
        if !positions.iter().all(|p| p.is_finite()) {
            return Err(bad("POSITION has a non-finite value".into()));
        }
        let indices: Vec<u32> = match prim.indices {
            Some(a) => {
                let idx_ok = |c: ComponentType, t: Type, _n: bool| {
                    t == Type::Scalar && matches!(c, ComponentType::U8 | ComponentType::U16 | ComponentType::U32)
                };
                let idx = data::accessor(self.root, self.buffers, a.value(), "indices", &idx_ok)?.indices();
                if let Some(&bad_index) = idx.iter().find(|&&i| i as usize >= n) {
                    return Err(GltfError::VertexIndexOutOfRange {
                        mesh,
                        primitive: pi,
                        index: bad_index,
                        vertex_count: n,
                    });
                }
                idx
            }
            None => (0..n as u32).collect(),
        };
        let indices = match mode {
            Mode::TriangleStrip => (2..indices.len())
                .flat_map(|i| {
                    if i % 2 == 0 {
                        [indices[i - 2], indices[i - 1], indices[i]]
                    } else {
                        [indices[i - 1], indices[i - 2], indices[i]]
                    }
                })
                .collect(),
            Mode::TriangleFan => (2..indices.len())
                .flat_map(|i| [indices[i - 1], indices[i], indices[0]])
                .collect(),
            _ => {
                if indices.len() % 3 != 0 {
                    return Err(bad(format!("{} indices is not a multiple of 3", indices.len())));
                }
                indices
            }
        };
        let mesh = match normals {
            Some(normals) => Mesh {
                positions,
                normals,
                indices,
                uvs,
            },
            None => flat_shaded(&positions, &uvs, &indices),
        };
        Ok(Some(mesh))
    }
}

/// Un-indexes a triangle list and gives each triangle its face normal (zero for a degenerate one).
fn flat_shaded(positions: &[Vec3], uvs: &[Vec2], indices: &[u32]) -> Mesh {
    let mut mesh = Mesh::default();
    for tri in indices.chunks_exact(3) {
        let [a, b, c] = [0, 1, 2].map(|k| positions[tri[k] as usize]);
        let normal = (b - a).cross(c - a).normalize_or_zero();
        for &i in tri {
            mesh.indices.push(mesh.positions.len() as u32);
            mesh.positions.push(positions[i as usize]);
            mesh.normals.push(normal);
            if !uvs.is_empty() {
                mesh.uvs.push(uvs[i as usize]);
            }
        }
    }
    mesh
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

/// A perspective camera: `yfov` in (0, π), `znear > 0`, `zfar > znear` (or
/// infinite: `znear · 1e6`), `aspectRatio > 0`; with the file's aspect ratio.
fn perspective_camera(p: &json::camera::Perspective) -> Result<(Camera, Option<f32>), String> {
    if !(p.yfov.is_finite() && p.yfov > 0.0 && p.yfov < std::f32::consts::PI) {
        return Err(format!("yfov {} is not in (0, π)", p.yfov));
    }
    if !(p.znear.is_finite() && p.znear > 0.0) {
        return Err(format!("znear {} is not > 0", p.znear));
    }
    if let Some(f) = p.zfar
        && !(f.is_finite() && f > p.znear)
    {
        return Err(format!("zfar {f} is not > znear {}", p.znear));
    }
    if let Some(a) = p.aspect_ratio
        && !(a.is_finite() && a > 0.0)
    {
        return Err(format!("aspectRatio {a} is not > 0"));
    }
    let far = p.zfar.unwrap_or(p.znear * 1e6);
    Ok((Camera::perspective(p.yfov, p.znear, far), p.aspect_ratio))
}

/// An orthographic camera: `ymag` is the half-height and `xmag / ymag` the
/// aspect ratio. The spec forbids zero magnifications and advises against
/// negative ones (a mirrored view); Lantern rejects both, and needs
/// `znear ≥ 0` and a finite `zfar > znear`.
fn orthographic_camera(o: &json::camera::Orthographic) -> Result<(Camera, Option<f32>), String> {
    for (name, v) in [("xmag", o.xmag), ("ymag", o.ymag)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(format!("{name} {v} is not > 0 (a mirrored or empty orthographic view)"));
        }
    }
    if !(o.znear.is_finite() && o.znear >= 0.0) {
        return Err(format!("znear {} is not >= 0", o.znear));
    }
    if !(o.zfar.is_finite() && o.zfar > o.znear) {
        return Err(format!("zfar {} is not > znear {}", o.zfar, o.znear));
    }
    let aspect = o.xmag / o.ymag;
    if !(aspect.is_finite() && aspect > 0.0) {
        return Err(format!("xmag / ymag = {aspect} is not a usable aspect ratio"));
    }
    Ok((Camera::orthographic(o.ymag, o.znear, o.zfar), Some(aspect)))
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

    #[test]
    fn strips_and_fans_and_flat_normals() {
        let positions = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::new(1.0, 1.0, 0.0)];
        let m = flat_shaded(&positions, &[], &[0, 1, 2, 1, 3, 2]);
        assert_eq!(m.positions.len(), 6);
        assert!(m.normals.iter().all(|&n| n == Vec3::Z));
    }
}
