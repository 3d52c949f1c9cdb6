// Exclusive scan of u32 (plain, or segmented by head flags when SEGMENTED), reduce-then-scan
// with no workgroup barrier. Each level is cut into blocks of STRIPE * ITEMS elements, and a
// block's STRIPE invocations (lanes) read it striped: lane j's row k is the vec4 at
// `first / 4 + STRIPE k + j` (neighbouring invocations read neighbouring vec4, the copy
// kernel's order, ~1.4x faster than each invocation reading its own contiguous run on
// llvmpipe). `reduce` writes one partial a lane to the next level, at index
// block * STRIPE + lane, such that the lanes' partials combined in lane order give the
// block's aggregate; the next level's exclusive prefix at block * STRIPE is then the carry
// into the block. Plain: a lane's partial is the sum of its elements (integer addition is
// commutative). Segmented: the aggregate of a block is (any head, sum of the elements from
// its last head on, or of all of them where it has none), and a lane's partial is
// (lane 0 ? any head : 0, sum of the lane's elements at or after the block's last head):
// combined in order that is the aggregate, since only lane 0's flag can restart the sum.
// The last head comes from `last_heads`, run before `reduce` on the same level, which writes
// each lane's last head (position in the block + 1, 0 for none) for `reduce` to take the
// block's maximum of. Levels shrink by ITEMS until one block holds a whole level; `rescan`
// walks back down, one invocation per block scanning it serially from that carry. Kernels
// without barriers run on llvmpipe without its coroutine machinery (a barrier costs about
// 1.3 us per workgroup there), and no workgroup waits on another. Loops per invocation: at
// most ITEMS (`last_heads`, `reduce`) and STRIPE * ITEMS (`rescan`), whatever the length.
// Segmented: out[i] = sum of in[s..i) where s is the last head at or before i.
// CPU mirror: `primitives::cpu::exclusive_scan` / `segmented_exclusive_scan`.

#import "shared/dispatch.wgsl"
#import "shared/chunks.wgsl"

override SEGMENTED: bool = false;
override ITEMS: u32 = 32u;
override WORKGROUP_SIZE: u32 = 256u;
// Lanes a block (`Scan` sets it to 8; `reduce` reads the lanes' last heads as vec4, so a
// multiple of 4).
override STRIPE: u32 = 8u;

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
// `reduce`: per-lane partials, the next level's input.
@group(0) @binding(6) var<storage, read_write> sums_out: array<u32>;
@group(0) @binding(7) var<storage, read_write> flags_out: array<u32>;
// Segmented: each lane's last head (position in its block + 1, or 0), written by
// `last_heads` and read four lanes at a time by `reduce`.
@group(0) @binding(15) var<storage, read_write> last_heads_out: array<u32>;
@group(0) @binding(16) var<storage, read> last_head_quads: array<vec4<u32>>;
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

// Reads the caller's length and sizes every level: `last_heads` and `reduce` of level k
// dispatch by `dispatch_args[3k..3k + 3]` (an invocation a lane, every lane of the last
// block: striping gives lanes past ceil(n / ITEMS) elements too), `rescan` by the words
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
        let blocks = div_ceil(n, block_items());
        let reduce_args = fold_dispatch(div_ceil(blocks * STRIPE, WORKGROUP_SIZE));
        dispatch_args[3u * level] = reduce_args.x;
        dispatch_args[3u * level + 1u] = reduce_args.y;
        dispatch_args[3u * level + 2u] = reduce_args.z;
        let rescan_args = fold_dispatch(div_ceil(blocks, WORKGROUP_SIZE));
        let rescan_slot = 3u * (params.level_count + level);
        dispatch_args[rescan_slot] = rescan_args.x;
        dispatch_args[rescan_slot + 1u] = rescan_args.y;
        dispatch_args[rescan_slot + 2u] = rescan_args.z;
        n = div_ceil(n, ITEMS);
    }
}

