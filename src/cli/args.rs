//! Arguments shared by the subcommands that evaluate a rig (`pose`, `render`, `bake`).

use anyhow::{bail, Context};

use std::path::Path;

use glam::Vec3;

use rigblend::anim::{
    root_trajectory, AdditiveReference, AimIk, BlendMode, ClipLayer, ClipWeight, IkSolve,
    InterpMode, PlanarMotion, PlayMode, PoseRequest, TwoBoneIk,
};
use rigblend::import::{ImportWarning, LoadLimits, LoadOptions};
use rigblend::names::Named;
use rigblend::scene::Rig;

/// How to evaluate the rig's clips: which clips with which weights, and the modes.
#[derive(clap::Args, Clone, Debug)]
pub struct AnimArgs {
    /// A clip to play, by name or index, with an optional weight: `Walk`, `2`, `Run:0.5`,
    /// and an optional mask `@mask=JOINT` (the clip then weighs only in that joint's
    /// subtree: `Wave@mask=UpperArm_R`). Repeat to blend several clips. Default: the first
    /// clip.
    #[arg(long = "clip", value_name = "NAME_OR_INDEX[:WEIGHT][@mask=JOINT]")]
    pub clips: Vec<String>,
    /// An additive layer: `pose · (reference⁻¹ · clip)^WEIGHT` per node after the blend,
    /// the reference being another clip's start (`@ref=CLIP`), the rest pose (`@ref=rest`)
    /// or, by default, the layer clip's own start. Repeatable; applied in order.
    #[arg(
        long = "additive",
        value_name = "NAME_OR_INDEX[:WEIGHT][@ref=CLIP|@ref=rest]"
    )]
    pub additive: Vec<String>,
    /// How the rigid parts of several clips are blended.
    #[arg(long, value_parser = named::<BlendMode>(), default_value_t = BlendMode::Sclerp)]
    pub blend: BlendMode,
    /// How keyframes are interpolated.
    #[arg(long, value_parser = named::<InterpMode>(), default_value_t = InterpMode::Spec)]
    pub interp: InterpMode,
    /// How the time maps into each clip.
    #[arg(long, value_parser = named::<PlayMode>(), default_value_t = PlayMode::Clamp)]
    pub play: PlayMode,
    /// Accept clip weights that are all zero (a warning, and the rest pose) instead of
    /// failing.
    #[arg(long)]
    pub lenient: bool,
    /// Two-bone IK after blending: joints by name or glTF node index, a world-space target
    /// and an optional pole direction the middle joint bends toward. Repeatable; applied
    /// in order, before `--aim`.
    #[arg(
        long = "ik-two-bone",
        value_name = "START,MID,END:X,Y,Z[:PX,PY,PZ]",
        allow_hyphen_values = true
    )]
    pub ik_two_bone: Vec<String>,
    /// Aim IK after blending: turns a joint so its forward axis (default +Y, the glTF bone
    /// direction most exporters use) points at a world-space target. Repeatable.
    #[arg(
        long = "aim",
        value_name = "JOINT:X,Y,Z[:FX,FY,FZ]",
        allow_hyphen_values = true
    )]
    pub aim: Vec<String>,
    /// Root motion of this node (name or glTF index): its world-horizontal translation and yaw
    /// are taken out of playback (in place).
    #[arg(long = "root-motion", value_name = "NODE")]
    pub root_motion: Option<String>,
    /// `in-place` only plays in place; `extract` also writes the trajectory (accumulated
    /// over loops, with per-frame deltas) as JSON to `--root-motion-out`.
    #[arg(long, value_enum, default_value_t = RootMotionArg::InPlace, requires = "root_motion")]
    pub root_motion_mode: RootMotionArg,
    /// Where `--root-motion-mode extract` writes the trajectory JSON.
    #[arg(long, value_name = "FILE.json", requires = "root_motion")]
    pub root_motion_out: Option<std::path::PathBuf>,
}

