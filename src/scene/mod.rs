//! The CPU scene layer: loading, the scene model, animation and the CPU reference of the
//! per-vertex deformation that the GPU mirrors.
//!
//! # Inputs
//! [`Scene::load`] reads OBJ (+MTL), glTF 2.0 (`.gltf`/`.glb`), TOML scene files (see
//! `assets/scenes/example.toml`) and OBJ frame sequences given as a printf pattern
//! (`frames/frame_%03d.obj`). [`Scene::builtin`] needs no files.
//!
//! # Triangle ids
//! A triangle's id is its index in [`Geometry::triangles`]; ids never shift:
//! - OBJ: faces in file order, an n-gon fan-triangulated into n-2 triangles
//!   `(v0, v_i, v_i+1)`.
//! - glTF: nodes of the default scene (else scene 0) in traversal order (root nodes in order,
//!   depth-first pre-order, children in order); per node its mesh's primitives in order; per
//!   primitive its indices in order (three per triangle).
//! - TOML: objects in file order, each object's triangles in its own order (the rules above
//!   for mesh files). OBJ sequences come after all other objects, in file order, so their
//!   changing triangle counts never move the ids of anything else.
//! - Built-in scene: room, then the moving, deforming and fracturing objects, fixed.
//! - Zero-area triangles keep their id; they are simply never hit.
//! - A triangle with a NaN or infinite vertex keeps its slot but is marked invalid
//!   ([`Triangle::INVALID`] material, all three indices equal), so it is never hit; the
//!   loader counts such triangles in a [`SceneWarning::NonFiniteTriangles`].
//!
//! # Frames on the GPU
//! The static arrays ([`Geometry`]) are uploaded once. Each frame the CPU computes the small
//! [`FrameInputs`] with [`Scene::frame_inputs`] (palette of affine transforms, morph weights,
//! camera, lights) and the GPU evaluates [`deform_vertex`] for every vertex (formula in
//! [`deform`]). Only OBJ sequences change the static arrays: compare [`Scene::geometry_key`]
//! between frames and re-upload [`Scene::geometry_at`] when it differs.

mod animation;
mod builder;
mod builtin;
mod camera;
pub mod deform;
mod error;
mod geometry;
mod gltf_import;
mod input;
mod light;
#[cfg(test)]
mod loader_tests;
mod material;
mod obj;
mod procedural;
mod toml_scene;

use std::borrow::Cow;
use std::fmt;
use std::path::{Path, PathBuf};

use glam::Vec3;

pub use animation::{rotation_from_euler_degrees, Interpolation, Keyframes};
pub use camera::{Camera, CameraBasis};
pub use deform::{deform_vertex, deform_vertices, normal_matrix, DeformedVertices, FrameInputs};
pub use error::{SceneError, SceneWarning, SourceLocation};
pub use geometry::{DeformVertex, Geometry, MeshRange, MorphDelta, Triangle};
pub use input::{MeshInput, MeshTransform, SceneInput, SceneInputError};
pub use light::{GpuLight, Light, LightKind};
pub use material::{gpu_materials, GpuMaterial, Material, Texture};

use animation::Rig;

/// A loaded scene: static geometry, materials, and everything needed to produce each frame.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The file the scene came from (`builtin` for [`Scene::builtin`]).
    pub source: PathBuf,
    /// Geometry at the start of the time range (the same at every time unless the scene
    /// has OBJ sequences; see [`Scene::geometry_at`]).
    pub geometry: Geometry,
    /// Materials, indexed by [`Triangle::material`].
    pub materials: Vec<Material>,
    /// Non-fatal problems found while loading.
    pub warnings: Vec<SceneWarning>,
    /// Names of the glTF animation clips found; the first clip of each file plays.
    pub clip_names: Vec<String>,
    /// Animation start and end, seconds (equal for a still scene).
    pub time_range: (f32, f32),
    /// Frames per second for rendering the time range.
    pub frame_rate: f32,
    /// Geometry without the OBJ sequences' frames (empty, and unused, without sequences).
    base_geometry: Geometry,
    rig: Rig,
    sequences: Vec<Sequence>,
    /// Camera for sampling frames before a scene's cameras are settled (while loading).
    fallback_camera: Camera,
    /// See [`Scene::identity`].
    identity: u64,
    /// Rig node of each mesh of a scene built from a [`SceneInput`] (empty otherwise).
    mesh_nodes: Vec<usize>,
    /// See [`Scene::vertex_stamps`].
    vertex_stamps: Vec<u64>,
    /// Whether the only light is the headlight added because the file had none.
    generated_headlight: bool,
}

