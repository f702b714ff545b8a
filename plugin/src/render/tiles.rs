//! Depth-aware tile lists ([`LightLists::DepthAware`](crate::LightLists)):
//! a depth pre-pass, then a compute pass that gives every 4×4-pixel tile the
//! lights of its clusters whose bound touches the box of what is drawn there,
//! and for a spot light whose cone touches the box's bounding sphere
//! (the algorithm and why it is conservative are in `shaders/phong.wgsl`,
//! above `fs_prepass`). The CPU cluster lists stay the source: a tile list is
//! always a subset of its pixels' cluster lists, so the probe, per-vertex
//! shading and the stats keep reading the CPU data.
//!
//! One invocation builds the lists of a block of 4×4 tiles
//! ([`TILE_BLOCK`](crate::gpu::TILE_BLOCK)): the block's list once from its
//! clusters, then each of its lights is tested against all 16 tile boxes at
//! once and written to the lists of the tiles it touches. The block's list
//! reserves room for every light it reads (the kept ones are fewer), and its
//! tiles' lists exactly what they keep, in an output buffer that starts at
//! 64 entries per tile. A tile that does not fit
//! falls back to its pixels' cluster lists, and the next frames grow the
//! buffer: every frame copies the entry count back without waiting, and a
//! count over the capacity reallocates it, so the fallback lasts a frame or
//! two. Tiles spanning more than 16 clusters, or whose merge would run past
//! lavapipe's loop limit (see `TILE_WORK`, `TILE_BUDGET` and `TILE_LANES`:
//! the limit counts a SIMD batch's iterations, so the invocations of a batch
//! share one budget), fall back too.

use super::resources::{SyncedBuffer, buffer_entry, frame_uniform_entry, storage_entry};
use super::timing::TimedPass;
use super::{Faces, RenderError, Renderer, VERTEX_BUFFER, depth_state};
use crate::gpu::{GpuCluster, GpuLight};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::gpu::{TILE_BLOCK, TILE_THREADS};
pub use crate::gpu::{TILE_FALLBACK, TILE_SIZE};
/// Initial output entries per tile.
const ENTRIES_PER_TILE: u64 = 64;

/// The GPU state of the tile lists, built on the first frame that uses them.
pub(super) struct TileLists {
    /// The depth pre-pass, one pipeline per [`Faces`] variant (in
    /// [`Faces::ALL`] order): it must rasterize exactly the faces the
    /// shading pass draws, or a culled face would hide what lies behind it.
    prepass: [wgpu::RenderPipeline; 3],
    compute: wgpu::ComputePipeline,
    input_layout: wgpu::BindGroupLayout,
    output_layout: wgpu::BindGroupLayout,
    pub(super) bounds: SyncedBuffer,
    pub(super) ranges: wgpu::Buffer,
    pub(super) indices: wgpu::Buffer,
    /// `[entries allocated, capacity]` (u32 each).
    alloc: wgpu::Buffer,
    /// Where the entry count is copied for the non-blocking read.
    count_readback: wgpu::Buffer,
    /// A read of `count_readback` is in flight; `ready` says it completed.
    pending: bool,
    ready: Arc<AtomicBool>,
    /// Capacity of `indices`, in entries.
    capacity: u64,
    /// The target size the state was made for (`ranges` and `output_group` follow it).
    size: (u32, u32),
    input_group: Option<wgpu::BindGroup>,
    output_group: Option<wgpu::BindGroup>,
}

/// The tile lists of the last frame drawn with them, read back (for tests and benches).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TileListImage {
    /// Tiles across.
    pub columns: u32,
    /// Tiles down.
    pub rows: u32,
    /// `(offset, count)` per tile, row by row; `count == TILE_FALLBACK` for a
    /// tile whose pixels use their cluster lists.
    pub ranges: Vec<GpuCluster>,
    /// The light indices.
    pub indices: Vec<u32>,
}

impl TileListImage {
    /// The list pixel `(x, y)` reads, or `None` where its tile uses the cluster lists.
    pub fn lights_at(&self, x: u32, y: u32) -> Option<&[u32]> {
        let r = self.ranges[((y / TILE_SIZE) * self.columns + x / TILE_SIZE) as usize];
        (r.count != TILE_FALLBACK).then(|| &self.indices[r.offset as usize..(r.offset + r.count) as usize])
    }

