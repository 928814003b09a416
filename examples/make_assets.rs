//! Writes rigblend's own rigs to `assets/` (run from anywhere:
//! `cargo run --example make_assets`). The bytes come from `rigblend::authoring::rigs`, so
//! `tests/assets_regen.rs` can check that the committed files are exactly what this makes.

use anyhow::Context;
use std::path::Path;

fn main() -> anyhow::Result<()> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    for (file, build) in rigblend::authoring::rigs::ALL {
        let bytes = build().with_context(|| format!("building {file}"))?;
        let path = dir.join(file);
        std::fs::write(&path, &bytes).with_context(|| format!("writing {}", path.display()))?;
        println!("{} ({} bytes)", path.display(), bytes.len());
    }
    Ok(())
}
