//! Property tests of `rigblend::math::convert`: round trips between every pair of rotation
//! forms (3 + 24 Euler variants) and every pair of rigid forms (3 + 24 Euler-position
//! variants), plus rotation ↔ rigid with zero translation, over random inputs and the hard
//! regions (θ < 1e-6, |θ − π| < 1e-5, Euler middle angle within 1e-6 (and 1e-2) of gimbal lock,
//! quaternions of norm far from 1).
//!
//! Errors are measured against an independent f64 reading of the input numbers (elemental
//! rotation products, glam's f64 quaternion → matrix, the power series of the 4×4 twist
//! hat), not against the library's own decoders. Bounds (f32 outputs): rotation distance
//! ≤ 1e-5 rad, translation error ≤ 1e-5·|t| + 1e-6. Run with `--nocapture` to see the worst
//! case per conversion family.

use std::collections::BTreeMap;
use std::sync::Mutex;

use glam::{DMat3, DMat4, DQuat, DVec3, DVec4};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use rigblend::math::Axis;
use rigblend::math::{convert, EulerConvention, EulerSequence, Form};

const ROTATION_BOUND: f64 = 1e-5;

fn translation_bound(t: DVec3) -> f64 {
    1e-5 * t.length() + 1e-6
}

// ---------- independent reference readings ----------

fn rows(v: &[f64], stride: usize) -> DMat3 {
    DMat3::from_cols(
        DVec3::new(v[0], v[stride], v[2 * stride]),
        DVec3::new(v[1], v[stride + 1], v[2 * stride + 1]),
        DVec3::new(v[2], v[stride + 2], v[2 * stride + 2]),
    )
}

fn elemental(axis: Axis, angle: f64) -> DMat3 {
    match axis {
        Axis::X => DMat3::from_rotation_x(angle),
        Axis::Y => DMat3::from_rotation_y(angle),
        Axis::Z => DMat3::from_rotation_z(angle),
    }
}

fn euler_matrix(conv: EulerConvention, seq: EulerSequence, a: &[f64]) -> DMat3 {
    let [p, q, r] = seq.axes();
    match conv {
        EulerConvention::Intrinsic => elemental(p, a[0]) * elemental(q, a[1]) * elemental(r, a[2]),
        EulerConvention::Extrinsic => elemental(r, a[2]) * elemental(q, a[1]) * elemental(p, a[0]),
    }
}

fn quat_matrix(v: &[f64]) -> DMat3 {
    DMat3::from_quat(DQuat::from_xyzw(v[1], v[2], v[3], v[0]).normalize())
}

/// `exp` of the 4×4 twist hat by its power series (|ω| ≤ a few radians: converges quickly).
fn twist_exp(v: &[f64]) -> (DMat3, DVec3) {
    let (w, u) = (DVec3::new(v[0], v[1], v[2]), DVec3::new(v[3], v[4], v[5]));
    let hat = DMat4::from_cols(
        DVec4::new(0.0, w.z, -w.y, 0.0),
        DVec4::new(-w.z, 0.0, w.x, 0.0),
        DVec4::new(w.y, -w.x, 0.0, 0.0),
        u.extend(0.0),
    );
    let mut term = DMat4::IDENTITY;
    let mut sum = DMat4::IDENTITY;
    for k in 1..40 {
        term = term * hat * (1.0 / k as f64);
        sum += term;
    }
    (DMat3::from_mat4(sum), sum.w_axis.truncate())
}

/// The rotation and translation the numbers of `form` stand for, read independently.
fn reference(form: Form, values: &[f32]) -> (DMat3, DVec3) {
    let v: Vec<f64> = values.iter().map(|&x| x as f64).collect();
    match form {
        Form::Matrix => (rows(&v, 3), DVec3::ZERO),
        Form::Quat => (quat_matrix(&v), DVec3::ZERO),
        Form::AxisAngle => (
            DMat3::from_quat(DQuat::from_scaled_axis(DVec3::new(v[0], v[1], v[2]))),
            DVec3::ZERO,
        ),
        Form::Euler(c, s) => (euler_matrix(c, s, &v), DVec3::ZERO),
        Form::Homogeneous => (rows(&v, 4), DVec3::new(v[3], v[7], v[11])),
        Form::Twist => twist_exp(&v),
        Form::DualQuat => {
            let r = DQuat::from_xyzw(v[1], v[2], v[3], v[0]);
            let d = DQuat::from_xyzw(v[5], v[6], v[7], v[4]);
            let t = d * r.conjugate() * (2.0 / r.length_squared());
            (DMat3::from_quat(r.normalize()), DVec3::new(t.x, t.y, t.z))
        }
        Form::EulerPosition(c, s) => (euler_matrix(c, s, &v), DVec3::new(v[3], v[4], v[5])),
    }
}

