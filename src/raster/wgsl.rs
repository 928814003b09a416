//! What the raster shaders (`shaders/raster/`) share with Rust, written once here: the
//! `Frame` and `Item` layouts, the item flags and the raster and shading constants. The
//! WGSL declarations are generated ([`common_source`]) and prepended to
//! `shaders/raster/common.wgsl` when [`super::GpuRenderer`] builds its pipelines.
//!
//! Which WGSL function mirrors which Rust function (each WGSL function carries the same tag
//! in a `// mirrors: …` or `// gpu only: …` comment; a test fails when the two lists
//! disagree):
//!
//! | WGSL (`shaders/raster/`) | Rust |
//! |---|---|
//! | `project` | `rules::project_vertex`, `rules::snap_clip` |
//! | `snap_clip` | `rules::snap_clip` |
//! | `setup_triangle`, `setup_snapped` | `rules::setup_triangle`, `rules::signed_area` |
//! | `behind_near` | `rules::behind_near` |
//! | `near_intersection` | `rules::near_intersection` |
//! | `clip_piece` | `rules::clip_pieces` |
//! | `triangle_at` | `rules::clip_near`, `rules::clip_pieces` |
//! | `edge` | `rules::edge_function` |
//! | `top_left` | `rules::is_top_left` |
//! | `inside`, `weights_at` | `rules::covers`, `rules::edge_weights` |
//! | `neighbour_weights` | `rules::edge_weights` |
//! | `depth_at`, `covered_quotient` | `rules::sample_depth` |
//! | `sample_box`, `kept_box` | `rules::sample_bounds` |
//! | `raster_key`, `raster_depth`, `raster_id`, `raster_two_pass` | `rules::raster_triangle`, `rules::visibility_key` |
//! | `bin_raster_key`, `bin_raster_key_plain`, `key_sample`, `bin_raster_depth`, `bin_raster_id`, `bin_raster_two_pass`, `bin_raster_depth_plain`, `bin_raster_id_plain`, `bin_raster_two_pass_plain`, `two_pass_sample` | `rules::raster_triangle`, `rules::visibility_key` |
//! | `setup_record` | `rules::signed_area` |
//! | `raster_work` | `validate::frame_raster_work` |
//! | `frame_over_budget` | `validate::validate_frame` |
//! | `dot3`, `normalize3` | `shade::normalize_or_zero` |
//! | `cross3` | `shade::face_normal` |
//! | `quantise` | `shade::quantize` |
//! | `wrap_pair`, `remainder_of` | `shade::wrap_index` |
//! | `level_of` | `shade::TexelLevel::of` |
//! | `texel`, `sample_level` | `shade::sample_level` |
//! | `is_nan_bits`, `log2_approx` | `shade::log2_approx` |
//! | `texture_lod` | `shade::texture_lod` |
//! | `sample_texture_lod` | `shade::sample_texture_lod` |
//! | `texture_at` | `cpu::shade_triangle_sample` |
//! | `texel_coordinate` | `shade::texel_coordinate` |
//! | `shade` | `cpu::shade_triangle_sample`, `shade::light_intensity` |
//! | `perspective_weights` | `shade::original_order_weights`, `shade::perspective_barycentrics` |
//! | `sample_weights` | `cpu::shade_triangle_sample`, `rules::piece_barycentrics`, `shade::perspective_barycentrics` |
//! | `piece_weights` | `rules::piece_barycentrics` |
//! | `whole_weights` | `shade::original_order_weights`, `shade::perspective_barycentrics` |
//! | `stored_sample_weights` | `shade::original_order_weights`, `shade::perspective_barycentrics` |
//! | `resolve`, `shade_background` | `shade::resolve_pixel`, `shade::resolve_pixel_alpha` |
//! | `downsample` | `shade::Composite::levels`, `shade::resolve_pixel`, `shade::resolve_pixel_alpha` |
//! | `shade_pixels` | `cpu::shade_triangle_sample`, `shade::light_intensity`, `shade::quantize`, `shade::resolve_pixel`, `shade::resolve_pixel_alpha` |
//! | `above_lower` | `rules::raster_layer` |
//! | `composite_layer` | `shade::surface`, `shade::Composite::add` |
//! | `peeled_levels` | `shade::Composite::levels` |
//! | `shade_sample` | `cpu::shade_triangle_sample` |
//! | `environment` | `shade::environment` |
//! | `one_minus_pow5` | `shade::one_minus_pow5` |
//! | `pbr_light` | `shade::pbr_light` |
//! | `perturbed_normal` | `shade::perturbed_normal` |
//! | `pbr_colour` | `shade::pbr_colour` |

