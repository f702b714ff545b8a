//! The wgpu HUD draws what the CPU compositor draws: the same quads over the
//! same picture, on an sRGB texture, read back, agree to within one 8-bit step.

use example_game::game::{Controller, LossReason, Outcome};
use example_game::hud::{self, HudInfo};
use example_game::hud_gpu::HudRenderer;
use lantern_tests::require_gpu;

const W: u32 = 320;
const H: u32 = 180;

fn background() -> image::RgbImage {
    image::RgbImage::from_fn(W, H, |x, y| image::Rgb([(x * 255 / W) as u8, (y * 255 / H) as u8, 90]))
}

fn gpu_draw(ctx: &lantern::GpuContext, quads: &[hud::Quad]) -> image::RgbImage {
    let (device, queue) = (&ctx.device, &ctx.queue);
    let format = wgpu::TextureFormat::Rgba8UnormSrgb;
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("hud test"),
        size: wgpu::Extent3d {
            width: W,
            height: H,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    let rgba: Vec<u8> = background()
        .pixels()
        .flat_map(|p| [p.0[0], p.0[1], p.0[2], 255])
        .collect();
    queue.write_texture(
        texture.as_image_copy(),
        &rgba,
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(W * 4),
            rows_per_image: None,
        },
        texture.size(),
    );
    let view = texture.create_view(&Default::default());
    let mut hud = HudRenderer::new(device, format);
    let mut encoder = device.create_command_encoder(&Default::default());
    hud.draw(device, queue, &mut encoder, &view, (W, H), quads);
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: None,
        size: (W * H * 4) as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(W * 4),
                rows_per_image: None,
            },
        },
        texture.size(),
    );
    queue.submit([encoder.finish()]);
    buffer.map_async(wgpu::MapMode::Read, .., |_| {});
    device.poll(wgpu::PollType::wait_indefinitely()).expect("poll");
    let data = buffer.get_mapped_range(..).expect("mapped").to_vec();
    image::RgbImage::from_fn(W, H, |x, y| {
        let i = ((y * W + x) * 4) as usize;
        image::Rgb([data[i], data[i + 1], data[i + 2]])
    })
}

#[test]
fn gpu_hud_matches_the_cpu_composite() {
    let ctx = require_gpu!();
    let info = HudInfo {
        level: "LEVEL 1".into(),
        light: 0.07,
        safe: 0.12,
        fuel: (3.0, 20.0),
        dark: (0.8, 2.0),
        time: 42.5,
        outcome: Outcome::Lost(LossReason::Dark),
        frame_ms: Some(12.5),
        lights: (20, 25, 10_025),
        controller: Controller::Bot,
    };
    let quads = hud::layout(&info, W, H);
    let gpu = gpu_draw(&ctx, &quads);
    let mut cpu = background();
    hud::composite(&mut cpu, &quads);
    let (mut worst, mut changed) = (0u8, 0usize);
    for (a, b) in gpu.pixels().zip(cpu.pixels()) {
        for k in 0..3 {
            worst = worst.max(a.0[k].abs_diff(b.0[k]));
        }
    }
    for (a, b) in cpu.pixels().zip(background().pixels()) {
        changed += (a != b) as usize;
    }
    let _ = gpu.save(lantern_tests::image_dir().join("hud_gpu.png"));
    println!(
        "HUD: {} quads, {changed} pixels changed, worst GPU/CPU difference {worst}",
        quads.len()
    );
    assert!(changed > 5_000, "the HUD covers something");
    assert!(worst <= 1, "GPU and CPU HUDs differ by {worst}");
}
