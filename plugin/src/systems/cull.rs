//! `LanternSystems::Cull`: find and validate the camera, then find the
//! visible lights, by one of two paths that give identical results:
//!
//! - **The fused pass** (here): one pass over the lights that validates each
//!   ([`crate::error`]), computes its view-space bound, tests the bound
//!   against the view frustum and, for a visible light, builds its GPU
//!   record. The validation and the frustum test are fused on purpose: one
//!   pass over the lights was measured faster than two. Its cost follows the
//!   light count; it is the path for frames in which many lights move.
//! - **The indexed path** ([`super::cull_indexed`]): a [`LightStore`] of
//!   records updated only for the lights that changed, a world-space index
//!   queried with the frustum, and last frame's result reused when nothing
//!   changed. Its cost follows what changed and what is near the view.
//!
//! [`CullPath::Auto`] picks per frame from the fraction of point and spot
//! lights that changed (component or `GlobalTransform`, read from the change
//! ticks the fused pass visits anyway): the indexed path after
//! [`QUIET_FRAMES`] frames at or under [`ENTER_INDEXED_BELOW`], the fused pass
//! again after a frame over [`LEAVE_INDEXED_ABOVE`]. While many lights
//! change, the fused pass counts only every [`COUNT_EVERY`]th frame (reading
//! every light's transform ticks measured 8% of the pass on a scene that is
//! mostly out of view). A frame with a new `E_min` counts as one in which
//! every light changed: it enters every light's reach, so the indexed path
//! builds its whole store again, far dearer than a fused pass (at 101k
//! lights, 5–18 ms against under 1 ms; benches/README, "A build over the
//! last one"). So does a new exposure where the store cannot take it
//! ([`LightStore::takes_exposure`](super::light_store::LightStore::takes_exposure):
//! more than a quarter of the lights of infinite range, whose reach grows
//! with the exposure, or an exposed colour out of range); otherwise the
//! records hold the colours before the exposure, the indexed path exposes
//! only the visible lights and gives the lights of infinite range their new
//! reach, and an auto-exposure or a fade keeps it. Where the fused pass takes over, the indexed path comes
//! back once the fused pass has counted [`QUIET_FRAMES`] quiet frames after
//! the value settles (within [`COUNT_EVERY`] + [`QUIET_FRAMES`] frames). Both thresholds come from
//! the `light_cost` bench (`benches/README.md`). Both paths hand `Rank` the same
//! candidates, in orders that differ; `Rank` orders them by keys they share.
//! Output: [`PackedLights::view`], [`VisibleLights`], and the visible
//! lights' GPU records ([`PackedLights::lights`]) in the order they were
//! found (`pack::start_records`).
//!
//! [`LightStore`]: super::light_store::LightStore

use super::assign::{AheadSink, AssignScratch};
use super::cull_indexed::{FrameInputs, IndexedLights, LightQuery, PointQuery, Rows, SpotQuery};
use super::light_store::{point_gpu, reach, spot_gpu_with};
use super::pack::start_records;
use super::prefetch::{prefetch_slice, prefetch_tail};
use super::{Candidate, PackedLights, ViewState, ViewportSize, VisibleLights};
use crate::cluster::{self, ClusterLayout, ConeMemo, FrustumTest, LightBound};
use crate::error::{self, LightingError, LightingErrors};
use crate::gpu::{GpuLight, LIGHT_DIRECTIONAL};
use crate::light::{DirectionalLight, PointLight, SpotLight, peak_intensity};
use crate::settings::{CullPath, LightingSettings, LightingStats};
use crate::transform::{Camera, GlobalTransform};
use bevy_ecs::prelude::*;
use glam::{DVec3, Mat3, Mat4, Vec3, Vec4};
use std::time::Instant;

/// The auto choice enters the indexed path when at most this fraction of the
/// point and spot lights changed, [`QUIET_FRAMES`] frames in a row.
pub const ENTER_INDEXED_BELOW: f32 = 0.10;
/// The auto choice returns to the fused pass after a frame in which more than
/// this fraction of the point and spot lights changed.
pub const LEAVE_INDEXED_ABOVE: f32 = 0.25;
/// Quiet frames before the auto choice enters the indexed path.
pub const QUIET_FRAMES: u32 = 2;
/// While many lights change, the fused pass counts the changes on one frame in this many.
pub const COUNT_EVERY: u32 = 8;

/// The directional lights as `Cull` reads them.
pub type DirectionalQuery<'w, 's> = Query<'w, 's, (Entity, &'static DirectionalLight, &'static GlobalTransform)>;

/// [`CullPath::Auto`]'s state: which path runs next frame.
#[derive(Default, Debug)]
pub struct PathChoice {
    indexed: bool,
    quiet: u32,
    /// Fused frames since the last one that counted.
    uncounted: u32,
}

