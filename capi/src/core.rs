//! The safe half of the C API: handles as Rust values, requests as Rust types, every failure
//! as an [`Error`] carrying its status and one-line message. `ffi.rs` only converts C
//! pointers to and from these.

use std::ffi::CString;
use std::path::Path;
use std::sync::{Arc, OnceLock};

use glam::{Vec3, Vec4};
use rigblend::anim::{BlendMode, ClipWeight, Evaluator, InterpMode, PlayMode, PoseRequest};
use rigblend::pipeline::{CameraSource, FramePipeline};
use rigblend::raster::{self, Background, FrameSettings, Framing, RenderOutput, Shading};
use rigblend::scene::{Influences, Instance, Rig};
use rigblend::skin::{Deform, PreparedInfluences, SkinJob, SkinningMethod};

/// Status codes every C function returns (`RB_STATUS_OK` is 0).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RbStatus {
    /// Success.
    Ok = 0,
    /// A required pointer argument was NULL.
    NullPointer = 1,
    /// An argument is out of range or malformed (an index, a mode, a size, a string that is
    /// not UTF-8).
    InvalidArgument = 2,
    /// A caller-owned output buffer is shorter than the result; nothing was written.
    BufferTooSmall = 3,
    /// The glTF file could not be read or is invalid.
    Load = 4,
    /// Evaluating the request failed (a bad clip, weight or time).
    Evaluate = 5,
    /// Skinning failed.
    Skin = 6,
    /// Rendering failed (framing, raster budget).
    Render = 7,
    /// rigblend panicked; the panic was caught at the boundary. A bug: please report it.
    Panic = 8,
}

/// A failure: the status code and the one-line message the caller reads with
/// `rb_last_error_message`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Error {
    /// The status returned to C.
    pub status: RbStatus,
    /// What failed and where, one line.
    pub message: String,
}

impl Error {
    /// An error of `status` with `message`.
    pub fn new(status: RbStatus, message: impl Into<String>) -> Self {
        Self {
            status,
            message: message.into(),
        }
    }
}

/// The error and its sources on one line, `outer: inner: innermost`.
fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut source = e.source();
    while let Some(inner) = source {
        let text = inner.to_string();
        if !s.contains(&text) {
            s.push_str(": ");
            s.push_str(&text);
        }
        source = inner.source();
    }
    s.replace('\n', " ")
}

/// Blend modes (`RbRequest.blend`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RbBlend {
    /// Exact weighted screw average (ScLERP for two clips).
    Sclerp = 0,
    /// Dual-quaternion linear blending, the fast approximation.
    Dlb = 1,
}

/// Play modes (`RbRequest.play`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RbPlay {
    /// Hold the first and last keys outside the clip.
    Clamp = 0,
    /// Repeat the clip.
    Loop = 1,
    /// Play forwards, then backwards.
    PingPong = 2,
}

/// Interpolation modes (`RbRequest.interp`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RbInterp {
    /// As the glTF 2.0 specification says.
    Spec = 0,
    /// ScLERP of each node's rigid local transform between keys.
    Screw = 1,
}

/// Skinning methods.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RbSkinning {
    /// Two-phase dual-quaternion skinning.
    Dqs = 0,
    /// Linear blend skinning.
    Lbs = 1,
}

/// Shading models of a rendered frame (`rigblend render --shading`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RbShading {
    /// glTF metallic-roughness under the default light rig (the CLI's default).
    Pbr = 0,
    /// Ambient plus two diffuse lights times the base colour, plus emission.
    Lambert = 1,
    /// The base colour alone.
    Unlit = 2,
    /// The shading normal as a colour.
    Normals = 3,
}

/// Layouts of a copied skin palette.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RbPaletteLayout {
    /// 8 floats per joint: the rigid part as `[real w x y z, dual w x y z]`.
    DualQuat = 0,
    /// 16 floats per joint: the full skinning matrix, column-major.
    Matrix = 1,
}

