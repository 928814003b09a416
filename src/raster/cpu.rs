//! The CPU render path: validation, projection, setup, binning, raster, shade, resolve.

use glam::{Vec2, Vec3, Vec4};
use rayon::prelude::*;

use super::rules::{
    self, edge_weights, sample_center, ClipPiece, ProjectedVertex, SnappedVertex, TriangleSetup,
    EMPTY_KEY,
};
use super::shade::{self, Composite, Sampler, MAX_LAYERS};
use crate::scene::{AlphaMode, UvTransform};

use super::validate::{box_samples, validate_inputs};
use super::{srgb, DrawItem, FrameSettings, RenderError, RenderOutput, Shading, View};

/// Sample rows per raster band: the unit of parallel work of the visibility pass.
const BAND_ROWS: u32 = 16;

/// A triangle that survived setup, with what shading needs to find its vertices.
#[derive(Clone, Debug)]
struct TriangleRecord {
    /// The triangle's setup, or for a clipped triangle its first surviving piece's.
    setup: TriangleSetup,
    /// Draw item index.
    item: u32,
    /// Vertex indices within the draw item, original order.
    verts: [u32; 3],
    /// The pieces of a triangle clipped at the near plane (spec: near-plane clipping);
    /// `None` for an unclipped one. Boxed: few triangles of a frame are clipped.
    pieces: Option<Box<[Option<ClipPiece>; 2]>>,
}

impl TriangleRecord {
    /// The setups to rasterise: the triangle's, or its surviving pieces' in piece order.
    fn setups(&self) -> impl Iterator<Item = &TriangleSetup> {
        let pieces = self
            .pieces
            .as_deref()
            .map(|p| p.iter().flatten().map(|p| &p.setup));
        let whole = pieces.is_none().then_some(&self.setup);
        whole.into_iter().chain(pieces.into_iter().flatten())
    }

    /// Rows `(first, last)` of the samples any of its setups may cover.
    fn rows(&self) -> (u32, u32) {
        self.setups().fold((u32::MAX, 0), |(first, last), s| {
            (first.min(s.bounds.y0), last.max(s.bounds.y1))
        })
    }
}

/// A reusable CPU renderer: keeps its per-frame buffers (projected vertices, triangle
/// setups, raster bins, sRGB tables) between frames so that rendering a sequence does not
/// reallocate them.
#[derive(Debug)]
pub struct CpuRenderer {
    projected: Vec<ProjectedVertex>,
    vertex_offsets: Vec<usize>,
    triangle_offsets: Vec<usize>,
    triangles: Vec<Option<TriangleRecord>>,
    bins: Vec<Vec<u32>>,
    frame: FrameShade,
    encode: &'static [u8],
    /// Depth peeling (frames with `MASK` or `BLEND` materials): the keys of the layer
    /// being peeled, each sample's lower key bound for it, and its compositing so far.
    layer_keys: Vec<u64>,
    lower: Vec<u64>,
    composite: Vec<Composite>,
}

/// What shading needs of a frame besides its items: the model, the viewer direction and
/// the texel decode tables.
#[derive(Clone, Debug)]
pub struct FrameShade {
    /// The shading model.
    pub shading: Shading,
    /// [`View::viewer_direction`].
    pub viewer: Vec3,
    /// sRGB texel bytes to linear ([`srgb::decode_table`]): base colour, emissive.
    pub srgb: [f32; 256],
    /// Linear texel bytes, `b / 255`: metallic-roughness, occlusion.
    pub linear: [f32; 256],
}

impl FrameShade {
    /// Lambert, no viewer, the two tables.
    #[must_use]
    pub fn new() -> Self {
        let mut linear = [0.0f32; 256];
        for (b, v) in linear.iter_mut().enumerate() {
            *v = f32::from(b as u8) / 255.0;
        }
        Self {
            shading: Shading::default(),
            viewer: Vec3::ZERO,
            srgb: *srgb::decode_lut(),
            linear,
        }
    }
}

impl Default for FrameShade {
    fn default() -> Self {
        Self::new()
    }
}

impl Default for CpuRenderer {
    fn default() -> Self {
        Self::new()
    }
}

impl CpuRenderer {
    /// A renderer with empty buffers and the sRGB tables computed.
    #[must_use]
    pub fn new() -> Self {
        Self {
            projected: Vec::new(),
            vertex_offsets: Vec::new(),
            triangle_offsets: Vec::new(),
            triangles: Vec::new(),
            bins: Vec::new(),
            frame: FrameShade::new(),
            encode: srgb::encode_lut(),
            layer_keys: Vec::new(),
            lower: Vec::new(),
            composite: Vec::new(),
        }
    }