impl PathChoice {
    /// Whether this fused frame counts its changes: while quiet frames are
    /// being confirmed, else one frame in [`COUNT_EVERY`].
    fn counts(&self) -> bool {
        self.quiet > 0 || self.uncounted + 1 >= COUNT_EVERY
    }

    /// Takes in one frame's count of changed lights out of `lights` (`None`: not counted).
    fn observe(&mut self, changed: Option<usize>, lights: usize) {
        let Some(changed) = changed else {
            self.uncounted += 1;
            return;
        };
        self.uncounted = 0;
        let fraction = changed as f32 / lights.max(1) as f32;
        if self.indexed {
            if fraction > LEAVE_INDEXED_ABOVE {
                *self = Self::default();
            }
        } else if fraction <= ENTER_INDEXED_BELOW {
            self.quiet += 1;
            self.indexed = self.quiet >= QUIET_FRAMES;
        } else {
            self.quiet = 0;
        }
    }
}

/// `Cull`: the camera's view, and every valid light whose bound touches the
/// frustum, with its GPU record (in the light array). An invalid camera is reported and gives no
/// view (nothing is drawn); an invalid light is reported and left out.
#[allow(clippy::too_many_arguments)]
pub fn cull_lights(
    settings: Res<LightingSettings>,
    size: Res<ViewportSize>,
    mut stats: ResMut<LightingStats>,
    mut errors: ResMut<LightingErrors>,
    mut packed: ResMut<PackedLights>,
    mut visible: ResMut<VisibleLights>,
    cameras: Query<(Entity, &Camera, &GlobalTransform)>,
    directional: DirectionalQuery,
    points: PointQuery,
    spots: SpotQuery,
    mut indexed: IndexedLights,
    mut assign: ResMut<AssignScratch>,
    mut bad_exposure: Local<Option<u32>>,
    mut choice: Local<PathChoice>,
    mut unvalidated: Local<bool>,
    mut last_records: Local<Option<[u32; 2]>>,
) {
    let start = Instant::now();
    let previous_stats = *stats;
    *stats = LightingStats {
        surface: stats.surface,
        ..LightingStats::default()
    };
    let previous = packed.view.take();
    let camera = cameras.iter().next();
    packed.view = camera.and_then(|(e, c, t)| checked_view(e, c, t, &settings, *size, previous, &mut errors));
    let PackedLights {
        view: packed_view,
        lights: records,
        ..
    } = &mut *packed;
    let point_spot_count = points.iter().len() + spots.iter().len();
    stats.lights_seen = directional.iter().len() + point_spot_count;
    let (Some(view), Some((cam, c, t))) = (&*packed_view, camera) else {
        // No light is validated this frame: the lights' standing errors stay.
        errors.keep_standing();
        // Nor are the changes since the last run seen: the next fused pass
        // validates every light in full (the indexed path rebuilds its store).
        *unvalidated = true;
        *last_records = None;
        visible.clear();
        indexed.stand_down();
        *choice = PathChoice::default();
        assign.end_cull(None, false, 0);
        return;
    };
    let exposure = checked_exposure(settings.exposure, &mut bad_exposure).0;
    // Every light was validated with this exposure on the last run: then a
    // light with an unchanged component and no standing error has an
    // acceptable exposed intensity (`PassCtx::exposure_same`).
    let records_key = [exposure.to_bits(), settings.min_irradiance.to_bits()];
    let last = last_records.replace(records_key);
    let exposure_same = last.map(|k| k[0]) == Some(records_key[0]);
    // A new `E_min`, or a new exposure that the store's records cannot take,
    // makes every light's record new: the indexed path would rebuild its
    // whole store (see the module docs), so the auto choice starts afresh on
    // the fused pass, as after a burst of changes.
    let records_new = !last.is_some_and(|[x, m]| indexed.takes((x, m), exposure, settings.min_irradiance));
    if settings.cull_path == CullPath::Auto && records_new {
        *choice = PathChoice::default();
    }
    let use_index = match settings.cull_path {
        CullPath::Auto => choice.indexed,
        CullPath::Fused | CullPath::Rebuild => false,
        CullPath::Indexed => true,
    };
    let changed = if use_index {
        *unvalidated = false;
        let inputs = FrameInputs {
            view,
            exposure,
            settings: &settings,
            size: *size,
            camera: (cam, *c, *t),
            previous: &previous_stats,
        };
        let lights = (&directional, &points, &spots);
        Some(indexed.cull(&inputs, lights, (&mut visible, records), &mut errors, &mut stats))
    } else {
        indexed.stand_down();
        // The batched test pays where most lights are out of view; where most
        // are in view it only adds work (`visit` runs for them anyway).
        let batch = previous_stats.lights_visible * 2 < previous_stats.lights_seen;
        let pass = (
            view,
            exposure,
            batch,
            &*settings,
            &directional,
            (
                std::mem::take(&mut *unvalidated) || settings.cull_path == CullPath::Rebuild,
                exposure_same,
            ),
        );
        let out = (&mut *visible, &mut *errors, &mut *stats, &mut *assign, records);
        if settings.cull_path == CullPath::Auto && choice.counts() {
            Some(fused_pass::<true>(pass, (&points, &spots), out))
        } else {
            fused_pass::<false>(pass, (&points, &spots), out);
            None
        }
    };
    if settings.cull_path == CullPath::Auto {
        choice.observe(changed, point_spot_count);
    }
    stats.lights_changed = changed;
    stats.indexed = use_index;
    // The candidates as `Cull` leaves them, with the light array in their
    // order (`Assign` checks whether `Rank` left them or only reordered
    // them). The indexed path does not assign during `Cull`: its candidates
    // all come at its end.
    assign.end_cull(Some(visible.last_changed()), use_index, visible.candidates.len());
    stats.timings.cull = start.elapsed();
}

