//! A CPU light probe for gameplay: how much light reaches a point, which
//! lights reach it, and the colour the shader would produce there.
//!
//! # What it answers from
//! The probe reads [`PackedLights`], the very arrays the render stage uploads:
//! the lights that passed validation, frustum culling, `E_min` and the budget
//! N ([`LightingSettings::max_lights`](crate::LightingSettings::max_lights)),
//! camera-relative, with the exposure applied, and the per-cluster lists. A
//! light the budget dropped, or one rejected as invalid, lights nothing here
//! either.
//!
//! # Which lights a point sees
//! The lookup mirrors the shader ([`ProbeLookup`]):
//! - **in view** (the point projects inside the viewport, between the near and
//!   far planes; the vertex shader's `inside` test): the directional lights
//!   plus the list of the cluster holding the point, found as `cluster_index`
//!   in `shaders/phong.wgsl` and [`PackedLights::lights_evaluated_at`] find it
//!   (screen tile from the projected point, depth slice from `P · forward`);
//! - **out of view**: every kept light (a superset of the outside list the
//!   per-vertex shader's `shade_outside` evaluates there; the lights it leaves
//!   out reach no point outside the view, up to their `E_min` cut-off).
//!
//! The lists are conservative, so in view the two agree up to lights that
//! reach the point with less than `E_min` (only lights without a range have
//! any light beyond their bound; a ranged light contributes exactly 0 there).
//!
//! # The maths
//! [`light_terms`] is a line-by-line port of the shader's `light_terms` in f32
//! (the f64 [`reference`](mod@crate::reference) is for tests), evaluated at the
//! camera-relative point `P − camera` rounded once to f32, as Lantern rounds
//! light positions. It matches per-pixel shading
//! ([`ShadingMode::PerPixel`](crate::ShadingMode::PerPixel), the default);
//! per-vertex shading interpolates between vertices and may differ inside a
//! triangle.
//!
//! - [`Probe::irradiance`]: the shader's colour for a **white Lambertian**
//!   material, `k_a = k_d = 1, k_s = 0`, **ambient included**:
//!   `E = i_a + Σ att · cone · i_d · max(N·L, 0)` over the lights above.
//!   [`Probe::ambient`] is the `i_a` part.
//! - [`Probe::light_level`]: the Rec. 709 luminance of that irradiance.
//! - [`Probe::color`]: the linear colour the shader produces for a
//!   [`PhongMaterial`], with the view vector the shader uses (towards the
//!   camera). For a textured surface, multiply `k_a` and `k_d` by the texel's
//!   linear colour first, as the shader does.
//! - [`Probe::reaching`]: the lights whose light arrives at the point on the
//!   side the normal faces: `att · cone > 0` and `N·L > 0`. Each comes with its
//!   entity, direction and share of the irradiance.
//!
//! # Which frame
//! `PackedLights` is rebuilt by the [`LanternSystems`](crate::LanternSystems)
//! sets in `PostUpdate`. A system that runs
//! - **before `LanternSystems::Cull`** (for example anywhere in `Update`)
//!   sees the lights as they were packed and drawn last frame;
//! - **after `LanternSystems::Pack`** (`.after(LanternSystems::Pack)` in
//!   `PostUpdate`) sees this frame's lights, the ones about to be drawn;
//! - between `Cull` and `Pack` sees a half-rebuilt resource (new view and
//!   lists, old lights): its answers are unspecified there (never a panic).
//!
//! # Without a camera
//! Lantern packs no lights and draws nothing without a camera. The probe then
//! answers [`ProbeLookup::NoCamera`]: irradiance, light level and colour are
//! zero (not even ambient), and no light reaches any point.
//! [`Probe::has_camera`] tells this case apart from darkness.
//!
//! # Example: is the player in the dark?
//! ```
//! use bevy_app::{App, Update};
//! use bevy_ecs::prelude::*;
//! use glam::Vec3;
//! use lantern::prelude::*;
//!
//! #[derive(Component)]
//! struct Player;
//!
//! #[derive(Resource, Default)]
//! struct Hidden(bool);
//!
//! // In `Update`: sees the lights Lantern drew last frame.
//! fn stealth(probe: LightProbe, player: Query<&Transform, With<Player>>, mut hidden: ResMut<Hidden>) {
//!     let Ok(t) = player.single() else { return };
//!     let chest = t.translation + Vec3::Y;
//!     // Light falling on the top of the player's chest, ambient included.
//!     let level = probe.light_level(chest, Vec3::Y).unwrap_or(f32::INFINITY);
//!     hidden.0 = level < 0.05;
//!     for light in probe.reaching(chest, Vec3::Y).into_iter().flatten() {
//!         println!("lit by {:?} from {:?}: {:?}", light.entity, light.direction, light.irradiance);
//!     }
//! }
//!
//! let mut app = App::new();
//! app.add_plugins(LanternPlugin::headless(320, 180))
//!     .init_resource::<Hidden>()
//!     .add_systems(Update, stealth);
//! let world = app.world_mut();
//! world.spawn((Camera::default(), Transform::from_xyz(0.0, 2.0, 6.0).looking_at(Vec3::ZERO, Vec3::Y)));
//! world.spawn((Player, Transform::from_xyz(0.0, 0.0, 0.0)));
//! let lamp = world
//!     .spawn((PointLight::new(Vec3::splat(2.0)).with_range(5.0), Transform::from_xyz(0.0, 3.0, 0.0)))
//!     .id();
//! app.update(); // packs the lamp
//! app.update(); // `stealth` sees it
//! assert!(!app.world().resource::<Hidden>().0);
//! app.world_mut().despawn(lamp);
//! app.update();
//! app.update();
//! assert!(app.world().resource::<Hidden>().0);
//! ```

