//! TOML scene files: compose mesh files, OBJ sequences and procedural shapes with
//! transforms and material overrides, plus a keyframed camera and lights. The format is
//! documented by the commented example `assets/scenes/example.toml`.
//!
//! Any value marked "animatable" is either a constant (`[0, 1, 2]`, `45`) or a list of
//! keys `[{ time = 0, value = [0, 1, 2] }, { time = 2, value = [4, 1, 2] }]`, interpolated
//! linearly and held before the first and after the last key.

use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use crate::scene::animation::{
    rotation_from_euler_degrees, CameraSource, Channel, ChannelTarget, Interpolation, Keyframes,
    LightSource, PaletteSource, RigNode,
};
use crate::scene::builder::{SceneBuilder, Timing, DEFAULT_FRAME_RATE, DEFAULT_RESOLUTION};
use crate::scene::error::{absolute, missing_reference, readable_file, SceneError, SourceLocation};
use crate::scene::geometry::{Binding, MeshData};
use crate::scene::light::LightKind;
use crate::scene::material::Material;
use crate::scene::procedural::{cuboid, plane, uv_sphere, Shape};
use crate::scene::{gltf_import, obj, Scene};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    animation: Option<AnimationSpec>,
    camera: Option<Spanned<CameraSpec>>,
    #[serde(default)]
    lights: Vec<Spanned<LightSpec>>,
    #[serde(default)]
    materials: Vec<Spanned<MaterialSpec>>,
    #[serde(default)]
    objects: Vec<Spanned<ObjectSpec>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct AnimationSpec {
    start: Option<f32>,
    end: Option<f32>,
    frame_rate: Option<f32>,
}

/// A constant or a list of linearly interpolated keys.
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
enum Animated<T> {
    Constant(T),
    Keyed(Vec<Key<T>>),
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct Key<T> {
    time: f32,
    value: T,
}

/// Values that flatten to a keyframe row.
trait Components: Copy {
    fn components(self) -> Vec<f32>;
}

impl Components for f32 {
    fn components(self) -> Vec<f32> {
        vec![self]
    }
}

impl Components for [f32; 3] {
    fn components(self) -> Vec<f32> {
        self.to_vec()
    }
}

impl<T: Components> Animated<T> {
    fn keyframes(&self) -> Result<Keyframes, String> {
        // A NaN or infinite key would reach the GPU as a NaN pose, light or camera.
        if self
            .values()
            .iter()
            .any(|v| v.components().iter().any(|c| !c.is_finite()))
        {
            return Err("values must be finite".into());
        }
        match self {
            Animated::Constant(value) => Ok(Keyframes::constant(&value.components())),
            Animated::Keyed(keys) => {
                let width = keys.first().map_or(0, |k| k.value.components().len());
                Keyframes::new(
                    keys.iter().map(|k| k.time).collect(),
                    keys.iter().flat_map(|k| k.value.components()).collect(),
                    width,
                    Interpolation::Linear,
                )
            }
        }
    }

    /// Every value it takes at a key.
    fn values(&self) -> Vec<T> {
        match self {
            Animated::Constant(value) => vec![*value],
            Animated::Keyed(keys) => keys.iter().map(|k| k.value).collect(),
        }
    }

