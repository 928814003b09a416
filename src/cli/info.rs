//! `rigblend info FILE [--json]`: what a glTF file holds, as rigblend imports it.
//!
//! Text output is for people; `--json` prints one JSON object for scripts. Node, mesh, skin,
//! material and clip indices are the file's own numbering (what glTF tools show).
//!
//! JSON schema (every key always present; `null` where the file has nothing):
//!
//! ```text
//! {
//!   "file": string,
//!   "default_scene": int | null,
//!   "scenes":   [{"index": int, "name": string|null, "roots": [node], "node_count": int}],
//!   "nodes":    [{"index": int, "name": string|null, "parent": node|null,
//!                 "mesh": int|null, "skin": int|null, "camera": int|null,
//!                 "gpu_instances": int  /* only when > 0: EXT_mesh_gpu_instancing copies
//!                                          of a skinned mesh */}],
//!   "skins":    [{"index": int, "name": string|null, "joint_count": int,
//!                 "joints": [string]  /* joint node names, "node N" when unnamed */,
//!                 "skeleton": node|null}],
//!   "meshes":   [{"index": int, "name": string|null, "morph_targets": int,
//!                 "default_weights": [number],
//!                 "primitives": [{"index": int, "topology": "triangles"|"points"|"lines",
//!                                 "vertices": int, "triangles": int,
//!                                 "attributes": [string] /* e.g. "POSITION", "JOINTS_0" */,
//!                                 "influences": 0|4|8, "morph_targets": int,
//!                                 "material": int|null}]}],
//!   "materials":[{"index": int, "name": string|null, "base_color_factor": [r, g, b, a],
//!                 "base_color_texture": image|null, "double_sided": bool,
//!                 "alpha_mode": "OPAQUE"|"MASK"|"BLEND", "alpha_cutoff": number|null}],
//!   "images":   [{"index": int /* rigblend image index */, "name": string|null,
//!                 "width": int, "height": int}],
//!   "clips":    [{"index": int, "name": string|null, "start": number, "end": number,
//!                 "duration": number, "channels": int,
//!                 "interpolations": {"STEP": int, "LINEAR": int, "CUBICSPLINE": int}}],
//!   "cameras":  int,
//!   "warnings": [string]
//! }
//! ```

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use serde::Serialize;

use super::args::LoadArgs;
use rigblend::scene::{AlphaMode, Interpolation, Primitive, Rig, Topology};

/// Arguments of `rigblend info`.
#[derive(clap::Args)]
pub struct InfoArgs {
    /// The .glb or .gltf file.
    pub file: PathBuf,
    /// Print one JSON object instead of text (schema in the module docs).
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub load: LoadArgs,
}

#[derive(Serialize)]
struct Info {
    file: String,
    default_scene: Option<usize>,
    scenes: Vec<SceneInfo>,
    nodes: Vec<NodeInfo>,
    skins: Vec<SkinInfo>,
    meshes: Vec<MeshInfo>,
    materials: Vec<MaterialInfo>,
    images: Vec<ImageInfo>,
    clips: Vec<ClipInfo>,
    cameras: usize,
    warnings: Vec<String>,
}

#[derive(Serialize)]
struct SceneInfo {
    index: usize,
    name: Option<String>,
    roots: Vec<usize>,
    node_count: usize,
}

#[derive(Serialize)]
struct NodeInfo {
    index: usize,
    name: Option<String>,
    parent: Option<usize>,
    mesh: Option<usize>,
    skin: Option<usize>,
    camera: Option<usize>,
    /// `EXT_mesh_gpu_instancing` copies of a skinned mesh (unskinned instances are child
    /// nodes); absent when the node has none.
    #[serde(skip_serializing_if = "is_zero")]
    gpu_instances: usize,
}

#[allow(clippy::trivially_copy_pass_by_ref)] // serde's skip_serializing_if passes a reference
fn is_zero(n: &usize) -> bool {
    *n == 0
}

#[derive(Serialize)]
struct SkinInfo {
    index: usize,
    name: Option<String>,
    joint_count: usize,
    joints: Vec<String>,
    skeleton: Option<usize>,
}

#[derive(Serialize)]
struct MeshInfo {
    index: usize,
    name: Option<String>,
    morph_targets: usize,
    default_weights: Vec<f32>,
    primitives: Vec<PrimitiveInfo>,
}

#[derive(Serialize)]
struct PrimitiveInfo {
    index: usize,
    topology: &'static str,
    vertices: usize,
    triangles: usize,
    attributes: Vec<String>,
    influences: usize,
    morph_targets: usize,
    material: Option<usize>,
}

#[derive(Serialize)]
struct MaterialInfo {
    index: usize,
    name: Option<String>,
    base_color_factor: [f32; 4],
    base_color_texture: Option<usize>,
    double_sided: bool,
    alpha_mode: &'static str,
    alpha_cutoff: Option<f32>,
}

