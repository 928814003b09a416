//! Baking: a pose request (clips, weights, modes, IK) evaluated at a fixed rate into
//! keyframe tracks, optionally reduced within a world-space tolerance, and written into a
//! copy of the source glTF as one new animation.
//!
//! ```text
//!  PoseRequest, frame times ──▶ bake_clip ──▶ BakedClip (one value per frame per track,
//!                                  │           the live world pose of every frame)
//!                                  ▼
//!                     BakedClip::reduce(tolerance) ── drops keys while every node's world
//!                                  │                  transform stays within tolerance
//!                                  ▼
//!            write_baked(source bytes, …) ──▶ the source document with accessors, buffer
//!                                             views and one animation appended
//! ```
//!
//! Tracks: one per node and property (translation, rotation, scale, morph weights) whose
//! value differs from the node's rest value at some frame. A property that moves is written
//! LINEAR (rotations slerped, signs kept continuous); a property that is constant over the
//! whole bake is one STEP key. Playing the written clip back gives the live pose exactly at
//! every key (the values are the evaluator's own f32 locals).

mod error;
mod gltf;
mod reduce;

use glam::{Mat4, Quat, Vec3};

use crate::anim::{Evaluator, PoseRequest};
use crate::scene::{Property, Rig, Trs};

pub use error::BakeError;
pub use gltf::{write_baked, BakeTarget, BakedFile};
pub use reduce::{ReductionReport, Tolerance};

/// One baked property of one node.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// The node (rig index).
    pub node: usize,
    /// The property.
    pub property: Property,
    /// Numbers per value: 3, 4 (rotation, x y z w) or the node's morph target count.
    pub components: usize,
    /// One value per frame of [`BakedClip::times`], flat.
    pub values: Vec<f32>,
    /// The frames kept as keys, increasing; a single key means the property is constant
    /// (written STEP). All frames until [`BakedClip::reduce`] drops some.
    pub keys: Vec<usize>,
}

impl Track {
    /// The value at frame `f`.
    #[must_use]
    pub fn value(&self, f: usize) -> &[f32] {
        &self.values[f * self.components..(f + 1) * self.components]
    }

    /// Whether the track is written STEP (one key).
    #[must_use]
    pub fn is_constant(&self) -> bool {
        self.keys.len() == 1
    }
}

/// A request evaluated at a list of times.
#[derive(Clone, Debug, PartialEq)]
pub struct BakedClip {
    /// Frame times in seconds, strictly increasing.
    pub times: Vec<f32>,
    /// The baked tracks, in node order, then translation, rotation, scale, weights.
    pub tracks: Vec<Track>,
    /// The live world matrix of every node at every frame (`world[frame][node]`): the
    /// reference the reduction keeps to.
    pub world: Vec<Vec<Mat4>>,
}

