//! The per-primitive skinning job and its per-vertex kernels.
//!
//! The kernels are written as explicit f32 arithmetic (no library calls whose internal
//! operation order could change), because `shaders/skin/skin.wgsl` repeats them step by step.

use glam::{Mat3, Mat4, Vec3, Vec4};

use super::prepared::PreparedInfluences;
use super::simd::{self, KernelWidth};
use super::{Attribute, SkinError, SkinningMethod};
use crate::anim::PaletteEntry;
use crate::scene::{Influences, MorphTarget};

/// How a primitive's morphed vertices are moved.
#[derive(Clone, Copy, Debug)]
pub enum Deform<'a> {
    /// Skinned by the joints of a palette.
    Skinned {
        /// Per-vertex joint influences.
        influences: &'a Influences,
        /// The skin's palette, indexed by the influences' joint indices.
        palette: &'a [PaletteEntry],
        /// LBS or two-phase DQS.
        method: SkinningMethod,
    },
    /// Skinned by influences prepared once for the primitive ([`PreparedInfluences`]): the
    /// same results bit for bit as [`Deform::Skinned`] with its
    /// [`source`](PreparedInfluences::source), without the per-vertex weight totals, pivots
    /// and joint checks each job of raw influences makes.
    Prepared {
        /// The prepared influences (they own the influences they were built from).
        influences: &'a PreparedInfluences,
        /// The skin's palette, indexed by the influences' joint indices.
        palette: &'a [PaletteEntry],
        /// LBS or two-phase DQS.
        method: SkinningMethod,
    },
    /// Moved rigidly (or affinely) by one matrix: unskinned meshes use their node's world
    /// matrix. Same formulas as LBS with one influence of weight 1.
    Matrix(Mat4),
}

/// A [`Deform`] as the scalar kernel reads it: [`Deform::Prepared`] by the influences it
/// was prepared from.
#[derive(Clone, Copy)]
pub(super) enum Resolved<'a> {
    Skinned(&'a Influences, &'a [PaletteEntry], SkinningMethod),
    Matrix(Mat4),
}

impl<'a> Deform<'a> {
    /// This deformation as the scalar kernel reads it.
    pub(super) fn resolve(&self) -> Resolved<'a> {
        match *self {
            Deform::Skinned {
                influences,
                palette,
                method,
            } => Resolved::Skinned(influences, palette, method),
            Deform::Prepared {
                influences,
                palette,
                method,
            } => Resolved::Skinned(influences.source(), palette, method),
            Deform::Matrix(m) => Resolved::Matrix(m),
        }
    }
}

/// Morphs and skins one primitive into caller-owned output slices (no allocation).
///
/// Inputs are borrowed; `out_positions` (and `out_normals` when the input has normals) must
/// have one entry per vertex. [`SkinJob::run`] validates first and writes nothing on error.
#[derive(Debug)]
pub struct SkinJob<'a> {
    /// Bind-pose positions.
    pub positions: &'a [Vec3],
    /// Bind-pose normals, if any.
    pub normals: Option<&'a [Vec3]>,
    /// Morph targets (may be empty).
    pub targets: &'a [MorphTarget],
    /// One weight per morph target.
    pub morph_weights: &'a [f32],
    /// Skinning or a single matrix.
    pub deform: Deform<'a>,
    /// Output positions, one per vertex.
    pub out_positions: &'a mut [Vec3],
    /// Output normals, one per vertex; required exactly when `normals` is given.
    pub out_normals: Option<&'a mut [Vec3]>,
    /// Bind-pose tangents (xyz, w the handedness), if any: only normal-mapped primitives
    /// carry them, so other jobs pay nothing for them.
    pub tangents: Option<&'a [Vec4]>,
    /// Output tangents, one per vertex; required exactly when `tangents` is given. The
    /// xyz part is moved as a direction of the surface (the blended 3×3, or the DQS scale
    /// then rotation) and normalised; w is copied.
    pub out_tangents: Option<&'a mut [Vec4]>,
}

