//! Root motion: the horizontal travel (translation in X and Z, yaw about +Y) of one node,
//! measured in world space, taken out of playback and handed to the caller as a trajectory.
//!
//! ```text
//!  world:        W = P · local,  P = the parent's world transform (this frame)
//!  blended pose ──▶ root: M(t) = T(x − x_rest, z − z_rest) · Ry(yaw − yaw_rest)
//!                   (x, z, yaw of W; x_rest, z_rest, yaw_rest of P · rest)
//!                   in place: world x, z ← rest; world rotation ← Ry(yaw_rest − yaw) · it,
//!                   mapped back through P⁻¹ to the local transform
//!  trajectory:     A(t) = L^n · M(τ),  L = M(end) · M(start)⁻¹,  n = completed loops
//! ```
//!
//! "Horizontal" is the world's: glTF's up is +Y, and skeletons often sit under rotated
//! nodes (a Z-up export's −90° about X), where the parent's X–Z plane is not the ground.
//! Height (world Y) and the swing part of the rotation (pitch, roll) stay in the pose. A looping
//! request accumulates: each completed loop adds the clip's start-to-end motion `L`, so a
//! walk keeps walking instead of jumping back every cycle. The loop period is that of the
//! first clip in play (a blend of clips of one length, as locomotion sets are, is exact).

use glam::{Mat4, Quat, Vec2, Vec3};

use crate::anim::{map_time, AnimError, Evaluator, PlayMode, PoseRequest};
use crate::scene::{Rig, Trs};

/// A rigid motion of the horizontal plane: a yaw about +Y, then a translation in X and Z.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlanarMotion {
    /// Translation along X, metres.
    pub x: f32,
    /// Translation along Z, metres.
    pub z: f32,
    /// Rotation about +Y, radians (not wrapped: turns accumulate).
    pub yaw: f32,
}

/// The yaw of a rotation about +Y: the twist part of its swing-twist decomposition,
/// `2 atan2(y, w)`.
#[must_use]
pub fn yaw_of(q: Quat) -> f32 {
    2.0 * q.y.atan2(q.w)
}

/// Rotates `(x, z)` by `yaw` about +Y (`x' = x cos + z sin`, `z' = −x sin + z cos`).
fn rotate(yaw: f32, v: Vec2) -> Vec2 {
    let (s, c) = yaw.sin_cos();
    Vec2::new(v.x * c + v.y * s, -v.x * s + v.y * c)
}

impl PlanarMotion {
    /// No motion.
    pub const IDENTITY: Self = Self {
        x: 0.0,
        z: 0.0,
        yaw: 0.0,
    };

    /// `self · other`: `other` first, then `self`.
    #[must_use]
    pub fn then(self, other: Self) -> Self {
        let p = Vec2::new(self.x, self.z) + rotate(self.yaw, Vec2::new(other.x, other.z));
        Self {
            x: p.x,
            z: p.y,
            yaw: self.yaw + other.yaw,
        }
    }

    /// The inverse motion.
    #[must_use]
    pub fn inverse(self) -> Self {
        let p = rotate(-self.yaw, Vec2::new(-self.x, -self.z));
        Self {
            x: p.x,
            z: p.y,
            yaw: -self.yaw,
        }
    }

    /// The motion taken out of `pose` by [`remove_root_motion`] (relative to `rest`), as the
    /// motion of a frame at the rest place: `T(x − x_rest, z − z_rest) · Ry(yaw − yaw_rest)`
    /// (the travel of the node from its rest place, then its turn about itself).
    #[must_use]
    pub fn removed_from(pose: &Trs, rest: &Trs) -> Self {
        Self {
            x: pose.translation.x - rest.translation.x,
            z: pose.translation.z - rest.translation.z,
            yaw: yaw_of(pose.rotation) - yaw_of(rest.rotation),
        }
    }

    /// [`PlanarMotion::removed_from`] measured in world space under the parent world
    /// transform `parent` (see [`remove_root_motion_in`]).
    #[must_use]
    pub fn removed_from_in(pose: &Trs, rest: &Trs, parent: &Mat4) -> Self {
        Self::removed_from(&world_of(pose, parent), &world_of(rest, parent))
    }

    /// `self` applied `n` times.
    #[must_use]
    pub fn power(self, n: u32) -> Self {
        (0..n).fold(Self::IDENTITY, |acc, _| acc.then(self))
    }
}

/// Puts `pose` in place: X and Z translation back to the rest values and the yaw about +Y
/// back to the rest yaw, keeping height, pitch and roll.
pub fn remove_root_motion(pose: &mut Trs, rest: &Trs) {
    let yaw = yaw_of(pose.rotation) - yaw_of(rest.rotation);
    pose.rotation = (Quat::from_rotation_y(-yaw) * pose.rotation).normalize();
    pose.translation = Vec3::new(rest.translation.x, pose.translation.y, rest.translation.z);
}

