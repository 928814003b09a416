//! The deterministic CPU renderer: camera, fixed-point raster, shading, image encoding.
//!
//! The public frame types of this module ([`DrawItem`], [`View`], [`FrameSettings`],
//! [`Background`], [`RenderOutput`]) are shared with the GPU path in [`crate::gpu`], which
//! implements the same rules.

use glam::{Mat4, Vec2, Vec3, Vec4};

use crate::anim::{Image, Material};

pub mod srgb;

/// One drawable triangle list of a frame: world-space vertices plus what shading needs.
///
/// All per-vertex slices that are present have `positions.len()` entries; `indices` has 3
/// entries per triangle, each below `positions.len()`.
#[derive(Clone, Copy, Debug)]
pub struct DrawItem<'a> {
    /// World-space positions.
    pub positions: &'a [Vec3],
    /// World-space normals (need not be unit length); without them shading uses the face
    /// normal.
    pub normals: Option<&'a [Vec3]>,
    /// `TEXCOORD_0`.
    pub uvs: Option<&'a [Vec2]>,
    /// Linear RGBA vertex colours (`COLOR_0`).
    pub colors: Option<&'a [Vec4]>,
    /// Triangle list, 3 indices per triangle.
    pub indices: &'a [u32],
    /// Material: base colour factor, sampler of the base colour texture, double-sided flag.
    pub material: &'a Material,
    /// The base colour texture's image (sRGB bytes), sampled as `material`'s
    /// `base_color_texture` says.
    pub texture: Option<&'a Image>,
    /// Reverses which winding is front-facing (an unskinned mesh whose node world matrix
    /// has a negative determinant).
    pub flip_winding: bool,
}

/// What samples that no triangle covers show.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Background {
    /// An opaque colour, linear RGBA (alpha is ignored: the output alpha is 255).
    Opaque(Vec4),
    /// Transparent: alpha is the covered fraction of each pixel.
    Transparent,
}

impl Default for Background {
    /// An opaque mid-dark grey (linear 0.2).
    fn default() -> Self {
        Background::Opaque(Vec4::new(0.2, 0.2, 0.2, 1.0))
    }
}

/// Size and antialiasing of one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameSettings {
    /// Output width in pixels.
    pub width: u32,
    /// Output height in pixels.
    pub height: u32,
    /// Supersampling factor per axis: 1, 2 or 4 (`ssaa²` samples per pixel).
    pub ssaa: u32,
    /// Background of uncovered samples.
    pub background: Background,
}

impl Default for FrameSettings {
    /// 512 × 512, 2 × 2 supersampling, the default background.
    fn default() -> Self {
        Self {
            width: 512,
            height: 512,
            ssaa: 2,
            background: Background::default(),
        }
    }
}

impl FrameSettings {
    /// Largest sample-grid side (`width * ssaa`, `height * ssaa`): keeps every fixed-point
    /// product of the raster within i64 (see the module docs).
    pub const MAX_SAMPLE_SIDE: u32 = 16384;

    /// Sample-grid width `W = width * ssaa`.
    #[must_use]
    pub fn sample_width(&self) -> u32 {
        self.width.saturating_mul(self.ssaa)
    }

    /// Sample-grid height `H = height * ssaa`.
    #[must_use]
    pub fn sample_height(&self) -> u32 {
        self.height.saturating_mul(self.ssaa)
    }
}

/// The per-frame camera data both render paths receive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct View {
    /// `perspective_rh(fov_y, W / H, near, far) * look_at_rh(eye, target, up)`, depth range
    /// [0, 1].
    pub view_proj: Mat4,
    /// The two unit light directions (towards the lights) in world space.
    pub light_dirs: [Vec3; 2],
}

/// A rendered frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RenderOutput {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 4` bytes, rows top to bottom, sRGB colour, straight alpha.
    pub rgba8: Vec<u8>,
    /// Sample-level visibility keys (`W * H = width*ssaa × height*ssaa`, rows top to
    /// bottom): `(depth << 32) | triangle_id`, `u64::MAX` = empty.
    pub visibility: Vec<u64>,
}

