//! `rigblend render`: render frames of a glTF file to PNG, a PNG sequence, GIF or APNG.
//!
//! ```text
//! rigblend render FILE [--clip NAME[:W]]... [--time T] [-o out.png] [--size WxH]
//!                 [--skinning dqs|lbs] [--ssaa 1|2|4] [--shading pbr|lambert|unlit|normals]
//!                 [--backend auto|cpu|gpu] [--frames A..B] [--shard K/N] [--fps N]
//!                 [--compare dqs,lbs]
//!                 [--yaw DEG] [--pitch DEG] [--fov DEG] [--distance M] [--camera N]
//!                 [--scene N] [--framing frame|clip] [--orbit DEG] [--strict]
//!                 [--background '#rrggbb'|transparent] [--blend ..] [--interp ..] [--play ..]
//! ```
//!
//! With only a file it renders the first clip at t = 0, 512×512, to `<file stem>.png`.
//! Sequences: `--frames A..B` (B excluded; `A..=B` includes it) at `--fps`, frame k at
//! t = k / fps, to `-o out_%04d.png`, `-o anim.gif` or `-o anim.apng`; an animated output
//! without `--frames` gets the whole clip. The automatic camera fits a single frame's own
//! bounds, and a sequence's bounds over all its frames, so the framing is steady across
//! frames (`--framing` chooses; `--orbit` turns it about the framing centre). Points and
//! lines are not drawn and do not count in the bounds. `--camera N` without `--size` takes
//! the camera's `aspectRatio`. Every import warning is printed on stderr, one line each;
//! `--strict` makes any of them an error (exit status 2).
//!
//! `--shard K/N` renders only every N-th frame of the sequence, starting at its K-th, for
//! array jobs (Slurm, Kubernetes indexed Jobs): each frame keeps the file name and the
//! pixels it has in the unsharded render (the camera frames, and orbits over, the whole
//! range), so N shards together write exactly the files one unsharded run writes.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use glam::Vec4;
use rayon::prelude::*;

use rigblend::anim::{ClipWeight, IkSolve, PoseRequest};
use rigblend::gpu::GpuContext;
use rigblend::output::{self, AnimationFormat, AnimationWriter};
use rigblend::pipeline::{
    clip_framing_times, CameraSource, FramePipeline, PipelineError, SequenceError, SequenceFrame,
};
use rigblend::raster::{self, Background, FrameSettings, Framing, RenderOutput};
use rigblend::scene::Rig;
use rigblend::skin::SkinningMethod;

use super::args::{
    check_time, named, parse_frames, parse_in_range, parse_shard, AnimArgs, LoadArgs,
};

