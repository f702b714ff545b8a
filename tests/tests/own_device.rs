//! Bring your own device: the test creates its own wgpu instance, adapter,
//! device and queue (default limits, as a game would), hands them to
//! Lantern, has Lantern draw into the test's texture within `app.update()`,
//! draws its own "HUD" rectangle over part of it, and reads the texture back:
//! Lantern's pixels equal the headless render of the same scene within one
//! 8-bit step, the HUD is on top, and uncovered pixels keep the game's
//! background (`Load`) or get Lantern's clear colour (`Clear`).

use bevy_app::App;
use glam::Vec3;
use lantern::prelude::*;
use lantern::render::output::read_back_rgba8;
use lantern::{FrameImage, GpuContext, OutputStatus};
use lantern_tests::{render, set_camera, showcase};

const W: u32 = 192;
const H: u32 = 108;
const FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
/// The HUD rectangle: x, y, width, height.
const HUD: (u32, u32, u32, u32) = (20, 70, 80, 24);
const HUD_WGSL: &str = "
@vertex fn vs(@builtin(vertex_index) i: u32) -> @builtin(position) vec4<f32> {
    return vec4<f32>(f32((i << 1u) & 2u) * 2.0 - 1.0, f32(i & 2u) * 2.0 - 1.0, 0.0, 1.0);
}
@fragment fn fs() -> @location(0) vec4<f32> { return vec4<f32>(0.0, 1.0, 0.0, 1.0); }
";

/// The game's own device, created without Lantern's help.
fn game_device() -> GpuContext {
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(instance.request_adapter(&Default::default())).expect("adapter");
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("the game's device"),
        ..Default::default()
    }))
    .expect("device");
    GpuContext::from_parts(instance, adapter, device, queue)
}

fn place_scene(app: &mut App) {
    showcase(app, Vec3::ZERO);
    set_camera(
        app,
        Camera::default(),
        Transform::from_xyz(1.0, 3.0, 8.0).looking_at(Vec3::new(0.0, 0.5, 0.0), Vec3::Y),
    );
}

/// The reference: the same scene rendered headless on Lantern's own device.
fn headless_reference() -> Option<FrameImage> {
    let ctx = lantern_tests::gpu()?;
    let mut app = lantern_tests::app(&ctx, W, H);
    place_scene(&mut app);
    Some(render(&mut app))
}

fn clear(device: &wgpu::Device, view: &wgpu::TextureView, color: wgpu::Color) -> wgpu::CommandBuffer {
    let mut enc = device.create_command_encoder(&Default::default());
    enc.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some("game background"),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations {
                load: wgpu::LoadOp::Clear(color),
                store: wgpu::StoreOp::Store,
            },
        })],
        ..Default::default()
    });
    enc.finish()
}

/// The game's HUD: a green rectangle drawn with its own pipeline and a scissor.
fn hud(ctx: &GpuContext, view: &wgpu::TextureView) -> wgpu::CommandBuffer {
    let device = &ctx.device;
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("hud"),
        source: wgpu::ShaderSource::Wgsl(HUD_WGSL.into()),
    });
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("hud"),
        layout: None,
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs"),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: Default::default(),
        depth_stencil: None,
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs"),
            compilation_options: Default::default(),
            targets: &[Some(FORMAT.into())],
        }),
        multiview_mask: None,
        cache: None,
    });
    let mut enc = device.create_command_encoder(&Default::default());
    {
        let mut pass = enc.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("hud"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Load,
                    store: wgpu::StoreOp::Store,
                },
            })],
            ..Default::default()
        });
        pass.set_pipeline(&pipeline);
        pass.set_scissor_rect(HUD.0, HUD.1, HUD.2, HUD.3);
        pass.draw(0..3, 0..1);
    }
    enc.finish()
}

fn in_hud(x: u32, y: u32) -> bool {
    (HUD.0..HUD.0 + HUD.2).contains(&x) && (HUD.1..HUD.1 + HUD.3).contains(&y)
}

