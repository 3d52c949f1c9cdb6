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