/// Arguments of `rigblend render`.
#[derive(clap::Args)]
pub struct RenderArgs {
    /// The .glb or .gltf file.
    pub file: PathBuf,
    #[command(flatten)]
    pub anim: AnimArgs,
    /// Time in seconds of a single frame.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub time: f32,
    /// Output: `out.png`, `out_%04d.png` (one PNG per frame), `anim.gif`, `anim.apng`,
    /// `anim.mp4` or `anim.webm` (video through an installed `ffmpeg`).
    /// Default: `<file stem>.png`, or `<file stem>_%04d.png` with `--frames`.
    #[arg(short = 'o', long)]
    pub output: Option<String>,
    /// Output size in pixels (default 512x512; with `--camera` whose camera gives an
    /// `aspectRatio`, 512 pixels on the longer side at that ratio).
    #[arg(long, value_parser = parse_size, allow_hyphen_values = true)]
    pub size: Option<(u32, u32)>,
    /// Render scene N of the file (default: the file's default scene).
    #[arg(long, value_name = "N")]
    pub scene: Option<usize>,
    /// What the automatic camera fits: `frame`, each frame's own bounds, or `clip`, the
    /// bounds over the whole clip (a single frame) or the sequence, steady across frames.
    /// Default: `frame` for a single frame, `clip` for a sequence.
    #[arg(long, value_enum)]
    pub framing: Option<FramingArg>,
    /// Turntable: the automatic camera turns DEG degrees about the framing centre over a
    /// sequence (frame k of N at yaw + DEG·k/N, so 360 loops without a repeated frame).
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub orbit: Option<f32>,
    /// Skinning method.
    #[arg(long, value_parser = named::<SkinningMethod>(), default_value_t = SkinningMethod::Dqs)]
    pub skinning: SkinningMethod,
    /// Supersampling per axis (1, 2 or 4).
    #[arg(long, default_value_t = 2, value_parser = parse_ssaa, allow_negative_numbers = true)]
    pub ssaa: u32,
    /// Shading model: glTF metallic-roughness under the default light rig, the Lambert look,
    /// the base colour alone, or the shading normal as a colour.
    #[arg(long, value_parser = named::<raster::Shading>(), default_value_t = raster::Shading::Pbr)]
    pub shading: raster::Shading,
    /// Most raster work per frame: samples in the bounding boxes of the triangles drawn,
    /// summed (default 1073741824, 64 full layers of 2048x2048 at ssaa 2).
    #[arg(long, value_name = "N", value_parser = crate::cli::args::parse_limit)]
    pub max_raster_work: Option<u64>,
    /// Where to render: `auto` uses a hardware GPU when one exists, else the CPU.
    #[arg(long, value_enum, default_value_t = BackendArg::Auto)]
    pub backend: BackendArg,
    /// Frames to render, `A..B` (B excluded) or `A..=B`; frame k is at t = k / fps.
    #[arg(long, value_parser = parse_frames, allow_hyphen_values = true)]
    pub frames: Option<(u32, u32)>,
    /// Render only every N-th frame of the sequence, starting at its K-th (0 <= K < N),
    /// under the file names of the unsharded render; needs a `%04d` output pattern.
    #[arg(long, value_name = "K/N", value_parser = parse_shard, allow_hyphen_values = true)]
    pub shard: Option<(u32, u32)>,
    /// Frames per second of a sequence (1 to 1000).
    #[arg(long, default_value_t = 24, value_parser = parse_fps, allow_negative_numbers = true)]
    pub fps: u32,
    /// Render two skinning methods side by side: `dqs,lbs`.
    #[arg(long, value_parser = parse_compare)]
    pub compare: Option<(SkinningMethod, SkinningMethod)>,
    /// Camera yaw in degrees about +Y (default 30).
    #[arg(long, allow_negative_numbers = true)]
    pub yaw: Option<f32>,
    /// Camera pitch in degrees above the horizon (default 15).
    #[arg(long, allow_negative_numbers = true)]
    pub pitch: Option<f32>,
    /// Vertical field of view in degrees (default 40).
    #[arg(long, allow_negative_numbers = true)]
    pub fov: Option<f32>,
    /// Camera distance from the model's centre (default: fit the bounds).
    #[arg(long, allow_negative_numbers = true)]
    pub distance: Option<f32>,
    /// Look through the file's camera N (the first node that carries it).
    #[arg(long, value_parser = parse_camera, allow_negative_numbers = true)]
    pub camera: Option<usize>,
    /// Background: `#rrggbb` (sRGB) or `transparent`.
    #[arg(long, default_value = "#333333", value_parser = parse_background)]
    pub background: Background,
    #[command(flatten)]
    pub load: LoadArgs,
}

/// `--framing` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum FramingArg {
    /// Fit each frame's own bounds.
    Frame,
    /// Fit the bounds over the whole clip (single frame) or all rendered frames.
    Clip,
}

/// `--backend` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BackendArg {
    /// A hardware GPU when one exists, else the CPU (software Vulkan adapters such as
    /// lavapipe are slower than the CPU path, so `auto` passes them over).
    Auto,
    /// The CPU path.
    Cpu,
    /// The wgpu compute path on any Vulkan adapter, lavapipe included.
    Gpu,
}

fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WIDTHxHEIGHT, got {s:?}"))?;
    let dim = |t: &str| {
        t.parse::<u32>()
            .ok()
            .filter(|&v| (1..=8192).contains(&v))
            .ok_or_else(|| format!("size {t:?} is not a whole number from 1 to 8192"))
    };
    Ok((dim(w)?, dim(h)?))
}

fn parse_fps(s: &str) -> Result<u32, String> {
    parse_in_range(s, 1..=1000)
}

fn parse_camera(s: &str) -> Result<usize, String> {
    s.trim()
        .parse::<usize>()
        .map_err(|_| format!("expected a camera index (a whole number from 0), got {s:?}"))
}