/// The angle of `aᵀ b`, from atan2 of its skew and symmetric parts (accurate at 0 and π).
fn angle_between(a: &DMat3, b: &DMat3) -> f64 {
    let m = a.transpose() * *b;
    let skew = DVec3::new(
        m.y_axis.z - m.z_axis.y,
        m.z_axis.x - m.x_axis.z,
        m.x_axis.y - m.y_axis.x,
    );
    let cos = 0.5 * (m.x_axis.x + m.y_axis.y + m.z_axis.z - 1.0);
    (0.5 * skew.length()).atan2(cos)
}

// ---------- worst-case bookkeeping ----------

#[derive(Default, Clone, Copy)]
struct Worst {
    rotation: f64,
    translation: f64,
    /// Translation error as a fraction of its bound.
    translation_ratio: f64,
    count: u64,
}

fn family(form: Form) -> &'static str {
    match form {
        Form::Matrix => "matrix",
        Form::Quat => "quat",
        Form::AxisAngle => "axis-angle",
        Form::Euler(EulerConvention::Intrinsic, _) => "euler:intrinsic",
        Form::Euler(EulerConvention::Extrinsic, _) => "euler:extrinsic",
        Form::Homogeneous => "homogeneous",
        Form::Twist => "twist",
        Form::DualQuat => "dual-quat",
        Form::EulerPosition(EulerConvention::Intrinsic, _) => "euler-position:intrinsic",
        Form::EulerPosition(EulerConvention::Extrinsic, _) => "euler-position:extrinsic",
    }
}

type Table = BTreeMap<(&'static str, &'static str), Worst>;

/// Worst cases over the whole test binary, printed by each test for its own region.
static SEEN: Mutex<BTreeMap<String, Table>> = Mutex::new(BTreeMap::new());

fn print_table(title: &str, table: &Table) {
    println!("worst-case errors, {title} (from -> to: rotation rad, translation abs, translation/bound, checks)");
    for ((from, to), w) in table {
        println!(
            "  {from:>26} -> {to:<26} {:9.2e} {:9.2e} {:6.3} {}",
            w.rotation, w.translation, w.translation_ratio, w.count
        );
    }
}

// ---------- generators ----------

/// Where in rotation space a case lies.
#[derive(Clone, Copy, Debug)]
enum Region {
    Random,
    NearZero,
    NearPi,
    GimbalLock,
}

#[derive(Clone, Debug)]
struct Case {
    /// The truth rotation (unit).
    rotation: DQuat,
    /// The truth translation.
    translation: DVec3,
    /// For gimbal-lock cases: the locked sequence and its raw angles.
    locked: Option<(EulerConvention, EulerSequence, [f64; 3])>,
    /// Scale applied to quaternion (and dual-quaternion) inputs: norm far from 1.
    quat_scale: f64,
}

fn unit_vector() -> impl Strategy<Value = DVec3> {
    (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0)
        .prop_filter("not too short", |(x, y, z)| x * x + y * y + z * z > 1e-4)
        .prop_map(|(x, y, z)| DVec3::new(x, y, z).normalize())
}

