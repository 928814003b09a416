//! CPU skinning: morph targets, linear blend skinning, dual-quaternion skinning.

// Placeholder written on the `render` branch so that `render::draw_items` compiles before
// the `skin` branch lands: it is exactly the shared contract's `PosedPrimitive`. When the
// branches meet, the skin branch's definition replaces this one.
use glam::Vec3;

/// One posed primitive: world-space positions/normals after morph + skinning (or the node's
/// world matrix for unskinned meshes).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PosedPrimitive {
    /// Node instancing the mesh.
    pub node: usize,
    /// Mesh index.
    pub mesh: usize,
    /// Primitive index within the mesh.
    pub primitive: usize,
    /// Whether skinning (rather than the node matrix) placed the vertices.
    pub skinned: bool,
    /// World-space positions.
    pub positions: Vec<Vec3>,
    /// World-space normals.
    pub normals: Option<Vec<Vec3>>,
    /// The node world matrix mirrors (negative determinant): front faces are clockwise.
    pub flip_winding: bool,
}
