//! CPU skinning throughput: positions + normals, 4 influences, 100k vertices, 64 joints,
//! LBS and two-phase DQS, on one thread (`SkinJob::run`) and on all cores
//! (`SkinJob::run_parallel`). Criterion reports time per iteration; vertices per second is
//! 100 000 / that time, and the DQS/LBS ratio compares the two in the same run.

// criterion_group! expands to undocumented public functions.
#![allow(missing_docs)]

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::{Mat4, Quat, Vec3};
use rigblend::anim::{Influences, PaletteEntry};
use rigblend::skin::{Deform, SkinJob, SkinningMethod};

const VERTICES: usize = 100_000;
const JOINTS: usize = 64;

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

struct Mesh {
    positions: Vec<Vec3>,
    normals: Vec<Vec3>,
    influences: Influences,
    palette: Vec<PaletteEntry>,
}

fn mesh() -> Mesh {
    let mut s = Stream(0x9E37_79B9_7F4A_7C15);
    let mut positions = Vec::with_capacity(VERTICES);
    let mut normals = Vec::with_capacity(VERTICES);
    let mut joints = Vec::with_capacity(VERTICES);
    let mut weights = Vec::with_capacity(VERTICES);
    for _ in 0..VERTICES {
        let p = Vec3::new(s.next_f32(), s.next_f32(), s.next_f32()) * 2.0 - 1.0;
        positions.push(p);
        normals.push(p.normalize_or(Vec3::Y));
        let mut j = [0u16; 8];
        let mut w = [0f32; 8];
        let mut total = 0.0;
        for k in 0..4 {
            j[k] = (s.next_f32() * JOINTS as f32) as u16 % JOINTS as u16;
            w[k] = 0.05 + s.next_f32();
            total += w[k];
        }
        for wk in w.iter_mut().take(4) {
            *wk /= total;
        }
        joints.push(j);
        weights.push(w);
    }
    // Rigid joints along a bent chain: the usual case for a character rig.
    let palette = (0..JOINTS)
        .map(|i| {
            let a = i as f32 * 0.1;
            let m = Mat4::from_rotation_translation(
                Quat::from_euler(glam::EulerRot::ZYX, a, 0.5 * a, -0.3 * a),
                Vec3::new(a.sin(), a, a.cos()),
            );
            PaletteEntry::from_matrix(m)
        })
        .collect();
    Mesh {
        positions,
        normals,
        influences: Influences {
            joints,
            weights,
            count: 4,
        },
        palette,
    }
}

fn skinning(c: &mut Criterion) {
    let mesh = mesh();
    let mut out_positions = vec![Vec3::ZERO; VERTICES];
    let mut out_normals = vec![Vec3::ZERO; VERTICES];
    let mut group = c.benchmark_group("skin_100k_v_64_j_4_inf");
    group.throughput(Throughput::Elements(VERTICES as u64));
    for (name, method) in [("lbs", SkinningMethod::Lbs), ("dqs", SkinningMethod::Dqs)] {
        for parallel in [false, true] {
            let id = BenchmarkId::new(name, if parallel { "all_cores" } else { "one_thread" });
            group.bench_function(id, |b| {
                b.iter(|| {
                    let mut job = SkinJob {
                        positions: &mesh.positions,
                        normals: Some(&mesh.normals),
                        targets: &[],
                        morph_weights: &[],
                        deform: Deform::Skinned {
                            influences: &mesh.influences,
                            palette: &mesh.palette,
                            method,
                        },
                        out_positions: &mut out_positions,
                        out_normals: Some(&mut out_normals),
                    };
                    if parallel {
                        job.run_parallel().expect("valid job");
                    } else {
                        job.run().expect("valid job");
                    }
                    black_box(&out_positions);
                });
            });
        }
    }
    group.finish();
}

criterion_group!(benches, skinning);
criterion_main!(benches);
