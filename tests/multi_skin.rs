//! Several skins in one rig, and one mesh bound by two skins through two nodes: each
//! instance must be skinned by its own node's skin, on the CPU and on the GPU.

use glam::{Mat4, Quat, Vec3};
use rigblend::anim::{ClipWeight, Evaluator, PoseRequest};
use rigblend::gpu::{gpu_required, GpuContext};
use rigblend::scene::{
    Channel, Clip, Influences, Interpolation, Mesh, Node, Primitive, Property, Rig, Scene, Skin,
    Topology, Trs,
};
use rigblend::skin::GpuSkinner;
use rigblend::skin::{ScenePoser, SkinningMethod};

fn node(name: &str, parent: Option<usize>, rest: Trs) -> Node {
    Node {
        name: Some(name.to_owned()),
        gltf_index: 0,
        parent,
        children: Vec::new(),
        rest,
        rest_matrix: None,
        mesh: None,
        skin: None,
        camera: None,
        weights: None,
        gpu_instances: Vec::new(),
    }
}

/// Two one-joint skins (joints A and B, each with its own animated rotation) and one mesh
/// instanced twice: node "left" skinned by skin 0, node "right" by skin 1. Every vertex is
/// bound fully to joint 0 of whichever skin, with an identity inverse bind.
fn rig() -> Rig {
    let mut nodes = vec![
        node(
            "A",
            None,
            Trs {
                translation: Vec3::new(-2.0, 0.0, 0.0),
                ..Trs::IDENTITY
            },
        ),
        node(
            "B",
            None,
            Trs {
                translation: Vec3::new(2.0, 0.0, 0.0),
                ..Trs::IDENTITY
            },
        ),
        node("left", None, Trs::IDENTITY),
        node("right", None, Trs::IDENTITY),
    ];
    nodes[2].mesh = Some(0);
    nodes[2].skin = Some(0);
    nodes[3].mesh = Some(0);
    nodes[3].skin = Some(1);
    for (i, n) in nodes.iter_mut().enumerate() {
        n.gltf_index = i;
    }
    let positions = vec![Vec3::ZERO, Vec3::X, Vec3::Y];
    let mut joints = [0u16; 8];
    joints[0] = 0;
    let mut weights = [0f32; 8];
    weights[0] = 1.0;
    let primitive = Primitive {
        tangents: None,
        topology: Topology::Triangles,
        normals: Some(vec![Vec3::Z; 3]),
        uvs: None,
        uvs1: None,
        colors: None,
        influences: Some(Influences {
            joints: vec![joints; 3],
            weights: vec![weights; 3],
            count: 4,
        }),
        indices: vec![0, 1, 2],
        targets: Vec::new(),
        material: None,
        positions,
    };
    let quarter = |axis: Vec3| {
        let q = Quat::from_axis_angle(axis, std::f32::consts::FRAC_PI_2);
        [q.x, q.y, q.z, q.w]
    };
    let rotation = |node: usize, axis: Vec3| Channel {
        node,
        property: Property::Rotation,
        interpolation: Interpolation::Linear,
        times: vec![0.0, 1.0],
        values: [[0.0, 0.0, 0.0, 1.0], quarter(axis)].concat(),
        components: 4,
    };
    Rig {
        nodes,
        scenes: vec![Scene {
            name: None,
            roots: vec![0, 1, 2, 3],
        }],
        default_scene: Some(0),
        skins: vec![
            Skin {
                name: Some("skin A".into()),
                joints: vec![0],
                inverse_bind: vec![Mat4::IDENTITY],
                skeleton: None,
            },
            Skin {
                name: Some("skin B".into()),
                joints: vec![1],
                inverse_bind: vec![Mat4::IDENTITY],
                skeleton: None,
            },
        ],
        meshes: vec![Mesh {
            name: None,
            primitives: vec![primitive],
            weights: Vec::new(),
        }],
        clips: vec![Clip {
            name: Some("turn".into()),
            channels: vec![rotation(0, Vec3::Z), rotation(1, Vec3::X)],
            start: 0.0,
            end: 1.0,
        }],
        ..Rig::default()
    }
}

#[test]
fn each_instance_uses_its_own_skin() {
    let rig = rig();
    let clips = [ClipWeight {
        clip: 0,
        weight: 1.0,
    }];
    let mut evaluator = Evaluator::new(&rig);
    let frame = evaluator
        .evaluate(&rig, &PoseRequest::new(&clips, 1.0))
        .expect("valid request");
    assert_eq!(frame.palettes.len(), 2, "one palette per skin");
    let expected = [
        Mat4::from_rotation_translation(
            Quat::from_rotation_z(std::f32::consts::FRAC_PI_2),
            Vec3::new(-2.0, 0.0, 0.0),
        ),
        Mat4::from_rotation_translation(
            Quat::from_rotation_x(std::f32::consts::FRAC_PI_2),
            Vec3::new(2.0, 0.0, 0.0),
        ),
    ];
    for (skin, m) in expected.iter().enumerate() {
        assert!(
            frame.palettes[skin][0].matrix.abs_diff_eq(*m, 1e-6),
            "skin {skin}: {:?}",
            frame.palettes[skin][0].matrix
        );
    }
    for method in [SkinningMethod::Dqs, SkinningMethod::Lbs] {
        let mut poser = ScenePoser::new(&rig);
        let posed = poser.pose(&rig, frame, method).expect("skinnable");
        assert_eq!(posed.len(), 2, "the mesh is posed once per instancing node");
        for p in posed {
            let skin = rig.nodes[p.node].skin.expect("skinned node");
            for (v, &bind) in rig.meshes[0].primitives[0].positions.iter().enumerate() {
                let want = expected[skin].transform_point3(bind);
                assert!(
                    p.positions[v].abs_diff_eq(want, 1e-5),
                    "{method:?} node {} vertex {v}: {} vs {want}",
                    p.node,
                    p.positions[v]
                );
            }
        }
        assert_ne!(posed[0].positions, posed[1].positions);
    }
}

#[test]
fn gpu_skinner_uses_each_instances_skin() {
    let ctx = match GpuContext::new_blocking() {
        Ok(ctx) => ctx,
        Err(e) if !gpu_required() => {
            eprintln!("skipping: {e}");
            return;
        }
        Err(e) => panic!("RIGBLEND_REQUIRE_GPU=1 but {e}"),
    };
    let rig = rig();
    let clips = [ClipWeight {
        clip: 0,
        weight: 1.0,
    }];
    let mut evaluator = Evaluator::new(&rig);
    let frame = evaluator
        .evaluate(&rig, &PoseRequest::new(&clips, 0.5))
        .expect("valid request");
    let mut poser = ScenePoser::new(&rig);
    let posed = poser
        .pose(&rig, frame, SkinningMethod::Dqs)
        .expect("skinnable");
    let mut skinner = GpuSkinner::new(&ctx, &rig).expect("skinner");
    skinner
        .skin(&ctx, frame, SkinningMethod::Dqs)
        .expect("GPU skinning");
    let gpu = skinner.read_back(&ctx).expect("readback");
    assert_eq!(gpu.len(), posed.len());
    for (g, c) in gpu.iter().zip(posed) {
        for (gv, cv) in g.iter().zip(&c.positions) {
            let gp = Vec3::from_slice(&gv.position[..3]);
            assert!(gp.abs_diff_eq(*cv, 1e-5), "node {}: {gp} vs {cv}", c.node);
        }
    }
}