/// A fresh value for [`Scene::identity`].
pub(crate) fn next_scene_identity() -> u64 {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
}

/// The frames of one OBJ sequence; frame `i` shows from `start_time + i / frame_rate`.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Sequence {
    pub frames: Vec<Geometry>,
    pub frame_rate: f32,
    pub start_time: f32,
}

impl Sequence {
    fn frame_at(&self, time: f32) -> usize {
        let index = ((time - self.start_time) * self.frame_rate + 1e-4).floor();
        if index.is_nan() {
            return 0;
        }
        (index.max(0.0) as usize).min(self.frames.len() - 1)
    }
}

/// Identifies which static arrays a frame uses; when two frames' keys differ the GPU must
/// re-upload [`Scene::geometry_at`].
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct GeometryKey(Vec<usize>);

/// Counts for `gridrt info`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SceneInfo {
    /// The scene file.
    pub source: PathBuf,
    /// Triangles at the start time (including invalid ones).
    pub triangles: usize,
    /// Triangles marked invalid (NaN/Inf vertices).
    pub invalid_triangles: usize,
    /// Vertices at the start time.
    pub vertices: usize,
    /// Named meshes.
    pub meshes: usize,
    /// Materials.
    pub materials: usize,
    /// Lights (including a generated headlight).
    pub lights: usize,
    /// Cameras (including a generated framing camera when the file has none).
    pub cameras: usize,
    /// Palette entries per frame.
    pub palette_entries: usize,
    /// Morph weights per frame.
    pub morph_weights: usize,
    /// OBJ sequences.
    pub sequences: usize,
    /// Animation start and end, seconds.
    pub time_range: (f32, f32),
    /// Frames per second.
    pub frame_rate: f32,
    /// Number of frames in the time range.
    pub frames: usize,
    /// Warnings raised while loading.
    pub warnings: usize,
}

impl fmt::Display for SceneInfo {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "scene:      {}", self.source.display())?;
        writeln!(
            f,
            "triangles:  {} ({} invalid), {} vertices, {} meshes",
            self.triangles, self.invalid_triangles, self.vertices, self.meshes
        )?;
        writeln!(f, "materials:  {}", self.materials)?;
        writeln!(f, "lights:     {}", self.lights)?;
        writeln!(f, "cameras:    {}", self.cameras)?;
        writeln!(
            f,
            "per frame:  {} palette entries, {} morph weights",
            self.palette_entries, self.morph_weights
        )?;
        writeln!(f, "sequences:  {}", self.sequences)?;
        writeln!(
            f,
            "animation:  {:.3} s .. {:.3} s at {} fps ({} frames)",
            self.time_range.0, self.time_range.1, self.frame_rate, self.frames
        )?;
        write!(f, "warnings:   {}", self.warnings)
    }
}

