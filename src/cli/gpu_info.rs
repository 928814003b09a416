//! `rigblend gpu-info`: the GPU adapters wgpu sees and the features and limits rigblend uses.

use std::process::ExitCode;

use rigblend::gpu::enumerate_adapters;

/// Arguments of `rigblend gpu-info` (none).
#[derive(clap::Args)]
pub struct GpuInfoArgs {}

fn yes_no(b: bool) -> &'static str {
    if b {
        "yes"
    } else {
        "no"
    }
}

/// Lists every Vulkan adapter; without any, says so and still succeeds (exit status 0),
/// since having no GPU is a fact to report, not an error.
pub fn run(_args: GpuInfoArgs) -> anyhow::Result<ExitCode> {
    let adapters = enumerate_adapters();
    if adapters.is_empty() {
        println!(
            "no GPU adapter found (rigblend uses Vulkan; on Debian `apt-get install \
             mesa-vulkan-drivers` provides lavapipe, a software Vulkan device)"
        );
        return Ok(ExitCode::SUCCESS);
    }
    for (i, a) in adapters.iter().enumerate() {
        if i > 0 {
            println!();
        }
        println!("adapter {i}: {}", a.name);
        println!("  backend:      {:?}", a.backend);
        println!("  device type:  {:?}", a.device_type);
        println!("  driver:       {}", a.driver);
        println!(
            "  SHADER_INT64: {} (required by the GPU path)",
            yes_no(a.shader_int64)
        );
        println!(
            "  SHADER_INT64_ATOMIC_MIN_MAX: {} (one-pass visibility buffer; else two 32-bit passes)",
            yes_no(a.int64_atomic_min_max)
        );
        println!(
            "  max storage buffer binding: {} bytes",
            a.max_storage_buffer_binding_size
        );
        println!("  max buffer size:            {} bytes", a.max_buffer_size);
        println!(
            "  max workgroups per dimension: {}",
            a.max_compute_workgroups_per_dimension
        );
        println!(
            "  usable by rigblend: {}",
            if a.shader_int64 {
                "yes"
            } else {
                "no (lacks SHADER_INT64)"
            }
        );
    }
    Ok(ExitCode::SUCCESS)
}
