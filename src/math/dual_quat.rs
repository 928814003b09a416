//! Unit dual quaternions for rigid motions, ScLERP, DLB and DIB.
//!
//! A dual quaternion is `q = r + ε d` with `ε² = 0`. For a rigid motion that rotates by the
//! unit quaternion `r` and then translates by `t`, `d = ½ (0, t) ⊗ r`. Written out as
//! `[real w x y z, dual w x y z]`. `q` and `−q` are the same motion (antipodality).

use glam::{Mat4, Quat, Vec3, Vec4};

use super::se3::Twist;

/// A dual quaternion `real + ε dual`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DualQuat {
    /// The real part; for a rigid motion, its rotation.
    pub real: Quat,
    /// The dual part; for a rigid motion, `½ (0, t) ⊗ real`.
    pub dual: Quat,
}

impl Default for DualQuat {
    fn default() -> Self {
        Self::IDENTITY
    }
}

/// The parameters of the screw motion equivalent to a rigid motion (Chasles' theorem):
/// rotate by `angle` about the line through `point` with direction `axis`, and slide
/// `displacement` along it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Screw {
    /// Unit direction of the screw axis. For a pure translation, the direction of travel;
    /// for the identity, `+X` by convention.
    pub axis: Vec3,
    /// The point of the axis closest to the origin (the origin for pure translations).
    pub point: Vec3,
    /// Rotation about the axis in radians, in `[0, π]`.
    pub angle: f32,
    /// Distance slid along the axis.
    pub displacement: f32,
}

impl Screw {
    /// Pitch: displacement per radian; infinite for a pure translation, 0 for the identity.
    #[must_use]
    pub fn pitch(&self) -> f32 {
        if self.angle == 0.0 {
            if self.displacement == 0.0 {
                0.0
            } else {
                f32::INFINITY
            }
        } else {
            self.displacement / self.angle
        }
    }
}

fn q_from_vec4(v: Vec4) -> Quat {
    Quat::from_vec4(v)
}

impl DualQuat {
    /// The identity motion.
    pub const IDENTITY: Self = Self {
        real: Quat::IDENTITY,
        dual: Quat::from_xyzw(0.0, 0.0, 0.0, 0.0),
    };

    /// Builds a dual quaternion from its two parts as they are.
    #[inline]
    #[must_use]
    pub const fn from_parts(real: Quat, dual: Quat) -> Self {
        Self { real, dual }
    }

    /// Rotate by `rotation` (made unit), then translate by `translation`.
    #[inline]
    #[must_use]
    pub fn from_rotation_translation(rotation: Quat, translation: Vec3) -> Self {
        let real = rotation.normalize();
        let t = Quat::from_xyzw(translation.x, translation.y, translation.z, 0.0);
        Self {
            real,
            dual: q_from_vec4(Vec4::from(t * real) * 0.5),
        }
    }

    /// A pure rotation.
    #[inline]
    #[must_use]
    pub fn from_rotation(rotation: Quat) -> Self {
        Self::from_rotation_translation(rotation, Vec3::ZERO)
    }

    /// A pure translation.
    #[inline]
    #[must_use]
    pub fn from_translation(translation: Vec3) -> Self {
        Self::from_rotation_translation(Quat::IDENTITY, translation)
    }

    /// The rigid part of a homogeneous matrix. The upper 3×3 must be a rotation (a scaled or
    /// sheared matrix should be split first: see the skin palette).
    #[must_use]
    pub fn from_mat4(m: &Mat4) -> Self {
        let rotation = Quat::from_mat4(m);
        Self::from_rotation_translation(rotation, m.w_axis.truncate())
    }

    /// From `[rw, rx, ry, rz, dw, dx, dy, dz]`.
    #[must_use]
    pub fn from_array(a: [f32; 8]) -> Self {
        Self {
            real: Quat::from_xyzw(a[1], a[2], a[3], a[0]),
            dual: Quat::from_xyzw(a[5], a[6], a[7], a[4]),
        }
    }

    /// As `[rw, rx, ry, rz, dw, dx, dy, dz]`.
    #[must_use]
    pub fn to_array(self) -> [f32; 8] {
        let (r, d) = (self.real, self.dual);
        [r.w, r.x, r.y, r.z, d.w, d.x, d.y, d.z]
    }

    /// The rotation (the real part, made unit).
    #[inline]
    #[must_use]
    pub fn rotation(self) -> Quat {
        self.real.normalize()
    }

