//! The authoring area's error type.

/// Everything that can be wrong with what a caller hands the writer.
#[derive(Debug, thiserror::Error)]
pub enum AuthoringError {
    /// A reference to a node, mesh, material or skin that does not exist.
    #[error("{what} index {index} is out of range ({count} exist)")]
    IndexOutOfRange {
        /// What kind of object was referenced.
        what: &'static str,
        /// The index given.
        index: usize,
        /// How many objects of that kind exist.
        count: usize,
    },
    /// A parent/child link that would break the tree (self-link, second parent, cycle).
    #[error("node {child} cannot become a child of node {parent}: {reason}")]
    Hierarchy {
        /// The would-be parent.
        parent: usize,
        /// The would-be child.
        child: usize,
        /// Which rule the link breaks.
        reason: &'static str,
    },
    /// A primitive without any vertex.
    #[error("mesh {mesh:?} primitive {primitive}: no vertices")]
    EmptyPrimitive {
        /// Mesh name.
        mesh: String,
        /// Primitive index within the mesh.
        primitive: usize,
    },
    /// A vertex attribute whose length differs from `POSITION`.
    #[error(
        "mesh {mesh:?} primitive {primitive}: {attribute} has {actual} items, POSITION has {expected}"
    )]
    AttributeLength {
        /// Mesh name.
        mesh: String,
        /// Primitive index within the mesh.
        primitive: usize,
        /// The attribute's glTF semantic.
        attribute: &'static str,
        /// `POSITION` count.
        expected: usize,
        /// This attribute's count.
        actual: usize,
    },
    /// `JOINTS_0` given without `WEIGHTS_0` or the other way round.
    #[error("mesh {mesh:?} primitive {primitive}: JOINTS_0 and WEIGHTS_0 must come together")]
    UnpairedInfluences {
        /// Mesh name.
        mesh: String,
        /// Primitive index within the mesh.
        primitive: usize,
    },
    /// An index count that is not a whole number of triangles.
    #[error("mesh {mesh:?} primitive {primitive}: {count} indices is not a multiple of 3")]
    IndexCount {
        /// Mesh name.
        mesh: String,
        /// Primitive index within the mesh.
        primitive: usize,
        /// Number of indices given.
        count: usize,
    },
    /// A triangle index past the last vertex.
    #[error("mesh {mesh:?} primitive {primitive}: index {index} but only {vertex_count} vertices")]
    VertexIndex {
        /// Mesh name.
        mesh: String,
        /// Primitive index within the mesh.
        primitive: usize,
        /// The offending index value.
        index: u32,
        /// Number of vertices.
        vertex_count: usize,
    },
    /// A NaN or infinity, which JSON cannot hold and no reader accepts.
    #[error("{what}: value is not finite")]
    NonFinite {
        /// Where the value was found.
        what: String,
    },
    /// A quaternion too far from unit length to be a rotation.
    #[error("{what}: quaternion length {length} is not 1")]
    NotUnit {
        /// Where the quaternion was found.
        what: String,
        /// Its length.
        length: f32,
    },
    /// Keyframe times that are empty, negative or not strictly increasing.
    #[error("animation {animation:?} channel {channel}: key times {reason}")]
    KeyTimes {
        /// Animation name.
        animation: String,
        /// Channel index within the animation.
        channel: usize,
        /// Which rule the times break.
        reason: &'static str,
    },
    /// A channel with a different number of values than key times.
    #[error("animation {animation:?} channel {channel}: {times} key times but {values} values")]
    KeyCount {
        /// Animation name.
        animation: String,
        /// Channel index within the animation.
        channel: usize,
        /// Number of key times.
        times: usize,
        /// Number of values.
        values: usize,
    },
    /// A skin with a different number of inverse bind matrices than joints, or no joints.
    #[error("skin {skin:?}: {joints} joints but {matrices} inverse bind matrices")]
    SkinShape {
        /// Skin name.
        skin: String,
        /// Number of joints.
        joints: usize,
        /// Number of inverse bind matrices.
        matrices: usize,
    },
    /// A node whose mesh has `JOINTS_0` but the node has no skin.
    #[error("node {node}: its mesh is skinned but the node has no skin")]
    MissingSkin {
        /// The node index.
        node: usize,
    },
    /// A `JOINTS_0` value naming a joint the node's skin does not have.
    #[error("node {node}: joint index {joint} but its skin has {joints} joints")]
    JointIndex {
        /// The node index.
        node: usize,
        /// The offending joint index.
        joint: u16,
        /// Number of joints in the skin.
        joints: usize,
    },
    /// A value that does not fit the narrower component type a rig asked for.
    #[error("a {what} does not fit in {bits} bits")]
    Narrowing {
        /// What was being narrowed.
        what: &'static str,
        /// The width it had to fit.
        bits: u32,
    },
    /// `EXT_mesh_gpu_instancing` asked of a node without a mesh, or with no instance.
    #[error("node {node}: EXT_mesh_gpu_instancing {reason}")]
    Instancing {
        /// The node.
        node: usize,
        /// What is wrong.
        reason: &'static str,
    },
    /// No scene was set, so a reader would show nothing.
    #[error("no scene set")]
    NoScene,
    /// The file would exceed the 4 GiB a GLB header can describe.
    #[error("output of {bytes} bytes is too large for a GLB")]
    TooLarge {
        /// The size that did not fit.
        bytes: usize,
    },
    /// JSON serialisation failed.
    #[error("JSON serialisation failed")]
    Json(#[from] serde_json::Error),
}
