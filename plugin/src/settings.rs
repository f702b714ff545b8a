//! Per-world configuration ([`LightingSettings`]) and per-frame counters ([`LightingStats`]).

use bevy_ecs::prelude::*;
use glam::{Mat3, Vec3};

/// How the Phong equation is evaluated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ShadingMode {
    /// In the fragment shader, on the interpolated position and normal (exact; the default).
    #[default]
    PerPixel,
    /// At each vertex, with the colour interpolated (Gouraud): cheaper, and it
    /// misses highlights and light pools that fall between vertices. A vertex
    /// inside the view uses its cluster's light list; one outside the view
    /// (still needed for interpolation) uses the outside lights (the kept
    /// lights whose bound reaches outside the view) listed in its cell of a
    /// world-space grid over them, and none when it is beyond every one's bound.
    PerVertex,
}

/// The view-frustum cluster grid: `x × y` screen tiles and `z` depth slices.
///
/// Slice 0 spans `[near, first_slice_depth]`; slices `1..z` are spaced
/// exponentially from `first_slice_depth` to the far plane, so a tiny near
/// plane does not waste slices. `1×1×1` is brute force: every fragment loops
/// over every kept light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClusterGrid {
    /// Screen tiles across. Default 32.
    pub x: u32,
    /// Screen tiles down. Default 18.
    pub y: u32,
    /// Depth slices. Default 48.
    pub z: u32,
    /// View depth where slice 0 ends (clamped into `(near, far)`). Default 5.0.
    pub first_slice_depth: f32,
}

impl Default for ClusterGrid {
    fn default() -> Self {
        Self {
            x: 32,
            y: 18,
            z: 48,
            first_slice_depth: 5.0,
        }
    }
}

impl ClusterGrid {
    /// The brute-force grid: one cluster holding every kept light.
    pub const BRUTE_FORCE: Self = Self {
        x: 1,
        y: 1,
        z: 1,
        first_slice_depth: 5.0,
    };

    /// Total number of clusters (each dimension counts as at least 1).
    pub fn cluster_count(&self) -> usize {
        self.x.max(1) as usize * self.y.max(1) as usize * self.z.max(1) as usize
    }
}

/// Which path `Cull` takes to find the visible lights. Both give identical
/// results; they differ in what their cost follows (see
/// [`systems::cull`](crate::systems::cull)).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum CullPath {
    /// The indexed path while few lights change, the fused pass otherwise
    /// (chosen per frame from the fraction of lights that changed). The default.
    #[default]
    Auto,
    /// Always the fused pass over every light.
    Fused,
    /// Always the indexed path (change-driven store, world-space index).
    Indexed,
    /// Always the fused pass, with every light validated in full every
    /// frame: none of the shortcuts that trust the ECS change ticks (a light
    /// whose component is unchanged and that was valid last frame otherwise
    /// has only its position checked, and batches of such lights out of view
    /// are passed over). For a game that changes light components without
    /// change detection (`bypass_change_detection`), and as the from-scratch
    /// reference the tests compare the other paths with. Its cost follows
    /// the light count: against the default, `light_cost --rebuild`, four
    /// alternating rounds (`benches/README.md`), 100,000 moving lights with
    /// 7.5% in view 0.89 → 1.86 ms of light stages, 10,000 all in view 0.88
    /// → 0.90 ms, the static level of 101,000 lights 0.42 → 2.39 ms.
    Rebuild,
}

/// Which light lists per-pixel shading reads. Both shade exactly the lights
/// that reach each pixel; they differ in how many others a pixel evaluates
/// for nothing (see [`Renderer`](crate::Renderer)'s "Depth-aware tile lists").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum LightLists {
    /// [`DepthAware`](Self::DepthAware) from
    /// [`LightLists::AUTO_MIN_LIGHTS`] (512) kept point and spot lights up,
    /// [`Clustered`](Self::Clustered) below: the pre-pass and the list
    /// building cost a fixed few milliseconds a frame on lavapipe, which
    /// only pay off once pixels evaluate many lights for nothing. The default.
    #[default]
    Auto,
    /// A depth pre-pass, then a compute pass that keeps, for every 4×4-pixel
    /// tile, the lights of its clusters whose bound touches the box of the
    /// points actually drawn there (a spot light also needs its cone to touch
    /// the box's bounding sphere, as `Assign` tests it against each cluster).
    DepthAware,
    /// The cluster lists as the CPU built them (one per view-frustum cell,
    /// bounded by the whole slice). Per-vertex shading always uses these.
    Clustered,
}

