//! Clip sampling as the glTF 2.0 specification defines it, plus the screw (ScLERP) variant.
//!
//! ```text
//!  ClipBindings::new(rig, clip)   once per clip: validates channels, groups them by key
//!                                 grid and property, and by node (for Screw)
//!           │
//!  SampleJob { rig, bindings, time, play, interp, output }.run()   per frame, no allocation
//!           │   (.run_with_cursors(&mut KeyCursors): same pose, keys found in O(1) on playback)
//!           │   1. map time into [start, end] (PlayMode)
//!           │   2. reset output to the rest pose
//!           │   3. per key grid: find the keys once, apply its channels property by
//!           │      property (InterpMode::Spec: LINEAR rotations four channels at a time,
//!           │      bit for bit the one-channel slerp), or ScLERP rigid parts (Screw)
//!           ▼
//!      LocalPose (locals, morph weights, animated flags)
//! ```

use glam::{Quat, Vec3, Vec4};

use crate::anim::{lanes, AnimError};
use crate::math::{sclerp, DualQuat};
use crate::scene::{Channel, Interpolation, Property, Rig, Trs};

/// How a request time maps into a clip's `[start, end]`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PlayMode {
    /// Hold the first pose before `start` and the last after `end`.
    #[default]
    Clamp,
    /// Wrap around: `start + (t − start) mod duration`; `end` itself maps to `start`.
    Loop,
    /// Play forward, then backward, with period `2 · duration`.
    PingPong,
}

/// How keyframes are interpolated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum InterpMode {
    /// Exactly as each channel's glTF interpolation says.
    #[default]
    Spec,
    /// ScLERP each node's rigid local transform (rotation and translation) between the
    /// bracketing keyframes; see [`SampleJob`] for the rules.
    Screw,
}

/// Maps a request time into `[start, end]` according to `play`. A clip of zero (or
/// negative) duration always maps to `start`. `t` should be finite (a NaN stays NaN).
#[must_use]
pub fn map_time(start: f32, end: f32, t: f32, play: PlayMode) -> f32 {
    let duration = end - start;
    if duration <= 0.0 {
        return start;
    }
    match play {
        PlayMode::Clamp => t.clamp(start, end),
        PlayMode::Loop => start + (t - start).rem_euclid(duration),
        PlayMode::PingPong => {
            let phase = (t - start).rem_euclid(2.0 * duration);
            if phase <= duration {
                start + phase
            } else {
                start + (2.0 * duration - phase)
            }
        }
    }
}

/// Where a time falls among a channel's keyframes.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Span {
    /// Exactly at (or clamped to) keyframe `k`.
    At(usize),
    /// Strictly between keyframes `k` and `k + 1`, at fraction `u ∈ (0, 1)`; `dt` is the
    /// keyframe interval.
    Between { k: usize, u: f32, dt: f32 },
}

/// Locates `t` in strictly increasing, non-empty `times`. Times before the first keyframe
/// clamp to it, times after the last to the last (the glTF rule).
fn locate(times: &[f32], t: f32) -> Span {
    let last = times.len() - 1;
    if t <= times[0] {
        return Span::At(0);
    }
    if t >= times[last] {
        return Span::At(last);
    }
    // times[k] <= t < times[k + 1]
    let k = times.partition_point(|&x| x <= t) - 1;
    span_in(times, t, k)
}

/// How many keyframe intervals a cursor steps forward before it gives up and searches: one
/// frame of forward playback crosses at most a key or two at usual key and frame rates.
const CURSOR_STEPS: usize = 3;

/// [`locate`] starting from the interval `*cursor` found last time, which it updates. The
/// interval containing `t` is unique (strictly increasing times), so the result is exactly
/// [`locate`]'s; only the cost differs: O(1) when `t` is in the same interval or a few
/// ahead (forward playback), a binary search otherwise (a seek, a loop wrap).
#[inline(always)]
fn locate_from(times: &[f32], t: f32, cursor: &mut u32) -> Span {
    let last = times.len() - 1;
    if t <= times[0] {
        *cursor = 0;
        return Span::At(0);
    }
    if t >= times[last] {
        return Span::At(last);
    }
    // Here last >= 1 and times[0] < t < times[last], so some k in [0, last) has
    // times[k] <= t < times[k + 1].
    let mut k = (*cursor as usize).min(last - 1);
    if times[k] <= t {
        let mut steps = 0;
        while times[k + 1] <= t {
            k += 1;
            steps += 1;
            if steps == CURSOR_STEPS {
                // Far ahead: search the rest (times[k] <= t holds, and t < times[last]).
                k += times[k + 1..last].partition_point(|&x| x <= t);
                break;
            }
        }
    } else {
        // Behind the cursor (t < times[k]): search the keys before it.
        k = times[..k].partition_point(|&x| x <= t) - 1;
    }
    *cursor = u32::try_from(k).unwrap_or(u32::MAX);
    span_in(times, t, k)
}

/// The span of `t` in interval `k` (`times[k] <= t < times[k + 1]`).
fn span_in(times: &[f32], t: f32, k: usize) -> Span {
    if times[k] == t {
        return Span::At(k);
    }
    let dt = times[k + 1] - times[k];
    Span::Between {
        k,
        u: (t - times[k]) / dt,
        dt,
    }
}

/// The keyframe value `k` of a channel (the middle element of a cubic-spline triple).
fn key_value(channel: &Channel, k: usize) -> &[f32] {
    let c = channel.components;
    match channel.interpolation {
        Interpolation::CubicSpline => &channel.values[(3 * k + 1) * c..(3 * k + 2) * c],
        _ => &channel.values[k * c..(k + 1) * c],
    }
}

/// Samples any channel at time `t` into `out` (`out.len()` must be `channel.components`),
/// component by component: STEP holds the previous keyframe, LINEAR lerps, CUBICSPLINE
/// evaluates the Hermite spline
/// `p(u) = (2u³−3u²+1) v_k + Δt (u³−2u²+u) b_k + (−2u³+3u²) v_{k+1} + Δt (u³−u²) a_{k+1}`
/// with `b_k` the out-tangent of keyframe `k`, `a_{k+1}` the in-tangent of `k + 1` and
/// `Δt` the keyframe interval. Rotations need [`sample_rotation`] instead (slerp and
/// renormalisation). The channel must be valid (see [`ClipBindings::new`]).
pub fn sample_channel(channel: &Channel, t: f32, out: &mut [f32]) {
    sample_channel_in(channel, locate(&channel.times, t), out);
}

/// [`sample_channel`] once the keyframe span is known.
fn sample_channel_in(channel: &Channel, span: Span, out: &mut [f32]) {
    let c = channel.components;
    debug_assert_eq!(out.len(), c);
    match span {
        Span::At(k) => out.copy_from_slice(key_value(channel, k)),
        Span::Between { k, u, dt } => match channel.interpolation {
            Interpolation::Step => out.copy_from_slice(key_value(channel, k)),
            Interpolation::Linear => {
                let a = key_value(channel, k);
                let b = key_value(channel, k + 1);
                for i in 0..c {
                    out[i] = a[i] + (b[i] - a[i]) * u;
                }
            }
            Interpolation::CubicSpline => {
                let (u2, u3) = (u * u, u * u * u);
                let h00 = 2.0 * u3 - 3.0 * u2 + 1.0;
                let h10 = (u3 - 2.0 * u2 + u) * dt;
                let h01 = -2.0 * u3 + 3.0 * u2;
                let h11 = (u3 - u2) * dt;
                let v = &channel.values;
                let value_k = (3 * k + 1) * c;
                let out_tangent_k = (3 * k + 2) * c;
                let in_tangent_k1 = (3 * (k + 1)) * c;
                let value_k1 = (3 * (k + 1) + 1) * c;
                for i in 0..c {
                    out[i] = h00 * v[value_k + i]
                        + h10 * v[out_tangent_k + i]
                        + h01 * v[value_k1 + i]
                        + h11 * v[in_tangent_k1 + i];
                }
            }
        },
    }
}

fn quat_from_slice(s: &[f32]) -> Quat {
    Quat::from_xyzw(s[0], s[1], s[2], s[3])
}

/// Samples a rotation channel: STEP holds, LINEAR slerps along the shorter arc (the far
/// keyframe is negated when the dot product is negative; at exactly 180° the keyframe is
/// kept as stored; the slerp weights come from a series in `cos θ`, without `acos`/`sin`,
/// within 3e-7 rad of an f64 slerp), CUBICSPLINE evaluates the spline on the components and
/// renormalises. At a keyframe time the stored keyframe is returned (normalised).
#[must_use]
pub fn sample_rotation(channel: &Channel, t: f32) -> Quat {
    sample_rotation_in(channel, locate(&channel.times, t))
}

/// [`sample_rotation`] once the keyframe span is known.
fn sample_rotation_in(channel: &Channel, span: Span) -> Quat {
    match (span, channel.interpolation) {
        (Span::Between { k, u, .. }, Interpolation::Linear) => {
            let a = quat_from_slice(key_value(channel, k)).normalize();
            let b = quat_from_slice(key_value(channel, k + 1)).normalize();
            slerp(a, b, u)
        }
        _ => {
            let mut q = [0.0; 4];
            sample_channel_in(channel, span, &mut q);
            let q = quat_from_slice(&q);
            // A spline can pass through zero between antipodal keys; keep the result finite.
            if q.length_squared() > 0.0 {
                q.normalize()
            } else {
                Quat::IDENTITY
            }
        }
    }
}