#[derive(Serialize)]
struct ImageInfo {
    index: usize,
    name: Option<String>,
    width: u32,
    height: u32,
}

#[derive(Serialize)]
struct Interpolations {
    #[serde(rename = "STEP")]
    step: usize,
    #[serde(rename = "LINEAR")]
    linear: usize,
    #[serde(rename = "CUBICSPLINE")]
    cubic_spline: usize,
}

#[derive(Serialize)]
struct ClipInfo {
    index: usize,
    name: Option<String>,
    start: f32,
    end: f32,
    duration: f32,
    channels: usize,
    interpolations: Interpolations,
}

fn attributes(p: &Primitive) -> Vec<String> {
    let mut out = Vec::new();
    if !p.positions.is_empty() {
        out.push("POSITION".to_string());
    }
    if p.normals.is_some() {
        out.push("NORMAL".to_string());
    }
    if p.uvs.is_some() {
        out.push("TEXCOORD_0".to_string());
    }
    if p.colors.is_some() {
        out.push("COLOR_0".to_string());
    }
    if let Some(inf) = &p.influences {
        for set in 0..inf.count / 4 {
            out.push(format!("JOINTS_{set}"));
            out.push(format!("WEIGHTS_{set}"));
        }
    }
    out
}

fn describe(file: String, rig: &Rig, warnings: Vec<String>) -> Info {
    // Reports use the file's node numbering.
    let file_index = |n: usize| rig.nodes[n].gltf_index;
    let mut nodes: Vec<NodeInfo> = rig
        .nodes
        .iter()
        .map(|n| NodeInfo {
            index: n.gltf_index,
            name: n.name.clone(),
            parent: n.parent.map(file_index),
            mesh: n.mesh,
            skin: n.skin,
            camera: n.camera,
            gpu_instances: n.gpu_instances.len(),
        })
        .collect();
    nodes.sort_by_key(|n| n.index);
    let scenes = rig
        .scenes
        .iter()
        .enumerate()
        .map(|(index, s)| {
            let mut seen = vec![false; rig.nodes.len()];
            let mut stack = s.roots.clone();
            while let Some(n) = stack.pop() {
                if !std::mem::replace(&mut seen[n], true) {
                    stack.extend(rig.nodes[n].children.iter().copied());
                }
            }
            SceneInfo {
                index,
                name: s.name.clone(),
                roots: s.roots.iter().map(|&r| file_index(r)).collect(),
                node_count: seen.iter().filter(|&&b| b).count(),
            }
        })
        .collect();
    let skins = rig
        .skins
        .iter()
        .enumerate()
        .map(|(index, s)| SkinInfo {
            index,
            name: s.name.clone(),
            joint_count: s.joints.len(),
            joints: s
                .joints
                .iter()
                .map(|&j| {
                    rig.nodes[j]
                        .name
                        .clone()
                        .unwrap_or_else(|| format!("node {}", file_index(j)))
                })
                .collect(),
            skeleton: s.skeleton.map(file_index),
        })
        .collect();
    let meshes = rig
        .meshes
        .iter()
        .enumerate()
        .map(|(index, m)| MeshInfo {
            index,
            name: m.name.clone(),
            morph_targets: m.weights.len(),
            default_weights: m.weights.clone(),
            primitives: m
                .primitives
                .iter()
                .enumerate()
                .map(|(index, p)| PrimitiveInfo {
                    index,
                    topology: match p.topology {
                        Topology::Triangles => "triangles",
                        Topology::Points => "points",
                        Topology::Lines => "lines",
                    },
                    vertices: p.vertex_count(),
                    triangles: p.triangle_count(),
                    attributes: attributes(p),
                    influences: p.influences.as_ref().map_or(0, |i| i.count),
                    morph_targets: p.targets.len(),
                    material: p.material,
                })
                .collect(),
        })
        .collect();
    let materials = rig
        .materials
        .iter()
        .enumerate()
        .map(|(index, m)| MaterialInfo {
            index,
            name: m.name.clone(),
            base_color_factor: m.base_color_factor.to_array(),
            base_color_texture: m.base_color_texture.map(|t| t.image),
            double_sided: m.double_sided,
            alpha_mode: match m.alpha_mode {
                AlphaMode::Opaque => "OPAQUE",
                AlphaMode::Mask(_) => "MASK",
                AlphaMode::Blend => "BLEND",
            },
            alpha_cutoff: match m.alpha_mode {
                AlphaMode::Mask(c) => Some(c),
                _ => None,
            },
        })
        .collect();
    let images = rig
        .images
        .iter()
        .enumerate()
        .map(|(index, i)| ImageInfo {
            index,
            name: i.name.clone(),
            width: i.width,
            height: i.height,
        })
        .collect();
    let clips = rig
        .clips
        .iter()
        .enumerate()
        .map(|(index, c)| {
            let count = |mode| {
                c.channels
                    .iter()
                    .filter(|ch| ch.interpolation == mode)
                    .count()
            };
            ClipInfo {
                index,
                name: c.name.clone(),
                start: c.start,
                end: c.end,
                duration: c.duration(),
                channels: c.channels.len(),
                interpolations: Interpolations {
                    step: count(Interpolation::Step),
                    linear: count(Interpolation::Linear),
                    cubic_spline: count(Interpolation::CubicSpline),
                },
            }
        })
        .collect();
    Info {
        file,
        default_scene: rig.default_scene,
        scenes,
        nodes,
        skins,
        meshes,
        materials,
        images,
        clips,
        cameras: rig.cameras.len(),
        warnings,
    }
}