impl LightLists {
    /// Where [`LightLists::Auto`] switches to the depth-aware lists. Chosen
    /// from `shading_cost` at 1280×720 on lavapipe: the depth-aware lists
    /// were 0.64× as fast at 1 light, 0.95× at 256, 1.01× at 400, 1.11× at
    /// 600, 1.21× at 1,000 and 2.97× at 10,000 (`benches/README.md`, "Full
    /// frames on lavapipe"); the crossover is near 400.
    pub const AUTO_MIN_LIGHTS: usize = 512;
}

/// Lighting configuration, one per world.
#[derive(Resource, Clone, Copy, Debug, PartialEq)]
pub struct LightingSettings {
    /// Light budget N: at most this many point and spot lights are packed per
    /// frame. When more survive culling, the N with the largest estimated
    /// contribution are kept and the rest are counted in
    /// [`LightingStats::lights_dropped`]. Directional lights are not part of the budget.
    /// Default 1024.
    pub max_lights: usize,
    /// The cluster grid. Default 32×18×48 (40×40-pixel tiles at 1280×720),
    /// chosen by measurement: fewer lights evaluated per pixel and a faster
    /// frame than 16×9×24, for a little more CPU assignment time. The numbers
    /// come from the `shading_cost` and `light_cost` benches
    /// (`benches/README.md`, "Defaults and why").
    pub grid: ClusterGrid,
    /// The error budget `E_min`: a light of infinite range is culled past
    /// `r_cull = sqrt(max_channel(i_d, i_s) / E_min)`, where it adds less than
    /// `E_min` irradiance. Must be > 0. Default 1e-3 (a quarter of an 8-bit step).
    pub min_irradiance: f32,
    /// Per-pixel (default) or per-vertex shading.
    pub shading: ShadingMode,
    /// Linear scale applied to every light's diffuse and specular colour
    /// before shading (the ambient term is not scaled). Default 1.0, which
    /// leaves unitless colours as they are. Photometric scenes (candela, lux,
    /// as glTF files carry) set it from an EV100 with [`exposure_from_ev100`].
    ///
    /// Changing it every frame (a fade, an auto-exposure) is cheap: the
    /// indexed `Cull` path keeps its stored lights and exposes only the
    /// visible ones, and gives each light of infinite range (whose reach
    /// grows with the exposure) its new reach. Where more than a quarter of
    /// the point and spot lights have an infinite range, each new exposure
    /// rebuilds that store instead, and [`CullPath::Auto`] runs the fused
    /// pass until the value settles
    /// ([`LightStore::takes_exposure`](crate::LightStore::takes_exposure)).
    pub exposure: f32,
    /// Threads for cluster assignment: the calling thread and helper threads
    /// that `Assign` starts on first use and keeps between frames (fed
    /// through crossbeam channels); small work stays on one thread: see
    /// [`MIN_LIGHTS_PER_THREAD`](crate::cluster::MIN_LIGHTS_PER_THREAD) and
    /// [`MIN_PAIRS_PER_THREAD`](crate::cluster::MIN_PAIRS_PER_THREAD). The
    /// result is identical for every value. Default: the machine's available
    /// parallelism. On the 2-vCPU machine this project is measured on, 2
    /// threads assign 100,000 moving lights 1.69× faster than one, 10,000
    /// 1.46× faster, and scene 5's 1,024 lights (about 30,000 pairs) 1.34×
    /// faster; 1,000 lights of 3,600 pairs stay on one thread
    /// (`light_cost --threads N`; numbers in `benches/README.md`,
    /// "Defaults and why"). Set 1 to keep Lantern on the calling thread.
    pub threads: usize,
    /// Whether `Assign`'s helper thread starts on the cluster lists while
    /// `Cull` is still walking the lights, taking the visible lights' bounds
    /// in chunks as `Cull` finds them (the `assign` module's docs). It does
    /// on frames after one whose kept lights were the fused `Cull`'s own
    /// candidates, in `Cull`'s order or reordered by `Rank` with
    /// at least half of them kept, and enough for two threads. The lists are
    /// identical either way; a frame that turns out otherwise (most lights
    /// dropped, or reordered when the frame before was not) drops the
    /// helper's work and assigns as usual. Default on; needs `threads ≥ 2`.
    /// Within one process on the 2-vCPU machine this project is measured
    /// on, it took the light stages of `peer-bevy`'s scenes 1, 2 and 4
    /// (100,000, 10,000 and 5,500 moving lights, every visible one kept)
    /// 14%, 15% and 15% faster, medians of ten runs (`benches/README.md`,
    /// "Assigning during `Cull`").
    pub assign_during_cull: bool,
    /// List a light in a cluster only when its bounding sphere truly reaches
    /// the cluster's cell (the piece of the view frustum between two column
    /// planes, two row planes and two depths), instead of the cell's
    /// view-space box. Perspective cells are narrower than their boxes near
    /// their near end, so the box lists some pairs whose sphere misses the
    /// cell; those add nothing to any pixel. Exact lists come within 0.1% of
    /// the exact pair count (the rest is the rounding pad), against a few
    /// percent more with the boxes, for more `Assign` time
    /// (`benches/README.md`, "Exact cells"). The image is the same either
    /// way. Default off.
    pub exact_cells: bool,
    /// Keep each light's cluster runs from frame to frame, and reuse them
    /// while the light has moved less than a margin that cannot change them
    /// (3e-4 of its view depth): the walk gives the same runs for the
    /// light's sphere shrunk and grown by a little more than the margin, so
    /// it gives them for every position within it (`cluster`'s `reuse`
    /// module; a spot's cone test is shrunk and grown too, and its runs are
    /// kept only while its cone is the same to the bit). The lists are the
    /// same either way (`tests/tests/reuse.rs`). A light moving slowly, as in
    /// a game's flickering torches or swaying lamps, is walked twice once in
    /// several frames instead of once every frame; one moving faster than
    /// its margin a frame is walked as usual. Where few lights' runs
    /// changed, last frame's lists are patched with those changes instead
    /// of joined afresh ([`AssignSplit::patched`]). Used where a helper assigns
    /// during `Cull` ([`Self::assign_during_cull`]). Default on. With every
    /// light wobbling, it took `peer-bevy`'s scenes 2, 3 and 4 from 1.41 to
    /// 1.04, 0.52 to 0.34 and 1.47 to 0.96 ms in one set of six rounds
    /// (`benches/README.md`, "Kept cluster runs").
    pub reuse_runs: bool,
    /// How `Cull` finds the visible lights. Default [`CullPath::Auto`].
    pub cull_path: CullPath,
    /// Leave out drawables whose bounding sphere is outside the view frustum
    /// (`Objects` set), so their vertices are never shaded. The image is the
    /// same either way (`tests/tests/object_culling.rs`); off is for
    /// measuring what it saves. Default on.
    pub cull_objects: bool,
    /// The display transform applied when a frame is written to an output
    /// view (a window, a game's texture, a PNG). Only the output pass applies
    /// it: the HDR target and the AOVs keep the exact linear values. Default
    /// [`ToneMapping::None`].
    pub tone_mapping: ToneMapping,
    /// The light lists per-pixel shading reads. Default [`LightLists::Auto`].
    pub light_lists: LightLists,
}

