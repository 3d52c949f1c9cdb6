// Stream compaction: the indices i < len with predicate[i] != 0, in order, and their count,
// left in GPU buffers. The predicates are cut into blocks of STRIPE * ITEMS; a block's STRIPE
// invocations (lanes) each handle ITEMS of them. `count_chunks` reads the block striped
// (lane j's row k is the vec4 of elements first + 4 (STRIPE k + j) .. + 4: neighbouring
// invocations read neighbouring vec4, ~1.4x faster on llvmpipe than contiguous runs per
// invocation), packs its predicates into MASK_WORDS words of one bit a predicate (a nibble
// per row) and counts them; the exclusive scan primitive turns the lanes' counts into
// offsets, the one at a block's lane 0 being the block's (the lanes' order within a block
// does not matter to a sum); and `scatter`, one invocation per block, reassembles each row
// of STRIPE nibbles into element order and writes the selected indices from the block's
// offset, one loop iteration and one store each. STRIPE is 1 (contiguous runs) where ITEMS
// is not a multiple of 32. No workgroup barrier. An invocation runs at most ITEMS
// (`count_chunks`) or MASK_WORDS * (9 STRIPE + 8) + STRIPE * ITEMS (`scatter`) loop
// iterations.
// CPU mirror: `primitives::cpu::compact`.

#import "shared/dispatch.wgsl"
#import "shared/chunks.wgsl"

override ITEMS: u32 = 32u;
override WORKGROUP_SIZE: u32 = 256u;
// Lanes a block (`Compaction` sets it: 8 where ITEMS is a multiple of 32, else 1).
override STRIPE: u32 = 1u;
// 32-bit words of a lane's bit mask: bit b of word w is element c = b % 4 of the lane's row
// k = 8 w + b / 4, element first + 4 (STRIPE k + lane) + c of the block.
override MASK_WORDS: u32 = (ITEMS + 31u) / 32u;
// The most lanes a block.
const MAX_STRIPE: u32 = 8u;