fn case(region: Region, rigid: bool) -> impl Strategy<Value = Case> {
    let rotation_parts = (
        unit_vector(),
        0.0f64..1.0,
        (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0),
        (
            0usize..24,
            -core::f64::consts::PI..core::f64::consts::PI,
            -core::f64::consts::PI..core::f64::consts::PI,
            -1.0f64..1.0,
            any::<bool>(),
        ),
    );
    let translation_parts = (unit_vector(), -3.0f64..2.0, 0u8..4);
    let scale = prop_oneof![Just(1.0), -3.0f64..3.0];
    (rotation_parts, translation_parts, scale).prop_map(
        move |((axis, u, q4, (seq_i, a1, a3, d, lock_sign)), (t_dir, t_exp, t_kind), s_exp)| {
            let mut locked = None;
            let rotation = match region {
                Region::Random => {
                    let q = DQuat::from_xyzw(q4.0, q4.1, q4.2, q4.3);
                    if q.length() < 1e-3 {
                        DQuat::IDENTITY
                    } else {
                        q.normalize()
                    }
                }
                // θ ∈ [0, 1e-6], with 0 itself at u < 0.05.
                Region::NearZero => {
                    DQuat::from_axis_angle(axis, if u < 0.05 { 0.0 } else { 1e-6 * u })
                }
                // θ ∈ [π − 1e-5, π], with π itself at u < 0.05.
                Region::NearPi => DQuat::from_axis_angle(
                    axis,
                    core::f64::consts::PI - if u < 0.05 { 0.0 } else { 1e-5 * u },
                ),
                Region::GimbalLock => {
                    let conv = EulerConvention::ALL[seq_i / 12];
                    let seq = EulerSequence::ALL[seq_i % 12];
                    let lock = match (seq.is_proper(), lock_sign) {
                        (true, true) => 0.0,
                        (true, false) => core::f64::consts::PI,
                        (false, true) => core::f64::consts::FRAC_PI_2,
                        (false, false) => -core::f64::consts::FRAC_PI_2,
                    };
                    // Middle angle within 1e-6 of the lock for half the cases (exactly at
                    // it for d = 0); for the other half 1e-6 to 1e-2 away, log-uniformly,
                    // which is where a badly chosen lock threshold would show.
                    let offset = if u < 0.5 {
                        1e-6 * d
                    } else {
                        d.signum() * 10f64.powf(-6.0 + 4.0 * (2.0 * u - 1.0))
                    };
                    let angles = [a1, lock + offset, a3];
                    // The truth is the f32 reading of the angles, as they will be given.
                    let angles = angles.map(|a| a as f32 as f64);
                    locked = Some((conv, seq, angles));
                    DQuat::from_mat3(&euler_matrix(conv, seq, &angles))
                }
            };
            let translation = if !rigid || t_kind == 0 {
                DVec3::ZERO
            } else {
                t_dir * 10f64.powf(t_exp)
            };
            Case {
                rotation,
                translation,
                locked,
                quat_scale: 10f64.powf(s_exp),
            }
        },
    )
}

/// The numbers of `form` for the case: raw angles for the locked sequence, scaled
/// quaternions, otherwise the library's own encoding of the truth (whose meaning is then
/// read back independently by [`reference`]).
fn input(form: Form, c: &Case) -> Vec<f32> {
    let q = c.rotation;
    let t = c.translation;
    if let Some((conv, seq, a)) = c.locked {
        match form {
            Form::Euler(fc, fs) if fc == conv && fs == seq => {
                return a.iter().map(|&x| x as f32).collect();
            }
            Form::EulerPosition(fc, fs) if fc == conv && fs == seq => {
                return [a[0], a[1], a[2], t.x, t.y, t.z]
                    .iter()
                    .map(|&x| x as f32)
                    .collect();
            }
            _ => {}
        }
    }
    match form {
        Form::Quat => [q.w, q.x, q.y, q.z]
            .iter()
            .map(|&x| (x * c.quat_scale) as f32)
            .collect(),
        Form::DualQuat => {
            let d = DQuat::from_xyzw(t.x, t.y, t.z, 0.0) * q * 0.5;
            [q.w, q.x, q.y, q.z, d.w, d.x, d.y, d.z]
                .iter()
                .map(|&x| (x * c.quat_scale) as f32)
                .collect()
        }
        _ => {
            let m = DMat3::from_quat(q);
            let r = |row: usize, col: usize| m.col(col)[row];
            let h = [
                r(0, 0),
                r(0, 1),
                r(0, 2),
                t.x,
                r(1, 0),
                r(1, 1),
                r(1, 2),
                t.y,
                r(2, 0),
                r(2, 1),
                r(2, 2),
                t.z,
                0.0,
                0.0,
                0.0,
                1.0,
            ];
            convert(Form::Homogeneous, form, &h).expect("encoding the truth")
        }
    }
}

