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
//! Rules shared by the CPU code here and the compute shader `shaders/skin/skin.wgsl` (the two
//! follow the same formulas in the same order, so they agree to f32 rounding):
//!
//! - **Morph targets** are applied first, in target order, skipping zero weights; a target
//!   without normals contributes nothing to the normal.
//! - **Influences**: up to 8 slots ([`Influences::count`](crate::scene::Influences)); slots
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
//! - **Which primitives are skinned**, and which morph weights they use, is decided by
//!   the scene's instance list ([`crate::scene::Instance`]), shared with the GPU skinner.
//! - **Unskinned meshes** move with their node's world matrix (normals by its inverse
//!   transpose, winding flipped when its determinant is negative); **skinned meshes** ignore
//!   their node's transform, as glTF requires.

//!
//! - **Prepared influences** ([`PreparedInfluences`]): what depends on the weights alone
//!   (normalised weights, skipped slots, the DQS pivot, whether a vertex is skinned, the
//!   largest joint named) is computed once per primitive by the scalar kernel's operations,
//!   and a [`Deform::Prepared`] job only compares the largest joint with the palette's
//!   length. A prepared form owns the influences it was built from, so it cannot go stale
//!   under a job; [`ScenePoser`] keeps one per primitive, built at first use and rebuilt
//!   when the rig's influences no longer equal it bit for bit. [`Deform::Skinned`] (raw
//!   influences) gives the same bits, preparing as it goes.
//!
//! Files: `cpu.rs` is the written-out kernel and the CPU job ([`SkinJob`]), `prepared.rs`
//! the prepared influences, `simd.rs` the same kernel with SIMD (LBS one vertex at a time in
//! registers, DQS on 4 or 8 vertices at once; bit for bit the scalar kernel's results;
//! [`KernelWidth`] says which width runs), `poser.rs`
//! poses a whole scene ([`ScenePoser`]), `gpu.rs` is the GPU skinner (`GpuSkinner`, feature
//! `gpu`) that runs `shaders/skin/skin.wgsl`, the same formulas in the same order.

mod cpu;
mod error;
#[cfg(feature = "gpu")]
mod gpu;
mod poser;
mod prepared;
mod simd;

#[cfg(feature = "gpu")]
pub(crate) use cpu::validate_influences;
pub use cpu::{Deform, SkinJob};
pub use error::{Attribute, SkinError, MAX_MORPH_TARGETS};
#[cfg(feature = "gpu")]
pub use gpu::{GpuSkinner, SkinnedVertex};
pub use poser::{PosedPrimitive, ScenePoser};
pub use prepared::PreparedInfluences;
pub use simd::KernelWidth;

/// How joint transforms are blended per vertex.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum SkinningMethod {
    /// Two-phase dual-quaternion skinning: scale/shear linearly, then the rigid parts by DLB.
    #[default]
    Dqs,
    /// Linear blend skinning: the weighted sum of the palette matrices.
    Lbs,
}
