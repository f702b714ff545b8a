//! The exact image: the f64 reference ([`lantern::reference`]) evaluated at
//! every covered pixel of a frame rendered with AOVs, at the position, normal
//! and albedo that pixel was shaded with, with every light and no cutoff; and
//! the error of a rendered frame against it.
//!
//! The comparison follows `lantern-tests`' `compare_with_lights` (the GPU
//! tests' helper): pixels on a specular terminator (`|N·L| < 1e-5` for a light
//! that reaches them), where the gate `spec = 0 if N·L ≤ 0` may flip between
//! f32 and f64, are held to the size of that jump instead and counted
//! apart. Besides the tests' figures it keeps each pixel's error (for the
//! hard-case error maps), FLIP ([`nv_flip`]) on the tone-clamped sRGB images,
//! and each light's summed contribution (for the budget oracle).
//!
//! Evaluating every light at every pixel is the slow part of a report, so it
//! runs on all cores, skips a ranged light exactly where its window is 0, and
//! [`ExactCache`] keeps the result for frames with identical AOVs.

use bevy_app::App;
use glam::DVec3;
use lantern::prelude::*;
use lantern::reference::{self, RefLight, RefLightKind, RefMaterial};
use lantern::{BaseColorTexture, DrawList, FrameImage, Textures};
use std::collections::HashMap;
use std::hash::{Hash, Hasher};
use std::sync::Arc;

/// Below this `|N·L|` a pixel is on the specular terminator of a light.
pub const TERMINATOR: f64 = 1e-5;

/// The reference at one covered pixel.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ExactPixel {
    /// The exact colour.
    pub color: DVec3,
    /// The largest change the specular gate can cause here (0 off the terminator).
    pub jump: f64,
}

/// The exact image of one frame's AOVs.
#[derive(Clone, Debug, Default)]
pub struct ExactImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Per pixel: `None` for background.
    pub pixels: Vec<Option<ExactPixel>>,
    /// Per light (in the order given): its contribution summed over every
    /// covered pixel and the three channels.
    pub light_sums: Vec<f64>,
}

/// Materials of the last frame's draws, by object id, with whether each is textured.
fn draw_materials(app: &App) -> Vec<(RefMaterial, bool)> {
    let world = app.world();
    let textures = world.get_resource::<Textures>();
    let draws = world.resource::<DrawList>();
    draws
        .entities
        .iter()
        .map(|&e| {
            let m = RefMaterial::from(world.get::<PhongMaterial>(e).expect("a drawable has a material"));
            let textured = world
                .get::<BaseColorTexture>(e)
                .is_some_and(|t| textures.is_some_and(|ts| ts.get(t.0).is_some()));
            (m, textured)
        })
        .collect()
}

/// A light's quick-reject sphere: outside it the window is exactly 0.
fn reach_sq(light: &RefLight) -> Option<(DVec3, f64)> {
    match light.kind {
        RefLightKind::Point {
            position,
            range: Some(r),
        }
        | RefLightKind::Spot {
            position,
            range: Some(r),
            ..
        } => Some((position, r * r)),
        _ => None,
    }
}

/// The exact image of `image` (rendered with AOVs) for camera-relative `lights`.
pub fn exact_image(app: &App, image: &FrameImage, lights: &[RefLight]) -> ExactImage {
    assert_eq!(image.position.len(), image.len(), "the exact image needs the AOVs");
    let materials = draw_materials(app);
    let ambient = app.world().resource::<AmbientLight>().color.as_dvec3();
    let reach: Vec<Option<(DVec3, f64)>> = lights.iter().map(reach_sq).collect();
    let n = image.len();
    let threads = std::thread::available_parallelism().map_or(1, |t| t.get()).min(16);
    let chunk = n.div_ceil(threads).max(1);
    let mut pixels = vec![None; n];
    let mut light_sums = vec![0.0; lights.len()];
    std::thread::scope(|s| {
        let handles: Vec<_> = pixels
            .chunks_mut(chunk)
            .enumerate()
            .map(|(t, out)| {
                let (materials, reach) = (&materials, &reach);
                s.spawn(move || {
                    let mut sums = vec![0.0; lights.len()];
                    for (k, slot) in out.iter_mut().enumerate() {
                        let i = t * chunk + k;
                        *slot = exact_pixel(image, i, materials, ambient, lights, reach, &mut sums);
                    }
                    sums
                })
            })
            .collect();
        for h in handles {
            for (total, part) in light_sums.iter_mut().zip(h.join().expect("reference thread")) {
                *total += part;
            }
        }
    });
    ExactImage {
        width: image.width,
        height: image.height,
        pixels,
        light_sums,
    }
}