fn parse_ssaa(s: &str) -> Result<u32, String> {
    match s {
        "1" => Ok(1),
        "2" => Ok(2),
        "4" => Ok(4),
        _ => Err(format!("supersampling must be 1, 2 or 4, got {s:?}")),
    }
}

fn parse_compare(s: &str) -> Result<(SkinningMethod, SkinningMethod), String> {
    let one = |t: &str| {
        t.trim()
            .parse::<SkinningMethod>()
            .map_err(|e| e.to_string())
    };
    let (a, b) = s
        .split_once(',')
        .ok_or_else(|| format!("expected two methods like dqs,lbs, got {s:?}"))?;
    Ok((one(a)?, one(b)?))
}

fn parse_background(s: &str) -> Result<Background, String> {
    if s.eq_ignore_ascii_case("transparent") {
        return Ok(Background::Transparent);
    }
    let hex = s.strip_prefix('#').unwrap_or(s);
    if hex.len() != 6 || !hex.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(format!("expected #rrggbb or transparent, got {s:?}"));
    }
    let decode = raster::srgb::decode_table();
    let byte = |i: usize| u8::from_str_radix(&hex[i..i + 2], 16).map_err(|e| e.to_string());
    Ok(Background::Opaque(Vec4::new(
        decode[usize::from(byte(0)?)],
        decode[usize::from(byte(2)?)],
        decode[usize::from(byte(4)?)],
        1.0,
    )))
}

/// What to render: the frame times and where they go.
struct Plan {
    /// The times of the frames this process renders.
    times: Vec<f32>,
    /// The times of every frame of the sequence (all shards), which the camera frames.
    all_times: Vec<f32>,
    /// With `--shard`: the sequence file index of each frame in `times`.
    shard_indices: Option<Vec<usize>>,
    fps: u32,
    output: String,
    format: Option<AnimationFormat>,
}

fn plan(args: &RenderArgs, rig: &Rig, clips: &[ClipWeight]) -> anyhow::Result<Plan> {
    if args.fps == 0 || args.fps > 1000 {
        bail!("--fps must be from 1 to 1000, got {}", args.fps);
    }
    let stem = args
        .file
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("render")
        .to_owned();
    let output = match (&args.output, args.frames) {
        (Some(o), _) => o.clone(),
        (None, Some(_)) => format!("{stem}_%04d.png"),
        (None, None) => format!("{stem}.png"),
    };
    check_output_dir(&output)?;
    let animated_path = output.contains('%')
        || matches!(
            Path::new(&output)
                .extension()
                .and_then(|e| e.to_str())
                .map(str::to_ascii_lowercase)
                .as_deref(),
            Some("gif" | "apng" | "mp4" | "webm")
        );
    let fps = args.fps as f32;
    let frames = match args.frames {
        Some(f) => Some(f),
        None if animated_path => {
            // The whole clip: from 0 to the latest key of the clips in play.
            let end = clips
                .iter()
                .map(|c| rig.clips[c.clip].end)
                .fold(0.0f32, f32::max);
            let count = (f64::from(end) * f64::from(args.fps)).round() + 1.0;
            if count > 100_000.0 {
                bail!(
                    "the clip lasts {end} s: {count} frames at {} fps is over the 100000-frame \
                     limit; pass --frames",
                    args.fps
                );
            }
            Some((0, count as u32))
        }
        None => None,
    };
    let Some((a, b)) = frames else {
        if args.shard.is_some() {
            bail!(
                "--shard splits a sequence: pass --frames A..B or an -o pattern like out_%04d.png"
            );
        }
        let ext = Path::new(&output)
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        if ext.as_deref() != Some("png") {
            bail!("output {output:?}: a single frame is written as .png");
        }
        let time = check_time("--time", args.time)?;
        return Ok(Plan {
            times: vec![time],
            all_times: vec![time],
            shard_indices: None,
            fps: args.fps,
            output,
            format: None,
        });
    };
    let format = AnimationFormat::from_path(&output).with_context(|| {
        format!(
            "output {output:?}: a sequence needs a %04d pattern, .gif, .apng, .png (APNG), .mp4 or .webm"
        )
    })?;
    if matches!(format, AnimationFormat::Mp4 | AnimationFormat::WebM)
        && args.background == Background::Transparent
    {
        bail!("output {output:?}: videos have no alpha; use an opaque --background or .apng");
    }
    let all_times: Vec<f32> = (a..b).map(|k| k as f32 / fps).collect();
    let (times, shard_indices) = match args.shard {
        None => (all_times.clone(), None),
        Some((k, n)) => {
            if format != AnimationFormat::PngSequence {
                bail!(
                    "output {output:?}: --shard writes one PNG per frame, so it needs a pattern \
                     like out_%04d.png (a GIF or APNG holds the whole sequence)"
                );
            }
            if args.anim.root_motion_out.is_some() {
                bail!(
                    "--root-motion-out with --shard: every shard would write the same file; \
                     write the trajectory in a run without --shard"
                );
            }
            let indices: Vec<usize> = (k as usize..all_times.len()).step_by(n as usize).collect();
            (
                indices.iter().map(|&i| all_times[i]).collect(),
                Some(indices),
            )
        }
    };
    Ok(Plan {
        times,
        all_times,
        shard_indices,
        fps: args.fps,
        output,
        format: Some(format),
    })
}

