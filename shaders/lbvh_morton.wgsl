// LBVH build, stage 1: the frame's triangle count against the capacity, the bounds of the
// valid triangles' centroids, and one 30-bit Morton code per triangle in those bounds
// (invalid triangles get LBVH_INVALID_CODE). The radix sort follows. CPU mirror:
// `lbvh::cpu::morton_codes`.

#import "shared/dispatch.wgsl"
#import "shared/exact_math.wgsl"
#import "shared/intersect.wgsl"
#import "shared/lbvh.wgsl"
#import "shared/ordered_float.wgsl"
#import "shared/triangle_corners.wgsl"

@group(0) @binding(0) var<uniform> params: LbvhParams;
@group(0) @binding(1) var<storage, read> triangle_count: array<u32>;
// [0]: triangles this frame (0 on overflow), the length the sort and later stages read.
@group(0) @binding(2) var<storage, read_write> leaf_count: array<u32>;
// Per-triangle dispatch (3 words).
@group(0) @binding(3) var<storage, read_write> dispatch_args: array<u32>;
// [0]: the triangle count of a frame beyond the capacity (sticky; the caller clears it).
@group(0) @binding(4) var<storage, read_write> overflow: array<u32>;
// Centroid bounds as `ordered_key`s: min xyz, max xyz.
@group(0) @binding(5) var<storage, read_write> centroid_bounds: array<atomic<u32>, 6>;
@group(0) @binding(6) var<storage, read> leaf_count_in: array<u32>;
@group(0) @binding(7) var<storage, read> triangle_vertices: array<vec4<f32>>;
@group(0) @binding(12) var<storage, read> triangle_vertices_high: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read> triangle_flags: array<u32>;
@group(0) @binding(9) var<storage, read> centroid_bounds_in: array<u32, 6>;
@group(0) @binding(10) var<storage, read_write> morton_keys: array<u32>;
@group(0) @binding(11) var<storage, read_write> sorted_triangles: array<u32>;

@compute @workgroup_size(1)
fn begin_build() {
    var n = triangle_count[0];
    if n > params.triangle_capacity {
        overflow[0] = n;
        n = 0u;
    }
    leaf_count[0] = n;
    let args = fold_dispatch(div_ceil(n, LBVH_GROUP_SIZE));
    dispatch_args[0] = args.x;
    dispatch_args[1] = args.y;
    dispatch_args[2] = args.z;
    for (var axis = 0u; axis < 3u; axis++) {
        atomicStore(&centroid_bounds[axis], KEY_POSITIVE_INFINITY);
        atomicStore(&centroid_bounds[3u + axis], KEY_NEGATIVE_INFINITY);
    }
}

// The centre of the triangle's box (exact halving, products guarded).
fn centroid(i: u32) -> vec3<f32> {
    let p0 = triangle_corner(i, 0u).xyz;
    let p1 = triangle_corner(i, 1u).xyz;
    let p2 = triangle_corner(i, 2u).xyz;
    return mul3(min(min(p0, p1), p2) + max(max(p0, p1), p2), 0.5);
}

var<workgroup> group_min: array<atomic<u32>, 3>;
var<workgroup> group_max: array<atomic<u32>, 3>;

@compute @workgroup_size(LBVH_GROUP_SIZE)
fn reduce_centroid_bounds(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = params.contraction_guard;
    if lid < 3u {
        atomicStore(&group_min[lid], KEY_POSITIVE_INFINITY);
        atomicStore(&group_max[lid], KEY_NEGATIVE_INFINITY);
    }
    workgroupBarrier();
    let i = linear_workgroup_id(wid, nwg) * LBVH_GROUP_SIZE + lid;
    if i < leaf_count_in[0] && (triangle_flags[i] & TRIANGLE_VALID) != 0u {
        let c = centroid(i);
        for (var axis = 0u; axis < 3u; axis++) {
            atomicMin(&group_min[axis], ordered_key(c[axis]));
            atomicMax(&group_max[axis], ordered_key(c[axis]));
        }
    }
    workgroupBarrier();
    // Min and max do not depend on order: the result is deterministic.
    if lid < 3u {
        atomicMin(&centroid_bounds[lid], atomicLoad(&group_min[lid]));
        atomicMax(&centroid_bounds[3u + lid], atomicLoad(&group_max[lid]));
    }
}

// 10 bits spread to every third bit of 30.
fn spread_bits(x: u32) -> u32 {
    var v = x & 0x3ffu;
    v = (v | (v << 16u)) & 0x030000ffu;
    v = (v | (v << 8u)) & 0x0300f00fu;
    v = (v | (v << 4u)) & 0x030c30c3u;
    v = (v | (v << 2u)) & 0x09249249u;
    return v;
}

// The cell (0..=1023) of `x` on one axis; 0 for NaN (an axis of zero extent).
fn quantize(x: f32) -> u32 {
    return select(0u, u32(min(x, 1023.0)), x > 0.0);
}

@compute @workgroup_size(LBVH_GROUP_SIZE)
fn morton_codes(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    contraction_guard = params.contraction_guard;
    let i = linear_workgroup_id(wid, nwg) * LBVH_GROUP_SIZE + lid;
    if i >= leaf_count_in[0] {
        return;
    }
    var code = LBVH_INVALID_CODE;
    if (triangle_flags[i] & TRIANGLE_VALID) != 0u {
        let lo = vec3<f32>(key_to_f32(centroid_bounds_in[0]), key_to_f32(centroid_bounds_in[1]), key_to_f32(centroid_bounds_in[2]));
        let hi = vec3<f32>(key_to_f32(centroid_bounds_in[3]), key_to_f32(centroid_bounds_in[4]), key_to_f32(centroid_bounds_in[5]));
        let extent = hi - lo;
        let scale = select(vec3<f32>(0.0), vec3<f32>(1024.0) / extent, extent > vec3<f32>(0.0));
        let c = centroid(i);
        let x = vec3<f32>(mul(c.x - lo.x, scale.x), mul(c.y - lo.y, scale.y), mul(c.z - lo.z, scale.z));
        code = (spread_bits(quantize(x.x)) << 2u) | (spread_bits(quantize(x.y)) << 1u) | spread_bits(quantize(x.z));
    }
    morton_keys[i] = code;
    sorted_triangles[i] = i;
}
