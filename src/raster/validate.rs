//! The one validation of a frame, run by both renderers before anything else, so that the
//! CPU and the GPU give the same error for the same bad settings or items.

use glam::{Vec2, Vec4};

use super::rules::{clip_near, clip_pieces, project_vertex, setup_triangle, SampleRect};
use super::{DrawItem, FrameSettings, RenderError, View};

/// Most triangles in one frame: ids run from 0 to `MAX_TRIANGLES − 1`, below `u32::MAX`,
/// which the GPU's two-pass visibility path reserves for "no triangle".
pub const MAX_TRIANGLES: u64 = u32::MAX as u64 - 1;

/// Largest magnitude of a texture coordinate component (10³⁰): a coordinate times the
/// largest texture side (2¹⁴) stays finite, and finite coordinates of any size map to the
/// same texel on both paths (the spec's saturating texel conversion). Non-finite values are
/// rejected: WGSL lets a GPU assume there are none, so the two paths could disagree.
pub const MAX_UV_MAGNITUDE: f32 = 1e30;

/// Largest magnitude of a vertex colour component (2²⁴): a colour times the base colour
/// factor and the light stays finite. Non-finite values are rejected, as for UVs.
pub const MAX_COLOR_MAGNITUDE: f32 = 16_777_216.0;

/// Checks settings and draw items before rendering, in this order, returning the first
/// rule broken:
///
/// 1. `ssaa ∈ {1, 2, 4}`;
/// 2. a non-empty frame (`width, height > 0`);
/// 3. at most [`FrameSettings::MAX_SAMPLE_SIDE`] samples per side;
/// 4. per item, in item order: whole triangles (`indices.len() % 3 == 0`), every index
///    below the vertex count, normals, UVs and colours as long as the vertices, every UV
///    component finite and within ±[`MAX_UV_MAGNITUDE`] and every colour component
///    within ±[`MAX_COLOR_MAGNITUDE`], and a
///    texture whose bytes match its non-zero size;
/// 5. at most [`MAX_TRIANGLES`] triangles and fewer than `u32::MAX` vertices in the frame;
/// 6. raster work ([`frame_raster_work`]) within
///    [`RenderLimits::max_raster_work`](super::RenderLimits::max_raster_work).
///
/// GPU vertex buffers are further checked by the GPU renderer against the device (usage,
/// size); the CPU renderer rejects them with [`RenderError::DeviceVertices`].
///
/// # Errors
/// The first rule broken, as a [`RenderError`].
pub fn validate_frame(
    items: &[DrawItem],
    view: &View,
    settings: &FrameSettings,
) -> Result<(), RenderError> {
    validate_inputs(items, settings)?;
    let max = settings.limits.max_raster_work;
    let work = frame_raster_work(items, view, settings, max);
    if work > max {
        return Err(RenderError::RasterWork { work, max });
    }
    Ok(())
}

