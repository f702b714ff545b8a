//! The render stage: a wgpu device, the specialized Phong pipelines and the
//! forward pass into an HDR offscreen target.
//!
//! [`Renderer`] knows nothing about the ECS: it takes a [`FrameData`] (packed
//! lights, cluster lists, draws) and draws it. That is the seam tests use with
//! their own device; [`crate::LanternPlugin`] drives the same type from its
//! `Render` system set.
//!
//! # Targets
//! Colour is `Rgba32Float` and stores the raw linear value (no tone mapping).
//! With AOVs on, three more `Rgba32Float` targets receive the camera-relative
//! position and the unit normal each pixel was shaded with, so the shading can
//! be recomputed independently ([`crate::reference`]), and the albedo: the
//! base colour sampled from the draw's texture (1 for untextured draws), so
//! textured materials can be checked too. Depth is reversed-Z
//! `Depth32Float`, which keeps a 1e-3 near plane with a 1e5 far plane usable.
//! Windows, a game's own views and PNG output all read the HDR target
//! through the one output pass ([`output`]), which tone maps and encodes.
//!
//! # Specialization
//! Pipelines are cached per [`PipelineKey`]: shading mode, AOVs, which light
//! kinds the frame holds, and whether the material has a specular term. Those
//! reach WGSL as `override` constants, so dead branches compile away.
//! [`Renderer::set_forced_features`] can compile features in regardless
//! (the generic pipeline), which only the speed-against-error report uses.
//!
//! # Textures
//! Every draw binds group 1: a base-colour texture (`Rgba8UnormSrgb`, so
//! sampling returns linear colour) and its sampler. Draws without a
//! [`BaseColorTexture`](crate::BaseColorTexture) bind a 1×1 white texture
//! with a nearest sampler and use pipelines without `HAS_TEXTURE`, so they
//! shade exactly as before textures existed. [`Renderer::sync_textures`]
//! mirrors [`Textures`] as [`Renderer::sync_meshes`] mirrors [`Meshes`]: what
//! was added is uploaded, what was removed is freed ([`Renderer::memory`]
//! reports what is held).

mod context;
mod image;
pub mod output;
mod pipeline;
mod readback;
mod resources;
mod tiles;
mod timing;
mod vertex_order;

pub use crate::color::srgb_encode;
pub use context::{DeviceLoss, GpuContext};
pub use image::FrameImage;
pub use output::{OutputEncoding, OutputImage, OutputLoad, OutputPass, OutputView};
pub use pipeline::{Faces, ForcedFeatures, LightKinds, PipelineKey};
use resources::{
    Mirror, SyncedBuffer, Targets, buffer_entry, frame_bind_group_layout, texture_bind_group_layout, upload_mesh,
    upload_texture,
};
pub use tiles::{TILE_FALLBACK, TILE_SIZE, TileListImage};
pub use timing::GpuTimings;

use crate::gpu::{GpuCluster, GpuFrame, GpuLight, GpuObject, GpuVertex};
use crate::mesh::{MeshHandle, Meshes};
use crate::settings::{LightLists, ShadingMode};
use crate::texture::{Texture, TextureHandle, Textures};
use std::collections::HashMap;

/// The one WGSL source, from `shaders/`.
pub const PHONG_WGSL: &str = include_str!("../../../shaders/phong.wgsl");

/// The vertex layout of [`GpuVertex`]: position at `@location(0)`, normal at
/// `@location(1)`, uv at `@location(2)` (checked against the WGSL's `VertexIn`
/// by `tests/tests/gltf_textures.rs`).
pub const VERTEX_ATTRIBUTES: [wgpu::VertexAttribute; 3] = [
    wgpu::VertexAttribute {
        format: wgpu::VertexFormat::Float32x3,
        offset: std::mem::offset_of!(GpuVertex, position) as u64,
        shader_location: 0,
    },
    wgpu::VertexAttribute {
        format: wgpu::VertexFormat::Float32x3,
        offset: std::mem::offset_of!(GpuVertex, normal) as u64,
        shader_location: 1,
    },
    wgpu::VertexAttribute {
        format: wgpu::VertexFormat::Float32x2,
        offset: std::mem::offset_of!(GpuVertex, uv) as u64,
        shader_location: 2,
    },
];

