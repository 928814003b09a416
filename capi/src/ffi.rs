//! The `extern "C"` functions: the only module of the C API with `unsafe` code.
//!
//! Every function here does three things and nothing else: checks its pointers (NULL is
//! `RB_STATUS_NULL_POINTER`, never a crash), turns them into references and slices, and
//! calls the safe function in `core.rs` inside [`guard`], which catches any panic
//! (`RB_STATUS_PANIC`) so no unwind crosses into C, and stores the message of a failure
//! for `rb_last_error_message`.
//!
//! The `unsafe` it needs, and what the caller promises for each (the header repeats it):
//! - `&*ptr` / `&mut *ptr` on handles: the pointer came from `rb_rig_load_*` or
//!   `rb_evaluator_new` and was not freed; an evaluator is not used from two threads at once.
//! - `slice::from_raw_parts(_mut)(ptr, len)`: `ptr` points to `len` valid, aligned
//!   elements that nothing else writes during the call.
//! - `CStr::from_ptr`: a NUL-terminated string.
//! - `Box::from_raw` in the `*_free` functions: the pointer is freed once.
//!
//! The functions are safe `extern "C"` functions rather than `unsafe` ones because they are
//! called from C, where the distinction does not exist; Rust code uses `rigblend` itself.
#![allow(clippy::not_unsafe_ptr_arg_deref)]

use std::cell::RefCell;
use std::ffi::{c_char, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;
use std::sync::Arc;

use rigblend::anim::ClipWeight;
use rigblend::raster::Framing;

use crate::core::{self, Error, EvaluatorHandle, RbStatus, RenderRequest, Request, RigHandle};

/// A loaded rig (opaque). Free with `rb_rig_free`; evaluators keep their own reference, so
/// a rig may be freed while evaluators of it are alive.
pub struct RbRig {
    inner: Arc<RigHandle>,
}

/// An evaluator of one rig (opaque): reusable buffers and the last evaluated pose. Free
/// with `rb_evaluator_free`. Use one evaluator per thread.
pub struct RbEvaluator {
    inner: EvaluatorHandle,
}

/// One clip of a request and its weight.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct RbClipWeight {
    /// Clip index (see `rb_rig_clip_count`, `rb_rig_find_clip`).
    pub clip: u32,
    /// Weight, finite and >= 0; weights are normalised.
    pub weight: f32,
}

/// What to evaluate: clips and weights at one time, and the modes.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct RbRequest {
    /// `clip_count` clips and weights (may be NULL when `clip_count` is 0: the rest pose).
    pub clips: *const RbClipWeight,
    /// How many clips `clips` holds.
    pub clip_count: usize,
    /// Time in seconds.
    pub time: f32,
    /// An `RbBlend` value.
    pub blend: u32,
    /// An `RbPlay` value.
    pub play: u32,
    /// An `RbInterp` value.
    pub interp: u32,
}

/// How `rb_render` renders; `rb_render_settings_default` fills in the CLI's defaults.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct RbRenderSettings {
    /// Width in pixels, 1 to 8192.
    pub width: u32,
    /// Height in pixels, 1 to 8192.
    pub height: u32,
    /// Supersampling per axis: 1, 2 or 4.
    pub ssaa: u32,
    /// An `RbSkinning` value.
    pub skinning: u32,
    /// An `RbShading` value (`RB_SHADING_PBR`, the CLI's default, from
    /// `rb_render_settings_default`).
    pub shading: u32,
    /// Camera yaw in degrees about +Y.
    pub yaw_deg: f32,
    /// Camera pitch in degrees above the horizon.
    pub pitch_deg: f32,
    /// Vertical field of view in degrees.
    pub fov_y_deg: f32,
    /// Camera distance from the bounds' centre; 0 (or less) fits the bounds.
    pub distance: f32,
    /// Background as sRGB bytes `r, g, b, a`; `a` = 0 is transparent, else opaque.
    pub background: [u8; 4],
    /// The times the camera frames (NULL with count 0: the frame's own time, as
    /// `rigblend render` frames one frame; a sequence passes all its frame times, so its
    /// frames match `rigblend render --frames`).
    pub framing_times: *const f32,
    /// How many times `framing_times` holds.
    pub framing_time_count: usize,
}