/// `1 / (i (2i + 1))` for `i = 1..=SLERP_TERMS`, the fixed part of the slerp series' ratios.
const SLERP_RATIO: [f32; SLERP_TERMS] = {
    let mut r = [0.0; SLERP_TERMS];
    let mut i = 0;
    while i < SLERP_TERMS {
        let n = (i + 1) as f32;
        r[i] = 1.0 / (n * (2.0 * n + 1.0));
        i += 1;
    }
    r
};

/// `i²` for `i = 1..=SLERP_TERMS` (exact in `f32`).
const SLERP_SQUARES: [f32; SLERP_TERMS] = {
    let mut r = [0.0; SLERP_TERMS];
    let mut i = 0;
    while i < SLERP_TERMS {
        let n = (i + 1) as f32;
        r[i] = n * n;
        i += 1;
    }
    r
};

/// Terms of the slerp series after the first: with `1 − x ≤ 0.3` each term is at most
/// 0.15 of the one before, so ten leave a remainder below `1e-8`.
const SLERP_TERMS: usize = 10;

/// Below this cosine the arc is halved first, so the series always sees `1 − x ≤ 0.3`.
const SLERP_HALVE_BELOW: f32 = 0.7;

/// The slerp weights `(sin((1−u)θ)/sin θ, sin(uθ)/sin θ)` for `x = cos θ ∈ [0.7, 1]`,
/// without `acos` or `sin`: `sin(sθ)/sin θ = Σᵢ cᵢ(s) (x − 1)ⁱ` with `c₀ = s` and
/// `cᵢ = cᵢ₋₁ (s² − i²) / (i (2i + 1))` (the series of `sin(sθ)/sin θ` in `cos θ` about
/// `θ = 0`, exact at `θ = 0`), summed to [`SLERP_TERMS`] terms.
#[inline]
fn slerp_weights(x: f32, u: f32) -> (f32, f32) {
    let d = x - 1.0;
    let (s0, s1) = (1.0 - u, u);
    let (q0, q1) = (s0 * s0, s1 * s1);
    let (mut t0, mut t1) = (s0, s1);
    let (mut w0, mut w1) = (s0, s1);
    for (i, ratio) in SLERP_RATIO.iter().enumerate() {
        let n = (i + 1) as f32;
        let n2 = n * n;
        t0 *= d * (q0 - n2) * ratio;
        t1 *= d * (q1 - n2) * ratio;
        w0 += t0;
        w1 += t1;
        // Each later term is below 0.15 of this one: stop once they cannot move a weight
        // of order 1 (keys a frame apart need three or four terms).
        if t0.abs() + t1.abs() < 1e-9 {
            break;
        }
    }
    (w0, w1)
}

/// The glTF slerp of unit quaternions `a` and `b` at `u ∈ [0, 1]` along the shorter arc
/// (`b` negated when `a · b < 0`; at exactly 180° `b` is kept as stored), normalised.
///
/// No `acos`/`sin`: the weights come from [`slerp_weights`]'s series. When the arc is wide
/// (`cos θ < 0.7`) it is first split at its exact midpoint `m = (a + b)/|a + b|`, and the
/// half holding `u` is interpolated at `2u` or `2u − 1`; `a + b` cannot vanish since
/// `a · b ≥ 0`. Measured against an f64 slerp in
/// `linear_rotation_is_slerp_accurate_against_f64`.
#[inline]
#[must_use]
pub(crate) fn slerp(a: Quat, b: Quat, u: f32) -> Quat {
    let mut x = a.dot(b);
    let b = if x < 0.0 {
        x = -x;
        -b
    } else {
        b
    };
    let (a, b, u, x) = if x < SLERP_HALVE_BELOW {
        let m = (a + b).normalize();
        let half = a.dot(m);
        if u <= 0.5 {
            (a, m, 2.0 * u, half)
        } else {
            (m, b, 2.0 * u - 1.0, m.dot(b))
        }
    } else {
        (a, b, u, x)
    };
    let (wa, wb) = slerp_weights(x.min(1.0), u);
    (a * wa + b * wb).normalize()
}

/// Samples a translation or scale channel.
#[must_use]
pub fn sample_vec3(channel: &Channel, t: f32) -> Vec3 {
    sample_vec3_in(channel, locate(&channel.times, t))
}

/// [`sample_vec3`] once the keyframe span is known.
fn sample_vec3_in(channel: &Channel, span: Span) -> Vec3 {
    let mut v = [0.0; 3];
    sample_channel_in(channel, span, &mut v);
    Vec3::from_array(v)
}

/// The first three values at `i` as a vector.
#[inline]
fn vec3_at(values: &[f32], i: usize) -> Vec3 {
    let v = &values[i..i + 3];
    Vec3::new(v[0], v[1], v[2])
}

/// [`sample_vec3_in`] with STEP and LINEAR read straight from the key array: the same
/// operations (`a + (b − a) u` per component), so the same bits; cubic splines take the
/// general path.
#[inline]
fn sample_vec3_fast(channel: &Channel, span: Span) -> Vec3 {
    if channel.components != 3 || channel.interpolation == Interpolation::CubicSpline {
        return sample_vec3_in(channel, span);
    }
    let v = &channel.values;
    match span {
        Span::Between { k, u, .. } if channel.interpolation == Interpolation::Linear => {
            let (a, b) = (vec3_at(v, 3 * k), vec3_at(v, 3 * k + 3));
            a + (b - a) * u
        }
        Span::At(k) | Span::Between { k, .. } => vec3_at(v, 3 * k),
    }
}

/// The slerp at `u` of the two stored rotation keys `v[0..4]` and `v[4..8]`, each
/// normalised first.
#[inline]
fn slerp_stored_pair(v: &[f32], u: f32) -> Quat {
    let a = Quat::from_xyzw(v[0], v[1], v[2], v[3]).normalize();
    let b = Quat::from_xyzw(v[4], v[5], v[6], v[7]).normalize();
    slerp(a, b, u)
}

/// [`sample_rotation_in`] with LINEAR keys read straight from the key array (the same
/// operations, so the same bits); everything else takes the general path.
#[inline]
fn sample_rotation_fast(channel: &Channel, span: Span) -> Quat {
    match (span, channel.interpolation) {
        (Span::Between { k, u, .. }, Interpolation::Linear) if channel.components == 4 => {
            slerp_stored_pair(&channel.values[4 * k..4 * k + 8], u)
        }
        _ => sample_rotation_in(channel, span),
    }
}

/// Four [`slerp`]s between normalised key pairs at one common `u`, one per SIMD lane
/// (structure of arrays), bit for bit what [`sample_rotation_fast`] gives each channel.
///
/// `keys[l]` holds lane `l`'s two raw keys `(x, y, z, w, x, y, z, w)`. Every lane performs
/// the one-channel operations in the same order: glam's SSE2 `Quat::normalize` of both keys
/// (`q / sqrt((x² + z²) + (y² + w²))`) and `Quat::dot` (the same grouping); the far key
/// negated where the dot is negative; the arc halving computed for all lanes and selected
/// where `cos θ < 0.7` (which half is common to the lanes, since `u` is); the series of
/// [`slerp_weights`] with a per-lane stop mask (the loop runs until every lane's stop test
/// has passed, and a lane keeps the weights it had when its own test passed, so each lane
/// sums exactly the terms the one-channel loop sums); and the final normalisation. So it
/// runs only where glam runs that SSE2 code without fused multiply-adds
/// ([`FOUR_WIDE`](crate::anim::lanes::FOUR_WIDE)). The unit test
/// `four_wide_rotations_are_the_one_channel_path_bit_for_bit` compares the bits.
#[inline(always)]
fn slerp_four(keys: [&[f32; 8]; 4], u: f32) -> [Quat; 4] {
    let half_of = |h: usize| {
        lanes::transpose(core::array::from_fn(|i| {
            Vec4::from_slice(&keys[i][h..h + 4])
        }))
    };
    let (dot, normalize) = (lanes::dot, lanes::normalize);
    let a = normalize(&half_of(0));
    let b = normalize(&half_of(4));
    type Lanes = lanes::Lanes;
    let zero = Vec4::ZERO;
    // Shorter arc: `b` and the cosine negated where the cosine is negative.
    // (A product with ±1 is exact: `b · −1` is glam's `-b`, and `b · 1` is `b`.)
    let x = dot(&a, &b);
    let sign = Vec4::select(x.cmplt(zero), Vec4::NEG_ONE, Vec4::ONE);
    let x = x * sign;
    let b: Lanes = core::array::from_fn(|i| b[i] * sign);
    // Wide arcs: split at the exact midpoint, keep the half holding `u`.
    let halve = x.cmplt(Vec4::splat(SLERP_HALVE_BELOW));
    let (a, b, u4, x) = if halve.any() {
        let m = normalize(&core::array::from_fn(|i| a[i] + b[i]));
        let (ha, hb, hu, hx) = if u <= 0.5 {
            (a, m, 2.0 * u, dot(&a, &m))
        } else {
            (m, b, 2.0 * u - 1.0, dot(&m, &b))
        };
        let pick = |h: &Lanes, w: &Lanes| -> Lanes {
            core::array::from_fn(|i| Vec4::select(halve, h[i], w[i]))
        };
        (
            pick(&ha, &a),
            pick(&hb, &b),
            Vec4::select(halve, Vec4::splat(hu), Vec4::splat(u)),
            Vec4::select(halve, hx, x),
        )
    } else {
        (a, b, Vec4::splat(u), x)
    };
    // `slerp_weights(x.min(1.0), u)` per lane (`minps` returns 1 for a NaN lane, as
    // `f32::min` does).
    let d = x.min(Vec4::ONE) - Vec4::ONE;
    let (s0, s1) = (Vec4::ONE - u4, u4);
    let (q0, q1) = (s0 * s0, s1 * s1);
    let (mut t0, mut t1) = (s0, s1);
    let (mut w0, mut w1) = (s0, s1);
    let mut active = glam::BVec4A::splat(true);
    for (&n2, &ratio) in SLERP_SQUARES.iter().zip(&SLERP_RATIO) {
        let (n2, ratio) = (Vec4::splat(n2), Vec4::splat(ratio));
        t0 *= d * (q0 - n2) * ratio;
        t1 *= d * (q1 - n2) * ratio;
        w0 = Vec4::select(active, w0 + t0, w0);
        w1 = Vec4::select(active, w1 + t1, w1);
        active &= !(t0.abs() + t1.abs()).cmplt(Vec4::splat(1e-9));
        if !active.any() {
            break;
        }
    }
    let q = lanes::transpose(normalize(&core::array::from_fn(|i| a[i] * w0 + b[i] * w1)));
    q.map(Quat::from_vec4)
}

