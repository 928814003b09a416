//! Walks the glTF-Validator corpus in `../shared/gltf/invalid`: every file must load or fail
//! with a typed error, never panic or hang; files the validator reports without errors (and
//! that require no extension) must load. Prints a tally of outcomes by error kind.
//!
//! Also unit tests for specific rejections on small hand-made files with data URIs.

mod support;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

use rigblend::import::{self, ImportError};

/// Longest a single load may take before the test calls it a hang.
const WATCHDOG: Duration = Duration::from_secs(5);

fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            walk(&path, out);
        } else if matches!(
            path.extension().and_then(|e| e.to_str()),
            Some("gltf" | "glb")
        ) {
            out.push(path);
        }
    }
}

/// The JSON of a .gltf, or the JSON chunk of a .glb, if it parses.
fn file_json(path: &Path) -> Option<serde_json::Value> {
    let bytes = std::fs::read(path).ok()?;
    let json = if bytes.starts_with(b"glTF") {
        let len = u32::from_le_bytes(bytes.get(12..16)?.try_into().ok()?) as usize;
        bytes.get(20..20usize.checked_add(len)?)?.to_vec()
    } else {
        bytes
    };
    serde_json::from_slice(&json).ok()
}

/// `issues.numErrors` of the validator's report beside the file.
fn expected_errors(path: &Path) -> Option<u64> {
    let mut report = path.as_os_str().to_owned();
    report.push(".report.json");
    let text = std::fs::read_to_string(PathBuf::from(report)).ok()?;
    let json: serde_json::Value = serde_json::from_str(&text).ok()?;
    json["issues"]["numErrors"].as_u64()
}

