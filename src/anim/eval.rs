//! The [`Evaluator`]: one call from a request (clips, weights, time, modes) to a finished
//! [`FramePose`], reusing every buffer.
//!
//! ```text
//!  PoseRequest ─▶ validate ─▶ SampleJob per weighted clip ─▶ blend ─▶ IK ─▶ WorldJob ─▶ PaletteJob
//!                                 (per-clip LocalPose)      (LocalPose)      (world)   (palettes)
//! ```

use crate::anim::blend::{blend_layers, validate_layers, BlendMode, Layer};
use crate::anim::ik::IkSolve;
use crate::anim::pose::{FramePose, PaletteJob, WorldJob};
use crate::anim::sample::{ClipBindings, InterpMode, KeyCursors, LocalPose, PlayMode, SampleJob};
use crate::anim::AnimError;
use crate::math::DualQuat;
use crate::scene::Rig;

/// One clip of a request and its blend weight.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClipWeight {
    /// Clip index in the rig.
    pub clip: usize,
    /// Weight, finite and `≥ 0` (weights are normalised per node).
    pub weight: f32,
}

/// The reference pose an additive [`ClipLayer`] is measured against.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AdditiveReference {
    /// The rig's rest pose.
    Rest,
    /// This clip (index in the rig) at its start time.
    ClipStart(usize),
}

/// A clip layer with a per-node mask and/or applied additively, on top of
/// [`PoseRequest::clips`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClipLayer<'a> {
    /// Clip index in the rig.
    pub clip: usize,
    /// Weight, finite and `≥ 0`.
    pub weight: f32,
    /// Per-node factor (one per node, finite, `≥ 0`) multiplied into the weight; `None`
    /// for every node at full weight.
    pub mask: Option<&'a [f32]>,
    /// `Some`: an additive layer, `pose · (reference⁻¹ · clip)^weight` per node after the
    /// normal layers; `None`: a normal layer blended with [`PoseRequest::clips`].
    pub additive: Option<AdditiveReference>,
}

/// What to evaluate: clips with weights at one time.
#[derive(Clone, Copy, Debug)]
pub struct PoseRequest<'a> {
    /// Clips and weights. Empty, or all weights 0: the rest pose.
    pub clips: &'a [ClipWeight],
    /// Time in seconds, mapped into each clip with `play`.
    pub time: f32,
    /// Play mode.
    pub play: PlayMode,
    /// Interpolation mode.
    pub interp: InterpMode,
    /// Blend mode.
    pub blend: BlendMode,
    /// IK solves applied in order to the blended pose, before the world pose.
    pub ik: &'a [IkSolve],
    /// Play this node in place: its world-horizontal translation and yaw about +Y are taken out after
    /// blending, before IK (see [`root_trajectory`](crate::anim::root_trajectory) for the
    /// motion taken out).
    pub root_motion: Option<usize>,
    /// Masked and additive clip layers, after `clips` (additive ones apply in order).
    pub layers: &'a [ClipLayer<'a>],
}

impl<'a> PoseRequest<'a> {
    /// A request with default modes (Clamp, Spec, Sclerp) and no IK.
    #[must_use]
    pub fn new(clips: &'a [ClipWeight], time: f32) -> Self {
        Self {
            clips,
            time,
            play: PlayMode::default(),
            interp: InterpMode::default(),
            blend: BlendMode::default(),
            ik: &[],
            root_motion: None,
            layers: &[],
        }
    }
}

/// Evaluates poses of one rig, frame after frame, without allocating (after the first
/// frames have grown the blend scratch space). Owns a sampled pose per clip, the blended
/// pose and the [`FramePose`] it returns.
#[derive(Clone, Debug)]
pub struct Evaluator {
    bindings: Vec<Result<ClipBindings, AnimError>>,
    /// Keyframe cursors per clip, so playback finds its keys without searching.
    cursors: Vec<KeyCursors>,
    sampled: Vec<LocalPose>,
    references: Vec<LocalPose>,
    rest: LocalPose,
    blended: LocalPose,
    frame: FramePose,
    scratch: Vec<(DualQuat, f32)>,
}

impl Evaluator {
    /// Prepares buffers for `rig` and validates its clips once (a clip that fails
    /// validation is reported when a request uses it).
    #[must_use]
    pub fn new(rig: &Rig) -> Self {
        let rest = LocalPose::rest(rig);
        Self {
            bindings: (0..rig.clips.len())
                .map(|c| ClipBindings::new(rig, c))
                .collect(),
            cursors: rig
                .clips
                .iter()
                .map(|c| KeyCursors::new(c.channels.len()))
                .collect(),
            sampled: vec![rest.clone(); rig.clips.len()],
            references: vec![rest.clone(); rig.clips.len()],
            blended: rest.clone(),
            rest,
            frame: FramePose::sized_for(rig),
            scratch: Vec::new(),
        }
    }

