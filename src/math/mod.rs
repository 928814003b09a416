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

pub mod dual_quat;
pub mod se3;

pub use dual_quat::{dib, dlb, rotation_distance, sclerp, DibSettings, DualQuat, Screw};
pub use se3::{so3_exp, so3_log, Twist};
