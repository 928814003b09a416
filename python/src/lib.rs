//! Python bindings of rigblend: `rigblend._rigblend`, wrapped by the `rigblend` package in
//! `python/rigblend/` (type stubs in `__init__.pyi`).
//!
//! Built on the safe embedding layer `rigblend_capi::core` that the C API uses too, so a
//! request, a skinned instance and a rendered frame mean the same in C, Python and
//! `rigblend render`. Arrays come back as NumPy arrays that own the Rust buffers (no copy
//! after the result is computed); world and palette matrices are row-major `(n, 4, 4)`
//! views of rigblend's column-major buffers. Every failure raises `rigblend.RigblendError`
//! with rigblend's one-line message.

use std::path::PathBuf;
use std::sync::Arc;

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use rigblend::anim::{BlendMode, ClipWeight, InterpMode, PlayMode};
use rigblend::math::Form;
use rigblend::names::Named;
use rigblend::raster::{Framing, Shading};
use rigblend::skin::SkinningMethod;
use rigblend_capi::core::{
    self, Error, EvaluatorHandle, RbPaletteLayout, RenderRequest, Request, RigHandle,
};

pyo3::create_exception!(
    _rigblend,
    RigblendError,
    PyException,
    "A rigblend failure: the message names what failed and where, on one line."
);

fn py_err(e: Error) -> PyErr {
    RigblendError::new_err(e.message)
}

fn arg_err(message: String) -> PyErr {
    RigblendError::new_err(message)
}

/// A loaded glTF rig with an evaluator of its own.
#[pyclass(module = "rigblend._rigblend")]
struct Rig {
    handle: Arc<RigHandle>,
    evaluator: EvaluatorHandle,
}

/// A mode from its name (`"sclerp"`, `"dqs"`, `"pbr"`, …): the library's own table, so the
/// names are those of `rigblend render`.
fn parse<T: Named>(s: &str) -> PyResult<T> {
    T::from_name(s).map_err(|e| arg_err(e.to_string()))
}

impl Rig {
    /// One clip reference: a name or an index.
    fn clip_index(&self, clip: &Bound<'_, PyAny>) -> PyResult<usize> {
        if let Ok(i) = clip.extract::<usize>() {
            if i >= self.handle.rig.clips.len() {
                return Err(arg_err(format!(
                    "clip {i} is out of range: the file has {} clips",
                    self.handle.rig.clips.len()
                )));
            }
            return Ok(i);
        }
        let name: String = clip
            .extract()
            .map_err(|_| arg_err(format!("a clip is a name or an index, got {clip}")))?;
        self.handle.find_clip(&name).map_err(py_err)
    }

    /// `clips`: None (the first clip, as the CLI), a name or index, a list of names,
    /// indices or `(clip, weight)` pairs, or a dict `{clip: weight}`.
    fn clip_weights(&self, clips: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<ClipWeight>> {
        let Some(clips) = clips else {
            return Ok(if self.handle.rig.clips.is_empty() {
                Vec::new()
            } else {
                vec![ClipWeight {
                    clip: 0,
                    weight: 1.0,
                }]
            });
        };
        let one = |c: &Bound<'_, PyAny>, weight: f32| -> PyResult<ClipWeight> {
            Ok(ClipWeight {
                clip: self.clip_index(c)?,
                weight,
            })
        };
        if let Ok(dict) = clips.cast::<PyDict>() {
            return dict
                .iter()
                .map(|(k, v)| one(&k, v.extract::<f32>()?))
                .collect();
        }
        if clips.extract::<String>().is_ok() || clips.extract::<usize>().is_ok() {
            return Ok(vec![one(clips, 1.0)?]);
        }
        let mut out = Vec::new();
        for item in clips.try_iter()? {
            let item = item?;
            if let Ok(pair) = item.cast::<PyTuple>() {
                if pair.len() != 2 {
                    return Err(arg_err(format!(
                        "a clip pair is (clip, weight), got {pair}"
                    )));
                }
                out.push(one(&pair.get_item(0)?, pair.get_item(1)?.extract()?)?);
            } else {
                out.push(one(&item, 1.0)?);
            }
        }
        Ok(out)
    }

    fn request(
        &self,
        clips: Option<&Bound<'_, PyAny>>,
        time: f32,
        blend: &str,
        play: &str,
        interp: &str,
    ) -> PyResult<Request> {
        if !time.is_finite() {
            return Err(arg_err(format!(
                "time must be a finite number of seconds, got {time}"
            )));
        }
        Ok(Request {
            clips: self.clip_weights(clips)?,
            time,
            blend: parse::<BlendMode>(blend)?,
            play: parse::<PlayMode>(play)?,
            interp: parse::<InterpMode>(interp)?,
        })
    }
}

