//! Influences prepared once per primitive for the SIMD kernels.
//!
//! Everything the skinning kernels derive from a vertex's weights alone is the same every
//! frame: the weight total, each slot's normalised weight `w · (1 / total)`, which slots
//! are skipped (weight exactly zero), the DQS pivot joint, whether the vertex is skinned at
//! all (total positive and finite), what rigid DQS blends for the identity scale/shear
//! part ([`rigid_sums`]), and the largest joint index a nonzero weight names.
//! [`PreparedInfluences`] computes them once, with the scalar kernel's f32 operations in
//! its order (so every result bit stays the scalar kernel's), and the per-frame check of
//! the joints against the palette becomes one comparison.
//!
//! **Staying right.** [`crate::scene::Influences`] has public fields, so a prepared form
//! that only pointed at it could go stale. A [`PreparedInfluences`] therefore owns the
//! influences it was built from ([`PreparedInfluences::source`], read by the scalar kernel
//! for the last vertices of a range and for tangents), so a job that skins with it skins
//! exactly what was prepared, whatever the caller edits afterwards. A caller that keeps one
//! per primitive asks [`PreparedInfluences::is_built_from`] (a bitwise comparison, no
//! arithmetic) or rebuilds it; [`super::ScenePoser`] does that each frame, so edits to a
//! rig's influences take effect on the next frame. A [`super::Deform::Skinned`] job with
//! raw influences prepares each vertex as the kernel reaches it, with the same operations
//! (`total_and_pivot`, `prepare_vertex`), in registers and without allocating.
//!
//! Layout: vertex-major streams with `count` entries per vertex, in slot order: normalised
//! weights (a skipped slot holds NaN, which no kept slot can hold: a nonzero finite weight
//! times the finite positive `1 / total` is never NaN), joint indices (0 in skipped slots,
//! so the kernels read only palette entries named by kept slots), and per vertex the pivot
//! joint, an all-ones/all-zeros validity mask and the two rigid sums.

use super::cpu::validate_influences;
use super::{Attribute, SkinError};
use crate::scene::Influences;

/// The marker of a skipped slot in the weight stream.
pub(super) const SKIPPED: f32 = f32::NAN;

/// The scalar kernel's per-vertex preparation (`skin_vertex` in `cpu.rs`) of one vertex's
/// first `out_weights.len()` slots: the total of the nonzero weights in slot order, the
/// pivot (the first slot of the largest weight), and for a skinned vertex each kept slot's
/// `w * (1.0 / total)` and joint into `out_weights` and `out_joints` (an unskinned vertex,
/// and every zero-weight slot, gets [`SKIPPED`] and joint 0). Returns the pivot joint (0
/// for an unskinned vertex) and the validity mask (all ones for a skinned vertex). Without
/// `PIVOT` (LBS has no pivot) the pivot is not searched and 0 is returned for it.
#[inline(always)]
pub(super) fn prepare_vertex<const PIVOT: bool>(
    joints: &[u16; 8],
    weights: &[f32; 8],
    out_weights: &mut [f32],
    out_joints: &mut [u16],
) -> (u16, u32) {
    let count = out_weights.len();
    let (total, pivot) = total_and_pivot::<PIVOT>(&weights[..count]);
    // Also rejects NaN totals.
    let valid = total > 0.0 && total.is_finite();
    let inv_total = 1.0 / total;
    for slot in 0..count {
        let w = weights[slot];
        let keep = valid & (w != 0.0);
        out_weights[slot] = if keep { w * inv_total } else { SKIPPED };
        out_joints[slot] = if keep { joints[slot] } else { 0 };
    }
    match (valid, PIVOT) {
        (false, _) => (0, 0),
        (true, false) => (0, u32::MAX),
        (true, true) => (joints[pivot], u32::MAX),
    }
}

