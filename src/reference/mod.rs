//! CPU reference tracer: the oracle every GPU tracing test is compared against.
//!
//! * [`intersect`]: the watertight ray-triangle test (Woop, Benthin & Wald) that
//!   the WGSL tracers mirror operation for operation, and the shared hit rule.
//! * [`bvh`]: a binned-SAH BVH for fast closest-hit and any-hit queries.
//! * [`brute_force`]: the same queries by testing every triangle.
//!
//! Triangles enter through [`TriangleSet`], which records which triangles can be
//! hit and which are single- or double-sided.

pub mod brute_force;
pub mod bvh;
pub mod intersect;
pub mod shadow;
pub mod shapes;

#[cfg(test)]
pub(crate) mod test_support;

pub use bvh::Bvh;
pub use intersect::{
    intersect_triangle, triangle_is_valid, CullMode, CulledFace, Hit, RayHit, WatertightRay,
};

use glam::Vec3;

/// Errors from preparing triangles for the reference tracer.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ReferenceError {
    /// The double-sided flag slice does not have one flag per triangle.
    #[error("{flags} double-sided flags given for {triangles} triangles")]
    FlagCountMismatch {
        /// Number of triangles.
        triangles: usize,
        /// Number of flags.
        flags: usize,
    },
    /// Triangle ids are u32 and `u32::MAX` marks a miss.
    #[error("{count} triangles given; at most u32::MAX - 1 are supported")]
    TooManyTriangles {
        /// Number of triangles.
        count: usize,
    },
}

/// Triangles prepared for tracing: vertices, validity, sidedness.
///
/// Triangle `i` keeps id `i`. Triangles with a non-finite coordinate (e.g. NaN
/// used to mark a deleted slot) or zero area are not
/// [valid](intersect::triangle_is_valid): they are never hit and are skipped by
/// every acceleration structure.
#[derive(Debug, Clone)]
pub struct TriangleSet {
    vertices: Vec<[Vec3; 3]>,
    valid: Vec<bool>,
    double_sided: Vec<bool>,
}

impl TriangleSet {
    /// Prepares `triangles`, with `double_sided[i]` telling whether triangle `i`
    /// may be hit from behind under [`CullMode::SingleSidedBackFaces`].
    pub fn new(triangles: &[[Vec3; 3]], double_sided: &[bool]) -> Result<Self, ReferenceError> {
        if triangles.len() != double_sided.len() {
            return Err(ReferenceError::FlagCountMismatch {
                triangles: triangles.len(),
                flags: double_sided.len(),
            });
        }
        if triangles.len() >= u32::MAX as usize {
            return Err(ReferenceError::TooManyTriangles {
                count: triangles.len(),
            });
        }
        Ok(TriangleSet {
            vertices: triangles.to_vec(),
            valid: triangles
                .iter()
                .map(|[a, b, c]| triangle_is_valid(*a, *b, *c))
                .collect(),
            double_sided: double_sided.to_vec(),
        })
    }

    /// Number of triangles (including never-hit ones).
    pub fn len(&self) -> usize {
        self.vertices.len()
    }

    /// Whether the set holds no triangles.
    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty()
    }

    /// Vertices of every triangle, by id.
    pub fn vertices(&self) -> &[[Vec3; 3]] {
        &self.vertices
    }

    /// The corners the tracers test, by id: the vertices, or all zeros (never hit) for
    /// a triangle that is not valid, as the GPU triangle setup writes them.
    pub fn tested_corners(&self) -> impl Iterator<Item = [Vec3; 3]> + '_ {
        self.vertices
            .iter()
            .zip(&self.valid)
            .map(|(v, &valid)| if valid { *v } else { [Vec3::ZERO; 3] })
    }

    /// Double-sided flag of every triangle, by id.
    pub fn double_sided(&self) -> &[bool] {
        &self.double_sided
    }

    /// Whether triangle `id` exists and can be hit (finite and non-degenerate).
    pub fn is_hittable(&self, id: u32) -> bool {
        self.valid.get(id as usize).copied().unwrap_or(false)
    }

    /// Intersects triangle `id` with `o + t·d` under `cull`; `None` also for an id
    /// outside the set or a triangle that is not valid.
    pub fn intersect(
        &self,
        id: u32,
        o: Vec3,
        d: Vec3,
        t_min: f32,
        t_max: f32,
        cull: CullMode,
    ) -> Option<Hit> {
        self.intersect_ray(id, &WatertightRay::new(o, d), t_min, t_max, cull)
    }

    /// [`TriangleSet::intersect`] for a ray prepared once, the test every tracer calls.
    pub fn intersect_ray(
        &self,
        id: u32,
        ray: &WatertightRay,
        t_min: f32,
        t_max: f32,
        cull: CullMode,
    ) -> Option<Hit> {
        let i = id as usize;
        if !self.is_hittable(id) {
            return None;
        }
        intersect_triangle(
            ray,
            self.vertices[i],
            t_min,
            t_max,
            cull.culled_face(self.double_sided[i]),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mismatched_flags_are_an_error() {
        let tri = [[Vec3::ZERO, Vec3::X, Vec3::Y]];
        assert_eq!(
            TriangleSet::new(&tri, &[]).unwrap_err(),
            ReferenceError::FlagCountMismatch {
                triangles: 1,
                flags: 0
            }
        );
        assert!(TriangleSet::new(&tri, &[true]).is_ok());
    }

    #[test]
    fn invalid_triangles_are_not_hittable() {
        let set = TriangleSet::new(
            &[
                [Vec3::ZERO, Vec3::X, Vec3::Y],
                [Vec3::splat(f32::NAN); 3],
                [Vec3::ZERO, Vec3::X, Vec3::X],
            ],
            &[false; 3],
        )
        .unwrap();
        assert_eq!(
            (set.is_hittable(0), set.is_hittable(1), set.is_hittable(2)),
            (true, false, false)
        );
        assert!(!set.is_hittable(3), "ids past the end do not exist");
        let (o, d) = (Vec3::new(0.2, 0.2, 1.0), -Vec3::Z);
        assert!(set.intersect(0, o, d, 0.0, 2.0, CullMode::None).is_some());
        assert!(set.intersect(3, o, d, 0.0, 2.0, CullMode::None).is_none());
    }
}
