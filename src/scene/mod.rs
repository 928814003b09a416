//! The rig document: the plain data of a loaded glTF file, what [`crate::import`] produces
//! and everything else consumes (nodes, scenes, skins, meshes, materials, images, cameras
//! and clips), plus the one instance list ([`Instance`], [`Rig::instances`]) that the CPU
//! poser, the GPU skinner and the draw-item builders all walk. No `gltf` types appear here.
//!
//! Conventions: nodes are ordered parent before child (`nodes[i].parent < i`), every index
//! below is into this rig's own arrays, and `gltf_index` keeps the file's numbering for
//! messages and output.

use glam::{Mat4, Quat, Vec2, Vec3, Vec4};

mod error;
mod instances;

pub use error::SceneError;
pub use instances::Instance;

/// A node's local transform as translation, rotation, scale: `M = T · R · S`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trs {
    /// Translation.
    pub translation: Vec3,
    /// Unit rotation quaternion.
    pub rotation: Quat,
    /// Non-uniform scale.
    pub scale: Vec3,
}

impl Default for Trs {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Trs {
    /// The identity transform.
    pub const IDENTITY: Self = Self {
        translation: Vec3::ZERO,
        rotation: Quat::IDENTITY,
        scale: Vec3::ONE,
    };

    /// `T · R · S` as a matrix.
    #[inline]
    #[must_use]
    pub fn to_mat4(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }
}

/// One node of the hierarchy. `Node::default()` is an unnamed root at rest (identity)
/// carrying nothing.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Node {
    /// The node's name in the file, if any.
    pub name: Option<String>,
    /// The node's index in the glTF file.
    pub gltf_index: usize,
    /// Parent node (always a smaller index), or `None` for a root.
    pub parent: Option<usize>,
    /// Child nodes.
    pub children: Vec<usize>,
    /// Rest (bind-time) local transform; animation channels replace its components.
    pub rest: Trs,
    /// Set when the file gave a matrix that is not exactly `T · R · S` (shear): used as the
    /// local transform as long as no channel animates the node.
    pub rest_matrix: Option<Mat4>,
    /// Mesh instanced at this node.
    pub mesh: Option<usize>,
    /// Skin binding that mesh.
    pub skin: Option<usize>,
    /// Camera at this node.
    pub camera: Option<usize>,
    /// Morph weights of this node's instance of its mesh, overriding the mesh defaults.
    pub weights: Option<Vec<f32>>,
    /// `EXT_mesh_gpu_instancing` on a node whose mesh is skinned: one instance transform
    /// (`T · R · S`) per copy, each drawn in the node's frame (see
    /// [`Instance::copy_matrix`](crate::scene::Instance::copy_matrix)). Empty when the
    /// node is not instanced; the importer expands instances of unskinned meshes into
    /// child nodes instead, so this is set only where a skin is involved.
    pub gpu_instances: Vec<Mat4>,
}

/// A scene: a set of root nodes.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Scene {
    /// Name in the file.
    pub name: Option<String>,
    /// Root nodes of the scene (rig indices).
    pub roots: Vec<usize>,
}

/// A skin: joints and their inverse bind matrices.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Skin {
    /// Name in the file.
    pub name: Option<String>,
    /// Joint nodes (rig indices), in the order `JOINTS_n` refers to them.
    pub joints: Vec<usize>,
    /// One inverse bind matrix per joint (identity where the file gives none).
    pub inverse_bind: Vec<Mat4>,
    /// The optional skeleton root node.
    pub skeleton: Option<usize>,
}

/// Primitive topology as the file gave it. Strips and fans are converted to triangle lists
/// on import; points and lines are kept but not rendered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Topology {
    /// Triangle list (also strips and fans after conversion).
    Triangles,
    /// Points, kept for vertex output but not rendered.
    Points,
    /// Lines, line loops and line strips, kept for vertex output but not rendered.
    Lines,
}

/// Per-vertex joint influences, up to 8 (`JOINTS_0/1`, `WEIGHTS_0/1`). Unused slots have
/// weight 0 and joint 0.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Influences {
    /// Joint indices into the skin's joint list.
    pub joints: Vec<[u16; 8]>,
    /// Weights as stored (decoded from normalised integers); skinning renormalises.
    pub weights: Vec<[f32; 8]>,
    /// 4 when only set 0 exists, 8 with set 1.
    pub count: usize,
}

