//! The ray-triangle test the GPU tracer mirrors operation for operation.
//!
//! Woop's unit-triangle test, as used by Guntury & Narayanan: every triangle
//! stores the inverse of the affine map `M = [e1 e2 n | v0]` that takes the unit
//! triangle `(u, v, w)` to world space. Transforming a ray by `M^-1` turns the
//! test into "where does the ray cross the plane w = 0, and is that point inside
//! u >= 0, v >= 0, u + v <= 1".
//!
//! All arithmetic is f32 and written out component by component
//! (`dot3`, `cross3`, `plane3`) in a fixed evaluation order, so the WGSL port
//! can be written line by line and produce the same bits (as long as the shader
//! compiler does not contract `a * b + c` into a fused multiply-add).
//!
//! The WGSL port, line for line (`dot3` is written out as
//! `a.x*b.x + a.y*b.y + a.z*b.z`, never the `dot` builtin, whose summation
//! order is unspecified):
//!
//! ```text
//! // setup, per triangle
//! e1 = v1 - v0;  e2 = v2 - v0;  n = cross3(e1, e2);  det = dot3(n, n);
//! if !(det > 0 && det <= F32_MAX) { rows = 0 }  else {
//!   inv = 1.0 / det;
//!   r0 = cross3(e2, n) * inv;  r1 = cross3(n, e1) * inv;  r2 = n * inv;
//!   rows[i] = vec4(ri, -dot3(ri, v0));
//!   if any(!(abs(rows[i]) <= F32_MAX)) { rows = 0 }
//! }
//! // test, per ray
//! dz = r2.x*d.x + r2.y*d.y + r2.z*d.z;
//! if dz == 0 || (cull_back_face && dz > 0) { miss }
//! oz = r2.x*o.x + r2.y*o.y + r2.z*o.z + r2.w;
//! t = -oz / dz;
//! if !(t > t_min && t < t_max) { miss }
//! u = (r0.x*o.x + r0.y*o.y + r0.z*o.z + r0.w) + t * (r0.x*d.x + r0.y*d.y + r0.z*d.z);
//! v = (r1.x*o.x + r1.y*o.y + r1.z*o.z + r1.w) + t * (r1.x*d.x + r1.y*d.y + r1.z*d.z);
//! if !(u >= 0 && v >= 0 && u + v <= 1) { miss }
//! hit (t, u, v)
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

/// Evaluates the affine row `row.xyz·p + row.w`, summing left to right.
#[inline]
fn plane3(row: [f32; 4], p: Vec3) -> f32 {
    row[0] * p.x + row[1] * p.y + row[2] * p.z + row[3]
}

/// Linear part `row.xyz·d` of an affine row (used for directions).
#[inline]
fn linear3(row: [f32; 4], d: Vec3) -> f32 {
    row[0] * d.x + row[1] * d.y + row[2] * d.z
}

/// Per-triangle precomputed inverse affine transform (Woop's unit-triangle test).
///
/// `rows[i].xyz` is row `i` of `[e1 e2 n]^-1` and `rows[i].w = -rows[i].xyz·v0`,
/// so `rows * (p, 1)` gives the unit-triangle coordinates `(u, v, w)` of a world
/// point `p`. Degenerate (zero-area) or non-finite triangles get the all-zero
/// transform, which no ray can hit (its `dz` is always 0).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct TriangleTransform {
    /// The three rows of `M^-1`, each `[x, y, z, -row·v0]`.
    pub rows: [[f32; 4]; 3],
}

/// A ray-triangle intersection: ray parameter and barycentric coordinates.
///
/// The hit point is `o + t·d = v0 + u·e1 + v·e2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Ray parameter of the hit, in units of the ray direction's length.
    pub t: f32,
    /// Barycentric weight of `v1`.
    pub u: f32,
    /// Barycentric weight of `v2`.
    pub v: f32,
}

impl TriangleTransform {
    /// The transform no ray ever hits, used for degenerate or invalid triangles.
    pub const NEVER_HIT: TriangleTransform = TriangleTransform {
        rows: [[0.0; 4]; 3],
    };

