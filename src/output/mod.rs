//! The output stage: rendered frames to files (PNG, numbered PNG sequences, animated GIF,
//! APNG) and image differences for tests and tools.
//!
//! `encode.rs` writes, `diff.rs` compares, `error.rs` holds [`OutputError`].

mod diff;
mod encode;
mod error;

pub use diff::{diff_image, DiffStats};
pub use encode::{
    frame_path, write_animation, write_png, write_png_rgba, AnimationFormat, AnimationWriter,
};
pub use error::OutputError;