/// A morph target's deltas.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct MorphTarget {
    /// Position deltas, one per vertex.
    pub positions: Option<Vec<Vec3>>,
    /// Normal deltas, one per vertex.
    pub normals: Option<Vec<Vec3>>,
    /// Tangent deltas (xyz; the handedness does not morph), one per vertex. Kept only
    /// where [`Primitive::tangents`] is.
    pub tangents: Option<Vec<Vec3>>,
}

/// One mesh primitive with its vertex data.
#[derive(Clone, Debug, PartialEq)]
pub struct Primitive {
    /// Topology.
    pub topology: Topology,
    /// `POSITION`.
    pub positions: Vec<Vec3>,
    /// `NORMAL`, if present.
    pub normals: Option<Vec<Vec3>>,
    /// `TANGENT` (xyz, w = ±1 the bitangent's handedness), only for a primitive whose
    /// material has a normal texture (no other shading reads it): the file's, or generated
    /// with MikkTSpace on import when the file has none.
    pub tangents: Option<Vec<Vec4>>,
    /// `TEXCOORD_0`, if present.
    pub uvs: Option<Vec<Vec2>>,
    /// `TEXCOORD_1`, if present (a texture whose `texCoord` is 1 reads it).
    pub uvs1: Option<Vec<Vec2>>,
    /// `COLOR_0` as linear RGBA, if present.
    pub colors: Option<Vec<Vec4>>,
    /// Joint influences, if skinned.
    pub influences: Option<Influences>,
    /// Vertex indices: 3 per triangle for [`Topology::Triangles`] (generated when the file
    /// has none), else the file's indices or `0..n`.
    pub indices: Vec<u32>,
    /// Morph targets.
    pub targets: Vec<MorphTarget>,
    /// Material, or `None` for the glTF default material.
    pub material: Option<usize>,
}

impl Default for Primitive {
    /// An empty triangle list with the default material.
    fn default() -> Self {
        Self {
            topology: Topology::Triangles,
            positions: Vec::new(),
            normals: None,
            tangents: None,
            uvs: None,
            uvs1: None,
            colors: None,
            influences: None,
            indices: Vec::new(),
            targets: Vec::new(),
            material: None,
        }
    }
}

impl Primitive {
    /// Number of vertices.
    #[must_use]
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Number of triangles (0 for points and lines).
    #[must_use]
    pub fn triangle_count(&self) -> usize {
        match self.topology {
            Topology::Triangles => self.indices.len() / 3,
            _ => 0,
        }
    }
}

/// A mesh: primitives and default morph weights.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Mesh {
    /// Name in the file.
    pub name: Option<String>,
    /// Primitives.
    pub primitives: Vec<Primitive>,
    /// Default morph target weights (zeros when the file gives none).
    pub weights: Vec<f32>,
}

/// Texture wrap mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Wrap {
    /// Repeat (glTF default).
    #[default]
    Repeat,
    /// Mirrored repeat.
    MirroredRepeat,
    /// Clamp to edge.
    ClampToEdge,
}

/// Texture magnification filter (glTF `magFilter`; also the filter of a minification
/// filter's level).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Filter {
    /// Bilinear (rigblend's default when the sampler gives none).
    #[default]
    Linear,
    /// Nearest texel.
    Nearest,
}

/// Texture minification filter (glTF `minFilter`): the filter within a mip level and how
/// levels are chosen (see `docs/render-spec.md`, "Level of detail").
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum MinFilter {
    /// `NEAREST`: nearest texel of level 0.
    Nearest,
    /// `LINEAR`: bilinear in level 0.
    Linear,
    /// `NEAREST_MIPMAP_NEAREST`: nearest texel of the nearest level.
    NearestMipmapNearest,
    /// `LINEAR_MIPMAP_NEAREST`: bilinear in the nearest level.
    LinearMipmapNearest,
    /// `NEAREST_MIPMAP_LINEAR`: nearest texel in the two nearest levels, blended.
    NearestMipmapLinear,
    /// `LINEAR_MIPMAP_LINEAR`: trilinear (rigblend's default when the sampler gives none).
    #[default]
    LinearMipmapLinear,
}

impl MinFilter {
    /// The filter within one level.
    #[must_use]
    pub fn level_filter(self) -> Filter {
        match self {
            Self::Nearest | Self::NearestMipmapNearest | Self::NearestMipmapLinear => {
                Filter::Nearest
            }
            Self::Linear | Self::LinearMipmapNearest | Self::LinearMipmapLinear => Filter::Linear,
        }
    }

    /// Whether levels above 0 are used.
    #[must_use]
    pub fn uses_mipmaps(self) -> bool {
        !matches!(self, Self::Nearest | Self::Linear)
    }