/// The display transform from Lantern's linear HDR colour to a displayable
/// `[0, 1]` linear colour, applied by the output pass (then sRGB-encoded).
///
/// [`ToneMapping::apply`] is the CPU twin of `shaders/output.wgsl`, used to
/// check the GPU pass.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ToneMapping {
    /// Clamp to `[0, 1]` (exact below 1; what the accuracy tests compare). The default.
    #[default]
    None,
    /// Stephen Hill's fit of the ACES RRT + sRGB ODT: filmic, saturated highlights roll off to white.
    AcesFitted,
    /// AgX (Troy Sobotka's curve, in the minimal polynomial fit): hues hold up better than ACES in
    /// bright saturated lights.
    AgX,
}

/// ACES fitted: sRGB → ACES AP1-ish input matrix (rows).
const ACES_IN: [[f32; 3]; 3] = [
    [0.597_19, 0.354_58, 0.048_23],
    [0.076_00, 0.908_34, 0.015_66],
    [0.028_40, 0.133_83, 0.837_77],
];
/// ACES fitted: output matrix back to linear sRGB (rows).
const ACES_OUT: [[f32; 3]; 3] = [
    [1.604_75, -0.531_08, -0.073_67],
    [-0.102_08, 1.108_13, -0.006_05],
    [-0.003_27, -0.072_76, 1.076_02],
];
/// AgX inset matrix (columns).
const AGX_IN: [f32; 9] = [
    0.842_479_06,
    0.042_328_24,
    0.042_375_65,
    0.078_433_6,
    0.878_468_6,
    0.078_433_6,
    0.079_223_75,
    0.079_166_13,
    0.879_143,
];
/// AgX outset matrix (columns).
const AGX_OUT: [f32; 9] = [
    1.196_879,
    -0.052_896_85,
    -0.052_971_64,
    -0.098_020_88,
    1.151_903_1,
    -0.098_043_45,
    -0.099_029_74,
    -0.098_961_18,
    1.151_073_7,
];
/// AgX log2 range.
const AGX_MIN_EV: f32 = -12.473_931;
const AGX_MAX_EV: f32 = 4.026_069;