/// A `(n, 4, 4)` row-major view of `n` column-major matrices, owning `data`.
fn matrices<'py>(py: Python<'py>, data: Vec<f32>) -> PyResult<Bound<'py, PyAny>> {
    let n = data.len() / 16;
    let array = PyArray1::from_vec(py, data).reshape([n, 4, 4])?;
    // Column-major storage read row-major is the transpose: swap the last two axes (a view).
    array.into_any().call_method1("swapaxes", (1, 2))
}

#[pymethods]
impl Rig {
    /// Clip names in file order ("" for an unnamed clip).
    #[getter]
    fn clips(&self) -> Vec<String> {
        self.handle
            .rig
            .clips
            .iter()
            .map(|c| c.name.clone().unwrap_or_default())
            .collect()
    }

    /// Each clip's `(start, end)` key range in seconds.
    #[getter]
    fn clip_ranges(&self) -> Vec<(f32, f32)> {
        self.handle
            .rig
            .clips
            .iter()
            .map(|c| (c.start, c.end))
            .collect()
    }

    /// Node names in rigblend's order (parents first), the rows of `evaluate()["world"]`.
    #[getter]
    fn nodes(&self) -> Vec<Option<String>> {
        self.handle
            .rig
            .nodes
            .iter()
            .map(|n| n.name.clone())
            .collect()
    }

    /// The glTF index of each node (rigblend orders nodes parents first).
    #[getter]
    fn node_gltf_indices(&self) -> Vec<usize> {
        self.handle.rig.nodes.iter().map(|n| n.gltf_index).collect()
    }

    /// The parent of each node (None for a root).
    #[getter]
    fn parents(&self) -> Vec<Option<usize>> {
        self.handle.rig.nodes.iter().map(|n| n.parent).collect()
    }

    /// Per skin, its joints as node indices (palette order).
    #[getter]
    fn skins(&self) -> Vec<Vec<usize>> {
        self.handle
            .rig
            .skins
            .iter()
            .map(|s| s.joints.clone())
            .collect()
    }

    /// The joint names of skin 0 in palette order (empty without skins).
    #[getter]
    fn joints(&self) -> Vec<Option<String>> {
        let rig = &self.handle.rig;
        rig.skins
            .first()
            .map(|s| {
                s.joints
                    .iter()
                    .map(|&j| rig.nodes[j].name.clone())
                    .collect()
            })
            .unwrap_or_default()
    }

