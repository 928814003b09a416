//! Keyframe reduction with a hierarchical (world-space) error bound.
//!
//! ```text
//!  for each track (node order; translation, rotation, scale, weights):
//!      greedy: from the last kept key, drop the next key while, at every dropped frame,
//!              playback of the shortened track keeps every node of the track's subtree
//!              within tolerance of its live world transform (with all earlier tracks
//!              already reduced, so errors of parents and children are measured together)
//! ```
//!
//! The playback that is measured is the glTF sampler's own LINEAR rule (lerp; slerp of the
//! normalised keys, renormalised), so what the check sees is what a player computes.

use glam::{Mat4, Quat, Vec3};

use super::{BakedClip, Track};
use crate::scene::{Property, Rig, Trs};

/// How far the reduced clip may stray from the live pose, at every baked frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerance {
    /// Metres: the world position of every node.
    pub position: f32,
    /// Radians: the world orientation of every node, measured as the change of each world
    /// basis vector relative to its length (the angle, for small angles; scale changes
    /// count the same way).
    pub rotation: f32,
    /// Morph weights, absolute.
    pub weight: f32,
}

impl Default for Tolerance {
    /// 0.1 mm, 1e-4 rad (about 0.006°) and 1e-4 in weight.
    fn default() -> Self {
        Self {
            position: 1e-4,
            rotation: 1e-4,
            weight: 1e-4,
        }
    }
}

/// What a reduction did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ReductionReport {
    /// Keys over all tracks before.
    pub keys_before: usize,
    /// Keys over all tracks after.
    pub keys_after: usize,
    /// Worst world-position error over all nodes and frames, metres.
    pub worst_position: f32,
    /// Worst world-orientation error (see [`Tolerance::rotation`]), radians.
    pub worst_rotation: f32,
    /// Worst morph-weight error.
    pub worst_weight: f32,
}

/// The world-transform error of `got` against `reference`: position, basis.
fn world_error(got: &Mat4, reference: &Mat4) -> (f32, f32) {
    let position = (got.w_axis - reference.w_axis).truncate().length();
    let mut basis = 0.0f32;
    for (g, r) in [
        (got.x_axis, reference.x_axis),
        (got.y_axis, reference.y_axis),
        (got.z_axis, reference.z_axis),
    ] {
        let len = r.truncate().length().max(1e-12);
        basis = basis.max((g - r).truncate().length() / len);
    }
    (position, basis)
}

/// The value of `track` at frame `f` played back from keys `k0 ≤ f ≤ k1` (frame indices)
/// with the glTF LINEAR rule, into `out`.
fn interpolate(track: &Track, times: &[f32], k0: usize, k1: usize, f: usize, out: &mut [f32]) {
    if f == k0 || k0 == k1 {
        out.copy_from_slice(track.value(k0));
        return;
    }
    if f == k1 {
        out.copy_from_slice(track.value(k1));
        return;
    }
    let u = (times[f] - times[k0]) / (times[k1] - times[k0]);
    let (a, b) = (track.value(k0), track.value(k1));
    if track.property == Property::Rotation {
        let qa = Quat::from_slice(a).normalize();
        let qb = Quat::from_slice(b).normalize();
        out.copy_from_slice(&crate::anim::slerp(qa, qb, u).to_array());
    } else {
        for i in 0..out.len() {
            out[i] = a[i] + (b[i] - a[i]) * u;
        }
    }
}

fn set_property(trs: &mut Trs, property: Property, v: &[f32]) {
    match property {
        Property::Translation => trs.translation = Vec3::from_slice(v),
        // Playback normalises rotation keys at key times too.
        Property::Rotation => trs.rotation = Quat::from_slice(v).normalize(),
        Property::Scale => trs.scale = Vec3::from_slice(v),
        Property::Weights => {}
    }
}

struct State<'a> {
    rig: &'a Rig,
    times: &'a [f32],
    reference: &'a [Vec<Mat4>],
    /// Per node: does some track animate it (then its TRS is used, not a rest matrix).
    animated: Vec<bool>,
    /// Per node: itself and its descendants, in rig order.
    subtree: Vec<Vec<usize>>,
    locals: Vec<Vec<Trs>>,
    world: Vec<Vec<Mat4>>,
}

