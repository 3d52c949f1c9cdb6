//! glTF 2.0 loading (`.gltf` with embedded or external buffers, `.glb`).
//!
//! What is read: the default scene's node hierarchy (scene 0 if no default, all root nodes
//! if there are no scenes), triangle meshes (lists, strips and fans; point and line
//! primitives are skipped with a warning) with normals, first UV set, first joint/weight
//! set and morph targets; skins; the first perspective camera met in traversal order (the
//! scene camera); `KHR_lights_punctual` point and spot lights; the first animation clip
//! (translation, rotation, scale and morph-weight channels; STEP, LINEAR and CUBICSPLINE).
//!
//! Material mapping: `baseColorFactor`/`baseColorTexture` → base colour/texture;
//! `metallicFactor >= 0.5` → mirror with reflectance = base colour; roughness r →
//! specular `0.04 · (1 - r)` and Phong exponent `2 / max(r⁴, 1e-4) - 2`;
//! `KHR_materials_transmission` → transmission; `KHR_materials_ior` → ior (default 1.5);
//! `emissiveFactor · KHR_materials_emissive_strength` → emission; `doubleSided`. Primitives
//! without a material get the crate's light grey diffuse material rather than glTF's
//! default (which is fully metallic and would turn every such mesh into a mirror).
//!
//! Skinned meshes ignore their own node's transform, as the glTF specification requires:
//! their palette entries are `world(joint) · inverseBindMatrix`.

use std::collections::HashMap;
use std::path::Path;

use glam::{Mat4, Quat, Vec3};
use gltf::json::extensions::scene::khr_lights_punctual::Type as LightType;
use gltf::json::validation::{Checked, Error as ValidationError};
use gltf::mesh::Mode;

use crate::scene::animation::{
    CameraSource, Channel, ChannelTarget, Interpolation, Keyframes, LightSource, PaletteSource,
    RigNode,
};
use crate::scene::builder::{SceneBuilder, Timing, DEFAULT_RESOLUTION};
use crate::scene::error::{
    absolute, missing_reference, readable_file, SceneError, SceneWarning, SourceLocation,
};
use crate::scene::geometry::{Binding, MeshData, MorphTarget};
use crate::scene::light::{Light, LightKind};
use crate::scene::material::{Material, Texture};
use crate::scene::Scene;

/// Loads one glTF file as a scene.
/// Whether a glTF URI names a file relative to the glTF (not a data URI or another scheme).
fn is_relative_file_uri(uri: &str) -> bool {
    !uri.contains(':')
}

/// The file path of a relative glTF URI: URIs are percent-encoded (`my%20mesh.bin`).
fn relative_uri_path(uri: &str) -> String {
    urlencoding::decode(uri).map_or_else(|_| uri.to_string(), |decoded| decoded.into_owned())
}

pub(crate) fn load_scene(path: &Path) -> Result<Scene, SceneError> {
    let mut builder = SceneBuilder::default();
    import(&mut builder, path, None, None)?;
    builder.finish(
        path,
        Timing {
            start: None,
            end: None,
            frame_rate: None,
        },
    )
}