    /// The mesh instances of the default scene, what `skin(instance=...)` indexes: dicts
    /// with node, mesh, primitive, skin (or None), vertices, has_normals, copy (the
    /// EXT_mesh_gpu_instancing copy of a skinned mesh, or None).
    #[getter]
    fn meshes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let rig = &self.handle.rig;
        let list = PyList::empty(py);
        for inst in &self.handle.instances {
            let prim = &rig.meshes[inst.mesh].primitives[inst.primitive];
            let d = PyDict::new(py);
            d.set_item("node", inst.node)?;
            d.set_item("mesh", inst.mesh)?;
            d.set_item("mesh_name", rig.meshes[inst.mesh].name.clone())?;
            d.set_item("primitive", inst.primitive)?;
            d.set_item("skin", inst.skin)?;
            d.set_item("vertices", prim.positions.len())?;
            d.set_item("has_normals", prim.normals.is_some())?;
            d.set_item("copy", inst.copy.map(|(k, _)| k))?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// Import warnings: features of the file that rigblend does not handle.
    #[getter]
    fn warnings(&self) -> PyResult<Vec<String>> {
        (0..self.handle.warning_count())
            .map(|i| {
                self.handle
                    .warning(i)
                    .map(|w| w.to_string_lossy().into_owned())
                    .map_err(py_err)
            })
            .collect()
    }

    /// Evaluates clips at `time`: `{"world": (nodes, 4, 4), "palette": (joints, 8),
    /// "palette_matrix": (joints, 4, 4)}` float32 arrays, the palette of skin `skin` as dual
    /// quaternions `[real w x y z, dual w x y z]` and as matrices.
    #[pyo3(signature = (clips=None, time=0.0, blend="sclerp", play="clamp", interp="spec", skin=0))]
    #[allow(clippy::too_many_arguments)]
    fn evaluate<'py>(
        &mut self,
        py: Python<'py>,
        clips: Option<&Bound<'py, PyAny>>,
        time: f32,
        blend: &str,
        play: &str,
        interp: &str,
        skin: usize,
    ) -> PyResult<Bound<'py, PyDict>> {
        let request = self.request(clips, time, blend, play, interp)?;
        self.evaluator.evaluate(&request).map_err(py_err)?;
        let mut world = vec![0.0f32; self.handle.rig.nodes.len() * 16];
        self.evaluator.world(&mut world).map_err(py_err)?;
        let out = PyDict::new(py);
        out.set_item("world", matrices(py, world)?)?;
        if !self.handle.rig.skins.is_empty() {
            let joints = self.handle.skin(skin).map_err(py_err)?.joints.len();
            let mut dq = vec![0.0f32; joints * 8];
            self.evaluator
                .palette(skin, RbPaletteLayout::DualQuat, &mut dq)
                .map_err(py_err)?;
            out.set_item("palette", PyArray1::from_vec(py, dq).reshape([joints, 8])?)?;
            let mut m = vec![0.0f32; joints * 16];
            self.evaluator
                .palette(skin, RbPaletteLayout::Matrix, &mut m)
                .map_err(py_err)?;
            out.set_item("palette_matrix", matrices(py, m)?)?;
        }
        Ok(out)
    }

    /// Skins mesh instance `instance` (see `meshes`) at `time`: `(vertices, 3)` float32
    /// world-space positions, after morph targets, by DQS or LBS.
    #[pyo3(signature = (clips=None, time=0.0, instance=0, method="dqs", blend="sclerp", play="clamp", interp="spec"))]
    #[allow(clippy::too_many_arguments)]
    fn skin<'py>(
        &mut self,
        py: Python<'py>,
        clips: Option<&Bound<'py, PyAny>>,
        time: f32,
        instance: usize,
        method: &str,
        blend: &str,
        play: &str,
        interp: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let request = self.request(clips, time, blend, play, interp)?;
        let method = parse::<SkinningMethod>(method)?;
        let inst = *self.handle.instance(instance).map_err(py_err)?;
        let count = self.handle.rig.meshes[inst.mesh].primitives[inst.primitive]
            .positions
            .len();
        self.evaluator.evaluate(&request).map_err(py_err)?;
        let mut positions = vec![0.0f32; count * 3];
        self.evaluator
            .skin_primitive(instance, method, &mut positions, None)
            .map_err(py_err)?;
        Ok(PyArray1::from_vec(py, positions)
            .reshape([count, 3])?
            .into_any())
    }

    /// Renders one frame on the CPU path: `(height, width, 4)` uint8 RGBA, the bytes
    /// `rigblend render` writes for the same request and options. `framing_times`: the
    /// times the camera frames (default: the frame's own time, as for a single frame; pass a
    /// sequence's frame times to match `rigblend render --frames`).
    #[pyo3(signature = (clips=None, time=0.0, width=512, height=512, ssaa=2, method="dqs", shading="pbr", yaw=30.0, pitch=15.0, fov=40.0, distance=None, background="#333333", framing_times=None, blend="sclerp", play="clamp", interp="spec"))]
    #[allow(clippy::too_many_arguments)]
    fn render<'py>(
        &self,
        py: Python<'py>,
        clips: Option<&Bound<'py, PyAny>>,
        time: f32,
        width: u32,
        height: u32,
        ssaa: u32,
        method: &str,
        shading: &str,
        yaw: f32,
        pitch: f32,
        fov: f32,
        distance: Option<f32>,
        background: &str,
        framing_times: Option<Vec<f32>>,
        blend: &str,
        play: &str,
        interp: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let request = self.request(clips, time, blend, play, interp)?;
        let settings = RenderRequest {
            width,
            height,
            ssaa,
            method: parse::<SkinningMethod>(method)?,
            shading: parse::<Shading>(shading)?,
            framing: Framing {
                yaw_deg: yaw,
                pitch_deg: pitch,
                fov_y_deg: fov,
                distance,
                ..Framing::default()
            },
            background: parse_background(background)?,
            framing_times,
        };
        settings.check().map_err(py_err)?;
        let handle = Arc::clone(&self.handle);
        let mut rgba = vec![0u8; width as usize * height as usize * 4];
        py.detach(|| core::render(&handle, &request, &settings, &mut rgba))
            .map_err(py_err)?;
        Ok(PyArray1::from_vec(py, rgba)
            .reshape([height as usize, width as usize, 4])?
            .into_any())
    }

    /// For measuring the bindings' overhead: evaluates the request `iterations` times in
    /// Rust (the evaluator alone, no arrays) and returns the mean seconds per call. Compare
    /// with timing `evaluate` itself (`python/bench/evaluate_overhead.py`).
    #[pyo3(signature = (clips=None, time=0.0, iterations=1000, blend="sclerp", play="clamp", interp="spec"))]
    #[allow(clippy::too_many_arguments)]
    fn bench_evaluate(
        &mut self,
        py: Python<'_>,
        clips: Option<&Bound<'_, PyAny>>,
        time: f32,
        iterations: u32,
        blend: &str,
        play: &str,
        interp: &str,
    ) -> PyResult<f64> {
        let request = self.request(clips, time, blend, play, interp)?;
        let evaluator = &mut self.evaluator;
        let n = iterations.max(1);
        py.detach(|| {
            let start = std::time::Instant::now();
            for _ in 0..n {
                evaluator.evaluate(&request)?;
            }
            Ok(start.elapsed().as_secs_f64() / f64::from(n))
        })
        .map_err(py_err)
    }

    fn __repr__(&self) -> String {
        let rig = &self.handle.rig;
        format!(
            "<rigblend.Rig: {} nodes, {} skins, {} clips, {} mesh instances>",
            rig.nodes.len(),
            rig.skins.len(),
            rig.clips.len(),
            self.handle.instances.len()
        )
    }
}

