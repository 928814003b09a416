//! Animation: the rig data model, clip sampling, blending, world poses and skin palettes.

pub mod pose;
pub mod rig;

pub use pose::{FramePose, PaletteEntry};
pub use rig::*;