fn mode<T: Copy>(what: &str, value: u32, modes: &[(u32, T)]) -> Result<T, Error> {
    modes
        .iter()
        .find(|(v, _)| *v == value)
        .map(|&(_, m)| m)
        .ok_or_else(|| {
            Error::new(
                RbStatus::InvalidArgument,
                format!(
                    "{what} {value} is not one of 0 to {}",
                    modes.len().saturating_sub(1)
                ),
            )
        })
}

/// The blend mode numbered `value` ([`RbBlend`]).
pub fn blend_mode(value: u32) -> Result<BlendMode, Error> {
    mode(
        "blend mode",
        value,
        &[
            (RbBlend::Sclerp as u32, BlendMode::Sclerp),
            (RbBlend::Dlb as u32, BlendMode::Dlb),
        ],
    )
}

/// The play mode numbered `value` ([`RbPlay`]).
pub fn play_mode(value: u32) -> Result<PlayMode, Error> {
    mode(
        "play mode",
        value,
        &[
            (RbPlay::Clamp as u32, PlayMode::Clamp),
            (RbPlay::Loop as u32, PlayMode::Loop),
            (RbPlay::PingPong as u32, PlayMode::PingPong),
        ],
    )
}

/// The interpolation mode numbered `value` ([`RbInterp`]).
pub fn interp_mode(value: u32) -> Result<InterpMode, Error> {
    mode(
        "interpolation mode",
        value,
        &[
            (RbInterp::Spec as u32, InterpMode::Spec),
            (RbInterp::Screw as u32, InterpMode::Screw),
        ],
    )
}

/// The skinning method numbered `value` ([`RbSkinning`]).
pub fn skinning(value: u32) -> Result<SkinningMethod, Error> {
    mode(
        "skinning method",
        value,
        &[
            (RbSkinning::Dqs as u32, SkinningMethod::Dqs),
            (RbSkinning::Lbs as u32, SkinningMethod::Lbs),
        ],
    )
}

/// The shading model numbered `value` ([`RbShading`]).
pub fn shading(value: u32) -> Result<Shading, Error> {
    mode(
        "shading model",
        value,
        &[
            (RbShading::Pbr as u32, Shading::Pbr),
            (RbShading::Lambert as u32, Shading::Lambert),
            (RbShading::Unlit as u32, Shading::Unlit),
            (RbShading::Normals as u32, Shading::Normals),
        ],
    )
}

/// The palette layout numbered `value` ([`RbPaletteLayout`]).
pub fn palette_layout(value: u32) -> Result<RbPaletteLayout, Error> {
    mode(
        "palette layout",
        value,
        &[
            (RbPaletteLayout::DualQuat as u32, RbPaletteLayout::DualQuat),
            (RbPaletteLayout::Matrix as u32, RbPaletteLayout::Matrix),
        ],
    )
}

/// A request in Rust types: the clips and weights, the time and the modes.
#[derive(Clone, Debug, PartialEq)]
pub struct Request {
    /// Clips and weights.
    pub clips: Vec<ClipWeight>,
    /// Time in seconds.
    pub time: f32,
    /// Blend mode.
    pub blend: BlendMode,
    /// Play mode.
    pub play: PlayMode,
    /// Interpolation mode.
    pub interp: InterpMode,
}

impl Request {
    fn pose_request(&self) -> PoseRequest<'_> {
        PoseRequest {
            play: self.play,
            interp: self.interp,
            blend: self.blend,
            ..PoseRequest::new(&self.clips, self.time)
        }
    }
}

/// A loaded rig with the names C reads, as NUL-terminated strings built once.
#[derive(Debug)]
pub struct RigHandle {
    /// The rig.
    pub rig: Rig,
    /// The instance list (what [`EvaluatorHandle::skin_primitive`] indexes).
    pub instances: Vec<Instance>,
    clip_names: Vec<CString>,
    node_names: Vec<CString>,
    warnings: Vec<CString>,
    /// Per mesh and primitive, its influences prepared for the SIMD skinning kernels, built
    /// on the first skinning call that needs them (`None` inside: influences that do not
    /// prepare, which the raw job then reports). A prepared job takes about half the
    /// instructions of a raw one for DQS.
    prepared: Vec<Vec<OnceLock<Option<PreparedInfluences>>>>,
}

