//! Golden images of rigblend's own rigs (`assets/*.glb`), rendered on the CPU at 256×256
//! with 2×2 supersampling and compared byte for byte with `tests/golden/<name>.png`.
//!
//! The CPU path is deterministic (integer raster, order-independent parallelism), so any
//! difference is a change in behaviour. On a mismatch the test writes
//! `<target>/golden/<name>-actual.png` and `<name>-diff.png` and fails naming them.
//! `RIGBLEND_UPDATE_GOLDEN=1 cargo test --test golden` rewrites the references on purpose
//! (see `tests/golden/README.md`).

mod support;

use std::path::{Path, PathBuf};

use rigblend::anim::ClipWeight;
use rigblend::output;
use rigblend::raster::RenderOutput;
use rigblend::skin::SkinningMethod;

const SIZE: (u32, u32) = (256, 256);
const SSAA: u32 = 2;
const UPDATE_VAR: &str = "RIGBLEND_UPDATE_GOLDEN";

/// One golden image: which clips of which asset at which time, skinned how.
struct Shot {
    name: &'static str,
    clips: &'static [(&'static str, f32)],
    time: f32,
    method: SkinningMethod,
}

fn golden_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden")
}

/// `<target>/golden`: `CARGO_TARGET_TMPDIR` is `<target>/tmp`.
fn output_dir() -> PathBuf {
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
    tmp.parent().unwrap_or(tmp).join("golden")
}

fn update_requested() -> bool {
    let update = std::env::var_os(UPDATE_VAR).is_some_and(|v| v == "1");
    assert!(
        !(update && std::env::var_os("CI").is_some()),
        "{UPDATE_VAR}=1 under CI would make the golden test pass without comparing"
    );
    update
}

/// Renders every shot of `asset` and compares it with its golden image (or rewrites the
/// golden images in update mode). Collects all mismatches, then fails once naming them.
fn check_asset(asset: &str, shots: &[Shot]) {
    let rig = support::load(&support::asset(asset));
    let update = update_requested();
    let mut failures = Vec::new();
    for shot in shots {
        let clips: Vec<ClipWeight> = shot
            .clips
            .iter()
            .map(|&(name, weight)| ClipWeight {
                clip: support::clip(&rig, name),
                weight,
            })
            .collect();
        let out = support::render_rig(&rig, &clips, shot.time, shot.method, SIZE, SSAA);
        assert!(
            support::coverage(&out) > 0.02,
            "{}: the model covers only {:.4} of the frame",
            shot.name,
            support::coverage(&out)
        );
        let golden = golden_dir().join(format!("{}.png", shot.name));
        if update {
            output::write_png(&golden, &out).unwrap_or_else(|e| panic!("{e}"));
            eprintln!("updated {}", golden.display());
            continue;
        }
        if let Some(failure) = compare(shot.name, &golden, &out) {
            failures.push(failure);
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} golden images of {asset} differ:\n{}",
        failures.len(),
        shots.len(),
        failures.join("\n")
    );
}

/// `None` when `out` equals the golden image exactly; otherwise writes the actual and diff
/// images and returns what differs and where they are.
fn compare(name: &str, golden: &Path, out: &RenderOutput) -> Option<String> {
    let actual = out
        .to_rgba_image()
        .expect("a frame whose buffer fits its size");
    let expected = match image::open(golden) {
        Ok(img) => img.to_rgba8(),
        Err(e) => {
            let path = write_actual(name, out);
            return Some(format!(
                "{name}: cannot read {} ({e}); actual image at {}; run with {UPDATE_VAR}=1 to \
                 create it",
                golden.display(),
                path.display()
            ));
        }
    };
    if expected == actual {
        return None;
    }
    let actual_path = write_actual(name, out);
    let detail = match output::diff_image(&expected, &actual) {
        Ok((picture, stats)) => {
            let diff_path = output_dir().join(format!("{name}-diff.png"));
            picture
                .save(&diff_path)
                .unwrap_or_else(|e| panic!("{}: {e}", diff_path.display()));
            format!(
                "{} pixels differ (identical fraction {:.6}, max channel difference {}); diff \
                 at {}",
                stats.differing_pixels,
                stats.identical_fraction,
                stats.max_channel_diff,
                diff_path.display()
            )
        }
        Err(e) => e.to_string(),
    };
    Some(format!(
        "{name}: {detail}; actual at {}",
        actual_path.display()
    ))
}

fn write_actual(name: &str, out: &RenderOutput) -> PathBuf {
    let dir = output_dir();
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
    let path = dir.join(format!("{name}-actual.png"));
    output::write_png(&path, out).unwrap_or_else(|e| panic!("{e}"));
    path
}

#[test]
fn twist_dqs_and_lbs() {
    const TWIST: &[(&str, f32)] = &[("twist", 1.0)];
    let shot = |name, time, method| Shot {
        name,
        clips: TWIST,
        time,
        method,
    };
    check_asset(
        "twist.glb",
        &[
            shot("twist_dqs_t0", 0.0, SkinningMethod::Dqs),
            shot("twist_dqs_t1", 1.0, SkinningMethod::Dqs),
            shot("twist_dqs_t2", 2.0, SkinningMethod::Dqs),
            shot("twist_lbs_t0", 0.0, SkinningMethod::Lbs),
            shot("twist_lbs_t1", 1.0, SkinningMethod::Lbs),
            shot("twist_lbs_t2", 2.0, SkinningMethod::Lbs),
        ],
    );
}

#[test]
fn character_walk_wave_and_blend() {
    check_asset(
        "character.glb",
        &[
            Shot {
                name: "character_walk_t0.25",
                clips: &[("walk", 1.0)],
                time: 0.25,
                method: SkinningMethod::Dqs,
            },
            Shot {
                name: "character_wave_t0.9",
                clips: &[("wave", 1.0)],
                time: 0.9,
                method: SkinningMethod::Dqs,
            },
            Shot {
                name: "character_walk_wave_blend_t0.9",
                clips: &[("walk", 0.5), ("wave", 0.5)],
                time: 0.9,
                method: SkinningMethod::Dqs,
            },
        ],
    );
}

#[test]
fn bend() {
    check_asset(
        "bend.glb",
        &[Shot {
            name: "bend_t1",
            clips: &[("bend", 1.0)],
            time: 1.0,
            method: SkinningMethod::Dqs,
        }],
    );
}
