//! `rigblend info` (placeholder until its issue lands).

use std::process::ExitCode;

/// Arguments of `rigblend info`.
#[derive(clap::Args)]
pub struct InfoArgs {}

/// Runs the subcommand.
pub fn run(_args: InfoArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`info` is not implemented yet")
}
