//! One frame pipeline: evaluate the clips, skin, build the draw items, place the camera and
//! render, on the CPU or on the GPU, with every buffer reused from frame to frame. The CLI,
//! the test helpers, the benches and the examples all render through it, so the steps and
//! their order are written once.
//!
//! ```text
//!  PoseRequest ──▶ Evaluator ──▶ FramePose ─┬─ CPU: ScenePoser ──▶ draw_items ──▶ CpuRenderer
//!                  (always CPU)             └─ GPU: GpuSkinner ──▶ skinned_draw_items ──▶ GpuRenderer
//!                                   CameraSource (framed bounds | glTF camera node) ──▶ View
//! ```
//!
//! Animation always runs on the CPU, so both backends render bit-identical poses. Framing a
//! clip ([`FramePipeline::clip_bounds`]) poses on the CPU too: the bounds of every posed
//! vertex over at most [`MAX_FRAMING_TIMES`] evenly spread times.
//!
//! On the GPU, the rig's textures are uploaded once and kept resident (the pipeline borrows
//! the rig unchanged for its whole life, so its image list is pinned; see
//! `GpuRenderer::sequence`), and [`FramePipeline::render_sequence`] pipelines a sequence:
//! frame k + 1 is evaluated, skinned and submitted before frame k is waited for and read
//! back, with every frame's bytes those of [`FramePipeline::render`].

use crate::anim::{ClipWeight, Evaluator, FramePose, PoseRequest};
#[cfg(feature = "gpu")]
use crate::gpu::{GpuContext, GpuError};
#[cfg(feature = "gpu")]
use crate::raster::GpuRenderer;
use crate::raster::{
    Aabb, Camera, CpuRenderer, DrawItem, FrameSettings, Framing, RenderOutput, View,
};
use crate::scene::{Rig, Topology};
#[cfg(feature = "gpu")]
use crate::skin::GpuSkinner;
use crate::skin::{PosedPrimitive, ScenePoser, SkinningMethod};

mod error;
mod warning;

pub use error::{PipelineError, SequenceError};
pub use warning::RenderWarning;

/// Most times [`FramePipeline::clip_bounds`] poses: longer lists are strided evenly.
pub const MAX_FRAMING_TIMES: usize = 256;

/// Intervals [`clip_framing_times`] divides the clips into.
pub const CLIP_FRAMING_STEPS: usize = 32;

/// The times a single frame at `time` is framed over when it is framed on its whole clip
/// (`rigblend render --framing clip`, and the default of the tests' fixed cameras): the
/// clips in play from 0 to the latest end at [`CLIP_FRAMING_STEPS`] + 1 evenly spaced
/// times, then `time` itself. Clips are indexed in `rig` as a [`PoseRequest`] holds them
/// (checked by the evaluator); an index out of range is left out here.
#[must_use]
pub fn clip_framing_times(rig: &Rig, clips: &[ClipWeight], time: f32) -> Vec<f32> {
    let end = clips
        .iter()
        .filter_map(|c| rig.clips.get(c.clip))
        .map(|c| c.end)
        .fold(0.0f32, f32::max);
    (0..=CLIP_FRAMING_STEPS)
        .map(|k| end * k as f32 / CLIP_FRAMING_STEPS as f32)
        .chain(std::iter::once(time))
        .collect()
}

/// The bounds of the posed vertices of the primitives that are drawn: triangle lists only
/// (points and lines are not drawn, and are reported by the importer, so they do not widen
/// the framing either). An entry whose mesh or primitive does not resolve in `rig` counts.
#[must_use]
pub fn drawn_bounds(rig: &Rig, posed: &[PosedPrimitive]) -> Aabb {
    posed
        .iter()
        .filter(|p| {
            rig.meshes
                .get(p.mesh)
                .and_then(|m| m.primitives.get(p.primitive))
                .is_none_or(|prim| prim.topology == Topology::Triangles)
        })
        .fold(Aabb::EMPTY, |b, p| b.union(Aabb::from_points(&p.positions)))
}

/// Where a frame's view comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CameraSource {
    /// One view for every frame (a camera framed on the clip's bounds, or a caller's).
    Fixed(View),
    /// A glTF camera, placed each frame by its node's world matrix.
    Gltf {
        /// Index into [`Rig::cameras`].
        camera: usize,
        /// The node that carries it.
        node: usize,
    },
}

