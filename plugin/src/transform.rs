//! Cameras, and how Lantern reads Bevy's transforms.
//!
//! Lantern has no transform type of its own: lights, cameras and meshes use
//! `bevy_transform`'s [`Transform`] (re-exported here), parented with
//! `ChildOf`, and Lantern reads the propagated [`GlobalTransform`]. Every
//! Lantern component that needs a place in the world *requires* a
//! `Transform`, so spawning a light without one gives it the identity instead
//! of being silently ignored.
//!
//! # Precision
//! `GlobalTransform` is f32. Lantern turns it into camera-relative data once
//! per frame ([`relative_affine`], and `p − camera` for light positions), so a
//! scene near 1e5 keeps the precision of its f32 positions: the camera's f32
//! translation is subtracted in f64 and the difference rounded once.

pub use bevy_transform::components::{GlobalTransform, Transform};

use bevy_ecs::prelude::*;
use glam::{DAffine3, DMat3, DVec3, Mat4, Vec3};

/// A perspective camera looking down its transform's local −Z.
/// The first entity with a `Camera` is the view; it requires a [`Transform`].
#[derive(Component, Clone, Copy, Debug, PartialEq)]
#[require(Transform)]
pub struct Camera {
    /// Vertical field of view in radians. Default: 60°.
    pub fov_y: f32,
    /// Near plane distance, > 0. Default: 0.1.
    pub near: f32,
    /// Far plane distance, > near. Default: 1000.
    pub far: f32,
}

impl Default for Camera {
    fn default() -> Self {
        Self {
            fov_y: 60f32.to_radians(),
            near: 0.1,
            far: 1000.0,
        }
    }
}

impl Camera {
    /// The reversed-Z projection (near → depth 1, far → depth 0) for `aspect = width / height`.
    pub fn projection(&self, aspect: f32) -> Mat4 {
        glam::camera::rh::proj::directx::perspective(self.fov_y, aspect, self.far, self.near)
    }
}

/// The model matrix of `g` in f64, translated so that `origin` is at zero.
/// Used to keep scenes near 1e5 precise: the GPU sees camera-relative data.
pub fn relative_affine(g: &GlobalTransform, origin: DVec3) -> DAffine3 {
    let a = g.affine();
    let m = DMat3::from_cols(
        Vec3::from(a.matrix3.x_axis).as_dvec3(),
        Vec3::from(a.matrix3.y_axis).as_dvec3(),
        Vec3::from(a.matrix3.z_axis).as_dvec3(),
    );
    DAffine3::from_mat3_translation(m, Vec3::from(a.translation).as_dvec3() - origin)
}

/// The local −Z axis of `g` in world space (the way a camera, spot or
/// directional light faces), not normalized: scale stretches it, and a
/// degenerate (zero-scale) transform gives a zero vector, which light
/// validation rejects. Normalize it to get the direction.
pub fn forward(g: &GlobalTransform) -> Vec3 {
    -Vec3::from(g.affine().matrix3.z_axis)
}
