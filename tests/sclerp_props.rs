//! Property tests of ScLERP, DLB and DIB (`rigblend::math::dual_quat`). Each test prints the
//! worst error it saw (run with `--nocapture`).

use std::sync::Mutex;

use glam::{Quat, Vec3};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use rigblend::math::{dib, dlb, rotation_distance, sclerp, slerp, DibSettings, DualQuat};

const CASES: u32 = 512;

fn runner() -> TestRunner {
    TestRunner::new(Config {
        cases: CASES,
        failure_persistence: None,
        ..Config::default()
    })
}

fn unit_vector() -> impl Strategy<Value = Vec3> {
    (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0)
        .prop_filter("not too short", |(x, y, z)| x * x + y * y + z * z > 1e-3)
        .prop_map(|(x, y, z)| Vec3::new(x, y, z).normalize())
}

fn rotation(max_angle: f32) -> impl Strategy<Value = Quat> {
    (unit_vector(), 0.0f32..max_angle).prop_map(|(axis, angle)| Quat::from_axis_angle(axis, angle))
}

fn translation() -> impl Strategy<Value = Vec3> {
    (unit_vector(), 0.0f32..10.0).prop_map(|(d, m)| d * m)
}

fn motion() -> impl Strategy<Value = DualQuat> {
    (rotation(core::f32::consts::PI), translation())
        .prop_map(|(r, t)| DualQuat::from_rotation_translation(r, t))
}

/// Rotation angle and translation distance between two motions.
fn gap(a: DualQuat, b: DualQuat) -> (f32, f32) {
    let (ra, ta) = a.to_rotation_translation();
    let (rb, tb) = b.to_rotation_translation();
    (rotation_distance(ra, rb), (ta - tb).length())
}

/// Runs a property, records the worst value it returns, prints it, and fails on error.
fn check<S: Strategy>(
    name: &str,
    strategy: S,
    test: impl Fn(S::Value) -> Result<f32, TestCaseError>,
) where
    S::Value: core::fmt::Debug,
{
    let worst = Mutex::new(0.0f32);
    let result = runner().run(&strategy, |v| {
        let e = test(v)?;
        let mut w = worst.lock().unwrap();
        *w = w.max(e);
        Ok(())
    });
    println!("{name}: worst {:e}", worst.into_inner().unwrap());
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
}

#[test]
fn sclerp_endpoints_are_exact() {
    check(
        "sclerp endpoints (rad + m)",
        (motion(), motion()),
        |(a, b)| {
            // Rounding scales with the largest translation involved, at either end.
            let bound = 1e-5 * a.translation().length().max(b.translation().length()) + 1e-6;
            let (r0, t0) = gap(sclerp(a, b, 0.0), a);
            let (r1, t1) = gap(sclerp(a, b, 1.0), b);
            prop_assert!(r0 <= 1e-5 && t0 <= bound, "t=0: {r0} {t0}");
            prop_assert!(r1 <= 1e-5 && t1 <= bound, "t=1: {r1} {t1}");
            Ok(r0.max(r1).max(t0).max(t1))
        },
    );
}

#[test]
fn sclerp_of_pure_rotations_is_slerp() {
    let s = (rotation(3.1), rotation(3.1), 0.0f32..1.0);
    check("sclerp vs slerp, pure rotations (rad)", s, |(ra, rb, t)| {
        let a = DualQuat::from_rotation(ra);
        let b = DualQuat::from_rotation(rb);
        let m = sclerp(a, b, t);
        let d = rotation_distance(m.rotation(), slerp(ra, rb, t));
        prop_assert!(d <= 1e-5, "rotation {d}");
        prop_assert!(
            m.translation().length() <= 1e-6,
            "translation {}",
            m.translation()
        );
        Ok(d)
    });
}

#[test]
fn sclerp_of_pure_translations_is_lerp() {
    let s = (rotation(3.1), translation(), translation(), 0.0f32..1.0);
    check("sclerp vs lerp, same rotation (m)", s, |(r, ta, tb, t)| {
        let m = sclerp(
            DualQuat::from_rotation_translation(r, ta),
            DualQuat::from_rotation_translation(r, tb),
            t,
        );
        let expected = ta.lerp(tb, t);
        let e = (m.translation() - expected).length();
        prop_assert!(e <= 1e-5 * expected.length().max(ta.length()) + 1e-5, "{e}");
        prop_assert!(rotation_distance(m.rotation(), r) <= 1e-5);
        Ok(e)
    });
}

#[test]
fn sclerp_equal_steps_have_equal_twists() {
    check(
        "sclerp step twist spread (rad + m)",
        (motion(), motion()),
        |(a, b)| {
            const STEPS: usize = 8;
            let poses: Vec<DualQuat> = (0..=STEPS)
                .map(|k| sclerp(a, b, k as f32 / STEPS as f32))
                .collect();
            let first = (poses[0].conjugate() * poses[1]).log();
            let mut worst = 0.0f32;
            for w in poses.windows(2) {
                let xi = (w[0].conjugate() * w[1]).log();
                let dw = (xi.omega - first.omega).length();
                let dv = (xi.v - first.v).length();
                prop_assert!(
                    dw <= 1e-5
                        && dv
                            <= 1e-5
                                * (1.0 + a.translation().length().max(b.translation().length())),
                    "step twist {xi:?} vs {first:?}"
                );
                worst = worst.max(dw).max(dv);
            }
            Ok(worst)
        },
    );
}

