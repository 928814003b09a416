//! Inverse kinematics on a blended local pose: a two-bone solver (arm, leg) and an aim
//! solver (head, eyes, turret), applied after blending and before the world pose.
//!
//! ```text
//!  blended LocalPose ──▶ TwoBoneIkJob / AimIkJob (in request order) ──▶ WorldJob
//!      joint world transforms from the pose ─▶ world-space correction Δ
//!      ─▶ joint-space correction Q⁻¹ Δ Q, weighted (slerp from identity)
//!      ─▶ local rotation · correction
//! ```
//!
//! Both jobs change local rotations only, so bone lengths never change. They solve in f64
//! from world transforms recomputed from the pose itself (no world buffer is needed). The
//! world-space correction becomes a joint-space one through the joint's world rotation;
//! that is exact when the joint's ancestors scale uniformly (any scale of the joint itself
//! is fine for the two-bone job; the aim job also wants the aimed joint's own scale
//! uniform), which is what rigs have in practice.

use glam::{DMat4, DQuat, DVec3, Vec3};

use crate::anim::{AnimError, LocalPose};
use crate::scene::Rig;

/// Lengths below this (metres) count as zero: a zero-length bone, a target on the joint.
const TINY: f64 = 1e-9;

/// What a two-bone solve needs: the chain, the target and the knobs. Plain data, so a
/// request can carry a list of them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TwoBoneIk {
    /// The first joint of the chain (shoulder, hip): rotated to aim the chain.
    pub start: usize,
    /// The middle joint (elbow, knee): rotated to set the chain's length. A descendant of
    /// `start`.
    pub mid: usize,
    /// The end effector (wrist, ankle): a descendant of `mid`. Only its position counts.
    pub end: usize,
    /// World-space position the end effector should reach.
    pub target: Vec3,
    /// World-space direction toward which the middle joint bends: after the solve it lies
    /// in the plane through the start joint spanned by the target direction and the pole,
    /// on the pole's side. `None` keeps the chain's current bend plane.
    pub pole: Option<Vec3>,
    /// Soft reach, in `[0, 1]`: when the target is farther than `soften × reach`, the
    /// chain stretches toward full extension smoothly (exponentially) instead of snapping
    /// straight, and never quite reaches it. 1 turns softening off.
    pub soften: f32,
    /// How much of the correction to apply, in `[0, 1]` (0 leaves the pose as it is).
    pub weight: f32,
}

impl TwoBoneIk {
    /// A solve with no pole, no softening and full weight.
    #[must_use]
    pub fn new(start: usize, mid: usize, end: usize, target: Vec3) -> Self {
        Self {
            start,
            mid,
            end,
            target,
            pole: None,
            soften: 1.0,
            weight: 1.0,
        }
    }
}

/// What an aim solve needs: one joint turned so that a ray fixed to it passes through a
/// target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AimIk {
    /// The aimed joint.
    pub joint: usize,
    /// World-space point to aim at.
    pub target: Vec3,
    /// The aiming direction in the joint's space (nonzero; normalised by the job).
    pub forward: Vec3,
    /// Where the ray starts in the joint's space (eyes in front of the head joint, a
    /// barrel's axis off the turret's pivot). The ray `offset + s · forward` is made to
    /// pass through the target whenever the target lies outside the sphere through the
    /// offset; inside it, forward is made to point at the target as closely as possible.
    pub offset: Vec3,
    /// The joint-space axis that should point toward `pole` (only read with a pole).
    pub up: Vec3,
    /// World-space direction the `up` axis turns toward, by a twist about the aim line
    /// (which keeps the aim). `None` leaves the twist to the shortest-arc rotation.
    pub pole: Option<Vec3>,
    /// How much of the correction to apply, in `[0, 1]`.
    pub weight: f32,
}

impl AimIk {
    /// Aims `forward` of `joint` at `target`: no offset, no pole, full weight.
    #[must_use]
    pub fn new(joint: usize, target: Vec3, forward: Vec3) -> Self {
        Self {
            joint,
            target,
            forward,
            offset: Vec3::ZERO,
            up: Vec3::Y,
            pole: None,
            weight: 1.0,
        }
    }
}

