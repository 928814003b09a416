//! The instance list: every mesh primitive a scene draws, in one order, with the rules that
//! decide how it is deformed and wound. The CPU poser ([`crate::skin::ScenePoser`]), the GPU
//! skinner and the draw-item builders all take their instances from [`Rig::instances`], so
//! "is this primitive skinned, which morph weights does it use, is its winding flipped" is
//! decided here and nowhere else.

use glam::{Mat3, Mat4};

use super::{Rig, SceneError};

/// One primitive of one mesh placed by one node of the default scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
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
}

impl Instance {
    /// Whether the primitive is skinned (see [`Instance::skin`]).
    #[inline]
    #[must_use]
    pub fn is_skinned(&self) -> bool {
        self.skin.is_some()
    }

    /// Whether the primitive's triangles must be wound the other way in a frame with these
    /// node world matrices: an unskinned instance whose node's world matrix mirrors
    /// (negative determinant). Skinned instances never flip (their node transform is
    /// ignored), nor does a node missing from `world`.
    #[must_use]
    pub fn flip_winding(&self, world: &[Mat4]) -> bool {
        !self.is_skinned()
            && world
                .get(self.node)
                .is_some_and(|w| Mat3::from_mat4(*w).determinant() < 0.0)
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
    /// instanced by a node of the scene, in rig node order, then primitive order. Nodes are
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
                instances.push(Instance {
                    node,
                    mesh,
                    primitive,
                    skin,
                });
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
