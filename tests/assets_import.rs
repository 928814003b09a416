//! The committed assets load with rigblend's own importer and keep their documented shape.
//!
//! Pending: this file needs `rigblend::import::load` (branch `import`). Once that is
//! on main, move it to `tests/assets_import.rs`. It was checked against `import` at 00a1da3.

use rigblend::scene::Rig;
use std::path::PathBuf;

fn load(file: &str) -> Rig {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("assets")
        .join(file);
    let (rig, warnings) =
        rigblend::import::load_with_warnings(&path).unwrap_or_else(|e| panic!("{file}: {e}"));
    assert!(
        warnings.is_empty(),
        "{file}: importer warnings {warnings:?}"
    );
    rig
}

/// (file, joints, vertices, triangles, clips with durations)
type Expected = (
    &'static str,
    usize,
    usize,
    usize,
    &'static [(&'static str, f32)],
);

const EXPECTED: [Expected; 3] = [
    ("twist.glb", 2, 875, 1584, &[("twist", 2.0)]),
    ("bend.glb", 2, 595, 1056, &[("bend", 1.0)]),
    (
        "character.glb",
        17,
        2212,
        4224,
        &[("walk", 1.0), ("wave", 1.5)],
    ),
];

#[test]
fn assets_load_with_the_documented_joints_meshes_and_clips() {
    for (file, joints, vertices, triangles, clips) in EXPECTED {
        let rig = load(file);
        assert_eq!(rig.skins.len(), 1, "{file}: one skin");
        assert_eq!(rig.skins[0].joints.len(), joints, "{file}: joints");
        let prims = rig.meshes.iter().flat_map(|m| &m.primitives);
        let (v, t) = prims.fold((0, 0), |(v, t), p| {
            (v + p.vertex_count(), t + p.triangle_count())
        });
        assert_eq!((v, t), (vertices, triangles), "{file}: vertices, triangles");
        for p in rig.meshes.iter().flat_map(|m| &m.primitives) {
            let influences = p.influences.as_ref().expect("skinned");
            assert_eq!(
                influences.joints.len(),
                p.vertex_count(),
                "{file}: influences"
            );
            assert!(p.normals.is_some(), "{file}: normals");
        }
        let found: Vec<(Option<&str>, f32)> = rig
            .clips
            .iter()
            .map(|c| (c.name.as_deref(), c.duration()))
            .collect();
        let want: Vec<(Option<&str>, f32)> = clips.iter().map(|&(n, d)| (Some(n), d)).collect();
        assert_eq!(found, want, "{file}: clips");
        for (name, _) in clips.iter() {
            assert!(rig.find_clip(name).is_some(), "{file}: find_clip({name})");
        }
    }
}