fn block_items() -> u32 {
    return STRIPE * ITEMS;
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

// A lane of this level's dispatch: its index, its lane in the block and its block's first
// element.
struct Lane {
    index: u32,
    lane: u32,
    first: u32,
}

fn lane_of(lid: u32, wid: vec3<u32>, nwg: vec3<u32>) -> Lane {
    let index = linear_workgroup_id(wid, nwg) * WORKGROUP_SIZE + lid;
    return Lane(index, index % STRIPE, index / STRIPE * block_items());
}

// Segmented only: the lane's last head, as position in the block + 1 (0: none). Positions
// grow with the loop counter and the vec4 component, so the last head seen is the last.
@compute @workgroup_size(WORKGROUP_SIZE)
fn last_heads(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let n = level_counts[params.level];
    let l = lane_of(lid, wid, nwg);
    // Every lane of every block, those of the last block past ceil(n / ITEMS) included.
    if l.index >= div_ceil(n, block_items()) * STRIPE {
        return;
    }
    var last = 0u;
    if ITEMS % 4u == 0u && whole_quad_chunk(l.first, n, block_items()) {
        for (var k = 0u; k < ITEMS / 4u; k++) {
            let row = k * STRIPE + l.lane;
            let f = quad_heads(l.first / 4u + row);
            last = select(last, 4u * row + 1u, f.x);
            last = select(last, 4u * row + 2u, f.y);
            last = select(last, 4u * row + 3u, f.z);
            last = select(last, 4u * row + 4u, f.w);
        }
    } else {
        // Striped by element.
        for (var k = 0u; k < ITEMS; k++) {
            let p = k * STRIPE + l.lane;
            if l.first + p < n && head(l.first + p) {
                last = p + 1u;
            }
        }
    }
    last_heads_out[l.index] = last;
}

// The block's last head (position + 1, 0: none): the largest of its lanes'.
fn block_last_head(block: u32) -> u32 {
    var last = 0u;
    for (var m = 0u; m < STRIPE / 4u; m++) {
        let q = last_head_quads[block * (STRIPE / 4u) + m];
        last = max(last, max(max(q.x, q.y), max(q.z, q.w)));
    }
    return last;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn reduce(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let n = level_counts[params.level];
    let l = lane_of(lid, wid, nwg);
    // The next level holds ceil(n / ITEMS) partials. Lanes of the last block past that may
    // still hold elements (striping interleaves them), but no carry reads their partials:
    // only later blocks' carries would, and there are none.
    if l.index >= div_ceil(n, ITEMS) {
        return;
    }
    // Elements at block positions from `start` on count: all of them where the block has no
    // head (plain scans, or segmented blocks without one), else those from the last head on.
    var start = 0u;
    var last = 0u;
    if SEGMENTED {
        last = block_last_head(l.index / STRIPE);
        start = max(last, 1u) - 1u;
    }
    var sum = 0u;
    if ITEMS % 4u == 0u && whole_quad_chunk(l.first, n, block_items()) {
        // Rows before the one holding `start` hold nothing that counts.
        for (var k = start / (4u * STRIPE); k < ITEMS / 4u; k++) {
            let row = k * STRIPE + l.lane;
            var v = value_quads_in[l.first / 4u + row];
            if SEGMENTED {
                let counts = vec4<u32>(4u * row) + vec4<u32>(0u, 1u, 2u, 3u) >= vec4(start);
                v = select(vec4<u32>(0u), v, counts);
            }
            sum += v.x + v.y + v.z + v.w;
        }
    } else {
        // Striped by element.
        for (var k = 0u; k < ITEMS; k++) {
            let p = k * STRIPE + l.lane;
            if l.first + p < n && p >= start {
                sum += values_in[l.first + p];
            }
        }
    }
    sums_out[l.index] = sum;
    if SEGMENTED {
        // Only lane 0 may restart the sum: the lanes after it add to the block's last segment.
        flags_out[l.index] = select(0u, 1u, l.lane == 0u && last != 0u);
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
