//! Per-frame inputs and the CPU reference of the per-vertex deformation the GPU mirrors.
//!
//! For a vertex `v` with influences `(j_i, w_i)`, `i = 0..4`, morph targets
//! `m = 0..v.morph_count` with deltas `d_m = morph_deltas[v.morph_base + m]` and weights
//! `k_m = morph_weights[v.weight_base + m]`:
//!
//! ```text
//! p_morphed = v.position + Σ_m k_m · d_m.position
//! n_morphed = v.normal   + Σ_m k_m · d_m.normal
//! p = Σ_i w_i · (palette[j_i] · (p_morphed, 1)).xyz
//! n = normalize(Σ_i w_i · N(palette[j_i]) · n_morphed)      (n = 0 if the sum is 0)
//! N(M) = cofactor(A) / det(A), A = upper-left 3x3 of M
//!      = [a1×a2, a2×a0, a0×a1] / det(A) as columns, a_k = column k of A
//! ```
//!
//! `N(M)` is exactly the inverse-transpose of `A`, so non-uniform scale is handled; a
//! contribution whose `|det(A)|` is below `1e-20` (a collapsed joint) is skipped. Influences or
//! morph deltas whose indices fall outside the arrays are skipped too, so bad input never
//! panics. Weights with `w_i = 0` contribute nothing and may be skipped by the GPU.

use glam::{Mat3, Mat4, Vec3};

use crate::scene::camera::Camera;
use crate::scene::geometry::{DeformVertex, Geometry, MorphDelta};
use crate::scene::light::Light;

/// Everything that changes from frame to frame; small compared with the static geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameInputs {
    /// The time these inputs were sampled at, seconds.
    pub time: f32,
    /// Affine transforms from mesh space to world space, indexed by `DeformVertex::joints`.
    /// Rigid node: the node's world matrix. Skin joint: `world(joint) · inverse_bind`.
    pub palette: Vec<Mat4>,
    /// Morph target weights, indexed by `DeformVertex::weight_base + target`.
    pub morph_weights: Vec<f32>,
    /// The camera to render with.
    pub camera: Camera,
    /// The lights, in world space.
    pub lights: Vec<Light>,
}

/// World-space vertices after deformation, in the order of `Geometry::vertices`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DeformedVertices {
    /// World positions.
    pub positions: Vec<[f32; 3]>,
    /// Unit world normals (zero where the vertex has none).
    pub normals: Vec<[f32; 3]>,
}

/// The inverse-transpose of the linear part of `matrix`, or `None` when it is singular.
pub fn normal_matrix(matrix: &Mat4) -> Option<Mat3> {
    let linear = Mat3::from_mat4(*matrix);
    let determinant = linear.determinant();
    if determinant.abs() < 1e-20 {
        return None;
    }
    let (a0, a1, a2) = (linear.x_axis, linear.y_axis, linear.z_axis);
    Some(Mat3::from_cols(a1.cross(a2), a2.cross(a0), a0.cross(a1)) * determinant.recip())
}

/// Deforms one vertex: `(world position, unit world normal)` per the module's formula.
pub fn deform_vertex(
    vertex: &DeformVertex,
    morph_deltas: &[MorphDelta],
    inputs: &FrameInputs,
) -> (Vec3, Vec3) {
    let mut position = Vec3::from(vertex.position);
    let mut normal = Vec3::from(vertex.normal);
    for target in 0..vertex.morph_count {
        let delta = morph_deltas.get((vertex.morph_base + target) as usize);
        let weight = inputs
            .morph_weights
            .get((vertex.weight_base + target) as usize);
        if let (Some(delta), Some(&weight)) = (delta, weight) {
            position += weight * Vec3::from(delta.position);
            normal += weight * Vec3::from(delta.normal);
        }
    }
    let mut world_position = Vec3::ZERO;
    let mut world_normal = Vec3::ZERO;
    for (&joint, &weight) in vertex.joints.iter().zip(&vertex.weights) {
        if weight == 0.0 {
            continue;
        }
        let Some(matrix) = inputs.palette.get(joint as usize) else {
            continue;
        };
        world_position += weight * matrix.transform_point3(position);
        if let Some(normal_transform) = normal_matrix(matrix) {
            world_normal += weight * (normal_transform * normal);
        }
    }
    (world_position, world_normal.normalize_or_zero())
}