use super::rules::{BARYCENTRIC_BITS, DEPTH_MAX, GUARD_BAND, SUBPIXEL_BITS, SUBPIXEL_SCALE};
use super::shade::{AMBIENT, FILL_WEIGHT, KEY_WEIGHT, LEVEL_MAX};
use super::srgb;
use crate::gpu::wgsl::{wgsl_struct, WgslConstants};

/// Invocations per workgroup of every raster pass (the WGSL `@workgroup_size`).
pub(crate) const WORKGROUP: u32 = 256;
/// Side of the square 2D workgroups of the per-pixel and per-sample passes (`downsample`,
/// `shade`): `PIXEL_TILE²` = [`WORKGROUP`] invocations, one per pixel or sample of a tile,
/// so that their indices need no division and a workgroup's lanes are neighbours on screen.
pub(crate) const PIXEL_TILE: u32 = 16;
const _: () = assert!(PIXEL_TILE * PIXEL_TILE == WORKGROUP);
/// Shade workgroups per bin with one sample per invocation: `(BIN / PIXEL_TILE)²`, one row
/// of the shade dispatch of a depth-peeled frame (WGSL `shade`).
pub(crate) const SHADE_TILES_PER_BIN: u32 = (BIN / PIXEL_TILE) * (BIN / PIXEL_TILE);
const _: () = assert!(BIN % (4 * PIXEL_TILE) == 0);