impl<'a> SkinJob<'a> {
    /// Checks every rule of the job:
    /// - output positions have one entry per input position;
    /// - input normals, when given, have one per vertex, and output normals are given exactly
    ///   when input normals are, with one per vertex; the same for tangents;
    /// - at most [`super::MAX_MORPH_TARGETS`] morph targets (the rule the GPU path shares);
    /// - one morph weight per target, and each target's position and normal deltas (where
    ///   present) have one per vertex;
    /// - influences: at most 8 slots, joint and weight arrays with one entry per vertex, and
    ///   every slot with a nonzero weight names a joint inside the palette (for
    ///   [`Deform::Prepared`], one comparison of the largest such joint; the influences'
    ///   own rules were checked when they were prepared).
    pub fn validate(&self) -> Result<(), SkinError> {
        let n = self.positions.len();
        SkinError::check_length("output", Attribute::Positions, n, self.out_positions.len())?;
        match (self.normals, self.out_normals.as_deref()) {
            (Some(normals), Some(out)) => {
                SkinError::check_length("input", Attribute::Normals, n, normals.len())?;
                SkinError::check_length("output", Attribute::Normals, n, out.len())?;
            }
            (None, None) => {}
            (input, output) => {
                return Err(SkinError::NormalsPresence {
                    input: input.is_some(),
                    output: output.is_some(),
                })
            }
        }
        match (self.tangents, self.out_tangents.as_deref()) {
            (Some(tangents), Some(out)) => {
                SkinError::check_length("input", Attribute::Tangents, n, tangents.len())?;
                SkinError::check_length("output", Attribute::Tangents, n, out.len())?;
            }
            (None, None) => {}
            (input, output) => {
                return Err(SkinError::TangentsPresence {
                    input: input.is_some(),
                    output: output.is_some(),
                })
            }
        }
        SkinError::check_morph_targets(self.targets.len())?;
        if self.morph_weights.len() != self.targets.len() {
            return Err(SkinError::MorphWeightCount {
                expected: self.targets.len(),
                actual: self.morph_weights.len(),
            });
        }
        for (target, t) in self.targets.iter().enumerate() {
            for (attribute, deltas) in [
                (Attribute::Positions, t.positions.as_deref()),
                (Attribute::Normals, t.normals.as_deref()),
                (Attribute::Tangents, t.tangents.as_deref()),
            ] {
                if let Some(d) = deltas {
                    if d.len() != n {
                        return Err(SkinError::MorphTargetLength {
                            target,
                            attribute,
                            expected: n,
                            actual: d.len(),
                        });
                    }
                }
            }
        }
        match self.deform {
            Deform::Skinned {
                influences,
                palette,
                ..
            } => validate_influences(influences, palette.len(), n)?,
            Deform::Prepared {
                influences,
                palette,
                ..
            } => influences.check(palette.len(), n)?,
            Deform::Matrix(_) => {}
        }
        Ok(())
    }

    /// Validates, then morphs and skins every vertex into the outputs.
    pub fn run(&mut self) -> Result<(), SkinError> {
        self.validate()?;
        let inputs = self.inputs();
        inputs.run_range(0, self.out_positions, self.out_normals.as_deref_mut());
        if let Some(out) = self.out_tangents.as_deref_mut() {
            inputs.run_tangents(0, out);
        }
        Ok(())
    }

    /// [`SkinJob::run`] on all cores (rayon), in chunks of 4096 vertices. Same results
    /// bit for bit: every vertex is computed by the same code, independently.
    pub fn run_parallel(&mut self) -> Result<(), SkinError> {
        use rayon::prelude::*;
        const CHUNK: usize = 4096;
        self.validate()?;
        let inputs = self.inputs();
        match self.out_normals.as_deref_mut() {
            Some(normals) => self
                .out_positions
                .par_chunks_mut(CHUNK)
                .zip(normals.par_chunks_mut(CHUNK))
                .enumerate()
                .for_each(|(i, (p, n))| inputs.run_range(i * CHUNK, p, Some(n))),
            None => self
                .out_positions
                .par_chunks_mut(CHUNK)
                .enumerate()
                .for_each(|(i, p)| inputs.run_range(i * CHUNK, p, None)),
        }
        if let Some(out) = self.out_tangents.as_deref_mut() {
            out.par_chunks_mut(CHUNK)
                .enumerate()
                .for_each(|(i, t)| inputs.run_tangents(i * CHUNK, t));
        }
        Ok(())
    }

    fn inputs(&self) -> JobInputs<'a> {
        JobInputs {
            positions: self.positions,
            normals: self.normals,
            targets: self.targets,
            morph_weights: self.morph_weights,
            tangents: self.tangents,
            deform: self.deform,
        }
    }
}

/// The borrowed inputs of a validated job, shareable between threads.
#[derive(Clone, Copy)]
pub(super) struct JobInputs<'a> {
    pub(super) positions: &'a [Vec3],
    pub(super) normals: Option<&'a [Vec3]>,
    pub(super) targets: &'a [MorphTarget],
    pub(super) morph_weights: &'a [f32],
    pub(super) tangents: Option<&'a [Vec4]>,
    pub(super) deform: Deform<'a>,
}

impl JobInputs<'_> {
    /// Skins vertices `start..start + out_positions.len()` (already validated) with the
    /// process's kernel width ([`KernelWidth::current`]).
    fn run_range(
        &self,
        start: usize,
        out_positions: &mut [Vec3],
        out_normals: Option<&mut [Vec3]>,
    ) {
        self.run_range_with(KernelWidth::current(), start, out_positions, out_normals);
    }

    /// [`JobInputs::run_range`] with the given kernel width: the SIMD kernel takes the
    /// whole blocks of skinned primitives, the scalar kernel the rest (the tail, and
    /// unskinned primitives). Every width gives the same bits.
    pub(super) fn run_range_with(
        &self,
        width: KernelWidth,
        start: usize,
        out_positions: &mut [Vec3],
        mut out_normals: Option<&mut [Vec3]>,
    ) {
        let done = simd::skin_range(
            width,
            self,
            start,
            out_positions,
            out_normals.as_deref_mut(),
        );
        for (i, out_p) in out_positions.iter_mut().enumerate().skip(done) {
            let v = start + i;
            let (p, nrm) = morph_vertex(
                self.positions,
                self.normals,
                self.targets,
                self.morph_weights,
                v,
            );
            let (p, nrm) = match self.deform.resolve() {
                Resolved::Matrix(m) => {
                    let blend = AffineBlend::single(&m);
                    (blend.apply_point(p), blend.apply_normal(nrm))
                }
                Resolved::Skinned(influences, palette, method) => {
                    let weights = &influences.weights[v];
                    let joints = &influences.joints[v];
                    skin_vertex(
                        &joints[..influences.count],
                        &weights[..influences.count],
                        palette,
                        method,
                        p,
                        nrm,
                    )
                }
            };
            *out_p = p;
            if let Some(out) = out_normals.as_deref_mut() {
                out[i] = nrm;
            }
        }
    }
}

