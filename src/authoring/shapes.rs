//! Geometry and skin weights for the authored rigs.
//!
//! Every shape is built in its bind pose with triangles wound counter-clockwise seen from
//! outside (glTF front faces). Trigonometry runs in `f64` and is rounded to `f32` once, so a
//! different libm is very unlikely to change a single output bit.

use glam::{Vec2, Vec3, Vec4};
use std::f64::consts::{FRAC_PI_2, TAU};

/// Up to four `(joint, weight)` influences of one vertex.
pub type Influences = Vec<(u16, f32)>;

/// One primitive's worth of vertex data, owned, with four influences per vertex.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MeshData {
    /// Bind-pose positions.
    pub positions: Vec<Vec3>,
    /// Unit normals.
    pub normals: Vec<Vec3>,
    /// Texture coordinates, if the shape has them.
    pub uvs: Option<Vec<Vec2>>,
    /// Linear RGBA vertex colours, if the shape has them.
    pub colors: Option<Vec<Vec4>>,
    /// Joint indices, sorted by decreasing weight; unused slots are joint 0.
    pub joints: Vec<[u16; 4]>,
    /// Weights summing to 1; unused slots are 0.
    pub weights: Vec<Vec4>,
    /// Triangle list.
    pub indices: Vec<u32>,
}

impl MeshData {
    /// Appends another shape's vertices and triangles (both must agree on having UVs and
    /// colours; attributes only one side has are dropped).
    pub fn append(&mut self, other: &MeshData) {
        let base = self.positions.len() as u32;
        let was_empty = self.positions.is_empty();
        self.positions.extend(&other.positions);
        self.normals.extend(&other.normals);
        self.uvs = merge_optional(self.uvs.take(), other.uvs.as_ref(), was_empty);
        self.colors = merge_optional(self.colors.take(), other.colors.as_ref(), was_empty);
        self.joints.extend(&other.joints);
        self.weights.extend(&other.weights);
        self.indices.extend(other.indices.iter().map(|i| i + base));
    }

    /// Joint indices narrowed to bytes, or `None` if any needs more than 8 bits.
    #[must_use]
    pub fn joints_u8(&self) -> Option<Vec<[u8; 4]>> {
        self.joints
            .iter()
            .map(|j| {
                let mut out = [0u8; 4];
                for (o, &i) in out.iter_mut().zip(j) {
                    *o = u8::try_from(i).ok()?;
                }
                Some(out)
            })
            .collect()
    }

    /// Triangle indices narrowed to 16 bits, or `None` if any needs more.
    #[must_use]
    pub fn indices_u16(&self) -> Option<Vec<u16>> {
        self.indices
            .iter()
            .map(|&i| u16::try_from(i).ok())
            .collect()
    }

    #[cfg(test)]
    /// Signed volume enclosed by the triangles (positive when closed and wound outward).
    #[must_use]
    pub fn signed_volume(&self) -> f32 {
        let mut six_volume = 0.0f64;
        for t in self.indices.chunks_exact(3) {
            let [a, b, c] = [t[0], t[1], t[2]].map(|i| self.positions[i as usize].as_dvec3());
            six_volume += a.dot(b.cross(c));
        }
        (six_volume / 6.0) as f32
    }

    fn push_vertex(&mut self, position: Vec3, normal: Vec3, influences: &[(u16, f32)]) {
        let (joints, weights) = pack_influences(influences);
        self.positions.push(position);
        self.normals.push(normal);
        self.joints.push(joints);
        self.weights.push(weights);
    }
}

fn merge_optional<T: Clone>(
    mine: Option<Vec<T>>,
    theirs: Option<&Vec<T>>,
    mine_empty: bool,
) -> Option<Vec<T>> {
    match (mine, theirs) {
        (Some(mut m), Some(t)) => {
            m.extend_from_slice(t);
            Some(m)
        }
        (None, Some(t)) if mine_empty => Some(t.clone()),
        _ => None,
    }
}

