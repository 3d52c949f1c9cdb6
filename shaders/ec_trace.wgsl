// Enforced Coherence, step 3: one workgroup per work item (a chunk of up to CHUNK_RAYS rays
// of one cell against a range of up to CHUNK_TRIANGLES of its triangles), the triangles
// staged in workgroup memory a batch at a time, each invocation testing its ray. The closest
// hit per ray comes from a reduction that does not depend on scheduling: mode 0 takes the
// atomic minimum of the order-preserving key of t, mode 1 (the same items again) the atomic
// minimum id among hits at exactly that t, mode 2 (any hit) the minimum id of any hit; then
// `resolve_hits` recomputes (t, u, v) on the winning triangle.

#import "shared/dispatch.wgsl"
#import "shared/uniform_grid_trace.wgsl"
#import "shared/triangle_corners.wgsl"

struct EcParams {
    // Rays the tracer holds: a batch's count is clamped to it.
    ray_capacity: u32,
    mode: u32,
    // The face of single-sided triangles the test ignores (CULL_*).
    culled_face: u32,
    contraction_guard: u32,
    pair_capacity: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

const CHUNK_RAYS: u32 = 64u;
const CHUNK_TRIANGLES: u32 = 4096u;

@group(0) @binding(0) var<uniform> params: EcParams;
@group(0) @binding(1) var<storage, read> grid_info: UniformGridInfo;
@group(0) @binding(2) var<storage, read> cell_ranges: array<vec2<u32>>;
@group(0) @binding(3) var<storage, read> pair_triangles: array<u32>;
@group(0) @binding(4) var<storage, read> ray_cell_ranges: array<vec2<u32>>;
@group(0) @binding(5) var<storage, read> pair_rays: array<u32>;
@group(0) @binding(6) var<storage, read> item_offsets: array<u32>;
@group(0) @binding(7) var<storage, read> item_args: array<u32, 4>;
@group(0) @binding(8) var<storage, read> triangle_vertices: array<vec4<f32>>;
@group(0) @binding(14) var<storage, read> triangle_vertices_high: array<vec4<f32>>;
@group(0) @binding(9) var<storage, read> triangle_flags: array<u32>;
@group(0) @binding(10) var<storage, read> rays: array<Ray>;
@group(0) @binding(11) var<storage, read_write> best_keys: array<atomic<u32>>;
@group(0) @binding(12) var<storage, read_write> best_ids: array<atomic<u32>>;
@group(0) @binding(13) var<storage, read_write> hits: array<RayHitWords>;
// Word 0: the batch's rays (`ec_enumerate.wgsl:begin_batch`).
@group(0) @binding(15) var<storage, read> ray_len: array<u32>;

var<workgroup> staged_corners: array<array<vec3<f32>, 3>, CHUNK_RAYS>;
var<workgroup> staged_flags: array<u32, CHUNK_RAYS>;
var<workgroup> staged_ids: array<u32, CHUNK_RAYS>;

fn ordered_key(x: f32) -> u32 {
    let bits = bitcast<u32>(x);
    return select(bits | 0x80000000u, ~bits, (bits & 0x80000000u) != 0u);
}

@compute @workgroup_size(CHUNK_RAYS)
fn trace_items(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = params.contraction_guard;
    let item = linear_workgroup_id(wid, nwg);
    // Uniform per workgroup, so the barriers below are reached by all or none.
    if item >= item_args[3] {
        return;
    }
    // The last cell whose first item is <= item.
    var lo = 0u;
    var hi = grid_info.cell_count;
    while hi - lo > 1u {
        let mid = lo + (hi - lo) / 2u;
        if item_offsets[mid] <= item {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let cell = lo;
    let ray_range = ray_cell_ranges[cell];
    let tri_range = cell_ranges[cell];
    let ray_blocks = div_ceil(ray_range.y - ray_range.x, CHUNK_RAYS);
    let local = item - item_offsets[cell];
    let first_pair = ray_range.x + (local % ray_blocks) * CHUNK_RAYS;
    let first_triangle = tri_range.x + (local / ray_blocks) * CHUNK_TRIANGLES;
    let last_triangle = min(tri_range.y, first_triangle + CHUNK_TRIANGLES);
    let has_ray = first_pair + lid < ray_range.y;
    var r = 0u;
    var ray: Ray;
    if has_ray {
        r = pair_rays[first_pair + lid];
        ray = rays[r];
    }
    let wray = watertight_ray(ray.origin, ray.direction);
    let cull = params.culled_face;
    var best = ray_miss();
    var target_key = 0u;
    // `&`, not `&&`, on the uniform mode (`tests/common/uniform_branches.rs`).
    if (params.mode == 1u) & has_ray {
        target_key = atomicLoad(&best_keys[r]);
    }
    for (var batch = first_triangle; batch < last_triangle; batch += CHUNK_RAYS) {
        let n = min(CHUNK_RAYS, last_triangle - batch);
        workgroupBarrier();
        if lid < n {
            let triangle = pair_triangles[batch + lid];
            staged_corners[lid] = array<vec3<f32>, 3>(
                triangle_corner(triangle, 0u).xyz,
                triangle_corner(triangle, 1u).xyz,
                triangle_corner(triangle, 2u).xyz,
            );
            staged_flags[lid] = triangle_flags[triangle];
            staged_ids[lid] = triangle;
        }
        workgroupBarrier();
        if has_ray {
            for (var j = 0u; j < n; j++) {
                let corners = staged_corners[j];
                let face = select(cull, CULL_NEITHER, (staged_flags[j] & TRIANGLE_DOUBLE_SIDED) != 0u);
                let hit = intersect_triangle_culled(wray, corners[0], corners[1], corners[2], ray.t_min, ray.t_max, face);
                if (params.mode == 1u) & ((hit.w == 0.0) | (ordered_key(hit.x) != target_key)) {
                    continue;
                }
                offer_hit(&best, staged_ids[j], hit);
            }
        }
    }
    let found = has_ray && best.triangle != NO_TRIANGLE;
    if found & (params.mode == 0u) {
        atomicMin(&best_keys[r], ordered_key(best.t));
    }
    if found & (params.mode != 0u) {
        atomicMin(&best_ids[r], best.triangle);
    }
}

@compute @workgroup_size(GROUP_SIZE)
fn resolve_hits(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = params.contraction_guard;
    let r = linear_workgroup_id(wid, nwg) * GROUP_SIZE + lid;
    if r >= ray_len[0] {
        return;
    }
    let triangle = atomicLoad(&best_ids[r]);
    var best = ray_miss();
    if triangle != NO_TRIANGLE {
        let ray = rays[r];
        let hit = test_triangle(triangle, watertight_ray(ray.origin, ray.direction), ray, params.culled_face);
        offer_hit(&best, triangle, hit);
    }
    hits[r] = ray_hit_words(best);
}