struct CompactParams {
    // Elements the predicate buffer holds.
    capacity: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> params: CompactParams;
@group(0) @binding(1) var<storage, read> len: array<u32>;
// [0] = lanes (word 0, so the lane-count scan reads it as its length), [1] = elements.
@group(0) @binding(2) var<storage, read_write> sizes_out: array<u32>;
@group(0) @binding(3) var<storage, read_write> dispatch_args: array<u32>;
@group(0) @binding(4) var<storage, read_write> overflow: array<u32>;
@group(0) @binding(5) var<storage, read> sizes: array<u32>;
// The predicates, and the same buffer read four at a time.
@group(0) @binding(6) var<storage, read> predicate: array<u32>;
@group(0) @binding(7) var<storage, read> predicate_quads: array<vec4<u32>>;
// Per lane, and their exclusive scan.
@group(0) @binding(8) var<storage, read_write> chunk_counts: array<u32>;
@group(0) @binding(9) var<storage, read> chunk_offsets: array<u32>;
@group(0) @binding(10) var<storage, read_write> indices_out: array<u32>;
@group(0) @binding(11) var<storage, read_write> count_out: array<u32>;
// The lanes' bit masks, MASK_WORDS a lane: written by `count_chunks`, read by `scatter`.
@group(0) @binding(12) var<storage, read_write> masks_out: array<u32>;
@group(0) @binding(13) var<storage, read> masks: array<u32>;

@compute @workgroup_size(1)
fn prepare() {
    var n = len[0];
    if n > params.capacity {
        overflow[0] = n;
        n = 0u;
    }
    let blocks = div_ceil(n, block_items());
    // Every lane of the last block, even those past ceil(n / ITEMS): striping gives them
    // elements too.
    let lanes = blocks * STRIPE;
    sizes_out[0] = lanes;
    sizes_out[1] = n;
    // `count_chunks` an invocation a lane, `scatter` one a block.
    let count_args = fold_dispatch(div_ceil(lanes, WORKGROUP_SIZE));
    dispatch_args[0] = count_args.x;
    dispatch_args[1] = count_args.y;
    dispatch_args[2] = count_args.z;
    let scatter_args = fold_dispatch(div_ceil(blocks, WORKGROUP_SIZE));
    dispatch_args[3] = scatter_args.x;
    dispatch_args[4] = scatter_args.y;
    dispatch_args[5] = scatter_args.z;
    // Stays 0 when there is nothing to scatter.
    count_out[0] = 0u;
}

fn block_items() -> u32 {
    return STRIPE * ITEMS;
}

// This invocation's lane (`count_chunks`) or block (`scatter`); spare invocations get
// indices at or past the count.
fn invocation_index(lid: u32, wid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return linear_workgroup_id(wid, nwg) * WORKGROUP_SIZE + lid;
}

// Packs the lane's predicates into bits (reading them once, as vec4 where the block is
// whole) and counts them; the bits beyond the element count stay 0.
@compute @workgroup_size(WORKGROUP_SIZE)
fn count_chunks(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let lane_index = invocation_index(lid, wid, nwg);
    if lane_index >= sizes[0] {
        return;
    }
    let n = sizes[1];
    let lane = lane_index % STRIPE;
    let first = lane_index / STRIPE * block_items();
    var count = 0u;
    var bits = 0u;
    // Trip counts the same for every whole block, and bit positions from the loop counter.
    if ITEMS % 4u == 0u && whole_quad_chunk(first, n, block_items()) {
        // Eight rows (vec4) a word; a last word of fewer where ITEMS is not a multiple of 32.
        for (var w = 0u; w < MASK_WORDS; w++) {
            let rows = min(8u, ITEMS / 4u - 8u * w);
            for (var k = 0u; k < rows; k++) {
                let q = first / 4u + (8u * w + k) * STRIPE + lane;
                let p = predicate_quads[q] != vec4<u32>(0u);
                let nibble = select(0u, 1u, p.x) | select(0u, 2u, p.y) | select(0u, 4u, p.z)
                    | select(0u, 8u, p.w);
                bits |= nibble << (4u * k);
            }
            masks_out[lane_index * MASK_WORDS + w] = bits;
            count += countOneBits(bits);
            bits = 0u;
        }
    } else {
        for (var k = 0u; k < ITEMS; k++) {
            let i = first + 4u * (STRIPE * (k / 4u) + lane) + k % 4u;
            if i < n && predicate[i] != 0u {
                bits |= 1u << (k % 32u);
            }
            if k % 32u == 31u || k + 1u == ITEMS {
                masks_out[lane_index * MASK_WORDS + k / 32u] = bits;
                count += countOneBits(bits);
                bits = 0u;
            }
        }
    }
    chunk_counts[lane_index] = count;
}

// Writes each block's selected indices from its offset, one loop iteration and one store per
// selected element, found from the lanes' bits: no predicate is read again and nothing is
// stored for an unselected element (the branch-free scatter that read the predicates and
// stored at every element was 1.0-1.3x a copy kernel's time; BENCHMARKS.md, primitives).
@compute @workgroup_size(WORKGROUP_SIZE)
fn scatter(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let block = invocation_index(lid, wid, nwg);
    let blocks = sizes[0] / STRIPE;
    if block >= blocks {
        return;
    }
    var slot = chunk_offsets[block * STRIPE];
    let first = block * block_items();
    for (var w = 0u; w < MASK_WORDS; w++) {
        // Word w of every lane: rows 8 w .. 8 w + 7 of the block.
        var lane_words: array<u32, MAX_STRIPE>;
        for (var j = 0u; j < STRIPE; j++) {
            lane_words[j] = masks[((block * STRIPE) + j) * MASK_WORDS + w];
        }
        for (var r = 0u; r < 8u; r++) {
            // Row 8 w + r in element order: lane j's nibble at bits 4 j.
            var bits = 0u;
            for (var j = 0u; j < STRIPE; j++) {
                bits |= ((lane_words[j] >> (4u * r)) & 15u) << (4u * j);
            }
            let row_first = first + 4u * STRIPE * (8u * w + r);
            // At most 4 STRIPE iterations: one per set bit.
            while bits != 0u {
                indices_out[slot] = row_first + countTrailingZeros(bits);
                slot += 1u;
                bits &= bits - 1u;
            }
        }
    }
    if block + 1u == blocks {
        count_out[0] = slot;
    }
}
