//! The instance list: every mesh primitive a scene draws, in one order, with the rules that
//! decide how it is deformed and wound. The CPU poser ([`crate::skin::ScenePoser`]), the GPU
//! skinner and the draw-item builders all take their instances from [`Rig::instances`], so
//! "is this primitive skinned, which morph weights does it use, is its winding flipped,
//! which `EXT_mesh_gpu_instancing` copy is it" is decided here and nowhere else.
//!
//! # Instanced copies of skinned meshes
//!
//! `EXT_mesh_gpu_instancing` gives a node per-instance `TRANSLATION`, `ROTATION` and
//! `SCALE` and places each copy at `NodeWorldXform · InstanceXform · VertexPosition`
//! (the extension's "Transformation Order", column vectors); the non-instanced mesh is not
//! drawn. For an unskinned mesh the importer expands the copies into child nodes, which is
//! that rule as it stands. For a skinned mesh glTF ignores the node's transform (the joint
//! matrices put the vertices in world space), so rigblend reads the rule with the skinned
//! vertex expressed in the node's frame, `VertexPosition = NodeWorldXform⁻¹ · skinned`,
//! which is what the Khronos sample viewer draws (its joint matrices are relative to the
//! mesh node, and the node's world matrix and the instance matrix follow in the vertex
//! shader):
//!
//! ```text
//! copyₖ = W · Iₖ · W⁻¹ · skinned        W: the node's world matrix this frame
//!                                      Iₖ: instance k's T · R · S
//! ```
//!
//! With the node at the origin (`W = I`) a copy is `Iₖ · skinned`. A node whose world
//! matrix is not invertible (a zero scale) uses `Iₖ · skinned`. The primitive is skinned
//! once per frame and each copy is that result moved by its [`Instance::copy_matrix`]
//! (a skinned copy's winding flips when that matrix mirrors). An unskinned primitive of
//! the same mesh is moved by `W · Iₖ`.

use glam::{Mat3, Mat4};

use super::{Rig, SceneError};

/// One primitive of one mesh placed by one node of the default scene (one copy of it, when
/// the node carries [`Node::gpu_instances`](super::Node::gpu_instances)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Instance {
    /// The node instancing the mesh.
    pub node: usize,
    /// The mesh.
    pub mesh: usize,
    /// The primitive's index within the mesh.
    pub primitive: usize,
    /// The skin that deforms the primitive: the node's skin when the primitive has joint
    /// influences. `None`: the primitive moves with its node's world matrix (a skinned
    /// primitive ignores its node's transform, as glTF requires).
    pub skin: Option<usize>,
    /// `EXT_mesh_gpu_instancing` copy `k` of a node with
    /// [`gpu_instances`](super::Node::gpu_instances), and that instance's transform
    /// (`T · R · S`); `None` for a primitive drawn once. Copies of one primitive are
    /// consecutive in the instance list, in the file's instance order.
    pub copy: Option<(usize, Mat4)>,
}

impl Instance {
    /// Whether the primitive is skinned (see [`Instance::skin`]).
    #[inline]
    #[must_use]
    pub fn is_skinned(&self) -> bool {
        self.skin.is_some()
    }

    /// An instance drawn once (no `EXT_mesh_gpu_instancing` copy).
    #[must_use]
    pub fn new(node: usize, mesh: usize, primitive: usize, skin: Option<usize>) -> Self {
        Self {
            node,
            mesh,
            primitive,
            skin,
            copy: None,
        }
    }

    /// The matrix that moves an unskinned instance's vertices in a frame with these node
    /// world matrices: its node's world matrix, times the instance transform for a copy
    /// (`W · Iₖ`, the extension's rule). `None` for a skinned instance or a node missing
    /// from `world`.
    #[must_use]
    pub fn vertex_matrix(&self, world: &[Mat4]) -> Option<Mat4> {
        if self.is_skinned() {
            return None;
        }
        let w = *world.get(self.node)?;
        Some(match self.copy {
            Some((_, i)) => w * i,
            None => w,
        })
    }

    /// The matrix that moves a skinned copy's vertices after skinning (see the module
    /// docs): `W · Iₖ · W⁻¹` with `W` its node's world matrix in `world`, or `Iₖ` when `W`
    /// is not invertible or the node is missing from `world`. `None` for an instance that
    /// is not a skinned copy.
    #[must_use]
    pub fn copy_matrix(&self, world: &[Mat4]) -> Option<Mat4> {
        let (_, i) = self.copy.filter(|_| self.is_skinned())?;
        let Some(&w) = world.get(self.node) else {
            return Some(i);
        };
        let det = w.determinant();
        if det == 0.0 || !det.is_finite() {
            return Some(i);
        }
        let inverse = w.inverse();
        if !inverse.is_finite() {
            return Some(i);
        }
        Some(w * i * inverse)
    }

