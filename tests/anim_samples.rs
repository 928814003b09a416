//! Clip sampling, blending and posing on the sample models of `../shared/gltf/samples`,
//! checked against values derived here from the raw channel data (the glTF 2.0
//! interpolation formulas are written out again in this file, independently of
//! `rigblend::anim::sample`), plus the `rigblend pose` command as a subprocess.

mod support;

use glam::{Mat3, Quat, Vec3};
use rigblend::anim::{
    BlendMode, ClipBindings, ClipWeight, Evaluator, InterpMode, KeyCursors, LocalPose, PlayMode,
    PoseRequest, SampleJob,
};
use rigblend::math::{rotation_distance, sclerp, DualQuat};
use rigblend::scene::{Channel, Interpolation, Property, Rig};

const FOX: &str = "Fox/glTF-Binary/Fox.glb";

fn load(dir: &std::path::Path, rel: &str) -> Rig {
    support::load(&dir.join(rel))
}

fn single(clip: usize, time: f32) -> ([ClipWeight; 1], f32) {
    ([ClipWeight { clip, weight: 1.0 }], time)
}

/// Channels whose (node, property) no later channel of the same clip overrides.
fn effective_channels(rig: &Rig, clip: usize) -> impl Iterator<Item = &Channel> {
    let chans = &rig.clips[clip].channels;
    chans.iter().enumerate().filter_map(move |(i, c)| {
        let overridden = chans[i + 1..]
            .iter()
            .any(|d| d.node == c.node && d.property == c.property);
        (!overridden).then_some(c)
    })
}

// ---- the glTF 2.0 interpolation formulas, written out independently -------------------

fn comps(c: &Channel) -> usize {
    c.components
}

/// The keyframe value `k` (for CUBICSPLINE, the middle of the in/value/out triple).
fn key(c: &Channel, k: usize) -> Vec<f32> {
    let n = comps(c);
    let stride = if c.interpolation == Interpolation::CubicSpline {
        3 * n
    } else {
        n
    };
    let offset = if c.interpolation == Interpolation::CubicSpline {
        n
    } else {
        0
    };
    c.values[k * stride + offset..k * stride + offset + n].to_vec()
}

fn tangent(c: &Channel, k: usize, out: bool) -> Vec<f32> {
    let n = comps(c);
    let start = 3 * n * k + if out { 2 * n } else { 0 };
    c.values[start..start + n].to_vec()
}

fn spec_slerp(a: [f32; 4], b: [f32; 4], t: f32) -> [f32; 4] {
    let mut dot: f64 = (0..4).map(|i| a[i] as f64 * b[i] as f64).sum();
    let mut b = b.map(|x| x as f64);
    if dot < 0.0 {
        dot = -dot;
        b = b.map(|x| -x);
    }
    let a = a.map(|x| x as f64);
    let (sa, sb) = if dot > 0.999_999 {
        (1.0 - t as f64, t as f64)
    } else {
        let theta = dot.acos();
        let s = theta.sin();
        (
            ((1.0 - t as f64) * theta).sin() / s,
            (t as f64 * theta).sin() / s,
        )
    };
    let r: Vec<f64> = (0..4).map(|i| sa * a[i] + sb * b[i]).collect();
    let len = r.iter().map(|x| x * x).sum::<f64>().sqrt();
    [r[0] / len, r[1] / len, r[2] / len, r[3] / len].map(|x| x as f32)
}

