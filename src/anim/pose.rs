//! World poses and skin palettes.

use glam::{Mat3, Mat4};

use crate::math::DualQuat;

/// One joint's skinning transform, `matrix = joint world × inverse bind`, also split for
/// dual-quaternion skinning as `matrix · x = rigid(scale_shear · x)`: `scale_shear` is the
/// non-rigid 3×3 part applied first (identity for rigid joints) and `rigid` the unit dual
/// quaternion of the remaining rotation and translation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PaletteEntry {
    /// The full skinning matrix (used by LBS).
    pub matrix: Mat4,
    /// The rigid part (used by DQS).
    pub rigid: DualQuat,
    /// The scale/shear part applied before `rigid` (two-phase DQS).
    pub scale_shear: Mat3,
}

/// Everything one evaluation of a rig at one time produces: local and world transforms of
/// every node, the morph weights of every mesh instance and the skin palette of every skin.
/// Buffers are reused from frame to frame by whoever owns the `FramePose`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FramePose {
    /// Local transform per node (rig order).
    pub locals: Vec<crate::anim::Trs>,
    /// World matrix per node (rig order).
    pub world: Vec<Mat4>,
    /// Morph weights per node: the node's mesh instance weights, empty when the node has no
    /// mesh or its mesh no targets.
    pub morph_weights: Vec<Vec<f32>>,
    /// Skin palette per skin, one entry per joint of that skin.
    pub palettes: Vec<Vec<PaletteEntry>>,
}
