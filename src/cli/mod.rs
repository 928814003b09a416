//! Subcommands of the `rigblend` binary, one module each.

pub mod args;
pub mod bake;
pub mod convert;
pub mod gpu_info;
pub mod info;
pub mod pose;
pub mod render;
