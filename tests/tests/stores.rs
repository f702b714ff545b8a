//! Meshes and textures can be removed: the renderer frees their GPU memory
//! the next frame, a stale handle draws nothing, and a reused slot draws the
//! new value.

use glam::Vec3;
use lantern::prelude::*;
use lantern::{BaseColorTexture, Texture, Textures};

fn frame(app: &mut bevy_app::App) -> (lantern::GpuMemory, lantern::FrameImage, usize) {
    let image = lantern_tests::render(app);
    let memory = app.world().resource::<LanternRenderer>().renderer.memory();
    let draws = app.world().resource::<LightingStats>().draws;
    (memory, image, draws)
}

#[test]
fn removing_a_mesh_or_texture_frees_it_and_a_stale_handle_draws_nothing() {
    let ctx = lantern_tests::require_gpu!();
    let mut app = lantern_tests::app(&ctx, 64, 64);
    app.init_resource::<Textures>();
    lantern_tests::set_camera(
        &mut app,
        Camera::default(),
        Transform::from_xyz(0.0, 0.0, 4.0).looking_at(Vec3::ZERO, Vec3::Y),
    );
    app.world_mut()
        .spawn((PointLight::new(Vec3::splat(5.0)), Transform::from_xyz(1.0, 1.0, 3.0)));
    let (empty, _, _) = frame(&mut app);
    assert_eq!(empty.meshes, 0);

    let world = app.world_mut();
    let sphere = world.resource_mut::<Meshes>().add(Mesh::uv_sphere(1.0, 32, 16));
    let texture = Texture::solid([200, 100, 50, 255]);
    let tex = world.resource_mut::<Textures>().add(texture);
    let drawn = world
        .spawn((
            sphere,
            Transform::IDENTITY,
            PhongMaterial::matte(Vec3::ONE),
            BaseColorTexture(tex),
        ))
        .id();
    let (with, image, draws) = frame(&mut app);
    assert_eq!(draws, 1);
    assert!(with.meshes > 0 && with.textures > empty.textures);
    let covered = image.color.iter().filter(|c| c[3] > 0.0).count();
    assert!(covered > 100, "the sphere covers {covered} pixels");

    // Remove both while the entity still refers to them: nothing is drawn, no error.
    let world = app.world_mut();
    assert!(world.resource_mut::<Meshes>().remove(sphere).is_some());
    assert!(world.resource_mut::<Textures>().remove(tex).is_some());
    let (freed, image, draws) = frame(&mut app);
    assert_eq!(
        (freed.meshes, freed.textures),
        (empty.meshes, empty.textures),
        "GPU memory freed"
    );
    assert_eq!(draws, 0);
    assert!(image.color.iter().all(|c| c[3] == 0.0), "a stale handle draws nothing");

    // The slot is reused by a smaller mesh: the old handle still draws nothing,
    // the new one draws the new mesh.
    let cube = app.world_mut().resource_mut::<Meshes>().add(Mesh::cube(1.0));
    assert_eq!(cube.index(), sphere.index());
    let (_, _, draws) = frame(&mut app);
    assert_eq!(draws, 0, "the entity still holds the removed sphere's handle");
    app.world_mut().entity_mut(drawn).insert(cube);
    let (reused, image, draws) = frame(&mut app);
    assert_eq!(draws, 1);
    assert!(
        reused.meshes > 0 && reused.meshes < with.meshes,
        "the cube is smaller than the sphere"
    );
    let untextured = image.color.iter().filter(|c| c[3] > 0.0).count();
    assert!(untextured > 100, "the cube draws, untextured (its texture is gone)");
    assert_eq!(image.non_finite_count(), 0);
}