    /// Renders one frame into `out`, reusing its buffers.
    ///
    /// # Errors
    /// [`RenderError`] for unusable settings or inconsistent draw items (see
    /// [`super::validate_frame`]); `out` is then left unspecified.
    pub fn render(
        &mut self,
        items: &[DrawItem],
        view: &View,
        settings: &FrameSettings,
        out: &mut RenderOutput,
    ) -> Result<(), RenderError> {
        // `validate_frame`'s rules, in its order: the raster-work budget last, counted from
        // this renderer's own setups (the same figure as `frame_raster_work`, without a
        // second, serial projection and setup of every triangle).
        validate_inputs(items, settings)?;
        #[cfg(feature = "gpu")]
        if let Some(item) = items
            .iter()
            .position(|i| matches!(i.vertices, super::Vertices::Device { .. }))
        {
            // Not drawn here; an over-budget frame still reports its budget first.
            super::validate_frame(items, view, settings)?;
            return Err(RenderError::DeviceVertices { item });
        }
        let sw = settings.sample_width();
        let sh = settings.sample_height();
        self.project(items, view, sw, sh);
        self.setup(items, sw, sh);
        let max = settings.limits.max_raster_work;
        let work = self.raster_work(max);
        if work > max {
            return Err(RenderError::RasterWork { work, max });
        }
        self.bin(sh);
        self.rasterize(&mut out.visibility, None, sw, sh);
        self.frame.shading = settings.shading;
        self.frame.viewer = view.viewer_direction();
        out.unresolved_samples = 0;
        // Frames whose materials are all opaque take the one-layer path (no extra pass).
        let translucent = items
            .iter()
            .any(|item| item.material.alpha_mode != AlphaMode::Opaque);
        if translucent {
            self.peel_and_resolve(items, view, settings, out);
        } else {
            self.shade_and_resolve(items, view, settings, out);
        }
        Ok(())
    }

    /// The projected vertices of the last frame, all draw items concatenated in order
    /// (for comparing the snap with another path).
    #[doc(hidden)]
    #[must_use]
    pub fn projected_vertices(&self) -> &[ProjectedVertex] {
        &self.projected
    }

    /// The setup of global triangle `id` in the last frame, or `None` when it was dropped
    /// (invalid vertex, degenerate, culled or off-screen) or does not exist.
    #[doc(hidden)]
    #[must_use]
    pub fn triangle_setup(&self, id: u32) -> Option<&TriangleSetup> {
        self.triangles
            .get(id as usize)
            .and_then(|t| t.as_ref().map(|r| &r.setup))
    }

    fn project(&mut self, items: &[DrawItem], view: &View, sw: u32, sh: u32) {
        self.vertex_offsets.clear();
        self.triangle_offsets.clear();
        let mut vertices = 0usize;
        let mut triangles = 0usize;
        for item in items {
            self.vertex_offsets.push(vertices);
            self.triangle_offsets.push(triangles);
            vertices += item.vertices.count();
            triangles += item.indices.len() / 3;
        }
        self.vertex_offsets.push(vertices);
        self.triangle_offsets.push(triangles);
        let placeholder = ProjectedVertex {
            clip: Vec4::ZERO,
            snapped: None,
        };
        self.projected.clear();
        self.projected.resize(vertices, placeholder);
        let mut rest = self.projected.as_mut_slice();
        for item in items {
            let (mine, tail) = rest.split_at_mut(item.vertices.count());
            rest = tail;
            mine.par_iter_mut()
                .zip(item.positions().par_iter())
                .for_each(|(slot, &p)| *slot = rules::project_vertex(&view.view_proj, p, sw, sh));
        }
    }

