//! The wgpu device: created once, shared by every renderer that asks.
//!
//! A game that owns its device (to share it with a UI or another renderer)
//! wraps it with [`GpuContext::from_parts`] and inserts it as a resource
//! before adding [`LanternPlugin`](crate::LanternPlugin); Lantern then
//! creates nothing of its own. Lantern's shaders read storage buffers in the
//! vertex and fragment stages (five bindings per stage), which wgpu's default
//! limits allow.
//!
//! # Device loss
//! A lost device (driver reset, unplugged GPU, `wgpu::Device::destroy`)
//! turns every later frame into [`RenderError::DeviceLost`]: nothing is
//! drawn or read back, no wgpu call panics, and a windowed app exits with
//! that error. Lantern learns of the loss through wgpu's device-lost
//! callback, which it installs on the devices it creates. wgpu keeps one
//! callback per device, so [`GpuContext::from_parts`] leaves the game's
//! device alone: call [`GpuContext::report_device_lost`] from the game's own
//! callback, or [`GpuContext::watch_device_lost`] to let Lantern install one.

use super::RenderError;
use std::sync::{Arc, OnceLock};

/// Why and how the device was lost, once it has been.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct DeviceLoss {
    /// wgpu's reason (`Destroyed` after `Device::destroy`).
    pub reason: wgpu::DeviceLostReason,
    /// The driver's message (may be empty).
    pub message: String,
}

/// A wgpu device and queue, with what the adapter said about itself.
/// Cheap to clone (wgpu handles are reference-counted).
#[derive(bevy_ecs::resource::Resource, Clone, Debug)]
pub struct GpuContext {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// Adapter name, backend and device type (on lavapipe: "llvmpipe", Vulkan, Cpu).
    pub adapter_info: wgpu::AdapterInfo,
    /// The instance it came from (needed to create window surfaces).
    pub instance: wgpu::Instance,
    /// The adapter.
    pub adapter: wgpu::Adapter,
    /// Set once the device is lost; shared by every clone.
    lost: Arc<OnceLock<DeviceLoss>>,
}

impl GpuContext {
    /// Finds an adapter (any backend wgpu was built with, honouring
    /// `WGPU_BACKEND` and friends) and opens a device with its full limits.
    pub fn new_headless() -> Result<Self, RenderError> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        Self::from_instance(instance, None)
    }

    /// Opens a device on `instance`, compatible with `surface` when given.
    pub fn from_instance(instance: wgpu::Instance, surface: Option<&wgpu::Surface<'_>>) -> Result<Self, RenderError> {
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            compatible_surface: surface,
            ..Default::default()
        }))
        .map_err(|e| RenderError::NoAdapter(e.to_string()))?;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("lantern"),
            required_limits: adapter.limits(),
            // Pass timestamps when offered, for `Renderer::set_gpu_timing`.
            required_features: adapter.features() & wgpu::Features::TIMESTAMP_QUERY,
            ..Default::default()
        }))
        .map_err(|e| RenderError::RequestDevice(e.to_string()))?;
        let ctx = Self::from_parts(instance, adapter, device, queue);
        ctx.watch_device_lost();
        Ok(ctx)
    }

    /// Wraps a device the caller already owns. The handles are shared, not
    /// copied: work Lantern submits goes to the caller's queue, in order with
    /// the caller's own submissions.
    pub fn from_parts(
        instance: wgpu::Instance,
        adapter: wgpu::Adapter,
        device: wgpu::Device,
        queue: wgpu::Queue,
    ) -> Self {
        Self {
            device,
            queue,
            adapter_info: adapter.get_info(),
            instance,
            adapter,
            lost: Arc::default(),
        }
    }

    /// Installs Lantern's device-lost callback on the device (replacing any
    /// other: wgpu keeps one). Done for every device Lantern creates.
    pub fn watch_device_lost(&self) {
        let lost = self.lost.clone();
        self.device.set_device_lost_callback(move |reason, message| {
            let _ = lost.set(DeviceLoss { reason, message });
        });
    }

    /// Tells Lantern the device was lost, from a device-lost callback the
    /// game installed itself. Later calls are ignored.
    pub fn report_device_lost(&self, reason: wgpu::DeviceLostReason, message: impl Into<String>) {
        let _ = self.lost.set(DeviceLoss {
            reason,
            message: message.into(),
        });
    }

    /// How the device was lost, if it was. Polls the device first (without
    /// waiting), which is when wgpu runs the device-lost callback.
    pub fn device_loss(&self) -> Option<DeviceLoss> {
        if self.lost.get().is_none() {
            let _ = self.device.poll(wgpu::PollType::Poll);
        }
        self.lost.get().cloned()
    }

    /// `Err(RenderError::DeviceLost)` once the device is lost.
    pub fn check_device(&self) -> Result<(), RenderError> {
        match self.device_loss() {
            Some(loss) => Err(RenderError::DeviceLost {
                reason: format!("{:?}", loss.reason),
                message: loss.message,
            }),
            None => Ok(()),
        }
    }

    /// One line describing the adapter, e.g. `llvmpipe (Vulkan, Cpu)`.
    pub fn describe(&self) -> String {
        let i = &self.adapter_info;
        format!("{} ({:?}, {:?})", i.name, i.backend, i.device_type)
    }
}