fn exact_pixel(
    image: &FrameImage,
    i: usize,
    materials: &[(RefMaterial, bool)],
    ambient: DVec3,
    lights: &[RefLight],
    reach: &[Option<(DVec3, f64)>],
    sums: &mut [f64],
) -> Option<ExactPixel> {
    let pos = image.position[i];
    if pos[3] < 0.5 {
        return None;
    }
    let (mut m, textured) = materials[pos[3] as usize - 1];
    if textured {
        let a = image.albedo[i];
        let albedo = DVec3::new(a[0] as f64, a[1] as f64, a[2] as f64);
        m.k_a *= albedo;
        m.k_d *= albedo;
    }
    let p = DVec3::new(pos[0] as f64, pos[1] as f64, pos[2] as f64);
    let nv = image.normal[i];
    let n = DVec3::new(nv[0] as f64, nv[1] as f64, nv[2] as f64).normalize();
    let v = reference::view_vector(p, DVec3::ZERO, n);
    let mut color = m.k_a * ambient;
    let mut jump = 0.0;
    for (j, light) in lights.iter().enumerate() {
        if let Some((c, r2)) = reach[j]
            && (c - p).length_squared() >= r2
        {
            continue;
        }
        let (l, factor) = reference::incidence(light, p, n);
        if factor == 0.0 {
            continue;
        }
        if n.dot(l).abs() < TERMINATOR {
            jump += factor * (m.k_s * light.specular).max_element();
        }
        let c = reference::light_contribution(light, p, n, v, &m);
        sums[j] += c.x + c.y + c.z;
        color += c;
    }
    Some(ExactPixel { color, jump })
}

/// A hash of a frame's AOVs (position, normal, albedo), bit for bit.
pub fn aov_hash(image: &FrameImage) -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    (image.width, image.height).hash(&mut h);
    for plane in [&image.position, &image.normal, &image.albedo] {
        for px in plane.iter() {
            for v in px {
                v.to_bits().hash(&mut h);
            }
        }
    }
    h.finish()
}

/// Exact images by AOV hash, for one fixed set of lights: frames whose AOVs
/// are bit-identical (the same geometry and pose, any grid, budget or
/// `E_min`) share one evaluation.
#[derive(Default)]
pub struct ExactCache {
    images: HashMap<u64, Arc<ExactImage>>,
}

impl ExactCache {
    /// The exact image of `image` for `lights`, computed on first use.
    pub fn get(&mut self, app: &App, image: &FrameImage, lights: &[RefLight]) -> Arc<ExactImage> {
        self.images
            .entry(aov_hash(image))
            .or_insert_with(|| Arc::new(exact_image(app, image, lights)))
            .clone()
    }
}

/// A frame's error against its exact image.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Errors {
    /// Covered pixels compared (terminator pixels excluded).
    pub pixels: usize,
    /// Largest absolute error over every channel.
    pub max_abs: f64,
    /// Largest `|err| / max(1, |ref|)`.
    pub max_rel: f64,
    /// Mean absolute error over every channel.
    pub mean_abs: f64,
    /// Root mean square error over every channel.
    pub rmse: f64,
    /// PSNR with peak 1.0 (infinite when the RMSE is 0).
    pub psnr: f64,
    /// Mean FLIP over covered pixels (tone-clamped sRGB images).
    pub flip_mean: f64,
    /// 99th percentile of FLIP over covered pixels.
    pub flip_p99: f64,
    /// Covered pixels with a NaN or ±Inf channel (must be 0).
    pub non_finite: usize,
    /// Pixels on a specular terminator, held to the jump bound instead.
    pub terminator_pixels: usize,
    /// Terminator pixels whose error exceeds the jump bound (must be 0).
    pub terminator_violations: usize,
    /// Largest terminator pixel error as a fraction of its bound (≤ 1 when none is violated).
    pub terminator_worst: f64,
    /// Largest reference value seen.
    pub max_ref: f64,
}

/// One pixel's error against the exact image, for error maps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PixelError {
    /// `|err| / max(1, |ref|)`, worst channel.
    Relative(f64),
    /// On a specular terminator: `|err| / (jump + 1e-3 · max(1, |ref|))`,
    /// worst channel (over 1 only where that bound is broken).
    Terminator(f64),
    /// A NaN or ±Inf channel.
    NonFinite,
}

