//! The wgpu device rigblend's compute passes run on.
//!
//! [`GpuContext::new_blocking`] asks for a Vulkan adapter (lavapipe, Mesa's software Vulkan,
//! counts) with `SHADER_INT64`, and enables `SHADER_INT64_ATOMIC_MIN_MAX` where the adapter
//! offers it (the raster then keeps its visibility buffer with one 64-bit `atomicMin`;
//! without it, a two-pass 32-bit path gives the same result). [`GpuContext::from_device`]
//! wraps a device and queue an embedding application already has.
//!
//! wgpu reports validation errors and device loss through callbacks; the context turns them
//! into [`GpuError`] values (instead of wgpu's default of panicking) that each GPU job checks
//! after its submission.

use std::sync::{Arc, Mutex};

use super::GpuError;

/// Summary of one adapter, for `rigblend gpu-info` and for messages.
#[derive(Clone, Debug)]
pub struct AdapterSummary {
    /// Adapter name, e.g. `llvmpipe (LLVM 15.0.6, 256 bits)`.
    pub name: String,
    /// Backend (Vulkan, GL, ...).
    pub backend: wgpu::Backend,
    /// Integrated, discrete, virtual, CPU.
    pub device_type: wgpu::DeviceType,
    /// Driver name and version.
    pub driver: String,
    /// The adapter offers `SHADER_INT64`.
    pub shader_int64: bool,
    /// The adapter offers `SHADER_INT64_ATOMIC_MIN_MAX`.
    pub int64_atomic_min_max: bool,
    /// Largest storage buffer binding in bytes.
    pub max_storage_buffer_binding_size: u64,
    /// Largest buffer in bytes.
    pub max_buffer_size: u64,
    /// Largest number of workgroups per dispatch dimension.
    pub max_compute_workgroups_per_dimension: u32,
}

impl AdapterSummary {
    fn of(adapter: &wgpu::Adapter) -> Self {
        let info = adapter.get_info();
        let features = adapter.features();
        let limits = adapter.limits();
        Self {
            name: info.name,
            backend: info.backend,
            device_type: info.device_type,
            driver: format!("{} {}", info.driver, info.driver_info)
                .trim()
                .to_string(),
            shader_int64: features.contains(wgpu::Features::SHADER_INT64),
            int64_atomic_min_max: features.contains(wgpu::Features::SHADER_INT64_ATOMIC_MIN_MAX),
            max_storage_buffer_binding_size: limits.max_storage_buffer_binding_size,
            max_buffer_size: limits.max_buffer_size,
            max_compute_workgroups_per_dimension: limits.max_compute_workgroups_per_dimension,
        }
    }
}

/// Errors and loss reported by wgpu's callbacks, kept until a job checks them.
#[derive(Default)]
struct Reported {
    error: Option<String>,
    lost: Option<String>,
}

/// A wgpu device and queue with the features rigblend uses.
pub struct GpuContext {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// What the adapter is.
    pub adapter: AdapterSummary,
    /// Features enabled on the device.
    pub features: wgpu::Features,
    /// Limits of the device.
    pub limits: wgpu::Limits,
    reported: Arc<Mutex<Reported>>,
}

/// `true` when `RIGBLEND_REQUIRE_GPU=1`: GPU tests then fail instead of skipping.
#[must_use]
pub fn gpu_required() -> bool {
    std::env::var("RIGBLEND_REQUIRE_GPU").is_ok_and(|v| v == "1")
}

fn instance() -> wgpu::Instance {
    // Vulkan only: the path is written for and tested on Vulkan (lavapipe and real GPUs).
    // WGPU_BACKEND still overrides for experiments.
    let mut desc = wgpu::InstanceDescriptor::new_without_display_handle();
    desc.backends = wgpu::Backends::VULKAN;
    wgpu::Instance::new(desc.with_env())
}

/// Every adapter the Vulkan instance sees.
#[must_use]
pub fn enumerate_adapters() -> Vec<AdapterSummary> {
    let instance = instance();
    pollster::block_on(instance.enumerate_adapters(wgpu::Backends::all()))
        .iter()
        .map(AdapterSummary::of)
        .collect()
}

