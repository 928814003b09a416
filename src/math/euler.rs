//! Euler angles: all 12 sequences, intrinsic and extrinsic.
//!
//! For a sequence `ABC` and angles `(θ1, θ2, θ3)` in that order:
//! - intrinsic: `R = R_A(θ1) R_B(θ2) R_C(θ3)` (rotate about A, then about the new B, then
//!   about the newest C);
//! - extrinsic: `R = R_C(θ3) R_B(θ2) R_A(θ1)` (about the fixed A, then fixed B, then fixed C).
//!
//! So extrinsic `ABC` with `(θ1, θ2, θ3)` is intrinsic `CBA` with `(θ3, θ2, θ1)`; the code
//! implements the intrinsic case and maps the extrinsic one onto it.
//!
//! Ranges of the extracted angles: first and third in `(−π, π]`; the middle one in
//! `[−π/2, π/2]` for Tait–Bryan sequences (three different axes) and `[0, π]` for proper
//! Euler sequences (first axis = third axis).
//!
//! Gimbal lock (middle angle at ±π/2 for Tait–Bryan, 0 or π for proper Euler): only
//! `θ1 ± θ3` is defined. When the lock measure (`|cos θ2|` or `|sin θ2|`, read from the
//! matrix) is below [`GIMBAL_LOCK_THRESHOLD`], the angle applied last in the product is set
//! to 0 — `θ3` for intrinsic, `θ1` for extrinsic — and the other one carries the whole
//! rotation about the locked axis; the returned angles reconstruct the matrix exactly (to
//! within `threshold × π`, below f32 resolution).
//!
//! Away from the lock the first angle comes from `atan2` of two entries that both scale with
//! the lock measure, and the third from the matrix with the first rotation undone, so an error
//! in the first angle near the lock is absorbed by the third and the reconstruction stays
//! exact. The middle angle comes from `atan2` of an entry and the hypot of two others, never
//! from `asin`/`acos`, so it is accurate near the lock too.

use core::fmt;
use core::str::FromStr;

use glam::{DMat3, DQuat, Mat3, Quat};

use super::error::ConvertError;
use super::rotation::{el, quat_to_mat3_f64};

/// Below this lock measure (`|cos θ2|` or `|sin θ2|`) a sequence is treated as locked.
pub const GIMBAL_LOCK_THRESHOLD: f64 = 1e-7;

/// A coordinate axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Axis {
    /// The x axis.
    X,
    /// The y axis.
    Y,
    /// The z axis.
    Z,
}

impl Axis {
    fn index(self) -> usize {
        match self {
            Self::X => 0,
            Self::Y => 1,
            Self::Z => 2,
        }
    }

    fn letter(self) -> char {
        match self {
            Self::X => 'x',
            Self::Y => 'y',
            Self::Z => 'z',
        }
    }

    /// The elemental rotation about this axis.
    #[must_use]
    pub fn rotation_f64(self, angle: f64) -> DQuat {
        match self {
            Self::X => DQuat::from_rotation_x(angle),
            Self::Y => DQuat::from_rotation_y(angle),
            Self::Z => DQuat::from_rotation_z(angle),
        }
    }
}

/// Whether the angles rotate about moving (intrinsic) or fixed (extrinsic) axes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum EulerConvention {
    /// `R = R_A(θ1) R_B(θ2) R_C(θ3)`.
    #[default]
    Intrinsic,
    /// `R = R_C(θ3) R_B(θ2) R_A(θ1)`.
    Extrinsic,
}

impl EulerConvention {
    /// Both conventions.
    pub const ALL: [Self; 2] = [Self::Intrinsic, Self::Extrinsic];

    /// `"intrinsic"` or `"extrinsic"`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Intrinsic => "intrinsic",
            Self::Extrinsic => "extrinsic",
        }
    }
}

impl FromStr for EulerConvention {
    type Err = ConvertError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "intrinsic" => Ok(Self::Intrinsic),
            "extrinsic" => Ok(Self::Extrinsic),
            _ => Err(ConvertError::UnknownEulerConvention { text: s.to_owned() }),
        }
    }
}

/// One of the 12 valid Euler sequences: consecutive axes differ, and the first and third are
/// either equal (proper Euler) or all three differ (Tait–Bryan).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct EulerSequence {
    axes: [Axis; 3],
}

impl EulerSequence {
    /// All 12 sequences, in alphabetical order.
    pub const ALL: [Self; 12] = {
        use Axis::{X, Y, Z};
        [
            Self { axes: [X, Y, X] },
            Self { axes: [X, Y, Z] },
            Self { axes: [X, Z, X] },
            Self { axes: [X, Z, Y] },
            Self { axes: [Y, X, Y] },
            Self { axes: [Y, X, Z] },
            Self { axes: [Y, Z, X] },
            Self { axes: [Y, Z, Y] },
            Self { axes: [Z, X, Y] },
            Self { axes: [Z, X, Z] },
            Self { axes: [Z, Y, X] },
            Self { axes: [Z, Y, Z] },
        ]
    };

