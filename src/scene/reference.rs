//! A brute-force CPU ray cast over world-space triangles: the ground truth that GPU traversal
//! results can be compared with in tests.

use glam::Vec3;

/// The nearest intersection of a ray with a triangle list.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Id (index) of the triangle hit.
    pub triangle: u32,
    /// Ray parameter: the hit point is `origin + t · direction`.
    pub t: f32,
    /// Barycentric coordinates of the hit relative to corners 1 and 2.
    pub barycentric: [f32; 2],
}

/// The closest hit with `t > t_min` of the ray `origin + t · direction` against `triangles`
/// (Möller–Trumbore, both sides). Degenerate (zero-area or collapsed invalid) triangles and
/// non-finite ones are never hit.
pub fn closest_hit(
    triangles: &[[Vec3; 3]],
    origin: Vec3,
    direction: Vec3,
    t_min: f32,
) -> Option<Hit> {
    let mut best: Option<Hit> = None;
    for (id, [a, b, c]) in triangles.iter().enumerate() {
        let (edge1, edge2) = (*b - *a, *c - *a);
        let p = direction.cross(edge2);
        let determinant = edge1.dot(p);
        // A zero-area triangle has determinant 0 for every ray; relative threshold keeps
        // numerically flat ones out too.
        let scale = edge1.length() * edge2.length() * direction.length();
        if !determinant.is_finite() || determinant.abs() <= 1e-7 * scale {
            continue;
        }
        let inverse = determinant.recip();
        let s = origin - *a;
        let u = s.dot(p) * inverse;
        if !(0.0..=1.0).contains(&u) {
            continue;
        }
        let q = s.cross(edge1);
        let v = direction.dot(q) * inverse;
        if v < 0.0 || u + v > 1.0 {
            continue;
        }
        let t = edge2.dot(q) * inverse;
        if t > t_min && best.map_or(true, |hit| t < hit.t) {
            best = Some(Hit {
                triangle: id as u32,
                t,
                barycentric: [u, v],
            });
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_of_two_triangles_is_hit_and_degenerate_ones_never() {
        let square = |z: f32| {
            [
                Vec3::new(-1.0, -1.0, z),
                Vec3::new(1.0, -1.0, z),
                Vec3::new(0.0, 1.0, z),
            ]
        };
        let degenerate = [
            Vec3::new(-1.0, 0.0, 0.5),
            Vec3::new(1.0, 0.0, 0.5),
            Vec3::new(0.0, 0.0, 0.5),
        ];
        let triangles = [square(-2.0), degenerate, square(-1.0)];
        let hit = closest_hit(&triangles, Vec3::new(0.0, 0.0, 1.0), Vec3::NEG_Z, 0.0).unwrap();
        assert_eq!(hit.triangle, 1 + 1);
        assert!((hit.t - 2.0).abs() < 1e-6);
        // Along the degenerate triangle's own line: still never hit.
        let grazing = closest_hit(&[degenerate], Vec3::new(-2.0, 0.0, 0.5), Vec3::X, 0.0);
        assert_eq!(grazing, None);
    }
}
