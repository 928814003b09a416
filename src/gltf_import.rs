//! glTF import: the only module that touches the `gltf` crate.
