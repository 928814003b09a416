//! The importer's core: buffers, buffer views and bounds-checked accessor reads under the
//! decode budget, and the order in which the rig is built.

#[allow(clippy::wildcard_imports)]
use super::*;

impl<'a> Importer<'a> {
    pub(super) fn build(&mut self) -> Result<Rig, ImportError> {
        let doc = self.doc;
        self.check_budgets()?;
        let (order, parent) = node_order(doc)?;
        let mut rig_of = vec![0usize; order.len()];
        for (rig_index, &file_index) in order.iter().enumerate() {
            rig_of[file_index] = rig_index;
        }

        let mut meshes = Vec::with_capacity(doc.meshes().len());
        for mesh in doc.meshes() {
            meshes.push(self.mesh(&mesh)?);
        }

        let file_nodes: Vec<gltf::Node> = doc.nodes().collect();
        let mut nodes = Vec::with_capacity(order.len());
        for &file_index in &order {
            let n = &file_nodes[file_index];
            let (rest, rest_matrix) = node_transform(n)?;
            let weights = n.weights().map(<[f32]>::to_vec);
            if let Some(w) = &weights {
                if let Some(i) = w.iter().position(|x| !x.is_finite()) {
                    return Err(ImportError::Node {
                        node: file_index,
                        reason: format!("weights[{i}] is not finite"),
                    });
                }
                if let Some(m) = n.mesh() {
                    let targets = meshes[m.index()].weights.len();
                    if w.len() != targets {
                        return Err(ImportError::Node {
                            node: file_index,
                            reason: format!(
                                "{} morph weights but mesh {} has {targets} targets",
                                w.len(),
                                m.index()
                            ),
                        });
                    }
                }
            }
            nodes.push(Node {
                name: n.name().map(str::to_string),
                gltf_index: file_index,
                parent: parent[file_index].map(|p| rig_of[p]),
                children: n.children().map(|c| rig_of[c.index()]).collect(),
                rest,
                rest_matrix,
                mesh: n.mesh().map(|m| m.index()),
                skin: n.skin().map(|s| s.index()),
                camera: n.camera().map(|c| c.index()),
                weights,
                gpu_instances: Vec::new(),
            });
        }

        self.expand_instancing(&mut nodes, &rig_of, &meshes)?;

        let scenes: Vec<Scene> = doc
            .scenes()
            .map(|s| Scene {
                name: s.name().map(str::to_string),
                roots: s.nodes().map(|n| rig_of[n.index()]).collect(),
            })
            .collect();
        for (i, s) in doc.scenes().enumerate() {
            for n in s.nodes() {
                if parent[n.index()].is_some() {
                    return Err(ImportError::Hierarchy {
                        node: n.index(),
                        reason: format!("listed as a root of scene {i} but has a parent"),
                    });
                }
            }
        }
        let default_scene = doc
            .default_scene()
            .map(|s| s.index())
            .or((!scenes.is_empty()).then_some(0));

        let mut skins = Vec::with_capacity(doc.skins().len());
        for skin in doc.skins() {
            skins.push(self.skin(&skin, &rig_of)?);
        }

        let mut rig = Rig {
            nodes,
            scenes,
            default_scene,
            skins,
            meshes,
            materials: Vec::new(),
            images: Vec::new(),
            clips: Vec::new(),
            cameras: doc.cameras().map(|c| camera(&c)).collect(),
        };
        check_skin_scenes(&rig)?;
        check_joint_ranges(&mut rig)?;
        self.materials_and_images(&mut rig)?;
        self.report_unrendered();
        for animation in doc.animations() {
            let clip = self.clip(&animation, &rig, &rig_of)?;
            rig.clips.push(clip);
        }
        Ok(rig)
    }

