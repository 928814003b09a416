//! CPU skinning: morph targets, linear blend skinning, dual-quaternion skinning.
