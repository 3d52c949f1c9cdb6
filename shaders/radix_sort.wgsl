// Stable LSD radix sort of (u32 key, u32 value) pairs on the low `key_bits` of the key, 4 bits
// a pass. Each pass: `count_digits` histograms every tile of WORKGROUP_SIZE * ITEMS pairs into
// a digit-major table (digit * tiles + tile), the exclusive scan primitive turns the table
// into output offsets, and `scatter` ranks each tile locally (stable 1-bit splits in
// workgroup memory, one per digit bit) and writes the pairs. Reduce-then-scan: no workgroup
// waits on another. CPU mirror: `primitives::cpu::radix_sort_pairs`.

#import "shared/dispatch.wgsl"
#import "shared/workgroup_scan.wgsl"

const RADIX: u32 = 16u;
// Workgroup memory holds tiles of up to this many pairs, so ITEMS <= MAX_TILE / WORKGROUP_SIZE.
const MAX_TILE: u32 = 1024u;

override ITEMS: u32 = 4u;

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
// Two copies of the tile: each split reads one and writes the other.
var<workgroup> tile_keys: array<array<u32, MAX_TILE>, 2>;
var<workgroup> tile_values: array<array<u32, MAX_TILE>, 2>;
var<workgroup> digit_starts: array<u32, RADIX>;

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

@compute @workgroup_size(WORKGROUP_SIZE)
fn scatter(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let tile = linear_workgroup_id(wid, nwg);
    let tiles = sizes[1];
    let n = sizes[2];
    let tile_first = tile * WORKGROUP_SIZE * ITEMS;
    var valid_count = 0u;
    if tile_first < n {
        valid_count = min(WORKGROUP_SIZE * ITEMS, n - tile_first);
    }
    let mine = lid * ITEMS;
    for (var k = 0u; k < ITEMS; k++) {
        let p = mine + k;
        let i = tile_first + p;
        // Pairs past the end get the largest digit; they start last and the splits are
        // stable, so they stay behind every real pair.
        var key = 0xffffffffu;
        var value = 0u;
        if i < n {
            key = keys_in[i];
            value = values_in[i];
        }
        tile_keys[0][p] = key;
        tile_values[0][p] = value;
    }
    var source = 0u;
    for (var bit = 0u; bit < params.bits; bit++) {
        var zeros = 0u;
        for (var k = 0u; k < ITEMS; k++) {
            zeros += 1u - ((digit_of(tile_keys[source][mine + k]) >> bit) & 1u);
        }
        let zeros_through = workgroup_inclusive_sum(lid, zeros);
        let tile_zeros = scan_values[WORKGROUP_SIZE - 1u];
        var next_zero = zeros_through - zeros;
        var next_one = tile_zeros + mine - next_zero;
        for (var k = 0u; k < ITEMS; k++) {
            let key = tile_keys[source][mine + k];
            var position = next_one;
            if ((digit_of(key) >> bit) & 1u) == 0u {
                position = next_zero;
                next_zero += 1u;
            } else {
                next_one += 1u;
            }
            tile_keys[1u - source][position] = key;
            tile_values[1u - source][position] = tile_values[source][mine + k];
        }
        workgroupBarrier();
        source = 1u - source;
    }
    // Rank within the digit: distance source the digit's first position in the sorted tile.
    for (var k = 0u; k < ITEMS; k++) {
        let p = mine + k;
        let digit = digit_of(tile_keys[source][p]);
        if p == 0u || digit_of(tile_keys[source][p - 1u]) != digit {
            digit_starts[digit] = p;
        }
    }
    workgroupBarrier();
    for (var k = 0u; k < ITEMS; k++) {
        let p = mine + k;
        if p < valid_count && tile < tiles {
            let key = tile_keys[source][p];
            let digit = digit_of(key);
            let destination = offsets[digit * tiles + tile] + p - digit_starts[digit];
            keys_out[destination] = key;
            values_out[destination] = tile_values[source][p];
        }
    }
}