fn c_string(s: &str) -> CString {
    // Names come from JSON strings, which may hold U+0000; cut there rather than fail.
    let bytes: Vec<u8> = s.bytes().take_while(|&b| b != 0).collect();
    CString::new(bytes).unwrap_or_default()
}

impl RigHandle {
    fn new(rig: Rig, warnings: &[rigblend::import::ImportWarning]) -> Result<Self, Error> {
        let instances = rig
            .instances()
            .map_err(|e| Error::new(RbStatus::Load, chain(&e)))?;
        Ok(Self {
            clip_names: rig
                .clips
                .iter()
                .map(|c| c_string(c.name.as_deref().unwrap_or("")))
                .collect(),
            node_names: rig
                .nodes
                .iter()
                .map(|n| c_string(n.name.as_deref().unwrap_or("")))
                .collect(),
            warnings: warnings.iter().map(|w| c_string(&w.to_string())).collect(),
            instances,
            prepared: rig
                .meshes
                .iter()
                .map(|m| m.primitives.iter().map(|_| OnceLock::new()).collect())
                .collect(),
            rig,
        })
    }

    /// The prepared form of `influences`, primitive `primitive` of mesh `mesh`, when it is
    /// still built from them bit for bit (`rig` is a public field, so they may have been
    /// edited since; a bitwise comparison, no arithmetic).
    fn prepared(
        &self,
        mesh: usize,
        primitive: usize,
        influences: &Influences,
    ) -> Option<&PreparedInfluences> {
        self.prepared
            .get(mesh)?
            .get(primitive)?
            .get_or_init(|| PreparedInfluences::new(influences.clone()).ok())
            .as_ref()
            .filter(|p| p.is_built_from(influences))
    }

    /// The name of clip `index` (empty when it has none).
    pub fn clip_name(&self, index: usize) -> Result<&CString, Error> {
        self.clip_names
            .get(index)
            .ok_or_else(|| out_of_range("clip", index, self.clip_names.len()))
    }

    /// The name of node `index` (empty when it has none).
    pub fn node_name(&self, index: usize) -> Result<&CString, Error> {
        self.node_names
            .get(index)
            .ok_or_else(|| out_of_range("node", index, self.node_names.len()))
    }

    /// Import warning `index`: something in the file that rigblend does not handle.
    pub fn warning(&self, index: usize) -> Result<&CString, Error> {
        self.warnings
            .get(index)
            .ok_or_else(|| out_of_range("warning", index, self.warnings.len()))
    }

    /// How many import warnings the load gave.
    pub fn warning_count(&self) -> usize {
        self.warnings.len()
    }

    /// The node of joint `joint` of skin `skin`.
    pub fn joint_node(&self, skin: usize, joint: usize) -> Result<usize, Error> {
        let s = self.skin(skin)?;
        s.joints
            .get(joint)
            .copied()
            .ok_or_else(|| out_of_range("joint", joint, s.joints.len()))
    }

    /// Skin `skin`.
    pub fn skin(&self, skin: usize) -> Result<&rigblend::scene::Skin, Error> {
        self.rig
            .skins
            .get(skin)
            .ok_or_else(|| out_of_range("skin", skin, self.rig.skins.len()))
    }

    /// Instance `index` of the instance list.
    pub fn instance(&self, index: usize) -> Result<&Instance, Error> {
        self.instances
            .get(index)
            .ok_or_else(|| out_of_range("instance", index, self.instances.len()))
    }

    /// The index of the clip named `name` (or numbered, as the CLI's `--clip` accepts);
    /// the error is worded as `rigblend`'s `unknown clip "x" (clips are 0: "walk", ...)`.
    pub fn find_clip(&self, name: &str) -> Result<usize, Error> {
        self.rig.find_clip(name).ok_or_else(|| {
            let clips = &self.rig.clips;
            let list = if clips.is_empty() {
                "the file has no clips".to_owned()
            } else {
                let names: Vec<String> = clips
                    .iter()
                    .enumerate()
                    .map(|(i, c)| match &c.name {
                        Some(n) => format!("{i}: {n:?}"),
                        None => i.to_string(),
                    })
                    .collect();
                format!("clips are {}", names.join(", "))
            };
            Error::new(
                RbStatus::InvalidArgument,
                format!("unknown clip {name:?} ({list})"),
            )
        })
    }

