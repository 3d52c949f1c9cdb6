//! Scenes from the caller's own arrays ([`SceneInput`]), and per-frame updates of their
//! vertex positions and mesh transforms that renderers upload without re-sending topology.

use std::path::Path;

use glam::{Quat, Vec3};

use crate::scene::animation::{Keyframes, LightSource, PaletteSource, RigNode};
use crate::scene::builder::{camera_source, SceneBuilder, Timing};
use crate::scene::camera::Camera;
use crate::scene::error::SceneError;
use crate::scene::geometry::{Binding, MeshData};
use crate::scene::light::{Light, LightKind};
use crate::scene::material::Material;
use crate::scene::Scene;

/// One mesh of caller data: positions and triangles, with optional per-vertex normals and
/// UVs and per-triangle materials. Positions are in the mesh's own space, placed in the
/// world by its [`MeshTransform`] (identity unless set).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MeshInput {
    /// A name for messages and `gridrt info`.
    pub name: String,
    /// Vertex positions.
    pub positions: Vec<[f32; 3]>,
    /// Triangles as three indices into `positions`; triangle ids follow this order.
    pub indices: Vec<[u32; 3]>,
    /// One normal per vertex (`None`: the geometric normal is used).
    pub normals: Option<Vec<[f32; 3]>>,
    /// One texture coordinate per vertex.
    pub uvs: Option<Vec<[f32; 2]>>,
    /// One material index per triangle (`None`: every triangle uses `material`).
    pub triangle_materials: Option<Vec<u32>>,
    /// Material of every triangle when `triangle_materials` is `None`.
    pub material: u32,
}

impl MeshInput {
    /// A mesh with material 0 and no normals, UVs or per-triangle materials.
    pub fn new(
        name: impl Into<String>,
        positions: Vec<[f32; 3]>,
        indices: Vec<[u32; 3]>,
    ) -> MeshInput {
        MeshInput {
            name: name.into(),
            positions,
            indices,
            ..Default::default()
        }
    }
}

/// Where a mesh of a [`SceneInput`] scene sits in the world: scale, then rotation, then
/// translation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshTransform {
    /// Translation.
    pub translation: Vec3,
    /// Rotation (normalised before use).
    pub rotation: Quat,
    /// Scale per axis.
    pub scale: Vec3,
}

impl Default for MeshTransform {
    fn default() -> Self {
        MeshTransform {
            translation: Vec3::ZERO,
            rotation: Quat::IDENTITY,
            scale: Vec3::ONE,
        }
    }
}

/// Why caller data cannot form a scene or an update.
#[derive(Debug, thiserror::Error)]
pub enum SceneInputError {
    /// The scene has no triangles at all.
    #[error("the scene has no triangles")]
    NoTriangles,
    /// An array's length does not match what it describes.
    #[error("mesh {mesh}: {what} has {got} elements, expected {expected}")]
    Length {
        /// Mesh index.
        mesh: usize,
        /// Which array.
        what: &'static str,
        /// Elements given.
        got: usize,
        /// Elements required.
        expected: usize,
    },
    /// A triangle names a vertex that does not exist.
    #[error("mesh {mesh}: triangle {triangle} uses vertex {index}, but there are {vertices}")]
    VertexIndex {
        /// Mesh index.
        mesh: usize,
        /// Triangle index within the mesh.
        triangle: usize,
        /// The bad index.
        index: u32,
        /// Vertices in the mesh.
        vertices: usize,
    },
    /// A triangle names a material that does not exist.
    #[error(
        "mesh {mesh}: triangle {triangle} uses material {material}, but there are {materials}"
    )]
    MaterialIndex {
        /// Mesh index.
        mesh: usize,
        /// Triangle index within the mesh.
        triangle: usize,
        /// The bad index.
        material: u32,
        /// Materials in the scene (at least 1: a default is added when none is given).
        materials: usize,
    },
    /// A value is NaN or infinite.
    #[error("mesh {mesh}: {what} {element} is not finite")]
    NonFinite {
        /// Mesh index.
        mesh: usize,
        /// Which array.
        what: &'static str,
        /// Element index.
        element: usize,
    },
    /// A light cannot shine.
    #[error("light {light}: {reason}")]
    Light {
        /// Light index.
        light: usize,
        /// What is wrong.
        reason: &'static str,
    },
    /// A material cannot be shaded ([`Material::problem`]).
    #[error("material {material}: {reason}")]
    Material {
        /// Material index.
        material: usize,
        /// What is wrong.
        reason: &'static str,
    },
    /// A camera cannot form a frame.
    #[error("camera {camera}: {reason}")]
    Camera {
        /// Camera index.
        camera: usize,
        /// What is wrong.
        reason: &'static str,
    },
    /// An update names a mesh the scene does not have.
    #[error("mesh {mesh} does not exist (the scene has {meshes})")]
    UnknownMesh {
        /// The index given.
        mesh: usize,
        /// Meshes in the scene.
        meshes: usize,
    },
    /// Per-mesh transforms exist only in scenes built from a [`SceneInput`].
    #[error("mesh {mesh}: only scenes built from caller data take mesh transforms")]
    NotAnInputScene {
        /// The index given.
        mesh: usize,
    },
    /// Vertex updates need fixed topology; scenes with OBJ sequences change theirs.
    #[error(
        "the scene plays OBJ sequences, whose topology changes; its vertices cannot be updated"
    )]
    SequenceScene,
    /// The assembled scene failed its final check.
    #[error(transparent)]
    Scene(#[from] SceneError),
}

