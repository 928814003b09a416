//! Posing every mesh instance of a rig's default scene into reusable buffers.

use glam::{Vec3, Vec4};

use super::cpu::{Deform, SkinJob};
use super::{PreparedInfluences, SkinError, SkinningMethod};
use crate::anim::FramePose;
use crate::scene::{Influences, Instance, Rig, SceneError};

/// One posed primitive: world-space positions/normals after morph + skinning (or the node's
/// world matrix for unskinned meshes), and for an `EXT_mesh_gpu_instancing` copy its
/// instance transform (see [`Instance::copy`]).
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
    /// The `EXT_mesh_gpu_instancing` copy this is (index into the node's instances), or
    /// `None` for a primitive drawn once ([`Instance::copy`]).
    pub copy: Option<usize>,
    /// World-space positions, one per vertex.
    pub positions: Vec<Vec3>,
    /// World-space unit normals, when the primitive has normals.
    pub normals: Option<Vec<Vec3>>,
    /// World-space unit tangents (w the handedness), when the primitive has tangents
    /// (normal-mapped primitives only).
    pub tangents: Option<Vec<Vec4>>,
    /// Whether triangles must be wound the other way: the matrix that places the primitive
    /// mirrors ([`Instance::flip_winding`]: the node's world matrix for an unskinned one;
    /// for a skinned one only an instanced copy's transform can).
    pub flip_winding: bool,
}

/// Poses every mesh instance of a rig's default scene, frame after frame, reusing its
/// buffers: after the first frame of a rig, [`ScenePoser::pose`] does not allocate.
///
/// The instances and their order are the rig's instance list ([`Rig::instances`]), built
/// once by [`ScenePoser::new`]; the GPU skinner walks the same list.
///
/// An `EXT_mesh_gpu_instancing` copy of a skinned primitive is not skinned again: the
/// primitive is skinned once (at its copy 0) into a scratch buffer, and every copy is that
/// result moved by its [`Instance::copy_matrix`].
///
/// Each skinned primitive's influences are prepared once ([`PreparedInfluences`]), at the
/// first frame that skins it, and kept: later frames compare them with the rig's
/// influences bit for bit and prepare them again only when they differ (a caller edited
/// them), so a frame always skins the rig's current influences.
#[derive(Debug)]
pub struct ScenePoser {
    instances: Result<Vec<Instance>, SceneError>,
    posed: Vec<PosedPrimitive>,
    /// The skinned primitive that instanced copies are moved from.
    base: PosedPrimitive,
    /// Prepared influences per mesh, per primitive, built at first use.
    prepared: Vec<Vec<Option<PreparedInfluences>>>,
}

impl ScenePoser {
    /// A poser for `rig`'s default scene; buffers grow on the first [`pose`](Self::pose).
    /// A rig whose instance list does not build (a mesh index out of range) gives a poser
    /// whose every `pose` reports that error.
    #[must_use]
    pub fn new(rig: &Rig) -> Self {
        Self {
            instances: rig.instances(),
            posed: Vec::new(),
            base: PosedPrimitive::default(),
            prepared: Vec::new(),
        }
    }

    /// The instance list this poser walks.
    ///
    /// # Errors
    /// The error [`Rig::instances`] gave when the poser was built.
    pub fn instances(&self) -> Result<&[Instance], SkinError> {
        self.instances.as_deref().map_err(|e| e.clone().into())
    }

    /// The result of the last successful [`pose`](Self::pose) (empty before the first).
    #[must_use]
    pub fn posed(&self) -> &[PosedPrimitive] {
        &self.posed
    }

    /// Poses every mesh instance of the rig's default scene, reusing buffers. `rig` must be
    /// the rig the poser was built for.
    ///
    /// Morph weights come from `frame.morph_weights[node]`; where that is empty they fall
    /// back to the node's weights, then the mesh's defaults. A primitive is skinned when its
    /// node has a skin and the primitive has influences; otherwise it moves with its node's
    /// world matrix ([`Instance`] holds both rules).
    ///
    /// # Errors
    /// [`SkinError::Scene`] when the instance list does not resolve in `rig`, else the first
    /// primitive's error wrapped in [`SkinError::InPrimitive`].
    pub fn pose(
        &mut self,
        rig: &Rig,
        frame: &FramePose,
        method: SkinningMethod,
    ) -> Result<&[PosedPrimitive], SkinError> {
        let instances = self.instances.as_deref().map_err(|e| e.clone())?;
        self.posed
            .resize_with(instances.len(), PosedPrimitive::default);
        for (instance, out) in instances.iter().zip(&mut self.posed) {
            instance.check(rig)?;
            let poser = Posing {
                rig,
                frame,
                method,
                prepared: &mut self.prepared,
            };
            pose_instance(poser, instance, out, &mut self.base).map_err(|e| {
                SkinError::InPrimitive {
                    node: instance.node,
                    mesh: instance.mesh,
                    primitive: instance.primitive,
                    error: Box::new(e),
                }
            })?;
        }
        Ok(&self.posed)
    }
}

/// What posing one instance reads, and the poser's prepared influences.
struct Posing<'p> {
    rig: &'p Rig,
    frame: &'p FramePose,
    method: SkinningMethod,
    prepared: &'p mut Vec<Vec<Option<PreparedInfluences>>>,
}