    /// The sequence of three axes, or `None` when two consecutive axes are equal.
    #[must_use]
    pub fn new(axes: [Axis; 3]) -> Option<Self> {
        (axes[0] != axes[1] && axes[1] != axes[2]).then_some(Self { axes })
    }

    /// The three axes in order.
    #[must_use]
    pub fn axes(self) -> [Axis; 3] {
        self.axes
    }

    /// `true` for proper Euler sequences (first axis = third axis, e.g. `zxz`).
    #[must_use]
    pub fn is_proper(self) -> bool {
        self.axes[0] == self.axes[2]
    }

    /// The same axes in reverse order.
    #[must_use]
    pub fn reversed(self) -> Self {
        Self {
            axes: [self.axes[2], self.axes[1], self.axes[0]],
        }
    }
}

impl fmt::Display for EulerSequence {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for a in self.axes {
            write!(f, "{}", a.letter())?;
        }
        Ok(())
    }
}

impl FromStr for EulerSequence {
    type Err = ConvertError;
    /// Parses three letters from `x`, `y`, `z` (lower or upper case), e.g. `"zyx"`.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let err = || ConvertError::UnknownEulerSequence { text: s.to_owned() };
        let mut axes = [Axis::X; 3];
        let mut chars = s.chars();
        for slot in &mut axes {
            *slot = match chars.next().map(|c| c.to_ascii_lowercase()) {
                Some('x') => Axis::X,
                Some('y') => Axis::Y,
                Some('z') => Axis::Z,
                _ => return Err(err()),
            };
        }
        if chars.next().is_some() {
            return Err(err());
        }
        Self::new(axes).ok_or_else(err)
    }
}

/// The intrinsic sequence and angles equivalent to `(seq, convention, angles)`.
fn as_intrinsic(
    seq: EulerSequence,
    convention: EulerConvention,
    angles: [f64; 3],
) -> (EulerSequence, [f64; 3]) {
    match convention {
        EulerConvention::Intrinsic => (seq, angles),
        EulerConvention::Extrinsic => (seq.reversed(), [angles[2], angles[1], angles[0]]),
    }
}

/// The unit quaternion of Euler angles, as the product of the three elemental rotations.
#[must_use]
pub fn euler_to_quat_f64(
    seq: EulerSequence,
    convention: EulerConvention,
    angles: [f64; 3],
) -> DQuat {
    let (s, a) = as_intrinsic(seq, convention, angles);
    let [p, q, r] = s.axes;
    p.rotation_f64(a[0]) * q.rotation_f64(a[1]) * r.rotation_f64(a[2])
}

/// [`euler_to_quat_f64`] in f32 (computed in f64).
#[must_use]
pub fn euler_to_quat(seq: EulerSequence, convention: EulerConvention, angles: [f32; 3]) -> Quat {
    euler_to_quat_f64(seq, convention, angles.map(f64::from)).as_quat()
}

/// The rotation matrix of Euler angles.
#[must_use]
pub fn euler_to_mat3_f64(
    seq: EulerSequence,
    convention: EulerConvention,
    angles: [f64; 3],
) -> DMat3 {
    quat_to_mat3_f64(euler_to_quat_f64(seq, convention, angles))
}

/// [`euler_to_mat3_f64`] in f32 (computed in f64).
#[must_use]
pub fn euler_to_mat3(seq: EulerSequence, convention: EulerConvention, angles: [f32; 3]) -> Mat3 {
    euler_to_mat3_f64(seq, convention, angles.map(f64::from)).as_mat3()
}

/// `+1` when `(i, j, k)` is an even permutation of `(0, 1, 2)`, `−1` otherwise.
fn parity(i: usize, j: usize) -> f64 {
    if (i + 1) % 3 == j {
        1.0
    } else {
        -1.0
    }
}

