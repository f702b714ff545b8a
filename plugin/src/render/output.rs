//! The output pass: Lantern's one way from its linear HDR target to a
//! display view.
//!
//! Lantern shades into its own `Rgba32Float` target, which keeps the exact
//! linear values (the AOVs and accuracy tests read them). Everything that
//! shows a frame — a window's surface, a texture a game owns, a PNG written
//! headless — goes through [`OutputPass::encode`]: a fullscreen triangle
//! that loads each HDR texel at the same pixel, applies the
//! [`ToneMapping`] setting and, where the view's format needs it, the sRGB
//! transfer function (`shaders/output.wgsl`).
//!
//! - **Coverage.** Pixels Lantern drew nothing on (alpha 0), and pixels
//!   outside the HDR target when the view is larger, are discarded: with
//!   [`OutputLoad::Load`] they keep what the view held; with
//!   [`OutputLoad::Clear`] they get the clear colour.
//! - **Encoding** ([`OutputEncoding::for_format`]): an sRGB format encodes
//!   in hardware; an 8/10-bit unorm format gets the transfer function in the
//!   shader; a float format receives linear values (tone mapped, unclamped
//!   when the tone mapping is `None`).
//! - **Validation.** A view that cannot be rendered to (a depth or integer
//!   format, no `RENDER_ATTACHMENT` usage, multisampled, not 2D) is refused
//!   with [`RenderError::OutputTarget`] before anything is encoded.

use super::{GpuContext, RenderError, Renderer};
use crate::settings::ToneMapping;
use std::collections::HashMap;

/// The format headless PNG output is rendered in (8-bit, sRGB-encoded by the hardware).
pub const SRGB8_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

/// The WGSL of the output pass, from `shaders/`.
pub const OUTPUT_WGSL: &str = include_str!("../../../shaders/output.wgsl");

/// What happens to the view's pixels that Lantern does not cover.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OutputLoad {
    /// Keep them: Lantern's covered pixels are drawn over the view's content.
    Load,
    /// Clear the whole view to this colour first (components as the view's
    /// format stores them; for an sRGB format, linear values that the
    /// hardware encodes). The default is opaque black.
    Clear(wgpu::Color),
}

impl Default for OutputLoad {
    fn default() -> Self {
        Self::Clear(wgpu::Color::BLACK)
    }
}

impl OutputLoad {
    fn op(self) -> wgpu::LoadOp<wgpu::Color> {
        match self {
            Self::Load => wgpu::LoadOp::Load,
            Self::Clear(c) => wgpu::LoadOp::Clear(c),
        }
    }
}

/// A view to write a frame into, with its format and load choice.
/// Cheap to clone (wgpu handles are reference-counted).
#[derive(Clone, Debug)]
pub struct OutputView {
    /// The view (2D, single-sampled, of a texture with `RENDER_ATTACHMENT` usage).
    pub view: wgpu::TextureView,
    /// The view's format (it may differ from the texture's through `view_formats`).
    pub format: wgpu::TextureFormat,
    /// What happens to the pixels Lantern does not cover.
    pub load: OutputLoad,
}

impl OutputView {
    /// A view of `view` in `format`.
    pub fn new(view: wgpu::TextureView, format: wgpu::TextureFormat, load: OutputLoad) -> Self {
        Self { view, format, load }
    }

    /// The default view of `texture`, in the texture's format.
    pub fn of_texture(texture: &wgpu::Texture, load: OutputLoad) -> Self {
        Self::new(texture.create_view(&Default::default()), texture.format(), load)
    }
}

/// How the output pass encodes colour for a view format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum OutputEncoding {
    /// An sRGB format: the shader writes linear values, the hardware encodes.
    Hardware,
    /// A linear 8/10-bit unorm format: the shader applies the sRGB transfer function.
    Shader,
    /// A float format: linear values are written (scene-referred, unclamped without tone mapping).
    Linear,
}

impl OutputEncoding {
    /// The encoding the output pass uses for `format`.
    pub fn for_format(format: wgpu::TextureFormat) -> Self {
        use wgpu::TextureFormat as F;
        if format.is_srgb() {
            return Self::Hardware;
        }
        match format {
            F::R16Float
            | F::Rg16Float
            | F::Rgba16Float
            | F::R32Float
            | F::Rg32Float
            | F::Rgba32Float
            | F::Rg11b10Ufloat
            | F::Rgb9e5Ufloat => Self::Linear,
            _ => Self::Shader,
        }
    }
}

/// The pass's uniform block (`OutputParams` in the WGSL).
#[repr(C)]
#[derive(Clone, Copy, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
struct Params {
    tone: u32,
    encode_srgb: u32,
    clamp_output: u32,
    _pad: u32,
}