    /// Whether the primitive's triangles must be wound the other way in a frame with these
    /// node world matrices: the matrix that places it mirrors (negative determinant). For
    /// an unskinned instance that is [`Instance::vertex_matrix`]; a skinned one is placed
    /// by its joints and never flips, except a copy whose [`Instance::copy_matrix`]
    /// mirrors. A node missing from `world` does not flip.
    #[must_use]
    pub fn flip_winding(&self, world: &[Mat4]) -> bool {
        let placing = if self.is_skinned() {
            self.copy_matrix(world).filter(|_| world.len() > self.node)
        } else {
            self.vertex_matrix(world)
        };
        placing.is_some_and(|m| Mat3::from_mat4(m).determinant() < 0.0)
    }

    /// The morph weights the instance uses in a frame whose per-node morph weights are
    /// `frame_weights`: the frame's weights of its node when those are not empty (or the
    /// primitive has no targets), else the node's own weights, else the mesh's defaults.
    #[must_use]
    pub fn morph_weights<'a>(&self, rig: &'a Rig, frame_weights: &'a [Vec<f32>]) -> &'a [f32] {
        let target_count = rig
            .meshes
            .get(self.mesh)
            .and_then(|m| m.primitives.get(self.primitive))
            .map_or(0, |p| p.targets.len());
        self.select_morph_weights(frame_weights, target_count, self.default_morph_weights(rig))
    }

    /// The rule of [`Instance::morph_weights`] with the primitive's target count and the
    /// instance's [`default_morph_weights`](Instance::default_morph_weights) given (the GPU
    /// skinner keeps both from its upload).
    #[must_use]
    pub fn select_morph_weights<'a>(
        &self,
        frame_weights: &'a [Vec<f32>],
        target_count: usize,
        defaults: &'a [f32],
    ) -> &'a [f32] {
        let from_frame = frame_weights.get(self.node).map_or(&[][..], Vec::as_slice);
        if !from_frame.is_empty() || target_count == 0 {
            from_frame
        } else {
            defaults
        }
    }

    /// The morph weights of the instance when no frame gives any: its node's weights, else
    /// its mesh's defaults (empty when the indices do not resolve).
    #[must_use]
    pub fn default_morph_weights<'a>(&self, rig: &'a Rig) -> &'a [f32] {
        match rig.nodes.get(self.node).and_then(|n| n.weights.as_deref()) {
            Some(w) => w,
            None => rig.meshes.get(self.mesh).map_or(&[][..], |m| &m.weights),
        }
    }

    /// Checks that the instance's indices resolve in `rig` (an instance list is built for
    /// one rig; this catches a list used with another).
    ///
    /// # Errors
    /// [`SceneError::StaleInstance`] when the node, mesh or primitive is missing.
    pub fn check(&self, rig: &Rig) -> Result<(), SceneError> {
        let resolves = self.node < rig.nodes.len()
            && rig
                .meshes
                .get(self.mesh)
                .is_some_and(|m| self.primitive < m.primitives.len());
        if resolves {
            Ok(())
        } else {
            Err(SceneError::StaleInstance {
                node: self.node,
                mesh: self.mesh,
                primitive: self.primitive,
            })
        }
    }
}

impl Rig {
    /// The instance list of the default scene: one [`Instance`] per primitive of every mesh
    /// instanced by a node of the scene, in rig node order, then primitive order, then (for
    /// a node with [`gpu_instances`](super::Node::gpu_instances)) copy order. Nodes are
    /// those of [`Rig::default_scene_membership`].
    ///
    /// # Errors
    /// [`SceneError::MeshOutOfRange`] when a node of the scene refers to a missing mesh.
    pub fn instances(&self) -> Result<Vec<Instance>, SceneError> {
        let in_scene = self.default_scene_membership();
        let mut instances = Vec::new();
        for (node, n) in self.nodes.iter().enumerate() {
            if !in_scene[node] {
                continue;
            }
            let Some(mesh) = n.mesh else { continue };
            let Some(m) = self.meshes.get(mesh) else {
                return Err(SceneError::MeshOutOfRange {
                    node,
                    mesh,
                    mesh_count: self.meshes.len(),
                });
            };
            for (primitive, p) in m.primitives.iter().enumerate() {
                let skin = n.skin.filter(|_| p.influences.is_some());
                let once = Instance::new(node, mesh, primitive, skin);
                if n.gpu_instances.is_empty() {
                    instances.push(once);
                } else {
                    instances.extend(n.gpu_instances.iter().enumerate().map(|(k, &i)| Instance {
                        copy: Some((k, i)),
                        ..once
                    }));
                }
            }
        }
        Ok(instances)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Influences, Mesh, Node, Primitive, Scene};
    use glam::Vec3;

    fn node(mesh: Option<usize>, skin: Option<usize>, children: Vec<usize>) -> Node {
        Node {
            children,
            mesh,
            skin,
            ..Node::default()
        }
    }

    fn primitive(influences: bool, targets: usize) -> Primitive {
        let mut p = Primitive {
            positions: vec![Vec3::ZERO; 3],
            indices: vec![0, 1, 2],
            targets: vec![Default::default(); targets],
            ..Primitive::default()
        };
        if influences {
            let weights = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
            p.influences = Some(Influences {
                joints: vec![[0; 8]; 3],
                weights: vec![weights; 3],
                count: 4,
            });
        }
        p
    }