impl JobInputs<'_> {
    /// Skins the tangents of vertices `start..start + out.len()` (already validated; no-op
    /// without input tangents). One scalar pass at every kernel width: tangents exist only
    /// on normal-mapped primitives, and the pass's results cannot depend on the width.
    pub(super) fn run_tangents(&self, start: usize, out: &mut [Vec4]) {
        let Some(tangents) = self.tangents else {
            return;
        };
        for (i, out_t) in out.iter_mut().enumerate() {
            let v = start + i;
            let t = morph_tangent(tangents, self.targets, self.morph_weights, v);
            let moved = match self.deform.resolve() {
                Resolved::Matrix(m) => normalize_or_zero(AffineBlend::single(&m).apply_linear(t)),
                Resolved::Skinned(influences, palette, method) => skin_tangent(
                    &influences.joints[v][..influences.count],
                    &influences.weights[v][..influences.count],
                    palette,
                    method,
                    t,
                ),
            };
            *out_t = moved.extend(tangents[v].w);
        }
    }
}

/// Morphed tangent direction of vertex `v`: `t₀.xyz + Σ wₖ Δtₖ` over the targets with
/// tangent deltas, zero weights skipped, in target order (as [`morph_vertex`]).
#[inline]
pub(super) fn morph_tangent(
    tangents: &[Vec4],
    targets: &[MorphTarget],
    weights: &[f32],
    v: usize,
) -> Vec3 {
    let mut t = tangents[v].truncate();
    for (target, &w) in targets.iter().zip(weights) {
        if w == 0.0 {
            continue;
        }
        if let Some(dt) = &target.tangents {
            t += dt[v] * w;
        }
    }
    t
}

/// Skins one morphed tangent direction: the influence rules of [`skin_vertex`] (weights
/// renormalised, the same pivot), then LBS `normalize(M₃ₓ₃ t)` or DQS
/// `normalize(q(A t))`: a tangent lies in the surface, so it moves with the matrix itself,
/// not with the normals' inverse transpose. Unweighted vertices keep `normalize(t)`.
#[inline]
fn skin_tangent(
    joints: &[u16],
    weights: &[f32],
    palette: &[PaletteEntry],
    method: SkinningMethod,
    t: Vec3,
) -> Vec3 {
    let mut total = 0.0f32;
    let mut pivot = usize::MAX;
    for (slot, &w) in weights.iter().enumerate() {
        if w != 0.0 {
            total += w;
            if pivot == usize::MAX || w > weights[pivot] {
                pivot = slot;
            }
        }
    }
    if !(total > 0.0 && total.is_finite()) {
        return normalize_or_zero(t);
    }
    let inv_total = 1.0 / total;
    match method {
        SkinningMethod::Lbs => {
            let mut blend = AffineBlend::ZERO;
            for (&j, &w) in joints.iter().zip(weights) {
                if w != 0.0 {
                    blend.add_mat4(&palette[usize::from(j)].matrix, w * inv_total);
                }
            }
            normalize_or_zero(blend.apply_linear(t))
        }
        SkinningMethod::Dqs => {
            let pivot_real = Vec4::from(palette[usize::from(joints[pivot])].rigid.real);
            let mut scale_shear = AffineBlend::ZERO;
            let mut real = Vec4::ZERO;
            for (&j, &w) in joints.iter().zip(weights) {
                if w == 0.0 {
                    continue;
                }
                let entry = &palette[usize::from(j)];
                let wn = w * inv_total;
                scale_shear.add_mat3(&entry.scale_shear, wn);
                let r = Vec4::from(entry.rigid.real);
                let s = if dot4(pivot_real, r) < 0.0 { -wn } else { wn };
                real += r * s;
            }
            let ts = scale_shear.apply_linear(t);
            let len = dot4(real, real).sqrt();
            if len.is_nan() || len == 0.0 {
                return normalize_or_zero(ts);
            }
            normalize_or_zero(rotate(real * (1.0 / len), ts))
        }
    }
}

/// The influence rules of [`SkinJob::validate`], shared with the GPU skinner.
pub(crate) fn validate_influences(
    influences: &Influences,
    palette_len: usize,
    vertex_count: usize,
) -> Result<(), SkinError> {
    if influences.count > 8 {
        return Err(SkinError::InfluenceCount {
            count: influences.count,
        });
    }
    for (attribute, len) in [
        (Attribute::Joints, influences.joints.len()),
        (Attribute::Weights, influences.weights.len()),
    ] {
        SkinError::check_length("input", attribute, vertex_count, len)?;
    }
    // This check runs on every vertex of every job, so the scan is branch-free over a fixed
    // number of slots (4 or 8, the usual counts, get their own loop); the failing vertex
    // and slot are looked up again only for the error.
    let count = influences.count;
    let any_outside = match count {
        4 => any_joint_outside::<4>(influences, palette_len),
        8 => any_joint_outside::<8>(influences, palette_len),
        _ => {
            any_joint_outside::<8>(influences, palette_len) && {
                // Slots past `count` are not influences: look again at the first `count`.
                influences
                    .joints
                    .iter()
                    .zip(&influences.weights)
                    .any(|(j, w)| (0..count).any(|s| outside(j, w, s, palette_len)))
            }
        }
    };
    if !any_outside {
        return Ok(());
    }
    for (vertex, (joints, weights)) in influences
        .joints
        .iter()
        .zip(&influences.weights)
        .enumerate()
    {
        if let Some(slot) = (0..count).find(|&s| outside(joints, weights, s, palette_len)) {
            return Err(SkinError::JointOutOfPalette {
                vertex,
                slot,
                joint: joints[slot],
                palette_len,
            });
        }
    }
    Ok(())
}

