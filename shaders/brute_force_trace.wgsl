// Brute-force closest hit: every pixel ray of a pinhole camera against every triangle, in
// the grid tracer's two ways (`TraceVariant`): `trace_all` loads the triangles into workgroup
// memory in batches as the staged tracer does, `trace_all_direct` reads them straight from
// storage, one load of each triangle for four rays, as the direct tracer does. The same
// intersection and hit rule as the grid tracer, so both give the same hits: the faster one's
// tests per second are the ceiling the benchmark compares the grid tracer with. One dispatch
// tests one range of at most `GpuBruteForce::RANGE` triangles and keeps the best hit of the
// earlier ranges, so no invocation loops more than ~RANGE * 65 / 64 times (lavapipe ends
// loops after 65535).

#import "shared/dispatch.wgsl"
#import "shared/intersect.wgsl"
#import "shared/projection.wgsl"
#import "shared/triangle_corners.wgsl"

const BATCH: u32 = 64u;

struct BruteForceParams {
    near_clip: f32,
    // Always 0; see `shared/exact_math.wgsl`.
    contraction_guard: u32,
    // This dispatch's triangles: [first_triangle, end_triangle), clamped to the count.
    first_triangle: u32,
    end_triangle: u32,
}

@group(0) @binding(0) var<uniform> camera: GpuCamera;
@group(0) @binding(1) var<uniform> params: BruteForceParams;
@group(0) @binding(2) var<storage, read> triangle_count: array<u32>;
@group(0) @binding(3) var<storage, read> triangle_vertices: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read> triangle_vertices_high: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> triangle_flags: array<u32>;
@group(0) @binding(5) var<storage, read_write> hits: array<RayHitWords>;

var<workgroup> batch_p0: array<vec4<f32>, BATCH>;
var<workgroup> batch_p1: array<vec4<f32>, BATCH>;
var<workgroup> batch_p2: array<vec4<f32>, BATCH>;
// TRIANGLE_VALID and TRIANGLE_DOUBLE_SIDED bits.
var<workgroup> batch_flags: array<u32, BATCH>;

// One pixel ray of either kernel.
struct BruteForceRay {
    pixel: u32,
    in_image: bool,
    ray: WatertightRay,
    t_min: f32,
    best: RayHit,
}

fn start_ray(pixel: u32) -> BruteForceRay {
    var r = BruteForceRay(pixel, pixel < camera.width * camera.height, WatertightRay(), 0.0, ray_miss());
    let dir = pixel_ray(camera, pixel % camera.width, pixel / camera.width);
    r.ray = watertight_ray(camera.eye, dir);
    r.t_min = params.near_clip / depth_per_unit_t(camera, dir);
    if r.in_image && params.first_triangle > 0u {
        r.best = ray_hit_from_words(hits[pixel]);
    }
    return r;
}

fn test_ray(r: ptr<function, BruteForceRay>, id: u32, p0: vec3<f32>, p1: vec3<f32>, p2: vec3<f32>, flags: u32) {
    let hit = intersect_triangle((*r).ray, p0, p1, p2, (*r).t_min, f32_infinity(), (flags & TRIANGLE_DOUBLE_SIDED) == 0u);
    // Invalid triangles have all-zero corners and are never hit; the flag is checked anyway.
    if (flags & TRIANGLE_VALID) != 0u {
        var best = (*r).best;
        offer_hit(&best, id, hit);
        (*r).best = best;
    }
}

fn store_ray(r: BruteForceRay) {
    if r.in_image {
        hits[r.pixel] = ray_hit_words(r.best);
    }
}

@compute @workgroup_size(BATCH)
fn trace_all(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = params.contraction_guard;
    var r = start_ray(linear_workgroup_id(wid, nwg) * BATCH + lid);
    let n = min(triangle_count[0], params.end_triangle);
    for (var batch_start = params.first_triangle; batch_start < n; batch_start += BATCH) {
        workgroupBarrier();
        let id = batch_start + lid;
        if id < n {
            batch_p0[lid] = triangle_corner(id, 0u);
            batch_p1[lid] = triangle_corner(id, 1u);
            batch_p2[lid] = triangle_corner(id, 2u);
            batch_flags[lid] = triangle_flags[id];
        }
        workgroupBarrier();
        let count = min(BATCH, n - batch_start);
        for (var j = 0u; j < count; j++) {
            test_ray(&r, batch_start + j, batch_p0[j].xyz, batch_p1[j].xyz, batch_p2[j].xyz, batch_flags[j]);
        }
    }
    store_ray(r);
}

// Rays one invocation of `trace_all_direct` tests each triangle against (`trace_tiles_direct`'s
// PIXELS_PER_INVOCATION).
const RAYS_PER_INVOCATION: u32 = 4u;

// The direct variant: RAYS_PER_INVOCATION consecutive pixels per invocation, written out
// (arrays walked by loops traced slower, `camera_grid_trace.wgsl`).
@compute @workgroup_size(BATCH)
fn trace_all_direct(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = params.contraction_guard;
    let first = (linear_workgroup_id(wid, nwg) * BATCH + lid) * RAYS_PER_INVOCATION;
    var a = start_ray(first);
    var b = start_ray(first + 1u);
    var c = start_ray(first + 2u);
    var d = start_ray(first + 3u);
    let n = min(triangle_count[0], params.end_triangle);
    for (var id = params.first_triangle; id < n; id++) {
        let flags = triangle_flags[id];
        let p0 = triangle_corner(id, 0u).xyz;
        let p1 = triangle_corner(id, 1u).xyz;
        let p2 = triangle_corner(id, 2u).xyz;
        test_ray(&a, id, p0, p1, p2, flags);
        test_ray(&b, id, p0, p1, p2, flags);
        test_ray(&c, id, p0, p1, p2, flags);
        test_ray(&d, id, p0, p1, p2, flags);
    }
    store_ray(a);
    store_ray(b);
    store_ray(c);
    store_ray(d);
}
