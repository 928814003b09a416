//! CPU skinning throughput: positions + normals, 4 influences, 100k vertices, 64 joints,
//! LBS and two-phase DQS, on one thread (`SkinJob::run`) and on all cores
//! (`SkinJob::run_parallel`). Criterion reports time per iteration; vertices per second is
//! 100 000 / that time, and the DQS/LBS ratio compares the two in the same run.

// criterion_group! expands to undocumented public functions.
#![allow(missing_docs)]

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::Vec3;
use rigblend::skin::{Deform, SkinJob, SkinningMethod};

mod support;

use support::VERTICES;

fn skinning(c: &mut Criterion) {
    let mesh = support::synthetic_skin();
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
