//! Errors of clip sampling, blending and posing.

use crate::scene::Property;

/// What can go wrong when sampling, blending or posing a rig. Every variant names the clip,
/// channel, layer, node or skin concerned.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AnimError {
    /// A request names a clip the rig does not have.
    #[error("clip {clip} does not exist (the rig has {count} clips)")]
    ClipOutOfRange {
        /// The requested clip index.
        clip: usize,
        /// How many clips the rig has.
        count: usize,
    },
    /// The request time is NaN or infinite.
    #[error("time {time} is not finite")]
    NonFiniteTime {
        /// The offending time.
        time: f32,
    },
    /// A clip or layer weight is negative, NaN or infinite.
    #[error("weight {weight} of entry {entry} is not a finite number >= 0")]
    BadWeight {
        /// Position of the entry in the request's clip list or the job's layer list.
        entry: usize,
        /// The offending weight.
        weight: f32,
    },
    /// A channel targets a node outside the rig.
    #[error("clip {clip} channel {channel}: target node {node} does not exist ({nodes} nodes)")]
    ChannelNode {
        /// Clip index.
        clip: usize,
        /// Channel index within the clip.
        channel: usize,
        /// The target node.
        node: usize,
        /// Node count of the rig.
        nodes: usize,
    },
    /// A channel has no keyframes.
    #[error("clip {clip} channel {channel}: no keyframes")]
    NoKeyframes {
        /// Clip index.
        clip: usize,
        /// Channel index within the clip.
        channel: usize,
    },
    /// A channel's keyframe times are not finite and strictly increasing.
    #[error("clip {clip} channel {channel}: keyframe time {key} ({time}) is not finite and greater than the previous one")]
    KeyframeTimes {
        /// Clip index.
        clip: usize,
        /// Channel index within the clip.
        channel: usize,
        /// The first bad keyframe.
        key: usize,
        /// Its time.
        time: f32,
    },
    /// A channel's value count per keyframe does not fit its property.
    #[error("clip {clip} channel {channel}: {property:?} needs {expected} components, the channel has {actual}")]
    ChannelComponents {
        /// Clip index.
        clip: usize,
        /// Channel index within the clip.
        channel: usize,
        /// The animated property.
        property: Property,
        /// Components the property needs (for weights: the node's morph target count).
        expected: usize,
        /// Components the channel declares.
        actual: usize,
    },
    /// A channel's value array does not match its keyframe count.
    #[error("clip {clip} channel {channel}: expected {expected} values, found {actual}")]
    ChannelValueCount {
        /// Clip index.
        clip: usize,
        /// Channel index within the clip.
        channel: usize,
        /// `keys × components` (× 3 for cubic splines).
        expected: usize,
        /// Values present.
        actual: usize,
    },
    /// A keyframe value is NaN or infinite.
    #[error("clip {clip} channel {channel}: value {index} is not finite")]
    NonFiniteValue {
        /// Clip index.
        clip: usize,
        /// Channel index within the clip.
        channel: usize,
        /// Index into the flat value array.
        index: usize,
    },
    /// A buffer handed to a job has the wrong length.
    #[error("{what}: expected length {expected}, found {actual}")]
    BufferLength {
        /// Which buffer (for example `"blend output locals"`).
        what: &'static str,
        /// The length the rig requires.
        expected: usize,
        /// The length given.
        actual: usize,
    },
    /// A blend layer's per-node mask has the wrong length or a bad entry.
    #[error("layer {layer}: mask has length {actual} (expected {expected}) or a value that is not finite and >= 0")]
    BadMask {
        /// Layer index.
        layer: usize,
        /// Node count.
        expected: usize,
        /// Mask length.
        actual: usize,
    },
    /// An additive layer has no reference pose.
    #[error("layer {layer} is additive but has no reference pose")]
    MissingReference {
        /// Layer index.
        layer: usize,
    },
    /// A node's parent does not come before it.
    #[error("node {node}: parent {parent} does not precede it")]
    NodeOrder {
        /// The node.
        node: usize,
        /// Its parent.
        parent: usize,
    },
    /// A skin names a joint outside the rig or lacks inverse bind matrices.
    #[error("skin {skin}: joint slot {slot} (node {node}) is invalid or has no inverse bind matrix ({nodes} nodes, {inverse_bind} inverse bind matrices)")]
    SkinJoint {
        /// Skin index.
        skin: usize,
        /// Position in the skin's joint list.
        slot: usize,
        /// The joint's node index.
        node: usize,
        /// Node count of the rig.
        nodes: usize,
        /// Number of inverse bind matrices of the skin.
        inverse_bind: usize,
    },
    /// An IK solve names a joint outside the rig.
    #[error("IK joint {joint} does not exist ({nodes} nodes)")]
    IkJoint {
        /// The joint's node index.
        joint: usize,
        /// Node count of the rig.
        nodes: usize,
    },
    /// A two-bone IK chain is not a chain: `start` must be an ancestor of `mid` and `mid`
    /// of `end`.
    #[error(
        "two-bone IK: nodes {start}, {mid}, {end} are not a chain (each an ancestor of the next)"
    )]
    IkChain {
        /// The start joint.
        start: usize,
        /// The middle joint.
        mid: usize,
        /// The end effector.
        end: usize,
    },
    /// An IK setting is out of range: a non-finite target, pole or offset, a zero axis, or a
    /// weight or soften factor outside `[0, 1]`.
    #[error("{what} is out of range: {value:?}")]
    IkSetting {
        /// Which setting.
        what: &'static str,
        /// Its value (a scalar setting in the first component).
        value: [f32; 3],
    },
    /// The root-motion node is outside the rig.
    #[error("root-motion node {node} does not exist ({nodes} nodes)")]
    RootMotionNode {
        /// The node index.
        node: usize,
        /// Node count of the rig.
        nodes: usize,
    },
}