use crate::gpu::{GpuFrame, GpuLight, LIGHT_DIRECTIONAL, LIGHT_SPOT};
use crate::material::{MAX_SHININESS, PhongMaterial};
use crate::systems::{PackedLights, ViewState};
use bevy_ecs::prelude::*;
use bevy_ecs::system::SystemParam;
use glam::{DVec3, Vec2, Vec3};
use std::ops::Range;

/// The shader's `DEGENERATE_SQ`.
const DEGENERATE_SQ: f32 = 1e-12;
/// The shader's `MIN_DIST_SQ`.
const MIN_DIST_SQ: f32 = 1e-4;
/// The shader's `MIN_LIGHT_DIST`.
const MIN_LIGHT_DIST: f32 = 1e-12;
/// Rec. 709 luminance weights of linear RGB.
const LUMINANCE: Vec3 = Vec3::new(0.2126, 0.7152, 0.0722);

/// The white Lambertian material that defines irradiance.
const WHITE_LAMBERT: PhongMaterial = PhongMaterial {
    k_a: Vec3::ONE,
    k_d: Vec3::ONE,
    k_s: Vec3::ZERO,
    shininess: 0.0,
};

/// Why a probe query was refused.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum ProbeError {
    /// The point has a NaN or infinite coordinate.
    #[error("probe point {0:?} is not finite")]
    NonFinitePoint(DVec3),
    /// The normal is not finite, or too short to normalise.
    #[error("probe normal {0:?} is not finite or has zero length")]
    InvalidNormal(Vec3),
    /// A material colour is negative or not finite, or the shininess is outside `[0, 2048]`.
    #[error("probe material: field `{0}` is not finite, negative, or (shininess) outside [0, 2048]")]
    InvalidMaterial(&'static str),
}

/// Which lights the shader evaluates at a point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProbeLookup {
    /// No camera: Lantern packed no lights this frame.
    NoCamera,
    /// In view: the directional lights and the list of this cluster (flat index).
    Cluster(usize),
    /// Out of view: every kept light.
    AllKept,
}

