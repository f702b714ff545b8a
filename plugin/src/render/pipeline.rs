//! Pipeline variants: which features a [`PipelineKey`] compiles in, and the
//! render pipeline built for each key on first use (see the parent module's
//! "Specialization" section). Features reach WGSL as `override` constants, so
//! a variant's dead branches compile away.

use super::{HDR_FORMAT, Renderer, VERTEX_BUFFER, depth_state};
use crate::gpu::overrides;
use crate::settings::ShadingMode;

/// Which light kinds a frame holds (the shader skips the others).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct LightKinds {
    /// Any directional light.
    pub directional: bool,
    /// Any point light.
    pub point: bool,
    /// Any spot light.
    pub spot: bool,
}

/// Which faces of a draw are rasterized ([`crate::material::SingleSided`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Faces {
    /// Both faces: a double-sided drawable (the default).
    #[default]
    Both,
    /// Front faces only, wound counter-clockwise on screen.
    FrontCcw,
    /// Front faces only, wound clockwise on screen: a single-sided drawable
    /// under a mirroring transform (negative determinant).
    FrontCw,
}

impl Faces {
    /// Every variant, in order.
    pub const ALL: [Faces; 3] = [Faces::Both, Faces::FrontCcw, Faces::FrontCw];

    /// The faces of a drawable: both unless it is single-sided; a
    /// single-sided one's front faces turn clockwise where its model matrix
    /// mirrors (`det()`, the upper 3×3 determinant, is negative; asked only
    /// for single-sided drawables).
    pub fn of(single_sided: bool, det: impl FnOnce() -> f32) -> Self {
        match single_sided {
            false => Faces::Both,
            true if det() < 0.0 => Faces::FrontCw,
            true => Faces::FrontCcw,
        }
    }

    /// The primitive state that rasterizes these faces.
    pub(super) fn primitive(self) -> wgpu::PrimitiveState {
        let (front_face, cull_mode) = match self {
            Faces::Both => (wgpu::FrontFace::Ccw, None),
            Faces::FrontCcw => (wgpu::FrontFace::Ccw, Some(wgpu::Face::Back)),
            Faces::FrontCw => (wgpu::FrontFace::Cw, Some(wgpu::Face::Back)),
        };
        wgpu::PrimitiveState {
            front_face,
            cull_mode,
            ..Default::default()
        }
    }
}

/// A pipeline variant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct PipelineKey {
    /// Per-pixel or per-vertex.
    pub mode: ShadingMode,
    /// Whether the position, normal and albedo AOVs are written.
    pub aov: bool,
    /// Light kinds compiled in.
    pub kinds: LightKinds,
    /// Whether the specular term is compiled in.
    pub specular: bool,
    /// Whether the base-colour texture modulates `k_a` and `k_d`.
    pub textured: bool,
    /// Whether per-pixel shading reads the depth-aware tile lists (after the
    /// depth pre-pass: depth tested `GreaterEqual`, not written).
    pub depth_lists: bool,
    /// The faces drawn.
    pub faces: Faces,
}

/// Pipeline features compiled in even where a frame does not need them.
///
/// For measurement only: the `speed_vs_error` report renders with
/// [`ForcedFeatures::ALL`] (the generic pipeline) and with one feature
/// specialized at a time, to show what specialization buys. The default,
/// nothing forced, is what Lantern always does: every pipeline compiles in
/// only the light kinds the frame holds, the specular term only for materials
/// with `k_s > 0`, and the texture only for textured draws. Forcing a feature
/// on does not change the image beyond f32 rounding: a light kind that is
/// absent is never met in the light loop, `k_s = 0` adds zero, and an
/// untextured draw samples the 1×1 white texture.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct ForcedFeatures {
    /// `HAS_DIRECTIONAL` in every pipeline.
    pub directional: bool,
    /// `HAS_POINT` in every pipeline.
    pub point: bool,
    /// `HAS_SPOT` in every pipeline.
    pub spot: bool,
    /// `HAS_SPECULAR` in every pipeline.
    pub specular: bool,
    /// `HAS_TEXTURE` in every pipeline.
    pub texture: bool,
}