/// `--root-motion-mode` values.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum RootMotionArg {
    /// Take the motion out of playback.
    InPlace,
    /// Take it out and write it as JSON.
    Extract,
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
            .filter(|a| split_mask(a).1.is_none())
            .map(|a| parse_clip(rig, a))
            .collect::<anyhow::Result<Vec<_>>>()?;
        let layered = self.clips.iter().any(|a| split_mask(a).1.is_some());
        if !layered && weights.iter().all(|w| w.weight == 0.0) {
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

    /// The masked `--clip` layers and the `--additive` layers, resolved against `rig`.
    pub fn clip_layers(&self, rig: &Rig) -> anyhow::Result<LayerSet> {
        let mut set = LayerSet::default();
        for arg in &self.clips {
            let (clip_arg, Some(joint)) = split_mask(arg) else {
                continue;
            };
            let cw = parse_clip(rig, clip_arg).with_context(|| format!("--clip {arg:?}"))?;
            let node = find_node(rig, joint).with_context(|| format!("--clip {arg:?} mask"))?;
            set.masks.push(subtree_mask(rig, node));
            set.entries
                .push((cw.clip, cw.weight, Some(set.masks.len() - 1), None));
        }
        for arg in &self.additive {
            let (clip_arg, reference) = match arg.rsplit_once("@ref=") {
                Some((c, r)) => (c, Some(r)),
                None => (arg.as_str(), None),
            };
            let cw = parse_clip(rig, clip_arg).with_context(|| format!("--additive {arg:?}"))?;
            let reference = match reference {
                None => AdditiveReference::ClipStart(cw.clip),
                Some("rest") => AdditiveReference::Rest,
                Some(r) => AdditiveReference::ClipStart(rig.find_clip(r).with_context(|| {
                    format!(
                        "--additive {arg:?}: unknown reference clip {r:?} ({})",
                        clip_list(rig)
                    )
                })?),
            };
            set.entries
                .push((cw.clip, cw.weight, None, Some(reference)));
        }
        Ok(set)
    }

    /// The IK solves the arguments name, resolved against `rig`: every `--ik-two-bone`,
    /// then every `--aim`.
    pub fn ik_solves(&self, rig: &Rig) -> anyhow::Result<Vec<IkSolve>> {
        let mut out = Vec::new();
        for arg in &self.ik_two_bone {
            out.push(parse_two_bone(rig, arg).with_context(|| format!("--ik-two-bone {arg:?}"))?);
        }
        for arg in &self.aim {
            out.push(parse_aim(rig, arg).with_context(|| format!("--aim {arg:?}"))?);
        }
        Ok(out)
    }

    /// The root-motion node, resolved against `rig`; checks that `extract` has an output.
    pub fn root_motion_node(&self, rig: &Rig) -> anyhow::Result<Option<usize>> {
        let Some(key) = &self.root_motion else {
            return Ok(None);
        };
        if self.root_motion_mode == RootMotionArg::Extract && self.root_motion_out.is_none() {
            bail!("--root-motion-mode extract needs --root-motion-out FILE.json");
        }
        Ok(Some(find_node(rig, key).context("--root-motion")?))
    }

    /// With `--root-motion-mode extract`, writes the root trajectory of `request` at
    /// `times` to `--root-motion-out`: `{"node", "name", "frames": [{"time", "x", "z",
    /// "yaw", "delta": {"x", "z", "yaw"}}], "total": {"x", "z", "yaw"}}`, positions in
    /// metres in world space (the horizontal plane X–Z, glTF up +Y), yaw in radians about
    /// world +Y; `delta` is the motion since the previous frame in that frame's own
    /// heading, `total` from the first frame
    /// to the last.
    pub fn write_root_motion(
        &self,
        rig: &Rig,
        request: &PoseRequest,
        times: &[f32],
    ) -> anyhow::Result<()> {
        let (Some(node), RootMotionArg::Extract, Some(path)) = (
            request.root_motion,
            self.root_motion_mode,
            self.root_motion_out.as_ref(),
        ) else {
            return Ok(());
        };
        let mut evaluator = rigblend::anim::Evaluator::new(rig);
        let trajectory = root_trajectory(rig, &mut evaluator, request, node, times)?;
        let motion = |m: PlanarMotion| serde_json::json!({ "x": m.x, "z": m.z, "yaw": m.yaw });
        let frames: Vec<serde_json::Value> = times
            .iter()
            .zip(&trajectory)
            .enumerate()
            .map(|(k, (&time, &m))| {
                let delta = if k == 0 {
                    PlanarMotion::IDENTITY
                } else {
                    trajectory[k - 1].inverse().then(m)
                };
                serde_json::json!({
                    "time": time, "x": m.x, "z": m.z, "yaw": m.yaw, "delta": motion(delta)
                })
            })
            .collect();
        let total = match (trajectory.first(), trajectory.last()) {
            (Some(a), Some(b)) => a.inverse().then(*b),
            _ => PlanarMotion::IDENTITY,
        };
        let doc = serde_json::json!({
            "node": rig.nodes[node].gltf_index,
            "name": rig.nodes[node].name,
            "frames": frames,
            "total": motion(total),
        });
        let mut text = serde_json::to_vec_pretty(&doc)?;
        text.push(b'\n');
        rigblend::output::write_file(path, &text, &rigblend::output::OutputOptions::default())
            .map_err(anyhow::Error::from)
    }

    /// A pose request at `time` with these modes, IK solves and clip layers.
    pub fn request<'a>(
        &self,
        clips: &'a [ClipWeight],
        ik: &'a [IkSolve],
        layers: &'a [ClipLayer<'a>],
        time: f32,
    ) -> PoseRequest<'a> {
        PoseRequest {
            clips,
            time,
            play: self.play,
            interp: self.interp,
            blend: self.blend,
            ik,
            root_motion: None,
            layers,
        }
    }
}

