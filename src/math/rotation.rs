//! Rotations: angle-axis, quaternion and matrix, and the maps between them.
//!
//! Every conversion is computed in f64 (glam's `DQuat`/`DMat3`) and rounded once at the end,
//! so the f32 results carry only the final rounding. The f64 functions are public too; the
//! conversions of [`convert`](mod@super::convert) chain them without intermediate rounding.
//!
//! What is glam's and what is ours:
//! - glam's Hamilton product (`Quat * Quat`), conjugate, and `Quat * Vec3` are used as they
//!   are (the tests below check them against the written-out formulas).
//! - Matrix → quaternion is ours ([`mat3_to_quat_f64`]): the classic branch on the largest of
//!   `trace, R₀₀, R₁₁, R₂₂`, in f64, tolerant of a matrix that is a rotation only within
//!   rounding. glam's `Quat::from_mat3` branches on signs rather than on the largest term and
//!   runs in f32; the tests measure it within 1e-6 rad of ours on rotation matrices, but
//!   ours keeps the f64 chain unbroken.
//! - Quaternion → matrix is ours ([`quat_to_mat3_f64`]) because glam's `Mat3::from_quat`
//!   expects a unit quaternion; ours divides by `|q|²`, so a non-unit quaternion gives the
//!   rotation it represents.
//! - Slerp on the short path is glam's `Quat::slerp` (after normalising the inputs): the
//!   tests measure it within 2e-7 rad of the exact answer. The long path is ours
//!   ([`slerp_long`]): glam's `slerp_long` keeps the input signs instead of taking the long
//!   way round.

use glam::{DMat3, DQuat, DVec3, Mat3, Quat, Vec3};

use super::canonical::needs_sign_flip;
use super::se3::{so3_exp_f64, so3_log_f64};

/// Reads element `(row, col)` of a column-major glam matrix.
#[inline]
pub(crate) fn el(m: &DMat3, row: usize, col: usize) -> f64 {
    m.col(col)[row]
}

/// Builds a matrix from its rows (row-major reading order).
#[must_use]
pub fn dmat3_from_rows(rows: [[f64; 3]; 3]) -> DMat3 {
    DMat3::from_cols(
        DVec3::new(rows[0][0], rows[1][0], rows[2][0]),
        DVec3::new(rows[0][1], rows[1][1], rows[2][1]),
        DVec3::new(rows[0][2], rows[1][2], rows[2][2]),
    )
}

/// The matrix's rows (row-major reading order).
#[must_use]
pub fn dmat3_to_rows(m: &DMat3) -> [[f64; 3]; 3] {
    let mut rows = [[0.0; 3]; 3];
    for (r, row) in rows.iter_mut().enumerate() {
        for (c, value) in row.iter_mut().enumerate() {
            *value = el(m, r, c);
        }
    }
    rows
}

/// The representative of `q`'s rotation with `w ≥ 0`. At `w = 0` (a half turn, where both
/// signs have `w = 0`) the first nonzero of `x, y, z` is made positive, so `q` and `−q`
/// always give the same result.
#[must_use]
pub fn canonical_quat_f64(q: DQuat) -> DQuat {
    if needs_sign_flip([q.w, q.x, q.y, q.z]) {
        -q
    } else {
        q
    }
}

/// [`canonical_quat_f64`] in f32.
#[inline]
#[must_use]
pub fn canonical_quat(q: Quat) -> Quat {
    canonical_quat_f64(q.as_dquat()).as_quat()
}

/// The unit quaternion of the rotation `q` represents (`q / |q|`); `None` when `|q|` is zero
/// or not finite, where `q` represents no rotation.
#[must_use]
pub fn unit_quat_f64(q: DQuat) -> Option<DQuat> {
    let n = q.length();
    if n > 0.0 && n.is_finite() {
        Some(q * (1.0 / n))
    } else {
        None
    }
}

/// The inverse `q⁻¹ = q* / |q|²` (for a unit quaternion, its conjugate). A zero quaternion
/// has no inverse and gives zero.
#[must_use]
pub fn quat_inverse(q: Quat) -> Quat {
    let n2 = q.as_dquat().length_squared();
    if n2 == 0.0 || !n2.is_finite() {
        return Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
    }
    (q.as_dquat().conjugate() * (1.0 / n2)).as_quat()
}

