//! `rigblend gpu_info` (placeholder until its issue lands).

use std::process::ExitCode;

/// Arguments of `rigblend gpu_info`.
#[derive(clap::Args)]
pub struct GpuInfoArgs {}

/// Runs the subcommand.
pub fn run(_args: GpuInfoArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`gpu_info` is not implemented yet")
}
