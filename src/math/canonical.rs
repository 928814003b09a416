//! The one sign rule for the double cover: `q` and `−q` are the same rotation, so every
//! canonical output (quaternions, dual quaternions, rotation vectors at 180°) picks its
//! representative with [`needs_sign_flip`]. A leaf module, so that every other math module
//! can use it without import cycles.

/// The sign-canonicalisation rule shared by quaternions, dual quaternions and twists
/// (`q` and `−q` are one rotation): `true` when `[w, x, y, z]` must be negated to get
/// `w > 0`, or at `w = 0` the first nonzero of `x, y, z` positive.
#[inline]
#[must_use]
pub(crate) fn needs_sign_flip<T: PartialOrd + Default + Copy>([w, x, y, z]: [T; 4]) -> bool {
    let zero = T::default();
    let first_nonzero = [w, x, y, z]
        .into_iter()
        .find(|&c| c != zero)
        .unwrap_or(zero);
    first_nonzero < zero
}