    /// The translation `t = 2 d ⊗ r*` of a unit dual quaternion; for a non-unit one, of the
    /// motion it represents (both parts divided by `|r|` first).
    #[inline]
    #[must_use]
    pub fn translation(self) -> Vec3 {
        let n2 = self.real.length_squared();
        let t = self.dual * self.real.conjugate();
        Vec3::new(t.x, t.y, t.z) * (2.0 / n2)
    }

    /// The rotation and translation of the motion.
    #[inline]
    #[must_use]
    pub fn to_rotation_translation(self) -> (Quat, Vec3) {
        (self.rotation(), self.translation())
    }

    /// The homogeneous matrix of the motion.
    #[must_use]
    pub fn to_mat4(self) -> Mat4 {
        let (r, t) = self.to_rotation_translation();
        Mat4::from_rotation_translation(r, t)
    }

    /// `|r|`, the norm of the real part.
    #[inline]
    #[must_use]
    pub fn norm(self) -> f32 {
        self.real.length()
    }

    /// `true` when `|r| = 1` and `r · d = 0` within `1e-4`.
    #[must_use]
    pub fn is_normalized(self) -> bool {
        (self.real.length_squared() - 1.0).abs() < 1e-4 && self.real.dot(self.dual).abs() < 1e-4
    }

    /// The unit dual quaternion of the motion this one represents: both parts divided by
    /// `|r|`, then the component of `d` along `r` removed so that `r · d = 0` exactly
    /// (that component would otherwise be a non-rigid residue). A zero real part gives the
    /// identity rather than NaN.
    #[must_use]
    pub fn normalize(self) -> Self {
        let n = self.real.length();
        if n == 0.0 || !n.is_finite() {
            return Self::IDENTITY;
        }
        let inv = 1.0 / n;
        let r = Vec4::from(self.real) * inv;
        let d = Vec4::from(self.dual) * inv;
        let d = d - r * r.dot(d);
        Self {
            real: q_from_vec4(r),
            dual: q_from_vec4(d),
        }
    }

    /// Composition: `(a * b)` applies `b` first, then `a` (as matrices do).
    /// `(r_a + ε d_a)(r_b + ε d_b) = r_a r_b + ε (r_a d_b + d_a r_b)`.
    #[inline]
    #[must_use]
    pub fn mul_dq(self, rhs: Self) -> Self {
        Self {
            real: self.real * rhs.real,
            dual: q_from_vec4(Vec4::from(self.real * rhs.dual) + Vec4::from(self.dual * rhs.real)),
        }
    }

    /// The quaternion conjugate of both parts, `r* + ε d*`: the inverse of a unit dual
    /// quaternion.
    #[inline]
    #[must_use]
    pub fn conjugate(self) -> Self {
        Self {
            real: self.real.conjugate(),
            dual: self.dual.conjugate(),
        }
    }

    /// The inverse motion (conjugate of the normalised dual quaternion).
    #[inline]
    #[must_use]
    pub fn inverse(self) -> Self {
        self.normalize().conjugate()
    }

    /// `−q`: the same motion with the other sign.
    #[inline]
    #[must_use]
    pub fn negate(self) -> Self {
        Self {
            real: -self.real,
            dual: -self.dual,
        }
    }

    /// The dot product of the real parts: its sign says whether two dual quaternions lie on
    /// the same side (used to align signs before blending).
    #[inline]
    #[must_use]
    pub fn dot_real(self, other: Self) -> f32 {
        self.real.dot(other.real)
    }

    /// The representative with `real.w ≥ 0`; at `real.w = 0` the first nonzero of
    /// `real.x, real.y, real.z` is made positive.
    #[must_use]
    pub fn canonical(self) -> Self {
        let r = self.real;
        if super::canonical::needs_sign_flip([r.w, r.x, r.y, r.z]) {
            self.negate()
        } else {
            self
        }
    }

    /// Transforms a point: `r p r* + t`.
    #[inline]
    #[must_use]
    pub fn transform_point(self, p: Vec3) -> Vec3 {
        self.real * p + self.translation()
    }

    /// Transforms a direction (rotation only).
    #[inline]
    #[must_use]
    pub fn transform_vector(self, v: Vec3) -> Vec3 {
        self.real * v
    }

