//! `rigblend render` (placeholder until its issue lands).

use std::process::ExitCode;

/// Arguments of `rigblend render`.
#[derive(clap::Args)]
pub struct RenderArgs {}

/// Runs the subcommand.
pub fn run(_args: RenderArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`render` is not implemented yet")
}