/// The fused pass (see the module docs); with `COUNT`, returns how many
/// point and spot lights changed since the last run (else 0).
///
/// The lights are read table by table through contiguous iteration: slices
/// of entities, components and change ticks, walked in query order (12%
/// faster than the query's own iterator on `light_cost`'s many_lights layout).
fn fused_pass<const COUNT: bool>(
    (view, exposure, batch, settings, directional, (revalidate, exposure_same)): (
        &ViewState,
        f32,
        bool,
        &LightingSettings,
        &DirectionalQuery,
        (bool, bool),
    ),
    (points, spots): (&PointQuery, &SpotQuery),
    (visible, errors, stats, assign, records): (
        &mut VisibleLights,
        &mut LightingErrors,
        &mut LightingStats,
        &mut AssignScratch,
        &mut Vec<GpuLight>,
    ),
) -> usize {
    visible.clear();
    visible.reused = false;
    let VisibleLights {
        directional: dir_lights,
        directional_entities,
        candidates,
        ..
    } = visible;
    let dir_invalid = directional_lights(directional, exposure, errors, dir_lights, directional_entities);
    start_records(records, dir_lights);
    let mut sink = PassSink {
        records,
        candidates,
        errors: Vec::new(),
        changed: 0,
        descending: true,
        last: None,
        ahead: assign.begin_ahead(&view.layout, settings, dir_lights.len() as u32),
        cones: ConeMemo::default(),
    };
    let ctx = PassCtx {
        origin: view.origin.as_vec3(),
        view_rotation: view.view_rotation,
        frustum: view.layout.frustum_test(),
        exposure,
        e_min: settings.min_irradiance,
        // Fully validated, no light is passed over: the batched test would find nothing to skip.
        batch: batch && !revalidate,
        revalidate,
        exposure_same,
        errors,
    };
    walk_lights::<PointLight, COUNT>(&ctx, points, &mut sink);
    walk_lights::<SpotLight, COUNT>(&ctx, spots, &mut sink);
    let PassSink {
        errors: rejected,
        changed,
        descending,
        ahead,
        ..
    } = sink;
    if let Some(ahead) = ahead {
        assign.end_ahead(ahead);
    }
    let invalid = dir_invalid + rejected.len();
    // In walk order: points, then spots.
    for e in rejected {
        errors.report(e);
    }
    visible.descending = descending;
    stats.lights_invalid = invalid;
    stats.lights_valid = stats.lights_seen - invalid;
    stats.lights_visible = visible.directional.len() + visible.candidates.len();
    changed
}

/// Validates the directional lights (always visible) into `out` and
/// `entities`; reports and counts the invalid ones.
pub(super) fn directional_lights(
    lights: &DirectionalQuery,
    exposure: f32,
    errors: &mut LightingErrors,
    out: &mut Vec<GpuLight>,
    entities: &mut Vec<Entity>,
) -> usize {
    out.clear();
    entities.clear();
    let mut invalid = 0;
    for (entity, l, t) in lights {
        let checked = error::validate_directional(entity, l, t).and_then(|dir| {
            let l = l.exposed(exposure);
            let gpu = GpuLight {
                kind: LIGHT_DIRECTIONAL,
                direction: dir.to_array(),
                diffuse: l.diffuse.to_array(),
                specular: l.specular.to_array(),
                ..Default::default()
            };
            error::validate_gpu_light(entity, &gpu).map(|()| gpu)
        });
        match checked {
            Ok(gpu) => {
                out.push(gpu);
                entities.push(entity);
            }
            Err(e) => {
                invalid += 1;
                errors.report(e);
            }
        }
    }
    invalid
}