impl Scene {
    /// Loads a scene, choosing the format by extension: `.obj`, `.gltf`, `.glb`, `.toml`; an
    /// `.obj` path containing a printf pattern (`%d`, `%03d`) loads a frame sequence.
    pub fn load(path: impl AsRef<Path>) -> Result<Scene, SceneError> {
        let path = path.as_ref();
        let extension = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        let is_pattern = path
            .to_str()
            .is_some_and(|p| obj::frame_pattern(p).is_some());
        // The parsers underneath (tobj, gltf) panic on some malformed data that the loaders
        // do not pre-validate; such a file is a parse error, never a crash.
        let guarded = |load: fn(&Path) -> Result<Scene, SceneError>| {
            std::panic::catch_unwind(|| load(path)).unwrap_or_else(|panic| {
                let detail = panic
                    .downcast_ref::<String>()
                    .map(String::as_str)
                    .or_else(|| panic.downcast_ref::<&str>().copied())
                    .unwrap_or("no detail");
                Err(SceneError::Parse {
                    at: SourceLocation::file(path),
                    reason: format!("malformed data the parser could not handle ({detail})"),
                })
            })
        };
        match extension.as_deref() {
            Some("obj") if is_pattern => guarded(obj::load_sequence_scene),
            Some("obj") => guarded(obj::load_scene),
            Some("gltf") | Some("glb") => guarded(gltf_import::load_scene),
            Some("toml") => guarded(toml_scene::load_scene),
            _ => Err(SceneError::UnknownFormat {
                path: path.to_path_buf(),
            }),
        }
    }

    /// The built-in procedural scene (no files needed), the renderer's default: a room with a
    /// mirror floor, a point and a spot light, moving rigid objects, a morphing sphere and a
    /// mesh that shatters into flying triangles (15,452 triangles, 8 s at 30 fps).
    pub fn builtin() -> Scene {
        builtin::scene()
    }

    /// Unique to each loaded or built scene (clones share it). Renderers key their uploaded
    /// geometry on it: after changing `geometry` or `materials` of a scene a renderer has
    /// drawn, call `Renderer::invalidate`.
    pub fn identity(&self) -> u64 {
        self.identity
    }

    /// Number of triangles at the start time (invalid ones included: they hold ids).
    pub fn triangle_count(&self) -> usize {
        self.geometry.triangles.len()
    }

    /// Number of lights (the same at every time).
    pub fn light_count(&self) -> usize {
        self.rig.lights.len()
    }

    /// Number of cameras; a file without one gets a generated camera that frames the scene
    /// from +z, counted here. The first camera is the one [`Scene::frame_inputs`] uses.
    pub fn camera_count(&self) -> usize {
        self.rig.cameras.len()
    }

    /// Length of [`FrameInputs::palette`].
    pub fn palette_len(&self) -> usize {
        self.rig.palette.len()
    }

    /// Length of [`FrameInputs::morph_weights`].
    pub fn morph_weight_count(&self) -> usize {
        self.rig.default_weights.len()
    }

    /// Number of frames in the time range at the frame rate (at least 1).
    pub fn frame_count(&self) -> usize {
        let span = (self.time_range.1 - self.time_range.0).max(0.0);
        // `as` saturates, so an absurd range gives many frames rather than an overflow.
        ((span * self.frame_rate + 1e-3).floor() as usize).saturating_add(1)
    }

    /// Time of frame `index`, seconds.
    pub fn frame_time(&self, index: usize) -> f32 {
        self.time_range.0 + index as f32 / self.frame_rate
    }

    /// Counts for `gridrt info`.
    pub fn info(&self) -> SceneInfo {
        SceneInfo {
            source: self.source.clone(),
            triangles: self.geometry.triangles.len(),
            invalid_triangles: self.geometry.triangles.len() - self.geometry.valid_triangle_count(),
            vertices: self.geometry.vertices.len(),
            meshes: self.geometry.meshes.len(),
            materials: self.materials.len(),
            lights: self.light_count(),
            cameras: self.camera_count(),
            palette_entries: self.palette_len(),
            morph_weights: self.morph_weight_count(),
            sequences: self.sequences.len(),
            time_range: self.time_range,
            frame_rate: self.frame_rate,
            frames: self.frame_count(),
            warnings: self.warnings.len(),
        }
    }