/// The value of channel `c` at time `t` per the glTF 2.0 specification (Appendix C).
fn spec_value(c: &Channel, t: f32) -> Vec<f32> {
    let times = &c.times;
    let last = times.len() - 1;
    if t <= times[0] {
        return key(c, 0);
    }
    if t >= times[last] {
        return key(c, last);
    }
    let k = (0..last)
        .find(|&k| times[k] <= t && t < times[k + 1])
        .unwrap();
    let dt = times[k + 1] - times[k];
    let u = (t - times[k]) / dt;
    match c.interpolation {
        Interpolation::Step => key(c, k),
        Interpolation::Linear if c.property == Property::Rotation => {
            let a = key(c, k);
            let b = key(c, k + 1);
            spec_slerp([a[0], a[1], a[2], a[3]], [b[0], b[1], b[2], b[3]], u).to_vec()
        }
        Interpolation::Linear => {
            let (a, b) = (key(c, k), key(c, k + 1));
            (0..a.len()).map(|i| (1.0 - u) * a[i] + u * b[i]).collect()
        }
        Interpolation::CubicSpline => {
            let (vk, bk) = (key(c, k), tangent(c, k, true));
            let (vk1, ak1) = (key(c, k + 1), tangent(c, k + 1, false));
            let (u2, u3) = (u * u, u * u * u);
            let v: Vec<f32> = (0..vk.len())
                .map(|i| {
                    (2.0 * u3 - 3.0 * u2 + 1.0) * vk[i]
                        + dt * (u3 - 2.0 * u2 + u) * bk[i]
                        + (-2.0 * u3 + 3.0 * u2) * vk1[i]
                        + dt * (u3 - u2) * ak1[i]
                })
                .collect();
            if c.property == Property::Rotation {
                let len = v.iter().map(|x| x * x).sum::<f32>().sqrt();
                v.iter().map(|x| x / len).collect()
            } else {
                v
            }
        }
    }
}

fn quat(v: &[f32]) -> Quat {
    Quat::from_xyzw(v[0], v[1], v[2], v[3])
}

/// Compares the evaluator's value of `c` at `t` with the specification's.
fn check_channel(rig: &Rig, ev: &mut Evaluator, clip: usize, c: &Channel, t: f32, what: &str) {
    let (clips, time) = single(clip, t);
    let frame = ev.evaluate(rig, &PoseRequest::new(&clips, time)).unwrap();
    let expected = spec_value(c, t);
    let local = frame.locals[c.node];
    let tol = 2e-5;
    match c.property {
        Property::Rotation => {
            let d = rotation_distance(local.rotation, quat(&expected).normalize());
            assert!(d < 1e-4, "{what} t={t}: rotation off by {d} rad");
        }
        Property::Translation | Property::Scale => {
            let got = if c.property == Property::Translation {
                local.translation
            } else {
                local.scale
            };
            let e = Vec3::from_slice(&expected);
            assert!(
                got.abs_diff_eq(e, tol * (1.0 + e.length())),
                "{what} t={t}: {got} vs {e}"
            );
        }
        Property::Weights => {
            let got = &frame.morph_weights[c.node];
            for (g, e) in got.iter().zip(&expected) {
                assert!(
                    (g - e).abs() < tol,
                    "{what} t={t}: weights {got:?} vs {expected:?}"
                );
            }
        }
    }
}