/// What every light of a fused pass is tested against. The view's numbers
/// are copied in by value, so the loop over the lights keeps them in
/// registers (read through the `ViewState` they were reloaded for every light).
struct PassCtx<'a> {
    /// The camera's translation in f32 (see [`relative`]).
    origin: Vec3,
    view_rotation: Mat3,
    frustum: FrustumTest,
    exposure: f32,
    e_min: f32,
    /// Whether the batched out-of-view test runs ([`PassLight::out_of_view`]):
    /// when under half of the lights were visible last frame.
    batch: bool,
    /// Every light is validated in full, as if its component had changed:
    /// on [`CullPath::Rebuild`], and after a run that validated no light (it
    /// had no camera), whose change ticks do not say what was validated.
    revalidate: bool,
    /// The last run validated every light with this frame's exposure. A
    /// light whose component is unchanged and that has no standing error then
    /// has an acceptable exposed intensity (it had one on that run), so the
    /// batched test need not compute it ([`PassLight::out_of_view`]).
    exposure_same: bool,
    /// The standing errors (read only: a light with one is validated in full).
    errors: &'a LightingErrors,
}

impl PassCtx<'_> {
    /// Whether a light is validated in full: its component changed (or
    /// `revalidate`, which the caller folds into `light_changed`), or it has
    /// a standing error. Otherwise its component is unchanged and was valid,
    /// and only its transform needs checking (its position, and a spot's
    /// direction).
    #[inline(always)]
    fn checks_in_full(&self, entity: Entity, light_changed: bool) -> bool {
        light_changed || (self.errors.has_light_errors() && self.errors.light_error(entity).is_some())
    }
}

/// Where a fused pass puts what it finds.
struct PassSink<'a> {
    candidates: &'a mut Vec<Candidate>,
    /// The visible lights' records, in the candidates' order (after the directional lights').
    records: &'a mut Vec<GpuLight>,
    /// The rejected lights' errors, in walk order (reported after the walk,
    /// which reads the standing errors).
    errors: Vec<LightingError>,
    /// Lights whose component or transform changed since the last run (when counted).
    changed: usize,
    /// Whether the candidates so far are in descending key order (`Rank` then needs no sort).
    descending: bool,
    last: Option<(u32, u64)>,
    /// Where the candidates' bounds go for the assignment started during `Cull` (`assign`'s docs).
    ahead: Option<AheadSink>,
    /// The last spot cone's trigonometry (spots made from one template share
    /// their angles; within one process on `peer-bevy` scene 4, 5,000 spots
    /// of one cone, switched every two frames: `Cull` 13–19% faster).
    cones: ConeMemo,
}

impl PassSink<'_> {
    /// Inlined, the candidate is written where it goes; out of line it was
    /// built on the stack and copied with a `memcpy` call per candidate.
    /// Its record goes to the light array.
    #[inline(always)]
    fn push(&mut self, mut c: Candidate, gpu: &GpuLight) {
        c.order = self.candidates.len() as u32;
        self.records.push(*gpu);
        let key = c.order_key();
        self.descending &= self.last.is_none_or(|last| last > key);
        self.last = Some(key);
        if let Some(ahead) = &mut self.ahead {
            ahead.push(&c.bound);
        }
        self.candidates.push(c);
    }
}

/// A point or spot light as the fused pass tests it.
trait PassLight: Component + Sized {
    /// Validates one light, bounds it and, if it is visible, builds its candidate.
    fn visit(
        ctx: &PassCtx,
        entity: Entity,
        light: &Self,
        light_changed: bool,
        t: &GlobalTransform,
        sink: &mut PassSink,
    );

    /// Of [`LANES`] consecutive lights, the ones (bit `j` for light `j`)
    /// that [`Self::visit`] would find valid and out of view
    /// ([`BatchTest::skip`]) and valid and in view ([`BatchTest::seen`]),
    /// provided the light's component is unchanged and it has no standing
    /// error: the caller checks both before it uses either. Nothing skipped
    /// or seen (visit them all) unless the kind has a batched test.
    /// `intensity_ok`: every light of the batch is known to have an
    /// acceptable exposed intensity ([`PassCtx::exposure_same`]).
    #[inline(always)]
    fn out_of_view(
        _ctx: &PassCtx,
        _lights: &[Self; LANES],
        _t: &[GlobalTransform; LANES],
        _intensity_ok: bool,
    ) -> BatchTest {
        BatchTest::default()
    }

    /// [`Self::visit`] for a light the batched test found valid and in view
    /// ([`BatchTest::seen`]), unchanged and without a standing error: its
    /// radius comes from that test.
    #[inline(always)]
    fn visit_seen(ctx: &PassCtx, entity: Entity, light: &Self, t: &GlobalTransform, _radius: f32, sink: &mut PassSink) {
        Self::visit(ctx, entity, light, false, t, sink);
    }
}

/// What the batched test found for one batch of [`LANES`] lights (bit `j`
/// for light `j`).
#[derive(Default)]
struct BatchTest {
    /// Valid and out of view, provided the light is unchanged with no
    /// standing error ([`PassLight::out_of_view`]).
    skip: u32,
    /// Valid and in view on the same proviso; `radius` holds their
    /// radii, computed as [`PassLight::visit`] computes them.
    seen: u32,
    radius: [f32; LANES],
}

/// Lights per batch of the fused pass's batched test ([`PassLight::out_of_view`]).
const LANES: usize = 8;