/// Adds the file's scene to `builder`, its root nodes under `parent` (a TOML object's node);
/// `material_override` replaces every material when given.
pub(crate) fn import(
    builder: &mut SceneBuilder,
    path: &Path,
    parent: Option<usize>,
    material_override: Option<u32>,
) -> Result<(), SceneError> {
    let bytes = std::fs::read(path).map_err(|source| SceneError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let unchecked = gltf::Gltf::from_slice_without_validation(&bytes)
        .map_err(|error| convert_error(path, error))?;
    if let Some((field, reason)) = unsafe_for_validation(unchecked.document.as_json()) {
        return Err(SceneError::Invalid {
            at: SourceLocation::file(path),
            field,
            reason: reason.into(),
        });
    }
    let gltf = gltf::Gltf {
        document: gltf::Document::from_json(unchecked.document.into_json())
            .map_err(|error| convert_error(path, error))?,
        blob: unchecked.blob,
    };
    let base = path.parent();
    // gltf's own error for a missing external buffer does not say which file it wanted.
    for buffer in gltf.document.buffers() {
        if let gltf::buffer::Source::Uri(uri) = buffer.source() {
            let file = base.unwrap_or(Path::new("")).join(relative_uri_path(uri));
            if is_relative_file_uri(uri) {
                readable_file(&file).map_err(|source| {
                    missing_reference(
                        SourceLocation::file(path),
                        format!("buffer {}", buffer.index()),
                        uri,
                        &file,
                        source,
                    )
                })?;
            }
        }
    }
    let buffers = gltf::import_buffers(&gltf.document, base, gltf.blob.clone())
        .map_err(|error| convert_error(path, error))?;
    if let Some((field, reason)) = unbacked_accessor_too_large(&gltf.document, &buffers) {
        return Err(SceneError::Invalid {
            at: SourceLocation::file(path),
            field,
            reason,
        });
    }
    let mut importer = Importer {
        builder,
        path,
        document: &gltf.document,
        buffers: &buffers,
        material_override,
        rig_nodes: vec![None; gltf.document.nodes().len()],
        node_slots: HashMap::new(),
        skin_bases: HashMap::new(),
        materials: HashMap::new(),
        node_weights: HashMap::new(),
        triangle_primitives: 0,
        first_skipped: None,
    };
    let order = importer.build_hierarchy(parent)?;
    for &node in &order {
        importer.add_node_contents(node)?;
    }
    if let (0, Some(skipped)) = (importer.triangle_primitives, importer.first_skipped.take()) {
        return Err(SceneError::UnsupportedGltf {
            path: path.to_path_buf(),
            feature: format!("{skipped} (only triangles are rendered, and the file has none)"),
        });
    }
    importer.add_first_animation()
}

/// The first value that the gltf crate's own validation (or its accessors such as
/// `Image::source`) indexes or unwraps without checking, and so would panic on.
fn unsafe_for_validation(root: &gltf::json::Root) -> Option<(String, &'static str)> {
    use gltf::json::mesh::Semantic;
    for (m, mesh) in root.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            let position = primitive
                .attributes
                .get(&Checked::Valid(Semantic::Positions));
            if position.is_some_and(|index| index.value() >= root.accessors.len()) {
                return Some((
                    format!("meshes[{m}].primitives[{p}].attributes.POSITION"),
                    "accessor index out of range",
                ));
            }
        }
    }
    // Unlike the rest of the document, the crate does not validate channel targets.
    for (a, animation) in root.animations.iter().enumerate() {
        for (c, channel) in animation.channels.iter().enumerate() {
            let field = format!("animations[{a}].channels[{c}].target");
            if channel.target.node.value() >= root.nodes.len() {
                return Some((format!("{field}.node"), "node index out of range"));
            }
            if !matches!(channel.target.path, Checked::Valid(_)) {
                return Some((format!("{field}.path"), "not a known target path"));
            }
        }
    }
    for (i, image) in root.images.iter().enumerate() {
        let has_source = match (&image.buffer_view, &image.uri) {
            (Some(_), _) => image.mime_type.is_some(),
            (None, uri) => uri.is_some(),
        };
        if !has_source {
            return Some((
                format!("images[{i}]"),
                "needs a uri, or a bufferView with a mimeType",
            ));
        }
    }
    None
}

/// An accessor without a bufferView (zeros, plus any sparse values) that describes more data
/// than all of the file's buffers hold. The readers would allocate it in full, so a few bytes
/// of JSON could ask for gigabytes; bounding it by the buffers keeps memory proportional to
/// the input. (Sparse morph targets, the usual use, describe as much data as the positions
/// they displace, which the buffers hold.)
fn unbacked_accessor_too_large(
    document: &gltf::Document,
    buffers: &[gltf::buffer::Data],
) -> Option<(String, String)> {
    let buffer_bytes: u64 = buffers.iter().map(|b| b.0.len() as u64).sum();
    document
        .accessors()
        .filter(|accessor| accessor.view().is_none())
        .find_map(|accessor| {
            let bytes = (accessor.count() as u64).saturating_mul(accessor.size() as u64);
            (bytes > buffer_bytes).then(|| {
                (
                    format!("accessors[{}]", accessor.index()),
                    format!(
                        "{} elements without a bufferView ({bytes} bytes) exceed the file's \
                         {buffer_bytes} bytes of buffers",
                        accessor.count()
                    ),
                )
            })
        })
}

fn convert_error(path: &Path, error: gltf::Error) -> SceneError {
    match error {
        gltf::Error::Io(source) => SceneError::Io {
            path: path.to_path_buf(),
            source,
        },
        gltf::Error::Deserialize(json) => SceneError::Parse {
            at: SourceLocation {
                path: path.to_path_buf(),
                line: Some(json.line()),
                column: Some(json.column()),
            },
            reason: json.to_string(),
        },
        gltf::Error::Validation(problems) => {
            if let Some((at, _)) = problems
                .iter()
                .find(|(_, e)| *e == ValidationError::Unsupported)
            {
                return SceneError::UnsupportedGltf {
                    path: path.to_path_buf(),
                    feature: at.to_string(),
                };
            }
            let (field, reason) = problems.first().map_or(
                ("document".to_string(), "invalid".to_string()),
                |(at, e)| (at.to_string(), e.to_string()),
            );
            SceneError::Invalid {
                at: SourceLocation::file(path),
                field,
                reason,
            }
        }
        other => SceneError::Parse {
            at: SourceLocation::file(path),
            reason: other.to_string(),
        },
    }
}

