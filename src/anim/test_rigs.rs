//! Small rigs built in code for the unit tests of this module.

use glam::{Mat4, Quat, Vec3};

use crate::scene::{Channel, Clip, Interpolation, Node, Property, Rig, Scene, Skin, Trs};

/// A node with the given parent and rest transform.
pub fn node(parent: Option<usize>, rest: Trs) -> Node {
    Node {
        name: None,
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

/// A channel from keyframe times and flat values.
pub fn channel(
    node: usize,
    property: Property,
    interpolation: Interpolation,
    times: &[f32],
    values: &[f32],
) -> Channel {
    let components = match property {
        Property::Rotation => 4,
        _ => 3,
    };
    Channel {
        node,
        property,
        interpolation,
        times: times.to_vec(),
        values: values.to_vec(),
        components,
    }
}

/// A clip from channels, with start and end taken from them.
pub fn clip(channels: Vec<Channel>) -> Clip {
    let start = channels
        .iter()
        .filter_map(|c| c.times.first().copied())
        .fold(f32::INFINITY, f32::min);
    let end = channels
        .iter()
        .filter_map(|c| c.times.last().copied())
        .fold(f32::NEG_INFINITY, f32::max);
    Clip {
        name: None,
        channels,
        start,
        end,
    }
}

/// A chain of `joints` nodes, each 1 m above its parent along +Y, under a non-joint root
/// translated by (0, 0, 2); one skin over the joints with inverse bind matrices of the rest
/// pose. Two clips: clip 0 bends every joint about Z (0 → 0.5 rad over 1 s), clip 1 about
/// X (0 → −0.7 rad) with a root-joint translation along X.
pub fn chain(joints: usize) -> Rig {
    let mut nodes = vec![node(
        None,
        Trs {
            translation: Vec3::new(0.0, 0.0, 2.0),
            ..Trs::IDENTITY
        },
    )];
    for j in 0..joints {
        let parent = j; // node j is the previous one (the root for j = 0)
        nodes.push(node(
            Some(parent),
            Trs {
                translation: Vec3::Y,
                ..Trs::IDENTITY
            },
        ));
        nodes[parent].children.push(j + 1);
    }
    let mut rig = Rig {
        nodes,
        scenes: vec![Scene {
            name: None,
            roots: vec![0],
        }],
        default_scene: Some(0),
        ..Rig::default()
    };
    let rest_world = {
        let mut w = vec![Mat4::IDENTITY; rig.nodes.len()];
        for (i, n) in rig.nodes.iter().enumerate() {
            w[i] = n.parent.map_or(Mat4::IDENTITY, |p| w[p]) * n.rest.to_mat4();
        }
        w
    };
    let joint_nodes: Vec<usize> = (1..=joints).collect();
    rig.skins.push(Skin {
        name: None,
        inverse_bind: joint_nodes
            .iter()
            .map(|&j| rest_world[j].inverse())
            .collect(),
        joints: joint_nodes,
        skeleton: None,
    });
    let q = |axis: Vec3, a: f32| {
        let q = Quat::from_axis_angle(axis, a);
        [q.x, q.y, q.z, q.w]
    };
    let bend = |axis: Vec3, angle: f32, j: usize| {
        let mut v = q(axis, 0.0).to_vec();
        v.extend(q(axis, angle));
        channel(
            j,
            Property::Rotation,
            Interpolation::Linear,
            &[0.0, 1.0],
            &v,
        )
    };
    let clip0: Vec<Channel> = (1..=joints).map(|j| bend(Vec3::Z, 0.5, j)).collect();
    let mut clip1: Vec<Channel> = (1..=joints).map(|j| bend(Vec3::X, -0.7, j)).collect();
    clip1.push(channel(
        1,
        Property::Translation,
        Interpolation::Linear,
        &[0.0, 0.5, 1.0],
        &[0.0, 1.0, 0.0, 0.3, 1.0, 0.0, 0.6, 1.0, 0.0],
    ));
    rig.clips.push(clip(clip0));
    rig.clips.push(clip(clip1));
    rig
}

/// [`chain`] with a two-target mesh instanced at node 1 (default weights 0.1, 0.2).
pub fn chain_with_morph(joints: usize) -> Rig {
    let mut rig = chain(joints);
    rig.meshes.push(crate::scene::Mesh {
        name: None,
        primitives: Vec::new(),
        weights: vec![0.1, 0.2],
    });
    rig.nodes[1].mesh = Some(0);
    rig
}

/// Every bit of a node's parts: translation, rotation, scale.
pub fn trs_bits(t: &Trs) -> Vec<u32> {
    trs_bits_with(t, f32::to_bits)
}

/// The bits of a node's parts with every NaN as one value, for a match in which a NaN's
/// payload does not count.
pub fn trs_bits_nan_folded(t: &Trs) -> Vec<u32> {
    trs_bits_with(t, |f| if f.is_nan() { u32::MAX } else { f.to_bits() })
}

fn trs_bits_with(t: &Trs, bits: impl Fn(f32) -> u32) -> Vec<u32> {
    let mut v: Vec<u32> = t.translation.to_array().map(&bits).to_vec();
    v.extend(t.rotation.to_array().map(&bits));
    v.extend(t.scale.to_array().map(&bits));
    v
}

/// Every bit of a palette entry: its matrix, dual quaternion and scale-shear matrix.
pub fn palette_entry_bits(e: &crate::anim::PaletteEntry) -> Vec<u32> {
    let mut v: Vec<u32> = e.matrix.to_cols_array().map(f32::to_bits).to_vec();
    v.extend(e.rigid.real.to_array().map(f32::to_bits));
    v.extend(e.rigid.dual.to_array().map(f32::to_bits));
    v.extend(e.scale_shear.to_cols_array().map(f32::to_bits));
    v
}
