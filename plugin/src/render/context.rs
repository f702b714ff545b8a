//! The wgpu device: created once, shared by every renderer that asks.
//!
//! A game that owns its device (to share it with a UI or another renderer)
//! wraps it with [`GpuContext::from_parts`] and inserts it as a resource
//! before adding [`LanternPlugin`](crate::LanternPlugin); Lantern then
//! creates nothing of its own. Lantern's shaders read storage buffers in the
//! vertex and fragment stages (five bindings per stage), which wgpu's default
//! limits allow.

use super::RenderError;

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
            ..Default::default()
        }))
        .map_err(|e| RenderError::RequestDevice(e.to_string()))?;
        Ok(Self {
            device,
            queue,
            adapter_info: adapter.get_info(),
            instance,
            adapter,
        })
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
        }
    }

    /// One line describing the adapter, e.g. `llvmpipe (Vulkan, Cpu)`.
    pub fn describe(&self) -> String {
        let i = &self.adapter_info;
        format!("{} ({:?}, {:?})", i.name, i.backend, i.device_type)
    }
}
