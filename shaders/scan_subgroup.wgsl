// Exclusive scan (plain, or segmented by head flags when SEGMENTED) with subgroup operations,
// for adapters that expose wgpu::Features::SUBGROUP (real GPUs; lavapipe does not). Same
// bindings, levels and CPU mirror as `scan.wgsl`, but one workgroup scans a tile of
// WORKGROUP_SIZE * ITEMS consecutive elements, so levels shrink by the tile, not by ITEMS:
// each invocation reduces its ITEMS consecutive elements serially, a subgroup scan combines
// the invocations' aggregates, and one workgroup barrier combines the subgroups'. Invocations
// are ordered by (subgroup_id, subgroup_invocation_id), so nothing assumes how the adapter
// groups local invocation indices into subgroups. No workgroup waits on another. Loop
// iterations per invocation, all loops counted: under 6 * ITEMS (the chunk read twice, the
// last quad word by word) + 7 (shuffle steps, subgroups of up to 128) + 64 (subgroup totals),
// 455 at the largest ITEMS (64), far under lavapipe's 65535.
// CPU mirror: `primitives::cpu::exclusive_scan` / `segmented_exclusive_scan`.

#import "shared/dispatch.wgsl"

override SEGMENTED: bool = false;
// Elements per invocation, a multiple of 4 (read as vec4).
override ITEMS: u32 = 8u;
override WORKGROUP_SIZE: u32 = 256u;

// Subgroups of one workgroup: 256 invocations over wgpu's smallest subgroup size, 4.
const MAX_SUBGROUPS: u32 = 64u;