impl CameraSource {
    /// A fixed view framing `bounds` as [`Camera::frame`] does, for `width × height`.
    ///
    /// # Errors
    /// [`PipelineError::View`] for empty or non-finite bounds or an unusable framing.
    pub fn framed(
        bounds: &Aabb,
        framing: &Framing,
        width: u32,
        height: u32,
    ) -> Result<Self, PipelineError> {
        let camera = Camera::frame(bounds, framing, width, height).map_err(PipelineError::View)?;
        Ok(Self::Fixed(
            camera.view(width, height).map_err(PipelineError::View)?,
        ))
    }

    /// The glTF camera `camera`, carried by the first node of the default scene that uses
    /// it.
    ///
    /// # Errors
    /// [`PipelineError::NoCamera`] when the index is out of range or no node of the default
    /// scene carries the camera.
    pub fn gltf(rig: &Rig, camera: usize) -> Result<Self, PipelineError> {
        if camera >= rig.cameras.len() {
            return Err(PipelineError::NoCamera {
                camera,
                reason: format!("the file has {} cameras", rig.cameras.len()),
            });
        }
        let node = rig
            .scene_nodes()
            .into_iter()
            .find(|&n| rig.nodes[n].camera == Some(camera))
            .ok_or_else(|| PipelineError::NoCamera {
                camera,
                reason: "no node of the default scene uses it".to_owned(),
            })?;
        Ok(Self::Gltf { camera, node })
    }

    /// The view of one frame of `settings`' size.
    ///
    /// # Errors
    /// [`PipelineError::Camera`] when a glTF camera cannot be placed,
    /// [`PipelineError::View`] when its view is unusable.
    pub fn view(
        &self,
        rig: &Rig,
        frame: &FramePose,
        settings: &FrameSettings,
    ) -> Result<View, PipelineError> {
        match *self {
            Self::Fixed(view) => Ok(view),
            Self::Gltf { camera, node } => {
                let (w, h) = (settings.width, settings.height);
                let world = frame.world.get(node).copied().unwrap_or_default();
                let placed = Camera::from_gltf(&rig.cameras[camera], world, w as f32 / h as f32)
                    .map_err(|source| PipelineError::Camera { camera, source })?;
                placed.view(w, h).map_err(PipelineError::View)
            }
        }
    }
}

/// One frame of [`FramePipeline::render_sequence`]: what to pose, how to skin it, and
/// the camera.
#[derive(Clone, Copy, Debug)]
pub struct SequenceFrame<'a> {
    /// The pose (its time names the frame in errors).
    pub request: PoseRequest<'a>,
    /// The skinning method.
    pub method: SkinningMethod,
    /// The camera.
    pub camera: &'a CameraSource,
}

/// The host side of a GPU frame: evaluation, the CPU poses where the GPU skinner cannot
/// serve (tangents) and the draw-item list, borrowed apart from the backend so a sequence
/// can prepare frame k + 1 while the renderer holds frame k.
#[cfg(feature = "gpu")]
struct GpuFrameHost<'p, 'r> {
    rig: &'r Rig,
    evaluator: &'p mut Evaluator,
    poser: &'p mut ScenePoser,
    items: &'p mut Vec<DrawItem<'static>>,
}

#[cfg(feature = "gpu")]
impl GpuFrameHost<'_, '_> {
    /// Evaluates and skins `frame` (on `ctx`, with `skinner`) and hands its draw items and
    /// view to `draw`, whose error is the frame's [`PipelineError::GpuRender`].
    fn draw<T>(
        &mut self,
        ctx: &GpuContext,
        skinner: &mut GpuSkinner,
        frame: &SequenceFrame,
        settings: &FrameSettings,
        draw: impl FnOnce(&[DrawItem], &View) -> Result<T, GpuError>,
    ) -> Result<T, PipelineError> {
        let request = &frame.request;
        let method = frame.method;
        let time = request.time;
        let rig = self.rig;
        let pose = self
            .evaluator
            .evaluate(rig, request)
            .map_err(|source| PipelineError::Evaluate { time, source })?;
        let view = frame.camera.view(rig, pose, settings)?;
        skinner
            .skin(ctx, pose, method)
            .map_err(|source| PipelineError::GpuSkin { time, source })?;
        // The GPU skinner does not skin tangents: a rig with normal-mapped primitives is
        // also posed on the CPU, and those primitives are drawn from host vertices, so the
        // normal map shows as on the CPU backend.
        let has_tangents = rig
            .meshes
            .iter()
            .flat_map(|m| &m.primitives)
            .any(|p| p.tangents.is_some());
        let host = if has_tangents {
            Some(
                self.poser
                    .pose(rig, pose, method)
                    .map_err(|source| PipelineError::Skin { time, source })?,
            )
        } else {
            None
        };
        let mut items = reuse(std::mem::take(self.items));
        items.extend(crate::raster::skinned_draw_items_with_host(
            rig, skinner, pose, host,
        ));
        let result =
            draw(&items, &view).map_err(|source| PipelineError::GpuRender { time, source });
        *self.items = reuse(items);
        result
    }
}