struct Importer<'a> {
    builder: &'a mut SceneBuilder,
    path: &'a Path,
    document: &'a gltf::Document,
    buffers: &'a [gltf::buffer::Data],
    material_override: Option<u32>,
    /// glTF node index → rig node, for nodes of the loaded scene.
    rig_nodes: Vec<Option<usize>>,
    /// glTF node index → rigid palette slot.
    node_slots: HashMap<usize, u32>,
    /// glTF skin index → palette slot of its joint 0.
    skin_bases: HashMap<usize, u32>,
    /// glTF material index (None: no material) → scene material.
    materials: HashMap<Option<usize>, u32>,
    /// glTF node index → (first morph weight, target count).
    node_weights: HashMap<usize, (u32, usize)>,
    /// Triangle primitives read (lists, strips and fans).
    triangle_primitives: usize,
    /// The first point or line primitive skipped, as "mesh M primitive P: mode".
    first_skipped: Option<String>,
}

impl Importer<'_> {
    /// Rejects accessors the gltf crate would panic on or allocate without bound for: no
    /// elements, more elements than any scene here needs, a sparse part larger than the
    /// accessor, and attributes, morph targets or indices of a shape the crate's readers do
    /// not handle (they end in `unreachable!`).
    fn check_accessors(
        &self,
        primitive: &gltf::Primitive<'_>,
        field: &str,
    ) -> Result<(), SceneError> {
        use gltf::accessor::{DataType, Dimensions};
        use gltf::Semantic;
        const MAX_ELEMENTS: usize = 1 << 27;
        let vec3_f32 = |shape| matches!(shape, (Dimensions::Vec3, DataType::F32));
        let attributes = primitive
            .attributes()
            .map(|(semantic, accessor)| (format!("{semantic:?}"), Some(semantic), accessor));
        let indices = primitive
            .indices()
            .map(|a| ("indices".to_string(), None, a));
        let targets = primitive
            .morph_targets()
            .enumerate()
            .flat_map(|(t, target)| {
                [
                    ("POSITION", target.positions()),
                    ("NORMAL", target.normals()),
                    ("TANGENT", target.tangents()),
                ]
                .into_iter()
                .filter_map(move |(name, accessor)| {
                    // Every morph target attribute is VEC3 of f32, as POSITION is.
                    accessor.map(|a| (format!("target {t} {name}"), Some(Semantic::Positions), a))
                })
            });
        for (name, semantic, accessor) in attributes.chain(indices).chain(targets) {
            let what = format!("{field} {name} (accessor {})", accessor.index());
            let count = accessor.count();
            if count == 0 || count > MAX_ELEMENTS {
                return Err(self.invalid(
                    what,
                    format!("{count} elements (1 to {MAX_ELEMENTS} are supported)"),
                ));
            }
            if accessor.sparse().is_some_and(|s| s.count() > count) {
                return Err(self.invalid(what, "sparse part larger than the accessor"));
            }
            let shape = (accessor.dimensions(), accessor.data_type());
            let expected = match semantic {
                Some(Semantic::Positions | Semantic::Normals) => vec3_f32(shape),
                Some(Semantic::Tangents) => {
                    matches!(shape, (Dimensions::Vec4, DataType::F32))
                }
                Some(Semantic::TexCoords(_)) => matches!(
                    shape,
                    (
                        Dimensions::Vec2,
                        DataType::F32 | DataType::U8 | DataType::U16
                    )
                ),
                Some(Semantic::Joints(_)) => {
                    matches!(shape, (Dimensions::Vec4, DataType::U8 | DataType::U16))
                }
                Some(Semantic::Weights(_)) => matches!(
                    shape,
                    (
                        Dimensions::Vec4,
                        DataType::F32 | DataType::U8 | DataType::U16
                    )
                ),
                Some(Semantic::Colors(_)) => matches!(
                    shape,
                    (
                        Dimensions::Vec3 | Dimensions::Vec4,
                        DataType::F32 | DataType::U8 | DataType::U16
                    )
                ),
                Some(_) => true,
                None => matches!(
                    shape,
                    (
                        Dimensions::Scalar,
                        DataType::U8 | DataType::U16 | DataType::U32
                    )
                ),
            };
            if !expected {
                return Err(
                    self.invalid(what, format!("unexpected {:?} of {:?}", shape.0, shape.1))
                );
            }
        }
        Ok(())
    }

    fn invalid(&self, field: String, reason: impl Into<String>) -> SceneError {
        SceneError::Invalid {
            at: SourceLocation::file(self.path),
            field,
            reason: reason.into(),
        }
    }

    /// Creates rig nodes in traversal order (roots in order, depth-first pre-order) and
    /// returns that order.
    fn build_hierarchy(&mut self, parent: Option<usize>) -> Result<Vec<usize>, SceneError> {
        let roots: Vec<usize> = match self
            .document
            .default_scene()
            .or_else(|| self.document.scenes().next())
        {
            Some(scene) => scene.nodes().map(|n| n.index()).collect(),
            None => {
                let mut is_child = vec![false; self.rig_nodes.len()];
                for node in self.document.nodes() {
                    for child in node.children() {
                        is_child[child.index()] = true;
                    }
                }
                (0..is_child.len()).filter(|&i| !is_child[i]).collect()
            }
        };
        let nodes: Vec<gltf::Node> = self.document.nodes().collect();
        let mut order = Vec::new();
        let mut stack: Vec<(usize, Option<usize>)> =
            roots.iter().rev().map(|&r| (r, parent)).collect();
        while let Some((index, parent_rig)) = stack.pop() {
            if self.rig_nodes[index].is_some() {
                return Err(self.invalid(
                    format!("node {index}"),
                    "appears more than once in the node hierarchy",
                ));
            }
            let (translation, rotation, scale) = nodes[index].transform().decomposed();
            let rig = self.builder.rig.add_node(RigNode {
                parent: parent_rig,
                translation: Vec3::from(translation),
                rotation: unit_or_identity(Quat::from_array(rotation)),
                scale: Vec3::from(scale),
            });
            self.rig_nodes[index] = Some(rig);
            order.push(index);
            stack.extend(
                nodes[index]
                    .children()
                    .map(|c| (c.index(), Some(rig)))
                    .collect::<Vec<_>>()
                    .into_iter()
                    .rev(),
            );
        }
        Ok(order)
    }

    fn add_node_contents(&mut self, index: usize) -> Result<(), SceneError> {
        let node = self
            .document
            .nodes()
            .nth(index)
            .ok_or_else(|| self.invalid(format!("node {index}"), "missing"))?;
        let rig = self.rig_nodes[index]
            .ok_or_else(|| self.invalid(format!("node {index}"), "not in the scene"))?;
        if let Some(mesh) = node.mesh() {
            self.add_mesh(&node, &mesh, rig)?;
        }
        if let Some(camera) = node.camera() {
            match camera.projection() {
                gltf::camera::Projection::Perspective(perspective) => {
                    let height = DEFAULT_RESOLUTION.1;
                    let aspect = perspective.aspect_ratio().filter(|a| a.is_finite() && *a > 0.0);
                    let width = aspect.map_or(DEFAULT_RESOLUTION.0, |a| ((height as f32 * a).round() as u32).max(1));
                    self.builder.rig.cameras.push(CameraSource::Node {
                        node: rig,
                        fov_y_degrees: perspective.yfov().to_degrees(),
                        width,
                        height,
                    });
                }
                gltf::camera::Projection::Orthographic(_) => self.builder.warnings.push(SceneWarning::Ignored {
                    path: self.path.to_path_buf(),
                    what: format!("orthographic camera on node {index} (only perspective cameras are supported)"),
                }),
            }
        }
        if let Some(light) = node.light() {
            self.add_light(&light, rig);
        }
        Ok(())
    }

    fn add_light(&mut self, light: &gltf::khr_lights_punctual::Light, rig: usize) {
        // Read the JSON directly: the crate's `kind()` unwraps fields a malformed file may lack.
        let json = self
            .document
            .as_json()
            .extensions
            .as_ref()
            .and_then(|e| e.khr_lights_punctual.as_ref())
            .and_then(|l| l.lights.get(light.index()));
        let kind = json.and_then(|json| match (&json.type_, &json.spot) {
            (Checked::Valid(LightType::Point), _) => Some(LightKind::Point),
            (Checked::Valid(LightType::Spot), Some(spot)) => Some(LightKind::Spot {
                inner_cone: spot.inner_cone_angle,
                outer_cone: spot.outer_cone_angle,
            }),
            _ => None,
        });
        let Some(kind) = kind else {
            self.builder.warnings.push(SceneWarning::Ignored {
                path: self.path.to_path_buf(),
                what: format!(
                    "light {} (only point and spot lights are supported)",
                    light.index()
                ),
            });
            return;
        };
        self.builder.rig.lights.push(LightSource::Node {
            node: rig,
            light: Light {
                name: light
                    .name()
                    .map_or_else(|| format!("light {}", light.index()), str::to_string),
                kind,
                position: Vec3::ZERO,
                direction: Vec3::NEG_Z,
                color: light.color(),
                intensity: light.intensity(),
                range: light.range(),
            },
        });
    }

    fn material(&mut self, material: gltf::Material) -> u32 {
        if let Some(forced) = self.material_override {
            return forced;
        }
        if let Some(&known) = self.materials.get(&material.index()) {
            return known;
        }
        let converted = match material.index() {
            None => Material::fallback(),
            Some(index) => self.convert_material(&material, index),
        };
        let id = self.builder.add_material(converted);
        self.materials.insert(material.index(), id);
        id
    }

    fn convert_material(&mut self, material: &gltf::Material, index: usize) -> Material {
        let pbr = material.pbr_metallic_roughness();
        let [r, g, b, _] = pbr.base_color_factor();
        let roughness = pbr.roughness_factor().clamp(0.0, 1.0);
        let texture = pbr
            .base_color_texture()
            .and_then(|info| self.texture(info.texture().source()));
        // What the shading does not model is said, not silently dropped.
        let mut ignored = Vec::new();
        if material.alpha_mode() != gltf::material::AlphaMode::Opaque {
            ignored.push(format!(
                "alphaMode {:?} of material {index} (surfaces are opaque)",
                material.alpha_mode()
            ));
        }
        if let Some(set) = pbr
            .base_color_texture()
            .map(|info| info.tex_coord())
            .filter(|&set| set != 0)
        {
            ignored.push(format!(
                "TEXCOORD_{set} of material {index}'s baseColorTexture (TEXCOORD_0 is read)"
            ));
        }
        for what in ignored {
            self.builder.warnings.push(SceneWarning::Ignored {
                path: self.path.to_path_buf(),
                what,
            });
        }
        let strength = material.emissive_strength().unwrap_or(1.0);
        Material {
            name: material
                .name()
                .map_or_else(|| format!("material {index}"), str::to_string),
            base_color: [r, g, b],
            texture,
            specular: [0.04 * (1.0 - roughness); 3],
            shininess: 2.0 / roughness.powi(4).max(1e-4) - 2.0,
            mirror: if pbr.metallic_factor() >= 0.5 {
                [r, g, b]
            } else {
                [0.0; 3]
            },
            transmission: material
                .transmission()
                .map_or(0.0, |t| t.transmission_factor()),
            ior: material.ior().unwrap_or(1.5),
            emission: material.emissive_factor().map(|c| c * strength),
            double_sided: material.double_sided(),
        }
    }

    fn texture(&mut self, image: gltf::Image) -> Option<std::sync::Arc<Texture>> {
        let uri = match image.source() {
            gltf::image::Source::Uri { uri, .. } if is_relative_file_uri(uri) => {
                Some(relative_uri_path(uri))
            }
            _ => None,
        };
        if let Some(file_name) = &uri {
            let file = self.path.parent().unwrap_or(Path::new("")).join(file_name);
            let reference = match image.source() {
                gltf::image::Source::Uri { uri, .. } => uri,
                gltf::image::Source::View { .. } => file_name,
            };
            let described = format!(
                "image {} {reference:?} ({})",
                image.index(),
                absolute(&file).display()
            );
            return self.builder.texture(file, self.path, described);
        }
        let described = format!("image {}", image.index());
        let decoded =
            gltf::image::Data::from_source(image.source(), self.path.parent(), self.buffers)
                .map_err(|e| e.to_string())
                .and_then(|data| {
                    let rgba = match data.format {
                        gltf::image::Format::R8G8B8A8 => data.pixels,
                        gltf::image::Format::R8G8B8 => data
                            .pixels
                            .chunks_exact(3)
                            .flat_map(|p| [p[0], p[1], p[2], 255])
                            .collect(),
                        gltf::image::Format::R8G8 => data
                            .pixels
                            .chunks_exact(2)
                            .flat_map(|p| [p[0], p[0], p[0], p[1]])
                            .collect(),
                        gltf::image::Format::R8 => {
                            data.pixels.iter().flat_map(|&p| [p, p, p, 255]).collect()
                        }
                        other => return Err(format!("pixel format {other:?} is not supported")),
                    };
                    Ok(Texture {
                        path: None,
                        width: data.width,
                        height: data.height,
                        rgba8: rgba,
                    })
                });
        match decoded {
            Ok(texture) => Some(std::sync::Arc::new(texture)),
            Err(reason) => {
                self.builder.warnings.push(SceneWarning::Texture {
                    path: self.path.to_path_buf(),
                    texture: described,
                    reason,
                });
                None
            }
        }
    }

    fn add_mesh(
        &mut self,
        node: &gltf::Node,
        mesh: &gltf::Mesh,
        rig: usize,
    ) -> Result<(), SceneError> {
        let binding_base = match node.skin() {
            Some(skin) => SkinOrSlot::Skin {
                base: self.skin_slots(&skin)?,
                joint_count: skin.joints().count(),
            },
            None => SkinOrSlot::Slot(
                *self
                    .node_slots
                    .entry(node.index())
                    .or_insert_with(|| self.builder.rig.add_palette(PaletteSource::Node(rig))),
            ),
        };
        let target_count = mesh
            .primitives()
            .map(|p| p.morph_targets().count())
            .max()
            .unwrap_or(0);
        let weight_base = if target_count > 0 {
            let mut defaults = node
                .weights()
                .or(mesh.weights())
                .map(<[f32]>::to_vec)
                .unwrap_or_default();
            defaults.resize(target_count, 0.0);
            let base = self.builder.rig.add_weights(&defaults);
            self.node_weights.insert(node.index(), (base, target_count));
            base
        } else {
            0
        };
        let node_name = node.name().map(str::to_string);
        for primitive in mesh.primitives() {
            let field = format!("mesh {} primitive {}", mesh.index(), primitive.index());
            let mode = primitive.mode();
            if !matches!(
                mode,
                Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
            ) {
                // Points and lines are not surfaces: the rest of the mesh still renders.
                let skipped = format!("{field}: primitive mode {mode:?}");
                self.builder.warnings.push(SceneWarning::Ignored {
                    path: self.path.to_path_buf(),
                    what: format!("{skipped} (only triangles are rendered)"),
                });
                self.first_skipped.get_or_insert(skipped);
                continue;
            }
            self.triangle_primitives += 1;
            self.check_accessors(&primitive, &field)?;
            let reader =
                primitive.reader(|buffer| self.buffers.get(buffer.index()).map(|d| &d.0[..]));
            let positions: Vec<[f32; 3]> = reader
                .read_positions()
                .ok_or_else(|| self.invalid(format!("{field} POSITION"), "missing or unreadable"))?
                .collect();
            let vertex_count = positions.len();
            let normals: Option<Vec<[f32; 3]>> = reader.read_normals().map(Iterator::collect);
            let uvs: Option<Vec<[f32; 2]>> =
                reader.read_tex_coords(0).map(|t| t.into_f32().collect());
            let listed: Vec<u32> = match reader.read_indices() {
                Some(indices) => indices.into_u32().collect(),
                None => (0..vertex_count as u32).collect(),
            };
            let indices = triangle_list(mode, listed);
            if indices.len() % 3 != 0 {
                return Err(self.invalid(
                    format!("{field} indices"),
                    format!("count {} is not a multiple of 3", indices.len()),
                ));
            }
            let binding = match binding_base {
                SkinOrSlot::Slot(slot) => Binding::Rigid(slot),
                SkinOrSlot::Skin { base, joint_count } => {
                    let joints: Vec<[u16; 4]> = reader
                        .read_joints(0)
                        .ok_or_else(|| {
                            self.invalid(format!("{field} JOINTS_0"), "a skinned mesh needs joints")
                        })?
                        .into_u16()
                        .collect();
                    let weights: Vec<[f32; 4]> = reader
                        .read_weights(0)
                        .ok_or_else(|| {
                            self.invalid(
                                format!("{field} WEIGHTS_0"),
                                "a skinned mesh needs weights",
                            )
                        })?
                        .into_f32()
                        .collect();
                    if reader.read_joints(1).is_some() {
                        self.builder.warnings.push(SceneWarning::Ignored {
                            path: self.path.to_path_buf(),
                            what: format!(
                                "{field} JOINTS_1/WEIGHTS_1 (only four influences are used)"
                            ),
                        });
                    }
                    if let Some(bad) = joints
                        .iter()
                        .flatten()
                        .find(|&&j| j as usize >= joint_count)
                    {
                        return Err(self.invalid(
                            format!("{field} JOINTS_0"),
                            format!("joint {bad} but the skin has {joint_count}"),
                        ));
                    }
                    Binding::PerVertex {
                        joints: joints.iter().map(|j| j.map(|j| base + j as u32)).collect(),
                        weights: weights.into_iter().map(normalised_weights).collect(),
                    }
                }
            };
            let mut morph_targets = Vec::new();
            for (target, (positions, normals, _)) in reader.read_morph_targets().enumerate() {
                morph_targets.push(MorphTarget {
                    positions: positions
                        .map_or_else(|| vec![[0.0; 3]; vertex_count], Iterator::collect),
                    normals: normals.map(Iterator::collect),
                });
                if morph_targets[target].positions.len() != vertex_count {
                    return Err(self.invalid(
                        format!("{field} target {target}"),
                        "length differs from POSITION",
                    ));
                }
            }
            if !morph_targets.is_empty() && morph_targets.len() != target_count {
                return Err(self.invalid(
                    field,
                    "primitives of one mesh have different morph target counts",
                ));
            }
            let material = self.material(primitive.material());
            // glTF: a node whose global transform mirrors (negative determinant) has clockwise
            // front faces. The tracers take counter-clockwise as front, so such triangles are
            // stored with two corners swapped (ids unchanged); skinned meshes follow their
            // joints, not the node, and keep their order.
            let mirrored = matches!(binding_base, SkinOrSlot::Slot(_))
                && self.builder.rig.rest_world(rig).determinant() < 0.0;
            let triangles: Vec<[u32; 3]> = indices
                .chunks_exact(3)
                .map(|c| {
                    if mirrored {
                        [c[0], c[2], c[1]]
                    } else {
                        [c[0], c[1], c[2]]
                    }
                })
                .collect();
            let name = match &node_name {
                Some(name) => format!("{name}/{}", primitive.index()),
                None => format!("node {}/{}", node.index(), primitive.index()),
            };
            let mesh_data = MeshData {
                name,
                normals,
                uvs,
                materials: vec![material; triangles.len()],
                binding,
                weight_base: if morph_targets.is_empty() {
                    0
                } else {
                    weight_base
                },
                morph_targets,
                ..MeshData::rigid("", positions, triangles, material, 0)
            };
            if let Some(reason) = mesh_data.inconsistency() {
                return Err(self.invalid(field, reason));
            }
            self.builder.add_mesh(mesh_data, self.path)?;
        }
        Ok(())
    }

    /// Palette slots for a skin's joints (created once per skin).
    fn skin_slots(&mut self, skin: &gltf::Skin) -> Result<u32, SceneError> {
        if let Some(&base) = self.skin_bases.get(&skin.index()) {
            return Ok(base);
        }
        let reader = skin.reader(|buffer| self.buffers.get(buffer.index()).map(|d| &d.0[..]));
        let inverse_binds: Vec<Mat4> = reader
            .read_inverse_bind_matrices()
            .map(|matrices| matrices.map(|m| Mat4::from_cols_array_2d(&m)).collect())
            .unwrap_or_default();
        let base = self.builder.rig.palette.len() as u32;
        for (j, joint) in skin.joints().enumerate() {
            let node = self.rig_nodes[joint.index()].ok_or_else(|| {
                self.invalid(
                    format!("skin {} joint {j}", skin.index()),
                    format!("node {} is not in the scene", joint.index()),
                )
            })?;
            self.builder.rig.add_palette(PaletteSource::Joint {
                node,
                inverse_bind: inverse_binds.get(j).copied().unwrap_or(Mat4::IDENTITY),
            });
        }
        self.skin_bases.insert(skin.index(), base);
        Ok(base)
    }

    fn add_first_animation(&mut self) -> Result<(), SceneError> {
        let animations: Vec<gltf::Animation> = self.document.animations().collect();
        self.builder.clip_names.extend(animations.iter().map(|a| {
            a.name()
                .map_or_else(|| format!("animation {}", a.index()), str::to_string)
        }));
        let Some(animation) = animations.first() else {
            return Ok(());
        };
        for channel in animation.channels() {
            let field = format!(
                "animation {} channel {}",
                animation.index(),
                channel.index()
            );
            let target = channel.target();
            let Some(node) = self.rig_nodes.get(target.node().index()).copied().flatten() else {
                continue; // drives a node outside the loaded scene
            };
            if let Some(problem) = sampler_shape_problem(&channel) {
                return Err(self.invalid(field, problem));
            }
            let reader =
                channel.reader(|buffer| self.buffers.get(buffer.index()).map(|d| &d.0[..]));
            let times: Vec<f32> = reader
                .read_inputs()
                .ok_or_else(|| self.invalid(format!("{field} input"), "missing or unreadable"))?
                .collect();
            let outputs = reader
                .read_outputs()
                .ok_or_else(|| self.invalid(format!("{field} output"), "missing or unreadable"))?;
            let interpolation = match channel.sampler().interpolation() {
                gltf::animation::Interpolation::Step => Interpolation::Step,
                gltf::animation::Interpolation::Linear => Interpolation::Linear,
                gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
            };
            let (target, values, width): (ChannelTarget, Vec<f32>, usize) = match outputs {
                gltf::animation::util::ReadOutputs::Translations(t) => {
                    (ChannelTarget::Translation, t.flatten().collect(), 3)
                }
                gltf::animation::util::ReadOutputs::Rotations(r) => {
                    (ChannelTarget::Rotation, r.into_f32().flatten().collect(), 4)
                }
                gltf::animation::util::ReadOutputs::Scales(s) => {
                    (ChannelTarget::Scale, s.flatten().collect(), 3)
                }
                gltf::animation::util::ReadOutputs::MorphTargetWeights(w) => {
                    let Some(&(base, count)) = self.node_weights.get(&target.node().index()) else {
                        self.builder.warnings.push(SceneWarning::Ignored {
                            path: self.path.to_path_buf(),
                            what: format!(
                                "{field} (drives weights of a node without morph targets)"
                            ),
                        });
                        continue;
                    };
                    let target = ChannelTarget::MorphWeights {
                        base: base as usize,
                        count,
                    };
                    (target, w.into_f32().collect(), count)
                }
            };
            let keys = Keyframes::new(times, values, width, interpolation)
                .map_err(|reason| self.invalid(field, reason))?;
            self.builder
                .rig
                .channels
                .push(Channel { node, target, keys });
        }
        Ok(())
    }
}

