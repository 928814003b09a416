//! CPU skinning: morph targets, linear blend skinning (LBS) and two-phase dual-quaternion
//! skinning (DQS).
//!
//! ```text
//!  bind positions/normals ──morph──▶ p = p₀ + Σ wₖ Δpₖ, n = n₀ + Σ wₖ Δnₖ
//!                                     │
//!            ┌────────────────────────┴───────────────────────┐
//!   LBS: M = Σ wᵢ Mᵢ                              DQS: A = Σ wᵢ Sᵢ (scale/shear, linear)
//!        p' = M p                                      q = normalize(Σ wᵢ sᵢ qᵢ)
//!        n' = normalize(±cof(M₃ₓ₃) n)                  p' = q(A p), n' = normalize(q(±cof(A) n))
//! ```
//!
//! Rules shared by the CPU code here and the compute shader `shaders/skin.wgsl` (the two
//! follow the same formulas in the same order, so they agree to f32 rounding):
//!
//! - **Morph targets** are applied first, in target order, skipping zero weights; a target
//!   without normals contributes nothing to the normal.
//! - **Influences**: up to 8 slots ([`Influences::count`](crate::anim::Influences)); slots
//!   with weight exactly 0 are skipped (so their joint index is never read). The rest are
//!   renormalised by their sum. A vertex whose weights sum to 0 (or to a non-finite or
//!   negative value) is left at its morphed bind position, as if skinned by the identity
//!   (what three.js and Bevy effectively do for unweighted vertices).
//! - **Normals** are transformed by the inverse transpose of the blended 3×3, computed as
//!   the cofactor matrix times the sign of the determinant (the cofactor is `det · A⁻ᵀ`, so
//!   this is the inverse transpose up to a positive factor, stays finite for singular
//!   matrices, and keeps normals pointing outwards under mirroring). Output normals are
//!   normalised (a zero normal stays zero).
//! - **DQS pivot**: the signs `sᵢ = ±1` align each rigid dual quaternion with the one of the
//!   largest weight (the first such slot on ties), as [`crate::math::dlb`] does.
//! - **Two-phase DQS** (Kavan et al. 2008): the scale/shear parts `Sᵢ` of the palette are
//!   blended linearly and applied first, the rigid parts by DLB after. For rigid palettes
//!   (`Sᵢ = I`) this is plain DQS.
//! - **Unskinned meshes** move with their node's world matrix (normals by its inverse
//!   transpose, winding flipped when its determinant is negative); **skinned meshes** ignore
//!   their node's transform, as glTF requires.

mod job;
mod poser;

pub(crate) use job::validate_influences;
pub use job::{Deform, SkinJob};
pub(crate) use poser::{default_morph_weights, for_each_scene_primitive, instance_morph_weights};
pub use poser::{PosedPrimitive, ScenePoser};

/// How joint transforms are blended per vertex.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum SkinningMethod {
    /// Two-phase dual-quaternion skinning: scale/shear linearly, then the rigid parts by DLB.
    #[default]
    Dqs,
    /// Linear blend skinning: the weighted sum of the palette matrices.
    Lbs,
}

/// Which per-vertex attribute a length error is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Attribute {
    /// Positions.
    Positions,
    /// Normals.
    Normals,
    /// Joint indices of the influences.
    Joints,
    /// Weights of the influences.
    Weights,
}

impl std::fmt::Display for Attribute {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Positions => "positions",
            Self::Normals => "normals",
            Self::Joints => "joints",
            Self::Weights => "weights",
        })
    }
}

/// Errors of the skinning jobs and the scene poser.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum SkinError {
    /// An input or output array does not have one entry per vertex.
    #[error("{what} {attribute}: {actual} entries for {expected} vertices")]
    LengthMismatch {
        /// `"input"` or `"output"`: which side the array is on.
        what: &'static str,
        /// The attribute.
        attribute: Attribute,
        /// The vertex count.
        expected: usize,
        /// The array's length.
        actual: usize,
    },
    /// A morph target's deltas do not have one entry per vertex.
    #[error("morph target {target} {attribute}: {actual} deltas for {expected} vertices")]
    MorphTargetLength {
        /// Target index.
        target: usize,
        /// Positions or normals.
        attribute: Attribute,
        /// The vertex count.
        expected: usize,
        /// The number of deltas.
        actual: usize,
    },
    /// The number of morph weights differs from the number of targets.
    #[error("{actual} morph weights for {expected} morph targets")]
    MorphWeightCount {
        /// Number of targets.
        expected: usize,
        /// Number of weights given.
        actual: usize,
    },
    /// Output normals were requested but the input has none (or the reverse).
    #[error("normals given on one side only: input {input}, output {output}")]
    NormalsPresence {
        /// Whether input normals were given.
        input: bool,
        /// Whether an output normal slice was given.
        output: bool,
    },
    /// More than 8 influence slots per vertex.
    #[error("{count} influences per vertex (at most 8)")]
    InfluenceCount {
        /// The declared count.
        count: usize,
    },
    /// A weighted influence refers to a joint outside the palette.
    #[error(
        "vertex {vertex} influence {slot}: joint {joint} outside the palette of {palette_len}"
    )]
    JointOutOfPalette {
        /// Vertex index.
        vertex: usize,
        /// Influence slot (0..8).
        slot: usize,
        /// The joint index.
        joint: u16,
        /// The palette's length.
        palette_len: usize,
    },
    /// A node index is missing from the frame's world matrices.
    #[error("node {node} has no world matrix in the frame ({world_len} given)")]
    NodeOutOfFrame {
        /// Node index.
        node: usize,
        /// Number of world matrices in the frame.
        world_len: usize,
    },
    /// A node refers to a mesh the rig does not have.
    #[error("node {node} refers to mesh {mesh} of {mesh_count}")]
    MeshOutOfRange {
        /// Node index.
        node: usize,
        /// Mesh index.
        mesh: usize,
        /// Number of meshes.
        mesh_count: usize,
    },
    /// A skinned node's skin has no palette in the frame.
    #[error("node {node}: skin {skin} has no palette in the frame ({palettes} palettes)")]
    MissingPalette {
        /// Node index.
        node: usize,
        /// Skin index.
        skin: usize,
        /// Number of palettes in the frame.
        palettes: usize,
    },
    /// A frame's palette for a skin does not have one entry per joint of the skin.
    #[error("skin {skin}: palette of {actual} entries for {expected} joints")]
    PaletteLength {
        /// Skin index.
        skin: usize,
        /// The skin's joint count.
        expected: usize,
        /// The palette's length.
        actual: usize,
    },
    /// An error while skinning one primitive of one mesh instance.
    #[error("node {node}, mesh {mesh}, primitive {primitive}: {error}")]
    InPrimitive {
        /// Node index.
        node: usize,
        /// Mesh index.
        mesh: usize,
        /// Primitive index within the mesh.
        primitive: usize,
        /// What went wrong.
        error: Box<SkinError>,
    },
}
