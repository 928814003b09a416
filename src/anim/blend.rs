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

use glam::{Quat, Vec3, Vec4};

use crate::anim::{lanes, AnimError, LocalPose};
use crate::math::{dib, dlb, dlb_pair, sclerp, DibSettings, DualQuat};
use crate::scene::{Rig, Trs};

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
        validate_layers(self.rig, self.layers.iter().copied(), true)?;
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

///
/// `check_poses: false` skips the layer and reference pose buffer checks, for a caller
/// that owns those poses and has checked their shape (the evaluator: its poses are all
/// clones of its rest pose, which it checks against the rig).
pub(crate) fn validate_layers<'l>(
    rig: &Rig,
    layers: impl Iterator<Item = Layer<'l>>,
    check_poses: bool,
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
        if check_poses {
            layer.pose.validate_for(rig, "layer pose")?;
        }
        if layer.additive {
            match layer.reference {
                Some(r) if check_poses => r.validate_for(rig, "additive reference pose")?,
                Some(_) => {}
                None => return Err(AnimError::MissingReference { layer: i }),
            }
        }
    }
    Ok(())
}

fn rigid(trs: &Trs) -> DualQuat {
    DualQuat::from_rotation_translation(trs.rotation, trs.translation)
}

/// The rotation (normalised) and translation of a blended rigid part.
#[inline]
fn rigid_parts(q: DualQuat) -> (Quat, Vec3) {
    let (rotation, translation) = q.to_rotation_translation();
    (rotation.normalize(), translation)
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
    if let Some(pair) = two_plain_layers(layers.clone()) {
        lanes::wide(
            #[inline(always)]
            || blend_two(pair, mode, rest, output),
        );
        return;
    }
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
            let (rotation, translation) = match mode {
                BlendMode::Sclerp if scratch.len() == 2 => {
                    rigid_parts(sclerp(scratch[0].0, scratch[1].0, scratch[1].1))
                }
                BlendMode::Sclerp => rigid_parts(dib(scratch, DibSettings::default())),
                BlendMode::Dlb if scratch.len() == 2 => {
                    dlb_pair(scratch[0].0, scratch[0].1, scratch[1].0, scratch[1].1)
                }
                BlendMode::Dlb => rigid_parts(dlb(scratch)),
            };
            output.locals[node] = Trs {
                translation,
                rotation,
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

/// The two layers of the common request, when that is what `layers` holds: exactly two
/// normal layers of positive weight without masks, and no other layer of positive weight
/// (a layer of weight 0 contributes nothing at any node, masked or additive or not).
fn two_plain_layers<'l>(layers: impl Iterator<Item = Layer<'l>>) -> Option<[Layer<'l>; 2]> {
    let mut found: [Option<Layer<'l>>; 2] = [None, None];
    for (count, layer) in layers.filter(|l| l.weight > 0.0).enumerate() {
        if layer.additive || layer.mask.is_some() || count == 2 {
            return None;
        }
        found[count] = Some(layer);
    }
    match found {
        [Some(a), Some(b)] => Some([a, b]),
        _ => None,
    }
}

/// [`blend_layers`] for two plain layers ([`two_plain_layers`]), bit for bit: the same
/// operations in the same order as the general loop (weights summed from 0, normalised,
/// scale and morph weights accumulated from 0 in layer order, `sclerp(a, b, w₁)` or
/// [`dlb_pair`]), without re-walking the layer list, masks and scratch buffer at every node.
/// Inlined into [`lanes::wide`].
#[inline(always)]
// The four-node kernels are passed as `inline(always)` closures on purpose (see below).
#[allow(clippy::redundant_closure)]
fn blend_two([la, lb]: [Layer<'_>; 2], mode: BlendMode, rest: &LocalPose, output: &mut LocalPose) {
    let total = 0.0f32 + la.weight + lb.weight;
    if !total.is_finite() {
        output.locals.copy_from_slice(&rest.locals);
        for (out, r) in output.morph_weights.iter_mut().zip(&rest.morph_weights) {
            out.copy_from_slice(r);
        }
        output.animated.fill(false);
        return;
    }
    let (wa, wb) = (la.weight / total, lb.weight / total);
    let (pa, pb) = (la.pose, lb.pose);
    let mut first = 0;
    // Four nodes at a time where a lane kernel gives the one-node path's bits: DLB at any
    // weights, ScLERP where `sclerp` takes its closed form (`t = w_b = 0.5`).
    // (Each kernel is its own instance of `four_nodes`, so it is inlined into its loop; the
    // kernels are `inline(always)` closures, not function items, whose `Fn::call` shim would
    // not be inlined and would run outside `lanes::wide`'s build.)
    let lanes_done = match mode {
        _ if !lanes::FOUR_WIDE => None,
        BlendMode::Dlb => Some(four_nodes(
            #[inline(always)]
            |o, a, b, wa, wb| dlb_four(o, a, b, wa, wb),
            output,
            pa,
            pb,
            wa,
            wb,
        )),
        BlendMode::Sclerp if wb == 0.5 => Some(four_nodes(
            #[inline(always)]
            |o, a, b, wa, wb| sclerp_half_four(o, a, b, wa, wb),
            output,
            pa,
            pb,
            wa,
            wb,
        )),
        BlendMode::Sclerp => None,
    };
    if let Some(done) = lanes_done {
        first = done;
        for node in 0..first {
            let weights_out = &mut output.morph_weights[node];
            if !weights_out.is_empty() {
                weights_out.fill(0.0);
                for (o, v) in weights_out.iter_mut().zip(&pa.morph_weights[node]) {
                    *o += v * wa;
                }
                for (o, v) in weights_out.iter_mut().zip(&pb.morph_weights[node]) {
                    *o += v * wb;
                }
            }
            output.animated[node] = pa.animated[node] | pb.animated[node];
        }
    }
    for node in first..output.locals.len() {
        let (a, b) = (&pa.locals[node], &pb.locals[node]);
        let mut scale = Vec3::ZERO;
        scale += a.scale * wa;
        scale += b.scale * wb;
        let weights_out = &mut output.morph_weights[node];
        if !weights_out.is_empty() {
            weights_out.fill(0.0);
            for (o, v) in weights_out.iter_mut().zip(&pa.morph_weights[node]) {
                *o += v * wa;
            }
            for (o, v) in weights_out.iter_mut().zip(&pb.morph_weights[node]) {
                *o += v * wb;
            }
        }
        let (qa, qb) = (rigid(a), rigid(b));
        let (rotation, translation) = match mode {
            BlendMode::Sclerp => rigid_parts(sclerp(qa, qb, wb)),
            BlendMode::Dlb => dlb_pair(qa, wa, qb, wb),
        };
        output.locals[node] = Trs {
            translation,
            rotation,
            scale,
        };
        output.animated[node] = pa.animated[node] | pb.animated[node];
    }
}

/// Runs a four-node lane kernel over the whole groups of four of `output`'s nodes; returns
/// the number of nodes it wrote (the rest are left to the one-node loop).
#[inline(always)]
fn four_nodes<K>(
    kernel: K,
    output: &mut LocalPose,
    pa: &LocalPose,
    pb: &LocalPose,
    wa: f32,
    wb: f32,
) -> usize
where
    K: Fn(&mut [Trs], &[Trs], &[Trs], f32, f32),
{
    let n = output.locals.len();
    for ((out, a), b) in output.locals[..n]
        .chunks_exact_mut(4)
        .zip(pa.locals[..n].chunks_exact(4))
        .zip(pb.locals[..n].chunks_exact(4))
    {
        kernel(out, a, b, wa, wb);
    }
    n - n % 4
}

/// The rigid part and scale of [`blend_two`]'s DLB for four nodes at once, one per SIMD
/// lane (structure of arrays), bit for bit what the one-node loop computes for each.
///
/// Every lane performs the scalar operations of the one-node path in the same order, so
/// its results are the same bits for finite inputs (a NaN stays a NaN, its payload not
/// guaranteed): the scale `(0 + sₐ wₐ) + s_b w_b`; [`rigid`]'s glam `Quat::normalize`
/// (`q / sqrt((x² + z²) + (y² + w²))`) and dual part `½ (0, t) ⊗ real`; then [`dlb_pair`]:
/// the sign of `b` (or `a`, when `w_b > wₐ`) flipped where the real parts' dot product
/// (the same grouping) is negative, the weighted sums, the identity where `|r|²` is 0 or not
/// finite, `rotation = r · (1 / |r|)` and `translation = (d ⊗ r*).xyz · (2 / |r|²)`. The
/// quaternion products are glam's SSE2 product written out (sign constants as negations;
/// a product with ±1 is exact), so this runs only where glam runs that code
/// ([`FOUR_WIDE`](crate::anim::lanes::FOUR_WIDE)). The unit test
/// `dlb_four_is_the_one_node_path_bit_for_bit` compares the bits.
#[inline(always)]
fn dlb_four(out: &mut [Trs], a: &[Trs], b: &[Trs], wa: f32, wb: f32) {
    let (a, b) = (lanes::TrsLanes::load(a), lanes::TrsLanes::load(b));
    let zero = Vec4::ZERO;
    let (wa4, wb4) = (Vec4::splat(wa), Vec4::splat(wb));
    let scale = blend_scales_four(&a.scale, &b.scale, wa, wb);
    let (ra, da) = rigid_four(&a);
    let (rb, db) = rigid_four(&b);
    // `dlb_pair`: flip the input that is not the pivot where the real parts disagree.
    let dot = lanes::dot(&ra, &rb);
    let flip = dot.cmplt(zero);
    let (sa, sb) = if wb > wa {
        (Vec4::select(flip, Vec4::splat(-wa), wa4), wb4)
    } else {
        (wa4, Vec4::select(flip, Vec4::splat(-wb), wb4))
    };
    let r: [Vec4; 4] = core::array::from_fn(|i| ra[i] * sa + rb[i] * sb);
    let d: [Vec4; 4] = core::array::from_fn(|i| da[i] * sa + db[i] * sb);
    let n2 = lanes::dot(&r, &r);
    let degenerate = n2.cmpeq(zero) | !n2.is_finite_mask();
    // t = d ⊗ r* (glam's product with lhs d, rhs the conjugate of r).
    let [tx, ty, tz, _] = lanes::quat_product(&d, &lanes::conjugate(&r));
    let inv = Vec4::ONE / n2.sqrt();
    let two = Vec4::splat(2.0) / n2;
    let pick = |v: Vec4, identity: f32| Vec4::select(degenerate, Vec4::splat(identity), v);
    lanes::TrsLanes {
        rotation: [
            pick(r[0] * inv, 0.0),
            pick(r[1] * inv, 0.0),
            pick(r[2] * inv, 0.0),
            pick(r[3] * inv, 1.0),
        ],
        translation: [
            pick(tx * two, 0.0),
            pick(ty * two, 0.0),
            pick(tz * two, 0.0),
        ],
        scale,
    }
    .store(out);
}

/// The scale of [`blend_two`]'s two-layer blends per lane: `Vec3::ZERO + a · wₐ + b · w_b`,
/// per axis, in that order.
#[inline(always)]
fn blend_scales_four(a: &[Vec4; 3], b: &[Vec4; 3], wa: f32, wb: f32) -> [Vec4; 3] {
    let (wa, wb) = (Vec4::splat(wa), Vec4::splat(wb));
    core::array::from_fn(|i| (Vec4::ZERO + a[i] * wa) + b[i] * wb)
}

/// [`rigid`] per lane (`DualQuat::from_rotation_translation`): the real part glam's
/// `Quat::normalize` of the rotation, the dual part `½ (0, t) ⊗ real`.
#[inline(always)]
fn rigid_four(nodes: &lanes::TrsLanes) -> (lanes::Lanes, lanes::Lanes) {
    let r = lanes::normalize(&nodes.rotation);
    (r, lanes::half_translation_product(&r, nodes.translation))
}

/// `DualQuat::normalize` per lane: both parts times `1 / |r|`, then `d − r (r · d)`; the
/// identity where `|r|` is 0 or not finite.
#[inline(always)]
fn unit_dual_four(r: &lanes::Lanes, d: &lanes::Lanes) -> (lanes::Lanes, lanes::Lanes) {
    let n = lanes::dot(r, r).sqrt();
    let degenerate = n.cmpeq(Vec4::ZERO) | !n.is_finite_mask();
    let inv = Vec4::ONE / n;
    let r = lanes::times(r, inv);
    let d = lanes::times(d, inv);
    let along = lanes::dot(&r, &d);
    let d: lanes::Lanes = core::array::from_fn(|i| d[i] - r[i] * along);
    let identity = [0.0, 0.0, 0.0, 1.0];
    (
        core::array::from_fn(|i| Vec4::select(degenerate, Vec4::splat(identity[i]), r[i])),
        core::array::from_fn(|i| Vec4::select(degenerate, Vec4::ZERO, d[i])),
    )
}

/// [`blend_two`]'s ScLERP at `w_b = 0.5` (the closed form of [`sclerp`] at `t = 0.5`) for
/// four nodes at once, one per SIMD lane, bit for bit what the one-node path computes for
/// each.
///
/// Every lane performs the one-node path's operations in its order, each branch a per-lane
/// select: the scale as in [`dlb_four`]; [`rigid`] of both inputs (as there); `sclerp`'s
/// `DualQuat::normalize` of each (the identity where `|r|` is 0 or not finite); `b` negated
/// (times −1, which is glam's `-q`) where the real parts' dot is negative, then again where
/// the relative rotation `a.real* ⊗ b.real` needs the canonical sign flip
/// (`needs_sign_flip` of its `[w, x, y, z]`); the sum `a + b` normalised the same way;
/// then [`rigid_parts`]: rotation `normalize(normalize(r))`, translation
/// `(d ⊗ r*).xyz · (2 / |r|²)`. Products, dots and normalisations are glam's SSE2
/// operation order ([`lanes`]), so this runs only where glam runs that code
/// ([`FOUR_WIDE`](crate::anim::lanes::FOUR_WIDE)). The unit test
/// `sclerp_half_four_is_the_one_node_path_bit_for_bit` compares the bits.
#[inline(always)]
fn sclerp_half_four(out: &mut [Trs], a: &[Trs], b: &[Trs], wa: f32, wb: f32) {
    let (a, b) = (lanes::TrsLanes::load(a), lanes::TrsLanes::load(b));
    let zero = Vec4::ZERO;
    let scale = blend_scales_four(&a.scale, &b.scale, wa, wb);
    // `rigid`, then `sclerp`'s normalisation of each input.
    let unit = |nodes: &lanes::TrsLanes| {
        let (r, d) = rigid_four(nodes);
        unit_dual_four(&r, &d)
    };
    let (ra, da) = unit(&a);
    let (rb, db) = unit(&b);
    let (one, minus_one) = (Vec4::ONE, Vec4::splat(-1.0));
    // `b` onto `a`'s side.
    let side = Vec4::select(lanes::dot(&ra, &rb).cmplt(zero), minus_one, one);
    let (rb, db) = (lanes::times(&rb, side), lanes::times(&db, side));
    // The side the general path ends on (the relative rotation's canonical sign).
    let rel = lanes::quat_product(&lanes::conjugate(&ra), &rb);
    let side = Vec4::select(lanes::sign_flip_mask(&rel), minus_one, one);
    let (rb, db) = (lanes::times(&rb, side), lanes::times(&db, side));
    let sum_r: lanes::Lanes = core::array::from_fn(|i| ra[i] + rb[i]);
    let sum_d: lanes::Lanes = core::array::from_fn(|i| da[i] + db[i]);
    let (r, d) = unit_dual_four(&sum_r, &sum_d);
    // `rigid_parts`: `to_rotation_translation`, then the rotation normalised once more.
    let rotation = lanes::normalize(&lanes::normalize(&r));
    let two = Vec4::splat(2.0) / lanes::dot(&r, &r);
    let t = lanes::quat_product(&d, &lanes::conjugate(&r));
    lanes::TrsLanes {
        rotation,
        translation: [t[0] * two, t[1] * two, t[2] * two],
        scale,
    }
    .store(out);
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::anim::test_rigs::chain;
    use crate::math::rotation_distance;
    use glam::Quat;

    fn posed(rig: &Rig, rotation: Quat, translation: Vec3, scale: f32) -> LocalPose {
        let mut p = LocalPose::rest(rig);
        for l in &mut p.locals[1..] {
            *l = Trs {
                translation,
                rotation,
                scale: Vec3::splat(scale),
            };
            p.animated.fill(true);
        }
        p
    }

    fn run(rig: &Rig, layers: &[Layer], mode: BlendMode) -> Result<LocalPose, AnimError> {
        let rest = LocalPose::rest(rig);
        let mut out = LocalPose::rest(rig);
        let mut scratch = Vec::new();
        BlendJob {
            rig,
            layers,
            mode,
            rest: &rest,
            output: &mut out,
            scratch: &mut scratch,
        }
        .run()?;
        Ok(out)
    }

    #[test]
    fn masks_weight_layers_per_node_and_scale_blends_linearly() {
        let rig = chain(2);
        let a = posed(&rig, Quat::from_rotation_x(0.4), Vec3::Y, 1.0);
        let b = posed(&rig, Quat::from_rotation_x(-0.4), Vec3::Y, 3.0);
        // Layer b only affects node 2.
        let mask = [0.0, 0.0, 1.0];
        let layers = [
            Layer::new(&a, 1.0),
            Layer {
                mask: Some(&mask),
                ..Layer::new(&b, 1.0)
            },
        ];
        let out = run(&rig, &layers, BlendMode::Sclerp).unwrap();
        assert_eq!(out.locals[1], a.locals[1], "node 1 sees layer a alone");
        assert!(rotation_distance(out.locals[2].rotation, Quat::IDENTITY) < 1e-5);
        assert!(out.locals[2].scale.abs_diff_eq(Vec3::splat(2.0), 1e-6));
        // Node 0 is at rest in both layers.
        assert_eq!(out.locals[0], rig.nodes[0].rest);
    }

    #[test]
    fn dlb_four_is_the_one_node_path_bit_for_bit() {
        // Random rigid parts and scales, with nodes whose rotations disagree in sign (the
        // flip), equal weights, either pivot, and a degenerate sum: the four-lane DLB gives
        // the one-node path's bits.
        let rig = crate::anim::test_rigs::chain(202);
        let mut rng = crate::test_rng::Xorshift::new(0x853c_49e6_748f_ea9b);
        let mut rand = move || rng.centred();
        let mut a = LocalPose::rest(&rig);
        let mut b = LocalPose::rest(&rig);
        for (n, (la, lb)) in a.locals.iter_mut().zip(&mut b.locals).enumerate() {
            let axis = Vec3::new(rand(), rand(), rand()).normalize_or(Vec3::X);
            la.rotation = Quat::from_axis_angle(axis, 7.0 * rand());
            lb.rotation = match n % 5 {
                0 => -la.rotation,
                1 => la.rotation * Quat::from_rotation_z(rand()),
                _ => {
                    Quat::from_axis_angle(Vec3::new(rand(), 1.0, rand()).normalize(), 9.0 * rand())
                }
            };
            la.translation = Vec3::new(rand(), rand(), rand()) * 8.0;
            lb.translation = if n % 5 == 0 {
                la.translation
            } else {
                Vec3::new(rand(), rand(), rand())
            };
            la.scale = Vec3::new(1.0 + rand(), 1.0, 2.0 + rand());
            lb.scale = Vec3::splat(1.0 + rand());
        }
        // A zero rotation normalises to NaN: the sum is degenerate, the result the identity.
        a.locals[5].rotation = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
        b.locals[5].rotation = a.locals[5].rotation;
        let bits = crate::anim::test_rigs::trs_bits;
        let mut out = LocalPose::rest(&rig);
        for (wa, wb) in [(0.5, 0.5), (0.3, 0.7), (0.9, 0.1), (1.0, 0.0)] {
            blend_two(
                [Layer::new(&a, wa), Layer::new(&b, wb)],
                BlendMode::Dlb,
                &a,
                &mut out,
            );
            for (n, got) in out.locals.iter().enumerate() {
                let (x, y) = (&a.locals[n], &b.locals[n]);
                let mut scale = Vec3::ZERO;
                scale += x.scale * wa;
                scale += y.scale * wb;
                let (rotation, translation) = dlb_pair(rigid(x), wa, rigid(y), wb);
                let expected = Trs {
                    translation,
                    rotation,
                    scale,
                };
                assert_eq!(bits(got), bits(&expected), "node {n}, weights {wa} {wb}");
            }
        }
        // The degenerate sum really occurred (in a four-lane group).
        blend_two(
            [Layer::new(&a, 0.5), Layer::new(&b, 0.5)],
            BlendMode::Dlb,
            &a,
            &mut out,
        );
        assert_eq!(out.locals[5].rotation, Quat::IDENTITY);
    }

    /// Random rigid parts for the ScLERP lane test: node `n`'s pair is of kind `n % 12`.
    fn sclerp_pair(n: usize, rng: &mut crate::test_rng::Xorshift) -> (Trs, Trs) {
        use core::f32::consts::PI;
        let mut v = || Vec3::new(rng.signed(), rng.signed(), rng.signed());
        let axis = v().normalize_or(Vec3::X);
        let other = v().normalize_or(Vec3::Y);
        let (angle, k) = (7.0 * v().x, v().y);
        let a_rot = Quat::from_axis_angle(axis, angle);
        let (a_t, b_t) = (v() * 8.0, v() * 8.0);
        let half_turn = |q: Quat| q * Quat::from_xyzw(other.x, other.y, other.z, 0.0);
        let (a, b) = match n % 12 {
            // The same motion with the other sign (the dot's flip).
            0 => (a_rot, -a_rot),
            // Nearby rotations, either sign.
            1 => (a_rot, a_rot * Quat::from_rotation_z(0.1 * k)),
            2 => (a_rot, -(a_rot * Quat::from_axis_angle(other, 1e-3 * k))),
            // Relative rotation a half turn (its w zero or rounding to ±tiny), either sign.
            3 => (a_rot, half_turn(a_rot)),
            4 => (a_rot, -half_turn(a_rot)),
            // Relative w exactly 0: the sign rule's x, y and z steps (and -0 components).
            5 => {
                let pick = [
                    Quat::from_xyzw(-1.0, 0.0, 0.0, 0.0),
                    Quat::from_xyzw(0.0, -1.0, 0.0, 0.0),
                    Quat::from_xyzw(-0.0, 0.0, -1.0, -0.0),
                    Quat::from_xyzw(0.0, 0.6, -0.8, 0.0),
                    Quat::from_xyzw(0.0, -0.6, 0.8, -0.0),
                    Quat::from_xyzw(0.6, 0.0, 0.8, 0.0),
                ];
                (Quat::IDENTITY, pick[(n / 12) % pick.len()])
            }
            // Near-antipodal: a relative angle just off 180° either way.
            6 => {
                let e = [1e-7, -1e-7, 3e-4, -3e-4][(n / 12) % 4];
                (a_rot, a_rot * Quat::from_axis_angle(other, PI + e))
            }
            // Unnormalised inputs of several magnitudes.
            7 => (a_rot * 1e-3, Quat::from_axis_angle(other, angle * k) * 40.0),
            // Unrelated rotations.
            _ => (a_rot, Quat::from_axis_angle(other, 9.0 * k)),
        };
        let scale = |s: f32| Vec3::new(1.0 + s, 1.0, 2.0 - s);
        let (a_t, b_t) = match n % 7 {
            0 => (Vec3::ZERO, Vec3::ZERO),
            1 => (a_t * 1e30, b_t * -1e30),
            2 => (Vec3::ZERO, b_t),
            _ => (a_t, b_t),
        };
        (
            Trs {
                translation: a_t,
                rotation: a,
                scale: scale(k),
            },
            Trs {
                translation: b_t,
                rotation: b,
                scale: scale(-k),
            },
        )
    }

    use crate::anim::test_rigs::trs_bits_nan_folded as trs_bits;

    #[test]
    fn sclerp_half_four_is_the_one_node_path_bit_for_bit() {
        // Random pairs of every kind of `sclerp_pair` plus non-finite inputs, on rigs whose
        // node counts are and are not multiples of four, at equal weights (ScLERP's closed
        // form, in lanes) compared with `rigid_parts(sclerp(..))` node by node; then the same
        // blend with masks of 1 (the general loop, one node at a time) and with a masked
        // additive layer on top, against the lane result with the additive applied per node.
        let mut rng = crate::test_rng::Xorshift::new(0x2f69_3d1a_b7c4_5e03);
        let mut checked = 0usize;
        for joints in [0, 2, 3, 4, 6, 401] {
            let rig = chain(joints);
            let mut a = LocalPose::rest(&rig);
            let mut b = LocalPose::rest(&rig);
            for (n, (la, lb)) in a.locals.iter_mut().zip(&mut b.locals).enumerate() {
                (*la, *lb) = sclerp_pair(n, &mut rng);
            }
            a.animated.fill(true);
            if joints == 401 {
                // A zero rotation (the identity, whatever its translation), an infinite
                // and a NaN one, and infinite translations: what the scalar path gives,
                // NaN where it gives NaN.
                a.locals[9].rotation = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
                b.locals[10].rotation = Quat::from_xyzw(f32::INFINITY, 0.0, 0.0, 1.0);
                a.locals[11].rotation = Quat::from_xyzw(0.0, f32::NAN, 0.0, 1.0);
                b.locals[13].translation = Vec3::new(f32::INFINITY, 0.0, 1.0);
                a.locals[14].translation = Vec3::splat(f32::MAX);
                a.locals[15].rotation = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
                b.locals[15].rotation = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
            }
            let mut out = LocalPose::rest(&rig);
            for (wa, wb) in [(0.5, 0.5), (2.0, 2.0), (1e-3, 1e-3)] {
                let plain = [Layer::new(&a, wa), Layer::new(&b, wb)];
                blend_two(plain, BlendMode::Sclerp, &a, &mut out);
                for (n, got) in out.locals.iter().enumerate() {
                    let (x, y) = (&a.locals[n], &b.locals[n]);
                    let mut scale = Vec3::ZERO;
                    scale += x.scale * 0.5;
                    scale += y.scale * 0.5;
                    let (rotation, translation) = rigid_parts(sclerp(rigid(x), rigid(y), 0.5));
                    let expected = Trs {
                        translation,
                        rotation,
                        scale,
                    };
                    assert_eq!(
                        trs_bits(got),
                        trs_bits(&expected),
                        "{joints} joints, node {n} (kind {}), weights {wa} {wb}: {x:?} {y:?}",
                        n % 12
                    );
                    checked += 1;
                }
                // The general loop (masks of exactly 1) agrees, and so does an additive
                // layer applied on top of the lanes' result.
                let ones = vec![1.0; rig.nodes.len()];
                let half: Vec<f32> = (0..rig.nodes.len()).map(|n| (n % 3) as f32 * 0.5).collect();
                let masked = [
                    Layer {
                        mask: Some(ones.as_slice()),
                        ..plain[0]
                    },
                    plain[1],
                ];
                let general = run(&rig, &masked, BlendMode::Sclerp).unwrap();
                let additive = Layer {
                    additive: true,
                    reference: Some(&b),
                    mask: Some(half.as_slice()),
                    ..Layer::new(&a, 0.8)
                };
                let with_additive =
                    run(&rig, &[plain[0], plain[1], additive], BlendMode::Sclerp).unwrap();
                for (n, &m) in half.iter().enumerate() {
                    assert_eq!(
                        trs_bits(&general.locals[n]),
                        trs_bits(&out.locals[n]),
                        "{n}"
                    );
                    let mut expected = out.locals[n];
                    if m > 0.0 {
                        apply_additive(&mut expected, &b.locals[n], &a.locals[n], 0.8 * m);
                    }
                    assert_eq!(
                        trs_bits(&with_additive.locals[n]),
                        trs_bits(&expected),
                        "additive, {n}"
                    );
                }
                assert_eq!(general.animated, out.animated);
            }
        }
        assert_eq!(checked, 3 * (1 + 3 + 4 + 5 + 7 + 402));
        // The inputs reached the cases they are for: an antipodal pair blends to `a`'s
        // rotation side, a zero rotation gives the identity in a four-lane group.
        let rig = chain(401);
        let (mut a, mut b) = (LocalPose::rest(&rig), LocalPose::rest(&rig));
        a.locals[2].rotation = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
        b.locals[2].rotation = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
        let mut out = LocalPose::rest(&rig);
        blend_two(
            [Layer::new(&a, 1.0), Layer::new(&b, 1.0)],
            BlendMode::Sclerp,
            &a,
            &mut out,
        );
        assert_eq!(out.locals[2].rotation, Quat::IDENTITY);
    }

    #[test]
    fn two_layer_loop_is_the_general_loop_bit_for_bit() {
        // Masks of exactly 1 change no weight but send the same blend down the general
        // loop: the two must agree to the bit, in both modes and at several weights.
        let rig = crate::anim::test_rigs::chain_with_morph(3);
        let mut a = LocalPose::rest(&rig);
        let mut b = LocalPose::rest(&rig);
        for (n, (la, lb)) in a.locals.iter_mut().zip(&mut b.locals).enumerate() {
            let k = n as f32;
            la.rotation = Quat::from_euler(glam::EulerRot::XYZ, 0.3 * k, -0.7, 0.2 + k);
            lb.rotation = -Quat::from_euler(glam::EulerRot::YZX, -1.1, 0.4 * k, 2.5);
            la.translation = Vec3::new(k, 0.5, -0.25 * k);
            lb.translation = Vec3::new(-0.5, 2.0 * k, 1.0);
            la.scale = Vec3::new(1.0, 1.5, 0.75);
            lb.scale = Vec3::splat(2.0 + k);
        }
        a.animated[1] = true;
        b.animated[2] = true;
        a.morph_weights[1] = vec![0.3, 0.9];
        b.morph_weights[1] = vec![1.0, -0.2];
        let ones = vec![1.0; rig.nodes.len()];
        for mode in [BlendMode::Sclerp, BlendMode::Dlb] {
            for (wa, wb) in [(0.5, 0.5), (0.1, 2.7), (3.0, 1e-3)] {
                let plain = [Layer::new(&a, wa), Layer::new(&b, wb)];
                let masked = [
                    Layer {
                        mask: Some(ones.as_slice()),
                        ..plain[0]
                    },
                    Layer {
                        mask: Some(ones.as_slice()),
                        ..plain[1]
                    },
                ];
                assert!(two_plain_layers(plain.iter().copied()).is_some());
                assert!(two_plain_layers(masked.iter().copied()).is_none());
                let (fast, general) = (
                    run(&rig, &plain, mode).unwrap(),
                    run(&rig, &masked, mode).unwrap(),
                );
                assert_eq!(fast, general, "{mode:?} {wa} {wb}");
            }
        }
    }

    #[test]
    fn three_layer_blends_do_not_depend_on_order() {
        let rig = chain(1);
        let poses = [
            posed(
                &rig,
                Quat::from_rotation_x(0.9),
                Vec3::new(0.0, 1.0, 0.0),
                1.0,
            ),
            posed(
                &rig,
                Quat::from_rotation_y(-0.6),
                Vec3::new(0.5, 1.0, 0.0),
                1.0,
            ),
            posed(
                &rig,
                Quat::from_rotation_z(1.3),
                Vec3::new(0.0, 1.0, 0.7),
                1.0,
            ),
        ];
        let weights = [0.2, 0.5, 0.3];
        for mode in [BlendMode::Sclerp, BlendMode::Dlb] {
            let fwd: Vec<Layer> = (0..3).map(|i| Layer::new(&poses[i], weights[i])).collect();
            let rev: Vec<Layer> = (0..3)
                .rev()
                .map(|i| Layer::new(&poses[i], weights[i]))
                .collect();
            let (x, y) = (
                run(&rig, &fwd, mode).unwrap(),
                run(&rig, &rev, mode).unwrap(),
            );
            assert!(rotation_distance(x.locals[1].rotation, y.locals[1].rotation) < 1e-5);
            assert!(x.locals[1]
                .translation
                .abs_diff_eq(y.locals[1].translation, 1e-5));
        }
    }

    #[test]
    fn additive_layer_applies_weighted_delta() {
        let rig = chain(1);
        let base = posed(&rig, Quat::from_rotation_y(0.5), Vec3::Y, 1.0);
        let reference = posed(&rig, Quat::IDENTITY, Vec3::Y, 1.0);
        let clip = posed(&rig, Quat::from_rotation_x(0.8), Vec3::Y, 2.0);
        let layers = [
            Layer::new(&base, 1.0),
            Layer {
                additive: true,
                reference: Some(&reference),
                ..Layer::new(&clip, 0.5)
            },
        ];
        let out = run(&rig, &layers, BlendMode::Sclerp).unwrap();
        // delta = ref⁻¹ · clip = rotation x 0.8 (the translations cancel up to the rotation).
        let delta = DualQuat::from_rotation_translation(Quat::IDENTITY, Vec3::Y).inverse()
            * DualQuat::from_rotation_translation(Quat::from_rotation_x(0.8), Vec3::Y);
        let expected = DualQuat::from_rotation_translation(Quat::from_rotation_y(0.5), Vec3::Y)
            * delta.powf(0.5);
        assert!(rotation_distance(out.locals[1].rotation, expected.rotation()) < 1e-5);
        assert!(out.locals[1]
            .translation
            .abs_diff_eq(expected.translation(), 1e-5));
        assert!(out.locals[1]
            .scale
            .abs_diff_eq(Vec3::splat(2f32.sqrt()), 1e-5));
    }

    #[test]
    fn morph_weights_blend_linearly_and_additively() {
        let rig = crate::anim::test_rigs::chain_with_morph(1);
        let rest = LocalPose::rest(&rig);
        assert_eq!(rest.morph_weights[1], vec![0.1, 0.2], "mesh defaults");
        let mut a = rest.clone();
        a.morph_weights[1] = vec![1.0, 0.0];
        let mut b = rest.clone();
        b.morph_weights[1] = vec![0.0, 1.0];
        let out = run(
            &rig,
            &[Layer::new(&a, 3.0), Layer::new(&b, 1.0)],
            BlendMode::Sclerp,
        )
        .unwrap();
        assert_eq!(out.morph_weights[1], vec![0.75, 0.25]);
        let additive = Layer {
            additive: true,
            reference: Some(&rest),
            ..Layer::new(&b, 0.5)
        };
        let out = run(&rig, &[Layer::new(&a, 1.0), additive], BlendMode::Dlb).unwrap();
        // a + 0.5 (b − rest) = (1 − 0.05, 0 + 0.4)
        assert!((out.morph_weights[1][0] - 0.95).abs() < 1e-6);
        assert!((out.morph_weights[1][1] - 0.4).abs() < 1e-6);
    }

    #[test]
    fn cross_fade_weights_ramp() {
        let f = CrossFade {
            from: 0,
            to: 1,
            start: 1.0,
            duration: 2.0,
        };
        assert_eq!(f.weights(0.0), (1.0, 0.0));
        assert_eq!(f.weights(2.0), (0.5, 0.5));
        assert_eq!(f.weights(9.0), (0.0, 1.0));
        let step = CrossFade { duration: 0.0, ..f };
        assert_eq!(step.weights(0.99), (1.0, 0.0));
        assert_eq!(step.weights(1.0), (0.0, 1.0));
        assert_eq!(f.clip_weights(2.0)[1].clip, 1);
    }

    #[test]
    fn blend_job_rejects_every_invalid_setup() {
        let rig = chain(1);
        let pose = LocalPose::rest(&rig);
        let short = [1.0];
        let negative = [1.0, -1.0];
        let mut small = LocalPose::rest(&rig);
        small.locals.pop();
        let invalid: [(Layer, &str); 5] = [
            (Layer::new(&pose, -1.0), "negative weight"),
            (Layer::new(&pose, f32::NAN), "NaN weight"),
            (
                Layer {
                    mask: Some(&short),
                    ..Layer::new(&pose, 1.0)
                },
                "short mask",
            ),
            (
                Layer {
                    mask: Some(&negative),
                    ..Layer::new(&pose, 1.0)
                },
                "negative mask",
            ),
            (
                Layer {
                    additive: true,
                    ..Layer::new(&pose, 1.0)
                },
                "additive without reference",
            ),
        ];
        for (layer, what) in invalid {
            assert!(run(&rig, &[layer], BlendMode::Sclerp).is_err(), "{what}");
        }
        assert!(matches!(
            run(&rig, &[Layer::new(&small, 1.0)], BlendMode::Sclerp),
            Err(AnimError::BufferLength { .. })
        ));
        assert!(run(&rig, &[Layer::new(&pose, 1.0)], BlendMode::Sclerp).is_ok());
    }
}