/// A mesh instance of the rig's default scene: one primitive of a mesh on a node.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct RbInstanceInfo {
    /// The node instancing the mesh.
    pub node: usize,
    /// The mesh.
    pub mesh: usize,
    /// The primitive within the mesh.
    pub primitive: usize,
    /// The skin deforming it, or -1 when it moves with its node's world matrix.
    pub skin: i64,
    /// Vertices: `rb_skin_primitive` writes 3 floats per vertex.
    pub vertex_count: usize,
    /// 1 when the primitive has normals, else 0.
    pub has_normals: u32,
    /// The `EXT_mesh_gpu_instancing` copy of a skinned mesh this instance is (0, 1, ...),
    /// or -1 for a primitive drawn once.
    pub copy: i64,
}

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn set_last_error(message: &str) {
    let bytes: Vec<u8> = message.bytes().filter(|&b| b != 0).collect();
    let c = CString::new(bytes).unwrap_or_default();
    LAST_ERROR.with(|e| *e.borrow_mut() = c);
}

/// Runs `f`, turning its error or panic into a status and the thread's last message.
fn guard(f: impl FnOnce() -> Result<(), Error>) -> RbStatus {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => RbStatus::Ok,
        Ok(Err(e)) => {
            set_last_error(&e.message);
            e.status
        }
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| (*s).to_owned())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_owned());
            set_last_error(&format!("internal error (a rigblend bug): {what}"));
            RbStatus::Panic
        }
    }
}

fn null(what: &str) -> Error {
    Error::new(RbStatus::NullPointer, format!("{what} is NULL"))
}

fn rig_ref<'a>(rig: *const RbRig) -> Result<&'a RbRig, Error> {
    // SAFETY: non-NULL handles come from rb_rig_load_* and are alive (the caller's promise).
    unsafe { rig.as_ref() }.ok_or_else(|| null("rig"))
}

fn evaluator_mut<'a>(ev: *mut RbEvaluator) -> Result<&'a mut RbEvaluator, Error> {
    // SAFETY: non-NULL handles come from rb_evaluator_new, are alive and not shared across
    // threads during the call (the caller's promise).
    unsafe { ev.as_mut() }.ok_or_else(|| null("evaluator"))
}

fn slice<'a, T>(what: &str, ptr: *const T, len: usize) -> Result<&'a [T], Error> {
    if len == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(null(what));
    }
    // SAFETY: ptr points to len valid, aligned elements (the caller's promise).
    Ok(unsafe { std::slice::from_raw_parts(ptr, len) })
}

fn slice_mut<'a, T>(what: &str, ptr: *mut T, len: usize) -> Result<&'a mut [T], Error> {
    if len == 0 {
        return Ok(&mut []);
    }
    if ptr.is_null() {
        return Err(null(what));
    }
    // SAFETY: ptr points to len valid, aligned elements nothing else uses during the call
    // (the caller's promise).
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, len) })
}

fn out_ptr<'a, T>(what: &str, ptr: *mut T) -> Result<&'a mut T, Error> {
    // SAFETY: a non-NULL output pointer points to a writable T (the caller's promise).
    unsafe { ptr.as_mut() }.ok_or_else(|| null(what))
}

fn c_str<'a>(what: &str, ptr: *const c_char) -> Result<&'a str, Error> {
    if ptr.is_null() {
        return Err(null(what));
    }
    // SAFETY: a non-NULL string is NUL-terminated (the caller's promise).
    unsafe { CStr::from_ptr(ptr) }.to_str().map_err(|_| {
        Error::new(
            RbStatus::InvalidArgument,
            format!("{what} is not valid UTF-8"),
        )
    })
}

