//! Animation: the rig data model, clip sampling, blending, world poses and skin palettes.
//!
//! ```text
//!  Rig ──▶ Evaluator::new (validates clips once, sizes buffers)
//!  PoseRequest ──▶ Evaluator::evaluate ──▶ &FramePose (locals, world, morph weights, palettes)
//! ```
//!
//! The stages are also public jobs for embedders who drive them separately:
//! [`SampleJob`], [`BlendJob`], [`WorldJob`] and [`PaletteJob`], each a struct of borrowed
//! inputs and caller-owned outputs with `validate()` and `run()`.

pub mod blend;
pub mod error;
pub mod eval;
pub mod pose;
pub mod rig;
pub mod sample;
#[cfg(test)]
pub(crate) mod test_rigs;

pub use blend::{BlendJob, BlendMode, CrossFade, Layer};
pub use error::AnimError;
pub use eval::{ClipWeight, Evaluator, PoseRequest};
pub use pose::{FramePose, PaletteEntry, PaletteJob, WorldJob};
pub use rig::*;
pub use sample::{
    map_time, sample_channel, sample_rotation, sample_vec3, ClipBindings, InterpMode, LocalPose,
    PlayMode, RigidTrack, SampleJob,
};
