//! The node hierarchy (parent before child), node transforms and cameras.

#[allow(clippy::wildcard_imports)]
use super::*;

/// Orders nodes parent before child, keeping the file order where it already is (the
/// smallest ready index goes next). Rejects a node with two parents and node loops.
pub(super) fn node_order(
    doc: &gltf::Document,
) -> Result<(Vec<usize>, Vec<Option<usize>>), ImportError> {
    let count = doc.nodes().len();
    let mut parent: Vec<Option<usize>> = vec![None; count];
    for n in doc.nodes() {
        for c in n.children() {
            let c = c.index();
            if c == n.index() {
                return Err(ImportError::Hierarchy {
                    node: c,
                    reason: "node is its own child".into(),
                });
            }
            if let Some(p) = parent[c] {
                return Err(ImportError::Hierarchy {
                    node: c,
                    reason: format!("child of both node {p} and node {}", n.index()),
                });
            }
            parent[c] = Some(n.index());
        }
    }
    let children: Vec<Vec<usize>> = doc
        .nodes()
        .map(|n| n.children().map(|c| c.index()).collect())
        .collect();
    let mut ready: BinaryHeap<Reverse<usize>> = (0..count)
        .filter(|&i| parent[i].is_none())
        .map(Reverse)
        .collect();
    let mut order = Vec::with_capacity(count);
    while let Some(Reverse(i)) = ready.pop() {
        order.push(i);
        ready.extend(children[i].iter().map(|&c| Reverse(c)));
    }
    if order.len() < count {
        // Every node has at most one parent, so the unreached ones sit on a loop.
        let mut placed = vec![false; count];
        order.iter().for_each(|&i| placed[i] = true);
        let node = placed.iter().position(|&p| !p).unwrap_or(0);
        return Err(ImportError::Hierarchy {
            node,
            reason: "node loop: this node is its own ancestor".into(),
        });
    }
    Ok((order, parent))
}

/// A node's rest TRS, and the matrix when it is not exactly a TRS.
pub(super) fn node_transform(node: &gltf::Node) -> Result<(Trs, Option<Mat4>), ImportError> {
    let bad = |reason: String| ImportError::Node {
        node: node.index(),
        reason,
    };
    match node.transform() {
        gltf::scene::Transform::Matrix { matrix } => {
            let m = Mat4::from_cols_array_2d(&matrix);
            if !m.is_finite() {
                return Err(bad("matrix has a non-finite entry".into()));
            }
            let (scale, rotation, translation) = m.to_scale_rotation_translation();
            if !(scale.is_finite() && rotation.is_finite() && translation.is_finite()) {
                return Err(bad("matrix cannot be decomposed".into()));
            }
            let rotation = rotation.normalize();
            let trs = Trs {
                translation,
                rotation,
                scale,
            };
            let rebuilt = trs.to_mat4();
            let magnitude = m.to_cols_array().iter().fold(1.0f32, |a, x| a.max(x.abs()));
            let exact = m.row(3) == Vec4::W
                && m.to_cols_array()
                    .iter()
                    .zip(rebuilt.to_cols_array())
                    .all(|(a, b)| (a - b).abs() <= 1e-5 * magnitude);
            Ok((trs, (!exact).then_some(m)))
        }
        gltf::scene::Transform::Decomposed {
            translation,
            rotation,
            scale,
        } => {
            let t = Vec3::from_array(translation);
            let q = Quat::from_array(rotation);
            let s = Vec3::from_array(scale);
            if !(t.is_finite() && q.is_finite() && s.is_finite()) {
                return Err(bad("translation, rotation or scale is not finite".into()));
            }
            if q.length() < 1e-6 {
                return Err(bad("rotation has zero length".into()));
            }
            Ok((
                Trs {
                    translation: t,
                    rotation: q.normalize(),
                    scale: s,
                },
                None,
            ))
        }
    }
}

pub(super) fn camera(c: &gltf::Camera) -> Camera {
    match c.projection() {
        gltf::camera::Projection::Perspective(p) => Camera::Perspective {
            yfov: p.yfov(),
            aspect: p.aspect_ratio(),
            znear: p.znear(),
            zfar: p.zfar(),
        },
        gltf::camera::Projection::Orthographic(o) => Camera::Orthographic {
            xmag: o.xmag(),
            ymag: o.ymag(),
            znear: o.znear(),
            zfar: o.zfar(),
        },
    }
}
