//! The math area's one error type: parsing forms and converting values.

use thiserror::Error;

/// Errors of the math area: parsing forms and converting values.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ConvertError {
    /// The form name is none of the known forms.
    #[error(
        "unknown form '{text}': expected matrix, quat, axis-angle, euler:intrinsic:ABC, \
         euler:extrinsic:ABC, homogeneous, twist, dual-quat, euler-position:intrinsic:ABC or \
         euler-position:extrinsic:ABC"
    )]
    UnknownForm {
        /// The text given.
        text: String,
    },
    /// The Euler sequence is not one of the 12.
    #[error(
        "unknown Euler sequence '{text}': expected one of xyx xyz xzx xzy yxy yxz yzx yzy zxy \
         zxz zyx zyz"
    )]
    UnknownEulerSequence {
        /// The text given.
        text: String,
    },
    /// The Euler convention is neither `intrinsic` nor `extrinsic`.
    #[error("unknown Euler convention '{text}': expected intrinsic or extrinsic")]
    UnknownEulerConvention {
        /// The text given.
        text: String,
    },
    /// The count of numbers does not match the form.
    #[error("form {form} takes {expected} numbers, got {actual}")]
    WrongCount {
        /// The input form.
        form: String,
        /// Numbers the form takes.
        expected: usize,
        /// Numbers given.
        actual: usize,
    },
    /// An input number is NaN or infinite.
    #[error("value {index} ({value}) is not finite")]
    NonFinite {
        /// Position of the number (0-based).
        index: usize,
        /// The number.
        value: f64,
    },
    /// An input number is finite but beyond the range of f32.
    #[error("value {index} ({value}) is outside the range of f32")]
    OutOfRange {
        /// Position of the number (0-based).
        index: usize,
        /// The number.
        value: f64,
    },
    /// A matrix that is not a rotation within [`ROTATION_TOLERANCE`](super::ROTATION_TOLERANCE).
    #[error(
        "{form} is not a rotation within {tolerance}: max |RᵀR − I| = {orthonormality_error:e}, \
         det = {determinant}"
    )]
    NotARotation {
        /// The input form.
        form: String,
        /// `max |(RᵀR − I)ᵢⱼ|`.
        orthonormality_error: f64,
        /// `det R`.
        determinant: f64,
        /// The tolerance applied.
        tolerance: f64,
    },
    /// A homogeneous matrix whose last row is not `0 0 0 1`.
    #[error("homogeneous matrix's last row is {row:?}, expected [0, 0, 0, 1]")]
    NotAffine {
        /// The last row as given.
        row: [f64; 4],
    },
    /// A quaternion (or dual quaternion's real part) of zero norm, which is no rotation.
    #[error("{form} has a zero (real) quaternion, which represents no rotation")]
    ZeroQuaternion {
        /// The input form.
        form: String,
    },
    /// A rigid motion with a translation, asked for as a pure rotation.
    #[error(
        "cannot convert {from} to {to}: translation {translation:?} is not zero (tolerance \
         {tolerance:e})"
    )]
    TranslationNotZero {
        /// The input form.
        from: String,
        /// The output form.
        to: String,
        /// The translation of the input.
        translation: [f64; 3],
        /// The absolute tolerance applied.
        tolerance: f64,
    },
    /// The result does not fit f32.
    #[error("the {to} result overflows f32")]
    OutputOverflow {
        /// The output form.
        to: String,
    },
}