impl ForcedFeatures {
    /// Nothing forced: fully specialized pipelines (Lantern's behaviour).
    pub const NONE: Self = Self {
        directional: false,
        point: false,
        spot: false,
        specular: false,
        texture: false,
    };
    /// Everything forced: the generic pipeline.
    pub const ALL: Self = Self {
        directional: true,
        point: true,
        spot: true,
        specular: true,
        texture: true,
    };

    /// `key` with the forced features added.
    pub(super) fn apply(self, key: PipelineKey) -> PipelineKey {
        PipelineKey {
            kinds: LightKinds {
                directional: key.kinds.directional || self.directional,
                point: key.kinds.point || self.point,
                spot: key.kinds.spot || self.spot,
            },
            specular: key.specular || self.specular,
            textured: key.textured || self.texture,
            ..key
        }
    }
}

impl Renderer {
    /// The pipeline of `key`, built on first use and cached.
    pub(super) fn pipeline(&mut self, key: PipelineKey) -> &wgpu::RenderPipeline {
        let (shader, layout, device) = (&self.shader, &self.pipeline_layout, &self.ctx.device);
        self.pipelines
            .entry(key)
            .or_insert_with(|| create_pipeline(device, shader, layout, key))
    }
}

/// The `override` constants of `key`: 1 for a feature compiled in, 0 for one left out.
fn override_constants(key: PipelineKey) -> [(&'static str, f64); 6] {
    let flag = |b: bool| if b { 1.0 } else { 0.0 };
    [
        (overrides::HAS_DIRECTIONAL, flag(key.kinds.directional)),
        (overrides::HAS_POINT, flag(key.kinds.point)),
        (overrides::HAS_SPOT, flag(key.kinds.spot)),
        (overrides::HAS_SPECULAR, flag(key.specular)),
        (overrides::HAS_TEXTURE, flag(key.textured)),
        (overrides::DEPTH_LISTS, flag(key.depth_lists)),
    ]
}

/// The vertex and fragment entry points of `key`'s shading mode, with or
/// without AOVs. Per-vertex shading without AOVs passes only the colour (and,
/// textured, the specular sum and the uv) to the fragment stage.
fn entry_points(key: PipelineKey) -> (&'static str, &'static str) {
    match (key.mode, key.aov) {
        (ShadingMode::PerPixel, false) => ("vs_pixel", "fs_pixel"),
        (ShadingMode::PerPixel, true) => ("vs_pixel", "fs_pixel_aov"),
        (ShadingMode::PerVertex, false) if key.textured => ("vs_vertex_textured", "fs_vertex_textured"),
        (ShadingMode::PerVertex, false) => ("vs_vertex_color", "fs_vertex_color"),
        (ShadingMode::PerVertex, true) => ("vs_vertex", "fs_vertex_aov"),
    }
}

/// The Phong pipeline of `key`: reversed-Z depth, the key's faces, HDR colour
/// (and the three AOVs when `key.aov`).
fn create_pipeline(
    device: &wgpu::Device,
    shader: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    key: PipelineKey,
) -> wgpu::RenderPipeline {
    let constants = override_constants(key);
    let options = wgpu::PipelineCompilationOptions {
        constants: &constants,
        ..Default::default()
    };
    let (vs, fs) = entry_points(key);
    let target = Some(wgpu::ColorTargetState {
        format: HDR_FORMAT,
        blend: None,
        write_mask: wgpu::ColorWrites::ALL,
    });
    let targets: &[Option<wgpu::ColorTargetState>] = if key.aov {
        &[target.clone(), target.clone(), target.clone(), target]
    } else {
        &[target]
    };
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("lantern phong"),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module: shader,
            entry_point: Some(vs),
            compilation_options: options.clone(),
            buffers: &[Some(VERTEX_BUFFER)],
        },
        primitive: key.faces.primitive(),
        depth_stencil: Some(match key.depth_lists {
            true => depth_state(false, wgpu::CompareFunction::GreaterEqual),
            false => depth_state(true, wgpu::CompareFunction::Greater),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: shader,
            entry_point: Some(fs),
            compilation_options: options,
            targets,
        }),
        multiview_mask: None,
        cache: None,
    })
}
