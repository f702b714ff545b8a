//! The hard cases of `docs/LIGHTING.md` as scenes, one function each, shared
//! by the GPU tests (`tests/tests/gpu_reference.rs`, which assert on them)
//! and the hard-case gallery (`lantern-benches`' `hard_cases` binary, which
//! renders each one with a false-colour error map into `docs/hard-cases/`).
//!
//! Each builder fills an empty app made by [`crate::app`] (any size) with
//! meshes, lights and the camera; [`CASES`] lists them with a one-line
//! description. The scenes are small on purpose: every pixel of every case is
//! compared with the f64 reference.

use crate::{set_camera, showcase, spawn_mesh};
use bevy_app::App;
use glam::Vec3;
use lantern::prelude::*;

/// One hard case: a name (also the image file stem), what it tests, and its scene.
#[derive(Clone, Copy, Debug)]
pub struct HardCase {
    /// Short identifier, `[a-z0-9-]`.
    pub name: &'static str,
    /// What is hard about it, one line.
    pub what: &'static str,
    /// Fills an empty app with the scene and its camera.
    pub build: fn(&mut App),
}

/// Every hard case, in the order of `docs/LIGHTING.md`'s list.
pub const CASES: &[HardCase] = &[
    HardCase {
        name: "grazing-light",
        what: "directional lights at N·L = ±1e-7 on a floor and a shininess-2048 sphere",
        build: grazing_light,
    },
    HardCase {
        name: "light-in-surface-plane",
        what: "a point light in the floor's plane: every floor pixel at N·L = 0 (the specular terminator)",
        build: light_in_the_plane_of_the_surface,
    },
    HardCase {
        name: "shininess-2048",
        what: "a sphere of shininess 2048 with its highlight in view (r^2048 amplifies rounding in r)",
        build: shininess_2048,
    },
    HardCase {
        name: "light-on-surface",
        what: "a light 1e-6 above the floor and one exactly on a sphere's surface (d = 0)",
        build: light_on_the_surface,
    },
    HardCase {
        name: "hard-spot-cone",
        what: "spot lights with inner == outer angle (θ == φ, a hard edge) and φ = π/2",
        build: hard_spot_cone,
    },
    HardCase {
        name: "zero-denormal-normals",
        what: "a quad with zero vertex normals (face normal used) and one with a 1e-40 normal component",
        build: degenerate_and_denormal_normals,
    },
    HardCase {
        name: "offset-1e5",
        what: "the showcase (every light kind) moved to (1e5, 0, -1e5), camera-relative shading",
        build: far_from_the_origin,
    },
    HardCase {
        name: "near-1e-3-far-1e5",
        what: "objects from 1 cm to 10 km with a 1e-3 near and a 1e5 far plane (cluster slicing)",
        build: tiny_near_plane_huge_far_plane,
    },
    HardCase {
        name: "intensity-1e6",
        what: "a point light of intensity 1e6 over a floor (HDR range)",
        build: hdr_intensity_1e6,
    },
];

/// The showcase at 1e5 from the origin, seen from 6, 5, 8 away.
pub fn far_from_the_origin(app: &mut App) {
    let offset = far_offset();
    showcase(app, offset);
    let eye = offset + Vec3::new(6.0, 5.0, 8.0);
    set_camera(
        app,
        Camera::default(),
        Transform::from_translation(eye).looking_at(offset, Vec3::Y),
    );
}

/// Where [`far_from_the_origin`] puts the showcase.
pub fn far_offset() -> Vec3 {
    Vec3::new(1e5, 0.0, -1e5)
}