/// Whether slot `s` has a nonzero weight and a joint outside the palette.
#[inline(always)]
fn outside(joints: &[u16; 8], weights: &[f32; 8], s: usize, palette_len: usize) -> bool {
    (weights[s] != 0.0) & (usize::from(joints[s]) >= palette_len)
}

/// Whether any vertex has a slot below `SLOTS` that is [`outside`] the palette.
///
/// Joints are `u16`, so they are compared as `u16` (a palette of 65,536 entries or more has
/// none outside it), and the flags are or-ed into an integer without branches: 21 instead
/// of 28 instructions per 4-slot vertex (callgrind), for a scan every job makes.
#[allow(clippy::needless_range_loop)] // Two arrays indexed by one slot.
fn any_joint_outside<const SLOTS: usize>(influences: &Influences, palette_len: usize) -> bool {
    let Ok(len) = u16::try_from(palette_len) else {
        return false;
    };
    let mut any = 0u16;
    for (j, w) in influences.joints.iter().zip(&influences.weights) {
        for s in 0..SLOTS {
            any |= u16::from(w[s] != 0.0) & u16::from(j[s] >= len);
        }
    }
    any != 0
}

/// Morphed position and normal of vertex `v` (normal zero when there are none).
#[inline(always)]
pub(super) fn morph_vertex(
    positions: &[Vec3],
    normals: Option<&[Vec3]>,
    targets: &[MorphTarget],
    weights: &[f32],
    v: usize,
) -> (Vec3, Vec3) {
    let mut p = positions[v];
    let mut n = normals.map_or(Vec3::ZERO, |ns| ns[v]);
    for (t, &w) in targets.iter().zip(weights) {
        if w == 0.0 {
            continue;
        }
        if let Some(dp) = &t.positions {
            p += dp[v] * w;
        }
        if normals.is_some() {
            if let Some(dn) = &t.normals {
                n += dn[v] * w;
            }
        }
    }
    (p, n)
}

/// A blended affine transform kept as four columns (the 3×3 part and the translation).
#[derive(Clone, Copy)]
struct AffineBlend {
    c0: Vec3,
    c1: Vec3,
    c2: Vec3,
    c3: Vec3,
}

impl AffineBlend {
    const ZERO: Self = Self {
        c0: Vec3::ZERO,
        c1: Vec3::ZERO,
        c2: Vec3::ZERO,
        c3: Vec3::ZERO,
    };

    /// The matrix as one influence of weight 1 (so that the GPU's 1-joint palette for
    /// unskinned meshes gives exactly the same numbers).
    #[inline]
    fn single(m: &Mat4) -> Self {
        let mut b = Self::ZERO;
        b.add_mat4(m, 1.0);
        b
    }

    #[inline]
    fn add_mat4(&mut self, m: &Mat4, w: f32) {
        self.c0 += m.x_axis.truncate() * w;
        self.c1 += m.y_axis.truncate() * w;
        self.c2 += m.z_axis.truncate() * w;
        self.c3 += m.w_axis.truncate() * w;
    }

    #[inline]
    fn add_mat3(&mut self, m: &Mat3, w: f32) {
        self.c0 += m.x_axis * w;
        self.c1 += m.y_axis * w;
        self.c2 += m.z_axis * w;
    }

    /// `M p` (with the translation column).
    #[inline]
    fn apply_point(&self, p: Vec3) -> Vec3 {
        self.c0 * p.x + self.c1 * p.y + self.c2 * p.z + self.c3
    }

    /// `A p` (3×3 part only).
    #[inline]
    fn apply_linear(&self, p: Vec3) -> Vec3 {
        self.c0 * p.x + self.c1 * p.y + self.c2 * p.z
    }

    /// `sign(det A) · cof(A) n`, the inverse transpose up to a positive factor, not yet
    /// normalised. The cofactor's columns are `c1×c2, c2×c0, c0×c1`.
    #[inline]
    fn cofactor_normal(&self, n: Vec3) -> Vec3 {
        let k0 = self.c1.cross(self.c2);
        let k1 = self.c2.cross(self.c0);
        let k2 = self.c0.cross(self.c1);
        let det = self.c0.dot(k0);
        let m = k0 * n.x + k1 * n.y + k2 * n.z;
        if det < 0.0 {
            -m
        } else {
            m
        }
    }

    #[inline]
    fn apply_normal(&self, n: Vec3) -> Vec3 {
        normalize_or_zero(self.cofactor_normal(n))
    }
}