/// Fails early, before any rendering, when the output's directory does not exist.
fn check_output_dir(output: &str) -> anyhow::Result<()> {
    let dir = match Path::new(output).parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => return Ok(()),
    };
    match std::fs::metadata(dir) {
        Ok(meta) if meta.is_dir() => {}
        Ok(_) => bail!(
            "cannot write {output}: {} is not a directory",
            dir.display()
        ),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => bail!(
            "cannot write {output}: the directory {} does not exist",
            dir.display()
        ),
        Err(e) => bail!("cannot write {output}: {}: {e}", dir.display()),
    }
    Ok(())
}

/// Everything that is the same for every frame.
struct Job<'a> {
    rig: &'a Rig,
    anim: &'a AnimArgs,
    clips: Vec<ClipWeight>,
    ik: Vec<IkSolve>,
    layers: &'a [rigblend::anim::ClipLayer<'a>],
    root_motion: Option<usize>,
    settings: FrameSettings,
    /// One camera for every frame, or one per frame (`--framing frame`, `--orbit`).
    cameras: Vec<CameraSource>,
}

impl Job<'_> {
    /// Renders the frame at `time` with `method` through `pipeline` (animation always on
    /// the CPU, skinning and raster on the pipeline's backend).
    fn render(
        &self,
        pipeline: &mut FramePipeline,
        frame: usize,
        time: f32,
        method: SkinningMethod,
        out: &mut RenderOutput,
    ) -> Result<(), PipelineError> {
        let f = self.frame(frame, time, method);
        pipeline.render(&f.request, method, f.camera, &self.settings, out)
    }

    /// The frame at `time` (the `frame`-th of the sequence) with `method`.
    fn frame(&self, frame: usize, time: f32, method: SkinningMethod) -> SequenceFrame<'_> {
        let request = PoseRequest {
            root_motion: self.root_motion,
            ..self.anim.request(&self.clips, &self.ik, self.layers, time)
        };
        let camera = &self.cameras[frame.min(self.cameras.len() - 1)];
        SequenceFrame {
            request,
            method,
            camera,
        }
    }
}

/// The frame size without `--size`: 512×512, or with `--camera` whose perspective camera
/// gives an `aspectRatio`, 512 pixels on the longer side at that ratio (the shorter side
/// rounded, at least 1).
fn default_size(rig: &Rig, camera: Option<usize>) -> (u32, u32) {
    const SIDE: f32 = 512.0;
    match camera.and_then(|c| rig.cameras.get(c)) {
        Some(&rigblend::scene::Camera::Perspective {
            aspect: Some(a), ..
        }) if a.is_finite() && a > 0.0 => {
            let short = |x: f32| (x.round() as u32).clamp(1, 512);
            if a >= 1.0 {
                (512, short(SIDE / a))
            } else {
                (short(SIDE * a), 512)
            }
        }
        _ => (512, 512),
    }
}