    /// Checks a request's clip indices against this rig.
    pub fn check_clips(&self, clips: &[ClipWeight]) -> Result<(), Error> {
        for c in clips {
            if c.clip >= self.rig.clips.len() {
                return Err(Error::new(
                    RbStatus::Evaluate,
                    format!(
                        "clip {} is out of range: the file has {} clips",
                        c.clip,
                        self.rig.clips.len()
                    ),
                ));
            }
        }
        Ok(())
    }
}

fn out_of_range(what: &str, index: usize, count: usize) -> Error {
    Error::new(
        RbStatus::InvalidArgument,
        format!("{what} {index} is out of range: there are {count}"),
    )
}

/// Loads a rig from a `.glb` or `.gltf` file.
pub fn load_path(path: &Path) -> Result<Arc<RigHandle>, Error> {
    let (rig, warnings) = rigblend::import::load_with_warnings(path).map_err(|e| {
        Error::new(
            RbStatus::Load,
            format!("cannot load {}: {}", path.display(), chain(&e)),
        )
    })?;
    RigHandle::new(rig, &warnings).map(Arc::new)
}

/// Loads a rig from GLB or self-contained glTF JSON bytes (external URIs are an error).
pub fn load_bytes(bytes: &[u8]) -> Result<Arc<RigHandle>, Error> {
    let (rig, warnings) = rigblend::import::load_slice_with_warnings(bytes, None).map_err(|e| {
        Error::new(
            RbStatus::Load,
            format!("cannot load the {} bytes given: {}", bytes.len(), chain(&e)),
        )
    })?;
    RigHandle::new(rig, &warnings).map(Arc::new)
}

/// An evaluator of one rig: the Rust [`Evaluator`] and the last request's result.
#[derive(Debug)]
pub struct EvaluatorHandle {
    /// The rig it evaluates (shared with the caller's rig handle).
    pub rig: Arc<RigHandle>,
    evaluator: Evaluator,
    evaluated: bool,
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
}

/// Where an output of `count` items of `per` floats goes: a buffer of `len` floats.
fn check_len(what: &str, len: usize, count: usize, per: usize) -> Result<usize, Error> {
    let need = count * per;
    if len < need {
        return Err(Error::new(
            RbStatus::BufferTooSmall,
            format!("{what}: the buffer holds {len} values, {count} × {per} = {need} are needed"),
        ));
    }
    Ok(need)
}

impl EvaluatorHandle {
    /// An evaluator for `rig`.
    pub fn new(rig: Arc<RigHandle>) -> Self {
        Self {
            evaluator: Evaluator::new(&rig.rig),
            rig,
            evaluated: false,
            positions: Vec::new(),
            normals: Vec::new(),
        }
    }

    /// Evaluates `request`; its world matrices and palettes are then read with
    /// [`EvaluatorHandle::world`] and [`EvaluatorHandle::palette`].
    pub fn evaluate(&mut self, request: &Request) -> Result<(), Error> {
        self.evaluated = false;
        self.rig.check_clips(&request.clips)?;
        self.evaluator
            .evaluate(&self.rig.rig, &request.pose_request())
            .map_err(|e| {
                Error::new(
                    RbStatus::Evaluate,
                    format!("evaluating at t = {} s: {}", request.time, chain(&e)),
                )
            })?;
        self.evaluated = true;
        Ok(())
    }

    fn frame(&self) -> Result<&rigblend::anim::FramePose, Error> {
        if !self.evaluated {
            return Err(Error::new(
                RbStatus::InvalidArgument,
                "the evaluator holds no pose: call rb_evaluate first (or its last call failed)",
            ));
        }
        Ok(self.evaluator.frame())
    }