/// Why a channel's sampler accessors have a shape the gltf crate's readers do not handle
/// (they end in `unreachable!`), if they do.
fn sampler_shape_problem(channel: &gltf::animation::Channel<'_>) -> Option<String> {
    use gltf::accessor::{DataType, Dimensions};
    use gltf::animation::Property;
    let sampler = channel.sampler();
    let (input, output) = (sampler.input(), sampler.output());
    if (input.dimensions(), input.data_type()) != (Dimensions::Scalar, DataType::F32) {
        return Some(format!(
            "input accessor {} must be SCALAR of f32",
            input.index()
        ));
    }
    let normalisable = matches!(
        output.data_type(),
        DataType::F32 | DataType::I8 | DataType::U8 | DataType::I16 | DataType::U16
    );
    let fits = match channel.target().property() {
        Property::Translation | Property::Scale => {
            (output.dimensions(), output.data_type()) == (Dimensions::Vec3, DataType::F32)
        }
        Property::Rotation => output.dimensions() == Dimensions::Vec4 && normalisable,
        Property::MorphTargetWeights => output.dimensions() == Dimensions::Scalar && normalisable,
    };
    (!fits).then(|| {
        format!(
            "output accessor {} of {:?} {:?} does not fit the target {:?}",
            output.index(),
            output.dimensions(),
            output.data_type(),
            channel.target().property()
        )
    })
}