/// The one vertex buffer every pipeline reads: [`GpuVertex`], laid out as
/// [`VERTEX_ATTRIBUTES`] says.
pub(super) const VERTEX_BUFFER: wgpu::VertexBufferLayout<'static> = wgpu::VertexBufferLayout {
    array_stride: size_of::<GpuVertex>() as u64,
    step_mode: wgpu::VertexStepMode::Vertex,
    attributes: &VERTEX_ATTRIBUTES,
};

/// The reversed-Z depth state of a pass: written or only tested, with `compare`.
pub(super) fn depth_state(write: bool, compare: wgpu::CompareFunction) -> wgpu::DepthStencilState {
    wgpu::DepthStencilState {
        format: DEPTH_FORMAT,
        depth_write_enabled: Some(write),
        depth_compare: Some(compare),
        stencil: Default::default(),
        bias: Default::default(),
    }
}

/// HDR colour and AOV format.
pub const HDR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
/// Depth format (reversed Z: cleared to 0, compare `Greater`).
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// What can go wrong in the render stage.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RenderError {
    /// No GPU adapter is available.
    #[error("no GPU adapter: {0}")]
    NoAdapter(String),
    /// The adapter refused a device.
    #[error("could not open a GPU device: {0}")]
    RequestDevice(String),
    /// A zero-sized target (e.g. a minimized window). The previous size is kept.
    #[error("render target size {width}x{height} has a zero dimension; keeping the previous size")]
    ZeroSize {
        /// Width asked for.
        width: u32,
        /// Height asked for.
        height: u32,
    },
    /// Reading the frame back failed.
    #[error("reading the frame back failed: {0}")]
    Readback(String),
    /// A packed array does not fit the device's storage-buffer binding limit.
    /// Nothing is truncated: the frame is not drawn.
    #[error("the {buffer} array needs {bytes} bytes, over the GPU limit of {limit}; frame not drawn")]
    BufferLimit {
        /// Which array.
        buffer: &'static str,
        /// Bytes it needs.
        bytes: u64,
        /// The limit.
        limit: u64,
    },
    /// Writing an image failed.
    #[error("writing an image failed: {0}")]
    Image(String),
    /// A view given to the output pass cannot be rendered to.
    #[error("the output view cannot be used: {0}")]
    OutputTarget(String),
    /// The GPU device was lost (see [`GpuContext`]'s device-loss section):
    /// nothing more can be drawn with it.
    #[error("the GPU device was lost ({reason}){}", if message.is_empty() { String::new() } else { format!(": {message}") })]
    DeviceLost {
        /// wgpu's `DeviceLostReason`, e.g. `Destroyed`.
        reason: String,
        /// The driver's message (may be empty).
        message: String,
    },
}

/// The renderer, when a GPU is available: the ECS resource the `Render`
/// set draws with.
#[derive(bevy_ecs::resource::Resource)]
pub struct LanternRenderer {
    /// The renderer.
    pub renderer: Renderer,
    /// The render-stage error of the last frame, if it was not drawn; logged once.
    pub last_error: Option<RenderError>,
}

impl LanternRenderer {
    /// Records a render-stage error, logging it only when it is new.
    pub(crate) fn report(&mut self, e: RenderError) {
        if self.last_error.as_ref() != Some(&e) {
            log::warn!("lantern: {e}");
            self.last_error = Some(e);
        }
    }
}

