//! Errors of baking.

use crate::anim::AnimError;

/// What can go wrong when baking a request or writing the baked clip.
#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    /// Evaluating the request failed.
    #[error(transparent)]
    Anim(#[from] AnimError),
    /// The frame times are empty, not finite, or not strictly increasing.
    #[error("{count} frame times: need at least one, finite and strictly increasing")]
    Times {
        /// How many times were given.
        count: usize,
    },
    /// The source bytes are not a GLB or glTF JSON document rigblend can copy.
    #[error("source document: {reason}")]
    Source {
        /// What is wrong.
        reason: String,
    },
    /// A baked track targets a node whose `matrix` has shear, which glTF cannot animate
    /// (animated nodes need translation, rotation and scale).
    #[error("node {node} (glTF index) has a sheared matrix and cannot be animated")]
    MatrixNode {
        /// The node's glTF index.
        node: usize,
    },
    /// No node moves and no property differs from the rest pose: there is nothing to
    /// write (glTF animations need at least one channel).
    #[error("nothing to bake: every node stays at its rest pose")]
    NothingMoves,
    /// The output would exceed what a GLB header can describe.
    #[error("the output would be {bytes} bytes, over the 4 GiB a GLB can hold")]
    TooLarge {
        /// Its size.
        bytes: usize,
    },
}