#[test]
fn sclerp_takes_the_short_path_for_antipodal_inputs() {
    check(
        "sclerp antipodal (rad + m)",
        (motion(), motion(), 0.0f32..1.0),
        |(a, b, t)| {
            let m = sclerp(a, b, t);
            let (r, d) = gap(sclerp(a, b.negate(), t), m);
            prop_assert!(r <= 1e-5 && d <= 1e-5, "sign of b matters: {r} {d}");
            let (r2, d2) = gap(sclerp(a.negate(), b, t), m);
            prop_assert!(r2 <= 1e-5 && d2 <= 1e-5, "sign of a matters: {r2} {d2}");
            // Short path: the rotation turned so far is t times the (≤ π) angle between a and b.
            let total = rotation_distance(a.rotation(), b.rotation());
            let sofar = rotation_distance(a.rotation(), m.rotation());
            prop_assert!(
                (sofar - t * total).abs() <= 2e-5,
                "{sofar} vs {t} × {total}"
            );
            Ok(r.max(d).max(r2).max(d2))
        },
    );
}

/// A second motion within `max_angle` of the first (relative rotation), anywhere in space.
fn pair_within(max_angle: f32) -> impl Strategy<Value = (DualQuat, DualQuat)> {
    (motion(), rotation(max_angle), translation())
        .prop_map(|(a, r, t)| (a, a * DualQuat::from_rotation_translation(r, t)))
}

#[test]
fn dlb_of_two_stays_close_to_sclerp() {
    // DLB is the normalised chord, ScLERP the arc; their rotations part by about a cubic in
    // the relative angle. In exact arithmetic the largest gap over the weight is 5.8e-4 rad
    // at 30°, 1.0e-3 at 36° and 1.6e-2 at 90°, so "within 1e-3 rad" holds below 36° only;
    // the test checks 1e-3 below 30° and 2e-2 below 90° and prints what it saw.
    for (max_deg, bound) in [(30.0f32, 1e-3f32), (90.0, 2e-2)] {
        check(
            &format!("dlb vs sclerp rotation below {max_deg}° (rad)"),
            (pair_within(max_deg.to_radians()), 0.0f32..1.0),
            |((a, b), w)| {
                let blended = dlb(&[(a, 1.0 - w), (b, w)]);
                let exact = sclerp(a, b, w);
                let d = rotation_distance(blended.rotation(), exact.rotation());
                prop_assert!(d <= bound, "{d}");
                Ok(d)
            },
        );
    }
}

#[test]
fn dib_of_two_is_sclerp() {
    let s = (pair_within(3.0), 0.0f32..1.0);
    check("dib(2) vs sclerp (rad + m)", s, |((a, b), w)| {
        let avg = dib(&[(a, 1.0 - w), (b, w)], DibSettings::default());
        let (r, d) = gap(avg, sclerp(a, b, w));
        let scale = a.translation().length().max(b.translation().length());
        prop_assert!(r <= 1e-5 && d <= 1e-5 * (1.0 + scale), "{r} {d}");
        Ok(r.max(d))
    });
}

#[test]
fn dib_does_not_depend_on_input_order() {
    let inputs = (
        motion(),
        proptest::collection::vec((rotation(1.2), translation(), 0.05f32..1.0), 3..7),
    )
        .prop_flat_map(|(base, rest)| {
            let v: Vec<(DualQuat, f32)> = rest
                .into_iter()
                .map(|(r, t, w)| (base * DualQuat::from_rotation_translation(r, t), w))
                .collect();
            (Just(v.clone()), Just(v).prop_shuffle(), any::<bool>())
        });
    check(
        "dib permutation gap (rad + m)",
        inputs,
        |(v, mut shuffled, flip)| {
            if flip {
                // Antipodal representatives must not matter either.
                for (q, _) in &mut shuffled {
                    *q = q.negate();
                }
            }
            let a = dib(&v, DibSettings::default());
            let b = dib(&shuffled, DibSettings::default());
            let (r, d) = gap(a, b);
            prop_assert!(
                r <= 1e-5 && d <= 1e-5 * (1.0 + a.translation().length()),
                "{r} {d}"
            );
            Ok(r.max(d))
        },
    );
}

#[test]
fn dual_quat_screw_power_and_log_exp_round_trip() {
    check("screw/power/log-exp round trips (rad + m)", motion(), |q| {
        let scale = 1.0 + q.translation().length();
        let (r1, d1) = gap(DualQuat::from_screw(q.screw()), q);
        prop_assert!(r1 <= 1e-5 && d1 <= 1e-5 * scale, "screw {r1} {d1}");
        let (r2, d2) = gap(DualQuat::exp(q.log()), q);
        prop_assert!(r2 <= 1e-5 && d2 <= 1e-5 * scale, "log/exp {r2} {d2}");
        // q^½ has at most half of q's ≤ π angle, so squaring it gives q back.
        let half = q.powf(0.5);
        let (r3, d3) = gap(half * half, q);
        prop_assert!(r3 <= 1e-5 && d3 <= 1e-5 * scale, "power {r3} {d3}");
        // The screw axis is fixed by the motion (for a real rotation): points on it only
        // slide along it.
        let s = q.screw();
        if s.angle > 1e-3 {
            let moved = q.transform_point(s.point);
            let slide = moved - s.point;
            prop_assert!(
                (slide - s.axis * s.displacement).length() <= 1e-5 * (scale + s.point.length()),
                "axis point moved off its line: {slide} vs {}",
                s.axis * s.displacement
            );
        }
        Ok(r1.max(d1).max(r2).max(d2).max(r3).max(d3))
    });
}
