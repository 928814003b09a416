//! What rigblend implements of glTF, and the warnings for what a file uses beyond it.
//!
//! Never silent: every extension a file uses that is not in [`SUPPORTED_EXTENSIONS`], every
//! primitive mode that is not drawn and every material feature that is not rendered (see
//! [`MaterialFeature::is_rendered`]) becomes one [`ImportWarning`]. A file that *requires*
//! an unsupported extension is rejected ([`ImportError::UnsupportedExtension`]), as the
//! specification asks. Supporting an extension is one line here; supporting a material
//! feature is one arm of [`MaterialFeature::is_rendered`].

#[allow(clippy::wildcard_imports)]
use super::*;
use error::MaterialFeature;
use serde_json::Value;

/// glTF extensions rigblend implements; any other one a file uses is a warning, and any
/// other one it requires an error.
pub const SUPPORTED_EXTENSIONS: &[&str] = &[
    // Instance transforms per node: child nodes for unskinned meshes, Node::gpu_instances
    // (copies of the skinned result) for skinned ones.
    "EXT_mesh_gpu_instancing",
    // Integer and normalised integer vertex attributes.
    "KHR_mesh_quantization",
    // The base colour is the colour (shading::unlit in docs/render-spec.md).
    "KHR_materials_unlit",
    // A scale of the emissive factor.
    "KHR_materials_emissive_strength",
    // Offset, rotation, scale and texCoord override per texture (on occlusionTexture and
    // normalTexture read from the JSON: gltf 1.4 exposes it on textureInfo only).
    "KHR_texture_transform",
];

/// Whether rigblend implements the extension `name`.
#[must_use]
pub fn is_supported_extension(name: &str) -> bool {
    SUPPORTED_EXTENSIONS.contains(&name)
}

/// The extensions a file uses: `extensionsUsed`, and every key of every `extensions` object
/// (a writer that forgot to list one is still caught), sorted and without duplicates.
pub(super) fn extensions_used(root: &serde_json::Map<String, Value>) -> Vec<String> {
    fn walk(v: &Value, out: &mut Vec<String>) {
        match v {
            Value::Object(o) => {
                for (k, child) in o {
                    if k == "extensions" {
                        if let Value::Object(ext) = child {
                            out.extend(ext.keys().cloned());
                        }
                    }
                    walk(child, out);
                }
            }
            Value::Array(a) => a.iter().for_each(|c| walk(c, out)),
            _ => {}
        }
    }
    let mut names: Vec<String> = root
        .get("extensionsUsed")
        .and_then(Value::as_array)
        .map(|a| {
            a.iter()
                .filter_map(Value::as_str)
                .map(str::to_string)
                .collect()
        })
        .unwrap_or_default();
    for (k, v) in root {
        if k != "extensionsUsed" && k != "extensionsRequired" {
            if k == "extensions" {
                if let Value::Object(ext) = v {
                    names.extend(ext.keys().cloned());
                }
            }
            walk(v, &mut names);
        }
    }
    names.sort();
    names.dedup();
    names
}

/// Checks `extensionsRequired` against [`SUPPORTED_EXTENSIONS`] and removes it from the JSON
/// (the `gltf` crate knows none of ours and would reject them), then warns once for each
/// unsupported extension the file uses. Returns the names of the extensions used.
pub(super) fn check_extensions(
    root: &mut serde_json::Map<String, Value>,
    warnings: &mut Vec<ImportWarning>,
) -> Result<Vec<String>, ImportError> {
    if let Some(required) = root.remove("extensionsRequired") {
        let Value::Array(required) = required else {
            return Err(ImportError::Validation {
                pointer: "/extensionsRequired".into(),
                reason: "invalid value".into(),
                more: 0,
            });
        };
        for (index, name) in required.iter().enumerate() {
            let Some(name) = name.as_str() else {
                return Err(ImportError::Validation {
                    pointer: format!("/extensionsRequired/{index}"),
                    reason: "invalid value".into(),
                    more: 0,
                });
            };
            if !is_supported_extension(name) {
                return Err(ImportError::UnsupportedExtension {
                    name: name.to_string(),
                    index,
                });
            }
        }
    }
    let used = extensions_used(root);
    for name in &used {
        if !is_supported_extension(name) {
            warnings.push(ImportWarning::UnsupportedExtension { name: name.clone() });
        }
    }
    Ok(used)
}