/// The rotation matrix of the rotation `q` represents: `R = (1/|q|²)·(…)`, so `q` need not
/// be unit. A zero or non-finite quaternion gives the identity (callers that must reject it
/// check [`unit_quat_f64`] first, as the conversions do).
#[must_use]
pub fn quat_to_mat3_f64(q: DQuat) -> DMat3 {
    let n2 = q.length_squared();
    if n2 == 0.0 || !n2.is_finite() {
        return DMat3::IDENTITY;
    }
    let s = 2.0 / n2;
    let (w, x, y, z) = (q.w, q.x, q.y, q.z);
    dmat3_from_rows([
        [
            1.0 - s * (y * y + z * z),
            s * (x * y - w * z),
            s * (x * z + w * y),
        ],
        [
            s * (x * y + w * z),
            1.0 - s * (x * x + z * z),
            s * (y * z - w * x),
        ],
        [
            s * (x * z - w * y),
            s * (y * z + w * x),
            1.0 - s * (x * x + y * y),
        ],
    ])
}

/// [`quat_to_mat3_f64`] in f32.
#[inline]
#[must_use]
pub fn quat_to_mat3(q: Quat) -> Mat3 {
    quat_to_mat3_f64(q.as_dquat()).as_mat3()
}

/// The unit quaternion (canonical, `w ≥ 0`) of a rotation matrix.
///
/// Of `4w² = 1 + tr R`, `4x² = 1 + R₀₀ − R₁₁ − R₂₂`, `4y²`, `4z²` the largest is taken
/// from its square root; the other three components come from the off-diagonal sums and
/// differences divided by it. The divisor is then at least ½, so no component loses digits,
/// including at 180° where `w` (and `R − Rᵀ`) vanish. For a matrix that is a rotation only
/// approximately the result is normalised, giving a rotation close to it.
#[must_use]
pub fn mat3_to_quat_f64(m: &DMat3) -> DQuat {
    let r = |row, col| el(m, row, col);
    let (m00, m11, m22) = (r(0, 0), r(1, 1), r(2, 2));
    let trace = m00 + m11 + m22;
    let q = if trace >= m00 && trace >= m11 && trace >= m22 {
        let w2 = 0.5 * (1.0 + trace).max(0.0).sqrt();
        let k = 0.25 / w2;
        DQuat::from_xyzw(
            (r(2, 1) - r(1, 2)) * k,
            (r(0, 2) - r(2, 0)) * k,
            (r(1, 0) - r(0, 1)) * k,
            w2,
        )
    } else if m00 >= m11 && m00 >= m22 {
        let x = 0.5 * (1.0 + m00 - m11 - m22).max(0.0).sqrt();
        let k = 0.25 / x;
        DQuat::from_xyzw(
            x,
            (r(1, 0) + r(0, 1)) * k,
            (r(0, 2) + r(2, 0)) * k,
            (r(2, 1) - r(1, 2)) * k,
        )
    } else if m11 >= m22 {
        let y = 0.5 * (1.0 - m00 + m11 - m22).max(0.0).sqrt();
        let k = 0.25 / y;
        DQuat::from_xyzw(
            (r(1, 0) + r(0, 1)) * k,
            y,
            (r(2, 1) + r(1, 2)) * k,
            (r(0, 2) - r(2, 0)) * k,
        )
    } else {
        let z = 0.5 * (1.0 - m00 - m11 + m22).max(0.0).sqrt();
        let k = 0.25 / z;
        DQuat::from_xyzw(
            (r(0, 2) + r(2, 0)) * k,
            (r(2, 1) + r(1, 2)) * k,
            z,
            (r(1, 0) - r(0, 1)) * k,
        )
    };
    canonical_quat_f64(unit_quat_f64(q).unwrap_or(DQuat::IDENTITY))
}

/// [`mat3_to_quat_f64`] in f32.
#[inline]
#[must_use]
pub fn mat3_to_quat(m: Mat3) -> Quat {
    mat3_to_quat_f64(&m.as_dmat3()).as_quat()
}

/// The rotation vector `ω = θ ê` of `q`, `θ ∈ [0, π]` (log of SO(3)); `q` need not be unit.
/// See [`so3_log`](super::so3_log) for the sign choice at exactly 180°.
#[inline]
#[must_use]
pub fn quat_to_axis_angle(q: Quat) -> Vec3 {
    so3_log_f64(q.as_dquat()).as_vec3()
}

/// The rotation matrix `exp(ω^)` (Rodrigues), through the quaternion in f64.
#[must_use]
pub fn axis_angle_to_mat3_f64(omega: DVec3) -> DMat3 {
    quat_to_mat3_f64(so3_exp_f64(omega))
}

/// [`axis_angle_to_mat3_f64`] in f32.
#[inline]
#[must_use]
pub fn axis_angle_to_mat3(omega: Vec3) -> Mat3 {
    axis_angle_to_mat3_f64(omega.as_dvec3()).as_mat3()
}

