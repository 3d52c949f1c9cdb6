// Exclusive scan of u32 (plain, or segmented by head flags when SEGMENTED), reduce-then-scan
// with no workgroup barrier. Each level is cut into blocks of STRIPE * ITEMS elements.
// `reduce` gives every invocation ITEMS elements of a block, read striped (neighbouring
// invocations read neighbouring vec4, the copy kernel's order, ~1.4x faster than each
// invocation reading its own contiguous run on llvmpipe), and writes the invocation's sum to
// the next level at index block * STRIPE + lane: integer addition is associative and
// commutative, so the next level's exclusive prefix at block * STRIPE is the sum of every
// element before the block, whichever lane summed which. Levels shrink by ITEMS until one
// block holds a whole level; `rescan` walks back down, one invocation per block scanning it
// serially from that carry. The segmented operator is not commutative, so segmented scans
// use STRIPE = 1: each invocation reduces its own contiguous chunk, in order. Kernels
// without barriers run on llvmpipe without its coroutine machinery (a barrier costs about
// 1.3 us per workgroup there), and no workgroup waits on another. Loops per invocation: at
// most ITEMS (`reduce`) and STRIPE * ITEMS (`rescan`), whatever the length.
// Segmented: out[i] = sum of in[s..i) where s is the last head at or before i.
// CPU mirror: `primitives::cpu::exclusive_scan` / `segmented_exclusive_scan`.

#import "shared/dispatch.wgsl"
#import "shared/chunks.wgsl"

override SEGMENTED: bool = false;
override ITEMS: u32 = 32u;
override WORKGROUP_SIZE: u32 = 256u;
// Invocations that share a block in `reduce` (`Scan` sets it: 8 for plain scans, 1 for
// segmented ones).
override STRIPE: u32 = 1u;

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
// The level's values, and the same buffer read four words at a time.
@group(0) @binding(2) var<storage, read> values_in: array<u32>;
@group(0) @binding(3) var<storage, read> value_quads_in: array<vec4<u32>>;
@group(0) @binding(4) var<storage, read> flags_in: array<u32>;
@group(0) @binding(5) var<storage, read> flag_quads_in: array<vec4<u32>>;
// `reduce`: per-invocation aggregates, the next level's input.
@group(0) @binding(6) var<storage, read_write> sums_out: array<u32>;
@group(0) @binding(7) var<storage, read_write> flags_out: array<u32>;
// `rescan`: the level above's exclusive prefix, read at each block's first lane.
@group(0) @binding(8) var<storage, read> carries_in: array<u32>;
// The output, and the same buffer written four words at a time (whole blocks only; each
// word has one writer).
@group(0) @binding(9) var<storage, read_write> values_out: array<u32>;
@group(0) @binding(14) var<storage, read_write> value_quads_out: array<vec4<u32>>;
// `prepare`.
@group(0) @binding(10) var<storage, read> len: array<u32>;
@group(0) @binding(11) var<storage, read_write> level_counts_out: array<u32>;
@group(0) @binding(12) var<storage, read_write> dispatch_args: array<u32>;
@group(0) @binding(13) var<storage, read_write> overflow: array<u32>;

// Reads the caller's length and sizes every level: `reduce` of level k dispatches by
// `dispatch_args[3k..3k + 3]` (an invocation per ITEMS elements), `rescan` by the words
// `3 (level_count + k)` on (an invocation per block). A length over capacity is recorded in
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
        let chunks = div_ceil(n, ITEMS);
        let reduce_args = fold_dispatch(div_ceil(chunks, WORKGROUP_SIZE));
        dispatch_args[3u * level] = reduce_args.x;
        dispatch_args[3u * level + 1u] = reduce_args.y;
        dispatch_args[3u * level + 2u] = reduce_args.z;
        let rescan_args = fold_dispatch(div_ceil(div_ceil(n, block_items()), WORKGROUP_SIZE));
        let rescan_slot = 3u * (params.level_count + level);
        dispatch_args[rescan_slot] = rescan_args.x;
        dispatch_args[rescan_slot + 1u] = rescan_args.y;
        dispatch_args[rescan_slot + 2u] = rescan_args.z;
        n = chunks;
    }
}

