//! Imports every sample model of `../shared/gltf/samples` and checks facts taken from the
//! table in `../shared/gltf/README.md` (written independently of this crate), plus numeric
//! spot checks against a tiny raw-buffer reader written here.

mod support;

use std::path::Path;

use rigblend::import;
use rigblend::scene::{Interpolation, Property, Rig, Topology};

/// Expected facts per model, copied from the README table.
struct Expect {
    name: &'static str,
    path: &'static str,
    /// Joint count per skin.
    skins: &'static [usize],
    clips: usize,
    /// Channels over all clips.
    channels: usize,
    /// Longest clip end in seconds.
    max_end: f32,
    /// (STEP, LINEAR, CUBICSPLINE) channel counts.
    interp: (usize, usize, usize),
    /// (translation, rotation, scale, weights) channel counts.
    paths: (usize, usize, usize, usize),
    /// Largest number of morph targets of any mesh.
    max_targets: usize,
}

const MODELS: &[Expect] = &[
    Expect {
        name: "AnimatedMorphCube",
        path: "AnimatedMorphCube/glTF-Binary/AnimatedMorphCube.glb",
        skins: &[],
        clips: 1,
        channels: 1,
        max_end: 4.2,
        interp: (0, 1, 0),
        paths: (0, 0, 0, 1),
        max_targets: 2,
    },
    Expect {
        name: "AnimatedTriangle",
        path: "AnimatedTriangle/glTF/AnimatedTriangle.gltf",
        skins: &[],
        clips: 1,
        channels: 1,
        max_end: 1.0,
        interp: (0, 1, 0),
        paths: (0, 1, 0, 0),
        max_targets: 0,
    },
    Expect {
        name: "BoxAnimated",
        path: "BoxAnimated/glTF-Binary/BoxAnimated.glb",
        skins: &[],
        clips: 1,
        channels: 2,
        max_end: 3.708,
        interp: (0, 2, 0),
        paths: (1, 1, 0, 0),
        max_targets: 0,
    },
    Expect {
        name: "CesiumMan",
        path: "CesiumMan/glTF-Binary/CesiumMan.glb",
        skins: &[19],
        clips: 1,
        channels: 57,
        max_end: 2.0,
        interp: (0, 57, 0),
        paths: (19, 19, 19, 0),
        max_targets: 0,
    },
    Expect {
        name: "CesiumMilkTruck",
        path: "CesiumMilkTruck/glTF-Binary/CesiumMilkTruck.glb",
        skins: &[],
        clips: 1,
        channels: 2,
        max_end: 1.25,
        interp: (0, 2, 0),
        paths: (0, 2, 0, 0),
        max_targets: 0,
    },
    Expect {
        name: "Fox",
        path: "Fox/glTF-Binary/Fox.glb",
        skins: &[24],
        clips: 3,
        channels: 63,
        max_end: 3.417,
        interp: (0, 63, 0),
        paths: (3, 60, 0, 0),
        max_targets: 0,
    },
    Expect {
        name: "InterpolationTest",
        path: "InterpolationTest/glTF-Binary/InterpolationTest.glb",
        skins: &[],
        clips: 9,
        channels: 9,
        max_end: 1.708,
        interp: (3, 3, 3),
        paths: (3, 3, 3, 0),
        max_targets: 0,
    },
    Expect {
        name: "RiggedFigure",
        path: "RiggedFigure/glTF-Binary/RiggedFigure.glb",
        skins: &[19],
        clips: 1,
        channels: 57,
        max_end: 1.25,
        interp: (0, 57, 0),
        paths: (19, 19, 19, 0),
        max_targets: 0,
    },
    Expect {
        name: "RiggedSimple",
        path: "RiggedSimple/glTF-Binary/RiggedSimple.glb",
        skins: &[2],
        clips: 1,
        channels: 3,
        max_end: 2.083,
        interp: (0, 3, 0),
        paths: (1, 1, 1, 0),
        max_targets: 0,
    },
    Expect {
        name: "SimpleMorph",
        path: "SimpleMorph/glTF/SimpleMorph.gltf",
        skins: &[],
        clips: 1,
        channels: 1,
        max_end: 4.0,
        interp: (0, 1, 0),
        paths: (0, 0, 0, 1),
        max_targets: 2,
    },
    Expect {
        name: "SimpleSkin",
        path: "SimpleSkin/glTF/SimpleSkin.gltf",
        skins: &[2],
        clips: 1,
        channels: 1,
        max_end: 5.5,
        interp: (0, 1, 0),
        paths: (0, 1, 0, 0),
        max_targets: 0,
    },
];