/// The scalar kernel's weight total (the nonzero weights summed in slot order) and, with
/// `PIVOT`, its pivot slot (the first slot of the largest nonzero weight; `usize::MAX` when
/// no weight is nonzero, and always without `PIVOT`), without branches (random weights make
/// the pivot comparison unpredictable).
#[inline(always)]
pub(super) fn total_and_pivot<const PIVOT: bool>(weights: &[f32]) -> (f32, usize) {
    let mut total = 0.0f32;
    let mut pivot = usize::MAX;
    let mut pivot_w = 0.0f32;
    for (slot, &w) in weights.iter().enumerate() {
        let nonzero = w != 0.0;
        // Adding `+0.0` for a zero weight leaves the total (which starts at `+0.0`, so is
        // never `-0.0`) unchanged: the scalar kernel's skip, without a branch.
        total += if nonzero { w } else { 0.0 };
        if PIVOT {
            let take = nonzero & ((pivot == usize::MAX) | (w > pivot_w));
            pivot = if take { slot } else { pivot };
            pivot_w = if take { w } else { pivot_w };
        }
    }
    (total, pivot)
}

/// A primitive's influences prepared for the SIMD skinning kernels (see the module
/// documentation of `prepared.rs`, summarised in [`crate::skin`]): built once, used by
/// every frame's [`super::Deform::Prepared`] job.
#[derive(Clone, Debug, PartialEq)]
pub struct PreparedInfluences {
    source: Influences,
    /// `count` per vertex; NaN in skipped slots.
    weights: Vec<f32>,
    /// `count` per vertex; 0 in skipped slots.
    joints: Vec<u16>,
    /// The pivot joint per vertex (0 for an unskinned vertex).
    pivots: Vec<u16>,
    /// All ones for a skinned vertex, else zero.
    valid: Vec<u32>,
    /// Per vertex, what rigid DQS blends for the identity scale/shear part:
    /// `[Σ 1·wᵢ, Σ 0·wᵢ]` over the kept slots in slot order, from `+0.0` (see
    /// [`rigid_sums`]).
    rigid_sums: Vec<[f32; 2]>,
    /// The largest joint a nonzero weight names, `None` when no weight is nonzero.
    max_joint: Option<u16>,
}

impl PreparedInfluences {
    /// Prepares `source` (kept inside, see [`PreparedInfluences::source`]).
    ///
    /// # Errors
    /// [`SkinError::InfluenceCount`] for more than 8 slots, [`SkinError::LengthMismatch`]
    /// when the joint and weight arrays differ in length.
    pub fn new(source: Influences) -> Result<Self, SkinError> {
        let n = source.joints.len();
        // Every rule that does not depend on the palette or the mesh: the count and the
        // two arrays' lengths (a palette as long as `u16` allows lets every joint in).
        validate_influences(&source, usize::from(u16::MAX) + 1, n)?;
        let count = source.count;
        let mut out = Self {
            weights: Vec::with_capacity(n * count),
            joints: Vec::with_capacity(n * count),
            pivots: Vec::with_capacity(n),
            valid: Vec::with_capacity(n),
            rigid_sums: Vec::with_capacity(n),
            max_joint: None,
            source,
        };
        let mut max_joint: Option<u16> = None;
        for (j, w) in out.source.joints.iter().zip(&out.source.weights) {
            for s in 0..count {
                if w[s] != 0.0 {
                    max_joint = Some(max_joint.map_or(j[s], |m| m.max(j[s])));
                }
            }
            let (mut ws, mut js) = ([SKIPPED; 8], [0u16; 8]);
            let (pivot, valid) = prepare_vertex::<true>(j, w, &mut ws[..count], &mut js[..count]);
            out.weights.extend_from_slice(&ws[..count]);
            out.joints.extend_from_slice(&js[..count]);
            out.pivots.push(pivot);
            out.valid.push(valid);
            out.rigid_sums.push(rigid_sums(&ws[..count]));
        }
        out.max_joint = max_joint;
        Ok(out)
    }

    /// The influences this was prepared from.
    #[must_use]
    pub fn source(&self) -> &Influences {
        &self.source
    }

    /// Whether this was prepared from influences equal to `influences` bit for bit (joint
    /// indices, weight bits and count): if so it is still right for them.
    #[must_use]
    pub fn is_built_from(&self, influences: &Influences) -> bool {
        self.source.count == influences.count
            && self.source.joints == influences.joints
            && self.source.weights.len() == influences.weights.len()
            && self
                .source
                .weights
                .iter()
                .zip(&influences.weights)
                .all(|(a, b)| a.map(f32::to_bits) == b.map(f32::to_bits))
    }