/// Intrinsic angles of a rotation matrix (see the module docs for ranges and the lock rule).
fn intrinsic_angles(seq: EulerSequence, m: &DMat3) -> [f64; 3] {
    let [p, q, _] = seq.axes;
    let (i, j) = (p.index(), q.index());
    let k = 3 - i - j;
    let s = parity(i, j);
    let r = |row, col| el(m, row, col);
    if seq.is_proper() {
        // R = R_i(a) R_j(b) R_i(c): R_ii = cos b, (R_ij, R_ik) = sin b (sin c, s cos c),
        // (R_ji, R_ki) = sin b (sin a, −s cos a).
        let b = r(i, j).hypot(r(i, k)).atan2(r(i, i));
        if r(j, i).hypot(r(k, i)) < GIMBAL_LOCK_THRESHOLD {
            // R = R_i(a ± c) R_j(b); with c = 0, column j is R_i(a) e_j.
            return [(s * r(k, j)).atan2(r(j, j)), b, 0.0];
        }
        let a = r(j, i).atan2(-s * r(k, i));
        // M = R_i(−a) R = R_j(b) R_i(c); its row j is that of R_i(c): (…, cos c, −s sin c).
        let mm = quat_to_mat3_f64(elemental(p, -a)) * *m;
        let c = (-s * el(&mm, j, k)).atan2(el(&mm, j, j));
        [a, b, c]
    } else {
        // R = R_i(a) R_j(b) R_k(c): R_ik = s sin b, (R_ii, R_ij) = cos b (cos c, −s sin c),
        // (R_jk, R_kk) = cos b (−s sin a, cos a).
        let b = (s * r(i, k)).atan2(r(i, i).hypot(r(i, j)));
        if r(j, k).hypot(r(k, k)) < GIMBAL_LOCK_THRESHOLD {
            // R = R_i(a ∓ c) R_j(±π/2); with c = 0, column j is R_i(a) e_j.
            return [(s * r(k, j)).atan2(r(j, j)), b, 0.0];
        }
        let a = (-s * r(j, k)).atan2(r(k, k));
        // M = R_i(−a) R = R_j(b) R_k(c); its row j is that of R_k(c): (s sin c, cos c, 0).
        let mm = quat_to_mat3_f64(elemental(p, -a)) * *m;
        let c = (s * el(&mm, j, i)).atan2(el(&mm, j, j));
        [a, b, c]
    }
}

fn elemental(axis: Axis, angle: f64) -> DQuat {
    axis.rotation_f64(angle)
}

/// Euler angles of a rotation matrix (assumed to be a rotation; see
/// [`RotationDefect`](super::RotationDefect) to check).
#[must_use]
pub fn mat3_to_euler_f64(seq: EulerSequence, convention: EulerConvention, m: &DMat3) -> [f64; 3] {
    match convention {
        EulerConvention::Intrinsic => intrinsic_angles(seq, m),
        EulerConvention::Extrinsic => {
            let [a, b, c] = intrinsic_angles(seq.reversed(), m);
            [c, b, a]
        }
    }
}

/// [`mat3_to_euler_f64`] in f32 (computed in f64).
#[must_use]
pub fn mat3_to_euler(seq: EulerSequence, convention: EulerConvention, m: Mat3) -> [f32; 3] {
    mat3_to_euler_f64(seq, convention, &m.as_dmat3()).map(|a| a as f32)
}

/// Euler angles of the rotation a quaternion represents (need not be unit).
#[must_use]
pub fn quat_to_euler_f64(seq: EulerSequence, convention: EulerConvention, q: DQuat) -> [f64; 3] {
    mat3_to_euler_f64(seq, convention, &quat_to_mat3_f64(q))
}

/// [`quat_to_euler_f64`] in f32 (computed in f64).
#[must_use]
pub fn quat_to_euler(seq: EulerSequence, convention: EulerConvention, q: Quat) -> [f32; 3] {
    quat_to_euler_f64(seq, convention, q.as_dquat()).map(|a| a as f32)
}

#[cfg(test)]
mod tests {
    use super::super::rotation::{dmat3_from_rows, rotation_distance_f64};
    use super::*;
    use core::f64::consts::{FRAC_PI_2, PI};

