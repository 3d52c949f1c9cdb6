//! Closest-hit and any-hit queries that test every triangle: slow, but obviously right.

use super::{CullMode, RayHit, TriangleSet, WatertightRay};
use glam::Vec3;

/// Closest hit of `o + t·d`, `t_min < t < t_max`, over every triangle, under the hit rule.
pub fn closest_hit(
    triangles: &TriangleSet,
    o: Vec3,
    d: Vec3,
    t_min: f32,
    t_max: f32,
    cull: CullMode,
) -> RayHit {
    let mut best = RayHit::MISS;
    let ray = WatertightRay::new(o, d);
    for id in 0..triangles.len() as u32 {
        if let Some(hit) = triangles.intersect_ray(id, &ray, t_min, t_max, cull) {
            best.offer(id, hit);
        }
    }
    best
}

/// Whether any triangle is hit with `t_min < t < t_max`, from either side (shadow rays).
pub fn any_hit(triangles: &TriangleSet, o: Vec3, d: Vec3, t_min: f32, t_max: f32) -> bool {
    let ray = WatertightRay::new(o, d);
    (0..triangles.len() as u32).any(|id| {
        triangles
            .intersect_ray(id, &ray, t_min, t_max, CullMode::None)
            .is_some()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picks_nearest_of_stacked_triangles() {
        let tri = |z: f32| {
            [
                Vec3::new(0.0, 0.0, z),
                Vec3::new(1.0, 0.0, z),
                Vec3::new(0.0, 1.0, z),
            ]
        };
        let set = TriangleSet::new(&[tri(-3.0), tri(-1.0), tri(-2.0)], &[false; 3]).unwrap();
        let o = Vec3::new(0.2, 0.2, 0.0);
        let d = Vec3::new(0.0, 0.0, -1.0);
        let hit = closest_hit(&set, o, d, 0.0, f32::INFINITY, CullMode::None);
        assert_eq!((hit.triangle, hit.t), (1, 1.0));
        // Limiting t_max below every hit leaves nothing.
        assert!(!closest_hit(&set, o, d, 0.0, 0.5, CullMode::None).is_hit());
        assert!(any_hit(&set, o, d, 0.0, 1.5));
        assert!(!any_hit(&set, o, d, 0.0, 1.0));
    }
}