/// The rotation channels `rotations` of one key group (all located at `span`; `keys` is the
/// group's keyframe count), written into `locals` in list order: LINEAR channels between
/// keys four at a time ([`slerp_four`], where [`FOUR_WIDE`](crate::anim::lanes::FOUR_WIDE)),
/// every other one by [`sample_rotation_fast`]. Bit for bit the one-channel loop.
#[inline(always)]
fn sample_rotations(
    channels: &[Channel],
    rotations: &[usize],
    keys: usize,
    span: Span,
    t: f32,
    locals: &mut [Trs],
) {
    let span_of = |ch: &Channel| channel_span(ch, keys, span, t);
    let (Span::Between { k, u, .. }, true) = (span, crate::anim::lanes::FOUR_WIDE) else {
        for &i in rotations {
            let ch = &channels[i];
            locals[ch.node].rotation = sample_rotation_fast(ch, span_of(ch));
        }
        return;
    };
    // Up to four LINEAR channels waiting for a lane; flushed when full, before any other
    // channel (so every write happens in list order) and at the end.
    const NONE: &[f32; 8] = &[0.0; 8];
    let mut nodes = [0usize; 4];
    let mut pending = [NONE; 4];
    let mut count = 0;
    // A function, not a closure, so that it can be `inline(always)`: it runs in the
    // caller's `lanes::wide` build.
    #[inline(always)]
    fn flush(
        locals: &mut [Trs],
        nodes: &[usize; 4],
        pending: &mut [&[f32; 8]; 4],
        count: usize,
        u: f32,
    ) {
        match count {
            0 => {}
            1 => locals[nodes[0]].rotation = slerp_stored_pair(pending[0], u),
            _ => {
                // Idle lanes repeat lane 0 (their results are dropped).
                for l in count..4 {
                    pending[l] = pending[0];
                }
                let q = slerp_four(*pending, u);
                for l in 0..count {
                    locals[nodes[l]].rotation = q[l];
                }
            }
        }
    }
    for &i in rotations {
        let ch = &channels[i];
        match linear_key_pair::<8>(ch, keys, k) {
            Some(v) => {
                nodes[count] = ch.node;
                pending[count] = v;
                count += 1;
                if count == 4 {
                    flush(locals, &nodes, &mut pending, count, u);
                    count = 0;
                }
            }
            None => {
                flush(locals, &nodes, &mut pending, count, u);
                count = 0;
                locals[ch.node].rotation = sample_rotation_fast(ch, span_of(ch));
            }
        }
    }
    flush(locals, &nodes, &mut pending, count, u);
}

/// The span of `ch` at `t` in a key group of `keys` keyframes located at `span`: the group's
/// span when the channel's times are the grid's (checked when the plan was made), else its
/// own (a channel of another length belongs to another rig).
#[inline]
fn channel_span(ch: &Channel, keys: usize, span: Span, t: f32) -> Span {
    if ch.times.len() == keys {
        span
    } else {
        locate(&ch.times, t)
    }
}

/// The two stored keys `k` and `k + 1` of a LINEAR channel on the group's grid of `keys`
/// keyframes, as `PAIR = 2 × components` values; `None` for any other channel.
#[inline]
fn linear_key_pair<const PAIR: usize>(ch: &Channel, keys: usize, k: usize) -> Option<&[f32; PAIR]> {
    let n = PAIR / 2;
    if ch.times.len() != keys || ch.interpolation != Interpolation::Linear || ch.components != n {
        return None;
    }
    ch.values.get(n * k..n * k + PAIR)?.try_into().ok()
}

/// Which part of a node's [`Trs`] a list of vector channels writes.
#[derive(Clone, Copy)]
enum VecPart {
    Translation,
    Scale,
}

/// The translation or scale channels `list` of one key group (all located at `span`; `keys`
/// is the group's keyframe count), written into `locals` in list order. Between keys,
/// LINEAR channels of the group's grid are read straight from their key arrays with the
/// span matched once for the group (`a + (b − a) u`, the operations of
/// [`sample_vec3_fast`], so the same bits); every other channel takes
/// [`sample_vec3_fast`].
#[inline(always)]
fn sample_vec3s(
    channels: &[Channel],
    list: &[usize],
    keys: usize,
    span: Span,
    t: f32,
    locals: &mut [Trs],
    part: VecPart,
) {
    let mut write = |node: usize, v: Vec3| {
        let local = &mut locals[node];
        match part {
            VecPart::Translation => local.translation = v,
            VecPart::Scale => local.scale = v,
        }
    };
    let span_of = |ch: &Channel| channel_span(ch, keys, span, t);
    let Span::Between { k, u, .. } = span else {
        for &i in list {
            let ch = &channels[i];
            write(ch.node, sample_vec3_fast(ch, span_of(ch)));
        }
        return;
    };
    for &i in list {
        let ch = &channels[i];
        let v = match linear_key_pair::<6>(ch, keys, k) {
            Some(v) => {
                let (a, b) = (Vec3::new(v[0], v[1], v[2]), Vec3::new(v[3], v[4], v[5]));
                a + (b - a) * u
            }
            None => sample_vec3_fast(ch, span_of(ch)),
        };
        write(ch.node, v);
    }
}

/// Per-channel keyframe cursors of one clip, owned by whoever plays it (an
/// [`Evaluator`](crate::anim::Evaluator) keeps one per clip): the keyframe interval each
/// channel was found in last time (channels sharing a key grid share the cursor of the
/// grid's first channel). With them, [`SampleJob::run_with_cursors`] finds the
/// keys of forward playback in O(1) per channel and searches only after a seek or a loop
/// wrap. Cursors change the cost, never the result: the keyframe interval of a time is
/// unique, so a pose sampled with cursors (in any state) is bit for bit the stateless one.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct KeyCursors {
    keys: Vec<u32>,
}

impl KeyCursors {
    /// Cursors for a clip of `channels` channels, all at the first keyframe.
    #[must_use]
    pub fn new(channels: usize) -> Self {
        Self {
            keys: vec![0; channels],
        }
    }

    /// Sizes the cursors for `channels` channels (allocates only when they grow; a cursor
    /// that is kept keeps its place).
    fn fit(&mut self, channels: usize) {
        self.keys.resize(channels, 0);
    }
}

/// The translation and rotation channels of one node (indices into the clip's channels).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RigidTrack {
    /// The animated node.
    pub node: usize,
    /// Its translation channel, if any.
    pub translation: Option<usize>,
    /// Its rotation channel, if any.
    pub rotation: Option<usize>,
}

/// Channels of one clip that share one keyframe time grid (bit for bit equal `times`),
/// split by property: [`SampleJob`] finds their keys once for the whole group. glTF
/// exporters usually write one input accessor per clip, so a clip is often one group.
#[derive(Clone, Debug, Default, PartialEq)]
struct KeyGroup {
    /// The channel whose times are the grid; its cursor is the group's.
    lead: usize,
    /// Number of keyframes of the grid.
    keys: usize,
    /// Rotation channels (indices into the clip's channels).
    rotations: Vec<usize>,
    /// Translation channels.
    translations: Vec<usize>,
    /// Scale channels.
    scales: Vec<usize>,
    /// Morph weight channels.
    weights: Vec<usize>,
}

/// How [`SampleJob`] walks a clip in [`InterpMode::Spec`]: its channels grouped by key
/// grid, without the channels a later channel of the same node and property overrides
/// (the last one wins, so dropping them gives the same pose in any order).
#[derive(Clone, Debug, Default, PartialEq)]
struct SamplePlan {
    /// The clip's channel count when the plan was made (another count: the rig is not the
    /// one the bindings were made for, and sampling walks the channels one by one).
    channels: usize,
    /// The key groups.
    groups: Vec<KeyGroup>,
}

