// Camera grid trace, resolve (CPU model: `CameraGrid::trace`, best over a tile's runs): per
// pixel of the tile groups traced as work items, the best candidate of its work items by the
// hit rule (smaller t, then smaller triangle id) and the sum of their tests. Order-independent
// atomics in three passes, one invocation per candidate and no loops: `resolve_depth` takes
// the smallest t (hit t is positive, and positive floats order like their bits; a miss is
// +inf) and adds the tests, `resolve_triangle` the smallest id among the candidates at that t,
// `resolve_barycentrics` copies the winner's u and v (equal candidates are the same ray and
// triangle, so the same bits). `trace_tiles` started these pixels as misses.

#import "shared/dispatch.wgsl"
#import "shared/intersect.wgsl"
#import "shared/projection.wgsl"
#import "shared/camera_grid.wgsl"

// As in `camera_grid_trace.wgsl`: one invocation per pixel of a tile group.
override GROUP_PIXELS: u32 = 64u;

@group(0) @binding(0) var<uniform> camera: GpuCamera;
@group(0) @binding(1) var<uniform> config: GridConfig;
@group(0) @binding(2) var<storage, read> work_item_len: array<u32>;
@group(0) @binding(3) var<storage, read> work_item_group: array<u32>;
@group(0) @binding(4) var<storage, read> candidates: array<RayHitWords>;
@group(0) @binding(5) var<storage, read> candidate_tested: array<u32>;
// `RayHit` words per pixel: t bits, triangle, u bits, v bits.
@group(0) @binding(6) var<storage, read_write> hits: array<atomic<u32>>;
@group(0) @binding(7) var<storage, read_write> triangles_tested: array<atomic<u32>>;

const HIT_T: u32 = 0u;
const HIT_TRIANGLE: u32 = 1u;
const HIT_U: u32 = 2u;
const HIT_V: u32 = 3u;

// The pixel of candidate `lid` of work item `item`, or NO_PIXEL.
fn candidate_pixel(item: u32, lid: u32) -> u32 {
    if item >= work_item_len[0] {
        return NO_PIXEL;
    }
    return group_pixel(config, work_item_group[item], lid, camera.width, camera.height);
}

@compute @workgroup_size(GROUP_PIXELS)
fn resolve_depth(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let item = linear_workgroup_id(wid, nwg);
    let pixel = candidate_pixel(item, lid);
    if pixel == NO_PIXEL {
        return;
    }
    let candidate = ray_hit_from_words(candidates[item * GROUP_PIXELS + lid]);
    if candidate.triangle != NO_TRIANGLE {
        atomicMin(&hits[4u * pixel + HIT_T], bitcast<u32>(candidate.t));
    }
    atomicAdd(&triangles_tested[pixel], candidate_tested[item * GROUP_PIXELS + lid]);
}

@compute @workgroup_size(GROUP_PIXELS)
fn resolve_triangle(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let item = linear_workgroup_id(wid, nwg);
    let pixel = candidate_pixel(item, lid);
    if pixel == NO_PIXEL {
        return;
    }
    let candidate = ray_hit_from_words(candidates[item * GROUP_PIXELS + lid]);
    if candidate.triangle != NO_TRIANGLE
        && bitcast<u32>(candidate.t) == atomicLoad(&hits[4u * pixel + HIT_T]) {
        atomicMin(&hits[4u * pixel + HIT_TRIANGLE], candidate.triangle);
    }
}

@compute @workgroup_size(GROUP_PIXELS)
fn resolve_barycentrics(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let item = linear_workgroup_id(wid, nwg);
    let pixel = candidate_pixel(item, lid);
    if pixel == NO_PIXEL {
        return;
    }
    let candidate = ray_hit_from_words(candidates[item * GROUP_PIXELS + lid]);
    if candidate.triangle != NO_TRIANGLE
        && bitcast<u32>(candidate.t) == atomicLoad(&hits[4u * pixel + HIT_T])
        && candidate.triangle == atomicLoad(&hits[4u * pixel + HIT_TRIANGLE]) {
        atomicStore(&hits[4u * pixel + HIT_U], bitcast<u32>(candidate.u));
        atomicStore(&hits[4u * pixel + HIT_V], bitcast<u32>(candidate.v));
    }
}
