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
//! - [`rotation`]: angle-axis, quaternion, matrix; slerp; canonical forms; validity check.
//! - [`euler`]: the 12 Euler sequences, intrinsic and extrinsic.
//! - [`se3`]: twists, exp/log of SO(3) and SE(3).
//! - [`dual_quat`]: dual quaternions, screws, ScLERP, DLB, DIB.
//! - [`convert`](mod@convert): any form to any form as numbers (behind `rigblend convert`).
//!
//! Conversions compute in f64 and round to f32 once.

pub mod convert;
pub mod dual_quat;
pub mod euler;
pub mod rotation;
pub mod se3;

pub use convert::{convert, convert_named, ConvertError, Form};
pub use dual_quat::{dib, dlb, rotation_distance, sclerp, DibSettings, DualQuat, Screw};
pub use euler::{EulerConvention, EulerSequence};
pub use rotation::{canonical_quat, slerp, slerp_long};
pub use se3::{so3_exp, so3_log, Twist};