    /// Tiles that used the cluster lists.
    pub fn fallback_tiles(&self) -> usize {
        self.ranges.iter().filter(|r| r.count == TILE_FALLBACK).count()
    }
}

fn buffer(device: &wgpu::Device, label: &str, size: u64, usage: wgpu::BufferUsages) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.max(16),
        usage,
        mapped_at_creation: false,
    })
}

/// Tiles across and down a target of `size` pixels.
fn tile_grid(size: (u32, u32)) -> (u32, u32) {
    (size.0.div_ceil(TILE_SIZE), size.1.div_ceil(TILE_SIZE))
}

const TILE_STORAGE: wgpu::BufferUsages = wgpu::BufferUsages::STORAGE.union(wgpu::BufferUsages::COPY_SRC);

impl TileLists {
    fn new(r: &Renderer) -> Self {
        let device = &r.ctx.device;
        let cs = wgpu::ShaderStages::COMPUTE;
        let input_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("lantern tile lists in"),
            entries: &[
                frame_uniform_entry(0, cs),
                // The lights, for the spot lights' cone test.
                storage_entry(1, true, size_of::<GpuLight>(), cs),
                storage_entry(2, true, size_of::<GpuCluster>(), cs),
                storage_entry(3, true, 4, cs),
                storage_entry(7, true, 16, cs),
            ],
        });
        let output_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("lantern tile lists out"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: cs,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                storage_entry(1, false, size_of::<GpuCluster>(), cs),
                storage_entry(2, false, 4, cs),
                storage_entry(3, false, 8, cs),
            ],
        });
        let empty = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("lantern empty"),
            entries: &[],
        });
        let compute_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("lantern tile lists"),
            bind_group_layouts: &[Some(&input_layout), Some(&empty), Some(&output_layout)],
            immediate_size: 0,
        });
        let compute = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some("lantern tile lists"),
            layout: Some(&compute_layout),
            module: &r.shader,
            entry_point: Some("cs_tile_lists"),
            compilation_options: Default::default(),
            cache: None,
        });
        let prepass_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("lantern pre-pass"),
            bind_group_layouts: &[Some(&r.bind_group_layout)],
            immediate_size: 0,
        });
        let prepass = Faces::ALL.map(|faces| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("lantern depth pre-pass"),
                layout: Some(&prepass_layout),
                vertex: wgpu::VertexState {
                    module: &r.shader,
                    entry_point: Some("vs_pixel"),
                    compilation_options: Default::default(),
                    buffers: &[Some(VERTEX_BUFFER)],
                },
                primitive: faces.primitive(),
                depth_stencil: Some(depth_state(true, wgpu::CompareFunction::Greater)),
                multisample: Default::default(),
                // Depth only: no fragment stage.
                fragment: None,
                multiview_mask: None,
                cache: None,
            })
        });
        let (w, h) = r.size();
        let grid = tile_grid((w, h));
        let tiles = grid.0 as u64 * grid.1 as u64;
        let capacity = (tiles * ENTRIES_PER_TILE).max(4096);
        let alloc = buffer(
            device,
            "lantern tile alloc",
            8,
            wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::COPY_SRC,
        );
        r.ctx
            .queue
            .write_buffer(&alloc, 0, bytemuck::cast_slice(&[0u32, capacity as u32]));
        Self {
            prepass,
            compute,
            input_layout,
            output_layout,
            bounds: SyncedBuffer::new(device, "lantern light bounds", wgpu::BufferUsages::STORAGE, 1024 * 16),
            ranges: buffer(device, "lantern tile ranges", tiles * 8, TILE_STORAGE),
            indices: buffer(device, "lantern tile indices", capacity * 4, TILE_STORAGE),
            alloc,
            count_readback: buffer(
                device,
                "lantern tile count",
                8,
                wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            ),
            pending: false,
            ready: Arc::new(AtomicBool::new(false)),
            capacity,
            size: (w, h),
            input_group: None,
            output_group: None,
        }
    }

    /// GPU bytes held.
    pub(super) fn bytes(&self) -> u64 {
        self.bounds.buffer.size()
            + self.ranges.size()
            + self.indices.size()
            + self.alloc.size()
            + self.count_readback.size()
    }
}

