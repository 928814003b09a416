//! `rigblend bake` as a subprocess, on every sample model and committed asset: the files it
//! writes pass the Khronos glTF-Validator (no errors, no warnings the input did not have),
//! and playing the baked animation back with rigblend gives the live pose at every key
//! (and within the reduction tolerance at the frames whose keys were dropped).
//!
//! The validator is the npm package `gltf-validator`, installed with
//! `npm ci --prefix tests/validator`; without node or the package the validator test skips
//! with a printed reason (and fails when `CI` is set).

mod support;

use std::path::{Path, PathBuf};
use std::process::Command;

use glam::{Mat4, Vec3};
use rigblend::anim::{
    AdditiveReference, ClipLayer, ClipWeight, Evaluator, IkSolve, PlayMode, PoseRequest, TwoBoneIk,
};
use rigblend::scene::Rig;
use serde_json::Value;

const FPS: f32 = 30.0;

/// Every model the tests bake: the sample models' files and the committed assets.
fn models() -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Some(dir) = support::samples_dir() {
        let mut names: Vec<_> = std::fs::read_dir(&dir).unwrap().flatten().collect();
        names.sort_by_key(|e| e.file_name());
        for entry in names {
            for variant in ["glTF-Binary", "glTF"] {
                let sub = entry.path().join(variant);
                let Ok(files) = std::fs::read_dir(&sub) else {
                    continue;
                };
                let mut files: Vec<PathBuf> = files
                    .flatten()
                    .map(|f| f.path())
                    .filter(|p| {
                        matches!(p.extension().and_then(|e| e.to_str()), Some("glb" | "gltf"))
                    })
                    .collect();
                files.sort();
                out.extend(files.into_iter().take(1));
                if out.last().is_some_and(|p| p.starts_with(&sub)) {
                    break;
                }
            }
        }
    }
    for asset in ["bend.glb", "character.glb", "twist.glb"] {
        out.push(support::asset(asset));
    }
    out
}

fn bake(input: &Path, output: &Path, extra: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_rigblend"))
        .arg("bake")
        .arg(input)
        .arg("-o")
        .arg(output)
        .args(extra)
        .output()
        .expect("spawning rigblend");
    support::assert_success(&out, &format!("bake {} {extra:?}", input.display()));
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// The stem of a model file, for output names.
fn stem(p: &Path) -> String {
    p.file_stem().unwrap().to_string_lossy().into_owned()
}

/// The output extension matching the input's.
fn same_kind(p: &Path) -> &'static str {
    if p.extension().is_some_and(|e| e == "gltf") {
        "gltf"
    } else {
        "glb"
    }
}

/// `node tests/validator/validate.mjs`, or `None` (with a printed reason) when node or the
/// package is missing. Panics instead when `CI` is set.
fn validator() -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/validator");
    let reason = if Command::new("node").arg("--version").output().is_err() {
        Some("node is not installed".to_owned())
    } else if !dir.join("node_modules/gltf-validator").is_dir() {
        Some(format!(
            "gltf-validator is not installed (npm ci --prefix {})",
            dir.display()
        ))
    } else {
        None
    };
    if let Some(reason) = reason {
        assert!(std::env::var_os("CI").is_none(), "CI is set but {reason}");
        eprintln!("skipping: {reason}");
        return None;
    }
    Some(dir.join("validate.mjs"))
}

