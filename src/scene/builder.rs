//! Accumulates what the loaders produce and turns it into a checked [`Scene`].

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::Vec3;

use crate::scene::animation::{CameraSource, Keyframes, LightSource, Rig};
use crate::scene::camera::Camera;
use crate::scene::error::{readable_file, SceneError, SceneWarning, SourceLocation};
use crate::scene::geometry::{Geometry, MeshData};
use crate::scene::light::LightKind;
use crate::scene::material::{fit_textures, Material, Texture, MAX_SCENE_TEXELS};
use crate::scene::{Scene, Sequence};

/// Frames per second when a file says nothing about timing.
pub(crate) const DEFAULT_FRAME_RATE: f32 = 30.0;
/// Image size of cameras that a file gives no resolution for.
pub(crate) const DEFAULT_RESOLUTION: (u32, u32) = (1280, 720);

/// Time range and frame rate a scene file asks for explicitly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Timing {
    pub start: Option<f32>,
    pub end: Option<f32>,
    pub frame_rate: Option<f32>,
}

/// The scene under construction.
#[derive(Debug, Default)]
pub(crate) struct SceneBuilder {
    pub geometry: Geometry,
    pub materials: Vec<Material>,
    pub rig: Rig,
    pub warnings: Vec<SceneWarning>,
    pub clip_names: Vec<String>,
    pub sequences: Vec<Sequence>,
    textures: HashMap<PathBuf, Option<Arc<Texture>>>,
}

impl SceneBuilder {
    /// Appends a mesh to the fixed geometry after checking it.
    pub fn add_mesh(&mut self, mesh: MeshData, source: &Path) -> Result<(), SceneError> {
        append_checked(&mut self.geometry, mesh, source, &mut self.warnings)
    }

    /// Adds a material, or returns the index of an identical one already present.
    pub fn add_material(&mut self, material: Material) -> u32 {
        let index = self
            .materials
            .iter()
            .position(|m| *m == material)
            .unwrap_or_else(|| {
                self.materials.push(material);
                self.materials.len() - 1
            });
        index as u32
    }

    /// Loads a texture once per path; a failure becomes a warning against `referrer` (the
    /// file the user passed), naming the texture as `described` (what refers to it, the
    /// reference as written and the file it resolves to).
    pub fn texture(
        &mut self,
        path: PathBuf,
        referrer: &Path,
        described: String,
    ) -> Option<Arc<Texture>> {
        if let Some(cached) = self.textures.get(&path) {
            return cached.clone();
        }
        let loaded = readable_file(&path)
            .map_err(|error| format!("cannot read file: {error}"))
            .and_then(|()| Texture::from_file(path.clone()));
        let loaded = match loaded {
            Ok(texture) => Some(Arc::new(texture)),
            Err(reason) => {
                self.warnings.push(SceneWarning::Texture {
                    path: referrer.to_path_buf(),
                    texture: described,
                    reason,
                });
                None
            }
        };
        self.textures.insert(path, loaded.clone());
        loaded
    }