fn load(dir: &Path, rel: &str) -> Rig {
    let path = dir.join(rel);
    import::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Structural invariants every imported rig must satisfy, whatever the model.
fn check_invariants(name: &str, rig: &Rig) {
    for (i, node) in rig.nodes.iter().enumerate() {
        if let Some(p) = node.parent {
            assert!(p < i, "{name}: node {i} has parent {p}, not before it");
            assert!(
                rig.nodes[p].children.contains(&i),
                "{name}: parent link of {i}"
            );
        }
        for &c in &node.children {
            assert_eq!(rig.nodes[c].parent, Some(i), "{name}: child link of {i}");
        }
    }
    let mut seen: Vec<usize> = rig.nodes.iter().map(|n| n.gltf_index).collect();
    seen.sort_unstable();
    assert_eq!(
        seen,
        (0..rig.nodes.len()).collect::<Vec<_>>(),
        "{name}: gltf_index is a permutation"
    );
    for skin in &rig.skins {
        assert_eq!(
            skin.joints.len(),
            skin.inverse_bind.len(),
            "{name}: one IBM per joint"
        );
    }
    for mesh in &rig.meshes {
        for p in &mesh.primitives {
            let n = p.vertex_count();
            assert!(
                p.indices.iter().all(|&i| (i as usize) < n),
                "{name}: index in range"
            );
            if p.topology == Topology::Triangles {
                assert_eq!(p.indices.len() % 3, 0, "{name}: whole triangles");
            }
            if let Some(inf) = &p.influences {
                assert!(inf.count == 4 || inf.count == 8);
                assert_eq!(inf.joints.len(), n);
                assert_eq!(inf.weights.len(), n);
            }
            assert_eq!(
                p.targets.len(),
                mesh.weights.len(),
                "{name}: one weight per target"
            );
        }
    }
    for clip in &rig.clips {
        for ch in &clip.channels {
            assert!(
                ch.times.windows(2).all(|w| w[0] < w[1]),
                "{name}: increasing times"
            );
            let per = if ch.interpolation == Interpolation::CubicSpline {
                3
            } else {
                1
            };
            assert_eq!(
                ch.values.len(),
                ch.times.len() * ch.components * per,
                "{name}: values"
            );
            assert!(ch.times[0] >= clip.start && *ch.times.last().unwrap() <= clip.end);
        }
    }
}

#[test]
fn all_samples_match_the_readme_table() {
    let Some(dir) = support::samples_dir() else {
        return;
    };
    for e in MODELS {
        let rig = load(&dir, e.path);
        let name = e.name;
        check_invariants(name, &rig);
        let joints: Vec<usize> = rig.skins.iter().map(|s| s.joints.len()).collect();
        assert_eq!(joints, e.skins, "{name}: joints per skin");
        assert_eq!(rig.clips.len(), e.clips, "{name}: clips");
        let channels: Vec<_> = rig.clips.iter().flat_map(|c| &c.channels).collect();
        assert_eq!(channels.len(), e.channels, "{name}: channels");
        let count =
            |f: &dyn Fn(&&&rigblend::scene::Channel) -> bool| channels.iter().filter(f).count();
        let interp = (
            count(&|c| c.interpolation == Interpolation::Step),
            count(&|c| c.interpolation == Interpolation::Linear),
            count(&|c| c.interpolation == Interpolation::CubicSpline),
        );
        assert_eq!(interp, e.interp, "{name}: interpolation kinds");
        let paths = (
            count(&|c| c.property == Property::Translation),
            count(&|c| c.property == Property::Rotation),
            count(&|c| c.property == Property::Scale),
            count(&|c| c.property == Property::Weights),
        );
        assert_eq!(paths, e.paths, "{name}: target paths");
        let max_end = rig.clips.iter().map(|c| c.end).fold(0.0, f32::max);
        assert!(
            (max_end - e.max_end).abs() < 1e-3,
            "{name}: max clip end {max_end}"
        );
        let max_targets = rig
            .meshes
            .iter()
            .map(|m| m.weights.len())
            .max()
            .unwrap_or(0);
        assert_eq!(max_targets, e.max_targets, "{name}: morph targets");
        let skinned = rig
            .meshes
            .iter()
            .flat_map(|m| &m.primitives)
            .any(|p| p.influences.is_some());
        assert_eq!(
            skinned,
            !e.skins.is_empty(),
            "{name}: JOINTS_0 present iff skinned"
        );
    }
}

#[test]
fn fox_clip_names_and_textures() {
    let Some(dir) = support::samples_dir() else {
        return;
    };
    let rig = load(&dir, "Fox/glTF-Binary/Fox.glb");
    let names: Vec<_> = rig
        .clips
        .iter()
        .map(|c| c.name.as_deref().unwrap_or(""))
        .collect();
    assert_eq!(names, ["Survey", "Walk", "Run"]);
    assert_eq!(rig.find_clip("Walk"), Some(1));
    assert_eq!(rig.images.len(), 1, "Fox has one texture image");
    let img = &rig.images[0];
    assert_eq!(img.rgba8.len(), (img.width * img.height * 4) as usize);
    let tex = rig.materials[0]
        .base_color_texture
        .expect("Fox material is textured");
    assert_eq!(tex.image, 0);
    // Every joint of the skin is a node of the default scene.
    let scene = rig.scene_nodes();
    assert!(rig.skins[0].joints.iter().all(|j| scene.contains(j)));
}

// ---- a tiny independent reader for float accessors --------------------------------------

struct Raw {
    json: serde_json::Value,
    buffers: Vec<Vec<u8>>,
}

fn read_raw(path: &Path) -> Raw {
    let bytes = std::fs::read(path).unwrap();
    let (json, bin) = if bytes.starts_with(b"glTF") {
        let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap()) as usize;
        let json_len = u32_at(12);
        let json = &bytes[20..20 + json_len];
        let bin_at = 20 + json_len;
        let bin_len = u32_at(bin_at);
        (
            json.to_vec(),
            Some(bytes[bin_at + 8..bin_at + 8 + bin_len].to_vec()),
        )
    } else {
        (bytes, None)
    };
    let json: serde_json::Value = serde_json::from_slice(&json).unwrap();
    let buffers = json["buffers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| match b["uri"].as_str() {
            Some(uri) => std::fs::read(path.parent().unwrap().join(uri)).unwrap(),
            None => bin.clone().unwrap(),
        })
        .collect();
    Raw { json, buffers }
}

