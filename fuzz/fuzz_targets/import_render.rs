//! Import, frame the first clip and render one 16 × 16 frame on the CPU (ssaa 1).
#![no_main]

use libfuzzer_sys::fuzz_target;
use rigblend::anim::{ClipWeight, PoseRequest};
use rigblend::import::{self, LoadOptions};
use rigblend::pipeline::{CameraSource, FramePipeline};
use rigblend::raster::{FrameSettings, Framing, RenderOutput};
use rigblend::skin::SkinningMethod;

fuzz_target!(|data: &[u8]| {
    let Ok((rig, _)) = import::load_slice_with_options(data, None, &LoadOptions::default()) else {
        return;
    };
    let clips: Vec<ClipWeight> = if rig.clips.is_empty() {
        Vec::new()
    } else {
        vec![ClipWeight {
            clip: 0,
            weight: 1.0,
        }]
    };
    let end = clips.first().map_or(0.0, |c| rig.clips[c.clip].end);
    let mut pipeline = FramePipeline::cpu(&rig);
    let request = PoseRequest::new(&clips, end * 0.5);
    let Ok(bounds) = pipeline.clip_bounds(&request, &[0.0, end], &[SkinningMethod::Dqs]) else {
        return;
    };
    let Ok(camera) = CameraSource::framed(&bounds, &Framing::default(), 16, 16) else {
        return;
    };
    let settings = FrameSettings {
        width: 16,
        height: 16,
        ssaa: 1,
        ..FrameSettings::default()
    };
    let mut out = RenderOutput::default();
    let _ = pipeline.render(&request, SkinningMethod::Dqs, &camera, &settings, &mut out);
});