/// Everything one frame needs, already packed.
#[derive(Clone, Copy, Debug)]
pub struct FrameData<'a> {
    /// Per-frame constants.
    pub frame: GpuFrame,
    /// Directional lights first, then the clustered lights.
    pub lights: &'a [GpuLight],
    /// The bounding sphere of each light, parallel to `lights` (camera-relative
    /// world axes, radius in `w`), as the cluster lists were built with.
    pub bounds: &'a [[f32; 4]],
    /// The light lists per-pixel shading reads.
    pub light_lists: LightLists,
    /// One range per cluster.
    pub clusters: &'a [GpuCluster],
    /// The cluster index list.
    pub indices: &'a [u32],
    /// Per-object constants; `objects[i].object_id == i`.
    pub objects: &'a [GpuObject],
    /// The mesh of each object, parallel to `objects`.
    pub meshes: &'a [MeshHandle],
    /// The base-colour texture of each object, parallel to `objects` (`None`:
    /// untextured). Shorter than `objects` means untextured for the rest.
    pub textures: &'a [Option<TextureHandle>],
    /// The faces each object draws, parallel to `objects`. Shorter than
    /// `objects` means both faces for the rest.
    pub faces: &'a [Faces],
    /// Light kinds present.
    pub kinds: LightKinds,
    /// Shading mode.
    pub mode: ShadingMode,
}

/// One draw of a frame. The passes issue them sorted: by pipeline variant
/// (specular, faces, textured), then texture, then object.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
struct Draw {
    specular: bool,
    faces: Faces,
    /// The texture slot (0: untextured).
    slot: u32,
    object: u32,
}

impl Draw {
    /// What picks its pipeline.
    fn variant(self) -> (bool, Faces, bool) {
        (self.specular, self.faces, self.slot != 0)
    }
}

/// What one [`Renderer::render`] call did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RenderReport {
    /// Bytes written to GPU buffers.
    pub bytes_uploaded: usize,
    /// Draw calls.
    pub draws: usize,
}

pub(super) struct GpuMesh {
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
}

impl GpuMesh {
    fn bytes(&self) -> u64 {
        self.vertices.size() + self.indices.size()
    }
}

/// A base-colour texture on the GPU: its group-1 bind group and size.
struct GpuTexture {
    group: wgpu::BindGroup,
    bytes: u64,
}

/// The GPU memory a [`Renderer`] holds, in bytes, by kind (what it allocated;
/// the driver may round up). Flat over a long run once every buffer has
/// reached the largest size the scene needs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GpuMemory {
    /// Vertex and index buffers of the meshes uploaded.
    pub meshes: u64,
    /// Base-colour textures uploaded, with their mip chains (the 1×1 white default included).
    pub textures: u64,
    /// The per-frame storage and uniform buffers (frame, lights, clusters, indices, objects).
    pub buffers: u64,
    /// The HDR colour, depth and AOV targets.
    pub targets: u64,
}

impl GpuMemory {
    /// Everything together.
    pub fn total(&self) -> u64 {
        self.meshes + self.textures + self.buffers + self.targets
    }
}

/// The headless renderer. See the module docs.
pub struct Renderer {
    ctx: GpuContext,
    aov: bool,
    targets: Targets,
    shader: wgpu::ShaderModule,
    bind_group_layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    texture_layout: wgpu::BindGroupLayout,
    /// The group-1 default: a 1×1 white texture (group slot 0).
    white: Option<GpuTexture>,
    /// [`Textures`] on the GPU: slot `k` is group slot `k + 1` (`None` inside
    /// when it could not be uploaded: it draws untextured).
    textures: Mirror<Option<GpuTexture>>,
    pipelines: HashMap<PipelineKey, wgpu::RenderPipeline>,
    frame: SyncedBuffer,
    lights: SyncedBuffer,
    clusters: SyncedBuffer,
    indices: SyncedBuffer,
    objects: SyncedBuffer,
    bind_group: Option<wgpu::BindGroup>,
    meshes: Mirror<GpuMesh>,
    /// Scratch: draw order grouped by pipeline variant, reused every frame.
    order: Vec<Draw>,
    /// Largest storage array accepted, in bytes.
    max_buffer_bytes: u64,
    /// Features compiled into every pipeline (measurement only; default none).
    forced: ForcedFeatures,
    /// The output pass, built on first use.
    output: Option<OutputPass>,
    /// Frames drawn into the HDR target so far.
    frames_rendered: u64,
    /// The depth-aware tile lists, built on the first frame that uses them.
    tiles: Option<tiles::TileLists>,
    /// Whether the frame being drawn uses them.
    tile_lists_on: bool,
    /// Bound in place of the tile lists until they exist.
    empty_storage: wgpu::Buffer,
    /// GPU pass timing, when on ([`Renderer::set_gpu_timing`]).
    timer: Option<timing::Timer>,
}

