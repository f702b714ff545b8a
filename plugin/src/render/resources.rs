//! GPU resources the renderer owns: synced storage buffers, render targets, textures.

use super::{DEPTH_FORMAT, GpuContext, GpuMesh, HDR_FORMAT};
use crate::gpu::{GpuCluster, GpuFrame, GpuLight, GpuObject, GpuVertex};
use crate::mesh::Mesh;
use crate::store::{Store, StoreHandle};
use crate::texture::{AddressMode, FilterMode, Texture, TextureSampler};

/// The GPU side of a [`Store`], slot by slot: `G` is what one value became on
/// the GPU. Dropping a `G` frees its GPU memory.
pub(super) struct Mirror<G> {
    /// The store identity and revision last mirrored.
    seen: Option<(u64, u64)>,
    /// Per store slot: the generation mirrored and its GPU copy.
    slots: Vec<Option<(u32, G)>>,
}

impl<G> Default for Mirror<G> {
    fn default() -> Self {
        Self {
            seen: None,
            slots: Vec::new(),
        }
    }
}

impl<G> Mirror<G> {
    /// Uploads what the store gained and drops what it lost since the last
    /// call (nothing at all when its revision did not move). `upload` returns
    /// the GPU copy and the bytes it wrote; the sum is returned.
    pub(super) fn sync<T: Send + Sync + 'static, H: StoreHandle + Send + Sync + 'static>(
        &mut self,
        store: &Store<T, H>,
        mut upload: impl FnMut(&T) -> (G, usize),
    ) -> usize {
        if self.seen == Some(store.revision()) {
            return 0;
        }
        if self.seen.map(|(id, _)| id) != Some(store.revision().0) {
            self.slots.clear();
        }
        self.seen = Some(store.revision());
        self.slots.truncate(store.slot_count());
        self.slots.resize_with(store.slot_count(), || None);
        let mut bytes = 0;
        for (index, mirrored) in self.slots.iter_mut().enumerate() {
            match store.slot(index) {
                Some((handle, _)) if matches!(mirrored, Some((g, _)) if *g == handle.generation()) => {}
                Some((handle, value)) => {
                    let (gpu, n) = upload(value);
                    bytes += n;
                    *mirrored = Some((handle.generation(), gpu));
                }
                None => *mirrored = None,
            }
        }
        bytes
    }

    /// The GPU copy behind a handle, if it is mirrored at that handle's generation.
    pub(super) fn get<H: StoreHandle>(&self, handle: H) -> Option<&G> {
        match self.slots.get(handle.index() as usize)? {
            Some((generation, gpu)) if *generation == handle.generation() => Some(gpu),
            _ => None,
        }
    }

    /// The GPU copy in slot `index`, whatever its generation.
    pub(super) fn by_index(&self, index: u32) -> Option<&G> {
        self.slots.get(index as usize)?.as_ref().map(|(_, gpu)| gpu)
    }

    /// Every GPU copy held.
    pub(super) fn values(&self) -> impl Iterator<Item = &G> {
        self.slots.iter().flatten().map(|(_, gpu)| gpu)
    }
}

/// Uploads one mesh's vertex and index buffers, its triangles and vertices
/// in the order that shades each vertex about once
/// ([`vertex_order`](super::vertex_order)); the same triangles, with the same windings.
pub(super) fn upload_mesh(ctx: &GpuContext, mesh: &Mesh) -> GpuMesh {
    let vertex = |i: usize| GpuVertex {
        position: mesh.positions[i].to_array(),
        normal: mesh.normals[i].to_array(),
        uv: mesh.uvs.get(i).copied().unwrap_or_default().to_array(),
    };
    let count = mesh.positions.len().min(mesh.normals.len());
    let order = super::vertex_order::vertex_order(&mesh.indices, count);
    let (verts, indices): (Vec<GpuVertex>, &[u32]) = match &order {
        Some(o) => (o.old_vertex.iter().map(|&v| vertex(v as usize)).collect(), &o.indices),
        // Not whole triangles of valid indices: as given (the draw reads what it reads).
        None => ((0..count).map(vertex).collect(), &mesh.indices),
    };
    let make = |label, contents: &[u8], usage| {
        let buffer = ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: (contents.len() as u64).max(4).next_multiple_of(4),
            usage: usage | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        if !contents.is_empty() {
            ctx.queue.write_buffer(&buffer, 0, contents);
        }
        buffer
    };
    GpuMesh {
        vertices: make(
            "lantern vertices",
            bytemuck::cast_slice(&verts),
            wgpu::BufferUsages::VERTEX,
        ),
        indices: make(
            "lantern indices",
            bytemuck::cast_slice(indices),
            wgpu::BufferUsages::INDEX,
        ),
        index_count: indices.len() as u32,
    }
}

