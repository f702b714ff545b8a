//! The output pass: tone mapping and sRGB encoding against their CPU twins
//! for every 8-bit format, linear float targets, the clear colour on
//! uncovered pixels, refused views, and the Render stage's `OutputTarget`
//! statuses (no camera, skipped render).

use glam::Vec3;
use lantern::prelude::*;
use lantern::render::srgb_encode;
use lantern::render::{OutputEncoding, output};
use lantern::{FrameImage, GpuContext, OutputStatus, RenderError};
use lantern_tests::{app, render, require_gpu, set_camera, showcase};

const W: u32 = 160;
const H: u32 = 96;

fn scene(ctx: &GpuContext) -> bevy_app::App {
    let mut a = app(ctx, W, H);
    showcase(&mut a, Vec3::ZERO);
    set_camera(
        &mut a,
        Camera::default(),
        Transform::from_xyz(0.0, 3.0, 8.0).looking_at(Vec3::new(0.0, 0.5, 0.0), Vec3::Y),
    );
    a
}

fn to8(v: f32) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// What the pass should store for an HDR texel, as 8-bit values before any
/// hardware sRGB encoding (for sRGB formats: the encoded result the hardware stores).
fn expected(hdr: [f32; 4], tone: ToneMapping) -> [u8; 3] {
    let c = tone.apply(Vec3::new(hdr[0], hdr[1], hdr[2]));
    [to8(srgb_encode(c.x)), to8(srgb_encode(c.y)), to8(srgb_encode(c.z))]
}

fn max_step(a: [u8; 3], b: [u8; 3]) -> u8 {
    (0..3).map(|k| a[k].abs_diff(b[k])).max().unwrap()
}

fn brightened(frame: &FrameImage) -> bool {
    frame.color.iter().any(|c| c[0].max(c[1]).max(c[2]) > 1.0)
}

#[test]
fn every_8bit_format_and_tone_curve_matches_the_cpu_twin() {
    let ctx = require_gpu!();
    let mut a = scene(&ctx);
    // Brighten so the tone curves see values above 1.
    a.world_mut().resource_mut::<LightingSettings>().exposure = 3.0;
    let hdr = render(&mut a);
    assert!(brightened(&hdr), "the scene should have values above 1");
    let clear = wgpu::Color {
        r: 0.25,
        g: 0.5,
        b: 0.75,
        a: 1.0,
    };
    use wgpu::TextureFormat as F;
    for format in [F::Rgba8UnormSrgb, F::Rgba8Unorm, F::Bgra8UnormSrgb, F::Bgra8Unorm] {
        // The clear colour is stored as given; an sRGB format encodes it.
        let bg = if format.is_srgb() {
            [clear.r, clear.g, clear.b].map(|v| to8(srgb_encode(v as f32)))
        } else {
            [clear.r, clear.g, clear.b].map(|v| to8(v as f32))
        };
        let encoding = OutputEncoding::for_format(format);
        assert_eq!(
            encoding,
            if format.is_srgb() {
                OutputEncoding::Hardware
            } else {
                OutputEncoding::Shader
            }
        );
        for tone in [ToneMapping::None, ToneMapping::AcesFitted, ToneMapping::AgX] {
            let mut r = a.world_mut().resource_mut::<LanternRenderer>();
            let out = r
                .renderer
                .read_back_output(format, OutputLoad::Clear(clear), tone)
                .expect("output");
            assert_eq!(out.image.dimensions(), (W, H));
            let (mut covered, mut worst) = (0, 0);
            for (px, c) in out.image.pixels().zip(&hdr.color) {
                let got = [px[0], px[1], px[2]];
                assert_eq!(px[3], 255, "{format:?}: alpha");
                if c[3] > 0.0 {
                    covered += 1;
                    worst = worst.max(max_step(got, expected(*c, tone)));
                } else {
                    assert_eq!(
                        got, bg,
                        "{format:?} {tone:?}: an uncovered pixel is not the clear colour"
                    );
                }
            }
            println!("{format:?} {tone:?}: {covered} covered px, worst difference {worst} steps");
            assert!(covered > (W * H / 4) as usize, "too little covered");
            assert!(worst <= 1, "{format:?} {tone:?}: {worst} steps from the CPU twin");
        }
    }
}