/// A scene from the caller's data: meshes, materials, lights and cameras. Without lights a
/// headlight is added, without cameras one that frames the scene from +z, without materials
/// a default diffuse one. The scene is still (time 0); move it with
/// [`Scene::set_mesh_positions`] and [`Scene::set_mesh_transform`] between frames.
///
/// ```
/// use gridrt::scene::{MeshInput, SceneInput, SceneInputError};
/// let quad = MeshInput::new(
///     "quad",
///     vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]],
///     vec![[0, 1, 2], [0, 2, 3]],
/// );
/// let scene = SceneInput::new().mesh(quad.clone()).build()?;
/// assert_eq!(scene.triangle_count(), 2);
///
/// let mut broken = quad;
/// broken.indices.push([0, 1, 7]);
/// assert!(matches!(
///     SceneInput::new().mesh(broken).build(),
///     Err(SceneInputError::VertexIndex { triangle: 2, index: 7, .. })
/// ));
/// # Ok::<(), SceneInputError>(())
/// ```
#[derive(Debug, Clone, Default)]
pub struct SceneInput {
    /// The meshes, in triangle-id order.
    pub meshes: Vec<MeshInput>,
    /// Materials, indexed by the meshes' material indices.
    pub materials: Vec<Material>,
    /// Lights, in world space.
    pub lights: Vec<Light>,
    /// Cameras; the first is the scene camera.
    pub cameras: Vec<Camera>,
}

impl SceneInput {
    /// An empty description.
    pub fn new() -> SceneInput {
        SceneInput::default()
    }

    /// Adds a mesh.
    pub fn mesh(mut self, mesh: MeshInput) -> SceneInput {
        self.meshes.push(mesh);
        self
    }

    /// Adds a material.
    pub fn material(mut self, material: Material) -> SceneInput {
        self.materials.push(material);
        self
    }

    /// Adds a light.
    pub fn light(mut self, light: Light) -> SceneInput {
        self.lights.push(light);
        self
    }

    /// Adds a camera.
    pub fn camera(mut self, camera: Camera) -> SceneInput {
        self.cameras.push(camera);
        self
    }

