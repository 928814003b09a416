//! Conversion between any two rotation or rigid-motion forms, as flat lists of numbers (the
//! engine of `rigblend convert`).
//!
//! | form                               | numbers                                  |
//! |------------------------------------|------------------------------------------|
//! | `matrix`                           | 9, row-major                             |
//! | `quat`                             | `[w, x, y, z]`                           |
//! | `axis-angle`                       | `[ω1, ω2, ω3]`, radians                  |
//! | `euler:intrinsic:ABC`              | `[θ1, θ2, θ3]`, `R = R_A R_B R_C`        |
//! | `euler:extrinsic:ABC`              | `[θ1, θ2, θ3]`, `R = R_C R_B R_A`        |
//! | `homogeneous`                      | 16, row-major, last row `0 0 0 1`        |
//! | `twist`                            | `[ω1, ω2, ω3, v1, v2, v3]`               |
//! | `dual-quat`                        | `[rw, rx, ry, rz, dw, dx, dy, dz]`       |
//! | `euler-position:intrinsic:ABC`     | `[θ1, θ2, θ3, t1, t2, t3]`               |
//! | `euler-position:extrinsic:ABC`     | `[θ1, θ2, θ3, t1, t2, t3]`               |
//!
//! Rules:
//! - Every input is decoded, in f64, to a unit quaternion and a translation; the output is
//!   encoded from those and rounded to f32 once.
//! - A rotation form converts to a rigid form with zero translation. A rigid form converts to
//!   a rotation form only when its translation is zero within
//!   [`TRANSLATION_ZERO_TOLERANCE`] × the input's scale (`max(1, largest |value|)`), which
//!   absorbs the rounding of, e.g., a dual quaternion's dual part.
//! - Outputs are canonical: quaternion and dual-quaternion real part with `w ≥ 0` (at `w = 0`,
//!   first nonzero of `x, y, z` positive), angle-axis and twist with `|ω| ∈ [0, π]`, Euler
//!   angles as in [`EulerSequence`](super::EulerSequence) (incl. its gimbal-lock rule), `-0` written as `0`.
//! - A non-unit quaternion (or dual quaternion) stands for the rotation (motion) it
//!   represents; a zero real part is an error. A matrix must be a rotation within
//!   [`ROTATION_TOLERANCE`] (orthonormal and det +1); a homogeneous matrix's last row must be
//!   `0 0 0 1` within the same tolerance.

use core::fmt;
use core::str::FromStr;

use glam::{DMat3, DQuat, DVec3};

use super::error::ConvertError;
use super::euler::{euler_to_quat_f64, mat3_to_euler_f64, EulerConvention, EulerSequence};
use super::rotation::{
    canonical_quat_f64, dmat3_from_rows, mat3_to_quat_f64, quat_to_mat3_f64, unit_quat_f64,
    RotationDefect,
};
use super::se3::{so3_exp_f64, so3_log_f64, v_inverse_apply_f64, v_matrix_apply_f64};

/// How far from a rotation an input matrix may be (orthonormality and `|det − 1|`).
pub const ROTATION_TOLERANCE: f64 = 1e-3;

/// Relative tolerance for "the translation is zero" when converting to a rotation form.
pub const TRANSLATION_ZERO_TOLERANCE: f64 = 1e-6;

/// A rotation or rigid-motion formalism, as named on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Form {
    /// 3×3 rotation matrix, 9 numbers row-major.
    Matrix,
    /// Quaternion `[w, x, y, z]`.
    Quat,
    /// Rotation vector `ω = θ ê`.
    AxisAngle,
    /// Euler angles `[θ1, θ2, θ3]`.
    Euler(EulerConvention, EulerSequence),
    /// Homogeneous 4×4 matrix, 16 numbers row-major.
    Homogeneous,
    /// Twist `[ω, v]`.
    Twist,
    /// Dual quaternion `[rw, rx, ry, rz, dw, dx, dy, dz]`.
    DualQuat,
    /// Euler angles and position `[θ1, θ2, θ3, t1, t2, t3]`.
    EulerPosition(EulerConvention, EulerSequence),
}

impl Form {
    /// Every form: the three rotation forms, the 24 Euler variants, the three rigid forms and
    /// the 24 Euler-position variants.
    #[must_use]
    pub fn all() -> Vec<Self> {
        let mut forms = vec![Self::Matrix, Self::Quat, Self::AxisAngle];
        for conv in EulerConvention::ALL {
            forms.extend(EulerSequence::ALL.iter().map(|&s| Self::Euler(conv, s)));
        }
        forms.extend([Self::Homogeneous, Self::Twist, Self::DualQuat]);
        for conv in EulerConvention::ALL {
            forms.extend(
                EulerSequence::ALL
                    .iter()
                    .map(|&s| Self::EulerPosition(conv, s)),
            );
        }
        forms
    }

