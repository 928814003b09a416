//! World poses and skin palettes.

use glam::{Mat3, Mat3A, Mat4, Quat, Vec3A, Vec3Swizzles, Vec4};

use crate::anim::lanes::{self, FOUR_WIDE};
use crate::anim::AnimError;
use crate::math::DualQuat;
use crate::scene::{Rig, Trs};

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
    pub locals: Vec<Trs>,
    /// World matrix per node (rig order).
    pub world: Vec<Mat4>,
    /// Morph weights per node: the node's mesh instance weights, empty when the node has no
    /// mesh or its mesh no targets.
    pub morph_weights: Vec<Vec<f32>>,
    /// Skin palette per skin, one entry per joint of that skin.
    pub palettes: Vec<Vec<PaletteEntry>>,
}

impl PaletteEntry {
    /// Splits a skinning matrix for two-phase dual-quaternion skinning.
    ///
    /// With `M3` the upper 3×3 of `m` and `t` its translation, `M3 = R · S` where `R` is the
    /// orthogonal factor of the polar decomposition (the rotation closest to `M3`) and
    /// `S = Rᵀ · M3` the symmetric stretch. When `M3` mirrors (`det < 0`) the orthogonal
    /// factor `Q` is not a rotation; `R = −Q` is used instead, so `R` stays proper and the
    /// reflection lands in `S` (`S = −P`, negative definite). A mirrored subtree thus gets
    /// one consistent `R` per joint and blends smoothly. A singular `M3` (a zero scale) has
    /// no polar rotation: `R` is then the identity and `S = M3`.
    ///
    /// `S` is snapped to the exact identity when it is within `1e-6` of it, so rigid joints
    /// are recognisable by `scale_shear == Mat3::IDENTITY`.
    ///
    /// Rigid joints take a short cut in f32: when the columns of `M3` are orthonormal to
    /// `1e-6` (lengths squared from 1, dot products from 0) and `det > 0`, `R` is read
    /// straight off `M3` and `S` is the identity (what the polar split snaps such a joint
    /// to: the tolerance keeps the stretch within half the snap distance, so every joint
    /// the short cut takes would have snapped). Its rotation differs from the f64 polar
    /// factor by f32 rounding only (at most 3.2e-7 rad measured).
    #[inline]
    #[must_use]
    pub fn from_matrix(m: Mat4) -> Self {
        let m3 = Mat3A::from_mat4(m);
        let translation = m.w_axis.truncate();
        if is_rigid_a(m3) {
            return Self {
                matrix: m,
                rigid: DualQuat::from_rotation_translation(Quat::from_mat3a(&m3), translation),
                scale_shear: Mat3::IDENTITY,
            };
        }
        Self::from_matrix_polar(m)
    }

    /// `*self = PaletteEntry::from_matrix(m)`, writing a rigid joint's fields in place
    /// (no copy of a whole entry through a temporary).
    #[inline(always)]
    fn set_from_matrix(&mut self, m: Mat4) {
        let m3 = Mat3A::from_mat4(m);
        if is_rigid_a(m3) {
            self.matrix = m;
            self.rigid =
                DualQuat::from_rotation_translation(Quat::from_mat3a(&m3), m.w_axis.truncate());
            self.scale_shear = Mat3::IDENTITY;
        } else {
            *self = Self::from_matrix_polar(m);
        }
    }

    /// [`PaletteEntry::from_matrix`] for a joint that is not rigid: the polar split (kept
    /// out of line so the rigid short cut inlines into the palette loop).
    #[inline(never)]
    fn from_matrix_polar(m: Mat4) -> Self {
        let m3 = Mat3::from_mat4(m);
        let translation = m.w_axis.truncate();
        let rotation = polar_rotation(m3);
        let mut scale_shear = Mat3::from_quat(rotation).transpose() * m3;
        if scale_shear.abs_diff_eq(Mat3::IDENTITY, 1e-6) {
            scale_shear = Mat3::IDENTITY;
        }
        Self {
            matrix: m,
            rigid: DualQuat::from_rotation_translation(rotation, translation),
            scale_shear,
        }
    }
}

/// How far from orthonormal (column lengths squared from 1, pairwise dot products from
/// 0) the upper 3×3 of a skinning matrix may be for [`PaletteEntry::from_matrix`]'s rigid
/// short cut. For `M3 = R (I + E)` with small `E` the polar stretch is `S ≈ I + ½ (E + Eᵀ)`,
/// whose entries are half the lengths-squared defects and half the dot products: this
/// tolerance keeps `S` within `5e-7` of the identity, half the `1e-6` to which the polar
/// split snaps it.
pub(crate) const RIGID_TOLERANCE: f32 = 1e-6;

