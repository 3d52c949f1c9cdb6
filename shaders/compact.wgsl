// Stream compaction: the indices i < len with predicate[i] != 0, in order, and their count,
// left in GPU buffers. Each invocation handles one chunk of ITEMS consecutive predicates:
// `count_chunks` reads the chunk once, packs it into MASK_WORDS words of one bit a predicate
// and counts them; the exclusive scan primitive turns the counts into chunk offsets; and
// `scatter` writes each chunk's indices from its offset, reading only the chunk's bits and
// storing only the selected indices (one loop iteration each). No workgroup barrier; whole
// chunks are read as vec4 (`shared/chunks.wgsl`). An invocation runs at most MASK_WORDS +
// ITEMS loop iterations.
// CPU mirror: `primitives::cpu::compact`.

#import "shared/dispatch.wgsl"
#import "shared/chunks.wgsl"

override ITEMS: u32 = 32u;
override WORKGROUP_SIZE: u32 = 256u;
// 32-bit words of a chunk's bit mask (bit b of word w: element 32 w + b of the chunk).
override MASK_WORDS: u32 = (ITEMS + 31u) / 32u;

struct CompactParams {
    // Elements the predicate buffer holds.
    capacity: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> params: CompactParams;
@group(0) @binding(1) var<storage, read> len: array<u32>;
// [0] = chunks (word 0, so the chunk-count scan reads it as its length), [1] = elements.
@group(0) @binding(2) var<storage, read_write> sizes_out: array<u32>;
@group(0) @binding(3) var<storage, read_write> dispatch_args: array<u32>;
@group(0) @binding(4) var<storage, read_write> overflow: array<u32>;
@group(0) @binding(5) var<storage, read> sizes: array<u32>;
// The predicates, and the same buffer read four at a time.
@group(0) @binding(6) var<storage, read> predicate: array<u32>;
@group(0) @binding(7) var<storage, read> predicate_quads: array<vec4<u32>>;
@group(0) @binding(8) var<storage, read_write> chunk_counts: array<u32>;
@group(0) @binding(9) var<storage, read> chunk_offsets: array<u32>;
@group(0) @binding(10) var<storage, read_write> indices_out: array<u32>;
@group(0) @binding(11) var<storage, read_write> count_out: array<u32>;
// The chunks' bit masks, MASK_WORDS a chunk: written by `count_chunks`, read by `scatter`.
@group(0) @binding(12) var<storage, read_write> masks_out: array<u32>;
@group(0) @binding(13) var<storage, read> masks: array<u32>;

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
    // Stays 0 when there is nothing to scatter.
    count_out[0] = 0u;
}

// This invocation's chunk; spare invocations get indices at or past the chunk count.
fn chunk_index(lid: u32, wid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return linear_workgroup_id(wid, nwg) * WORKGROUP_SIZE + lid;
}

// Packs the chunk's predicates into bits (reading them once, as vec4 where the chunk is
// whole) and counts them; the bits beyond the element count stay 0.
@compute @workgroup_size(WORKGROUP_SIZE)
fn count_chunks(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let chunk = chunk_index(lid, wid, nwg);
    if chunk >= sizes[0] {
        return;
    }
    let n = sizes[1];
    let first = chunk * ITEMS;
    var count = 0u;
    var bits = 0u;
    // Trip counts the same for every whole chunk, and bit positions from the loop counter.
    if whole_quad_chunk(first, n, ITEMS) {
        // Eight vec4 a word; a last word of fewer where ITEMS is not a multiple of 32.
        for (var w = 0u; w < MASK_WORDS; w++) {
            let quads = min(8u, ITEMS / 4u - 8u * w);
            for (var k = 0u; k < quads; k++) {
                let p = predicate_quads[first / 4u + 8u * w + k] != vec4<u32>(0u);
                let nibble = select(0u, 1u, p.x) | select(0u, 2u, p.y) | select(0u, 4u, p.z)
                    | select(0u, 8u, p.w);
                bits |= nibble << (4u * k);
            }
            masks_out[chunk * MASK_WORDS + w] = bits;
            count += countOneBits(bits);
            bits = 0u;
        }
    } else {
        let items = min(ITEMS, n - first);
        for (var k = 0u; k < items; k++) {
            bits |= select(0u, 1u << (k % 32u), predicate[first + k] != 0u);
            if k % 32u == 31u || k + 1u == items {
                masks_out[chunk * MASK_WORDS + k / 32u] = bits;
                count += countOneBits(bits);
                bits = 0u;
            }
        }
        // Words past the element count: no bits.
        for (var w = div_ceil(items, 32u); w < MASK_WORDS; w++) {
            masks_out[chunk * MASK_WORDS + w] = 0u;
        }
    }
    chunk_counts[chunk] = count;
}

// Writes each chunk's selected indices from its offset, one loop iteration and one store per
// selected element, found from the chunk's bits: no predicate is read again and nothing is
// stored for an unselected element (the branch-free scatter that read the predicates and
// stored at every element was 1.0-1.3x a copy kernel's time; BENCHMARKS.md, primitives).
@compute @workgroup_size(WORKGROUP_SIZE)
fn scatter(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let chunk = chunk_index(lid, wid, nwg);
    let chunks = sizes[0];
    if chunk >= chunks {
        return;
    }
    var slot = chunk_offsets[chunk];
    if chunk + 1u == chunks {
        count_out[0] = slot + chunk_counts[chunk];
    }
    let first = chunk * ITEMS;
    for (var w = 0u; w < MASK_WORDS; w++) {
        var bits = masks[chunk * MASK_WORDS + w];
        let word_first = first + 32u * w;
        // At most 32 iterations: one per set bit.
        while bits != 0u {
            indices_out[slot] = word_first + countTrailingZeros(bits);
            slot += 1u;
            bits &= bits - 1u;
        }
    }
}
