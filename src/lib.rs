//! rigblend: glTF skeletal animation with dual-quaternion skinning, ScLERP blending,
//! and a deterministic renderer whose CPU and GPU paths agree pixel for pixel.
//!
//! ```text
//!  .glb/.gltf ──import──▶ Rig (scene: nodes, skins, meshes, materials, images, clips)
//!                           │          └─▶ instance list (node, mesh, primitive, skin)
//!  time t, clip weights ──▶ anim: sample ──▶ blend (ScLERP/DIB | DLB, masks, additive)
//!                           │                  local pose per node
//!                           ▼
//!                      world pose ──▶ skin palette (matrix, dual quaternion + scale/shear)
//!                           ▼
//!               skin (morph, then DQS | LBS) ── CPU or GPU ──▶ vertex buffers
//!                           ▼
//!               raster (fixed point) ──▶ shade ──▶ output (PNG, GIF, APNG)
//! ```
//!
//! # Layout
//!
//! The modules follow the data flow, one per stage; where a stage runs on the CPU and on
//! the GPU, both halves live in that stage's module, one file apart:
//!
//! - [`math`]: rotation and rigid-motion formalisms, dual quaternions, ScLERP, DLB, DIB.
//! - [`scene`]: the rig document (nodes, meshes, skins, materials, images, cameras, clips)
//!   and its one instance list.
//! - [`import`]: glTF and GLB in (the only module that uses the `gltf` crate), and the GLB
//!   container shared with [`authoring`].
//! - [`anim`]: clip sampling, pose blending, IK, world poses and skin palettes.
//! - [`bake`]: a request evaluated at a fixed rate into keyframe tracks, keyframe
//!   reduction with a world-space bound, and the copy of the source glTF it is written into.
//! - [`skin`]: morph targets, LBS and two-phase DQS: the CPU job and the GPU skinner.
//! - [`raster`]: the frame contract ([`raster::DrawItem`], [`raster::FrameSettings`], one
//!   validation), the camera, the fixed-point raster rules, shading, and the CPU and GPU
//!   renderers that implement them.
//! - [`output`]: PNG, PNG sequences, GIF and APNG, all through one atomic file writer;
//!   image differences.
//! - [`pipeline`]: one frame pipeline (evaluate, skin, draw, frame, render) with reused
//!   buffers, on either backend.
//! - `gpu` (feature `gpu`): the wgpu device the GPU halves run on.
//! - [`names`]: the names users type for the modes (`sclerp`, `dqs`, `pbr`, …), shared by
//!   the CLI and the bindings.
//! - [`authoring`]: a small deterministic glTF writer; it generates the rigs in `assets/`.
//!
//! WGSL lives in the top-level `shaders/`, grouped the same way (`shaders/skin/`,
//! `shaders/raster/`); the constants and uniform layouts it shares with Rust are generated
//! from the Rust definitions ([`raster`] and [`skin`] say which WGSL function mirrors which
//! Rust function).
//!
//! # Feature flags
//!
//! - `gpu` (default): the wgpu compute path (module `gpu`, `skin::GpuSkinner`,
//!   `raster::GpuRenderer`). Pulls in `wgpu` and `pollster`.
//! - `cli` (default, implies `gpu`): the `rigblend` binary. Pulls in `clap`, `indicatif`
//!   and `anyhow`.
//!
//! `cargo build --no-default-features` gives the runtime alone: math, import, anim, skin,
//! the CPU raster and the image outputs.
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
//! let rig = rigblend::import::load(path.as_ref())?;
//! let clips = [
//!     ClipWeight { clip: rig.find_clip("walk").unwrap(), weight: 0.5 },
//!     ClipWeight { clip: rig.find_clip("wave").unwrap(), weight: 0.5 },
//! ];
//! let mut evaluator = Evaluator::new(&rig);
//! let frame = evaluator.evaluate(&rig, &PoseRequest::new(&clips, 0.5))?;
//! let mut poser = ScenePoser::new(&rig);
//! let posed = poser.pose(&rig, frame, SkinningMethod::Dqs)?;
//! assert_eq!(posed.len(), 5); // five primitives (one per material), all skinned
//! assert!(posed.iter().all(|p| p.skinned && p.positions.iter().all(|v| v.is_finite())));
//! # Ok(()) }
//! ```
//!
//! And render it with the frame pipeline:
//!
//! ```
//! use rigblend::anim::{ClipWeight, PoseRequest};
//! use rigblend::pipeline::{CameraSource, FramePipeline};
//! use rigblend::raster::{FrameSettings, Framing, RenderOutput};
//! use rigblend::skin::SkinningMethod;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let path = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/character.glb");
//! let rig = rigblend::import::load(path.as_ref())?;
//! let clips = [ClipWeight { clip: rig.find_clip("walk").unwrap(), weight: 1.0 }];
//! let settings = FrameSettings { width: 64, height: 64, ..FrameSettings::default() };
//! let mut pipeline = FramePipeline::cpu(&rig);
//! let request = PoseRequest::new(&clips, 0.0);
//! let times = [0.0, 0.5, 1.0];
//! let bounds = pipeline.clip_bounds(&request, &times, &[SkinningMethod::Dqs])?;
//! let camera = CameraSource::framed(&bounds, &Framing::default(), 64, 64)?;
//! let mut out = RenderOutput::default();
//! pipeline.render(&request, SkinningMethod::Dqs, &camera, &settings, &mut out)?;
//! assert_eq!(out.rgba8.len(), 64 * 64 * 4);
//! # Ok(()) }
//! ```

pub mod anim;
pub mod authoring;
pub mod bake;
#[cfg(feature = "gpu")]
pub mod gpu;
pub mod import;
pub mod math;
pub mod names;
pub mod output;
pub mod pipeline;
pub mod raster;
pub mod scene;
pub mod skin;
#[cfg(test)]
mod test_rng;

/// The README's Rust examples, compiled as doctests so they stay true.
#[cfg(all(doctest, feature = "gpu"))]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