/// One light reaching a point: `att · cone > 0` and `N·L > 0`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightReach {
    /// The light's entity.
    pub entity: Entity,
    /// Its index in [`PackedLights::lights`].
    pub index: usize,
    /// Unit vector from the point towards the light (world axes).
    pub direction: Vec3,
    /// `att · cone` (1 for a directional light).
    pub factor: f32,
    /// Its share of [`Probe::irradiance`]: `att · cone · i_d · N·L`.
    pub irradiance: Vec3,
}

/// One light's terms at a point, before `factor` (the shader's `LightTerms`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightTerms {
    /// `att · cone`.
    pub factor: f32,
    /// `k_d ⊙ i_d · max(N·L, 0)`.
    pub diffuse: Vec3,
    /// `k_s ⊙ i_s · (R·V)^a`, gated as the shader gates it.
    pub specular: Vec3,
}

/// Unit `L` towards the light (the normal for a light at the point itself) and `att · cone`.
fn incidence(light: &GpuLight, p: Vec3, n: Vec3) -> (Vec3, f32) {
    if light.kind == LIGHT_DIRECTIONAL {
        return (-Vec3::from(light.direction), 1.0);
    }
    let to_light = Vec3::from(light.position) - p;
    let d2 = to_light.dot(to_light);
    let d = d2.sqrt();
    let l = if d >= MIN_LIGHT_DIST { to_light / d } else { n };
    let x = d * light.inv_range;
    let x2 = x * x;
    let window = (1.0 - x2 * x2).clamp(0.0, 1.0);
    let mut factor = window / d2.max(MIN_DIST_SQ);
    if light.kind == LIGHT_SPOT {
        let cd = Vec3::from(light.direction).dot(-l);
        let t = ((cd - light.cos_outer) * light.inv_cone_span).clamp(0.0, 1.0);
        factor = factor * t * t;
    }
    (l, factor)
}

/// The contribution of one light at camera-relative `p` (unit `n`, unit `v`),
/// in f32 exactly as the shader's `light_terms` computes it.
pub fn light_terms(light: &GpuLight, p: Vec3, n: Vec3, v: Vec3, m: &PhongMaterial) -> LightTerms {
    let (l, factor) = incidence(light, p, n);
    surface_terms(light, l, factor, n, v, m)
}

/// The second half of [`light_terms`], from `L` and `att · cone`.
fn surface_terms(light: &GpuLight, l: Vec3, factor: f32, n: Vec3, v: Vec3, m: &PhongMaterial) -> LightTerms {
    let ndl_raw = n.dot(l);
    let ndl = ndl_raw.max(0.0);
    let diffuse = m.k_d * Vec3::from(light.diffuse) * ndl;
    let mut specular = Vec3::ZERO;
    if m.has_specular() && ndl_raw > 0.0 {
        // R = reflect(−L, N) = 2 (N·L) N − L.
        let r = 2.0 * ndl_raw * n - l;
        let rv = r.dot(v).min(1.0);
        if rv > 0.0 {
            specular = m.k_s * Vec3::from(light.specular) * rv.powf(m.shininess);
        }
    }
    LightTerms {
        factor,
        diffuse,
        specular,
    }
}

/// Whether a ranged point or spot light certainly has a window of exactly 0
/// at `p` (`d ≥ range` with a margin far above f32 rounding): such a light
/// adds exactly nothing, so skipping it leaves every sum bit-identical, and it
/// saves the square root and division for the many lights far from a point.
fn out_of_range(light: &GpuLight, p: Vec3) -> bool {
    if light.kind == LIGHT_DIRECTIONAL || light.inv_range == 0.0 {
        return false;
    }
    let to_light = Vec3::from(light.position) - p;
    to_light.length_squared() * (light.inv_range * light.inv_range) > 1.001
}

/// The view vector V at camera-relative `p`, as the shader's `view_vector`
/// computes it: for an orthographic camera the constant `−camera_forward`;
/// otherwise towards the camera (at the origin), or `n` where `p` is at the camera.
fn view_vector(frame: &GpuFrame, p: Vec3, n: Vec3) -> Vec3 {
    if frame.orthographic != 0 {
        return -Vec3::from(frame.camera_forward);
    }
    let d2 = p.dot(p);
    if d2 < DEGENERATE_SQ { n } else { -p * (1.0 / d2.sqrt()) }
}

