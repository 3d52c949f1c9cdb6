// Stable LSD radix sort of (u32 key, u32 value) pairs on the low `key_bits` of the key, 4 bits
// a pass. Each pass: `count_digits` histograms every tile of WORKGROUP_SIZE * ITEMS pairs into
// a digit-major table (digit * tiles + tile), the exclusive scan primitive turns the table
// into output offsets, and `scatter` ranks each pair within its tile and digit (one scan of
// packed per-invocation digit counters) and writes it. Reduce-then-scan: no workgroup waits
// on another. CPU mirror: `primitives::cpu::radix_sort_pairs`.

#import "shared/dispatch.wgsl"
#import "shared/workgroup_scan.wgsl"

const RADIX: u32 = 16u;
override ITEMS: u32 = 8u;

struct SortPass {
    // First key bit of this pass.
    shift: u32,
    // Key bits this pass sorts on (1..=4).
    bits: u32,
    // Pairs the key and value buffers hold.
    capacity: u32,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> params: SortPass;
@group(0) @binding(1) var<storage, read> len: array<u32>;
// [0] = histogram entries (RADIX * tiles; word 0, so the scan reads it as its length),
// [1] = tiles, [2] = pairs.
@group(0) @binding(2) var<storage, read_write> sizes_out: array<u32>;
@group(0) @binding(3) var<storage, read_write> dispatch_args: array<u32>;
@group(0) @binding(4) var<storage, read_write> overflow: array<u32>;
@group(0) @binding(5) var<storage, read> sizes: array<u32>;
@group(0) @binding(6) var<storage, read> keys_in: array<u32>;
@group(0) @binding(7) var<storage, read> values_in: array<u32>;
@group(0) @binding(8) var<storage, read_write> histogram: array<u32>;
@group(0) @binding(9) var<storage, read> offsets: array<u32>;
@group(0) @binding(10) var<storage, read_write> keys_out: array<u32>;
@group(0) @binding(11) var<storage, read_write> values_out: array<u32>;

var<workgroup> tile_counts: array<atomic<u32>, RADIX>;
// Per-invocation digit counters for `scatter`, two digits per u32 (16 bits each: a tile holds
// at most 4096 pairs): digits 0-7 in `lo`, 8-15 in `hi`.
var<workgroup> counters_lo: array<vec4<u32>, WORKGROUP_SIZE>;
var<workgroup> counters_hi: array<vec4<u32>, WORKGROUP_SIZE>;
var<workgroup> rake_lo: array<vec4<u32>, RAKE_WIDTH>;
var<workgroup> rake_hi: array<vec4<u32>, RAKE_WIDTH>;

@compute @workgroup_size(1)
fn prepare() {
    var n = len[0];
    if n > params.capacity {
        overflow[0] = n;
        n = 0u;
    }
    let tiles = div_ceil(n, WORKGROUP_SIZE * ITEMS);
    sizes_out[0] = RADIX * tiles;
    sizes_out[1] = tiles;
    sizes_out[2] = n;
    let args = fold_dispatch(tiles);
    dispatch_args[0] = args.x;
    dispatch_args[1] = args.y;
    dispatch_args[2] = args.z;
}

fn digit_of(key: u32) -> u32 {
    return (key >> params.shift) & ((1u << params.bits) - 1u);
}

// Copies the pairs unchanged, so that an odd number of passes still ends in the caller's
// buffers.
@compute @workgroup_size(WORKGROUP_SIZE)
fn copy_pairs(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let first = (linear_workgroup_id(wid, nwg) * WORKGROUP_SIZE + lid) * ITEMS;
    for (var k = 0u; k < ITEMS; k++) {
        let i = first + k;
        if i < sizes[2] {
            keys_out[i] = keys_in[i];
            values_out[i] = values_in[i];
        }
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn count_digits(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let tile = linear_workgroup_id(wid, nwg);
    let tiles = sizes[1];
    if lid < RADIX {
        atomicStore(&tile_counts[lid], 0u);
    }
    workgroupBarrier();
    let first = (tile * WORKGROUP_SIZE + lid) * ITEMS;
    for (var k = 0u; k < ITEMS; k++) {
        let i = first + k;
        if i < sizes[2] {
            atomicAdd(&tile_counts[digit_of(keys_in[i])], 1u);
        }
    }
    workgroupBarrier();
    if lid < RADIX && tile < tiles {
        histogram[lid * tiles + tile] = atomicLoad(&tile_counts[lid]);
    }
}

struct DigitCounters {
    lo: vec4<u32>,
    hi: vec4<u32>,
}

// One count for `digit`, packed as in `counters_lo` / `counters_hi`.
fn unit_counter(digit: u32) -> DigitCounters {
    let word = (digit >> 1u) & 3u;
    let in_word = vec4<bool>(word == 0u, word == 1u, word == 2u, word == 3u);
    let one = select(vec4<u32>(0u), vec4<u32>(1u << (16u * (digit & 1u))), in_word);
    if digit < 8u {
        return DigitCounters(one, vec4<u32>(0u));
    }
    return DigitCounters(vec4<u32>(0u), one);
}

fn counter_of(c: DigitCounters, digit: u32) -> u32 {
    var words = c.lo;
    if digit >= 8u {
        words = c.hi;
    }
    return (words[(digit >> 1u) & 3u] >> (16u * (digit & 1u))) & 0xffffu;
}

// Exclusive scan of the packed counters across the workgroup, by raking as in
// `shared/workgroup_scan.wgsl`: all sixteen digits in one scan of eight words.
fn workgroup_exclusive_counters(lid: u32, mine: DigitCounters) -> DigitCounters {
    counters_lo[lid] = mine.lo;
    counters_hi[lid] = mine.hi;
    workgroupBarrier();
    if lid < RAKE_WIDTH {
        var lo = vec4<u32>(0u);
        var hi = vec4<u32>(0u);
        for (var k = 0u; k < RAKE_WIDTH; k++) {
            let i = lid * RAKE_WIDTH + k;
            let next_lo = lo + counters_lo[i];
            let next_hi = hi + counters_hi[i];
            counters_lo[i] = lo;
            counters_hi[i] = hi;
            lo = next_lo;
            hi = next_hi;
        }
        rake_lo[lid] = lo;
        rake_hi[lid] = hi;
    }
    workgroupBarrier();
    if lid == 0u {
        var lo = vec4<u32>(0u);
        var hi = vec4<u32>(0u);
        for (var k = 0u; k < RAKE_WIDTH; k++) {
            let next_lo = lo + rake_lo[k];
            let next_hi = hi + rake_hi[k];
            rake_lo[k] = lo;
            rake_hi[k] = hi;
            lo = next_lo;
            hi = next_hi;
        }
    }
    workgroupBarrier();
    let raker = lid / RAKE_WIDTH;
    return DigitCounters(rake_lo[raker] + counters_lo[lid], rake_hi[raker] + counters_hi[lid]);
}

// Each pair's destination is its digit's offset for this tile plus the number of pairs of
// the same digit before it in the tile, found with one scan of per-invocation digit counters.
// Each invocation takes its ITEMS pairs in order, so equal digits keep their order.
@compute @workgroup_size(WORKGROUP_SIZE)
fn scatter(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let tile = linear_workgroup_id(wid, nwg);
    let tiles = sizes[1];
    let n = sizes[2];
    let first = (tile * WORKGROUP_SIZE + lid) * ITEMS;
    var mine = DigitCounters(vec4<u32>(0u), vec4<u32>(0u));
    for (var k = 0u; k < ITEMS; k++) {
        if first + k < n {
            let unit = unit_counter(digit_of(keys_in[first + k]));
            mine = DigitCounters(mine.lo + unit.lo, mine.hi + unit.hi);
        }
    }
    var before = workgroup_exclusive_counters(lid, mine);
    if tile >= tiles {
        return;
    }
    for (var k = 0u; k < ITEMS; k++) {
        let i = first + k;
        if i < n {
            let key = keys_in[i];
            let digit = digit_of(key);
            let destination = offsets[digit * tiles + tile] + counter_of(before, digit);
            keys_out[destination] = key;
            values_out[destination] = values_in[i];
            let unit = unit_counter(digit);
            before = DigitCounters(before.lo + unit.lo, before.hi + unit.hi);
        }
    }
}