fn parse_background(s: &str) -> PyResult<[u8; 4]> {
    if s.eq_ignore_ascii_case("transparent") {
        return Ok([0, 0, 0, 0]);
    }
    let hex = s.strip_prefix('#').unwrap_or(s);
    let bad = || arg_err(format!("expected #rrggbb or transparent, got {s:?}"));
    if hex.len() != 6 || !hex.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(bad());
    }
    let byte = |i: usize| u8::from_str_radix(&hex[i..i + 2], 16).map_err(|_| bad());
    Ok([byte(0)?, byte(2)?, byte(4)?, 0xff])
}

fn new_rig(handle: Arc<RigHandle>) -> Rig {
    Rig {
        evaluator: EvaluatorHandle::new(Arc::clone(&handle)),
        handle,
    }
}

/// Loads a `.glb` or `.gltf` file.
#[pyfunction]
fn load(path: PathBuf) -> PyResult<Rig> {
    core::load_path(&path).map(new_rig).map_err(py_err)
}

/// Loads GLB or self-contained glTF JSON from bytes.
#[pyfunction]
fn load_bytes(data: &[u8]) -> PyResult<Rig> {
    core::load_bytes(data).map(new_rig).map_err(py_err)
}

/// Converts each row of `values` (`(n, k)` or `(k,)`) from form `from_` to form `to` (the
/// forms of `rigblend convert`): a float32 array `(n, k')` (or `(k',)`).
#[pyfunction]
#[pyo3(signature = (values, from_, to))]
fn convert<'py>(
    py: Python<'py>,
    values: PyReadonlyArrayDyn<'py, f64>,
    from_: &str,
    to: &str,
) -> PyResult<Bound<'py, PyAny>> {
    let from: Form = from_.parse().map_err(|e| arg_err(format!("{e}")))?;
    let to_form: Form = to.parse().map_err(|e| arg_err(format!("{e}")))?;
    let shape = values.shape().to_vec();
    let (rows, k) = match shape.as_slice() {
        [k] => (1, *k),
        [n, k] => (*n, *k),
        _ => {
            return Err(arg_err(format!(
                "values must be (n, k) or (k,), got {} dimensions",
                shape.len()
            )))
        }
    };
    if k != from.value_count() {
        return Err(arg_err(format!(
            "{from} takes {} values per row, the array has {k}",
            from.value_count()
        )));
    }
    let array = values.as_array();
    let flat: Vec<f64> = array.iter().copied().collect();
    let width = to_form.value_count();
    let mut out = Vec::with_capacity(rows * width);
    for (row, chunk) in flat.chunks_exact(k.max(1)).take(rows).enumerate() {
        let converted = rigblend::math::convert(from, to_form, chunk)
            .map_err(|e| arg_err(format!("row {row}: {e}")))?;
        out.extend(converted);
    }
    let result = PyArray1::from_vec(py, out);
    Ok(if shape.len() == 1 {
        result.into_any()
    } else {
        result.reshape([rows, width])?.into_any()
    })
}

/// Writes `(height, width, 4)` uint8 RGBA as a PNG the way `rigblend render` writes its
/// frames (same encoder settings, atomically), so a frame farm's files equal the CLI's.
#[pyfunction]
fn write_png(path: PathBuf, image: PyReadonlyArrayDyn<'_, u8>) -> PyResult<()> {
    let shape = image.shape().to_vec();
    let [h, w, 4] = shape.as_slice() else {
        return Err(arg_err(format!(
            "an image is (height, width, 4) uint8, got shape {shape:?}"
        )));
    };
    let (w, h) = (
        u32::try_from(*w).map_err(|_| arg_err("image too wide".into()))?,
        u32::try_from(*h).map_err(|_| arg_err("image too tall".into()))?,
    );
    let bytes: Vec<u8> = image.as_array().iter().copied().collect();
    rigblend::output::write_png_rgba(&path, w, h, &bytes)
        .map_err(|e| arg_err(format!("cannot write {}: {e}", path.display())))
}

/// The native module.
#[pymodule]
fn _rigblend(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("RigblendError", m.py().get_type::<RigblendError>())?;
    m.add_class::<Rig>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(load_bytes, m)?)?;
    m.add_function(wrap_pyfunction!(convert, m)?)?;
    m.add_function(wrap_pyfunction!(write_png, m)?)?;
    Ok(())
}