/// Columns orthonormal to [`RIGID_TOLERANCE`] and a proper rotation (`det > 0`): the
/// scalar statement of the test, kept as the reference [`is_rigid_a`] is checked against.
#[cfg(test)]
fn is_rigid(m: Mat3) -> bool {
    let (x, y, z) = (m.x_axis, m.y_axis, m.z_axis);
    let off = (x.length_squared() - 1.0)
        .abs()
        .max((y.length_squared() - 1.0).abs())
        .max((z.length_squared() - 1.0).abs())
        .max(x.dot(y).abs())
        .max(y.dot(z).abs())
        .max(z.dot(x).abs());
    // `off <= tol` is false for NaN, so non-finite matrices take the general path.
    off <= RIGID_TOLERANCE && x.cross(y).dot(z) > 0.0
}

/// [`is_rigid`] on SIMD columns, the same answer for every input (the unit test
/// `simd_rigid_test_is_the_scalar_test` checks it on random, boundary and non-finite
/// matrices).
///
/// The three column lengths squared and the three pairwise dot products come from the
/// transposed matrix, one lane each, as `r₀ ∘ r₀' + r₁ ∘ r₁' + r₂ ∘ r₂'` over its rows: every
/// lane adds the same three products in the same order as the scalar `dot`, so the values
/// are bit for bit the scalar ones. The scalar test takes the maximum of the six defects
/// (`f32::max`, which drops a NaN) and compares it once; here each defect is compared on its
/// own (a NaN fails). The two differ only when some defect is NaN while others pass, and a
/// defect is NaN only when an entry is NaN (lengths squared are sums of squares, and an
/// infinite product in a dot product comes with an infinite length that fails both) — and
/// then the determinant below is NaN too, which fails both. The determinant `(x × y) · z`
/// is the scalar one's products and differences in the same order (written out with
/// swizzles so no fused multiply-add can enter).
#[inline(always)]
fn is_rigid_a(m: Mat3A) -> bool {
    let rows = m.transpose();
    let (r0, r1, r2) = (rows.x_axis, rows.y_axis, rows.z_axis);
    let lengths = r0 * r0 + r1 * r1 + r2 * r2;
    // Lanes x·y, y·z, z·x.
    let dots = r0 * r0.yzx() + r1 * r1.yzx() + r2 * r2.yzx();
    let tol = Vec3A::splat(RIGID_TOLERANCE);
    let (x, y, z) = (m.x_axis, m.y_axis, m.z_axis);
    let cross = (x.zxy() * y - x * y.zxy()).zxy();
    (lengths - Vec3A::ONE).abs().cmple(tol).all()
        && dots.abs().cmple(tol).all()
        && cross.dot(z) > 0.0
}

/// Four [`PaletteEntry::set_from_matrix`] at once, bit for bit: when all four are rigid
/// ([`rigid_four`]) their fields are written from the four-lane result, else each entry
/// takes the one-joint path.
#[inline(always)]
fn set_four_from_matrices(out: &mut [PaletteEntry], m: &[Mat4; 4]) {
    if let Some(rigid) = rigid_four(m) {
        for ((entry, m), rigid) in out.iter_mut().zip(m).zip(rigid) {
            entry.matrix = *m;
            entry.rigid = rigid;
            entry.scale_shear = Mat3::IDENTITY;
        }
    } else {
        for (entry, m) in out.iter_mut().zip(m) {
            entry.set_from_matrix(*m);
        }
    }
}