fn request(req: *const RbRequest) -> Result<Request, Error> {
    // SAFETY: a non-NULL request points to an RbRequest (the caller's promise).
    let req = unsafe { req.as_ref() }.ok_or_else(|| null("request"))?;
    let clips = slice("request clips", req.clips, req.clip_count)?
        .iter()
        .map(|c| ClipWeight {
            clip: c.clip as usize,
            weight: c.weight,
        })
        .collect();
    Ok(Request {
        clips,
        time: req.time,
        blend: core::blend_mode(req.blend)?,
        play: core::play_mode(req.play)?,
        interp: core::interp_mode(req.interp)?,
    })
}

/// The message of the last failed call on this thread (empty when none failed). The
/// string stays valid until the next failing call on the same thread.
#[no_mangle]
pub extern "C" fn rb_last_error_message() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}

/// A static name for a status code, such as `"RB_STATUS_LOAD"`.
#[no_mangle]
pub extern "C" fn rb_status_name(status: u32) -> *const c_char {
    let name: &'static CStr = match status {
        0 => c"RB_STATUS_OK",
        1 => c"RB_STATUS_NULL_POINTER",
        2 => c"RB_STATUS_INVALID_ARGUMENT",
        3 => c"RB_STATUS_BUFFER_TOO_SMALL",
        4 => c"RB_STATUS_LOAD",
        5 => c"RB_STATUS_EVALUATE",
        6 => c"RB_STATUS_SKIN",
        7 => c"RB_STATUS_RENDER",
        8 => c"RB_STATUS_PANIC",
        _ => c"RB_STATUS_UNKNOWN",
    };
    name.as_ptr()
}

fn store_rig(
    out: *mut *mut RbRig,
    load: impl FnOnce() -> Result<Arc<RigHandle>, Error>,
) -> RbStatus {
    guard(|| {
        let slot = out_ptr("out", out)?;
        *slot = std::ptr::null_mut();
        let inner = load()?;
        *slot = Box::into_raw(Box::new(RbRig { inner }));
        Ok(())
    })
}

/// Loads a `.glb` or `.gltf` file (UTF-8 path) into `*out`. On failure `*out` is NULL.
#[no_mangle]
pub extern "C" fn rb_rig_load_path(path: *const c_char, out: *mut *mut RbRig) -> RbStatus {
    store_rig(out, || core::load_path(Path::new(c_str("path", path)?)))
}

/// Loads GLB or self-contained glTF JSON from `len` bytes into `*out` (the bytes are not
/// kept). On failure `*out` is NULL.
#[no_mangle]
pub extern "C" fn rb_rig_load_bytes(data: *const u8, len: usize, out: *mut *mut RbRig) -> RbStatus {
    store_rig(out, || core::load_bytes(slice("data", data, len)?))
}

/// Frees a rig (NULL is ignored).
#[no_mangle]
pub extern "C" fn rb_rig_free(rig: *mut RbRig) {
    if !rig.is_null() {
        // SAFETY: the pointer came from rb_rig_load_* and is freed once (the caller's promise).
        drop(unsafe { Box::from_raw(rig) });
    }
}

/// What `rb_rig_count` counts.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RbCount {
    /// Clips (animations).
    Clips = 0,
    /// Nodes; world matrices are per node.
    Nodes = 1,
    /// Skins; palettes are per skin.
    Skins = 2,
    /// Mesh instances of the default scene (`rb_skin_primitive`).
    Instances = 3,
    /// Import warnings: features the file uses that rigblend does not handle.
    Warnings = 4,
}