/// One IK solve of a [`PoseRequest`](crate::anim::PoseRequest).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum IkSolve {
    /// A two-bone chain.
    TwoBone(TwoBoneIk),
    /// An aimed joint.
    Aim(AimIk),
}

impl IkSolve {
    /// Runs the matching job on `pose`.
    pub fn apply(&self, rig: &Rig, pose: &mut LocalPose) -> Result<(), AnimError> {
        match *self {
            IkSolve::TwoBone(solve) => TwoBoneIkJob {
                rig,
                solve,
                pose,
                reached: None,
            }
            .run(),
            IkSolve::Aim(solve) => AimIkJob { rig, solve, pose }.run(),
        }
    }
}

/// Solves a two-bone chain on a caller-owned pose: the middle joint's rotation sets the
/// start-to-end distance (law of cosines), the start joint's rotation turns the chain onto
/// the target and, with a pole, twists the bend plane toward it.
///
/// The distance is clamped to what the chain can span, `[|l₁ − l₂|, l₁ + l₂]`: an
/// unreachable target gives the straight chain pointing at it, a target too close the
/// folded chain. Zero-length bones skip the bend and only aim; a target on the start joint
/// leaves the pose alone. The result is always finite.
pub struct TwoBoneIkJob<'a> {
    /// The rig.
    pub rig: &'a Rig,
    /// The chain, target and knobs.
    pub solve: TwoBoneIk,
    /// The pose, read and updated in place (the start and middle joints' rotations change
    /// and both are marked animated).
    pub pose: &'a mut LocalPose,
    /// Set to whether the end effector reaches the target (within `1e-5 ×` the chain's
    /// reach, at full weight).
    pub reached: Option<&'a mut bool>,
}

impl TwoBoneIkJob<'_> {
    /// Checks the pose against the rig, that the joints exist and form a chain (`start`
    /// an ancestor of `mid`, `mid` an ancestor of `end`), that target and pole are finite,
    /// and that `soften` and `weight` lie in `[0, 1]`.
    pub fn validate(&self) -> Result<(), AnimError> {
        let s = &self.solve;
        self.pose.validate_for(self.rig, "two-bone IK pose")?;
        for joint in [s.start, s.mid, s.end] {
            check_joint(self.rig, joint)?;
        }
        if !is_ancestor(self.rig, s.start, s.mid) || !is_ancestor(self.rig, s.mid, s.end) {
            return Err(AnimError::IkChain {
                start: s.start,
                mid: s.mid,
                end: s.end,
            });
        }
        check_vec("two-bone IK target", s.target)?;
        if let Some(pole) = s.pole {
            check_vec("two-bone IK pole", pole)?;
        }
        check_unit("two-bone IK soften", s.soften)?;
        check_unit("two-bone IK weight", s.weight)
    }

    /// Validates, then solves.
    pub fn run(&mut self) -> Result<(), AnimError> {
        self.validate()?;
        let s = self.solve;
        let rig = self.rig;
        let wa = world_of(rig, self.pose, s.start);
        let wb = world_of(rig, self.pose, s.mid);
        let wc = world_of(rig, self.pose, s.end);
        let (a, b, c) = (position(&wa), position(&wb), position(&wc));
        let target = s.target.as_dvec3();
        let (l1, l2) = ((b - a).length(), (c - b).length());
        let reach = l1 + l2;
        let to_target = target - a;
        let d = to_target.length();
        if d <= TINY || reach <= TINY {
            if let Some(r) = self.reached.as_deref_mut() {
                *r = (c - target).length() <= 1e-5 * reach.max(TINY);
            }
            return Ok(());
        }
        let dir = to_target / d;
        let mut goal = d;
        let soften = f64::from(s.soften);
        if soften < 1.0 && d > soften * reach {
            let hard = soften * reach;
            let soft = reach - hard;
            goal = hard + soft * (1.0 - (-(d - hard) / soft).exp());
        }
        let goal = goal.clamp((l1 - l2).abs(), reach);

        // 1. Bend at the middle joint so that |c − a| = goal.
        let mut bend = DQuat::IDENTITY;
        if l1 > TINY && l2 > TINY {
            let u = (a - b) / l1;
            let v = (c - b) / l2;
            let cos_goal = ((l1 * l1 + l2 * l2 - goal * goal) / (2.0 * l1 * l2)).clamp(-1.0, 1.0);
            // atan2 keeps the current angle accurate near 0 and π, where acos is not.
            let mut axis = u.cross(v);
            let angle = cos_goal.acos() - axis.length().atan2(u.dot(v));
            // Rotating v about u × v by a positive angle opens the joint.
            if axis.length() <= 1e-9 {
                // Straight or folded: bend toward the pole, else in any plane.
                let side = s.pole.map_or(DVec3::ZERO, Vec3::as_dvec3);
                axis = u.cross(side);
                if axis.length() <= 1e-9 {
                    axis = u.any_orthonormal_vector();
                }
                // Opening from folded, or closing from straight, both work about any axis
                // normal to the bone; the sign of the angle handles which.
            }
            bend = DQuat::from_axis_angle(axis.normalize(), angle);
        }
        let c1 = b + bend * (c - b);

        // 2. Turn the chain at the start joint onto the target direction.
        let ac = c1 - a;
        let mut turn = if ac.length() > TINY {
            DQuat::from_rotation_arc(ac.normalize(), dir)
        } else {
            DQuat::IDENTITY
        };
        // 3. Twist about the target direction so the middle joint faces the pole.
        if let Some(pole) = s.pole {
            let mid = turn * (b - a);
            if let Some(twist) = twist_toward(dir, mid, pole.as_dvec3()) {
                turn = twist * turn;
            }
        }

        let w = f64::from(s.weight);
        let bend = DQuat::IDENTITY.slerp(bend, w);
        let turn = DQuat::IDENTITY.slerp(turn, w);
        if let Some(r) = self.reached.as_deref_mut() {
            let end = a + turn * (b - a) + turn * bend * (c - b);
            *r = (end - target).length() <= 1e-5 * reach;
        }
        apply_correction(self.pose, s.mid, &wb, bend);
        apply_correction(self.pose, s.start, &wa, turn);
        Ok(())
    }
}