    /// Vertices.
    #[must_use]
    pub fn len(&self) -> usize {
        self.pivots.len()
    }

    /// Whether there are no vertices.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.pivots.is_empty()
    }

    /// The largest joint index a nonzero weight names (`None` when every weight is zero).
    #[must_use]
    pub fn max_joint(&self) -> Option<u16> {
        self.max_joint
    }

    /// The per-job rules: one entry per vertex, and every joint a nonzero weight names
    /// inside a palette of `palette_len` entries (one comparison; the failing vertex and
    /// slot are looked up only for the error, which is the one [`super::SkinJob`] gives
    /// for raw influences).
    pub(super) fn check(&self, palette_len: usize, vertex_count: usize) -> Result<(), SkinError> {
        SkinError::check_length("input", Attribute::Joints, vertex_count, self.len())?;
        match self.max_joint {
            Some(m) if usize::from(m) >= palette_len => {
                validate_influences(&self.source, palette_len, vertex_count)
            }
            _ => Ok(()),
        }
    }

    /// The streams of vertices `start..start + len`.
    #[inline(always)]
    pub(super) fn block(&self, start: usize, len: usize) -> PreparedBlock<'_> {
        let c = self.source.count;
        // `[start..][..len]`, so that each slice's length is `len` as written (a kernel
        // indexing a block of constant length then checks no lane index).
        PreparedBlock {
            weights: &self.weights[start * c..][..len * c],
            joints: &self.joints[start * c..][..len * c],
            pivots: &self.pivots[start..][..len],
            valid: &self.valid[start..][..len],
            rigid_sums: &self.rigid_sums[start..][..len],
        }
    }
}

/// The streams of a range of vertices of a [`PreparedInfluences`].
pub(super) struct PreparedBlock<'a> {
    /// Normalised weights, `count` per vertex ([`SKIPPED`] in skipped slots).
    pub(super) weights: &'a [f32],
    /// Joints, `count` per vertex (0 in skipped slots).
    pub(super) joints: &'a [u16],
    /// The pivot joint per vertex.
    pub(super) pivots: &'a [u16],
    /// All ones for a skinned vertex, else zero.
    pub(super) valid: &'a [u32],
    /// [`rigid_sums`] per vertex.
    pub(super) rigid_sums: &'a [[f32; 2]],
}