/// A storage or uniform buffer that grows geometrically and remembers what it holds,
/// so unchanged data is not uploaded again.
pub(super) struct SyncedBuffer {
    pub(super) label: &'static str,
    pub(super) usage: wgpu::BufferUsages,
    pub(super) buffer: wgpu::Buffer,
    pub(super) shadow: Vec<u8>,
}

impl SyncedBuffer {
    pub(super) fn new(device: &wgpu::Device, label: &'static str, usage: wgpu::BufferUsages, min_size: u64) -> Self {
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size: min_size,
            usage: usage | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self {
            label,
            usage,
            buffer,
            shadow: Vec::new(),
        }
    }

    /// Makes the buffer hold `data`. Returns (bytes uploaded, whether the buffer was replaced).
    /// `limit` caps the geometric growth (the caller has checked `data` fits in it).
    pub(super) fn sync(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        data: &[u8],
        limit: u64,
    ) -> (usize, bool) {
        let mut grown = false;
        if data.len() as u64 > self.buffer.size() {
            let size = (data.len() as u64)
                .next_power_of_two()
                .min(limit)
                .max(data.len() as u64);
            self.buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(self.label),
                size,
                usage: self.usage | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            self.shadow.clear();
            grown = true;
        }
        if !grown && self.shadow == data {
            return (0, false);
        }
        if !data.is_empty() {
            queue.write_buffer(&self.buffer, 0, data);
        }
        self.shadow.clear();
        self.shadow.extend_from_slice(data);
        (data.len(), grown)
    }
}

pub(super) struct Targets {
    pub(super) width: u32,
    pub(super) height: u32,
    pub(super) color: wgpu::Texture,
    /// Position, normal and albedo AOVs; allocated only when AOVs are on.
    pub(super) aovs: Option<[wgpu::Texture; 3]>,
    pub(super) depth: wgpu::Texture,
}

impl Targets {
    pub(super) fn new(device: &wgpu::Device, width: u32, height: u32, aov: bool) -> Self {
        let tex = |label, format, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let hdr = wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::COPY_SRC
            | wgpu::TextureUsages::TEXTURE_BINDING;
        Self {
            width,
            height,
            color: tex("lantern hdr colour", HDR_FORMAT, hdr),
            aovs: aov.then(|| {
                [
                    tex("lantern position aov", HDR_FORMAT, hdr),
                    tex("lantern normal aov", HDR_FORMAT, hdr),
                    tex("lantern albedo aov", HDR_FORMAT, hdr),
                ]
            }),
            // Sampled by the tile-list pass after the depth pre-pass.
            depth: tex(
                "lantern depth",
                DEPTH_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            ),
        }
    }
}

/// The `GpuFrame` uniform at `binding`.
pub(super) fn frame_uniform_entry(binding: u32, visibility: wgpu::ShaderStages) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: wgpu::BufferSize::new(size_of::<GpuFrame>() as u64),
        },
        count: None,
    }
}

/// A storage array at `binding` holding at least one `element`-byte element
/// (wgpu checks the bound buffers against this when the bind group is made,
/// not per draw).
pub(super) fn storage_entry(
    binding: u32,
    read_only: bool,
    element: usize,
    visibility: wgpu::ShaderStages,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: wgpu::BufferSize::new(element as u64),
        },
        count: None,
    }
}

/// A whole buffer bound at `binding`.
pub(super) fn buffer_entry(binding: u32, buffer: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding,
        resource: buffer.as_entire_binding(),
    }
}

