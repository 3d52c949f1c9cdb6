//! The ray-triangle test every tracer uses, CPU and GPU alike, operation for operation.
//!
//! The watertight test of Woop, Benthin & Wald (*Watertight Ray/Triangle Intersection*,
//! JCGT 2013). Per ray: the axis `kz` where the direction is largest, the other two `kx`,
//! `ky` (swapped when `d[kz] < 0`, which keeps the winding), and a shear that maps the ray to
//! the +z axis. Per triangle: the corners relative to the origin, sheared, projected to the
//! xy plane, and three 2D edge functions `U, V, W` (the signed areas that the origin makes
//! with each edge). The origin lies inside exactly when they share a sign; the hit distance
//! is their weighted depth over their sum.
//!
//! Why watertight: a vertex is transformed the same way in every triangle that shares it, and
//! an edge function of a shared edge is computed from the same two projected vertices with
//! the operands swapped, so neighbours get exactly negated values: a ray can leave one
//! triangle through an edge only into its neighbour, and a ray exactly on the edge (both
//! values zero) hits both. When a float edge function is exactly 0 its sign is decided from
//! the rounding errors of its two products (Dekker's two-product, no fused multiply-add
//! needed), which gives the exact sign as the paper's double-precision fallback does.
//!
//! All arithmetic is f32 in a fixed evaluation order, so `shaders/shared/intersect.wgsl`
//! (written line by line after this file, with products guarded against contraction)
//! produces the same bits on adapters with correctly rounded division (lavapipe).
//!
//! ```text
//! // per ray
//! kz = argmax |d| (x over y over z on ties: x if |dx| > |dy| and |dx| > |dz|, else y if |dy| > |dz|, else z)
//! kx = (kz + 1) % 3;  ky = (kx + 1) % 3;  if d[kz] < 0 { swap(kx, ky) }
//! sx = d[kx] / d[kz];  sy = d[ky] / d[kz];  sz = 1 / d[kz]
//! // per triangle (p0, p1, p2)
//! a = p0 - o;  b = p1 - o;  c = p2 - o
//! ax = a[kx] - sx * a[kz];  ay = a[ky] - sy * a[kz]   (same for b, c)
//! u = cx * by - cy * bx;  v = ax * cy - ay * cx;  w = bx * ay - by * ax
//! (an edge function that is exactly 0: recomputed as err(first product) - err(second))
//! if (u < 0 || v < 0 || w < 0) && (u > 0 || v > 0 || w > 0) { miss }
//! det = (u + v) + w;  if det == 0 || (culled back && det < 0) || (culled front && det > 0) { miss }
//! tz = (u * (sz * a[kz]) + v * (sz * b[kz])) + w * (sz * c[kz])
//! inv = 1 / det;  t = tz * inv;  if !(t > t_min && t < t_max) { miss }
//! hit (t, v * inv, w * inv)
//! ```

use bytemuck::{Pod, Zeroable};
use glam::Vec3;

/// `a·b` evaluated as `(a.x*b.x + a.y*b.y) + a.z*b.z`, the order the WGSL port writes out.
#[inline]
pub(crate) fn dot3(a: Vec3, b: Vec3) -> f32 {
    a.x * b.x + a.y * b.y + a.z * b.z
}

/// `a×b` with each component written out, so the WGSL port need not trust `cross()`.
#[inline]
pub(crate) fn cross3(a: Vec3, b: Vec3) -> Vec3 {
    Vec3::new(
        a.y * b.z - a.z * b.y,
        a.z * b.x - a.x * b.z,
        a.x * b.y - a.y * b.x,
    )
}

/// Whether the triangle can be hit: finite corners and a cross product whose squared length
/// is a positive finite f32 (`triangle_is_valid` in WGSL). Others are never hit and are left
/// out of every acceleration structure.
pub fn triangle_is_valid(p0: Vec3, p1: Vec3, p2: Vec3) -> bool {
    let n = cross3(p1 - p0, p2 - p0);
    let det = dot3(n, n);
    // Written as comparisons (WGSL has no isFinite): NaN fails both.
    det > 0.0 && det <= f32::MAX
}

