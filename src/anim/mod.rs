//! Animation: clip sampling, blending, world poses and skin palettes of a [`Rig`](crate::scene::Rig).
//!
//! ```text
//!  Rig ──▶ Evaluator::new (validates clips once, sizes buffers)
//!  PoseRequest ──▶ Evaluator::evaluate ──▶ &FramePose (locals, world, morph weights, palettes)
//! ```
//!
//! The stages are also public jobs for embedders who drive them separately:
//! [`SampleJob`], [`BlendJob`], [`TwoBoneIkJob`], [`AimIkJob`], [`WorldJob`] and
//! [`PaletteJob`], each a struct of borrowed inputs and caller-owned outputs with
//! `validate()` and `run()`.
//!
//! ```
//! use rigblend::anim::*;
//! use rigblend::scene::*;
//! # fn main() -> Result<(), AnimError> {
//! // One node whose rotation turns 90° about Y over one second.
//! let q = glam::Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
//! let rig = Rig {
//!     nodes: vec![Node {
//!         name: None, gltf_index: 0, parent: None, children: vec![], rest: Trs::IDENTITY,
//!         rest_matrix: None, mesh: None, skin: None, camera: None, weights: None,
//!         gpu_instances: vec![],
//!     }],
//!     clips: vec![Clip {
//!         name: Some("turn".into()),
//!         channels: vec![Channel {
//!             node: 0, property: Property::Rotation, interpolation: Interpolation::Linear,
//!             times: vec![0.0, 1.0], values: vec![0.0, 0.0, 0.0, 1.0, q.x, q.y, q.z, q.w],
//!             components: 4,
//!         }],
//!         start: 0.0,
//!         end: 1.0,
//!     }],
//!     ..Rig::default()
//! };
//! let mut evaluator = Evaluator::new(&rig);
//! let clips = [ClipWeight { clip: 0, weight: 1.0 }];
//! let frame = evaluator.evaluate(&rig, &PoseRequest::new(&clips, 0.5))?;
//! let half = glam::Quat::from_rotation_y(std::f32::consts::FRAC_PI_4);
//! assert!(frame.locals[0].rotation.angle_between(half) < 1e-5);
//! # Ok(())
//! # }
//! ```

mod blend;
mod error;
mod eval;
mod ik;
pub(crate) mod lanes;
mod pose;
mod root_motion;
mod sample;
#[cfg(test)]
pub(crate) mod test_rigs;

pub use blend::{BlendJob, BlendMode, CrossFade, Layer};
pub use error::AnimError;
pub use eval::{AdditiveReference, ClipLayer, ClipWeight, Evaluator, PoseRequest};
pub use ik::{AimIk, AimIkJob, IkSolve, TwoBoneIk, TwoBoneIkJob};
pub use pose::{FramePose, PaletteEntry, PaletteJob, WorldJob};
pub use root_motion::{
    parent_world, remove_root_motion, remove_root_motion_in, root_trajectory, yaw_of, PlanarMotion,
};
pub(crate) use sample::slerp;
pub use sample::{
    map_time, sample_channel, sample_rotation, sample_vec3, ClipBindings, InterpMode, KeyCursors,
    LocalPose, PlayMode, RigidTrack, SampleJob,
};