    /// How many numbers the form takes.
    #[must_use]
    pub fn value_count(self) -> usize {
        match self {
            Self::Matrix => 9,
            Self::Quat => 4,
            Self::AxisAngle | Self::Euler(..) => 3,
            Self::Homogeneous => 16,
            Self::Twist | Self::EulerPosition(..) => 6,
            Self::DualQuat => 8,
        }
    }

    /// `true` for rigid-motion forms (with a translation).
    #[must_use]
    pub fn is_rigid(self) -> bool {
        matches!(
            self,
            Self::Homogeneous | Self::Twist | Self::DualQuat | Self::EulerPosition(..)
        )
    }
}

impl fmt::Display for Form {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Matrix => f.write_str("matrix"),
            Self::Quat => f.write_str("quat"),
            Self::AxisAngle => f.write_str("axis-angle"),
            Self::Euler(c, s) => write!(f, "euler:{}:{s}", c.name()),
            Self::Homogeneous => f.write_str("homogeneous"),
            Self::Twist => f.write_str("twist"),
            Self::DualQuat => f.write_str("dual-quat"),
            Self::EulerPosition(c, s) => write!(f, "euler-position:{}:{s}", c.name()),
        }
    }
}

impl FromStr for Form {
    type Err = ConvertError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let simple = match s {
            "matrix" => Some(Self::Matrix),
            "quat" => Some(Self::Quat),
            "axis-angle" => Some(Self::AxisAngle),
            "homogeneous" => Some(Self::Homogeneous),
            "twist" => Some(Self::Twist),
            "dual-quat" => Some(Self::DualQuat),
            _ => None,
        };
        if let Some(form) = simple {
            return Ok(form);
        }
        let mut parts = s.split(':');
        let (head, conv, seq) = (parts.next(), parts.next(), parts.next());
        let unknown = || ConvertError::UnknownForm { text: s.to_owned() };
        if parts.next().is_some() {
            return Err(unknown());
        }
        match (head, conv, seq) {
            (Some(h @ ("euler" | "euler-position")), Some(conv), Some(seq)) => {
                let conv: EulerConvention = conv.parse()?;
                let seq: EulerSequence = seq.parse()?;
                Ok(if h == "euler" {
                    Self::Euler(conv, seq)
                } else {
                    Self::EulerPosition(conv, seq)
                })
            }
            _ => Err(unknown()),
        }
    }
}

/// A decoded motion: unit rotation, then translation.
#[derive(Clone, Copy, Debug)]
struct Motion {
    rotation: DQuat,
    translation: DVec3,
}

fn rows3(v: &[f64], stride: usize) -> [[f64; 3]; 3] {
    let mut rows = [[0.0; 3]; 3];
    for (r, row) in rows.iter_mut().enumerate() {
        row.copy_from_slice(&v[r * stride..r * stride + 3]);
    }
    rows
}

fn checked_rotation(form: Form, m: &DMat3) -> Result<DQuat, ConvertError> {
    let defect = RotationDefect::of(m);
    if !defect.is_rotation(ROTATION_TOLERANCE) {
        return Err(ConvertError::NotARotation {
            form: form.to_string(),
            orthonormality_error: defect.orthonormality_error,
            determinant: defect.determinant,
            tolerance: ROTATION_TOLERANCE,
        });
    }
    Ok(mat3_to_quat_f64(m))
}

fn quat_wxyz(v: &[f64]) -> DQuat {
    DQuat::from_xyzw(v[1], v[2], v[3], v[0])
}

