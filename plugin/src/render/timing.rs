//! GPU pass times from timestamp queries ([`Renderer::set_gpu_timing`]), for
//! benchmarks: the depth pre-pass, the tile-list compute pass and the shading
//! pass of the last frame, as the device's timestamps measured them.

use super::{RenderError, Renderer};
use std::time::Duration;

/// Begin and end of each timed pass: pre-pass, tile lists, shading.
const QUERIES: u32 = 6;

/// One frame's GPU pass times (zero for a pass the frame did not run).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GpuTimings {
    /// The depth pre-pass (depth-aware tile lists only).
    pub prepass: Duration,
    /// The tile-list compute pass.
    pub tile_lists: Duration,
    /// The shading pass into the HDR target.
    pub shading: Duration,
}

impl GpuTimings {
    /// All three.
    pub fn total(&self) -> Duration {
        self.prepass + self.tile_lists + self.shading
    }
}

pub(super) struct Timer {
    pub(super) set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
    /// Which passes wrote their timestamps in the last frame.
    pub(super) ran: [bool; 3],
}

/// Which timed pass.
#[derive(Clone, Copy)]
pub(super) enum TimedPass {
    Prepass = 0,
    TileLists = 1,
    Shading = 2,
}

impl Renderer {
    /// Turns GPU pass timing on or off; returns whether it is on (the device
    /// must offer `TIMESTAMP_QUERY`, which [`GpuContext`](super::GpuContext)
    /// asks for when the adapter has it). Read with [`Renderer::read_gpu_timings`].
    pub fn set_gpu_timing(&mut self, on: bool) -> bool {
        let device = &self.ctx.device;
        if !on || !device.features().contains(wgpu::Features::TIMESTAMP_QUERY) {
            self.timer = None;
            return false;
        }
        if self.timer.is_none() {
            let buffer = |label, usage| {
                device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size: QUERIES as u64 * 8,
                    usage,
                    mapped_at_creation: false,
                })
            };
            self.timer = Some(Timer {
                set: device.create_query_set(&wgpu::QuerySetDescriptor {
                    label: Some("lantern pass times"),
                    ty: wgpu::QueryType::Timestamp,
                    count: QUERIES,
                }),
                resolve: buffer(
                    "lantern pass times",
                    wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                ),
                readback: buffer(
                    "lantern pass times readback",
                    wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
                ),
                ran: [false; 3],
            });
        }
        true
    }

    /// The timestamp writes of a render pass when timing is on.
    pub(super) fn render_timestamps(&self, pass: TimedPass) -> Option<wgpu::RenderPassTimestampWrites<'_>> {
        self.timer.as_ref().map(|t| wgpu::RenderPassTimestampWrites {
            query_set: &t.set,
            beginning_of_pass_write_index: Some(pass as u32 * 2),
            end_of_pass_write_index: Some(pass as u32 * 2 + 1),
        })
    }

    /// The timestamp writes of a compute pass when timing is on.
    pub(super) fn compute_timestamps(&self, pass: TimedPass) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
        self.timer.as_ref().map(|t| wgpu::ComputePassTimestampWrites {
            query_set: &t.set,
            beginning_of_pass_write_index: Some(pass as u32 * 2),
            end_of_pass_write_index: Some(pass as u32 * 2 + 1),
        })
    }

    /// Marks which passes this frame runs (timed when timing is on).
    pub(super) fn mark_timed_passes(&mut self, tile_lists: bool) {
        if let Some(t) = &mut self.timer {
            t.ran = [tile_lists, tile_lists, true];
        }
    }

    /// Records the resolve of this frame's timestamps.
    pub(super) fn resolve_timestamps(&self, encoder: &mut wgpu::CommandEncoder) {
        if let Some(t) = &self.timer {
            encoder.resolve_query_set(&t.set, 0..QUERIES, &t.resolve, 0);
            encoder.copy_buffer_to_buffer(&t.resolve, 0, &t.readback, 0, QUERIES as u64 * 8);
        }
    }

    /// The pass times of the last frame drawn (waits for the GPU). `None`
    /// while timing is off.
    pub fn read_gpu_timings(&mut self) -> Result<Option<GpuTimings>, RenderError> {
        self.ctx.check_device()?;
        let period = self.ctx.queue.get_timestamp_period() as f64;
        let Some(t) = self.timer.as_mut() else { return Ok(None) };
        t.readback.map_async(wgpu::MapMode::Read, .., |_| {});
        self.ctx
            .device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| RenderError::Readback(e.to_string()))?;
        let ticks: Vec<u64> = {
            let view = t
                .readback
                .get_mapped_range(..)
                .map_err(|e| RenderError::Readback(format!("{e:?}")))?;
            bytemuck::cast_slice::<u8, u64>(&view).to_vec()
        };
        t.readback.unmap();
        let span = |pass: usize| {
            if !t.ran[pass] {
                return Duration::ZERO;
            }
            let ticks = ticks[pass * 2 + 1].saturating_sub(ticks[pass * 2]);
            Duration::from_nanos((ticks as f64 * period) as u64)
        };
        let timings = GpuTimings {
            prepass: span(0),
            tile_lists: span(1),
            shading: span(2),
        };
        Ok(Some(timings))
    }
}