impl SamplePlan {
    fn new(channels: &[Channel]) -> Self {
        let mut groups: Vec<KeyGroup> = Vec::new();
        // Walk backwards so the last channel of a node and property is seen first.
        let mut seen = std::collections::HashSet::new();
        let mut kept: Vec<usize> = (0..channels.len())
            .rev()
            .filter(|&i| seen.insert((channels[i].node, channels[i].property as u8)))
            .collect();
        kept.reverse();
        for index in kept {
            let ch = &channels[index];
            let same_grid = |g: &KeyGroup| {
                let lead = &channels[g.lead].times;
                lead.len() == ch.times.len()
                    && lead
                        .iter()
                        .zip(&ch.times)
                        .all(|(a, b)| a.to_bits() == b.to_bits())
            };
            let group = match groups.iter().position(same_grid) {
                Some(g) => g,
                None => {
                    groups.push(KeyGroup {
                        lead: index,
                        keys: ch.times.len(),
                        ..KeyGroup::default()
                    });
                    groups.len() - 1
                }
            };
            let g = &mut groups[group];
            match ch.property {
                Property::Rotation => g.rotations.push(index),
                Property::Translation => g.translations.push(index),
                Property::Scale => g.scales.push(index),
                Property::Weights => g.weights.push(index),
            }
        }
        Self {
            channels: channels.len(),
            groups,
        }
    }
}

/// A validated clip, ready to be sampled many times: built once per clip, it checks every
/// channel, groups channels by keyframe grid (so sampling finds the keys once per group)
/// and groups translation and rotation channels per node for [`InterpMode::Screw`].
/// When several channels target the same node and property the last one wins.
#[derive(Clone, Debug, PartialEq)]
pub struct ClipBindings {
    /// The clip index in the rig.
    pub clip: usize,
    /// Nodes animated by translation or rotation channels, in the order first seen.
    pub rigid_tracks: Vec<RigidTrack>,
    /// Per node: does any channel of the clip target it.
    pub animated: Vec<bool>,
    /// The channels grouped by key grid.
    plan: SamplePlan,
}

impl ClipBindings {
    /// Validates clip `clip` of `rig`: target nodes exist, keyframe times are finite and
    /// strictly increasing, components match the property (3, 4, or the node's morph
    /// target count), the value array has `keys × components` numbers (× 3 for cubic
    /// splines) and every value is finite.
    pub fn new(rig: &Rig, clip: usize) -> Result<Self, AnimError> {
        let Some(data) = rig.clips.get(clip) else {
            return Err(AnimError::ClipOutOfRange {
                clip,
                count: rig.clips.len(),
            });
        };
        let mut animated = vec![false; rig.nodes.len()];
        let mut rigid_tracks: Vec<RigidTrack> = Vec::new();
        for (index, ch) in data.channels.iter().enumerate() {
            validate_channel(rig, clip, index, ch)?;
            animated[ch.node] = true;
            let slot = match ch.property {
                Property::Translation | Property::Rotation => {
                    match rigid_tracks.iter().position(|r| r.node == ch.node) {
                        Some(i) => i,
                        None => {
                            rigid_tracks.push(RigidTrack {
                                node: ch.node,
                                translation: None,
                                rotation: None,
                            });
                            rigid_tracks.len() - 1
                        }
                    }
                }
                _ => continue,
            };
            if ch.property == Property::Translation {
                rigid_tracks[slot].translation = Some(index);
            } else {
                rigid_tracks[slot].rotation = Some(index);
            }
        }
        Ok(Self {
            clip,
            rigid_tracks,
            animated,
            plan: SamplePlan::new(&data.channels),
        })
    }
}

/// Number of morph targets of a node's mesh instance (0 without a mesh).
pub(crate) fn morph_count(rig: &Rig, node: usize) -> usize {
    rig.nodes[node]
        .mesh
        .and_then(|m| rig.meshes.get(m))
        .map_or(0, |m| m.weights.len())
}

fn validate_channel(rig: &Rig, clip: usize, channel: usize, ch: &Channel) -> Result<(), AnimError> {
    if ch.node >= rig.nodes.len() {
        return Err(AnimError::ChannelNode {
            clip,
            channel,
            node: ch.node,
            nodes: rig.nodes.len(),
        });
    }
    if ch.times.is_empty() {
        return Err(AnimError::NoKeyframes { clip, channel });
    }
    let mut previous = f32::NEG_INFINITY;
    for (key, &time) in ch.times.iter().enumerate() {
        if !time.is_finite() || time <= previous {
            return Err(AnimError::KeyframeTimes {
                clip,
                channel,
                key,
                time,
            });
        }
        previous = time;
    }
    let expected = match ch.property {
        Property::Translation | Property::Scale => 3,
        Property::Rotation => 4,
        Property::Weights => morph_count(rig, ch.node),
    };
    if ch.components != expected || expected == 0 {
        return Err(AnimError::ChannelComponents {
            clip,
            channel,
            property: ch.property,
            expected,
            actual: ch.components,
        });
    }
    let per_key = match ch.interpolation {
        Interpolation::CubicSpline => 3 * expected,
        _ => expected,
    };
    let count = ch.times.len() * per_key;
    if ch.values.len() != count {
        return Err(AnimError::ChannelValueCount {
            clip,
            channel,
            expected: count,
            actual: ch.values.len(),
        });
    }
    if let Some(index) = ch.values.iter().position(|v| !v.is_finite()) {
        return Err(AnimError::NonFiniteValue {
            clip,
            channel,
            index,
        });
    }
    Ok(())
}

/// A sampled local pose of every node: what [`SampleJob`] writes and
/// [`BlendJob`](crate::anim::BlendJob) reads.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct LocalPose {
    /// Local transform per node (rig order).
    pub locals: Vec<Trs>,
    /// Morph weights per node (empty for nodes without morph targets).
    pub morph_weights: Vec<Vec<f32>>,
    /// Per node: is it animated (then its TRS is authoritative even when the node has a
    /// `rest_matrix`).
    pub animated: Vec<bool>,
}

impl LocalPose {
    /// The rest pose of `rig`: rest TRS, the instance's (else the mesh's) morph weights,
    /// nothing animated. Allocates; build it once and reuse it.
    #[must_use]
    pub fn rest(rig: &Rig) -> Self {
        let mut pose = Self {
            locals: rig.rest_pose(),
            morph_weights: (0..rig.nodes.len())
                .map(|n| vec![0.0; morph_count(rig, n)])
                .collect(),
            animated: vec![false; rig.nodes.len()],
        };
        pose.reset_to_rest(rig);
        pose
    }

    /// Overwrites this pose with the rest pose without allocating (the buffers must have
    /// the sizes [`LocalPose::rest`] gives).
    pub fn reset_to_rest(&mut self, rig: &Rig) {
        for (n, node) in rig.nodes.iter().enumerate() {
            self.locals[n] = node.rest;
            self.animated[n] = false;
            let weights = &mut self.morph_weights[n];
            let defaults = match (&node.weights, node.mesh.and_then(|m| rig.meshes.get(m))) {
                (Some(w), _) => w.as_slice(),
                (None, Some(mesh)) => mesh.weights.as_slice(),
                (None, None) => &[],
            };
            for (i, w) in weights.iter_mut().enumerate() {
                *w = defaults.get(i).copied().unwrap_or(0.0);
            }
        }
    }

    /// [`LocalPose::reset_to_rest`] for the locals and morph weights only (the animated
    /// flags are left as they are): what sampling overwrites before applying channels.
    fn reset_locals_to_rest(&mut self, rig: &Rig) {
        for ((local, weights), node) in self
            .locals
            .iter_mut()
            .zip(&mut self.morph_weights)
            .zip(&rig.nodes)
        {
            *local = node.rest;
            if weights.is_empty() {
                continue;
            }
            let defaults = match (&node.weights, node.mesh.and_then(|m| rig.meshes.get(m))) {
                (Some(w), _) => w.as_slice(),
                (None, Some(mesh)) => mesh.weights.as_slice(),
                (None, None) => &[],
            };
            for (i, w) in weights.iter_mut().enumerate() {
                *w = defaults.get(i).copied().unwrap_or(0.0);
            }
        }
    }

    /// Checks the buffer sizes against `rig`.
    pub fn validate_for(&self, rig: &Rig, what: &'static str) -> Result<(), AnimError> {
        let n = rig.nodes.len();
        for len in [
            self.locals.len(),
            self.morph_weights.len(),
            self.animated.len(),
        ] {
            if len != n {
                return Err(AnimError::BufferLength {
                    what,
                    expected: n,
                    actual: len,
                });
            }
        }
        for (node, w) in self.morph_weights.iter().enumerate() {
            let expected = morph_count(rig, node);
            if w.len() != expected {
                return Err(AnimError::BufferLength {
                    what,
                    expected,
                    actual: w.len(),
                });
            }
        }
        Ok(())
    }
}

/// Samples one clip at one time into a caller-owned [`LocalPose`]. No allocation.
///
/// Nodes without channels keep their rest transform and morph weights. With
/// [`InterpMode::Spec`] every channel is sampled as glTF says. With [`InterpMode::Screw`],
/// scale and weights channels are still sampled as glTF says, while for every node with a
/// translation and/or rotation channel the rigid part `(R, t)` is interpolated as one screw
/// motion:
///
/// - the keyframe times of the node's non-STEP translation and rotation channels are merged
///   (their union); `t₀` is the last union key `≤ t` and `t₁` the first union key `> t`;
/// - both endpoint poses are sampled as glTF says at `t₀` and `t₁` (a channel without a key
///   there is interpolated by its own rule; a missing channel gives the rest value; a STEP
///   channel is sampled at `t`, since it is constant between union keys);
/// - the result is `sclerp(pose(t₀), pose(t₁), (t − t₀)/(t₁ − t₀))`.
///
/// At union keys, before the first and after the last, and when both channels are STEP,
/// the result equals [`InterpMode::Spec`].
pub struct SampleJob<'a> {
    /// The rig.
    pub rig: &'a Rig,
    /// The clip's bindings (which clip is `bindings.clip`).
    pub bindings: &'a ClipBindings,
    /// Request time in seconds (mapped into the clip with `play`).
    pub time: f32,
    /// Play mode.
    pub play: PlayMode,
    /// Interpolation mode.
    pub interp: InterpMode,
    /// Output pose, sized for the rig ([`LocalPose::rest`]).
    pub output: &'a mut LocalPose,
}