impl Renderer {
    /// Whether this frame's per-pixel shading reads tile lists.
    pub(super) fn uses_tile_lists(&self, data: &super::FrameData<'_>) -> bool {
        use crate::settings::LightLists;
        let clustered = data.lights.len() - data.frame.directional_count as usize;
        let wanted = match data.light_lists {
            LightLists::DepthAware => true,
            LightLists::Clustered => false,
            LightLists::Auto => clustered >= LightLists::AUTO_MIN_LIGHTS,
        };
        wanted
            && data.mode == crate::settings::ShadingMode::PerPixel
            && (data.kinds.point || data.kinds.spot)
            && data.bounds.len() == data.lights.len()
    }

    /// Makes the tile-list state fit this frame (built on first use, resized
    /// with the target, grown when the last count read back did not fit) and
    /// uploads the light bounds. Returns (bytes uploaded, whether the
    /// group-0 bind group must be remade).
    pub(super) fn prepare_tile_lists(&mut self, data: &super::FrameData<'_>) -> (usize, bool) {
        let mut rebind = false;
        if self.tiles.is_none() {
            self.tiles = Some(TileLists::new(self));
            rebind = true;
        }
        let (w, h) = self.size();
        let (device, queue, limit) = (&self.ctx.device, &self.ctx.queue, self.max_buffer_bytes);
        let Some(t) = self.tiles.as_mut() else {
            return (0, rebind);
        };
        let mut uploaded = 0;
        if t.size != (w, h) {
            // The depth target was remade with the size, and the tile grid may differ.
            t.size = (w, h);
            let grid = tile_grid(t.size);
            t.ranges = buffer(
                device,
                "lantern tile ranges",
                grid.0 as u64 * grid.1 as u64 * 8,
                TILE_STORAGE,
            );
            t.output_group = None;
            rebind = true;
        }
        // The entry count of an earlier frame: grow when it did not fit.
        if t.pending && t.ready.load(Ordering::Acquire) {
            let used = t
                .count_readback
                .get_mapped_range(..)
                .map(|v| bytemuck::pod_read_unaligned::<u32>(&v[..4]) as u64)
                .unwrap_or(0);
            t.count_readback.unmap();
            t.pending = false;
            t.ready.store(false, Ordering::Release);
            if used > t.capacity {
                t.capacity = (used + used / 4).next_power_of_two().min(limit / 4);
                t.indices = buffer(device, "lantern tile indices", t.capacity * 4, TILE_STORAGE);
                queue.write_buffer(&t.alloc, 0, bytemuck::cast_slice(&[0u32, t.capacity as u32]));
                uploaded += 8;
                t.output_group = None;
                rebind = true;
            }
        }
        let (n, grown) = t.bounds.sync(device, queue, bytemuck::cast_slice(data.bounds), limit);
        uploaded += n;
        if grown || t.input_group.is_none() || self.bind_group.is_none() {
            t.input_group = None;
        }
        (uploaded, rebind)
    }