#[test]
fn tone_curves_are_monotone_and_bounded() {
    for tone in [ToneMapping::None, ToneMapping::AcesFitted, ToneMapping::AgX] {
        // AgX's polynomial fit dips by about 5e-6 just below its white point (a fraction of an 8-bit step).
        let slack = if tone == ToneMapping::AgX { 1e-5 } else { 1e-6 };
        let mut last = -1.0f32;
        for i in 0..=2000 {
            let v = i as f32 * 0.01;
            let y = tone.apply(Vec3::splat(v)).x;
            assert!((0.0..=1.0).contains(&y), "{tone:?}({v}) = {y}");
            assert!(y >= last - slack, "{tone:?} not monotone at {v}: {y} < {last}");
            last = y;
        }
        assert_eq!(
            tone.apply(Vec3::new(f32::NAN, -1.0, f32::INFINITY)).x,
            tone.apply(Vec3::ZERO).x
        );
    }
    // None is exact below 1; the filmic curves compress: 4.0 maps well below clipping in at least one.
    assert_eq!(ToneMapping::None.apply(Vec3::splat(0.3)), Vec3::splat(0.3));
    assert!(ToneMapping::AcesFitted.apply(Vec3::splat(4.0)).x < 1.0);
    assert!(ToneMapping::AgX.apply(Vec3::splat(4.0)).x < 1.0);
}

/// Reads an `Rgba32Float` texture back.
fn read_f32(ctx: &GpuContext, texture: &wgpu::Texture) -> Vec<[f32; 4]> {
    let (w, h) = (texture.width(), texture.height());
    let row = w as u64 * 16;
    let padded = row.next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT as u64);
    let buf = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: padded * h as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut enc = ctx.device.create_command_encoder(&Default::default());
    enc.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buf,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded as u32),
                rows_per_image: None,
            },
        },
        texture.size(),
    );
    ctx.queue.submit([enc.finish()]);
    buf.map_async(wgpu::MapMode::Read, .., |_| {});
    ctx.device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    let view = buf.get_mapped_range(..).unwrap();
    let mut out = Vec::new();
    for y in 0..h as u64 {
        let start = (y * padded) as usize;
        out.extend(
            view[start..start + row as usize]
                .chunks_exact(16)
                .map(bytemuck::pod_read_unaligned::<[f32; 4]>),
        );
    }
    out
}

fn target(ctx: &GpuContext, format: wgpu::TextureFormat, usage: wgpu::TextureUsages) -> wgpu::Texture {
    ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("test target"),
        size: wgpu::Extent3d {
            width: W,
            height: H,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage,
        view_formats: &[],
    })
}

#[test]
fn a_float_target_receives_linear_values_unclamped() {
    let ctx = require_gpu!();
    let mut a = scene(&ctx);
    a.world_mut().resource_mut::<LightingSettings>().exposure = 3.0;
    let hdr = render(&mut a);
    let usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
    let tex = target(&ctx, wgpu::TextureFormat::Rgba32Float, usage);
    assert_eq!(OutputEncoding::for_format(tex.format()), OutputEncoding::Linear);
    let view = OutputView::of_texture(&tex, OutputLoad::Clear(wgpu::Color::TRANSPARENT));
    let mut r = a.world_mut().resource_mut::<LanternRenderer>();
    r.renderer.write_output(&view, ToneMapping::None, true).unwrap();
    let got = read_f32(&ctx, &tex);
    let mut above_one = 0;
    for (g, c) in got.iter().zip(&hdr.color) {
        if c[3] > 0.0 {
            assert_eq!(&g[..3], &c[..3], "a float target gets the exact linear value");
            above_one += (c[0] > 1.0) as usize;
        } else {
            assert_eq!(*g, [0.0; 4]);
        }
    }
    assert!(above_one > 0, "values above 1 must survive unclamped");
    // With a tone curve, the float target holds exactly the curve's output range.
    r.renderer.write_output(&view, ToneMapping::AcesFitted, true).unwrap();
    let toned = read_f32(&ctx, &tex);
    for (g, c) in toned.iter().zip(&hdr.color) {
        if c[3] > 0.0 {
            let want = ToneMapping::AcesFitted.apply(Vec3::new(c[0], c[1], c[2]));
            assert!((Vec3::new(g[0], g[1], g[2]) - want).abs().max_element() < 1e-4);
        }
    }
}

