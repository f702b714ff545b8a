//! A minimal rigid transform and a perspective camera.

use bevy_ecs::prelude::*;
use glam::{DAffine3, DMat3, DQuat, DVec3, Mat4, Quat, Vec3};

/// Translation, rotation and scale of an entity in world space (no hierarchy:
/// importers flatten node trees into world transforms).
#[derive(Component, Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// World-space position.
    pub translation: Vec3,
    /// Orientation.
    pub rotation: Quat,
    /// Non-uniform scale (ignored for lights).
    pub scale: Vec3,
}

impl Default for Transform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Transform {
    /// No translation, rotation or scale.
    pub const IDENTITY: Self = Self {
        translation: Vec3::ZERO,
        rotation: Quat::IDENTITY,
        scale: Vec3::ONE,
    };

    /// A transform at `(x, y, z)`.
    pub fn from_xyz(x: f32, y: f32, z: f32) -> Self {
        Self::from_translation(Vec3::new(x, y, z))
    }

    /// A transform at `translation`.
    pub fn from_translation(translation: Vec3) -> Self {
        Self {
            translation,
            ..Self::IDENTITY
        }
    }

    /// Rotates so that local −Z points at `target`, with local +Y as close to `up` as possible.
    /// If `target` equals the translation or is parallel to `up`, a fallback up axis is used.
    pub fn looking_at(self, target: Vec3, up: Vec3) -> Self {
        self.looking_to(target - self.translation, up)
    }

    /// Rotates so that local −Z points along `direction`.
    pub fn looking_to(mut self, direction: Vec3, up: Vec3) -> Self {
        let forward = direction.normalize_or(Vec3::NEG_Z);
        let mut right = forward.cross(up);
        if right.length_squared() < 1e-12 {
            right = forward.cross(Vec3::X);
            if right.length_squared() < 1e-12 {
                right = forward.cross(Vec3::Z);
            }
        }
        let right = right.normalize();
        let up = right.cross(forward);
        self.rotation = Quat::from_mat3(&glam::Mat3::from_cols(right, up, -forward));
        self
    }

    /// Sets the scale.
    pub fn with_scale(mut self, scale: Vec3) -> Self {
        self.scale = scale;
        self
    }

    /// Sets the rotation.
    pub fn with_rotation(mut self, rotation: Quat) -> Self {
        self.rotation = rotation;
        self
    }

    /// The local −Z axis in world space (the way a camera, spot or
    /// directional light faces). Not normalized: a degenerate rotation gives a
    /// short or zero vector, which light validation rejects.
    pub fn forward(&self) -> Vec3 {
        self.rotation * Vec3::NEG_Z
    }

    /// The model matrix.
    pub fn to_matrix(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }

    /// The model matrix in f64, translated so that `origin` is at zero.
    /// Used to keep scenes near 1e5 precise: the GPU sees camera-relative data.
    pub fn relative_affine(&self, origin: DVec3) -> DAffine3 {
        let rot = DQuat::from_xyzw(
            self.rotation.x as f64,
            self.rotation.y as f64,
            self.rotation.z as f64,
            self.rotation.w as f64,
        );
        let m = DMat3::from_quat(rot) * DMat3::from_diagonal(self.scale.as_dvec3());
        DAffine3::from_mat3_translation(m, self.translation.as_dvec3() - origin)
    }
}

/// A perspective camera looking down its transform's local −Z.
/// The first entity with a `Camera` and a [`Transform`] is the view.
#[derive(Component, Clone, Copy, Debug, PartialEq)]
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