/// Evaluates `request` (its `time` is ignored) at each of `times` and collects the tracks.
///
/// # Errors
/// [`BakeError::Times`] when `times` is empty or not finite and strictly increasing;
/// [`BakeError::Anim`] when an evaluation fails.
pub fn bake_clip(
    rig: &Rig,
    evaluator: &mut Evaluator,
    request: &PoseRequest,
    times: &[f32],
) -> Result<BakedClip, BakeError> {
    if times.is_empty()
        || times.iter().any(|t| !t.is_finite())
        || times.windows(2).any(|w| w[1] <= w[0])
    {
        return Err(BakeError::Times { count: times.len() });
    }
    let n = rig.nodes.len();
    let frames = times.len();
    let mut locals: Vec<Vec<Trs>> = Vec::with_capacity(frames);
    let mut weights: Vec<Vec<Vec<f32>>> = Vec::with_capacity(frames);
    let mut world = Vec::with_capacity(frames);
    let mut animated = vec![false; n];
    for &time in times {
        let frame = evaluator.evaluate(rig, &PoseRequest { time, ..*request })?;
        locals.push(frame.locals.clone());
        weights.push(frame.morph_weights.clone());
        world.push(frame.world.clone());
        for (a, &live) in animated.iter_mut().zip(&evaluator.local_pose().animated) {
            *a |= live;
        }
    }
    let rest_weights = crate::anim::LocalPose::rest(rig).morph_weights;
    let mut tracks = Vec::new();
    for (node, data) in rig.nodes.iter().enumerate() {
        let rest = data.rest;
        let first = tracks.len();
        let vec3 = |get: fn(&Trs) -> Vec3| -> Vec<f32> {
            locals
                .iter()
                .flat_map(|l| get(&l[node]).to_array())
                .collect()
        };
        let candidates = [
            (
                Property::Translation,
                3,
                vec3(|t| t.translation),
                rest.translation.to_array().to_vec(),
            ),
            (
                Property::Rotation,
                4,
                continuous_rotations(locals.iter().map(|l| l[node].rotation)),
                rest.rotation.to_array().to_vec(),
            ),
            (
                Property::Scale,
                3,
                vec3(|t| t.scale),
                rest.scale.to_array().to_vec(),
            ),
        ];
        for (property, components, values, rest_value) in candidates {
            push_track(&mut tracks, node, property, components, values, &rest_value);
        }
        let targets = rest_weights[node].len();
        if targets > 0 {
            let values: Vec<f32> = weights
                .iter()
                .flat_map(|w| w[node].iter().copied())
                .collect();
            push_track(
                &mut tracks,
                node,
                Property::Weights,
                targets,
                values,
                &rest_weights[node],
            );
        }
        // A node with a non-TRS rest matrix that the live pose animates must be animated
        // in the baked clip too, or playback would use the matrix instead of its TRS.
        if data.rest_matrix.is_some() && animated[node] && tracks.len() == first {
            let values = vec3(|t| t.translation);
            tracks.push(Track {
                node,
                property: Property::Translation,
                components: 3,
                keys: constant_or_all(&values, 3, frames),
                values,
            });
        }
    }
    Ok(BakedClip {
        times: times.to_vec(),
        tracks,
        world,
    })
}

/// Rotations as x y z w with each quaternion on the same side as the previous one (the
/// glTF sampler slerps the shorter arc either way; continuous signs keep the stored keys
/// readable and reduction's chords short), normalised in f32.
fn continuous_rotations(rotations: impl Iterator<Item = Quat>) -> Vec<f32> {
    let mut previous: Option<Quat> = None;
    let mut out = Vec::new();
    for q in rotations {
        let mut q = q.normalize();
        if previous.is_some_and(|p| p.dot(q) < 0.0) {
            q = -q;
        }
        previous = Some(q);
        out.extend(q.to_array());
    }
    out
}

/// Adds a track unless every frame's value equals the rest value.
fn push_track(
    tracks: &mut Vec<Track>,
    node: usize,
    property: Property,
    components: usize,
    values: Vec<f32>,
    rest: &[f32],
) {
    let frames = values.len() / components;
    let at_rest = values.chunks(components).all(|v| {
        let close = |sign: f32| {
            v.iter()
                .zip(rest)
                .all(|(a, b)| (sign * a - b).abs() <= 1e-7 * (1.0 + b.abs()))
        };
        // q and −q are the same rotation.
        close(1.0) || (property == Property::Rotation && close(-1.0))
    });
    if at_rest {
        return;
    }
    tracks.push(Track {
        node,
        property,
        components,
        keys: constant_or_all(&values, components, frames),
        values,
    });
}

/// `[0]` when every frame repeats the first value exactly, else every frame.
fn constant_or_all(values: &[f32], components: usize, frames: usize) -> Vec<usize> {
    let first = &values[..components];
    if values.chunks(components).all(|v| v == first) {
        vec![0]
    } else {
        (0..frames).collect()
    }
}

impl BakedClip {
    /// Keys over all tracks.
    #[must_use]
    pub fn key_count(&self) -> usize {
        self.tracks.iter().map(|t| t.keys.len()).sum()
    }
}