fn decode(form: Form, v: &[f64]) -> Result<Motion, ConvertError> {
    let zero_quat = || ConvertError::ZeroQuaternion {
        form: form.to_string(),
    };
    let rigid = |rotation, translation| Motion {
        rotation,
        translation,
    };
    let rot = |rotation| rigid(rotation, DVec3::ZERO);
    let v3 = |i: usize| DVec3::new(v[i], v[i + 1], v[i + 2]);
    Ok(match form {
        Form::Matrix => rot(checked_rotation(form, &dmat3_from_rows(rows3(v, 3)))?),
        Form::Quat => rot(unit_quat_f64(quat_wxyz(v)).ok_or_else(zero_quat)?),
        Form::AxisAngle => rot(so3_exp_f64(v3(0))),
        Form::Euler(conv, seq) => rot(euler_to_quat_f64(seq, conv, [v[0], v[1], v[2]])),
        Form::Homogeneous => {
            let last = [v[12], v[13], v[14], v[15]];
            let off = last
                .iter()
                .zip([0.0, 0.0, 0.0, 1.0])
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            if off > ROTATION_TOLERANCE {
                return Err(ConvertError::NotAffine { row: last });
            }
            let r = checked_rotation(form, &dmat3_from_rows(rows3(v, 4)))?;
            rigid(r, DVec3::new(v[3], v[7], v[11]))
        }
        Form::Twist => {
            let (omega, lin) = (v3(0), v3(3));
            rigid(so3_exp_f64(omega), v_matrix_apply_f64(omega, lin))
        }
        Form::DualQuat => {
            let real = quat_wxyz(&v[0..4]);
            let dual = quat_wxyz(&v[4..8]);
            let n = real.length();
            if n == 0.0 || !n.is_finite() {
                return Err(zero_quat());
            }
            let r = real * (1.0 / n);
            let d = dual * (1.0 / n);
            // Drop the part of d along r: it is not a rigid motion (r · d = 0 for unit ones).
            let d = d - r * r.dot(d);
            let t = d * r.conjugate() * 2.0;
            rigid(r, DVec3::new(t.x, t.y, t.z))
        }
        Form::EulerPosition(conv, seq) => {
            rigid(euler_to_quat_f64(seq, conv, [v[0], v[1], v[2]]), v3(3))
        }
    })
}

fn encode(form: Form, m: &Motion) -> Vec<f64> {
    let q = canonical_quat_f64(m.rotation);
    let t = m.translation;
    let matrix_rows = || quat_to_mat3_f64(q);
    match form {
        Form::Matrix => {
            let r = super::rotation::dmat3_to_rows(&matrix_rows());
            r.iter().flatten().copied().collect()
        }
        Form::Quat => vec![q.w, q.x, q.y, q.z],
        Form::AxisAngle => so3_log_f64(q).to_array().to_vec(),
        Form::Euler(conv, seq) => mat3_to_euler_f64(seq, conv, &matrix_rows()).to_vec(),
        Form::Homogeneous => {
            let r = super::rotation::dmat3_to_rows(&matrix_rows());
            let mut out = Vec::with_capacity(16);
            for (row, tr) in r.iter().zip(t.to_array()) {
                out.extend_from_slice(row);
                out.push(tr);
            }
            out.extend_from_slice(&[0.0, 0.0, 0.0, 1.0]);
            out
        }
        Form::Twist => {
            let omega = so3_log_f64(q);
            let lin = v_inverse_apply_f64(omega, t);
            [omega.to_array(), lin.to_array()].concat()
        }
        Form::DualQuat => {
            let d = DQuat::from_xyzw(t.x, t.y, t.z, 0.0) * q * 0.5;
            vec![q.w, q.x, q.y, q.z, d.w, d.x, d.y, d.z]
        }
        Form::EulerPosition(conv, seq) => {
            let a = mat3_to_euler_f64(seq, conv, &matrix_rows());
            [a, t.to_array()].concat()
        }
    }
}

/// Converts `values` given in form `from` to form `to`, following the rules of the module
/// docs. Inputs are f64 (so that text with more digits than f32 is not rounded twice) but
/// must lie in f32 range; the result is f32.
///
/// # Errors
/// [`ConvertError`] for a wrong count, a non-finite or out-of-range number, a matrix that is
/// not a rotation, a non-affine homogeneous matrix, a zero quaternion, a translation asked
/// for as a rotation, or a result beyond f32.
pub fn convert(from: Form, to: Form, values: &[f64]) -> Result<Vec<f32>, ConvertError> {
    if values.len() != from.value_count() {
        return Err(ConvertError::WrongCount {
            form: from.to_string(),
            expected: from.value_count(),
            actual: values.len(),
        });
    }
    let mut scale = 1.0f64;
    for (index, &value) in values.iter().enumerate() {
        if !value.is_finite() {
            return Err(ConvertError::NonFinite { index, value });
        }
        if value.abs() > f32::MAX as f64 {
            return Err(ConvertError::OutOfRange { index, value });
        }
        scale = scale.max(value.abs());
    }
    let motion = decode(from, values)?;
    if !to.is_rigid() {
        let tolerance = TRANSLATION_ZERO_TOLERANCE * scale;
        if motion.translation.length() > tolerance {
            return Err(ConvertError::TranslationNotZero {
                from: from.to_string(),
                to: to.to_string(),
                translation: motion.translation.to_array(),
                tolerance,
            });
        }
    }
    let out: Vec<f32> = encode(to, &motion)
        .into_iter()
        // `+ 0.0` turns −0 into +0, so printed results carry no stray signs.
        .map(|x| x as f32 + 0.0)
        .collect();
    if out.iter().any(|x| !x.is_finite()) {
        return Err(ConvertError::OutputOverflow { to: to.to_string() });
    }
    Ok(out)
}