    /// Checks everything and builds the scene.
    pub fn build(self) -> Result<Scene, SceneInputError> {
        let material_count = self.materials.len().max(1);
        if self.meshes.iter().all(|m| m.indices.is_empty()) {
            return Err(SceneInputError::NoTriangles);
        }
        for (index, mesh) in self.meshes.iter().enumerate() {
            check_mesh(index, mesh, material_count)?;
        }
        for (index, light) in self.lights.iter().enumerate() {
            if let Some(reason) = light_problem(light) {
                return Err(SceneInputError::Light {
                    light: index,
                    reason,
                });
            }
        }
        for (index, material) in self.materials.iter().enumerate() {
            if let Some(reason) = material.problem() {
                return Err(SceneInputError::Material {
                    material: index,
                    reason,
                });
            }
        }
        for (index, camera) in self.cameras.iter().enumerate() {
            if let Some(reason) = camera.problem() {
                return Err(SceneInputError::Camera {
                    camera: index,
                    reason,
                });
            }
        }
        let source = Path::new("caller data");
        let mut builder = SceneBuilder::default();
        builder.materials = self.materials;
        let mut mesh_nodes = Vec::with_capacity(self.meshes.len());
        for mesh in self.meshes {
            let node = builder.rig.add_node(RigNode::identity(None));
            let slot = builder.rig.palette.len() as u32;
            builder.rig.palette.push(PaletteSource::Node(node));
            mesh_nodes.push(node);
            let count = mesh.indices.len();
            builder.add_mesh(
                MeshData {
                    name: mesh.name,
                    positions: mesh.positions,
                    normals: mesh.normals,
                    uvs: mesh.uvs,
                    triangles: mesh.indices,
                    materials: mesh
                        .triangle_materials
                        .unwrap_or_else(|| vec![mesh.material; count]),
                    binding: Binding::Rigid(slot),
                    morph_targets: Vec::new(),
                    weight_base: 0,
                },
                source,
            )?;
        }
        for light in self.lights {
            builder.rig.lights.push(LightSource::Keyed {
                name: light.name,
                kind: light.kind,
                position: Keyframes::constant(&light.position.to_array()),
                direction: Keyframes::constant(&light.direction.normalize_or_zero().to_array()),
                color: Keyframes::constant(&light.color),
                intensity: Keyframes::constant(&[light.intensity]),
                range: light.range,
            });
        }
        builder
            .rig
            .cameras
            .extend(self.cameras.into_iter().map(camera_source));
        let timing = Timing {
            start: Some(0.0),
            end: Some(0.0),
            frame_rate: None,
        };
        let mut scene = builder.finish(source, timing)?;
        scene.mesh_nodes = mesh_nodes;
        Ok(scene)
    }
}

fn check_mesh(index: usize, mesh: &MeshInput, materials: usize) -> Result<(), SceneInputError> {
    let vertices = mesh.positions.len();
    let length = |what, got: usize, expected: usize| {
        if got == expected {
            Ok(())
        } else {
            Err(SceneInputError::Length {
                mesh: index,
                what,
                got,
                expected,
            })
        }
    };
    if let Some(normals) = &mesh.normals {
        length("normals", normals.len(), vertices)?;
        check_finite(index, "normal", normals)?;
    }
    if let Some(uvs) = &mesh.uvs {
        length("uvs", uvs.len(), vertices)?;
        check_finite(index, "uv", uvs)?;
    }
    if let Some(per_triangle) = &mesh.triangle_materials {
        length("triangle_materials", per_triangle.len(), mesh.indices.len())?;
    }
    check_finite(index, "position", &mesh.positions)?;
    for (triangle, corners) in mesh.indices.iter().enumerate() {
        if let Some(&bad) = corners.iter().find(|&&v| v as usize >= vertices) {
            return Err(SceneInputError::VertexIndex {
                mesh: index,
                triangle,
                index: bad,
                vertices,
            });
        }
        let material = mesh
            .triangle_materials
            .as_ref()
            .map_or(mesh.material, |m| m[triangle]);
        if material as usize >= materials {
            return Err(SceneInputError::MaterialIndex {
                mesh: index,
                triangle,
                material,
                materials,
            });
        }
    }
    Ok(())
}

fn check_finite<const N: usize>(
    mesh: usize,
    what: &'static str,
    values: &[[f32; N]],
) -> Result<(), SceneInputError> {
    match values.iter().position(|v| v.iter().any(|c| !c.is_finite())) {
        Some(element) => Err(SceneInputError::NonFinite {
            mesh,
            what,
            element,
        }),
        None => Ok(()),
    }
}