/// Keeps the four largest influences, normalises them to sum 1 and sorts them by weight
/// (ties by joint) so the output is canonical; unused slots get joint 0 and weight 0, as
/// the glTF specification asks.
#[must_use]
pub fn pack_influences(influences: &[(u16, f32)]) -> ([u16; 4], Vec4) {
    let mut list: Vec<(u16, f32)> = influences
        .iter()
        .copied()
        .filter(|&(_, w)| w > 0.0)
        .collect();
    list.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    list.truncate(4);
    let sum: f32 = list.iter().map(|&(_, w)| w).sum();
    let mut joints = [0u16; 4];
    let mut weights = [0.0f32; 4];
    if sum > 0.0 {
        for (k, &(j, w)) in list.iter().enumerate() {
            joints[k] = j;
            weights[k] = w / sum;
        }
    } else {
        // A vertex nobody claims follows joint 0 rigidly rather than collapsing.
        weights[0] = 1.0;
    }
    (joints, Vec4::from_array(weights))
}

/// Cubic smoothstep of `x` clamped to `[0, 1]`.
#[must_use]
pub fn smoothstep(x: f32) -> f32 {
    let t = x.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Weights along a chain of joints, by a coordinate `s` that increases along the chain.
///
/// `joints[k]` owns the span from `boundaries[k - 1]` to `boundaries[k]`; across each
/// boundary the weight moves smoothly to the next joint over `±blend`. The weights are
/// `w_k = (Π_{i<k} f_i)(1 − f_k)` with `f_i` the smoothstep past boundary `i`, which sum to
/// exactly 1 in real arithmetic.
#[must_use]
pub fn chain_influences(s: f32, joints: &[u16], boundaries: &[f32], blend: f32) -> Influences {
    let mut out = Vec::with_capacity(joints.len());
    let mut reached = 1.0f32;
    for (k, &joint) in joints.iter().enumerate() {
        let past = boundaries
            .get(k)
            .map_or(0.0, |&b| smoothstep((s - (b - blend)) / (2.0 * blend)));
        let w = reached * (1.0 - past);
        if w > 0.0 {
            out.push((joint, w));
        }
        reached *= past;
    }
    out
}

/// A capped cylinder along +Y from `y = 0` to `y = length`, with UVs (u around, v along)
/// and, when `stripes` is set, `COLOR_0` in bands parallel to the axis so twisting shows.
///
/// The side has `rings + 1` rows of `segments + 1` vertices (the seam is duplicated for the
/// UVs); each cap is a fan around a centre vertex with its own flat normal.
#[must_use]
pub fn capped_cylinder(
    radius: f32,
    length: f32,
    segments: u32,
    rings: u32,
    stripes: bool,
    weights: impl Fn(Vec3) -> Influences,
) -> MeshData {
    let mut mesh = MeshData::default();
    let mut uvs = Vec::new();
    let mut colors = Vec::new();
    let stripe = |j: u32| -> Vec4 {
        if (j / 3) % 2 == 0 {
            Vec4::new(0.9, 0.35, 0.08, 1.0)
        } else {
            Vec4::new(0.92, 0.9, 0.85, 1.0)
        }
    };
    let around = |j: u32| -> (f32, f32) {
        let a = TAU * f64::from(j % segments) / f64::from(segments);
        (a.sin() as f32, a.cos() as f32)
    };
    for i in 0..=rings {
        let y = (f64::from(length) * f64::from(i) / f64::from(rings)) as f32;
        for j in 0..=segments {
            let (s, c) = around(j);
            let p = Vec3::new(radius * s, y, radius * c);
            mesh.push_vertex(p, Vec3::new(s, 0.0, c), &weights(p));
            uvs.push(Vec2::new(
                j as f32 / segments as f32,
                1.0 - i as f32 / rings as f32,
            ));
            colors.push(stripe(j));
        }
    }
    let row = segments + 1;
    for i in 0..rings {
        for j in 0..segments {
            let (l0, l1) = (i * row + j, i * row + j + 1);
            let (u0, u1) = (l0 + row, l1 + row);
            mesh.indices.extend([l0, l1, u1, l0, u1, u0]);
        }
    }
    for (y, normal) in [(0.0, -Vec3::Y), (length, Vec3::Y)] {
        let centre = mesh.positions.len() as u32;
        let p = Vec3::new(0.0, y, 0.0);
        mesh.push_vertex(p, normal, &weights(p));
        uvs.push(Vec2::splat(0.5));
        colors.push(stripe(3));
        for j in 0..segments {
            let (s, c) = around(j);
            let p = Vec3::new(radius * s, y, radius * c);
            mesh.push_vertex(p, normal, &weights(p));
            uvs.push(Vec2::new(0.5 + 0.5 * s, 0.5 + 0.5 * c));
            colors.push(stripe(j));
        }
        for j in 0..segments {
            let (a, b) = (centre + 1 + j, centre + 1 + (j + 1) % segments);
            if normal.y > 0.0 {
                mesh.indices.extend([centre, a, b]);
            } else {
                mesh.indices.extend([centre, b, a]);
            }
        }
    }
    mesh.uvs = Some(uvs);
    mesh.colors = stripes.then_some(colors);
    mesh
}

/// One ring of a lathe profile: height and the two radii of its elliptical section.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ring {
    /// Height of the ring.
    pub y: f32,
    /// Radius along X.
    pub rx: f32,
    /// Radius along Z.
    pub rz: f32,
}

