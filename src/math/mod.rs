//! Rotation and rigid-motion formalisms and the conversions between them.
//!
//! | rotation (SO(3))      | rigid motion (SE(3))                   |
//! |-----------------------|----------------------------------------|
//! | rotation matrix       | homogeneous 4×4 matrix                 |
//! | angle-axis ω = θê     | twist ξ = (ω, v)                       |
//! | quaternion            | dual quaternion q = r + ε d, d = ½ t r |
//! | Euler angles (12 seq) | Euler angles + position                |
//! | log/exp SO(3)         | log/exp SE(3)                          |
//! | slerp                 | ScLERP                                 |
//!
//! Files, leaf first (no file imports one that imports it):
//! - `canonical.rs`: the one sign rule of the double cover.
//! - `se3.rs`: twists, exp/log of SO(3) and SE(3) ([`Twist`], [`so3_exp`], [`so3_log`]).
//! - `rotation.rs`: angle-axis, quaternion, matrix; slerp; canonical forms; validity check.
//! - `euler.rs`: the 12 Euler sequences, intrinsic and extrinsic ([`EulerSequence`]).
//! - `dual_quat.rs`: dual quaternions, screws, ScLERP, DLB, DIB ([`DualQuat`]).
//! - `convert.rs`: any form to any form as numbers ([`convert()`], behind `rigblend convert`).
//! - `error.rs`: [`ConvertError`], the area's one error type.
//!
//! Conversions compute in f64 and round to f32 once.

mod canonical;
mod convert;
mod dual_quat;
mod error;
mod euler;
mod rotation;
mod se3;

pub use convert::{convert, convert_named, Form, ROTATION_TOLERANCE, TRANSLATION_ZERO_TOLERANCE};
pub(crate) use dual_quat::dlb_pair;
pub use dual_quat::{dib, dlb, sclerp, DibSettings, DualQuat, Screw};
pub use error::ConvertError;
pub use euler::{
    euler_to_mat3, euler_to_mat3_f64, euler_to_quat, euler_to_quat_f64, mat3_to_euler,
    mat3_to_euler_f64, quat_to_euler, quat_to_euler_f64, Axis, EulerConvention, EulerSequence,
    GIMBAL_LOCK_THRESHOLD,
};
pub use rotation::{
    axis_angle_to_mat3, axis_angle_to_mat3_f64, canonical_quat, canonical_quat_f64,
    dmat3_from_rows, dmat3_to_rows, is_rotation_matrix, mat3_to_axis_angle, mat3_to_axis_angle_f64,
    mat3_to_quat, mat3_to_quat_f64, quat_inverse, quat_to_axis_angle, quat_to_mat3,
    quat_to_mat3_f64, rotation_distance, rotation_distance_f64, slerp, slerp_long, unit_quat_f64,
    RotationDefect,
};
pub use se3::{
    hat, so3_exp, so3_exp_f64, so3_log, so3_log_f64, v_inverse_apply, v_inverse_apply_f64,
    v_matrix_apply, v_matrix_apply_f64, vee, Twist,
};