/// What blending identity scale/shear parts gives with one vertex's normalised weights
/// (`weights`, [`SKIPPED`] in skipped slots): the diagonal `Σ 1·wᵢ` and the off-diagonal
/// `Σ 0·wᵢ`, each summed over the kept slots in slot order from `+0.0`, the operations the
/// two-phase DQS blend performs on identity columns. They depend on the weights alone, so
/// the rigid DQS kernel reads them instead of summing per frame: the same bits (including
/// the signed zeros, and the NaN that `0 · ∞` gives when a denormal total's reciprocal
/// overflows).
#[inline(always)]
pub(super) fn rigid_sums(weights: &[f32]) -> [f32; 2] {
    let mut sums = [0.0f32; 2];
    for &wn in weights {
        if !wn.is_nan() {
            sums[0] += 1.0 * wn;
            sums[1] += 0.0 * wn;
        }
    }
    sums
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::anim::PaletteEntry;
    use crate::skin::{Deform, SkinJob, SkinningMethod};
    use glam::{Mat4, Vec3};

    fn influences(rows: &[([u16; 8], [f32; 8])], count: usize) -> Influences {
        Influences {
            joints: rows.iter().map(|r| r.0).collect(),
            weights: rows.iter().map(|r| r.1).collect(),
            count,
        }
    }

    #[test]
    fn weights_are_the_scalar_kernels_normalised_weights_and_zero_slots_are_skipped() {
        let src = influences(
            &[
                (
                    [3, 9, 1, 2, 0, 0, 0, 0],
                    [0.1, 0.0, 0.7, -0.0, 0.0, 0.0, 0.0, 0.0],
                ),
                // Unskinned: no weight, a NaN weight, a negative total.
                ([5, 0, 0, 0, 0, 0, 0, 0], [0.0; 8]),
                (
                    [1, 2, 0, 0, 0, 0, 0, 0],
                    [f32::NAN, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                ),
                (
                    [1, 2, 0, 0, 0, 0, 0, 0],
                    [-1.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                ),
                // A tie: the first slot of the largest weight is the pivot.
                (
                    [4, 6, 7, 0, 0, 0, 0, 0],
                    [0.2, 0.4, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0],
                ),
            ],
            4,
        );
        let p = PreparedInfluences::new(src.clone()).unwrap();
        assert_eq!(p.len(), 5);
        assert!(p.is_built_from(&src));
        let b = p.block(0, 5);
        let (w, j, pivots, valid) = (b.weights, b.joints, b.pivots, b.valid);
        let inv = 1.0 / (0.1f32 + 0.7);
        assert_eq!(w[0].to_bits(), (0.1f32 * inv).to_bits());
        assert!(
            w[1].is_nan() && w[3].is_nan(),
            "zero weights of both signs skipped"
        );
        assert_eq!(w[2].to_bits(), (0.7f32 * inv).to_bits());
        assert_eq!(&j[..4], &[3, 0, 1, 0], "skipped slots name joint 0");
        assert_eq!(pivots, &[1, 0, 0, 0, 6]);
        assert_eq!(valid, &[u32::MAX, 0, 0, 0, u32::MAX]);
        assert!(
            w[4..16].iter().all(|w| w.is_nan()),
            "unskinned: all skipped"
        );
        // The largest joint any nonzero weight names, skinned vertex or not (the NaN and
        // the negative weight count, as they do for raw influences); the zero-weight 9 and
        // 5 do not.
        assert_eq!(p.max_joint(), Some(7));
        let none = PreparedInfluences::new(influences(&[([9; 8], [0.0; 8])], 8)).unwrap();
        assert_eq!(none.max_joint(), None);
        none.check(0, 1).expect("no joint is named");
    }

    #[test]
    fn rigid_sums_are_the_identity_blend_of_the_kept_weights() {
        // All weights negative: `0 · w` is `-0.0` in every kept slot, and `+0.0 + -0.0`
        // is `+0.0`, so the start value decides the off-diagonal's sign.
        let negative = [-0.25f32, SKIPPED, -0.75];
        let [s, o] = rigid_sums(&negative);
        assert_eq!(s.to_bits(), ((0.0f32 + -0.25) + -0.75).to_bits());
        assert_eq!(o.to_bits(), 0.0f32.to_bits());
        // A denormal total: `1 / total` overflows, the weight is infinite, `0 · ∞` is NaN.
        let src = influences(
            &[(
                [2, 0, 0, 0, 0, 0, 0, 0],
                [1e-45, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            )],
            4,
        );
        let p = PreparedInfluences::new(src).unwrap();
        let b = p.block(0, 1);
        assert_eq!(b.valid, [u32::MAX]);
        assert_eq!(b.weights[0], f32::INFINITY);
        let [s, o] = b.rigid_sums[0];
        assert_eq!(s, f32::INFINITY);
        assert!(o.is_nan());
        // What the stream holds is what the function gives for the vertex's weights. (A
        // NaN's sign and payload are not specified: x86 gives `0 · ∞` a negative NaN, while
        // a release build may fold the call below at compile time to a positive one.)
        let same = |a: f32, b: f32| a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan());
        let again = rigid_sums(&b.weights[..4]);
        assert!(same(b.rigid_sums[0][0], again[0]) && same(b.rigid_sums[0][1], again[1]));
    }

    #[test]
    fn edited_influences_are_not_what_it_was_built_from() {
        let src = influences(&[([0, 1, 0, 0, 0, 0, 0, 0], [0.5; 8])], 2);
        let p = PreparedInfluences::new(src.clone()).unwrap();
        let mut edited = src.clone();
        edited.weights[0][1] = 0.25;
        assert!(!p.is_built_from(&edited));
        let mut edited = src.clone();
        edited.joints[0][0] = 2;
        assert!(!p.is_built_from(&edited));
        let mut edited = src.clone();
        edited.count = 3;
        assert!(!p.is_built_from(&edited));
        let mut edited = src.clone();
        edited.joints.push([0; 8]);
        edited.weights.push([0.0; 8]);
        assert!(!p.is_built_from(&edited));
        // Bitwise: a NaN weight matches itself (so a poser does not rebuild every frame),
        // and +0 and −0 differ.
        let mut nan = src.clone();
        nan.weights[0][0] = f32::NAN;
        let p_nan = PreparedInfluences::new(nan.clone()).unwrap();
        assert!(p_nan.is_built_from(&nan));
        let mut zero = src.clone();
        zero.weights[0][1] = 0.0;
        let p_zero = PreparedInfluences::new(zero.clone()).unwrap();
        zero.weights[0][1] = -0.0;
        assert!(!p_zero.is_built_from(&zero));
        assert!(p.is_built_from(&src));
    }

    #[test]
    fn bad_influences_are_rejected_when_prepared() {
        let mut nine = influences(&[([0; 8], [1.0; 8])], 8);
        nine.count = 9;
        assert_eq!(
            PreparedInfluences::new(nine).unwrap_err(),
            SkinError::InfluenceCount { count: 9 }
        );
        let mut short = influences(&[([0; 8], [1.0; 8]); 2], 4);
        short.weights.pop();
        assert!(matches!(
            PreparedInfluences::new(short).unwrap_err(),
            SkinError::LengthMismatch {
                attribute: Attribute::Weights,
                ..
            }
        ));
    }

    /// A job with prepared influences gives the raw job's typed errors: a joint outside
    /// the palette (with its vertex and slot), a vertex count that differs.
    #[test]
    fn jobs_with_prepared_influences_report_the_raw_jobs_errors() {
        let mut rows = vec![([0u16, 1, 0, 0, 0, 0, 0, 0], [0.5f32; 8]); 6];
        rows[4].0[1] = 3;
        // A zero weight may name any joint.
        rows[2].0[3] = 40;
        rows[2].1[3] = 0.0;
        let src = influences(&rows, 4);
        let prepared = PreparedInfluences::new(src.clone()).unwrap();
        let positions = [Vec3::ONE; 6];
        for palette_len in [1, 2, 3, 4, 41] {
            let palette = vec![PaletteEntry::from_matrix(Mat4::IDENTITY); palette_len];
            let run = |deform, vertices: usize| {
                let mut out = vec![Vec3::ZERO; vertices];
                SkinJob {
                    positions: &positions[..vertices],
                    normals: None,
                    targets: &[],
                    morph_weights: &[],
                    deform,
                    out_positions: &mut out,
                    out_normals: None,
                    tangents: None,
                    out_tangents: None,
                }
                .run()
                .map(|()| out)
            };
            for method in [SkinningMethod::Lbs, SkinningMethod::Dqs] {
                let raw = run(
                    Deform::Skinned {
                        influences: &src,
                        palette: &palette,
                        method,
                    },
                    6,
                );
                let prep = run(
                    Deform::Prepared {
                        influences: &prepared,
                        palette: &palette,
                        method,
                    },
                    6,
                );
                assert_eq!(raw, prep, "palette of {palette_len}");
                if palette_len <= 3 {
                    let vertex = if palette_len == 1 { 0 } else { 4 };
                    let slot = 1;
                    let joint = src.joints[vertex][slot];
                    assert_eq!(
                        prep.unwrap_err(),
                        SkinError::JointOutOfPalette {
                            vertex,
                            slot,
                            joint,
                            palette_len
                        }
                    );
                }
                let short = run(
                    Deform::Prepared {
                        influences: &prepared,
                        palette: &palette,
                        method,
                    },
                    5,
                );
                assert!(matches!(
                    short.unwrap_err(),
                    SkinError::LengthMismatch {
                        attribute: Attribute::Joints,
                        expected: 5,
                        actual: 6,
                        ..
                    }
                ));
            }
        }
    }
}