    /// The logarithm as a twist `ξ` with `exp(ξ) = q` and `|ω| ≤ π` (the short way round;
    /// `q` and `−q` give the same twist). At exactly 180° the axis sign follows
    /// [`so3_log`](super::so3_log).
    #[must_use]
    pub fn log(self) -> Twist {
        let (r, t) = self.to_rotation_translation();
        Twist::log(r, t)
    }

    /// The exponential of a twist: the unit dual quaternion of `exp(ξ^)`.
    #[must_use]
    pub fn exp(xi: Twist) -> Self {
        let (r, t) = xi.exp();
        Self::from_rotation_translation(r, t)
    }

    /// `q^s = exp(s log q)`: the motion that many times along the screw of `q`,
    /// taken the short way round.
    ///
    /// Evaluated in f64 straight from the parts, with two transcendental calls (one
    /// `atan2` for the half angle, one `sin_cos` for the scaled one) instead of the five
    /// a [`log`](Self::log) then [`exp`](Self::exp) round trip needs: the rotation's
    /// cotangent in `V(ω)⁻¹` is `w / |xyz|` of the (sign-canonical) real part, and
    /// `sin φ`, `1 − cos φ` of the scaled angle `φ = s θ` follow from `sin`/`cos` of
    /// `φ/2`. Near `θ = 0` the same series as [`Twist`]'s maps are used. Agrees with
    /// `exp(s · log q)` to f64 rounding before the final f32 cast.
    ///
    /// `s = 0.5` (the halfway screw, what an equal-weight two-layer blend asks for) takes
    /// [`half_power`](Self::half_power), the same motion in closed form without
    /// transcendental calls.
    #[must_use]
    pub fn powf(self, s: f32) -> Self {
        if s == 0.5 {
            return self.half_power();
        }
        let (rotation, translation) = screw_power_f64(self, f64::from(s));
        Self::from_rotation_translation(rotation, translation)
    }

    /// `q^½`, the motion halfway along the screw of `q` the short way round, in closed
    /// form: `(1 + q̂) / ‖1 + q̂‖` with `q̂` the unit dual quaternion of the motion in its
    /// sign-canonical representative (real `w ≥ 0`, ties by the shared sign rule, as
    /// [`powf`](Self::powf) takes) and `‖·‖` the dual-number norm, which is what
    /// [`normalize`](Self::normalize) divides by.
    ///
    /// Why it is the square root: a unit dual quaternion satisfies `q² = 2 ŵ q − 1` with
    /// `ŵ = (q + q*)/2` its dual scalar part, so `(1 + q)² = 2 (1 + ŵ) q` while
    /// `‖1 + q‖² = (1 + q)(1 + q*) = 2 (1 + ŵ)`; their quotient is `q`. With `w ≥ 0`,
    /// `|1 + r| ≥ 1`, so the division never comes near zero and the result has `w > 0`:
    /// it is the root on the short screw, the one `exp(½ log q)` gives. Measured against
    /// the f64 screw power in `half_power_equals_screw_power`.
    #[must_use]
    pub fn half_power(self) -> Self {
        let q = self.normalize();
        let q = if super::canonical::needs_sign_flip([q.real.w, q.real.x, q.real.y, q.real.z]) {
            q.negate()
        } else {
            q
        };
        let real = Quat::from_vec4(Vec4::from(q.real) + Vec4::W);
        Self::from_parts(real, q.dual).normalize()
    }

    /// The screw parameters of the motion (angle in `[0, π]`).
    #[must_use]
    pub fn screw(self) -> Screw {
        let xi = self.log();
        let theta = xi.omega.length();
        if theta < 1e-12 {
            let d = xi.v.length();
            let axis = if d > 0.0 { xi.v / d } else { Vec3::X };
            return Screw {
                axis,
                point: Vec3::ZERO,
                angle: 0.0,
                displacement: d,
            };
        }
        let axis = xi.omega / theta;
        Screw {
            axis,
            point: xi.omega.cross(xi.v) / (theta * theta),
            angle: theta,
            displacement: axis.dot(xi.v),
        }
    }

    /// The motion of a screw: rotate by `angle` about the axis through `point` with direction
    /// `axis` (made unit), sliding `displacement` along it.
    #[must_use]
    pub fn from_screw(screw: Screw) -> Self {
        let axis = screw.axis.normalize_or(Vec3::X);
        let omega = axis * screw.angle;
        let v = -omega.cross(screw.point) + axis * screw.displacement;
        Self::exp(Twist::new(omega, v))
    }
}

