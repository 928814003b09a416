//! The pipeline's error type.

use crate::anim::AnimError;
#[cfg(feature = "gpu")]
use crate::gpu::GpuError;
use crate::raster::RenderError;
use crate::skin::SkinError;

/// Errors of a pipeline step, each naming the step and the time.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// Evaluating the clips failed.
    #[error("evaluating the pose at t = {time}")]
    Evaluate {
        /// The frame's time.
        time: f32,
        /// The cause.
        #[source]
        source: AnimError,
    },
    /// Skinning on the CPU failed.
    #[error("skinning at t = {time}")]
    Skin {
        /// The frame's time.
        time: f32,
        /// The cause.
        #[source]
        source: SkinError,
    },
    /// Rendering on the CPU failed (bad settings or items).
    #[error("rendering t = {time}")]
    Render {
        /// The frame's time.
        time: f32,
        /// The cause.
        #[source]
        source: RenderError,
    },
    /// A glTF camera could not be placed.
    #[error("camera {camera}")]
    Camera {
        /// The camera index.
        camera: usize,
        /// The cause.
        #[source]
        source: RenderError,
    },
    /// The camera cannot frame the bounds (or the view is unusable).
    #[error(transparent)]
    View(RenderError),
    /// A glTF camera index out of range, or a camera no node of the default scene uses.
    #[error("camera {camera}: {reason}")]
    NoCamera {
        /// The camera index.
        camera: usize,
        /// Why.
        reason: String,
    },
    /// There is nothing to frame: no posed vertex at any time.
    #[error("the default scene has no mesh to render")]
    NothingToFrame,
    /// GPU skinning failed.
    #[cfg(feature = "gpu")]
    #[error("GPU skinning at t = {time}")]
    GpuSkin {
        /// The frame's time.
        time: f32,
        /// The cause.
        #[source]
        source: GpuError,
    },
    /// GPU rendering failed.
    #[cfg(feature = "gpu")]
    #[error("GPU rendering t = {time}")]
    GpuRender {
        /// The frame's time.
        time: f32,
        /// The cause.
        #[source]
        source: GpuError,
    },
}

impl PipelineError {
    /// Whether the GPU failed (a caller may go on on the CPU).
    #[must_use]
    pub fn is_gpu(&self) -> bool {
        #[cfg(feature = "gpu")]
        if matches!(self, Self::GpuSkin { .. } | Self::GpuRender { .. }) {
            return true;
        }
        false
    }
}

/// Errors of [`FramePipeline::render_sequence`](super::FramePipeline::render_sequence),
/// naming the frame.
#[derive(Debug, thiserror::Error)]
pub enum SequenceError<E> {
    /// Rendering frame `frame` failed.
    #[error("frame {frame}")]
    Render {
        /// The frame's index in the sequence.
        frame: usize,
        /// The cause.
        #[source]
        source: PipelineError,
    },
    /// The caller's `done` failed on frame `frame`.
    #[error("frame {frame}: {error}")]
    Output {
        /// The frame's index in the sequence.
        frame: usize,
        /// The caller's error.
        error: E,
    },
}
