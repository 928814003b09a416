//! `rigblend pose`: evaluate a glTF file's clips at one time and print the posed nodes
//! (and optionally the skinned vertices).
//!
//! ```text
//! rigblend pose FILE [--clip NAME_OR_INDEX[:WEIGHT]]... [--time T] [--blend sclerp|dlb]
//!                    [--interp spec|screw] [--play clamp|loop|pingpong]
//!                    [--skinning dqs|lbs] [--vertices] [--json]
//! ```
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

use anyhow::Context;
use serde::ser::{Serialize, SerializeMap, Serializer};

use rigblend::anim::Evaluator;
use rigblend::skin::{ScenePoser, SkinningMethod};

use super::args::{check_time, AnimArgs, LoadArgs, SkinningArg};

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
    #[arg(long, value_enum, default_value_t = SkinningArg::Dqs)]
    pub skinning: SkinningArg,
    /// Also output every primitive's posed world-space vertex positions.
    #[arg(long)]
    pub vertices: bool,
    /// Print JSON (the schema is in the module documentation).
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub load: LoadArgs,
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
    positions: Vec<[f32; 3]>,
}

#[derive(serde::Serialize)]
struct PoseOut<'a> {
    nodes: Vec<NodeOut<'a>>,
    morph_weights: OrderedWeights,
    #[serde(skip_serializing_if = "Option::is_none")]
    meshes: Option<Vec<MeshOut>>,
}

/// Runs the subcommand.
pub fn run(args: PoseArgs) -> anyhow::Result<ExitCode> {
    let time = check_time("--time", args.time)?;
    let (rig, _) = args.load.load(&args.file, "cannot load")?;
    let clips = args.anim.clip_weights(&rig)?;
    let request = args.anim.request(&clips, time);
    let mut evaluator = Evaluator::new(&rig);
    let frame = evaluator
        .evaluate(&rig, &request)
        .with_context(|| format!("cannot pose {}", args.file.display()))?;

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
    let meshes = if args.vertices {
        let method: SkinningMethod = args.skinning.into();
        let mut poser = ScenePoser::new(&rig);
        let posed = poser
            .pose(&rig, frame, method)
            .with_context(|| format!("cannot skin {}", args.file.display()))?;
        Some(
            posed
                .iter()
                .map(|p| MeshOut {
                    node: rig.nodes[p.node].gltf_index,
                    mesh: p.mesh,
                    primitive: p.primitive,
                    skinned: p.skinned,
                    positions: p.positions.iter().map(|v| v.to_array()).collect(),
                })
                .collect(),
        )
    } else {
        None
    };

    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    if args.json {
        let doc = PoseOut {
            nodes,
            morph_weights,
            meshes,
        };
        serde_json::to_writer(&mut out, &doc)?;
        writeln!(out)?;
    } else {
        writeln!(
            out,
            "{:>6}  {:<24} {:>12} {:>12} {:>12}",
            "node", "name", "x", "y", "z"
        )?;
        for n in &nodes {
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
        if let Some(meshes) = &meshes {
            for m in meshes {
                writeln!(
                    out,
                    "node {} mesh {} primitive {}: {} vertices{}",
                    m.node,
                    m.mesh,
                    m.primitive,
                    m.positions.len(),
                    if m.skinned { " (skinned)" } else { "" }
                )?;
            }
        }
    }
    out.flush()?;
    Ok(ExitCode::SUCCESS)
}
