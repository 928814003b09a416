//! rigblend: glTF skeletal animation with dual-quaternion skinning, ScLERP blending,
//! and a deterministic renderer whose CPU and GPU paths agree pixel for pixel.
//!
//! ```text
//!  .glb/.gltf ──import──▶ Rig (nodes, skins, meshes, materials, images, clips)
//!                           │
//!  time t, clip weights ──▶ sample ──▶ blend (ScLERP/DIB | DLB, masks, additive)
//!                           │            local pose per node
//!                           ▼
//!                      world pose ──▶ skin palette (matrix, dual quaternion + scale/shear)
//!                           ▼
//!               skin (morph, then DQS | LBS) ── CPU or GPU ──▶ vertex buffers
//!                           ▼
//!               raster (fixed point) ──▶ shade ──▶ image (PNG, GIF, APNG)
//! ```
//!
//! Modules:
//! - [`math`]: rotation and rigid-motion formalisms, dual quaternions, ScLERP, DLB, DIB.
//! - [`gltf_import`]: the only module that touches the `gltf` crate; produces a [`anim::Rig`].
//! - [`anim`]: clip sampling, pose blending, world poses and skin palettes.
//! - [`skin`]: CPU morph targets, linear blend skinning and dual-quaternion skinning.
//! - [`render`]: camera, fixed-point raster, shading, image encoding.
//! - [`gpu`]: the wgpu compute path that mirrors [`skin`] and [`render`].

pub mod anim;
pub mod authoring;
pub mod gltf_import;
pub mod gpu;
pub mod math;
pub mod render;
pub mod skin;

/// The README's Rust examples, compiled as doctests so they stay true.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