    /// The value at the first key (the rest pose).
    fn first(&self) -> Option<T> {
        match self {
            Animated::Constant(value) => Some(*value),
            Animated::Keyed(keys) => keys.first().map(|k| k.value),
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraSpec {
    eye: Animated<[f32; 3]>,
    target: Animated<[f32; 3]>,
    up: Option<Animated<[f32; 3]>>,
    fov_degrees: Option<Animated<f32>>,
    width: Option<u32>,
    height: Option<u32>,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "lowercase")]
enum LightKindSpec {
    Point,
    Spot,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LightSpec {
    name: Option<String>,
    kind: LightKindSpec,
    position: Animated<[f32; 3]>,
    direction: Option<Animated<[f32; 3]>>,
    color: Option<Animated<[f32; 3]>>,
    intensity: Animated<f32>,
    range: Option<f32>,
    inner_cone_degrees: Option<f32>,
    outer_cone_degrees: Option<f32>,
}

/// Mirror reflectance as one number or per channel.
#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(untagged)]
enum Reflectance {
    Grey(f32),
    Rgb([f32; 3]),
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MaterialSpec {
    name: String,
    base_color: Option<[f32; 3]>,
    texture: Option<PathBuf>,
    specular: Option<[f32; 3]>,
    shininess: Option<f32>,
    mirror: Option<Reflectance>,
    transmission: Option<f32>,
    ior: Option<f32>,
    emission: Option<[f32; 3]>,
    double_sided: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SequenceSpec {
    pattern: PathBuf,
    frame_rate: Option<f32>,
    start_time: Option<f32>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlaneSpec {
    size: [f32; 2],
    subdivisions: Option<u32>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct BoxSpec {
    size: [f32; 3],
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SphereSpec {
    radius: f32,
    segments: Option<u32>,
    rings: Option<u32>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObjectSpec {
    name: Option<String>,
    mesh: Option<PathBuf>,
    sequence: Option<SequenceSpec>,
    plane: Option<PlaneSpec>,
    #[serde(rename = "box")]
    cuboid: Option<BoxSpec>,
    sphere: Option<SphereSpec>,
    material: Option<String>,
    translate: Option<Animated<[f32; 3]>>,
    rotate: Option<Animated<[f32; 3]>>,
    scale: Option<Animated<[f32; 3]>>,
}

/// Upper bound on procedural subdivision so a typo cannot ask for billions of triangles.
const MAX_SUBDIVISIONS: u32 = 1024;
/// Upper bound on the triangles of all procedural shapes of one file (one shape of the largest
/// subdivision fits), so that a short file cannot ask for unbounded memory with many shapes.
pub(crate) const MAX_PROCEDURAL_TRIANGLES: usize = 1 << 21;

/// serde's message for a value that fits no form of an untagged enum names the Rust type;
/// the forms the file may use say more.
fn readable_toml_message(message: &str) -> String {
    if message.contains("untagged enum Animated") {
        "expected a number or [x, y, z] as the field takes, or a list of keys \
         [{ time = t, value = ... }, ...]"
            .into()
    } else if message.contains("untagged enum Reflectance") {
        "expected one number or [r, g, b]".into()
    } else {
        message.to_string()
    }
}

/// Loads a TOML scene file.
pub(crate) fn load_scene(path: &Path) -> Result<Scene, SceneError> {
    let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let file: SceneFile = toml::from_str(&text).map_err(|error| SceneError::Parse {
        at: match error.span() {
            Some(span) => SourceLocation::at_offset(path, &text, span.start),
            None => SourceLocation::file(path),
        },
        reason: readable_toml_message(error.message()),
    })?;
    Composer {
        path,
        text: &text,
        folder: path.parent().unwrap_or(Path::new("")).to_path_buf(),
        builder: SceneBuilder::default(),
        procedural_triangles: 0,
    }
    .compose(file)
}

struct Composer<'a> {
    path: &'a Path,
    text: &'a str,
    folder: PathBuf,
    builder: SceneBuilder,
    /// Triangles of the procedural shapes made so far.
    procedural_triangles: usize,
}

impl Composer<'_> {
    fn invalid(
        &self,
        span_start: usize,
        field: impl Into<String>,
        reason: impl Into<String>,
    ) -> SceneError {
        SceneError::Invalid {
            at: SourceLocation::at_offset(self.path, self.text, span_start),
            field: field.into(),
            reason: reason.into(),
        }
    }

    fn location(&self, span_start: usize) -> SourceLocation {
        SourceLocation::at_offset(self.path, self.text, span_start)
    }

    /// An error of a file that this one includes, wrapped to name this file and the line.
    fn in_reference(
        &self,
        span_start: usize,
        what: String,
        reference: String,
        error: SceneError,
    ) -> SceneError {
        SceneError::InReference {
            at: self.location(span_start),
            what,
            reference,
            source: Box::new(error),
        }
    }

    fn compose(mut self, file: SceneFile) -> Result<Scene, SceneError> {
        let mut named_materials: Vec<(String, u32)> = Vec::new();
        for spec in &file.materials {
            let at = spec.span().start;
            let name = &spec.get_ref().name;
            let field = format!("material '{name}'");
            if named_materials.iter().any(|(known, _)| known == name) {
                return Err(self.invalid(at, field, "a material of this name is defined above"));
            }
            let material = self.material(spec.get_ref());
            if let Some(reason) = material.problem() {
                return Err(self.invalid(at, field, reason));
            }
            named_materials.push((name.clone(), self.builder.add_material(material)));
        }
        // Sequences are loaded after everything else so they sit at the end of the id range.
        let (sequences, others): (Vec<_>, Vec<_>) = file
            .objects
            .iter()
            .enumerate()
            .partition(|(_, o)| o.get_ref().sequence.is_some());
        for (index, object) in others.into_iter().chain(sequences) {
            self.object(index, object, &named_materials)?;
        }
        if let Some(camera) = &file.camera {
            let source = self.camera(camera)?;
            self.builder.rig.cameras.insert(0, source);
        }
        for light in &file.lights {
            let source = self.light(light)?;
            self.builder.rig.lights.push(source);
        }
        let timing = match &file.animation {
            Some(animation) => Timing {
                start: animation.start,
                end: animation.end,
                frame_rate: animation.frame_rate,
            },
            None => Timing {
                start: None,
                end: None,
                frame_rate: None,
            },
        };
        let rate_ok = timing.frame_rate.map_or(true, |r| r.is_finite() && r > 0.0);
        let range_ok = match (timing.start, timing.end) {
            (Some(start), Some(end)) => start.is_finite() && end.is_finite() && end >= start,
            (start, end) => start.map_or(true, f32::is_finite) && end.map_or(true, f32::is_finite),
        };
        if !rate_ok || !range_ok {
            return Err(SceneError::Invalid {
                at: SourceLocation::file(self.path),
                field: "animation".into(),
                reason: "frame_rate must be positive and end must not precede start".into(),
            });
        }
        self.builder.finish(self.path, timing)
    }

    fn material(&mut self, spec: &MaterialSpec) -> Material {
        let defaults = Material::diffuse(spec.name.clone(), spec.base_color.unwrap_or([0.8; 3]));
        let texture = spec.texture.as_ref().and_then(|t| {
            let resolved = self.folder.join(t);
            let described = format!(
                "{:?} ({}) of material '{}'",
                t.display(),
                absolute(&resolved).display(),
                spec.name
            );
            self.builder.texture(resolved, self.path, described)
        });
        Material {
            texture,
            specular: spec.specular.unwrap_or(defaults.specular),
            shininess: spec.shininess.unwrap_or(defaults.shininess),
            mirror: match spec.mirror {
                Some(Reflectance::Grey(r)) => [r; 3],
                Some(Reflectance::Rgb(rgb)) => rgb,
                None => defaults.mirror,
            },
            transmission: spec.transmission.unwrap_or(defaults.transmission),
            ior: spec.ior.unwrap_or(defaults.ior),
            emission: spec.emission.unwrap_or(defaults.emission),
            double_sided: spec.double_sided.unwrap_or(defaults.double_sided),
            ..defaults
        }
    }

    fn object(
        &mut self,
        index: usize,
        spanned: &Spanned<ObjectSpec>,
        named: &[(String, u32)],
    ) -> Result<(), SceneError> {
        let at = spanned.span().start;
        let object = spanned.get_ref();
        let name = object
            .name
            .clone()
            .unwrap_or_else(|| format!("object {index}"));
        let field = format!("object '{name}'");
        let sources = [
            object.mesh.is_some(),
            object.sequence.is_some(),
            object.plane.is_some(),
            object.cuboid.is_some(),
            object.sphere.is_some(),
        ];
        if sources.iter().filter(|&&given| given).count() != 1 {
            return Err(self.invalid(
                at,
                field,
                "give exactly one of mesh, sequence, plane, box, sphere",
            ));
        }
        let material = match &object.material {
            Some(wanted) => Some(
                named
                    .iter()
                    .find(|(name, _)| name == wanted)
                    .map(|(_, id)| *id)
                    .ok_or_else(|| {
                        self.invalid(at, &field, format!("no material named '{wanted}'"))
                    })?,
            ),
            None => None,
        };
        let node = self.object_node(at, &field, object)?;
        if let Some(mesh) = &object.mesh {
            let mesh_path = self.folder.join(mesh);
            let extension = mesh_path
                .extension()
                .and_then(|e| e.to_str())
                .map(str::to_ascii_lowercase);
            let what = format!("{field} mesh");
            let reference = mesh.display().to_string();
            if !matches!(extension.as_deref(), Some("obj" | "gltf" | "glb")) {
                return Err(self.invalid(at, what, "expected an .obj, .gltf or .glb file"));
            }
            readable_file(&mesh_path).map_err(|source| {
                missing_reference(
                    self.location(at),
                    what.as_str(),
                    reference.as_str(),
                    &mesh_path,
                    source,
                )
            })?;
            let loaded = if extension.as_deref() == Some("obj") {
                let slot = self.builder.rig.add_palette(PaletteSource::Node(node));
                obj::read_obj(&mut self.builder, &mesh_path, slot, material).and_then(|meshes| {
                    meshes
                        .into_iter()
                        .try_for_each(|mesh| self.builder.add_mesh(mesh, &mesh_path))
                })
            } else {
                gltf_import::import(&mut self.builder, &mesh_path, Some(node), material)
            };
            return loaded.map_err(|error| self.in_reference(at, what, reference, error));
        }
        let slot = self.builder.rig.add_palette(PaletteSource::Node(node));
        if let Some(sequence) = &object.sequence {
            let loaded = obj::read_sequence(
                &mut self.builder,
                &self.folder.join(&sequence.pattern),
                slot,
                material,
                sequence.frame_rate.unwrap_or(DEFAULT_FRAME_RATE),
                sequence.start_time.unwrap_or(0.0),
            );
            let reference = sequence.pattern.display().to_string();
            let loaded = loaded
                .map_err(|e| self.in_reference(at, format!("{field} sequence"), reference, e))?;
            self.builder.sequences.push(loaded);
            return Ok(());
        }
        let shape = self.shape(at, &field, object)?;
        self.procedural_triangles += shape.triangles.len();
        if self.procedural_triangles > MAX_PROCEDURAL_TRIANGLES {
            return Err(self.invalid(
                at,
                field,
                format!(
                    "the file's procedural shapes make more than {MAX_PROCEDURAL_TRIANGLES} triangles"
                ),
            ));
        }
        let material = match material {
            Some(id) => id,
            None => self.builder.add_material(Material::fallback()),
        };
        let count = shape.triangles.len();
        let mesh = MeshData {
            name,
            positions: shape.positions,
            normals: Some(shape.normals),
            uvs: Some(shape.uvs),
            triangles: shape.triangles,
            materials: vec![material; count],
            binding: Binding::Rigid(slot),
            morph_targets: Vec::new(),
            weight_base: 0,
        };
        self.builder.add_mesh(mesh, self.path)
    }

    fn shape(&self, at: usize, field: &str, object: &ObjectSpec) -> Result<Shape, SceneError> {
        let positive = |values: &[f32]| values.iter().all(|v| v.is_finite() && *v > 0.0);
        if let Some(spec) = &object.plane {
            let subdivisions = spec.subdivisions.unwrap_or(1);
            if !positive(&spec.size) || subdivisions == 0 || subdivisions > MAX_SUBDIVISIONS {
                return Err(self.invalid(
                    at,
                    format!("{field} plane"),
                    "size must be positive, subdivisions 1-1024",
                ));
            }
            return Ok(plane(spec.size, subdivisions));
        }
        if let Some(spec) = &object.cuboid {
            if !positive(&spec.size) {
                return Err(self.invalid(at, format!("{field} box"), "size must be positive"));
            }
            return Ok(cuboid(spec.size));
        }
        let Some(spec) = &object.sphere else {
            return Err(self.invalid(at, field, "no shape given"));
        };
        let (segments, rings) = (spec.segments.unwrap_or(32), spec.rings.unwrap_or(16));
        if !positive(&[spec.radius])
            || !(3..=MAX_SUBDIVISIONS).contains(&segments)
            || !(2..=MAX_SUBDIVISIONS).contains(&rings)
        {
            return Err(self.invalid(
                at,
                format!("{field} sphere"),
                "radius must be positive, segments 3-1024, rings 2-1024",
            ));
        }
        Ok(uv_sphere(spec.radius, segments, rings))
    }

    /// The object's node, with keyed transforms turned into channels.
    fn object_node(
        &mut self,
        at: usize,
        field: &str,
        object: &ObjectSpec,
    ) -> Result<usize, SceneError> {
        let node = self.builder.rig.add_node(RigNode {
            translation: object
                .translate
                .as_ref()
                .and_then(Animated::first)
                .map_or(glam::Vec3::ZERO, glam::Vec3::from),
            rotation: rotation_from_euler_degrees(
                object
                    .rotate
                    .as_ref()
                    .and_then(Animated::first)
                    .map_or(glam::Vec3::ZERO, glam::Vec3::from),
            ),
            scale: object
                .scale
                .as_ref()
                .and_then(Animated::first)
                .map_or(glam::Vec3::ONE, glam::Vec3::from),
            ..RigNode::identity(None)
        });
        let tracks = [
            (&object.translate, ChannelTarget::Translation, "translate"),
            (&object.rotate, ChannelTarget::EulerDegrees, "rotate"),
            (&object.scale, ChannelTarget::Scale, "scale"),
        ];
        for (value, target, name) in tracks {
            if let Some(Animated::Keyed(_)) = value {
                let keys = value
                    .as_ref()
                    .map(Animated::keyframes)
                    .transpose()
                    .map_err(|reason| self.invalid(at, format!("{field} {name}"), reason))?;
                if let Some(keys) = keys {
                    self.builder
                        .rig
                        .channels
                        .push(Channel { node, target, keys });
                }
            }
        }
        Ok(node)
    }

    fn keys<T: Components>(
        &self,
        at: usize,
        field: &str,
        value: &Animated<T>,
    ) -> Result<Keyframes, SceneError> {
        value
            .keyframes()
            .map_err(|reason| self.invalid(at, field, reason))
    }

    fn camera(&self, spanned: &Spanned<CameraSpec>) -> Result<CameraSource, SceneError> {
        let at = spanned.span().start;
        let camera = spanned.get_ref();
        let up = camera
            .up
            .clone()
            .unwrap_or(Animated::Constant([0.0, 1.0, 0.0]));
        let fov = camera
            .fov_degrees
            .clone()
            .unwrap_or(Animated::Constant(45.0));
        Ok(CameraSource::Keyed {
            eye: self.keys(at, "camera eye", &camera.eye)?,
            target: self.keys(at, "camera target", &camera.target)?,
            up: self.keys(at, "camera up", &up)?,
            fov_y_degrees: self.keys(at, "camera fov_degrees", &fov)?,
            width: camera.width.unwrap_or(DEFAULT_RESOLUTION.0),
            height: camera.height.unwrap_or(DEFAULT_RESOLUTION.1),
        })
    }

    fn light(&self, spanned: &Spanned<LightSpec>) -> Result<LightSource, SceneError> {
        let at = spanned.span().start;
        let light = spanned.get_ref();
        let name = light.name.clone().unwrap_or_else(|| "light".into());
        let field = format!("light '{name}'");
        let kind = match light.kind {
            LightKindSpec::Point => LightKind::Point,
            LightKindSpec::Spot => {
                let outer = light.outer_cone_degrees.unwrap_or(45.0);
                let inner = light.inner_cone_degrees.unwrap_or(0.0);
                let cones_ordered = (0.0..=outer).contains(&inner) && outer > 0.0 && outer <= 90.0;
                if !cones_ordered {
                    return Err(self.invalid(
                        at,
                        field,
                        "need 0 <= inner_cone_degrees <= outer_cone_degrees <= 90",
                    ));
                }
                LightKind::Spot {
                    inner_cone: inner.to_radians(),
                    outer_cone: outer.to_radians(),
                }
            }
        };
        let direction = light
            .direction
            .clone()
            .unwrap_or(Animated::Constant([0.0, -1.0, 0.0]));
        // The checks `SceneInput` makes of a light, at every key: a light that cannot shine
        // is an error, not a dark or NaN-lit frame.
        if light
            .intensity
            .values()
            .iter()
            .any(|i| !(i.is_finite() && *i >= 0.0))
        {
            return Err(self.invalid(at, field, "intensity must be finite and >= 0"));
        }
        if light.range.is_some_and(|r| !(r.is_finite() && r > 0.0)) {
            return Err(self.invalid(at, field, "range must be finite and > 0"));
        }
        let kind_is_spot = matches!(kind, LightKind::Spot { .. });
        if kind_is_spot && direction.values().contains(&[0.0; 3]) {
            return Err(self.invalid(at, field, "a spot light needs a non-zero direction"));
        }
        let color = light
            .color
            .clone()
            .unwrap_or(Animated::Constant([1.0, 1.0, 1.0]));
        if color.values().iter().flatten().any(|&c| c < 0.0) {
            return Err(self.invalid(at, field, "color must be >= 0"));
        }
        Ok(LightSource::Keyed {
            position: self.keys(at, &format!("{field} position"), &light.position)?,
            direction: self.keys(at, &format!("{field} direction"), &direction)?,
            color: self.keys(at, &format!("{field} color"), &color)?,
            intensity: self.keys(at, &format!("{field} intensity"), &light.intensity)?,
            range: light.range,
            kind,
            name,
        })
    }
}