/// The masked and additive layers of the arguments, owning their masks.
#[derive(Clone, Debug, Default)]
pub struct LayerSet {
    masks: Vec<Vec<f32>>,
    /// (clip, weight, mask index, additive reference).
    entries: Vec<(usize, f32, Option<usize>, Option<AdditiveReference>)>,
}

impl LayerSet {
    /// The layers, borrowing the masks.
    #[must_use]
    pub fn layers(&self) -> Vec<ClipLayer<'_>> {
        self.entries
            .iter()
            .map(|&(clip, weight, mask, additive)| ClipLayer {
                clip,
                weight,
                mask: mask.map(|m| self.masks[m].as_slice()),
                additive,
            })
            .collect()
    }
}

/// Splits `NAME[:W]@mask=JOINT` into the clip part and the joint.
fn split_mask(arg: &str) -> (&str, Option<&str>) {
    match arg.rsplit_once("@mask=") {
        Some((clip, joint)) => (clip, Some(joint)),
        None => (arg, None),
    }
}

/// 1 on `root` and every node below it, 0 elsewhere (nodes are parent before child).
pub fn subtree_mask(rig: &Rig, root: usize) -> Vec<f32> {
    let mut mask = vec![0.0f32; rig.nodes.len()];
    for (n, node) in rig.nodes.iter().enumerate() {
        if n == root || node.parent.is_some_and(|p| mask[p] > 0.0) {
            mask[n] = 1.0;
        }
    }
    mask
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
    /// Fail (exit status 2) when the file uses anything rigblend does not render or drops
    /// (every warning becomes an error).
    #[arg(long)]
    pub strict: bool,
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

    /// Loads `path` under these options; errors say `"{doing} {path}"` first. The
    /// warnings are returned deduplicated (same message once, first occurrence order).
    pub fn load(&self, path: &Path, doing: &str) -> anyhow::Result<(Rig, Vec<ImportWarning>)> {
        let (rig, warnings) = rigblend::import::load_with_options(path, &self.options())
            .with_context(|| format!("{doing} {}", path.display()))?;
        Ok((rig, dedup_warnings(warnings)))
    }

    /// [`LoadArgs::load`], then prints each warning on one stderr line (`warning: …`) and,
    /// with `--strict`, fails when there is any.
    pub fn load_reporting(&self, path: &Path, doing: &str) -> anyhow::Result<Rig> {
        let (rig, warnings) = self.load(path, doing)?;
        self.report(path, &warnings)?;
        Ok(rig)
    }

    /// Prints `warnings` to stderr, one line each; with `--strict`, any warning is an
    /// error naming how many there were.
    pub fn report(&self, path: &Path, warnings: &[impl std::fmt::Display]) -> anyhow::Result<()> {
        for w in warnings {
            eprintln!("warning: {w}");
        }
        self.check_strict(path, warnings.len())
    }

    /// With `--strict`, `count` warnings about `path` are an error.
    pub fn check_strict(&self, path: &Path, count: usize) -> anyhow::Result<()> {
        if self.strict && count > 0 {
            bail!(
                "{}: {count} warning{} and --strict (listed above)",
                path.display(),
                if count == 1 { "" } else { "s" }
            );
        }
        Ok(())
    }
}

