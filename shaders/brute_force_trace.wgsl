// Brute-force closest hit: every pixel ray of a pinhole camera against every triangle, the
// triangles loaded into workgroup memory in batches as the grid tracer loads them. The same
// intersection and hit rule as the grid tracer: its tests per second are the ceiling the
// benchmark compares the grid tracer with.

#import "shared/dispatch.wgsl"
#import "shared/intersect.wgsl"
#import "shared/projection.wgsl"

const BATCH: u32 = 64u;

struct BruteForceParams {
    near_clip: f32,
    // Always 0; see `shared/exact_math.wgsl`.
    contraction_guard: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> camera: GpuCamera;
@group(0) @binding(1) var<uniform> params: BruteForceParams;
@group(0) @binding(2) var<storage, read> triangle_count: array<u32>;
@group(0) @binding(3) var<storage, read> transforms: array<TriangleTransform>;
@group(0) @binding(4) var<storage, read> triangle_flags: array<u32>;
@group(0) @binding(5) var<storage, read_write> hits: array<RayHit>;

var<workgroup> batch_row0: array<vec4<f32>, BATCH>;
var<workgroup> batch_row1: array<vec4<f32>, BATCH>;
var<workgroup> batch_row2: array<vec4<f32>, BATCH>;
// TRIANGLE_VALID and TRIANGLE_DOUBLE_SIDED bits.
var<workgroup> batch_flags: array<u32, BATCH>;

@compute @workgroup_size(BATCH)
fn trace_all(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = params.contraction_guard;
    let pixel = linear_workgroup_id(wid, nwg) * BATCH + lid;
    let in_image = pixel < camera.width * camera.height;
    let x = pixel % camera.width;
    let y = pixel / camera.width;
    let dir = pixel_ray(camera, x, y);
    let t_min = params.near_clip / depth_per_unit_t(camera, dir);
    var best = ray_miss();
    let n = triangle_count[0];
    for (var batch_start = 0u; batch_start < n; batch_start += BATCH) {
        workgroupBarrier();
        let id = batch_start + lid;
        if id < n {
            let transform = transforms[id];
            batch_row0[lid] = transform.rows[0];
            batch_row1[lid] = transform.rows[1];
            batch_row2[lid] = transform.rows[2];
            batch_flags[lid] = triangle_flags[id];
        }
        workgroupBarrier();
        let count = min(BATCH, n - batch_start);
        for (var j = 0u; j < count; j++) {
            let flags = batch_flags[j];
            let hit = intersect_triangle(
                batch_row0[j],
                batch_row1[j],
                batch_row2[j],
                camera.eye,
                dir,
                t_min,
                f32_infinity(),
                (flags & TRIANGLE_DOUBLE_SIDED) == 0u,
            );
            // Invalid triangles have the never-hit transform; the flag is checked anyway.
            if (flags & TRIANGLE_VALID) != 0u {
                offer_hit(&best, batch_start + j, hit);
            }
        }
    }
    if in_image {
        hits[pixel] = best;
    }
}