struct ScanLevel {
    level: u32,
    level_count: u32,
    capacity: u32,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> params: ScanLevel;
@group(0) @binding(1) var<storage, read> level_counts: array<u32>;
@group(0) @binding(2) var<storage, read> values_in: array<u32>;
@group(0) @binding(3) var<storage, read> value_quads_in: array<vec4<u32>>;
@group(0) @binding(4) var<storage, read> flags_in: array<u32>;
@group(0) @binding(5) var<storage, read> flag_quads_in: array<vec4<u32>>;
@group(0) @binding(6) var<storage, read_write> sums_out: array<u32>;
@group(0) @binding(7) var<storage, read_write> flags_out: array<u32>;
@group(0) @binding(8) var<storage, read> carries_in: array<u32>;
@group(0) @binding(9) var<storage, read_write> values_out: array<u32>;
@group(0) @binding(14) var<storage, read_write> value_quads_out: array<vec4<u32>>;
@group(0) @binding(10) var<storage, read> len: array<u32>;
@group(0) @binding(11) var<storage, read_write> level_counts_out: array<u32>;
@group(0) @binding(12) var<storage, read_write> dispatch_args: array<u32>;
@group(0) @binding(13) var<storage, read_write> overflow: array<u32>;

// Each subgroup's inclusive aggregate (head seen, value), by subgroup id.
var<workgroup> subgroup_totals: array<vec2<u32>, MAX_SUBGROUPS>;

fn tile_size() -> u32 {
    return WORKGROUP_SIZE * ITEMS;
}

// One workgroup per tile of each level; a length over capacity is recorded in `overflow`
// (the length asked for) and nothing is scanned.
@compute @workgroup_size(1)
fn prepare() {
    var n = len[0];
    if n > params.capacity {
        overflow[0] = n;
        n = 0u;
    }
    for (var level = 0u; level < params.level_count; level++) {
        level_counts_out[level] = n;
        let tiles = div_ceil(n, tile_size());
        let args = fold_dispatch(tiles);
        dispatch_args[3u * level] = args.x;
        dispatch_args[3u * level + 1u] = args.y;
        dispatch_args[3u * level + 2u] = args.z;
        n = tiles;
    }
}

// The segmented operator on (head seen, value) pairs: the later one wins past a head.
fn combine(earlier: vec2<u32>, later: vec2<u32>) -> vec2<u32> {
    if later.x != 0u {
        return later;
    }
    return vec2<u32>(earlier.x, earlier.y + later.y);
}

// Element i as (head, value); elements at or past n are the identity.
fn element(i: u32, n: u32) -> vec2<u32> {
    if i >= n {
        return vec2<u32>(0u);
    }
    var flag = 0u;
    if SEGMENTED && flags_in[i] != 0u {
        flag = 1u;
    }
    return vec2<u32>(flag, values_in[i]);
}

// Quad q's values and head flags; words at or past n are zero.
fn quad(q: u32, n: u32) -> array<vec2<u32>, 4> {
    var out: array<vec2<u32>, 4>;
    if 4u * q + 4u <= n {
        let v = value_quads_in[q];
        var f = vec4<u32>(0u);
        if SEGMENTED {
            f = select(vec4<u32>(0u), vec4<u32>(1u), flag_quads_in[q] != vec4<u32>(0u));
        }
        out[0] = vec2<u32>(f.x, v.x);
        out[1] = vec2<u32>(f.y, v.y);
        out[2] = vec2<u32>(f.z, v.z);
        out[3] = vec2<u32>(f.w, v.w);
    } else {
        for (var j = 0u; j < 4u; j++) {
            out[j] = element(4u * q + j, n);
        }
    }
    return out;
}

// The aggregate of this invocation's chunk of ITEMS elements starting at `first`.
fn chunk_aggregate(first: u32, n: u32) -> vec2<u32> {
    var total = vec2<u32>(0u);
    for (var q = first / 4u; q < (first + ITEMS) / 4u; q++) {
        let e = quad(q, n);
        for (var j = 0u; j < 4u; j++) {
            total = combine(total, e[j]);
        }
    }
    return total;
}

// Inclusive scan of `value` over the subgroup, in subgroup_invocation_id order.
fn subgroup_inclusive(value: vec2<u32>, lane: u32, size: u32) -> vec2<u32> {
    if !SEGMENTED {
        return vec2<u32>(0u, subgroupInclusiveAdd(value.y));
    }
    var total = value;
    for (var delta = 1u; delta < size; delta *= 2u) {
        let up = vec2<u32>(subgroupShuffleUp(total.x, delta), subgroupShuffleUp(total.y, delta));
        if lane >= delta {
            total = combine(up, total);
        }
    }
    return total;
}

// Publishes each subgroup's total and returns (aggregate of the subgroups before this one,
// aggregate of the whole workgroup); every invocation of the workgroup must call it.
fn workgroup_prefix(inclusive: vec2<u32>, subgroup: u32, subgroups: u32, lane: u32, size: u32) -> array<vec2<u32>, 2> {
    // The last invocation of the subgroup (a workgroup smaller than a subgroup fills only
    // part of one).
    if lane + 1u == min(size, WORKGROUP_SIZE) {
        subgroup_totals[subgroup] = inclusive;
    }
    workgroupBarrier();
    var before = vec2<u32>(0u);
    var all = vec2<u32>(0u);
    for (var s = 0u; s < subgroups; s++) {
        let t = subgroup_totals[s];
        if s < subgroup {
            before = combine(before, t);
        }
        all = combine(all, t);
    }
    return array<vec2<u32>, 2>(before, all);
}

// This invocation's place in the tile, in subgroup order.
fn rank(subgroup: u32, lane: u32, size: u32) -> u32 {
    return subgroup * size + lane;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn reduce(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(subgroup_id) subgroup: u32,
    @builtin(num_subgroups) subgroups: u32,
    @builtin(subgroup_invocation_id) lane: u32,
    @builtin(subgroup_size) size: u32,
) {
    let n = level_counts[params.level];
    let tile = linear_workgroup_id(wid, nwg);
    if tile >= div_ceil(n, tile_size()) {
        return;
    }
    let first = tile * tile_size() + rank(subgroup, lane, size) * ITEMS;
    let inclusive = subgroup_inclusive(chunk_aggregate(first, n), lane, size);
    let prefix = workgroup_prefix(inclusive, subgroup, subgroups, lane, size);
    if subgroup == 0u && lane == 0u {
        sums_out[tile] = prefix[1].y;
        if SEGMENTED {
            flags_out[tile] = prefix[1].x;
        }
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn rescan(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(subgroup_id) subgroup: u32,
    @builtin(num_subgroups) subgroups: u32,
    @builtin(subgroup_invocation_id) lane: u32,
    @builtin(subgroup_size) size: u32,
) {
    let n = level_counts[params.level];
    let tile = linear_workgroup_id(wid, nwg);
    if tile >= div_ceil(n, tile_size()) {
        return;
    }
    let first = tile * tile_size() + rank(subgroup, lane, size) * ITEMS;
    let own = chunk_aggregate(first, n);
    let inclusive = subgroup_inclusive(own, lane, size);
    // The exclusive prefix within the subgroup: the inclusive one of the invocation before.
    let up = vec2<u32>(subgroupShuffleUp(inclusive.x, 1u), subgroupShuffleUp(inclusive.y, 1u));
    let prefix = workgroup_prefix(inclusive, subgroup, subgroups, lane, size);
    var carry = vec2<u32>(0u);
    if params.level + 1u < params.level_count {
        carry = vec2<u32>(0u, carries_in[tile]);
    }
    carry = combine(carry, prefix[0]);
    if lane > 0u {
        carry = combine(carry, up);
    }
    var running = carry.y;
    for (var q = first / 4u; q < (first + ITEMS) / 4u; q++) {
        let e = quad(q, n);
        var out: array<u32, 4>;
        for (var j = 0u; j < 4u; j++) {
            // Upper levels keep the operator's exclusive prefix; only the caller's output
            // restarts at each head.
            out[j] = select(running, 0u, e[j].x != 0u && params.level == 0u);
            running = select(running + e[j].y, e[j].y, e[j].x != 0u);
        }
        if 4u * q + 4u <= n {
            value_quads_out[q] = vec4<u32>(out[0], out[1], out[2], out[3]);
        } else {
            for (var j = 0u; j < 4u; j++) {
                if 4u * q + j < n {
                    values_out[4u * q + j] = out[j];
                }
            }
        }
    }
}
