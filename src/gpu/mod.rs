//! The wgpu device the GPU halves of each stage run on ([`GpuContext`]), its errors, and
//! the Rust-to-WGSL generation both GPU stages use. The GPU stages themselves live beside
//! their CPU twins: `skin::GpuSkinner` and `raster::GpuRenderer`.

mod context;
mod error;
pub(crate) mod wgsl;

#[doc(hidden)]
pub use context::gpu_required;
pub use context::{enumerate_adapters, AdapterSummary, GpuContext};
pub use error::GpuError;
