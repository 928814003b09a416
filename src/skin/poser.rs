//! Posing every mesh instance of a rig's default scene into reusable buffers.

use glam::{Mat3, Vec3};

use super::job::{Deform, SkinJob};
use super::{SkinError, SkinningMethod};
use crate::anim::{FramePose, Rig};

/// One posed primitive: world-space positions/normals after morph + skinning (or the node's
/// world matrix for unskinned meshes).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PosedPrimitive {
    /// The node instancing the mesh.
    pub node: usize,
    /// The mesh.
    pub mesh: usize,
    /// The primitive's index within the mesh.
    pub primitive: usize,
    /// Whether the primitive was skinned (else moved by the node's world matrix).
    pub skinned: bool,
    /// World-space positions, one per vertex.
    pub positions: Vec<Vec3>,
    /// World-space unit normals, when the primitive has normals.
    pub normals: Option<Vec<Vec3>>,
    /// Whether triangles must be wound the other way: the node's world matrix has a negative
    /// determinant (always `false` for skinned primitives, whose node transform glTF ignores).
    pub flip_winding: bool,
}

/// Poses every mesh instance of a rig's default scene, frame after frame, reusing its
/// buffers: after the first frame of a rig, [`ScenePoser::pose`] does not allocate.
#[derive(Debug, Default)]
pub struct ScenePoser {
    posed: Vec<PosedPrimitive>,
    in_scene: Vec<bool>,
    stack: Vec<usize>,
}

/// The instance layout of a rig's default scene: `(node, mesh, primitive)` in rig node
/// order, then primitive order. Uses the caller's scratch buffers.
pub(crate) fn for_each_scene_primitive(
    rig: &Rig,
    in_scene: &mut Vec<bool>,
    stack: &mut Vec<usize>,
    mut f: impl FnMut(usize, usize, usize) -> Result<(), SkinError>,
) -> Result<(), SkinError> {
    in_scene.clear();
    stack.clear();
    match rig.default_scene.and_then(|s| rig.scenes.get(s)) {
        Some(scene) => {
            in_scene.resize(rig.nodes.len(), false);
            stack.extend(scene.roots.iter().copied());
            while let Some(n) = stack.pop() {
                if n < in_scene.len() && !in_scene[n] {
                    in_scene[n] = true;
                    stack.extend(rig.nodes[n].children.iter().copied());
                }
            }
        }
        None => in_scene.resize(rig.nodes.len(), true),
    }
    for (node, n) in rig.nodes.iter().enumerate() {
        if !in_scene[node] {
            continue;
        }
        let Some(mesh) = n.mesh else { continue };
        let Some(m) = rig.meshes.get(mesh) else {
            return Err(SkinError::MeshOutOfRange {
                node,
                mesh,
                mesh_count: rig.meshes.len(),
            });
        };
        for primitive in 0..m.primitives.len() {
            f(node, mesh, primitive)?;
        }
    }
    Ok(())
}

impl ScenePoser {
    /// An empty poser; buffers grow on the first [`pose`](Self::pose).
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    /// The result of the last successful [`pose`](Self::pose) (empty before the first).
    #[must_use]
    pub fn posed(&self) -> &[PosedPrimitive] {
        &self.posed
    }

    /// Poses every mesh instance of the rig's default scene, reusing buffers.
    ///
    /// Morph weights come from `frame.morph_weights[node]`; where that is empty they fall
    /// back to the node's weights, then the mesh's defaults. A primitive is skinned when its
    /// node has a skin and the primitive has influences; otherwise it moves with its node's
    /// world matrix.
    pub fn pose(
        &mut self,
        rig: &Rig,
        frame: &FramePose,
        method: SkinningMethod,
    ) -> Result<&[PosedPrimitive], SkinError> {
        let mut count = 0;
        let posed = &mut self.posed;
        for_each_scene_primitive(
            rig,
            &mut self.in_scene,
            &mut self.stack,
            |node, mesh, pi| {
                if count == posed.len() {
                    posed.push(PosedPrimitive::default());
                }
                let out = &mut posed[count];
                count += 1;
                pose_primitive(rig, frame, method, node, mesh, pi, out).map_err(|e| {
                    SkinError::InPrimitive {
                        node,
                        mesh,
                        primitive: pi,
                        error: Box::new(e),
                    }
                })
            },
        )?;
        self.posed.truncate(count);
        Ok(&self.posed)
    }
}

/// The morph weights a mesh instance uses when the frame gives none: the node's, else the
/// mesh's defaults.
pub(crate) fn default_morph_weights(rig: &Rig, node: usize, mesh: usize) -> &[f32] {
    rig.nodes[node]
        .weights
        .as_deref()
        .unwrap_or(&rig.meshes[mesh].weights)
}

/// The morph weights of a mesh instance in a frame: `frame.morph_weights[node]` when it is
/// not empty (or the primitive has no targets), else `defaults`.
pub(crate) fn instance_morph_weights<'a>(
    frame: &'a FramePose,
    node: usize,
    target_count: usize,
    defaults: &'a [f32],
) -> &'a [f32] {
    let from_frame = frame.morph_weights.get(node).map_or(&[][..], Vec::as_slice);
    if !from_frame.is_empty() || target_count == 0 {
        from_frame
    } else {
        defaults
    }
}

fn pose_primitive(
    rig: &Rig,
    frame: &FramePose,
    method: SkinningMethod,
    node: usize,
    mesh: usize,
    primitive: usize,
    out: &mut PosedPrimitive,
) -> Result<(), SkinError> {
    let n = &rig.nodes[node];
    let m = &rig.meshes[mesh];
    let prim = &m.primitives[primitive];
    let world = *frame.world.get(node).ok_or(SkinError::NodeOutOfFrame {
        node,
        world_len: frame.world.len(),
    })?;
    let morph_weights = instance_morph_weights(
        frame,
        node,
        prim.targets.len(),
        default_morph_weights(rig, node, mesh),
    );
    let deform = match (n.skin, prim.influences.as_ref()) {
        (Some(skin), Some(influences)) => {
            let palette = frame.palettes.get(skin).ok_or(SkinError::MissingPalette {
                node,
                skin,
                palettes: frame.palettes.len(),
            })?;
            Deform::Skinned {
                influences,
                palette,
                method,
            }
        }
        _ => Deform::Matrix(world),
    };
    out.node = node;
    out.mesh = mesh;
    out.primitive = primitive;
    out.skinned = matches!(deform, Deform::Skinned { .. });
    out.flip_winding = !out.skinned && Mat3::from_mat4(world).determinant() < 0.0;
    let vertex_count = prim.positions.len();
    out.positions.resize(vertex_count, Vec3::ZERO);
    match (&prim.normals, &mut out.normals) {
        (Some(_), Some(normals)) => normals.resize(vertex_count, Vec3::ZERO),
        (Some(_), slot @ None) => *slot = Some(vec![Vec3::ZERO; vertex_count]),
        (None, slot) => *slot = None,
    }
    SkinJob {
        positions: &prim.positions,
        normals: prim.normals.as_deref(),
        targets: &prim.targets,
        morph_weights,
        deform,
        out_positions: &mut out.positions,
        out_normals: out.normals.as_deref_mut(),
    }
    .run()
}