/// The backend-specific half of a pipeline.
enum Backend<'r> {
    Cpu(Box<CpuRenderer>),
    #[cfg(feature = "gpu")]
    Gpu(Box<GpuBackend<'r>>),
    #[cfg(not(feature = "gpu"))]
    #[allow(dead_code)]
    Never(std::marker::PhantomData<&'r ()>),
}

/// The GPU half: the device, the skinner built for the rig, the renderer.
#[cfg(feature = "gpu")]
struct GpuBackend<'r> {
    ctx: &'r GpuContext,
    skinner: GpuSkinner,
    renderer: GpuRenderer,
    /// Whether the rig's textures stay resident ([`FramePipeline::set_gpu_resident`]).
    resident: bool,
}

/// Renders frames of one rig: evaluator, poser, renderer and their buffers live here and
/// are reused, so a warm pipeline renders a sequence without reallocating.
pub struct FramePipeline<'r> {
    rig: &'r Rig,
    evaluator: Evaluator,
    /// Poses on the CPU: the CPU backend's skinning, and framing on both backends.
    poser: ScenePoser,
    /// The capacity of the draw-item list, kept between frames (see [`reuse`]).
    items: Vec<DrawItem<'static>>,
    backend: Backend<'r>,
}

impl std::fmt::Debug for FramePipeline<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FramePipeline")
            .field("backend", &if self.is_gpu() { "gpu" } else { "cpu" })
            .finish_non_exhaustive()
    }
}

/// An empty vector of another lifetime with the same allocation: draw items borrow the
/// frame's buffers, so the list cannot outlive a frame, but its capacity can (collecting an
/// emptied vector's `into_iter` into a vector of a same-sized type reuses the allocation).
fn reuse<'b>(mut items: Vec<DrawItem<'_>>) -> Vec<DrawItem<'b>> {
    items.clear();
    items.into_iter().map(|_| unreachable!("emptied")).collect()
}

impl<'r> FramePipeline<'r> {
    /// A pipeline that skins and renders on the CPU.
    #[must_use]
    pub fn cpu(rig: &'r Rig) -> Self {
        Self::with_backend(rig, Backend::Cpu(Box::default()))
    }

    /// A pipeline that skins and renders on `ctx`'s device (animation stays on the CPU).
    ///
    /// # Errors
    /// What [`GpuSkinner::new`] and [`GpuRenderer::new`] report.
    #[cfg(feature = "gpu")]
    pub fn gpu(rig: &'r Rig, ctx: &'r GpuContext) -> Result<Self, GpuError> {
        let skinner = GpuSkinner::new(ctx, rig)?;
        let renderer = GpuRenderer::new(ctx)?;
        Ok(Self::with_backend(
            rig,
            Backend::Gpu(Box::new(GpuBackend {
                ctx,
                skinner,
                renderer,
                resident: true,
            })),
        ))
    }

    fn with_backend(rig: &'r Rig, backend: Backend<'r>) -> Self {
        Self {
            rig,
            evaluator: Evaluator::new(rig),
            poser: ScenePoser::new(rig),
            items: Vec::new(),
            backend,
        }
    }

