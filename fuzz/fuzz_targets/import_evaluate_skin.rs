//! Import, then evaluate every clip (or the rest pose) at its start, middle and end and
//! skin with both methods.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rigblend::anim::{ClipWeight, PoseRequest};
use rigblend::import::{self, LoadOptions};
use rigblend::pipeline::FramePipeline;
use rigblend::skin::SkinningMethod;

fuzz_target!(|data: &[u8]| {
    let Ok((rig, _)) = import::load_slice_with_options(data, None, &LoadOptions::default()) else {
        return;
    };
    let mut pipeline = FramePipeline::cpu(&rig);
    let plays: Vec<Vec<ClipWeight>> = std::iter::once(Vec::new())
        .chain((0..rig.clips.len().min(4)).map(|clip| vec![ClipWeight { clip, weight: 1.0 }]))
        .collect();
    for clips in &plays {
        let end = clips.first().map_or(0.0, |c| rig.clips[c.clip].end);
        for time in [0.0, end * 0.5, end] {
            let request = PoseRequest::new(clips, time);
            for method in [SkinningMethod::Dqs, SkinningMethod::Lbs] {
                let _ = pipeline.pose(&request, method);
            }
        }
    }
});
