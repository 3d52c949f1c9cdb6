// Stream compaction: the indices i < len with predicate[i] != 0, in order, and their count,
// left in GPU buffers. The predicates are cut into blocks of STRIPE * ITEMS; a block's STRIPE
// invocations (lanes) each handle ITEMS of them. `count_chunks` reads the block striped
// (lane j's row k is the vec4 of elements first + 4 (STRIPE k + j) .. + 4: neighbouring
// invocations read neighbouring vec4, ~1.4x faster on llvmpipe than contiguous runs per
// invocation), packs its predicates into MASK_WORDS words of one bit a predicate (a nibble
// per row) and counts them; the exclusive scan primitive turns the lanes' counts into
// offsets, the one at a block's lane 0 being the block's (the lanes' order within a block
// does not matter to a sum); `count_row_trips` takes, for every row, the most selected elements
// that row holds in any block of a group of TRIP_GROUP consecutive blocks; and `scatter`, one
// invocation per block, reassembles each row of STRIPE nibbles into element order and writes
// the selected indices from the block's offset, one loop iteration and one store each, for
// as many iterations as the group's most (see `scatter`). STRIPE is 1 (contiguous runs) where
// ITEMS is not a multiple of 32. No workgroup barrier. An invocation runs at most ITEMS
// (`count_chunks`), TRIP_GROUP * (STRIPE + 1) (`count_row_trips`) or
// MASK_WORDS * (41 STRIPE + 8) (`scatter`) loop iterations.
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
// Consecutive blocks whose `scatter` invocations loop the same number of times a row
// (`Compaction` sets it: one llvmpipe SIMD row, 8 lanes of 32 bits).
override TRIP_GROUP: u32 = 8u;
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
// Per group of TRIP_GROUP blocks and mask word w, two words of a byte a row: the most
// selected elements of rows 8 w + 2 i (word 0) and 8 w + 2 i + 1 (word 1) in any of the
// group's blocks at byte i. Written by `count_row_trips`, read by `scatter`.
@group(0) @binding(14) var<storage, read_write> row_trips_out: array<u32>;
@group(0) @binding(15) var<storage, read> row_trips: array<u32>;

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
    // `count_row_trips` one a group and mask word.
    let trip_invocations = div_ceil(blocks, TRIP_GROUP) * MASK_WORDS;
    let trips_args = fold_dispatch(div_ceil(trip_invocations, WORKGROUP_SIZE));
    dispatch_args[6] = trips_args.x;
    dispatch_args[7] = trips_args.y;
    dispatch_args[8] = trips_args.z;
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

// The four bytes of `word`, lowest first.
fn unpack_bytes(word: u32) -> vec4<u32> {
    return (vec4<u32>(word) >> vec4<u32>(0u, 8u, 16u, 24u)) & vec4<u32>(255u);
}

fn pack_bytes(bytes: vec4<u32>) -> u32 {
    return bytes.x | (bytes.y << 8u) | (bytes.z << 16u) | (bytes.w << 24u);
}

// For one group of TRIP_GROUP blocks and one mask word, the most selected elements of each
// of the word's 8 rows in any of the group's blocks (at most 4 STRIPE <= 32, a byte each).
@compute @workgroup_size(WORKGROUP_SIZE)
fn count_row_trips(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let index = invocation_index(lid, wid, nwg);
    let blocks = sizes[0] / STRIPE;
    if index >= div_ceil(blocks, TRIP_GROUP) * MASK_WORDS {
        return;
    }
    let group_first = index / MASK_WORDS * TRIP_GROUP;
    let w = index % MASK_WORDS;
    // Byte i: rows 8 w + 2 i (even) and 8 w + 2 i + 1 (odd).
    var even_most = vec4<u32>(0u);
    var odd_most = vec4<u32>(0u);
    let group_blocks = min(TRIP_GROUP, blocks - group_first);
    for (var b = 0u; b < group_blocks; b++) {
        var even = 0u;
        var odd = 0u;
        for (var j = 0u; j < STRIPE; j++) {
            let word = masks[((group_first + b) * STRIPE + j) * MASK_WORDS + w];
            // Every nibble's count of set bits in place, then summed over the lanes per
            // row, even rows' and odd rows' in the bytes of their own word.
            let pairs = word - ((word >> 1u) & 0x55555555u);
            let nibbles = (pairs & 0x33333333u) + ((pairs >> 2u) & 0x33333333u);
            even += nibbles & 0x0f0f0f0fu;
            odd += (nibbles >> 4u) & 0x0f0f0f0fu;
        }
        even_most = max(even_most, unpack_bytes(even));
        odd_most = max(odd_most, unpack_bytes(odd));
    }
    row_trips_out[2u * index] = pack_bytes(even_most);
    row_trips_out[2u * index + 1u] = pack_bytes(odd_most);
}

// Writes each block's selected indices from its offset, found from the lanes' bits: no
// predicate is read again. Every row loops as often as its group's most selected
// (`count_row_trips`), so the invocations of an llvmpipe SIMD row (a group) run every
// iteration together and all store: one that has stored its row's indices stores its last
// index again at the same slot, which changes nothing. A store by only some lanes (each
// invocation looping once per set bit of its own) costs about 1.6x one by all (a per-lane
// branch that mispredicts; BENCHMARKS.md, primitives). An invocation stores nothing before
// its first selected element (that slot is the previous block's).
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
    let start = chunk_offsets[block * STRIPE];
    // The next slot, and the index stored last (at slot - 1 once slot > start).
    var slot = start;
    var last = 0u;
    let first = block * block_items();
    let group_trips = block / TRIP_GROUP * MASK_WORDS;
    for (var w = 0u; w < MASK_WORDS; w++) {
        // Word w of every lane: rows 8 w .. 8 w + 7 of the block.
        var lane_words: array<u32, MAX_STRIPE>;
        for (var j = 0u; j < STRIPE; j++) {
            lane_words[j] = masks[((block * STRIPE) + j) * MASK_WORDS + w];
        }
        let even_trips = row_trips[2u * (group_trips + w)];
        let odd_trips = row_trips[2u * (group_trips + w) + 1u];
        for (var r = 0u; r < 8u; r++) {
            // Row 8 w + r in element order: lane j's nibble at bits 4 j.
            var bits = 0u;
            for (var j = 0u; j < STRIPE; j++) {
                bits |= ((lane_words[j] >> (4u * r)) & 15u) << (4u * j);
            }
            let row_first = first + 4u * STRIPE * (8u * w + r);
            let trips = (select(even_trips, odd_trips, r % 2u == 1u) >> (8u * (r / 2u))) & 255u;
            // At most 4 STRIPE iterations, at least one per set bit.
            for (var t = 0u; t < trips; t++) {
                let selected = bits != 0u;
                last = select(last, row_first + countTrailingZeros(bits), selected);
                slot += select(0u, 1u, selected);
                bits &= bits - 1u;
                if slot != start {
                    indices_out[slot - 1u] = last;
                }
            }
        }
    }
    if block + 1u == blocks {
        count_out[0] = slot;
    }
}
