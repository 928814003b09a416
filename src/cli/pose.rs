//! `rigblend pose`: evaluate a glTF file's clips at one time and print the posed nodes
//! (and optionally the skinned vertices).
//!
//! ```text
//! rigblend pose FILE [--clip NAME_OR_INDEX[:WEIGHT]]... [--time T] [--blend sclerp|dlb]
//!                    [--interp spec|screw] [--play clamp|loop|pingpong]
//!                    [--ik-two-bone START,MID,END:X,Y,Z[:PX,PY,PZ]]... [--aim JOINT:X,Y,Z[:F]]...
//!                    [--frames A..B --fps N] [--root-motion NODE [--root-motion-mode
//!                    in-place|extract --root-motion-out FILE.json]]
//!                    [--skinning dqs|lbs] [--vertices] [--json]
//! ```
//!
//! With `--frames A..B` (B excluded; `A..=B` includes it) the output is a pose stream: one
//! JSON object per line (JSON Lines), frame k at t = k / fps, each with the schema below
//! plus `"time": t` (seconds); `--json` is implied.
//!
//! With `--json`, one JSON object on stdout:
//!
//! ```text
//! {
//!   "nodes": [                       every node of the default scene, in file order
//!     {"index": 3,                   the node's glTF index
//!      "name": "Hip" | null,
//!      "world": [16 numbers]}        world matrix at time T, column-major
//!   ],
//!   "morph_weights": {               nodes whose mesh has morph targets
//!     "<glTF node index>": [w0, w1, ...]
//!   },
//!   "meshes": [                      only with --vertices
//!     {"node": 5,                    glTF index of the node instancing the mesh
//!      "mesh": 0,                    glTF-order mesh index (rigblend keeps file order)
//!      "primitive": 0,               primitive index within the mesh
//!      "skinned": true,              skinned (else moved by the node's world matrix)
//!      "copy": 2,                    only on EXT_mesh_gpu_instancing copies of a skinned mesh
//!      "positions": [[x, y, z], ...]}  world space, after morph targets and skinning
//!   ]
//! }
//! ```
//!
//! Without `--json`, a plain table of node positions. Clips: no `--clip` means the first clip
//! (a file without clips is shown in its rest pose); each `--clip` names a clip by name or
//! index with an optional weight (default 1), and several are blended with normalised
//! weights. A clip whose name itself contains `:` can be given by index.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Context};
use serde::ser::{Serialize, SerializeMap, Serializer};

use rigblend::anim::{Evaluator, PoseRequest};
use rigblend::skin::{ScenePoser, SkinningMethod};

use rigblend::scene::Rig;

use super::args::{check_time, named, parse_frames, AnimArgs, LoadArgs};

/// Arguments of `rigblend pose`.
#[derive(clap::Args)]
pub struct PoseArgs {
    /// The .glb or .gltf file.
    pub file: PathBuf,
    #[command(flatten)]
    pub anim: AnimArgs,
    /// Time in seconds.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub time: f32,
    /// Skinning method for `--vertices`.
    #[arg(long, value_parser = named::<SkinningMethod>(), default_value_t = SkinningMethod::Dqs)]
    pub skinning: SkinningMethod,
    /// Pose scene N of the file for `--vertices` (default: the file's default scene).
    #[arg(long, value_name = "N")]
    pub scene: Option<usize>,
    /// Also output every primitive's posed world-space vertex positions.
    #[arg(long)]
    pub vertices: bool,
    /// Print JSON (the schema is in the module documentation).
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub load: LoadArgs,
    /// A pose stream: frames `A..B` (B excluded) or `A..=B`, frame k at t = k / fps, one
    /// JSON line each.
    #[arg(long, value_parser = parse_frames)]
    pub frames: Option<(u32, u32)>,
    /// Frames per second of a pose stream.
    #[arg(long, default_value_t = 24)]
    pub fps: u32,
}

/// `{"<node>": [...]}` in node order (a plain map would sort the keys as strings).
struct OrderedWeights(Vec<(String, Vec<f32>)>);

impl Serialize for OrderedWeights {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            map.serialize_entry(k, v)?;
        }
        map.end()
    }
}

#[derive(serde::Serialize)]
struct NodeOut<'a> {
    index: usize,
    name: Option<&'a str>,
    world: [f32; 16],
}

#[derive(serde::Serialize)]
struct MeshOut {
    node: usize,
    mesh: usize,
    primitive: usize,
    skinned: bool,
    /// The `EXT_mesh_gpu_instancing` copy, when the node instances its mesh.
    #[serde(skip_serializing_if = "Option::is_none")]
    copy: Option<usize>,
    positions: Vec<[f32; 3]>,
}

#[derive(serde::Serialize)]
struct PoseOut<'a> {
    #[serde(skip_serializing_if = "Option::is_none")]
    time: Option<f32>,
    nodes: Vec<NodeOut<'a>>,
    morph_weights: OrderedWeights,
    #[serde(skip_serializing_if = "Option::is_none")]
    meshes: Option<Vec<MeshOut>>,
}