/// Places two equally sized frames side by side.
fn side_by_side(a: &RenderOutput, b: &RenderOutput) -> RenderOutput {
    let (w, h) = (a.width as usize, a.height as usize);
    let mut rgba8 = Vec::with_capacity(w * h * 8);
    for row in 0..h {
        rgba8.extend_from_slice(&a.rgba8[row * w * 4..(row + 1) * w * 4]);
        rgba8.extend_from_slice(&b.rgba8[row * w * 4..(row + 1) * w * 4]);
    }
    RenderOutput {
        width: a.width * 2,
        height: a.height,
        rgba8,
        visibility: Vec::new(),
        unresolved_samples: a.unresolved_samples + b.unresolved_samples,
    }
}

/// Runs the subcommand.
pub fn run(args: RenderArgs) -> anyhow::Result<ExitCode> {
    let mut rig = args.load.load_reporting(&args.file, "cannot load")?;
    if let Some(scene) = args.scene {
        rig.select_scene(scene)
            .map_err(|e| anyhow::anyhow!("--scene {scene}: {e}"))?;
    }
    let rig = rig;
    let clips = args.anim.clip_weights(&rig)?;
    let ik = args.anim.ik_solves(&rig)?;
    let layer_set = args.anim.clip_layers(&rig)?;
    let layers = layer_set.layers();
    let root_motion = args.anim.root_motion_node(&rig)?;
    let plan = plan(&args, &rig, &clips)?;
    if plan.times.is_empty() {
        // An array job with more shards than frames: nothing to do is not a failure.
        let (k, n) = args.shard.unwrap_or((0, 1));
        eprintln!(
            "rigblend: shard {k}/{n} has no frames of the {}-frame sequence; nothing written",
            plan.all_times.len()
        );
        return Ok(ExitCode::SUCCESS);
    }
    let methods: Vec<SkinningMethod> = match args.compare {
        Some((a, b)) => vec![a, b],
        None => vec![args.skinning],
    };
    let (width, height) = args.size.unwrap_or_else(|| default_size(&rig, args.camera));
    let settings = FrameSettings {
        width,
        height,
        ssaa: args.ssaa,
        background: args.background,
        shading: args.shading,
        limits: raster::RenderLimits {
            max_raster_work: args
                .max_raster_work
                .unwrap_or(raster::RenderLimits::DEFAULT_MAX_RASTER_WORK),
        },
    };

    let cameras = match args.camera {
        Some(c) => {
            if args.framing.is_some() || args.orbit.is_some() {
                bail!("--framing and --orbit place the automatic camera; drop them or --camera");
            }
            vec![CameraSource::gltf(&rig, c).map_err(|e| match e {
                PipelineError::NoCamera { camera, reason } => {
                    anyhow::anyhow!("--camera {camera}: {reason}")
                }
                other => other.into(),
            })?]
        }
        None => {
            let request = PoseRequest {
                root_motion,
                ..args.anim.request(&clips, &ik, &layers, 0.0)
            };
            let mut framing = Framing::default();
            if let Some(y) = args.yaw {
                framing.yaw_deg = y;
            }
            if let Some(p) = args.pitch {
                framing.pitch_deg = p;
            }
            if let Some(f) = args.fov {
                framing.fov_y_deg = f;
            }
            framing.distance = args.distance;
            // A single frame is framed on itself, a sequence on all its frames: all the
            // frames of every shard under --shard, so every shard frames (and orbits) alike.
            let single = plan.all_times.len() == 1;
            let per_frame = args.framing.unwrap_or(if single {
                FramingArg::Frame
            } else {
                FramingArg::Clip
            }) == FramingArg::Frame;
            let mut pipeline = FramePipeline::cpu(&rig);
            let clip_bounds = if per_frame {
                None
            } else if single {
                let t = clip_framing_times(&rig, &clips, plan.all_times[0]);
                Some(pipeline.clip_bounds(&request, &t, &methods)?)
            } else {
                Some(pipeline.clip_bounds(&request, &plan.all_times, &methods)?)
            };
            let orbit = args.orbit.unwrap_or(0.0);
            if !orbit.is_finite() {
                bail!("--orbit must be a finite number of degrees, got {orbit}");
            }
            let n = plan.all_times.len();
            if let (Some(bounds), true) = (clip_bounds, orbit == 0.0) {
                vec![CameraSource::framed(&bounds, &framing, width, height)?]
            } else {
                let mut cameras = Vec::with_capacity(plan.times.len());
                for (i, &t) in plan.times.iter().enumerate() {
                    // The frame's index in the whole sequence, which sets its orbit angle.
                    let k = plan.shard_indices.as_ref().map_or(i, |s| s[i]);
                    let bounds = match clip_bounds {
                        Some(b) => b,
                        None => pipeline.clip_bounds(&request, &[t], &methods)?,
                    };
                    let turned = Framing {
                        yaw_deg: framing.yaw_deg + orbit * k as f32 / n as f32,
                        ..framing
                    };
                    cameras.push(CameraSource::framed(&bounds, &turned, width, height)?);
                }
                cameras
            }
        }
    };
    // Render-time warnings (after the import ones), counted by --strict the same way.
    let render_warnings: Vec<_> = cameras
        .first()
        .map(|c| c.warnings(&rig, &settings))
        .unwrap_or_default();
    args.load.report(&args.file, &render_warnings)?;
    args.anim.write_root_motion(
        &rig,
        &PoseRequest {
            root_motion,
            ..args.anim.request(&clips, &ik, &layers, 0.0)
        },
        &plan.times,
    )?;
    let job = Job {
        rig: &rig,
        anim: &args.anim,
        clips,
        ik,
        layers: &layers,
        root_motion,
        settings,
        cameras,
    };

    let frames = match choose_backend(args.backend, plan.times.len())? {
        Backend::Cpu => render_cpu_frames(&job, &plan, &methods, 0, None)?,
        Backend::Gpu {
            ctx,
            fallback,
            measure,
        } => render_gpu_frames(&job, &plan, &methods, ctx, fallback, measure)?,
    };
    eprintln!(
        "rigblend: wrote {} frame{} to {}",
        frames,
        if frames == 1 { "" } else { "s" },
        plan.output
    );
    Ok(ExitCode::SUCCESS)
}

