//! The HUD: the light meter, the lantern's fuel, the dark timer, the time,
//! the state, and frame time and light counts, as a list of coloured
//! rectangles ([`Quad`]s) with text from the bitmap font in [`crate::font`].
//!
//! The same list is drawn two ways: by [`composite`] on the CPU into the
//! headless PNGs, and by [`crate::hud_gpu`] with wgpu over Lantern's frame in
//! the window. Colours are sRGB-encoded with straight alpha.

use crate::font;
use crate::game::*;
use crate::level::SAFE_LEVEL;
use bevy_ecs::prelude::*;
use lantern::LightingStats;

/// A filled rectangle in pixels from the top-left corner.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quad {
    /// Left edge.
    pub x: f32,
    /// Top edge.
    pub y: f32,
    /// Width.
    pub w: f32,
    /// Height.
    pub h: f32,
    /// sRGB colour and straight alpha.
    pub color: [f32; 4],
}

/// What the HUD shows.
#[derive(Clone, Debug, PartialEq)]
pub struct HudInfo {
    /// Level name.
    pub level: String,
    /// Light level at the player.
    pub light: f32,
    /// The safe level.
    pub safe: f32,
    /// Fuel left and the full tank.
    pub fuel: (f32, f32),
    /// Dark time and the grace.
    pub dark: (f32, f32),
    /// Game time.
    pub time: f32,
    /// The state.
    pub outcome: Outcome,
    /// Last frame's wall time, if measured.
    pub frame_ms: Option<f32>,
    /// Lights kept, visible and seen this frame.
    pub lights: (usize, usize, usize),
    /// Who plays.
    pub controller: Controller,
}

impl HudInfo {
    /// Reads the HUD's values from the world.
    pub fn gather(world: &World, frame_ms: Option<f32>) -> Self {
        let state = world.get_resource::<GameState>().copied();
        let level = world.get_resource::<CurrentLevel>();
        let stats = world.get_resource::<LightingStats>().copied().unwrap_or_default();
        let params = level.map(|l| l.0.params);
        Self {
            level: level.map_or_else(String::new, |l| l.0.name.clone()),
            light: state.map_or(0.0, |s| s.light_level),
            safe: SAFE_LEVEL,
            fuel: (state.map_or(0.0, |s| s.fuel), params.map_or(1.0, |p| p.fuel_max)),
            dark: (state.map_or(0.0, |s| s.dark_time), params.map_or(1.0, |p| p.dark_grace)),
            time: world.get_resource::<GameClock>().map_or(0.0, |c| c.time),
            outcome: state.map_or(Outcome::Playing, |s| s.outcome),
            frame_ms,
            lights: (stats.lights_kept, stats.lights_visible, stats.lights_seen),
            controller: world
                .get_resource::<GameConfig>()
                .map_or(Controller::Bot, |c| c.controller),
        }
    }
}

const PANEL: [f32; 4] = [0.0, 0.0, 0.0, 0.6];
const TEXT: [f32; 4] = [0.92, 0.9, 0.85, 1.0];
const DIM: [f32; 4] = [0.6, 0.6, 0.6, 1.0];
const TRACK: [f32; 4] = [0.18, 0.18, 0.2, 0.95];

fn text(out: &mut Vec<Quad>, x: f32, y: f32, scale: u32, s: &str, color: [f32; 4]) {
    for (rx, ry, w, h) in font::runs(s, scale) {
        rect(
            out,
            x.round() + rx as f32,
            y.round() + ry as f32,
            w as f32,
            h as f32,
            color,
        );
    }
}

/// Adds a rectangle snapped to whole pixels, so every rasterizer covers the same pixels.
fn rect(out: &mut Vec<Quad>, x: f32, y: f32, w: f32, h: f32, color: [f32; 4]) {
    let (x0, y0) = (x.round(), y.round());
    out.push(Quad {
        x: x0,
        y: y0,
        w: (x + w).round() - x0,
        h: (y + h).round() - y0,
        color,
    });
}