fn validate(script: &Path, files: &[PathBuf]) -> Vec<Value> {
    let out = Command::new("node")
        .arg(script)
        .args(files)
        .output()
        .expect("running node");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "validator failed: {stdout} {}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

/// `(code, pointer)` of every message of at most `severity` (0 errors, 1 warnings).
fn issues(report: &Value, severity: u64) -> Vec<(String, String)> {
    report["messages"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|m| m["severity"].as_u64().unwrap() <= severity)
        .map(|m| {
            (
                m["code"].as_str().unwrap().to_owned(),
                m["pointer"].as_str().unwrap_or("").to_owned(),
            )
        })
        .collect()
}

#[test]
fn baked_files_pass_the_validator() {
    let Some(script) = validator() else { return };
    let dir = support::scratch_dir("bake_validator");
    let mut pairs: Vec<(PathBuf, PathBuf)> = Vec::new();
    for model in models() {
        let out = dir.join(format!("{}.{}", stem(&model), same_kind(&model)));
        bake(&model, &out, &[]);
        pairs.push((model.clone(), out));
    }
    // The other container, a blend with IK in place of its clips, and an unreduced bake.
    let character = support::asset("character.glb");
    let to_gltf = dir.join("character-as.gltf");
    bake(&character, &to_gltf, &["--no-reduce"]);
    pairs.push((character.clone(), to_gltf));
    let blended = dir.join("character-blend.glb");
    bake(
        &character,
        &blended,
        &[
            "--clip",
            "walk:0.6",
            "--clip",
            "wave:0.4",
            "--replace",
            "--play",
            "loop",
            "--ik-two-bone",
            "upper_arm.L,lower_arm.L,hand.L:0.4,1.3,0.2",
        ],
    );
    pairs.push((character, blended));
    if let Some(samples) = support::samples_dir() {
        let skin = samples.join("SimpleSkin/glTF/SimpleSkin.gltf");
        let to_glb = dir.join("SimpleSkin-as.glb");
        bake(&skin, &to_glb, &[]);
        pairs.push((skin, to_glb));
    }
    let mut files: Vec<PathBuf> = Vec::new();
    for (input, output) in &pairs {
        files.push(input.clone());
        files.push(output.clone());
    }
    let reports = validate(&script, &files);
    assert_eq!(reports.len(), files.len());
    for (pair, chunk) in pairs.iter().zip(reports.chunks(2)) {
        let (input, output) = (&chunk[0], &chunk[1]);
        assert!(
            output.get("failure").is_none(),
            "{}: {output}",
            pair.1.display()
        );
        let before = issues(input, 1);
        let errors = issues(output, 0);
        assert!(
            errors.is_empty(),
            "{}: validator errors {errors:?}",
            pair.1.display()
        );
        let new: Vec<_> = issues(output, 1)
            .into_iter()
            .filter(|w| !before.contains(w))
            .collect();
        assert!(new.is_empty(), "{}: new warnings {new:?}", pair.1.display());
        eprintln!(
            "validator: {} -> {}: {} errors, {} warnings (input: {} errors, {} warnings)",
            pair.0.file_name().unwrap().to_string_lossy(),
            pair.1.file_name().unwrap().to_string_lossy(),
            output["errors"],
            output["warnings"],
            input["errors"],
            input["warnings"]
        );
    }
}

/// Largest distance between node positions over all frames (the model's extent).
fn extent(worlds: &[Vec<Mat4>]) -> f32 {
    let mut lo = Vec3::splat(f32::INFINITY);
    let mut hi = Vec3::splat(f32::NEG_INFINITY);
    for w in worlds.iter().flatten() {
        let p = w.w_axis.truncate();
        lo = lo.min(p);
        hi = hi.max(p);
    }
    (hi - lo).length().max(1e-3)
}

/// World matrices of `rig` at every time for one request shape, and the morph weights of
/// every node, flattened per frame.
fn worlds(
    rig: &Rig,
    clips: &[ClipWeight],
    ik: &[IkSolve],
    play: PlayMode,
    times: &[f32],
) -> Vec<Vec<Mat4>> {
    poses(rig, clips, ik, play, times).0
}

fn poses(
    rig: &Rig,
    clips: &[ClipWeight],
    ik: &[IkSolve],
    play: PlayMode,
    times: &[f32],
) -> (Vec<Vec<Mat4>>, Vec<Vec<f32>>) {
    let mut ev = Evaluator::new(rig);
    times
        .iter()
        .map(|&time| {
            let req = PoseRequest {
                play,
                ik,
                ..PoseRequest::new(clips, time)
            };
            let frame = ev
                .evaluate(rig, &req)
                .unwrap_or_else(|e| panic!("t = {time}: {e}"));
            (frame.world.clone(), frame.morph_weights.concat())
        })
        .unzip()
}

/// Worst position error (relative to `extent`) and worst basis error over all frames.
fn worst(live: &[Vec<Mat4>], baked: &[Vec<Mat4>], extent: f32) -> (f32, f32) {
    let mut out = (0.0f32, 0.0f32);
    for (a, b) in live.iter().flatten().zip(baked.iter().flatten()) {
        out.0 = out
            .0
            .max((a.w_axis - b.w_axis).truncate().length() / extent);
        for (x, y) in [
            (a.x_axis, b.x_axis),
            (a.y_axis, b.y_axis),
            (a.z_axis, b.z_axis),
        ] {
            out.1 = out
                .1
                .max((x - y).truncate().length() / x.truncate().length().max(1e-12));
        }
    }
    out
}

/// Bakes `model` with `args`, plays the baked clip back and compares with the live pose
/// at every frame; returns the worst relative position and basis errors.
fn playback(
    model: &Path,
    out: &Path,
    args: &[&str],
    clips: &dyn Fn(&Rig) -> Vec<ClipWeight>,
    ik: &dyn Fn(&Rig) -> Vec<IkSolve>,
    play: PlayMode,
) -> (f32, f32) {
    let mut all = vec!["--name", "baked-for-test"];
    all.extend_from_slice(args);
    bake(model, out, &all);
    let rig = support::load(model);
    let baked = support::load(out);
    assert_eq!(baked.nodes.len(), rig.nodes.len());
    let clips = clips(&rig);
    let ik = ik(&rig);
    let end = clips
        .iter()
        .map(|c| rig.clips[c.clip].end)
        .fold(0.0f32, f32::max);
    let last = (end * FPS).round() as u32;
    let times: Vec<f32> = (0..=last).map(|k| k as f32 / FPS).collect();
    let live = worlds(&rig, &clips, &ik, play, &times);
    let clip = support::clip(&baked, "baked-for-test");
    let played = worlds(
        &baked,
        &[ClipWeight { clip, weight: 1.0 }],
        &[],
        PlayMode::Clamp,
        &times,
    );
    worst(&live, &played, extent(&live))
}

fn first_clip(rig: &Rig) -> Vec<ClipWeight> {
    if rig.clips.is_empty() {
        Vec::new()
    } else {
        vec![ClipWeight {
            clip: 0,
            weight: 1.0,
        }]
    }
}

#[test]
fn baked_clips_play_back_the_live_pose() {
    let dir = support::scratch_dir("bake_playback");
    let no_ik = |_: &Rig| Vec::new();
    for model in models() {
        let kind = same_kind(&model);
        let exact = dir.join(format!("{}-all.{kind}", stem(&model)));
        let (p, r) = playback(
            &model,
            &exact,
            &["--no-reduce"],
            &first_clip,
            &no_ik,
            PlayMode::Clamp,
        );
        eprintln!(
            "{}: every key: position {p:e} × extent, basis {r:e}",
            stem(&model)
        );
        assert!(
            p <= 1e-5 && r <= 1e-5,
            "{}: {p} × extent, basis {r}",
            model.display()
        );
        // Reduced with the default tolerance: within it at the dropped frames.
        let reduced = dir.join(format!("{}-reduced.{kind}", stem(&model)));
        let (p, r) = playback(
            &model,
            &reduced,
            &["--tolerance", "0.001"],
            &first_clip,
            &no_ik,
            PlayMode::Clamp,
        );
        let rig = support::load(&model);
        let times: Vec<f32> = (0..=((rig.clips.first().map_or(0.0, |c| c.end) * FPS).round()
            as u32))
            .map(|k| k as f32 / FPS)
            .collect();
        let e = extent(&worlds(
            &rig,
            &first_clip(&rig),
            &[],
            PlayMode::Clamp,
            &times,
        ));
        assert!(
            p * e <= 1e-3 + 1e-5 * e && r <= 1e-3 + 1e-5,
            "{} reduced: {} m, basis {r}",
            model.display(),
            p * e
        );
    }
}

#[test]
fn baked_blend_with_ik_and_loop_plays_back() {
    let dir = support::scratch_dir("bake_blend");
    let model = support::asset("character.glb");
    let clips = |rig: &Rig| {
        vec![
            ClipWeight {
                clip: support::clip(rig, "walk"),
                weight: 0.6,
            },
            ClipWeight {
                clip: support::clip(rig, "wave"),
                weight: 0.4,
            },
        ]
    };
    let node = |rig: &Rig, name: &str| {
        rig.nodes
            .iter()
            .position(|n| n.name.as_deref() == Some(name))
            .unwrap()
    };
    let ik = |rig: &Rig| {
        vec![IkSolve::TwoBone(TwoBoneIk::new(
            node(rig, "upper_arm.L"),
            node(rig, "lower_arm.L"),
            node(rig, "hand.L"),
            Vec3::new(0.4, 1.3, 0.2),
        ))]
    };
    let args = [
        "--clip",
        "walk:0.6",
        "--clip",
        "wave:0.4",
        "--play",
        "loop",
        "--ik-two-bone",
        "upper_arm.L,lower_arm.L,hand.L:0.4,1.3,0.2",
    ];
    let mut exact = args.to_vec();
    exact.push("--no-reduce");
    let (p, r) = playback(
        &model,
        &dir.join("all.glb"),
        &exact,
        &clips,
        &ik,
        PlayMode::Loop,
    );
    assert!(p <= 1e-5 && r <= 1e-5, "every key: {p} × extent, basis {r}");
    let (p, r) = playback(
        &model,
        &dir.join("reduced.gltf"),
        &args,
        &clips,
        &ik,
        PlayMode::Loop,
    );
    assert!(
        p <= 1e-4 / 1.0 + 1e-5 && r <= 1e-4 + 1e-5,
        "reduced: {p} × extent, basis {r}"
    );
}

#[test]
fn baked_masked_and_additive_layers_play_back_and_validate() {
    let dir = support::scratch_dir("bake_layers");
    let model = support::asset("character.glb");
    let out = dir.join("layers.glb");
    bake(
        &model,
        &out,
        &[
            "--name",
            "baked-for-test",
            "--clip",
            "walk",
            "--clip",
            "wave@mask=upper_arm.L",
            "--additive",
            "wave:0.5@ref=rest",
            "--no-reduce",
        ],
    );
    let rig = support::load(&model);
    let (walk, wave) = (support::clip(&rig, "walk"), support::clip(&rig, "wave"));
    let arm = rig
        .nodes
        .iter()
        .position(|n| n.name.as_deref() == Some("upper_arm.L"))
        .unwrap();
    let mut mask = vec![0.0f32; rig.nodes.len()];
    for (n, node) in rig.nodes.iter().enumerate() {
        if n == arm || node.parent.is_some_and(|p| mask[p] > 0.0) {
            mask[n] = 1.0;
        }
    }
    let layers = [
        ClipLayer {
            clip: wave,
            weight: 1.0,
            mask: Some(&mask),
            additive: None,
        },
        ClipLayer {
            clip: wave,
            weight: 0.5,
            mask: None,
            additive: Some(AdditiveReference::Rest),
        },
    ];
    let clips = [ClipWeight {
        clip: walk,
        weight: 1.0,
    }];
    let end = rig.clips[walk].end.max(rig.clips[wave].end);
    let times: Vec<f32> = (0..=(end * FPS).round() as u32)
        .map(|k| k as f32 / FPS)
        .collect();
    let mut ev = Evaluator::new(&rig);
    let live: Vec<Vec<Mat4>> = times
        .iter()
        .map(|&time| {
            let req = PoseRequest {
                layers: &layers,
                ..PoseRequest::new(&clips, time)
            };
            ev.evaluate(&rig, &req).unwrap().world.clone()
        })
        .collect();
    let baked = support::load(&out);
    let clip = support::clip(&baked, "baked-for-test");
    let played = worlds(
        &baked,
        &[ClipWeight { clip, weight: 1.0 }],
        &[],
        PlayMode::Clamp,
        &times,
    );
    let (p, r) = worst(&live, &played, extent(&live));
    eprintln!("masked + additive bake, every key: position {p:e} × extent, basis {r:e}");
    assert!(p <= 1e-5 && r <= 1e-5, "{p} × extent, basis {r}");
    let Some(script) = validator() else {
        return;
    };
    let reports = validate(&script, std::slice::from_ref(&out));
    let errors = issues(&reports[0], 0);
    assert!(errors.is_empty(), "validator errors: {errors:?}");
    eprintln!(
        "validator: {}: {} errors, {} warnings",
        out.display(),
        reports[0]["errors"],
        reports[0]["warnings"]
    );
}