/// A capsule-like profile from `bottom` to `top` (pole to pole) whose section goes
/// linearly from `(rx0, rz0)` at the bottom to `(rx1, rz1)` at the top, with elliptical
/// end caps of `cap_rings` rings and `body_rings` bands between them. When the caps fill the
/// whole height (radius ≥ half the length) it is an ellipsoid.
///
/// # Panics
/// Debug-asserts `cap_rings ≥ 1`, `body_rings ≥ 1` and `top > bottom`.
#[must_use]
pub fn capsule_profile(
    bottom: f32,
    top: f32,
    bottom_radii: Vec2,
    top_radii: Vec2,
    cap_rings: u32,
    body_rings: u32,
) -> Vec<Ring> {
    debug_assert!(cap_rings >= 1 && body_rings >= 1 && top > bottom);
    let h0 = f64::from(bottom_radii.min_element()).min(f64::from(top - bottom) / 2.0);
    let h1 = f64::from(top_radii.min_element()).min(f64::from(top - bottom) / 2.0);
    let (b, t) = (f64::from(bottom), f64::from(top));
    let (body_b, body_t) = (b + h0, t - h1);
    let has_body = body_t > body_b;
    let radii_at = |y: f64| -> Vec2 {
        let f = if has_body {
            ((y - body_b) / (body_t - body_b)).clamp(0.0, 1.0) as f32
        } else {
            0.0
        };
        bottom_radii.lerp(top_radii, f)
    };
    let mut rings = Vec::new();
    for k in 0..=cap_rings {
        let phi = FRAC_PI_2 * f64::from(k) / f64::from(cap_rings);
        let y = b + h0 * (1.0 - phi.cos());
        let r = radii_at(y) * phi.sin() as f32;
        rings.push(Ring {
            y: y as f32,
            rx: r.x,
            rz: r.y,
        });
    }
    let body_rings = if has_body { body_rings } else { 1 };
    for i in 1..body_rings {
        let y = body_b + (body_t - body_b) * f64::from(i) / f64::from(body_rings);
        let r = radii_at(y);
        rings.push(Ring {
            y: y as f32,
            rx: r.x,
            rz: r.y,
        });
    }
    // Without a body the two equators coincide; keep only one.
    let top_equator = if has_body { cap_rings } else { cap_rings - 1 };
    for k in (0..=top_equator).rev() {
        let phi = FRAC_PI_2 * f64::from(k) / f64::from(cap_rings);
        let y = t - h1 * (1.0 - phi.cos());
        let r = radii_at(y) * phi.sin() as f32;
        rings.push(Ring {
            y: y as f32,
            rx: r.x,
            rz: r.y,
        });
    }
    rings
}