impl ToneMapping {
    /// Maps a linear HDR colour to linear display colour in `[0, 1]`.
    /// Non-finite and negative channels count as 0.
    pub fn apply(self, rgb: Vec3) -> Vec3 {
        let c = Vec3::from_array(rgb.to_array().map(|v| if v.is_finite() { v.max(0.0) } else { 0.0 }));
        match self {
            Self::None => c.min(Vec3::ONE),
            Self::AcesFitted => {
                let rows = |m: &[[f32; 3]; 3], v: Vec3| {
                    Vec3::new(
                        Vec3::from(m[0]).dot(v),
                        Vec3::from(m[1]).dot(v),
                        Vec3::from(m[2]).dot(v),
                    )
                };
                let v = rows(&ACES_IN, c);
                let a = v * (v + 0.024_578_6) - 0.000_090_537;
                let b = v * (0.983_729 * v + 0.432_951) + 0.238_081;
                rows(&ACES_OUT, a / b).clamp(Vec3::ZERO, Vec3::ONE)
            }
            Self::AgX => {
                let v = Mat3::from_cols_array(&AGX_IN) * c;
                let v = v
                    .max(Vec3::splat(1e-10))
                    .to_array()
                    .map(|x| x.log2().clamp(AGX_MIN_EV, AGX_MAX_EV));
                let x = (Vec3::from(v) - AGX_MIN_EV) / (AGX_MAX_EV - AGX_MIN_EV);
                let (x2, x4) = (x * x, x * x * x * x);
                let curve =
                    15.5 * x4 * x2 - 40.14 * x4 * x + 31.96 * x4 - 6.868 * x2 * x + 0.4298 * x2 + 0.1191 * x - 0.002_32;
                let display = Mat3::from_cols_array(&AGX_OUT) * curve;
                Vec3::from(display.max(Vec3::ZERO).to_array().map(|d| d.powf(2.2))).min(Vec3::ONE)
            }
        }
    }
}

/// The linear exposure for a camera at `ev100`: `1 / (1.2 · 2^ev100)`, the
/// usual photometric convention (the luminance that maps to 1.0 is `1.2 · 2^ev100`).
pub fn exposure_from_ev100(ev100: f32) -> f32 {
    1.0 / (1.2 * 2f32.powf(ev100))
}

impl Default for LightingSettings {
    fn default() -> Self {
        Self {
            max_lights: 1024,
            grid: ClusterGrid::default(),
            min_irradiance: 1e-3,
            shading: ShadingMode::PerPixel,
            exposure: 1.0,
            threads: default_threads(),
            assign_during_cull: true,
            exact_cells: false,
            reuse_runs: true,
            cull_path: CullPath::Auto,
            cull_objects: true,
            tone_mapping: ToneMapping::None,
            light_lists: LightLists::Auto,
        }
    }
}

