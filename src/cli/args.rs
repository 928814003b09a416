//! Arguments shared by the subcommands that evaluate a rig (`pose`, `render`).

use anyhow::{bail, Context};

use rigblend::anim::{BlendMode, ClipWeight, InterpMode, PlayMode, PoseRequest};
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
        self.clips.iter().map(|a| parse_clip(rig, a)).collect()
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