/// A closed surface of revolution about the vertical line through `centre` (x, z), from a
/// profile listed bottom to top whose first and last rings have zero radius (the poles).
///
/// Normals are area-weighted averages of the adjacent face normals, so the surface shades
/// smoothly; there is no seam because no UVs are generated.
#[must_use]
pub fn lathe(
    centre: Vec2,
    profile: &[Ring],
    segments: u32,
    weights: impl Fn(Vec3) -> Influences,
) -> MeshData {
    let mut mesh = MeshData::default();
    let mut ring_start = Vec::with_capacity(profile.len());
    let is_pole = |r: &Ring| r.rx == 0.0 && r.rz == 0.0;
    for ring in profile {
        ring_start.push(mesh.positions.len() as u32);
        let count = if is_pole(ring) { 1 } else { segments };
        for j in 0..count {
            let a = TAU * f64::from(j) / f64::from(segments);
            let p = Vec3::new(
                centre.x + ring.rx * a.sin() as f32,
                ring.y,
                centre.y + ring.rz * a.cos() as f32,
            );
            mesh.push_vertex(p, Vec3::ZERO, &weights(p));
        }
    }
    for k in 0..profile.len().saturating_sub(1) {
        let (lo, hi) = (ring_start[k], ring_start[k + 1]);
        let (lo_pole, hi_pole) = (is_pole(&profile[k]), is_pole(&profile[k + 1]));
        for j in 0..segments {
            let next = (j + 1) % segments;
            let l = |i| if lo_pole { lo } else { lo + i };
            let u = |i| if hi_pole { hi } else { hi + i };
            if !hi_pole {
                mesh.indices.extend([l(j), u(next), u(j)]);
            }
            if !lo_pole {
                mesh.indices.extend([l(j), l(next), u(next)]);
            }
        }
    }
    smooth_normals(&mut mesh);
    mesh
}

/// An axis-aligned box with flat-shaded faces, rigidly bound to `joint`.
#[must_use]
pub fn cuboid(centre: Vec3, half: Vec3, joint: u16) -> MeshData {
    let mut mesh = MeshData::default();
    // (normal, u, v) with u × v = normal, so the quad below winds counter-clockwise.
    let faces = [
        (Vec3::X, Vec3::NEG_Z, Vec3::Y),
        (Vec3::NEG_X, Vec3::Z, Vec3::Y),
        (Vec3::Y, Vec3::X, Vec3::NEG_Z),
        (Vec3::NEG_Y, Vec3::X, Vec3::Z),
        (Vec3::Z, Vec3::X, Vec3::Y),
        (Vec3::NEG_Z, Vec3::NEG_X, Vec3::Y),
    ];
    for (n, u, v) in faces {
        let base = mesh.positions.len() as u32;
        for (su, sv) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let p = centre + (n + u * su + v * sv) * half;
            mesh.push_vertex(p, n, &[(joint, 1.0)]);
        }
        mesh.indices
            .extend([base, base + 1, base + 2, base, base + 2, base + 3]);
    }
    mesh
}