    /// Copies the world matrices (16 floats per node, column-major) into `out`.
    pub fn world(&self, out: &mut [f32]) -> Result<(), Error> {
        let frame = self.frame()?;
        check_len("world matrices", out.len(), frame.world.len(), 16)?;
        for (m, dst) in frame.world.iter().zip(out.chunks_exact_mut(16)) {
            dst.copy_from_slice(&m.to_cols_array());
        }
        Ok(())
    }

    /// Copies skin `skin`'s palette into `out` in `layout`.
    pub fn palette(
        &self,
        skin: usize,
        layout: RbPaletteLayout,
        out: &mut [f32],
    ) -> Result<(), Error> {
        let frame = self.frame()?;
        self.rig.skin(skin)?;
        let palette = &frame.palettes[skin];
        match layout {
            RbPaletteLayout::DualQuat => {
                check_len("dual-quaternion palette", out.len(), palette.len(), 8)?;
                for (e, dst) in palette.iter().zip(out.chunks_exact_mut(8)) {
                    let (r, d) = (e.rigid.real, e.rigid.dual);
                    dst.copy_from_slice(&[r.w, r.x, r.y, r.z, d.w, d.x, d.y, d.z]);
                }
            }
            RbPaletteLayout::Matrix => {
                check_len("matrix palette", out.len(), palette.len(), 16)?;
                for (e, dst) in palette.iter().zip(out.chunks_exact_mut(16)) {
                    dst.copy_from_slice(&e.matrix.to_cols_array());
                }
            }
        }
        Ok(())
    }

    /// Morphs and skins instance `instance` of the last pose with `method` into
    /// `positions` (3 floats per vertex) and, when given and the primitive has normals,
    /// `normals`. Returns whether normals were written.
    ///
    /// The rules are [`rigblend::skin::ScenePoser`]'s: a skinned instance by its skin's
    /// palette, an unskinned one by its node's world matrix, morph weights from the pose;
    /// an `EXT_mesh_gpu_instancing` copy of a skinned primitive is then moved by its
    /// [`Instance::copy_matrix`](rigblend::scene::Instance::copy_matrix).
    pub fn skin_primitive(
        &mut self,
        instance: usize,
        method: SkinningMethod,
        positions: &mut [f32],
        normals: Option<&mut [f32]>,
    ) -> Result<bool, Error> {
        let rig_handle = Arc::clone(&self.rig);
        let mut out_positions = std::mem::take(&mut self.positions);
        let mut out_normals = std::mem::take(&mut self.normals);
        let result = self.skin_into(
            rig_handle.as_ref(),
            instance,
            method,
            (&mut out_positions, &mut out_normals),
            positions,
            normals,
        );
        self.positions = out_positions;
        self.normals = out_normals;
        result
    }

