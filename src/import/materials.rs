//! Materials, textures and decoded images.

#[allow(clippy::wildcard_imports)]
use super::*;

impl Importer<'_> {
    pub(super) fn materials_and_images(&mut self, rig: &mut Rig) -> Result<(), ImportError> {
        let doc = self.doc;
        let mut image_slot: HashMap<usize, Option<usize>> = HashMap::new();
        for m in doc.materials() {
            let pbr = m.pbr_metallic_roughness();
            let factor = Vec4::from_array(pbr.base_color_factor());
            let mut base_color_texture = None;
            if let Some(info) = pbr.base_color_texture().filter(|i| {
                !self
                    .prepared
                    .sourceless_textures
                    .contains(&i.texture().index())
            }) {
                let texture = info.texture();
                let image = texture.source();
                let file_image = image.index();
                let slot = match image_slot.get(&file_image) {
                    Some(&s) => s,
                    None => {
                        let s = match self.decode_image(&image) {
                            Ok(img) => {
                                rig.images.push(img);
                                Some(rig.images.len() - 1)
                            }
                            Err(reason) => {
                                self.warnings.push(ImportWarning::ImageDropped {
                                    image: file_image,
                                    reason,
                                });
                                None
                            }
                        };
                        image_slot.insert(file_image, s);
                        s
                    }
                };
                if let Some(slot) = slot {
                    let sampler = texture.sampler();
                    let wrap = |w| match w {
                        gltf::texture::WrappingMode::ClampToEdge => Wrap::ClampToEdge,
                        gltf::texture::WrappingMode::MirroredRepeat => Wrap::MirroredRepeat,
                        gltf::texture::WrappingMode::Repeat => Wrap::Repeat,
                    };
                    base_color_texture = Some(TextureRef {
                        image: slot,
                        texcoord: info.tex_coord(),
                        wrap_u: wrap(sampler.wrap_s()),
                        wrap_v: wrap(sampler.wrap_t()),
                        filter: match sampler.mag_filter() {
                            Some(gltf::texture::MagFilter::Nearest) => Filter::Nearest,
                            _ => Filter::Linear,
                        },
                    });
                }
            }
            rig.materials.push(Material {
                name: m.name().map(str::to_string),
                base_color_factor: factor,
                base_color_texture,
                double_sided: m.double_sided(),
                alpha_mode: match m.alpha_mode() {
                    gltf::material::AlphaMode::Opaque => AlphaMode::Opaque,
                    gltf::material::AlphaMode::Mask => {
                        AlphaMode::Mask(m.alpha_cutoff().unwrap_or(0.5))
                    }
                    gltf::material::AlphaMode::Blend => AlphaMode::Blend,
                },
            });
        }
        Ok(())
    }

    /// Reads and decodes one image; the error is a reason for the warning.
    pub(super) fn decode_image(&mut self, image: &gltf::Image) -> Result<Image, String> {
        if self.prepared.malformed_images.contains(&image.index()) {
            return Err("needs a uri, or a bufferView with a mimeType".into());
        }
        let (bytes, name): (Cow<[u8]>, Option<String>) = match image.source() {
            gltf::image::Source::View { view, .. } => (
                Cow::Owned(self.view_bytes(&view).map_err(|e| e.to_string())?.to_vec()),
                image.name().map(str::to_string),
            ),
            gltf::image::Source::Uri { uri, .. } => {
                let pointer = format!("/images/{}", image.index());
                let data =
                    match resolve_uri(uri, self.base_dir, &pointer).map_err(|e| e.to_string())? {
                        UriData::Embedded(b) => b,
                        UriData::File(path) => read_file(&path, None).map_err(|e| e.to_string())?,
                    };
                let name = image
                    .name()
                    .map(str::to_string)
                    .or_else(|| (!uri.starts_with("data:")).then(|| uri.to_string()));
                (Cow::Owned(data), name)
            }
        };
        let mut reader = image::io::Reader::new(Cursor::new(&bytes[..]))
            .with_guessed_format()
            .map_err(|e| e.to_string())?;
        let mut limits = image::io::Limits::default();
        limits.max_image_width = Some(MAX_IMAGE_SIDE);
        limits.max_image_height = Some(MAX_IMAGE_SIDE);
        limits.max_alloc = Some(u64::from(MAX_IMAGE_SIDE) * u64::from(MAX_IMAGE_SIDE) * 4);
        reader.limits(limits);
        let decoded = reader.decode().map_err(|e| e.to_string())?.to_rgba8();
        Ok(Image {
            name,
            width: decoded.width(),
            height: decoded.height(),
            rgba8: decoded.into_raw(),
        })
    }
}