/// Parses both form names, then [`convert`]s.
///
/// # Errors
/// [`ConvertError::UnknownForm`] (or an unknown Euler sequence or convention) for a bad
/// name, otherwise those of [`convert`].
pub fn convert_named(from: &str, to: &str, values: &[f64]) -> Result<Vec<f32>, ConvertError> {
    let from: Form = from.parse()?;
    let to: Form = to.parse()?;
    convert(from, to, values)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn form_names_round_trip() {
        for form in Form::all() {
            assert_eq!(form.to_string().parse::<Form>().unwrap(), form);
        }
        assert_eq!(Form::all().len(), 54);
        for bad in [
            "mat",
            "euler:xyz",
            "euler:intrinsic:xxz",
            "euler:sideways:xyz",
            "quat:",
        ] {
            assert!(bad.parse::<Form>().is_err(), "{bad}");
        }
    }

    #[test]
    fn rotation_to_rigid_has_zero_translation_and_back_requires_it() {
        let h = convert(Form::AxisAngle, Form::Homogeneous, &[0.0, 0.0, 1.0]).unwrap();
        assert_eq!(&h[12..], &[0.0, 0.0, 0.0, 1.0]);
        assert_eq!([h[3], h[7], h[11]], [0.0, 0.0, 0.0]);
        let err = convert(Form::Twist, Form::Quat, &[0.0, 0.0, 1.0, 1.0, 0.0, 0.0]).unwrap_err();
        assert!(
            matches!(err, ConvertError::TranslationNotZero { .. }),
            "{err}"
        );
        let ok = convert(Form::Twist, Form::Quat, &[0.0, 0.0, 1.0, 0.0, 0.0, 0.0]).unwrap();
        assert!((ok[0] - 0.5f32.cos()).abs() < 1e-7);
    }

    #[test]
    fn bad_inputs_are_typed_errors() {
        let e = convert(Form::Quat, Form::Matrix, &[1.0, 0.0]).unwrap_err();
        assert!(matches!(
            e,
            ConvertError::WrongCount {
                expected: 4,
                actual: 2,
                ..
            }
        ));
        let e = convert(Form::Quat, Form::Matrix, &[1.0, f64::NAN, 0.0, 0.0]).unwrap_err();
        assert!(matches!(e, ConvertError::NonFinite { index: 1, .. }));
        let e = convert(Form::Quat, Form::Matrix, &[0.0; 4]).unwrap_err();
        assert!(matches!(e, ConvertError::ZeroQuaternion { .. }));
        let scaled = [2.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 2.0];
        let e = convert(Form::Matrix, Form::Quat, &scaled).unwrap_err();
        assert!(matches!(e, ConvertError::NotARotation { .. }), "{e}");
        let mut h = [0.0; 16];
        h[0] = 1.0;
        h[5] = 1.0;
        h[10] = 1.0;
        h[14] = 1.0;
        let e = convert(Form::Homogeneous, Form::Twist, &h).unwrap_err();
        assert!(matches!(e, ConvertError::NotAffine { .. }), "{e}");
        let e = convert(Form::AxisAngle, Form::Quat, &[1e39, 0.0, 0.0]).unwrap_err();
        assert!(matches!(e, ConvertError::OutOfRange { index: 0, .. }));
    }

    #[test]
    fn outputs_are_canonical() {
        let q = convert(Form::Quat, Form::Quat, &[-0.5, 0.5, 0.5, 0.5]).unwrap();
        assert_eq!(q, vec![0.5, -0.5, -0.5, -0.5]);
        // A 270° rotation vector comes back as the 90° one the other way.
        let w = convert(Form::AxisAngle, Form::AxisAngle, &[0.0, 0.0, 4.712_388_98]).unwrap();
        assert!((w[2] + core::f32::consts::FRAC_PI_2).abs() < 1e-6, "{w:?}");
        let d = convert(
            Form::DualQuat,
            Form::DualQuat,
            &[-1.0, 0.0, 0.0, 0.0, 0.0, -0.5, 0.0, 0.0],
        )
        .unwrap();
        assert_eq!(d, vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0]);
    }
}
