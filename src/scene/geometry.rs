//! Static per-vertex and per-triangle arrays, laid out for upload to the GPU.
//!
//! The arrays never change while an animation plays (only OBJ frame sequences replace them,
//! see [`crate::scene::Scene::geometry_at`]); per-frame motion comes from
//! [`crate::scene::FrameInputs`].

use std::path::Path;

use crate::scene::error::SceneWarning;

/// One rest-pose vertex with everything needed to deform it on the GPU.
///
/// 80 bytes, laid out like the WGSL struct
/// `{ position: vec3<f32>, morph_base: u32, normal: vec3<f32>, morph_count: u32,
/// uv: vec2<f32>, weight_base: u32, _padding: u32, joints: vec4<u32>, weights: vec4<f32> }`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct DeformVertex {
    /// Rest position in the space the palette maps from (mesh space).
    pub position: [f32; 3],
    /// Index into `Geometry::morph_deltas` of this vertex's first morph delta.
    pub morph_base: u32,
    /// Rest normal; all zero when the source gave none (use the geometric normal).
    pub normal: [f32; 3],
    /// Number of morph targets; deltas are `morph_deltas[morph_base .. morph_base + count]`.
    pub morph_count: u32,
    /// Texture coordinate (zero when the source gave none).
    pub uv: [f32; 2],
    /// Index into `FrameInputs::morph_weights` of the weight of target 0.
    pub weight_base: u32,
    /// Keeps `joints` 16-byte aligned as WGSL requires; always zero.
    pub _padding: u32,
    /// Palette slots of up to four influences.
    pub joints: [u32; 4],
    /// Influence weights, summing to 1 (unused influences have weight 0).
    pub weights: [f32; 4],
}

/// One morph target's displacement of one vertex. 32 bytes, laid out like the WGSL struct
/// `{ position: vec3<f32>, normal: vec3<f32> }`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct MorphDelta {
    /// Position displacement at full weight.
    pub position: [f32; 3],
    /// Keeps `normal` 16-byte aligned; always zero.
    pub _padding0: f32,
    /// Normal displacement at full weight.
    pub normal: [f32; 3],
    /// Rounds the struct to 32 bytes; always zero.
    pub _padding1: f32,
}

/// One triangle: three vertex indices and a material. 16 bytes.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Triangle {
    /// Indices into `Geometry::vertices`.
    pub indices: [u32; 3],
    /// Index into `Scene::materials`, or [`Triangle::INVALID`] for a triangle that must never
    /// be hit (it had a NaN/Inf vertex; its indices are then all equal, so it is degenerate
    /// too and a GPU that ignores the marker still never hits it).
    pub material: u32,
}

impl Triangle {
    /// `material` value of a triangle that keeps its id but is never hit.
    pub const INVALID: u32 = u32::MAX;

    /// Whether the triangle may be hit.
    pub fn is_valid(&self) -> bool {
        self.material != Self::INVALID
    }
}

/// A named run of triangles and vertices that came from one mesh (or primitive) of a file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MeshRange {
    /// Name from the file (object, node/mesh, or TOML object name).
    pub name: String,
    /// First triangle id.
    pub first_triangle: u32,
    /// Number of triangles.
    pub triangle_count: u32,
    /// First vertex index.
    pub first_vertex: u32,
    /// Number of vertices.
    pub vertex_count: u32,
}

/// All static arrays of a scene. Triangle ids are indices into `triangles`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Geometry {
    /// Rest-pose vertices.
    pub vertices: Vec<DeformVertex>,
    /// Morph deltas, grouped per vertex (see [`DeformVertex::morph_base`]).
    pub morph_deltas: Vec<MorphDelta>,
    /// Triangles in id order.
    pub triangles: Vec<Triangle>,
    /// Which runs of triangles came from which mesh.
    pub meshes: Vec<MeshRange>,
}

/// How a mesh's vertices attach to the palette.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Binding {
    /// Every vertex follows one palette slot (a rigid node).
    Rigid(u32),
    /// Per-vertex slots and weights (skinning, or one slot per fragment).
    PerVertex {
        joints: Vec<[u32; 4]>,
        weights: Vec<[f32; 4]>,
    },
}

/// One morph target of a mesh: per-vertex displacements.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct MorphTarget {
    pub positions: Vec<[f32; 3]>,
    pub normals: Option<Vec<[f32; 3]>>,
}