/// What the last frame did with the lights. Reset every frame, except
/// [`LightingStats::surface`], which counts from the start.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq)]
pub struct LightingStats {
    /// Light entities found (all kinds). On every frame with a valid camera,
    /// `lights_seen = lights_valid + lights_invalid` and `lights_visible =
    /// lights_kept + lights_dropped` (the soak checks both every frame);
    /// without one no light is validated, and only this count is filled in.
    pub lights_seen: usize,
    /// Lights that passed validation.
    pub lights_valid: usize,
    /// Lights rejected by validation (see [`LightingErrors`](crate::LightingErrors)).
    pub lights_invalid: usize,
    /// Valid lights whose bounds touch the view frustum (directional lights always do).
    pub lights_visible: usize,
    /// Lights packed for the GPU.
    pub lights_kept: usize,
    /// Visible lights left out because of the budget N.
    pub lights_dropped: usize,
    /// Point and spot lights whose component or `GlobalTransform` changed (or
    /// which were added) since the last frame, on frames that count them: every
    /// indexed frame, and under [`CullPath::Auto`] the fused frames that decide
    /// the path (see [`systems::cull`](crate::systems::cull)); `None` on others.
    pub lights_changed: Option<usize>,
    /// `Cull` took the indexed path this frame (see [`CullPath`]).
    pub indexed: bool,
    /// The indexed path built its whole light store this frame (the frame
    /// that costs it most): on entering the path, after a new `E_min`, or
    /// after a new exposure that the stored lights cannot take (see
    /// [`LightStore::takes_exposure`](crate::LightStore::takes_exposure));
    /// also on the frame that numbers it again by cell, where most of the
    /// lights that the last build found changed sat still (no pass over
    /// the lights, but the slots are sorted and indexed again: see
    /// [`LightStore::renumber_due`](crate::LightStore::renumber_due)).
    pub store_built: bool,
    /// Drawable entities rejected because their material is invalid.
    pub materials_invalid: usize,
    /// Drawable entities rejected because their transform is not finite, or
    /// overflows once made relative to the camera.
    pub objects_invalid: usize,
    /// Drawables left out because their bounding sphere is outside the view
    /// frustum (they would not cover a pixel).
    pub objects_culled: usize,
    /// Clusters in the grid.
    pub clusters: usize,
    /// Entries in the cluster index list.
    pub cluster_light_pairs: usize,
    /// Most lights listed by one cluster.
    pub max_lights_per_cluster: usize,
    /// Mean lights listed per cluster.
    pub mean_lights_per_cluster: f32,
    /// Bytes written to GPU buffers this frame (lights, clusters, objects, meshes).
    pub bytes_uploaded: usize,
    /// Draw calls issued this frame.
    pub draws: usize,
    /// Wall time of each stage this frame.
    pub timings: StageTimings,
    /// The frame was not drawn because a packed array exceeded the GPU's
    /// storage-buffer limit (see [`RenderError::BufferLimit`](crate::RenderError::BufferLimit)).
    pub over_buffer_limit: bool,
    /// Cumulative window-surface counters (kept across the per-frame reset;
    /// zero without [`crate::window`]).
    pub surface: SurfaceStats,
}

/// What the window's surface did since the app started: one counter per
/// outcome of `wgpu::Surface::get_current_texture` and per action taken.
/// Filled by [`crate::window`]; cumulative.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SurfaceStats {
    /// Frames presented.
    pub presented: u64,
    /// Updates that ran with the render skipped (minimized, zero size, or an outcome below without a texture).
    pub skipped: u64,
    /// `Suboptimal`: presented, then the surface was reconfigured.
    pub suboptimal: u64,
    /// `Outdated`: reconfigured, frame skipped.
    pub outdated: u64,
    /// `Lost`: the surface was recreated, frame skipped.
    pub lost: u64,
    /// `Timeout`: frame skipped.
    pub timeout: u64,
    /// `Occluded`: frame skipped.
    pub occluded: u64,
    /// `Validation`: frame skipped, reported as a typed error.
    pub validation: u64,
    /// Surface configurations (the first, resizes, and the reconfigurations above).
    pub configured: u64,
    /// Surfaces created (the first and each recreation after `Lost`).
    pub created: u64,
}