/// Turns one joint so that the ray `offset + s · forward`, fixed in the joint's space,
/// passes through a world-space target; with a pole, then twists about the aim line so the
/// `up` axis faces the pole. Only the joint's rotation changes.
pub struct AimIkJob<'a> {
    /// The rig.
    pub rig: &'a Rig,
    /// The joint, target, axes and weight.
    pub solve: AimIk,
    /// The pose, read and updated in place (the joint is marked animated).
    pub pose: &'a mut LocalPose,
}

impl AimIkJob<'_> {
    /// Checks the pose against the rig, that the joint exists, that target, offset and
    /// pole are finite, that `forward` (and `up`, with a pole) are finite and nonzero, and
    /// that `weight` lies in `[0, 1]`.
    pub fn validate(&self) -> Result<(), AnimError> {
        let s = &self.solve;
        self.pose.validate_for(self.rig, "aim IK pose")?;
        check_joint(self.rig, s.joint)?;
        check_vec("aim IK target", s.target)?;
        check_vec("aim IK offset", s.offset)?;
        check_axis("aim IK forward axis", s.forward)?;
        if let Some(pole) = s.pole {
            check_vec("aim IK pole", pole)?;
            check_axis("aim IK up axis", s.up)?;
        }
        check_unit("aim IK weight", s.weight)
    }

    /// Validates, then solves.
    pub fn run(&mut self) -> Result<(), AnimError> {
        self.validate()?;
        let s = self.solve;
        let world = world_of(self.rig, self.pose, s.joint);
        let inverse = world.inverse();
        let target = inverse.transform_point3(s.target.as_dvec3());
        let distance = target.length();
        if !distance.is_finite() || distance <= TINY {
            return Ok(());
        }
        let forward = s.forward.as_dvec3().normalize();
        let offset = s.offset.as_dvec3();
        // The point of the ray at the target's distance from the joint: |o + s f| = |t|.
        let along = offset.dot(forward);
        let disc = along * along - offset.length_squared() + distance * distance;
        let on_ray = if disc >= 0.0 {
            offset + forward * (disc.sqrt() - along)
        } else {
            offset - forward * along
        };
        let mut turn = if on_ray.length() > TINY {
            DQuat::from_rotation_arc(on_ray.normalize(), target / distance)
        } else {
            DQuat::from_rotation_arc(forward, target / distance)
        };
        if let Some(pole) = s.pole {
            let pole = inverse.transform_vector3(pole.as_dvec3());
            let up = turn * s.up.as_dvec3();
            if let Some(twist) = twist_toward(target / distance, up, pole) {
                turn = twist * turn;
            }
        }
        let turn = DQuat::IDENTITY.slerp(turn, f64::from(s.weight));
        // `turn` is already in the joint's space: right-multiply it into the local rotation.
        let local = &mut self.pose.locals[s.joint];
        local.rotation = (local.rotation.as_dquat() * turn).normalize().as_quat();
        self.pose.animated[s.joint] = true;
        Ok(())
    }
}