/// A labelled bar filled to `fraction`, with an optional tick.
#[allow(clippy::too_many_arguments)]
fn bar(out: &mut Vec<Quad>, u: f32, x: f32, y: f32, label: &str, fraction: f32, fill: [f32; 4], tick: Option<f32>) {
    text(out, x, y, u as u32, label, TEXT);
    let (bx, bw) = (x + 36.0 * u, 100.0 * u);
    rect(out, bx, y, bw, 7.0 * u, TRACK);
    rect(out, bx, y, bw * fraction.clamp(0.0, 1.0), 7.0 * u, fill);
    if let Some(t) = tick {
        rect(out, bx + bw * t - 0.5 * u, y - u, u, 9.0 * u, TEXT);
    }
}

/// The HUD for a `width × height` frame.
pub fn layout(info: &HudInfo, width: u32, height: u32) -> Vec<Quad> {
    let s = (height / 240).max(1);
    let u = s as f32;
    let mut q = Vec::new();
    rect(&mut q, 4.0 * u, 4.0 * u, 146.0 * u, 50.0 * u, PANEL);
    let lit = info.light >= info.safe;
    let meter = if lit {
        [1.0, 0.85, 0.3, 1.0]
    } else {
        [0.85, 0.22, 0.15, 1.0]
    };
    bar(
        &mut q,
        u,
        8.0 * u,
        8.0 * u,
        "LIGHT",
        info.light / (2.0 * info.safe),
        meter,
        Some(0.5),
    );
    let fuel = info.fuel.0 / info.fuel.1.max(1e-3);
    bar(&mut q, u, 8.0 * u, 19.0 * u, "FUEL", fuel, [1.0, 0.55, 0.15, 1.0], None);
    let dark = info.dark.0 / info.dark.1.max(1e-3);
    bar(&mut q, u, 8.0 * u, 30.0 * u, "DARK", dark, [0.55, 0.25, 0.8, 1.0], None);
    text(&mut q, 8.0 * u, 42.0 * u, s, &format!("TIME {:5.1} S", info.time), TEXT);

    let mut right = vec![format!("LIGHTS {}/{}/{}", info.lights.0, info.lights.1, info.lights.2)];
    if let Some(ms) = info.frame_ms {
        right.insert(0, format!("FRAME {ms:.1} MS"));
    }
    if info.controller == Controller::Bot {
        right.push("BOT PLAYING".into());
    }
    let w = right.iter().map(|l| font::text_width(l, s)).max().unwrap_or(0) as f32 + 8.0 * u;
    let x = width as f32 - w - 4.0 * u;
    rect(&mut q, x, 4.0 * u, w, (right.len() as f32 * 10.0 + 5.0) * u, PANEL);
    for (i, line) in right.iter().enumerate() {
        let color = if line.starts_with("BOT") { DIM } else { TEXT };
        text(&mut q, x + 4.0 * u, (8.0 + 10.0 * i as f32) * u, s, line, color);
    }
    let bottom = height as f32 - 12.0 * u;
    text(&mut q, 6.0 * u, bottom, s, &info.level, DIM);
    if info.controller == Controller::Keyboard {
        // The key hint at the bottom right, shortened when the frame is narrow.
        let room = width as f32 - font::text_width(&info.level, s) as f32 - 18.0 * u;
        let hint = ["WASD/ARROWS MOVE  R RESTART  ESC QUIT", "WASD MOVE R ESC"]
            .into_iter()
            .find(|h| font::text_width(h, s) as f32 <= room);
        if let Some(h) = hint {
            text(
                &mut q,
                width as f32 - font::text_width(h, s) as f32 - 6.0 * u,
                bottom,
                s,
                h,
                DIM,
            );
        }
    }

    let banner = match info.outcome {
        Outcome::Playing => None,
        Outcome::Won => Some(("YOU MADE IT OUT!".to_string(), [0.45, 1.0, 0.55, 1.0])),
        Outcome::Lost(_) => Some((info.outcome.describe().to_uppercase(), [1.0, 0.4, 0.3, 1.0])),
    };
    if let Some((line, color)) = banner {
        let fits = |scale: u32| font::text_width(&line, scale) as f32 + 16.0 * u <= width as f32;
        let big = if fits(s * 2) { s * 2 } else { s };
        let tw = font::text_width(&line, big) as f32;
        let (bx, by) = ((width as f32 - tw) * 0.5, height as f32 * 0.4);
        rect(&mut q, bx - 8.0 * u, by - 6.0 * u, tw + 16.0 * u, 26.0 * u, PANEL);
        text(&mut q, bx, by, big, &line, color);
    }
    q
}

fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// Blends `quads` onto an 8-bit sRGB image, in linear light with straight
/// alpha: what the GPU does on an sRGB target ([`crate::hud_gpu`]).
pub fn composite(img: &mut image::RgbImage, quads: &[Quad]) {
    let (w, h) = (img.width() as i64, img.height() as i64);
    for quad in quads {
        let x0 = (quad.x.round() as i64).clamp(0, w);
        let y0 = (quad.y.round() as i64).clamp(0, h);
        let x1 = ((quad.x + quad.w).round() as i64).clamp(0, w);
        let y1 = ((quad.y + quad.h).round() as i64).clamp(0, h);
        let a = quad.color[3].clamp(0.0, 1.0);
        let c = [0, 1, 2].map(|k| srgb_to_linear(quad.color[k].clamp(0.0, 1.0)));
        for y in y0..y1 {
            for x in x0..x1 {
                let px = img.get_pixel_mut(x as u32, y as u32);
                for k in 0..3 {
                    let under = srgb_to_linear(px.0[k] as f32 / 255.0);
                    let v = under * (1.0 - a) + c[k] * a;
                    px.0[k] = (lantern::render::srgb_encode(v) * 255.0).round() as u8;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info(outcome: Outcome) -> HudInfo {
        HudInfo {
            level: "test".into(),
            light: 0.2,
            safe: 0.12,
            fuel: (5.0, 10.0),
            dark: (0.0, 2.0),
            time: 3.5,
            outcome,
            frame_ms: Some(4.2),
            lights: (3, 4, 5),
            controller: Controller::Bot,
        }
    }

    #[test]
    fn quads_stay_on_screen_and_the_banner_appears_only_at_the_end() {
        for (w, h, controller) in [
            (320, 180, Controller::Bot),
            (1280, 720, Controller::Bot),
            (320, 180, Controller::Keyboard),
            (1280, 720, Controller::Keyboard),
        ] {
            let playing = layout(
                &HudInfo {
                    controller,
                    ..info(Outcome::Playing)
                },
                w,
                h,
            );
            let won = layout(
                &HudInfo {
                    controller,
                    ..info(Outcome::Won)
                },
                w,
                h,
            );
            assert!(won.len() > playing.len());
            for q in &won {
                assert!(
                    q.x >= 0.0 && q.y >= 0.0 && q.x + q.w <= w as f32 && q.y + q.h <= h as f32,
                    "{q:?}"
                );
            }
        }
    }

    #[test]
    fn composite_blends() {
        let mut img = image::RgbImage::from_pixel(4, 4, image::Rgb([0, 0, 0]));
        let q = Quad {
            x: 1.0,
            y: 1.0,
            w: 2.0,
            h: 1.0,
            color: [1.0, 0.0, 0.0, 0.5],
        };
        composite(&mut img, &[q]);
        // Half of linear red 1.0 over black is linear 0.5, sRGB 188.
        assert_eq!(img.get_pixel(1, 1).0, [188, 0, 0]);
        assert_eq!(img.get_pixel(2, 1).0, [188, 0, 0]);
        assert_eq!(img.get_pixel(0, 0).0, [0, 0, 0]);
        assert_eq!(img.get_pixel(1, 2).0, [0, 0, 0]);
    }
}