/// How many lights ahead of its batch the batched test prefetches the
/// transforms and light components ([`super::prefetch`]). Measured in one
/// process on `peer-bevy` scene 1 (100,000 moving lights), prefetch switched
/// on and off every two frames in an experiment build: `Cull` 2–8% faster at
/// 16 to 256 lights ahead (twelve runs), 7–12% at 64 in six more runs; 64 is
/// in the middle of the range, which gave no clear best. With `Assign`'s
/// helper assigning beside `Cull` (the default there), within the noise:
/// `Cull` 0.93–1.07× over five runs.
const PREFETCH_AHEAD: usize = 64;

impl PassLight for PointLight {
    #[inline(always)]
    fn visit(
        ctx: &PassCtx,
        entity: Entity,
        light: &Self,
        light_changed: bool,
        t: &GlobalTransform,
        sink: &mut PassSink,
    ) {
        let check = if ctx.checks_in_full(entity, light_changed) {
            error::validate_point(entity, light, t)
        } else {
            error::validate_position(entity, t)
        };
        if let Err(e) = check {
            sink.errors.push(e);
            return;
        }
        let intensity = peak_intensity(light.diffuse, light.specular) * ctx.exposure;
        if !error::exposed_ok(intensity) {
            sink.errors.push(error::exposed_too_large(entity, intensity));
            return;
        }
        let pos = t.translation() - ctx.origin;
        let bound = LightBound::point(ctx.view_rotation * pos, reach(light.range, intensity, ctx.e_min));
        if let Err(e) = consider(ctx, sink, entity, bound, intensity, || {
            point_gpu(&light.exposed(ctx.exposure), pos)
        }) {
            sink.errors.push(e);
        }
    }

    /// `visit`'s arithmetic for an unchanged light (position check, exposed
    /// intensity, reach, view-space centre, frustum test), four lights at a
    /// time in glam's `Vec4`. The intensity and reach come from the
    /// functions `visit` calls (`reach`; for a batch whose lights all have
    /// a range, that range, which is what `reach` returns). The centre and
    /// the frustum test are glam's `Mat3 * Vec3` and
    /// [`FrustumTest::sphere_visible`] done lane by lane, the same
    /// operations in the same order, so every bit agrees and a light is
    /// passed over exactly when `visit` would find it valid and out of view.
    /// With `intensity_ok` and a range on every light, the intensity is
    /// neither computed nor checked (it is known to pass).
    ///
    /// Against the same test written light by light over arrays (which the
    /// compiler had vectorized in part), `Cull` executes 11% fewer
    /// instructions on `peer-bevy` scene 1 (186.4 M → 165.4 M over 25 frames,
    /// callgrind), and is 1–2% faster with the two tests switched every two
    /// frames within one process on `light_cost`'s many_lights 100k
    /// (0.983–0.990× over four sets of 400 frames, beside a prefetch without
    /// a loop that was then reverted): the pass waits on memory, not on
    /// arithmetic.
    #[inline(always)]
    fn out_of_view(
        ctx: &PassCtx,
        lights: &[Self; LANES],
        t: &[GlobalTransform; LANES],
        intensity_ok: bool,
    ) -> BatchTest {
        let (mut x, mut y, mut z) = ([0f32; LANES], [0f32; LANES], [0f32; LANES]);
        let mut range = [None; LANES];
        for j in 0..LANES {
            (x[j], y[j], z[j]) = t[j].translation().into();
            range[j] = lights[j].range;
        }
        let ranged = range.iter().all(Option::is_some);
        // A light's range is its reach (`reach` returns it): a batch of lights
        // that all have one needs no square root or division. (Within one
        // process: `Cull` 5–9% faster on peer-bevy's scene 1, 5–6% on
        // `light_cost`'s many_lights 100k.)
        // `ok`: bit `j` for an acceptable exposed intensity.
        let (radius, ok): ([f32; LANES], u32) = if ranged && intensity_ok {
            (range.map(Option::unwrap_or_default), (1 << LANES) - 1)
        } else {
            let intensity: [f32; LANES] =
                std::array::from_fn(|j| peak_intensity(lights[j].diffuse, lights[j].specular) * ctx.exposure);
            let radius = if ranged {
                range.map(Option::unwrap_or_default)
            } else {
                std::array::from_fn(|j| reach(range[j], intensity[j], ctx.e_min))
            };
            let ok = intensity.iter().enumerate();
            (
                radius,
                ok.fold(0, |bits, (j, &i)| bits | u32::from(error::exposed_ok(i)) << j),
            )
        };
        // Four lanes at a time (SSE2 on x86-64), each lane the same
        // operations in the same order as `visit`'s scalar ones: `p − origin`,
        // then glam's `Mat3 * Vec3`, whose row is `(m.x·d.x + m.y·d.y) + m.z·d.z`.
        let (o, m) = (ctx.origin, ctx.view_rotation);
        let (mut skip, mut seen) = (0u32, 0u32);
        for h in (0..LANES).step_by(4) {
            let lane = |v: &[f32; LANES]| Vec4::new(v[h], v[h + 1], v[h + 2], v[h + 3]);
            let (px, py, pz) = (lane(&x), lane(&y), lane(&z));
            let (dx, dy, dz) = (px - Vec4::splat(o.x), py - Vec4::splat(o.y), pz - Vec4::splat(o.z));
            let row = |a: f32, b: f32, c: f32| Vec4::splat(a) * dx + Vec4::splat(b) * dy + Vec4::splat(c) * dz;
            let cx = row(m.x_axis.x, m.y_axis.x, m.z_axis.x);
            let cy = row(m.x_axis.y, m.y_axis.y, m.z_axis.y);
            let cz = row(m.x_axis.z, m.y_axis.z, m.z_axis.z);
            let visible = ctx.frustum.spheres_visible(cx, cy, cz, lane(&radius));
            let finite = px.is_finite_mask() & py.is_finite_mask() & pz.is_finite_mask();
            skip |= (finite & !visible).bitmask() << h;
            seen |= (finite & visible).bitmask() << h;
        }
        BatchTest {
            skip: skip & ok,
            seen: seen & ok,
            radius,
        }
    }