impl State<'_> {
    fn local_matrix(&self, node: usize, trs: &Trs) -> Mat4 {
        match self.rig.nodes[node].rest_matrix {
            Some(m) if !self.animated[node] => m,
            _ => trs.to_mat4(),
        }
    }

    /// World of `node`'s subtree at frame `f` with `node`'s local replaced by `local`, into
    /// `scratch` (one entry per subtree node); the worst errors against the reference.
    fn subtree_error(
        &self,
        node: usize,
        f: usize,
        local: &Trs,
        scratch: &mut Vec<Mat4>,
    ) -> (f32, f32) {
        scratch.clear();
        let sub = &self.subtree[node];
        let mut worst = (0.0f32, 0.0f32);
        for (i, &m) in sub.iter().enumerate() {
            let trs = if m == node { local } else { &self.locals[f][m] };
            let parent =
                self.rig.nodes[m]
                    .parent
                    .map(|p| match sub[..i].iter().position(|&s| s == p) {
                        Some(j) => scratch[j],
                        None => self.world[f][p],
                    });
            let local_m = self.local_matrix(m, trs);
            let w = parent.map_or(local_m, |p| p * local_m);
            let (pe, re) = world_error(&w, &self.reference[f][m]);
            worst = (worst.0.max(pe), worst.1.max(re));
            scratch.push(w);
        }
        worst
    }

    fn recompute_subtree(&mut self, node: usize) {
        for f in 0..self.times.len() {
            for i in 0..self.subtree[node].len() {
                let m = self.subtree[node][i];
                let local = self.local_matrix(m, &self.locals[f][m]);
                self.world[f][m] = match self.rig.nodes[m].parent {
                    Some(p) => self.world[f][p] * local,
                    None => local,
                };
            }
        }
    }
}

impl BakedClip {
    /// Drops keys (never the first or last frame of a moving track) while every node's
    /// world transform and every morph weight stays within `tolerance` of the live pose
    /// at every baked frame. Returns key counts and the worst errors after reduction.
    pub fn reduce(&mut self, rig: &Rig, tolerance: Tolerance) -> ReductionReport {
        let keys_before = self.key_count();
        let frames = self.times.len();
        let n = rig.nodes.len();
        let mut animated = vec![false; n];
        for t in &self.tracks {
            animated[t.node] = true;
        }
        let mut subtree: Vec<Vec<usize>> = (0..n).map(|i| vec![i]).collect();
        for m in 0..n {
            let mut p = rig.nodes[m].parent;
            while let Some(q) = p {
                subtree[q].push(m);
                p = rig.nodes[q].parent;
            }
        }
        for s in &mut subtree {
            s.sort_unstable();
        }
        let mut locals = vec![rig.rest_pose(); frames];
        for t in &self.tracks {
            for (f, l) in locals.iter_mut().enumerate() {
                set_property(&mut l[t.node], t.property, t.value(f));
            }
        }
        let mut state = State {
            rig,
            times: &self.times,
            reference: &self.world,
            animated,
            subtree,
            locals,
            world: vec![vec![Mat4::IDENTITY; n]; frames],
        };
        for root in (0..n).filter(|&i| rig.nodes[i].parent.is_none()) {
            state.recompute_subtree(root);
        }

        let mut scratch = Vec::new();
        let mut value = Vec::new();
        let mut worst_weight = 0.0f32;
        for track in &mut self.tracks {
            if track.keys.len() <= 2 {
                continue;
            }
            value.resize(track.components, 0.0);
            let mut kept = vec![0usize];
            let mut last = 0usize;
            for i in 1..frames - 1 {
                // Can frame i go, playing frames last..=i+1 from keys last and i + 1?
                let ok = (last + 1..=i).all(|f| {
                    interpolate(track, state.times, last, i + 1, f, &mut value);
                    if track.property == Property::Weights {
                        track
                            .value(f)
                            .iter()
                            .zip(&value)
                            .all(|(a, b)| (a - b).abs() <= tolerance.weight)
                    } else {
                        let mut local = state.locals[f][track.node];
                        set_property(&mut local, track.property, &value);
                        let (pe, re) = state.subtree_error(track.node, f, &local, &mut scratch);
                        pe <= tolerance.position && re <= tolerance.rotation
                    }
                });
                if !ok {
                    kept.push(i);
                    last = i;
                }
            }
            kept.push(frames - 1);
            track.keys = kept;
            // Commit the reduced track to the state.
            let keys = &track.keys;
            for w in keys.windows(2) {
                for f in w[0]..=w[1] {
                    interpolate(track, state.times, w[0], w[1], f, &mut value);
                    if track.property == Property::Weights {
                        for (a, b) in track.value(f).iter().zip(&value) {
                            worst_weight = worst_weight.max((a - b).abs());
                        }
                    } else {
                        set_property(&mut state.locals[f][track.node], track.property, &value);
                    }
                }
            }
            if track.property != Property::Weights {
                state.recompute_subtree(track.node);
            }
        }
        let mut report = ReductionReport {
            keys_before,
            keys_after: self.key_count(),
            worst_weight,
            ..ReductionReport::default()
        };
        for f in 0..frames {
            for m in 0..n {
                let (pe, re) = world_error(&state.world[f][m], &self.world[f][m]);
                report.worst_position = report.worst_position.max(pe);
                report.worst_rotation = report.worst_rotation.max(re);
            }
        }
        report
    }
}