/// `point − origin`, rounded once to f32 (what `systems::relative` gives for an f32 point).
fn relative(point: DVec3, origin: DVec3) -> Vec3 {
    (point - origin).as_vec3()
}

fn check_material(m: &PhongMaterial) -> Result<(), ProbeError> {
    let color = |v: Vec3| v.is_finite() && v.min_element() >= 0.0;
    for (field, v) in [("k_a", m.k_a), ("k_d", m.k_d), ("k_s", m.k_s)] {
        if !color(v) {
            return Err(ProbeError::InvalidMaterial(field));
        }
    }
    if !(0.0..=MAX_SHININESS).contains(&m.shininess) {
        return Err(ProbeError::InvalidMaterial("shininess"));
    }
    Ok(())
}

/// A validated query: camera-relative point and unit normal.
#[derive(Clone, Copy)]
struct Query {
    p: Vec3,
    n: Vec3,
    lookup: ProbeLookup,
}

/// The probe over one frame's [`PackedLights`]. Cheap to make and `Copy`;
/// [`LightProbe`] hands one to a system, [`PackedLights::probe`] anywhere else.
#[derive(Clone, Copy, Debug)]
pub struct Probe<'a> {
    packed: &'a PackedLights,
}

impl PackedLights {
    /// The light probe over these lights.
    pub fn probe(&self) -> Probe<'_> {
        Probe { packed: self }
    }
}

impl<'a> Probe<'a> {
    /// The probe over `packed`.
    pub fn new(packed: &'a PackedLights) -> Self {
        Self { packed }
    }

    /// Whether the frame had a camera (without one no light is packed, see the module docs).
    pub fn has_camera(&self) -> bool {
        self.packed.view.is_some()
    }

    /// The ambient term `i_a` the shader adds (zero without a camera).
    pub fn ambient(&self) -> Vec3 {
        match self.packed.view {
            Some(_) => Vec3::from(self.packed.frame.ambient),
            None => Vec3::ZERO,
        }
    }

    /// Which lights the shader evaluates at world-space `point`.
    pub fn lookup(&self, point: impl Into<DVec3>) -> ProbeLookup {
        let Some(view) = &self.packed.view else {
            return ProbeLookup::NoCamera;
        };
        self.lookup_relative(view, relative(point.into(), view.origin))
    }

    /// The lookup for camera-relative `p`: the vertex shader's `inside` test,
    /// then the fragment shader's `cluster_index` at the projected pixel.
    fn lookup_relative(&self, view: &ViewState, p: Vec3) -> ProbeLookup {
        let clip = view.view_proj * p.extend(1.0);
        // Behind the camera, or NaN.
        if clip.w.is_nan() || clip.w <= 0.0 {
            return ProbeLookup::AllKept;
        }
        let ndc = clip.truncate() / clip.w;
        let inside = ndc.x.abs() <= 1.0 && ndc.y.abs() <= 1.0 && ndc.z >= 0.0 && ndc.z <= 1.0;
        if !inside {
            return ProbeLookup::AllKept;
        }
        let viewport = Vec2::from(self.packed.frame.viewport);
        let frag = Vec2::new(ndc.x + 1.0, 1.0 - ndc.y) * 0.5 * viewport;
        let l = &view.layout;
        let [gx, gy, _] = l.dims;
        let tile = frag / viewport * Vec2::new(gx as f32, gy as f32);
        let (tx, ty) = ((tile.x as u32).min(gx - 1), (tile.y as u32).min(gy - 1));
        ProbeLookup::Cluster(l.index(tx, ty, l.slice_of(p.dot(view.forward))))
    }