/// A ray-triangle intersection: ray parameter and barycentric coordinates.
///
/// The hit point is `o + t·d = (1 - u - v)·p0 + u·p1 + v·p2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter of the hit, in units of the ray direction's length.
    pub t: f32,
    /// Barycentric weight of `p1`.
    pub u: f32,
    /// Barycentric weight of `p2`.
    pub v: f32,
}

/// A ray prepared for the watertight test (the per-ray part, computed once).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WatertightRay {
    /// The ray origin.
    pub origin: Vec3,
    /// `kx, ky, kz`: the permuted axes, `kz` the dominant one of the direction.
    pub axes: [usize; 3],
    /// `sx, sy, sz`: the shear that maps the direction to +z.
    pub shear: Vec3,
}

impl WatertightRay {
    /// Prepares the ray `o + t·d`. A zero or NaN direction gives a ray that hits nothing.
    pub fn new(o: Vec3, d: Vec3) -> WatertightRay {
        let a = d.abs();
        let kz = if a.x > a.y && a.x > a.z {
            0
        } else if a.y > a.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if d[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        WatertightRay {
            origin: o,
            axes: [kx, ky, kz],
            shear: Vec3::new(d[kx] / d[kz], d[ky] / d[kz], 1.0 / d[kz]),
        }
    }
}

/// The high and low halves of `a` (Veltkamp's split: `a = hi + lo`, each with at most 12
/// significant bits, so products of halves are exact in f32).
#[inline]
fn split(a: f32) -> (f32, f32) {
    let c = 4097.0 * a;
    let hi = c - (c - a);
    (hi, a - hi)
}

/// The rounding error of the f32 product `p = a * b`: `a * b - p` exactly (Dekker), barring
/// overflow and underflow.
#[inline]
fn product_error(a: f32, b: f32, p: f32) -> f32 {
    let (ah, al) = split(a);
    let (bh, bl) = split(b);
    ((ah * bh - p) + ah * bl + al * bh) + al * bl
}

/// `a * b - c * d` with the products rounded; when that is exactly 0 (the products are equal
/// as floats), the difference of their rounding errors, which has the sign of the exact value.
#[inline]
fn edge_function(a: f32, b: f32, c: f32, d: f32) -> f32 {
    let p = a * b;
    let q = c * d;
    let e = p - q;
    if e != 0.0 {
        return e;
    }
    product_error(a, b, p) - product_error(c, d, q)
}

/// Intersects `ray` with the triangle `(p0, p1, p2)`, accepting `t_min < t < t_max`.
///
/// Points on edges and vertices count as inside. The front face is the one whose corners
/// the ray sees counter-clockwise (`dot(cross(p1 - p0, p2 - p0), d) < 0`, `det > 0`); the
/// `culled` face is never hit. Degenerate triangles (all edge functions zero) are never hit.
pub fn intersect_triangle(
    ray: &WatertightRay,
    [p0, p1, p2]: [Vec3; 3],
    t_min: f32,
    t_max: f32,
    culled: CulledFace,
) -> Option<Hit> {
    let [kx, ky, kz] = ray.axes;
    let s = ray.shear;
    let a = p0 - ray.origin;
    let b = p1 - ray.origin;
    let c = p2 - ray.origin;
    let ax = a[kx] - s.x * a[kz];
    let ay = a[ky] - s.y * a[kz];
    let bx = b[kx] - s.x * b[kz];
    let by = b[ky] - s.y * b[kz];
    let cx = c[kx] - s.x * c[kz];
    let cy = c[ky] - s.y * c[kz];
    let u = edge_function(cx, by, cy, bx);
    let v = edge_function(ax, cy, ay, cx);
    let w = edge_function(bx, ay, by, ax);
    if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
        return None;
    }
    let det = u + v + w;
    // det == 0: the ray is parallel to the plane or the triangle is degenerate. A NaN det
    // passes here but makes t NaN, which the range test rejects.
    let culled = match culled {
        CulledFace::Neither => false,
        CulledFace::Back => det < 0.0,
        CulledFace::Front => det > 0.0,
    };
    if det == 0.0 || culled {
        return None;
    }
    let az = s.z * a[kz];
    let bz = s.z * b[kz];
    let cz = s.z * c[kz];
    let tz = u * az + v * bz + w * cz;
    let inv_det = 1.0 / det;
    let t = tz * inv_det;
    // Written negated so NaN t is rejected too.
    if !(t > t_min && t < t_max) {
        return None;
    }
    Some(Hit {
        t,
        u: v * inv_det,
        v: w * inv_det,
    })
}
/// The side of one triangle a test ignores (`CULL_*` in `shared/intersect.wgsl`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CulledFace {
    /// Both sides are hit.
    Neither,
    /// Only the front face (corners counter-clockwise as the ray sees them) is hit.
    Back,
    /// Only the back face is hit.
    Front,
}