/// The rotation part of a parent world transform (the polar rotation for a scaled one).
fn rotation_of(parent: &Mat4) -> Quat {
    crate::anim::PaletteEntry::from_matrix(*parent)
        .rigid
        .rotation()
}

/// `local` carried to world space under `parent`: translation and rotation (scale kept as
/// the local one; only translation and rotation enter the horizontal motion).
fn world_of(local: &Trs, parent: &Mat4) -> Trs {
    Trs {
        translation: parent.transform_point3(local.translation),
        rotation: (rotation_of(parent) * local.rotation).normalize(),
        scale: local.scale,
    }
}

/// Puts `pose` in place in world space under the parent world transform `parent`: the
/// world X and Z of its translation go back to those of `rest` under the same parent, and
/// its world yaw about +Y to the rest's world yaw, keeping world height, pitch and roll;
/// the result is mapped back to the parent's space. A singular `parent` (a zero scale)
/// leaves `pose` unchanged: nothing under it moves in the world anyway.
pub fn remove_root_motion_in(pose: &mut Trs, rest: &Trs, parent: &Mat4) {
    let inverse = parent.inverse();
    if !parent.determinant().is_normal() || !inverse.is_finite() {
        return;
    }
    let world = world_of(pose, parent);
    let rest_world = world_of(rest, parent);
    let pr = rotation_of(parent);
    let yaw = yaw_of(world.rotation) - yaw_of(rest_world.rotation);
    let rotation = Quat::from_rotation_y(-yaw) * world.rotation;
    pose.rotation = (pr.inverse() * rotation).normalize();
    pose.translation = inverse.transform_point3(Vec3::new(
        rest_world.translation.x,
        world.translation.y,
        rest_world.translation.z,
    ));
}

/// The world transform of `node`'s parent under `locals` (a node's `rest_matrix` where it
/// is not `animated`, as [`WorldJob`](crate::anim::WorldJob) does); identity for a root.
#[must_use]
pub fn parent_world(rig: &Rig, locals: &[Trs], animated: &[bool], node: usize) -> Mat4 {
    let mut m = Mat4::IDENTITY;
    let mut at = rig.nodes[node].parent;
    while let Some(p) = at {
        let local = match rig.nodes[p].rest_matrix {
            Some(r) if !animated.get(p).copied().unwrap_or(false) => r,
            _ => locals[p].to_mat4(),
        };
        m = local * m;
        at = rig.nodes[p].parent;
    }
    m
}