/// The rigid short cut of [`PaletteEntry::from_matrix`] for four matrices at once, one per
/// SIMD lane (structure of arrays: `mCR` holds entry row `R` of column `C` of all four):
/// `None` unless all four pass the rigid test, else their dual quaternions.
///
/// Every lane performs exactly the scalar operations of the one-joint path, in the same
/// order, so the results are the same bits: the rigid test as [`is_rigid`] (lengths
/// squared, dot products and `(x × y) · z` summed left to right, each defect compared on its
/// own as in [`is_rigid_a`]); glam's `Quat::from_mat3` with its four branches all computed
/// and the taken one selected per lane (same sums, `0.5 / sqrt`, products); glam's
/// `Quat::normalize` (`q / sqrt((x² + z²) + (y² + w²))`); and glam's SSE2 quaternion
/// product for the dual part `½ (0, t) ⊗ real`, whose sign constants are written as
/// negations (a product with ±1 is exact). The unit test
/// `four_wide_palette_is_the_one_joint_path_bit_for_bit` compares the bits.
#[inline(always)]
fn rigid_four(m: &[Mat4; 4]) -> Option<[DualQuat; 4]> {
    let [a, b, c, d] = m;
    let [m00, m01, m02, _] = lanes::transpose([a.x_axis, b.x_axis, c.x_axis, d.x_axis]);
    let [m10, m11, m12, _] = lanes::transpose([a.y_axis, b.y_axis, c.y_axis, d.y_axis]);
    let [m20, m21, m22, _] = lanes::transpose([a.z_axis, b.z_axis, c.z_axis, d.z_axis]);
    let [tx, ty, tz, _] = lanes::transpose([a.w_axis, b.w_axis, c.w_axis, d.w_axis]);
    let (zero, one) = (Vec4::ZERO, Vec4::ONE);
    let tol = Vec4::splat(RIGID_TOLERANCE);
    let near = |v: Vec4| v.abs().cmple(tol);
    let lengths = near(m00 * m00 + m01 * m01 + m02 * m02 - one)
        & near(m10 * m10 + m11 * m11 + m12 * m12 - one)
        & near(m20 * m20 + m21 * m21 + m22 * m22 - one);
    let dots = near(m00 * m10 + m01 * m11 + m02 * m12)
        & near(m10 * m20 + m11 * m21 + m12 * m22)
        & near(m20 * m00 + m21 * m01 + m22 * m02);
    let det = (m01 * m12 - m11 * m02) * m20
        + (m02 * m10 - m12 * m00) * m21
        + (m00 * m11 - m10 * m01) * m22;
    if !(lengths & dots & det.cmpgt(zero)).all() {
        return None;
    }
    // glam's `Quat::from_mat3` (DirectXMath's branches on m22, m11 - m00 and m11 + m00).
    let (dif10, sum10) = (m11 - m00, m11 + m00);
    let (omm22, opm22) = (one - m22, one + m22);
    let (low_z, low_y, low_w) = (m22.cmple(zero), dif10.cmple(zero), sum10.cmple(zero));
    let pick = |x: Vec4, y: Vec4, z: Vec4, w: Vec4| {
        Vec4::select(low_z, Vec4::select(low_y, x, y), Vec4::select(low_w, z, w))
    };
    let four = pick(omm22 - dif10, omm22 + dif10, opm22 - sum10, opm22 + sum10);
    let inv = Vec4::splat(0.5) / four.sqrt();
    let (s01, d01) = (m01 + m10, m01 - m10);
    let (s02, d20) = (m02 + m20, m20 - m02);
    let (s12, d12) = (m12 + m21, m12 - m21);
    let qx = pick(four, s01, s02, d12) * inv;
    let qy = pick(s01, four, s12, d20) * inv;
    let qz = pick(s02, s12, four, d01) * inv;
    let qw = pick(d12, d20, d01, four) * inv;
    // `DualQuat::from_rotation_translation`: the rotation normalised, then ½ (0, t) ⊗ real.
    let unit = lanes::normalize(&[qx, qy, qz, qw]);
    let dual = lanes::transpose(lanes::half_translation_product(&unit, [tx, ty, tz]));
    let real = lanes::transpose(unit);
    let lane = |real: Vec4, dual: Vec4| DualQuat {
        real: Quat::from_vec4(real),
        dual: Quat::from_vec4(dual),
    };
    Some(core::array::from_fn(|i| lane(real[i], dual[i])))
}

/// The proper rotation of the polar decomposition of `m` (see
/// [`PaletteEntry::from_matrix`]), computed in f64 with the scaled Newton iteration
/// `X ← ½ (γ X + X⁻ᵀ / γ)`, `γ = sqrt(|X⁻¹|_F / |X|_F)` (Higham), which converges
/// quadratically; a rotation is a fixed point from the first step.
fn polar_rotation(m: Mat3) -> glam::Quat {
    let mut x = m.as_dmat3();
    let det = x.determinant();
    // A relative determinant this small means a (numerically) zero scale on some axis.
    let lengths = [x.x_axis.length(), x.y_axis.length(), x.z_axis.length()];
    let scale = lengths[0] * lengths[1] * lengths[2];
    if !det.is_finite() || scale == 0.0 || det.abs() <= 1e-12 * scale {
        return glam::Quat::IDENTITY;
    }
    // Fast path, the common case of a rotation times a (non-uniform) scale along its own
    // axes: orthogonal columns make `x = Q·D` with `D` the column lengths, so `Q` (the
    // normalised columns) already is the orthogonal polar factor. Within f32 input
    // precision (1e-6) that saves the Newton iteration and its matrix inverses. The
    // columns are scaled by `1 / length` with the lengths above, which is glam's
    // `normalize` bit for bit without measuring each column twice.
    let q = glam::DMat3::from_cols(
        x.x_axis * (1.0 / lengths[0]),
        x.y_axis * (1.0 / lengths[1]),
        x.z_axis * (1.0 / lengths[2]),
    );
    let skew = q
        .x_axis
        .dot(q.y_axis)
        .abs()
        .max(q.y_axis.dot(q.z_axis).abs())
        .max(q.z_axis.dot(q.x_axis).abs());
    if skew <= 1e-6 {
        let q = if det < 0.0 { -q } else { q };
        return glam::DQuat::from_mat3(&q).normalize().as_quat();
    }
    for _ in 0..32 {
        let inv = x.inverse();
        let norm = frobenius(x);
        let inv_norm = frobenius(inv);
        let gamma = (inv_norm / norm).sqrt();
        let next = (x * gamma + inv.transpose() * (1.0 / gamma)) * 0.5;
        let change = frobenius(next - x);
        x = next;
        if change <= 1e-13 {
            break;
        }
    }
    if det < 0.0 {
        x = -x;
    }
    glam::DQuat::from_mat3(&x).normalize().as_quat()
}