/// Shade workgroups per bin, one row of a shade dispatch: one sample per invocation
/// ([`SHADE_TILES_PER_BIN`], `span` 1: the peeled `shade`) or one output pixel of
/// `span = ssaa` samples (`shade_pixels`, `shade_background`). `span` is 1, 2 or 4
/// (`validate_frame`), and a bin holds whole pixels (`BIN` is a multiple of `4 PIXEL_TILE`).
pub(crate) const fn shade_tiles(span: u32) -> u32 {
    SHADE_TILES_PER_BIN / (span * span)
}
/// Side in samples of the square tiles a triangle's sample box is cut into on the GPU: each
/// raster invocation visits one tile of one triangle (dispatch z is the tile index), never
/// the whole box. llvmpipe (lavapipe) silently ends every loop of an invocation once
/// [`LLVMPIPE_LOOP_LIMIT`] loop back-edges have run, counted over all loops of the
/// invocation and over the lanes of one SIMD vector together; a whole-box loop therefore
/// dropped the last rows of every triangle whose box has more than about 65535 samples.
/// A tile keeps an invocation at most `RASTER_TILE + 1 + RASTER_TILE * (RASTER_TILE + 1)`
/// back-edges (see the `raster_loop_budget` test). The raster rule itself is unchanged: the
/// tiles of a box cover it exactly once.
pub(crate) const RASTER_TILE: u32 = 128;
/// Side in samples of the square screen bins of the binned raster (WGSL `BIN`): the same
/// bound as [`RASTER_TILE`], since an invocation of the binned raster visits one entry's box
/// within one bin, and the bin loops of `bin_setup` and `bin_fill` run at most
/// `(16384 / BIN)^2` passes per setup.
pub(crate) const BIN: u32 = RASTER_TILE;
/// Bin list entries one workgroup of the binned raster takes (one job): each invocation
/// rasters `BIN_CHUNK / WORKGROUP` entries, each over at most a bin, which keeps it within
/// the llvmpipe loop limit (see the `raster_loop_budget` test).
pub(crate) const BIN_CHUNK: u32 = 2 * WORKGROUP;
/// Samples of an entry's box within its bin above which the binned raster's whole workgroup
/// visits it (each invocation one sample of every `PIXEL_TILE`-square cell of the box)
/// instead of the one invocation that took the entry: a large triangle then costs its
/// workgroup about its samples / `WORKGROUP` loop passes per invocation, not its samples in
/// one invocation while the others wait (llvmpipe runs a SIMD vector's loop until its
/// longest lane ends).
pub(crate) const BIN_SHARED_AREA: u32 = 512;
/// Header words of the bin state buffer (total entries, jobs, overflow, whether any
/// triangle of the frame was clipped at the near plane, whether any vertex is behind it,
/// the bins and jobs of the plain class (bins with entries, none of whose boxes within the
/// bin has more than [`BIN_SHARED_AREA`] samples) and of the shared class (the other bins
/// with entries) that the raster jobs read (in a further layer of a binned depth-peeled
/// frame, only the bins taking part in it), the layer being peeled (from 0), then the
/// frame's bins with entries of each class (what the host reads back)).
pub(crate) const BIN_HEADER: u32 = 12;
/// Arrays of `bins_x * bins_y` words after the bin state's header: counts, list offsets,
/// fill cursors, the class lists' first jobs, the list of bins with entries (for shading),
/// the large-box flags, the class lists and the peeled layers each bin takes part in (see
/// `bin_array` in `common.wgsl`).
pub(crate) const BIN_ARRAYS: u32 = 8;
/// Bits of a stored setup's `live` word (WGSL `SetupRecord`): the slot holds a triangle to
/// raster, its facing is front, and setup swapped its vertices 1 and 2.
pub(crate) const SETUP_LIVE: u32 = 1;
/// See [`SETUP_LIVE`].
pub(crate) const SETUP_FRONT: u32 = 2;
/// See [`SETUP_LIVE`].
pub(crate) const SETUP_SWAPPED: u32 = 4;
/// Bits of the shade pass's pipeline constant `SHADE_FEATURES`: the features the frame's
/// items use. A shade pipeline is built per set of features with the code of the others
/// compiled out, because llvmpipe (lavapipe) runs both sides of every branch under a lane
/// mask, so unused material features cost as much as used ones. A feature's bit set where
/// no item uses it only costs time; a bit left out where an item uses it would be wrong, so
/// [`super::gpu`] sets each from the staged items.
pub(crate) const SHADE_NORMAL_MAP: u32 = 1;
/// The base colour texture (see [`SHADE_NORMAL_MAP`]).
pub(crate) const SHADE_BASE_TEXTURE: u32 = 2;
/// Vertex colours.
pub(crate) const SHADE_COLORS: u32 = 4;
/// The emissive texture.
pub(crate) const SHADE_EMISSIVE_MAP: u32 = 8;
/// The PBR shading rule (`Shading::Pbr`).
pub(crate) const SHADE_PBR: u32 = 16;
/// The metallic-roughness texture (used only with [`SHADE_PBR`]).
pub(crate) const SHADE_METAL_ROUGH_MAP: u32 = 32;
/// The occlusion texture (used only with [`SHADE_PBR`]).
pub(crate) const SHADE_OCCLUSION_MAP: u32 = 64;
/// Depth peeling (frames with MASK or BLEND materials).
pub(crate) const SHADE_PEEL: u32 = 128;
/// Triangles clipped at the near plane: without it, the shade pass takes each triangle's
/// setup from the binned raster's stored record instead of redoing the clip and setup; the
/// binned raster dispatches the variant with it only when its setup pass clipped a
/// triangle (the `BIN_CLIPPED` header word).
pub(crate) const SHADE_CLIP: u32 = 256;
/// Items without vertex normals (shaded with the face normal).
pub(crate) const SHADE_FACE_NORMAL: u32 = 512;
/// A transparent background: the resolve rule `shade_pixels` applies (one-layer frames;
/// without it, the opaque rule).
pub(crate) const SHADE_TRANSPARENT: u32 = 1024;
/// Largest x dimension of a dispatch; larger jobs use rows of this many workgroups.
pub(crate) const DISPATCH_ROW: u32 = 32768;
/// Loop back-edges after which llvmpipe ends an invocation's loops
/// (`LP_MAX_TGSI_LOOP_ITERATIONS` in Mesa's gallivm).
#[cfg(test)]
const LLVMPIPE_LOOP_LIMIT: u32 = 65535;
/// Words of lookup tables at the start of the texel buffer: decode (256) + encode (4096).
pub(crate) const LUT_WORDS: usize = DECODE_TABLE_LEN + srgb::ENCODE_TABLE_LEN;
/// Entries of the sRGB decode table (one per byte value); the encode table follows it.
const DECODE_TABLE_LEN: usize = 256;

