//! Structured fuzzing on the stable toolchain (issue 14): seeded, deterministic mutations
//! of every model in `../shared/gltf/{samples,features,invalid}` (byte flips, truncations,
//! and JSON value mutations: huge, negative and non-finite numbers, wrong types, indices
//! out of range, node cycles), plus synthesised hostile files (huge counts, aliasing
//! accessors, deep hierarchies), each run through import → evaluate → skin → a 16 × 16
//! CPU render. Every case must end in `Ok` or a typed error within a per-case time bound
//! (a watchdog reports the case that overruns); a panic or an overrun fails the test.
//!
//! The run is bounded in cases (`RIGBLEND_FUZZ_CASES`, default 40000, so a run covers the
//! same cases on any machine and CI stays repeatable) and in time (`RIGBLEND_FUZZ_SECONDS`,
//! default 120, a safety cap); `RIGBLEND_FUZZ_SEED` picks another sequence.
//! Without `../shared/gltf` only the synthesised files run (and `CI` makes that a failure).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use rigblend::anim::{ClipWeight, PoseRequest};
use rigblend::import::{self, LoadOptions};
use rigblend::pipeline::{CameraSource, FramePipeline};
use rigblend::raster::{FrameSettings, Framing, RenderOutput};
use rigblend::skin::SkinningMethod;
use serde_json::{json, Value};

/// Longest one case may run (import, evaluate, skin and render in an unoptimised build).
const CASE_TIMEOUT: Duration = Duration::from_secs(20);

/// A small, seeded generator (xorshift64*): the same seed gives the same cases.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }

    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
}

fn env_u64(name: &str) -> Option<u64> {
    std::env::var(name).ok().and_then(|v| v.trim().parse().ok())
}

/// One fuzz input: a file's bytes and the folder its external URIs resolve against.
struct Case {
    name: String,
    bytes: Vec<u8>,
    base_dir: Option<PathBuf>,
}

/// How a case ended.
fn run_case(bytes: &[u8], base_dir: Option<&Path>) -> &'static str {
    let rig = match import::load_slice_with_options(bytes, base_dir, &LoadOptions::default()) {
        Ok((rig, _)) => rig,
        Err(_) => return "import error",
    };
    let clips: Vec<ClipWeight> = if rig.clips.is_empty() {
        Vec::new()
    } else {
        vec![ClipWeight {
            clip: 0,
            weight: 1.0,
        }]
    };
    let end = clips
        .first()
        .map_or(0.0, |c| rig.clips[c.clip].end)
        .clamp(0.0, 1.0e6);
    let mut pipeline = FramePipeline::cpu(&rig);
    let request = PoseRequest::new(&clips, end * 0.5);
    let methods = [SkinningMethod::Dqs, SkinningMethod::Lbs];
    let bounds = match pipeline.clip_bounds(&request, &[0.0, end * 0.5, end], &methods) {
        Ok(b) => b,
        Err(_) => return "framing error",
    };
    let camera = match CameraSource::framed(&bounds, &Framing::default(), 16, 16) {
        Ok(c) => c,
        Err(_) => return "camera error",
    };
    let settings = FrameSettings {
        width: 16,
        height: 16,
        ssaa: 1,
        ..FrameSettings::default()
    };
    let mut out = RenderOutput::default();
    for method in methods {
        if pipeline
            .render(&request, method, &camera, &settings, &mut out)
            .is_err()
        {
            return "render error";
        }
    }
    "ok"
}

/// Runs `case` on a worker thread under [`CASE_TIMEOUT`]: its outcome, or a description
/// of the panic or the overrun.
fn run_guarded(case: &Case) -> Result<&'static str, String> {
    let (tx, rx) = mpsc::channel();
    let bytes = case.bytes.clone();
    let base = case.base_dir.clone();
    let worker = std::thread::Builder::new()
        .name(case.name.clone())
        .spawn(move || {
            let outcome = run_case(&bytes, base.as_deref());
            let _ = tx.send(outcome);
        })
        .expect("spawn a fuzz worker");
    match rx.recv_timeout(CASE_TIMEOUT) {
        Ok(outcome) => {
            worker.join().expect("the worker finished");
            Ok(outcome)
        }
        Err(mpsc::RecvTimeoutError::Disconnected) => match worker.join() {
            Err(panic) => {
                let message = panic
                    .downcast_ref::<String>()
                    .cloned()
                    .or_else(|| panic.downcast_ref::<&str>().map(|s| (*s).to_owned()))
                    .unwrap_or_default();
                Err(format!("{}: panicked: {message}", case.name))
            }
            Ok(()) => Err(format!(
                "{}: the worker ended without an outcome",
                case.name
            )),
        },
        Err(mpsc::RecvTimeoutError::Timeout) => Err(format!(
            "{}: still running after {CASE_TIMEOUT:?} (hang or unbounded work)",
            case.name
        )),
    }
}