/// Poses one instance into `out`: a skinned copy from `base` (skinned into it first at
/// copy 0), anything else from the rig's primitive.
fn pose_instance(
    posing: Posing<'_>,
    instance: &Instance,
    out: &mut PosedPrimitive,
    base: &mut PosedPrimitive,
) -> Result<(), SkinError> {
    let frame = posing.frame;
    let Some(copy) = instance.copy_matrix(&frame.world) else {
        return pose_primitive(posing, instance, out);
    };
    if frame.world.len() <= instance.node {
        return Err(SkinError::NodeOutOfFrame {
            node: instance.node,
            world_len: frame.world.len(),
        });
    }
    if instance.copy.is_some_and(|(k, _)| k == 0) {
        pose_primitive(posing, instance, base)?;
    }
    out.node = instance.node;
    out.mesh = instance.mesh;
    out.primitive = instance.primitive;
    out.skinned = true;
    out.copy = instance.copy.map(|(k, _)| k);
    out.flip_winding = instance.flip_winding(&frame.world);
    let vertex_count = base.positions.len();
    resize_outputs(
        vertex_count,
        base.normals.is_some(),
        base.tangents.is_some(),
        out,
    );
    SkinJob {
        positions: &base.positions,
        normals: base.normals.as_deref(),
        targets: &[],
        morph_weights: &[],
        deform: Deform::Matrix(copy),
        out_positions: &mut out.positions,
        out_normals: out.normals.as_deref_mut(),
        tangents: base.tangents.as_deref(),
        out_tangents: out.tangents.as_deref_mut(),
    }
    .run()
}

/// Sizes `out`'s buffers for `vertex_count` vertices, with normals and tangents or not.
fn resize_outputs(vertex_count: usize, normals: bool, tangents: bool, out: &mut PosedPrimitive) {
    out.positions.resize(vertex_count, Vec3::ZERO);
    match (normals, &mut out.normals) {
        (true, Some(normals)) => normals.resize(vertex_count, Vec3::ZERO),
        (true, slot @ None) => *slot = Some(vec![Vec3::ZERO; vertex_count]),
        (false, slot) => *slot = None,
    }
    match (tangents, &mut out.tangents) {
        (true, Some(tangents)) => tangents.resize(vertex_count, Vec4::ZERO),
        (true, slot @ None) => *slot = Some(vec![Vec4::ZERO; vertex_count]),
        (false, slot) => *slot = None,
    }
}

/// The prepared form of `influences` kept for `(mesh, primitive)`, prepared now when there
/// is none or it was prepared from other influences.
fn prepared_for<'p>(
    prepared: &'p mut Vec<Vec<Option<PreparedInfluences>>>,
    mesh: usize,
    primitive: usize,
    influences: &Influences,
) -> Result<&'p PreparedInfluences, SkinError> {
    if prepared.len() <= mesh {
        prepared.resize_with(mesh + 1, Vec::new);
    }
    let slots = &mut prepared[mesh];
    if slots.len() <= primitive {
        slots.resize_with(primitive + 1, || None);
    }
    let slot = &mut slots[primitive];
    if !slot.as_ref().is_some_and(|p| p.is_built_from(influences)) {
        *slot = Some(PreparedInfluences::new(influences.clone())?);
    }
    Ok(slot.as_ref().expect("just prepared"))
}

fn pose_primitive(
    posing: Posing<'_>,
    instance: &Instance,
    out: &mut PosedPrimitive,
) -> Result<(), SkinError> {
    let Posing {
        rig,
        frame,
        method,
        prepared,
    } = posing;
    let node = instance.node;
    let prim = &rig.meshes[instance.mesh].primitives[instance.primitive];
    let world = *frame.world.get(node).ok_or(SkinError::NodeOutOfFrame {
        node,
        world_len: frame.world.len(),
    })?;
    let morph_weights = instance.morph_weights(rig, &frame.morph_weights);
    let deform = match (instance.skin, prim.influences.as_ref()) {
        (Some(skin), Some(influences)) => {
            let palette = frame.palettes.get(skin).ok_or(SkinError::MissingPalette {
                node,
                skin,
                palettes: frame.palettes.len(),
            })?;
            Deform::Prepared {
                influences: prepared_for(prepared, instance.mesh, instance.primitive, influences)?,
                palette,
                method,
            }
        }
        _ => Deform::Matrix(instance.vertex_matrix(&frame.world).unwrap_or(world)),
    };
    out.node = node;
    out.mesh = instance.mesh;
    out.primitive = instance.primitive;
    out.skinned = instance.is_skinned();
    out.copy = instance.copy.map(|(k, _)| k);
    out.flip_winding = instance.flip_winding(&frame.world);
    resize_outputs(
        prim.positions.len(),
        prim.normals.is_some(),
        prim.tangents.is_some(),
        out,
    );
    SkinJob {
        positions: &prim.positions,
        normals: prim.normals.as_deref(),
        targets: &prim.targets,
        morph_weights,
        deform,
        out_positions: &mut out.positions,
        out_normals: out.normals.as_deref_mut(),
        tangents: prim.tangents.as_deref(),
        out_tangents: out.tangents.as_deref_mut(),
    }
    .run()
}