/// The file's name of a primitive mode that rigblend does not draw, or `None` for the
/// triangle modes (strips and fans are converted to lists).
pub(super) fn undrawn_mode_name(mode: gltf::mesh::Mode) -> Option<&'static str> {
    use gltf::mesh::Mode;
    match mode {
        Mode::Points => Some("POINTS"),
        Mode::Lines => Some("LINES"),
        Mode::LineLoop => Some("LINE_LOOP"),
        Mode::LineStrip => Some("LINE_STRIP"),
        Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan => None,
    }
}

/// The material features `m` uses, in a fixed order (whether rendered or not). A texture's
/// `texCoord` set is listed only for textures that are themselves rendered, so a texture
/// that is not shown at all gives one warning, not two.
fn material_features(m: &gltf::Material) -> Vec<MaterialFeature> {
    let mut out = Vec::new();
    match m.alpha_mode() {
        gltf::material::AlphaMode::Opaque => {}
        gltf::material::AlphaMode::Mask => out.push(MaterialFeature::AlphaMask),
        gltf::material::AlphaMode::Blend => out.push(MaterialFeature::AlphaBlend),
    }
    let pbr = m.pbr_metallic_roughness();
    // (slot name, the slot's own feature — none for the base colour —, texCoord set)
    let mut slots: Vec<(&'static str, Option<MaterialFeature>, u32)> = Vec::new();
    if let Some(t) = pbr.base_color_texture() {
        slots.push(("baseColorTexture", None, t.tex_coord()));
    }
    if let Some(t) = pbr.metallic_roughness_texture() {
        let f = MaterialFeature::MetallicRoughnessTexture;
        slots.push(("metallicRoughnessTexture", Some(f), t.tex_coord()));
    }
    if let Some(t) = m.normal_texture() {
        let f = MaterialFeature::NormalTexture;
        slots.push(("normalTexture", Some(f), t.tex_coord()));
    }
    if let Some(t) = m.occlusion_texture() {
        let f = MaterialFeature::OcclusionTexture;
        slots.push(("occlusionTexture", Some(f), t.tex_coord()));
    }
    if let Some(t) = m.emissive_texture() {
        let f = MaterialFeature::EmissiveTexture;
        slots.push(("emissiveTexture", Some(f), t.tex_coord()));
    }
    out.extend(slots.iter().filter_map(|&(_, f, _)| f));
    if m.emissive_factor() != [0.0; 3] {
        out.push(MaterialFeature::Emissive);
    }
    for (slot, feature, set) in slots {
        if feature.is_none_or(MaterialFeature::is_rendered) {
            out.push(MaterialFeature::TexCoordSet { slot, set });
        }
    }
    out
}

impl Importer<'_> {
    /// Warns about what the document uses and the renderer does not show: primitive modes,
    /// material features and cameras without a node.
    pub(super) fn report_unrendered(&mut self) {
        let doc = self.doc;
        for mesh in doc.meshes() {
            for p in mesh.primitives() {
                if let Some(mode) = undrawn_mode_name(p.mode()) {
                    self.warnings.push(ImportWarning::PrimitiveNotDrawn {
                        mesh: mesh.index(),
                        primitive: p.index(),
                        mode,
                    });
                }
            }
        }
        for m in doc.materials() {
            let Some(material) = m.index() else { continue };
            for feature in material_features(&m) {
                if !feature.is_rendered() {
                    self.warnings
                        .push(ImportWarning::MaterialFeatureIgnored { material, feature });
                }
            }
        }
        let mut carried = vec![false; doc.cameras().len()];
        for n in doc.nodes() {
            if let Some(c) = n.camera() {
                carried[c.index()] = true;
            }
        }
        for (camera, _) in carried.iter().enumerate().filter(|(_, &c)| !c) {
            self.warnings
                .push(ImportWarning::CameraWithoutNode { camera });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load_json(json: &str) -> Result<(Rig, Vec<ImportWarning>), ImportError> {
        load_slice_with_warnings(json.as_bytes(), None)
    }

    #[test]
    fn unknown_extensions_warn_once_and_required_ones_fail() {
        let json = r#"{"asset":{"version":"2.0"},
            "extensionsUsed":["KHR_materials_sheen","EXT_mesh_gpu_instancing"],
            "nodes":[{"extensions":{"KHR_lights_punctual":{"light":0}}}],
            "materials":[{"extensions":{"KHR_materials_sheen":{}}}]}"#;
        let (_, warnings) = load_json(json).unwrap();
        let names: Vec<String> = warnings.iter().map(ToString::to_string).collect();
        assert_eq!(
            names,
            [
                "extension KHR_lights_punctual is not supported: what it adds is ignored",
                "extension KHR_materials_sheen is not supported: what it adds is ignored",
            ],
            "one warning per unsupported name, also when missing from extensionsUsed; none for a supported one"
        );

        let required = r#"{"asset":{"version":"2.0"},
            "extensionsUsed":["KHR_mesh_quantization","KHR_draco_mesh_compression"],
            "extensionsRequired":["KHR_mesh_quantization","KHR_draco_mesh_compression"]}"#;
        let err = load_json(required).unwrap_err();
        assert!(
            matches!(&err, ImportError::UnsupportedExtension { name, index: 1 } if name == "KHR_draco_mesh_compression"),
            "{err}"
        );
        let supported = r#"{"asset":{"version":"2.0"},
            "extensionsUsed":["KHR_mesh_quantization"],"extensionsRequired":["KHR_mesh_quantization"]}"#;
        let (_, warnings) = load_json(supported).unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
    }

    #[test]
    fn material_features_warn_only_when_not_rendered() {
        let json = r#"{"asset":{"version":"2.0"},
            "images":[{"uri":"missing.png"}],"textures":[{"source":0}],
            "materials":[
              {"pbrMetallicRoughness":{"baseColorTexture":{"index":0}}},
              {"alphaMode":"MASK","emissiveFactor":[1,0,0],
               "pbrMetallicRoughness":{"baseColorTexture":{"index":0,"texCoord":2}},
               "normalTexture":{"index":0}},
              {"alphaMode":"BLEND","occlusionTexture":{"index":0}}],
            "cameras":[{"type":"perspective","perspective":{"yfov":1,"znear":0.1}}]}"#;
        let dir = std::env::temp_dir().join(format!("rigblend-support-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let got = load_slice_with_warnings(json.as_bytes(), Some(&dir));
        std::fs::remove_dir_all(&dir).unwrap();
        let (_, warnings) = got.unwrap();
        let kinds: Vec<String> = warnings.iter().map(ToString::to_string).collect();
        let expected = [
            "/materials/1: baseColorTexture on TEXCOORD_2 (read from TEXCOORD_0) is not rendered",
        ];
        for e in expected {
            assert!(kinds.iter().any(|k| k == e), "missing {e:?} in {kinds:#?}");
        }
        assert!(
            kinds.iter().all(|k| !k.starts_with("/materials/0")),
            "material 0 uses only what is rendered: {kinds:#?}"
        );
        // MASK and BLEND (depth peeling), emission and occlusion (PBR) and normal maps are
        // rendered: no word about them.
        assert!(
            kinds.iter().all(|k| !k.contains("alphaMode")
                && !k.contains("emissive")
                && !k.contains("occlusion")
                && !k.contains("normalTexture")),
            "{kinds:#?}"
        );
        assert!(kinds
            .iter()
            .any(|k| k == "/cameras/0: no node carries it, so it cannot be used"));
        assert!(
            warnings
                .iter()
                .any(|w| matches!(w, ImportWarning::ImageDropped { image: 0, .. })),
            "a missing texture file is a warning: {kinds:#?}"
        );
    }

    /// A GLB of `json` (with `"buffers":[{"byteLength": bin.len()}]` added) and `bin`.
    fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
        let mut bin = bin.to_vec();
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        let json = json.replacen(
            '{',
            &format!("{{\"buffers\":[{{\"byteLength\":{}}}],", bin.len()),
            1,
        );
        glb::assemble(json.as_bytes(), Some(&bin)).unwrap()
    }

    /// One triangle (float positions) instanced by node 0 with the attribute accessors
    /// given in `attributes` (accessors 1.. over view 1, the rest of the BIN chunk); with
    /// `skinned`, the triangle has joint influences and node 0 a skin.
    fn instanced(extra_bin: &[u8], accessors: &str, attributes: &str, skinned: bool) -> Vec<u8> {
        let mut bin: Vec<u8> = [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0]
            .iter()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        let extra_len = extra_bin.len().max(4);
        bin.extend_from_slice(extra_bin);
        bin.resize(36 + extra_len, 0);
        let (skin, skin_views, skin_accessors, influences) = if skinned {
            bin.extend([0u8; 12]); // JOINTS_0: joint 0
            for _ in 0..3 {
                bin.extend([1.0f32, 0.0, 0.0, 0.0].iter().flat_map(|x| x.to_le_bytes()));
            }
            let first = 1 + accessors.matches("bufferView").count();
            (
                r#","skin":0"#.to_string(),
                format!(
                    r#",{{"buffer":0,"byteOffset":{},"byteLength":12}},
                       {{"buffer":0,"byteOffset":{},"byteLength":48}}"#,
                    36 + extra_len,
                    48 + extra_len
                ),
                r#",{"bufferView":2,"componentType":5121,"count":3,"type":"VEC4"},
                   {"bufferView":3,"componentType":5126,"count":3,"type":"VEC4"}"#
                    .to_string(),
                format!(r#","JOINTS_0":{first},"WEIGHTS_0":{}"#, first + 1),
            )
        } else {
            Default::default()
        };
        let json = format!(
            r#"{{"asset":{{"version":"2.0"}},"extensionsUsed":["EXT_mesh_gpu_instancing"],
            "bufferViews":[{{"buffer":0,"byteLength":36}},
                           {{"buffer":0,"byteOffset":36,"byteLength":{extra_len}}}{skin_views}],
            "accessors":[{{"bufferView":0,"componentType":5126,"count":3,"type":"VEC3",
                           "min":[0,0,0],"max":[1,1,0]}}{accessors}{skin_accessors}],
            "meshes":[{{"primitives":[{{"attributes":{{"POSITION":0{influences}}}}}]}}],
            "nodes":[{{"mesh":0,"translation":[0,0,5]{skin},
                       "extensions":{{"EXT_mesh_gpu_instancing":{{"attributes":{{{attributes}}}}}}}}},
                     {{}}],
            "skins":[{{"joints":[1]}}],
            "scenes":[{{"nodes":[0,1]}}]}}"#
        );
        glb(&json, &bin)
    }

    #[test]
    fn instances_become_child_nodes_with_their_transforms() {
        let extra: Vec<u8> = [10.0f32, 0.0, 0.0, 20.0, 0.0, 0.0, 30.0, 0.0, 0.0]
            .iter()
            .flat_map(|x| x.to_le_bytes())
            .chain([0i16, 0, 23170, 23170].iter().flat_map(|x| x.to_le_bytes()))
            .chain([0i16, 0, 0, 32767].iter().flat_map(|x| x.to_le_bytes()))
            .chain([0i16, 0, 0, 32767].iter().flat_map(|x| x.to_le_bytes()))
            .collect();
        let accessors = r#",{"bufferView":1,"componentType":5126,"count":3,"type":"VEC3"},
            {"bufferView":1,"byteOffset":36,"componentType":5122,"normalized":true,"count":3,"type":"VEC4"}"#;
        let file = instanced(&extra, accessors, r#""TRANSLATION":1,"ROTATION":2"#, false);
        let (rig, warnings) = load_slice_with_warnings(&file, None).unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
        let instances = rig.instances().unwrap();
        assert_eq!(instances.len(), 3, "one drawn instance per element");
        let parent = &rig.nodes[0];
        assert_eq!(
            parent.mesh, None,
            "the instancing node draws through its children"
        );
        assert_eq!(parent.children.len(), 3);
        for (k, &c) in parent.children.iter().enumerate() {
            let child = &rig.nodes[c];
            assert_eq!(child.parent, Some(0));
            assert_eq!(child.mesh, Some(0));
            assert_eq!(child.gltf_index, 0, "messages name the instancing node");
            assert_eq!(child.name.as_deref(), Some(format!("node0#{k}").as_str()));
            assert_eq!(
                child.rest.translation,
                Vec3::new(10.0 * (k + 1) as f32, 0.0, 0.0)
            );
        }
        let q = rig.nodes[parent.children[0]].rest.rotation;
        assert!(
            (q.z - std::f32::consts::FRAC_1_SQRT_2).abs() < 1e-4,
            "normalised SHORT rotation, renormalised: {q:?}"
        );
        assert_eq!(rig.nodes[parent.children[1]].rest.rotation, Quat::IDENTITY);
        assert_eq!(rig.nodes[parent.children[0]].rest.scale, Vec3::ONE);

        // The budgets count the instances: 3 instances of 3 vertices.
        let mut options = LoadOptions::default();
        options.limits.max_instanced_vertices = 8;
        let err = load_slice_with_options(&file, None, &options).unwrap_err();
        assert!(
            matches!(
                err,
                ImportError::Limit {
                    limit: Limit::InstancedVertices,
                    value: 9,
                    ..
                }
            ),
            "{err}"
        );
        options.limits = LoadLimits {
            max_nodes: 4,
            ..LoadLimits::default()
        };
        let err = load_slice_with_options(&file, None, &options).unwrap_err();
        assert!(
            matches!(
                err,
                ImportError::Limit {
                    limit: Limit::Nodes,
                    value: 5,
                    ..
                }
            ),
            "2 nodes and 3 instances: {err}"
        );
    }

    #[test]
    fn instancing_errors_and_the_skinned_case() {
        let t: Vec<u8> = [1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0]
            .iter()
            .flat_map(|x| x.to_le_bytes())
            .collect();
        let two = r#",{"bufferView":1,"componentType":5126,"count":2,"type":"VEC3"},
            {"bufferView":1,"componentType":5126,"count":1,"type":"VEC3"}"#;
        let mismatched = instanced(&t, two, r#""TRANSLATION":1,"SCALE":2"#, false);
        let err = load_slice(&mismatched, None).unwrap_err();
        assert!(
            err.to_string()
                .starts_with("/nodes/0: EXT_mesh_gpu_instancing: SCALE has 1 elements"),
            "{err}"
        );
        let missing = instanced(&t, two, r#""TRANSLATION":7"#, false);
        let err = load_slice(&missing, None).unwrap_err();
        assert_eq!(
            err.to_string(),
            "invalid glTF at /nodes/0/extensions/EXT_mesh_gpu_instancing/attributes/TRANSLATION: index out of bounds"
        );
        let one = r#",{"bufferView":1,"componentType":5126,"count":2,"type":"VEC3"}"#;
        let skinned = instanced(&t, one, r#""TRANSLATION":1"#, true);
        let (rig, warnings) = load_slice_with_warnings(&skinned, None).unwrap();
        assert_eq!(
            warnings,
            [],
            "a skinned instanced mesh is drawn per instance"
        );
        // The node keeps its mesh and skin, and one matrix per instance; no child nodes.
        let n = rig.nodes.iter().position(|n| n.gltf_index == 0).unwrap();
        assert_eq!(
            rig.nodes.len(),
            2,
            "no node added for a skinned mesh's instances"
        );
        assert!(rig.nodes[n].mesh.is_some() && rig.nodes[n].skin.is_some());
        assert_eq!(
            rig.nodes[n].gpu_instances,
            [
                Mat4::from_translation(Vec3::new(1.0, 2.0, 3.0)),
                Mat4::from_translation(Vec3::new(4.0, 5.0, 6.0))
            ]
        );
        let instances = rig.instances().unwrap();
        assert_eq!(instances.len(), 2, "one instance per copy");
        for (k, inst) in instances.iter().enumerate() {
            assert!(inst.is_skinned());
            assert_eq!(inst.copy.map(|(c, _)| c), Some(k));
            assert_eq!(
                inst.copy.map(|(_, m)| m),
                Some(rig.nodes[n].gpu_instances[k])
            );
        }
        let zero_length = instanced(
            &[0u8; 32],
            r#",{"bufferView":1,"componentType":5126,"count":2,"type":"VEC4"}"#,
            r#""ROTATION":1"#,
            true,
        );
        let err = load_slice(&zero_length, None).unwrap_err();
        assert!(
            err.to_string()
                .contains("ROTATION of instance 0 has zero length"),
            "malformed data on a skinned mesh stays an error: {err}"
        );
    }

    #[test]
    fn quantized_attributes_decode_per_the_extension() {
        // POSITION as unnormalised SHORT, NORMAL as normalised BYTE (padded to 4 bytes),
        // TEXCOORD_0 as unnormalised UNSIGNED_BYTE, a morph POSITION delta as normalised
        // SHORT; the file uses KHR_mesh_quantization.
        let mut bin = Vec::new();
        for p in [[0i16, 0, 0, 0], [100, 0, 0, 0], [0, 200, 0, 0]] {
            bin.extend(p.iter().flat_map(|x| x.to_le_bytes())); // 8-byte stride
        }
        for n in [[0i8, 0, 127, 0], [0, 127, 0, 0], [-128, 0, 0, 0]] {
            bin.extend(n.iter().map(|&x| x as u8));
        }
        for uv in [[0u8, 0, 0, 0], [2, 0, 0, 0], [0, 3, 0, 0]] {
            bin.extend(uv); // VEC2 of bytes, 4-byte stride
        }
        for d in [[0i16, 0, 0, 0], [0, 0, 32767, 0], [-32768, 0, 0, 0]] {
            bin.extend(d.iter().flat_map(|x| x.to_le_bytes()));
        }
        assert_eq!(bin.len(), 72);
        let json = r#"{"asset":{"version":"2.0"},
            "extensionsUsed":["KHR_mesh_quantization"],"extensionsRequired":["KHR_mesh_quantization"],
            "bufferViews":[{"buffer":0,"byteLength":24,"byteStride":8},
                           {"buffer":0,"byteOffset":24,"byteLength":12,"byteStride":4},
                           {"buffer":0,"byteOffset":36,"byteLength":12,"byteStride":4},
                           {"buffer":0,"byteOffset":48,"byteLength":24,"byteStride":8}],
            "accessors":[{"bufferView":0,"componentType":5122,"count":3,"type":"VEC3","min":[0,0,0],"max":[100,200,0]},
                         {"bufferView":1,"componentType":5120,"normalized":true,"count":3,"type":"VEC3"},
                         {"bufferView":2,"componentType":5121,"count":3,"type":"VEC2"},
                         {"bufferView":3,"componentType":5122,"normalized":true,"count":3,"type":"VEC3"}],
            "meshes":[{"primitives":[{"attributes":{"POSITION":0,"NORMAL":1,"TEXCOORD_0":2},
                                      "targets":[{"POSITION":3}]}]}]}"#;
        let file = glb(json, &bin);
        let (rig, warnings) = load_slice_with_warnings(&file, None).unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
        let p = &rig.meshes[0].primitives[0];
        assert_eq!(
            p.positions[1],
            Vec3::new(100.0, 0.0, 0.0),
            "integers as their value"
        );
        assert_eq!(p.positions[2], Vec3::new(0.0, 200.0, 0.0));
        let n = p.normals.as_ref().unwrap();
        assert_eq!(
            (n[0], n[2]),
            (Vec3::Z, -Vec3::X),
            "normalised BYTE: max(c / 127, -1)"
        );
        let uv = p.uvs.as_ref().unwrap();
        assert_eq!((uv[1], uv[2]), (Vec2::new(2.0, 0.0), Vec2::new(0.0, 3.0)));
        let d = p.targets[0].positions.as_ref().unwrap();
        assert_eq!((d[1], d[2]), (Vec3::Z, -Vec3::X));

        // The same file without the extension is rejected: core glTF allows only FLOAT
        // positions.
        let core = json
            .replace(r#""extensionsUsed":["KHR_mesh_quantization"],"extensionsRequired":["KHR_mesh_quantization"],"#, "");
        let err = load_slice(&glb(&core, &bin), None).unwrap_err();
        assert!(
            matches!(&err, ImportError::Accessor { accessor: 0, usage, .. } if usage == "POSITION"),
            "{err}"
        );
        // Normals stay normalised signed integers even with the extension.
        let bad_normal = json.replace(
            r#"{"bufferView":1,"componentType":5120,"normalized":true"#,
            r#"{"bufferView":1,"componentType":5121,"normalized":true"#,
        );
        let err = load_slice(&glb(&bad_normal, &bin), None).unwrap_err();
        assert!(
            matches!(&err, ImportError::Accessor { accessor: 1, .. }),
            "UNSIGNED_BYTE normals are not allowed: {err}"
        );
    }
}
