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

/// A camera looking down its transform's local −Z: perspective by default,
/// orthographic when [`Camera::ortho_half_height`] is set.
/// The first entity with a `Camera` is the view; it requires a [`Transform`].
///
/// Both projections are reversed-Z: the near plane maps to depth 1 and the
/// far plane to depth 0. An orthographic camera sees the box
/// `|x| ≤ h · aspect`, `|y| ≤ h`, `near ≤ −z ≤ far` of its view space
/// (`h` the half-height), and its view vector `V` is the same at every
/// point: `−forward` (see [`crate::reference`]).
///
/// ```
/// use lantern::Camera;
/// // A top-down camera that sees 20 world units from the top of the screen to the bottom.
/// let cam = Camera::orthographic(10.0, 0.0, 100.0);
/// assert!(cam.is_orthographic());
/// assert_eq!(Camera::default().fov_y, 60f32.to_radians());
/// ```
#[derive(Component, Clone, Copy, Debug, PartialEq)]
#[require(Transform)]
pub struct Camera {
    /// Vertical field of view in radians, in (0, π), for a perspective camera
    /// (unused by an orthographic one). Default: 60°.
    pub fov_y: f32,
    /// Near plane distance: > 0 for a perspective camera, ≥ 0 for an
    /// orthographic one. Default: 0.1.
    pub near: f32,
    /// Far plane distance, > near. Default: 1000.
    pub far: f32,
    /// `Some(h)`: orthographic, seeing `2h` world units from the bottom of the
    /// screen to the top (and `2h · aspect` across); `h > 0`. `None` (the
    /// default): perspective with [`Camera::fov_y`].
    pub ortho_half_height: Option<f32>,
}

impl Default for Camera {
    fn default() -> Self {
        Self::perspective(60f32.to_radians(), 0.1, 1000.0)
    }
}

impl Camera {
    /// A perspective camera with vertical field of view `fov_y` (radians).
    pub fn perspective(fov_y: f32, near: f32, far: f32) -> Self {
        Self {
            fov_y,
            near,
            far,
            ortho_half_height: None,
        }
    }

    /// An orthographic camera seeing `2 · half_height` world units from the
    /// bottom of the screen to the top, between `near` (≥ 0) and `far` along its −Z.
    /// The width follows the viewport's aspect ratio.
    pub fn orthographic(half_height: f32, near: f32, far: f32) -> Self {
        Self {
            fov_y: 60f32.to_radians(),
            near,
            far,
            ortho_half_height: Some(half_height),
        }
    }

    /// Whether the camera is orthographic.
    pub fn is_orthographic(&self) -> bool {
        self.ortho_half_height.is_some()
    }

    /// The reversed-Z projection (near → depth 1, far → depth 0) for `aspect = width / height`.
    pub fn projection(&self, aspect: f32) -> Mat4 {
        match self.ortho_half_height {
            None => glam::camera::rh::proj::directx::perspective(self.fov_y, aspect, self.far, self.near),
            Some(h) => {
                let w = h * aspect;
                // Swapping near and far reverses Z: view depth `near` → 1, `far` → 0.
                glam::camera::rh::proj::directx::orthographic(-w, w, -h, h, self.far, self.near)
            }
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec4;

    fn depth_of(m: Mat4, view: Vec3) -> (Vec3, f32) {
        let c = m * view.extend(1.0);
        (c.truncate() / c.w, c.w)
    }

    #[test]
    fn orthographic_projection_is_reversed_z_and_fills_the_box() {
        let cam = Camera::orthographic(4.0, 0.0, 100.0);
        let m = cam.projection(2.0);
        let (near, w) = depth_of(m, Vec3::new(8.0, 4.0, 0.0));
        assert_eq!(w, 1.0);
        assert!((near - Vec3::new(1.0, 1.0, 1.0)).abs().max_element() < 1e-6, "{near}");
        let (far, _) = depth_of(m, Vec3::new(-8.0, -4.0, -100.0));
        assert!((far - Vec3::new(-1.0, -1.0, 0.0)).abs().max_element() < 1e-6, "{far}");
        // Linear in depth.
        let (mid, _) = depth_of(m, Vec3::new(0.0, 0.0, -25.0));
        assert!((mid.z - 0.75).abs() < 1e-6, "{mid}");
        assert_eq!(m * Vec4::new(0.0, 0.0, -50.0, 1.0), Vec4::new(0.0, 0.0, 0.5, 1.0));
        // Perspective stays reversed-Z too.
        let p = Camera::default().projection(1.0);
        assert!((depth_of(p, Vec3::new(0.0, 0.0, -0.1)).0.z - 1.0).abs() < 1e-6);
        assert!(depth_of(p, Vec3::new(0.0, 0.0, -1000.0)).0.z.abs() < 1e-6);
        assert!(!Camera::default().is_orthographic() && cam.is_orthographic());
    }
}