    fn rx(a: f64) -> DMat3 {
        let (s, c) = a.sin_cos();
        dmat3_from_rows([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    }
    fn ry(a: f64) -> DMat3 {
        let (s, c) = a.sin_cos();
        dmat3_from_rows([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    }
    fn rz(a: f64) -> DMat3 {
        let (s, c) = a.sin_cos();
        dmat3_from_rows([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    }
    fn elemental_matrix(axis: Axis, a: f64) -> DMat3 {
        match axis {
            Axis::X => rx(a),
            Axis::Y => ry(a),
            Axis::Z => rz(a),
        }
    }

    #[test]
    fn parses_all_twelve_and_rejects_others() {
        for seq in EulerSequence::ALL {
            assert_eq!(seq.to_string().parse::<EulerSequence>().unwrap(), seq);
        }
        for bad in ["xxy", "xy", "xyzx", "abc", "", "yyz"] {
            assert!(bad.parse::<EulerSequence>().is_err(), "{bad}");
        }
        assert_eq!("ZYX".parse::<EulerSequence>().unwrap().to_string(), "zyx");
    }

    #[test]
    fn zyx_extrinsic_is_rz_ry_rx() {
        // The aerospace composition R = R_Z(γ) R_Y(β) R_X(α): extrinsic xyz with (α, β, γ)
        // and intrinsic zyx with (γ, β, α).
        let (alpha, beta, gamma) = (0.3, -0.8, 2.1);
        let expected = rz(gamma) * ry(beta) * rx(alpha);
        let xyz: EulerSequence = "xyz".parse().unwrap();
        let zyx: EulerSequence = "zyx".parse().unwrap();
        let a = euler_to_mat3_f64(xyz, EulerConvention::Extrinsic, [alpha, beta, gamma]);
        let b = euler_to_mat3_f64(zyx, EulerConvention::Intrinsic, [gamma, beta, alpha]);
        assert!(a.abs_diff_eq(expected, 1e-14) && b.abs_diff_eq(expected, 1e-14));
        let back = mat3_to_euler_f64(xyz, EulerConvention::Extrinsic, &expected);
        for (x, y) in back.iter().zip([alpha, beta, gamma]) {
            assert!((x - y).abs() < 1e-13, "{back:?}");
        }
    }

    #[test]
    fn every_sequence_matches_elemental_products_and_round_trips() {
        let angles = [0.4, 1.1, -2.5];
        for seq in EulerSequence::ALL {
            let [p, q, r] = seq.axes();
            let intrinsic = elemental_matrix(p, angles[0])
                * elemental_matrix(q, angles[1])
                * elemental_matrix(r, angles[2]);
            let extrinsic = elemental_matrix(r, angles[2])
                * elemental_matrix(q, angles[1])
                * elemental_matrix(p, angles[0]);
            for (conv, expected) in [
                (EulerConvention::Intrinsic, intrinsic),
                (EulerConvention::Extrinsic, extrinsic),
            ] {
                let m = euler_to_mat3_f64(seq, conv, angles);
                assert!(m.abs_diff_eq(expected, 1e-14), "{seq} {conv:?}");
                let back = mat3_to_euler_f64(seq, conv, &m);
                for (x, y) in back.iter().zip(angles) {
                    assert!((x - y).abs() < 1e-12, "{seq} {conv:?}: {back:?}");
                }
            }
        }
    }

    #[test]
    fn gimbal_lock_sets_the_last_applied_angle_to_zero_and_reconstructs() {
        for seq in EulerSequence::ALL {
            let locks: &[f64] = if seq.is_proper() {
                &[0.0, PI]
            } else {
                &[FRAC_PI_2, -FRAC_PI_2]
            };
            for &mid in locks {
                for conv in EulerConvention::ALL {
                    let angles = [0.7, mid, -1.9];
                    let q = euler_to_quat_f64(seq, conv, angles);
                    let back = quat_to_euler_f64(seq, conv, q);
                    let zero_slot = match conv {
                        EulerConvention::Intrinsic => 2,
                        EulerConvention::Extrinsic => 0,
                    };
                    assert_eq!(back[zero_slot], 0.0, "{seq} {conv:?} {back:?}");
                    let q2 = euler_to_quat_f64(seq, conv, back);
                    let d = rotation_distance_f64(q, q2);
                    assert!(d < 1e-12, "{seq} {conv:?} mid {mid}: {d}");
                }
            }
        }
    }

    #[test]
    fn glam_to_euler_near_lock_is_measured_against_ours() {
        // glam's Mat3::to_euler reads the first and third angles separately from entries
        // that shrink with cos θ2; measured here on an f32 matrix approaching the lock, it
        // reconstructs as well as ours (both at the f32 rounding of the matrix). We keep ours
        // for the unbroken f64 chain and the documented lock rule.
        let xyz: EulerSequence = "xyz".parse().unwrap();
        let mut worst_glam = 0.0f64;
        let mut worst_ours = 0.0f64;
        for i in 0..50 {
            let offset = 10f64.powf(-5.5 + 2.5 * i as f64 / 49.0);
            let truth = [0.9, FRAC_PI_2 - offset, -2.2];
            let q = euler_to_quat_f64(xyz, EulerConvention::Intrinsic, truth);
            let m = quat_to_mat3_f64(q).as_mat3();
            let (a, b, c) = m.to_euler(glam::EulerRot::XYZ);
            let glam_q =
                euler_to_quat_f64(xyz, EulerConvention::Intrinsic, [a, b, c].map(f64::from));
            let ours = mat3_to_euler(xyz, EulerConvention::Intrinsic, m).map(f64::from);
            let ours_q = euler_to_quat_f64(xyz, EulerConvention::Intrinsic, ours);
            worst_glam = worst_glam.max(rotation_distance_f64(q, glam_q));
            worst_ours = worst_ours.max(rotation_distance_f64(q, ours_q));
        }
        assert!(worst_ours < 1e-6, "ours {worst_ours}");
        assert!(worst_glam < 1e-6, "glam {worst_glam} vs ours {worst_ours}");
    }
}