    /// Whether two levels are blended.
    #[must_use]
    pub fn blends_levels(self) -> bool {
        matches!(self, Self::NearestMipmapLinear | Self::LinearMipmapLinear)
    }
}

/// An affine texture-coordinate transform (`KHR_texture_transform`), stored as the 2×3
/// matrix `T · R · S` computed once at load:
/// `u' = (m[0] u + m[2] v) + m[4]`, `v' = (m[1] u + m[3] v) + m[5]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvTransform {
    /// Column-major 2×3 matrix: columns `(m[0], m[1])`, `(m[2], m[3])`, translation
    /// `(m[4], m[5])`.
    pub m: [f32; 6],
}

impl UvTransform {
    /// The identity.
    pub const IDENTITY: Self = Self {
        m: [1.0, 0.0, 0.0, 1.0, 0.0, 0.0],
    };

    /// The extension's `offset`, `rotation` (radians) and `scale`:
    /// `T(offset) · R(rotation) · S(scale)` with `R = [[cos, sin], [−sin, cos]]` (rows), as
    /// the extension defines it.
    #[must_use]
    pub fn from_offset_rotation_scale(offset: [f32; 2], rotation: f32, scale: [f32; 2]) -> Self {
        let (s, c) = rotation.sin_cos();
        Self {
            m: [
                c * scale[0],
                -s * scale[0],
                s * scale[1],
                c * scale[1],
                offset[0],
                offset[1],
            ],
        }
    }

    /// Applies the transform in the render spec's operation order.
    #[inline]
    #[must_use]
    pub fn apply(&self, uv: Vec2) -> Vec2 {
        let m = &self.m;
        Vec2::new(
            (m[0] * uv.x + m[2] * uv.y) + m[4],
            (m[1] * uv.x + m[3] * uv.y) + m[5],
        )
    }
}

impl Default for UvTransform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

/// A texture reference of a material.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureRef {
    /// Index into [`Rig::images`].
    pub image: usize,
    /// Which `TEXCOORD_n` set: 0 or 1 (the importer warns about higher sets and reads 0),
    /// after any `KHR_texture_transform` override.
    pub texcoord: u32,
    /// Wrap in u.
    pub wrap_u: Wrap,
    /// Wrap in v.
    pub wrap_v: Wrap,
    /// Magnification filter.
    pub filter: Filter,
    /// Minification filter.
    pub min_filter: MinFilter,
    /// Texture-coordinate transform (identity without `KHR_texture_transform`).
    pub transform: UvTransform,
}

/// Alpha mode of a material.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum AlphaMode {
    /// Fully opaque.
    #[default]
    Opaque,
    /// Alpha test against the cutoff: samples whose alpha is below it are not covered.
    Mask(f32),
    /// Alpha blending: depth-peeled layers composited front to back (render spec, "Alpha").
    Blend,
}

/// The subset of a glTF material the renderer uses.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Name in the file.
    pub name: Option<String>,
    /// Linear RGBA base colour factor.
    pub base_color_factor: Vec4,
    /// Base colour texture (sRGB-encoded).
    pub base_color_texture: Option<TextureRef>,
    /// Double-sided: no back-face culling, normals flipped on back faces.
    pub double_sided: bool,
    /// Alpha mode.
    pub alpha_mode: AlphaMode,
    /// Linear emissive factor (`emissiveFactor`), already multiplied by
    /// `KHR_materials_emissive_strength`'s `emissiveStrength`.
    pub emissive_factor: Vec3,
    /// Emissive texture (sRGB-encoded).
    pub emissive_texture: Option<TextureRef>,
    /// `metallicFactor`.
    pub metallic_factor: f32,
    /// `roughnessFactor`.
    pub roughness_factor: f32,
    /// Metallic (blue) and roughness (green) texture, linear.
    pub metallic_roughness_texture: Option<TextureRef>,
    /// Occlusion texture (red channel), linear.
    pub occlusion_texture: Option<TextureRef>,
    /// The occlusion texture's `strength`.
    pub occlusion_strength: f32,
    /// Tangent-space normal texture (linear, xyz = 2 · rgb − 1).
    pub normal_texture: Option<TextureRef>,
    /// The normal texture's `scale` (of the map's x and y).
    pub normal_scale: f32,
    /// `KHR_materials_unlit`: the base colour is the output colour.
    pub unlit: bool,
}