/// Converts every form of `forms` to every other and back, checks the bounds, and records
/// the worst cases under `title`.
fn check_all_pairs(title: &str, region: Region, rigid: bool, forms: &[Form], cases: u32) {
    let table = Mutex::new(Table::new());
    let mut runner = TestRunner::new(Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    });
    let result = runner.run(&case(region, rigid), |c| {
        let inputs: Vec<Vec<f32>> = forms.iter().map(|&f| input(f, &c)).collect();
        let mut local = Table::new();
        for (ia, &a) in forms.iter().enumerate() {
            let (ra, ta) = reference(a, &inputs[ia]);
            for &b in forms {
                let out = convert(a, b, &as_f64(&inputs[ia]))
                    .map_err(|e| TestCaseError::fail(format!("{a} -> {b}: {e}")))?;
                let back = convert(b, a, &as_f64(&out))
                    .map_err(|e| TestCaseError::fail(format!("{b} -> {a}: {e}")))?;
                let (rb, tb) = reference(b, &out);
                let (rr, tr) = reference(a, &back);
                let rot = angle_between(&ra, &rb).max(angle_between(&ra, &rr));
                let dt = (ta - tb).length().max((ta - tr).length());
                let ratio = dt / translation_bound(ta);
                prop_assert!(
                    rot <= ROTATION_BOUND && ratio <= 1.0,
                    "{a} -> {b}: rotation error {rot:e}, translation error {dt:e} (|t| = {}); \
                     input {:?}, output {out:?}, back {back:?}",
                    ta.length(),
                    inputs[ia]
                );
                let w = local.entry((family(a), family(b))).or_default();
                w.rotation = w.rotation.max(rot);
                w.translation = w.translation.max(dt);
                w.translation_ratio = w.translation_ratio.max(ratio);
                w.count += 1;
            }
        }
        let mut table = table.lock().unwrap();
        for (k, w) in local {
            let e = table.entry(k).or_default();
            e.rotation = e.rotation.max(w.rotation);
            e.translation = e.translation.max(w.translation);
            e.translation_ratio = e.translation_ratio.max(w.translation_ratio);
            e.count += w.count;
        }
        Ok(())
    });
    let table = table.into_inner().unwrap();
    print_table(title, &table);
    SEEN.lock().unwrap().insert(title.to_owned(), table);
    if let Err(e) = result {
        panic!("{title}: {e}");
    }
}

fn as_f64(v: &[f32]) -> Vec<f64> {
    v.iter().map(|&x| x as f64).collect()
}

fn rotation_forms() -> Vec<Form> {
    Form::all().into_iter().filter(|f| !f.is_rigid()).collect()
}

fn rigid_forms() -> Vec<Form> {
    Form::all().into_iter().filter(|f| f.is_rigid()).collect()
}

/// The rotation forms and one representative of each rigid family, for rotation ↔ rigid with
/// zero translation.
fn mixed_forms() -> Vec<Form> {
    let xyz: EulerSequence = "xyz".parse().unwrap();
    let zxz: EulerSequence = "zxz".parse().unwrap();
    let mut forms = rotation_forms();
    forms.extend([
        Form::Homogeneous,
        Form::Twist,
        Form::DualQuat,
        Form::EulerPosition(EulerConvention::Intrinsic, xyz),
        Form::EulerPosition(EulerConvention::Extrinsic, zxz),
    ]);
    forms
}

const CASES: u32 = 256;

#[test]
fn rotation_pairs_random() {
    check_all_pairs(
        "rotation, random",
        Region::Random,
        false,
        &mixed_forms(),
        CASES,
    );
}

#[test]
fn rotation_pairs_near_zero() {
    check_all_pairs(
        "rotation, θ < 1e-6",
        Region::NearZero,
        false,
        &mixed_forms(),
        CASES,
    );
}

#[test]
fn rotation_pairs_near_pi() {
    check_all_pairs(
        "rotation, |θ − π| < 1e-5",
        Region::NearPi,
        false,
        &mixed_forms(),
        CASES,
    );
}

#[test]
fn rotation_pairs_gimbal_lock() {
    check_all_pairs(
        "rotation, gimbal lock ± 1e-2",
        Region::GimbalLock,
        false,
        &mixed_forms(),
        CASES,
    );
}

#[test]
fn rigid_pairs_random() {
    check_all_pairs("rigid, random", Region::Random, true, &rigid_forms(), CASES);
}

#[test]
fn rigid_pairs_near_zero() {
    check_all_pairs(
        "rigid, θ < 1e-6",
        Region::NearZero,
        true,
        &rigid_forms(),
        CASES,
    );
}

