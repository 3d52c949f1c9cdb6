// Stream compaction: the indices i < len with predicate[i] != 0, in order, and their count,
// left in GPU buffers. `count_blocks` counts each block of WORKGROUP_SIZE * ITEMS elements,
// the exclusive scan primitive turns the counts into block offsets, and `scatter` writes the
// indices. Each invocation handles ITEMS consecutive elements.
// CPU mirror: `primitives::cpu::compact`.

#import "shared/dispatch.wgsl"
#import "shared/workgroup_scan.wgsl"

override ITEMS: u32 = 8u;

struct CompactParams {
    // Elements the predicate buffer holds.
    capacity: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> params: CompactParams;
@group(0) @binding(1) var<storage, read> len: array<u32>;
// [0] = blocks (word 0, so the block-count scan reads it as its length), [1] = elements.
@group(0) @binding(2) var<storage, read_write> sizes_out: array<u32>;
@group(0) @binding(3) var<storage, read_write> dispatch_args: array<u32>;
@group(0) @binding(4) var<storage, read_write> overflow: array<u32>;
@group(0) @binding(5) var<storage, read> sizes: array<u32>;
@group(0) @binding(6) var<storage, read> predicate: array<u32>;
@group(0) @binding(7) var<storage, read_write> block_counts: array<u32>;
@group(0) @binding(8) var<storage, read> block_offsets: array<u32>;
@group(0) @binding(9) var<storage, read_write> indices_out: array<u32>;
@group(0) @binding(10) var<storage, read_write> count_out: array<u32>;

@compute @workgroup_size(1)
fn prepare() {
    var n = len[0];
    if n > params.capacity {
        overflow[0] = n;
        n = 0u;
    }
    let blocks = div_ceil(n, WORKGROUP_SIZE * ITEMS);
    sizes_out[0] = blocks;
    sizes_out[1] = n;
    let args = fold_dispatch(blocks);
    dispatch_args[0] = args.x;
    dispatch_args[1] = args.y;
    dispatch_args[2] = args.z;
    // Stays 0 when there is nothing to scatter.
    count_out[0] = 0u;
}

fn selected(i: u32) -> u32 {
    if i < sizes[1] {
        return select(0u, 1u, predicate[i] != 0u);
    }
    return 0u;
}

fn selected_among(first: u32) -> u32 {
    var count = 0u;
    for (var k = 0u; k < ITEMS; k++) {
        count += selected(first + k);
    }
    return count;
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn count_blocks(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let block = linear_workgroup_id(wid, nwg);
    let count = selected_among((block * WORKGROUP_SIZE + lid) * ITEMS);
    let total = workgroup_inclusive_sum(lid, count);
    if lid == WORKGROUP_SIZE - 1u && block < sizes[0] {
        block_counts[block] = total;
    }
}

@compute @workgroup_size(WORKGROUP_SIZE)
fn scatter(
    @builtin(local_invocation_index) lid: u32,
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
) {
    let block = linear_workgroup_id(wid, nwg);
    let first = (block * WORKGROUP_SIZE + lid) * ITEMS;
    let count = selected_among(first);
    let inclusive = workgroup_inclusive_sum(lid, count);
    if block >= sizes[0] {
        return;
    }
    var slot = block_offsets[block] + inclusive - count;
    for (var k = 0u; k < ITEMS; k++) {
        if selected(first + k) != 0u {
            indices_out[slot] = first + k;
            slot += 1u;
        }
    }
    if lid == WORKGROUP_SIZE - 1u && block + 1u == sizes[0] {
        count_out[0] = slot;
    }
}
