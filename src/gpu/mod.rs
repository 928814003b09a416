//! The wgpu compute path: skinning, raster and shading as compute shaders.

pub mod context;
pub mod frame;
pub mod raster;
pub mod skin;

pub use context::{enumerate_adapters, gpu_required, AdapterSummary, GpuContext, GpuError};
pub use frame::skinned_draw_items;
pub use raster::{GpuDrawItem, GpuRenderer, GpuVertices, VisibilityPath};
pub use skin::{GpuSkinner, SkinnedVertex};