/// A floor and a sphere; one light 1e-6 above the floor, one exactly on the
/// sphere's top (d = 0 there).
pub fn light_on_the_surface(app: &mut App) {
    let m = PhongMaterial::glossy(Vec3::ONE, 0.5, 16.0);
    spawn_mesh(app, Mesh::plane(4.0, 8), Transform::IDENTITY, m);
    spawn_mesh(
        app,
        Mesh::uv_sphere(0.5, 48, 24),
        Transform::from_xyz(-1.0, 0.5, 0.0),
        m,
    );
    app.world_mut().spawn((
        PointLight::new(Vec3::new(1.0, 0.5, 0.2)).with_range(2.0),
        Transform::from_xyz(0.7, 1e-6, 0.3),
    ));
    app.world_mut().spawn((
        PointLight::new(Vec3::ONE).with_range(3.0),
        Transform::from_xyz(-1.0, 1.0, 0.0),
    ));
    set_camera(
        app,
        Camera::default(),
        Transform::from_xyz(0.0, 2.5, 2.5).looking_at(Vec3::ZERO, Vec3::Y),
    );
}

/// A floor with a point light at its centre, in its plane.
pub fn light_in_the_plane_of_the_surface(app: &mut App) {
    spawn_mesh(
        app,
        Mesh::plane(4.0, 8),
        Transform::IDENTITY,
        PhongMaterial::glossy(Vec3::ONE, 0.5, 16.0),
    );
    app.world_mut()
        .spawn((PointLight::new(Vec3::ONE).with_range(3.0), Transform::IDENTITY));
    set_camera(
        app,
        Camera::default(),
        Transform::from_xyz(0.0, 2.5, 2.5).looking_at(Vec3::ZERO, Vec3::Y),
    );
}

/// A floor and a shininess-2048 sphere under two directional lights at N·L = ±1e-7 to the floor.
pub fn grazing_light(app: &mut App) {
    spawn_mesh(
        app,
        Mesh::plane(6.0, 4),
        Transform::IDENTITY,
        PhongMaterial::glossy(Vec3::ONE, 1.0, 64.0),
    );
    spawn_mesh(
        app,
        Mesh::uv_sphere(1.0, 64, 32),
        Transform::from_xyz(0.0, 1.0, 0.0),
        PhongMaterial::glossy(Vec3::ONE, 1.0, 2048.0),
    );
    for eps in [1e-7f32, -1e-7] {
        app.world_mut().spawn((
            DirectionalLight::new(Vec3::splat(0.5)),
            Transform::IDENTITY.looking_to(Vec3::new(-1.0, -eps, 0.0), Vec3::Y),
        ));
    }
    set_camera(
        app,
        Camera::default(),
        Transform::from_xyz(-1.0, 3.0, 5.0).looking_at(Vec3::ZERO, Vec3::Y),
    );
}

/// Spheres from 1 cm to 10 km away, each in its own direction so that all
/// four are in view, each with a light near it; near 1e-3, far 1e5.
pub fn tiny_near_plane_huge_far_plane(app: &mut App) {
    let m = PhongMaterial::glossy(Vec3::new(0.8, 0.7, 0.6), 0.4, 32.0);
    for (k, depth) in [0.01f32, 1.0, 100.0, 1e4].into_iter().enumerate() {
        let (x, radius) = (depth * (-0.6 + 0.4 * k as f32), depth * 0.12);
        spawn_mesh(
            app,
            Mesh::uv_sphere(radius, 32, 16),
            Transform::from_xyz(x, 0.0, -depth),
            m,
        );
        app.world_mut().spawn((
            PointLight::new(Vec3::splat(depth * depth)).with_range(depth * 2.0),
            Transform::from_xyz(x + radius * 2.0, radius * 2.0, -depth + radius * 2.0),
        ));
    }
    let cam = Camera {
        near: 1e-3,
        far: 1e5,
        ..Camera::default()
    };
    set_camera(app, cam, Transform::IDENTITY);
}

/// A floor under an unranged point light of intensity 1e6, 3 above it.
pub fn hdr_intensity_1e6(app: &mut App) {
    spawn_mesh(
        app,
        Mesh::plane(10.0, 8),
        Transform::IDENTITY,
        PhongMaterial::glossy(Vec3::splat(0.5), 0.5, 32.0),
    );
    app.world_mut()
        .spawn((PointLight::new(Vec3::splat(1e6)), Transform::from_xyz(0.0, 3.0, 0.0)));
    set_camera(
        app,
        Camera::default(),
        Transform::from_xyz(0.0, 6.0, 6.0).looking_at(Vec3::ZERO, Vec3::Y),
    );
}