/// Wall time of each of Lantern's stages in one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimings {
    /// `Cull`: validation, view-space bounds and the frustum test (on the
    /// indexed path: the store update, the index query and the exact test).
    pub cull: std::time::Duration,
    /// `Rank`: ranking under the budget.
    pub rank: std::time::Duration,
    /// `Assign`: cluster assignment and the light array.
    pub assign: std::time::Duration,
    /// `Pack`: the frame constants.
    pub pack: std::time::Duration,
    /// `Objects`: material validation and per-object constants.
    pub objects: std::time::Duration,
    /// `Render`: uploads and draw encoding (CPU side; the GPU runs asynchronously).
    pub render: std::time::Duration,
    /// Where `assign`'s time went (all zero on a frame that reused last frame's lists).
    pub assign_split: AssignSplit,
}

/// Where one frame's `Assign` time went, seen from the calling thread: its
/// parts add up to [`StageTimings::assign`] less the bookkeeping around
/// them. A profile for tuning the thread count and the block size on a
/// machine (`lantern-peer-bevy` prints their medians).
///
/// ```
/// # use lantern::LightingStats;
/// # let stats = LightingStats::default();
/// let s = stats.timings.assign_split;
/// if s.threads > 1 {
///     println!(
///         "helpers started {:?} after their jobs; this thread took {} of {} blocks",
///         s.helper_start, s.own_blocks, s.blocks
///     );
/// }
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AssignSplit {
    /// Threads that built the lists: the calling thread and its helpers.
    pub threads: usize,
    /// Until every helper had its job (waking a sleeping helper is a system call).
    pub start: std::time::Duration,
    /// The light array, packed on the calling thread while the helpers start.
    pub pack: std::time::Duration,
    /// The calling thread's own share of the lists.
    pub share: std::time::Duration,
    /// Waiting for the helpers' shares after its own.
    pub wait: std::time::Duration,
    /// Joining the shares into the lists (or patching last frame's: `patched`).
    pub join: std::time::Duration,
    /// The longest a helper took from its job being sent to starting on it
    /// (0 with one thread): how late a sleeping thread wakes.
    pub helper_start: std::time::Duration,
    /// Blocks of lights the calling thread assigned...
    pub own_blocks: usize,
    /// ... of this many (the rest went to the helpers).
    pub blocks: usize,
    /// Whether a helper assigned lights while `Cull` ran
    /// ([`LightingSettings::assign_during_cull`]): the blocks are then the
    /// chunks `Cull` sent, `start` is 0 and `helper_start` counts from the
    /// job's sending in `Cull`.
    pub ahead: bool,
    /// With `ahead`: the kept lights were `Cull`'s candidates reordered by
    /// `Rank` (and some dropped, over the budget), and the shares were joined
    /// in the kept order ([`crate::cluster::join_shares_permuted`]).
    pub ahead_reordered: bool,
    /// A helper started on the lists during `Cull`, but the kept lights were
    /// not `Cull`'s candidates as sent (`Rank` reordered or dropped some):
    /// its work was dropped and the lists built as usual.
    pub ahead_dropped: bool,
    /// With `ahead`: lights whose runs were reused from an earlier frame
    /// (they moved less than their margin since; see
    /// [`LightingSettings::reuse_runs`])...
    pub reused: usize,
    /// ... and those certified this frame (walked twice, their runs kept).
    pub certified: usize,
    /// With `ahead`: the lists are last frame's with this frame's changes
    /// applied (the lights whose runs changed taken out of their old
    /// clusters and put into their new ones) instead of joined from the
    /// shares. The lists are the same either way.
    pub patched: bool,
}

impl StageTimings {
    /// Cull + Rank + Assign + Pack: the per-frame CPU cost of the lights.
    pub fn lights(&self) -> std::time::Duration {
        self.cull + self.rank + self.assign + self.pack
    }
}

/// The machine's available parallelism, read once (on Linux it reads the
/// cgroup limits, and settings are made per fuzz input and per test app).
fn default_threads() -> usize {
    static THREADS: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *THREADS.get_or_init(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
}
