// LBVH build, stage 3 (after the sort): the binary radix tree of Karras (HPG 2012) over the
// sorted Morton codes, one invocation per leaf that also builds internal node i. Equal codes
// are told apart by their sorted index, so every key is distinct and the tree is the radix
// tree of 63-bit keys: at most LBVH_MAX_HEIGHT levels. Writes children, parents and clears
// the per-node arrival counters of the bounds stage. CPU mirror: `lbvh::cpu::build_tree`.

#import "shared/dispatch.wgsl"
#import "shared/lbvh.wgsl"

@group(0) @binding(0) var<storage, read> leaf_count: array<u32>;
@group(0) @binding(1) var<storage, read> morton_keys: array<u32>;
@group(0) @binding(2) var<storage, read> sorted_triangles: array<u32>;
@group(0) @binding(3) var<storage, read_write> nodes: array<LbvhNode>;
@group(0) @binding(4) var<storage, read_write> parents: array<u32>;
@group(0) @binding(5) var<storage, read_write> arrivals: array<u32>;

// Length of the common prefix of keys i and j (index as tie-break), or -1 when j is outside
// 0..n.
fn common_prefix(i: i32, j: i32, n: i32) -> i32 {
    if j < 0 || j >= n {
        return -1;
    }
    let ki = morton_keys[i];
    let kj = morton_keys[j];
    if ki == kj {
        return 32 + i32(countLeadingZeros(u32(i) ^ u32(j)));
    }
    return i32(countLeadingZeros(ki ^ kj));
}

// Karras's node index of the child covering `first..=last` whose other end is `split`.
fn child_node(split: i32, end: i32, n: i32) -> u32 {
    if split == end {
        return u32(n - 1 + split);
    }
    return u32(split);
}

@compute @workgroup_size(LBVH_GROUP_SIZE)
fn build_tree(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let index = linear_workgroup_id(wid, nwg) * LBVH_GROUP_SIZE + lid;
    let count = leaf_count[0];
    if index >= count {
        return;
    }
    let n = i32(count);
    let i = i32(index);
    // Bounds are filled in by the bounds stage.
    nodes[u32(n - 1 + i)] = LbvhNode(vec3<f32>(0.0), sorted_triangles[index], vec3<f32>(0.0), LBVH_LEAF);
    if i == 0 {
        parents[0] = LBVH_NO_PARENT;
    }
    if i >= n - 1 {
        return;
    }
    arrivals[index] = 0u;
    // Direction of the range: towards the neighbour with the longer common prefix.
    let d = select(-1, 1, common_prefix(i, i + 1, n) > common_prefix(i, i - 1, n));
    let prefix_min = common_prefix(i, i - d, n);
    // Upper bound of the range length by doubling (at most 32 steps: n < 2^31), then the
    // exact length by binary search.
    var length_max = 2;
    while length_max <= n && common_prefix(i, i + length_max * d, n) > prefix_min {
        length_max *= 2;
    }
    var length = 0;
    for (var step = length_max / 2; step >= 1; step /= 2) {
        if common_prefix(i, i + (length + step) * d, n) > prefix_min {
            length += step;
        }
    }
    let j = i + length * d;
    let prefix_node = common_prefix(i, j, n);
    // The split: the last key of the first child, by binary search on the prefix length.
    var split = 0;
    var divisor = 2;
    var step = (length + divisor - 1) / divisor;
    loop {
        if common_prefix(i, i + (split + step) * d, n) > prefix_node {
            split += step;
        }
        if step <= 1 {
            break;
        }
        divisor *= 2;
        step = (length + divisor - 1) / divisor;
    }
    let gamma = i + split * d + min(d, 0);
    let left = child_node(gamma, min(i, j), n);
    let right = child_node(gamma + 1, max(i, j), n);
    nodes[index].left = left;
    nodes[index].right = right;
    parents[left] = index;
    parents[right] = index;
}
