// Woop's unit-triangle ray test, operation for operation as `reference::intersect` (see its
// module docs): sums written out left to right, never the `dot` builtin, so CPU and GPU give
// the same bits.

#import "shared/exact_math.wgsl"

// Rows of the inverse affine map of a triangle (`reference::TriangleTransform`).
struct TriangleTransform {
    rows: array<vec4<f32>, 3>,
}

// One traced ray (`reference::RayHit`): miss = (+inf, 0xffffffff, 0, 0).
struct RayHit {
    t: f32,
    triangle: u32,
    u: f32,
    v: f32,
}

// +inf (WGSL has no infinite literal, and bitcast is not a constant expression in naga).
fn f32_infinity() -> f32 {
    return bitcast<f32>(0x7f800000u);
}
const NO_TRIANGLE: u32 = 0xffffffffu;

// Bits of `triangle_flags`.
const TRIANGLE_DOUBLE_SIDED: u32 = 1u;
const TRIANGLE_VALID: u32 = 2u;

fn ray_miss() -> RayHit {
    return RayHit(f32_infinity(), NO_TRIANGLE, 0.0, 0.0);
}

// (t, u, v) in xyz and 1.0 in w for a hit, w = 0.0 for a miss.
fn intersect_triangle(
    r0: vec4<f32>,
    r1: vec4<f32>,
    r2: vec4<f32>,
    o: vec3<f32>,
    d: vec3<f32>,
    t_min: f32,
    t_max: f32,
    cull_back_face: bool,
) -> vec4<f32> {
    let dz = dot3(r2.xyz, d);
    if dz == 0.0 || (cull_back_face && dz > 0.0) {
        return vec4<f32>(0.0);
    }
    let oz = plane3(r2, o);
    let t = -oz / dz;
    // Conjunctions fail for NaN, as the CPU's negated forms do.
    if !(t > t_min && t < t_max) {
        return vec4<f32>(0.0);
    }
    let u = plane3(r0, o) + mul(t, dot3(r0.xyz, d));
    let v = plane3(r1, o) + mul(t, dot3(r1.xyz, d));
    if !(u >= 0.0 && v >= 0.0 && u + v <= 1.0) {
        return vec4<f32>(0.0);
    }
    return vec4<f32>(t, u, v, 1.0);
}

// The shared hit rule: smaller t wins, equal t goes to the smaller triangle id.
fn offer_hit(best: ptr<function, RayHit>, triangle: u32, hit: vec4<f32>) {
    if hit.w != 0.0 && (hit.x < (*best).t || (hit.x == (*best).t && triangle < (*best).triangle)) {
        *best = RayHit(hit.x, triangle, hit.y, hit.z);
    }
}

const F32_MAX: f32 = 3.40282347e38;

fn never_hit() -> TriangleTransform {
    return TriangleTransform(array<vec4<f32>, 3>(vec4<f32>(0.0), vec4<f32>(0.0), vec4<f32>(0.0)));
}

fn finite_row(row: vec4<f32>) -> bool {
    return all(abs(row) <= vec4<f32>(F32_MAX));
}

// `TriangleTransform::new`: the inverse of [e1 e2 n | v0], rows (e2 x n)/det, (n x e1)/det
// and n/det with det = n.n, each with w = -row.v0; all zero (never hit) for zero-area,
// non-finite or overflowing triangles.
fn triangle_transform(v0: vec3<f32>, v1: vec3<f32>, v2: vec3<f32>) -> TriangleTransform {
    let e1 = v1 - v0;
    let e2 = v2 - v0;
    let n = cross3(e1, e2);
    let det = dot3(n, n);
    if !(det > 0.0 && det <= F32_MAX) {
        return never_hit();
    }
    let inv_det = 1.0 / det;
    let r0 = mul3(cross3(e2, n), inv_det);
    let r1 = mul3(cross3(n, e1), inv_det);
    let r2 = mul3(n, inv_det);
    let rows = array<vec4<f32>, 3>(
        vec4<f32>(r0, -dot3(r0, v0)),
        vec4<f32>(r1, -dot3(r1, v0)),
        vec4<f32>(r2, -dot3(r2, v0)),
    );
    if !(finite_row(rows[0]) && finite_row(rows[1]) && finite_row(rows[2])) {
        return never_hit();
    }
    return TriangleTransform(rows);
}

// Not the all-zero transform (`TriangleTransform::is_hittable`).
fn triangle_is_hittable(t: TriangleTransform) -> bool {
    let zero = vec4<f32>(0.0);
    return any(t.rows[0] != zero) || any(t.rows[1] != zero) || any(t.rows[2] != zero);
}
