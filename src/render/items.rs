//! Draw items from a rig and its posed primitives.

use glam::Vec4;

use crate::anim::{AlphaMode, Material, Rig, Topology};
use crate::skin::PosedPrimitive;

use super::DrawItem;

/// The glTF default material (white, single-sided, opaque), for primitives without one.
static DEFAULT_MATERIAL: Material = Material {
    name: None,
    base_color_factor: Vec4::ONE,
    base_color_texture: None,
    double_sided: false,
    alpha_mode: AlphaMode::Opaque,
};

/// One draw item per posed triangle primitive, in `posed` order: positions and normals
/// from the pose, `TEXCOORD_0` and `COLOR_0` from the rig's primitive, its material (the
/// glTF default material when it has none) and the image of the material's base colour
/// texture.
///
/// Posed entries that are not triangle lists (points, lines), or whose mesh, primitive,
/// material or image index does not resolve in `rig`, are skipped (no item, or no texture):
/// a rig from [`crate::gltf_import`] always resolves.
#[must_use]
pub fn draw_items<'a>(rig: &'a Rig, posed: &'a [PosedPrimitive]) -> Vec<DrawItem<'a>> {
    posed
        .iter()
        .filter_map(|p| {
            let primitive = rig.meshes.get(p.mesh)?.primitives.get(p.primitive)?;
            if primitive.topology != Topology::Triangles {
                return None;
            }
            let material = match primitive.material {
                Some(m) => rig.materials.get(m)?,
                None => &DEFAULT_MATERIAL,
            };
            let texture = material
                .base_color_texture
                .and_then(|t| rig.images.get(t.image));
            Some(DrawItem {
                positions: &p.positions,
                normals: p.normals.as_deref(),
                uvs: primitive.uvs.as_deref(),
                colors: primitive.colors.as_deref(),
                indices: &primitive.indices,
                material,
                texture,
                flip_winding: p.flip_winding,
            })
        })
        .collect()
}
