//! Every sample model of `../shared/gltf/samples` renders on the CPU at two times (t = 0
//! and the middle of its first clip), 128×128 without supersampling: no error, a coverage
//! that fits the framing, and an image that is not blank.

mod support;

use rigblend::anim::ClipWeight;
use rigblend::skin::SkinningMethod;

const SIZE: (u32, u32) = (128, 128);

/// The camera fits the bounding sphere of the posed model over the whole clip, with a 10%
/// margin, into the view. Any model thus covers less than the sphere's disc (at most π/4 of
/// a square frame, less the margin): a frame over 90% is not framed at all. Every frame
/// covers at least 1%: the smallest is `SimpleMorph` at t = 0 (1.3%), a flat morph target
/// at its smallest extent, seen at an angle, in a framing fitted to its largest extent.
/// Over its two times each model reaches at least 2%.
const MIN_FRAME_COVERAGE: f64 = 0.01;
const MIN_MODEL_COVERAGE: f64 = 0.02;
const MAX_COVERAGE: f64 = 0.90;

#[test]
fn every_sample_renders_with_coverage_in_range() {
    let Some(dir) = support::samples_dir() else {
        return;
    };
    let background = support::default_background_rgba();
    let mut failures = Vec::new();
    let mut rendered = 0;
    for rel in support::SAMPLE_MODELS {
        let rig = support::load(&dir.join(rel));
        let clips: Vec<ClipWeight> = if rig.clips.is_empty() {
            Vec::new()
        } else {
            vec![ClipWeight {
                clip: 0,
                weight: 1.0,
            }]
        };
        let mid = support::clips_end(&rig, &clips) * 0.5;
        let mut best_coverage = 0.0f64;
        for time in [0.0, mid] {
            let out = support::render_rig(&rig, &clips, time, SkinningMethod::Dqs, SIZE, 1);
            rendered += 1;
            assert_eq!(
                out.visibility.len(),
                (SIZE.0 * SIZE.1) as usize,
                "{rel}: one visibility key per pixel at ssaa 1"
            );
            let coverage = support::coverage(&out);
            // Pixels whose colour is not the background's: shading must actually draw
            // something where the visibility buffer says triangles are.
            let drawn = out
                .rgba8
                .chunks_exact(4)
                .filter(|px| **px != background)
                .count() as f64
                / f64::from(SIZE.0 * SIZE.1);
            println!(
                "{rel:<55} t = {time:>7.4}: coverage {:>5.1}%, drawn {:>5.1}%",
                coverage * 100.0,
                drawn * 100.0
            );
            best_coverage = best_coverage.max(coverage);
            if !(MIN_FRAME_COVERAGE..MAX_COVERAGE).contains(&coverage) {
                failures.push(format!(
                    "{rel} t = {time}: coverage {coverage:.4} outside \
                     {MIN_FRAME_COVERAGE}..{MAX_COVERAGE}"
                ));
            }
            // Uncovered pixels are exactly the background, so drawn ≤ coverage; a covered
            // pixel may by chance shade to the background colour, but not most of them.
            if drawn > coverage || drawn < 0.5 * coverage {
                failures.push(format!(
                    "{rel} t = {time}: {drawn:.4} of the pixels differ from the background \
                     but {coverage:.4} are covered"
                ));
            }
        }
        if best_coverage < MIN_MODEL_COVERAGE {
            failures.push(format!(
                "{rel}: coverage at most {best_coverage:.4} over both times, under \
                 {MIN_MODEL_COVERAGE}"
            ));
        }
    }
    assert_eq!(rendered, 2 * support::SAMPLE_MODELS.len());
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Every `.gltf` and `.glb` under `dir`.
fn model_files(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            model_files(&path, out);
        } else if matches!(
            path.extension().and_then(|e| e.to_str()),
            Some("gltf" | "glb")
        ) {
            out.push(path);
        }
    }
}

/// The default raster budget leaves room: every sample and feature model, framed as
/// `rigblend render` frames it, needs under a quarter of it at 2048 × 2048, ssaa 2, at t = 0
/// and the middle of its first clip.
#[test]
fn every_sample_and_feature_model_fits_the_raster_budget_at_2048_ssaa_2() {
    use rigblend::anim::PoseRequest;
    use rigblend::pipeline::FramePipeline;
    use rigblend::raster::{self, FrameSettings, Framing, RenderLimits};

    let mut files = Vec::new();
    for dir in [support::samples_dir(), support::features_dir()]
        .into_iter()
        .flatten()
    {
        model_files(&dir, &mut files);
    }
    files.sort();
    let settings = FrameSettings {
        width: 2048,
        height: 2048,
        ssaa: 2,
        ..FrameSettings::default()
    };
    let room = RenderLimits::DEFAULT_MAX_RASTER_WORK / 4;
    let mut largest = (0u64, String::new());
    let mut skipped = 0;
    for path in &files {
        // Variants with extensions the importer refuses (quantized meshes, Draco) are
        // covered by the import tests; here only what loads is rendered.
        let Ok(rig) = rigblend::import::load(path) else {
            skipped += 1;
            continue;
        };
        let clips = support::default_clips(&rig);
        let end = support::clips_end(&rig, &clips);
        for time in [0.0, end * 0.5] {
            let camera = support::framed_camera(
                &rig,
                &clips,
                time,
                &[SkinningMethod::Dqs],
                &Framing::default(),
                (2048, 2048),
            );
            let mut pipeline = FramePipeline::cpu(&rig);
            let request = PoseRequest::new(&clips, time);
            let frame = pipeline.evaluate(&request).unwrap().clone();
            let view = camera.view(&rig, &frame, &settings).unwrap();
            let posed = pipeline.pose(&request, SkinningMethod::Dqs).unwrap();
            let items = raster::draw_items(&rig, posed);
            let work = raster::frame_raster_work(&items, &view, &settings, u64::MAX);
            assert!(
                work <= room,
                "{} at t = {time}: {work} samples of raster work, over a quarter of the default",
                path.display()
            );
            if work > largest.0 {
                largest = (work, format!("{} at t = {time}", path.display()));
            }
        }
    }
    println!(
        "{} models ({skipped} not loading); largest raster work at 2048x2048 ssaa 2: {} ({})",
        files.len(),
        largest.0,
        largest.1
    );
}
