//! Rendering cost of one frame on the CPU path: a synthetic 50k-triangle textured sphere
//! (needs nothing else) and the Fox sample model at its bind pose, 512 × 512, ssaa 1 and 2.
//!
//! Fox is read here with the `gltf` crate directly and placed by its node world matrices
//! (bind-pose vertices, no skinning): this measures raster and shading, not the importer or
//! the skinner. When `../shared/gltf` is absent the Fox benchmarks are skipped with a note.

// `criterion_group!` generates an undocumented public function.
#![allow(missing_docs)]

use std::path::Path;

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use glam::{Mat4, Vec2, Vec3, Vec4};
use rigblend::anim::{Filter, Image, Material, TextureRef, Wrap};
use rigblend::render::{
    Aabb, Background, Camera, CpuRenderer, DrawItem, FrameSettings, Framing, RenderOutput,
};

/// Owned geometry of one draw item.
struct Mesh {
    positions: Vec<Vec3>,
    normals: Option<Vec<Vec3>>,
    uvs: Option<Vec<Vec2>>,
    indices: Vec<u32>,
    material: Material,
    texture: Option<Image>,
}

impl Mesh {
    fn item(&self) -> DrawItem<'_> {
        DrawItem {
            positions: &self.positions,
            normals: self.normals.as_deref(),
            uvs: self.uvs.as_deref(),
            colors: None,
            indices: &self.indices,
            material: &self.material,
            texture: self.texture.as_ref(),
            flip_winding: false,
        }
    }
}

/// A UV sphere of `2 * stacks * slices` triangles with a checker texture.
fn sphere(stacks: u32, slices: u32) -> Mesh {
    let mut positions = Vec::new();
    let mut uvs = Vec::new();
    for i in 0..=stacks {
        let v = i as f32 / stacks as f32;
        let theta = v * std::f32::consts::PI;
        for j in 0..=slices {
            let u = j as f32 / slices as f32;
            let phi = u * std::f32::consts::TAU;
            positions.push(Vec3::new(
                theta.sin() * phi.sin(),
                theta.cos(),
                theta.sin() * phi.cos(),
            ));
            uvs.push(Vec2::new(u * 8.0, v * 4.0));
        }
    }
    let row = slices + 1;
    let mut indices = Vec::new();
    for i in 0..stacks {
        for j in 0..slices {
            let a = i * row + j;
            let b = a + row;
            // Counter-clockwise seen from outside.
            indices.extend_from_slice(&[a, b, a + 1, a + 1, b, b + 1]);
        }
    }
    let size = 64u32;
    let mut rgba8 = Vec::new();
    for y in 0..size {
        for x in 0..size {
            let on = (x / 8 + y / 8) % 2 == 0;
            rgba8.extend_from_slice(if on {
                &[230, 180, 60, 255]
            } else {
                &[40, 90, 160, 255]
            });
        }
    }
    Mesh {
        normals: Some(positions.clone()),
        positions,
        uvs: Some(uvs),
        indices,
        material: Material {
            base_color_texture: Some(TextureRef {
                image: 0,
                texcoord: 0,
                wrap_u: Wrap::Repeat,
                wrap_v: Wrap::Repeat,
                filter: Filter::Linear,
            }),
            ..Material::default()
        },
        texture: Some(Image {
            name: None,
            width: size,
            height: size,
            rgba8,
        }),
    }
}

fn wrap(mode: gltf::texture::WrappingMode) -> Wrap {
    match mode {
        gltf::texture::WrappingMode::ClampToEdge => Wrap::ClampToEdge,
        gltf::texture::WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
        gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
    }
}

fn rgba8(image: &gltf::image::Data) -> Option<Image> {
    use gltf::image::Format;
    let rgba8 = match image.format {
        Format::R8G8B8A8 => image.pixels.clone(),
        Format::R8G8B8 => image
            .pixels
            .chunks_exact(3)
            .flat_map(|p| [p[0], p[1], p[2], 255])
            .collect(),
        _ => return None,
    };
    Some(Image {
        name: None,
        width: image.width,
        height: image.height,
        rgba8,
    })
}