/// Two quads: one with zero vertex normals, one with a denormal (1e-40) component.
pub fn degenerate_and_denormal_normals(app: &mut App) {
    let mut zero = Mesh::plane(2.0, 1);
    zero.normals.iter_mut().for_each(|n| *n = Vec3::ZERO);
    let mut denormal = Mesh::plane(2.0, 1);
    denormal
        .normals
        .iter_mut()
        .for_each(|n| *n = Vec3::new(1e-40, 1.0, 0.0));
    let m = PhongMaterial::glossy(Vec3::ONE, 0.5, 8.0);
    spawn_mesh(app, zero, Transform::from_xyz(-1.2, 0.0, 0.0), m);
    spawn_mesh(app, denormal, Transform::from_xyz(1.2, 0.0, 0.0), m);
    app.world_mut().spawn((
        PointLight::new(Vec3::splat(2.0)).with_range(5.0),
        Transform::from_xyz(0.0, 1.0, 0.5),
    ));
    set_camera(
        app,
        Camera::default(),
        Transform::from_xyz(0.0, 3.0, 3.0).looking_at(Vec3::ZERO, Vec3::Y),
    );
}

/// A finely tessellated sphere of shininess 2048 and a point light placed so
/// that its mirror highlight faces the camera.
pub fn shininess_2048(app: &mut App) {
    spawn_mesh(
        app,
        Mesh::uv_sphere(1.0, 128, 64),
        Transform::IDENTITY,
        PhongMaterial::glossy(Vec3::new(0.6, 0.2, 0.2), 1.0, 2048.0),
    );
    // Camera and light symmetric about the normal at (0, sin 0.3, cos 0.3).
    let n = Vec3::new(0.0, 0.3f32.sin(), 0.3f32.cos());
    let eye = Vec3::new(0.0, 0.0, 3.0);
    let to_eye = (eye - n).normalize();
    let to_light = 2.0 * to_eye.dot(n) * n - to_eye;
    app.world_mut().spawn((
        PointLight::new(Vec3::splat(6.0)).with_range(20.0),
        Transform::from_translation(n + to_light * 3.0),
    ));
    set_camera(
        app,
        Camera::default(),
        Transform::from_translation(eye).looking_at(Vec3::ZERO, Vec3::Y),
    );
}

/// A floor lit by a hard-edged spot (θ == φ = 0.3), a soft one beside it and
/// a φ = π/2 spot lying on its side (its axis perpendicular to the floor's normal).
pub fn hard_spot_cone(app: &mut App) {
    spawn_mesh(
        app,
        Mesh::plane(8.0, 16),
        Transform::IDENTITY,
        PhongMaterial::glossy(Vec3::splat(0.8), 0.4, 32.0),
    );
    let w = app.world_mut();
    w.spawn((
        SpotLight::new(Vec3::new(4.0, 3.0, 1.0))
            .with_angles(0.3, 0.3)
            .with_range(10.0),
        Transform::from_xyz(-1.5, 3.0, 0.0).looking_at(Vec3::new(-1.5, 0.0, 0.0), Vec3::Z),
    ));
    w.spawn((
        SpotLight::new(Vec3::new(1.0, 2.0, 4.0))
            .with_angles(0.15, 0.4)
            .with_range(10.0),
        Transform::from_xyz(1.5, 3.0, 0.0).looking_at(Vec3::new(1.5, 0.0, 0.0), Vec3::Z),
    ));
    w.spawn((
        SpotLight::new(Vec3::splat(0.6))
            .with_angles(1.0, std::f32::consts::FRAC_PI_2)
            .with_range(6.0),
        Transform::from_xyz(0.0, 0.5, -3.5).looking_to(Vec3::Z, Vec3::Y),
    ));
    set_camera(
        app,
        Camera::default(),
        Transform::from_xyz(0.0, 5.0, 5.0).looking_at(Vec3::ZERO, Vec3::Y),
    );
}
