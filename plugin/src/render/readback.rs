//! Reading the HDR colour target and the AOVs back to the CPU.
//!
//! Each target is copied into its own staging buffer, whose rows are padded
//! to wgpu's 256-byte copy alignment; one submit and one wait cover them all,
//! then each buffer is unpadded into a plane of `[f32; 4]` pixels. Validation
//! errors of the copies (a device lost behind Lantern's back) are caught in
//! an error scope and returned as [`RenderError`]s instead of wgpu's panic.

use super::{FrameImage, RenderError, Renderer};

/// Bytes of one `Rgba32Float` texel.
const TEXEL: u64 = 16;

/// A target's rows as they lie in a staging buffer.
#[derive(Clone, Copy)]
struct Rows {
    width: u32,
    height: u32,
    /// Bytes of pixels in a row.
    row: u64,
    /// Bytes from one row to the next (`row` rounded up to the copy alignment).
    padded: u64,
}

impl Renderer {
    /// Copies the targets back to the CPU and waits for them.
    pub fn read_back(&self) -> Result<FrameImage, RenderError> {
        self.ctx.check_device()?;
        let (width, height) = self.size();
        let row = width as u64 * TEXEL;
        let rows = Rows {
            width,
            height,
            row,
            padded: row.next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT as u64),
        };
        let device = &self.ctx.device;
        let mut textures = vec![&self.targets.color];
        textures.extend(self.targets.aovs.iter().flatten());
        // A device lost behind Lantern's back (nobody reported it) makes these
        // calls invalid: catch that as an error instead of wgpu's panic.
        let scope = device.push_error_scope(wgpu::ErrorFilter::Validation);
        let staging = self.copy_to_staging(&textures, rows);
        for buf in &staging {
            buf.map_async(wgpu::MapMode::Read, .., |_| {});
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            self.ctx.check_device()?;
            return Err(RenderError::Readback(e.to_string()));
        }
        device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        let planes: Vec<_> = staging
            .iter()
            .map(|buf| read_plane(buf, rows))
            .collect::<Result<_, _>>()?;
        let mut planes = planes.into_iter();
        let color = planes.next().unwrap_or_default();
        Ok(FrameImage {
            width,
            height,
            color,
            position: planes.next().unwrap_or_default(),
            normal: planes.next().unwrap_or_default(),
            albedo: planes.next().unwrap_or_default(),
        })
    }

    /// One staging buffer per texture, with the copies into them submitted.
    fn copy_to_staging(&self, textures: &[&wgpu::Texture], rows: Rows) -> Vec<wgpu::Buffer> {
        let device = &self.ctx.device;
        let mut encoder = device.create_command_encoder(&Default::default());
        let staging = textures
            .iter()
            .map(|tex| {
                let buf = device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("lantern readback"),
                    size: rows.padded * rows.height as u64,
                    usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                    mapped_at_creation: false,
                });
                encoder.copy_texture_to_buffer(
                    tex.as_image_copy(),
                    wgpu::TexelCopyBufferInfo {
                        buffer: &buf,
                        layout: wgpu::TexelCopyBufferLayout {
                            offset: 0,
                            bytes_per_row: Some(rows.padded as u32),
                            rows_per_image: None,
                        },
                    },
                    wgpu::Extent3d {
                        width: rows.width,
                        height: rows.height,
                        depth_or_array_layers: 1,
                    },
                );
                buf
            })
            .collect();
        self.ctx.queue.submit([encoder.finish()]);
        staging
    }
}

/// The pixels of a mapped staging buffer, without the row padding; unmaps it.
fn read_plane(buf: &wgpu::Buffer, rows: Rows) -> Result<Vec<[f32; 4]>, RenderError> {
    let view = buf
        .get_mapped_range(..)
        .map_err(|e| RenderError::Readback(format!("{e:?}")))?;
    let mut pixels = Vec::with_capacity((rows.width * rows.height) as usize);
    for y in 0..rows.height as u64 {
        let start = (y * rows.padded) as usize;
        let bytes = &view[start..start + rows.row as usize];
        pixels.extend(bytes.chunks_exact(TEXEL as usize).map(|px| {
            let v: [f32; 4] = bytemuck::pod_read_unaligned(px);
            v
        }));
    }
    drop(view);
    buf.unmap();
    Ok(pixels)
}