    #[test]
    fn instances_follow_the_scene_and_the_skinning_rule() {
        let rig = Rig {
            nodes: vec![
                node(Some(0), Some(0), vec![1]),
                node(Some(0), None, vec![]),
                node(Some(0), Some(0), vec![]), // not in the scene
            ],
            scenes: vec![Scene {
                name: None,
                roots: vec![0],
            }],
            default_scene: Some(0),
            meshes: vec![Mesh {
                primitives: vec![primitive(true, 0), primitive(false, 2)],
                weights: vec![0.25, 0.75],
                ..Mesh::default()
            }],
            ..Rig::default()
        };
        let got = rig.instances().unwrap();
        let summary: Vec<_> = got.iter().map(|i| (i.node, i.primitive, i.skin)).collect();
        // A skin applies only to primitives with influences.
        assert_eq!(
            summary,
            [(0, 0, Some(0)), (0, 1, None), (1, 0, None), (1, 1, None)]
        );
        assert_eq!(rig.scene_nodes(), [0, 1]);

        let mirror = Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0));
        let world = [mirror, mirror];
        assert!(!got[0].flip_winding(&world), "skinned instances never flip");
        assert!(got[1].flip_winding(&world));
        assert!(!got[2].flip_winding(&[Mat4::IDENTITY; 2]));

        // Morph weights: the frame's, else the mesh defaults.
        let frame = vec![vec![], vec![1.0, 0.0]];
        assert_eq!(got[1].morph_weights(&rig, &frame), [0.25, 0.75]);
        assert_eq!(got[3].morph_weights(&rig, &frame), [1.0, 0.0]);

        assert!(got[0].check(&rig).is_ok());
        assert!(got[0].check(&Rig::default()).is_err());
    }

    #[test]
    fn gpu_instances_make_one_instance_per_copy_placed_in_the_nodes_frame() {
        let copies = vec![
            Mat4::from_translation(Vec3::new(3.0, 0.0, 0.0)),
            Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0)),
        ];
        let rig = Rig {
            nodes: vec![Node {
                gpu_instances: copies.clone(),
                ..node(Some(0), Some(0), vec![])
            }],
            meshes: vec![Mesh {
                // A skinned primitive and an unskinned one in the same mesh.
                primitives: vec![primitive(true, 0), primitive(false, 0)],
                ..Mesh::default()
            }],
            ..Rig::default()
        };
        let got = rig.instances().unwrap();
        let summary: Vec<_> = got
            .iter()
            .map(|i| (i.primitive, i.skin, i.copy.map(|(k, _)| k)))
            .collect();
        // Primitive order, then copy order; the skin still only where there are influences.
        assert_eq!(
            summary,
            [
                (0, Some(0), Some(0)),
                (0, Some(0), Some(1)),
                (1, None, Some(0)),
                (1, None, Some(1))
            ]
        );
        assert_eq!(got[1].copy.map(|(_, m)| m), Some(copies[1]));

        // The node turned a quarter about Z and moved: a copy's offset turns with it, and
        // the skinned result is moved in the node's frame (W · I · W⁻¹).
        let w = Mat4::from_translation(Vec3::new(10.0, 0.0, 0.0))
            * Mat4::from_rotation_z(std::f32::consts::FRAC_PI_2);
        let m = got[0].copy_matrix(&[w]).unwrap();
        assert!(
            m.transform_point3(Vec3::ZERO)
                .abs_diff_eq(Vec3::new(0.0, 3.0, 0.0), 1e-5),
            "{m}"
        );
        assert!(m.abs_diff_eq(w * copies[0] * w.inverse(), 1e-6));
        // At the origin the copy matrix is the instance transform.
        assert_eq!(got[0].copy_matrix(&[Mat4::IDENTITY]), Some(copies[0]));
        // A node that cannot be inverted: the instance transform alone.
        assert_eq!(got[0].copy_matrix(&[Mat4::ZERO]), Some(copies[0]));
        // The unskinned primitive follows the extension's rule as written: W · I.
        assert_eq!(got[2].copy_matrix(&[w]), None);
        assert_eq!(got[2].vertex_matrix(&[w]), Some(w * copies[0]));
        assert_eq!(got[0].vertex_matrix(&[w]), None);

        // Winding: only the mirroring copy flips, skinned or not, whatever W is.
        let flips: Vec<_> = got.iter().map(|i| i.flip_winding(&[w])).collect();
        assert_eq!(flips, [false, true, false, true]);
        assert!(
            !got[1].flip_winding(&[]),
            "a node missing from the frame never flips"
        );
    }

    #[test]
    fn a_missing_mesh_is_an_error_and_no_scene_means_every_node() {
        let rig = Rig {
            nodes: vec![node(Some(3), None, vec![])],
            ..Rig::default()
        };
        assert_eq!(
            rig.instances(),
            Err(SceneError::MeshOutOfRange {
                node: 0,
                mesh: 3,
                mesh_count: 0
            })
        );
        assert_eq!(rig.scene_nodes(), [0]);
    }
}