/// One frame of a game that owns the device: background, Lantern, HUD.
/// Returns the read-back texture and what the Render stage reported.
fn game_frame(load: OutputLoad) -> Option<(image::RgbaImage, OutputStatus)> {
    lantern_tests::gpu()?; // skip (or fail under CI) without an adapter
    let ctx = game_device();
    let mut app = App::new();
    app.insert_resource(ctx.clone());
    app.add_plugins(LanternPlugin::headless(W, H));
    place_scene(&mut app);
    let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("the game's frame"),
        size: wgpu::Extent3d {
            width: W,
            height: H,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let view = texture.create_view(&Default::default());
    let background = wgpu::Color {
        r: 0.2,
        g: 0.0,
        b: 0.4,
        a: 1.0,
    };
    ctx.queue.submit([clear(&ctx.device, &view, background)]);
    app.world_mut().resource_mut::<OutputTarget>().view = Some(OutputView::new(view.clone(), FORMAT, load));
    app.update();
    let status = app.world().resource::<OutputTarget>().last.clone();
    let r = app.world().resource::<LanternRenderer>();
    assert!(
        r.renderer.context().device == ctx.device,
        "Lantern draws with the game's device"
    );
    ctx.queue.submit([hud(&ctx, &view)]);
    Some((read_back_rgba8(&ctx, &texture).expect("readback").image, status))
}

fn srgb8(v: f64) -> u8 {
    (lantern::render::srgb_encode(v as f32) * 255.0).round() as u8
}

#[test]
fn lantern_draws_into_the_games_texture_under_its_hud() {
    let Some((image, status)) = game_frame(OutputLoad::Load) else {
        return;
    };
    let reference = headless_reference().expect("adapter");
    assert_eq!(status, OutputStatus::Written { scene: true });
    let want8 = reference.to_srgb8();
    let background = [srgb8(0.2), 0, srgb8(0.4)];
    let (mut hud_px, mut lantern_px, mut background_px, mut worst) = (0, 0, 0, 0u8);
    for (i, px) in image.pixels().enumerate() {
        let (x, y) = (i as u32 % W, i as u32 / W);
        let got = [px[0], px[1], px[2]];
        if in_hud(x, y) {
            assert_eq!(got, [0, 255, 0], "HUD pixel ({x}, {y})");
            hud_px += 1;
        } else if reference.color[i][3] > 0.0 {
            let want = want8.get_pixel(x, y).0;
            worst = worst.max((0..3).map(|k| got[k].abs_diff(want[k])).max().unwrap());
            lantern_px += 1;
        } else {
            assert_eq!(
                got, background,
                "uncovered pixel ({x}, {y}) keeps the game's background"
            );
            background_px += 1;
        }
    }
    println!("HUD {hud_px} px, Lantern {lantern_px} px (worst {worst} steps), background {background_px} px");
    assert_eq!(hud_px, (HUD.2 * HUD.3) as usize);
    assert!(lantern_px > (W * H / 3) as usize, "Lantern's scene is in the read-back");
    assert!(
        background_px > 0,
        "the game's background shows where Lantern drew nothing"
    );
    assert!(
        worst <= 1,
        "Lantern's pixels are {worst} steps from the headless render"
    );
    // The HUD covers part of the scene: some HUD pixels were Lantern's in the reference.
    let hud_over_scene = (0..W * H)
        .filter(|&i| in_hud(i % W, i / W) && reference.color[i as usize][3] > 0.0)
        .count();
    assert!(hud_over_scene > 0, "the HUD rectangle should overlap the scene");
}

#[test]
fn clear_replaces_the_games_background() {
    let red = wgpu::Color {
        r: 1.0,
        g: 0.0,
        b: 0.0,
        a: 1.0,
    };
    let Some((image, _)) = game_frame(OutputLoad::Clear(red)) else {
        return;
    };
    let reference = headless_reference().expect("adapter");
    let uncovered = image
        .pixels()
        .enumerate()
        .filter(|(i, _)| reference.color[*i][3] == 0.0 && !in_hud(*i as u32 % W, *i as u32 / W))
        .map(|(_, p)| [p[0], p[1], p[2]])
        .collect::<Vec<_>>();
    assert!(!uncovered.is_empty());
    assert!(
        uncovered.iter().all(|p| *p == [255, 0, 0]),
        "uncovered pixels get the clear colour"
    );
}
