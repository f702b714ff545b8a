//! The specular term where it matters most: a highlight must appear exactly
//! at the mirror direction, rendered on the GPU and checked against the f64
//! reference.
//!
//! The lecture's GLSL, `pow(min(0.0, dot(R, E)), p)`, never produces a
//! highlight (the base is ≤ 0), and `reflect(L, N)` with `L` pointing from the
//! surface to the light mirrors `R` to `−R`, which puts `R·V = −1` where the
//! highlight belongs. Either mistake leaves the specular channel of this
//! scene black, so this test fails on both, whatever the shader's text says.
//! See `docs/LIGHTING.md`, "Where the lecture's GLSL goes wrong".

use glam::Vec3;
use lantern::prelude::*;
use lantern_tests::*;

const W: u32 = 160;
const H: u32 = 120;

#[test]
fn highlight_appears_at_the_mirror_direction() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, W, H);
    app.insert_resource(AmbientLight { color: Vec3::ZERO });
    // Red is diffuse only, blue is specular only: the blue channel is `spec` itself.
    let material = PhongMaterial {
        k_a: Vec3::ZERO,
        k_d: Vec3::new(0.5, 0.0, 0.0),
        k_s: Vec3::new(0.0, 0.0, 1.0),
        shininess: 64.0,
    };
    spawn_mesh(&mut app, Mesh::plane(40.0, 32), Transform::IDENTITY, material);
    // Light travels along (1, −1, 0): L = (−1, 1, 0)/√2, so R = reflect(−L, N) = (1, 1, 0)/√2.
    let travel = Vec3::new(1.0, -1.0, 0.0).normalize();
    app.world_mut().spawn((
        DirectionalLight::new(Vec3::new(1.0, 0.0, 0.0)).with_specular(Vec3::new(0.0, 0.0, 1.0)),
        Transform::from_xyz(0.0, 5.0, 0.0).looking_to(travel, Vec3::Y),
    ));
    // The camera sits on the mirror ray from the origin, looking back at it:
    // at the image centre V == R, so R·V = 1 and spec = 1.
    let mirror = Vec3::new(1.0, 1.0, 0.0).normalize();
    set_camera(
        &mut app,
        Camera::default(),
        Transform::from_translation(mirror * 5.0).looking_at(Vec3::ZERO, Vec3::Y),
    );
    let img = render(&mut app);
    img.save_png(image_dir().join("specular_mirror_highlight.png")).unwrap();
    compare_with_reference(&mut app, &img).assert_within_target("mirror highlight");

    let (mut peak, mut at, mut sum, mut covered) = (0.0f32, (0u32, 0u32), 0.0f64, 0usize);
    for (i, (c, p)) in img.color.iter().zip(&img.position).enumerate() {
        if p[3] < 0.5 {
            continue;
        }
        covered += 1;
        sum += c[2] as f64;
        if c[2] > peak {
            peak = c[2];
            at = (i as u32 % W, i as u32 / W);
        }
    }
    let mean = sum / covered.max(1) as f64;
    println!(
        "specular peak {peak:.4} at {at:?} (image centre {}, {}), mean {mean:.4}",
        W / 2,
        H / 2
    );
    assert!(
        covered as u32 > W * H / 2,
        "the floor must fill the view, {covered} px covered"
    );
    assert!(peak > 0.95, "no highlight where R·V = 1: specular peak {peak}");
    let (dx, dy) = (at.0.abs_diff(W / 2), at.1.abs_diff(H / 2));
    assert!(
        dx <= 2 && dy <= 2,
        "the highlight peaks at {at:?}, not at the mirror point (image centre)"
    );
    assert!(
        mean < 0.5 * peak as f64,
        "a highlight is a spot, not a wash: mean {mean} against peak {peak}"
    );
}