    /// `EXT_mesh_gpu_instancing`: each instance of an unskinned mesh becomes a child node of
    /// the instancing node whose rest transform is the instance's TRS (appended after the
    /// file's nodes, named `<node>#<k>`, with the file index of the instancing node), and the
    /// instancing node keeps no mesh. A child's world matrix is the node's times the
    /// instance's, which is the extension's rule. A node whose mesh is skinned keeps its
    /// mesh and gets the instance matrices as [`Node::gpu_instances`]: each copy is the
    /// skinned result moved by the instance transform in the node's frame (the rule and
    /// why: [`crate::scene::Instance`]'s module docs).
    fn expand_instancing(
        &mut self,
        nodes: &mut Vec<Node>,
        rig_of: &[usize],
        meshes: &[Mesh],
    ) -> Result<(), ImportError> {
        let instancing = std::mem::take(&mut self.prepared.instancing);
        for inst in &instancing {
            let file_node = inst.node;
            let bad = |reason: String| ImportError::Node {
                node: file_node,
                reason: format!("EXT_mesh_gpu_instancing: {reason}"),
            };
            let mut columns: [Option<Vec<f32>>; 3] = [None, None, None];
            let mut count: Option<usize> = None;
            for (k, (slot, name)) in inst
                .attributes
                .iter()
                .zip(json::INSTANCING_ATTRIBUTES)
                .enumerate()
            {
                let Some(index) = *slot else { continue };
                let Some(accessor) = self.doc.accessors().nth(index) else {
                    return Err(bad(format!("{name} accessor {index} does not exist")));
                };
                let (dims, allowed) = if k == 1 {
                    (Dimensions::Vec4, Allowed::FloatOrNorm)
                } else if self.quantized() {
                    (Dimensions::Vec3, Allowed::DeltaQuantized)
                } else {
                    (Dimensions::Vec3, Allowed::Float)
                };
                let (values, n) =
                    self.read_f32(&accessor, &format!("instance {name}"), &[dims], allowed)?;
                let elements = values.len() / n;
                if let Some(c) = count.filter(|&c| c != elements) {
                    return Err(bad(format!(
                        "{name} has {elements} elements but an earlier attribute has {c}"
                    )));
                }
                count = Some(elements);
                columns[k] = Some(values);
            }
            let Some(count) = count else {
                return Err(bad("no TRANSLATION, ROTATION or SCALE attribute".into()));
            };
            let r = rig_of[file_node];
            let Some(mesh) = nodes[r].mesh else { continue };
            let skinned = nodes[r].skin.is_some()
                && meshes
                    .get(mesh)
                    .is_some_and(|m| m.primitives.iter().any(|p| p.influences.is_some()));
            let [t, q, s] = &columns;
            let base_name = nodes[r]
                .name
                .clone()
                .unwrap_or_else(|| format!("node{file_node}"));
            for i in 0..count {
                let translation = t
                    .as_ref()
                    .map_or(Vec3::ZERO, |v| Vec3::from_slice(&v[i * 3..]));
                let scale = s
                    .as_ref()
                    .map_or(Vec3::ONE, |v| Vec3::from_slice(&v[i * 3..]));
                let rotation = match q {
                    Some(v) => {
                        let q = Quat::from_slice(&v[i * 4..]);
                        if q.length() < 1e-6 {
                            return Err(bad(format!("ROTATION of instance {i} has zero length")));
                        }
                        q.normalize()
                    }
                    None => Quat::IDENTITY,
                };
                if skinned {
                    nodes[r]
                        .gpu_instances
                        .push(Mat4::from_scale_rotation_translation(
                            scale,
                            rotation,
                            translation,
                        ));
                    continue;
                }
                let child = nodes.len();
                nodes.push(Node {
                    name: Some(format!("{base_name}#{i}")),
                    gltf_index: file_node,
                    parent: Some(r),
                    children: Vec::new(),
                    rest: Trs {
                        translation,
                        rotation,
                        scale,
                    },
                    rest_matrix: None,
                    mesh: Some(mesh),
                    skin: None,
                    camera: None,
                    weights: nodes[r].weights.clone(),
                    gpu_instances: Vec::new(),
                });
                nodes[r].children.push(child);
            }
            // No copy at all draws nothing, skinned or not.
            if !skinned || count == 0 {
                nodes[r].mesh = None;
            }
        }
        self.prepared.instancing = instancing;
        Ok(())
    }

