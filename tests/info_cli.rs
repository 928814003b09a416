//! `rigblend info` as a subprocess: text, JSON, and a missing file.

mod support;

use std::process::Command;

fn rigblend() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rigblend"))
}

#[test]
fn json_describes_fox() {
    let Some(fox) = support::sample_file("Fox/glTF-Binary/Fox.glb") else {
        return;
    };
    let out = rigblend()
        .arg("info")
        .arg(&fox)
        .arg("--json")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "stderr: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("stdout is JSON");
    assert_eq!(json["skins"][0]["joint_count"], 24);
    assert_eq!(json["skins"][0]["joints"].as_array().unwrap().len(), 24);
    let clips = json["clips"].as_array().unwrap();
    let names: Vec<_> = clips.iter().map(|c| c["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["Survey", "Walk", "Run"]);
    let channels: u64 = clips.iter().map(|c| c["channels"].as_u64().unwrap()).sum();
    assert_eq!(channels, 63);
    assert!(clips
        .iter()
        .all(|c| c["interpolations"]["LINEAR"] == c["channels"]));
    let prim = &json["meshes"][0]["primitives"][0];
    assert_eq!(prim["influences"], 4);
    let attributes: Vec<_> = prim["attributes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_str().unwrap())
        .collect();
    assert!(
        attributes.contains(&"POSITION") && attributes.contains(&"JOINTS_0"),
        "{attributes:?}"
    );
    assert!(prim["vertices"].as_u64().unwrap() > 0 && prim["triangles"].as_u64().unwrap() > 0);
    assert_eq!(json["nodes"].as_array().unwrap().len(), 26);
}

#[test]
fn json_reports_morph_targets_and_interpolations() {
    let Some(path) = support::sample_file("InterpolationTest/glTF-Binary/InterpolationTest.glb")
    else {
        return;
    };
    let out = rigblend()
        .arg("info")
        .arg(&path)
        .arg("--json")
        .output()
        .unwrap();
    assert!(out.status.success());
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let total = |mode: &str| -> u64 {
        json["clips"]
            .as_array()
            .unwrap()
            .iter()
            .map(|c| c["interpolations"][mode].as_u64().unwrap())
            .sum()
    };
    assert_eq!(
        (total("STEP"), total("LINEAR"), total("CUBICSPLINE")),
        (3, 3, 3)
    );

    let Some(path) = support::sample_file("AnimatedMorphCube/glTF-Binary/AnimatedMorphCube.glb")
    else {
        return;
    };
    let out = rigblend()
        .arg("info")
        .arg(&path)
        .arg("--json")
        .output()
        .unwrap();
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(json["meshes"][0]["morph_targets"], 2);
    assert!((json["clips"][0]["duration"].as_f64().unwrap() - 4.2).abs() < 1e-3);
}

#[test]
fn text_describes_a_skin() {
    let Some(path) = support::sample_file("SimpleSkin/glTF/SimpleSkin.gltf") else {
        return;
    };
    let out = rigblend().arg("info").arg(&path).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("skins: 1"), "{text}");
    assert!(text.contains("2 joints"), "{text}");
    assert!(text.contains("clips: 1"), "{text}");
    assert!(text.contains("LINEAR×1"), "{text}");
}

#[test]
fn a_missing_file_is_one_line_and_exit_2() {
    let out = rigblend()
        .args(["info", "/nonexistent/rig.glb"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8(out.stderr).unwrap();
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(stderr.contains("rig.glb"), "{stderr}");
    assert!(out.stdout.is_empty());
}

/// `info --json` and `pose --json --vertices` agree on a skinned mesh with
/// `EXT_mesh_gpu_instancing`: the node lists its copies, each copy is one posed mesh entry,
/// and nothing is warned about.
#[test]
fn skinned_instancing_is_listed_by_info_and_pose() {
    use glam::{Mat4, Vec3, Vec4};
    use rigblend::authoring::{GltfBuilder, Indices, JointIndices, PrimitiveSpec};
    use rigblend::scene::Trs;
    let mut b = GltfBuilder::new();
    let joint = b.add_node("joint", Trs::IDENTITY).unwrap();
    let body = b.add_node("body", Trs::IDENTITY).unwrap();
    let skin = b
        .add_skin("skin", &[joint], &[Mat4::IDENTITY], None)
        .unwrap();
    let mesh = b
        .add_mesh(
            "tri",
            &[PrimitiveSpec {
                positions: &[Vec3::ZERO, Vec3::X, Vec3::Y],
                normals: None,
                uvs: None,
                colors: None,
                joints: Some(JointIndices::U8(&[[0; 4]; 3])),
                weights: Some(&[Vec4::X; 3]),
                indices: Indices::U16(&[0, 1, 2]),
                material: None,
            }],
        )
        .unwrap();
    b.set_mesh(body, mesh, Some(skin)).unwrap();
    let at = |x: f32| Trs {
        translation: Vec3::new(x, 0.0, 0.0),
        ..Trs::IDENTITY
    };
    b.set_gpu_instances(body, &[at(-2.0), at(3.0)]).unwrap();
    b.set_scene("scene", &[joint, body]).unwrap();
    let path = std::env::temp_dir().join(format!(
        "rigblend-info-skinned-instancing-{}.glb",
        std::process::id()
    ));
    std::fs::write(&path, b.to_glb().unwrap()).unwrap();
    let run = |args: &[&str]| -> serde_json::Value {
        let out = rigblend().args(args).arg(&path).output().unwrap();
        assert!(
            out.status.success(),
            "stderr: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        serde_json::from_slice(&out.stdout).expect("stdout is JSON")
    };
    let info = run(&["info", "--json"]);
    let pose = run(&["pose", "--json", "--vertices"]);
    std::fs::remove_file(&path).ok();
    assert_eq!(info["warnings"], serde_json::json!([]));
    assert_eq!(info["nodes"][1]["name"], "body");
    assert_eq!(info["nodes"][1]["gpu_instances"], 2);
    assert!(info["nodes"][0].get("gpu_instances").is_none());
    let meshes = pose["meshes"].as_array().unwrap();
    let listed: Vec<_> = meshes
        .iter()
        .map(|m| {
            (
                m["node"].as_u64(),
                m["copy"].as_u64(),
                m["positions"][0][0].as_f64(),
            )
        })
        .collect();
    assert_eq!(
        listed,
        [
            (Some(1), Some(0), Some(-2.0)),
            (Some(1), Some(1), Some(3.0))
        ]
    );
}