#[test]
fn rotation_at_a_keyframe_time_equals_the_stored_keyframe() {
    let Some(dir) = support::samples_dir() else {
        return;
    };
    let mut checked = 0;
    for rel in support::SAMPLE_MODELS {
        let rig = load(&dir, rel);
        let mut ev = Evaluator::new(&rig);
        for clip in 0..rig.clips.len() {
            for c in effective_channels(&rig, clip).filter(|c| c.property == Property::Rotation) {
                let n = c.times.len();
                for k in [0, n / 2, n - 1] {
                    let (clips, time) = single(clip, c.times[k]);
                    let frame = ev.evaluate(&rig, &PoseRequest::new(&clips, time)).unwrap();
                    let stored = quat(&key(c, k)).normalize();
                    let got = frame.locals[c.node].rotation;
                    // Same quaternion up to sign, to rounding of the normalisation.
                    let err = (got - stored).length().min((got + stored).length());
                    assert!(
                        err < 1e-6,
                        "{rel} clip {clip} node {} key {k}: {got} vs {stored}",
                        c.node
                    );
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 100, "only {checked} keyframes checked");
}

#[test]
fn interpolation_test_matches_spec_formulas_at_keys_and_midpoints() {
    let Some(dir) = support::samples_dir() else {
        return;
    };
    let rig = load(&dir, "InterpolationTest/glTF-Binary/InterpolationTest.glb");
    let mut ev = Evaluator::new(&rig);
    let mut seen = [false; 3];
    for clip in 0..rig.clips.len() {
        let name = rig.clips[clip].name.clone().unwrap_or_default();
        for c in effective_channels(&rig, clip) {
            seen[match c.interpolation {
                Interpolation::Step => 0,
                Interpolation::Linear => 1,
                Interpolation::CubicSpline => 2,
            }] = true;
            for k in 0..c.times.len() {
                check_channel(&rig, &mut ev, clip, c, c.times[k], &name);
                if k + 1 < c.times.len() {
                    for f in [0.25, 0.5, 0.9] {
                        let t = c.times[k] + f * (c.times[k + 1] - c.times[k]);
                        check_channel(&rig, &mut ev, clip, c, t, &name);
                    }
                }
            }
        }
    }
    assert_eq!(
        seen, [true; 3],
        "InterpolationTest must exercise all three modes"
    );
}

#[test]
fn all_models_pose_finitely_at_several_times_in_every_mode() {
    let Some(dir) = support::samples_dir() else {
        return;
    };
    for rel in support::SAMPLE_MODELS {
        let rig = load(&dir, rel);
        let mut ev = Evaluator::new(&rig);
        let clip_sets: Vec<Vec<ClipWeight>> = match rig.clips.len() {
            0 => vec![vec![]],
            1 => vec![vec![ClipWeight {
                clip: 0,
                weight: 1.0,
            }]],
            _ => vec![
                vec![ClipWeight {
                    clip: 0,
                    weight: 1.0,
                }],
                vec![
                    ClipWeight {
                        clip: 0,
                        weight: 0.4,
                    },
                    ClipWeight {
                        clip: 1,
                        weight: 0.6,
                    },
                ],
            ],
        };
        for clips in &clip_sets {
            for interp in [InterpMode::Spec, InterpMode::Screw] {
                for blend in [BlendMode::Sclerp, BlendMode::Dlb] {
                    for time in [-0.5, 0.0, 0.37, 1.1, 2.9, 100.0] {
                        let req = PoseRequest {
                            clips,
                            time,
                            play: PlayMode::Loop,
                            interp,
                            blend,
                            ik: &[],
                            root_motion: None,
                            layers: &[],
                        };
                        let frame = ev
                            .evaluate(&rig, &req)
                            .unwrap_or_else(|e| panic!("{rel}: {e}"));
                        assert!(
                            frame.world.iter().all(|m| m.is_finite()),
                            "{rel} t={time}: non-finite world matrix"
                        );
                        for p in frame.palettes.iter().flatten() {
                            assert!(
                                p.matrix.is_finite() && p.rigid.is_normalized(),
                                "{rel}: bad palette"
                            );
                        }
                    }
                }
            }
        }
    }
}

fn fox_clip(rig: &Rig, name: &str) -> usize {
    rig.find_clip(name)
        .unwrap_or_else(|| panic!("Fox has no clip {name}"))
}

#[test]
fn fox_walk_run_half_blend_stays_rigid_and_finite() {
    let Some(dir) = support::samples_dir() else {
        return;
    };
    let rig = load(&dir, FOX);
    let (walk, run) = (fox_clip(&rig, "Walk"), fox_clip(&rig, "Run"));
    let clips = [
        ClipWeight {
            clip: walk,
            weight: 0.5,
        },
        ClipWeight {
            clip: run,
            weight: 0.5,
        },
    ];
    let mut ev = Evaluator::new(&rig);
    for blend in [BlendMode::Sclerp, BlendMode::Dlb] {
        for time in [0.0, 0.21, 0.5, 0.77, 1.3] {
            let req = PoseRequest {
                blend,
                play: PlayMode::Loop,
                ..PoseRequest::new(&clips, time)
            };
            let frame = ev.evaluate(&rig, &req).unwrap();
            for (n, m) in frame.world.iter().enumerate() {
                assert!(m.is_finite(), "node {n} not finite");
                let m3 = Mat3::from_mat4(*m);
                let s = m3.x_axis.length();
                let gram = m3.transpose() * m3;
                assert!(
                    gram.abs_diff_eq(Mat3::IDENTITY * (s * s), 1e-4 * s * s),
                    "node {n} world 3x3 is not a scaled rotation: {gram}"
                );
                assert!(m3.determinant() > 0.0);
            }
            for (slot, p) in frame.palettes[0].iter().enumerate() {
                let len = p.rigid.real.length();
                assert!(
                    (len - 1.0).abs() < 1e-5,
                    "joint slot {slot}: |real| = {len}"
                );
                assert!(p.rigid.real.dot(p.rigid.dual).abs() < 1e-4);
                assert!(p.scale_shear.is_finite());
                // The split reproduces the palette matrix.
                let probe = Vec3::new(3.0, 40.0, -10.0);
                let a = p.rigid.transform_point(p.scale_shear * probe);
                let b = p.matrix.transform_point3(probe);
                assert!(
                    a.abs_diff_eq(b, 1e-3 * (1.0 + b.length())),
                    "slot {slot}: {a} vs {b}"
                );
            }
        }
    }
}

fn sample_clip(rig: &Rig, clip: usize, time: f32) -> LocalPose {
    let bindings = ClipBindings::new(rig, clip).unwrap();
    let mut out = LocalPose::rest(rig);
    SampleJob {
        rig,
        bindings: &bindings,
        time,
        play: PlayMode::Clamp,
        interp: InterpMode::Spec,
        output: &mut out,
    }
    .run()
    .unwrap();
    out
}

#[test]
fn two_clip_sclerp_blend_equals_math_sclerp_of_sampled_poses() {
    let Some(dir) = support::samples_dir() else {
        return;
    };
    let rig = load(&dir, FOX);
    let (walk, run) = (fox_clip(&rig, "Walk"), fox_clip(&rig, "Run"));
    let mut ev = Evaluator::new(&rig);
    for (time, w_run) in [(0.3f32, 0.7f32), (0.55, 0.25), (0.1, 0.5)] {
        let a = sample_clip(&rig, walk, time);
        let b = sample_clip(&rig, run, time);
        let clips = [
            ClipWeight {
                clip: walk,
                weight: 2.0 * (1.0 - w_run),
            },
            ClipWeight {
                clip: run,
                weight: 2.0 * w_run,
            },
        ];
        let frame = ev.evaluate(&rig, &PoseRequest::new(&clips, time)).unwrap();
        for n in 0..rig.nodes.len() {
            let dq = |p: &LocalPose| {
                DualQuat::from_rotation_translation(p.locals[n].rotation, p.locals[n].translation)
            };
            let expected = sclerp(dq(&a), dq(&b), w_run);
            let got = frame.locals[n];
            assert!(
                rotation_distance(got.rotation, expected.rotation()) < 1e-5,
                "node {n}"
            );
            let et = expected.translation();
            assert!(
                got.translation.abs_diff_eq(et, 1e-5 * (1.0 + et.length())),
                "node {n}"
            );
            let es = a.locals[n].scale.lerp(b.locals[n].scale, w_run);
            assert!(got.scale.abs_diff_eq(es, 1e-5), "node {n} scale");
        }
    }
}

#[test]
fn loop_and_pingpong_map_times_into_the_clip() {
    let Some(dir) = support::samples_dir() else {
        return;
    };
    let rig = load(&dir, FOX);
    let walk = fox_clip(&rig, "Walk");
    let (start, end) = (rig.clips[walk].start, rig.clips[walk].end);
    let d = end - start;
    let mut ev = Evaluator::new(&rig);
    let mut world_at = |time: f32, play: PlayMode| {
        let clips = [ClipWeight {
            clip: walk,
            weight: 1.0,
        }];
        let req = PoseRequest {
            play,
            ..PoseRequest::new(&clips, time)
        };
        ev.evaluate(&rig, &req).unwrap().world.clone()
    };
    let close =
        |a: &[glam::Mat4], b: &[glam::Mat4]| a.iter().zip(b).all(|(x, y)| x.abs_diff_eq(*y, 1e-3));
    for x in [0.1f32, 0.4] {
        let t = start + x * d;
        let base = world_at(t, PlayMode::Clamp);
        assert!(
            close(&world_at(t + d, PlayMode::Loop), &base),
            "loop one period later"
        );
        assert!(
            close(&world_at(t - 2.0 * d, PlayMode::Loop), &base),
            "loop before start"
        );
        // Ping-pong: one duration past the end plays backwards to the mirrored time.
        let mirrored = world_at(end - x * d, PlayMode::Clamp);
        assert!(
            close(&world_at(end + x * d, PlayMode::PingPong), &mirrored),
            "pingpong back"
        );
        assert!(
            close(&world_at(t + 2.0 * d, PlayMode::PingPong), &base),
            "pingpong period"
        );
        // Clamp holds the last pose after the end.
        assert!(close(
            &world_at(end + x * d, PlayMode::Clamp),
            &world_at(end, PlayMode::Clamp)
        ));
    }
}

#[cfg(feature = "cli")]
fn rigblend() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_rigblend"))
}

#[cfg(feature = "cli")]
#[test]
fn pose_cli_prints_every_scene_node_and_rejects_bad_input() {
    let Some(dir) = support::samples_dir() else {
        return;
    };
    for rel in [
        FOX,
        "SimpleMorph/glTF/SimpleMorph.gltf",
        "BoxAnimated/glTF-Binary/BoxAnimated.glb",
    ] {
        let rig = load(&dir, rel);
        let out = rigblend()
            .args(["pose", "--time", "0.4", "--vertices", "--json"])
            .arg(dir.join(rel))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{rel}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let nodes = doc["nodes"].as_array().unwrap();
        let mut printed: Vec<u64> = nodes.iter().map(|n| n["index"].as_u64().unwrap()).collect();
        let mut expected: Vec<u64> = rig
            .scene_nodes()
            .iter()
            .map(|&n| rig.nodes[n].gltf_index as u64)
            .collect();
        printed.sort_unstable();
        expected.sort_unstable();
        assert_eq!(printed, expected, "{rel}: every scene node once");
        for n in nodes {
            assert_eq!(n["world"].as_array().unwrap().len(), 16);
        }
        // The world matrices match the library's evaluation.
        let mut ev = Evaluator::new(&rig);
        let clips = if rig.clips.is_empty() {
            vec![]
        } else {
            vec![ClipWeight {
                clip: 0,
                weight: 1.0,
            }]
        };
        let frame = ev.evaluate(&rig, &PoseRequest::new(&clips, 0.4)).unwrap();
        for n in nodes {
            let gi = n["index"].as_u64().unwrap() as usize;
            let node = rig.nodes.iter().position(|x| x.gltf_index == gi).unwrap();
            let w: Vec<f32> = n["world"]
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap() as f32)
                .collect();
            assert_eq!(
                w,
                frame.world[node].to_cols_array().to_vec(),
                "{rel} node {gi}"
            );
        }
        let meshes = doc["meshes"].as_array().unwrap();
        assert!(!meshes.is_empty(), "{rel}: --vertices gives meshes");
        for m in meshes {
            let mesh = m["mesh"].as_u64().unwrap() as usize;
            let prim = m["primitive"].as_u64().unwrap() as usize;
            assert_eq!(
                m["positions"].as_array().unwrap().len(),
                rig.meshes[mesh].primitives[prim].vertex_count()
            );
        }
        if rel.contains("SimpleMorph") {
            assert!(doc["morph_weights"]
                .as_object()
                .is_some_and(|o| !o.is_empty()));
        }
    }
    let fox = dir.join(FOX);
    let ok = rigblend()
        .args([
            "pose", "--clip", "Walk:0.5", "--clip", "2:0.5", "--blend", "dlb", "--interp", "screw",
            "--play", "pingpong", "--json",
        ])
        .arg(&fox)
        .output()
        .unwrap();
    assert!(
        ok.status.success(),
        "{}",
        String::from_utf8_lossy(&ok.stderr)
    );
    for bad in [
        vec!["--clip", "NoSuchClip"],
        vec!["--clip", "Walk:heavy"],
        vec!["--clip", "Walk:-1"],
        vec!["--clip", "99"],
    ] {
        let out = rigblend()
            .arg("pose")
            .args(&bad)
            .arg("--json")
            .arg(&fox)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{bad:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            err.trim().lines().count(),
            1,
            "{bad:?}: one line, got {err}"
        );
    }
    let missing = rigblend()
        .args(["pose", "--json"])
        .arg(dir.join("no/such/file.glb"))
        .output()
        .unwrap();
    assert_eq!(missing.status.code(), Some(2));
}

/// Root motion is measured in world space: on Fox (the hip under `b_Root_00`, −90° about X)
/// and `CesiumMan` (a Z-up armature) the in-place root holds its world X and Z while its
/// world height keeps moving.
#[test]
fn root_motion_in_place_holds_world_horizontal_and_keeps_height() {
    let Some(dir) = support::samples_dir() else {
        return;
    };
    for (rel, clip, root) in [
        (FOX, "Run", "b_Hip_01"),
        (FOX, "Walk", "b_Hip_01"),
        (
            "CesiumMan/glTF-Binary/CesiumMan.glb",
            "0",
            "Skeleton_torso_joint_1",
        ),
    ] {
        let rig = load(&dir, rel);
        let clip = rig.find_clip(clip).unwrap();
        let node = rig
            .nodes
            .iter()
            .position(|n| n.name.as_deref() == Some(root))
            .unwrap();
        let clips = [ClipWeight { clip, weight: 1.0 }];
        let mut ev = Evaluator::new(&rig);
        let (start, end) = (rig.clips[clip].start, rig.clips[clip].end);
        let mut places = Vec::new();
        for k in 0..=24 {
            let time = start + (end - start) * k as f32 / 24.0;
            let req = PoseRequest {
                root_motion: Some(node),
                ..PoseRequest::new(&clips, time)
            };
            places.push(
                ev.evaluate(&rig, &req).unwrap().world[node]
                    .w_axis
                    .truncate(),
            );
        }
        let (lo, hi) = places.iter().fold(
            (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let range = hi - lo;
        let scale = places[0].length().max(1.0);
        eprintln!("{rel} {root}: in-place world range {range}");
        assert!(
            range.x <= 1e-4 * scale && range.z <= 1e-4 * scale,
            "{rel}: world X-Z moves in place: {range}"
        );
        assert!(
            range.y > 1e-3 * scale,
            "{rel}: the height bob is gone: {range}"
        );
    }
}

/// Every float of a local pose as bits, so equality is exact (0.0 and -0.0 differ).
fn pose_bits(pose: &LocalPose) -> Vec<u32> {
    let mut bits = Vec::new();
    for l in &pose.locals {
        bits.extend(l.translation.to_array().map(f32::to_bits));
        bits.extend(l.rotation.to_array().map(f32::to_bits));
        bits.extend(l.scale.to_array().map(f32::to_bits));
    }
    for w in pose.morph_weights.iter().flatten() {
        bits.push(w.to_bits());
    }
    bits.extend(pose.animated.iter().map(|&a| u32::from(a)));
    bits
}

#[test]
fn cursor_playback_and_seeks_equal_stateless_sampling_bit_for_bit() {
    let Some(dir) = support::samples_dir() else {
        return;
    };
    for rel in support::SAMPLE_MODELS {
        let rig = load(&dir, rel);
        for clip in 0..rig.clips.len() {
            let bindings = ClipBindings::new(&rig, clip).unwrap();
            let duration = rig.clips[clip].end - rig.clips[clip].start;
            // Long forward playback at 60 and 240 Hz over several loops (each wrap is a
            // seek back), then random seeks anywhere, in and out of the clip's range.
            let mut times: Vec<f32> = (0..2000).map(|i| -0.1 + i as f32 / 60.0).collect();
            times.extend((0..2000).map(|i| i as f32 / 240.0));
            let mut state = 0x9E37_79B9_7F4A_7C15_u64;
            times.extend((0..2000).map(|_| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                (state >> 40) as f32 / (1u64 << 24) as f32 * 3.0 * duration.max(1.0) - 0.5
            }));
            for interp in [InterpMode::Spec, InterpMode::Screw] {
                for play in [PlayMode::Loop, PlayMode::Clamp, PlayMode::PingPong] {
                    let mut cursors = KeyCursors::default();
                    let mut with = LocalPose::rest(&rig);
                    let mut without = LocalPose::rest(&rig);
                    for &time in &times {
                        SampleJob {
                            rig: &rig,
                            bindings: &bindings,
                            time,
                            play,
                            interp,
                            output: &mut with,
                        }
                        .run_with_cursors(&mut cursors)
                        .unwrap();
                        SampleJob {
                            rig: &rig,
                            bindings: &bindings,
                            time,
                            play,
                            interp,
                            output: &mut without,
                        }
                        .run()
                        .unwrap();
                        assert_eq!(
                            pose_bits(&with),
                            pose_bits(&without),
                            "{rel} clip {clip} {interp:?} {play:?} t={time}"
                        );
                    }
                }
            }
        }
    }
}