/// The group-0 bind group layout: the frame uniform, the light, cluster,
/// index and object arrays, and the depth-aware tile ranges and indices.
pub(super) fn frame_bind_group_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    let vis = wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT;
    let storage = |binding, element| storage_entry(binding, true, element, vis);
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("lantern frame"),
        entries: &[
            frame_uniform_entry(0, vis),
            storage(1, size_of::<GpuLight>()),
            storage(2, size_of::<GpuCluster>()),
            storage(3, size_of::<u32>()),
            storage(4, size_of::<GpuObject>()),
            storage(5, size_of::<GpuCluster>()),
            storage(6, size_of::<u32>()),
        ],
    })
}

/// The group-1 bind group layout: base-colour texture and sampler.
pub(super) fn texture_bind_group_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    let vis = wgpu::ShaderStages::VERTEX | wgpu::ShaderStages::FRAGMENT;
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("lantern base colour"),
        entries: &[
            wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: vis,
                ty: wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Float { filterable: true },
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
                count: None,
            },
            wgpu::BindGroupLayoutEntry {
                binding: 1,
                visibility: vis,
                ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                count: None,
            },
        ],
    })
}

pub(super) fn filter(f: FilterMode) -> wgpu::FilterMode {
    match f {
        FilterMode::Nearest => wgpu::FilterMode::Nearest,
        FilterMode::Linear => wgpu::FilterMode::Linear,
    }
}

pub(super) fn address(a: AddressMode) -> wgpu::AddressMode {
    match a {
        AddressMode::ClampToEdge => wgpu::AddressMode::ClampToEdge,
        AddressMode::Repeat => wgpu::AddressMode::Repeat,
        AddressMode::MirroredRepeat => wgpu::AddressMode::MirrorRepeat,
    }
}

/// Uploads one texture with its mip chain; returns its bind group and the bytes written,
/// or `None` when it exceeds the device's texture size limit.
pub(super) fn upload_texture(
    ctx: &GpuContext,
    layout: &wgpu::BindGroupLayout,
    t: &Texture,
) -> Option<(wgpu::BindGroup, usize)> {
    let max = ctx.device.limits().max_texture_dimension_2d;
    if t.width() > max || t.height() > max {
        log::warn!(
            "lantern: a {}x{} texture exceeds the device limit {max}; drawn untextured",
            t.width(),
            t.height()
        );
        return None;
    }
    let (texture, bytes) = write_mip_chain(ctx, t);
    let sampler = create_sampler(ctx, &t.sampler());
    let view = texture.create_view(&Default::default());
    let group = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("lantern base colour"),
        layout,
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&view),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::Sampler(&sampler),
            },
        ],
    });
    Some((group, bytes))
}

/// An `Rgba8UnormSrgb` texture holding every mip level of `t`, and the bytes written.
fn write_mip_chain(ctx: &GpuContext, t: &Texture) -> (wgpu::Texture, usize) {
    let texture = ctx.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("lantern base colour"),
        size: wgpu::Extent3d {
            width: t.width(),
            height: t.height(),
            depth_or_array_layers: 1,
        },
        mip_level_count: t.levels().len() as u32,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8UnormSrgb,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    let mut bytes = 0;
    for (level, data) in t.levels().iter().enumerate() {
        let (w, h) = ((t.width() >> level).max(1), (t.height() >> level).max(1));
        ctx.queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: level as u32,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            data,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(w * 4),
                rows_per_image: Some(h),
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        bytes += data.len();
    }
    (texture, bytes)
}

/// The wgpu sampler of a texture's sampling parameters.
fn create_sampler(ctx: &GpuContext, s: &TextureSampler) -> wgpu::Sampler {
    ctx.device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("lantern base colour"),
        address_mode_u: address(s.wrap_u),
        address_mode_v: address(s.wrap_v),
        mag_filter: filter(s.mag_filter),
        min_filter: filter(s.min_filter),
        mipmap_filter: match s.mipmap_filter {
            Some(FilterMode::Linear) => wgpu::MipmapFilterMode::Linear,
            _ => wgpu::MipmapFilterMode::Nearest,
        },
        ..Default::default()
    })
}
