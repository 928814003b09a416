//! Helpers shared by the integration tests: where the assets and the shared glTF corpora
//! live (skipping with a printed reason when absent, failing when `CI` is set), and a one-frame CPU renderer built on the library's frame
//! pipeline (`rigblend::pipeline`), as the CLI renders.
//!
//! Each test file includes this with `mod support;` and uses a subset, hence the
//! `dead_code` allowance.
#![allow(dead_code)]

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::Output;

use rigblend::anim::{ClipWeight, PoseRequest};
use rigblend::pipeline::{clip_framing_times, CameraSource, FramePipeline};
use rigblend::raster::{self, Background, FrameSettings, Framing, RenderOutput};
use rigblend::scene::Rig;
use rigblend::skin::SkinningMethod;

/// `assets/<name>`, rigblend's own committed rigs.
pub fn asset(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("assets")
        .join(name)
}

/// The 11 rigged and animated Khronos sample models, relative to [`samples_dir`].
pub const SAMPLE_MODELS: &[&str] = &[
    "AnimatedMorphCube/glTF-Binary/AnimatedMorphCube.glb",
    "AnimatedTriangle/glTF/AnimatedTriangle.gltf",
    "BoxAnimated/glTF-Binary/BoxAnimated.glb",
    "CesiumMan/glTF-Binary/CesiumMan.glb",
    "CesiumMilkTruck/glTF-Binary/CesiumMilkTruck.glb",
    "Fox/glTF-Binary/Fox.glb",
    "InterpolationTest/glTF-Binary/InterpolationTest.glb",
    "RiggedFigure/glTF-Binary/RiggedFigure.glb",
    "RiggedSimple/glTF-Binary/RiggedSimple.glb",
    "SimpleMorph/glTF/SimpleMorph.gltf",
    "SimpleSkin/glTF/SimpleSkin.gltf",
];

/// `../shared/gltf/samples`, or `None` (with a printed reason) when it is absent.
///
/// # Panics
/// When it is absent and `CI` is set: CI must run these tests, not skip them.
pub fn samples_dir() -> Option<PathBuf> {
    shared_gltf_dir("samples")
}

/// `../shared/gltf/features` (single-feature models such as `BoxTextured`), or `None`
/// (with a printed reason) when it is absent.
///
/// # Panics
/// When it is absent and `CI` is set: CI must run these tests, not skip them.
pub fn features_dir() -> Option<PathBuf> {
    shared_gltf_dir("features")
}

/// `../shared/gltf/invalid` (the glTF-Validator's malformed inputs), or `None` (with a
/// printed reason) when it is absent.
///
/// # Panics
/// When it is absent and `CI` is set.
pub fn invalid_dir() -> Option<PathBuf> {
    shared_gltf_dir("invalid")
}

/// The sample model at `rel` (one of [`SAMPLE_MODELS`]), or `None` (with a printed reason)
/// when it is absent.
///
/// # Panics
/// When it is absent and `CI` is set.
pub fn sample_file(rel: &str) -> Option<PathBuf> {
    let path = samples_dir()?.join(rel);
    present(path, Path::is_file)
}

/// Every model of [`SAMPLE_MODELS`], in that order, or `None` (with a printed reason) when
/// the corpus or any of its models is absent.
///
/// # Panics
/// When one is absent and `CI` is set.
pub fn sample_files() -> Option<Vec<PathBuf>> {
    SAMPLE_MODELS.iter().map(|rel| sample_file(rel)).collect()
}

/// `../shared/gltf/<corpus>`, or `None` (with a printed reason) when it is absent.
///
/// # Panics
/// When it is absent and `CI` is set.
fn shared_gltf_dir(corpus: &str) -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/gltf")
        .join(corpus);
    present(dir, Path::is_dir)
}