/// Item flag: no back-face culling.
pub(crate) const FLAG_DOUBLE_SIDED: u32 = 1;
/// Item flag: the winding is reversed.
pub(crate) const FLAG_FLIP_WINDING: u32 = 2;
/// Item flag: the vertices carry normals.
pub(crate) const FLAG_NORMALS: u32 = 4;
/// Item flag: UVs are present.
pub(crate) const FLAG_UVS: u32 = 8;
/// Item flag: vertex colours are present.
pub(crate) const FLAG_COLORS: u32 = 16;
/// Item flag: a base colour texture is bound.
pub(crate) const FLAG_TEXTURE: u32 = 32;
/// Item flag: the texture is sampled nearest.
pub(crate) const FLAG_NEAREST: u32 = 64;
/// Item flag: `alphaMode` `MASK` (cutoff in `alpha_cutoff`).
pub(crate) const FLAG_MASK: u32 = 128;
/// Item flag: `alphaMode` `BLEND`.
pub(crate) const FLAG_BLEND: u32 = 256;

wgsl_struct! {
    /// Per-frame constants (WGSL `Frame`).
    struct FrameUniform as Frame {
        view_proj: [f32; 16],
        light1: [f32; 4],
        light2: [f32; 4],
        /// `View::viewer_direction`, w unused.
        viewer: [f32; 4],
        /// Quantised background channels (the spec's `L`), alpha last.
        background: [u32; 4],
        /// The opaque background's linear colour (zero when transparent), for compositing
        /// translucent samples over it.
        background_linear: [f32; 4],
        /// The PBR rule's numbers: `INV_PI`, `PBR_KEY`, `PBR_FILL`, `DIELECTRIC_F0`. They
        /// reach the shader as data, not as WGSL constants, because llvmpipe's compiler
        /// regroups products with a constant factor (render spec, "Shading arithmetic").
        pbr_constants: [f32; 4],
        /// `PBR_SKY`, w unused (data for the same reason).
        pbr_sky: [f32; 4],
        /// `PBR_GROUND`, w unused.
        pbr_ground: [f32; 4],
        sample_width: u32,
        sample_height: u32,
        width: u32,
        height: u32,
        ssaa: u32,
        vertex_count: u32,
        triangle_count: u32,
        item_count: u32,
        transparent: u32,
        sample_count: u32,
        pixel_count: u32,
        /// Raster tiles per row of the sample grid: `ceil(sample_width / RASTER_TILE)`.
        raster_tiles_x: u32,
        /// `Shading::code`.
        shading: u32,
        /// `RenderLimits::max_raster_work`, low 32 bits (checked on the GPU for frames with
        /// GPU-skinned vertices, see `frame_over_budget`).
        work_max_lo: u32,
        /// `RenderLimits::max_raster_work`, high 32 bits.
        work_max_hi: u32,
        /// 1 when the raster passes check `work` against the budget (frames with GPU-skinned
        /// vertices), else 0: host frames skip the counter's atomic loads.
        check_work: u32,
        /// 1 when the frame has `MASK` or `BLEND` materials: the raster keeps only keys at
        /// or above each sample's `lower` bound and shading composites into `accum` (depth
        /// peeling, spec "Alpha"); 0 for the one-layer path.
        peel: u32,
        /// Bins per row and per column of the sample grid (`ceil(side / BIN)`).
        bins_x: u32,
        bins_y: u32,
        /// Words of the bin list buffer: a frame whose lists need more reports an overflow.
        bin_capacity: u32,
        /// 1 when the shade pass visits every bin (workgroup row y is bin y): tiled
        /// frames; 0 when it visits only the bins with list entries that `bin_scan`
        /// listed (the others hold background samples only, whose pixels
        /// `shade_background` writes, or in a depth-peeled frame the
        /// downsample).
        shade_all_bins: u32,
        /// 1 when a depth-peeled frame is binned: each bin records the last layer after
        /// which it had a sample open (`bin_left_open`), and a further layer rasters and
        /// shades only the bins the layer before left open (`peel_gate_args`).
        peel_bins: u32,
        pad1: u32,
        pad2: u32,
    }
}

impl FrameUniform {
    /// A frame uniform carrying the PBR rule's numbers (`pbr_constants`, `pbr_sky`,
    /// `pbr_ground`) and zeros elsewhere: every frame and the arithmetic probes start from
    /// it, so the numbers are written down once.
    pub(crate) fn with_pbr_rig() -> Self {
        Self {
            pbr_constants: [
                super::shade::INV_PI,
                super::shade::PBR_KEY,
                super::shade::PBR_FILL,
                super::shade::DIELECTRIC_F0,
            ],
            pbr_sky: super::shade::PBR_SKY.extend(0.0).to_array(),
            pbr_ground: super::shade::PBR_GROUND.extend(0.0).to_array(),
            ..Self::default()
        }
    }
}

