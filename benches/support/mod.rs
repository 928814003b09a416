//! Data shared by the benchmarks: the synthetic skinning mesh of `skin` and `gpu`.

use glam::{Mat4, Quat, Vec3};
use rigblend::anim::PaletteEntry;
use rigblend::scene::Influences;

/// Vertices of the synthetic skinning mesh.
pub const VERTICES: usize = 100_000;
/// Joints of its palette.
pub const JOINTS: usize = 64;

/// A deterministic pseudo-random stream (xorshift), so every run skins the same data.
struct Stream(u64);

impl Stream {
    fn next_f32(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// 100k vertices in a cube with normals, 4 (or 8) normalised influences each over 64 joints,
/// and a palette of rigid joints along a bent chain (the usual case for a character rig).
pub struct SyntheticSkin {
    /// Bind positions.
    pub positions: Vec<Vec3>,
    /// Bind normals.
    pub normals: Vec<Vec3>,
    /// Four (or eight) influences per vertex.
    pub influences: Influences,
    /// One rigid entry per joint.
    pub palette: Vec<PaletteEntry>,
}

/// Builds the [`SyntheticSkin`] with 4 influences per vertex.
#[allow(dead_code)] // Not every bench uses every builder.
pub fn synthetic_skin() -> SyntheticSkin {
    synthetic_skin_with(4)
}

/// Builds the [`SyntheticSkin`] with `count` (4 or 8) influences per vertex: the same stream
/// and draw order, `count` joint/weight draws per vertex (what `../shared/bench/ozz` mirrors).
#[allow(dead_code)] // Not every bench uses every builder.
pub fn synthetic_skin_with(count: usize) -> SyntheticSkin {
    assert!(count == 4 || count == 8, "4 or 8 influences");
    let mut s = Stream(0x9E37_79B9_7F4A_7C15);
    let mut positions = Vec::with_capacity(VERTICES);
    let mut normals = Vec::with_capacity(VERTICES);
    let mut influences = Influences {
        count,
        ..Default::default()
    };
    for _ in 0..VERTICES {
        let p = Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) * 2.0 - 1.0;
        positions.push(p);
        normals.push(p.normalize_or(Vec3::Y));
        let mut j = [0u16; 8];
        let mut w = [0f32; 8];
        let mut total = 0.0;
        for k in 0..count {
            j[k] = (s.next_f32() * JOINTS as f32) as u16 % JOINTS as u16;
            w[k] = 0.05 + s.next_f32();
            total += w[k];
        }
        for wk in w.iter_mut().take(count) {
            *wk /= total;
        }
        influences.joints.push(j);
        influences.weights.push(w);
    }
    let palette = (0..JOINTS)
        .map(|i| {
            let a = i as f32 * 0.1;
            PaletteEntry::from_matrix(Mat4::from_rotation_translation(
                Quat::from_euler(glam::EulerRot::ZYX, a, 0.5 * a, -0.3 * a),
                Vec3::new(a.sin(), a, a.cos()),
            ))
        })
        .collect();
    SyntheticSkin {
        positions,
        normals,
        influences,
        palette,
    }
}

/// The palette of [`synthetic_skin_with`] with a non-uniform scale per joint (1 ± 0.25 on
/// each axis, varying along the chain): what a stretched or squashed rig gives, where DQS
/// runs its two phases (scale/shear blended linearly, then the rigid part) instead of the
/// rigid fast path.
#[allow(dead_code)] // Not every bench uses every builder.
pub fn scaled_palette() -> Vec<PaletteEntry> {
    (0..JOINTS)
        .map(|i| {
            let a = i as f32 * 0.1;
            PaletteEntry::from_matrix(Mat4::from_scale_rotation_translation(
                Vec3::new(
                    1.0 + 0.25 * a.sin(),
                    1.0 - 0.25 * a.cos(),
                    1.0 + 0.2 * (2.0 * a).sin(),
                ),
                Quat::from_euler(glam::EulerRot::ZYX, a, 0.5 * a, -0.3 * a),
                Vec3::new(a.sin(), a, a.cos()),
            ))
        })
        .collect()
}
