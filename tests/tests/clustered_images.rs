//! A clustered render equals a brute-force render (one cluster holding every
//! kept light) within 1e-5, on a scene with every light kind and many lights.

use glam::Vec3;
use lantern::prelude::*;
use lantern_tests::*;

#[test]
fn clustered_equals_brute_force() {
    let ctx = require_gpu!();
    let mut app = app(&ctx, 256, 144);
    showcase(&mut app, Vec3::ZERO);
    // A field of small ranged lights, so clusters hold different lists.
    for i in 0..150 {
        let (x, z) = ((i % 15) as f32 - 7.0, (i / 15) as f32 - 5.0);
        let color = Vec3::new(0.2 + 0.1 * (i % 3) as f32, 0.3, 0.2 + 0.1 * (i % 5) as f32);
        app.world_mut().spawn((
            PointLight::new(color).with_range(1.2),
            Transform::from_xyz(x * 0.9, 0.3, z * 0.9),
        ));
    }
    for (i, eye) in [
        Vec3::new(0.0, 6.0, 9.0),
        Vec3::new(-8.0, 2.0, 3.0),
        Vec3::new(1.0, 0.5, 1.5),
    ]
    .into_iter()
    .enumerate()
    {
        set_camera(
            &mut app,
            Camera::default(),
            Transform::from_translation(eye).looking_at(Vec3::ZERO, Vec3::Y),
        );
        app.world_mut().resource_mut::<LightingSettings>().grid = ClusterGrid::default();
        let clustered = render(&mut app);
        let stats = *app.world().resource::<LightingStats>();
        app.world_mut().resource_mut::<LightingSettings>().grid = ClusterGrid::BRUTE_FORCE;
        let brute = render(&mut app);
        let max = max_rel_diff(&clustered, &brute);
        println!(
            "view {i}: clustered vs brute force max rel diff {max:.3e}; {} lights kept, {} pairs, max {} per cluster",
            stats.lights_kept, stats.cluster_light_pairs, stats.max_lights_per_cluster
        );
        if i == 0 {
            clustered.save_png(image_dir().join("clustered_field.png")).unwrap();
        }
        assert!(stats.lights_kept > 50, "{stats:?}");
        assert!(max <= 1e-5, "view {i}: clustered differs from brute force by {max}");
        compare_with_reference(&mut app, &clustered).assert_within_target(&format!("clustered view {i}"));
        // Per-fragment light counts: every pixel evaluates at least the lights that reach it.
        app.world_mut().resource_mut::<LightingSettings>().grid = ClusterGrid::default();
        let img = render(&mut app);
        let (lights, _) = reference_lights(&mut app);
        let packed = app.world().resource::<lantern::PackedLights>();
        let (mut reaching_sum, mut n) = (0usize, 0usize);
        for (k, pos) in img.position.iter().enumerate() {
            if pos[3] < 0.5 {
                continue;
            }
            let p = Vec3::new(pos[0], pos[1], pos[2]);
            let nv = img.normal[k];
            let nd = glam::DVec3::new(nv[0] as f64, nv[1] as f64, nv[2] as f64);
            let reaching = lights
                .iter()
                .filter(|l| lantern::reference::incidence(l, p.as_dvec3(), nd).1 > 0.0)
                .count();
            let evaluated =
                packed.lights_evaluated_at(k as u32 % img.width, k as u32 / img.width, p, img.width, img.height);
            assert!(
                evaluated >= reaching,
                "pixel {k}: {evaluated} evaluated < {reaching} reaching"
            );
            reaching_sum += reaching;
            n += 1;
        }
        let mean = packed.mean_lights_per_fragment(&img).unwrap();
        println!(
            "view {i}: lights per fragment: {mean:.2} evaluated, {:.2} reaching",
            reaching_sum as f64 / n as f64
        );
        assert!(
            mean < stats.lights_kept as f64 / 2.0,
            "clustering must cut the per-fragment count"
        );
    }
}
