//! The importer proper: from a validated glTF document to a [`GltfScene`].

use super::options::Budget;
use super::*;
use crate::light::{DirectionalLight, PointLight, SpotLight};
use crate::transform::{Camera, Transform};
use ::gltf::json;
use glam::{DMat4, DQuat, DVec3, Vec3};
use json::validation::Checked;
use std::collections::HashMap;
use std::f32::consts::FRAC_PI_2;
use std::path::Path;

/// A glTF mesh's drawable primitives: (primitive, index into meshes, material, texture).
pub(super) type Primitives = Vec<(usize, usize, usize, Option<usize>)>;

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
    pub(super) options: LoadOptions,
    pub(super) budget: Budget,
    pub(super) scene: GltfScene,
    /// Every `KHR_lights_punctual` light, validated once.
    pub(super) lights: Vec<LightKind>,
    /// glTF mesh → its drawable primitives: (primitive, index into meshes, material, texture).
    pub(super) mesh_cache: HashMap<usize, Primitives>,
    /// (glTF image, glTF sampler) → index into scene.textures.
    pub(super) texture_cache: HashMap<(usize, Option<usize>), usize>,
    /// glTF image → its decoded RGBA8 pixels (width, height, texels).
    pub(super) image_cache: HashMap<usize, (u32, u32, Vec<u8>)>,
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
            // The specification's default material is single-sided.
            double_sided: false,
        });
        self.lights = (0..self.lights_json().len())
            .map(|i| self.light(i))
            .collect::<Result<_, _>>()?;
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
        let mut stack: Vec<(usize, DMat4, Option<usize>, usize)> =
            roots.iter().rev().map(|&n| (n, DMat4::IDENTITY, None, 1)).collect();
        while let Some((index, parent_world, parent, depth)) = stack.pop() {
            if std::mem::replace(&mut visited[index], true) {
                return Err(GltfError::InvalidNode {
                    node: index,
                    reason: "reached twice: the node hierarchy has a cycle or a node with two parents".into(),
                });
            }
            if depth > self.options.max_depth {
                return Err(GltfError::TooDeep {
                    node: index,
                    limit: self.options.max_depth,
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
                stack.push((child.value(), world, Some(index), depth + 1));
            }
        }
        Ok(self.scene)
    }

    /// Records a warning; in strict mode a schema violation is its error instead.
    pub(super) fn warn(&mut self, w: GltfWarning) -> Result<(), GltfError> {
        if self.options.strict
            && let Some(e) = w.strict_error()
        {
            return Err(e);
        }
        log::warn!("lantern gltf: {w}");
        self.scene.warnings.push(w);
        Ok(())
    }

    /// The node's world transform for drawing, and its rotation-only version for lights and cameras.
    fn decompose(
        &mut self,
        index: usize,
        world: &DMat4,
        which: &'static str,
    ) -> Result<(Transform, Transform), GltfError> {
        let (s, r, t) = world.to_scale_rotation_translation();
        let rebuilt = DMat4::from_scale_rotation_translation(s, r, t);
        let scale = world.abs().to_cols_array().iter().fold(1.0f64, |a, &b| a.max(b));
        if !rebuilt.abs_diff_eq(*world, 1e-5 * scale) {
            self.warn(GltfWarning::Shear {
                node: index,
                matrix: which,
            })?;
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
            self.budget.objects(prims.len() as u64, || {
                format!("node {index}: drawables (node × primitive pairs)")
            })?;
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
            let kind = *self.lights.get(light).ok_or_else(|| GltfError::IndexOutOfRange {
                path: format!("nodes[{index}].extensions.KHR_lights_punctual.light"),
            })?;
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

    /// Validates light `index` and converts it. Every light in the file is
    /// checked once, referenced or not: a bad value is a bad file.
    fn light(&mut self, index: usize) -> Result<LightKind, GltfError> {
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
            })?
            .clone();
        let color = self.light_color(index, &l)?;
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
                let (inner, outer) = spot_angles(index, spot)?;
                LightKind::Spot(SpotLight {
                    range: l.range,
                    ..SpotLight::new(color).with_angles(inner, outer)
                })
            }
        })
    }

    /// The light's colour times its intensity, after checking both (and the
    /// range); a colour above 1 is a warning, not an error.
    fn light_color(
        &mut self,
        index: usize,
        l: &json::extensions::scene::khr_lights_punctual::Light,
    ) -> Result<Vec3, GltfError> {
        let bad = |field: &'static str, reason: String| GltfError::InvalidLight {
            light: index,
            field,
            reason,
        };
        if !l.color.iter().all(|c| c.is_finite() && *c >= 0.0) {
            return Err(bad("color", format!("{:?} is not finite and >= 0", l.color)));
        }
        if l.color.iter().any(|&c| c > 1.0) {
            self.warn(GltfWarning::LightColorAboveOne {
                light: index,
                color: l.color,
            })?;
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
        if !color.is_finite() {
            return Err(bad(
                "intensity",
                format!("{} × color {:?} overflows f32", l.intensity, l.color),
            ));
        }
        Ok(color)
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

    fn mesh(&mut self, index: usize) -> Result<Primitives, GltfError> {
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
                self.warn(GltfWarning::MissingTexCoord {
                    mesh: index,
                    primitive: pi,
                    material,
                    set,
                })?;
            }
            self.scene.meshes.push(mesh);
            out.push((pi, self.scene.meshes.len() - 1, material, textured));
        }
        self.mesh_cache.insert(index, out.clone());
        Ok(out)
    }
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

/// A spot light's cone angles, checked: `0 ≤ inner ≤ outer ≤ π/2`.
fn spot_angles(
    index: usize,
    spot: &json::extensions::scene::khr_lights_punctual::Spot,
) -> Result<(f32, f32), GltfError> {
    let bad = |field: &'static str, reason: String| GltfError::InvalidLight {
        light: index,
        field,
        reason,
    };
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
    Ok((inner, outer))
}