    /// The per-frame inputs at `time` seconds (clamped to each track's keyed range).
    pub fn frame_inputs(&self, time: f32) -> FrameInputs {
        self.rig.evaluate(time, self.fallback_camera)
    }

    /// Which static arrays are in use at `time`.
    pub fn geometry_key(&self, time: f32) -> GeometryKey {
        GeometryKey(self.sequences.iter().map(|s| s.frame_at(time)).collect())
    }

    /// The static arrays in use at `time`: borrowed when they are those of the start time,
    /// built (fixed geometry followed by each sequence's current frame) otherwise.
    pub fn geometry_at(&self, time: f32) -> Cow<'_, Geometry> {
        if self.sequences.is_empty() {
            return Cow::Borrowed(&self.geometry);
        }
        let start_key = self.geometry_key(self.time_range.0);
        let key = self.geometry_key(time);
        if key == start_key && !self.geometry.triangles.is_empty() {
            return Cow::Borrowed(&self.geometry);
        }
        let mut geometry = self.base_geometry.clone();
        for (sequence, frame) in self.sequences.iter().zip(key.0) {
            geometry.extend(&sequence.frames[frame]);
        }
        Cow::Owned(geometry)
    }

    /// Adds a constant white point light at `position` with `intensity` candela (default:
    /// the squared distance to the scene's bounding-box centre at the start time, so the
    /// centre gets an irradiance of about 1). The first light added replaces the headlight
    /// generated for a file without lights, so the frame is lit by exactly the lights added.
    pub fn add_point_light(&mut self, position: Vec3, intensity: Option<f32>) {
        if std::mem::take(&mut self.generated_headlight) {
            self.rig.lights.clear();
        }
        let intensity = intensity.unwrap_or_else(|| {
            let corners = self.world_triangles(self.time_range.0);
            let points = corners.iter().flatten().filter(|p| p.is_finite());
            let (lo, hi) = points.fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(*p), hi.max(*p))
            });
            let centre = if lo.cmple(hi).all() {
                (lo + hi) * 0.5
            } else {
                Vec3::ZERO
            };
            (centre - position).length_squared().max(f32::MIN_POSITIVE)
        });
        self.rig.lights.push(animation::LightSource::Keyed {
            name: format!("point light {}", self.rig.lights.len()),
            kind: LightKind::Point,
            position: Keyframes::constant(&position.to_array()),
            direction: Keyframes::constant(&[0.0, -1.0, 0.0]),
            color: Keyframes::constant(&[1.0, 1.0, 1.0]),
            intensity: Keyframes::constant(&[intensity]),
            range: None,
        });
    }

    /// World-space corners of every triangle at `time`, in id order (invalid triangles come
    /// out degenerate); a convenience built on [`Scene::frame_inputs`] and
    /// [`deform_vertices`].
    pub fn world_triangles(&self, time: f32) -> Vec<[Vec3; 3]> {
        let geometry = self.geometry_at(time);
        let deformed = deform_vertices(&geometry, &self.frame_inputs(time));
        geometry
            .triangles
            .iter()
            .map(|t| {
                t.indices
                    .map(|i| Vec3::from(deformed.positions[i as usize]))
            })
            .collect()
    }
}

/// The closest hit among `triangles` (all double-sided) by the crate's reference tracer.
#[cfg(test)]
pub(crate) fn closest_hit(
    triangles: &[[glam::Vec3; 3]],
    origin: glam::Vec3,
    direction: glam::Vec3,
    t_min: f32,
) -> Option<crate::reference::RayHit> {
    let set = crate::reference::TriangleSet::new(triangles, &vec![true; triangles.len()])
        .expect("one flag per triangle");
    let hit = crate::reference::brute_force::closest_hit(
        &set,
        origin,
        direction,
        t_min,
        f32::INFINITY,
        crate::reference::CullMode::None,
    );
    hit.is_hit().then_some(hit)
}
