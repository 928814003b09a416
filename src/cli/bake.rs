//! `rigblend bake`: evaluate a request (clips and weights, modes, IK) at a fixed rate and
//! write a copy of the input with the result as a new animation.
//!
//! ```text
//! rigblend bake FILE [--clip NAME_OR_INDEX[:WEIGHT]]... [--blend ..] [--interp ..] [--play ..]
//!                    [--ik-two-bone ..]... [--aim ..]... [--root-motion NODE ..]
//!                    [--fps N] [--frames A..B] [--name NAME] [--replace]
//!                    [--tolerance M[,RAD]] [--no-reduce] -o OUT.glb|OUT.gltf
//! ```
//!
//! Frame k is baked at t = k / fps; the default frames run from 0 to the end of the
//! latest clip in play (`0..=round(end · fps)`). Every other object of the input is carried
//! over; `--replace` removes the animations the baked clips came from and puts the baked
//! one in the first one's place. A `.gltf` output gets its binary data in `OUT.bin`; the
//! external files the input refers to are copied next to the output when it is written to
//! another directory. Keys are reduced unless `--no-reduce`: a key goes when every node's
//! world position stays within M metres (default 1e-4) and its orientation within RAD
//! radians (default: M) of the live pose at every baked frame; morph weights within RAD.
//! One summary line goes to stderr: keys before and after, and the worst errors.

use std::path::{Component, Path, PathBuf};
use std::process::ExitCode;

use anyhow::{bail, Context};

use rigblend::anim::{Evaluator, PoseRequest};
use rigblend::bake::{bake_clip, write_baked, BakeTarget, Tolerance};

use super::args::{parse_frames, AnimArgs};

/// Arguments of `rigblend bake`.
#[derive(clap::Args)]
pub struct BakeArgs {
    /// The .glb or .gltf file.
    pub file: PathBuf,
    #[command(flatten)]
    pub anim: AnimArgs,
    /// Frames per second of the baked keys.
    #[arg(long, default_value_t = 30)]
    pub fps: u32,
    /// Frames to bake, `A..B` (B excluded) or `A..=B`; frame k is at t = k / fps.
    #[arg(long, value_parser = parse_frames)]
    pub frames: Option<(u32, u32)>,
    /// Name of the new animation (default: the baked clips' names joined by `+`).
    #[arg(long)]
    pub name: Option<String>,
    /// Remove the animations the baked clips came from; the new one takes the first's place.
    #[arg(long)]
    pub replace: bool,
    /// Reduction tolerance: metres for world positions, and radians for world orientations
    /// and morph weights (the metres value when omitted).
    #[arg(long, value_name = "M[,RAD]", value_parser = parse_tolerance)]
    pub tolerance: Option<Tolerance>,
    /// Keep one key per frame.
    #[arg(long, conflicts_with = "tolerance")]
    pub no_reduce: bool,
    /// Output file: `.glb`, or `.gltf` (with its binary data in a `.bin` beside it).
    #[arg(short = 'o', long)]
    pub output: PathBuf,
}

fn parse_tolerance(s: &str) -> Result<Tolerance, String> {
    let number = |t: &str| {
        t.trim()
            .parse::<f32>()
            .ok()
            .filter(|v| v.is_finite() && *v >= 0.0)
            .ok_or_else(|| format!("tolerance {t:?} is not a number >= 0"))
    };
    let (m, rad) = match s.split_once(',') {
        Some((m, r)) => (number(m)?, number(r)?),
        None => {
            let m = number(s)?;
            (m, m)
        }
    };
    Ok(Tolerance {
        position: m,
        rotation: rad,
        weight: rad,
    })
}

/// Writes one output file. Kept in one place so every file `bake` writes goes through it.
/// Writes through the atomic writer: on any failure the previous file stays as it was.
fn write_file(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    rigblend::output::write_file(path, bytes, &rigblend::output::OutputOptions::default())?;
    Ok(())
}

/// `%XX` escapes of a relative URI decoded into a relative path; `None` for anything that
/// is not a plain relative path below its directory (a scheme, an absolute path, `..`).
fn uri_path(uri: &str) -> Option<PathBuf> {
    if uri.contains(':') || uri.starts_with('/') || uri.starts_with('\\') {
        return None;
    }
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            let hex = std::str::from_utf8(&bytes[i + 1..i + 3]).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    let path = PathBuf::from(String::from_utf8(out).ok()?);
    path.components()
        .all(|c| matches!(c, Component::Normal(_) | Component::CurDir))
        .then_some(path)
}

