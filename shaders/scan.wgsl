// Exclusive scan of u32 (plain, or segmented by head flags when SEGMENTED), reduce-then-scan:
// `reduce` writes one aggregate per block to the next level, the top level fits one block,
// and `scan_blocks` walks back down adding each block's carry. No workgroup waits on another.
// A block is WORKGROUP_SIZE * ITEMS elements; each invocation scans ITEMS consecutive ones
// serially, so the workgroup's barriers are paid once per ITEMS elements.
// Segmented: out[i] = sum of in[s..i) where s is the last head at or before i.
// CPU mirror: `primitives::cpu::exclusive_scan` / `segmented_exclusive_scan`.

#import "shared/dispatch.wgsl"
#import "shared/workgroup_scan.wgsl"

override SEGMENTED: bool = false;
override ITEMS: u32 = 8u;

struct ScanLevel {
    // This dispatch's level (0 = the caller's data).
    level: u32,
    // Number of levels; the last one is a single block.
    level_count: u32,
    // Elements the level-0 buffers hold.
    capacity: u32,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> params: ScanLevel;
// Element count of each level, written by `prepare`.
@group(0) @binding(1) var<storage, read> level_counts: array<u32>;
@group(0) @binding(2) var<storage, read> values_in: array<u32>;
@group(0) @binding(3) var<storage, read> flags_in: array<u32>;
// `reduce`: per-block aggregates, the next level's input.
@group(0) @binding(4) var<storage, read_write> sums_out: array<u32>;
@group(0) @binding(5) var<storage, read_write> flags_out: array<u32>;
// `scan_blocks`: exclusive prefix of each block, from the level above.
@group(0) @binding(6) var<storage, read> carries_in: array<u32>;
@group(0) @binding(7) var<storage, read_write> values_out: array<u32>;
// `prepare`.
@group(0) @binding(8) var<storage, read> len: array<u32>;
@group(0) @binding(9) var<storage, read_write> level_counts_out: array<u32>;
@group(0) @binding(10) var<storage, read_write> dispatch_args: array<u32>;
@group(0) @binding(11) var<storage, read_write> overflow: array<u32>;

// Reads the caller's length and sizes every level; a length over capacity is recorded in
// `overflow` (the length asked for) and nothing is scanned.
@compute @workgroup_size(1)
fn prepare() {
    var n = len[0];
    if n > params.capacity {
        overflow[0] = n;
        n = 0u;
    }
    for (var level = 0u; level < params.level_count; level++) {
        level_counts_out[level] = n;
        let blocks = div_ceil(n, WORKGROUP_SIZE * ITEMS);
        let args = fold_dispatch(blocks);
        dispatch_args[3u * level] = args.x;
        dispatch_args[3u * level + 1u] = args.y;
        dispatch_args[3u * level + 2u] = args.z;
        n = blocks;
    }
}

// Element i as a (head flag, value) pair; past the end it is the identity.
fn element(i: u32, n: u32) -> vec2<u32> {
    if i >= n {
        return vec2<u32>(0u, 0u);
    }
    var flag = 0u;
    if SEGMENTED {
        flag = select(0u, 1u, flags_in[i] != 0u);
    }
    return vec2<u32>(flag, values_in[i]);
}

// This invocation's ITEMS elements combined in order.
fn invocation_total(first: u32, n: u32) -> vec2<u32> {
    var total = vec2<u32>(0u, 0u);
    for (var k = 0u; k < ITEMS; k++) {
        total = combine_segmented(total, element(first + k, n));
    }
    return total;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn reduce(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let n = level_counts[params.level];
    let block = linear_workgroup_id(wid, nwg);
    let total = invocation_total((block * WORKGROUP_SIZE + lid) * ITEMS, n);
    let scanned = workgroup_inclusive_segmented_scan(lid, total.x, total.y);
    if lid == WORKGROUP_SIZE - 1u && block < div_ceil(n, WORKGROUP_SIZE * ITEMS) {
        sums_out[block] = scanned.y;
        if SEGMENTED {
            flags_out[block] = scanned.x;
        }
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn scan_blocks(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let n = level_counts[params.level];
    let block = linear_workgroup_id(wid, nwg);
    let first = (block * WORKGROUP_SIZE + lid) * ITEMS;
    var carry = 0u;
    if params.level + 1u < params.level_count && block < div_ceil(n, WORKGROUP_SIZE * ITEMS) {
        carry = carries_in[block];
    }
    let total = invocation_total(first, n);
    workgroup_inclusive_segmented_scan(lid, total.x, total.y);
    // The running value before this invocation's first element: the carry combined with the
    // inclusive result of the previous invocation.
    var running = carry;
    if lid > 0u {
        let earlier = vec2<u32>(scan_flags[lid - 1u], scan_values[lid - 1u]);
        running = combine_segmented(vec2<u32>(0u, carry), earlier).y;
    }
    for (var k = 0u; k < ITEMS; k++) {
        let i = first + k;
        if i < n {
            let e = element(i, n);
            // Upper levels keep the operator's exclusive prefix; only the caller's output
            // restarts at each head.
            if params.level == 0u && e.x != 0u {
                values_out[i] = 0u;
            } else {
                values_out[i] = running;
            }
            running = select(running + e.y, e.y, e.x != 0u);
        }
    }
}