fn name_or(name: &Option<String>, fallback: &str) -> String {
    name.as_deref()
        .map_or_else(|| fallback.to_string(), |n| format!("{n:?}"))
}

fn print_text(out: &mut impl Write, info: &Info) -> std::io::Result<()> {
    writeln!(out, "{}", info.file)?;
    let default = info
        .default_scene
        .map_or_else(|| "none".to_string(), |s| s.to_string());
    writeln!(out, "scenes: {} (default {default})", info.scenes.len())?;
    for s in &info.scenes {
        writeln!(
            out,
            "  scene {} {}: roots {:?}, {} nodes",
            s.index,
            name_or(&s.name, "(unnamed)"),
            s.roots,
            s.node_count
        )?;
    }
    writeln!(out, "nodes: {}", info.nodes.len())?;
    writeln!(out, "skins: {}", info.skins.len())?;
    for s in &info.skins {
        writeln!(
            out,
            "  skin {} {}: {} joints: {}",
            s.index,
            name_or(&s.name, "(unnamed)"),
            s.joint_count,
            s.joints.join(", ")
        )?;
    }
    writeln!(out, "meshes: {}", info.meshes.len())?;
    for m in &info.meshes {
        writeln!(
            out,
            "  mesh {} {}: {} primitives, {} morph targets",
            m.index,
            name_or(&m.name, "(unnamed)"),
            m.primitives.len(),
            m.morph_targets
        )?;
        for p in &m.primitives {
            let material = p
                .material
                .map_or_else(|| "default".to_string(), |i| i.to_string());
            writeln!(
                out,
                "    primitive {}: {} vertices, {} triangles ({}), {}, material {material}",
                p.index,
                p.vertices,
                p.triangles,
                p.topology,
                p.attributes.join(" ")
            )?;
        }
    }
    writeln!(out, "materials: {}", info.materials.len())?;
    for m in &info.materials {
        let texture = m
            .base_color_texture
            .map_or_else(String::new, |i| format!(", texture image {i}"));
        let [r, g, b, a] = m.base_color_factor;
        writeln!(
            out,
            "  material {} {}: base colour [{r}, {g}, {b}, {a}]{texture}, {}{}",
            m.index,
            name_or(&m.name, "(unnamed)"),
            m.alpha_mode,
            if m.double_sided { ", double-sided" } else { "" }
        )?;
    }
    writeln!(out, "images: {}", info.images.len())?;
    for i in &info.images {
        writeln!(
            out,
            "  image {} {}: {}x{}",
            i.index,
            name_or(&i.name, "(unnamed)"),
            i.width,
            i.height
        )?;
    }
    writeln!(out, "clips: {}", info.clips.len())?;
    for c in &info.clips {
        let modes: Vec<String> = [
            ("STEP", c.interpolations.step),
            ("LINEAR", c.interpolations.linear),
            ("CUBICSPLINE", c.interpolations.cubic_spline),
        ]
        .iter()
        .filter(|(_, n)| *n > 0)
        .map(|(m, n)| format!("{m}×{n}"))
        .collect();
        writeln!(
            out,
            "  clip {} {}: {:.3} s ({:.3} to {:.3}), {} channels, {}",
            c.index,
            name_or(&c.name, "(unnamed)"),
            c.duration,
            c.start,
            c.end,
            c.channels,
            if modes.is_empty() {
                "no keyframes".to_string()
            } else {
                modes.join(" ")
            }
        )?;
    }
    writeln!(out, "cameras: {}", info.cameras)?;
    for w in &info.warnings {
        writeln!(out, "warning: {w}")?;
    }
    Ok(())
}

pub fn run(args: InfoArgs) -> anyhow::Result<ExitCode> {
    let (rig, warnings) = args.load.load(&args.file, "loading")?;
    let info = describe(
        args.file.display().to_string(),
        &rig,
        warnings.iter().map(ToString::to_string).collect(),
    );
    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    if args.json {
        serde_json::to_writer_pretty(&mut out, &info)?;
        writeln!(out)?;
    } else {
        print_text(&mut out, &info)?;
    }
    out.flush()?;
    // The warnings are part of the output above; --strict still fails on them.
    args.load.check_strict(&args.file, warnings.len())?;
    Ok(ExitCode::SUCCESS)
}