    /// `visit`'s work for a light the batch found valid and in view: its
    /// intensity, view-space centre, record and candidate; the position
    /// check, the reach and the frustum test are the batch's. (The centre is
    /// computed again here rather than kept from the batch: few lights are
    /// seen, and storing every lane's centre took more instructions, about
    /// a dozen a batch against nine a light seen.)
    #[inline(always)]
    fn visit_seen(ctx: &PassCtx, entity: Entity, light: &Self, t: &GlobalTransform, radius: f32, sink: &mut PassSink) {
        let intensity = peak_intensity(light.diffuse, light.specular) * ctx.exposure;
        let pos = t.translation() - ctx.origin;
        let gpu = point_gpu(&light.exposed(ctx.exposure), pos);
        let bound = LightBound::point(ctx.view_rotation * pos, radius);
        if let Err(e) = keep(sink, entity, gpu, bound, intensity) {
            sink.errors.push(e);
        }
    }
}

impl PassLight for SpotLight {
    #[inline(always)]
    fn visit(
        ctx: &PassCtx,
        entity: Entity,
        light: &Self,
        light_changed: bool,
        t: &GlobalTransform,
        sink: &mut PassSink,
    ) {
        let check = if ctx.checks_in_full(entity, light_changed) {
            error::validate_spot(entity, light, t)
        } else {
            error::validate_spot_placement(entity, t)
        };
        let axis = match check {
            Ok(axis) => axis,
            Err(e) => {
                sink.errors.push(e);
                return;
            }
        };
        let l = &light.exposed(ctx.exposure);
        let intensity = peak_intensity(l.diffuse, l.specular);
        if !error::exposed_ok(intensity) {
            sink.errors.push(error::exposed_too_large(entity, intensity));
            return;
        }
        let pos = t.translation() - ctx.origin;
        let r = reach(l.range, intensity, ctx.e_min);
        let trig = sink.cones.get(l.inner_angle, l.outer_angle);
        let bound = LightBound::spot_with(ctx.view_rotation * pos, ctx.view_rotation * axis, r, trig.sin_cos_outer);
        if let Err(e) = consider(ctx, sink, entity, bound, intensity, || {
            spot_gpu_with(l, axis, pos, (trig.cos_inner, trig.cos_outer))
        }) {
            sink.errors.push(e);
        }
    }
}

/// Keeps a validated point or spot light if its bound touches the frustum
/// and its GPU record is in range. Its score is left to `Rank`, which needs
/// it only over the budget.
#[inline(always)]
fn consider(
    ctx: &PassCtx,
    sink: &mut PassSink,
    entity: Entity,
    bound: LightBound,
    intensity: f32,
    gpu: impl FnOnce() -> GpuLight,
) -> Result<(), LightingError> {
    if ctx.frustum.sphere_visible(bound.center, bound.radius) {
        keep(sink, entity, gpu(), bound, intensity)?;
    }
    Ok(())
}

/// Keeps a validated light in view as a candidate if its GPU record is in range.
#[inline(always)]
fn keep(
    sink: &mut PassSink,
    entity: Entity,
    gpu: GpuLight,
    bound: LightBound,
    intensity: f32,
) -> Result<(), LightingError> {
    error::validate_gpu_light(entity, &gpu)?;
    sink.push(
        Candidate {
            score: 0.0,
            order: 0,
            entity,
            bound,
            intensity,
        },
        &gpu,
    );
    Ok(())
}