/// The rotation about unit `axis` that turns `v`'s component normal to the axis onto
/// `toward`'s; `None` when either component is (nearly) zero.
fn twist_toward(axis: DVec3, v: DVec3, toward: DVec3) -> Option<DQuat> {
    let vp = v - axis * v.dot(axis);
    let tp = toward - axis * toward.dot(axis);
    if vp.length() <= 1e-9 || tp.length() <= 1e-9 {
        return None;
    }
    let angle = vp.cross(tp).dot(axis).atan2(vp.dot(tp));
    Some(DQuat::from_axis_angle(axis, angle))
}

/// Right-multiplies a world-space rotation `delta` about the joint's origin into the
/// joint's local rotation: `local · (Q⁻¹ Δ Q)` with `Q` the joint's world rotation.
fn apply_correction(pose: &mut LocalPose, joint: usize, world: &DMat4, delta: DQuat) {
    let q = world_rotation(world);
    let correction = q.inverse() * delta * q;
    let local = &mut pose.locals[joint];
    local.rotation = (local.rotation.as_dquat() * correction)
        .normalize()
        .as_quat();
    pose.animated[joint] = true;
}

/// The rotation of a world matrix, from its normalised columns (exact for rotation times
/// scale along its own axes; the identity for a degenerate matrix).
fn world_rotation(m: &DMat4) -> DQuat {
    let cols = [
        m.x_axis.truncate(),
        m.y_axis.truncate(),
        m.z_axis.truncate(),
    ];
    if cols.iter().any(|c| c.length() <= 1e-12) {
        return DQuat::IDENTITY;
    }
    let mut r = glam::DMat3::from_cols(
        cols[0].normalize(),
        cols[1].normalize(),
        cols[2].normalize(),
    );
    if r.determinant() < 0.0 {
        r = -r;
    }
    let q = DQuat::from_mat3(&r);
    if q.is_finite() && q.length() > 0.0 {
        q.normalize()
    } else {
        DQuat::IDENTITY
    }
}

fn position(m: &DMat4) -> DVec3 {
    m.w_axis.truncate()
}

/// A node's local matrix as [`WorldJob`](crate::anim::WorldJob) takes it.
fn local_matrix(rig: &Rig, pose: &LocalPose, node: usize) -> DMat4 {
    match rig.nodes[node].rest_matrix {
        Some(m) if !pose.animated[node] => m.as_dmat4(),
        _ => {
            let t = &pose.locals[node];
            DMat4::from_scale_rotation_translation(
                t.scale.as_dvec3(),
                t.rotation.as_dquat(),
                t.translation.as_dvec3(),
            )
        }
    }
}

/// A node's world matrix from the pose, walking up to its root.
fn world_of(rig: &Rig, pose: &LocalPose, node: usize) -> DMat4 {
    let mut m = local_matrix(rig, pose, node);
    let mut parent = rig.nodes[node].parent;
    while let Some(p) = parent {
        m = local_matrix(rig, pose, p) * m;
        parent = rig.nodes[p].parent;
    }
    m
}

