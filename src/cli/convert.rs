//! `rigblend convert` (placeholder until its issue lands).

use std::process::ExitCode;

/// Arguments of `rigblend convert`.
#[derive(clap::Args)]
pub struct ConvertArgs {}

/// Runs the subcommand.
pub fn run(_args: ConvertArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`convert` is not implemented yet")
}