/// Walks every light of kind `L` into `sink`, table by table.
fn walk_lights<L: PassLight, const COUNT: bool>(ctx: &PassCtx, query: &LightQuery<L>, sink: &mut PassSink) {
    let Ok(tables) = query.contiguous_iter() else {
        // Not dense (no table holds both components): one walk through the query.
        for (entity, l, t) in query {
            if COUNT {
                sink.changed += usize::from(l.is_changed() | t.is_changed());
            }
            L::visit(ctx, entity, &l, ctx.revalidate || l.is_changed(), &t, sink);
        }
        return;
    };
    for (entities, l, t) in tables {
        let mut rows = Rows::open(entities, l, t);
        rows.lights_unchanged &= !ctx.revalidate;
        walk_rows::<L, COUNT>(ctx, &rows, sink);
    }
}

/// Walks one table's lights into `sink`. Batch by batch, the kind's
/// batched test ([`PassLight::out_of_view`]) first marks the lights that are
/// valid and out of view; those whose component is unchanged and that have
/// no standing error are passed over, and `visit` sees the rest. The test
/// runs only when `ctx.batch` says most lights were out of view. (Measured
/// on `light_cost`'s many_lights 100k, in one process with the test switched
/// on and off frame by frame: `Cull` 12–14% faster.)
///
/// When the table's summary tick says none of its light components changed
/// and no light has a standing error, a batch's unmarked lights are found
/// from the mask and only they are read further: the entity, the change
/// ticks and the per-light loop are skipped for the rest. Of those, the
/// lights the batch found valid and in view go through
/// [`PassLight::visit_seen`] with the batch's bound (within one process on
/// `peer-bevy` scene 1, switched every two frames over six runs: `Cull`
/// 0.90–0.92×, stages 0.94–0.96×). (Measured in one
/// process against the per-light loop over every light, switched frame by
/// frame: `Cull` 9–20% faster over six runs on `light_cost`'s many_lights
/// 100k, 13–15% on `peer-bevy` scene 1.) Otherwise, and for the lights after the last
/// full batch, every light goes through [`visit_each`]; that loop too skips
/// the light ticks when the summary tick allows.
#[inline(never)]
fn walk_rows<L: PassLight, const COUNT: bool>(ctx: &PassCtx, rows: &Rows<L>, sink: &mut PassSink) {
    let (last_run, this_run) = rows.ticks;
    let no_errors = !ctx.errors.has_light_errors();
    let intensity_ok = ctx.exposure_same && rows.lights_unchanged && no_errors;
    let mut i = 0;
    if ctx.batch {
        const ALL: u32 = (1 << LANES) - 1;
        let batches = rows.lights.chunks_exact(LANES).zip(rows.transforms.chunks_exact(LANES));
        for (l, t) in batches {
            prefetch_ahead(rows, i);
            let (l, t) = (l.try_into().expect("a full batch"), t.try_into().expect("a full batch"));
            let b = L::out_of_view(ctx, l, t, intensity_ok);
            if rows.lights_unchanged && no_errors {
                // No light of the table changed and none has a standing
                // error: only the lights the batch did not pass over are
                // visited, and the batch's other columns are not read.
                if COUNT {
                    let ticks = &rows.transform_ticks[i..i + LANES];
                    sink.changed += ticks.iter().filter(|k| k.is_newer_than(last_run, this_run)).count();
                }
                let mut left = !b.skip & ALL;
                while left != 0 {
                    let j = left.trailing_zeros() as usize;
                    left &= left - 1;
                    let (e, l, t) = (rows.entities[i + j], &rows.lights[i + j], &rows.transforms[i + j]);
                    if (b.seen >> j) & 1 == 1 {
                        L::visit_seen(ctx, e, l, t, b.radius[j], sink);
                    } else {
                        L::visit(ctx, e, l, false, t, sink);
                    }
                }
            } else {
                visit_each::<L, COUNT>(ctx, rows, i..i + LANES, b.skip, sink);
            }
            i += LANES;
        }
    }
    visit_each::<L, COUNT>(ctx, rows, i..rows.entities.len(), 0, sink);
}

/// Prefetches the transforms and light components of the batch
/// [`PREFETCH_AHEAD`] lights after light `i` of `rows`.
#[inline(always)]
fn prefetch_ahead<L>(rows: &Rows<L>, i: usize) {
    let ahead = i + PREFETCH_AHEAD..i + PREFETCH_AHEAD + LANES;
    if let (Some(l), Some(t)) = (rows.lights.get(ahead.clone()), rows.transforms.get(ahead)) {
        prefetch_slice(l);
        // The batched test reads only the translation, the last 16 bytes of a `GlobalTransform`.
        t.iter().for_each(prefetch_tail);
    }
}

