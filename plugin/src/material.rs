//! The Phong material: [`PhongMaterial`], the per-entity material of
//! `docs/LIGHTING.md`. Its base-colour texture is in [`crate::texture`].

use bevy_ecs::prelude::*;
use glam::Vec3;

/// Largest accepted shininess exponent.
pub const MAX_SHININESS: f32 = 2048.0;

/// A classic Phong material: `I = k_a ⊙ i_a + Σ att·cone·(k_d ⊙ i_d · N·L + k_s ⊙ i_s · (R·V)^a)`.
///
/// Colours are linear RGB and non-negative; shininess is in `[0, 2048]`.
/// A material with `k_s == 0` is drawn by a pipeline without the specular term.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct PhongMaterial {
    /// Ambient reflectance `k_a`.
    pub k_a: Vec3,
    /// Diffuse reflectance `k_d`.
    pub k_d: Vec3,
    /// Specular reflectance `k_s`.
    pub k_s: Vec3,
    /// Shininess exponent `a`, in `[0, 2048]`.
    pub shininess: f32,
}

impl Default for PhongMaterial {
    /// Mid-grey, a faint white highlight, shininess 32.
    fn default() -> Self {
        Self {
            k_a: Vec3::splat(0.5),
            k_d: Vec3::splat(0.5),
            k_s: Vec3::splat(0.2),
            shininess: 32.0,
        }
    }
}

/// Draw only the front faces of this drawable's mesh: the triangles wound
/// counter-clockwise as the camera sees them (clockwise under a mirroring
/// transform, one with a negative determinant). Back faces are culled
/// before they are rasterized, which saves their setup and depth tests
/// (on the benches' floor-and-spheres scene, 5–10% of a per-pixel 720p
/// frame on lavapipe; `benches/README.md`, "Single-sided drawables").
///
/// Without it a drawable is double-sided: both faces are drawn, each lit
/// with the mesh's own normal, so a back face turned away from a light gets
/// only its ambient term. glTF materials with `doubleSided: false` (the
/// glTF default) get `SingleSided` on import, as the glTF specification asks.
///
/// ```
/// use bevy_app::App;
/// use lantern::prelude::*;
/// use lantern::material::SingleSided;
///
/// let mut app = App::new();
/// app.add_plugins(LanternPlugin::headless(64, 64));
/// let sphere = app.world_mut().resource_mut::<Meshes>().add(Mesh::uv_sphere(1.0, 16, 8));
/// // A closed mesh: its back faces are never seen.
/// app.world_mut().spawn((sphere, PhongMaterial::default(), Transform::default(), SingleSided));
/// ```
#[derive(Component, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SingleSided;

impl PhongMaterial {
    /// A material with `k_a = k_d = color` and no specular term.
    pub fn matte(color: Vec3) -> Self {
        Self {
            k_a: color,
            k_d: color,
            k_s: Vec3::ZERO,
            shininess: 0.0,
        }
    }

    /// A material with `k_a = k_d = color` and a white highlight of strength `k_s`.
    pub fn glossy(color: Vec3, k_s: f32, shininess: f32) -> Self {
        Self {
            k_a: color,
            k_d: color,
            k_s: Vec3::splat(k_s),
            shininess,
        }
    }

    /// Whether the specular term can contribute at all.
    pub fn has_specular(&self) -> bool {
        self.k_s.max_element() > 0.0
    }
}
