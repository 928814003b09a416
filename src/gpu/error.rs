//! The GPU area's error type.

/// Errors of the GPU path.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No suitable adapter was found.
    #[error("no GPU adapter: {reason}")]
    NoAdapter {
        /// Why: what was asked for and what was found.
        reason: String,
    },
    /// The adapter lacks a feature rigblend needs.
    #[error("GPU adapter {adapter:?} lacks the {feature} feature")]
    MissingFeature {
        /// Adapter name.
        adapter: String,
        /// The missing feature.
        feature: &'static str,
    },
    /// `request_device` failed.
    #[error("could not open the GPU device {adapter:?}: {message}")]
    RequestDevice {
        /// Adapter name.
        adapter: String,
        /// wgpu's message.
        message: String,
    },
    /// The device was lost (driver reset, removal, or destroyed).
    #[error("the GPU device was lost: {message}")]
    DeviceLost {
        /// wgpu's message.
        message: String,
    },
    /// A buffer or dispatch would exceed the device's limits.
    #[error("{what} needs {requested} but the GPU device allows at most {limit}")]
    OverLimit {
        /// What was being created.
        what: String,
        /// The requested size or count.
        requested: u64,
        /// The device's limit.
        limit: u64,
    },
    /// wgpu reported a validation or out-of-memory error.
    #[error("GPU error during {during}: {message}")]
    Wgpu {
        /// The operation that was running.
        during: String,
        /// wgpu's message.
        message: String,
    },
    /// The frame input is invalid (the rules of the CPU renderer).
    #[error(transparent)]
    Input(#[from] crate::raster::RenderError),
    /// The rig or frame handed to a GPU job is inconsistent (the CPU skinning rules).
    #[error(transparent)]
    Skin(#[from] crate::skin::SkinError),
    /// Mapping a buffer for readback failed.
    #[error("GPU readback of {what} failed: {message}")]
    Readback {
        /// The buffer being read.
        what: String,
        /// The reason.
        message: String,
    },
}