/// Whether `ancestor` is a strict ancestor of `node`.
fn is_ancestor(rig: &Rig, ancestor: usize, node: usize) -> bool {
    let mut parent = rig.nodes[node].parent;
    // Parents precede children, so this walk ends; the bound guards malformed rigs.
    for _ in 0..rig.nodes.len() {
        match parent {
            Some(p) if p == ancestor => return true,
            Some(p) => parent = rig.nodes.get(p).and_then(|n| n.parent),
            None => return false,
        }
    }
    false
}

fn check_joint(rig: &Rig, joint: usize) -> Result<(), AnimError> {
    if joint >= rig.nodes.len() {
        return Err(AnimError::IkJoint {
            joint,
            nodes: rig.nodes.len(),
        });
    }
    Ok(())
}

fn check_vec(what: &'static str, v: Vec3) -> Result<(), AnimError> {
    if !v.is_finite() {
        return Err(AnimError::IkSetting {
            what,
            value: v.to_array(),
        });
    }
    Ok(())
}

fn check_axis(what: &'static str, v: Vec3) -> Result<(), AnimError> {
    if !v.is_finite() || v.length_squared() <= 1e-12 {
        return Err(AnimError::IkSetting {
            what,
            value: v.to_array(),
        });
    }
    Ok(())
}