    /// The rig this pipeline renders.
    #[must_use]
    pub fn rig(&self) -> &'r Rig {
        self.rig
    }

    /// Whether frames are skinned and rendered on the GPU.
    #[must_use]
    pub fn is_gpu(&self) -> bool {
        !matches!(self.backend, Backend::Cpu(_))
    }

    /// Evaluates one pose.
    ///
    /// # Errors
    /// [`PipelineError::Evaluate`].
    pub fn evaluate(&mut self, request: &PoseRequest) -> Result<&FramePose, PipelineError> {
        self.evaluator
            .evaluate(self.rig, request)
            .map_err(|source| PipelineError::Evaluate {
                time: request.time,
                source,
            })
    }

    /// Evaluates `request` and poses every mesh instance on the CPU with `method`: the
    /// world-space vertex buffers an embedder draws itself (reused from call to call).
    ///
    /// # Errors
    /// [`PipelineError::Evaluate`] or [`PipelineError::Skin`].
    pub fn pose(
        &mut self,
        request: &PoseRequest,
        method: SkinningMethod,
    ) -> Result<&[PosedPrimitive], PipelineError> {
        let time = request.time;
        let frame = self
            .evaluator
            .evaluate(self.rig, request)
            .map_err(|source| PipelineError::Evaluate { time, source })?;
        self.poser
            .pose(self.rig, frame, method)
            .map_err(|source| PipelineError::Skin { time, source })
    }

    /// The bounds of the posed vertices of every drawn primitive over `times`, for every
    /// method in `methods` (points and lines, which are not drawn, do not count; see
    /// [`drawn_bounds`]): `request` at each time, at most [`MAX_FRAMING_TIMES`] of them
    /// (longer lists are strided evenly, the first time always included).
    ///
    /// # Errors
    /// [`PipelineError::Evaluate`] or [`PipelineError::Skin`] from a step,
    /// [`PipelineError::NothingToFrame`] when no vertex was posed.
    pub fn clip_bounds(
        &mut self,
        request: &PoseRequest,
        times: &[f32],
        methods: &[SkinningMethod],
    ) -> Result<Aabb, PipelineError> {
        let stride = times.len().div_ceil(MAX_FRAMING_TIMES).max(1);
        let mut bounds = Aabb::EMPTY;
        for &time in times.iter().step_by(stride) {
            let at = PoseRequest { time, ..*request };
            let frame = self
                .evaluator
                .evaluate(self.rig, &at)
                .map_err(|source| PipelineError::Evaluate { time, source })?;
            for &method in methods {
                let posed = self
                    .poser
                    .pose(self.rig, frame, method)
                    .map_err(|source| PipelineError::Skin { time, source })?;
                bounds = bounds.union(drawn_bounds(self.rig, posed));
            }
        }
        if bounds.is_empty() {
            return Err(PipelineError::NothingToFrame);
        }
        Ok(bounds)
    }

    /// Renders one frame of `request` skinned with `method` into `out`, reusing its
    /// buffers.
    ///
    /// # Errors
    /// The failing step's [`PipelineError`]; `out` is then left unspecified.
    pub fn render(
        &mut self,
        request: &PoseRequest,
        method: SkinningMethod,
        camera: &CameraSource,
        settings: &FrameSettings,
        out: &mut RenderOutput,
    ) -> Result<(), PipelineError> {
        let time = request.time;
        let rig = self.rig;
        match &mut self.backend {
            Backend::Cpu(renderer) => {
                let frame = self
                    .evaluator
                    .evaluate(rig, request)
                    .map_err(|source| PipelineError::Evaluate { time, source })?;
                let view = camera.view(rig, frame, settings)?;
                let mut items = reuse(std::mem::take(&mut self.items));
                let posed = self
                    .poser
                    .pose(rig, frame, method)
                    .map_err(|source| PipelineError::Skin { time, source })?;
                crate::raster::extend_draw_items(rig, posed, &mut items);
                let result = renderer
                    .render(&items, &view, settings, out)
                    .map_err(|source| PipelineError::Render { time, source });
                self.items = reuse(items);
                result
            }
            #[cfg(feature = "gpu")]
            Backend::Gpu(gpu) => {
                let GpuBackend {
                    ctx,
                    skinner,
                    renderer,
                    resident,
                } = &mut **gpu;
                let frame = SequenceFrame {
                    request: *request,
                    method,
                    camera,
                };
                let mut host = GpuFrameHost {
                    rig,
                    evaluator: &mut self.evaluator,
                    poser: &mut self.poser,
                    items: &mut self.items,
                };
                // The rig's images stay resident: the pipeline borrows the rig for its
                // whole life and owns the renderer, so the list cannot change in between.
                let resident = *resident;
                host.draw(ctx, skinner, &frame, settings, |items, view| {
                    if resident {
                        renderer.render_into_pinned(ctx, items, view, settings, out, &rig.images)
                    } else {
                        renderer.render_into(ctx, items, view, settings, out)
                    }
                })
            }
            #[cfg(not(feature = "gpu"))]
            Backend::Never(_) => unreachable!("no such backend"),
        }
    }

    /// Renders `count` frames with the same `settings`, `frame(k)` giving frame k, each
    /// into `out` and then handed to `done(k, out)` in order. On the GPU the frames are
    /// pipelined: the rig's textures and static buffers are uploaded once, and frame k + 1
    /// is submitted before frame k is waited for and read back (two frames in flight).
    /// Every frame's bytes are those [`FramePipeline::render`] gives it.
    ///
    /// # Errors
    /// [`SequenceError::Render`] with the first frame that failed, after every frame
    /// before it was handed to `done`; [`SequenceError::Output`] with the first error of
    /// `done`. Frames still in flight are waited for and discarded.
    pub fn render_sequence<'q, E>(
        &mut self,
        count: usize,
        settings: &FrameSettings,
        mut frame: impl FnMut(usize) -> SequenceFrame<'q>,
        out: &mut RenderOutput,
        mut done: impl FnMut(usize, &mut RenderOutput) -> Result<(), E>,
    ) -> Result<(), SequenceError<E>> {
        #[cfg(feature = "gpu")]
        if let Backend::Gpu(gpu) = &mut self.backend {
            let GpuBackend {
                ctx,
                skinner,
                renderer,
                resident,
            } = &mut **gpu;
            let ctx: &GpuContext = ctx;
            let rig = self.rig;
            let mut host = GpuFrameHost {
                rig,
                evaluator: &mut self.evaluator,
                poser: &mut self.poser,
                items: &mut self.items,
            };
            let mut sequence = if *resident {
                renderer.sequence_keeping_pin(ctx, &rig.images)
            } else {
                // Nothing in the pin: every image is uploaded with its frame.
                renderer.sequence(ctx, &[])
            };
            // Frames below `submitted` were submitted (or finished), below `finished`
            // handed to `done`; `limit` drops to a frame whose submission failed, whose
            // error is returned once every frame before it is done.
            let (mut submitted, mut finished, mut limit) = (0, 0, count);
            let mut failed = None;
            let mut times = std::collections::VecDeque::with_capacity(2);
            let mut retries = 0;
            while finished < limit {
                while submitted < limit && submitted < finished + 2 {
                    let f = frame(submitted);
                    let drawn = host.draw(ctx, skinner, &f, settings, |items, view| {
                        sequence.submit(items, view, settings)
                    });
                    match drawn {
                        Ok(()) => {
                            times.push_back(f.request.time);
                            submitted += 1;
                        }
                        Err(source) => {
                            failed = Some(SequenceError::Render {
                                frame: submitted,
                                source,
                            });
                            limit = submitted;
                        }
                    }
                }
                if finished == limit {
                    break;
                }
                let time = times.pop_front().unwrap_or(f32::NAN);
                match sequence.finish(out) {
                    Ok(true) => {
                        done(finished, out).map_err(|error| SequenceError::Output {
                            frame: finished,
                            error,
                        })?;
                        finished += 1;
                        retries = 0;
                    }
                    Ok(false) => {
                        // The bin lists overflowed: the renderer made room; the frame in
                        // flight behind it had the same room, so both are submitted again.
                        let mut discard = RenderOutput::default();
                        while sequence.in_flight() > 0 {
                            let _ = sequence.finish(&mut discard);
                        }
                        times.clear();
                        submitted = finished;
                        retries += 1;
                        if retries > 2 {
                            let source = PipelineError::GpuRender {
                                time,
                                source: GpuError::Readback {
                                    what: "GPU render output".to_string(),
                                    message: "the binned raster overflowed its lists repeatedly"
                                        .to_string(),
                                },
                            };
                            return Err(SequenceError::Render {
                                frame: finished,
                                source,
                            });
                        }
                    }
                    Err(source) => {
                        let source = PipelineError::GpuRender { time, source };
                        return Err(SequenceError::Render {
                            frame: finished,
                            source,
                        });
                    }
                }
            }
            return failed.map_or(Ok(()), Err);
        }
        for k in 0..count {
            let f = frame(k);
            self.render(&f.request, f.method, f.camera, settings, out)
                .map_err(|source| SequenceError::Render { frame: k, source })?;
            done(k, out).map_err(|error| SequenceError::Output { frame: k, error })?;
        }
        Ok(())
    }

    /// Whether the GPU backend keeps the rig's textures resident (the default); off, they
    /// are uploaded with every frame as before (benchmarks compare both in one run).
    #[doc(hidden)]
    pub fn set_gpu_resident(&mut self, on: bool) {
        #[cfg(feature = "gpu")]
        if let Backend::Gpu(gpu) = &mut self.backend {
            gpu.resident = on;
        }
        let _ = on;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clip_framing_times_span_the_longest_clip_then_the_frame() {
        let glb = crate::authoring::rigs::character().expect("bundled rig builds");
        let rig = crate::import::load_slice(&glb, None).expect("bundled rig loads");
        let end = rig.clips.iter().map(|c| c.end).fold(0.0f32, f32::max);
        assert!(end > 0.0 && rig.clips.len() > 1);
        let all: Vec<ClipWeight> = (0..rig.clips.len())
            .map(|clip| ClipWeight { clip, weight: 1.0 })
            // An index past the rig's clips is left out, not a panic.
            .chain(std::iter::once(ClipWeight {
                clip: 99,
                weight: 1.0,
            }))
            .collect();
        let t = clip_framing_times(&rig, &all, 0.3);
        assert_eq!(t.len(), CLIP_FRAMING_STEPS + 2);
        assert_eq!(
            (t[0], t[CLIP_FRAMING_STEPS], t[CLIP_FRAMING_STEPS + 1]),
            (0.0, end, 0.3)
        );
        assert!(t[..=CLIP_FRAMING_STEPS].windows(2).all(|w| w[0] < w[1]));
        // No clips in play: the rest pose, framed at time 0 and at the frame's time.
        let none = clip_framing_times(&rig, &[], 0.3);
        assert!(none[..=CLIP_FRAMING_STEPS].iter().all(|&x| x == 0.0));
        assert_eq!(none[CLIP_FRAMING_STEPS + 1], 0.3);
    }

    #[test]
    fn a_pipeline_frames_and_renders_a_rig_and_reuses_its_item_list() {
        let glb = crate::authoring::rigs::character().expect("bundled rig builds");
        let rig = crate::import::load_slice(&glb, None).expect("bundled rig loads");
        let clips = [ClipWeight {
            clip: rig.find_clip("walk").expect("walk clip"),
            weight: 1.0,
        }];
        let mut pipeline = FramePipeline::cpu(&rig);
        let request = PoseRequest::new(&clips, 0.25);
        let bounds = pipeline
            .clip_bounds(&request, &[0.0, 0.5, 1.0], &[SkinningMethod::Dqs])
            .unwrap();
        let settings = FrameSettings {
            width: 32,
            height: 32,
            ssaa: 1,
            ..FrameSettings::default()
        };
        let camera = CameraSource::framed(&bounds, &Framing::default(), 32, 32).unwrap();
        let mut out = RenderOutput::default();
        pipeline
            .render(&request, SkinningMethod::Dqs, &camera, &settings, &mut out)
            .unwrap();
        let covered = out.visibility.iter().filter(|&&k| k != u64::MAX).count();
        assert!(covered > 0, "the character covers part of the frame");
        let capacity = pipeline.items.capacity();
        assert!(capacity > 0, "the item list keeps its allocation");
        let first = out.clone();
        pipeline
            .render(&request, SkinningMethod::Dqs, &camera, &settings, &mut out)
            .unwrap();
        assert_eq!(out, first, "a warm pipeline renders the same frame");
        assert_eq!(pipeline.items.capacity(), capacity);
    }

    #[test]
    fn errors_name_the_step() {
        let rig = Rig::default();
        let mut pipeline = FramePipeline::cpu(&rig);
        let request = PoseRequest::new(&[], 0.0);
        let err = pipeline
            .clip_bounds(&request, &[0.0], &[SkinningMethod::Dqs])
            .unwrap_err();
        assert!(matches!(err, PipelineError::NothingToFrame), "{err}");
        assert!(!err.is_gpu());
        let err = CameraSource::gltf(&rig, 0).unwrap_err();
        assert_eq!(err.to_string(), "camera 0: the file has 0 cameras");
        let bad = PoseRequest::new(&[], f32::NAN);
        assert!(matches!(
            pipeline.evaluate(&bad),
            Err(PipelineError::Evaluate { .. })
        ));
    }
}