    /// (Re)makes the compute bind groups when their buffers changed.
    pub(super) fn bind_tile_lists(&mut self, rebound_frame: bool) {
        let device = &self.ctx.device;
        let depth = &self.targets.depth;
        let (frame, lights, clusters, indices) = (&self.frame, &self.lights, &self.clusters, &self.indices);
        let Some(t) = self.tiles.as_mut() else { return };
        if rebound_frame {
            t.input_group = None;
        }
        if t.input_group.is_none() {
            t.input_group = Some(device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("lantern tile lists in"),
                layout: &t.input_layout,
                entries: &[
                    buffer_entry(0, &frame.buffer),
                    buffer_entry(1, &lights.buffer),
                    buffer_entry(2, &clusters.buffer),
                    buffer_entry(3, &indices.buffer),
                    buffer_entry(7, &t.bounds.buffer),
                ],
            }));
        }
        if t.output_group.is_none() {
            let view = depth.create_view(&Default::default());
            t.output_group = Some(device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("lantern tile lists out"),
                layout: &t.output_layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureView(&view),
                    },
                    buffer_entry(1, &t.ranges),
                    buffer_entry(2, &t.indices),
                    buffer_entry(3, &t.alloc),
                ],
            }));
        }
    }

    /// Records the depth pre-pass and the tile-list compute pass.
    pub(super) fn tile_list_passes(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        order: &[super::Draw],
        data: &super::FrameData<'_>,
    ) {
        let Some(t) = &self.tiles else { return };
        let depth = self.targets.depth.create_view(&Default::default());
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("lantern depth pre-pass"),
                color_attachments: &[],
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(0.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: self.render_timestamps(TimedPass::Prepass),
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, self.bind_group.as_ref(), &[]);
            let mut faces = None;
            for d in order {
                let i = d.object;
                let Some(mesh) = self.meshes.get(data.meshes[i as usize]) else {
                    continue;
                };
                if mesh.index_count == 0 {
                    continue;
                }
                if faces != Some(d.faces) {
                    pass.set_pipeline(&t.prepass[d.faces as usize]);
                    faces = Some(d.faces);
                }
                pass.set_vertex_buffer(0, mesh.vertices.slice(..));
                pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
                pass.draw_indexed(0..mesh.index_count, 0, i..i + 1);
            }
        }
        encoder.clear_buffer(&t.alloc, 0, Some(4));
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("lantern tile lists"),
                timestamp_writes: self.compute_timestamps(TimedPass::TileLists),
            });
            pass.set_pipeline(&t.compute);
            pass.set_bind_group(0, t.input_group.as_ref(), &[]);
            pass.set_bind_group(2, t.output_group.as_ref(), &[]);
            pass.dispatch_workgroups(
                {
                    let (columns, rows) = tile_grid(t.size);
                    (columns.div_ceil(TILE_BLOCK) * rows.div_ceil(TILE_BLOCK)).div_ceil(TILE_THREADS)
                },
                1,
                1,
            );
        }
        if !t.pending {
            encoder.copy_buffer_to_buffer(&t.alloc, 0, &t.count_readback, 0, 8);
        }
    }

    /// After the frame's submit: starts the non-blocking read of the entry count.
    pub(super) fn after_tile_lists_submit(&mut self) {
        let Some(t) = self.tiles.as_mut() else { return };
        if t.pending {
            return;
        }
        t.pending = true;
        let ready = t.ready.clone();
        t.count_readback.map_async(wgpu::MapMode::Read, .., move |r| {
            if r.is_ok() {
                ready.store(true, Ordering::Release);
            }
        });
    }

    /// Reads back the tile lists of the last frame drawn with them (waits for
    /// the GPU). `None` before any such frame.
    pub fn read_tile_lists(&self) -> Result<Option<TileListImage>, RenderError> {
        self.ctx.check_device()?;
        let Some(t) = &self.tiles else { return Ok(None) };
        let device = &self.ctx.device;
        let read = |src: &wgpu::Buffer| -> Result<Vec<u32>, RenderError> {
            let staging = buffer(
                device,
                "lantern tile readback",
                src.size(),
                wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            );
            let mut encoder = device.create_command_encoder(&Default::default());
            encoder.copy_buffer_to_buffer(src, 0, &staging, 0, src.size());
            self.ctx.queue.submit([encoder.finish()]);
            staging.map_async(wgpu::MapMode::Read, .., |_| {});
            device
                .poll(wgpu::PollType::wait_indefinitely())
                .map_err(|e| RenderError::Readback(e.to_string()))?;
            let words = {
                let view = staging
                    .get_mapped_range(..)
                    .map_err(|e| RenderError::Readback(format!("{e:?}")))?;
                bytemuck::cast_slice::<u8, u32>(&view).to_vec()
            };
            staging.unmap();
            Ok(words)
        };
        let (columns, rows) = tile_grid(t.size);
        let tiles = (columns * rows) as usize;
        let ranges: Vec<GpuCluster> = read(&t.ranges)?
            .chunks_exact(2)
            .take(tiles)
            .map(|c| GpuCluster {
                offset: c[0],
                count: c[1],
            })
            .collect();
        Ok(Some(TileListImage {
            columns,
            rows,
            ranges,
            indices: read(&t.indices)?,
        }))
    }
}