    /// Precomputes the inverse transform of triangle `(v0, v1, v2)`.
    ///
    /// The inverse is formed from cross products: for `M = [e1 e2 n]`,
    /// `det M = n·n` and the rows of `M^-1` are `(e2×n)/det`, `(n×e1)/det` and
    /// `n/det`. Returns [`TriangleTransform::NEVER_HIT`] for zero-area or
    /// non-finite triangles (and when the inverse overflows).
    pub fn new(v0: Vec3, v1: Vec3, v2: Vec3) -> TriangleTransform {
        let e1 = v1 - v0;
        let e2 = v2 - v0;
        let n = cross3(e1, e2);
        let det = dot3(n, n);
        // Written as comparisons (WGSL has no isFinite): NaN fails both, and an
        // infinite det would make the rows 0 or NaN.
        if !(det > 0.0 && det <= f32::MAX) {
            return TriangleTransform::NEVER_HIT;
        }
        let inv_det = 1.0 / det;
        let row0 = cross3(e2, n) * inv_det;
        let row1 = cross3(n, e1) * inv_det;
        let row2 = n * inv_det;
        let transform = TriangleTransform {
            rows: [
                [row0.x, row0.y, row0.z, -dot3(row0, v0)],
                [row1.x, row1.y, row1.z, -dot3(row1, v0)],
                [row2.x, row2.y, row2.z, -dot3(row2, v0)],
            ],
        };
        if transform.rows.iter().flatten().all(|c| c.abs() <= f32::MAX) {
            transform
        } else {
            TriangleTransform::NEVER_HIT
        }
    }

    /// Whether some ray can hit this triangle (it is not [`TriangleTransform::NEVER_HIT`]).
    pub fn is_hittable(&self) -> bool {
        *self != TriangleTransform::NEVER_HIT
    }

    /// Intersects the ray `o + t·d` with the triangle, accepting `t_min < t < t_max`.
    ///
    /// Points on edges and vertices count as inside (`u >= 0, v >= 0, u + v <= 1`).
    pub fn intersect(&self, o: Vec3, d: Vec3, t_min: f32, t_max: f32) -> Option<Hit> {
        self.intersect_facing(o, d, t_min, t_max, false)
    }

    /// Whether a ray along `d` sees the triangle's back face (`dz > 0`, the sign the test
    /// culls on).
    pub fn seen_from_behind(&self, d: Vec3) -> bool {
        linear3(self.rows[2], d) > 0.0
    }

    /// Like [`TriangleTransform::intersect`], optionally rejecting back faces.
    ///
    /// `dz = n·d / |n|²` has the sign of `n·d`, so the ray sees the front face
    /// (`dot(n, d) < 0`, vertices counter-clockwise as seen by the ray) exactly
    /// when `dz < 0`. With `cull_back_face` a hit also needs `dz < 0`.
    pub fn intersect_facing(
        &self,
        o: Vec3,
        d: Vec3,
        t_min: f32,
        t_max: f32,
        cull_back_face: bool,
    ) -> Option<Hit> {
        let [r0, r1, r2] = self.rows;
        let dz = linear3(r2, d);
        // dz == 0: ray parallel to the plane, or the never-hit transform. A NaN
        // dz (NaN ray) passes here but makes t NaN, which the range test rejects.
        if dz == 0.0 || (cull_back_face && dz > 0.0) {
            return None;
        }
        let oz = plane3(r2, o);
        let t = -oz / dz;
        // Written negated so NaN t is rejected too.
        if !(t > t_min && t < t_max) {
            return None;
        }
        let u = plane3(r0, o) + t * linear3(r0, d);
        let v = plane3(r1, o) + t * linear3(r1, d);
        // Negated conjunction so NaN barycentrics (overflow) are rejected too.
        if !(u >= 0.0 && v >= 0.0 && u + v <= 1.0) {
            return None;
        }
        Some(Hit { t, u, v })
    }
}