wgsl_struct! {
    /// One draw item's metadata (WGSL `Item`).
    struct ItemUniform as Item {
        factor: [f32; 4],
        /// Linear emissive factor (strength applied); w is the normal texture's `scale`.
        emissive: [f32; 4],
        /// Metallic factor, roughness factor, occlusion strength, unlit (1) or lit (0).
        pbr: [f32; 4],
        tri_start: u32,
        tri_count: u32,
        flags: u32,
        vertex_base: u32,
        uv_base: u32,
        color_base: u32,
        tex_base: u32,
        tex_width: u32,
        tex_height: u32,
        wrap_u: u32,
        wrap_v: u32,
        /// Minification filter code (`min_filter_code` in `gpu.rs`).
        min_filter: u32,
        /// Number of mip levels after level 0 (their texels follow level 0's).
        tex_levels: u32,
        /// Texel word of the emissive texture's descriptor (0: none).
        emissive_tex: u32,
        /// Attribute base of the emissive texture's UVs (`u32::MAX`: its set is missing).
        emissive_uv: u32,
        /// Descriptor of the metallic-roughness texture (0: none).
        metal_rough_tex: u32,
        /// Attribute base of its UVs.
        metal_rough_uv: u32,
        /// Descriptor of the occlusion texture (0: none).
        occlusion_tex: u32,
        /// Attribute base of its UVs.
        occlusion_uv: u32,
        /// `alphaCutoff` of a `MASK` material (0 otherwise).
        alpha_cutoff: f32,
        /// Descriptor of the normal texture (0: none, also when the item has no normals
        /// or no tangents).
        normal_tex: u32,
        /// Attribute base of its UVs.
        normal_uv: u32,
        /// Attribute base of the tangents (4 words per vertex), meaningful with `normal_tex`.
        tangent_base: u32,
        pad: u32,
    }
}