fn smooth_normals(mesh: &mut MeshData) {
    let mut sums = vec![Vec3::ZERO; mesh.positions.len()];
    for t in mesh.indices.chunks_exact(3) {
        let [a, b, c] = [t[0], t[1], t[2]].map(|i| mesh.positions[i as usize]);
        // Unnormalised: its length is twice the triangle's area, the weight we want.
        let n = (b - a).cross(c - a);
        for &i in t {
            sums[i as usize] += n;
        }
    }
    mesh.normals = sums.into_iter().map(|n| n.normalize_or(Vec3::Y)).collect();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chain_weights_sum_to_one_and_hand_over_at_boundaries() {
        let joints = [3u16, 5, 7];
        let boundaries = [1.0f32, 2.0];
        for i in 0..=300 {
            let s = i as f32 * 0.01;
            let w = chain_influences(s, &joints, &boundaries, 0.1);
            let sum: f32 = w.iter().map(|&(_, w)| w).sum();
            assert!(
                (sum - 1.0).abs() < 1e-6,
                "s = {s}: weights {w:?} sum to {sum}"
            );
        }
        assert_eq!(
            chain_influences(0.5, &joints, &boundaries, 0.1),
            vec![(3, 1.0)]
        );
        assert_eq!(
            chain_influences(1.5, &joints, &boundaries, 0.1),
            vec![(5, 1.0)]
        );
        assert_eq!(
            chain_influences(2.5, &joints, &boundaries, 0.1),
            vec![(7, 1.0)]
        );
        let mid = chain_influences(1.0, &joints, &boundaries, 0.1);
        assert_eq!(mid.len(), 2, "two joints share a boundary: {mid:?}");
        assert_eq!((mid[0].0, mid[1].0), (3, 5));
        assert!(
            (mid[0].1 - 0.5).abs() < 1e-6,
            "half-way at a boundary: {mid:?}"
        );
    }

    #[test]
    fn packed_influences_are_sorted_normalised_and_zero_padded() {
        let (j, w) = pack_influences(&[(2, 0.2), (9, 0.6), (4, 0.2), (1, 0.0)]);
        assert_eq!(j, [9, 2, 4, 0]);
        assert!(
            (w - Vec4::new(0.6, 0.2, 0.2, 0.0)).abs().max_element() < 1e-6,
            "{w}"
        );
        let (j, w) = pack_influences(&[]);
        assert_eq!(
            (j, w),
            ([0; 4], Vec4::X),
            "unclaimed vertices follow joint 0"
        );
    }

    #[test]
    fn shapes_are_closed_and_wound_outward() {
        let rigid = |_| vec![(0u16, 1.0f32)];
        let cylinder = capped_cylinder(0.5, 2.0, 24, 8, true, rigid);
        let exact = std::f32::consts::PI * 0.25 * 2.0;
        // The 24-gon has area (24/2) r² sin(2π/24), slightly under π r².
        let polygon = 12.0 * 0.25 * (std::f32::consts::TAU / 24.0).sin() * 2.0;
        let v = cylinder.signed_volume();
        assert!(
            (v - polygon).abs() < 1e-4 && v < exact,
            "cylinder volume {v}"
        );

        let cube = cuboid(Vec3::new(1.0, 2.0, 3.0), Vec3::new(0.5, 1.0, 1.5), 0);
        assert!(
            (cube.signed_volume() - 6.0).abs() < 1e-5,
            "{}",
            cube.signed_volume()
        );

        let profile = capsule_profile(0.0, 1.0, Vec2::splat(0.2), Vec2::splat(0.2), 4, 6);
        let capsule = lathe(Vec2::ZERO, &profile, 16, rigid);
        let v = capsule.signed_volume();
        // Ideal capsule: cylinder of length 0.6 plus a sphere of radius 0.2.
        let ideal = std::f32::consts::PI * 0.04 * 0.6 + 4.0 / 3.0 * std::f32::consts::PI * 0.008;
        assert!(
            v > 0.9 * ideal && v < ideal,
            "capsule volume {v}, ideal {ideal}"
        );
        for (p, n) in capsule.positions.iter().zip(&capsule.normals) {
            let outward = Vec3::new(p.x, p.y - 0.5, p.z);
            assert!(n.dot(outward) > 0.0, "normal {n} at {p} points inward");
        }
    }

    #[test]
    fn capsule_without_body_is_a_closed_ellipsoid() {
        let rigid = |_| vec![(0u16, 1.0f32)];
        // Radius 0.5 over a height of 1: the two caps meet, giving a sphere.
        let profile = capsule_profile(0.0, 1.0, Vec2::splat(0.5), Vec2::splat(0.5), 6, 4);
        let ys: Vec<f32> = profile.iter().map(|r| r.y).collect();
        assert!(
            ys.windows(2).all(|w| w[0] < w[1]),
            "rings strictly rise: {ys:?}"
        );
        let sphere = lathe(Vec2::ZERO, &profile, 24, rigid);
        let v = sphere.signed_volume();
        let ideal = 4.0 / 3.0 * std::f32::consts::PI * 0.125;
        assert!(
            v > 0.95 * ideal && v < ideal,
            "sphere volume {v}, ideal {ideal}"
        );
        assert!(sphere.positions.iter().all(|p| p.is_finite()));
    }

    #[test]
    fn append_offsets_indices_and_keeps_shared_attributes() {
        let rigid = |_| vec![(0u16, 1.0f32)];
        let a = capped_cylinder(0.5, 1.0, 6, 2, true, rigid);
        let mut both = a.clone();
        both.append(&a);
        assert_eq!(both.positions.len(), 2 * a.positions.len());
        assert_eq!(
            both.colors.as_ref().map(Vec::len),
            Some(both.positions.len())
        );
        assert!((both.signed_volume() - 2.0 * a.signed_volume()).abs() < 1e-5);
        let mut mixed = a.clone();
        mixed.append(&cuboid(Vec3::ZERO, Vec3::ONE, 0));
        assert_eq!(mixed.uvs, None, "UVs only one part has are dropped");
    }
}