/// Runs the subcommand.
pub fn run(args: BakeArgs) -> anyhow::Result<ExitCode> {
    if args.fps == 0 || args.fps > 1000 {
        bail!("--fps must be from 1 to 1000, got {}", args.fps);
    }
    let ext = args
        .output
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let out_dir = match args.output.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if !out_dir.is_dir() {
        bail!(
            "cannot write {}: {} is not a directory",
            args.output.display(),
            out_dir.display()
        );
    }
    let target = match ext.as_deref() {
        Some("glb") => BakeTarget::Glb,
        Some("gltf") => {
            let stem = args
                .output
                .file_stem()
                .and_then(|s| s.to_str())
                .context("the output file name is not UTF-8")?;
            BakeTarget::Gltf {
                bin_uri: format!("{stem}.bin"),
            }
        }
        _ => bail!(
            "output {}: expected a .glb or .gltf file",
            args.output.display()
        ),
    };

    let source = std::fs::read(&args.file)
        .with_context(|| format!("cannot read {}", args.file.display()))?;
    let rig = rigblend::import::load(&args.file)
        .with_context(|| format!("cannot load {}", args.file.display()))?;
    let clips = args.anim.clip_weights(&rig)?;
    let ik = args.anim.ik_solves(&rig)?;
    let layer_set = args.anim.clip_layers(&rig)?;
    let layers = layer_set.layers();
    let request = PoseRequest {
        root_motion: args.anim.root_motion_node(&rig)?,
        ..args.anim.request(&clips, &ik, &layers, 0.0)
    };
    let mut in_play: Vec<usize> = Vec::new();
    for clip in clips
        .iter()
        .filter(|c| c.weight > 0.0)
        .map(|c| c.clip)
        .chain(layers.iter().filter(|l| l.weight > 0.0).map(|l| l.clip))
    {
        if !in_play.contains(&clip) {
            in_play.push(clip);
        }
    }
    let (a, b) = match args.frames {
        Some(f) => f,
        None => {
            let end = in_play
                .iter()
                .map(|&c| rig.clips[c].end)
                .fold(0.0f32, f32::max);
            let last = (f64::from(end) * f64::from(args.fps)).round();
            if last >= 100_000.0 {
                bail!(
                    "the clips last {end} s: over 100000 frames at {} fps; pass --frames",
                    args.fps
                );
            }
            (0, last as u32 + 1)
        }
    };
    let times: Vec<f32> = (a..b).map(|k| k as f32 / args.fps as f32).collect();

    args.anim.write_root_motion(&rig, &request, &times)?;
    let mut evaluator = Evaluator::new(&rig);
    let mut baked = bake_clip(&rig, &mut evaluator, &request, &times)
        .with_context(|| format!("cannot bake {}", args.file.display()))?;
    let keys_before = baked.key_count();
    let report = (!args.no_reduce).then(|| baked.reduce(&rig, args.tolerance.unwrap_or_default()));

    let name = args.name.clone().unwrap_or_else(|| {
        let names: Vec<String> = in_play
            .iter()
            .map(|&c| rig.clips[c].name.clone().unwrap_or_else(|| c.to_string()))
            .collect();
        if names.is_empty() {
            "rest".to_owned()
        } else {
            names.join("+")
        }
    });
    let replace = if args.replace {
        in_play.clone()
    } else {
        Vec::new()
    };
    let file = write_baked(&source, &rig, &baked, &name, &replace, &target)
        .with_context(|| format!("cannot bake {}", args.file.display()))?;

    write_file(&args.output, &file.document)?;
    if let (Some(bin), BakeTarget::Gltf { bin_uri }) = (&file.bin, &target) {
        write_file(&out_dir.join(bin_uri), bin)?;
    }
    copy_external(&args.file, &out_dir, &file.external_uris)?;

    let reduced = match report {
        Some(r) => format!(
            "{} keys, {} after reduction (worst world error {:.3e} m, {:.3e} rad, weights {:.3e})",
            r.keys_before, r.keys_after, r.worst_position, r.worst_rotation, r.worst_weight
        ),
        None => format!("{keys_before} keys (not reduced)"),
    };
    eprintln!(
        "rigblend: baked {} frames at {} fps into animation {name:?}: {} tracks, {reduced}; wrote {}",
        times.len(),
        args.fps,
        baked.tracks.len(),
        args.output.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Copies the input's external files next to the output when it goes to another directory.
fn copy_external(input: &Path, out_dir: &Path, uris: &[String]) -> anyhow::Result<()> {
    let in_dir = match input.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let same = |a: &Path, b: &Path| match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if uris.is_empty() || same(&in_dir, out_dir) {
        return Ok(());
    }
    for uri in uris {
        let Some(rel) = uri_path(uri) else {
            bail!("external file {uri:?} is not a plain relative path; write the output next to the input");
        };
        let bytes = std::fs::read(in_dir.join(&rel))
            .with_context(|| format!("cannot read external file {uri:?}"))?;
        let dest = out_dir.join(&rel);
        if let Some(parent) = dest.parent() {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("cannot create {}", parent.display()))?;
        }
        write_file(&dest, &bytes)?;
    }
    Ok(())
}
