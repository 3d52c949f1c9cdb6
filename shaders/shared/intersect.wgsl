// The watertight ray-triangle test of Woop, Benthin & Wald (JCGT 2013), operation for
// operation as `reference::intersect` (see its module docs for the algorithm and why it is
// watertight): products guarded against contraction, sums written out left to right, so CPU
// and GPU give the same bits where division is correctly rounded.

#import "shared/exact_math.wgsl"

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

const F32_MAX: f32 = 3.40282347e38;

fn ray_miss() -> RayHit {
    return RayHit(f32_infinity(), NO_TRIANGLE, 0.0, 0.0);
}

// A RayHit as the traces write it and most passes read it: its four words as one vector, the
// same bytes. llvmpipe splits a struct's load or store into one per member, each a loop over
// the lanes; one vector access loads 1.2x and stores 1.7x faster (BENCHMARKS.md).
alias RayHitWords = vec4<u32>;

fn ray_hit_words(hit: RayHit) -> RayHitWords {
    return RayHitWords(bitcast<u32>(hit.t), hit.triangle, bitcast<u32>(hit.u), bitcast<u32>(hit.v));
}

fn ray_hit_from_words(words: RayHitWords) -> RayHit {
    return RayHit(bitcast<f32>(words.x), words.y, bitcast<f32>(words.z), bitcast<f32>(words.w));
}

// The per-ray part of the test (`reference::WatertightRay`).
struct WatertightRay {
    origin: vec3<f32>,
    // kx, ky, kz.
    axes: vec3<u32>,
    // sx, sy, sz.
    shear: vec3<f32>,
}

fn watertight_ray(o: vec3<f32>, d: vec3<f32>) -> WatertightRay {
    let a = abs(d);
    var kz = 2u;
    if a.x > a.y && a.x > a.z {
        kz = 0u;
    } else if a.y > a.z {
        kz = 1u;
    }
    var kx = (kz + 1u) % 3u;
    var ky = (kx + 1u) % 3u;
    if d[kz] < 0.0 {
        let swap = kx;
        kx = ky;
        ky = swap;
    }
    return WatertightRay(o, vec3<u32>(kx, ky, kz), vec3<f32>(d[kx] / d[kz], d[ky] / d[kz], 1.0 / d[kz]));
}

// Veltkamp's split of `a` into halves whose products are exact; the inner difference is
// guarded so no optimiser can fold `c - (c - a)` into `a`.
fn split_high(a: f32) -> f32 {
    let c = mul(4097.0, a);
    return c - exact(c - a);
}

// `a * b - p` exactly for the f32 product `p = a * b` (Dekker, no fused multiply-add).
fn product_error(a: f32, b: f32, p: f32) -> f32 {
    let ah = split_high(a);
    let al = a - ah;
    let bh = split_high(b);
    let bl = b - bh;
    return ((mul(ah, bh) - p) + mul(ah, bl) + mul(al, bh)) + mul(al, bl);
}

// `a * b - c * d`, or when that rounds to exactly 0, the difference of the products'
// rounding errors (the exact sign).
fn edge_function(a: f32, b: f32, c: f32, d: f32) -> f32 {
    let p = mul(a, b);
    let q = mul(c, d);
    let e = p - q;
    if e != 0.0 {
        return e;
    }
    return product_error(a, b, p) - product_error(c, d, q);
}

// The face `intersect_triangle_culled` ignores (`reference::CulledFace`).
const CULL_NEITHER: u32 = 0u;
const CULL_BACK: u32 = 1u;
const CULL_FRONT: u32 = 2u;

// (t, u, v) in xyz and 1.0 in w for a hit with t_min < t < t_max, w = 0.0 for a miss.
// Corners are world space; a triangle whose corners are all zero (how triangle setup writes
// invalid ones) is never hit.
fn intersect_triangle(
    ray: WatertightRay,
    p0: vec3<f32>,
    p1: vec3<f32>,
    p2: vec3<f32>,
    t_min: f32,
    t_max: f32,
    cull_back_face: bool,
) -> vec4<f32> {
    return intersect_triangle_culled(ray, p0, p1, p2, t_min, t_max, select(CULL_NEITHER, CULL_BACK, cull_back_face));
}

// `intersect_triangle` ignoring the `culled` face (CULL_*): the front face is the one whose
// corners the ray sees counter-clockwise (det > 0).
fn intersect_triangle_culled(
    ray: WatertightRay,
    p0: vec3<f32>,
    p1: vec3<f32>,
    p2: vec3<f32>,
    t_min: f32,
    t_max: f32,
    culled: u32,
) -> vec4<f32> {
    let kx = ray.axes.x;
    let ky = ray.axes.y;
    let kz = ray.axes.z;
    let s = ray.shear;
    let a = p0 - ray.origin;
    let b = p1 - ray.origin;
    let c = p2 - ray.origin;
    let ax = a[kx] - mul(s.x, a[kz]);
    let ay = a[ky] - mul(s.y, a[kz]);
    let bx = b[kx] - mul(s.x, b[kz]);
    let by = b[ky] - mul(s.y, b[kz]);
    let cx = c[kx] - mul(s.x, c[kz]);
    let cy = c[ky] - mul(s.y, c[kz]);
    let u = edge_function(cx, by, cy, bx);
    let v = edge_function(ax, cy, ay, cx);
    let w = edge_function(bx, ay, by, ax);
    if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
        return vec4<f32>(0.0);
    }
    let det = u + v + w;
    if det == 0.0 || (culled == CULL_BACK && det < 0.0) || (culled == CULL_FRONT && det > 0.0) {
        return vec4<f32>(0.0);
    }
    let az = mul(s.z, a[kz]);
    let bz = mul(s.z, b[kz]);
    let cz = mul(s.z, c[kz]);
    let tz = mul(u, az) + mul(v, bz) + mul(w, cz);
    let inv_det = 1.0 / det;
    let t = mul(tz, inv_det);
    // Conjunctions fail for NaN, as the CPU's negated forms do.
    if !(t > t_min && t < t_max) {
        return vec4<f32>(0.0);
    }
    return vec4<f32>(t, mul(v, inv_det), mul(w, inv_det), 1.0);
}

// The shared hit rule: smaller t wins, equal t goes to the smaller triangle id.
fn offer_hit(best: ptr<function, RayHit>, triangle: u32, hit: vec4<f32>) {
    if hit.w != 0.0 && (hit.x < (*best).t || (hit.x == (*best).t && triangle < (*best).triangle)) {
        *best = RayHit(hit.x, triangle, hit.y, hit.z);
    }
}

// `reference::triangle_is_valid`: finite, non-degenerate corners.
fn triangle_is_valid(p0: vec3<f32>, p1: vec3<f32>, p2: vec3<f32>) -> bool {
    let n = cross3(p1 - p0, p2 - p0);
    let det = dot3(n, n);
    return det > 0.0 && det <= F32_MAX;
}