/// Removes repeated warnings (by message), keeping the first of each in order.
pub fn dedup_warnings<W: std::fmt::Display>(warnings: Vec<W>) -> Vec<W> {
    let mut seen = std::collections::HashSet::new();
    warnings
        .into_iter()
        .filter(|w| seen.insert(w.to_string()))
        .collect()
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

/// Resolves a node by name, else by glTF node index, to its rig index.
pub fn find_node(rig: &Rig, key: &str) -> anyhow::Result<usize> {
    if let Some(n) = rig
        .nodes
        .iter()
        .position(|n| n.name.as_deref() == Some(key))
    {
        return Ok(n);
    }
    if let Ok(index) = key.parse::<usize>() {
        if let Some(n) = rig.nodes.iter().position(|n| n.gltf_index == index) {
            return Ok(n);
        }
    }
    bail!(
        "no node named {key:?} and no node with that glTF index ({} nodes)",
        rig.nodes.len()
    )
}

/// `x,y,z` as a finite vector.
fn parse_vec3(text: &str) -> Option<Vec3> {
    let parts: Vec<f32> = text
        .split(',')
        .map(|p| p.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .ok()?;
    match parts[..] {
        [x, y, z] if x.is_finite() && y.is_finite() && z.is_finite() => Some(Vec3::new(x, y, z)),
        _ => None,
    }
}

/// Splits `NODES:X,Y,Z[:A,B,C]` from the right, so node names may contain `:` (as
/// `mixamorig:Hips` does): the nodes, the first vector and the optional second.
fn split_vectors(arg: &str) -> anyhow::Result<(&str, Vec3, Option<Vec3>)> {
    let Some((head, last)) = arg.rsplit_once(':') else {
        bail!("expected NODES:X,Y,Z");
    };
    let last_vec =
        parse_vec3(last).with_context(|| format!("{last:?} is not three finite numbers x,y,z"))?;
    if let Some((nodes, middle)) = head.rsplit_once(':') {
        if let Some(first) = parse_vec3(middle) {
            return Ok((nodes, first, Some(last_vec)));
        }
    }
    Ok((head, last_vec, None))
}

/// `START,MID,END:X,Y,Z[:PX,PY,PZ]`.
fn parse_two_bone(rig: &Rig, arg: &str) -> anyhow::Result<IkSolve> {
    let (nodes, target, pole) = split_vectors(arg)?;
    let joints: Vec<&str> = nodes.split(',').collect();
    let [start, mid, end] = joints[..] else {
        bail!("expected three joints START,MID,END before the target, got {nodes:?}");
    };
    Ok(IkSolve::TwoBone(TwoBoneIk {
        pole,
        ..TwoBoneIk::new(
            find_node(rig, start)?,
            find_node(rig, mid)?,
            find_node(rig, end)?,
            target,
        )
    }))
}

/// `JOINT:X,Y,Z[:FX,FY,FZ]`.
fn parse_aim(rig: &Rig, arg: &str) -> anyhow::Result<IkSolve> {
    let (joint, target, forward) = split_vectors(arg)?;
    let forward = forward.unwrap_or(Vec3::Y);
    if forward.length_squared() <= 1e-12 {
        bail!("the forward axis must not be zero");
    }
    Ok(IkSolve::Aim(AimIk::new(
        find_node(rig, joint)?,
        target,
        forward,
    )))
}

/// `--frames A..B` (B excluded) or `A..=B` (B included): the half-open range `(A, end)`.
pub fn parse_frames(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("expected frames as A..B or A..=B with whole numbers, got {s:?}");
    let (a, b, inclusive) = if let Some((a, b)) = s.split_once("..=") {
        (a, b, true)
    } else if let Some((a, b)) = s.split_once("..") {
        (a, b, false)
    } else {
        return Err(bad());
    };
    let a: u32 = a.trim().parse().map_err(|_| bad())?;
    let b: u32 = b.trim().parse().map_err(|_| bad())?;
    let end = if inclusive {
        b.checked_add(1).ok_or_else(bad)?
    } else {
        b
    };
    if end <= a {
        return Err(format!("the frame range {s:?} is empty"));
    }
    if end - a > 100_000 {
        return Err(format!("the frame range {s:?} has more than 100000 frames"));
    }
    Ok((a, end))
}

/// `--shard K/N`: this process renders every N-th frame of the range, starting at the
/// range's K-th frame (K from 0 to N − 1), so N processes with K = 0..N cover it once.
pub fn parse_shard(s: &str) -> Result<(u32, u32), String> {
    let bad = || format!("expected a shard as K/N with whole numbers (0 <= K < N), got {s:?}");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let k: u32 = k.trim().parse().map_err(|_| bad())?;
    let n: u32 = n.trim().parse().map_err(|_| bad())?;
    if n == 0 {
        return Err(format!(
            "the shard {s:?} has N = 0: N counts the shards, from 1"
        ));
    }
    if k >= n {
        return Err(format!(
            "the shard {s:?} has K = {k} >= N = {n}: shards are numbered 0 to {}",
            n - 1
        ));
    }
    Ok((k, n))
}

/// The argument parser of a [`Named`] mode: its names as the possible values, with their
/// descriptions in `--help`, parsed by the library's own table.
pub fn named<T: Named>() -> impl clap::builder::TypedValueParser<Value = T> {
    use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
    PossibleValuesParser::new(
        T::TABLE
            .iter()
            .map(|(_, name, help)| PossibleValue::new(*name).help(*help)),
    )
    .try_map(|name| T::from_name(&name))
}

#[cfg(test)]
mod shard_tests {
    use super::parse_shard;

    #[test]
    fn shard_accepts_k_below_n() {
        assert_eq!(parse_shard("0/1"), Ok((0, 1)));
        assert_eq!(parse_shard("3/4"), Ok((3, 4)));
        assert_eq!(parse_shard(" 2 / 10 "), Ok((2, 10)));
    }

    #[test]
    fn shard_rejects_bad_values_with_the_reason() {
        let err = |s: &str| parse_shard(s).unwrap_err();
        assert!(err("4/4").contains("K = 4 >= N = 4"), "{}", err("4/4"));
        assert!(err("0/0").contains("N = 0"), "{}", err("0/0"));
        for bad in ["", "1", "1/", "/2", "-1/2", "1/-2", "a/b", "1/2/3", "1.5/2"] {
            assert!(
                err(bad).contains("expected a shard as K/N"),
                "{bad:?}: {}",
                err(bad)
            );
        }
    }
}