    /// Validates the inputs and finds the lookup.
    fn query(&self, point: DVec3, normal: Vec3) -> Result<Query, ProbeError> {
        if !point.is_finite() {
            return Err(ProbeError::NonFinitePoint(point));
        }
        let len2 = normal.length_squared();
        if !len2.is_finite() || len2 < DEGENERATE_SQ {
            return Err(ProbeError::InvalidNormal(normal));
        }
        let n = normal.normalize();
        Ok(match &self.packed.view {
            None => Query {
                p: Vec3::ZERO,
                n,
                lookup: ProbeLookup::NoCamera,
            },
            Some(view) => {
                let p = relative(point, view.origin);
                Query {
                    p,
                    n,
                    lookup: self.lookup_relative(view, p),
                }
            }
        })
    }

    /// Indices into [`PackedLights::lights`] of the lights `lookup` selects,
    /// directional first, in the order the shader sums them.
    pub fn light_indices(&self, lookup: ProbeLookup) -> LightIndices<'a> {
        let packed = self.packed;
        let len = packed.lights.len();
        let dirs = (packed.frame.directional_count as usize).min(len);
        let (dirs, list, rest): (Range<usize>, &'a [u32], Range<usize>) = match lookup {
            ProbeLookup::NoCamera => (0..0, &[], 0..0),
            ProbeLookup::Cluster(c) => (0..dirs, cluster_list(packed, c), 0..0),
            ProbeLookup::AllKept => (0..dirs, &[], dirs..len),
        };
        LightIndices {
            dirs,
            list: list.iter(),
            rest,
            len,
        }
    }

    /// The shader's colour at camera-relative `q.p` for `m`, summed over the lights of `q.lookup`.
    fn shade(&self, q: Query, m: &PhongMaterial) -> Vec3 {
        if q.lookup == ProbeLookup::NoCamera {
            return Vec3::ZERO;
        }
        let v = view_vector(&self.packed.frame, q.p, q.n);
        let mut c = m.k_a * Vec3::from(self.packed.frame.ambient);
        for i in self.light_indices(q.lookup) {
            let light = &self.packed.lights[i];
            if out_of_range(light, q.p) {
                continue;
            }
            let (l, factor) = incidence(light, q.p, q.n);
            if factor == 0.0 {
                continue; // adds exactly 0 (every term is finite and ≥ 0)
            }
            let t = surface_terms(light, l, factor, q.n, v, m);
            c += t.factor * (t.diffuse + t.specular);
        }
        c
    }

    /// Irradiance at world-space `point` on a surface facing `normal`: the
    /// shader's colour for `k_a = k_d = 1, k_s = 0`, ambient included.
    pub fn irradiance(&self, point: impl Into<DVec3>, normal: Vec3) -> Result<Vec3, ProbeError> {
        Ok(self.shade(self.query(point.into(), normal)?, &WHITE_LAMBERT))
    }

    /// Rec. 709 luminance of [`irradiance`](Self::irradiance): one number for "how lit is it here".
    pub fn light_level(&self, point: impl Into<DVec3>, normal: Vec3) -> Result<f32, ProbeError> {
        Ok(LUMINANCE.dot(self.irradiance(point, normal)?))
    }

    /// The linear colour the shader produces at world-space `point` with `normal` for `material`.
    pub fn color(&self, point: impl Into<DVec3>, normal: Vec3, material: &PhongMaterial) -> Result<Vec3, ProbeError> {
        self.color_with(point, normal, material, None)
    }

    /// As [`color`](Self::color), with the lookup forced to `lookup` when given
    /// (for instance [`ProbeLookup::AllKept`] to sum every kept light at an in-view point).
    pub fn color_with(
        &self,
        point: impl Into<DVec3>,
        normal: Vec3,
        material: &PhongMaterial,
        lookup: Option<ProbeLookup>,
    ) -> Result<Vec3, ProbeError> {
        check_material(material)?;
        let mut q = self.query(point.into(), normal)?;
        if let (Some(l), true) = (lookup, q.lookup != ProbeLookup::NoCamera) {
            q.lookup = l;
        }
        Ok(self.shade(q, material))
    }

    /// The lights reaching world-space `point` on the side `normal` faces
    /// (`att · cone > 0` and `N·L > 0`), in the order the shader sums them.
    pub fn reaching(&self, point: impl Into<DVec3>, normal: Vec3) -> Result<Reaching<'a>, ProbeError> {
        let q = self.query(point.into(), normal)?;
        Ok(Reaching {
            packed: self.packed,
            indices: self.light_indices(q.lookup),
            p: q.p,
            n: q.n,
        })
    }
}