/// The rotation and translation of `q^s` (see [`DualQuat::powf`]).
fn screw_power_f64(q: DualQuat, s: f64) -> (Quat, Vec3) {
    use glam::{DQuat, DVec3};
    let (mut r, mut d) = (q.real.as_dquat(), q.dual.as_dquat());
    // The short way round: the representative log would take (w ≥ 0, ties by the shared
    // sign rule); the translation is the same for either sign.
    if super::canonical::needs_sign_flip([r.w, r.x, r.y, r.z]) {
        r = -r;
        d = -d;
    }
    let n2 = r.length_squared();
    if n2 == 0.0 || !n2.is_finite() {
        return (Quat::IDENTITY, Vec3::ZERO);
    }
    // Translation t = 2 d r* / |r|², the rotation's vector part v and scalar w over |r|.
    let tq = d * r.conjugate();
    let t = DVec3::new(tq.x, tq.y, tq.z) * (2.0 / n2);
    let inv_n = 1.0 / n2.sqrt();
    let v = DVec3::new(r.x, r.y, r.z) * inv_n;
    let w = r.w * inv_n;
    let sin_half = v.length();
    // Half angle h ∈ [0, π/2]; θ = 2h, ω = θ v / |v|.
    let half = sin_half.atan2(w);
    let theta = 2.0 * half;
    let t2 = theta * theta;
    let omega = if sin_half > 0.0 {
        v * (theta / sin_half)
    } else {
        DVec3::ZERO
    };
    // V(ω)⁻¹ t with c = (1 − h cot h)/θ², cot h = w / |v|.
    let c = if theta < 0.1 {
        1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0
    } else {
        (1.0 - half * w / sin_half) / t2
    };
    let wt = omega.cross(t);
    let lin = t - 0.5 * wt + c * omega.cross(wt);
    // The scaled twist (s ω, s lin) and its exponential.
    let (omega, lin) = (omega * s, lin * s);
    let phi = theta * s.abs();
    let p2 = phi * phi;
    let (sin_p, cos_p) = (0.5 * phi).sin_cos();
    let rotation = if phi < 1e-4 {
        let k = 0.5 - p2 / 48.0;
        DQuat::from_xyzw(omega.x * k, omega.y * k, omega.z * k, cos_p)
    } else {
        let k = sin_p / phi;
        DQuat::from_xyzw(omega.x * k, omega.y * k, omega.z * k, cos_p)
    };
    let (a, b) = if phi < 0.1 {
        (
            0.5 - p2 / 24.0 + p2 * p2 / 720.0,
            1.0 / 6.0 - p2 / 120.0 + p2 * p2 / 5040.0,
        )
    } else {
        // 1 − cos φ = 2 sin²(φ/2), sin φ = 2 sin(φ/2) cos(φ/2).
        (
            2.0 * sin_p * sin_p / p2,
            (phi - 2.0 * sin_p * cos_p) / (p2 * phi),
        )
    };
    let wl = omega.cross(lin);
    let translation = lin + a * wl + b * omega.cross(wl);
    (rotation.as_quat(), translation.as_vec3())
}

impl core::ops::Mul for DualQuat {
    type Output = Self;
    #[inline]
    fn mul(self, rhs: Self) -> Self {
        self.mul_dq(rhs)
    }
}

/// Screw-linear interpolation `ScLERP(a, b, t) = a (a⁻¹ b)^t`.
///
/// Takes the short path: `b` is sign-aligned to `a` first, so antipodal representations of
/// the same motion give the same curve. The relative rotation is at most 180°; at exactly
/// 180° both ways round are equally short and the rotation axis is the one
/// [`so3_log`](super::so3_log) picks (positive first nonzero component of the
/// relative rotation's axis). Returns `a` at `t = 0` and `b` at `t = 1` (up to rounding).
/// Never NaN for finite unit inputs.
///
/// At `t = 0.5` (an equal-weight blend of two poses) the halfway screw is computed in closed
/// form: `a (a⁻¹ b)^½ = a (1 + a* b) / ‖1 + a* b‖ = (a + b) / ‖a + b‖`, since the dual-number
/// norm is multiplicative and `‖a‖ = 1` (see [`DualQuat::half_power`] for why
/// `(1 + q)/‖1 + q‖` is the square root). It is the same motion as the general path, with
/// `b` on the same side as there (including the sign rule at 180°), without the
/// screw power's transcendental calls.
#[must_use]
pub fn sclerp(a: DualQuat, b: DualQuat, t: f32) -> DualQuat {
    let a = a.normalize();
    let mut b = b.normalize();
    if a.dot_real(b) < 0.0 {
        b = b.negate();
    }
    if t == 0.5 {
        // The side the general path ends on: its power takes the sign-canonical
        // representative of the relative rotation `a* b`, which flips it (so `b`) only
        // when its `w` (`a · b` up to rounding) is zero or rounds below.
        let rel = a.real.conjugate() * b.real;
        if super::canonical::needs_sign_flip([rel.w, rel.x, rel.y, rel.z]) {
            b = b.negate();
        }
        return DualQuat::from_parts(a.real + b.real, a.dual + b.dual).normalize();
    }
    let rel = a.conjugate() * b;
    (a * rel.powf(t)).normalize()
}