impl Params {
    fn new(format: wgpu::TextureFormat, tone: ToneMapping) -> Self {
        let encoding = OutputEncoding::for_format(format);
        Self {
            tone: match tone {
                ToneMapping::None => 0,
                ToneMapping::AcesFitted => 1,
                ToneMapping::AgX => 2,
            },
            encode_srgb: (encoding == OutputEncoding::Shader) as u32,
            clamp_output: (encoding != OutputEncoding::Linear) as u32,
            _pad: 0,
        }
    }
}

/// The output pass: its pipelines (one per view format) and uniform block.
/// Created by a [`Renderer`] on first use.
pub struct OutputPass {
    shader: wgpu::ShaderModule,
    layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    pipelines: HashMap<wgpu::TextureFormat, wgpu::RenderPipeline>,
    params: wgpu::Buffer,
    params_now: Option<Params>,
}

impl OutputPass {
    /// Compiles the shader and creates the layouts on `device`.
    pub fn new(device: &wgpu::Device) -> Self {
        let shader = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("output.wgsl"),
            source: wgpu::ShaderSource::Wgsl(OUTPUT_WGSL.into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("lantern output"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: false },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("lantern output"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let params = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("lantern output params"),
            size: size_of::<Params>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Self {
            shader,
            layout,
            pipeline_layout,
            pipelines: HashMap::new(),
            params,
            params_now: None,
        }
    }

    /// Checks that `target` can be rendered to on `ctx`'s adapter.
    pub fn validate(ctx: &GpuContext, target: &OutputView) -> Result<(), RenderError> {
        let texture = target.view.texture();
        let format = target.format;
        let bad = |why: String| Err(RenderError::OutputTarget(why));
        if format.is_depth_stencil_format()
            || !matches!(
                format.sample_type(None, None),
                Some(wgpu::TextureSampleType::Float { .. })
            )
        {
            return bad(format!(
                "{format:?} is not a colour format with float or unorm channels"
            ));
        }
        let features = ctx.adapter.get_texture_format_features(format);
        if !features.allowed_usages.contains(wgpu::TextureUsages::RENDER_ATTACHMENT) {
            return bad(format!("{format:?} cannot be rendered to on this adapter"));
        }
        if !texture.usage().contains(wgpu::TextureUsages::RENDER_ATTACHMENT) {
            return bad("the view's texture lacks RENDER_ATTACHMENT usage".into());
        }
        if texture.sample_count() != 1 || texture.dimension() != wgpu::TextureDimension::D2 {
            return bad("the view must be of a single-sampled 2D texture".into());
        }
        if format.remove_srgb_suffix() != texture.format().remove_srgb_suffix() {
            return bad(format!(
                "the view format {format:?} does not belong to the texture's {:?}",
                texture.format()
            ));
        }
        Ok(())
    }

    fn pipeline(&mut self, device: &wgpu::Device, format: wgpu::TextureFormat) -> &wgpu::RenderPipeline {
        let (shader, layout) = (&self.shader, &self.pipeline_layout);
        self.pipelines.entry(format).or_insert_with(|| {
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("lantern output"),
                layout: Some(layout),
                vertex: wgpu::VertexState {
                    module: shader,
                    entry_point: Some("vs_fullscreen"),
                    compilation_options: Default::default(),
                    buffers: &[],
                },
                primitive: Default::default(),
                depth_stencil: None,
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: shader,
                    entry_point: Some("fs_output"),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        })
    }

    /// Encodes the pass: `hdr` (Lantern's colour target, or `None` when no
    /// frame was drawn: then only the load op runs) into `target`.
    /// The caller has validated `target` ([`OutputPass::validate`]).
    pub fn encode(
        &mut self,
        ctx: &GpuContext,
        encoder: &mut wgpu::CommandEncoder,
        hdr: Option<&wgpu::Texture>,
        target: &OutputView,
        tone: ToneMapping,
    ) {
        let params = Params::new(target.format, tone);
        if self.params_now != Some(params) {
            ctx.queue.write_buffer(&self.params, 0, bytemuck::bytes_of(&params));
            self.params_now = Some(params);
        }
        let group = hdr.map(|hdr| {
            let view = hdr.create_view(&Default::default());
            ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("lantern output"),
                layout: &self.layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureView(&view),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: self.params.as_entire_binding(),
                    },
                ],
            })
        });
        if group.is_some() {
            self.pipeline(&ctx.device, target.format);
        }
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("lantern output"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &target.view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: target.load.op(),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        if let Some(group) = &group {
            pass.set_pipeline(&self.pipelines[&target.format]);
            pass.set_bind_group(0, group, &[]);
            pass.draw(0..3, 0..1);
        }
    }
}

impl Renderer {
    /// Frames drawn into the HDR target so far (by [`Renderer::render`]).
    pub fn frames_rendered(&self) -> u64 {
        self.frames_rendered
    }