/// Which triangles a ray may hit from which side.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CullMode {
    /// Every triangle is hit from both sides.
    None,
    /// Single-sided triangles are hit only from the front (`dot(n, d) < 0`);
    /// double-sided triangles from both sides.
    SingleSidedBackFaces,
    /// Single-sided triangles are hit only from behind (`dot(n, d) > 0`), double-sided ones
    /// from both sides: a shadow ray travelling towards the light meets only the sides
    /// that face the light (the light grids cull the others as back faces).
    SingleSidedFrontFaces,
}

impl CullMode {
    /// The face of a triangle with this double-sided flag that the test ignores.
    pub fn culled_face(self, double_sided: bool) -> CulledFace {
        match self {
            _ if double_sided => CulledFace::Neither,
            CullMode::None => CulledFace::Neither,
            CullMode::SingleSidedBackFaces => CulledFace::Back,
            CullMode::SingleSidedFrontFaces => CulledFace::Front,
        }
    }
}

/// The traced result of one ray, laid out for a GPU buffer (16 bytes).
///
/// Hit rule, shared by every CPU and GPU tracer: the smallest `t` wins; for
/// exactly equal `t` the smaller triangle id wins. So the result does not
/// depend on the order triangles are tested in.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct RayHit {
    /// Ray parameter of the hit; `f32::INFINITY` for a miss.
    pub t: f32,
    /// Index of the hit triangle; `u32::MAX` for a miss.
    pub triangle: u32,
    /// Barycentric weight of `v1` (0 for a miss).
    pub u: f32,
    /// Barycentric weight of `v2` (0 for a miss).
    pub v: f32,
}

impl RayHit {
    /// The result of a ray that hits nothing.
    pub const MISS: RayHit = RayHit {
        t: f32::INFINITY,
        triangle: u32::MAX,
        u: 0.0,
        v: 0.0,
    };

    /// Whether this is a hit rather than [`RayHit::MISS`].
    pub fn is_hit(&self) -> bool {
        self.triangle != u32::MAX
    }