/// [`dlb`] of two inputs, read straight out as the rotation and translation of the blended
/// motion: `r = wₐ rₐ ± w_b r_b`, `d = wₐ dₐ ± w_b d_b` (the sign aligns the input that is
/// not the pivot with it, as in `dlb`), rotation `r / |r|` and translation
/// `2 vec(d r*) / |r|²`. That is `dlb(..).to_rotation_translation()` without the
/// intermediate normalisation, which changes nothing in exact arithmetic: dividing both
/// parts by `|r|` cancels in the translation, and the component of `d` along `r` that
/// `normalize` removes adds only to the scalar part of `d r*`. Zero or non-finite `|r|`
/// gives the identity, as `dlb` does.
#[must_use]
pub(crate) fn dlb_pair(a: DualQuat, wa: f32, b: DualQuat, wb: f32) -> (Quat, Vec3) {
    let flip = a.dot_real(b) < 0.0;
    // The pivot is `b` only when its weight is strictly larger; the other input is flipped.
    let (sa, sb) = match (flip, wb > wa) {
        (false, _) => (wa, wb),
        (true, false) => (wa, -wb),
        (true, true) => (-wa, wb),
    };
    let r = Vec4::from(a.real) * sa + Vec4::from(b.real) * sb;
    let d = Vec4::from(a.dual) * sa + Vec4::from(b.dual) * sb;
    let n2 = r.length_squared();
    if n2 == 0.0 || !n2.is_finite() {
        return (Quat::IDENTITY, Vec3::ZERO);
    }
    let r = q_from_vec4(r);
    let t = q_from_vec4(d) * r.conjugate();
    let rotation = q_from_vec4(Vec4::from(r) * (1.0 / n2.sqrt()));
    (rotation, Vec3::new(t.x, t.y, t.z) * (2.0 / n2))
}

/// Index of the pivot influence: the largest weight, the first such on ties.
fn pivot_index(inputs: &[(DualQuat, f32)]) -> usize {
    let mut best = 0;
    for (i, &(_, w)) in inputs.iter().enumerate() {
        if w > inputs[best].1 {
            best = i;
        }
    }
    best
}

/// Dual-quaternion linear blending (Kavan et al.): `normalize(Σ wᵢ sᵢ qᵢ)` where `sᵢ = ±1`
/// aligns each `qᵢ` with the pivot (the input with the largest weight; the first on ties), so
/// that `q` and `−q` blend alike. Weights are used as given (not normalised: normalisation of
/// the sum makes a common factor irrelevant). An empty or all-zero input gives the identity.
#[must_use]
pub fn dlb(inputs: &[(DualQuat, f32)]) -> DualQuat {
    if inputs.is_empty() {
        return DualQuat::IDENTITY;
    }
    let pivot = inputs[pivot_index(inputs)].0;
    let mut r = Vec4::ZERO;
    let mut d = Vec4::ZERO;
    for &(q, w) in inputs {
        let s = if pivot.dot_real(q) < 0.0 { -w } else { w };
        r += Vec4::from(q.real) * s;
        d += Vec4::from(q.dual) * s;
    }
    DualQuat::from_parts(q_from_vec4(r), q_from_vec4(d)).normalize()
}

/// Settings for [`dib`]: stop when the mean twist's norm (radians plus distance units) is
/// below `tolerance`, or after `max_iterations`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DibSettings {
    /// Convergence threshold on `|Σ wᵢ log(μ⁻¹ xᵢ)|`.
    pub tolerance: f32,
    /// Iteration cap.
    pub max_iterations: u32,
}