/// Rules 1 to 5 of [`validate_frame`]: everything but the raster-work budget, which the CPU
/// renderer counts from its own (parallel) setup instead of a second projection and setup
/// of every triangle, to the same figure.
pub(super) fn validate_inputs(
    items: &[DrawItem],
    settings: &FrameSettings,
) -> Result<(), RenderError> {
    let bad = |reason| RenderError::InvalidSettings {
        width: settings.width,
        height: settings.height,
        ssaa: settings.ssaa,
        reason,
    };
    if !matches!(settings.ssaa, 1 | 2 | 4) {
        return Err(bad("ssaa must be 1, 2 or 4"));
    }
    if settings.width == 0 || settings.height == 0 {
        return Err(bad("width and height must be positive"));
    }
    let max = FrameSettings::MAX_SAMPLE_SIDE;
    if settings.sample_width() > max || settings.sample_height() > max {
        return Err(bad("width*ssaa and height*ssaa must be at most 16384"));
    }
    let mut triangles = 0u64;
    let mut vertices = 0u64;
    for (index, item) in items.iter().enumerate() {
        let n = item.vertices.count();
        if item.indices.len() % 3 != 0 {
            return Err(RenderError::IndexCount {
                item: index,
                len: item.indices.len(),
            });
        }
        if let Some((position, &bad_index)) = item
            .indices
            .iter()
            .enumerate()
            .find(|(_, &i)| i as usize >= n)
        {
            return Err(RenderError::IndexOutOfRange {
                item: index,
                position,
                index: bad_index,
                vertex_count: n,
            });
        }
        let lengths = [
            ("normals", item.normals().map(<[_]>::len)),
            ("uvs", item.uvs.map(<[Vec2]>::len)),
            ("uvs1", item.uvs1.map(<[Vec2]>::len)),
            ("colors", item.colors.map(<[Vec4]>::len)),
            ("tangents", item.tangents.map(<[Vec4]>::len)),
        ];
        for (attribute, len) in lengths {
            if let Some(actual) = len.filter(|&l| l != n) {
                return Err(RenderError::AttributeLength {
                    item: index,
                    attribute,
                    expected: n,
                    actual,
                });
            }
        }
        let uvs = item.uvs.and_then(|u| {
            first_out_of_range(
                MAX_UV_MAGNITUDE,
                u.iter()
                    .enumerate()
                    .flat_map(|(i, v)| v.to_array().map(|c| (i, c))),
            )
        });
        let uvs1 = item.uvs1.and_then(|u| {
            first_out_of_range(
                MAX_UV_MAGNITUDE,
                u.iter()
                    .enumerate()
                    .flat_map(|(i, v)| v.to_array().map(|c| (i, c))),
            )
        });
        let colors = item.colors.and_then(|c| {
            first_out_of_range(
                MAX_COLOR_MAGNITUDE,
                c.iter()
                    .enumerate()
                    .flat_map(|(i, v)| v.to_array().map(|c| (i, c))),
            )
        });
        let checks = [
            ("uvs", uvs, MAX_UV_MAGNITUDE),
            ("uvs1", uvs1, MAX_UV_MAGNITUDE),
            ("colors", colors, MAX_COLOR_MAGNITUDE),
        ];
        for (attribute, found, max) in checks {
            if let Some((vertex, value)) = found {
                return Err(RenderError::AttributeRange {
                    item: index,
                    attribute,
                    vertex,
                    value,
                    max,
                });
            }
        }
        let images = [
            item.texture,
            item.maps.emissive,
            item.maps.metallic_roughness,
            item.maps.occlusion,
            item.maps.normal,
        ];
        for image in images.into_iter().flatten() {
            let expected = u64::from(image.width) * u64::from(image.height) * 4;
            if image.width == 0 || image.height == 0 || image.rgba8.len() as u64 != expected {
                return Err(RenderError::TextureSize {
                    item: index,
                    width: image.width,
                    height: image.height,
                    actual: image.rgba8.len(),
                });
            }
            let (mut w, mut h) = (image.width, image.height);
            for (k, mip) in image.mips.iter().enumerate() {
                let (nw, nh) = ((w / 2).max(1), (h / 2).max(1));
                let bytes = u64::from(nw) * u64::from(nh) * 4;
                if (w == 1 && h == 1)
                    || (mip.width, mip.height) != (nw, nh)
                    || mip.rgba8.len() as u64 != bytes
                {
                    return Err(RenderError::TextureMip {
                        item: index,
                        level: k + 1,
                    });
                }
                (w, h) = (nw, nh);
            }
        }
        triangles += (item.indices.len() / 3) as u64;
        vertices += n as u64;
    }
    if triangles > MAX_TRIANGLES || vertices >= u64::from(u32::MAX) {
        return Err(RenderError::TooManyTriangles {
            count: triangles,
            max: MAX_TRIANGLES,
        });
    }
    Ok(())
}

/// The samples of a clamped sample box: one triangle's (or piece's) raster work.
#[inline]
pub(super) fn box_samples(r: SampleRect) -> u64 {
    (u64::from(r.x1 - r.x0) + 1) * (u64::from(r.y1 - r.y0) + 1)
}