    fn setup(&mut self, items: &[DrawItem], sw: u32, sh: u32) {
        let total = *self.triangle_offsets.last().unwrap_or(&0);
        self.triangles.clear();
        self.triangles.resize(total, None);
        let offsets = &self.triangle_offsets;
        let vertex_offsets = &self.vertex_offsets;
        let projected = &self.projected;
        self.triangles
            .par_iter_mut()
            .enumerate()
            .for_each(|(id, slot)| {
                // The item whose id range contains `id` (offsets are non-decreasing and the
                // last one is `total > id`).
                let item_index = offsets.partition_point(|&o| o <= id) - 1;
                let item = &items[item_index];
                let local = id - offsets[item_index];
                let idx = &item.indices[3 * local..3 * local + 3];
                let base = vertex_offsets[item_index];
                let vertex = |k: usize| projected[base + idx[k] as usize];
                let verts = [idx[0], idx[1], idx[2]];
                let clip = [vertex(0).clip, vertex(1).clip, vertex(2).clip];
                if let Some(polygon) = rules::clip_near(clip) {
                    let pieces = rules::clip_pieces(
                        &polygon,
                        item.flip_winding,
                        item.material.double_sided,
                        sw,
                        sh,
                    );
                    if let Some(first) = pieces.iter().flatten().next() {
                        *slot = Some(TriangleRecord {
                            setup: first.setup,
                            item: item_index as u32,
                            verts,
                            pieces: Some(Box::new(pieces)),
                        });
                    }
                    return;
                }
                let snapped = |k: usize| vertex(k).snapped;
                let (Some(a), Some(b), Some(c)) = (snapped(0), snapped(1), snapped(2)) else {
                    return;
                };
                *slot = rules::setup_triangle(
                    [a, b, c],
                    item.flip_winding,
                    item.material.double_sided,
                    sw,
                    sh,
                )
                .map(|setup| TriangleRecord {
                    setup,
                    item: item_index as u32,
                    verts,
                    pieces: None,
                });
            });
    }

    /// The frame's raster work as [`super::frame_raster_work`] counts it (with
    /// `stop_above`): the sample boxes of every surviving triangle or piece, summed in
    /// triangle order, or the first partial sum above `stop_above`.
    fn raster_work(&self, stop_above: u64) -> u64 {
        let work = |record: &Option<TriangleRecord>| {
            record.as_ref().map_or(0, |r| {
                r.setups()
                    .map(|s| box_samples(s.bounds))
                    .fold(0, u64::saturating_add)
            })
        };
        // Saturating sums of non-negative terms do not depend on the order.
        let total = self
            .triangles
            .par_iter()
            .map(work)
            .reduce(|| 0, u64::saturating_add);
        if total <= stop_above {
            return total;
        }
        let mut sum = 0u64;
        for record in &self.triangles {
            sum = sum.saturating_add(work(record));
            if sum > stop_above {
                break;
            }
        }
        sum
    }

    fn bin(&mut self, sh: u32) {
        let bands = sh.div_ceil(BAND_ROWS) as usize;
        self.bins.resize_with(bands.max(self.bins.len()), Vec::new);
        for bin in &mut self.bins {
            bin.clear();
        }
        for (id, record) in self.triangles.iter().enumerate() {
            if let Some(record) = record {
                let (first, last) = record.rows();
                let (first, last) = (first / BAND_ROWS, last / BAND_ROWS);
                for band in first..=last {
                    // Ids fit u32: validate_frame checked the triangle count.
                    self.bins[band as usize].push(id as u32);
                }
            }
        }
    }

    /// The least key per sample into `keys`: over all fragments (the visibility buffer),
    /// or with `lower`, over the fragments whose key is at least the sample's bound (a
    /// peeled layer).
    fn rasterize(&self, keys: &mut Vec<u64>, lower: Option<&[u64]>, sw: u32, sh: u32) {
        keys.clear();
        keys.resize(sw as usize * sh as usize, EMPTY_KEY);
        let band_len = (BAND_ROWS * sw) as usize;
        let raster = |band: usize, rows: &mut [u64], lower: Option<&[u64]>, ids: &[u32]| {
            let row0 = band as u32 * BAND_ROWS;
            for &id in ids {
                if let Some(record) = &self.triangles[id as usize] {
                    // Both pieces of a clipped triangle carry its id.
                    for setup in record.setups() {
                        match lower {
                            None => rules::raster_triangle(setup, id, rows, row0, sw),
                            Some(lower) => rules::raster_layer(setup, id, rows, lower, row0, sw),
                        }
                    }
                }
            }
        };
        match lower {
            None => keys
                .par_chunks_mut(band_len)
                .zip(self.bins.par_iter())
                .enumerate()
                .for_each(|(band, (rows, ids))| raster(band, rows, None, ids)),
            Some(lower) => keys
                .par_chunks_mut(band_len)
                .zip(lower.par_chunks(band_len))
                .zip(self.bins.par_iter())
                .enumerate()
                .for_each(|(band, ((rows, lower), ids))| raster(band, rows, Some(lower), ids)),
        }
    }