fn frobenius(m: glam::DMat3) -> f64 {
    (m.x_axis.length_squared() + m.y_axis.length_squared() + m.z_axis.length_squared()).sqrt()
}

/// Computes the world matrix of every node, `world[n] = world[parent] · local[n]`, in one
/// pass (parents precede children). A node's local matrix is its `rest_matrix` when it has
/// one and is not animated, else its TRS.
pub struct WorldJob<'a> {
    /// The rig.
    pub rig: &'a Rig,
    /// Local transform per node.
    pub locals: &'a [Trs],
    /// Per node: animated (then the TRS wins over a `rest_matrix`).
    pub animated: &'a [bool],
    /// Output world matrix per node.
    pub world: &'a mut [Mat4],
}

impl WorldJob<'_> {
    /// Checks buffer lengths and that every parent precedes its child.
    pub fn validate(&self) -> Result<(), AnimError> {
        let n = self.rig.nodes.len();
        for (what, len) in [
            ("world job locals", self.locals.len()),
            ("world job animated flags", self.animated.len()),
            ("world job output", self.world.len()),
        ] {
            if len != n {
                return Err(AnimError::BufferLength {
                    what,
                    expected: n,
                    actual: len,
                });
            }
        }
        for (node, data) in self.rig.nodes.iter().enumerate() {
            if let Some(parent) = data.parent.filter(|&p| p >= node) {
                return Err(AnimError::NodeOrder { node, parent });
            }
        }
        Ok(())
    }

    /// Validates, then computes the world matrices: first every node's TRS matrix into
    /// `world` (four nodes at a time on x86 with SSE2 and without `fma`), then in
    /// rig order the `rest_matrix` where it applies and the product with the parent's
    /// world matrix, final by then since parents precede children.
    pub fn run(&mut self) -> Result<(), AnimError> {
        self.validate()?;
        lanes::wide(
            #[inline(always)]
            || self.compute(),
        );
        Ok(())
    }

    /// [`WorldJob::run`] after validation (inlined into [`lanes::wide`]).
    #[inline(always)]
    fn compute(&mut self) {
        let mut first = 0;
        if FOUR_WIDE {
            for (out, locals) in self
                .world
                .chunks_exact_mut(4)
                .zip(self.locals.chunks_exact(4))
            {
                trs_matrices_four(out, locals);
                first += 4;
            }
        }
        for (out, local) in self.world[first..].iter_mut().zip(&self.locals[first..]) {
            *out = local.to_mat4();
        }
        for (n, node) in self.rig.nodes.iter().enumerate() {
            if let Some(m) = node.rest_matrix {
                if !self.animated[n] {
                    self.world[n] = m;
                }
            }
            if let Some(p) = node.parent {
                self.world[n] = self.world[p] * self.world[n];
            }
        }
    }
}

/// `Trs::to_mat4` of four nodes at once, one per SIMD lane, bit for bit: glam's
/// `Mat4::from_scale_rotation_translation` (its quaternion-to-axes sums and products in
/// the same order, every column scaled including its `0` row, translation column
/// `(t, 1)`). The unit test `four_wide_world_is_the_one_node_path_bit_for_bit` compares
/// the bits.
#[inline(always)]
fn trs_matrices_four(out: &mut [Mat4], locals: &[Trs]) {
    let [x, y, z, w] = lanes::transpose(core::array::from_fn(|i| locals[i].rotation.into()));
    let [sx, sy, sz, _] = lanes::transpose(core::array::from_fn(|i| locals[i].scale.extend(0.0)));
    let (x2, y2, z2) = (x + x, y + y, z + z);
    let (xx, xy, xz) = (x * x2, x * y2, x * z2);
    let (yy, yz, zz) = (y * y2, y * z2, z * z2);
    let (wx, wy, wz) = (w * x2, w * y2, w * z2);
    let (one, zero) = (Vec4::ONE, Vec4::ZERO);
    let x_axis = lanes::transpose([
        (one - (yy + zz)) * sx,
        (xy + wz) * sx,
        (xz - wy) * sx,
        zero * sx,
    ]);
    let y_axis = lanes::transpose([
        (xy - wz) * sy,
        (one - (xx + zz)) * sy,
        (yz + wx) * sy,
        zero * sy,
    ]);
    let z_axis = lanes::transpose([
        (xz + wy) * sz,
        (yz - wx) * sz,
        (one - (xx + yy)) * sz,
        zero * sz,
    ]);
    for (i, (o, l)) in out.iter_mut().zip(locals).enumerate() {
        *o = Mat4::from_cols(x_axis[i], y_axis[i], z_axis[i], l.translation.extend(1.0));
    }
}

/// Computes the skin palette of every skin: `joint world × inverse bind` per joint, split
/// with [`PaletteEntry::from_matrix`]. Following glTF, the transform of the node that
/// instances the skinned mesh does not apply: skinned vertices land in world space through
/// the joints alone.
pub struct PaletteJob<'a> {
    /// The rig.
    pub rig: &'a Rig,
    /// World matrix per node (from [`WorldJob`]).
    pub world: &'a [Mat4],
    /// Output: one palette per skin, each with one entry per joint.
    pub palettes: &'a mut [Vec<PaletteEntry>],
}

