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
//! - [`authoring`]: a small deterministic glTF writer; it generates the rigs in `assets/`.
//!
//! # Example
//!
//! Blend two clips of a bundled rig with ScLERP and skin it with DQS:
//!
//! ```
//! use rigblend::anim::{ClipWeight, Evaluator, PoseRequest};
//! use rigblend::skin::{ScenePoser, SkinningMethod};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/character.glb");
//! let rig = rigblend::gltf_import::load(path.as_ref())?;
//! let clips = [
//!     ClipWeight { clip: rig.find_clip("walk").unwrap(), weight: 0.5 },
//!     ClipWeight { clip: rig.find_clip("wave").unwrap(), weight: 0.5 },
//! ];
//! let mut evaluator = Evaluator::new(&rig);
//! let frame = evaluator.evaluate(&rig, &PoseRequest::new(&clips, 0.5))?;
//! let mut poser = ScenePoser::new();
//! let posed = poser.pose(&rig, frame, SkinningMethod::Dqs)?;
//! assert_eq!(posed.len(), 5); // five primitives (one per material), all skinned
//! assert!(posed.iter().all(|p| p.skinned && p.positions.iter().all(|v| v.is_finite())));
//! # Ok(()) }
//! ```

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