/// The generated declarations: every constant and struct above.
pub(crate) fn preamble() -> String {
    let constants = WgslConstants::default()
        .u32("WORKGROUP", WORKGROUP)
        .u32("PIXEL_TILE", PIXEL_TILE)
        .u32("SHADE_TILES_PER_BIN", SHADE_TILES_PER_BIN)
        .i32("RASTER_TILE", RASTER_TILE as i32)
        .i32("BIN", BIN as i32)
        .u32("BIN_CHUNK", BIN_CHUNK)
        .i32("BIN_SHARED_AREA", BIN_SHARED_AREA as i32)
        .u32("BIN_HEADER", BIN_HEADER)
        .u32("BIN_TOTAL", 0)
        .u32("BIN_JOBS", 1)
        .u32("BIN_OVERFLOW", 2)
        .u32("BIN_CLIPPED", 3)
        .u32("BIN_BEHIND", 4)
        .u32("BIN_PLAIN_BINS", 5)
        .u32("BIN_PLAIN_JOBS", 6)
        .u32("BIN_SHARED_BINS", 7)
        .u32("BIN_SHARED_JOBS", 8)
        .u32("BIN_PEEL_LAYER", 9)
        .u32("BIN_LISTED_PLAIN", 10)
        .u32("BIN_LISTED_SHARED", 11)
        .u32("SETUP_LIVE", SETUP_LIVE)
        .u32("SETUP_FRONT", SETUP_FRONT)
        .u32("SETUP_SWAPPED", SETUP_SWAPPED)
        .u32("SHADE_NORMAL_MAP", SHADE_NORMAL_MAP)
        .u32("SHADE_BASE_TEXTURE", SHADE_BASE_TEXTURE)
        .u32("SHADE_COLORS", SHADE_COLORS)
        .u32("SHADE_EMISSIVE_MAP", SHADE_EMISSIVE_MAP)
        .u32("SHADE_PBR", SHADE_PBR)
        .u32("SHADE_METAL_ROUGH_MAP", SHADE_METAL_ROUGH_MAP)
        .u32("SHADE_OCCLUSION_MAP", SHADE_OCCLUSION_MAP)
        .u32("SHADE_PEEL", SHADE_PEEL)
        .u32("SHADE_CLIP", SHADE_CLIP)
        .u32("SHADE_FACE_NORMAL", SHADE_FACE_NORMAL)
        .u32("SHADE_TRANSPARENT", SHADE_TRANSPARENT)
        .u32("DISPATCH_ROW", DISPATCH_ROW)
        .u32("EMPTY", u32::MAX)
        .u32("FLAG_DOUBLE_SIDED", FLAG_DOUBLE_SIDED)
        .u32("FLAG_FLIP_WINDING", FLAG_FLIP_WINDING)
        .u32("FLAG_NORMALS", FLAG_NORMALS)
        .u32("FLAG_UVS", FLAG_UVS)
        .u32("FLAG_COLORS", FLAG_COLORS)
        .u32("FLAG_TEXTURE", FLAG_TEXTURE)
        .u32("FLAG_NEAREST", FLAG_NEAREST)
        .u32("FLAG_MASK", FLAG_MASK)
        .u32("FLAG_BLEND", FLAG_BLEND)
        .u32("SUBPIXEL_BITS", SUBPIXEL_BITS)
        .i64("SUBPIXEL_SCALE", SUBPIXEL_SCALE)
        .i64("HALF_SAMPLE", SUBPIXEL_SCALE / 2)
        .f32("SUBPIXEL_SCALE_F", SUBPIXEL_SCALE as f32)
        .f32("GUARD_BAND", GUARD_BAND as f32)
        .u32("DEPTH_MAX", DEPTH_MAX)
        .i64("DEPTH_MAX_I", i64::from(DEPTH_MAX))
        .f32("DEPTH_SCALE", DEPTH_MAX as f32)
        .u32("BARYCENTRIC_BITS", BARYCENTRIC_BITS)
        .f32("LEVEL_MAX", LEVEL_MAX)
        .f32("AMBIENT", AMBIENT)
        .f32("KEY_WEIGHT", KEY_WEIGHT)
        .f32("FILL_WEIGHT", FILL_WEIGHT)
        .u32("ENCODE_BASE", DECODE_TABLE_LEN as u32)
        .finish();
    format!(
        "// Generated from src/raster/wgsl.rs: do not edit in the shader.\n{constants}\n{}\n{}\n{}",
        FrameUniform::wgsl(),
        ItemUniform::wgsl(),
        crate::skin::SkinnedVertex::wgsl(),
    )
}

