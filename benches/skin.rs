//! CPU skinning throughput: 100k vertices, 64 joints, LBS and two-phase DQS.
//!
//! Cases (group `skin_100k_v_64_j`, ids `METHOD/CASE/THREADS`):
//! - `4_inf_pos_nrm`: 4 influences, positions + normals;
//! - `4_inf_pos`: 4 influences, positions only;
//! - `8_inf_pos_nrm`: 8 influences, positions + normals;
//! - `4_inf_pos_nrm_scaled`: as `4_inf_pos_nrm` with a non-uniformly scaled palette
//!   (`support::scaled_palette`), so DQS runs its two phases, not the rigid fast path;
//!
//! each on one thread (`SkinJob::run`) and on all cores (`SkinJob::run_parallel`), with the
//! influences given raw (`Deform::Skinned`, ids `lbs`/`dqs`: each job prepares them vertex by
//! vertex) and prepared once beforehand (`Deform::Prepared` with a `PreparedInfluences`, ids
//! `lbs_prepared`/`dqs_prepared`: what `ScenePoser` runs every frame).
//! Criterion reports time per iteration; vertices per second is 100 000 / that time, and the
//! DQS/LBS ratio compares the two in the same run. The kernel width is the widest the CPU
//! runs (printed first); `RIGBLEND_SKIN_SIMD=scalar` (or `4`) runs the same cases on the
//! scalar (or 4-lane) kernel for a same-machine baseline.

// criterion_group! expands to undocumented public functions.
#![allow(missing_docs)]

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use glam::Vec3;
use rigblend::skin::{Deform, KernelWidth, PreparedInfluences, SkinJob, SkinningMethod};

mod support;

use support::VERTICES;

fn skinning(c: &mut Criterion) {
    eprintln!("skin kernel width: {:?}", KernelWidth::current());
    let mesh4 = support::synthetic_skin_with(4);
    let mesh8 = support::synthetic_skin_with(8);
    let mut mesh4_scaled = support::synthetic_skin_with(4);
    mesh4_scaled.palette = support::scaled_palette();
    let mut out_positions = vec![Vec3::ZERO; VERTICES];
    let mut out_normals = vec![Vec3::ZERO; VERTICES];
    let mut group = c.benchmark_group("skin_100k_v_64_j");
    group.throughput(Throughput::Elements(VERTICES as u64));
    let cases = [
        ("4_inf_pos_nrm", &mesh4, true),
        ("4_inf_pos", &mesh4, false),
        ("8_inf_pos_nrm", &mesh8, true),
        ("4_inf_pos_nrm_scaled", &mesh4_scaled, true),
    ];
    for (case, mesh, with_normals) in cases {
        let prepared = PreparedInfluences::new(mesh.influences.clone()).expect("valid influences");
        for (name, method, prepared) in [
            ("lbs", SkinningMethod::Lbs, None),
            ("dqs", SkinningMethod::Dqs, None),
            ("lbs_prepared", SkinningMethod::Lbs, Some(&prepared)),
            ("dqs_prepared", SkinningMethod::Dqs, Some(&prepared)),
        ] {
            for parallel in [false, true] {
                let threads = if parallel { "all_cores" } else { "one_thread" };
                let id = BenchmarkId::new(name, format!("{case}/{threads}"));
                group.bench_function(id, |b| {
                    b.iter(|| {
                        let mut job = SkinJob {
                            out_tangents: None,
                            tangents: None,
                            positions: &mesh.positions,
                            normals: with_normals.then_some(&mesh.normals[..]),
                            targets: &[],
                            morph_weights: &[],
                            deform: match prepared {
                                None => Deform::Skinned {
                                    influences: &mesh.influences,
                                    palette: &mesh.palette,
                                    method,
                                },
                                Some(influences) => Deform::Prepared {
                                    influences,
                                    palette: &mesh.palette,
                                    method,
                                },
                            },
                            out_positions: &mut out_positions,
                            out_normals: with_normals.then_some(&mut out_normals[..]),
                        };
                        if parallel {
                            job.run_parallel().expect("valid job");
                        } else {
                            job.run().expect("valid job");
                        }
                        black_box(&out_positions);
                        black_box(&out_normals);
                    });
                });
            }
        }
    }
    group.finish();
}

criterion_group!(benches, skinning);
criterion_main!(benches);