/// The rotation vector of a rotation matrix, `θ ∈ [0, π]` (log of SO(3)).
///
/// Goes through [`mat3_to_quat_f64`] rather than `θ = acos((tr R − 1)/2)` and
/// `ê = vee(R − Rᵀ)/(2 sin θ)`: those lose all digits of the angle near 0 and of the axis
/// near π. At π the axis found this way is the null vector of `R − I` (the largest column of
/// `R + I`, in effect), with the sign rule of [`so3_log`](super::so3_log).
#[must_use]
pub fn mat3_to_axis_angle_f64(m: &DMat3) -> DVec3 {
    so3_log_f64(mat3_to_quat_f64(m))
}

/// [`mat3_to_axis_angle_f64`] in f32.
#[inline]
#[must_use]
pub fn mat3_to_axis_angle(m: Mat3) -> Vec3 {
    mat3_to_axis_angle_f64(&m.as_dmat3()).as_vec3()
}

/// `q^t` for a quaternion of any sign, keeping its sign: `(cos tφ, sin tφ n)` with
/// `φ = atan2(|v|, w) ∈ [0, π]`. For `q = −1` (a full turn, axis undefined) the axis is +X.
fn unit_quat_pow(q: DQuat, t: f64) -> DQuat {
    let v = DVec3::new(q.x, q.y, q.z);
    let s = v.length();
    let phi = s.atan2(q.w);
    let axis = if s > 0.0 { v / s } else { DVec3::X };
    let (sin, cos) = (t * phi).sin_cos();
    let u = axis * sin;
    DQuat::from_xyzw(u.x, u.y, u.z, cos)
}

/// Spherical linear interpolation on the short path: `a (a* b')^t`, `b' = ±b` with
/// `a · b' ≥ 0`.
///
/// Sign choice: `b` is negated when `a · b < 0`, so the rotation turns by the smaller angle
/// (≤ 180°) and `q`, `−q` inputs give the same rotations. At `t = 1` the result is that
/// sign-aligned `b'` (so possibly `−b`). At exactly 180° apart (`a · b = 0`) both ways are
/// equally short; the path through `b` as given is taken. Inputs need not be unit (they are
/// normalised; a zero quaternion counts as the identity).
///
/// This is glam's `Quat::slerp` after normalising: the tests measure it within 1e-7 rad of
/// the exact f64 answer (2e-7 rad) from 1e-6 to π rad apart, so it is reused.
#[must_use]
pub fn slerp(a: Quat, b: Quat, t: f32) -> Quat {
    let unit = |q: Quat| {
        unit_quat_f64(q.as_dquat())
            .unwrap_or(DQuat::IDENTITY)
            .as_quat()
    };
    unit(a).slerp(unit(b), t)
}

/// Spherical linear interpolation on the long path: like [`slerp`], but `b` is negated when
/// `a · b > 0`, so the rotation turns by the larger angle (≥ 180°). Between equal rotations
/// this is a full turn, about +X by convention. At exactly 180° apart it is the path through
/// `b` as given, the same as [`slerp`]. Computed in f64 through the exact log/exp.
///
/// Not glam's `Quat::slerp_long`, which keeps the signs as given (so takes the short path
/// when `a · b > 0`, and divides by zero between `q` and `−q`).
#[must_use]
pub fn slerp_long(a: Quat, b: Quat, t: f32) -> Quat {
    let a = unit_quat_f64(a.as_dquat()).unwrap_or(DQuat::IDENTITY);
    let mut b = unit_quat_f64(b.as_dquat()).unwrap_or(DQuat::IDENTITY);
    if a.dot(b) > 0.0 {
        b = -b;
    }
    (a * unit_quat_pow(a.conjugate() * b, t as f64)).as_quat()
}

/// How far a 3×3 matrix is from being a rotation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RotationDefect {
    /// `max |(RᵀR − I)ᵢⱼ|`: 0 for an orthonormal matrix.
    pub orthonormality_error: f64,
    /// `det R`: +1 for a rotation, −1 for a reflection.
    pub determinant: f64,
}

impl RotationDefect {
    /// Measures `m`.
    #[must_use]
    pub fn of(m: &DMat3) -> Self {
        let g = m.transpose() * *m - DMat3::IDENTITY;
        let mut worst = 0.0f64;
        for c in 0..3 {
            for r in 0..3 {
                // A NaN entry must count as a defect, so compare with a NaN-propagating max.
                let e = el(&g, r, c).abs();
                worst = if e.is_nan() { f64::NAN } else { worst.max(e) };
            }
        }
        Self {
            orthonormality_error: worst,
            determinant: m.determinant(),
        }
    }