    /// The last evaluated frame.
    #[must_use]
    pub fn frame(&self) -> &FramePose {
        &self.frame
    }

    /// The blended local pose of the last evaluation (with per-node animated flags).
    #[must_use]
    pub fn local_pose(&self) -> &LocalPose {
        &self.blended
    }

    /// The sampled pose of clip `clip` from the last evaluation that used it.
    #[must_use]
    pub fn sampled_clip(&self, clip: usize) -> Option<&LocalPose> {
        self.sampled.get(clip)
    }

    /// Validates the request (clip indices, finite time, finite weights `≥ 0`, the rig's
    /// shape against the one this evaluator was built for), samples every clip with a
    /// positive weight, blends, takes out root motion, applies the IK solves in order, and
    /// computes world matrices and skin palettes.
    pub fn evaluate(&mut self, rig: &Rig, req: &PoseRequest) -> Result<&FramePose, AnimError> {
        self.rest
            .validate_for(rig, "evaluator rig (built for another rig)")?;
        if self.bindings.len() != rig.clips.len() {
            return Err(AnimError::BufferLength {
                what: "evaluator clips (built for another rig)",
                expected: self.bindings.len(),
                actual: rig.clips.len(),
            });
        }
        if !req.time.is_finite() {
            return Err(AnimError::NonFiniteTime { time: req.time });
        }
        let entries = req
            .clips
            .iter()
            .map(|c| (c.clip, c.weight))
            .chain(req.layers.iter().map(|l| (l.clip, l.weight)));
        let references = req.layers.iter().filter_map(|l| match l.additive {
            Some(AdditiveReference::ClipStart(c)) => Some(c),
            _ => None,
        });
        for (entry, (clip, weight)) in entries.clone().enumerate() {
            if clip >= rig.clips.len() {
                return Err(AnimError::ClipOutOfRange {
                    clip,
                    count: rig.clips.len(),
                });
            }
            if !weight.is_finite() || weight < 0.0 {
                return Err(AnimError::BadWeight { entry, weight });
            }
            if let Err(e) = &self.bindings[clip] {
                return Err(e.clone());
            }
        }
        for clip in references.clone() {
            match self.bindings.get(clip) {
                None => {
                    return Err(AnimError::ClipOutOfRange {
                        clip,
                        count: rig.clips.len(),
                    })
                }
                Some(Err(e)) => return Err(e.clone()),
                Some(Ok(_)) => {}
            }
        }
        for (clip, _) in entries.filter(|&(_, w)| w > 0.0) {
            let Ok(bindings) = &self.bindings[clip] else {
                continue;
            };
            SampleJob {
                rig,
                bindings,
                time: req.time,
                play: req.play,
                interp: req.interp,
                output: &mut self.sampled[clip],
            }
            .run_with_cursors_on_checked_output(&mut self.cursors[clip])?;
        }
        for clip in references {
            let Ok(bindings) = &self.bindings[clip] else {
                continue;
            };
            SampleJob {
                rig,
                bindings,
                time: rig.clips[clip].start,
                play: PlayMode::Clamp,
                interp: req.interp,
                output: &mut self.references[clip],
            }
            .run()?;
        }
        let sampled = &self.sampled;
        let reference_poses = &self.references;
        let rest = &self.rest;
        let layers = req
            .clips
            .iter()
            .filter(|c| c.weight > 0.0)
            .map(|c| Layer::new(&sampled[c.clip], c.weight))
            .chain(req.layers.iter().filter(|l| l.weight > 0.0).map(|l| Layer {
                pose: &sampled[l.clip],
                weight: l.weight,
                mask: l.mask,
                additive: l.additive.is_some(),
                reference: match l.additive {
                    Some(AdditiveReference::ClipStart(c)) => Some(&reference_poses[c]),
                    Some(AdditiveReference::Rest) => Some(rest),
                    None => None,
                },
            }));
        // Every layer pose is one of this evaluator's own, all of `self.rest`'s shape (checked
        // above): only weights and masks need checking.
        validate_layers(rig, layers.clone(), false)?;
        blend_layers(
            layers,
            req.blend,
            &self.rest,
            &mut self.blended,
            &mut self.scratch,
        );
        if let Some(node) = req.root_motion {
            if node >= rig.nodes.len() {
                return Err(AnimError::RootMotionNode {
                    node,
                    nodes: rig.nodes.len(),
                });
            }
            let parent =
                crate::anim::parent_world(rig, &self.blended.locals, &self.blended.animated, node);
            crate::anim::remove_root_motion_in(
                &mut self.blended.locals[node],
                &rig.nodes[node].rest,
                &parent,
            );
            self.blended.animated[node] = true;
        }
        for solve in req.ik {
            solve.apply(rig, &mut self.blended)?;
        }

        let frame = &mut self.frame;
        frame.locals.copy_from_slice(&self.blended.locals);
        for (out, src) in frame
            .morph_weights
            .iter_mut()
            .zip(&self.blended.morph_weights)
            .filter(|(out, _)| !out.is_empty())
        {
            out.copy_from_slice(src);
        }
        WorldJob {
            rig,
            locals: &frame.locals,
            animated: &self.blended.animated,
            world: &mut frame.world,
        }
        .run()?;
        PaletteJob {
            rig,
            world: &frame.world,
            palettes: &mut frame.palettes,
        }
        .run()?;
        Ok(&self.frame)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::anim::test_rigs::chain;
    use crate::math::{rotation_distance, sclerp};
    use glam::{Quat, Vec3};

    #[test]
    fn single_clip_samples_keyframes_and_midpoints() {
        let rig = chain(3);
        let mut ev = Evaluator::new(&rig);
        let clips = [ClipWeight {
            clip: 0,
            weight: 1.0,
        }];
        let frame = ev.evaluate(&rig, &PoseRequest::new(&clips, 0.5)).unwrap();
        let expected = Quat::from_rotation_z(0.25);
        for j in 1..=3 {
            assert!(rotation_distance(frame.locals[j].rotation, expected) < 1e-5);
        }
        // Joint 3's world position: three links bent by 0.25 rad each about Z, then +2 in Z.
        let mut p = Vec3::new(0.0, 0.0, 2.0);
        let mut r = Quat::IDENTITY;
        for _ in 0..3 {
            p += r * Vec3::Y;
            r *= expected;
        }
        assert!(frame.world[3].w_axis.truncate().abs_diff_eq(p, 1e-5));
        // Palette = world × inverse bind: maps the rest position of joint 3 to its posed one.
        let rest_tip = Vec3::new(0.0, 3.0, 2.0);
        let moved = frame.palettes[0][2].matrix.transform_point3(rest_tip);
        assert!(moved.abs_diff_eq(p, 1e-5), "{moved} vs {p}");
        assert!(frame.palettes[0][2]
            .rigid
            .transform_point(rest_tip)
            .abs_diff_eq(p, 1e-5));
    }

    #[test]
    fn two_clip_sclerp_blend_equals_sclerp_of_sampled_locals() {
        let rig = chain(2);
        let mut ev = Evaluator::new(&rig);
        let t = 0.8;
        let w = [
            ClipWeight {
                clip: 0,
                weight: 0.25,
            },
            ClipWeight {
                clip: 1,
                weight: 0.75,
            },
        ];
        let blended = ev
            .evaluate(&rig, &PoseRequest::new(&w, t))
            .unwrap()
            .locals
            .clone();
        let a = ev.sampled_clip(0).unwrap().locals.clone();
        let b = ev.sampled_clip(1).unwrap().locals.clone();
        for n in 0..rig.nodes.len() {
            let dq = |x: &crate::scene::Trs| {
                DualQuat::from_rotation_translation(x.rotation, x.translation)
            };
            let expected = sclerp(dq(&a[n]), dq(&b[n]), 0.75);
            let got = dq(&blended[n]);
            assert!(rotation_distance(got.rotation(), expected.rotation()) < 1e-5);
            assert!(got.translation().abs_diff_eq(expected.translation(), 1e-5));
        }
        // DLB differs from ScLERP only slightly on these nearby poses, and stays rigid.
        let req = PoseRequest {
            blend: BlendMode::Dlb,
            ..PoseRequest::new(&w, t)
        };
        let dlb_frame = ev.evaluate(&rig, &req).unwrap();
        for e in &dlb_frame.palettes[0] {
            assert!(e.rigid.is_normalized());
            assert_eq!(e.scale_shear, glam::Mat3::IDENTITY);
        }
    }

    #[test]
    fn requests_are_validated() {
        let rig = chain(1);
        let mut ev = Evaluator::new(&rig);
        let bad_clip = [ClipWeight {
            clip: 7,
            weight: 1.0,
        }];
        assert_eq!(
            ev.evaluate(&rig, &PoseRequest::new(&bad_clip, 0.0))
                .unwrap_err(),
            AnimError::ClipOutOfRange { clip: 7, count: 2 }
        );
        for weight in [-1.0, f32::NAN, f32::INFINITY] {
            let w = [ClipWeight { clip: 0, weight }];
            assert!(matches!(
                ev.evaluate(&rig, &PoseRequest::new(&w, 0.0)),
                Err(AnimError::BadWeight { entry: 0, .. })
            ));
        }
        let ok = [ClipWeight {
            clip: 0,
            weight: 1.0,
        }];
        assert!(matches!(
            ev.evaluate(&rig, &PoseRequest::new(&ok, f32::NAN)),
            Err(AnimError::NonFiniteTime { .. })
        ));
        let other = chain(4);
        assert!(matches!(
            ev.evaluate(&other, &PoseRequest::new(&ok, 0.0)),
            Err(AnimError::BufferLength { .. })
        ));
    }

    #[test]
    fn masked_layers_leave_other_joints_as_the_base_clip() {
        let rig = chain(3);
        let mut ev = Evaluator::new(&rig);
        let base = [ClipWeight {
            clip: 0,
            weight: 1.0,
        }];
        let alone = ev
            .evaluate(&rig, &PoseRequest::new(&base, 0.6))
            .unwrap()
            .clone();
        // Clip 1 only below joint 2 (nodes 2 and 3).
        let mask = [0.0, 0.0, 1.0, 1.0];
        let layers = [ClipLayer {
            clip: 1,
            weight: 1.0,
            mask: Some(&mask),
            additive: None,
        }];
        let req = PoseRequest {
            layers: &layers,
            ..PoseRequest::new(&base, 0.6)
        };
        let masked = ev.evaluate(&rig, &req).unwrap().clone();
        for n in 0..2 {
            assert_eq!(masked.locals[n], alone.locals[n], "node {n}");
            assert_eq!(masked.world[n], alone.world[n], "node {n}");
        }
        let clip1 = ev.sampled_clip(1).unwrap().locals.clone();
        for (n, c) in clip1.iter().enumerate().skip(2) {
            assert_ne!(masked.locals[n], alone.locals[n], "node {n} moved");
            let expected = sclerp(
                DualQuat::from_rotation_translation(
                    alone.locals[n].rotation,
                    alone.locals[n].translation,
                ),
                DualQuat::from_rotation_translation(c.rotation, c.translation),
                0.5,
            );
            assert!(rotation_distance(masked.locals[n].rotation, expected.rotation()) < 1e-5);
        }
    }

    #[test]
    fn additive_layers_of_weight_zero_are_the_identity() {
        let rig = chain(3);
        let mut ev = Evaluator::new(&rig);
        let base = [ClipWeight {
            clip: 0,
            weight: 1.0,
        }];
        let alone = ev
            .evaluate(&rig, &PoseRequest::new(&base, 0.6))
            .unwrap()
            .clone();
        for reference in [AdditiveReference::Rest, AdditiveReference::ClipStart(1)] {
            let layers = [ClipLayer {
                clip: 1,
                weight: 0.0,
                mask: None,
                additive: Some(reference),
            }];
            let req = PoseRequest {
                layers: &layers,
                ..PoseRequest::new(&base, 0.6)
            };
            assert_eq!(*ev.evaluate(&rig, &req).unwrap(), alone, "{reference:?}");
            // Weight 1 against the clip's own start adds clip 1's motion since then.
            let layers = [ClipLayer {
                weight: 1.0,
                ..layers[0]
            }];
            let req = PoseRequest {
                layers: &layers,
                ..PoseRequest::new(&base, 0.6)
            };
            assert_ne!(ev.evaluate(&rig, &req).unwrap().locals, alone.locals);
        }
        // A bad reference clip is reported.
        let layers = [ClipLayer {
            clip: 1,
            weight: 1.0,
            mask: None,
            additive: Some(AdditiveReference::ClipStart(9)),
        }];
        let req = PoseRequest {
            layers: &layers,
            ..PoseRequest::new(&base, 0.6)
        };
        assert!(matches!(
            ev.evaluate(&rig, &req),
            Err(AnimError::ClipOutOfRange { clip: 9, .. })
        ));
    }

    #[test]
    fn zero_weights_give_rest_pose() {
        let rig = chain(2);
        let mut ev = Evaluator::new(&rig);
        let w = [ClipWeight {
            clip: 0,
            weight: 0.0,
        }];
        let frame = ev.evaluate(&rig, &PoseRequest::new(&w, 0.7)).unwrap();
        assert_eq!(frame.locals, rig.rest_pose());
        let frame = ev.evaluate(&rig, &PoseRequest::new(&[], 0.7)).unwrap();
        assert_eq!(frame.locals, rig.rest_pose());
    }

    /// A [`chain`] of 11 joints (two groups of four and a tail) with random LINEAR keys:
    /// rotations (some pairs antipodal, so the slerp takes its short way), translations on
    /// every joint, a scale on one (a non-rigid palette entry: the polar split) and a STEP
    /// rotation on another (the one-channel path between four-lane groups).
    fn random_rig(seed: u64) -> Rig {
        use crate::anim::test_rigs::channel;
        use crate::scene::{Interpolation, Property};
        let mut rng = crate::test_rng::Xorshift::new(seed);
        let mut rig = chain(11);
        let times = [0.0, 0.4, 0.7, 1.0];
        for c in 0..2 {
            let mut channels = Vec::new();
            for j in 1..=11 {
                let mut rotations = Vec::new();
                for k in 0..times.len() {
                    let q = Quat::from_xyzw(rng.signed(), rng.signed(), rng.signed(), rng.signed())
                        .normalize();
                    let q = if k % 2 == 1 && j % 3 == 0 { -q } else { q };
                    rotations.extend(q.to_array());
                }
                let interpolation = if j == 6 {
                    Interpolation::Step
                } else {
                    Interpolation::Linear
                };
                channels.push(channel(
                    j,
                    Property::Rotation,
                    interpolation,
                    &times,
                    &rotations,
                ));
                let translations: Vec<f32> = (0..times.len() * 3).map(|_| rng.signed()).collect();
                channels.push(channel(
                    j,
                    Property::Translation,
                    Interpolation::Linear,
                    &times,
                    &translations,
                ));
            }
            let scales: Vec<f32> = (0..times.len() * 3).map(|_| 0.5 + rng.unit()).collect();
            channels.push(channel(
                4,
                Property::Scale,
                Interpolation::Linear,
                &times,
                &scales,
            ));
            rig.clips[c] = crate::anim::test_rigs::clip(channels);
        }
        rig
    }

    /// Every bit of a frame: locals, world matrices and palette entries.
    fn frame_bits(frame: &FramePose) -> Vec<u32> {
        let mut bits = Vec::new();
        for l in &frame.locals {
            bits.extend(crate::anim::test_rigs::trs_bits(l));
        }
        for w in &frame.world {
            bits.extend(w.to_cols_array().map(f32::to_bits));
        }
        for e in frame.palettes.iter().flatten() {
            bits.extend(crate::anim::test_rigs::palette_entry_bits(e));
        }
        bits
    }

    #[test]
    fn passes_give_the_same_bits_on_every_isa() {
        // The AVX2 build of the passes (`lanes::wide`) against the baseline build, frame for
        // frame: DLB, ScLERP at equal weights (its four-lane closed form) and at 0.3/0.7,
        // forward playback with cursors and seeks, over three random rigs.
        use crate::anim::lanes::{with_isa, PassIsa};
        if PassIsa::current() == PassIsa::Baseline {
            eprintln!("AVX2 is not in use here: the baseline build is compared with itself");
        }
        for seed in [
            0x2545_f491_4f6c_dd1d_u64,
            0x9e37_79b9_7f4a_7c15,
            0xd1b5_4a32_d192_ed03,
        ] {
            let rig = random_rig(seed);
            let mut baseline = Evaluator::new(&rig);
            let mut wide = Evaluator::new(&rig);
            for (blend, wb) in [
                (BlendMode::Dlb, 0.5),
                (BlendMode::Sclerp, 0.5),
                (BlendMode::Sclerp, 0.7),
            ] {
                let clips = [
                    ClipWeight {
                        clip: 0,
                        weight: 1.0 - wb,
                    },
                    ClipWeight {
                        clip: 1,
                        weight: wb,
                    },
                ];
                for step in 0..40 {
                    // Forward, then a jump back (a seek) half-way.
                    let time = if step < 20 {
                        step as f32 * 0.05
                    } else {
                        (step - 20) as f32 * 0.045
                    };
                    let req = PoseRequest {
                        blend,
                        ..PoseRequest::new(&clips, time)
                    };
                    let a = frame_bits(
                        with_isa(PassIsa::Baseline, || baseline.evaluate(&rig, &req)).unwrap(),
                    );
                    let b =
                        frame_bits(with_isa(PassIsa::Avx2, || wide.evaluate(&rig, &req)).unwrap());
                    assert!(
                        a == b,
                        "seed {seed:#x}, {blend:?} at w_b {wb}, time {time}: bits differ"
                    );
                }
            }
        }
    }
}