/// Which triangles a ray may hit from behind.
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
    /// Whether the back face of a triangle with this double-sided flag is culled.
    pub fn culls_back_face(self, double_sided: bool) -> bool {
        match self {
            CullMode::None | CullMode::SingleSidedFrontFaces => false,
            CullMode::SingleSidedBackFaces => !double_sided,
        }
    }

    /// Whether the front face of a triangle with this double-sided flag is culled.
    pub fn culls_front_face(self, double_sided: bool) -> bool {
        self == CullMode::SingleSidedFrontFaces && !double_sided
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

    fn unit_triangle() -> TriangleTransform {
        TriangleTransform::new(Vec3::ZERO, Vec3::X, Vec3::Y)
    }

    #[test]
    fn transform_is_48_bytes_and_hit_is_16() {
        assert_eq!(std::mem::size_of::<TriangleTransform>(), 48);
        assert_eq!(std::mem::size_of::<RayHit>(), 16);
    }

    #[test]
    fn unit_triangle_transform_is_identity() {
        // e1 = x, e2 = y, n = z: M is the identity, so M^-1 is too.
        assert_eq!(
            unit_triangle().rows,
            [
                [1.0, 0.0, 0.0, 0.0],
                [0.0, 1.0, 0.0, 0.0],
                [0.0, 0.0, 1.0, 0.0]
            ]
        );
    }

    #[test]
    fn transform_maps_vertices_to_unit_triangle_corners() {
        let (v0, v1, v2) = (
            Vec3::new(1.0, 2.0, 3.0),
            Vec3::new(4.0, -1.0, 2.0),
            Vec3::new(0.5, 5.0, -2.0),
        );
        let m = TriangleTransform::new(v0, v1, v2);
        let map = |p: Vec3| m.rows.map(|r| plane3(r, p));
        let close = |a: [f32; 3], b: [f32; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-5);
        assert!(close(map(v0), [0.0, 0.0, 0.0]));
        assert!(close(map(v1), [1.0, 0.0, 0.0]));
        assert!(close(map(v2), [0.0, 1.0, 0.0]));
    }

    #[test]
    fn hand_computed_hit_on_unit_triangle() {
        // Ray straight down -z from (0.25, 0.5, 2): hits z = 0 at t = 2 with u = 0.25, v = 0.5.
        let hit = unit_triangle()
            .intersect(
                Vec3::new(0.25, 0.5, 2.0),
                Vec3::new(0.0, 0.0, -1.0),
                0.0,
                f32::INFINITY,
            )
            .expect("ray must hit");
        assert_eq!(
            hit,
            Hit {
                t: 2.0,
                u: 0.25,
                v: 0.5
            }
        );
    }

    #[test]
    fn hand_computed_hit_with_scaled_direction_and_scaled_triangle() {
        // Triangle (0,0,-4), (2,0,-4), (0,2,-4); ray from origin with d = (0.5, 0.5, -2):
        // point at t = 2 is (1, 1, -4), i.e. u = 0.5, v = 0.5 (on the hypotenuse).
        let m = TriangleTransform::new(
            Vec3::new(0.0, 0.0, -4.0),
            Vec3::new(2.0, 0.0, -4.0),
            Vec3::new(0.0, 2.0, -4.0),
        );
        let hit = m
            .intersect(Vec3::ZERO, Vec3::new(0.5, 0.5, -2.0), 0.0, f32::INFINITY)
            .expect("edge point counts as inside");
        assert_eq!(
            hit,
            Hit {
                t: 2.0,
                u: 0.5,
                v: 0.5
            }
        );
    }

    #[test]
    fn edges_and_vertices_are_inside_and_just_outside_is_not() {
        let m = unit_triangle();
        let down = Vec3::new(0.0, 0.0, -1.0);
        let inside = [
            (0.0, 0.0),
            (1.0, 0.0),
            (0.0, 1.0),
            (0.5, 0.0),
            (0.0, 0.5),
            (0.5, 0.5),
        ];
        for (x, y) in inside {
            assert!(
                m.intersect(Vec3::new(x, y, 1.0), down, 0.0, 10.0).is_some(),
                "({x}, {y}) is on the boundary and must hit"
            );
        }
        let outside = [
            (-1e-6, 0.5),
            (0.5, -1e-6),
            (0.5, 0.500_001),
            (1.000_001, 0.0),
        ];
        for (x, y) in outside {
            assert!(
                m.intersect(Vec3::new(x, y, 1.0), down, 0.0, 10.0).is_none(),
                "({x}, {y}) is outside and must miss"
            );
        }
    }

    #[test]
    fn t_range_is_exclusive() {
        let m = unit_triangle();
        let o = Vec3::new(0.2, 0.2, 1.0);
        let d = Vec3::new(0.0, 0.0, -1.0);
        assert!(m.intersect(o, d, 0.0, 1.0).is_none(), "t == t_max rejected");
        assert!(m.intersect(o, d, 1.0, 2.0).is_none(), "t == t_min rejected");
        assert!(m.intersect(o, d, 0.999, 1.001).is_some());
        assert!(
            m.intersect(o, -d, 0.0, 10.0).is_none(),
            "hit behind the origin"
        );
    }

    #[test]
    fn back_face_culling_uses_sign_of_dz() {
        let m = unit_triangle(); // n = +z
        let from_front = (Vec3::new(0.2, 0.2, 1.0), Vec3::new(0.0, 0.0, -1.0));
        let from_back = (Vec3::new(0.2, 0.2, -1.0), Vec3::new(0.0, 0.0, 1.0));
        assert!(m
            .intersect_facing(from_front.0, from_front.1, 0.0, 10.0, true)
            .is_some());
        assert!(m
            .intersect_facing(from_back.0, from_back.1, 0.0, 10.0, true)
            .is_none());
        assert!(m
            .intersect_facing(from_back.0, from_back.1, 0.0, 10.0, false)
            .is_some());
    }

    #[test]
    fn degenerate_and_invalid_triangles_are_never_hit() {
        let p = Vec3::new(1.0, 1.0, 0.0);
        let cases = [
            TriangleTransform::new(Vec3::ZERO, Vec3::ZERO, Vec3::ZERO),
            TriangleTransform::new(Vec3::ZERO, Vec3::X, Vec3::X * 2.0),
            TriangleTransform::new(Vec3::ZERO, p, p),
            TriangleTransform::new(Vec3::splat(f32::NAN), Vec3::X, Vec3::Y),
            TriangleTransform::new(Vec3::ZERO, Vec3::X * f32::INFINITY, Vec3::Y),
            TriangleTransform::new(Vec3::ZERO, Vec3::X * 1e30, Vec3::Y * 1e30),
        ];
        for m in cases {
            assert_eq!(m, TriangleTransform::NEVER_HIT);
            assert!(!m.is_hittable());
            for d in [Vec3::X, Vec3::Y, Vec3::Z, Vec3::new(1.0, 1.0, 1.0)] {
                assert!(m
                    .intersect(Vec3::new(0.1, 0.1, -1.0), d, -100.0, 100.0)
                    .is_none());
                assert!(m
                    .intersect(Vec3::new(0.1, 0.1, -1.0), -d, -100.0, 100.0)
                    .is_none());
            }
        }
    }

    #[test]
    fn parallel_ray_misses() {
        let m = unit_triangle();
        assert!(m
            .intersect(Vec3::new(-1.0, 0.2, 0.0), Vec3::X, 0.0, 10.0)
            .is_none());
    }

    #[test]
    fn hit_rule_prefers_smaller_t_then_smaller_id() {
        let mut best = RayHit::MISS;
        assert!(!best.is_hit());
        best.offer(
            7,
            Hit {
                t: 2.0,
                u: 0.1,
                v: 0.1,
            },
        );
        best.offer(
            9,
            Hit {
                t: 1.0,
                u: 0.2,
                v: 0.2,
            },
        );
        assert_eq!(best.triangle, 9);
        best.offer(
            12,
            Hit {
                t: 1.0,
                u: 0.3,
                v: 0.3,
            },
        );
        assert_eq!(best.triangle, 9, "equal t, larger id loses");
        best.offer(
            3,
            Hit {
                t: 1.0,
                u: 0.4,
                v: 0.4,
            },
        );
        assert_eq!(
            (best.triangle, best.u),
            (3, 0.4),
            "equal t, smaller id wins"
        );
        best.offer(
            1,
            Hit {
                t: 1.5,
                u: 0.0,
                v: 0.0,
            },
        );
        assert_eq!(best.triangle, 3);
        assert!(best.is_hit());
    }
}
