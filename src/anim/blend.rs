//! Blending sampled poses: weighted layers (ScLERP/DIB or DLB), per-node masks, additive
//! layers and cross-fades.
//!
//! ```text
//!  layers ──▶ per node: normal layers, weights × mask, normalised
//!               ├─ total weight 0 ──▶ rest pose
//!               ├─ rigid part: 1 layer = copy, 2 = sclerp, more = dib (Sclerp) | dlb (Dlb)
//!               └─ scale, morph weights: weighted mean
//!            ──▶ additive layers in order: pose · (reference⁻¹ · clip)^w
//! ```

use glam::Vec3;

use crate::anim::{AnimError, LocalPose, Rig, Trs};
use crate::math::{dib, dlb, sclerp, DibSettings, DualQuat};

/// How the rigid parts (rotation + translation) of normal layers are averaged.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BlendMode {
    /// The exact weighted screw average ([`dib`]); for two layers exactly [`sclerp`].
    #[default]
    Sclerp,
    /// Dual-quaternion linear blending ([`dlb`]): one normalised weighted sum, faster and
    /// close to `Sclerp` for nearby poses.
    Dlb,
}

/// One input of a blend.
#[derive(Clone, Copy, Debug)]
pub struct Layer<'a> {
    /// The sampled pose.
    pub pose: &'a LocalPose,
    /// Layer weight, finite and `≥ 0`.
    pub weight: f32,
    /// Optional per-node factor (finite, `≥ 0`, one per node) multiplied into `weight`.
    pub mask: Option<&'a [f32]>,
    /// Additive layer: applied after the normal layers as `pose · delta^w` with
    /// `delta = reference⁻¹ · self.pose` per node.
    pub additive: bool,
    /// The reference pose of an additive layer (ignored for normal layers).
    pub reference: Option<&'a LocalPose>,
}

impl<'a> Layer<'a> {
    /// A normal, unmasked layer.
    #[must_use]
    pub fn new(pose: &'a LocalPose, weight: f32) -> Self {
        Self {
            pose,
            weight,
            mask: None,
            additive: false,
            reference: None,
        }
    }

    fn node_weight(&self, node: usize) -> f32 {
        self.mask.map_or(self.weight, |m| self.weight * m[node])
    }
}

/// A cross-fade from clip `from` to clip `to`: the weight of `to` ramps linearly from 0 at
/// `start` to 1 at `start + duration` (a step at `start` when `duration ≤ 0`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CrossFade {
    /// Clip faded out.
    pub from: usize,
    /// Clip faded in.
    pub to: usize,
    /// Time the fade begins, in seconds.
    pub start: f32,
    /// Length of the fade, in seconds.
    pub duration: f32,
}

impl CrossFade {
    /// The weights `(from, to)` at time `t`; they sum to 1.
    #[must_use]
    pub fn weights(&self, t: f32) -> (f32, f32) {
        let to = if self.duration <= 0.0 {
            if t >= self.start {
                1.0
            } else {
                0.0
            }
        } else {
            ((t - self.start) / self.duration).clamp(0.0, 1.0)
        };
        (1.0 - to, to)
    }

    /// The two clip weights at `t` as request entries.
    #[must_use]
    pub fn clip_weights(&self, t: f32) -> [crate::anim::ClipWeight; 2] {
        let (a, b) = self.weights(t);
        [
            crate::anim::ClipWeight {
                clip: self.from,
                weight: a,
            },
            crate::anim::ClipWeight {
                clip: self.to,
                weight: b,
            },
        ]
    }
}

/// Blends layers into a caller-owned pose. No allocation once `scratch` has grown to the
/// number of layers.
pub struct BlendJob<'a> {
    /// The rig.
    pub rig: &'a Rig,
    /// Layers, in order (additive layers apply in this order).
    pub layers: &'a [Layer<'a>],
    /// Rigid blend mode of normal layers.
    pub mode: BlendMode,
    /// Pose used where the normal layers' total weight at a node is 0.
    pub rest: &'a LocalPose,
    /// Output pose, sized for the rig.
    pub output: &'a mut LocalPose,
    /// Reusable scratch space for the per-node weighted inputs.
    pub scratch: &'a mut Vec<(DualQuat, f32)>,
}

impl BlendJob<'_> {
    /// Checks every rule: the rest, output, each layer pose and reference fit the rig;
    /// weights are finite and `≥ 0`; masks have one finite, `≥ 0` entry per node; additive
    /// layers have a reference.
    pub fn validate(&self) -> Result<(), AnimError> {
        validate_layers(self.rig, self.layers.iter().copied())?;
        self.rest.validate_for(self.rig, "blend rest pose")?;
        self.output.validate_for(self.rig, "blend output")
    }

    /// Validates, then blends.
    pub fn run(&mut self) -> Result<(), AnimError> {
        self.validate()?;
        blend_layers(
            self.layers.iter().copied(),
            self.mode,
            self.rest,
            self.output,
            self.scratch,
        );
        Ok(())
    }
}

