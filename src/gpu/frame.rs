//! A whole frame on the GPU: draw items that read the [`GpuSkinner`]'s output buffers, so
//! skinning, raster and shading all run on the device with no vertex data crossing back.

use glam::Mat3;

use super::raster::{GpuDrawItem, GpuVertices};
use super::skin::GpuSkinner;
use crate::anim::{FramePose, Rig, Topology};
use crate::render::primitive_material;

/// One draw item per skinned triangle primitive, in the skinner's (and so
/// [`crate::skin::ScenePoser`]'s) order, with the attributes, material and winding rule of
/// [`crate::render::draw_items`]: a primitive is skinned when its node has a skin and the
/// primitive has joint influences; an unskinned one flips its winding when its node's world
/// matrix in `frame` mirrors.
#[must_use]
pub fn skinned_draw_items<'a>(
    rig: &'a Rig,
    skinner: &'a GpuSkinner,
    frame: &FramePose,
) -> Vec<GpuDrawItem<'a>> {
    skinner
        .outputs()
        .filter_map(|(node, mesh, primitive, buffer, vertex_count)| {
            let prim = rig.meshes.get(mesh)?.primitives.get(primitive)?;
            if prim.topology != Topology::Triangles {
                return None;
            }
            let (material, texture) = primitive_material(rig, prim)?;
            let skinned = rig.nodes.get(node)?.skin.is_some() && prim.influences.is_some();
            let flip_winding = !skinned
                && frame
                    .world
                    .get(node)
                    .is_some_and(|w| Mat3::from_mat4(*w).determinant() < 0.0);
            Some(GpuDrawItem {
                vertices: GpuVertices::Skinned {
                    buffer,
                    vertex_count,
                    has_normals: prim.normals.is_some(),
                },
                uvs: prim.uvs.as_deref(),
                colors: prim.colors.as_deref(),
                indices: &prim.indices,
                material,
                texture,
                flip_winding,
            })
        })
        .collect()
}
