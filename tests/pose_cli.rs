//! `rigblend pose` as a subprocess: IK flags and pose streams.

mod support;

use std::process::Command;

use serde_json::Value;

fn pose(args: &[&str]) -> Vec<Value> {
    let out = Command::new(env!("CARGO_BIN_EXE_rigblend"))
        .arg("pose")
        .args(args)
        .output()
        .expect("spawning rigblend");
    support::assert_success(&out, &format!("rigblend pose {args:?}"));
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

/// The world position of the node called `name` in one pose document.
fn position(doc: &Value, name: &str) -> [f64; 3] {
    let node = doc["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|n| n["name"] == name)
        .unwrap_or_else(|| panic!("no node {name}"));
    let w = node["world"].as_array().unwrap();
    [12, 13, 14].map(|i| w[i].as_f64().unwrap())
}

fn distance(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[test]
fn two_bone_ik_flag_puts_the_hand_on_the_target() {
    let file = support::asset("character.glb");
    let file = file.to_str().unwrap();
    let target = [0.5, 1.2, 0.3];
    let docs = pose(&[
        file,
        "--time",
        "0.3",
        "--json",
        "--ik-two-bone",
        "upper_arm.L,lower_arm.L,hand.L:0.5,1.2,0.3:0,0,-1",
    ]);
    let hand = position(&docs[0], "hand.L");
    assert!(distance(hand, target) < 1e-5, "hand at {hand:?}");
    // The shoulder does not move, nor does the other arm.
    let plain = pose(&[file, "--time", "0.3", "--json"]);
    for name in ["upper_arm.L", "hand.R", "head"] {
        assert!(distance(position(&docs[0], name), position(&plain[0], name)) < 1e-6);
    }
}

#[test]
fn aim_flag_points_the_joint_at_the_target() {
    let file = support::asset("character.glb");
    let docs = pose(&[
        file.to_str().unwrap(),
        "--json",
        "--aim",
        "head:0,1.6,2:0,0,1",
    ]);
    let head = docs[0]["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|n| n["name"] == "head")
        .unwrap()["world"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect::<Vec<_>>();
    // The head's +Z axis (third column) points from the head at (0, 1.6, 2).
    let origin = [head[12], head[13], head[14]];
    let to = [-origin[0], 1.6 - origin[1], 2.0 - origin[2]];
    let len = (to[0] * to[0] + to[1] * to[1] + to[2] * to[2]).sqrt();
    let z = [head[8], head[9], head[10]];
    let zl = (z[0] * z[0] + z[1] * z[1] + z[2] * z[2]).sqrt();
    let cos = (z[0] * to[0] + z[1] * to[1] + z[2] * to[2]) / (len * zl);
    assert!(cos > 1.0 - 1e-9, "cos = {cos}");
}

#[test]
fn bad_ik_flags_fail_with_one_line() {
    let file = support::asset("character.glb");
    for bad in [
        ["--ik-two-bone", "nope,lower_arm.L,hand.L:0,1,0"],
        ["--ik-two-bone", "hand.L,lower_arm.L,upper_arm.L:0,1,0"],
        ["--ik-two-bone", "upper_arm.L,hand.L:0,1,0"],
        ["--aim", "head:0,1"],
        ["--aim", "head:0,1,2:0,0,0"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_rigblend"))
            .arg("pose")
            .arg(&file)
            .args(bad)
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{bad:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{bad:?}: {err}");
    }
}

#[test]
fn pose_stream_has_one_line_per_frame_matching_single_poses() {
    let file = support::asset("character.glb");
    let file = file.to_str().unwrap();
    let docs = pose(&[file, "--frames", "2..=6", "--fps", "10", "--play", "loop"]);
    assert_eq!(docs.len(), 5);
    for (k, doc) in (2..=6).zip(&docs) {
        let t = k as f32 / 10.0;
        assert_eq!(doc["time"].as_f64().unwrap() as f32, t);
        let single = pose(&[file, "--time", &t.to_string(), "--json", "--play", "loop"]);
        let mut without_time = doc.clone();
        without_time.as_object_mut().unwrap().remove("time");
        assert_eq!(without_time, single[0], "frame {k}");
    }
}

#[test]
fn root_motion_extract_writes_a_continuous_trajectory() {
    let Some(samples) = support::samples_dir() else {
        return;
    };
    let file = samples.join("CesiumMan/glTF-Binary/CesiumMan.glb");
    let dir = support::scratch_dir("pose_root_motion");
    let json = dir.join("root.json");
    let node = "Skeleton_torso_joint_1";
    let docs = pose(&[
        file.to_str().unwrap(),
        "--play",
        "loop",
        "--frames",
        "0..=180",
        "--fps",
        "30",
        "--root-motion",
        node,
        "--root-motion-mode",
        "extract",
        "--root-motion-out",
        json.to_str().unwrap(),
    ]);
    assert_eq!(docs.len(), 181);
    let doc: Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let frames = doc["frames"].as_array().unwrap();
    assert_eq!(frames.len(), 181);
    // Chaining the per-frame deltas gives the total (three loops of a 1.96 s clip).
    let (mut x, mut z, mut yaw) = (0.0f64, 0.0f64, 0.0f64);
    for f in &frames[1..] {
        let d = &f["delta"];
        let (dx, dz, dy) = (
            d["x"].as_f64().unwrap(),
            d["z"].as_f64().unwrap(),
            d["yaw"].as_f64().unwrap(),
        );
        x += dx * yaw.cos() + dz * yaw.sin();
        z += -dx * yaw.sin() + dz * yaw.cos();
        yaw += dy;
        assert!(dx.hypot(dz) < 0.05, "jump at t = {}", f["time"]);
    }
    let total = &doc["total"];
    assert!((x - total["x"].as_f64().unwrap()).abs() < 1e-4);
    assert!((z - total["z"].as_f64().unwrap()).abs() < 1e-4);
    assert!((yaw - total["yaw"].as_f64().unwrap()).abs() < 1e-4);
    eprintln!("CesiumMan root motion over 3 loops: {total}");
}