impl SampleJob<'_> {
    /// Checks that the clip exists, the time is finite and the output fits the rig.
    pub fn validate(&self) -> Result<(), AnimError> {
        self.validate_clip_and_time()?;
        self.output.validate_for(self.rig, "sample output")
    }

    /// The clip and time part of [`SampleJob::validate`].
    fn validate_clip_and_time(&self) -> Result<(), AnimError> {
        if self.bindings.clip >= self.rig.clips.len()
            || self.bindings.animated.len() != self.rig.nodes.len()
        {
            return Err(AnimError::ClipOutOfRange {
                clip: self.bindings.clip,
                count: self.rig.clips.len(),
            });
        }
        if !self.time.is_finite() {
            return Err(AnimError::NonFiniteTime { time: self.time });
        }
        Ok(())
    }

    /// Validates, then samples (every channel's keys searched anew; see
    /// [`SampleJob::run_with_cursors`] for playback).
    pub fn run(&mut self) -> Result<(), AnimError> {
        self.validate()?;
        self.sample(None)
    }

    /// Validates, then samples, finding each channel's keys from `cursors` (which it
    /// updates; sized for the clip on first use). The pose is bit for bit the one
    /// [`SampleJob::run`] gives; forward playback costs O(1) per channel instead of a binary
    /// search. [`InterpMode::Screw`] merges key times across channels and still searches.
    pub fn run_with_cursors(&mut self, cursors: &mut KeyCursors) -> Result<(), AnimError> {
        self.validate()?;
        let channels = self.rig.clips[self.bindings.clip].channels.len();
        cursors.fit(channels);
        self.sample(Some(&mut cursors.keys))
    }

    /// [`SampleJob::run_with_cursors`] for an output whose shape the caller has checked
    /// against the rig (the evaluator's own poses): the clip and time are still checked.
    pub(crate) fn run_with_cursors_on_checked_output(
        &mut self,
        cursors: &mut KeyCursors,
    ) -> Result<(), AnimError> {
        self.validate_clip_and_time()?;
        let channels = self.rig.clips[self.bindings.clip].channels.len();
        cursors.fit(channels);
        self.sample(Some(&mut cursors.keys))
    }

    /// Samples (after validation), locating each channel's keys from its cursor in
    /// `cursors` (one per channel) when given, else by a search.
    fn sample(&mut self, cursors: Option<&mut [u32]>) -> Result<(), AnimError> {
        lanes::wide(
            #[inline(always)]
            || self.sample_body(cursors),
        )
    }

    /// [`SampleJob::sample`]'s work (inlined into [`lanes::wide`](crate::anim::lanes::wide)).
    #[inline(always)]
    fn sample_body(&mut self, mut cursors: Option<&mut [u32]>) -> Result<(), AnimError> {
        let clip = &self.rig.clips[self.bindings.clip];
        let t = map_time(clip.start, clip.end, self.time, self.play);
        let out = &mut *self.output;
        out.reset_locals_to_rest(self.rig);
        out.animated.copy_from_slice(&self.bindings.animated);
        let spec = self.interp == InterpMode::Spec;
        let plan = &self.bindings.plan;
        if plan.channels == clip.channels.len() {
            for g in &plan.groups {
                let times = &clip.channels[g.lead].times;
                let span = match cursors.as_deref_mut() {
                    Some(keys) => locate_from(times, t, &mut keys[g.lead]),
                    None => locate(times, t),
                };
                let span_of = |ch: &Channel| channel_span(ch, g.keys, span, t);
                if spec {
                    sample_rotations(
                        &clip.channels,
                        &g.rotations,
                        g.keys,
                        span,
                        t,
                        &mut out.locals,
                    );
                    sample_vec3s(
                        &clip.channels,
                        &g.translations,
                        g.keys,
                        span,
                        t,
                        &mut out.locals,
                        VecPart::Translation,
                    );
                }
                sample_vec3s(
                    &clip.channels,
                    &g.scales,
                    g.keys,
                    span,
                    t,
                    &mut out.locals,
                    VecPart::Scale,
                );
                for &i in &g.weights {
                    let ch = &clip.channels[i];
                    sample_channel_in(ch, span_of(ch), &mut out.morph_weights[ch.node]);
                }
            }
            self.screw(clip, t);
            return Ok(());
        }
        for (i, ch) in clip.channels.iter().enumerate() {
            let rigid = matches!(ch.property, Property::Translation | Property::Rotation);
            if rigid && !spec {
                continue;
            }
            let span = match cursors.as_deref_mut() {
                Some(keys) => locate_from(&ch.times, t, &mut keys[i]),
                None => locate(&ch.times, t),
            };
            let local = &mut out.locals[ch.node];
            match ch.property {
                Property::Translation => local.translation = sample_vec3_fast(ch, span),
                Property::Rotation => local.rotation = sample_rotation_fast(ch, span),
                Property::Scale => local.scale = sample_vec3_fast(ch, span),
                Property::Weights => {
                    sample_channel_in(ch, span, &mut out.morph_weights[ch.node]);
                }
            }
        }
        self.screw(clip, t);
        Ok(())
    }

    /// [`InterpMode::Screw`]: the rigid part of every node with translation or rotation
    /// channels, as one screw motion between the merged keys (nothing in Spec mode).
    fn screw(&mut self, clip: &crate::scene::Clip, t: f32) {
        let out = &mut *self.output;
        if self.interp == InterpMode::Screw {
            for track in &self.bindings.rigid_tracks {
                let rest = self.rig.nodes[track.node].rest;
                let translation = track.translation.map(|i| &clip.channels[i]);
                let rotation = track.rotation.map(|i| &clip.channels[i]);
                let (r, tr) = screw_sample(translation, rotation, &rest, t);
                let local = &mut out.locals[track.node];
                local.rotation = r;
                local.translation = tr;
            }
        }
    }
}

/// Spec sampling of a node's rigid part at `t` (rest values for missing channels).
fn rigid_at(
    translation: Option<&Channel>,
    rotation: Option<&Channel>,
    rest: &Trs,
    t: f32,
) -> (Quat, Vec3) {
    (
        rotation.map_or(rest.rotation, |c| sample_rotation(c, t)),
        translation.map_or(rest.translation, |c| sample_vec3(c, t)),
    )
}