/// `v / |v|`, or zero for a zero vector (written out so the shader can repeat it).
#[inline]
fn normalize_or_zero(v: Vec3) -> Vec3 {
    let len2 = v.dot(v);
    if len2 > 0.0 {
        v * (1.0 / len2.sqrt())
    } else {
        Vec3::ZERO
    }
}

/// `a · b` over four components, summed strictly left to right: `((xx + yy) + zz) + ww`.
///
/// Written out because glam's SIMD `Vec4::dot` sums the pairs as `(xx + zz) + (yy + ww)`,
/// while a shader's builtin `dot` may use yet another order; the shader calls the same
/// explicit sum, so both round identically.
#[inline]
fn dot4(a: Vec4, b: Vec4) -> f32 {
    a.x * b.x + a.y * b.y + a.z * b.z + a.w * b.w
}

/// Rotates `v` by the unit quaternion `q = (x, y, z, w)`:
/// `t = u × v`, `v' = v + 2 (w t + u × t)`.
///
/// The factor 2 is applied once, to the sum: written as `v + w (2t) + u × (2t)`, Mesa's NIR
/// factors the common 2 out of the two last terms (`2a + 2b → 2(a + b)`), which regroups the
/// additions and rounds differently from this CPU code.
#[inline]
fn rotate(q: Vec4, v: Vec3) -> Vec3 {
    let u = q.truncate();
    let t = u.cross(v);
    v + (t * q.w + u.cross(t)) * 2.0
}

