//! Arguments shared by the subcommands that evaluate a rig (`pose`, `render`).

use anyhow::{bail, Context};

use std::path::Path;

use rigblend::anim::{BlendMode, ClipWeight, InterpMode, PlayMode, PoseRequest};
use rigblend::import::{ImportWarning, LoadLimits, LoadOptions};
use rigblend::scene::Rig;
use rigblend::skin::SkinningMethod;

/// How to evaluate the rig's clips: which clips with which weights, and the modes.
#[derive(clap::Args, Clone, Debug)]
pub struct AnimArgs {
    /// A clip to play, by name or index, with an optional weight: `Walk`, `2`, `Run:0.5`.
    /// Repeat to blend several clips. Default: the first clip.
    #[arg(long = "clip", value_name = "NAME_OR_INDEX[:WEIGHT]")]
    pub clips: Vec<String>,
    /// How the rigid parts of several clips are blended.
    #[arg(long, value_enum, default_value_t = BlendArg::Sclerp)]
    pub blend: BlendArg,
    /// How keyframes are interpolated.
    #[arg(long, value_enum, default_value_t = InterpArg::Spec)]
    pub interp: InterpArg,
    /// How the time maps into each clip.
    #[arg(long, value_enum, default_value_t = PlayArg::Clamp)]
    pub play: PlayArg,
    /// Accept clip weights that are all zero (a warning, and the rest pose) instead of
    /// failing.
    #[arg(long)]
    pub lenient: bool,
}

impl AnimArgs {
    /// The clip weights the arguments name, resolved against `rig`: the first clip when no
    /// `--clip` is given, none for a file without clips (rest pose).
    pub fn clip_weights(&self, rig: &Rig) -> anyhow::Result<Vec<ClipWeight>> {
        if self.clips.is_empty() {
            return Ok(if rig.clips.is_empty() {
                Vec::new()
            } else {
                vec![ClipWeight {
                    clip: 0,
                    weight: 1.0,
                }]
            });
        }
        let weights = self
            .clips
            .iter()
            .map(|a| parse_clip(rig, a))
            .collect::<anyhow::Result<Vec<_>>>()?;
        if weights.iter().all(|w| w.weight == 0.0) {
            if !self.lenient {
                bail!(
                    "every --clip weight is 0, which would show the rest pose: give one a \
                     positive weight (or pass --lenient)"
                );
            }
            eprintln!("warning: every --clip weight is 0: showing the rest pose");
        }
        Ok(weights)
    }

    /// A pose request at `time` with these modes.
    pub fn request<'a>(&self, clips: &'a [ClipWeight], time: f32) -> PoseRequest<'a> {
        PoseRequest {
            clips,
            time,
            play: self.play.into(),
            interp: self.interp.into(),
            blend: self.blend.into(),
        }
    }
}

/// `--blend` values.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum BlendArg {
    /// Screw-linear (exact weighted screw average).
    Sclerp,
    /// Dual-quaternion linear blending.
    Dlb,
}

impl From<BlendArg> for BlendMode {
    fn from(a: BlendArg) -> Self {
        match a {
            BlendArg::Sclerp => BlendMode::Sclerp,
            BlendArg::Dlb => BlendMode::Dlb,
        }
    }
}

/// `--interp` values.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum InterpArg {
    /// As the glTF specification says.
    Spec,
    /// ScLERP of each node's rigid local transform between keyframes.
    Screw,
}

impl From<InterpArg> for InterpMode {
    fn from(a: InterpArg) -> Self {
        match a {
            InterpArg::Spec => InterpMode::Spec,
            InterpArg::Screw => InterpMode::Screw,
        }
    }
}

/// `--play` values.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum PlayArg {
    /// Hold the ends.
    Clamp,
    /// Wrap around.
    Loop,
    /// Forward, then backward.
    Pingpong,
}

impl From<PlayArg> for PlayMode {
    fn from(a: PlayArg) -> Self {
        match a {
            PlayArg::Clamp => PlayMode::Clamp,
            PlayArg::Loop => PlayMode::Loop,
            PlayArg::Pingpong => PlayMode::PingPong,
        }
    }
}

/// `--skinning` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum SkinningArg {
    /// Dual-quaternion skinning (two-phase for scale).
    Dqs,
    /// Linear blend skinning.
    Lbs,
}

impl From<SkinningArg> for SkinningMethod {
    fn from(a: SkinningArg) -> Self {
        match a {
            SkinningArg::Dqs => SkinningMethod::Dqs,
            SkinningArg::Lbs => SkinningMethod::Lbs,
        }
    }
}