    fn skin_into(
        &self,
        rig_handle: &RigHandle,
        instance: usize,
        method: SkinningMethod,
        (out_positions, out_normals): (&mut Vec<Vec3>, &mut Vec<Vec3>),
        positions: &mut [f32],
        normals: Option<&mut [f32]>,
    ) -> Result<bool, Error> {
        let rig = &rig_handle.rig;
        let frame = self.frame()?;
        let inst = rig_handle.instance(instance)?;
        let skin_err = |e: &dyn std::error::Error| {
            Error::new(
                RbStatus::Skin,
                format!(
                    "instance {instance} (node {}, mesh {}, primitive {}): {}",
                    inst.node,
                    inst.mesh,
                    inst.primitive,
                    chain(e)
                ),
            )
        };
        inst.check(rig).map_err(|e| skin_err(&e))?;
        let prim = &rig.meshes[inst.mesh].primitives[inst.primitive];
        let count = prim.positions.len();
        check_len("skinned positions", positions.len(), count, 3)?;
        let want_normals = prim.normals.is_some() && normals.is_some();
        if let (true, Some(n)) = (want_normals, normals.as_deref()) {
            check_len("skinned normals", n.len(), count, 3)?;
        }
        let deform = match (inst.skin, prim.influences.as_ref()) {
            (Some(skin), Some(influences)) => {
                let palette = &frame.palettes[skin];
                match rig_handle.prepared(inst.mesh, inst.primitive, influences) {
                    Some(influences) => Deform::Prepared {
                        influences,
                        palette,
                        method,
                    },
                    None => Deform::Skinned {
                        influences,
                        palette,
                        method,
                    },
                }
            }
            _ => Deform::Matrix(
                inst.vertex_matrix(&frame.world)
                    .unwrap_or(frame.world[inst.node]),
            ),
        };
        out_positions.resize(count, Vec3::ZERO);
        out_normals.resize(if prim.normals.is_some() { count } else { 0 }, Vec3::ZERO);
        let result = SkinJob {
            out_tangents: None,
            tangents: None,
            positions: &prim.positions,
            normals: prim.normals.as_deref(),
            targets: &prim.targets,
            morph_weights: inst.morph_weights(rig, &frame.morph_weights),
            deform,
            out_positions,
            out_normals: prim.normals.as_ref().map(|_| &mut out_normals[..]),
        }
        .run()
        .and_then(|()| {
            // An EXT_mesh_gpu_instancing copy of a skinned primitive: the skinned result
            // moved by the copy's matrix, as ScenePoser does.
            let Some(copy) = inst.copy_matrix(&frame.world) else {
                return Ok(());
            };
            let skinned = (out_positions.clone(), out_normals.clone());
            SkinJob {
                out_tangents: None,
                tangents: None,
                positions: &skinned.0,
                normals: prim.normals.as_ref().map(|_| &skinned.1[..]),
                targets: &[],
                morph_weights: &[],
                deform: Deform::Matrix(copy),
                out_positions,
                out_normals: prim.normals.as_ref().map(|_| &mut out_normals[..]),
            }
            .run()
        })
        .map_err(|e| skin_err(&e));
        if result.is_ok() {
            for (v, dst) in out_positions.iter().zip(positions.chunks_exact_mut(3)) {
                dst.copy_from_slice(&v.to_array());
            }
            if let (true, Some(n)) = (want_normals, normals) {
                for (v, dst) in out_normals.iter().zip(n.chunks_exact_mut(3)) {
                    dst.copy_from_slice(&v.to_array());
                }
            }
        }
        result.map(|()| want_normals)
    }
}

/// How to render one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderRequest {
    /// Width and height in pixels (1 to 8192 each).
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Supersampling per axis: 1, 2 or 4.
    pub ssaa: u32,
    /// Skinning method.
    pub method: SkinningMethod,
    /// Shading model (`rigblend render` uses [`Shading::Pbr`] unless told otherwise).
    pub shading: Shading,
    /// Camera placement around the framed bounds.
    pub framing: Framing,
    /// The background as sRGB bytes; alpha 0 is transparent, anything else opaque.
    pub background: [u8; 4],
    /// The times the camera frames: `None` frames the frame on itself, as `rigblend render`
    /// does for a single frame; a sequence passes all its frame times, as the CLI does.
    pub framing_times: Option<Vec<f32>>,
}

impl RenderRequest {
    /// Checks the size (1 to 8192 a side) and the supersampling (1, 2 or 4), so a caller
    /// can do so before allocating `width × height × 4` bytes.
    pub fn check(&self) -> Result<(), Error> {
        let bad = |m: String| Error::new(RbStatus::InvalidArgument, m);
        for (what, v) in [("width", self.width), ("height", self.height)] {
            if !(1..=8192).contains(&v) {
                return Err(bad(format!("{what} {v} is not from 1 to 8192")));
            }
        }
        if ![1, 2, 4].contains(&self.ssaa) {
            return Err(bad(format!("supersampling {} is not 1, 2 or 4", self.ssaa)));
        }
        Ok(())
    }
}

/// The times `rigblend render` frames a single frame over by default (`--framing frame`):
/// the frame's own time, so the model fills the image at that moment. Pass the clip's
/// times ([`rigblend::pipeline::clip_framing_times`]) in [`RenderRequest::framing_times`]
/// for `--framing clip`.
pub fn single_frame_framing_times(_rig: &Rig, request: &Request) -> Vec<f32> {
    vec![request.time]
}

