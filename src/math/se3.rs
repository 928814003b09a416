//! Exponential and logarithm maps of SO(3) and SE(3), and twists.
//!
//! A twist `ξ = (ω, v)` (ω first) is an element of se(3); its hat is the 4×4 matrix
//! `[[ω^, v], [0, 0]]` and `exp(ξ^) = H` is the homogeneous rigid motion with
//! rotation `R = exp(ω^)` and translation `t = V(ω) v`, where
//! `V(ω) = I + (1 − cos θ)/θ² ω^ + (θ − sin θ)/θ³ ω^²` and `θ = |ω|`.
//!
//! The scalar coefficients are evaluated in f64 with series near `θ = 0`, where the closed
//! forms cancel catastrophically, so the maps keep f32 accuracy all the way down to θ = 0.

use glam::{DQuat, DVec3, Mat3, Mat4, Quat, Vec3};

/// A twist `ξ = (ω, v)`: angular part first, then linear part.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Twist {
    /// Angular part ω = θ ê (radians about the unit axis ê).
    pub omega: Vec3,
    /// Linear part v; the translation of `exp(ξ^)` is `V(ω) v`.
    pub v: Vec3,
}

impl Twist {
    /// The zero twist (identity motion).
    pub const ZERO: Self = Self {
        omega: Vec3::ZERO,
        v: Vec3::ZERO,
    };

    /// Builds a twist from its angular and linear parts.
    #[inline]
    #[must_use]
    pub const fn new(omega: Vec3, v: Vec3) -> Self {
        Self { omega, v }
    }

    /// The twist as `[ω1, ω2, ω3, v1, v2, v3]`.
    #[inline]
    #[must_use]
    pub fn to_array(self) -> [f32; 6] {
        [
            self.omega.x,
            self.omega.y,
            self.omega.z,
            self.v.x,
            self.v.y,
            self.v.z,
        ]
    }

    /// The twist from `[ω1, ω2, ω3, v1, v2, v3]`.
    #[inline]
    #[must_use]
    pub fn from_array(a: [f32; 6]) -> Self {
        Self::new(Vec3::new(a[0], a[1], a[2]), Vec3::new(a[3], a[4], a[5]))
    }

    /// Scales both parts by `s`.
    #[inline]
    #[must_use]
    pub fn scale(self, s: f32) -> Self {
        Self::new(self.omega * s, self.v * s)
    }

    /// The 4×4 hat matrix `[[ω^, v], [0, 0]]`.
    #[must_use]
    pub fn hat(self) -> Mat4 {
        let w = hat(self.omega);
        Mat4::from_cols(
            w.x_axis.extend(0.0),
            w.y_axis.extend(0.0),
            w.z_axis.extend(0.0),
            self.v.extend(0.0),
        )
    }

    /// The inverse of [`Twist::hat`]: reads ω and v out of a 4×4 se(3) matrix.
    /// The skew part is antisymmetrised first, so small asymmetries average out.
    #[must_use]
    pub fn vee(m: Mat4) -> Self {
        let omega = vee(Mat3::from_mat4(m));
        Self::new(omega, m.w_axis.truncate())
    }

    /// `exp(ξ^)` as a rotation and a translation.
    #[must_use]
    pub fn exp(self) -> (Quat, Vec3) {
        let rotation = so3_exp(self.omega);
        let t = v_matrix_apply(self.omega, self.v);
        (rotation, t)
    }

    /// `exp(ξ^)` as a homogeneous matrix.
    #[must_use]
    pub fn exp_matrix(self) -> Mat4 {
        let (r, t) = self.exp();
        Mat4::from_rotation_translation(r, t)
    }

    /// `log` of a rigid motion given as rotation and translation. The result has
    /// `|ω| ≤ π`; at exactly `|ω| = π` the axis sign follows [`so3_log`].
    #[must_use]
    pub fn log(rotation: Quat, translation: Vec3) -> Self {
        let omega = so3_log(rotation);
        let v = v_inverse_apply(omega, translation);
        Self::new(omega, v)
    }
}

/// The skew-symmetric matrix `ω^` with `ω^ x = ω × x`.
#[inline]
#[must_use]
pub fn hat(w: Vec3) -> Mat3 {
    Mat3::from_cols(
        Vec3::new(0.0, w.z, -w.y),
        Vec3::new(-w.z, 0.0, w.x),
        Vec3::new(w.y, -w.x, 0.0),
    )
}

/// The vector of a skew-symmetric matrix (antisymmetrised first).
#[inline]
#[must_use]
pub fn vee(m: Mat3) -> Vec3 {
    0.5 * Vec3::new(
        m.y_axis.z - m.z_axis.y,
        m.z_axis.x - m.x_axis.z,
        m.x_axis.y - m.y_axis.x,
    )
}

/// `exp` of so(3): the unit quaternion rotating by `|ω|` about `ω/|ω|`.
#[must_use]
pub fn so3_exp(omega: Vec3) -> Quat {
    so3_exp_f64(omega.as_dvec3()).as_quat()
}