enum Backend {
    Cpu,
    /// `fallback`: go on on the CPU if the GPU fails (`--backend auto`); `measure`: time the
    /// first frame on both paths and render on the faster (`--backend auto` with a software
    /// adapter).
    Gpu {
        ctx: Box<GpuContext>,
        fallback: bool,
        measure: bool,
    },
}

/// The first frame's time on the GPU pipeline (its second render: the first also creates
/// buffers and uploads the rig) and on a CPU pipeline, `None` where a path fails. Both
/// paths give the same image, so the sequence is then rendered on the faster.
fn time_first_frame(
    job: &Job,
    plan: &Plan,
    methods: &[SkinningMethod],
    gpu: &mut FramePipeline,
) -> (Option<Duration>, Option<Duration>) {
    let Some(&t) = plan.times.first() else {
        return (None, None);
    };
    let mut out = RenderOutput::default();
    let mut time = |pipeline: &mut FramePipeline| {
        let start = Instant::now();
        for &m in methods {
            job.render(pipeline, 0, t, m, &mut out).ok()?;
        }
        Some(start.elapsed())
    };
    let gpu_time = time(gpu).and_then(|_| time(gpu));
    let cpu_time = time(&mut FramePipeline::cpu(job.rig));
    (gpu_time, cpu_time)
}

/// Frames a sequence needs before `--backend auto` measures a software adapter against the
/// CPU. The measurement renders the first frame three times, twice on the GPU; on the 2-core
/// development machine lavapipe (Mesa 22.3.6) was 1.5-3.6x slower than the CPU path on every
/// scene measured (`benches/gpu.rs`, `frame_512`, with the specialised shade pass), so the
/// measurement costs up to about 8 CPU frames. From 32 frames on that is at most a quarter
/// of the sequence's time, the price of finding a scene where lavapipe wins; shorter
/// sequences render on the CPU without it. `RIGBLEND_AUTO_MEASURE_FRAMES=N` sets another
/// threshold (tests use a small one).
const MEASURE_MIN_FRAMES: usize = 32;

