// Stable LSD radix sort of (u32 key, u32 value) pairs on the low `key_bits` of the key, up to
// 9 bits a pass (the host splits the key bits evenly over the fewest passes: 18 bits in two
// passes of 9, 32 in four of 8). The pairs are cut into chunks of ITEMS consecutive pairs, one
// chunk per invocation. Each pass: `count_digits` histograms every chunk in the invocation's
// own counters into a digit-major table (digit * chunks + chunk), the exclusive scan primitive
// turns the table into output offsets, and `scatter` walks its chunk in order, writing each
// pair at its digit's next offset, so equal digits keep their order. No workgroup barrier and
// no workgroup waits on another; whole chunks are read as vec4 (`shared/chunks.wgsl`). An
// invocation runs at most MAX_RADIX + 5 * ITEMS / 4 loop iterations, 20992 at the largest
// ITEMS (16384), under lavapipe's 65535.
// CPU mirror: `primitives::cpu::radix_sort_pairs`.

#import "shared/dispatch.wgsl"
#import "shared/chunks.wgsl"

// Digits of the widest pass (9 bits; `MAX_BITS_PER_PASS` in Rust). Wider digits were slower
// on lavapipe at 4M pairs (11 bits: 2048 counters per invocation, 2.3x slower a pass).
const MAX_RADIX: u32 = 512u;

override ITEMS: u32 = 4096u;
override WORKGROUP_SIZE: u32 = 64u;

struct SortPass {
    // First key bit of this pass.
    shift: u32,
    // Key bits this pass sorts on (1..=9).
    bits: u32,
    // Pairs the key and value buffers hold.
    capacity: u32,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> params: SortPass;
@group(0) @binding(1) var<storage, read> len: array<u32>;
// [0] = chunks, [1] = pairs.
@group(0) @binding(2) var<storage, read_write> sizes_out: array<u32>;
@group(0) @binding(3) var<storage, read_write> dispatch_args: array<u32>;
@group(0) @binding(4) var<storage, read_write> overflow: array<u32>;
@group(0) @binding(5) var<storage, read> sizes: array<u32>;
@group(0) @binding(6) var<storage, read> keys_in: array<u32>;
@group(0) @binding(7) var<storage, read> key_quads_in: array<vec4<u32>>;
@group(0) @binding(8) var<storage, read> values_in: array<u32>;
@group(0) @binding(9) var<storage, read> value_quads_in: array<vec4<u32>>;
@group(0) @binding(10) var<storage, read_write> histogram: array<u32>;
// Word 0: the entries of this pass's table, (1 << bits) * chunks: the scan's length.
@group(0) @binding(11) var<storage, read_write> table_len: array<u32>;
@group(0) @binding(12) var<storage, read> offsets: array<u32>;
@group(0) @binding(13) var<storage, read_write> keys_out: array<u32>;
@group(0) @binding(14) var<storage, read_write> values_out: array<u32>;

@compute @workgroup_size(1)
fn prepare() {
    var n = len[0];
    if n > params.capacity {
        overflow[0] = n;
        n = 0u;
    }
    let chunks = div_ceil(n, ITEMS);
    sizes_out[0] = chunks;
    sizes_out[1] = n;
    let args = fold_dispatch(div_ceil(chunks, WORKGROUP_SIZE));
    dispatch_args[0] = args.x;
    dispatch_args[1] = args.y;
    dispatch_args[2] = args.z;
    // `count_digits` rewrites it for each pass; with no pairs it dispatches nothing, so this
    // keeps the first scan empty.
    table_len[0] = (1u << params.bits) * chunks;
}

fn digit_of(key: u32) -> u32 {
    return (key >> params.shift) & ((1u << params.bits) - 1u);
}

fn chunk_index(lid: u32, wid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return linear_workgroup_id(wid, nwg) * WORKGROUP_SIZE + lid;
}

// Copies the pairs unchanged, so that an odd number of passes still ends in the caller's
// buffers.
@compute @workgroup_size(WORKGROUP_SIZE)
fn copy_pairs(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let chunk = chunk_index(lid, wid, nwg);
    let n = sizes[1];
    if chunk >= sizes[0] {
        return;
    }
    let first = chunk * ITEMS;
    if whole_quad_chunk(first, n, ITEMS) {
        for (var q = first / 4u; q < (first + ITEMS) / 4u; q++) {
            let k = key_quads_in[q];
            let v = value_quads_in[q];
            keys_out[4u * q] = k.x;
            keys_out[4u * q + 1u] = k.y;
            keys_out[4u * q + 2u] = k.z;
            keys_out[4u * q + 3u] = k.w;
            values_out[4u * q] = v.x;
            values_out[4u * q + 1u] = v.y;
            values_out[4u * q + 2u] = v.z;
            values_out[4u * q + 3u] = v.w;
        }
    } else {
        for (var i = first; i < min(first + ITEMS, n); i++) {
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
    let chunk = chunk_index(lid, wid, nwg);
    let chunks = sizes[0];
    let n = sizes[1];
    let radix = 1u << params.bits;
    if chunk == 0u {
        table_len[0] = radix * chunks;
    }
    if chunk >= chunks {
        return;
    }
    // Function-scope variables start zeroed; llvmpipe keeps this array in per-thread
    // scratch, much cheaper than counting in the table in global memory (8 against 90 ms
    // for 4M keys).
    var counts: array<u32, MAX_RADIX>;
    let first = chunk * ITEMS;
    if whole_quad_chunk(first, n, ITEMS) {
        for (var q = first / 4u; q < (first + ITEMS) / 4u; q++) {
            let k = key_quads_in[q];
            counts[digit_of(k.x)] += 1u;
            counts[digit_of(k.y)] += 1u;
            counts[digit_of(k.z)] += 1u;
            counts[digit_of(k.w)] += 1u;
        }
    } else {
        for (var i = first; i < min(first + ITEMS, n); i++) {
            counts[digit_of(keys_in[i])] += 1u;
        }
    }
    // Digits at or above radix never occur: the table's first radix * chunks entries are
    // the pass's whole table.
    for (var d = 0u; d < radix; d++) {
        histogram[d * chunks + chunk] = counts[d];
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn scatter(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let chunk = chunk_index(lid, wid, nwg);
    let chunks = sizes[0];
    let n = sizes[1];
    if chunk >= chunks {
        return;
    }
    // This chunk's next output slot per digit, in per-thread scratch as in `count_digits`.
    var next: array<u32, MAX_RADIX>;
    for (var d = 0u; d < (1u << params.bits); d++) {
        next[d] = offsets[d * chunks + chunk];
    }
    let first = chunk * ITEMS;
    if whole_quad_chunk(first, n, ITEMS) {
        for (var q = first / 4u; q < (first + ITEMS) / 4u; q++) {
            let k = key_quads_in[q];
            let v = value_quads_in[q];
            // A constant trip count: the compiler unrolls it.
            for (var j = 0u; j < 4u; j++) {
                let digit = digit_of(k[j]);
                let destination = next[digit];
                next[digit] = destination + 1u;
                keys_out[destination] = k[j];
                values_out[destination] = v[j];
            }
        }
    } else {
        for (var i = first; i < min(first + ITEMS, n); i++) {
            let key = keys_in[i];
            let digit = digit_of(key);
            let destination = next[digit];
            next[digit] = destination + 1u;
            keys_out[destination] = key;
            values_out[destination] = values_in[i];
        }
    }
}