impl Material {
    /// The glTF default material: white, single-sided, opaque, fully metallic and rough,
    /// no emission.
    pub const GLTF_DEFAULT: Material = Material {
        name: None,
        base_color_factor: Vec4::ONE,
        base_color_texture: None,
        double_sided: false,
        alpha_mode: AlphaMode::Opaque,
        emissive_factor: Vec3::ZERO,
        emissive_texture: None,
        metallic_factor: 1.0,
        roughness_factor: 1.0,
        metallic_roughness_texture: None,
        occlusion_texture: None,
        occlusion_strength: 1.0,
        normal_texture: None,
        normal_scale: 1.0,
        unlit: false,
    };
}

impl Default for Material {
    /// [`Material::GLTF_DEFAULT`].
    fn default() -> Self {
        Self::GLTF_DEFAULT
    }
}

/// A decoded image, RGBA8, rows top to bottom, as stored (sRGB-encoded colour).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Image {
    /// Name or URI in the file.
    pub name: Option<String>,
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 4` bytes.
    pub rgba8: Vec<u8>,
    /// Mip levels 1, 2, … down to 1 × 1 ([`Image::build_mips`]); empty when not built, and
    /// then minification samples level 0 only.
    pub mips: Vec<MipLevel>,
}

/// One reduced level of an [`Image`]: sRGB RGBA8, rows top to bottom.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct MipLevel {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 4` bytes.
    pub rgba8: Vec<u8>,
}

impl Image {
    /// Builds [`Image::mips`] (the render spec's mip rule): level `k + 1` is
    /// `max(1, w / 2) × max(1, h / 2)`, texel `(x, y)` the average of the linear values of
    /// level `k`'s texels `(2x + dx, 2y + dy)`, `dx, dy ∈ {0, 1}`, each index clamped to
    /// the level, colour decoded and re-encoded with the exact sRGB functions (f64), alpha
    /// averaged as bytes, each rounded to the nearest byte.
    pub fn build_mips(&mut self) {
        self.mips.clear();
        let expected = self.width as usize * self.height as usize * 4;
        if self.width == 0 || self.height == 0 || self.rgba8.len() != expected {
            return;
        }
        let decode: Vec<f64> = (0..=255u8)
            .map(|b| crate::raster::srgb::decode(f64::from(b) / 255.0))
            .collect();
        let mut level = halve(&self.rgba8, self.width, self.height, &decode);
        while let Some(next) = level {
            let smaller = halve(&next.rgba8, next.width, next.height, &decode);
            self.mips.push(next);
            level = smaller;
        }
    }
}

/// The next mip level of a `w × h` RGBA8 level, or `None` when it is 1 × 1.
fn halve(src: &[u8], w: u32, h: u32, decode: &[f64]) -> Option<MipLevel> {
    if w <= 1 && h <= 1 {
        return None;
    }
    let nw = (w / 2).max(1);
    let nh = (h / 2).max(1);
    let mut out = Vec::with_capacity(nw as usize * nh as usize * 4);
    for y in 0..nh {
        for x in 0..nw {
            let mut linear = [0.0f64; 3];
            let mut alpha = 0u32;
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                let sx = (2 * x + dx).min(w - 1) as usize;
                let sy = (2 * y + dy).min(h - 1) as usize;
                let at = (sy * w as usize + sx) * 4;
                for (c, l) in linear.iter_mut().enumerate() {
                    *l += decode[src[at + c] as usize];
                }
                alpha += u32::from(src[at + 3]);
            }
            for l in linear {
                let e = crate::raster::srgb::encode(l / 4.0);
                // Within [0, 255.5]: the cast does not saturate.
                out.push((e * 255.0 + 0.5).floor() as u8);
            }
            out.push(((alpha + 2) / 4) as u8);
        }
    }
    Some(MipLevel {
        width: nw,
        height: nh,
        rgba8: out,
    })
}

/// Which property a channel animates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Property {
    /// Translation (3 components).
    Translation,
    /// Rotation quaternion (4 components, stored x, y, z, w as glTF does).
    Rotation,
    /// Scale (3 components).
    Scale,
    /// Morph target weights (one per target).
    Weights,
}

/// Keyframe interpolation as the file specifies it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    /// Hold the previous keyframe.
    Step,
    /// Lerp (slerp for rotations).
    Linear,
    /// Cubic Hermite spline; values are stored as (in-tangent, value, out-tangent) triples.
    CubicSpline,
}

/// One animation channel.
#[derive(Clone, Debug, PartialEq)]
pub struct Channel {
    /// Target node (rig index).
    pub node: usize,
    /// Target property.
    pub property: Property,
    /// Interpolation.
    pub interpolation: Interpolation,
    /// Keyframe times in seconds, strictly increasing, finite.
    pub times: Vec<f32>,
    /// Flat keyframe values: `times.len() * components` numbers, or three times that for
    /// [`Interpolation::CubicSpline`] (in-tangent, value, out-tangent per keyframe).
    pub values: Vec<f32>,
    /// Numbers per value: 3, 4 (rotation) or the number of morph targets.
    pub components: usize,
}