/// The raster work of a frame of valid `items`: the sum over the triangles that survive
/// setup (the rules' projection, near-plane clipping, snapping, culling and clamped sample
/// bounds; each surviving piece of a clipped triangle on its own) of the samples in their
/// bounding box. Counting stops as soon as the sum passes `stop_above`, so the
/// cost is one projection per vertex at most. Items on device vertices count 0 here.
///
/// The GPU renderer budgets frames with device vertices itself, with no extra round trip
/// to the host: after projecting, its `raster_work` pass (`shaders/raster/raster.wgsl`)
/// adds each triangle's clamped sample-box size, by these same rules, to a u64 counter
/// (two u32 words with carry); the raster passes do nothing when the counter exceeds
/// [`RenderLimits::max_raster_work`](super::RenderLimits::max_raster_work), and after
/// readback the renderer returns [`RenderError::RasterWork`] with the frame's whole work
/// (host and device items together; it never stops early, so for an over-budget frame it
/// can name a larger figure than this function's early stop would).
#[must_use]
pub fn frame_raster_work(
    items: &[DrawItem],
    view: &View,
    settings: &FrameSettings,
    stop_above: u64,
) -> u64 {
    let (sw, sh) = (settings.sample_width(), settings.sample_height());
    let mut work = 0u64;
    let mut projected = Vec::new();
    for item in items {
        // Empty for device vertices.
        let positions = item.positions();
        projected.clear();
        projected.extend(
            positions
                .iter()
                .map(|&p| project_vertex(&view.view_proj, p, sw, sh)),
        );
        let (flip, double_sided) = (item.flip_winding, item.material.double_sided);
        for tri in item.indices.chunks_exact(3) {
            // Indices were validated; `get` keeps this safe for any input.
            let vertex = |k: usize| projected.get(tri[k] as usize).copied();
            let (Some(a), Some(b), Some(c)) = (vertex(0), vertex(1), vertex(2)) else {
                continue;
            };
            // A triangle clipped at the near plane counts each surviving piece's box.
            let boxes = match clip_near([a.clip, b.clip, c.clip]) {
                Some(polygon) => clip_pieces(&polygon, flip, double_sided, sw, sh)
                    .iter()
                    .flatten()
                    .map(|p| box_samples(p.setup.bounds))
                    .sum(),
                None => match (a.snapped, b.snapped, c.snapped) {
                    (Some(a), Some(b), Some(c)) => {
                        setup_triangle([a, b, c], flip, double_sided, sw, sh)
                            .map_or(0, |s| box_samples(s.bounds))
                    }
                    _ => 0,
                },
            };
            work = work.saturating_add(boxes);
            if work > stop_above {
                return work;
            }
        }
    }
    work
}