#[test]
fn views_that_cannot_be_rendered_to_are_refused() {
    let ctx = require_gpu!();
    let mut a = scene(&ctx);
    render(&mut a);
    let depth = target(
        &ctx,
        wgpu::TextureFormat::Depth32Float,
        wgpu::TextureUsages::RENDER_ATTACHMENT,
    );
    let no_attachment = target(
        &ctx,
        wgpu::TextureFormat::Rgba8Unorm,
        wgpu::TextureUsages::COPY_SRC | wgpu::TextureUsages::TEXTURE_BINDING,
    );
    let integer = target(
        &ctx,
        wgpu::TextureFormat::Rgba8Uint,
        wgpu::TextureUsages::RENDER_ATTACHMENT,
    );
    let ok = target(
        &ctx,
        wgpu::TextureFormat::Rgba8Unorm,
        wgpu::TextureUsages::RENDER_ATTACHMENT,
    );
    let wrong_format = OutputView::new(
        ok.create_view(&Default::default()),
        wgpu::TextureFormat::Bgra8Unorm,
        OutputLoad::Load,
    );
    let mut r = a.world_mut().resource_mut::<LanternRenderer>();
    for view in [
        OutputView::of_texture(&depth, OutputLoad::Load),
        OutputView::of_texture(&no_attachment, OutputLoad::Load),
        OutputView::of_texture(&integer, OutputLoad::Load),
        wrong_format,
    ] {
        let e = r.renderer.write_output(&view, ToneMapping::None, true).unwrap_err();
        assert!(matches!(e, RenderError::OutputTarget(_)), "{e:?}");
        println!("refused: {e}");
    }
    assert!(matches!(
        r.renderer
            .read_back_output(wgpu::TextureFormat::Rgba16Float, OutputLoad::Load, ToneMapping::None),
        Err(RenderError::OutputTarget(_))
    ));
    // The renderer still works afterwards.
    r.renderer
        .write_output(&OutputView::of_texture(&ok, OutputLoad::Load), ToneMapping::None, true)
        .unwrap();
}

#[test]
fn the_render_stage_reports_what_it_did_with_the_view() {
    let ctx = require_gpu!();
    let mut a = scene(&ctx);
    let usage = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC;
    let tex = target(&ctx, wgpu::TextureFormat::Rgba8UnormSrgb, usage);
    let red = wgpu::Color {
        r: 1.0,
        g: 0.0,
        b: 0.0,
        a: 1.0,
    };
    let set = |a: &mut bevy_app::App, skip: bool| {
        let mut t = a.world_mut().resource_mut::<OutputTarget>();
        t.view = Some(OutputView::of_texture(&tex, OutputLoad::Clear(red)));
        t.skip_render = skip;
    };
    // Nothing set: nothing written.
    a.update();
    assert_eq!(a.world().resource::<OutputTarget>().last, OutputStatus::NoView);
    set(&mut a, false);
    a.update();
    assert_eq!(
        a.world().resource::<OutputTarget>().last,
        OutputStatus::Written { scene: true }
    );
    assert!(a.world().resource::<OutputTarget>().view.is_none(), "the view is taken");
    // Skipped: lighting runs, nothing is drawn or written.
    let drawn = a.world().resource::<LanternRenderer>().renderer.frames_rendered();
    a.world_mut().resource_mut::<LightingStats>().surface.presented = 7;
    set(&mut a, true);
    a.update();
    let w = a.world();
    assert_eq!(w.resource::<OutputTarget>().last, OutputStatus::Skipped);
    assert_eq!(w.resource::<LanternRenderer>().renderer.frames_rendered(), drawn);
    assert!(
        w.resource::<LightingStats>().lights_kept > 0,
        "the lighting systems still ran"
    );
    assert_eq!(
        w.resource::<LightingStats>().surface.presented,
        7,
        "surface counters survive the per-frame reset"
    );
    // No camera: only the clear runs.
    let cam = {
        let world = a.world_mut();
        let mut q = world.query_filtered::<bevy_ecs::entity::Entity, bevy_ecs::query::With<Camera>>();
        q.single(world).unwrap()
    };
    a.world_mut().despawn(cam);
    set(&mut a, false);
    a.update();
    assert_eq!(
        a.world().resource::<OutputTarget>().last,
        OutputStatus::Written { scene: false }
    );
    let img = output::read_back_rgba8(&ctx, &tex).unwrap();
    assert!(
        img.image.pixels().all(|p| p.0 == [255, 0, 0, 255]),
        "only the clear colour"
    );
}

#[test]
fn the_included_output_shader_is_the_file_on_disk() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../shaders/output.wgsl");
    assert_eq!(std::fs::read_to_string(path).unwrap(), output::OUTPUT_WGSL);
}