/// Every triangle primitive of the default scene, bind-pose positions through the node
/// world matrix.
fn load_bind_pose(path: &Path) -> Result<Vec<Mesh>, gltf::Error> {
    let (doc, buffers, images) = gltf::import(path)?;
    let mut meshes = Vec::new();
    let mut stack: Vec<(gltf::Node, Mat4)> = doc
        .default_scene()
        .or_else(|| doc.scenes().next())
        .map(|s| s.nodes().map(|n| (n, Mat4::IDENTITY)).collect())
        .unwrap_or_default();
    while let Some((node, parent)) = stack.pop() {
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        stack.extend(node.children().map(|c| (c, world)));
        let Some(mesh) = node.mesh() else { continue };
        for primitive in mesh.primitives() {
            if primitive.mode() != gltf::mesh::Mode::Triangles {
                continue;
            }
            let reader = primitive.reader(|b| Some(&buffers[b.index()].0[..]));
            let Some(positions) = reader.read_positions() else {
                continue;
            };
            let positions: Vec<Vec3> = positions
                .map(|p| world.transform_point3(Vec3::from(p)))
                .collect();
            let normal_matrix = world.inverse().transpose();
            let normals = reader.read_normals().map(|n| {
                n.map(|n| normal_matrix.transform_vector3(Vec3::from(n)))
                    .collect()
            });
            let uvs = reader
                .read_tex_coords(0)
                .map(|t| t.into_f32().map(Vec2::from).collect());
            let indices = match reader.read_indices() {
                Some(i) => i.into_u32().collect(),
                None => (0..positions.len() as u32).collect(),
            };
            let pbr = primitive.material().pbr_metallic_roughness();
            let (texture_ref, texture) = match pbr.base_color_texture() {
                Some(info) => {
                    let sampler = info.texture().sampler();
                    let image = info.texture().source().index();
                    (
                        Some(TextureRef {
                            image,
                            texcoord: 0,
                            wrap_u: wrap(sampler.wrap_s()),
                            wrap_v: wrap(sampler.wrap_t()),
                            filter: Filter::Linear,
                        }),
                        images.get(image).and_then(rgba8),
                    )
                }
                None => (None, None),
            };
            meshes.push(Mesh {
                positions,
                normals,
                uvs,
                indices,
                material: Material {
                    base_color_factor: Vec4::from(pbr.base_color_factor()),
                    base_color_texture: texture_ref,
                    double_sided: primitive.material().double_sided(),
                    ..Material::default()
                },
                texture,
            });
        }
    }
    Ok(meshes)
}

fn bench_scene(c: &mut Criterion, name: &str, meshes: &[Mesh]) {
    let items: Vec<DrawItem> = meshes.iter().map(Mesh::item).collect();
    let bounds = meshes
        .iter()
        .map(|m| Aabb::from_points(&m.positions))
        .fold(Aabb::EMPTY, Aabb::union);
    let camera = Camera::frame(&bounds, &Framing::default(), 512, 512).expect("framable");
    let view = camera.view(512, 512).expect("valid camera");
    let triangles: usize = meshes.iter().map(|m| m.indices.len() / 3).sum();
    let mut renderer = CpuRenderer::new();
    let mut out = RenderOutput::default();
    for ssaa in [1, 2] {
        let settings = FrameSettings {
            width: 512,
            height: 512,
            ssaa,
            background: Background::default(),
        };
        c.bench_function(
            &format!("render/{name}_{triangles}tris/512_ssaa{ssaa}"),
            |b| {
                b.iter(|| {
                    renderer
                        .render(black_box(&items), &view, &settings, &mut out)
                        .expect("valid frame");
                    black_box(&out.rgba8);
                });
            },
        );
    }
}

fn render_benches(c: &mut Criterion) {
    bench_scene(c, "sphere", &[sphere(100, 250)]);
    let fox = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/gltf/samples/Fox/glTF-Binary/Fox.glb");
    if !fox.exists() {
        eprintln!("skipping the Fox benchmarks: {} not found", fox.display());
        return;
    }
    match load_bind_pose(&fox) {
        Ok(meshes) => bench_scene(c, "fox", &meshes),
        Err(e) => eprintln!("skipping the Fox benchmarks: {e}"),
    }
}

criterion_group!(benches, render_benches);
criterion_main!(benches);