/// The first `(vertex, component)` that is non-finite or beyond `max`.
fn first_out_of_range(
    max: f32,
    components: impl Iterator<Item = (usize, f32)>,
) -> Option<(usize, f32)> {
    components
        .into_iter()
        .find(|&(_, c)| !c.is_finite() || c.abs() > max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::raster::{MaterialMaps, Vertices};
    use crate::scene::Material;
    use glam::Vec3;

    /// An orthographic view of the unit square (x, y ∈ [−1, 1], z = 0.5 in front).
    const VIEW: View = View {
        view_proj: glam::Mat4::from_cols(
            Vec4::new(1.0, 0.0, 0.0, 0.0),
            Vec4::new(0.0, 1.0, 0.0, 0.0),
            Vec4::new(0.0, 0.0, -1.0, 0.0),
            Vec4::new(0.0, 0.0, 0.0, 1.0),
        ),
        light_dirs: [Vec3::Z, Vec3::Y],
    };

    fn settings(width: u32, height: u32, ssaa: u32) -> FrameSettings {
        FrameSettings {
            width,
            height,
            ssaa,
            ..FrameSettings::default()
        }
    }

    #[test]
    fn settings_rules_apply_in_their_documented_order() {
        // Both an empty frame and a bad ssaa: the ssaa rule comes first, on every backend.
        let err = validate_frame(&[], &VIEW, &settings(0, 4, 3)).unwrap_err();
        assert_eq!(
            err.to_string(),
            "invalid frame settings 0x4 ssaa 3: ssaa must be 1, 2 or 4"
        );
        let err = validate_frame(&[], &VIEW, &settings(0, 4, 2)).unwrap_err();
        assert!(err
            .to_string()
            .ends_with("width and height must be positive"));
        let err = validate_frame(&[], &VIEW, &settings(8192, 4, 4)).unwrap_err();
        assert!(err.to_string().ends_with("must be at most 16384"));
        assert!(validate_frame(&[], &VIEW, &settings(4096, 4, 4)).is_ok());
    }

    #[test]
    fn huge_uvs_and_colours_are_rejected_for_both_paths() {
        let positions = [Vec3::ZERO; 3];
        let material = Material::default();
        let uvs = [Vec2::ZERO, Vec2::new(0.5, 3e38), Vec2::ONE];
        let item = DrawItem {
            tangents: None,
            vertices: Vertices::Host {
                positions: &positions,
                normals: None,
            },
            uvs: Some(&uvs),
            uvs1: None,
            colors: None,
            indices: &[0, 1, 2],
            material: &material,
            texture: None,
            maps: MaterialMaps::default(),
            flip_winding: false,
        };
        let err = validate_frame(&[item], &VIEW, &settings(4, 4, 1)).unwrap_err();
        assert!(
            matches!(
                err,
                RenderError::AttributeRange {
                    item: 0,
                    attribute: "uvs",
                    vertex: 1,
                    ..
                }
            ),
            "{err}"
        );
        let colors = [Vec4::ONE, Vec4::ONE, Vec4::splat(f32::NAN)];
        let item = DrawItem {
            uvs: None,
            uvs1: None,
            colors: Some(&colors),
            ..item
        };
        let err = validate_frame(&[item], &VIEW, &settings(4, 4, 1)).unwrap_err();
        assert!(
            matches!(
                err,
                RenderError::AttributeRange {
                    attribute: "colors",
                    vertex: 2,
                    ..
                }
            ),
            "{err}"
        );
        let uvs = [Vec2::splat(MAX_UV_MAGNITUDE); 3];
        let item = DrawItem {
            uvs: Some(&uvs),
            uvs1: None,
            colors: None,
            ..item
        };
        assert!(
            validate_frame(&[item], &VIEW, &settings(4, 4, 1)).is_ok(),
            "the bound itself is fine"
        );
    }

    #[test]
    fn item_rules_name_the_item() {
        let positions = [Vec3::ZERO; 3];
        let material = Material::default();
        let item = DrawItem {
            tangents: None,
            vertices: Vertices::Host {
                positions: &positions,
                normals: None,
            },
            uvs: Some(&[Vec2::ZERO; 2]),
            uvs1: None,
            colors: None,
            indices: &[0, 1, 2],
            material: &material,
            texture: None,
            maps: MaterialMaps::default(),
            flip_winding: false,
        };
        let err = validate_frame(&[item, item], &VIEW, &settings(4, 4, 1)).unwrap_err();
        assert!(matches!(
            err,
            RenderError::AttributeLength {
                item: 0,
                attribute: "uvs",
                expected: 3,
                actual: 2
            }
        ));
        let indices = [0, 1, 3];
        let item = DrawItem {
            uvs: None,
            uvs1: None,
            indices: &indices,
            ..item
        };
        assert!(matches!(
            validate_frame(&[item], &VIEW, &settings(4, 4, 1)),
            Err(RenderError::IndexOutOfRange { index: 3, .. })
        ));
    }

    #[test]
    fn raster_work_is_the_clamped_bounding_boxes_and_is_budgeted() {
        // A triangle over the whole frame, twice, and one behind the camera (dropped).
        let positions = [
            Vec3::new(-1.0, -1.0, -0.5),
            Vec3::new(3.0, -1.0, -0.5),
            Vec3::new(-1.0, 3.0, -0.5),
            Vec3::new(0.0, 0.0, 2.0),
            Vec3::new(1.0, 0.0, 2.0),
            Vec3::new(0.0, 1.0, 2.0),
        ];
        let material = Material {
            double_sided: true,
            ..Material::default()
        };
        let item = DrawItem {
            tangents: None,
            vertices: Vertices::Host {
                positions: &positions,
                normals: None,
            },
            uvs: None,
            uvs1: None,
            colors: None,
            indices: &[0, 1, 2, 0, 2, 1, 3, 4, 5],
            material: &material,
            texture: None,
            maps: MaterialMaps::default(),
            flip_winding: false,
        };
        let mut frame = settings(4, 4, 2);
        assert_eq!(frame_raster_work(&[item], &VIEW, &frame, u64::MAX), 128);
        assert_eq!(
            frame_raster_work(&[item], &VIEW, &frame, 10),
            64,
            "stops early"
        );
        frame.limits.max_raster_work = 128;
        assert!(validate_frame(&[item], &VIEW, &frame).is_ok());
        frame.limits.max_raster_work = 127;
        let err = validate_frame(&[item], &VIEW, &frame).unwrap_err();
        assert!(
            matches!(
                err,
                RenderError::RasterWork {
                    work: 128,
                    max: 127
                }
            ),
            "{err:?}"
        );
        assert!(err.to_string().contains("max_raster_work = 127"), "{err}");
        // A triangle through the near plane counts the boxes of its pieces: vertex 3 is
        // behind, so the clip leaves the quad (0, 0→3 at t = 0.2, 1→3 at t = 0.2, 1), in
        // two pieces, (0, 0→3, 1→3) and (0, 1→3, 1), with the corners (-1, -1), (-0.8,
        // -0.8), (2.4, -0.8) and (3, -1): the bottom row of the 8 x 8 samples, all eight
        // columns, for each piece.
        let item = DrawItem {
            indices: &[0, 1, 3],
            ..item
        };
        let one = frame_raster_work(&[item], &VIEW, &frame, u64::MAX);
        assert_eq!(one, 16, "two pieces of one row of eight samples");
    }
}