    /// Whether the file uses `KHR_mesh_quantization` (wider accessor types allowed).
    pub(super) fn quantized(&self) -> bool {
        self.prepared
            .extensions_used
            .iter()
            .any(|e| e == "KHR_mesh_quantization")
    }

    /// The bytes of a buffer, read on first use.
    pub(super) fn buffer(&mut self, index: usize) -> Result<&[u8], ImportError> {
        if !self.buffers.contains_key(&index) {
            let data = self.load_buffer(index)?;
            self.buffers.insert(index, data);
        }
        Ok(&self.buffers[&index])
    }

    pub(super) fn load_buffer(&mut self, index: usize) -> Result<Cow<'a, [u8]>, ImportError> {
        let buffer = self
            .doc
            .buffers()
            .nth(index)
            .ok_or_else(|| ImportError::Buffer {
                buffer: index,
                reason: "no such buffer".into(),
            })?;
        let declared = buffer.length();
        let short = |actual: usize| ImportError::Buffer {
            buffer: index,
            reason: format!("byteLength is {declared} but only {actual} bytes are available"),
        };
        let data: Cow<'a, [u8]> = match buffer.source() {
            gltf::buffer::Source::Bin if self.is_glb => {
                if index != 0 {
                    return Err(ImportError::Buffer {
                        buffer: index,
                        reason: "no uri, and only buffer 0 may refer to the GLB BIN chunk".into(),
                    });
                }
                Cow::Borrowed(self.blob.ok_or_else(|| ImportError::Buffer {
                    buffer: index,
                    reason: "no uri and the GLB has no BIN chunk".into(),
                })?)
            }
            gltf::buffer::Source::Bin => {
                // In a .gltf the data is "supplied by other means" that we do not have;
                // read it as zeros, as for an accessor without a buffer view.
                if declared > MAX_ZERO_FILLED_COMPONENTS * 4 {
                    return Err(ImportError::Buffer {
                        buffer: index,
                        reason: format!("no uri, and {declared} bytes are too many to zero-fill"),
                    });
                }
                self.warnings
                    .push(ImportWarning::BufferZeroFilled { buffer: index });
                return Ok(Cow::Owned(vec![0; declared]));
            }
            gltf::buffer::Source::Uri(uri) => {
                let pointer = format!("/buffers/{index}");
                match resolve_uri(
                    uri,
                    self.base_dir,
                    &pointer,
                    self.options.allow_outside_paths,
                )? {
                    UriData::Embedded(bytes) => Cow::Owned(bytes),
                    UriData::File(path) => {
                        let bytes = read_file(&path, Some(declared as u64))?;
                        self.decode_budget = self.decode_budget.saturating_add(
                            bytes.len().saturating_mul(DECODED_NUMBERS_PER_INPUT_BYTE),
                        );
                        Cow::Owned(bytes)
                    }
                }
            }
        };
        if data.len() < declared {
            return Err(short(data.len()));
        }
        Ok(match data {
            Cow::Borrowed(b) => Cow::Borrowed(&b[..declared]),
            Cow::Owned(mut v) => {
                v.truncate(declared);
                Cow::Owned(v)
            }
        })
    }

    /// The bytes of a buffer view, bounds-checked against its buffer.
    pub(super) fn view_bytes(&mut self, view: &gltf::buffer::View) -> Result<&[u8], ImportError> {
        let buffer = view.buffer().index();
        let start = view.offset() as u64;
        let end = start.saturating_add(view.length() as u64);
        let data = self.buffer(buffer)?;
        if end > data.len() as u64 {
            return Err(ImportError::ViewOutOfBounds {
                view: view.index(),
                buffer,
                start,
                end,
                len: data.len() as u64,
            });
        }
        Ok(&data[start as usize..end as usize])
    }

    /// Reads every component of an accessor (dense data, then sparse substitution) through
    /// `decode`, after checking its type against `allowed` and `dims`.
    pub(super) fn read<T: Copy>(
        &mut self,
        accessor: &gltf::Accessor,
        usage: &str,
        dims: &[Dimensions],
        allowed: Allowed,
        decode: impl Fn(&[u8], DataType, bool) -> T,
    ) -> Result<(Vec<T>, usize), ImportError> {
        let index = accessor.index();
        if self.unreadable_accessors.contains(&index) {
            return Err(ImportError::Accessor {
                accessor: index,
                usage: usage.to_string(),
                reason: "type or componentType is not a valid glTF value".into(),
            });
        }
        let ty = accessor.data_type();
        let normalized = accessor.normalized();
        let dim = accessor.dimensions();
        let bad = |reason: String| ImportError::Accessor {
            accessor: index,
            usage: usage.to_string(),
            reason,
        };
        if !dims.contains(&dim) {
            let names: Vec<_> = dims.iter().map(|&d| dimension_name(d)).collect();
            return Err(bad(format!(
                "type {} but {} is required",
                dimension_name(dim),
                names.join(" or ")
            )));
        }
        if !allowed.accepts(ty, normalized) {
            return Err(bad(format!(
                "component type {}{} but {} is required",
                component_name(ty),
                if normalized { " normalised" } else { "" },
                allowed.describe()
            )));
        }
        let layout = element_layout(dim, ty);
        let cs = component_size(ty);
        let n = layout.offsets.len();
        let count = accessor.count();
        let total = count
            .checked_mul(n)
            .ok_or_else(|| bad(format!("count {count} overflows")))?;

        let mut out: Vec<T>;
        match accessor.view() {
            Some(view) => {
                let stride = view.stride().unwrap_or(layout.size);
                if stride < layout.size {
                    return Err(bad(format!(
                        "byteStride {stride} of view {} is smaller than the element size {}",
                        view.index(),
                        layout.size
                    )));
                }
                let offset = accessor.offset();
                if offset % cs != 0 || (view.stride().is_some() && stride % cs != 0) {
                    return Err(bad(format!(
                        "byteOffset {offset} or byteStride {stride} not a multiple of the component size {cs}"
                    )));
                }
                // Checked against the view's declared length first (no allocation can depend
                // on an unchecked count); `view_bytes` then checks the view against its buffer.
                let view_len = view.length() as u64;
                if count > 0 {
                    let end = (offset as u64)
                        .saturating_add((stride as u64).saturating_mul(count as u64 - 1))
                        .saturating_add(layout.size as u64);
                    if end > view_len {
                        return Err(ImportError::AccessorOutOfBounds {
                            accessor: index,
                            part: "data",
                            end,
                            len: view_len,
                        });
                    }
                }
                self.spend_budget(total, &bad)?;
                let bytes = self.view_bytes(&view)?;
                out = Vec::with_capacity(total);
                for e in 0..count {
                    let base = offset + e * stride;
                    for &o in &layout.offsets {
                        out.push(decode(&bytes[base + o..base + o + cs], ty, normalized));
                    }
                }
            }
            None => {
                if total > MAX_ZERO_FILLED_COMPONENTS {
                    return Err(bad(format!(
                        "{count} elements without a buffer view exceed the limit of {MAX_ZERO_FILLED_COMPONENTS} numbers"
                    )));
                }
                self.spend_budget(total, &bad)?;
                let zero = decode(&[0u8; 4][..cs], ty, normalized);
                out = vec![zero; total];
            }
        }

        if let Some(sparse) = accessor.sparse() {
            let sparse_count = sparse.count();
            if sparse_count > count {
                return Err(bad(format!(
                    "sparse count {sparse_count} exceeds count {count}"
                )));
            }
            let indices = sparse.indices();
            let index_ty = match indices.index_type() {
                gltf::accessor::sparse::IndexType::U8 => DataType::U8,
                gltf::accessor::sparse::IndexType::U16 => DataType::U16,
                gltf::accessor::sparse::IndexType::U32 => DataType::U32,
            };
            let isz = component_size(index_ty);
            let ioffset = indices.offset();
            let ibytes = self.view_bytes(&indices.view())?;
            check_packed_span(
                index,
                "sparse indices",
                ioffset,
                isz,
                sparse_count,
                ibytes.len(),
            )?;
            let targets: Vec<u32> = (0..sparse_count)
                .map(|i| {
                    decode_u32(
                        &ibytes[ioffset + i * isz..ioffset + (i + 1) * isz],
                        index_ty,
                    )
                })
                .collect();
            for (i, &t) in targets.iter().enumerate() {
                if t as usize >= count {
                    return Err(bad(format!("sparse index {t} (entry {i}) ≥ count {count}")));
                }
                if i > 0 && t <= targets[i - 1] {
                    return Err(bad(format!(
                        "sparse indices not strictly increasing at entry {i}"
                    )));
                }
            }
            let values = sparse.values();
            let voffset = values.offset();
            let vbytes = self.view_bytes(&values.view())?;
            check_packed_span(
                index,
                "sparse values",
                voffset,
                layout.size,
                sparse_count,
                vbytes.len(),
            )?;
            for (i, &t) in targets.iter().enumerate() {
                let base = voffset + i * layout.size;
                for (c, &o) in layout.offsets.iter().enumerate() {
                    out[t as usize * n + c] =
                        decode(&vbytes[base + o..base + o + cs], ty, normalized);
                }
            }
        }
        Ok((out, n))
    }

    /// Takes `numbers` from the decode budget, or fails when too little is left.
    pub(super) fn spend_budget(
        &mut self,
        numbers: usize,
        bad: &dyn Fn(String) -> ImportError,
    ) -> Result<(), ImportError> {
        if numbers > self.decode_budget {
            return Err(bad(format!(
                "{numbers} numbers exceed what is left of the decode budget ({}): accessors alias too much data",
                self.decode_budget
            )));
        }
        self.decode_budget -= numbers;
        Ok(())
    }

    /// Reads numbers, rejecting NaN and infinities.
    pub(super) fn read_f32(
        &mut self,
        accessor: &gltf::Accessor,
        usage: &str,
        dims: &[Dimensions],
        allowed: Allowed,
    ) -> Result<(Vec<f32>, usize), ImportError> {
        let (values, n) = self.read(accessor, usage, dims, allowed, decode_f32)?;
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(ImportError::NonFinite {
                accessor: accessor.index(),
                usage: usage.to_string(),
                element: i / n.max(1),
            });
        }
        Ok((values, n))
    }

    /// Reads `VEC3` elements of the component types `allowed`.
    pub(super) fn read_vec3_as(
        &mut self,
        accessor: &gltf::Accessor,
        usage: &str,
        allowed: Allowed,
    ) -> Result<Vec<Vec3>, ImportError> {
        let (v, _) = self.read_f32(accessor, usage, &[Dimensions::Vec3], allowed)?;
        Ok(v.chunks_exact(3).map(Vec3::from_slice).collect())
    }

    /// The component types allowed for a vertex attribute use: the core rule, or the wider
    /// one of `KHR_mesh_quantization` when the file uses it.
    pub(super) fn allowed(&self, core: Allowed, quantized: Allowed) -> Allowed {
        if self.quantized() {
            quantized
        } else {
            core
        }
    }
}

/// Checks that `count` tightly packed elements of `size` bytes from `offset` lie inside a
/// view of `len` bytes (sparse indices and values are packed).
fn check_packed_span(
    accessor: usize,
    part: &'static str,
    offset: usize,
    size: usize,
    count: usize,
    len: usize,
) -> Result<(), ImportError> {
    let end = (offset as u64).saturating_add((size as u64).saturating_mul(count as u64));
    if end > len as u64 {
        return Err(ImportError::AccessorOutOfBounds {
            accessor,
            part,
            end,
            len: len as u64,
        });
    }
    Ok(())
}