#[test]
fn rigid_pairs_near_pi() {
    check_all_pairs(
        "rigid, |θ − π| < 1e-5",
        Region::NearPi,
        true,
        &rigid_forms(),
        CASES,
    );
}

#[test]
fn rigid_pairs_gimbal_lock() {
    check_all_pairs(
        "rigid, gimbal lock ± 1e-2",
        Region::GimbalLock,
        true,
        &rigid_forms(),
        CASES,
    );
}

// ---------- known values ----------

fn close(a: &[f32], b: &[f64], eps: f64) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(&x, &y)| (x as f64 - y).abs() <= eps)
}

#[test]
fn elemental_rotations_known_values() {
    let (a, b, g) = (0.4f64, -1.1f64, 2.3f64);
    let (sa, ca) = a.sin_cos();
    let (sb, cb) = b.sin_cos();
    let (sg, cg) = g.sin_cos();
    let rx = [1.0, 0.0, 0.0, 0.0, ca, -sa, 0.0, sa, ca];
    let ry = [cb, 0.0, sb, 0.0, 1.0, 0.0, -sb, 0.0, cb];
    let rz = [cg, -sg, 0.0, sg, cg, 0.0, 0.0, 0.0, 1.0];
    let m = |f: Form, v: &[f64]| convert(f, Form::Matrix, v).unwrap();
    assert!(close(&m(Form::AxisAngle, &[a, 0.0, 0.0]), &rx, 1e-7));
    assert!(close(&m(Form::AxisAngle, &[0.0, b, 0.0]), &ry, 1e-7));
    assert!(close(&m(Form::AxisAngle, &[0.0, 0.0, g]), &rz, 1e-7));
    let half = |t: f64| (0.5 * t).sin_cos();
    let (s, c) = half(a);
    assert!(close(
        &convert(Form::AxisAngle, Form::Quat, &[a, 0.0, 0.0]).unwrap(),
        &[c, s, 0.0, 0.0],
        1e-7
    ));
    // R = R_Z(γ) R_Y(β) R_X(α): written out.
    let zyx = [
        cg * cb,
        cg * sb * sa - sg * ca,
        cg * sb * ca + sg * sa,
        sg * cb,
        sg * sb * sa + cg * ca,
        sg * sb * ca - cg * sa,
        -sb,
        cb * sa,
        cb * ca,
    ];
    let ext: Form = "euler:extrinsic:xyz".parse().unwrap();
    let int: Form = "euler:intrinsic:zyx".parse().unwrap();
    assert!(close(&m(ext, &[a, b, g]), &zyx, 1e-7));
    assert!(close(&m(int, &[g, b, a]), &zyx, 1e-7));
    assert!(close(
        &convert(Form::Matrix, ext, &zyx).unwrap(),
        &[a, b, g],
        1e-6
    ));
    assert!(close(
        &convert(Form::Matrix, int, &zyx).unwrap(),
        &[g, b, a],
        1e-6
    ));
}

#[test]
fn gimbal_lock_choice_is_documented_zero() {
    // Intrinsic xyz at θ2 = π/2: θ3 = 0 and θ1 carries θ1 + θ3.
    let int: Form = "euler:intrinsic:xyz".parse().unwrap();
    let m = convert(
        int,
        Form::Matrix,
        &[0.5, core::f64::consts::FRAC_PI_2, 0.25],
    )
    .unwrap();
    let back = convert(
        Form::Matrix,
        int,
        &m.iter().map(|&x| x as f64).collect::<Vec<_>>(),
    )
    .unwrap();
    assert_eq!(back[2], 0.0, "{back:?}");
    assert!((back[0] - 0.75).abs() < 1e-6 && (back[1] - core::f32::consts::FRAC_PI_2).abs() < 1e-6);
    // Extrinsic: θ1 = 0.
    let ext: Form = "euler:extrinsic:zxz".parse().unwrap();
    let m = convert(ext, Form::Matrix, &[0.5, 0.0, 0.25]).unwrap();
    let back = convert(
        Form::Matrix,
        ext,
        &m.iter().map(|&x| x as f64).collect::<Vec<_>>(),
    )
    .unwrap();
    assert_eq!(back[0], 0.0, "{back:?}");
    assert!((back[2] - 0.75).abs() < 1e-6);
}