fn block_items() -> u32 {
    return STRIPE * ITEMS;
}

// The segmented operator: (f1, v1) + (f2, v2) = (f1 | f2, f2 ? v2 : v1 + v2).
fn combine(earlier: vec2<u32>, flag: bool, value: u32) -> vec2<u32> {
    if flag {
        return vec2<u32>(1u, value);
    }
    return vec2<u32>(earlier.x, earlier.y + value);
}

fn head(i: u32) -> bool {
    return SEGMENTED && flags_in[i] != 0u;
}

// Head flags of four elements read as one vec4.
fn quad_heads(q: u32) -> vec4<bool> {
    if SEGMENTED {
        return flag_quads_in[q] != vec4<u32>(0u);
    }
    return vec4<bool>(false);
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn reduce(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let n = level_counts[params.level];
    let invocation = linear_workgroup_id(wid, nwg) * WORKGROUP_SIZE + lid;
    // The next level holds ceil(n / ITEMS) sums. Lanes of the last block past that may still
    // hold elements (striping interleaves them), but no carry reads their sums: only later
    // blocks' carries would, and there are none.
    if invocation >= div_ceil(n, ITEMS) {
        return;
    }
    let lane = invocation % STRIPE;
    let first = invocation / STRIPE * block_items();
    var total = vec2<u32>(0u, 0u);
    if ITEMS % 4u == 0u && whole_quad_chunk(first, n, block_items()) {
        for (var k = 0u; k < ITEMS / 4u; k++) {
            let q = first / 4u + k * STRIPE + lane;
            let v = value_quads_in[q];
            if SEGMENTED {
                let f = quad_heads(q);
                total = combine(total, f.x, v.x);
                total = combine(total, f.y, v.y);
                total = combine(total, f.z, v.z);
                total = combine(total, f.w, v.w);
            } else {
                total.y += v.x + v.y + v.z + v.w;
            }
        }
    } else {
        // Striped by element (in order where STRIPE is 1).
        for (var k = 0u; k < ITEMS; k++) {
            let i = first + k * STRIPE + lane;
            if i < n {
                total = combine(total, head(i), values_in[i]);
            }
        }
    }
    sums_out[invocation] = total.y;
    if SEGMENTED {
        flags_out[invocation] = total.x;
    }
}

// The output for one element: upper levels keep the operator's exclusive prefix; only the
// caller's output restarts at each head.
fn output(flag: bool, running: u32) -> u32 {
    return select(running, 0u, flag && params.level == 0u);
}

// The running value after one element.
fn advance(flag: bool, value: u32, running: u32) -> u32 {
    return select(running + value, value, flag);
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn rescan(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let n = level_counts[params.level];
    let block = linear_workgroup_id(wid, nwg) * WORKGROUP_SIZE + lid;
    if block >= div_ceil(n, block_items()) {
        return;
    }
    let first = block * block_items();
    var running = 0u;
    if params.level + 1u < params.level_count {
        running = carries_in[block * STRIPE];
    }
    if whole_quad_chunk(first, n, block_items()) {
        for (var q = first / 4u; q < (first + block_items()) / 4u; q++) {
            let v = value_quads_in[q];
            let f = quad_heads(q);
            var out: vec4<u32>;
            out.x = output(f.x, running);
            running = advance(f.x, v.x, running);
            out.y = output(f.y, running);
            running = advance(f.y, v.y, running);
            out.z = output(f.z, running);
            running = advance(f.z, v.z, running);
            out.w = output(f.w, running);
            running = advance(f.w, v.w, running);
            // One vec4 store: llvmpipe stores per lane, so four u32 stores cost four times as
            // much.
            value_quads_out[q] = out;
        }
    } else {
        for (var i = first; i < min(first + block_items(), n); i++) {
            let flag = head(i);
            values_out[i] = output(flag, running);
            running = advance(flag, values_in[i], running);
        }
    }
}