/// Renders one frame of `request` on the CPU path into `out` (`width × height × 4` bytes,
/// RGBA, rows top to bottom), framed as [`RenderRequest::framing_times`] says.
pub fn render(
    rig: &RigHandle,
    request: &Request,
    settings: &RenderRequest,
    out: &mut [u8],
) -> Result<(), Error> {
    let bad = |m: String| Error::new(RbStatus::InvalidArgument, m);
    settings.check()?;
    let pixels = settings.width as usize * settings.height as usize;
    check_len("RGBA pixels", out.len(), pixels, 4)?;
    rig.check_clips(&request.clips)?;
    let render_err = |e: &dyn std::error::Error| Error::new(RbStatus::Render, chain(e));
    let decode = raster::srgb::decode_table();
    let [r, g, b, a] = settings.background;
    let background = if a == 0 {
        Background::Transparent
    } else {
        Background::Opaque(Vec4::new(
            decode[usize::from(r)],
            decode[usize::from(g)],
            decode[usize::from(b)],
            1.0,
        ))
    };
    let frame_settings = FrameSettings {
        width: settings.width,
        height: settings.height,
        ssaa: settings.ssaa,
        background,
        limits: raster::RenderLimits::default(),
        shading: settings.shading,
    };
    let times = match &settings.framing_times {
        Some(t) if !t.is_empty() => t.clone(),
        _ => single_frame_framing_times(&rig.rig, request),
    };
    if let Some(t) = times.iter().find(|t| !t.is_finite()) {
        return Err(bad(format!("framing time {t} is not finite")));
    }
    let mut pipeline = FramePipeline::cpu(&rig.rig);
    // The CLI frames with the request at t = 0 (the time is replaced per framing time).
    let base = Request {
        time: 0.0,
        ..request.clone()
    };
    let bounds = pipeline
        .clip_bounds(&base.pose_request(), &times, &[settings.method])
        .map_err(|e| render_err(&e))?;
    let camera = CameraSource::framed(&bounds, &settings.framing, settings.width, settings.height)
        .map_err(|e| render_err(&e))?;
    let mut output = RenderOutput::default();
    pipeline
        .render(
            &request.pose_request(),
            settings.method,
            &camera,
            &frame_settings,
            &mut output,
        )
        .map_err(|e| render_err(&e))?;
    out[..pixels * 4].copy_from_slice(&output.rgba8);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn character() -> Arc<RigHandle> {
        load_path(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/character.glb")).unwrap()
    }

    #[test]
    fn modes_out_of_range_name_the_mode() {
        assert_eq!(blend_mode(1), Ok(BlendMode::Dlb));
        let e = play_mode(7).unwrap_err();
        assert_eq!(e.status, RbStatus::InvalidArgument);
        assert_eq!(e.message, "play mode 7 is not one of 0 to 2");
    }

    #[test]
    fn world_matrices_equal_the_rust_evaluator_bit_for_bit() {
        let rig = character();
        let walk = rig.find_clip("walk").unwrap();
        let request = Request {
            clips: vec![ClipWeight {
                clip: walk,
                weight: 1.0,
            }],
            time: 0.3,
            blend: BlendMode::Sclerp,
            play: PlayMode::Loop,
            interp: InterpMode::Spec,
        };
        let mut ev = EvaluatorHandle::new(Arc::clone(&rig));
        ev.evaluate(&request).unwrap();
        let mut world = vec![0.0; rig.rig.nodes.len() * 16];
        ev.world(&mut world).unwrap();
        let mut reference = Evaluator::new(&rig.rig);
        let frame = reference
            .evaluate(&rig.rig, &request.pose_request())
            .unwrap();
        let expected: Vec<u32> = frame
            .world
            .iter()
            .flat_map(|m| m.to_cols_array())
            .map(f32::to_bits)
            .collect();
        assert_eq!(
            world.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
            expected
        );
    }

    #[test]
    fn skinned_instanced_copies_are_listed_and_skinned_as_the_poser_does() {
        use rigblend::authoring::{GltfBuilder, Indices, JointIndices, PrimitiveSpec};
        use rigblend::scene::Trs;
        use rigblend::skin::ScenePoser;
        let mut b = GltfBuilder::new();
        let joint = b.add_node("joint", Trs::IDENTITY).unwrap();
        let body = b.add_node("body", Trs::IDENTITY).unwrap();
        let skin = b
            .add_skin("skin", &[joint], &[glam::Mat4::IDENTITY], None)
            .unwrap();
        let positions = [Vec3::ZERO, Vec3::X, Vec3::Y];
        let mesh = b
            .add_mesh(
                "tri",
                &[PrimitiveSpec {
                    positions: &positions,
                    normals: Some(&[Vec3::Z; 3]),
                    uvs: None,
                    colors: None,
                    joints: Some(JointIndices::U8(&[[0; 4]; 3])),
                    weights: Some(&[glam::Vec4::X; 3]),
                    indices: Indices::U16(&[0, 1, 2]),
                    material: None,
                }],
            )
            .unwrap();
        b.set_mesh(body, mesh, Some(skin)).unwrap();
        let moved = |x: f32| Trs {
            translation: Vec3::new(x, 0.0, 0.0),
            ..Trs::IDENTITY
        };
        b.set_gpu_instances(body, &[moved(-2.0), moved(5.0)])
            .unwrap();
        b.set_scene("scene", &[joint, body]).unwrap();
        let rig = load_bytes(&b.to_glb().unwrap()).unwrap();
        let copies: Vec<_> = rig
            .instances
            .iter()
            .map(|i| i.copy.map(|(k, _)| k))
            .collect();
        assert_eq!(copies, [Some(0), Some(1)]);
        let request = Request {
            clips: vec![],
            time: 0.0,
            blend: BlendMode::Sclerp,
            play: PlayMode::Clamp,
            interp: InterpMode::Spec,
        };
        let mut ev = EvaluatorHandle::new(Arc::clone(&rig));
        ev.evaluate(&request).unwrap();
        let mut reference = Evaluator::new(&rig.rig);
        let frame = reference
            .evaluate(&rig.rig, &request.pose_request())
            .unwrap();
        let mut poser = ScenePoser::new(&rig.rig);
        let posed = poser.pose(&rig.rig, frame, SkinningMethod::Dqs).unwrap();
        for (k, p) in posed.iter().enumerate() {
            let (mut positions, mut normals) = ([0.0f32; 9], [0.0f32; 9]);
            let wrote = ev
                .skin_primitive(k, SkinningMethod::Dqs, &mut positions, Some(&mut normals))
                .unwrap();
            assert!(wrote);
            let want: Vec<f32> = p.positions.iter().flat_map(|v| v.to_array()).collect();
            assert_eq!(positions.to_vec(), want, "copy {k}");
            assert_eq!(positions[0], [-2.0, 5.0][k], "copy {k} is moved");
        }
    }

    #[test]
    fn short_buffers_and_missing_poses_are_errors() {
        let rig = character();
        let mut ev = EvaluatorHandle::new(Arc::clone(&rig));
        let mut small = [0.0f32; 3];
        assert_eq!(
            ev.world(&mut small).unwrap_err().status,
            RbStatus::InvalidArgument
        );
        ev.evaluate(&Request {
            clips: vec![],
            time: 0.0,
            blend: BlendMode::Sclerp,
            play: PlayMode::Clamp,
            interp: InterpMode::Spec,
        })
        .unwrap();
        let e = ev.world(&mut small).unwrap_err();
        assert_eq!(e.status, RbStatus::BufferTooSmall);
        assert!(
            e.message
                .starts_with("world matrices: the buffer holds 3 values"),
            "{}",
            e.message
        );
        let e = ev
            .evaluate(&Request {
                clips: vec![ClipWeight {
                    clip: 0,
                    weight: 1.0,
                }],
                time: f32::NAN,
                blend: BlendMode::Sclerp,
                play: PlayMode::Clamp,
                interp: InterpMode::Spec,
            })
            .unwrap_err();
        assert_eq!(e.status, RbStatus::Evaluate);
        assert!(e.message.contains("NaN"), "{}", e.message);
    }
}