/// Each pixel's [`PixelError`] against `exact`; `None` for background.
pub fn pixel_errors(image: &FrameImage, exact: &ExactImage) -> Vec<Option<PixelError>> {
    (0..image.len())
        .map(|i| {
            let e = exact.pixels[i]?;
            let c = image.color[i];
            if !c.iter().all(|v| v.is_finite()) {
                return Some(PixelError::NonFinite);
            }
            let worst =
                |bound: &dyn Fn(f64) -> f64| channels(c, e).map(|(err, want)| err / bound(want)).fold(0.0, f64::max);
            Some(if e.jump > 0.0 {
                PixelError::Terminator(worst(&|want| e.jump + 1e-3 * want.abs().max(1.0)))
            } else {
                PixelError::Relative(worst(&|want| want.abs().max(1.0)))
            })
        })
        .collect()
}

/// `(|rendered − exact|, exact)` for the three colour channels of a pixel.
fn channels(c: [f32; 4], e: ExactPixel) -> impl Iterator<Item = (f64, f64)> {
    (0..3).map(move |k| ((c[k] as f64 - e.color[k]).abs(), e.color[k]))
}

/// The error of `image` against `exact`, FLIP included.
pub fn errors(image: &FrameImage, exact: &ExactImage) -> Errors {
    let mut r = Errors::default();
    let (mut sq, mut sum) = (0.0, 0.0);
    for i in 0..image.len() {
        let Some(e) = exact.pixels[i] else { continue };
        let c = image.color[i];
        if !c.iter().all(|v| v.is_finite()) {
            r.non_finite += 1;
            continue;
        }
        if e.jump > 0.0 {
            r.terminator_pixels += 1;
            let worst = channels(c, e)
                .map(|(err, want)| err / (e.jump + 1e-3 * want.abs().max(1.0)))
                .fold(0.0, f64::max);
            r.terminator_worst = r.terminator_worst.max(worst);
            r.terminator_violations += (worst > 1.0) as usize;
            continue;
        }
        for (err, want) in channels(c, e) {
            r.max_abs = r.max_abs.max(err);
            r.max_rel = r.max_rel.max(err / want.abs().max(1.0));
            r.max_ref = r.max_ref.max(want.abs());
            sq += err * err;
            sum += err;
        }
        r.pixels += 1;
    }
    r.mean_abs = sum / (3 * r.pixels.max(1)) as f64;
    r.rmse = (sq / (3 * r.pixels.max(1)) as f64).sqrt();
    r.psnr = if r.rmse > 0.0 {
        -20.0 * r.rmse.log10()
    } else {
        f64::INFINITY
    };
    (r.flip_mean, r.flip_p99) = flip(image, exact);
    r
}

/// Tone clamp to [0, 1] and sRGB-encode to 8 bits (non-finite becomes 0).
fn ldr(v: f64) -> u8 {
    let v = if v.is_finite() { v.clamp(0.0, 1.0) } else { 0.0 };
    (lantern::render::srgb_encode(v as f32) * 255.0).round() as u8
}

/// Mean and 99th percentile of FLIP over the covered pixels. FLIP itself is
/// computed on the whole images (its filters need the neighbourhood).
pub fn flip(image: &FrameImage, exact: &ExactImage) -> (f64, f64) {
    let (w, h) = (image.width, image.height);
    let mut test = Vec::with_capacity(image.len() * 3);
    let mut want = Vec::with_capacity(image.len() * 3);
    for i in 0..image.len() {
        let c = image.color[i];
        let e = exact.pixels[i].map_or(DVec3::ZERO, |p| p.color);
        for k in 0..3 {
            test.push(ldr(if exact.pixels[i].is_some() { c[k] as f64 } else { 0.0 }));
            want.push(ldr(e[k]));
        }
    }
    let map = nv_flip::flip(
        nv_flip::FlipImageRgb8::with_data(w, h, &want),
        nv_flip::FlipImageRgb8::with_data(w, h, &test),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    )
    .to_vec();
    let mut covered: Vec<f32> = map
        .iter()
        .zip(&exact.pixels)
        .filter(|(_, p)| p.is_some())
        .map(|(v, _)| *v)
        .collect();
    if covered.is_empty() {
        return (0.0, 0.0);
    }
    let mean = covered.iter().map(|&v| v as f64).sum::<f64>() / covered.len() as f64;
    covered.sort_by(f32::total_cmp);
    let p99 = covered[((covered.len() - 1) as f64 * 0.99).round() as usize] as f64;
    (mean, p99)
}

/// Every valid light of the world, camera-relative, rounded to f32 as the
/// GPU receives them, with its entity (directional, point, spot order).
pub fn world_lights(app: &mut App) -> Vec<(bevy_ecs::entity::Entity, RefLight)> {
    lantern_tests::reference_lights_by_entity(app).0
}