/// Every `.gltf` and `.glb` under `dir`, sorted.
fn models(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    paths.sort();
    for path in paths {
        if path.is_dir() {
            models(&path, out);
        } else if matches!(
            path.extension().and_then(|e| e.to_str()),
            Some("gltf" | "glb")
        ) {
            out.push(path);
        }
    }
}

/// The shared corpora present, with a printed reason for each one absent (a failure
/// when `CI` is set).
fn shared_models() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/gltf");
    let mut found = Vec::new();
    for corpus in ["samples", "features", "invalid"] {
        let dir = root.join(corpus);
        if !dir.is_dir() {
            assert!(
                std::env::var_os("CI").is_none(),
                "CI is set but {} is missing",
                dir.display()
            );
            eprintln!("skipping the {corpus} corpus: {} not found", dir.display());
            continue;
        }
        models(&dir, &mut found);
    }
    found
}

/// A GLB's JSON and BIN chunks, when `bytes` is a well-formed enough GLB.
fn split_glb(bytes: &[u8]) -> Option<(Vec<u8>, Option<Vec<u8>>)> {
    let word = |at: usize| -> Option<usize> {
        let b = bytes.get(at..at + 4)?;
        Some(u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    };
    if bytes.get(..4)? != b"glTF" {
        return None;
    }
    let json_len = word(12)?;
    let json = bytes.get(20..20 + json_len)?.to_vec();
    let bin_at = 20 + json_len;
    let bin =
        word(bin_at).and_then(|len| bytes.get(bin_at + 8..bin_at + 8 + len).map(<[u8]>::to_vec));
    Some((json, bin))
}

/// A GLB of `json` and `bin`, both padded to four bytes.
fn join_glb(json: &[u8], bin: Option<&[u8]>) -> Vec<u8> {
    let mut json = json.to_vec();
    while json.len() % 4 != 0 {
        json.push(b' ');
    }
    let mut body = Vec::new();
    body.extend_from_slice(&(json.len() as u32).to_le_bytes());
    body.extend_from_slice(b"JSON");
    body.extend_from_slice(&json);
    if let Some(bin) = bin {
        let mut bin = bin.to_vec();
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        body.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        body.extend_from_slice(b"BIN\0");
        body.extend_from_slice(&bin);
    }
    let mut glb = Vec::new();
    glb.extend_from_slice(b"glTF");
    glb.extend_from_slice(&2u32.to_le_bytes());
    glb.extend_from_slice(&((12 + body.len()) as u32).to_le_bytes());
    glb.extend_from_slice(&body);
    glb
}

/// The paths (object keys and array indices) of every value in `value`.
fn value_paths(value: &Value, path: &mut Vec<Value>, out: &mut Vec<Vec<Value>>) {
    out.push(path.clone());
    match value {
        Value::Object(map) => {
            for (key, child) in map {
                path.push(Value::String(key.clone()));
                value_paths(child, path, out);
                path.pop();
            }
        }
        Value::Array(items) => {
            for (i, child) in items.iter().enumerate() {
                path.push(Value::from(i));
                value_paths(child, path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

fn value_at<'v>(value: &'v mut Value, path: &[Value]) -> Option<&'v mut Value> {
    path.iter().try_fold(value, |v, step| match step {
        Value::String(key) => v.get_mut(key.as_str()),
        Value::Number(i) => v.get_mut(i.as_u64()? as usize),
        _ => None,
    })
}

/// A hostile replacement for a JSON value.
fn hostile_value(rng: &mut Rng, old: &Value) -> Value {
    let pick = rng.below(16);
    match pick {
        0 => json!(u64::MAX),
        1 => json!(-1),
        2 => json!(i64::MIN),
        3 => json!(1.0e308),
        4 => json!(-1.0e308),
        5 => json!(4_294_967_295u64),
        6 => json!(2_147_483_648u64),
        7 => json!(0),
        8 => json!("not a number"),
        9 => Value::Null,
        10 => json!([]),
        11 => json!({}),
        12 => json!(0.5),
        // An index just out of range or far out of range.
        13 => json!(old
            .as_u64()
            .map_or(1000, |n| n.saturating_add(1 + rng.below(3) as u64))),
        14 => json!(old.as_u64().map_or(7, |n| n.wrapping_mul(65_537))),
        // A string value where an array or number is expected, or vice versa.
        _ => match old {
            Value::Array(_) => json!("x"),
            Value::String(_) => json!([1, 2, 3]),
            _ => json!(true),
        },
    }
}

/// Adds a cycle to the node hierarchy (a node its own descendant), when there are nodes.
fn add_cycle(rng: &mut Rng, root: &mut Value) -> bool {
    let Some(nodes) = root.get_mut("nodes").and_then(Value::as_array_mut) else {
        return false;
    };
    if nodes.is_empty() {
        return false;
    }
    let a = rng.below(nodes.len());
    let b = rng.below(nodes.len());
    for (from, to) in [(a, b), (b, a)] {
        if let Some(node) = nodes[from].as_object_mut() {
            let children = node.entry("children").or_insert_with(|| json!([]));
            if let Some(list) = children.as_array_mut() {
                list.push(json!(to));
            } else {
                *children = json!([to]);
            }
        }
    }
    true
}

/// One mutation of `original` (a model's bytes), described, for case `k`.
fn mutate(rng: &mut Rng, original: &[u8]) -> (String, Vec<u8>) {
    let glb = split_glb(original);
    let json_bytes = match &glb {
        Some((json, _)) => Some(json.clone()),
        None if original.first() == Some(&b'{') => Some(original.to_vec()),
        None => None,
    };
    let parsed: Option<Value> = json_bytes
        .as_deref()
        .and_then(|j| serde_json::from_slice(j).ok());
    let rebuild = |value: &Value| -> Vec<u8> {
        let text = serde_json::to_vec(value).expect("a value serialises");
        match &glb {
            Some((_, bin)) => join_glb(&text, bin.as_deref()),
            None => text,
        }
    };
    let bin = glb.as_ref().and_then(|(_, b)| b.clone());
    match (rng.below(8), parsed) {
        (0..=3, Some(mut value)) => {
            let mut paths = Vec::new();
            value_paths(&value, &mut Vec::new(), &mut paths);
            let count = 1 + rng.below(3);
            let mut what = Vec::new();
            for _ in 0..count {
                let path = paths[rng.below(paths.len())].clone();
                if let Some(slot) = value_at(&mut value, &path) {
                    let new = hostile_value(rng, slot);
                    what.push(format!("{path:?} = {new}"));
                    *slot = new;
                }
            }
            (format!("json {}", what.join(", ")), rebuild(&value))
        }
        (4, Some(mut value)) => {
            if add_cycle(rng, &mut value) {
                ("node cycle".to_owned(), rebuild(&value))
            } else {
                ("no nodes: unchanged".to_owned(), original.to_vec())
            }
        }
        (5, Some(mut value)) if rng.below(2) == 0 => {
            // Remove an object member: a required field or an object its sibling names.
            let mut paths = Vec::new();
            value_paths(&value, &mut Vec::new(), &mut paths);
            let path = paths[rng.below(paths.len())].clone();
            let removed = match path.split_last() {
                Some((Value::String(key), parent)) => value_at(&mut value, parent)
                    .and_then(Value::as_object_mut)
                    .and_then(|o| o.remove(key))
                    .is_some(),
                _ => false,
            };
            (
                format!("json {path:?} removed ({removed})"),
                rebuild(&value),
            )
        }
        (5, _) => {
            let cut = rng.below(original.len().max(1));
            (format!("truncated to {cut}"), original[..cut].to_vec())
        }
        (6, _) if bin.is_some() => {
            // Flip bytes in the binary chunk only: the JSON stays valid, the data not.
            let mut bin = bin.unwrap_or_default();
            let flips = 1 + rng.below(64);
            for _ in 0..flips {
                let at = rng.below(bin.len());
                if let Some(b) = bin.get_mut(at) {
                    *b ^= 1 << rng.below(8);
                }
            }
            let json = glb.as_ref().map(|(j, _)| j.clone()).unwrap_or_default();
            (
                format!("{flips} bin byte flips"),
                join_glb(&json, Some(&bin)),
            )
        }
        _ => {
            let mut bytes = original.to_vec();
            let flips = 1 + rng.below(16);
            for _ in 0..flips {
                let at = rng.below(bytes.len());
                if let Some(b) = bytes.get_mut(at) {
                    *b = rng.next() as u8;
                }
            }
            (format!("{flips} byte changes"), bytes)
        }
    }
}

/// Little-endian bytes of `values`.
fn f32s(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// A GLB of `json` whose BIN chunk is one triangle (36 bytes) and its indices (6 bytes).
fn synth(json: Value) -> Vec<u8> {
    let mut bin = f32s(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
    bin.extend_from_slice(&[0, 0, 1, 0, 2, 0]);
    join_glb(&serde_json::to_vec(&json).unwrap(), Some(&bin))
}

fn triangle_json(accessors: Value, attributes: Value, indices: Option<u64>) -> Value {
    let mut primitive = json!({ "attributes": attributes });
    if let Some(i) = indices {
        primitive["indices"] = json!(i);
    }
    json!({
        "asset": {"version": "2.0"},
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"primitives": [primitive]}],
        "buffers": [{"byteLength": 44}],
        "bufferViews": [{"buffer": 0, "byteLength": 36}, {"buffer": 0, "byteOffset": 36, "byteLength": 6}],
        "accessors": accessors,
    })
}

/// Hostile files built here: huge counts, aliasing accessors, deep and cyclic hierarchies.
fn synthesised() -> Vec<Case> {
    let position = json!({"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                          "min": [0, 0, 0], "max": [1, 1, 0]});
    let mut cases = Vec::new();
    let mut push = |name: &str, bytes: Vec<u8>| {
        cases.push(Case {
            name: format!("synthesised: {name}"),
            bytes,
            base_dir: None,
        });
    };
    push(
        "plain triangle",
        synth(triangle_json(
            json!([position]),
            json!({"POSITION": 0}),
            None,
        )),
    );
    for count in [u32::MAX as u64, 1 << 31, 1 << 40, u64::MAX] {
        let mut huge = position.clone();
        huge["count"] = json!(count);
        push(
            &format!("position count {count}"),
            synth(triangle_json(json!([huge]), json!({"POSITION": 0}), None)),
        );
        let indices =
            json!({"bufferView": 1, "componentType": 5123, "count": count, "type": "SCALAR"});
        push(
            &format!("index count {count}"),
            synth(triangle_json(
                json!([position, indices]),
                json!({"POSITION": 0}),
                Some(1),
            )),
        );
    }
    // Indices, normals and joints reading the position bytes.
    let alias_index = json!({"bufferView": 0, "componentType": 5125, "count": 9, "type": "SCALAR"});
    push(
        "indices alias positions",
        synth(triangle_json(
            json!([position, alias_index]),
            json!({"POSITION": 0}),
            Some(1),
        )),
    );
    push(
        "normal aliases position",
        synth(triangle_json(
            json!([position]),
            json!({"POSITION": 0, "NORMAL": 0, "TEXCOORD_0": 0, "COLOR_0": 0}),
            None,
        )),
    );
    let joints = json!({"bufferView": 0, "componentType": 5121, "count": 3, "type": "VEC4"});
    let weights = json!({"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"});
    let mut skinned = triangle_json(
        json!([position, joints, weights]),
        json!({"POSITION": 0, "JOINTS_0": 1, "WEIGHTS_0": 0}),
        None,
    );
    skinned["nodes"] = json!([{"mesh": 0, "skin": 0}, {"children": [2]}, {}]);
    skinned["skins"] = json!([{"joints": [1, 2, 1], "inverseBindMatrices": 2}]);
    push("joints and weights alias bytes", synth(skinned));
    // Strides beyond the view and zero-sized views.
    let mut strided = triangle_json(json!([position]), json!({"POSITION": 0}), None);
    strided["bufferViews"][0]["byteStride"] = json!(252);
    push("stride beyond the view", synth(strided));
    // A chain of nodes 100,000 deep, and one 1,000 deep skinned with every node a joint.
    for depth in [1_000usize, 100_000] {
        let mut deep = triangle_json(json!([position]), json!({"POSITION": 0}), None);
        let mut nodes = vec![json!({"mesh": 0, "children": [1]})];
        nodes.extend((1..depth).map(|i| {
            if i + 1 < depth {
                json!({"children": [i + 1], "translation": [0.0, 1.0e-3, 0.0]})
            } else {
                json!({"mesh": 0})
            }
        }));
        deep["nodes"] = Value::Array(nodes);
        push(&format!("hierarchy {depth} deep"), synth(deep));
    }
    let mut cycle = triangle_json(json!([position]), json!({"POSITION": 0}), None);
    cycle["nodes"] = json!([{"mesh": 0, "children": [1]}, {"children": [0]}]);
    push("node cycle", synth(cycle.clone()));
    cycle["nodes"] = json!([{"mesh": 0, "children": [0]}]);
    push("node its own child", synth(cycle));
    // JSON nested deeper than any parser should follow.
    let nested = format!("{}{}", "[".repeat(100_000), "]".repeat(100_000));
    push("json nested 100,000 deep", nested.into_bytes());
    // An animation whose sampler reads a huge count of keys.
    let mut anim = triangle_json(
        json!([position, {"bufferView": 0, "componentType": 5126, "count": 1u64 << 33, "type": "SCALAR"}]),
        json!({"POSITION": 0}),
        None,
    );
    anim["animations"] = json!([{"channels": [{"sampler": 0, "target": {"node": 0, "path": "translation"}}],
                                 "samplers": [{"input": 1, "output": 0}]}]);
    push("animation with 2^33 keys", synth(anim));
    cases
}

#[test]
fn mutated_and_hostile_models_end_in_ok_or_a_typed_error() {
    let seed = env_u64("RIGBLEND_FUZZ_SEED").unwrap_or(0x5EED_0014);
    let max_cases = env_u64("RIGBLEND_FUZZ_CASES").unwrap_or(40_000);
    let budget = Duration::from_secs(env_u64("RIGBLEND_FUZZ_SECONDS").unwrap_or(120));
    let started = Instant::now();
    let mut tally: BTreeMap<&'static str, u64> = BTreeMap::new();
    let mut failures = Vec::new();
    let mut run = 0u64;

    let check =
        |case: &Case, tally: &mut BTreeMap<_, _>, failures: &mut Vec<String>| match run_guarded(
            case,
        ) {
            Ok(outcome) => *tally.entry(outcome).or_insert(0) += 1,
            Err(failure) => {
                eprintln!("FAILED {failure}");
                failures.push(failure);
            }
        };

    for case in synthesised() {
        check(&case, &mut tally, &mut failures);
        run += 1;
        assert!(
            failures.iter().all(|f| !f.contains("still running")),
            "{failures:#?}"
        );
    }

    let shared: Vec<(PathBuf, Vec<u8>)> = shared_models()
        .into_iter()
        .filter_map(|p| std::fs::read(&p).ok().map(|b| (p, b)))
        .collect();
    let mut rng = Rng::new(seed);
    'outer: for round in 0u64.. {
        if shared.is_empty() {
            break;
        }
        for (path, original) in &shared {
            if run >= max_cases || started.elapsed() >= budget {
                break 'outer;
            }
            let (what, bytes) = mutate(&mut rng, original);
            let case = Case {
                name: format!("{} (seed {seed:#x}, round {round}): {what}", path.display()),
                bytes,
                base_dir: path.parent().map(Path::to_path_buf),
            };
            check(&case, &mut tally, &mut failures);
            run += 1;
            // A worker still running cannot be stopped: report it now.
            assert!(
                failures.iter().all(|f| !f.contains("still running")),
                "{failures:#?}"
            );
        }
    }
    println!(
        "fuzz_structured: seed {seed:#x}, {run} cases ({} shared models) in {:.1} s; outcomes {tally:?}",
        shared.len(),
        started.elapsed().as_secs_f64()
    );
    assert!(
        failures.is_empty(),
        "{} failing cases: {failures:#?}",
        failures.len()
    );
}