/// [`MEASURE_MIN_FRAMES`], or the `RIGBLEND_AUTO_MEASURE_FRAMES` override.
fn measure_min_frames() -> usize {
    std::env::var("RIGBLEND_AUTO_MEASURE_FRAMES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(MEASURE_MIN_FRAMES)
}

fn choose_backend(arg: BackendArg, frames: usize) -> anyhow::Result<Backend> {
    match arg {
        BackendArg::Cpu => Ok(Backend::Cpu),
        BackendArg::Gpu => {
            let ctx = GpuContext::new_blocking().context("--backend gpu")?;
            eprintln!("rigblend: rendering on the GPU ({})", ctx.adapter.name);
            Ok(Backend::Gpu {
                ctx: Box::new(ctx),
                fallback: false,
                measure: false,
            })
        }
        BackendArg::Auto => match GpuContext::new_blocking() {
            Ok(ctx) if ctx.adapter.device_type != wgpu::DeviceType::Cpu => {
                eprintln!("rigblend: rendering on the GPU ({})", ctx.adapter.name);
                Ok(Backend::Gpu {
                    ctx: Box::new(ctx),
                    fallback: true,
                    measure: false,
                })
            }
            // A software adapter (lavapipe) shares the CPU's cores: which path is faster
            // depends on the scene, so the first frame of a long enough sequence decides.
            Ok(ctx) if frames >= measure_min_frames() => Ok(Backend::Gpu {
                ctx: Box::new(ctx),
                fallback: true,
                measure: true,
            }),
            Ok(ctx) => {
                eprintln!(
                    "rigblend: rendering on the CPU (the GPU adapter {} is software; sequences \
                     of {} frames or more time both; --backend gpu uses it)",
                    ctx.adapter.name,
                    measure_min_frames()
                );
                Ok(Backend::Cpu)
            }
            Err(e) => {
                eprintln!("rigblend: rendering on the CPU ({e})");
                Ok(Backend::Cpu)
            }
        },
    }
}

/// Renders every planned frame on the GPU as one pipelined sequence
/// ([`FramePipeline::render_sequence`]: textures uploaded once, frame k read back while
/// frame k + 1 runs). With `fallback`, a GPU failure (a lost device, a buffer over the
/// adapter's limits) is reported and the remaining frames render on the CPU.
fn render_gpu_frames(
    job: &Job,
    plan: &Plan,
    methods: &[SkinningMethod],
    ctx: Box<GpuContext>,
    fallback: bool,
    measure: bool,
) -> anyhow::Result<usize> {
    let mut pipeline = match FramePipeline::gpu(job.rig, &ctx) {
        Ok(pipeline) => pipeline,
        Err(e) if fallback => {
            eprintln!("rigblend: the GPU path failed ({e}); rendering on the CPU");
            return render_cpu_frames(job, plan, methods, 0, None);
        }
        Err(e) => return Err(e).context("setting up the GPU path"),
    };
    if measure {
        let (gpu, cpu) = time_first_frame(job, plan, methods, &mut pipeline);
        let ms = |d: Option<Duration>| {
            d.map_or("failed".to_string(), |d| {
                format!("{:.1} ms", d.as_secs_f64() * 1e3)
            })
        };
        let on_gpu = matches!((gpu, cpu), (Some(g), Some(c)) if g < c);
        eprintln!(
            "rigblend: rendering on the {} (first frame: software GPU adapter {} {}, CPU {})",
            if on_gpu { "GPU" } else { "CPU" },
            ctx.adapter.name,
            ms(gpu),
            ms(cpu),
        );
        if !on_gpu {
            return render_cpu_frames(job, plan, methods, 0, None);
        }
    }
    let width = job.settings.width * methods.len() as u32;
    let mut sink = Sink::open(plan, width, job.settings.height)?;
    let bar = progress_bar(plan.times.len());
    // One render per (frame, method), in order; with two methods the first waits in
    // `first` for the second and they are written side by side.
    let per_frame = methods.len();
    let mut first = RenderOutput::default();
    let mut out = RenderOutput::default();
    let result = pipeline.render_sequence(
        plan.times.len() * per_frame,
        &job.settings,
        |r| {
            job.frame(
                r / per_frame,
                plan.times[r / per_frame],
                methods[r % per_frame],
            )
        },
        &mut out,
        |r, out| {
            if r % per_frame + 1 < per_frame {
                std::mem::swap(&mut first, out);
                return Ok(());
            }
            if per_frame == 2 {
                sink.push(&side_by_side(&first, out))?;
            } else {
                sink.push(out)?;
            }
            bar.inc(1);
            anyhow::Ok(())
        },
    );
    match result {
        Ok(()) => {}
        Err(SequenceError::Render { frame, source }) if fallback && source.is_gpu() => {
            let e = anyhow::Error::from(source);
            eprintln!("rigblend: the GPU path failed ({e:#}); rendering the rest on the CPU");
            bar.finish_and_clear();
            return render_cpu_frames(job, plan, methods, frame / per_frame, Some(sink));
        }
        Err(SequenceError::Render { source, .. }) => return Err(source.into()),
        Err(SequenceError::Output { error, .. }) => return Err(error),
    }
    bar.finish_and_clear();
    sink.finish()?;
    Ok(plan.times.len())
}

/// Sink for finished frames, in order.
enum Sink {
    Single(String),
    Animation(AnimationWriter),
    /// `--shard`: one PNG per frame, frame `k` to the pattern's `indices[k]`.
    Shard {
        pattern: String,
        indices: Vec<usize>,
        written: usize,
    },
}

impl Sink {
    fn open(plan: &Plan, width: u32, height: u32) -> anyhow::Result<Self> {
        if let Some(indices) = &plan.shard_indices {
            // Fails on a bad pattern before anything is rendered.
            output::frame_path(&plan.output, 0)?;
            return Ok(Sink::Shard {
                pattern: plan.output.clone(),
                indices: indices.clone(),
                written: 0,
            });
        }
        Ok(match plan.format {
            None => Sink::Single(plan.output.clone()),
            Some(format) => Sink::Animation(AnimationWriter::create(
                &plan.output,
                format,
                width,
                height,
                plan.fps,
                plan.times.len(),
            )?),
        })
    }

    fn push(&mut self, frame: &RenderOutput) -> anyhow::Result<()> {
        // Never silent: translucency deeper than the composited layers is reported.
        if frame.unresolved_samples > 0 {
            eprintln!(
                "rigblend: warning: {} samples have more than {} translucent layers (the \
                 background shows behind the last one)",
                frame.unresolved_samples,
                raster::shade::MAX_LAYERS
            );
        }
        match self {
            Sink::Single(path) => output::write_png(Path::new(path), frame)?,
            Sink::Animation(w) => w.push(frame)?,
            Sink::Shard {
                pattern,
                indices,
                written,
            } => {
                let index = *indices
                    .get(*written)
                    .context("more frames than the shard holds")?;
                output::write_png(&output::frame_path(pattern, index)?, frame)?;
                *written += 1;
            }
        }
        Ok(())
    }

    fn finish(self) -> anyhow::Result<()> {
        if let Sink::Animation(w) = self {
            w.finish()?;
        }
        Ok(())
    }
}

fn progress_bar(frames: usize) -> indicatif::ProgressBar {
    if frames < 2 || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(frames as u64);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} frames, {eta} left")
    {
        bar.set_style(style);
    }
    bar
}