    /// Depth peeling and compositing (spec: "Alpha"): layer 1 is the visibility buffer;
    /// each further layer is the least key above the previous layer's at the samples still
    /// open, up to [`MAX_LAYERS`]; each layer is shaded and composited front to back.
    fn peel_and_resolve(
        &mut self,
        items: &[DrawItem],
        view: &View,
        settings: &FrameSettings,
        out: &mut RenderOutput,
    ) {
        let sw = settings.sample_width();
        let sh = settings.sample_height();
        let n = sw as usize * sh as usize;
        let mut lower = std::mem::take(&mut self.lower);
        let mut composite = std::mem::take(&mut self.composite);
        let mut keys = std::mem::take(&mut self.layer_keys);
        lower.clear();
        lower.resize(n, 0);
        composite.clear();
        composite.resize(n, Composite::START);
        let mut open = n;
        for layer in 0..MAX_LAYERS {
            if layer > 0 {
                if open == 0 {
                    break;
                }
                self.rasterize(&mut keys, Some(&lower), sw, sh);
            }
            let layer_keys = if layer == 0 { &out.visibility } else { &keys };
            composite
                .par_iter_mut()
                .zip(lower.par_iter_mut())
                .zip(layer_keys.par_iter())
                .enumerate()
                .for_each(|(s, ((c, bound), &key))| {
                    if *bound == EMPTY_KEY {
                        return;
                    }
                    let record = (key != EMPTY_KEY)
                        .then(|| self.triangles[(key & 0xFFFF_FFFF) as usize].as_ref())
                        .flatten();
                    let Some(record) = record else {
                        // Nothing (further) at this sample: what is left shows the background.
                        *bound = EMPTY_KEY;
                        return;
                    };
                    let (i, j) = ((s % sw as usize) as u32, (s / sw as usize) as u32);
                    let rgba = self.shade(items, view, record, i, j);
                    let mode = items[record.item as usize].material.alpha_mode;
                    let closed = c.add(rgba.truncate(), shade::surface(mode, rgba.w));
                    // key < EMPTY_KEY, so key + 1 does not overflow.
                    *bound = if closed { EMPTY_KEY } else { key + 1 };
                });
            open = lower.par_iter().filter(|&&b| b != EMPTY_KEY).count();
        }
        out.unresolved_samples = open as u64;
        self.resolve_layers(&composite, settings, out);
        self.lower = lower;
        self.composite = composite;
        self.layer_keys = keys;
    }

    /// The resolve of a peeled frame: each sample's composited levels, summed per pixel.
    fn resolve_layers(
        &self,
        composite: &[Composite],
        settings: &FrameSettings,
        out: &mut RenderOutput,
    ) {
        let (width, height, ssaa) = (settings.width, settings.height, settings.ssaa);
        let sw = settings.sample_width() as usize;
        out.width = width;
        out.height = height;
        out.rgba8.clear();
        out.rgba8.resize(width as usize * height as usize * 4, 0);
        let background = &settings.background;
        out.rgba8
            .par_chunks_mut(width as usize * 4)
            .enumerate()
            .for_each(|(row, pixels)| {
                for (x, px) in pixels.chunks_exact_mut(4).enumerate() {
                    let mut sum = [0u32; 3];
                    let mut alpha = 0u32;
                    for sy in 0..ssaa {
                        let j = (row as u32 * ssaa + sy) as usize;
                        for sx in 0..ssaa {
                            let i = (x as u32 * ssaa + sx) as usize;
                            let (levels, a) = composite[j * sw + i].levels(background);
                            for ch in 0..3 {
                                sum[ch] += levels[ch];
                            }
                            alpha += a;
                        }
                    }
                    px.copy_from_slice(&shade::resolve_pixel_alpha(
                        sum,
                        alpha,
                        ssaa * ssaa,
                        background,
                        self.encode,
                    ));
                }
            });
    }