impl Default for DibSettings {
    fn default() -> Self {
        Self {
            tolerance: 1e-7,
            max_iterations: 16,
        }
    }
}

/// Dual-quaternion iterative blending: the weighted screw average of the inputs.
///
/// Starting from [`dlb`], iterates `μ ← μ · exp(Σ wᵢ log(μ⁻¹ xᵢ))` with weights normalised
/// to sum 1, until the update is below `settings.tolerance` or the iteration cap is hit. Each
/// `log` takes the short path, so input signs do not matter, and the sum does not depend on
/// input order except through rounding. For two inputs the fixed point is exactly
/// `sclerp(x₀, x₁, w₁)`. Negative or zero total weight gives the identity.
#[must_use]
pub fn dib(inputs: &[(DualQuat, f32)], settings: DibSettings) -> DualQuat {
    let total: f32 = inputs.iter().map(|&(_, w)| w).sum();
    if inputs.is_empty() || total <= 0.0 || !total.is_finite() {
        return DualQuat::IDENTITY;
    }
    let mut mu = dlb(inputs);
    for _ in 0..settings.max_iterations {
        let inv = mu.conjugate();
        let mut omega = glam::DVec3::ZERO;
        let mut v = glam::DVec3::ZERO;
        for &(x, w) in inputs {
            let xi = (inv * x.normalize()).log();
            let wn = (w / total) as f64;
            omega += xi.omega.as_dvec3() * wn;
            v += xi.v.as_dvec3() * wn;
        }
        let step = Twist::new(omega.as_vec3(), v.as_vec3());
        mu = (mu * DualQuat::exp(step)).normalize();
        if (omega.length() + v.length()) < settings.tolerance as f64 {
            break;
        }
    }
    mu.canonical()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dq(axis: Vec3, angle: f32, t: Vec3) -> DualQuat {
        DualQuat::from_rotation_translation(Quat::from_axis_angle(axis.normalize(), angle), t)
    }

    fn close(a: DualQuat, b: DualQuat, eps: f32) -> bool {
        let (a, b) = (a.canonical(), b.canonical());
        Vec4::from(a.real).abs_diff_eq(Vec4::from(b.real), eps)
            && Vec4::from(a.dual).abs_diff_eq(Vec4::from(b.dual), eps)
    }

    #[test]
    fn translation_and_point_transform_match_matrix() {
        let q = dq(Vec3::new(1.0, 2.0, 3.0), 1.1, Vec3::new(0.5, -2.0, 4.0));
        let m = q.to_mat4();
        let p = Vec3::new(0.3, 0.7, -1.2);
        assert!(q
            .transform_point(p)
            .abs_diff_eq(m.transform_point3(p), 1e-5));
        assert!(close(DualQuat::from_mat4(&m), q, 1e-6));
    }

    #[test]
    fn composition_matches_matrix_product() {
        let a = dq(Vec3::Y, 0.7, Vec3::new(1.0, 0.0, 0.0));
        let b = dq(Vec3::X, -1.3, Vec3::new(0.0, 2.0, 1.0));
        let ab = (a * b).to_mat4();
        assert!(ab.abs_diff_eq(a.to_mat4() * b.to_mat4(), 1e-5));
        assert!(close(a * a.inverse(), DualQuat::IDENTITY, 1e-6));
    }

    #[test]
    fn screw_round_trip() {
        let q = dq(Vec3::new(0.2, 1.0, -0.4), 2.2, Vec3::new(3.0, -1.0, 0.5));
        let s = q.screw();
        assert!(close(DualQuat::from_screw(s), q, 1e-5), "{s:?}");
        let pure = DualQuat::from_translation(Vec3::new(0.0, 3.0, 4.0));
        let s = pure.screw();
        assert_eq!(s.angle, 0.0);
        assert!((s.displacement - 5.0).abs() < 1e-5 && s.pitch().is_infinite());
    }

    #[test]
    fn sclerp_endpoints_and_halfway_power() {
        let a = dq(Vec3::Z, 0.3, Vec3::new(1.0, 0.0, 0.0));
        let b = dq(Vec3::X, 2.0, Vec3::new(0.0, 1.0, 2.0));
        assert!(close(sclerp(a, b, 0.0), a, 1e-6));
        assert!(close(sclerp(a, b, 1.0), b, 1e-5));
        let mid = sclerp(a, b, 0.5);
        let rel = mid.conjugate() * b;
        let rel0 = a.conjugate() * mid;
        assert!(close(rel, rel0, 1e-5), "equal halves");
    }

    #[test]
    fn sclerp_at_180_degrees_is_finite_and_deterministic() {
        let a = DualQuat::IDENTITY;
        let b = dq(Vec3::Y, core::f32::consts::PI, Vec3::new(0.0, 0.0, 1.0));
        let m = sclerp(a, b, 0.5);
        assert!(m.real.is_finite() && m.dual.is_finite());
        assert!(close(sclerp(a, b.negate(), 0.5), m, 1e-6));
    }

    #[test]
    fn powf_equals_exp_of_scaled_log() {
        // Angles from 0 through the series thresholds (θ, sθ < 0.1 and < 1e-4) to 180°,
        // both signs of q, non-unit inputs, and powers in and beyond [0, 1].
        let axis = Vec3::new(0.3, -0.8, 0.5);
        let t = Vec3::new(1.5, -0.25, 2.0);
        let mut worst = 0.0f32;
        for angle in [
            0.0,
            1e-6,
            5e-5,
            0.05,
            0.099,
            0.101,
            0.7,
            2.0,
            3.0,
            core::f32::consts::PI,
        ] {
            for s in [0.0, 1e-3, 0.25, 0.5, 0.9, 1.0, -0.5, 2.0] {
                let q = dq(axis, angle, t);
                for q in [
                    q,
                    q.negate(),
                    DualQuat::from_parts(q.real * 2.0, q.dual * 2.0),
                ] {
                    let (got, expected) = (q.powf(s), DualQuat::exp(q.log().scale(s)));
                    let r = got.real.dot(expected.real).abs();
                    assert!(
                        r > 1.0 - 1e-6,
                        "angle {angle} s {s}: {got:?} vs {expected:?}"
                    );
                    let d = got.translation().distance(expected.translation());
                    assert!(d < 2e-6 * (1.0 + s.abs()) * t.length(), "{angle} {s}: {d}");
                    worst = worst.max(d);
                }
            }
        }
        // A pure translation scales linearly; the identity stays the identity.
        let p = DualQuat::from_translation(t).powf(0.3);
        assert!(p.translation().abs_diff_eq(t * 0.3, 1e-6));
        assert_eq!(DualQuat::IDENTITY.powf(0.7), DualQuat::IDENTITY);
        eprintln!("powf vs exp(s log q): max translation gap {worst:e}");
    }

    /// Random rigid motions: angles over the whole range (180° included), both signs,
    /// translations up to 10 units.
    fn random_motions(count: usize, seed: u64) -> Vec<DualQuat> {
        let mut rng = crate::test_rng::Xorshift::new(seed);
        let mut rand = move || rng.unit();
        (0..count)
            .map(|i| {
                let axis = Vec3::new(rand() - 0.5, rand() - 0.5, rand() - 0.5);
                let angle = match i % 7 {
                    0 => core::f32::consts::PI,
                    1 => 1e-5 * rand(),
                    _ => rand() * core::f32::consts::PI,
                };
                let t = Vec3::new(rand() - 0.5, rand() - 0.5, rand() - 0.5) * 20.0;
                let q = dq(axis, angle, t);
                if i % 2 == 0 {
                    q.negate()
                } else {
                    q
                }
            })
            .collect()
    }

    #[test]
    fn half_power_equals_screw_power() {
        // Against the f64 screw power (what `powf` takes for every other exponent), on unit
        // and non-unit inputs of either sign; it squares back to the input's motion.
        let mut worst = (0.0f32, 0.0f32);
        for q in random_motions(3000, 0x9e37_79b9_7f4a_7c15) {
            for q in [q, DualQuat::from_parts(q.real * 3.0, q.dual * 3.0)] {
                let got = q.half_power();
                let (r, t) = screw_power_f64(q, 0.5);
                let angle = crate::math::rotation_distance(got.rotation(), r);
                let gap = got.translation().distance(t);
                let scale = 1.0 + q.translation().length();
                worst = (worst.0.max(angle), worst.1.max(gap / scale));
                assert!(got.is_normalized() && got.real.w >= 0.0, "{q:?}");
                let back = got * got;
                assert!(
                    crate::math::rotation_distance(back.rotation(), q.rotation()) < 2e-6,
                    "{q:?}"
                );
                assert!(
                    back.translation().distance(q.translation()) < 2e-6 * scale,
                    "{q:?}"
                );
            }
        }
        eprintln!(
            "half_power vs f64 screw power: max rotation gap {:.2e} rad, translation {:.2e} × (1 + |t|)",
            worst.0, worst.1
        );
        assert!(worst.0 < 1e-6 && worst.1 < 1e-6, "{worst:?}");
        assert_eq!(DualQuat::IDENTITY.half_power(), DualQuat::IDENTITY);
        let zero = DualQuat::from_parts(Quat::from_xyzw(0.0, 0.0, 0.0, 0.0), Quat::IDENTITY);
        assert_eq!(zero.half_power(), DualQuat::IDENTITY);
    }

    #[test]
    fn sclerp_halfway_equals_screw_power() {
        // The closed form at t = 0.5 against the general path's formula a (a* b)^½ with the
        // f64 screw power, on random pairs of either sign, 180° apart included.
        let motions = random_motions(3000, 0x5851_f42d_4c95_7f2d);
        let mut worst = (0.0f32, 0.0f32);
        for pair in motions.chunks_exact(2) {
            let (a, b) = (pair[0], pair[1]);
            for b in [b, a * dq(Vec3::Y, core::f32::consts::PI, Vec3::X)] {
                let got = sclerp(a, b, 0.5);
                let (an, mut bn) = (a.normalize(), b.normalize());
                if an.dot_real(bn) < 0.0 {
                    bn = bn.negate();
                }
                let (r, t) = screw_power_f64(an.conjugate() * bn, 0.5);
                let expected = an * DualQuat::from_rotation_translation(r, t);
                let angle = crate::math::rotation_distance(got.rotation(), expected.rotation());
                // Relative to the inputs' translations: the midpoint's own can be far
                // smaller (two poses on either side of the origin), its rounding is not.
                let scale = 1.0 + a.translation().length().max(b.translation().length());
                let gap = got.translation().distance(expected.translation()) / scale;
                worst = (worst.0.max(angle), worst.1.max(gap));
                assert!(got.is_normalized(), "{a:?} {b:?}");
            }
        }
        eprintln!("sclerp(a, b, 0.5) closed form vs screw power: {worst:?}");
        assert!(worst.0 < 1e-6 && worst.1 < 1e-6, "{worst:?}");
    }

    #[test]
    fn dlb_pair_equals_dlb() {
        let motions = random_motions(2000, 0x2545_f491_4f6c_dd1d);
        let weights = [(0.5, 0.5), (0.3, 0.7), (0.9, 0.1), (1.0, 0.0), (0.0, 0.0)];
        let mut worst = (0.0f32, 0.0f32);
        for (k, pair) in motions.chunks_exact(2).enumerate() {
            let (wa, wb) = weights[k % weights.len()];
            let (a, b) = (pair[0], pair[1]);
            let (r, t) = dlb_pair(a, wa, b, wb);
            let (er, et) = dlb(&[(a, wa), (b, wb)]).to_rotation_translation();
            // Same sign of the rotation (same pivot rule), same motion.
            assert!(r.dot(er) > 0.0, "{k}");
            worst.0 = worst.0.max(crate::math::rotation_distance(r, er));
            worst.1 = worst.1.max(t.distance(et) / (1.0 + et.length()));
        }
        eprintln!("dlb_pair vs dlb: {worst:?}");
        assert!(worst.0 < 1e-6 && worst.1 < 1e-6, "{worst:?}");
        let nan = DualQuat::from_parts(Quat::from_xyzw(f32::NAN, 0.0, 0.0, 1.0), Quat::IDENTITY);
        assert_eq!(
            dlb_pair(nan, 0.5, DualQuat::IDENTITY, 0.5),
            (Quat::IDENTITY, Vec3::ZERO)
        );
    }

    #[test]
    fn dib_of_two_is_sclerp() {
        let a = dq(Vec3::new(1.0, 1.0, 0.0), 0.4, Vec3::new(1.0, 0.0, 0.0));
        let b = dq(Vec3::new(0.0, 1.0, 1.0), 1.9, Vec3::new(0.0, -1.0, 3.0));
        for &w in &[0.1f32, 0.5, 0.8] {
            let avg = dib(&[(a, 1.0 - w), (b.negate(), w)], DibSettings::default());
            assert!(close(avg, sclerp(a, b, w), 1e-5), "w = {w}");
        }
    }
}