/// How many of `what` (an `RbCount`) the rig has; 0 for a NULL rig or an unknown `what`.
#[no_mangle]
pub extern "C" fn rb_rig_count(rig: *const RbRig, what: u32) -> usize {
    let mut n = 0;
    let status = guard(|| {
        let r = &rig_ref(rig)?.inner;
        n = match what {
            0 => r.rig.clips.len(),
            1 => r.rig.nodes.len(),
            2 => r.rig.skins.len(),
            3 => r.instances.len(),
            4 => r.warning_count(),
            _ => 0,
        };
        Ok(())
    });
    if status == RbStatus::Ok {
        n
    } else {
        0
    }
}

/// The name of clip `index` (empty when unnamed) into `*name`; valid while the rig lives.
/// `start` and `end` (either may be NULL) get its key range in seconds.
#[no_mangle]
pub extern "C" fn rb_rig_clip(
    rig: *const RbRig,
    index: usize,
    name: *mut *const c_char,
    start: *mut f32,
    end: *mut f32,
) -> RbStatus {
    guard(|| {
        let r = &rig_ref(rig)?.inner;
        let n = r.clip_name(index)?;
        *out_ptr("name", name)? = n.as_ptr();
        let clip = &r.rig.clips[index];
        if !start.is_null() {
            *out_ptr("start", start)? = clip.start;
        }
        if !end.is_null() {
            *out_ptr("end", end)? = clip.end;
        }
        Ok(())
    })
}

/// The index of the clip named `name` (or a decimal index) into `*index`.
#[no_mangle]
pub extern "C" fn rb_rig_find_clip(
    rig: *const RbRig,
    name: *const c_char,
    index: *mut usize,
) -> RbStatus {
    guard(|| {
        let r = &rig_ref(rig)?.inner;
        let found = r.find_clip(c_str("name", name)?)?;
        *out_ptr("index", index)? = found;
        Ok(())
    })
}

/// The name of node `index` (empty when unnamed; valid while the rig lives) and its parent
/// node (-1 for a root); either output may be NULL.
#[no_mangle]
pub extern "C" fn rb_rig_node(
    rig: *const RbRig,
    index: usize,
    name: *mut *const c_char,
    parent: *mut i64,
) -> RbStatus {
    guard(|| {
        let r = &rig_ref(rig)?.inner;
        let n = r.node_name(index)?;
        if !name.is_null() {
            *out_ptr("name", name)? = n.as_ptr();
        }
        if !parent.is_null() {
            *out_ptr("parent", parent)? = r.rig.nodes[index].parent.map_or(-1, |p| p as i64);
        }
        Ok(())
    })
}

/// The number of joints of skin `skin` (palette entries) into `*count`.
#[no_mangle]
pub extern "C" fn rb_rig_skin_joint_count(
    rig: *const RbRig,
    skin: usize,
    count: *mut usize,
) -> RbStatus {
    guard(|| {
        let r = &rig_ref(rig)?.inner;
        *out_ptr("count", count)? = r.skin(skin)?.joints.len();
        Ok(())
    })
}

/// The node of joint `joint` of skin `skin` into `*node`.
#[no_mangle]
pub extern "C" fn rb_rig_skin_joint(
    rig: *const RbRig,
    skin: usize,
    joint: usize,
    node: *mut usize,
) -> RbStatus {
    guard(|| {
        let r = &rig_ref(rig)?.inner;
        *out_ptr("node", node)? = r.joint_node(skin, joint)?;
        Ok(())
    })
}

/// Mesh instance `index` into `*info`.
#[no_mangle]
pub extern "C" fn rb_rig_instance(
    rig: *const RbRig,
    index: usize,
    info: *mut RbInstanceInfo,
) -> RbStatus {
    guard(|| {
        let r = &rig_ref(rig)?.inner;
        let inst = r.instance(index)?;
        let prim = r
            .rig
            .meshes
            .get(inst.mesh)
            .and_then(|m| m.primitives.get(inst.primitive))
            .ok_or_else(|| {
                Error::new(
                    RbStatus::InvalidArgument,
                    format!("instance {index} names a missing primitive"),
                )
            })?;
        *out_ptr("info", info)? = RbInstanceInfo {
            node: inst.node,
            mesh: inst.mesh,
            primitive: inst.primitive,
            skin: inst.skin.map_or(-1, |s| s as i64),
            vertex_count: prim.positions.len(),
            has_normals: u32::from(prim.normals.is_some()),
            copy: inst.copy.map_or(-1, |(k, _)| k as i64),
        };
        Ok(())
    })
}