fn light_problem(light: &Light) -> Option<&'static str> {
    let finite = light.position.is_finite()
        && light.direction.is_finite()
        && light.color.iter().all(|c| c.is_finite())
        && light.intensity.is_finite()
        && light.range.map_or(true, f32::is_finite);
    if !finite {
        return Some("non-finite value");
    }
    if light.intensity < 0.0 || light.color.iter().any(|&c| c < 0.0) {
        return Some("negative intensity or colour");
    }
    // The GPU reads a range of 0 as none: a light with no reach would shine everywhere.
    if light.range.is_some_and(|r| r <= 0.0) {
        return Some("range must be > 0");
    }
    if let LightKind::Spot {
        inner_cone,
        outer_cone,
    } = light.kind
    {
        if !(inner_cone.is_finite() && outer_cone.is_finite() && inner_cone <= outer_cone) {
            return Some("spot cone angles must be finite with inner <= outer");
        }
        if light.direction.length_squared() == 0.0 {
            return Some("a spot light needs a direction");
        }
    }
    None
}

impl Scene {
    /// Replaces mesh `mesh`'s vertex positions (in its own space) and, when given, its
    /// normals, keeping its triangles. A renderer that drew the scene uploads only the
    /// changed meshes' vertices on its next frame; topology and materials stay on the GPU.
    pub fn set_mesh_positions(
        &mut self,
        mesh: usize,
        positions: &[[f32; 3]],
        normals: Option<&[[f32; 3]]>,
    ) -> Result<(), SceneInputError> {
        if !self.sequences.is_empty() {
            return Err(SceneInputError::SequenceScene);
        }
        let range = self
            .geometry
            .meshes
            .get(mesh)
            .ok_or(SceneInputError::UnknownMesh {
                mesh,
                meshes: self.geometry.meshes.len(),
            })?;
        let expected = range.vertex_count as usize;
        let length = |what, got: usize| {
            if got == expected {
                Ok(())
            } else {
                Err(SceneInputError::Length {
                    mesh,
                    what,
                    got,
                    expected,
                })
            }
        };
        length("positions", positions.len())?;
        check_finite(mesh, "position", positions)?;
        if let Some(normals) = normals {
            length("normals", normals.len())?;
            check_finite(mesh, "normal", normals)?;
        }
        let first = range.first_vertex as usize;
        let vertices = &mut self.geometry.vertices[first..first + expected];
        for (index, (vertex, position)) in vertices.iter_mut().zip(positions).enumerate() {
            vertex.position = *position;
            if let Some(normals) = normals {
                vertex.normal = normals[index];
            }
        }
        if self.vertex_stamps.len() < self.geometry.meshes.len() {
            self.vertex_stamps.resize(self.geometry.meshes.len(), 0);
        }
        self.vertex_stamps[mesh] = super::next_scene_identity();
        Ok(())
    }

    /// Places mesh `mesh` of a scene built from a [`SceneInput`] in the world from the next
    /// frame on; only the per-frame transform palette is uploaded.
    pub fn set_mesh_transform(
        &mut self,
        mesh: usize,
        transform: MeshTransform,
    ) -> Result<(), SceneInputError> {
        let node = *self
            .mesh_nodes
            .get(mesh)
            .ok_or(if self.mesh_nodes.is_empty() {
                SceneInputError::NotAnInputScene { mesh }
            } else {
                SceneInputError::UnknownMesh {
                    mesh,
                    meshes: self.mesh_nodes.len(),
                }
            })?;
        let finite = transform.translation.is_finite()
            && transform.rotation.is_finite()
            && transform.scale.is_finite()
            && transform.rotation.length_squared() > 0.0;
        if !finite {
            return Err(SceneInputError::NonFinite {
                mesh,
                what: "transform",
                element: 0,
            });
        }
        let rig_node = &mut self.rig.nodes[node];
        rig_node.translation = transform.translation;
        rig_node.rotation = transform.rotation.normalize();
        rig_node.scale = transform.scale;
        Ok(())
    }

    /// When each mesh's vertices last changed through [`Scene::set_mesh_positions`]
    /// (0: never); renderers compare these to upload only what changed.
    pub fn vertex_stamps(&self) -> &[u64] {
        &self.vertex_stamps
    }
}