    fn shade_and_resolve(
        &self,
        items: &[DrawItem],
        view: &View,
        settings: &FrameSettings,
        out: &mut RenderOutput,
    ) {
        let (width, height, ssaa) = (settings.width, settings.height, settings.ssaa);
        let sw = settings.sample_width() as usize;
        out.width = width;
        out.height = height;
        out.rgba8.clear();
        out.rgba8.resize(width as usize * height as usize * 4, 0);
        let samples = ssaa * ssaa;
        let visibility = &out.visibility;
        out.rgba8
            .par_chunks_mut(width as usize * 4)
            .enumerate()
            .for_each(|(row, pixels)| {
                for (x, px) in pixels.chunks_exact_mut(4).enumerate() {
                    let mut sum = [0u32; 3];
                    let mut covered = 0u32;
                    for sy in 0..ssaa {
                        let j = row as u32 * ssaa + sy;
                        for sx in 0..ssaa {
                            let i = x as u32 * ssaa + sx;
                            let key = visibility[j as usize * sw + i as usize];
                            if key == EMPTY_KEY {
                                continue;
                            }
                            let id = (key & 0xFFFF_FFFF) as usize;
                            let Some(record) = &self.triangles[id] else {
                                continue;
                            };
                            let rgb = self.shade(items, view, record, i, j).truncate();
                            for ch in 0..3 {
                                sum[ch] += shade::quantize(rgb[ch]);
                            }
                            covered += 1;
                        }
                    }
                    px.copy_from_slice(&shade::resolve_pixel(
                        sum,
                        covered,
                        samples,
                        &settings.background,
                        self.encode,
                    ));
                }
            });
    }

    /// The linear colour and alpha of sample `(i, j)` covered by `record`.
    fn shade(
        &self,
        items: &[DrawItem],
        view: &View,
        record: &TriangleRecord,
        i: u32,
        j: u32,
    ) -> Vec4 {
        let item = &items[record.item as usize];
        let base = self.vertex_offsets[record.item as usize];
        let v = record.verts.map(|k| k as usize);
        let (px, py) = sample_center(i, j);
        let step = rules::SUBPIXEL_SCALE;
        // The sample and its right and lower neighbours (edge functions extend outside
        // the triangle or piece), for the texture level of detail.
        let points = [(px, py), (px + step, py), (px, py + step)];
        let Some(pieces) = record.pieces.as_deref() else {
            let clip_w = v.map(|k| self.projected[base + k].clip.w);
            let b = points.map(|(x, y)| {
                let w =
                    shade::original_order_weights(&record.setup, edge_weights(&record.setup, x, y));
                shade::perspective_barycentrics(w, record.setup.area, clip_w)
            });
            return shade_triangle_sample(item, v, record.setup.front, b, view, &self.frame);
        };
        // A clipped triangle: the first piece covering the sample (one does: its key came
        // from one), else the first kept piece; the sample's and its neighbours'
        // perspective-correct weights on that piece, then weights on the original vertices.
        let kept = pieces.iter().flatten();
        let Some(first) = kept.clone().next() else {
            return Vec4::W;
        };
        let piece = kept
            .clone()
            .find(|p| rules::covers(&p.setup, edge_weights(&p.setup, px, py)))
            .unwrap_or(first);
        let b = points.map(|(x, y)| {
            let w = shade::original_order_weights(&piece.setup, edge_weights(&piece.setup, x, y));
            rules::piece_barycentrics(piece, w)
        });
        shade_triangle_sample(item, v, piece.setup.front, b, view, &self.frame)
    }
}