/// Renders every planned frame on the CPU, frames in parallel on all cores (each thread
/// with its own evaluator, poser and renderer), written in order as they complete.
///
/// Starts at frame `first`, into `sink` when the GPU path hands over part-way.
fn render_cpu_frames(
    job: &Job,
    plan: &Plan,
    methods: &[SkinningMethod],
    first: usize,
    sink: Option<Sink>,
) -> anyhow::Result<usize> {
    let width = job.settings.width * methods.len() as u32;
    let mut sink = match sink {
        Some(s) => s,
        None => Sink::open(plan, width, job.settings.height)?,
    };
    let bar = progress_bar(plan.times.len() - first);
    let chunk = rayon::current_num_threads().max(1) * 2;
    let frames: Vec<usize> = (first..plan.times.len()).collect();
    for ks in frames.chunks(chunk) {
        let rendered: Vec<anyhow::Result<RenderOutput>> = ks
            .par_iter()
            .map_init(
                || FramePipeline::cpu(job.rig),
                |pipeline, &k| {
                    let mut outs = Vec::with_capacity(methods.len());
                    for &m in methods {
                        let mut out = RenderOutput::default();
                        job.render(pipeline, k, plan.times[k], m, &mut out)?;
                        outs.push(out);
                    }
                    Ok(if outs.len() == 2 {
                        side_by_side(&outs[0], &outs[1])
                    } else {
                        outs.swap_remove(0)
                    })
                },
            )
            .collect();
        for frame in rendered {
            sink.push(&frame?)?;
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    sink.finish()?;
    Ok(plan.times.len())
}