/// The lights `range` of one table, each through `visit` unless bit `j` of
/// `skip` marks the range's `j`th light as out of view and it is unchanged
/// with no standing error (`skip` is 0 for ranges over 32 lights).
#[inline(always)]
fn visit_each<L: PassLight, const COUNT: bool>(
    ctx: &PassCtx,
    rows: &Rows<L>,
    range: std::ops::Range<usize>,
    skip: u32,
    sink: &mut PassSink,
) {
    let (last_run, this_run) = rows.ticks;
    let no_errors = !ctx.errors.has_light_errors();
    let lights = rows.entities[range.clone()]
        .iter()
        .zip(&rows.lights[range.clone()])
        .zip(&rows.light_ticks[range.clone()])
        .zip(&rows.transforms[range.clone()])
        .zip(&rows.transform_ticks[range]);
    for (j, ((((&entity, light), light_tick), t), t_tick)) in lights.enumerate() {
        let light_changed = ctx.revalidate || (!rows.lights_unchanged && light_tick.is_newer_than(last_run, this_run));
        if COUNT {
            sink.changed += usize::from(light_changed | t_tick.is_newer_than(last_run, this_run));
        }
        let passed_over = skip != 0 && (skip >> (j % 32)) & 1 == 1;
        if passed_over && !light_changed && (no_errors || ctx.errors.light_error(entity).is_none()) {
            continue;
        }
        L::visit(ctx, entity, light, light_changed, t, sink);
    }
}

fn camera_view(
    cam: &Camera,
    t: &GlobalTransform,
    settings: &LightingSettings,
    size: ViewportSize,
    previous: Option<ViewState>,
) -> ViewState {
    let aspect = size.width.max(1) as f32 / size.height.max(1) as f32;
    let (_, rotation, translation) = t.to_scale_rotation_translation();
    let rotation = rotation.normalize();
    let view_rotation = cluster::view_rotation(rotation);
    let view = Mat4::from_mat3(view_rotation);
    // The cluster bounds depend on the projection only: reuse them while it is unchanged.
    let layout = match previous {
        Some(v) if v.layout.fits_camera(&settings.grid, cam, aspect) => v.layout,
        _ => ClusterLayout::for_camera(&settings.grid, cam, aspect),
    };
    ViewState {
        origin: translation.as_dvec3(),
        view_rotation,
        forward: (rotation * Vec3::NEG_Z).normalize(),
        view_proj: cam.projection(aspect) * view,
        layout,
    }
}

/// The view of a valid camera; an invalid one is reported and gives no view.
/// Out of line: it runs once per frame, and keeps the light loops as they were.
#[inline(never)]
fn checked_view(
    entity: Entity,
    cam: &Camera,
    t: &GlobalTransform,
    settings: &LightingSettings,
    size: ViewportSize,
    previous: Option<ViewState>,
    errors: &mut LightingErrors,
) -> Option<ViewState> {
    let view = error::validate_camera(entity, cam, t).and_then(|()| {
        let view = camera_view(cam, t, settings, size, previous);
        let finite = view.view_proj.is_finite() && view.forward.is_finite() && view.origin.is_finite();
        finite.then_some(view).ok_or(error::LightingError::InvalidCamera {
            entity,
            field: "Camera.near",
            expected: "must keep the projection finite (too small for the far plane)",
            value: cam.near,
        })
    });
    view.map_err(|e| errors.report(e)).ok()
}

/// `p − origin`, rounded once to f32. The origin is the camera's f32
/// translation, so a single f32 subtraction gives exactly the correctly rounded
/// difference that f64 would.
#[inline]
pub(super) fn relative(p: Vec3, origin: DVec3) -> Vec3 {
    p - origin.as_vec3()
}

/// The exposure to shade with: `exposure` if it is finite and ≥ 0, else 1.0.
/// A bad value is logged when it first appears (`last_bad` holds its bits),
/// not every frame; the returned flag says whether this call logged.
pub(super) fn checked_exposure(exposure: f32, last_bad: &mut Option<u32>) -> (f32, bool) {
    if exposure.is_finite() && exposure >= 0.0 {
        *last_bad = None;
        return (exposure, false);
    }
    if *last_bad == Some(exposure.to_bits()) {
        return (1.0, false);
    }
    log::warn!("lantern: LightingSettings::exposure {exposure} is not a finite value >= 0; using 1.0");
    *last_bad = Some(exposure.to_bits());
    (1.0, true)
}

#[cfg(test)]
mod tests {
    use super::checked_exposure;

    #[test]
    fn a_bad_exposure_is_replaced_and_logged_once() {
        let mut last = None;
        assert_eq!(checked_exposure(2.0, &mut last), (2.0, false));
        assert_eq!(checked_exposure(f32::NAN, &mut last), (1.0, true), "first frame logs");
        for _ in 0..3 {
            assert_eq!(
                checked_exposure(f32::NAN, &mut last),
                (1.0, false),
                "later frames do not"
            );
        }
        assert_eq!(
            checked_exposure(-1.0, &mut last),
            (1.0, true),
            "a different bad value logs"
        );
        assert_eq!(checked_exposure(0.5, &mut last), (0.5, false));
        assert_eq!(
            checked_exposure(-1.0, &mut last),
            (1.0, true),
            "bad again after a good value logs"
        );
    }
}
