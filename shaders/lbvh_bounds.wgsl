// LBVH build, stage 4: node bounds bottom-up, as in Karras (HPG 2012). Each leaf's
// invocation writes its triangle's box (empty for an invalid triangle: never entered), then
// climbs: at each parent it counts its arrival, and only the second child to arrive goes on,
// merging its box with its sibling's. Nobody waits for anybody (no forward-progress
// assumption), and a climb is at most LBVH_MAX_HEIGHT steps. Boxes and counters are atomics,
// so that the second arrival reads what the first one stored (WGSL has no device-scope
// fence; device atomics are coherent on every implementation this runs on). Min and max do
// not depend on the order: the bounds are deterministic. CPU mirror: `lbvh::cpu::fit_bounds`.

#import "shared/dispatch.wgsl"
#import "shared/intersect.wgsl"
#import "shared/lbvh.wgsl"
#import "shared/triangle_corners.wgsl"

@group(0) @binding(0) var<storage, read> leaf_count: array<u32>;
@group(0) @binding(1) var<storage, read> triangle_vertices: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read> triangle_vertices_high: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> triangle_flags: array<u32>;
@group(0) @binding(3) var<storage, read> parents: array<u32>;
// `array<LbvhNode>` as words: bounds_min xyz, left, bounds_max xyz, right.
@group(0) @binding(4) var<storage, read_write> node_words: array<atomic<u32>>;
@group(0) @binding(5) var<storage, read_write> arrivals: array<atomic<u32>>;

const NODE_WORDS: u32 = 8u;

fn store_bounds(node: u32, lo: vec3<f32>, hi: vec3<f32>) {
    for (var k = 0u; k < 3u; k++) {
        atomicStore(&node_words[NODE_WORDS * node + k], bitcast<u32>(lo[k]));
        atomicStore(&node_words[NODE_WORDS * node + 4u + k], bitcast<u32>(hi[k]));
    }
}

fn load_min(node: u32) -> vec3<f32> {
    let w = NODE_WORDS * node;
    return bitcast<vec3<f32>>(vec3<u32>(atomicLoad(&node_words[w]), atomicLoad(&node_words[w + 1u]), atomicLoad(&node_words[w + 2u])));
}

fn load_max(node: u32) -> vec3<f32> {
    let w = NODE_WORDS * node + 4u;
    return bitcast<vec3<f32>>(vec3<u32>(atomicLoad(&node_words[w]), atomicLoad(&node_words[w + 1u]), atomicLoad(&node_words[w + 2u])));
}

@compute @workgroup_size(LBVH_GROUP_SIZE)
fn fit_bounds(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let i = linear_workgroup_id(wid, nwg) * LBVH_GROUP_SIZE + lid;
    let n = leaf_count[0];
    if i >= n {
        return;
    }
    var node = n - 1u + i;
    let triangle = atomicLoad(&node_words[NODE_WORDS * node + 3u]);
    var lo = vec3<f32>(f32_infinity());
    var hi = vec3<f32>(-f32_infinity());
    if (triangle_flags[triangle] & TRIANGLE_VALID) != 0u {
        let p0 = triangle_corner(triangle, 0u).xyz;
        let p1 = triangle_corner(triangle, 1u).xyz;
        let p2 = triangle_corner(triangle, 2u).xyz;
        lo = min(min(p0, p1), p2);
        hi = max(max(p0, p1), p2);
    }
    store_bounds(node, lo, hi);
    for (var level = 0u; level < LBVH_MAX_HEIGHT; level++) {
        let parent = parents[node];
        if parent == LBVH_NO_PARENT || atomicAdd(&arrivals[parent], 1u) == 0u {
            return;
        }
        let left = atomicLoad(&node_words[NODE_WORDS * parent + 3u]);
        let right = atomicLoad(&node_words[NODE_WORDS * parent + 7u]);
        let sibling = select(left, right, left == node);
        lo = min(lo, load_min(sibling));
        hi = max(hi, load_max(sibling));
        store_bounds(parent, lo, hi);
        node = parent;
    }
}