/// Import warning `index` (valid while the rig lives) into `*message`.
#[no_mangle]
pub extern "C" fn rb_rig_warning(
    rig: *const RbRig,
    index: usize,
    message: *mut *const c_char,
) -> RbStatus {
    guard(|| {
        let r = &rig_ref(rig)?.inner;
        *out_ptr("message", message)? = r.warning(index)?.as_ptr();
        Ok(())
    })
}

/// A new evaluator of `rig` into `*out` (NULL on failure).
#[no_mangle]
pub extern "C" fn rb_evaluator_new(rig: *const RbRig, out: *mut *mut RbEvaluator) -> RbStatus {
    guard(|| {
        let slot = out_ptr("out", out)?;
        *slot = std::ptr::null_mut();
        let r = rig_ref(rig)?;
        let inner = EvaluatorHandle::new(Arc::clone(&r.inner));
        *slot = Box::into_raw(Box::new(RbEvaluator { inner }));
        Ok(())
    })
}

/// Frees an evaluator (NULL is ignored).
#[no_mangle]
pub extern "C" fn rb_evaluator_free(ev: *mut RbEvaluator) {
    if !ev.is_null() {
        // SAFETY: the pointer came from rb_evaluator_new and is freed once (the caller's
        // promise).
        drop(unsafe { Box::from_raw(ev) });
    }
}

/// Evaluates `request`: samples and blends its clips, computes world matrices and skin
/// palettes, kept in the evaluator until the next call.
#[no_mangle]
pub extern "C" fn rb_evaluate(ev: *mut RbEvaluator, req: *const RbRequest) -> RbStatus {
    guard(|| {
        let e = evaluator_mut(ev)?;
        e.inner.evaluate(&request(req)?)
    })
}

/// Copies the last pose's world matrices, 16 floats per node (column-major), into `out`
/// (`len` floats, at least 16 × nodes).
#[no_mangle]
pub extern "C" fn rb_evaluator_world(ev: *mut RbEvaluator, out: *mut f32, len: usize) -> RbStatus {
    guard(|| {
        let e = evaluator_mut(ev)?;
        e.inner.world(slice_mut("out", out, len)?)
    })
}

/// Copies skin `skin`'s palette of the last pose into `out` (`len` floats) in `layout`
/// (an `RbPaletteLayout`: 8 floats per joint as dual quaternions, or 16 as matrices).
#[no_mangle]
pub extern "C" fn rb_evaluator_palette(
    ev: *mut RbEvaluator,
    skin: usize,
    layout: u32,
    out: *mut f32,
    len: usize,
) -> RbStatus {
    guard(|| {
        let e = evaluator_mut(ev)?;
        let layout = core::palette_layout(layout)?;
        e.inner.palette(skin, layout, slice_mut("out", out, len)?)
    })
}

/// Morphs and skins mesh instance `instance` of the last pose with `skinning` (an
/// `RbSkinning`) into `positions` (`positions_len` floats, 3 per vertex) and, unless
/// `normals` is NULL, `normals` (3 per vertex). `*wrote_normals` (may be NULL) is set to 1
/// when normals were written (the primitive has them and `normals` was given).
#[no_mangle]
#[allow(clippy::too_many_arguments)]
pub extern "C" fn rb_skin_primitive(
    ev: *mut RbEvaluator,
    instance: usize,
    skinning: u32,
    positions: *mut f32,
    positions_len: usize,
    normals: *mut f32,
    normals_len: usize,
    wrote_normals: *mut u32,
) -> RbStatus {
    guard(|| {
        let e = evaluator_mut(ev)?;
        let method = core::skinning(skinning)?;
        let positions = slice_mut("positions", positions, positions_len)?;
        let normals = if normals.is_null() {
            None
        } else {
            Some(slice_mut("normals", normals, normals_len)?)
        };
        let wrote = e
            .inner
            .skin_primitive(instance, method, positions, normals)?;
        if !wrote_normals.is_null() {
            *out_ptr("wrote_normals", wrote_normals)? = u32::from(wrote);
        }
        Ok(())
    })
}