/// The preamble followed by `shaders/raster/common.wgsl`: the text every raster module
/// starts with.
pub(crate) fn common_source() -> String {
    format!(
        "{}\n{}",
        preamble(),
        include_str!("../../shaders/raster/common.wgsl")
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gpu::wgsl::{assert_layout_matches, tagged_functions};

    const SHADERS: [(&str, &str); 4] = [
        (
            "common.wgsl",
            include_str!("../../shaders/raster/common.wgsl"),
        ),
        (
            "raster.wgsl",
            include_str!("../../shaders/raster/raster.wgsl"),
        ),
        (
            "raster_atomic64.wgsl",
            include_str!("../../shaders/raster/raster_atomic64.wgsl"),
        ),
        (
            "shade.wgsl",
            include_str!("../../shaders/raster/shade.wgsl"),
        ),
    ];

    #[test]
    fn uniform_layouts_match_wgsl() {
        assert_layout_matches(
            "FrameUniform",
            FrameUniform::FIELDS,
            std::mem::size_of::<FrameUniform>(),
        );
        assert_layout_matches(
            "ItemUniform",
            ItemUniform::FIELDS,
            std::mem::size_of::<ItemUniform>(),
        );
    }

    #[test]
    fn shaders_declare_nothing_the_preamble_generates() {
        let preamble = preamble();
        let generated: Vec<&str> = preamble
            .lines()
            .filter_map(|l| {
                let l = l
                    .strip_prefix("const ")
                    .or_else(|| l.strip_prefix("struct "))?;
                l.split([':', ' ']).next()
            })
            .collect();
        assert!(generated.contains(&"FLAG_NEAREST") && generated.contains(&"Frame"));
        for (file, text) in SHADERS {
            for name in &generated {
                for decl in [format!("const {name}:"), format!("struct {name} {{")] {
                    assert!(!text.contains(&decl), "{file} redeclares {name}");
                }
            }
            for line in text.lines().filter(|l| l.contains("@workgroup_size(")) {
                assert!(
                    line.contains(&format!("@workgroup_size({WORKGROUP})"))
                        || line.contains("@workgroup_size(PIXEL_TILE, PIXEL_TILE)"),
                    "{file}: {line} (raster passes use WORKGROUP = {WORKGROUP})"
                );
            }
        }
    }

    /// Loop back-edges one raster invocation may run beyond its setups' tile loops: the
    /// binary search of `item_of` (at most 32 halvings of a u32 range), the two 3-pass
    /// loops of the near-plane clip (`triangle_at`), the 3-pass loop over the setups, and a
    /// margin.
    const LOOP_SLACK: u32 = 64;

    #[test]
    fn raster_loop_budget_stays_under_the_llvmpipe_limit() {
        // The tile's rows loop runs at most RASTER_TILE passes plus its exit test, and each
        // pass runs the columns loop, RASTER_TILE passes plus its exit test: on llvmpipe the
        // lanes of one SIMD vector share a count, so the longest lane's box sets it, and a
        // tile bounds every lane.
        // At most two setups have a box (the whole triangle, or the two pieces of a clipped
        // one), each visiting its part of the tile.
        let per_tile = RASTER_TILE + 1 + RASTER_TILE * (RASTER_TILE + 1);
        let per_invocation = 2 * per_tile + LOOP_SLACK;
        assert!(
            per_invocation < LLVMPIPE_LOOP_LIMIT,
            "a {RASTER_TILE}-sample tile runs up to {per_invocation} loop passes; llvmpipe ends \
             an invocation's loops after {LLVMPIPE_LOOP_LIMIT}"
        );
        // Dispatch z is the tile index over the whole sample grid: it must fit the
        // 65535 workgroups per dimension every adapter offers (the WebGPU default limit).
        let side = super::super::FrameSettings::MAX_SAMPLE_SIDE;
        assert_eq!(side % RASTER_TILE, 0);
        let tiles = (side / RASTER_TILE).pow(2);
        assert!(
            tiles <= wgpu::Limits::default().max_compute_workgroups_per_dimension,
            "{tiles} tiles of a {side}x{side} grid"
        );
        assert!(tiles <= 65535);
    }

    #[test]
    fn binned_loop_budget_stays_under_the_llvmpipe_limit() {
        // bin_setup and bin_fill: per setup slot (two per triangle) a rows loop over at most
        // side / BIN bin rows, each with a columns loop of as many passes.
        let side = super::super::FrameSettings::MAX_SAMPLE_SIDE;
        let bins_per_side = side.div_ceil(BIN);
        let per_slot = bins_per_side + 1 + bins_per_side * (bins_per_side + 1);
        assert!(
            2 * per_slot + LOOP_SLACK < LLVMPIPE_LOOP_LIMIT,
            "{per_slot}"
        );
        // The raster: BIN_CHUNK / WORKGROUP entries per invocation, each visiting its box
        // within one bin when that has at most BIN_SHARED_AREA samples (rows and columns
        // loops: at most `rows + 1 + rows (cols + 1)` passes with rows x cols within the
        // area, most for a one-column box), then every entry of the job with a larger box
        // (at most BIN_CHUNK), each over its PIXEL_TILE-square cells within the bin (rows
        // and columns loops of BIN / PIXEL_TILE passes each), plus the binary search over
        // the bins' first jobs.
        assert_eq!(BIN_CHUNK % WORKGROUP, 0);
        assert_eq!(PIXEL_TILE * PIXEL_TILE, WORKGROUP);
        let own_entry = BIN_SHARED_AREA + 1 + BIN_SHARED_AREA * 2;
        let cells = BIN / PIXEL_TILE;
        let shared_entry = cells + 1 + cells * (cells + 1);
        let per_invocation =
            (BIN_CHUNK / WORKGROUP) * (own_entry + 1) + BIN_CHUNK * (shared_entry + 1) + LOOP_SLACK;
        assert!(
            per_invocation < LLVMPIPE_LOOP_LIMIT,
            "a binned raster invocation runs up to {per_invocation} loop passes"
        );
        // bin_scan: one workgroup, each invocation two loops over its run of bins and the
        // log2(WORKGROUP) steps of the scan.
        let bins = bins_per_side * bins_per_side;
        let run = bins.div_ceil(WORKGROUP);
        assert!(2 * (run + 1) + WORKGROUP.ilog2() + LOOP_SLACK < LLVMPIPE_LOOP_LIMIT);
        // The bin state holds BIN_ARRAYS arrays of every bin after its header, within u32
        // words.
        assert!(
            u64::from(BIN_HEADER) + u64::from(BIN_ARRAYS) * u64::from(bins) < u64::from(u32::MAX)
        );
    }

    #[test]
    fn every_raster_pass_visits_one_tile_of_the_box() {
        // The passes take their triangle and tile from `raster_job` (common.wgsl), which
        // cuts the box of the triangle's setups into the dispatch's tile; every sample loop
        // runs over one setup's part of that tile (`job_box`), none over a whole box.
        let (_, common) = SHADERS[0];
        assert_eq!(
            common.matches("sample_box(").count(),
            2,
            "definition and kept_box"
        );
        assert!(common.contains("job.tile = tile_box(bb, gid.z);"));
        for (file, text) in &SHADERS[1..3] {
            assert!(
                text.contains("raster_job(gid, groups)"),
                "{file}: no raster pass"
            );
            // Both classes of bins, each on its own entry points.
            assert!(
                text.contains("bin_job(wid, groups, false)")
                    && text.contains("bin_job(wid, groups, true)"),
                "{file}: no binned raster pass of each class"
            );
            // The binned passes take an entry's whole box only met with the job's bin.
            assert_eq!(
                text.matches("sample_box(").count(),
                text.matches("box_meet(sample_box(s), job.area)").count()
                    + text.matches("bins_of(sample_box(s))").count(),
                "{file}: a raster pass takes a whole sample box"
            );
            // An entry's own loop, or the loop of a shared entry (one sample per cell).
            let loops = text.matches("for (var j = bb.y; j <= bb.w; j++)").count()
                + text
                    .matches("for (var j = bb.y + cell.y; j <= bb.w; j += i32(PIXEL_TILE))")
                    .count();
            assert!(loops > 0, "{file}: no sample loop");
            assert_eq!(
                text.matches("let bb = job_box(job, k);").count()
                    + text
                        .matches("let bb = box_meet(sample_box(s), job.area);")
                        .count(),
                loops,
                "{file}: every sample loop visits one setup's part of the tile or bin"
            );
            assert_eq!(text.matches("for (var j").count(), loops, "{file}");
        }
        assert!(preamble().contains(&format!("const RASTER_TILE: i32 = {RASTER_TILE}i;")));
    }

    /// The table in the module docs, as (WGSL function, Rust functions).
    fn documented_mirrors() -> Vec<(String, String)> {
        let mut rows = Vec::new();
        for line in include_str!("wgsl.rs").lines() {
            let Some(row) = line.strip_prefix("//! | `") else {
                continue;
            };
            let mut cells = row.split(" | ");
            let (Some(wgsl), Some(rust)) = (cells.next(), cells.next()) else {
                continue;
            };
            let rust = rust.trim_end_matches(" |").replace('`', "");
            for name in wgsl.split(", ") {
                rows.push((name.trim_matches('`').to_owned(), rust.clone()));
            }
        }
        rows
    }

    #[test]
    fn every_wgsl_function_names_its_rust_mirror_as_the_docs_do() {
        let documented = documented_mirrors();
        assert!(documented.len() > 10, "{documented:?}");
        let mut tagged = Vec::new();
        for (file, text) in SHADERS {
            for (name, tag) in tagged_functions(text) {
                assert!(
                    !tag.is_empty(),
                    "{file}: fn {name} has no mirrors/gpu only tag"
                );
                if let Some(rust) = tag.strip_prefix("mirrors:") {
                    tagged.push((name, rust.to_owned()));
                }
            }
        }
        tagged.sort();
        let mut documented = documented;
        documented.sort();
        assert_eq!(
            tagged, documented,
            "shader tags vs the table in src/raster/wgsl.rs"
        );
        // Each named Rust function exists.
        let sources = [
            include_str!("rules.rs"),
            include_str!("shade.rs"),
            include_str!("cpu.rs"),
            include_str!("validate.rs"),
        ];
        for (_, rust) in &tagged {
            for path in rust.split(", ") {
                let f = path.rsplit("::").next().unwrap_or(path);
                assert!(
                    sources.iter().any(|s| s.contains(&format!("pub fn {f}("))),
                    "{path} is not a public function of the raster stage"
                );
            }
        }
    }
}