/// Skins one morphed vertex (position, normal) by its influences.
#[inline]
fn skin_vertex(
    joints: &[u16],
    weights: &[f32],
    palette: &[PaletteEntry],
    method: SkinningMethod,
    p: Vec3,
    n: Vec3,
) -> (Vec3, Vec3) {
    let mut total = 0.0f32;
    let mut pivot = usize::MAX;
    for (slot, &w) in weights.iter().enumerate() {
        if w != 0.0 {
            total += w;
            if pivot == usize::MAX || w > weights[pivot] {
                pivot = slot;
            }
        }
    }
    // Also rejects NaN totals.
    if !(total > 0.0 && total.is_finite()) {
        return (p, normalize_or_zero(n));
    }
    let inv_total = 1.0 / total;
    match method {
        SkinningMethod::Lbs => {
            let mut blend = AffineBlend::ZERO;
            for (&j, &w) in joints.iter().zip(weights) {
                if w != 0.0 {
                    blend.add_mat4(&palette[usize::from(j)].matrix, w * inv_total);
                }
            }
            (blend.apply_point(p), blend.apply_normal(n))
        }
        SkinningMethod::Dqs => {
            let pivot_real = Vec4::from(palette[usize::from(joints[pivot])].rigid.real);
            let mut scale_shear = AffineBlend::ZERO;
            let mut real = Vec4::ZERO;
            let mut dual = Vec4::ZERO;
            for (&j, &w) in joints.iter().zip(weights) {
                if w == 0.0 {
                    continue;
                }
                let entry = &palette[usize::from(j)];
                let wn = w * inv_total;
                scale_shear.add_mat3(&entry.scale_shear, wn);
                let r = Vec4::from(entry.rigid.real);
                let s = if dot4(pivot_real, r) < 0.0 { -wn } else { wn };
                real += r * s;
                dual += Vec4::from(entry.rigid.dual) * s;
            }
            // Phase 1: scale and shear, linearly blended.
            let ps = scale_shear.apply_linear(p);
            let ns = scale_shear.cofactor_normal(n);
            // Phase 2: the blended rigid motion, normalised (|r| = 1, r·d = 0).
            let len = dot4(real, real).sqrt();
            if len.is_nan() || len == 0.0 {
                return (ps, normalize_or_zero(ns));
            }
            let inv_len = 1.0 / len;
            let r = real * inv_len;
            let d = dual * inv_len;
            let d = d - r * dot4(r, d);
            let rv = r.truncate();
            let dv = d.truncate();
            // Summed as (r⃗ × d⃗ + w_r d⃗) − w_d r⃗: Mesa's NIR (lavapipe) reassociates
            // `(a·b + c·d) + e` into `(a·b + e) + c·d` when `e` is not a product, so the
            // natural order `w_r d⃗ − w_d r⃗ + r⃗ × d⃗` rounds differently on the GPU. This
            // order is left alone by that rule and gives the same value on both paths.
            let t = (rv.cross(dv) + dv * r.w - rv * d.w) * 2.0;
            (rotate(r, ps) + t, normalize_or_zero(rotate(r, ns)))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::DualQuat;
    use glam::Quat;

    fn rigid_entry(m: Mat4) -> PaletteEntry {
        PaletteEntry {
            matrix: m,
            rigid: DualQuat::from_mat4(&m),
            scale_shear: Mat3::IDENTITY,
        }
    }

    fn one_joint(count: usize, joint: u16) -> Influences {
        let mut j = [0u16; 8];
        let mut w = [0f32; 8];
        j[0] = joint;
        w[0] = 1.0;
        Influences {
            joints: vec![j; count],
            weights: vec![w; count],
            count: 4,
        }
    }

    #[test]
    fn rotate_matches_glam() {
        let q = Quat::from_axis_angle(Vec3::new(1.0, 2.0, -0.5).normalize(), 1.3);
        let v = Vec3::new(0.3, -1.0, 2.0);
        let ours = rotate(Vec4::from(q), v);
        assert!((ours - q * v).length() < 1e-6, "{ours} vs {}", q * v);
    }

    #[test]
    fn cofactor_normal_is_inverse_transpose_direction() {
        let m = Mat4::from_scale_rotation_translation(
            Vec3::new(2.0, -0.5, 3.0),
            Quat::from_rotation_y(0.7),
            Vec3::ONE,
        );
        let n = Vec3::new(0.2, 0.9, -0.4).normalize();
        let ours = AffineBlend::single(&m).apply_normal(n);
        let reference = (Mat3::from_mat4(m).inverse().transpose() * n).normalize();
        assert!((ours - reference).length() < 1e-6, "{ours} vs {reference}");
    }

    /// Skins one vertex with position, normal and tangent through the job.
    fn skin_one(
        deform: Deform,
        normal: Vec3,
        tangent: Vec4,
        targets: &[MorphTarget],
        morph_weights: &[f32],
    ) -> (Vec3, Vec4) {
        let mut out_p = [Vec3::ZERO];
        let mut out_n = [Vec3::ZERO];
        let mut out_t = [Vec4::ZERO];
        SkinJob {
            positions: &[Vec3::ZERO],
            normals: Some(&[normal]),
            targets,
            morph_weights,
            deform,
            out_positions: &mut out_p,
            out_normals: Some(&mut out_n),
            tangents: Some(&[tangent]),
            out_tangents: Some(&mut out_t),
        }
        .run()
        .unwrap();
        (out_n[0], out_t[0])
    }

    #[test]
    fn tangents_move_with_the_matrix_stay_normal_to_the_normal_and_keep_w() {
        // A sheared, non-uniformly scaled, rotated joint: the normal goes by the inverse
        // transpose, the tangent by the matrix, so the two stay perpendicular.
        let m = Mat4::from_cols_array(&[
            2.0, 0.3, 0.0, 0.0, //
            0.0, 0.5, 0.4, 0.0, //
            0.2, 0.0, 1.5, 0.0, //
            1.0, 2.0, 3.0, 1.0,
        ]) * Mat4::from_rotation_y(0.7);
        let n = Vec3::new(0.3, 0.8, 0.2).normalize();
        let t = n.cross(Vec3::X).normalize();
        let palette = [PaletteEntry::from_matrix(m), rigid_entry(Mat4::IDENTITY)];
        let influences = one_joint(1, 0);
        for method in [SkinningMethod::Lbs, SkinningMethod::Dqs] {
            let skinned = Deform::Skinned {
                influences: &influences,
                palette: &palette,
                method,
            };
            let (n2, t2) = skin_one(skinned, n, t.extend(-1.0), &[], &[]);
            assert_eq!(t2.w, -1.0, "{method:?}: handedness kept");
            assert!(
                (t2.truncate().length() - 1.0).abs() < 1e-6,
                "{method:?}: unit"
            );
            assert!(
                n2.dot(t2.truncate()).abs() < 1e-5,
                "{method:?}: {n2} ⟂ {t2}"
            );
            let expected = (Mat3::from_mat4(m) * t).normalize();
            assert!(
                (t2.truncate() - expected).length() < 1e-5,
                "{method:?}: {t2} vs {expected}"
            );
        }
        let (_, t3) = skin_one(Deform::Matrix(m), n, t.extend(1.0), &[], &[]);
        assert_eq!(t3.w, 1.0);
        assert!((t3.truncate() - (Mat3::from_mat4(m) * t).normalize()).length() < 1e-6);
    }

    #[test]
    fn tangents_morph_by_their_deltas_and_unweighted_vertices_keep_them() {
        let targets = [MorphTarget {
            positions: None,
            normals: None,
            tangents: Some(vec![Vec3::new(-1.0, 1.0, 0.0)]),
        }];
        let influences = Influences {
            joints: vec![[0; 8]],
            weights: vec![[0.0; 8]],
            count: 8,
        };
        let palette = [rigid_entry(Mat4::from_rotation_z(1.0))];
        for method in [SkinningMethod::Lbs, SkinningMethod::Dqs] {
            let deform = Deform::Skinned {
                influences: &influences,
                palette: &palette,
                method,
            };
            // (1, 0, 0) + 1 · (−1, 1, 0) = +Y; no weight, so no joint moves it.
            let (_, t) = skin_one(
                deform,
                Vec3::Z,
                Vec4::new(1.0, 0.0, 0.0, 1.0),
                &targets,
                &[1.0],
            );
            assert_eq!(t, Vec4::new(0.0, 1.0, 0.0, 1.0), "{method:?}");
        }
    }

    #[test]
    fn tangent_presence_must_match() {
        let mut out_p = [Vec3::ZERO];
        let job = SkinJob {
            positions: &[Vec3::ZERO],
            normals: None,
            targets: &[],
            morph_weights: &[],
            deform: Deform::Matrix(Mat4::IDENTITY),
            out_positions: &mut out_p,
            out_normals: None,
            tangents: Some(&[Vec4::X]),
            out_tangents: None,
        };
        assert!(matches!(
            job.validate(),
            Err(SkinError::TangentsPresence {
                input: true,
                output: false
            })
        ));
    }

    #[test]
    fn zero_weights_keep_the_morphed_bind_position() {
        let positions = [Vec3::new(1.0, 2.0, 3.0)];
        let normals = [Vec3::new(0.0, 2.0, 0.0)];
        let targets = [MorphTarget {
            tangents: None,
            positions: Some(vec![Vec3::X]),
            normals: None,
        }];
        let influences = Influences {
            joints: vec![[0; 8]],
            weights: vec![[0.0; 8]],
            count: 8,
        };
        let palette = [rigid_entry(Mat4::from_translation(Vec3::splat(5.0)))];
        for method in [SkinningMethod::Dqs, SkinningMethod::Lbs] {
            let mut out_p = [Vec3::ZERO];
            let mut out_n = [Vec3::ZERO];
            SkinJob {
                out_tangents: None,
                tangents: None,
                positions: &positions,
                normals: Some(&normals),
                targets: &targets,
                morph_weights: &[0.5],
                deform: Deform::Skinned {
                    influences: &influences,
                    palette: &palette,
                    method,
                },
                out_positions: &mut out_p,
                out_normals: Some(&mut out_n),
            }
            .run()
            .unwrap();
            assert_eq!(out_p[0], Vec3::new(1.5, 2.0, 3.0), "{method:?}");
            assert_eq!(out_n[0], Vec3::Y, "{method:?}");
        }
    }

    #[test]
    fn morph_targets_add_weighted_deltas() {
        let positions = [Vec3::ZERO, Vec3::ONE];
        let normals = [Vec3::Z, Vec3::Z];
        let targets = [
            MorphTarget {
                tangents: None,
                positions: Some(vec![Vec3::X, Vec3::Y]),
                normals: Some(vec![Vec3::X, Vec3::ZERO]),
            },
            MorphTarget {
                tangents: None,
                positions: Some(vec![Vec3::Z, Vec3::Z]),
                normals: None,
            },
        ];
        let mut out_p = [Vec3::ZERO; 2];
        let mut out_n = [Vec3::ZERO; 2];
        SkinJob {
            out_tangents: None,
            tangents: None,
            positions: &positions,
            normals: Some(&normals),
            targets: &targets,
            morph_weights: &[1.0, 0.25],
            deform: Deform::Matrix(Mat4::IDENTITY),
            out_positions: &mut out_p,
            out_normals: Some(&mut out_n),
        }
        .run()
        .unwrap();
        assert_eq!(
            out_p,
            [Vec3::new(1.0, 0.0, 0.25), Vec3::new(1.0, 2.0, 1.25)]
        );
        assert!((out_n[0] - Vec3::new(1.0, 0.0, 1.0).normalize()).length() < 1e-6);
        assert_eq!(out_n[1], Vec3::Z);
    }

    #[test]
    fn weights_are_renormalised() {
        let a = Mat4::from_translation(Vec3::X);
        let b = Mat4::from_translation(Vec3::Y);
        let palette = [rigid_entry(a), rigid_entry(b)];
        let mut j = [0u16; 8];
        j[1] = 1;
        let mut w = [0f32; 8];
        w[0] = 0.2;
        w[1] = 0.2;
        let influences = Influences {
            joints: vec![j],
            weights: vec![w],
            count: 4,
        };
        for method in [SkinningMethod::Dqs, SkinningMethod::Lbs] {
            let mut out = [Vec3::ZERO];
            SkinJob {
                out_tangents: None,
                tangents: None,
                positions: &[Vec3::ZERO],
                normals: None,
                targets: &[],
                morph_weights: &[],
                deform: Deform::Skinned {
                    influences: &influences,
                    palette: &palette,
                    method,
                },
                out_positions: &mut out,
                out_normals: None,
            }
            .run()
            .unwrap();
            assert!(
                (out[0] - Vec3::new(0.5, 0.5, 0.0)).length() < 1e-6,
                "{method:?}: {}",
                out[0]
            );
        }
    }

    #[test]
    fn an_out_of_palette_joint_is_reported_with_its_vertex_and_slot() {
        let mut influences = one_joint(3, 0);
        influences.joints[2][2] = 7;
        influences.weights[2][2] = 0.5;
        // A zero-weight slot may name any joint.
        influences.joints[1][3] = 9;
        let err = validate_influences(&influences, 2, 3).unwrap_err();
        assert_eq!(
            err,
            SkinError::JointOutOfPalette {
                vertex: 2,
                slot: 2,
                joint: 7,
                palette_len: 2
            }
        );
        influences.joints[2][2] = 1;
        validate_influences(&influences, 2, 3).expect("in range");
        // Slots past the count are not influences, whatever they hold.
        influences.count = 2;
        influences.joints[0][5] = 40;
        influences.weights[0][5] = 1.0;
        validate_influences(&influences, 2, 3).expect("slot 5 is past the count");
        influences.joints[1][1] = 2;
        influences.weights[1][1] = 0.1;
        assert_eq!(
            validate_influences(&influences, 2, 3).unwrap_err(),
            SkinError::JointOutOfPalette {
                vertex: 1,
                slot: 1,
                joint: 2,
                palette_len: 2
            }
        );
    }

    #[test]
    fn every_slot_of_every_count_is_checked_and_no_slot_past_it() {
        // The scan has loops of its own for 4 and 8 slots and a general one for the other
        // counts: each slot of each count 1 to 8, an outside joint on the last of 5 vertices.
        for count in 1..=8 {
            for slot in 0..8 {
                let mut influences = one_joint(5, 0);
                influences.count = count;
                influences.joints[4][slot] = 3;
                influences.weights[4][slot] = 0.5;
                let result = validate_influences(&influences, 3, 5);
                if slot < count {
                    assert_eq!(
                        result.unwrap_err(),
                        SkinError::JointOutOfPalette {
                            vertex: 4,
                            slot,
                            joint: 3,
                            palette_len: 3
                        },
                        "count {count}, slot {slot}"
                    );
                } else {
                    result.expect("past the count");
                }
                // A zero weight of either sign names no joint.
                influences.weights[4][slot] = -0.0;
                validate_influences(&influences, 3, 5).expect("zero weight");
            }
        }
    }

    #[test]
    fn the_largest_joint_index_is_checked_against_the_palette_length() {
        // Joints are u16: 65,535 is outside a palette of 65,535 entries and inside one of
        // 65,536 or more (the scan compares in u16 and skips palettes that long).
        for count in [4, 8, 3] {
            let mut influences = one_joint(2, 0);
            influences.count = count;
            influences.joints[1][count - 1] = u16::MAX;
            influences.weights[1][count - 1] = 0.25;
            assert_eq!(
                validate_influences(&influences, 65_535, 2).unwrap_err(),
                SkinError::JointOutOfPalette {
                    vertex: 1,
                    slot: count - 1,
                    joint: u16::MAX,
                    palette_len: 65_535
                }
            );
            for len in [65_536, 70_000] {
                validate_influences(&influences, len, 2).expect("inside");
            }
            // A NaN weight counts as nonzero, as in the kernels.
            influences.weights[1][count - 1] = f32::NAN;
            assert!(validate_influences(&influences, 1, 2).is_err());
        }
    }

    /// Every invalid setup the job rejects, one by one.
    #[test]
    fn validate_rejects_every_invalid_setup() {
        let positions = [Vec3::ZERO; 2];
        let normals = [Vec3::Z; 2];
        let palette = [rigid_entry(Mat4::IDENTITY)];
        let good = one_joint(2, 0);
        let bad_joint = one_joint(2, 1);
        let short = one_joint(1, 0);
        let mut too_many = one_joint(2, 0);
        too_many.count = 9;
        let target_short = [MorphTarget {
            tangents: None,
            positions: Some(vec![Vec3::X]),
            normals: None,
        }];
        let target_normals_short = [MorphTarget {
            tangents: None,
            positions: None,
            normals: Some(vec![Vec3::X; 3]),
        }];
        let skinned = |influences| Deform::Skinned {
            influences,
            palette: &palette,
            method: SkinningMethod::Dqs,
        };
        type Case<'a> = (
            &'a str,
            Option<&'a [Vec3]>,
            usize,
            Option<usize>,
            &'a [MorphTarget],
            &'a [f32],
            Deform<'a>,
        );
        let cases: Vec<Case> = vec![
            ("short output", None, 1, None, &[], &[], skinned(&good)),
            (
                "missing output normals",
                Some(&normals),
                2,
                None,
                &[],
                &[],
                skinned(&good),
            ),
            (
                "output normals without input",
                None,
                2,
                Some(2),
                &[],
                &[],
                skinned(&good),
            ),
            (
                "short output normals",
                Some(&normals),
                2,
                Some(1),
                &[],
                &[],
                skinned(&good),
            ),
            (
                "short input normals",
                Some(&normals[..1]),
                2,
                Some(2),
                &[],
                &[],
                skinned(&good),
            ),
            (
                "weights without targets",
                None,
                2,
                None,
                &[],
                &[1.0],
                skinned(&good),
            ),
            (
                "short target positions",
                None,
                2,
                None,
                &target_short,
                &[1.0],
                skinned(&good),
            ),
            (
                "long target normals",
                Some(&normals),
                2,
                Some(2),
                &target_normals_short,
                &[1.0],
                skinned(&good),
            ),
            (
                "joint outside palette",
                None,
                2,
                None,
                &[],
                &[],
                skinned(&bad_joint),
            ),
            ("short influences", None, 2, None, &[], &[], skinned(&short)),
            (
                "nine influences",
                None,
                2,
                None,
                &[],
                &[],
                skinned(&too_many),
            ),
        ];
        for (name, normals_in, out_len, out_normals_len, targets, weights, deform) in cases {
            let mut out_p = vec![Vec3::ZERO; out_len];
            let mut out_n = out_normals_len.map(|l| vec![Vec3::ZERO; l]);
            let mut job = SkinJob {
                out_tangents: None,
                tangents: None,
                positions: &positions,
                normals: normals_in,
                targets,
                morph_weights: weights,
                deform,
                out_positions: &mut out_p,
                out_normals: out_n.as_deref_mut(),
            };
            assert!(job.validate().is_err(), "{name} should be rejected");
            assert!(job.run().is_err(), "{name}: run must validate");
        }
        // And the valid setup passes.
        let mut out_p = [Vec3::ZERO; 2];
        let mut out_n = [Vec3::ZERO; 2];
        SkinJob {
            out_tangents: None,
            tangents: None,
            positions: &positions,
            normals: Some(&normals),
            targets: &[],
            morph_weights: &[],
            deform: skinned(&good),
            out_positions: &mut out_p,
            out_normals: Some(&mut out_n),
        }
        .run()
        .expect("valid job");
    }
}