/// [`so3_exp`] in f64 (the conversions use it to avoid an f32 round trip in the middle).
#[must_use]
pub fn so3_exp_f64(omega: DVec3) -> DQuat {
    let theta = omega.length();
    let half = 0.5 * theta;
    // sin(θ/2)/θ, with its series below 1e-4 where θ² is under f64 epsilon's reach.
    let k = if theta < 1e-4 {
        0.5 - theta * theta / 48.0
    } else {
        half.sin() / theta
    };
    let v = omega * k;
    DQuat::from_xyzw(v.x, v.y, v.z, half.cos())
}

/// `log` of SO(3): the rotation vector `ω = θ ê` of a quaternion, with `θ ∈ [0, π]`.
///
/// The quaternion need not be unit: it is the rotation it represents that counts.
/// The angle comes from `atan2(|xyz|, |w|)`, which keeps full precision near 0 and near π
/// (unlike `acos(w)`). `q` and `−q` give the same result. At exactly 180° (`w = 0`) the axis
/// is the quaternion's own vector part, made to have a positive first nonzero component so that
/// both signs of the input agree.
#[must_use]
pub fn so3_log(q: Quat) -> Vec3 {
    so3_log_f64(q.as_dquat()).as_vec3()
}

/// [`so3_log`] in f64.
#[must_use]
pub fn so3_log_f64(q: DQuat) -> DVec3 {
    // The representative with w ≥ 0 (at w = 0: first nonzero of x, y, z positive).
    let q = if super::canonical::needs_sign_flip([q.w, q.x, q.y, q.z]) {
        -q
    } else {
        q
    };
    let (v, w) = (DVec3::new(q.x, q.y, q.z), q.w);
    let s = v.length();
    if s == 0.0 {
        return DVec3::ZERO;
    }
    let theta = 2.0 * s.atan2(w);
    v * (theta / s)
}

/// `V(ω) v` with `V(ω) = I + a ω^ + b ω^²`, `a = (1 − cos θ)/θ²`, `b = (θ − sin θ)/θ³`.
#[must_use]
pub fn v_matrix_apply(omega: Vec3, v: Vec3) -> Vec3 {
    v_matrix_apply_f64(omega.as_dvec3(), v.as_dvec3()).as_vec3()
}

/// [`v_matrix_apply`] in f64.
#[must_use]
pub fn v_matrix_apply_f64(w: DVec3, x: DVec3) -> DVec3 {
    let t2 = w.length_squared();
    let theta = t2.sqrt();
    let (a, b) = if theta < 0.1 {
        (
            0.5 - t2 / 24.0 + t2 * t2 / 720.0,
            1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0,
        )
    } else {
        let half_sin = (0.5 * theta).sin();
        (
            2.0 * half_sin * half_sin / t2,
            (theta - theta.sin()) / (t2 * theta),
        )
    };
    let wx = w.cross(x);
    x + a * wx + b * w.cross(wx)
}

/// `V(ω)⁻¹ t = t − ½ ω × t + c ω × (ω × t)`, `c = (1 − (θ/2) cot(θ/2))/θ²`.
/// Valid for `|ω| < 2π`; rigblend only calls it with `|ω| ≤ π`.
#[must_use]
pub fn v_inverse_apply(omega: Vec3, t: Vec3) -> Vec3 {
    v_inverse_apply_f64(omega.as_dvec3(), t.as_dvec3()).as_vec3()
}

/// [`v_inverse_apply`] in f64.
#[must_use]
pub fn v_inverse_apply_f64(w: DVec3, x: DVec3) -> DVec3 {
    let t2 = w.length_squared();
    let theta = t2.sqrt();
    let c = if theta < 0.1 {
        1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
    } else {
        let half = 0.5 * theta;
        (1.0 - half * half.cos() / half.sin()) / t2
    };
    let wx = w.cross(x);
    x - 0.5 * wx + c * w.cross(wx)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_log_round_trip_small_and_large_angles() {
        for &theta in &[
            0.0f32,
            1e-7,
            1e-4,
            0.05,
            0.5,
            2.0,
            3.0,
            core::f32::consts::PI - 2.7e-6,
        ] {
            let axis = Vec3::new(0.3, -0.5, 0.8).normalize();
            let xi = Twist::new(axis * theta, Vec3::new(0.4, 1.5, -2.0));
            let (r, t) = xi.exp();
            let back = Twist::log(r, t);
            assert!(
                (back.omega - xi.omega).length() < 1e-5 && (back.v - xi.v).length() < 1e-4,
                "theta {theta}: {xi:?} -> {back:?}"
            );
        }
    }

    #[test]
    fn exp_matches_matrix_series() {
        // exp of the 4×4 hat by a truncated power series, as an independent check.
        let xi = Twist::new(Vec3::new(0.2, -0.7, 0.4), Vec3::new(1.0, 0.5, -0.3));
        let h = xi.hat();
        let mut term = Mat4::IDENTITY;
        let mut sum = Mat4::IDENTITY;
        for k in 1..30 {
            term = term * h * (1.0 / k as f32);
            sum += term;
        }
        let m = xi.exp_matrix();
        assert!(m.abs_diff_eq(sum, 1e-5), "{m:?} vs {sum:?}");
        assert_eq!(Twist::vee(h), xi);
    }
}