/// Resolves one `--clip` argument against the rig: a whole-argument name or index first
/// (so a clip named `a:b` works), else `NAME_OR_INDEX:WEIGHT`.
pub fn parse_clip(rig: &Rig, arg: &str) -> anyhow::Result<ClipWeight> {
    if let Some(clip) = rig.find_clip(arg) {
        return Ok(ClipWeight { clip, weight: 1.0 });
    }
    let Some((key, weight_text)) = arg.rsplit_once(':') else {
        bail!("unknown clip {arg:?} ({})", clip_list(rig));
    };
    let Some(clip) = rig.find_clip(key) else {
        bail!("unknown clip {key:?} ({})", clip_list(rig));
    };
    let weight: f32 = weight_text
        .parse()
        .ok()
        .filter(|w: &f32| w.is_finite() && *w >= 0.0)
        .with_context(|| {
            format!("bad weight {weight_text:?} for clip {key:?}: expected a number >= 0")
        })?;
    Ok(ClipWeight { clip, weight })
}

/// `clips are 0: "Survey", 1: "Walk"`, for error messages.
pub fn clip_list(rig: &Rig) -> String {
    if rig.clips.is_empty() {
        return "the file has no clips".to_owned();
    }
    let names: Vec<String> = rig
        .clips
        .iter()
        .enumerate()
        .map(|(i, c)| match &c.name {
            Some(n) => format!("{i}: {n:?}"),
            None => i.to_string(),
        })
        .collect();
    format!("clips are {}", names.join(", "))
}

/// A finite time in seconds, or an error naming the flag.
pub fn check_time(flag: &str, t: f32) -> anyhow::Result<f32> {
    if !t.is_finite() {
        bail!("{flag} must be a finite number of seconds, got {t}");
    }
    Ok(t)
}

/// How a model file is loaded: file access and the budgets of
/// [`rigblend::import::LoadLimits`] (each flag raises one; the defaults are documented
/// there).
#[derive(clap::Args, Clone, Debug, Default)]
pub struct LoadArgs {
    /// Let buffer and image URIs reach files outside the model's folder (`..`, absolute
    /// paths, symbolic links leading out).
    #[arg(long)]
    pub allow_outside_paths: bool,
    /// Most pixels of one decoded image (default 67108864 = 8192²).
    #[arg(long, value_name = "N", value_parser = parse_limit)]
    pub max_image_pixels: Option<u64>,
    /// Most pixels of all decoded images together (default 134217728).
    #[arg(long, value_name = "N", value_parser = parse_limit)]
    pub max_total_image_pixels: Option<u64>,
    /// Most vertices after instancing (default 8388608).
    #[arg(long, value_name = "N", value_parser = parse_limit)]
    pub max_vertices: Option<u64>,
    /// Most triangles after instancing (default 2097152).
    #[arg(long, value_name = "N", value_parser = parse_limit)]
    pub max_triangles: Option<u64>,
    /// Most nodes (default 131072).
    #[arg(long, value_name = "N", value_parser = parse_limit)]
    pub max_nodes: Option<u64>,
    /// Most animation keyframes in total (default 16777216).
    #[arg(long, value_name = "N", value_parser = parse_limit)]
    pub max_keys: Option<u64>,
    /// Most morph targets of one primitive (default 256).
    #[arg(long, value_name = "N", value_parser = parse_limit)]
    pub max_morph_targets: Option<u64>,
}

impl LoadArgs {
    /// The library options these flags ask for.
    pub fn options(&self) -> LoadOptions {
        let d = LoadLimits::default();
        LoadOptions {
            limits: LoadLimits {
                max_image_pixels: self.max_image_pixels.unwrap_or(d.max_image_pixels),
                max_total_image_pixels: self
                    .max_total_image_pixels
                    .unwrap_or(d.max_total_image_pixels),
                max_instanced_vertices: self.max_vertices.unwrap_or(d.max_instanced_vertices),
                max_instanced_triangles: self.max_triangles.unwrap_or(d.max_instanced_triangles),
                max_nodes: self.max_nodes.unwrap_or(d.max_nodes),
                max_keys: self.max_keys.unwrap_or(d.max_keys),
                max_morph_targets: self.max_morph_targets.unwrap_or(d.max_morph_targets),
            },
            allow_outside_paths: self.allow_outside_paths,
        }
    }

    /// Loads `path` under these options; errors say `"{doing} {path}"` first.
    pub fn load(&self, path: &Path, doing: &str) -> anyhow::Result<(Rig, Vec<ImportWarning>)> {
        rigblend::import::load_with_options(path, &self.options())
            .with_context(|| format!("{doing} {}", path.display()))
    }
}

/// A budget given on the command line: a whole number ≥ 1.
pub fn parse_limit(s: &str) -> Result<u64, String> {
    s.trim()
        .parse::<u64>()
        .ok()
        .filter(|&v| v >= 1)
        .ok_or_else(|| format!("expected a whole number of at least 1, got {s:?}"))
}

/// A whole number in `range`, for flags whose value may be typed negative (`--fps -24`
/// must say what range is allowed, not that `-2` is an unknown flag).
pub fn parse_in_range(s: &str, range: std::ops::RangeInclusive<u32>) -> Result<u32, String> {
    s.trim()
        .parse::<i64>()
        .ok()
        .filter(|v| (i64::from(*range.start())..=i64::from(*range.end())).contains(v))
        .map(|v| v as u32)
        .ok_or_else(|| {
            format!(
                "must be a whole number from {} to {}, got {s:?}",
                range.start(),
                range.end()
            )
        })
}