/// The accumulated root motion of `node` under `request` (its `time` and `root_motion`
/// ignored) at each of `times`: `A(t) = L^n · M(τ)` (see the module docs), with `n` the
/// number of loop boundaries crossed since the first clip's start for [`PlayMode::Loop`],
/// and 0 otherwise (clamped playback stops; ping-pong walks back).
///
/// # Errors
/// Any evaluation error; [`AnimError::RootMotionNode`] when `node` is outside the rig.
pub fn root_trajectory(
    rig: &Rig,
    evaluator: &mut Evaluator,
    request: &PoseRequest,
    node: usize,
    times: &[f32],
) -> Result<Vec<PlanarMotion>, AnimError> {
    if node >= rig.nodes.len() {
        return Err(AnimError::RootMotionNode {
            node,
            nodes: rig.nodes.len(),
        });
    }
    let rest = rig.nodes[node].rest;
    let base = PoseRequest {
        root_motion: None,
        ..*request
    };
    let mut at = |time: f32, play: PlayMode| -> Result<PlanarMotion, AnimError> {
        let frame = evaluator.evaluate(rig, &PoseRequest { time, play, ..base })?;
        let parent = rig.nodes[node]
            .parent
            .map_or(Mat4::IDENTITY, |p| frame.world[p]);
        Ok(PlanarMotion::removed_from_in(
            &frame.locals[node],
            &rest,
            &parent,
        ))
    };
    let period = request
        .clips
        .iter()
        .find(|c| c.weight > 0.0)
        .map(|c| (rig.clips[c.clip].start, rig.clips[c.clip].end));
    let lap = match (request.play, period) {
        (PlayMode::Loop, Some((start, end))) if end > start => {
            let l = at(end, PlayMode::Clamp)?.then(at(start, PlayMode::Clamp)?.inverse());
            Some((start, end - start, l))
        }
        _ => None,
    };
    let mut out = Vec::with_capacity(times.len());
    for &t in times {
        let m = at(t, request.play)?;
        out.push(match lap {
            Some((start, duration, l)) => {
                // Boundaries crossed: the same count `map_time` wraps by.
                let tau = map_time(start, start + duration, t, PlayMode::Loop);
                let laps = ((t - tau) / duration).round();
                if laps >= 0.0 {
                    l.power(laps as u32).then(m)
                } else {
                    l.inverse().power((-laps) as u32).then(m)
                }
            }
            None => m,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::anim::test_rigs::{chain, channel};
    use crate::anim::ClipWeight;
    use crate::scene::{Interpolation, Property};

    #[test]
    fn planar_motions_compose_and_invert() {
        let a = PlanarMotion {
            x: 1.0,
            z: -2.0,
            yaw: 0.7,
        };
        let b = PlanarMotion {
            x: 0.3,
            z: 0.5,
            yaw: -1.9,
        };
        let id = a.then(a.inverse());
        assert!(id.x.abs() < 1e-6 && id.z.abs() < 1e-6 && id.yaw.abs() < 1e-6);
        // Against 4×4 matrices: Ry then translate.
        let m = |p: PlanarMotion| {
            glam::Mat4::from_translation(Vec3::new(p.x, 0.0, p.z))
                * glam::Mat4::from_rotation_y(p.yaw)
        };
        assert!(m(a.then(b)).abs_diff_eq(m(a) * m(b), 1e-5));
    }

    #[test]
    fn in_place_keeps_height_pitch_and_roll() {
        let rest = Trs::IDENTITY;
        let swing = Quat::from_rotation_x(0.3);
        let mut pose = Trs {
            translation: Vec3::new(2.0, 0.9, -1.0),
            rotation: Quat::from_rotation_y(1.2) * swing,
            scale: Vec3::ONE,
        };
        let removed = PlanarMotion::removed_from(&pose, &rest);
        remove_root_motion(&mut pose, &rest);
        assert!(pose.translation.abs_diff_eq(Vec3::new(0.0, 0.9, 0.0), 1e-6));
        assert!(crate::math::rotation_distance(pose.rotation, swing) < 1e-5);
        assert!((removed.yaw - 1.2).abs() < 1e-5 && (removed.x - 2.0).abs() < 1e-6);
    }

    /// `chain(2)` plus a clip (index 2) moving joint 1 forward 0.6 m in X and turning it
    /// 90° about Y over one second.
    fn walker() -> Rig {
        let mut rig = chain(2);
        let q = Quat::from_rotation_y(std::f32::consts::FRAC_PI_2);
        let mut clip = crate::anim::test_rigs::clip(vec![
            channel(
                1,
                Property::Translation,
                Interpolation::Linear,
                &[0.0, 1.0],
                &[0.0, 1.0, 0.0, 0.6, 1.0, 0.0],
            ),
            channel(
                1,
                Property::Rotation,
                Interpolation::Linear,
                &[0.0, 1.0],
                &[0.0, 0.0, 0.0, 1.0, q.x, q.y, q.z, q.w],
            ),
        ]);
        clip.name = Some("walk".into());
        rig.clips.push(clip);
        rig
    }

    #[test]
    fn looping_accumulates_across_loop_boundaries() {
        let rig = walker();
        let mut ev = Evaluator::new(&rig);
        let clips = [ClipWeight {
            clip: 2,
            weight: 1.0,
        }];
        let req = PoseRequest {
            play: PlayMode::Loop,
            ..PoseRequest::new(&clips, 0.0)
        };
        let times: Vec<f32> = (0..=40).map(|k| k as f32 * 0.1).collect();
        let traj = root_trajectory(&rig, &mut ev, &req, 1, &times).unwrap();
        // Each loop: L = M(1) · M(0)⁻¹ = forward 0.6 then a quarter turn. Four loops
        // come back to the start, having turned a full circle.
        let lap = PlanarMotion::removed_from_in(
            &Trs {
                translation: Vec3::new(0.6, 1.0, 0.0),
                rotation: Quat::from_rotation_y(std::f32::consts::FRAC_PI_2),
                scale: Vec3::ONE,
            },
            &rig.nodes[1].rest,
            &rig.nodes[0].rest.to_mat4(),
        );
        for (k, t) in times.iter().enumerate() {
            let expected_yaw = t * std::f32::consts::FRAC_PI_2;
            assert!(
                (traj[k].yaw - expected_yaw).abs() < 1e-4,
                "t = {t}: yaw {}",
                traj[k].yaw
            );
        }
        let end = traj[40];
        assert!(
            end.x.abs() < 1e-4 && end.z.abs() < 1e-4,
            "four quarter-turn laps close the square: {end:?}"
        );
        let two = traj[20];
        let expected = lap.then(lap);
        assert!((two.x - expected.x).abs() < 1e-4 && (two.z - expected.z).abs() < 1e-4);
        // Continuous across each boundary: no jump between 0.9 → 1.0 → 1.1.
        for k in 1..=40 {
            let step = traj[k - 1].inverse().then(traj[k]);
            assert!(
                step.x.hypot(step.z) < 0.07,
                "jump at {}: {step:?}",
                times[k]
            );
        }
        // Clamped playback stops at the end.
        let req = PoseRequest::new(&clips, 0.0);
        let traj = root_trajectory(&rig, &mut ev, &req, 1, &times).unwrap();
        assert_eq!(traj[40], traj[10]);
    }

    /// `chain(2)` with its root turned −90° about X (a Z-up export: local Z is world up)
    /// and a clip (index 2) moving joint 1 0.6 m along X (world-horizontal), 0.2 m up its
    /// parent's Z (world height) and turning it 90° about that Z (world yaw) over 1 s.
    fn z_up_walker() -> Rig {
        let mut rig = chain(2);
        rig.nodes[0].rest.rotation = Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2);
        let q = Quat::from_rotation_z(std::f32::consts::FRAC_PI_2);
        rig.clips.push(crate::anim::test_rigs::clip(vec![
            channel(
                1,
                Property::Translation,
                Interpolation::Linear,
                &[0.0, 1.0],
                &[0.0, 1.0, 0.0, 0.6, 1.0, 0.2],
            ),
            channel(
                1,
                Property::Rotation,
                Interpolation::Linear,
                &[0.0, 1.0],
                &[0.0, 0.0, 0.0, 1.0, q.x, q.y, q.z, q.w],
            ),
        ]));
        rig
    }

    #[test]
    fn horizontal_is_measured_in_world_space_under_a_rotated_parent() {
        let rig = z_up_walker();
        let mut ev = Evaluator::new(&rig);
        let clips = [ClipWeight {
            clip: 2,
            weight: 1.0,
        }];
        let req = PoseRequest {
            root_motion: Some(1),
            ..PoseRequest::new(&clips, 1.0)
        };
        let frame = ev.evaluate(&rig, &req).unwrap();
        // Rest world place of joint 1: (0, 0, 2) + Rx(−90°)·(0, 1, 0) = (0, 0, 1). In place
        // it keeps world X and Z and rises with the 0.2 m of world height.
        let p = frame.world[1].w_axis.truncate();
        assert!(p.abs_diff_eq(Vec3::new(0.0, 0.2, 1.0), 1e-5), "{p}");
        let (_, world_rotation, _) = frame.world[1].to_scale_rotation_translation();
        // (Up to a whole turn: `q` and `−q` differ by 2π in `yaw_of`.)
        let yaw = yaw_of(world_rotation);
        assert!(
            yaw.sin().abs() < 1e-5 && yaw.cos() > 0.0,
            "{world_rotation}"
        );
        // The motion taken out: world travel 0.6 along X and a quarter turn about +Y.
        let traj = root_trajectory(&rig, &mut ev, &req, 1, &[0.0, 1.0]).unwrap();
        let expected = PlanarMotion {
            x: 0.6,
            z: 0.0,
            yaw: std::f32::consts::FRAC_PI_2,
        };
        let got = traj[0].inverse().then(traj[1]);
        assert!(
            (got.x - expected.x).abs() < 1e-5
                && (got.z - expected.z).abs() < 1e-5
                && (got.yaw - expected.yaw).abs() < 1e-5,
            "{got:?} vs {expected:?}"
        );
        // Height alone (no X travel, no turn) is no root motion.
        let mut rig = z_up_walker();
        rig.clips[2].channels.truncate(1);
        rig.clips[2].channels[0].values = vec![0.0, 1.0, 0.0, 0.0, 1.0, 0.2];
        let mut ev = Evaluator::new(&rig);
        let traj = root_trajectory(&rig, &mut ev, &req, 1, &[0.0, 0.5, 1.0]).unwrap();
        for m in traj {
            assert!(
                m.x.abs() < 1e-6 && m.z.abs() < 1e-6 && m.yaw.abs() < 1e-6,
                "{m:?}"
            );
        }
    }

    #[test]
    fn evaluator_plays_in_place() {
        let rig = walker();
        let mut ev = Evaluator::new(&rig);
        let clips = [ClipWeight {
            clip: 2,
            weight: 1.0,
        }];
        let req = PoseRequest {
            root_motion: Some(1),
            ..PoseRequest::new(&clips, 0.5)
        };
        let frame = ev.evaluate(&rig, &req).unwrap();
        // Joint 1 sits at its rest place under the root (0, 0, 2), facing forward.
        let p = frame.world[1].w_axis.truncate();
        assert!(p.abs_diff_eq(Vec3::new(0.0, 1.0, 2.0), 1e-6), "{p}");
        assert!(yaw_of(frame.locals[1].rotation).abs() < 1e-6);
    }
}
