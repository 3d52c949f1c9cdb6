// Stream compaction: the indices i < len with predicate[i] != 0, in order, and their count,
// left in GPU buffers. Each invocation handles one chunk of ITEMS consecutive predicates:
// `count_chunks` counts each chunk's selected elements, the exclusive scan primitive turns
// the counts into chunk offsets, and `scatter` writes each chunk's indices from its offset.
// No workgroup barrier; whole chunks are read as vec4 (`shared/chunks.wgsl`).
// CPU mirror: `primitives::cpu::compact`.

#import "shared/dispatch.wgsl"
#import "shared/chunks.wgsl"

override ITEMS: u32 = 32u;
override WORKGROUP_SIZE: u32 = 256u;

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
    var count = vec4<u32>(0u);
    if whole_quad_chunk(first, n, ITEMS) {
        for (var q = first / 4u; q < (first + ITEMS) / 4u; q++) {
            count += select(vec4<u32>(0u), vec4<u32>(1u), predicate_quads[q] != vec4<u32>(0u));
        }
    } else {
        for (var i = first; i < min(first + ITEMS, n); i++) {
            count.x += select(0u, 1u, predicate[i] != 0u);
        }
    }
    chunk_counts[chunk] = count.x + count.y + count.z + count.w;
}

// Writes each chunk's selected indices from its offset without a data-dependent branch (on
// llvmpipe a store under a random per-lane condition costs a mispredicted branch per lane):
// every element stores its index at the next free slot, and a selected one keeps it, since
// the slot then advances; an unselected one is overwritten by the next selected one. Past the
// chunk's last selected element the stores rewrite that element's slot with the same index,
// so nothing lands in the next chunk's range.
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
    let n = sizes[1];
    let first = chunk * ITEMS;
    let start = chunk_offsets[chunk];
    let end = start + chunk_counts[chunk];
    if chunk + 1u == chunks {
        count_out[0] = end;
    }
    if end == start {
        return;
    }
    var state = vec2<u32>(start, 0u);
    if whole_quad_chunk(first, n, ITEMS) {
        for (var q = first / 4u; q < (first + ITEMS) / 4u; q++) {
            let p = predicate_quads[q];
            state = place(state, end, p.x, 4u * q);
            state = place(state, end, p.y, 4u * q + 1u);
            state = place(state, end, p.z, 4u * q + 2u);
            state = place(state, end, p.w, 4u * q + 3u);
        }
    } else {
        for (var i = first; i < min(first + ITEMS, n); i++) {
            state = place(state, end, predicate[i], i);
        }
    }
}

// One element of `scatter`; `state` is (next free slot, last selected index).
fn place(state: vec2<u32>, end: u32, p: u32, i: u32) -> vec2<u32> {
    let selected = p != 0u;
    let last = select(state.y, i, selected);
    let past = state.x >= end;
    indices_out[select(state.x, end - 1u, past)] = select(i, last, past);
    return vec2<u32>(state.x + select(0u, 1u, selected), last);
}