pub(crate) fn validate_layers<'l>(
    rig: &Rig,
    layers: impl Iterator<Item = Layer<'l>>,
) -> Result<(), AnimError> {
    let n = rig.nodes.len();
    for (i, layer) in layers.enumerate() {
        if !layer.weight.is_finite() || layer.weight < 0.0 {
            return Err(AnimError::BadWeight {
                entry: i,
                weight: layer.weight,
            });
        }
        if let Some(mask) = layer.mask {
            if mask.len() != n || mask.iter().any(|m| !m.is_finite() || *m < 0.0) {
                return Err(AnimError::BadMask {
                    layer: i,
                    expected: n,
                    actual: mask.len(),
                });
            }
        }
        layer.pose.validate_for(rig, "layer pose")?;
        if layer.additive {
            match layer.reference {
                Some(r) => r.validate_for(rig, "additive reference pose")?,
                None => return Err(AnimError::MissingReference { layer: i }),
            }
        }
    }
    Ok(())
}

fn rigid(trs: &Trs) -> DualQuat {
    DualQuat::from_rotation_translation(trs.rotation, trs.translation)
}

/// The blend proper, on already validated inputs. Generic over the layer iterator so the
/// evaluator can feed it without collecting layers into a buffer.
pub(crate) fn blend_layers<'l, I>(
    layers: I,
    mode: BlendMode,
    rest: &LocalPose,
    output: &mut LocalPose,
    scratch: &mut Vec<(DualQuat, f32)>,
) where
    I: Iterator<Item = Layer<'l>> + Clone,
{
    for node in 0..output.locals.len() {
        let mut total = 0.0f32;
        let mut count = 0usize;
        let mut single: Option<&LocalPose> = None;
        for layer in layers.clone().filter(|l| !l.additive) {
            let w = layer.node_weight(node);
            if w > 0.0 {
                total += w;
                count += 1;
                single = Some(layer.pose);
            }
        }
        let weights_out = &mut output.morph_weights[node];
        if count == 0 || !total.is_finite() {
            output.locals[node] = rest.locals[node];
            weights_out.copy_from_slice(&rest.morph_weights[node]);
            output.animated[node] = false;
        } else if let (1, Some(pose)) = (count, single) {
            // One contributing layer: copy it exactly.
            output.locals[node] = pose.locals[node];
            weights_out.copy_from_slice(&pose.morph_weights[node]);
            output.animated[node] = pose.animated[node];
        } else {
            scratch.clear();
            let mut scale = Vec3::ZERO;
            weights_out.fill(0.0);
            let mut animated = false;
            for layer in layers.clone().filter(|l| !l.additive) {
                let w = layer.node_weight(node);
                if w <= 0.0 {
                    continue;
                }
                let local = &layer.pose.locals[node];
                let wn = w / total;
                scratch.push((rigid(local), wn));
                scale += local.scale * wn;
                for (o, v) in weights_out.iter_mut().zip(&layer.pose.morph_weights[node]) {
                    *o += v * wn;
                }
                animated |= layer.pose.animated[node];
            }
            let q = match mode {
                BlendMode::Sclerp if scratch.len() == 2 => {
                    sclerp(scratch[0].0, scratch[1].0, scratch[1].1)
                }
                BlendMode::Sclerp => dib(scratch, DibSettings::default()),
                BlendMode::Dlb => dlb(scratch),
            };
            let (rotation, translation) = q.to_rotation_translation();
            output.locals[node] = Trs {
                translation,
                rotation: rotation.normalize(),
                scale,
            };
            output.animated[node] = animated;
        }
        for layer in layers.clone().filter(|l| l.additive) {
            let w = layer.node_weight(node);
            let Some(reference) = layer.reference else {
                continue;
            };
            if w <= 0.0 {
                continue;
            }
            apply_additive(
                &mut output.locals[node],
                &reference.locals[node],
                &layer.pose.locals[node],
                w,
            );
            for ((o, v), r) in output.morph_weights[node]
                .iter_mut()
                .zip(&layer.pose.morph_weights[node])
                .zip(&reference.morph_weights[node])
            {
                *o += w * (v - r);
            }
            output.animated[node] |= layer.pose.animated[node];
        }
    }
}

/// `pose ← pose · (reference⁻¹ · clip)^w` on the rigid part; scale is multiplied by
/// `(clip / reference)^w` per axis (where both are positive, else by the linear
/// `1 + w (clip / reference − 1)`, and left alone where the reference scale is 0).
fn apply_additive(pose: &mut Trs, reference: &Trs, clip: &Trs, w: f32) {
    let delta = rigid(reference).inverse() * rigid(clip);
    let q = (rigid(pose) * delta.powf(w)).normalize();
    let (rotation, translation) = q.to_rotation_translation();
    pose.rotation = rotation.normalize();
    pose.translation = translation;
    for axis in 0..3 {
        let (r, c) = (reference.scale[axis], clip.scale[axis]);
        if r == 0.0 {
            continue;
        }
        let ratio = c / r;
        let factor = if ratio > 0.0 {
            ratio.powf(w)
        } else {
            1.0 + w * (ratio - 1.0)
        };
        pose.scale[axis] *= factor;
    }
}