    /// Keeps `hit` on `triangle` if it beats the current result under the hit rule.
    pub fn offer(&mut self, triangle: u32, hit: Hit) {
        if hit.t < self.t || (hit.t == self.t && triangle < self.triangle) {
            *self = RayHit {
                t: hit.t,
                triangle,
                u: hit.u,
                v: hit.v,
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const UNIT: [Vec3; 3] = [Vec3::ZERO, Vec3::X, Vec3::Y];

    fn hit(o: Vec3, d: Vec3, tri: [Vec3; 3], t_min: f32, t_max: f32) -> Option<Hit> {
        intersect_triangle(
            &WatertightRay::new(o, d),
            tri,
            t_min,
            t_max,
            CulledFace::Neither,
        )
    }

    #[test]
    fn hit_is_16_bytes() {
        assert_eq!(std::mem::size_of::<RayHit>(), 16);
    }

    #[test]
    fn dominant_axis_and_winding_swap() {
        let ray = WatertightRay::new(Vec3::ZERO, Vec3::new(0.5, -3.0, 1.0));
        assert_eq!(ray.axes, [0, 2, 1], "kz = y, swapped because d.y < 0");
        assert_eq!(ray.shear, Vec3::new(0.5 / -3.0, 1.0 / -3.0, 1.0 / -3.0));
        let ties = WatertightRay::new(Vec3::ZERO, Vec3::new(1.0, 1.0, 1.0));
        assert_eq!(ties.axes, [0, 1, 2], "ties go to z");
    }

    #[test]
    fn hand_computed_hit_on_unit_triangle() {
        // Straight down -z from (0.25, 0.5, 2): z = 0 at t = 2 with u = 0.25, v = 0.5.
        let h = hit(
            Vec3::new(0.25, 0.5, 2.0),
            -Vec3::Z,
            UNIT,
            0.0,
            f32::INFINITY,
        );
        assert_eq!(
            h,
            Some(Hit {
                t: 2.0,
                u: 0.25,
                v: 0.5
            })
        );
    }

    #[test]
    fn hand_computed_hit_with_scaled_direction_and_scaled_triangle() {
        // (0,0,-4), (2,0,-4), (0,2,-4) from the origin with d = (0.5, 0.5, -2): the point at
        // t = 2 is (1, 1, -4), u = v = 0.5 (on the hypotenuse).
        let tri = [
            Vec3::new(0.0, 0.0, -4.0),
            Vec3::new(2.0, 0.0, -4.0),
            Vec3::new(0.0, 2.0, -4.0),
        ];
        let h = hit(
            Vec3::ZERO,
            Vec3::new(0.5, 0.5, -2.0),
            tri,
            0.0,
            f32::INFINITY,
        );
        assert_eq!(
            h,
            Some(Hit {
                t: 2.0,
                u: 0.5,
                v: 0.5
            })
        );
    }

    #[test]
    fn edges_and_vertices_are_inside_and_just_outside_is_not() {
        for (x, y) in [
            (0.0, 0.0),
            (1.0, 0.0),
            (0.0, 1.0),
            (0.5, 0.0),
            (0.0, 0.5),
            (0.5, 0.5),
        ] {
            assert!(
                hit(Vec3::new(x, y, 1.0), -Vec3::Z, UNIT, 0.0, 10.0).is_some(),
                "({x}, {y}) is on the boundary and must hit"
            );
        }
        for (x, y) in [
            (-1e-6, 0.5),
            (0.5, -1e-6),
            (0.5, 0.500_001),
            (1.000_001, 0.0),
        ] {
            assert!(
                hit(Vec3::new(x, y, 1.0), -Vec3::Z, UNIT, 0.0, 10.0).is_none(),
                "({x}, {y}) is outside and must miss"
            );
        }
    }

    #[test]
    fn t_range_is_exclusive() {
        let o = Vec3::new(0.2, 0.2, 1.0);
        let d = -Vec3::Z;
        assert!(hit(o, d, UNIT, 0.0, 1.0).is_none(), "t == t_max rejected");
        assert!(hit(o, d, UNIT, 1.0, 2.0).is_none(), "t == t_min rejected");
        assert!(hit(o, d, UNIT, 0.999, 1.001).is_some());
        assert!(
            hit(o, -d, UNIT, 0.0, 10.0).is_none(),
            "hit behind the origin"
        );
    }

    #[test]
    fn culling_keeps_the_other_face_counter_clockwise_is_front() {
        // n = +z: seen from +z the corners run counter-clockwise.
        for d in [
            -Vec3::Z,
            Vec3::new(0.3, -0.2, -1.0),
            Vec3::new(-4.0, 1.0, -1.0),
        ] {
            let o = Vec3::new(0.2, 0.2, 0.0) - d;
            let front = WatertightRay::new(o, d);
            let back = WatertightRay::new(Vec3::new(0.2, 0.2, 0.0) + d, -d);
            for (ray, hit_culling_back, hit_culling_front) in
                [(front, true, false), (back, false, true)]
            {
                let hits = |culled| intersect_triangle(&ray, UNIT, 0.0, 10.0, culled).is_some();
                assert!(hits(CulledFace::Neither));
                assert_eq!(hits(CulledFace::Back), hit_culling_back);
                assert_eq!(hits(CulledFace::Front), hit_culling_front);
            }
        }
    }

    #[test]
    fn degenerate_and_invalid_triangles_are_not_valid_and_never_hit() {
        let p = Vec3::new(1.0, 1.0, 0.0);
        let cases = [
            [Vec3::ZERO; 3],
            [Vec3::ZERO, Vec3::X, Vec3::X * 2.0],
            [Vec3::ZERO, p, p],
            [Vec3::splat(f32::NAN), Vec3::X, Vec3::Y],
            [Vec3::ZERO, Vec3::X * f32::INFINITY, Vec3::Y],
            [Vec3::ZERO, Vec3::X * 1e30, Vec3::Y * 1e30],
        ];
        for tri in cases {
            assert!(!triangle_is_valid(tri[0], tri[1], tri[2]), "{tri:?}");
        }
        // Zero corners (what invalid triangles are replaced by) and collinear corners are
        // never hit, from any direction.
        for tri in &cases[..3] {
            for d in [Vec3::X, Vec3::Y, Vec3::Z, Vec3::new(1.0, 1.0, 1.0)] {
                for o in [Vec3::new(0.1, 0.1, -1.0), Vec3::new(-1.0, -1.0, 0.0)] {
                    assert!(hit(o, d, *tri, -100.0, 100.0).is_none(), "{tri:?} {o} {d}");
                    assert!(hit(o, -d, *tri, -100.0, 100.0).is_none(), "{tri:?} {o} {d}");
                }
            }
        }
        assert!(triangle_is_valid(UNIT[0], UNIT[1], UNIT[2]));
    }

    #[test]
    fn nan_and_zero_directions_hit_nothing() {
        let o = Vec3::new(0.2, 0.2, 1.0);
        for d in [
            Vec3::ZERO,
            Vec3::splat(f32::NAN),
            Vec3::new(0.0, f32::NAN, -1.0),
        ] {
            assert!(hit(o, d, UNIT, -10.0, 10.0).is_none(), "{d}");
        }
    }

    #[test]
    fn parallel_ray_misses() {
        assert!(hit(Vec3::new(-1.0, 0.2, 0.0), Vec3::X, UNIT, 0.0, 10.0).is_none());
    }

    #[test]
    fn product_error_is_exact() {
        // 1 + 2^-12 squared needs 25 bits: the f32 product drops 2^-24.
        let a = 1.0 + f32::powi(2.0, -12);
        let p = a * a;
        assert_eq!(p, 1.0 + f32::powi(2.0, -11));
        assert_eq!(product_error(a, a, p), f32::powi(2.0, -24));
        assert_eq!(product_error(3.0, 7.0, 21.0), 0.0);
    }

    #[test]
    fn zero_edge_function_takes_the_exact_sign() {
        // a*b and c*d round to the same f32 but differ exactly.
        let a = 1.0 + f32::powi(2.0, -12);
        let c = 1.0 + f32::powi(2.0, -11);
        assert_eq!(a * a, c * 1.0);
        let e = edge_function(a, a, c, 1.0);
        assert!(e > 0.0, "a² - c = 2^-24 exactly, got {e}");
        assert!(edge_function(c, 1.0, a, a) < 0.0);
        assert_eq!(
            edge_function(2.0, 3.0, 3.0, 2.0),
            0.0,
            "exactly zero stays zero"
        );
    }

    #[test]
    fn shared_edge_is_hit_by_exactly_one_side_or_both() {
        // Two triangles sharing the diagonal of the unit square: rays just either side of it
        // and exactly on it, from oblique directions.
        let q0 = [Vec3::ZERO, Vec3::X, Vec3::new(1.0, 1.0, 0.0)];
        let q1 = [Vec3::ZERO, Vec3::new(1.0, 1.0, 0.0), Vec3::Y];
        for i in 0..200 {
            let s = i as f32 / 199.0;
            let target = Vec3::new(s, s, 0.0);
            for d in [
                Vec3::new(0.1, 0.2, -1.0),
                Vec3::new(-0.7, 0.3, -0.2),
                Vec3::new(0.0, 0.0, -1.0),
            ] {
                let o = target - d * 3.7;
                let a = hit(o, d, q0, 0.0, f32::INFINITY);
                let b = hit(o, d, q1, 0.0, f32::INFINITY);
                assert!(
                    a.is_some() || b.is_some(),
                    "ray at {target} with {d} slips through"
                );
            }
        }
    }

    #[test]
    fn hit_rule_prefers_smaller_t_then_smaller_id() {
        let h = |t: f32, u: f32| Hit { t, u, v: u };
        let mut best = RayHit::MISS;
        assert!(!best.is_hit());
        best.offer(7, h(2.0, 0.1));
        best.offer(9, h(1.0, 0.2));
        assert_eq!(best.triangle, 9);
        best.offer(12, h(1.0, 0.3));
        assert_eq!(best.triangle, 9, "equal t, larger id loses");
        best.offer(3, h(1.0, 0.4));
        assert_eq!(
            (best.triangle, best.u),
            (3, 0.4),
            "equal t, smaller id wins"
        );
        best.offer(1, h(1.5, 0.0));
        assert_eq!(best.triangle, 3);
        assert!(best.is_hit());
    }
}