impl GpuContext {
    /// Opens the best Vulkan adapter (high performance preferred; lavapipe otherwise).
    ///
    /// # Errors
    /// [`GpuError::NoAdapter`] without a Vulkan adapter, [`GpuError::MissingFeature`] without
    /// `SHADER_INT64`, [`GpuError::RequestDevice`] when the device cannot be opened.
    pub async fn new() -> Result<Self, GpuError> {
        let instance = instance();
        let adapter = instance
            .request_adapter(&wgpu::RequestAdapterOptions {
                power_preference: wgpu::PowerPreference::HighPerformance,
                ..Default::default()
            })
            .await
            .map_err(|e| GpuError::NoAdapter {
                reason: format!(
                    "{e} (rigblend needs Vulkan; on Debian `apt-get install mesa-vulkan-drivers` \
                     provides lavapipe)"
                ),
            })?;
        let summary = AdapterSummary::of(&adapter);
        if !summary.shader_int64 {
            return Err(GpuError::MissingFeature {
                adapter: summary.name,
                feature: "SHADER_INT64",
            });
        }
        let mut required = wgpu::Features::SHADER_INT64;
        if summary.int64_atomic_min_max {
            required |= wgpu::Features::SHADER_INT64_ATOMIC_MIN_MAX;
        }
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("rigblend"),
                required_features: required,
                required_limits: adapter.limits(),
                ..Default::default()
            })
            .await
            .map_err(|e| GpuError::RequestDevice {
                adapter: summary.name.clone(),
                message: e.to_string(),
            })?;
        Ok(Self::wrap(device, queue, summary))
    }

    /// [`GpuContext::new`], blocking on the futures.
    ///
    /// # Errors
    /// As [`GpuContext::new`].
    pub fn new_blocking() -> Result<Self, GpuError> {
        pollster::block_on(Self::new())
    }

    /// Wraps a caller's device and queue (for embedding in an application's renderer). The
    /// device must have `SHADER_INT64`; `SHADER_INT64_ATOMIC_MIN_MAX` is used when enabled.
    /// This installs rigblend's error and device-lost callbacks on the device.
    ///
    /// # Errors
    /// [`GpuError::MissingFeature`] when the device lacks `SHADER_INT64`.
    pub fn from_device(
        device: wgpu::Device,
        queue: wgpu::Queue,
        adapter: &wgpu::Adapter,
    ) -> Result<Self, GpuError> {
        let summary = AdapterSummary::of(adapter);
        if !device.features().contains(wgpu::Features::SHADER_INT64) {
            return Err(GpuError::MissingFeature {
                adapter: summary.name,
                feature: "SHADER_INT64",
            });
        }
        Ok(Self::wrap(device, queue, summary))
    }

    fn wrap(device: wgpu::Device, queue: wgpu::Queue, adapter: AdapterSummary) -> Self {
        let reported = Arc::new(Mutex::new(Reported::default()));
        let sink = Arc::clone(&reported);
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            if let Ok(mut r) = sink.lock() {
                r.error.get_or_insert_with(|| e.to_string());
            }
        }));
        let sink = Arc::clone(&reported);
        device.set_device_lost_callback(move |reason, message| {
            if let Ok(mut r) = sink.lock() {
                r.lost
                    .get_or_insert_with(|| format!("{reason:?}: {message}"));
            }
        });
        Self {
            features: device.features(),
            limits: device.limits(),
            device,
            queue,
            adapter,
            reported,
        }
    }

    /// `true` when the visibility buffer can use one 64-bit `atomicMin`.
    #[must_use]
    pub fn has_int64_atomics(&self) -> bool {
        self.features
            .contains(wgpu::Features::SHADER_INT64_ATOMIC_MIN_MAX)
    }

    /// Returns (and clears) the first error wgpu reported since the last check, or the device
    /// loss. Call after each submission.
    ///
    /// # Errors
    /// [`GpuError::DeviceLost`] or [`GpuError::Wgpu`] naming `during`.
    pub fn check(&self, during: &str) -> Result<(), GpuError> {
        let mut r = self.reported.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(message) = r.lost.clone() {
            return Err(GpuError::DeviceLost { message });
        }
        if let Some(message) = r.error.take() {
            return Err(GpuError::Wgpu {
                during: during.to_string(),
                message,
            });
        }
        Ok(())
    }

    /// Waits for all submitted work, then [`GpuContext::check`]s.
    ///
    /// # Errors
    /// As [`GpuContext::check`], or a poll failure reported as [`GpuError::DeviceLost`].
    pub fn wait(&self, during: &str) -> Result<(), GpuError> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| GpuError::DeviceLost {
                message: e.to_string(),
            })?;
        self.check(during)
    }

    /// Waits for the submission `index` (and no later one), then [`GpuContext::check`]s:
    /// a sequence waits for frame k while frame k + 1 is still running.
    ///
    /// # Errors
    /// As [`GpuContext::wait`].
    pub fn wait_for(&self, index: wgpu::SubmissionIndex, during: &str) -> Result<(), GpuError> {
        let polled = self.device.poll(wgpu::PollType::Wait {
            submission_index: Some(index),
            timeout: None,
        });
        // A submission wgpu refused (a validation error) has no index to wait for: the
        // error it reported says why, the failed poll only that it never ran.
        self.check(during)?;
        polled.map_err(|e| GpuError::DeviceLost {
            message: e.to_string(),
        })?;
        Ok(())
    }

    /// Checks a storage buffer of `bytes` against the device limits before creating it.
    ///
    /// # Errors
    /// [`GpuError::OverLimit`] naming `what`.
    pub fn check_storage_size(&self, what: &str, bytes: u64) -> Result<(), GpuError> {
        let limit = self
            .limits
            .max_storage_buffer_binding_size
            .min(self.limits.max_buffer_size);
        if bytes > limit {
            return Err(GpuError::OverLimit {
                what: what.to_string(),
                requested: bytes,
                limit,
            });
        }
        Ok(())
    }

    /// Workgroup count for `items` invocations at `size` per workgroup, checked against the
    /// per-dimension limit.
    ///
    /// # Errors
    /// [`GpuError::OverLimit`] naming `what`.
    pub fn workgroups(&self, what: &str, items: u32, size: u32) -> Result<u32, GpuError> {
        let groups = items.div_ceil(size);
        let limit = self.limits.max_compute_workgroups_per_dimension;
        if groups > limit {
            return Err(GpuError::OverLimit {
                what: what.to_string(),
                requested: u64::from(groups),
                limit: u64::from(limit),
            });
        }
        Ok(groups)
    }

    /// Copies `size` bytes of `buffer` (which needs `COPY_SRC`) to the CPU: through a
    /// `MAP_READ` staging buffer, one submission, waiting for completion.
    ///
    /// # Errors
    /// [`GpuError::Readback`] when mapping fails, or what [`GpuContext::wait`] reports.
    pub fn read_buffer(
        &self,
        what: &str,
        buffer: &wgpu::Buffer,
        size: u64,
    ) -> Result<Vec<u8>, GpuError> {
        let staging = self.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("rigblend readback staging"),
            size,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("rigblend readback"),
            });
        encoder.copy_buffer_to_buffer(buffer, 0, &staging, 0, size);
        self.queue.submit([encoder.finish()]);
        let (tx, rx) = std::sync::mpsc::channel();
        staging.slice(..).map_async(wgpu::MapMode::Read, move |r| {
            let _ = tx.send(r);
        });
        self.wait(what)?;
        match rx.recv() {
            Ok(Ok(())) => {}
            Ok(Err(e)) => {
                return Err(GpuError::Readback {
                    what: what.to_string(),
                    message: e.to_string(),
                })
            }
            Err(_) => {
                return Err(GpuError::Readback {
                    what: what.to_string(),
                    message: "the map callback never ran".to_string(),
                })
            }
        }
        let bytes = {
            let view = staging
                .slice(..)
                .get_mapped_range()
                .map_err(|e| GpuError::Readback {
                    what: what.to_string(),
                    message: e.to_string(),
                })?;
            view.to_vec()
        };
        staging.unmap();
        Ok(bytes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn context_opens_or_explains() {
        match GpuContext::new_blocking() {
            Ok(ctx) => {
                assert!(ctx.features.contains(wgpu::Features::SHADER_INT64));
                ctx.check("opening").expect("no error after opening");
                let buf = ctx.device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("test"),
                    size: 16,
                    usage: wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                ctx.queue.write_buffer(&buf, 0, &[7u8; 16]);
                let back = ctx.read_buffer("test buffer", &buf, 16).expect("readback");
                assert_eq!(back, vec![7u8; 16]);
            }
            Err(e) if !gpu_required() => eprintln!("skipping: {e}"),
            Err(e) => panic!("RIGBLEND_REQUIRE_GPU=1 but {e}"),
        }
    }
}