    /// `true` when orthonormal within `tolerance` and `|det − 1| ≤ tolerance`.
    #[must_use]
    pub fn is_rotation(&self, tolerance: f64) -> bool {
        self.orthonormality_error <= tolerance && (self.determinant - 1.0).abs() <= tolerance
    }
}

/// `true` when `m` is a rotation matrix within `tolerance` (orthonormal and det +1); the
/// conversions use `1e-3`.
#[must_use]
pub fn is_rotation_matrix(m: Mat3, tolerance: f32) -> bool {
    RotationDefect::of(&m.as_dmat3()).is_rotation(tolerance as f64)
}

/// The angle between two rotations in `[0, π]`: `|log(a⁻¹ b)|`, in f64 (inputs need not be
/// unit). The f32 twin is [`rotation_distance`].
#[must_use]
pub fn rotation_distance_f64(a: DQuat, b: DQuat) -> f64 {
    so3_log_f64(a.conjugate() * b).length()
}

/// [`rotation_distance_f64`] in f32: the angle between two rotations, in `[0, π]` (for
/// tests and reports).
#[must_use]
pub fn rotation_distance(a: Quat, b: Quat) -> f32 {
    super::se3::so3_log(a.conjugate() * b).length()
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    fn rx(a: f64) -> DMat3 {
        dmat3_from_rows([
            [1.0, 0.0, 0.0],
            [0.0, a.cos(), -a.sin()],
            [0.0, a.sin(), a.cos()],
        ])
    }

    #[test]
    fn elemental_rotation_x_known_values() {
        let m = axis_angle_to_mat3_f64(DVec3::new(0.7, 0.0, 0.0));
        assert!(m.abs_diff_eq(rx(0.7), 1e-15), "{m:?}");
        // A quarter turn about X sends +Y to +Z (right-handed, active).
        let q = crate::math::so3_exp(Vec3::new(core::f32::consts::FRAC_PI_2, 0.0, 0.0));
        assert!((q * Vec3::Y).abs_diff_eq(Vec3::Z, 1e-7));
    }

    #[test]
    fn glam_hamilton_product_matches_formula() {
        let a = Quat::from_xyzw(0.1, -0.7, 0.3, 0.6);
        let b = Quat::from_xyzw(-0.4, 0.2, 0.9, -0.1);
        let (aw, av) = (a.w, Vec3::new(a.x, a.y, a.z));
        let (bw, bv) = (b.w, Vec3::new(b.x, b.y, b.z));
        let w = aw * bw - av.dot(bv);
        let v = aw * bv + bw * av + av.cross(bv);
        let p = a * b;
        assert!((p.w - w).abs() < 1e-6 && Vec3::new(p.x, p.y, p.z).abs_diff_eq(v, 1e-6));
        // Composition order: (a b) v = a (b v).
        let u = Vec3::new(0.3, 1.0, -2.0);
        let (an, bn) = (a.normalize(), b.normalize());
        assert!(((an * bn) * u).abs_diff_eq(an * (bn * u), 1e-5));
    }

    #[test]
    fn inverse_is_conjugate_over_norm_squared() {
        let q = Quat::from_xyzw(0.2, 0.4, -1.0, 2.0);
        let p = q * quat_inverse(q);
        assert!(p.abs_diff_eq(Quat::IDENTITY, 1e-6), "{p:?}");
        let u = q.normalize();
        assert!(quat_inverse(u).abs_diff_eq(u.conjugate(), 1e-6));
    }

    #[test]
    fn non_unit_quaternion_maps_to_its_rotation() {
        let q = DQuat::from_xyzw(0.3, -0.2, 0.5, 0.8);
        let scaled = q * 123.0;
        let a = quat_to_mat3_f64(scaled);
        let b = quat_to_mat3_f64(q.normalize());
        assert!(a.abs_diff_eq(b, 1e-14));
        assert!(RotationDefect::of(&a).is_rotation(1e-12));
    }

    #[test]
    fn matrix_to_quat_at_half_turns_and_near_identity() {
        for axis in [
            DVec3::X,
            DVec3::Y,
            DVec3::Z,
            DVec3::new(1.0, -2.0, 0.5).normalize(),
        ] {
            for theta in [0.0, 1e-9, 1e-6, PI - 1e-7, PI] {
                let q = DQuat::from_axis_angle(axis, theta);
                let m = quat_to_mat3_f64(q);
                let back = mat3_to_quat_f64(&m);
                let d = rotation_distance_f64(q, back);
                assert!(d < 1e-13, "axis {axis} θ {theta}: {d}");
                let w = mat3_to_axis_angle_f64(&m);
                assert!((w.length() - theta).abs() < 1e-13 || (theta == PI));
            }
        }
    }

    #[test]
    fn glam_from_mat3_accuracy_is_measured() {
        // glam's f32 matrix→quaternion, against ours in f64, over angles up to π: it is
        // accurate (within f32 rounding), which is why we could reuse it; we keep ours for
        // the unbroken f64 chain.
        let mut worst = 0.0f64;
        for i in 0..200 {
            let t = i as f64 / 199.0;
            let axis = DVec3::new((7.0 * t).sin(), (3.0 * t).cos(), 0.3 + t).normalize();
            let theta = PI * t;
            let m = quat_to_mat3_f64(DQuat::from_axis_angle(axis, theta)).as_mat3();
            let glam_q = Quat::from_mat3(&m).as_dquat();
            let ours = mat3_to_quat_f64(&m.as_dmat3());
            worst = worst.max(rotation_distance_f64(glam_q, ours));
        }
        assert!(worst < 1e-6, "glam from_mat3 worst {worst}");
    }

    #[test]
    fn slerp_short_and_long_paths() {
        let a = Quat::IDENTITY;
        let b = Quat::from_rotation_z(1.0);
        let mid = slerp(a, -b, 0.5);
        assert!(
            rotation_distance_f64(mid.as_dquat(), DQuat::from_rotation_z(0.5)) < 1e-7,
            "short path ignores the sign of b"
        );
        let long_mid = slerp_long(a, b, 0.5);
        let expected = DQuat::from_rotation_z(0.5 - PI);
        assert!(
            rotation_distance_f64(long_mid.as_dquat(), expected) < 1e-6,
            "{long_mid:?}"
        );
        assert!(rotation_distance_f64(slerp(a, b, 1.0).as_dquat(), b.as_dquat()) < 1e-7);
        assert!(slerp(a, b, 0.0).abs_diff_eq(a, 1e-7));
    }

    #[test]
    fn glam_slerp_is_accurate_and_reused() {
        // Swept over relative angles from 1e-6 to 3.1 rad at t = 0.3, against the exact f64
        // answer: this is what licenses `slerp` to be glam's.
        let mut worst = 0.0f64;
        for i in 0..200 {
            let angle = 10f64.powf(-6.0 + 6.49 * i as f64 / 199.0);
            let axis = DVec3::new(0.3, -0.9, 0.2).normalize();
            let b = DQuat::from_axis_angle(axis, angle);
            let truth = DQuat::from_axis_angle(axis, 0.3 * angle);
            let got = slerp(Quat::IDENTITY, b.as_quat(), 0.3).as_dquat();
            worst = worst.max(rotation_distance_f64(got, truth));
        }
        assert!(worst < 2e-7, "glam slerp worst {worst}");
    }

    #[test]
    fn slerp_long_goes_the_other_way_where_glam_does_not() {
        let a = Quat::IDENTITY;
        let b = Quat::from_rotation_x(0.4);
        let ours = slerp_long(a, b, 0.5);
        let expected = DQuat::from_rotation_x(0.5 * (0.4 - 2.0 * PI));
        assert!(rotation_distance_f64(ours.as_dquat(), expected) < 1e-6);
        let glam = a.slerp_long(b, 0.5);
        assert!(rotation_distance_f64(glam.as_dquat(), DQuat::from_rotation_x(0.2)) < 1e-6);
    }

    #[test]
    fn rotation_check_rejects_reflection_and_scale() {
        let refl = dmat3_from_rows([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]);
        assert!(!RotationDefect::of(&refl).is_rotation(1e-3));
        assert!(!RotationDefect::of(&(rx(0.3) * 1.01)).is_rotation(1e-3));
        assert!(RotationDefect::of(&(rx(0.3) * 1.0002)).is_rotation(1e-3));
        let nan = dmat3_from_rows([[f64::NAN, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);
        assert!(!RotationDefect::of(&nan).is_rotation(1e-3));
    }

    #[test]
    fn canonical_form_is_sign_independent() {
        let q = DQuat::from_xyzw(0.0, -0.6, 0.8, 0.0);
        assert_eq!(canonical_quat_f64(q), canonical_quat_f64(-q));
        assert!(canonical_quat_f64(DQuat::from_xyzw(0.1, 0.2, 0.3, -0.9)).w > 0.0);
    }
}