/// A mesh as a loader hands it over, before it is appended to a [`Geometry`].
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct MeshData {
    pub name: String,
    pub positions: Vec<[f32; 3]>,
    pub normals: Option<Vec<[f32; 3]>>,
    pub uvs: Option<Vec<[f32; 2]>>,
    pub triangles: Vec<[u32; 3]>,
    /// One material per triangle.
    pub materials: Vec<u32>,
    pub binding: Binding,
    pub morph_targets: Vec<MorphTarget>,
    /// Where this mesh's morph weights start in `FrameInputs::morph_weights`.
    pub weight_base: u32,
}

impl MeshData {
    /// A mesh with one material and one palette slot, no normals/UVs/morphs.
    pub fn rigid(
        name: impl Into<String>,
        positions: Vec<[f32; 3]>,
        triangles: Vec<[u32; 3]>,
        material: u32,
        slot: u32,
    ) -> Self {
        let count = triangles.len();
        Self {
            name: name.into(),
            positions,
            normals: None,
            uvs: None,
            triangles,
            materials: vec![material; count],
            binding: Binding::Rigid(slot),
            morph_targets: Vec::new(),
            weight_base: 0,
        }
    }

    /// Why the arrays are inconsistent, if they are (the caller adds the location).
    pub fn inconsistency(&self) -> Option<String> {
        let vertex_count = self.positions.len();
        let lengths_ok = self
            .normals
            .as_ref()
            .map_or(true, |n| n.len() == vertex_count)
            && self
                .uvs
                .as_ref()
                .map_or(true, |uv| uv.len() == vertex_count)
            && self.materials.len() == self.triangles.len();
        if !lengths_ok {
            return Some("attribute arrays differ in length from the position array".into());
        }
        if let Binding::PerVertex { joints, weights } = &self.binding {
            if joints.len() != vertex_count || weights.len() != vertex_count {
                return Some("joint/weight arrays differ in length from the position array".into());
            }
        }
        for target in &self.morph_targets {
            let normals_ok = target
                .normals
                .as_ref()
                .map_or(true, |n| n.len() == vertex_count);
            if target.positions.len() != vertex_count || !normals_ok {
                return Some("a morph target's length differs from the position array".into());
            }
        }
        self.triangles
            .iter()
            .enumerate()
            .find_map(|(index, triangle)| {
                triangle
                    .iter()
                    .find(|&&vertex| vertex as usize >= vertex_count)
                    .map(|vertex| {
                        format!(
                            "triangle {index} uses vertex {vertex} but there are {vertex_count}"
                        )
                    })
            })
    }
}

impl Geometry {
    /// Appends a mesh whose arrays were checked with [`MeshData::inconsistency`]. Triangles
    /// keep their order; those touching a NaN/Inf position keep their slot but are marked
    /// [`Triangle::INVALID`], and a warning naming `source` counts them.
    pub(crate) fn append(&mut self, mesh: MeshData, source: &Path) -> Option<SceneWarning> {
        let first_vertex = self.vertices.len() as u32;
        let first_triangle = self.triangles.len() as u32;
        let target_count = mesh.morph_targets.len() as u32;
        for (index, position) in mesh.positions.iter().enumerate() {
            let finite = position.iter().all(|c| c.is_finite());
            let (joints, weights) = match &mesh.binding {
                Binding::Rigid(slot) => ([*slot, 0, 0, 0], [1.0, 0.0, 0.0, 0.0]),
                Binding::PerVertex { joints, weights } => (joints[index], weights[index]),
            };
            self.vertices.push(DeformVertex {
                // Non-finite positions are zeroed so GPU bounds computations stay finite; the
                // triangles using them are marked invalid below.
                position: if finite { *position } else { [0.0; 3] },
                morph_base: self.morph_deltas.len() as u32,
                normal: mesh
                    .normals
                    .as_ref()
                    .map_or([0.0; 3], |n| finite_or_zero(n[index])),
                morph_count: target_count,
                uv: mesh.uvs.as_ref().map_or([0.0; 2], |uv| uv[index]),
                weight_base: mesh.weight_base,
                _padding: 0,
                joints,
                weights,
            });
            for target in &mesh.morph_targets {
                self.morph_deltas.push(MorphDelta {
                    position: finite_or_zero(target.positions[index]),
                    _padding0: 0.0,
                    normal: target
                        .normals
                        .as_ref()
                        .map_or([0.0; 3], |n| finite_or_zero(n[index])),
                    _padding1: 0.0,
                });
            }
        }
        let mut invalid = 0;
        let mut first_invalid = None;
        for (triangle, &material) in mesh.triangles.iter().zip(&mesh.materials) {
            let id = self.triangles.len() as u32;
            let finite = triangle
                .iter()
                .all(|&v| mesh.positions[v as usize].iter().all(|c| c.is_finite()));
            let indices = triangle.map(|v| v + first_vertex);
            self.triangles.push(if finite {
                Triangle { indices, material }
            } else {
                invalid += 1;
                first_invalid.get_or_insert(id);
                Triangle {
                    indices: [indices[0]; 3],
                    material: Triangle::INVALID,
                }
            });
        }
        self.meshes.push(MeshRange {
            name: mesh.name,
            first_triangle,
            triangle_count: mesh.triangles.len() as u32,
            first_vertex,
            vertex_count: mesh.positions.len() as u32,
        });
        first_invalid.map(|first_triangle| SceneWarning::NonFiniteTriangles {
            path: source.to_path_buf(),
            count: invalid,
            first_triangle,
        })
    }