/// The shading rule for one sample of triangle `v` (vertex indices of `item`, original
/// order) with perspective-correct barycentrics `b[0]` at the sample and `b[1]`, `b[2]` at
/// the next sample right and below (for the texture level of detail); `front` says
/// whether the triangle faces the viewer. Returns linear RGB (not yet clamped) and the
/// alpha `base.a` (spec: "Alpha").
#[must_use]
pub fn shade_triangle_sample(
    item: &DrawItem,
    v: [usize; 3],
    front: bool,
    b: [[f32; 3]; 3],
    view: &View,
    frame: &FrameShade,
) -> Vec4 {
    let decode = &frame.srgb;
    let b3 = b;
    let b = b3[0];
    let mut n = match item.normals() {
        Some(normals) => shade::normalize_or_zero(
            b[0] * normals[v[0]] + b[1] * normals[v[1]] + b[2] * normals[v[2]],
        ),
        None => shade::face_normal(v.map(|k| item.positions()[k]), item.flip_winding),
    };
    // The normal texture, where the item has normals, tangents, the map and its set.
    if let (Some(_), Some(tangents)) = (item.normals(), item.tangents) {
        if let Some(m) = texture_value(
            item,
            item.maps.normal,
            item.material.normal_texture,
            v,
            b3,
            &frame.linear,
        ) {
            let t = b[0] * tangents[v[0]] + b[1] * tangents[v[1]] + b[2] * tangents[v[2]];
            n = shade::perturbed_normal(n, t, m, item.material.normal_scale);
        }
    }
    if !front {
        n = -n;
    }
    let light = shade::light_intensity(n, &view.light_dirs);
    let mut base = item.material.base_color_factor;
    if let Some(t) = texture_value(
        item,
        item.texture,
        item.material.base_color_texture,
        v,
        b3,
        decode,
    ) {
        base *= t;
    }
    if let Some(colors) = item.colors {
        base *= b[0] * colors[v[0]] + b[1] * colors[v[1]] + b[2] * colors[v[2]];
    }
    let mut emissive = item.material.emissive_factor;
    if let Some(t) = texture_value(
        item,
        item.maps.emissive,
        item.material.emissive_texture,
        v,
        b3,
        decode,
    ) {
        emissive *= t.truncate();
    }
    // KHR_materials_unlit (or unlit shading): the base colour is the colour.
    if item.material.unlit || frame.shading == Shading::Unlit {
        return base;
    }
    let rgb = match frame.shading {
        Shading::Normals => n * 0.5 + Vec3::splat(0.5),
        Shading::Pbr => {
            let material = item.material;
            let mut metallic = material.metallic_factor;
            let mut roughness = material.roughness_factor;
            if let Some(t) = texture_value(
                item,
                item.maps.metallic_roughness,
                material.metallic_roughness_texture,
                v,
                b3,
                &frame.linear,
            ) {
                metallic *= t.z;
                roughness *= t.y;
            }
            let mut occlusion = 1.0;
            if let Some(t) = texture_value(
                item,
                item.maps.occlusion,
                material.occlusion_texture,
                v,
                b3,
                &frame.linear,
            ) {
                occlusion = 1.0 + material.occlusion_strength * (t.x - 1.0);
            }
            let inputs = shade::PbrInputs {
                base: base.truncate(),
                metallic,
                roughness,
                occlusion,
            };
            shade::pbr_colour(n, frame.viewer, &view.light_dirs, &inputs) + emissive
        }
        Shading::Lambert | Shading::Unlit => base.truncate() * light + emissive,
    };
    rgb.extend(base.w)
}

/// The value of one texture of `item` at a sample with barycentrics `b` (sample, right and
/// lower neighbours): `None` without the image or without the `TEXCOORD` set it reads.
/// Without a texture reference: set 0, no transform, the default sampler.
fn texture_value(
    item: &DrawItem,
    image: Option<&crate::scene::Image>,
    texture: Option<crate::scene::TextureRef>,
    v: [usize; 3],
    b: [[f32; 3]; 3],
    decode: &[f32; 256],
) -> Option<Vec4> {
    let image = image?;
    let (texcoord, transform, sampler) = texture
        .map_or((0, UvTransform::IDENTITY, Sampler::default()), |t| {
            (t.texcoord, t.transform, Sampler::from(&t))
        });
    let uvs = if texcoord == 1 { item.uvs1 } else { item.uvs }?;
    // The transform applies to the vertex coordinates, which are then interpolated.
    let t = v.map(|k| transform.apply(uvs[k]));
    let uv_at = |b: [f32; 3]| -> Vec2 { b[0] * t[0] + b[1] * t[1] + b[2] * t[2] };
    let uv = uv_at(b[0]);
    let lod = shade::texture_lod(
        uv_at(b[1]) - uv,
        uv_at(b[2]) - uv,
        image.width,
        image.height,
    );
    Some(shade::sample_texture_lod(image, uv, lod, sampler, decode))
}

/// The snapped vertices of every triangle of a frame, for tests that compare the raster
/// inputs of two paths: `None` where a vertex is invalid.
#[must_use]
pub fn snapped_vertices(
    item: &DrawItem,
    view: &View,
    settings: &FrameSettings,
) -> Vec<Option<SnappedVertex>> {
    item.positions()
        .iter()
        .map(|&p| {
            rules::project_vertex(
                &view.view_proj,
                p,
                settings.sample_width(),
                settings.sample_height(),
            )
            .snapped
        })
        .collect()
}

/// Renders one frame with a fresh [`CpuRenderer`] (convenient for single images; reuse a
/// `CpuRenderer` and a [`RenderOutput`] for sequences).
///
/// # Errors
/// As [`CpuRenderer::render`].
pub fn render_cpu(
    items: &[DrawItem],
    view: &View,
    settings: &FrameSettings,
) -> Result<RenderOutput, RenderError> {
    let mut out = RenderOutput::default();
    CpuRenderer::new().render(items, view, settings, &mut out)?;
    Ok(out)
}