/// Dropping a renderer waits for the GPU work it submitted, so none of it is
/// still running when the caller goes on (or the process exits: lavapipe, the
/// CPU Vulkan driver, can crash in its exit handlers while a frame it is
/// still executing compiles or frees shader code). Skipped on a lost device.
impl Drop for Renderer {
    fn drop(&mut self) {
        if self.ctx.device_loss().is_none() {
            let _ = self.ctx.device.poll(wgpu::PollType::wait_indefinitely());
        }
    }
}

impl Renderer {
    /// A renderer drawing into a `width × height` HDR target, with position,
    /// normal and albedo AOVs when `aov` is set.
    pub fn new(ctx: GpuContext, width: u32, height: u32, aov: bool) -> Result<Self, RenderError> {
        if width == 0 || height == 0 {
            return Err(RenderError::ZeroSize { width, height });
        }
        let device = &ctx.device;
        let ctx_limit = {
            let l = device.limits();
            l.max_storage_buffer_binding_size.min(l.max_buffer_size)
        };
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("phong.wgsl"),
            source: wgpu::ShaderSource::Wgsl(PHONG_WGSL.into()),
        });
        let bind_group_layout = frame_bind_group_layout(device);
        let texture_layout = texture_bind_group_layout(device);
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("lantern"),
            bind_group_layouts: &[Some(&bind_group_layout), Some(&texture_layout)],
            immediate_size: 0,
        });
        let st = wgpu::BufferUsages::STORAGE;
        let frame = SyncedBuffer::new(
            device,
            "lantern frame",
            wgpu::BufferUsages::UNIFORM,
            size_of::<GpuFrame>() as u64,
        );
        let lights = SyncedBuffer::new(device, "lantern lights", st, 64 * size_of::<GpuLight>() as u64);
        let clusters = SyncedBuffer::new(device, "lantern clusters", st, 4096 * size_of::<GpuCluster>() as u64);
        let indices = SyncedBuffer::new(device, "lantern light indices", st, 4096 * 4);
        let objects = SyncedBuffer::new(device, "lantern objects", st, 64 * size_of::<GpuObject>() as u64);
        let targets = Targets::new(device, width, height, aov);
        let empty_storage = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("lantern empty storage"),
            size: 16,
            usage: st,
            mapped_at_creation: false,
        });
        let white = upload_texture(&ctx, &texture_layout, &Texture::solid([255; 4])).map(|(group, bytes)| GpuTexture {
            group,
            bytes: bytes as u64,
        });
        Ok(Self {
            ctx,
            aov,
            targets,
            shader,
            bind_group_layout,
            pipeline_layout,
            texture_layout,
            white,
            textures: Mirror::default(),
            pipelines: HashMap::new(),
            frame,
            lights,
            clusters,
            indices,
            objects,
            bind_group: None,
            meshes: Mirror::default(),
            order: Vec::new(),
            max_buffer_bytes: ctx_limit,
            forced: ForcedFeatures::NONE,
            output: None,
            frames_rendered: 0,
            tiles: None,
            tile_lists_on: false,
            empty_storage,
            timer: None,
        })
    }

    /// The device this renderer draws with.
    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    /// Largest storage array (lights, clusters, indices, objects) the renderer accepts, in bytes.
    pub fn max_buffer_bytes(&self) -> u64 {
        self.max_buffer_bytes
    }

    /// Lowers the largest storage array accepted (never above the device
    /// limit). Meant for testing the over-limit path without huge scenes.
    pub fn set_max_buffer_bytes(&mut self, bytes: u64) {
        let l = self.ctx.device.limits();
        self.max_buffer_bytes = bytes.min(l.max_storage_buffer_binding_size.min(l.max_buffer_size));
    }

    /// Compiles `forced` into every pipeline from the next frame on (see
    /// [`ForcedFeatures`]; for measuring what specialization buys).
    pub fn set_forced_features(&mut self, forced: ForcedFeatures) {
        self.forced = forced;
    }

    /// The features forced into every pipeline ([`ForcedFeatures::NONE`] unless set).
    pub fn forced_features(&self) -> ForcedFeatures {
        self.forced
    }

    /// The pipeline variants built so far (one per key drawn with).
    pub fn pipeline_keys(&self) -> Vec<PipelineKey> {
        self.pipelines.keys().copied().collect()
    }

    /// Target size in pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.targets.width, self.targets.height)
    }

    /// The HDR colour target (for a later pass, such as presenting to a window).
    pub fn color_target(&self) -> &wgpu::Texture {
        &self.targets.color
    }

    /// Resizes the targets. A zero dimension is refused with
    /// [`RenderError::ZeroSize`] and the previous size is kept.
    pub fn resize(&mut self, width: u32, height: u32) -> Result<(), RenderError> {
        if width == 0 || height == 0 {
            return Err(RenderError::ZeroSize { width, height });
        }
        if (width, height) != self.size() {
            self.targets = Targets::new(&self.ctx.device, width, height, self.aov);
        }
        Ok(())
    }

    /// Mirrors [`Meshes`]: uploads the meshes added since the last call and
    /// frees the buffers of those removed. Returns the bytes uploaded.
    pub fn sync_meshes(&mut self, meshes: &Meshes) -> usize {
        let ctx = &self.ctx;
        self.meshes.sync(meshes, |mesh| {
            let gpu = upload_mesh(ctx, mesh);
            let bytes = gpu.bytes() as usize;
            (gpu, bytes)
        })
    }

    /// Mirrors [`Textures`] like [`sync_meshes`](Self::sync_meshes). Returns the bytes uploaded.
    /// A texture larger than the device allows is left out (logged) and draws untextured.
    pub fn sync_textures(&mut self, textures: &Textures) -> usize {
        let (ctx, layout) = (&self.ctx, &self.texture_layout);
        self.textures.sync(textures, |t| match upload_texture(ctx, layout, t) {
            Some((group, bytes)) => (
                Some(GpuTexture {
                    group,
                    bytes: bytes as u64,
                }),
                bytes,
            ),
            None => (None, 0),
        })
    }

    /// The group-1 slot of a draw: its texture when uploaded, else the white default (0).
    fn texture_slot(&self, texture: Option<TextureHandle>) -> u32 {
        match texture {
            Some(h) if matches!(self.textures.get(h), Some(Some(_))) => h.index() + 1,
            _ => 0,
        }
    }

    /// The bind group of a group-1 slot from [`texture_slot`](Self::texture_slot).
    fn texture_group(&self, slot: u32) -> Option<&wgpu::BindGroup> {
        let texture = match slot {
            0 => self.white.as_ref(),
            k => self.textures.by_index(k - 1)?.as_ref(),
        };
        texture.map(|t| &t.group)
    }

    /// The GPU memory held now, by kind.
    pub fn memory(&self) -> GpuMemory {
        let texture_bytes = |t: &wgpu::Texture| {
            let texel = t.format().block_copy_size(None).unwrap_or(4) as u64;
            t.width() as u64 * t.height() as u64 * texel
        };
        let targets = std::iter::once(&self.targets.color)
            .chain(self.targets.aovs.iter().flatten())
            .chain(std::iter::once(&self.targets.depth))
            .map(texture_bytes)
            .sum();
        GpuMemory {
            meshes: self.meshes.values().map(GpuMesh::bytes).sum(),
            textures: self
                .textures
                .values()
                .chain(std::iter::once(&self.white))
                .flatten()
                .map(|t| t.bytes)
                .sum(),
            buffers: [&self.frame, &self.lights, &self.clusters, &self.indices, &self.objects]
                .iter()
                .map(|b| b.buffer.size())
                .sum::<u64>()
                + self.tiles.as_ref().map_or(0, tiles::TileLists::bytes),
            targets,
        }
    }

    /// Uploads what changed and draws one frame into the HDR target.
    ///
    /// A storage array larger than the device's binding limit (see
    /// [`Renderer::max_buffer_bytes`]) is never truncated: the frame is not
    /// drawn and [`RenderError::BufferLimit`] says which array and by how much.
    pub fn render(&mut self, data: &FrameData<'_>) -> Result<RenderReport, RenderError> {
        self.check_buffer_limits(data)?;
        self.tile_lists_on = self.uses_tile_lists(data);
        let bytes_uploaded = self.upload(data);
        let order = self.draw_order(data);
        let mut encoder = self.ctx.device.create_command_encoder(&Default::default());
        if self.tile_lists_on {
            self.tile_list_passes(&mut encoder, &order, data);
        }
        let draws = self.forward_pass(&mut encoder, &order, data);
        self.mark_timed_passes(self.tile_lists_on);
        self.resolve_timestamps(&mut encoder);
        self.ctx.queue.submit([encoder.finish()]);
        if self.tile_lists_on {
            self.after_tile_lists_submit();
        }
        self.order = order;
        self.frames_rendered += 1;
        Ok(RenderReport { bytes_uploaded, draws })
    }

    /// [`RenderError::BufferLimit`] for the first packed array over the limit.
    fn check_buffer_limits(&self, data: &FrameData<'_>) -> Result<(), RenderError> {
        let limit = self.max_buffer_bytes;
        for (buffer, bytes) in [
            ("lights", size_of_val(data.lights)),
            ("light bounds", size_of_val(data.bounds)),
            ("clusters", size_of_val(data.clusters)),
            ("light indices", size_of_val(data.indices)),
            ("objects", size_of_val(data.objects)),
        ] {
            if bytes as u64 > limit {
                return Err(RenderError::BufferLimit {
                    buffer,
                    bytes: bytes as u64,
                    limit,
                });
            }
        }
        Ok(())
    }

    /// Writes the frame's arrays into their buffers (only what changed) and
    /// remakes the group-0 bind group when a buffer was replaced. Returns the bytes written.
    fn upload(&mut self, data: &FrameData<'_>) -> usize {
        let (mut uploaded, mut rebind) = match self.tile_lists_on {
            true => self.prepare_tile_lists(data),
            false => (0, false),
        };
        let (device, queue, limit) = (&self.ctx.device, &self.ctx.queue, self.max_buffer_bytes);
        rebind |= self.bind_group.is_none();
        for (buf, bytes) in [
            (&mut self.frame, bytemuck::bytes_of(&data.frame)),
            (&mut self.lights, bytemuck::cast_slice(data.lights)),
            (&mut self.clusters, bytemuck::cast_slice(data.clusters)),
            (&mut self.indices, bytemuck::cast_slice(data.indices)),
            (&mut self.objects, bytemuck::cast_slice(data.objects)),
        ] {
            let (n, grown) = buf.sync(device, queue, bytes, limit);
            uploaded += n;
            rebind |= grown;
        }
        if rebind {
            let (tile_ranges, tile_indices) = match &self.tiles {
                Some(t) => (&t.ranges, &t.indices),
                None => (&self.empty_storage, &self.empty_storage),
            };
            self.bind_group = Some(device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("lantern frame"),
                layout: &self.bind_group_layout,
                entries: &[
                    buffer_entry(0, &self.frame.buffer),
                    buffer_entry(1, &self.lights.buffer),
                    buffer_entry(2, &self.clusters.buffer),
                    buffer_entry(3, &self.indices.buffer),
                    buffer_entry(4, &self.objects.buffer),
                    buffer_entry(5, tile_ranges),
                    buffer_entry(6, tile_indices),
                ],
            }));
        }
        if self.tile_lists_on {
            self.bind_tile_lists(rebind);
        }
        uploaded
    }

    /// The pipeline of a draw in this frame: its specular, texture and faces variant.
    fn pipeline_key(&self, data: &FrameData<'_>, d: Draw) -> PipelineKey {
        self.forced.apply(PipelineKey {
            mode: data.mode,
            aov: self.aov,
            kinds: data.kinds,
            specular: d.specular,
            textured: d.slot != 0,
            depth_lists: self.tile_lists_on,
            faces: d.faces,
        })
    }

    /// The draws, grouped by pipeline variant and texture (slot 0 is the
    /// untextured default), with the variants used built.
    fn draw_order(&mut self, data: &FrameData<'_>) -> Vec<Draw> {
        let mut order = std::mem::take(&mut self.order);
        order.clear();
        for (i, o) in data.objects.iter().enumerate() {
            order.push(Draw {
                specular: o.k_s.iter().any(|&k| k > 0.0),
                faces: data.faces.get(i).copied().unwrap_or_default(),
                slot: self.texture_slot(data.textures.get(i).copied().flatten()),
                object: i as u32,
            });
        }
        order.sort_unstable();
        let mut last = None;
        for &d in &order {
            if last != Some(d.variant()) {
                last = Some(d.variant());
                self.pipeline(self.pipeline_key(data, d));
            }
        }
        order
    }

    /// Records the forward pass into the HDR target (and the AOVs), clearing
    /// them first. Returns the draw calls.
    fn forward_pass(&self, encoder: &mut wgpu::CommandEncoder, order: &[Draw], data: &FrameData<'_>) -> usize {
        let views: Vec<wgpu::TextureView> = std::iter::once(&self.targets.color)
            .chain(self.targets.aovs.iter().flatten())
            .map(|t| t.create_view(&Default::default()))
            .collect();
        let depth_view = self.targets.depth.create_view(&Default::default());
        let attachment = |view| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })
        };
        let color_attachments: Vec<_> = views.iter().map(attachment).collect();
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("lantern forward"),
            color_attachments: &color_attachments,
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &depth_view,
                // With tile lists, the pre-pass has written the depth already.
                depth_ops: Some(wgpu::Operations {
                    load: match self.tile_lists_on {
                        true => wgpu::LoadOp::Load,
                        false => wgpu::LoadOp::Clear(0.0),
                    },
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: self.render_timestamps(timing::TimedPass::Shading),
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, self.bind_group.as_ref(), &[]);
        self.draw_objects(&mut pass, order, data)
    }

    /// Draws `order` in `pass`, switching pipeline and texture only where they
    /// change; objects whose mesh or texture is missing or empty are skipped.
    fn draw_objects(&self, pass: &mut wgpu::RenderPass<'_>, order: &[Draw], data: &FrameData<'_>) -> usize {
        let mut draws = 0;
        let mut current = None;
        let mut bound_slot = None;
        for &d in order {
            let (slot, i) = (d.slot, d.object);
            let Some(mesh) = self.meshes.get(data.meshes[i as usize]) else {
                continue;
            };
            if mesh.index_count == 0 {
                continue;
            }
            let Some(group) = self.texture_group(slot) else {
                continue;
            };
            if current != Some(d.variant()) {
                pass.set_pipeline(&self.pipelines[&self.pipeline_key(data, d)]);
                current = Some(d.variant());
            }
            if bound_slot != Some(slot) {
                pass.set_bind_group(1, group, &[]);
                bound_slot = Some(slot);
            }
            pass.set_vertex_buffer(0, mesh.vertices.slice(..));
            pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..mesh.index_count, 0, i..i + 1);
            draws += 1;
        }
        draws
    }
}