/// The screw interpolation of one node's rigid part (see [`SampleJob`]).
fn screw_sample(
    translation: Option<&Channel>,
    rotation: Option<&Channel>,
    rest: &Trs,
    t: f32,
) -> (Quat, Vec3) {
    let mut t0 = f32::NEG_INFINITY;
    let mut t1 = f32::INFINITY;
    for ch in [translation, rotation]
        .into_iter()
        .flatten()
        .filter(|c| c.interpolation != Interpolation::Step)
    {
        let times = &ch.times;
        let after = times.partition_point(|&x| x <= t);
        if after > 0 {
            t0 = t0.max(times[after - 1]);
        }
        if after < times.len() {
            t1 = t1.min(times[after]);
        }
    }
    if !(t0.is_finite() && t1.is_finite()) || t0 == t {
        return rigid_at(translation, rotation, rest, t);
    }
    let endpoint = |s: f32| {
        let tr = translation.map(|c| {
            if c.interpolation == Interpolation::Step {
                sample_vec3(c, t)
            } else {
                sample_vec3(c, s)
            }
        });
        let ro = rotation.map(|c| {
            if c.interpolation == Interpolation::Step {
                sample_rotation(c, t)
            } else {
                sample_rotation(c, s)
            }
        });
        DualQuat::from_rotation_translation(
            ro.unwrap_or(rest.rotation),
            tr.unwrap_or(rest.translation),
        )
    };
    let u = (t - t0) / (t1 - t0);
    let q = sclerp(endpoint(t0), endpoint(t1), u);
    let (r, tr) = q.to_rotation_translation();
    (r.normalize(), tr)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::anim::test_rigs::{chain, channel, clip};
    use crate::math::rotation_distance;

    fn translation_channel(interpolation: Interpolation, values: &[f32]) -> Channel {
        channel(1, Property::Translation, interpolation, &[1.0, 3.0], values)
    }

    #[test]
    fn step_linear_and_clamping() {
        let values = [0.0, 1.0, 2.0, 4.0, 5.0, 6.0];
        let step = translation_channel(Interpolation::Step, &values);
        let linear = translation_channel(Interpolation::Linear, &values);
        assert_eq!(sample_vec3(&step, 2.9), Vec3::new(0.0, 1.0, 2.0));
        assert_eq!(sample_vec3(&step, 3.0), Vec3::new(4.0, 5.0, 6.0));
        assert_eq!(sample_vec3(&linear, 1.5), Vec3::new(1.0, 2.0, 3.0));
        // Clamped before the first and after the last keyframe.
        assert_eq!(sample_vec3(&linear, -10.0), Vec3::new(0.0, 1.0, 2.0));
        assert_eq!(sample_vec3(&linear, 10.0), Vec3::new(4.0, 5.0, 6.0));
    }

    #[test]
    fn cubic_spline_matches_hermite_with_scaled_tangents() {
        // Keys at t = 1 and 3 (Δt = 2): values 0 and 1 in x, out-tangent of key 0 is 3,
        // in-tangent of key 1 is −1.
        #[rustfmt::skip]
        let values = [
            9.0, 0.0, 0.0,   0.0, 0.0, 0.0,   3.0, 0.0, 0.0,
            -1.0, 0.0, 0.0,  1.0, 0.0, 0.0,   9.0, 0.0, 0.0,
        ];
        let c = translation_channel(Interpolation::CubicSpline, &values);
        let u: f32 = 0.25;
        let (h00, h10, h01, h11) = (
            2.0 * u.powi(3) - 3.0 * u * u + 1.0,
            u.powi(3) - 2.0 * u * u + u,
            -2.0 * u.powi(3) + 3.0 * u * u,
            u.powi(3) - u * u,
        );
        let expected = h00 * 0.0 + h10 * 2.0 * 3.0 + h01 * 1.0 - h11 * 2.0;
        assert!((sample_vec3(&c, 1.5).x - expected).abs() < 1e-6);
        assert_eq!(sample_vec3(&c, 3.0).x, 1.0, "keyframe value, not a tangent");
        assert_eq!(sample_vec3(&c, 0.0).x, 0.0);
    }

    #[test]
    fn rotation_slerp_takes_short_path_and_returns_keys_exactly() {
        let a = Quat::from_rotation_y(0.2);
        // Stored with the far sign: the short path from a is still 0.2 → 1.0 rad.
        let b = -Quat::from_rotation_y(1.0);
        let ch = channel(
            1,
            Property::Rotation,
            Interpolation::Linear,
            &[0.0, 1.0],
            &[a.x, a.y, a.z, a.w, b.x, b.y, b.z, b.w],
        );
        let mid = sample_rotation(&ch, 0.5);
        assert!(rotation_distance(mid, Quat::from_rotation_y(0.6)) < 1e-5);
        assert_eq!(sample_rotation(&ch, 0.0), a.normalize());
        assert_eq!(sample_rotation(&ch, 1.0), b.normalize());
    }

    /// The glTF slerp in f64: `sin((1−u)θ)/sin θ · a + sin(uθ)/sin θ · b`, `b` negated when
    /// `a · b < 0` (the shorter arc), normalised.
    fn slerp_f64(a: Quat, b: Quat, u: f64) -> glam::DQuat {
        let (a, mut b) = (a.as_dquat().normalize(), b.as_dquat().normalize());
        if a.dot(b) < 0.0 {
            b = -b;
        }
        let theta = a.dot(b).clamp(-1.0, 1.0).acos();
        if theta < 1e-12 {
            return a;
        }
        let (wa, wb) = (
            ((1.0 - u) * theta).sin() / theta.sin(),
            (u * theta).sin() / theta.sin(),
        );
        (a * wa + b * wb).normalize()
    }

    #[test]
    fn linear_rotation_is_slerp_accurate_against_f64() {
        // Key pairs from 1e-4 rad to nearly 180° apart about random axes, random sign of
        // the far key, sampled at many fractions; the error is the rotation angle between
        // the f32 sample and the f64 slerp. nlerp (what ozz uses) is measured beside it.
        let mut rng = crate::test_rng::Xorshift::new(0x1234_5678_9abc_def1);
        let mut rand = move || rng.unit_f64();
        let (mut worst, mut worst_nlerp_wide) = (0.0f64, 0.0f64);
        for i in 0..4000 {
            let axis = |r: &mut dyn FnMut() -> f64| {
                glam::DVec3::new(r() - 0.5, r() - 0.5, r() - 0.5).normalize()
            };
            let a = glam::DQuat::from_axis_angle(axis(&mut rand), rand() * 6.0).as_quat();
            let angle = 10f64.powf(-4.0 + 4.5 * rand()).min(3.1);
            let step = glam::DQuat::from_axis_angle(axis(&mut rand), angle).as_quat();
            let b = if i % 2 == 0 { a * step } else { -(a * step) };
            let ch = channel(
                1,
                Property::Rotation,
                Interpolation::Linear,
                &[0.0, 1.0],
                &[a.x, a.y, a.z, a.w, b.x, b.y, b.z, b.w],
            );
            let u = (0.001 + 0.998 * rand()) as f32;
            let reference = slerp_f64(a, b, f64::from(u));
            // Normalised in f64 first: an f32 norm off by 6e-8 alone would read as 3e-4 rad.
            let got = sample_rotation(&ch, u).as_dquat().normalize();
            let err = 2.0 * got.dot(reference).abs().min(1.0).acos();
            worst = worst.max(err);
            if angle > 0.5 {
                let nlerp = a.lerp(if a.dot(b) < 0.0 { -b } else { b }, u).normalize();
                let nerr = 2.0
                    * nlerp
                        .as_dquat()
                        .normalize()
                        .dot(reference)
                        .abs()
                        .min(1.0)
                        .acos();
                worst_nlerp_wide = worst_nlerp_wide.max(nerr);
            }
        }
        eprintln!("LINEAR rotation: max error vs f64 slerp {worst:.3e} rad (nlerp {worst_nlerp_wide:.3e})");
        assert!(worst < MAX_SLERP_ERROR, "slerp error {worst:e} rad");
        assert!(
            worst_nlerp_wide > 100.0 * worst,
            "nlerp should be far less accurate"
        );
    }

    /// Bound on the rotation error of LINEAR rotation sampling against f64 slerp (radians).
    /// Measured: 2.6e-7 (`slerp`'s series, halving arcs wider than `cos θ < 0.7`, then
    /// renormalised; glam's `Quat::slerp` with its minimax `acos` measured 1.9e-7), against
    /// 0.14 for nlerp on keys more than 0.5 rad apart; f32 keys carry about 1e-7 themselves.
    const MAX_SLERP_ERROR: f64 = 1e-6;

    #[test]
    fn series_slerp_keeps_endpoints_short_arc_and_midpoint() {
        // Narrow and wide arcs (the wide ones halved first), both signs of the far key.
        for angle in [0.0f32, 1e-5, 0.3, 1.5, 2.4, 3.1, core::f32::consts::PI] {
            let a = Quat::from_axis_angle(Vec3::new(0.6, 0.0, 0.8), 0.4);
            let b = a * Quat::from_axis_angle(Vec3::new(-0.2, 0.9, 0.1).normalize(), angle);
            for far in [b, -b] {
                let at0 = slerp(a, far, 0.0);
                let at1 = slerp(a, far, 1.0);
                assert!(rotation_distance(at0, a) < 1e-6, "{angle}: u = 0 gives a");
                assert!(rotation_distance(at1, b) < 1e-6, "{angle}: u = 1 gives b");
                assert!((at0.length() - 1.0).abs() < 1e-6);
                // Halfway: the same angle to both ends (short arc, so at most π/2 each).
                let mid = slerp(a, far, 0.5);
                let (da, db) = (rotation_distance(mid, a), rotation_distance(mid, b));
                assert!(
                    (da - db).abs() < 1e-6 && da <= angle * 0.5 + 1e-6,
                    "{angle}"
                );
                // Continuous across the split at u = 0.5 of halved arcs.
                let (lo, hi) = (slerp(a, far, 0.5 - 1e-4), slerp(a, far, 0.5 + 1e-4));
                assert!(
                    rotation_distance(lo, hi) <= 2.1e-4 * angle + 1e-6,
                    "{angle}"
                );
            }
        }
        // At exactly 180° (a · b = 0) the far key is kept as stored.
        let (a, b) = (Quat::IDENTITY, Quat::from_xyzw(1.0, 0.0, 0.0, 0.0));
        let q = slerp(a, b, 0.5);
        assert!(q.x > 0.0 && (q.x - q.w).abs() < 1e-6, "{q}");
    }

    /// The bits of a quaternion, for exact comparisons (`-0.0` and `0.0` differ).
    fn quat_bits(q: Quat) -> [u32; 4] {
        q.to_array().map(f32::to_bits)
    }

    #[test]
    fn four_wide_rotations_are_the_one_channel_path_bit_for_bit() {
        // Random key pairs (raw, not normalised) over every kind of arc: tiny (a term or
        // two of the series), moderate, wide (halved first) and near 180° on either side
        // of the dot's sign; each group of four mixes kinds, so the lanes stop after
        // different term counts and only some halve.
        let mut rng = crate::test_rng::Xorshift::new(0x2545_f491_4f6c_dd1d);
        let key_pair = |rng: &mut crate::test_rng::Xorshift, kind: u32| -> [f32; 8] {
            let axis = Vec3::new(rng.unit() - 0.5, rng.unit() - 0.5, rng.unit() - 0.5)
                .normalize_or(Vec3::X);
            let a = Quat::from_axis_angle(axis, rng.unit() * 6.0 - 3.0);
            let other = Vec3::new(rng.unit() - 0.5, rng.unit() - 0.5, rng.unit() - 0.5)
                .normalize_or(Vec3::Y);
            let angle = match kind % 5 {
                0 => rng.unit() * 1e-3,
                1 => 0.05 + rng.unit() * 0.5,
                2 => 1.6 + rng.unit() * 1.2,
                3 => core::f32::consts::PI - rng.unit() * 1e-3,
                _ => core::f32::consts::PI + rng.unit() * 1e-3,
            };
            let mut b = Quat::from_axis_angle(other, angle) * a;
            if kind % 3 == 0 {
                b = -b;
            }
            // Unnormalised keys, as files may store them.
            let (sa, sb) = (0.5 + rng.unit(), 0.5 + rng.unit());
            let (a, b) = (a * sa, b * sb);
            [a.x, a.y, a.z, a.w, b.x, b.y, b.z, b.w]
        };
        let one = |v: &[f32; 8], u: f32| {
            let a = Quat::from_xyzw(v[0], v[1], v[2], v[3]).normalize();
            let b = Quat::from_xyzw(v[4], v[5], v[6], v[7]).normalize();
            slerp(a, b, u)
        };
        let mut halved_mixed = 0;
        let mut terms_mixed = 0;
        if crate::anim::lanes::FOUR_WIDE {
            for group in 0..8000u32 {
                let keys: [[f32; 8]; 4] = core::array::from_fn(|l| {
                    key_pair(
                        &mut rng,
                        group
                            .wrapping_mul(7)
                            .wrapping_add(l as u32 * (1 + group % 4)),
                    )
                });
                // Spans just after or before a key (`u` within 1e-6 of 0 or 1) are where a
                // lane's own term count shows in its bits: a weight of 1e-7 still changes
                // with the terms after its stop.
                let u = match group % 9 {
                    0 => 0.0,
                    1 => 1.0,
                    2 => 0.5,
                    3 | 6 => 1e-8 * (1.0 + 99.0 * rng.unit()),
                    4 | 7 => 1.0 - 6e-8 * (1.0 + 99.0 * rng.unit()),
                    5 => 1e-4 * rng.unit(),
                    _ => rng.unit(),
                };
                let got = slerp_four(core::array::from_fn(|l| &keys[l]), u);
                for l in 0..4 {
                    assert_eq!(
                        quat_bits(got[l]),
                        quat_bits(one(&keys[l], u)),
                        "group {group}, lane {l}, u {u}: {:?}",
                        keys[l]
                    );
                }
                let cosines: Vec<f32> = keys
                    .iter()
                    .map(|v| {
                        let a = Quat::from_slice(&v[..4]).normalize();
                        a.dot(Quat::from_slice(&v[4..]).normalize()).abs()
                    })
                    .collect();
                let halves = cosines.iter().filter(|&&x| x < SLERP_HALVE_BELOW).count();
                halved_mixed += usize::from(halves > 0 && halves < 4);
                terms_mixed += usize::from(
                    cosines.iter().any(|&x| x > 0.999_999) && cosines.iter().any(|&x| x < 0.9),
                );
            }
            // The groups did exercise the per-lane selects.
            assert!(
                halved_mixed > 1000 && terms_mixed > 500,
                "{halved_mixed} {terms_mixed}"
            );
        }

        // A key group's rotation list as `SampleJob` walks it: LINEAR channels in runs not a
        // multiple of four, interleaved with STEP and CUBICSPLINE channels and one whose key
        // count differs from the group's, at keys and between them.
        let times = [0.0, 0.5, 1.0];
        let kinds = [
            Interpolation::Linear,
            Interpolation::Linear,
            Interpolation::Step,
            Interpolation::Linear,
            Interpolation::Linear,
            Interpolation::Linear,
            Interpolation::Linear,
            Interpolation::Linear,
            Interpolation::CubicSpline,
            Interpolation::Linear,
            Interpolation::Linear,
            Interpolation::Linear,
            Interpolation::Linear,
            Interpolation::Linear,
            Interpolation::Linear,
            Interpolation::Linear,
            Interpolation::Linear,
            Interpolation::Linear,
        ];
        let mut channels: Vec<Channel> = kinds
            .iter()
            .enumerate()
            .map(|(node, &interpolation)| {
                let (p, q) = (
                    key_pair(&mut rng, node as u32),
                    key_pair(&mut rng, node as u32 + 2),
                );
                let keys = [&p[..4], &p[4..], &q[..4]];
                let values: Vec<f32> = match interpolation {
                    Interpolation::CubicSpline => keys
                        .iter()
                        .flat_map(|k| [0.1, -0.2, 0.3, 0.0].iter().chain(*k).chain(&[0.0; 4]))
                        .copied()
                        .collect(),
                    _ => keys.concat(),
                };
                channel(node, Property::Rotation, interpolation, &times, &values)
            })
            .collect();
        // Node 12's channel has its own (two-key) grid.
        channels[12].times = vec![0.0, 1.0];
        channels[12].values.truncate(8);
        for count in [1, 2, 3, 4, 5, 7, 8, 9, 13, 18] {
            let list: Vec<usize> = (0..count).collect();
            for t in [0.0, 0.5, 1.0, 0.1, 0.25, 0.3, 0.77, 0.999] {
                let span = locate(&times, t);
                let mut got = vec![Trs::IDENTITY; kinds.len()];
                sample_rotations(&channels, &list, times.len(), span, t, &mut got);
                for &i in &list {
                    let ch = &channels[i];
                    let own = if ch.times.len() == times.len() {
                        span
                    } else {
                        locate(&ch.times, t)
                    };
                    assert_eq!(
                        quat_bits(got[i].rotation),
                        quat_bits(sample_rotation_fast(ch, own)),
                        "{count} channels, channel {i}, t {t}"
                    );
                }
            }
        }
    }

    #[test]
    fn cubic_rotation_is_renormalised() {
        let (a, b) = (Quat::IDENTITY, Quat::from_rotation_x(1.2));
        let z = [0.0f32; 4];
        let mut values = Vec::new();
        for q in [a, b] {
            values.extend(z);
            values.extend([q.x, q.y, q.z, q.w]);
            values.extend(z);
        }
        let ch = channel(
            1,
            Property::Rotation,
            Interpolation::CubicSpline,
            &[0.0, 1.0],
            &values,
        );
        let q = sample_rotation(&ch, 0.3);
        assert!((q.length() - 1.0).abs() < 1e-6);
    }

    #[test]
    fn cursor_locate_equals_search_in_every_order() {
        // Uneven keys, a single key, and times at, between, before and after them, visited
        // forward in small and large steps, backward, and in a scrambled order.
        let uneven = [0.0, 0.1, 0.15, 0.5, 0.55, 0.6, 2.0, 2.01, 3.0];
        let single = [1.0];
        for times in [&uneven[..], &single[..]] {
            let mut probes: Vec<f32> = times.to_vec();
            probes.extend((0..400).map(|i| -0.5 + i as f32 * 0.01));
            let mut orders = vec![probes.clone()];
            let mut backward = probes.clone();
            backward.reverse();
            orders.push(backward);
            let mut rng = crate::test_rng::Xorshift::new(0x2545_f491_4f6c_dd1d);
            let mut scrambled = probes.clone();
            for i in (1..scrambled.len()).rev() {
                scrambled.swap(i, rng.below(i as u64 + 1) as usize);
            }
            orders.push(scrambled);
            orders.push(probes.iter().step_by(37).copied().collect());
            for order in &orders {
                let mut cursor = 0;
                for &t in order {
                    assert_eq!(
                        locate_from(times, t, &mut cursor),
                        locate(times, t),
                        "t={t}"
                    );
                }
            }
        }
    }

    /// Samples every channel one by one in clip order with the public per-channel
    /// functions, onto the rest pose: the pose the key-grid plan must reproduce.
    fn channel_by_channel(rig: &Rig, clip: usize, t: f32) -> LocalPose {
        let mut pose = LocalPose::rest(rig);
        let data = &rig.clips[clip];
        let t = map_time(data.start, data.end, t, PlayMode::Loop);
        for ch in &data.channels {
            pose.animated[ch.node] = true;
            let local = &mut pose.locals[ch.node];
            match ch.property {
                Property::Translation => local.translation = sample_vec3(ch, t),
                Property::Rotation => local.rotation = sample_rotation(ch, t),
                Property::Scale => local.scale = sample_vec3(ch, t),
                Property::Weights => sample_channel(ch, t, &mut pose.morph_weights[ch.node]),
            }
        }
        pose
    }

    #[test]
    fn key_grid_plan_equals_channel_by_channel_sampling() {
        use crate::anim::test_rigs::chain_with_morph;
        let mut rig = chain_with_morph(4);
        let grid = [0.0, 0.25, 0.5, 1.0];
        let other = [0.0, 0.4, 1.0];
        let rot = |a: f32, axis: Vec3| {
            let q = Quat::from_axis_angle(axis, a);
            [q.x, q.y, q.z, q.w]
        };
        let rotations = |axis: Vec3, n: usize| -> Vec<f32> {
            (0..n).flat_map(|k| rot(0.9 * k as f32, axis)).collect()
        };
        let ramp =
            |n: usize, c: usize| -> Vec<f32> { (0..n * c).map(|i| 0.1 * i as f32 - 0.3).collect() };
        let mut weights = channel(
            1,
            Property::Weights,
            Interpolation::Linear,
            &grid,
            &ramp(4, 2),
        );
        weights.components = 2;
        let channels = vec![
            channel(
                1,
                Property::Rotation,
                Interpolation::Linear,
                &grid,
                &rotations(Vec3::Z, 4),
            ),
            channel(
                2,
                Property::Rotation,
                Interpolation::Step,
                &grid,
                &rotations(Vec3::X, 4),
            ),
            channel(
                3,
                Property::Translation,
                Interpolation::Linear,
                &other,
                &ramp(3, 3),
            ),
            // Overridden by the later channel of node 2's rotation below.
            channel(
                2,
                Property::Rotation,
                Interpolation::Linear,
                &grid,
                &rotations(Vec3::Y, 4),
            ),
            channel(
                1,
                Property::Scale,
                Interpolation::Linear,
                &other,
                &ramp(3, 3),
            ),
            channel(
                4,
                Property::Translation,
                Interpolation::CubicSpline,
                &grid,
                &ramp(4, 9),
            ),
            channel(
                3,
                Property::Rotation,
                Interpolation::Linear,
                &other,
                &rotations(Vec3::X, 3),
            ),
            weights,
            // The last of node 2's rotations: this one wins.
            channel(
                2,
                Property::Rotation,
                Interpolation::Linear,
                &other,
                &rotations(Vec3::Y, 3),
            ),
        ];
        rig.clips.push(clip(channels));
        let index = rig.clips.len() - 1;
        let bindings = ClipBindings::new(&rig, index).unwrap();
        assert_eq!(bindings.plan.groups.len(), 2, "{:?}", bindings.plan);
        let mut cursors = KeyCursors::default();
        let mut with_cursors = LocalPose::rest(&rig);
        let mut searched = LocalPose::rest(&rig);
        // Forward in small steps (across loop wraps), then backward, then seeks.
        let mut times: Vec<f32> = (0..300).map(|i| i as f32 * 0.013).collect();
        times.extend((0..100).rev().map(|i| i as f32 * 0.02));
        times.extend([0.25, 0.5, 1.0, 0.0, -0.7, 5.25, 0.4]);
        for &t in &times {
            let expected = channel_by_channel(&rig, index, t);
            for (pose, cursors) in [
                (&mut with_cursors, Some(&mut cursors)),
                (&mut searched, None),
            ] {
                let mut job = SampleJob {
                    rig: &rig,
                    bindings: &bindings,
                    time: t,
                    play: PlayMode::Loop,
                    interp: InterpMode::Spec,
                    output: pose,
                };
                match cursors {
                    Some(c) => job.run_with_cursors(c).unwrap(),
                    None => job.run().unwrap(),
                }
                // Bit for bit (`Trs` compares f32 with ==; the values are finite).
                assert_eq!(*pose, expected, "t={t}");
            }
        }
    }

    #[test]
    fn play_modes_map_time() {
        assert_eq!(map_time(1.0, 3.0, 0.0, PlayMode::Clamp), 1.0);
        assert_eq!(map_time(1.0, 3.0, 5.0, PlayMode::Clamp), 3.0);
        assert_eq!(map_time(1.0, 3.0, 3.5, PlayMode::Loop), 1.5);
        assert_eq!(map_time(1.0, 3.0, 3.0, PlayMode::Loop), 1.0);
        assert_eq!(map_time(1.0, 3.0, 0.5, PlayMode::Loop), 2.5);
        assert_eq!(map_time(1.0, 3.0, 3.5, PlayMode::PingPong), 2.5);
        assert_eq!(map_time(1.0, 3.0, 5.5, PlayMode::PingPong), 1.5);
        assert_eq!(map_time(1.0, 3.0, 0.5, PlayMode::PingPong), 1.5);
        assert_eq!(map_time(2.0, 2.0, 7.0, PlayMode::Loop), 2.0);
    }

    fn screw_rig(t_times: &[f32], t_values: &[f32]) -> Rig {
        let mut rig = chain(1);
        let (a, b) = (Quat::IDENTITY, Quat::from_rotation_z(1.5));
        rig.clips = vec![clip(vec![
            channel(
                1,
                Property::Rotation,
                Interpolation::Linear,
                &[0.0, 1.0],
                &[a.x, a.y, a.z, a.w, b.x, b.y, b.z, b.w],
            ),
            channel(
                1,
                Property::Translation,
                Interpolation::Linear,
                t_times,
                t_values,
            ),
        ])];
        rig
    }

    fn sample(rig: &Rig, time: f32, interp: InterpMode) -> Trs {
        let bindings = ClipBindings::new(rig, 0).unwrap();
        let mut out = LocalPose::rest(rig);
        SampleJob {
            rig,
            bindings: &bindings,
            time,
            play: PlayMode::Clamp,
            interp,
            output: &mut out,
        }
        .run()
        .unwrap();
        out.locals[1]
    }

    #[test]
    fn screw_interpolates_rigid_part_between_keys() {
        let rig = screw_rig(&[0.0, 1.0], &[0.0, 0.0, 0.0, 2.0, 0.0, 0.0]);
        let spec = sample(&rig, 0.5, InterpMode::Spec);
        let screw = sample(&rig, 0.5, InterpMode::Screw);
        let dq = |r: Quat, t: Vec3| DualQuat::from_rotation_translation(r, t);
        let expected = sclerp(
            dq(Quat::IDENTITY, Vec3::ZERO),
            dq(Quat::from_rotation_z(1.5), Vec3::new(2.0, 0.0, 0.0)),
            0.5,
        );
        assert!(rotation_distance(screw.rotation, expected.rotation()) < 1e-5);
        assert!(screw.translation.abs_diff_eq(expected.translation(), 1e-5));
        // Same rotation as slerp, but the translation follows the screw's helix.
        assert!(rotation_distance(screw.rotation, spec.rotation) < 1e-5);
        assert!(screw.translation.distance(spec.translation) > 0.05);
        // At keys and outside the range both modes agree.
        for t in [0.0, 1.0, 2.0, -1.0] {
            let (a, b) = (
                sample(&rig, t, InterpMode::Spec),
                sample(&rig, t, InterpMode::Screw),
            );
            assert!(rotation_distance(a.rotation, b.rotation) < 1e-6);
            assert!(a.translation.abs_diff_eq(b.translation, 1e-6));
        }
    }

    #[test]
    fn screw_uses_union_of_key_times() {
        // Translation has an extra key at 0.5: screw between 0.5 and 1.0 must start from the
        // spec pose at 0.5 (rotation interpolated there by its own rule).
        let rig = screw_rig(&[0.0, 0.5, 1.0], &[0.0; 9]);
        let at_union_key = sample(&rig, 0.5, InterpMode::Screw);
        assert!(rotation_distance(at_union_key.rotation, Quat::from_rotation_z(0.75)) < 1e-5);
        let inside = sample(&rig, 0.75, InterpMode::Screw);
        assert!(rotation_distance(inside.rotation, Quat::from_rotation_z(1.125)) < 1e-5);
        // Pure rotation about the node's origin: translation stays 0.
        assert!(inside.translation.length() < 1e-5);
    }

    #[test]
    fn bindings_reject_every_invalid_channel() {
        let base = chain(1);
        let good = channel(
            1,
            Property::Translation,
            Interpolation::Linear,
            &[0.0, 1.0],
            &[0.0; 6],
        );
        type Check = fn(&AnimError) -> bool;
        let cases: Vec<(Channel, Check)> = vec![
            (
                Channel {
                    node: 9,
                    ..good.clone()
                },
                |e| matches!(e, AnimError::ChannelNode { node: 9, .. }),
            ),
            (
                Channel {
                    times: vec![],
                    values: vec![],
                    ..good.clone()
                },
                |e| matches!(e, AnimError::NoKeyframes { .. }),
            ),
            (
                Channel {
                    times: vec![1.0, 1.0],
                    ..good.clone()
                },
                |e| matches!(e, AnimError::KeyframeTimes { key: 1, .. }),
            ),
            (
                Channel {
                    times: vec![0.0, f32::NAN],
                    ..good.clone()
                },
                |e| matches!(e, AnimError::KeyframeTimes { key: 1, .. }),
            ),
            (
                Channel {
                    components: 4,
                    ..good.clone()
                },
                |e| {
                    matches!(
                        e,
                        AnimError::ChannelComponents {
                            expected: 3,
                            actual: 4,
                            ..
                        }
                    )
                },
            ),
            (
                Channel {
                    values: vec![0.0; 5],
                    ..good.clone()
                },
                |e| {
                    matches!(
                        e,
                        AnimError::ChannelValueCount {
                            expected: 6,
                            actual: 5,
                            ..
                        }
                    )
                },
            ),
            (
                Channel {
                    interpolation: Interpolation::CubicSpline,
                    ..good.clone()
                },
                |e| matches!(e, AnimError::ChannelValueCount { expected: 18, .. }),
            ),
            (
                Channel {
                    values: vec![0.0, 0.0, f32::INFINITY, 0.0, 0.0, 0.0],
                    ..good.clone()
                },
                |e| matches!(e, AnimError::NonFiniteValue { index: 2, .. }),
            ),
            (
                Channel {
                    property: Property::Weights,
                    ..good.clone()
                },
                |e| matches!(e, AnimError::ChannelComponents { expected: 0, .. }),
            ),
        ];
        for (i, (ch, expected)) in cases.into_iter().enumerate() {
            let mut rig = base.clone();
            rig.clips = vec![clip(vec![good.clone(), ch])];
            let err = ClipBindings::new(&rig, 0).unwrap_err();
            assert!(expected(&err), "case {i}: unexpected {err:?}");
        }
        let mut rig = base.clone();
        rig.clips = vec![clip(vec![good])];
        assert!(ClipBindings::new(&rig, 0).is_ok());
        assert!(matches!(
            ClipBindings::new(&rig, 1),
            Err(AnimError::ClipOutOfRange { clip: 1, count: 1 })
        ));
    }
}