fn check_unit(what: &'static str, x: f32) -> Result<(), AnimError> {
    if !(0.0..=1.0).contains(&x) {
        return Err(AnimError::IkSetting {
            what,
            value: [x, 0.0, 0.0],
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::anim::test_rigs::chain;
    use crate::anim::WorldJob;
    use glam::{Mat4, Quat};

    /// World positions of every node of `pose`, through the same [`WorldJob`] the
    /// evaluator uses (f32), so the checks see what playback sees.
    fn positions(rig: &Rig, pose: &LocalPose) -> Vec<Vec3> {
        let mut world = vec![Mat4::IDENTITY; rig.nodes.len()];
        WorldJob {
            rig,
            locals: &pose.locals,
            animated: &pose.animated,
            world: &mut world,
        }
        .run()
        .unwrap();
        world.iter().map(|m| m.w_axis.truncate()).collect()
    }

    /// A deterministic pseudo-random stream in [-1, 1) (no test dependency needed).
    fn lcg(state: &mut u64) -> f32 {
        *state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((*state >> 40) as f32 / (1u64 << 24) as f32) * 2.0 - 1.0
    }

    /// `chain(3)` with its middle joints bent a little, so the chain starts out of line:
    /// start 1 at (0, 1, 2), mid 2, end 3, both bones 1 m.
    fn bent_chain() -> (Rig, LocalPose) {
        let rig = chain(3);
        let mut pose = LocalPose::rest(&rig);
        pose.locals[2].rotation = Quat::from_rotation_z(0.4);
        pose.locals[1].rotation = Quat::from_rotation_x(-0.2);
        (rig, pose)
    }

    #[test]
    fn reachable_targets_are_reached_and_bones_keep_their_length() {
        let (rig, rest) = bent_chain();
        let start = Vec3::new(0.0, 1.0, 2.0);
        let mut seed = 7u64;
        let mut worst = 0.0f32;
        let mut worst_plane = 0.0f32;
        for _ in 0..500 {
            // Targets in a shell well inside the reach (0.1 m .. 1.9 m from the start).
            let dir = Vec3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed));
            if dir.length() < 0.1 {
                continue;
            }
            let dist = 0.1 + 1.8 * (lcg(&mut seed) * 0.5 + 0.5);
            let target = start + dir.normalize() * dist;
            let pole = Vec3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed));
            let mut pose = rest.clone();
            let mut reached = false;
            TwoBoneIkJob {
                rig: &rig,
                solve: TwoBoneIk {
                    pole: Some(pole),
                    ..TwoBoneIk::new(1, 2, 3, target)
                },
                pose: &mut pose,
                reached: Some(&mut reached),
            }
            .run()
            .unwrap();
            let p = positions(&rig, &pose);
            let err = p[3].distance(target);
            worst = worst.max(err);
            assert!(reached, "target {target} at {dist} m: reached flag");
            assert!(err < 1e-5, "target {target}: end effector off by {err} m");
            assert!(
                (p[2].distance(p[1]) - 1.0).abs() < 1e-5,
                "upper bone length"
            );
            assert!(
                (p[3].distance(p[2]) - 1.0).abs() < 1e-5,
                "lower bone length"
            );
            assert!(
                p[1].abs_diff_eq(start, 1e-6),
                "the start joint does not move"
            );
            // The middle joint lies in the plane of (target − start, pole), on the pole side.
            let axis = (target - start).normalize();
            let normal = axis.cross(pole);
            if normal.length() > 1e-2 {
                let off = p[2] - start;
                let plane = off.dot(normal.normalize()).abs();
                worst_plane = worst_plane.max(plane);
                assert!(plane < 1e-4, "middle joint {plane} m off the pole plane");
                let side = (pole - axis * pole.dot(axis)).dot(off - axis * off.dot(axis));
                assert!(side >= -1e-5, "middle joint bends away from the pole");
            }
        }
        eprintln!("two-bone IK: worst end-effector error {worst:e} m, worst pole-plane distance {worst_plane:e} m over 500 targets");
    }

    #[test]
    fn unreachable_targets_give_the_straight_chain_toward_them() {
        let (rig, rest) = bent_chain();
        let start = Vec3::new(0.0, 1.0, 2.0);
        for target in [
            Vec3::new(5.0, 1.0, 2.0),
            Vec3::new(0.0, -3.0, 2.0),
            Vec3::new(1.0, 3.0, -1.0),
            // Exactly at full extension: acos(−1) and acos(1), no NaN.
            start + Vec3::new(0.0, 0.0, 2.0),
        ] {
            let mut pose = rest.clone();
            let mut reached = true;
            TwoBoneIkJob {
                rig: &rig,
                solve: TwoBoneIk::new(1, 2, 3, target),
                pose: &mut pose,
                reached: Some(&mut reached),
            }
            .run()
            .unwrap();
            let p = positions(&rig, &pose);
            assert!(p.iter().all(|v| v.is_finite()));
            let dir = (target - start).normalize();
            let exact = (target - start).length() <= 2.0 + 1e-6;
            // At exactly full reach the middle joint's place is ill-conditioned: bones a few
            // 1e-9 m longer than 1 (f32 rest data) bend by sqrt(1e-9) rad to land exactly.
            let mid_tolerance = if exact { 1e-3 } else { 1e-5 };
            assert!(
                p[2].abs_diff_eq(start + dir, mid_tolerance),
                "{target}: mid {}",
                p[2]
            );
            assert!(
                p[3].abs_diff_eq(start + 2.0 * dir, 1e-5),
                "{target}: end {}",
                p[3]
            );
            assert_eq!(reached, exact, "{target}: reached flag");
        }
    }

    #[test]
    fn degenerate_chains_stay_finite() {
        // The rest chain is exactly straight; no pole: any bend plane, but a finite result.
        let rig = chain(3);
        let target = Vec3::new(0.5, 1.5, 2.0);
        let mut pose = LocalPose::rest(&rig);
        TwoBoneIkJob {
            rig: &rig,
            solve: TwoBoneIk::new(1, 2, 3, target),
            pose: &mut pose,
            reached: None,
        }
        .run()
        .unwrap();
        let p = positions(&rig, &pose);
        assert!(p[3].distance(target) < 1e-5, "straight start: {}", p[3]);
        // A zero-length upper bone: only the aim is left; still finite.
        let mut rig = chain(3);
        rig.nodes[2].rest.translation = Vec3::ZERO;
        let mut pose = LocalPose::rest(&rig);
        TwoBoneIkJob {
            rig: &rig,
            solve: TwoBoneIk::new(1, 2, 3, Vec3::new(3.0, 1.0, 2.0)),
            pose: &mut pose,
            reached: None,
        }
        .run()
        .unwrap();
        let p = positions(&rig, &pose);
        assert!(p.iter().all(|v| v.is_finite()));
        assert!(p[3].abs_diff_eq(Vec3::new(1.0, 1.0, 2.0), 1e-5), "{}", p[3]);
        // Target on the start joint: the pose is left alone.
        let mut pose = LocalPose::rest(&rig);
        let before = pose.clone();
        TwoBoneIkJob {
            rig: &rig,
            solve: TwoBoneIk::new(1, 2, 3, Vec3::new(0.0, 1.0, 2.0)),
            pose: &mut pose,
            reached: None,
        }
        .run()
        .unwrap();
        assert_eq!(pose.locals, before.locals);
    }

    #[test]
    fn weight_and_soften_hold_back_the_solve() {
        let (rig, rest) = bent_chain();
        let target = Vec3::new(1.2, 1.5, 2.3);
        let solve = |ik: TwoBoneIk| {
            let mut pose = rest.clone();
            TwoBoneIkJob {
                rig: &rig,
                solve: ik,
                pose: &mut pose,
                reached: None,
            }
            .run()
            .unwrap();
            pose
        };
        let none = solve(TwoBoneIk {
            weight: 0.0,
            ..TwoBoneIk::new(1, 2, 3, target)
        });
        for n in 0..rig.nodes.len() {
            assert!(
                crate::math::rotation_distance(none.locals[n].rotation, rest.locals[n].rotation)
                    < 1e-6
            );
        }
        let half = positions(
            &rig,
            &solve(TwoBoneIk {
                weight: 0.5,
                ..TwoBoneIk::new(1, 2, 3, target)
            }),
        );
        let before = positions(&rig, &rest)[3].distance(target);
        let partial = half[3].distance(target);
        assert!(
            partial > 1e-3 && partial < before,
            "half weight: {partial} vs {before}"
        );
        // Softened: a target at exactly full reach is approached but not reached.
        let start = Vec3::new(0.0, 1.0, 2.0);
        let far = start + Vec3::X * 2.0;
        let p = positions(
            &rig,
            &solve(TwoBoneIk {
                soften: 0.8,
                ..TwoBoneIk::new(1, 2, 3, far)
            }),
        );
        let reach = p[3].distance(start);
        assert!(reach > 1.6 && reach < 2.0 - 1e-4, "softened reach {reach}");
        // Targets well inside the soft zone are reached exactly.
        let near = start + Vec3::X * 1.2;
        let p = positions(
            &rig,
            &solve(TwoBoneIk {
                soften: 0.8,
                ..TwoBoneIk::new(1, 2, 3, near)
            }),
        );
        assert!(p[3].distance(near) < 1e-5);
    }

    #[test]
    fn aim_points_the_offset_ray_through_the_target() {
        let rig = chain(3);
        let mut seed = 11u64;
        let mut worst = 0.0f32;
        for _ in 0..300 {
            let target = Vec3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) * 4.0;
            let forward = Vec3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed));
            let offset = Vec3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed)) * 0.2;
            let pole = Vec3::new(lcg(&mut seed), lcg(&mut seed), lcg(&mut seed));
            if forward.length() < 0.1 {
                continue;
            }
            let mut pose = LocalPose::rest(&rig);
            pose.locals[1].rotation = Quat::from_rotation_z(0.3);
            let solve = AimIk {
                offset,
                pole: Some(pole),
                up: Vec3::Z,
                ..AimIk::new(2, target, forward)
            };
            AimIkJob {
                rig: &rig,
                solve,
                pose: &mut pose,
            }
            .run()
            .unwrap();
            let mut world = vec![Mat4::IDENTITY; rig.nodes.len()];
            WorldJob {
                rig: &rig,
                locals: &pose.locals,
                animated: &pose.animated,
                world: &mut world,
            }
            .run()
            .unwrap();
            let w = world[2];
            let origin = w.transform_point3(offset);
            let dir = w.transform_vector3(forward).normalize();
            let to = target - origin;
            // Skip targets inside the offset sphere, where an exact aim does not exist.
            if to.length() < 0.5 {
                continue;
            }
            let miss = (to - dir * to.dot(dir)).length();
            worst = worst.max(miss);
            assert!(miss < 1e-5, "ray misses {target} by {miss}");
            assert!(to.dot(dir) > 0.0, "the ray points away from the target");
            // The up axis faces the pole around the aim line.
            let up = w.transform_vector3(Vec3::Z);
            let axis = (target - w.w_axis.truncate()).normalize();
            let pp = pole - axis * pole.dot(axis);
            let uu = up - axis * up.dot(axis);
            if pp.length() > 0.1 && uu.length() > 0.1 {
                assert!(
                    pp.normalize().dot(uu.normalize()) > 1.0 - 1e-4,
                    "up does not face the pole"
                );
            }
        }
        eprintln!("aim IK: worst ray miss {worst:e} m over 300 targets");
    }

    #[test]
    fn invalid_setups_are_rejected() {
        let rig = chain(3);
        let mut pose = LocalPose::rest(&rig);
        let t = Vec3::ONE;
        let two_bone = |solve: TwoBoneIk, pose: &mut LocalPose| {
            TwoBoneIkJob {
                rig: &rig,
                solve,
                pose,
                reached: None,
            }
            .validate()
        };
        assert_eq!(
            two_bone(TwoBoneIk::new(1, 2, 9, t), &mut pose),
            Err(AnimError::IkJoint { joint: 9, nodes: 4 })
        );
        assert!(matches!(
            two_bone(TwoBoneIk::new(2, 1, 3, t), &mut pose),
            Err(AnimError::IkChain { .. })
        ));
        assert!(matches!(
            two_bone(TwoBoneIk::new(1, 1, 3, t), &mut pose),
            Err(AnimError::IkChain { .. })
        ));
        for bad in [
            TwoBoneIk::new(1, 2, 3, Vec3::NAN),
            TwoBoneIk {
                pole: Some(Vec3::INFINITY),
                ..TwoBoneIk::new(1, 2, 3, t)
            },
            TwoBoneIk {
                soften: 1.5,
                ..TwoBoneIk::new(1, 2, 3, t)
            },
            TwoBoneIk {
                weight: -0.1,
                ..TwoBoneIk::new(1, 2, 3, t)
            },
            TwoBoneIk {
                weight: f32::NAN,
                ..TwoBoneIk::new(1, 2, 3, t)
            },
        ] {
            assert!(
                matches!(two_bone(bad, &mut pose), Err(AnimError::IkSetting { .. })),
                "{bad:?}"
            );
        }
        let aim = |solve: AimIk, pose: &mut LocalPose| {
            AimIkJob {
                rig: &rig,
                solve,
                pose,
            }
            .validate()
        };
        assert!(matches!(
            aim(AimIk::new(7, t, Vec3::Y), &mut pose),
            Err(AnimError::IkJoint { .. })
        ));
        for bad in [
            AimIk::new(2, t, Vec3::ZERO),
            AimIk::new(2, Vec3::NAN, Vec3::Y),
            AimIk {
                offset: Vec3::NAN,
                ..AimIk::new(2, t, Vec3::Y)
            },
            AimIk {
                pole: Some(Vec3::X),
                up: Vec3::ZERO,
                ..AimIk::new(2, t, Vec3::Y)
            },
            AimIk {
                weight: 2.0,
                ..AimIk::new(2, t, Vec3::Y)
            },
        ] {
            assert!(
                matches!(aim(bad, &mut pose), Err(AnimError::IkSetting { .. })),
                "{bad:?}"
            );
        }
        let mut short = LocalPose::default();
        assert!(matches!(
            two_bone(TwoBoneIk::new(1, 2, 3, t), &mut short),
            Err(AnimError::BufferLength { .. })
        ));
    }

    #[test]
    fn evaluator_applies_ik_after_blending() {
        use crate::anim::{ClipWeight, Evaluator, PoseRequest};
        let rig = chain(3);
        let mut ev = Evaluator::new(&rig);
        let clips = [ClipWeight {
            clip: 0,
            weight: 1.0,
        }];
        let target = Vec3::new(-0.8, 2.2, 2.4);
        let ik = [IkSolve::TwoBone(TwoBoneIk::new(1, 2, 3, target))];
        let req = PoseRequest {
            ik: &ik,
            ..PoseRequest::new(&clips, 0.5)
        };
        let frame = ev.evaluate(&rig, &req).unwrap();
        assert!(frame.world[3].w_axis.truncate().distance(target) < 1e-5);
        // The palette follows the solved pose.
        let rest_tip = Vec3::new(0.0, 3.0, 2.0);
        let moved = frame.palettes[0][2].matrix.transform_point3(rest_tip);
        assert!(moved.distance(target) < 1e-5);
    }
}