/// Runs the subcommand.
pub fn run(args: PoseArgs) -> anyhow::Result<ExitCode> {
    let time = check_time("--time", args.time)?;
    if args.fps == 0 || args.fps > 1000 {
        bail!("--fps must be from 1 to 1000, got {}", args.fps);
    }
    let mut rig = args.load.load_reporting(&args.file, "cannot load")?;
    if let Some(scene) = args.scene {
        rig.select_scene(scene)
            .map_err(|e| anyhow::anyhow!("--scene {scene}: {e}"))?;
    }
    let rig = rig;
    let clips = args.anim.clip_weights(&rig)?;
    let ik = args.anim.ik_solves(&rig)?;
    let layer_set = args.anim.clip_layers(&rig)?;
    let layers = layer_set.layers();
    let root_motion = args.anim.root_motion_node(&rig)?;
    let request_at = |t: f32| PoseRequest {
        root_motion,
        ..args.anim.request(&clips, &ik, &layers, t)
    };
    let mut evaluator = Evaluator::new(&rig);
    let mut poser = args.vertices.then(|| ScenePoser::new(&rig));
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let Some((a, b)) = args.frames else {
        let request = request_at(time);
        args.anim.write_root_motion(&rig, &request, &[time])?;
        let doc = pose_doc(&args, &rig, &mut evaluator, poser.as_mut(), &request, None)?;
        write_doc(&mut out, &doc, args.json)?;
        out.flush()?;
        return Ok(ExitCode::SUCCESS);
    };
    let times: Vec<f32> = (a..b).map(|k| k as f32 / args.fps as f32).collect();
    args.anim
        .write_root_motion(&rig, &request_at(0.0), &times)?;
    for &t in &times {
        let request = request_at(t);
        let doc = pose_doc(
            &args,
            &rig,
            &mut evaluator,
            poser.as_mut(),
            &request,
            Some(t),
        )?;
        write_doc(&mut out, &doc, true)?;
    }
    out.flush()?;
    Ok(ExitCode::SUCCESS)
}

/// Evaluates one request into the output document.
fn pose_doc<'r>(
    args: &PoseArgs,
    rig: &'r Rig,
    evaluator: &mut Evaluator,
    poser: Option<&mut ScenePoser>,
    request: &PoseRequest,
    time: Option<f32>,
) -> anyhow::Result<PoseOut<'r>> {
    let frame = evaluator.evaluate(rig, request).with_context(|| {
        format!(
            "cannot pose {} at t = {}",
            args.file.display(),
            request.time
        )
    })?;
    let scene = rig.scene_nodes();
    let nodes: Vec<NodeOut> = scene
        .iter()
        .map(|&n| NodeOut {
            index: rig.nodes[n].gltf_index,
            name: rig.nodes[n].name.as_deref(),
            world: frame.world[n].to_cols_array(),
        })
        .collect();
    let morph_weights = OrderedWeights(
        scene
            .iter()
            .filter(|&&n| !frame.morph_weights[n].is_empty())
            .map(|&n| {
                (
                    rig.nodes[n].gltf_index.to_string(),
                    frame.morph_weights[n].clone(),
                )
            })
            .collect(),
    );
    let meshes = if let Some(poser) = poser {
        let method = args.skinning;
        let posed = poser
            .pose(rig, frame, method)
            .with_context(|| format!("cannot skin {}", args.file.display()))?;
        Some(
            posed
                .iter()
                .map(|p| MeshOut {
                    node: rig.nodes[p.node].gltf_index,
                    mesh: p.mesh,
                    primitive: p.primitive,
                    skinned: p.skinned,
                    copy: p.copy,
                    positions: p.positions.iter().map(|v| v.to_array()).collect(),
                })
                .collect(),
        )
    } else {
        None
    };

    Ok(PoseOut {
        time,
        nodes,
        morph_weights,
        meshes,
    })
}

/// Writes one document: a JSON line, or the plain table.
fn write_doc(out: &mut impl Write, doc: &PoseOut, json: bool) -> anyhow::Result<()> {
    if json {
        serde_json::to_writer(&mut *out, doc)?;
        writeln!(out)?;
        return Ok(());
    }
    let PoseOut {
        nodes,
        morph_weights,
        meshes,
        ..
    } = doc;
    writeln!(
        out,
        "{:>6}  {:<24} {:>12} {:>12} {:>12}",
        "node", "name", "x", "y", "z"
    )?;
    for n in nodes {
        writeln!(
            out,
            "{:>6}  {:<24} {:>12.6} {:>12.6} {:>12.6}",
            n.index,
            n.name.unwrap_or("-"),
            n.world[12],
            n.world[13],
            n.world[14]
        )?;
    }
    for (node, w) in &morph_weights.0 {
        writeln!(out, "morph weights of node {node}: {w:?}")?;
    }
    if let Some(meshes) = meshes {
        for m in meshes {
            writeln!(
                out,
                "node {} mesh {} primitive {}{}: {} vertices{}",
                m.node,
                m.mesh,
                m.primitive,
                m.copy.map(|k| format!(" copy {k}")).unwrap_or_default(),
                m.positions.len(),
                if m.skinned { " (skinned)" } else { "" }
            )?;
        }
    }
    Ok(())
}