impl PaletteJob<'_> {
    /// Checks buffer lengths and every skin's joints and inverse bind matrices.
    pub fn validate(&self) -> Result<(), AnimError> {
        let rig = self.rig;
        if self.world.len() != rig.nodes.len() {
            return Err(AnimError::BufferLength {
                what: "palette job world matrices",
                expected: rig.nodes.len(),
                actual: self.world.len(),
            });
        }
        if self.palettes.len() != rig.skins.len() {
            return Err(AnimError::BufferLength {
                what: "palette job skins",
                expected: rig.skins.len(),
                actual: self.palettes.len(),
            });
        }
        for (skin, (data, palette)) in rig.skins.iter().zip(self.palettes.iter()).enumerate() {
            validate_skin(rig, skin)?;
            if palette.len() != data.joints.len() {
                return Err(AnimError::BufferLength {
                    what: "palette job palette",
                    expected: data.joints.len(),
                    actual: palette.len(),
                });
            }
        }
        Ok(())
    }

    /// Validates, then computes every palette.
    pub fn run(&mut self) -> Result<(), AnimError> {
        self.validate()?;
        lanes::wide(
            #[inline(always)]
            || self.compute(),
        );
        Ok(())
    }

    /// [`PaletteJob::run`] after validation (inlined into [`lanes::wide`]).
    #[inline(always)]
    fn compute(&mut self) {
        for (skin, palette) in self.rig.skins.iter().zip(self.palettes.iter_mut()) {
            let (joints, inverse_bind) = (&skin.joints[..palette.len()], &skin.inverse_bind);
            let mut done = 0;
            if FOUR_WIDE {
                for ((four, j), ibm) in palette
                    .chunks_exact_mut(4)
                    .zip(joints.chunks_exact(4))
                    .zip(inverse_bind.chunks_exact(4))
                {
                    let m = [
                        self.world[j[0]] * ibm[0],
                        self.world[j[1]] * ibm[1],
                        self.world[j[2]] * ibm[2],
                        self.world[j[3]] * ibm[3],
                    ];
                    set_four_from_matrices(four, &m);
                    done += 4;
                }
            }
            for ((entry, &joint), ibm) in palette[done..]
                .iter_mut()
                .zip(&joints[done..])
                .zip(&inverse_bind[done..])
            {
                entry.set_from_matrix(self.world[joint] * *ibm);
            }
        }
    }
}

/// Checks that skin `skin` names existing joints, each with an inverse bind matrix.
pub(crate) fn validate_skin(rig: &Rig, skin: usize) -> Result<(), AnimError> {
    let data = &rig.skins[skin];
    for (slot, &node) in data.joints.iter().enumerate() {
        if node >= rig.nodes.len() || slot >= data.inverse_bind.len() {
            return Err(AnimError::SkinJoint {
                skin,
                slot,
                node,
                nodes: rig.nodes.len(),
                inverse_bind: data.inverse_bind.len(),
            });
        }
    }
    Ok(())
}

impl Default for PaletteEntry {
    /// The identity transform.
    fn default() -> Self {
        Self {
            matrix: Mat4::IDENTITY,
            rigid: DualQuat::IDENTITY,
            scale_shear: Mat3::IDENTITY,
        }
    }
}