    /// Appends all arrays of `other`, shifting its indices; used to place a frame of an OBJ
    /// sequence after the fixed geometry.
    pub(crate) fn extend(&mut self, other: &Geometry) {
        let vertex_offset = self.vertices.len() as u32;
        let delta_offset = self.morph_deltas.len() as u32;
        let triangle_offset = self.triangles.len() as u32;
        self.vertices
            .extend(other.vertices.iter().map(|v| DeformVertex {
                morph_base: v.morph_base + delta_offset,
                ..*v
            }));
        self.morph_deltas.extend_from_slice(&other.morph_deltas);
        self.triangles
            .extend(other.triangles.iter().map(|t| Triangle {
                indices: t.indices.map(|i| i + vertex_offset),
                material: t.material,
            }));
        self.meshes.extend(other.meshes.iter().map(|m| MeshRange {
            first_triangle: m.first_triangle + triangle_offset,
            first_vertex: m.first_vertex + vertex_offset,
            ..m.clone()
        }));
    }

    /// Number of triangles that may be hit.
    pub fn valid_triangle_count(&self) -> usize {
        self.triangles.iter().filter(|t| t.is_valid()).count()
    }
}

fn finite_or_zero<const N: usize>(value: [f32; N]) -> [f32; N] {
    if value.iter().all(|c| c.is_finite()) {
        value
    } else {
        [0.0; N]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gpu_layouts_have_the_documented_sizes() {
        assert_eq!(std::mem::size_of::<DeformVertex>(), 80);
        assert_eq!(std::mem::offset_of!(DeformVertex, normal), 16);
        assert_eq!(std::mem::offset_of!(DeformVertex, uv), 32);
        assert_eq!(std::mem::offset_of!(DeformVertex, joints), 48);
        assert_eq!(std::mem::offset_of!(DeformVertex, weights), 64);
        assert_eq!(std::mem::size_of::<MorphDelta>(), 32);
        assert_eq!(std::mem::offset_of!(MorphDelta, normal), 16);
        assert_eq!(std::mem::size_of::<Triangle>(), 16);
    }

    #[test]
    fn non_finite_triangles_keep_their_slot_and_are_counted() {
        let mesh = MeshData::rigid(
            "m",
            vec![
                [0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0],
                [0.0, 1.0, 0.0],
                [f32::NAN, 0.0, 0.0],
            ],
            vec![[0, 1, 2], [1, 3, 2], [0, 1, 2]],
            0,
            0,
        );
        let mut geometry = Geometry::default();
        let warning = geometry.append(mesh, Path::new("m.obj"));
        assert_eq!(geometry.triangles.len(), 3);
        assert!(geometry.triangles[0].is_valid());
        assert!(!geometry.triangles[1].is_valid());
        assert_eq!(geometry.triangles[1].indices, [1, 1, 1]);
        assert!(geometry.triangles[2].is_valid());
        assert_eq!(geometry.vertices[3].position, [0.0; 3]);
        assert_eq!(
            warning,
            Some(SceneWarning::NonFiniteTriangles {
                path: "m.obj".into(),
                count: 1,
                first_triangle: 1
            })
        );
    }

    #[test]
    fn inconsistent_meshes_are_reported() {
        let mesh = MeshData::rigid("m", vec![[0.0; 3]; 2], vec![[0, 1, 2]], 0, 0);
        assert!(mesh.inconsistency().unwrap().contains("vertex 2"));
    }
}