/// Reads a dense FLOAT accessor (no sparse) as a flat list.
fn raw_floats(raw: &Raw, accessor: usize) -> Vec<f32> {
    let a = &raw.json["accessors"][accessor];
    assert_eq!(a["componentType"], 5126);
    let n = match a["type"].as_str().unwrap() {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" => 4,
        "MAT4" => 16,
        t => panic!("type {t}"),
    };
    let v = &raw.json["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
    let buf = &raw.buffers[v["buffer"].as_u64().unwrap() as usize];
    let start = v["byteOffset"].as_u64().unwrap_or(0) as usize
        + a["byteOffset"].as_u64().unwrap_or(0) as usize;
    let stride = v["byteStride"].as_u64().map_or(4 * n, |s| s as usize);
    let count = a["count"].as_u64().unwrap() as usize;
    let mut out = Vec::new();
    for e in 0..count {
        for c in 0..n {
            let o = start + e * stride + 4 * c;
            out.push(f32::from_le_bytes(buf[o..o + 4].try_into().unwrap()));
        }
    }
    out
}

/// Channel `channel` of animation `animation`: the raw times and values must equal the
/// imported ones exactly (keyframes are kept as stored).
fn check_channel(dir: &Path, rel: &str, animation: usize, channel: usize) {
    let path = dir.join(rel);
    let raw = read_raw(&path);
    let rig = import::load(&path).unwrap();
    let a = &raw.json["animations"][animation];
    let ch = &a["channels"][channel];
    let sampler = &a["samplers"][ch["sampler"].as_u64().unwrap() as usize];
    let times = raw_floats(&raw, sampler["input"].as_u64().unwrap() as usize);
    let values = raw_floats(&raw, sampler["output"].as_u64().unwrap() as usize);
    let imported = &rig.clips[animation].channels[channel];
    assert_eq!(imported.times, times, "{rel}: keyframe times");
    assert_eq!(imported.values, values, "{rel}: keyframe values");
    let node = ch["target"]["node"].as_u64().unwrap() as usize;
    assert_eq!(
        rig.nodes[imported.node].gltf_index, node,
        "{rel}: target node"
    );
}

#[test]
fn keyframes_equal_the_raw_buffers() {
    let Some(dir) = support::samples_dir() else {
        return;
    };
    check_channel(&dir, "AnimatedTriangle/glTF/AnimatedTriangle.gltf", 0, 0);
    check_channel(&dir, "Fox/glTF-Binary/Fox.glb", 1, 5);
    check_channel(
        &dir,
        "InterpolationTest/glTF-Binary/InterpolationTest.glb",
        2,
        0,
    );
    check_channel(&dir, "SimpleMorph/glTF/SimpleMorph.gltf", 0, 0);
}

#[test]
fn inverse_bind_matrices_equal_the_raw_buffer() {
    let Some(dir) = support::samples_dir() else {
        return;
    };
    let rel = "CesiumMan/glTF-Binary/CesiumMan.glb";
    let path = dir.join(rel);
    let raw = read_raw(&path);
    let rig = import::load(&path).unwrap();
    let ibm = raw_floats(
        &raw,
        raw.json["skins"][0]["inverseBindMatrices"]
            .as_u64()
            .unwrap() as usize,
    );
    let imported: Vec<f32> = rig.skins[0]
        .inverse_bind
        .iter()
        .flat_map(|m| m.to_cols_array())
        .collect();
    assert_eq!(imported, ibm);
    let joints: Vec<usize> = raw.json["skins"][0]["joints"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j.as_u64().unwrap() as usize)
        .collect();
    let imported: Vec<usize> = rig.skins[0]
        .joints
        .iter()
        .map(|&j| rig.nodes[j].gltf_index)
        .collect();
    assert_eq!(imported, joints);
}

/// Reads a dense `UNSIGNED_SHORT` `VEC4` accessor (`JOINTS_0` of the samples).
fn raw_u16x4(raw: &Raw, accessor: usize) -> Vec<[u16; 4]> {
    let a = &raw.json["accessors"][accessor];
    assert_eq!(a["componentType"], 5123);
    assert_eq!(a["type"], "VEC4");
    let v = &raw.json["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
    let buf = &raw.buffers[v["buffer"].as_u64().unwrap() as usize];
    let start = v["byteOffset"].as_u64().unwrap_or(0) as usize
        + a["byteOffset"].as_u64().unwrap_or(0) as usize;
    let stride = v["byteStride"].as_u64().map_or(8, |s| s as usize);
    (0..a["count"].as_u64().unwrap() as usize)
        .map(|e| {
            let o = start + e * stride;
            std::array::from_fn(|c| u16::from_le_bytes([buf[o + 2 * c], buf[o + 2 * c + 1]]))
        })
        .collect()
}

#[test]
fn skinned_vertices_equal_the_raw_buffers() {
    let Some(dir) = support::samples_dir() else {
        return;
    };
    for rel in [
        "SimpleSkin/glTF/SimpleSkin.gltf",
        "RiggedSimple/glTF-Binary/RiggedSimple.glb",
    ] {
        let path = dir.join(rel);
        let raw = read_raw(&path);
        let rig = import::load(&path).unwrap();
        let attributes = &raw.json["meshes"][0]["primitives"][0]["attributes"];
        let accessor = |name: &str| attributes[name].as_u64().unwrap() as usize;
        let p = &rig.meshes[0].primitives[0];
        let positions: Vec<f32> = p.positions.iter().flat_map(|v| v.to_array()).collect();
        assert_eq!(
            positions,
            raw_floats(&raw, accessor("POSITION")),
            "{rel}: POSITION"
        );
        let inf = p.influences.as_ref().expect("skinned");
        assert_eq!(inf.count, 4, "{rel}: one JOINTS/WEIGHTS set");
        let joints: Vec<[u16; 4]> = inf
            .joints
            .iter()
            .map(|j| [j[0], j[1], j[2], j[3]])
            .collect();
        assert_eq!(
            joints,
            raw_u16x4(&raw, accessor("JOINTS_0")),
            "{rel}: JOINTS_0"
        );
        let weights: Vec<f32> = inf.weights.iter().flat_map(|w| w[..4].to_vec()).collect();
        assert_eq!(
            weights,
            raw_floats(&raw, accessor("WEIGHTS_0")),
            "{rel}: WEIGHTS_0"
        );
        assert!(
            inf.joints.iter().all(|j| j[4..] == [0; 4]),
            "{rel}: unused slots are 0"
        );
    }
}