    /// Checks the result, fills in a default camera and light where none were given, and
    /// fixes the animation's time range.
    pub fn finish(mut self, source: &Path, timing: Timing) -> Result<Scene, SceneError> {
        let has_triangles = self.geometry.valid_triangle_count() > 0
            || self
                .sequences
                .iter()
                .flat_map(|s| &s.frames)
                .any(|frame| frame.valid_triangle_count() > 0);
        if !has_triangles {
            return Err(SceneError::EmptyScene {
                path: source.to_path_buf(),
            });
        }
        if self.materials.is_empty() {
            self.materials.push(Material::fallback());
        }
        for texture in fit_textures(&mut self.materials, MAX_SCENE_TEXELS) {
            self.warnings.push(SceneWarning::Ignored {
                path: source.to_path_buf(),
                what: format!(
                    "full resolution of texture {texture} (the scene's textures must fit one 128 MiB storage binding)"
                ),
            });
        }
        let keyed = self.rig.key_time_range();
        let sequence_span = self
            .sequences
            .iter()
            .map(|s| {
                (
                    s.start_time,
                    s.start_time + (s.frames.len() - 1) as f32 / s.frame_rate,
                )
            })
            .reduce(|(a0, a1), (b0, b1)| (a0.min(b0), a1.max(b1)));
        let natural = match (keyed, sequence_span) {
            (Some((a0, a1)), Some((b0, b1))) => (a0.min(b0), a1.max(b1)),
            (Some(range), None) | (None, Some(range)) => range,
            (None, None) => (0.0, 0.0),
        };
        let start = timing.start.unwrap_or(natural.0);
        let end = timing.end.unwrap_or(natural.1).max(start);
        let frame_rate = timing
            .frame_rate
            .or_else(|| self.sequences.first().map(|s| s.frame_rate))
            .unwrap_or(DEFAULT_FRAME_RATE);

        let mut scene = Scene {
            identity: super::next_scene_identity(),
            source: source.to_path_buf(),
            geometry: Geometry::default(),
            base_geometry: self.geometry,
            materials: self.materials,
            warnings: self.warnings,
            clip_names: self.clip_names,
            time_range: (start, end),
            frame_rate,
            rig: self.rig,
            sequences: self.sequences,
            mesh_nodes: Vec::new(),
            vertex_stamps: Vec::new(),
            generated_headlight: false,
            fallback_camera: Camera {
                eye: Vec3::new(0.0, 0.0, 1.0),
                target: Vec3::ZERO,
                up: Vec3::Y,
                fov_y_degrees: 45.0,
                width: DEFAULT_RESOLUTION.0,
                height: DEFAULT_RESOLUTION.1,
            },
        };
        scene.geometry = if scene.sequences.is_empty() {
            std::mem::take(&mut scene.base_geometry)
        } else {
            scene.geometry_at(start).into_owned()
        };
        if scene.rig.cameras.is_empty() || scene.rig.lights.is_empty() {
            let framing = framing_camera(&scene, start);
            scene.fallback_camera = framing;
            if scene.rig.lights.is_empty() {
                scene.generated_headlight = true;
                // A headlight keeps unlit files (plain meshes) visible.
                scene.rig.lights.push(LightSource::Keyed {
                    name: "headlight".into(),
                    kind: LightKind::Point,
                    position: Keyframes::constant(&framing.eye.to_array()),
                    direction: Keyframes::constant(
                        &(framing.target - framing.eye).normalize().to_array(),
                    ),
                    color: Keyframes::constant(&[1.0, 1.0, 1.0]),
                    intensity: Keyframes::constant(&[
                        (framing.target - framing.eye).length_squared()
                    ]),
                    range: None,
                });
            }
            if scene.rig.cameras.is_empty() {
                scene.rig.cameras.push(camera_source(framing));
            }
        }
        let camera = scene.frame_inputs(start).camera;
        if let Some(problem) = camera.problem() {
            // A camera the scene did not give is named with where it was put and why.
            let bits = |c: &Camera| [c.eye, c.target].map(|v| v.to_array().map(f32::to_bits));
            let point = |v: Vec3| format!("[{:e}, {:e}, {:e}]", v.x, v.y, v.z);
            let field = if bits(&camera) == bits(&scene.fallback_camera) {
                format!(
                    "camera (none given; generated at eye {} looking at {} to frame the geometry's bounds)",
                    point(camera.eye),
                    point(camera.target)
                )
            } else {
                "camera".into()
            };
            return Err(SceneError::Invalid {
                at: SourceLocation::file(source),
                field,
                reason: problem.into(),
            });
        }
        Ok(scene)
    }
}

/// Appends a checked mesh to `geometry`, recording a NaN/Inf warning if there is one.
pub(crate) fn append_checked(
    geometry: &mut Geometry,
    mesh: MeshData,
    source: &Path,
    warnings: &mut Vec<SceneWarning>,
) -> Result<(), SceneError> {
    if let Some(reason) = mesh.inconsistency() {
        return Err(SceneError::Invalid {
            at: SourceLocation::file(source),
            field: format!("mesh '{}'", mesh.name),
            reason,
        });
    }
    warnings.extend(geometry.append(mesh, source));
    Ok(())
}

/// A fixed camera.
pub(crate) fn camera_source(camera: Camera) -> CameraSource {
    CameraSource::Keyed {
        eye: Keyframes::constant(&camera.eye.to_array()),
        target: Keyframes::constant(&camera.target.to_array()),
        up: Keyframes::constant(&camera.up.to_array()),
        fov_y_degrees: Keyframes::constant(&[camera.fov_y_degrees]),
        width: camera.width,
        height: camera.height,
    }
}

/// A camera on the +z side of the scene's bounds at `time`, seeing all of it.
fn framing_camera(scene: &Scene, time: f32) -> Camera {
    let (mut low, mut high) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    let geometry = scene.geometry_at(time);
    for (triangle, corners) in geometry.triangles.iter().zip(scene.world_triangles(time)) {
        if triangle.is_valid() {
            for corner in corners {
                low = low.min(corner);
                high = high.max(corner);
            }
        }
    }
    let centre = low * 0.5 + high * 0.5;
    // The half diagonal, scaled so that its square cannot overflow for bounds near f32::MAX.
    let half = high * 0.5 - low * 0.5;
    let largest = half.max_element().max(f32::MIN_POSITIVE);
    let radius = ((half / largest).length() * largest).max(1e-3);
    let fov_y_degrees: f32 = 45.0;
    let distance = radius / (fov_y_degrees.to_radians() * 0.5).sin();
    Camera {
        eye: centre + Vec3::new(0.0, 0.0, distance),
        target: centre,
        up: Vec3::Y,
        fov_y_degrees,
        width: DEFAULT_RESOLUTION.0,
        height: DEFAULT_RESOLUTION.1,
    }
}

/// A camera with keyed eye and target, +y up, the given vertical fov and the default size.
pub(crate) fn camera_source_keyed(
    eye: Keyframes,
    target: Keyframes,
    fov_y_degrees: f32,
) -> CameraSource {
    CameraSource::Keyed {
        eye,
        target,
        up: Keyframes::constant(&[0.0, 1.0, 0.0]),
        fov_y_degrees: Keyframes::constant(&[fov_y_degrees]),
        width: DEFAULT_RESOLUTION.0,
        height: DEFAULT_RESOLUTION.1,
    }
}