#[derive(Debug, Clone, Copy)]
enum SkinOrSlot {
    Slot(u32),
    Skin { base: u32, joint_count: usize },
}

/// Rescales weights to sum to 1 (quantised weights often miss slightly); all-zero weights
/// fall back to the first influence.
/// The triangle list of a primitive's indices in `mode` (triangles, a strip or a fan),
/// each triangle wound as the glTF specification orders its vertices.
fn triangle_list(mode: Mode, indices: Vec<u32>) -> Vec<u32> {
    let triangles = indices.len().saturating_sub(2);
    match mode {
        Mode::TriangleStrip => (0..triangles)
            .flat_map(|i| [indices[i], indices[i + 1 + i % 2], indices[i + 2 - i % 2]])
            .collect(),
        Mode::TriangleFan => (0..triangles)
            .flat_map(|i| [indices[i + 1], indices[i + 2], indices[0]])
            .collect(),
        _ => indices,
    }
}

fn normalised_weights(weights: [f32; 4]) -> [f32; 4] {
    let sum: f32 = weights.iter().sum();
    if sum > 0.0 && sum.is_finite() {
        weights.map(|w| w / sum)
    } else {
        [1.0, 0.0, 0.0, 0.0]
    }
}

/// A zero or non-finite rotation (malformed file) becomes the identity instead of NaNs.
fn unit_or_identity(rotation: Quat) -> Quat {
    if rotation.is_finite() && rotation.length_squared() > 0.0 {
        rotation.normalize()
    } else {
        Quat::IDENTITY
    }
}