/// Fills `*settings` with `rigblend render`'s defaults: 512×512, ssaa 2, DQS, yaw 30°,
/// pitch 15°, field of view 40°, fitted distance, background #333333, clip framing.
#[no_mangle]
pub extern "C" fn rb_render_settings_default(settings: *mut RbRenderSettings) -> RbStatus {
    guard(|| {
        let f = Framing::default();
        *out_ptr("settings", settings)? = RbRenderSettings {
            width: 512,
            height: 512,
            ssaa: 2,
            skinning: core::RbSkinning::Dqs as u32,
            shading: core::RbShading::Pbr as u32,
            yaw_deg: f.yaw_deg,
            pitch_deg: f.pitch_deg,
            fov_y_deg: f.fov_y_deg,
            distance: 0.0,
            background: [0x33, 0x33, 0x33, 0xff],
            framing_times: std::ptr::null(),
            framing_time_count: 0,
        };
        Ok(())
    })
}

/// Renders one frame of `request` on the CPU into `rgba` (`len` bytes, at least
/// width × height × 4; rows top to bottom), as `rigblend render` renders it.
#[no_mangle]
pub extern "C" fn rb_render(
    rig: *const RbRig,
    req: *const RbRequest,
    settings: *const RbRenderSettings,
    rgba: *mut u8,
    len: usize,
) -> RbStatus {
    guard(|| {
        let r = rig_ref(rig)?;
        let request = request(req)?;
        // SAFETY: a non-NULL settings pointer points to RbRenderSettings (the caller's
        // promise).
        let s = unsafe { settings.as_ref() }.ok_or_else(|| null("settings"))?;
        let framing_times = slice("framing_times", s.framing_times, s.framing_time_count)?;
        let settings = RenderRequest {
            width: s.width,
            height: s.height,
            ssaa: s.ssaa,
            method: core::skinning(s.skinning)?,
            shading: core::shading(s.shading)?,
            framing: Framing {
                yaw_deg: s.yaw_deg,
                pitch_deg: s.pitch_deg,
                fov_y_deg: s.fov_y_deg,
                distance: (s.distance > 0.0).then_some(s.distance),
                ..Framing::default()
            },
            background: s.background,
            framing_times: (!framing_times.is_empty()).then(|| framing_times.to_vec()),
        };
        core::render(&r.inner, &request, &settings, slice_mut("rgba", rgba, len)?)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_becomes_a_status_and_a_message() {
        let status = guard(|| panic!("deliberate test panic"));
        assert_eq!(status, RbStatus::Panic);
        // SAFETY: rb_last_error_message returns a NUL-terminated string owned by this thread.
        let message = unsafe { CStr::from_ptr(rb_last_error_message()) };
        assert_eq!(
            message.to_str().unwrap(),
            "internal error (a rigblend bug): deliberate test panic"
        );
    }

    #[test]
    fn null_handles_are_a_status_not_a_crash() {
        assert_eq!(
            rb_evaluate(std::ptr::null_mut(), std::ptr::null()),
            RbStatus::NullPointer
        );
        assert_eq!(
            rb_rig_load_path(std::ptr::null(), std::ptr::null_mut()),
            RbStatus::NullPointer
        );
        assert_eq!(rb_rig_count(std::ptr::null(), 0), 0);
    }
}