enum Outcome {
    Loaded,
    Rejected(&'static str, String),
    Panicked(String),
    Hung,
}

fn load_with_watchdog(path: &Path) -> Outcome {
    let (tx, rx) = mpsc::channel();
    let owned = path.to_path_buf();
    std::thread::spawn(move || {
        let result = std::panic::catch_unwind(|| import::load(&owned));
        let outcome = match result {
            Ok(Ok(_)) => Outcome::Loaded,
            Ok(Err(e)) => Outcome::Rejected(e.kind(), e.to_string()),
            Err(p) => Outcome::Panicked(
                p.downcast_ref::<String>()
                    .cloned()
                    .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                    .unwrap_or_default(),
            ),
        };
        let _ = tx.send(outcome);
    });
    rx.recv_timeout(WATCHDOG).unwrap_or(Outcome::Hung)
}

#[test]
fn invalid_corpus_loads_or_rejects_cleanly() {
    let Some(dir) = support::invalid_dir() else {
        return;
    };
    let mut files = Vec::new();
    walk(&dir, &mut files);
    assert!(files.len() > 300, "corpus has {} files", files.len());

    let mut tally: BTreeMap<&'static str, usize> = BTreeMap::new();
    let mut loaded = 0usize;
    let mut failures = Vec::new();
    let mut must_load = 0usize;
    for path in &files {
        let rel = path.strip_prefix(&dir).unwrap().display().to_string();
        let requires_extension = file_json(path).is_some_and(|j| {
            j["extensionsRequired"]
                .as_array()
                .is_some_and(|a| !a.is_empty())
        });
        let should_load = expected_errors(path) == Some(0) && !requires_extension;
        must_load += usize::from(should_load);
        match load_with_watchdog(path) {
            Outcome::Loaded => loaded += 1,
            Outcome::Rejected(kind, message) => {
                *tally.entry(kind).or_default() += 1;
                if message.contains('\n') {
                    failures.push(format!("{rel}: message is not one line: {message:?}"));
                }
                if should_load {
                    failures.push(format!(
                        "{rel}: clean per validator but rejected: {message}"
                    ));
                }
            }
            Outcome::Panicked(message) => failures.push(format!("{rel}: panicked: {message}")),
            Outcome::Hung => failures.push(format!("{rel}: took longer than {WATCHDOG:?}")),
        }
    }
    let rejected: usize = tally.values().sum();
    println!(
        "invalid corpus: {} files, {loaded} loaded, {rejected} rejected ({must_load} must load)",
        files.len()
    );
    for (kind, n) in &tally {
        println!("  rejected as {kind}: {n}");
    }
    assert!(
        failures.is_empty(),
        "{} problems:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// Single-byte corruptions of small sample files (deterministic positions, JSON and BIN
/// alike) must load or fail cleanly, never panic.
#[test]
fn corrupted_samples_never_panic() {
    let Some(dir) = support::invalid_dir() else {
        return;
    };
    let samples = dir.join("../samples");
    for rel in [
        "BoxAnimated/glTF-Binary/BoxAnimated.glb",
        "RiggedSimple/glTF-Binary/RiggedSimple.glb",
        "AnimatedMorphCube/glTF-Binary/AnimatedMorphCube.glb",
        "SimpleSkin/glTF/SimpleSkin.gltf",
    ] {
        let path = samples.join(rel);
        let base = path.parent().map(Path::to_path_buf);
        let original = std::fs::read(&path).unwrap();
        // A small linear congruential generator: reproducible positions and values.
        let mut state = 0x2545_f491_u64;
        let mut next = || {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1);
            (state >> 33) as usize
        };
        let mut outcomes = [0usize; 2];
        for _ in 0..2000 {
            let mut bytes = original.clone();
            let at = next() % bytes.len();
            bytes[at] = (next() % 256) as u8;
            let result = std::panic::catch_unwind(|| import::load_slice(&bytes, base.as_deref()));
            match result {
                Ok(r) => outcomes[usize::from(r.is_err())] += 1,
                Err(_) => panic!("{rel}: panicked with byte {at} changed to {}", bytes[at]),
            }
        }
        println!(
            "{rel}: {} loaded, {} rejected after corruption",
            outcomes[0], outcomes[1]
        );
        // Truncations at every 97th byte.
        for len in (0..original.len()).step_by(97) {
            let r =
                std::panic::catch_unwind(|| import::load_slice(&original[..len], base.as_deref()));
            assert!(r.is_ok(), "{rel}: panicked when truncated to {len} bytes");
            assert!(
                r.unwrap().is_err(),
                "{rel}: truncated to {len} bytes but loaded"
            );
        }
    }
}

/// Every member and element of the JSON of small samples removed, replaced by a string or
/// an empty array, and every number replaced by values that break indices, counts and
/// offsets, one at a time: each variant must load or fail cleanly, never panic.
#[test]
fn json_mutations_never_panic() {
    fn numbers(v: &serde_json::Value, path: &mut Vec<String>, out: &mut Vec<String>) {
        if !path.is_empty() {
            out.push(format!("/{}", path.join("/")));
        }
        match v {
            serde_json::Value::Array(a) => {
                for (i, x) in a.iter().enumerate() {
                    path.push(i.to_string());
                    numbers(x, path, out);
                    path.pop();
                }
            }
            serde_json::Value::Object(o) => {
                for (k, x) in o {
                    path.push(k.clone());
                    numbers(x, path, out);
                    path.pop();
                }
            }
            _ => {}
        }
    }
    let Some(dir) = support::invalid_dir() else {
        return;
    };
    let samples = dir.join("../samples");
    for rel in [
        "RiggedSimple/glTF-Binary/RiggedSimple.glb",
        "AnimatedMorphCube/glTF-Binary/AnimatedMorphCube.glb",
        "InterpolationTest/glTF-Binary/InterpolationTest.glb",
    ] {
        let original = std::fs::read(samples.join(rel)).unwrap();
        let u32_at = |o: usize| u32::from_le_bytes(original[o..o + 4].try_into().unwrap()) as usize;
        let json_len = u32_at(12);
        let json: serde_json::Value = serde_json::from_slice(&original[20..20 + json_len]).unwrap();
        let bin = &original[20 + json_len..];
        let mut pointers = Vec::new();
        numbers(&json, &mut Vec::new(), &mut pointers);
        let mut rejected = 0usize;
        let mut loads = 0usize;
        for pointer in &pointers {
            let value = json.pointer(pointer).unwrap();
            let old = value.as_f64().unwrap_or(0.0);
            let mut replacements = vec![
                serde_json::Value::Null,
                serde_json::json!("x"),
                serde_json::json!([]),
            ];
            if value.is_number() {
                replacements.extend([
                    serde_json::json!(0),
                    serde_json::json!(old + 1.0),
                    serde_json::json!(u32::MAX),
                    serde_json::json!(u64::MAX),
                    serde_json::json!(-1),
                    serde_json::json!(0.5),
                ]);
            }
            for replacement in replacements {
                let mut mutated = json.clone();
                let (parent, key) = pointer.rsplit_once('/').unwrap();
                if replacement.is_null() {
                    // Null stands for "remove this member or element".
                    match mutated.pointer_mut(parent).unwrap() {
                        serde_json::Value::Object(o) => {
                            o.remove(key);
                        }
                        serde_json::Value::Array(a) => {
                            a.remove(key.parse::<usize>().unwrap());
                        }
                        _ => unreachable!(),
                    }
                } else {
                    *mutated.pointer_mut(pointer).unwrap() = replacement.clone();
                }
                let mut text = serde_json::to_vec(&mutated).unwrap();
                while text.len() % 4 != 0 {
                    text.push(b' ');
                }
                let mut glb = b"glTF".to_vec();
                glb.extend_from_slice(&2u32.to_le_bytes());
                glb.extend_from_slice(&((20 + text.len() + bin.len()) as u32).to_le_bytes());
                glb.extend_from_slice(&(text.len() as u32).to_le_bytes());
                glb.extend_from_slice(b"JSON");
                glb.extend_from_slice(&text);
                glb.extend_from_slice(bin);
                let result = std::panic::catch_unwind(|| import::load_slice(&glb, None));
                let Ok(result) = result else {
                    panic!("{rel}: panicked with {pointer} = {replacement}");
                };
                loads += 1;
                rejected += usize::from(result.is_err());
            }
        }
        println!("{rel}: {loads} JSON mutations, {rejected} rejected");
    }
}

// ---- hand-made files ---------------------------------------------------------------------

/// Base64 of little-endian bytes.
fn b64(bytes: &[u8]) -> String {
    const A: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(A[(n >> (18 - 6 * i)) as usize & 63] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn data_uri(bytes: &[u8]) -> String {
    format!("data:application/octet-stream;base64,{}", b64(bytes))
}

/// A one-buffer file with a single animation channel on node 0 (translation, LINEAR).
fn animation_file(times: &[f32], values: &[f32]) -> String {
    let mut bytes = f32_bytes(times);
    let values_offset = bytes.len();
    bytes.extend(f32_bytes(values));
    format!(
        r#"{{"asset":{{"version":"2.0"}},"nodes":[{{}}],"scenes":[{{"nodes":[0]}}],
        "buffers":[{{"byteLength":{len},"uri":"{uri}"}}],
        "bufferViews":[{{"buffer":0,"byteLength":{tl}}},{{"buffer":0,"byteOffset":{vo},"byteLength":{vl}}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":{tc},"type":"SCALAR"}},
                     {{"bufferView":1,"componentType":5126,"count":{vc},"type":"VEC3"}}],
        "animations":[{{"channels":[{{"sampler":0,"target":{{"node":0,"path":"translation"}}}}],
                        "samplers":[{{"input":0,"output":1}}]}}]}}"#,
        len = bytes.len(),
        uri = data_uri(&bytes),
        tl = values_offset,
        vo = values_offset,
        vl = bytes.len() - values_offset,
        tc = times.len(),
        vc = values.len() / 3,
    )
}

fn load_str(json: &str) -> Result<rigblend::scene::Rig, ImportError> {
    import::load_slice(json.as_bytes(), None)
}

#[test]
fn a_well_formed_animation_loads() {
    let rig = load_str(&animation_file(
        &[0.0, 1.0],
        &[0.0, 0.0, 0.0, 1.0, 2.0, 3.0],
    ))
    .unwrap();
    let ch = &rig.clips[0].channels[0];
    assert_eq!(ch.times, [0.0, 1.0]);
    assert_eq!(ch.values, [0.0, 0.0, 0.0, 1.0, 2.0, 3.0]);
    assert_eq!((rig.clips[0].start, rig.clips[0].end), (0.0, 1.0));
}

#[test]
fn keyframe_times_not_increasing_are_rejected() {
    let err = load_str(&animation_file(&[0.0, 1.0, 1.0], &[0.0; 9])).unwrap_err();
    assert!(
        matches!(err, ImportError::Animation { animation: 0, .. }),
        "{err}"
    );
    assert!(err.to_string().contains("strictly increasing"), "{err}");
}

#[test]
fn non_finite_keyframes_are_rejected() {
    let err = load_str(&animation_file(&[0.0, f32::NAN], &[0.0; 6])).unwrap_err();
    assert!(
        matches!(
            err,
            ImportError::NonFinite {
                accessor: 0,
                element: 1,
                ..
            }
        ),
        "{err}"
    );
    let err = load_str(&animation_file(
        &[0.0, 1.0],
        &[0.0, 0.0, 0.0, f32::INFINITY, 0.0, 0.0],
    ))
    .unwrap_err();
    assert!(
        matches!(
            err,
            ImportError::NonFinite {
                accessor: 1,
                element: 1,
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn output_count_must_match_the_keyframes() {
    let err = load_str(&animation_file(&[0.0, 1.0], &[0.0; 9])).unwrap_err();
    assert!(matches!(err, ImportError::Animation { .. }), "{err}");
}

/// A skinned triangle: 3 vertices with the given `JOINTS_0` (u8) and `WEIGHTS_0` (float);
/// node 0 holds mesh and skin, the skin's joints are node 1 and its child node 2.
/// `scene_roots` lists the scene's roots.
fn skinned_file(
    joints_attr: [[u8; 4]; 3],
    weights_attr: [[f32; 4]; 3],
    scene_roots: &str,
) -> String {
    let mut bytes = f32_bytes(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    let joints_offset = bytes.len();
    bytes.extend(joints_attr.iter().flatten());
    let weights_offset = bytes.len();
    bytes.extend(f32_bytes(&weights_attr.concat()));
    format!(
        r#"{{"asset":{{"version":"2.0"}},
        "nodes":[{{"mesh":0,"skin":0}},{{"children":[2]}},{{}}],
        "scenes":[{{"nodes":{scene_roots}}}],
        "skins":[{{"joints":[1,2]}}],
        "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0,"JOINTS_0":1,"WEIGHTS_0":2}}}}]}}],
        "buffers":[{{"byteLength":{len},"uri":"{uri}"}}],
        "bufferViews":[{{"buffer":0,"byteLength":36}},
                       {{"buffer":0,"byteOffset":{jo},"byteLength":12}},
                       {{"buffer":0,"byteOffset":{wo},"byteLength":48}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3","min":[0,0,0],"max":[1,1,0]}},
                     {{"bufferView":1,"componentType":5121,"count":3,"type":"VEC4"}},
                     {{"bufferView":2,"componentType":5126,"count":3,"type":"VEC4"}}]}}"#,
        len = bytes.len(),
        uri = data_uri(&bytes),
        jo = joints_offset,
        wo = weights_offset,
    )
}

const W: [[f32; 4]; 3] = [
    [1.0, 0.0, 0.0, 0.0],
    [0.5, 0.5, 0.0, 0.0],
    [1.0, 0.0, 0.0, 0.0],
];

#[test]
fn a_well_formed_skin_loads() {
    let rig = load_str(&skinned_file(
        [[0, 0, 0, 0], [0, 1, 0, 0], [1, 0, 0, 0]],
        W,
        "[0,1]",
    ))
    .unwrap();
    assert_eq!(rig.skins[0].joints.len(), 2);
    let inf = rig.meshes[0].primitives[0].influences.as_ref().unwrap();
    assert_eq!(inf.count, 4);
    assert_eq!(inf.joints[1][..4], [0, 1, 0, 0]);
    assert_eq!(inf.weights[1][..4], [0.5, 0.5, 0.0, 0.0]);
    assert_eq!(
        rig.skins[0].inverse_bind,
        vec![glam::Mat4::IDENTITY; 2],
        "identity when absent"
    );
}

#[test]
fn joint_indices_out_of_range_are_rejected() {
    let err = load_str(&skinned_file(
        [[0, 0, 0, 0], [0, 2, 0, 0], [1, 0, 0, 0]],
        W,
        "[0,1]",
    ))
    .unwrap_err();
    assert!(
        matches!(
            err,
            ImportError::JointOutOfRange {
                vertex: 1,
                joint: 2,
                joint_count: 2,
                ..
            }
        ),
        "{err}"
    );
    // With weight zero the slot is unused: replaced by joint 0 instead of failing.
    let rig = load_str(&skinned_file(
        [[0, 0, 0, 9], [0, 1, 0, 0], [1, 0, 0, 0]],
        W,
        "[0,1]",
    ))
    .unwrap();
    let inf = rig.meshes[0].primitives[0].influences.as_ref().unwrap();
    assert_eq!(inf.joints[0][3], 0);
}

#[test]
fn a_skin_whose_joints_are_not_in_the_scene_is_rejected() {
    let err = load_str(&skinned_file(
        [[0, 0, 0, 0], [0, 1, 0, 0], [1, 0, 0, 0]],
        W,
        "[0]",
    ))
    .unwrap_err();
    assert!(matches!(err, ImportError::Skin { skin: 0, .. }), "{err}");
}

#[test]
fn non_finite_weights_are_rejected() {
    let mut w = W;
    w[2][1] = f32::NAN;
    let err = load_str(&skinned_file(
        [[0, 0, 0, 0], [0, 1, 0, 0], [1, 0, 0, 0]],
        w,
        "[0,1]",
    ))
    .unwrap_err();
    assert!(
        matches!(
            err,
            ImportError::NonFinite {
                accessor: 2,
                element: 2,
                ..
            }
        ),
        "{err}"
    );
}

#[test]
fn node_loops_are_rejected() {
    let json = r#"{"asset":{"version":"2.0"},"nodes":[{"children":[1]},{"children":[2]},{"children":[1]}]}"#;
    let err = load_str(json).unwrap_err();
    assert!(matches!(err, ImportError::Hierarchy { .. }), "{err}");
    let json = r#"{"asset":{"version":"2.0"},"nodes":[{"children":[1]},{"children":[0]}]}"#;
    let err = load_str(json).unwrap_err();
    assert!(matches!(err, ImportError::Hierarchy { .. }), "{err}");
}

#[test]
fn nodes_are_reordered_parent_first() {
    let json = r#"{"asset":{"version":"2.0"},"nodes":[{"name":"leaf"},{"name":"root","children":[2]},{"name":"mid","children":[0]}],
        "scenes":[{"nodes":[1]}]}"#;
    let rig = load_str(json).unwrap();
    let names: Vec<_> = rig
        .nodes
        .iter()
        .map(|n| n.name.as_deref().unwrap())
        .collect();
    assert_eq!(names, ["root", "mid", "leaf"]);
    assert_eq!(rig.nodes[2].gltf_index, 0);
    assert_eq!(rig.nodes[2].parent, Some(1));
    assert_eq!(rig.scenes[0].roots, [0]);
}

/// A triangle whose POSITION accessor declares `count` elements in a 36-byte view.
fn triangle_with_count(count: usize) -> String {
    let bytes = f32_bytes(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    format!(
        r#"{{"asset":{{"version":"2.0"}},"meshes":[{{"primitives":[{{"attributes":{{"POSITION":0}}}}]}}],
        "buffers":[{{"byteLength":36,"uri":"{}"}}],"bufferViews":[{{"buffer":0,"byteLength":36}}],
        "accessors":[{{"bufferView":0,"componentType":5126,"count":{count},"type":"VEC3","min":[0,0,0],"max":[1,1,0]}}]}}"#,
        data_uri(&bytes)
    )
}

#[test]
fn a_declared_count_beyond_the_view_is_an_error_not_an_allocation() {
    assert_eq!(
        load_str(&triangle_with_count(3)).unwrap().meshes[0].primitives[0].vertex_count(),
        3
    );
    for count in [4usize, 1 << 40, usize::MAX / 16, usize::MAX] {
        let err = load_str(&triangle_with_count(count)).unwrap_err();
        assert!(
            matches!(
                err,
                ImportError::AccessorOutOfBounds { accessor: 0, .. }
                    | ImportError::Accessor { .. }
                    | ImportError::Validation { .. }
            ),
            "count {count}: {err}"
        );
    }
}

#[test]
fn a_buffer_shorter_than_declared_is_rejected() {
    let json =
        triangle_with_count(3).replace(r#""byteLength":36,"uri""#, r#""byteLength":40,"uri""#);
    let err = load_str(&json).unwrap_err();
    assert!(
        matches!(err, ImportError::Buffer { buffer: 0, .. }),
        "{err}"
    );
}

#[test]
fn external_files_need_a_base_directory() {
    let json = r#"{"asset":{"version":"2.0"},"buffers":[{"byteLength":12,"uri":"x.bin"}],
        "bufferViews":[{"buffer":0,"byteLength":12}],
        "accessors":[{"bufferView":0,"componentType":5126,"count":1,"type":"VEC3","min":[0,0,0],"max":[0,0,0]}],
        "meshes":[{"primitives":[{"attributes":{"POSITION":0}}]}]}"#;
    let err = load_str(json).unwrap_err();
    assert!(matches!(err, ImportError::Uri { .. }), "{err}");
}