impl FramePose {
    /// A frame pose sized for `rig`, holding its rest pose's locals (world and palettes are
    /// identity until evaluated).
    #[must_use]
    pub fn sized_for(rig: &Rig) -> Self {
        Self {
            locals: rig.rest_pose(),
            world: vec![Mat4::IDENTITY; rig.nodes.len()],
            morph_weights: (0..rig.nodes.len())
                .map(|n| vec![0.0; crate::anim::sample::morph_count(rig, n)])
                .collect(),
            palettes: rig
                .skins
                .iter()
                .map(|s| vec![PaletteEntry::default(); s.joints.len()])
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Quat, Vec3};

    fn reconstructs(m: Mat4) -> PaletteEntry {
        let e = PaletteEntry::from_matrix(m);
        let r = Mat3::from_quat(e.rigid.rotation());
        assert!(
            (r.determinant() - 1.0).abs() < 1e-5,
            "rigid part must be a proper rotation"
        );
        assert!(e.rigid.is_normalized(), "rigid part must be a unit DQ");
        for p in [
            Vec3::new(0.3, -1.2, 2.0),
            Vec3::X,
            Vec3::new(-4.0, 0.5, 0.1),
        ] {
            let via_split = e.rigid.transform_point(e.scale_shear * p);
            let direct = m.transform_point3(p);
            assert!(
                via_split.abs_diff_eq(direct, 1e-4 * (1.0 + direct.length())),
                "rigid(S p) = {via_split} but M p = {direct}"
            );
        }
        e
    }

    #[test]
    fn rigid_matrix_has_identity_scale_shear() {
        let q = Quat::from_euler(glam::EulerRot::XYZ, 0.3, -1.1, 2.0);
        let m = Mat4::from_rotation_translation(q, Vec3::new(1.0, 2.0, 3.0));
        let e = reconstructs(m);
        assert_eq!(e.scale_shear, Mat3::IDENTITY);
        assert!(crate::math::rotation_distance(e.rigid.rotation(), q) < 1e-5);
    }

    #[test]
    fn rigid_short_cut_agrees_with_the_polar_split() {
        // Rotations (about random axes, up to 180°) times translations: the short cut and
        // the f64 polar factor agree to f32 rounding, and both snap S to the identity.
        let mut rng = crate::test_rng::Xorshift::new(0x9e37_79b9_7f4a_7c15);
        let mut rand = move || rng.unit();
        let (mut worst, mut short_cuts) = (0.0f32, 0);
        for _ in 0..2000 {
            let axis = Vec3::new(rand() - 0.5, rand() - 0.5, rand() - 0.5).normalize_or(Vec3::Z);
            let q = Quat::from_axis_angle(axis, rand() * core::f32::consts::PI);
            let m = Mat4::from_rotation_translation(q, Vec3::new(rand(), -rand(), 3.0 * rand()));
            // An f32 rotation matrix is orthonormal to a few 1e-7, now and then beyond the
            // tolerance: those take the polar split, which snaps them alike.
            short_cuts += usize::from(is_rigid(Mat3::from_mat4(m)));
            let e = reconstructs(m);
            assert_eq!(e.scale_shear, Mat3::IDENTITY);
            let polar = polar_rotation(Mat3::from_mat4(m));
            worst = worst.max(crate::math::rotation_distance(e.rigid.rotation(), polar));
            assert!(e.rigid.translation().abs_diff_eq(m.w_axis.truncate(), 1e-5));
        }
        assert!(worst < 1e-6, "short cut vs polar factor: {worst:e} rad");
        assert!(
            short_cuts >= 1500,
            "only {short_cuts} of 2000 rotations took the short cut"
        );
        eprintln!("rigid short cut: {short_cuts} of 2000, {worst:e} rad from the polar factor");
        // Just outside the tolerance (a scale of 1 + 1e-6), a mirror and NaN are not rigid.
        let scaled = Mat3::from_diagonal(Vec3::new(1.0 + 1e-6, 1.0, 1.0));
        assert!(!is_rigid(scaled));
        assert!(!is_rigid(Mat3::from_diagonal(Vec3::new(-1.0, 1.0, 1.0))));
        assert!(!is_rigid(Mat3::from_diagonal(Vec3::new(
            f32::NAN,
            1.0,
            1.0
        ))));
    }

    #[test]
    fn simd_rigid_test_is_the_scalar_test() {
        // Rotations, rotations scaled or sheared by a few multiples of the tolerance either
        // side of it, mirrors, singular, huge and non-finite matrices: the SIMD test gives
        // the scalar test's answer on every one, and both answers occur.
        let mut rng = crate::test_rng::Xorshift::new(0x2545_f491_4f6c_dd1d);
        let mut rand = move || rng.unit();
        let mut cases = Vec::new();
        for k in 0..4000 {
            let axis = Vec3::new(rand() - 0.5, rand() - 0.5, rand() - 0.5).normalize_or(Vec3::Z);
            let q = Quat::from_axis_angle(axis, rand() * 2.0 * core::f32::consts::PI);
            let r = Mat3::from_quat(q);
            // Defects from 0 to 2.5 × the tolerance, on one axis or as a shear.
            let e = (k % 11) as f32 * 0.25 * RIGID_TOLERANCE;
            let d = match k % 4 {
                0 => Mat3::IDENTITY,
                1 => Mat3::from_diagonal(Vec3::new(1.0 + e, 1.0, 1.0 - e)),
                2 => Mat3::from_cols(Vec3::X, Vec3::new(e, 1.0, 0.0), Vec3::Z),
                _ => Mat3::from_diagonal(Vec3::new(1.0, 1.0, -1.0)),
            };
            cases.push(r * d);
        }
        let specials = [
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            0.0,
            -0.0,
            1e20,
            1e-30,
        ];
        for (i, &v) in specials.iter().enumerate() {
            for entry in 0..9 {
                let mut a = Mat3::from_quat(Quat::from_rotation_y(0.3 * i as f32)).to_cols_array();
                a[entry] = v;
                cases.push(Mat3::from_cols_array(&a));
            }
            cases.push(Mat3::from_diagonal(Vec3::splat(v)));
        }
        cases.push(Mat3::ZERO);
        let mut rigid = 0;
        for m in &cases {
            let scalar = is_rigid(*m);
            assert_eq!(is_rigid_a(Mat3A::from(*m)), scalar, "{m:?}");
            rigid += usize::from(scalar);
        }
        assert!(
            rigid > 500 && rigid < cases.len() - 500,
            "{rigid} of {}",
            cases.len()
        );
    }

    #[test]
    fn four_wide_palette_is_the_one_joint_path_bit_for_bit() {
        // Groups of four rigid matrices (any rotation, every branch of `from_mat3`), groups
        // with one scaled, sheared, mirrored or non-finite member, and rigid matrices just
        // inside and outside the tolerance: four at a time gives the one-joint path's bits.
        let mut rng = crate::test_rng::Xorshift::new(0x9e37_79b9_7f4a_7c15);
        let mut rand = move || rng.unit();
        let mut four_wide = 0;
        for group in 0..3000 {
            let m: [Mat4; 4] = core::array::from_fn(|i| {
                let axis =
                    Vec3::new(rand() - 0.5, rand() - 0.5, rand() - 0.5).normalize_or(Vec3::Z);
                let q = Quat::from_axis_angle(axis, rand() * 2.0 * core::f32::consts::PI);
                let t = Vec3::new(rand() - 0.5, rand() * 4.0, -rand()) * 10.0;
                let rigid = Mat4::from_rotation_translation(q, t);
                match (group % 7, i) {
                    (1, 2) => rigid * Mat4::from_scale(Vec3::new(1.0, 1.3, 1.0)),
                    (2, 0) => rigid * Mat4::from_scale(Vec3::new(1.0, 1.0, -1.0)),
                    (3, 3) => rigid * Mat4::from_scale(Vec3::splat(1.0 + 0.9e-6)),
                    (4, 1) => {
                        let mut a = rigid.to_cols_array();
                        a[5] = f32::NAN;
                        Mat4::from_cols_array(&a)
                    }
                    (5, _) => Mat4::from_rotation_translation(
                        Quat::from_rotation_x(i as f32 * 0.5 * core::f32::consts::PI),
                        t,
                    ),
                    _ => rigid,
                }
            });
            let expected: Vec<PaletteEntry> =
                m.iter().map(|&m| PaletteEntry::from_matrix(m)).collect();
            let mut got = [PaletteEntry::default(); 4];
            set_four_from_matrices(&mut got, &m);
            four_wide += usize::from(rigid_four(&m).is_some());
            for (g, e) in got.iter().zip(&expected) {
                let bits = crate::anim::test_rigs::palette_entry_bits;
                assert_eq!(bits(g), bits(e), "group {group}: {m:?}");
            }
        }
        if FOUR_WIDE {
            assert!(
                four_wide > 1000,
                "only {four_wide} of 3000 groups went four wide"
            );
        }
    }

    #[test]
    fn four_wide_world_is_the_one_node_path_bit_for_bit() {
        // Random TRS (negative and zero scales among them), a rest matrix on animated and
        // not animated nodes: the world pass gives the one-node `world[parent] · local`
        // bits, and the tail that does not fill four lanes too.
        let mut rig = crate::anim::test_rigs::chain(41);
        let mut rng = crate::test_rng::Xorshift::new(0x6a09_e667_f3bc_c909);
        let mut rand = move || rng.centred();
        let shear = Mat4::from_cols_array(&[
            1.0, 0.0, 0.0, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0,
        ]);
        rig.nodes[6].rest_matrix = Some(shear);
        rig.nodes[9].rest_matrix = Some(shear);
        let mut locals = rig.rest_pose();
        for (n, l) in locals.iter_mut().enumerate() {
            let axis = Vec3::new(rand(), rand(), rand()).normalize_or(Vec3::Y);
            l.rotation = Quat::from_axis_angle(axis, 7.0 * rand());
            l.translation = Vec3::new(rand(), rand(), rand()) * 3.0;
            l.scale = match n % 6 {
                0 => Vec3::ONE,
                1 => Vec3::new(-1.0, 1.0, 2.0),
                2 => Vec3::new(0.0, 1.0, 1.0),
                _ => Vec3::new(1.0 + rand(), 1.0 + rand(), 1.0 + rand()),
            };
        }
        let mut animated = vec![true; rig.nodes.len()];
        animated[9] = false;
        let mut world = vec![Mat4::IDENTITY; rig.nodes.len()];
        WorldJob {
            rig: &rig,
            locals: &locals,
            animated: &animated,
            world: &mut world,
        }
        .run()
        .unwrap();
        let mut expected: Vec<Mat4> = Vec::new();
        for (n, node) in rig.nodes.iter().enumerate() {
            let local = match node.rest_matrix {
                Some(m) if !animated[n] => m,
                _ => locals[n].to_mat4(),
            };
            let e = match node.parent {
                Some(p) => expected[p] * local,
                None => local,
            };
            expected.push(e);
        }
        assert_eq!(world[9], world[8] * shear);
        for (n, (w, e)) in world.iter().zip(&expected).enumerate() {
            assert_eq!(
                w.to_cols_array().map(f32::to_bits),
                e.to_cols_array().map(f32::to_bits),
                "node {n}"
            );
        }
    }

    #[test]
    fn scaled_matrix_keeps_rotation_and_symmetric_stretch() {
        let q = Quat::from_axis_angle(Vec3::new(1.0, 2.0, -0.5).normalize(), 0.9);
        let m = Mat4::from_scale_rotation_translation(Vec3::new(2.0, 0.5, 1.5), q, Vec3::Y);
        let e = reconstructs(m);
        // M3 = R diag(s): the polar stretch is S = diag(s) and R = q.
        assert!(crate::math::rotation_distance(e.rigid.rotation(), q) < 1e-5);
        assert!(e
            .scale_shear
            .abs_diff_eq(Mat3::from_diagonal(Vec3::new(2.0, 0.5, 1.5)), 1e-4));
    }

    #[test]
    fn sheared_and_mirrored_matrices_split_with_proper_rotation() {
        let shear = Mat4::from_cols_array(&[
            1.0, 0.4, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.3, 0.0, 1.0, 0.0, 0.5, 0.0, -1.0, 1.0,
        ]);
        let e = reconstructs(shear);
        assert!(e.scale_shear.abs_diff_eq(e.scale_shear.transpose(), 1e-5));
        let mirror = Mat4::from_scale_rotation_translation(
            Vec3::new(-1.0, 1.0, 1.0),
            Quat::from_rotation_y(0.4),
            Vec3::ZERO,
        );
        let e = reconstructs(mirror);
        assert!(e.scale_shear.determinant() < 0.0, "reflection belongs in S");
    }

    #[test]
    fn zero_scale_gives_identity_rotation() {
        let m = Mat4::from_scale_rotation_translation(
            Vec3::new(0.0, 1.0, 1.0),
            Quat::IDENTITY,
            Vec3::X,
        );
        let e = PaletteEntry::from_matrix(m);
        assert_eq!(e.rigid.rotation(), Quat::IDENTITY);
        assert!(e.rigid.translation().abs_diff_eq(Vec3::X, 1e-6));
        assert_eq!(e.scale_shear, Mat3::from_mat4(m));
    }

    #[test]
    fn world_and_palette_of_chain_rest_pose_are_identity_palettes() {
        let rig = crate::anim::test_rigs::chain(3);
        let mut world = vec![Mat4::IDENTITY; rig.nodes.len()];
        let animated = vec![false; rig.nodes.len()];
        let locals = rig.rest_pose();
        WorldJob {
            rig: &rig,
            locals: &locals,
            animated: &animated,
            world: &mut world,
        }
        .run()
        .unwrap();
        assert!(world[3]
            .w_axis
            .truncate()
            .abs_diff_eq(Vec3::new(0.0, 3.0, 2.0), 1e-6));
        let mut palettes = vec![vec![PaletteEntry::default(); 3]];
        PaletteJob {
            rig: &rig,
            world: &world,
            palettes: &mut palettes,
        }
        .run()
        .unwrap();
        for e in &palettes[0] {
            assert!(e.matrix.abs_diff_eq(Mat4::IDENTITY, 1e-5));
            assert_eq!(e.scale_shear, Mat3::IDENTITY);
        }
    }

    #[test]
    fn rest_matrix_applies_only_while_not_animated() {
        let mut rig = crate::anim::test_rigs::chain(1);
        let shear = Mat4::from_cols_array(&[
            1.0, 0.0, 0.0, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 1.0,
        ]);
        rig.nodes[1].rest_matrix = Some(shear);
        let locals = rig.rest_pose();
        let mut world = vec![Mat4::IDENTITY; 2];
        for (animated, expected) in [(false, shear), (true, locals[1].to_mat4())] {
            WorldJob {
                rig: &rig,
                locals: &locals,
                animated: &[false, animated],
                world: &mut world,
            }
            .run()
            .unwrap();
            assert_eq!(world[1], world[0] * expected, "animated = {animated}");
        }
    }

    #[test]
    fn jobs_reject_bad_buffers_and_skins() {
        let mut rig = crate::anim::test_rigs::chain(2);
        let locals = rig.rest_pose();
        let animated = vec![false; rig.nodes.len()];
        let mut short = vec![Mat4::IDENTITY; 1];
        let job = WorldJob {
            rig: &rig,
            locals: &locals,
            animated: &animated,
            world: &mut short,
        };
        assert!(matches!(
            job.validate(),
            Err(AnimError::BufferLength { .. })
        ));
        let world = vec![Mat4::IDENTITY; rig.nodes.len()];
        let mut palettes = vec![vec![PaletteEntry::default(); 2]];
        rig.skins[0].joints[1] = 99;
        let job = PaletteJob {
            rig: &rig,
            world: &world,
            palettes: &mut palettes,
        };
        assert!(matches!(
            job.validate(),
            Err(AnimError::SkinJoint {
                skin: 0,
                slot: 1,
                node: 99,
                ..
            })
        ));
        rig.skins[0].joints[1] = 2;
        rig.nodes[1].parent = Some(2);
        let job = WorldJob {
            rig: &rig,
            locals: &locals,
            animated: &animated,
            world: &mut [Mat4::IDENTITY; 3],
        };
        assert!(matches!(
            job.validate(),
            Err(AnimError::NodeOrder { node: 1, parent: 2 })
        ));
    }
}