/// `path` when `exists` says it is there; otherwise `None` after printing why the test
/// skips, or a panic when `CI` is set (CI must run every test, not skip it).
fn present(path: PathBuf, exists: impl Fn(&Path) -> bool) -> Option<PathBuf> {
    if exists(&path) {
        return Some(path);
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "CI is set but {} is missing",
        path.display()
    );
    eprintln!("skipping: {} not found", path.display());
    None
}

/// Loads a glTF file, panicking with the path and the import error.
pub fn load(path: &Path) -> Rig {
    rigblend::import::load(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A scratch directory `<target>/tmp/<name>`, emptied first, for files a test writes.
pub fn scratch_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    if dir.exists() {
        std::fs::remove_dir_all(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    }
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    dir
}

/// The index of the clip called `name`, panicking with the rig's clip names otherwise.
pub fn clip(rig: &Rig, name: &str) -> usize {
    rig.find_clip(name).unwrap_or_else(|| {
        let names: Vec<_> = rig.clips.iter().map(|c| c.name.clone()).collect();
        panic!("no clip {name:?}; clips are {names:?}")
    })
}

/// The latest key time of the clips in play (0 for none).
pub fn clips_end(rig: &Rig, clips: &[ClipWeight]) -> f32 {
    clips
        .iter()
        .map(|c| rig.clips[c.clip].end)
        .fold(0.0, f32::max)
}

/// The clips `rigblend render` plays without `--clip`: the first clip, or none.
pub fn default_clips(rig: &Rig) -> Vec<ClipWeight> {
    if rig.clips.is_empty() {
        Vec::new()
    } else {
        vec![ClipWeight {
            clip: 0,
            weight: 1.0,
        }]
    }
}

/// The fixed camera `rigblend render` places for a single frame at `time` without
/// `--camera`: `framing` fitted to the posed bounds (`FramePipeline::clip_bounds` on the
/// CPU) over `clip_framing_times` (the clips in play at 33 evenly spaced times, and
/// `time`), under every method of `methods`, for a `width × height` frame.
///
/// # Panics
/// On any library error, naming the step.
pub fn framed_camera(
    rig: &Rig,
    clips: &[ClipWeight],
    time: f32,
    methods: &[SkinningMethod],
    framing: &Framing,
    (width, height): (u32, u32),
) -> CameraSource {
    let framing_times = clip_framing_times(rig, clips, time);
    let bounds = FramePipeline::cpu(rig)
        .clip_bounds(&PoseRequest::new(clips, time), &framing_times, methods)
        .unwrap_or_else(|e| panic!("framing: {e}"));
    CameraSource::framed(&bounds, framing, width, height)
        .unwrap_or_else(|e| panic!("framing {bounds:?}: {e}"))
}

/// Renders one frame of `rig` on the CPU: `clips` at `time` (default play, interpolation
/// and blend modes), skinned with `method`, `size` pixels at `ssaa`, on the default
/// background.
///
/// The camera is `Camera::frame` with the default [`Framing`], fitted to the posed bounds
/// over the whole clip (33 evenly spaced times and `time` itself) under both DQS and LBS,
/// so frames of one clip and the two skinning methods share one camera and compare
/// directly.
///
/// # Panics
/// On any library error, naming the step.
pub fn render_rig(
    rig: &Rig,
    clips: &[ClipWeight],
    time: f32,
    method: SkinningMethod,
    size: (u32, u32),
    ssaa: u32,
) -> RenderOutput {
    let (width, height) = size;
    let camera = framed_camera(
        rig,
        clips,
        time,
        &[SkinningMethod::Dqs, SkinningMethod::Lbs],
        &Framing::default(),
        size,
    );
    let mut pipeline = FramePipeline::cpu(rig);
    let request = PoseRequest::new(clips, time);
    let settings = FrameSettings {
        width,
        height,
        ssaa,
        background: Background::default(),
        ..FrameSettings::default()
    };
    let mut out = RenderOutput::default();
    pipeline
        .render(&request, method, &camera, &settings, &mut out)
        .unwrap_or_else(|e| panic!("rendering t = {time} ({method:?}): {e}"));
    out
}

/// Fraction of samples of the visibility buffer that some triangle covers.
pub fn coverage(out: &RenderOutput) -> f64 {
    let covered = out.visibility.iter().filter(|&&k| k != u64::MAX).count();
    covered as f64 / out.visibility.len().max(1) as f64
}

/// The sRGB bytes an uncovered pixel of the default opaque background gets, derived from
/// the resolve rule of the render spec (`L = round(c · 65535)`, `SRGB_ENCODE[L >> 4]`) with
/// the library's encode table.
pub fn default_background_rgba() -> [u8; 4] {
    let Background::Opaque(colour) = Background::default() else {
        panic!("the default background is expected to be opaque");
    };
    let table = raster::srgb::encode_table();
    let encode = |c: f32| {
        let level = (c.clamp(0.0, 1.0) * 65535.0 + 0.5).floor() as usize;
        table[level >> 4]
    };
    [encode(colour.x), encode(colour.y), encode(colour.z), 255]
}

/// Runs `rigblend render ARGS` as a subprocess in `dir`.
#[cfg(feature = "cli")]
pub fn run_render(dir: &Path, args: &[&str]) -> Output {
    run_cli(dir, &[&["render"], args].concat())
}

/// Runs `rigblend ARGS` (any subcommand) as a subprocess in `dir`.
#[cfg(feature = "cli")]
pub fn run_cli(dir: &Path, args: &[&str]) -> Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_rigblend"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("spawning rigblend")
}

/// Fails with the status and stderr unless the subprocess succeeded.
pub fn assert_success(out: &Output, what: &str) {
    assert!(
        out.status.success(),
        "{what}: status {:?}, stderr: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
}

/// Decodes a PNG file's first image: width, height, its colour type and bit depth, and
/// the bytes.
pub fn read_png(path: &Path) -> (u32, u32, (png::ColorType, png::BitDepth), Vec<u8>) {
    let file = File::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut reader = png::Decoder::new(file)
        .read_info()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut buf = vec![0; reader.output_buffer_size()];
    let frame = reader
        .next_frame(&mut buf)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    buf.truncate(frame.buffer_size());
    (
        frame.width,
        frame.height,
        (frame.color_type, frame.bit_depth),
        buf,
    )
}

/// The GPU device, or `None` after printing `skipping {what}: {why}` when no adapter is
/// usable and `RIGBLEND_REQUIRE_GPU` is not set.
///
/// # Panics
/// When `RIGBLEND_REQUIRE_GPU=1` and no device can be opened: CI must run the GPU half.
#[cfg(feature = "gpu")]
pub fn gpu_context(what: &str) -> Option<rigblend::gpu::GpuContext> {
    match rigblend::gpu::GpuContext::new_blocking() {
        Ok(ctx) => Some(ctx),
        Err(e) if !rigblend::gpu::gpu_required() => {
            eprintln!("skipping {what}: {e}");
            None
        }
        Err(e) => panic!("RIGBLEND_REQUIRE_GPU=1 but no usable GPU: {e}"),
    }
}

/// How many pixels (RGBA8 quadruples) and how many visibility keys differ between two
/// frames of the same size.
///
/// # Panics
/// When the frames' sizes differ.
pub fn differences(a: &RenderOutput, b: &RenderOutput) -> (usize, usize) {
    assert_eq!((a.width, a.height), (b.width, b.height), "frame sizes");
    assert_eq!(a.rgba8.len(), b.rgba8.len(), "image sizes");
    assert_eq!(a.visibility.len(), b.visibility.len(), "visibility sizes");
    let pixels = a
        .rgba8
        .chunks_exact(4)
        .zip(b.rgba8.chunks_exact(4))
        .filter(|(p, q)| p != q)
        .count();
    let keys = a
        .visibility
        .iter()
        .zip(&b.visibility)
        .filter(|(p, q)| p != q)
        .count();
    (pixels, keys)
}