/// Errors of the render area: bad frame input, camera setup and image encoding.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The frame size or supersampling factor is unusable.
    #[error("invalid frame settings {width}x{height} ssaa {ssaa}: {reason}")]
    InvalidSettings {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
        /// Requested supersampling factor.
        ssaa: u32,
        /// What is wrong.
        reason: &'static str,
    },
    /// A draw item's index list is not a whole number of triangles.
    #[error("draw item {item}: {len} indices is not a multiple of 3")]
    IndexCount {
        /// Draw item.
        item: usize,
        /// Number of indices.
        len: usize,
    },
    /// A draw item's index refers past its vertices.
    #[error("draw item {item}: index {index} at position {position} is out of range for {vertex_count} vertices")]
    IndexOutOfRange {
        /// Draw item.
        item: usize,
        /// Position in the index list.
        position: usize,
        /// The offending index.
        index: u32,
        /// Number of vertices.
        vertex_count: usize,
    },
    /// A per-vertex attribute has the wrong number of entries.
    #[error("draw item {item}: {attribute} has {actual} entries, expected {expected}")]
    AttributeLength {
        /// Draw item.
        item: usize,
        /// Attribute name (`normals`, `uvs`, `colors`).
        attribute: &'static str,
        /// Number of positions.
        expected: usize,
        /// Number of entries given.
        actual: usize,
    },
    /// A texture's pixel data does not match its size.
    #[error("draw item {item}: texture {width}x{height} has {actual} bytes, expected width*height*4 (and a non-zero size)")]
    TextureSize {
        /// Draw item.
        item: usize,
        /// Texture width.
        width: u32,
        /// Texture height.
        height: u32,
        /// Bytes given.
        actual: usize,
    },
    /// More triangles than 32-bit triangle ids can name.
    #[error("frame has {count} triangles, more than the {max} a 32-bit id allows")]
    TooManyTriangles {
        /// Triangles in the frame.
        count: u64,
        /// The limit.
        max: u64,
    },
    /// A camera parameter is unusable.
    #[error("invalid camera: {what} = {value}")]
    InvalidCamera {
        /// Which parameter.
        what: &'static str,
        /// Its value.
        value: f32,
    },
    /// Bounds to frame are empty or not finite.
    #[error("cannot frame the camera: {reason}")]
    InvalidBounds {
        /// What is wrong.
        reason: &'static str,
    },
    /// A glTF camera kind the renderer does not support.
    #[error("unsupported camera: {reason}")]
    UnsupportedCamera {
        /// What is unsupported.
        reason: &'static str,
    },
    /// Two images that must have the same size do not.
    #[error("image size mismatch: {a_width}x{a_height} vs {b_width}x{b_height}")]
    SizeMismatch {
        /// First image width.
        a_width: u32,
        /// First image height.
        a_height: u32,
        /// Second image width.
        b_width: u32,
        /// Second image height.
        b_height: u32,
    },
    /// A frame's pixel buffer does not match its size or the animation's size.
    #[error("frame {index}: {width}x{height} with {bytes} bytes does not fit an animation of {expected_width}x{expected_height}")]
    FrameSize {
        /// Frame number.
        index: usize,
        /// Frame width.
        width: u32,
        /// Frame height.
        height: u32,
        /// Bytes in the frame.
        bytes: usize,
        /// The animation's width.
        expected_width: u32,
        /// The animation's height.
        expected_height: u32,
    },
    /// A frame-sequence pattern has no `%d` / `%0Nd` placeholder.
    #[error("frame pattern {pattern:?} needs one %d or %0Nd placeholder")]
    BadPattern {
        /// The pattern.
        pattern: String,
    },
    /// Frames per second out of range.
    #[error("invalid frame rate {fps}: must be in 1..=1000")]
    InvalidFps {
        /// Requested rate.
        fps: u32,
    },
    /// An animation got a different number of frames than announced.
    #[error("animation announced {expected} frames but got {actual}")]
    FrameCount {
        /// Announced.
        expected: usize,
        /// Written.
        actual: usize,
    },
    /// A file could not be created or written.
    #[error("cannot write {path}: {source}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The PNG/APNG encoder failed.
    #[error("PNG encoding of {path} failed: {source}")]
    Png {
        /// The file.
        path: std::path::PathBuf,
        /// The cause.
        #[source]
        source: png::EncodingError,
    },
    /// The GIF encoder failed.
    #[error("GIF encoding of {path} failed: {source}")]
    Gif {
        /// The file.
        path: std::path::PathBuf,
        /// The cause.
        #[source]
        source: image::ImageError,
    },
}
