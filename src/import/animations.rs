//! Animation clips: channels, samplers and keyframe checks.

#[allow(clippy::wildcard_imports)]
use super::*;

impl Importer<'_> {
    pub(super) fn clip(
        &mut self,
        animation: &gltf::Animation,
        rig: &Rig,
        rig_of: &[usize],
    ) -> Result<Clip, ImportError> {
        let a = animation.index();
        let mut channels = Vec::new();
        // Samplers are shared between channels; read each input once.
        let mut times_of: HashMap<usize, Vec<f32>> = HashMap::new();
        for (c, ch) in animation.channels().enumerate() {
            let err = |part: String, reason: String| ImportError::Animation {
                animation: a,
                part,
                reason,
            };
            let sampler = ch.sampler();
            // The input accessor decides the times, so it keys the cache.
            let input = sampler.input();
            let s = input.index();
            if input.view().is_none() && input.sparse().is_none() {
                self.warnings.push(ImportWarning::ChannelWithoutKeyframes {
                    animation: a,
                    channel: c,
                });
                continue;
            }
            let target = ch.target();
            let file_node = target.node().index();
            let node = rig_of[file_node];
            let interpolation = match sampler.interpolation() {
                gltf::animation::Interpolation::Step => Interpolation::Step,
                gltf::animation::Interpolation::Linear => Interpolation::Linear,
                gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
            };
            let times = match times_of.entry(s) {
                std::collections::hash_map::Entry::Occupied(e) => e.get().clone(),
                std::collections::hash_map::Entry::Vacant(e) => {
                    let (times, _) = self.read_f32(
                        &input,
                        "animation input",
                        &[Dimensions::Scalar],
                        Allowed::Float,
                    )?;
                    check_times(&times)
                        .map_err(|r| err(format!("channels/{c}/sampler"), format!("input: {r}")))?;
                    e.insert(times).clone()
                }
            };
            let (property, components, dims, allowed) = match target.property() {
                gltf::animation::Property::Translation => {
                    (Property::Translation, 3, Dimensions::Vec3, Allowed::Float)
                }
                gltf::animation::Property::Rotation => (
                    Property::Rotation,
                    4,
                    Dimensions::Vec4,
                    Allowed::FloatOrNorm,
                ),
                gltf::animation::Property::Scale => {
                    (Property::Scale, 3, Dimensions::Vec3, Allowed::Float)
                }
                gltf::animation::Property::MorphTargetWeights => {
                    let targets = rig.nodes[node]
                        .mesh
                        .map_or(0, |m| rig.meshes[m].weights.len());
                    if targets == 0 {
                        return Err(err(
                            format!("channels/{c}"),
                            format!(
                                "animates weights of node {file_node}, which has no morph targets"
                            ),
                        ));
                    }
                    (
                        Property::Weights,
                        targets,
                        Dimensions::Scalar,
                        Allowed::FloatOrNorm,
                    )
                }
            };
            let (values, _) =
                self.read_f32(&sampler.output(), "animation output", &[dims], allowed)?;
            let per_key = if interpolation == Interpolation::CubicSpline {
                3 * components
            } else {
                components
            };
            if values.len() != times.len() * per_key {
                return Err(err(
                    format!("channels/{c}/sampler"),
                    format!(
                        "output has {} numbers, expected {} keyframes × {per_key}",
                        values.len(),
                        times.len()
                    ),
                ));
            }
            if property == Property::Rotation && interpolation != Interpolation::CubicSpline {
                // Kept as stored (samplers renormalise after interpolating), but a
                // zero-length keyframe has no direction to renormalise to.
                if let Some(k) = values
                    .chunks_exact(4)
                    .position(|q| q.iter().map(|x| x * x).sum::<f32>() < 1e-12)
                {
                    return Err(err(
                        format!("channels/{c}/sampler"),
                        format!("rotation keyframe {k} has zero length"),
                    ));
                }
            }
            channels.push(Channel {
                node,
                property,
                interpolation,
                times,
                values,
                components,
            });
        }
        let start = channels
            .iter()
            .filter_map(|c| c.times.first().copied())
            .reduce(f32::min)
            .unwrap_or(0.0);
        let end = channels
            .iter()
            .filter_map(|c| c.times.last().copied())
            .reduce(f32::max)
            .unwrap_or(0.0);
        Ok(Clip {
            name: animation.name().map(str::to_string),
            channels,
            start,
            end,
        })
    }
}

/// Keyframe times: at least one, non-negative, strictly increasing (finiteness is checked
/// when reading).
pub(super) fn check_times(times: &[f32]) -> Result<(), String> {
    if times.is_empty() {
        return Err("no keyframes".into());
    }
    if times[0] < 0.0 {
        return Err(format!("keyframe time 0 is negative ({})", times[0]));
    }
    for (i, w) in times.windows(2).enumerate() {
        if w[1] <= w[0] {
            return Err(format!(
                "keyframe times not strictly increasing at {}: {} after {}",
                i + 1,
                w[1],
                w[0]
            ));
        }
    }
    Ok(())
}
