// Stable LSD radix sort of (u32 key, u32 value) pairs on the low `key_bits` of the key, 4 bits
// a pass. Each pass: `count_digits` histograms every 256-pair tile into a digit-major table
// (digit * tiles + tile), the exclusive scan primitive turns the table into output offsets,
// and `scatter` ranks each tile locally (four stable 1-bit splits in workgroup memory) and
// writes the pairs. Reduce-then-scan: no workgroup waits on another.
// CPU mirror: `primitives::cpu::radix_sort_pairs`.

#import "shared/dispatch.wgsl"
#import "shared/workgroup_scan.wgsl"

const RADIX: u32 = 16u;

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
var<workgroup> tile_keys: array<u32, WORKGROUP_SIZE>;
var<workgroup> tile_values: array<u32, WORKGROUP_SIZE>;
var<workgroup> tile_digits: array<u32, WORKGROUP_SIZE>;
var<workgroup> digit_starts: array<u32, RADIX>;

@compute @workgroup_size(1)
fn prepare() {
    var n = len[0];
    if n > params.capacity {
        overflow[0] = n;
        n = 0u;
    }
    let tiles = div_ceil(n, WORKGROUP_SIZE);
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
    let i = linear_workgroup_id(wid, nwg) * WORKGROUP_SIZE + lid;
    if i < sizes[2] {
        keys_out[i] = keys_in[i];
        values_out[i] = values_in[i];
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
    let i = tile * WORKGROUP_SIZE + lid;
    if i < sizes[2] {
        atomicAdd(&tile_counts[digit_of(keys_in[i])], 1u);
    }
    workgroupBarrier();
    if lid < RADIX && tile < tiles {
        histogram[lid * tiles + tile] = atomicLoad(&tile_counts[lid]);
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn scatter(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let tile = linear_workgroup_id(wid, nwg);
    let tiles = sizes[1];
    let i = tile * WORKGROUP_SIZE + lid;
    let valid = i < sizes[2];
    var key = 0u;
    var value = 0u;
    // Pairs past the end take the largest digit; they start last and the splits are stable,
    // so they stay behind every real pair.
    var digit = (1u << params.bits) - 1u;
    if valid {
        key = keys_in[i];
        value = values_in[i];
        digit = digit_of(key);
    }
    var is_valid = select(0u, 1u, valid);
    // Stable local sort of the tile by digit: one 1-bit split per digit bit.
    for (var bit = 0u; bit < params.bits; bit++) {
        let is_zero = 1u - ((digit >> bit) & 1u);
        let zeros_through = workgroup_inclusive_sum(lid, is_zero);
        let zeros = scan_values[WORKGROUP_SIZE - 1u];
        let zeros_before = zeros_through - is_zero;
        let position = select(zeros + lid - zeros_before, zeros_before, is_zero != 0u);
        tile_keys[position] = key;
        tile_values[position] = value;
        tile_digits[position] = digit | (is_valid << 8u);
        workgroupBarrier();
        key = tile_keys[lid];
        value = tile_values[lid];
        digit = tile_digits[lid] & 0xffu;
        is_valid = tile_digits[lid] >> 8u;
    }
    // Rank within the digit: distance from the digit's first position in the sorted tile.
    tile_digits[lid] = digit;
    workgroupBarrier();
    if lid == 0u || tile_digits[lid - 1u] != digit {
        digit_starts[digit] = lid;
    }
    workgroupBarrier();
    if is_valid != 0u && tile < tiles {
        let destination = offsets[digit * tiles + tile] + lid - digit_starts[digit];
        keys_out[destination] = key;
        values_out[destination] = value;
    }
}
