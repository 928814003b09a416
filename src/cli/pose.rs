//! `rigblend pose` (placeholder until its issue lands).

use std::process::ExitCode;

/// Arguments of `rigblend pose`.
#[derive(clap::Args)]
pub struct PoseArgs {}

/// Runs the subcommand.
pub fn run(_args: PoseArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`pose` is not implemented yet")
}