/// Deforms every vertex of `geometry` with `inputs`: the CPU reference of the GPU pass.
pub fn deform_vertices(geometry: &Geometry, inputs: &FrameInputs) -> DeformedVertices {
    let (positions, normals) = geometry
        .vertices
        .iter()
        .map(|vertex| {
            let (position, normal) = deform_vertex(vertex, &geometry.morph_deltas, inputs);
            (position.to_array(), normal.to_array())
        })
        .unzip();
    DeformedVertices { positions, normals }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Quat;

    fn inputs(palette: Vec<Mat4>, morph_weights: Vec<f32>) -> FrameInputs {
        FrameInputs {
            time: 0.0,
            palette,
            morph_weights,
            camera: Camera {
                eye: Vec3::Z,
                target: Vec3::ZERO,
                up: Vec3::Y,
                fov_y_degrees: 60.0,
                width: 1,
                height: 1,
            },
            lights: Vec::new(),
        }
    }

    fn vertex(position: [f32; 3], normal: [f32; 3]) -> DeformVertex {
        DeformVertex {
            position,
            morph_base: 0,
            normal,
            morph_count: 0,
            uv: [0.0; 2],
            weight_base: 0,
            _padding: 0,
            joints: [0; 4],
            weights: [1.0, 0.0, 0.0, 0.0],
        }
    }

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).abs().max_element() < 1e-5
    }

    #[test]
    fn rigid_vertex_follows_its_node() {
        // Rotate 90° about z then translate by (10, 0, 0): (1,0,0) -> (0,1,0) -> (10,1,0).
        let matrix = Mat4::from_rotation_translation(
            Quat::from_rotation_z(std::f32::consts::FRAC_PI_2),
            Vec3::new(10.0, 0.0, 0.0),
        );
        let (p, n) = deform_vertex(
            &vertex([1.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
            &[],
            &inputs(vec![matrix], vec![]),
        );
        assert!(close(p, Vec3::new(10.0, 1.0, 0.0)));
        assert!(close(n, Vec3::Y));
    }

    #[test]
    fn two_joint_skinning_blends_transformed_points() {
        // Joint 0 translates by +x, joint 1 by +y; weights 0.25 / 0.75 on point (0,0,1).
        let mut v = vertex([0.0, 0.0, 1.0], [0.0, 0.0, 1.0]);
        v.joints = [0, 1, 0, 0];
        v.weights = [0.25, 0.75, 0.0, 0.0];
        let palette = vec![
            Mat4::from_translation(Vec3::X),
            Mat4::from_translation(Vec3::Y),
        ];
        let (p, n) = deform_vertex(&v, &[], &inputs(palette, vec![]));
        assert!(close(p, Vec3::new(0.25, 0.75, 1.0)));
        assert!(close(n, Vec3::Z));
    }

    #[test]
    fn morph_applies_before_skinning() {
        // Two targets: +x (weight 0.5) and +y (weight 2); then scale by 2.
        let mut v = vertex([0.0, 0.0, 0.0], [0.0, 0.0, 1.0]);
        v.morph_base = 0;
        v.morph_count = 2;
        v.weight_base = 1;
        let delta = |p: [f32; 3]| MorphDelta {
            position: p,
            _padding0: 0.0,
            normal: [0.0; 3],
            _padding1: 0.0,
        };
        let deltas = [delta([1.0, 0.0, 0.0]), delta([0.0, 1.0, 0.0])];
        let frame = inputs(
            vec![Mat4::from_scale(Vec3::splat(2.0))],
            vec![9.0, 0.5, 2.0],
        );
        let (p, _) = deform_vertex(&v, &deltas, &frame);
        // (0.5, 2, 0) * 2
        assert!(close(p, Vec3::new(1.0, 4.0, 0.0)));
    }

    #[test]
    fn normals_use_the_inverse_transpose_under_non_uniform_scale() {
        // A 45° slope normal (1,1,0)/√2 under scale (2,1,1) becomes ∝ (1/2, 1, 0).
        let n0 = Vec3::new(1.0, 1.0, 0.0).normalize();
        let (_, n) = deform_vertex(
            &vertex([0.0; 3], n0.to_array()),
            &[],
            &inputs(vec![Mat4::from_scale(Vec3::new(2.0, 1.0, 1.0))], vec![]),
        );
        assert!(close(n, Vec3::new(0.5, 1.0, 0.0).normalize()));
    }

    #[test]
    fn out_of_range_indices_and_singular_joints_do_not_panic() {
        let mut v = vertex([1.0, 2.0, 3.0], [0.0, 1.0, 0.0]);
        v.joints = [7, 0, 0, 0];
        v.morph_count = 3;
        let (p, n) = deform_vertex(&v, &[], &inputs(vec![Mat4::ZERO], vec![]));
        assert_eq!((p, n), (Vec3::ZERO, Vec3::ZERO));
        v.joints = [0, 0, 0, 0];
        let (p, n) = deform_vertex(&v, &[], &inputs(vec![Mat4::ZERO], vec![]));
        assert_eq!((p, n), (Vec3::ZERO, Vec3::ZERO));
    }
}