    /// Encodes the output pass into `encoder`: the HDR target, tone mapped
    /// with `tone` and encoded for the view's format, over `target` (see
    /// [`output`](super::output)). With `scene == false` only the view's load op runs (no
    /// frame to show, e.g. no camera). A view that cannot be rendered to is
    /// refused with [`RenderError::OutputTarget`] and nothing is encoded.
    pub fn encode_output(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        target: &OutputView,
        tone: ToneMapping,
        scene: bool,
    ) -> Result<(), RenderError> {
        OutputPass::validate(&self.ctx, target)?;
        let pass = self.output.get_or_insert_with(|| OutputPass::new(&self.ctx.device));
        pass.encode(&self.ctx, encoder, scene.then_some(&self.targets.color), target, tone);
        Ok(())
    }

    /// [`Renderer::encode_output`] in its own command buffer, submitted now
    /// (after the frame's draw, on the same queue).
    pub fn write_output(&mut self, target: &OutputView, tone: ToneMapping, scene: bool) -> Result<(), RenderError> {
        let mut encoder = self.ctx.device.create_command_encoder(&Default::default());
        self.encode_output(&mut encoder, target, tone, scene)?;
        self.ctx.queue.submit([encoder.finish()]);
        Ok(())
    }

    /// The last frame through the output pass into a new target-sized
    /// texture of `format` (an 8-bit RGBA or BGRA format), read back: the
    /// headless way to get the displayed image (PNG output).
    pub fn read_back_output(
        &mut self,
        format: wgpu::TextureFormat,
        load: OutputLoad,
        tone: ToneMapping,
    ) -> Result<OutputImage, RenderError> {
        if !is_rgba8_format(format) {
            return Err(RenderError::OutputTarget(format!(
                "{format:?}: reading back needs an 8-bit RGBA or BGRA format"
            )));
        }
        let (width, height) = self.size();
        let texture = self.ctx.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("lantern output image"),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let scene = self.frames_rendered > 0;
        self.write_output(&OutputView::of_texture(&texture, load), tone, scene)?;
        read_back_rgba8(&self.ctx, &texture)
    }
}

/// An 8-bit frame read back from an output view: RGBA, row-major from the top-left.
#[derive(Clone, Debug, PartialEq)]
pub struct OutputImage {
    /// The format it was rendered in.
    pub format: wgpu::TextureFormat,
    /// The pixels as stored (the bytes of an sRGB or shader-encoded format are
    /// sRGB-encoded), reordered to RGBA for BGRA formats.
    pub image: image::RgbaImage,
}

impl OutputImage {
    /// Writes the image as PNG.
    pub fn save_png(&self, path: impl AsRef<std::path::Path>) -> Result<(), RenderError> {
        self.image
            .save(path.as_ref())
            .map_err(|e| RenderError::Image(e.to_string()))
    }
}

/// Formats [`read_back_rgba8`] understands.
pub fn is_rgba8_format(format: wgpu::TextureFormat) -> bool {
    use wgpu::TextureFormat as F;
    matches!(
        format,
        F::Rgba8Unorm | F::Rgba8UnormSrgb | F::Bgra8Unorm | F::Bgra8UnormSrgb
    )
}

/// Copies an 8-bit RGBA or BGRA texture (with `COPY_SRC` usage) back to the CPU and waits.
pub fn read_back_rgba8(ctx: &GpuContext, texture: &wgpu::Texture) -> Result<OutputImage, RenderError> {
    let format = texture.format();
    if !is_rgba8_format(format) {
        return Err(RenderError::Readback(format!(
            "{format:?} is not an 8-bit RGBA/BGRA format"
        )));
    }
    if !texture.usage().contains(wgpu::TextureUsages::COPY_SRC) {
        return Err(RenderError::Readback("the texture lacks COPY_SRC usage".into()));
    }
    let (w, h) = (texture.width(), texture.height());
    let row = w as u64 * 4;
    let padded = row.next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT as u64);
    let buf = ctx.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("lantern output readback"),
        size: padded * h as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = ctx.device.create_command_encoder(&Default::default());
    encoder.copy_texture_to_buffer(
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
    ctx.queue.submit([encoder.finish()]);
    buf.map_async(wgpu::MapMode::Read, .., |_| {});
    ctx.device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| RenderError::Readback(e.to_string()))?;
    let bgra = matches!(
        format,
        wgpu::TextureFormat::Bgra8Unorm | wgpu::TextureFormat::Bgra8UnormSrgb
    );
    let mut pixels = Vec::with_capacity((row * h as u64) as usize);
    {
        let view = buf
            .get_mapped_range(..)
            .map_err(|e| RenderError::Readback(format!("{e:?}")))?;
        for y in 0..h as u64 {
            let start = (y * padded) as usize;
            for px in view[start..start + row as usize].chunks_exact(4) {
                pixels.extend_from_slice(&if bgra {
                    [px[2], px[1], px[0], px[3]]
                } else {
                    [px[0], px[1], px[2], px[3]]
                });
            }
        }
    }
    buf.unmap();
    let image = image::RgbaImage::from_raw(w, h, pixels)
        .ok_or_else(|| RenderError::Readback("pixel count does not match the size".into()))?;
    Ok(OutputImage { format, image })
}