/// An animation clip.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Clip {
    /// Name in the file.
    pub name: Option<String>,
    /// Channels.
    pub channels: Vec<Channel>,
    /// Earliest keyframe time over all channels (0 for an empty clip).
    pub start: f32,
    /// Latest keyframe time over all channels (0 for an empty clip).
    pub end: f32,
}

impl Clip {
    /// `end − start`.
    #[must_use]
    pub fn duration(&self) -> f32 {
        self.end - self.start
    }
}

/// A glTF camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Camera {
    /// Perspective projection.
    Perspective {
        /// Vertical field of view in radians.
        yfov: f32,
        /// Aspect ratio, if given.
        aspect: Option<f32>,
        /// Near plane.
        znear: f32,
        /// Far plane, or `None` for infinite.
        zfar: Option<f32>,
    },
    /// Orthographic projection.
    Orthographic {
        /// Half width.
        xmag: f32,
        /// Half height.
        ymag: f32,
        /// Near plane.
        znear: f32,
        /// Far plane.
        zfar: f32,
    },
}

/// Everything rigblend needs from a glTF file.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Rig {
    /// Nodes, parent before child.
    pub nodes: Vec<Node>,
    /// Scenes.
    pub scenes: Vec<Scene>,
    /// The default scene (the file's `scene`, else 0 when scenes exist).
    pub default_scene: Option<usize>,
    /// Skins.
    pub skins: Vec<Skin>,
    /// Meshes.
    pub meshes: Vec<Mesh>,
    /// Materials.
    pub materials: Vec<Material>,
    /// Decoded images.
    pub images: Vec<Image>,
    /// Animation clips.
    pub clips: Vec<Clip>,
    /// Cameras.
    pub cameras: Vec<Camera>,
}

impl Rig {
    /// The rest pose: every node's rest TRS.
    #[must_use]
    pub fn rest_pose(&self) -> Vec<Trs> {
        self.nodes.iter().map(|n| n.rest).collect()
    }

    /// Finds a clip by name, or by index when `key` is a number.
    #[must_use]
    pub fn find_clip(&self, key: &str) -> Option<usize> {
        if let Some(i) = self
            .clips
            .iter()
            .position(|c| c.name.as_deref() == Some(key))
        {
            return Some(i);
        }
        key.parse::<usize>().ok().filter(|&i| i < self.clips.len())
    }

    /// Makes `scene` the default scene, the one that every consumer (instance list, poser,
    /// skinner, glTF camera lookup, framing) uses: this is how another scene than the
    /// file's `scene` is rendered.
    ///
    /// # Errors
    /// [`SceneError::SceneOutOfRange`] when the rig has no such scene.
    pub fn select_scene(&mut self, scene: usize) -> Result<(), SceneError> {
        if scene >= self.scenes.len() {
            return Err(SceneError::SceneOutOfRange {
                scene,
                scene_count: self.scenes.len(),
            });
        }
        self.default_scene = Some(scene);
        Ok(())
    }

    /// Nodes of the default scene (all nodes reachable from its roots), in rig order; all
    /// nodes when the file has no scene.
    #[must_use]
    pub fn scene_nodes(&self) -> Vec<usize> {
        let in_scene = self.default_scene_membership();
        (0..self.nodes.len()).filter(|&i| in_scene[i]).collect()
    }

    /// Which nodes belong to the default scene (one flag per node): those reachable from
    /// its roots, or every node when the file has no scene.
    #[must_use]
    pub fn default_scene_membership(&self) -> Vec<bool> {
        match self.default_scene.and_then(|s| self.scenes.get(s)) {
            Some(scene) => self.scene_membership(scene),
            None => vec![true; self.nodes.len()],
        }
    }

    /// Which nodes belong to `scene` (one flag per node): every node reachable from its
    /// roots through `children`. Out-of-range indices are ignored, and each node is visited
    /// once, so a malformed hierarchy cannot make this loop.
    #[must_use]
    pub fn scene_membership(&self, scene: &Scene) -> Vec<bool> {
        let mut in_scene = vec![false; self.nodes.len()];
        let mut stack: Vec<usize> = scene.roots.clone();
        while let Some(n) = stack.pop() {
            if n < in_scene.len() && !in_scene[n] {
                in_scene[n] = true;
                stack.extend(self.nodes[n].children.iter().copied());
            }
        }
        in_scene
    }
}