/// The iterator of [`Probe::light_indices`]. Indices past the light array
/// (possible only in a half-rebuilt frame) are skipped.
#[derive(Clone, Debug)]
pub struct LightIndices<'a> {
    dirs: Range<usize>,
    list: std::slice::Iter<'a, u32>,
    rest: Range<usize>,
    len: usize,
}

impl Iterator for LightIndices<'_> {
    type Item = usize;

    fn next(&mut self) -> Option<usize> {
        if let Some(i) = self.dirs.next() {
            return Some(i);
        }
        for &i in self.list.by_ref() {
            if (i as usize) < self.len {
                return Some(i as usize);
            }
        }
        self.rest.next()
    }
}

/// The iterator of [`Probe::reaching`].
#[derive(Clone, Debug)]
pub struct Reaching<'a> {
    packed: &'a PackedLights,
    indices: LightIndices<'a>,
    p: Vec3,
    n: Vec3,
}

impl Iterator for Reaching<'_> {
    type Item = LightReach;

    fn next(&mut self) -> Option<LightReach> {
        for i in self.indices.by_ref() {
            let light = &self.packed.lights[i];
            if out_of_range(light, self.p) {
                continue;
            }
            let (l, factor) = incidence(light, self.p, self.n);
            let ndl = self.n.dot(l);
            if factor > 0.0 && ndl > 0.0 {
                return Some(LightReach {
                    entity: self.packed.entities.get(i).copied().unwrap_or(Entity::PLACEHOLDER),
                    index: i,
                    direction: l,
                    factor,
                    irradiance: factor * (Vec3::from(light.diffuse) * ndl),
                });
            }
        }
        None
    }
}

/// A cluster's list, or nothing if the lists do not cover it (a half-rebuilt frame).
fn cluster_list(packed: &PackedLights, cluster: usize) -> &[u32] {
    let Some(r) = packed.lists.ranges.get(cluster) else {
        return &[];
    };
    let (start, end) = (r.offset as usize, r.offset as usize + r.count as usize);
    packed.lists.indices.get(start..end).unwrap_or(&[])
}

/// The light probe as a system parameter: `fn my_system(probe: LightProbe)`.
/// See the [module docs](self) for what it answers and which frame it sees.
#[derive(SystemParam)]
pub struct LightProbe<'w> {
    packed: Res<'w, PackedLights>,
}

impl LightProbe<'_> {
    /// The [`Probe`] over this frame's packed lights.
    pub fn probe(&self) -> Probe<'_> {
        Probe::new(&self.packed)
    }

    /// See [`Probe::has_camera`].
    pub fn has_camera(&self) -> bool {
        self.probe().has_camera()
    }

    /// See [`Probe::irradiance`].
    pub fn irradiance(&self, point: impl Into<DVec3>, normal: Vec3) -> Result<Vec3, ProbeError> {
        self.probe().irradiance(point, normal)
    }

    /// See [`Probe::light_level`].
    pub fn light_level(&self, point: impl Into<DVec3>, normal: Vec3) -> Result<f32, ProbeError> {
        self.probe().light_level(point, normal)
    }

    /// See [`Probe::color`].
    pub fn color(&self, point: impl Into<DVec3>, normal: Vec3, material: &PhongMaterial) -> Result<Vec3, ProbeError> {
        self.probe().color(point, normal, material)
    }

    /// See [`Probe::reaching`].
    pub fn reaching(&self, point: impl Into<DVec3>, normal: Vec3) -> Result<Reaching<'_>, ProbeError> {
        self.probe().reaching(point, normal)
    }
}
